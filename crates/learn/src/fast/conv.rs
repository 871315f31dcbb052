//! A stack of valid-padding convolutions (ReLU between them), optionally ending in a spatial
//! soft-argmax, with hand-written forward and backward passes: im2col and one GEMM per layer
//! for the whole batch, preallocated workspaces.
//!
//! The same network as [`crate::burn_nets::ConvEncoder`]'s conv part, and the same parameters:
//! per layer `W` as `[c_out, c_in, k, k]` row-major (burn's `Conv2d` layout), then `b` as
//! `[c_out]`, layer after layer in one flat vector. Inside, a batch lives channel-major,
//! `[C, B, H, W]`, so that each layer is a single `[c_out, c_in k k] x [c_in k k, B H' W']`
//! product.

use rand::Rng;

use super::gemm::gemm;
use crate::burn_nets::ConvEncoderConfig;
use crate::burn_nets::conv::keypoint_grids;
use crate::error::Result;

/// One conv layer's shape and where its parameters live.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ConvShape {
    /// Input channels.
    pub c_in: usize,
    /// Output channels.
    pub c_out: usize,
    /// Kernel size (square).
    pub k: usize,
    /// Stride.
    pub stride: usize,
    /// Input height.
    pub h_in: usize,
    /// Input width.
    pub w_in: usize,
    /// Output height.
    pub h_out: usize,
    /// Output width.
    pub w_out: usize,
    /// Offset of `W` in the flat parameters.
    pub w_off: usize,
    /// Offset of `b`.
    pub b_off: usize,
}

impl ConvShape {
    /// Rows of the im2col matrix, `c_in k k`.
    fn patch(&self) -> usize {
        self.c_in * self.k * self.k
    }
    fn hw_out(&self) -> usize {
        self.h_out * self.w_out
    }
}

/// The conv part of an image encoder with flat parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvStack {
    layers: Vec<ConvShape>,
    spatial_softmax: bool,
    /// Every layer's `W` then `b` (see the module docs).
    pub params: Vec<f32>,
}

/// Buffers for one batch size.
#[derive(Debug, Clone)]
pub struct ConvWorkspace {
    batch_cap: usize,
    /// The input, channel-major `[C, B, H, W]`.
    x0: Vec<f32>,
    /// Per layer, the im2col matrix `[c_in k k, B H' W']`.
    cols: Vec<Vec<f32>>,
    /// Per layer, the output `[c_out, B H' W']`, after ReLU (the last layer: the softmax
    /// probabilities with the spatial soft-argmax, the ReLU output otherwise).
    outs: Vec<Vec<f32>>,
    /// The features `[B, flat]`.
    feat: Vec<f32>,
    delta: Vec<f32>,
    d_col: Vec<f32>,
    /// Pixel-centre coordinates of the last map, `[H' W']` each.
    xs: Vec<f32>,
    ys: Vec<f32>,
}

impl ConvWorkspace {
    /// Largest batch this workspace holds.
    pub fn batch_cap(&self) -> usize {
        self.batch_cap
    }

    /// The last forward pass's features (the first `batch * output_size` values).
    pub fn features(&self) -> &[f32] {
        &self.feat
    }
}

impl ConvStack {
    /// Weights and biases `U(-1/sqrt(c_in k k), 1/sqrt(c_in k k))`, layer by layer, `W` then `b`:
    /// the same draws as [`crate::burn_nets::ConvEncoder::init`]'s conv layers.
    pub fn new(config: &ConvEncoderConfig, rng: &mut impl Rng) -> Result<Self> {
        let mut me = Self::zeros(config)?;
        for s in me.layers.clone() {
            let bound = 1.0 / (s.patch() as f32).sqrt();
            for p in &mut me.params[s.w_off..s.b_off + s.c_out] {
                *p = rng.random_range(-bound..=bound);
            }
        }
        Ok(me)
    }

    /// The stack for `config` with all parameters zero.
    pub fn zeros(config: &ConvEncoderConfig) -> Result<Self> {
        config.validate("encoder")?;
        let sizes = config.spatial_sizes();
        let (mut c_in, mut h_in, mut w_in, mut off) = (config.channels, config.height, config.width, 0);
        let mut layers = Vec::new();
        for (i, &(h_out, w_out)) in sizes.iter().enumerate() {
            let (c_out, k) = (config.conv_channels[i], config.kernels[i]);
            let s = ConvShape {
                c_in,
                c_out,
                k,
                stride: config.strides[i],
                h_in,
                w_in,
                h_out,
                w_out,
                w_off: off,
                b_off: off + c_out * c_in * k * k,
            };
            off = s.b_off + c_out;
            layers.push(s);
            (c_in, h_in, w_in) = (c_out, h_out, w_out);
        }
        Ok(Self {
            layers,
            spatial_softmax: config.spatial_softmax,
            params: vec![0.0; off],
        })
    }

    /// Layer shapes and offsets.
    pub fn layers(&self) -> &[ConvShape] {
        &self.layers
    }

    /// Pixels per input image stack, `C H W`.
    pub fn input_size(&self) -> usize {
        let s = self.layers[0];
        s.c_in * s.h_in * s.w_in
    }

    /// Width of the output: `2 C` keypoints with the soft-argmax, `C H' W'` otherwise.
    pub fn output_size(&self) -> usize {
        let s = self.layers[self.layers.len() - 1];
        if self.spatial_softmax {
            2 * s.c_out
        } else {
            s.c_out * s.hw_out()
        }
    }

    /// A workspace for batches of up to `batch_cap` images.
    pub fn workspace(&self, batch_cap: usize) -> ConvWorkspace {
        let last = self.layers[self.layers.len() - 1];
        let (xs, ys) = keypoint_grids(last.h_out, last.w_out);
        let max_col = self.layers.iter().map(|s| s.patch() * s.hw_out()).max().unwrap_or(0);
        let max_map = self
            .layers
            .iter()
            .map(|s| (s.c_in * s.h_in * s.w_in).max(s.c_out * s.hw_out()))
            .max()
            .unwrap_or(0);
        ConvWorkspace {
            batch_cap,
            x0: vec![0.0; batch_cap * self.input_size()],
            cols: self
                .layers
                .iter()
                .map(|s| vec![0.0; batch_cap * s.patch() * s.hw_out()])
                .collect(),
            outs: self
                .layers
                .iter()
                .map(|s| vec![0.0; batch_cap * s.c_out * s.hw_out()])
                .collect(),
            feat: vec![0.0; batch_cap * self.output_size()],
            delta: vec![0.0; batch_cap * max_map],
            d_col: vec![0.0; batch_cap * max_col],
            xs,
            ys,
        }
    }

    /// Forward pass of `batch` images, image `b` being the first `C H W` values of
    /// `x[b * row_stride..]` (observation rows whose pixels come first). Returns the features
    /// `[batch, output_size]`: `[x_1..x_C, y_1..y_C]` per row with the soft-argmax (as burn's
    /// encoder), the flattened `[C, H', W']` map otherwise.
    pub fn forward<'w>(&self, x: &[f32], row_stride: usize, batch: usize, ws: &'w mut ConvWorkspace) -> &'w [f32] {
        assert!(
            batch <= ws.batch_cap,
            "batch {batch} exceeds workspace capacity {}",
            ws.batch_cap
        );
        let n_in = self.input_size();
        assert!(
            row_stride >= n_in && x.len() >= (batch - 1) * row_stride + n_in,
            "forward: input rows too short"
        );
        let first = self.layers[0];
        let plane = first.h_in * first.w_in;
        // [B, C, H, W] rows -> [C, B, H, W]
        for b in 0..batch {
            let img = &x[b * row_stride..b * row_stride + n_in];
            for c in 0..first.c_in {
                ws.x0[(c * batch + b) * plane..(c * batch + b + 1) * plane]
                    .copy_from_slice(&img[c * plane..(c + 1) * plane]);
            }
        }
        let n_layers = self.layers.len();
        for (l, s) in self.layers.iter().enumerate() {
            let n = batch * s.hw_out();
            let (done, rest) = ws.outs.split_at_mut(l);
            let input: &[f32] = if l == 0 { &ws.x0 } else { &done[l - 1] };
            let col = &mut ws.cols[l][..s.patch() * n];
            im2col(s, input, batch, col);
            let y = &mut rest[0][..s.c_out * n];
            let (w, bias) = (&self.params[s.w_off..s.b_off], &self.params[s.b_off..s.b_off + s.c_out]);
            // y = W col + b                                   // [c_out, B H' W']
            gemm(s.c_out, s.patch(), n, 1.0, w, false, col, false, 0.0, y);
            let relu = l + 1 < n_layers || !self.spatial_softmax;
            for (row, &bc) in y.chunks_exact_mut(n).zip(bias) {
                if relu {
                    row.iter_mut().for_each(|v| *v = (*v + bc).max(0.0));
                } else {
                    row.iter_mut().for_each(|v| *v += bc);
                }
            }
        }
        let s = self.layers[n_layers - 1];
        let (hw, c) = (s.hw_out(), s.c_out);
        let out = &mut ws.outs[n_layers - 1];
        let feat = &mut ws.feat[..batch * self.output_size()];
        if self.spatial_softmax {
            // softmax over each channel's pixels (kept in `out`), then the expected position
            for ch in 0..c {
                for b in 0..batch {
                    let p = &mut out[(ch * batch + b) * hw..(ch * batch + b + 1) * hw];
                    let max = p.iter().copied().fold(f32::NEG_INFINITY, f32::max);
                    let mut sum = 0.0f32;
                    p.iter_mut().for_each(|v| {
                        *v = (*v - max).exp();
                        sum += *v;
                    });
                    let inv = 1.0 / sum;
                    let (mut kx, mut ky) = (0.0f32, 0.0f32);
                    for ((v, &gx), &gy) in p.iter_mut().zip(&ws.xs).zip(&ws.ys) {
                        *v *= inv;
                        kx += *v * gx;
                        ky += *v * gy;
                    }
                    feat[b * 2 * c + ch] = kx;
                    feat[b * 2 * c + c + ch] = ky;
                }
            }
        } else {
            for ch in 0..c {
                for b in 0..batch {
                    feat[b * c * hw + ch * hw..b * c * hw + (ch + 1) * hw]
                        .copy_from_slice(&out[(ch * batch + b) * hw..(ch * batch + b + 1) * hw]);
                }
            }
        }
        feat
    }

    /// Backward pass after [`ConvStack::forward`] on the same batch: `d_feat` is dL/d(features),
    /// `[batch, output_size]`; writes dL/d(params) into `grads` (overwriting). The input's
    /// gradient is not computed (pixels are not learned).
    pub fn backward(&self, batch: usize, ws: &mut ConvWorkspace, d_feat: &[f32], grads: &mut [f32]) {
        assert_eq!(
            d_feat.len(),
            batch * self.output_size(),
            "backward: d_feat is not [batch, out]"
        );
        assert_eq!(grads.len(), self.params.len(), "backward: grads has the wrong length");
        let n_layers = self.layers.len();
        let s = self.layers[n_layers - 1];
        let (hw, c) = (s.hw_out(), s.c_out);
        let ConvWorkspace {
            outs,
            cols,
            delta,
            d_col,
            xs,
            ys,
            ..
        } = ws;
        // delta = dL/d(last layer's pre-activation), [c_out, B H' W']
        let dz = &mut delta[..c * batch * hw];
        let last = &outs[n_layers - 1];
        if self.spatial_softmax {
            for ch in 0..c {
                for b in 0..batch {
                    let (dkx, dky) = (d_feat[b * 2 * c + ch], d_feat[b * 2 * c + c + ch]);
                    let r = (ch * batch + b) * hw..(ch * batch + b + 1) * hw;
                    let p = &last[r.clone()];
                    let d = &mut dz[r];
                    // dL/dp_i = dkx x_i + dky y_i; through the softmax: p_i (dp_i - sum_j p_j dp_j)
                    let mut dot = 0.0f32;
                    for (((dv, &pv), &gx), &gy) in d.iter_mut().zip(p).zip(xs.iter()).zip(ys.iter()) {
                        *dv = dkx * gx + dky * gy;
                        dot += pv * *dv;
                    }
                    d.iter_mut().zip(p).for_each(|(dv, &pv)| *dv = pv * (*dv - dot));
                }
            }
        } else {
            for ch in 0..c {
                for b in 0..batch {
                    let r = (ch * batch + b) * hw..(ch * batch + b + 1) * hw;
                    let src = &d_feat[b * c * hw + ch * hw..b * c * hw + (ch + 1) * hw];
                    for ((dv, &g), &y) in dz[r.clone()].iter_mut().zip(src).zip(&last[r]) {
                        *dv = if y > 0.0 { g } else { 0.0 };
                    }
                }
            }
        }
        for l in (0..n_layers).rev() {
            let s = self.layers[l];
            let n = batch * s.hw_out();
            let dz = &delta[..s.c_out * n];
            let col = &cols[l][..s.patch() * n];
            let (gw, gb) = grads[s.w_off..s.b_off + s.c_out].split_at_mut(s.b_off - s.w_off);
            // dW = dz col^T                                   // [c_out, c_in k k]
            gemm(s.c_out, n, s.patch(), 1.0, dz, false, col, true, 0.0, gw);
            // db = row sums of dz
            for (g, row) in gb.iter_mut().zip(dz.chunks_exact(n)) {
                *g = row.iter().sum();
            }
            if l == 0 {
                break;
            }
            // d col = W^T dz, then scattered back onto the input map and through its ReLU
            let dc = &mut d_col[..s.patch() * n];
            gemm(
                s.patch(),
                s.c_out,
                n,
                1.0,
                &self.params[s.w_off..s.b_off],
                true,
                dz,
                false,
                0.0,
                dc,
            );
            let d_in = &mut delta[..s.c_in * batch * s.h_in * s.w_in];
            col2im(&s, dc, batch, d_in);
            let y = &outs[l - 1][..d_in.len()];
            d_in.iter_mut()
                .zip(y)
                .for_each(|(d, &y)| *d = if y > 0.0 { *d } else { 0.0 });
        }
    }
}

/// `col[(c k + i) k + j, b H' W' + oy W' + ox] = input[c, b, oy s + i, ox s + j]`.
fn im2col(s: &ConvShape, input: &[f32], batch: usize, col: &mut [f32]) {
    let (hw_in, hw_out) = (s.h_in * s.w_in, s.hw_out());
    let n = batch * hw_out;
    for c in 0..s.c_in {
        for i in 0..s.k {
            for j in 0..s.k {
                let row = &mut col[((c * s.k + i) * s.k + j) * n..][..n];
                for b in 0..batch {
                    let plane = &input[(c * batch + b) * hw_in..][..hw_in];
                    for oy in 0..s.h_out {
                        let src = &plane[(oy * s.stride + i) * s.w_in + j..];
                        let dst = &mut row[b * hw_out + oy * s.w_out..][..s.w_out];
                        if s.stride == 1 {
                            dst.copy_from_slice(&src[..s.w_out]);
                        } else {
                            dst.iter_mut().enumerate().for_each(|(ox, d)| *d = src[ox * s.stride]);
                        }
                    }
                }
            }
        }
    }
}

/// The adjoint of [`im2col`]: `input` (zeroed first) accumulates every patch entry.
fn col2im(s: &ConvShape, col: &[f32], batch: usize, input: &mut [f32]) {
    let (hw_in, hw_out) = (s.h_in * s.w_in, s.hw_out());
    let n = batch * hw_out;
    input.fill(0.0);
    for c in 0..s.c_in {
        for i in 0..s.k {
            for j in 0..s.k {
                let row = &col[((c * s.k + i) * s.k + j) * n..][..n];
                for b in 0..batch {
                    let plane = &mut input[(c * batch + b) * hw_in..][..hw_in];
                    for oy in 0..s.h_out {
                        let dst = &mut plane[(oy * s.stride + i) * s.w_in + j..];
                        let src = &row[b * hw_out + oy * s.w_out..][..s.w_out];
                        for (ox, &v) in src.iter().enumerate() {
                            dst[ox * s.stride] += v;
                        }
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    fn config(spatial_softmax: bool) -> ConvEncoderConfig {
        ConvEncoderConfig {
            channels: 2,
            height: 11,
            width: 9,
            conv_channels: vec![3, 4],
            kernels: vec![3, 2],
            strides: vec![2, 1],
            features: 5,
            spatial_softmax,
        }
    }

    /// Every parameter's gradient against central finite differences, with the soft-argmax
    /// (smooth; the flattened ReLU output is checked against burn's autodiff in
    /// `tests/conv_fast_path.rs`, finite differences being spoilt by its kinks).
    #[test]
    fn backward_matches_finite_differences() {
        for soft in [true] {
            let cfg = config(soft);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
            let mut net = ConvStack::new(&cfg, &mut rng).unwrap();
            let (batch, stride) = (3, cfg.pixels() + 2);
            let x: Vec<f32> = (0..batch * stride).map(|_| rng.random_range(0.0..1.0)).collect();
            let w: Vec<f32> = (0..batch * net.output_size())
                .map(|_| rng.random_range(-1.0..1.0))
                .collect();
            let mut ws = net.workspace(batch);
            let loss = |net: &ConvStack, ws: &mut ConvWorkspace| -> f64 {
                let f = net.forward(&x, stride, batch, ws);
                f.iter().zip(&w).map(|(a, b)| (a * b) as f64).sum()
            };
            loss(&net, &mut ws);
            let mut grads = vec![0.0; net.params.len()];
            net.backward(batch, &mut ws, &w, &mut grads);
            let h = 1e-3f32;
            for (i, &g) in grads.iter().enumerate() {
                let p = net.params[i];
                net.params[i] = p + h;
                let up = loss(&net, &mut ws);
                net.params[i] = p - h;
                let down = loss(&net, &mut ws);
                net.params[i] = p;
                let fd = (up - down) / (2.0 * h as f64);
                assert!(
                    (fd - g as f64).abs() < 3e-3 * (1.0 + fd.abs()),
                    "soft-argmax {soft}, param {i}: fd {fd} vs {g}"
                );
            }
            assert!(grads.iter().any(|&g| g != 0.0));
        }
    }

    /// col2im is im2col's adjoint: <im2col(x), y> = <x, col2im(y)>.
    #[test]
    fn col2im_is_the_adjoint_of_im2col() {
        let net = ConvStack::zeros(&config(true)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
        for s in net.layers() {
            let batch = 2;
            let n_in = s.c_in * batch * s.h_in * s.w_in;
            let n_col = s.patch() * batch * s.hw_out();
            let x: Vec<f32> = (0..n_in).map(|_| rng.random_range(-1.0..1.0)).collect();
            let y: Vec<f32> = (0..n_col).map(|_| rng.random_range(-1.0..1.0)).collect();
            let mut cx = vec![0.0; n_col];
            im2col(s, &x, batch, &mut cx);
            let mut ay = vec![0.0; n_in];
            col2im(s, &y, batch, &mut ay);
            let lhs: f64 = cx.iter().zip(&y).map(|(a, b)| (a * b) as f64).sum();
            let rhs: f64 = x.iter().zip(&ay).map(|(a, b)| (a * b) as f64).sum();
            assert!((lhs - rhs).abs() < 1e-4 * (1.0 + lhs.abs()), "{lhs} vs {rhs}");
        }
    }
}

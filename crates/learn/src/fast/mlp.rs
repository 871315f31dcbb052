//! A fully-connected network with hand-written forward and backward passes on a GEMM, f32,
//! preallocated workspaces: no allocation per call once the workspace exists.
//!
//! Parameters live in one flat vector, layer after layer: `W_l` as `[in, out]` row-major (the
//! same layout as burn's `Linear`, `y = x W + b`), then `b_l` as `[out]`. One flat vector makes
//! Adam, the soft update and saving single loops.

use rand::Rng;
use serde::{Deserialize, Serialize};

use super::gemm::gemm;
use crate::activation::Activation;
use crate::error::{Result, invalid};

/// Configuration of a multi-layer perceptron, shared by the fast path ([`FastMlp`]) and the burn
/// path ([`crate::burn_nets::BurnMlp`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MlpConfig {
    /// Layer widths, input first, output last (default: the paper's stage-3 actor,
    /// 18 -> 200 -> 150 -> 7, Section II.C).
    pub sizes: Vec<usize>,
    /// Activation of the hidden layers (default ReLU; the paper does not say, ReLU is DDPG's
    /// usual choice, Lillicrap et al. 2016).
    pub hidden: Activation,
    /// Activation of the output layer (default identity: the actor's last layer is linear and
    /// inverting gradients bound it).
    pub output: Activation,
    /// Half-width of the uniform initialisation of the last layer; `None` uses the fan-in rule
    /// of the other layers (default `Some(3e-3)`, as Lillicrap et al. 2016: outputs start near
    /// zero so that early Q-values and actions are small).
    pub final_layer_bound: Option<f32>,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self {
            sizes: vec![18, 200, 150, 7],
            hidden: Activation::Relu,
            output: Activation::Identity,
            final_layer_bound: Some(3e-3),
        }
    }
}

impl MlpConfig {
    /// A config with the given sizes and activations, fan-in initialisation everywhere.
    pub fn new(sizes: Vec<usize>, hidden: Activation, output: Activation) -> Self {
        Self {
            sizes,
            hidden,
            output,
            final_layer_bound: None,
        }
    }

    /// Checks that there are at least two sizes, none zero, and a positive final bound.
    pub fn validate(&self, field: &str) -> Result<()> {
        if self.sizes.len() < 2 {
            return Err(invalid(
                &format!("{field}.sizes"),
                "needs at least input and output sizes",
            ));
        }
        if let Some(i) = self.sizes.iter().position(|&s| s == 0) {
            return Err(invalid(&format!("{field}.sizes[{i}]"), "layer width must be positive"));
        }
        if let Some(b) = self.final_layer_bound
            && !(b > 0.0 && b.is_finite())
        {
            return Err(invalid(
                &format!("{field}.final_layer_bound"),
                "must be positive and finite",
            ));
        }
        Ok(())
    }

    /// Input width.
    pub fn input(&self) -> usize {
        self.sizes[0]
    }

    /// Output width.
    pub fn output_size(&self) -> usize {
        *self.sizes.last().expect("validated: at least two sizes")
    }

    /// Number of parameters (weights and biases).
    pub fn n_params(&self) -> usize {
        self.sizes.windows(2).map(|w| w[0] * w[1] + w[1]).sum()
    }
}

/// Shape of one layer inside the flat parameter vector.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LayerShape {
    /// Input width.
    pub inp: usize,
    /// Output width.
    pub out: usize,
    /// Offset of `W` (`[inp, out]` row-major).
    pub w_off: usize,
    /// Offset of `b` (`[out]`).
    pub b_off: usize,
}

/// An MLP with flat parameters; forward and backward write into a [`MlpWorkspace`].
#[derive(Debug, Clone, PartialEq)]
pub struct FastMlp {
    config: MlpConfig,
    layers: Vec<LayerShape>,
    /// All weights and biases, layer after layer (see the module docs for the layout).
    pub params: Vec<f32>,
}

/// Buffers for one batch size: post-activations of every layer and two gradient buffers.
#[derive(Debug, Clone)]
pub struct MlpWorkspace {
    batch_cap: usize,
    /// `outs[l]` is `[batch, out_l]`, the output of layer `l` after its activation.
    outs: Vec<Vec<f32>>,
    delta: Vec<f32>,
    delta2: Vec<f32>,
}

impl MlpWorkspace {
    /// Largest batch this workspace holds.
    pub fn batch_cap(&self) -> usize {
        self.batch_cap
    }
}

fn layer_shapes(sizes: &[usize]) -> Vec<LayerShape> {
    let mut off = 0;
    sizes
        .windows(2)
        .map(|w| {
            let s = LayerShape {
                inp: w[0],
                out: w[1],
                w_off: off,
                b_off: off + w[0] * w[1],
            };
            off += w[0] * w[1] + w[1];
            s
        })
        .collect()
}

impl FastMlp {
    /// Initialises weights and biases with `U(-1/sqrt(in), 1/sqrt(in))` (PyTorch's and burn's
    /// default rule), the last layer with `U(-final_layer_bound, final_layer_bound)` when set.
    /// Draw order: layer by layer, `W` row-major then `b`.
    pub fn new(config: &MlpConfig, rng: &mut impl Rng) -> Result<Self> {
        config.validate("mlp")?;
        let layers = layer_shapes(&config.sizes);
        let mut params = Vec::with_capacity(config.n_params());
        let n_layers = layers.len();
        for (l, s) in layers.iter().enumerate() {
            let bound = match config.final_layer_bound {
                Some(b) if l + 1 == n_layers => b,
                _ => 1.0 / (s.inp as f32).sqrt(),
            };
            for _ in 0..s.inp * s.out + s.out {
                params.push(rng.random_range(-bound..=bound));
            }
        }
        Ok(Self {
            config: config.clone(),
            layers,
            params,
        })
    }

    /// Builds a network from given parameters (flat layout, see the module docs).
    pub fn from_params(config: &MlpConfig, params: Vec<f32>) -> Result<Self> {
        config.validate("mlp")?;
        crate::error::check_len("mlp parameters", config.n_params(), params.len())?;
        Ok(Self {
            config: config.clone(),
            layers: layer_shapes(&config.sizes),
            params,
        })
    }

    /// The config this network was built from.
    pub fn config(&self) -> &MlpConfig {
        &self.config
    }

    /// Layer shapes and offsets.
    pub fn layers(&self) -> &[LayerShape] {
        &self.layers
    }

    /// Input width.
    pub fn input_size(&self) -> usize {
        self.config.input()
    }

    /// Output width.
    pub fn output_size(&self) -> usize {
        self.config.output_size()
    }

    /// `(W, b)` of layer `l`.
    pub fn layer_params(&self, l: usize) -> (&[f32], &[f32]) {
        let s = self.layers[l];
        (&self.params[s.w_off..s.b_off], &self.params[s.b_off..s.b_off + s.out])
    }

    /// A workspace for batches of up to `batch_cap` rows.
    pub fn workspace(&self, batch_cap: usize) -> MlpWorkspace {
        let max_w = self.config.sizes.iter().copied().max().expect("validated sizes");
        MlpWorkspace {
            batch_cap,
            outs: self.layers.iter().map(|s| vec![0.0; batch_cap * s.out]).collect(),
            delta: vec![0.0; batch_cap * max_w],
            delta2: vec![0.0; batch_cap * max_w],
        }
    }

    /// Forward pass of `batch` rows of `x` (`[batch, in]`); returns the output `[batch, out]`,
    /// which lives in the workspace until the next call. Keeps every layer's output for
    /// [`FastMlp::backward`].
    pub fn forward<'w>(&self, x: &[f32], batch: usize, ws: &'w mut MlpWorkspace) -> &'w [f32] {
        assert!(
            batch <= ws.batch_cap,
            "batch {batch} exceeds workspace capacity {}",
            ws.batch_cap
        );
        assert_eq!(x.len(), batch * self.input_size(), "forward: input is not [batch, in]");
        let n_layers = self.layers.len();
        for (l, s) in self.layers.iter().enumerate() {
            let (prev, rest) = ws.outs.split_at_mut(l);
            let input: &[f32] = if l == 0 { x } else { &prev[l - 1][..batch * s.inp] };
            let y = &mut rest[0][..batch * s.out];
            let (w, b) = (&self.params[s.w_off..s.b_off], &self.params[s.b_off..s.b_off + s.out]);
            // y = act(x W + b)                              // [batch, out]
            gemm(batch, s.inp, s.out, 1.0, input, false, w, false, 0.0, y);
            let act = if l + 1 == n_layers {
                self.config.output
            } else {
                self.config.hidden
            };
            act.apply_bias(y, b);
        }
        &ws.outs[n_layers - 1][..batch * self.output_size()]
    }

    /// The last forward pass's output, `[batch, out]`.
    pub fn output<'w>(&self, batch: usize, ws: &'w MlpWorkspace) -> &'w [f32] {
        &ws.outs[self.layers.len() - 1][..batch * self.output_size()]
    }

    /// Backward pass after [`FastMlp::forward`] on the same `x`: `d_out` is dL/d(output),
    /// `[batch, out]`. Writes dL/d(params) into `grads` (overwriting) when given, and
    /// dL/dx (`[batch, in]`) into `d_x` when given. Skipping `grads` skips the weight-gradient
    /// GEMMs (the actor step only needs dQ/da from the critic).
    pub fn backward(
        &self,
        x: &[f32],
        batch: usize,
        ws: &mut MlpWorkspace,
        d_out: &[f32],
        mut grads: Option<&mut [f32]>,
        d_x: Option<&mut [f32]>,
    ) {
        let n_layers = self.layers.len();
        assert_eq!(
            d_out.len(),
            batch * self.output_size(),
            "backward: d_out is not [batch, out]"
        );
        if let Some(g) = grads.as_deref() {
            assert_eq!(g.len(), self.params.len(), "backward: grads has the wrong length");
        }
        let MlpWorkspace {
            outs, delta, delta2, ..
        } = ws;
        let last = self.layers[n_layers - 1];
        // delta = dL/dz of the last layer = d_out * act'(y)      // [batch, out]
        delta[..batch * last.out].copy_from_slice(d_out);
        self.config
            .output
            .backprop(&outs[n_layers - 1][..batch * last.out], &mut delta[..batch * last.out]);
        let mut d_x = d_x;
        for l in (0..n_layers).rev() {
            let s = self.layers[l];
            let input: &[f32] = if l == 0 { x } else { &outs[l - 1][..batch * s.inp] };
            let dz = &delta[..batch * s.out];
            if let Some(g) = grads.as_deref_mut() {
                let (gw, gb) = g[s.w_off..s.b_off + s.out].split_at_mut(s.inp * s.out);
                // dW = x^T dz                                 // [in, out]
                gemm(s.inp, batch, s.out, 1.0, input, true, dz, false, 0.0, gw);
                // db = sum over the batch of dz              // [out]
                gb.fill(0.0);
                for row in dz.chunks_exact(s.out) {
                    gb.iter_mut().zip(row).for_each(|(b, &d)| *b += d);
                }
            }
            let w = &self.params[s.w_off..s.b_off];
            if l > 0 {
                // dL/d(input) = dz W^T, then through the previous activation   // [batch, in]
                let dst = &mut delta2[..batch * s.inp];
                gemm(batch, s.out, s.inp, 1.0, dz, false, w, true, 0.0, dst);
                self.config.hidden.backprop(&outs[l - 1][..batch * s.inp], dst);
                std::mem::swap(delta, delta2);
            } else if let Some(dx) = d_x.as_deref_mut() {
                assert_eq!(dx.len(), batch * s.inp, "backward: d_x is not [batch, in]");
                gemm(batch, s.out, s.inp, 1.0, dz, false, w, true, 0.0, dx);
            }
        }
    }
}

/// Soft target update `theta' <- tau * theta + (1 - tau) * theta'` (Lillicrap et al. 2016,
/// the paper's Section II.A), element by element on flat parameters.
pub fn soft_update(target: &mut [f32], online: &[f32], tau: f32) {
    assert_eq!(
        target.len(),
        online.len(),
        "soft_update: parameter vectors differ in length"
    );
    let keep = 1.0 - tau;
    target
        .iter_mut()
        .zip(online)
        .for_each(|(t, &o)| *t = tau * o + keep * *t);
}

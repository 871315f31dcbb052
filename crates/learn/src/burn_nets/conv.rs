//! A small convolutional encoder for stereo images (2 channels, one per camera).

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::tensor::{Device, Tensor, TensorData, activation};
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::mlp::{linear_from, soft_linear, soft_param};
use crate::error::{Result, invalid};

/// Conv encoder: `conv_channels.len()` conv layers (ReLU), flattened, then a linear layer to
/// `features` (ReLU).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ConvEncoderConfig {
    /// Input channels (2: left and right camera, grey).
    pub channels: usize,
    /// Image height in pixels (default 64, the simulator's default camera).
    pub height: usize,
    /// Image width in pixels (default 64).
    pub width: usize,
    /// Output channels per conv layer (default 17, 32, 32; the paper's fixation CNNs are not
    /// described, ref. \[11\]). 17 rather than the usual 16: burn-flex sends convolutions with at
    /// most 4 input and 16 output channels to a direct "small channel" kernel that is slower
    /// here than its im2col + GEMM path; with 17 a whole conv DDPG update was about 13% faster.
    pub conv_channels: Vec<usize>,
    /// Kernel size per conv layer (default 5, 3, 3).
    pub kernels: Vec<usize>,
    /// Stride per conv layer (default 2, 2, 2: each halves the image, no padding).
    pub strides: Vec<usize>,
    /// Width of the feature vector (default 200).
    pub features: usize,
    /// Spatial soft-argmax after the last conv layer (Levine et al. 2016, "End-to-end training
    /// of deep visuomotor policies"): each of its channels becomes the expected image position
    /// (x, y in [-1, 1]) of its softmax over the pixels, so the linear layer reads `2 * C`
    /// keypoint coordinates instead of the flattened map. Default false.
    pub spatial_softmax: bool,
}

impl Default for ConvEncoderConfig {
    fn default() -> Self {
        Self {
            channels: 2,
            height: 64,
            width: 64,
            conv_channels: vec![17, 32, 32],
            kernels: vec![5, 3, 3],
            strides: vec![2, 2, 2],
            features: 200,
            spatial_softmax: false,
        }
    }
}

impl ConvEncoderConfig {
    /// The module for this config (see [`ConvEncoder::init`]).
    pub fn init(&self, rng: &mut impl Rng, device: &Device) -> Result<ConvEncoder> {
        ConvEncoder::init(self, rng, device)
    }

    /// Pixels per observation, `channels * height * width`.
    pub fn pixels(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// Spatial size after each conv layer (valid convolution).
    pub fn spatial_sizes(&self) -> Vec<(usize, usize)> {
        let (mut h, mut w) = (self.height, self.width);
        let mut out = Vec::new();
        for (&k, &s) in self.kernels.iter().zip(&self.strides) {
            h = if h >= k { (h - k) / s + 1 } else { 0 };
            w = if w >= k { (w - k) / s + 1 } else { 0 };
            out.push((h, w));
        }
        out
    }

    /// Width of the flattened conv output (`2 * C` keypoint coordinates with `spatial_softmax`).
    pub fn flat_size(&self) -> usize {
        let c = self.conv_channels.last().copied().unwrap_or(self.channels);
        if self.spatial_softmax {
            return match self.spatial_sizes().last() {
                Some(&(h, w)) if h * w > 0 => 2 * c,
                _ => 0,
            };
        }
        let (h, w) = self
            .spatial_sizes()
            .last()
            .copied()
            .unwrap_or((self.height, self.width));
        h * w * self.conv_channels.last().copied().unwrap_or(self.channels)
    }

    /// Range checks; the error names the field.
    pub fn validate(&self, field: &str) -> Result<()> {
        for (name, v) in [
            ("channels", self.channels),
            ("height", self.height),
            ("width", self.width),
            ("features", self.features),
        ] {
            if v == 0 {
                return Err(invalid(&format!("{field}.{name}"), "must be positive"));
            }
        }
        let n = self.conv_channels.len();
        if n == 0 {
            return Err(invalid(
                &format!("{field}.conv_channels"),
                "needs at least one conv layer",
            ));
        }
        if self.kernels.len() != n || self.strides.len() != n {
            return Err(invalid(
                &format!("{field}.kernels"),
                "conv_channels, kernels and strides need the same length",
            ));
        }
        for i in 0..n {
            if self.conv_channels[i] == 0 || self.kernels[i] == 0 || self.strides[i] == 0 {
                return Err(invalid(
                    &format!("{field}.conv_channels[{i}]"),
                    "channels, kernel and stride must be positive",
                ));
            }
        }
        if self.flat_size() == 0 {
            return Err(invalid(
                &format!("{field}.kernels"),
                "the image is too small for these kernels and strides",
            ));
        }
        Ok(())
    }
}

/// The encoder module: conv layers (ReLU), flatten, linear (ReLU).
#[derive(Module, Debug)]
pub struct ConvEncoder {
    /// Conv layers, valid padding.
    pub convs: Vec<Conv2d>,
    /// Flattened conv output -> features.
    pub fc: Linear,
    /// `[channels, height, width]` of the input.
    #[module(skip)]
    pub input_shape: [usize; 3],
    /// Spatial soft-argmax after the last conv layer (see [`ConvEncoderConfig::spatial_softmax`]).
    #[module(skip)]
    pub spatial_softmax: bool,
}

/// Pixel-centre coordinates in [-1, 1] of an `h x w` map, row-major: (x per pixel, y per pixel).
pub(crate) fn keypoint_grids(h: usize, w: usize) -> (Vec<f32>, Vec<f32>) {
    let coord = |i: usize, n: usize| {
        if n > 1 {
            2.0 * i as f32 / (n - 1) as f32 - 1.0
        } else {
            0.0
        }
    };
    let xs = (0..h * w).map(|k| coord(k % w, w)).collect();
    let ys = (0..h * w).map(|k| coord(k / w, h)).collect();
    (xs, ys)
}

fn uniform(n: usize, bound: f32, rng: &mut impl Rng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..=bound)).collect()
}

impl ConvEncoder {
    /// Weights and biases `U(-1/sqrt(fan_in), 1/sqrt(fan_in))`, drawn from `rng` layer by layer.
    pub fn init(config: &ConvEncoderConfig, rng: &mut impl Rng, device: &Device) -> Result<Self> {
        config.validate("encoder")?;
        let mut convs = Vec::new();
        let mut c_in = config.channels;
        for i in 0..config.conv_channels.len() {
            let (c_out, k, s) = (config.conv_channels[i], config.kernels[i], config.strides[i]);
            let mut conv = Conv2dConfig::new([c_in, c_out], [k, k])
                .with_stride([s, s])
                .init(device);
            let bound = 1.0 / ((c_in * k * k) as f32).sqrt();
            let w = uniform(c_out * c_in * k * k, bound, rng);
            let b = uniform(c_out, bound, rng);
            conv.weight = Param::from_tensor(Tensor::<4>::from_data(TensorData::new(w, [c_out, c_in, k, k]), device));
            conv.bias = Some(Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(b, [c_out]),
                device,
            )));
            convs.push(conv);
            c_in = c_out;
        }
        let flat = config.flat_size();
        let bound = 1.0 / (flat as f32).sqrt();
        let w = uniform(flat * config.features, bound, rng);
        let b = uniform(config.features, bound, rng);
        let fc = linear_from(&w, &b, flat, config.features, device);
        Ok(Self {
            convs,
            fc,
            input_shape: [config.channels, config.height, config.width],
            spatial_softmax: config.spatial_softmax,
        })
    }

    /// `images: [batch, channels, height, width]` -> `[batch, features]`.
    pub fn forward(&self, images: Tensor<4>) -> Tensor<2> {
        activation::relu(self.fc.forward(self.conv_features(images))) // [batch, features]
    }

    /// The conv part: `[batch, flat]`, the flattened last map or, with `spatial_softmax`, the
    /// keypoints `[x_1..x_C, y_1..y_C]` in [-1, 1].
    pub fn conv_features(&self, images: Tensor<4>) -> Tensor<2> {
        let batch = images.dims()[0];
        let device = images.device();
        let mut x = images;
        let last = self.convs.len() - 1;
        for (i, conv) in self.convs.iter().enumerate() {
            x = conv.forward(x); // [batch, c_out, h', w']
            if i < last || !self.spatial_softmax {
                x = activation::relu(x);
            }
        }
        if self.spatial_softmax {
            let [_, c, h, w] = x.dims();
            // softmax over each channel's pixels, then the expected pixel position
            let p = activation::softmax(x.reshape([batch, c, h * w]), 2); // [batch, c, h*w]
            let (xs, ys) = keypoint_grids(h, w);
            let xs = Tensor::<3>::from_data(TensorData::new(xs, [1, 1, h * w]), &device);
            let ys = Tensor::<3>::from_data(TensorData::new(ys, [1, 1, h * w]), &device);
            let kx = (p.clone() * xs).sum_dim(2); // [batch, c, 1]
            let ky = (p * ys).sum_dim(2);
            Tensor::cat(vec![kx, ky], 1).reshape([batch as i64, -1]) // [batch, 2c]
        } else {
            x.reshape([batch as i64, -1]) // [batch, flat]
        }
    }

    /// Soft update (returns the new target).
    pub fn soft_update(self, online: &Self, tau: f32) -> Self {
        let convs = self
            .convs
            .into_iter()
            .zip(&online.convs)
            .map(|(mut t, o)| {
                t.weight = soft_param(t.weight, &o.weight, tau);
                t.bias = match (t.bias, &o.bias) {
                    (Some(tb), Some(ob)) => Some(soft_param(tb, ob, tau)),
                    (tb, _) => tb,
                };
                t
            })
            .collect();
        Self {
            convs,
            fc: soft_linear(self.fc, &online.fc, tau),
            input_shape: self.input_shape,
            spatial_softmax: self.spatial_softmax,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One 1x1 conv with a large weight: the soft-argmax is the position of the one bright pixel.
    #[test]
    fn spatial_softmax_finds_the_bright_pixel() {
        let device = Device::default();
        let config = ConvEncoderConfig {
            channels: 1,
            height: 9,
            width: 13,
            conv_channels: vec![1],
            kernels: vec![1],
            strides: vec![1],
            features: 4,
            spatial_softmax: true,
        };
        assert_eq!(config.flat_size(), 2);
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
        let mut enc = ConvEncoder::init(&config, &mut rng, &device).unwrap();
        enc.convs[0].weight = Param::from_tensor(Tensor::<4>::from_data(
            TensorData::new(vec![40.0f32], [1, 1, 1, 1]),
            &device,
        ));
        for (i, j) in [(0usize, 0usize), (12, 8), (6, 4), (3, 7)] {
            let mut img = vec![0.0f32; 9 * 13];
            img[j * 13 + i] = 1.0;
            let x = Tensor::<4>::from_data(TensorData::new(img, [1, 1, 9, 13]), &device);
            let k: Vec<f32> = enc.conv_features(x).into_data().try_to_vec::<f32>().unwrap();
            let want = [2.0 * i as f32 / 12.0 - 1.0, 2.0 * j as f32 / 8.0 - 1.0];
            assert!(
                (k[0] - want[0]).abs() < 1e-3 && (k[1] - want[1]).abs() < 1e-3,
                "{k:?} vs {want:?} at ({i}, {j})"
            );
        }
    }
}

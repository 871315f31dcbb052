//! A convolutional autoencoder for the perception of the fixation stages (ref. \[11\]): trained
//! with MSE on views without the object, its per-pixel reconstruction error is the anomaly map
//! whose centroid locates the object.

use std::collections::HashMap;
use std::path::Path;

use burn::module::{Module, Param, ParamId};
use burn::nn::PaddingConfig2d;
use burn::nn::conv::{Conv2d, Conv2dConfig, ConvTranspose2d, ConvTranspose2dConfig};
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Bytes, Device, Tensor, TensorData, activation};
use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use super::DeviceKind;
use super::mlp::values;
use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::error::{LearnError, Result, check_len, invalid};
use crate::fast::AdamConfig;

/// Autoencoder: `conv_channels.len()` stride-2 convolutions (kernel 4, padding 1: each halves
/// the image), then as many stride-2 transposed convolutions back, sigmoid output.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AutoencoderConfig {
    /// Image channels (default 1: one grey camera image at a time).
    pub channels: usize,
    /// Image height (default 64, the simulator's default camera; must divide by
    /// `2^conv_channels.len()`).
    pub height: usize,
    /// Image width (default 64).
    pub width: usize,
    /// Channels of the encoder's layers (default 16, 32, 32: 64x64 -> 8x8 x 32; not given in
    /// the paper, a bottleneck small enough not to copy objects it never saw).
    pub conv_channels: Vec<usize>,
    /// Adam (default lr 1e-3).
    pub adam: AdamConfig,
    /// Mini-batch size of [`ConvAutoencoder::fit`] (default 32).
    pub batch_size: usize,
}

impl Default for AutoencoderConfig {
    fn default() -> Self {
        Self {
            channels: 1,
            height: 64,
            width: 64,
            conv_channels: vec![16, 32, 32],
            adam: AdamConfig::default(),
            batch_size: 32,
        }
    }
}

impl AutoencoderConfig {
    /// Values per image, `channels * height * width`.
    pub fn pixels(&self) -> usize {
        self.channels * self.height * self.width
    }

    /// Range checks; the error names the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("autoencoder.channels", self.channels),
            ("autoencoder.height", self.height),
            ("autoencoder.width", self.width),
            ("autoencoder.batch_size", self.batch_size),
        ] {
            if v == 0 {
                return Err(invalid(name, "must be positive"));
            }
        }
        if self.conv_channels.is_empty() || self.conv_channels.contains(&0) {
            return Err(invalid(
                "autoencoder.conv_channels",
                "needs at least one positive width",
            ));
        }
        let f = 1usize << self.conv_channels.len();
        if !self.height.is_multiple_of(f) || !self.width.is_multiple_of(f) {
            return Err(invalid(
                "autoencoder.height",
                format!("height and width must divide by {f} (one halving per conv layer)"),
            ));
        }
        self.adam.validate("autoencoder.adam")
    }
}

/// The autoencoder module.
#[derive(Module, Debug)]
pub struct AutoencoderNet {
    /// Encoder convolutions (ReLU).
    pub encoder: Vec<Conv2d>,
    /// Decoder transposed convolutions (ReLU, the last one sigmoid).
    pub decoder: Vec<ConvTranspose2d>,
}

impl AutoencoderNet {
    /// `images: [batch, c, h, w]` in [0, 1] -> reconstructions, same shape.
    pub fn forward(&self, images: Tensor<4>) -> Tensor<4> {
        let mut x = images;
        for conv in &self.encoder {
            x = activation::relu(conv.forward(x)); // [batch, c_l, h / 2^l, w / 2^l]
        }
        let n = self.decoder.len();
        for (i, deconv) in self.decoder.iter().enumerate() {
            x = deconv.forward(x); // twice the size
            x = if i + 1 == n {
                activation::sigmoid(x)
            } else {
                activation::relu(x)
            };
        }
        x
    }
}

fn uniform(n: usize, bound: f32, rng: &mut impl Rng) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..=bound)).collect()
}

/// The autoencoder, its Adam state and its device.
pub struct ConvAutoencoder {
    config: AutoencoderConfig,
    device: Device,
    /// The module.
    pub net: AutoencoderNet,
    optim: ModuleOptimizer,
    steps: u64,
}

impl ConvAutoencoder {
    /// Weights `U(-1/sqrt(fan_in), 1/sqrt(fan_in))` from `rng`, layer by layer.
    pub fn new(config: &AutoencoderConfig, device: DeviceKind, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        let device = device.autodiff_device();
        let mut widths = vec![config.channels];
        widths.extend(&config.conv_channels);
        let mut encoder = Vec::new();
        for w in widths.windows(2) {
            let (c_in, c_out) = (w[0], w[1]);
            let mut conv = Conv2dConfig::new([c_in, c_out], [4, 4])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(1, 1, 1, 1))
                .init(&device);
            let bound = 1.0 / ((c_in * 16) as f32).sqrt();
            conv.weight = Param::from_tensor(Tensor::<4>::from_data(
                TensorData::new(uniform(c_out * c_in * 16, bound, rng), [c_out, c_in, 4, 4]),
                &device,
            ));
            conv.bias = Some(Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(uniform(c_out, bound, rng), [c_out]),
                &device,
            )));
            encoder.push(conv);
        }
        let mut decoder = Vec::new();
        for w in widths.windows(2).rev() {
            let (c_out, c_in) = (w[0], w[1]);
            let mut deconv = ConvTranspose2dConfig::new([c_in, c_out], [4, 4])
                .with_stride([2, 2])
                .with_padding([1, 1])
                .init(&device);
            let bound = 1.0 / ((c_in * 16) as f32).sqrt();
            deconv.weight = Param::from_tensor(Tensor::<4>::from_data(
                TensorData::new(uniform(c_in * c_out * 16, bound, rng), [c_in, c_out, 4, 4]),
                &device,
            ));
            deconv.bias = Some(Param::from_tensor(Tensor::<1>::from_data(
                TensorData::new(uniform(c_out, bound, rng), [c_out]),
                &device,
            )));
            decoder.push(deconv);
        }
        Ok(Self {
            optim: adam(&config.adam),
            config: config.clone(),
            device,
            net: AutoencoderNet { encoder, decoder },
            steps: 0,
        })
    }

    /// The config.
    pub fn config(&self) -> &AutoencoderConfig {
        &self.config
    }

    /// Adam steps taken.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    fn images(&self, x: &[f32], n: usize) -> Result<Tensor<4>> {
        let c = &self.config;
        check_len("autoencoder images", n * c.pixels(), x.len())?;
        Ok(Tensor::from_data(
            TensorData::new(x.to_vec(), [n, c.channels, c.height, c.width]),
            &self.device,
        ))
    }

    /// One Adam step on `n` images (`[n, c, h, w]` row-major, values in [0, 1]); returns the
    /// MSE before the step.
    pub fn train_step(&mut self, x: &[f32], n: usize) -> Result<f32> {
        let x = self.images(x, n)?;
        let loss = (self.net.forward(x.clone()) - x.detach()).powi_scalar(2).mean(); // [1]
        let grads = GradientsParams::from_grads(loss.backward(), &self.net);
        let net = self.net.clone();
        self.net = self.optim.step(self.config.adam.lr as f64, net, grads);
        self.steps += 1;
        Ok(values(&loss.detach())[0])
    }

    /// `epochs` passes of shuffled mini-batches over `n` images; returns the last epoch's MSE.
    pub fn fit(&mut self, x: &[f32], n: usize, epochs: usize, rng: &mut impl Rng) -> Result<f32> {
        let p = self.config.pixels();
        check_len("autoencoder images", n * p, x.len())?;
        let bs = self.config.batch_size.min(n.max(1));
        let mut order: Vec<usize> = (0..n).collect();
        let mut xb = vec![0.0; bs * p];
        let mut last = 0.0;
        for _ in 0..epochs {
            order.shuffle(rng);
            let (mut sum, mut count) = (0.0f64, 0usize);
            for chunk in order.chunks(bs) {
                for (k, &i) in chunk.iter().enumerate() {
                    xb[k * p..(k + 1) * p].copy_from_slice(&x[i * p..(i + 1) * p]);
                }
                let m = chunk.len();
                sum += self.train_step(&xb[..m * p], m)? as f64 * m as f64;
                count += m;
            }
            last = (sum / count.max(1) as f64) as f32;
        }
        Ok(last)
    }

    /// Reconstructions of `n` images into `out` (same layout).
    pub fn reconstruct(&self, x: &[f32], n: usize, out: &mut [f32]) -> Result<()> {
        check_len("autoencoder output", n * self.config.pixels(), out.len())?;
        // on the plain device: an untracked forward leaves no autodiff graph behind (see
        // `BurnDdpg::act`)
        let c = &self.config;
        check_len("autoencoder images", n * c.pixels(), x.len())?;
        let plain = self.device.clone().without_autodiff();
        let images = Tensor::<4>::from_data(TensorData::new(x.to_vec(), [n, c.channels, c.height, c.width]), &plain);
        let y = self.net.valid().forward(images);
        out.copy_from_slice(&values(&y));
        Ok(())
    }

    /// The anomaly map: per-pixel squared reconstruction error, averaged over channels, into
    /// `out` (`[n, h, w]`).
    pub fn error_map(&self, x: &[f32], n: usize, out: &mut [f32]) -> Result<()> {
        let c = &self.config;
        let (hw, p) = (c.height * c.width, c.pixels());
        check_len("autoencoder error map", n * hw, out.len())?;
        let mut rec = vec![0.0; n * p];
        self.reconstruct(x, n, &mut rec)?;
        out.fill(0.0);
        for i in 0..n {
            for ch in 0..c.channels {
                let base = i * p + ch * hw;
                for (o, (r, v)) in out[i * hw..(i + 1) * hw]
                    .iter_mut()
                    .zip(rec[base..base + hw].iter().zip(&x[base..base + hw]))
                {
                    *o += (r - v) * (r - v) / c.channels as f32;
                }
            }
        }
        Ok(())
    }

    /// Saves weights (with their parameter ids) and the Adam state, atomically.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut saved: Vec<(String, Vec<usize>, Vec<f32>, u64)> = Vec::new();
        let mut push = |name: String, p: &Param<Tensor<4>>| {
            let v = p.val();
            saved.push((name, v.dims().to_vec(), values(&v), p.id.val()));
        };
        for (i, c) in self.net.encoder.iter().enumerate() {
            push(format!("encoder.{i}.weight"), &c.weight);
        }
        for (i, d) in self.net.decoder.iter().enumerate() {
            push(format!("decoder.{i}.weight"), &d.weight);
        }
        let mut push1 = |name: String, p: &Param<Tensor<1>>| {
            let v = p.val();
            saved.push((name, v.dims().to_vec(), values(&v), p.id.val()));
        };
        for (i, c) in self.net.encoder.iter().enumerate() {
            push1(
                format!("encoder.{i}.bias"),
                c.bias.as_ref().expect("conv layers have biases"),
            );
        }
        for (i, d) in self.net.decoder.iter().enumerate() {
            push1(
                format!("decoder.{i}.bias"),
                d.bias.as_ref().expect("deconv layers have biases"),
            );
        }
        let optim = self.optim.into_bytes().map_err(|e| LearnError::ConfigMismatch {
            path: path.to_path_buf(),
            reason: format!("cannot serialise the optimiser state: {e:?}"),
        })?;
        let optim = optim.to_vec();
        let mut meta: HashMap<String, String> = saved
            .iter()
            .map(|(n, _, _, id)| (format!("id.{n}"), id.to_string()))
            .collect();
        meta.insert("steps".into(), self.steps.to_string());
        meta.insert("optim.bytes".into(), optim.len().to_string());
        meta.insert("format".into(), "within-reach-learn autoencoder v1".into());
        let mut tensors: Vec<TensorOut<'_>> = saved
            .iter()
            .map(|(n, s, v, _)| TensorOut::F32(n.clone(), s.clone(), v))
            .collect();
        tensors.push(TensorOut::U8("optim".into(), vec![optim.len()], &optim));
        save_safetensors(path, tensors, meta)
    }

    /// Loads what [`ConvAutoencoder::save`] wrote for `config`; a missing or mis-shaped tensor
    /// is an error naming the file and the tensor.
    pub fn load(path: &Path, config: &AutoencoderConfig, device: DeviceKind) -> Result<Self> {
        let f = SafeFile::open(path)?;
        let meta = f.metadata();
        let mut me = Self::new(
            config,
            device,
            &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
        )?;
        let dev = me.device.clone();
        let id_of = |name: &str| -> Result<ParamId> {
            meta.get(&format!("id.{name}"))
                .and_then(|s| s.parse::<u64>().ok())
                .map(ParamId::from)
                .ok_or_else(|| LearnError::ConfigMismatch {
                    path: path.to_path_buf(),
                    reason: format!("no parameter id for `{name}`"),
                })
        };
        fn load<const D: usize>(
            f: &SafeFile,
            name: &str,
            p: &Param<Tensor<D>>,
            id: ParamId,
            dev: &Device,
        ) -> Result<Param<Tensor<D>>> {
            let shape: [usize; D] = p.val().dims();
            let v = f.read_f32(name, &shape)?;
            let mut q = Param::from_tensor(Tensor::<D>::from_data(TensorData::new(v, shape), dev));
            q.id = id;
            Ok(q)
        }
        for (i, c) in me.net.encoder.iter_mut().enumerate() {
            let (w, b) = (format!("encoder.{i}.weight"), format!("encoder.{i}.bias"));
            c.weight = load(&f, &w, &c.weight, id_of(&w)?, &dev)?;
            let bias = c.bias.as_ref().expect("conv layers have biases");
            c.bias = Some(load(&f, &b, bias, id_of(&b)?, &dev)?);
        }
        for (i, d) in me.net.decoder.iter_mut().enumerate() {
            let (w, b) = (format!("decoder.{i}.weight"), format!("decoder.{i}.bias"));
            d.weight = load(&f, &w, &d.weight, id_of(&w)?, &dev)?;
            let bias = d.bias.as_ref().expect("deconv layers have biases");
            d.bias = Some(load(&f, &b, bias, id_of(&b)?, &dev)?);
        }
        let n = f.meta_usize("optim.bytes")?;
        let bytes = f.read_u8("optim", &[n])?;
        me.optim = adam(&config.adam)
            .from_bytes(Bytes::from_bytes_vec(bytes))
            .map_err(|e| LearnError::ConfigMismatch {
                path: path.to_path_buf(),
                reason: format!("optimiser state: {e:?}"),
            })?;
        me.steps = f.meta_usize("steps")? as u64;
        Ok(me)
    }
}

fn adam(c: &AdamConfig) -> ModuleOptimizer {
    burn::optim::AdamConfig::new()
        .with_beta_1(c.beta1)
        .with_beta_2(c.beta2)
        .with_epsilon(c.eps)
        .with_weight_decay((c.weight_decay != 0.0).then(|| burn::optim::decay::WeightDecayConfig::new(c.weight_decay)))
        .init()
}

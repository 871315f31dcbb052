//! Supervised learning on fast-path MLPs: the regression f_eta (eq. 6, hand-eye map,
//! 7 -> 10 -> 5 -> 3) with mean squared error, and the classifier Re_alpha (reachability,
//! 3 -> 5 -> 5 -> 1) with a sigmoid and binary cross-entropy.

use std::collections::HashMap;
use std::path::Path;

use rand::Rng;
use rand::seq::SliceRandom;
use serde::{Deserialize, Serialize};

use crate::activation::{Activation, sigmoid};
use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::error::{Result, check_len, invalid};
use crate::fast::{Adam, AdamConfig, FastMlp, MlpConfig, MlpWorkspace};
use crate::mlp_ddpg::{push_mlp_tensors, read_mlp};

macro_rules! supervised_config {
    ($name:ident, $doc:literal, $sizes:expr, $sizes_doc:literal) => {
        #[doc = $doc]
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        #[serde(deny_unknown_fields, default)]
        pub struct $name {
            #[doc = $sizes_doc]
            pub sizes: Vec<usize>,
            /// Hidden activation (default tanh: the targets are smooth functions of joint
            /// angles; the paper does not say).
            pub hidden: Activation,
            /// Adam (default lr 1e-3, betas 0.9 / 0.999; the paper gives none).
            pub adam: AdamConfig,
            /// Mini-batch size of [`fit`](Regressor::fit) (default 64; not given in the paper).
            pub batch_size: usize,
        }

        impl Default for $name {
            fn default() -> Self {
                Self {
                    sizes: $sizes,
                    hidden: Activation::Tanh,
                    adam: AdamConfig::default(),
                    batch_size: 64,
                }
            }
        }

        impl $name {
            /// Range checks; the error names the field.
            pub fn validate(&self) -> Result<()> {
                self.mlp().validate("sizes")?;
                self.adam.validate("adam")?;
                if self.batch_size == 0 {
                    return Err(invalid("batch_size", "must be positive"));
                }
                Ok(())
            }
        }
    };
}

supervised_config!(
    RegressorConfig,
    "A regression MLP with MSE (default: f_eta, the hand-eye map of stage 2).",
    vec![7, 10, 5, 3],
    "Layer widths (f_eta, Section II.B: 7 -> 10 -> 5 -> 3)."
);
supervised_config!(
    ClassifierConfig,
    "A binary classifier MLP, sigmoid output, binary cross-entropy (default: Re_alpha).",
    vec![3, 5, 5, 1],
    "Layer widths (Re_alpha, Section II.C: 3 -> 5 -> 5 -> 1)."
);

impl RegressorConfig {
    /// The network: linear output.
    pub fn mlp(&self) -> MlpConfig {
        MlpConfig::new(self.sizes.clone(), self.hidden, Activation::Identity)
    }
}

impl ClassifierConfig {
    /// The network: its linear output is the logit; the sigmoid is applied in the loss and in
    /// [`BinaryClassifier::predict_proba`].
    pub fn mlp(&self) -> MlpConfig {
        MlpConfig::new(self.sizes.clone(), self.hidden, Activation::Identity)
    }
}

/// A network, its Adam and its workspace; the loss decides the rest.
#[derive(Debug, Clone)]
struct Trainer {
    net: FastMlp,
    adam: Adam,
    ws: MlpWorkspace,
    grads: Vec<f32>,
    d_out: Vec<f32>,
    batch_size: usize,
}

impl Trainer {
    fn new(mlp: &MlpConfig, adam: AdamConfig, batch_size: usize, rng: &mut impl Rng) -> Result<Self> {
        let net = FastMlp::new(mlp, rng)?;
        Ok(Self::from_net(net, adam, batch_size))
    }

    fn from_net(net: FastMlp, adam: AdamConfig, batch_size: usize) -> Self {
        Self {
            adam: Adam::new(adam, net.params.len()),
            ws: net.workspace(batch_size),
            grads: vec![0.0; net.params.len()],
            d_out: vec![0.0; batch_size * net.output_size()],
            net,
            batch_size,
        }
    }

    fn ensure(&mut self, n: usize) {
        if n > self.ws.batch_cap() {
            self.ws = self.net.workspace(n);
        }
        if self.d_out.len() < n * self.net.output_size() {
            self.d_out.resize(n * self.net.output_size(), 0.0);
        }
    }

    /// One step: `loss_grad(output, d_out) -> loss`.
    fn step(&mut self, x: &[f32], n: usize, loss_grad: impl FnOnce(&[f32], &mut [f32]) -> f32) -> f32 {
        self.ensure(n);
        let out_w = self.net.output_size();
        let out = self.net.forward(x, n, &mut self.ws);
        let d_out = &mut self.d_out[..n * out_w];
        let loss = loss_grad(out, d_out);
        self.net
            .backward(x, n, &mut self.ws, d_out, Some(&mut self.grads), None);
        self.adam.step(&mut self.net.params, &self.grads);
        loss
    }

    fn forward(&mut self, x: &[f32], n: usize) -> &[f32] {
        self.ensure(n);
        self.net.forward(x, n, &mut self.ws)
    }

    /// Epochs of shuffled mini-batches; `step_fn(self, xb, yb, rows)`; returns the last epoch's
    /// mean loss.
    fn fit(
        &mut self,
        x: &[f32],
        y: &[f32],
        n: usize,
        epochs: usize,
        rng: &mut impl Rng,
        mut step_fn: impl FnMut(&mut Self, &[f32], &[f32], usize) -> f32,
    ) -> f32 {
        let (xi, yo) = (self.net.input_size(), self.net.output_size());
        let bs = self.batch_size.min(n.max(1));
        let mut order: Vec<usize> = (0..n).collect();
        let (mut xb, mut yb) = (vec![0.0; bs * xi], vec![0.0; bs * yo]);
        let mut last = 0.0;
        for _ in 0..epochs {
            order.shuffle(rng);
            let (mut sum, mut count) = (0.0f64, 0usize);
            for chunk in order.chunks(bs) {
                let m = chunk.len();
                for (k, &i) in chunk.iter().enumerate() {
                    xb[k * xi..(k + 1) * xi].copy_from_slice(&x[i * xi..(i + 1) * xi]);
                    yb[k * yo..(k + 1) * yo].copy_from_slice(&y[i * yo..(i + 1) * yo]);
                }
                sum += step_fn(self, &xb[..m * xi], &yb[..m * yo], m) as f64 * m as f64;
                count += m;
            }
            last = (sum / count.max(1) as f64) as f32;
        }
        last
    }

    fn save(&self, path: &Path, kind: &str) -> Result<()> {
        let mut tensors = Vec::new();
        push_mlp_tensors(&mut tensors, "net", &self.net);
        tensors.push(TensorOut::F32("adam.m".into(), vec![self.adam.m.len()], &self.adam.m));
        tensors.push(TensorOut::F32("adam.v".into(), vec![self.adam.v.len()], &self.adam.v));
        let meta = HashMap::from([
            ("adam.t".to_string(), self.adam.t.to_string()),
            ("format".to_string(), kind.to_string()),
        ]);
        save_safetensors(path, tensors, meta)
    }

    fn load(path: &Path, mlp: &MlpConfig, adam: AdamConfig, batch_size: usize) -> Result<Self> {
        let f = SafeFile::open(path)?;
        let net = read_mlp(&f, "net", mlp)?;
        let mut t = Self::from_net(net, adam, batch_size);
        let n = t.adam.m.len();
        f.read_f32_into("adam.m", &[n], &mut t.adam.m)?;
        f.read_f32_into("adam.v", &[n], &mut t.adam.v)?;
        t.adam.t = f.meta_usize("adam.t")? as u64;
        Ok(t)
    }
}

fn mse_grad(out: &[f32], y: &[f32], d_out: &mut [f32]) -> f32 {
    let scale = 2.0 / out.len() as f32;
    let mut loss = 0.0f64;
    for ((d, &o), &t) in d_out.iter_mut().zip(out).zip(y) {
        let e = o - t;
        loss += (e * e) as f64;
        *d = scale * e;
    }
    (loss / out.len() as f64) as f32
}

/// Binary cross-entropy on logits `z`, stable form `max(z, 0) - z t + ln(1 + e^-|z|)`;
/// gradient `(sigmoid(z) - t) / n`.
fn bce_grad(z: &[f32], t: &[f32], d_out: &mut [f32]) -> f32 {
    let n = z.len() as f32;
    let mut loss = 0.0f64;
    for ((d, &z), &t) in d_out.iter_mut().zip(z).zip(t) {
        loss += (z.max(0.0) - z * t + (-z.abs()).exp().ln_1p()) as f64;
        *d = (sigmoid(z) - t) / n;
    }
    (loss / z.len() as f64) as f32
}

/// An MLP regressor trained with mean squared error (f_eta, eq. 6).
#[derive(Debug, Clone)]
pub struct Regressor {
    config: RegressorConfig,
    t: Trainer,
}

impl Regressor {
    /// A fresh network initialised from `rng`.
    pub fn new(config: &RegressorConfig, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            t: Trainer::new(&config.mlp(), config.adam, config.batch_size, rng)?,
            config: config.clone(),
        })
    }

    /// The network.
    pub fn net(&self) -> &FastMlp {
        &self.t.net
    }

    /// One Adam step on `n` rows (`x`: `[n, in]`, `y`: `[n, out]`); returns the MSE before it.
    pub fn train_step(&mut self, x: &[f32], y: &[f32], n: usize) -> Result<f32> {
        check_len("regressor x", n * self.t.net.input_size(), x.len())?;
        check_len("regressor y", n * self.t.net.output_size(), y.len())?;
        Ok(self.t.step(x, n, |out, d| mse_grad(out, y, d)))
    }

    /// `epochs` passes of shuffled mini-batches over `n` rows; returns the last epoch's MSE.
    pub fn fit(&mut self, x: &[f32], y: &[f32], n: usize, epochs: usize, rng: &mut impl Rng) -> Result<f32> {
        check_len("regressor x", n * self.t.net.input_size(), x.len())?;
        check_len("regressor y", n * self.t.net.output_size(), y.len())?;
        Ok(self.t.fit(x, y, n, epochs, rng, |t, xb, yb, m| {
            t.step(xb, m, |out, d| mse_grad(out, yb, d))
        }))
    }

    /// Predictions for `n` rows into `out` (`[n, out]`).
    pub fn predict(&mut self, x: &[f32], n: usize, out: &mut [f32]) -> Result<()> {
        check_len("regressor x", n * self.t.net.input_size(), x.len())?;
        check_len("regressor out", n * self.t.net.output_size(), out.len())?;
        out.copy_from_slice(self.t.forward(x, n));
        Ok(())
    }

    /// Mean squared error on `n` rows, without training.
    pub fn mse(&mut self, x: &[f32], y: &[f32], n: usize) -> Result<f32> {
        let mut out = vec![0.0; y.len()];
        self.predict(x, n, &mut out)?;
        check_len("regressor y", out.len(), y.len())?;
        Ok(out.iter().zip(y).map(|(o, t)| ((o - t) * (o - t)) as f64).sum::<f64>() as f32 / y.len().max(1) as f32)
    }

    /// Saves weights and Adam state (atomic).
    pub fn save(&self, path: &Path) -> Result<()> {
        self.t.save(path, "within-reach-learn regressor v1")
    }

    /// Loads what [`Regressor::save`] wrote for a network shaped by `config`.
    pub fn load(path: &Path, config: &RegressorConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            t: Trainer::load(path, &config.mlp(), config.adam, config.batch_size)?,
            config: config.clone(),
        })
    }

    /// The config.
    pub fn config(&self) -> &RegressorConfig {
        &self.config
    }
}

/// An MLP binary classifier: sigmoid output, binary cross-entropy (Re_alpha).
#[derive(Debug, Clone)]
pub struct BinaryClassifier {
    config: ClassifierConfig,
    t: Trainer,
}

impl BinaryClassifier {
    /// A fresh network initialised from `rng`.
    pub fn new(config: &ClassifierConfig, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        if config.mlp().output_size() != 1 {
            return Err(invalid("sizes", "a binary classifier has one output"));
        }
        Ok(Self {
            t: Trainer::new(&config.mlp(), config.adam, config.batch_size, rng)?,
            config: config.clone(),
        })
    }

    /// The network (its output is the logit).
    pub fn net(&self) -> &FastMlp {
        &self.t.net
    }

    /// One Adam step on `n` rows with labels in {0, 1} (or soft labels in [0, 1]); returns the
    /// cross-entropy before it.
    pub fn train_step(&mut self, x: &[f32], labels: &[f32], n: usize) -> Result<f32> {
        check_len("classifier x", n * self.t.net.input_size(), x.len())?;
        check_len("classifier labels", n, labels.len())?;
        Ok(self.t.step(x, n, |z, d| bce_grad(z, labels, d)))
    }

    /// `epochs` passes of shuffled mini-batches; returns the last epoch's cross-entropy.
    pub fn fit(&mut self, x: &[f32], labels: &[f32], n: usize, epochs: usize, rng: &mut impl Rng) -> Result<f32> {
        check_len("classifier x", n * self.t.net.input_size(), x.len())?;
        check_len("classifier labels", n, labels.len())?;
        Ok(self.t.fit(x, labels, n, epochs, rng, |t, xb, yb, m| {
            t.step(xb, m, |z, d| bce_grad(z, yb, d))
        }))
    }

    /// P(label = 1) for `n` rows into `out` (`[n]`).
    pub fn predict_proba(&mut self, x: &[f32], n: usize, out: &mut [f32]) -> Result<()> {
        check_len("classifier x", n * self.t.net.input_size(), x.len())?;
        check_len("classifier out", n, out.len())?;
        for (o, &z) in out.iter_mut().zip(self.t.forward(x, n)) {
            *o = sigmoid(z);
        }
        Ok(())
    }

    /// Saves weights and Adam state (atomic).
    pub fn save(&self, path: &Path) -> Result<()> {
        self.t.save(path, "within-reach-learn classifier v1")
    }

    /// Loads what [`BinaryClassifier::save`] wrote for a network shaped by `config`.
    pub fn load(path: &Path, config: &ClassifierConfig) -> Result<Self> {
        config.validate()?;
        Ok(Self {
            t: Trainer::load(path, &config.mlp(), config.adam, config.batch_size)?,
            config: config.clone(),
        })
    }

    /// The config.
    pub fn config(&self) -> &ClassifierConfig {
        &self.config
    }
}

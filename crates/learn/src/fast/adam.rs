//! Adam (Kingma & Ba 2015) on a flat parameter vector.

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Adam's hyper-parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdamConfig {
    /// Learning rate (default 1e-3; the paper gives none).
    pub lr: f32,
    /// beta_1, first-moment decay (default 0.9, Kingma & Ba).
    pub beta1: f32,
    /// beta_2, second-moment decay (default 0.999, Kingma & Ba).
    pub beta2: f32,
    /// epsilon added to sqrt(v_hat) (default 1e-8, Kingma & Ba).
    pub eps: f32,
    /// L2 weight decay: `weight_decay * theta` is added to each gradient before the step
    /// (default 0: none; Lillicrap et al.'s DDPG used 1e-2 on the critic).
    pub weight_decay: f32,
}

impl Default for AdamConfig {
    fn default() -> Self {
        Self {
            lr: 1e-3,
            beta1: 0.9,
            beta2: 0.999,
            eps: 1e-8,
            weight_decay: 0.0,
        }
    }
}

impl AdamConfig {
    /// Same defaults with the given learning rate.
    pub fn with_lr(lr: f32) -> Self {
        Self { lr, ..Self::default() }
    }

    /// Range checks; `field` prefixes the names in errors.
    pub fn validate(&self, field: &str) -> Result<()> {
        if !(self.lr > 0.0 && self.lr.is_finite()) {
            return Err(invalid(
                &format!("{field}.lr"),
                format!("must be positive, got {}", self.lr),
            ));
        }
        for (name, b) in [("beta1", self.beta1), ("beta2", self.beta2)] {
            if !(0.0..1.0).contains(&b) {
                return Err(invalid(
                    &format!("{field}.{name}"),
                    format!("must be in [0, 1), got {b}"),
                ));
            }
        }
        if self.eps.is_nan() || self.eps <= 0.0 {
            return Err(invalid(
                &format!("{field}.eps"),
                format!("must be positive, got {}", self.eps),
            ));
        }
        if !(self.weight_decay >= 0.0 && self.weight_decay.is_finite()) {
            return Err(invalid(
                &format!("{field}.weight_decay"),
                format!("must be zero or positive, got {}", self.weight_decay),
            ));
        }
        Ok(())
    }
}

/// Adam's state: the moments and the step counter.
#[derive(Debug, Clone, PartialEq)]
pub struct Adam {
    /// Hyper-parameters.
    pub config: AdamConfig,
    /// First moment, one per parameter.
    pub m: Vec<f32>,
    /// Second moment, one per parameter.
    pub v: Vec<f32>,
    /// Steps taken so far.
    pub t: u64,
}

impl Adam {
    /// Zero moments for `n` parameters.
    pub fn new(config: AdamConfig, n: usize) -> Self {
        Self {
            config,
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }

    /// One step: `theta <- theta - lr * m_hat / (sqrt(v_hat) + eps)`.
    pub fn step(&mut self, params: &mut [f32], grads: &[f32]) {
        assert_eq!(params.len(), self.m.len(), "adam: parameter count changed");
        assert_eq!(grads.len(), self.m.len(), "adam: gradient count differs");
        self.t += 1;
        let AdamConfig {
            lr,
            beta1,
            beta2,
            eps,
            weight_decay,
        } = self.config;
        // Bias corrections in f64: beta^t underflows gracefully and keeps its precision.
        let t = self.t as f64;
        let c1 = 1.0 - (beta1 as f64).powf(t);
        let c2 = 1.0 - (beta2 as f64).powf(t);
        // Fold the corrections into the step size and the epsilon:
        // lr * m/c1 / (sqrt(v/c2) + eps) = (lr * sqrt(c2)/c1) * m / (sqrt(v) + eps * sqrt(c2)).
        let step = (lr as f64 * c2.sqrt() / c1) as f32;
        let eps_hat = (eps as f64 * c2.sqrt()) as f32;
        let k = AdamStep {
            beta1,
            beta2,
            step,
            eps_hat,
            decay: weight_decay,
        };
        adam_update(k, params, grads, &mut self.m, &mut self.v);
    }
}

/// The per-element constants of one Adam step.
#[derive(Clone, Copy)]
struct AdamStep {
    beta1: f32,
    beta2: f32,
    step: f32,
    eps_hat: f32,
    decay: f32,
}

#[inline(always)]
fn adam_body(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    let (ob1, ob2) = (1.0 - k.beta1, 1.0 - k.beta2);
    for ((p, &g), (m, v)) in params.iter_mut().zip(grads).zip(m.iter_mut().zip(v.iter_mut())) {
        // L2 decay into the gradient; skipped at 0 so that the default gives the same bits
        let g = if k.decay != 0.0 { g + k.decay * *p } else { g };
        *m = k.beta1 * *m + ob1 * g;
        *v = k.beta2 * *v + ob2 * g * g;
        *p -= k.step * *m / (v.sqrt() + k.eps_hat);
    }
}

/// The same loop compiled for wider vectors. No fused multiply-add is introduced (Rust does not
/// contract `a * b + c`), and sqrt and division are correctly rounded, so every variant gives
/// the same bits: the choice of variant never changes results.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn adam_avx512(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    adam_body(k, params, grads, m, v)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn adam_avx2(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    adam_body(k, params, grads, m, v)
}

fn adam_update(k: AdamStep, params: &mut [f32], grads: &[f32], m: &mut [f32], v: &mut [f32]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { adam_avx512(k, params, grads, m, v) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { adam_avx2(k, params, grads, m, v) };
        }
    }
    adam_body(k, params, grads, m, v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weight_decay_pulls_parameters_to_zero_and_is_off_by_default() {
        let start = vec![0.5f32, -2.0, 1e-3, 0.0];
        let zero = vec![0.0f32; 4];
        let mut plain = Adam::new(AdamConfig::default(), 4);
        let mut p = start.clone();
        for _ in 0..10 {
            plain.step(&mut p, &zero);
        }
        assert_eq!(p, start, "no gradient, no decay: nothing moves");
        let cfg = AdamConfig {
            lr: 1e-2,
            weight_decay: 1e-2,
            ..AdamConfig::default()
        };
        let mut decayed = Adam::new(cfg, 4);
        let mut q = start.clone();
        for _ in 0..10 {
            decayed.step(&mut q, &zero);
        }
        // the large ones shrink (a tiny one overshoots about zero: Adam's step is about lr)
        assert!(q[0] < start[0] && q[0] > 0.0 && q[1] > start[1] && q[1] < 0.0, "{q:?}");
        assert_eq!(q[3], 0.0, "zero stays zero");
        // Adam normalises the step: about lr per step whatever the size of theta
        assert!((q[1] - start[1] - 0.1).abs() < 0.02, "{} -> {}", start[1], q[1]);
        let e = AdamConfig {
            weight_decay: -1.0,
            ..cfg
        }
        .validate("critic_adam")
        .unwrap_err()
        .to_string();
        assert!(e.contains("critic_adam.weight_decay"), "{e}");
    }
}

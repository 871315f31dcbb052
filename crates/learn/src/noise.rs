//! The paper's exploration noise, eq. (11), implemented as printed:
//! `j(t) = theta * mu + (1 - theta) * j(t-1) + xi(t)`, `xi ~ N(0, sigma_j)`, one `sigma` per
//! action component.
//!
//! This is not the textbook Ornstein-Uhlenbeck discretisation `j + theta (mu - j) + sigma xi`
//! (which it equals when the step and the scale are folded in): as printed, the stationary mean is
//! `mu` (from `m = theta mu + (1 - theta) m`) and the stationary variance is
//! `sigma^2 / (1 - (1 - theta)^2)`; with the paper's `theta = 0.8` the noise is nearly white.

use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Parameters of eq. (11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// theta_j (Table III: 0.8).
    pub theta: f32,
    /// mu_j (Table III: 0).
    pub mu: f32,
    /// sigma_j per action component (Table III: 0.01 for joints 1-4, 0.04 for joints 5-7).
    pub sigma: Vec<f32>,
}

impl Default for NoiseConfig {
    fn default() -> Self {
        Self {
            theta: 0.8,
            mu: 0.0,
            sigma: vec![0.01, 0.01, 0.01, 0.01, 0.04, 0.04, 0.04],
        }
    }
}

impl NoiseConfig {
    /// Range checks: theta in [0, 1], sigma non-negative, `n` components.
    pub fn validate(&self, field: &str, n: usize) -> Result<()> {
        if !(0.0..=1.0).contains(&self.theta) {
            return Err(invalid(
                &format!("{field}.theta"),
                format!("must be in [0, 1], got {}", self.theta),
            ));
        }
        if !self.mu.is_finite() {
            return Err(invalid(&format!("{field}.mu"), "must be finite"));
        }
        if self.sigma.len() != n {
            return Err(invalid(
                &format!("{field}.sigma"),
                format!("needs one value per action component ({n}), got {}", self.sigma.len()),
            ));
        }
        if let Some(i) = self.sigma.iter().position(|s| !(*s >= 0.0 && s.is_finite())) {
            return Err(invalid(
                &format!("{field}.sigma[{i}]"),
                "must be non-negative and finite",
            ));
        }
        Ok(())
    }
}

/// The noise process's state `j(t)`, one value per action component.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperNoise {
    /// The parameters.
    pub config: NoiseConfig,
    /// j(t-1), the last value drawn.
    pub j: Vec<f32>,
}

impl PaperNoise {
    /// A process at its mean `mu`.
    pub fn new(config: NoiseConfig) -> Self {
        let j = vec![config.mu; config.sigma.len()];
        Self { config, j }
    }

    /// Back to `j = mu`, at the start of each episode.
    pub fn reset(&mut self) {
        let mu = self.config.mu;
        self.j.iter_mut().for_each(|j| *j = mu);
    }

    /// Advances eq. (11) one step and returns `j(t)`.
    pub fn sample(&mut self, rng: &mut impl Rng) -> &[f32] {
        let NoiseConfig { theta, mu, ref sigma } = self.config;
        for (j, &s) in self.j.iter_mut().zip(sigma) {
            let xi: f32 = StandardNormal.sample(rng);
            *j = theta * mu + (1.0 - theta) * *j + s * xi;
        }
        &self.j
    }

    /// Stationary mean of the printed recurrence: `mu`.
    pub fn stationary_mean(&self) -> f32 {
        self.config.mu
    }

    /// Stationary variance of component `i`: `sigma_i^2 / (1 - (1 - theta)^2)`.
    pub fn stationary_variance(&self, i: usize) -> f32 {
        let a = 1.0 - self.config.theta;
        self.config.sigma[i].powi(2) / (1.0 - a * a)
    }
}

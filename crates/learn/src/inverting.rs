//! Inverting gradients (Hausknecht & Stone, ICLR 2016), the paper's way of bounding the actor's
//! output (Section II.C): the actor's last layer stays linear, and the critic's gradient with
//! respect to each action component is scaled by its distance to the bound it points at.

use serde::{Deserialize, Serialize};

use crate::error::{Result, invalid};

/// Per-component action bounds `[p_min, p_max]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActionBounds {
    /// p_min, one per action component.
    pub min: Vec<f32>,
    /// p_max, one per action component.
    pub max: Vec<f32>,
}

impl ActionBounds {
    /// The same `[min, max]` for each of `n` components.
    pub fn uniform(n: usize, min: f32, max: f32) -> Self {
        Self {
            min: vec![min; n],
            max: vec![max; n],
        }
    }

    /// Number of components.
    pub fn len(&self) -> usize {
        self.min.len()
    }

    /// True when there are no components.
    pub fn is_empty(&self) -> bool {
        self.min.is_empty()
    }

    /// Checks `n` components with `min < max`, finite.
    pub fn validate(&self, field: &str, n: usize) -> Result<()> {
        if self.min.len() != n || self.max.len() != n {
            return Err(invalid(
                field,
                format!(
                    "needs {n} min and max values, got {} and {}",
                    self.min.len(),
                    self.max.len()
                ),
            ));
        }
        for (i, (lo, hi)) in self.min.iter().zip(&self.max).enumerate() {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(invalid(
                    &format!("{field}[{i}]"),
                    format!("needs min < max, got [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// Clamps `a` (`[batch, n]`) component-wise into the bounds.
    pub fn clamp(&self, a: &mut [f32]) {
        let n = self.len();
        for row in a.chunks_exact_mut(n) {
            for ((x, &lo), &hi) in row.iter_mut().zip(&self.min).zip(&self.max) {
                *x = x.clamp(lo, hi);
            }
        }
    }
}

/// The inverting-gradients rule for one component: `g` is dQ/dp (the ascent direction),
/// `p` the action in `[p_min, p_max]`. If `g > 0`, `g * (p_max - p) / (p_max - p_min)`, else
/// `g * (p - p_min) / (p_max - p_min)`. Near the bound the gradient points at, it shrinks to
/// zero; beyond it, it reverses sign and pushes the action back inside.
#[inline]
pub fn invert_gradient(g: f32, p: f32, p_min: f32, p_max: f32) -> f32 {
    let width = p_max - p_min;
    if g > 0.0 {
        g * (p_max - p) / width
    } else {
        g * (p - p_min) / width
    }
}

/// Applies [`invert_gradient`] in place to `grad` (`[batch, n]`, dQ/da) given the actions `a`
/// (`[batch, n]`) that produced it.
pub fn invert_gradients(grad: &mut [f32], a: &[f32], bounds: &ActionBounds) {
    let n = bounds.len();
    assert_eq!(
        grad.len(),
        a.len(),
        "invert_gradients: grad and actions differ in shape"
    );
    assert_eq!(grad.len() % n, 0, "invert_gradients: rows are not of the action size");
    for (grow, arow) in grad.chunks_exact_mut(n).zip(a.chunks_exact(n)) {
        for i in 0..n {
            grow[i] = invert_gradient(grow[i], arow[i], bounds.min[i], bounds.max[i]);
        }
    }
}

//! Activation functions shared by the fast path and the burn path.

use serde::{Deserialize, Serialize};

/// An element-wise activation. The derivative is computed from the activation's *output*,
/// which is all the fast path keeps from the forward pass.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Activation {
    /// max(0, x).
    #[default]
    Relu,
    /// tanh(x).
    Tanh,
    /// 1 / (1 + e^-x).
    Sigmoid,
    /// x (a linear layer).
    Identity,
}

impl Activation {
    /// Applies the activation in place.
    #[inline]
    pub fn apply(self, v: &mut [f32]) {
        match self {
            Activation::Relu => v.iter_mut().for_each(|x| *x = x.max(0.0)),
            Activation::Tanh => v.iter_mut().for_each(|x| *x = x.tanh()),
            Activation::Sigmoid => v.iter_mut().for_each(|x| *x = sigmoid(*x)),
            Activation::Identity => {}
        }
    }

    /// `y <- act(y + b)` row by row (`y: [rows, b.len()]`), one pass over the data.
    #[inline]
    pub fn apply_bias(self, y: &mut [f32], b: &[f32]) {
        for row in y.chunks_exact_mut(b.len()) {
            match self {
                Activation::Relu => row.iter_mut().zip(b).for_each(|(x, &b)| *x = (*x + b).max(0.0)),
                Activation::Tanh => row.iter_mut().zip(b).for_each(|(x, &b)| *x = (*x + b).tanh()),
                Activation::Sigmoid => row.iter_mut().zip(b).for_each(|(x, &b)| *x = sigmoid(*x + b)),
                Activation::Identity => row.iter_mut().zip(b).for_each(|(x, &b)| *x += b),
            }
        }
    }

    /// Multiplies `delta` in place by the derivative, expressed through the output `y`.
    #[inline]
    pub fn backprop(self, y: &[f32], delta: &mut [f32]) {
        debug_assert_eq!(y.len(), delta.len());
        match self {
            // A select, not a conditional store, so that the loop vectorises.
            Activation::Relu => delta
                .iter_mut()
                .zip(y)
                .for_each(|(d, &y)| *d = if y > 0.0 { *d } else { 0.0 }),
            Activation::Tanh => delta.iter_mut().zip(y).for_each(|(d, &y)| *d *= 1.0 - y * y),
            Activation::Sigmoid => delta.iter_mut().zip(y).for_each(|(d, &y)| *d *= y * (1.0 - y)),
            Activation::Identity => {}
        }
    }
}

/// The logistic function, stable for large |x|.
#[inline]
pub fn sigmoid(x: f32) -> f32 {
    if x >= 0.0 {
        1.0 / (1.0 + (-x).exp())
    } else {
        let e = x.exp();
        e / (1.0 + e)
    }
}

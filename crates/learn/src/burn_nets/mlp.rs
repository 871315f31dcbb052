//! A burn MLP module (`Linear` layers), built from the same weights as a [`FastMlp`].

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::{Device, Tensor, TensorData, activation};
use rand::Rng;

use crate::activation::Activation;
use crate::error::Result;
use crate::fast::{FastMlp, MlpConfig};

impl MlpConfig {
    /// The burn module for this config, weights drawn from `rng` as [`FastMlp::new`] does.
    pub fn init_burn(&self, rng: &mut impl Rng, device: &Device) -> Result<BurnMlp> {
        BurnMlp::init(self, rng, device)
    }
}

/// Applies `act` to a burn tensor.
pub fn apply<const D: usize>(act: Activation, x: Tensor<D>) -> Tensor<D> {
    match act {
        Activation::Relu => activation::relu(x),
        Activation::Tanh => activation::tanh(x),
        Activation::Sigmoid => activation::sigmoid(x),
        Activation::Identity => x,
    }
}

/// An MLP as a burn module: `Linear` layers (`y = x W + b`, `W: [in, out]`), activations
/// from its [`MlpConfig`].
#[derive(Module, Debug)]
pub struct BurnMlp {
    /// The layers, input first.
    pub layers: Vec<Linear>,
    /// Hidden activation.
    #[module(skip)]
    pub hidden: Activation,
    /// Output activation.
    #[module(skip)]
    pub output: Activation,
}

/// A `Linear` with the given `W` (`[inp, out]` row-major) and `b`.
pub(crate) fn linear_from(w: &[f32], b: &[f32], inp: usize, out: usize, device: &Device) -> Linear {
    Linear {
        weight: Param::from_tensor(Tensor::<2>::from_data(TensorData::new(w.to_vec(), [inp, out]), device)),
        bias: Some(Param::from_tensor(Tensor::<1>::from_data(
            TensorData::new(b.to_vec(), [out]),
            device,
        ))),
    }
}

/// Values of a tensor as f32.
pub fn values<const D: usize>(t: &Tensor<D>) -> Vec<f32> {
    t.to_data()
        .convert::<f32>()
        .try_to_vec::<f32>()
        .expect("tensor data is f32 after convert")
}

impl BurnMlp {
    /// Draws the weights exactly as [`FastMlp::new`] does (same `rng`, same numbers).
    pub fn init(config: &MlpConfig, rng: &mut impl Rng, device: &Device) -> Result<Self> {
        Ok(Self::from_fast(&FastMlp::new(config, rng)?, device))
    }

    /// The same network as `net`, on `device`.
    pub fn from_fast(net: &FastMlp, device: &Device) -> Self {
        let layers = net
            .layers()
            .iter()
            .enumerate()
            .map(|(l, s)| {
                let (w, b) = net.layer_params(l);
                linear_from(w, b, s.inp, s.out, device)
            })
            .collect();
        Self {
            layers,
            hidden: net.config().hidden,
            output: net.config().output,
        }
    }

    /// The weights in the fast path's flat layout.
    pub fn to_fast(&self, config: &MlpConfig) -> Result<FastMlp> {
        let mut params = Vec::with_capacity(config.n_params());
        for layer in &self.layers {
            params.extend(values(&layer.weight.val()));
            params.extend(values(&layer.bias.as_ref().expect("BurnMlp layers have biases").val()));
        }
        FastMlp::from_params(config, params)
    }

    /// `x: [batch, in]` -> `[batch, out]`.
    pub fn forward(&self, x: Tensor<2>) -> Tensor<2> {
        let n = self.layers.len();
        let mut x = x;
        for (l, layer) in self.layers.iter().enumerate() {
            let act = if l + 1 == n { self.output } else { self.hidden };
            x = apply(act, layer.forward(x)); // [batch, out_l]
        }
        x
    }
}

/// `target <- tau * online + (1 - tau) * target` for one parameter, gradient-free.
pub(crate) fn soft_param<const D: usize>(
    target: Param<Tensor<D>>,
    online: &Param<Tensor<D>>,
    tau: f32,
) -> Param<Tensor<D>> {
    let o = online.val().detach();
    target.map(|t| (t.detach().mul_scalar(1.0 - tau) + o.mul_scalar(tau)).set_require_grad(false))
}

pub(crate) fn soft_linear(target: Linear, online: &Linear, tau: f32) -> Linear {
    Linear {
        weight: soft_param(target.weight, &online.weight, tau),
        bias: match (target.bias, &online.bias) {
            (Some(t), Some(o)) => Some(soft_param(t, o, tau)),
            (t, _) => t,
        },
    }
}

/// Soft update of a whole [`BurnMlp`] (Lillicrap et al. 2016), returning the new target.
pub fn soft_update_mlp(target: BurnMlp, online: &BurnMlp, tau: f32) -> BurnMlp {
    let BurnMlp { layers, hidden, output } = target;
    let layers = layers
        .into_iter()
        .zip(&online.layers)
        .map(|(t, o)| soft_linear(t, o, tau))
        .collect();
    BurnMlp { layers, hidden, output }
}

#![doc = include_str!("../README.md")]
#![warn(missing_docs)]

pub mod activation;
pub mod bench;
pub mod burn_nets;
pub mod checkpoint;
pub mod conv_ddpg;
pub mod ddpg;
pub mod ddpg_config;
pub mod error;
pub mod fast;
pub mod inverting;
pub mod mlp_ddpg;
pub mod noise;
pub mod replay;
pub mod resources;
pub mod stop;
pub mod supervised;

pub use activation::Activation;
pub use burn_nets::{ConvEncoderConfig, DeviceKind};
pub use conv_ddpg::ConvDdpg;
pub use ddpg::Ddpg;
pub use ddpg_config::{ConvBackend, DdpgConfig};
pub use error::{LearnError, Result};
pub use fast::{Adam, AdamConfig, FastMlp, MlpConfig, soft_update};
pub use inverting::{ActionBounds, invert_gradient, invert_gradients};
pub use mlp_ddpg::{DdpgGradients, MlpDdpg, UpdateStats};
pub use noise::{NoiseConfig, PaperNoise};
pub use replay::{Batch, NStepWriter, ReplayBuffer};
pub use supervised::{BinaryClassifier, ClassifierConfig, Regressor, RegressorConfig};

//! The burn path: MLP and convolutional encoder modules, DDPG with an image encoder, and the
//! convolutional autoencoder of the perception (anomaly maps).
//! The device is a setting ([`DeviceKind`]) so that burn's GPU backends stay a feature away.

mod autoencoder;
pub(crate) mod conv;
mod ddpg;
mod mlp;

pub use autoencoder::{AutoencoderConfig, AutoencoderNet, ConvAutoencoder};
pub use conv::{ConvEncoder, ConvEncoderConfig};
pub use ddpg::{BurnActor, BurnCritic, BurnDdpg};
pub use mlp::{BurnMlp, apply, soft_update_mlp, values};

use burn::tensor::Device;
use serde::{Deserialize, Serialize};

/// Which burn device runs the burn path.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum DeviceKind {
    /// burn's pure-Rust CPU backend (`Device::flex()`), the only one compiled in by default.
    #[default]
    Flex,
}

impl DeviceKind {
    /// The device with autodiff enabled.
    pub fn autodiff_device(self) -> Device {
        match self {
            DeviceKind::Flex => Device::flex().autodiff(),
        }
    }
}

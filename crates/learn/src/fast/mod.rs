//! The specialised fully-connected path: MLP forward/backward and Adam on a GEMM crate.

pub mod adam;
pub mod conv;
pub mod denormal;
pub mod gemm;
pub mod mlp;

pub use adam::{Adam, AdamConfig};
pub use conv::{ConvShape, ConvStack, ConvWorkspace};
pub use denormal::FlushDenormals;
pub use mlp::{FastMlp, LayerShape, MlpConfig, MlpWorkspace, soft_update};

//! DDPG on burn's autodiff: actor `encoder -> MLP head`, critic `encoder features ++ action ->
//! MLP`, Adam from burn-optim, the same algorithm as [`crate::MlpDdpg`] (see its docs for the
//! steps). Used by the fixation stages (image observations) and, without an encoder, as the
//! reference the fast path's gradients are checked against.

use std::collections::HashMap;

use burn::module::{Module, Param, ParamId};
use burn::nn::Linear;
use burn::optim::{GradientsParams, ModuleOptimizer};
use burn::tensor::{Bytes, Device, Tensor, TensorData};
use rand::Rng;

use super::DeviceKind;
use super::conv::ConvEncoder;
use super::mlp::{BurnMlp, soft_linear, soft_update_mlp, values};
use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::ddpg_config::DdpgConfig;
use crate::error::{LearnError, Result, check_len};
use crate::inverting::invert_gradients;
use crate::mlp_ddpg::{DdpgGradients, UpdateStats};
use crate::replay::{Batch, ReplayBuffer};

/// Splits a flat observation `[batch, obs_dim]` into the encoder's image and the vector part
/// and returns the MLP input `[batch, features + vector]`.
fn features(encoder: &Option<ConvEncoder>, obs: Tensor<2>) -> Tensor<2> {
    match encoder {
        None => obs,
        Some(enc) => {
            let [batch, obs_dim] = obs.dims();
            let [c, h, w] = enc.input_shape;
            let pixels = c * h * w;
            let img: Tensor<4> = obs.clone().narrow(1, 0, pixels).reshape([batch, c, h, w]); // [batch, c, h, w]
            let f = enc.forward(img); // [batch, features]
            if obs_dim > pixels {
                Tensor::cat(vec![f, obs.narrow(1, pixels, obs_dim - pixels)], 1) // [batch, features + vector]
            } else {
                f
            }
        }
    }
}

/// pi_theta: optional image encoder, then an MLP with a linear output.
#[derive(Module, Debug)]
pub struct BurnActor {
    /// Image encoder (fixation stages); `None` for vector observations.
    pub encoder: Option<ConvEncoder>,
    /// MLP head.
    pub head: BurnMlp,
    /// Asymmetric mode: the head sees the image features only, not the vector part.
    #[module(skip)]
    pub image_only: bool,
    /// Auxiliary head: image features -> the first `actor_aux_targets` values of the vector part
    /// (see [`DdpgConfig::actor_aux_targets`]).
    pub aux: Option<Linear>,
    /// The head reads the auxiliary predictions instead of the features.
    #[module(skip)]
    pub aux_bottleneck: bool,
}

impl BurnActor {
    /// The head's input: the image features (asymmetric) or features ++ vector.
    pub fn input(&self, obs: Tensor<2>) -> Tensor<2> {
        match (&self.encoder, self.image_only) {
            (Some(enc), true) => {
                let [batch, _] = obs.dims();
                let [c, h, w] = enc.input_shape;
                enc.forward(obs.narrow(1, 0, c * h * w).reshape([batch, c, h, w])) // [batch, features]
            }
            _ => features(&self.encoder, obs),
        }
    }

    /// The head's input for features `x`: `x`, or the auxiliary predictions in bottleneck mode.
    pub fn head_input(&self, x: Tensor<2>) -> Tensor<2> {
        match (&self.aux, self.aux_bottleneck) {
            (Some(aux), true) => aux.forward(x),
            _ => x,
        }
    }

    /// `obs: [batch, obs_dim]` -> `[batch, action_dim]`.
    pub fn forward(&self, obs: Tensor<2>) -> Tensor<2> {
        self.head.forward(self.head_input(self.input(obs)))
    }
}

/// Q_phi: optional image encoder; its features ++ the action go through an MLP to one value.
#[derive(Module, Debug)]
pub struct BurnCritic {
    /// Image encoder; `None` for vector observations.
    pub encoder: Option<ConvEncoder>,
    /// MLP head, input `features ++ action`.
    pub head: BurnMlp,
    /// Asymmetric mode: the critic has no encoder and reads the observation from this column
    /// on (the vector part); 0 otherwise.
    #[module(skip)]
    pub vector_offset: usize,
}

impl BurnCritic {
    /// The head's input without the action: encoder features (++ vector), or the vector part.
    pub fn input(&self, obs: Tensor<2>) -> Tensor<2> {
        if self.encoder.is_none() && self.vector_offset > 0 {
            let [_, obs_dim] = obs.dims();
            return obs.narrow(1, self.vector_offset, obs_dim - self.vector_offset); // [batch, vector]
        }
        features(&self.encoder, obs)
    }

    /// `obs: [batch, obs_dim]`, `a: [batch, action_dim]` -> `[batch, 1]`.
    pub fn forward(&self, obs: Tensor<2>, a: Tensor<2>) -> Tensor<2> {
        let x = Tensor::cat(vec![self.input(obs), a], 1); // [batch, features + act]
        self.head.forward(x)
    }
}

fn soft_update_encoder(t: Option<ConvEncoder>, o: &Option<ConvEncoder>, tau: f32) -> Option<ConvEncoder> {
    match (t, o) {
        (Some(t), Some(o)) => Some(t.soft_update(o, tau)),
        (t, _) => t,
    }
}

/// DDPG on burn (see the module docs).
pub struct BurnDdpg {
    config: DdpgConfig,
    device: Device,
    /// pi_theta.
    pub actor: BurnActor,
    /// Q_phi.
    pub critic: BurnCritic,
    /// pi_theta'.
    pub actor_target: BurnActor,
    /// Q_phi'.
    pub critic_target: BurnCritic,
    actor_optim: ModuleOptimizer,
    critic_optim: ModuleOptimizer,
    batch: Batch,
    updates: u64,
}

fn adam(c: &crate::fast::AdamConfig) -> ModuleOptimizer {
    burn::optim::AdamConfig::new()
        .with_beta_1(c.beta1)
        .with_beta_2(c.beta2)
        .with_epsilon(c.eps)
        .with_weight_decay((c.weight_decay != 0.0).then(|| burn::optim::decay::WeightDecayConfig::new(c.weight_decay)))
        .init()
}

impl BurnDdpg {
    /// Draws the weights from `rng`: actor (encoder, then head), then critic (encoder, then head).
    /// Without an encoder the draws equal [`crate::MlpDdpg::new`]'s, so both start identical.
    pub fn new(config: &DdpgConfig, device: DeviceKind, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        let device = device.autodiff_device();
        let enc = |rng: &mut dyn rand::RngCore| -> Result<Option<ConvEncoder>> {
            config
                .encoder
                .as_ref()
                .map(|e| ConvEncoder::init(e, &mut RngRef(rng), &device))
                .transpose()
        };
        let actor_enc = enc(rng)?;
        let head = BurnMlp::init(&config.actor_mlp(), rng, &device)?;
        let aux = match (&config.encoder, config.actor_aux_targets) {
            (Some(e), n) if n > 0 => {
                let bound = 1.0 / (e.features as f32).sqrt();
                let w: Vec<f32> = (0..e.features * n).map(|_| rng.random_range(-bound..=bound)).collect();
                let b: Vec<f32> = (0..n).map(|_| rng.random_range(-bound..=bound)).collect();
                Some(super::mlp::linear_from(&w, &b, e.features, n, &device))
            }
            _ => None,
        };
        let actor = BurnActor {
            encoder: actor_enc,
            head,
            image_only: config.asymmetric,
            aux,
            aux_bottleneck: config.actor_aux_bottleneck,
        };
        let critic_enc = if config.asymmetric { None } else { enc(rng)? };
        let vector_offset = if config.asymmetric {
            config.obs_dim - config.vector_dim()
        } else {
            0
        };
        let critic = BurnCritic {
            encoder: critic_enc,
            head: BurnMlp::init(&config.critic_mlp(), rng, &device)?,
            vector_offset,
        };
        Ok(Self::from_modules(config, device, actor, critic))
    }

    /// Builds the agent around given modules (targets are copies, fresh Adam).
    pub fn from_modules(config: &DdpgConfig, device: Device, actor: BurnActor, critic: BurnCritic) -> Self {
        Self {
            actor_target: actor.clone().no_grad(),
            critic_target: critic.clone().no_grad(),
            actor,
            critic,
            actor_optim: adam(&config.actor_adam),
            critic_optim: adam(&config.critic_adam),
            batch: Batch::new(config.batch_size, config.obs_dim, config.action_dim),
            config: config.clone(),
            device,
            updates: 0,
        }
    }

    /// The config.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// The autodiff device.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    fn tensor(&self, v: &[f32], rows: usize, cols: usize) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [rows, cols]), &self.device)
    }

    /// The deterministic action `pi(s)` for one observation.
    pub fn act(&self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        check_len("act: observation", self.config.obs_dim, obs.len())?;
        check_len("act: action", self.config.action_dim, out.len())?;
        // Inference on the plain device: a forward pass with tracked parameters that is never
        // backpropagated leaves orphaned autodiff graph entries, and burn's cleanup of them grew
        // with every call (a training run slowed to a crawl after a few thousand actions).
        let actor = self.actor.valid();
        let plain = self.device.clone().without_autodiff();
        let x = Tensor::<2>::from_data(TensorData::new(obs.to_vec(), [1, self.config.obs_dim]), &plain);
        let a = actor.forward(x);
        out.copy_from_slice(&values(&a));
        Ok(())
    }

    /// Critic loss and its autodiff gradients, eq. (2)-(3).
    fn critic_loss(&self, batch: &Batch) -> (Tensor<1>, burn::tensor::Gradients) {
        let (b, o, n) = (batch.size, self.config.obs_dim, self.config.action_dim);
        let s = self.tensor(&batch.s, b, o); // [N_b, obs]
        let a = self.tensor(&batch.a, b, n); // [N_b, act]
        let s2 = self.tensor(&batch.s2, b, o); // [N_b, obs]
        let r = self.tensor(&batch.r, b, 1); // [N_b, 1]
        let bootstrap = self.tensor(&batch.bootstrap, b, 1); // [N_b, 1]
        // --- TD(0) targets from the target nets; time-outs bootstrap, success does not ---
        let a2 = self.actor_target.forward(s2.clone()).detach(); // [N_b, act]
        let q2 = self.critic_target.forward(s2, a2).detach(); // [N_b, 1]
        let y = (r + bootstrap * q2.mul_scalar(self.config.gamma)).detach(); // [N_b, 1]
        let q = self.critic.forward(s, a); // [N_b, 1]
        let loss = (q - y).powi_scalar(2).mean(); // [1]
        let grads = loss.backward();
        (loss.detach(), grads)
    }

    /// The actor's gradients: dQ/da through the critic (not updated), inverting gradients, then
    /// backpropagation of `-(a * g_inv).sum()` into the actor, eq. (4). Returns mean Q too.
    fn actor_loss(&self, batch: &Batch) -> (f32, burn::tensor::Gradients) {
        let (b, o) = (batch.size, self.config.obs_dim);
        let s = self.tensor(&batch.s, b, o); // [N_b, obs]
        let x = self.actor.input(s.clone()); // [N_b, features], tracked
        let a = self.actor.head.forward(self.actor.head_input(x.clone())); // [N_b, act], tracked
        let a_leaf = a.clone().detach().require_grad(); // cut: the critic's graph ends here
        // Only dQ/da is needed: the critic's image features are constants here, which saves a
        // backward pass through its encoder.
        let f = if self.critic.encoder.is_some() {
            // through the plain-device critic: a tracked encoder forward that is never
            // backpropagated would leave an orphaned autodiff graph behind at every update
            let plain = self.device.clone().without_autodiff();
            let s_plain = Tensor::<2>::from_data(TensorData::new(batch.s.clone(), [b, o]), &plain);
            let f = self.critic.valid().input(s_plain);
            Tensor::<2>::from_data(f.into_data(), &self.device)
        } else {
            self.critic.input(s.clone()).detach()
        }; // [N_b, features + vector]
        let q_mean = self.critic.head.forward(Tensor::cat(vec![f, a_leaf.clone()], 1)).mean(); // [1]
        let mean_q = values(&q_mean.clone().detach())[0];
        let critic_grads = q_mean.backward();
        let dq_da = a_leaf.grad(&critic_grads).expect("the action leaf requires a gradient"); // [N_b, act]
        let a_vals = values(&a.clone().detach());
        let mut g = values(&dq_da);
        // --- inverting gradients bound each action component ---
        invert_gradients(&mut g, &a_vals, &self.config.action_bounds);
        let g = self.tensor(&g, b, self.config.action_dim); // constant
        // d(-(a * g).sum())/da = -g: ascent on Q with the inverted gradient.
        let loss = (a * g).sum().neg();
        // --- auxiliary loss: the image features predict the robot's perceived vector ---
        let loss = match &self.actor.aux {
            Some(aux) => {
                let n = self.config.actor_aux_targets;
                let target = s.narrow(1, o - self.config.vector_dim(), n).detach(); // [N_b, n]
                let err = (aux.forward(x) - target).powi_scalar(2).sum(); // [1]
                loss + err.mul_scalar(self.config.actor_aux_weight / n as f32)
            }
            None => loss,
        };
        (mean_q, loss.backward())
    }

    /// One update on a batch sampled from `replay` with `rng`.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> Result<UpdateStats> {
        let mut batch = std::mem::replace(&mut self.batch, Batch::new(0, 0, 0));
        let res = replay
            .sample_into(rng, &mut batch)
            .map(|_| self.update_with_batch(&batch));
        self.batch = batch;
        res
    }

    /// One update on a given batch.
    pub fn update_with_batch(&mut self, batch: &Batch) -> UpdateStats {
        let (loss, grads) = self.critic_loss(batch);
        let grads = GradientsParams::from_grads(grads, &self.critic);
        let critic = self.critic.clone();
        self.critic = self.critic_optim.step(self.config.critic_adam.lr as f64, critic, grads);
        let (mean_q, grads) = self.actor_loss(batch);
        let grads = GradientsParams::from_grads(grads, &self.actor);
        let actor = self.actor.clone();
        self.actor = self.actor_optim.step(self.config.actor_adam.lr as f64, actor, grads);
        // --- soft target updates ---
        let tau = self.config.tau;
        let BurnCritic {
            encoder,
            head,
            vector_offset,
        } = std::mem::replace(&mut self.critic_target, self.critic.clone());
        self.critic_target = BurnCritic {
            encoder: soft_update_encoder(encoder, &self.critic.encoder, tau),
            head: soft_update_mlp(head, &self.critic.head, tau),
            vector_offset,
        };
        let BurnActor {
            encoder,
            head,
            image_only,
            aux,
            aux_bottleneck,
        } = std::mem::replace(&mut self.actor_target, self.actor.clone());
        self.actor_target = BurnActor {
            encoder: soft_update_encoder(encoder, &self.actor.encoder, tau),
            head: soft_update_mlp(head, &self.actor.head, tau),
            image_only,
            aux: match (aux, &self.actor.aux) {
                (Some(t), Some(o)) => Some(soft_linear(t, o, tau)),
                (t, _) => t,
            },
            aux_bottleneck,
        };
        self.updates += 1;
        UpdateStats {
            critic_loss: values(&loss)[0],
            mean_q,
        }
    }

    /// Gradients of the MLP heads at the current parameters, in the fast path's flat layout
    /// (for the gradient checks; encoder gradients are not included).
    pub fn head_gradients(&self, batch: &Batch) -> DdpgGradients {
        let (loss, grads) = self.critic_loss(batch);
        let critic = flat_grads(&self.critic.head, &grads);
        let (_, grads) = self.actor_loss(batch);
        let actor = flat_grads(&self.actor.head, &grads);
        DdpgGradients {
            critic,
            actor,
            critic_loss: values(&loss)[0],
        }
    }
}

fn flat_grads(mlp: &BurnMlp, grads: &burn::tensor::Gradients) -> Vec<f32> {
    let mut out = Vec::new();
    for layer in &mlp.layers {
        let w = layer.weight.val().grad(grads).expect("weight has a gradient");
        out.extend(values(&w));
        let b = layer
            .bias
            .as_ref()
            .expect("layers have biases")
            .val()
            .grad(grads)
            .expect("bias has a gradient");
        out.extend(values(&b));
    }
    out
}

/// Lets a `&mut dyn RngCore` be passed where `impl Rng` is expected.
struct RngRef<'a>(&'a mut dyn rand::RngCore);

impl rand::RngCore for RngRef<'_> {
    fn next_u32(&mut self) -> u32 {
        self.0.next_u32()
    }
    fn next_u64(&mut self) -> u64 {
        self.0.next_u64()
    }
    fn fill_bytes(&mut self, dst: &mut [u8]) {
        self.0.fill_bytes(dst)
    }
}

// --- checkpoint plumbing: every parameter by name, with its ParamId so that the optimiser
// state (keyed by id) applies again after loading ---

/// Collected tensors to save: name, shape, values, param id.
type Saved = Vec<(String, Vec<usize>, Vec<f32>, u64)>;

fn save_param<const D: usize>(out: &mut Saved, name: String, p: &Param<Tensor<D>>) {
    let v = p.val();
    out.push((name, v.dims().to_vec(), values(&v), p.id.val()));
}

fn save_linear(out: &mut Saved, name: &str, l: &Linear) {
    save_param(out, format!("{name}.weight"), &l.weight);
    if let Some(b) = &l.bias {
        save_param(out, format!("{name}.bias"), b);
    }
}

fn save_encoder(out: &mut Saved, name: &str, e: &Option<ConvEncoder>) {
    if let Some(e) = e {
        for (i, c) in e.convs.iter().enumerate() {
            save_param(out, format!("{name}.encoder.conv{i}.weight"), &c.weight);
            if let Some(b) = &c.bias {
                save_param(out, format!("{name}.encoder.conv{i}.bias"), b);
            }
        }
        save_linear(out, &format!("{name}.encoder.fc"), &e.fc);
    }
}

fn save_head(out: &mut Saved, name: &str, h: &BurnMlp) {
    for (l, layer) in h.layers.iter().enumerate() {
        save_linear(out, &format!("{name}.head.{l}"), layer);
    }
}

struct Loader<'a> {
    f: &'a SafeFile,
    meta: HashMap<String, String>,
    device: &'a Device,
}

impl Loader<'_> {
    fn param<const D: usize>(&self, name: &str, p: Param<Tensor<D>>) -> Result<Param<Tensor<D>>> {
        let shape: Vec<usize> = p.val().dims().to_vec();
        let v = self.f.read_f32(name, &shape)?;
        let dims: [usize; D] = shape.clone().try_into().expect("shape has rank D");
        let mut q = Param::from_tensor(Tensor::<D>::from_data(TensorData::new(v, dims), self.device));
        let id = self
            .meta
            .get(&format!("id.{name}"))
            .and_then(|s| s.parse::<u64>().ok())
            .ok_or_else(|| LearnError::ConfigMismatch {
                path: self.f.path().to_path_buf(),
                reason: format!("no parameter id for `{name}`"),
            })?;
        q.id = ParamId::from(id);
        Ok(q)
    }

    fn linear(&self, name: &str, l: Linear) -> Result<Linear> {
        Ok(Linear {
            weight: self.param(&format!("{name}.weight"), l.weight)?,
            bias: l.bias.map(|b| self.param(&format!("{name}.bias"), b)).transpose()?,
        })
    }

    fn encoder(&self, name: &str, e: Option<ConvEncoder>) -> Result<Option<ConvEncoder>> {
        let Some(mut e) = e else { return Ok(None) };
        let convs = std::mem::take(&mut e.convs);
        for (i, mut c) in convs.into_iter().enumerate() {
            c.weight = self.param(&format!("{name}.encoder.conv{i}.weight"), c.weight)?;
            c.bias = c
                .bias
                .map(|b| self.param(&format!("{name}.encoder.conv{i}.bias"), b))
                .transpose()?;
            e.convs.push(c);
        }
        e.fc = self.linear(&format!("{name}.encoder.fc"), e.fc)?;
        Ok(Some(e))
    }

    fn head(&self, name: &str, h: BurnMlp) -> Result<BurnMlp> {
        let BurnMlp { layers, hidden, output } = h;
        let layers = layers
            .into_iter()
            .enumerate()
            .map(|(l, layer)| self.linear(&format!("{name}.head.{l}"), layer))
            .collect::<Result<Vec<_>>>()?;
        Ok(BurnMlp { layers, hidden, output })
    }

    fn optim(&self, name: &str, optim: ModuleOptimizer) -> Result<ModuleOptimizer> {
        let n = self.f.meta_usize(&format!("{name}.bytes"))?;
        let bytes = self.f.read_u8(name, &[n])?;
        optim
            .from_bytes(Bytes::from_bytes_vec(bytes))
            .map_err(|e| LearnError::ConfigMismatch {
                path: self.f.path().to_path_buf(),
                reason: format!("optimiser state `{name}`: {e:?}"),
            })
    }
}

impl BurnDdpg {
    /// Saves networks, targets (safetensors tensors named `actor.head.0.weight`, ...), their
    /// parameter ids and both Adam states (burnpack bytes, as u8 tensors) in one file, atomically.
    pub fn save(&self, path: &std::path::Path) -> Result<()> {
        let mut saved = Saved::new();
        for (name, enc, head) in [
            ("actor", &self.actor.encoder, &self.actor.head),
            ("actor_target", &self.actor_target.encoder, &self.actor_target.head),
        ]
        .into_iter()
        .chain([
            ("critic", &self.critic.encoder, &self.critic.head),
            ("critic_target", &self.critic_target.encoder, &self.critic_target.head),
        ]) {
            save_encoder(&mut saved, name, enc);
            save_head(&mut saved, name, head);
        }
        for (name, aux) in [
            ("actor.aux", &self.actor.aux),
            ("actor_target.aux", &self.actor_target.aux),
        ] {
            if let Some(l) = aux {
                save_linear(&mut saved, name, l);
            }
        }
        let optim_err = |e: String| LearnError::ConfigMismatch {
            path: path.to_path_buf(),
            reason: format!("cannot serialise the optimiser state: {e}"),
        };
        let actor_optim = self
            .actor_optim
            .into_bytes()
            .map_err(|e| optim_err(format!("{e:?}")))?
            .to_vec();
        let critic_optim = self
            .critic_optim
            .into_bytes()
            .map_err(|e| optim_err(format!("{e:?}")))?
            .to_vec();
        let mut meta: HashMap<String, String> = saved
            .iter()
            .map(|(n, _, _, id)| (format!("id.{n}"), id.to_string()))
            .collect();
        meta.insert("updates".into(), self.updates.to_string());
        meta.insert("actor_optim.bytes".into(), actor_optim.len().to_string());
        meta.insert("critic_optim.bytes".into(), critic_optim.len().to_string());
        meta.insert("format".into(), "within-reach-learn burn-ddpg v1".into());
        let mut tensors: Vec<TensorOut<'_>> = saved
            .iter()
            .map(|(n, s, v, _)| TensorOut::F32(n.clone(), s.clone(), v))
            .collect();
        tensors.push(TensorOut::U8(
            "actor_optim".into(),
            vec![actor_optim.len()],
            &actor_optim,
        ));
        tensors.push(TensorOut::U8(
            "critic_optim".into(),
            vec![critic_optim.len()],
            &critic_optim,
        ));
        save_safetensors(path, tensors, meta)
    }

    /// Loads what [`BurnDdpg::save`] wrote, for modules shaped by `config`; a missing or
    /// mis-shaped tensor is an error naming the file and the tensor.
    pub fn load(path: &std::path::Path, config: &DdpgConfig, device: DeviceKind) -> Result<Self> {
        let f = SafeFile::open(path)?;
        // Shapes come from the config; every value is then overwritten from the file.
        let mut shell = Self::new(
            config,
            device,
            &mut <rand_chacha::ChaCha8Rng as rand::SeedableRng>::seed_from_u64(0),
        )?;
        let loader = Loader {
            f: &f,
            meta: f.metadata(),
            device: &shell.device,
        };
        let a = std::mem::replace(&mut shell.actor, shell.actor_target.clone());
        shell.actor = BurnActor {
            encoder: loader.encoder("actor", a.encoder)?,
            head: loader.head("actor", a.head)?,
            image_only: a.image_only,
            aux: a.aux.map(|l| loader.linear("actor.aux", l)).transpose()?,
            aux_bottleneck: a.aux_bottleneck,
        };
        let c = std::mem::replace(&mut shell.critic, shell.critic_target.clone());
        shell.critic = BurnCritic {
            encoder: loader.encoder("critic", c.encoder)?,
            head: loader.head("critic", c.head)?,
            vector_offset: c.vector_offset,
        };
        let at = shell.actor_target.clone();
        shell.actor_target = BurnActor {
            encoder: loader.encoder("actor_target", at.encoder)?,
            head: loader.head("actor_target", at.head)?,
            image_only: at.image_only,
            aux: at.aux.map(|l| loader.linear("actor_target.aux", l)).transpose()?,
            aux_bottleneck: at.aux_bottleneck,
        }
        .no_grad();
        let ct = shell.critic_target.clone();
        shell.critic_target = BurnCritic {
            encoder: loader.encoder("critic_target", ct.encoder)?,
            head: loader.head("critic_target", ct.head)?,
            vector_offset: ct.vector_offset,
        }
        .no_grad();
        shell.actor_optim = loader.optim("actor_optim", adam(&config.actor_adam))?;
        shell.critic_optim = loader.optim("critic_optim", adam(&config.critic_adam))?;
        shell.updates = f.meta_usize("updates")? as u64;
        Ok(shell)
    }
}

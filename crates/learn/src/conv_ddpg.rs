//! Asymmetric DDPG from pixels on the fast path: the actor is a conv encoder
//! ([`ConvStack`], optional spatial soft-argmax) -> linear + ReLU -> MLP head, with an optional
//! auxiliary linear head on the features; the critic is an MLP on the observation's vector part
//! and the action. The same network, losses and steps as [`crate::burn_nets::BurnDdpg`] in its
//! asymmetric mode (the fixation stages' setting), hand-written forward and backward passes
//! instead of autodiff: an update at stage 1's sizes is several times cheaper (see
//! `within-reach bench learn`), and tests check both paths agree.
//!
//! One update (Section II.A of the paper, Lillicrap et al. 2016):
//! 1. TD(0) targets from the target nets, eq. (2)-(3): `y = r + gamma * bootstrap * Q'(v', pi'(s'))`
//!    (`v` the vector part, `s` the whole observation; only success is terminal);
//! 2. critic step on `mean (Q(v, a) - y)^2`;
//! 3. actor step: `dQ/da` at `a = pi(s)` through the just-updated critic, bounded by inverting
//!    gradients, eq. (4), plus the auxiliary loss `w / n * sum (aux(s) - v[..n])^2`;
//! 4. soft update of both targets with tau.
//!
//! Every pass runs with denormals flushed to zero ([`FlushDenormals`]; `flush_denormals` turns it
//! off): a trained soft-argmax encoder can make them, and on random replay rows they made an
//! update 2.7x slower.

use std::collections::HashMap;
use std::path::Path;

use rand::Rng;

use crate::activation::Activation;
use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::ddpg_config::DdpgConfig;
use crate::error::{LearnError, Result, check_len, invalid};
use crate::fast::conv::{ConvStack, ConvWorkspace};
use crate::fast::{Adam, FastMlp, FlushDenormals, MlpConfig, MlpWorkspace, soft_update};
use crate::inverting::invert_gradients;
use crate::mlp_ddpg::{UpdateStats, concat_rows, push_mlp_tensors, read_mlp};
use crate::replay::{Batch, ReplayBuffer};

/// The checkpoint format tag in the safetensors metadata.
pub const FORMAT: &str = "within-reach-learn conv-ddpg v1";

/// pi_theta from pixels: conv stack, `fc` (ReLU), optional `aux`, MLP `head`.
#[derive(Debug, Clone, PartialEq)]
pub struct ConvActor {
    /// The conv layers (and the soft-argmax).
    pub convs: ConvStack,
    /// Conv output -> features, ReLU.
    pub fc: FastMlp,
    /// Features -> the first `actor_aux_targets` values of the vector part (linear).
    pub aux: Option<FastMlp>,
    /// Features (or the aux predictions, in bottleneck mode) -> action.
    pub head: FastMlp,
    bottleneck: bool,
}

/// The actor's shapes for `config`.
fn actor_configs(config: &DdpgConfig) -> Result<(MlpConfig, Option<MlpConfig>, MlpConfig)> {
    let enc = config
        .encoder
        .as_ref()
        .ok_or_else(|| invalid("ddpg.encoder", "the conv path needs an encoder"))?;
    if !config.asymmetric {
        return Err(invalid(
            "ddpg.asymmetric",
            "the fast conv path is asymmetric only (the critic without an encoder); use conv_backend = \"burn\"",
        ));
    }
    let fc = MlpConfig::new(vec![enc.flat_size(), enc.features], Activation::Relu, Activation::Relu);
    let aux = (config.actor_aux_targets > 0).then(|| {
        MlpConfig::new(
            vec![enc.features, config.actor_aux_targets],
            Activation::Relu,
            Activation::Identity,
        )
    });
    Ok((fc, aux, config.actor_mlp()))
}

impl ConvActor {
    /// Draws in [`crate::burn_nets::BurnDdpg::new`]'s order: conv layers, fc, head, aux.
    fn new(config: &DdpgConfig, rng: &mut impl Rng) -> Result<Self> {
        let (fc, aux, head) = actor_configs(config)?;
        let convs = ConvStack::new(config.encoder.as_ref().expect("checked"), rng)?;
        let fc = FastMlp::new(&fc, rng)?;
        let head = FastMlp::new(&head, rng)?;
        let aux = aux.map(|c| FastMlp::new(&c, rng)).transpose()?;
        Ok(Self {
            convs,
            fc,
            aux,
            head,
            bottleneck: config.actor_aux_bottleneck,
        })
    }

    /// All parameters in one vector: conv layers, fc, head, aux (the layout of
    /// [`ConvDdpg::gradients`]).
    pub fn flat_params(&self) -> Vec<f32> {
        let mut out = self.convs.params.clone();
        out.extend(&self.fc.params);
        out.extend(&self.head.params);
        if let Some(a) = &self.aux {
            out.extend(&a.params);
        }
        out
    }

    fn workspace(&self, batch: usize) -> ActorWs {
        let head_in = self.head.input_size();
        let feat = self.fc.output_size();
        ActorWs {
            conv: self.convs.workspace(batch),
            fc: self.fc.workspace(batch),
            aux: self.aux.as_ref().map(|a| a.workspace(batch)),
            head: self.head.workspace(batch),
            d_head_in: vec![0.0; batch * head_in],
            d_aux: vec![0.0; batch * self.aux.as_ref().map_or(0, |a| a.output_size())],
            d_feat: vec![0.0; batch * feat],
            d_feat2: vec![0.0; batch * feat],
            d_kp: vec![0.0; batch * self.convs.output_size()],
        }
    }

    /// `batch` observation rows of width `obs_dim` (pixels first) -> actions `[batch, act]`.
    fn forward<'w>(&self, s: &[f32], obs_dim: usize, batch: usize, ws: &'w mut ActorWs) -> &'w [f32] {
        let kp = self.convs.forward(s, obs_dim, batch, &mut ws.conv); // [B, keypoints]
        let feat = self.fc.forward(kp, batch, &mut ws.fc); // [B, features]
        let head_in = match (&self.aux, ws.aux.as_mut()) {
            (Some(aux), Some(aws)) => {
                let pred = aux.forward(feat, batch, aws); // [B, n_aux]
                if self.bottleneck { pred } else { feat }
            }
            _ => feat,
        };
        self.head.forward(head_in, batch, &mut ws.head) // [B, act]
    }

    /// Backward after [`ConvActor::forward`]: `d_a` is dL/da; with `aux = Some((targets, w))`
    /// the auxiliary loss `w / n * sum (pred - target)^2` is added (`targets` rows of width
    /// `stride`, the first `n` values of each).
    fn backward(
        &self,
        batch: usize,
        ws: &mut ActorWs,
        d_a: &[f32],
        aux_targets: Option<(&[f32], usize, f32)>,
        g: &mut ActorGrads,
    ) {
        let ActorWs {
            conv,
            fc,
            aux: aux_ws,
            head,
            d_head_in,
            d_aux,
            d_feat,
            d_feat2,
            d_kp,
        } = ws;
        let feat_w = self.fc.output_size();
        let feat = self.fc.output(batch, fc);
        let hin = self.head.input_size();
        let d_head_in = &mut d_head_in[..batch * hin];
        let d_feat = &mut d_feat[..batch * feat_w];
        match (&self.aux, aux_ws.as_mut()) {
            (Some(aux), Some(aws)) => {
                let n = aux.output_size();
                let head_in = if self.bottleneck { aux.output(batch, aws) } else { feat };
                self.head
                    .backward(head_in, batch, head, d_a, Some(&mut g.head), Some(d_head_in));
                let d_aux = &mut d_aux[..batch * n];
                let pred = aux.output(batch, aws);
                match aux_targets {
                    Some((t, stride, w)) => {
                        let k = 2.0 * w / n as f32;
                        for ((d, p), tr) in d_aux
                            .chunks_exact_mut(n)
                            .zip(pred.chunks_exact(n))
                            .zip(t.chunks(stride))
                        {
                            for ((d, &p), &t) in d.iter_mut().zip(p).zip(&tr[..n]) {
                                *d = k * (p - t);
                            }
                        }
                    }
                    None => d_aux.fill(0.0),
                }
                if self.bottleneck {
                    d_aux.iter_mut().zip(d_head_in.iter()).for_each(|(d, &h)| *d += h);
                }
                let d_feat2 = &mut d_feat2[..batch * feat_w];
                aux.backward(feat, batch, aws, d_aux, Some(&mut g.aux), Some(d_feat2));
                if self.bottleneck {
                    d_feat.copy_from_slice(d_feat2);
                } else {
                    d_feat
                        .iter_mut()
                        .zip(d_head_in.iter())
                        .zip(d_feat2.iter())
                        .for_each(|((d, &h), &a)| *d = h + a);
                }
            }
            _ => {
                self.head
                    .backward(feat, batch, head, d_a, Some(&mut g.head), Some(d_feat));
            }
        }
        let d_kp = &mut d_kp[..batch * self.convs.output_size()];
        let kp = &conv.features()[..batch * self.convs.output_size()];
        self.fc.backward(kp, batch, fc, d_feat, Some(&mut g.fc), Some(d_kp));
        self.convs.backward(batch, conv, d_kp, &mut g.conv);
    }

    fn soft_update(&mut self, online: &Self, tau: f32) {
        soft_update(&mut self.convs.params, &online.convs.params, tau);
        soft_update(&mut self.fc.params, &online.fc.params, tau);
        soft_update(&mut self.head.params, &online.head.params, tau);
        if let (Some(t), Some(o)) = (&mut self.aux, &online.aux) {
            soft_update(&mut t.params, &o.params, tau);
        }
    }
}

struct ActorWs {
    conv: ConvWorkspace,
    fc: MlpWorkspace,
    aux: Option<MlpWorkspace>,
    head: MlpWorkspace,
    d_head_in: Vec<f32>,
    d_aux: Vec<f32>,
    d_feat: Vec<f32>,
    d_feat2: Vec<f32>,
    d_kp: Vec<f32>,
}

/// The actor's gradients, one vector per part.
#[derive(Debug, Clone)]
struct ActorGrads {
    conv: Vec<f32>,
    fc: Vec<f32>,
    head: Vec<f32>,
    aux: Vec<f32>,
}

impl ActorGrads {
    fn new(a: &ConvActor) -> Self {
        Self {
            conv: vec![0.0; a.convs.params.len()],
            fc: vec![0.0; a.fc.params.len()],
            head: vec![0.0; a.head.params.len()],
            aux: vec![0.0; a.aux.as_ref().map_or(0, |x| x.params.len())],
        }
    }

    fn flat(&self) -> Vec<f32> {
        [&self.conv, &self.fc, &self.head, &self.aux]
            .into_iter()
            .flatten()
            .copied()
            .collect()
    }
}

/// Adam states of the actor's parts.
#[derive(Debug, Clone, PartialEq)]
struct ActorAdam {
    conv: Adam,
    fc: Adam,
    head: Adam,
    aux: Adam,
}

impl ActorAdam {
    fn new(config: &DdpgConfig, a: &ConvActor) -> Self {
        let c = config.actor_adam;
        Self {
            conv: Adam::new(c, a.convs.params.len()),
            fc: Adam::new(c, a.fc.params.len()),
            head: Adam::new(c, a.head.params.len()),
            aux: Adam::new(c, a.aux.as_ref().map_or(0, |x| x.params.len())),
        }
    }

    fn parts(&mut self) -> [(&'static str, &mut Adam); 4] {
        [
            ("conv", &mut self.conv),
            ("fc", &mut self.fc),
            ("head", &mut self.head),
            ("aux", &mut self.aux),
        ]
    }
}

/// Asymmetric DDPG from pixels on the fast path (see the module docs).
pub struct ConvDdpg {
    config: DdpgConfig,
    /// pi_theta.
    pub actor: ConvActor,
    /// pi_theta'.
    pub actor_target: ConvActor,
    /// Q_phi, on `[vector part | action]`.
    pub critic: FastMlp,
    /// Q_phi'.
    pub critic_target: FastMlp,
    actor_adam: ActorAdam,
    critic_adam: Adam,
    updates: u64,
    batch: Batch,
    /// One per thread ([`DdpgConfig::threads`]), each with its rows of the batch.
    shards: Vec<Shard>,
    act1: ActorWs,
    critic_ws: MlpWorkspace,
    critic_in: Vec<f32>,
    d_critic_in: Vec<f32>,
    y: Vec<f32>,
    d_q: Vec<f32>,
    a2: Vec<f32>,
    a_pi: Vec<f32>,
    d_a: Vec<f32>,
    critic_grads: Vec<f32>,
    /// Run every pass with denormals flushed to zero (default true, see [`FlushDenormals`]);
    /// false gives IEEE arithmetic, for measuring what the flush saves.
    pub flush_denormals: bool,
}

/// A thread's rows `[r0, r0 + rows)` of the batch: the actor passes over them, their gradient.
struct Shard {
    r0: usize,
    rows: usize,
    ws: ActorWs,
    grads: ActorGrads,
    /// pi'(s') and pi(s) of the rows, `[rows, act]`.
    a2: Vec<f32>,
    a_pi: Vec<f32>,
}

/// Runs `f` on every shard, in parallel with more than one (shard 0 on this thread, the others
/// on rayon's persistent pool: spawning threads per call cost a third of the 2-thread gain inside
/// the training loop).
fn on_shards(shards: &mut [Shard], flush: bool, f: impl Fn(&mut Shard) + Sync) {
    match shards {
        [only] => f(only),
        [first, rest @ ..] => rayon::in_place_scope(|scope| {
            let f = &f;
            for sh in rest.iter_mut() {
                scope.spawn(move |_| {
                    // MXCSR is per thread: the worker flushes as the caller does
                    let _flush = flush.then(FlushDenormals::new);
                    f(sh)
                });
            }
            f(first);
        }),
        [] => {}
    }
}

impl ConvDdpg {
    /// Initialises the networks from `rng` in the burn path's draw order (actor: conv layers,
    /// fc, head, aux; then the critic), so both start from the same weights.
    pub fn new(config: &DdpgConfig, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        let actor = ConvActor::new(config, rng)?;
        let critic = FastMlp::new(&config.critic_mlp(), rng)?;
        Ok(Self::from_networks(config, actor, critic))
    }

    fn from_networks(config: &DdpgConfig, actor: ConvActor, critic: FastMlp) -> Self {
        let (b, o, n) = (config.batch_size, config.obs_dim, config.action_dim);
        let ci = config.critic_mlp().input();
        Self {
            actor_adam: ActorAdam::new(config, &actor),
            critic_adam: Adam::new(config.critic_adam, critic.params.len()),
            critic_grads: vec![0.0; critic.params.len()],
            shards: {
                let threads = config.threads.clamp(1, b);
                (0..threads)
                    .map(|t| {
                        let (r0, r1) = (b * t / threads, b * (t + 1) / threads);
                        Shard {
                            r0,
                            rows: r1 - r0,
                            ws: actor.workspace(r1 - r0),
                            grads: ActorGrads::new(&actor),
                            a2: vec![0.0; (r1 - r0) * n],
                            a_pi: vec![0.0; (r1 - r0) * n],
                        }
                    })
                    .collect()
            },
            act1: actor.workspace(1),
            critic_ws: critic.workspace(b),
            critic_in: vec![0.0; b * ci],
            d_critic_in: vec![0.0; b * ci],
            y: vec![0.0; b],
            d_q: vec![0.0; b],
            a2: vec![0.0; b * n],
            a_pi: vec![0.0; b * n],
            d_a: vec![0.0; b * n],
            batch: Batch::new(b, o, n),
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor,
            critic,
            config: config.clone(),
            updates: 0,
            flush_denormals: true,
        }
    }

    /// The config.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The deterministic action `pi(s)` for one observation.
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        check_len("act: observation", self.config.obs_dim, obs.len())?;
        check_len("act: action", self.config.action_dim, out.len())?;
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        out.copy_from_slice(self.actor.forward(obs, self.config.obs_dim, 1, &mut self.act1));
        Ok(())
    }

    /// One update on N_b transitions sampled from `replay` with `rng`.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> Result<UpdateStats> {
        check_len(
            "update: replay observation width",
            self.config.obs_dim,
            replay.obs_dim(),
        )?;
        check_len("update: replay action width", self.config.action_dim, replay.act_dim())?;
        let mut batch = std::mem::replace(&mut self.batch, Batch::new(0, 0, 0));
        let res = replay.sample_into(rng, &mut batch);
        let out = res.map(|_| self.update_on(&batch));
        self.batch = batch;
        out
    }

    /// One update on a given batch (size must be N_b).
    pub fn update_with_batch(&mut self, batch: &Batch) -> Result<UpdateStats> {
        check_len("batch size", self.config.batch_size, batch.size)?;
        check_len("batch s", self.config.batch_size * self.config.obs_dim, batch.s.len())?;
        Ok(self.update_on(batch))
    }

    /// The conv passes that need no gradient yet, over the shards: pi'(s') for the TD targets and
    /// pi(s) for the actor step (the critic's step does not change the actor, so both can run
    /// first). The shards keep pi(s)'s activations for the backward pass.
    fn actor_forwards(&mut self, batch: &Batch) {
        let (o, n) = (self.config.obs_dim, self.config.action_dim);
        let (actor, target) = (&self.actor, &self.actor_target);
        on_shards(&mut self.shards, self.flush_denormals, |sh| {
            let rows = sh.r0 * o..(sh.r0 + sh.rows) * o;
            let a2 = target.forward(&batch.s2[rows.clone()], o, sh.rows, &mut sh.ws); // [rows, act]
            sh.a2.copy_from_slice(a2);
            let a = actor.forward(&batch.s[rows], o, sh.rows, &mut sh.ws); // [rows, act]
            sh.a_pi.copy_from_slice(a);
        });
        for sh in &self.shards {
            self.a2[sh.r0 * n..(sh.r0 + sh.rows) * n].copy_from_slice(&sh.a2);
            self.a_pi[sh.r0 * n..(sh.r0 + sh.rows) * n].copy_from_slice(&sh.a_pi);
        }
    }

    /// Steps 1-2's gradient (after [`ConvDdpg::actor_forwards`]): returns the critic loss; the
    /// gradient is in `critic_grads`.
    fn critic_gradients(&mut self, batch: &Batch) -> f32 {
        let (b, o, n) = (batch.size, self.config.obs_dim, self.config.action_dim);
        let vd = self.config.vector_dim();
        let ci = &mut self.critic_in[..b * (vd + n)];
        // --- TD(0) targets from the target nets, eq. (2)-(3) ---
        concat_rows(&batch.s2, o, vd, &self.a2[..b * n], n, ci); // [B, vector + act]
        let q2 = self.critic_target.forward(ci, b, &mut self.critic_ws); // [B, 1]
        for (((y, &r), &boot), &q2) in self.y.iter_mut().zip(&batch.r).zip(&batch.bootstrap).zip(q2) {
            // time-outs keep bootstrap = 1: only success is terminal
            *y = r + self.config.gamma * boot * q2;
        }
        // --- critic loss mean (Q(v, a) - y)^2 and its gradient ---
        concat_rows(&batch.s, o, vd, &batch.a, n, ci);
        let q = self.critic.forward(ci, b, &mut self.critic_ws); // [B, 1]
        let mut sq = 0.0f64;
        for ((d, &q), &y) in self.d_q.iter_mut().zip(q).zip(&self.y) {
            let e = q - y;
            sq += (e * e) as f64;
            *d = 2.0 * e / b as f32;
        }
        self.critic.backward(
            ci,
            b,
            &mut self.critic_ws,
            &self.d_q[..b],
            Some(&mut self.critic_grads),
            None,
        );
        (sq / b as f64) as f32
    }

    /// Step 3's gradient, eq. (4) with inverting gradients and the auxiliary loss, through the
    /// current critic: returns mean Q(v, pi(s)); the gradient ends up in shard 0's `grads`.
    fn actor_gradients(&mut self, batch: &Batch) -> f32 {
        let (b, o, n) = (batch.size, self.config.obs_dim, self.config.action_dim);
        let vd = self.config.vector_dim();
        let ci = &mut self.critic_in[..b * (vd + n)];
        concat_rows(&batch.s, o, vd, &self.a_pi[..b * n], n, ci);
        let q = self.critic.forward(ci, b, &mut self.critic_ws); // [B, 1]
        let mean_q = (q.iter().map(|&v| v as f64).sum::<f64>() / b as f64) as f32;
        // d(mean Q)/dQ = 1/N_b; dQ/d[v | a] through the critic, no critic parameter gradients
        self.d_q[..b].fill(1.0 / b as f32);
        self.critic.backward(
            ci,
            b,
            &mut self.critic_ws,
            &self.d_q[..b],
            None,
            Some(&mut self.d_critic_in[..b * (vd + n)]),
        );
        for (da, row) in self.d_a[..b * n]
            .chunks_exact_mut(n)
            .zip(self.d_critic_in.chunks_exact(vd + n))
        {
            da.copy_from_slice(&row[vd..]); // dQ/da, the ascent direction
        }
        // --- inverting gradients (Hausknecht & Stone 2016) bound each action component ---
        invert_gradients(&mut self.d_a[..b * n], &self.a_pi[..b * n], &self.config.action_bounds);
        // Q is maximised: the loss gradient is the negative of the ascent direction
        self.d_a[..b * n].iter_mut().for_each(|g| *g = -*g);
        // --- auxiliary loss: the image features predict the first values of the vector part ---
        let (actor, d_a) = (&self.actor, &self.d_a);
        let (aux_n, aux_w) = (self.config.actor_aux_targets, self.config.actor_aux_weight);
        on_shards(&mut self.shards, self.flush_denormals, |sh| {
            let aux = (aux_n > 0).then(|| (&batch.s[sh.r0 * o + o - vd..(sh.r0 + sh.rows) * o], o, aux_w));
            let d_a = &d_a[sh.r0 * n..(sh.r0 + sh.rows) * n];
            actor.backward(sh.rows, &mut sh.ws, d_a, aux, &mut sh.grads);
        });
        // the shards' sums, in shard order (deterministic for a given thread count)
        if let [first, rest @ ..] = self.shards.as_mut_slice() {
            for other in rest.iter() {
                for (g, t) in [
                    (&mut first.grads.conv, &other.grads.conv),
                    (&mut first.grads.fc, &other.grads.fc),
                    (&mut first.grads.head, &other.grads.head),
                    (&mut first.grads.aux, &other.grads.aux),
                ] {
                    g.iter_mut().zip(t).for_each(|(g, t)| *g += t);
                }
            }
        }
        mean_q
    }

    fn update_on(&mut self, batch: &Batch) -> UpdateStats {
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        self.actor_forwards(batch);
        let critic_loss = self.critic_gradients(batch);
        self.critic_adam.step(&mut self.critic.params, &self.critic_grads);
        let mean_q = self.actor_gradients(batch);
        let g = &self.shards[0].grads;
        let a = &mut self.actor;
        let ad = &mut self.actor_adam;
        ad.conv.step(&mut a.convs.params, &g.conv);
        ad.fc.step(&mut a.fc.params, &g.fc);
        ad.head.step(&mut a.head.params, &g.head);
        if let Some(aux) = &mut a.aux {
            ad.aux.step(&mut aux.params, &g.aux);
        }
        // --- soft target updates ---
        let tau = self.config.tau;
        soft_update(&mut self.critic_target.params, &self.critic.params, tau);
        self.actor_target.soft_update(&self.actor, tau);
        self.updates += 1;
        UpdateStats { critic_loss, mean_q }
    }

    /// Both gradients at the current parameters, without a step: the critic's (flat
    /// [`FastMlp`] layout) and the actor's (the layout of [`ConvActor::flat_params`]), and
    /// the critic loss.
    pub fn gradients(&mut self, batch: &Batch) -> Result<crate::mlp_ddpg::DdpgGradients> {
        check_len("batch size", self.config.batch_size, batch.size)?;
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        self.actor_forwards(batch);
        let critic_loss = self.critic_gradients(batch);
        self.actor_gradients(batch);
        Ok(crate::mlp_ddpg::DdpgGradients {
            critic: self.critic_grads.clone(),
            actor: self.shards[0].grads.flat(),
            critic_loss,
        })
    }

    /// Saves networks, targets, Adam moments and counters to one safetensors file (atomic):
    /// `{net}.encoder.conv{i}.weight` (`[c_out, c_in, k, k]`) and `.bias`, `{net}.encoder.fc.0.*`,
    /// `{net}.head.{l}.*`, `{net}.aux.0.*` for `actor` and `actor_target`; `critic.{l}.*`,
    /// `critic_target.{l}.*`; `adam.actor.{part}.m/v`, `adam.critic.m/v`.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut tensors = Vec::new();
        for (name, a) in [("actor", &self.actor), ("actor_target", &self.actor_target)] {
            for (i, s) in a.convs.layers().iter().enumerate() {
                let p = &a.convs.params;
                tensors.push(TensorOut::F32(
                    format!("{name}.encoder.conv{i}.weight"),
                    vec![s.c_out, s.c_in, s.k, s.k],
                    &p[s.w_off..s.b_off],
                ));
                tensors.push(TensorOut::F32(
                    format!("{name}.encoder.conv{i}.bias"),
                    vec![s.c_out],
                    &p[s.b_off..s.b_off + s.c_out],
                ));
            }
            push_mlp_tensors(&mut tensors, &format!("{name}.encoder.fc"), &a.fc);
            push_mlp_tensors(&mut tensors, &format!("{name}.head"), &a.head);
            if let Some(aux) = &a.aux {
                push_mlp_tensors(&mut tensors, &format!("{name}.aux"), aux);
            }
        }
        push_mlp_tensors(&mut tensors, "critic", &self.critic);
        push_mlp_tensors(&mut tensors, "critic_target", &self.critic_target);
        let mut meta = HashMap::from([
            ("updates".to_string(), self.updates.to_string()),
            ("format".to_string(), FORMAT.to_string()),
            ("adam.critic.t".to_string(), self.critic_adam.t.to_string()),
        ]);
        let ad = &self.actor_adam;
        for (part, adam) in [("conv", &ad.conv), ("fc", &ad.fc), ("head", &ad.head), ("aux", &ad.aux)] {
            tensors.push(TensorOut::F32(
                format!("adam.actor.{part}.m"),
                vec![adam.m.len()],
                &adam.m,
            ));
            tensors.push(TensorOut::F32(
                format!("adam.actor.{part}.v"),
                vec![adam.v.len()],
                &adam.v,
            ));
            meta.insert(format!("adam.actor.{part}.t"), adam.t.to_string());
        }
        tensors.push(TensorOut::F32(
            "adam.critic.m".into(),
            vec![self.critic_adam.m.len()],
            &self.critic_adam.m,
        ));
        tensors.push(TensorOut::F32(
            "adam.critic.v".into(),
            vec![self.critic_adam.v.len()],
            &self.critic_adam.v,
        ));
        save_safetensors(path, tensors, meta)
    }

    /// Loads what [`ConvDdpg::save`] wrote, for networks shaped by `config`; a missing or
    /// mis-shaped tensor is an error naming the file and the tensor.
    pub fn load(path: &Path, config: &DdpgConfig) -> Result<Self> {
        config.validate()?;
        let f = SafeFile::open(path)?;
        if f.metadata().get("format").map(String::as_str) != Some(FORMAT) {
            return Err(LearnError::ConfigMismatch {
                path: path.to_path_buf(),
                reason: format!("not a `{FORMAT}` file"),
            });
        }
        let (fc, aux, head) = actor_configs(config)?;
        let read_actor = |name: &str| -> Result<ConvActor> {
            let mut convs = ConvStack::zeros(config.encoder.as_ref().expect("checked"))?;
            for (i, s) in convs.layers().to_vec().iter().enumerate() {
                f.read_f32_into(
                    &format!("{name}.encoder.conv{i}.weight"),
                    &[s.c_out, s.c_in, s.k, s.k],
                    &mut convs.params[s.w_off..s.b_off],
                )?;
                f.read_f32_into(
                    &format!("{name}.encoder.conv{i}.bias"),
                    &[s.c_out],
                    &mut convs.params[s.b_off..s.b_off + s.c_out],
                )?;
            }
            Ok(ConvActor {
                convs,
                fc: read_mlp(&f, &format!("{name}.encoder.fc"), &fc)?,
                aux: aux
                    .as_ref()
                    .map(|c| read_mlp(&f, &format!("{name}.aux"), c))
                    .transpose()?,
                head: read_mlp(&f, &format!("{name}.head"), &head)?,
                bottleneck: config.actor_aux_bottleneck,
            })
        };
        let mut me = Self::from_networks(
            config,
            read_actor("actor")?,
            read_mlp(&f, "critic", &config.critic_mlp())?,
        );
        me.actor_target = read_actor("actor_target")?;
        me.critic_target = read_mlp(&f, "critic_target", &config.critic_mlp())?;
        for (part, adam) in me.actor_adam.parts() {
            let n = adam.m.len();
            f.read_f32_into(&format!("adam.actor.{part}.m"), &[n], &mut adam.m)?;
            f.read_f32_into(&format!("adam.actor.{part}.v"), &[n], &mut adam.v)?;
            adam.t = f.meta_usize(&format!("adam.actor.{part}.t"))? as u64;
        }
        let n = me.critic_adam.m.len();
        f.read_f32_into("adam.critic.m", &[n], &mut me.critic_adam.m)?;
        f.read_f32_into("adam.critic.v", &[n], &mut me.critic_adam.v)?;
        me.critic_adam.t = f.meta_usize("adam.critic.t")? as u64;
        me.updates = f.meta_usize("updates")? as u64;
        Ok(me)
    }
}

//! DDPG with MLP actor and critic on the fast path (stage 3, and any vector-observation task).
//!
//! One update, Section II.A of the paper (Lillicrap et al. 2016):
//! 1. sample N_b transitions uniformly;
//! 2. TD(0) targets from the target nets, eq. (2)-(3): `y = r + gamma * bootstrap * Q'(s', pi'(s'))`
//!    (`bootstrap = 0` only at a terminal state; time-outs bootstrap);
//! 3. critic step on `mean (Q(s, a) - y)^2`;
//! 4. actor step along the deterministic policy gradient, eq. (4): `dQ/da` at `a = pi(s)` through
//!    the (just updated) critic, bounded by inverting gradients, without touching the critic;
//! 5. soft update of both targets with tau.
//!
//! Every pass runs with denormals flushed to zero (`flush_denormals`): a trained stage-3 agent's
//! update was 2.0x slower with IEEE denormals (1.44 vs 0.72 ms at the quick preset's sizes).

use std::collections::HashMap;
use std::path::Path;

use rand::Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::ddpg_config::DdpgConfig;
use crate::error::{LearnError, Result, check_len, invalid};
use crate::fast::{Adam, FastMlp, FlushDenormals, MlpWorkspace, soft_update};
use crate::inverting::invert_gradients;
use crate::replay::{Batch, ReplayBuffer};

/// Scalars from one update.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct UpdateStats {
    /// Critic loss `mean (Q(s, a) - y)^2` before the step.
    pub critic_loss: f32,
    /// Mean of `Q(s, pi(s))` in the actor step.
    pub mean_q: f32,
}

/// Gradients of one batch at the current parameters (for checks against burn's autodiff).
#[derive(Debug, Clone)]
pub struct DdpgGradients {
    /// d(critic loss)/d(critic params), flat layout of [`FastMlp`].
    pub critic: Vec<f32>,
    /// d(actor loss)/d(actor params), the actor loss being `-mean Q(s, pi(s))` with dQ/da
    /// replaced by its inverted-gradient version.
    pub actor: Vec<f32>,
    /// Critic loss.
    pub critic_loss: f32,
}

/// Rows `[r0, r1)` of a batch, as slices.
#[derive(Clone, Copy)]
struct Rows<'a> {
    n: usize,
    s: &'a [f32],
    a: &'a [f32],
    r: &'a [f32],
    s2: &'a [f32],
    bootstrap: &'a [f32],
}

impl<'a> Rows<'a> {
    fn of(b: &'a Batch, r0: usize, r1: usize, o: usize, n: usize) -> Self {
        Self {
            n: r1 - r0,
            s: &b.s[r0 * o..r1 * o],
            a: &b.a[r0 * n..r1 * n],
            r: &b.r[r0..r1],
            s2: &b.s2[r0 * o..r1 * o],
            bootstrap: &b.bootstrap[r0..r1],
        }
    }
}

/// Buffers of one shard of the batch (the whole batch with one thread, half with two).
struct Shard {
    rows: usize,
    actor: MlpWorkspace,
    critic: MlpWorkspace,
    /// `[s | a]`, `[rows, obs + act]`.
    critic_in: Vec<f32>,
    /// `[rows]`.
    y: Vec<f32>,
    /// `[rows]`.
    d_q: Vec<f32>,
    /// dQ/d(critic input), `[rows, obs + act]`.
    d_critic_in: Vec<f32>,
    /// `[rows, act]`.
    a_pi: Vec<f32>,
    /// `[rows, act]`.
    d_a: Vec<f32>,
    critic_grads: Vec<f32>,
    actor_grads: Vec<f32>,
}

impl Shard {
    fn new(rows: usize, o: usize, n: usize, actor: &FastMlp, critic: &FastMlp) -> Self {
        Self {
            rows,
            actor: actor.workspace(rows),
            critic: critic.workspace(rows),
            critic_in: vec![0.0; rows * (o + n)],
            y: vec![0.0; rows],
            d_q: vec![0.0; rows],
            d_critic_in: vec![0.0; rows * (o + n)],
            a_pi: vec![0.0; rows * n],
            d_a: vec![0.0; rows * n],
            critic_grads: vec![0.0; critic.params.len()],
            actor_grads: vec![0.0; actor.params.len()],
        }
    }
}

struct Workspace {
    batch: Batch,
    /// One shard per thread; shard 0 also receives the summed gradients.
    shards: Vec<Shard>,
    act1: MlpWorkspace,
}

/// Steps 2-3 on a shard: TD targets and the critic's parameter gradient (of the loss over the
/// whole batch of `total` rows). Returns the shard's sum of squared TD errors.
fn critic_pass(me: &MlpDdpg, rows: Rows<'_>, total: usize, sh: &mut Shard) -> f64 {
    let (cfg, critic) = (&me.config, &me.critic);
    let (b, o, n) = (rows.n, cfg.obs_dim, cfg.action_dim);
    let ci = &mut sh.critic_in[..b * (o + n)];
    // --- TD(0) targets from the target nets, eq. (2)-(3) ---
    let a2 = me.actor_target.forward(rows.s2, b, &mut sh.actor); // [rows, act]
    concat_rows(rows.s2, o, o, a2, n, ci); // [rows, obs + act]
    let y = &mut sh.y[..b];
    y.copy_from_slice(me.critic_target.forward(ci, b, &mut sh.critic)); // Q'(s', pi'(s')), [rows]
    for ((y, &r), &boot) in y.iter_mut().zip(rows.r).zip(rows.bootstrap) {
        // Time-outs keep bootstrap = 1: only success is terminal.
        *y = r + cfg.gamma * boot * *y;
    }
    // --- critic loss mean (Q(s, a) - y)^2 over the whole batch, and its gradient ---
    concat_rows(rows.s, o, o, rows.a, n, ci);
    let mut sq = 0.0f64;
    let q = critic.forward(ci, b, &mut sh.critic); // [rows, 1]
    for ((d, &q), &y) in sh.d_q.iter_mut().zip(q).zip(&sh.y) {
        let e = q - y;
        sq += (e * e) as f64;
        *d = 2.0 * e / total as f32;
    }
    critic.backward(ci, b, &mut sh.critic, &sh.d_q[..b], Some(&mut sh.critic_grads), None);
    sq
}

/// Step 4 on a shard: the actor's gradient through the critic, eq. (4), with inverting
/// gradients; the critic's parameter gradients are not computed. Returns the sum of Q(s, pi(s)).
fn actor_pass(
    cfg: &DdpgConfig,
    actor: &FastMlp,
    critic: &FastMlp,
    rows: Rows<'_>,
    total: usize,
    sh: &mut Shard,
) -> f64 {
    let (b, o, n) = (rows.n, cfg.obs_dim, cfg.action_dim);
    let ci = &mut sh.critic_in[..b * (o + n)];
    let a_pi = actor.forward(rows.s, b, &mut sh.actor); // [rows, act]
    sh.a_pi[..b * n].copy_from_slice(a_pi);
    concat_rows(rows.s, o, o, &sh.a_pi[..b * n], n, ci);
    let q = critic.forward(ci, b, &mut sh.critic); // [rows, 1]
    let q_sum = q.iter().map(|&v| v as f64).sum::<f64>();
    // d(mean Q)/dQ = 1/N_b; dQ/d[s | a] through the critic, no critic parameter gradients.
    sh.d_q[..b].fill(1.0 / total as f32);
    critic.backward(
        ci,
        b,
        &mut sh.critic,
        &sh.d_q[..b],
        None,
        Some(&mut sh.d_critic_in[..b * (o + n)]),
    );
    for (da, row) in sh.d_a[..b * n]
        .chunks_exact_mut(n)
        .zip(sh.d_critic_in.chunks_exact(o + n))
    {
        da.copy_from_slice(&row[o..]); // dQ/da, the ascent direction
    }
    // --- inverting gradients (Hausknecht & Stone 2016) bound each action component ---
    invert_gradients(&mut sh.d_a[..b * n], &sh.a_pi[..b * n], &cfg.action_bounds);
    // Q is maximised: the actor's loss gradient is the negative of the ascent direction.
    sh.d_a[..b * n].iter_mut().for_each(|g| *g = -*g);
    actor.backward(
        rows.s,
        b,
        &mut sh.actor,
        &sh.d_a[..b * n],
        Some(&mut sh.actor_grads),
        None,
    );
    q_sum
}

/// Adds shard 1's gradients into shard 0's.
fn reduce(shards: &mut [Shard], pick: impl Fn(&mut Shard) -> &mut Vec<f32>) {
    if let [first, rest @ ..] = shards {
        for other in rest {
            let theirs = std::mem::take(pick(other));
            pick(first).iter_mut().zip(&theirs).for_each(|(g, t)| *g += t);
            *pick(other) = theirs;
        }
    }
}

/// DDPG with fully-connected actor and critic, target nets and Adam on the fast path.
pub struct MlpDdpg {
    config: DdpgConfig,
    /// pi_theta.
    pub actor: FastMlp,
    /// pi_theta', the target actor.
    pub actor_target: FastMlp,
    /// Q_phi.
    pub critic: FastMlp,
    /// Q_phi', the target critic.
    pub critic_target: FastMlp,
    /// Adam state of the actor.
    pub actor_adam: Adam,
    /// Adam state of the critic.
    pub critic_adam: Adam,
    updates: u64,
    ws: Workspace,
    /// Run every pass with denormals flushed to zero (default true, see [`FlushDenormals`]);
    /// false gives IEEE arithmetic. A trained stage-3 agent made its update 2.0x slower without
    /// (`cargo run --release -p within-reach-experiments --example reach_update --
    /// RUN/reach/policy.safetensors`).
    pub flush_denormals: bool,
}

/// Writes `[x | a]` row by row into `out`, `x` being the last `xd` values of each `stride`-wide
/// row of `rows` (`stride = xd`: the whole row; the asymmetric conv critic reads only the
/// observation's vector part).
pub(crate) fn concat_rows(rows: &[f32], stride: usize, xd: usize, a: &[f32], ad: usize, out: &mut [f32]) {
    for ((o, xr), ar) in out
        .chunks_exact_mut(xd + ad)
        .zip(rows.chunks_exact(stride))
        .zip(a.chunks_exact(ad))
    {
        o[..xd].copy_from_slice(&xr[stride - xd..]);
        o[xd..].copy_from_slice(ar);
    }
}

impl MlpDdpg {
    /// Initialises the networks from `rng` (actor, then critic); targets start as copies.
    pub fn new(config: &DdpgConfig, rng: &mut impl Rng) -> Result<Self> {
        config.validate()?;
        if config.encoder.is_some() {
            return Err(invalid(
                "ddpg.encoder",
                "the fast MLP path takes vector observations only",
            ));
        }
        let actor = FastMlp::new(&config.actor_mlp(), rng)?;
        let critic = FastMlp::new(&config.critic_mlp(), rng)?;
        Self::from_networks(config, actor, critic)
    }

    /// Builds the agent around given networks (targets are copies, Adam starts fresh).
    pub fn from_networks(config: &DdpgConfig, actor: FastMlp, critic: FastMlp) -> Result<Self> {
        config.validate()?;
        if actor.config().sizes != config.actor_mlp().sizes {
            return Err(invalid("ddpg.actor_hidden", "actor network does not match the config"));
        }
        if critic.config().sizes != config.critic_mlp().sizes {
            return Err(invalid(
                "ddpg.critic_hidden",
                "critic network does not match the config",
            ));
        }
        let (b, o, n) = (config.batch_size, config.obs_dim, config.action_dim);
        let threads = config.threads.clamp(1, b);
        let shards = (0..threads)
            .map(|t| {
                let rows = b * (t + 1) / threads - b * t / threads;
                Shard::new(rows, o, n, &actor, &critic)
            })
            .collect();
        let ws = Workspace {
            batch: Batch::new(b, o, n),
            shards,
            act1: actor.workspace(1),
        };
        Ok(Self {
            actor_adam: Adam::new(config.actor_adam, actor.params.len()),
            critic_adam: Adam::new(config.critic_adam, critic.params.len()),
            actor_target: actor.clone(),
            critic_target: critic.clone(),
            actor,
            critic,
            config: config.clone(),
            updates: 0,
            ws,
            flush_denormals: true,
        })
    }

    /// The config.
    pub fn config(&self) -> &DdpgConfig {
        &self.config
    }

    /// Updates done so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// The deterministic action `pi(s)` for one observation (no noise, not clamped: the caller
    /// adds the exploration noise and applies its bounds).
    pub fn act(&mut self, obs: &[f32], out: &mut [f32]) -> Result<()> {
        check_len("act: observation", self.config.obs_dim, obs.len())?;
        check_len("act: action", self.config.action_dim, out.len())?;
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        out.copy_from_slice(self.actor.forward(obs, 1, &mut self.ws.act1));
        Ok(())
    }

    /// Q(s, a) of the online critic for one pair (allocates a small workspace: for evaluation
    /// and logging, not for the training loop).
    pub fn q_value(&self, obs: &[f32], action: &[f32]) -> Result<f32> {
        check_len("q_value: observation", self.config.obs_dim, obs.len())?;
        check_len("q_value: action", self.config.action_dim, action.len())?;
        let mut ws = self.critic.workspace(1);
        let x: Vec<f32> = obs.iter().chain(action).copied().collect();
        Ok(self.critic.forward(&x, 1, &mut ws)[0])
    }

    /// Runs `f` on every shard (in parallel with more than one), each on its rows of the batch.
    fn on_shards(&mut self, f: impl Fn(&Self, Rows<'_>, &mut Shard) -> f64 + Sync) -> f64 {
        let (o, n) = (self.config.obs_dim, self.config.action_dim);
        let mut shards = std::mem::take(&mut self.ws.shards);
        let me = &*self;
        let total = if let [only] = shards.as_mut_slice() {
            // One thread: no allocation, no synchronisation.
            f(me, Rows::of(&me.ws.batch, 0, only.rows, o, n), only)
        } else {
            // shard 0 on this thread, the others on rayon's persistent pool (no thread spawn
            // per pass); the partial sums are added in shard order, whichever thread ran them
            let mut partial = vec![0.0f64; shards.len()];
            rayon::in_place_scope(|scope| {
                let mut r0 = 0;
                let mut jobs = shards.iter_mut().zip(partial.iter_mut()).map(|(sh, out)| {
                    let rows = Rows::of(&me.ws.batch, r0, r0 + sh.rows, o, n);
                    r0 += sh.rows;
                    (rows, sh, out)
                });
                let (rows0, sh0, out0) = jobs.next().expect("at least one shard");
                let f = &f;
                for (rows, sh, out) in jobs {
                    // MXCSR is per thread: the worker flushes as the caller does
                    let flush = me.flush_denormals;
                    scope.spawn(move |_| {
                        let _flush = flush.then(FlushDenormals::new);
                        *out = f(me, rows, sh);
                    });
                }
                *out0 = f(me, rows0, sh0);
            });
            partial.iter().sum()
        };
        self.ws.shards = shards;
        total
    }

    /// Steps 2-3 over all shards; gradients end up in shard 0. Returns the critic loss.
    fn critic_gradients(&mut self) -> f32 {
        let b = self.config.batch_size;
        let sq = self.on_shards(|me, rows, sh| critic_pass(me, rows, b, sh));
        reduce(&mut self.ws.shards, |sh| &mut sh.critic_grads);
        (sq / b as f64) as f32
    }

    /// Step 4 over all shards; gradients end up in shard 0. Returns mean Q(s, pi(s)).
    fn actor_gradients(&mut self) -> f32 {
        let b = self.config.batch_size;
        let q = self.on_shards(|me, rows, sh| actor_pass(&me.config, &me.actor, &me.critic, rows, b, sh));
        reduce(&mut self.ws.shards, |sh| &mut sh.actor_grads);
        (q / b as f64) as f32
    }

    /// One DDPG update on a batch sampled from `replay` with `rng`.
    pub fn update(&mut self, replay: &ReplayBuffer, rng: &mut impl Rng) -> Result<UpdateStats> {
        check_len(
            "update: replay observation width",
            self.config.obs_dim,
            replay.obs_dim(),
        )?;
        check_len("update: replay action width", self.config.action_dim, replay.act_dim())?;
        replay.sample_into(rng, &mut self.ws.batch)?;
        Ok(self.update_on_batch())
    }

    /// One update on the batch already in the workspace.
    fn update_on_batch(&mut self) -> UpdateStats {
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        let critic_loss = self.critic_gradients();
        self.critic_adam
            .step(&mut self.critic.params, &self.ws.shards[0].critic_grads);
        let mean_q = self.actor_gradients();
        self.actor_adam
            .step(&mut self.actor.params, &self.ws.shards[0].actor_grads);
        // --- soft target updates ---
        soft_update(&mut self.critic_target.params, &self.critic.params, self.config.tau);
        soft_update(&mut self.actor_target.params, &self.actor.params, self.config.tau);
        self.updates += 1;
        UpdateStats { critic_loss, mean_q }
    }

    /// One update on a given batch (size must be N_b).
    pub fn update_with_batch(&mut self, batch: &Batch) -> Result<UpdateStats> {
        self.load_batch(batch)?;
        Ok(self.update_on_batch())
    }

    fn load_batch(&mut self, batch: &Batch) -> Result<()> {
        check_len("batch size", self.config.batch_size, batch.size)?;
        check_len("batch s", self.ws.batch.s.len(), batch.s.len())?;
        check_len("batch a", self.ws.batch.a.len(), batch.a.len())?;
        self.ws.batch.s.copy_from_slice(&batch.s);
        self.ws.batch.a.copy_from_slice(&batch.a);
        self.ws.batch.r.copy_from_slice(&batch.r);
        self.ws.batch.s2.copy_from_slice(&batch.s2);
        self.ws.batch.bootstrap.copy_from_slice(&batch.bootstrap);
        Ok(())
    }

    /// Both gradients at the current parameters, without any step (the actor's through the
    /// current critic).
    pub fn gradients(&mut self, batch: &Batch) -> Result<DdpgGradients> {
        self.load_batch(batch)?;
        let _flush = self.flush_denormals.then(FlushDenormals::new);
        let critic_loss = self.critic_gradients();
        self.actor_gradients();
        let sh = &self.ws.shards[0];
        Ok(DdpgGradients {
            critic: sh.critic_grads.clone(),
            actor: sh.actor_grads.clone(),
            critic_loss,
        })
    }

    /// Saves networks, targets, Adam moments and counters to one safetensors file (atomic).
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut tensors = Vec::new();
        for (name, net) in self.nets() {
            push_mlp_tensors(&mut tensors, name, net);
        }
        let adams = [("actor_adam", &self.actor_adam), ("critic_adam", &self.critic_adam)];
        for (name, adam) in &adams {
            tensors.push(TensorOut::F32(format!("{name}.m"), vec![adam.m.len()], &adam.m));
            tensors.push(TensorOut::F32(format!("{name}.v"), vec![adam.v.len()], &adam.v));
        }
        let meta = HashMap::from([
            ("updates".to_string(), self.updates.to_string()),
            ("actor_adam.t".to_string(), self.actor_adam.t.to_string()),
            ("critic_adam.t".to_string(), self.critic_adam.t.to_string()),
            ("format".to_string(), "within-reach-learn mlp-ddpg v1".to_string()),
        ]);
        save_safetensors(path, tensors, meta)
    }

    fn nets(&self) -> [(&'static str, &FastMlp); 4] {
        [
            ("actor", &self.actor),
            ("actor_target", &self.actor_target),
            ("critic", &self.critic),
            ("critic_target", &self.critic_target),
        ]
    }

    /// Loads what [`MlpDdpg::save`] wrote, for networks shaped by `config`. A missing or
    /// mis-shaped tensor is an error naming the file and the tensor.
    pub fn load(path: &Path, config: &DdpgConfig) -> Result<Self> {
        let f = SafeFile::open(path)?;
        let actor = read_mlp(&f, "actor", &config.actor_mlp())?;
        let critic = read_mlp(&f, "critic", &config.critic_mlp())?;
        let mut me = Self::from_networks(config, actor, critic)?;
        me.actor_target = read_mlp(&f, "actor_target", &config.actor_mlp())?;
        me.critic_target = read_mlp(&f, "critic_target", &config.critic_mlp())?;
        if f.has_tensor("critic2.0.weight") {
            return Err(LearnError::ConfigMismatch {
                path: f.path().to_path_buf(),
                reason: "the file holds a second critic (twin critics, which this version no longer has: \
                         commit 6e61a7d reads it)"
                    .into(),
            });
        }
        let adams = [("actor_adam", &mut me.actor_adam), ("critic_adam", &mut me.critic_adam)];
        for (name, adam) in adams {
            let n = adam.m.len();
            f.read_f32_into(&format!("{name}.m"), &[n], &mut adam.m)?;
            f.read_f32_into(&format!("{name}.v"), &[n], &mut adam.v)?;
            adam.t = f.meta_usize(&format!("{name}.t"))? as u64;
        }
        me.updates = f.meta_usize("updates")? as u64;
        Ok(me)
    }
}

/// Adds `{name}.{l}.weight` (`[in, out]`) and `{name}.{l}.bias` (`[out]`) per layer.
pub(crate) fn push_mlp_tensors<'a>(out: &mut Vec<TensorOut<'a>>, name: &str, net: &'a FastMlp) {
    for (l, s) in net.layers().iter().enumerate() {
        let (w, b) = net.layer_params(l);
        out.push(TensorOut::F32(format!("{name}.{l}.weight"), vec![s.inp, s.out], w));
        out.push(TensorOut::F32(format!("{name}.{l}.bias"), vec![s.out], b));
    }
}

/// Reads an MLP written by [`push_mlp_tensors`], checking every shape against `config`.
pub(crate) fn read_mlp(f: &SafeFile, name: &str, config: &crate::fast::MlpConfig) -> Result<FastMlp> {
    let mut net = FastMlp::from_params(config, vec![0.0; config.n_params()])?;
    let layers = net.layers().to_vec();
    for (l, s) in layers.iter().enumerate() {
        f.read_f32_into(
            &format!("{name}.{l}.weight"),
            &[s.inp, s.out],
            &mut net.params[s.w_off..s.b_off],
        )?;
        f.read_f32_into(
            &format!("{name}.{l}.bias"),
            &[s.out],
            &mut net.params[s.b_off..s.b_off + s.out],
        )?;
    }
    if f.has_tensor(&format!("{name}.{}.weight", layers.len())) {
        return Err(LearnError::ConfigMismatch {
            path: f.path().to_path_buf(),
            reason: format!("`{name}` has more layers than the config's {}", layers.len()),
        });
    }
    Ok(net)
}

//! Uniform replay: a ring buffer of fixed capacity N_trans in flat preallocated arrays.
//!
//! Terminal (success) and time-out (episode cut at N_max) are stored apart: a time-out is not a
//! terminal state, so its target still bootstraps from `s'` (`bootstrap = !terminal`).
//!
//! n-step returns ([`NStepWriter`], not in the paper): a row may hold `m` consecutive steps,
//! `r = r_t + gamma r_{t+1} + ... + gamma^(m-1) r_{t+m-1}` and `s' = s_{t+m}`; its `discount`
//! `gamma^(m-1)` multiplies the DDPG target's `gamma Q'(s', a')`, so that a one-step row
//! (`discount` 1, all that [`ReplayBuffer::push`] stores) gives TD(0) unchanged.
//!
//! Image observations: [`ReplayBuffer::with_pixels`] stores the first `pixels` values of `s` and
//! `s'` as bytes (`round(255 x)`, `x` clamped to [0, 1]) and hands them back as `byte / 255`:
//! a 2x64x64 stereo observation takes 8 KB instead of 32 KB. Grey levels rendered as bytes
//! survive exactly; other values are quantised to 1/255.

use std::collections::HashMap;
use std::path::Path;

use rand::Rng;

use crate::checkpoint::{SafeFile, TensorOut, save_safetensors};
use crate::error::{LearnError, Result, check_len, invalid};

/// The ring buffer of `(s, a, r, s', terminal, timeout)`.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayBuffer {
    capacity: usize,
    obs_dim: usize,
    act_dim: usize,
    /// Leading observation values stored as bytes (0 without images).
    pixels: usize,
    /// Bytes of s, `[capacity, pixels]`.
    s_px: Vec<u8>,
    /// Bytes of s', `[capacity, pixels]`.
    s2_px: Vec<u8>,
    /// The f32 part of s, `[capacity, obs_dim - pixels]`.
    s: Vec<f32>,
    a: Vec<f32>,
    r: Vec<f32>,
    s2: Vec<f32>,
    /// The factor on `gamma Q'(s', a')` (`gamma^(m-1)` for an m-step row; 1 for TD(0)).
    discount: Vec<f32>,
    terminal: Vec<u8>,
    timeout: Vec<u8>,
    len: usize,
    next: usize,
    pushed: u64,
}

/// A sampled batch, preallocated once and refilled by [`ReplayBuffer::sample_into`].
#[derive(Debug, Clone)]
pub struct Batch {
    /// Rows in the batch.
    pub size: usize,
    /// s, `[size, obs_dim]`.
    pub s: Vec<f32>,
    /// a, `[size, act_dim]`.
    pub a: Vec<f32>,
    /// r, `[size]`.
    pub r: Vec<f32>,
    /// s', `[size, obs_dim]`.
    pub s2: Vec<f32>,
    /// The factor on `gamma Q'(s', a')`: 0 at a terminal, else the row's discount (1 for a
    /// one-step row, `gamma^(m-1)` for an m-step one), `[size]`.
    pub bootstrap: Vec<f32>,
    /// The sampled indices, `[size]`.
    pub indices: Vec<usize>,
}

impl Batch {
    /// Buffers for `size` rows.
    pub fn new(size: usize, obs_dim: usize, act_dim: usize) -> Self {
        Self {
            size,
            s: vec![0.0; size * obs_dim],
            a: vec![0.0; size * act_dim],
            r: vec![0.0; size],
            s2: vec![0.0; size * obs_dim],
            bootstrap: vec![0.0; size],
            indices: vec![0; size],
        }
    }
}

impl ReplayBuffer {
    /// An empty buffer; all memory is allocated here.
    pub fn new(capacity: usize, obs_dim: usize, act_dim: usize) -> Result<Self> {
        Self::with_pixels(capacity, obs_dim, act_dim, 0)
    }

    /// The buffer a DDPG config asks for: N_trans = `replay_capacity`, its widths, and the
    /// encoder's image stored as bytes when there is one.
    pub fn for_config(config: &crate::ddpg_config::DdpgConfig) -> Result<Self> {
        let pixels = config.encoder.as_ref().map_or(0, |e| e.pixels());
        Self::with_pixels(config.replay_capacity, config.obs_dim, config.action_dim, pixels)
    }

    /// Bytes a buffer of these sizes allocates (what [`ReplayBuffer::with_pixels`] asks for).
    pub fn bytes_for(capacity: usize, obs_dim: usize, act_dim: usize, pixels: usize) -> u128 {
        let (c, p) = (capacity as u128, pixels.min(obs_dim) as u128);
        let floats = 2 * (obs_dim as u128 - p) + act_dim as u128 + 2;
        c * (2 * p + 4 * floats + 2)
    }

    /// An empty buffer whose observations start with `pixels` values in [0, 1] stored as bytes
    /// (see the module docs).
    pub fn with_pixels(capacity: usize, obs_dim: usize, act_dim: usize, pixels: usize) -> Result<Self> {
        if pixels > obs_dim {
            return Err(invalid(
                "replay.pixels",
                format!("{pixels} pixels exceed the observation width {obs_dim}"),
            ));
        }
        if capacity == 0 {
            return Err(invalid("replay.capacity", "must be positive"));
        }
        if obs_dim == 0 || act_dim == 0 {
            return Err(invalid("replay.obs_dim/act_dim", "must be positive"));
        }
        Ok(Self {
            capacity,
            obs_dim,
            act_dim,
            pixels,
            s_px: vec![0; capacity * pixels],
            s2_px: vec![0; capacity * pixels],
            s: vec![0.0; capacity * (obs_dim - pixels)],
            a: vec![0.0; capacity * act_dim],
            r: vec![0.0; capacity],
            s2: vec![0.0; capacity * (obs_dim - pixels)],
            discount: vec![1.0; capacity],
            terminal: vec![0; capacity],
            timeout: vec![0; capacity],
            len: 0,
            next: 0,
            pushed: 0,
        })
    }

    /// N_trans.
    pub fn capacity(&self) -> usize {
        self.capacity
    }
    /// Transitions stored (at most the capacity).
    pub fn len(&self) -> usize {
        self.len
    }
    /// True when empty.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }
    /// Observation width.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }
    /// Action width.
    pub fn act_dim(&self) -> usize {
        self.act_dim
    }
    /// Leading observation values stored as bytes.
    pub fn pixels(&self) -> usize {
        self.pixels
    }
    /// Transitions pushed since creation (including overwritten ones).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Stores one transition, overwriting the oldest when full. `terminal`: the episode ended in
    /// a terminal state (success); `timeout`: it was cut at N_max (still bootstraps).
    pub fn push(&mut self, s: &[f32], a: &[f32], r: f32, s2: &[f32], terminal: bool, timeout: bool) -> Result<()> {
        self.push_discounted(s, a, r, s2, terminal, timeout, 1.0)
    }

    /// [`ReplayBuffer::push`] of a row whose target bootstraps with `discount * gamma Q'(s', a')`
    /// (an m-step row from [`NStepWriter`]: `gamma^(m-1)`).
    #[allow(clippy::too_many_arguments)]
    pub fn push_discounted(
        &mut self,
        s: &[f32],
        a: &[f32],
        r: f32,
        s2: &[f32],
        terminal: bool,
        timeout: bool,
        discount: f32,
    ) -> Result<()> {
        if !(discount.is_finite() && (0.0..=1.0).contains(&discount)) {
            return Err(invalid("replay push: discount", format!("{discount} is not in [0, 1]")));
        }
        check_len("replay push: s", self.obs_dim, s.len())?;
        check_len("replay push: a", self.act_dim, a.len())?;
        check_len("replay push: s'", self.obs_dim, s2.len())?;
        let i = self.next;
        let (p, o, n) = (self.pixels, self.obs_dim - self.pixels, self.act_dim);
        quantise(&s[..p], &mut self.s_px[i * p..(i + 1) * p]);
        quantise(&s2[..p], &mut self.s2_px[i * p..(i + 1) * p]);
        self.s[i * o..(i + 1) * o].copy_from_slice(&s[p..]);
        self.a[i * n..(i + 1) * n].copy_from_slice(a);
        self.r[i] = r;
        self.discount[i] = discount;
        self.s2[i * o..(i + 1) * o].copy_from_slice(&s2[p..]);
        self.terminal[i] = terminal as u8;
        self.timeout[i] = timeout as u8;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.pushed += 1;
        Ok(())
    }

    /// Transition `i` (storage order) as `(s, a, r, s', terminal, timeout)`; pixels come back
    /// as `byte / 255`.
    pub fn get(&self, i: usize) -> (Vec<f32>, &[f32], f32, Vec<f32>, bool, bool) {
        assert!(i < self.len, "replay index {i} out of {} stored", self.len);
        let (o, n) = (self.obs_dim, self.act_dim);
        let (mut s, mut s2) = (vec![0.0; o], vec![0.0; o]);
        self.read_obs(i, &mut s, &mut s2);
        (
            s,
            &self.a[i * n..(i + 1) * n],
            self.r[i],
            s2,
            self.terminal[i] != 0,
            self.timeout[i] != 0,
        )
    }

    /// Row `i`'s discount (storage order): 1 for a one-step row, `gamma^(m-1)` for an m-step one.
    pub fn discount(&self, i: usize) -> f32 {
        assert!(i < self.len, "replay index {i} out of {} stored", self.len);
        self.discount[i]
    }

    /// Writes row `i`'s s and s' (full width) into `s` and `s2`.
    #[inline]
    fn read_obs(&self, i: usize, s: &mut [f32], s2: &mut [f32]) {
        let (p, o) = (self.pixels, self.obs_dim - self.pixels);
        dequantise(&self.s_px[i * p..(i + 1) * p], &mut s[..p]);
        dequantise(&self.s2_px[i * p..(i + 1) * p], &mut s2[..p]);
        s[p..].copy_from_slice(&self.s[i * o..(i + 1) * o]);
        s2[p..].copy_from_slice(&self.s2[i * o..(i + 1) * o]);
    }

    /// Draws `batch.size` indices uniformly with replacement from `rng` and copies the rows.
    pub fn sample_into(&self, rng: &mut impl Rng, batch: &mut Batch) -> Result<()> {
        if self.len == 0 || self.len < batch.size.min(self.capacity) {
            return Err(LearnError::NotEnoughTransitions {
                len: self.len,
                batch: batch.size,
            });
        }
        let (o, n) = (self.obs_dim, self.act_dim);
        for k in 0..batch.size {
            let i = rng.random_range(0..self.len);
            batch.indices[k] = i;
            self.read_obs(i, &mut batch.s[k * o..(k + 1) * o], &mut batch.s2[k * o..(k + 1) * o]);
            batch.a[k * n..(k + 1) * n].copy_from_slice(&self.a[i * n..(i + 1) * n]);
            batch.r[k] = self.r[i];
            batch.bootstrap[k] = if self.terminal[i] != 0 { 0.0 } else { self.discount[i] };
        }
        Ok(())
    }

    /// Saves the stored rows and the ring position to one safetensors file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let (l, p, n) = (self.len, self.pixels, self.act_dim);
        let o = self.obs_dim - p;
        let meta = HashMap::from([
            ("capacity".to_string(), self.capacity.to_string()),
            ("pixels".to_string(), p.to_string()),
            ("obs_dim".to_string(), self.obs_dim.to_string()),
            ("act_dim".to_string(), n.to_string()),
            ("len".to_string(), l.to_string()),
            ("next".to_string(), self.next.to_string()),
            ("pushed".to_string(), self.pushed.to_string()),
        ]);
        save_safetensors(
            path,
            vec![
                TensorOut::F32("s".into(), vec![l, o], &self.s[..l * o]),
                TensorOut::F32("a".into(), vec![l, n], &self.a[..l * n]),
                TensorOut::F32("r".into(), vec![l], &self.r[..l]),
                TensorOut::F32("s2".into(), vec![l, o], &self.s2[..l * o]),
                TensorOut::F32("discount".into(), vec![l], &self.discount[..l]),
                TensorOut::U8("terminal".into(), vec![l], &self.terminal[..l]),
                TensorOut::U8("timeout".into(), vec![l], &self.timeout[..l]),
                TensorOut::U8("s_px".into(), vec![l, p], &self.s_px[..l * p]),
                TensorOut::U8("s2_px".into(), vec![l, p], &self.s2_px[..l * p]),
            ],
            meta,
        )
    }

    /// Loads a buffer saved by [`ReplayBuffer::save`]; checks every shape.
    pub fn load(path: &Path) -> Result<Self> {
        let f = SafeFile::open(path)?;
        let capacity = f.meta_usize("capacity")?;
        let (o, n, l, next) = (
            f.meta_usize("obs_dim")?,
            f.meta_usize("act_dim")?,
            f.meta_usize("len")?,
            f.meta_usize("next")?,
        );
        let pushed = f.meta_usize("pushed")? as u64;
        if l > capacity || next >= capacity.max(1) {
            return Err(LearnError::ConfigMismatch {
                path: path.to_path_buf(),
                reason: format!("len {l} / next {next} do not fit capacity {capacity}"),
            });
        }
        let p = f.meta_usize("pixels")?;
        let mut b = Self::with_pixels(capacity, o, n, p)?;
        let o = o - p;
        b.s_px[..l * p].copy_from_slice(&f.read_u8("s_px", &[l, p])?);
        b.s2_px[..l * p].copy_from_slice(&f.read_u8("s2_px", &[l, p])?);
        f.read_f32_into("s", &[l, o], &mut b.s[..l * o])?;
        f.read_f32_into("a", &[l, n], &mut b.a[..l * n])?;
        f.read_f32_into("r", &[l], &mut b.r[..l])?;
        f.read_f32_into("s2", &[l, o], &mut b.s2[..l * o])?;
        // buffers saved before n-step rows existed hold one-step rows only
        if f.has_tensor("discount") {
            f.read_f32_into("discount", &[l], &mut b.discount[..l])?;
        }
        b.terminal[..l].copy_from_slice(&f.read_u8("terminal", &[l])?);
        b.timeout[..l].copy_from_slice(&f.read_u8("timeout", &[l])?);
        b.len = l;
        b.next = next;
        b.pushed = pushed;
        Ok(b)
    }
}

/// n-step returns in front of a [`ReplayBuffer`] (not in the paper; `n = 1` is TD(0)).
///
/// Feed it an episode's transitions in order with [`NStepWriter::push`]; it holds the last
/// `n - 1` and stores, for each step t once `n` steps have followed, the row
/// `(s_t, a_t, r_t + gamma r_{t+1} + ... + gamma^(n-1) r_{t+n-1}, s_{t+n})` with discount
/// `gamma^(n-1)`. A terminal or time-out transition flushes the queue, each held step with the
/// steps that follow it (the terminal's flag on all of them: none bootstraps past a success);
/// [`NStepWriter::finish`] flushes what is left when an episode ends otherwise. Between episodes
/// it is empty, so checkpoints taken there need not save it.
#[derive(Debug, Clone)]
pub struct NStepWriter {
    n: usize,
    gamma: f32,
    held: std::collections::VecDeque<(Vec<f32>, Vec<f32>, f32)>,
    last_s2: Vec<f32>,
}

impl NStepWriter {
    /// A writer of `n`-step rows for the discount factor `gamma`.
    pub fn new(n: usize, gamma: f32) -> Result<Self> {
        if n == 0 {
            return Err(invalid("n_step", "must be at least 1 (1: one-step TD targets)"));
        }
        if !(gamma.is_finite() && gamma > 0.0 && gamma <= 1.0) {
            return Err(invalid("n_step: gamma", format!("{gamma} is not in (0, 1]")));
        }
        Ok(Self {
            n,
            gamma,
            held: std::collections::VecDeque::with_capacity(n),
            last_s2: Vec::new(),
        })
    }

    /// Steps per row.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Steps held, waiting for the ones that follow.
    pub fn held(&self) -> usize {
        self.held.len()
    }

    /// One transition of the episode, in order (the arguments of [`ReplayBuffer::push`]).
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        replay: &mut ReplayBuffer,
        s: &[f32],
        a: &[f32],
        r: f32,
        s2: &[f32],
        terminal: bool,
        timeout: bool,
    ) -> Result<()> {
        if self.n == 1 {
            return replay.push(s, a, r, s2, terminal, timeout);
        }
        check_len("n-step push: s", replay.obs_dim(), s.len())?;
        check_len("n-step push: a", replay.act_dim(), a.len())?;
        check_len("n-step push: s'", replay.obs_dim(), s2.len())?;
        self.held.push_back((s.to_vec(), a.to_vec(), r));
        self.last_s2.clear();
        self.last_s2.extend_from_slice(s2);
        if terminal || timeout {
            self.flush(replay, terminal, timeout)
        } else if self.held.len() == self.n {
            self.store_oldest(replay, false, false)
        } else {
            Ok(())
        }
    }

    /// Stores every held step (bootstrapping from the last s'), as at a time-out; call it when an
    /// episode ends on a step that pushed nothing (a backward action at N_max).
    pub fn finish(&mut self, replay: &mut ReplayBuffer) -> Result<()> {
        self.flush(replay, false, true)
    }

    fn flush(&mut self, replay: &mut ReplayBuffer, terminal: bool, timeout: bool) -> Result<()> {
        while !self.held.is_empty() {
            self.store_oldest(replay, terminal, timeout)?;
        }
        Ok(())
    }

    /// The oldest held step with all the held steps after it; removes it.
    fn store_oldest(&mut self, replay: &mut ReplayBuffer, terminal: bool, timeout: bool) -> Result<()> {
        let (mut ret, mut g) = (0.0f32, 1.0f32);
        for (k, (_, _, r)) in self.held.iter().enumerate() {
            if k > 0 {
                g *= self.gamma;
            }
            ret += g * r;
        }
        let (s, a, _) = self.held.pop_front().expect("store_oldest on an empty queue");
        replay.push_discounted(&s, &a, ret, &self.last_s2, terminal, timeout, g)
    }
}

/// `round(255 x)` with `x` clamped to [0, 1].
fn quantise(x: &[f32], out: &mut [u8]) {
    for (o, &v) in out.iter_mut().zip(x) {
        *o = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    }
}

/// `byte / 255`.
fn dequantise(px: &[u8], out: &mut [f32]) {
    for (o, &b) in out.iter_mut().zip(px) {
        *o = b as f32 / 255.0;
    }
}

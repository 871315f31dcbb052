//! Uniform replay: a ring buffer of fixed capacity N_trans in flat preallocated arrays.
//!
//! Terminal (success) and time-out (episode cut at N_max) are stored apart: a time-out is not a
//! terminal state, so its target still bootstraps from `s'` (`bootstrap = !terminal`).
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
    /// 1 where the target bootstraps from s' (not terminal), 0 at a terminal, `[size]`.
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
            batch.bootstrap[k] = if self.terminal[i] != 0 { 0.0 } else { 1.0 };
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
        b.terminal[..l].copy_from_slice(&f.read_u8("terminal", &[l])?);
        b.timeout[..l].copy_from_slice(&f.read_u8("timeout", &[l])?);
        b.len = l;
        b.next = next;
        b.pushed = pushed;
        Ok(b)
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

//! Uniform replay: a ring buffer of fixed capacity N_trans in flat preallocated arrays.
//!
//! Terminal (success) and time-out (episode cut at N_max) are stored apart: a time-out is not a
//! terminal state, so its target still bootstraps from `s'` (`bootstrap = !terminal`).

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
            s: vec![0.0; capacity * obs_dim],
            a: vec![0.0; capacity * act_dim],
            r: vec![0.0; capacity],
            s2: vec![0.0; capacity * obs_dim],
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
    /// Transitions pushed since creation (including overwritten ones).
    pub fn pushed(&self) -> u64 {
        self.pushed
    }

    /// Stores one transition, overwriting the oldest when full. `terminal`: the episode ended in
    /// a terminal state (success); `timeout`: it was cut at N_max (still bootstraps).
    pub fn push(
        &mut self,
        s: &[f32],
        a: &[f32],
        r: f32,
        s2: &[f32],
        terminal: bool,
        timeout: bool,
    ) -> Result<()> {
        check_len("replay push: s", self.obs_dim, s.len())?;
        check_len("replay push: a", self.act_dim, a.len())?;
        check_len("replay push: s'", self.obs_dim, s2.len())?;
        let i = self.next;
        let (o, n) = (self.obs_dim, self.act_dim);
        self.s[i * o..(i + 1) * o].copy_from_slice(s);
        self.a[i * n..(i + 1) * n].copy_from_slice(a);
        self.r[i] = r;
        self.s2[i * o..(i + 1) * o].copy_from_slice(s2);
        self.terminal[i] = terminal as u8;
        self.timeout[i] = timeout as u8;
        self.next = (i + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
        self.pushed += 1;
        Ok(())
    }

    /// Transition `i` (storage order) as `(s, a, r, s', terminal, timeout)`.
    pub fn get(&self, i: usize) -> (&[f32], &[f32], f32, &[f32], bool, bool) {
        assert!(i < self.len, "replay index {i} out of {} stored", self.len);
        let (o, n) = (self.obs_dim, self.act_dim);
        (
            &self.s[i * o..(i + 1) * o],
            &self.a[i * n..(i + 1) * n],
            self.r[i],
            &self.s2[i * o..(i + 1) * o],
            self.terminal[i] != 0,
            self.timeout[i] != 0,
        )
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
            batch.s[k * o..(k + 1) * o].copy_from_slice(&self.s[i * o..(i + 1) * o]);
            batch.a[k * n..(k + 1) * n].copy_from_slice(&self.a[i * n..(i + 1) * n]);
            batch.r[k] = self.r[i];
            batch.s2[k * o..(k + 1) * o].copy_from_slice(&self.s2[i * o..(i + 1) * o]);
            batch.bootstrap[k] = if self.terminal[i] != 0 { 0.0 } else { 1.0 };
        }
        Ok(())
    }

    /// Saves the stored rows and the ring position to one safetensors file.
    pub fn save(&self, path: &Path) -> Result<()> {
        let (l, o, n) = (self.len, self.obs_dim, self.act_dim);
        let meta = HashMap::from([
            ("capacity".to_string(), self.capacity.to_string()),
            ("obs_dim".to_string(), o.to_string()),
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
        let mut b = Self::new(capacity, o, n)?;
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

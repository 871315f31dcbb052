//! Checkpoint plumbing: atomic writes, safetensors with shape checks, JSON side files.
//!
//! Every write goes to `name.tmp`, is fsynced, then renamed over `name` (and the directory is
//! fsynced), so a killed process leaves either the old file or the new one, never half of one.

use std::collections::HashMap;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};

use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use serde::{Serialize, de::DeserializeOwned};

use crate::error::{LearnError, Result};

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> LearnError + '_ {
    move |source| LearnError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// Writes `bytes` to `path` atomically: temp file, fsync, rename, fsync of the directory.
pub fn atomic_write(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    {
        let mut f = fs::File::create(&tmp).map_err(io_err(&tmp))?;
        f.write_all(bytes).map_err(io_err(&tmp))?;
        f.sync_all().map_err(io_err(&tmp))?;
    }
    fs::rename(&tmp, path).map_err(io_err(path))?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        // Make the rename itself durable; not every platform can open a directory, so a failure
        // to open is not an error, a failure to sync one that opened is.
        if let Ok(d) = fs::File::open(dir) {
            d.sync_all().map_err(io_err(dir))?;
        }
    }
    Ok(())
}

/// A set of files that must change together (agent, replay, noise, generators, counters):
/// written into `<root>/<name>.tmp/`, then renamed to `<root>/<name>/` and recorded in
/// `<root>/LATEST`. A run killed at any point resumes from a complete set: the last committed one.
pub struct CheckpointWriter {
    root: PathBuf,
    name: String,
    staging: PathBuf,
}

impl CheckpointWriter {
    /// Starts checkpoint `name` under `root` (created if needed; a stale staging directory of
    /// the same name from a killed run is removed).
    pub fn begin(root: &Path, name: &str) -> Result<Self> {
        fs::create_dir_all(root).map_err(io_err(root))?;
        let staging = root.join(format!("{name}.tmp"));
        if staging.exists() {
            fs::remove_dir_all(&staging).map_err(io_err(&staging))?;
        }
        fs::create_dir(&staging).map_err(io_err(&staging))?;
        Ok(Self {
            root: root.to_path_buf(),
            name: name.to_string(),
            staging,
        })
    }

    /// Where to write `file` of this checkpoint (inside the staging directory).
    pub fn path(&self, file: &str) -> PathBuf {
        self.staging.join(file)
    }

    /// Makes the set visible: renames the staging directory to its final name and points
    /// `LATEST` at it. Returns the final directory. Use a new name for each checkpoint (e.g. the
    /// episode number): replacing an existing one of the same name is not atomic.
    pub fn commit(self) -> Result<PathBuf> {
        if let Ok(d) = fs::File::open(&self.staging) {
            d.sync_all().map_err(io_err(&self.staging))?;
        }
        let done = self.root.join(&self.name);
        if done.exists() {
            fs::remove_dir_all(&done).map_err(io_err(&done))?;
        }
        fs::rename(&self.staging, &done).map_err(io_err(&done))?;
        atomic_write(&self.root.join("LATEST"), self.name.as_bytes())?;
        Ok(done)
    }
}

/// The last committed checkpoint directory under `root`, if any.
pub fn latest_checkpoint(root: &Path) -> Result<Option<PathBuf>> {
    let latest = root.join("LATEST");
    if !latest.exists() {
        return Ok(None);
    }
    let name = String::from_utf8_lossy(&read(&latest)?).trim().to_string();
    let dir = root.join(&name);
    if name.is_empty() || !dir.is_dir() {
        return Err(LearnError::ConfigMismatch {
            path: latest,
            reason: format!("points at `{name}`, which is not a checkpoint directory"),
        });
    }
    Ok(Some(dir))
}

/// Reads a whole file.
pub fn read(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(io_err(path))
}

/// Serialises `value` as pretty JSON and writes it atomically.
pub fn save_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let bytes = serde_json::to_vec_pretty(value).map_err(|source| LearnError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    atomic_write(path, &bytes)
}

/// Reads JSON written by [`save_json`].
pub fn load_json<T: DeserializeOwned>(path: &Path) -> Result<T> {
    let bytes = read(path)?;
    serde_json::from_slice(&bytes).map_err(|source| LearnError::Json {
        path: path.to_path_buf(),
        source,
    })
}

/// One tensor to write: name, shape, values.
pub enum TensorOut<'a> {
    /// 32-bit floats.
    F32(String, Vec<usize>, &'a [f32]),
    /// Bytes (flags).
    U8(String, Vec<usize>, &'a [u8]),
}

fn f32_bytes(v: &[f32]) -> Vec<u8> {
    let mut out = Vec::with_capacity(v.len() * 4);
    for x in v {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// Writes tensors (and string metadata) as one safetensors file, atomically.
pub fn save_safetensors(path: &Path, tensors: Vec<TensorOut<'_>>, metadata: HashMap<String, String>) -> Result<()> {
    let owned: Vec<(String, Dtype, Vec<usize>, Vec<u8>)> = tensors
        .into_iter()
        .map(|t| match t {
            TensorOut::F32(n, s, v) => (n, Dtype::F32, s, f32_bytes(v)),
            TensorOut::U8(n, s, v) => (n, Dtype::U8, s, v.to_vec()),
        })
        .collect();
    let safe_err = |reason: String| LearnError::Safetensors {
        path: path.to_path_buf(),
        reason,
    };
    let mut views = Vec::with_capacity(owned.len());
    for (n, d, s, b) in &owned {
        views.push((
            n.clone(),
            TensorView::new(*d, s.clone(), b).map_err(|e| safe_err(format!("tensor `{n}`: {e}")))?,
        ));
    }
    let bytes = safetensors::serialize(views, Some(metadata)).map_err(|e| safe_err(e.to_string()))?;
    atomic_write(path, &canonical_header(bytes))
}

/// safetensors writes the metadata from a `HashMap`, in an order that changes from one map to
/// the next: the header is rewritten with every object's keys sorted, at the same length
/// (padded with spaces, as safetensors pads it), so that the same tensors and metadata always
/// give the same bytes. The tensors' offsets are relative to the data after the header, which
/// does not move. Bytes that do not parse are returned as they are.
fn canonical_header(mut bytes: Vec<u8>) -> Vec<u8> {
    fn sorted(v: serde_json::Value) -> serde_json::Value {
        match v {
            serde_json::Value::Object(m) => {
                let mut entries: Vec<(String, serde_json::Value)> = m.into_iter().collect();
                entries.sort_by(|a, b| a.0.cmp(&b.0));
                serde_json::Value::Object(entries.into_iter().map(|(k, v)| (k, sorted(v))).collect())
            }
            other => other,
        }
    }
    let Some(n) = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
        .filter(|&n| n.checked_add(8).is_some_and(|end| bytes.len() >= end))
    else {
        return bytes;
    };
    let Ok(header) = serde_json::from_slice::<serde_json::Value>(&bytes[8..8 + n]) else {
        return bytes;
    };
    let Ok(text) = serde_json::to_string(&sorted(header)) else {
        return bytes;
    };
    if text.len() > n {
        return bytes;
    }
    bytes[8..8 + text.len()].copy_from_slice(text.as_bytes());
    bytes[8 + text.len()..8 + n].fill(b' ');
    bytes
}

/// A safetensors file read into memory, with checked accessors.
pub struct SafeFile {
    path: PathBuf,
    bytes: Vec<u8>,
}

impl SafeFile {
    /// Reads and parses the header (so that a truncated file fails here, naming the file).
    pub fn open(path: &Path) -> Result<Self> {
        let bytes = read(path)?;
        SafeTensors::deserialize(&bytes).map_err(|e| LearnError::Safetensors {
            path: path.to_path_buf(),
            reason: e.to_string(),
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            bytes,
        })
    }

    fn parsed(&self) -> SafeTensors<'_> {
        SafeTensors::deserialize(&self.bytes).expect("header was validated in SafeFile::open")
    }

    /// The file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The string metadata of the header.
    pub fn metadata(&self) -> HashMap<String, String> {
        SafeTensors::read_metadata(&self.bytes)
            .ok()
            .and_then(|(_, m)| m.metadata().clone())
            .unwrap_or_default()
    }

    /// A metadata entry parsed as an integer, or an error naming the key.
    pub fn meta_usize(&self, key: &str) -> Result<usize> {
        self.metadata()
            .get(key)
            .and_then(|v| v.parse().ok())
            .ok_or_else(|| LearnError::ConfigMismatch {
                path: self.path.clone(),
                reason: format!("metadata `{key}` missing or not an integer"),
            })
    }

    fn view(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<TensorView<'_>> {
        let st = self.parsed();
        let v = st.tensor(name).map_err(|_| LearnError::MissingTensor {
            path: self.path.clone(),
            tensor: name.to_string(),
        })?;
        if v.dtype() != dtype || v.shape() != shape {
            return Err(LearnError::TensorMismatch {
                path: self.path.clone(),
                tensor: name.to_string(),
                expected: shape.to_vec(),
                found: v.shape().to_vec(),
                dtype: format!("{:?}", v.dtype()),
            });
        }
        Ok(v)
    }

    /// True when the file holds a tensor called `name`.
    pub fn has_tensor(&self, name: &str) -> bool {
        self.parsed().tensor(name).is_ok()
    }

    /// Reads an f32 tensor of exactly `shape` into `out` (whose length must be the product).
    pub fn read_f32_into(&self, name: &str, shape: &[usize], out: &mut [f32]) -> Result<()> {
        let v = self.view(name, Dtype::F32, shape)?;
        assert_eq!(
            out.len(),
            shape.iter().product::<usize>(),
            "read_f32_into: out does not match shape"
        );
        for (o, c) in out.iter_mut().zip(v.data().chunks_exact(4)) {
            *o = f32::from_le_bytes([c[0], c[1], c[2], c[3]]);
        }
        Ok(())
    }

    /// Reads an f32 tensor of exactly `shape`.
    pub fn read_f32(&self, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
        let mut out = vec![0.0; shape.iter().product()];
        self.read_f32_into(name, shape, &mut out)?;
        Ok(out)
    }

    /// Reads a u8 tensor of exactly `shape`.
    pub fn read_u8(&self, name: &str, shape: &[usize]) -> Result<Vec<u8>> {
        Ok(self.view(name, Dtype::U8, shape)?.data().to_vec())
    }
}

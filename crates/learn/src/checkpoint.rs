//! Checkpoint plumbing: atomic writes, safetensors with shape checks, JSON side files.
//!
//! Every write goes to `name.tmp`, is fsynced, then renamed over `name` (and the directory is
//! fsynced), so a killed process leaves either the old file or the new one, never half of one.
//!
//! Every safetensors file carries a checksum in its header's metadata (`sha256`, over the header
//! without it and the tensors' bytes, see [`content_sha256`]) and every checkpoint set a
//! `SHA256SUMS` of its files: [`SafeFile::open`] and [`latest_checkpoint`] verify them, so a
//! flipped bit is refused, naming the file, instead of loading as other weights. A file written
//! before checksums were (no `sha256` entry) loads as it is.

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
        write_manifest(&self.staging)?;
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

/// The file of a checkpoint set that lists its files' SHA-256 (`sha256sum`'s format).
pub const MANIFEST: &str = "SHA256SUMS";

/// Writes `dir/SHA256SUMS` over every other file of `dir`, sorted by name.
fn write_manifest(dir: &Path) -> Result<()> {
    let mut names: Vec<String> = fs::read_dir(dir)
        .map_err(io_err(dir))?
        .flatten()
        .filter(|e| e.path().is_file())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n != MANIFEST)
        .collect();
    names.sort();
    let mut text = String::new();
    for n in names {
        text.push_str(&format!("{}  {n}\n", file_sha256(&dir.join(&n))?));
    }
    atomic_write(&dir.join(MANIFEST), text.as_bytes())
}

/// Checks every file `dir/SHA256SUMS` lists (a set written before manifests were has none and
/// passes); an error names the first file that differs or is missing.
pub fn verify_manifest(dir: &Path) -> Result<()> {
    let manifest = dir.join(MANIFEST);
    if !manifest.exists() {
        return Ok(());
    }
    let text = String::from_utf8_lossy(&read(&manifest)?).to_string();
    for (i, line) in text.lines().enumerate() {
        let Some((hash, name)) = line.split_once("  ") else {
            return Err(LearnError::Checksum {
                path: manifest.clone(),
                reason: format!("line {} is not `<sha256>  <file>`", i + 1),
            });
        };
        let path = dir.join(name);
        if !path.exists() {
            return Err(LearnError::Checksum {
                path,
                reason: format!("listed in {MANIFEST} but missing"),
            });
        }
        let found = file_sha256(&path)?;
        if found != hash {
            return Err(LearnError::Checksum {
                path,
                reason: format!("its SHA-256 is {found}, {MANIFEST} says {hash}"),
            });
        }
    }
    Ok(())
}

/// The last committed checkpoint directory under `root`, if any, its files verified against its
/// `SHA256SUMS`.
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
    verify_manifest(&dir)?;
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
    let serialize = |metadata: HashMap<String, String>| {
        safetensors::serialize(views.iter().map(|(n, v)| (n.clone(), v.clone())), Some(metadata))
            .map(canonical_header)
            .map_err(|e| safe_err(e.to_string()))
    };
    let mut metadata = metadata;
    metadata.remove(CHECKSUM_KEY);
    let digest = content_sha256(&serialize(metadata.clone())?)
        .ok_or_else(|| safe_err("the file written does not parse".into()))?;
    metadata.insert(CHECKSUM_KEY.into(), digest);
    atomic_write(path, &serialize(metadata)?)
}

/// The metadata key of a safetensors file's checksum.
pub const CHECKSUM_KEY: &str = "sha256";

fn hex(digest: &[u8]) -> String {
    digest.iter().map(|b| format!("{b:02x}")).collect()
}

/// The SHA-256 of a file's bytes, hex.
pub fn file_sha256(path: &Path) -> Result<String> {
    use sha2::Digest;
    Ok(hex(&sha2::Sha256::digest(read(path)?)))
}

/// The checksum of a safetensors file's content: SHA-256 (hex) of its header, as sorted compact
/// JSON without the `sha256` metadata entry (and without `__metadata__` when nothing else is in
/// it), followed by every byte after the header (the tensors). `None` if the header does not
/// parse. What the header says (names, shapes, offsets, metadata) and every tensor's value are
/// covered; the padding of the header is not.
pub fn content_sha256(bytes: &[u8]) -> Option<String> {
    use sha2::Digest;
    let n = bytes
        .get(..8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)?;
    let end = n.checked_add(8).filter(|&e| e <= bytes.len())?;
    let mut header: serde_json::Value = serde_json::from_slice(&bytes[8..end]).ok()?;
    if let Some(h) = header.as_object_mut()
        && let Some(m) = h.get_mut("__metadata__").and_then(|m| m.as_object_mut())
    {
        m.remove(CHECKSUM_KEY);
        if m.is_empty() {
            h.remove("__metadata__");
        }
    }
    let text = serde_json::to_string(&sorted_json(header)).ok()?;
    let mut h = sha2::Sha256::new();
    h.update(text.as_bytes());
    h.update(&bytes[end..]);
    Some(hex(&h.finalize()))
}

fn sorted_json(v: serde_json::Value) -> serde_json::Value {
    match v {
        serde_json::Value::Object(m) => {
            let mut entries: Vec<(String, serde_json::Value)> = m.into_iter().collect();
            entries.sort_by(|a, b| a.0.cmp(&b.0));
            serde_json::Value::Object(entries.into_iter().map(|(k, v)| (k, sorted_json(v))).collect())
        }
        other => other,
    }
}

/// safetensors writes the metadata from a `HashMap`, in an order that changes from one map to
/// the next: the header is rewritten with every object's keys sorted, at the same length
/// (padded with spaces, as safetensors pads it), so that the same tensors and metadata always
/// give the same bytes. The tensors' offsets are relative to the data after the header, which
/// does not move. Bytes that do not parse are returned as they are.
fn canonical_header(mut bytes: Vec<u8>) -> Vec<u8> {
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
    let Ok(text) = serde_json::to_string(&sorted_json(header)) else {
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
    /// Reads and parses the header (so that a truncated file fails here, naming the file) and
    /// verifies the checksum the header carries (a file without one, written before checksums
    /// were, is read as it is).
    pub fn open(path: &Path) -> Result<Self> {
        let bytes = read(path)?;
        let corrupt = |reason: String| LearnError::Checksum {
            path: path.to_path_buf(),
            reason,
        };
        let parsed = SafeTensors::deserialize(&bytes).map_err(|e| LearnError::Safetensors {
            path: path.to_path_buf(),
            reason: e.to_string(),
        });
        let recorded = SafeTensors::read_metadata(&bytes)
            .ok()
            .and_then(|(_, m)| m.metadata().as_ref().and_then(|m| m.get(CHECKSUM_KEY).cloned()));
        if let Some(recorded) = recorded {
            // checked before the parse's own errors: a flipped bit is named as corruption
            let found = content_sha256(&bytes);
            if found.as_deref() != Some(recorded.as_str()) {
                return Err(corrupt(format!(
                    "its content's SHA-256 is {}, the one written with it {recorded}",
                    found.as_deref().unwrap_or("(unreadable header)")
                )));
            }
        }
        parsed?;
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

    /// The string metadata of the header (without the checksum).
    pub fn metadata(&self) -> HashMap<String, String> {
        let mut m = SafeTensors::read_metadata(&self.bytes)
            .ok()
            .and_then(|(_, m)| m.metadata().clone())
            .unwrap_or_default();
        m.remove(CHECKSUM_KEY);
        m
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

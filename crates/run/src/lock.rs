//! One process at a time in a run directory: `DIR/lock` names the process working there.
//!
//! [`RunLock::acquire`] creates the file with `create_new` (so of two processes starting at the
//! same moment, one gets it), writes who holds it (pid, host, the command, when) and keeps its
//! modification time fresh from a heartbeat thread every [`HEARTBEAT`]; dropping the lock
//! removes the file. A second process is refused, with the holder named, while the holder is
//! alive:
//! - on this host, alive means the pid is running and is the same process (its start time in
//!   `/proc` matches the one recorded, so a reused pid does not keep a dead run locked);
//! - on another host (a shared file system on a cluster), alive means the heartbeat is younger
//!   than [`STALE_AFTER`].
//!
//! A stale lock (its process is gone) is taken over: renamed aside, checked to be the one read,
//! and replaced by this process's. A directory is also refused while its parent or grandparent
//! is locked by another process (a stage directory inside a live `within-reach run`).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use serde::{Deserialize, Serialize};

use crate::RunError;

/// The lock file's name inside a run directory.
pub const LOCK_FILE: &str = "lock";
/// How often the holder refreshes the lock's modification time.
pub const HEARTBEAT: Duration = Duration::from_secs(20);
/// A lock of another host whose heartbeat is older than this is stale.
pub const STALE_AFTER: Duration = Duration::from_secs(120);

/// Who holds a lock (the file's content, JSON).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Holder {
    pub pid: u32,
    pub host: String,
    /// The command line, for people.
    pub command: String,
    /// Seconds since the Unix epoch when the lock was taken.
    pub since_unix_s: u64,
    /// The process's start time in clock ticks since boot (`/proc/<pid>/stat`), where known.
    #[serde(default)]
    pub start_ticks: Option<u64>,
}

impl Holder {
    fn this_process() -> Self {
        let pid = std::process::id();
        Holder {
            pid,
            host: host_name(),
            command: std::env::args().collect::<Vec<_>>().join(" "),
            since_unix_s: SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs()),
            start_ticks: start_ticks(pid),
        }
    }

    fn is_this_process(&self) -> bool {
        self.pid == std::process::id() && self.host == host_name()
    }

    /// Whether the holder still runs: see the module's rules.
    fn alive(&self, lock: &Path) -> bool {
        if self.host == host_name() && Path::new("/proc/self").exists() {
            return match start_ticks(self.pid) {
                None => false,
                Some(t) => self.start_ticks.is_none_or(|recorded| recorded == t),
            };
        }
        // another host, or no /proc: the heartbeat decides
        fs::metadata(lock)
            .and_then(|m| m.modified())
            .ok()
            .and_then(|t| SystemTime::now().duration_since(t).ok())
            .is_none_or(|age| age < STALE_AFTER)
    }

    /// `process 1234 on host h (`within-reach run --out d`), since 2026-12-18 11:02:03 UTC`
    pub fn describe(&self) -> String {
        format!(
            "process {} on host {} (`{}`), since {}",
            self.pid,
            self.host,
            self.command,
            utc(self.since_unix_s)
        )
    }
}

/// The host's name (`/proc/sys/kernel/hostname`, `/etc/hostname`, `$HOSTNAME`, else `unknown`).
pub fn host_name() -> String {
    ["/proc/sys/kernel/hostname", "/etc/hostname"]
        .iter()
        .filter_map(|p| fs::read_to_string(p).ok())
        .map(|s| s.trim().to_string())
        .find(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok().filter(|s| !s.is_empty()))
        .unwrap_or_else(|| "unknown".into())
}

/// Field 22 of `/proc/<pid>/stat` (after the command name in parentheses, which may hold spaces).
fn start_ticks(pid: u32) -> Option<u64> {
    let stat = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(19)?.parse().ok()
}

/// `YYYY-MM-DD HH:MM:SS UTC` of seconds since the epoch (civil-from-days, proleptic Gregorian).
fn utc(secs: u64) -> String {
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02}:{:02} UTC",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

/// The holder of `dir`'s lock if the file is there and reads (an unreadable one counts as none:
/// a process killed between creating and writing it).
pub fn holder(dir: &Path) -> Option<Holder> {
    let text = fs::read_to_string(dir.join(LOCK_FILE)).ok()?;
    serde_json::from_str(&text).ok()
}

/// The live holder of `dir`'s lock, other than this process, if any.
pub fn live_holder(dir: &Path) -> Option<Holder> {
    holder(dir).filter(|h| !h.is_this_process() && h.alive(&dir.join(LOCK_FILE)))
}

/// A held lock on a run directory, released (the file removed) when dropped.
#[derive(Debug)]
pub struct RunLock {
    path: PathBuf,
    holder: Holder,
    stop: Option<mpsc::Sender<()>>,
    beat: Option<std::thread::JoinHandle<()>>,
}

fn in_use(dir: &Path, h: &Holder, what: &str) -> RunError {
    RunError::Locked {
        dir: dir.to_path_buf(),
        reason: format!(
            "{what} in use by {}; wait for it to end or stop it (Ctrl-C, or `kill {}` on {}), nothing was changed",
            h.describe(),
            h.pid,
            h.host
        ),
    }
}

impl RunLock {
    /// Takes `dir`'s lock (creating `dir` if needed), or refuses naming the live holder.
    pub fn acquire(dir: &Path) -> Result<RunLock, RunError> {
        // the real parent and grandparent, also of a relative path
        let absolute = std::path::absolute(dir).unwrap_or_else(|_| dir.to_path_buf());
        for up in absolute.ancestors().skip(1).take(2) {
            if let Some(h) = live_holder(up) {
                return Err(in_use(dir, &h, &format!("its run directory {} is", up.display())));
            }
        }
        fs::create_dir_all(dir).map_err(|source| RunError::Io {
            path: dir.to_path_buf(),
            context: "cannot create the run directory".into(),
            source,
        })?;
        let path = dir.join(LOCK_FILE);
        let me = Holder::this_process();
        let io = |source, context: &str| RunError::Io {
            path: path.clone(),
            context: context.into(),
            source,
        };
        // two attempts: the second after a stale lock was moved aside
        for _ in 0..2 {
            match fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(mut f) => {
                    let text = serde_json::to_string_pretty(&me).expect("a holder serialises");
                    f.write_all(text.as_bytes())
                        .and_then(|_| f.sync_all())
                        .map_err(|e| io(e, "cannot write the lock"))?;
                    drop(f);
                    // a taker that moved a stale lock aside at the same instant may have moved
                    // this one: it is this process's only if it still names it
                    if holder(dir).as_ref() != Some(&me) {
                        break;
                    }
                    return Ok(RunLock::held(path, me));
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let found = holder(dir);
                    if let Some(h) = &found {
                        if h.is_this_process() {
                            return Err(in_use(dir, h, "it is already"));
                        }
                        if h.alive(&path) {
                            return Err(in_use(dir, h, "it is"));
                        }
                    }
                    // stale: move it aside, then check it was the one read
                    let aside = dir.join(format!("{LOCK_FILE}.stale-{}", me.pid));
                    if fs::rename(&path, &aside).is_ok() {
                        let moved: Option<Holder> = fs::read_to_string(&aside)
                            .ok()
                            .and_then(|t| serde_json::from_str(&t).ok());
                        if moved != found {
                            // another taker's fresh lock: put it back
                            let _ = fs::rename(&aside, &path);
                            break;
                        }
                        let _ = fs::remove_file(&aside);
                    }
                }
                Err(e) => return Err(io(e, "cannot create the lock")),
            }
        }
        match live_holder(dir) {
            Some(h) => Err(in_use(dir, &h, "it is")),
            None => Err(RunError::Locked {
                dir: dir.to_path_buf(),
                reason: "another process took its lock at the same moment; nothing was changed".into(),
            }),
        }
    }

    fn held(path: PathBuf, holder: Holder) -> RunLock {
        let (tx, rx) = mpsc::channel::<()>();
        let p = path.clone();
        let beat = std::thread::Builder::new()
            .name("run-dir lock heartbeat".into())
            .spawn(move || {
                while let Err(mpsc::RecvTimeoutError::Timeout) = rx.recv_timeout(HEARTBEAT) {
                    if let Ok(f) = fs::OpenOptions::new().write(true).open(&p) {
                        let _ = f.set_modified(SystemTime::now());
                    }
                }
            })
            .ok();
        RunLock {
            path,
            holder,
            stop: Some(tx),
            beat,
        }
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        drop(self.stop.take());
        if let Some(b) = self.beat.take() {
            let _ = b.join();
        }
        // removed only while it still names this process
        let ours = fs::read_to_string(&self.path)
            .ok()
            .and_then(|t| serde_json::from_str::<Holder>(&t).ok())
            .is_some_and(|h| h == self.holder);
        if ours {
            let _ = fs::remove_file(&self.path);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_of_known_instants() {
        assert_eq!(utc(0), "1970-01-01 00:00:00 UTC");
        assert_eq!(utc(951_782_400), "2000-02-29 00:00:00 UTC");
        assert_eq!(utc(1_797_592_923), "2026-12-18 11:22:03 UTC");
    }

    #[test]
    fn this_process_is_alive_and_a_gone_pid_is_not() {
        let d = tempfile::tempdir().unwrap();
        let me = Holder::this_process();
        assert!(me.alive(&d.path().join(LOCK_FILE)));
        let gone = Holder {
            pid: u32::MAX - 1,
            ..me.clone()
        };
        assert!(!gone.alive(&d.path().join(LOCK_FILE)));
        // the same pid with another start time is a reused pid: not the holder
        let reused = Holder {
            start_ticks: me.start_ticks.map(|t| t + 1),
            ..me
        };
        if reused.start_ticks.is_some() {
            assert!(!reused.alive(&d.path().join(LOCK_FILE)));
        }
    }
}

//! Memory a config asks for, checked against what the machine has before any work starts, so
//! that a replay of 10^12 transitions is a clear error naming its key and the numbers rather than
//! an abort ("memory allocation failed") after the run directory exists.

use crate::error::{Result, invalid};

/// Bytes of memory available to this process: `MemAvailable` of `/proc/meminfo`, lowered to the
/// room left under a cgroup v2 limit (`/sys/fs/cgroup/memory.max`) where one is set. `None` where
/// neither can be read (the checks then pass).
pub fn available_bytes() -> Option<u128> {
    let meminfo = std::fs::read_to_string("/proc/meminfo").ok().and_then(|t| {
        t.lines()
            .find_map(|l| l.strip_prefix("MemAvailable:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u128>().ok())
            .map(|kb| kb * 1024)
    });
    let read = |p: &str| {
        std::fs::read_to_string(p)
            .ok()
            .and_then(|t| t.trim().parse::<u128>().ok())
    };
    let cgroup = read("/sys/fs/cgroup/memory.max")
        .map(|max| max.saturating_sub(read("/sys/fs/cgroup/memory.current").unwrap_or(0)));
    match (meminfo, cgroup) {
        (Some(a), Some(b)) => Some(a.min(b)),
        (a, b) => a.or(b),
    }
}

/// `n` bytes as people read them: `1.5 GiB`.
pub fn human_bytes(n: u128) -> String {
    let units = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = n as f64;
    let mut u = 0;
    while v >= 1024.0 && u + 1 < units.len() {
        v /= 1024.0;
        u += 1;
    }
    if u == 0 {
        format!("{n} B")
    } else {
        format!("{v:.1} {}", units[u])
    }
}

/// Refuses `field` when what it asks for, `bytes` (for `what`), exceeds the memory available.
pub fn check_memory(field: &str, what: &str, bytes: u128) -> Result<()> {
    check_memory_against(field, what, bytes, available_bytes())
}

/// [`check_memory`] against `available` bytes (`None`: unknown, passes).
pub fn check_memory_against(field: &str, what: &str, bytes: u128, available: Option<u128>) -> Result<()> {
    match available {
        Some(avail) if bytes > avail => Err(invalid(
            field,
            format!(
                "{what} would take {} of memory, more than the {} available; use a smaller value",
                human_bytes(bytes),
                human_bytes(avail)
            ),
        )),
        _ => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_read_as_people_read_them() {
        assert_eq!(human_bytes(512), "512 B");
        assert_eq!(human_bytes(1536), "1.5 KiB");
        assert_eq!(human_bytes(3 << 30), "3.0 GiB");
    }

    #[test]
    fn a_size_over_the_memory_is_refused_naming_the_key_and_the_numbers() {
        assert!(check_memory_against("ddpg.replay_capacity", "the replay", 10, Some(100)).is_ok());
        assert!(check_memory_against("ddpg.replay_capacity", "the replay", 10, None).is_ok());
        let e = check_memory_against("ddpg.replay_capacity", "the replay", 5 << 40, Some(1 << 30))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("ddpg.replay_capacity") && e.contains("5.0 TiB") && e.contains("1.0 GiB"),
            "{e}"
        );
        assert!(available_bytes().is_none_or(|b| b > 0));
    }
}

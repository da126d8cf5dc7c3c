//! Limits checked before work starts: memory a request would need against
//! what the machine has, so that an impossible size is refused with the
//! numbers instead of swapping the machine to a halt or aborting on a failed
//! allocation.

use crate::ModelError;

/// The environment variable that turns the check off, for a user who knows
/// better (a machine whose memory the kernel under-reports, say).
pub const IGNORE: &str = "CG_IGNORE_MEMORY";

/// Memory this process may still take, bytes, where the system says: the
/// least of the machine's `MemAvailable` (/proc/meminfo), what is left
/// under this process's address-space limit (`ulimit -v`: /proc/self/limits
/// less /proc/self/status's `VmSize`) and what is left under its control
/// group's limit (cgroup v2 `memory.max` less `memory.current`: a
/// container, a Slurm job, a Jupyter server with a cap).
pub fn available_memory() -> Option<f64> {
    let field = |text: &str, key: &str| -> Option<f64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line[key.len()..].split_whitespace().next()?.parse().ok()
    };
    let machine = std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|t| field(&t, "MemAvailable:"))
        .map(|kb| kb * 1024.0);
    let address_space = std::fs::read_to_string("/proc/self/limits")
        .ok()
        .and_then(|t| field(&t, "Max address space"))
        .and_then(|limit| {
            let used = std::fs::read_to_string("/proc/self/status")
                .ok()
                .and_then(|t| field(&t, "VmSize:"))?
                * 1024.0;
            Some((limit - used).max(0.0))
        });
    let cgroup = std::fs::read_to_string("/sys/fs/cgroup/memory.max")
        .ok()
        .and_then(|t| t.trim().parse::<f64>().ok())
        .and_then(|max| {
            let used: f64 = std::fs::read_to_string("/sys/fs/cgroup/memory.current")
                .ok()?
                .trim()
                .parse()
                .ok()?;
            Some((max - used).max(0.0))
        });
    [machine, address_space, cgroup]
        .into_iter()
        .flatten()
        .reduce(f64::min)
}

/// Refuse a request for `bytes` of memory beyond what is available,
/// naming `key` (the setting that asked for it) and its `value`.
pub fn check_memory(
    bytes: f64,
    key: &str,
    value: impl std::fmt::Display,
) -> Result<(), ModelError> {
    if std::env::var_os(IGNORE).is_some_and(|v| !v.is_empty() && v != "0") {
        return Ok(());
    }
    let Some(have) = available_memory() else {
        return Ok(());
    };
    if bytes.is_finite() && bytes <= have {
        return Ok(());
    }
    Err(ModelError::InvalidParam {
        key: key.into(),
        value: value.to_string(),
        reason: format!(
            "needs about {:.1} GB of memory, more than the {:.1} GB this machine has available: ask for less, \
             or set {IGNORE}=1 to try anyway",
            bytes / 1e9,
            have / 1e9
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_past_the_machine_are_refused_with_the_numbers() {
        let Some(have) = available_memory() else {
            eprintln!("skipped: no /proc/meminfo here");
            return;
        };
        check_memory(0.5 * have, "system.n", 1).unwrap();
        let e = check_memory(2.0 * have, "system.n", 7)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("system.n") && e.contains("GB") && e.contains(IGNORE),
            "{e}"
        );
        assert!(check_memory(f64::INFINITY, "x", 1).is_err());
    }
}

//! Limits checked before work starts: memory a request would need against
//! what the machine has, so that an impossible size is refused with the
//! numbers instead of swapping the machine to a halt or aborting on a failed
//! allocation.

use crate::ModelError;

/// The environment variable that turns the check off, for a user who knows
/// better (a machine whose memory the kernel under-reports, say).
pub const IGNORE: &str = "CG_IGNORE_MEMORY";

/// Memory available to a new process, bytes (`MemAvailable` of
/// /proc/meminfo), where the system says.
pub fn available_memory() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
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

//! Fault points for the crash tests. With `CG_FAULT_PAUSE=POINT:N` in the
//! environment the process stops the N-th time it passes POINT, says so on
//! stderr and waits to be killed, so that a test can `kill -9` it at an
//! exact moment (half-way through writing a file, say) rather than only at
//! random ones. Without the variable a point costs one atomic load.
//!
//! The points:
//!
//! | point | where |
//! |---|---|
//! | `prepare` | each progress report of the packing's preparation |
//! | `write` | a file's temporary written in full, not yet renamed into place (every file written through [`crate::atomic`]: a run's parts, checkpoint, status and run.toml, a sweep's manifest and Slurm scripts) |

use std::sync::OnceLock;
use std::sync::atomic::{AtomicU64, Ordering};

static TARGET: OnceLock<Option<(String, u64)>> = OnceLock::new();
static PASSED: AtomicU64 = AtomicU64::new(0);

/// The environment variable that arms a fault point.
pub const VAR: &str = "CG_FAULT_PAUSE";

fn target() -> &'static Option<(String, u64)> {
    TARGET.get_or_init(|| {
        let v = std::env::var(VAR).ok()?;
        let (name, n) = v.split_once(':')?;
        Some((name.to_string(), n.parse().ok()?))
    })
}

/// Pass fault point `name`: returns at once unless `CG_FAULT_PAUSE` names
/// this point and this is its N-th passage, in which case it never
/// returns.
pub fn point(name: &str, detail: impl FnOnce() -> String) {
    let Some((armed, n)) = target() else {
        return;
    };
    if armed != name || PASSED.fetch_add(1, Ordering::SeqCst) + 1 != *n {
        return;
    }
    eprintln!(
        "cg: fault point {name}:{n} reached ({}), pid {}: waiting to be killed",
        detail(),
        std::process::id()
    );
    loop {
        std::thread::sleep(std::time::Duration::from_secs(3600));
    }
}

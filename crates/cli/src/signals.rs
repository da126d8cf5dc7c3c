//! SIGINT and SIGTERM: a run or a sweep asked to stop stops cleanly, its
//! files whole and resumable from the last checkpoint, instead of dying
//! mid-write or leaving its children running.

use std::sync::Arc;
use std::sync::OnceLock;
use std::sync::atomic::{AtomicBool, Ordering};

use crate::error::CliError;

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();

/// Catch SIGINT and SIGTERM from now on: they set the flag
/// [`requested`] reads instead of ending the process.
pub fn catch() -> Result<(), CliError> {
    let flag = STOP.get_or_init(|| Arc::new(AtomicBool::new(false)));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(flag))
            .map_err(|e| CliError::io("signal handler", e))?;
    }
    Ok(())
}

/// Whether a stop was asked for since [`catch`].
pub fn requested() -> bool {
    STOP.get().is_some_and(|f| f.load(Ordering::Relaxed))
}

/// Ask process `pid` (a child) to stop, as SIGTERM does.
pub fn terminate(pid: u32) {
    if let Some(pid) = rustix::process::Pid::from_raw(pid as i32) {
        let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
    }
}

/// The monitor's answer to a progress report once a stop was asked for:
/// a run shearing stops at once (resumable from its last checkpoint); a
/// run still preparing has nothing to keep, so the process ends here (the
/// folder is started again by the next `cg run --resume` or sweep).
pub fn control(
    p: &cg_engine::run::Progress,
    otherwise: cg_engine::run::Control,
) -> cg_engine::run::Control {
    if !requested() {
        return otherwise;
    }
    if p.phase == cg_format::status::Phase::Preparing {
        eprintln!("stopped by a signal during the preparation; nothing to keep");
        std::process::exit(130);
    }
    cg_engine::run::Control::Stop
}

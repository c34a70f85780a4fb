//! The stop signals of `fdem run`: the first sets the run's stop flag (the library's run
//! writes a checkpoint at its next sample and stops, resumable), a second one exits at once.

use anyhow::{anyhow, bail, Result};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

/// Signals that stop a run with a checkpoint: Ctrl-C, SLURM's and a service manager's
/// SIGTERM, SIGUSR1 (`sbatch --signal=B:USR1@60`) and SIGUSR2, the parent-death signal
/// the sweep runner gives its runs (`PR_SET_PDEATHSIG`).
const STOP_SIGNALS: [libc::c_int; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGUSR1, libc::SIGUSR2];

/// The signal that stops a run like the others but is never a *second* signal: a SLURM
/// job at its time limit sends SIGTERM to every process of the job, its dask worker dies
/// at once, and the run's parent-death signal must not then force it out before its
/// checkpoint.
const QUIET_STOP_SIGNAL: libc::c_int = libc::SIGUSR2;

/// The run's stop flag, for the signal handler.
static STOP_FLAG: std::sync::OnceLock<Arc<AtomicBool>> = std::sync::OnceLock::new();
/// Stop signals received, SIGUSR2 aside.
static SIGNALS: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
/// Whether the stop has been announced.
static ANNOUNCED: AtomicBool = AtomicBool::new(false);

/// The first stop signal sets the flag (the run writes a checkpoint at its next sample
/// and exits with [`EXIT_RESUMABLE`](crate::run::EXIT_RESUMABLE)); a second one (SIGINT, SIGTERM or SIGUSR1) exits at
/// once with 128 + the signal, losing what came after the last checkpoint; SIGUSR2
/// ([`QUIET_STOP_SIGNAL`]) only ever sets the flag. Only async-signal-safe calls inside.
extern "C" fn on_stop_signal(sig: libc::c_int) {
    let say = |m: &[u8]| {
        // SAFETY: write(2) on stderr with a valid buffer is async-signal-safe
        unsafe { libc::write(2, m.as_ptr().cast(), m.len()) };
    };
    let name: &[u8] = match sig {
        libc::SIGINT => b"SIGINT",
        libc::SIGTERM => b"SIGTERM",
        libc::SIGUSR1 => b"SIGUSR1",
        libc::SIGUSR2 => b"SIGUSR2, its parent died",
        _ => b"a signal",
    };
    if sig != QUIET_STOP_SIGNAL && SIGNALS.fetch_add(1, Ordering::SeqCst) > 0 {
        say(b"\nfdem: second stop signal (");
        say(name);
        say(b"): exiting now (the last checkpoint is kept)\n");
        // SAFETY: _exit is async-signal-safe and ends the process at once
        unsafe { libc::_exit(128 + sig) };
    }
    if let Some(flag) = STOP_FLAG.get() {
        flag.store(true, Ordering::SeqCst);
    }
    if !ANNOUNCED.swap(true, Ordering::SeqCst) {
        say(b"\nfdem: stop signal (");
        say(name);
        say(
            b"): writing a checkpoint at the next sample, then stopping (signal again \
              to stop at once)\n",
        );
    }
}

/// Install [`on_stop_signal`] for [`STOP_SIGNALS`], setting `stop`.
pub(crate) fn install_signals(stop: Arc<AtomicBool>) -> Result<()> {
    STOP_FLAG
        .set(stop)
        .map_err(|_| anyhow!("the signal handlers are installed twice"))?;
    for sig in STOP_SIGNALS {
        // SAFETY: a zeroed sigaction with a plain handler, an empty mask and no flags but
        // SA_RESTART is valid; the handler only makes async-signal-safe calls.
        let ok = unsafe {
            let mut sa: libc::sigaction = std::mem::zeroed();
            sa.sa_sigaction = on_stop_signal as *const () as libc::sighandler_t;
            sa.sa_flags = libc::SA_RESTART;
            libc::sigemptyset(&mut sa.sa_mask);
            libc::sigaction(sig, &sa, std::ptr::null_mut()) == 0
        };
        if !ok {
            bail!(
                "cannot install the handler of signal {sig}: {}",
                std::io::Error::last_os_error()
            );
        }
    }
    Ok(())
}

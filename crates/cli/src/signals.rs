//! Ctrl-C (SIGINT) and SIGTERM: one line, the staging folder of a run removed, the
//! previous output kept, exit code 130 / 143 (128 + the signal, as shells report it).
//!
//! Both signals are blocked in every thread (the mask is set before any thread starts,
//! and threads inherit it) and taken by `sigwait` on one thread of our own, so no
//! signal handler ever runs. A handler would not do: METIS (GKlib, under the
//! nested-dissection ordering) installs its own SIGTERM handler with `signal()` for
//! the length of each call and `longjmp`s from it, so a SIGTERM in a solve skipped our
//! handler and crashed the process (SIGSEGV in `__longjmp`, 3 of 10 tries with a
//! handler from signal-hook). Hence `nix` (safe `pthread_sigmask`/`sigwait`) rather
//! than signal-hook or ctrlc, whose handlers the library replaces (ctrlc also cannot
//! tell SIGINT from SIGTERM).
//!
//! Child processes inherit the mask: the only ones cpmesh starts are cpmesh itself
//! (`bench`), which sets up the same thread.

use nix::sys::signal::{SigSet, SigmaskHow, Signal, pthread_sigmask};

/// Block SIGINT and SIGTERM and start the thread that waits for them. Call it first
/// in `main`, before any other thread is started (they would not inherit the mask).
pub fn install() {
    let mut set = SigSet::empty();
    set.add(Signal::SIGINT);
    set.add(Signal::SIGTERM);
    if let Err(e) = pthread_sigmask(SigmaskHow::SIG_BLOCK, Some(&set), None) {
        // Without the mask the default applies: the process ends, and the next run
        // removes the staging folder.
        eprintln!(
            "warning: cannot handle Ctrl-C ({e}); an interrupted run leaves its staging folder until the next run"
        );
        return;
    }
    let spawned = std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            let Ok(sig) = set.wait() else { return };
            let name = sig.as_str();
            // Held until the process ends: no run commits after this.
            let stopped = cpmesh_pipeline::abandon_runs();
            let kept = match stopped.targets.as_slice() {
                [] => String::new(),
                targets => format!(
                    "; removed the staging folder, the output folder {} is as it was before the run",
                    targets
                        .iter()
                        .map(|t| format!("`{}`", t.display()))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            };
            eprintln!("\ninterrupted ({name}): stopped{kept}");
            std::process::exit(128 + sig as i32);
        });
    if spawned.is_err() {
        // Nobody would take the signals: let them end the process as before.
        let _ = pthread_sigmask(SigmaskHow::SIG_UNBLOCK, Some(&set), None);
    }
}

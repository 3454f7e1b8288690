//! Ctrl-C (SIGINT) and SIGTERM: one line, the staging folder of a run removed, the
//! previous output kept, exit code 130 / 143 (128 + the signal, as shells report it).
//!
//! signal-hook rather than ctrlc: ctrlc runs one handler for every termination signal
//! and does not say which arrived, and the exit code must tell SIGINT from SIGTERM.
//! The handler runs on an ordinary thread (signal-hook's iterator), so it may take
//! locks and remove files.

/// Install the handler for the rest of the process (once; later calls do nothing).
pub fn install() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
            Ok(s) => s,
            // Without the handler the default applies: the process ends, and the next
            // run removes the staging folder.
            Err(e) => {
                eprintln!("warning: cannot handle Ctrl-C ({e}); an interrupted run leaves its staging folder until the next run");
                return;
            }
        };
        std::thread::spawn(move || {
            if let Some(sig) = signals.forever().next() {
                let name = if sig == SIGINT { "SIGINT" } else { "SIGTERM" };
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
                std::process::exit(128 + sig);
            }
        });
    });
}

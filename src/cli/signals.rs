//! How the process ends on signals: quietly on a closed standard output, cleanly (the
//! temporaries removed) on SIGINT and SIGTERM.

/// A reader that closes standard output early (`urbanscan generate | head`) ends the
/// process as it ends `cat`: by SIGPIPE's default action. Rust's runtime ignores SIGPIPE,
/// so every later print to the closed pipe would panic. Output files are unaffected: the
/// commands print to standard output after their files are finished.
#[cfg(unix)]
pub fn end_quietly_when_stdout_closes() {
    // SAFETY: `signal` with `SIG_DFL` installs no handler code; called first in `main`,
    // before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
pub fn end_quietly_when_stdout_closes() {}

/// On SIGINT or SIGTERM, removes the temporaries being written (the hidden staging
/// directories and `.partial` files; finished files and caches stay) and exits with
/// status 128 + the signal's number, as a shell reports a process the signal ended.
#[cfg(unix)]
pub fn exit_cleanly_on_signals() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let mut signals = match signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) {
        Ok(s) => s,
        Err(e) => {
            eprintln!(
                "warning: cannot handle SIGINT and SIGTERM ({e}): an interruption may leave temporaries behind"
            );
            return;
        }
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            let _held = urbanscan::output::interrupt::remove_temporaries();
            let name = if signal == SIGINT {
                "SIGINT"
            } else {
                "SIGTERM"
            };
            eprintln!("interrupted ({name}): temporaries removed, finished files kept");
            std::process::exit(128 + signal);
        }
    });
}

#[cfg(not(unix))]
pub fn exit_cleanly_on_signals() {}

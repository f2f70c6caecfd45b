//! `urbanscan`: the command-line interface. Thin glue over the library crates: parse the
//! arguments, call the library, report errors for people, exit with a status that says
//! what happened (0 success, 1 a failed check, 2 invalid input or an error). One module
//! per command in `cli/`.

#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic)
)]

use std::process::ExitCode;

use clap::Parser;

mod cli;

use cli::Failure;

/// mimalloc instead of the system allocator: the detector allocates per scan (clusters,
/// samples, pairs), and glibc's malloc cost it 4–5 % of its time (BENCHMARKS.md). The
/// libraries leave the choice to the program that embeds them.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

fn main() -> ExitCode {
    cli::signals::end_quietly_when_stdout_closes();
    let cli = cli::Cli::parse();
    cli::signals::exit_cleanly_on_signals();
    let result = cli::dispatch(cli.command);
    // An interruption's handler removes the temporaries and exits (128 + the signal);
    // errors caused by the removal are not reported.
    urbanscan::output::interrupt::wait_if_interrupted();
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Check(message)) => {
            eprintln!("{message}");
            ExitCode::from(1)
        }
        Err(Failure::Error(e)) => {
            eprintln!("error: {}", cli::error_text(&e));
            ExitCode::from(2)
        }
    }
}

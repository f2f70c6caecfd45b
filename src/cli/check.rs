//! `urbanscan check`: validate scenario files.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

use super::args::SetArg;
use super::error_text;

#[derive(Args)]
pub struct CheckArgs {
    /// Scenario files (RON).
    #[arg(required = true)]
    files: Vec<PathBuf>,
    #[command(flatten)]
    set: SetArg,
}

pub fn run(args: CheckArgs) -> Result<()> {
    let overrides = args.set.overrides()?;
    let mut bad = 0;
    for f in &args.files {
        match urbanscan::defaults::load_scenario(Some(f), &overrides) {
            Ok(_) => println!("{}: ok", f.display()),
            Err(e) => {
                bad += 1;
                eprintln!("{}", error_text(&e.into()));
            }
        }
    }
    if bad > 0 {
        bail!("{bad} of {} scenario file(s) invalid", args.files.len());
    }
    Ok(())
}

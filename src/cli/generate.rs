//! `ommscope generate`. (Being written: see the generator helper.)

use std::process::ExitCode;

use anyhow::{Result, bail};

#[derive(Debug, clap::Args)]
pub struct GenerateArgs {
    /// What to generate.
    what: String,
}

pub fn run(args: GenerateArgs) -> Result<ExitCode> {
    bail!("cannot generate '{}' yet", args.what)
}

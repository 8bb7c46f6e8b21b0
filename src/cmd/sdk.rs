//! `cabwipe sdk python [--out DIR]`: the Python SDK module of this binary (`cabwipe_node.py`),
//! for running or testing a Python node outside a launch, or for an editor's completion. A launch
//! puts the same file on its Python nodes' `PYTHONPATH` by itself.

use anyhow::{bail, Context, Result};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct SdkArgs {
    /// Which kit: `python` (the Rust one is the crate `cabwipe-sdk`, sdk/rust).
    pub language: String,
    /// Write `cabwipe_node.py` into this directory (default: print it).
    #[arg(long)]
    pub out: Option<PathBuf>,
}

pub fn run(a: &SdkArgs) -> Result<ExitCode> {
    if a.language != "python" {
        bail!(
            "sdk `{}`: only `python` is written out (for Rust, depend on the crate cabwipe-sdk in sdk/rust)",
            a.language
        );
    }
    match &a.out {
        None => print!("{}", crate::sdk::PYTHON_SDK),
        Some(dir) => {
            if !dir.is_dir() {
                bail!("--out {}: not a directory", dir.display());
            }
            let f = dir.join("cabwipe_node.py");
            std::fs::write(&f, crate::sdk::PYTHON_SDK).with_context(|| format!("cannot write {}", f.display()))?;
            println!("{}", f.display());
        }
    }
    Ok(ExitCode::SUCCESS)
}

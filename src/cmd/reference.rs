//! `cabwipe manifest-reference MANIFEST...`: the manifest reference as Markdown
//! (`cabwipe_config::reference`; `docs/manifest.md` is its output on the shipped manifests).

use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct ReferenceArgs {
    /// Manifests whose validation records the ranges shown (each must validate); the shipped
    /// ones: `launch/*.toml launch/*/*.toml`.
    #[arg(required = true)]
    manifests: Vec<PathBuf>,
}

pub fn run(a: &ReferenceArgs) -> Result<ExitCode> {
    print!("{}", cabwipe_config::reference::markdown(&a.manifests)?);
    Ok(ExitCode::SUCCESS)
}

//! `cabwipe graph MANIFEST [--dot | --json]`: the planned components, their services and types.

use crate::launch::plan;
use crate::manifest::Manifest;
use anyhow::Result;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct GraphArgs {
    manifest: PathBuf,
    /// Graphviz DOT instead of text.
    #[arg(long, conflicts_with = "json")]
    dot: bool,
    /// JSON instead of text: every component with its inputs and outputs (service, type).
    #[arg(long)]
    json: bool,
}

pub fn run(a: &GraphArgs) -> Result<ExitCode> {
    let m = Manifest::load(&a.manifest)?;
    let p = plan(&m)?;
    let wired: Vec<_> = p.iter().map(|c| crate::nodes::ports(&m, c)).collect();
    let listing = |v: &[(String, String)]| {
        v.iter().map(|(s, t)| serde_json::json!({"service": s, "type": t})).collect::<Vec<_>>()
    };
    if a.json {
        let comps: Vec<_> = p
            .iter()
            .zip(&wired)
            .map(|(c, (ins, outs))| {
                serde_json::json!({
                    "name": c.name(),
                    "user": c.user().is_some(),
                    "command": c.command,
                    "inputs": listing(ins),
                    "outputs": listing(outs),
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&serde_json::json!({ "components": comps }))?);
    } else if a.dot {
        println!("digraph cabwipe {{\n  rankdir=LR;\n  node [shape=box];");
        for c in p.iter().filter(|c| c.user().is_some()) {
            println!("  \"{}\" [style=\"rounded,filled\", fillcolor=\"lightyellow\"];", c.name());
        }
        for (c, (_, outs)) in p.iter().zip(&wired) {
            for (s, t) in outs {
                for (d, _) in p.iter().zip(&wired).filter(|(_, (ins, _))| ins.iter().any(|(i, _)| i == s)) {
                    println!("  \"{}\" -> \"{}\" [label=\"{s}\\n{t}\"];", c.name(), d.name());
                }
            }
        }
        println!("}}");
    } else {
        for (c, (ins, outs)) in p.iter().zip(&wired) {
            let cmd =
                c.command.as_ref().map(|v| v.join(" ")).unwrap_or_else(|| format!("cabwipe component {}", c.name()));
            println!("{} ({cmd})", c.name());
            for (s, t) in ins {
                println!("  in  {s:<20} {t}");
            }
            for (s, t) in outs {
                println!("  out {s:<20} {t}");
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

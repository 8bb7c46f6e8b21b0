//! `cabwipe graph MANIFEST [--dot | --json]`: the planned components, their services and types.

use crate::launch::plan;
use crate::manifest::Manifest;
use crate::nodes::Port;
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
    let wired: Vec<_> = p.iter().map(|c| crate::nodes::named_ports(&m, c)).collect();
    let listing = |v: &[Port]| {
        v.iter().map(|p| serde_json::json!({"port": p.name, "service": p.service, "type": p.ty})).collect::<Vec<_>>()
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
            for o in outs {
                let (s, t) = (&o.service, &o.ty);
                for (d, _) in p.iter().zip(&wired).filter(|(_, (ins, _))| ins.iter().any(|i| &i.service == s)) {
                    println!("  \"{}\" -> \"{}\" [label=\"{s}\\n{t}\"];", c.name(), d.name());
                }
            }
        }
        println!("}}");
    } else {
        let all = || p.iter().zip(&wired).flat_map(|(c, (i, o))| i.iter().chain(o).map(move |x| (c, x)));
        let w = all().map(|(c, x)| c.name().len() + 1 + x.name.len()).max().unwrap_or(0);
        let sw = all().map(|(_, x)| x.service.len()).max().unwrap_or(0);
        for (c, (ins, outs)) in p.iter().zip(&wired) {
            let cmd =
                c.command.as_ref().map(|v| v.join(" ")).unwrap_or_else(|| format!("cabwipe component {}", c.name()));
            println!("{} ({cmd})", c.name());
            for i in ins {
                println!("  in  {:<w$} <- {:<sw$} {}", i.name, i.service, i.ty);
            }
            for o in outs {
                println!("  out {:<w$} -> {:<sw$} {}", format!("{}.{}", c.name(), o.name), o.service, o.ty);
            }
        }
        println!(
            "\nWire a node's input from an output's `<component>.<port>` (e.g. `sensor.wrench`); remap a \
             stage's input with\n[launch.components.<stage>] inputs = {{ <in port> = \"<node>.<port>\" }} (README, \
             \"Writing your own component\")."
        );
    }
    Ok(ExitCode::SUCCESS)
}

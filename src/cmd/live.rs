//! `cabwipe live [--graph G] [--addr HOST:PORT]`: serves a running launch to Foxglove
//! (`cabwipe_live`). `cabwipe launch --live` starts the same server with the graph.

use crate::manifest::Manifest;
use crate::registry::running;
use anyhow::{Context, Result};
use cabwipe_runtime::Graph;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(clap::Args)]
pub struct LiveArgs {
    /// The launch to watch: its run's name (`[run] name`) or its graph id (`cabwipe swap --list`
    /// lists both); needed only when several run.
    #[arg(long)]
    graph: Option<String>,
    /// Where to listen. The default reaches this machine only; another address lets anyone on
    /// that network watch the run and change its gains (there is no authentication).
    #[arg(long, default_value = cabwipe_config::addr::DEFAULT_ADDR, value_name = "HOST:PORT")]
    addr: String,
    /// Started by `cabwipe launch --live`: the launch's manifest (the graph comes from the
    /// environment, as for the components).
    #[arg(long, hide = true)]
    manifest: Option<PathBuf>,
}

pub fn run(a: &LiveArgs) -> Result<ExitCode> {
    cabwipe_config::addr::parse_addr(&a.addr)?;
    let (m, graph) = watched(a.manifest.as_deref(), a.graph.as_deref())?;
    serve(&m, &graph, &a.addr)?;
    Ok(ExitCode::SUCCESS)
}

/// The launch a view watches and its manifest: the one that started it (`manifest`, the graph
/// from the environment), else the running launch named `graph` (or the only one).
pub(crate) fn watched(manifest: Option<&std::path::Path>, graph: Option<&str>) -> Result<(Manifest, Graph)> {
    let (manifest, graph) = match manifest {
        Some(m) => (m.to_path_buf(), Graph::from_env()?),
        None => {
            let launches = running()?;
            let l = crate::registry::find_launch(&launches, graph)?;
            let g = Graph::new(&l.graph)?.with_lossless(l.lossless).with_extra_readers(l.extra_readers);
            (PathBuf::from(&l.manifest), g)
        }
    };
    let m = Manifest::load(&manifest).with_context(|| format!("the launch's manifest {}", manifest.display()))?;
    Ok((m, graph))
}

/// The live view of the graph, until it is told to stop.
#[cfg(feature = "live")]
fn serve(m: &Manifest, graph: &Graph, addr: &str) -> Result<()> {
    let node = graph.node("live")?;
    let c = cabwipe_live::LiveConfig {
        run_name: m.raw.run.name.clone(),
        params: cabwipe_live::params::Source {
            manifest_text: m.text.clone(),
            user_nodes: m.nodes.iter().map(|u| (u.name().to_string(), u.spec.params.clone())).collect(),
        },
        taps: crate::component::taps_config(m, m.urdf_text()?),
    };
    cabwipe_live::run(c, graph, &node, addr)
}

#[cfg(not(feature = "live"))]
fn serve(_: &Manifest, _: &Graph, _: &str) -> Result<()> {
    anyhow::bail!("this cabwipe was built without the live view (cargo feature `live`)")
}

//! `cabwipe observe` (started by `cabwipe launch --observers N`, for `cabwipe bench`): a passive
//! observer of every service of the loop, as a live viewer, a monitor or a user's logging node
//! would be — to show what each extra reader costs the control loop. Over iceoryx2 it holds one
//! subscriber per service and polls them every 10 ms (no listener: the loop's publishers do not
//! wake it; each delivers one more pointer into its queue). Over Unix sockets every publisher
//! sends it one more datagram per message (`cabwipe_node::transport`), which it reads on the same
//! schedule. It counts what it took, and from how many services, and says so on exit.

use anyhow::{bail, Result};
use cabwipe_node::transport::{In, Ports, Transport};
use cabwipe_recording::Message;
use cabwipe_runtime::{Graph, ZeroCopySend};
use std::fmt::Debug;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use cabwipe_graph::names::{observer_name as name, MAX_OBSERVERS};

#[derive(clap::Args)]
pub struct ObserveArgs {
    /// Which observer of the graph (0-based).
    #[arg(long)]
    index: usize,
    /// The graph's Unix-socket directory (a `launch --unix-sockets` graph).
    #[arg(long)]
    uds_dir: Option<PathBuf>,
}

trait Drain {
    fn drain_all(&self) -> Result<usize>;
}

impl<T: Message + Debug + ZeroCopySend> Drain for In<T> {
    fn drain_all(&self) -> Result<usize> {
        self.drain(|_| {})
    }
}

fn input(ports: &Ports, service: &'static str, ty: &str) -> Result<Box<dyn Drain>> {
    fn open<T: Message + Debug + ZeroCopySend + 'static>(p: &Ports, s: &str) -> Result<Box<dyn Drain>> {
        Ok(Box::new(In::<T>::open_polled(p, s)?))
    }
    cabwipe_graph::with_message_type!(ty, T => open::<T>(ports, service),
        else bail!("an observer cannot read `{service}` ({ty})"))
}

pub fn run(a: &ObserveArgs) -> Result<ExitCode> {
    if a.index >= MAX_OBSERVERS {
        bail!("--index {}: a graph takes at most {MAX_OBSERVERS} observers", a.index);
    }
    let graph = Graph::from_env()?;
    let _release = cabwipe_runtime::ReleaseOnDrop(graph.clone());
    let me = name(a.index);
    let node = graph.node(&me)?;
    let transport = match &a.uds_dir {
        Some(d) => Transport::UnixSockets(d.clone()),
        None => Transport::Iceoryx2,
    };
    let ports = Ports { node: &node, graph: &graph, transport: &transport, me: &me, inbox: None, remap: Vec::new() };
    let inputs: Vec<Box<dyn Drain>> =
        cabwipe_graph::EDGES.iter().map(|e| input(&ports, e.service, e.ty)).collect::<Result<_>>()?;
    // Observer 0 also reads the large stream of `--payload-bytes`, if there is one.
    let payload =
        if a.index == 0 { cabwipe_node::payload::PayloadIn::open(&node, &graph, a.uds_dir.as_deref())? } else { None };
    let (mut taken, mut frames) = (0usize, 0u64);
    let mut seen = vec![false; inputs.len()];
    cabwipe_node::kit::serve(&graph, &[], Some(Duration::from_millis(10)), |_| {
        for (i, seen) in inputs.iter().zip(seen.iter_mut()) {
            let n = i.drain_all()?;
            taken += n;
            *seen |= n > 0;
        }
        if let Some(p) = &payload {
            frames = p.frames()?;
        }
        Ok(true)
    })?;
    let from = seen.iter().filter(|s| **s).count();
    eprintln!("{me}: {taken} messages taken from {from} of {} services", seen.len());
    if payload.is_some() {
        eprintln!("{me}: {frames} frames taken");
    }
    Ok(ExitCode::SUCCESS)
}

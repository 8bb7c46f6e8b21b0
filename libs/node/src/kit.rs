//! What every component process is made of, whatever its stage: the arguments the launcher
//! starts it with, the wait loop, and the loop of a one-input stage that hands on each fresh
//! sample once and tells a lockstep plant of the samples that yield nothing.

use crate::skips::Skips;
use crate::stats::{InputTally, StatsOut};
use crate::transport::In;
use anyhow::Result;
use cabwipe_graph::Component;
use cabwipe_interfaces::HasHeader;
use cabwipe_recording::Message;
use cabwipe_runtime::{periods, Graph, Wake};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct ComponentArgs {
    /// Which stage to run.
    pub stage: Component,
    /// The graph's manifest.
    #[arg(long)]
    pub manifest: PathBuf,
    /// Generation of this process (0 at launch, +1 at each restart).
    #[arg(long, default_value_t = 0)]
    pub generation: u32,
    /// State left by a previous instance, as JSON (written by the launcher; see `resume.rs`).
    #[arg(long)]
    pub resume: Option<String>,
    /// Seed of the simulated sensor noise (default: the manifest's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// sim only: advance one control period per joint command instead of in real time.
    #[arg(long)]
    pub lockstep: bool,
    /// sim with --lockstep: the components (comma-separated) whose ports must be open before
    /// the first sample is published (each says so on `lockstep/skip`).
    #[arg(long, value_delimiter = ',')]
    pub lockstep_peers: Vec<String>,
    /// Carry the data over Unix-domain sockets in this directory instead of iceoryx2 (for
    /// `cabwipe bench`).
    #[arg(long)]
    pub uds_dir: Option<PathBuf>,
    /// recorder only: the MCAP file to write.
    #[arg(long, required_if_eq("stage", "recorder"))]
    pub out: Option<PathBuf>,
}

/// The runtime's wait loop with `anyhow`'s error type.
pub fn serve(
    graph: &Graph,
    inputs: &[(cabwipe_runtime::Wakeup, Option<std::time::Duration>)],
    interval: Option<std::time::Duration>,
    on: impl FnMut(Wake) -> Result<bool>,
) -> Result<()> {
    cabwipe_runtime::serve(graph, inputs, interval, on)
}

/// What a stage did with one sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    Published,
    /// Rejected (counted in the stats), nothing published.
    Rejected,
    /// Nothing to publish (e.g. a replayed stream that ran out).
    Nothing,
}

/// The loop of a stage with one input: every sample, oldest first, goes to `f`. The input's
/// deadline (5 periods) only marks silence; the stage itself has nothing to publish then.
/// A sample that yields nothing is reported to a lockstep plant (see [`Skips`]).
pub fn one_input<T: std::fmt::Debug + cabwipe_runtime::ZeroCopySend + Message + HasHeader>(
    graph: &Graph,
    input: &In<T>,
    rate: f64,
    stats: &mut StatsOut,
    skips: &Skips,
    mut f: impl FnMut(T) -> Result<Outcome>,
) -> Result<()> {
    let mut tally = InputTally::default();
    let mut rejected = 0u64;
    skips.ready()?;
    // Kept across wake-ups: the loop allocates nothing in steady state.
    let mut samples = Vec::new();
    let r = serve(graph, &[(input.wakeup(), Some(periods(rate, 5.0)))], None, |w| {
        if w == Wake::Data(0) {
            samples.clear();
            drain_fresh(input, &mut tally, |x| samples.push(x))?;
            for x in samples.drain(..) {
                let h = *HasHeader::header(&x);
                let outcome = f(x)?;
                rejected += (outcome == Outcome::Rejected) as u64;
                if outcome != Outcome::Published {
                    skips.skip(&h)?;
                }
            }
        }
        stats.tick(&[&tally], rejected)?;
        Ok(true)
    });
    stats.finish(&[&tally], rejected);
    r
}

/// Drains `input`, handing on only fresh messages (see [`Freshness`]): while a swapped
/// component's replacement and its predecessor both publish, each sample is seen once, in order.
pub fn drain_fresh<T: std::fmt::Debug + cabwipe_runtime::ZeroCopySend + Message + HasHeader>(
    input: &In<T>,
    tally: &mut InputTally,
    mut f: impl FnMut(T),
) -> Result<usize> {
    input.drain(|x| {
        if tally.accept(HasHeader::header(&x)) {
            f(x)
        }
    })
}

/// What a component process is handed by its dispatcher: its ports in the graph, its statistics,
/// its lockstep skip reports, the state it resumes from, the control rate and its generation.
/// A process crate takes this and its own typed section of the configuration — never the whole
/// manifest.
pub struct Ctx<'a> {
    pub ports: crate::transport::Ports<'a>,
    pub stats: StatsOut,
    pub skips: Skips,
    pub resume: Option<crate::resume::Resume>,
    /// The control rate (Hz).
    pub rate: f64,
    /// Generation of this process (0 at launch, +1 at each restart).
    pub generation: u32,
    pub args: &'a ComponentArgs,
}

impl Ctx<'_> {
    pub fn graph(&self) -> &Graph {
        self.ports.graph
    }
}

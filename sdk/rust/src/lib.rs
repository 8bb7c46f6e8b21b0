//! What a user node (`[[launch.node]]` in a cabwipe manifest) needs to take part in a graph:
//! its ports opened by the names the manifest gives them, a wait loop, its outputs published
//! with the lineage header (its own `seq` and generation, the sensor sample's `source_seq`,
//! stamp and wall time copied from the input), its account in the launcher's summary, and the
//! lockstep words (ready, skipped) that let `cabwipe launch --lockstep` stay bit-exact.
//!
//! ```no_run
//! use cabwipe_sdk::{Node, RawWrench};
//! let node = Node::from_env().unwrap();
//! let (input, output) = (node.input::<RawWrench>("wrench").unwrap(), node.output::<RawWrench>("wrench").unwrap());
//! node.run(&input, |w: RawWrench| Some(w), &output).unwrap();
//! ```
//!
//! The node learns its graph, ports and parameters from the launcher (`CABWIPE_GRAPH`,
//! `CABWIPE_NODE`, `CABWIPE_GENERATION`); run outside a launch it says so.

pub use cabwipe_interfaces::*;
use cabwipe_runtime::account::{InputTally, StatsOut};
use cabwipe_runtime::{Graph, GraphNode, Wake, Wakeup, ZeroCopySend};
use std::cell::Cell;
use std::fmt::Debug;

/// What can go wrong in a node.
#[derive(Debug, thiserror::Error)]
pub enum SdkError {
    #[error("not started by `cabwipe launch`: {0} is not set (run the node from a manifest's [[launch.node]])")]
    NotLaunched(&'static str),
    #[error("{var}: {why}")]
    BadSpec { var: &'static str, why: String },
    #[error("node `{node}` has no {kind} `{port}` in the manifest (its {kind}s: {have})")]
    NoPort { node: String, kind: &'static str, port: String, have: String },
    #[error("{kind} `{port}` of node `{node}` is {declared} in the manifest, but the node opens it as {opened}")]
    WrongType { node: String, kind: &'static str, port: String, declared: String, opened: String },
    #[error(transparent)]
    Runtime(#[from] cabwipe_runtime::RuntimeError),
}

pub type Result<T> = std::result::Result<T, SdkError>;

use cabwipe_interfaces::node::{NodePort as Port, NodeSpec as Spec};

/// A message type's short name (`RawWrench` of `cabwipe/v1/RawWrench`).
fn short_name<T: ZeroCopySend>() -> &'static str {
    // SAFETY: reading the type's name has no precondition; it is `unsafe` only to implement.
    let full = unsafe { <T as ZeroCopySend>::type_name() };
    full.rsplit('/').next().unwrap_or(full)
}

/// An input of the node.
pub struct Input<T: Debug + ZeroCopySend + Copy + 'static> {
    port: cabwipe_runtime::Input<T>,
    tally: std::cell::RefCell<InputTally>,
}

impl<T: Debug + ZeroCopySend + Copy + HasHeader + 'static> Input<T> {
    /// Every fresh message since the last call, oldest first (duplicates and older generations
    /// of a swapped or restarted producer are dropped and counted).
    pub fn drain(&self, mut f: impl FnMut(T)) -> Result<usize> {
        let mut tally = self.tally.borrow_mut();
        Ok(self.port.drain(|m| {
            if tally.accept(m.header()) {
                f(m)
            }
        })?)
    }
}

/// An output of the node: every message goes out with the node's own header.
pub struct Output<T: Debug + ZeroCopySend + Copy + 'static> {
    port: cabwipe_runtime::Output<T>,
    seq: Cell<u64>,
    generation: u32,
}

impl<T: Debug + ZeroCopySend + Copy + HasHeader + 'static> Output<T> {
    /// Publishes `msg` as descending from the message whose header is `from`: its header gets
    /// this output's next `seq`, the node's generation and `from`'s sample lineage.
    pub fn send(&self, mut msg: T, from: &Header) -> Result<()> {
        let seq = self.seq.get();
        self.seq.set(seq + 1);
        *msg.header_mut() = Header::descend(seq, self.generation, from);
        Ok(self.port.send(msg)?)
    }
}

/// The node: its graph, its ports by name, its parameters.
pub struct Node {
    spec: Spec,
    graph: Graph,
    node: GraphNode,
    generation: u32,
    skips: Option<cabwipe_runtime::Output<SampleSkipped>>,
    skip_seq: Cell<u64>,
}

impl Node {
    /// The node as the launcher started it.
    pub fn from_env() -> Result<Node> {
        let text = std::env::var("CABWIPE_NODE").map_err(|_| SdkError::NotLaunched("CABWIPE_NODE"))?;
        let spec: Spec =
            serde_json::from_str(&text).map_err(|e| SdkError::BadSpec { var: "CABWIPE_NODE", why: e.to_string() })?;
        std::env::var(cabwipe_runtime::GRAPH_ENV).map_err(|_| SdkError::NotLaunched("CABWIPE_GRAPH"))?;
        let graph = Graph::from_env()?;
        let generation = std::env::var("CABWIPE_GENERATION").ok().and_then(|g| g.parse().ok()).unwrap_or(0);
        let node = graph.node(&spec.name)?;
        let skips = if graph.lossless() {
            Some(cabwipe_runtime::Output::open(&node, &graph, services::LOCKSTEP_SKIP)?)
        } else {
            None
        };
        Ok(Node { spec, graph, node, generation, skips, skip_seq: Cell::new(0) })
    }

    pub fn name(&self) -> &str {
        &self.spec.name
    }

    /// The graph's control rate (Hz).
    pub fn rate_hz(&self) -> f64 {
        self.spec.rate_hz
    }

    /// This process's generation (0 at launch, +1 at each restart or swap).
    pub fn generation(&self) -> u32 {
        self.generation
    }

    /// The manifest's `params` table of this node.
    pub fn params(&self) -> &serde_json::Value {
        &self.spec.params
    }

    /// A number from `params`.
    pub fn param_f64(&self, key: &str) -> Option<f64> {
        self.spec.params.get(key).and_then(|v| v.as_f64())
    }

    fn port<T: ZeroCopySend>(&self, kind: &'static str, ports: &[Port], name: &str) -> Result<String> {
        let Some(p) = ports.iter().find(|p| p.name == name) else {
            let have: Vec<&str> = ports.iter().map(|p| p.name.as_str()).collect();
            return Err(SdkError::NoPort {
                node: self.spec.name.clone(),
                kind,
                port: name.into(),
                have: if have.is_empty() { "none".into() } else { have.join(", ") },
            });
        };
        if p.ty != short_name::<T>() {
            return Err(SdkError::WrongType {
                node: self.spec.name.clone(),
                kind,
                port: name.into(),
                declared: p.ty.clone(),
                opened: short_name::<T>().into(),
            });
        }
        Ok(p.service.clone())
    }

    /// The input the manifest names `name`, of type `T`.
    pub fn input<T: Debug + ZeroCopySend + Copy + 'static>(&self, name: &str) -> Result<Input<T>> {
        let service = self.port::<T>("input", &self.spec.inputs, name)?;
        let port = cabwipe_runtime::Input::open(&self.node, &self.graph, &service)?;
        Ok(Input { port, tally: Default::default() })
    }

    /// The output the manifest names `name`, of type `T`.
    pub fn output<T: Debug + ZeroCopySend + Copy + 'static>(&self, name: &str) -> Result<Output<T>> {
        let service = self.port::<T>("output", &self.spec.outputs, name)?;
        let port = cabwipe_runtime::Output::open(&self.node, &self.graph, &service)?;
        Ok(Output { port, seq: Cell::new(0), generation: self.generation })
    }

    fn lockstep_word(&self, reason: u32, source_seq: u64) -> Result<()> {
        let Some(out) = &self.skips else { return Ok(()) };
        let seq = self.skip_seq.get();
        self.skip_seq.set(seq + 1);
        let from = Header { source_seq, ..Default::default() };
        Ok(out.send(SampleSkipped {
            header: Header::descend(seq, self.generation, &from),
            component: text_field(&self.spec.name),
            reason,
            _reserved: 0,
        })?)
    }

    /// Every port is open (a lockstep plant waits for this before its first sample).
    pub fn ready(&self) -> Result<()> {
        self.lockstep_word(SKIP_READY, u64::MAX)
    }

    /// The sample `from` descends from gets nothing from this node (so a lockstep plant moves on).
    pub fn skip(&self, from: &Header) -> Result<()> {
        self.lockstep_word(SKIP_NO_OUTPUT, from.source_seq)
    }

    /// The loop of a node with one input and one output: every fresh message, oldest first, goes
    /// to `step`; what it returns is published as descending from it, `None` publishes nothing
    /// (and says so to a lockstep plant). Returns on SIGINT/SIGTERM, its account sent.
    pub fn run<I, O>(&self, input: &Input<I>, mut step: impl FnMut(I) -> Option<O>, output: &Output<O>) -> Result<()>
    where
        I: Debug + ZeroCopySend + Copy + HasHeader + 'static,
        O: Debug + ZeroCopySend + Copy + HasHeader + 'static,
    {
        self.serve(&[input], |node, _| {
            let mut got = Vec::new();
            input.drain(|m| got.push(m))?;
            let mut skipped = 0;
            for m in got {
                let from = *m.header();
                match step(m) {
                    Some(o) => output.send(o, &from)?,
                    None => {
                        skipped += 1;
                        node.skip(&from)?
                    }
                }
            }
            Ok(skipped)
        })
    }

    /// The general loop: sleeps until one of `inputs` has data (or five periods pass), then calls
    /// `on(node, index of the input with data, or None)`, which drains what it needs and returns
    /// how many samples it rejected. Says `ready` first; sends the node's account about once a
    /// second and as it ends (SIGINT/SIGTERM, or an error `on` returns).
    pub fn serve(
        &self,
        inputs: &[&dyn Waitable],
        mut on: impl FnMut(&Node, Option<usize>) -> Result<u64>,
    ) -> Result<()> {
        let mut stats = StatsOut::open(&self.node, &self.graph, &self.spec.name, self.generation)?;
        self.ready()?;
        let waits: Vec<_> = inputs.iter().map(|i| (i.wakeup(), None)).collect();
        let period = cabwipe_runtime::periods(self.spec.rate_hz, 5.0);
        let mut rejected = 0u64;
        let r = cabwipe_runtime::serve(&self.graph, &waits, Some(period), |w| {
            rejected += on(self, if let Wake::Data(i) = w { Some(i) } else { None })?;
            let held: Vec<_> = inputs.iter().map(|i| i.tally()).collect();
            stats.tick(&held.iter().map(|t| &**t).collect::<Vec<_>>(), rejected)?;
            Ok::<bool, SdkError>(true)
        });
        let held: Vec<_> = inputs.iter().map(|i| i.tally()).collect();
        stats.finish(&held.iter().map(|t| &**t).collect::<Vec<_>>(), rejected);
        r
    }
}

/// An input a node's loop sleeps on.
pub trait Waitable {
    fn wakeup(&self) -> Wakeup<'_>;
    /// What it dropped, and the latency of what it took.
    fn tally(&self) -> std::cell::Ref<'_, InputTally>;
}

impl<T: Debug + ZeroCopySend + Copy + 'static> Waitable for Input<T> {
    fn wakeup(&self) -> Wakeup<'_> {
        Wakeup::Listener(self.port.listener())
    }
    fn tally(&self) -> std::cell::Ref<'_, InputTally> {
        self.tally.borrow()
    }
}

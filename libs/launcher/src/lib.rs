//! The launcher: a manifest's graph as processes. It plans the processes ([`launch::plan`]),
//! starts each in an isolated iceoryx2 graph ([`process`]), supervises them (restart, hung
//! components: [`liveness`]), watches the graph for the run's metrics, swaps components on
//! request and stops the graph in order; [`registry`] is how other commands find a running
//! launch. It does not link the components: it starts `cabwipe component <stage>` and the
//! user's programs, and the CLI hands it the checks of real devices ([`launch::Preflight`]).

// The libraries below, by the names this crate's modules use.
use cabwipe_config::{hardware, hosts, manifest, nodes};
use cabwipe_graph::topology;
use cabwipe_metrics as metrics;
use cabwipe_node::{payload, resume, stats, transport};

pub mod launch;
pub mod liveness;
pub mod logs;
pub mod process;
pub mod registry;
pub mod sdk;
pub use cabwipe_config::tempdir;

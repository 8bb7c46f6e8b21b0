//! The `cabwipe` command line: one file per command under [`cmd`] (parse → call one library
//! function → print) and [`component`] (`cabwipe component <stage>`: each built-in component's
//! section of the manifest, handed to its process crate under `components/`). `src/main.rs` is a
//! thin entry over [`cmd::main`]. The logic lives in the crates under `libs/` and `components/`;
//! the re-exports below are the names the commands (and the tests) use for them.
//!
//! Every user error (bad file, bad argument, bad manifest) is reported as one `error:` line on
//! stderr naming what and where, with exit code 2; no panics.

pub mod cmd;
pub mod component;

pub use cabwipe_config::derived;
pub use cabwipe_config::hardware;
pub use cabwipe_config::hosts;
pub use cabwipe_config::manifest;
pub use cabwipe_config::nodes;
pub use cabwipe_config::sets;
pub use cabwipe_graph::topology;
pub use cabwipe_graph::with_message_type;
pub use cabwipe_launcher::launch;
pub use cabwipe_launcher::liveness;
pub use cabwipe_launcher::process;
pub use cabwipe_launcher::registry;
pub use cabwipe_launcher::sdk;
pub use cabwipe_launcher::tempdir;
#[cfg(feature = "live")]
pub use cabwipe_live as live;
pub use cabwipe_lockstep as lockstep;
pub use cabwipe_metrics as metrics;
pub use cabwipe_node::payload;
pub use cabwipe_node::resume;
pub use cabwipe_node::skips;
pub use cabwipe_node::stats;
pub use cabwipe_node::taps;
pub use cabwipe_node::transport;
pub use cabwipe_observer as observe;
pub use cabwipe_replay as replay;

//! The configuration: a manifest as loaded and checked ([`manifest`]), the user's nodes wired
//! into it ([`nodes`]), the hosts of a graph over several machines ([`hosts`]), the real-cell
//! checks ([`hardware`]), `--set key=value` ([`sets`]), a recording's own manifest
//! ([`recorded`]) and the processes a launch will start ([`plan`]). Above the graph description,
//! below the launcher; it runs nothing and opens no port.

pub mod addr;
pub mod hardware;
pub mod hosts;
pub mod manifest;
pub mod nodes;
pub mod plan;
pub mod recorded;
pub mod sets;
pub mod tempdir;
mod validate;

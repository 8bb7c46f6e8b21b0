//! The configuration: a manifest as loaded and checked ([`manifest`]; the checks in `validate.rs`), the user's
//! nodes wired into it ([`nodes`]), the hosts of a graph over several machines ([`hosts`]), the
//! real-cell checks and what the plant emulates ([`hardware`]), `--set key=value` ([`sets`]),
//! derived manifests — with overrides, or a recording's own ([`derived`]) — and the processes a
//! launch will start ([`plan`]). Above the graph description, below the launcher; it runs nothing
//! and opens no port.

pub mod addr;
pub mod derived;
pub mod hardware;
pub mod hosts;
pub mod laws;
pub mod manifest;
pub mod nodes;
pub mod plan;
pub mod reference;
pub mod sets;
pub mod tempdir;
mod validate;

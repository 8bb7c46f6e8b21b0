//! The graph, described once, below everything that runs in it: the built-in components and the
//! services between them ([`topology`]), the message types a manifest may name
//! ([`MESSAGE_TYPES`], [`with_message_type!`]) and the names the launcher and its children agree
//! on ([`names`]). It knows no manifest and no transport: the configuration, the wrapper kit, the
//! components and the launcher all read it, and it reads none of them.

pub mod names;
pub mod topology;
mod typed;

pub use topology::{Component, Edge, EDGES};

#[doc(hidden)]
pub use cabwipe_interfaces as __ifc;

/// The message types a user node's ports may carry (`outputs = { x = "RawWrench" }`), by the
/// name of their `cabwipe_interfaces` type.
pub const MESSAGE_TYPES: [&str; 9] = [
    "RawWrench",
    "JointState",
    "JointVelocityCommand",
    "ContactState",
    "ForceTwist",
    "MotionTwist",
    "TrackingStatus",
    "SimTruth",
    "ActuatorStatus",
];

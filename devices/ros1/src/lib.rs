//! A ROS 1 client for cabwipe's device backends (the Baxter arm, wrench topics), on the standard
//! library: blocking sockets on threads of its own, no async runtime, no TLS stack.
//!
//! Why not a crate: roslibrust's `ros1` (0.26) is async (tokio) only, brings hyper, reqwest,
//! ureq, rustls and OpenSSL for plain-HTTP XML-RPC to a master on the LAN, binds every
//! interface, and never sets `TCP_NODELAY` on a publisher's connections (roscpp and rospy do
//! when the subscriber asks, as Baxter's command subscriber does: without it Nagle's algorithm
//! holds a 100 Hz velocity command behind the previous one's ACK); rosrust is unmaintained
//! since 2021. What the protocol needs is small and written here from the ROS wiki's
//! specifications (cited in each module); the peers in the tests are Debian's rosmaster and
//! rospy.
//!
//! - [`spec`]: `.msg` text → fields, MD5 sum, full definition (genmsg's rules);
//! - [`wire`] and [`msgs`]: the serialization and the message types;
//! - [`xmlrpc`]: the master and slave APIs' transport;
//! - [`tcpros`]: connection headers and framing;
//! - [`Node`], [`Publisher`], [`Subscriber`];
//! - [`master`]: a small master for simulations without a ROS install.

pub mod master;
pub mod msgs;
mod node;
mod publisher;
pub mod spec;
mod subscriber;
pub mod tcpros;
pub mod wire;
pub mod xmlrpc;

pub use msgs::Message;
pub use node::{Node, NodeError};
pub use publisher::Publisher;
pub use subscriber::Subscriber;

/// The master a node should use: `given` (a manifest's `master_uri`) unless empty, else
/// `ROS_MASTER_URI`, as every ROS 1 client resolves it.
pub fn master_uri_or_env(given: &str) -> Option<String> {
    Some(given.to_string()).filter(|g| !g.is_empty()).or_else(|| std::env::var("ROS_MASTER_URI").ok())
}

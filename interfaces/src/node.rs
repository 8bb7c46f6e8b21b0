//! What the launcher tells a user node (`CABWIPE_NODE`, JSON), defined once: the launcher writes
//! it, the Rust SDK reads it (the Python SDK reads the same JSON).

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One port of a user node: its name, the graph's service and the message type.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct NodePort {
    pub name: String,
    pub service: String,
    #[serde(rename = "type")]
    pub ty: String,
}

/// What a user node is told (`CABWIPE_NODE`, JSON): its name, the control rate, its ports, its
/// parameters, and how each service it opens is opened in this graph (filled in at start).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct NodeSpec {
    pub name: String,
    pub rate_hz: f64,
    pub inputs: Vec<NodePort>,
    pub outputs: Vec<NodePort>,
    pub params: serde_json::Value,
    /// Service → its `cabwipe_runtime::ServiceQos` (ports, `component/stats`, `lockstep/skip`).
    #[serde(default)]
    pub qos: BTreeMap<String, serde_json::Value>,
}

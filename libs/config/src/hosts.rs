//! `[hosts]`: one graph over several machines (see ARCHITECTURE.md, "Across hosts").
//!
//! The manifest assigns every component (built-in stage or user node) to one host, and gives each
//! host the zenoh endpoints its gateway listens on. `cabwipe launch MANIFEST --host NAME` starts
//! that host's [`Share`]: its components, in their own iceoryx2 graph, and a gateway
//! (the gateway component, `cabwipe-gateway`) that exports what they publish and imports what the other hosts' components
//! publish — every service a remote component produces, so that each host's stages, monitor and
//! recorder see the whole graph. Which services cross, and in which direction, follows from the
//! assignment; the wiring itself is checked on the whole graph, as for a single host.

use crate::manifest::Manifest;
use crate::plan::Planned;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `[hosts.NAME]`.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, Serialize, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct HostParams {
    /// zenoh locators this host's gateway listens on (`tcp/192.168.1.10:7447`); the other hosts'
    /// gateways connect to them.
    pub endpoints: Vec<String>,
    /// The components that run on this host: built-in stages (`sim`, `sensor`, …) and user nodes.
    pub components: Vec<String>,
}

/// `[gateway]`: how the hosts' gateways carry the graph.
#[derive(Debug, Clone, Deserialize, schemars::JsonSchema, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct GatewayParams {
    /// The graph's name in the key expressions, `cabwipe/<graph>/<service>` (default: the
    /// manifest's `run.name`). Every host of one cell must use the same; two cells must not.
    pub graph: Option<String>,
    /// `"cabwipe"`: keys `cabwipe/<graph>/<service>`, the payload the message's CDR.
    /// `"rmw_zenoh"`: the same between the hosts, and one host (`ros2_host`) also serves the
    /// standard ROS 2 views (`/joint_states`, `/tf`, `/viz/wrench_s`, …) on rmw_zenoh's keys, with
    /// its liveliness tokens, for `ros2 topic echo` on a machine with rmw_zenoh.
    pub keys: String,
    /// The ROS 2 domain of the views (`ROS_DOMAIN_ID`).
    pub ros2_domain: u32,
    /// The host that serves the ROS 2 views (default: the one with the actuator bridge).
    pub ros2_host: Option<String>,
    /// More zenoh endpoints every gateway connects to: a zenoh router (rmw_zenoh's `rmw_zenohd`
    /// on the ROS 2 machine, `tcp/10.0.0.5:7447`), a recording laptop.
    pub connect: Vec<String>,
    /// An imported sample older than this on arrival (its origin stamp, in the receiving host's
    /// clock) is dropped, not handed to the local stages (ms).
    pub max_age_ms: f64,
    /// Samples held per imported service between the network and the local publisher; older
    /// ones are dropped when a burst arrives (a slow link never queues).
    pub queue: usize,
    /// How often each gateway measures the other hosts' clocks (s).
    pub clock_period_s: f64,
    /// How long a host's launch waits, its arm held by the watchdog, for another host that is
    /// away (not yet joined, or gone) before it ends the run with a fault (s).
    pub wait_for_peer_s: f64,
}

impl Default for GatewayParams {
    fn default() -> Self {
        GatewayParams {
            graph: None,
            keys: "cabwipe".into(),
            ros2_domain: 0,
            ros2_host: None,
            connect: Vec::new(),
            max_age_ms: 50.0,
            queue: 2,
            clock_period_s: 0.5,
            wait_for_peer_s: 60.0,
        }
    }
}

/// What one host runs and carries.
#[derive(Debug, Clone, PartialEq)]
pub struct Share {
    pub host: String,
    /// The key expression prefix, `cabwipe/<graph>`.
    pub prefix: String,
    /// Where this host's gateway listens, and the other hosts' endpoints (it connects to them).
    pub listen: Vec<String>,
    pub peers: BTreeMap<String, Vec<String>>,
    /// More endpoints to connect to (`[gateway] connect`).
    pub connect: Vec<String>,
    /// The components of this host (names as planned).
    pub components: Vec<String>,
    /// (service, message type) published here and sent to the other hosts.
    pub exports: Vec<(String, String)>,
    /// (service, message type, host that produces it) received from the other hosts and
    /// published here.
    pub imports: Vec<(String, String, String)>,
}

/// A host or graph name usable as one chunk of a key expression.
fn name_ok(s: &str) -> bool {
    !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// A zenoh locator as the gateway takes it: `tcp/ADDR:PORT` or `udp/ADDR:PORT`.
pub fn check_endpoint(e: &str) -> Result<(), String> {
    let (proto, addr) =
        e.split_once('/').ok_or_else(|| format!("`{e}`: expected PROTO/ADDR:PORT (tcp/10.0.0.2:7447)"))?;
    if !matches!(proto, "tcp" | "udp") {
        return Err(format!("`{e}`: the gateway speaks tcp and udp, not `{proto}`"));
    }
    let hostport = addr.split('#').next().unwrap_or(addr);
    let port = hostport.rsplit_once(':').map(|(_, p)| p);
    if port.and_then(|p| p.parse::<u16>().ok()).is_none() {
        return Err(format!("`{e}`: no port (expected {proto}/ADDR:PORT)"));
    }
    locator_well_formed(e).map_err(|why| format!("`{e}`: {why}"))
}

/// Zenoh's rule for an endpoint, `<protocol>/<address>[?<metadata>][#<config>]`, where metadata
/// and config are each a non-empty `;`-separated list of `key[=value]` with non-empty keys
/// (zenoh-protocol's `EndPoint::from_str`; the gateway checks its own parse agrees).
pub fn locator_well_formed(e: &str) -> Result<(), String> {
    const FORM: &str = "Endpoints must be of the form <protocol>/<address>[?<metadata>][#<config>]";
    const PARAMS: &str = "Endpoint metadata and config must contain at least one valid parameter with a non-empty key";
    let p = e.find('/').filter(|&i| i > 0 && i + 1 < e.len()).ok_or(FORM)?;
    let well_formed = |s: &str| {
        let mut items = s.split(';').filter(|x| !x.is_empty()).peekable();
        items.peek().is_some() && items.all(|x| !x.split('=').next().unwrap_or("").is_empty())
    };
    // The metadata and the config as written, or None where the separators are out of place.
    let n = e.len();
    let lists: Option<Vec<&str>> = match (e.find('?'), e.find('#')) {
        (None, None) => Some(vec![]),
        (Some(m), None) if m > p && m + 1 < n => Some(vec![&e[m + 1..]]),
        (None, Some(c)) if c > p && c + 1 < n => Some(vec![&e[c + 1..]]),
        (Some(m), Some(c)) if m > p && c > m + 1 && c + 1 < n => Some(vec![&e[m + 1..c], &e[c + 1..]]),
        _ => None,
    };
    match lists {
        None => Err(FORM.into()),
        Some(l) if l.iter().all(|x| well_formed(x)) => Ok(()),
        Some(_) => Err(PARAMS.into()),
    }
}

/// The manifest's `[hosts]` and `[gateway]`, checked against its components: every component on
/// exactly one host, known names, valid endpoints.
pub fn check(m: &Manifest, planned: &[Planned]) -> Result<(), crate::manifest::ManifestError> {
    let hosts = &m.raw.hosts;
    if hosts.is_empty() {
        return Ok(());
    }
    let g = &m.raw.gateway;
    if !matches!(g.keys.as_str(), "cabwipe" | "rmw_zenoh") {
        return Err(m.error("gateway", "keys", format!("`{}`: \"cabwipe\" or \"rmw_zenoh\"", g.keys)));
    }
    if let Some(h) = g.ros2_host.as_ref().filter(|h| !hosts.contains_key(*h)) {
        return Err(m.error("gateway", "ros2_host", format!("`{h}` is not one of the [hosts]")));
    }
    if g.ros2_domain > 232 {
        return Err(m.error("gateway", "ros2_domain", format!("{}: ROS 2 domains are 0–232", g.ros2_domain)));
    }
    for e in &g.connect {
        check_endpoint(e).map_err(|why| m.error("gateway", "connect", why))?;
    }
    let graph = graph_name(m);
    if !name_ok(&graph) {
        return Err(m.error(
            "gateway",
            "graph",
            format!("`{graph}`: a graph name is letters, digits, `_` and `-` (one key-expression chunk)"),
        ));
    }
    if !(g.max_age_ms > 0.0 && g.max_age_ms <= 60_000.0) {
        return Err(m.error("gateway", "max_age_ms", format!("{}: must be in (0, 60000] ms", g.max_age_ms)));
    }
    if !(1..=1024).contains(&g.queue) {
        return Err(m.error("gateway", "queue", format!("{}: must be 1–1024 samples", g.queue)));
    }
    if !(g.clock_period_s >= 0.05 && g.clock_period_s <= 60.0) {
        return Err(m.error("gateway", "clock_period_s", format!("{}: must be 0.05–60 s", g.clock_period_s)));
    }
    if !(g.wait_for_peer_s >= 0.1 && g.wait_for_peer_s <= 86_400.0) {
        return Err(m.error("gateway", "wait_for_peer_s", format!("{}: must be 0.1–86400 s", g.wait_for_peer_s)));
    }
    let mut placed: BTreeMap<&str, &str> = BTreeMap::new();
    for (host, h) in hosts {
        let section = format!("hosts.{host}");
        if !name_ok(host) {
            return Err(m.error(&section, "", format!("`{host}`: a host name is letters, digits, `_` and `-`")));
        }
        if h.endpoints.is_empty() {
            return Err(m.error(&section, "endpoints", "is empty: the other hosts connect to them".into()));
        }
        for e in &h.endpoints {
            check_endpoint(e).map_err(|why| m.error(&section, "endpoints", why))?;
        }
        for c in &h.components {
            if !planned.iter().any(|p| p.name() == c) {
                let known: Vec<&str> = planned.iter().map(|p| p.name()).collect();
                return Err(m.error(
                    &section,
                    "components",
                    format!("`{c}` is not a component of this graph (components: {})", known.join(", ")),
                ));
            }
            if let Some(other) = placed.insert(c, host) {
                return Err(m.error(&section, "components", format!("`{c}` is on host `{other}` too")));
            }
        }
    }
    if let Some(p) = planned.iter().find(|p| !placed.contains_key(p.name())) {
        let names: Vec<&str> = hosts.keys().map(|s| s.as_str()).collect();
        return Err(m.error(
            "hosts",
            "",
            format!("`{}` is on no host (hosts: {}): every component runs somewhere", p.name(), names.join(", ")),
        ));
    }
    Ok(())
}

/// The host that serves the ROS 2 views: `[gateway] ros2_host`, else the actuator bridge's.
pub fn ros2_host(m: &Manifest) -> Option<String> {
    m.raw.gateway.ros2_host.clone().or_else(|| {
        m.raw.hosts.iter().find(|(_, h)| h.components.iter().any(|c| c == "actuator_bridge")).map(|(n, _)| n.clone())
    })
}

/// The graph's name in the key expressions.
pub fn graph_name(m: &Manifest) -> String {
    m.raw.gateway.graph.clone().unwrap_or_else(|| m.raw.run.name.clone())
}

/// The key of `service` under `prefix` (`cabwipe/cell/wrench/raw`).
pub fn key_of(prefix: &str, service: &str) -> String {
    format!("{prefix}/{service}")
}

/// Host `host`'s share of the checked graph `planned` (see [`check`]).
pub fn share(m: &Manifest, planned: &[Planned], host: &str) -> anyhow::Result<Share> {
    let hosts = &m.raw.hosts;
    if hosts.is_empty() {
        anyhow::bail!("--host {host}: {} has no [hosts] table", m.path.display());
    }
    let Some(me) = hosts.get(host) else {
        let names: Vec<&str> = hosts.keys().map(|s| s.as_str()).collect();
        anyhow::bail!("--host {host}: no such host in {} (hosts: {})", m.path.display(), names.join(", "));
    };
    let host_of = |name: &str| hosts.iter().find(|(_, h)| h.components.iter().any(|c| c == name)).map(|(n, _)| n);
    let mut exports = Vec::new();
    let mut imports = Vec::new();
    for p in planned {
        let (_, outs) = crate::nodes::ports(m, p);
        let at = host_of(p.name()).expect("checked: every component is on a host");
        for (service, ty) in outs {
            if at == host {
                exports.push((service, ty));
            } else {
                imports.push((service, ty, at.clone()));
            }
        }
    }
    Ok(Share {
        host: host.to_string(),
        prefix: format!("cabwipe/{}", graph_name(m)),
        listen: me.endpoints.clone(),
        peers: hosts.iter().filter(|(n, _)| *n != host).map(|(n, h)| (n.clone(), h.endpoints.clone())).collect(),
        connect: m.raw.gateway.connect.clone(),
        components: me.components.clone(),
        exports,
        imports,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked_by_name() {
        assert!(check_endpoint("tcp/127.0.0.1:7447").is_ok());
        assert!(check_endpoint("udp/[::1]:7447").is_ok());
        assert!(check_endpoint("quic/127.0.0.1:7447").unwrap_err().contains("not `quic`"));
        assert!(check_endpoint("127.0.0.1:7447").unwrap_err().contains("PROTO/ADDR:PORT"));
        assert!(check_endpoint("tcp/127.0.0.1").unwrap_err().contains("no port"));
    }

    #[test]
    fn names_are_one_key_chunk() {
        assert!(name_ok("arm-1_b"));
        assert!(!name_ok("a/b") && !name_ok("") && !name_ok("a*") && !name_ok("@x"));
    }
}

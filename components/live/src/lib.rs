//! The live view (`cabwipe launch --live [ADDR:PORT]`, or `cabwipe live --graph G` attached to a
//! running launch): a Foxglove WebSocket server (the `foxglove` crate's, subprotocol
//! `foxglove.sdk.v1` / `foxglove.sdk.v1.1`) fed by the same taps as the recorder
//! ([`crate::taps`]), so the layouts that work on a recording work live: the `cabwipe_msgs`
//! channels, `/tf`, `/joint_states`, `/viz/wrench_*`, `/viz/twist_*`, `/robot_description`,
//! all `cdr` with `ros2msg` schemas. It polls the graph (no wake-ups on the control path); the
//! server keeps a bounded queue per client and drops its oldest messages for a client that
//! falls behind, so a slow or stalled client never slows the loop. The manifest's values are
//! Foxglove parameters; setting one swaps its component ([`params`]).

pub mod params;

use anyhow::Result;
use cabwipe_node::taps::TapsConfig;
use cabwipe_recording::cdr::CdrWriter;
use cabwipe_recording::{ChannelId, RecordingError, Sink};
use cabwipe_runtime::{Graph, GraphNode};
use foxglove::websocket::Capability;
use foxglove::{ChannelBuilder, Context as FoxgloveContext, PartialMetadata, RawChannel, Schema, WebSocketServer};
use std::sync::Arc;
use std::time::Duration;

pub use cabwipe_config::addr::{is_loopback, parse_addr, DEFAULT_ADDR};

/// How often the taps are polled: far within the subscribers' 1 s of buffer at 1 kHz, and
/// faster than a screen refreshes.
const POLL: Duration = Duration::from_millis(5);

/// The live view's channels: one raw Foxglove channel per tap and view.
pub struct LiveSink {
    ctx: Arc<FoxgloveContext>,
    channels: Vec<Arc<RawChannel>>,
    cdr: CdrWriter,
}

impl Sink for LiveSink {
    fn add(&mut self, topic: &str, schema_name: &str, schema: String) -> Result<ChannelId, RecordingError> {
        let ch = ChannelBuilder::new(topic)
            .message_encoding("cdr")
            .schema(Schema::new(schema_name, "ros2msg", schema.into_bytes()))
            .context(&self.ctx)
            .build_raw()
            .map_err(|e| RecordingError::Channel {
                path: "live view".into(),
                topic: topic.to_string(),
                reason: e.to_string(),
            })?;
        self.channels.push(ch);
        Ok(ChannelId((self.channels.len() - 1) as u16))
    }

    fn put(&mut self, ch: ChannelId, log_time: u64, _publish_time: u64, data: &[u8]) -> Result<(), RecordingError> {
        if let Some(c) = self.channels.get(ch.0 as usize) {
            // Encoded and queued only for clients subscribed to the channel.
            c.log_with_meta(data, PartialMetadata { log_time: Some(log_time) });
        }
        Ok(())
    }

    fn cdr(&mut self) -> &mut CdrWriter {
        &mut self.cdr
    }
}

/// What the live view needs of the configuration: the run's name, the manifest as written (its
/// values are the parameters), the user nodes' names and parameters, and the taps.
pub struct LiveConfig {
    pub run_name: String,
    pub params: params::Source,
    pub taps: TapsConfig,
}

/// Serves the graph live on `addr` until SIGTERM / SIGINT. `node` is this process's node in
/// the graph.
pub fn run(m: LiveConfig, graph: &Graph, node: &GraphNode, addr: &str) -> Result<()> {
    let (host, port) = parse_addr(addr)?;
    if !is_loopback(&host) {
        eprintln!(
            "warning: the live view listens on {host}:{port}: anyone who reaches it sees the run and can change \
             its gains (there is no authentication)"
        );
    }
    let ctx = FoxgloveContext::new();
    let LiveConfig { run_name, params, taps } = m;
    let name = format!("cabwipe {run_name}");
    let params = params::Params::new(params, graph.prefix());
    let server = WebSocketServer::new()
        .name(name)
        .bind(host.clone(), port)
        .context(&ctx)
        .capabilities([Capability::Parameters])
        .parameter_handler(Arc::new(params::Handler(params.clone())))
        .start_blocking()
        .map_err(|e| anyhow::anyhow!("live view: cannot listen on {host}:{port}: {e}"))?;
    // The port actually bound (with port 0), for whoever started us.
    eprintln!("live view: ws://{host}:{} (Foxglove: Open connection → Foxglove WebSocket)", server.port());
    if let Ok(mut h) = params.server.lock() {
        *h = Some(server);
    }
    let mut sink = LiveSink { ctx: ctx.clone(), channels: Vec::new(), cdr: CdrWriter::new() };
    let mut taps = cabwipe_node::taps::Taps::open(taps, graph, node, &mut sink)?;
    let result = cabwipe_node::taps::serve_live(graph, &mut taps, &mut sink, POLL);
    if let Some(h) = params.server.lock().ok().and_then(|mut h| h.take()) {
        h.stop().wait_blocking();
    }
    match result? {
        Some(e) => Err(e.context("live view")),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn addresses_are_parsed_or_refused_by_name() {
        assert_eq!(parse_addr("127.0.0.1:8765").unwrap(), ("127.0.0.1".into(), 8765));
        assert_eq!(parse_addr("[::1]:0").unwrap(), ("::1".into(), 0));
        for bad in ["8765", "127.0.0.1:", "127.0.0.1:99999", ":8765", "robot.local:8765"] {
            let e = parse_addr(bad).unwrap_err().to_string();
            assert!(e.contains(bad), "{bad}: {e}");
        }
        assert!(is_loopback("127.0.0.1") && is_loopback("::1") && is_loopback("localhost"));
        assert!(!is_loopback("0.0.0.0") && !is_loopback("192.168.1.5"));
    }

    /// Every message path of the shipped layout names a channel the live view (and a recording)
    /// has, and a field of its schema: a renamed topic or field breaks this, not the user's view.
    #[test]
    fn the_shipped_foxglove_layout_names_existing_channels_and_fields() {
        use cabwipe_recording::{schema_of, topic_of, views};
        let text =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/foxglove/cabwipe.json")).unwrap();
        let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
        let mut schemas: std::collections::BTreeMap<String, String> = cabwipe_node::taps::TAPPED
            .iter()
            .map(|(service, ty)| {
                let schema = cabwipe_graph::with_message_type!(*ty, T => schema_of::<T>(), else panic!("{ty}"));
                (topic_of(service), schema)
            })
            .collect();
        for (topic, v) in [
            ("/viz/wrench_s", &views::WRENCH_STAMPED),
            ("/viz/wrench_f", &views::WRENCH_STAMPED),
            ("/joint_states", &views::JOINT_STATE),
            ("/robot_description", &views::STRING),
            ("/viz/coverage/passes", &views::OCCUPANCY_GRID),
            ("/viz/coverage/force", &views::OCCUPANCY_GRID),
        ] {
            schemas.insert(topic.into(), v.schema());
        }
        let mut paths = Vec::new();
        fn walk(v: &serde_json::Value, out: &mut Vec<String>) {
            match v {
                serde_json::Value::Object(m) => {
                    for (k, x) in m {
                        match (k.as_str(), x) {
                            ("value" | "topic", serde_json::Value::String(s)) if s.starts_with('/') => {
                                out.push(s.clone())
                            }
                            // A 3D panel's topics are its keys.
                            ("topics", serde_json::Value::Object(t)) => {
                                out.extend(t.keys().filter(|k| k.starts_with('/')).cloned())
                            }
                            _ => walk(x, out),
                        }
                    }
                }
                serde_json::Value::Array(a) => a.iter().for_each(|x| walk(x, out)),
                _ => {}
            }
        }
        walk(&layout["configById"], &mut paths);
        assert!(paths.len() >= 6, "{paths:?}");
        for p in paths {
            let (topic, field) = p.split_once('.').unwrap_or((&p, ""));
            let schema = schemas.get(topic).unwrap_or_else(|| panic!("{p}: no channel {topic}"));
            let first = field.split(['.', '[']).next().unwrap();
            if !first.is_empty() {
                let declared = schema
                    .lines()
                    .take_while(|l| !l.starts_with("==="))
                    .any(|l| l.split('#').next().unwrap().split_whitespace().nth(1) == Some(first));
                assert!(declared, "{p}: {topic} has no field {first}:\n{schema}");
            }
        }
    }
}

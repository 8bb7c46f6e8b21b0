//! The one component crate that touches iceoryx2.
//!
//! - [`Graph`]: an isolated graph. Every launched graph has its own iceoryx2 file prefix, so two
//!   graphs (or parallel tests) on one machine never see each other's services or nodes.
//! - [`Output`] / [`Input`]: a typed publish–subscribe service paired with an event service
//!   (`<name>/event`). `send` publishes and then notifies, so a subscriber's process sleeps in a
//!   [`WaitSet`] until data is there — no polling, no sleeps in the data path. Or, with
//!   [`Inbox`] / [`Doorbell`], it sleeps on one futex word that its producers ring.
//! - Dead-node clean-up after a crashed process, and the process-wide signal handling
//!   (SIGINT/SIGTERM end the wait loops; the caller then releases its ports and exits).
//!
//! Every service is opened with the same quality-of-service settings ([`QOS`]), so that any
//! process can be the first to create it.

use cabwipe_interfaces::Header;
use iceoryx2::prelude::*;
use std::fmt::Debug;
use std::time::Duration;

/// The message trait the graph's types derive (re-exported: only this crate links iceoryx2).
pub use iceoryx2::prelude::ZeroCopySend;
pub use iceoryx2::prelude::{CallbackProgression, WaitSet, WaitSetAttachmentId, WaitSetBuilder, WaitSetGuard};
pub use serve::{attach, serve, Wake, Wakeup};

mod serve;

/// A process's node in a graph.
pub type GraphNode = Node<Svc>;
pub use iceoryx2::waitset::WaitSetRunResult;

pub mod account;
pub mod allocations;
mod bell;
mod bytes;
mod control;
mod fd;
mod files;
mod inbox;
mod ports;
pub mod wake;
pub use bell::Bell;
pub use bytes::{frame, frame_seq, BytesInput, BytesOutput};
pub use control::{answer, control_call, ControlRequest, ControlServer};
pub use fd::{DatagramSocket, FdWake, PeriodicTimer};
pub use inbox::{Doorbell, Inbox, MAX_INPUTS};
pub use ports::{listeners, Input, Output};

/// The iceoryx2 service flavour used everywhere: inter-process.
pub type Svc = ipc::Service;

/// Environment variable through which a launcher tells its components their graph's prefix.
pub const GRAPH_ENV: &str = "CABWIPE_GRAPH";

/// Environment variable that marks a graph as lossless (`launch --lockstep`): set to `1`, every
/// service of the graph is opened without safe overflow and publishers wait for a full
/// subscriber buffer to drain instead of overwriting its oldest sample, so that an observer
/// (the recorder, the launcher's monitor) never loses a message and a lockstep run depends on
/// its data only. All processes of one graph must agree, which they do by inheriting it.
pub const LOSSLESS_ENV: &str = "CABWIPE_LOSSLESS";

/// Environment variable with the number of passive readers (`launch --observers N`) every
/// service of the graph must admit beyond [`QOS`]'s subscribers. All processes of one graph must
/// agree (a service's capacity is fixed by whoever creates it), which they do by inheriting it.
pub const EXTRA_READERS_ENV: &str = "CABWIPE_EXTRA_READERS";

/// Quality of service shared by every service of a graph.
pub struct Qos {
    /// Publishers per service: two while a component is being swapped, plus margin.
    pub max_publishers: usize,
    /// Subscribers per service: the consumer, the launcher's monitor, a recorder, spares.
    pub max_subscribers: usize,
    /// Samples a subscriber holds before the oldest is overwritten: 1 s at 1 kHz, room for the
    /// recorder or the monitor being descheduled for a while (or for a lockstep run going several
    /// times faster than real time on a loaded machine). Shared pages are only touched as used.
    pub buffer: usize,
    pub max_nodes: usize,
}

pub const QOS: Qos = Qos { max_publishers: 4, max_subscribers: 8, buffer: 1024, max_nodes: 24 };

/// How one service of a graph is opened: what a process in another language (the Python SDK)
/// must ask for to open the same service (a service's capacities are fixed by whoever creates
/// it, and must match).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ServiceQos {
    pub max_publishers: usize,
    pub max_subscribers: usize,
    pub max_nodes: usize,
    /// Subscriber buffer (samples).
    pub buffer: usize,
    /// No safe overflow, publishers wait for a full buffer (`launch --lockstep`).
    pub lossless: bool,
    /// Of the service's wake-up event (`<service>/event`).
    pub max_notifiers: usize,
    pub max_listeners: usize,
}

/// Runtime errors, each naming the service or node concerned.
#[derive(Debug, thiserror::Error)]
pub enum RuntimeError {
    #[error("futex inbox `{what}`")]
    Inbox {
        what: String,
        #[source]
        source: std::io::Error,
    },
    #[error("the futex inbox of `{0}` cannot be mixed with other wake-ups in one wait loop")]
    InboxInWaitSet(String),
    #[error("`{consumer}` has more inputs than an inbox tells apart ({max})")]
    TooManyInputs { consumer: String, max: usize },
    #[error("graph prefix `{0}` is invalid (letters, digits and `_` only, at most 32)")]
    BadPrefix(String),
    #[error("cannot create iceoryx2 node `{name}`")]
    Node {
        name: String,
        #[source]
        source: Source,
    },
    #[error("cannot open service `{service}`{hint}")]
    Service {
        service: String,
        hint: &'static str,
        #[source]
        source: Source,
    },
    #[error("service `{service}`: cannot {what}")]
    Io {
        service: String,
        what: &'static str,
        #[source]
        source: Source,
    },
    #[error("wait set: cannot {what}")]
    WaitSet {
        what: &'static str,
        #[source]
        source: Source,
    },
    #[error("environment variable {GRAPH_ENV} is not set: components are started by `cabwipe launch`")]
    NoGraph,
}

/// The error underneath a [`RuntimeError`] (iceoryx2's, or the OS's), kept as its source.
pub type Source = Box<dyn std::error::Error + Send + Sync + 'static>;

/// A message as an error source (where the cause is ours, not a library's).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct Cause(pub String);

impl RuntimeError {
    /// A wait-set operation that failed.
    pub fn wait_set(what: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> RuntimeError {
        RuntimeError::WaitSet { what, source: Box::new(e) }
    }

    fn io(service: &str, what: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> RuntimeError {
        RuntimeError::Io { service: service.to_string(), what, source: Box::new(e) }
    }

    fn service(service: &str, hint: &'static str, e: impl std::error::Error + Send + Sync + 'static) -> RuntimeError {
        RuntimeError::Service { service: service.to_string(), hint, source: Box::new(e) }
    }
}

/// An isolated graph: an iceoryx2 configuration whose file prefix is the graph's own.
#[derive(Debug, Clone)]
pub struct Graph {
    config: Config,
    prefix: String,
    lossless: bool,
    /// Subscribers every service admits beyond [`QOS`]'s (see [`EXTRA_READERS_ENV`]).
    extra_readers: usize,
}

impl Graph {
    /// A graph with the given prefix (shared by the launcher and its components).
    pub fn new(prefix: &str) -> Result<Graph, RuntimeError> {
        let ok =
            !prefix.is_empty() && prefix.len() <= 32 && prefix.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
        if !ok {
            return Err(RuntimeError::BadPrefix(prefix.to_string()));
        }
        let mut config = Config::default();
        config.global.prefix =
            FileName::new(prefix.as_bytes()).map_err(|_| RuntimeError::BadPrefix(prefix.to_string()))?;
        // A restarted component opens services whose previous owner was killed: clean up the
        // dead node's resources on open rather than failing.
        config.global.service.cleanup_dead_nodes_on_open = true;
        config.global.node.cleanup_dead_nodes_on_creation = true;
        Ok(Graph { config, prefix: prefix.to_string(), lossless: false, extra_readers: 0 })
    }

    /// The same graph, lossless or not (see [`LOSSLESS_ENV`]). Every process of a graph must
    /// open it the same way.
    pub fn with_lossless(mut self, lossless: bool) -> Graph {
        self.lossless = lossless;
        self
    }

    pub fn lossless(&self) -> bool {
        self.lossless
    }

    /// The same graph, with `n` more subscribers on every service (see [`EXTRA_READERS_ENV`]).
    pub fn with_extra_readers(mut self, n: usize) -> Graph {
        self.extra_readers = n;
        self
    }

    pub fn extra_readers(&self) -> usize {
        self.extra_readers
    }

    /// How `service` is opened in this graph (`ports.rs` opens every service with this).
    pub fn service_qos(&self, service: &str) -> ServiceQos {
        let max_publishers = ports::max_publishers(service);
        ServiceQos {
            max_publishers,
            max_subscribers: self.max_subscribers(),
            max_nodes: self.max_nodes(),
            buffer: QOS.buffer,
            lossless: self.lossless,
            max_notifiers: max_publishers * 2,
            max_listeners: self.max_subscribers(),
        }
    }

    fn max_subscribers(&self) -> usize {
        QOS.max_subscribers + self.extra_readers
    }

    fn max_nodes(&self) -> usize {
        QOS.max_nodes + self.extra_readers
    }

    /// A fresh graph with a prefix no other graph on this machine uses.
    pub fn unique() -> Graph {
        let nanos =
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_nanos()).unwrap_or(0);
        let prefix = format!("cw{}x{:x}_", std::process::id(), nanos & 0xffff_ffff);
        // The prefix is built from digits and hex only: always valid.
        Graph::new(&prefix).unwrap_or_else(|_| unreachable!("generated prefix is valid"))
    }

    /// The graph named by [`GRAPH_ENV`].
    pub fn from_env() -> Result<Graph, RuntimeError> {
        let p = std::env::var(GRAPH_ENV).map_err(|_| RuntimeError::NoGraph)?;
        let lossless = std::env::var(LOSSLESS_ENV).is_ok_and(|v| v == "1");
        let readers = std::env::var(EXTRA_READERS_ENV).ok().and_then(|v| v.parse().ok()).unwrap_or(0);
        Ok(Graph::new(&p)?.with_lossless(lossless).with_extra_readers(readers))
    }

    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// A node of this graph. SIGINT and SIGTERM are turned into a clean end of the wait loops.
    pub fn node(&self, name: &str) -> Result<Node<Svc>, RuntimeError> {
        let node_name =
            NodeName::new(name).map_err(|e| RuntimeError::Node { name: name.to_string(), source: Box::new(e) })?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&self.config)
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Svc>()
            .map_err(|e| RuntimeError::Node { name: name.to_string(), source: Box::new(e) })?;
        self.restrict_files();
        Ok(node)
    }

    /// Makes every file of this graph owner-only. iceoryx2 creates all of them owner-only except
    /// its node-management segment (`<prefix>…global_mgmt` in /dev/shm, always 0666, so that
    /// other users could join a domain); a graph is one user's, and a foreign writer there could
    /// break every later node creation. Called after each node creation: the segment is created
    /// with the graph's first node.
    pub fn restrict_files(&self) {
        use std::os::unix::fs::PermissionsExt;
        for f in self.files() {
            if let Ok(meta) = std::fs::symlink_metadata(&f) {
                if meta.is_file() && meta.permissions().mode() & 0o077 != 0 {
                    let _ = std::fs::set_permissions(&f, std::fs::Permissions::from_mode(0o600));
                }
            }
        }
    }

    /// Every file of this graph that exists now: its shared-memory segments in /dev/shm and its
    /// entries (event sockets, service and node records) under iceoryx2's root path.
    pub fn files(&self) -> Vec<std::path::PathBuf> {
        let mut out = Vec::new();
        let root = std::path::PathBuf::from(self.config.global.root_path().as_string().to_string());
        for dir in [std::path::PathBuf::from("/dev/shm"), root] {
            files::walk(&dir, &self.prefix, &mut out);
        }
        out
    }

    /// Removes the resources of nodes whose process died; returns how many were cleaned up.
    pub fn cleanup_dead_nodes(&self) -> usize {
        let mut dead = Vec::new();
        let _ = Node::<Svc>::list(&self.config, |state| {
            if let NodeState::Dead(view) = state {
                dead.push(view);
            }
            CallbackProgression::Continue
        });
        dead.into_iter().filter(|v| v.clone().try_remove_stale_resources().is_ok()).count()
    }

    /// Names of the nodes of this graph whose processes are alive.
    pub fn alive_nodes(&self) -> Vec<String> {
        use iceoryx2::node::NodeView;
        let mut names = Vec::new();
        let _ = Node::<Svc>::list(&self.config, |state| {
            if let NodeState::Alive(view) = &state {
                if let Some(d) = view.details() {
                    names.push(d.name().as_str().to_string());
                }
            }
            CallbackProgression::Continue
        });
        names
    }

    /// Removes the graph's last shared file (its node-management segment) once no node of the
    /// graph is left; returns false, removing nothing, while some node is still alive. Call it
    /// after dropping this process's own nodes.
    pub fn release(&self) -> bool {
        self.cleanup_dead_nodes();
        if !self.alive_nodes().is_empty() {
            return false;
        }
        // The inbox words of processes that were killed (a live one removes its own).
        for f in inbox::leftovers(self) {
            let _ = std::fs::remove_file(f);
        }
        // SAFETY: iceoryx2 requires that no other process uses this domain; the prefix is unique
        // to this graph and no node of it is alive.
        unsafe { iceoryx2::testing::remove_global_mgmt_segment::<Svc>(&self.config) }.is_ok()
    }

    /// A wait set that ends on SIGINT/SIGTERM.
    pub fn waitset(&self) -> Result<WaitSet<Svc>, RuntimeError> {
        WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<Svc>()
            .map_err(|e| RuntimeError::wait_set("be created", e))
    }
}

/// Runs a wait set until SIGINT/SIGTERM, or until the callback stops it, or an error. Other
/// signals only interrupt the wait and the loop carries on: SIGCONT after a SIGSTOP (or Ctrl-Z
/// and `fg`) must not end a component, and the process continues where it was.
pub fn run_waitset(
    ws: &WaitSet<Svc>,
    mut f: impl FnMut(WaitSetAttachmentId<Svc>) -> CallbackProgression,
) -> Result<WaitSetRunResult, RuntimeError> {
    loop {
        match ws.wait_and_process(&mut f) {
            Ok(WaitSetRunResult::Interrupt) => continue,
            Ok(r) => return Ok(r),
            Err(e) => return Err(RuntimeError::wait_set("wait", e)),
        }
    }
}

/// Releases a graph's last shared files when dropped (see [`Graph::release`]): declared before a
/// process's nodes and ports, it runs after they are dropped on every way out of the scope, an
/// early error or a panic included, so no file of the graph is left behind.
pub struct ReleaseOnDrop(pub Graph);

impl Drop for ReleaseOnDrop {
    fn drop(&mut self) {
        self.0.release();
    }
}

/// A wait-set callback's verdict on one fallible step: go on, or stop with the error kept in
/// `failure` for the caller to return once the wait loop has ended.
pub fn keep_going<E>(step: Result<(), E>, failure: &mut Option<E>) -> CallbackProgression {
    match step {
        Ok(()) => CallbackProgression::Continue,
        Err(e) => {
            *failure = Some(e);
            CallbackProgression::Stop
        }
    }
}

/// CLOCK_MONOTONIC in nanoseconds (the clock of [`Header::origin_wall_ns`]); unlike std's
/// opaque `Instant`, its values are comparable across processes.
pub fn monotonic_ns() -> u64 {
    let mut t = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes into the timespec we own; CLOCK_MONOTONIC always exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut t) };
    t.tv_sec as u64 * 1_000_000_000 + t.tv_nsec as u64
}

/// Latency (ns) from a message's sensor sample to now.
pub fn latency_ns(h: &Header) -> u64 {
    if h.origin_wall_ns == 0 {
        return 0;
    }
    monotonic_ns().saturating_sub(h.origin_wall_ns)
}

/// A deadline for "this input should have arrived by now", from a rate and a number of periods.
pub fn periods(rate_hz: f64, n: f64) -> Duration {
    Duration::from_secs_f64((n / rate_hz).max(1e-4))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_interfaces::RawWrench;

    #[test]
    fn prefixes_are_validated_and_unique() {
        assert!(Graph::new("cw_ok_1").is_ok());
        assert!(Graph::new("bad/prefix").is_err());
        assert!(Graph::new("").is_err());
        assert_ne!(Graph::unique().prefix(), Graph::unique().prefix());
    }

    #[test]
    fn send_wakes_and_delivers_in_order_within_one_graph_only() {
        let g = Graph::unique();
        let other = Graph::unique();
        let node = g.node("t").unwrap();
        let onode = other.node("t").unwrap();
        let out = Output::<RawWrench>::open(&node, &g, "wrench/raw").unwrap();
        let inp = Input::<RawWrench>::open(&node, &g, "wrench/raw").unwrap();
        let oinp = Input::<RawWrench>::open(&onode, &other, "wrench/raw").unwrap();
        for k in 0..3 {
            let mut w = RawWrench::default();
            w.header.seq = k;
            out.send(w).unwrap();
        }
        let mut got = Vec::new();
        assert_eq!(inp.drain(|w| got.push(w.header.seq)).unwrap(), 3);
        assert_eq!(got, vec![0, 1, 2]);
        assert_eq!(oinp.drain(|_| {}).unwrap(), 0, "another graph's service of the same name is separate");
        assert!(!g.release(), "a node is alive");
        drop((out, inp, oinp, node, onode));
        assert!(g.release() && other.release());
        let leftovers = std::fs::read_dir("/dev/shm")
            .map(|d| d.flatten().filter(|e| e.file_name().to_string_lossy().starts_with(g.prefix())).count())
            .unwrap_or(0);
        assert_eq!(leftovers, 0, "no shared-memory file of the graph is left");
    }

    /// A lossless graph's publisher waits for a subscriber that is behind instead of overwriting
    /// its oldest samples: three buffers' worth sent to a polled subscriber that drains late all
    /// arrive, in order. The same in a normal graph loses all but the newest buffer.
    #[test]
    fn a_lossless_graph_loses_nothing_to_a_slow_subscriber() {
        let n = 3 * QOS.buffer as u64;
        for lossless in [true, false] {
            let g = Graph::unique().with_lossless(lossless);
            let node = g.node("t").unwrap();
            let inp = Input::<RawWrench>::open_polled(&node, &g, "wrench/raw").unwrap();
            let (prefix, done) =
                (g.prefix().to_string(), std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)));
            let d2 = done.clone();
            let (opened_tx, opened_rx) = std::sync::mpsc::channel();
            let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
            let publisher = std::thread::spawn(move || {
                let g = Graph::new(&prefix).unwrap().with_lossless(lossless);
                let node = g.node("p").unwrap();
                let out = Output::<RawWrench>::open(&node, &g, "wrench/raw").unwrap();
                opened_tx.send(()).unwrap();
                go_rx.recv().unwrap();
                for k in 0..n {
                    let mut w = RawWrench::default();
                    w.header.seq = k;
                    out.send(w).unwrap();
                }
                d2.store(true, std::sync::atomic::Ordering::SeqCst);
            });
            // Connect to the publisher (as the recorder's first poll does), then let it run.
            opened_rx.recv().unwrap();
            inp.drain(|_| {}).unwrap();
            go_tx.send(()).unwrap();
            // Late: the publisher has filled the buffer (and, lossless, is waiting) by now.
            std::thread::sleep(Duration::from_millis(300));
            let mut got = Vec::new();
            loop {
                let finished = done.load(std::sync::atomic::Ordering::SeqCst);
                inp.drain(|w| got.push(w.header.seq)).unwrap();
                if finished {
                    break;
                }
                std::thread::sleep(Duration::from_millis(1));
            }
            publisher.join().unwrap();
            if lossless {
                assert!(got == (0..n).collect::<Vec<_>>(), "every sample in order; got {} of {n}", got.len());
            } else {
                assert!(got.len() < n as usize && got.last() == Some(&(n - 1)), "{} of {n}", got.len());
            }
        }
    }

    /// Every file of a graph is its owner's only — the node-management segment too, which
    /// iceoryx2 itself creates for everyone.
    #[test]
    fn every_file_of_a_graph_is_owner_only() {
        use std::os::unix::fs::PermissionsExt;
        let g = Graph::unique();
        let node = g.node("t").unwrap();
        let _out = Output::<RawWrench>::open(&node, &g, "wrench/raw").unwrap();
        let _inp = Input::<RawWrench>::open(&node, &g, "wrench/raw").unwrap();
        let files = g.files();
        assert!(files.iter().any(|f| f.to_string_lossy().ends_with("global_mgmt")), "{files:?}");
        assert!(files.len() >= 4, "{files:?}");
        for f in &files {
            let mode = std::fs::metadata(f).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "{} has mode {:o}", f.display(), mode & 0o777);
        }
    }

    #[test]
    fn periodic_timer_wakes_a_waitset_on_schedule() {
        let g = Graph::unique();
        let t0 = monotonic_ns();
        let timer = PeriodicTimer::new(t0 + 2_000_000, Duration::from_micros(500)).unwrap();
        let ws = g.waitset().unwrap();
        let guard = ws.attach_notification(&timer).unwrap();
        let mut total = 0;
        while total < 10 {
            ws.wait_and_process_once(|id| {
                if id.has_event_from(&guard) {
                    total += timer.expirations();
                }
                CallbackProgression::Continue
            })
            .unwrap();
        }
        // Ten expirations of a 0.5 ms timer starting at +2 ms: at least 6.5 ms have passed.
        assert!(monotonic_ns() - t0 >= 6_500_000);
    }

    #[test]
    fn monotonic_clock_advances() {
        let a = monotonic_ns();
        std::thread::sleep(Duration::from_millis(2));
        let b = monotonic_ns();
        assert!(b > a && b - a >= 1_000_000);
    }
}

//! The gateway: one host's iceoryx2 graph joined to the other hosts' over zenoh (`[hosts]`,
//! `cabwipe_config::hosts`). It runs as a component of the host's launch (`cabwipe component gateway`):
//!
//! - **exports** every service this host's components publish: woken by the service's listener
//!   like a stage, it puts the message's CDR (the recording's bytes, lineage header included) on
//!   `cabwipe/<graph>/<service>` — express, never blocking (congestion drops the sample);
//! - **imports** every service a remote component publishes: zenoh's callback keeps the newest
//!   `[gateway] queue` samples per service (a burst drops the oldest) and rings an eventfd the
//!   gateway's wait set sleeps on; each sample is decoded, its origin stamp moved into this host's
//!   clock, dropped if older than `max_age_ms` (or if that clock offset is not known yet), and
//!   published on the local graph. A remote host that goes away thus feeds the local stages
//!   nothing — the actuator bridge's watchdog stops the arm — and never stale data;
//! - **clocks**: every `clock_period_s` it asks each remote gateway for its clock (a zenoh query
//!   on `cabwipe/<graph>/@clock/<host>`) and keeps the least-delayed recent estimate
//!   ([`clock::ClockSync`]): latencies across hosts are measured in one clock, within half the
//!   round trip;
//! - **presence**: a liveliness token `cabwipe/<graph>/@host/<host>`; the others' tokens say when
//!   a host joins or leaves (printed, counted). zenoh re-dials the configured endpoints, so a host
//!   that comes back is joined again without a restart.

pub mod clock;
pub mod ros2;
pub mod views;

use anyhow::{Context, Result};
use cabwipe_config::hosts::{GatewayParams, Share};
use cabwipe_interfaces::HasHeader;
use cabwipe_node::kit::Ctx;
use cabwipe_node::taps::TapsConfig;
use cabwipe_node::transport::{In, Out, Ports};
use cabwipe_recording::Message;
use cabwipe_runtime::{monotonic_ns, serve, Bell, FdWake, Wake, Wakeup, ZeroCopySend};
use clock::{ClockSync, Exchange};
use std::collections::{BTreeMap, VecDeque};
use std::fmt::Debug;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;

pub use cabwipe_graph::names::HOST_ENV;

pub use cabwipe_interfaces::gateway_counter as counter;
pub use cabwipe_interfaces::gateway_counter::{peers_of, peers_word};

/// What zenoh's callbacks hand over: per imported service, the newest samples.
struct Inbound {
    queues: Mutex<Vec<VecDeque<Vec<u8>>>>,
    cap: usize,
    overrun: AtomicU64,
    bell: Bell,
}

impl Inbound {
    fn push(&self, i: usize, bytes: Vec<u8>) {
        if let Ok(mut q) = self.queues.lock() {
            let q = &mut q[i];
            if q.len() >= self.cap {
                q.pop_front();
                self.overrun.fetch_add(1, Ordering::Relaxed);
            }
            q.push_back(bytes);
        }
        self.bell.ring();
    }

    fn take(&self) -> Vec<VecDeque<Vec<u8>>> {
        match self.queues.lock() {
            Ok(mut q) => q.iter_mut().map(std::mem::take).collect(),
            Err(_) => Vec::new(),
        }
    }
}

/// Why an imported sample was not published.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Fate {
    Published,
    Stale,
    Unsynced,
}

/// One imported service: decode, restamp, judge its age, publish.
trait Import {
    fn publish(&self, bytes: &[u8], clock: Option<&ClockSync>, now_ns: u64, max_age_ns: u64) -> Result<Fate>;
}

struct Imported<T: Message + HasHeader + Debug + ZeroCopySend> {
    service: String,
    out: Out<T>,
}

impl<T: Message + HasHeader + Debug + ZeroCopySend> Import for Imported<T> {
    fn publish(&self, bytes: &[u8], clock: Option<&ClockSync>, now_ns: u64, max_age_ns: u64) -> Result<Fate> {
        let mut m: T = cabwipe_recording::from_cdr(bytes).map_err(|e| {
            anyhow::anyhow!("{}: a sample that does not decode as {}: {e}", self.service, T::SCHEMA_NAME)
        })?;
        match restamp(m.header_mut(), clock, now_ns, max_age_ns) {
            Fate::Published => {
                self.out.send(m)?;
                Ok(Fate::Published)
            }
            f => Ok(f),
        }
    }
}

/// Moves a remote origin stamp into the local clock and judges its age (a header without an
/// origin stamp has no age to judge and is passed).
fn restamp(h: &mut cabwipe_interfaces::Header, clock: Option<&ClockSync>, now_ns: u64, max_age_ns: u64) -> Fate {
    if h.origin_wall_ns == 0 {
        return Fate::Published;
    }
    let Some(local) = clock.and_then(|c| c.to_local(h.origin_wall_ns)) else { return Fate::Unsynced };
    if now_ns.saturating_sub(local) > max_age_ns {
        return Fate::Stale;
    }
    h.origin_wall_ns = local;
    Fate::Published
}

/// One exported service: what arrives is put on its key.
trait Export {
    fn wakeup(&self) -> Wakeup<'_>;
    fn forward(&self) -> Result<u64>;
}

struct Exported<T: Message + Debug + ZeroCopySend> {
    input: In<T>,
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl<T: Message + Debug + ZeroCopySend> Export for Exported<T> {
    fn wakeup(&self) -> Wakeup<'_> {
        self.input.wakeup()
    }

    fn forward(&self) -> Result<u64> {
        let mut failure = None;
        let n = self.input.drain(|m| {
            if let Err(e) = self.publisher.put(cabwipe_recording::to_cdr(&m)).wait() {
                failure.get_or_insert(e);
            }
        })?;
        match failure {
            Some(e) => Err(anyhow::anyhow!("{}: put: {e}", self.publisher.key_expr())),
            None => Ok(n as u64),
        }
    }
}

/// The zenoh session's configuration: a peer listening on this host's endpoints and dialling the
/// others' (re-dialled while they are away), no multicast scouting (a cell is what the manifest
/// says), a 0.5 s lease so that a host that vanishes without closing its links is noticed
/// within the launcher's missed-cycle window (10 % of 5 s by default).
fn config(share: &Share) -> Result<zenoh::Config> {
    let mut c = zenoh::Config::default();
    let connect: Vec<&String> = share.peers.values().flatten().chain(&share.connect).collect();
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v).map_err(|e| anyhow::anyhow!("gateway: zenoh configuration `{k}` = {v}: {e}"))
    };
    set(&mut c, "mode", "\"peer\"".into())?;
    set(&mut c, "listen/endpoints", serde_json::to_string(&share.listen)?)?;
    set(&mut c, "connect/endpoints", serde_json::to_string(&connect)?)?;
    set(&mut c, "connect/exit_on_failure", "false".into())?;
    set(
        &mut c,
        "connect/retry",
        r#"{"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}"#.into(),
    )?;
    set(&mut c, "scouting/multicast/enabled", "false".into())?;
    set(&mut c, "transport/link/tx/lease", "500".into())?;
    set(&mut c, "transport/link/tx/keep_alive", "4".into())?;
    Ok(c)
}

/// The hosts the gateway has heard from, and their clocks.
#[derive(Default)]
struct Peers {
    clocks: BTreeMap<String, ClockSync>,
    present: BTreeMap<String, bool>,
    lost: u64,
    /// A host joined: measure its clock now rather than at the next period (its samples are
    /// dropped until then).
    ask_now: bool,
}

/// What this gateway declares to the others while it runs: its liveliness token, its
/// subscription to theirs (joins and departures update `peers`), and the queryable that answers
/// their clock requests with this host's clock.
struct Presence {
    _token: zenoh::liveliness::LivelinessToken,
    _others: zenoh::pubsub::Subscriber<()>,
    _clock: zenoh::query::Queryable<()>,
}

impl Presence {
    fn declare(session: &zenoh::Session, share: &Share, host: &str, peers: &Arc<Mutex<Peers>>) -> Result<Presence> {
        let token = session
            .liveliness()
            .declare_token(format!("{}/@host/{host}", share.prefix))
            .wait()
            .map_err(|e| anyhow::anyhow!("gateway: liveliness token: {e}"))?;
        let (me, p) = (host.to_string(), peers.clone());
        let others = session
            .liveliness()
            .declare_subscriber(format!("{}/@host/*", share.prefix))
            .history(true)
            .callback(move |s| {
                let Some(other) = s.key_expr().as_str().rsplit('/').next().map(str::to_string) else { return };
                if other == me {
                    return;
                }
                let joined = s.kind() == zenoh::sample::SampleKind::Put;
                if let Ok(mut p) = p.lock() {
                    if !joined {
                        p.lost += 1;
                        // Its clock may be another when it comes back.
                        if let Some(c) = p.clocks.get_mut(&other) {
                            c.reset();
                        }
                    }
                    p.present.insert(other.clone(), joined);
                    p.ask_now |= joined;
                }
                eprintln!("gateway: host `{other}` {}", if joined { "joined" } else { "left" });
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("gateway: liveliness subscriber: {e}"))?;
        let clock = session
            .declare_queryable(format!("{}/@clock/{host}", share.prefix))
            .callback(|q| {
                let _ = q.reply(q.key_expr().clone(), monotonic_ns().to_le_bytes().to_vec()).wait();
            })
            .wait()
            .map_err(|e| anyhow::anyhow!("gateway: clock queryable: {e}"))?;
        Ok(Presence { _token: token, _others: others, _clock: clock })
    }
}

/// The gateway's share of the configuration.
pub struct GatewayConfig {
    /// This host's share of the `[hosts]` graph (what it exports, imports, where it listens).
    pub share: Share,
    /// `[gateway]`.
    pub gateway: GatewayParams,
    /// The ROS 2 views this host serves (`keys = "rmw_zenoh"` on the ROS 2 host), if any.
    pub views: Option<ViewsConfig>,
}

/// What the ROS 2 views need: the taps, the graph's name (the node is `cabwipe_<name>`), and the
/// ROS domain.
pub struct ViewsConfig {
    pub taps: TapsConfig,
    pub graph_name: String,
    pub domain: u32,
}

/// `cabwipe component gateway`: this host's share of the manifest's `[hosts]` graph.
pub fn run(k: &mut Ctx, c: GatewayConfig) -> Result<()> {
    let (graph, ports, stats) = (k.ports.graph, &k.ports, &mut k.stats);
    let GatewayConfig { share, gateway, views } = c;
    let g = &gateway;
    let host = share.host.clone();
    let session = zenoh::open(config(&share)?)
        .wait()
        .map_err(|e| anyhow::anyhow!("gateway: cannot open zenoh on {}: {e}", share.listen.join(", ")))?;
    let peers = Arc::new(Mutex::new(Peers::default()));
    let _presence = Presence::declare(&session, &share, &host, &peers)?;

    if let Some(v) = views {
        let (graph, session) = (graph.clone(), session.clone());
        std::thread::spawn(move || {
            if let Err(e) = views::serve(v, &graph, session) {
                // An observer: the gateway goes on without it.
                eprintln!("gateway: the ROS 2 views stopped: {e:#}");
            }
        });
        eprintln!("gateway: serving the ROS 2 views on rmw_zenoh keys (domain {})", g.ros2_domain);
    }
    let exports = open_exports(ports, &session, &share)?;
    let inbound = Arc::new(Inbound {
        queues: Mutex::new(vec![VecDeque::new(); share.imports.len()]),
        cap: g.queue,
        overrun: AtomicU64::new(0),
        bell: Bell::new().context("gateway: create an eventfd")?,
    });
    let (imports, _subscribers) = open_imports(ports, &session, &share, &inbound)?;
    let bell = FdWake::of(&inbound.bell)?;
    let mut wakeups: Vec<(Wakeup, Option<Duration>)> = exports.iter().map(|e| (e.wakeup(), None)).collect();
    wakeups.push((Wakeup::Fd(&bell), None));
    eprintln!(
        "gateway: host `{host}` on {}; exports {}; imports {}",
        share.listen.join(", "),
        list(share.exports.iter().map(|(s, _)| s)),
        list(share.imports.iter().map(|(s, _, _)| s))
    );

    let device = stats.device_counters();
    let mut counts = [0u64; 8];
    let max_age_ns = (g.max_age_ms * 1e6) as u64;
    let clock_period = Duration::from_secs_f64(g.clock_period_s);
    let mut next_clock = Instant::now();
    let first_peer = share.peers.keys().next().cloned();
    let r = serve(graph, &wakeups, Some(Duration::from_millis(100)), |w| {
        match w {
            Wake::Data(i) if i < exports.len() => counts[counter::EXPORTED] += exports[i].forward()?,
            Wake::Data(_) => {
                inbound.bell.reset();
                let now = monotonic_ns();
                let p = peers.lock().map_err(|_| anyhow::anyhow!("gateway: peer table poisoned"))?;
                for (i, q) in inbound.take().into_iter().enumerate() {
                    let clock = p.clocks.get(&share.imports[i].2);
                    for bytes in q {
                        match imports[i].publish(&bytes, clock, now, max_age_ns)? {
                            Fate::Published => counts[counter::IMPORTED] += 1,
                            Fate::Stale => counts[counter::STALE] += 1,
                            Fate::Unsynced => counts[counter::UNSYNCED] += 1,
                        }
                    }
                }
            }
            _ => {}
        }
        let joined = peers.lock().map(|mut p| std::mem::take(&mut p.ask_now)).unwrap_or(false);
        if joined || Instant::now() >= next_clock {
            next_clock = Instant::now() + clock_period;
            for other in share.peers.keys() {
                ask_clock(&session, &share.prefix, other, &peers)?;
            }
        }
        counts[counter::OVERRUN] = inbound.overrun.load(Ordering::Relaxed);
        let before = counts[counter::PEERS];
        if let Ok(p) = peers.lock() {
            // Away: every other host until it has joined, and any that left.
            let here = share.peers.keys().filter(|h| p.present.get(*h) == Some(&true)).count();
            counts[counter::PEERS] = peers_word(p.lost, (share.peers.len() - here) as u64);
            let best = first_peer.as_ref().and_then(|f| p.clocks.get(f)).and_then(|c| c.reported());
            counts[counter::OFFSET] = best.map_or(0, |b| b.offset_ns as u64);
            counts[counter::RTT] = best.map_or(0, |b| b.rtt_ns);
        }
        device.set(counts);
        if counts[counter::PEERS] != before {
            // The launcher holds its missed-cycle judgement while a host is away: at once.
            stats.send_now(&[], 0)?;
        } else {
            stats.tick(&[], 0)?;
        }
        Ok(true)
    });
    stats.finish(&[], 0);
    r
}

fn list<'a>(names: impl Iterator<Item = &'a String>) -> String {
    let v: Vec<&str> = names.map(|s| s.as_str()).collect();
    if v.is_empty() {
        "nothing".into()
    } else {
        v.join(", ")
    }
}

/// One clock exchange with `other`'s gateway (answered on zenoh's thread).
fn ask_clock(session: &zenoh::Session, prefix: &str, other: &str, peers: &Arc<Mutex<Peers>>) -> Result<()> {
    let t0 = monotonic_ns();
    let (p, name) = (peers.clone(), other.to_string());
    session
        .get(format!("{prefix}/@clock/{other}"))
        .timeout(Duration::from_secs(1))
        .callback(move |reply| {
            let t3 = monotonic_ns();
            let Ok(s) = reply.result() else { return };
            let Ok(b) = <[u8; 8]>::try_from(s.payload().to_bytes().as_ref()) else { return };
            if let Ok(mut p) = p.lock() {
                p.clocks.entry(name.clone()).or_default().add(Exchange::from_stamps(t0, u64::from_le_bytes(b), t3));
            }
        })
        .wait()
        .map_err(|e| anyhow::anyhow!("gateway: clock query to `{other}`: {e}"))
}

fn open_exports(ports: &Ports, session: &zenoh::Session, share: &Share) -> Result<Vec<Box<dyn Export>>> {
    share
        .exports
        .iter()
        .map(|(service, ty)| {
            let publisher = session
                .declare_publisher(cabwipe_config::hosts::key_of(&share.prefix, service))
                .congestion_control(zenoh::qos::CongestionControl::Drop)
                .priority(zenoh::qos::Priority::RealTime)
                .express(true)
                .wait()
                .map_err(|e| anyhow::anyhow!("gateway: publisher of {service}: {e}"))?;
            cabwipe_graph::with_message_type!(ty.as_str(), T => {
                let input = In::<T>::open(ports, service)?;
                Ok(Box::new(Exported::<T> { input, publisher }) as Box<dyn Export>)
            }, else Err(anyhow::anyhow!("gateway: {service}: no message type `{ty}`")))
        })
        .collect()
}

type Subscribers = Vec<zenoh::pubsub::Subscriber<()>>;

fn open_imports(
    ports: &Ports,
    session: &zenoh::Session,
    share: &Share,
    inbound: &Arc<Inbound>,
) -> Result<(Vec<Box<dyn Import>>, Subscribers)> {
    let mut imports = Vec::new();
    let mut subscribers = Vec::new();
    for (i, (service, ty, _)) in share.imports.iter().enumerate() {
        let import = cabwipe_graph::with_message_type!(ty.as_str(), T => {
            Box::new(Imported::<T> { service: service.clone(), out: Out::<T>::open(ports, service)? }) as Box<dyn Import>
        }, else anyhow::bail!("gateway: {service}: no message type `{ty}`"));
        imports.push(import);
        let inb = inbound.clone();
        let sub = session
            .declare_subscriber(cabwipe_config::hosts::key_of(&share.prefix, service))
            .callback(move |s| inb.push(i, s.payload().to_bytes().into_owned()))
            .wait()
            .map_err(|e| anyhow::anyhow!("gateway: subscriber of {service}: {e}"))?;
        subscribers.push(sub);
    }
    Ok((imports, subscribers))
}

#[cfg(test)]
mod tests {
    use super::*;
    use cabwipe_interfaces::Header;

    /// The configuration checks endpoints without linking zenoh; zenoh's own parser is the
    /// second opinion, on the forms people write and the ones it refuses.
    #[test]
    fn the_manifest_check_of_a_locator_is_zenohs() {
        let cases = [
            "tcp/127.0.0.1:7447",
            "udp/[::1]:7447",
            "tcp/host:1",
            "tcp/127.0.0.1:7447#iface=lo",
            "tcp/127.0.0.1:7447?prio=6-7;rel=0",
            "tcp/a:1?x=1#y=2",
            "tcp/a:1?;x",
            "tcp/a:1?=1",
            "tcp/a:1#",
            "tcp/a:1?",
            "tcp/a:1#?x=1",
            "tcp/a:1?x#",
            "/a:1",
            "tcp/",
            "tcp",
            "tcp/a:1?;;",
            "tcp/a:1#x;=2",
            "tcp/a:1?x=1?y=2",
        ];
        for e in cases {
            let ours = cabwipe_config::hosts::locator_well_formed(e).is_ok();
            let zenohs = e.parse::<zenoh::config::EndPoint>().is_ok();
            assert_eq!(ours, zenohs, "{e}: config says {ours}, zenoh {zenohs}");
        }
    }

    fn synced(offset_ns: i64) -> ClockSync {
        let mut c = ClockSync::default();
        c.add(Exchange { rtt_ns: 1000, offset_ns });
        c
    }

    #[test]
    fn imported_stamps_move_into_the_local_clock_and_old_or_unsynced_samples_are_dropped() {
        // The remote clock is 5 s ahead; the sample left it 2 ms ago by our clock.
        let now = 100_000_000_000u64;
        let mut h = Header { origin_wall_ns: now - 2_000_000 + 5_000_000_000, ..Default::default() };
        assert_eq!(restamp(&mut h, Some(&synced(5_000_000_000)), now, 3_000_000), Fate::Published);
        assert_eq!(h.origin_wall_ns, now - 2_000_000);
        let mut h = Header { origin_wall_ns: now - 4_000_000 + 5_000_000_000, ..Default::default() };
        assert_eq!(restamp(&mut h, Some(&synced(5_000_000_000)), now, 3_000_000), Fate::Stale);
        let mut h = Header { origin_wall_ns: now, ..Default::default() };
        assert_eq!(restamp(&mut h, None, now, 3_000_000), Fate::Unsynced);
        assert_eq!(restamp(&mut h, Some(&ClockSync::default()), now, 3_000_000), Fate::Unsynced);
        let mut h = Header::default();
        assert_eq!(restamp(&mut h, None, now, 3_000_000), Fate::Published, "no stamp, no age");
    }

    #[test]
    fn a_burst_keeps_the_newest_samples_per_service() {
        let inb = Inbound {
            queues: Mutex::new(vec![VecDeque::new(); 2]),
            cap: 2,
            overrun: AtomicU64::new(0),
            bell: Bell::new().unwrap(),
        };
        for k in 0..5u8 {
            inb.push(0, vec![k]);
        }
        inb.push(1, vec![9]);
        let q = inb.take();
        assert_eq!(q[0], [vec![3], vec![4]]);
        assert_eq!(q[1], [vec![9]]);
        assert_eq!(inb.overrun.load(Ordering::Relaxed), 3);
        assert!(inb.take().iter().all(|q| q.is_empty()));
    }
}

//! The sensor stage's `netft` backend: a Net F/T-class box read over RDT/UDP. The graph's sample
//! clock (`sim/wrench`) marks the control periods; at each tick the records that arrived since
//! the last one are checked (sequence, status), averaged (the decimation), validated like every
//! backend's samples, low-passed if asked, and published as one sample of that tick. A silent box
//! publishes nothing (the graph then holds the arm as for a dead sensor); after `timeout_s` of
//! silence the start request is sent again, and the stream resumes when records come back. The
//! stop request is sent on the way out.

use anyhow::{Context, Result};
use cabwipe_interfaces::services::{RAW_WRENCH, SIM_TRUE_WRENCH};
use cabwipe_interfaces::{RawWrench, DEVICE_COUNTERS};
use cabwipe_netft::{Client, Decimator, Sample};
use cabwipe_node::kit::{one_input, serve, Ctx, Outcome};
use cabwipe_node::skips::Skips;
use cabwipe_node::stats::StatsOut;
use cabwipe_node::transport::{In, Out, Ports};
use cabwipe_runtime::Wake;
use cabwipe_runtime::{monotonic_ns, Graph};
use cabwipe_sensor::{NetFtParams, SampleFilter, SensorParams};
use std::collections::BTreeSet;
use std::time::{Duration, Instant};

/// The counts per unit the manifest gives or the box's page says.
fn calibration(p: &NetFtParams) -> Result<(f64, f64)> {
    if p.calibration != "fetch" {
        return Ok((p.counts_per_force, p.counts_per_torque));
    }
    let c = cabwipe_netft::fetch_calibration(&p.http_address(), Duration::from_secs_f64(p.timeout_s))
        .map_err(anyhow::Error::msg)?;
    let (f, t) = c.si_factors().map_err(anyhow::Error::msg)?;
    // counts per SI unit = counts per the page's unit / (SI per the page's unit).
    Ok((c.counts_per_force / f, c.counts_per_torque / t))
}

/// A client of the box, with its calibration (not yet streaming).
fn connect(p: &NetFtParams) -> Result<Client> {
    let (cpf, cpt) = calibration(p)?;
    Client::open(&p.address, cpf, cpt).map_err(anyhow::Error::msg)
}

/// Before a launch: the box answers the start request (and its page reads, if fetched), within
/// `timeout_s`. Not for an emulated box (the plant serves it once it runs).
pub fn preflight(p: &NetFtParams) -> Result<()> {
    let mut c = connect(p)?;
    let r = c.start_and_wait(Duration::from_secs_f64(p.timeout_s)).map_err(anyhow::Error::msg);
    let _ = c.stop();
    r
}

struct Stream {
    client: Client,
    last_record: Instant,
    last_start: Instant,
    silent_told: bool,
    statuses: BTreeSet<u32>,
}

impl Stream {
    /// Reads the calibration, opens the box and starts streaming (and biases it if asked).
    fn open(p: &NetFtParams) -> Result<Stream> {
        let mut client = connect(p)?;
        client.start().map_err(anyhow::Error::msg)?;
        if p.box_bias {
            client.bias().map_err(anyhow::Error::msg)?;
        }
        let now = Instant::now();
        Ok(Stream { client, last_record: now, last_start: now, silent_told: false, statuses: BTreeSet::new() })
    }

    /// Every usable sample that has arrived, in SI units, to `push`; a status word is named in
    /// the log once. Nothing listening (yet) counts as silence. Returns the records taken.
    fn drain(&mut self, mut push: impl FnMut([f64; 6])) -> usize {
        let (peer, statuses) = (self.client.peer(), &mut self.statuses);
        let got = self
            .client
            .drain(|x| match x {
                Sample::Wrench { wrench, .. } => push(wrench),
                Sample::BadStatus(st) => {
                    if statuses.insert(st) {
                        eprintln!(
                            "sensor: {peer} reports status {}: its samples are rejected",
                            cabwipe_netft::codec::status_bits(st)
                        );
                    }
                }
                Sample::Dropped(_) => {}
            })
            .unwrap_or(0);
        if got > 0 {
            self.last_record = Instant::now();
            self.silent_told = false;
        }
        got
    }

    /// After `timeout` of silence the start request is sent again (every `timeout`).
    fn keep_alive(&mut self, timeout: Duration) -> Result<()> {
        let silent = self.last_record.elapsed();
        if silent > timeout && self.last_start.elapsed() > timeout {
            if !self.silent_told {
                eprintln!(
                    "sensor: no RDT record from {} for {:.2} s; start request sent again",
                    self.client.peer(),
                    silent.as_secs_f64()
                );
                self.silent_told = true;
            }
            self.client.start().map_err(anyhow::Error::msg)?;
            self.last_start = Instant::now();
        }
        Ok(())
    }

    /// Sends the stop request, then takes what the box sent before it stopped (until 20 ms of
    /// quiet, at most 200 ms), so that the counters account for every record it sent.
    fn close(&mut self) {
        let _ = self.client.stop();
        let t0 = Instant::now();
        let mut quiet_since = Instant::now();
        while t0.elapsed() < Duration::from_millis(200) && quiet_since.elapsed() < Duration::from_millis(20) {
            if self.drain(|_| {}) > 0 {
                quiet_since = Instant::now();
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    fn counters(&self) -> [u64; DEVICE_COUNTERS] {
        let (c, s) = (&self.client, &self.client.sequence);
        [s.received, s.lost, s.late, s.duplicates, c.bad_status, c.malformed, c.starts, 0]
    }
}

/// The stage's samples after decimation: validated (and low-passed) by the filter, published.
struct Publish<'a> {
    out: Out<RawWrench>,
    filter: SampleFilter,
    skips: &'a Skips,
}

impl Publish<'_> {
    fn sample(&mut self, mean: [f64; 6], stamp_ns: u64, source_seq: Option<u64>) -> Result<Outcome> {
        crate::publish(&self.out, self.filter.accept(mean, stamp_ns, source_seq, monotonic_ns()))
    }
}

pub fn run(k: &mut Ctx, sensor: &SensorParams) -> Result<()> {
    let p = sensor.netft.as_ref().context("the netft backend needs a [sensor.netft] table")?;
    let Ctx { ports, stats, skips, .. } = k;
    let publish = Publish {
        out: Out::<RawWrench>::open(ports, RAW_WRENCH)?,
        filter: SampleFilter::new(sensor, k.generation, k.rate),
        skips,
    };
    if p.pace == "device" {
        device_paced(ports.graph, p, k.rate, stats, publish)
    } else {
        graph_paced(ports.graph, ports, p, k.rate, stats, publish)
    }
}

/// Paced by the graph's sample clock (`sim/wrench`): at each tick, the mean of the records that
/// arrived since the last one, published as that tick's sample (so the rest of the graph pairs it
/// with the joint state of the same tick, and lockstep is possible).
fn graph_paced(
    graph: &Graph,
    ports: &Ports,
    p: &NetFtParams,
    rate_hz: f64,
    stats: &mut StatsOut,
    mut publish: Publish,
) -> Result<()> {
    let input = In::<RawWrench>::open(ports, SIM_TRUE_WRENCH)?;
    let per_period = p.per_period(rate_hz);
    let timeout = Duration::from_secs_f64(p.timeout_s);
    let counters = stats.device_counters();
    let lockstep = graph.lossless();
    let mut stream: Option<Stream> = None;
    let mut decimator = Decimator::default();
    let skips = publish.skips;
    let result = one_input(graph, &input, rate_hz, stats, skips, |tick| {
        // The box is opened at the first tick: an emulated box is served by the plant, which
        // is running by then.
        let Some(s) = stream.as_mut() else {
            stream = Some(Stream::open(p)?);
            return Ok(Outcome::Nothing);
        };
        // Lockstep: the plant sent this period's records before the tick; wait for all of them
        // so that what is averaged depends on the data only (bounded by the timeout).
        let deadline = Instant::now() + timeout;
        loop {
            s.drain(|w| decimator.push(&w));
            if !lockstep || decimator.len() >= per_period || Instant::now() > deadline {
                break;
            }
            std::thread::sleep(Duration::from_micros(50));
        }
        counters.set(s.counters());
        let Some(mean) = decimator.take() else {
            s.keep_alive(timeout)?;
            return Ok(Outcome::Nothing);
        };
        publish.sample(mean, tick.header.source_stamp_ns, Some(tick.header.seq))
    });
    if let Some(s) = stream.as_mut() {
        s.close();
        counters.set(s.counters());
        // The last account again, with the counters of the records taken after the loop.
        stats.finish(&[], publish.filter.rejected());
    }
    result
}

/// Paced by the box itself (`pace = "device"`, for a graph without the sim plant's clock): one
/// sample per `rate_hz / run.rate_hz` records, their mean, stamped with the host's clock when
/// the last of them arrived and numbered by the stage.
fn device_paced(
    graph: &Graph,
    p: &NetFtParams,
    rate_hz: f64,
    stats: &mut StatsOut,
    mut publish: Publish,
) -> Result<()> {
    let per_period = p.per_period(rate_hz);
    let timeout = Duration::from_secs_f64(p.timeout_s);
    let counters = stats.device_counters();
    // An emulated box is served by the plant, which starts after the stages: until it answers,
    // try again every timeout (a real box was checked before the launch).
    let mut opened = None;
    let mut told = false;
    serve(graph, &[], Some(timeout), |_| match Stream::open(p) {
        Ok(s) => {
            opened = Some(s);
            Ok(false)
        }
        Err(e) if p.emulate => {
            if !told {
                eprintln!("sensor: {e:#}; trying again every {:.2} s", timeout.as_secs_f64());
                told = true;
            }
            Ok(true)
        }
        Err(e) => Err(e),
    })?;
    let Some(mut s) = opened else { return Ok(()) };
    let wake = cabwipe_runtime::FdWake::of(s.client.socket())?;
    let mut decimator = Decimator::default();
    publish.skips.ready()?;
    let result = serve(graph, &[(cabwipe_runtime::Wakeup::Fd(&wake), Some(timeout))], None, |w| {
        if w == Wake::Data(0) {
            let mut means = Vec::new();
            s.drain(|x| {
                decimator.push(&x);
                if decimator.len() >= per_period {
                    means.extend(decimator.take());
                }
            });
            for mean in means {
                publish.sample(mean, monotonic_ns(), None)?;
            }
        } else {
            s.keep_alive(timeout)?;
        }
        counters.set(s.counters());
        stats.tick(&[], publish.filter.rejected())?;
        Ok(true)
    });
    s.close();
    counters.set(s.counters());
    stats.finish(&[], publish.filter.rejected());
    result
}

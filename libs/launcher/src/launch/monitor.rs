//! The launcher's monitor: its own polled subscribers to the graph's monitored services (it is
//! not in the data path; a lossless graph waits for it as for the recorder).

use super::summary::Latencies;
use super::swap::Witness;
use crate::liveness::{Liveness, MissedWindow};
use crate::metrics::GraphMetrics;
use crate::transport::{In, Ports};
use anyhow::Result;
use cabwipe_interfaces::services::*;
use cabwipe_interfaces::*;
use std::collections::BTreeMap;
use std::time::Instant;

pub struct Monitor {
    pub status: In<TrackingStatus>,
    pub contact: In<ContactState>,
    pub truth: In<SimTruth>,
    pub actuator: In<ActuatorStatus>,
    pub wrench: In<RawWrench>,
    pub joint_state: In<JointState>,
    pub command: In<JointVelocityCommand>,
    pub force: In<ForceTwist>,
    /// The user nodes' outputs: liveness sees them flow, the swap witness sees their generations.
    pub user: Vec<(&'static str, Box<dyn Tap>)>,
}

/// A polled input of any message type: it reports the headers of what arrived.
pub trait Tap {
    fn drain(&self, f: &mut dyn FnMut(&Header)) -> Result<usize>;
}

impl<T: cabwipe_recording::Message + std::fmt::Debug + cabwipe_runtime::ZeroCopySend + HasHeader> Tap for In<T> {
    fn drain(&self, f: &mut dyn FnMut(&Header)) -> Result<usize> {
        In::drain(self, |m| f(HasHeader::header(&m)))
    }
}

impl Monitor {
    /// The services it subscribes to: the topology's monitored ones (checked by a test).
    pub const SERVICES: [&'static str; 8] = [
        TRACKING_STATUS,
        CONTACT_STATE,
        SIM_TRUTH,
        ACTUATOR_STATUS,
        RAW_WRENCH,
        JOINT_STATE,
        JOINT_COMMAND,
        FORCE_TWIST,
    ];

    /// The monitor of a graph whose user nodes publish `user` ((service, type) each).
    pub fn open(ports: &Ports, user: &[(String, String)]) -> Result<Monitor> {
        let [status, contact, truth, actuator, wrench, joint_state, command, force] = Self::SERVICES;
        let mut taps = Vec::new();
        for (service, ty) in user {
            let tap = cabwipe_graph::with_message_type!(ty.as_str(), T => Box::new(In::<T>::open_polled(ports, service)?) as Box<dyn Tap>,
                else anyhow::bail!("`{service}`: unknown message type {ty}"));
            taps.push((crate::nodes::intern(service), tap));
        }
        Ok(Monitor {
            status: In::open_polled(ports, status)?,
            contact: In::open_polled(ports, contact)?,
            truth: In::open_polled(ports, truth)?,
            actuator: In::open_polled(ports, actuator)?,
            wrench: In::open_polled(ports, wrench)?,
            joint_state: In::open_polled(ports, joint_state)?,
            command: In::open_polled(ports, command)?,
            force: In::open_polled(ports, force)?,
            user: taps,
        })
    }
}

/// The actuator bridge's running totals, from its last status.
#[derive(Debug, Default, Clone, Copy)]
pub struct ActuatorCounts {
    pub rejected: u64,
    pub clamped: u64,
    /// Robot cycles its watchdog held the arm.
    pub watchdog_cycles: u64,
}

/// What the monitored messages feed: the swap witness, liveness (flow and newest sample), the
/// run's metrics, the missed-cycle window, the sample → bridge latencies, message counts (for
/// resume), and the bridge's totals.
pub struct Observers<'a> {
    pub witness: &'a mut Witness,
    pub live: &'a mut Liveness,
    pub gm: &'a mut GraphMetrics,
    pub missed_window: &'a mut MissedWindow,
    pub latencies: &'a mut Latencies,
    pub counts: &'a mut BTreeMap<&'static str, u64>,
    pub actuator: &'a mut ActuatorCounts,
}

impl Monitor {
    /// Takes everything that arrived; returns the missed-cycle percentage if the window says
    /// the graph keeps missing its cycles.
    pub fn drain(&self, o: &mut Observers, now: Instant) -> Option<f64> {
        let mut too_many_missed = None;
        let n = self
            .status
            .drain(|s| {
                o.witness.observe(TRACKING_STATUS, &s.header);
                o.live.seen_sample(TRACKING_STATUS, s.header.source_seq);
                o.gm.status(s)
            })
            .unwrap_or(0);
        o.live.seen(TRACKING_STATUS, n, now);
        let n = self
            .contact
            .drain(|c| {
                o.witness.observe(CONTACT_STATE, &c.header);
                o.live.seen_sample(CONTACT_STATE, c.header.source_seq);
                o.gm.contact(c)
            })
            .unwrap_or(0);
        o.live.seen(CONTACT_STATE, n, now);
        let n = self
            .truth
            .drain(|t| {
                o.live.seen_sample(SIM_TRUTH, t.header.source_seq);
                too_many_missed = too_many_missed.or(o.missed_window.observe(now, t.header.seq, t.missed_cycles));
                o.gm.truth(t)
            })
            .unwrap_or(0);
        o.live.seen(SIM_TRUTH, n, now);
        let n = self
            .actuator
            .drain(|s| {
                o.live.seen_sample(ACTUATOR_STATUS, s.header.source_seq);
                if s.latency_ns > 0 {
                    o.latencies.0.push(s.latency_ns);
                }
                *o.actuator =
                    ActuatorCounts { rejected: s.rejected, clamped: s.clamped, watchdog_cycles: s.watchdog_cycles };
            })
            .unwrap_or(0);
        o.live.seen(ACTUATOR_STATUS, n, now);
        let n = self
            .force
            .drain(|f| {
                o.live.seen_sample(FORCE_TWIST, f.header.source_seq);
                o.witness.observe(FORCE_TWIST, &f.header)
            })
            .unwrap_or(0);
        o.live.seen(FORCE_TWIST, n, now);
        let (live, witness) = (&mut *o.live, &mut *o.witness);
        let mut sighted = |service: &'static str, h: &Header| {
            live.seen_sample(service, h.source_seq);
            witness.observe(service, h)
        };
        let counted = [
            ("wrench", RAW_WRENCH, self.wrench.drain(|w| sighted(RAW_WRENCH, &w.header)).unwrap_or(0)),
            ("joint_state", JOINT_STATE, self.joint_state.drain(|j| sighted(JOINT_STATE, &j.header)).unwrap_or(0)),
            ("command", JOINT_COMMAND, self.command.drain(|c| sighted(JOINT_COMMAND, &c.header)).unwrap_or(0)),
        ];
        let user: Vec<(&'static str, usize)> = self
            .user
            .iter()
            .map(|(service, tap)| (*service, tap.drain(&mut |h| sighted(service, h)).unwrap_or(0)))
            .collect();
        for (name, service, n) in counted {
            *o.counts.entry(name).or_default() += n as u64;
            o.live.seen(service, n, now);
        }
        for (service, n) in user {
            o.live.seen(service, n, now);
        }
        too_many_missed
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn the_monitor_watches_exactly_the_topologys_monitored_services() {
        let mut mine: Vec<&str> = super::Monitor::SERVICES.to_vec();
        let mut table: Vec<&str> = crate::topology::monitored().collect();
        mine.sort_unstable();
        table.sort_unstable();
        assert_eq!(mine, table);
    }
}

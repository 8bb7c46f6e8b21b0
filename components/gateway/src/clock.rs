//! The clock offset between two hosts, as the gateway measures it: a request stamped `t0` on
//! the local clock, answered with the remote clock's reading `t1`, received at `t3`. If the
//! answer was read halfway through the round trip, the remote clock is ahead by
//! `t1 − (t0 + t3)/2`; whatever the asymmetry of the link, the error of that estimate is at most
//! half the round trip `t3 − t0`. Of the recent exchanges the one with the shortest round trip is
//! kept (the NTP clock filter's rule: it was delayed least, so its bound is tightest).

use std::collections::VecDeque;

/// The exchanges kept for the filter.
const WINDOW: usize = 8;

/// One exchange: (round trip, offset) in ns; offset = remote − local.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Exchange {
    pub rtt_ns: u64,
    pub offset_ns: i64,
}

impl Exchange {
    /// From the local send time `t0`, the remote clock's reading `t1` and the local receive
    /// time `t3` (ns).
    pub fn from_stamps(t0: u64, t1: u64, t3: u64) -> Exchange {
        let rtt = t3.saturating_sub(t0);
        let mid = t0 as i128 + (rtt as i128) / 2;
        Exchange { rtt_ns: rtt, offset_ns: (t1 as i128 - mid) as i64 }
    }
}

/// The recent exchanges with one remote host.
#[derive(Debug, Clone, Default)]
pub struct ClockSync {
    recent: VecDeque<Exchange>,
    /// Exchanges so far.
    pub count: u64,
    /// The estimate before the last [`ClockSync::reset`], for the report.
    before_reset: Option<Exchange>,
}

impl ClockSync {
    pub fn add(&mut self, e: Exchange) {
        if self.recent.len() == WINDOW {
            self.recent.pop_front();
        }
        self.recent.push_back(e);
        self.count += 1;
    }

    /// The estimate: the recent exchange with the shortest round trip (`None` before the first).
    pub fn best(&self) -> Option<Exchange> {
        self.recent.iter().min_by_key(|e| e.rtt_ns).copied()
    }

    /// A remote clock's stamp in the local clock (`None` before the first exchange).
    pub fn to_local(&self, remote_ns: u64) -> Option<u64> {
        let e = self.best()?;
        Some((remote_ns as i128 - e.offset_ns as i128).max(0) as u64)
    }

    /// Forgets the exchanges (the remote host went away: its clock may come back another).
    pub fn reset(&mut self) {
        self.before_reset = self.best().or(self.before_reset);
        self.recent.clear();
    }

    /// What to report: the estimate, or the last one before the host went away.
    pub fn reported(&self) -> Option<Exchange> {
        self.best().or(self.before_reset)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A remote clock `offset` ahead, a link with `up` ns out and `down` ns back, the remote
    /// answering `hold` ns after the request arrives: the stamps each side would read.
    fn exchange(t0: u64, offset: i64, up: u64, hold: u64, down: u64) -> Exchange {
        let t1 = (t0 + up + hold / 2) as i64 + offset;
        Exchange::from_stamps(t0, t1 as u64, t0 + up + hold + down)
    }

    #[test]
    fn a_symmetric_link_gives_the_offset_exactly_and_any_link_within_half_the_round_trip() {
        let e = exchange(1_000_000, 123_456, 40_000, 0, 40_000);
        assert_eq!((e.offset_ns, e.rtt_ns), (123_456, 80_000));
        let e = exchange(5_000_000_000, -7_000_000, 10_000, 2_000, 500_000);
        assert_eq!(e.rtt_ns, 512_000);
        let err = (e.offset_ns - -7_000_000).unsigned_abs();
        assert!(err <= e.rtt_ns / 2, "error {err} ns over half the round trip");
        assert_eq!(err, 245_000, "the asymmetry's half: (500 − 10) µs / 2");
    }

    #[test]
    fn the_least_delayed_recent_exchange_is_the_estimate() {
        let mut c = ClockSync::default();
        assert_eq!(c.to_local(10), None);
        c.add(exchange(0, 1_000, 300_000, 0, 20_000));
        c.add(exchange(1_000_000, 1_000, 5_000, 0, 5_000));
        c.add(exchange(2_000_000, 1_000, 20_000, 0, 900_000));
        assert_eq!(c.best().unwrap().offset_ns, 1_000);
        assert_eq!(c.to_local(50_000), Some(49_000));
        // It ages out of the window.
        for k in 0..WINDOW as u64 {
            c.add(exchange(3_000_000 + k, 1_000, 100_000, 0, 300_000));
        }
        assert_eq!(c.best().unwrap().rtt_ns, 400_000);
        assert_eq!(c.best().unwrap().offset_ns, 1_000 - 100_000);
        c.reset();
        assert_eq!(c.best(), None);
        assert_eq!(c.to_local(50_000), None, "a host that went away is not trusted until measured again");
        assert_eq!(c.reported().unwrap().rtt_ns, 400_000, "but its last estimate is reported");
    }
}

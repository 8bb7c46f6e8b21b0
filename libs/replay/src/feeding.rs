//! Feeding the replayed stage: in lockstep (`--fast`: before each recorded output, the inputs it
//! names; then its answer is awaited) or at the recorded timing scaled by `--speed`.

use super::ports::{Expected, Feed, Sink};
use anyhow::{bail, Result};
use std::time::{Duration, Instant};

/// The replayed stage's process.
pub(super) type Replayed = cabwipe_launcher::process::Started;

/// What could not be fed as recorded.
#[derive(Debug, Default)]
pub(super) struct Counts {
    /// Inputs an output names that are not in the recording.
    pub unresolved: usize,
    /// Outputs whose inputs the recording cut off.
    pub unreplayable: usize,
    /// Outputs that did not come within a second.
    pub timeouts: usize,
    /// Inputs after the last recorded output, not published.
    pub unpublished: usize,
}

/// Publishes, on every feed, the inputs up to the ones `e` names; whether the recording ends
/// before one of them.
fn publish_deps(feeds: &[Box<dyn Feed>], cursor: &mut [usize], e: &Expected, n: &mut Counts) -> Result<bool> {
    let mut cut_off = false;
    for (service, seq) in &e.deps {
        let Some(fi) = feeds.iter().position(|f| f.service() == *service) else { continue };
        let f = &feeds[fi];
        match (cursor[fi]..f.len()).find(|&i| f.seq(i) == *seq) {
            Some(last) => {
                for i in cursor[fi]..=last {
                    f.publish(i)?;
                }
                cursor[fi] = last + 1;
            }
            // Beyond the last recorded input: the recording ends before it.
            None if f.len() == 0 || *seq > f.seq(f.len() - 1) => cut_off = true,
            None => n.unresolved += 1,
        }
    }
    Ok(cut_off)
}

/// A stage may hold an input until a later one comes (frame_transform releases a wrench whose
/// joint state never came when the next wrench arrives): publishes the next recorded input —
/// one the next output needs, the first in the order it names them; else the earliest.
fn nudge(feeds: &[Box<dyn Feed>], cursor: &mut [usize], next: Option<&Expected>) -> Result<()> {
    let needed = next.and_then(|n| {
        n.deps.iter().find_map(|(service, seq)| {
            let fi = feeds.iter().position(|f| f.service() == *service)?;
            (cursor[fi] < feeds[fi].len() && feeds[fi].seq(cursor[fi]) <= *seq).then_some(fi)
        })
    });
    let next = needed.or_else(|| {
        (0..feeds.len()).filter(|&fi| cursor[fi] < feeds[fi].len()).min_by_key(|&fi| feeds[fi].time(cursor[fi]))
    });
    if let Some(fi) = next {
        feeds[fi].publish(cursor[fi])?;
        cursor[fi] += 1;
    }
    Ok(())
}

/// Lockstep: before each recorded output its inputs, then its answer (1 s, then it counts as
/// missing; after 50 ms without one, the next input is nudged in, and every 50 ms again).
pub(super) fn fast(
    feeds: &[Box<dyn Feed>],
    sinks: &mut [Box<dyn Sink>],
    expected: &[Expected],
    stage: &mut Replayed,
    bar: &indicatif::ProgressBar,
    n: &mut Counts,
) -> Result<()> {
    let mut cursor = vec![0usize; feeds.len()];
    for (k, e) in expected.iter().enumerate() {
        if publish_deps(feeds, &mut cursor, e, n)? {
            sinks[e.sink].unreplayable(e.index);
            n.unreplayable += 1;
            continue;
        }
        let waiting = Instant::now();
        let deadline = waiting + Duration::from_secs(1);
        let mut nudged = 0u32;
        loop {
            for s in sinks.iter_mut() {
                s.drain()?;
            }
            if sinks[e.sink].replayed() > e.index {
                break;
            }
            if Instant::now() >= deadline {
                n.timeouts += 1;
                break;
            }
            if waiting.elapsed() > Duration::from_millis(50) * (nudged + 1) {
                nudged += 1;
                nudge(feeds, &mut cursor, expected.get(k + 1))?;
            }
            // Spin for the first 2 ms (an answer takes tens of µs; a wake-up from a blocking
            // wait costs as much again), then block.
            if deadline - Instant::now() < Duration::from_millis(998) {
                if let Some(err) = stage.died() {
                    bail!(err);
                }
                sinks[e.sink].wait(Duration::from_millis(5))?;
            } else {
                std::hint::spin_loop();
            }
        }
        if n.timeouts > 20 {
            bail!("component `{}` stopped answering (20 outputs missing)", stage.name);
        }
        if k % 256 == 0 {
            bar.set_position(k as u64);
        }
    }
    // Inputs after the last recorded output are not published: their outputs were never
    // recorded (the run was being stopped).
    n.unpublished = feeds.iter().enumerate().map(|(fi, f)| f.len() - cursor[fi]).sum();
    Ok(())
}

/// Recorded timing: every input at its sample's time / `speed`, in that order.
pub(super) fn timed(
    feeds: &[Box<dyn Feed>],
    sinks: &mut [Box<dyn Sink>],
    speed: f64,
    bar: &indicatif::ProgressBar,
    start: Instant,
) -> Result<()> {
    let mut order: Vec<(u64, usize, usize)> = Vec::new();
    for (fi, f) in feeds.iter().enumerate() {
        for i in 0..f.len() {
            order.push((f.time(i), fi, i));
        }
    }
    order.sort();
    let t_first = order.first().map_or(0, |o| o.0);
    bar.set_length(order.len() as u64);
    for (k, (t, fi, i)) in order.iter().enumerate() {
        let due = start + Duration::from_secs_f64((t - t_first) as f64 * 1e-9 / speed);
        while Instant::now() < due {
            for s in sinks.iter_mut() {
                s.drain()?;
            }
            let left = due.saturating_duration_since(Instant::now());
            std::thread::sleep(left.min(Duration::from_millis(1)));
        }
        feeds[*fi].publish(*i)?;
        if k % 256 == 0 {
            bar.set_position(k as u64);
        }
    }
    Ok(())
}

/// The last answers: until 200 ms pass without one.
pub(super) fn last_answers(sinks: &mut [Box<dyn Sink>]) -> Result<()> {
    let quiet_since = Instant::now();
    while quiet_since.elapsed() < Duration::from_millis(200) {
        let mut n = 0;
        for s in sinks.iter_mut() {
            n += s.drain()?;
        }
        if n == 0 {
            std::thread::sleep(Duration::from_millis(2));
        }
    }
    Ok(())
}

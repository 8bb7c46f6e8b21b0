//! A component's wait loop: sleep on its inputs' wake-ups (each with an optional deadline, after
//! which a silent input wakes it too) and an optional interval, and hand each wake-up to the
//! component, until SIGINT/SIGTERM or until it says stop.

use crate::inbox::SIGNAL_POLL;
use crate::{run_waitset, DatagramSocket, FdWake, Graph, Inbox, RuntimeError, Svc};
use iceoryx2::port::listener::Listener;
use iceoryx2::prelude::{CallbackProgression, WaitSet, WaitSetGuard};
use std::time::Duration;
use std::time::Instant;

/// What a wait set sleeps on for one input: an iceoryx2 listener, or a datagram socket (the
/// Unix-socket transport `cabwipe bench` compares with).
pub enum Wakeup<'a> {
    Listener(&'a Listener<Svc>),
    Socket(&'a DatagramSocket),
    /// A device's descriptor (its stream paces the component).
    Fd(&'a FdWake),
    /// Input number `.1` of a component that sleeps on its futex inbox (see [`Inbox`]): all
    /// of a loop's inputs are then of one inbox, and no wait set is used.
    Inbox(&'a Inbox, usize),
}

/// How a wake-up came about: input `i` has data, input `i` missed its deadline, or the interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    Data(usize),
    Missed(usize),
    Tick,
}

/// Attaches a wake-up to a wait set (with a deadline: a silent input then wakes it too).
pub fn attach<'w, 'a: 'w>(
    ws: &'w WaitSet<Svc>,
    w: &Wakeup<'a>,
    deadline: Option<Duration>,
) -> Result<WaitSetGuard<'w, 'a, Svc>, RuntimeError> {
    let e = |e| RuntimeError::wait_set("attach an input", e);
    match (w, deadline) {
        (Wakeup::Listener(l), Some(d)) => ws.attach_deadline(*l, d).map_err(e),
        (Wakeup::Listener(l), None) => ws.attach_notification(*l).map_err(e),
        (Wakeup::Socket(s), Some(d)) => ws.attach_deadline(*s, d).map_err(e),
        (Wakeup::Socket(s), None) => ws.attach_notification(*s).map_err(e),
        (Wakeup::Fd(f), Some(d)) => ws.attach_deadline(*f, d).map_err(e),
        (Wakeup::Fd(f), None) => ws.attach_notification(*f).map_err(e),
        (Wakeup::Inbox(i, _), _) => Err(RuntimeError::InboxInWaitSet(i.name().to_string())),
    }
}

/// Runs the wait loop over `inputs` and an optional `interval`; `on` returns `Ok(false)` to stop.
/// The first error `on` returns ends the loop and is returned.
pub fn serve<E: From<RuntimeError>>(
    graph: &Graph,
    inputs: &[(Wakeup, Option<Duration>)],
    interval: Option<Duration>,
    mut on: impl FnMut(Wake) -> Result<bool, E>,
) -> Result<(), E> {
    if let Some((Wakeup::Inbox(inbox, _), _)) = inputs.first() {
        return serve_inbox(inbox, inputs, interval, on);
    }
    let ws = graph.waitset()?;
    let mut guards = Vec::new();
    for (w, deadline) in inputs {
        guards.push(attach(&ws, w, *deadline)?);
    }
    let tick = match interval {
        Some(i) => Some(ws.attach_interval(i).map_err(|e| RuntimeError::wait_set("attach an interval", e))?),
        None => None,
    };
    let mut failure = None;
    run_waitset(&ws, |id| {
        // Each attachment's wake-up handed on as it is found (no list per wake-up: the loop
        // allocates nothing in steady state, `tests/allocations.rs`).
        let woken = guards.iter().enumerate().filter_map(|(i, g)| {
            if id.has_event_from(g) {
                Some(Wake::Data(i))
            } else if id.has_missed_deadline(g) {
                Some(Wake::Missed(i))
            } else {
                None
            }
        });
        let ticked = tick.as_ref().is_some_and(|t| id.has_event_from(t)).then_some(Wake::Tick);
        for w in woken.chain(ticked) {
            match on(w) {
                Ok(true) => {}
                Ok(false) => return CallbackProgression::Stop,
                Err(e) => {
                    failure = Some(e);
                    return CallbackProgression::Stop;
                }
            }
        }
        CallbackProgression::Continue
    })?;
    match failure {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// [`serve`] on a futex inbox: one wait on the inbox (its timeout the nearest deadline or tick),
/// then the inputs whose bells rang, the inputs whose deadlines passed, and the interval — as a
/// wait set would report them: an input silent for its deadline is reported missed once per
/// deadline of silence.
fn serve_inbox<E: From<RuntimeError>>(
    inbox: &Inbox,
    inputs: &[(Wakeup, Option<Duration>)],
    interval: Option<Duration>,
    mut on: impl FnMut(Wake) -> Result<bool, E>,
) -> Result<(), E> {
    // Input number in the inbox → position in `inputs`, and each input's deadline.
    let mut slot = [usize::MAX; crate::MAX_INPUTS];
    for (pos, (w, _)) in inputs.iter().enumerate() {
        match w {
            Wakeup::Inbox(i, id) if std::ptr::eq(*i, inbox) && *id < crate::MAX_INPUTS => slot[*id] = pos,
            _ => return Err(RuntimeError::InboxInWaitSet(inbox.name().to_string()).into()),
        }
    }
    let start = Instant::now();
    let mut due: Vec<Option<Instant>> = inputs.iter().map(|(_, d)| d.map(|d| start + d)).collect();
    let mut next_tick = interval.map(|i| start + i);
    let mut rung = Vec::with_capacity(inputs.len());
    let mut wakes = Vec::with_capacity(inputs.len() + 1);
    while !iceoryx2_bb_posix::signal::SignalHandler::termination_requested() {
        let now = Instant::now();
        let wake_at = due.iter().flatten().chain(next_tick.iter()).min().copied();
        let timeout = wake_at.map_or(SIGNAL_POLL, |t| t.saturating_duration_since(now).min(SIGNAL_POLL));
        rung.clear();
        inbox.wait(timeout, |id| {
            if let Some(&pos) = slot.get(id).filter(|p| **p != usize::MAX) {
                rung.push(pos);
            }
        })?;
        let now = Instant::now();
        wakes.clear();
        for (pos, (_, deadline)) in inputs.iter().enumerate() {
            if rung.contains(&pos) {
                wakes.push(Wake::Data(pos));
                due[pos] = deadline.map(|d| now + d);
            } else if due[pos].is_some_and(|t| now >= t) {
                wakes.push(Wake::Missed(pos));
                due[pos] = deadline.map(|d| now + d);
            }
        }
        if let (Some(t), Some(i)) = (next_tick, interval) {
            if now >= t {
                wakes.push(Wake::Tick);
                // Catch up without a burst of ticks after a long sleep.
                next_tick = Some(if now >= t + i { now + i } else { t + i });
            }
        }
        for w in &wakes {
            if !on(*w)? {
                return Ok(());
            }
        }
    }
    Ok(())
}

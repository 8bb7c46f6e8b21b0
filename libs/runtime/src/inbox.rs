//! A futex inbox: one 32-bit word in shared memory per consuming process, instead of one
//! Unix-datagram event per input that a wait set sleeps on through epoll.
//!
//! A producer, after publishing on iceoryx2, sets the bit of that input in each consumer's word
//! and wakes the consumer with `FUTEX_WAKE` only if it is asleep; a consumer takes all its bits at
//! once, drains those inputs' subscribers (opened without listeners), and sleeps with
//! `FUTEX_WAIT` — whose timeout is relative and on CLOCK_MONOTONIC, so deadlines and an interval
//! are just the wait's timeout ([`crate::serve`]).
//!
//! Why not iceoryx2's own semaphore-based event (`SemaphoreShmCountingBitSet` in iceoryx2-cal,
//! selectable with a custom service type): tried first, its listener's timed wait on a
//! monotonic clock is an adaptive busy-wait (spin, yield, then short sleeps) rather than a
//! `sem_timedwait`, and every component of the 100 Hz graph then burnt ~30 % of a core
//! (BENCHMARKS.md). Its blocking wait is a futex, but a component needs its deadlines.
//!
//! The word, bit by bit: bits 0–30 the inputs with news, bit 31 "the consumer is asleep". The
//! consumer: `swap(0)`; nothing there → compare-and-swap 0 → ASLEEP and `FUTEX_WAIT` while the
//! word is ASLEEP; a producer: `fetch_or(bit)`, and `FUTEX_WAKE` if ASLEEP was set. A bit set
//! between the consumer's look and its sleep makes the wait return at once (the word is no
//! longer ASLEEP), so no news is ever slept through.
//!
//! One word per consumer *process* (`<prefix>inbox.<component>.<pid>` in /dev/shm): while a
//! component is swapped its two generations each have their own, and a producer rings every
//! inbox of the component, looking again for them whenever the number of subscribers of its
//! service changes (a consumer started or gone) or the component's *opening count* does
//! (`<prefix>inbox.<component>.gen`, one more for every inbox opened): a consumer killed and
//! restarted between two rings leaves the subscriber count as it was, and without the count its
//! producers would go on ringing the dead process's word. A consumer removes its word when it
//! ends; the words of killed ones and the counts go with the graph ([`crate::Graph::release`]).

use crate::{Graph, RuntimeError};
use std::cell::{Cell, RefCell};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Duration;

/// Inputs one inbox can tell apart (bits 0..MAX_INPUTS).
pub const MAX_INPUTS: usize = 31;

const ASLEEP: u32 = 1 << 31;

/// The longest the inbox loop sleeps without looking at SIGINT/SIGTERM.
pub(crate) const SIGNAL_POLL: Duration = Duration::from_millis(50);

const SHM: &str = "/dev/shm";

fn stem(graph: &Graph, consumer: &str) -> String {
    format!("{}inbox.{consumer}.", graph.prefix())
}

/// The component's opening count: one more for every inbox opened (see the module).
fn opening_count(graph: &Graph, consumer: &str) -> std::io::Result<Word> {
    Word::map(&Path::new(SHM).join(format!("{}gen", stem(graph, consumer))), Open::Either)
}

/// One shared word, mapped.
struct Word {
    ptr: *mut AtomicU32,
}

/// Which file [`Word::map`] maps.
#[derive(Clone, Copy)]
enum Open {
    /// A new file (an inbox's own word).
    New,
    /// A file that is there (another process's word, found by a bell: one gone meanwhile is
    /// not made again).
    Existing,
    /// Either (an opening count, which the consumer or its producers may make first).
    Either,
}

impl Word {
    /// Maps the word of `path`, opened as `how` says.
    fn map(path: &Path, how: Open) -> std::io::Result<Word> {
        use std::os::unix::fs::OpenOptionsExt;
        let file = std::fs::OpenOptions::new()
            .read(true)
            .write(true)
            .create_new(matches!(how, Open::New))
            .create(matches!(how, Open::Either))
            .mode(0o600)
            .open(path)?;
        // A new file reads as zeros; an existing one keeps its word.
        file.set_len(4)?;
        use std::os::fd::AsRawFd;
        // SAFETY: a shared mapping of the 4-byte file we hold open; unmapped in Drop.
        let ptr = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                4,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                file.as_raw_fd(),
                0,
            )
        };
        if ptr == libc::MAP_FAILED {
            return Err(std::io::Error::last_os_error());
        }
        Ok(Word { ptr: ptr.cast() })
    }

    fn get(&self) -> &AtomicU32 {
        // SAFETY: mapped, 4-byte aligned (page-aligned), alive as long as self.
        unsafe { &*self.ptr }
    }

    fn futex(&self, op: libc::c_int, val: u32, timeout: Option<&libc::timespec>) -> libc::c_long {
        let t = timeout.map_or(std::ptr::null(), |t| t as *const libc::timespec);
        // SAFETY: FUTEX_WAIT/FUTEX_WAKE (shared, not PRIVATE: across processes) on our mapping.
        unsafe { libc::syscall(libc::SYS_futex, self.ptr, op, val, t) }
    }
}

impl Drop for Word {
    fn drop(&mut self) {
        // SAFETY: the mapping made in `map`.
        unsafe { libc::munmap(self.ptr.cast(), 4) };
    }
}

/// One consuming process's inbox: the one thing it sleeps on.
pub struct Inbox {
    name: String,
    path: PathBuf,
    word: Word,
    /// How long to watch the word before sleeping on it (zero: sleep at once).
    spin: Duration,
}

impl Inbox {
    /// The inbox of this process, as component `consumer` of `graph`.
    pub fn open(graph: &Graph, consumer: &str) -> Result<Inbox, RuntimeError> {
        let path = Path::new(SHM).join(format!("{}{}", stem(graph, consumer), std::process::id()));
        // A word left by a killed process of the same pid (pids are reused) is stale.
        let _ = std::fs::remove_file(&path);
        let err = |e| RuntimeError::Inbox { what: path.display().to_string(), source: e };
        let word = Word::map(&path, Open::New).map_err(err)?;
        // After the word exists: a producer that sees the new count finds it.
        opening_count(graph, consumer).map_err(err)?.get().fetch_add(1, Ordering::AcqRel);
        Ok(Inbox { name: consumer.to_string(), path, word, spin: Duration::ZERO })
    }

    /// The same inbox, watching its word for up to `spin` (bounded by each wait's timeout)
    /// before it sleeps: a wake-up that comes meanwhile costs no futex call on either side.
    pub fn with_spin(mut self, spin: Duration) -> Inbox {
        self.spin = spin;
        self
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Sleeps until a doorbell rings or `timeout` passes; `f` gets the index of every input
    /// rung since the last call.
    pub(crate) fn wait(&self, timeout: Duration, mut f: impl FnMut(usize)) -> Result<(), RuntimeError> {
        let w = self.word.get();
        let mut bits = w.swap(0, Ordering::AcqRel) & !ASLEEP;
        if bits == 0 && !self.spin.is_zero() {
            let until = std::time::Instant::now() + self.spin.min(timeout);
            while w.load(Ordering::Acquire) == 0 && std::time::Instant::now() < until {
                std::hint::spin_loop();
            }
            bits = w.swap(0, Ordering::AcqRel) & !ASLEEP;
        }
        if bits == 0 && w.compare_exchange(0, ASLEEP, Ordering::AcqRel, Ordering::Acquire).is_ok() {
            let t = libc::timespec { tv_sec: timeout.as_secs() as libc::time_t, tv_nsec: timeout.subsec_nanos() as _ };
            if self.word.futex(libc::FUTEX_WAIT, ASLEEP, Some(&t)) != 0 {
                let e = std::io::Error::last_os_error();
                // Woken before sleeping (EAGAIN), timed out, or a signal: all ordinary.
                if !matches!(e.raw_os_error(), Some(libc::EAGAIN | libc::ETIMEDOUT | libc::EINTR)) {
                    return Err(RuntimeError::Inbox { what: self.path.display().to_string(), source: e });
                }
            }
            bits = w.swap(0, Ordering::AcqRel) & !ASLEEP;
        } else if bits == 0 {
            // News came between the two looks.
            bits = w.swap(0, Ordering::AcqRel) & !ASLEEP;
        }
        for id in 0..MAX_INPUTS {
            if bits & (1 << id) != 0 {
                f(id);
            }
        }
        Ok(())
    }
}

impl Drop for Inbox {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// A producer's bell on the inboxes of one consumer component, for one of its inputs.
pub struct Doorbell {
    stem: String,
    bit: u32,
    words: RefCell<Vec<Word>>,
    /// The subscriber count and the opening count the inboxes were last looked for at.
    looked_at: Cell<Option<(usize, u32)>>,
    /// The consumer's opening count (see the module).
    openings: Word,
}

impl Doorbell {
    /// A bell that wakes component `consumer` of `graph` for its input number `input`.
    pub fn new(graph: &Graph, consumer: &str, input: usize) -> Result<Doorbell, RuntimeError> {
        if input >= MAX_INPUTS {
            return Err(RuntimeError::TooManyInputs { consumer: consumer.to_string(), max: MAX_INPUTS });
        }
        let openings = opening_count(graph, consumer)
            .map_err(|e| RuntimeError::Inbox { what: format!("{}gen", stem(graph, consumer)), source: e })?;
        Ok(Doorbell {
            stem: stem(graph, consumer),
            bit: 1 << input,
            words: RefCell::new(Vec::new()),
            looked_at: Cell::new(None),
            openings,
        })
    }

    /// Rings every inbox of the consumer; looks for them again first when `subscribers` (of the
    /// service this bell goes with) or the consumer's opening count differs from the last look.
    pub fn ring(&self, subscribers: usize) {
        let now = (subscribers, self.openings.get().load(Ordering::Acquire));
        if self.looked_at.get() != Some(now) {
            self.look();
            self.looked_at.set(Some(now));
        }
        for w in self.words.borrow().iter() {
            if w.get().fetch_or(self.bit, Ordering::AcqRel) & ASLEEP != 0 {
                w.futex(libc::FUTEX_WAKE, 1, None);
            }
        }
    }

    fn look(&self) {
        let mut words = Vec::new();
        if let Ok(dir) = std::fs::read_dir(SHM) {
            for e in dir.flatten() {
                let name = e.file_name();
                let Some(pid) = name.to_str().and_then(|n| n.strip_prefix(self.stem.as_str())) else { continue };
                let alive = pid.parse::<libc::pid_t>().is_ok_and(|p| {
                    // SAFETY: signal 0 only checks that the process exists.
                    unsafe { libc::kill(p, 0) == 0 || *libc::__errno_location() == libc::EPERM }
                });
                if alive {
                    words.extend(Word::map(&e.path(), Open::Existing).ok());
                }
            }
        }
        *self.words.borrow_mut() = words;
    }
}

/// The inbox words of `graph` still in /dev/shm (of processes that were killed).
pub(crate) fn leftovers(graph: &Graph) -> Vec<PathBuf> {
    let stem = format!("{}inbox.", graph.prefix());
    std::fs::read_dir(SHM)
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_str().is_some_and(|n| n.starts_with(&stem)))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{serve, Wake, Wakeup};

    #[test]
    fn a_ring_before_the_wait_is_not_slept_through_and_bits_coalesce() {
        let g = Graph::unique();
        let inbox = Inbox::open(&g, "frame_transform").unwrap();
        let (a, b) =
            (Doorbell::new(&g, "frame_transform", 0).unwrap(), Doorbell::new(&g, "frame_transform", 3).unwrap());
        a.ring(1);
        a.ring(1);
        b.ring(1);
        let mut got = Vec::new();
        // Long timeout: a wait that slept through the bits would return none.
        inbox.wait(Duration::from_secs(30), |id| got.push(id)).unwrap();
        assert_eq!(got, [0, 3]);
        got.clear();
        inbox.wait(Duration::from_millis(20), |id| got.push(id)).unwrap();
        assert!(got.is_empty(), "nothing rung since: {got:?}");
    }

    /// Asleep, or watching its word (`with_spin`) when the ring comes: either way it is seen.
    #[test]
    fn a_sleeping_or_spinning_consumer_is_woken_by_another_thread() {
        for spin in [Duration::ZERO, Duration::from_millis(300)] {
            let g = Graph::unique();
            let inbox = Inbox::open(&g, "ik_solver").unwrap().with_spin(spin);
            let g2 = g.clone();
            let t = std::thread::spawn(move || {
                let bell = Doorbell::new(&g2, "ik_solver", 7).unwrap();
                std::thread::sleep(Duration::from_millis(100));
                bell.ring(1);
            });
            let mut got = Vec::new();
            while got.is_empty() {
                inbox.wait(Duration::from_secs(30), |id| got.push(id)).unwrap();
            }
            assert_eq!(got, [7], "spin {spin:?}");
            t.join().unwrap();
        }
    }

    #[test]
    fn a_bell_finds_an_inbox_opened_after_it() {
        let g = Graph::unique();
        let bell = Doorbell::new(&g, "admittance", 0).unwrap();
        bell.ring(0); // nobody there yet
        let inbox = Inbox::open(&g, "admittance").unwrap();
        // The same subscriber count, but the opening count moved: looked for again.
        bell.ring(0);
        let mut got = Vec::new();
        inbox.wait(Duration::from_secs(30), |id| got.push(id)).unwrap();
        assert_eq!(got, [0]);
        got.clear();
        bell.ring(1);
        inbox.wait(Duration::from_secs(30), |id| got.push(id)).unwrap();
        assert_eq!(got, [0]);
        let path = inbox.path.clone();
        drop(inbox);
        assert!(!path.exists(), "an inbox removes its word");
        // What is left for the graph's release is the opening count alone.
        let left = leftovers(&g);
        assert!(left.len() == 1 && left[0].extension().is_some_and(|e| e == "gen"), "{left:?}");
        let _ = std::fs::remove_file(&left[0]);
    }

    /// A consumer killed and restarted between two rings (the subscriber count the same before
    /// and after): its producer's next ring reaches the new process, by the opening count.
    #[test]
    fn a_restarted_consumer_is_rung_though_the_subscriber_count_is_unchanged() {
        let g = Graph::unique();
        let bell = Doorbell::new(&g, "sensor", 2).unwrap();
        let first = Inbox::open(&g, "sensor").unwrap();
        bell.ring(1);
        let mut got = Vec::new();
        first.wait(Duration::from_secs(30), |id| got.push(id)).unwrap();
        assert_eq!(got, [2]);
        // The first process "dies" without removing its word (as after SIGKILL); the new one's
        // word is a new file (here under the same pid, as a reused pid: the stale file is
        // replaced, while the bell still maps the old one). One subscriber before, one after.
        std::mem::forget(first);
        let second = Inbox::open(&g, "sensor").unwrap();
        bell.ring(1);
        got.clear();
        second.wait(Duration::from_secs(5), |id| got.push(id)).unwrap();
        assert_eq!(got, [2], "the restarted consumer was not rung");
        drop(second);
        for f in leftovers(&g) {
            let _ = std::fs::remove_file(f);
        }
    }

    #[test]
    fn the_inbox_loop_reports_data_deadlines_and_the_interval_as_a_wait_set_does() {
        let g = Graph::unique();
        let inbox = Inbox::open(&g, "actuator_bridge").unwrap();
        let bell = Doorbell::new(&g, "actuator_bridge", 1).unwrap();
        bell.ring(1);
        // Input 0 (inbox bit 1) with a 30 ms deadline, and a 10 ms interval.
        let inputs = [(Wakeup::Inbox(&inbox, 1), Some(Duration::from_millis(30)))];
        let mut seen = Vec::new();
        serve::<RuntimeError>(&g, &inputs, Some(Duration::from_millis(10)), |w| {
            seen.push(w);
            Ok(!seen.contains(&Wake::Missed(0)))
        })
        .unwrap();
        // The data, then ticks (however many this machine's timing allows), then the deadline
        // 30 ms after the data, reported once.
        assert_eq!(seen[0], Wake::Data(0), "{seen:?}");
        assert_eq!(seen.last(), Some(&Wake::Missed(0)), "{seen:?}");
        assert!(seen[1..seen.len() - 1].iter().all(|w| *w == Wake::Tick), "{seen:?}");
        // An inbox cannot be mixed with wait-set wake-ups.
        let path = std::env::temp_dir().join(format!("{}x.sock", g.prefix()));
        let sock = crate::DatagramSocket::bind(&path).unwrap();
        let mixed = [(Wakeup::Inbox(&inbox, 1), None), (Wakeup::Socket(&sock), None)];
        let r = serve::<RuntimeError>(&g, &mixed, None, |_| Ok(false));
        let _ = std::fs::remove_file(&path);
        assert!(matches!(r, Err(RuntimeError::InboxInWaitSet(_))), "{r:?}");
    }
}

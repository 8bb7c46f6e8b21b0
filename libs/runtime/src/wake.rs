//! The machine's floor for one cross-process wake-up: two processes (fork) pass a token back and
//! forth, and each round trip is two wake-ups. Three ways: a futex in shared memory (what the
//! inboxes cost at the bottom), a Unix datagram socket pair (what iceoryx2's default event is),
//! and a busy-wait on the shared word (no sleep at all: the cache line's trip between cores).
//! Used by `cabwipe bench` (the futex floor a hop is set against, in the same invocation) and by
//! `cargo run --release -p cabwipe-runtime --example wake_floor`.

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

/// How the token is passed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Way {
    Futex,
    Datagram,
    Spin,
}

/// The measured one-way latencies, sorted (ns), and both processes' CPU time per wake-up (s).
#[derive(Debug, Clone)]
pub struct WakeFloor {
    pub one_way_ns: Vec<u64>,
    pub cpu_s_per_wake: f64,
}

impl WakeFloor {
    /// The `p`-quantile (0–1) of the one-way latency, in µs.
    pub fn quantile_us(&self, p: f64) -> f64 {
        let v = &self.one_way_ns;
        if v.is_empty() {
            return f64::NAN;
        }
        v[((v.len() - 1) as f64 * p).round() as usize] as f64 / 1e3
    }
}

/// Pins the calling process to `cpus` (no-op for an empty set).
fn pin(cpus: &[usize]) {
    if cpus.is_empty() {
        return;
    }
    // SAFETY: a cpu_set_t we own, for this process.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for &c in cpus {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// The calling process's affinity now, to put back after the measurement.
fn affinity() -> Option<libc::cpu_set_t> {
    // SAFETY: a cpu_set_t we own, filled by the kernel.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        (libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut set) == 0).then_some(set)
    }
}

fn futex_wait(word: &AtomicU32, while_value: u32) {
    // SAFETY: FUTEX_WAIT on a u32 in shared memory that stays mapped for both processes.
    unsafe {
        libc::syscall(
            libc::SYS_futex,
            word.as_ptr(),
            libc::FUTEX_WAIT,
            while_value,
            std::ptr::null::<libc::timespec>(),
        );
    }
}

fn futex_wake(word: &AtomicU32) {
    // SAFETY: as above.
    unsafe {
        libc::syscall(libc::SYS_futex, word.as_ptr(), libc::FUTEX_WAKE, 1);
    }
}

/// CPU time (s) of this process and its reaped children (the echoing child, once waited for).
fn cpu_s() -> f64 {
    use crate::account::rusage_ns;
    (rusage_ns(libc::RUSAGE_SELF) + rusage_ns(libc::RUSAGE_CHILDREN)) as f64 * 1e-9
}

/// The child's side: pass the token back until told to stop. Only atomics and system calls (it
/// may be forked from a process with other threads).
fn echo(way: Way, word: &AtomicU32, fd: i32) {
    let mut b = [0u8; 1];
    loop {
        match way {
            Way::Futex | Way::Spin => {
                let mut v = word.load(Ordering::Acquire);
                while v == 0 {
                    if way == Way::Futex {
                        futex_wait(word, 0);
                    } else {
                        std::hint::spin_loop();
                    }
                    v = word.load(Ordering::Acquire);
                }
                if v == 2 {
                    return;
                }
                word.store(0, Ordering::Release);
                if way == Way::Futex {
                    futex_wake(word);
                }
            }
            Way::Datagram => {
                // SAFETY: one byte into our buffer / out of it, on our descriptor.
                let r = unsafe { libc::recv(fd, b.as_mut_ptr().cast(), 1, 0) };
                if r <= 0 || b[0] == 2 {
                    return;
                }
                unsafe { libc::send(fd, b.as_ptr().cast(), 1, 0) };
            }
        }
    }
}

/// One round trip from the parent's side.
fn round_trip(way: Way, word: &AtomicU32, fd: i32) {
    match way {
        Way::Futex | Way::Spin => {
            word.store(1, Ordering::Release);
            if way == Way::Futex {
                futex_wake(word);
            }
            while word.load(Ordering::Acquire) != 0 {
                if way == Way::Futex {
                    futex_wait(word, 1);
                } else {
                    std::hint::spin_loop();
                }
            }
        }
        Way::Datagram => {
            let mut b = [1u8; 1];
            // SAFETY: one byte out of / into our buffer, on our descriptor.
            unsafe {
                libc::send(fd, b.as_ptr().cast(), 1, 0);
                libc::recv(fd, b.as_mut_ptr().cast(), 1, 0);
            }
        }
    }
}

/// `n` round trips (after 1000 to warm up) between this process and a forked child, the parent
/// on `cpus.0` and the child on `cpus.1` (empty sets: where the scheduler puts them). Spin
/// needs two CPUs to make progress.
pub fn measure(way: Way, cpus: (&[usize], &[usize]), n: usize) -> std::io::Result<WakeFloor> {
    // The shared word: 0 the parent's turn, 1 the child's, 2 stop.
    // SAFETY: an anonymous shared mapping of one page, inherited by the child.
    let mem = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            4096,
            libc::PROT_READ | libc::PROT_WRITE,
            libc::MAP_SHARED | libc::MAP_ANONYMOUS,
            -1,
            0,
        )
    };
    if mem == libc::MAP_FAILED {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: the page is ours, aligned, and lives until both processes are done.
    let word: &AtomicU32 = unsafe { &*(mem as *const AtomicU32) };
    word.store(0, Ordering::SeqCst);
    let mut fds = [0; 2];
    // SAFETY: a socket pair into an array we own.
    if unsafe { libc::socketpair(libc::AF_UNIX, libc::SOCK_DGRAM, 0, fds.as_mut_ptr()) } != 0 {
        let e = std::io::Error::last_os_error();
        unsafe { libc::munmap(mem, 4096) };
        return Err(e);
    }
    let before = affinity();
    let mut lat = Vec::with_capacity(n);
    let cpu0 = cpu_s();
    // SAFETY: the child only runs `echo` (atomics and system calls) and _exits.
    let pid = unsafe { libc::fork() };
    if pid == 0 {
        pin(cpus.1);
        echo(way, word, fds[1]);
        // SAFETY: leave without running the parent's destructors.
        unsafe { libc::_exit(0) };
    }
    if pid > 0 {
        pin(cpus.0);
        for i in 0..n + 1000 {
            let t0 = Instant::now();
            round_trip(way, word, fds[0]);
            // The first thousand warm up (page faults, frequency).
            if i >= 1000 {
                lat.push(t0.elapsed().as_nanos() as u64 / 2);
            }
        }
        word.store(2, Ordering::Release);
        futex_wake(word);
        let b = [2u8; 1];
        // SAFETY: as above; then reaping our child.
        unsafe {
            libc::send(fds[0], b.as_ptr().cast(), 1, 0);
            libc::waitpid(pid, std::ptr::null_mut(), 0);
        }
    }
    let fork_error = (pid < 0).then(std::io::Error::last_os_error);
    // SAFETY: closing our descriptors and mapping; the affinity we had.
    unsafe {
        libc::close(fds[0]);
        libc::close(fds[1]);
        libc::munmap(mem, 4096);
        if let Some(set) = before {
            libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
        }
    }
    if let Some(e) = fork_error {
        return Err(e);
    }
    let cpu = cpu_s() - cpu0;
    lat.sort_unstable();
    Ok(WakeFloor { one_way_ns: lat, cpu_s_per_wake: cpu / (2 * (n + 1000)) as f64 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_round_trip_is_two_wake_ups_each_way_measured() {
        // Against the clock read around the whole measurement: the one-way times add up to at
        // most half the elapsed time of all round trips (the warm-up ones are not counted).
        for way in [Way::Futex, Way::Datagram] {
            let t0 = Instant::now();
            let w = measure(way, (&[], &[]), 2000).unwrap();
            let elapsed = t0.elapsed().as_nanos() as u64;
            assert_eq!(w.one_way_ns.len(), 2000);
            assert!(w.one_way_ns.windows(2).all(|p| p[0] <= p[1]));
            let sum: u64 = w.one_way_ns.iter().sum();
            assert!(2 * sum <= elapsed, "{way:?}: {sum} ns one way in {elapsed} ns");
            assert!(w.quantile_us(0.5) > 0.0 && w.quantile_us(0.5) <= w.quantile_us(0.99));
        }
    }
}

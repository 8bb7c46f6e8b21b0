//! The machine's floor for one cross-process wake-up: two processes (fork) pass a token back and
//! forth, and each round trip is two wake-ups. Three ways: a futex in shared memory (what a
//! semaphore-based event costs at the bottom), a Unix datagram socket pair (what iceoryx2's
//! default event is), and — across cores only — a busy-wait on the shared word (no sleep at
//! all: the cache line's trip between cores). Each both on one core and on two.
//! `cargo run --release -p cabwipe-runtime --example wake_floor [ROUND_TRIPS]`
//!
//! Prints one-way latency (half a round trip) p50 / p99 / p99.9 in µs, and the CPU time both
//! processes spent per wake-up.

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::Instant;

#[derive(Clone, Copy, PartialEq)]
enum Way {
    Futex,
    Datagram,
    Spin,
}

fn pin(cpu: usize) {
    // SAFETY: a cpu_set_t we own, for this process.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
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

fn cpu_s() -> f64 {
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    let mut total = 0.0;
    for who in [libc::RUSAGE_SELF, libc::RUSAGE_CHILDREN] {
        // SAFETY: getrusage into a struct we own.
        unsafe { libc::getrusage(who, &mut u) };
        total += u.ru_utime.tv_sec as f64 + u.ru_utime.tv_usec as f64 * 1e-6;
        total += u.ru_stime.tv_sec as f64 + u.ru_stime.tv_usec as f64 * 1e-6;
    }
    total
}

/// One-way latencies (ns) of `n` round trips, and the CPU time per wake-up (s).
fn run(way: Way, cpus: (usize, usize), n: usize) -> (Vec<u64>, f64) {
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
    assert_ne!(mem, libc::MAP_FAILED, "mmap");
    // SAFETY: the page is ours, aligned, and lives until both processes are done.
    let word: &AtomicU32 = unsafe { &*(mem as *const AtomicU32) };
    word.store(0, Ordering::SeqCst);
    let mut fds = [0; 2];
    // SAFETY: a socket pair into an array we own.
    assert_eq!(unsafe { libc::socketpair(libc::AF_UNIX, libc::SOCK_DGRAM, 0, fds.as_mut_ptr()) }, 0);
    let cpu0 = cpu_s();
    // SAFETY: fork in a single-threaded program; the child only runs the loop below and _exits.
    let pid = unsafe { libc::fork() };
    let mut b = [0u8; 1];
    if pid == 0 {
        pin(cpus.1);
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
                        break;
                    }
                    word.store(0, Ordering::Release);
                    if way == Way::Futex {
                        futex_wake(word);
                    }
                }
                Way::Datagram => {
                    // SAFETY: one byte into our buffer / out of it, on our descriptors.
                    let r = unsafe { libc::recv(fds[1], b.as_mut_ptr().cast(), 1, 0) };
                    if r <= 0 || b[0] == 2 {
                        break;
                    }
                    unsafe { libc::send(fds[1], b.as_ptr().cast(), 1, 0) };
                }
            }
        }
        // SAFETY: leave without running the parent's destructors.
        unsafe { libc::_exit(0) };
    }
    pin(cpus.0);
    let mut lat = Vec::with_capacity(n);
    for i in 0..n + 1000 {
        let t0 = Instant::now();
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
                b[0] = 1;
                // SAFETY: as in the child.
                unsafe {
                    libc::send(fds[0], b.as_ptr().cast(), 1, 0);
                    libc::recv(fds[0], b.as_mut_ptr().cast(), 1, 0);
                }
            }
        }
        // The first thousand warm up (page faults, frequency).
        if i >= 1000 {
            lat.push(t0.elapsed().as_nanos() as u64 / 2);
        }
    }
    match way {
        Way::Futex | Way::Spin => {
            word.store(2, Ordering::Release);
            futex_wake(word);
        }
        Way::Datagram => {
            b[0] = 2;
            // SAFETY: as above.
            unsafe { libc::send(fds[0], b.as_ptr().cast(), 1, 0) };
        }
    }
    // SAFETY: reaping our child; closing our descriptors and mapping.
    unsafe {
        libc::waitpid(pid, std::ptr::null_mut(), 0);
        libc::close(fds[0]);
        libc::close(fds[1]);
        libc::munmap(mem, 4096);
    }
    let cpu = cpu_s() - cpu0;
    lat.sort_unstable();
    (lat, cpu / (2 * (n + 1000)) as f64)
}

fn pct(v: &[u64], p: f64) -> f64 {
    v[((v.len() - 1) as f64 * p).round() as usize] as f64 / 1e3
}

fn main() {
    let n: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(50_000);
    println!("| wake-up | placement | p50 µs | p99 µs | p99.9 µs | CPU µs/wake |");
    println!("|---|---|---|---|---|---|");
    let cases = [
        (Way::Futex, (0, 0), "futex (shared memory)", "one core"),
        (Way::Futex, (0, 1), "futex (shared memory)", "two cores"),
        (Way::Datagram, (0, 0), "Unix datagram", "one core"),
        (Way::Datagram, (0, 1), "Unix datagram", "two cores"),
        (Way::Spin, (0, 1), "busy-wait (no sleep)", "two cores"),
    ];
    for (way, cpus, name, place) in cases {
        let (lat, cpu) = run(way, cpus, n);
        println!(
            "| {name} | {place} | {:.1} | {:.1} | {:.1} | {:.2} |",
            pct(&lat, 0.5),
            pct(&lat, 0.99),
            pct(&lat, 0.999),
            cpu * 1e6
        );
    }
}

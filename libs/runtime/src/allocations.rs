//! A counting global allocator, for the tests that hold the control path to no heap calls in
//! steady state (`libs/runtime/tests/allocations.rs`, `libs/lockstep/tests/allocations.rs`): a
//! test binary installs it with
//!
//! ```ignore
//! #[global_allocator]
//! static A: cabwipe_runtime::allocations::Counting = cabwipe_runtime::allocations::Counting;
//! ```
//!
//! and reads [`count`] around the code under test (only the calling thread's calls: the test
//! harness's other threads do not count). The `cabwipe` binary installs it too, and each
//! component reports [`total`] — the process's calls, all threads — in its account, from which
//! the launch summary gives its heap calls per cycle in steady state.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicU64, Ordering};

/// The process's heap calls under [`Counting`].
static TOTAL: AtomicU64 = AtomicU64::new(0);

thread_local! {
    // const-initialized: reading it never allocates.
    static ALLOCS: Cell<u64> = const { Cell::new(0) };
}

/// The system allocator, counting `alloc`, `alloc_zeroed` and `realloc` calls per thread and
/// for the whole process.
pub struct Counting;

fn bump() {
    ALLOCS.with(|c| c.set(c.get() + 1));
    TOTAL.fetch_add(1, Ordering::Relaxed);
}

// SAFETY: every call is passed to the system allocator unchanged; only two counters (one
// thread-local, one atomic; neither allocates) are added.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc(l) }
    }
    unsafe fn alloc_zeroed(&self, l: Layout) -> *mut u8 {
        bump();
        unsafe { System.alloc_zeroed(l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        bump();
        unsafe { System.realloc(p, l, n) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
}

/// Heap calls this thread has made so far (under [`Counting`]; 0 under any other allocator).
pub fn count() -> u64 {
    ALLOCS.with(|c| c.get())
}

/// Heap calls of the whole process so far (under [`Counting`]; 0 under any other allocator).
pub fn total() -> u64 {
    TOTAL.load(Ordering::Relaxed)
}

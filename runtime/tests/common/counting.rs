//! A counting global allocator for the no-allocation tests (`runtime/tests/no_alloc.rs`, and
//! the pump's in `cli/tests/no_alloc.rs`, which includes this file by its path): [`count`]
//! counts the allocations its closure makes on the calling thread.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;

static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    /// Set on the thread inside [`count`] only. The integrator has no threads of its own
    /// (faer runs with `Par::Seq`), so its allocations are all on this thread; the test
    /// harness's main thread allocates while the test thread runs (measured: 2 or 4 blocks
    /// of 48–608 bytes at a random moment), which counted with a process-wide flag made the
    /// test fail in about half the runs, at a random check.
    static COUNTING_HERE: Cell<bool> = const { Cell::new(false) };
}

/// Whether this allocation is on the counting thread (never allocates itself: a `const`
/// thread-local without a destructor).
fn counting() -> bool {
    COUNTING_HERE.try_with(Cell::get).unwrap_or(false)
}

// SAFETY: forwards to the system allocator; only counts.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if counting() {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// Counts allocations made by `f` on the calling thread (this test binary has a single
/// test function, so no other counting runs at the same time).
pub fn count<R>(f: impl FnOnce() -> R) -> (R, usize) {
    ALLOCATIONS.store(0, Ordering::SeqCst);
    COUNTING_HERE.with(|c| c.set(true));
    let r = f();
    COUNTING_HERE.with(|c| c.set(false));
    (r, ALLOCATIONS.load(Ordering::SeqCst))
}

//! An allocator that counts the bytes each thread holds, the oracle of the memory tests: a
//! test binary installs it with
//!
//! ```
//! #[global_allocator]
//! static COUNTING: cnn_testkit::counting::Counting = cnn_testkit::counting::Counting;
//!
//! fn main() {
//!     let (v, held) = cnn_testkit::counting::measured(|| vec![1u8; 1000]);
//!     assert!(held >= 1000 && v.len() == 1000);
//! }
//! ```
//!
//! and reads what a call held with [`measured`]. Counting is per thread, so a serial run is
//! measured alone while other tests run beside it.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting per thread the bytes held and the most held at once.
pub struct Counting;

thread_local! {
    static HELD: Cell<usize> = const { Cell::new(0) };
    static PEAK: Cell<usize> = const { Cell::new(0) };
}

fn held(delta: isize) {
    // A thread being torn down has no counters left; its frees are not ours to count.
    let _ = HELD.try_with(|h| {
        let now = h.get().saturating_add_signed(delta);
        h.set(now);
        let _ = PEAK.try_with(|p| p.set(p.get().max(now)));
    });
}

// SAFETY: every call is passed on to `System` unchanged; the counters are thread-local
// cells with constant initialisers, so counting allocates nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            held(layout.size() as isize);
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s. (The default would write the zeros
        // itself, touching pages that the system's calloc leaves untouched until used.)
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            held(layout.size() as isize);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.dealloc(ptr, layout) };
        held(-(layout.size() as isize));
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            // Counted as a new buffer beside the old, then the old one freed: the most a
            // reallocation can hold at once.
            held(new_size as isize);
            held(-(layout.size() as isize));
        }
        p
    }
}

/// Runs `f`, returning its value and the most bytes this thread held meanwhile beyond what
/// it held before.
pub fn measured<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = HELD.with(Cell::get);
    PEAK.with(|p| p.set(before));
    let r = f();
    (r, PEAK.with(Cell::get) - before)
}

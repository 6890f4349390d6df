//! What a run will take, measured: an allocator that counts the bytes the process holds, and
//! the bytes a pixel a program takes, from runs on two small images.
#![allow(unsafe_code)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicU64, Ordering::Relaxed};

/// The system allocator, counting the bytes held and the most held at once.
struct Counting;

static HELD: AtomicU64 = AtomicU64::new(0);
static PEAK: AtomicU64 = AtomicU64::new(0);

fn grow(bytes: usize) {
    let now = HELD.fetch_add(bytes as u64, Relaxed) + bytes as u64;
    PEAK.fetch_max(now, Relaxed);
}

fn shrink(bytes: usize) {
    HELD.fetch_sub(bytes as u64, Relaxed);
}

// SAFETY: every call is passed on to `System` unchanged; counting touches only atomics.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s. (The default would write the zeros
        // itself, touching pages that the system's calloc leaves untouched until used.)
        let p = unsafe { System.alloc_zeroed(layout) };
        if !p.is_null() {
            grow(layout.size());
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: the caller's contract is `System`'s.
        unsafe { System.dealloc(ptr, layout) };
        shrink(layout.size());
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // SAFETY: the caller's contract is `System`'s.
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            // The new buffer beside the old for a moment: the most a reallocation holds.
            grow(new_size);
            shrink(layout.size());
        }
        p
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// What a run on the whole image will take.
pub struct Need {
    /// Bytes: what is held now, and the run's peak above it.
    pub total: u64,
    /// The run's bytes a pixel.
    pub per_pixel: f64,
}

/// The most bytes `run(n)` holds above what was held before it.
fn peak_of(run: &mut impl FnMut(usize), n: usize) -> u64 {
    let before = HELD.load(Relaxed);
    PEAK.store(before, Relaxed);
    run(n);
    PEAK.load(Relaxed).saturating_sub(before)
}

/// The bytes a run on `rows × cols` pixels will hold, from `run(n)` (the same program on an
/// n × n image) at two sizes: a run's buffers are a fixed part plus so many bytes a pixel.
/// Rows and borders make the figure a little high for a large image, never low.
pub fn need(rows: usize, cols: usize, mut run: impl FnMut(usize)) -> Need {
    let (small, large) = (32, 64);
    let a = peak_of(&mut run, small);
    let b = peak_of(&mut run, large);
    let per_pixel = b.saturating_sub(a) as f64 / (large * large - small * small) as f64;
    let fixed = (a as f64 - per_pixel * (small * small) as f64).max(0.0);
    let run_bytes = fixed + per_pixel * (rows * cols) as f64;
    Need {
        total: HELD.load(Relaxed) + run_bytes as u64,
        per_pixel,
    }
}

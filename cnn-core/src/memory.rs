//! Bounds in bytes on what a run may allocate as it works.
//!
//! A search or a simulation that keeps what it has done (configurations, open lists,
//! trajectories) grows with the work, not with its input. Such a run takes a
//! [`MemoryLimit`] and charges a [`MemoryBudget`] where it allocates, before it allocates:
//! when a charge would pass the limit, the run ends with an outcome that says so, and the
//! allocation is never made. Nothing aborts for want of memory, whatever the other limits
//! (ticks, nodes, steps) are.
//!
//! ```
//! use cnn_core::{MemoryBudget, MemoryLimit};
//! let limit: MemoryLimit = "1.5 GiB".parse()?;
//! assert_eq!(limit.get(), 3 << 29);
//! assert_eq!(limit.to_string(), "1.5 GiB");
//!
//! let mut budget = MemoryBudget::new(MemoryLimit::bytes(1000));
//! budget.charge(600, "configurations")?;
//! let full = budget.charge(600, "configurations").unwrap_err();
//! assert_eq!((full.used, full.wanted), (600, 600));
//! budget.release(600);
//! assert_eq!((budget.used(), budget.peak()), (0, 600));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt;
use std::str::FromStr;

/// The most bytes a run may hold in the structures that grow with its work.
///
/// The default is [`MemoryLimit::DEFAULT`], 2 GiB: a fixed figure, so that a run ends the
/// same way on every machine, and small enough to leave room beside it on a laptop. Parse
/// one from text such as `"512M"`, `"2 GiB"`, `"1.5G"` or `"1000000"` (bytes); the units are
/// binary (K = 1024).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct MemoryLimit(u64);

impl MemoryLimit {
    /// 2 GiB.
    pub const DEFAULT: MemoryLimit = MemoryLimit(2 << 30);

    /// A limit of `bytes` bytes.
    pub const fn bytes(bytes: u64) -> Self {
        MemoryLimit(bytes)
    }

    /// A limit of `mib` MiB (saturating).
    pub const fn mib(mib: u64) -> Self {
        MemoryLimit(mib.saturating_mul(1 << 20))
    }

    /// A limit of `gib` GiB (saturating).
    pub const fn gib(gib: u64) -> Self {
        MemoryLimit(gib.saturating_mul(1 << 30))
    }

    /// The limit in bytes.
    pub const fn get(self) -> u64 {
        self.0
    }

    /// What is left of the limit once `bytes` are taken (zero if they pass it).
    pub const fn less(self, bytes: u64) -> Self {
        MemoryLimit(self.0.saturating_sub(bytes))
    }
}

impl Default for MemoryLimit {
    fn default() -> Self {
        MemoryLimit::DEFAULT
    }
}

const UNITS: [(&str, u32); 5] = [("B", 0), ("KiB", 10), ("MiB", 20), ("GiB", 30), ("TiB", 40)];

impl fmt::Display for MemoryLimit {
    /// The largest unit the figure reaches, with at most two decimals (exact when they
    /// suffice): `2 GiB`, `1.5 GiB`, `1000 B`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let bytes = self.0;
        let (name, shift) = UNITS
            .iter()
            .rev()
            .copied()
            .find(|&(_, s)| bytes >> s > 0)
            .unwrap_or(UNITS[0]);
        if shift == 0 {
            return write!(f, "{bytes} B");
        }
        let value = bytes as f64 / (1u64 << shift) as f64;
        let text = format!("{value:.2}");
        let text = text.trim_end_matches('0').trim_end_matches('.');
        write!(f, "{text} {name}")
    }
}

/// Bytes written as [`MemoryLimit`] writes them (`1.5 GiB`), for messages.
pub fn show_bytes(bytes: u64) -> String {
    MemoryLimit(bytes).to_string()
}

/// Text that is not a memory limit.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{text:?} is not a memory size ({reason}); write bytes, or a number with K, M, G or T")]
pub struct ParseMemoryLimitError {
    /// The text given.
    pub text: String,
    /// What is wrong with it.
    pub reason: &'static str,
}

impl FromStr for MemoryLimit {
    type Err = ParseMemoryLimitError;

    /// A number (decimals allowed), then optionally a unit `K`, `M`, `G` or `T` (any case,
    /// with or without `iB` or `B`, all binary) or `B`; spaces between are allowed.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let fail = |reason| ParseMemoryLimitError {
            text: text.to_string(),
            reason,
        };
        let t = text.trim();
        let split = t
            .find(|c: char| !(c.is_ascii_digit() || c == '.'))
            .unwrap_or(t.len());
        let (number, unit) = t.split_at(split);
        if number.is_empty() {
            return Err(fail("it does not start with a number"));
        }
        let shift = match unit.trim().to_ascii_lowercase().as_str() {
            "" | "b" => 0,
            "k" | "kb" | "kib" => 10,
            "m" | "mb" | "mib" => 20,
            "g" | "gb" | "gib" => 30,
            "t" | "tb" | "tib" => 40,
            _ => return Err(fail("unknown unit")),
        };
        let bytes = match number.parse::<u64>() {
            Ok(whole) => whole.checked_mul(1 << shift),
            Err(_) => {
                let value: f64 = number.parse().map_err(|_| fail("not a number"))?;
                let bytes = (value * (1u64 << shift) as f64).round();
                (bytes < u64::MAX as f64).then_some(bytes as u64)
            }
        };
        bytes.map(MemoryLimit).ok_or_else(|| fail("too large"))
    }
}

/// A charge that would pass the limit, and was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "the memory limit of {limit} is reached: {what} hold {used_text} and need {wanted_text} more",
    used_text = show_bytes(*used),
    wanted_text = show_bytes(*wanted)
)]
pub struct MemoryExceeded {
    /// What the charge was for (for example "LaCAM's configurations").
    pub what: &'static str,
    /// Bytes held when the charge was made.
    pub used: u64,
    /// Bytes the charge asked for.
    pub wanted: u64,
    /// The limit.
    pub limit: MemoryLimit,
}

/// The bytes a run holds against its [`MemoryLimit`], charged where they are allocated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MemoryBudget {
    limit: MemoryLimit,
    used: u64,
    peak: u64,
}

impl MemoryBudget {
    /// Nothing held yet, against `limit`.
    pub fn new(limit: MemoryLimit) -> Self {
        MemoryBudget {
            limit,
            used: 0,
            peak: 0,
        }
    }

    /// Takes `bytes` more for `what`, or refuses them (holding nothing more) when they would
    /// pass the limit.
    ///
    /// # Errors
    /// [`MemoryExceeded`], naming `what`, the bytes held and the bytes asked for.
    pub fn charge(&mut self, bytes: usize, what: &'static str) -> Result<(), MemoryExceeded> {
        let wanted = bytes as u64;
        match self.used.checked_add(wanted) {
            Some(total) if total <= self.limit.0 => {
                self.used = total;
                self.peak = self.peak.max(total);
                Ok(())
            }
            _ => Err(MemoryExceeded {
                what,
                used: self.used,
                wanted,
                limit: self.limit,
            }),
        }
    }

    /// Gives back `bytes` that were charged and are freed.
    pub fn release(&mut self, bytes: usize) {
        self.used = self.used.saturating_sub(bytes as u64);
    }

    /// Bytes held now.
    pub fn used(&self) -> u64 {
        self.used
    }

    /// The most bytes held at once.
    pub fn peak(&self) -> u64 {
        self.peak
    }

    /// The limit.
    pub fn limit(&self) -> MemoryLimit {
        self.limit
    }

    /// Makes room in `v` for one more element, charging its growth: the new buffer is
    /// charged while the old one is still held (a reallocation holds both for a moment),
    /// then the old one is released.
    ///
    /// # Errors
    /// [`MemoryExceeded`] when the larger buffer would pass the limit; `v` is unchanged.
    pub fn reserve_one<T>(
        &mut self,
        v: &mut Vec<T>,
        what: &'static str,
    ) -> Result<(), MemoryExceeded> {
        if v.len() < v.capacity() {
            return Ok(());
        }
        let size = std::mem::size_of::<T>();
        let old = v.capacity();
        let new = (old * 2).max(8);
        self.charge(new * size, what)?;
        v.reserve_exact(new - v.len());
        self.release(old * size);
        // The allocator may have given more than was asked for; charge what `v` holds.
        let extra = (v.capacity() - new) * size;
        if extra > 0 {
            self.charge(extra, what)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn limits_parse_in_binary_units_and_print_back() {
        for (text, bytes) in [
            ("0", 0),
            ("1000000", 1_000_000),
            ("512M", 512 << 20),
            ("512 MiB", 512 << 20),
            ("2g", 2 << 30),
            ("2GB", 2 << 30),
            ("1.5G", 3 << 29),
            ("4k", 4096),
            (" 1T ", 1 << 40),
            ("100B", 100),
        ] {
            assert_eq!(
                text.parse::<MemoryLimit>(),
                Ok(MemoryLimit::bytes(bytes)),
                "{text}"
            );
        }
        for (bytes, shown) in [
            (0, "0 B"),
            (1000, "1000 B"),
            (2 << 30, "2 GiB"),
            (3 << 29, "1.5 GiB"),
            ((1 << 20) + 1, "1 MiB"),
            (1_000_000, "976.56 KiB"),
        ] {
            assert_eq!(MemoryLimit::bytes(bytes).to_string(), shown);
        }
        for bad in ["", "G", "2X", "1.2.3G", "-1G", "99999999999T"] {
            let e = bad.parse::<MemoryLimit>().unwrap_err();
            assert_eq!(e.text, bad);
            assert!(e.to_string().contains(&format!("{bad:?}")), "{e}");
        }
    }

    #[test]
    fn a_budget_refuses_what_passes_the_limit_and_keeps_its_count() {
        let mut b = MemoryBudget::new(MemoryLimit::bytes(100));
        assert!(b.charge(100, "x").is_ok());
        let e = b.charge(1, "the frames").unwrap_err();
        assert_eq!(
            (e.used, e.wanted, e.limit),
            (100, 1, MemoryLimit::bytes(100))
        );
        assert!(e.to_string().contains("the frames hold 100 B"), "{e}");
        assert_eq!(b.used(), 100);
        b.release(60);
        assert_eq!((b.used(), b.peak()), (40, 100));
        assert!(b.charge(usize::MAX, "x").is_err());
    }

    #[test]
    fn a_vector_grows_only_within_the_budget() {
        let mut b = MemoryBudget::new(MemoryLimit::bytes(1000));
        let mut v: Vec<u64> = Vec::new();
        let mut pushed = 0;
        while b.reserve_one(&mut v, "v").is_ok() {
            v.push(1);
            pushed += 1;
            assert_eq!(b.used(), (v.capacity() * 8) as u64);
        }
        // 8, 16, 32, 64 elements fit (512 B); growing to 128 (1 KiB) would not.
        assert_eq!(pushed, 64);
        assert!(b.peak() <= 1000);
    }
}

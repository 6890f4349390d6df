//! A layer's bias map kept as a table of its distinct values where it has few of them.

use crate::cell::Real;
use std::collections::HashMap;
use std::collections::hash_map::Entry;

/// The bias `B ⊛ u + z` of every cell of a layer, for the sparse integrators, which read it
/// a cell at a time.
///
/// An image through a small control template takes few distinct values: a binary image
/// through HOLE's centre-only `B` takes two, an 8-bit one at most 256, a binary one through
/// a 5 × 5 `B` at most as many as the template's sums of weights. When there are at most
/// 65 536, the map is kept as those values and a `u16` index a cell, 2 bytes a cell where the
/// values themselves take 8 (`f64`); else as it is. Either way a cell reads back its own
/// value, bit for bit.
#[derive(Debug, Clone)]
pub(super) enum Biases<T> {
    /// A value a cell.
    Each(Vec<T>),
    /// The distinct values, and each cell's index among them.
    Table { values: Vec<T>, index: Vec<u16> },
}

impl<T: Real> Biases<T> {
    /// The map `bias`, as a table when its distinct values fit one.
    pub(super) fn new(bias: Vec<T>) -> Self {
        let mut values: Vec<T> = Vec::new();
        let mut seen: HashMap<u64, u16> = HashMap::new();
        let mut index = Vec::with_capacity(bias.len());
        // Neighbouring cells mostly share a value: the last one found is tried first.
        let mut last: Option<(u64, u16)> = None;
        for &b in &bias {
            // Bit patterns, not values: -0.0 and 0.0 stay apart, and each cell gets back
            // exactly its own. `to_f64` is exact for the crate's reals.
            let key = b.to_f64().to_bits();
            let i = match last {
                Some((k, i)) if k == key => i,
                _ => {
                    let i = match seen.entry(key) {
                        Entry::Occupied(known) => *known.get(),
                        Entry::Vacant(new) => {
                            let Ok(i) = u16::try_from(values.len()) else {
                                return Biases::Each(bias);
                            };
                            values.push(b);
                            *new.insert(i)
                        }
                    };
                    last = Some((key, i));
                    i
                }
            };
            index.push(i);
        }
        Biases::Table { values, index }
    }

    /// Cell `cell`'s bias.
    #[inline(always)]
    pub(super) fn get(&self, cell: usize) -> T {
        match self {
            Biases::Each(bias) => bias[cell],
            Biases::Table { values, index } => values[usize::from(index[cell])],
        }
    }

    /// Bytes a cell: 8 or 4 for a value (`f64`, `f32`), 2 for a table's index.
    #[cfg(test)]
    fn cell_bytes(&self) -> usize {
        match self {
            Biases::Each(_) => std::mem::size_of::<T>(),
            Biases::Table { .. } => 2,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Biases;

    #[test]
    fn few_values_become_a_table_that_gives_each_cell_its_own() {
        let bias: Vec<f64> = (0..10_000)
            .map(|i| [3.0, -1.0, 0.0, -0.0, 0.1 + 0.2][i * 7 % 5])
            .collect();
        let biases = Biases::new(bias.clone());
        assert_eq!(biases.cell_bytes(), 2);
        for (cell, b) in bias.iter().enumerate() {
            assert_eq!(biases.get(cell).to_bits(), b.to_bits(), "cell {cell}");
        }
    }

    #[test]
    fn more_values_than_an_index_holds_stay_as_they_are() {
        let bias: Vec<f32> = (0..70_000).map(|i| i as f32 * 0.5).collect();
        let biases = Biases::new(bias.clone());
        assert_eq!(biases.cell_bytes(), 4);
        for (cell, b) in bias.iter().enumerate() {
            assert_eq!(biases.get(cell), *b);
        }
        // Exactly 65 536 distinct values still fit.
        let bias: Vec<f64> = (0..65_536).map(f64::from).collect();
        assert_eq!(Biases::new(bias).cell_bytes(), 2);
    }
}

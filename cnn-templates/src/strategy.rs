//! [proptest](https://docs.rs/proptest) strategies for the automata of this crate (the
//! `proptest` feature): Life-like rules, Generations rules and elementary rules.
//!
//! ```
//! use cnn_templates::strategy::life_like;
//! use proptest::prelude::*;
//! proptest!(|(rule in life_like())| {
//!     let again = cnn_templates::LifeLike::parse(&rule.notation()).unwrap();
//!     prop_assert_eq!(again, rule);
//! });
//! ```

use crate::automata::{Elementary, Generations, LifeLike};
use proptest::prelude::*;

/// Any Life-like rule: birth and survival masks over 0–8 neighbours, all 2¹⁸ of them.
pub fn life_like() -> impl Strategy<Value = LifeLike> {
    (0u16..512, 0u16..512).prop_map(|(b, s)| LifeLike::from_masks(b, s))
}

/// A Life-like rule without birth on 0 neighbours (no B0), so that empty space stays empty,
/// as on a bounded lattice with a dead boundary.
pub fn life_like_without_b0() -> impl Strategy<Value = LifeLike> {
    (0u16..256, 0u16..512).prop_map(|(b, s)| LifeLike::from_masks(b << 1, s))
}

/// A Generations rule: a Life-like rule with `C` states, `C` drawn from `states` (2 ≤ C ≤ 255).
pub fn generations(states: std::ops::RangeInclusive<u8>) -> impl Strategy<Value = Generations> {
    let states = (*states.start()).max(2)..=(*states.end()).max(2);
    // Every such rule parses: the filter never rejects.
    (life_like(), states).prop_filter_map("a Generations rule", |(life, c)| {
        Generations::parse(&format!("{}/C{c}", life.notation())).ok()
    })
}

/// Any of the 256 elementary (Wolfram) rules.
pub fn elementary() -> impl Strategy<Value = Elementary> {
    any::<u8>().prop_filter_map("an elementary rule", |n| Elementary::new(n).ok())
}

//! Cellular-automaton rules as data: Life-like (outer-totalistic) rules in B/S notation,
//! Generations rules, and Wolfram's elementary rules. They run on `cnn-core`'s schedules.

use cnn_core::{CoreError, LocalRule, Moore, Offsets, RowWindow, Window};

/// Why a rule string could not be read. Positions are 1-based character positions.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("rule {rule:?}, position {position}: {problem}")]
pub struct RuleError {
    /// The whole rule string.
    pub rule: String,
    /// Where the problem is.
    pub position: usize,
    /// What is wrong there.
    pub problem: String,
}

fn rule_error(rule: &str, position: usize, problem: impl Into<String>) -> RuleError {
    RuleError {
        rule: rule.to_string(),
        position,
        problem: problem.into(),
    }
}

/// Reads a list of neighbour counts `0`–`8` into a bit mask.
fn counts(rule: &str, part: &str, start: usize) -> Result<u16, RuleError> {
    let mut mask = 0u16;
    for (k, c) in part.chars().enumerate() {
        match c.to_digit(10) {
            Some(d) if d <= 8 => mask |= 1 << d,
            _ => {
                return Err(rule_error(
                    rule,
                    start + k,
                    format!("{c:?} is not a neighbour count 0-8"),
                ));
            }
        }
    }
    Ok(mask)
}

/// A Life-like rule on the Moore neighbourhood: a dead cell is born with `n` live neighbours
/// when bit `n` of `birth` is set, a live cell survives when bit `n` of `survive` is set.
///
/// Cells are `u8`: 0 dead, 1 alive.
///
/// ```
/// let life = cnn_templates::LifeLike::parse("B3/S23")?;
/// assert_eq!(life, cnn_templates::LifeLike::parse("23/3")?); // the old S/B form
/// assert_eq!(life.notation(), "B3/S23");
/// # Ok::<(), cnn_templates::RuleError>(())
/// ```
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LifeLike {
    birth: u16,
    survive: u16,
    offsets: Offsets,
}

impl LifeLike {
    /// Conway's Life, B3/S23.
    pub fn conway() -> Self {
        Self::from_masks(1 << 3, (1 << 2) | (1 << 3))
    }

    /// A rule from its birth and survival masks (bit n for n neighbours; bits above 8 are
    /// ignored).
    pub fn from_masks(birth: u16, survive: u16) -> Self {
        let offsets = Offsets::moore_3x3();
        LifeLike {
            birth: birth & 0x1ff,
            survive: survive & 0x1ff,
            offsets,
        }
    }

    /// The birth mask: bit n set when a dead cell with n live neighbours is born.
    pub fn birth_mask(&self) -> u16 {
        self.birth
    }

    /// The survival mask: bit n set when a live cell with n live neighbours survives.
    pub fn survive_mask(&self) -> u16 {
        self.survive
    }

    /// Reads `B3/S23` (any case, also `B3S23` and `B36/S23`), or the older `S/B` form `23/3`.
    ///
    /// # Errors
    /// [`RuleError`] naming the bad character and its position.
    pub fn parse(text: &str) -> Result<Self, RuleError> {
        let t = text.trim();
        let upper = t.to_ascii_uppercase();
        if upper.starts_with('B') {
            let slash = upper.find(['/', 'S']).unwrap_or(upper.len());
            let b = counts(t, &t[1..slash], 2)?;
            let rest = upper[slash..].strip_prefix('/').unwrap_or(&upper[slash..]);
            let offset = t.len() - rest.len();
            let s = match rest.strip_prefix('S') {
                Some(_) => counts(t, &t[offset + 1..], offset + 2)?,
                None if rest.is_empty() => 0,
                None => {
                    return Err(rule_error(
                        t,
                        offset + 1,
                        format!(
                            "expected 'S', found {:?}",
                            rest.chars().next().unwrap_or(' ')
                        ),
                    ));
                }
            };
            return Ok(Self::from_masks(b, s));
        }
        // S/B: survival counts, a slash, birth counts.
        let Some((s, _)) = upper.split_once('/') else {
            let bad = upper
                .chars()
                .position(|c| !c.is_ascii_digit())
                .unwrap_or(upper.len());
            return Err(rule_error(
                t,
                bad + 1,
                "expected B…/S… or S/B notation with a '/'",
            ));
        };
        let survive = counts(t, &t[..s.len()], 1)?;
        let birth = counts(t, &t[s.len() + 1..], s.len() + 2)?;
        Ok(Self::from_masks(birth, survive))
    }

    /// The rule in B/S notation.
    pub fn notation(&self) -> String {
        let digits = |m: u16| {
            (0..=8)
                .filter(|n| m & (1 << n) != 0)
                .map(|n| char::from(b'0' + n as u8))
                .collect::<String>()
        };
        format!("B{}/S{}", digits(self.birth), digits(self.survive))
    }

    /// The next state of a cell that is `alive` with `n` live neighbours (`false` for `n > 8`).
    #[inline]
    pub fn apply(&self, alive: bool, n: u32) -> bool {
        let mask = if alive { self.survive } else { self.birth };
        n <= 8 && (mask >> n) & 1 == 1
    }
}

impl LocalRule<u8> for LifeLike {
    fn neighbourhood(&self) -> &Offsets {
        &self.offsets
    }

    fn next(&self, current: u8, window: &Window<'_, u8>) -> u8 {
        let total: u32 = window.iter().map(|c| u32::from(c == 1)).sum();
        let alive = current == 1;
        u8::from(self.apply(alive, total - u32::from(alive)))
    }

    fn next_row(&self, current: &[u8], window: &RowWindow<'_, u8>, out: &mut [u8]) {
        // Sum the nine taps (centre included) over the row, then one table look-up per cell.
        out.fill(0);
        for k in 0..window.taps() {
            for (o, &s) in out.iter_mut().zip(window.tap(k)) {
                *o += s & 1;
            }
        }
        let mut table = [0u8; 20];
        for total in 0..10u32 {
            table[total as usize] = u8::from(total <= 8 && self.apply(false, total));
            table[10 + total as usize] = u8::from(total >= 1 && self.apply(true, total - 1));
        }
        for (o, &c) in out.iter_mut().zip(current) {
            *o = table[usize::from(c & 1) * 10 + usize::from(*o)];
        }
    }

    fn source_is_identity(&self) -> bool {
        true
    }

    fn check_state(&self, cell: u8) -> Result<(), String> {
        binary(cell)
    }
}

/// Life and the elementary rules have two states.
fn binary(cell: u8) -> Result<(), String> {
    if cell <= 1 {
        Ok(())
    } else {
        Err("0 or 1".to_string())
    }
}

/// A Generations rule `B…/S…/C…` (Brian's Brain is `B2/S/C3`): state 0 is dead, 1 alive, and
/// 2 … C−1 are dying states that count as dead neighbours and age by one each step.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Generations {
    life: LifeLike,
    states: u8,
}

impl Generations {
    /// Reads `B2/S/C3`.
    ///
    /// # Errors
    /// [`RuleError`] naming the position of the problem.
    pub fn parse(text: &str) -> Result<Self, RuleError> {
        let t = text.trim();
        let upper = t.to_ascii_uppercase();
        let c = upper.rfind("/C").ok_or_else(|| {
            rule_error(
                t,
                t.len() + 1,
                "expected /C followed by the number of states",
            )
        })?;
        let life = LifeLike::parse(&t[..c])?;
        let n = &t[c + 2..];
        let states: u8 = n
            .parse()
            .ok()
            .filter(|&s: &u8| (2..=255).contains(&s))
            .ok_or_else(|| {
                rule_error(
                    t,
                    c + 3,
                    format!("{n:?} is not a number of states from 2 to 255"),
                )
            })?;
        Ok(Generations { life, states })
    }

    /// The number of states C.
    pub fn states(&self) -> u8 {
        self.states
    }

    /// The birth and survival rule of the live cells.
    pub fn life(&self) -> &LifeLike {
        &self.life
    }

    /// The rule in B/S/C notation.
    pub fn notation(&self) -> String {
        format!("{}/C{}", self.life.notation(), self.states)
    }
}

impl LocalRule<u8> for Generations {
    fn neighbourhood(&self) -> &Offsets {
        &self.life.offsets
    }

    fn next(&self, current: u8, window: &Window<'_, u8>) -> u8 {
        let total: u32 = window.iter().map(|c| u32::from(c == 1)).sum();
        match current {
            0 => u8::from(self.life.apply(false, total)),
            1 => {
                if self.life.apply(true, total - 1) {
                    1
                } else if self.states > 2 {
                    2
                } else {
                    0
                }
            }
            k if k + 1 < self.states => k + 1,
            _ => 0,
        }
    }

    fn source_is_identity(&self) -> bool {
        true
    }

    fn check_state(&self, cell: u8) -> Result<(), String> {
        if cell < self.states {
            Ok(())
        } else {
            Err(format!("0 to {}", self.states - 1))
        }
    }
}

/// A rule read from text: Life-like or Generations.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Rule {
    /// B/S.
    Life(LifeLike),
    /// B/S/C.
    Generations(Generations),
}

impl Rule {
    /// Reads either notation.
    ///
    /// # Errors
    /// [`RuleError`].
    pub fn parse(text: &str) -> Result<Self, RuleError> {
        if text.to_ascii_uppercase().contains("/C") {
            Generations::parse(text).map(Rule::Generations)
        } else {
            LifeLike::parse(text).map(Rule::Life)
        }
    }

    /// The rule's notation.
    pub fn notation(&self) -> String {
        match self {
            Rule::Life(l) => l.notation(),
            Rule::Generations(g) => g.notation(),
        }
    }

    /// The number of cell states (2 for Life-like rules).
    pub fn states(&self) -> u8 {
        match self {
            Rule::Life(_) => 2,
            Rule::Generations(g) => g.states(),
        }
    }
}

impl LocalRule<u8> for Rule {
    fn neighbourhood(&self) -> &Offsets {
        match self {
            Rule::Life(l) => l.neighbourhood(),
            Rule::Generations(g) => g.neighbourhood(),
        }
    }
    fn next(&self, current: u8, window: &Window<'_, u8>) -> u8 {
        match self {
            Rule::Life(l) => l.next(current, window),
            Rule::Generations(g) => g.next(current, window),
        }
    }
    fn next_row(&self, current: &[u8], window: &RowWindow<'_, u8>, out: &mut [u8]) {
        match self {
            Rule::Life(l) => l.next_row(current, window, out),
            Rule::Generations(g) => g.next_row(current, window, out),
        }
    }
    fn source_is_identity(&self) -> bool {
        true
    }
    fn check_state(&self, cell: u8) -> Result<(), String> {
        match self {
            Rule::Life(l) => l.check_state(cell),
            Rule::Generations(g) => g.check_state(cell),
        }
    }
}

/// Wolfram's elementary rule `number` (0–255) on a 1-D lattice of `u8` cells (0 or 1): the
/// new cell is bit `4·left + 2·centre + right` of the number.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Elementary {
    number: u8,
    offsets: Offsets,
}

impl Elementary {
    /// Rule `number`.
    ///
    /// # Errors
    /// Never for a `u8`; the neighbourhood is built here.
    pub fn new(number: u8) -> Result<Self, CoreError> {
        Ok(Elementary {
            number,
            offsets: Moore(1).offsets(1)?,
        })
    }

    /// The Wolfram number.
    pub fn number(&self) -> u8 {
        self.number
    }
}

impl LocalRule<u8> for Elementary {
    fn neighbourhood(&self) -> &Offsets {
        &self.offsets
    }
    fn next(&self, _: u8, w: &Window<'_, u8>) -> u8 {
        let index = ((w.get(0) & 1) << 2) | ((w.get(1) & 1) << 1) | (w.get(2) & 1);
        (self.number >> index) & 1
    }
    fn source_is_identity(&self) -> bool {
        true
    }
    fn check_state(&self, cell: u8) -> Result<(), String> {
        binary(cell)
    }
}

//! The wavefront integrator: a Chua–Yang network integrated in continuous time over the
//! cells that can still change, the others advanced in closed form.
//!
//! A cell whose output is saturated (`|x| ≥ 1`) and whose neighbours' outputs hold still
//! obeys `dx/dt = −x + c` with a constant `c = A ⊛ y + w`. When `c` lies beyond the
//! threshold on the same side as `x` (`sign(x)·c ≥ 1`), the state relaxes towards `c`
//! without ever leaving saturation, so its output never changes: the cell sleeps. Its state
//! is then known in closed form for the integrator's own map, `x_n − c = R^n·(x_0 − c)` with
//! `R = 1 − h + h²/2 − h³/6 + h⁴/24` for RK4 (`1 − h` for Euler), and it is brought up to
//! date only when it wakes. Before every step, every awake cell that might cross ±1 within
//! the step wakes its sleeping readers; so a sleeper's neighbours hold still at every
//! stage, and the awake cells are stepped with the same stages as the dense integrator.
//!
//! A propagating template (CANDY's HOLE, the connected-component detectors) then costs work
//! in proportion to the cells its wave passes, not to the lattice times the steps.
//!
//! A step sweeps the awake cells in lattice order with all its stages together, each stage a
//! few axis-0 slabs behind the one before it, so that the halo around the front is read
//! while it is in cache; an output is written only where it changed; and whether a cell can
//! sleep is decided in the same sweep, from the targets its stages saw.

use super::biases::Biases;
use super::{Integrator, Network};
use crate::boundary::Boundary;
use crate::cell::{Real, real};
use crate::error::CoreError;
use crate::execution::max_residual;
use crate::grid::{FastDiv, Scratch};
use crate::kernel::TapWeight;
use crate::output::Output;
use crate::run::RunError;
use crate::run::{Ended, Report, Stop};
use ndarray::Dimension;

/// The factor `R` by which one step of `integrator` at `dt` multiplies `x − c` in
/// `x' = −x + c` (a saturated cell whose inputs hold), so that `x_n − c = R^n·(x_0 − c)`:
/// `1 − dt` for Euler, RK4's fourth-order polynomial in `dt`; `None` for other integrators.
pub(super) fn relaxation(integrator: Integrator, dt: f64) -> Option<f64> {
    match integrator {
        Integrator::Euler => Some(1.0 - dt),
        Integrator::Rk4 => {
            Some(1.0 - dt + dt * dt / 2.0 - dt * dt * dt / 6.0 + dt * dt * dt * dt / 24.0)
        }
        _ => None,
    }
}

impl<T: Real, D: Dimension> Network<T, D> {
    /// What both sparse integrators need of a network: one layer of linear, undelayed
    /// templates with the standard saturation; else the error `unsupported` makes of the
    /// reason.
    pub(super) fn check_one_linear_layer(
        &self,
        unsupported: impl Fn(&'static str) -> CoreError,
    ) -> Result<(), CoreError> {
        let [layer] = self.layers.as_slice() else {
            return Err(unsupported("it steps one layer"));
        };
        if layer.nonlinear || !self.delays.is_empty() || !self.state_halos.is_empty() {
            return Err(unsupported("it steps linear templates"));
        }
        if layer.output != Output::Saturation {
            return Err(unsupported("it reads the standard saturation"));
        }
        Ok(())
    }
}

/// `R^k` for every `k` in `0..=steps`: what a sleeper asleep for `k` steps has relaxed by.
pub(super) fn powers<T: Real>(factor: T, steps: usize) -> Vec<T> {
    (0..=steps)
        .map(|k| factor.powi(k.min(i32::MAX as usize) as i32))
        .collect()
}

/// Why a network cannot be stepped by the wavefront integrator.
fn unsupported(reason: &'static str) -> CoreError {
    CoreError::Unsupported {
        what: "the wavefront integrator",
        reason,
    }
}

/// A single-layer Chua–Yang network with linear feedback, integrated in continuous time over
/// its awake cells ([`Network::wavefront`]).
#[derive(Debug, Clone)]
pub struct Wavefront<T, D> {
    net: Network<T, D>,
    /// The layer's bias, taken from the network (a table of its values where it has few).
    bias: Biases<T>,
    /// The state as of step `since` for sleeping cells; an awake cell's is its slot's in
    /// `xs`, written back when it falls asleep.
    x: Vec<T>,
    /// For each cell, the step its sleep began, or `AWAKE`.
    since: Vec<u32>,
    /// The awake cells, each one's index in the output halo, its state and its bias, in
    /// lattice order up to `sorted` (cells woken since are appended).
    awake: Vec<u32>,
    pads: Vec<u32>,
    xs: Vec<T>,
    bs: Vec<T>,
    sorted: usize,
    /// The readers of the awake cells that the last step found may leave saturation in the
    /// next one (perhaps repeated), and a bit set of them while a step decides who sleeps.
    ahead: Vec<u32>,
    keep: Vec<u64>,
    /// Buffers a step reuses: the awake states before it, the output each awake cell shows
    /// in the halo, whether it moved at some stage, the cells whose output changed, readers
    /// found, the slabs of the sweep (index, first slot), and the slot orders and columns of
    /// a sort.
    old: Vec<T>,
    shown: Vec<T>,
    moved: Vec<bool>,
    changed: Vec<u32>,
    readers: Vec<u32>,
    slabs: Vec<(usize, usize)>,
    order: Vec<u32>,
    merged: Vec<u32>,
    column: Vec<u32>,
    values: Vec<T>,
    /// Bit `c`: cell `c` is at least the template's radius from every edge, so that it and
    /// its readers need no boundary.
    deep: Vec<u64>,
    /// For each awake cell, `A ⊛ y + w` at the last stage a step evaluated (at its end,
    /// once the step is taken), and whether it varied within the step.
    targets: Vec<T>,
    varied: Vec<bool>,
    /// The stage slopes of the awake cells, in the order of `awake`.
    k: [Vec<T>; 4],
    /// The feedback taps: offsets in the output halo, and weights.
    taps: Vec<(isize, T)>,
    /// The same taps as offsets, and as lattice offsets, to find a cell's readers (`None`
    /// without feedback: then no cell reads another).
    offsets: Option<crate::Offsets>,
    loffsets: Vec<isize>,
    integrator: Integrator,
    dt: T,
    /// The integrator's factor for one step of `x' = −x + c`.
    factor: T,
    steps: usize,
    /// The largest `ln|x − c| − since·ln R` over the sleepers: a bound on their residual.
    sleepers: f64,
    /// The last step's residual over the awake cells.
    last_awake: f64,
    /// Whether `sleepers` is the sleepers' own largest key (no sleeper has woken since it
    /// was computed), rather than a bound.
    exact: bool,
    /// Whether cells woke since the awake cells were last sorted.
    unsorted: bool,
    scratch: Scratch,
}

const AWAKE: u32 = u32::MAX;

impl<T: Real, D: Dimension> Network<T, D> {
    /// The wavefront integrator of this network: [`Integrator::Euler`] or
    /// [`Integrator::Rk4`] with step `dt` (at most 1), stepping only the cells that can still
    /// change (see the module's documentation). It takes the same steps as
    /// [`Network::continuous`] on the cells that move, and its outputs are the dense
    /// integrator's; a sleeping cell's state differs from the dense one by rounding.
    ///
    /// # Errors
    /// [`CoreError::InvalidTimeStep`] for a `dt` that is not finite, positive and at most 1;
    /// [`CoreError::Unsupported`] for a network it does not cover: more than one layer,
    /// nonlinear or delayed terms, a fixed-state mask, a weight map, an output other than the
    /// saturation, or another integrator.
    pub fn wavefront(self, integrator: Integrator, dt: f64) -> Result<Wavefront<T, D>, CoreError> {
        if !(dt.is_finite() && dt > 0.0 && dt <= 1.0) {
            return Err(CoreError::InvalidTimeStep { dt });
        }
        let Some(factor) = relaxation(integrator, dt) else {
            return Err(unsupported("it steps with Euler or RK4"));
        };
        self.check_one_linear_layer(unsupported)?;
        let layer = &self.layers[0];
        if layer.fixed.is_some() {
            return Err(unsupported("it has no fixed-state mask"));
        }
        let mut taps = Vec::new();
        let mut all = Vec::new();
        let mut loffsets = Vec::new();
        let geom = &self.halos[0].geom;
        for link in &layer.links {
            for ((offset, &tap), weight) in link
                .kernel
                .offsets
                .iter()
                .zip(&link.taps)
                .zip(&link.kernel.weights)
            {
                let TapWeight::Scalar(w) = weight else {
                    return Err(unsupported("its weights are one number a tap"));
                };
                taps.push((tap, *w));
                all.push(offset.to_vec());
                loffsets.push(geom.lattice_offset(offset));
            }
        }
        // Every link's taps: a layer may read itself through several feedback templates.
        let offsets = crate::Offsets::new(geom.shape.len(), &all).ok();
        let (deep, _) = geom.deep_cells();
        let mut net = self;
        // The initial states become the integrator's: the network keeps no copy of them.
        let x = std::mem::take(&mut net.layers[0].initial);
        let bias = Biases::new(std::mem::take(&mut net.layers[0].bias));
        let n = x.len();
        net.fill(&x, 0.0);
        let mut wave = Wavefront {
            xs: Vec::new(),
            bs: Vec::new(),
            sorted: 0,
            ahead: Vec::new(),
            keep: vec![0; n.div_ceil(64)],
            old: Vec::new(),
            shown: Vec::new(),
            moved: Vec::new(),
            changed: Vec::new(),
            readers: Vec::new(),
            slabs: Vec::new(),
            order: Vec::new(),
            merged: Vec::new(),
            column: Vec::new(),
            values: Vec::new(),
            net,
            bias,
            x,
            // Every cell asleep since the start, until the scan below wakes it.
            since: vec![0; n],
            awake: Vec::new(),
            pads: Vec::new(),
            deep,
            targets: Vec::new(),
            varied: Vec::new(),
            k: Default::default(),
            taps,
            offsets,
            loffsets,
            integrator,
            dt: real(dt),
            factor: real(factor),
            steps: 0,
            sleepers: f64::NEG_INFINITY,
            last_awake: f64::INFINITY,
            exact: true,
            unsorted: false,
            scratch: Scratch::default(),
        };
        // The cells that could sleep from the start do (the first step's look ahead wakes
        // the readers of any that may move); the others are awake, in lattice order.
        for cell in 0..n {
            let pad = wave.net.halos[0].geom.padded_index(cell);
            let (x, c) = (wave.x[cell], wave.target_at(cell, pad));
            let side = if x > T::zero() { T::one() } else { -T::one() };
            if x.abs() >= T::one() && side * c >= T::one() {
                wave.sleepers = wave.sleepers.max((x - c).abs().to_f64().ln());
            } else {
                wave.since[cell] = AWAKE;
                wave.awake.push(cell as u32);
                wave.pads.push(pad as u32);
                wave.xs.push(x);
                wave.bs.push(wave.bias.get(cell));
            }
        }
        wave.sorted = wave.awake.len();
        Ok(wave)
    }
}

impl<T: Real, D: Dimension> Wavefront<T, D> {
    /// `A ⊛ y + w` at cell `cell`, from the outputs in the halo.
    #[inline(always)]
    fn target(&self, cell: usize) -> T {
        self.target_at(cell, self.net.halos[0].geom.padded_index(cell))
    }

    /// [`Wavefront::target`] for a cell whose index in the halo is `pad`.
    #[inline(always)]
    fn target_at(&self, cell: usize, pad: usize) -> T {
        let data = &self.net.halos[0].data;
        let p = pad as isize;
        self.taps.iter().fold(self.bias.get(cell), |s, &(tap, w)| {
            s + w * data[(p + tap) as usize]
        })
    }

    /// [`Wavefront::target_at`] for the awake cell in slot `slot`, from its own bias.
    #[inline(always)]
    fn target_slot(&self, slot: usize, pad: usize) -> T {
        let data = &self.net.halos[0].data;
        let p = pad as isize;
        self.taps.iter().fold(self.bs[slot], |s, &(tap, w)| {
            s + w * data[(p + tap) as usize]
        })
    }

    #[inline(always)]
    fn is_deep(&self, cell: usize) -> bool {
        self.deep[cell / 64] >> (cell % 64) & 1 == 1
    }

    /// Writes cell `cell`'s output into the halo at `pad` (and its ghost copies).
    #[inline(always)]
    fn publish(&mut self, cell: usize, pad: usize, y: T) {
        if self.is_deep(cell) {
            self.net.halos[0].data[pad] = y;
        } else {
            self.net.halos[0].set(cell, y, &mut self.scratch);
        }
    }

    /// Calls `f` for every cell that reads `cell` (some perhaps more than once).
    fn for_each_reader(&mut self, cell: usize, f: &mut impl FnMut(usize)) {
        let Some(offsets) = &self.offsets else {
            return;
        };
        if self.is_deep(cell) {
            for &lo in &self.loffsets {
                f((cell as isize - lo) as usize);
            }
        } else {
            self.net.halos[0].for_each_reader(
                cell,
                offsets,
                &self.loffsets,
                &mut self.scratch,
                &mut |q, _| f(q),
            );
        }
    }

    /// Wakes sleeping cell `cell` at the current step: its state brought up to date.
    fn wake(&mut self, cell: usize) {
        let since = self.since[cell];
        if since == AWAKE {
            return;
        }
        let pad = self.net.halos[0].geom.padded_index(cell);
        let c = self.target_at(cell, pad);
        let n = (self.steps - since as usize) as i32;
        let x = c + (self.x[cell] - c) * self.factor.powi(n);
        self.x[cell] = x;
        self.since[cell] = AWAKE;
        self.exact = false;
        self.unsorted = true;
        self.awake.push(cell as u32);
        self.pads.push(pad as u32);
        self.xs.push(x);
        self.bs.push(self.bias.get(cell));
    }

    /// One step of the awake cells (in lattice order); returns the largest `|Δx| / dt` among
    /// them, and lists in `changed` the cells whose output changed at some stage (each once).
    /// Their states stay in `xs`; an output is written to the halo only where it differs
    /// from the one there.
    ///
    /// The stages sweep the lattice together, each a few slabs behind the one before it, so
    /// that a step reads the halo around the front once while it is in cache rather than
    /// once a stage. The cells of axis-0 slab `j` take phase `p` (a stage's slopes, or the
    /// outputs at the next stage's point) when the sweep reaches `j + p·r`, `r` the
    /// neighbourhood's radius along axis 0. Slopes at a slab then read the outputs of the
    /// stage they need: every slab within `r` has published them, and none has yet published
    /// the next. A periodic boundary reads across the lattice, so there the phases are
    /// taken one after the other.
    fn step_awake(&mut self, changed: &mut Vec<u32>) -> f64 {
        let m = self.awake.len();
        for k in &mut self.k {
            k.resize(m, T::zero());
        }
        changed.clear();
        let sat = |v: T| Output::Saturation.apply(v);
        let mut shown = std::mem::take(&mut self.shown);
        shown.clear();
        shown.extend(self.xs.iter().map(|&x| sat(x)));
        let mut moved = std::mem::take(&mut self.moved);
        moved.clear();
        moved.resize(m, false);
        self.targets.resize(m, T::zero());
        self.varied.clear();
        self.varied.resize(m, false);
        // The slabs that hold awake cells: each one's index and first slot.
        let geom = &self.net.halos[0].geom;
        let lag = match self.net.halos[0].boundary {
            Boundary::Periodic => geom.shape[0] + geom.radius[0],
            _ => geom.radius[0],
        };
        let by_slab = FastDiv::new(geom.lslab);
        let mut slabs = std::mem::take(&mut self.slabs);
        slabs.clear();
        for (slot, &cell) in self.awake.iter().enumerate() {
            let slab = by_slab.div_rem(cell as usize).0;
            if slabs.last().is_none_or(|&(last, _)| last != slab) {
                slabs.push((slab, slot));
            }
        }
        // Phases: slopes of stage 0, outputs at stage 1's point, slopes of stage 1, …, the
        // new states, and the targets after the step.
        let phases = match self.integrator {
            Integrator::Euler => 3,
            _ => 9,
        };
        // The sweep advances a block of slabs at a time, so that each phase takes a run of
        // cells at once; within a block the phases keep their order.
        const BLOCK: usize = 16;
        let mut next = [0usize; 9];
        let mut largest: f64 = 0.0;
        let mut now = slabs.first().map_or(0, |&(slab, _)| slab);
        while next[phases - 1] < slabs.len() {
            now += BLOCK;
            for (p, next) in next.iter_mut().enumerate().take(phases) {
                let first = *next;
                while *next < slabs.len() && slabs[*next].0 + p * lag < now {
                    *next += 1;
                }
                if *next == first {
                    continue;
                }
                let slots = slabs[first].1..slabs.get(*next).map_or(m, |&(_, start)| start);
                match p {
                    _ if p == phases - 1 => self.slopes(4, slots),
                    _ if p == phases - 2 => {
                        largest =
                            max_residual(largest, self.advance(slots, &shown, &moved, changed));
                    }
                    _ if p % 2 == 0 => self.slopes(p / 2, slots),
                    _ => self.show(p / 2, slots, &mut shown, &mut moved),
                }
            }
        }
        (self.moved, self.shown, self.slabs) = (moved, shown, slabs);
        largest / self.dt.to_f64()
    }

    /// `h_s`, how far along the slope of stage `s − 1` stage `s` evaluates its own: none
    /// for the first, half a step for the next two, a step for the last.
    #[inline(always)]
    fn lead(&self, s: usize) -> T {
        match s {
            0 => T::zero(),
            3 => self.dt,
            _ => self.dt / (T::one() + T::one()),
        }
    }

    /// The point at which stage `s` evaluates the slopes: the state plus `h_s` times the
    /// slope of stage `s − 1`.
    #[inline(always)]
    fn stage_point(&self, s: usize, slot: usize) -> T {
        match s {
            0 => self.xs[slot],
            _ => self.xs[slot] + self.lead(s) * self.k[s - 1][slot],
        }
    }

    /// Stage `s`'s slopes `k_s = A ⊛ y + w − x_s` at the awake cells in `slots`; with `s`
    /// past the integrator's last stage, the targets after the step alone. Either way, the
    /// cells whose target changed are marked in `varied`.
    fn slopes(&mut self, s: usize, slots: std::ops::Range<usize>) {
        // The common neighbourhoods with their tap count known, so that the sum unrolls.
        if let Ok(taps) = <[(isize, T); 5]>::try_from(&self.taps[..]) {
            self.slopes_with(&taps, s, slots);
        } else if let Ok(taps) = <[(isize, T); 9]>::try_from(&self.taps[..]) {
            self.slopes_with(&taps, s, slots);
        } else {
            let taps = std::mem::take(&mut self.taps);
            self.slopes_with(&taps, s, slots);
            self.taps = taps;
        }
    }

    #[inline(always)]
    fn slopes_with(
        &mut self,
        taps: &impl AsRef<[(isize, T)]>,
        s: usize,
        slots: std::ops::Range<usize>,
    ) {
        let taps = taps.as_ref();
        let lead = self.lead(s);
        let data = &self.net.halos[0].data;
        let cells = self.pads[slots.clone()]
            .iter()
            .zip(&self.bs[slots.clone()])
            .zip(
                self.targets[slots.clone()]
                    .iter_mut()
                    .zip(&mut self.varied[slots.clone()]),
            );
        let last = self.k.len();
        if s == last {
            for ((&pad, &b), (target, varied)) in cells {
                let p = pad as isize;
                let c = taps
                    .iter()
                    .fold(b, |c, &(tap, w)| c + w * data[(p + tap) as usize]);
                *varied |= c != *target;
                *target = c;
            }
            return;
        }
        let (done, rest) = self.k.split_at_mut(s);
        // The first stage has no slope before it: `prev` is then unread.
        let prev = match s {
            0 => &self.xs[slots.clone()],
            _ => &done[s - 1][slots.clone()],
        };
        let k = rest[0][slots.clone()].iter_mut().zip(prev);
        for ((k, prev), (((&pad, &b), (target, varied)), &x)) in k.zip(cells.zip(&self.xs[slots])) {
            let p = pad as isize;
            let c = taps
                .iter()
                .fold(b, |c, &(tap, w)| c + w * data[(p + tap) as usize]);
            if s > 0 {
                *varied |= c != *target;
            }
            *target = c;
            let point = if s == 0 { x } else { x + lead * *prev };
            *k = c - point;
        }
    }

    /// The outputs at stage `s + 1`'s point at the awake cells in `slots`, published where
    /// they differ from the ones shown.
    fn show(
        &mut self,
        s: usize,
        slots: std::ops::Range<usize>,
        shown: &mut [T],
        moved: &mut [bool],
    ) {
        for slot in slots {
            let y = Output::Saturation.apply(self.stage_point(s + 1, slot));
            if y != shown[slot] {
                shown[slot] = y;
                moved[slot] = true;
                let (cell, pad) = (self.awake[slot] as usize, self.pads[slot] as usize);
                self.publish(cell, pad, y);
            }
        }
    }

    /// The new states of the awake cells in `slots`, their outputs published; returns the
    /// largest `|Δx|`, and lists the cells whose output moved at some stage in `changed`.
    fn advance(
        &mut self,
        slots: std::ops::Range<usize>,
        shown: &[T],
        moved: &[bool],
        changed: &mut Vec<u32>,
    ) -> f64 {
        let sat = |v: T| Output::Saturation.apply(v);
        let (dt, two) = (self.dt, T::one() + T::one());
        let sixth = dt / real::<T>(6.0);
        let mut largest: f64 = 0.0;
        for slot in slots {
            let old = self.xs[slot];
            let k = &self.k;
            let new = match self.integrator {
                Integrator::Euler => old + dt * k[0][slot],
                _ => old + sixth * (k[0][slot] + two * k[1][slot] + two * k[2][slot] + k[3][slot]),
            };
            self.xs[slot] = new;
            largest = max_residual(largest, (new - old).abs().to_f64());
            let y = sat(new);
            let cell = self.awake[slot] as usize;
            // A stage output that moved and came back still moved its readers' slopes.
            if moved[slot] || y != sat(old) {
                changed.push(cell as u32);
            }
            if y != shown[slot] {
                self.publish(cell, self.pads[slot] as usize, y);
            }
        }
        largest
    }

    /// After a tried step: the readers of the `changed` cells. Those asleep are woken, the
    /// step undone and `true` returned, so that the step is taken again with them awake;
    /// with none asleep, `false`.
    fn settle_readers(&mut self, old: &[T], changed: &[u32]) -> bool {
        let mut readers = std::mem::take(&mut self.readers);
        readers.clear();
        for &cell in changed {
            self.for_each_reader(cell as usize, &mut |q| readers.push(q as u32));
        }
        let asleep = readers.iter().any(|&q| self.since[q as usize] != AWAKE);
        if asleep {
            // Restore first: a woken cell's closed form reads the outputs of the step's start.
            self.undo(old);
            for &q in &readers {
                self.wake(q as usize);
            }
        }
        self.readers = readers;
        asleep
    }

    /// Whether an awake cell at state `x` whose target is `c` may leave saturation within
    /// the next step: a forward-Euler guess with half a step to spare.
    #[inline(always)]
    fn may_leave(&self, x: T, c: T) -> bool {
        let guess = x + self.dt * real::<T>(1.5) * (c - x);
        x.abs() >= T::one() && (guess.abs() < T::one() || (guess > T::zero()) != (x > T::zero()))
    }

    /// Before a step: the sleeping readers of the saturated awake cells that may leave
    /// saturation within it wake, so that the step is rarely taken twice. The last step's
    /// [`Wavefront::fall_asleep`] listed them (before the first, they are found here).
    fn foresee(&mut self) {
        let mut ahead = std::mem::take(&mut self.ahead);
        if self.steps == 0 {
            ahead.clear();
            for slot in 0..self.awake.len() {
                let c = self.target_slot(slot, self.pads[slot] as usize);
                if self.may_leave(self.xs[slot], c) {
                    self.for_each_reader(self.awake[slot] as usize, &mut |q| ahead.push(q as u32));
                }
            }
        }
        for &q in &ahead {
            self.wake(q as usize);
        }
        ahead.clear();
        self.ahead = ahead;
    }

    /// The awake cells in lattice order, for the caches (after cells woke; falling asleep
    /// keeps the order): the woken cells, appended after the `sorted` ones, are sorted and
    /// merged in.
    fn sort_awake(&mut self) {
        self.unsorted = false;
        let (m, head) = (self.awake.len(), self.sorted);
        let cells = &self.awake;
        let mut tail = std::mem::take(&mut self.order);
        tail.clear();
        tail.extend(head as u32..m as u32);
        // A cell is awake once, so the keys are distinct.
        tail.sort_unstable_by_key(|&slot| cells[slot as usize]);
        let mut order = std::mem::take(&mut self.merged);
        order.clear();
        let (mut i, mut j) = (0, 0);
        while i < head || j < tail.len() {
            let take_head = j == tail.len() || (i < head && cells[i] < cells[tail[j] as usize]);
            if take_head {
                order.push(i as u32);
                i += 1;
            } else {
                order.push(tail[j]);
                j += 1;
            }
        }
        let mut column = std::mem::take(&mut self.column);
        for v in [&mut self.awake, &mut self.pads] {
            column.clear();
            column.extend(order.iter().map(|&s| v[s as usize]));
            std::mem::swap(v, &mut column);
        }
        let mut values = std::mem::take(&mut self.values);
        for v in [&mut self.xs, &mut self.bs] {
            values.clear();
            values.extend(order.iter().map(|&s| v[s as usize]));
            std::mem::swap(v, &mut values);
        }
        (self.order, self.merged, self.column, self.values) = (tail, order, column, values);
        self.sorted = m;
    }

    /// Undoes a step of the awake cells: their states `old` and outputs restored.
    fn undo(&mut self, old: &[T]) {
        for (slot, &x) in old.iter().enumerate() {
            let (cell, pad) = (self.awake[slot] as usize, self.pads[slot] as usize);
            self.xs[slot] = x;
            self.publish(cell, pad, Output::Saturation.apply(x));
        }
    }

    /// After a step: the awake cells whose output can no longer change, and whose targets
    /// did not vary in the step, fall asleep, unless they read a cell that may leave
    /// saturation in the next step; those readers are listed for [`Wavefront::foresee`].
    fn fall_asleep(&mut self) {
        // The readers of the cells that may leave saturation stay awake: the next step
        // would wake them again.
        let mut ahead = std::mem::take(&mut self.ahead);
        for slot in 0..self.awake.len() {
            let (x, c) = (self.xs[slot], self.targets[slot]);
            if x.abs() >= T::one() && self.may_leave(x, c) {
                self.for_each_reader(self.awake[slot] as usize, &mut |q| ahead.push(q as u32));
            }
        }
        for &q in &ahead {
            self.keep[q as usize / 64] |= 1 << (q % 64);
        }
        let ln_r = self.factor.to_f64().ln();
        let mut kept = 0;
        for slot in 0..self.awake.len() {
            let (cell, pad) = (self.awake[slot] as usize, self.pads[slot] as usize);
            let (x, c) = (self.xs[slot], self.targets[slot]);
            let saturated = x.abs() >= T::one();
            let side = if x > T::zero() { T::one() } else { -T::one() };
            let kept_awake = self.keep[cell / 64] >> (cell % 64) & 1 == 1;
            if !kept_awake && !self.varied[slot] && saturated && side * c >= T::one() {
                self.since[cell] = self.steps as u32;
                self.x[cell] = x;
                let key = (x - c).abs().to_f64().ln() - self.steps as f64 * ln_r;
                self.sleepers = self.sleepers.max(key);
            } else {
                self.awake[kept] = cell as u32;
                self.pads[kept] = pad as u32;
                self.xs[kept] = x;
                self.bs[kept] = self.bs[slot];
                kept += 1;
            }
        }
        for &q in &ahead {
            self.keep[q as usize / 64] = 0;
        }
        self.ahead = ahead;
        self.awake.truncate(kept);
        self.pads.truncate(kept);
        self.xs.truncate(kept);
        self.bs.truncate(kept);
        self.sorted = kept;
    }

    /// A bound on the sleepers' residual at the current step: each relaxes by the factor R a
    /// step, so its `|Δx| / dt` is `|x − c|·R^(n−1−since)·(1 − R)/dt`.
    fn sleeping_residual(&self) -> f64 {
        let r = self.factor.to_f64();
        (self.sleepers + (self.steps as f64 - 1.0) * r.ln()).exp() * (1.0 - r) / self.dt.to_f64()
    }

    /// The sleepers' residual bound recomputed from their states, exactly.
    fn rescan_sleepers(&mut self) {
        let ln_r = self.factor.to_f64().ln();
        let mut key = f64::NEG_INFINITY;
        for cell in 0..self.x.len() {
            let since = self.since[cell];
            if since != AWAKE {
                let d = (self.x[cell] - self.target(cell)).abs().to_f64();
                key = key.max(d.ln() - f64::from(since) * ln_r);
            }
        }
        self.sleepers = key;
        self.exact = true;
    }

    /// One step: the awake cells stepped, their sleeping readers woken first where the step
    /// might move them; returns the residual `max |Δx| / dt` over the awake cells, or a
    /// bound on the sleepers' from their closed forms when that is larger
    /// ([`Wavefront::run_until_stable`] replaces the bound by their exact residual when only
    /// it keeps a run going).
    pub fn step(&mut self) -> f64 {
        let mut changed = std::mem::take(&mut self.changed);
        let mut old = std::mem::take(&mut self.old);
        self.foresee();
        loop {
            // The sweep takes the awake cells in lattice order.
            if self.unsorted {
                self.sort_awake();
            }
            old.clear();
            old.extend_from_slice(&self.xs);
            self.last_awake = self.step_awake(&mut changed);
            // A sleeper read an output that moved: the step is taken again with it awake,
            // so that every cell sees what the dense integrator's would.
            if !self.settle_readers(&old, &changed) {
                break;
            }
        }
        (self.changed, self.old) = (changed, old);
        self.steps += 1;
        self.fall_asleep();
        max_residual(self.last_awake, self.sleeping_residual())
    }

    /// Steps until the residual is at most the stop rule's tolerance, or its time: the rule's
    /// output window is not watched.
    ///
    /// # Errors
    /// [`RunError::Diverged`] when the state becomes NaN or infinite, or
    /// [`RunError::NotSettled`] at the step limit.
    pub fn run_until_stable(&mut self, stop: &Stop) -> Result<Report, RunError> {
        self.run_observed(stop, |_, _| std::ops::ControlFlow::Continue(()))
    }

    /// [`Wavefront::run_until_stable`], calling `observer(self, residual)` after every step,
    /// which can end the run with `ControlFlow::Break(())`.
    ///
    /// # Errors
    /// As for [`Wavefront::run_until_stable`].
    pub fn run_observed(
        &mut self,
        stop: &Stop,
        mut observer: impl FnMut(&Self, f64) -> std::ops::ControlFlow<()>,
    ) -> Result<Report, RunError> {
        let mut residual = f64::INFINITY;
        let report = |this: &Self, steps, residual, ended: Ended| {
            Report::unwatched(steps, residual, ended, this.time())
        };
        for taken in 1..=stop.max_steps() {
            residual = self.step();
            if !residual.is_finite() {
                // An awake cell diverged (a sleeper's state stays between two finite values).
                let x = self.states_as_kept();
                return Err(crate::run::diverged(self.steps, self.net.all_layers(&x)));
            }
            if residual > stop.tolerance() && self.last_awake <= stop.tolerance() && !self.exact {
                // The awake cells are settled and only the bound keeps the run going:
                // replace the bound by the sleepers' own residual.
                self.rescan_sleepers();
                residual = max_residual(self.sleeping_residual(), self.last_awake);
            }
            let flow = observer(self, residual);
            if let Some(ended) = stop.ended(residual, false, self.time(), taken, flow) {
                return Ok(report(self, taken, residual, ended));
            }
        }
        Err(RunError::NotSettled {
            report: report(self, stop.max_steps(), residual, Ended::StepLimit),
            stop: *stop,
        })
    }

    /// Steps taken.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The simulated time, `steps · dt`.
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.dt.to_f64()
    }

    /// How many cells are awake.
    pub fn awake(&self) -> usize {
        self.awake.len()
    }

    /// The output `y = f(x)` of every cell now, shaped as the lattice: a copy of the outputs
    /// the cells read, with no closed form to evaluate, so much cheaper than
    /// [`Wavefront::state`] where most cells sleep.
    pub fn output(&self) -> ndarray::Array<T, D> {
        let halo = &self.net.halos[0];
        let geom = &halo.geom;
        let mut out = Vec::with_capacity(geom.len);
        for row in 0..geom.rows {
            let base = geom.row_base(row);
            out.extend_from_slice(&halo.data[base..base + geom.cols]);
        }
        self.shaped(out)
    }

    /// Where the output is above 0 now, one bit a cell in lattice order, 64 to a word (bit
    /// k of word w is cell 64 w + k): read from the outputs the cells read, with no copy of
    /// them, so 1 bit a cell where [`Wavefront::output`] takes a whole value.
    pub fn positive(&self) -> Vec<u64> {
        let halo = &self.net.halos[0];
        let geom = &halo.geom;
        let rows = (0..geom.rows).flat_map(|row| {
            let base = geom.row_base(row);
            &halo.data[base..base + geom.cols]
        });
        crate::bits::pack_bits(rows.map(|&y| y > T::zero()), geom.len)
    }

    /// The state of every cell now (the sleepers' brought up to date, row by row on the
    /// network's execution), shaped as the lattice.
    pub fn state(&self) -> ndarray::Array<T, D> {
        let mut state = self.states_as_kept();
        self.bring_up_to_date(&mut state);
        self.shaped(state)
    }

    /// [`Wavefront::state`], taking the integrator: the state is made in the lattice's own
    /// buffer, so that no second copy of it is ever held.
    pub fn into_state(mut self) -> ndarray::Array<T, D> {
        let mut state = std::mem::take(&mut self.x);
        self.keep_awake(&mut state);
        self.bring_up_to_date(&mut state);
        self.shaped(state)
    }

    /// Every cell's state as kept: an awake cell's from its slot, a sleeper's as of the
    /// step its sleep began.
    fn states_as_kept(&self) -> Vec<T> {
        let mut x = self.x.clone();
        self.keep_awake(&mut x);
        x
    }

    /// Writes the awake cells' states from their slots into `x`, the lattice's states as
    /// kept.
    fn keep_awake(&self, x: &mut [T]) {
        for (&cell, &v) in self.awake.iter().zip(&self.xs) {
            x[cell as usize] = v;
        }
    }

    /// Brings the sleepers of `x` (every cell's state as kept) up to date, in closed form.
    fn bring_up_to_date(&self, x: &mut [T]) {
        let powers = powers(self.factor, self.steps);
        let cols = self.net.halos[0].geom.cols;
        crate::execution::for_each_row(self.net.exec, x, cols, |row, out| {
            for (cell, v) in (row * cols..).zip(out) {
                let since = self.since[cell];
                if since != AWAKE {
                    let c = self.target(cell);
                    *v = c + (*v - c) * powers[self.steps - since as usize];
                }
            }
            0.0
        });
    }

    /// The cells in lattice order as an array shaped as the lattice (a new array in standard
    /// order takes them in turn).
    fn shaped(&self, cells: Vec<T>) -> ndarray::Array<T, D> {
        ndarray::Array::from_shape_vec(self.net.dim.clone(), cells)
            .unwrap_or_else(|_| unreachable!("one value a cell"))
    }
}

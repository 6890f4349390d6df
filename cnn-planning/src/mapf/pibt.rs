//! Priority inheritance with backtracking (PIBT; Okumura, Machida, Défago and Tamura, 2022):
//! the local rule that turns the distance fields into one tick of moves without collisions.

use super::guide::Guide;
use super::table::{GoalTable, Graph, UNREACHABLE};
use crate::random::mix;
use std::mem::size_of;

const NONE: u32 = u32::MAX;

/// One tick of PIBT, with its buffers. Each agent wants the neighbour (or its own cell) that
/// is nearest its goal by its own field; an agent that wants an occupied cell pushes the
/// occupant, which inherits its priority and must move elsewhere or fail, in which case the
/// pusher tries its next choice. No two agents end in one cell, and no two swap along an edge.
///
/// With the swap (Okumura, "Engineering LaCAM*", AAMAS 2024): two agents that face each
/// other in a corridor, each wanting the other's cell, can never pass by pushing alone. When
/// an agent's best cell holds such an agent and the corridor leads to a branch where they can
/// pass, it takes its choices in reverse (backing away first) and pulls the other one into
/// the cell it leaves; the same when an agent behind it would have to swap with it one tick
/// later. Repeated, this walks both to the branch, where they pass.
///
/// With a [`Guide`], an agent on its guide path tries the path's next cell first, and its
/// other choices by distance as before; unless it must swap, which is judged by distance
/// alone.
#[derive(Debug, Clone)]
pub(crate) struct Pibt {
    /// Agent in each cell now, and after the tick.
    occupied_now: Vec<u32>,
    occupied_next: Vec<u32>,
    /// Each agent's cell after the tick.
    next: Vec<u32>,
    candidates: Vec<(u32, u32, u64, u32)>,
    seed: u64,
    /// Whether to use the swap.
    swap: bool,
}

impl Pibt {
    /// The most bytes the buffers of `cells` cells and `agents` agents hold: two cells'
    /// occupants, each agent's next cell, and the candidates of a chain of pushes through
    /// every agent (at most 9 each).
    pub fn bytes(cells: usize, agents: usize) -> usize {
        2 * cells * size_of::<u32>()
            + agents * size_of::<u32>()
            + 9 * (agents + 1) * size_of::<(u32, u32, u64, u32)>()
    }

    pub fn new(cells: usize, agents: usize, seed: u64, swap: bool) -> Self {
        Pibt {
            occupied_now: vec![NONE; cells],
            occupied_next: vec![NONE; cells],
            next: vec![NONE; agents],
            candidates: Vec::with_capacity(9 * (agents + 1)),
            seed,
            swap,
        }
    }

    /// The next configuration from `now`, agents taken in `order` (highest priority first),
    /// with `constraints` (agent, cell) imposed first (LaCAM's low-level search). `salt`
    /// varies the tie-breaking between calls. `None` when the constraints conflict.
    #[allow(clippy::too_many_arguments)]
    pub fn step(
        &mut self,
        graph: &Graph,
        table: &GoalTable,
        guide: Option<&Guide>,
        now: &[u32],
        order: &[u32],
        constraints: &[(u32, u32)],
        salt: u64,
    ) -> Option<Vec<u32>> {
        for (a, &v) in now.iter().enumerate() {
            self.occupied_now[v as usize] = a as u32;
        }
        let mut ok = true;
        for &(a, c) in constraints {
            let (a, c) = (a as usize, c as usize);
            let swap = self.occupied_now[c] != NONE && {
                let k = self.occupied_now[c] as usize;
                self.next[k] == now[a]
            };
            if self.occupied_next[c] != NONE || swap {
                ok = false;
                break;
            }
            self.next[a] = c as u32;
            self.occupied_next[c] = a as u32;
        }
        if ok {
            for &a in order {
                // An agent taken at the top level can always stay, unless a constrained agent
                // moves into its cell: then the constraints cannot be met.
                if self.next[a as usize] == NONE
                    && !self.push(a as usize, (graph, table, guide), now, salt)
                {
                    ok = false;
                    break;
                }
            }
        }
        let result = ok.then(|| self.next.clone());
        // Clear only what this tick touched.
        for (a, &v) in now.iter().enumerate() {
            self.occupied_now[v as usize] = NONE;
            let n = self.next[a];
            if n != NONE {
                self.occupied_next[n as usize] = NONE;
            }
            self.next[a] = NONE;
        }
        result
    }

    /// PIBT for agent `i`: returns whether it found a cell other than a forced wait.
    fn push(
        &mut self,
        i: usize,
        (graph, table, guide): (&Graph, &GoalTable, Option<&Guide>),
        now: &[u32],
        salt: u64,
    ) -> bool {
        let v = now[i];
        let first = self.candidates.len();
        for &c in graph.neighbours(v).iter().chain(std::iter::once(&v)) {
            let d = table.dist(i, c);
            let busy = u32::from(self.occupied_now[c as usize] != NONE);
            // By the flat cell, so that the tie-breaking does not depend on the numbering.
            let tie = mix(
                self.seed ^ salt,
                (i as u64) << 32 | u64::from(graph.flat(c)),
            );
            self.candidates.push((d, busy, tie, c));
        }
        self.candidates[first..].sort_unstable();
        // The swap is judged by distance (its tests follow the fields), so before the guide.
        let partner = if self.swap {
            self.swap_partner(i, self.candidates[first].3, graph, table, now)
        } else {
            NONE
        };
        if partner == NONE
            && let Some(next) = guide.and_then(|g| g.next(i, v))
            && let Some(at) = self.candidates[first..].iter().position(|c| c.3 == next)
        {
            self.candidates[first..=first + at].rotate_right(1);
        }
        if partner != NONE {
            // Backing away: the farthest cells first, and among them the free ones (a plain
            // reversal would put the occupied cells first, and the pair would then push each
            // other to and fro along the corridor's mouth for ever).
            self.candidates[first..]
                .sort_unstable_by_key(|&(d, busy, tie, _)| (std::cmp::Reverse(d), busy, tie));
        }
        let mut k = first;
        while k < self.candidates.len() {
            let (d, _, _, c) = self.candidates[k];
            k += 1;
            let cu = c as usize;
            if d == UNREACHABLE || self.occupied_next[cu] != NONE {
                continue;
            }
            // No swap: the agent in c must not be moving into v.
            let occupant = self.occupied_now[cu];
            if occupant != NONE && self.next[occupant as usize] == v {
                continue;
            }
            self.occupied_next[cu] = i as u32;
            self.next[i] = c;
            if occupant != NONE && occupant as usize != i && self.next[occupant as usize] == NONE {
                // The occupant inherits i's priority; if it cannot move, try the next cell.
                if !self.push(occupant as usize, (graph, table, guide), now, salt) {
                    continue;
                }
            }
            // Backing away with its first choice, i pulls its partner into the cell it leaves.
            if k == first + 1
                && partner != NONE
                && self.next[partner as usize] == NONE
                && self.occupied_next[v as usize] == NONE
            {
                self.next[partner as usize] = v;
                self.occupied_next[v as usize] = partner;
            }
            self.candidates.truncate(first);
            return true;
        }
        self.candidates.truncate(first);
        self.occupied_next[v as usize] = i as u32;
        self.next[i] = v;
        false
    }

    /// The agent that agent `i` must swap with (see [`Pibt`]), or [`NONE`]: the occupant of
    /// `best`, i's best cell, when they face each other in a corridor that leads to a branch;
    /// else an agent beside i that would face i so once i is on `best`.
    fn swap_partner(
        &self,
        i: usize,
        best: u32,
        graph: &Graph,
        table: &GoalTable,
        now: &[u32],
    ) -> u32 {
        let v = now[i];
        let j = self.occupied_now[best as usize];
        if j != NONE
            && j as usize != i
            && self.next[j as usize] == NONE
            && self.swap_required(i, j as usize, v, best, graph, table)
            && self.swap_possible(best, v, graph, table)
        {
            return j;
        }
        if best == v {
            return NONE;
        }
        for &u in graph.neighbours(v) {
            // k may have its move already: i must still back away (it is then not pulled).
            // Skipping such a k left pairs at a corridor's mouth stepping in and out for
            // ever: 300 agents on warehouse-10-20-10-2-1 ran out of configurations.
            let k = self.occupied_now[u as usize];
            if k == NONE || k == j {
                continue;
            }
            if self.swap_required(k as usize, i, v, best, graph, table)
                && self.swap_possible(best, v, graph, table)
            {
                return k;
            }
        }
        NONE
    }

    /// The cells one can go on to from `at`, having come from `from`: the neighbours other
    /// than `from` and than dead ends held by an agent on its own goal; their number, and the
    /// last of them.
    fn onward(&self, at: u32, from: u32, graph: &Graph, table: &GoalTable) -> (usize, u32) {
        let mut count = 0;
        let mut last = NONE;
        for &u in graph.neighbours(at) {
            if u == from {
                continue;
            }
            let occupant = self.occupied_now[u as usize];
            if graph.neighbours(u).len() == 1
                && occupant != NONE
                && table.dist(occupant as usize, u) == 0
            {
                continue;
            }
            count += 1;
            last = u;
        }
        (count, last)
    }

    /// Whether `pusher` on `vp`, wanting `puller`'s cell `vl`, can only get past it by a
    /// swap: walking on along the corridor in the pusher's direction finds no branch before
    /// the pusher's way turns, and the puller wants to go the opposite way.
    fn swap_required(
        &self,
        pusher: usize,
        puller: usize,
        mut vp: u32,
        mut vl: u32,
        graph: &Graph,
        table: &GoalTable,
    ) -> bool {
        let d = |a: usize, c: u32| table.dist(a, c);
        let mut steps = 0;
        while d(pusher, vl) < d(pusher, vp) && steps < graph.vertices() {
            let (n, next) = self.onward(vl, vp, graph, table);
            if n >= 2 {
                return false;
            }
            if n == 0 {
                break;
            }
            (vp, vl) = (vl, next);
            steps += 1;
        }
        d(puller, vp) < d(puller, vl) && (d(pusher, vp) == 0 || d(pusher, vl) < d(pusher, vp))
    }

    /// Whether the corridor from `vp0` through `vl0` leads on to a branch, where two agents
    /// can pass (not to a dead end, nor round a loop back to `vp0`).
    fn swap_possible(&self, vp0: u32, vl0: u32, graph: &Graph, table: &GoalTable) -> bool {
        let (mut vp, mut vl) = (vp0, vl0);
        for _ in 0..graph.vertices() {
            let (n, next) = self.onward(vl, vp, graph, table);
            if n >= 2 {
                return true;
            }
            if n == 0 {
                return false;
            }
            (vp, vl) = (vl, next);
            if vl == vp0 {
                return false;
            }
        }
        false
    }
}

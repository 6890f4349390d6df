//! Priority inheritance with backtracking (PIBT; Okumura, Machida, Défago and Tamura, 2022):
//! the local rule that turns the distance fields into one tick of moves without collisions.

use super::table::{GoalTable, Graph, UNREACHABLE};
use crate::random::mix;
use std::mem::size_of;

const NONE: u32 = u32::MAX;

/// One tick of PIBT, with its buffers. Each agent wants the neighbour (or its own cell) that
/// is nearest its goal by its own field; an agent that wants an occupied cell pushes the
/// occupant, which inherits its priority and must move elsewhere or fail, in which case the
/// pusher tries its next choice. No two agents end in one cell, and no two swap along an edge.
#[derive(Debug, Clone)]
pub(crate) struct Pibt {
    /// Agent in each cell now, and after the tick.
    occupied_now: Vec<u32>,
    occupied_next: Vec<u32>,
    /// Each agent's cell after the tick.
    next: Vec<u32>,
    candidates: Vec<(u32, u32, u64, u32)>,
    seed: u64,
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

    pub fn new(cells: usize, agents: usize, seed: u64) -> Self {
        Pibt {
            occupied_now: vec![NONE; cells],
            occupied_next: vec![NONE; cells],
            next: vec![NONE; agents],
            candidates: Vec::with_capacity(9 * (agents + 1)),
            seed,
        }
    }

    /// The next configuration from `now`, agents taken in `order` (highest priority first),
    /// with `constraints` (agent, cell) imposed first (LaCAM's low-level search). `salt`
    /// varies the tie-breaking between calls. `None` when the constraints conflict.
    pub fn step(
        &mut self,
        graph: &Graph,
        table: &GoalTable,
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
                if self.next[a as usize] == NONE && !self.push(a as usize, graph, table, now, salt)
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
    fn push(&mut self, i: usize, graph: &Graph, table: &GoalTable, now: &[u32], salt: u64) -> bool {
        let v = now[i];
        let first = self.candidates.len();
        for &c in graph.neighbours(v).iter().chain(std::iter::once(&v)) {
            let d = table.dist(i, c);
            let busy = u32::from(self.occupied_now[c as usize] != NONE);
            let tie = mix(self.seed ^ salt, (i as u64) << 32 | u64::from(c));
            self.candidates.push((d, busy, tie, c));
        }
        self.candidates[first..].sort_unstable();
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
                if !self.push(occupant as usize, graph, table, now, salt) {
                    continue;
                }
            }
            self.candidates.truncate(first);
            return true;
        }
        self.candidates.truncate(first);
        self.occupied_next[v as usize] = i as u32;
        self.next[i] = v;
        false
    }
}

//! The peer of the MAPF benches and tests: plain PIBT (Okumura et al., "Priority inheritance
//! with backtracking for iterative multi-agent path finding", AIJ 2022), written from the
//! paper's pseudocode without any of this workspace's code: its own breadth-first distances,
//! its own occupancy, random tie-breaking among equally near cells, priorities that grow while
//! an agent is off its goal. It is what a user would write first, and it may cycle for ever on
//! dense instances.
#![allow(dead_code)]

use std::collections::VecDeque;

/// A plain-PIBT run: configurations from the starts, and whether every agent ended on its goal.
pub struct PeerRun {
    pub configs: Vec<Vec<(usize, usize)>>,
    pub solved: bool,
}

const NONE: usize = usize::MAX;

struct Peer<'a> {
    cols: usize,
    free: &'a [bool],
    dist: Vec<Vec<u32>>,
    now: Vec<usize>,
    next: Vec<usize>,
    occ_now: Vec<usize>,
    occ_next: Vec<usize>,
    rng: cnn_testkit::Rng,
}

impl Peer<'_> {
    fn neighbours(&self, v: usize) -> Vec<usize> {
        let (i, j) = (v / self.cols, v % self.cols);
        let rows = self.free.len() / self.cols;
        let mut out = Vec::with_capacity(5);
        if i > 0 {
            out.push(v - self.cols);
        }
        if i + 1 < rows {
            out.push(v + self.cols);
        }
        if j > 0 {
            out.push(v - 1);
        }
        if j + 1 < self.cols {
            out.push(v + 1);
        }
        out.retain(|&u| self.free[u]);
        out
    }

    fn pibt(&mut self, i: usize, parent: Option<usize>) -> bool {
        let v = self.now[i];
        let mut c = self.neighbours(v);
        c.push(v);
        // Shuffle, then sort by distance: ties are broken at random.
        for k in (1..c.len()).rev() {
            let r = self.rng.below(k as u64 + 1) as usize;
            c.swap(k, r);
        }
        c.sort_by_key(|&u| self.dist[i][u]);
        for u in c {
            if self.occ_next[u] != NONE {
                continue;
            }
            if let Some(j) = parent
                && u == self.now[j]
            {
                continue;
            }
            self.next[i] = u;
            self.occ_next[u] = i;
            let k = self.occ_now[u];
            if k != NONE && k != i && self.next[k] == NONE && !self.pibt(k, Some(i)) {
                continue;
            }
            return true;
        }
        self.next[i] = v;
        self.occ_next[v] = i;
        false
    }
}

/// Breadth-first distances (4-connected, unit moves) from `goal` over `free`.
pub fn bfs(free: &[bool], cols: usize, goal: usize) -> Vec<u32> {
    let rows = free.len() / cols;
    let mut d = vec![u32::MAX; free.len()];
    let mut queue = VecDeque::from([goal]);
    d[goal] = 0;
    while let Some(v) = queue.pop_front() {
        let (i, j) = (v / cols, v % cols);
        let mut around = Vec::with_capacity(4);
        if i > 0 {
            around.push(v - cols);
        }
        if i + 1 < rows {
            around.push(v + cols);
        }
        if j > 0 {
            around.push(v - 1);
        }
        if j + 1 < cols {
            around.push(v + 1);
        }
        for u in around {
            if free[u] && d[u] == u32::MAX {
                d[u] = d[v] + 1;
                queue.push_back(u);
            }
        }
    }
    d
}

/// Runs plain PIBT for at most `max_ticks` ticks on a map given as `free` (row-major).
pub fn plain_pibt(
    free: &[bool],
    cols: usize,
    starts: &[(usize, usize)],
    goals: &[(usize, usize)],
    max_ticks: usize,
    seed: u64,
) -> PeerRun {
    let flat = |c: &(usize, usize)| c.0 * cols + c.1;
    let goals_flat: Vec<usize> = goals.iter().map(flat).collect();
    let n = starts.len();
    let mut peer = Peer {
        cols,
        free,
        dist: goals_flat.iter().map(|&g| bfs(free, cols, g)).collect(),
        now: starts.iter().map(flat).collect(),
        next: vec![NONE; n],
        occ_now: vec![NONE; free.len()],
        occ_next: vec![NONE; free.len()],
        rng: cnn_testkit::Rng::new(seed),
    };
    let mut priority: Vec<f64> = (0..n).map(|i| i as f64 / n as f64).collect();
    let cell = |v: usize| (v / cols, v % cols);
    let mut configs = vec![peer.now.iter().map(|&v| cell(v)).collect::<Vec<_>>()];
    for _ in 0..max_ticks {
        if peer.now == goals_flat {
            break;
        }
        for (i, &v) in peer.now.iter().enumerate() {
            peer.occ_now[v] = i;
        }
        let mut order: Vec<usize> = (0..n).collect();
        order.sort_by(|&a, &b| priority[b].total_cmp(&priority[a]));
        for &i in &order {
            if peer.next[i] == NONE {
                peer.pibt(i, None);
            }
        }
        for i in 0..n {
            peer.occ_now[peer.now[i]] = NONE;
            peer.occ_next[peer.next[i]] = NONE;
            peer.now[i] = peer.next[i];
            peer.next[i] = NONE;
            priority[i] = if peer.now[i] == goals_flat[i] {
                priority[i] - priority[i].floor()
            } else {
                priority[i] + 1.0
            };
        }
        configs.push(peer.now.iter().map(|&v| cell(v)).collect());
    }
    let solved = peer.now == goals_flat;
    PeerRun { configs, solved }
}

/// The MAPF cost of a run: per agent, the tick after which it stays on its goal for good.
pub fn sum_of_costs(configs: &[Vec<(usize, usize)>], goals: &[(usize, usize)]) -> (usize, usize) {
    let costs: Vec<usize> = (0..goals.len())
        .map(|k| {
            configs
                .iter()
                .rposition(|c| c[k] != goals[k])
                .map_or(0, |t| t + 1)
        })
        .collect();
    (costs.iter().sum(), costs.iter().copied().max().unwrap_or(0))
}

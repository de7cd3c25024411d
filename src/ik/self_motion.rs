//! The self-motion graph behind [`super::search_path`]: layers of solutions per sample
//! over the free joint's grid, linked within the step bound, made lazily and searched
//! depth first from the first sample (the module doc of `search.rs` tells the method).

use rustc_hash::FxHashMap as HashMap;

use std::sync::Arc;

use super::IkParams;
use super::closed_form::{ClosedForm, MOST_SOLUTIONS, Solutions};
use super::data::{IkData, attempt, random_within_limits, sqrt_weights};
use crate::rng::Rng;
use crate::robot::{Chain, Pose};

/// Tunables of the search, with defaults and units.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchParams {
    /// Grid spacing of the free joint (rad or m); at most a third of
    /// `max_joint_step` is used. Default 0.05.
    pub grid_step: f64,
    /// Two solutions of one sample and one grid value are the same node when no joint
    /// differs by more than this (rad or m). Default 0.1.
    pub same_node: f64,
    /// Random seeds per grid value at the first sample, on every third grid value
    /// (families found on one grid value are continued to the next). Default 3.
    pub start_seeds: usize,
    /// Most nodes one search may make before it gives up (and says so). Default 200,000.
    pub max_nodes: usize,
    /// LM iterations for a successor, warm-started from its parent. Default 12.
    pub warm_iterations: usize,
    /// Use the chain's closed-form IK where it has one ([`super::PandaIk`]); `false`
    /// searches with LM nodes on every chain. Default true.
    pub closed_form: bool,
}

impl Default for SearchParams {
    fn default() -> Self {
        Self {
            grid_step: 0.05,
            same_node: 0.1,
            start_seeds: 3,
            max_nodes: 200_000,
            warm_iterations: 12,
            closed_form: true,
        }
    }
}

/// Why no path was found: what was searched and how close it came.
#[derive(Debug, Clone, PartialEq)]
pub struct SearchFailure {
    /// Solution families (nodes) at the first sample.
    pub families: usize,
    /// Nodes made in all.
    pub nodes: usize,
    /// The last sample some path reached (0-based).
    pub deepest: usize,
    /// From the deepest nodes to the next sample: the joint that must move most and by
    /// how much (rad or m), when the next sample is reachable at all.
    pub closest: Option<(String, f64)>,
    /// The node budget ran out before the search was complete.
    pub exhausted: bool,
}

impl std::fmt::Display for SearchFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.families == 0 {
            return write!(f, "no solution of sample 0 over the self-motion");
        }
        write!(
            f,
            "no continuous path among {} solution families of sample 0 ({} nodes searched, from both ends{}); closest: sample {}",
            self.families,
            self.nodes,
            if self.exhausted {
                ", budget exhausted"
            } else {
                ""
            },
            self.deepest + 1
        )?;
        match &self.closest {
            Some((joint, step)) => write!(f, ", joint '{joint}' needs {step:.3}"),
            None => write!(f, " is out of reach (no solution found)"),
        }
    }
}

/// Most grid values of the free joint.
const MAX_GRID: usize = 2000;

/// Spacing (rad) of the free joint's values tried before a sample is called out of
/// reach (closed form): as fine as the independent check's self-motion sampling.
const FINE_FREE_STEP: f64 = 0.01;

struct Node {
    q: Vec<f64>,
    parent: u32,
    explored: bool,
}

/// The grid of the free joint (or one value, none, for arms without redundancy).
fn free_grid(chain: &Chain, p: &IkParams, sp: &SearchParams) -> (Option<usize>, Vec<f64>) {
    let task_dims = p.mode.weights().iter().filter(|w| **w > 0.0).count();
    let free = chain.free_dofs();
    if free <= task_dims || free == 0 {
        return (None, vec![0.0]);
    }
    // the last joint that moves on its own
    let Some(f) = chain.dofs.iter().rposition(|d| d.mimic.is_none()) else {
        return (None, vec![0.0]);
    };
    let (lo, hi) = chain.dofs[f].range();
    let h = sp.grid_step.min(p.max_joint_step / 3.0).max(1e-3);
    let count = (((hi - lo) / h).floor() as usize + 1).min(MAX_GRID);
    let grid = (0..count)
        .map(|i| lo + (hi - lo) * i as f64 / (count - 1).max(1) as f64)
        .collect();
    (Some(f), grid)
}

pub(super) fn max_step(a: &[f64], b: &[f64]) -> (usize, f64) {
    a.iter()
        .zip(b)
        .enumerate()
        .map(|(i, (x, y))| (i, (x - y).abs()))
        .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m })
}

pub(super) fn inside(chain: &Chain, q: &[f64]) -> bool {
    q.iter()
        .zip(&chain.dofs)
        .all(|(v, d)| v.is_finite() && *v >= d.lower && *v <= d.upper)
}

/// One depth-first search of the self-motion graph (see [`search_path`]): the model,
/// the task, and the graph grown so far.
struct Search<'a> {
    chain: &'a Chain,
    p: &'a IkParams,
    sp: &'a SearchParams,
    targets: &'a [Pose],
    hint: &'a [f64],
    sw: [f64; 6],
    /// The free joint and its grid of values (one value, 0, without a free joint).
    free: Option<usize>,
    grid: Vec<f64>,
    /// A successor starts within one step of its solution: a few LM iterations reach
    /// it, and one that needs many is no neighbour (cold starts keep the full budget).
    pw: IkParams,
    /// One LM step (the prediction of the free joint's value in closed form).
    one_step: IkParams,
    /// The closed form, for tasks it answers with the search's free joint the one it
    /// leaves free.
    closed: Option<Arc<dyn ClosedForm>>,
    nodes: Vec<Node>,
    /// (sample, grid index) -> nodes.
    cells: HashMap<(u32, u32), Vec<u32>>,
    /// In closed form: every (sample, grid index) solved once.
    solved: HashMap<(u32, u32), Solutions>,
}

/// A node of the depth-first search's stack: its candidates are tried one at a time,
/// `next` the one to try.
struct Frame {
    id: u32,
    k: u32,
    i: u32,
    next: u32,
}

impl<'a> Search<'a> {
    fn new(
        chain: &'a Chain,
        (p, sp): (&'a IkParams, &'a SearchParams),
        targets: &'a [Pose],
        hint: &'a [f64],
        data: &mut IkData,
    ) -> Self {
        let (free, grid) = free_grid(chain, p, sp);
        let closed = match free {
            Some(f) if sp.closed_form => data
                .closed_form(chain, p)
                .filter(|c| c.free_joint() == Some(f)),
            _ => None,
        };
        Self {
            chain,
            p,
            sp,
            targets,
            hint,
            sw: sqrt_weights(p),
            free,
            grid,
            pw: IkParams {
                max_iterations: p.max_iterations.min(sp.warm_iterations.max(1)),
                ..p.clone()
            },
            one_step: IkParams {
                max_iterations: 1,
                ..p.clone()
            },
            closed,
            nodes: Vec::new(),
            cells: HashMap::default(),
            solved: HashMap::default(),
        }
    }

    /// Two solutions within `same_node` of each other are one node.
    fn same(&self, a: &[f64], b: &[f64]) -> bool {
        max_step(a, b).1 <= self.sp.same_node
    }

    /// Solve sample `k` from `seed` with the free joint at grid value `i`, into `q`.
    fn solve_at(&self, k: usize, i: usize, seed: &[f64], q: &mut [f64], data: &mut IkData) -> bool {
        q.copy_from_slice(seed);
        if let Some(f) = self.free {
            q[f] = self.grid[i];
        }
        let pk = if k == 0 { self.p } else { &self.pw };
        let (ok, ..) = attempt(self.chain, pk, &self.sw, &self.targets[k], q, None, data);
        ok && inside(self.chain, q)
    }

    /// One LM attempt at sample `k` from `seed` with every joint free (the free joint
    /// too), into `q`; the free joint is frozen again after.
    fn attempt_unfrozen(
        &self,
        params: &IkParams,
        k: usize,
        seed: &[f64],
        q: &mut [f64],
        data: &mut IkData,
    ) -> bool {
        data.frozen = None;
        q.copy_from_slice(seed);
        let (ok, ..) = attempt(
            self.chain,
            params,
            &self.sw,
            &self.targets[k],
            q,
            None,
            data,
        );
        data.frozen = self.free;
        ok
    }

    /// The closed form's solution nearest `seed` at sample `k` with the free joint at
    /// `free_value`, into `q`.
    fn nearest(
        &self,
        ik: &dyn ClosedForm,
        k: usize,
        free_value: f64,
        seed: &[f64],
        q: &mut [f64],
    ) -> bool {
        let sols = ik.solve_free(&self.targets[k], free_value, seed[0]);
        let best = sols
            .iter()
            .min_by(|a, b| max_step(a, seed).1.total_cmp(&max_step(b, seed).1));
        if let Some(b) = best {
            q.copy_from_slice(b);
        }
        best.is_some()
    }

    /// `q` as a start node in the first sample's grid cell `i`, unless the cell already
    /// holds the same configuration (within `same_node`).
    fn add_start(&mut self, starts: &mut Vec<u32>, i: usize, q: &[f64]) {
        let (same_node, nodes) = (self.sp.same_node, &mut self.nodes);
        let cell = self.cells.entry((0, i as u32)).or_default();
        if !cell
            .iter()
            .any(|&id| max_step(&nodes[id as usize].q, q).1 <= same_node)
        {
            cell.push(nodes.len() as u32);
            starts.push(nodes.len() as u32);
            nodes.push(Node {
                q: q.to_vec(),
                parent: u32::MAX,
                explored: false,
            });
        }
    }

    /// The first sample: every family on every grid value (in closed form exactly;
    /// else from the hint, the last grid value's nodes and random seeds).
    fn first_layer(&mut self, q: &mut [f64], data: &mut IkData) -> Vec<u32> {
        let (chain, n) = (self.chain, self.chain.dof());
        let mut rng = Rng::new(self.p.seed ^ 0x5EA2_C4F0_0D11);
        let mut starts: Vec<u32> = Vec::new();
        let mut seeds: Vec<Vec<f64>> = Vec::new();
        for i in 0..self.grid.len() {
            if let Some(ik) = &self.closed {
                // every family of this grid value, exactly
                let sols = ik.solve_free(&self.targets[0], self.grid[i], self.hint[0]);
                for s in sols.iter() {
                    self.add_start(&mut starts, i, s);
                }
                continue;
            }
            seeds.clear();
            seeds.push(self.hint.to_vec());
            if i > 0
                && let Some(prev) = self.cells.get(&(0, i as u32 - 1))
            {
                seeds.extend(prev.iter().map(|&id| self.nodes[id as usize].q.clone()));
            }
            let randoms = if self.free.is_none() {
                16 * self.sp.start_seeds.max(1)
            } else if i % 3 == 0 {
                self.sp.start_seeds
            } else {
                0
            };
            for _ in 0..randoms {
                let mut r = vec![0.0; n];
                random_within_limits(chain, &mut rng, &mut r);
                seeds.push(r);
            }
            for s in &seeds {
                if self.solve_at(0, i, s, q, data) {
                    self.add_start(&mut starts, i, q);
                }
            }
        }
        starts
    }

    /// Whether no value of the free joint reaches sample `k` at all (closed form,
    /// checked finely): then no path passes it.
    fn layer_unreachable(&self, ik: &dyn ClosedForm, k: usize) -> bool {
        let (lo, hi) = self.chain.dofs[self.chain.dof() - 1].range();
        let steps = ((hi - lo) / FINE_FREE_STEP).ceil() as usize;
        (0..=steps).all(|t| {
            let v = lo + (hi - lo) * t as f64 / steps as f64;
            ik.solve_free(&self.targets[k], v, self.hint[0]).is_empty()
        })
    }

    /// The step to sample `k + 1` with the free joint free too (off the grid), into
    /// `q`; in closed form, the free joint where one LM step from the parent puts it.
    /// `(node, grid index)`: an existing node, or `u32::MAX` for a new one.
    fn free_step(
        &self,
        k: usize,
        parent_q: &[f64],
        q: &mut [f64],
        data: &mut IkData,
    ) -> Option<(u32, u32)> {
        let (chain, p, free) = (self.chain, self.p, self.free);
        let ok = match (self.closed.as_deref(), free) {
            (Some(ik), Some(f)) => {
                // the free joint where one LM step (minimum norm, every joint free) from
                // the parent puts it; then exactly
                self.attempt_unfrozen(&self.one_step, k + 1, parent_q, q, data);
                let (lo, hi) = chain.dofs[f].range();
                let value = q[f].clamp(lo, hi);
                let ok = self.nearest(ik, k + 1, value, parent_q, q);
                if ok && max_step(q, parent_q).1 <= p.max_joint_step {
                    true
                } else {
                    // the step that moves no joint far: the free joint's value
                    // minimising the largest joint step, near the prediction
                    least_step_free_value(
                        |v, out: &mut [f64]| self.nearest(ik, k + 1, v, parent_q, out),
                        |x: &[f64]| max_step(x, parent_q).1,
                        (value - p.max_joint_step).max(lo),
                        (value + p.max_joint_step).min(hi),
                        q,
                    )
                }
            }
            _ => self.attempt_unfrozen(&self.pw, k + 1, parent_q, q, data),
        };
        let j = grid_index(&self.grid, free, q);
        if !(ok && inside(chain, q) && max_step(q, parent_q).1 <= p.max_joint_step) {
            return None;
        }
        let nodes = &self.nodes;
        match self.cells.get(&((k + 1) as u32, j)).and_then(|cell| {
            // one node per solution within `same_node`: what is there stands for it
            // (which keeps the node count bounded as on the grid)
            cell.iter().find(|&&c| self.same(&nodes[c as usize].q, q))
        }) {
            Some(&c) => (!nodes[c as usize].explored
                && max_step(&nodes[c as usize].q, parent_q).1 <= p.max_joint_step)
                .then_some((c, j)),
            None => Some((u32::MAX, j)),
        }
    }

    /// The step to sample `k + 1` at grid index `j` (a solution into `q` when new); as
    /// [`Search::free_step`].
    fn grid_step(
        &mut self,
        k: usize,
        j: u32,
        parent_q: &[f64],
        q: &mut [f64],
        data: &mut IkData,
    ) -> Option<(u32, u32)> {
        let reach = self.p.max_joint_step;
        let key = ((k + 1) as u32, j);
        if let Some(ik) = self.closed.as_deref() {
            // the cell's solutions, solved once for every parent: the nearest within
            // reach whose node is new or unexplored
            let target = &self.targets[k + 1];
            let value = self.grid[j as usize];
            // by reference: a cell's solutions are 456 bytes
            let sols = &*self
                .solved
                .entry(key)
                .or_insert_with(|| ik.solve_free(target, value, parent_q[0]));
            let m = sols.len();
            let mut order: [(f64, usize); MOST_SOLUTIONS] = [(f64::INFINITY, 0); MOST_SOLUTIONS];
            for (o, (x, s)) in order.iter_mut().zip(sols.iter().enumerate()) {
                *o = (max_step(s, parent_q).1, x);
            }
            order[..m].sort_by(|a, b| a.0.total_cmp(&b.0));
            let nodes = &self.nodes;
            let same_node = self.sp.same_node;
            for &(_, x) in order[..m].iter().take_while(|o| o.0 <= reach) {
                let s = sols.get(x);
                match self.cells.get(&key).and_then(|cell| {
                    cell.iter().copied().find(|&c| {
                        max_step(&nodes[c as usize].q, s).1 <= same_node
                            && max_step(&nodes[c as usize].q, parent_q).1 <= reach
                    })
                }) {
                    Some(c) if nodes[c as usize].explored => continue,
                    Some(c) => return Some((c, j)),
                    None => {
                        q.copy_from_slice(s);
                        return Some((u32::MAX, j));
                    }
                }
            }
            return None;
        }
        // existing nodes within reach: an edge each, no solve; explored ones lead
        // nowhere
        let (mut any, mut open) = (false, None);
        for &c in self.cells.get(&key).into_iter().flatten() {
            if max_step(&self.nodes[c as usize].q, parent_q).1 <= reach {
                any = true;
                if !self.nodes[c as usize].explored {
                    open = Some(c);
                    break;
                }
            }
        }
        match (open, any) {
            (Some(c), _) => Some((c, j)),
            (None, true) => None,
            (None, false) => {
                let ok = self.solve_at(k + 1, j as usize, parent_q, q, data);
                (ok && max_step(q, parent_q).1 <= reach).then_some((u32::MAX, j))
            }
        }
    }

    /// How close the search came, from the deepest nodes (at sample `deepest.0`): the
    /// joint and the step the nearest solution of the next sample needs.
    fn closest_miss(
        &mut self,
        deepest: &(usize, Vec<u32>),
        q: &mut [f64],
        data: &mut IkData,
    ) -> Option<(String, f64)> {
        let (chain, p, k_last) = (self.chain, self.p, self.targets.len().saturating_sub(1));
        let g = self.grid.len();
        let mut closest: Option<(String, f64)> = None;
        if deepest.0 >= k_last {
            return None;
        }
        if let Some(ik) = self.closed.clone() {
            // exactly, over every grid value of the next sample
            let k1 = (deepest.0 + 1) as u32;
            for j in 0..g as u32 {
                let (target, value, hint) = (
                    &self.targets[k1 as usize],
                    self.grid[j as usize],
                    self.hint[0],
                );
                self.solved
                    .entry((k1, j))
                    .or_insert_with(|| ik.solve_free(target, value, hint));
            }
            for &id in deepest.1.iter().take(16) {
                let from = &self.nodes[id as usize].q;
                for j in 0..g as u32 {
                    for s in self.solved[&(k1, j)].iter() {
                        let (jj, step) = max_step(s, from);
                        if closest.as_ref().is_none_or(|c| step < c.1) {
                            closest = Some((chain.dofs[jj].name.clone(), step));
                        }
                    }
                }
            }
            return closest;
        }
        for &id in &deepest.1 {
            let from = self.nodes[id as usize].q.clone();
            q.copy_from_slice(&from);
            let target = &self.targets[deepest.0 + 1];
            let (ok, ..) = attempt(chain, p, &self.sw, target, q, None, data);
            if ok && inside(chain, q) {
                let (j, step) = max_step(q, &from);
                if closest.as_ref().is_none_or(|c| step < c.1) {
                    closest = Some((chain.dofs[j].name.clone(), step));
                }
            }
        }
        // no solution near any deepest node: the nearest one anywhere (with restarts)
        if closest.is_none()
            && let Some(&id) = deepest.1.first()
        {
            let from = self.nodes[id as usize].q.clone();
            let mut pr = p.clone();
            pr.max_restarts = pr.max_restarts.min(50);
            let r = super::solve::solve(chain, &pr, &self.targets[deepest.0 + 1], &from, data);
            if r.converged {
                let (j, step) = max_step(&r.q, &from);
                closest = Some((chain.dofs[j].name.clone(), step));
            }
        }
        closest
    }
}

pub(super) fn search_once(
    chain: &Chain,
    p: &IkParams,
    sp: &SearchParams,
    targets: &[Pose],
    hint: &[f64],
    data: &mut IkData,
) -> Result<Vec<f64>, (SearchFailure, bool)> {
    let n = chain.dof();
    let k_last = targets.len().saturating_sub(1);
    let mut s = Search::new(chain, (p, sp), targets, hint, data);
    let (free, g) = (s.free, s.grid.len());
    let saved_frozen = data.frozen;
    data.frozen = free;
    let mut q = vec![0.0; n];
    let mut starts = s.first_layer(&mut q, data);
    let families = starts.len();
    // nearest the hint first (popped last-in, first-out)
    starts.sort_by(|a, b| {
        let d = |id: &u32| max_step(&s.nodes[*id as usize].q, hint).1;
        d(b).total_cmp(&d(a))
    });
    // the depth-first search, lazily: a frame's candidates are tried one at a time,
    // the free-joint step first (the tracker's), then the grid values nearest the
    // node's own outward; the first that works is descended into at once
    let mut stack: Vec<Frame> = starts
        .iter()
        .map(|&id| Frame {
            id,
            k: 0,
            i: grid_index(&s.grid, free, &s.nodes[id as usize].q),
            next: 0,
        })
        .collect();
    let window = match free {
        Some(_) => {
            let h = if g > 1 { s.grid[1] - s.grid[0] } else { 1.0 };
            (p.max_joint_step / h).floor() as i64
        }
        None => 0,
    };
    // candidate c: 0 the free step (when there is a free joint), then offsets 0, +1,
    // -1, +2, -2, ...
    let offset_of = |c: u32| -> Option<i64> {
        let c = c as i64 - free.is_some() as i64;
        (c >= 0).then(|| if c % 2 == 1 { (c + 1) / 2 } else { -(c / 2) })
    };
    let n_candidates = (2 * window + 1) as u32 + free.is_some() as u32;
    let mut deepest = (0usize, Vec::<u32>::new());
    // nodes per sample, and which samples no free-joint value reaches
    let mut layer_nodes = vec![0u32; targets.len()];
    layer_nodes[0] = starts.len() as u32;
    let mut layer_empty: Vec<Option<bool>> = vec![None; targets.len()];
    let mut unreachable: Option<usize> = None;
    let mut exhausted = false;
    let mut parent_q = vec![0.0; n];
    while let Some(top) = stack.last_mut() {
        let (id, k, i) = (top.id, top.k as usize, top.i);
        if top.next == 0 {
            if s.nodes[id as usize].explored {
                stack.pop();
                continue;
            }
            s.nodes[id as usize].explored = true;
            if k > deepest.0 {
                deepest = (k, Vec::new());
            }
            if k == deepest.0 && deepest.1.len() < 64 {
                deepest.1.push(id);
            }
            if k == k_last {
                data.frozen = saved_frozen;
                return Ok(path_to(&s.nodes, id, n, targets.len()));
            }
        }
        if top.next >= n_candidates {
            stack.pop();
            // a dead end before an empty layer: if no value of the free joint reaches
            // the next sample at all, no path passes it (closed form, checked finely)
            if let Some(ik) = s.closed.as_deref()
                && k < k_last
                && layer_nodes[k + 1] == 0
                && layer_empty[k + 1].is_none()
            {
                let empty = s.layer_unreachable(ik, k + 1);
                layer_empty[k + 1] = Some(empty);
                if empty {
                    unreachable = Some(k + 1);
                    break;
                }
            }
            continue;
        }
        let c = top.next;
        top.next += 1;
        if s.nodes.len() >= sp.max_nodes {
            exhausted = true;
            break;
        }
        parent_q.copy_from_slice(&s.nodes[id as usize].q);
        let child = match offset_of(c) {
            None => s.free_step(k, &parent_q, &mut q, data),
            Some(d) => {
                let j = i as i64 + d;
                if j < 0 || j >= g as i64 {
                    None
                } else {
                    s.grid_step(k, j as u32, &parent_q, &mut q, data)
                }
            }
        };
        let Some((mut c, j)) = child else {
            continue;
        };
        if c == u32::MAX {
            // a new node (a node like it may be there but out of this parent's reach)
            c = s.nodes.len() as u32;
            layer_nodes[k + 1] += 1;
            s.cells.entry(((k + 1) as u32, j)).or_default().push(c);
            s.nodes.push(Node {
                q: q.clone(),
                parent: id,
                explored: false,
            });
        }
        s.nodes[c as usize].parent = id;
        stack.push(Frame {
            id: c,
            k: (k + 1) as u32,
            i: j,
            next: 0,
        });
    }
    // no path: how close did it come?
    data.frozen = None;
    let closest = match unreachable {
        Some(_) => None,
        None => s.closest_miss(&deepest, &mut q, data),
    };
    data.frozen = saved_frozen;
    Err((
        SearchFailure {
            families,
            nodes: s.nodes.len(),
            deepest: deepest.0,
            closest,
            exhausted,
        },
        unreachable.is_some(),
    ))
}

/// Golden-section search over the free joint's value in `[lo, hi]` for the solution
/// (from `solve_at`) whose largest joint step (`step_of`) is least; that solution
/// into `q`. False when no value in the interval has a solution.
fn least_step_free_value(
    mut solve_at: impl FnMut(f64, &mut [f64]) -> bool,
    step_of: impl Fn(&[f64]) -> f64,
    lo: f64,
    hi: f64,
    q: &mut [f64],
) -> bool {
    const EVALUATIONS: usize = 16;
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    let mut tmp = q.to_vec();
    let mut best = f64::INFINITY;
    let mut f = |v: f64, q: &mut [f64], best: &mut f64| -> f64 {
        if solve_at(v, &mut tmp) {
            let s = step_of(&tmp);
            if s < *best {
                *best = s;
                q.copy_from_slice(&tmp);
            }
            s
        } else {
            f64::INFINITY
        }
    };
    let (mut a, mut b) = (lo, hi);
    let mut c = b - phi * (b - a);
    let mut d = a + phi * (b - a);
    let (mut fc, mut fd) = (f(c, q, &mut best), f(d, q, &mut best));
    for _ in 2..EVALUATIONS {
        if fc <= fd {
            b = d;
            d = c;
            fd = fc;
            c = b - phi * (b - a);
            fc = f(c, q, &mut best);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + phi * (b - a);
            fd = f(d, q, &mut best);
        }
    }
    best.is_finite()
}

/// The grid value nearest the free joint of `q` (the grid is uniform).
fn grid_index(grid: &[f64], free: Option<usize>, q: &[f64]) -> u32 {
    match (free, grid) {
        (Some(f), [lo, .., hi]) => {
            let t = (q[f] - lo) / (hi - lo) * (grid.len() - 1) as f64;
            t.round().clamp(0.0, (grid.len() - 1) as f64) as u32
        }
        _ => 0,
    }
}

fn path_to(nodes: &[Node], last: u32, n: usize, samples: usize) -> Vec<f64> {
    let mut out = vec![0.0; n * samples];
    let mut id = last;
    let mut k = samples;
    while id != u32::MAX && k > 0 {
        k -= 1;
        out[k * n..(k + 1) * n].copy_from_slice(&nodes[id as usize].q);
        id = nodes[id as usize].parent;
    }
    out
}

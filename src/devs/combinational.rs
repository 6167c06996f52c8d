//! Combinational models: zero-delay responders evaluated along the route, in the step their
//! input arrives in (ARCHITECTURE.md §5, "Combinational models").
//!
//! A model that declares [`Atomic::combinational`](super::Atomic::combinational) answers an input
//! at once: after `δext` its `ta` is 0 (it has something to emit) or it keeps its schedule. An
//! ordinary kernel would spend one step per such link (`δext` at one step, `λ`/`δint` at the next,
//! at the same instant); a chain of k of them costs k steps. The kernel instead runs the same
//! transitions in the step of the input, in a topological order of the combinational models,
//! so that each one has received all of its inputs of the step before it is evaluated.
//!
//! The order is fixed when the simulation is built, from the routes between combinational
//! models (Kahn's algorithm, ties broken by model index, so it is deterministic). A model on a
//! loop of combinational models, or downstream of one, gets no rank and is simulated as an
//! ordinary model: a zero-delay loop cannot be settled within one step.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use super::flatten::RouteTable;

/// Rank of a model that is not evaluated combinationally.
const NONE: u32 = u32::MAX;

/// The combinational models' evaluation order and the ones waiting in the current step.
#[derive(Debug, Default)]
pub(crate) struct Combinational {
    /// Evaluation rank of each model ([`NONE`] for an ordinary model).
    rank: Vec<u32>,
    /// Model index of each rank.
    order: Vec<u32>,
    /// Ranks of the combinational models that received input in this step.
    pending: BinaryHeap<Reverse<u32>>,
    /// Models that declared themselves combinational but are on or below a zero-delay loop.
    demoted: Vec<u32>,
}

impl Combinational {
    /// Ranks the models whose `flags` are set, following the routes of their output ports
    /// (`out_base[m]..out_base[m + 1]` in `routes`).
    pub(crate) fn new(flags: &[bool], out_base: &[u32], routes: &RouteTable) -> Self {
        let n = flags.len();
        if !flags.iter().any(|&f| f) {
            // No rank table at all: `is` is then one length test (DEVStone pays nothing more).
            return Combinational::default();
        }
        let mut c = Combinational {
            rank: vec![NONE; n],
            ..Combinational::default()
        };
        // Edges between combinational models, as (from, to) in a CSR layout.
        let mut indegree = vec![0u32; n];
        let mut succ_start = vec![0u32; n + 1];
        let mut succ = Vec::new();
        for m in 0..n {
            if flags[m] {
                for g in out_base[m]..out_base[m + 1] {
                    for d in routes.dests(g as usize) {
                        if flags[d.model as usize] {
                            succ.push(d.model);
                            indegree[d.model as usize] += 1;
                        }
                    }
                }
            }
            succ_start[m + 1] = succ.len() as u32;
        }
        let mut ready: BinaryHeap<Reverse<u32>> = (0..n as u32)
            .filter(|&m| flags[m as usize] && indegree[m as usize] == 0)
            .map(Reverse)
            .collect();
        while let Some(Reverse(m)) = ready.pop() {
            c.rank[m as usize] = c.order.len() as u32;
            c.order.push(m);
            let (a, b) = (succ_start[m as usize], succ_start[m as usize + 1]);
            for &s in &succ[a as usize..b as usize] {
                indegree[s as usize] -= 1;
                if indegree[s as usize] == 0 {
                    ready.push(Reverse(s));
                }
            }
        }
        c.demoted = (0..n as u32)
            .filter(|&m| flags[m as usize] && c.rank[m as usize] == NONE)
            .collect();
        c
    }

    /// Whether model `m` is evaluated combinationally.
    #[inline]
    pub(crate) fn is(&self, m: u32) -> bool {
        self.rank.get(m as usize).is_some_and(|&r| r != NONE)
    }

    /// Marks combinational model `m` as having received input in this step (once per step:
    /// the caller pushes on the model's first message).
    #[inline]
    pub(crate) fn push(&mut self, m: u32) {
        self.pending.push(Reverse(self.rank[m as usize]));
    }

    /// The next model to evaluate: the pending model of lowest rank.
    #[inline]
    pub(crate) fn pop(&mut self) -> Option<u32> {
        self.pending.pop().map(|Reverse(r)| self.order[r as usize])
    }

    /// Forgets the pending models (after a failed step).
    pub(crate) fn clear_pending(&mut self) {
        self.pending.clear();
    }

    /// Models that asked to be combinational but are on or downstream of a loop of
    /// combinational models, and are simulated as ordinary models.
    pub(crate) fn demoted(&self) -> &[u32] {
        &self.demoted
    }
}

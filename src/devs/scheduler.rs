//! The future-event list: a [`priority_queue::PriorityQueue`] keyed by model index, ordered by
//! `(next time, model index)` so that ties at one instant come out in ascending index order.
//!
//! Models due at the instant being processed do not go through the heap: see
//! [`Simulation`](crate::devs::Simulation) ("now list").

use std::cmp::Reverse;
use std::hash::{BuildHasherDefault, Hasher};

use priority_queue::PriorityQueue;

use super::time::Time;

/// Identity hash for `u32` model indices: the queue's index map needs a hash, the keys are
/// already dense small integers, and SipHash would dominate the cost of a reschedule.
#[derive(Default, Clone, Copy)]
pub struct IndexHasher(u64);

impl Hasher for IndexHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | u64::from(b);
        }
    }
    fn write_u32(&mut self, i: u32) {
        // Spread the bits so hashbrown's top-7-bit tag is not constant for small indices.
        self.0 = u64::from(i).wrapping_mul(0x9E37_79B9_7F4A_7C15);
    }
}

/// Puts the imminent models of a step in ascending index order, as `sort_unstable` would, but
/// through a bitmap over the model indices when they are many: setting their bits and reading
/// them back costs O(k + n/64) for k indices out of n models, against O(k log k) for a
/// comparison sort (DEVStone HOmod 30×30 has ~6,300 imminent models per step out of 13,457, and
/// the sort was ~10 % of its run). The bitmap is all zeros between calls.
pub(crate) struct IndexSorter {
    words: Vec<u64>,
}

impl IndexSorter {
    /// A sorter for indices below `n`.
    pub fn new(n: usize) -> Self {
        IndexSorter {
            words: vec![0; n.div_ceil(64)],
        }
    }

    /// Sorts `v` in ascending order, duplicates kept. No allocation.
    pub fn sort(&mut self, v: &mut [u32]) {
        // Often sorted already: models rescheduled in index order at the instant (the now
        // list of DEVStone's zero-time cascades). The check stops at the first inversion.
        if v.windows(2).all(|w| w[0] <= w[1]) {
            return;
        }
        let k = v.len();
        // Below this a comparison sort is as cheap (and short sorts are insertion sorts).
        if k <= 16 || k * (k.ilog2() as usize) < self.words.len() {
            v.sort_unstable();
            return;
        }
        // Bits already set (duplicates), or'd together; an index out of range (which model
        // indices never are) counts as one.
        let mut clash = 0u64;
        for &m in v.iter() {
            let bit = 1u64 << (m & 63);
            match self.words.get_mut((m >> 6) as usize) {
                Some(word) => {
                    clash |= *word & bit;
                    *word |= bit;
                }
                None => clash = 1,
            }
        }
        if clash != 0 {
            // A duplicate (or an index out of range): clear what was set, sort instead.
            for &m in v.iter() {
                if let Some(word) = self.words.get_mut((m >> 6) as usize) {
                    *word = 0;
                }
            }
            v.sort_unstable();
            return;
        }
        let mut out = 0;
        for (w, word) in self.words.iter_mut().enumerate() {
            if *word == 0 {
                continue;
            }
            let mut x = std::mem::take(word);
            let base = (w as u32) << 6;
            while x != 0 {
                v[out] = base | x.trailing_zeros();
                out += 1;
                x &= x - 1;
            }
        }
        debug_assert_eq!(out, k);
    }
}

/// Min-queue of `(time, index)` over model indices.
pub struct Scheduler {
    pq: PriorityQueue<u32, Reverse<(Time, u32)>, BuildHasherDefault<IndexHasher>>,
}

impl Scheduler {
    /// An empty queue with room for `n` models.
    pub fn with_capacity(n: usize) -> Self {
        Scheduler {
            pq: PriorityQueue::with_capacity_and_default_hasher(n),
        }
    }
    /// Schedule (or reschedule) `model` at `t`. O(log n).
    #[inline]
    pub fn set(&mut self, model: u32, t: Time) {
        self.pq.push(model, Reverse((t, model)));
    }
    /// Remove `model` if present. O(log n).
    #[inline]
    pub fn remove(&mut self, model: u32) {
        self.pq.remove(&model);
    }
    /// Earliest scheduled time, or [`Time::INFINITY`].
    #[inline]
    pub fn peek_time(&self) -> Time {
        self.pq.peek().map_or(Time::INFINITY, |(_, p)| p.0 .0)
    }
    /// Pop the earliest model if it is due at `t`. O(log n).
    #[inline]
    pub fn pop_at(&mut self, t: Time) -> Option<u32> {
        match self.pq.peek() {
            Some((_, p)) if p.0 .0 == t => self.pq.pop().map(|(m, _)| m),
            _ => None,
        }
    }
    /// Number of scheduled models.
    pub fn len(&self) -> usize {
        self.pq.len()
    }
    /// True when nothing is scheduled.
    pub fn is_empty(&self) -> bool {
        self.pq.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Small deterministic generator (xorshift), for the sorter's inputs.
    fn draws(seed: u64, len: usize, below: u32) -> Vec<u32> {
        let mut x = seed | 1;
        (0..len)
            .map(|_| {
                x ^= x << 13;
                x ^= x >> 7;
                x ^= x << 17;
                (x % u64::from(below)) as u32
            })
            .collect()
    }

    #[test]
    fn index_sorter_matches_a_sort() {
        for (n, k, seed) in [
            (1, 1, 1),
            (64, 40, 2),
            (65, 60, 3),
            (1000, 10, 4),
            (1000, 900, 5),
            (13_457, 6_300, 6),
            (200, 150, 7),
        ] {
            let mut s = IndexSorter::new(n);
            // Distinct indices (the bitmap path), in a shuffled order.
            let mut v: Vec<u32> = draws(seed, k * 4, n as u32);
            v.sort_unstable();
            v.dedup();
            v.truncate(k);
            let mut shuffled = v.clone();
            let order = draws(seed + 100, shuffled.len(), u32::MAX);
            let mut keyed: Vec<(u32, u32)> = order.into_iter().zip(shuffled.drain(..)).collect();
            keyed.sort_unstable();
            let mut got: Vec<u32> = keyed.into_iter().map(|(_, m)| m).collect();
            s.sort(&mut got);
            assert_eq!(got, v, "n {n} k {k}");
            // With duplicates (the fallback): the same as sort_unstable, and the bitmap clean.
            let mut dup = draws(seed + 7, k + 3, n as u32);
            let mut want = dup.clone();
            want.sort_unstable();
            s.sort(&mut dup);
            assert_eq!(dup, want);
            assert!(s.words.iter().all(|&w| w == 0), "bitmap left dirty");
        }
    }

    #[test]
    fn index_sorter_keeps_a_sorted_list() {
        let mut s = IndexSorter::new(100);
        let mut v: Vec<u32> = vec![
            1, 1, 3, 7, 7, 8, 20, 21, 22, 23, 40, 41, 42, 50, 60, 70, 80, 99,
        ];
        let want = v.clone();
        s.sort(&mut v);
        assert_eq!(v, want);
        assert!(s.words.iter().all(|&w| w == 0));
    }

    #[test]
    fn index_sorter_out_of_range_falls_back() {
        let mut s = IndexSorter::new(10);
        let mut v: Vec<u32> = (0..200).rev().collect();
        s.sort(&mut v);
        assert_eq!(v, (0..200).collect::<Vec<u32>>());
        assert!(s.words.iter().all(|&w| w == 0));
    }

    #[test]
    fn ties_come_out_by_index() {
        let mut s = Scheduler::with_capacity(4);
        let t = Time::from_ticks(5);
        s.set(3, t);
        s.set(1, t);
        s.set(2, Time::from_ticks(1));
        s.set(0, Time::from_ticks(9));
        assert_eq!(s.peek_time(), Time::from_ticks(1));
        assert_eq!(s.pop_at(Time::from_ticks(1)), Some(2));
        assert_eq!(s.pop_at(t), Some(1));
        assert_eq!(s.pop_at(t), Some(3));
        assert_eq!(s.pop_at(t), None);
        s.set(0, Time::from_ticks(2));
        assert_eq!(s.peek_time(), Time::from_ticks(2));
        s.remove(0);
        assert!(s.is_empty());
    }
}

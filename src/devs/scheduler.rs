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

//! One-entry memo for pure functions of a few `f64` arguments, for blocks whose hot path
//! (an ODE derivative, a controller recompute) keeps asking the same question between inputs:
//! the battery's efficiency-table lookup for a held request, the controller's inversion of
//! the motor map for a held battery limit.

use std::cell::Cell;

/// Remembers the result for the last key (compared bit for bit, so NaN keys and `-0.0` are
/// distinct keys and nothing is ever wrongly shared). Cloning copies the entry.
#[derive(Clone, Debug, Default)]
pub struct Memo<const K: usize> {
    last: Cell<Option<([u64; K], f64)>>,
}

impl<const K: usize> Memo<K> {
    /// An empty memo.
    pub fn new() -> Self {
        Memo {
            last: Cell::new(None),
        }
    }

    /// `f()` for `key`, computed only when `key` differs from the last one. `f` must be a
    /// pure function of `key` (for the lifetime of the memo).
    #[inline]
    pub fn get(&self, key: [f64; K], f: impl FnOnce() -> f64) -> f64 {
        let bits = key.map(f64::to_bits);
        match self.last.get() {
            Some((k, v)) if k == bits => v,
            _ => {
                let v = f();
                self.last.set(Some((bits, v)));
                v
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn computes_once_per_distinct_key() {
        let m = Memo::<2>::new();
        let calls = Cell::new(0);
        let f = |a: f64, b: f64| {
            calls.set(calls.get() + 1);
            a * b
        };
        assert_eq!(m.get([2.0, 3.0], || f(2.0, 3.0)), 6.0);
        assert_eq!(m.get([2.0, 3.0], || f(2.0, 3.0)), 6.0);
        assert_eq!(calls.get(), 1);
        assert_eq!(m.get([2.0, 4.0], || f(2.0, 4.0)), 8.0);
        assert_eq!(m.get([2.0, 3.0], || f(2.0, 3.0)), 6.0);
        assert_eq!(calls.get(), 3, "one entry: switching keys recomputes");
        // 0.0 and -0.0 are different keys.
        m.get([0.0, 1.0], || 1.0);
        assert_eq!(m.get([-0.0, 1.0], || 2.0), 2.0);
        assert!(m.get([f64::NAN, 1.0], || f64::NAN).is_nan());
    }
}

//! Piecewise-constant power flows: what every zero-delay block (Inverter, Motor, Generator,
//! Engine) keeps to book its energies exactly.

use crate::devs::{Duration, Time};

/// `K` held powers \[W\] and the energies \[J\] they have carried since t = 0. Call
/// [`elapse`](Self::elapse) first in every transition (books `power × e`), then
/// [`set`](Self::set) the new powers; [`energy_at`](Self::energy_at) extrapolates to any later
/// time without changing anything.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldFlows<const K: usize> {
    power_w: [f64; K],
    energy_j: [f64; K],
    t_last: Time,
}

impl<const K: usize> Default for HeldFlows<K> {
    fn default() -> Self {
        HeldFlows {
            power_w: [0.0; K],
            energy_j: [0.0; K],
            t_last: Time::ZERO,
        }
    }
}

impl<const K: usize> HeldFlows<K> {
    /// Book the held powers over the elapsed time `e` and move the clock.
    pub fn elapse(&mut self, e: Duration) {
        let dt = e.as_secs();
        for (acc, p) in self.energy_j.iter_mut().zip(self.power_w) {
            *acc += p * dt;
        }
        self.t_last = self.t_last + e;
    }
    /// Hold new powers \[W\] from now on.
    pub fn set(&mut self, power_w: [f64; K]) {
        self.power_w = power_w;
    }
    /// The held powers \[W\].
    pub fn power_w(&self) -> [f64; K] {
        self.power_w
    }
    /// Energies \[J\] carried up to `t` (at or after the last transition).
    pub fn energy_at(&self, t: Time) -> [f64; K] {
        let dt = t.since(self.t_last).as_secs();
        std::array::from_fn(|i| self.energy_j[i] + self.power_w[i] * dt)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn books_power_times_elapsed_and_extrapolates() {
        let mut h = HeldFlows::<2>::default();
        h.set([10.0, -4.0]);
        h.elapse(Duration::from_secs(2.0).unwrap());
        h.set([1.0, 0.0]);
        let e = h.energy_at(Time::from_secs(5.0).unwrap());
        assert_eq!(e, [23.0, -8.0]);
        assert_eq!(h.power_w(), [1.0, 0.0]);
    }
}

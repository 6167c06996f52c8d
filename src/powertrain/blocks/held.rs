//! Piecewise-constant power flows: what every zero-delay block (Inverter, Motor, Generator,
//! Engine) keeps to book its energies exactly.

use crate::devs::{Duration, OutPort, Outbox, Time};
use crate::powertrain::signal::Msg;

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
    /// The time of the last [`elapse`](Self::elapse): the block's last transition.
    pub fn time(&self) -> Time {
        self.t_last
    }
    /// Energies \[J\] carried up to `t` (at or after the last transition).
    pub fn energy_at(&self, t: Time) -> [f64; K] {
        let dt = t.since(self.t_last).as_secs();
        std::array::from_fn(|i| self.energy_j[i] + self.power_w[i] * dt)
    }
}

/// The `K` output values a zero-delay block last emitted. Receivers hold them (from 0 at the
/// start), so the block owes an output while its current values differ: `ta` is 0 until `λ`
/// has sent the ones that changed and `δint` has recorded them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Emitted<const K: usize>([f64; K]);

impl<const K: usize> Default for Emitted<K> {
    fn default() -> Self {
        Emitted([0.0; K])
    }
}

impl<const K: usize> Emitted<K> {
    /// 0 while some of `now` has not been emitted, else ∞.
    pub fn ta(&self, now: [f64; K]) -> Duration {
        if now != self.0 {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    /// `λ`: sends on `ports[i]` each `now[i]` that differs from what was emitted.
    pub fn send_changed(&self, now: [f64; K], ports: [OutPort; K], out: &mut Outbox<'_, Msg>) {
        for i in 0..K {
            if now[i] != self.0[i] {
                out.send(ports[i], Msg::Value(now[i]));
            }
        }
    }
    /// `δint`: `now` has been emitted.
    pub fn record(&mut self, now: [f64; K]) {
        self.0 = now;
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

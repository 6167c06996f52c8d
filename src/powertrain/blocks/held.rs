//! Piecewise-constant power flows: what every zero-delay block (Inverter, Motor, Generator,
//! Engine) keeps to book its energies exactly, and the whole state of the one-input converters.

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

/// The state of a one-input, one-output zero-delay converter (Inverter, Generator): the held
/// `[input, output]` powers with their energies, and the output last emitted. On an input the
/// output is recomputed; while it differs from what receivers hold, `ta` is 0 and `λ` emits it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Conversion {
    flows: HeldFlows<2>,
    /// Output last emitted \[W\] (receivers start from 0).
    emitted_w: f64,
}

impl Conversion {
    /// Held input power \[W\].
    pub fn input_w(&self) -> f64 {
        self.flows.power_w()[0]
    }
    /// Held output power \[W\].
    pub fn output_w(&self) -> f64 {
        self.flows.power_w()[1]
    }
    /// `(input, output)` energies up to `t` \[J\].
    pub fn energies_j(&self, t: Time) -> (f64, f64) {
        let [i, o] = self.flows.energy_at(t);
        (i, o)
    }
    /// 0 while the output has not been emitted, else ∞.
    pub fn ta(&self) -> Duration {
        if self.output_w() != self.emitted_w {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    /// `δint`: the output has been emitted.
    pub fn emitted(&mut self) {
        self.emitted_w = self.output_w();
    }
    /// `δext`: books the held powers over `e`, then holds `input` \[W\] (if any) and its
    /// `convert`ed output.
    pub fn input(&mut self, e: Duration, input: Option<f64>, convert: impl Fn(f64) -> f64) {
        self.flows.elapse(e);
        if let Some(v) = input {
            self.flows.set([v, convert(v)]);
        }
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

//! Dividing a traction request between two electric machines (front and rear axle): a fixed
//! share, or the division that needs the least electrical power from the machines' own maps.

use super::machine::ElectricMachine;

/// Grid points of the search over the front machine's power (then refined by golden section
/// in the best cell).
const GRID: usize = 64;
/// Golden-section iterations in the best cell (the cell shrinks by 0.618 each).
const REFINE: usize = 40;

/// The front machine's part \[W\] of a motoring request `total_w` ≥ 0 that minimises the
/// electrical power `P_el,f(f) + P_el,r(total − f)` with `0 ≤ f ≤ max_front_w` and
/// `0 ≤ total − f ≤ max_rear_w` (limits \[W\] at the current speed). A request beyond both
/// limits returns the front limit (the rest goes to the rear and is clamped there).
/// Deterministic: a fixed grid, then a fixed number of golden-section steps.
pub fn optimal_front_w(
    front: &ElectricMachine,
    rear: &ElectricMachine,
    total_w: f64,
    max_front_w: f64,
    max_rear_w: f64,
) -> f64 {
    let lo = (total_w - max_rear_w).max(0.0);
    let hi = total_w.min(max_front_w);
    if hi <= lo || hi.is_nan() || lo.is_nan() {
        return hi.max(0.0).min(max_front_w);
    }
    let cost =
        |f: f64| front.electrical_power_for_mech(f) + rear.electrical_power_for_mech(total_w - f);
    let step = (hi - lo) / GRID as f64;
    let (mut best_k, mut best) = (0, f64::INFINITY);
    for k in 0..=GRID {
        let f = if k == GRID { hi } else { lo + step * k as f64 };
        let c = cost(f);
        if c < best {
            best = c;
            best_k = k;
        }
    }
    let at = |k: usize| if k >= GRID { hi } else { lo + step * k as f64 };
    let (mut a, mut b) = (at(best_k.saturating_sub(1)), at(best_k + 1));
    let mut f_best = at(best_k);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (cost(c), cost(d));
    for _ in 0..REFINE {
        if fc < fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = cost(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = cost(d);
        }
    }
    for f in [c, d] {
        let v = cost(f);
        if v < best {
            best = v;
            f_best = f;
        }
    }
    f_best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::powertrain::physics::map::EfficiencyMap;

    fn machine(max: f64) -> ElectricMachine {
        ElectricMachine {
            max_power_w: max,
            efficiency: EfficiencyMap::map(vec![0.0, 0.1, 0.5, 1.0], vec![0.6, 0.85, 0.95, 0.9])
                .unwrap(),
            regen_efficiency: None,
            torque_limit: None,
        }
    }

    #[test]
    fn optimal_split_is_no_worse_than_any_grid_split_and_respects_limits() {
        let (f, r) = (machine(100e3), machine(60e3));
        for total in [1e3, 8e3, 40e3, 90e3, 150e3] {
            let x = optimal_front_w(&f, &r, total, 100e3, 60e3);
            assert!(x >= (total - 60e3).max(0.0) - 1e-9 && x <= total.min(100e3) + 1e-9);
            let c = f.electrical_power_for_mech(x) + r.electrical_power_for_mech(total - x);
            for k in 0..=1000 {
                let y = (total - 60e3).max(0.0)
                    + (total.min(100e3) - (total - 60e3).max(0.0)) * k as f64 / 1000.0;
                let cy = f.electrical_power_for_mech(y) + r.electrical_power_for_mech(total - y);
                assert!(
                    c <= cy + 1e-9 * total,
                    "{total}: {x} costs {c}, {y} costs {cy}"
                );
            }
        }
    }

    #[test]
    fn at_light_load_one_machine_does_the_work() {
        // Efficiency rises with load below 50 %: 10 kW on one 100 kW machine (η 0.85) beats
        // 5 + 5 kW (η 0.725 each).
        let m = machine(100e3);
        let x = optimal_front_w(&m, &m, 10e3, 100e3, 100e3);
        assert!(!(1.0..=10e3 - 1.0).contains(&x), "{x}");
    }
}

//! Sharing a DC bus's net demand between storage terminals (battery packs, or DC/DC converters
//! in front of them): the [`Sharing`] rules and the water-filling that keeps every terminal
//! within its limit.
//!
//! The demand `D` \[W\] is positive when the terminals must discharge (the loads exceed the
//! sources) and negative when they must take charge. Each terminal has a capacity and the
//! discharge and charge powers it can take now (magnitudes; 0 at a SOC bound). A rule gives
//! each terminal a weight; terminals get `D·wᵢ/Σw` until one reaches its limit, which it then
//! keeps while the rest is shared among the others ("water-filling"), so the served total is
//! `min(|D|, Σ limits)` whatever the rule. A demand beyond every limit is still passed on, in
//! proportion to capacity: each pack then books what it could not deliver as unserved, as a
//! single pack does.
//!
//! ```
//! use evdevs::powertrain::physics::sharing::{share, Sharing, Terminal};
//!
//! let t = [
//!     Terminal { capacity_j: 3.0, max_discharge_w: 1000.0, max_charge_w: 1000.0 },
//!     Terminal { capacity_j: 1.0, max_discharge_w: 100.0, max_charge_w: 1000.0 },
//! ];
//! let mut p = [0.0; 2];
//! share(Sharing::Capacity, 800.0, &t, &mut p);
//! assert_eq!(p, [700.0, 100.0]); // 600/200 by capacity; the small pack stops at 100 W
//! share(Sharing::Priority, 800.0, &t, &mut p);
//! assert_eq!(p, [800.0, 0.0]);
//! ```

use serde::{Deserialize, Serialize};

/// How a bus shares its net demand between its storage terminals.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum Sharing {
    /// In proportion to the packs' energy capacities: packs that start at the same SOC move
    /// together (the default).
    #[default]
    Capacity,
    /// In proportion to the power each terminal can take now (discharge or charge limit):
    /// every terminal reaches its limit at the same time.
    PowerLimit,
    /// In the listed order: the first terminal takes what it can, the next the rest, …; list
    /// an energy pack first and a high-power pack second, and the second takes the peaks.
    Priority,
}

/// One storage terminal as the bus sees it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Terminal {
    /// Energy capacity \[J\], ≥ 0.
    pub capacity_j: f64,
    /// Discharge power it can deliver now \[W\], ≥ 0 (∞: unlimited).
    pub max_discharge_w: f64,
    /// Charge power it can take now \[W\], ≥ 0 (a magnitude; ∞: unlimited).
    pub max_charge_w: f64,
}

/// Writes each terminal's share of `demand_w` \[W\] (positive discharging) into `out`
/// (`out.len() == terminals.len()`); the shares sum to `demand_w` (to rounding). Allocation
/// free.
pub fn share(rule: Sharing, demand_w: f64, terminals: &[Terminal], out: &mut [f64]) {
    debug_assert_eq!(terminals.len(), out.len());
    out.iter_mut().for_each(|o| *o = 0.0);
    let n = terminals.len();
    if n == 0 || demand_w == 0.0 || !demand_w.is_finite() {
        return;
    }
    let sign = demand_w.signum();
    let d = demand_w.abs();
    let limit = |t: &Terminal| {
        let l = if sign > 0.0 {
            t.max_discharge_w
        } else {
            t.max_charge_w
        };
        if l.is_nan() {
            0.0
        } else {
            l.max(0.0)
        }
    };
    let served = match rule {
        Sharing::Priority => {
            let mut served = 0.0;
            for (o, t) in out.iter_mut().zip(terminals) {
                let take = limit(t).min(d - served);
                *o = take;
                served += take;
            }
            served
        }
        Sharing::Capacity => water_fill(d, terminals, out, |t| t.capacity_j, limit),
        Sharing::PowerLimit => {
            if terminals.iter().all(|t| limit(t).is_finite()) {
                water_fill(d, terminals, out, limit, limit)
            } else {
                water_fill(d, terminals, out, |t| t.capacity_j, limit)
            }
        }
    };
    // Beyond every limit: pass the excess on in proportion to capacity (equal shares if no
    // capacity is known); the last terminal takes the rounding.
    if served < d {
        let excess = d - served;
        let total: f64 = terminals.iter().map(|t| t.capacity_j.max(0.0)).sum();
        let mut given = 0.0;
        for (i, (o, t)) in out.iter_mut().zip(terminals).enumerate() {
            let x = if i + 1 == n {
                excess - given
            } else if total > 0.0 {
                excess * t.capacity_j.max(0.0) / total
            } else {
                excess / n as f64
            };
            *o += x;
            given += x;
        }
    }
    out.iter_mut().for_each(|o| *o *= sign);
}

/// Shares `d` ≥ 0 by `weight` within `limit`; returns the total served (`min(d, Σ limits)`).
fn water_fill(
    d: f64,
    terminals: &[Terminal],
    out: &mut [f64],
    weight: impl Fn(&Terminal) -> f64,
    limit: impl Fn(&Terminal) -> f64,
) -> f64 {
    let n = terminals.len();
    // `out[i]` < 0 marks "still active" during the loop.
    for (o, t) in out.iter_mut().zip(terminals) {
        *o = if limit(t) > 0.0 && weight(t) > 0.0 && weight(t).is_finite() {
            -1.0
        } else {
            0.0
        };
    }
    for _ in 0..n {
        let fixed: f64 = out.iter().filter(|o| **o >= 0.0).sum();
        let rest = d - fixed;
        let w: f64 = terminals
            .iter()
            .zip(out.iter())
            .filter(|(_, o)| **o < 0.0)
            .map(|(t, _)| weight(t))
            .sum();
        if !(w > 0.0 && w.is_finite()) || rest <= 0.0 {
            break;
        }
        // Saturate every active terminal whose share exceeds its limit, then share again.
        let mut saturated = false;
        for (o, t) in out.iter_mut().zip(terminals) {
            if *o < 0.0 && rest * (weight(t) / w) > limit(t) {
                *o = limit(t);
                saturated = true;
            }
        }
        if !saturated {
            let last = out.iter().rposition(|o| *o < 0.0);
            let mut given = 0.0;
            for (i, (o, t)) in out.iter_mut().zip(terminals).enumerate() {
                if *o < 0.0 {
                    let x = if Some(i) == last {
                        rest - given
                    } else {
                        (rest * (weight(t) / w)).min(rest - given)
                    };
                    *o = x;
                    given += x;
                }
            }
            break;
        }
    }
    for o in out.iter_mut() {
        if *o < 0.0 {
            *o = 0.0;
        }
    }
    out.iter().sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(cap: f64, dis: f64, chg: f64) -> Terminal {
        Terminal {
            capacity_j: cap,
            max_discharge_w: dis,
            max_charge_w: chg,
        }
    }

    #[test]
    fn one_terminal_takes_the_whole_demand_exactly() {
        let mut p = [0.0];
        for rule in [Sharing::Capacity, Sharing::PowerLimit, Sharing::Priority] {
            share(rule, 12_345.678, &[t(7.0, 1e5, 1e5)], &mut p);
            assert_eq!(p[0], 12_345.678);
            share(rule, -0.1, &[t(7.0, 1e5, 1e5)], &mut p);
            assert_eq!(p[0], -0.1);
        }
    }

    #[test]
    fn capacity_shares_in_proportion_and_water_fills_at_limits() {
        let ts = [t(60.0, 1e6, 1e6), t(20.0, 1e6, 5_000.0), t(20.0, 1e6, 1e6)];
        let mut p = [0.0; 3];
        share(Sharing::Capacity, 10_000.0, &ts, &mut p);
        assert!((p[0] - 6_000.0).abs() < 1e-9 && (p[1] - 2_000.0).abs() < 1e-9);
        assert!((p.iter().sum::<f64>() - 10_000.0).abs() < 1e-9);
        // Charging 40 kW: the middle pack stops at 5 kW, the other two share 35 kW 3:1.
        share(Sharing::Capacity, -40_000.0, &ts, &mut p);
        assert_eq!(p[1], -5_000.0);
        assert!((p[0] + 26_250.0).abs() < 1e-9, "{p:?}");
        assert!((p.iter().sum::<f64>() + 40_000.0).abs() < 1e-9);
    }

    #[test]
    fn power_limit_reaches_every_limit_together() {
        let ts = [t(1.0, 30_000.0, 0.0), t(100.0, 10_000.0, 0.0)];
        let mut p = [0.0; 2];
        share(Sharing::PowerLimit, 20_000.0, &ts, &mut p);
        assert!((p[0] - 15_000.0).abs() < 1e-9 && (p[1] - 5_000.0).abs() < 1e-9);
        // No charge accepted: the excess goes by capacity (the packs book it as unserved).
        share(Sharing::PowerLimit, -1_010.0, &ts, &mut p);
        assert!(
            (p[0] + 10.0).abs() < 1e-9 && (p[1] + 1_000.0).abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn priority_fills_in_order_and_blocked_terminals_get_nothing() {
        let ts = [t(50.0, 0.0, 1e4), t(5.0, 2e4, 1e4), t(5.0, 1e5, 1e4)];
        let mut p = [0.0; 3];
        share(Sharing::Priority, 30_000.0, &ts, &mut p);
        assert_eq!(p, [0.0, 20_000.0, 10_000.0]);
        share(Sharing::Capacity, 30_000.0, &ts, &mut p);
        assert_eq!(p[0], 0.0);
        assert!((p[1] - 15_000.0).abs() < 1e-9);
    }

    /// Regression (review of issue 10): a huge weight overflowed `rest·w/W` to ∞, saturated
    /// the terminal and returned shares that did not sum to the demand.
    #[test]
    fn huge_weights_still_share_exactly_the_demand() {
        let ts = [t(1.0, 3e4, 3e4), t(1.0, 1e305, 1e305)];
        let mut p = [0.0; 2];
        for rule in [Sharing::PowerLimit, Sharing::Capacity] {
            share(rule, 1e4, &ts, &mut p);
            assert!((p[0] + p[1] - 1e4).abs() < 1e-9, "{rule:?}: {p:?}");
            assert!(p.iter().all(|x| x.is_finite() && *x >= 0.0), "{p:?}");
        }
        let big = [t(1e300, 1e4, 1e4), t(1e300, 1e4, 1e4)];
        share(Sharing::Capacity, 1e4, &big, &mut p);
        assert!(
            (p[0] - 5e3).abs() < 1e-9 && (p[1] - 5e3).abs() < 1e-9,
            "{p:?}"
        );
    }

    #[test]
    fn nothing_to_share_gives_zeros() {
        let mut p = [1.0; 2];
        share(Sharing::Capacity, 0.0, &[t(1.0, 1.0, 1.0); 2], &mut p);
        assert_eq!(p, [0.0, 0.0]);
        share(Sharing::Capacity, f64::NAN, &[t(1.0, 1.0, 1.0); 2], &mut p);
        assert_eq!(p, [0.0, 0.0]);
    }
}

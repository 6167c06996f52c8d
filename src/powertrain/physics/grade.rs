//! The grade profile of a road ([`GradeProfile`]): the Road block's parameter, and a vehicle
//! fact (the DP optimum follows the same grade as the forward model).

use serde::{Deserialize, Serialize};

/// The grade along the run (see the Road block, `powertrain::blocks::road`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum GradeProfile {
    /// Grade 0 throughout.
    #[default]
    Flat,
    /// `(t [s], grade [-])` points, times ≥ 0 strictly increasing; piecewise constant.
    ByTime(Vec<(f64, f64)>),
    /// `(x [m], grade [-])` points, positions ≥ 0 strictly increasing; piecewise constant.
    ByDistance(Vec<(f64, f64)>),
    /// The drive cycle's grade column (the loader passes the cycle to the Road).
    FromCycle,
}

/// The grade [-] of piecewise-constant `points` at `s` (a time or a position): the value of
/// the last point at or before `s`, 0 before the first.
pub fn piecewise_at(points: &[(f64, f64)], s: f64) -> f64 {
    let k = points.partition_point(|p| p.0 <= s);
    if k == 0 {
        0.0
    } else {
        points[k - 1].1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn piecewise_grade_holds_each_value_from_its_point() {
        let p = [(0.0, 0.01), (10.0, -0.02)];
        assert_eq!(piecewise_at(&p, -1.0), 0.0);
        assert_eq!(piecewise_at(&p, 0.0), 0.01);
        assert_eq!(piecewise_at(&p, 9.99), 0.01);
        assert_eq!(piecewise_at(&p, 10.0), -0.02);
        assert_eq!(piecewise_at(&[], 3.0), 0.0);
    }
}

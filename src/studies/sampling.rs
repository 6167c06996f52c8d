//! The points of a study: a full-factorial grid, or a seeded Latin hypercube.

use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use serde::Deserialize;

use super::study::{linspace, ParamValue, Parameter, Values, MAX_POINTS};

/// Most points of a Latin hypercube (10⁷): its values are drawn at once and kept, 80 MB per
/// parameter at the limit (a grid's points are computed from their index and may number
/// [`MAX_POINTS`]).
pub const MAX_LHS_POINTS: u64 = 10_000_000;

/// How the points of a study are drawn.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Sampling {
    /// Every combination of the parameters' values (`Linspace` or `List`). The first parameter
    /// varies slowest: point `i` is the mixed-radix number `i` with the last parameter as its
    /// lowest digit (the order of nested loops written in the parameters' order).
    #[default]
    Grid,
    /// `points` points over the parameters' `Range`s: each range is cut into `points` equal
    /// strata and every stratum holds exactly one point, at a uniformly drawn position inside
    /// it; the strata of the parameters are paired by independent random permutations. The
    /// same `seed` gives the same points, on every machine.
    LatinHypercube {
        /// Number of points.
        points: u64,
        /// Seed of the random draws (ChaCha8).
        seed: u64,
    },
}

/// One axis of a grid: a `Linspace` kept as its bounds (its values computed when asked for,
/// so a 10⁶-value axis costs nothing), or the values of a `List`.
#[derive(Clone, Debug, PartialEq)]
pub enum Axis {
    /// `count` evenly spaced numbers from `start` to `end`.
    Linspace {
        /// First value.
        start: f64,
        /// Last value.
        end: f64,
        /// How many.
        count: u64,
    },
    /// These values.
    Values(Vec<ParamValue>),
}

impl Axis {
    /// Number of values.
    pub fn len(&self) -> u64 {
        match self {
            Axis::Linspace { count, .. } => *count,
            Axis::Values(v) => v.len() as u64,
        }
    }

    /// Whether the axis has no value.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Value `i` (`i < len()`).
    pub fn get(&self, i: u64) -> ParamValue {
        match self {
            Axis::Linspace { start, end, count } => {
                ParamValue::Number(linspace(*start, *end, *count, i))
            }
            Axis::Values(v) => v[i as usize].clone(),
        }
    }
}

/// The points of a study, computed once: a grid is kept as its axes (point `i` is computed
/// when asked for), a Latin hypercube as its values.
#[derive(Clone, Debug)]
pub enum Points {
    /// A full-factorial grid: the values of each parameter.
    Grid(Vec<Axis>),
    /// A Latin hypercube: `values[j][i]` is parameter `j` at point `i`.
    Lhs(Vec<Vec<f64>>),
}

impl Points {
    /// The points of `parameters` drawn as `sampling` says; the error says what does not fit.
    pub fn new(parameters: &[Parameter], sampling: &Sampling) -> Result<Points, String> {
        match sampling {
            Sampling::Grid => {
                // Counted before any value is made: a count of 10¹⁰ is an error, not an
                // allocation.
                let mut n: u64 = 1;
                for p in parameters {
                    let count = match &p.values {
                        Values::Linspace { count, .. } => *count,
                        Values::List(items) => items.len() as u64,
                        Values::Range { .. } => {
                            return Err(format!(
                                "parameter \"{}\" has a Range: a Grid needs Linspace or List \
                                 values (a Range is for sampling: LatinHypercube(points: N, \
                                 seed: S))",
                                p.path
                            ))
                        }
                    };
                    n = n.saturating_mul(count);
                }
                if n > MAX_POINTS {
                    return Err(format!(
                        "the grid has {n} points, more than the {MAX_POINTS} a study may have"
                    ));
                }
                Ok(Points::Grid(
                    parameters
                        .iter()
                        .map(|p| match &p.values {
                            Values::Linspace { start, end, count } => Axis::Linspace {
                                start: *start,
                                end: *end,
                                count: *count,
                            },
                            _ => Axis::Values(p.discrete().unwrap_or_default()),
                        })
                        .collect(),
                ))
            }
            Sampling::LatinHypercube { points, seed } => {
                if *points == 0 || *points > MAX_LHS_POINTS {
                    return Err(format!(
                        "LatinHypercube points must be in 1..={MAX_LHS_POINTS}, got {points} \
                         (its points are drawn and held in memory, 8 bytes per point and \
                         parameter; split a larger design into several studies with other seeds)"
                    ));
                }
                if parameters.is_empty() {
                    return Err(
                        "LatinHypercube samples parameters: give at least one, with \
                                values: Range(min: .., max: ..) (a study without parameters is \
                                one point: sampling: Grid)"
                            .into(),
                    );
                }
                let mut ranges = Vec::with_capacity(parameters.len());
                for p in parameters {
                    match p.values {
                        Values::Range { min, max } => ranges.push((min, max)),
                        _ => {
                            return Err(format!(
                                "parameter \"{}\": LatinHypercube samples Range(min: .., max: ..) \
                                 values (Linspace and List are for a Grid)",
                                p.path
                            ))
                        }
                    }
                }
                Ok(Points::Lhs(latin_hypercube(&ranges, *points, *seed)))
            }
        }
    }

    /// Number of points.
    pub fn len(&self) -> u64 {
        match self {
            Points::Grid(axes) => axes.iter().map(Axis::len).product(),
            Points::Lhs(values) => values.first().map_or(0, |v| v.len() as u64),
        }
    }

    /// Whether there is no point.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The parameter values of point `i` (`i < len()`), in the parameters' order, into `out`.
    pub fn point_into(&self, i: u64, out: &mut Vec<ParamValue>) {
        out.clear();
        match self {
            Points::Grid(axes) => {
                let mut rest = i;
                let start = out.len();
                for axis in axes.iter().rev() {
                    let n = axis.len();
                    out.push(axis.get(rest % n));
                    rest /= n;
                }
                out[start..].reverse();
            }
            Points::Lhs(values) => {
                out.extend(values.iter().map(|v| ParamValue::Number(v[i as usize])));
            }
        }
    }

    /// The parameter values of point `i`.
    pub fn point(&self, i: u64) -> Vec<ParamValue> {
        let mut v = Vec::new();
        self.point_into(i, &mut v);
        v
    }
}

/// A Latin hypercube of `n` points over `ranges` (`(min, max)` each): for each parameter in
/// order, a random permutation of the strata, then one uniform draw per point.
pub(crate) fn latin_hypercube(ranges: &[(f64, f64)], n: u64, seed: u64) -> Vec<Vec<f64>> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let n = n as usize;
    let mut strata: Vec<usize> = (0..n).collect();
    ranges
        .iter()
        .map(|&(min, max)| {
            strata.shuffle(&mut rng);
            strata
                .iter()
                .map(|&k| {
                    let u: f64 = rng.random();
                    let x = min + (max - min) * ((k as f64 + u) / n as f64);
                    // Rounding must not leave the range.
                    x.clamp(min, max)
                })
                .collect()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(path: &str, values: Values) -> Parameter {
        Parameter {
            path: path.into(),
            values,
        }
    }

    #[test]
    fn grid_is_row_major_in_the_parameters_order() {
        let ps = [
            param(
                "a.x",
                Values::Linspace {
                    start: 0.0,
                    end: 2.0,
                    count: 3,
                },
            ),
            param(
                "b.y",
                Values::List(vec![
                    super::super::study::ListItem::Number(10.0),
                    super::super::study::ListItem::Ron("Some(1.0)".into()),
                ]),
            ),
        ];
        let pts = Points::new(&ps, &Sampling::Grid).unwrap();
        assert_eq!(pts.len(), 6);
        let all: Vec<Vec<ParamValue>> = (0..6).map(|i| pts.point(i)).collect();
        assert_eq!(
            all[0],
            vec![ParamValue::Number(0.0), ParamValue::Number(10.0)]
        );
        assert_eq!(
            all[1],
            vec![ParamValue::Number(0.0), ParamValue::Ron("Some(1.0)".into())]
        );
        assert_eq!(
            all[2],
            vec![ParamValue::Number(1.0), ParamValue::Number(10.0)]
        );
        assert_eq!(
            all[5],
            vec![ParamValue::Number(2.0), ParamValue::Ron("Some(1.0)".into())]
        );
        // Every combination exactly once.
        for (i, a) in all.iter().enumerate() {
            assert!(!all[i + 1..].contains(a));
        }
    }

    #[test]
    fn grid_without_parameters_is_one_point() {
        let pts = Points::new(&[], &Sampling::Grid).unwrap();
        assert_eq!(pts.len(), 1);
        assert!(pts.point(0).is_empty());
    }

    #[test]
    fn latin_hypercube_has_one_point_per_stratum_per_parameter() {
        let ps = [
            param("a.x", Values::Range { min: 1.0, max: 3.0 }),
            param(
                "b.y",
                Values::Range {
                    min: -5.0,
                    max: 5.0,
                },
            ),
        ];
        let n = 97;
        let s = Sampling::LatinHypercube { points: n, seed: 7 };
        let Points::Lhs(v) = Points::new(&ps, &s).unwrap() else {
            panic!("not an LHS")
        };
        for (j, &(min, max)) in [(1.0, 3.0), (-5.0, 5.0)].iter().enumerate() {
            let mut seen = vec![0u32; n as usize];
            for &x in &v[j] {
                assert!((min..=max).contains(&x));
                let k = (((x - min) / (max - min)) * n as f64).floor() as usize;
                seen[k.min(n as usize - 1)] += 1;
            }
            assert!(seen.iter().all(|&c| c == 1), "parameter {j}: {seen:?}");
        }
        // Seeded: the same seed gives the same points, another seed others.
        let Points::Lhs(again) = Points::new(&ps, &s).unwrap() else {
            panic!()
        };
        assert_eq!(v, again);
        let other = Sampling::LatinHypercube { points: n, seed: 8 };
        let Points::Lhs(w) = Points::new(&ps, &other).unwrap() else {
            panic!()
        };
        assert_ne!(v, w);
        // The parameters are not paired in the same order.
        assert_ne!(
            v[0].iter().map(|x| (x - 1.0) / 2.0).collect::<Vec<_>>(),
            v[1].iter().map(|y| (y + 5.0) / 10.0).collect::<Vec<_>>()
        );
    }

    #[test]
    fn sampling_and_values_must_match() {
        let range = [param("a.x", Values::Range { min: 0.0, max: 1.0 })];
        assert!(Points::new(&range, &Sampling::Grid)
            .unwrap_err()
            .contains("LatinHypercube"));
        let lin = [param(
            "a.x",
            Values::Linspace {
                start: 0.0,
                end: 1.0,
                count: 2,
            },
        )];
        let lhs = Sampling::LatinHypercube { points: 5, seed: 1 };
        assert!(Points::new(&lin, &lhs).unwrap_err().contains("Range"));
        // Without parameters a hypercube would have no point at all.
        assert!(Points::new(&[], &lhs).unwrap_err().contains("at least one"));
    }
}

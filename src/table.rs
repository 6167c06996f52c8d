//! Validated lookup tables, used by the drive cycles and the powertrain physics alike: the
//! piecewise-linear [`Table1D`] (e.g. OCV(SOC)), the bilinear [`Table2D`] (e.g. battery
//! efficiency over C-rate × temperature), and the clamped linear interpolation under both.
//!
//! Tables are validated when they are built (and when they are deserialised, through
//! `#[serde(try_from = ...)]`, so a RON loader reports the error at the table's position) and
//! **clamp** outside their grid: a query below the first grid point returns the first value,
//! above the last returns the last (FASTSim's `Extrapolate::Clamp`). A NaN query returns NaN.
//!
//! ```
//! use evdevs::table::Table1D;
//!
//! let ocv = Table1D::new(vec![0.0, 1.0], vec![3.0, 4.2])?; // OCV(SOC) \[V\]
//! assert!((ocv.eval(0.5) - 3.6).abs() < 1e-12);
//! assert_eq!(ocv.eval(2.0), 4.2); // clamped
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use serde::{Deserialize, Serialize};

/// Why a table could not be built. Locations read like `x[3]` or `values[2][1]`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum TableError {
    /// A grid has fewer than two points.
    #[error("{axis}: a table needs at least 2 points, found {len}")]
    TooFewPoints {
        /// The grid (`x`, `y`, …).
        axis: String,
        /// Its length.
        len: usize,
    },
    /// Two arrays that must have the same length do not.
    #[error("{axis} has {len} values but {expected_axis} has {expected}")]
    LengthMismatch {
        /// The array of the wrong length.
        axis: String,
        /// Its length.
        len: usize,
        /// The array it must match.
        expected_axis: String,
        /// The required length.
        expected: usize,
    },
    /// A value is NaN or infinite.
    #[error("{at} = {value} is not finite")]
    NotFinite {
        /// Location, e.g. `eff[2]`.
        at: String,
        /// The value.
        value: f64,
    },
    /// A grid is not strictly increasing.
    #[error("grid must be strictly increasing: {at} = {value} does not exceed the previous point {previous}")]
    NotIncreasing {
        /// Location of the offending point.
        at: String,
        /// Its value.
        value: f64,
        /// The point before it.
        previous: f64,
    },
    /// An efficiency is outside (0, 1].
    #[error("{at} = {value}: an efficiency must be in (0, 1]")]
    EfficiencyOutOfRange {
        /// Location, e.g. `eff[0]` or `Constant`.
        at: String,
        /// The value.
        value: f64,
    },
}

pub(crate) fn check_finite(axis: &str, v: &[f64]) -> Result<(), TableError> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(TableError::NotFinite {
            at: format!("{axis}[{i}]"),
            value: v[i],
        }),
        None => Ok(()),
    }
}

/// A grid must have ≥ 2 finite, strictly increasing points.
fn check_grid(axis: &str, g: &[f64]) -> Result<(), TableError> {
    if g.len() < 2 {
        return Err(TableError::TooFewPoints {
            axis: axis.into(),
            len: g.len(),
        });
    }
    check_finite(axis, g)?;
    match g.windows(2).position(|w| w[1] <= w[0]) {
        Some(i) => Err(TableError::NotIncreasing {
            at: format!("{axis}[{}]", i + 1),
            value: g[i + 1],
            previous: g[i],
        }),
        None => Ok(()),
    }
}

fn check_len(
    axis: &str,
    len: usize,
    expected_axis: &str,
    expected: usize,
) -> Result<(), TableError> {
    if len == expected {
        Ok(())
    } else {
        Err(TableError::LengthMismatch {
            axis: axis.into(),
            len,
            expected_axis: expected_axis.into(),
            expected,
        })
    }
}

pub(crate) fn check_efficiency(at: impl FnOnce() -> String, value: f64) -> Result<(), TableError> {
    if value > 0.0 && value <= 1.0 {
        Ok(())
    } else {
        Err(TableError::EfficiencyOutOfRange { at: at(), value })
    }
}

/// Segment index `i` and weight `w ∈ [0, 1]` such that `x ≈ (1 − w)·g[i] + w·g[i+1]`,
/// clamped to the grid. `g` is a valid grid (≥ 2 points, increasing); `x` is not NaN.
fn bracket(g: &[f64], x: f64) -> (usize, f64) {
    let n = g.len();
    if x <= g[0] {
        (0, 0.0)
    } else if x >= g[n - 1] {
        (n - 2, 1.0)
    } else {
        // First index with g[i] > x; 1 ≤ i ≤ n − 1 here.
        let i = g.partition_point(|&gi| gi <= x);
        (i - 1, (x - g[i - 1]) / (g[i] - g[i - 1]))
    }
}

/// [`bracket`] trying the segment `*hint`, the next and the previous one before searching, and
/// leaving the segment found in `*hint`: O(1) for queries that move forward slowly, such as a
/// drive cycle read at increasing times. Same result as `bracket`, bit for bit.
fn bracket_hinted(g: &[f64], x: f64, hint: &mut usize) -> (usize, f64) {
    let n = g.len();
    if x <= g[0] || x >= g[n - 1] {
        return bracket(g, x);
    }
    let h = *hint;
    let i = if h + 1 < n && g[h] <= x && x < g[h + 1] {
        h + 1
    } else if h + 2 < n && g[h + 1] <= x && x < g[h + 2] {
        h + 2
    } else if h >= 1 && h < n && g[h - 1] <= x && x < g[h] {
        h
    } else {
        g.partition_point(|&gi| gi <= x)
    };
    *hint = i - 1;
    (i - 1, (x - g[i - 1]) / (g[i] - g[i - 1]))
}

/// [`interp_clamped`] with a segment cursor ([`bracket_hinted`]); same result, bit for bit.
pub(crate) fn interp_clamped_hinted(xs: &[f64], ys: &[f64], x: f64, hint: &mut usize) -> f64 {
    debug_assert!(xs.len() >= 2 && xs.len() == ys.len());
    if x.is_nan() {
        return f64::NAN;
    }
    let (i, w) = bracket_hinted(xs, x, hint);
    (1.0 - w) * ys[i] + w * ys[i + 1]
}

/// Linear interpolation of `(xs, ys)` at `x`, clamped at both ends; NaN for a NaN `x`.
/// `xs` must be a valid grid and `ys.len() == xs.len()` (not checked in release builds).
pub(crate) fn interp_clamped(xs: &[f64], ys: &[f64], x: f64) -> f64 {
    debug_assert!(xs.len() >= 2 && xs.len() == ys.len());
    if x.is_nan() {
        return f64::NAN;
    }
    let (i, w) = bracket(xs, x);
    (1.0 - w) * ys[i] + w * ys[i + 1]
}

/// Serde form of [`Table1D`]: `(x: [...], y: [...])`.
#[derive(Serialize, Deserialize)]
#[serde(rename = "Table1D", deny_unknown_fields)]
struct Table1DSpec {
    x: Vec<f64>,
    y: Vec<f64>,
}

/// A piecewise-linear function `y(x)` (e.g. open-circuit voltage \[V\] over SOC [-]), clamped
/// outside `[x₀, xₙ]`. Invariants: ≥ 2 points, `x` finite and strictly increasing, `y` finite
/// and of the same length. RON: `(x: [0.0, 1.0], y: [3.0, 4.2])`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Table1DSpec", into = "Table1DSpec")]
pub struct Table1D {
    x: Vec<f64>,
    y: Vec<f64>,
}

impl Table1D {
    /// Builds and validates a table from its grid `x` and values `y` (any unit).
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Result<Self, TableError> {
        Self::with_names(x, y, "x", "y")
    }

    pub(crate) fn with_names(
        x: Vec<f64>,
        y: Vec<f64>,
        xn: &str,
        yn: &str,
    ) -> Result<Self, TableError> {
        check_grid(xn, &x)?;
        check_len(yn, y.len(), xn, x.len())?;
        check_finite(yn, &y)?;
        Ok(Table1D { x, y })
    }

    /// The value at `x`, linearly interpolated, clamped at the ends.
    pub fn eval(&self, x: f64) -> f64 {
        interp_clamped(&self.x, &self.y, x)
    }

    /// The grid points (strictly increasing).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The values at the grid points.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The grid and the values, consumed.
    pub(crate) fn into_parts(self) -> (Vec<f64>, Vec<f64>) {
        (self.x, self.y)
    }
}

impl TryFrom<Table1DSpec> for Table1D {
    type Error = TableError;
    fn try_from(s: Table1DSpec) -> Result<Self, TableError> {
        Table1D::new(s.x, s.y)
    }
}

impl From<Table1D> for Table1DSpec {
    fn from(t: Table1D) -> Self {
        Table1DSpec { x: t.x, y: t.y }
    }
}

/// Serde form of [`Table2D`]: `(x: [...], y: [...], values: [[...], ...])`.
#[derive(Serialize, Deserialize)]
#[serde(rename = "Table2D", deny_unknown_fields)]
struct Table2DSpec {
    x: Vec<f64>,
    y: Vec<f64>,
    values: Vec<Vec<f64>>,
}

/// A bilinear table `z(x, y)` over a rectangular grid, clamped outside it on each axis —
/// e.g. the Bolt's battery efficiency over C-rate [1/h] × temperature [°C].
/// `values[i][j]` is the value at `(x[i], y[j])`. Invariants: both grids valid (≥ 2 points,
/// finite, strictly increasing), `values` is `x.len()` rows of `y.len()` finite numbers.
/// RON: `(x: [...], y: [...], values: [[...], ...])`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Table2DSpec", into = "Table2DSpec")]
pub struct Table2D {
    x: Vec<f64>,
    y: Vec<f64>,
    values: Vec<Vec<f64>>,
}

impl Table2D {
    /// Builds and validates a table; `values[i][j]` is the value at `(x[i], y[j])`.
    pub fn new(x: Vec<f64>, y: Vec<f64>, values: Vec<Vec<f64>>) -> Result<Self, TableError> {
        check_grid("x", &x)?;
        check_grid("y", &y)?;
        check_len("values", values.len(), "x", x.len())?;
        for (i, row) in values.iter().enumerate() {
            let name = format!("values[{i}]");
            check_len(&name, row.len(), "y", y.len())?;
            check_finite(&name, row)?;
        }
        Ok(Table2D { x, y, values })
    }

    /// Bilinear interpolation at `(x, y)`, each coordinate clamped to its grid; NaN if either
    /// is NaN.
    pub fn eval(&self, x: f64, y: f64) -> f64 {
        if x.is_nan() || y.is_nan() {
            return f64::NAN;
        }
        let (i, u) = bracket(&self.x, x);
        let (j, w) = bracket(&self.y, y);
        let (r0, r1) = (&self.values[i], &self.values[i + 1]);
        (1.0 - u) * ((1.0 - w) * r0[j] + w * r0[j + 1]) + u * ((1.0 - w) * r1[j] + w * r1[j + 1])
    }

    /// Checks that every value is an efficiency in (0, 1] (for efficiency tables).
    pub fn check_efficiency(&self) -> Result<(), TableError> {
        for (i, row) in self.values.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                check_efficiency(|| format!("values[{i}][{j}]"), v)?;
            }
        }
        Ok(())
    }

    /// The first-axis grid.
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The second-axis grid.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The values, `values()[i][j]` at `(x[i], y[j])`.
    pub fn values(&self) -> &[Vec<f64>] {
        &self.values
    }
}

impl TryFrom<Table2DSpec> for Table2D {
    type Error = TableError;
    fn try_from(s: Table2DSpec) -> Result<Self, TableError> {
        Table2D::new(s.x, s.y, s.values)
    }
}

impl From<Table2D> for Table2DSpec {
    fn from(t: Table2D) -> Self {
        Table2DSpec {
            x: t.x,
            y: t.y,
            values: t.values,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Interpolation is a handful of flops: results must match hand values to rounding.
    const EXACT: f64 = 1e-14;
    /// Bilinear evaluation vs FASTSim's own 22 °C slice of the Bolt table (printed to 16 digits).
    const FASTSIM_SLICE_TOL: f64 = 1e-12;

    fn bolt() -> serde_json::Value {
        let p = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/tests/data/vehicles/bev_2020_chevrolet_bolt.json"
        );
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    }

    fn floats(v: &serde_json::Value) -> Vec<f64> {
        v.as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect()
    }

    #[test]
    fn table1d_interpolates_and_clamps() {
        let t = Table1D::new(vec![0.0, 1.0, 3.0], vec![10.0, 20.0, 0.0]).unwrap();
        assert_eq!(t.eval(0.0), 10.0);
        assert_eq!(t.eval(1.0), 20.0);
        assert_eq!(t.eval(3.0), 0.0);
        assert_relative_eq!(t.eval(0.25), 12.5, max_relative = EXACT);
        assert_relative_eq!(t.eval(2.0), 10.0, max_relative = EXACT);
        assert_eq!(t.eval(-5.0), 10.0);
        assert_eq!(t.eval(1e9), 0.0);
        assert_eq!(t.eval(f64::INFINITY), 0.0);
        assert!(t.eval(f64::NAN).is_nan());
    }

    #[test]
    fn table1d_validation() {
        use TableError::*;
        let e = |x: Vec<f64>, y: Vec<f64>| Table1D::new(x, y).unwrap_err();
        assert!(matches!(
            e(vec![0.0], vec![1.0]),
            TooFewPoints { len: 1, .. }
        ));
        assert!(matches!(e(vec![], vec![]), TooFewPoints { len: 0, .. }));
        assert!(matches!(
            e(vec![0.0, 1.0], vec![1.0]),
            LengthMismatch {
                len: 1,
                expected: 2,
                ..
            }
        ));
        let err = e(vec![0.0, 1.0, 1.0], vec![1.0; 3]);
        assert_eq!(
            err,
            NotIncreasing {
                at: "x[2]".into(),
                value: 1.0,
                previous: 1.0
            }
        );
        assert!(err.to_string().contains("x[2] = 1"), "{err}");
        assert!(
            matches!(e(vec![0.0, f64::NAN], vec![1.0; 2]), NotFinite { at, .. } if at == "x[1]")
        );
        assert!(
            matches!(e(vec![0.0, 1.0], vec![1.0, f64::INFINITY]), NotFinite { at, .. } if at == "y[1]")
        );
        // y is unrestricted otherwise.
        assert!(Table1D::new(vec![0.0, 1.0], vec![-3.0, 400.0]).is_ok());
    }

    #[test]
    fn table_ron_forms_are_validated() {
        let t: Table1D = ron::from_str("(x: [0.0, 1.0], y: [3.0, 4.2])").unwrap();
        assert_eq!(t.y(), &[3.0, 4.2]);
        assert!(ron::from_str::<Table1D>("(x: [0.0, 0.0], y: [3.0, 4.2])").is_err());
        let t2: Table2D =
            ron::from_str("(x: [0, 1], y: [0, 1], values: [[0, 1], [2, 3]])").unwrap();
        assert_relative_eq!(t2.eval(0.5, 0.5), 1.5, max_relative = EXACT);
        assert!(ron::from_str::<Table2D>("(x: [0, 1], y: [0, 1], values: [[0, 1]])").is_err());
    }

    #[test]
    fn table2d_bilinear_clamped_and_validated() {
        // z = 1 + 2x + 3y + 4xy is reproduced exactly by bilinear interpolation.
        let f = |x: f64, y: f64| 1.0 + 2.0 * x + 3.0 * y + 4.0 * x * y;
        let (xs, ys) = (vec![0.0, 1.0, 3.0], vec![-1.0, 2.0]);
        let vals = xs
            .iter()
            .map(|&x| ys.iter().map(|&y| f(x, y)).collect())
            .collect();
        let t = Table2D::new(xs, ys, vals).unwrap();
        for (x, y) in [(0.5, 0.0), (2.0, 1.5), (1.0, -1.0), (3.0, 2.0), (0.1, 1.9)] {
            assert_relative_eq!(t.eval(x, y), f(x, y), max_relative = EXACT);
        }
        assert_relative_eq!(t.eval(-9.0, 9.0), f(0.0, 2.0), max_relative = EXACT);
        assert_relative_eq!(t.eval(9.0, -9.0), f(3.0, -1.0), max_relative = EXACT);
        assert!(t.eval(f64::NAN, 0.0).is_nan());
        assert!(t.check_efficiency().is_err());

        let err = Table2D::new(
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            vec![vec![0.0, 1.0], vec![1.0]],
        );
        assert!(matches!(err, Err(TableError::LengthMismatch { axis, .. }) if axis == "values[1]"));
        let err = Table2D::new(vec![0.0, 1.0], vec![0.0, 1.0], vec![vec![0.0, 1.0]]);
        assert!(matches!(err, Err(TableError::LengthMismatch { axis, .. }) if axis == "values"));
        let err = Table2D::new(vec![0.0, 1.0], vec![0.0], vec![vec![0.0], vec![1.0]]);
        assert!(matches!(err, Err(TableError::TooFewPoints { axis, .. }) if axis == "y"));
        let err = Table2D::new(
            vec![0.0, 1.0],
            vec![0.0, 1.0],
            vec![vec![0.0, 1.0], vec![1.0, f64::NAN]],
        );
        assert!(matches!(err, Err(TableError::NotFinite { at, .. }) if at == "values[1][1]"));
    }

    /// The Bolt battery table (C-rate × °C) evaluated at 22 °C reproduces FASTSim's own
    /// `eff_vs_crate_at_22C` slice.
    #[test]
    fn bolt_battery_table_matches_fastsim() {
        let v = bolt();
        let em = &v["battery"]["eff_model"];
        let grid = em["grid"].as_array().unwrap();
        let values = em["values_[crate][temp]"]
            .as_array()
            .unwrap()
            .iter()
            .map(floats)
            .collect();
        let t = Table2D::new(floats(&grid[0]), floats(&grid[1]), values).unwrap();
        t.check_efficiency().unwrap();
        let slice = &em["eff_vs_crate_at_22C"];
        for (c, e) in floats(&slice["crate"])
            .into_iter()
            .zip(floats(&slice["eff"]))
        {
            assert_relative_eq!(t.eval(c, 22.0), e, max_relative = FASTSIM_SLICE_TOL);
        }
    }

    #[test]
    fn hinted_interpolation_is_bit_identical_whatever_the_hint() {
        let xs = [0.0, 1.0, 2.5, 3.0, 7.0, 7.5];
        let ys = [0.0, 3.0, -1.0, 2.0, 2.5, 9.0];
        for hint0 in 0..xs.len() {
            let mut hint = hint0;
            for k in 0..200 {
                // Forward, backward and outside the grid.
                let x = if k < 120 {
                    -0.5 + 0.07 * k as f64
                } else {
                    9.0 - 0.11 * (k - 120) as f64
                };
                let a = interp_clamped(&xs, &ys, x);
                let b = interp_clamped_hinted(&xs, &ys, x, &mut hint);
                assert_eq!(a.to_bits(), b.to_bits(), "x = {x}, hint {hint0}");
                assert!(hint < xs.len());
            }
        }
        let mut hint = 3;
        assert!(interp_clamped_hinted(&xs, &ys, f64::NAN, &mut hint).is_nan());
    }
}

//! Validated lookup tables, used by the drive cycles and the powertrain physics alike: the 1-D
//! [`Table1D`] (e.g. OCV(SOC)), the bilinear [`Table2D`] (e.g. battery efficiency over
//! C-rate × temperature), and the clamped linear interpolation under both.
//!
//! Tables are validated when they are built (and when they are deserialised, through
//! `#[serde(try_from = ...)]`, so a RON loader reports the error at the table's position).
//!
//! **Interpolation** ([`Interpolation`], FASTSim's names in brackets): a [`Table1D`] is
//! piecewise linear by default (`Linear`), or a step function: `LeftNearest` takes the value at
//! the largest grid point `≤ x` (FASTSim `Step: Lower`), `RightNearest` the value at the
//! smallest grid point `≥ x` (`Step: Upper`), `Nearest` the value at the nearest grid point,
//! a tie (a query exactly half-way) going to the **upper** point, as in FASTSim's `ninterp`
//! (the lower point is taken only when `x − x[i] < x[i+1] − x`). At a grid point every
//! strategy gives that point's value.
//!
//! **Extrapolation** ([`Extrapolate`]): every table **clamps** outside its grid — a query below
//! the first grid point returns the first value, above the last returns the last
//! (`Extrapolate::Clamp`, the default and FASTSim's `Extrapolate::Clamp`). With
//! `Extrapolate::Error` the table promises never to be queried outside its grid: the block
//! that owns it checks at load time that the grid covers the domain it will query
//! ([`Table1D::uncovered`]) and refuses the model otherwise, so at run time an out-of-grid
//! query is a bug (a `debug_assert` in debug builds; it clamps in release builds). A NaN query
//! returns NaN. [`Table2D`] is always bilinear and clamped.
//!
//! ```
//! use evdevs::table::{Interpolation, Table1D};
//!
//! let ocv = Table1D::new(vec![0.0, 1.0], vec![3.0, 4.2])?; // OCV(SOC) \[V\]
//! assert!((ocv.eval(0.5) - 3.6).abs() < 1e-12);
//! assert_eq!(ocv.eval(2.0), 4.2); // clamped
//! let steps = Table1D::new(vec![0.0, 1.0, 2.0], vec![10.0, 20.0, 30.0])?
//!     .with_strategy(Interpolation::LeftNearest);
//! assert_eq!(steps.eval(1.9), 20.0); // the value at 1.0, the largest grid point ≤ 1.9
//! let t: Table1D = ron::from_str("(x: [0.0, 1.0], y: [3.0, 4.2], strategy: RightNearest)")?;
//! assert_eq!(t.eval(0.1), 4.2);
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
    #[error(
        "grid must be strictly increasing: {at} = {value} does not exceed the previous point \
         {previous} (a step function needs no repeated x: give each step once and set \
         `strategy: LeftNearest` or `strategy: RightNearest`)"
    )]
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

/// How a [`Table1D`] gives values between its grid points (see the module doc; FASTSim's
/// names in brackets). RON: `Linear`, `LeftNearest`, `RightNearest`, `Nearest`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Interpolation {
    /// Piecewise linear between the grid points (FASTSim `Linear`). The default.
    #[default]
    Linear,
    /// The value at the largest grid point `≤ x`: a step function continuous from the right
    /// (FASTSim `Step: Lower`, formerly `LeftNearest`).
    LeftNearest,
    /// The value at the smallest grid point `≥ x`: a step function continuous from the left
    /// (FASTSim `Step: Upper`, formerly `RightNearest`).
    RightNearest,
    /// The value at the nearest grid point; half-way between two points the **upper** one
    /// (FASTSim `Nearest`, whose `ninterp` takes the lower point only when
    /// `x − x[i] < x[i+1] − x`).
    Nearest,
}

impl Interpolation {
    /// Whether this is a step function (every strategy but [`Interpolation::Linear`]).
    pub fn is_step(self) -> bool {
        self != Interpolation::Linear
    }
}

/// What a [`Table1D`] does outside its grid (see the module doc). RON: `Clamp`, `Error`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Extrapolate {
    /// Outside the grid, the value at the nearest end (FASTSim `Clamp`). The default.
    #[default]
    Clamp,
    /// The table is never queried outside its grid: the block owning it checks at load time
    /// that the grid covers the domain it queries ([`Table1D::uncovered`]). An out-of-grid
    /// query is then a bug: a `debug_assert` fails in debug builds, release builds clamp.
    Error,
}

/// The part of a query domain `[lo, hi]` a grid `[x₀, xₙ]` does not cover (see
/// [`Table1D::uncovered`]); the domain's units are the grid's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uncovered {
    /// The grid's first and last points `[x₀, xₙ]`.
    pub grid: [f64; 2],
    /// The domain the block queries `[lo, hi]`.
    pub domain: [f64; 2],
}

impl std::fmt::Display for Uncovered {
    /// `"the grid [0.1, 0.9] does not cover [0, 0.1) and (0.9, 1] of the domain [0, 1]"`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let ([g0, gn], [lo, hi]) = (self.grid, self.domain);
        let mut gaps = Vec::new();
        if lo < g0 {
            gaps.push(format!("[{lo}, {})", g0.min(hi)));
        }
        if hi > gn {
            gaps.push(format!("({}, {hi}]", gn.max(lo)));
        }
        write!(
            f,
            "the grid [{g0}, {gn}] does not cover {} of the domain [{lo}, {hi}]",
            gaps.join(" and ")
        )
    }
}

/// Serde form of [`Table1D`]: `(x: [...], y: [...], strategy: ..., extrapolate: ...)`, the
/// last two optional (and left out when they are the defaults).
#[derive(Serialize, Deserialize)]
#[serde(rename = "Table1D", deny_unknown_fields)]
struct Table1DSpec {
    x: Vec<f64>,
    y: Vec<f64>,
    #[serde(default, skip_serializing_if = "is_default")]
    strategy: Interpolation,
    #[serde(default, skip_serializing_if = "is_default")]
    extrapolate: Extrapolate,
}

/// Whether `v` is its type's default (for `skip_serializing_if`).
pub(crate) fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// One step of a step table: on the interval between `lo` and `hi` (grid units; ±∞ at the
/// ends, where the table clamps) the table's value is `value`. Which end belongs to the step
/// is the strategy's ([`Interpolation::LeftNearest`] and [`Interpolation::Nearest`]: `[lo, hi)`;
/// [`Interpolation::RightNearest`]: `(lo, hi]`); the steps of a table are in increasing order and
/// tile the real line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Step {
    pub lo: f64,
    pub hi: f64,
    pub value: f64,
}

/// A function `y(x)` over a grid (e.g. open-circuit voltage \[V\] over SOC [-]): piecewise
/// linear by default, or a step function ([`Interpolation`]), clamped outside `[x₀, xₙ]`
/// ([`Extrapolate`]). Invariants: ≥ 2 points, `x` finite and strictly increasing, `y` finite
/// and of the same length.
///
/// RON: `(x: [0.0, 1.0], y: [3.0, 4.2])`, with optional `strategy: LeftNearest` (default
/// `Linear`) and `extrapolate: Error` (default `Clamp`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Table1DSpec", into = "Table1DSpec")]
pub struct Table1D {
    x: Vec<f64>,
    y: Vec<f64>,
    strategy: Interpolation,
    extrapolate: Extrapolate,
}

impl Table1D {
    /// Builds and validates a linear, clamped table from its grid `x` and values `y` (any
    /// unit); see [`Table1D::with_strategy`] and [`Table1D::with_extrapolate`].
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
        Ok(Table1D {
            x,
            y,
            strategy: Interpolation::Linear,
            extrapolate: Extrapolate::Clamp,
        })
    }

    /// The table with interpolation `strategy` (any strategy suits any valid grid).
    pub fn with_strategy(mut self, strategy: Interpolation) -> Self {
        self.strategy = strategy;
        self
    }

    /// The table with extrapolation rule `extrapolate`.
    pub fn with_extrapolate(mut self, extrapolate: Extrapolate) -> Self {
        self.extrapolate = extrapolate;
        self
    }

    /// The value at `x` by the table's [`Interpolation`], clamped outside the grid; NaN for a NaN
    /// `x`. Under [`Extrapolate::Error`] an `x` outside the grid is a bug of the caller (the
    /// owner checked at load time that its domain is covered): a `debug_assert` fails in debug
    /// builds, release builds clamp.
    pub fn eval(&self, x: f64) -> f64 {
        debug_assert!(
            self.extrapolate == Extrapolate::Clamp || !self.outside(x),
            "a table with `extrapolate: Error` queried at {x}, outside its grid [{}, {}]",
            self.x[0],
            self.x[self.x.len() - 1]
        );
        match self.strategy {
            Interpolation::Linear => interp_clamped(&self.x, &self.y, x),
            _ if x.is_nan() => f64::NAN,
            s => self.y[step_index(s, &self.x, x)],
        }
    }

    /// [`Table1D::eval`] for a block whose domain is `[lo, hi]`: under
    /// [`Extrapolate::Error`] the query is first confined to `[lo, hi]` (the domain the table
    /// was checked to cover), so a numerical excursion of a state just past a bound — a
    /// Runge–Kutta stage a hair below `soc_min` — reads the value at the bound instead of
    /// failing the debug check; under [`Extrapolate::Clamp`] it is `eval(x)` exactly.
    pub fn eval_within(&self, x: f64, lo: f64, hi: f64) -> f64 {
        match self.extrapolate {
            Extrapolate::Clamp => self.eval(x),
            Extrapolate::Error => self.eval(confine(x, lo, hi)),
        }
    }

    /// [`Table1D::eval`] without the debug check of [`Extrapolate::Error`]: clamped outside
    /// the grid whatever the rule (bit for bit `eval(x)` under [`Extrapolate::Clamp`]). For a
    /// caller that reads the clamped continuation beyond the grid on purpose: an inverse
    /// looking past the last grid point, an integral of the clamped table.
    pub(crate) fn eval_clamped(&self, x: f64) -> f64 {
        let (g0, gn) = (self.x[0], self.x[self.x.len() - 1]);
        self.eval(confine(x, g0, gn))
    }

    /// Whether `x` (not NaN) is outside the grid.
    fn outside(&self, x: f64) -> bool {
        x < self.x[0] || x > self.x[self.x.len() - 1]
    }

    /// Under [`Extrapolate::Error`], what of the domain `[lo, hi]` the grid does not cover
    /// (`None` when it covers it all, and always under [`Extrapolate::Clamp`], which accepts
    /// any query). Blocks call it at load time with the domain they query.
    pub fn uncovered(&self, lo: f64, hi: f64) -> Option<Uncovered> {
        let (g0, gn) = (self.x[0], self.x[self.x.len() - 1]);
        let covered = g0 <= lo && hi <= gn;
        (self.extrapolate == Extrapolate::Error && !covered).then_some(Uncovered {
            grid: [g0, gn],
            domain: [lo, hi],
        })
    }

    /// The grid points (strictly increasing).
    pub fn x(&self) -> &[f64] {
        &self.x
    }

    /// The values at the grid points.
    pub fn y(&self) -> &[f64] {
        &self.y
    }

    /// The interpolation strategy.
    pub fn strategy(&self) -> Interpolation {
        self.strategy
    }

    /// The extrapolation rule.
    pub fn extrapolate(&self) -> Extrapolate {
        self.extrapolate
    }

    /// The value at the last grid point, which a clamped table gives for every `x ≥ xₙ`.
    pub fn last_value(&self) -> f64 {
        self.y[self.y.len() - 1]
    }

    /// The steps of a step table in increasing order (see [`Step`]); for a linear table, the
    /// steps of its [`Interpolation::LeftNearest`] reading (callers branch on the strategy first).
    /// [`Interpolation::Nearest`]'s steps change at the midpoints `(x[i] + x[i+1])/2`.
    pub(crate) fn steps(&self) -> impl Iterator<Item = Step> + '_ {
        let n = self.x.len();
        let g = &self.x;
        let strategy = self.strategy;
        (0..n).map(move |k| {
            let (lo, hi) = match strategy {
                Interpolation::Linear | Interpolation::LeftNearest => (
                    if k == 0 { f64::NEG_INFINITY } else { g[k] },
                    if k + 1 == n { f64::INFINITY } else { g[k + 1] },
                ),
                Interpolation::RightNearest => (
                    if k == 0 { f64::NEG_INFINITY } else { g[k - 1] },
                    if k + 1 == n { f64::INFINITY } else { g[k] },
                ),
                Interpolation::Nearest => (
                    if k == 0 {
                        f64::NEG_INFINITY
                    } else {
                        0.5 * (g[k - 1] + g[k])
                    },
                    if k + 1 == n {
                        f64::INFINITY
                    } else {
                        0.5 * (g[k] + g[k + 1])
                    },
                ),
            };
            Step {
                lo,
                hi,
                value: self.y[k],
            }
        })
    }

    /// The grid, the values, the strategy and the extrapolation rule, consumed.
    pub(crate) fn into_parts(self) -> (Vec<f64>, Vec<f64>, Interpolation, Extrapolate) {
        (self.x, self.y, self.strategy, self.extrapolate)
    }
}

/// `x` confined to `[lo, hi]` (`lo ≤ hi`); NaN stays NaN (unlike `f64::clamp`, no panic).
fn confine(x: f64, lo: f64, hi: f64) -> f64 {
    if x < lo {
        lo
    } else if x > hi {
        hi
    } else {
        x
    }
}

/// The index of the grid value a step strategy `s` takes at `x` (not NaN), clamped: see
/// [`Interpolation`]. `g` is a valid grid.
fn step_index(s: Interpolation, g: &[f64], x: f64) -> usize {
    let n = g.len();
    match s {
        // x ≥ g[0]: at least one point ≤ x.
        Interpolation::Linear | Interpolation::LeftNearest => {
            if x < g[0] {
                0
            } else {
                g.partition_point(|&gi| gi <= x) - 1
            }
        }
        Interpolation::RightNearest => g.partition_point(|&gi| gi < x).min(n - 1),
        Interpolation::Nearest => {
            if x <= g[0] {
                0
            } else if x >= g[n - 1] {
                n - 1
            } else {
                // g[u − 1] ≤ x < g[u], 1 ≤ u ≤ n − 1; ninterp's rule: lower only if closer.
                let u = g.partition_point(|&gi| gi <= x);
                if x - g[u - 1] < g[u] - x {
                    u - 1
                } else {
                    u
                }
            }
        }
    }
}

impl TryFrom<Table1DSpec> for Table1D {
    type Error = TableError;
    fn try_from(s: Table1DSpec) -> Result<Self, TableError> {
        Ok(Table1D::new(s.x, s.y)?
            .with_strategy(s.strategy)
            .with_extrapolate(s.extrapolate))
    }
}

impl From<Table1D> for Table1DSpec {
    fn from(t: Table1D) -> Self {
        Table1DSpec {
            x: t.x,
            y: t.y,
            strategy: t.strategy,
            extrapolate: t.extrapolate,
        }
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

/// A bilinear table `z(x, y)` over a rectangular grid, clamped outside it on each axis (always
/// linear and clamped: no strategy or extrapolation field) —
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

    /// The grid of the strategy tests: uneven spacing, a fall and a rise.
    fn steps_table(s: Interpolation) -> Table1D {
        Table1D::new(vec![0.0, 1.0, 2.0, 4.0], vec![1.0, 3.0, 2.0, 6.0])
            .unwrap()
            .with_strategy(s)
    }

    #[test]
    fn every_strategy_gives_the_grid_values_at_the_grid_points() {
        for s in [
            Interpolation::Linear,
            Interpolation::LeftNearest,
            Interpolation::RightNearest,
            Interpolation::Nearest,
        ] {
            for e in [Extrapolate::Clamp, Extrapolate::Error] {
                let t = steps_table(s).with_extrapolate(e);
                for (&x, &y) in t.x().iter().zip(t.y()) {
                    assert_eq!(t.eval(x), y, "{s:?} {e:?} at {x}");
                }
                assert!(t.eval(f64::NAN).is_nan(), "{s:?}");
            }
        }
    }

    /// Hand values: `(x, expected)` between the grid points and outside both ends.
    #[test]
    fn step_strategies_against_hand_values() {
        let check = |s: Interpolation, cases: &[(f64, f64)]| {
            let t = steps_table(s);
            for &(x, want) in cases {
                assert_eq!(t.eval(x), want, "{s:?} at {x}");
            }
        };
        // The value at the largest grid point ≤ x.
        check(
            Interpolation::LeftNearest,
            &[
                (0.5, 1.0),
                (0.999, 1.0),
                (1.5, 3.0),
                (3.9, 2.0),
                (-1.0, 1.0),
                (f64::NEG_INFINITY, 1.0),
                (5.0, 6.0),
                (f64::INFINITY, 6.0),
            ],
        );
        // The value at the smallest grid point ≥ x.
        check(
            Interpolation::RightNearest,
            &[
                (0.001, 3.0),
                (0.5, 3.0),
                (1.5, 2.0),
                (2.1, 6.0),
                (3.9, 6.0),
                (-1.0, 1.0),
                (f64::NEG_INFINITY, 1.0),
                (5.0, 6.0),
                (f64::INFINITY, 6.0),
            ],
        );
        // The nearest grid point; a tie (exactly half-way) goes to the upper point.
        check(
            Interpolation::Nearest,
            &[
                (0.4, 1.0),
                (0.5, 3.0), // tie between 0 and 1
                (0.6, 3.0),
                (1.49, 3.0),
                (1.5, 2.0), // tie between 1 and 2
                (2.9, 2.0),
                (3.0, 6.0), // tie between 2 and 4
                (3.1, 6.0),
                (-1.0, 1.0),
                (5.0, 6.0),
            ],
        );
        // Linear, for comparison (and unchanged).
        check(
            Interpolation::Linear,
            &[(0.5, 2.0), (1.5, 2.5), (3.0, 4.0), (-1.0, 1.0), (5.0, 6.0)],
        );
    }

    #[test]
    fn clamp_accepts_every_domain_and_error_names_what_is_uncovered() {
        let clamp = steps_table(Interpolation::Linear);
        assert_eq!(clamp.extrapolate(), Extrapolate::Clamp);
        assert_eq!(clamp.uncovered(-10.0, 10.0), None);
        let err = clamp.clone().with_extrapolate(Extrapolate::Error);
        assert_eq!(err.uncovered(0.0, 4.0), None);
        assert_eq!(err.uncovered(0.5, 3.0), None);
        let u = err.uncovered(-1.0, 5.0).unwrap();
        assert_eq!(
            u,
            Uncovered {
                grid: [0.0, 4.0],
                domain: [-1.0, 5.0]
            }
        );
        assert_eq!(
            u.to_string(),
            "the grid [0, 4] does not cover [-1, 0) and (4, 5] of the domain [-1, 5]"
        );
        assert_eq!(
            err.uncovered(0.0, 4.5).unwrap().to_string(),
            "the grid [0, 4] does not cover (4, 4.5] of the domain [0, 4.5]"
        );
        assert_eq!(
            err.uncovered(-0.5, 1.0).unwrap().to_string(),
            "the grid [0, 4] does not cover [-0.5, 0) of the domain [-0.5, 1]"
        );
    }

    /// Inside the grid both rules give the same values; outside, `Clamp` clamps and `Error`
    /// is a caller's bug (a failed debug assertion, see the next test), which
    /// `eval_within` avoids by confining the query to the block's domain.
    #[test]
    fn both_extrapolation_rules_agree_inside_the_grid_and_eval_within_confines() {
        for s in [
            Interpolation::Linear,
            Interpolation::LeftNearest,
            Interpolation::Nearest,
        ] {
            let clamp = steps_table(s);
            let err = clamp.clone().with_extrapolate(Extrapolate::Error);
            for k in 0..=40 {
                let x = 0.1 * k as f64;
                assert_eq!(clamp.eval(x).to_bits(), err.eval(x).to_bits(), "{s:?} {x}");
            }
            // Clamp reads its own grid; Error reads the domain's edge.
            assert_eq!(clamp.eval_within(-1.0, 0.5, 3.0), clamp.eval(-1.0));
            assert_eq!(err.eval_within(-1.0, 0.5, 3.0), err.eval(0.5));
            assert_eq!(err.eval_within(9.0, 0.5, 3.0), err.eval(3.0));
            assert_eq!(err.eval_within(1.7, 0.5, 3.0), err.eval(1.7));
            assert!(err.eval_within(f64::NAN, 0.5, 3.0).is_nan());
            // The clamped reading, without the debug check.
            assert_eq!(err.eval_clamped(-1.0), clamp.eval(-1.0));
            assert_eq!(err.eval_clamped(7.0), clamp.eval(7.0));
        }
        // Bit for bit eval() under Clamp, wherever the query is.
        let clamp = steps_table(Interpolation::Linear);
        for x in [-3.0, 0.0, 0.3, 3.999, 4.0, 8.0] {
            assert_eq!(clamp.eval_clamped(x).to_bits(), clamp.eval(x).to_bits());
            assert_eq!(
                clamp.eval_within(x, 1.0, 2.0).to_bits(),
                clamp.eval(x).to_bits()
            );
        }
    }

    #[cfg(debug_assertions)]
    #[test]
    #[should_panic(expected = "outside its grid")]
    fn an_error_table_queried_outside_its_grid_fails_in_debug_builds() {
        let t = steps_table(Interpolation::LeftNearest).with_extrapolate(Extrapolate::Error);
        let _ = t.eval(4.5);
    }

    #[test]
    fn steps_tile_the_line_as_eval_reads_it() {
        for s in [
            Interpolation::LeftNearest,
            Interpolation::RightNearest,
            Interpolation::Nearest,
        ] {
            let t = steps_table(s);
            let steps: Vec<Step> = t.steps().collect();
            assert_eq!(steps.len(), 4);
            assert_eq!(steps[0].lo, f64::NEG_INFINITY);
            assert_eq!(steps[3].hi, f64::INFINITY);
            for w in steps.windows(2) {
                assert_eq!(w[0].hi, w[1].lo, "{s:?}");
            }
            for st in &steps {
                // Strictly inside each step the table gives its value.
                let mid = if st.lo.is_finite() && st.hi.is_finite() {
                    0.5 * (st.lo + st.hi)
                } else if st.lo.is_finite() {
                    st.lo + 1.0
                } else {
                    st.hi - 1.0
                };
                assert_eq!(t.eval(mid), st.value, "{s:?} at {mid}");
            }
        }
        let nearest: Vec<Step> = steps_table(Interpolation::Nearest).steps().collect();
        assert_eq!(
            nearest.iter().map(|s| s.hi).collect::<Vec<_>>(),
            [0.5, 1.5, 3.0, f64::INFINITY]
        );
    }

    #[test]
    fn strategies_and_rules_in_ron_round_trip_and_defaults_are_left_out() {
        let t: Table1D = ron::from_str(
            "(x: [0.0, 1.0], y: [3.0, 4.2], strategy: LeftNearest, extrapolate: Error)",
        )
        .unwrap();
        assert_eq!(t.strategy(), Interpolation::LeftNearest);
        assert_eq!(t.extrapolate(), Extrapolate::Error);
        let text = ron::to_string(&t).unwrap();
        assert_eq!(ron::from_str::<Table1D>(&text).unwrap(), t);
        for s in [Interpolation::RightNearest, Interpolation::Nearest] {
            let u = t.clone().with_strategy(s);
            assert_eq!(
                ron::from_str::<Table1D>(&ron::to_string(&u).unwrap()).unwrap(),
                u
            );
        }
        // Defaults: not written, and the old form reads as Linear + Clamp.
        let plain = Table1D::new(vec![0.0, 1.0], vec![3.0, 4.2]).unwrap();
        let text = ron::to_string(&plain).unwrap();
        assert!(
            !text.contains("strategy") && !text.contains("extrapolate"),
            "{text}"
        );
        let read: Table1D = ron::from_str("(x: [0.0, 1.0], y: [3.0, 4.2])").unwrap();
        assert_eq!(
            (read.strategy(), read.extrapolate()),
            (Interpolation::Linear, Extrapolate::Clamp)
        );
        assert_eq!(read, plain);
        // Unknown names: serde's error, with the position.
        let err = ron::from_str::<Table1D>("(x: [0.0, 1.0],\n y: [3.0, 4.2],\n strategy: Cubic)")
            .unwrap_err();
        assert!(err.to_string().contains("Cubic"), "{err}");
        assert_eq!(err.span.start.line, 3, "{err}");
        let err = ron::from_str::<Table1D>("(x: [0.0, 1.0], y: [3.0, 4.2], extrapolate: Fill)")
            .unwrap_err();
        assert!(err.to_string().contains("Fill"), "{err}");
    }

    #[test]
    fn a_repeated_x_hints_at_the_step_strategies() {
        let err = Table1D::new(vec![0.0, 0.5, 0.5, 1.0], vec![1.0; 4]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("x[2] = 0.5"), "{msg}");
        assert!(
            msg.contains("strategy: LeftNearest") && msg.contains("strategy: RightNearest"),
            "{msg}"
        );
    }
}

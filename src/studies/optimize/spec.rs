//! The optimisation study file ([`OptimizeStudy::load`]): a topology, weighted cycles, the
//! variables with their bounds, an objective, constraints, an algorithm and a budget.
//!
//! ```ron
//! (
//!     topology: "../series_hybrid.ron",
//!     charge_sustaining: true,
//!     cycles: [("udds", 0.55), ("hwfet", 0.45)],
//!     variables: [
//!         (path: "engine.max_power_w", range: (min: 30000.0, max: 90000.0)),
//!         (path: "battery.battery.capacity.0", range: (min: 5000.0, max: 15000.0)),
//!     ],
//!     objective: Minimize("fuel_l_per_100km"),
//!     constraints: [("perf.t_0_60_mph_s", Le(10.0))],
//!     algorithm: ParticleSwarm(particles: 16, seed: 1),
//!     budget: (evaluations: 400),
//! )
//! ```

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::studies::study::locate;
use crate::studies::StudyError;

/// Most evaluations a study may ask for.
pub const MAX_EVALUATIONS: u64 = 1_000_000;

/// Most particles of a swarm.
pub const MAX_PARTICLES: usize = 10_000;

/// A cycle of the study and its weight in the combined objective.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum CycleSpec {
    /// `("udds", 0.55)`.
    Weighted(String, f64),
    /// `"udds"`: weight 1.
    Named(String),
}

/// The bounds of a continuous variable.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    /// Lower bound (in the field's unit).
    pub min: f64,
    /// Upper bound (in the field's unit).
    pub max: f64,
}

/// The bounds of an integer variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IntRange {
    /// Lowest value.
    pub min: i64,
    /// Highest value.
    pub max: i64,
}

/// Another parameter that follows a variable: `path` is set to `offset + slope · x` (a
/// battery's mass with its capacity, say).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Link {
    /// The parameter set (`--set` syntax).
    pub path: String,
    /// Its value when the variable is 0 (in its unit).
    #[serde(default)]
    pub offset: f64,
    /// Its change per unit of the variable.
    pub slope: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "Variable")]
struct VariableFile {
    path: String,
    #[serde(default)]
    range: Option<Range>,
    #[serde(default)]
    integer: Option<IntRange>,
    #[serde(default)]
    scale: Option<f64>,
    #[serde(default)]
    start: Option<f64>,
    #[serde(default)]
    links: Vec<Link>,
}

/// What a variable takes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Domain {
    /// Any number in `[min, max]`.
    Continuous(Range),
    /// Any integer `k` in `[min, max]`; the field gets `k · scale` (1 unless the study says:
    /// `scale: 1000.0` for whole kWh of a capacity in Wh).
    Integer(IntRange, f64),
}

/// A design variable: a `--set` path and its domain.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// `component[.sub…].field[.field…]`, as `evdevs run --set` takes it.
    pub path: String,
    /// Its bounds, and whether it is an integer.
    pub domain: Domain,
    /// Where Nelder–Mead and simulated annealing start (the middle of the range without
    /// one), in the field's unit.
    pub start: Option<f64>,
    /// Parameters that follow it.
    pub links: Vec<Link>,
}

impl Variable {
    /// The value at `u` ∈ [0, 1] of the range (clamped): `min + u (max − min)`, or for an
    /// integer the `⌊u (max − min + 1)⌋`-th integer from `min`, so that each integer gets an
    /// equal share of [0, 1].
    pub fn value_at(&self, u: f64) -> f64 {
        let u = if u.is_nan() { 0.5 } else { u.clamp(0.0, 1.0) };
        match self.domain {
            Domain::Continuous(r) => {
                if u >= 1.0 {
                    r.max
                } else {
                    r.min + u * (r.max - r.min)
                }
            }
            Domain::Integer(r, scale) => {
                let span = (r.max - r.min + 1) as f64;
                let k = ((u * span).floor() as i64).min(r.max - r.min);
                (r.min + k) as f64 * scale
            }
        }
    }

    /// The lowest and highest value, in the field's unit.
    pub fn bounds(&self) -> (f64, f64) {
        match self.domain {
            Domain::Continuous(r) => (r.min, r.max),
            Domain::Integer(r, scale) => (r.min as f64 * scale, r.max as f64 * scale),
        }
    }

    /// Where `x` lies in the range, in [0, 1] (the middle of its share for an integer).
    pub fn fraction_of(&self, x: f64) -> f64 {
        match self.domain {
            Domain::Continuous(r) if r.max > r.min => {
                ((x - r.min) / (r.max - r.min)).clamp(0.0, 1.0)
            }
            Domain::Continuous(_) => 0.5,
            Domain::Integer(r, scale) => {
                let span = (r.max - r.min + 1) as f64;
                (((x / scale).round() - r.min as f64 + 0.5) / span).clamp(0.0, 1.0)
            }
        }
    }
}

/// Which way the objective goes.
#[derive(Clone, Debug, PartialEq, Eq, Deserialize)]
pub enum Objective {
    /// The smaller the better.
    Minimize(String),
    /// The larger the better.
    Maximize(String),
}

impl Objective {
    /// The metric key.
    pub fn key(&self) -> &str {
        match self {
            Objective::Minimize(k) | Objective::Maximize(k) => k,
        }
    }
}

/// A constraint's bound.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
pub enum Bound {
    /// The value must be at most this.
    Le(f64),
    /// The value must be at least this.
    Ge(f64),
}

impl Bound {
    /// How far `g` is beyond the bound, relative to the bound's magnitude (1 when the bound
    /// is 0): 0 when it holds.
    pub fn violation(&self, g: f64) -> f64 {
        let (excess, b) = match *self {
            Bound::Le(b) => (g - b, b),
            Bound::Ge(b) => (b - g, b),
        };
        let scale = if b != 0.0 { b.abs() } else { 1.0 };
        (excess / scale).max(0.0)
    }

    /// `<= 10` or `>= 6.5`.
    pub fn text(&self) -> String {
        match self {
            Bound::Le(b) => format!("<= {b}"),
            Bound::Ge(b) => format!(">= {b}"),
        }
    }
}

/// A constraint: a metric key and its bound.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// The metric key (a summary key, `perf.…` or `label.…`).
    pub key: String,
    /// Its bound.
    pub bound: Bound,
}

/// How the points are searched.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Algorithm {
    /// Particle swarm (argmin's SPSO 2011): `particles` evaluated together, across cores.
    ParticleSwarm {
        /// Swarm size (≥ 2).
        particles: usize,
        /// Seed of the random numbers.
        seed: u64,
    },
    /// Nelder–Mead simplex (argmin), deterministic, from the variables' `start` (the middle
    /// of their ranges without); one point at a time.
    NelderMead {
        /// Edge of the first simplex, as a fraction of each range (default 0.25).
        #[serde(default = "default_step")]
        step: f64,
    },
    /// Simulated annealing (argmin), a seeded global method: one point at a time.
    SimulatedAnnealing {
        /// Seed of the random numbers.
        seed: u64,
        /// Initial temperature, in the objective's unit (how much worse a step may be and
        /// still be taken early on).
        temperature: f64,
    },
    /// A seeded Latin hypercube of the whole budget: the random sweep to compare an
    /// optimiser against (every point evaluated together, across cores).
    LatinHypercube {
        /// Seed of the random numbers.
        seed: u64,
    },
}

fn default_step() -> f64 {
    0.25
}

/// The budget.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Budget {
    /// Most evaluations (rows of the history).
    pub evaluations: u64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, rename = "OptimizeStudy")]
struct StudyFile {
    topology: String,
    cycles: Vec<CycleSpec>,
    #[serde(default)]
    charge_sustaining: bool,
    variables: Vec<VariableFile>,
    objective: Objective,
    #[serde(default)]
    constraints: Vec<(String, Bound)>,
    algorithm: Algorithm,
    budget: Budget,
}

/// An optimisation study, read and checked.
#[derive(Clone, Debug)]
pub struct OptimizeStudy {
    /// The study file.
    pub path: PathBuf,
    /// The topology, resolved against the study file's directory.
    pub topology: PathBuf,
    /// The cycles as written, with their weights.
    pub cycles: Vec<(String, f64)>,
    /// Whether each run repeats its cycle until it is charge-sustaining.
    pub charge_sustaining: bool,
    /// The variables, in order (the history's variable columns).
    pub variables: Vec<Variable>,
    /// The objective.
    pub objective: Objective,
    /// The constraints.
    pub constraints: Vec<Constraint>,
    /// The search.
    pub algorithm: Algorithm,
    /// The budget.
    pub budget: Budget,
    /// Line and column of each variable's path, and of each key (objective first, then the
    /// constraints), when found.
    pub(crate) variable_line_col: Vec<Option<(usize, usize)>>,
    pub(crate) key_line_col: Vec<Option<(usize, usize)>>,
    /// Line and column of each cycle's name, and of each linked path (first named).
    pub(crate) cycle_line_col: Vec<Option<(usize, usize)>>,
    pub(crate) link_line_col: Vec<(String, Option<(usize, usize)>)>,
}

impl OptimizeStudy {
    /// Reads and checks the study file at `path`.
    pub fn load(path: &Path) -> Result<OptimizeStudy, StudyError> {
        OptimizeStudy::parse(&crate::studies::study::read_study_text(path)?, path)
    }

    /// Reads and checks study text; `path` is where it came from (errors, relative paths).
    pub fn parse(text: &str, path: &Path) -> Result<OptimizeStudy, StudyError> {
        // `range: (…)`, `start: 3.0`: optional fields are written without `Some(…)`.
        let file: StudyFile = ron::Options::default()
            .with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
            .from_str(text)
            .map_err(|e| StudyError::Syntax {
                path: path.to_path_buf(),
                line: e.span.start.line,
                col: e.span.start.col,
                message: e.code.to_string(),
            })?;
        let invalid = |line_col: Option<(usize, usize)>, message: String| StudyError::Invalid {
            path: path.to_path_buf(),
            line_col,
            message,
        };
        let at_word = |word: &str| {
            text.find(word)
                .map(|at| crate::text::line_col(text.as_bytes(), at))
        };
        let cycles = check_cycles(&file.cycles).map_err(|m| invalid(at_word("cycles"), m))?;
        let mut variables = Vec::with_capacity(file.variables.len());
        let mut variable_line_col = Vec::with_capacity(file.variables.len());
        if file.variables.is_empty() {
            return Err(invalid(
                at_word("variables"),
                "`variables` is empty: an optimisation needs at least one".into(),
            ));
        }
        for (i, v) in file.variables.iter().enumerate() {
            let nth = file.variables[..i]
                .iter()
                .filter(|w| w.path == v.path)
                .count();
            let at = locate(text, &v.path, nth);
            variable_line_col.push(at);
            if nth > 0 {
                return Err(invalid(
                    at,
                    format!("variable \"{}\" is listed twice", v.path),
                ));
            }
            let var = check_variable(v)
                .map_err(|m| invalid(at, format!("variable \"{}\": {m}", v.path)))?;
            variables.push(var);
        }
        // A path is a variable once; links to the same path add up (a mass that follows
        // two components), but may not name a variable.
        let vars: Vec<&str> = variables.iter().map(|v| v.path.as_str()).collect();
        for v in &variables {
            for l in &v.links {
                if vars.contains(&l.path.as_str()) {
                    return Err(invalid(
                        locate(text, &l.path, 1),
                        format!(
                            "link \"{}\" names a variable: a path is set by one or the other",
                            l.path
                        ),
                    ));
                }
            }
        }
        let mut key_line_col = vec![locate(text, file.objective.key(), 0)];
        let mut constraints = Vec::with_capacity(file.constraints.len());
        for (key, bound) in &file.constraints {
            let nth = usize::from(key == file.objective.key())
                + constraints
                    .iter()
                    .filter(|c: &&Constraint| &c.key == key)
                    .count();
            let at = locate(text, key, nth);
            key_line_col.push(at);
            let b = match bound {
                Bound::Le(b) | Bound::Ge(b) => *b,
            };
            if !b.is_finite() {
                return Err(invalid(
                    at,
                    format!("constraint \"{key}\": the bound must be a finite number, got {b}"),
                ));
            }
            if constraints.iter().any(|c: &Constraint| {
                &c.key == key && std::mem::discriminant(&c.bound) == std::mem::discriminant(bound)
            }) {
                return Err(invalid(
                    at,
                    format!(
                        "constraint \"{key}\" {} is given twice",
                        bound.text().split(' ').next().unwrap_or("")
                    ),
                ));
            }
            constraints.push(Constraint {
                key: key.clone(),
                bound: *bound,
            });
        }
        check_algorithm(&file.algorithm).map_err(|m| invalid(at_word("algorithm"), m))?;
        if file.budget.evaluations == 0 || file.budget.evaluations > MAX_EVALUATIONS {
            return Err(invalid(
                at_word("budget"),
                format!(
                    "budget evaluations must be in 1..={MAX_EVALUATIONS}, got {}",
                    file.budget.evaluations
                ),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new(""));
        let cycle_line_col = cycles.iter().map(|(c, _)| locate(text, c, 0)).collect();
        let link_line_col = variables
            .iter()
            .flat_map(|v| v.links.iter())
            .map(|l| (l.path.clone(), locate(text, &l.path, 0)))
            .collect();
        Ok(OptimizeStudy {
            path: path.to_path_buf(),
            topology: dir.join(&file.topology),
            cycles,
            charge_sustaining: file.charge_sustaining,
            variables,
            objective: file.objective,
            constraints,
            algorithm: file.algorithm,
            budget: file.budget,
            cycle_line_col,
            link_line_col,
            variable_line_col,
            key_line_col,
        })
    }

    /// The directory relative paths are resolved against.
    pub fn dir(&self) -> &Path {
        self.path.parent().unwrap_or(Path::new(""))
    }

    /// Line and column in the study file of what sets `path` (a variable or a link).
    pub(crate) fn line_col_of(&self, path: &str) -> Option<(usize, usize)> {
        match self.variables.iter().position(|v| v.path == path) {
            Some(i) => self.variable_line_col.get(i).copied().flatten(),
            None => self
                .link_line_col
                .iter()
                .find(|(p, _)| p == path)
                .and_then(|(_, lc)| *lc),
        }
    }

    /// What a point sets: each variable's path and value, then each linked path (in the order
    /// first named) with the sum of its links' `offset + slope · x`.
    pub fn assignments(&self, values: &[f64]) -> Vec<(String, f64)> {
        let mut out: Vec<(String, f64)> = self
            .variables
            .iter()
            .zip(values)
            .map(|(v, &x)| (v.path.clone(), x))
            .collect();
        for (v, &x) in self.variables.iter().zip(values) {
            for l in &v.links {
                let y = l.offset + l.slope * x;
                match out
                    .iter_mut()
                    .skip(self.variables.len())
                    .find(|(p, _)| *p == l.path)
                {
                    Some((_, sum)) => *sum += y,
                    None => out.push((l.path.clone(), y)),
                }
            }
        }
        out
    }

    /// The metric keys the study reads: the objective's, then the constraints' (each once).
    pub fn keys(&self) -> Vec<&str> {
        let mut keys = vec![self.objective.key()];
        for c in &self.constraints {
            if !keys.contains(&c.key.as_str()) {
                keys.push(&c.key);
            }
        }
        keys
    }
}

fn check_cycles(cycles: &[CycleSpec]) -> Result<Vec<(String, f64)>, String> {
    if cycles.is_empty() {
        return Err("`cycles` is empty: name at least one".into());
    }
    let mut out: Vec<(String, f64)> = Vec::with_capacity(cycles.len());
    for c in cycles {
        let (name, w) = match c {
            CycleSpec::Weighted(n, w) => (n.clone(), *w),
            CycleSpec::Named(n) => (n.clone(), 1.0),
        };
        if !(w.is_finite() && w > 0.0) {
            return Err(format!(
                "cycle \"{name}\": the weight must be a positive finite number, got {w}"
            ));
        }
        if out.iter().any(|(n, _)| n.eq_ignore_ascii_case(&name)) {
            return Err(format!("cycle \"{name}\" is listed twice"));
        }
        out.push((name, w));
    }
    Ok(out)
}

fn check_variable(v: &VariableFile) -> Result<Variable, String> {
    let domain = match (v.range, v.integer) {
        (Some(_), Some(_)) => {
            return Err("give `range` or `integer`, not both".into());
        }
        (None, None) => {
            return Err(
                "give its bounds: `range: (min: .., max: ..)` or `integer: (min: .., max: ..)`"
                    .into(),
            )
        }
        (Some(r), None) => {
            if !(r.min.is_finite() && r.max.is_finite() && r.min <= r.max) {
                return Err(format!(
                    "range needs finite bounds with min <= max, got min {}, max {}",
                    r.min, r.max
                ));
            }
            Domain::Continuous(r)
        }
        (None, Some(r)) => {
            let scale = v.scale.unwrap_or(1.0);
            if !(scale.is_finite() && scale > 0.0) {
                return Err(format!(
                    "scale must be a positive finite number, got {scale}"
                ));
            }
            if r.min > r.max {
                return Err(format!(
                    "integer needs min <= max, got min {}, max {}",
                    r.min, r.max
                ));
            }
            if r.min.unsigned_abs().max(r.max.unsigned_abs()) > 1 << 52 {
                return Err("integer bounds must be within ±2^52 (exact as numbers)".into());
            }
            Domain::Integer(r, scale)
        }
    };
    if v.scale.is_some() && v.integer.is_none() {
        return Err("`scale` is for an integer variable (`integer: (min: .., max: ..)`)".into());
    }
    for l in &v.links {
        if !(l.offset.is_finite() && l.slope.is_finite()) {
            return Err(format!(
                "link \"{}\": offset and slope must be finite",
                l.path
            ));
        }
    }
    if let Some(s) = v.start {
        let (lo, hi) = match domain {
            Domain::Continuous(r) => (r.min, r.max),
            Domain::Integer(r, scale) => (r.min as f64 * scale, r.max as f64 * scale),
        };
        if !(s.is_finite() && lo <= s && s <= hi) {
            return Err(format!("start {s} is outside [{lo}, {hi}]"));
        }
        if let Domain::Integer(_, scale) = domain {
            if (s / scale).fract() != 0.0 {
                return Err(format!(
                    "start {s} is not a whole multiple of the scale {scale}"
                ));
            }
        }
    }
    let (lo, hi) = match domain {
        Domain::Continuous(r) => (r.min, r.max),
        Domain::Integer(r, scale) => (r.min as f64 * scale, r.max as f64 * scale),
    };
    if !(lo.is_finite() && hi.is_finite()) {
        return Err(format!(
            "its values reach {lo} .. {hi}: not finite numbers (scale too large)"
        ));
    }
    for l in &v.links {
        let (a, b) = (l.offset + l.slope * lo, l.offset + l.slope * hi);
        if !(a.is_finite() && b.is_finite()) {
            return Err(format!(
                "link \"{}\" reaches {a} .. {b}: not finite numbers",
                l.path
            ));
        }
    }
    Ok(Variable {
        path: v.path.clone(),
        domain,
        start: v.start,
        links: v.links.clone(),
    })
}

fn check_algorithm(a: &Algorithm) -> Result<(), String> {
    match *a {
        Algorithm::ParticleSwarm { particles, .. } => {
            if !(2..=MAX_PARTICLES).contains(&particles) {
                return Err(format!(
                    "ParticleSwarm particles must be in 2..={MAX_PARTICLES}, got {particles}"
                ));
            }
        }
        Algorithm::NelderMead { step } => {
            if !(step.is_finite() && step > 0.0 && step <= 1.0) {
                return Err(format!(
                    "NelderMead step is a fraction of each range, in (0, 1], got {step}"
                ));
            }
        }
        Algorithm::SimulatedAnnealing { temperature, .. } => {
            if !(temperature.is_finite() && temperature > 0.0) {
                return Err(format!(
                    "SimulatedAnnealing temperature must be a positive finite number (in the \
                     objective's unit), got {temperature}"
                ));
            }
        }
        Algorithm::LatinHypercube { .. } => {}
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"(
        topology: "../series_hybrid.ron",
        charge_sustaining: true,
        cycles: [("udds", 0.55), ("hwfet", 0.45)],
        variables: [
            (path: "engine.max_power_w", range: (min: 30000.0, max: 90000.0)),
            (path: "battery.cells", integer: (min: 72, max: 120)),
        ],
        objective: Minimize("fuel_l_per_100km"),
        constraints: [("perf.t_0_60_mph_s", Le(10.0)), ("max_trace_miss_mps", Le(1.0))],
        algorithm: ParticleSwarm(particles: 16, seed: 1),
        budget: (evaluations: 400),
    )"#;

    fn parse(text: &str) -> Result<OptimizeStudy, StudyError> {
        OptimizeStudy::parse(text, Path::new("studies/s.ron"))
    }

    #[test]
    fn a_study_reads_with_its_weights_and_keys() {
        let s = parse(GOOD).unwrap();
        assert_eq!(s.topology, Path::new("studies/../series_hybrid.ron"));
        assert_eq!(
            s.cycles,
            vec![("udds".into(), 0.55), ("hwfet".into(), 0.45)]
        );
        assert_eq!(
            s.keys(),
            [
                "fuel_l_per_100km",
                "perf.t_0_60_mph_s",
                "max_trace_miss_mps"
            ]
        );
        assert_eq!(s.key_line_col[1], Some((10, 24)));
    }

    #[test]
    fn bad_studies_name_the_line_and_the_fault() {
        let cases = [
            (
                "range: (min: 30000.0, max: 90000.0)",
                "range: (min: 9.0, max: 1.0)",
                ":6:20: variable \"engine.max_power_w\": range needs",
            ),
            (
                "integer: (min: 72, max: 120)",
                "integer: (min: 72, max: 120), range: (min: 1.0, max: 2.0)",
                "not both",
            ),
            (
                "(\"udds\", 0.55)",
                "(\"udds\", -1.0)",
                "weight must be a positive",
            ),
            ("particles: 16", "particles: 1", "particles must be in 2..="),
            (
                "evaluations: 400",
                "evaluations: 0",
                "budget evaluations must be in",
            ),
            ("Le(10.0)", "Lt(10.0)", "Lt"),
            (
                "\"battery.cells\"",
                "\"engine.max_power_w\"",
                "listed twice",
            ),
        ];
        for (from, to, want) in cases {
            let text = GOOD.replace(from, to);
            let e = parse(&text).unwrap_err().to_string();
            assert!(e.contains(want), "{to}: {e}");
            assert!(e.starts_with("studies/s.ron"), "{e}");
        }
    }

    #[test]
    fn integer_values_are_integers_with_equal_shares() {
        let v = Variable {
            path: "x".into(),
            domain: Domain::Integer(IntRange { min: 72, max: 75 }, 1.0),
            start: None,
            links: Vec::new(),
        };
        let got: Vec<f64> = [0.0, 0.2499, 0.25, 0.74, 0.76, 0.9999, 1.0, 7.0, -3.0]
            .iter()
            .map(|&u| v.value_at(u))
            .collect();
        assert_eq!(got, [72.0, 72.0, 73.0, 74.0, 75.0, 75.0, 75.0, 75.0, 72.0]);
        for k in 72..=75 {
            assert_eq!(v.value_at(v.fraction_of(k as f64)), k as f64);
        }
        let c = Variable {
            path: "y".into(),
            domain: Domain::Continuous(Range { min: 2.0, max: 4.0 }),
            start: None,
            links: Vec::new(),
        };
        assert_eq!(c.value_at(0.5), 3.0);
        assert_eq!(c.value_at(1.0), 4.0);
        assert_eq!(c.fraction_of(3.0), 0.5);
        let kwh = Variable {
            domain: Domain::Integer(IntRange { min: 5, max: 8 }, 1000.0),
            ..v
        };
        assert_eq!(kwh.value_at(0.0), 5000.0);
        assert_eq!(kwh.value_at(1.0), 8000.0);
        assert_eq!(kwh.value_at(kwh.fraction_of(7000.0)), 7000.0);
    }

    #[test]
    fn links_follow_their_variable() {
        let text = GOOD.replace(
            "range: (min: 30000.0, max: 90000.0)",
            "range: (min: 30000.0, max: 90000.0), links: [(path: \"wheels.road_load.mass_kg\", offset: 1000.0, slope: 0.01)]",
        );
        let s = parse(&text).unwrap();
        let a = s.assignments(&[50000.0, 80.0]);
        assert_eq!(
            a,
            vec![
                ("engine.max_power_w".to_string(), 50000.0),
                ("battery.cells".to_string(), 80.0),
                ("wheels.road_load.mass_kg".to_string(), 1500.0),
            ]
        );
        let twice = text.replace("\"battery.cells\"", "\"wheels.road_load.mass_kg\"");
        assert!(parse(&twice)
            .unwrap_err()
            .to_string()
            .contains("names a variable"));
        let both = text.replace(
            "integer: (min: 72, max: 120)",
            "integer: (min: 72, max: 120), links: [(path: \"wheels.road_load.mass_kg\", slope: 2.0)]",
        );
        let s = parse(&both).unwrap();
        assert_eq!(s.assignments(&[50000.0, 80.0])[2].1, 1660.0);
    }

    #[test]
    fn violations_are_relative_and_zero_when_met() {
        assert_eq!(Bound::Le(10.0).violation(9.0), 0.0);
        assert_eq!(Bound::Le(10.0).violation(12.0), 0.2);
        assert_eq!(Bound::Ge(6.5).violation(6.5), 0.0);
        assert_eq!(Bound::Ge(0.0).violation(-0.5), 0.5);
    }
}

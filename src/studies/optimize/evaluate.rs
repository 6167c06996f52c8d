//! One evaluation of a design point: its runs (through the sweep machinery, so a point of an
//! optimisation is run exactly as a row of a sweep), its objective and constraint values, and
//! its rank ([`Evaluation::rank`]: feasibility first).

use crate::studies::study::{Metric, ParamValue, Parameter, Study, Values};
use crate::studies::sweep::Sweep;
use crate::studies::table::Row;
use crate::studies::{Points, Sampling, StudyError};

use super::spec::{Objective, OptimizeStudy};

/// Rank of an infeasible point with no violation (it is `INFEASIBLE · (1 + violation)`):
/// above any objective value a study can have, with the relative resolution of an `f64` left
/// for the violation.
pub const INFEASIBLE: f64 = 1e100;

/// Rank of a point whose runs failed: after every infeasible one.
pub const FAILED: f64 = 1e300;

/// A status cell that means the runs gave their figures (`ok`, or a run's warnings).
pub fn status_ok(status: &str) -> bool {
    status == "ok" || status.starts_with("warning: ")
}

/// One evaluation: the variables, what the runs gave, and how it stands.
#[derive(Clone, Debug, PartialEq)]
pub struct Evaluation {
    /// Its number in the history, from 0.
    pub index: u64,
    /// The variables' values, in the study's order.
    pub values: Vec<f64>,
    /// `ok`, the runs' warnings, or why the point has no figures.
    pub status: String,
    /// The evaluation this one repeats (the same values: not run again).
    pub repeat_of: Option<u64>,
    /// The objective on each cycle (a summary key on several cycles; empty otherwise).
    pub per_cycle: Vec<Option<f64>>,
    /// The objective: the weighted mean over the cycles of a summary key, or the perf/label
    /// figure (`None`: the point failed).
    pub objective: Option<f64>,
    /// Each constraint's value: the worst cycle's for a summary key.
    pub constraints: Vec<Option<f64>>,
    /// Sum of the constraints' relative violations ([`super::spec::Bound::violation`]).
    pub violation: f64,
    /// Whether every constraint holds (and the point has figures).
    pub feasible: bool,
}

impl Evaluation {
    /// From the figures of a point: combines the cycles, measures the violation.
    pub(crate) fn from_parts(
        study: &OptimizeStudy,
        index: u64,
        values: Vec<f64>,
        status: String,
        per_cycle: Vec<Option<f64>>,
        single: Option<f64>,
        constraints: Vec<Option<f64>>,
    ) -> Evaluation {
        let objective = if per_cycle.is_empty() {
            single
        } else {
            let mut sum = 0.0;
            let mut weights = 0.0;
            let mut all = true;
            for ((_, w), v) in study.cycles.iter().zip(&per_cycle) {
                match v {
                    Some(v) => {
                        sum += w * v;
                        weights += w;
                    }
                    None => all = false,
                }
            }
            (all && weights > 0.0).then(|| sum / weights)
        };
        let objective = objective.filter(|v| v.is_finite() && status_ok(&status));
        let mut violation = 0.0;
        let mut complete = objective.is_some();
        for (c, v) in study.constraints.iter().zip(&constraints) {
            match v {
                Some(g) => violation += c.bound.violation(*g),
                None => complete = false,
            }
        }
        let feasible = complete && violation == 0.0;
        Evaluation {
            index,
            values,
            status,
            repeat_of: None,
            per_cycle,
            objective: if complete { objective } else { None },
            constraints,
            violation,
            feasible,
        }
    }

    /// Whether the point has figures (its runs did not fail).
    pub fn ran(&self) -> bool {
        self.objective.is_some()
    }

    /// The rank the optimiser minimises, feasibility first: a feasible point ranks by its
    /// objective (negated when maximised), any infeasible one after every feasible one by its
    /// violation, a failed one last. The optimisers only compare ranks.
    pub fn rank(&self, objective: &Objective) -> f64 {
        match self.objective {
            None => FAILED,
            Some(f) if self.feasible => match objective {
                Objective::Minimize(_) => f,
                Objective::Maximize(_) => -f,
            },
            Some(_) => INFEASIBLE * (1.0 + self.violation),
        }
    }
}

/// Where each key of the study is among a sweep's metric columns, and whether it is per
/// cycle (a summary key) or per point (`perf.…`, `label.…`).
pub(crate) struct Columns {
    /// Index in the sweep's metric cells of the objective's key.
    objective: usize,
    pub(crate) objective_per_cycle: bool,
    constraints: Vec<(usize, bool)>,
}

/// A function giving a point's figures from the variables' values.
pub(crate) type FigureFn = dyn Fn(&[f64]) -> super::Figures + Send + Sync;

/// Where the figures of a point come from.
pub(crate) enum Source {
    /// Runs of the topology, as a sweep's rows.
    Runs(Box<Sweep>, Columns),
    /// A function of the variables' values.
    Function(Box<FigureFn>),
}

/// The sweep that runs the study's points: the variables as Range parameters, the metrics the
/// keys need.
pub(crate) fn prepare_sweep(study: &OptimizeStudy) -> Result<(Sweep, Columns), StudyError> {
    let keys = study.keys();
    let mut metrics = vec![Metric::Summary];
    if keys.iter().any(|k| k.starts_with("perf.")) {
        metrics.push(Metric::Perf);
    }
    if keys.iter().any(|k| k.starts_with("label.")) {
        metrics.push(Metric::Label);
    }
    // The parameters: the variables, then their links; checked with the middle point.
    let middle: Vec<f64> = study.variables.iter().map(|v| v.value_at(0.5)).collect();
    let set = study.assignments(&middle);
    let parameters: Vec<Parameter> = set
        .iter()
        .map(|(path, x)| Parameter {
            path: path.clone(),
            values: Values::Range { min: *x, max: *x },
        })
        .collect();
    let first: Vec<Vec<f64>> = set.iter().map(|(_, x)| vec![*x]).collect();
    let line_col: Vec<Option<(usize, usize)>> =
        set.iter().map(|(p, _)| study.line_col_of(p)).collect();
    let sweep_study = Study {
        path: study.path.clone(),
        topology: study.topology.clone(),
        cycles: study.cycles.iter().map(|(c, _)| c.clone()).collect(),
        charge_sustaining: study.charge_sustaining,
        parameters,
        sampling: Sampling::LatinHypercube { points: 1, seed: 0 },
        metrics,
        points: Points::Lhs(first),
        param_line_col: line_col,
    };
    let sweep = Sweep::prepare(sweep_study).map_err(|e| match e {
        StudyError::Cycle { name, error, .. } => {
            let i = study.cycles.iter().position(|(c, _)| *c == name);
            StudyError::Invalid {
                path: study.path.clone(),
                line_col: i.and_then(|i| study.cycle_line_col.get(i).copied().flatten()),
                message: format!("cycle \"{name}\": {error}"),
            }
        }
        e => e,
    })?;
    // A value of the wrong type fails at every point: an error of the study, said once. Tried
    // at the middle, and at 0.3 of the ranges (a Range over a field of whole numbers fails
    // there).
    let base = sweep.base();
    let probe: Vec<f64> = study.variables.iter().map(|v| v.value_at(0.3)).collect();
    for (at, values) in [
        ("the middle of the ranges", &middle),
        ("0.3 of the ranges", &probe),
    ] {
        for (path, x) in study.assignments(values) {
            let mut file = base.clone();
            let value = crate::studies::table::number(x);
            if let Err(e) =
                crate::topology::apply_overrides(&mut file, &[(path.as_str(), value.as_str())])
            {
                let whole = matches!(
                    study
                        .variables
                        .iter()
                        .find(|v| v.path == path)
                        .map(|v| v.domain),
                    Some(super::spec::Domain::Continuous(_))
                ) && x.fract() != 0.0;
                // Away from the middle only a value of the wrong type is the study's fault
                // (another may break a rule between fields that the search is to find out).
                let wrong_type = matches!(
                    &e,
                    crate::topology::OverrideError::BadValue { message, .. }
                        if message.starts_with("not a value for")
                );
                if !std::ptr::eq(values, &middle) && !wrong_type {
                    continue;
                }
                return Err(StudyError::Invalid {
                    path: study.path.clone(),
                    line_col: study.line_col_of(&path),
                    message: format!(
                        "at {at}, {}: {e}{}",
                        study.topology.display(),
                        if whole {
                            " (if the field takes whole numbers, give the variable \
                             `integer: (min: .., max: ..)`)"
                        } else {
                            ""
                        }
                    ),
                });
            }
        }
    }
    let find = |i: usize, key: &str| -> Result<(usize, bool), StudyError> {
        match sweep.metrics.iter().position(|m| m == key) {
            Some(j) => Ok((j, !(key.starts_with("perf.") || key.starts_with("label.")))),
            None => {
                let near = sweep
                    .metrics
                    .iter()
                    .map(|m| (strsim::jaro_winkler(m, key), m))
                    .filter(|(s, _)| *s > 0.85)
                    .max_by(|a, b| a.0.total_cmp(&b.0))
                    .map(|(_, m)| format!(" (did you mean \"{m}\"?)"))
                    .unwrap_or_default();
                Err(StudyError::Invalid {
                    path: study.path.clone(),
                    line_col: study.key_line_col.get(i).copied().flatten(),
                    message: format!(
                        "\"{key}\" is not a figure of a run of {}{near}: use a numeric summary \
                         key (`evdevs run … --summary s.json` lists them, nested keys with \
                         dots), perf.<key> (`evdevs perf`) or label.<key> (`evdevs label`)",
                        study.topology.display()
                    ),
                })
            }
        }
    };
    let (objective, objective_per_cycle) = find(0, study.objective.key())?;
    let constraints = study
        .constraints
        .iter()
        .enumerate()
        .map(|(i, c)| find(i + 1, &c.key))
        .collect::<Result<Vec<_>, _>>()?;
    Ok((
        sweep,
        Columns {
            objective,
            objective_per_cycle,
            constraints,
        },
    ))
}

fn cell(row: &Row, j: usize) -> Option<f64> {
    row.metrics
        .get(j)
        .and_then(|c| c.parse::<f64>().ok())
        .filter(|v| v.is_finite())
}

/// Evaluates the point `values` (the variables' values) as evaluation `index`.
pub(crate) fn evaluate(
    study: &OptimizeStudy,
    source: &Source,
    index: u64,
    values: Vec<f64>,
) -> Evaluation {
    match source {
        Source::Runs(sweep, columns) => from_runs(study, sweep, columns, index, values),
        Source::Function(f) => from_function(study, f, index, values),
    }
}

fn from_function(study: &OptimizeStudy, f: &FigureFn, index: u64, values: Vec<f64>) -> Evaluation {
    let (status, figures) = match f(&values) {
        Ok(fig) => ("ok".to_string(), fig),
        Err(e) => (crate::studies::table::one_line(&e), Vec::new()),
    };
    let get = |k: &str| {
        figures
            .iter()
            .find(|(n, _)| n == k)
            .map(|(_, v)| *v)
            .filter(|v| v.is_finite())
    };
    let objective = get(study.objective.key());
    let constraints: Vec<Option<f64>> = study.constraints.iter().map(|c| get(&c.key)).collect();
    let status = match (
        status_ok(&status),
        objective.is_some(),
        constraints.iter().position(Option::is_none),
    ) {
        (true, false, _) => format!("no value of {}", study.objective.key()),
        (true, true, Some(i)) => format!("no value of {}", study.constraints[i].key),
        _ => status,
    };
    Evaluation::from_parts(
        study,
        index,
        values,
        status,
        Vec::new(),
        objective,
        constraints,
    )
}

/// Runs the point `values` as evaluation `index`: one row per cycle.
fn from_runs(
    study: &OptimizeStudy,
    sweep: &Sweep,
    columns: &Columns,
    index: u64,
    values: Vec<f64>,
) -> Evaluation {
    let params: Vec<ParamValue> = study
        .assignments(&values)
        .into_iter()
        .map(|(_, x)| ParamValue::Number(x))
        .collect();
    let rows = sweep.run_values(index, &params);
    let mut status = "ok".to_string();
    let mut warnings = Vec::new();
    for r in &rows {
        if r.status == "ok" {
            continue;
        }
        let text = if rows.len() > 1 {
            format!("{}: {}", r.cycle, r.status)
        } else {
            r.status.clone()
        };
        if status_ok(&r.status) {
            warnings.push(text);
        } else {
            status = text;
            break;
        }
    }
    if status == "ok" && !warnings.is_empty() {
        status = format!("warning: {}", warnings.join("; ").replace("warning: ", ""));
    }
    let key_missing = |key: &str, cycle: &str| {
        if key.starts_with("perf.") || key.starts_with("label.") || rows.len() == 1 {
            format!("no value of {key}")
        } else {
            format!("no value of {key} on {cycle}")
        }
    };
    let (per_cycle, single) = if columns.objective_per_cycle && rows.len() > 1 {
        (
            rows.iter().map(|r| cell(r, columns.objective)).collect(),
            None,
        )
    } else {
        (
            Vec::new(),
            rows.first().and_then(|r| cell(r, columns.objective)),
        )
    };
    if status_ok(&status) {
        let missing = if per_cycle.is_empty() {
            single
                .is_none()
                .then(|| key_missing(study.objective.key(), &rows[0].cycle))
        } else {
            per_cycle
                .iter()
                .zip(&rows)
                .find(|(v, _)| v.is_none())
                .map(|(_, r)| key_missing(study.objective.key(), &r.cycle))
        };
        if let Some(m) = missing {
            status = m;
        }
    }
    let mut constraints = Vec::with_capacity(study.constraints.len());
    for (c, &(j, per_cycle_key)) in study.constraints.iter().zip(&columns.constraints) {
        let values: Vec<Option<f64>> = if per_cycle_key {
            rows.iter().map(|r| cell(r, j)).collect()
        } else {
            vec![rows.first().and_then(|r| cell(r, j))]
        };
        let worst = if values.iter().any(Option::is_none) {
            if status_ok(&status) {
                let at = values.iter().position(Option::is_none).unwrap_or(0);
                status = key_missing(&c.key, &rows[at.min(rows.len() - 1)].cycle);
            }
            None
        } else {
            let it = values.iter().flatten().copied();
            match c.bound {
                super::spec::Bound::Le(_) => it.reduce(f64::max),
                super::spec::Bound::Ge(_) => it.reduce(f64::min),
            }
        };
        constraints.push(worst);
    }
    Evaluation::from_parts(study, index, values, status, per_cycle, single, constraints)
}

//! Design optimisation (`evdevs optimize`): the variables of a topology searched for the best
//! objective under constraints, by a seeded optimiser ([`spec::Algorithm`]), each point run
//! as a row of a sweep is (charge-sustaining where the study says, with its perf and label
//! figures where its keys need them).
//!
//! Constraints are handled by feasibility first ([`Evaluation::rank`]): a point meeting every
//! constraint beats any that does not; two feasible points compare by their objective, two
//! infeasible ones by their total relative violation; a point whose runs fail comes last.
//! The history ([`history`]) has one row per evaluation in the order the optimiser asked for
//! them, the same whatever the number of threads; `--resume` replays the search against it
//! without running its points again. The best point is written into the topology
//! ([`best_topology`]). See `docs/STUDIES.md`.

mod evaluate;
pub mod history;
mod plot;
mod search;
pub mod spec;

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Seek, SeekFrom};
use std::path::{Path, PathBuf};

pub use evaluate::{status_ok, Evaluation, FAILED, INFEASIBLE};
pub use plot::render_convergence_svg;
pub use spec::{Algorithm, Bound, Constraint, Domain, Objective, OptimizeStudy, Variable};

use crate::report::OutputTarget;
use crate::topology::{self, TopologyFile};

use super::output::partial_path;
use super::sweep::Sweep;
use super::StudyError;

/// How far a search has got (for a progress display).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Progress {
    /// Evaluations made (including those taken from a resumed history).
    pub done: u64,
    /// The budget.
    pub total: u64,
    /// The best feasible objective so far, if any point is feasible.
    pub best: Option<f64>,
}

/// A study made ready to run: its sweep prepared (topology parsed, cycles read, keys found).
pub struct Optimizer {
    /// The study.
    pub study: OptimizeStudy,
    source: evaluate::Source,
}

/// The figures of a point computed by a function instead of runs: `(key, value)` for every
/// key the study reads, or why there are none.
pub type Figures = Result<Vec<(String, f64)>, String>;

/// How a search went.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// Every evaluation, in order.
    pub history: Vec<Evaluation>,
    /// Index of the best evaluation: the best feasible one, or with none feasible the least
    /// violating one (`None`: every point failed).
    pub best: Option<u64>,
    /// Whether some point is feasible.
    pub feasible: bool,
    /// Evaluations taken from the resumed history.
    pub resumed: u64,
    /// Whether the optimiser ended before the budget was spent (converged).
    pub converged: bool,
}

impl Outcome {
    /// The best evaluation.
    pub fn best(&self) -> Option<&Evaluation> {
        self.best.and_then(|i| self.history.get(i as usize))
    }

    /// Evaluations whose values had been evaluated before (not run again).
    pub fn repeats(&self) -> usize {
        self.history
            .iter()
            .filter(|e| e.repeat_of.is_some())
            .count()
    }

    /// Evaluations whose runs failed.
    pub fn failed(&self) -> usize {
        self.history
            .iter()
            .filter(|e| e.repeat_of.is_none() && !e.ran())
            .count()
    }
}

/// How to run a search into files.
#[derive(Clone, Debug)]
pub struct OptimizeOptions {
    /// Worker threads (≥ 1); the results do not depend on it.
    pub jobs: usize,
    /// Continue the history in `<out>.partial` (or a complete `out`, to spend a larger budget).
    pub resume: bool,
}

impl Default for OptimizeOptions {
    fn default() -> Self {
        OptimizeOptions {
            jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
            resume: false,
        }
    }
}

impl Optimizer {
    /// Reads the study's topology and cycles and checks its variables and keys (a path the
    /// topology does not have, a key no run reports: errors naming the study's line).
    pub fn prepare(study: OptimizeStudy) -> Result<Optimizer, StudyError> {
        let (sweep, columns) = evaluate::prepare_sweep(&study)?;
        Ok(Optimizer {
            study,
            source: evaluate::Source::Runs(Box::new(sweep), columns),
        })
    }

    /// The same search with each point's figures given by `f` (of the variables' values)
    /// instead of runs of the topology (which is not read): for analytic checks of the
    /// search, the constraints, the history and `--resume`. The objective and every
    /// constraint are per point (the cycles' weights are not used).
    pub fn with_function(
        study: OptimizeStudy,
        f: impl Fn(&[f64]) -> Figures + Send + Sync + 'static,
    ) -> Optimizer {
        Optimizer {
            study,
            source: evaluate::Source::Function(Box::new(f)),
        }
    }

    /// Runs the point `values` (one per variable) as evaluation `index`.
    pub fn evaluate(&self, index: u64, values: Vec<f64>) -> Evaluation {
        evaluate::evaluate(&self.study, &self.source, index, values)
    }

    fn sweep(&self) -> Result<&Sweep, StudyError> {
        match &self.source {
            evaluate::Source::Runs(sweep, _) => Ok(sweep),
            evaluate::Source::Function(_) => Err(StudyError::Test {
                path: self.study.path.clone(),
                message: "this search's figures come from a function, not a topology".into(),
            }),
        }
    }

    /// The history's header.
    pub fn header(&self) -> Vec<String> {
        history::header(&self.study, self.per_cycle())
    }

    /// Whether the objective has a value per cycle (a summary key on several cycles).
    fn per_cycle(&self) -> bool {
        match &self.source {
            evaluate::Source::Runs(_, columns) => {
                columns.objective_per_cycle && self.study.cycles.len() > 1
            }
            evaluate::Source::Function(_) => false,
        }
    }

    /// The study file, the topology, its included files and the cycle files.
    pub fn inputs(&self) -> Vec<PathBuf> {
        match &self.source {
            evaluate::Source::Runs(sweep, _) => sweep.inputs(),
            evaluate::Source::Function(_) => vec![self.study.path.clone()],
        }
    }

    /// Runs the search, handing each batch of new evaluations to `write`; `resumed` are the
    /// evaluations of a history being continued. Stops between points when `cancel` says so.
    pub fn run(
        &self,
        jobs: usize,
        resumed: Vec<Evaluation>,
        write: &mut (dyn FnMut(&[Evaluation]) -> Result<(), StudyError> + Send),
        progress: &(dyn Fn(Progress) + Sync),
        cancel: &(dyn Fn() -> bool + Sync),
    ) -> Result<(Outcome, bool), StudyError> {
        let n_resumed = resumed.len() as u64;
        self.check_resumed(&resumed)?;
        let mut ledger = search::Ledger::new(resumed, write);
        progress(Progress {
            done: 0,
            total: self.study.budget.evaluations,
            best: None,
        });
        search::search(self, jobs, &mut ledger, progress, cancel)?;
        let cancelled = ledger.stop == Some(search::Stop::Cancelled);
        let converged = ledger.stop.is_none();
        let history = std::mem::take(&mut ledger.history);
        let (best, feasible) = best_of(&self.study, &history);
        Ok((
            Outcome {
                resumed: n_resumed.min(history.len() as u64),
                history,
                best,
                feasible,
                converged,
            },
            cancelled,
        ))
    }

    /// A history to be continued must be this study's: no more rows than the budget, and its
    /// first and last evaluated rows run again to the same cells (a changed cycle, topology,
    /// link or `charge_sustaining` shows there; the values the search asks for are checked
    /// row by row as it goes).
    fn check_resumed(&self, resumed: &[Evaluation]) -> Result<(), StudyError> {
        let budget = self.study.budget.evaluations;
        let bad = |message: String| StudyError::Table {
            path: self.study.path.clone(),
            message,
        };
        if resumed.len() as u64 > budget {
            return Err(bad(format!(
                "--resume: the history holds {} evaluations, more than the budget of {budget}: \
                 raise `budget` to continue it, or run afresh without --resume",
                resumed.len()
            )));
        }
        let ran: Vec<&Evaluation> = resumed.iter().filter(|e| e.repeat_of.is_none()).collect();
        let mut probes: Vec<&Evaluation> = ran.first().copied().into_iter().collect();
        if let Some(last) = ran.last() {
            if ran.len() > 1 {
                probes.push(last);
            }
        }
        for e in probes {
            let again = self.evaluate(e.index, e.values.clone());
            if history::cells(&again) != history::cells(e) {
                return Err(bad(format!(
                    "--resume: evaluation {} of the history does not come out the same when run \
                     again (the study, its topology, its cycles or evdevs changed since it was \
                     written): {} then, {} now; run afresh without --resume",
                    e.index,
                    e.objective
                        .map_or_else(|| e.status.clone(), super::table::number),
                    again
                        .objective
                        .map_or_else(|| again.status.clone(), super::table::number)
                )));
            }
        }
        Ok(())
    }

    /// The topology with the values of evaluation `e` applied.
    pub fn topology_at(&self, e: &Evaluation) -> Result<TopologyFile, StudyError> {
        let mut file = self.sweep()?.base().clone();
        let set: Vec<(String, String)> = self
            .study
            .assignments(&e.values)
            .into_iter()
            .map(|(p, x)| (p, super::table::number(x)))
            .collect();
        topology::apply_overrides(&mut file, &set).map_err(|error| {
            StudyError::from(topology::TopologyError::Override {
                path: self.study.topology.clone(),
                line_col: None,
                error: Box::new(error),
            })
        })?;
        Ok(file)
    }
}

/// The best feasible evaluation (the earliest of equals), or with none feasible the least
/// violating one that ran; and whether it is feasible.
pub fn best_of(study: &OptimizeStudy, history: &[Evaluation]) -> (Option<u64>, bool) {
    let first_min = |it: &mut dyn Iterator<Item = (&Evaluation, f64)>| {
        it.fold(None::<(&Evaluation, f64)>, |acc, (e, r)| match acc {
            Some((_, best)) if best <= r => acc,
            _ => Some((e, r)),
        })
        .map(|(e, _)| e.index)
    };
    let feasible = first_min(
        &mut history
            .iter()
            .filter(|e| e.feasible && e.repeat_of.is_none())
            .map(|e| (e, e.rank(&study.objective))),
    );
    if feasible.is_some() {
        return (feasible, true);
    }
    let least = first_min(
        &mut history
            .iter()
            .filter(|e| e.ran() && e.repeat_of.is_none())
            .map(|e| (e, e.violation)),
    );
    (least, false)
}

/// A warning when the objective takes the same value at every point that ran (at least
/// three distinct ones): it does not depend on the variables, or is not a figure of this model
/// (`fuel_l_per_100km` of a battery-electric car is 0 everywhere).
pub fn constant_objective(study: &OptimizeStudy, history: &[Evaluation]) -> Option<String> {
    let ran: Vec<&Evaluation> = history
        .iter()
        .filter(|e| e.ran() && e.repeat_of.is_none())
        .collect();
    let first = ran.first()?.objective?;
    (ran.len() >= 3 && ran.iter().all(|e| e.objective == Some(first))).then(|| {
        format!(
            "the objective {} is {} at all {} points that ran: it does not depend on the \
             variables (is it a figure of this model?)",
            study.objective.key(),
            super::table::number(first),
            ran.len()
        )
    })
}

/// Runs `opt` with its history in `out` (streamed to `<out>.partial`, renamed when the search
/// ends; with [`OptimizeOptions::resume`], continued from it). An interrupted search leaves
/// the partial file and returns [`StudyError::Interrupted`].
pub fn optimize_to_file(
    opt: &Optimizer,
    out: &Path,
    opts: &OptimizeOptions,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<Outcome, StudyError> {
    let target = OutputTarget::resolve(out)?;
    let partial = partial_path(&target.resolved);
    let header = opt.header();
    let io = |p: &Path, error: std::io::Error| StudyError::Io {
        path: p.to_path_buf(),
        error,
    };
    let mut resumed = Vec::new();
    let mut keep_bytes = 0;
    if opts.resume {
        let from = if partial.exists() {
            partial.clone()
        } else if target.resolved.exists() {
            // A finished history: continued with a larger budget, in a new partial file.
            std::fs::copy(&target.resolved, &partial).map_err(|e| io(&partial, e))?;
            partial.clone()
        } else {
            return Err(StudyError::Table {
                path: partial.clone(),
                message: format!(
                    "--resume: neither this file nor {} exists; run without --resume",
                    target.given.display()
                ),
            });
        };
        let r = history::read(&opt.study, &from, &header)?;
        keep_bytes = r.bytes;
        resumed = r.evaluations;
    }
    let mut file: File = OpenOptions::new()
        .create(true)
        .truncate(false)
        .read(true)
        .write(true)
        .open(&partial)
        .map_err(|e| io(&partial, e))?;
    if resumed.is_empty() {
        file.set_len(0).map_err(|e| io(&partial, e))?;
        let mut w = csv::Writer::from_writer(&mut file);
        w.write_record(&header)
            .map_err(|e| io(&partial, std::io::Error::other(e)))?;
        w.flush().map_err(|e| io(&partial, e))?;
    } else {
        file.set_len(keep_bytes).map_err(|e| io(&partial, e))?;
    }
    file.seek(SeekFrom::End(0)).map_err(|e| io(&partial, e))?;
    let (outcome, cancelled) = {
        let mut w = csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(BufWriter::new(&mut file));
        let mut write = |rows: &[Evaluation]| -> Result<(), StudyError> {
            for e in rows {
                w.write_record(history::cells(e))
                    .map_err(|err| io(&partial, std::io::Error::other(err)))?;
            }
            w.flush().map_err(|err| io(&partial, err))
        };
        opt.run(opts.jobs, resumed, &mut write, progress, cancel)?
    };
    file.sync_all().map_err(|e| io(&partial, e))?;
    drop(file);
    if cancelled {
        return Err(StudyError::Interrupted {
            done: outcome.history.len() as u64,
            total: opt.study.budget.evaluations,
            partial,
        });
    }
    std::fs::rename(&partial, &target.resolved).map_err(|e| io(&target.resolved, e))?;
    Ok(outcome)
}

/// The text of the topology with evaluation `e` written in, to be written at `dest`: a
/// header saying where it comes from, then the topology as the loader reads it
/// ([`topology::write::to_ron`]). Checked before it is returned: read back at `dest`, it
/// gives the same blocks with the same parameters, and it builds there.
pub fn best_topology(
    opt: &Optimizer,
    outcome: &Outcome,
    e: &Evaluation,
    dest: &Path,
) -> Result<String, StudyError> {
    let mut file = opt.topology_at(e)?;
    let topo_dir = opt
        .study
        .topology
        .parent()
        .unwrap_or(Path::new(""))
        .to_path_buf();
    let dest_dir = dest.parent().unwrap_or(Path::new("")).to_path_buf();
    let canon = |p: &Path| {
        let p = if p.as_os_str().is_empty() {
            Path::new(".")
        } else {
            p
        };
        std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf())
    };
    if canon(&topo_dir) != canon(&dest_dir) {
        let abs_topo_dir = canon(&topo_dir);
        topology::write::rebase_includes(&mut file, &|p: &str| {
            if Path::new(p).is_absolute() {
                p.to_string()
            } else {
                abs_topo_dir.join(p).to_string_lossy().into_owned()
            }
        });
    }
    let body = topology::write::to_ron(&file).map_err(|err| StudyError::Test {
        path: opt.study.topology.clone(),
        message: format!("cannot write the topology: {err}"),
    })?;
    let text = format!("{}{body}", best_header(opt, outcome, e));
    let back = topology::parse_str(&text, dest).map_err(|err| StudyError::Test {
        path: dest.to_path_buf(),
        message: format!("the best point's topology does not read back (a bug): {err}"),
    })?;
    if !topology::write::equivalent(&file, &back) {
        return Err(StudyError::Test {
            path: dest.to_path_buf(),
            message: "the best point's topology reads back different (a bug)".into(),
        });
    }
    topology::build(back, dest, opt.sweep()?.load(0)).map_err(|err| StudyError::Test {
        path: dest.to_path_buf(),
        message: format!(
            "the best point's topology does not build at this place ({err}); a file it names \
             relative to {} is not found from here: write it beside the topology",
            opt.study.topology.display()
        ),
    })?;
    Ok(text)
}

fn best_header(opt: &Optimizer, outcome: &Outcome, e: &Evaluation) -> String {
    let s = &opt.study;
    let mut h = String::new();
    let what = if outcome.feasible {
        "the best feasible point"
    } else {
        "the least-violating point (NO point met the constraints)"
    };
    h.push_str(&format!(
        "// {} with {what} of {} (evdevs optimize: evaluation {} of {}).\n",
        s.topology.display(),
        s.path.display(),
        e.index,
        outcome.history.len()
    ));
    for (p, x) in s.assignments(&e.values) {
        h.push_str(&format!("//   {p} = {}\n", super::table::number(x)));
    }
    let num = |v: Option<f64>| v.map_or_else(|| "-".to_string(), super::table::number);
    h.push_str(&format!("// {}: {}", s.objective.key(), num(e.objective)));
    if !e.per_cycle.is_empty() {
        let parts: Vec<String> = s
            .cycles
            .iter()
            .zip(&e.per_cycle)
            .map(|((c, w), v)| format!("{c} {} (weight {w})", num(*v)))
            .collect();
        h.push_str(&format!(" = weighted mean of {}", parts.join(", ")));
    }
    h.push('\n');
    for (c, v) in s.constraints.iter().zip(&e.constraints) {
        let held = v.is_some_and(|g| c.bound.violation(g) == 0.0);
        h.push_str(&format!(
            "// {} = {} ({} {})\n",
            c.key,
            num(*v),
            if held { "meets" } else { "VIOLATES" },
            c.bound.text()
        ));
    }
    let cs = if s.charge_sustaining {
        " --charge-sustaining"
    } else {
        ""
    };
    h.push_str("// Reproduce:");
    for (c, _) in &s.cycles {
        h.push_str(&format!(" evdevs run <this file> --cycle {c}{cs};"));
    }
    h.push_str(" evdevs perf <this file>\n");
    h.push_str(
        "// (written by the loader: every parameter, defaults included; comments dropped)\n",
    );
    h
}

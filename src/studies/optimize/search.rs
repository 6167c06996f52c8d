//! The optimisers (argmin's particle swarm, Nelder–Mead and simulated annealing, and a Latin
//! hypercube of the whole budget) driven through one cost function that owns the budget, the
//! history and the pool of threads.
//!
//! The optimisers see the unit cube: a coordinate `u ∈ [0, 1]` is a variable's place in its
//! range ([`super::spec::Variable::value_at`]); Nelder–Mead, which knows no bounds, works on
//! `z ∈ ℝ` with `u = (1 − cos πz)/2`, which folds any step back into the box. Every request
//! is numbered in the order the optimiser makes it; a batch (a swarm's population, the
//! hypercube) is run across the pool and its results kept in request order, so the history
//! and the search are the same whatever the number of threads. A request whose values were
//! evaluated before is a repeat (not run again); one that the history being resumed holds is
//! taken from it (checked value by value). The budget is a number of requests: when it is
//! spent, or the run is cancelled, the cost function returns an error that ends the search.

use std::collections::HashMap;
use std::sync::Mutex;

use argmin::core::{CostFunction, Error as ArgminError, Executor};
use argmin::solver::neldermead::NelderMead;
use argmin::solver::particleswarm::ParticleSwarm;
use argmin::solver::simulatedannealing::{Anneal, SimulatedAnnealing};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::studies::StudyError;

use super::evaluate::Evaluation;
use super::spec::Algorithm;
use super::{Optimizer, Progress};

/// Why the search stopped before the optimiser did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Stop {
    /// Every evaluation of the budget was made.
    Budget,
    /// `cancel` said so.
    Cancelled,
    /// Writing the history failed (the error is kept).
    Failed,
}

/// How an optimiser's coordinates become places in the ranges.
#[derive(Clone, Copy)]
enum Mapping {
    Unit,
    Folded,
}

impl Mapping {
    fn unit(self, x: f64) -> f64 {
        match self {
            Mapping::Unit => x,
            Mapping::Folded => (1.0 - (std::f64::consts::PI * x).cos()) / 2.0,
        }
    }
}

/// The state the cost function keeps across requests.
pub(crate) struct Ledger<'w> {
    /// Every evaluation so far, in order.
    pub history: Vec<Evaluation>,
    /// Evaluations read from the history being resumed, not yet asked for again.
    pub resumed: Vec<Evaluation>,
    /// Index of the first evaluation of each set of values.
    seen: HashMap<Vec<u64>, u64>,
    /// Rank and objective of the best feasible evaluation so far (kept as they come, for the
    /// progress display).
    best: Option<(f64, f64)>,
    /// Why the search was stopped, if it was.
    pub stop: Option<Stop>,
    /// The error that stopped it.
    pub error: Option<StudyError>,
    /// Where new evaluations are written.
    write: &'w mut (dyn FnMut(&[Evaluation]) -> Result<(), StudyError> + Send),
}

impl<'w> Ledger<'w> {
    pub(crate) fn new(
        resumed: Vec<Evaluation>,
        write: &'w mut (dyn FnMut(&[Evaluation]) -> Result<(), StudyError> + Send),
    ) -> Ledger<'w> {
        Ledger {
            history: Vec::new(),
            resumed,
            seen: HashMap::new(),
            best: None,
            stop: None,
            error: None,
            write,
        }
    }
}

fn key(values: &[f64]) -> Vec<u64> {
    values.iter().map(|v| v.to_bits()).collect()
}

/// Evaluations after which a key no point has a value of ends the search.
const MISSING_KEY_EVALUATIONS: usize = 10;

/// The error ending a search whose first [`MISSING_KEY_EVALUATIONS`] points that ran all lack
/// the same key: a figure this model does not have (a label's mpgge of a battery car).
fn missing_key(study: &super::spec::OptimizeStudy, history: &[Evaluation]) -> Option<StudyError> {
    let ran: Vec<&Evaluation> = history
        .iter()
        .filter(|e| e.repeat_of.is_none())
        .take(MISSING_KEY_EVALUATIONS)
        .collect();
    let first = ran.first()?;
    let same = ran.len() == MISSING_KEY_EVALUATIONS
        && first.status.starts_with("no value of ")
        && ran.iter().all(|e| e.status == first.status);
    same.then(|| StudyError::Invalid {
        path: study.path.clone(),
        line_col: None,
        message: format!(
            "the first {MISSING_KEY_EVALUATIONS} evaluations all have {}: the model does not \
             give that figure; the search is stopped",
            first.status
        ),
    })
}

/// The cost function the optimisers call.
struct Problem<'a, 'w> {
    opt: &'a Optimizer,
    budget: u64,
    mapping: Mapping,
    jobs: usize,
    pool: &'a rayon::ThreadPool,
    ledger: Mutex<&'a mut Ledger<'w>>,
    progress: &'a (dyn Fn(Progress) + Sync),
    cancel: &'a (dyn Fn() -> bool + Sync),
    /// Simulated annealing's moves: their random numbers and the initial temperature.
    anneal: Option<(Mutex<ChaCha8Rng>, f64)>,
    /// Ranks of points already evaluated and recorded, answered once without a new row (the
    /// first simplex of Nelder–Mead, whose set-up cannot be stopped).
    known: Mutex<HashMap<Vec<u64>, f64>>,
}

fn stopped() -> ArgminError {
    ArgminError::msg("evdevs: the search is stopped")
}

impl Problem<'_, '_> {
    fn values(&self, x: &[f64]) -> Vec<f64> {
        self.opt
            .study
            .variables
            .iter()
            .zip(x)
            .map(|(v, &c)| v.value_at(self.mapping.unit(c)))
            .collect()
    }

    /// Evaluates the requests `xs` in order, as far as the budget goes: their ranks.
    fn batch(&self, xs: &[&Vec<f64>]) -> Result<Vec<f64>, ArgminError> {
        let mut guard = self.ledger.lock().map_err(|_| stopped())?;
        let ledger: &mut Ledger<'_> = &mut guard;
        if ledger.stop.is_some() {
            return Err(stopped());
        }
        let start = ledger.history.len() as u64;
        let take = (self.budget.saturating_sub(start) as usize).min(xs.len());
        // What each request is: taken from the resumed history, a repeat, or to be run.
        enum Job {
            Resumed(Evaluation),
            Repeat(u64),
            Run(Vec<f64>),
        }
        let mut jobs = Vec::with_capacity(take);
        let mut batch_seen: HashMap<Vec<u64>, u64> = HashMap::new();
        for (j, x) in xs[..take].iter().enumerate() {
            let index = start + j as u64;
            let values = self.values(x);
            let k = key(&values);
            let job = if let Some(e) = ledger.resumed.get(index as usize) {
                if key(&e.values) != k {
                    ledger.error = Some(StudyError::Table {
                        path: self.opt.study.path.clone(),
                        message: format!(
                            "--resume: evaluation {index} of the history has other values than \
                             the search asks for now (the study, its topology or evdevs \
                             changed{}): run it afresh without --resume",
                            if matches!(self.opt.study.algorithm, Algorithm::LatinHypercube { .. })
                            {
                                "; a LatinHypercube design depends on its budget, so its \
                                 history cannot be continued with another"
                            } else {
                                ""
                            }
                        ),
                    });
                    ledger.stop = Some(Stop::Failed);
                    return Err(stopped());
                }
                Job::Resumed(e.clone())
            } else if let Some(&first) = ledger.seen.get(&k).or_else(|| batch_seen.get(&k)) {
                Job::Repeat(first)
            } else {
                batch_seen.insert(k, index);
                Job::Run(values)
            };
            jobs.push(job);
        }
        let run = |(j, job): (usize, &Job)| -> Option<Option<Evaluation>> {
            match job {
                Job::Run(values) => {
                    if (self.cancel)() {
                        return None;
                    }
                    let e = self.opt.evaluate(start + j as u64, values.clone());
                    Some(Some(e))
                }
                _ => Some(None),
            }
        };
        let runs: Vec<Option<Option<Evaluation>>> = if self.jobs <= 1 {
            jobs.iter().enumerate().map(run).collect()
        } else {
            self.pool
                .install(|| jobs.par_iter().enumerate().map(run).collect())
        };
        let mut ranks = Vec::with_capacity(take);
        let mut new = Vec::new();
        let mut cancelled = false;
        for (j, (job, ran)) in jobs.into_iter().zip(runs).enumerate() {
            let index = start + j as u64;
            let e = match (job, ran) {
                (_, None) => {
                    cancelled = true;
                    break;
                }
                (Job::Resumed(e), _) => e,
                (Job::Run(_), Some(Some(e))) => {
                    new.push(e.clone());
                    e
                }
                (Job::Repeat(first), _) => {
                    let original = ledger
                        .history
                        .get(first as usize)
                        .or_else(|| new.iter().find(|e| e.index == first))
                        .cloned();
                    let Some(mut e) = original else {
                        cancelled = true;
                        break;
                    };
                    e.index = index;
                    e.repeat_of = Some(first);
                    new.push(e.clone());
                    e
                }
                (Job::Run(_), Some(None)) => {
                    cancelled = true;
                    break;
                }
            };
            let rank = e.rank(&self.opt.study.objective);
            ranks.push(rank);
            if let (true, Some(f)) = (e.feasible, e.objective) {
                if ledger.best.map_or(true, |(r, _)| rank < r) {
                    ledger.best = Some((rank, f));
                }
            }
            ledger.seen.entry(key(&e.values)).or_insert(index);
            ledger.history.push(e);
        }
        if let Some(e) = missing_key(&self.opt.study, &ledger.history) {
            let _ = (ledger.write)(&new);
            ledger.error = Some(e);
            ledger.stop = Some(Stop::Failed);
            return Err(stopped());
        }
        if let Err(e) = (ledger.write)(&new) {
            ledger.error = Some(e);
            ledger.stop = Some(Stop::Failed);
            return Err(stopped());
        }
        (self.progress)(Progress {
            done: ledger.history.len() as u64,
            total: self.budget,
            best: ledger.best.map(|(_, f)| f),
        });
        if cancelled {
            ledger.stop = Some(Stop::Cancelled);
            return Err(stopped());
        }
        if take < xs.len() || ledger.history.len() as u64 >= self.budget {
            ledger.stop = Some(Stop::Budget);
            if take < xs.len() {
                return Err(stopped());
            }
        }
        Ok(ranks)
    }
}

impl CostFunction for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, x: &Vec<f64>) -> Result<f64, ArgminError> {
        if let Some(r) = self.known.lock().ok().and_then(|mut k| k.remove(&key(x))) {
            return Ok(r);
        }
        let r = self.batch(&[x])?;
        r.into_iter().next().ok_or_else(stopped)
    }

    fn bulk_cost<P>(&self, params: &[P]) -> Result<Vec<f64>, ArgminError>
    where
        P: std::borrow::Borrow<Vec<f64>> + argmin::core::SyncAlias,
        f64: argmin::core::SendAlias,
    {
        let xs: Vec<&Vec<f64>> = params.iter().map(|p| p.borrow()).collect();
        self.batch(&xs)
    }
}

impl Anneal for Problem<'_, '_> {
    type Param = Vec<f64>;
    type Output = Vec<f64>;
    type Float = f64;

    /// A move of every coordinate by a normal step of 0.2·√(T/T₀) of its range, kept in the
    /// box: wide at the start, narrowing as the temperature falls.
    fn anneal(&self, x: &Vec<f64>, temperature: f64) -> Result<Vec<f64>, ArgminError> {
        let Some((rng, t0)) = &self.anneal else {
            return Ok(x.clone());
        };
        let mut rng = rng.lock().map_err(|_| stopped())?;
        let scale = 0.2 * (temperature / t0).clamp(0.0, 1.0).sqrt();
        Ok(x.iter()
            .map(|&c| {
                // A standard normal number from two uniforms (Box–Muller).
                let u1: f64 = rng.random::<f64>().max(f64::MIN_POSITIVE);
                let u2: f64 = rng.random();
                let n = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                (c + scale * n).clamp(0.0, 1.0)
            })
            .collect())
    }
}

/// What every [`Problem`] of a search shares.
struct Context<'a> {
    opt: &'a Optimizer,
    budget: u64,
    jobs: usize,
    pool: &'a rayon::ThreadPool,
    progress: &'a (dyn Fn(Progress) + Sync),
    cancel: &'a (dyn Fn() -> bool + Sync),
}

impl<'a> Context<'a> {
    fn problem<'l, 'w>(
        &self,
        ledger: &'l mut Ledger<'w>,
        mapping: Mapping,
        anneal: Option<(Mutex<ChaCha8Rng>, f64)>,
    ) -> Problem<'l, 'w>
    where
        'a: 'l,
    {
        Problem {
            opt: self.opt,
            budget: self.budget,
            mapping,
            jobs: self.jobs,
            pool: self.pool,
            ledger: Mutex::new(ledger),
            progress: self.progress,
            cancel: self.cancel,
            anneal,
            known: Mutex::new(HashMap::new()),
        }
    }
}

/// Runs the study's algorithm until the budget is spent, the optimiser ends or `cancel`;
/// `ledger` holds what was done.
pub(crate) fn search(
    opt: &Optimizer,
    jobs: usize,
    ledger: &mut Ledger<'_>,
    progress: &(dyn Fn(Progress) + Sync),
    cancel: &(dyn Fn() -> bool + Sync),
) -> Result<(), StudyError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.max(1))
        .build()
        .map_err(|e| StudyError::Threads(e.to_string()))?;
    let n = opt.study.variables.len();
    let budget = opt.study.budget.evaluations;
    let ctx = Context {
        opt,
        budget,
        jobs,
        pool: &pool,
        progress,
        cancel,
    };
    let outcome: Result<(), ArgminError> = match opt.study.algorithm {
        Algorithm::ParticleSwarm { particles, seed } => {
            let solver = ParticleSwarm::new((vec![0.0; n], vec![1.0; n]), particles)
                .with_rng_generator(ChaCha8Rng::seed_from_u64(seed));
            Executor::new(ctx.problem(ledger, Mapping::Unit, None), solver)
                .configure(|s| s.max_iters(u64::MAX))
                .run()
                .map(|_| ())
        }
        Algorithm::LatinHypercube { seed } => {
            let ranges = vec![(0.0, 1.0); n];
            let columns = crate::studies::sampling::latin_hypercube(&ranges, budget, seed);
            let xs: Vec<Vec<f64>> = (0..budget as usize)
                .map(|i| columns.iter().map(|c| c[i]).collect())
                .collect();
            let refs: Vec<&Vec<f64>> = xs.iter().collect();
            ctx.problem(ledger, Mapping::Unit, None)
                .batch(&refs)
                .map(|_| ())
        }
        Algorithm::SimulatedAnnealing { seed, temperature } => {
            let rng = ChaCha8Rng::seed_from_u64(seed);
            let moves = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9_7f4a_7c15);
            SimulatedAnnealing::new_with_rng(temperature, rng).and_then(|solver| {
                let start = start_point(opt, Mapping::Unit);
                let anneal = Some((Mutex::new(moves), temperature));
                Executor::new(ctx.problem(ledger, Mapping::Unit, anneal), solver)
                    .configure(|s| s.param(start).max_iters(u64::MAX))
                    .run()
                    .map(|_| ())
            })
        }
        Algorithm::NelderMead { step } => nelder_mead(&ctx, n, step, ledger),
    };
    match (outcome, ledger.stop) {
        (_, Some(Stop::Failed)) => Err(ledger.error.take().unwrap_or_else(|| StudyError::Table {
            path: opt.study.path.clone(),
            message: "the search stopped".into(),
        })),
        (Ok(()), _) | (Err(_), Some(_)) => Ok(()),
        (Err(e), None) => Err(StudyError::Invalid {
            path: opt.study.path.clone(),
            line_col: None,
            message: format!("the optimiser stopped: {e}"),
        }),
    }
}

/// The variables' `start` (the middle of the range without one), in the optimiser's
/// coordinates.
fn start_point(opt: &Optimizer, mapping: Mapping) -> Vec<f64> {
    let values: Vec<f64> = opt
        .study
        .variables
        .iter()
        .map(|v| v.start.unwrap_or_else(|| v.value_at(0.5)))
        .collect();
    coordinates(opt, &values, mapping)
}

/// Where the values `values` are in the optimiser's coordinates.
fn coordinates(opt: &Optimizer, values: &[f64], mapping: Mapping) -> Vec<f64> {
    opt.study
        .variables
        .iter()
        .zip(values)
        .map(|(v, &x)| {
            let u = v.fraction_of(x);
            match mapping {
                Mapping::Unit => u,
                Mapping::Folded => (1.0 - 2.0 * u).clamp(-1.0, 1.0).acos() / std::f64::consts::PI,
            }
        })
        .collect()
}

/// Smallest Nelder–Mead simplex edge (fraction of the ranges) a restart may have.
const NM_MIN_STEP: f64 = 1e-6;

/// Nelder–Mead from the start point; each time it converges it is restarted around the best
/// point so far with a simplex half as large, until the budget is spent or the edge is below
/// [`NM_MIN_STEP`].
fn nelder_mead(
    ctx: &Context<'_>,
    n: usize,
    step: f64,
    ledger: &mut Ledger<'_>,
) -> Result<(), ArgminError> {
    let mut centre = start_point(ctx.opt, Mapping::Folded);
    let mut step = step;
    loop {
        let mut simplex = vec![centre.clone()];
        for i in 0..n {
            let mut v = centre.clone();
            v[i] += step;
            simplex.push(v);
        }
        // The simplex is evaluated here, as one batch: argmin's set-up of Nelder–Mead cannot
        // be stopped by the budget or a cancel (it would panic), so it gets known ranks.
        let refs: Vec<&Vec<f64>> = simplex.iter().collect();
        let ranks = match ctx.problem(ledger, Mapping::Folded, None).batch(&refs) {
            Ok(r) if ledger.stop.is_none() => r,
            Ok(_) => return Ok(()),
            Err(e) if ledger.stop.is_some() => {
                let _ = e;
                return Ok(());
            }
            Err(e) => return Err(e),
        };
        let problem = ctx.problem(ledger, Mapping::Folded, None);
        if let Ok(mut known) = problem.known.lock() {
            known.extend(simplex.iter().map(|v| key(v)).zip(ranks));
        }
        let solver = NelderMead::new(simplex).with_sd_tolerance(1e-12)?;
        let run = Executor::new(problem, solver)
            .configure(|s| s.max_iters(u64::MAX))
            .run()
            .map(|_| ());
        if ledger.stop.is_some() {
            return Ok(());
        }
        run?;
        step /= 2.0;
        if step < NM_MIN_STEP {
            return Ok(());
        }
        let objective = &ctx.opt.study.objective;
        let Some(best) = ledger
            .history
            .iter()
            .min_by(|a, b| a.rank(objective).total_cmp(&b.rank(objective)))
        else {
            return Ok(());
        };
        centre = coordinates(ctx.opt, &best.values, Mapping::Folded);
    }
}

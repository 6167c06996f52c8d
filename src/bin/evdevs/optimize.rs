//! `evdevs optimize STUDY.ron …`: design optimisation (`docs/STUDIES.md`).

use std::io::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use anyhow::{bail, Context, Result};
use clap::Args;

use evdevs::report::output::{check_distinct, check_writable, write_string_atomic, OutputTarget};
use evdevs::studies::optimize::{
    self, Evaluation, OptimizeOptions, OptimizeStudy, Optimizer, Outcome, Progress,
};
use evdevs::studies::table::number;

use crate::progress::Bar;
use crate::signals;

/// `evdevs optimize` arguments.
#[derive(Args, Debug)]
pub struct OptimizeArgs {
    /// Study file (RON): topology, weighted cycles, variables, objective, constraints,
    /// algorithm, budget.
    pub study: PathBuf,
    /// The history: one row per evaluation, in order (needed by --resume).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the topology with the best point in it here (`evdevs run` / `evdevs perf` on it
    /// reproduce the figures).
    #[arg(long)]
    pub best: Option<PathBuf>,
    /// Worker threads (default: the number of cores); the results do not depend on it.
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Continue from `<out>.partial` (an interrupted search) or `<out>` (a larger budget),
    /// without running its evaluations again.
    #[arg(long, requires = "out")]
    pub resume: bool,
    /// SVG of the best feasible objective against the evaluations.
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

pub fn optimize_cmd(a: &OptimizeArgs) -> Result<()> {
    signals::install();
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: give at least 1 worker thread"),
        Some(j) => j,
        None => OptimizeOptions::default().jobs,
    };
    let study = OptimizeStudy::load(&a.study)?;
    let opt = Optimizer::prepare(study).with_context(|| format!("study {}", a.study.display()))?;
    let mut outs = Vec::new();
    for (flag, p) in [("--out", &a.out), ("--best", &a.best), ("--plot", &a.plot)] {
        if let Some(p) = p {
            outs.push((flag, OutputTarget::resolve(p)?));
            check_writable(p)?;
        }
    }
    // The history is streamed into `<out>.partial`: that file is an output too.
    if let Some(out) = &a.out {
        let target = OutputTarget::resolve(out)?;
        let partial = evdevs::studies::output::partial_path(&target.resolved);
        outs.push(("--out (its .partial)", OutputTarget::resolve(&partial)?));
    }
    let inputs = opt.inputs();
    let named: Vec<(&'static str, &std::path::Path)> =
        inputs.iter().map(|p| ("an input", p.as_path())).collect();
    let targets: Vec<(&str, &OutputTarget)> = outs.iter().map(|(f, t)| (*f, t)).collect();
    check_distinct(&named, &targets)?;

    let wall = Instant::now();
    let bar = Bar::new("optimize", "evaluations", opt.study.budget.evaluations);
    let progress = |p: Progress| {
        let best = p.best.map_or_else(
            || "no feasible point yet".to_string(),
            |b| format!("best {}", short(b)),
        );
        bar.update(p.done, Some(best))
    };
    let cancel = || signals::caught().is_some();
    let opts = OptimizeOptions {
        jobs,
        resume: a.resume,
    };
    let res = match &a.out {
        Some(out) => optimize::optimize_to_file(&opt, out, &opts, &progress, &cancel),
        None => {
            let mut discard = |_: &[Evaluation]| Ok(());
            match opt.run(jobs, Vec::new(), &mut discard, &progress, &cancel) {
                Ok((o, true)) => {
                    bar.finish();
                    bail!(
                        "interrupted after {} of {} evaluations; nothing kept (without --out \
                         there is no history to --resume from)",
                        o.history.len(),
                        opt.study.budget.evaluations
                    );
                }
                Ok((o, false)) => Ok(o),
                Err(e) => Err(e),
            }
        }
    };
    bar.finish();
    let outcome = res.with_context(|| format!("optimizing {}", a.study.display()))?;
    let secs = wall.elapsed().as_secs_f64();
    report(&opt, &outcome, secs, a)?;
    if outcome.best.is_none() {
        bail!(
            "every evaluation failed; the first: {}",
            outcome
                .history
                .first()
                .map_or("(none)", |e| e.status.as_str())
        );
    }
    if let Some(w) = optimize::constant_objective(&opt.study, &outcome.history) {
        let _ = writeln!(std::io::stderr(), "warning: {w}");
    }
    // Everything is computed before anything but the history is written.
    let best_text = match (&a.best, outcome.best()) {
        (Some(path), Some(e)) => Some((path, optimize::best_topology(&opt, &outcome, e, path)?)),
        _ => None,
    };
    let svg = match &a.plot {
        Some(path) => Some((
            path,
            optimize::render_convergence_svg(&opt.study, &outcome.history)
                .map_err(anyhow::Error::msg)?,
        )),
        None => None,
    };
    if let Some((path, text)) = best_text {
        write_string_atomic(path, &text)?;
        crate::outln!("best point written into {}", path.display())?;
    }
    if let Some((path, svg)) = svg {
        write_string_atomic(path, &svg)?;
    }
    Ok(())
}

fn report(opt: &Optimizer, o: &Outcome, secs: f64, a: &OptimizeArgs) -> Result<()> {
    let s = &opt.study;
    let runs = o.history.len() - o.repeats() - o.resumed as usize;
    crate::outln!(
        "{}: {} evaluations ({} run now, {} repeats of earlier points{}, {} failed){} in {secs:.1} s{}",
        a.study.display(),
        o.history.len(),
        runs,
        o.repeats(),
        if o.resumed > 0 {
            format!(", {} from the resumed history", o.resumed)
        } else {
            String::new()
        },
        o.failed(),
        if o.converged {
            " - the optimiser converged before the budget"
        } else {
            ""
        },
        a.out
            .as_ref()
            .map(|p| format!(" -> {}", p.display()))
            .unwrap_or_default()
    )?;
    let Some(e) = o.best() else {
        return Ok(());
    };
    if o.feasible {
        crate::outln!("best feasible point: evaluation {}", e.index)?;
    } else {
        let _ = writeln!(
            std::io::stderr(),
            "warning: no evaluation meets the constraints; the least-violating point is \
             evaluation {} (total relative violation {})",
            e.index,
            number(e.violation)
        );
        crate::outln!(
            "NO FEASIBLE POINT: least-violating point: evaluation {} (violation {})",
            e.index,
            number(e.violation)
        )?;
    }
    for (v, x) in s.variables.iter().zip(&e.values) {
        crate::outln!("  {} = {}", v.path, number(*x))?;
    }
    let num = |v: Option<f64>| v.map_or_else(|| "-".to_string(), number);
    let per_cycle: Vec<String> = s
        .cycles
        .iter()
        .zip(&e.per_cycle)
        .map(|((c, _), v)| format!("{c} {}", num(*v)))
        .collect();
    crate::outln!(
        "  {} = {}{}",
        s.objective.key(),
        num(e.objective),
        if per_cycle.is_empty() {
            String::new()
        } else {
            format!(" ({})", per_cycle.join(", "))
        }
    )?;
    for (c, v) in s.constraints.iter().zip(&e.constraints) {
        let held = v.is_some_and(|g| c.bound.violation(g) == 0.0);
        crate::outln!(
            "  {} = {} ({} {})",
            c.key,
            num(*v),
            if held { "meets" } else { "violates" },
            c.bound.text()
        )?;
    }
    Ok(())
}

/// Six significant digits.
fn short(x: f64) -> String {
    format!("{:.6}", x)
        .trim_end_matches('0')
        .trim_end_matches('.')
        .to_string()
}

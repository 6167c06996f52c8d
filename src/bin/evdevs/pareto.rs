//! `evdevs pareto`: the non-dominated rows of a sweep's table.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;

use evdevs::report::output::{check_distinct, check_writable, write_string_atomic, OutputTarget};
use evdevs::studies::pareto::{self, Objective, Sense};

/// `evdevs pareto` arguments.
#[derive(Args, Debug)]
pub struct ParetoArgs {
    /// The table (CSV with a header: a sweep's output, or any table of numbers).
    pub table: PathBuf,
    /// A column to minimise (repeatable; with --maximize, in the order given).
    #[arg(long, value_name = "COLUMN")]
    pub minimize: Vec<String>,
    /// A column to maximise (repeatable).
    #[arg(long, value_name = "COLUMN")]
    pub maximize: Vec<String>,
    /// Only the rows of this cycle (the `cycle` column).
    #[arg(long)]
    pub cycle: Option<String>,
    /// Write the front's rows (all their columns) as CSV here instead of printing them.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write an SVG of the two objectives: every row and the front (exactly two objectives).
    #[arg(long)]
    pub plot: Option<PathBuf>,
}

/// The objectives in command-line order: the `--minimize` ones, then the `--maximize` ones.
fn objectives(a: &ParetoArgs) -> Vec<Objective> {
    let o = |column: &String, sense| Objective {
        column: column.clone(),
        sense,
    };
    a.minimize
        .iter()
        .map(|c| o(c, Sense::Minimize))
        .chain(a.maximize.iter().map(|c| o(c, Sense::Maximize)))
        .collect()
}

pub fn pareto_cmd(a: &ParetoArgs) -> Result<()> {
    let objs = objectives(a);
    let mut outs = Vec::new();
    for (flag, p) in [("--out", &a.out), ("--plot", &a.plot)] {
        if let Some(p) = p {
            outs.push((flag, OutputTarget::resolve(p)?));
            check_writable(p)?;
        }
    }
    let targets: Vec<(&str, &OutputTarget)> = outs.iter().map(|(f, t)| (*f, t)).collect();
    check_distinct(&[("the table", a.table.as_path())], &targets)?;
    if a.plot.is_some() && objs.len() != 2 {
        anyhow::bail!("--plot needs exactly two objectives (got {})", objs.len());
    }
    let mut file = std::fs::File::open(&a.table)
        .with_context(|| format!("{}: cannot read the table", a.table.display()))?;
    let f = pareto::pareto_front(&mut file, &a.table, &objs, a.cycle.as_deref())?;
    let csv = pareto::front_csv(&f)?;
    let svg = match pareto::render_front_svg(&f, &objs) {
        Some(r) if a.plot.is_some() => Some(r.map_err(|e| anyhow::anyhow!("the plot: {e}"))?),
        _ => None,
    };
    if let Some(out) = &a.out {
        write_string_atomic(out, &csv).with_context(|| format!("writing {}", out.display()))?;
    }
    if let (Some(plot), Some(svg)) = (&a.plot, &svg) {
        write_string_atomic(plot, svg).with_context(|| format!("writing {}", plot.display()))?;
    }
    if a.out.is_none() {
        crate::emit(format_args!("{csv}"))?;
    }
    let mut err = std::io::stderr();
    let _ = std::io::Write::write_fmt(
        &mut err,
        format_args!(
            "{} non-dominated rows of {} ({} left out: status not ok, another cycle, no number, infeasible or a repeat)\n",
            f.rows.len(),
            f.all.len(),
            f.skipped
        ),
    );
    Ok(())
}

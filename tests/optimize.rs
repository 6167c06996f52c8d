//! The design optimiser's search, constraints, history and resume, on analytic objectives
//! given through `Optimizer::with_function` (the same search, ranking, history and resume
//! as a study of runs; only the figures come from a formula).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;

use evdevs::studies::optimize::{
    optimize_to_file, Evaluation, OptimizeOptions, OptimizeStudy, Optimizer, Outcome,
};
use evdevs::studies::StudyError;

/// How close the swarm gets to the constrained optimum of the quadratic (each coordinate).
const X_TOL: f64 = 0.02;
/// How close its objective gets to the optimum's 0.5.
const F_TOL: f64 = 1e-3;

fn study(
    variables: &str,
    objective: &str,
    constraints: &str,
    algorithm: &str,
    budget: u64,
) -> OptimizeStudy {
    let text = format!(
        "(topology: \"unused.ron\", cycles: [\"udds\"], variables: [{variables}], \
         objective: {objective}, constraints: [{constraints}], algorithm: {algorithm}, \
         budget: (evaluations: {budget}))"
    );
    OptimizeStudy::parse(&text, Path::new("analytic.ron")).unwrap()
}

/// min (x − 3)² + (y − 2)² subject to x + y ≤ 4, x, y ∈ [0, 5]: the optimum is the
/// projection of (3, 2) on the line, (2.5, 1.5), where f = 0.5.
fn quadratic(algorithm: &str, budget: u64) -> Optimizer {
    let s = study(
        "(path: \"a.x\", range: (min: 0.0, max: 5.0)), (path: \"a.y\", range: (min: 0.0, max: 5.0))",
        "Minimize(\"f\")",
        "(\"g\", Le(4.0))",
        algorithm,
        budget,
    );
    Optimizer::with_function(s, |v| {
        let (x, y) = (v[0], v[1]);
        Ok(vec![
            ("f".into(), (x - 3.0).powi(2) + (y - 2.0).powi(2)),
            ("g".into(), x + y),
        ])
    })
}

fn run(opt: &Optimizer, jobs: usize) -> Outcome {
    let mut discard = |_: &[Evaluation]| Ok(());
    let (o, cancelled) = opt
        .run(jobs, Vec::new(), &mut discard, &|_| {}, &|| false)
        .unwrap();
    assert!(!cancelled);
    o
}

fn tmp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("evdevs-optimize-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

#[test]
fn the_swarm_finds_the_constrained_optimum_of_a_quadratic() {
    let o = run(&quadratic("ParticleSwarm(particles: 20, seed: 3)", 1000), 2);
    assert!(o.feasible);
    let best = o.best().unwrap();
    assert!((best.values[0] - 2.5).abs() < X_TOL, "{:?}", best.values);
    assert!((best.values[1] - 1.5).abs() < X_TOL, "{:?}", best.values);
    assert!(
        (best.objective.unwrap() - 0.5).abs() < F_TOL,
        "{:?}",
        best.objective
    );
    assert!(best.constraints[0].unwrap() <= 4.0);
    assert_eq!(o.history.len(), 1000);
}

#[test]
fn nelder_mead_and_annealing_reach_the_optimum_too() {
    for (algorithm, tol) in [
        ("NelderMead(step: 0.25)", 0.02),
        ("SimulatedAnnealing(seed: 5, temperature: 1.0)", 0.1),
    ] {
        let o = run(&quadratic(algorithm, 1500), 1);
        let best = o.best().unwrap();
        assert!(o.feasible, "{algorithm}");
        assert!(
            (best.values[0] - 2.5).abs() < tol && (best.values[1] - 1.5).abs() < tol,
            "{algorithm}: {:?} f {:?}",
            best.values,
            best.objective
        );
    }
}

#[test]
fn integer_variables_stay_integers() {
    let s = study(
        "(path: \"a.k\", integer: (min: -5, max: 5)), \
         (path: \"a.m\", integer: (min: 2, max: 9), scale: 1000.0)",
        "Minimize(\"f\")",
        "",
        "ParticleSwarm(particles: 8, seed: 11)",
        200,
    );
    let opt = Optimizer::with_function(s, |v| {
        Ok(vec![(
            "f".into(),
            (v[0] - 2.4).powi(2) + (v[1] / 1000.0 - 6.6).powi(2),
        )])
    });
    let o = run(&opt, 2);
    for e in &o.history {
        assert_eq!(e.values[0], e.values[0].round(), "{:?}", e.values);
        assert!((-5.0..=5.0).contains(&e.values[0]));
        assert_eq!(e.values[1] % 1000.0, 0.0, "{:?}", e.values);
        assert!((2000.0..=9000.0).contains(&e.values[1]));
    }
    let best = o.best().unwrap();
    assert_eq!(&best.values[..2], &[2.0, 7000.0]);
    // Repeated integer points are not run again.
    assert!(o.repeats() > 0);
    for e in o.history.iter().filter(|e| e.repeat_of.is_some()) {
        let first = &o.history[e.repeat_of.unwrap() as usize];
        assert_eq!(first.values, e.values);
        assert!(first.repeat_of.is_none());
    }
}

#[test]
fn the_history_is_the_same_whatever_the_thread_count() {
    let dir = tmp("jobs");
    let mut files = Vec::new();
    for jobs in [1, 2, 3] {
        let out = dir.join(format!("h{jobs}.csv"));
        let opts = OptimizeOptions {
            jobs,
            resume: false,
        };
        optimize_to_file(
            &quadratic("ParticleSwarm(particles: 7, seed: 9)", 100),
            &out,
            &opts,
            &|_| {},
            &|| false,
        )
        .unwrap();
        files.push(std::fs::read(&out).unwrap());
    }
    assert_eq!(files[0], files[1]);
    assert_eq!(files[0], files[2]);
    let text = String::from_utf8(files[0].clone()).unwrap();
    assert_eq!(text.lines().count(), 101);
    assert!(text.starts_with("evaluation,a.x,a.y,status,repeat_of,feasible,violation,f,g\n0,"));
    // Another seed, another search.
    let out = dir.join("other.csv");
    optimize_to_file(
        &quadratic("ParticleSwarm(particles: 7, seed: 10)", 100),
        &out,
        &OptimizeOptions::default(),
        &|_| {},
        &|| false,
    )
    .unwrap();
    assert_ne!(std::fs::read(&out).unwrap(), files[0]);
}

/// Rows a resume runs again to check the history (its first and last evaluated rows).
const RESUME_PROBES: u64 = 2;

/// A counting quadratic: how many points it was asked for.
fn counted(algorithm: &str, budget: u64, calls: Arc<AtomicU64>) -> Optimizer {
    let s = quadratic(algorithm, budget).study.clone();
    Optimizer::with_function(s, move |v| {
        calls.fetch_add(1, Ordering::SeqCst);
        Ok(vec![
            ("f".into(), (v[0] - 3.0).powi(2) + (v[1] - 2.0).powi(2)),
            ("g".into(), v[0] + v[1]),
        ])
    })
}

#[test]
fn resume_continues_without_repeating_evaluations() {
    for algorithm in [
        "ParticleSwarm(particles: 6, seed: 2)",
        "NelderMead(step: 0.3)",
    ] {
        let dir = tmp(if algorithm.starts_with('P') {
            "resume-pso"
        } else {
            "resume-nm"
        });
        let whole = dir.join("whole.csv");
        let calls = Arc::new(AtomicU64::new(0));
        let opts = OptimizeOptions {
            jobs: 2,
            resume: false,
        };
        optimize_to_file(
            &counted(algorithm, 60, calls.clone()),
            &whole,
            &opts,
            &|_| {},
            &|| false,
        )
        .unwrap();
        let runs_whole = calls.load(Ordering::SeqCst);

        // Interrupted after some evaluations: the partial file is kept.
        let cut = dir.join("cut.csv");
        let calls = Arc::new(AtomicU64::new(0));
        let c = calls.clone();
        let cancel = move || c.load(Ordering::SeqCst) >= 25;
        let err = optimize_to_file(
            &counted(algorithm, 60, calls.clone()),
            &cut,
            &opts,
            &|_| {},
            &cancel,
        )
        .unwrap_err();
        assert!(matches!(err, StudyError::Interrupted { .. }), "{err}");
        assert!(!cut.exists());
        let partial = dir.join("cut.csv.partial");
        let kept_text = std::fs::read_to_string(&partial).unwrap();
        let kept = kept_text.lines().count() - 1;
        // The kept rows that were run (not repeats: `repeat_of`, the 5th cell, empty).
        let kept_runs = kept_text
            .lines()
            .skip(1)
            .filter(|l| l.split(',').nth(4) == Some(""))
            .count() as u64;
        assert!(kept > 0 && kept < 60, "{kept}");

        // Resumed: the same history as the uninterrupted search, and the kept evaluations are
        // not asked for again.
        let calls = Arc::new(AtomicU64::new(0));
        let resume = OptimizeOptions {
            jobs: 1,
            resume: true,
        };
        optimize_to_file(
            &counted(algorithm, 60, calls.clone()),
            &cut,
            &resume,
            &|_| {},
            &|| false,
        )
        .unwrap();
        assert_eq!(
            std::fs::read(&cut).unwrap(),
            std::fs::read(&whole).unwrap(),
            "{algorithm}"
        );
        assert!(!partial.exists());
        let after = calls.load(Ordering::SeqCst);
        // What was kept is not run again: the rest of the search, and the two rows the resume
        // runs again to check that the history is this study's.
        assert!(
            after <= runs_whole - kept_runs + RESUME_PROBES,
            "{algorithm}: {after} runs after resuming {kept} of {runs_whole}"
        );

        // A larger budget continues a finished history.
        let calls = Arc::new(AtomicU64::new(0));
        let o = optimize_to_file(
            &counted(algorithm, 80, calls.clone()),
            &cut,
            &resume,
            &|_| {},
            &|| false,
        )
        .unwrap();
        assert_eq!(o.resumed, 60);
        assert_eq!(o.history.len(), 80);
        assert!(calls.load(Ordering::SeqCst) <= 20 + RESUME_PROBES);
    }
}

#[test]
fn resume_refuses_a_history_of_another_study() {
    let dir = tmp("other-study");
    let out = dir.join("h.csv");
    let opts = OptimizeOptions {
        jobs: 1,
        resume: false,
    };
    optimize_to_file(
        &quadratic("ParticleSwarm(particles: 4, seed: 1)", 12),
        &out,
        &opts,
        &|_| {},
        &|| false,
    )
    .unwrap();
    // Another seed asks for other points: evaluation 0 differs.
    let resume = OptimizeOptions {
        jobs: 1,
        resume: true,
    };
    let err = optimize_to_file(
        &quadratic("ParticleSwarm(particles: 4, seed: 2)", 20),
        &out,
        &resume,
        &|_| {},
        &|| false,
    )
    .unwrap_err()
    .to_string();
    assert!(err.contains("other values"), "{err}");
    // Another objective: another header.
    let s = study(
        "(path: \"a.x\", range: (min: 0.0, max: 1.0))",
        "Maximize(\"h\")",
        "",
        "NelderMead()",
        5,
    );
    let opt = Optimizer::with_function(s, |v| Ok(vec![("h".into(), v[0])]));
    let err = optimize_to_file(&opt, &out, &resume, &|_| {}, &|| false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("header"), "{err}");
}

#[test]
fn an_infeasible_study_ends_with_the_least_violating_point() {
    let s = study(
        "(path: \"a.x\", range: (min: 0.0, max: 5.0)), (path: \"a.y\", range: (min: 0.0, max: 5.0))",
        "Minimize(\"f\")",
        "(\"g\", Le(-1.0))",
        "ParticleSwarm(particles: 10, seed: 4)",
        300,
    );
    let opt = Optimizer::with_function(s, |v| {
        Ok(vec![("f".into(), -v[0]), ("g".into(), v[0] + v[1])])
    });
    let o = run(&opt, 2);
    assert!(!o.feasible);
    let best = o.best().unwrap();
    assert!(!best.feasible);
    // x + y ≥ 0 > −1: the least violation is at (0, 0), (0 − (−1)) / 1 = 1.
    assert!(best.values.iter().all(|&v| v < 0.01), "{:?}", best.values);
    assert!((best.violation - 1.0).abs() < 0.02, "{}", best.violation);
    assert!(o
        .history
        .iter()
        .all(|e| e.violation >= best.violation || e.repeat_of.is_some()));
}

#[test]
fn failed_points_rank_last_and_maximize_works() {
    // max x·(1 − x) on [0, 1], with the right half failing: the best is near 0.5 from the left.
    let s = study(
        "(path: \"a.x\", range: (min: 0.0, max: 1.0))",
        "Maximize(\"p\")",
        "",
        "ParticleSwarm(particles: 6, seed: 8)",
        120,
    );
    let opt = Optimizer::with_function(s, |v| {
        if v[0] > 0.5 {
            Err("no figures here".into())
        } else {
            Ok(vec![("p".into(), v[0] * (1.0 - v[0]))])
        }
    });
    let o = run(&opt, 2);
    let best = o.best().unwrap();
    assert!(
        best.values[0] <= 0.5 && best.values[0] > 0.48,
        "{:?}",
        best.values
    );
    assert!(o.failed() > 0);
    let failed = o.history.iter().find(|e| !e.ran()).unwrap();
    assert_eq!(failed.status, "no figures here");
    assert!(!failed.feasible);
}

/// Every bundled study reads: as a sweep, or as an optimisation whose variables and keys the
/// topology has.
#[test]
fn every_bundled_study_reads_and_prepares() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/studies");
    let mut optimisations = 0;
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    entries.sort();
    for p in entries {
        if evdevs::studies::Study::load(&p).is_ok() {
            continue;
        }
        let s = OptimizeStudy::load(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        Optimizer::prepare(s).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        optimisations += 1;
    }
    assert!(optimisations >= 2);
}

/// Regression (adversarial review): Nelder–Mead panicked inside argmin when the budget or a
/// cancel stopped its first simplex (budgets 1–2, or integer repeats on odd budgets).
#[test]
fn nelder_mead_stops_cleanly_during_its_set_up() {
    for budget in 1..=7 {
        let o = run(&quadratic("NelderMead(step: 0.25)", budget), 1);
        assert_eq!(o.history.len() as u64, budget);
        let s = study(
            "(path: \"a.k\", integer: (min: 40, max: 100), scale: 1000.0, start: 50000.0)",
            "Minimize(\"f\")",
            "",
            "NelderMead(step: 0.25)",
            budget,
        );
        let opt = Optimizer::with_function(s, |v| Ok(vec![("f".into(), (v[0] - 61000.0).abs())]));
        assert_eq!(run(&opt, 1).history.len() as u64, budget);
    }
    // Cancelled at once: no panic, an orderly stop.
    let mut discard = |_: &[Evaluation]| Ok(());
    let (o, cancelled) = quadratic("NelderMead(step: 0.25)", 50)
        .run(1, Vec::new(), &mut discard, &|_| {}, &|| true)
        .unwrap();
    assert!(cancelled);
    assert!(o.history.is_empty());
}

/// Regression (adversarial review): `--resume` took rows of a study whose figures had changed
/// (another cycle, `charge_sustaining`, a link, the topology) as long as the values matched.
#[test]
fn resume_refuses_a_history_whose_figures_changed_or_that_exceeds_the_budget() {
    let dir = tmp("changed");
    let out = dir.join("h.csv");
    let opts = OptimizeOptions {
        jobs: 1,
        resume: false,
    };
    let pso = "ParticleSwarm(particles: 4, seed: 1)";
    optimize_to_file(&quadratic(pso, 12), &out, &opts, &|_| {}, &|| false).unwrap();
    let shifted = Optimizer::with_function(quadratic(pso, 20).study.clone(), |v| {
        Ok(vec![
            (
                "f".into(),
                (v[0] - 3.0).powi(2) + (v[1] - 2.0).powi(2) + 1.0,
            ),
            ("g".into(), v[0] + v[1]),
        ])
    });
    let resume = OptimizeOptions {
        jobs: 1,
        resume: true,
    };
    let err = optimize_to_file(&shifted, &out, &resume, &|_| {}, &|| false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("does not come out the same"), "{err}");
    let err = optimize_to_file(&quadratic(pso, 8), &out, &resume, &|_| {}, &|| false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("more than the budget of 8"), "{err}");
    // The file is untouched by the refusals and still continues.
    let o = optimize_to_file(&quadratic(pso, 16), &out, &resume, &|_| {}, &|| false).unwrap();
    assert_eq!((o.resumed, o.history.len()), (12, 16));
}

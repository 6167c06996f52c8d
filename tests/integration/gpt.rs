//! The GPT example's models (`examples/gpt/models.rs`) against hand-derived results.
//!
//! Conventions (see the models): the generator emits job k at t = k · period (first at t = 0);
//! the transducer's window is [0, W) with W = 10 s, so an arrival or completion at exactly
//! t = 10 s is not counted; the Stop sent at t = 10 s meets the generator's own internal event
//! at 10 s, and since `λ` runs before the confluent transition, job 10 is still emitted (11
//! jobs in all) but not counted. The processor accepts a job that arrives exactly when the
//! previous one completes (δcon = δint, then δext).

#[path = "../../examples/gpt/models.rs"]
mod gpt_models;

use approx::assert_abs_diff_eq;

use gpt_models::{run, GptReport};

/// Observation window [s].
const WINDOW_S: f64 = 10.0;
/// Tolerance on throughput [jobs/s] and turnaround [s]; the kernel's times are exact
/// picoseconds, so only the final float conversion rounds.
const TOL: f64 = 1e-9;

fn check(r: &GptReport, want: &GptReport) {
    assert_eq!(
        (r.generated, r.processed, r.emitted, r.completed, r.dropped),
        (
            want.generated,
            want.processed,
            want.emitted,
            want.completed,
            want.dropped
        ),
        "counts (generated, processed, emitted, completed, dropped) of {r:?}"
    );
    assert_abs_diff_eq!(r.throughput, want.throughput, epsilon = TOL);
    assert_abs_diff_eq!(r.avg_turnaround_s, want.avg_turnaround_s, epsilon = TOL);
    assert_abs_diff_eq!(r.end_s, want.end_s, epsilon = TOL);
}

#[test]
fn fast_processor_serves_every_job() {
    // period 1 s, service 0.6 s: job k (k = 0…9) arrives at k and completes at k + 0.6 < 10,
    // so 10 arrive and 10 complete in [0, 10): throughput 10 / 10 = 1 job/s, turnaround 0.6 s.
    // Job 10 (t = 10) is served after the window and completes at 10.6 s, the end of the run.
    let r = run(1.0, 0.6, WINDOW_S).unwrap();
    check(
        &r,
        &GptReport {
            generated: 10,
            processed: 10,
            throughput: 1.0,
            avg_turnaround_s: 0.6,
            emitted: 11,
            completed: 11,
            dropped: 0,
            end_s: 10.6,
        },
    );
}

#[test]
fn slow_processor_drops_every_other_job() {
    // period 1 s, service 1.5 s: even jobs are accepted (job 2m at 2m, done at 2m + 1.5), odd
    // jobs arrive while busy and are dropped. In [0, 10): 10 arrivals, completions of jobs 0, 2,
    // 4, 6, 8 at 1.5 … 9.5 → 5 processed, throughput 0.5 jobs/s, turnaround 1.5 s. Dropped:
    // jobs 1, 3, 5, 7, 9. Job 10 arrives at 10 with the processor idle (free since 9.5) and
    // completes at 11.5 s.
    let r = run(1.0, 1.5, WINDOW_S).unwrap();
    check(
        &r,
        &GptReport {
            generated: 10,
            processed: 5,
            throughput: 0.5,
            avg_turnaround_s: 1.5,
            emitted: 11,
            completed: 6,
            dropped: 5,
            end_s: 11.5,
        },
    );
}

#[test]
fn service_equal_to_period_accepts_the_job_arriving_at_completion() {
    // period 1 s, service 1 s: at each t = k the processor completes job k − 1 and accepts job
    // k in one confluent transition, so nothing is dropped. Completions at 1 … 9 fall in the
    // window (9 processed); job 9's completion at exactly t = 10 does not. Throughput 0.9
    // jobs/s, turnaround 1 s; job 10 completes at 11 s.
    let r = run(1.0, 1.0, WINDOW_S).unwrap();
    check(
        &r,
        &GptReport {
            generated: 10,
            processed: 9,
            throughput: 0.9,
            avg_turnaround_s: 1.0,
            emitted: 11,
            completed: 11,
            dropped: 0,
            end_s: 11.0,
        },
    );
}

#[test]
fn window_between_generation_instants() {
    // period 0.4 s, service 0.3 s, W = 2.1 s: jobs at 0, 0.4, …, 2.0 (6 jobs) arrive in the
    // window, completions at 0.3, 0.7, …, 1.9 (5 jobs) do, job 5's at 2.3 does not. The Stop at
    // 2.1 s falls between jobs, so job 6 (due at 2.4) is never emitted.
    let r = run(0.4, 0.3, 2.1).unwrap();
    check(
        &r,
        &GptReport {
            generated: 6,
            processed: 5,
            throughput: 5.0 / 2.1,
            avg_turnaround_s: 0.3,
            emitted: 6,
            completed: 6,
            dropped: 0,
            end_s: 2.3,
        },
    );
}

#[test]
fn bad_parameters_are_errors() {
    assert!(run(-1.0, 1.0, 10.0).is_err());
    assert!(run(1.0, f64::NAN, 10.0).is_err());
}

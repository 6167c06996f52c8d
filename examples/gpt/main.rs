//! This example demonstrates the classic generator–processor–transducer (GPT) model of DEVS
//! (Zeigler): a generator emits numbered jobs at a fixed period, a processor with no queue
//! serves one job at a time and drops the jobs that arrive while it is busy, and a transducer
//! counts arrivals and completions over an observation window, then stops the generator.
//!
//! ```text
//!                       Job(id) every `period` [s]
//!  +-----------+ out ────────┬───────────────────────> in +-----------+
//!  | generator |             │                            | processor |  busy `service` [s] per
//!  |  "genr"   |             │                            |  "proc"   |  job; drops jobs that
//!  +-----------+             │                            +-----------+  arrive while busy
//!     ^ stop                 │ arrived                     out │ Job(id) when done
//!     │                      v                                 v solved
//!     │                +--------------------------------------------+
//!     └──── Stop ──────| stop   transducer "transd"                 |
//!       at t = window  |  window [0, `window`) [s]                  |
//!                      |  throughput [jobs/s], mean turnaround [s]  |
//!                      +--------------------------------------------+
//! ```
//!
//! Timing conventions: the first job is emitted at t = 0; an event at exactly t = `window` is
//! outside the window (see `models.rs`). The run ends when the processor finishes the job it
//! holds when the generator stops.
//!
//! Run with `cargo run --example gpt [-- PERIOD_S SERVICE_S WINDOW_S]` (defaults 1, 1.5, 10).
//! With the defaults every other job is dropped: `generated=10 processed=5 throughput=0.5
//! avg_turnaround_s=1.5`.

mod models;

use std::process::ExitCode;

/// Default inter-generation time [s].
const PERIOD_S: f64 = 1.0;
/// Default service time [s].
const SERVICE_S: f64 = 1.5;
/// Default observation window [s].
const WINDOW_S: f64 = 10.0;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let params = match args.as_slice() {
        [] => Ok((PERIOD_S, SERVICE_S, WINDOW_S)),
        [p, s, w] => match (p.parse(), s.parse(), w.parse()) {
            (Ok(p), Ok(s), Ok(w)) => Ok((p, s, w)),
            _ => Err(format!("not numbers: {p} {s} {w}")),
        },
        _ => Err("usage: gpt [PERIOD_S SERVICE_S WINDOW_S]".to_string()),
    };
    let (period, service, window) = match params {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::FAILURE;
        }
    };
    if period <= 0.0 {
        eprintln!("error: the period must be positive (got {period} s)");
        return ExitCode::FAILURE;
    }
    match models::run(period, service, window) {
        Ok(r) => {
            println!(
                "period_s={period} service_s={service} window_s={window} emitted={} dropped={} end_s={}",
                r.emitted, r.dropped, r.end_s
            );
            println!(
                "generated={} processed={} throughput={} avg_turnaround_s={}",
                r.generated, r.processed, r.throughput, r.avg_turnaround_s
            );
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

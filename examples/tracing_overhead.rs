//! This example demonstrates that the kernel's observability costs almost nothing when it is
//! switched off.
//!
//! It runs DEVStone HO 100×100 (485,101 transitions, all at t = 0) repeatedly in one process in
//! four configurations and prints the median simulation time of each and its ratio to the first:
//!
//! ```text
//!   bare            no tracing subscriber, no observer
//!   subscriber_off  a `tracing` subscriber installed at level INFO: the kernel's TRACE events
//!                   are disabled (one `enabled!` check per step)
//!   observer_noop   an Observer whose callbacks do nothing (every message and transition is
//!                   dispatched to it)
//! ```
//!
//! Run: `cargo run --release --example tracing_overhead [-- RUNS]`.

use std::time::Instant;

use evdevs::devs::{Observer, RootInput, Simulation, Time};
use evdevs::devstone::{build, Kind};

struct Noop;
impl Observer<u64> for Noop {}

fn run_once(observer: bool) -> f64 {
    let mut sim = Simulation::new(build(Kind::Ho, 100, 100).expect("valid shape")).expect("builds");
    if observer {
        sim.add_observer(Noop);
    }
    let t0 = Instant::now();
    for p in 0..sim.root_inputs().len() {
        sim.inject(Time::ZERO, RootInput(p as u32), 0)
            .expect("inject");
    }
    sim.run().expect("runs");
    t0.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(15);
    // Interleave configurations so machine noise hits them alike.
    let (mut bare, mut sub, mut obs) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..runs {
        bare.push(run_once(false));
        obs.push(run_once(true));
    }
    let subscriber = tracing_subscriber::fmt()
        .with_max_level(tracing::Level::INFO)
        .with_writer(std::io::sink)
        .finish();
    tracing::subscriber::with_default(subscriber, || {
        for _ in 0..runs {
            sub.push(run_once(false));
        }
    });
    let (b, s, o) = (median(bare), median(sub), median(obs));
    println!("model=ho width=100 depth=100 runs={runs}");
    println!("config=bare median_s={b:.6} ratio=1.000");
    println!("config=subscriber_off median_s={s:.6} ratio={:.3}", s / b);
    println!("config=observer_noop median_s={o:.6} ratio={:.3}", o / b);
}

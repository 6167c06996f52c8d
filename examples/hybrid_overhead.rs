//! This example measures what the hybrid layer costs over a bare integration loop.
//!
//! Each ODE is integrated for `STEPS` RK4 steps of h = 1 ms in three configurations:
//!
//! ```text
//!   bare         Integrator::step in a loop, reading one output every 10th step
//!   hybrid       a Hybrid atomic model (h_max = h, sample period 10·h, one zero-crossing
//!                function that never fires) in a Coupled model in a Simulation, with an
//!                Observer that receives every sample message
//!   kernel_only  the same Simulation and Observer around a trivial atomic model that emits a
//!                message every 10·h and integrates nothing: the DEVS kernel's own share
//! ```
//!
//! Two ODEs: `drivetrain` (5 states: motor speed, shaft twist, vehicle speed, battery RC voltage
//! and state of charge, with aerodynamic drag, tanh rolling resistance and a power limit; the
//! kind of model the hybrid layer exists for) and `oscillator` (2 linear states, about the
//! cheapest possible derivative, so the worst case for the relative overhead). All
//! configurations run `RUNS` times, interleaved in one process. For each ODE the example prints
//! the medians and `overhead_ratio` = median(hybrid) / median(bare) with its split into the kernel
//! share (median(kernel_only) / median(bare)) and the rest (the hybrid wrapper: look-ahead set-up,
//! zero-crossing checks, λ/δ). The headline `overhead_ratio=` line is the drivetrain's. It exits
//! with status 1 if the bare and hybrid final states or sample counts disagree (timings are
//! reported, not checked).
//!
//! Run with `cargo run --release --example hybrid_overhead [-- RUNS]`.

use std::f64::consts::PI;
use std::hint::black_box;
use std::marker::PhantomData;
use std::process::ExitCode;
use std::time::Instant;

use evdevs::devs::{
    Atomic, Bag, Coupled, Duration, ModelError, Observer, OutPort, Outbox, PortDecl, Receiver,
    Sender, Simulation, Time,
};
use evdevs::ode::{
    ContinuousSystem, CrossingDirection, Hybrid, HybridConfig, Integrator, Method, OutputReason,
};
use nalgebra::{SVector, Vector1};

/// Integration steps per run, step size [s] and steps per sample.
const STEPS: u64 = 1_000_000;
const H_S: f64 = 1e-3;
const STEPS_PER_SAMPLE: u64 = 10;
/// Agreement required between the bare and hybrid final states (relative).
const STATE_AGREEMENT: f64 = 1e-9;

/// An ODE for the benchmark: `ẋ = f(x)`, a sampled output, and a zero-crossing function that
/// never reaches zero along the run.
trait Bench<const N: usize>: 'static {
    const NAME: &'static str;
    fn x0() -> SVector<f64, N>;
    fn f(x: &SVector<f64, N>, dx: &mut SVector<f64, N>);
    fn g(x: &SVector<f64, N>) -> f64;
    fn output(x: &SVector<f64, N>) -> f64;
}

/// Lightly damped oscillator, x = [position m, velocity m/s], ω = 2π rad/s, ζ = 0.001;
/// g = position − 10 m.
struct Oscillator;
impl Bench<2> for Oscillator {
    const NAME: &'static str = "oscillator";
    fn x0() -> SVector<f64, 2> {
        SVector::from([1.0, 0.0])
    }
    #[inline]
    fn f(x: &SVector<f64, 2>, dx: &mut SVector<f64, 2>) {
        const OMEGA: f64 = 2.0 * PI;
        const ZETA: f64 = 0.001;
        dx[0] = x[1];
        dx[1] = -OMEGA * OMEGA * x[0] - 2.0 * ZETA * OMEGA * x[1];
    }
    #[inline]
    fn g(x: &SVector<f64, 2>) -> f64 {
        x[0] - 10.0
    }
    fn output(x: &SVector<f64, 2>) -> f64 {
        x[0]
    }
}

/// Electric drivetrain under a constant 200 N·m torque request: x = [motor speed rad/s, shaft
/// twist rad, vehicle speed m/s, RC-branch voltage V, state of charge]; g = soc − 0.05.
struct Drivetrain;
impl Bench<5> for Drivetrain {
    const NAME: &'static str = "drivetrain";
    fn x0() -> SVector<f64, 5> {
        SVector::from([0.0, 0.0, 0.0, 0.0, 0.9])
    }
    #[inline]
    fn f(x: &SVector<f64, 5>, dx: &mut SVector<f64, 5>) {
        const T_REQ: f64 = 200.0; // N·m
        const P_MAX: f64 = 80e3; // W
        const J_M: f64 = 0.05; // kg·m²
        const GEAR: f64 = 9.0;
        const K_SHAFT: f64 = 5000.0; // N·m/rad
        const C_SHAFT: f64 = 20.0; // N·m·s/rad
        const R_W: f64 = 0.3; // m
        const MASS: f64 = 1600.0; // kg
        const RHO_CDA: f64 = 1.2 * 0.6; // kg/m³ · m²
        const C_RR: f64 = 0.01;
        const ETA: f64 = 0.92;
        const R1: f64 = 0.02; // Ω
        const C1: f64 = 2000.0; // F
        const Q_AS: f64 = 150.0 * 3600.0; // A·s
        let (w_m, twist, v, u1, soc) = (x[0], x[1], x[2], x[3], x[4]);
        let torque = T_REQ.min(P_MAX / w_m.max(1.0));
        let twist_rate = w_m / GEAR - v / R_W;
        let t_shaft = K_SHAFT * twist + C_SHAFT * twist_rate;
        let drag = 0.5 * RHO_CDA * v * v.abs() + MASS * 9.81 * C_RR * (v / 0.1).tanh();
        let current = torque * w_m / (ETA * (350.0 + 50.0 * soc));
        dx[0] = (torque - t_shaft / GEAR) / J_M;
        dx[1] = twist_rate;
        dx[2] = (t_shaft / R_W - drag) / MASS;
        dx[3] = current / C1 - u1 / (R1 * C1);
        dx[4] = -current / Q_AS;
    }
    #[inline]
    fn g(x: &SVector<f64, 5>) -> f64 {
        x[4] - 0.05
    }
    fn output(x: &SVector<f64, 5>) -> f64 {
        x[2]
    }
}

/// A [`Bench`] as a hybrid system emitting its output at every sample.
struct AsHybrid<B>(PhantomData<B>);

static OUT: [PortDecl; 1] = [PortDecl::any("y")];

impl<B: Bench<N>, const N: usize> ContinuousSystem<N, 1> for AsHybrid<B> {
    type Msg = f64;
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    #[inline]
    fn derivative(&self, _t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>) {
        B::f(x, dx);
    }
    #[inline]
    fn zero_crossings(&self, _t: f64, x: &SVector<f64, N>, g: &mut Vector1<f64>) {
        g[0] = B::g(x);
    }
    fn directions(&self) -> [CrossingDirection; 1] {
        [CrossingDirection::Falling]
    }
    fn output(&self, _t: f64, x: &SVector<f64, N>, _r: OutputReason<1>, out: &mut Outbox<'_, f64>) {
        out.send(OutPort(0), B::output(x));
    }
}

/// Emits a constant every 10·h and does nothing else.
struct Ticker;
impl Atomic for Ticker {
    type Msg = f64;
    fn input_ports(&self) -> &[PortDecl] {
        &[]
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUT
    }
    fn ta(&self) -> Duration {
        Duration::from_millis(STEPS_PER_SAMPLE)
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, f64>) -> Result<(), ModelError> {
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, f64>) {
        out.send(OutPort(0), 1.0);
    }
}

/// Receives every sample message: counts them and sums the values.
#[derive(Default)]
struct Sampler {
    samples: u64,
    sum: f64,
}

impl Observer<f64> for Sampler {
    fn on_message(&mut self, _t: Time, _from: Sender, _to: Receiver, msg: &f64) {
        self.samples += 1;
        self.sum += *msg;
    }
}

/// Returns (seconds, final state, samples). The step size is read at run time (`black_box`),
/// as the hybrid model reads it from its configuration.
#[inline(never)]
fn bare<B: Bench<N>, const N: usize>() -> (f64, SVector<f64, N>, u64) {
    let start = Instant::now();
    let h = black_box(H_S);
    let f = |_t: f64, x: &SVector<f64, N>, dx: &mut SVector<f64, N>| B::f(x, dx);
    let mut integ = Integrator::new(Method::Rk4);
    let mut x = B::x0();
    let (mut samples, mut sum) = (1u64, B::output(&x));
    for i in 0..STEPS {
        integ.step(&f, i as f64 * h, &mut x, h);
        if (i + 1) % STEPS_PER_SAMPLE == 0 {
            samples += 1;
            sum += B::output(&x);
        }
    }
    black_box(sum);
    (start.elapsed().as_secs_f64(), x, samples)
}

/// The same in a Simulation; with `integrate == false` the model is a [`Ticker`].
#[inline(never)]
fn simulated<B: Bench<N>, const N: usize>(integrate: bool) -> (f64, SVector<f64, N>, u64) {
    let start = Instant::now();
    let config = HybridConfig {
        h_max_s: H_S,
        sample_period_s: Some(STEPS_PER_SAMPLE as f64 * H_S),
        ..HybridConfig::default()
    };
    let mut top = Coupled::new("top");
    top.add_output("y");
    if integrate {
        let model = Hybrid::new(AsHybrid::<B>(PhantomData), B::x0(), config).expect("valid");
        top.add_atomic("m", model);
    } else {
        top.add_atomic("m", Ticker);
    }
    top.connect("m.y", "y");
    let mut sim = Simulation::new(top).expect("valid model");
    let obs = sim.add_observer(Sampler::default());
    let t_end = Time::from_secs(STEPS as f64 * H_S).expect("in range");
    sim.run_until(t_end).expect("runs");
    let elapsed = start.elapsed().as_secs_f64();
    let sampler: &Sampler = sim.observer(obs).expect("registered");
    black_box(sampler.sum);
    let id = sim.find_model("top.m").expect("exists");
    let x = match sim.model::<Hybrid<AsHybrid<B>, N, 1>>(id) {
        Some(m) => {
            assert_eq!(m.last_time(), t_end);
            *m.state()
        }
        None => SVector::zeros(),
    };
    (elapsed, x, sampler.samples)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Runs the three configurations `runs` times; prints a line and returns (ratio, agreement).
fn compare<B: Bench<N>, const N: usize>(runs: usize) -> (f64, bool) {
    let (mut tb, mut th, mut tk) = (Vec::new(), Vec::new(), Vec::new());
    let mut ok = true;
    for _ in 0..runs {
        let (t, xb, sb) = bare::<B, N>();
        tb.push(t);
        let (t, xh, sh) = simulated::<B, N>(true);
        th.push(t);
        tk.push(simulated::<B, N>(false).0);
        let scale = xb.amax().max(1.0);
        ok &= (xb - xh).amax() <= STATE_AGREEMENT * scale && sb == sh;
    }
    let (mb, mh, mk) = (median(tb), median(th), median(tk));
    let ratio = mh / mb;
    println!(
        "ode={} states={N} bare_median_s={mb:.6} hybrid_median_s={mh:.6} kernel_only_median_s={mk:.6} \
         ratio={ratio:.3} (kernel {:.3} + wrapper {:.3}) ns_per_step bare={:.1} hybrid={:.1}",
        B::NAME,
        mk / mb,
        (mh - mb - mk) / mb,
        mb / STEPS as f64 * 1e9,
        mh / STEPS as f64 * 1e9,
    );
    (ratio, ok)
}

fn main() -> ExitCode {
    let runs: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(7);
    println!("steps={STEPS} h_s={H_S} sample_every={STEPS_PER_SAMPLE} runs={runs}");
    let (drivetrain, ok_d) = compare::<Drivetrain, 5>(runs);
    let (oscillator, ok_o) = compare::<Oscillator, 2>(runs);
    println!("overhead_ratio_oscillator={oscillator:.3}");
    println!("overhead_ratio={drivetrain:.3}");
    if ok_d && ok_o {
        ExitCode::SUCCESS
    } else {
        eprintln!("FAILED: bare and hybrid runs disagree");
        ExitCode::FAILURE
    }
}

//! The generator, processor and transducer atomic models of the GPT example, shared by
//! `examples/gpt/main.rs` and the integration tests (`tests/integration/gpt.rs` includes this
//! file with `#[path]`, so it must not depend on anything of the example binary).

// Each includer uses a different subset of the items.
#![allow(dead_code)]

use evdevs::devs::{
    Atomic, Bag, BuildError, Coupled, Duration, InPort, ModelError, OutPort, Outbox, PortDecl,
    Simulation, SimulationError, Time, TimeError,
};

/// Messages of the GPT model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum GptMsg {
    /// A job, by id (0, 1, 2, … in generation order).
    Job(u32),
    /// Stop generating.
    Stop,
}

// ---- generator ----------------------------------------------------------------------------

/// Emits `Job(0)` at t = 0, then one job every `period`, until a `Stop` arrives.
///
/// A `Stop` that arrives exactly when a job is due does not suppress that job: `λ` runs
/// before the confluent transition, which then applies `δint` and `δext(0, [Stop])`.
#[derive(Debug)]
pub struct Generator {
    period: Duration,
    sigma: Duration,
    next_id: u32,
    stopped: bool,
}

static GEN_IN: [PortDecl; 1] = [PortDecl::new("stop", "stop")];
static GEN_OUT: [PortDecl; 1] = [PortDecl::new("out", "job")];
const GEN_STOP: InPort = InPort(0);
const GEN_JOB: OutPort = OutPort(0);

impl Generator {
    /// A generator with inter-generation time `period` [s].
    pub fn new(period: Duration) -> Self {
        Generator {
            period,
            sigma: Duration::ZERO,
            next_id: 0,
            stopped: false,
        }
    }
    /// Jobs emitted so far.
    pub fn emitted(&self) -> u32 {
        self.next_id
    }
    /// True once a `Stop` has arrived.
    pub fn stopped(&self) -> bool {
        self.stopped
    }
}

impl Atomic for Generator {
    type Msg = GptMsg;
    fn input_ports(&self) -> &[PortDecl] {
        &GEN_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &GEN_OUT
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.next_id += 1;
        self.sigma = self.period;
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, GptMsg>) -> Result<(), ModelError> {
        if bag.on(GEN_STOP).any(|m| *m == GptMsg::Stop) {
            self.stopped = true;
            self.sigma = Duration::INFINITY;
        } else if !self.sigma.is_infinite() {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, GptMsg>) {
        out.send(GEN_JOB, GptMsg::Job(self.next_id));
    }
}

// ---- processor ----------------------------------------------------------------------------

/// A single server without a queue: an idle processor takes the first job of a bag and is busy
/// for `service`; every other job that arrives while it is busy is dropped.
///
/// A job that arrives exactly when the current one completes is accepted (confluent
/// transition: `δint` frees the server, then `δext(0)` takes the new job).
#[derive(Debug)]
pub struct Processor {
    service: Duration,
    sigma: Duration,
    job: Option<u32>,
    completed: u32,
    dropped: u32,
}

static PROC_IN: [PortDecl; 1] = [PortDecl::new("in", "job")];
static PROC_OUT: [PortDecl; 1] = [PortDecl::new("out", "job")];
const PROC_JOB_IN: InPort = InPort(0);
const PROC_JOB_OUT: OutPort = OutPort(0);

impl Processor {
    /// An idle processor with service time `service` [s].
    pub fn new(service: Duration) -> Self {
        Processor {
            service,
            sigma: Duration::INFINITY,
            job: None,
            completed: 0,
            dropped: 0,
        }
    }
    /// Jobs completed so far (inside or after the observation window).
    pub fn completed(&self) -> u32 {
        self.completed
    }
    /// Jobs dropped because they arrived while the processor was busy.
    pub fn dropped(&self) -> u32 {
        self.dropped
    }
}

impl Atomic for Processor {
    type Msg = GptMsg;
    fn input_ports(&self) -> &[PortDecl] {
        &PROC_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &PROC_OUT
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.job = None;
        self.completed += 1;
        self.sigma = Duration::INFINITY;
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, GptMsg>) -> Result<(), ModelError> {
        // Busy with an earlier job: its completion time does not move.
        if self.job.is_some() {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        for m in bag.on(PROC_JOB_IN) {
            let GptMsg::Job(id) = m else { continue };
            if self.job.is_none() {
                self.job = Some(*id);
                self.sigma = self.service;
            } else {
                self.dropped += 1;
            }
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, GptMsg>) {
        if let Some(id) = self.job {
            out.send(PROC_JOB_OUT, GptMsg::Job(id));
        }
    }
}

// ---- transducer ---------------------------------------------------------------------------

/// Observes job arrivals (from the generator) and completions (from the processor) during
/// the half-open window [0, `window`), then sends `Stop` at t = `window` and ignores
/// everything after.
///
/// Boundary convention: an arrival or completion at exactly t = `window` is *not* counted
/// (the window closes in the `δint` half of the confluent transition, before `δext(0)` sees
/// the bag).
#[derive(Debug)]
pub struct Transducer {
    window: Duration,
    sigma: Duration,
    clock: Time,
    closed: bool,
    /// Arrival time of each job, by id.
    arrivals: Vec<Option<Time>>,
    generated: u32,
    processed: u32,
    total_turnaround: Duration,
}

static TRANSD_IN: [PortDecl; 2] = [
    PortDecl::new("arrived", "job"),
    PortDecl::new("solved", "job"),
];
static TRANSD_OUT: [PortDecl; 1] = [PortDecl::new("stop", "stop")];
const TRANSD_ARRIVED: InPort = InPort(0);
const TRANSD_SOLVED: InPort = InPort(1);
const TRANSD_STOP: OutPort = OutPort(0);

impl Transducer {
    /// A transducer observing [0, `window`).
    pub fn new(window: Duration) -> Self {
        Transducer {
            window,
            sigma: window,
            clock: Time::ZERO,
            closed: false,
            arrivals: Vec::new(),
            generated: 0,
            processed: 0,
            total_turnaround: Duration::ZERO,
        }
    }
}

impl Atomic for Transducer {
    type Msg = GptMsg;
    fn input_ports(&self) -> &[PortDecl] {
        &TRANSD_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &TRANSD_OUT
    }
    fn ta(&self) -> Duration {
        self.sigma
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.clock = self.clock + self.sigma;
        self.closed = true;
        self.sigma = Duration::INFINITY;
        Ok(())
    }
    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, GptMsg>) -> Result<(), ModelError> {
        self.clock = self.clock + e;
        if !self.sigma.is_infinite() {
            self.sigma = Duration::from_ticks(self.sigma.ticks() - e.ticks());
        }
        if self.closed {
            return Ok(());
        }
        // Bag order puts the generator (lower index) before the processor, so a job that
        // arrives and completes at one instant is seen arriving first.
        for (port, m) in bag.iter() {
            let GptMsg::Job(id) = *m else { continue };
            let i = id as usize;
            if port == TRANSD_ARRIVED {
                if self.arrivals.len() <= i {
                    self.arrivals.resize(i + 1, None);
                }
                self.arrivals[i] = Some(self.clock);
                self.generated += 1;
            } else if port == TRANSD_SOLVED {
                if let Some(Some(t0)) = self.arrivals.get(i) {
                    self.total_turnaround = self.total_turnaround + (self.clock - *t0);
                    self.processed += 1;
                }
            }
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, GptMsg>) {
        out.send(TRANSD_STOP, GptMsg::Stop);
    }
}

// ---- the coupled model and a run ----------------------------------------------------------

/// What the transducer measured, plus the generator's and processor's own counters.
#[derive(Clone, Debug, PartialEq)]
pub struct GptReport {
    /// Jobs that arrived in the window [0, window).
    pub generated: u32,
    /// Jobs completed in the window [0, window) (and generated in it).
    pub processed: u32,
    /// `processed / window` [jobs/s].
    pub throughput: f64,
    /// Mean completion time − arrival time of the processed jobs [s] (0 if none).
    pub avg_turnaround_s: f64,
    /// Jobs the generator emitted in all (including one at t = window, if due then).
    pub emitted: u32,
    /// Jobs the processor completed in all (including after the window).
    pub completed: u32,
    /// Jobs the processor dropped in all.
    pub dropped: u32,
    /// Time of the last event of the run [s].
    pub end_s: f64,
}

/// Why a GPT run failed.
#[derive(Debug)]
pub enum GptError {
    /// A parameter is not a valid time span.
    Time(TimeError),
    /// The model did not build.
    Build(Box<BuildError>),
    /// The run failed.
    Run(Box<SimulationError>),
}

impl std::fmt::Display for GptError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GptError::Time(e) => write!(f, "bad parameter: {e}"),
            GptError::Build(e) => write!(f, "model: {e}"),
            GptError::Run(e) => write!(f, "run: {e}"),
        }
    }
}

impl std::error::Error for GptError {}

/// The GPT coupled model: generator `genr`, processor `proc`, transducer `transd`.
pub fn build(period: Duration, service: Duration, window: Duration) -> Coupled<GptMsg> {
    let mut top = Coupled::new("gpt");
    top.add_atomic("genr", Generator::new(period));
    top.add_atomic("proc", Processor::new(service));
    top.add_atomic("transd", Transducer::new(window));
    top.connect("genr.out", "proc.in")
        .connect("genr.out", "transd.arrived")
        .connect("proc.out", "transd.solved")
        .connect("transd.stop", "genr.stop");
    top
}

/// Build and run the GPT model to completion (the generator stops at t = `window_s`; the run
/// ends when the last job in service completes).
pub fn run(period_s: f64, service_s: f64, window_s: f64) -> Result<GptReport, GptError> {
    let span = |s: f64| Duration::from_secs(s).map_err(GptError::Time);
    let window = span(window_s)?;
    let mut sim = Simulation::new(build(span(period_s)?, span(service_s)?, window))
        .map_err(|e| GptError::Build(Box::new(e)))?;
    sim.run().map_err(|e| GptError::Run(Box::new(e)))?;
    let find = |path: &str| sim.find_model(path).expect("model exists");
    let genr = sim.model::<Generator>(find("gpt.genr")).expect("generator");
    let proc = sim.model::<Processor>(find("gpt.proc")).expect("processor");
    let transd = sim
        .model::<Transducer>(find("gpt.transd"))
        .expect("transducer");
    let avg_turnaround_s = if transd.processed == 0 {
        0.0
    } else {
        transd.total_turnaround.as_secs() / f64::from(transd.processed)
    };
    Ok(GptReport {
        generated: transd.generated,
        processed: transd.processed,
        throughput: f64::from(transd.processed) / window.as_secs(),
        avg_turnaround_s,
        emitted: genr.emitted(),
        completed: proc.completed(),
        dropped: proc.dropped(),
        end_s: sim.time().as_secs(),
    })
}

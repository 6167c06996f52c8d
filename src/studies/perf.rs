//! Vehicle performance tests (`evdevs perf`): acceleration at full pedal, top speed,
//! gradeability, launch grade — from the model's own components, on a level road at the
//! battery's initial SOC (docs/STUDIES.md, "Performance").
//!
//! Every test is a run of the topology itself, changed only where the test says:
//!
//! * **Full pedal**: the Driver's `pedal` override at 1 from t = 0 with `max_drive_power_w` =
//!   [`WOT_DEMAND_W`], so the demand exceeds what any powertrain gives and the Controller,
//!   the machines' and the battery's limits, the traction limit and the Wheels decide the
//!   acceleration exactly as on a drive cycle (a hybrid gets what its strategy gives at full
//!   demand). The Driver's style and acceleration caps do not apply to the override.
//! * **Acceleration** ([`acceleration`]): full pedal from rest on the level, sampled every
//!   [`ACCEL_SAMPLE_S`], until every speed milestone and the quarter mile are passed (or the
//!   speed stalls, or [`ACCEL_MAX_S`]). Each time is located by linear interpolation between
//!   samples; the peak acceleration is the largest mean over one sample interval.
//! * **Held speed** (`held`): the Driver follows a constant target `v` on a constant grade
//!   for [`PerfOptions::hold_s`], the Wheels starting at `v`; the speed is held when, at the
//!   end, the vehicle is within [`HOLD_TOL_MPS`] of `v` and not slowing (mean deceleration
//!   over the last sample interval below [`HOLD_RATE_TOL_MPS2`]). A vehicle short of force
//!   sinks towards its balance speed with a time constant `m_eff/(dF/dv)` (tens of seconds), so
//!   a target within a few mm/s above the balance may still pass a short hold. The top speed is the
//!   highest speed held on the level, the gradeability at a speed the steepest grade on which
//!   it is held, both by bisection (to [`SPEED_TOL_MPS`] and [`GRADE_TOL`]).
//! * **Launch** (`launches`): full pedal from rest on a grade for [`LAUNCH_S`]; the vehicle
//!   starts when it is moving at the end (faster than [`LAUNCH_MIN_SPEED_MPS`]).
//!
//! The grade reaches the Wheels and the Driver through every Road block, whose profile is
//! set to `FromCycle` (the test's cycle carries the grade). A figure the vehicle never
//! reaches is `None`, with the reason in [`Figure::reason`].

use std::path::{Path, PathBuf};

use serde_json::{Map, Value};

use super::{test_error, StudyError};
use crate::cycle::DriveCycle;
use crate::powertrain::{BlockType, Driver, GradeProfile, Msg, Road, Wheels};
use crate::report::{ReportError, Rescale, SeriesSink};
use crate::run::{run_with_sink, RunError, RunOptions};
use crate::topology::events::{EventScript, EventTrigger, ScriptedEvent};
use crate::topology::{self, LoadOptions, TopologyFile};

/// One mile \[m\].
pub const METRES_PER_MILE: f64 = 1609.344;
/// One mile per hour \[m/s\].
pub const MPH: f64 = METRES_PER_MILE / 3600.0;
/// One kilometre per hour \[m/s\].
pub const KMH: f64 = 1.0 / 3.6;
/// A quarter mile \[m\].
pub const QUARTER_MILE_M: f64 = 402.336;
/// The wheel-power demand of the full pedal \[W\]: above what any road vehicle delivers.
pub const WOT_DEMAND_W: f64 = 1e9;
/// Sample period of the acceleration run \[s\].
pub const ACCEL_SAMPLE_S: f64 = 0.02;
/// Longest acceleration run \[s\] (FASTSim's acceleration cycle is 300 s).
pub const ACCEL_MAX_S: f64 = 300.0;
/// The acceleration run has stalled (top speed reached) when the speed grew by less than
/// [`STALL_DV_MPS`] over this window \[s\].
pub const STALL_WINDOW_S: f64 = 10.0;
/// See [`STALL_WINDOW_S`] \[m/s\].
pub const STALL_DV_MPS: f64 = 0.01;
/// A speed is held when, at the end of the hold, the vehicle is within this of it \[m/s\]
/// (a vehicle with the force to spare holds it to about 1e-6 m/s; one short of force sinks
/// towards its balance speed) …
pub const HOLD_TOL_MPS: f64 = 1e-3;
/// … and not slowing: its mean deceleration over the last sample interval (at most
/// [`HOLD_RATE_WINDOW_S`]) is below this \[m/s²\] (a force deficit of 1e-5·m_eff, a fraction
/// of a newton).
pub const HOLD_RATE_TOL_MPS2: f64 = 1e-5;
/// See [`HOLD_RATE_TOL_MPS2`] \[s\]; the shortest hold.
pub const HOLD_RATE_WINDOW_S: f64 = 10.0;
/// Default duration of a held-speed test \[s\].
pub const HOLD_S: f64 = 60.0;
/// Resolution of the gradeability and launch-grade bisections [-] (0.01 % grade).
pub const GRADE_TOL: f64 = 1e-4;
/// Steepest grade searched [-] (100 %, 45°; a drive cycle's grade is at most 1).
pub const MAX_GRADE: f64 = 1.0;
/// Resolution of the top-speed bisection \[m/s\].
pub const SPEED_TOL_MPS: f64 = 0.005;
/// Highest speed searched \[m/s\] (540 km/h, the Wheels' largest initial speed).
pub const MAX_SPEED_MPS: f64 = 150.0;
/// Duration of a launch test \[s\].
pub const LAUNCH_S: f64 = 5.0;
/// A launch succeeded when the speed at its end exceeds this \[m/s\].
pub const LAUNCH_MIN_SPEED_MPS: f64 = 0.01;

/// The figures of [`Perf`], in output order (DESIGN §7).
pub const PERF_KEYS: [&str; 13] = [
    "t_0_30_mph_s",
    "t_0_60_mph_s",
    "t_0_100_kmh_s",
    "t_40_60_mph_s",
    "t_80_120_kmh_s",
    "t_0_85_mph_s",
    "distance_in_5_s_m",
    "quarter_mile_s",
    "peak_acceleration_mps2",
    "top_speed_kmh",
    "gradeability_pct_at_55_mph",
    "gradeability_pct_at_65_mph",
    "max_launch_grade_pct",
];

/// How the tests run.
#[derive(Clone, Debug, PartialEq)]
pub struct PerfOptions {
    /// Duration of each held-speed test \[s\], in [`HOLD_RATE_WINDOW_S`, `ACCEL_MAX_S`]
    /// (default [`HOLD_S`]).
    pub hold_s: f64,
}

impl Default for PerfOptions {
    fn default() -> Self {
        PerfOptions { hold_s: HOLD_S }
    }
}

/// One figure: its key, its value (`None`: not reached) and why it is not reached.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The key ([`PERF_KEYS`]).
    pub key: &'static str,
    /// The value, in the unit its key names.
    pub value: Option<f64>,
    /// Why there is no value (or a note on it, as "at least: the search limit").
    pub reason: Option<String>,
}

/// The speed trace of the acceleration run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AccelTrace {
    /// Time \[s\].
    pub time_s: Vec<f64>,
    /// Speed \[m/s\].
    pub speed_mps: Vec<f64>,
    /// Distance \[m\].
    pub position_m: Vec<f64>,
}

/// The results of `evdevs perf`.
#[derive(Clone, Debug, PartialEq)]
pub struct Perf {
    /// The topology's name.
    pub topology: String,
    /// Every figure, in [`PERF_KEYS`] order.
    pub figures: Vec<Figure>,
    /// The acceleration run.
    pub trace: AccelTrace,
    /// Simulated runs the tests took.
    pub runs: usize,
}

impl Perf {
    /// The value of figure `key`, `None` if not reached or unknown.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.figures
            .iter()
            .find(|f| f.key == key)
            .and_then(|f| f.value)
    }

    /// The JSON object of `evdevs perf --json`: `topology`, every key of [`PERF_KEYS`]
    /// (`null` where not reached) and `reasons` (key → why).
    pub fn to_json(&self) -> Value {
        let mut m = Map::new();
        m.insert("topology".into(), Value::from(self.topology.clone()));
        for f in &self.figures {
            m.insert(f.key.into(), f.value.map_or(Value::Null, Value::from));
        }
        let reasons: Map<String, Value> = self
            .figures
            .iter()
            .filter_map(|f| Some((f.key.to_string(), Value::from(f.reason.clone()?))))
            .collect();
        m.insert("reasons".into(), Value::Object(reasons));
        Value::Object(m)
    }
}

/// The test bench: the topology prepared once (Roads from the cycle), and the names of its
/// Driver and Wheels.
struct Bench<'a> {
    file: TopologyFile,
    path: &'a Path,
    driver: String,
    wheels: String,
    /// Whether a Road carries the grade (else scripted events to the Wheels and the Driver).
    road: bool,
    opts: &'a PerfOptions,
    runs: usize,
}

/// The one top-level component whose parameters are of block type `B`.
fn only<B: BlockType>(file: &TopologyFile, path: &Path) -> Result<String, StudyError> {
    let found: Vec<&String> = file
        .components
        .iter()
        .filter(|(_, c)| c.params::<B>().is_some())
        .map(|(n, _)| n)
        .collect();
    match found.as_slice() {
        [one] => Ok((*one).clone()),
        _ => Err(StudyError::Invalid {
            path: path.to_path_buf(),
            line_col: None,
            message: format!(
                "the performance tests need exactly one {} at the top level of the topology; it has {}",
                B::NAME,
                if found.is_empty() {
                    "none".to_string()
                } else {
                    found.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                }
            ),
        }),
    }
}

impl<'a> Bench<'a> {
    fn new(file: &TopologyFile, path: &'a Path, opts: &'a PerfOptions) -> Result<Self, StudyError> {
        let h = opts.hold_s;
        if !(h.is_finite() && (HOLD_RATE_WINDOW_S..=ACCEL_MAX_S).contains(&h)) {
            return Err(StudyError::Invalid {
                path: path.to_path_buf(),
                line_col: None,
                message: format!(
                    "hold time {h} s: must be between {HOLD_RATE_WINDOW_S} and {ACCEL_MAX_S} s"
                ),
            });
        }
        // The topology as written must build (its own errors first, in their own words).
        let still = DriveCycle::from_points("perf", &[(0.0, 0.0), (1.0, 0.0)])
            .map_err(|e| test_error(path, e))?;
        let check = LoadOptions {
            cycle: Some(still),
            ..LoadOptions::default()
        };
        topology::build(file.clone(), path, &check)?;
        let driver = only::<Driver>(file, path)?;
        let wheels = only::<Wheels>(file, path)?;
        let mut file = file.clone();
        let mut road = false;
        for (_, c) in file.components.iter_mut() {
            if let Some(r) = c.params_mut::<Road>() {
                r.profile = GradeProfile::FromCycle;
                road = true;
            }
        }
        Ok(Bench {
            file,
            path,
            driver,
            wheels,
            road,
            opts,
            runs: 0,
        })
    }

    /// A copy of the file with the Wheels starting at `v0` and, with `wot`, the Driver's
    /// full pedal worth [`WOT_DEMAND_W`].
    fn variant(&self, v0: f64, wot: bool) -> TopologyFile {
        let mut file = self.file.clone();
        for (name, c) in file.components.iter_mut() {
            if *name == self.wheels {
                if let Some(w) = c.params_mut::<Wheels>() {
                    w.initial_speed_mps = v0;
                }
            }
            if wot && *name == self.driver {
                if let Some(d) = c.params_mut::<Driver>() {
                    d.max_drive_power_w = WOT_DEMAND_W;
                }
            }
        }
        file
    }

    /// The load options of a test: a constant target `v` on a constant `grade` for `secs`,
    /// and the full pedal from t = 0 with `wot`.
    fn load(&self, v: f64, grade: f64, secs: f64, wot: bool) -> Result<LoadOptions, StudyError> {
        let csv = format!("time_s,speed_mps,grade\n0,{v},{grade}\n{secs},{v},{grade}\n");
        let cycle = DriveCycle::from_csv_str("perf", &csv).map_err(|e| test_error(self.path, e))?;
        let at_start = |target: String, value: f64| ScriptedEvent {
            at: EventTrigger::Time(0.0),
            target,
            value: Msg::Value(value),
        };
        let mut events = Vec::new();
        if wot {
            events.push(at_start(format!("{}.pedal", self.driver), 1.0));
        }
        if !self.road && grade != 0.0 {
            // No Road: the grade goes straight to the Wheels and the Driver.
            events.push(at_start(format!("{}.grade", self.wheels), grade));
            events.push(at_start(format!("{}.grade", self.driver), grade));
        }
        let events = (!events.is_empty()).then(|| EventScript {
            events,
            path: PathBuf::from("<performance test>"),
            positions: Vec::new(),
        });
        Ok(LoadOptions {
            cycle: Some(cycle),
            events,
            ..LoadOptions::default()
        })
    }

    /// Runs `file` with `load` for `secs` into `sink`; a sink that stops the run (`Interrupted`
    /// with `done` set) ends it normally.
    fn run(
        &mut self,
        file: TopologyFile,
        load: &LoadOptions,
        secs: f64,
        sample_s: f64,
        sink: &mut dyn SeriesSink,
    ) -> Result<Vec<String>, StudyError> {
        self.runs += 1;
        let mut model = topology::build(file, self.path, load)?;
        let opts = RunOptions {
            until_s: Some(secs),
            sample_s,
            allow_unbalanced: false,
        };
        match run_with_sink(&mut model, &opts, sink, |_| {}) {
            Ok(t) => Ok(t
                .summary
                .warnings
                .iter()
                .filter(|w| w.code != crate::run::TRACE_MISSED)
                .map(|w| w.message.clone())
                .collect()),
            Err(RunError::Interrupted) => Ok(Vec::new()),
            Err(e) => Err(test_error(self.path, e)),
        }
    }

    /// Whether speed `v` \[m/s\] is held on `grade` [-] for the hold time.
    fn held(&mut self, v: f64, grade: f64) -> Result<bool, StudyError> {
        let secs = self.opts.hold_s;
        let load = self.load(v, grade, secs, false)?;
        let file = self.variant(v, false);
        let mut sink = Track::new(false);
        self.run(file, &load, secs, HOLD_RATE_WINDOW_S, &mut sink)?;
        let tr = &sink.trace;
        let ([.., v0, v1], [.., t0, t1]) = (tr.speed_mps.as_slice(), tr.time_s.as_slice()) else {
            return Ok(false);
        };
        let rate = (v1 - v0) / (t1 - t0);
        Ok((v1 - v).abs() <= HOLD_TOL_MPS && rate >= -HOLD_RATE_TOL_MPS2)
    }

    /// Whether the vehicle starts from rest on `grade` [-] at full pedal.
    fn launches(&mut self, grade: f64) -> Result<bool, StudyError> {
        let load = self.load(0.0, grade, LAUNCH_S, true)?;
        let file = self.variant(0.0, true);
        let mut sink = Track::new(false);
        self.run(file, &load, LAUNCH_S, LAUNCH_S, &mut sink)?;
        Ok(sink
            .trace
            .speed_mps
            .last()
            .is_some_and(|&v| v > LAUNCH_MIN_SPEED_MPS))
    }

    /// The full-pedal acceleration from rest on the level, and the run's warnings (battery
    /// depleted, fuel exhausted…) when it went to its end.
    fn accel(&mut self) -> Result<(AccelTrace, Vec<String>), StudyError> {
        let load = self.load(0.0, 0.0, ACCEL_MAX_S, true)?;
        let file = self.variant(0.0, true);
        let mut sink = Track::new(true);
        let warnings = self.run(file, &load, ACCEL_MAX_S, ACCEL_SAMPLE_S, &mut sink)?;
        if sink.trace.time_s.len() < 2 {
            return Err(test_error(
                self.path,
                "the acceleration run recorded no speed (no speed_mps column: the model has no Wheels reporting it)",
            ));
        }
        Ok((sink.trace, warnings))
    }
}

/// A sink keeping time, speed and distance; with `stop`, it ends the acceleration run once
/// every milestone is passed or the speed stalls.
struct Track {
    cols: Option<[usize; 3]>,
    stop: bool,
    trace: AccelTrace,
}

impl Track {
    fn new(stop: bool) -> Track {
        Track {
            cols: None,
            stop,
            trace: AccelTrace::default(),
        }
    }

    /// Whether the acceleration run has told all it can.
    fn done(&self) -> bool {
        let tr = &self.trace;
        let (Some(&t), Some(&v), Some(&x)) =
            (tr.time_s.last(), tr.speed_mps.last(), tr.position_m.last())
        else {
            return false;
        };
        let fastest = (85.0 * MPH).max(120.0 * KMH);
        if t < LAUNCH_S || x < QUARTER_MILE_M {
            return false;
        }
        if v >= fastest {
            return true;
        }
        let back = ((STALL_WINDOW_S / ACCEL_SAMPLE_S).round() as usize).min(tr.speed_mps.len() - 1);
        let before = tr.speed_mps[tr.speed_mps.len() - 1 - back];
        t >= STALL_WINDOW_S && v - before < STALL_DV_MPS
    }
}

impl SeriesSink for Track {
    fn begin(&mut self, columns: &[String]) -> Result<(), ReportError> {
        let at = |name: &str| columns.iter().position(|c| c == name);
        self.cols = match (at("time_s"), at("speed_mps"), at("position_m")) {
            (Some(t), Some(v), Some(x)) => Some([t, v, x]),
            _ => None,
        };
        self.trace = AccelTrace::default();
        Ok(())
    }
    fn push_row(&mut self, row: &[f64]) -> Result<(), ReportError> {
        let Some([t, v, x]) = self.cols else {
            return Ok(());
        };
        self.trace.time_s.push(row[t]);
        self.trace.speed_mps.push(row[v]);
        self.trace.position_m.push(row[x]);
        if self.stop && self.done() {
            return Err(ReportError::Interrupted);
        }
        Ok(())
    }
    fn finish(&mut self, _rescale: Option<Rescale>) -> Result<(), ReportError> {
        Ok(())
    }
}

/// The first time \[s\] `ys` reaches `target`, linearly interpolated between samples.
pub fn first_crossing(ts: &[f64], ys: &[f64], target: f64) -> Option<f64> {
    let i = ys.iter().position(|&y| y >= target)?;
    if i == 0 {
        return Some(ts[0]);
    }
    let (y0, y1) = (ys[i - 1], ys[i]);
    let f = if y1 > y0 {
        (target - y0) / (y1 - y0)
    } else {
        1.0
    };
    Some(ts[i - 1] + f * (ts[i] - ts[i - 1]))
}

/// `ys` at time `t` \[s\], linearly interpolated; `None` past the trace.
fn value_at(ts: &[f64], ys: &[f64], t: f64) -> Option<f64> {
    let i = ts.iter().position(|&x| x >= t)?;
    if i == 0 {
        return Some(ys[0]);
    }
    let f = (t - ts[i - 1]) / (ts[i] - ts[i - 1]);
    Some(ys[i - 1] + f * (ys[i] - ys[i - 1]))
}

fn figure(key: &'static str, value: Option<f64>, reason: impl FnOnce() -> String) -> Figure {
    let reason = value.is_none().then(reason);
    Figure { key, value, reason }
}

/// The acceleration figures of a trace (the first nine of [`PERF_KEYS`]).
fn accel_figures(tr: &AccelTrace, warnings: &[String]) -> Vec<Figure> {
    let (ts, vs, xs) = (&tr.time_s, &tr.speed_mps, &tr.position_m);
    let v_max = vs.iter().copied().fold(0.0, f64::max);
    let end = ts.last().copied().unwrap_or(0.0);
    let during = if warnings.is_empty() {
        String::new()
    } else {
        format!(" ({})", warnings.join("; "))
    };
    let top = || {
        format!(
            "the vehicle tops out at {:.1} km/h ({:.1} mph) at full pedal within {end:.0} s{during}",
            v_max / KMH,
            v_max / MPH
        )
    };
    let t = |v: f64| first_crossing(ts, vs, v);
    let between = |a: f64, b: f64| Some(t(b)? - t(a)?);
    let peak = vs
        .windows(2)
        .zip(ts.windows(2))
        .map(|(v, t)| (v[1] - v[0]) / (t[1] - t[0]))
        .fold(f64::NEG_INFINITY, f64::max);
    vec![
        figure("t_0_30_mph_s", t(30.0 * MPH), top),
        figure("t_0_60_mph_s", t(60.0 * MPH), top),
        figure("t_0_100_kmh_s", t(100.0 * KMH), top),
        figure("t_40_60_mph_s", between(40.0 * MPH, 60.0 * MPH), top),
        figure("t_80_120_kmh_s", between(80.0 * KMH, 120.0 * KMH), top),
        figure("t_0_85_mph_s", t(85.0 * MPH), top),
        figure("distance_in_5_s_m", value_at(ts, xs, 5.0), || {
            format!("the acceleration run ended at {end:.1} s")
        }),
        figure(
            "quarter_mile_s",
            first_crossing(ts, xs, QUARTER_MILE_M),
            || {
                format!(
                    "the vehicle covered {:.0} m in {end:.0} s",
                    xs.last().copied().unwrap_or(0.0)
                )
            },
        ),
        figure(
            "peak_acceleration_mps2",
            (peak.is_finite() && peak > 0.0).then_some(peak),
            || "the vehicle does not move at full pedal".to_string(),
        ),
    ]
}

/// The largest `x` in `[lo, hi]` with `ok(x)`, to `tol`, given `ok(lo)` and not `ok(hi)`.
fn bisect(
    mut lo: f64,
    mut hi: f64,
    tol: f64,
    mut ok: impl FnMut(f64) -> Result<bool, StudyError>,
) -> Result<f64, StudyError> {
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Ok(lo)
}

impl Bench<'_> {
    /// The highest speed \[m/s\] held on the level, `None` if none is (`v_wot`: the highest
    /// speed of the acceleration run, a first bracket).
    fn top_speed(&mut self, v_wot: f64) -> Result<Option<f64>, StudyError> {
        if self.held(MAX_SPEED_MPS, 0.0)? {
            return Ok(Some(MAX_SPEED_MPS));
        }
        let (lo, hi) = if v_wot > SPEED_TOL_MPS && self.held(v_wot, 0.0)? {
            (v_wot, MAX_SPEED_MPS)
        } else if self.held(SPEED_TOL_MPS, 0.0)? {
            (SPEED_TOL_MPS, v_wot.max(2.0 * SPEED_TOL_MPS))
        } else {
            return Ok(None);
        };
        bisect(lo, hi, SPEED_TOL_MPS, |v| self.held(v, 0.0)).map(Some)
    }

    /// The steepest grade [-] on which `ok` holds, `Err(reason)`-free: `None` when not even
    /// the level passes.
    fn steepest(
        &mut self,
        mut ok: impl FnMut(&mut Self, f64) -> Result<bool, StudyError>,
    ) -> Result<Option<f64>, StudyError> {
        if !ok(self, 0.0)? {
            return Ok(None);
        }
        if ok(self, MAX_GRADE)? {
            return Ok(Some(MAX_GRADE));
        }
        bisect(0.0, MAX_GRADE, GRADE_TOL, |g| ok(self, g)).map(Some)
    }
}

fn grade_figure(key: &'static str, grade: Option<f64>, why: impl FnOnce() -> String) -> Figure {
    let mut f = figure(key, grade.map(|g| 100.0 * g), why);
    if grade == Some(MAX_GRADE) {
        f.reason = Some(format!(
            "at least: the search stops at {:.0} %",
            100.0 * MAX_GRADE
        ));
    }
    f
}

/// Runs every performance test on the topology `file` (parsed from `path`).
pub fn perf(file: &TopologyFile, path: &Path, opts: &PerfOptions) -> Result<Perf, StudyError> {
    let mut bench = Bench::new(file, path, opts)?;
    let (trace, warnings) = bench.accel()?;
    let mut figures = accel_figures(&trace, &warnings);
    let v_wot = trace.speed_mps.iter().copied().fold(0.0, f64::max);
    let top = bench.top_speed(v_wot)?;
    let mut top_fig = figure("top_speed_kmh", top.map(|v| v / KMH), || {
        format!("no speed is held on the level for {} s", opts.hold_s)
    });
    if top == Some(MAX_SPEED_MPS) {
        top_fig.reason = Some(format!(
            "at least: the search stops at {:.0} km/h",
            MAX_SPEED_MPS / KMH
        ));
    }
    figures.push(top_fig);
    let top_text = top.map_or("none".to_string(), |v| format!("{:.1} km/h", v / KMH));
    for (key, mph) in [
        ("gradeability_pct_at_55_mph", 55.0),
        ("gradeability_pct_at_65_mph", 65.0),
    ] {
        let v = mph * MPH;
        let g = bench.steepest(|b, g| b.held(v, g))?;
        figures.push(grade_figure(key, g, || {
            format!(
                "{mph} mph is not held on the level for {} s (top speed {top_text})",
                opts.hold_s
            )
        }));
    }
    let g = bench.steepest(|b, g| b.launches(g))?;
    figures.push(grade_figure("max_launch_grade_pct", g, || {
        "the vehicle does not start from rest on the level at full pedal".to_string()
    }));
    Ok(Perf {
        topology: bench.file.name.clone(),
        figures,
        trace,
        runs: bench.runs,
    })
}

/// [`perf`] on the topology file at `path`.
pub fn perf_file(path: &Path, opts: &PerfOptions) -> Result<Perf, StudyError> {
    let file = topology::parse_file(path)?;
    perf(&file, path, opts)
}

/// The acceleration figures only (the first nine of [`PERF_KEYS`]): one run.
pub fn acceleration(
    file: &TopologyFile,
    path: &Path,
    opts: &PerfOptions,
) -> Result<Vec<Figure>, StudyError> {
    let mut bench = Bench::new(file, path, opts)?;
    let (trace, warnings) = bench.accel()?;
    Ok(accel_figures(&trace, &warnings))
}

/// The speed milestones drawn on the plot: (label, speed \[m/s\], figure key).
const MILESTONES: [(&str, f64, &str); 4] = [
    ("30 mph", 30.0 * MPH, "t_0_30_mph_s"),
    ("60 mph", 60.0 * MPH, "t_0_60_mph_s"),
    ("100 km/h", 100.0 * KMH, "t_0_100_kmh_s"),
    ("85 mph", 85.0 * MPH, "t_0_85_mph_s"),
];

/// An SVG of the acceleration run: speed \[km/h\] against time, each milestone reached marked
/// with its time.
pub fn render_accel_svg(p: &Perf) -> Result<String, StudyError> {
    use plotters::prelude::*;
    let err = |e: &dyn std::fmt::Display| StudyError::Test {
        path: PathBuf::from(format!("{} (plot)", p.topology)),
        message: e.to_string(),
    };
    let tr = &p.trace;
    let t_end = tr.time_s.last().copied().unwrap_or(1.0).max(1.0);
    let v_top = tr.speed_mps.iter().copied().fold(0.0, f64::max) / KMH;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (900, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                format!(
                    "{}: full-pedal acceleration from rest, level road",
                    p.topology
                ),
                ("sans-serif", 22),
            )
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..t_end, 0.0..(v_top * 1.1).max(10.0))
            .map_err(|e| err(&e))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc("speed [km/h]")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| err(&e))?;
        let line = tr
            .time_s
            .iter()
            .zip(&tr.speed_mps)
            .map(|(&t, &v)| (t, v / KMH));
        chart
            .draw_series(LineSeries::new(line, BLUE.stroke_width(2)))
            .map_err(|e| err(&e))?;
        for (label, v, key) in MILESTONES {
            let Some(t) = p.get(key) else { continue };
            let y = v / KMH;
            chart
                .draw_series(std::iter::once(Circle::new((t, y), 5, RED.filled())))
                .map_err(|e| err(&e))?;
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("{label}: {t:.2} s"),
                    (t + 0.01 * t_end, y - 0.04 * v_top.max(10.0)),
                    ("sans-serif", 15),
                )))
                .map_err(|e| err(&e))?;
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(buf)
}

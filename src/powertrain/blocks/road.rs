//! The Road block: the road grade along the run.
//!
//! Grade profiles are **piecewise constant**: point `(s_i, g_i)` sets the grade `g_i` from `s_i`
//! up to the next point (time or distance); before the first point the road is flat.
//!
//! * `Flat`: grade 0, emitted once at t = 0.
//! * `ByTime(points)`: `(t_s, grade)`; the grade is emitted at t = 0 and at every breakpoint
//!   (internal events).
//! * `ByDistance(points)`: `(x_m, grade)`; at t = 0 the block emits the grade at x = 0 and
//!   `alarm_m` = the next breakpoint; whenever a `position_m` at or past the alarm arrives it
//!   emits the grade of the segment containing that position and the next breakpoint as the new
//!   alarm (the Wheels locate the alarm as a state event, so the switch happens at the right
//!   position).
//! * `FromCycle`: the drive cycle's grade column, by time: on each cycle interval
//!   `[t_i, t_{i+1}]` the mean grade `(g_i + g_{i+1})/2` (the cycle's grade is linear in time;
//!   the mean keeps its time integral), emitted at `t_i` when it changes.
//!
//! A value on the `grade` input overrides the grade at once (it is emitted at the same
//! instant) until the profile's next breakpoint.

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::cycle::{DriveCycle, MAX_GRADE};
use crate::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::signal::{Msg, GRADE, POSITION_M};

block_ports!(Road {
    inputs: [
        /// Input `position_m`: vehicle position \[m\] (needed by a `ByDistance` profile).
        POSITION_IN: "position_m", POSITION_M;
        /// Input `grade`: grade override [-].
        GRADE_IN: "grade", GRADE;
    ]
    outputs: [
        /// Output `grade`: the grade in force [-].
        GRADE_OUT: "grade", GRADE;
        /// Output `alarm_m`: the next breakpoint position \[m\] (`ByDistance`).
        ALARM_OUT: "alarm_m", POSITION_M;
    ]
});

/// Input needs of a `ByDistance` profile: it follows the vehicle's position.
const BY_DISTANCE_NEEDS: [Need; Road::PORTS.inputs.len()] = {
    let mut needs = [Need::Optional; Road::PORTS.inputs.len()];
    needs[Road::POSITION_IN.index()] = Need::Required;
    needs
};

/// A position this close below the alarm counts as reaching it \[m\] (the Wheels locate the
/// alarm to 1e-9 s).
const ALARM_TOL_M: f64 = 1e-6;

pub use crate::powertrain::physics::grade::GradeProfile;
use crate::powertrain::vehicle::Vehicle;

/// Parameters of the [`Road`] block (RON, `deny_unknown_fields`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadParams {
    /// The grade profile (default `Flat`).
    #[serde(default)]
    pub profile: GradeProfile,
}

/// An invalid Road parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RoadError {
    /// A profile point violates a requirement; `field` names it (`profile.ByTime[2].0`).
    #[error("{field} = {value}: {requirement}")]
    Invalid {
        /// The field path.
        field: String,
        /// Its value.
        value: f64,
        /// What it must satisfy.
        requirement: &'static str,
    },
    /// `FromCycle` without a drive cycle.
    #[error("profile = FromCycle needs a drive cycle")]
    MissingCycle,
}

fn check_points(kind: &str, points: &[(f64, f64)]) -> Result<(), RoadError> {
    let bad = |i: usize, c: usize, value: f64, requirement| RoadError::Invalid {
        field: format!("profile.{kind}[{i}].{c}"),
        value,
        requirement,
    };
    for (i, &(s, g)) in points.iter().enumerate() {
        if !(s.is_finite() && s >= 0.0) {
            return Err(bad(i, 0, s, "must be finite and ≥ 0"));
        }
        if i > 0 && s <= points[i - 1].0 {
            return Err(bad(i, 0, s, "must be greater than the previous point"));
        }
        if !(g.is_finite() && g.abs() <= MAX_GRADE) {
            return Err(bad(i, 1, g, "grade must be finite with |grade| ≤ 1"));
        }
    }
    Ok(())
}

impl RoadParams {
    /// Checks the profile points, naming the offending one.
    pub fn validate(&self) -> Result<(), RoadError> {
        match &self.profile {
            GradeProfile::ByTime(p) => check_points("ByTime", p),
            GradeProfile::ByDistance(p) => check_points("ByDistance", p),
            GradeProfile::Flat | GradeProfile::FromCycle => Ok(()),
        }
    }
}

/// Grade of the segment containing `s` (0 before the first point) and the next breakpoint.
fn segment(points: &[(f64, f64)], s: f64) -> (Option<usize>, Option<f64>) {
    let n = points.partition_point(|p| p.0 <= s);
    (n.checked_sub(1), points.get(n).map(|p| p.0))
}

#[derive(Clone, Debug)]
enum Mode {
    Time,
    Distance,
}

/// The Road block; see the [module docs](self).
pub struct Road {
    mode: Mode,
    /// Breakpoints (times or positions) with their grades.
    points: Vec<(f64, f64)>,
    /// Exact breakpoint times (time mode).
    times: Vec<Time>,
    /// Next breakpoint index (time mode) or current segment (distance mode, `None` before).
    next: usize,
    segment: Option<usize>,
    grade: f64,
    alarm: Option<f64>,
    t_last: Time,
    pending_grade: Option<f64>,
    pending_alarm: Option<f64>,
}

impl Road {
    /// Validates `params` and builds the block; `cycle` is needed for `FromCycle` only.
    pub fn new(params: &RoadParams, cycle: Option<&DriveCycle>) -> Result<Self, RoadError> {
        params.validate()?;
        let (mode, points) = match &params.profile {
            GradeProfile::Flat => (Mode::Time, vec![(0.0, 0.0)]),
            GradeProfile::ByTime(p) => (Mode::Time, p.clone()),
            GradeProfile::ByDistance(p) => (Mode::Distance, p.clone()),
            GradeProfile::FromCycle => {
                let c = cycle.ok_or(RoadError::MissingCycle)?;
                let (t, g) = (c.time_s(), c.grade());
                let mut pts: Vec<(f64, f64)> = Vec::new();
                for i in 0..t.len() - 1 {
                    let mean = 0.5 * (g[i] + g[i + 1]);
                    if pts.last().map_or(true, |p| p.1 != mean) {
                        pts.push((t[i], mean));
                    }
                }
                (Mode::Time, pts)
            }
        };
        let times = points
            .iter()
            .map(|p| Time::from_secs(p.0).unwrap_or(Time::INFINITY))
            .collect();
        let mut road = Road {
            mode,
            points,
            times,
            next: 0,
            segment: None,
            grade: 0.0,
            alarm: None,
            t_last: Time::ZERO,
            pending_grade: None,
            pending_alarm: None,
        };
        // t = 0: the initial grade (and first alarm), emitted by a zero-time internal event.
        match road.mode {
            Mode::Time => {
                let (seg, _) = segment(&road.points, 0.0);
                road.next = seg.map_or(0, |i| i + 1);
                road.grade = seg.map_or(0.0, |i| road.points[i].1);
            }
            Mode::Distance => road.enter(0.0),
        }
        road.pending_grade = Some(road.grade);
        Ok(road)
    }

    /// Distance mode: moves to the segment containing `x`, queuing grade and alarm.
    fn enter(&mut self, x: f64) {
        let (seg, alarm) = segment(&self.points, x);
        self.segment = seg;
        self.grade = seg.map_or(0.0, |i| self.points[i].1);
        self.alarm = alarm;
        self.pending_grade = Some(self.grade);
        self.pending_alarm = alarm;
    }

    /// The grade currently in force [-].
    pub fn grade(&self) -> f64 {
        self.grade
    }

    /// The pending alarm (next breakpoint position) \[m\], distance mode.
    pub fn alarm_m(&self) -> Option<f64> {
        self.alarm
    }

    fn pending(&self) -> bool {
        self.pending_grade.is_some() || self.pending_alarm.is_some()
    }
}

impl Atomic for Road {
    type Msg = Msg;

    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }

    fn ta(&self) -> Duration {
        if self.pending() {
            return Duration::ZERO;
        }
        match self.mode {
            Mode::Time => self
                .times
                .get(self.next)
                .map_or(Duration::INFINITY, |t| t.since(self.t_last)),
            Mode::Distance => Duration::INFINITY,
        }
    }

    fn delta_int(&mut self) -> Result<(), ModelError> {
        if self.pending() {
            self.pending_grade = None;
            self.pending_alarm = None;
            return Ok(());
        }
        // A time breakpoint: its grade was emitted by λ.
        if let Some(&t) = self.times.get(self.next) {
            self.t_last = t;
            self.grade = self.points[self.next].1;
            self.next += 1;
        }
        Ok(())
    }

    fn delta_ext(&mut self, e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.t_last = self.t_last + e;
        if let Mode::Distance = self.mode {
            if let Some(x) = bag.last_on(Self::POSITION_IN).and_then(Msg::value) {
                if let Some(a) = self.alarm.filter(|&a| x >= a - ALARM_TOL_M) {
                    self.enter(x.max(a));
                }
            }
        }
        if let Some(g) = bag.last_on(Self::GRADE_IN).and_then(Msg::value) {
            if g.is_finite() {
                self.grade = g;
                self.pending_grade = Some(g);
            }
        }
        Ok(())
    }

    fn delta_con(&mut self, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        self.delta_int()?;
        self.delta_ext(Duration::ZERO, bag)
    }

    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        if self.pending() {
            if let Some(g) = self.pending_grade {
                out.send(Self::GRADE_OUT, Msg::Value(g));
            }
            if let Some(a) = self.pending_alarm {
                out.send(Self::ALARM_OUT, Msg::Value(a));
            }
        } else if let Some(p) = self.points.get(self.next) {
            if p.1 != self.grade {
                out.send(Self::GRADE_OUT, Msg::Value(p.1));
            }
        }
    }
}

impl Block for Road {
    fn input_needs(&self) -> &[Need] {
        match self.mode {
            Mode::Distance => &BY_DISTANCE_NEEDS,
            Mode::Time => Self::PORTS.needs,
        }
    }

    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}

    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column("grade", self.grade);
    }
}

impl BlockType for Road {
    const NAME: &'static str = "Road";
    type Params = RoadParams;
    fn validate(params: &RoadParams) -> Result<(), BlockError> {
        params.validate().map_err(BlockError::invalid)
    }
    /// Offers its grade profile (the DP optimum follows it).
    fn describe(params: &RoadParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.road, || params.profile.clone());
    }
    /// Needs the drive cycle for a `FromCycle` profile.
    fn build(params: &RoadParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        Road::new(params, ctx.cycle).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::devs::{Coupled, Simulation};
    use crate::powertrain::road_load::{grade_angle, RoadLoad};
    use crate::powertrain::wheels::{Wheels, WheelsParams};
    use approx::assert_relative_eq;

    /// Located alarm position against the breakpoint [m] (1e-9 s event tolerance × speed).
    const SWITCH_POSITION_TOL_M: f64 = 1e-6;
    /// Grade work over exact segment lengths: RK4 integrates it with the distance (rounding).
    const GRADE_WORK_REL_TOL: f64 = 1e-9;

    fn at(t: f64) -> Time {
        Time::from_secs(t).unwrap()
    }

    fn alone(p: &RoadParams) -> Vec<(Time, u32, f64)> {
        let mut top = Coupled::new("top");
        top.add_input("position_m").add_input("grade");
        top.add_output("grade").add_output("alarm_m");
        top.add_atomic("r", Road::new(p, None).unwrap());
        top.connect("position_m", "r.position_m")
            .connect("grade", "r.grade")
            .connect("r.grade", "grade")
            .connect("r.alarm_m", "alarm_m");
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        sim.inject_named(at(2.5), "grade", Msg::Value(0.07))
            .unwrap();
        sim.run_until(at(100.0)).unwrap();
        sim.take_outputs()
            .into_iter()
            .map(|o| (o.time, o.port, o.value.value().unwrap()))
            .collect()
    }

    #[test]
    fn params_validate_naming_the_point() {
        let p: RoadParams =
            ron::from_str("(profile: ByDistance([(0.0, 0.0), (100.0, 0.03)]))").unwrap();
        p.validate().unwrap();
        let p = RoadParams {
            profile: GradeProfile::ByTime(vec![(0.0, 0.0), (5.0, 0.1), (5.0, 0.0)]),
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("profile.ByTime[2].0"));
        let p = RoadParams {
            profile: GradeProfile::ByDistance(vec![(0.0, 2.0)]),
        };
        assert!(p
            .validate()
            .unwrap_err()
            .to_string()
            .starts_with("profile.ByDistance[0].1"));
        let p = RoadParams {
            profile: GradeProfile::FromCycle,
        };
        assert_eq!(Road::new(&p, None).err(), Some(RoadError::MissingCycle));
        assert!(ron::from_str::<RoadParams>("(profil: Flat)").is_err());
    }

    #[test]
    fn by_time_emits_at_breakpoints_and_override_holds_until_the_next() {
        let p = RoadParams {
            profile: GradeProfile::ByTime(vec![(1.0, 0.02), (4.0, -0.01), (9.0, -0.01)]),
        };
        let out = alone(&p);
        assert_eq!(
            out,
            vec![
                (at(0.0), 0, 0.0),
                (at(1.0), 0, 0.02),
                (at(2.5), 0, 0.07),
                (at(4.0), 0, -0.01),
            ]
        );
        assert_eq!(
            alone(&RoadParams::default()),
            vec![(at(0.0), 0, 0.0), (at(2.5), 0, 0.07)]
        );
    }

    #[test]
    fn from_cycle_uses_segment_means() {
        let c = DriveCycle::from_csv_str(
            "g",
            "time_s,speed_mps,grade\n0,0,0\n10,5,0.02\n20,5,0.02\n30,0,0\n",
        )
        .unwrap();
        let r = Road::new(
            &RoadParams {
                profile: GradeProfile::FromCycle,
            },
            Some(&c),
        )
        .unwrap();
        assert_eq!(r.points, vec![(0.0, 0.01), (10.0, 0.02), (20.0, 0.01)]);
    }

    #[test]
    fn by_distance_switches_grade_at_the_breakpoint_position() {
        let rl = RoadLoad {
            mass_kg: 1200.0,
            rotating_mass: Default::default(),
            drag_coef: 0.3,
            frontal_area_m2: 2.0,
            air_density_kg_m3: 1.2,
            rolling_coef: 0.01,
            g_mps2: 9.81,
            traction: None,
        };
        let wp = WheelsParams {
            initial_speed_mps: 15.0,
            ..WheelsParams::new(rl.clone())
        };
        let rp = RoadParams {
            profile: GradeProfile::ByDistance(vec![(0.0, 0.0), (52.34, 0.05), (120.0, -0.02)]),
        };
        let mut top = Coupled::new("top");
        top.add_input("motor_w")
            .add_output("grade")
            .add_output("position_m");
        top.add_atomic("w", Wheels::new(&wp).unwrap());
        top.add_atomic("r", Road::new(&rp, None).unwrap());
        top.connect("motor_w", "w.motor_w")
            .connect("w.position_m", "r.position_m")
            .connect("r.grade", "w.grade")
            .connect("r.alarm_m", "w.alarm_m")
            .connect("r.grade", "grade")
            .connect("w.position_m", "position_m");
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        sim.inject_named(at(0.0), "motor_w", Msg::Value(30_000.0))
            .unwrap();
        sim.run_until(at(15.0)).unwrap();
        let out = sim.take_outputs();
        let grades: Vec<_> = out.iter().filter(|o| o.port == 0).collect();
        assert_eq!(grades.len(), 3);
        for (g, (x_break, grade)) in grades[1..].iter().zip([(52.34, 0.05), (120.0, -0.02)]) {
            assert_eq!(g.value, Msg::Value(grade));
            // The position emitted at the same instant is the breakpoint.
            let x = out
                .iter()
                .find(|o| o.port == 1 && o.time == g.time)
                .and_then(|o| o.value.value())
                .unwrap();
            assert!(
                (x - x_break).abs() < SWITCH_POSITION_TOL_M,
                "{x} vs {x_break}"
            );
        }
        // Grade work = m g sin θ × segment lengths.
        let w: &Wheels = sim.model(sim.find_model("top.w").unwrap()).unwrap();
        let x_end = w.position_m(at(15.0));
        assert!(x_end > 130.0);
        let mut l = Ledger::default();
        w.ledger(at(15.0), &mut l);
        let mg = rl.mass_kg * rl.g_mps2;
        let expected = mg * grade_angle(0.05).sin() * (120.0 - 52.34)
            + mg * grade_angle(-0.02).sin() * (x_end - 120.0);
        assert_relative_eq!(l.grade, expected, max_relative = GRADE_WORK_REL_TOL);
    }
}

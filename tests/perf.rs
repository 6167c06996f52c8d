//! `evdevs perf` and `evdevs label` through the library: each performance figure against the
//! closed form of a vehicle built for it (RON in the test), the label formulas against FASTSim
//! 3.1.0's own figures, and the label of the bundled Bolt and Fusion.

use std::path::Path;

use evdevs::studies::label::{self, AdjCoef, LabelOptions, CITY_SHARE, LABEL_KEYS};
use evdevs::studies::label::{adjust_kwh_per_mi, adjust_mpg, CHARGER_EFF, KWH_PER_GGE};
use evdevs::studies::perf::{self, Perf, PerfOptions, MPH, PERF_KEYS};
use evdevs::studies::perf::{GRADE_TOL, LAUNCH_MIN_SPEED_MPS, LAUNCH_S};
use evdevs::studies::perf::{KMH, SPEED_TOL_MPS};
use evdevs::topology::{self, TopologyFile};

/// Held-speed duration of the tests \[s\] (shorter than the default: the predictions below
/// take it into account).
const HOLD_S: f64 = 20.0;
/// Wheels' default `v_min_mps` \[m/s\] (not set in the topologies below).
const V_MIN_MPS: f64 = 0.1;
/// Gravity of the test vehicles [m/s²].
const G: f64 = 9.81;

/// A vehicle for the tests.
#[derive(Clone, Copy)]
struct Car {
    mass_kg: f64,
    rot_kg: f64,
    drag_coef: f64,
    area_m2: f64,
    rho: f64,
    crr: f64,
    /// Friction coefficient of a FWD traction limit (`None`: unlimited).
    mu: Option<f64>,
    motor_w: f64,
    driveline_eff: f64,
}

/// The traction limit's other parameters: drive-axle weight fraction, cg height \[m\],
/// wheelbase \[m\].
const TRACTION: (f64, f64, f64) = (0.6, 0.5, 2.6);

impl Car {
    fn ron(&self) -> String {
        let traction = match self.mu {
            Some(mu) => format!(
                "Some((friction_coef: {mu:?}, drive_axle_weight_frac: {:?}, cg_height_m: {:?}, \
                 wheelbase_m: {:?}, drive: FWD))",
                TRACTION.0, TRACTION.1, TRACTION.2
            ),
            None => "None".into(),
        };
        format!(
            r#"(
    name: "perf_test",
    components: [
        ("driver", Driver(())),
        ("road", Road((profile: FromCycle))),
        ("controller", Controller((strategy: Bev))),
        ("motor", Motor((max_power_w: {motor:?}, efficiency: Constant(1.0)))),
        ("inverter", Inverter((efficiency: 1.0))),
        ("battery", Battery((
            battery: (capacity: EnergyWh(1.0e7), ocv: Constant(350.0), r0_ohm: 0.0,
                      soc_min: 0.0, soc_max: 1.0),
            initial_soc: 0.9,
        ))),
        ("wheels", Wheels((
            road_load: (
                mass_kg: {m:?},
                rotating_mass: Equivalent({rot:?}),
                drag_coef: {cd:?},
                frontal_area_m2: {a:?},
                air_density_kg_m3: {rho:?},
                rolling_coef: {crr:?},
                g_mps2: {G:?},
                traction: {traction},
            ),
            driveline_eff: {eta:?},
            method: Rk45(rtol: 1e-9, atol: 1e-9),
        ))),
    ],
    couplings: [
        ("driver.demand_w", "controller.demand_w"),
        ("wheels.speed_mps", "driver.speed_mps"),
        ("wheels.speed_mps", "controller.speed_mps"),
        ("road.grade", "wheels.grade"),
        ("road.grade", "driver.grade"),
        ("road.alarm_m", "wheels.alarm_m"),
        ("wheels.position_m", "road.position_m"),
        ("controller.motor_w", "motor.request_w"),
        ("motor.shaft_w", "wheels.motor_w"),
        ("controller.brake_w", "wheels.brake_w"),
        ("motor.elec_w", "inverter.ac_w"),
        ("inverter.dc_w", "battery.load_w"),
        ("battery.soc", "controller.soc"),
        ("battery.max_discharge_w", "controller.max_discharge_w"),
        ("battery.max_charge_w", "controller.max_charge_w"),
    ],
)
"#,
            motor = self.motor_w,
            m = self.mass_kg,
            rot = self.rot_kg,
            cd = self.drag_coef,
            a = self.area_m2,
            rho = self.rho,
            crr = self.crr,
            eta = self.driveline_eff,
        )
    }

    fn file(&self) -> TopologyFile {
        topology::parse_str(&self.ron(), Path::new("perf_test.ron"))
            .expect("the test topology parses")
    }

    fn m_eff(&self) -> f64 {
        self.mass_kg + self.rot_kg
    }
    /// Wheel power at full pedal \[W\] (lossless motor, battery without a power limit).
    fn wheel_w(&self) -> f64 {
        self.motor_w * self.driveline_eff
    }
    /// `½ρC_dA` [kg/m].
    fn drag(&self) -> f64 {
        0.5 * self.rho * self.drag_coef * self.area_m2
    }
    /// Road load \[N\] at `v` [m/s] on angle `theta` \[rad\].
    fn road_n(&self, v: f64, theta: f64) -> f64 {
        self.drag() * v * v + self.mass_kg * G * (self.crr * theta.cos() + theta.sin())
    }
    /// The tyres' limit m·a_trac \[N\] (FWD, FASTSim's chassis model).
    fn tyre_limit_n(&self) -> f64 {
        let (f, h, l) = TRACTION;
        let mu = self.mu.expect("a traction-limited car");
        self.mass_kg * mu * f * G / (1.0 + h * mu / l)
    }
    /// The limit at the hubs \[N\] (`RoadLoad::hub_traction_limit_n`).
    fn hub_limit_n(&self) -> f64 {
        self.file()
            .components
            .iter()
            .find_map(|(_, c)| c.params::<evdevs::powertrain::Wheels>())
            .and_then(|w| w.road_load.hub_traction_limit_n())
            .expect("a traction limit")
    }
}

/// No resistance, a power that never binds: the traction limit alone drives the launch.
const TRACTION_CAR: Car = Car {
    mass_kg: 1500.0,
    rot_kg: 40.0,
    drag_coef: 0.0,
    area_m2: 2.0,
    rho: 1.2,
    crr: 0.0,
    mu: Some(0.8),
    motor_w: 1e7,
    driveline_eff: 1.0,
};

/// No resistance, no traction limit: the power alone.
const POWER_CAR: Car = Car {
    mass_kg: 1500.0,
    rot_kg: 40.0,
    drag_coef: 0.0,
    area_m2: 2.0,
    rho: 1.2,
    crr: 0.0,
    mu: None,
    motor_w: 100e3,
    driveline_eff: 0.9,
};

/// With resistance, no traction limit: top speed and gradeability.
const ROAD_CAR: Car = Car {
    mass_kg: 1500.0,
    rot_kg: 40.0,
    drag_coef: 0.3,
    area_m2: 2.2,
    rho: 1.2,
    crr: 0.01,
    mu: None,
    motor_w: 60e3,
    driveline_eff: 0.95,
};

fn opts() -> PerfOptions {
    PerfOptions { hold_s: HOLD_S }
}

fn accel(car: &Car) -> Vec<perf::Figure> {
    perf::acceleration(&car.file(), Path::new("perf_test.ron"), &opts()).expect("acceleration runs")
}

fn run_perf(car: &Car) -> Perf {
    perf::perf(&car.file(), Path::new("perf_test.ron"), &opts()).expect("perf runs")
}

fn value(figs: &[perf::Figure], key: &str) -> f64 {
    figs.iter()
        .find(|f| f.key == key)
        .and_then(|f| f.value)
        .unwrap_or_else(|| panic!("{key} reached"))
}

/// The largest `x` in `[lo, hi]` with `f(x) ≤ 0`, `f` increasing (bisection to 1e-12 of the
/// bracket).
fn solve(mut lo: f64, mut hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if f(mid) <= 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

// --- 1. traction-limited launch -----------------------------------------------------------

/// Time tolerance of a constant-acceleration run \[s\]: linear interpolation between samples is
/// exact for a linear speed; what is left is the integrator's tolerance (1e-9) and the clamp's
/// event location.
const CONSTANT_ACCEL_TOL_S: f64 = 1e-4;

#[test]
fn a_traction_limited_launch_reaches_v_in_v_m_eff_over_the_hub_limit() {
    let car = TRACTION_CAR;
    let f = car.hub_limit_n();
    // The hub limit is the tyre limit × m_eff/m (the rotating inertia is driven by the torque).
    let rel = (f - car.tyre_limit_n() * car.m_eff() / car.mass_kg).abs() / f;
    assert!(rel < 1e-12, "hub limit {f} N");
    let figs = accel(&car);
    for (key, mph) in [("t_0_30_mph_s", 30.0), ("t_0_60_mph_s", 60.0)] {
        let want = mph * MPH * car.m_eff() / f;
        let got = value(&figs, key);
        assert!(
            (got - want).abs() <= CONSTANT_ACCEL_TOL_S,
            "{key}: {got} s, closed form {want} s"
        );
    }
}

// --- 2. power-limited launch --------------------------------------------------------------

/// Time tolerance of a power-limited run \[s\]. Below the Wheels' `v_min` the force is
/// `P/v_min` (constant), so the exact time to `v` is `m_eff(v² + v_min²)/(2P)`: the closed
/// form `m_eff·v²/(2P)` is short by `m_eff·v_min²/(2P)` (8.6e-5 s here). Linear interpolation
/// of `v ∝ √t` between samples `dt` apart adds at most `dt²/(16 t)` (< 1e-5 s past 2 s).
fn power_launch_tol_s(car: &Car) -> f64 {
    car.m_eff() * V_MIN_MPS * V_MIN_MPS / (2.0 * car.wheel_w()) + 1e-5
}

#[test]
fn a_power_limited_launch_reaches_v_in_m_eff_v2_over_2p() {
    let car = POWER_CAR;
    let figs = accel(&car);
    let tol = power_launch_tol_s(&car);
    for (key, mph) in [("t_0_30_mph_s", 30.0), ("t_0_60_mph_s", 60.0)] {
        let v = mph * MPH;
        let want = car.m_eff() * v * v / (2.0 * car.wheel_w());
        let got = value(&figs, key);
        assert!(
            (got - want).abs() <= tol,
            "{key}: {got} s, closed form {want} s (tolerance {tol} s)"
        );
    }
    // The quarter mile: x(t) = (2/3)·√(2P/m_eff)·t^{3/2}.
    let k = (2.0 * car.wheel_w() / car.m_eff()).sqrt();
    let want = (1.5 * perf::QUARTER_MILE_M / k).powf(2.0 / 3.0);
    let got = value(&figs, "quarter_mile_s");
    assert!(
        (got - want).abs() <= 1e-3,
        "quarter mile {got} s, closed form {want} s"
    );
}

// --- 3, 4. top speed and gradeability -----------------------------------------------------

/// Numerical slack on the held-speed figures \[m/s\] and [-]: a speed counts as held while the
/// car slows by less than `HOLD_RATE_TOL_MPS2` at the end of the hold; just above the balance
/// the car sinks towards it with a time constant m_eff/(dF/dv) of about 20 s, so targets a few
/// mm/s above it still pass after 20 s (the slack), and the Driver's and Wheels' sampling.
const HELD_SPEED_SLACK_MPS: f64 = 0.01;
const HELD_GRADE_SLACK: f64 = 1e-4;

#[test]
fn top_speed_and_gradeability_solve_the_power_balance() {
    let car = ROAD_CAR;
    let p = run_perf(&car);
    // Top speed: P = (F_roll + ½ρC_dA v²)·v.
    let v_top = solve(1.0, 100.0, |v| car.road_n(v, 0.0) * v - car.wheel_w());
    let got = p.get("top_speed_kmh").expect("a top speed") * KMH;
    assert!(
        (got - v_top).abs() <= SPEED_TOL_MPS + HELD_SPEED_SLACK_MPS,
        "top speed {got} m/s, power balance {v_top} m/s"
    );

    // Gradeability at 55 mph: P/v = F_aero(v) + m g (C_rr cos θ + sin θ).
    let v = 55.0 * MPH;
    let theta = solve(0.0, 0.7, |th| car.road_n(v, th) - car.wheel_w() / v);
    let got = p.get("gradeability_pct_at_55_mph").expect("a gradeability") / 100.0;
    let want = theta.tan();
    assert!(
        (got - want).abs() <= GRADE_TOL + HELD_GRADE_SLACK,
        "grade at 55 mph {got}, power balance {want}"
    );
    // 65 mph needs more power for the air: a lower grade.
    let g65 = p
        .get("gradeability_pct_at_65_mph")
        .expect("a gradeability at 65 mph");
    assert!(g65 < 100.0 * got, "{g65} % vs {} %", 100.0 * got);
}

// --- 5. launch grade ----------------------------------------------------------------------

#[test]
fn max_launch_grade_is_where_the_traction_limit_meets_the_hill() {
    let car = Car {
        crr: 0.012,
        drag_coef: 0.3,
        ..TRACTION_CAR
    };
    let limit = car.tyre_limit_n();
    // The launch succeeds when the speed after LAUNCH_S exceeds LAUNCH_MIN_SPEED_MPS. At rest
    // the tyres carry the hubs' force less what turns the rotating mass: with a = (T − F)/m at
    // the tyre limit T (RoadLoad::hub_force_limit_n), the condition a ≥ LAUNCH_MIN/LAUNCH_S is
    // T·cos θ − m g (C_rr cos θ + sin θ) ≥ m·LAUNCH_MIN/LAUNCH_S (2e-4 of grade): the
    // rotating mass does not change the steepest start.
    let need = car.mass_kg * LAUNCH_MIN_SPEED_MPS / LAUNCH_S;
    let theta = solve(0.0, 1.0, |th| car.road_n(0.0, th) + need - limit * th.cos());
    let p = run_perf(&car);
    let got = p.get("max_launch_grade_pct").expect("a launch grade") / 100.0;
    let want = theta.tan();
    // The bisection's resolution, and the aero drag while creeping (< 1e-6 N).
    assert!(
        (got - want).abs() <= GRADE_TOL,
        "launch grade {got}, closed form {want}"
    );
}

// --- 6. a car that cannot reach 60 mph ----------------------------------------------------

#[test]
fn a_car_that_cannot_reach_60_mph_has_a_null_with_the_top_speed_as_reason() {
    let car = Car {
        motor_w: 5e3,
        ..ROAD_CAR
    };
    let p = run_perf(&car);
    let f = p.figures.iter().find(|f| f.key == "t_0_60_mph_s").unwrap();
    assert_eq!(f.value, None);
    let reason = f.reason.as_deref().expect("a reason");
    assert!(reason.contains("tops out at"), "{reason}");
    let v_top = solve(1.0, 100.0, |v| car.road_n(v, 0.0) * v - car.wheel_w());
    assert!(v_top < 60.0 * MPH, "the car really cannot: {v_top} m/s");
    let j = p.to_json();
    for k in PERF_KEYS {
        assert!(j.get(k).is_some(), "{k} in {j}");
    }
    assert!(j["t_0_60_mph_s"].is_null());
    assert!(j["reasons"]["t_0_60_mph_s"]
        .as_str()
        .is_some_and(|r| r == reason));
    // It does reach 30 mph, and its held top speed is the power balance.
    assert!(j["t_0_30_mph_s"].as_f64().is_some(), "{j}");
    let top = p.get("top_speed_kmh").expect("a top speed") * KMH;
    assert!(
        (top - v_top).abs() <= SPEED_TOL_MPS + HELD_SPEED_SLACK_MPS,
        "{top} m/s, power balance {v_top} m/s"
    );
}

// --- 7. label formulas against FASTSim 3.1.0 ----------------------------------------------

/// Relative tolerance against FASTSim's printed figures (they are the same formulas in f64).
const FASTSIM_REL_TOL: f64 = 1e-9;

fn close(got: f64, want: f64, what: &str) {
    let rel = (got - want).abs() / want.abs();
    assert!(
        rel <= FASTSIM_REL_TOL,
        "{what}: {got}, FASTSim {want} (rel {rel:e})"
    );
}

fn comb_mpg(u: f64, h: f64) -> f64 {
    1.0 / (CITY_SHARE / u + (1.0 - CITY_SHARE) / h)
}
fn comb_kwh(u: f64, h: f64) -> f64 {
    CITY_SHARE * u + (1.0 - CITY_SHARE) * h
}

#[test]
fn adjusted_mpgge_reproduces_fastsim_for_the_fusion_and_the_prius() {
    let c = AdjCoef::for_year(2012);
    assert_eq!(c, AdjCoef::EPA_2008);
    let (u, h) = (34.38295860862281, 46.984076850943616);
    let (au, ah) = (
        adjust_mpg(u, c.city_intercept, c.city_slope),
        adjust_mpg(h, c.hwy_intercept, c.hwy_slope),
    );
    close(au, 26.600789565903955, "Fusion adj_udds");
    close(ah, 33.29252355220045, "Fusion adj_hwy");
    close(comb_mpg(au, ah), 29.246071753849897, "Fusion adj_comb");
    close(comb_mpg(u, h), 39.1021987987017, "Fusion lab_comb");
    close(
        590.0 / KWH_PER_GGE * comb_mpg(au, ah),
        511.34772231399114,
        "Fusion range",
    );

    let c = AdjCoef::for_year(2016);
    let (u, h) = (63.41125821311937, 70.21424834754671);
    let (au, ah) = (
        adjust_mpg(u, c.city_intercept, c.city_slope),
        adjust_mpg(h, c.hwy_intercept, c.hwy_slope),
    );
    close(au, 45.71309875717554, "Prius adj_udds");
    close(ah, 48.651280508596905, "Prius adj_hwy");
    close(comb_mpg(au, ah), 46.9901361039704, "Prius adj_comb");
}

#[test]
fn adjusted_kwh_per_mile_reproduces_fastsim_for_the_bolt() {
    let c = AdjCoef::for_year(2020);
    assert_eq!(c, AdjCoef::EPA_2017);
    assert_eq!(AdjCoef::for_year(2017), AdjCoef::EPA_2017);
    let (u, h) = (0.14326857885482022, 0.17958453890428813);
    let (au, ah) = (
        adjust_kwh_per_mi(u, c.city_intercept, c.city_slope),
        adjust_kwh_per_mi(h, c.hwy_intercept, c.hwy_slope),
    );
    close(au, 0.2379876725163127, "Bolt adj_udds");
    close(ah, 0.2983131875486514, "Bolt adj_hwy");
    close(comb_kwh(au, ah), 0.2651341542808651, "Bolt adj_comb");
    close(
        66.0 / (comb_kwh(au, ah) * CHARGER_EFF),
        289.4541680405839,
        "Bolt range",
    );
}

// --- 8. the label of the bundled models ---------------------------------------------------

/// How close the bundled models' unadjusted figures come to FASTSim's [-].
const LABEL_REL_TOL: f64 = 0.02;

fn bundled_label(name: &str) -> label::Label {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("models/{name}.ron"));
    label::label_file(&path, &LabelOptions::default()).expect("the label is computed")
}

fn within(got: Option<f64>, want: f64, what: &str) {
    let got = got.unwrap_or_else(|| panic!("{what} present"));
    let rel = (got - want).abs() / want;
    assert!(rel <= LABEL_REL_TOL, "{what}: {got}, FASTSim {want}");
}

fn assert_every_key(l: &label::Label) -> serde_json::Value {
    let j = l.to_json();
    for k in LABEL_KEYS {
        assert!(j.get(k).is_some(), "{k} in the label of {}", l.topology);
    }
    j
}

#[test]
fn the_bolt_label_matches_fastsim_and_has_no_mpgge() {
    let l = bundled_label("bev_bolt");
    assert_eq!(l.model_year, 2020);
    within(
        l.get("lab_udds_kwh_per_mi"),
        0.14326857885482022,
        "lab_udds_kwh_per_mi",
    );
    within(
        l.get("lab_hwy_kwh_per_mi"),
        0.17958453890428813,
        "lab_hwy_kwh_per_mi",
    );
    within(
        l.get("adj_comb_kwh_per_mi"),
        0.2651341542808651,
        "adj_comb_kwh_per_mi",
    );
    within(
        l.get("net_range_miles"),
        289.4541680405839,
        "net_range_miles",
    );
    let j = assert_every_key(&l);
    for k in ["lab_udds_mpgge", "adj_comb_mpgge", "lab_comb_l_per_100km"] {
        assert!(j[k].is_null(), "{k} of a BEV: {}", j[k]);
    }
    assert!(j["net_accel_s"].as_f64().is_some_and(|t| t > 0.0));
}

#[test]
fn the_fusion_label_matches_fastsim_and_has_no_kwh_per_mile() {
    let l = bundled_label("conv_fusion");
    assert_eq!((l.model_year, l.model_year_assumed), (2012, false));
    within(l.get("lab_udds_mpgge"), 34.38295860862281, "lab_udds_mpgge");
    within(l.get("lab_hwy_mpgge"), 46.984076850943616, "lab_hwy_mpgge");
    within(
        l.get("adj_comb_mpgge"),
        29.246071753849897,
        "adj_comb_mpgge",
    );
    within(
        l.get("net_range_miles"),
        511.34772231399114,
        "net_range_miles",
    );
    let j = assert_every_key(&l);
    for k in [
        "lab_udds_kwh_per_mi",
        "adj_comb_kwh_per_mi",
        "lab_comb_wh_per_km",
    ] {
        assert!(j[k].is_null(), "{k} of a fuelled car: {}", j[k]);
    }
}

//! Composed powertrains (docs/MODELS.md, "Composing your own powertrain"): the Splitter, the
//! DcBus with its sharing rules, the DcDc, and the kernel's port-arity checks.
//!
//! Every variant is built from the bundled RON files (read with `include_str!`, so the tests do
//! not depend on the working directory) by string replacement, or from
//! `tests/data/composition/`. The physics checks compare two cars that should do the same
//! thing at the wheels and assert the energy identities between them; the refusal checks build
//! wrong compositions and assert the error names the couplings (through the library and
//! through `evdevs check`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use evdevs::block_ports;
use evdevs::cycle::DriveCycle;
use evdevs::devs::{Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use evdevs::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe};
use evdevs::powertrain::signal::POWER_W;
use evdevs::powertrain::{Ledger, Msg};
use evdevs::report::summary::PackSummary;
use evdevs::run::{run, RunOptions, RunResult};
use evdevs::topology::{self, LoadOptions, Registry};

const BEV_AWD: &str = include_str!("../models/bev_awd.ron");
const BEV_BOLT: &str = include_str!("../models/bev_bolt.ron");
const BEV_TWO_PACK: &str = include_str!("../models/bev_two_pack.ron");
const ONE_PACK: &str = include_str!("data/composition/one_pack.ron");

/// Largest accepted `energy_balance_rel_error` of every run here. With the 1 s-lookahead
/// Driver at `kp: 0.5` (issue 16) the two-pack and AWD variants close to 1.4e-9 … 4.6e-9 on
/// UDDS (at `kp: 1` to ~1e-13): the Wheels integrate the kinetic energy at rtol 1e-6 and the
/// gain moves where the re-plans fall. tests/models.rs holds every model to 1e-6.
const BALANCE_TOL: f64 = 1e-8;
/// bev_awd (Fixed 50/50, two 100 kW machines) vs one 200 kW machine on both axles: relative
/// Wh/km difference (measured ~4e-5 on UDDS, 0 on HWFET).
const AWD_EQUIV_REL_TOL: f64 = 5e-3;
/// How much worse the Optimal split may follow the trace than the 50/50 one \[m/s\].
const OPTIMAL_TRACE_MISS_TOL_MPS: f64 = 0.05;
/// Energy identities between two runs that do the same thing at the wheels, relative to the
/// chemical energy of the run \[-\].
const IDENTITY_REL_TOL: f64 = 1e-6;
/// Bus-side (wheels-side) Wh/km of the two-pack car vs the one-pack car, relative.
const WHEELS_SIDE_REL_TOL: f64 = 1e-3;
/// Ratios of energies (or of powers) that a sharing rule makes exact at every instant.
const SHARE_RATIO_REL_TOL: f64 = 1e-6;
/// Rows of the series whose bus shares are below this are not used for ratios \[W\].
const SHARE_MIN_W: f64 = 100.0;
/// Absolute slack on "never exceeds the limit" \[W\].
const LIMIT_SLACK_W: f64 = 1e-6;
/// Priority sharing: the main pack's peak must come this close to its 30 kW limit \[W\].
const MAIN_AT_LIMIT_W: f64 = 1.0;
/// Priority sharing: the boost pack's |DC energy| over the main pack's, at most (measured
/// ~0.02: it takes the peaks and the strong regeneration, net slightly charged).
const PRIORITY_BOOST_FRACTION_MAX: f64 = 0.1;
/// The bus books what it does not pass on; 0 to rounding \[J\].
const BUS_RESIDUAL_TOL_J: f64 = 1e-3;
/// Summing loads: the battery's extra DC energy vs the extra load's energy, relative.
const SUM_REL_TOL: f64 = 1e-6;

const CYCLES: [&str; 2] = ["udds", "hwfet"];

// ---------------------------------------------------------------------------------------------
// Helpers.

/// `text` with `from` replaced by `to` (`n` = how many occurrences must exist and are replaced).
fn replace_n(text: &str, from: &str, to: &str, n: usize) -> String {
    let found = text.matches(from).count();
    assert_eq!(
        found, n,
        "expected {n} occurrence(s) of {from:?}, found {found}"
    );
    text.replace(from, to)
}

fn replace(text: &str, from: &str, to: &str) -> String {
    replace_n(text, from, to, 1)
}

/// Every `efficiency: CRateTemperature((...))` battery table replaced by `Constant(eta)`.
fn constant_battery_efficiency(text: &str, eta: &str) -> String {
    const START: &str = "efficiency: CRateTemperature((";
    const END: &str = "\n                )),";
    let mut out = String::new();
    let mut rest = text;
    let mut n = 0;
    while let Some(i) = rest.find(START) {
        out.push_str(&rest[..i]);
        let after = &rest[i..];
        let j = after.find(END).expect("the table's end");
        out.push_str(&format!("efficiency: Constant({eta}),"));
        rest = &after[j + END.len()..];
        n += 1;
    }
    out.push_str(rest);
    assert!(n > 0, "no CRateTemperature table");
    out
}

fn opts(cycle: &str, registry: Registry) -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled(cycle).expect("bundled cycle")),
        registry,
        ..LoadOptions::default()
    }
}

/// Loads `text` (named `name` in messages) with `registry` over `cycle`.
fn load_with(
    text: &str,
    name: &str,
    cycle: &str,
    registry: Registry,
) -> Result<topology::Model, topology::TopologyError> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/composition")
        .join(format!("{name}.ron"));
    let file = topology::parse_str_with(text, &path, &registry)?;
    topology::build(file, &path, &opts(cycle, registry))
}

fn load(text: &str, name: &str, cycle: &str) -> Result<topology::Model, topology::TopologyError> {
    load_with(text, name, cycle, Registry::builtin())
}

fn run_with(text: &str, name: &str, cycle: &str, registry: Registry) -> RunResult {
    let mut model =
        load_with(text, name, cycle, registry).unwrap_or_else(|e| panic!("{name} loads: {e}"));
    let r = run(&mut model, &RunOptions::default())
        .unwrap_or_else(|e| panic!("{name} runs {cycle}: {e}"));
    let err = r.summary.energy_balance_rel_error;
    assert!(
        err <= BALANCE_TOL,
        "{name} {cycle}: ledger does not close: {err:e}"
    );
    eprintln!(
        "{name} {cycle}: {:.6} Wh/km, {:.6} km, balance {err:e}, trace miss {:.4} m/s, \
         unserved {:e} J, dcdc_loss {:e} J, bus_residual {:e} J",
        r.summary.battery_wh_per_km,
        r.summary.distance_km,
        r.summary.max_trace_miss_mps,
        r.ledger.unserved,
        r.ledger.dcdc_loss,
        r.ledger.bus_residual,
    );
    r
}

fn run_text(text: &str, name: &str, cycle: &str) -> RunResult {
    run_with(text, name, cycle, Registry::builtin())
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(f64::MIN_POSITIVE)
}

/// The pack whose model path ends in `.{name}`.
fn pack<'a>(r: &'a RunResult, name: &str) -> &'a PackSummary {
    let suffix = format!(".{name}");
    r.summary
        .packs
        .iter()
        .find(|p| p.name.ends_with(&suffix))
        .unwrap_or_else(|| panic!("no pack {name} in {:?}", r.summary.packs))
}

fn column(r: &RunResult, name: &str) -> Vec<f64> {
    r.series
        .column(name)
        .unwrap_or_else(|| panic!("no series column {name}"))
}

const J_PER_KWH: f64 = 3.6e6;

// ---------------------------------------------------------------------------------------------
// Variants.

/// The Bolt with ONE 200 kW machine (the Bolt's map) driving both axles, the Wheels at
/// bev_awd's tolerances: what bev_awd's two 100 kW machines at 50/50 should equal.
fn single_200kw_awd() -> String {
    let t = replace(BEV_BOLT, "max_power_w: 149139.974", "max_power_w: 200000.0");
    let t = replace(
        &t,
        "drive_axle_weight_frac: 0.59",
        "drive_axle_weight_frac: 1.0",
    );
    let t = replace(&t, "drive: FWD", "drive: AWD");
    replace(&t, "method: Rk4,", "method: Rk45(rtol: 1e-9, atol: 1e-9),")
}

fn awd_optimal() -> String {
    replace(BEV_AWD, "rule: Fixed(front_share: 0.5)", "rule: Optimal()")
}

/// bev_two_pack with `sharing` and, if `raise`, the main pack's limits at 165 kW both ways.
fn two_pack(sharing: &str, raise: bool) -> String {
    let mut t = replace(
        BEV_TWO_PACK,
        "sharing: Priority",
        &format!("sharing: {sharing}"),
    );
    if raise {
        t = replace(
            &t,
            "max_discharge_power_w: Some(30000.0),",
            "max_discharge_power_w: Some(165000.0),",
        );
        t = replace(
            &t,
            "max_charge_power_w: Some(15000.0),",
            "max_charge_power_w: Some(165000.0),",
        );
    }
    t
}

// ---------------------------------------------------------------------------------------------
// 1. AWD equivalence.

#[test]
fn awd_fixed_half_split_equals_one_machine_of_twice_the_power() {
    let single = single_200kw_awd();
    for cycle in CYCLES {
        let awd = run_text(BEV_AWD, "bev_awd", cycle);
        let one = run_text(&single, "single_200kw_awd", cycle);
        let (a, b) = (awd.summary.battery_wh_per_km, one.summary.battery_wh_per_km);
        assert!(a > 0.0 && b > 0.0, "{cycle}: {a} / {b} Wh/km");
        let d = rel(a, b);
        eprintln!("{cycle}: bev_awd {a:.6} vs single 200 kW {b:.6} Wh/km: {d:e}");
        assert!(
            d <= AWD_EQUIV_REL_TOL,
            "{cycle}: bev_awd {a} Wh/km vs one 200 kW machine {b} Wh/km ({d:e})"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 2. The optimal split draws less.

#[test]
fn optimal_split_uses_less_energy_than_half_and_half() {
    let optimal = awd_optimal();
    for cycle in CYCLES {
        let fixed = run_text(BEV_AWD, "bev_awd", cycle);
        let opt = run_text(&optimal, "bev_awd_optimal", cycle);
        let (f, o) = (
            fixed.summary.battery_wh_per_km,
            opt.summary.battery_wh_per_km,
        );
        eprintln!(
            "{cycle}: Fixed 50/50 {f:.6} Wh/km, Optimal {o:.6} Wh/km ({:+.3} %)",
            100.0 * (o - f) / f
        );
        assert!(
            o > 0.0 && o < f,
            "{cycle}: Optimal {o} Wh/km vs 50/50 {f} Wh/km"
        );
        let (mf, mo) = (
            fixed.summary.max_trace_miss_mps,
            opt.summary.max_trace_miss_mps,
        );
        assert!(
            mo <= mf + OPTIMAL_TRACE_MISS_TOL_MPS,
            "{cycle}: trace miss Optimal {mo} m/s vs 50/50 {mf} m/s"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 3. Two packs vs one.

/// `(Σ chem two) − chem one = (Σ loss two − loss one) + dcdc_loss`, both vehicles doing the
/// same at the wheels; returns (chemical difference, dcdc_loss) \[J\].
fn two_pack_identity(two_text: &str, one_text: &str, cycle: &str) -> (f64, f64) {
    let two = run_text(two_text, "two_pack", cycle);
    let one = run_text(one_text, "one_pack", cycle);
    assert_eq!(two.summary.packs.len(), 2, "{:?}", two.summary.packs);
    assert_eq!(one.summary.packs.len(), 1, "{:?}", one.summary.packs);
    for r in [&two, &one] {
        assert!(
            r.ledger.unserved.abs() <= BUS_RESIDUAL_TOL_J,
            "{cycle}: unserved {} J (a limit binds: the cars differ)",
            r.ledger.unserved
        );
        assert!(
            r.ledger.bus_residual.abs() <= BUS_RESIDUAL_TOL_J,
            "{cycle}: bus_residual {} J",
            r.ledger.bus_residual
        );
    }
    let (main, boost, single) = (
        pack(&two, "main"),
        pack(&two, "boost"),
        pack(&one, "battery"),
    );
    let chem_two = (main.chemical_kwh + boost.chemical_kwh) * J_PER_KWH;
    let chem_one = single.chemical_kwh * J_PER_KWH;
    let loss_two = (main.loss_kwh + boost.loss_kwh) * J_PER_KWH;
    let loss_one = single.loss_kwh * J_PER_KWH;
    // The packs' sums agree with the ledger.
    assert!(rel(chem_two, two.ledger.battery_chemical_out) <= IDENTITY_REL_TOL);
    assert!(rel(loss_two, two.ledger.battery_loss) <= IDENTITY_REL_TOL);
    assert!(rel(chem_one, one.ledger.battery_chemical_out) <= IDENTITY_REL_TOL);
    let dcdc = two.ledger.dcdc_loss;
    assert!(dcdc > 0.0, "{cycle}: the DC/DC loses something: {dcdc} J");
    assert!(
        rel(dcdc, two.summary.energy_kwh["dcdc_loss"] * J_PER_KWH) <= IDENTITY_REL_TOL,
        "summary dcdc_loss = ledger's"
    );
    assert_eq!(one.ledger.dcdc_loss, 0.0);
    let lhs = chem_two - chem_one;
    let rhs = (loss_two - loss_one) + dcdc;
    let tol = IDENTITY_REL_TOL * chem_one.abs();
    eprintln!(
        "{cycle}: chem two − one = {lhs:.3} J, (loss two − one) + dcdc_loss = {rhs:.3} J \
         (dcdc_loss {dcdc:.3} J, loss two {loss_two:.3} J, one {loss_one:.3} J)"
    );
    assert!(
        (lhs - rhs).abs() <= tol,
        "{cycle}: Σchem two − chem one = {lhs} J, but (Σloss two − loss one) + dcdc_loss = {rhs} J"
    );
    // Bus side (what the wheels and the aux take): the packs' DC energy less the DC/DC loss.
    let bus_two = (main.dc_energy_kwh + boost.dc_energy_kwh) * J_PER_KWH - dcdc;
    let bus_one = single.dc_energy_kwh * J_PER_KWH;
    assert!(
        rel(two.summary.distance_km, one.summary.distance_km) <= WHEELS_SIDE_REL_TOL,
        "{cycle}: distances {} / {} km",
        two.summary.distance_km,
        one.summary.distance_km
    );
    let whpk_two = bus_two / 3600.0 / two.summary.distance_km;
    let whpk_one = bus_one / 3600.0 / one.summary.distance_km;
    eprintln!(
        "{cycle}: bus-side Wh/km two packs {whpk_two:.6}, one pack {whpk_one:.6}; \
         battery Wh/km two {:.6}, one {:.6}",
        two.summary.battery_wh_per_km, one.summary.battery_wh_per_km
    );
    assert!(
        rel(whpk_two, whpk_one) <= WHEELS_SIDE_REL_TOL,
        "{cycle}: bus-side Wh/km two packs {whpk_two} vs one {whpk_one}"
    );
    (lhs, dcdc)
}

#[test]
fn two_packs_differ_from_one_by_their_losses_and_the_dcdc() {
    for cycle in CYCLES {
        two_pack_identity(BEV_TWO_PACK, ONE_PACK, cycle);
    }
}

#[test]
fn two_lossless_packs_differ_from_one_by_the_dcdc_loss_alone() {
    let two = constant_battery_efficiency(BEV_TWO_PACK, "1.0");
    let one = constant_battery_efficiency(ONE_PACK, "1.0");
    for cycle in CYCLES {
        let (diff, dcdc) = two_pack_identity(&two, &one, cycle);
        assert!(
            (diff - dcdc).abs() <= IDENTITY_REL_TOL * dcdc.abs().max(1.0),
            "{cycle}: lossless packs: chemical difference {diff} J vs dcdc_loss {dcdc} J"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 4. Sharing rules.

/// Bus-side energy of the boost terminal: the pack's DC energy less the DC/DC's loss \[kWh\].
fn boost_bus_kwh(r: &RunResult) -> f64 {
    pack(r, "boost").dc_energy_kwh - r.ledger.dcdc_loss / J_PER_KWH
}

/// Every row with both shares above [`SHARE_MIN_W`] has `share0/share1` = `want` (discharging)
/// or `want_charge` (charging); returns the number of rows checked.
fn check_share_ratios(r: &RunResult, what: &str, want: f64, want_charge: f64) -> usize {
    let (s0, s1) = (column(r, "bus.share0_w"), column(r, "bus.share1_w"));
    let mut n = 0;
    for (i, (&a, &b)) in s0.iter().zip(&s1).enumerate() {
        if a.abs() < SHARE_MIN_W || b.abs() < SHARE_MIN_W {
            continue;
        }
        let w = if a > 0.0 { want } else { want_charge };
        assert!(
            rel(a / b, w) <= SHARE_RATIO_REL_TOL,
            "{what}: row {i}: shares {a} W / {b} W = {}, want {w}",
            a / b
        );
        n += 1;
    }
    n
}

#[test]
fn capacity_sharing_divides_the_bus_energy_by_capacity() {
    let text = two_pack("Capacity", true);
    for cycle in CYCLES {
        let r = run_text(&text, "two_pack_capacity", cycle);
        assert!(
            r.ledger.unserved.abs() <= BUS_RESIDUAL_TOL_J,
            "nothing saturates"
        );
        let main = pack(&r, "main").dc_energy_kwh;
        let boost_bus = boost_bus_kwh(&r);
        let ratio = main / boost_bus;
        eprintln!(
            "{cycle}: Capacity: main {main:.6} kWh, boost (bus side) {boost_bus:.6} kWh, \
             ratio {ratio:.9}; SOC main {:.6} boost {:.6}",
            pack(&r, "main").soc_final,
            pack(&r, "boost").soc_final
        );
        // The shares are 56:10 at every instant, so their integrals are too.
        assert!(
            rel(ratio, 5.6) <= SHARE_RATIO_REL_TOL,
            "{cycle}: main/boost bus-side energy {ratio}, want 56/10"
        );
        let rows = check_share_ratios(&r, cycle, 5.6, 5.6);
        assert!(rows > 100, "{cycle}: only {rows} rows with both shares");
    }
}

#[test]
fn priority_sharing_keeps_the_main_pack_within_its_limits() {
    for cycle in CYCLES {
        let r = run_text(BEV_TWO_PACK, "bev_two_pack", cycle);
        let main = pack(&r, "main");
        let boost = pack(&r, "boost");
        let frac = boost.dc_energy_kwh.abs() / main.dc_energy_kwh;
        eprintln!(
            "{cycle}: Priority: main {:.6} kWh, boost {:.6} kWh ({frac:.4}); SOC main {:.6} \
             boost {:.6}",
            main.dc_energy_kwh, boost.dc_energy_kwh, main.soc_final, boost.soc_final
        );
        assert!(main.dc_energy_kwh > 0.0);
        assert!(
            frac <= PRIORITY_BOOST_FRACTION_MAX,
            "{cycle}: boost DC energy {} kWh vs main {} kWh",
            boost.dc_energy_kwh,
            main.dc_energy_kwh
        );
        let p = column(&r, "main.power_w");
        let (max, min) = p
            .iter()
            .fold((f64::MIN, f64::MAX), |(a, b), &x| (a.max(x), b.min(x)));
        eprintln!("{cycle}: main.power_w in [{min:.1}, {max:.1}] W");
        assert!(
            max <= 30_000.0 + LIMIT_SLACK_W,
            "{cycle}: main pack delivers {max} W > its 30 kW limit"
        );
        assert!(
            min >= -15_000.0 - LIMIT_SLACK_W,
            "{cycle}: main pack takes {min} W beyond its 15 kW charge limit"
        );
        // The main pack is used up to its limit: the boost pack takes only the peaks.
        assert!(
            max >= 30_000.0 - MAIN_AT_LIMIT_W,
            "{cycle}: main peak {max} W: never at its limit"
        );
    }
}

#[test]
fn power_limit_sharing_divides_in_proportion_to_the_limits() {
    // Bundled limits: the main pack 30 kW out / 15 kW in, the boost pack's terminal 120 kW
    // both ways (its DC/DC's rating; the pack's 165 kW converted is larger).
    let bundled = two_pack("PowerLimit", false);
    // Raised: the main pack 165 kW both ways, so 165:120 whichever way the power flows and
    // the energies follow the same ratio.
    let raised = two_pack("PowerLimit", true);
    for cycle in CYCLES {
        let r = run_text(&bundled, "two_pack_power_limit", cycle);
        let rows = check_share_ratios(&r, cycle, 30.0 / 120.0, 15.0 / 120.0);
        assert!(rows > 100, "{cycle}: only {rows} rows with both shares");
        let r = run_text(&raised, "two_pack_power_limit_raised", cycle);
        let ratio = pack(&r, "main").dc_energy_kwh / boost_bus_kwh(&r);
        eprintln!("{cycle}: PowerLimit (raised): main / boost bus-side energy {ratio:.9}");
        assert!(
            rel(ratio, 165.0 / 120.0) <= SHARE_RATIO_REL_TOL,
            "{cycle}: main/boost bus-side energy {ratio}, want 165/120"
        );
    }
}

// ---------------------------------------------------------------------------------------------
// 5. Wrong compositions are refused at load time.

/// A wrong composition: its name, the RON text, and what the error must mention.
struct Wrong {
    name: &'static str,
    text: String,
    mentions: Vec<&'static str>,
}

/// bev_awd with both inverters coupled straight into `battery.load_w` (no bus in between).
fn awd_without_bus() -> Wrong {
    let t = replace(
        BEV_AWD,
        r#"("inverter_front.dc_w", "bus.load_w"),"#,
        r#"("inverter_front.dc_w", "battery.load_w"),"#,
    );
    let t = replace(
        &t,
        r#"("inverter_rear.dc_w", "bus.load_w"),"#,
        r#"("inverter_rear.dc_w", "battery.load_w"),"#,
    );
    let t = replace(&t, r#"("bus.battery_w", "battery.load_w"),"#, "");
    Wrong {
        name: "awd_no_bus",
        text: t,
        mentions: vec![
            "battery.load_w takes one source",
            "`inverter_front.dc_w -> battery.load_w`",
            "`inverter_rear.dc_w -> battery.load_w`",
        ],
    }
}

/// The Bolt's battery component, renamed.
fn bolt_battery_named(name: &str) -> String {
    let start = BEV_BOLT.find(r#"        ("battery", Battery(("#).unwrap();
    let end = start
        + BEV_BOLT[start..]
            .find(r#"        ("wheels", Wheels(("#)
            .unwrap();
    BEV_BOLT[start..end].replacen(r#"("battery""#, &format!("(\"{name}\""), 1)
}

/// The Bolt with a second pack `battery2` and `inverter.dc_w` coupled into both packs.
fn bolt_two_receivers() -> Wrong {
    let t = replace(
        BEV_BOLT,
        r#"        ("wheels", Wheels(("#,
        &format!(
            "{}        (\"wheels\", Wheels((",
            bolt_battery_named("battery2")
        ),
    );
    let t = replace(
        &t,
        r#"("inverter.dc_w", "battery.load_w"),"#,
        r#"("inverter.dc_w", "battery.load_w"), ("inverter.dc_w", "battery2.load_w"),"#,
    );
    Wrong {
        name: "bolt_two_receivers",
        text: t,
        mentions: vec![
            "inverter.dc_w carries a flow and takes one receiver",
            "`inverter.dc_w -> battery.load_w`",
            "`inverter.dc_w -> battery2.load_w`",
        ],
    }
}

/// bev_awd without its Splitter, the Controller's request fanned out to both machines.
fn awd_request_fanned_out() -> Wrong {
    let s = BEV_AWD.find(r#"        ("split", Splitter(("#).unwrap();
    let e = s + BEV_AWD[s..].find('\n').unwrap() + 1;
    let t = format!("{}{}", &BEV_AWD[..s], &BEV_AWD[e..]);
    let t = replace(
        &t,
        r#"("controller.motor_w", "split.request_w"),"#,
        r#"("controller.motor_w", "motor_front.request_w"), ("controller.motor_w", "motor_rear.request_w"),"#,
    );
    let t = replace(&t, r#"("wheels.speed_mps", "split.speed_mps"),"#, "");
    let t = replace(&t, r#"("split.front_w", "motor_front.request_w"),"#, "");
    let t = replace(&t, r#"("split.rear_w", "motor_rear.request_w"),"#, "");
    Wrong {
        name: "awd_fan_out",
        text: t,
        mentions: vec![
            "controller.motor_w carries a flow and takes one receiver",
            "`controller.motor_w -> motor_front.request_w`",
            "`controller.motor_w -> motor_rear.request_w`",
        ],
    }
}

/// bev_awd with its two inverters in an inline sub-topology `dc` whose one output `dc_w`
/// both feed, coupled to `battery.load_w`: two atomic sources through one coupled port.
fn awd_sources_hidden_in_a_sub() -> Wrong {
    let t = replace(
        BEV_AWD,
        r#"        ("inverter_front", Inverter((efficiency: 1.0))),
        ("inverter_rear", Inverter((efficiency: 1.0))),
"#,
        r#"        ("dc", Sub(Inline((
            name: "dc",
            inputs: [(name: "front_ac_w", kind: "power_w"), (name: "rear_ac_w", kind: "power_w")],
            outputs: [(name: "dc_w", kind: "power_w")],
            components: [
                ("inverter_front", Inverter((efficiency: 1.0))),
                ("inverter_rear", Inverter((efficiency: 1.0))),
            ],
            couplings: [
                ("front_ac_w", "inverter_front.ac_w"),
                ("rear_ac_w", "inverter_rear.ac_w"),
                ("inverter_front.dc_w", "dc_w"),
                ("inverter_rear.dc_w", "dc_w"),
            ],
        )))),
"#,
    );
    let t = replace(
        &t,
        r#"("motor_front.elec_w", "inverter_front.ac_w"),"#,
        r#"("motor_front.elec_w", "dc.front_ac_w"),"#,
    );
    let t = replace(
        &t,
        r#"("motor_rear.elec_w", "inverter_rear.ac_w"),"#,
        r#"("motor_rear.elec_w", "dc.rear_ac_w"),"#,
    );
    let t = replace(
        &t,
        r#"("inverter_front.dc_w", "bus.load_w"),"#,
        r#"("dc.dc_w", "battery.load_w"),"#,
    );
    let t = replace(&t, r#"("inverter_rear.dc_w", "bus.load_w"),"#, "");
    let t = replace(&t, r#"("bus.battery_w", "battery.load_w"),"#, "");
    Wrong {
        name: "awd_sub_sources",
        text: t,
        mentions: vec![
            "battery.load_w takes one source",
            "dc.inverter_front.dc_w",
            "dc.inverter_rear.dc_w",
        ],
    }
}

/// The Bolt with both packs in an inline sub-topology `packs` whose input `load_w` feeds
/// both: one flow, two receivers behind a coupled port.
fn bolt_receivers_hidden_in_a_sub() -> Wrong {
    let battery = bolt_battery_named("battery");
    let battery2 = bolt_battery_named("battery2");
    let sub = format!(
        r#"        ("packs", Sub(Inline((
            name: "packs",
            inputs: [(name: "load_w", kind: "power_w")],
            outputs: [
                (name: "soc", kind: "soc"),
                (name: "max_discharge_w", kind: "power_w"),
                (name: "max_charge_w", kind: "power_w"),
            ],
            components: [
{battery}{battery2}            ],
            couplings: [
                ("load_w", "battery.load_w"),
                ("load_w", "battery2.load_w"),
                ("battery.soc", "soc"),
                ("battery.max_discharge_w", "max_discharge_w"),
                ("battery.max_charge_w", "max_charge_w"),
            ],
        )))),
"#
    );
    let t = replace(BEV_BOLT, &battery, &sub);
    let t = replace(
        &t,
        r#"("inverter.dc_w", "battery.load_w"),"#,
        r#"("inverter.dc_w", "packs.load_w"),"#,
    );
    let t = replace(
        &t,
        r#"("battery.soc", "controller.soc"),"#,
        r#"("packs.soc", "controller.soc"),"#,
    );
    let t = replace(
        &t,
        r#"("battery.max_discharge_w", "controller.max_discharge_w"),"#,
        r#"("packs.max_discharge_w", "controller.max_discharge_w"),"#,
    );
    let t = replace(
        &t,
        r#"("battery.max_charge_w", "controller.max_charge_w"),"#,
        r#"("packs.max_charge_w", "controller.max_charge_w"),"#,
    );
    Wrong {
        name: "bolt_sub_receivers",
        text: t,
        mentions: vec![
            "inverter.dc_w carries a flow and takes one receiver",
            "packs.battery.load_w",
            "packs.battery2.load_w",
        ],
    }
}

fn bus_unknown_pack() -> Wrong {
    Wrong {
        name: "bus_unknown_pack",
        text: replace(
            BEV_TWO_PACK,
            r#"packs: ["main", "boost"]"#,
            r#"packs: ["main", "bost"]"#,
        ),
        mentions: vec!["bus", "\"bost\"", "not a Battery", "main, boost"],
    }
}

fn splitter_unknown_motor() -> Wrong {
    Wrong {
        name: "splitter_unknown_motor",
        text: replace(BEV_AWD, r#"rear: "motor_rear""#, r#"rear: "motor_back""#),
        mentions: vec![
            "split",
            "\"motor_back\"",
            "not a Motor",
            "motor_front, motor_rear",
        ],
    }
}

fn bus_duplicate_pack() -> Wrong {
    Wrong {
        name: "bus_duplicate_pack",
        text: replace(
            BEV_TWO_PACK,
            r#"packs: ["main", "boost"]"#,
            r#"packs: ["main", "main"]"#,
        ),
        mentions: vec!["bus", "\"main\" is listed twice"],
    }
}

fn bus_no_packs() -> Wrong {
    Wrong {
        name: "bus_no_packs",
        text: replace(BEV_TWO_PACK, r#"packs: ["main", "boost"]"#, "packs: []"),
        mentions: vec!["bus", "at least one pack"],
    }
}

fn wrong_compositions() -> Vec<Wrong> {
    vec![
        awd_without_bus(),
        bolt_two_receivers(),
        awd_request_fanned_out(),
        awd_sources_hidden_in_a_sub(),
        bolt_receivers_hidden_in_a_sub(),
        bus_unknown_pack(),
        splitter_unknown_motor(),
        bus_duplicate_pack(),
        bus_no_packs(),
    ]
}

/// Loads `w` and returns the error's message (panics if it loads).
fn refusal(w: &Wrong) -> String {
    match load(&w.text, w.name, "udds") {
        Ok(_) => panic!("{}: loaded, but it should be refused", w.name),
        Err(e) => {
            eprintln!("{}: {e}", w.name);
            e.to_string()
        }
    }
}

fn assert_mentions(what: &str, msg: &str, mentions: &[&str]) {
    for m in mentions {
        assert!(
            msg.contains(m),
            "{what}: the error should mention {m:?}: {msg}"
        );
    }
}

#[test]
fn two_inverters_straight_into_one_pack_are_refused() {
    let w = awd_without_bus();
    let msg = refusal(&w);
    assert_mentions(w.name, &msg, &w.mentions);
    assert!(msg.contains("but 2 couplings feed it"), "{msg}");
}

#[test]
fn one_inverter_into_two_packs_is_refused() {
    let w = bolt_two_receivers();
    assert_mentions(w.name, &refusal(&w), &w.mentions);
}

#[test]
fn a_traction_request_fanned_out_to_two_motors_is_refused() {
    let w = awd_request_fanned_out();
    assert_mentions(w.name, &refusal(&w), &w.mentions);
}

#[test]
fn wrong_wiring_inside_an_inline_sub_topology_is_refused() {
    for w in [
        awd_sources_hidden_in_a_sub(),
        bolt_receivers_hidden_in_a_sub(),
    ] {
        assert_mentions(w.name, &refusal(&w), &w.mentions);
    }
}

#[test]
fn a_bus_naming_a_missing_pack_is_refused_with_the_batteries_listed() {
    let w = bus_unknown_pack();
    assert_mentions(w.name, &refusal(&w), &w.mentions);
}

#[test]
fn a_splitter_naming_a_missing_motor_is_refused_with_the_motors_listed() {
    let w = splitter_unknown_motor();
    assert_mentions(w.name, &refusal(&w), &w.mentions);
}

#[test]
fn a_bus_with_a_duplicate_pack_or_no_pack_is_refused() {
    for w in [bus_duplicate_pack(), bus_no_packs()] {
        assert_mentions(w.name, &refusal(&w), &w.mentions);
    }
}

/// The wiring variants above are valid RON and otherwise complete: with the wrong coupling
/// undone they would load (guards against a test passing on an unrelated error).
#[test]
fn the_refusals_are_about_the_couplings_not_a_typo() {
    for w in wrong_compositions() {
        let msg = refusal(&w);
        assert!(
            !msg.contains("did you mean") && !msg.contains("is not connected"),
            "{}: refused for another reason: {msg}",
            w.name
        );
    }
    // The right compositions load.
    for (name, text) in [
        ("bev_awd", BEV_AWD.to_string()),
        ("bev_two_pack", BEV_TWO_PACK.to_string()),
        ("one_pack", ONE_PACK.to_string()),
        ("single_200kw_awd", single_200kw_awd()),
    ] {
        load(&text, name, "udds").unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

#[cfg(feature = "cli")]
mod cli {
    use super::*;
    use std::process::Command;

    #[test]
    fn evdevs_check_refuses_each_wrong_composition_naming_couplings_and_file() {
        let dir = tempfile::tempdir().unwrap();
        for w in wrong_compositions() {
            let file = dir.path().join(format!("{}.ron", w.name));
            std::fs::write(&file, &w.text).unwrap();
            let out = Command::new(env!("CARGO_BIN_EXE_evdevs"))
                .args(["check", file.to_str().unwrap(), "--cycle", "udds"])
                .env_remove("RUST_LOG")
                .output()
                .expect("the evdevs binary runs");
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(!out.status.success(), "{}: check succeeded: {err}", w.name);
            assert!(
                out.status.code().is_some(),
                "{}: killed by a signal",
                w.name
            );
            assert!(!err.contains("panicked"), "{}: panic: {err}", w.name);
            let fname = format!("{}.ron", w.name);
            assert!(
                err.contains(&fname),
                "{}: stderr should name {fname}: {err}",
                w.name
            );
            assert_mentions(w.name, &err, &w.mentions);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 6. A bus input sums its sources.

/// A constant load \[W\] from t = 0 on its `power_w` output, booked as `other_loss`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ConstLoadParams {
    power_w: f64,
}

struct ConstLoad {
    power_w: f64,
    emitted: bool,
}

block_ports!(ConstLoad {
    inputs: []
    outputs: [
        /// The load \[W\].
        POWER: "power_w", POWER_W;
    ]
});

impl Atomic for ConstLoad {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        if self.emitted {
            Duration::INFINITY
        } else {
            Duration::ZERO
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted = true;
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, _bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        out.send(Self::POWER, Msg::Value(self.power_w));
    }
}

impl Block for ConstLoad {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, t: Time, ledger: &mut Ledger) {
        ledger.other_loss += self.power_w * t.as_secs();
    }
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column("power_w", self.power_w);
    }
}

impl BlockType for ConstLoad {
    const NAME: &'static str = "ConstLoad";
    type Params = ConstLoadParams;
    fn build(p: &ConstLoadParams, _ctx: &BuildContext<'_>) -> Result<ConstLoad, BlockError> {
        Ok(ConstLoad {
            power_w: p.power_w,
            emitted: false,
        })
    }
}

const HEATER_W: f64 = 3000.0;
/// bev_awd's aux on the Battery (`aux_w: 250.0`), included in `battery.power_w` \[W\].
const PACK_AUX_W: f64 = 250.0;

#[test]
fn a_bus_sums_three_loads_on_load_w() {
    let mut reg = Registry::builtin();
    reg.register::<ConstLoad>().expect("a new name");
    let text = replace(
        BEV_AWD,
        r#"        ("bus", DcBus((packs: ["battery"]))),"#,
        &format!(
            "        (\"bus\", DcBus((packs: [\"battery\"]))),\n        (\"heater\", ConstLoad((power_w: {HEATER_W:?}))),"
        ),
    );
    let text = replace(
        &text,
        r#"("bus.battery_w", "battery.load_w"),"#,
        r#"("bus.battery_w", "battery.load_w"), ("heater.power_w", "bus.load_w"),"#,
    );
    for cycle in CYCLES {
        let with = run_with(&text, "bev_awd_heater", cycle, reg.clone());
        let without = run_text(BEV_AWD, "bev_awd", cycle);
        for r in [&with, &without] {
            assert!(
                r.ledger.bus_residual.abs() <= BUS_RESIDUAL_TOL_J,
                "{cycle}: bus_residual {} J",
                r.ledger.bus_residual
            );
            assert!(r.ledger.unserved.abs() <= BUS_RESIDUAL_TOL_J);
        }
        // Row by row: the bus's load is the three loads' sum, and the pack delivers it (and
        // its own 250 W aux: bev_awd keeps the Bolt's aux on the Battery).
        let (bus, front, rear, heater, batt) = (
            column(&with, "bus.load_w"),
            column(&with, "inverter_front.dc_w"),
            column(&with, "inverter_rear.dc_w"),
            column(&with, "heater.power_w"),
            column(&with, "battery.power_w"),
        );
        for i in 0..bus.len() {
            let sum = front[i] + rear[i] + heater[i];
            assert!(
                (bus[i] - sum).abs() <= 1e-6 * sum.abs().max(1.0),
                "{cycle}: row {i}: bus load {} W vs Σ loads {sum} W",
                bus[i]
            );
            assert!(
                (batt[i] - PACK_AUX_W - bus[i]).abs() <= 1e-6 * sum.abs().max(1.0),
                "{cycle}: row {i}: battery {} W − aux vs bus load {} W",
                batt[i],
                bus[i]
            );
        }
        // Over the run: the same drive with and without the heater, so the pack's extra DC
        // energy is the heater's.
        let duration = with.summary.duration_s;
        let heater_j = HEATER_W * duration;
        let extra_j = (pack(&with, "battery").dc_energy_kwh
            - pack(&without, "battery").dc_energy_kwh)
            * J_PER_KWH;
        eprintln!("{cycle}: extra DC energy {extra_j:.3} J, heater {heater_j:.3} J");
        assert!(
            rel(extra_j, heater_j) <= SUM_REL_TOL,
            "{cycle}: the pack delivers {extra_j} J more with the heater, the heater took {heater_j} J"
        );
        assert!(rel(with.ledger.other_loss, heater_j) <= SUM_REL_TOL);
    }
}

const SERIES_HYBRID: &str = include_str!("../models/series_hybrid.ron");

/// The series hybrid with its generator and inverter on a DcBus (the paper's Figure 1 drawn
/// literally) gives the same series, bit for bit, as the bundled model wired straight into
/// the battery's `load_w` and `source_w`: the bus adds zero-time messages, not arithmetic.
#[test]
fn the_series_hybrid_through_a_dc_bus_keeps_its_results_bit_for_bit() {
    let mut bus = replace(
        SERIES_HYBRID,
        "        (\"inverter\", Inverter((efficiency: 0.97))),",
        "        (\"inverter\", Inverter((efficiency: 0.97))),\n        (\"bus\", DcBus((packs: [\"battery\"]))),",
    );
    bus = replace(
        &bus,
        "        (\"inverter.dc_w\", \"battery.load_w\"),\n        (\"battery.soc\", \"controller.soc\"),\n        (\"battery.max_discharge_w\", \"controller.max_discharge_w\"),\n        (\"battery.max_charge_w\", \"controller.max_charge_w\"),",
        "        (\"inverter.dc_w\", \"bus.load_w\"),\n        (\"bus.battery_w\", \"battery.load_w\"),\n        (\"battery.soc\", \"bus.battery_soc\"),\n        (\"battery.max_discharge_w\", \"bus.battery_max_discharge_w\"),\n        (\"battery.max_charge_w\", \"bus.battery_max_charge_w\"),\n        (\"bus.soc\", \"controller.soc\"),\n        (\"bus.max_discharge_w\", \"controller.max_discharge_w\"),\n        (\"bus.max_charge_w\", \"controller.max_charge_w\"),",
    );
    bus = replace(
        &bus,
        "(\"generator.elec_w\", \"battery.source_w\"),",
        "(\"generator.elec_w\", \"bus.source_w\"),",
    );
    for cycle in CYCLES {
        let direct = run_text(SERIES_HYBRID, "series_hybrid", cycle);
        let via_bus = run_text(&bus, "series_bus", cycle);
        assert!(direct.summary.fuel_kg > 0.0, "the engine ran");
        for name in &direct.series.columns {
            let (Some(a), Some(b)) = (direct.series.column(name), via_bus.series.column(name))
            else {
                panic!("{cycle}: column {name} missing");
            };
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&a), bits(&b), "{cycle}: column {name} differs");
        }
        assert!(via_bus.ledger.bus_residual.abs() < BUS_RESIDUAL_TOL_J);
    }
}

/// Wrong wirings that type-check and used to run with exit 0 and a wrong answer (issue 10's
/// adversarial test): each is refused at load time, saying what is wrong.
#[test]
fn wirings_that_type_check_but_make_no_sense_are_refused() {
    let cases: [(&str, &str, &[&str]); 6] = [
        (
            "splitter_swapped",
            include_str!("data/composition/wiring/splitter_swapped.ron"),
            &[
                "front_w must be coupled to motor_front.request_w",
                "motor_rear.request_w",
            ],
        ),
        (
            "bus_terminal_swapped",
            include_str!("data/composition/wiring/bus_terminal_swapped.ron"),
            &["main_w must reach main.load_w", "boost.load_w"],
        ),
        (
            "bus_terminal_other_pack",
            include_str!("data/composition/wiring/bus_terminal_other_pack.ron"),
            &["battery_w must reach battery.load_w", "other.load_w"],
        ),
        (
            "dcdc_limits_other_pack",
            include_str!("data/composition/wiring/dcdc_limits_other_pack.ron"),
            &[
                "pack_max_discharge_w comes from main.max_discharge_w",
                "pack_w goes to boost",
            ],
        ),
        (
            "controller_reads_pack",
            include_str!("data/composition/wiring/controller_reads_pack.ron"),
            &[
                "main.max_discharge_w also goes to controller.max_discharge_w",
                "bus.max_discharge_w",
            ],
        ),
        (
            "any_kind_bypass",
            include_str!("data/composition/wiring/any_kind_bypass.ron"),
            &["`battery.soc -> battery.aux_w` joins a soc output to a power_w input"],
        ),
    ];
    for (name, text, fragments) in cases {
        let e = match load(text, name, "udds") {
            Ok(_) => panic!("{name}: loaded"),
            Err(e) => e.to_string(),
        };
        for f in fragments {
            assert!(e.contains(f), "{name}: {e}");
        }
        assert!(
            e.contains(&format!("{name}.ron")),
            "{name}: names the file: {e}"
        );
    }
}

/// A power flow coupled to nothing is refused: the inverter's DC power would vanish (the
/// battery's `load_w` is optional, so no required input catches it).
#[test]
fn a_flow_coupled_to_nothing_is_refused() {
    let text = replace(
        BEV_BOLT,
        "        (\"inverter.dc_w\", \"battery.load_w\"),\n",
        "",
    );
    let e = match load(&text, "no_dc", "udds") {
        Ok(_) => panic!("loaded"),
        Err(e) => e.to_string(),
    };
    assert!(
        e.contains("output dc_w") && e.contains("coupled to nothing"),
        "{e}"
    );
    assert!(e.contains("bev_bolt.inverter"), "{e}");
}

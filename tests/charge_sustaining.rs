//! Charge-sustaining runs (`run::run_charge_sustaining`, `evdevs run --charge-sustaining`):
//! every bundled hybrid on UDDS and HWFET, the reproduction of the last repetition by hand,
//! packs in sub-topologies, the refusals, and the CLI end to end.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use evdevs::cycle::DriveCycle;
use evdevs::powertrain::block::Quantity;
use evdevs::report::{Series, Summary};
use evdevs::run::{
    run, run_charge_sustaining, run_with_sink, RunOptions, Start, SustainError, SustainRule,
    Sustained, NOT_CHARGE_SUSTAINING, SOC_BALANCE_MAX_REPETITIONS, SOC_BALANCE_TOL,
};
use evdevs::topology::{self, LoadOptions, TopologyFile};

#[path = "regressions/support.rs"]
mod support;
use support::*;

const CYCLES: [&str; 2] = ["udds", "hwfet"];

/// A hybrid on which no start SOC balances the battery: the series hybrid with its former
/// thermostat band (engine on at 30 kW below 50 % SOC until 70 %) on UDDS, where a start SOC a
/// millionth higher makes the SOC touch 0.5 and recover by regeneration instead of crossing
/// it, which delays the last engine stint by 33 s and swings the balance from −2.8 % to
/// +3.7 % of the fuel energy. (The bundled model ends its stints at 60 %, and balances.)
const UNBALANCEABLE_BAND: [(&str, &str); 1] = [("controller.strategy.soc_high", "0.7")];

fn load(cycle: &str) -> LoadOptions {
    LoadOptions {
        cycle: Some(DriveCycle::bundled(cycle).unwrap()),
        ..LoadOptions::default()
    }
}

/// Every bundled model, with its parsed file.
fn bundled() -> Vec<(String, PathBuf, TopologyFile)> {
    let mut out: Vec<_> = std::fs::read_dir(repo("models"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            let file = topology::parse_file(&p).unwrap();
            (name, p, file)
        })
        .collect();
    out.sort_by(|a, b| a.0.cmp(&b.0));
    out
}

/// Whether each bundled model reports a SOC and fuel (from one run of each, not from its
/// block types), by model name.
fn reports(name: &str) -> (bool, bool) {
    static R: OnceLock<Vec<(String, (bool, bool))>> = OnceLock::new();
    let all = R.get_or_init(|| {
        bundled()
            .into_iter()
            .map(|(name, path, _)| {
                let mut m = topology::load(&path, &load("udds")).unwrap();
                let q = run(&mut m, &RunOptions::default()).unwrap().quantities;
                (name, (q.has(Quantity::Soc), q.has(Quantity::FuelUsed)))
            })
            .collect()
    });
    all.iter()
        .find(|(n, _)| n == name)
        .map(|(_, r)| *r)
        .unwrap()
}

fn sustain(
    file: &TopologyFile,
    path: &Path,
    cycle: &str,
    opts: &RunOptions,
    rule: &SustainRule,
) -> (Result<Sustained, SustainError>, Series) {
    let mut series = Series::default();
    let r = run_charge_sustaining(file, path, &load(cycle), opts, rule, &mut series, |_| {});
    (r, series)
}

/// The summary without what differs between two runs of the same model: the wall time and
/// the charge-sustaining entry.
fn comparable(s: &Summary) -> Summary {
    Summary {
        wall_s: 0.0,
        charge_sustaining: None,
        ..s.clone()
    }
}

/// The file run by hand with every pack's `initial_soc` set to where the last repetition
/// started (from the summary's packs, not from the repetition's overrides).
fn by_hand(file: &TopologyFile, path: &Path, cycle: &str, last: &Summary) -> (Summary, Series) {
    let overrides: Vec<(String, String)> = last
        .packs
        .iter()
        .map(|p| {
            let (_, within) = p.name.split_once('.').unwrap();
            (
                format!("{within}.initial_soc"),
                format!("{:?}", p.soc_initial),
            )
        })
        .collect();
    let mut m = topology::build_with_overrides(file, path, &load(cycle), &overrides).unwrap();
    let mut series = Series::default();
    let t = run_with_sink(&mut m, &RunOptions::default(), &mut series, |_| {}).unwrap();
    (t.summary, series)
}

#[test]
fn every_bundled_hybrid_balances_on_udds_and_hwfet_and_is_its_last_repetition_by_hand() {
    let mut hybrids = 0;
    for (name, path, file) in bundled() {
        if reports(&name) != (true, true) {
            continue;
        }
        hybrids += 1;
        for cycle in CYCLES {
            let (r, series) = sustain(
                &file,
                &path,
                cycle,
                &RunOptions::default(),
                &SustainRule::default(),
            );
            let s = r.unwrap_or_else(|e| panic!("{name} on {cycle}: {e}"));
            let last = s.repetitions.last().unwrap();
            assert!(s.converged, "{name} on {cycle}: {:?}", s.repetitions);
            assert!(s.repetitions.len() <= SOC_BALANCE_MAX_REPETITIONS);
            assert!(
                last.battery_to_fuel.abs() < SOC_BALANCE_TOL,
                "{name} {cycle}"
            );
            let summary = &s.totals.summary;
            let l = &s.totals.ledger;
            assert!(l.battery_chemical_out.abs() < SOC_BALANCE_TOL * l.fuel);
            assert!(summary.charge_sustaining.as_ref().unwrap().converged);
            let (hand, hand_series) = by_hand(&file, &path, cycle, summary);
            assert_eq!(comparable(&hand), comparable(summary), "{name} on {cycle}");
            assert_eq!(hand_series, series, "{name} on {cycle}: the series");
        }
    }
    assert!(hybrids >= 3, "{hybrids} hybrids among the bundled models");
}

/// The series hybrid with the 50–70 % band on UDDS, charge-sustaining with the result let
/// through.
fn series_hybrid_udds() -> &'static (Sustained, Series) {
    static R: OnceLock<(Sustained, Series)> = OnceLock::new();
    R.get_or_init(|| {
        let path = repo("models/series_hybrid.ron");
        let mut file = topology::parse_file(&path).unwrap();
        topology::apply_overrides(&mut file, &UNBALANCEABLE_BAND).unwrap();
        let opts = RunOptions {
            allow_unbalanced: true,
            ..RunOptions::default()
        };
        let (r, series) = sustain(&file, &path, "udds", &opts, &SustainRule::default());
        (r.unwrap(), series)
    })
}

#[test]
fn series_hybrid_on_udds_has_no_balancing_start_soc() {
    let (s, _) = series_hybrid_udds();
    let r = &s.repetitions;
    assert!(!s.converged);
    assert_eq!(r.len(), SOC_BALANCE_MAX_REPETITIONS);
    // FASTSim's iteration circles (0.55 → 0.64 → 0.51 → 0.63 …), then the bisection takes over.
    assert_eq!(r[1].start, Start::LastFinal);
    assert_eq!(r.last().unwrap().start, Start::Bisection);
    // It closes in on a jump: two starts within 1e-5 of SOC, of opposite balance, each more
    // than the tolerance away from 0.
    let charged = r.iter().filter(|x| x.battery_to_fuel < 0.0);
    let (mut gap, mut swing) = (f64::INFINITY, (0.0, 0.0));
    for a in charged {
        for b in r.iter().filter(|x| x.battery_to_fuel > 0.0) {
            let g = (a.soc_initial.unwrap() - b.soc_initial.unwrap()).abs();
            if g < gap {
                (gap, swing) = (g, (a.battery_to_fuel, b.battery_to_fuel));
            }
        }
    }
    assert!(gap < 1e-5, "closest starts of opposite balance {gap} apart");
    assert!(
        swing.0 < -SOC_BALANCE_TOL && swing.1 > SOC_BALANCE_TOL,
        "{swing:?}"
    );
}

#[test]
fn readme_series_hybrid_ended_9_soc_points_above_its_start() {
    // The defect as reported: one UDDS from the file's 0.55 ended near 0.64 (engine stints to
    // 70 %), so the README's fuel figure included the charging of the battery; and with that
    // band no start SOC balances. The bundled band (to 60 %) balances: the README's command
    // reports a repetition whose net battery energy is under 0.5 % of the fuel energy.
    let path = repo("models/series_hybrid.ron");
    let file = topology::parse_file(&path).unwrap();
    let (r, _) = sustain(
        &file,
        &path,
        "udds",
        &RunOptions::default(),
        &SustainRule::default(),
    );
    let s = r.expect("the README's series hybrid is charge-sustaining on UDDS");
    assert!(s.converged);
    let last = &s.totals.summary;
    let cs = last.charge_sustaining.as_ref().unwrap();
    assert!(
        cs.battery_to_fuel.abs() < SOC_BALANCE_TOL,
        "{}",
        cs.battery_to_fuel
    );
    let change = last.soc_final.unwrap() - last.soc_initial.unwrap();
    assert!(change.abs() < 0.01, "the SOC moves by {change}");
    assert!(last.warnings.is_empty(), "{:?}", last.warnings);
    // The former band: not balanced, an error that names the model and the cycle.
    let mut wide = file.clone();
    topology::apply_overrides(&mut wide, &UNBALANCEABLE_BAND).unwrap();
    let rule = SustainRule {
        max_repetitions: 3,
        ..SustainRule::default()
    };
    let (e, _) = sustain(&wide, &path, "udds", &RunOptions::default(), &rule);
    let e = e.unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, SustainError::NotConverged { .. }), "{msg}");
    for needle in ["series_hybrid on udds", "3 repetitions", "allow_unbalanced"] {
        assert!(msg.contains(needle), "{needle:?} not in {msg}");
    }
    // With allow_unbalanced it warns instead of passing the figure off.
    let (s, _) = series_hybrid_udds();
    let w = s
        .totals
        .summary
        .warnings
        .iter()
        .find(|w| w.code == NOT_CHARGE_SUSTAINING)
        .expect("a not_charge_sustaining warning");
    assert!(w.message.contains("jumps"), "{}", w.message);
}

#[test]
fn a_battery_electric_vehicle_is_refused_and_a_conventional_car_takes_one_repetition() {
    let mut seen = (0, 0);
    for (name, path, file) in bundled() {
        let (soc, fuel) = reports(&name);
        let (r, series) = sustain(
            &file,
            &path,
            "udds",
            &RunOptions::default(),
            &SustainRule::default(),
        );
        match (soc, fuel) {
            (true, false) => {
                seen.0 += 1;
                let e = r.unwrap_err();
                assert!(matches!(e, SustainError::NoFuel { .. }), "{name}: {e}");
                assert!(e.to_string().contains("fuel converter"), "{e}");
                assert!(series.is_empty(), "{name}: refused before it ran");
            }
            (false, true) => {
                seen.1 += 1;
                let s = r.unwrap();
                assert_eq!(s.repetitions.len(), 1, "{name}");
                assert!(s.converged);
                let cs = s.totals.summary.charge_sustaining.clone().unwrap();
                assert_eq!((cs.repetitions, cs.soc_start), (1, None));
                let mut m = topology::load(&path, &load("udds")).unwrap();
                let plain = run(&mut m, &RunOptions::default()).unwrap();
                assert_eq!(comparable(&plain.summary), comparable(&s.totals.summary));
                assert_eq!(plain.series, series);
            }
            _ => {}
        }
    }
    assert!(
        seen.0 >= 3 && seen.1 >= 1,
        "{seen:?} BEVs, conventional cars"
    );
}

#[test]
fn one_repetition_from_an_unbalanced_start_fails_unless_allowed() {
    let path = repo("models/hev_prius.ron");
    let file = topology::parse_file(&path).unwrap();
    let one = SustainRule {
        max_repetitions: 1,
        ..SustainRule::default()
    };
    let (e, _) = sustain(&file, &path, "udds", &RunOptions::default(), &one);
    let e = e.unwrap_err();
    let msg = e.to_string();
    let SustainError::NotConverged {
        repetitions,
        battery_to_fuel,
        sustained,
        ..
    } = e
    else {
        panic!("{msg}")
    };
    assert_eq!(repetitions, 1);
    assert!(battery_to_fuel.abs() >= SOC_BALANCE_TOL);
    assert!(
        msg.contains("hev_prius on udds") && msg.contains("1 repetitions"),
        "{msg}"
    );
    assert!(
        msg.contains(&format!("{:+.3} %", battery_to_fuel * 100.0)),
        "{msg}"
    );

    let allow = RunOptions {
        allow_unbalanced: true,
        ..RunOptions::default()
    };
    let (r, series) = sustain(&file, &path, "udds", &allow, &one);
    let s = r.unwrap();
    assert!(!s.converged);
    let codes: Vec<_> = s.totals.summary.warnings.iter().map(|w| w.code).collect();
    assert_eq!(codes, [NOT_CHARGE_SUSTAINING]);
    let cs = s.totals.summary.charge_sustaining.as_ref().unwrap();
    assert_eq!((cs.repetitions, cs.converged), (1, false));
    assert_eq!(cs.battery_to_fuel, battery_to_fuel);
    let no_wall = |s: &Summary| Summary {
        wall_s: 0.0,
        ..s.clone()
    };
    assert_eq!(
        no_wall(&s.totals.summary),
        no_wall(&sustained.totals.summary)
    );
    assert_eq!(series.len(), 1370, "finished: the last repetition's series");
}

/// `parallel_hybrid.ron` with its inline `edrive` sub-topology (which holds the battery) moved
/// to a file of its own in `dir`.
fn parallel_hybrid_with_edrive_file(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(repo("models/parallel_hybrid.ron")).unwrap();
    let open = "Sub(Inline(";
    let at = text.find(open).expect("an inline sub-topology");
    let inner = at + open.len();
    let mut depth = 0;
    let end = text[inner..]
        .char_indices()
        .find_map(|(i, c)| {
            match c {
                '(' => depth += 1,
                ')' if depth == 0 => return Some(inner + i),
                ')' => depth -= 1,
                _ => {}
            }
            None
        })
        .unwrap();
    file(dir, "edrive.ron", &text[inner..end]);
    let main = format!("{}Sub(File(\"edrive.ron\"{}", &text[..at], &text[end..]);
    file(dir, "parallel_hybrid.ron", &main)
}

#[test]
fn a_pack_in_a_sub_topology_file_is_carried_over_like_an_inline_one() {
    let dir = tempfile::tempdir().unwrap();
    let moved = parallel_hybrid_with_edrive_file(dir.path());
    assert!(matches!(
        topology::parse_file(&moved).unwrap().component("edrive"),
        Some(topology::ComponentSpec::Sub(topology::SubSpec::File { .. }))
    ));
    let inline = repo("models/parallel_hybrid.ron");
    let run_it = |path: &Path| {
        let file = topology::parse_file(path).unwrap();
        let (r, series) = sustain(
            &file,
            path,
            "udds",
            &RunOptions::default(),
            &SustainRule::default(),
        );
        (r.unwrap(), series)
    };
    let (a, sa) = run_it(&inline);
    let (b, sb) = run_it(&moved);
    assert!(a.repetitions.len() > 1, "{:?}", a.repetitions);
    assert_eq!(a.repetitions, b.repetitions);
    assert_eq!(
        b.repetitions[1].overrides[0].0, "edrive.battery.initial_soc",
        "the key enters the sub-topology"
    );
    assert_eq!(comparable(&a.totals.summary), comparable(&b.totals.summary));
    assert_eq!(sa, sb);
    assert!(b.converged);
}

#[test]
fn cli_charge_sustaining_summary_and_series_are_the_last_repetitions() {
    let dir = tempfile::tempdir().unwrap();
    let (s, c) = (dir.path().join("s.json"), dir.path().join("s.csv"));
    let o = evdevs(&[
        "run",
        repo("models/hev_prius.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--charge-sustaining",
        "--summary",
        s.to_str().unwrap(),
        "--out",
        c.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
    let cs = &v["charge_sustaining"];
    for key in ["repetitions", "converged", "battery_to_fuel", "soc_start"] {
        assert!(cs.get(key).is_some(), "charge_sustaining lacks {key}: {cs}");
    }
    let n = cs["repetitions"].as_u64().unwrap();
    assert!(n > 1 && n <= 20, "{n}");
    assert_eq!(cs["converged"], true);
    assert!(cs["battery_to_fuel"].as_f64().unwrap().abs() < SOC_BALANCE_TOL);
    assert_eq!(cs["soc_start"].as_f64(), Some(0.6));
    let series = Series::from_csv(std::fs::File::open(&c).unwrap()).unwrap();
    let soc = series.column("soc").unwrap();
    assert_eq!(series.len(), 1370, "one cycle's rows");
    assert_eq!(Some(soc[0]), v["soc_initial"].as_f64());
    assert_eq!(soc.last().copied(), v["soc_final"].as_f64());
    assert_ne!(soc[0], 0.6, "the last repetition's start, not the file's");

    // Without the flag, the summary has no such key; the human table has the line with it.
    let plain = dir.path().join("plain.json");
    let o = evdevs(&[
        "run",
        repo("models/hev_prius.ron").to_str().unwrap(),
        "--cycle",
        "hwfet",
        "--summary",
        plain.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!std::fs::read_to_string(&plain)
        .unwrap()
        .contains("charge_sustaining"));
    let o = evdevs(&[
        "run",
        repo("models/hev_prius.ron").to_str().unwrap(),
        "--cycle",
        "hwfet",
        "--charge-sustaining",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = String::from_utf8_lossy(&o.stdout);
    assert!(
        table.contains("charge-sustaining: ") && table.contains("converged"),
        "{table}"
    );
}

#[test]
fn cli_refuses_a_bev_and_an_unconverged_run_writes_nothing_unless_allowed() {
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("s.json");
    let o = evdevs(&[
        "run",
        repo("models/bev_bolt.ron").to_str().unwrap(),
        "--cycle",
        "udds",
        "--charge-sustaining",
        "--summary",
        s.to_str().unwrap(),
    ]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("needs a fuel converter"),
        "{}",
        stderr(&o)
    );
    assert!(!s.exists());

    // The first minute of UDDS: the engine never starts, every repetition draws on the
    // battery and burns no fuel, so the run cannot converge.
    let sh = repo("models/series_hybrid.ron");
    let run_with = |extra: &[&str]| {
        let mut a = vec![
            "run",
            sh.to_str().unwrap(),
            "--cycle",
            "udds",
            "--until",
            "60",
        ];
        a.extend(["--charge-sustaining", "--summary", s.to_str().unwrap()]);
        a.extend(extra);
        evdevs(&a)
    };
    let o = run_with(&[]);
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("is not charge-sustaining after 20 repetitions"),
        "{}",
        stderr(&o)
    );
    assert!(!s.exists(), "no output for a run that did not converge");
    let o = run_with(&["--allow-unbalanced", "--strict"]);
    assert!(!o.status.success());
    assert!(!s.exists(), "--strict: the warning is an error");
    let o = run_with(&["--allow-unbalanced"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: "), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&s).unwrap()).unwrap();
    assert_eq!(v["charge_sustaining"]["converged"], false);
    assert_eq!(v["charge_sustaining"]["repetitions"], 20);
    assert_eq!(v["warnings"][0]["code"], NOT_CHARGE_SUSTAINING);
}

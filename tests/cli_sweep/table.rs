//! The table: its columns against `evdevs run --set`, grids, Latin hypercubes, the same bytes
//! whatever `--jobs`, failing points as status rows.

use super::*;

/// Checks that `row` of a table with `header` is, cell for cell, the summary of `evdevs run
/// --set` with the row's parameter values (the two parameters of the test below).
fn assert_row_is_the_run(d: &Dir, topology: &str, header: &[String], row: &[String]) {
    assert_eq!(row[4], "ok", "{topology}: {row:?}");
    let mass = format!("wheels.road_load.mass_kg={}", row[2]);
    let drag = format!("wheels.road_load.drag_coef={}", row[3]);
    let (model, cycle) = (model(topology), &row[1]);
    let summary = "run.json";
    d.ok(&[
        "run",
        &model,
        "--cycle",
        cycle,
        "--summary",
        summary,
        "--set",
        &mass,
        "--set",
        &drag,
    ]);
    let summary: Value = serde_json::from_slice(&d.read(summary)).unwrap();
    let mut expected = Vec::new();
    leaves("", &summary, &mut expected);
    let keys: Vec<&str> = expected.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(header[5..], keys, "{topology}");
    for ((k, v), cell) in expected.iter().zip(&row[5..]) {
        match v {
            Some(x) => {
                let c: f64 = cell.parse().unwrap_or_else(|_| panic!("{k} = {cell:?}"));
                assert!(
                    same_f64(c, *x),
                    "{topology} {k}: {cell} in the table, {x} run"
                );
            }
            None => assert_eq!(cell, "", "{topology} {k}"),
        }
    }
}

/// Each row is the run of its point with `evdevs run --set`, cell for cell; the columns are
/// `point, cycle`, the parameter paths, `status`, then the numeric keys of the run's summary
/// in its order (without `wall_s`); a key a run leaves `null` (a conventional car's SOC) is an
/// empty cell.
#[test]
fn rows_are_runs_with_set_and_the_columns_the_summary_keys() {
    let d = Dir::new();
    let params = [
        param("wheels.road_load.mass_kg", "List([1500.0, 1900.0])"),
        param(
            "wheels.road_load.drag_coef",
            "Linspace(start: 0.25, end: 0.35, count: 1)",
        ),
    ];
    for topology in ["bev_bolt", "conv_fusion"] {
        let (s, out) = (format!("{topology}.ron"), format!("{topology}.csv"));
        d.write(
            &s,
            &study(&model(topology), &["a60.csv", "udds"], &params, "Grid"),
        );
        d.ok(&["sweep", &s, "--out", &out]);
        let t = Table::read(&d.read(&out));
        let first = [
            "point",
            "cycle",
            "wheels.road_load.mass_kg",
            "wheels.road_load.drag_coef",
        ];
        assert_eq!(t.header[..5], [&first[..], &["status"]].concat());
        for key in [
            "battery_wh_per_km",
            "fuel_l_per_100km",
            "energy_kwh.aero",
            "events",
        ] {
            assert!(t.header.iter().any(|h| h == key), "{topology}: no {key}");
        }
        let excluded = |h: &String| h == "wall_s" || h.starts_with("warnings");
        assert!(!t.header.iter().any(excluded), "{:?}", t.header);
        assert_eq!(t.rows.len(), 4, "{topology}");
        t.assert_clean();
        for row in &t.rows {
            assert_row_is_the_run(&d, topology, &t.header, row);
        }
    }
}

/// A grid: every combination once, the first parameter slowest, a row per cycle in the
/// study's order (not alphabetical), the values as written; the runs differ as they should.
#[test]
fn a_grid_is_every_combination_in_order() {
    let d = Dir::new();
    let params = [
        param(
            "wheels.road_load.mass_kg",
            "Linspace(start: 1400.0, end: 2000.0, count: 3)",
        ),
        param(
            "battery.battery.capacity",
            "List([\"EnergyWh(50000.0)\", \"EnergyWh(66000.0)\"])",
        ),
    ];
    d.write(
        "g.ron",
        &study(&model("bev_bolt"), &["b40.csv", "a60.csv"], &params, "Grid"),
    );
    let out = d.ok(&["sweep", "g.ron", "--out", "g.csv"]);
    assert!(
        out.contains("6 points x 2 cycles = 12 rows (0 not ok)"),
        "{out}"
    );
    let t = Table::read(&d.read("g.csv"));
    t.assert_clean();
    let (mass, cap) = (
        ["1400", "1700", "2000"],
        ["EnergyWh(50000.0)", "EnergyWh(66000.0)"],
    );
    for (i, row) in t.rows.iter().enumerate() {
        let p = i / 2;
        let expected = [p.to_string(), ["b40.csv", "a60.csv"][i % 2].to_owned()];
        assert_eq!(row[..2], expected, "row {i}");
        assert_eq!(
            [row[2].as_str(), row[3].as_str()],
            [mass[p / 2], cap[p % 2]],
            "row {i}"
        );
        assert_eq!(row[4], "ok");
    }
    // Heavier, the same capacity and cycle: more energy per km.
    let wh = t.column("battery_wh_per_km");
    for i in 0..8 {
        let (a, b): (f64, f64) = (wh[i].parse().unwrap(), wh[i + 4].parse().unwrap());
        assert!(b > a, "rows {i} and {}: {a} then {b}", i + 4);
    }
}

/// A study without parameters: one point, a row per cycle, no parameter column.
#[test]
fn a_study_without_parameters_is_one_point() {
    let d = Dir::new();
    d.write(
        "s.ron",
        &study(&model("bev_bolt"), &["a60.csv", "udds"], &[], "Grid"),
    );
    let out = d.ok(&["sweep", "s.ron", "--out", "s.csv"]);
    assert!(
        out.contains("1 points x 2 cycles = 2 rows (0 not ok)"),
        "{out}"
    );
    let t = Table::read(&d.read("s.csv"));
    assert_eq!(t.header[..4], ["point", "cycle", "status", "duration_s"]);
    assert_eq!(t.points(), [0, 0]);
    assert_eq!(t.column("cycle"), ["a60.csv", "udds"]);
    t.assert_clean();
}

/// A cycle path is relative to the study file, like its topology: the sweep runs from any
/// working directory.
#[test]
fn cycle_paths_are_relative_to_the_study() {
    let d = Dir::new();
    std::fs::create_dir(d.path("sub")).unwrap();
    std::fs::copy(d.path("a60.csv"), d.path("sub/mine.csv")).unwrap();
    d.write(
        "sub/s.ron",
        &study(&model("bev_bolt"), &["mine.csv"], &[], "Grid"),
    );
    d.ok(&["sweep", "sub/s.ron", "--out", "s.csv"]);
    assert_eq!(Table::read(&d.read("s.csv")).column("cycle"), ["mine.csv"]);
}

/// Checks that each of `values` (one per point) lies in its own of `values.len()` equal strata
/// of `[min, max]`.
fn assert_one_per_stratum(values: &[f64], min: f64, max: f64) {
    let n = values.len();
    let mut seen = vec![false; n];
    for &x in values {
        assert!((min..=max).contains(&x), "{x} outside [{min}, {max}]");
        let k = (((x - min) / (max - min) * n as f64).floor() as usize).min(n - 1);
        assert!(!seen[k], "two points in stratum {k}: {values:?}");
        seen[k] = true;
    }
}

/// A Latin hypercube: one point per stratum of each parameter's range; the same seed writes
/// the same table, another seed another one.
#[test]
fn a_latin_hypercube_is_stratified_and_seeded() {
    let d = Dir::new();
    let params = [
        param(
            "wheels.road_load.mass_kg",
            "Range(min: 1400.0, max: 2000.0)",
        ),
        param("wheels.road_load.drag_coef", "Range(min: 0.25, max: 0.35)"),
    ];
    let lhs = |seed: u64| format!("LatinHypercube(points: 24, seed: {seed})");
    for (name, seed) in [("s7.ron", 7), ("again.ron", 7), ("s8.ron", 8)] {
        d.write(
            name,
            &study(&model("bev_bolt"), &["a60.csv"], &params, &lhs(seed)),
        );
        d.ok(&["sweep", name, "--out", &name.replace(".ron", ".csv")]);
    }
    let t = Table::read(&d.read("s7.csv"));
    t.assert_clean();
    assert_eq!(t.points(), (0..24).collect::<Vec<u64>>());
    let num = |t: &Table, c: &str| -> Vec<f64> {
        t.column(c).iter().map(|x| x.parse().unwrap()).collect()
    };
    for other in [&t, &Table::read(&d.read("s8.csv"))] {
        assert_one_per_stratum(&num(other, "wheels.road_load.mass_kg"), 1400.0, 2000.0);
        assert_one_per_stratum(&num(other, "wheels.road_load.drag_coef"), 0.25, 0.35);
        assert!(other.column("status").iter().all(|s| *s == "ok"));
    }
    assert!(
        d.read("s7.csv") == d.read("again.csv"),
        "the same seed, another table"
    );
    let s8 = Table::read(&d.read("s8.csv"));
    assert_ne!(
        num(&t, "wheels.road_load.mass_kg"),
        num(&s8, "wheels.road_load.mass_kg")
    );
}

/// 600 points (more than a chunk of 256), some failing, on two cycles: the same bytes with 1,
/// 2 and 3 threads, rows sorted by (point, cycle).
#[test]
fn the_table_is_the_same_whatever_the_jobs() {
    let d = Dir::new();
    let params = [
        param(
            "wheels.road_load.mass_kg",
            "Range(min: 1200.0, max: 2000.0)",
        ),
        // A fifth of the drag coefficients are negative: those points fail.
        param("wheels.road_load.drag_coef", "Range(min: -0.1, max: 0.4)"),
    ];
    let sampling = "LatinHypercube(points: 600, seed: 3)";
    d.write(
        "j.ron",
        &study(
            &model("bev_bolt"),
            &["a60.csv", "b40.csv"],
            &params,
            sampling,
        ),
    );
    for jobs in ["1", "2", "3"] {
        d.ok(&[
            "sweep",
            "j.ron",
            "--out",
            &format!("j{jobs}.csv"),
            "--jobs",
            jobs,
        ]);
    }
    let one = d.read("j1.csv");
    assert!(one == d.read("j2.csv"), "--jobs 2 differs from --jobs 1");
    assert!(one == d.read("j3.csv"), "--jobs 3 differs from --jobs 1");
    let t = Table::read(&one);
    t.assert_clean();
    assert_eq!(t.rows.len(), 1200);
    let points = t.points();
    let cycles = t.column("cycle");
    for (i, (p, c)) in points.iter().zip(&cycles).enumerate() {
        assert_eq!(
            (*p, *c),
            ((i / 2) as u64, ["a60.csv", "b40.csv"][i % 2]),
            "row {i}"
        );
    }
    // A row fails exactly when its drag coefficient is negative.
    let drag = t.column("wheels.road_load.drag_coef");
    for (i, (s, c)) in t.column("status").iter().zip(&drag).enumerate() {
        let negative = c.parse::<f64>().unwrap() < 0.0;
        assert_eq!(*s != "ok", negative, "row {i}: drag {c}, {s}");
    }
    let failed = t.column("status").iter().filter(|s| **s != "ok").count();
    assert!(
        failed > 0 && failed < 1200,
        "{failed} rows failed: the failures are not mixed in"
    );
}

/// A value of the wrong type, an out-of-range value and a battery that runs empty: status
/// rows, the sweep goes on, exit 0. An error row's metrics are empty; a warning row (the run
/// finished) keeps them.
#[test]
fn failing_points_become_status_rows() {
    let d = Dir::new();
    let params = [
        param(
            "wheels.road_load.mass_kg",
            "List([1500.0, \"Some(3)\", -100.0])",
        ),
        param(
            "battery.battery.capacity",
            "List([\"EnergyWh(66000.0)\", \"EnergyWh(40.0)\"])",
        ),
    ];
    d.write(
        "f.ron",
        &study(&model("bev_bolt"), &["udds"], &params, "Grid"),
    );
    let out = d.ok(&["sweep", "f.ron", "--out", "f.csv"]);
    assert!(
        out.contains("6 points x 1 cycles = 6 rows (5 not ok)"),
        "{out}"
    );
    let t = Table::read(&d.read("f.csv"));
    t.assert_clean();
    let status = t.col("status");
    let metrics = |i: usize| &t.rows[i][status + 1..];
    assert_eq!(t.rows[0][status], "ok");
    assert!(metrics(0).iter().all(|c| c.parse::<f64>().is_ok()));
    // The tiny battery: the run ends, with warnings.
    let s = &t.rows[1][status];
    assert!(s.starts_with("warning: ") && s.contains("SOC floor"), "{s}");
    assert!(metrics(1).iter().all(|c| c.parse::<f64>().is_ok()));
    for i in 2..6 {
        let s = &t.rows[i][status];
        let why = if i < 4 {
            "Expected float"
        } else {
            "must be finite and > 0"
        };
        assert!(
            s.contains("wheels.road_load.mass_kg") && s.contains(why),
            "row {i}: {s}"
        );
        assert!(
            metrics(i).iter().all(String::is_empty),
            "row {i}: {:?}",
            metrics(i)
        );
    }
}

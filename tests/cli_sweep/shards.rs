//! `--shard I/N` and `sweep merge`: the parts merge into the unsharded table; what merge refuses.

use super::*;

/// A study of 7 points on two cycles, two of them failing (their status cells hold commas and
/// quotes), and its unsharded table `full.csv`.
fn seven_points(d: &Dir) {
    let params = [param(
        "wheels.road_load.mass_kg",
        "List([1400.0, -1.0, 1600.0, \"Some(3)\", 1800.0, 1900.0, 2000.0])",
    )];
    d.write(
        "st.ron",
        &study(&model("bev_bolt"), &["a60.csv", "b40.csv"], &params, "Grid"),
    );
    d.ok(&["sweep", "st.ron", "--out", "full.csv"]);
    let t = Table::read(&d.read("full.csv"));
    assert_eq!(t.rows.len(), 14);
    assert_eq!(t.column("status").iter().filter(|s| **s != "ok").count(), 4);
}

/// Runs the study's shards `i/n`, returns the parts' names.
fn shards(d: &Dir, n: u64) -> Vec<String> {
    (1..=n)
        .map(|i| {
            let part = format!("part{i}of{n}.csv");
            d.ok(&[
                "sweep",
                "st.ron",
                "--out",
                &part,
                "--shard",
                &format!("{i}/{n}"),
            ]);
            part
        })
        .collect()
}

/// `evdevs sweep merge PARTS… --out OUT extra…`.
fn merge_args<'a>(parts: &'a [String], out: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec!["sweep", "merge"];
    args.extend(parts.iter().map(String::as_str));
    args.extend_from_slice(&["--out", out]);
    args.extend_from_slice(extra);
    args
}

/// Shards 1, 2, 3 and 10 (more than the points: empty shards are a header alone) hold the
/// points ≡ i−1 mod N; merged in any order, with or without `--study`, they are the unsharded
/// table byte for byte.
#[test]
fn shards_merge_into_the_unsharded_table() {
    let d = Dir::new();
    seven_points(&d);
    let full = d.read("full.csv");
    let header = Table::read(&full).header;
    for n in [1, 2, 3, 10] {
        let mut parts = shards(&d, n);
        for (i, p) in parts.iter().enumerate() {
            let t = Table::read(&d.read(p));
            assert_eq!(t.header, header, "{p}");
            let expected: Vec<u64> = (0..7)
                .filter(|k| k % n == i as u64)
                .flat_map(|k| [k, k])
                .collect();
            assert_eq!(t.points(), expected, "{p}");
        }
        parts.reverse();
        parts.rotate_left(1);
        for extra in [&[][..], &["--study", "st.ron"][..]] {
            let out = d.ok(&merge_args(&parts, "merged.csv", extra));
            assert!(out.contains("7 points, 14 rows"), "{out}");
            assert!(
                d.read("merged.csv") == full,
                "{n} shards {extra:?}: merged differs"
            );
            std::fs::remove_file(d.path("merged.csv")).unwrap();
        }
    }
}

/// `merge` must fail naming `words`, exit non-zero and write nothing.
fn merge_fails(d: &Dir, parts: &[String], extra: &[&str], words: &[&str]) {
    let err = d.fails(&merge_args(parts, "merged.csv", extra));
    for w in words {
        assert!(err.contains(w), "{parts:?} {extra:?}: no {w:?} in {err}");
    }
    assert!(!d.exists("merged.csv"), "{parts:?}: wrote merged.csv");
}

/// A part left out: its points are named, with or without `--study`; points missing at the
/// end are found with `--study`.
#[test]
fn merge_refuses_missing_points() {
    let d = Dir::new();
    seven_points(&d);
    let parts = shards(&d, 3);
    for extra in [&[][..], &["--study", "st.ron"][..]] {
        let without_2 = [parts[0].clone(), parts[2].clone()];
        merge_fails(&d, &without_2, extra, &["2 points missing: 1, 4"]);
    }
    let only_3 = [parts[2].clone()];
    merge_fails(
        &d,
        &only_3,
        &[],
        &["4 points missing: 0-1, 3-4", "give --study"],
    );
    merge_fails(
        &d,
        &only_3,
        &["--study", "st.ron"],
        &["5 points missing: 0-1, 3-4, 6"],
    );
    // The last point cut off: only the study can tell.
    let text = String::from_utf8(d.read("full.csv")).unwrap();
    let cut: String = text
        .lines()
        .filter(|l| !l.starts_with("6,"))
        .map(|l| l.to_owned() + "\n")
        .collect();
    d.write("cut.csv", &cut);
    merge_fails(
        &d,
        &["cut.csv".into()],
        &["--study", "st.ron"],
        &["1 point missing: 6"],
    );
}

/// A part given twice, or overlapping parts: the points in two parts are named with both.
#[test]
fn merge_refuses_duplicated_points() {
    let d = Dir::new();
    seven_points(&d);
    let parts = shards(&d, 2);
    let twice = [parts[0].clone(), parts[1].clone(), parts[0].clone()];
    merge_fails(
        &d,
        &twice,
        &[],
        &[
            "duplicated",
            "point 0 is in part1of2.csv and in part1of2.csv",
        ],
    );
    let overlapping = [parts[1].clone(), "full.csv".into()];
    for extra in [&[][..], &["--study", "st.ron"][..]] {
        merge_fails(
            &d,
            &overlapping,
            extra,
            &[
                "duplicated",
                "point 1 is in",
                "full.csv",
                "part2of2.csv",
                "point 5",
            ],
        );
    }
}

/// Parts of another study (other columns, or the same columns with other values checked by
/// `--study`), and files that are no table, are refused naming the file.
#[test]
fn merge_refuses_other_studies_and_other_files() {
    let d = Dir::new();
    seven_points(&d);
    let parts = shards(&d, 2);
    let other = [param("wheels.road_load.drag_coef", "List([0.3])")];
    d.write(
        "other.ron",
        &study(&model("bev_bolt"), &["a60.csv", "b40.csv"], &other, "Grid"),
    );
    d.ok(&["sweep", "other.ron", "--out", "other.csv"]);
    merge_fails(
        &d,
        &[parts[0].clone(), "other.csv".into()],
        &[],
        &["part1of2.csv and other.csv have different columns"],
    );
    let heavier = std::fs::read_to_string(d.path("st.ron"))
        .unwrap()
        .replace("1800.0", "1850.0");
    d.write("heavier.ron", &heavier);
    d.ok(&[
        "sweep",
        "heavier.ron",
        "--out",
        "heavier.csv",
        "--shard",
        "1/2",
    ]);
    merge_fails(
        &d,
        &["heavier.csv".into(), parts[1].clone()],
        &["--study", "st.ron"],
        &["point 4 in heavier.csv does not hold the study's cycles and values (1800)"],
    );
    d.write("empty.csv", "");
    d.write("notes.csv", "a,b\n1,2\n");
    std::fs::write(d.path("binary.dat"), [0xffu8, 0xfe, 0, 1, 2, b'\n', 0x80]).unwrap();
    for not_a_table in ["st.ron", "empty.csv", "notes.csv", "binary.dat"] {
        merge_fails(
            &d,
            &[parts[0].clone(), not_a_table.into()],
            &[],
            &[not_a_table],
        );
    }
}

/// `merge --out` onto one of its parts (by its name or another) is refused, the part
/// untouched.
#[test]
fn merge_out_must_not_be_a_part() {
    let d = Dir::new();
    seven_points(&d);
    let parts = shards(&d, 2);
    let before = d.read(&parts[0]);
    for out in [parts[0].clone(), format!("./{}", parts[0])] {
        let err = d.fails(&merge_args(&parts, &out, &[]));
        assert!(err.contains("refusing to overwrite an input"), "{err}");
        assert!(d.read(&parts[0]) == before);
    }
}

/// `merge --out` onto the study given with `--study`, or onto its topology or a cycle,
/// should be refused as `sweep --out` refuses them.
#[test]
fn merge_out_must_not_be_the_study_or_its_inputs() {
    let d = Dir::new();
    seven_points(&d);
    let parts = shards(&d, 2);
    for input in ["st.ron", "a60.csv"] {
        let before = d.read(input);
        let err = d.fails(&merge_args(&parts, input, &["--study", "st.ron"]));
        assert!(
            err.contains("refusing to overwrite an input"),
            "{input}: {err}"
        );
        assert!(d.read(input) == before, "{input} overwritten");
    }
}

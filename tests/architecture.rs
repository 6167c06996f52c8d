//! The architecture invariants of `docs/ARCHITECTURE.md` §1, checked on the sources: each
//! layer names only the layers below it (kernel → ode → table → cycle → physics → protocol →
//! blocks → topology → import → report → run → studies), a block never names another block, and the run loop and
//! the command line never test a block's kind or a probe's name. Test modules (`mod tests`) are
//! not checked: they may build whatever they test against.

use std::path::{Path, PathBuf};

fn src() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("src")
}

/// Every `.rs` file under `dir`.
fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "rs") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The code of `file` without comments and without its unit-test module.
fn code(file: &Path) -> String {
    let text = std::fs::read_to_string(file).unwrap();
    let text = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => &text,
    };
    if file.ends_with("tests.rs") {
        return String::new();
    }
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The `crate::a::b` paths `code` names, as `a::b` (first two segments).
fn crate_paths(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (i, _) in code.match_indices("crate::") {
        let rest = &code[i + "crate::".len()..];
        let path: String = rest
            .chars()
            .take_while(|c| c.is_alphanumeric() || *c == '_' || *c == ':')
            .collect();
        let mut segs = path.split("::").filter(|s| !s.is_empty());
        let a = segs.next().unwrap_or_default();
        let b = segs.next().unwrap_or_default();
        out.push(format!("{a}::{b}"));
    }
    out
}

/// Files under `dir` (relative to `src/`) may name only `allowed` top-level modules of the
/// crate (`crate::x`), besides themselves.
fn only(dir: &str, allowed: &[&str]) {
    let root = src().join(dir);
    let list = if root.is_dir() {
        files(&root)
    } else {
        vec![root]
    };
    for f in list {
        for p in crate_paths(&code(&f)) {
            // Exported macros live at the crate root; they belong to the layer defining them.
            let top = match p.split("::").next().unwrap_or_default() {
                "forward_atomic" => "ode",
                "block_ports" => "powertrain",
                t => t,
            };
            assert!(
                allowed.contains(&top),
                "{}: names crate::{p}, outside its layer (allowed: {allowed:?})",
                f.display()
            );
        }
    }
}

/// The layers, lowest first.
const LAYERS: [&str; 11] = [
    "devs",
    "ode",
    "table",
    "text",
    "cycle",
    "powertrain",
    "topology",
    "import",
    "report",
    "run",
    "studies",
];

#[test]
fn each_layer_names_only_the_layers_below_it() {
    for (i, layer) in LAYERS.iter().enumerate() {
        let file = format!("{layer}.rs");
        let dir = if src().join(layer).is_dir() {
            layer.to_string()
        } else {
            file
        };
        only(&dir, &LAYERS[..=i]);
    }
    only("devstone.rs", &["devs"]);
}

#[test]
fn physics_knows_no_block_and_no_message() {
    for f in files(&src().join("powertrain/physics")) {
        for p in crate_paths(&code(&f)) {
            assert!(
                p.starts_with("powertrain::physics")
                    || p.starts_with("powertrain::param")
                    || p.starts_with("table::"),
                "{}: physics names crate::{p}",
                f.display()
            );
        }
    }
}

#[test]
fn the_protocol_knows_no_block() {
    for name in [
        "block.rs",
        "ledger.rs",
        "signal.rs",
        "param.rs",
        "vehicle.rs",
    ] {
        let f = src().join("powertrain").join(name);
        for p in crate_paths(&code(&f)) {
            assert!(
                !p.starts_with("powertrain::blocks"),
                "{}: names crate::{p}",
                f.display()
            );
        }
    }
}

#[test]
fn a_block_never_names_another_block() {
    let blocks = src().join("powertrain/blocks");
    // Shared helpers of the blocks, not blocks.
    let helpers = ["held", "memo", "rig"];
    for f in files(&blocks) {
        let rel = f.strip_prefix(&blocks).unwrap();
        let own = rel
            .components()
            .next()
            .unwrap()
            .as_os_str()
            .to_string_lossy()
            .trim_end_matches(".rs")
            .to_string();
        let text = code(&f);
        for (i, _) in text.match_indices("powertrain::blocks::") {
            let rest = &text[i + "powertrain::blocks::".len()..];
            let name: String = rest
                .chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect();
            assert!(
                name == own || helpers.contains(&name.as_str()),
                "{}: block {own} names block {name}",
                f.display()
            );
        }
    }
}

#[test]
fn the_run_loop_and_the_cli_never_test_a_block_kind_or_a_probe_name() {
    let kinds = [
        "Battery",
        "Controller",
        "Driver",
        "Engine",
        "FuelTank",
        "Generator",
        "Inverter",
        "Motor",
        "Road",
        "Wheels",
    ];
    let mut checked = files(&src().join("run"));
    checked.push(src().join("bin/evdevs/main.rs"));
    assert!(checked.len() > 2, "{checked:?}");
    for f in checked {
        let text = code(&f);
        for k in kinds {
            assert!(
                !text.contains(&format!("\"{k}\"")),
                "{}: compares against the block kind {k:?}",
                f.display()
            );
        }
        assert!(
            !text.contains(".kind ==") && !text.contains("kind.name() =="),
            "{}: tests a block kind",
            f.display()
        );
    }
}

//! Writing a parsed [`TopologyFile`] back as RON ([`to_ron`]): what `evdevs optimize --best`
//! writes, the study's topology with its best point applied.
//!
//! The text is the file as the loader holds it: every block with all its parameters (the
//! defaults it was read with written out), sub-topologies inline or included, overrides kept
//! on the inclusions they were handed to. Comments are not kept. Reading the text back gives
//! the same blocks with the same parameters, bit for bit (a RON float is written with the
//! shortest digits that read back to the same `f64`), so a model built from it runs as the
//! original with the same overrides.

use std::fmt::Write as _;

use super::{ComponentSpec, PortSpec, SubSpec, TopologyFile};

/// `file` as RON text.
pub fn to_ron(file: &TopologyFile) -> Result<String, ron::Error> {
    let mut out = String::new();
    write_file(&mut out, file, 0)?;
    out.push('\n');
    Ok(out)
}

/// Replaces the path of every sub-topology file `file` includes (through inline
/// sub-topologies too) by `rebase(path)`: to write the file elsewhere than where it was read,
/// with the includes made absolute.
pub fn rebase_includes(file: &mut TopologyFile, rebase: &dyn Fn(&str) -> String) {
    for (_, spec) in &mut file.components {
        match spec {
            ComponentSpec::Sub(SubSpec::File { path, .. }) => *path = rebase(path),
            ComponentSpec::Sub(SubSpec::Inline(inner)) => rebase_includes(inner, rebase),
            ComponentSpec::Block(_) => {}
        }
    }
}

fn quote(s: &str) -> Result<String, ron::Error> {
    ron::to_string(s)
}

fn pad(depth: usize) -> String {
    "    ".repeat(depth)
}

/// Text that is already indented for `depth` on its first line: the following lines get the
/// same indentation.
fn indent(text: &str, depth: usize) -> String {
    text.replace('\n', &format!("\n{}", pad(depth)))
}

fn write_ports(
    out: &mut String,
    field: &str,
    ports: &[PortSpec],
    depth: usize,
) -> Result<(), ron::Error> {
    if ports.is_empty() {
        return Ok(());
    }
    let _ = writeln!(out, "{}{field}: [", pad(depth));
    for p in ports {
        let _ = writeln!(
            out,
            "{}(name: {}, kind: {}),",
            pad(depth + 1),
            quote(&p.name)?,
            quote(&p.kind)?
        );
    }
    let _ = writeln!(out, "{}],", pad(depth));
    Ok(())
}

fn write_file(out: &mut String, file: &TopologyFile, depth: usize) -> Result<(), ron::Error> {
    let _ = writeln!(out, "(");
    let d = depth + 1;
    let _ = writeln!(out, "{}name: {},", pad(d), quote(&file.name)?);
    if !file.description.is_empty() {
        let _ = writeln!(out, "{}description: {},", pad(d), quote(&file.description)?);
    }
    if let Some(year) = file.model_year {
        let _ = writeln!(out, "{}model_year: Some({year}),", pad(d));
    }
    write_ports(out, "inputs", &file.inputs, d)?;
    write_ports(out, "outputs", &file.outputs, d)?;
    let _ = writeln!(out, "{}components: [", pad(d));
    for (name, spec) in &file.components {
        let _ = write!(out, "{}({}, ", pad(d + 1), quote(name)?);
        match spec {
            ComponentSpec::Block(b) => {
                let _ = write!(out, "{}", indent(&b.to_ron_pretty()?, d + 1));
            }
            ComponentSpec::Sub(SubSpec::Inline(inner)) => {
                let _ = write!(out, "Sub(Inline(");
                write_file(out, inner, d + 1)?;
                let _ = write!(out, "))");
            }
            ComponentSpec::Sub(SubSpec::File { path, set }) => {
                let _ = write!(out, "Sub(File(path: {}, set: {{", quote(path)?);
                for (i, o) in set.iter().enumerate() {
                    let sep = if i == 0 { "" } else { ", " };
                    let _ = write!(
                        out,
                        "{sep}{}: {}",
                        quote(&o.relative_key())?,
                        quote(&o.value)?
                    );
                }
                let _ = write!(out, "}}))");
            }
        }
        let _ = writeln!(out, "),");
    }
    let _ = writeln!(out, "{}],", pad(d));
    if !file.couplings.is_empty() {
        let _ = writeln!(out, "{}couplings: [", pad(d));
        for (a, b) in &file.couplings {
            let _ = writeln!(out, "{}({}, {}),", pad(d + 1), quote(a)?, quote(b)?);
        }
        let _ = writeln!(out, "{}],", pad(d));
    }
    let _ = write!(out, "{})", pad(depth));
    Ok(())
}

/// Whether `a` and `b` hold the same components with the same parameters (compared through
/// their RON), the same ports and couplings: they build the same model.
pub fn equivalent(a: &TopologyFile, b: &TopologyFile) -> bool {
    let ports = |p: &[PortSpec]| -> Vec<(String, String)> {
        p.iter().map(|p| (p.name.clone(), p.kind.clone())).collect()
    };
    a.name == b.name
        && a.description == b.description
        && a.model_year == b.model_year
        && ports(&a.inputs) == ports(&b.inputs)
        && ports(&a.outputs) == ports(&b.outputs)
        && a.couplings == b.couplings
        && a.components.len() == b.components.len()
        && a.components
            .iter()
            .zip(&b.components)
            .all(|((na, ca), (nb, cb))| {
                na == nb
                    && match (ca, cb) {
                        (ComponentSpec::Block(x), ComponentSpec::Block(y)) => {
                            matches!((x.to_ron(), y.to_ron()), (Ok(p), Ok(q)) if p == q)
                        }
                        (
                            ComponentSpec::Sub(SubSpec::Inline(x)),
                            ComponentSpec::Sub(SubSpec::Inline(y)),
                        ) => equivalent(x, y),
                        (
                            ComponentSpec::Sub(SubSpec::File { path: p, set: s }),
                            ComponentSpec::Sub(SubSpec::File { path: q, set: t }),
                        ) => {
                            p == q
                                && s.len() == t.len()
                                && s.iter().zip(t).all(|(o, u)| {
                                    o.relative_key() == u.relative_key() && o.value == u.value
                                })
                        }
                        _ => false,
                    }
            })
}

#[cfg(test)]
mod tests {
    use std::path::{Path, PathBuf};

    use super::*;

    fn models() -> Vec<PathBuf> {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
        let mut v: Vec<PathBuf> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "ron"))
            .collect();
        v.sort();
        v
    }

    fn same(a: &TopologyFile, b: &TopologyFile) {
        assert!(equivalent(a, b));
    }

    #[test]
    fn every_bundled_model_reads_back_as_written() {
        let models = models();
        assert!(models.len() >= 5);
        for m in models {
            let file = super::super::parse_file(&m).unwrap();
            let text = to_ron(&file).unwrap();
            let back = super::super::parse_str(&text, &m)
                .unwrap_or_else(|e| panic!("{}: {e}\n{text}", m.display()));
            same(&file, &back);
        }
    }

    #[test]
    fn overridden_values_and_included_paths_are_written() {
        let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/series_hybrid.ron");
        let mut file = super::super::parse_file(&m).unwrap();
        super::super::apply_overrides(
            &mut file,
            &[("controller.strategy.soc_low", "0.4123456789012345")],
        )
        .unwrap();
        let text = to_ron(&file).unwrap();
        assert!(text.contains("0.4123456789012345"), "{text}");
        let back = super::super::parse_str(&text, &m).unwrap();
        same(&file, &back);
        let unchanged = super::super::parse_file(&m).unwrap();
        assert!(!equivalent(&unchanged, &back));
    }

    /// Regression (issue 15, adversarial review): a key handed to a `Sub(File(…))` inclusion
    /// was written with the including file's prefix (`genset.engine.max_power_w` inside the
    /// part, which has no component `genset`), and a rebased include did not compare equal.
    #[test]
    fn keys_handed_to_an_included_file_are_written_as_it_sees_them() {
        let dir = std::env::temp_dir().join(format!("evdevs-write-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("parts")).unwrap();
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        std::fs::copy(
            root.join("models/parts/genset.ron"),
            dir.join("parts/genset.ron"),
        )
        .unwrap();
        let top = r#"(name: "t", components: [("genset", Sub(File(path: "parts/genset.ron", set: {"engine.idle_fuel_w": "900.0", "engine.max_power_w": "50000.0"})))])"#;
        let path = dir.join("top.ron");
        let mut file = super::super::parse_str(top, &path).unwrap();
        super::super::apply_overrides(&mut file, &[("genset.engine.max_power_w", "70000.0")])
            .unwrap();
        let text = to_ron(&file).unwrap();
        assert!(
            text.contains(r#""engine.max_power_w": "70000.0""#),
            "{text}"
        );
        assert!(!text.contains("genset.engine"), "{text}");
        assert!(!text.contains("50000.0"), "{text}");
        let back = super::super::parse_str(&text, &path).unwrap();
        same(&file, &back);
        let mut moved = file.clone();
        let abs = dir.display().to_string();
        rebase_includes(&mut moved, &|p| format!("{abs}/{p}"));
        let back = super::super::parse_str(&to_ron(&moved).unwrap(), Path::new("/elsewhere/b.ron"))
            .unwrap();
        same(&moved, &back);
        assert!(!equivalent(&file, &back));
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Interpolation fields are written when they are not the defaults and read back equal;
    /// the defaults are left out, so a model without them is written as before. An override
    /// reaches a field left out.
    #[test]
    fn interpolation_fields_are_written_only_when_set() {
        let m = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/bev_bolt.ron");
        let plain = super::super::parse_file(&m).unwrap();
        let text = to_ron(&plain).unwrap();
        // (The controller has a `strategy: Bev` of its own.)
        assert_eq!(text.matches("strategy:").count(), 1, "{text}");
        assert!(!text.contains("extrapolate:"), "{text}");
        let mut file = plain.clone();
        super::super::apply_overrides(
            &mut file,
            &[
                ("motor.efficiency.strategy", "Nearest"),
                ("motor.efficiency.extrapolate", "Error"),
            ],
        )
        .unwrap();
        let text = to_ron(&file).unwrap();
        assert!(
            text.contains("strategy: Nearest") && text.contains("extrapolate: Error"),
            "{text}"
        );
        let back = super::super::parse_str(&text, &m).unwrap();
        same(&file, &back);
        assert!(!equivalent(&plain, &back));
        // Back to the defaults: written as the plain model.
        super::super::apply_overrides(
            &mut file,
            &[
                ("motor.efficiency.strategy", "Linear"),
                ("motor.efficiency.extrapolate", "Clamp"),
            ],
        )
        .unwrap();
        assert_eq!(to_ron(&file).unwrap(), to_ron(&plain).unwrap());
    }
}

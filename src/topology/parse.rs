//! Reading a topology file: RON text to a [`TopologyFile`], in two passes so that block types
//! come from a [`Registry`] instead of a closed enum.
//!
//! Pass 1 reads the file's structure with serde, each component's spec kept as the raw RON
//! text (`Battery((…))`, borrowed from the file). Pass 2 reads the spec's leading identifier,
//! finds the block type in the registry (or `Sub`) and parses the text with that type's
//! parameters. Error positions of pass 2 are relative to the spec's text; they are moved to
//! the file's line and column, so every error names `file:line:column` as a single parse would.

use std::path::Path;

use ron::value::RawValue;
use serde::Deserialize;

use super::error::{syntax, TopologyError};
use super::overrides::{Origin, Override};
use super::registry::{Registry, SUB};
use super::{ComponentSpec, PortSpec, SubSpec, TopologyFile};

/// A topology file with its components' specs unparsed.
#[derive(Deserialize)]
#[serde(rename = "TopologyFile", deny_unknown_fields)]
struct RawFile<'a> {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    model_year: Option<u32>,
    #[serde(default)]
    inputs: Vec<PortSpec>,
    #[serde(default)]
    outputs: Vec<PortSpec>,
    #[serde(borrow)]
    components: Vec<(String, &'a RawValue)>,
    #[serde(default)]
    couplings: Vec<(String, String)>,
}

/// `Sub(…)`: the one component spec that is not a block.
#[derive(Deserialize)]
#[serde(rename = "ComponentSpec")]
enum RawSubComponent<'a> {
    Sub(#[serde(borrow)] RawSub<'a>),
}

#[derive(Deserialize)]
#[serde(rename = "SubSpec")]
enum RawSub<'a> {
    File(String),
    Inline(#[serde(borrow)] RawFile<'a>),
}

/// `Sub(File(path: "x.ron", set: {…}))`: the same, with overrides (told apart from
/// `Sub(File("x.ron"))` by the text after `File(`).
#[derive(Deserialize)]
#[serde(rename = "ComponentSpec")]
enum RawSubComponentSet<'a> {
    Sub(#[serde(borrow)] RawSubSet<'a>),
}

#[derive(Deserialize)]
#[serde(rename = "SubSpec", deny_unknown_fields)]
enum RawSubSet<'a> {
    File {
        path: String,
        #[serde(default)]
        set: OrderedMap,
    },
    Inline(#[serde(borrow)] RawFile<'a>),
}

/// A RON map of strings, in the order written; a key given twice is an error.
#[derive(Default)]
struct OrderedMap(Vec<(String, String)>);

impl<'de> Deserialize<'de> for OrderedMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> serde::de::Visitor<'de> for V {
            type Value = OrderedMap;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str("a map of \"component.field\": \"RON value\" strings")
            }
            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<OrderedMap, A::Error> {
                let mut out: Vec<(String, String)> = Vec::new();
                while let Some((k, v)) = map.next_entry::<String, String>()? {
                    if out.iter().any(|(x, _)| *x == k) {
                        return Err(serde::de::Error::custom(format!(
                            "set: key \"{k}\" is given twice"
                        )));
                    }
                    out.push((k, v));
                }
                Ok(OrderedMap(out))
            }
        }
        d.deserialize_map(V)
    }
}

/// Whether the `Sub(…)` text `spec` is `Sub(File(<not a string>…`: the form with `set:`.
fn is_file_with_set(spec: &str) -> bool {
    let mut rest = spec;
    for token in ["Sub", "(", "File", "("] {
        rest = &rest[trivia(rest)..];
        if token != "(" {
            rest = rest.strip_prefix("r#").unwrap_or(rest);
        }
        match rest.strip_prefix(token) {
            Some(r) => rest = r,
            None => return false,
        }
    }
    rest = &rest[trivia(rest)..];
    !(rest.starts_with('"') || rest.starts_with("r\"") || rest.starts_with("r#"))
}

/// Parses `text` (the contents of `path`) with the block types of `registry`.
pub(crate) fn parse(
    text: &str,
    path: &Path,
    registry: &Registry,
) -> Result<TopologyFile, TopologyError> {
    let raw: RawFile<'_> = ron::Options::default()
        .from_str(text)
        .map_err(|e| syntax(path, e))?;
    // The file's `#![enable(…)]` extensions hold for its components too.
    let options = ron::Options::default().with_default_extension(extensions(text));
    let src = Source {
        text,
        path,
        options,
    };
    src.file(raw, registry)
}

/// Length of the whitespace and comments (`// …`, `/* … */`, nested) at the start of `s`.
pub(crate) fn trivia(s: &str) -> usize {
    let b = s.as_bytes();
    let mut i = 0;
    loop {
        while i < b.len() && b[i].is_ascii_whitespace() {
            i += 1;
        }
        if b[i..].starts_with(b"//") {
            i += s[i..].find('\n').map_or(s.len() - i, |n| n + 1);
        } else if b[i..].starts_with(b"/*") {
            let (mut depth, mut j) = (0usize, i);
            while j < b.len() {
                if b[j..].starts_with(b"/*") {
                    depth += 1;
                    j += 2;
                } else if b[j..].starts_with(b"*/") {
                    depth -= 1;
                    j += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    j += 1;
                }
            }
            i = j;
        } else {
            return i;
        }
    }
}

/// The extensions a file enables in its `#![enable(…)]` attributes (pass 1 has checked them).
pub(crate) fn extensions(text: &str) -> ron::extensions::Extensions {
    let mut ext = ron::extensions::Extensions::empty();
    let mut rest = text;
    loop {
        rest = &rest[trivia(rest)..];
        let Some(attr) = rest.strip_prefix("#![enable(") else {
            return ext;
        };
        let Some(end) = attr.find(")]") else {
            return ext;
        };
        for name in attr[..end].split(',') {
            if let Some(e) = ron::extensions::Extensions::from_ident(name.trim()) {
                ext |= e;
            }
        }
        rest = &attr[end + 2..];
    }
}

/// The file being parsed, for error positions, and the RON options of its components.
struct Source<'a> {
    text: &'a str,
    path: &'a Path,
    options: ron::Options,
}

impl Source<'_> {
    fn file(&self, raw: RawFile<'_>, registry: &Registry) -> Result<TopologyFile, TopologyError> {
        for p in raw.inputs.iter().chain(&raw.outputs) {
            if !crate::powertrain::signal::KINDS.contains(&p.kind.as_str()) {
                let kinds = crate::powertrain::signal::KINDS;
                return Err(TopologyError::PortKind {
                    path: self.path.to_path_buf(),
                    port: p.name.clone(),
                    kind: p.kind.clone(),
                    suggestion: crate::devs::did_you_mean(&p.kind, kinds.iter().copied()),
                    kinds: kinds.join(", "),
                });
            }
        }
        let mut components = Vec::with_capacity(raw.components.len());
        for (name, spec) in raw.components {
            components.push((name, self.component(spec.get_ron(), registry)?));
        }
        Ok(TopologyFile {
            name: raw.name,
            description: raw.description,
            model_year: raw.model_year,
            inputs: raw.inputs,
            outputs: raw.outputs,
            components,
            couplings: raw.couplings,
            pending_script: None,
            event_routes: Vec::new(),
        })
    }

    fn component(&self, spec: &str, registry: &Registry) -> Result<ComponentSpec, TopologyError> {
        let lead = trivia(spec);
        // A raw identifier (`r#Battery`) names the same type.
        let rest = &spec[lead..];
        let rest = rest.strip_prefix("r#").unwrap_or(rest);
        let ident: String = if rest.starts_with(|c: char| c.is_alphabetic() || c == '_') {
            rest.chars()
                .take_while(|c| c.is_alphanumeric() || *c == '_')
                .collect()
        } else {
            String::new()
        };
        if ident == SUB && is_file_with_set(spec) {
            let RawSubComponentSet::Sub(sub) = self
                .options
                .from_str::<RawSubComponentSet<'_>>(spec)
                .map_err(|e| self.error_in(spec, e))?;
            return Ok(ComponentSpec::Sub(match sub {
                RawSubSet::File { path, set } => SubSpec::File {
                    path,
                    set: set
                        .0
                        .into_iter()
                        .map(|(key, value)| self.override_at(spec, key, value))
                        .collect(),
                },
                RawSubSet::Inline(f) => SubSpec::Inline(Box::new(self.file(f, registry)?)),
            }));
        }
        if ident == SUB {
            let RawSubComponent::Sub(sub) = self
                .options
                .from_str::<RawSubComponent<'_>>(spec)
                .map_err(|e| self.error_in(spec, e))?;
            return Ok(ComponentSpec::Sub(match sub {
                RawSub::File(path) => SubSpec::File {
                    path,
                    set: Vec::new(),
                },
                RawSub::Inline(f) => SubSpec::Inline(Box::new(self.file(f, registry)?)),
            }));
        }
        match registry.parse(&ident, spec, &self.options) {
            Some(parsed) => parsed
                .map(ComponentSpec::Block)
                .map_err(|e| self.error_in(spec, e)),
            None => Err(self.unknown_block(spec, lead, &ident, registry)),
        }
    }

    /// The override `key = value` written in `spec`, with the key's place in the file.
    fn override_at(&self, spec: &str, key: String, value: String) -> Override {
        let line_col = spec
            .find(&format!("\"{key}\""))
            .map(|at| self.position(spec, at));
        Override {
            origin: Some(Origin {
                path: self.path.to_path_buf(),
                line_col,
            }),
            ..Override::new(key, value)
        }
    }

    /// A RON error in `spec` (a slice of the file's text), at its position in the file.
    fn error_in(&self, spec: &str, e: ron::error::SpannedError) -> TopologyError {
        let (line0, col0) = self.position(spec, 0);
        let p = e.span.start;
        let (line, col) = if p.line <= 1 {
            (line0, col0 + p.col.saturating_sub(1))
        } else {
            (line0 + p.line - 1, p.col)
        };
        match syntax(self.path, e) {
            TopologyError::Syntax { path, message, .. } => TopologyError::Syntax {
                path,
                line,
                col,
                message,
            },
            other => other,
        }
    }

    /// 1-based line and column (in characters) of byte `at` of `spec` in the file.
    fn position(&self, spec: &str, at: usize) -> (usize, usize) {
        let offset = (spec.as_ptr() as usize)
            .checked_sub(self.text.as_ptr() as usize)
            .filter(|&o| o <= self.text.len())
            .map_or(0, |o| o + at);
        let before = &self.text[..offset.min(self.text.len())];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        (line, before[line_start..].chars().count() + 1)
    }

    fn unknown_block(
        &self,
        spec: &str,
        lead: usize,
        ident: &str,
        registry: &Registry,
    ) -> TopologyError {
        let (line, col) = self.position(spec, lead);
        let known: Vec<&str> = registry.names().chain([SUB]).collect();
        let message = if ident.is_empty() {
            format!(
                "expected a block type name, as in `Battery((…))`: one of {}",
                list(&known)
            )
        } else {
            let hint = crate::devs::did_you_mean(ident, known.iter().copied())
                .map(|s| format!(" (did you mean `{s}`?)"))
                .unwrap_or_default();
            format!(
                "unknown block type `{ident}`{hint}; the registered ones are {}",
                list(&known)
            )
        };
        TopologyError::Syntax {
            path: self.path.to_path_buf(),
            line,
            col,
            message,
        }
    }
}

fn list(names: &[&str]) -> String {
    names
        .iter()
        .map(|n| format!("`{n}`"))
        .collect::<Vec<_>>()
        .join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn err(text: &str) -> (usize, usize, String) {
        match parse(text, Path::new("t.ron"), &Registry::builtin()).unwrap_err() {
            TopologyError::Syntax {
                line, col, message, ..
            } => (line, col, message),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn errors_inside_a_component_are_placed_in_the_file() {
        let text = "(\n  name: \"t\",\n  components: [\n    (\"inv\", Inverter((efficency: 0.9))),\n  ],\n)";
        let (line, col, message) = err(text);
        assert_eq!(line, 4, "{message}");
        // The field starts at column 24 of line 4.
        assert!((20..=30).contains(&col), "col {col}: {message}");
        assert!(message.contains("efficency"), "{message}");

        let text =
            "(name: \"t\", components: [\n (\"x\", Inverter((\n   efficiency: \"high\",\n ))),\n])";
        let (line, col, message) = err(text);
        assert_eq!((line, col), (3, 15), "{message}");
        assert!(message.contains("float"), "{message}");
    }

    #[test]
    fn an_unknown_block_type_is_named_with_a_suggestion() {
        let text = "(name: \"t\", components: [\n  (\"m\", Motr((max_power_w: 1.0))),\n])";
        let (line, col, message) = err(text);
        assert_eq!((line, col), (2, 9), "{message}");
        assert!(message.contains("`Motr`") && message.contains("did you mean `Motor`"));
        let (_, _, message) = err("(name: \"t\", components: [(\"m\", 3.0)])");
        assert!(message.contains("expected a block type name"), "{message}");
    }

    /// Regression: a comment between a component's name and its block type, and a file's
    /// `#![enable(…)]` extensions, were lost by the second pass (valid files were refused).
    #[test]
    fn comments_and_extensions_reach_the_components() {
        let text = "#![enable(implicit_some)]\n/* a file */ #![enable(unwrap_variant_newtypes)]\n(name: \"t\", components: [\n  (\"i\", // the inverter\n   /* a /* nested */ comment */ Inverter(efficiency: 0.9)),\n  (\"c\", Controller(strategy: ParallelSplit(engine_on_power_w: 1.0, soc_low: 0.4, soc_high: 0.6, charge_power_w: 0.0, engine_forced_on_speed_mps: 30.0))),\n])";
        let f = parse(text, Path::new("t.ron"), &Registry::builtin()).unwrap();
        assert_eq!(f.components[0].1.type_name(), "Inverter");
        let ComponentSpec::Block(c) = &f.components[1].1 else {
            panic!("{f:?}");
        };
        let p = c
            .params::<crate::powertrain::blocks::controller::Controller>()
            .unwrap();
        assert!(matches!(
            p.strategy,
            crate::powertrain::Strategy::ParallelSplit {
                engine_forced_on_speed_mps: Some(v),
                ..
            } if v == 30.0
        ));
        // Without the extension the same component is an error at its place in the file.
        let plain = text.replacen("#![enable(implicit_some)]", "", 1);
        assert!(parse(&plain, Path::new("t.ron"), &Registry::builtin()).is_err());
        assert_eq!(trivia("  // x\n /* a /* b */ c */ Name"), 26);
        // A raw identifier names the same block type.
        let raw = "(name: \"t\", components: [(\"i\", r#Inverter((efficiency: 0.9)))])";
        let f = parse(raw, Path::new("t.ron"), &Registry::builtin()).unwrap();
        assert_eq!(f.components[0].1.type_name(), "Inverter");
        let (_, _, message) =
            err("(name: \"t\", components: [(\"i\", Invérter((efficiency: 0.9)))])");
        assert!(message.contains("`Invérter`"), "{message}");
        assert_eq!(trivia("/* unterminated"), 15);
    }

    #[test]
    fn inline_sub_topologies_are_parsed_with_the_same_registry() {
        let text = "(name: \"t\", components: [(\"s\", Sub(Inline((name: \"s\", components: [\n (\"i\", Inverter((efficiency: 0.9))),\n (\"j\", Inverter((eta: 0.9))),\n]))))])";
        let (line, _, message) = err(text);
        assert_eq!(line, 3, "{message}");
        assert!(message.contains("eta"), "{message}");
        let ok = "(name: \"t\", components: [(\"s\", Sub(Inline((name: \"s\", components: [(\"i\", Inverter((efficiency: 0.9)))]))))])";
        let f = parse(ok, Path::new("t.ron"), &Registry::builtin()).unwrap();
        let ComponentSpec::Sub(SubSpec::Inline(inner)) = &f.components[0].1 else {
            panic!("{f:?}");
        };
        assert_eq!(inner.components[0].1.type_name(), "Inverter");
    }
}

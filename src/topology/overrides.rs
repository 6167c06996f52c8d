//! Parameter overrides: `component[.subcomponent…].field[.field…] = RON value`, applied to a
//! parsed [`TopologyFile`].
//!
//! This is what `Sub(File(path: "parts/genset.ron", set: {"engine.max_power_w": "80000.0"}))`
//! does to the included file, and what a caller with its own list of `(path, value)` pairs
//! gets from [`apply_overrides`].
//!
//! A key names a component of the file (or, through sub-topologies, a component inside one:
//! `genset.engine.max_power_w`), then a field path inside the block's parameters as written in
//! RON (`battery.capacity`, `strategy.soc_low`, `efficiency.eff.3` for an element of a list).
//! `Some(…)` and newtype variants are looked through; a bare value for an optional field means
//! `Some(value)`, and for a newtype-variant field keeps the variant (`battery.capacity =
//! 60000.0` where it is `EnergyWh(…)`). The value is one RON expression, read with
//! the type of the field it replaces: the block's parameters are serialised to a tree that keeps
//! every struct, enum variant and option, the field is replaced by the value's text, and the
//! whole is deserialised again through the block type (so unknown fields inside the value are
//! still refused). A key that passes through a sub-topology kept in another file is handed to
//! that file's inclusion and applied when it is read.

use std::fmt::Write as _;
use std::path::PathBuf;

use serde::ser::{self, Serialize};

use super::{ComponentSpec, SubSpec, TopologyFile};

/// One override: `key` (`component[.sub…].field[.field…]`) gets the RON value `value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Override {
    /// The path as written (for messages).
    pub key: String,
    /// A RON expression (`80000.0`, `Some(0.3)`, `Map(x: [0.0, 1.0], eff: [0.9, 0.9])`).
    pub value: String,
    /// Where it was written: the file, and its line and column when known.
    pub origin: Option<Origin>,
    /// Leading segments of `key` already resolved (by the files that handed it on).
    pub(crate) skip: usize,
}

/// Where an override was written.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Origin {
    /// The including file.
    pub path: PathBuf,
    /// 1-based line and column of the key, when known.
    pub line_col: Option<(usize, usize)>,
}

impl Override {
    /// `key = value`, written nowhere in particular (code, a command line).
    pub fn new(key: impl Into<String>, value: impl Into<String>) -> Override {
        Override {
            key: key.into(),
            value: value.into(),
            origin: None,
            skip: 0,
        }
    }

    fn segments(&self) -> Vec<&str> {
        self.key.split('.').skip(self.skip).collect()
    }

    /// The key as the file it was handed to sees it: without the leading segments the
    /// including files resolved (`engine.max_power_w` for `genset.engine.max_power_w` handed to
    /// the `genset` inclusion).
    pub fn relative_key(&self) -> String {
        self.segments().join(".")
    }
}

/// Why an override could not be applied. Each message names the key as written.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum OverrideError {
    /// The key is empty or has an empty segment, or names no field.
    #[error("set \"{key}\": {message}")]
    BadKey {
        /// The key.
        key: String,
        /// What is wrong.
        message: String,
    },
    /// No component of that name where the key looks for it.
    #[error(
        "set \"{key}\": no component \"{name}\" in \"{within}\"{hint}; its components are {known}"
    )]
    UnknownComponent {
        /// The key.
        key: String,
        /// The missing component.
        name: String,
        /// The topology searched (its name).
        within: String,
        /// ` (did you mean "x"?)` or nothing.
        hint: String,
        /// The components that exist, quoted and comma-separated.
        known: String,
    },
    /// No field of that name where the key looks for it.
    #[error("set \"{key}\": {within} has no field \"{name}\"{hint}; {known}")]
    UnknownField {
        /// The key.
        key: String,
        /// The missing field.
        name: String,
        /// What was searched (`Engine parameters`, `field "battery.capacity"`).
        within: String,
        /// ` (did you mean "x"?)` or nothing.
        hint: String,
        /// The fields that exist (`its fields are …`), or why there are none.
        known: String,
    },
    /// The value is not one RON expression, or not of the field's type.
    #[error("set \"{key}\" = {value:?}: {message}")]
    BadValue {
        /// The key.
        key: String,
        /// The value as given.
        value: String,
        /// What was expected.
        message: String,
    },
}

/// Applies `overrides`, `(path, RON value)` pairs, to `file` in order, then checks every
/// block they touched ([`apply_all`]). See the module documentation for the key syntax; keys
/// that enter a sub-topology kept in another file are handed to that inclusion (its
/// [`SubSpec::File`] `set`) and checked when it is read.
pub fn apply_overrides<K: AsRef<str>, V: AsRef<str>>(
    file: &mut TopologyFile,
    overrides: &[(K, V)],
) -> Result<(), OverrideError> {
    let set: Vec<Override> = overrides
        .iter()
        .map(|(k, v)| Override::new(k.as_ref(), v.as_ref()))
        .collect();
    apply_all(file, &set).map_err(|(_, e)| *e)
}

/// Applies `set` to `file` in order, then validates each block the overrides touched, once,
/// after all of them (the order of the overrides does not matter to the check): a value of
/// the right type may still be out of range. The error comes with the index in `set` of the
/// override it is about — for a range check, the last one that touched the block.
pub fn apply_all(
    file: &mut TopologyFile,
    set: &[Override],
) -> Result<(), (usize, Box<OverrideError>)> {
    for (i, o) in set.iter().enumerate() {
        apply(file, o).map_err(|e| (i, Box::new(e)))?;
    }
    let touched: Vec<Option<&super::BlockSpec>> = set
        .iter()
        .map(|o| touched_block(file, &o.segments()))
        .collect();
    for (i, (o, block)) in set.iter().zip(&touched).enumerate() {
        let Some(b) = block else { continue };
        let last = touched[i + 1..]
            .iter()
            .all(|later| !later.is_some_and(|l| std::ptr::eq(l, *b)));
        if last {
            b.validate().map_err(|e| {
                (
                    i,
                    Box::new(OverrideError::BadValue {
                        key: o.key.clone(),
                        value: o.value.clone(),
                        message: e.to_string(),
                    }),
                )
            })?;
        }
    }
    Ok(())
}

/// The block a key's segments `segs` lead to through inline sub-topologies, if any (a block
/// inside a sub-topology kept in another file is checked when that file is read).
fn touched_block<'f>(file: &'f TopologyFile, segs: &[&str]) -> Option<&'f super::BlockSpec> {
    let (first, rest) = segs.split_first()?;
    match file.component(first)? {
        ComponentSpec::Block(b) => Some(b),
        ComponentSpec::Sub(SubSpec::Inline(f)) => touched_block(f, rest),
        ComponentSpec::Sub(SubSpec::File { .. }) => None,
    }
}

/// Applies one override to `file`.
pub fn apply(file: &mut TopologyFile, o: &Override) -> Result<(), OverrideError> {
    let segs = o.segments();
    if segs.iter().any(|s| s.is_empty()) {
        return Err(OverrideError::BadKey {
            key: o.key.clone(),
            message: "a key is `component[.subcomponent…].field[.field…]`, with no empty part"
                .into(),
        });
    }
    let name = segs[0];
    let within = file.name.clone();
    let known: Vec<String> = file.components.iter().map(|(n, _)| n.clone()).collect();
    let Some(spec) = file.component_mut(name) else {
        return Err(OverrideError::UnknownComponent {
            key: o.key.clone(),
            name: name.to_string(),
            within,
            hint: hint(name, known.iter().map(String::as_str)),
            known: quoted(known.iter().map(String::as_str)),
        });
    };
    let inner = Override {
        skip: o.skip + 1,
        ..o.clone()
    };
    match spec {
        ComponentSpec::Sub(SubSpec::Inline(f)) if segs.len() > 1 => apply(f, &inner),
        ComponentSpec::Sub(SubSpec::File { set, .. }) if segs.len() > 1 => {
            // A later value of the same key replaces the earlier one (the file's `set` is a
            // map: a key once).
            let key = inner.relative_key();
            set.retain(|o| o.relative_key() != key);
            set.push(inner);
            Ok(())
        }
        ComponentSpec::Sub(_) => Err(OverrideError::BadKey {
            key: o.key.clone(),
            message: format!(
                "\"{name}\" is a sub-topology: name one of its components, `{name}.component.field`"
            ),
        }),
        ComponentSpec::Block(b) => {
            let fields = &segs[1..];
            let mut tree = b.params_tree().map_err(|e| OverrideError::BadValue {
                key: o.key.clone(),
                value: o.value.clone(),
                message: format!("internal: the parameters cannot be serialised: {e}"),
            })?;
            if fields.is_empty() {
                return Err(OverrideError::BadKey {
                    key: o.key.clone(),
                    message: format!(
                        "name a field of \"{name}\" ({}): its fields are {}",
                        b.type_name(),
                        quoted(tree.field_names().into_iter())
                    ),
                });
            }
            // The path first: an unknown field is said as such whatever the value.
            let slot = locate(&mut tree, fields, b.type_name(), o)?;
            check_one_value(o)?;
            let optional = matches!(slot, Node::None | Node::Some(_));
            let variant = match slot {
                Node::NewtypeVariant(v, _) => Some(*v),
                _ => None,
            };
            *slot = Node::Raw(o.value.clone());
            let mut text = String::new();
            tree.print(&mut text);
            let mut edited = b.with_params_ron(&text);
            let bare = o.value.trim();
            if edited.is_err() && optional && !bare.starts_with("Some") && bare != "None" {
                // A bare value for an optional field means `Some(value)`.
                let slot = locate(&mut tree, fields, b.type_name(), o)?;
                *slot = Node::Raw(format!("Some({bare})"));
                let mut text = String::new();
                tree.print(&mut text);
                if let Ok(wrapped) = b.with_params_ron(&text) {
                    edited = Ok(wrapped);
                }
            }
            if let (true, Some(v)) = (edited.is_err(), variant) {
                // A bare value for a newtype variant keeps the variant: `capacity = 60000.0`
                // is `EnergyWh(60000.0)` where the field is `EnergyWh(…)`.
                let slot = locate(&mut tree, fields, b.type_name(), o)?;
                *slot = Node::Raw(format!("{v}({bare})"));
                let mut text = String::new();
                tree.print(&mut text);
                if let Ok(wrapped) = b.with_params_ron(&text) {
                    edited = Ok(wrapped);
                }
            }
            let edited = edited.map_err(|e| OverrideError::BadValue {
                key: o.key.clone(),
                value: o.value.clone(),
                message: format!(
                    "not a value for {}'s field \"{}\": {}{}",
                    b.type_name(),
                    fields.join("."),
                    e.code,
                    ron_hint(&e.code)
                ),
            })?;
            *b = edited;
            Ok(())
        }
    }
}

/// The value must be a single RON expression (so it cannot reach outside its field).
fn check_one_value(o: &Override) -> Result<(), OverrideError> {
    ron::from_str::<ron::Value>(&o.value)
        .map(|_| ())
        .map_err(|e| OverrideError::BadValue {
            key: o.key.clone(),
            value: o.value.clone(),
            message: format!("not one RON value: {}", e.code),
        })
}

/// The node at `fields` inside `tree` (the parameters of a `type_name` block).
fn locate<'t>(
    mut node: &'t mut Node,
    fields: &[&str],
    type_name: &str,
    o: &Override,
) -> Result<&'t mut Node, OverrideError> {
    for (i, f) in fields.iter().enumerate() {
        let within = if i == 0 {
            format!("{type_name} parameters")
        } else {
            format!("field \"{}\"", fields[..i].join("."))
        };
        let names = node.field_names();
        let unknown = |known: String| OverrideError::UnknownField {
            key: o.key.clone(),
            name: f.to_string(),
            within: within.clone(),
            hint: hint(f, names.iter().copied()),
            known,
        };
        let known = if names.is_empty() {
            node.why_no_fields().to_string()
        } else {
            format!("its fields are {}", quoted(names.iter().copied()))
        };
        node = match node.child(f) {
            Some(n) => n,
            None => return Err(unknown(known)),
        };
    }
    Ok(node)
}

fn hint<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> String {
    crate::devs::did_you_mean(name, known)
        .map(|s| format!(" (did you mean \"{s}\"?)"))
        .unwrap_or_default()
}

fn ron_hint(code: &ron::Error) -> String {
    match code {
        ron::Error::NoSuchStructField {
            expected, found, ..
        }
        | ron::Error::NoSuchEnumVariant {
            expected, found, ..
        } => crate::devs::did_you_mean(found, expected.iter().copied())
            .map(|s| format!(" (did you mean `{s}`?)"))
            .unwrap_or_default(),
        _ => String::new(),
    }
}

fn quoted<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|n| format!("\"{n}\"")).collect();
    if v.is_empty() {
        "none".into()
    } else {
        v.join(", ")
    }
}

/// A serialised value that keeps what RON writes: struct fields, enum variants, options.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum Node {
    /// A primitive, as RON text.
    Prim(String),
    /// A replacement value, verbatim RON text.
    Raw(String),
    /// `None`.
    None,
    /// A field left out of the RON because it has its default (`skip_serializing_if`):
    /// printed as nothing, but a key can still name it (`motor.efficiency.strategy`).
    Skipped,
    /// `Some(x)`.
    Some(Box<Node>),
    /// `[a, b]`.
    Seq(Vec<Node>),
    /// `(a, b)`.
    Tuple(Vec<Node>),
    /// `{k: v}`.
    Map(Vec<(Node, Node)>),
    /// `(a: x, b: y)`.
    Struct(Vec<(&'static str, Node)>),
    /// `(x)`.
    Newtype(Box<Node>),
    /// `Variant`.
    UnitVariant(&'static str),
    /// `Variant(x)`.
    NewtypeVariant(&'static str, Box<Node>),
    /// `Variant(a, b)`.
    TupleVariant(&'static str, Vec<Node>),
    /// `Variant(a: x)`.
    StructVariant(&'static str, Vec<(&'static str, Node)>),
}

impl Node {
    /// The node with field (or list index) `name`, looking through `Some`, newtypes and
    /// newtype variants.
    fn child(&mut self, name: &str) -> Option<&mut Node> {
        match self {
            Node::Struct(fields) | Node::StructVariant(_, fields) => {
                fields.iter_mut().find(|(n, _)| *n == name).map(|(_, v)| v)
            }
            Node::Seq(items) | Node::Tuple(items) | Node::TupleVariant(_, items) => {
                items.get_mut(name.parse::<usize>().ok()?)
            }
            Node::Some(inner) | Node::Newtype(inner) | Node::NewtypeVariant(_, inner) => {
                inner.child(name)
            }
            _ => None,
        }
    }

    /// The field names (or indices) `child` accepts.
    fn field_names(&self) -> Vec<&'static str> {
        match self {
            Node::Struct(fields) | Node::StructVariant(_, fields) => {
                fields.iter().map(|(n, _)| *n).collect()
            }
            Node::Some(inner) | Node::Newtype(inner) | Node::NewtypeVariant(_, inner) => {
                inner.field_names()
            }
            _ => Vec::new(),
        }
    }

    /// Why `field_names` is empty here.
    fn why_no_fields(&self) -> String {
        match self {
            Node::None => "it is None: set the whole field (`Some(…)`)".into(),
            Node::Seq(items) | Node::Tuple(items) | Node::TupleVariant(_, items) => {
                format!("it is a list: name an index 0..{}", items.len())
            }
            Node::Some(inner) | Node::Newtype(inner) | Node::NewtypeVariant(_, inner) => {
                inner.why_no_fields()
            }
            _ => "it has no fields: set the whole field".into(),
        }
    }

    /// Appends the node as RON text.
    fn print(&self, out: &mut String) {
        fn list<'a>(out: &mut String, items: impl Iterator<Item = &'a Node>) {
            for (i, n) in items.enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                n.print(out);
            }
        }
        fn fields(out: &mut String, fs: &[(&'static str, Node)]) {
            out.push('(');
            let written = fs.iter().filter(|(_, v)| *v != Node::Skipped);
            for (i, (n, v)) in written.enumerate() {
                if i > 0 {
                    out.push_str(", ");
                }
                let _ = write!(out, "{n}: ");
                v.print(out);
            }
            out.push(')');
        }
        match self {
            Node::Prim(s) => out.push_str(s),
            Node::Raw(s) => {
                // On lines of their own: a `//` comment in the value cannot swallow the rest.
                out.push('\n');
                out.push_str(s);
                out.push('\n');
            }
            Node::None => out.push_str("None"),
            Node::Skipped => {}
            Node::Some(n) => {
                out.push_str("Some(");
                n.print(out);
                out.push(')');
            }
            Node::Seq(items) => {
                out.push('[');
                list(out, items.iter());
                out.push(']');
            }
            Node::Tuple(items) => {
                out.push('(');
                list(out, items.iter());
                out.push(')');
            }
            Node::Map(entries) => {
                out.push('{');
                for (i, (k, v)) in entries.iter().enumerate() {
                    if i > 0 {
                        out.push_str(", ");
                    }
                    k.print(out);
                    out.push_str(": ");
                    v.print(out);
                }
                out.push('}');
            }
            Node::Struct(fs) => fields(out, fs),
            Node::Newtype(n) => {
                out.push('(');
                n.print(out);
                out.push(')');
            }
            Node::UnitVariant(v) => out.push_str(v),
            Node::NewtypeVariant(v, n) => {
                out.push_str(v);
                out.push('(');
                n.print(out);
                out.push(')');
            }
            Node::TupleVariant(v, items) => {
                out.push_str(v);
                out.push('(');
                list(out, items.iter());
                out.push(')');
            }
            Node::StructVariant(v, fs) => {
                out.push_str(v);
                fields(out, fs);
            }
        }
    }
}

/// Serialises `value` into a [`Node`] tree.
pub(crate) fn to_tree<T: Serialize + ?Sized>(value: &T) -> Result<Node, TreeError> {
    value.serialize(TreeSerializer)
}

/// A value the tree serialiser cannot represent.
#[derive(Debug)]
pub(crate) struct TreeError(String);

impl std::fmt::Display for TreeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}
impl std::error::Error for TreeError {}
impl ser::Error for TreeError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        TreeError(msg.to_string())
    }
}

struct TreeSerializer;

fn prim<T: Serialize>(v: T) -> Result<Node, TreeError> {
    ron::to_string(&v)
        .map(Node::Prim)
        .map_err(|e| TreeError(e.to_string()))
}

/// The parts of a compound value being serialised.
enum Compound {
    Seq(Vec<Node>),
    Tuple(Vec<Node>),
    TupleVariant(&'static str, Vec<Node>),
    Map(Vec<(Node, Node)>, Option<Node>),
    Struct(Vec<(&'static str, Node)>),
    StructVariant(&'static str, Vec<(&'static str, Node)>),
}

impl ser::Serializer for TreeSerializer {
    type Ok = Node;
    type Error = TreeError;
    type SerializeSeq = Compound;
    type SerializeTuple = Compound;
    type SerializeTupleStruct = Compound;
    type SerializeTupleVariant = Compound;
    type SerializeMap = Compound;
    type SerializeStruct = Compound;
    type SerializeStructVariant = Compound;

    fn serialize_bool(self, v: bool) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_i8(self, v: i8) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_i16(self, v: i16) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_i32(self, v: i32) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_i64(self, v: i64) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_u8(self, v: u8) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_u16(self, v: u16) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_u32(self, v: u32) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_u64(self, v: u64) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_f32(self, v: f32) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_f64(self, v: f64) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_char(self, v: char) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_str(self, v: &str) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_bytes(self, v: &[u8]) -> Result<Node, TreeError> {
        prim(v)
    }
    fn serialize_none(self) -> Result<Node, TreeError> {
        Ok(Node::None)
    }
    fn serialize_some<T: Serialize + ?Sized>(self, v: &T) -> Result<Node, TreeError> {
        Ok(Node::Some(Box::new(to_tree(v)?)))
    }
    fn serialize_unit(self) -> Result<Node, TreeError> {
        Ok(Node::Prim("()".into()))
    }
    fn serialize_unit_struct(self, _: &'static str) -> Result<Node, TreeError> {
        Ok(Node::Prim("()".into()))
    }
    fn serialize_unit_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
    ) -> Result<Node, TreeError> {
        Ok(Node::UnitVariant(variant))
    }
    fn serialize_newtype_struct<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        v: &T,
    ) -> Result<Node, TreeError> {
        Ok(Node::Newtype(Box::new(to_tree(v)?)))
    }
    fn serialize_newtype_variant<T: Serialize + ?Sized>(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        v: &T,
    ) -> Result<Node, TreeError> {
        Ok(Node::NewtypeVariant(variant, Box::new(to_tree(v)?)))
    }
    fn serialize_seq(self, len: Option<usize>) -> Result<Compound, TreeError> {
        Ok(Compound::Seq(Vec::with_capacity(len.unwrap_or(0))))
    }
    fn serialize_tuple(self, len: usize) -> Result<Compound, TreeError> {
        Ok(Compound::Tuple(Vec::with_capacity(len)))
    }
    fn serialize_tuple_struct(self, _: &'static str, len: usize) -> Result<Compound, TreeError> {
        Ok(Compound::Tuple(Vec::with_capacity(len)))
    }
    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<Compound, TreeError> {
        Ok(Compound::TupleVariant(variant, Vec::with_capacity(len)))
    }
    fn serialize_map(self, len: Option<usize>) -> Result<Compound, TreeError> {
        Ok(Compound::Map(Vec::with_capacity(len.unwrap_or(0)), None))
    }
    fn serialize_struct(self, _: &'static str, len: usize) -> Result<Compound, TreeError> {
        Ok(Compound::Struct(Vec::with_capacity(len)))
    }
    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        variant: &'static str,
        len: usize,
    ) -> Result<Compound, TreeError> {
        Ok(Compound::StructVariant(variant, Vec::with_capacity(len)))
    }
}

impl Compound {
    fn push<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), TreeError> {
        let n = to_tree(v)?;
        match self {
            Compound::Seq(items) | Compound::Tuple(items) | Compound::TupleVariant(_, items) => {
                items.push(n);
                Ok(())
            }
            _ => Err(TreeError("internal: element outside a sequence".into())),
        }
    }
    fn field<T: Serialize + ?Sized>(&mut self, name: &'static str, v: &T) -> Result<(), TreeError> {
        let n = to_tree(v)?;
        match self {
            Compound::Struct(fs) | Compound::StructVariant(_, fs) => {
                fs.push((name, n));
                Ok(())
            }
            _ => Err(TreeError("internal: field outside a struct".into())),
        }
    }
    /// A field serde leaves out (at its default), kept as [`Node::Skipped`].
    fn skipped(&mut self, name: &'static str) -> Result<(), TreeError> {
        match self {
            Compound::Struct(fs) | Compound::StructVariant(_, fs) => {
                fs.push((name, Node::Skipped));
                Ok(())
            }
            _ => Err(TreeError("internal: field outside a struct".into())),
        }
    }
    fn finish(self) -> Result<Node, TreeError> {
        Ok(match self {
            Compound::Seq(items) => Node::Seq(items),
            Compound::Tuple(items) => Node::Tuple(items),
            Compound::TupleVariant(v, items) => Node::TupleVariant(v, items),
            Compound::Map(entries, _) => Node::Map(entries),
            Compound::Struct(fs) => Node::Struct(fs),
            Compound::StructVariant(v, fs) => Node::StructVariant(v, fs),
        })
    }
}

/// The sequence-like serializers: each element (or field) pushed, then the compound closed.
macro_rules! seq_like {
    ($($trait:ident :: $method:ident),* $(,)?) => {$(
        impl ser::$trait for Compound {
            type Ok = Node;
            type Error = TreeError;
            fn $method<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), TreeError> {
                self.push(v)
            }
            fn end(self) -> Result<Node, TreeError> {
                self.finish()
            }
        }
    )*};
}

seq_like!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field,
    SerializeTupleVariant::serialize_field,
);

impl ser::SerializeMap for Compound {
    type Ok = Node;
    type Error = TreeError;
    fn serialize_key<T: Serialize + ?Sized>(&mut self, k: &T) -> Result<(), TreeError> {
        let k = to_tree(k)?;
        match self {
            Compound::Map(_, key) => {
                *key = Some(k);
                Ok(())
            }
            _ => Err(TreeError("internal: key outside a map".into())),
        }
    }
    fn serialize_value<T: Serialize + ?Sized>(&mut self, v: &T) -> Result<(), TreeError> {
        let v = to_tree(v)?;
        match self {
            Compound::Map(entries, key) => {
                let k = key
                    .take()
                    .ok_or_else(|| TreeError("internal: value before key".into()))?;
                entries.push((k, v));
                Ok(())
            }
            _ => Err(TreeError("internal: value outside a map".into())),
        }
    }
    fn end(self) -> Result<Node, TreeError> {
        self.finish()
    }
}
impl ser::SerializeStruct for Compound {
    type Ok = Node;
    type Error = TreeError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        name: &'static str,
        v: &T,
    ) -> Result<(), TreeError> {
        self.field(name, v)
    }
    fn skip_field(&mut self, name: &'static str) -> Result<(), TreeError> {
        self.skipped(name)
    }
    fn end(self) -> Result<Node, TreeError> {
        self.finish()
    }
}
impl ser::SerializeStructVariant for Compound {
    type Ok = Node;
    type Error = TreeError;
    fn serialize_field<T: Serialize + ?Sized>(
        &mut self,
        name: &'static str,
        v: &T,
    ) -> Result<(), TreeError> {
        self.field(name, v)
    }
    fn skip_field(&mut self, name: &'static str) -> Result<(), TreeError> {
        self.skipped(name)
    }
    fn end(self) -> Result<Node, TreeError> {
        self.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::powertrain::blocks::battery::Battery;
    use crate::powertrain::blocks::controller::Controller;
    use crate::powertrain::blocks::engine::Engine;
    use crate::powertrain::blocks::motor::Motor;
    use std::path::Path;

    fn hybrid() -> TopologyFile {
        super::super::parse_file(Path::new("models/parallel_hybrid.ron")).unwrap()
    }

    fn edrive(f: &TopologyFile) -> &TopologyFile {
        match f.component("edrive") {
            Some(ComponentSpec::Sub(SubSpec::Inline(s))) => s,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn a_field_of_a_top_level_block_is_replaced_with_its_type() {
        let mut f = hybrid();
        apply_overrides(&mut f, &[("engine.max_power_w", "80000.0")]).unwrap();
        let e = f.component("engine").unwrap().params::<Engine>().unwrap();
        assert_eq!(e.max_power_w, 80000.0);
        // A struct variant's field, and an enum value.
        apply_overrides(
            &mut f,
            &[
                ("controller.strategy.soc_low", "0.35"),
                ("engine.on_at_start", "true"),
            ],
        )
        .unwrap();
        let c = f.component("controller").unwrap().params::<Controller>();
        let text = format!("{c:?}");
        assert!(text.contains("soc_low: 0.35"), "{text}");
        assert!(
            f.component("engine")
                .unwrap()
                .params::<Engine>()
                .unwrap()
                .on_at_start
        );
    }

    /// Regression (issue 15): `battery.battery.capacity = 11000` was refused ("invalid std
    /// identifier") where the field is `EnergyWh(…)`; a bare number keeps the variant, so a
    /// numeric sweep or optimisation variable can size a pack.
    #[test]
    fn a_bare_value_keeps_a_newtype_variant() {
        let mut f = hybrid();
        apply_overrides(&mut f, &[("edrive.battery.battery.capacity", "11000")]).unwrap();
        let b = edrive(&f)
            .component("battery")
            .unwrap()
            .params::<Battery>()
            .unwrap();
        let text = format!("{b:?}");
        assert!(text.contains("EnergyWh(11000.0)"), "{text}");
        // The variant written out still works, and a value of no variant is still refused.
        apply_overrides(
            &mut f,
            &[("edrive.battery.battery.capacity", "EnergyWh(9000.0)")],
        )
        .unwrap();
        let e = apply_overrides(&mut f, &[("edrive.battery.battery.capacity", "\"big\"")]);
        assert!(matches!(e, Err(OverrideError::BadValue { .. })), "{e:?}");
    }

    #[test]
    fn keys_reach_into_inline_sub_topologies_and_lists() {
        let mut f = hybrid();
        apply_overrides(
            &mut f,
            &[
                ("edrive.battery.initial_soc", "0.7"),
                ("edrive.battery.battery.soc_min", "0.25"),
                ("edrive.motor.efficiency.eff.0", "0.8"),
                // Through `Some(…)`.
                ("edrive.battery.battery.max_charge_power_w", "Some(1000.0)"),
            ],
        )
        .unwrap();
        let s = edrive(&f);
        let b = s.component("battery").unwrap().params::<Battery>().unwrap();
        assert_eq!(b.initial_soc, 0.7);
        let text = format!("{b:?}");
        assert!(text.contains("soc_min: 0.25"), "{text}");
        assert!(text.contains("max_charge_power_w: Some(1000.0)"), "{text}");
        let m = s.component("motor").unwrap().params::<Motor>().unwrap();
        let text = format!("{m:?}");
        assert!(text.contains("0.8, 0.88"), "{text}");
    }

    #[test]
    fn unknown_components_and_fields_say_what_exists() {
        let mut f = hybrid();
        let e = apply_overrides(&mut f, &[("engne.max_power_w", "1.0")]).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("set \"engne.max_power_w\""), "{m}");
        assert!(m.contains("did you mean \"engine\""), "{m}");
        assert!(m.contains("\"fuel_tank\""), "{m}");
        let e = apply_overrides(&mut f, &[("edrive.battery.initial_sco", "1.0")]).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("Battery parameters has no field \"initial_sco\""),
            "{m}"
        );
        assert!(m.contains("did you mean \"initial_soc\""), "{m}");
        assert!(m.contains("\"aux_w\""), "{m}");
        let e = apply_overrides(&mut f, &[("edrive.batery.aux_w", "1.0")]).unwrap_err();
        assert!(e.to_string().contains("in \"edrive\""), "{e}");
        // No field, a sub-topology without a component, an empty segment.
        for key in ["engine", "edrive", "engine..max_power_w"] {
            let e = apply_overrides(&mut f, &[(key, "1.0")]).unwrap_err();
            assert!(matches!(e, OverrideError::BadKey { .. }), "{key}: {e}");
        }
        // An option that is None cannot be entered.
        let e =
            apply_overrides(&mut f, &[("edrive.battery.battery.rc.r1_ohm", "1.0")]).unwrap_err();
        assert!(e.to_string().contains("None"), "{e}");
    }

    #[test]
    fn a_value_of_the_wrong_type_names_the_field_and_what_was_expected() {
        let mut f = hybrid();
        let e = apply_overrides(&mut f, &[("engine.max_power_w", "\"fast\"")]).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("engine.max_power_w"), "{m}");
        assert!(m.contains("field \"max_power_w\""), "{m}");
        assert!(m.to_lowercase().contains("float"), "{m}");
        // Unknown fields inside the value are refused (deny_unknown_fields holds).
        let e = apply_overrides(
            &mut f,
            &[(
                "engine.efficiency",
                "Map(x: [0.0, 1.0], eff: [0.3, 0.3], z: 1.0)",
            )],
        )
        .unwrap_err();
        assert!(e.to_string().contains("`z`"), "{e}");
        // Not one value: it cannot escape its field.
        let e = apply_overrides(&mut f, &[("engine.max_power_w", "1.0, aux_w: 5.0")]).unwrap_err();
        assert!(e.to_string().contains("not one RON value"), "{e}");
        // Nothing was changed by the failed overrides.
        let e = f.component("engine").unwrap().params::<Engine>().unwrap();
        assert_eq!(e.max_power_w, 90000.0);
        assert_eq!(e.aux_w, 0.0);
    }

    #[test]
    fn keys_into_a_file_sub_topology_are_handed_to_its_inclusion() {
        let mut f = TopologyFile::new("t").sub(
            "genset",
            SubSpec::File {
                path: "genset.ron".into(),
                set: Vec::new(),
            },
        );
        apply_overrides(&mut f, &[("genset.engine.max_power_w", "1.0")]).unwrap();
        let Some(ComponentSpec::Sub(SubSpec::File { set, .. })) = f.component("genset") else {
            panic!("{f:?}");
        };
        assert_eq!(set.len(), 1);
        assert_eq!(set[0].segments(), ["engine", "max_power_w"]);
        assert_eq!(set[0].key, "genset.engine.max_power_w");
    }

    #[test]
    fn the_tree_prints_back_to_the_same_parameters() {
        let f = hybrid();
        for (_, spec) in &f.components {
            let ComponentSpec::Block(b) = spec else {
                continue;
            };
            let mut text = String::new();
            b.params_tree().unwrap().print(&mut text);
            let back = b.with_params_ron(&text).unwrap();
            assert_eq!(back.to_ron().unwrap(), b.to_ron().unwrap());
        }
    }
}

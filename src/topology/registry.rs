//! The block registry: which block types a topology may name, and how each is read from RON.
//!
//! The built-in blocks ([`Registry::builtin`]) and a user's own go through the same door: a
//! type implementing [`BlockType`] is [registered](Registry::register) under its
//! [`NAME`](BlockType::NAME), and a component `("x", Name((…)))` is then parsed into a
//! [`BlockSpec`] holding its typed parameters, validated, described and built through that
//! type. Nothing in the loader knows a block by its name.

use std::any::{Any, TypeId};
use std::fmt;
use std::marker::PhantomData;

use serde::de::{self, DeserializeSeed, EnumAccess, VariantAccess, Visitor};

use super::overrides::{Node, TreeError};
use crate::devs::{Coupled, Time};
use crate::powertrain::block::{
    BlockError, BlockKind, BlockType, BlockVtable, BuildContext, Need, Probe, Quantities,
};
use crate::powertrain::blocks::battery::Battery;
use crate::powertrain::blocks::bus::DcBus;
use crate::powertrain::blocks::controller::Controller;
use crate::powertrain::blocks::converter::{Generator, Inverter};
use crate::powertrain::blocks::dcdc::DcDc;
use crate::powertrain::blocks::driver::Driver;
use crate::powertrain::blocks::engine::Engine;
use crate::powertrain::blocks::fuel_tank::FuelTank;
use crate::powertrain::blocks::motor::Motor;
use crate::powertrain::blocks::road::Road;
use crate::powertrain::blocks::splitter::Splitter;
use crate::powertrain::blocks::wheels::Wheels;
use crate::powertrain::{Msg, Vehicle};

/// The component name reserved for nested topologies (`Sub(File("x.ron"))`).
pub(crate) const SUB: &str = "Sub";

/// Why a block type could not be registered.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum RegistryError {
    /// Another type is registered under this name.
    #[error("a block type named `{0}` is already registered")]
    Duplicate(&'static str),
    /// The name is not a RON identifier, or is the reserved `Sub`.
    #[error("`{0}` cannot name a block type: it must be a RON identifier other than `Sub`")]
    InvalidName(&'static str),
}

/// A parser of one block type's components: RON text `Name((…))` to a [`BlockSpec`].
type Parse = fn(&str, &ron::Options) -> Result<BlockSpec, ron::error::SpannedError>;

#[derive(Clone, Copy)]
struct Entry {
    name: &'static str,
    parse: Parse,
}

/// The block types a topology may name. The built-in blocks and a user's own alike: a type
/// implementing [`BlockType`] is [registered](Registry::register) under its
/// [`NAME`](BlockType::NAME), and a component `("x", Name((…)))` is then read into a
/// [`BlockSpec`] holding its typed parameters, validated, described and built through that
/// type. `Default` is [`Registry::builtin`].
///
/// ```
/// use evdevs::topology::Registry;
/// let r = Registry::builtin();
/// assert!(r.contains("Battery") && r.contains("Wheels"));
/// assert!(!r.contains("Sub"));
/// ```
#[derive(Clone)]
pub struct Registry {
    /// Sorted by name.
    entries: Vec<Entry>,
}

impl Default for Registry {
    fn default() -> Self {
        Registry::builtin()
    }
}

impl fmt::Debug for Registry {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.names()).finish()
    }
}

impl Registry {
    /// A registry with no block types.
    pub fn empty() -> Registry {
        Registry {
            entries: Vec::new(),
        }
    }

    /// The built-in blocks: Battery, Controller, DcBus, DcDc, Driver, Engine, FuelTank,
    /// Generator, Inverter, Motor, Road, Splitter and Wheels.
    pub fn builtin() -> Registry {
        let mut entries = vec![
            entry::<Battery>(),
            entry::<Controller>(),
            entry::<DcBus>(),
            entry::<DcDc>(),
            entry::<Driver>(),
            entry::<Engine>(),
            entry::<FuelTank>(),
            entry::<Generator>(),
            entry::<Inverter>(),
            entry::<Motor>(),
            entry::<Road>(),
            entry::<Splitter>(),
            entry::<Wheels>(),
        ];
        entries.sort_by_key(|e| e.name);
        Registry { entries }
    }

    /// Registers block type `B` under [`B::NAME`](BlockType::NAME).
    pub fn register<B: BlockType>(&mut self) -> Result<&mut Self, RegistryError> {
        let name = B::NAME;
        if !is_identifier(name) || name == SUB {
            return Err(RegistryError::InvalidName(name));
        }
        match self.entries.binary_search_by(|e| e.name.cmp(name)) {
            Ok(_) => Err(RegistryError::Duplicate(name)),
            Err(i) => {
                self.entries.insert(i, entry::<B>());
                Ok(self)
            }
        }
    }

    /// The registered names, sorted.
    pub fn names(&self) -> impl Iterator<Item = &'static str> + '_ {
        self.entries.iter().map(|e| e.name)
    }

    /// Whether a block type is registered under `name`.
    pub fn contains(&self, name: &str) -> bool {
        self.entry(name).is_some()
    }

    fn entry(&self, name: &str) -> Option<&Entry> {
        self.entries
            .binary_search_by(|e| e.name.cmp(name))
            .ok()
            .map(|i| &self.entries[i])
    }

    /// Parses the RON text of a component of type `name` (`Name((…))`) with `options`, or
    /// `None` when no such type is registered. Error spans are relative to `text`.
    pub(crate) fn parse(
        &self,
        name: &str,
        text: &str,
        options: &ron::Options,
    ) -> Option<Result<BlockSpec, ron::error::SpannedError>> {
        self.entry(name).map(|e| (e.parse)(text, options))
    }
}

fn entry<B: BlockType>() -> Entry {
    Entry {
        name: B::NAME,
        parse: parse::<B>,
    }
}

/// Whether `s` is a RON identifier (ASCII letter or `_`, then letters, digits, `_`).
pub(crate) fn is_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    matches!(chars.next(), Some(c) if c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Reads `Name(params)` as `B`'s parameters (the name was matched by the caller).
fn parse<B: BlockType>(
    text: &str,
    options: &ron::Options,
) -> Result<BlockSpec, ron::error::SpannedError> {
    let params = options.from_str_seed(text, Tagged::<B>(PhantomData))?;
    Ok(BlockSpec::new::<B>(params))
}

/// Deserialises the newtype variant `B::NAME(params)`.
struct Tagged<B>(PhantomData<B>);

impl<'de, B: BlockType> DeserializeSeed<'de> for Tagged<B> {
    type Value = B::Params;
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<B::Params, D::Error> {
        d.deserialize_enum("ComponentSpec", &[B::NAME], self)
    }
}

impl<'de, B: BlockType> Visitor<'de> for Tagged<B> {
    type Value = B::Params;
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}((…))", B::NAME)
    }
    fn visit_enum<A: EnumAccess<'de>>(self, data: A) -> Result<B::Params, A::Error> {
        // The name was matched by the caller; read it as an identifier (not as a value).
        let (_, variant) = data.variant_seed(Identifier)?;
        variant.newtype_variant::<B::Params>()
    }
}

/// Reads an enum variant's name.
struct Identifier;

impl<'de> DeserializeSeed<'de> for Identifier {
    type Value = ();
    fn deserialize<D: de::Deserializer<'de>>(self, d: D) -> Result<(), D::Error> {
        d.deserialize_identifier(self)
    }
}

impl<'de> Visitor<'de> for Identifier {
    type Value = ();
    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("a block type name")
    }
    fn visit_str<E: de::Error>(self, _: &str) -> Result<(), E> {
        Ok(())
    }
}

/// What building one component produced, besides the model added to the coupled model.
pub(crate) struct Built {
    /// Its block kind.
    pub kind: BlockKind,
    /// Ledger and probe access.
    pub vtable: BlockVtable,
    /// Its inputs that must be coupled: `(port, need)`.
    pub needs: Vec<(String, Need)>,
    /// The quantities it reports at t = 0.
    pub quantities: Quantities,
    /// Its output port names.
    pub outputs: Vec<String>,
    /// Its input port names.
    pub inputs: Vec<String>,
    /// The message kind of each input, in the order of `inputs` (scripted events are checked
    /// against it).
    pub input_kinds: Vec<String>,
    /// The ranges its inputs accept ([`Block::input_bounds`](crate::powertrain::Block::input_bounds)).
    pub input_bounds: Vec<(String, f64, f64)>,
}

/// The type-erased operations of a [`BlockSpec`].
trait ErasedSpec: fmt::Debug + Send + Sync {
    fn name(&self) -> &'static str;
    fn block_type(&self) -> TypeId;
    fn validate(&self) -> Result<(), BlockError>;
    fn describe(&self, vehicle: &mut Vehicle);
    fn time_steps(&self) -> Vec<(&'static str, f64)>;
    fn build_into(
        &self,
        name: &str,
        ctx: &BuildContext<'_>,
        into: &mut Coupled<Msg>,
    ) -> Result<Built, BlockError>;
    fn to_ron(&self) -> Result<String, ron::Error>;
    fn to_ron_pretty(&self) -> Result<String, ron::Error>;
    fn to_tree(&self) -> Result<Node, TreeError>;
    fn with_params_ron(&self, text: &str) -> Result<Box<dyn ErasedSpec>, ron::error::SpannedError>;
    fn clone_box(&self) -> Box<dyn ErasedSpec>;
    fn as_any(&self) -> &dyn Any;
    fn as_any_mut(&mut self) -> &mut dyn Any;
}

/// `B`'s parameters.
struct Typed<B: BlockType> {
    params: B::Params,
    block: PhantomData<fn() -> B>,
}

impl<B: BlockType> fmt::Debug for Typed<B> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_tuple(B::NAME).field(&self.params).finish()
    }
}

impl<B: BlockType> ErasedSpec for Typed<B> {
    fn name(&self) -> &'static str {
        B::NAME
    }
    fn block_type(&self) -> TypeId {
        TypeId::of::<B>()
    }
    fn validate(&self) -> Result<(), BlockError> {
        B::validate(&self.params)
    }
    fn describe(&self, vehicle: &mut Vehicle) {
        B::describe(&self.params, vehicle)
    }
    fn time_steps(&self) -> Vec<(&'static str, f64)> {
        B::time_steps(&self.params)
    }
    fn build_into(
        &self,
        name: &str,
        ctx: &BuildContext<'_>,
        into: &mut Coupled<Msg>,
    ) -> Result<Built, BlockError> {
        let block = B::build(&self.params, ctx)?;
        let needs = block
            .input_ports()
            .iter()
            .zip(block.input_needs())
            .filter(|(_, n)| **n != Need::Optional)
            .map(|(p, n)| (p.name.to_string(), *n))
            .collect();
        let outputs = block
            .output_ports()
            .iter()
            .map(|p| p.name.to_string())
            .collect();
        let inputs = block
            .input_ports()
            .iter()
            .map(|p| p.name.to_string())
            .collect();
        let input_kinds = block
            .input_ports()
            .iter()
            .map(|p| p.kind.to_string())
            .collect();
        let input_bounds = block
            .input_bounds()
            .iter()
            .map(|&(p, lo, hi)| (p.to_string(), lo, hi))
            .collect();
        let mut quantities = Quantities::default();
        block.probe(
            Time::ZERO,
            &mut Probe::new(&mut Vec::new(), &mut quantities),
        );
        into.add_atomic(name, block);
        Ok(Built {
            kind: BlockKind::of::<B>(B::NAME),
            vtable: BlockVtable::of::<B>(),
            needs,
            quantities,
            outputs,
            inputs,
            input_kinds,
            input_bounds,
        })
    }
    fn to_ron(&self) -> Result<String, ron::Error> {
        Ok(format!("{}({})", B::NAME, ron::to_string(&self.params)?))
    }
    fn to_ron_pretty(&self) -> Result<String, ron::Error> {
        let config = ron::ser::PrettyConfig::new()
            .indentor("    ")
            .struct_names(false)
            .separate_tuple_members(false)
            .compact_arrays(true);
        Ok(format!(
            "{}({})",
            B::NAME,
            ron::ser::to_string_pretty(&self.params, config)?
        ))
    }
    fn to_tree(&self) -> Result<Node, TreeError> {
        super::overrides::to_tree(&self.params)
    }
    fn with_params_ron(&self, text: &str) -> Result<Box<dyn ErasedSpec>, ron::error::SpannedError> {
        let params: B::Params = ron::Options::default().from_str(text)?;
        Ok(Box::new(Typed::<B> {
            params,
            block: PhantomData,
        }))
    }
    fn clone_box(&self) -> Box<dyn ErasedSpec> {
        Box::new(Typed::<B> {
            params: self.params.clone(),
            block: PhantomData,
        })
    }
    fn as_any(&self) -> &dyn Any {
        &self.params
    }
    fn as_any_mut(&mut self) -> &mut dyn Any {
        &mut self.params
    }
}

/// A block component: a registered block type and its parameters, as read from RON
/// (`Motor((max_power_w: …))`) or written in code ([`BlockSpec::new`]).
pub struct BlockSpec(Box<dyn ErasedSpec>);

impl BlockSpec {
    /// A component of block type `B` with `params`.
    pub fn new<B: BlockType>(params: B::Params) -> BlockSpec {
        BlockSpec(Box::new(Typed::<B> {
            params,
            block: PhantomData,
        }))
    }
    /// The block type's RON name.
    pub fn type_name(&self) -> &'static str {
        self.0.name()
    }
    /// The parameters, if the block type is `B` (the Inverter and the Generator share a
    /// parameter type: `params::<Inverter>()` is `None` for a Generator).
    pub fn params<B: BlockType>(&self) -> Option<&B::Params> {
        if self.is::<B>() {
            self.0.as_any().downcast_ref()
        } else {
            None
        }
    }
    /// The parameters, mutable, if the block type is `B`.
    pub fn params_mut<B: BlockType>(&mut self) -> Option<&mut B::Params> {
        if self.is::<B>() {
            self.0.as_any_mut().downcast_mut()
        } else {
            None
        }
    }
    /// Whether the block type is `B`.
    pub fn is<B: BlockType>(&self) -> bool {
        self.0.block_type() == TypeId::of::<B>()
    }
    /// Checks the parameters.
    pub fn validate(&self) -> Result<(), BlockError> {
        self.0.validate()
    }
    /// Offers the component's facts.
    pub fn describe(&self, vehicle: &mut Vehicle) {
        self.0.describe(vehicle)
    }
    /// The component's time-step parameters \[s\] by field ([`BlockType::time_steps`]).
    pub fn time_steps(&self) -> Vec<(&'static str, f64)> {
        self.0.time_steps()
    }
    /// The component as RON, `Name((…))`.
    pub fn to_ron(&self) -> Result<String, ron::Error> {
        self.0.to_ron()
    }
    /// The component as RON, `Name((…))`, one field per line (indented by four spaces).
    pub fn to_ron_pretty(&self) -> Result<String, ron::Error> {
        self.0.to_ron_pretty()
    }
    /// The parameters as a tree that keeps structs, variants and options (for overrides).
    pub(crate) fn params_tree(&self) -> Result<Node, TreeError> {
        self.0.to_tree()
    }
    /// A spec of the same block type with parameters read from RON `text` (`(field: …)`).
    pub(crate) fn with_params_ron(
        &self,
        text: &str,
    ) -> Result<BlockSpec, ron::error::SpannedError> {
        self.0.with_params_ron(text).map(BlockSpec)
    }
    pub(crate) fn build_into(
        &self,
        name: &str,
        ctx: &BuildContext<'_>,
        into: &mut Coupled<Msg>,
    ) -> Result<Built, BlockError> {
        self.0.build_into(name, ctx, into)
    }
}

impl Clone for BlockSpec {
    fn clone(&self) -> Self {
        BlockSpec(self.0.clone_box())
    }
}

impl fmt::Debug for BlockSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::powertrain::blocks::converter::InverterParams;

    #[test]
    fn builtin_names_are_sorted_unique_and_sub_is_reserved() {
        let r = Registry::builtin();
        let names: Vec<_> = r.names().collect();
        assert_eq!(
            names,
            [
                "Battery",
                "Controller",
                "DcBus",
                "DcDc",
                "Driver",
                "Engine",
                "FuelTank",
                "Generator",
                "Inverter",
                "Motor",
                "Road",
                "Splitter",
                "Wheels"
            ]
        );
        let mut r2 = r.clone();
        assert_eq!(
            r2.register::<Motor>().unwrap_err(),
            RegistryError::Duplicate("Motor")
        );
        assert!(is_identifier("DcDc_2") && !is_identifier("2x") && !is_identifier("a-b"));
    }

    #[test]
    fn a_spec_parses_with_its_type_and_round_trips_through_ron() {
        let r = Registry::builtin();
        let s = r
            .parse(
                "Inverter",
                "Inverter((efficiency: 0.95))",
                &ron::Options::default(),
            )
            .unwrap()
            .unwrap();
        assert_eq!(s.type_name(), "Inverter");
        assert!(s.is::<Inverter>() && !s.is::<Generator>());
        assert_eq!(s.params::<Inverter>().unwrap().efficiency, 0.95);
        assert!(s.params::<Generator>().is_none());
        let text = s.to_ron().unwrap();
        let back = r
            .parse("Inverter", &text, &ron::Options::default())
            .unwrap()
            .unwrap();
        assert_eq!(
            back.params::<Inverter>(),
            Some(&InverterParams { efficiency: 0.95 })
        );
        let e = r
            .parse(
                "Inverter",
                "Inverter((efficency: 0.95))",
                &ron::Options::default(),
            )
            .unwrap()
            .unwrap_err();
        assert!(e.to_string().contains("efficency"), "{e}");
        assert!(r
            .parse("Nope", "Nope(())", &ron::Options::default())
            .is_none());
        let mut s = s;
        s.params_mut::<Inverter>().unwrap().efficiency = 0.9;
        assert_eq!(s.params::<Inverter>().unwrap().efficiency, 0.9);
    }
}

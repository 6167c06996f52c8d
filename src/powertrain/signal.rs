//! The messages powertrain blocks exchange, and the kinds of their ports.
//!
//! Every physical quantity travels as [`Msg::Value`] in SI units; the port's *kind* (one of the
//! constants below) says which quantity it is, and the kernel refuses to couple ports of different
//! kinds when the topology is built. Values are held: a block keeps the last value received on
//! each input until a new one arrives (zero-order hold between events).

use serde::{Deserialize, Serialize};

use crate::devs::PortDecl;

/// Driving style of the [`Driver`](crate::powertrain) block.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DriverStyle {
    /// Gentle: acceleration demand limited, lower gains.
    Eco,
    /// The default cycle follower.
    #[default]
    Normal,
    /// Hard: higher gains, full power allowed.
    Aggressive,
}

/// A powertrain message. In event scripts: `Value(0.5)`, `Flag(true)`, `Style(Eco)`, `Release`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Msg {
    /// A physical quantity in SI units (the port's kind names it).
    Value(f64),
    /// An on/off command (engine inhibit, engine on).
    Flag(bool),
    /// A driving-style change.
    Style(DriverStyle),
    /// End of a manual override (pedal or brake): the driver follows the cycle again.
    Release,
}

impl Msg {
    /// The value of a [`Msg::Value`].
    pub fn value(&self) -> Option<f64> {
        match self {
            Msg::Value(v) => Some(*v),
            _ => None,
        }
    }
    /// The value of a [`Msg::Flag`].
    pub fn flag(&self) -> Option<bool> {
        match self {
            Msg::Flag(b) => Some(*b),
            _ => None,
        }
    }
}

/// Power \[W\]. Positive flows towards the wheels (discharging a battery, motoring, traction).
pub const POWER_W: &str = "power_w";
/// Speed [m/s].
pub const SPEED_MPS: &str = "speed_mps";
/// Position along the road \[m\].
pub const POSITION_M: &str = "position_m";
/// Road grade, rise over run [-].
pub const GRADE: &str = "grade";
/// State of charge [-], 0..1.
pub const SOC: &str = "soc";
/// Voltage \[V\].
pub const VOLTAGE_V: &str = "voltage_v";
/// Current \[A\], positive discharging.
pub const CURRENT_A: &str = "current_a";
/// A fraction [-] in 0..1 (pedal or brake override).
pub const FRACTION: &str = "fraction";
/// On/off flags.
pub const FLAG: &str = "flag";
/// Driver style events.
pub const STYLE: &str = "style";
/// Temperature [°C].
pub const TEMPERATURE_C: &str = "temperature_c";
/// Fuel mass \[kg\].
pub const FUEL_KG: &str = "fuel_kg";

/// Every signal kind above, plus `any` (matches all): the kinds a topology's own ports may
/// declare.
pub const KINDS: [&str; 13] = [
    POWER_W,
    SPEED_MPS,
    POSITION_M,
    GRADE,
    SOC,
    VOLTAGE_V,
    CURRENT_A,
    FRACTION,
    FLAG,
    STYLE,
    TEMPERATURE_C,
    FUEL_KG,
    crate::devs::ANY_KIND,
];

/// Shorthand for a port declaration of a kind.
pub const fn port(name: &'static str, kind: &'static str) -> PortDecl {
    PortDecl::new(name, kind)
}

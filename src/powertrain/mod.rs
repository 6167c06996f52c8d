//! Powertrain building blocks.
//!
//! * [`map`]: validated lookup tables — [`EfficiencyMap`] (constant or piecewise-linear over
//!   load fraction), [`Table1D`] (e.g. OCV(SOC)) and the bilinear [`Table2D`] (e.g. battery
//!   efficiency over C-rate × temperature).
//! * [`battery_model`]: battery physics — energy bucket, internal resistance with optional
//!   1-RC branch and lumped thermal model, power limits and loss accounting ([`BatteryParams`]).
//! * [`machine`]: [`ElectricMachine`], [`Engine`] and fixed-efficiency [`Converter`]s
//!   (FASTSim conventions, paper eqs. 1, 2, 8, 9).
//! * [`road_load`]: longitudinal dynamics — aero, rolling and grade forces, `dv/dt`, the
//!   traction limit and the closed-form coast-down, with the [`RoadLoad`] parameter set.
//!
//! The blocks (Driver, Road, Controller, FuelTank, Engine, Generator, Battery, Inverter, Motor,
//! Wheels; DESIGN §4) build on these, one module per block.

pub mod battery_model;
pub mod block;
pub mod ledger;
pub mod machine;
pub mod map;
pub mod road_load;
pub mod signal;

pub use battery_model::{
    BatteryError, BatteryParams, BatteryState, Capacity, ChargeEfficiency, CurrentSolve, Ocv,
    PowerBalance, RcBranch, ThermalParams,
};
pub use machine::{Clamped, Converter, ElectricMachine, Engine, MachineError, TorqueLimit};
pub use block::{Block, BlockVtable};
pub use ledger::Ledger;
pub use signal::{DriverStyle, Msg};
pub use map::{EfficiencyMap, MapError, Table1D, Table2D};
pub use road_load::{CoastDown, DriveType, RoadLoad, RoadLoadError, RotatingMass, Traction};

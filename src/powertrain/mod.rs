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

pub mod battery;
pub mod battery_model;
pub mod block;
pub mod controller;
pub mod driver;
pub mod engine;
pub mod fuel_tank;
pub mod generator;
pub mod held;
pub mod inverter;
pub mod ledger;
pub mod machine;
pub mod map;
pub mod memo;
pub mod motor;
pub mod param;
pub mod road;
pub mod road_load;
pub mod signal;
pub mod wheels;

pub use battery::{Battery, BatteryBlockError, BatteryBlockParams};
pub use battery_model::{
    BatteryError, BatteryParams, BatteryState, Capacity, ChargeEfficiency, CurrentSolve, Ocv,
    PowerBalance, RcBranch, ThermalParams,
};
pub use block::{Block, BlockVtable};
pub use controller::{Controller, ControllerContext, ControllerError, ControllerParams, Strategy};
pub use driver::{Driver, DriverError, DriverParams};
pub use engine::{EngineBlock, EngineParams};
pub use fuel_tank::{FuelTank, FuelTankParams};
pub use generator::{Generator, GeneratorParams};
pub use inverter::{Inverter, InverterParams};
pub use ledger::Ledger;
pub use machine::{Clamped, Converter, ElectricMachine, Engine, MachineError, TorqueLimit};
pub use map::{EfficiencyMap, MapError, Table1D, Table2D};
pub use motor::{Motor, MotorParams};
pub use param::ParamError;
pub use road::{GradeProfile, Road, RoadError, RoadParams};
pub use road_load::{CoastDown, DriveType, RoadLoad, RoadLoadError, RotatingMass, Traction};
pub use signal::{DriverStyle, Msg};
pub use wheels::{Wheels, WheelsError, WheelsParams};

//! The powertrain: the blocks of a dynamic electric vehicle and what they share.
//!
//! Three layers, each depending only on the ones before it:
//!
//! * [`physics`] — the equations, with units and no DEVS machinery: efficiency maps, machines,
//!   battery models, road load.
//! * the protocol every block speaks — [`signal`] (the [`Msg`] type and the port kinds),
//!   [`ledger`] (the energy [`Ledger`]), [`block`] (the [`Block`] contract: ports, probes,
//!   standard quantities, and how a block is built from RON, [`BlockType`]), [`vehicle`] (the
//!   facts blocks of one topology share) and [`param`] (parameter checks).
//! * [`blocks`] — Driver, Road, Controller, FuelTank, Engine, Generator, Inverter, Battery, Motor
//!   and Wheels (DESIGN §4), one module each.

pub mod block;
pub mod blocks;
pub mod ledger;
pub mod param;
pub mod physics;
pub mod signal;
pub mod vehicle;

// Module paths from before the physics/blocks split.
pub use blocks::converter as generator;
pub use blocks::converter as inverter;
pub use blocks::{battery, controller, driver, engine, fuel_tank, held, memo, motor, road, wheels};
pub use physics::battery as battery_model;
pub use physics::{machine, map, road_load};

pub use block::{
    Block, BlockError, BlockKind, BlockType, BlockVtable, BuildContext, Need, Probe, Quantities,
    Quantity,
};
pub use blocks::battery::{Battery, BatteryError, BatteryParams};
pub use blocks::controller::{
    Controller, ControllerContext, ControllerError, ControllerParams, Strategy,
};
pub use blocks::converter::{Generator, GeneratorParams, Inverter, InverterParams};
pub use blocks::driver::{Driver, DriverError, DriverParams};
pub use blocks::engine::{Engine, EngineParams, PowerRamp};
pub use blocks::fuel_tank::{FuelTank, FuelTankParams};
pub use blocks::motor::{Motor, MotorParams};
pub use blocks::road::{GradeProfile, Road, RoadError, RoadParams};
pub use blocks::wheels::{Wheels, WheelsError, WheelsParams};
pub use ledger::Ledger;
pub use param::ParamError;
pub use physics::battery::{
    BatteryModel, BatteryModelError, BatteryState, Capacity, ChargeEfficiency, CurrentSolve, Ocv,
    PowerBalance, RcBranch, ThermalParams,
};
pub use physics::machine::{
    Clamped, CombustionEngine, Converter, ElectricMachine, MachineError, TorqueLimit,
};
pub use physics::map::{EfficiencyMap, MapError, Table1D, Table2D};
pub use physics::road_load::{
    CoastDown, DriveType, RoadLoad, RoadLoadError, RotatingMass, Traction,
};
pub use signal::{DriverStyle, Msg};
pub use vehicle::Vehicle;

//! # evdevs
//!
//! A Parallel-DEVS simulation framework for electric and hybrid vehicle powertrains: a DEVS
//! kernel ([`devs`]), continuous blocks integrated between events with RK4 or RK45 and state
//! events located in time ([`ode`]), the blocks of a vehicle exchanging power messages
//! ([`powertrain`]), topologies written in RON or in code ([`topology`]), drive cycles
//! ([`cycle`]), and a run loop that records a time series and closes an energy ledger into a
//! summary ([`run`], [`report`]).
//!
//! ## Tutorial: a small electric car in code
//!
//! A topology is a list of named components — each a block type with its parameters — and the
//! couplings between their ports. The one below is a battery-electric car: the Driver follows
//! the cycle and asks for wheel power, the Controller turns it into a motor request within the
//! battery's limits, the Motor draws electrical power through the Inverter from the Battery,
//! and the Wheels integrate the vehicle's motion and report speed and position back.
//!
//! ```text
//!   driver ─demand_w─► controller ─motor_w─► motor ─shaft_w─► wheels ─speed_mps─┐
//!     ▲                  ▲   ▲                 │elec_w                          │
//!     │                  │   └──max_*_w──┐     ▼                                │
//!     │                  │            battery ◄─dc_w─ inverter                  │
//!     └──────────────────┴──────────────────────────────────────────────────────┘
//! ```
//!
//! ```
//! use std::path::Path;
//!
//! use evdevs::cycle::DriveCycle;
//! use evdevs::powertrain::{
//!     Battery, Controller, ControllerParams, Driver, DriverParams, EfficiencyMap, Inverter,
//!     InverterParams, Motor, MotorParams, RoadLoad, Strategy, Wheels, WheelsParams,
//! };
//! use evdevs::run::{run, RunOptions};
//! use evdevs::topology::{build, LoadOptions, TopologyFile};
//!
//! // Parameters are plain structs (units in their names) or the same RON as in a file.
//! let motor = MotorParams {
//!     max_power_w: 80_000.0,
//!     efficiency: EfficiencyMap::constant(0.92)?,
//!     regen_efficiency: None,
//!     torque_limit: None,
//!     min_speed_mps: 0.1,
//! };
//! let battery = ron::from_str(
//!     "(battery: (capacity: EnergyWh(30000.0), ocv: Constant(360.0)), initial_soc: 0.9)",
//! )?;
//! let wheels = WheelsParams::new(RoadLoad {
//!     mass_kg: 1400.0,
//!     rotating_mass: Default::default(),
//!     drag_coef: 0.29,
//!     frontal_area_m2: 2.2,
//!     air_density_kg_m3: 1.2,
//!     rolling_coef: 0.008,
//!     g_mps2: 9.81,
//!     traction: None,
//! });
//!
//! let car = TopologyFile::new("tiny_bev")
//!     .block::<Driver>("driver", DriverParams::default())
//!     .block::<Controller>("controller", ControllerParams::new(Strategy::Bev))
//!     .block::<Battery>("battery", battery)
//!     .block::<Inverter>("inverter", InverterParams { efficiency: 0.95 })
//!     .block::<Motor>("motor", motor)
//!     .block::<Wheels>("wheels", wheels)
//!     .couple("driver.demand_w", "controller.demand_w")
//!     .couple("controller.motor_w", "motor.request_w")
//!     .couple("controller.brake_w", "wheels.brake_w")
//!     .couple("motor.shaft_w", "wheels.motor_w")
//!     .couple("motor.elec_w", "inverter.ac_w")
//!     .couple("inverter.dc_w", "battery.load_w")
//!     .couple("battery.soc", "controller.soc")
//!     .couple("battery.max_discharge_w", "controller.max_discharge_w")
//!     .couple("battery.max_charge_w", "controller.max_charge_w")
//!     .couple("wheels.speed_mps", "driver.speed_mps")
//!     .couple("wheels.speed_mps", "controller.speed_mps");
//!
//! // A cycle: (time [s], speed [m/s]) points, linear in between; or `DriveCycle::bundled("udds")`.
//! let cycle = DriveCycle::from_points("ramp", &[(0.0, 0.0), (20.0, 15.0), (60.0, 15.0), (80.0, 0.0)])?;
//! let opts = LoadOptions { cycle: Some(cycle), ..LoadOptions::default() };
//! let mut model = build(car, Path::new("tiny_bev.ron"), &opts)?;
//!
//! let result = run(&mut model, &RunOptions::default())?;
//! let s = &result.summary;
//! assert!((s.distance_km - 0.9).abs() < 0.01, "{} km", s.distance_km); // 900 m of ramps and cruise
//! assert!(s.battery_wh_per_km > 50.0 && s.battery_wh_per_km < 200.0);
//! assert!(s.soc_final.unwrap() < 0.9);
//! assert!(s.max_trace_miss_mps < 0.5);
//! assert!(s.energy_balance_rel_error < 1e-6); // every joule accounted for
//! // The series: the standard columns, then every block's own.
//! assert_eq!(result.series.columns[..3], ["time_s", "target_mps", "speed_mps"]);
//! assert!(result.series.column("battery.soc").is_some());
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! The same topology in RON is what `models/*.ron` hold (see `docs/MODELS.md`);
//! [`topology::load`] reads one, and `evdevs run` runs one from the command line. A block of
//! your own implements [`powertrain::Block`] and [`powertrain::BlockType`] and is registered
//! with a [`topology::Registry`] (`examples/custom_block.rs`).
//!
//! ## Layers
//!
//! Each module depends only on the ones above it in this list (`docs/ARCHITECTURE.md` has the
//! code map and its invariants):
//!
//! * [`devs`] — the Parallel-DEVS kernel: atomic and coupled models, ports, exact time,
//!   the flattened simulation and its scheduler. Knows nothing of vehicles.
//! * [`ode`] — integrators (Euler, RK4, RK45), zero-crossing location, and the [`ode::Hybrid`]
//!   atomic model around a continuous system.
//! * [`table`] — validated interpolation tables, shared by cycles and physics.
//! * [`cycle`] — drive cycles.
//! * [`powertrain`] — physics, the block protocol and contract, and the blocks.
//! * [`topology`] — topologies in RON and in code, the block registry, event scripts, the
//!   built [`topology::Model`].
//! * [`report`] — series, summary and plot outputs.
//! * [`run`] — the run loop.
//! * [`devstone`] — the DEVStone kernel benchmark models.
//!
//! The `evdevs` command line lives in `src/bin/evdevs/` behind the default `cli` feature;
//! `cargo build --lib --no-default-features` builds the library without its dependencies.

pub mod cycle;
pub mod devs;
pub mod devstone;
pub mod import;
pub mod ode;
pub mod powertrain;
pub mod report;
pub mod run;
pub mod studies;
pub mod table;
pub mod text;
pub mod topology;

//! Powertrain physics, free of any DEVS machinery: plain functions and parameter types with
//! units, which the [blocks](super::blocks) wrap into models and the controller's strategies
//! query for their limits.
//!
//! * [`map`] — efficiency maps over load fraction ([`EfficiencyMap`](map::EfficiencyMap)).
//! * [`machine`] — [`ElectricMachine`](machine::ElectricMachine),
//!   [`CombustionEngine`](machine::CombustionEngine) and fixed-efficiency
//!   [`Converter`](machine::Converter)s (FASTSim conventions, paper eqs. 1, 2, 8, 9).
//! * [`battery`] — battery equations: energy bucket, internal resistance with optional 1-RC
//!   branch and lumped thermal model, power limits and loss accounting
//!   ([`BatteryModel`](battery::BatteryModel)).
//! * [`road_load`] — longitudinal dynamics: aero, rolling and grade forces, `dv/dt`, the
//!   traction limit (per axle, with static load transfer) and the closed-form coast-down
//!   ([`RoadLoad`](road_load::RoadLoad)).
//! * [`sharing`] — sharing a DC bus's net demand between packs ([`Sharing`](sharing::Sharing)).
//! * [`split`] — the efficiency-optimal division of a traction request between two machines.
//!
//! Architecture invariant: nothing here names a block, a port or a message; it depends only on
//! [`crate::table`] and [`param`](super::param).

pub mod battery;
pub mod grade;
pub mod machine;
pub mod map;
pub mod road_load;
pub mod sharing;
pub mod split;

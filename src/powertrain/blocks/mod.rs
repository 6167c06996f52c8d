//! The powertrain blocks (DESIGN §4): each an atomic DEVS model on [`Msg`](super::Msg)
//! implementing the [block contract](super::block), one module per block.
//!
//! | block | module | RON name |
//! |---|---|---|
//! | [`Driver`](driver::Driver) | [`driver`] | `Driver` |
//! | [`Road`](road::Road) | [`road`] | `Road` |
//! | [`Controller`](controller::Controller) | [`controller`] | `Controller` |
//! | [`FuelTank`](fuel_tank::FuelTank) | [`fuel_tank`] | `FuelTank` |
//! | [`Engine`](engine::Engine) | [`engine`] | `Engine` |
//! | [`Generator`](converter::Generator), [`Inverter`](converter::Inverter) | [`converter`] | `Generator`, `Inverter` |
//! | [`Battery`](battery::Battery) | [`battery`] | `Battery` |
//! | [`Motor`](motor::Motor) | [`motor`] | `Motor` |
//! | [`Wheels`](wheels::Wheels) | [`wheels`] | `Wheels` |
//!
//! Architecture invariant: blocks depend on the protocol ([`signal`](super::signal),
//! [`ledger`](super::ledger), [`block`](super::block)), on [`physics`](super::physics) and on
//! the kernel and hybrid layers; never on the topology loader, the run loop or each other.

pub mod battery;
pub mod controller;
pub mod converter;
pub mod driver;
pub mod engine;
pub mod fuel_tank;
pub mod held;
pub mod memo;
pub mod motor;
#[cfg(test)]
pub(crate) mod rig;
pub mod road;
pub mod wheels;

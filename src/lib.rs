//! # evdevs
//!
//! A Parallel-DEVS discrete-event simulation framework for electric and hybrid vehicle
//! powertrains. See [`devs`] for the kernel.

pub mod cycle;
pub mod devs;
pub mod devstone;
pub mod ode;
pub mod powertrain;
pub mod report;
pub mod run;
pub mod table;
pub mod topology;

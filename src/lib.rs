//! # evdevs
//!
//! A Parallel-DEVS discrete-event simulation framework for electric and hybrid vehicle
//! powertrains. See [`devs`] for the kernel.

pub mod devs;
pub mod devstone;
pub mod ode;

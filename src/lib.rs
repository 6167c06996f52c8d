//! evdevs — placeholder, replaced below.
pub mod devs;
pub mod ode;

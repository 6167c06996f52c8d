//! Importers: other tools' vehicle files turned into evdevs topologies (RON text that
//! [`crate::topology`] loads). [`fastsim`]: FASTSim 3.1 vehicle YAML.

pub mod fastsim;

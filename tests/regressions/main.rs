//! One named regression test per defect fixed (issue 11 and after), grouped by area. Each test
//! reproduces the defect as it was reported and asserts the fixed behaviour.

mod events;
mod numerics;
mod outputs;
mod support;
mod traction;

//! Integration tests of the `evdevs` kernel, one module per behaviour.

mod support;

mod bag_order;
mod build_errors;
mod combinational;
mod confluent;
mod determinism;
mod devstone;
mod gpt;
mod hierarchy;
mod injection;
mod properties;
mod run_control;
mod settle;
mod simultaneity;
mod zero_time;

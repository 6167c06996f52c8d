//! A test rig shared by the block tests: one block inside a root coupled model whose ports
//! mirror the block's, with root inputs injected and root outputs recorded.

use crate::devs::{Coupled, ModelId, Simulation, Time};
use crate::powertrain::block::{Probe, Quantities, Quantity};
use crate::powertrain::{Block, Ledger, Msg};

/// Relative tolerance of ledgers of piecewise-constant powers: rounding only.
pub const LEDGER_TOL: f64 = 1e-9;

pub struct Rig {
    pub sim: Simulation<Msg>,
    pub id: ModelId,
    outputs: Vec<String>,
}

pub fn t(secs: f64) -> Time {
    Time::from_secs(secs).unwrap()
}

impl Rig {
    pub fn new<B: Block>(block: B) -> Rig {
        Rig::with_sources(block, &[])
    }
    /// A rig with extra root inputs `(name, block input)`: more sources of one input, each on
    /// its own lane.
    pub fn with_sources<B: Block>(block: B, extra: &[(&str, &str)]) -> Rig {
        let ins: Vec<_> = block.input_ports().to_vec();
        let outs: Vec<_> = block.output_ports().to_vec();
        let mut top = Coupled::new("top");
        for p in &ins {
            top.add_input_port(p.clone());
        }
        for p in &outs {
            top.add_output_port(p.clone());
        }
        top.add_atomic("b", block);
        for p in &ins {
            top.connect(p.name.to_string(), format!("b.{}", p.name));
        }
        for (name, port) in extra {
            top.add_input(name.to_string());
            top.connect(name.to_string(), format!("b.{port}"));
        }
        for p in &outs {
            top.connect(format!("b.{}", p.name), p.name.to_string());
        }
        let mut sim = Simulation::new(top).unwrap();
        sim.record_outputs(true);
        let id = sim.find_model("top.b").unwrap();
        Rig {
            sim,
            id,
            outputs: outs.iter().map(|p| p.name.to_string()).collect(),
        }
    }
    pub fn inject(&mut self, secs: f64, port: &str, msg: Msg) -> &mut Self {
        self.sim.inject_named(t(secs), port, msg).unwrap();
        self
    }
    pub fn value(&mut self, secs: f64, port: &str, v: f64) -> &mut Self {
        self.inject(secs, port, Msg::Value(v))
    }
    pub fn run_until(&mut self, secs: f64) -> &mut Self {
        self.sim.run_until(t(secs)).unwrap();
        self
    }
    /// Recorded outputs since the last call: `(t [s], port name, message)`.
    pub fn outputs(&mut self) -> Vec<(f64, String, Msg)> {
        self.sim
            .take_outputs()
            .into_iter()
            .map(|o| {
                (
                    o.time.as_secs(),
                    self.outputs[o.port as usize].clone(),
                    o.value,
                )
            })
            .collect()
    }
    pub fn block<B: Block>(&self) -> &B {
        self.sim.model::<B>(self.id).unwrap()
    }
    pub fn ledger<B: Block>(&self, secs: f64) -> Ledger {
        let mut l = Ledger::default();
        self.block::<B>().ledger(t(secs), &mut l);
        l
    }
    /// The block's probe column `name` at `secs`.
    pub fn probe<B: Block>(&self, secs: f64, name: &str) -> f64 {
        let (mut v, mut q) = (Vec::new(), Quantities::default());
        self.block::<B>()
            .probe(t(secs), &mut Probe::new(&mut v, &mut q));
        v.into_iter().find(|(n, _)| *n == name).unwrap().1
    }
    /// The standard quantity `q` the block reports at `secs`.
    pub fn quantity<B: Block>(&self, secs: f64, q: Quantity) -> Option<f64> {
        let (mut v, mut qs) = (Vec::new(), Quantities::default());
        self.block::<B>()
            .probe(t(secs), &mut Probe::new(&mut v, &mut qs));
        qs.get(q)
    }
}

/// Values emitted on `port`: `(t [s], value)`.
pub fn on(outs: &[(f64, String, Msg)], port: &str) -> Vec<(f64, f64)> {
    outs.iter()
        .filter(|(_, p, _)| p == port)
        .filter_map(|(t, _, m)| m.value().map(|v| (*t, v)))
        .collect()
}

pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

//! The Splitter: divides one traction request (the Controller's `motor_w`) between a front
//! and a rear machine — a fixed share, or the division that needs the least electrical power
//! from the machines' own efficiency maps.
//!
//! RON: `("split", Splitter((front: "motor_front", rear: "motor_rear", rule: Optimal())))`
//! or `rule: Fixed(front_share: 0.5)`. `front` and `rear` name Motor components of the same
//! topology. Ports: → `request_w` (power_w, required), `speed_mps` (optional: with it the
//! machines' torque limits at that speed bound their shares); ← `front_w`, `rear_w` (power_w,
//! one receiver each: the machines' `request_w`).
//!
//! * **Motoring** (`request ≥ 0`): `Fixed` gives the front `front_share × request`;
//!   `Optimal` minimises `P_el,front + P_el,rear` ([`optimal_front_w`]). Either way a share
//!   beyond one machine's limit goes to the other.
//! * **Regenerating**: both rules give the front `regen_front_share` (default: `front_share`
//!   for `Fixed`, 0.5 for `Optimal`) of the braking request, the rest to the rear, each within
//!   its limit: the machines regenerate at a constant efficiency, so the division changes
//!   the braking balance (the per-axle traction limit of the Wheels) and not the energy.
//!
//! The Controller sees the two machines as one ([`Vehicle::traction_machine`]): the ratings
//! summed. The block is lossless and books nothing; the machines book their losses.

use serde::{Deserialize, Serialize};

use crate::block_ports;
use crate::devs::{Arity, Atomic, Bag, Duration, ModelError, Outbox, PortDecl, Time};
use crate::powertrain::block::{Block, BlockError, BlockType, BuildContext, Need, Probe, Wiring};
use crate::powertrain::ledger::Ledger;
use crate::powertrain::physics::machine::ElectricMachine;
use crate::powertrain::physics::split::optimal_front_w;
use crate::powertrain::signal::{Msg, POWER_W, SPEED_MPS};
use crate::powertrain::vehicle::{AxleSplit, Vehicle};

use super::held::Emitted;

/// How the Splitter divides the request.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum SplitRule {
    /// A fixed front share [-] in [0, 1] of traction, and of regeneration unless
    /// `regen_front_share` is given.
    Fixed {
        /// Front share of a motoring request.
        front_share: f64,
        /// Front share of a regenerating request (default `front_share`).
        #[serde(default)]
        regen_front_share: Option<f64>,
    },
    /// The least electrical power for motoring; `regen_front_share` (default 0.5) of
    /// regeneration.
    Optimal {
        /// Front share of a regenerating request.
        #[serde(default)]
        regen_front_share: Option<f64>,
    },
}

impl SplitRule {
    fn regen_share(&self) -> f64 {
        match self {
            SplitRule::Fixed {
                front_share,
                regen_front_share,
            } => regen_front_share.unwrap_or(*front_share),
            SplitRule::Optimal { regen_front_share } => regen_front_share.unwrap_or(0.5),
        }
    }
}

/// Splitter parameters. RON: `(front: "motor_front", rear: "motor_rear", rule: Optimal())`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitterParams {
    /// The front machine: a Motor component of the same topology.
    pub front: String,
    /// The rear machine.
    pub rear: String,
    /// The rule.
    pub rule: SplitRule,
}

/// An invalid Splitter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SplitterError {
    /// A share outside [0, 1].
    #[error("rule.{field} = {value}: must be in [0, 1]")]
    Share {
        /// The field.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// The same machine front and rear.
    #[error("front and rear are both \"{0}\": name two different Motor components")]
    Same(String),
    /// A name that is no Motor of the topology.
    #[error("{field}: \"{name}\" is not a Motor component of this topology (Motors: {known})")]
    UnknownMotor {
        /// `front` or `rear`.
        field: &'static str,
        /// The name.
        name: String,
        /// The Motor components that exist.
        known: String,
    },
}

fn check(p: &SplitterParams) -> Result<(), SplitterError> {
    let share = |field, value: f64| {
        if (0.0..=1.0).contains(&value) {
            Ok(())
        } else {
            Err(SplitterError::Share { field, value })
        }
    };
    match &p.rule {
        SplitRule::Fixed {
            front_share,
            regen_front_share,
        } => {
            share("front_share", *front_share)?;
            if let Some(r) = regen_front_share {
                share("regen_front_share", *r)?;
            }
        }
        SplitRule::Optimal { regen_front_share } => {
            if let Some(r) = regen_front_share {
                share("regen_front_share", *r)?;
            }
        }
    }
    if p.front == p.rear {
        return Err(SplitterError::Same(p.front.clone()));
    }
    Ok(())
}

/// The Splitter block; see the module docs.
#[derive(Clone, Debug)]
pub struct Splitter {
    /// The machines' component names (checked against the wiring).
    names: [String; 2],
    front: ElectricMachine,
    rear: ElectricMachine,
    rule: SplitRule,
    speed_mps: Option<f64>,
    request_w: f64,
    /// Current `[front, rear]` shares \[W\].
    shares: [f64; 2],
    emitted: Emitted<2>,
}

block_ports!(Splitter {
    inputs: [
        /// Input `request_w`: the traction request \[W\] (negative: regenerate).
        REQUEST_W: "request_w", POWER_W, Need::Required;
        /// Input `speed_mps`: vehicle speed \[m/s\] (optional; the torque limits).
        SPEED_MPS_IN: "speed_mps", SPEED_MPS;
    ]
    outputs: [
        /// Output `front_w`: the front machine's request \[W\].
        FRONT_W: "front_w", POWER_W, Arity::One;
        /// Output `rear_w`: the rear machine's request \[W\].
        REAR_W: "rear_w", POWER_W, Arity::One;
    ]
});

impl Splitter {
    /// A splitter between two machines.
    pub fn new(
        params: &SplitterParams,
        front: ElectricMachine,
        rear: ElectricMachine,
    ) -> Result<Splitter, SplitterError> {
        check(params)?;
        Ok(Splitter {
            names: [params.front.clone(), params.rear.clone()],
            front,
            rear,
            rule: params.rule.clone(),
            speed_mps: None,
            request_w: 0.0,
            shares: [0.0; 2],
            emitted: Emitted::default(),
        })
    }

    /// The `[front, rear]` shares \[W\] of the current request.
    pub fn shares_w(&self) -> [f64; 2] {
        self.shares
    }

    /// Divides `p` \[W\]: the front's part by the rule, then whatever one machine cannot take
    /// moved to the other (each within its limit at the last speed).
    pub fn divide(&self, p: f64) -> [f64; 2] {
        let limit = |m: &ElectricMachine| {
            self.speed_mps
                .map_or(m.max_power_w, |v| m.max_mech_power_at_w(v))
        };
        let (mf, mr) = (limit(&self.front), limit(&self.rear));
        let wanted = if p >= 0.0 {
            match self.rule {
                SplitRule::Fixed { front_share, .. } => front_share * p,
                SplitRule::Optimal { .. } => optimal_front_w(&self.front, &self.rear, p, mf, mr),
            }
        } else {
            self.rule.regen_share() * p
        };
        // Within both limits where the total allows: front in [p − mr, p + mr] ∩ [−mf, mf].
        let front = wanted.clamp(-mf, mf);
        let rear = (p - front).clamp(-mr, mr);
        let front = (p - rear).clamp(-mf, mf);
        [front, p - front]
    }
}

impl Atomic for Splitter {
    type Msg = Msg;
    /// A zero-delay responder: answered within the step of its input.
    fn combinational(&self) -> bool {
        true
    }
    fn input_ports(&self) -> &[PortDecl] {
        Self::PORTS.inputs
    }
    fn output_ports(&self) -> &[PortDecl] {
        Self::PORTS.outputs
    }
    fn ta(&self) -> Duration {
        self.emitted.ta(self.shares)
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.emitted.record(self.shares);
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        let value = |p| {
            bag.last_on(p)
                .and_then(Msg::value)
                .filter(|v| v.is_finite())
        };
        if let Some(v) = value(Self::SPEED_MPS_IN) {
            self.speed_mps = Some(v);
        }
        if let Some(p) = value(Self::REQUEST_W) {
            self.request_w = p;
        }
        self.shares = self.divide(self.request_w);
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        self.emitted
            .send_changed(self.shares, [Self::FRONT_W, Self::REAR_W], out);
    }
}

impl Block for Splitter {
    fn input_needs(&self) -> &[Need] {
        Self::PORTS.needs
    }
    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}
    fn probe(&self, _t: Time, out: &mut Probe<'_>) {
        out.column("front_w", self.shares[0]);
        out.column("rear_w", self.shares[1]);
    }
    /// `front_w` must reach the `front` machine's `request_w`, and `rear_w` the `rear` one's:
    /// the division is planned with those machines' maps and limits.
    fn check_wiring(&self, w: &Wiring<'_>) -> Result<(), String> {
        for (port, (field, name)) in ["front_w", "rear_w"]
            .iter()
            .zip(["front", "rear"].iter().zip(&self.names))
        {
            let to = w.my_receivers(port);
            if to != [(name.clone(), "request_w".to_string())] {
                let got: Vec<String> = to.iter().map(|(c, p)| format!("{c}.{p}")).collect();
                return Err(format!(
                    "{port} must be coupled to {name}.request_w (the {field} machine it names), \
                     but goes to {}",
                    if got.is_empty() {
                        "nothing".to_string()
                    } else {
                        got.join(", ")
                    }
                ));
            }
        }
        Ok(())
    }
}

impl BlockType for Splitter {
    const NAME: &'static str = "Splitter";
    type Params = SplitterParams;
    fn validate(params: &SplitterParams) -> Result<(), BlockError> {
        check(params).map_err(BlockError::invalid)
    }
    /// Tells the Controller that the two machines drive together.
    fn describe(params: &SplitterParams, vehicle: &mut Vehicle) {
        Vehicle::offer(&mut vehicle.split, || AxleSplit {
            front: params.front.clone(),
            rear: params.rear.clone(),
            regen_front_share: params.rule.regen_share(),
            front_share: match params.rule {
                SplitRule::Fixed { front_share, .. } => Some(front_share),
                SplitRule::Optimal { .. } => None,
            },
        });
    }
    fn build(params: &SplitterParams, ctx: &BuildContext<'_>) -> Result<Self, BlockError> {
        let find = |field: &'static str, name: &str| {
            ctx.vehicle
                .machine(name)
                .cloned()
                .ok_or_else(|| SplitterError::UnknownMotor {
                    field,
                    name: name.to_string(),
                    known: Vehicle::components(&ctx.vehicle.machines),
                })
        };
        let front = find("front", &params.front).map_err(BlockError::invalid)?;
        let rear = find("rear", &params.rear).map_err(BlockError::invalid)?;
        Splitter::new(params, front, rear).map_err(BlockError::invalid)
    }
}

#[cfg(test)]
mod tests {
    use super::super::rig::{on, rel, Rig};
    use super::*;
    use crate::powertrain::physics::map::EfficiencyMap;

    fn machine(max: f64) -> ElectricMachine {
        ElectricMachine {
            max_power_w: max,
            efficiency: EfficiencyMap::map(vec![0.0, 0.2, 1.0], vec![0.7, 0.93, 0.9]).unwrap(),
            regen_efficiency: Some(0.9),
            torque_limit: None,
        }
    }

    fn splitter(rule: SplitRule) -> Splitter {
        let p = SplitterParams {
            front: "f".into(),
            rear: "r".into(),
            rule,
        };
        Splitter::new(&p, machine(50e3), machine(30e3)).unwrap()
    }

    #[test]
    fn fixed_divides_and_moves_what_a_machine_cannot_take() {
        let s = splitter(SplitRule::Fixed {
            front_share: 0.5,
            regen_front_share: Some(0.7),
        });
        assert_eq!(s.divide(20e3), [10e3, 10e3]);
        // 70 kW: rear limited to 30 kW, the front takes 40.
        assert_eq!(s.divide(70e3), [40e3, 30e3]);
        // Regeneration 70/30.
        let [f, r] = s.divide(-10e3);
        assert!(rel(f, -7e3) < 1e-12 && rel(r, -3e3) < 1e-12);
        // Beyond both limits the front stays at its limit; the rear is given the rest.
        assert_eq!(s.divide(100e3)[0], 50e3);
    }

    #[test]
    fn optimal_never_draws_more_than_fixed_and_emits_at_the_request() {
        let opt = splitter(SplitRule::Optimal {
            regen_front_share: None,
        });
        let fixed = splitter(SplitRule::Fixed {
            front_share: 0.5,
            regen_front_share: None,
        });
        let draw = |s: &Splitter, p: f64| {
            let [f, r] = s.divide(p);
            s.front.electrical_power_for_mech(f) + s.rear.electrical_power_for_mech(r)
        };
        for p in [1e3, 5e3, 20e3, 60e3, 79e3] {
            assert!(draw(&opt, p) <= draw(&fixed, p) + 1e-9, "{p}");
            let [f, r] = opt.divide(p);
            assert!(rel(f + r, p) < 1e-12 && f <= 50e3 && r <= 30e3);
        }
        assert!(draw(&opt, 5e3) < draw(&fixed, 5e3) * 0.97);
        let mut rig = Rig::new(opt);
        rig.value(1.0, "request_w", 5e3).run_until(2.0);
        let outs = rig.outputs();
        let f = on(&outs, "front_w");
        let r = on(&outs, "rear_w");
        // Only what changed from 0 is sent: light load on one machine.
        assert_eq!(f.len() + r.len(), 1, "{outs:?}");
        let last = |v: &[(f64, f64)]| v.last().map_or(0.0, |x| x.1);
        assert!(rel(last(&f) + last(&r), 5e3) < 1e-12);
    }

    #[test]
    fn shares_outside_unit_interval_and_one_machine_twice_are_refused() {
        let p = |rule, rear: &str| SplitterParams {
            front: "m".into(),
            rear: rear.into(),
            rule,
        };
        let fixed = |s| SplitRule::Fixed {
            front_share: s,
            regen_front_share: None,
        };
        assert!(matches!(
            check(&p(fixed(1.5), "n")),
            Err(SplitterError::Share { .. })
        ));
        assert!(matches!(
            check(&p(fixed(0.5), "m")),
            Err(SplitterError::Same(_))
        ));
        assert!(check(&p(fixed(0.0), "n")).is_ok());
    }
}

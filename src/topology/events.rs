//! Event scripts (`--events FILE`): timed and distance-triggered messages to named ports.
//!
//! ```ron
//! Events([
//!     (at: Time(120.0), target: "driver.pedal", value: Value(0.4)),
//!     (at: Time(135.0), target: "driver.pedal", value: Release),
//!     (at: Distance(2000.0), target: "road.grade", value: Value(0.03)),
//!     (at: Time(300.0), target: "driver.style", value: Style(Eco)),
//!     (at: Time(400.0), target: "controller.inhibit", value: Flag(true)),
//!     (at: Time(500.0), target: "battery.aux_w", value: Value(1500.0)),
//! ])
//! ```
//!
//! A target is `component.port` of a top-level component. Timed events are injected into the
//! simulation at exactly their time. Distance-triggered events go through a small `EventScript`
//! block fed with the Wheels' `position_m`: they fire at the first position message at or past
//! their distance (the Wheels emit position every sample period, 0.1 s by default), so their
//! resolution is one sample.

use std::path::Path;

use serde::Deserialize;

use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};
use crate::powertrain::{signal, Block, Ledger, Msg};

use super::{PortSpec, TopologyError, TopologyFile};

/// When a scripted event fires.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub enum EventTrigger {
    /// At a time \[s\] from the start.
    Time(f64),
    /// When the vehicle has covered this distance \[m\].
    Distance(f64),
}

/// One scripted event.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScriptedEvent {
    /// When.
    pub at: EventTrigger,
    /// `component.port`.
    pub target: String,
    /// The message.
    pub value: Msg,
}

/// A parsed event script: `Events([ … ])`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(rename = "Events")]
pub struct EventScript(pub Vec<ScriptedEvent>);

/// Name of the root input port that feeds `component.port`.
pub fn root_port_name(target: &str) -> String {
    target.replace('.', ":")
}

/// Name of the component the loader adds for distance-triggered events.
pub const SCRIPT_COMPONENT: &str = "event_script";

impl EventScript {
    /// Parse and check an event script file.
    pub fn load(path: &Path) -> Result<EventScript, TopologyError> {
        let text = std::fs::read_to_string(path).map_err(|source| TopologyError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        EventScript::parse(&text, path)
    }

    /// Parse and check event-script text; `path` names it in errors.
    pub fn parse(text: &str, path: &Path) -> Result<EventScript, TopologyError> {
        let s: EventScript = ron::Options::default()
            .from_str(text)
            .map_err(|e| super::error::syntax(path, e))?;
        for (i, ev) in s.0.iter().enumerate() {
            let bad = |m: String| TopologyError::Invalid {
                path: path.to_path_buf(),
                component: format!("events[{i}]"),
                message: m,
            };
            let x = match ev.at {
                EventTrigger::Time(t) => t,
                EventTrigger::Distance(d) => d,
            };
            if !x.is_finite() || x < 0.0 {
                return Err(bad(format!(
                    "`at` must be a finite, non-negative time or distance, got {x}"
                )));
            }
            match ev.target.split_once('.') {
                Some((c, p)) if !c.is_empty() && !p.is_empty() && !p.contains('.') => {}
                _ => {
                    return Err(bad(format!(
                        "target \"{}\" must be \"component.port\"",
                        ev.target
                    )))
                }
            }
            if let Msg::Value(v) = ev.value {
                if !v.is_finite() {
                    return Err(bad(format!("value must be finite, got {v}")));
                }
            }
        }
        Ok(s)
    }

    /// Timed events as `(time, root port name, message)`, in script order.
    pub fn timed(&self) -> impl Iterator<Item = (Time, String, Msg)> + '_ {
        self.0.iter().filter_map(|e| match e.at {
            EventTrigger::Time(t) => Time::from_secs(t)
                .ok()
                .map(|t| (t, root_port_name(&e.target), e.value.clone())),
            EventTrigger::Distance(_) => None,
        })
    }

    /// Add to `file` the root input ports (and, for distance events, the script block and its
    /// output couplings) this script needs. The builder feeds the script block with the
    /// position of the first top-level component reporting it (the Wheels).
    pub(crate) fn attach(&self, file: &mut TopologyFile, path: &Path) -> Result<(), TopologyError> {
        // Root ports already added (one per timed-event target).
        let mut added: Vec<String> = Vec::new();
        for ev in &self.0 {
            let (comp, _) = ev.target.split_once('.').unwrap_or_default();
            if !file.components.iter().any(|(n, _)| n == comp) {
                let names: Vec<&str> = file.components.iter().map(|(n, _)| n.as_str()).collect();
                let hint = crate::devs::did_you_mean(comp, names.iter().copied())
                    .map(|s| format!(" (did you mean \"{s}\"?)"))
                    .unwrap_or_default();
                return Err(TopologyError::Invalid {
                    path: path.to_path_buf(),
                    component: ev.target.clone(),
                    message: format!("event target: no top-level component \"{comp}\"{hint}"),
                });
            }
            if matches!(ev.at, EventTrigger::Time(_)) {
                let port = root_port_name(&ev.target);
                if !added.contains(&port) {
                    file.inputs.push(PortSpec {
                        name: port.clone(),
                        kind: crate::devs::ANY_KIND.to_string(),
                    });
                    file.couplings.push((port.clone(), ev.target.clone()));
                    added.push(port);
                }
            }
        }
        let distance: Vec<(f64, String, Msg)> = self
            .0
            .iter()
            .filter_map(|e| match e.at {
                EventTrigger::Distance(d) => Some((d, e.target.clone(), e.value.clone())),
                EventTrigger::Time(_) => None,
            })
            .collect();
        if !distance.is_empty() {
            let mut targets: Vec<String> = Vec::new();
            for (_, t, _) in &distance {
                if !targets.contains(t) {
                    targets.push(t.clone());
                }
            }
            for (k, t) in targets.iter().enumerate() {
                file.couplings
                    .push((format!("{SCRIPT_COMPONENT}.out{k}"), t.clone()));
            }
            let events = distance
                .into_iter()
                .map(|(d, t, m)| (d, targets.iter().position(|x| *x == t).unwrap_or(0), m))
                .collect();
            file.pending_script = Some(DistanceScript::new(events, targets.len()));
        }
        Ok(())
    }
}

/// The block that fires distance-triggered events: `position_m` in, one output per target.
#[derive(Debug, Clone)]
pub struct DistanceScript {
    /// (distance \[m\], output index, message), sorted by distance.
    events: Vec<(f64, usize, Msg)>,
    next: usize,
    outputs: Vec<PortDecl>,
    pending: Vec<(usize, Msg)>,
}

static SCRIPT_IN: [PortDecl; 1] = [signal::port("position_m", signal::POSITION_M)];
const POSITION: InPort = InPort(0);

impl DistanceScript {
    fn new(mut events: Vec<(f64, usize, Msg)>, n_out: usize) -> Self {
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        let outputs = (0..n_out)
            .map(|k| PortDecl::owned(format!("out{k}"), crate::devs::ANY_KIND))
            .collect();
        DistanceScript {
            events,
            next: 0,
            outputs,
            pending: Vec::new(),
        }
    }
}

impl Atomic for DistanceScript {
    type Msg = Msg;
    fn input_ports(&self) -> &[PortDecl] {
        &SCRIPT_IN
    }
    fn output_ports(&self) -> &[PortDecl] {
        &self.outputs
    }
    fn ta(&self) -> Duration {
        if self.pending.is_empty() {
            Duration::INFINITY
        } else {
            Duration::ZERO
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.pending.clear();
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, Msg>) -> Result<(), ModelError> {
        if let Some(x) = bag.last_on(POSITION).and_then(Msg::value) {
            while self.next < self.events.len() && self.events[self.next].0 <= x {
                let (_, k, m) = self.events[self.next].clone();
                self.pending.push((k, m));
                self.next += 1;
            }
        }
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, Msg>) {
        for (k, m) in &self.pending {
            out.send(OutPort(*k as u32), m.clone());
        }
    }
}

impl Block for DistanceScript {
    fn input_needs(&self) -> &[crate::powertrain::Need] {
        &[]
    }
    fn ledger(&self, _t: Time, _ledger: &mut Ledger) {}
}

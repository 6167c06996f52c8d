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
//! A target is `component.port`, or `sub.component.port` (any depth) for a component inside a
//! sub-topology: the loader adds an input port on each sub-topology on the way. Timed events are injected into the
//! simulation at exactly their time. Distance-triggered events go through a small `EventScript`
//! block fed with the Wheels' `position_m`: they fire at the first position message at or past
//! their distance (the Wheels emit position every sample period, 0.1 s by default), so their
//! resolution is one sample.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::devs::{Atomic, Bag, Duration, InPort, ModelError, OutPort, Outbox, PortDecl, Time};
use crate::powertrain::{signal, Block, Ledger, Msg};

use super::{TopologyError, TopologyFile};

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

/// A parsed event script: `Events([ … ])`, and the file it came from (for errors).
#[derive(Debug, Clone, PartialEq)]
pub struct EventScript {
    /// The events, in script order.
    pub events: Vec<ScriptedEvent>,
    /// The script file (`events[3]` errors name it).
    pub path: PathBuf,
    /// The 1-based line and column of each event in the file, in script order (errors name
    /// them; empty for a script built in code).
    pub positions: Vec<(usize, usize)>,
}

/// The file format: `Events([ … ])`, each event kept as its text so that its place in the
/// file is known.
#[derive(Deserialize)]
#[serde(rename = "Events")]
struct RawScript<'a>(#[serde(borrow)] Vec<&'a ron::value::RawValue>);

/// The largest |grade| an event may set (rise over run), as for a drive cycle's grade.
pub const MAX_EVENT_GRADE: f64 = 1.0;

/// Checks the message `value` of a scripted event against the kind of the input port it
/// goes to: `Flag(b)` for `flag` ports, `Style(..)` for `style`, `Value(x)` for quantities
/// (in range: fractions and SOC in \[0, 1\], |grade| ≤ 1, speeds and fuel ≥ 0, all finite),
/// `Release` only for `fraction` overrides (pedal, brake). Ports of kind `any` or of a kind
/// of another crate's blocks take any message but `Release`, values finite.
pub fn check_value(kind: &str, value: &Msg) -> Result<(), String> {
    let takes = |what: &str| {
        Err(format!(
            "port kind \"{kind}\" takes {what}, got `{}`",
            describe(value)
        ))
    };
    let range = |x: f64, lo: f64, hi: f64, what: &str| {
        if x.is_finite() && x >= lo && x <= hi {
            Ok(())
        } else {
            Err(format!("{what} must be in [{lo}, {hi}], got {x}"))
        }
    };
    match (kind, value) {
        (signal::FLAG, Msg::Flag(_)) | (signal::STYLE, Msg::Style(_)) => Ok(()),
        (signal::FLAG, _) => takes("`Flag(true)` or `Flag(false)`"),
        (signal::STYLE, _) => takes("`Style(Eco)`, `Style(Normal)` or `Style(Aggressive)`"),
        (signal::FRACTION, Msg::Release) => Ok(()),
        (signal::FRACTION, Msg::Value(x)) => range(*x, 0.0, 1.0, "a fraction (pedal, brake)"),
        (signal::FRACTION, _) => takes("`Value(x)` with x in [0, 1], or `Release`"),
        (_, Msg::Release) => takes(
            "no `Release`: `Release` ends a pedal or brake override (ports of kind \"fraction\")",
        ),
        (signal::GRADE, Msg::Value(g)) => range(
            *g,
            -MAX_EVENT_GRADE,
            MAX_EVENT_GRADE,
            "a grade (rise over run)",
        ),
        (signal::SOC, Msg::Value(x)) => range(*x, 0.0, 1.0, "a state of charge"),
        (signal::SPEED_MPS, Msg::Value(x)) => range(*x, 0.0, f64::MAX, "a speed [m/s]"),
        (signal::FUEL_KG, Msg::Value(x)) => range(*x, 0.0, f64::MAX, "a fuel mass [kg]"),
        (signal::TEMPERATURE_C, Msg::Value(x)) => {
            range(*x, -273.15, f64::MAX, "a temperature [°C]")
        }
        (_, Msg::Value(x)) if !x.is_finite() => Err(format!("value must be finite, got {x}")),
        (
            signal::POWER_W | signal::POSITION_M | signal::VOLTAGE_V | signal::CURRENT_A,
            Msg::Value(_),
        ) => Ok(()),
        (
            signal::POWER_W
            | signal::GRADE
            | signal::SOC
            | signal::SPEED_MPS
            | signal::FUEL_KG
            | signal::TEMPERATURE_C
            | signal::POSITION_M
            | signal::VOLTAGE_V
            | signal::CURRENT_A,
            _,
        ) => takes("`Value(x)` (a quantity in SI units)"),
        // `any`, or a kind of blocks from elsewhere: the block decides.
        _ => Ok(()),
    }
}

/// A message as written in a script (`Value(0.5)`, `Flag(true)`, `Style(Eco)`, `Release`).
fn describe(m: &Msg) -> String {
    match m {
        Msg::Value(x) => format!("Value({x})"),
        Msg::Flag(b) => format!("Flag({b})"),
        Msg::Style(s) => format!("Style({s:?})"),
        Msg::Release => "Release".to_string(),
    }
}

/// 1-based line and column (in characters) of the slice `part` of `text`.
/// The line starts of a text: the 1-based line and column of a part of it in O(log n) (a
/// script of 10⁵ events is not scanned from its start for each).
struct Lines<'t> {
    text: &'t str,
    starts: Vec<usize>,
}

impl<'t> Lines<'t> {
    fn new(text: &'t str) -> Lines<'t> {
        let starts = std::iter::once(0)
            .chain(text.match_indices('\n').map(|(i, _)| i + 1))
            .collect();
        Lines { text, starts }
    }

    /// Line and column of `part`, a slice of the text (its start if it is not one).
    fn position(&self, part: &str) -> (usize, usize) {
        let text = self.text;
        let offset = (part.as_ptr() as usize)
            .checked_sub(text.as_ptr() as usize)
            .filter(|&o| o <= text.len())
            .unwrap_or(0);
        let mut offset = offset.min(text.len());
        while !text.is_char_boundary(offset) {
            offset -= 1;
        }
        // The number of line starts at or before the offset is its line.
        let line = self.starts.partition_point(|&s| s <= offset);
        let start = self.starts[line - 1];
        (line, text[start..offset].chars().count() + 1)
    }
}

/// Name of the port that carries the events for `target` (`genset.engine.aux_w` →
/// `genset:engine:aux_w`): the root input port of timed events, the script block's output of
/// distance events, and (without its first part) the input port added to each sub-topology on
/// the way.
pub fn root_port_name(target: &str) -> String {
    target.replace('.', ":")
}

/// Name of the component the loader adds for distance-triggered events.
pub const SCRIPT_COMPONENT: &str = "event_script";

/// A way in for scripted events: from a port of a topology to `target` inside it.
#[derive(Debug, Clone, PartialEq)]
pub(crate) struct EventRoute {
    /// The source in this topology: an input port of its own (`add_input`), or an output of
    /// the script block (`event_script.port`).
    pub from: String,
    /// Whether `from` is an input port to add to this topology.
    pub add_input: bool,
    /// The rest of the target: components, then the port.
    pub target: Vec<String>,
    /// The first event with this target (its index in the script).
    pub event: usize,
}

impl EventScript {
    /// Parse and check an event script file.
    pub fn load(path: &Path) -> Result<EventScript, TopologyError> {
        let text = super::read_text(path)?;
        EventScript::parse(&text, path)
    }

    /// Parse and check event-script text; `path` names it in errors. Each event's trigger
    /// and form are checked here (`at` finite and ≥ 0, a time within the scheduler's horizon,
    /// values finite); its value against the kind of the port it reaches when the topology is
    /// built ([`check_value`]).
    pub fn parse(text: &str, path: &Path) -> Result<EventScript, TopologyError> {
        let RawScript(raw) = ron::Options::default()
            .from_str(text)
            .map_err(|e| super::error::syntax(path, e))?;
        let options =
            ron::Options::default().with_default_extension(super::parse::extensions(text));
        let mut events = Vec::with_capacity(raw.len());
        let mut positions = Vec::with_capacity(raw.len());
        let lines = Lines::new(text);
        for (i, r) in raw.iter().enumerate() {
            let spec = r.get_ron();
            // The event starts after its leading whitespace and comments.
            let lead = super::parse::trivia(spec);
            let (line0, col0) = lines.position(&spec[lead..]);
            let ev: ScriptedEvent = options.from_str(spec).map_err(|e| {
                let p = e.span.start;
                let (line1, col1) = lines.position(spec);
                let (line, col) = if p.line <= 1 {
                    (line1, col1 + p.col.saturating_sub(1))
                } else {
                    (line1 + p.line - 1, p.col)
                };
                match super::error::syntax(path, e) {
                    TopologyError::Syntax { path, message, .. } => TopologyError::Syntax {
                        path,
                        line,
                        col,
                        message: format!("events[{i}]: {message}"),
                    },
                    other => other,
                }
            })?;
            let bad = |m: String| TopologyError::Event {
                path: path.to_path_buf(),
                line_col: Some((line0, col0)),
                index: i,
                target: ev.target.clone(),
                message: m,
            };
            match ev.at {
                EventTrigger::Time(t) => {
                    if !t.is_finite() || t < 0.0 {
                        return Err(bad(format!(
                            "`at: Time(s)` must be a finite, non-negative time, got {t}"
                        )));
                    }
                    if let Err(e) = Time::from_secs(t) {
                        return Err(bad(format!("`at: Time(s)`: {e}")));
                    }
                }
                EventTrigger::Distance(d) => {
                    if !d.is_finite() || d < 0.0 {
                        return Err(bad(format!(
                            "`at: Distance(m)` must be a finite, non-negative distance, got {d}"
                        )));
                    }
                }
            }
            let parts: Vec<&str> = ev.target.split('.').collect();
            if parts.len() < 2 || parts.iter().any(|p| p.is_empty()) {
                return Err(bad(
                    "a target is \"component.port\", or \"sub.component.port\" (any depth) for \
                     a component inside a sub-topology"
                        .into(),
                ));
            }
            if let Msg::Value(v) = ev.value {
                if !v.is_finite() {
                    return Err(bad(format!("value must be finite, got {v}")));
                }
            }
            events.push(ev);
            positions.push((line0, col0));
        }
        Ok(EventScript {
            events,
            path: path.to_path_buf(),
            positions,
        })
    }

    /// The line and column of event `index` in the script file, when known.
    pub fn position(&self, index: usize) -> Option<(usize, usize)> {
        self.positions.get(index).copied()
    }

    /// Checks every event with the target `target` (as written) against the kind of the input
    /// port it reaches ([`check_value`]); the error names the first that does not fit.
    pub(crate) fn check_kind(
        &self,
        target: &str,
        kind: &str,
        bounds: Option<(f64, f64)>,
    ) -> Result<(), TopologyError> {
        for (i, ev) in self.events.iter().enumerate() {
            if ev.target != target {
                continue;
            }
            let in_bounds = |v: &Msg| match (bounds, v) {
                (Some((lo, hi)), Msg::Value(x)) if !(*x >= lo && *x <= hi) => Err(format!(
                    "the block takes values in [{lo}, {hi}] on this port, got {x}"
                )),
                _ => Ok(()),
            };
            if let Err(message) = check_value(kind, &ev.value).and_then(|()| in_bounds(&ev.value)) {
                return Err(TopologyError::Event {
                    path: self.path.clone(),
                    line_col: self.position(i),
                    index: i,
                    target: ev.target.clone(),
                    message,
                });
            }
        }
        Ok(())
    }

    /// Timed events as `(time, root port name, message)`, in script order.
    pub fn timed(&self) -> impl Iterator<Item = (Time, String, Msg)> + '_ {
        self.events.iter().filter_map(|e| match e.at {
            EventTrigger::Time(t) => Time::from_secs(t)
                .ok()
                .map(|t| (t, root_port_name(&e.target), e.value.clone())),
            EventTrigger::Distance(_) => None,
        })
    }

    /// Records in `file` the ways in this script needs (a root input port per timed-event
    /// target, the script block's outputs for distance events); the builder adds the ports and
    /// couplings, through each sub-topology on the way to a target, and checks the targets.
    /// The builder feeds the script block with the position of the first top-level component
    /// reporting it (the Wheels).
    pub(crate) fn attach(&self, file: &mut TopologyFile) {
        let mut timed: Vec<&str> = Vec::new();
        let mut distance: Vec<&str> = Vec::new();
        for (i, ev) in self.events.iter().enumerate() {
            let (seen, from, add_input) = match ev.at {
                EventTrigger::Time(_) => (&mut timed, root_port_name(&ev.target), true),
                EventTrigger::Distance(_) => (
                    &mut distance,
                    format!("{SCRIPT_COMPONENT}.{}", root_port_name(&ev.target)),
                    false,
                ),
            };
            if seen.contains(&ev.target.as_str()) {
                continue;
            }
            seen.push(&ev.target);
            file.event_routes.push(EventRoute {
                from,
                add_input,
                target: ev.target.split('.').map(str::to_string).collect(),
                event: i,
            });
        }
        if !distance.is_empty() {
            let events = self
                .events
                .iter()
                .filter_map(|e| match e.at {
                    EventTrigger::Distance(d) => Some((
                        d,
                        distance.iter().position(|x| *x == e.target).unwrap_or(0),
                        e.value.clone(),
                    )),
                    EventTrigger::Time(_) => None,
                })
                .collect();
            let outputs = distance.iter().map(|t| root_port_name(t)).collect();
            file.pending_script = Some(DistanceScript::new(events, outputs));
        }
    }
}

/// The block that fires distance-triggered events: `position_m` in, one output per target,
/// named after it (`genset:engine:aux_w`, so that traces say which event fired).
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
    fn new(mut events: Vec<(f64, usize, Msg)>, outputs: Vec<String>) -> Self {
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        let outputs = outputs
            .into_iter()
            .map(|name| PortDecl::owned(name, crate::devs::ANY_KIND))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The line and column of every character of a text with CRLF, empty lines and
    /// multi-byte characters, as a scan from the start counts them.
    #[test]
    fn lines_give_the_positions_a_scan_gives() {
        let text = "Events([\r\n  (at: Time(1.0)),\n\n  // é ü\n  (target: \"ä.b\"),\n])";
        let lines = Lines::new(text);
        for (offset, _) in text.char_indices() {
            let before = &text[..offset];
            let line = before.matches('\n').count() + 1;
            let start = before.rfind('\n').map_or(0, |i| i + 1);
            let col = before[start..].chars().count() + 1;
            assert_eq!(
                lines.position(&text[offset..]),
                (line, col),
                "offset {offset}"
            );
        }
        // The end of the text.
        assert_eq!(lines.position(&text[text.len()..]), (6, 3));
    }
}

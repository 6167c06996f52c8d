//! DEVStone (Glinsky & Wainer; Wainer et al.), the standard DEVS kernel benchmark, built with the
//! public modelling API: LI, HI, HO and HOmod of width `w ≥ 2` and depth `d ≥ 1`.
//!
//! Every atomic starts passive; `δext` sets σ = 0, `δint` sets σ = ∞ and `λ` emits one message.
//! One seed message is injected at t = 0 into every top-level input, so the whole run happens at
//! t = 0 over successive zero-time steps. Transition delays are zero (the kernel alone is
//! measured). [`expected`] gives the closed-form counts of `shared/data/devstone.md`.

use std::fmt;
use std::str::FromStr;
use std::time::Instant;

use crate::devs::{
    Atomic, Bag, BuildError, ChildId, Coupled, Duration, Endpoint, ModelError, OutPort, Outbox,
    PortDecl, Simulation, SimulationError, Time,
};

/// The DEVStone variant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// Low interconnection: the input feeds every atomic.
    Li,
    /// High input: LI plus a chain between the atomics of a level.
    Hi,
    /// High output: HI plus a second input/output pair.
    Ho,
    /// Modified HO: layers of atomics fully coupled to the previous layer.
    HoMod,
}

impl Kind {
    /// `"li"`, `"hi"`, `"ho"`, `"homod"`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Kind::Li => "li",
            Kind::Hi => "hi",
            Kind::Ho => "ho",
            Kind::HoMod => "homod",
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for Kind {
    type Err = DevstoneError;
    fn from_str(s: &str) -> Result<Kind, DevstoneError> {
        match s.to_ascii_lowercase().as_str() {
            "li" => Ok(Kind::Li),
            "hi" => Ok(Kind::Hi),
            "ho" => Ok(Kind::Ho),
            "homod" => Ok(Kind::HoMod),
            _ => Err(DevstoneError::UnknownKind(s.to_string())),
        }
    }
}

/// DEVStone errors.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum DevstoneError {
    /// Not one of li, hi, ho, homod.
    #[error("unknown DEVStone kind \"{0}\" (expected li, hi, ho or homod)")]
    UnknownKind(String),
    /// Width below 2 or depth below 1.
    #[error("DEVStone needs width >= 2 and depth >= 1 (got width {width}, depth {depth})")]
    BadShape {
        /// Requested width.
        width: usize,
        /// Requested depth.
        depth: usize,
    },
    /// Deeper than [`MAX_DEPTH`] or more than [`MAX_ATOMICS`] atomic models.
    #[error("DEVStone {width}x{depth} is too large: depth must be at most {max_depth} and width x depth (width² x depth for HOmod) at most {max_atomics} atomic models")]
    TooLarge {
        /// Requested width.
        width: usize,
        /// Requested depth.
        depth: usize,
        /// [`MAX_DEPTH`].
        max_depth: usize,
        /// [`MAX_ATOMICS`].
        max_atomics: usize,
    },
    /// The model failed to build (a bug in this module).
    #[error(transparent)]
    Build(Box<BuildError>),
    /// The run failed.
    #[error(transparent)]
    Run(Box<SimulationError>),
}

impl From<BuildError> for DevstoneError {
    fn from(e: BuildError) -> Self {
        DevstoneError::Build(Box::new(e))
    }
}

impl From<SimulationError> for DevstoneError {
    fn from(e: SimulationError) -> Self {
        DevstoneError::Run(Box::new(e))
    }
}

/// The DEVStone atomic model: passive until an input arrives, then one output at once.
#[derive(Debug, Default)]
pub struct DevstoneAtomic {
    active: bool,
    received: u64,
}

const OUT: OutPort = OutPort(0);
static INS: [PortDecl; 1] = [PortDecl::any("in")];
static OUTS: [PortDecl; 1] = [PortDecl::any("out")];

impl Atomic for DevstoneAtomic {
    type Msg = u64;
    fn input_ports(&self) -> &[PortDecl] {
        &INS
    }
    fn output_ports(&self) -> &[PortDecl] {
        &OUTS
    }
    fn ta(&self) -> Duration {
        if self.active {
            Duration::ZERO
        } else {
            Duration::INFINITY
        }
    }
    fn delta_int(&mut self) -> Result<(), ModelError> {
        self.active = false;
        Ok(())
    }
    fn delta_ext(&mut self, _e: Duration, bag: Bag<'_, u64>) -> Result<(), ModelError> {
        // One input port: every message in the bag arrived on it.
        self.received += bag.len() as u64;
        self.active = true;
        Ok(())
    }
    fn lambda(&self, out: &mut Outbox<'_, u64>) {
        out.send(OUT, self.received);
    }
}

/// Deepest DEVStone model built. Building and flattening take no stack per level; the bound
/// keeps a typo (`--depth 18446744073709551615`) from exhausting memory.
pub const MAX_DEPTH: usize = 100_000;

/// Most atomic models of a DEVStone model (bounded as `width · depth`, `width² · depth` for
/// HOmod): about 2 GB of models, routes and schedule.
pub const MAX_ATOMICS: usize = 10_000_000;

fn check(kind: Kind, width: usize, depth: usize) -> Result<(), DevstoneError> {
    if width < 2 || depth < 1 {
        return Err(DevstoneError::BadShape { width, depth });
    }
    let per_level = match kind {
        Kind::HoMod => width.checked_mul(width),
        _ => Some(width),
    };
    let atomics = per_level.and_then(|w| w.checked_mul(depth));
    if depth > MAX_DEPTH || !matches!(atomics, Some(a) if a <= MAX_ATOMICS) {
        return Err(DevstoneError::TooLarge {
            width,
            depth,
            max_depth: MAX_DEPTH,
            max_atomics: MAX_ATOMICS,
        });
    }
    Ok(())
}

fn atom(c: &mut Coupled<u64>, name: &str) -> ChildId {
    c.add_atomic(name, DevstoneAtomic::default())
}

/// `A{i}`, or `A{layer}_{i}` with a layer: the atomic names, written into `buf` without
/// `format!` (whose machinery cost ~700 instructions a name; HO 300×300 names 89,402 atomics)
/// and without an allocation a name.
fn atom_name(buf: &mut String, layer: Option<usize>, i: usize) -> &str {
    buf.clear();
    buf.push('A');
    if let Some(l) = layer {
        push_decimal(buf, l);
        buf.push('_');
    }
    push_decimal(buf, i);
    buf
}

/// Appends the decimal digits of `n`.
fn push_decimal(s: &mut String, mut n: usize) {
    let mut buf = [0u8; 20];
    let mut k = buf.len();
    loop {
        k -= 1;
        buf[k] = b'0' + (n % 10) as u8;
        n /= 10;
        if n == 0 {
            break;
        }
    }
    s.extend(buf[k..].iter().map(|&b| char::from(b)));
}

/// Children and couplings of level `depth` (exactly, so that each level is allocated once at
/// its size: the couplings of all levels are alive together until the model is flattened).
fn level_sizes(kind: Kind, w: usize, depth: usize) -> (usize, usize) {
    match kind {
        _ if depth == 1 => (1, 2),
        Kind::Li => (w, w + 1),
        Kind::Hi => (w, 2 * w - 1),
        Kind::Ho => (w, 3 * w - 1),
        Kind::HoMod => (
            1 + 2 * (w - 1) + (w - 1) * (w - 2) / 2,
            2 * w + (w - 1) * (w - 1) + w * (w - 1) / 2,
        ),
    }
}

/// Level `depth` of the model, around `inner` (level `depth - 1`; `None` at depth 1).
fn level(kind: Kind, width: usize, depth: usize, inner: Option<Coupled<u64>>) -> Coupled<u64> {
    let w = width;
    let (children, couplings) = level_sizes(kind, w, depth);
    let mut c = Coupled::with_capacity(format!("L{depth}"), children, couplings);
    let mut buf = String::with_capacity(24);
    let two_inputs = matches!(kind, Kind::Ho | Kind::HoMod);
    c.add_input("in");
    if two_inputs {
        c.add_input("in2");
    }
    c.add_output("out");
    if kind == Kind::Ho {
        c.add_output("out2");
    }
    if depth == 1 {
        let a = atom(&mut c, atom_name(&mut buf, None, 1));
        c.connect("in", (a, "in"));
        c.connect((a, "out"), "out");
        return c;
    }
    let Some(inner) = inner else {
        return c;
    };
    let inner = c.add_coupled(inner);
    c.connect("in", (inner, "in"));
    c.connect((inner, "out"), "out");
    match kind {
        Kind::Li | Kind::Hi | Kind::Ho => {
            if kind == Kind::Ho {
                c.connect("in2", (inner, "in2"));
            }
            let feed: &'static str = if kind == Kind::Ho { "in2" } else { "in" };
            let mut prev: Option<ChildId> = None;
            for i in 1..width {
                let a = atom(&mut c, atom_name(&mut buf, None, i));
                c.connect(feed, (a, "in"));
                if kind != Kind::Li {
                    if let Some(p) = prev {
                        c.connect((p, "out"), (a, "in"));
                    }
                }
                if kind == Kind::Ho {
                    c.connect((a, "out"), "out2");
                }
                prev = Some(a);
            }
        }
        Kind::HoMod => {
            // Layer 1: fed from in2, each coupled to the inner model's in2.
            let layer1: Vec<ChildId> = (1..width)
                .map(|i| atom(&mut c, atom_name(&mut buf, Some(1), i)))
                .collect();
            for &a in &layer1 {
                c.connect("in2", (a, "in"));
                c.connect((a, "out"), (inner, "in2"));
            }
            // Layer 2: the first fed from in2, each coupled to every atomic of layer 1.
            let mut prev: Vec<ChildId> = (1..width)
                .map(|i| atom(&mut c, atom_name(&mut buf, Some(2), i)))
                .collect();
            c.connect("in2", (prev[0], "in"));
            for &a in &prev {
                for &b in &layer1 {
                    c.connect((a, "out"), (b, "in"));
                }
            }
            // Layers 3..w: a triangle, each one shorter; atomic i feeds atomic i + 1 of the previous
            // layer (as in the reference implementation, which the closed formulae count).
            for layer in 3..=width {
                let row: Vec<ChildId> = (1..prev.len())
                    .map(|i| atom(&mut c, atom_name(&mut buf, Some(layer), i)))
                    .collect();
                for (i, &a) in row.iter().enumerate() {
                    if i == 0 {
                        c.connect("in2", (a, "in"));
                    }
                    c.connect((a, "out"), Endpoint::child(prev[i + 1], "in"));
                }
                prev = row;
            }
        }
    }
    c
}

/// Build the DEVStone model tree of `kind`, width `w` and depth `d`.
pub fn build(kind: Kind, width: usize, depth: usize) -> Result<Coupled<u64>, DevstoneError> {
    check(kind, width, depth)?;
    // Innermost first: one loop iteration per level, not one stack frame.
    let mut model = level(kind, width, 1, None);
    for d in 2..=depth {
        model = level(kind, width, d, Some(model));
    }
    Ok(model)
}

/// Closed-form counts for a DEVStone model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    /// Atomic models.
    pub atomics: u64,
    /// Internal transitions (confluent ones included).
    pub internal_transitions: u64,
    /// External transitions (confluent ones included).
    pub external_transitions: u64,
    /// Messages delivered to atomic models (seeds included).
    pub events: u64,
    /// External-input couplings.
    pub eic: u64,
    /// Internal couplings.
    pub ic: u64,
    /// External-output couplings.
    pub eoc: u64,
}

/// The closed formulae of `shared/data/devstone.md` (Parallel-DEVS semantics).
pub fn expected(kind: Kind, width: usize, depth: usize) -> Counts {
    let (w, d) = (width as u64, depth as u64);
    let tri = w * (w - 1) / 2;
    match kind {
        Kind::Li => {
            let n = (w - 1) * (d - 1) + 1;
            Counts {
                atomics: n,
                internal_transitions: n,
                external_transitions: n,
                events: n,
                eic: w * (d - 1) + 1,
                ic: 0,
                eoc: d,
            }
        }
        Kind::Hi | Kind::Ho => {
            let n = (w - 1) * (d - 1) + 1;
            let tr = tri * (d - 1) + 1;
            let (eic, eoc) = if kind == Kind::Hi {
                (w * (d - 1) + 1, d)
            } else {
                ((w + 1) * (d - 1) + 1, w * (d - 1) + 1)
            };
            Counts {
                atomics: n,
                internal_transitions: tr,
                external_transitions: tr,
                events: tr,
                eic,
                ic: (w - 2) * (d - 1),
                eoc,
            }
        }
        Kind::HoMod => {
            let n = ((w - 1) + tri) * (d - 1) + 1;
            let mut tr = 1;
            for k in 1..d {
                tr += (1 + (k - 1) * (w - 1)) * tri + (w - 1) * (w + (k - 1) * (w - 1));
            }
            let a: u64 = (2..d).map(|i| 1 + (i - 1) * (w - 1)).sum();
            let ev = if d == 1 {
                1
            } else {
                1 + 2 * (w - 1)
                    + 2 * a * (w - 1) * (w - 1)
                    + (a + 1) * ((w - 1) * (w - 1) + (w - 2) * (w - 1) / 2)
            };
            Counts {
                atomics: n,
                internal_transitions: tr,
                external_transitions: tr,
                events: ev,
                eic: (2 * w - 1) * (d - 1) + 1,
                ic: ((w - 1) * (w - 1) + tri) * (d - 1),
                eoc: d,
            }
        }
    }
}

/// What one DEVStone run measured.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Report {
    /// Variant.
    pub kind: String,
    /// Width.
    pub width: usize,
    /// Depth.
    pub depth: usize,
    /// Atomic models.
    pub atomics: u64,
    /// Internal transitions (confluent included).
    pub internal_transitions: u64,
    /// External transitions (confluent included).
    pub external_transitions: u64,
    /// Messages delivered to atomic models.
    pub events: u64,
    /// Steps (zero-time instants).
    pub steps: u64,
    /// Model construction and flattening \[s\].
    pub build_seconds: f64,
    /// Simulation phase only \[s\].
    pub seconds: f64,
}

/// Build and run one DEVStone model, timing the build and the simulation separately.
pub fn run(kind: Kind, width: usize, depth: usize) -> Result<Report, DevstoneError> {
    let t0 = Instant::now();
    let model = build(kind, width, depth)?;
    let mut sim = Simulation::new(model)?;
    // Every DEVStone run is finite; its zero-time steps at t = 0 are bounded by the model size.
    sim.set_max_steps_per_instant(u64::MAX);
    let build_seconds = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    for p in 0..sim.root_inputs().len() {
        sim.inject(Time::ZERO, crate::devs::RootInput(p as u32), 0)?;
    }
    sim.run()?;
    let seconds = t1.elapsed().as_secs_f64();
    let s = sim.stats();
    Ok(Report {
        kind: kind.to_string(),
        width,
        depth,
        atomics: sim.len() as u64,
        internal_transitions: s.internal_transitions,
        external_transitions: s.external_transitions,
        events: s.messages,
        steps: s.steps,
        build_seconds,
        seconds,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn documented_examples() {
        let ho = expected(Kind::Ho, 20, 20);
        assert_eq!((ho.atomics, ho.internal_transitions), (362, 3611));
        let li = expected(Kind::Li, 50, 50);
        assert_eq!((li.atomics, li.internal_transitions), (2402, 2402));
        let ho3 = expected(Kind::Ho, 300, 300);
        assert_eq!(
            (ho3.atomics, ho3.internal_transitions),
            (89_402, 13_410_151)
        );
        let hm = expected(Kind::HoMod, 20, 20);
        assert_eq!((hm.internal_transitions, hm.events), (689_872, 4_097_389));
        assert_eq!(
            expected(Kind::HoMod, 50, 50).internal_transitions,
            73_593_052
        );
    }

    #[test]
    fn level_sizes_are_exact() {
        for kind in [Kind::Li, Kind::Hi, Kind::Ho, Kind::HoMod] {
            for w in [2, 3, 7, 30] {
                let mut inner = None;
                for d in 1..=3 {
                    let c = level(kind, w, d, inner.take());
                    let want = level_sizes(kind, w, d);
                    assert_eq!(
                        (c.children.len(), c.couplings.len()),
                        want,
                        "{kind} {w} {d}"
                    );
                    inner = Some(c);
                }
            }
        }
    }

    #[test]
    fn atom_names_as_format_writes_them() {
        for i in [0, 1, 9, 10, 99, 300, 12_345, usize::MAX] {
            let mut buf = String::from("left over");
            assert_eq!(atom_name(&mut buf, None, i), format!("A{i}"));
            assert_eq!(atom_name(&mut buf, Some(i), 7), format!("A{i}_7"));
        }
    }

    #[test]
    fn bad_shape_is_an_error() {
        assert!(matches!(
            build(Kind::Li, 1, 3),
            Err(DevstoneError::BadShape { .. })
        ));
        assert!(matches!(
            build(Kind::Li, 3, 0),
            Err(DevstoneError::BadShape { .. })
        ));
        assert!(matches!(
            "xx".parse::<Kind>(),
            Err(DevstoneError::UnknownKind(_))
        ));
    }
}

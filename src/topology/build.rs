//! Building a parsed topology into a [`Model`]: the vehicle facts of each coupled model, its
//! blocks, sub-topologies, couplings and required inputs, then the flattened simulation.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::devs::{BuildError, Coupled, Endpoint, PortDecl, Simulation};
use crate::powertrain::block::{BlockError, BlockKind, BlockVtable, BuildContext, Need, Quantity};
use crate::powertrain::blocks::fuel_tank::DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L;
use crate::powertrain::{Msg, Vehicle};

use super::events::{self, DistanceScript, EventRoute, EventScript};
use super::overrides::{self, Override, OverrideError};
use super::registry::Built;
use super::{
    parse_file_with, BuiltBlock, ComponentSpec, LoadOptions, Model, SubSpec, TopologyError,
    TopologyFile,
};

pub(super) fn build(
    mut file: TopologyFile,
    path: &Path,
    opts: &LoadOptions,
) -> Result<Model, TopologyError> {
    let name = file.name.clone();
    if let Some(script) = &opts.events {
        script.attach(&mut file);
    }
    let mut b = Builder {
        opts,
        blocks: Vec::new(),
        chain: vec![Include::of(path)],
        unconnected: None,
        files: std::cell::RefCell::new(vec![path.to_path_buf()]),
    };
    let (root, vehicle) = b.coupled(&file, path, &name)?;
    let sim = Simulation::new(root).map_err(|e| sim_error(path, opts.events.as_ref(), e))?;
    if let Some(e) = b.unconnected.take() {
        return Err(e);
    }
    // Every atomic path once (a lookup per block by `find_model` scanned all models with the
    // same leaf name: quadratic in repeated sub-topologies).
    let index: std::collections::HashMap<String, crate::devs::ModelId> = sim
        .model_paths()
        .into_iter()
        .enumerate()
        .map(|(i, p)| (p, crate::devs::ModelId(i as u32)))
        .collect();
    let mut blocks = Vec::with_capacity(b.blocks.len());
    super::wiring::check(&sim, &index, &b.blocks)?;
    for (cpath, kind, vtable, _) in b.blocks {
        let id = index
            .get(&cpath)
            .copied()
            .ok_or_else(|| TopologyError::Missing {
                path: path.to_path_buf(),
                message: format!("internal: block {cpath} not found after build"),
            })?;
        let name = cpath.rsplit('.').next().unwrap_or_default().to_string();
        blocks.push(BuiltBlock {
            id,
            path: cpath,
            name,
            kind,
            vtable,
        });
    }
    Ok(Model {
        sim,
        blocks,
        path: path.to_path_buf(),
        files: {
            let mut files = b.files.into_inner();
            let mut seen = std::collections::HashSet::new();
            files.retain(|f| seen.insert(f.clone()));
            files
        },
        name,
        cycle: opts.cycle.clone(),
        events: opts.events.clone(),
        fuel_energy_density_j_per_l: vehicle
            .fuel
            .map_or(DEFAULT_FUEL_ENERGY_DENSITY_J_PER_L, |f| {
                f.energy_density_j_per_l
            }),
        vehicle,
    })
}

struct Builder<'a> {
    opts: &'a LoadOptions,
    /// Every block built so far: path, kind, vtable and the file it is written in.
    blocks: Vec<(String, BlockKind, BlockVtable, PathBuf)>,
    /// The files being built, outermost first (include loops).
    chain: Vec<Include>,
    /// The first unconnected required input, reported after the kernel's own checks.
    unconnected: Option<TopologyError>,
    /// Every topology file read ([`Model::files`]).
    files: std::cell::RefCell<Vec<PathBuf>>,
}

fn invalid(path: &Path, component: &str, message: impl std::fmt::Display) -> TopologyError {
    TopologyError::Invalid {
        path: path.to_path_buf(),
        component: component.to_string(),
        message: message.to_string(),
    }
}

/// A block error of component `cpath` (a `kind`) written in `path`.
fn block_error(path: &Path, cpath: &str, kind: &str, e: BlockError) -> TopologyError {
    match e {
        BlockError::NeedsCycle => TopologyError::Missing {
            path: path.to_path_buf(),
            message: format!(
                "component \"{cpath}\" is a {kind}: give a drive cycle (--cycle udds, hwfet or a CSV path)"
            ),
        },
        e => invalid(path, cpath, e),
    }
}

/// Checks that the block `component`, reached by scripted event route `r`, has input `port`,
/// and that the messages of the events with this target fit the port's kind.
fn check_event_port(
    script: Option<&EventScript>,
    r: &EventRoute,
    target: String,
    component: &str,
    port: &str,
    built: &Built,
) -> Result<(), TopologyError> {
    let inputs = &built.inputs;
    if let Some(k) = inputs.iter().position(|p| p == port) {
        let bounds = built
            .input_bounds
            .iter()
            .find(|(p, ..)| p == port)
            .map(|&(_, lo, hi)| (lo, hi));
        return match (script, built.input_kinds.get(k)) {
            (Some(s), Some(kind)) => s.check_kind(&target, kind, bounds),
            _ => Ok(()),
        };
    }
    let hint = crate::devs::did_you_mean(port, inputs.iter().map(String::as_str))
        .map(|s| format!(" (did you mean \"{s}\"?)"))
        .unwrap_or_default();
    let known: Vec<String> = inputs.iter().map(|n| format!("\"{n}\"")).collect();
    Err(TopologyError::Event {
        path: script.map_or_else(|| PathBuf::from("(events)"), |s| s.path.clone()),
        line_col: script.and_then(|s| s.position(r.event)),
        index: r.event,
        target,
        message: format!(
            "\"{component}\" has no input port \"{port}\"{hint}; its inputs are {}",
            known.join(", ")
        ),
    })
}

/// A kernel error about the way in of a distance-triggered event (an input that takes one
/// source, already fed by a coupling), said against the event in the script; other errors
/// against the topology file.
fn sim_error(path: &Path, script: Option<&EventScript>, e: BuildError) -> TopologyError {
    if let (Some(s), BuildError::ManySources { port, sources }) = (script, &e) {
        let prefix = format!("{}.", events::SCRIPT_COMPONENT);
        let fed: Vec<&String> = sources.iter().filter(|x| !x.starts_with(&prefix)).collect();
        let event = sources.iter().find_map(|x| {
            let out = x.strip_prefix(&prefix)?;
            s.events.iter().position(|ev| {
                matches!(ev.at, events::EventTrigger::Distance(_))
                    && events::root_port_name(&ev.target) == out
            })
        });
        if let Some(i) = event {
            let by: Vec<String> = fed.iter().map(|f| format!("`{f}`")).collect();
            return TopologyError::Event {
                path: s.path.clone(),
                line_col: s.position(i),
                index: i,
                target: s.events[i].target.clone(),
                message: format!(
                    "the input takes one source and is already fed by {} in {}: a \
                     distance-triggered event cannot also feed it",
                    by.join(", "),
                    path.display()
                ),
            };
        }
        let _ = port;
    }
    TopologyError::Build {
        path: path.to_path_buf(),
        error: Box::new(e),
    }
}

/// The file a sub-topology comes from, relative to the including file.
fn sub_path(path: &Path, rel: &str) -> PathBuf {
    path.parent().unwrap_or(Path::new(".")).join(rel)
}

/// A file on the include chain: as written (for messages) and as the file it is (for loops:
/// `a/../a/x.ron` is `a/x.ron`).
#[derive(Clone)]
struct Include {
    path: PathBuf,
    file: PathBuf,
}

impl Include {
    fn of(path: &Path) -> Include {
        Include {
            path: path.to_path_buf(),
            file: std::fs::canonicalize(path).unwrap_or_else(|_| path.to_path_buf()),
        }
    }
}

/// Whether including `next` from the end of `chain` would loop.
fn loops(chain: &[Include], next: &Include) -> bool {
    chain.iter().any(|i| i.file == next.file)
}

impl Builder<'_> {
    /// The vehicle facts of `file`'s tree: each block component, in the documented search
    /// order (`file`'s own components in order, then each sub-topology's tree by the same rule,
    /// in component order), validated (errors name the component) and then described. A
    /// sub-topology file that cannot be read or parsed, or that would loop, is skipped here:
    /// building it reports the error.
    ///
    /// `rel` is `file`'s path relative to the topology the facts are for (empty for itself):
    /// facts offered by several components are named `rel.component`.
    fn vehicle(
        &self,
        file: &TopologyFile,
        path: &Path,
        model_path: &str,
        rel: &str,
        chain: &mut Vec<Include>,
        v: &mut Vehicle,
    ) -> Result<(), TopologyError> {
        let relative = |name: &str| {
            if rel.is_empty() {
                name.to_string()
            } else {
                format!("{rel}.{name}")
            }
        };
        for (name, spec) in &file.components {
            if let ComponentSpec::Block(b) = spec {
                let cpath = format!("{model_path}.{name}");
                b.validate()
                    .map_err(|e| block_error(path, &cpath, b.type_name(), e))?;
                if !self.opts.allow_slow {
                    for (field, value) in b.time_steps() {
                        if value < super::MIN_TIME_STEP_S {
                            return Err(TopologyError::TooSlow {
                                path: path.to_path_buf(),
                                component: cpath,
                                field,
                                value,
                                min: super::MIN_TIME_STEP_S,
                            });
                        }
                    }
                }
                b.describe(v);
                v.name_offers(&relative(name));
            }
        }
        for (name, spec) in &file.components {
            let ComponentSpec::Sub(sub) = spec else {
                continue;
            };
            let cpath = format!("{model_path}.{name}");
            match sub {
                SubSpec::Inline(f) => self.vehicle(f, path, &cpath, &relative(name), chain, v)?,
                SubSpec::File { path: rel, set } => {
                    let p = sub_path(path, rel);
                    let next = Include::of(&p);
                    if loops(chain, &next) || chain.len() >= super::MAX_INCLUDE_DEPTH {
                        continue;
                    }
                    if let Ok(f) = self.read_sub(&p, path, set) {
                        chain.push(next);
                        self.vehicle(&f, &p, &cpath, &relative(name), chain, v)?;
                        chain.pop();
                    }
                }
            }
        }
        Ok(())
    }

    /// Builds `file` (written in `path`) as the coupled model at `model_path`; returns it with
    /// its vehicle facts.
    fn coupled(
        &mut self,
        file: &TopologyFile,
        path: &Path,
        model_path: &str,
    ) -> Result<(Coupled<Msg>, Vehicle), TopologyError> {
        let mut c = Coupled::<Msg>::with_capacity(
            file.name.clone(),
            file.components.len(),
            file.couplings.len(),
        );
        for p in &file.inputs {
            c.add_input_port(PortDecl::owned(p.name.clone(), p.kind.clone()));
        }
        for p in &file.outputs {
            c.add_output_port(PortDecl::owned(p.name.clone(), p.kind.clone()));
        }
        let (routes, event_ports) = self.event_routes(&mut c, file)?;
        let mut vehicle = Vehicle::default();
        let mut chain = self.chain.clone();
        self.vehicle(file, path, model_path, "", &mut chain, &mut vehicle)?;
        let ctx = BuildContext {
            cycle: self.opts.cycle.as_ref(),
            vehicle: &vehicle,
            dir: path.parent(),
        };
        // Inputs that must be coupled, per component; the first component reporting the
        // vehicle's position (for distance-triggered events).
        let mut needs: Vec<(&str, Vec<(String, Need)>)> = Vec::new();
        let mut position_source = None;
        for (name, spec) in &file.components {
            let cpath = format!("{model_path}.{name}");
            match spec {
                ComponentSpec::Block(b) => {
                    let built = b
                        .build_into(name, &ctx, &mut c)
                        .map_err(|e| block_error(path, &cpath, b.type_name(), e))?;
                    for (_, port, r) in event_ports.iter().filter(|(c, _, _)| c == name) {
                        check_event_port(
                            self.opts.events.as_ref(),
                            r,
                            self.event_target(r),
                            name,
                            port,
                            &built,
                        )?;
                    }
                    if position_source.is_none() && built.quantities.has(Quantity::Position) {
                        position_source = Some((name.as_str(), built.outputs.clone()));
                    }
                    needs.push((name, built.needs));
                    self.blocks
                        .push((cpath, built.kind, built.vtable, path.to_path_buf()));
                }
                ComponentSpec::Sub(sub) => {
                    if self.chain.len() >= super::MAX_INCLUDE_DEPTH {
                        let mut chain: Vec<PathBuf> =
                            self.chain.iter().map(|i| i.path.clone()).collect();
                        if let SubSpec::File { path: rel, .. } = sub {
                            chain.push(sub_path(path, rel));
                        }
                        return Err(TopologyError::IncludeTooDeep {
                            max: super::MAX_INCLUDE_DEPTH,
                            chain,
                        });
                    }
                    let (mut sub_file, sub_path) = match sub {
                        SubSpec::Inline(f) => ((**f).clone(), path.to_path_buf()),
                        SubSpec::File { path: rel, set } => {
                            let p = sub_path(path, rel);
                            let next = Include::of(&p);
                            if loops(&self.chain, &next) {
                                let mut chain: Vec<PathBuf> =
                                    self.chain.iter().map(|i| i.path.clone()).collect();
                                chain.push(p);
                                return Err(TopologyError::IncludeLoop { chain });
                            }
                            let f = self.read_sub(&p, path, set).map_err(|e| {
                                match e {
                                    // Say which component of which file wanted it.
                                    TopologyError::Io {
                                        path: missing,
                                        error,
                                    } => invalid(
                                        path,
                                        &cpath,
                                        format!(
                                            "sub-topology {}: cannot read: {error}",
                                            missing.display()
                                        ),
                                    ),
                                    e => e,
                                }
                            })?;
                            (f, p)
                        }
                    };
                    // Scripted events for components inside it come in through ports
                    // added to it.
                    sub_file.event_routes.extend(
                        routes
                            .iter()
                            .filter(|(c, _)| c == name)
                            .map(|(_, r)| r.clone()),
                    );
                    // The component's name wins over the sub-topology's own: it is what
                    // couplings in this file use.
                    self.chain.push(Include::of(&sub_path));
                    let (mut sub_c, _) = self.coupled(&sub_file, &sub_path, &cpath)?;
                    self.chain.pop();
                    sub_c.rename(name.clone());
                    c.add_coupled(sub_c);
                }
            }
        }
        self.couple(&mut c, file, path)?;
        if let Some(script) = &file.pending_script {
            self.add_script(&mut c, script, position_source, path, model_path)?;
        }
        let event_fed: Vec<(&str, &str)> = event_ports
            .iter()
            .map(|(c, p, _)| (c.as_str(), p.as_str()))
            .collect();
        self.check_needs(file, &needs, &event_fed, path, model_path);
        Ok((c, vehicle))
    }

    /// The event script's file (for errors).
    fn script_path(&self) -> &Path {
        self.opts
            .events
            .as_ref()
            .map_or(Path::new("(events)"), |s| s.path.as_path())
    }

    /// The way in of each scripted event routed through `file`: adds the input ports and the
    /// couplings to `c`. Returns the routes handed on to sub-topologies (by component) and
    /// the block ports the events reach here (`component`, `port`, route), to be checked once
    /// the blocks are built.
    #[allow(clippy::type_complexity)]
    fn event_routes(
        &self,
        c: &mut Coupled<Msg>,
        file: &TopologyFile,
    ) -> Result<(Vec<(String, EventRoute)>, Vec<(String, String, EventRoute)>), TopologyError> {
        let script = self.script_path();
        let mut inner: Vec<(String, EventRoute)> = Vec::new();
        let mut ports: Vec<(String, String, EventRoute)> = Vec::new();
        let mut done: Vec<&EventRoute> = Vec::new();
        for r in &file.event_routes {
            // Two events (a timed and a distance one) reaching the same sub-topology port.
            if done
                .iter()
                .any(|d| d.from == r.from && d.target == r.target)
            {
                continue;
            }
            done.push(r);
            let bad = |message: String| TopologyError::Event {
                path: script.to_path_buf(),
                line_col: self.opts.events.as_ref().and_then(|s| s.position(r.event)),
                index: r.event,
                target: self.event_target(r),
                message,
            };
            if r.add_input && !file.inputs.iter().any(|p| p.name == r.from) {
                c.add_input_port(PortDecl::owned(r.from.clone(), crate::devs::ANY_KIND));
            }
            let name = &r.target[0];
            let Some(spec) = file.component(name) else {
                let names = file.components.iter().map(|(n, _)| n.as_str());
                let hint = crate::devs::did_you_mean(name, names.clone())
                    .map(|s| format!(" (did you mean \"{s}\"?)"))
                    .unwrap_or_default();
                let known: Vec<String> = names.map(|n| format!("\"{n}\"")).collect();
                return Err(bad(format!(
                    "\"{}\" has no component \"{name}\"{hint}; its components are {}",
                    file.name,
                    known.join(", ")
                )));
            };
            match (spec, r.target.len()) {
                (ComponentSpec::Block(_), 2) => {
                    c.connect(
                        Endpoint::from(r.from.clone()),
                        Endpoint::named(name.clone(), r.target[1].clone()),
                    );
                    ports.push((name.clone(), r.target[1].clone(), r.clone()));
                }
                (ComponentSpec::Block(b), _) => {
                    return Err(bad(format!(
                        "\"{name}\" is a {} block, not a sub-topology: its ports are named \
                         \"{name}.port\"",
                        b.type_name()
                    )))
                }
                (ComponentSpec::Sub(_), 2) => {
                    return Err(bad(format!(
                        "\"{name}\" is a sub-topology: name a component inside it, \
                         \"{name}.component.port\""
                    )))
                }
                (ComponentSpec::Sub(_), _) => {
                    let port = events::root_port_name(&r.target[1..].join("."));
                    c.connect(
                        Endpoint::from(r.from.clone()),
                        Endpoint::named(name.clone(), port.clone()),
                    );
                    inner.push((
                        name.clone(),
                        EventRoute {
                            from: port,
                            add_input: true,
                            target: r.target[1..].to_vec(),
                            event: r.event,
                        },
                    ));
                }
            }
        }
        Ok((inner, ports))
    }

    /// The target of route `r`'s event as written in the script.
    fn event_target(&self, r: &EventRoute) -> String {
        self.opts
            .events
            .as_ref()
            .and_then(|s| s.events.get(r.event))
            .map_or_else(|| r.target.join("."), |e| e.target.clone())
    }

    /// Reads the sub-topology file `p` (included from `including`) and applies its overrides.
    fn read_sub(
        &self,
        p: &Path,
        including: &Path,
        set: &[Override],
    ) -> Result<TopologyFile, TopologyError> {
        self.files.borrow_mut().push(p.to_path_buf());
        let mut f = parse_file_with(p, &self.opts.registry)?;
        let located = |o: &Override, error: OverrideError| {
            let (path, line_col) = match &o.origin {
                Some(origin) => (origin.path.clone(), origin.line_col),
                None => (including.to_path_buf(), None),
            };
            TopologyError::Override {
                path,
                line_col,
                error: Box::new(error),
            }
        };
        // A value of the right type may still be out of range: said against the key (the last
        // one setting that block), not against the part's file, which holds another value.
        overrides::apply_all(&mut f, set).map_err(|(i, error)| located(&set[i], *error))?;
        Ok(f)
    }

    /// Adds the distance-event block, fed with the position of `source`.
    fn add_script(
        &mut self,
        c: &mut Coupled<Msg>,
        script: &DistanceScript,
        source: Option<(&str, Vec<String>)>,
        path: &Path,
        model_path: &str,
    ) -> Result<(), TopologyError> {
        let missing = |message: String| TopologyError::Missing {
            path: path.to_path_buf(),
            message,
        };
        let (source, outputs) = source.ok_or_else(|| {
            missing(
                "distance-triggered events need a top-level component reporting the vehicle \
                 position (the Wheels) with a position_m output"
                    .into(),
            )
        })?;
        if !outputs.iter().any(|o| o == "position_m") {
            return Err(missing(format!(
                "distance-triggered events follow the position of \"{model_path}.{source}\", \
                 which has no position_m output"
            )));
        }
        self.blocks.push((
            format!("{model_path}.{}", events::SCRIPT_COMPONENT),
            BlockKind::of::<DistanceScript>("EventScript"),
            BlockVtable::of::<DistanceScript>(),
            path.to_path_buf(),
        ));
        c.add_atomic(events::SCRIPT_COMPONENT, script.clone());
        c.connect(
            Endpoint::from(format!("{source}.position_m")),
            Endpoint::from(format!("{}.position_m", events::SCRIPT_COMPONENT)),
        );
        Ok(())
    }

    /// The file's couplings, checked for form.
    fn couple(
        &self,
        c: &mut Coupled<Msg>,
        file: &TopologyFile,
        path: &Path,
    ) -> Result<(), TopologyError> {
        for (i, (src, dst)) in file.couplings.iter().enumerate() {
            for (end, what) in [(src, "source"), (dst, "destination")] {
                if end.is_empty()
                    || end.starts_with('.')
                    || end.ends_with('.')
                    || end.matches('.').count() > 1
                {
                    return Err(TopologyError::Coupling {
                        path: path.to_path_buf(),
                        index: i,
                        message: format!(
                            "{what} \"{end}\" must be \"component.port\" or a root port name"
                        ),
                    });
                }
            }
            c.connect(Endpoint::from(src.clone()), Endpoint::from(dst.clone()));
        }
        Ok(())
    }

    /// Records the first required input left unconnected. It is reported after the kernel's
    /// own checks, which explain a miswired coupling (a wrong direction, say) better than "not
    /// connected".
    fn check_needs(
        &mut self,
        file: &TopologyFile,
        needs: &[(&str, Vec<(String, Need)>)],
        event_fed: &[(&str, &str)],
        path: &Path,
        model_path: &str,
    ) {
        let fed: BTreeSet<(&str, &str)> = file
            .couplings
            .iter()
            .filter_map(|(_, dst)| dst.split_once('.'))
            .chain(event_fed.iter().copied())
            .collect();
        for (name, ports) in needs {
            let is_fed = |p: &str| fed.contains(&(*name, p));
            let mut missing = None;
            for (port, need) in ports {
                match need {
                    Need::Required if !is_fed(port) => missing = Some(port.clone()),
                    Need::OneOf(group) => {
                        let members: Vec<&str> = ports
                            .iter()
                            .filter(|(_, n)| *n == Need::OneOf(group))
                            .map(|(p, _)| p.as_str())
                            .collect();
                        if !members.iter().any(|p| is_fed(p)) {
                            missing = Some(match members.split_first() {
                                Some((first, rest)) if !rest.is_empty() => {
                                    format!("{first} (or {})", rest.join(", "))
                                }
                                _ => port.clone(),
                            });
                        }
                    }
                    _ => {}
                }
                if missing.is_some() {
                    break;
                }
            }
            if let Some(port) = missing {
                self.unconnected.get_or_insert(TopologyError::Unconnected {
                    path: path.to_path_buf(),
                    component: format!("{model_path}.{name}"),
                    port,
                });
            }
        }
    }
}

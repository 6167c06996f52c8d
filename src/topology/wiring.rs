//! The wiring checks of a built model: every block's [`Block::check_wiring`] over the
//! flattened routes, so that a model whose couplings type-check but make no sense — a power
//! flow coupled to nothing, a Splitter feeding machines other than the ones it names, a bus
//! terminal reaching another pack — is refused at load time, naming the file and component.
//!
//! [`Block::check_wiring`]: crate::powertrain::Block::check_wiring

use std::collections::HashMap;
use std::path::PathBuf;

use crate::devs::{ModelId, Simulation};
use crate::powertrain::block::{BlockKind, BlockVtable, Wiring};
use crate::powertrain::Msg;

use super::TopologyError;

/// `"path.port"` of a port, split at the last dot into `(path, port)`.
fn split(full: &str) -> (&str, &str) {
    full.rsplit_once('.').unwrap_or((full, ""))
}

/// Runs every block's check; the first failure is an error naming the block's file and path.
pub(super) fn check(
    sim: &Simulation<Msg>,
    index: &HashMap<String, ModelId>,
    blocks: &[(String, BlockKind, BlockVtable, PathBuf)],
) -> Result<(), TopologyError> {
    // Receivers and sources of every block output, by full "path.port".
    let mut receivers: HashMap<String, Vec<String>> = HashMap::new();
    let mut sources: HashMap<String, Vec<String>> = HashMap::new();
    for (cpath, ..) in blocks {
        let Some(&id) = index.get(cpath) else {
            continue;
        };
        for (port, to) in sim.routes_of(id) {
            let from = format!("{cpath}.{port}");
            for dest in &to {
                sources.entry(dest.clone()).or_default().push(from.clone());
            }
            receivers.insert(from, to);
        }
    }
    for (cpath, _, vtable, file) in blocks {
        let Some(&id) = index.get(cpath) else {
            continue;
        };
        let (parent, component) = split(cpath);
        let prefix = format!("{parent}.");
        let full = |component: &str, port: &str| format!("{prefix}{component}.{port}");
        let relative = |list: Option<&Vec<String>>| -> Vec<(String, String)> {
            list.map_or_else(Vec::new, |l| {
                l.iter()
                    .map(|f| {
                        let (c, p) = split(f);
                        let c = c.strip_prefix(&prefix).unwrap_or(c);
                        (c.to_string(), p.to_string())
                    })
                    .collect()
            })
        };
        let receivers_of = |c: &str, p: &str| relative(receivers.get(&full(c, p)));
        let sources_of = |c: &str, p: &str| relative(sources.get(&full(c, p)));
        let downstream = |c: &str| {
            let head = format!("{prefix}{c}.");
            let mut all = Vec::new();
            for (from, to) in &receivers {
                if from
                    .strip_prefix(&head)
                    .is_some_and(|port| !port.contains('.'))
                {
                    all.extend(relative(Some(to)));
                }
            }
            all.sort();
            all
        };
        let wiring = Wiring {
            component,
            receivers: &receivers_of,
            sources: &sources_of,
            downstream: &downstream,
        };
        (vtable.check_wiring)(sim.model_dyn(id).as_any(), &wiring).map_err(|message| {
            TopologyError::Invalid {
                path: file.clone(),
                component: cpath.clone(),
                message,
            }
        })?;
    }
    Ok(())
}

//! Compiling declarations into a schedule ([`Plan`]), on the CPU only:
//! validation (missing inputs, cycles, two writers), culling from the
//! requested output, execution order, resource lifetimes and the assignment
//! of transients to shared textures ("slots").

use crate::GraphError;
use crate::resource::{NodeIo, Provider, TextureDesc};
use std::collections::HashMap;

/// One resource some node writes.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedResource {
    /// Its name.
    pub name: &'static str,
    /// The writing node's index (registration order).
    pub writer: usize,
    /// Who provides it.
    pub provider: Provider,
    /// Whether anything that runs reads it (or it is the output, or its
    /// running writer keeps it: [`NodeIo::write_kept`]). A dead
    /// resource is neither allocated nor, where the writer can skip it, written.
    pub live: bool,
    /// First and last position in [`Plan::order`] where it is used (writer,
    /// last reader; `usize::MAX` as the end for the output). `None` when dead.
    pub lifetime: Option<(usize, usize)>,
    /// The shared texture it lives in (graph-provided live resources only).
    pub slot: Option<usize>,
}

/// A validated, culled schedule.
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    /// The requested final output.
    pub output: &'static str,
    /// Node indices that run, in execution order (writers before readers).
    pub order: Vec<usize>,
    /// Node indices that are not recorded: nothing the output needs reads them.
    pub culled: Vec<usize>,
    /// Every written resource.
    pub resources: Vec<PlannedResource>,
    /// The textures to allocate: one per slot (usages are the union of its residents').
    pub slots: Vec<TextureDesc>,
}

impl Plan {
    /// The resource called `name`, if some node writes it.
    pub fn resource(&self, name: &str) -> Option<&PlannedResource> {
        self.resources.iter().find(|r| r.name == name)
    }

    /// Whether `name` is live (written by a node that runs and read by one, or the output).
    pub fn is_live(&self, name: &str) -> bool {
        self.resource(name).is_some_and(|r| r.live)
    }
}

#[derive(Clone, Copy, PartialEq)]
enum Mark {
    New,
    OnPath,
    Done,
}

/// Validates `nodes` (name and declarations, in registration order) and
/// schedules what `output` needs. Every node is validated, culled or not.
pub fn compile(nodes: &[(&'static str, NodeIo)], output: &'static str) -> Result<Plan, GraphError> {
    let mut writer: HashMap<&'static str, usize> = HashMap::new();
    for (i, (name, io)) in nodes.iter().enumerate() {
        for &(res, _) in &io.writes {
            if let Some(&first) = writer.get(res) {
                return Err(GraphError::DuplicateWriter {
                    resource: res,
                    first: nodes[first].0,
                    second: name,
                });
            }
            writer.insert(res, i);
        }
    }
    for (name, io) in nodes {
        if let Some(&res) = io.reads.iter().find(|r| !writer.contains_key(*r)) {
            return Err(GraphError::MissingInput {
                node: name,
                resource: res,
            });
        }
    }
    // Depth-first over reads: a node met again while on the current path is a
    // cycle; post-order is an execution order. Run from every node so cycles
    // among culled nodes are rejected too, then keep what the output reaches.
    let mut marks = vec![Mark::New; nodes.len()];
    let mut order_all = Vec::new();
    for start in 0..nodes.len() {
        visit(start, nodes, &writer, &mut marks, &mut order_all)?;
    }
    let &out_writer = writer
        .get(output)
        .ok_or(GraphError::MissingOutput { resource: output })?;
    let mut needed = vec![false; nodes.len()];
    let mut stack = vec![out_writer];
    while let Some(n) = stack.pop() {
        if !std::mem::replace(&mut needed[n], true) {
            stack.extend(nodes[n].1.reads.iter().map(|r| writer[r]));
        }
    }
    let order: Vec<usize> = order_all.into_iter().filter(|&n| needed[n]).collect();
    let culled = (0..nodes.len()).filter(|&n| !needed[n]).collect();
    let position: HashMap<usize, usize> = order.iter().enumerate().map(|(p, &n)| (n, p)).collect();

    let mut resources = Vec::new();
    for (i, (_, io)) in nodes.iter().enumerate() {
        for &(name, provider) in &io.writes {
            let lifetime = position.get(&i).and_then(|&start| {
                let last_read = order
                    .iter()
                    .enumerate()
                    .filter(|(_, n)| nodes[**n].1.reads.contains(&name))
                    .map(|(p, _)| p)
                    .max();
                if name == output {
                    Some((start, usize::MAX))
                } else if io.kept.contains(&name) {
                    Some((start, last_read.unwrap_or(start)))
                } else {
                    last_read.map(|end| (start, end))
                }
            });
            resources.push(PlannedResource {
                name,
                writer: i,
                provider,
                live: lifetime.is_some(),
                lifetime,
                slot: None,
            });
        }
    }
    let slots = assign_slots(&mut resources);
    Ok(Plan {
        output,
        order,
        culled,
        resources,
        slots,
    })
}

fn visit(
    n: usize,
    nodes: &[(&'static str, NodeIo)],
    writer: &HashMap<&'static str, usize>,
    marks: &mut [Mark],
    order: &mut Vec<usize>,
) -> Result<(), GraphError> {
    if marks[n] != Mark::New {
        return Ok(());
    }
    marks[n] = Mark::OnPath;
    for &res in &nodes[n].1.reads {
        let w = writer[res];
        if marks[w] == Mark::OnPath {
            return Err(GraphError::Cycle {
                node: nodes[n].0,
                resource: res,
            });
        }
        visit(w, nodes, writer, marks, order)?;
    }
    marks[n] = Mark::Done;
    order.push(n);
    Ok(())
}

/// Greedy interval packing: in order of first use, each graph-provided live
/// resource takes the first slot of a compatible descriptor whose resident
/// was last used strictly before this one is written, else a new slot.
fn assign_slots(resources: &mut [PlannedResource]) -> Vec<TextureDesc> {
    let mut by_start: Vec<usize> = (0..resources.len())
        .filter(|&i| resources[i].live && matches!(resources[i].provider, Provider::Graph(_)))
        .collect();
    by_start.sort_by_key(|&i| resources[i].lifetime);
    let mut slots: Vec<(TextureDesc, usize)> = Vec::new(); // (desc, busy until)
    for i in by_start {
        let Provider::Graph(desc) = resources[i].provider else {
            continue;
        };
        let (start, end) = resources[i].lifetime.expect("live");
        let free = slots
            .iter()
            .position(|(d, busy)| d.compatible(&desc) && *busy < start);
        let slot = match free {
            Some(s) => {
                slots[s].0.usage |= desc.usage;
                slots[s].1 = end;
                s
            }
            None => {
                slots.push((desc, end));
                slots.len() - 1
            }
        };
        resources[i].slot = Some(slot);
    }
    slots.into_iter().map(|(d, _)| d).collect()
}

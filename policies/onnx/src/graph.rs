//! The dependency relation of a graph's nodes, and the check that the controller sees the image
//! only through the scene-state bottleneck.

use std::collections::{HashMap, HashSet};

use crate::error::OnnxError;
use crate::export::{ACTION, IMAGE, PROPRIO, STATE_RAW};
use crate::pb::GraphProto;

/// Which node produces each tensor, and which nodes each node reads from.
#[derive(Debug, Clone)]
pub struct Dependencies<'g> {
    graph: &'g GraphProto,
    producer: HashMap<&'g str, usize>,
    /// `preds[j]`: the nodes whose outputs node `j` reads.
    preds: Vec<Vec<usize>>,
}

impl<'g> Dependencies<'g> {
    pub fn new(graph: &'g GraphProto) -> Self {
        let mut producer = HashMap::new();
        for (i, n) in graph.node.iter().enumerate() {
            for o in &n.output {
                producer.insert(o.as_str(), i);
            }
        }
        let preds = graph
            .node
            .iter()
            .map(|n| {
                let mut p: Vec<usize> = n
                    .input
                    .iter()
                    .filter_map(|i| producer.get(i.as_str()).copied())
                    .collect();
                p.sort_unstable();
                p.dedup();
                p
            })
            .collect();
        Self {
            graph,
            producer,
            preds,
        }
    }

    /// The node that produces `tensor` (`None` for graph inputs, initializers and unknowns).
    pub fn producer(&self, tensor: &str) -> Option<usize> {
        self.producer.get(tensor).copied()
    }

    /// The nodes `node` reads from directly.
    pub fn predecessors(&self, node: usize) -> &[usize] {
        &self.preds[node]
    }

    /// Every node `tensor` depends on (transitively), never passing through a node in
    /// `removed`.
    pub fn ancestors(&self, tensor: &str, removed: &HashSet<usize>) -> HashSet<usize> {
        let mut seen = HashSet::new();
        let mut stack: Vec<usize> = self.producer(tensor).into_iter().collect();
        while let Some(n) = stack.pop() {
            if removed.contains(&n) || !seen.insert(n) {
                continue;
            }
            stack.extend_from_slice(&self.preds[n]);
        }
        seen
    }

    /// Whether `target` depends on the graph input (or initializer) `source` once the nodes in
    /// `removed` are taken out of the graph.
    pub fn depends_on(&self, target: &str, source: &str, removed: &HashSet<usize>) -> bool {
        if target == source {
            return true;
        }
        self.ancestors(target, removed)
            .iter()
            .any(|&n| self.graph.node[n].input.iter().any(|i| i == source))
    }
}

/// Checks the structure the policy's safety argument rests on: `action` depends on `image` and
/// `proprio`, and once the node producing `state_raw` is removed it no longer depends on
/// `image`, i.e. every path from the image to the action passes through `state_raw`.
pub fn check_state_bottleneck(graph: &GraphProto) -> Result<(), OnnxError> {
    let deps = Dependencies::new(graph);
    let none = HashSet::new();
    for input in [IMAGE, PROPRIO] {
        if !deps.depends_on(ACTION, input, &none) {
            return Err(OnnxError::Bypass(format!(
                "`{ACTION}` does not depend on `{input}`"
            )));
        }
    }
    let head = deps
        .producer(STATE_RAW)
        .ok_or_else(|| OnnxError::Bypass(format!("no node produces `{STATE_RAW}`")))?;
    if deps.depends_on(ACTION, IMAGE, &HashSet::from([head])) {
        return Err(OnnxError::Bypass(format!(
            "`{ACTION}` depends on `{IMAGE}` through a path that avoids `{STATE_RAW}`"
        )));
    }
    Ok(())
}

//! Graphviz DOT export: frame nodes, the per-slice subgraph as a cluster, externals and sinks as
//! resource nodes, pruned nodes greyed out; edges labelled by resource. Identifiers are quoted.

use std::fmt::Write;

use crate::compiled::{CompiledGraph, ResourceScope};
use crate::draft::NodeLevel;

/// Escapes `text` for use inside a DOT double-quoted string.
fn escape(text: &str) -> String {
    text.replace('\\', "\\\\")
        .replace('"', "\\\"")
        .replace('\n', "\\n")
}

/// A quoted DOT identifier with a namespace, so node and resource names never collide.
fn id(namespace: &str, name: &str) -> String {
    format!("\"{namespace}:{}\"", escape(name))
}

impl CompiledGraph {
    /// The graph in Graphviz DOT (`dot -Tsvg`): the per-slice subgraph is `cluster_<loop>`.
    pub fn to_dot(&self) -> String {
        let mut out = String::new();
        // Writing to a String cannot fail.
        let _ = self.write_dot(&mut out);
        out
    }

    fn write_dot(&self, out: &mut String) -> std::fmt::Result {
        writeln!(out, "digraph \"{}\" {{", escape(&self.name))?;
        writeln!(out, "  rankdir=LR;")?;
        writeln!(out, "  node [shape=box, fontname=\"Helvetica\"];")?;
        writeln!(out, "  edge [fontname=\"Helvetica\", fontsize=10];")?;
        let node_line = |out: &mut String, indent: &str, i: usize| {
            let node = &self.nodes[i];
            let label = format!("{}\\n{}", escape(&node.name), escape(&node.kind));
            writeln!(
                out,
                "{indent}{} [label=\"{label}\"];",
                id("node", &node.name)
            )
        };
        // The light loop's steps, if any: its frame nodes and the slice loop inside it are
        // drawn in its cluster.
        let in_lights = |step: usize| {
            self.light_loop
                .as_ref()
                .is_some_and(|ll| ll.steps.contains(step))
        };
        for (i, node) in self.nodes.iter().enumerate() {
            if node.level == NodeLevel::Frame && !in_lights(i) {
                node_line(out, "  ", i)?;
            }
        }
        let slice_cluster = |out: &mut String, indent: &str| -> std::fmt::Result {
            let Some(lp) = &self.slice_loop else {
                return Ok(());
            };
            writeln!(out, "{indent}subgraph \"cluster_{}\" {{", escape(&lp.name))?;
            writeln!(
                out,
                "{indent}  label=\"{} (SliceLoop, per slice)\";",
                escape(&lp.name)
            )?;
            writeln!(out, "{indent}  style=rounded;")?;
            for &i in &lp.nodes {
                node_line(out, &format!("{indent}  "), i)?;
            }
            writeln!(out, "{indent}}}")
        };
        let slices_inside = self
            .slice_loop
            .as_ref()
            .is_some_and(|lp| in_lights(lp.steps.first));
        if let Some(ll) = &self.light_loop {
            writeln!(out, "  subgraph \"cluster_{}\" {{", escape(&ll.name))?;
            writeln!(
                out,
                "    label=\"{} (LightLoop, per light)\";",
                escape(&ll.name)
            )?;
            writeln!(out, "    style=rounded;")?;
            for (i, node) in self.nodes.iter().enumerate() {
                if node.level == NodeLevel::Frame && in_lights(i) {
                    node_line(out, "    ", i)?;
                }
            }
            if slices_inside {
                slice_cluster(out, "    ")?;
            }
            writeln!(out, "  }}")?;
        }
        if !slices_inside {
            slice_cluster(out, "  ")?;
        }
        for res in &self.resources {
            if res.scope == ResourceScope::External {
                let label = format!("{} (external)", escape(&res.name));
                writeln!(
                    out,
                    "  {} [shape=note, label=\"{label}\"];",
                    id("resource", &res.name)
                )?;
            } else if res.sink {
                let label = format!("{} (sink)", escape(&res.name));
                writeln!(
                    out,
                    "  {} [shape=doubleoctagon, label=\"{label}\"];",
                    id("resource", &res.name)
                )?;
            }
        }
        for (name, reason) in &self.pruned {
            let label = format!("{}\\npruned: {}", escape(name), escape(&reason.to_string()));
            writeln!(
                out,
                "  {} [style=dashed, fontcolor=gray, color=gray, label=\"{label}\"];",
                id("pruned", name)
            )?;
        }
        for res in &self.resources {
            let label = escape(&res.name);
            let from = match res.writer {
                Some(w) => id("node", &self.nodes[w].name),
                None => id("resource", &res.name),
            };
            for &reader in &res.readers {
                let to = id("node", &self.nodes[reader].name);
                writeln!(out, "  {from} -> {to} [label=\"{label}\"];")?;
            }
            if res.sink && res.writer.is_some() {
                writeln!(
                    out,
                    "  {from} -> {} [label=\"{label}\"];",
                    id("resource", &res.name)
                )?;
            }
        }
        if let Some(lp) = &self.slice_loop {
            for &(state, next) in &lp.carries {
                let (state, next) = (&self.resources[state], &self.resources[next]);
                let Some(writer) = next.writer else { continue };
                let label = format!("carry {} -> {}", escape(&next.name), escape(&state.name));
                for &reader in state.readers.iter().filter(|&&r| lp.nodes.contains(&r)) {
                    writeln!(
                        out,
                        "  {} -> {} [label=\"{label}\", style=dashed, constraint=false];",
                        id("node", &self.nodes[writer].name),
                        id("node", &self.nodes[reader].name)
                    )?;
                }
            }
        }
        writeln!(out, "}}")
    }
}

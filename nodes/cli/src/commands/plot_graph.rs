//! `manigraph plot-graph`: scene graphs (NetworkX node-link JSON) drawn as PNG.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use manigraph_core::features::contact_relations;
use manigraph_core::nodelink::{LabelledGraph, from_node_link};
use manigraph_core::{RelationId, Schema};
use manigraph_model::plot::{GraphPicture, scene_graph_png};

#[derive(Debug, Args)]
pub struct PlotGraphArgs {
    /// Node-link JSON files (`manigraph dataset export` writes them; a window draws one
    /// column per step).
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The PNG to write (one input only); default: beside each input, `.png` for `.json`.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Relation types drawn as lines, comma-separated, or `all` (every one but the temporal
    /// relation and MANIAC's `noconnection`); default: the contact relation of the schema.
    #[arg(long, value_delimiter = ',')]
    pub relations: Vec<String>,
    /// Steps per row (0: all in one row).
    #[arg(long, default_value_t = 0)]
    pub columns: usize,
}

pub fn run_plot_graph(args: &PlotGraphArgs) -> Result<()> {
    if args.out.is_some() && args.inputs.len() > 1 {
        bail!("--out names one PNG: give one input, or leave --out out to write beside each");
    }
    for input in &args.inputs {
        let (labelled, schema) =
            read_graph(input).with_context(|| format!("reading {}", input.display()))?;
        let drawn = drawn_relations(&schema, &args.relations)?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| input.with_extension("png"));
        let title = title_of(&labelled, &schema);
        let picture = GraphPicture {
            title: &title,
            drawn: &drawn,
            step_headers: &[],
            step_captions: &[],
            columns: args.columns,
        };
        scene_graph_png(&out, &labelled.graph, &schema, &picture)
            .with_context(|| format!("drawing {}", input.display()))?;
        tracing::info!(input = %input.display(), png = %out.display(), "scene graph drawn");
    }
    Ok(())
}

/// The graph and the built-in schema its `graph.schema` attribute names.
fn read_graph(path: &Path) -> Result<(LabelledGraph, Schema)> {
    let text = std::fs::read_to_string(path)?;
    let value: serde_json::Value = serde_json::from_str(&text).context("not JSON")?;
    let name = value
        .pointer("/graph/schema")
        .and_then(|v| v.as_str())
        .context("no graph.schema attribute: not a manigraph node-link graph")?;
    let schema = Schema::by_name(name)?;
    let labelled = from_node_link(value, &schema)?;
    labelled.graph.validate(Some(&schema))?;
    Ok((labelled, schema))
}

pub(crate) fn drawn_relations(schema: &Schema, requested: &[String]) -> Result<Vec<RelationId>> {
    let every = || {
        (0..schema.relations.len())
            .filter_map(|id| RelationId::try_from(id).ok())
            .filter(|&id| {
                id != schema.temporal_relation
                    && Some(id) != schema.relation_id("noconnection").ok()
            })
            .collect::<Vec<_>>()
    };
    match requested {
        [] => {
            let contacts = contact_relations(schema);
            Ok(if contacts.is_empty() {
                every()
            } else {
                contacts
            })
        }
        [all] if all == "all" => Ok(every()),
        names => names
            .iter()
            .map(|name| {
                schema
                    .relation_id(name)
                    .with_context(|| format!("--relations {name}"))
            })
            .collect(),
    }
}

fn title_of(labelled: &LabelledGraph, schema: &Schema) -> String {
    let graph = &labelled.graph;
    let frames = match (graph.frames.first(), graph.frames.last()) {
        (Some(first), Some(last)) if graph.frames.len() > 1 => format!("frames {first}-{last}"),
        (Some(frame), _) => format!("frame {frame}"),
        _ => String::new(),
    };
    let label = labelled
        .label
        .and_then(|a| schema.actions.name(usize::from(a)).ok())
        .map(|a| format!(" - {a}"))
        .unwrap_or_default();
    format!("{} {frames}{label}", graph.sequence)
}

//! `manigraph reconstruct`: a window beside the graph its code decodes to, as PNG pictures.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use manigraph_core::nodelink::to_node_link_string;
use manigraph_core::{RelationId, SceneGraph};
use manigraph_model::manifest::TrainedModel;
use manigraph_model::plot::{GraphPicture, scene_graph_png};
use manigraph_model::reconstruct::decoded_graphs;

use super::model::{SplitData, model_windows};
use super::plot_graph::drawn_relations;

#[derive(Debug, Args)]
pub struct ReconstructArgs {
    /// Model folder of an end-to-end or reconstruction model with the count decoder.
    #[arg(long)]
    pub model: PathBuf,
    #[command(flatten)]
    pub data: SplitData,
    /// Which windows of the split, by their place in its window order (0: the first window
    /// of its first demonstration); repeat for several. The output names each one's
    /// demonstration.
    #[arg(long = "index", required = true)]
    pub indices: Vec<usize>,
    /// Folder for `window_K.input.png`, `window_K.decoded.png` and the decoded graph as
    /// node-link JSON (`window_K.decoded.json`, which `plot-graph` draws too).
    #[arg(long)]
    pub out: PathBuf,
    /// Relation types drawn as lines (as `plot-graph --relations`); default: contacts.
    #[arg(long, value_delimiter = ',')]
    pub relations: Vec<String>,
}

pub fn run_reconstruct(args: &ReconstructArgs) -> Result<()> {
    let model = TrainedModel::load(&args.model)
        .with_context(|| format!("loading the model {}", args.model.display()))?;
    let (schema, set, _) = model_windows(&model, &args.data, None)?;
    for &index in &args.indices {
        if index >= set.len() {
            bail!(
                "--index {index}: the {:?} split has {} windows",
                args.data.split,
                set.len()
            );
        }
    }
    let drawn = drawn_relations(&schema, &args.relations)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let inputs: Vec<&SceneGraph> = args.indices.iter().map(|&i| &set.graphs[i]).collect();
    let refs: Vec<_> = inputs.iter().map(|g| (*g, None)).collect();
    let batch = model.net.batch(&refs, &schema);
    let out = manigraph_model::tch::no_grad(|| model.net.forward_t(&batch, false));
    let decoded = decoded_graphs(&out, &batch, &inputs, &schema)
        .with_context(|| format!("decoding with {}", model.manifest.model_id))?;
    for ((&index, input), output) in args.indices.iter().zip(&inputs).zip(&decoded) {
        let label = schema
            .actions
            .name(usize::from(set.labels[index]))
            .unwrap_or("?");
        let stem = args.out.join(format!("window_{index}"));
        let (input_png, decoded_png) = (
            stem.with_extension("input.png"),
            stem.with_extension("decoded.png"),
        );
        let draw = |graph: &SceneGraph, path: &PathBuf, what: &str| {
            let title = format!(
                "{} - {label} - window {index} of {:?}: {what}",
                graph.sequence, args.data.split
            );
            let picture = GraphPicture {
                title: &title,
                drawn: &drawn,
                step_headers: &[],
                step_captions: &[],
                columns: 0,
            };
            scene_graph_png(path, graph, &schema, &picture)
                .with_context(|| format!("drawing {}", path.display()))
        };
        draw(input, &input_png, "input")?;
        draw(
            output,
            &decoded_png,
            &format!("decoded by {}", model.manifest.model_id),
        )?;
        let json = stem.with_extension("decoded.json");
        std::fs::write(&json, to_node_link_string(output, None, &schema)?)
            .with_context(|| format!("writing {}", json.display()))?;
        let (truth, found, both) = shared_pairs(input, output, &drawn);
        println!(
            "window {index} ({}, {label}): {} objects in, {} decoded; drawn relation pairs: \
             {truth} in the input, {found} decoded, {both} in both -> {}, {}",
            input.sequence,
            input.objects.len(),
            output.objects.len(),
            input_png.display(),
            decoded_png.display()
        );
    }
    Ok(())
}

/// Ordered pairs (by instance and step) carrying any of the `drawn` relations: in the input,
/// in the decoded graph, and in both.
fn shared_pairs(
    input: &SceneGraph,
    output: &SceneGraph,
    drawn: &[RelationId],
) -> (usize, usize, usize) {
    let pairs = |g: &SceneGraph| -> std::collections::BTreeSet<(String, u32, String, u32)> {
        g.relations
            .iter()
            .filter(|r| drawn.iter().any(|&d| r.types.contains(d)))
            .map(|r| {
                let (s, t) = (&g.objects[r.source], &g.objects[r.target]);
                (s.instance.clone(), s.step, t.instance.clone(), t.step)
            })
            .collect()
    };
    let (a, b) = (pairs(input), pairs(output));
    (a.len(), b.len(), a.intersection(&b).count())
}

//! NetworkX reads our node-link JSON: real MANIAC keyframes and windows, read back by
//! `networkx.node_link_graph` in the test virtualenv.

use std::process::Command;

use manigraph_core::nodelink::to_node_link_string;
use manigraph_core::settings::maniac_dir;
use manigraph_core::window::{WindowMode, materialise, plan_windows};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_system_tests::{python, workspace_root};

#[test]
fn networkx_reads_maniac_keyframes_and_windows() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let tmp = tempfile::tempdir().expect("tempdir");
    let sequences = ds.sequences(Split::Test);
    let mut expected = Vec::new();
    let mut entries = Vec::new();
    for size in [1, 4] {
        for (k, w) in plan_windows(&sequences, size, WindowMode::DemoBounded)
            .iter()
            .enumerate()
        {
            let graph = materialise(&sequences, w, ds.schema.temporal_relation);
            let file = format!("w{size}_{k}.json");
            let text = to_node_link_string(&graph, Some(w.label), &ds.schema).expect("serialise");
            std::fs::write(tmp.path().join(&file), text).expect("write");
            let mut classes: Vec<String> = graph
                .objects
                .iter()
                .map(|o| ds.schema.objects.names()[usize::from(o.class)].clone())
                .collect();
            classes.sort();
            classes.dedup();
            expected.push((
                file.clone(),
                graph.objects.len(),
                graph.relations.len(),
                classes,
                size > 1,
            ));
            entries.push(serde_json::json!({ "file": file }));
        }
    }
    let index = tmp.path().join("index.json");
    std::fs::write(&index, serde_json::json!({ "graphs": entries }).to_string()).expect("index");

    let out = Command::new(python())
        .arg(workspace_root().join("tests/python/read_node_link.py"))
        .arg(&index)
        .output()
        .expect("run python");
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("python prints JSON");
    let graphs = report["graphs"].as_array().expect("graphs");
    assert_eq!(graphs.len(), expected.len());
    for (got, (file, nodes, edges, classes, windowed)) in graphs.iter().zip(&expected) {
        assert_eq!(got["file"], *file);
        assert_eq!(got["nodes"], *nodes, "{file}");
        assert_eq!(got["edges"], *edges, "{file}");
        assert_eq!(got["classes"], serde_json::json!(classes), "{file}");
        let relations = got["relations"].as_array().expect("relations");
        assert_eq!(
            relations.iter().any(|r| r == "temporal"),
            *windowed,
            "{file}"
        );
        assert!(got["label"].is_string());
    }
}

//! The `manigraph` binary as a user runs it.

use std::path::Path;
use std::process::{Command, Output};

use manigraph_core::settings::{bimacs_zed_dir, maniac_dir};

fn manigraph(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_manigraph"))
        .args(args)
        .env("RUST_LOG", "warn")
        .output()
        .expect("run manigraph")
}

fn stdout_json(out: &Output) -> serde_json::Value {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

/// Fails the test with the command's stderr unless it succeeded.
fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The command's stderr; fails the test if the command succeeded.
fn failure_stderr(out: &Output) -> String {
    assert!(!out.status.success(), "the command should have failed");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

/// A JSON file the command wrote.
fn json_file(file: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(file).unwrap_or_else(|e| panic!("{}: {e}", file.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", file.display()))
}

fn path(p: &Path) -> &str {
    p.to_str().expect("utf-8 path")
}

#[test]
fn help_is_available_on_every_command() {
    for args in [
        vec!["--help"],
        vec!["dataset", "--help"],
        vec!["dataset", "stats", "--help"],
        vec!["dataset", "export", "--help"],
        vec!["plot-graph", "--help"],
        vec!["reconstruct", "--help"],
        vec!["compare", "--help"],
        vec!["pool", "--help"],
        vec!["average", "--help"],
        vec!["baseline", "--help"],
        vec!["plot-intervals", "--help"],
    ] {
        let out = manigraph(&args);
        assert!(out.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stdout).contains("Usage"),
            "{args:?}"
        );
    }
}

#[test]
fn maniac_stats_json_has_the_readme_totals_and_windows() {
    let root = maniac_dir();
    let out = manigraph(&[
        "dataset",
        "stats",
        "--dataset",
        "maniac",
        "--root",
        path(&root),
        "--window",
        "4",
        "--json",
    ]);
    let v = stdout_json(&out);
    assert_eq!(v["graphs"]["total"], 2265);
    assert_eq!(v["graphs"]["training"], 1481);
    assert_eq!(v["graphs"]["validation"], 429);
    assert_eq!(v["graphs"]["test"], 355);
    assert_eq!(v["per_action"]["put on top"]["test"], 18);
    assert_eq!(v["windows"]["size"], 4);
    assert_eq!(v["windows"]["mode"], "demo-bounded");
    assert_eq!(v["windows"]["counts"]["test"], 307);
}

#[test]
fn maniac_stats_table_lists_splits_and_actions() {
    let out = manigraph(&[
        "dataset",
        "stats",
        "--dataset",
        "maniac",
        "--root",
        path(&maniac_dir()),
    ]);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for word in [
        "training",
        "validation",
        "test",
        "chopping",
        "take down",
        "2265",
    ] {
        assert!(text.contains(word), "missing {word:?} in\n{text}");
    }
}

#[test]
fn bimacs_stats_lists_frames_per_subject_take_and_hand() {
    let out = manigraph(&[
        "dataset",
        "stats",
        "--dataset",
        "bimacs",
        "--root",
        path(&bimacs_zed_dir()),
        "--json",
    ]);
    let v = stdout_json(&out);
    assert_eq!(v["graphs"]["total"], 11_821);
    assert_eq!(v["frames_per_take"]["subject_2"]["take_0"], 588);
    assert_eq!(v["labelled"]["right_hand"], 11_801);
    assert_eq!(v["labelled"]["left_hand"], 11_801);
    let stir = &v["per_action"]["stir"];
    assert_eq!(
        stir["total"],
        stir["subject_2/right_hand"].as_u64().unwrap_or(0)
            + stir["subject_3/right_hand"].as_u64().unwrap_or(0)
    );
}

/// `dataset export` of MANIAC's test split in windows of `window` graphs into `out_dir`.
fn export_maniac_test(out_dir: &Path, window: usize) -> Output {
    manigraph(&[
        "dataset",
        "export",
        "--dataset",
        "maniac",
        "--root",
        path(&maniac_dir()),
        "--format",
        "networkx",
        "--split",
        "test",
        "--window",
        &window.to_string(),
        "--out",
        path(out_dir),
    ])
}

#[test]
fn export_writes_node_link_files_and_an_index() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out_dir = tmp.path().join("export");
    assert_success(&export_maniac_test(&out_dir, 2));
    let index = json_file(&out_dir.join("index.json"));
    let graphs = index["graphs"].as_array().expect("list");
    assert_eq!(graphs.len(), 339);
    let first = json_file(&out_dir.join(graphs[0]["file"].as_str().expect("file")));
    assert_eq!(first["directed"], true);
    assert_eq!(first["graph"]["frames"].as_array().map(Vec::len), Some(2));
}

#[test]
fn plot_graph_draws_an_exported_window_and_names_bad_inputs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let out_dir = tmp.path().join("export");
    assert_success(&export_maniac_test(&out_dir, 4));
    let index = json_file(&out_dir.join("index.json"));
    let window = out_dir.join(index["graphs"][0]["file"].as_str().expect("file"));
    assert_success(&manigraph(&["plot-graph", path(&window)]));
    // A PNG beside the input, as large as the layout of that graph says.
    let png = std::fs::read(window.with_extension("png")).expect("png written");
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(png[16..20].try_into().expect("4 bytes"));
    let height = u32::from_be_bytes(png[20..24].try_into().expect("4 bytes"));
    let schema = manigraph_core::Schema::maniac().expect("schema");
    let text = std::fs::read_to_string(&window).expect("read");
    let graph = manigraph_core::nodelink::from_node_link_str(&text, &schema)
        .expect("parse")
        .graph;
    let touching = schema.relation_id("touching").expect("touching");
    let layout = manigraph_model::plot::scene_graph_layout(&graph, &schema, &[touching], 0);
    assert_eq!((width, height), (layout.width, layout.height));
    assert_eq!(graph.frames.len(), 4);

    let out = tmp.path().join("all.png");
    assert_success(&manigraph(&[
        "plot-graph",
        path(&window),
        "--relations",
        "all",
        "--out",
        path(&out),
    ]));
    assert!(out.is_file());
    let err = failure_stderr(&manigraph(&[
        "plot-graph",
        path(&window),
        "--relations",
        "above",
    ]));
    assert!(err.contains("--relations above"), "{err}");
    let corrupt = tmp.path().join("corrupt.json");
    std::fs::write(&corrupt, "{\"directed\": true, \"nodes\": [").expect("write");
    let err = failure_stderr(&manigraph(&["plot-graph", path(&corrupt)]));
    assert!(
        err.contains(&format!("reading {}", corrupt.display())),
        "{err}"
    );
}

#[test]
fn bad_input_gives_a_clear_error_and_exit_code() {
    let out = manigraph(&[
        "dataset",
        "stats",
        "--dataset",
        "maniac",
        "--root",
        "/nonexistent/maniac",
    ]);
    let err = failure_stderr(&out);
    assert!(
        err.contains("error: loading MANIAC: /nonexistent/maniac"),
        "{err}"
    );

    let out = manigraph(&[
        "dataset",
        "stats",
        "--dataset",
        "maniac",
        "--root",
        path(&maniac_dir()),
        "--window",
        "0",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--window must be at least 1"));
}

/// `manigraph evaluate` of `models` (one, or several as an ensemble) on MANIAC's test split.
fn evaluate_on_maniac_test(models: &[&Path], json: &Path) -> Output {
    evaluate_on_maniac_test_with(models, json, &[])
}

/// [`evaluate_on_maniac_test`] with `extra` arguments.
fn evaluate_on_maniac_test_with(models: &[&Path], json: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["evaluate"];
    for m in models {
        args.extend(["--model", path(m)]);
    }
    args.extend(extra);
    let root = maniac_dir();
    args.extend([
        "--dataset",
        "maniac",
        "--root",
        path(&root),
        "--split",
        "test",
    ]);
    args.extend(["--json", path(json)]);
    manigraph(&args)
}

#[test]
fn train_then_evaluate_writes_model_logs_metrics_and_plots() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = tmp.path().join("tiny.yaml");
    std::fs::write(
        &config,
        format!(
            "dataset: maniac\nroot: {}\nwindow: 2\nobjective: end-to-end\nepochs: 2\nbatch_size: 64\nmodel:\n  reconstruction: thesis-adjacency\n  latent: 16\n",
            path(&maniac_dir())
        ),
    )
    .expect("config");
    let model = tmp.path().join("model");
    let out = manigraph(&["train", "--config", path(&config), "--out", path(&model)]);
    assert_success(&out);
    for file in [
        "manifest.json",
        "weights.safetensors",
        "training_log.csv",
        "training_log.json",
        "training_curve.png",
        "validation.json",
    ] {
        assert!(model.join(file).exists(), "missing {file}");
    }
    let manifest = json_file(&model.join("manifest.json"));
    assert_eq!(manifest["window"], 2);
    assert_eq!(manifest["labels"].as_array().map(Vec::len), Some(8));
    assert_eq!(manifest["weights_sha256"].as_str().map(str::len), Some(64));

    let report = tmp.path().join("test.json");
    let out = evaluate_on_maniac_test(&[&model], &report);
    assert_success(&out);
    let v: serde_json::Value = json_file(&report);
    assert_eq!(v["n_samples"], 339);
    for key in ["accuracy", "top3_accuracy"] {
        assert!(
            v[key].as_f64().is_some_and(|x| (0.0..=1.0).contains(&x)),
            "{key}"
        );
    }
    for avg in ["macro", "weighted", "micro"] {
        for m in ["precision", "recall", "f1"] {
            assert!(v[avg][m].as_f64().is_some(), "{avg}.{m}");
        }
    }
    assert_eq!(v["confusion"].as_array().map(Vec::len), Some(8));
    let total: u64 = v["confusion"]
        .as_array()
        .expect("rows")
        .iter()
        .flat_map(|r| r.as_array().expect("row"))
        .map(|c| c.as_u64().unwrap_or(0))
        .sum();
    assert_eq!(total, 339);
    assert!(v["reconstruction"]["auc"].as_f64().is_some());
    assert!(v["reconstruction"]["nodes_within"]["0"].as_f64().is_some());
    assert_eq!(v["reconstruction"]["members"], 1);
    assert!(tmp.path().join("test.confusion.png").exists());
    // The metrics may not land on the model's own checkpoint record.
    let record = model.join("validation.json");
    let before = std::fs::read(&record).expect("validation.json");
    let out = evaluate_on_maniac_test(&[&model], &record);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("would overwrite the model's own validation.json"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&record).expect("validation.json"), before);
    // The model twice as an ensemble: its reconstruction is the members' mean, here the
    // model's own, and says of how many.
    let twice = tmp.path().join("twice.json");
    let out = evaluate_on_maniac_test(&[&model, &model], &twice);
    assert_success(&out);
    let w: serde_json::Value = json_file(&twice);
    assert_eq!(w["reconstruction"]["members"], 2);
    let (one, two) = (&v["reconstruction"]["auc"], &w["reconstruction"]["auc"]);
    let gap = (one.as_f64().unwrap_or(-1.0) - two.as_f64().unwrap_or(1.0)).abs();
    assert!(gap < 1e-9, "{one} against {two}");
    assert!(String::from_utf8_lossy(&out.stdout).contains("mean of 2 members"));
}

#[test]
fn an_ensemble_of_two_windows_reads_the_last_graphs_of_each_window() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let (w4, w2) = (
        repo_file("models/maniac-ours-action-w4"),
        repo_file("models/maniac-ours-action-w2"),
    );
    let (w4, w2) = (Path::new(&w4), Path::new(&w2));
    let evaluate = |models: &[&Path], json: &Path| {
        evaluate_on_maniac_test_with(models, json, &["--with-predictions"])
    };
    let reports = ["w4.json", "w2.json", "both.json"].map(|f| tmp.path().join(f));
    assert_success(&evaluate(&[w4], &reports[0]));
    assert_success(&evaluate(&[w2], &reports[1]));
    assert_success(&evaluate(&[w4, w2], &reports[2]));
    let [alone_w4, alone_w2, both] = reports.map(|r| json_file(&r));
    assert_eq!(both["n_samples"], alone_w4["n_samples"]);
    assert!(
        both["data"]
            .as_str()
            .is_some_and(|d| d.contains("1 of them reading the last 2 graphs of each window")),
        "{}",
        both["data"]
    );
    // A W = 2 window is the last two graphs of the W = 4 window ending at the same graph, so
    // each demonstration's W = 4 windows pair with the tail of its W = 2 windows.
    let by_demonstration = |report: &serde_json::Value| {
        let mut map: std::collections::BTreeMap<String, Vec<Vec<f64>>> = Default::default();
        for p in report["predictions"].as_array().expect("predictions") {
            let probabilities = p["probabilities"].as_array().expect("probabilities");
            map.entry(p["demonstration"].as_str().expect("name").to_string())
                .or_default()
                .push(probabilities.iter().filter_map(|x| x.as_f64()).collect());
        }
        map
    };
    let (w4_windows, w2_windows, mean) = (
        by_demonstration(&alone_w4),
        by_demonstration(&alone_w2),
        by_demonstration(&both),
    );
    assert_eq!(mean.len(), w4_windows.len());
    for (demonstration, windows) in &mean {
        let long = &w4_windows[demonstration];
        let short = &w2_windows[demonstration];
        let tail = &short[short.len() - long.len()..];
        for ((m, a), b) in windows.iter().zip(long).zip(tail) {
            for ((m, a), b) in m.iter().zip(a).zip(b) {
                assert!(
                    (m - (a + b) / 2.0).abs() < 1e-5,
                    "{demonstration}: {m} {a} {b}"
                );
            }
        }
    }
    // The windows are the first model's: a longer-window member after it has no graphs to read.
    let out = evaluate(&[w2, w4], &tmp.path().join("wrong_order.json"));
    let stderr = failure_stderr(&out);
    assert!(
        stderr.contains("give the model with the longest window first"),
        "{stderr}"
    );
    // Thesis-mode windows are labelled by their first graph: their tails are other windows.
    let out = evaluate_on_maniac_test_with(
        &[w4, w2],
        &tmp.path().join("thesis.json"),
        &["--window-mode", "thesis"],
    );
    let stderr = failure_stderr(&out);
    assert!(stderr.contains("demo-bounded windows only"), "{stderr}");
}

/// A MANIAC training config `name` in `dir`: the dataset lines, then `rest`.
fn maniac_config(dir: &Path, name: &str, rest: &str) -> std::path::PathBuf {
    let config = dir.join(name);
    let text = format!("dataset: maniac\nroot: {}\n{rest}", path(&maniac_dir()));
    std::fs::write(&config, text).expect("config");
    config
}

#[test]
fn a_refit_trains_the_fixed_epochs_and_marks_validation_as_not_held_out() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = maniac_config(
        tmp.path(),
        "refit.yaml",
        "window: 2\nepochs: 4\nbatch_size: 64\n",
    );
    let model = tmp.path().join("refit");
    let out = manigraph(&[
        "train",
        "--config",
        path(&config),
        "--out",
        path(&model),
        "--train-on-validation",
        "--fixed-epochs",
        "2",
    ]);
    assert_success(&out);
    let report = json_file(&model.join("validation.json"));
    assert_eq!(report["best_epoch"], 2, "the last epoch is kept");
    assert_eq!(report["epochs_run"], 2);
    assert_eq!(report["validation"]["held_out"], false);
    // Without the fixed count the refit has nothing to choose a checkpoint with.
    let out = manigraph(&[
        "train",
        "--config",
        path(&config),
        "--out",
        path(&tmp.path().join("refused")),
        "--train-on-validation",
    ]);
    let err = failure_stderr(&out);
    assert!(err.contains("fixed_epochs"), "{err}");
}

#[test]
fn detection_noise_training_is_reproducible_and_changes_what_is_learned() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = maniac_config(
        tmp.path(),
        "noise.yaml",
        "window: 2\nepochs: 2\nbatch_size: 64\n",
    );
    let train = |name: &str, noise: bool| -> Vec<serde_json::Value> {
        let dir = tmp.path().join(name);
        let mut args = vec!["train", "--config", path(&config), "--out", path(&dir)];
        if noise {
            args.extend([
                "--set",
                "detection_noise.drop_object=0.2",
                "--set",
                "detection_noise.flip_contact=0.1",
            ]);
        }
        let out = manigraph(&args);
        assert_success(&out);
        let log = json_file(&dir.join("training_log.json"));
        // Seconds differ between runs; the losses and scores must not.
        log.as_array()
            .expect("epochs")
            .iter()
            .map(|e| {
                let mut e = e.clone();
                e.as_object_mut().expect("epoch").remove("seconds");
                e
            })
            .collect()
    };
    let (a, b, clean) = (train("a", true), train("b", true), train("clean", false));
    assert_eq!(a, b, "the same seed draws the same noise");
    assert_eq!(a.len(), 2);
    assert!(
        a.iter()
            .all(|e| e["train_loss"].as_f64().is_some_and(f64::is_finite))
    );
    assert_ne!(
        a[0]["train_loss"], clean[0]["train_loss"],
        "the noise reaches the batches"
    );
}

#[test]
fn a_config_with_an_unknown_key_is_refused_naming_the_file() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = tmp.path().join("typo.yaml");
    std::fs::write(&config, "windw: 2\n").expect("config");
    let out = manigraph(&[
        "train",
        "--config",
        path(&config),
        "--out",
        path(&tmp.path().join("m")),
    ]);
    let err = failure_stderr(&out);
    assert!(err.contains("typo.yaml") && err.contains("windw"), "{err}");
}

/// The repository root (the committed models and launch configs live there).
fn repo_file(relative: &str) -> String {
    format!("{}/../../{relative}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn evaluate_demos_scores_every_action_with_the_committed_model() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("demos.json");
    let png = dir.path().join("demos.png");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &repo_file("models/maniac-ours-action-w2"),
        "--builder-config",
        &repo_file("launch_scripts/config/builder_synthetic.yaml"),
        "--detections-config",
        &repo_file("launch_scripts/config/ground_truth_detections.yaml"),
        "--count",
        "2",
        "--json",
        path(&json),
        "--confusion-png",
        path(&png),
        "--plot-dir",
        path(&dir.path().join("keyframes")),
    ]);
    assert_success(&out);
    let report: serde_json::Value = json_file(&json);
    let demos = report["demonstrations"].as_array().expect("demonstrations");
    assert_eq!(
        demos.len(),
        16,
        "2 held-out demonstrations of each of 8 actions"
    );
    // One keyframe picture per demonstration.
    for demo in demos {
        let id = demo["recording_id"].as_str().expect("recording id");
        let picture = dir.path().join("keyframes").join(format!("{id}.png"));
        let bytes =
            std::fs::read(&picture).unwrap_or_else(|e| panic!("{}: {e}", picture.display()));
        assert_eq!(&bytes[..4], b"\x89PNG");
    }
    for demo in demos {
        assert!(
            !demo["predictions"]
                .as_array()
                .expect("predictions")
                .is_empty(),
            "every demonstration has enough keyframes for a window: {demo}"
        );
        assert!(
            demo["seed"].as_u64().expect("seed") >= 1_000_000,
            "held-out seeds"
        );
    }
    // docs/results.md: 0.786 per window on 10 demonstrations per action.
    let accuracy = report["accuracy"].as_f64().expect("accuracy");
    assert!(accuracy >= 0.75, "{accuracy}");
    assert_eq!(report["per_action"].as_array().map(Vec::len), Some(8));
    assert!(std::fs::metadata(&png).expect("png").len() > 1000);
}

#[test]
fn evaluate_demos_replays_saved_graphs_with_the_same_predictions() {
    let dir = tempfile::tempdir().expect("tempdir");
    let graphs = dir.path().join("graphs.json");
    let built = dir.path().join("built.json");
    let replayed = dir.path().join("replayed.json");
    let model = repo_file("models/maniac-ours-action-w2");
    let common = [
        "--builder-config",
        &repo_file("launch_scripts/config/builder_synthetic.yaml"),
        "--detections-config",
        &repo_file("launch_scripts/config/ground_truth_detections.yaml"),
    ];
    let mut args = vec!["evaluate-demos", "--model", &model, "--count", "1"];
    args.extend(common);
    args.extend(["--save-graphs", path(&graphs), "--json", path(&built)]);
    let out = manigraph(&args);
    assert_success(&out);
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--graphs",
        path(&graphs),
        "--json",
        path(&replayed),
    ]);
    assert_success(&out);
    let (built, replayed) = (json_file(&built), json_file(&replayed));
    assert_eq!(built["demonstrations"], replayed["demonstrations"]);
    assert_eq!(built["accuracy"], replayed["accuracy"]);
    assert_eq!(built["seeds"], replayed["seeds"]);
    assert_eq!(
        replayed["demonstrations"].as_array().map(Vec::len),
        Some(8),
        "one demonstration of each action"
    );
    // Another model (another window) on the same graphs.
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &repo_file("models/maniac-ours-action-w4"),
        "--graphs",
        path(&graphs),
    ]);
    assert_success(&out);
    // A seed ensemble: the mean of two models' probabilities per window; mixed windows
    // cannot be averaged window by window.
    let ensemble = dir.path().join("ensemble.json");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &repo_file("models/maniac-ours-action-w4"),
        "--model",
        &repo_file("models/maniac-ours-action-steps-w4"),
        "--graphs",
        path(&graphs),
        "--json",
        path(&ensemble),
    ]);
    assert_success(&out);
    assert_eq!(
        json_file(&ensemble)["model"].as_array().map(Vec::len),
        Some(2)
    );
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--model",
        &repo_file("models/maniac-ours-action-w4"),
        "--graphs",
        path(&graphs),
    ]);
    let stderr = failure_stderr(&out);
    assert!(
        stderr.contains("differs from the first in window"),
        "{stderr}"
    );
    // The networks belong to building graphs, not to replaying them.
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--graphs",
        path(&graphs),
        "--hand-config",
        &repo_file("launch_scripts/config/hand_box_synthetic.yaml"),
    ]);
    assert!(!out.status.success());
    // A file that is not one names itself.
    let bad = dir.path().join("not_graphs.json");
    std::fs::write(&bad, "{\"demonstrations\": 3}").expect("write");
    let out = manigraph(&["evaluate-demos", "--model", &model, "--graphs", path(&bad)]);
    let stderr = failure_stderr(&out);
    assert!(stderr.contains("not_graphs.json"), "{stderr}");
}

#[test]
fn evaluate_demos_rebuilds_saved_detections_with_any_builder_config() {
    let dir = tempfile::tempdir().expect("tempdir");
    let detections = dir.path().join("detections.cbor");
    let live = dir.path().join("live.json");
    let rebuilt = dir.path().join("rebuilt.json");
    let model = repo_file("models/maniac-ours-action-w2");
    let builder = repo_file("launch_scripts/config/builder_synthetic.yaml");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--count",
        "1",
        "--builder-config",
        &builder,
        "--detections-config",
        &repo_file("launch_scripts/config/ground_truth_detections.yaml"),
        "--save-detections",
        path(&detections),
        "--json",
        path(&live),
    ]);
    assert_success(&out);
    // The same builder on the saved detections: the live run's graphs and predictions.
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--detections",
        path(&detections),
        "--builder-config",
        &builder,
        "--json",
        path(&rebuilt),
    ]);
    assert_success(&out);
    let live_report = json_file(&live);
    let rebuilt_report = json_file(&rebuilt);
    assert_eq!(
        live_report["demonstrations"],
        rebuilt_report["demonstrations"]
    );
    assert_eq!(live_report["seeds"], rebuilt_report["seeds"]);
    // Another builder on the same detections: objects confirmed over 3 frames first, so
    // every demonstration's first graph (its first frame) has no node yet.
    let tracked_config = dir.path().join("tracked.yaml");
    let text: String = std::fs::read_to_string(&builder)
        .expect("builder config")
        .lines()
        .filter(|line| !line.starts_with("  object_tracks:"))
        .map(|line| format!("{line}\n"))
        .collect();
    std::fs::write(
        &tracked_config,
        text.replace(
            "builder:\n",
            "builder:\n  object_tracks: {max_missed_frames: 5, min_consecutive_frames: 3}\n",
        ),
    )
    .expect("write");
    let tracked = dir.path().join("tracked.json");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--detections",
        path(&detections),
        "--builder-config",
        path(&tracked_config),
        "--json",
        path(&tracked),
    ]);
    assert_success(&out);
    let first_graphs = |report: &serde_json::Value| -> Vec<String> {
        report["demonstrations"]
            .as_array()
            .expect("demonstrations")
            .iter()
            .map(|d| {
                d["keyframe_graphs"][0]
                    .as_str()
                    .unwrap_or_default()
                    .to_owned()
            })
            .collect()
    };
    assert!(
        first_graphs(&json_file(&tracked))
            .iter()
            .all(|g| g == " | ")
    );
    assert!(first_graphs(&live_report).iter().all(|g| g != " | "));
    // Detections are replayed, not detected: the networks do not go with them.
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--detections",
        path(&detections),
        "--dope-config",
        &repo_file("launch_scripts/config/dope_pose_synthetic.yaml"),
    ]);
    assert!(!out.status.success());
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--detections",
        path(&live),
        "--builder-config",
        &builder,
    ]);
    let stderr = failure_stderr(&out);
    assert!(stderr.contains("not a --save-detections file"), "{stderr}");
}

#[test]
fn evaluate_demos_refuses_an_unknown_builder_key_naming_the_file() {
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("builder.yaml");
    std::fs::write(&config, "builder:\n  touching_margin: 0.02\n").expect("write");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &repo_file("models/maniac-ours-action-w2"),
        "--builder-config",
        path(&config),
        "--count",
        "1",
    ]);
    let stderr = failure_stderr(&out);
    assert!(
        stderr.contains("builder.yaml") && stderr.contains("touching_margin"),
        "{stderr}"
    );
}

/// `manigraph` run from the repository root, where the node configs' model paths start.
fn manigraph_in_repo(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_manigraph"))
        .args(args)
        .current_dir(repo_file(""))
        .env("RUST_LOG", "warn")
        .output()
        .expect("run manigraph")
}

#[test]
fn demo_scores_gives_each_network_its_score_with_and_without_the_other_objects() {
    let dir = tempfile::tempdir().expect("tempdir");
    let json = dir.path().join("scores.json");
    let config = repo_file("launch_scripts/config/dope_pose_synthetic.yaml");
    let out = manigraph_in_repo(&[
        "vision",
        "demo-scores",
        "--dope-config",
        &config,
        "--actions",
        "pushing",
        "--frames",
        "0,0.5",
        "--width",
        "320",
        "--height",
        "240",
        "--json",
        path(&json),
    ]);
    assert_success(&out);
    let report = json_file(&json);
    let rows = report["objects"].as_array().expect("objects");
    // The pushing scene holds the small box and a cup, both with a network in the config.
    for object in ["small_box_0", "cup_0"] {
        let of: Vec<_> = rows.iter().filter(|r| r["object"] == object).collect();
        assert_eq!(of.len(), 2, "{object}: one row per frame: {rows:?}");
        for r in of {
            let (pixels, alone) = (
                r["visible_pixels"].as_u64().expect("pixels"),
                r["visible_pixels_alone"].as_u64().expect("pixels"),
            );
            assert!(pixels <= alone, "the others can only hide it: {r}");
            let score = r["score_alone"].as_f64().expect("score");
            assert!((0.0..1.5).contains(&score), "{r}");
        }
    }
    // In the first frame (no hand yet) the networks find both objects on their own.
    let first_alone: Vec<f64> = rows
        .iter()
        .filter(|r| r["frame"] == 0)
        .map(|r| r["score_alone"].as_f64().expect("score"))
        .collect();
    assert!(first_alone.iter().all(|s| *s >= 0.5), "{first_alone:?}");
    assert!(report["found_per_class"]["small_box"]["in_view"].as_u64() >= Some(1));
    // A frame share outside [0, 1] is refused, naming the option.
    let out = manigraph_in_repo(&[
        "vision",
        "demo-scores",
        "--dope-config",
        &config,
        "--frames",
        "1.5",
    ]);
    let stderr = failure_stderr(&out);
    assert!(stderr.contains("--frames"), "{stderr}");
}

#[test]
fn synth_draws_the_preview_frames_asked_for_and_refuses_one_past_the_end() {
    let dir = tempfile::tempdir().expect("tempdir");
    let synth = |frames: &str| {
        manigraph(&[
            "synth",
            "--actions",
            "pushing",
            "--no-bag",
            "--width",
            "160",
            "--height",
            "120",
            "--preview-frames",
            frames,
            "--out",
            path(dir.path()),
        ])
    };
    assert_success(&synth("0,10"));
    for file in [
        "synth_pushing_0.preview.png",
        "synth_pushing_0.preview_10.png",
    ] {
        let png = std::fs::read(dir.path().join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(png.starts_with(b"\x89PNG"), "{file}");
    }
    let stderr = failure_stderr(&synth("100000"));
    assert!(stderr.contains("--preview-frames"), "{stderr}");
}

#[test]
fn cross_validation_scores_every_demonstration_once_and_pools_the_folds() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = maniac_config(
        tmp.path(),
        "cv.yaml",
        "window: 2\nepochs: 2\nbatch_size: 64\n",
    );
    let candidates = tmp.path().join("candidates.txt");
    std::fs::write(
        &candidates,
        format!(
            "# a comment\nplain {c}\nhidden {c} model.class_dropout=0.5 model.class_dropout_per_object=true\n",
            c = path(&config)
        ),
    )
    .expect("candidates");
    let out_dir = tmp.path().join("cv");
    let out = Command::new("bash")
        .arg(repo_file("scripts/cross_validate.sh"))
        .args([path(&candidates), path(&out_dir), "2"])
        .env("MANIGRAPH_BIN", env!("CARGO_BIN_EXE_manigraph"))
        .env("FOLDS", "2")
        .env("WINDOW", "2")
        .output()
        .expect("run the cross-validation");
    assert_success(&out);
    let table = String::from_utf8_lossy(&out.stdout);
    // Every training and validation window is held out once: 1,806 at W = 2.
    for name in ["plain", "hidden"] {
        let row = table
            .lines()
            .find(|l| l.starts_with(&format!("| {name} |")))
            .unwrap_or_else(|| panic!("no row for {name} in\n{table}"));
        assert!(row.contains("| 1 | 2 | 1806 |"), "{row}");
    }
    let fold = json_file(&out_dir.join("plain/seed0/fold1/held_out.json"));
    let scored: u64 = fold["confusion"]
        .as_array()
        .expect("confusion")
        .iter()
        .flat_map(|r| r.as_array().expect("row").iter())
        .filter_map(serde_json::Value::as_u64)
        .sum();
    assert_eq!(Some(scored), fold["n_samples"].as_u64());
    assert!(scored > 0 && scored < 1806, "{scored} windows in one fold");
    // The two candidates' models of each fold as one ensemble, scored on that fold: every
    // window again once, and no best epoch to report.
    let out = Command::new("bash")
        .arg(repo_file("scripts/cross_validate_ensemble.sh"))
        .args([path(&out_dir), "both", "plain", "hidden"])
        .env("MANIGRAPH_BIN", env!("CARGO_BIN_EXE_manigraph"))
        .output()
        .expect("run the ensemble cross-validation");
    assert_success(&out);
    let table = String::from_utf8_lossy(&out.stdout);
    let row = table
        .lines()
        .find(|l| l.starts_with("| both |"))
        .unwrap_or_else(|| panic!("no row for the ensemble in\n{table}"));
    assert!(
        row.contains("| 1 | 2 | 1806 |") && row.ends_with("| - |"),
        "{row}"
    );
    let ensemble = json_file(&out_dir.join("both/seed0/fold1/held_out.json"));
    assert_eq!(ensemble["n_samples"], fold["n_samples"]);
    assert!(
        ensemble["data"]
            .as_str()
            .is_some_and(|m| m.contains("ensemble of 2 models")),
        "{ensemble}"
    );
    // Models that held out different folds cannot score a validation split together.
    let two_folds = |split: &str, json: &Path| {
        Command::new(env!("CARGO_BIN_EXE_manigraph"))
            .args(["evaluate", "--model"])
            .arg(out_dir.join("plain/seed0/fold0"))
            .arg("--model")
            .arg(out_dir.join("plain/seed0/fold1"))
            .args(["--dataset", "maniac", "--root"])
            .arg(maniac_dir())
            .args(["--split", split, "--json"])
            .arg(json)
            .output()
            .expect("evaluate")
    };
    let mixed = two_folds("validation", &tmp.path().join("mixed.json"));
    let stderr = failure_stderr(&mixed);
    assert!(
        stderr.contains("different cross-validation folds"),
        "{stderr}"
    );
    // On the test split they can: it is the same for every fold, and its report names none.
    let test_json = tmp.path().join("folds_on_test.json");
    let on_test = two_folds("test", &test_json);
    assert_success(&on_test);
    let data = json_file(&test_json)["data"]
        .as_str()
        .unwrap_or("")
        .to_string();
    assert!(
        data.starts_with("MANIAC fixed split") && !data.contains("held out"),
        "{data}"
    );
    // The pooled scores against a hand-computed case: truth 0 0 1 1, predicted 0 1 1 1.
    // Class 0: P 1, R 0.5, F1 2/3; class 1: P 2/3, R 1, F1 0.8; weighted = macro = 11/15.
    let check = Command::new("python3")
        .args([
            "-c",
            "import summarize_cross_validation as s\n\
             r = s.scores([[1, 1], [0, 2]])\n\
             assert r['accuracy'] == 0.75 and r['windows'] == 4, r\n\
             assert abs(r['weighted_f1'] - 11 / 15) < 1e-12, r\n\
             assert abs(r['macro_f1'] - 11 / 15) < 1e-12 and r['recall'] == [0.5, 1.0], r\n\
             r = s.scores([[3, 0, 0], [0, 0, 0], [1, 0, 0]])\n\
             assert abs(r['macro_f1'] - (6 / 7) / 2) < 1e-12, r  # an absent class is left out\n\
             c = [[5, 2, 0], [3, 4, 1], [0, 3, 9]]\n\
             assert s.largest_confusions(c, 3) == [(1, 0), (2, 1), (0, 1)]  # ties in label order\n\
             assert s.added(None, c) == c and s.added(c, c)[2] == [0, 6, 18]\n\
             import pathlib, tempfile\n\
             bad = pathlib.Path(tempfile.mkdtemp()) / 'held_out.json'\n\
             bad.write_text('{truncated')\n\
             try:\n    s.read_json(bad)\n    raise AssertionError('read a corrupt report')\n\
             except SystemExit as e:\n    assert str(bad) in str(e), e  # the file is named\n\
             for argv in (['s'], ['s', '--help'], ['s', str(bad)]):\n\
             \x20   try:\n        s.run_dir(argv, 'CV_DIR')\n        raise AssertionError(argv)\n\
             \x20   except SystemExit as e:\n        assert 'CV_DIR' in str(e), e  # usage, not a traceback\n",
        ])
        .env("PYTHONPATH", repo_file("scripts"))
        .output()
        .expect("python3");
    assert_success(&check);
}

#[test]
fn reconstruct_draws_windows_beside_their_decoded_graphs() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = maniac_dir();
    let e2e = repo_file("models/maniac-ours-e2e-node-codes-w4");
    let run = |model: &str, window: &str| {
        manigraph(&[
            "reconstruct",
            "--model",
            model,
            "--dataset",
            "maniac",
            "--root",
            path(&root),
            "--index",
            "0",
            "--index",
            window,
            "--out",
            path(tmp.path()),
        ])
    };
    let out = run(&e2e, "40");
    assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(stdout.lines().count(), 2, "{stdout}");
    let schema = manigraph_core::Schema::maniac().expect("schema");
    for index in [0, 40] {
        for picture in ["input", "decoded"] {
            let png = std::fs::read(tmp.path().join(format!("window_{index}.{picture}.png")))
                .expect("png written");
            assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
        }
        // The decoded graph is a valid node-link graph of the window's four steps; its
        // objects are the input's (the node histogram is in the code), and with the node
        // codes some of its contacts are the input's.
        let text = std::fs::read_to_string(tmp.path().join(format!("window_{index}.decoded.json")))
            .expect("json written");
        let decoded = manigraph_core::nodelink::from_node_link_str(&text, &schema)
            .expect("parses")
            .graph;
        assert_eq!(decoded.frames.len(), 4);
        let line = stdout
            .lines()
            .find(|l| l.starts_with(&format!("window {index} ")))
            .expect("a line per window");
        let objects = decoded.objects.len();
        assert!(
            line.contains(&format!(": {objects} objects in, {objects} decoded")),
            "{line}"
        );
        // "... N in the input, M decoded, K in both -> ..."
        let shared: usize = line
            .split_once(" in both")
            .and_then(|(before, _)| before.rsplit(' ').next())
            .and_then(|k| k.parse().ok())
            .expect("pairs in both");
        assert!(shared > 0, "{line}");
    }
    // A window past the end and a model without the count decoder are named.
    let err = failure_stderr(&run(&e2e, "100000"));
    assert!(err.contains("--index 100000"), "{err}");
    let err = failure_stderr(&run(&repo_file("models/maniac-ours-action-w4"), "1"));
    assert!(err.contains("count-slots"), "{err}");
}

/// `manigraph evaluate` of one model on MANIAC's test split, metrics to `json`.
fn evaluate_on_maniac_test_args<'a>(
    model: &'a str,
    root: &'a Path,
    json: &'a Path,
) -> Vec<&'a str> {
    vec![
        "evaluate",
        "--model",
        model,
        "--dataset",
        "maniac",
        "--root",
        path(root),
        "--split",
        "test",
        "--json",
        path(json),
    ]
}

#[test]
fn class_masks_on_a_model_trained_without_class_dropout_need_a_rate() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let model = repo_file("models/maniac-ours-action-steps-w4");
    let json = tmp.path().join("masked.json");
    let root = maniac_dir();
    let mut args = evaluate_on_maniac_test_args(&model, &root, &json);
    args.extend(["--class-masks", "2"]);
    let out = manigraph(&args);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("--class-mask-rate") && stderr.contains("ours_action_steps"),
        "{stderr}"
    );
    // With a rate it scores, and the report says the masks were used.
    args.extend(["--class-mask-rate", "0.2"]);
    let out = manigraph(&args);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).expect("json")).expect("parse");
    let data = report["data"].as_str().expect("data");
    assert!(data.contains("2 class-masked passes (rate 0.2"), "{data}");
}

#[test]
fn the_demonstration_bootstrap_gives_intervals_and_compares_two_reports() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = maniac_dir();
    let evaluate = |model: &str, json: &Path, extra: &[&str]| {
        let model = repo_file(model);
        let mut args = evaluate_on_maniac_test_args(&model, &root, json);
        args.extend(extra);
        assert_success(&manigraph(&args));
        json_file(json)
    };
    let steps_json = tmp.path().join("steps.json");
    let bootstrap = ["--with-predictions", "--bootstrap", "400"];
    let steps = evaluate(
        "models/maniac-ours-action-steps-w4",
        &steps_json,
        &bootstrap,
    );
    // Every test demonstration once, with its windows and hits.
    let demonstrations = steps["per_demonstration"].as_array().expect("list");
    assert_eq!(demonstrations.len(), 16);
    let total = |key: &str| -> u64 {
        demonstrations
            .iter()
            .map(|d| d[key].as_u64().unwrap_or(0))
            .sum()
    };
    let n = steps["n_samples"].as_u64().expect("n_samples");
    assert_eq!(total("windows"), n);
    let accuracy = steps["accuracy"].as_f64().expect("accuracy");
    assert_eq!(total("correct"), (accuracy * n as f64).round() as u64);
    for d in demonstrations {
        let name = d["demonstration"]
            .as_str()
            .expect("name")
            .to_lowercase()
            .replace('_', " ");
        let label = d["label"].as_str().expect("label");
        assert!(name.starts_with(label), "{name} labelled {label}");
    }
    let b = &steps["bootstrap"];
    assert_eq!(
        (b["resamples"].as_u64(), b["demonstrations"].as_u64()),
        (Some(400), Some(16))
    );
    let (low, high) = (
        b["accuracy"]["low"].as_f64().expect("low"),
        b["accuracy"]["high"].as_f64().expect("high"),
    );
    assert!(low < accuracy && accuracy < high, "{low} {accuracy} {high}");

    // A report against itself differs nowhere; against another model by its accuracy.
    let compare = |first: &Path, second: &Path, out: &Path| {
        manigraph(&[
            "compare",
            "--first",
            path(first),
            "--second",
            path(second),
            "--resamples",
            "300",
            "--json",
            path(out),
        ])
    };
    let itself = tmp.path().join("itself.json");
    assert_success(&compare(&steps_json, &steps_json, &itself));
    let paired = &json_file(&itself)["paired_bootstrap"];
    assert_eq!(paired["accuracy_difference"]["low"].as_f64(), Some(0.0));
    assert_eq!(paired["accuracy_difference"]["high"].as_f64(), Some(0.0));
    let refit_json = tmp.path().join("refit.json");
    let refit = evaluate(
        "models/maniac-ours-refit-w4",
        &refit_json,
        &["--with-predictions"],
    );
    let against = tmp.path().join("against.json");
    assert_success(&compare(&steps_json, &refit_json, &against));
    let v = json_file(&against);
    assert_eq!(v["first"]["accuracy"].as_f64(), Some(accuracy));
    assert_eq!(v["second"]["accuracy"].as_f64(), refit["accuracy"].as_f64());

    // Reports pooled in the same order (the folds of a cross-validation) compare as one.
    let pooled = manigraph(&[
        "compare",
        "--first",
        path(&steps_json),
        "--first",
        path(&refit_json),
        "--second",
        path(&steps_json),
        "--second",
        path(&refit_json),
        "--resamples",
        "50",
        "--json",
        path(&against),
    ]);
    assert_success(&pooled);
    let paired = &json_file(&against)["paired_bootstrap"];
    assert_eq!(paired["accuracy_difference"]["high"].as_f64(), Some(0.0));
    assert_eq!(paired["demonstrations"].as_u64(), Some(16));
    // The intervals drawn against a goal; a report without intervals is named.
    let png = tmp.path().join("intervals.png");
    let plot = |reports: &[&str]| {
        let mut args = vec!["plot-intervals", "--goal", "0.93", "--out", path(&png)];
        for r in reports {
            args.extend(["--report", r]);
        }
        manigraph(&args)
    };
    let named = format!("steps={}", path(&steps_json));
    assert_success(&plot(&[&named]));
    assert!(std::fs::metadata(&png).expect("png").len() > 1000);
    let err = failure_stderr(&plot(&[&named, path(&refit_json)]));
    assert!(
        err.contains("refit.json") && err.contains("--bootstrap"),
        "{err}"
    );

    // Pooled reports (a cross-validation's folds and seeds) score as one set of windows,
    // with intervals that plot-intervals draws; one report pooled alone keeps its scores.
    let pool = |reports: &[&Path], out: &Path| {
        let mut args = vec!["pool", "--bootstrap", "200", "--json", path(out)];
        for r in reports {
            args.extend(["--report", path(r)]);
        }
        manigraph(&args)
    };
    let alone_json = tmp.path().join("alone.json");
    assert_success(&pool(&[&steps_json], &alone_json));
    let alone = json_file(&alone_json);
    for key in ["accuracy", "n_samples", "confusion", "labels"] {
        assert_eq!(alone[key], steps[key], "{key}");
    }
    assert_eq!(alone["weighted"]["f1"], steps["weighted"]["f1"]);
    assert_eq!(alone["macro"]["f1"], steps["macro"]["f1"]);
    let both_json = tmp.path().join("both.json");
    assert_success(&pool(&[&steps_json, &refit_json], &both_json));
    let both = json_file(&both_json);
    assert_eq!(both["n_samples"].as_u64(), Some(2 * n));
    let mean = (accuracy + refit["accuracy"].as_f64().expect("accuracy")) / 2.0;
    let pooled_accuracy = both["accuracy"].as_f64().expect("accuracy");
    assert!(
        (pooled_accuracy - mean).abs() < 1e-12,
        "{pooled_accuracy} {mean}"
    );
    assert_eq!(both["bootstrap"]["demonstrations"].as_u64(), Some(16));
    assert_eq!(
        both["per_demonstration"].as_array().map(Vec::len),
        Some(16),
        "a demonstration in two reports is one demonstration"
    );
    let named_pool = format!("pooled={}", path(&both_json));
    assert_success(&plot(&[&named, &named_pool]));

    // A report without predictions, or on other windows, is refused, naming the file.
    let plain_json = tmp.path().join("plain.json");
    evaluate("models/maniac-ours-action-steps-w4", &plain_json, &[]);
    let err = failure_stderr(&pool(&[&steps_json, &plain_json], &both_json));
    assert!(
        err.contains("plain.json") && err.contains("--with-predictions"),
        "{err}"
    );
    let mut relabelled = json_file(&refit_json);
    relabelled["labels"][0] = serde_json::json!("slicing");
    let relabelled_json = tmp.path().join("relabelled.json");
    std::fs::write(&relabelled_json, relabelled.to_string()).expect("write");
    let err = failure_stderr(&pool(&[&steps_json, &relabelled_json], &both_json));
    assert!(
        err.contains("relabelled.json") && err.contains("labels"),
        "{err}"
    );
    let err = failure_stderr(&compare(&steps_json, &plain_json, &against));
    assert!(
        err.contains("plain.json") && err.contains("--with-predictions"),
        "{err}"
    );
    let mut fewer = json_file(&refit_json);
    fewer["predictions"].as_array_mut().expect("list").pop();
    let fewer_json = tmp.path().join("fewer.json");
    std::fs::write(&fewer_json, fewer.to_string()).expect("write");
    let err = failure_stderr(&compare(&steps_json, &fewer_json, &against));
    assert!(
        err.contains("fewer.json") && err.contains("not the same windows"),
        "{err}"
    );
}

#[test]
fn evaluate_and_pool_score_the_same_smoothed_predictions_and_refuse_bad_decays() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let root = maniac_dir();
    let model = repo_file("models/maniac-ours-action-steps-w4");
    let evaluate = |json: &Path, extra: &[&str]| {
        let mut args = evaluate_on_maniac_test_args(&model, &root, json);
        args.extend(["--with-predictions"]);
        args.extend(extra);
        manigraph(&args)
    };
    let plain_json = tmp.path().join("plain.json");
    assert_success(&evaluate(&plain_json, &[]));
    let smoothed_json = tmp.path().join("smoothed.json");
    assert_success(&evaluate(&smoothed_json, &["--smoothing-decay", "0.75"]));
    let (plain, smoothed) = (json_file(&plain_json), json_file(&smoothed_json));
    assert_eq!(plain["n_samples"], smoothed["n_samples"]);
    assert_ne!(
        plain["confusion"], smoothed["confusion"],
        "smoothing changed nothing"
    );
    assert!(
        smoothed["data"]
            .as_str()
            .is_some_and(|d| d.contains("decay 0.75")),
        "{}",
        smoothed["data"]
    );
    // `pool` smooths a plain report to the same scores and, with predictions, to a report
    // that `compare` reads.
    let pooled_json = tmp.path().join("pooled.json");
    assert_success(&manigraph(&[
        "pool",
        "--report",
        path(&plain_json),
        "--smoothing-decay",
        "0.75",
        "--with-predictions",
        "--bootstrap",
        "0",
        "--json",
        path(&pooled_json),
    ]));
    let pooled = json_file(&pooled_json);
    for key in ["accuracy", "confusion"] {
        assert_eq!(pooled[key], smoothed[key], "{key}");
    }
    assert_eq!(
        pooled["predictions"].as_array().map(Vec::len),
        smoothed["predictions"].as_array().map(Vec::len)
    );
    assert_success(&manigraph(&[
        "compare",
        "--first",
        path(&plain_json),
        "--second",
        path(&pooled_json),
        "--resamples",
        "50",
    ]));
    for bad in ["--smoothing-decay=1", "--smoothing-decay=-0.5"] {
        let err = failure_stderr(&evaluate(&smoothed_json, &[bad]));
        assert!(
            err.contains("--smoothing-decay") && err.contains("below 1"),
            "{err}"
        );
    }
}

#[test]
fn drawn_scenes_saved_as_sequences_train_with_the_maniac_windows() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let sequences = tmp.path().join("sequences.json");
    let model = repo_file("models/maniac-ours-action-w4");
    let out = manigraph(&[
        "evaluate-demos",
        "--model",
        &model,
        "--builder-config",
        &repo_file("launch_scripts/config/builder_synthetic.yaml"),
        "--detections-config",
        &repo_file("launch_scripts/config/ground_truth_detections.yaml"),
        "--count",
        "1",
        "--drawn-bystanders",
        "--drawn-stacked-pairs",
        "--drawn-pushed-objects",
        "--save-sequences",
        path(&sequences),
    ]);
    assert_success(&out);
    let file = json_file(&sequences);
    let saved = file["sequences"].as_array().expect("sequences");
    assert_eq!(saved.len(), 8, "one demonstration of each action");
    assert!(
        saved
            .iter()
            .all(|s| s["graphs"].as_array().is_some_and(|g| g.len() >= 4)),
        "every demonstration has a window of keyframes"
    );
    assert!(
        file["source"]
            .as_str()
            .is_some_and(|s| ["bystanders", "stacked pairs", "pushed object"]
                .iter()
                .all(|choice| s.contains(&format!("{choice}: drawn")))),
        "{}",
        file["source"]
    );
    // A training run reads them beside MANIAC's demonstrations.
    let config = maniac_config(
        tmp.path(),
        "synth.yaml",
        "window: 4\nepochs: 1\nbatch_size: 64\n",
    );
    let set = format!("synthetic_training_sequences={}", path(&sequences));
    let out = manigraph(&[
        "train",
        "--config",
        path(&config),
        "--out",
        path(&tmp.path().join("model")),
        "--set",
        &set,
    ]);
    assert_success(&out);
    let manifest = json_file(&tmp.path().join("model/manifest.json"));
    assert_eq!(
        manifest["training"]["synthetic_training_sequences"].as_str(),
        Some(path(&sequences))
    );
}

#[test]
fn the_token_baseline_scores_a_split_and_averages_with_a_network_on_the_same_windows() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let config = maniac_config(
        tmp.path(),
        "baseline.yaml",
        "window: 4\nwindow_mode: demo-bounded\n",
    );
    let baseline = |window: &str, json: &Path| {
        manigraph(&[
            "baseline",
            "--config",
            path(&config),
            "--window",
            window,
            "--split",
            "validation",
            "--with-predictions",
            "--json",
            path(json),
        ])
    };
    let (first, again) = (tmp.path().join("first.json"), tmp.path().join("again.json"));
    assert_success(&baseline("4", &first));
    assert_success(&baseline("4", &again));
    let report = json_file(&first);
    // Every W = 4 validation window, each named by its demonstration; far above the 1 in 8
    // of guessing, and the same fit twice (no sampling anywhere).
    assert_eq!(report["n_samples"].as_u64(), Some(357));
    let accuracy = report["accuracy"].as_f64().expect("accuracy");
    assert!(accuracy > 0.6, "{accuracy}");
    let predictions = report["predictions"].as_array().expect("predictions");
    assert!(predictions.iter().all(|p| {
        p["demonstration"]
            .as_str()
            .is_some_and(|d| !d.is_empty() && !d.contains('+'))
    }));
    assert_eq!(report["predictions"], json_file(&again)["predictions"]);
    assert!(tmp.path().join("first.confusion.png").is_file());

    // A network's report on the same windows, averaged with the baseline's.
    let network = tmp.path().join("network.json");
    let model = repo_file("models/maniac-ours-action-steps-w4");
    let root = maniac_dir();
    let mut args = evaluate_on_maniac_test_args(&model, &root, &network);
    let split = args.iter().position(|a| *a == "test").expect("split");
    args[split] = "validation";
    args.push("--with-predictions");
    assert_success(&manigraph(&args));
    let averaged = tmp.path().join("averaged.json");
    assert_success(&manigraph(&[
        "average",
        "--report",
        path(&network),
        "--report",
        path(&first),
        "--with-predictions",
        "--json",
        path(&averaged),
    ]));
    let (net, both) = (json_file(&network), json_file(&averaged));
    assert_eq!(both["n_samples"].as_u64(), Some(357));
    let probabilities = |v: &serde_json::Value, i: usize| -> Vec<f64> {
        v["predictions"][i]["probabilities"]
            .as_array()
            .expect("probabilities")
            .iter()
            .map(|p| p.as_f64().expect("number"))
            .collect()
    };
    for i in [0, 100, 356] {
        let (a, b, mean) = (
            probabilities(&net, i),
            probabilities(&report, i),
            probabilities(&both, i),
        );
        for k in 0..a.len() {
            assert!((mean[k] - (a[k] + b[k]) / 2.0).abs() < 1e-5, "window {i}");
        }
        let top = (0..mean.len())
            .max_by(|&x, &y| mean[x].total_cmp(&mean[y]))
            .expect("classes");
        assert_eq!(
            both["predictions"][i]["predicted"].as_u64(),
            Some(top as u64)
        );
    }

    // Reports of other windows, or one report alone, are refused.
    let shorter = tmp.path().join("w2.json");
    assert_success(&baseline("2", &shorter));
    let err = failure_stderr(&manigraph(&[
        "average",
        "--report",
        path(&first),
        "--report",
        path(&shorter),
        "--json",
        path(&tmp.path().join("no.json")),
    ]));
    assert!(err.contains("not the same windows"), "{err}");
    let err = failure_stderr(&manigraph(&[
        "average",
        "--report",
        path(&first),
        "--json",
        path(&tmp.path().join("no.json")),
    ]));
    assert!(err.contains("two reports or more"), "{err}");
}

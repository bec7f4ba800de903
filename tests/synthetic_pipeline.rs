//! End to end on synthetic RealSense bags, inside the private network namespace: for one
//! demonstration of every MANIAC action, `manigraph synth` writes a real RealSense `.bag`
//! (librealsense's recorder) and its ground truth; `launch_scripts/pipeline_ground_truth.yaml`
//! plays it through camera_driver -> ground_truth_detections (the TEST SOURCE of detections:
//! ground truth + the default noise and drops) -> sync_listener -> scene_graph_builder ->
//! gnn_predictor, and `pipeline_probe` scores what comes out.
//! Checked: the graphs match the ground-truth relations for >= 95 % of frames, and
//! `/action_prediction` is published for every window of keyframes. (Accuracy of the
//! predicted action is the next issue's; rates and latencies are in the benchmark.)

use std::path::Path;
use std::process::Command;

use manigraph_synth::ACTIONS;
use manigraph_system_tests::{in_private_network, python, workspace_bin, workspace_root};

const SEED: u64 = 100;

fn json(path: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn number(value: &serde_json::Value, key: &str) -> u64 {
    value[key]
        .as_u64()
        .unwrap_or_else(|| panic!("{key} missing in {value}"))
}

#[test]
fn synthetic_bags_through_the_node_graph_match_the_ground_truth() {
    if !in_private_network("synthetic_bags_through_the_node_graph_match_the_ground_truth") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // The bag writer feeds frames at the camera rate (librealsense replays arrival times),
    // so the eight demonstrations are rendered side by side.
    let renders: Vec<_> = ACTIONS
        .iter()
        .map(|action| {
            Command::new(workspace_bin("manigraph"))
                .args(["synth", "--actions", action, "--seed", &SEED.to_string()])
                .args(["--width", "320", "--height", "240"])
                .arg("--out")
                .arg(dir.path())
                .arg("--python")
                .arg(python())
                .spawn()
                .expect("start manigraph synth")
        })
        .collect();
    for (mut child, action) in renders.into_iter().zip(ACTIONS) {
        assert!(
            child.wait().expect("synth").success(),
            "synth {action} failed"
        );
    }

    let mut frames = 0;
    let mut graphs = 0;
    let mut matched = 0;
    // Published predictions naming the demonstrated action (the thesis's Table 12 analogue
    // over DDS; `manigraph evaluate-demos` scores the same logic on more demonstrations).
    let (mut predicted, mut right) = (0, 0);
    for action in ACTIONS {
        let recording = format!("synth_{}_{SEED}", action.replace(' ', "_"));
        let stem = dir.path().join(&recording);
        let report = dir.path().join(format!("{recording}.report.json"));
        let stats = dir.path().join(format!("{recording}.stats"));
        let status = Command::new(workspace_bin("manigraph_launch"))
            .arg(workspace_root().join("launch_scripts/pipeline_ground_truth.yaml"))
            .arg(format!("bag:={}", stem.with_extension("bag").display()))
            .arg(format!(
                "truth:={}",
                stem.with_extension("truth.json").display()
            ))
            .arg(format!("recording:={recording}"))
            .arg(format!("report:={}", report.display()))
            .env("MANIGRAPH_STATS_DIR", &stats)
            .current_dir(workspace_root())
            .status()
            .expect("run the launcher");
        assert!(
            status.success(),
            "{action}: the pipeline did not end cleanly"
        );

        let report = json(&report);
        let truth_frames = number(&report, "truth_frames");
        let action_graphs = number(&report, "graphs");
        let action_matched = number(&report["relations"], "matched");
        let keyframes = number(&report, "keyframes");
        let predictions = report["predictions"].as_array().map_or(0, Vec::len) as u64;
        eprintln!(
            "{action}: {action_graphs} graphs of {truth_frames} frames, {action_matched} match the truth; {keyframes} keyframes, {predictions} predictions"
        );
        assert_eq!(number(&report, "graphs_without_truth"), 0, "{action}");
        // The test source drops 2 % of frames; best-effort images may lose a few more.
        assert!(
            action_graphs * 100 >= truth_frames * 90,
            "{action}: {report}"
        );
        assert!(
            keyframes >= 2,
            "{action}: the relations never changed: {report}"
        );
        assert_eq!(
            predictions,
            number(&report, "expected_predictions"),
            "{action}: {report}"
        );
        assert_no_node_errors(
            &stats,
            &[
                "camera_driver",
                "ground_truth_detections",
                "sync_listener",
                "scene_graph_builder",
                "gnn_predictor",
            ],
            action,
        );
        frames += truth_frames;
        graphs += action_graphs;
        matched += action_matched;
        let named: Vec<&str> = report["predictions"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|p| p["action"].as_str())
            .collect();
        eprintln!("{action}: predicted {named:?}");
        predicted += named.len();
        right += named.iter().filter(|p| **p == action).count();
    }
    eprintln!("all actions: {matched}/{graphs} graphs match the truth ({frames} frames)");
    assert!(matched * 100 >= graphs * 95, "{matched}/{graphs}");
    eprintln!(
        "all actions: {right}/{predicted} published predictions name the demonstrated action"
    );
    // docs/results.md: the MANIAC model misses put on top and uncover (as on MANIAC's own
    // test split); the other six are right.
    assert!(right * 100 >= predicted * 70, "{right}/{predicted}");
}

/// A DOPE-contract TEST network (manigraph-onnx) whose outputs are the maps of `object`
/// whatever the image: stands in for the trained networks of the next issue.
fn constant_dope_network(
    path: &Path,
    object: &manigraph_perception::geometry::OrientedBox,
    camera: &manigraph_perception::geometry::Intrinsics,
    h: usize,
    w: usize,
) {
    let (beliefs, affinities) = manigraph_perception::dope::render_maps(
        &[*object],
        camera,
        h,
        w,
        &manigraph_perception::dope::DopeConfig::default(),
    );
    let (h, w) = (h as i64, w as i64);
    manigraph_onnx::constant_output_model(
        "dope_test_maps",
        "input",
        &[Some(1), Some(3), None, None],
        vec![
            ("belief", vec![1, 9, h, w], beliefs),
            ("affinity", vec![1, 16, h, w], affinities),
        ],
    )
    .expect("sizes")
    .save(path)
    .expect("write the test network");
}

/// Every node's stats file (written when it stopped) counts no error; prints each.
fn assert_no_node_errors(stats: &Path, nodes: &[&str], run: &str) {
    for node in nodes {
        let node_stats = json(&stats.join(format!("{node}.json")));
        eprintln!("{run}: {node_stats}");
        assert_eq!(
            number(&node_stats, "errors"),
            0,
            "{run}: {node}: {node_stats}"
        );
    }
}

/// Renders one demonstration (`manigraph synth`) into `dir`; returns its file stem.
fn render_demonstration(
    dir: &Path,
    action: &str,
    seed: u64,
    size: [&str; 2],
) -> std::path::PathBuf {
    let status = Command::new(workspace_bin("manigraph"))
        .args(["synth", "--actions", action, "--seed", &seed.to_string()])
        .args(["--width", size[0], "--height", size[1]])
        .arg("--out")
        .arg(dir)
        .arg("--python")
        .arg(python())
        .status()
        .expect("manigraph synth");
    assert!(status.success(), "synth {action} {seed} failed");
    dir.join(format!("synth_{}_{seed}", action.replace(' ', "_")))
}

/// Runs `launch_scripts/pipeline.yaml` on the demonstration at `stem` with extra launch
/// arguments; every node writes its stats under `stats`; returns the probe's report.
fn run_network_pipeline(
    stem: &Path,
    arguments: &[String],
    report: &Path,
    stats: &Path,
) -> serde_json::Value {
    let recording = stem
        .file_name()
        .and_then(|n| n.to_str())
        .expect("utf-8 recording id");
    let status = Command::new(workspace_bin("manigraph_launch"))
        .arg(workspace_root().join("launch_scripts/pipeline.yaml"))
        .arg(format!("bag:={}", stem.with_extension("bag").display()))
        .arg(format!(
            "truth:={}",
            stem.with_extension("truth.json").display()
        ))
        .arg(format!("recording:={recording}"))
        .args(arguments)
        .arg(format!("report:={}", report.display()))
        .env("MANIGRAPH_STATS_DIR", stats)
        .current_dir(workspace_root())
        .status()
        .expect("run the launcher");
    assert!(status.success(), "the pipeline did not end cleanly");
    json(report)
}

/// A hand_box config with the real MediaPipe networks from the shared data (the launch
/// config's `../shared` paths assume the default layout).
fn mediapipe_hand_config(dir: &Path) -> std::path::PathBuf {
    let models = manigraph_core::settings::shared_dir().join("models/mediapipe");
    let hand_config = dir.join("hand.yaml");
    std::fs::write(
        &hand_config,
        format!(
            "ros: {{health_period_s: 0}}\nhand:\n  backend: mediapipe\n  palm_network: {}\n  landmark_network: {}\n",
            models.join("palm_detection_full.onnx").display(),
            models.join("hand_landmark_full.onnx").display()
        ),
    )
    .expect("write hand config");
    hand_config
}

/// `launch_scripts/pipeline.yaml` as shipped: dope_pose runs the TRAINED DOPE-contract
/// networks of `models/` (small box, cup) on a 640x480 pushing demonstration, hand_box the
/// TRAINED OpenPose-contract hand network. Checked: no node errors, the networks put both
/// objects and the hand into the graphs near their true positions, and the graphs'
/// touching relations match the truth (docs/results.md has the numbers).
#[test]
fn trained_networks_find_the_objects_of_the_pushing_demonstration() {
    if !in_private_network("trained_networks_find_the_objects_of_the_pushing_demonstration") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let stem = render_demonstration(dir.path(), "pushing", 7, ["640", "480"]);
    let stats = dir.path().join("stats");
    let report = run_network_pipeline(&stem, &[], &dir.path().join("report.json"), &stats);
    eprintln!(
        "{}",
        serde_json::to_string_pretty(&report["objects"]).unwrap_or_default()
    );
    let truth =
        manigraph_synth::DemoTruth::load(&stem.with_extension("truth.json")).expect("truth");
    let hand_contact = truth
        .frames
        .iter()
        .filter(|f| f.touching.iter().flatten().any(|id| id == "hand_0"))
        .count();
    eprintln!(
        "relations: {} (missing pairs {}, extra pairs {}; {hand_contact} of {} frames have a hand contact); graphs at {} Hz, image -> graph {}, image -> prediction {}",
        report["relations"],
        report["missing_pairs"],
        report["extra_pairs"],
        truth.frames.len(),
        report["graph_rate_hz"],
        report["image_to_graph"],
        report["image_to_prediction"]
    );
    assert_no_node_errors(
        &stats,
        &[
            "camera_driver",
            "dope_pose",
            "hand_box",
            "sync_listener",
            "scene_graph_builder",
        ],
        "pushing",
    );
    // Measured (docs/results.md): the box in 215 and the cup in 201 of 215 graphs (instances
    // matched to the truth within 10 cm), median 0.4 and 0.6 cm off; the hand in 158 of the
    // 161 graphs where it is in view, 1.7 cm off; 213 of 215 graphs with exactly the true
    // touching relations. Held with a margin.
    const FOUND_PERCENT: u64 = 88;
    const MEDIAN_ERROR_CM: f64 = 3.0;
    const RELATIONS_PERCENT: u64 = 90;
    let objects = report["objects"].as_array().expect("objects");
    for id in ["small_box_0", "cup_0", "hand_0"] {
        let score = objects
            .iter()
            .find(|o| o["instance_id"] == id)
            .unwrap_or_else(|| panic!("{id} not in the truth: {report}"));
        let found = number(score, "found");
        let frames = number(score, "frames");
        assert!(found * 100 >= frames * FOUND_PERCENT, "{id}: {score}");
        assert_eq!(number(score, "found_while_hidden"), 0, "{id}: {score}");
        let median = score["position_error_cm_median"].as_f64().expect("error");
        assert!(median <= MEDIAN_ERROR_CM, "{id}: {score}");
    }
    let relations = &report["relations"];
    assert!(
        number(relations, "matched") * 100 >= number(relations, "frames") * RELATIONS_PERCENT,
        "relations: {relations}"
    );
}

/// `launch_scripts/pipeline.yaml` with networks in the loop: dope_pose runs a DOPE-contract
/// TEST network (constant maps of the demonstration's static box: test tensors, not a
/// trained network) and hand_box the real MediaPipe networks (trained on real hands, not
/// on the generator's; whatever they find is published). Checked: every node runs without
/// errors, dope_pose reports the box in every frame it sees, hand_box answers at least a
/// quarter of the frames (the newest only when it falls behind), and every frame both
/// answered becomes a graph.
#[test]
fn pipeline_with_network_nodes_runs_end_to_end() {
    if !in_private_network("pipeline_with_network_nodes_runs_end_to_end") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let stem = render_demonstration(dir.path(), "put on top", 101, ["320", "240"]);
    let truth =
        manigraph_synth::DemoTruth::load(&stem.with_extension("truth.json")).expect("truth");
    let big_box = truth
        .objects
        .iter()
        .position(|o| o.instance_id == "big_box_0")
        .expect("big_box_0");
    let object = truth.frames[0].objects[big_box].oriented_box(truth.objects[big_box].size);
    let network = dir.path().join("box.onnx");
    // 320 x 240 at input height 240: maps of 30 x 40 cells.
    constant_dope_network(&network, &object, &truth.camera.intrinsics(), 30, 40);
    let size_cm = truth.objects[big_box].size.map(|s| s * 100.0);
    let dope_config = dir.path().join("dope.yaml");
    std::fs::write(
        &dope_config,
        format!(
            // Every frame: this one network keeps up with the camera, and the test checks
            // the box in each frame. hand_box runs as shipped, on the newest frame only.
            "ros: {{health_period_s: 0}}\nlatest_frame_only: false\ndope:\n  input_height: 240\n  models:\n    - class_name: box\n      network: {}\n      dimensions_cm: [{}, {}, {}]\n",
            network.display(),
            size_cm[0],
            size_cm[1],
            size_cm[2]
        ),
    )
    .expect("write dope config");
    let hand_config = mediapipe_hand_config(dir.path());
    let stats = dir.path().join("stats");
    let report = run_network_pipeline(
        &stem,
        &[
            format!("dope_config:={}", dope_config.display()),
            format!("hand_config:={}", hand_config.display()),
            // This dope_pose reads no depth.
            "camera_subscribers:=4,2,4".to_owned(),
        ],
        &dir.path().join("report.json"),
        &stats,
    );
    let graphs = number(&report, "graphs");
    let frames = truth.frames.len() as u64;
    eprintln!("{graphs} graphs of {frames} frames: {report}");
    // Every node's stats first: they say where missing frames went.
    assert_no_node_errors(
        &stats,
        &[
            "camera_driver",
            "dope_pose",
            "hand_box",
            "sync_listener",
            "scene_graph_builder",
            "gnn_predictor",
        ],
        "put on top",
    );
    let dope = json(&stats.join("dope_pose.json"));
    // Images before the first camera info are skipped (counted as dropped), no others.
    assert_eq!(
        number(&dope, "published") + number(&dope, "dropped"),
        number(&dope, "received"),
        "{dope}"
    );
    assert!(number(&dope, "dropped") <= 3, "{dope}");
    // The MediaPipe networks take about a frame interval here, more on a loaded machine:
    // hand_box skips the frames queued behind the newest (counted as dropped). Every frame
    // it received is published or counted as dropped (but for a colour image still
    // waiting for its depth when the node stopped), and it keeps up with at least a
    // quarter of the camera.
    let hand = json(&stats.join("hand_box.json"));
    let hand_published = number(&hand, "published");
    assert!(
        hand_published + number(&hand, "dropped") + 1 >= number(&hand, "received"),
        "{hand}"
    );
    assert!(hand_published * 4 >= frames, "{hand}");
    // Each frame with a hand detection (dope_pose answers every one) becomes a graph.
    assert!(graphs * 100 >= hand_published * 95, "{report}");
}

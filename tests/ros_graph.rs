//! The ROS 2 node graph against real peers, each test inside its own private loopback-only
//! network namespace: our predictor's predictions reach an rclpy subscriber and equal
//! `manigraph evaluate`; an rclpy publisher drives our predictor; a late joiner gets the
//! latest prediction; a predictor killed with SIGKILL and restarted resumes within 2 s.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use manigraph_system_tests::{
    ChildGuard, in_private_network, ros_python, workspace_bin, workspace_root,
};
use serde_json::Value;

const MODEL: &str = "models/maniac-ours-action-w4";

/// `gnn_predictor` with the committed model; `stdout` piped to read its printed predictions.
fn start_predictor(stdout: Stdio) -> ChildGuard {
    ChildGuard::spawn(
        Command::new(workspace_bin("gnn_predictor"))
            .args(["--model", MODEL])
            .current_dir(workspace_root())
            .stdout(stdout)
            .stderr(Stdio::null()),
    )
}

/// Stops the predictor (SIGINT) and returns the predictions it printed.
fn stop_and_collect_predictions(mut predictor: ChildGuard) -> Vec<String> {
    let stdout = predictor.0.stdout.take().expect("stdout piped");
    assert!(
        predictor.interrupt().success(),
        "the predictor exits cleanly"
    );
    BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        .filter(|l| l.starts_with("prediction "))
        .collect()
}

/// Writes a node config file and returns its path.
fn config(dir: &std::path::Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("write config");
    path.display().to_string()
}

/// `manigraph evaluate --with-predictions` of `model` on the MANIAC test split: its report's
/// path and window predictions.
fn offline_report(dir: &std::path::Path, model: &str) -> (std::path::PathBuf, Vec<Value>) {
    let out = dir.join("offline.json");
    let status = Command::new(workspace_bin("manigraph"))
        .args([
            "evaluate",
            "--model",
            model,
            "--dataset",
            "maniac",
            "--split",
            "test",
        ])
        .arg("--root")
        .arg(manigraph_core::settings::maniac_dir())
        .arg("--json")
        .arg(&out)
        .arg("--with-predictions")
        .current_dir(workspace_root())
        .stdout(Stdio::null())
        .status()
        .expect("run manigraph evaluate");
    assert!(status.success());
    let v: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("read")).expect("json");
    let predictions = v["predictions"].as_array().expect("predictions").clone();
    (out, predictions)
}

/// The committed model's offline window predictions.
fn offline_predictions(dir: &std::path::Path) -> Vec<Value> {
    offline_report(dir, MODEL).1
}

fn assert_same_prediction(online: &Value, offline: &Value, k: usize) {
    let labels = online["labels"].as_array().expect("labels");
    let predicted = offline["predicted"].as_u64().expect("predicted") as usize;
    assert_eq!(
        online["action"], labels[predicted],
        "prediction {k}: action"
    );
    let on = online["probabilities"].as_array().expect("probabilities");
    let off = offline["probabilities"].as_array().expect("probabilities");
    assert_eq!(on.len(), off.len());
    for (a, b) in on.iter().zip(off) {
        let (a, b) = (a.as_f64().expect("f"), b.as_f64().expect("f"));
        assert!(
            (a - b).abs() < 1e-5,
            "prediction {k}: probability {a} vs {b}"
        );
    }
}

#[test]
fn online_demo_reaches_rclpy_and_equals_offline_evaluation() {
    if !in_private_network("online_demo_reaches_rclpy_and_equals_offline_evaluation") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let offline = offline_predictions(dir.path());
    assert_eq!(offline.len(), 307);
    let predictor = config(
        dir.path(),
        "predictor.yaml",
        &format!("ros: {{health_period_s: 0}}\nmodel: {MODEL}\nprint_predictions: false\n"),
    );
    let replay = config(
        dir.path(),
        "replay.yaml",
        "ros: {health_period_s: 0}\nreplay:\n  rate_hz: 200\n  wait_for_subscribers: 1\n",
    );
    // The demo's node graph plus the rclpy listener, under our launcher.
    let launch = config(
        dir.path(),
        "launch.yaml",
        &format!(
            r#"
environment: {{ROS_AUTOMATIC_DISCOVERY_RANGE: LOCALHOST}}
nodes:
  - name: gnn_predictor
    executable: gnn_predictor
    args: [--config, {predictor}]
  - name: listener
    executable: bash
    args: [-c, 'source .deps/ros-env.sh && exec python -u examples/python/action_listener.py --json --count 307 --timeout 60']
  - name: scene_graph_replay
    executable: scene_graph_replay
    args: [--config, {replay}]
    start_delay_s: 1.0
    on_exit: ignore
"#
        ),
    );
    let output = Command::new(workspace_bin("manigraph_launch"))
        .arg(&launch)
        .current_dir(workspace_root())
        .output()
        .expect("run the launcher");
    let stdout = String::from_utf8_lossy(&output.stdout);
    assert!(output.status.success(), "launch failed:\n{stdout}");
    let online: Vec<Value> = stdout
        .lines()
        .filter_map(|l| l.strip_prefix("[listener] {"))
        .map(|l| serde_json::from_str(&format!("{{{l}")).expect("listener JSON"))
        .collect();
    assert_eq!(online.len(), 307, "{stdout}");
    let model_id = serde_json::from_str::<Value>(
        &std::fs::read_to_string(workspace_root().join(MODEL).join("manifest.json"))
            .expect("manifest"),
    )
    .expect("json")["model_id"]
        .clone();
    for (k, (on, off)) in online.iter().zip(&offline).enumerate() {
        assert_same_prediction(on, off, k);
        assert_eq!(on["window_size"], 4);
        assert_eq!(on["model_id"], model_id);
        let stamps = on["window_stamps"].as_array().expect("stamps");
        assert_eq!(stamps.len(), 4);
        assert_eq!(
            stamps[3], on["stamp"],
            "newest window stamp is the header stamp"
        );
    }
    assert!(
        stdout.contains("[launch]   listener: exited normally"),
        "{stdout}"
    );
}

#[test]
fn the_main_demo_prints_its_models_offline_predictions() {
    if !in_private_network("the_main_demo_prints_its_models_offline_predictions") {
        return;
    }
    // README's main job: launch_scripts/demo_maniac.yaml, whose predictor runs the refit
    // ensemble; its printed actions must be the offline report's, window for window.
    let tmp = tempfile::tempdir().expect("tempdir");
    let log = tmp.path().join("demo.log");
    let status = Command::new(workspace_bin("manigraph_launch"))
        .arg("launch_scripts/demo_maniac.yaml")
        .current_dir(workspace_root())
        .stdout(std::fs::File::create(&log).expect("log file"))
        .stderr(Stdio::null())
        .status()
        .expect("run manigraph_launch");
    assert!(status.success(), "the demo ends cleanly");
    let (report, offline) = offline_report(tmp.path(), "models/maniac-ours-refit-w4");
    assert_eq!(offline.len(), 307);
    let out = Command::new(manigraph_system_tests::python())
        .arg(workspace_root().join("scripts/score_demo_log.py"))
        .args([&log, &report])
        .output()
        .expect("run scripts/score_demo_log.py");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let score: Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(score["windows"], 307, "{score}");
    assert_eq!(score["online_equals_offline"], 307, "{score}");
    assert_eq!(
        score["online_accuracy"], score["offline_accuracy"],
        "{score}"
    );
}

#[test]
fn rclpy_publisher_drives_the_predictor() {
    if !in_private_network("rclpy_publisher_drives_the_predictor") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let offline = offline_predictions(dir.path());
    // The first two test demonstrations as messages, written for the Python publisher.
    let messages = dir.path().join("messages.jsonl");
    let expected = scene_graph_messages(&messages, 2);
    // Two bad graphs in the stream (an unknown class, a stamp older than the last graph):
    // the predictor drops each with a logged error and goes on as if they were not there.
    let text = std::fs::read_to_string(&messages).expect("read");
    let mut lines: Vec<String> = text.lines().map(str::to_owned).collect();
    let mut unknown: Value = serde_json::from_str(&lines[5]).expect("json");
    unknown["objects"][0]["class_name"] = "spaceship".into();
    let mut stale: Value = serde_json::from_str(&lines[8]).expect("json");
    stale["header"]["stamp"]["sec"] = 0.into();
    lines.insert(9, stale.to_string());
    lines.insert(6, unknown.to_string());
    std::fs::write(&messages, lines.join("\n") + "\n").expect("write");
    let predictor_config = config(
        dir.path(),
        "predictor.yaml",
        &format!("ros: {{health_period_s: 0}}\nmodel: {MODEL}\n"),
    );
    let mut predictor = ChildGuard::spawn(
        Command::new(workspace_bin("gnn_predictor"))
            .args(["--config", &predictor_config])
            .current_dir(workspace_root())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped()),
    );
    let publisher = ros_python("tests/python/publish_scene_graphs.py")
        .arg(&messages)
        .args(["--rate-hz", "100"])
        .output()
        .expect("run the rclpy publisher");
    assert!(
        publisher.status.success(),
        "rclpy publisher: {}",
        String::from_utf8_lossy(&publisher.stderr)
    );
    std::thread::sleep(Duration::from_millis(500));
    let stdout = predictor.0.stdout.take().expect("stdout");
    let mut stderr = predictor.0.stderr.take().expect("stderr");
    assert!(
        predictor.interrupt().success(),
        "the predictor exits cleanly"
    );
    let printed: Vec<String> = BufReader::new(stdout)
        .lines()
        .map_while(Result::ok)
        .filter(|l| l.starts_with("prediction "))
        .collect();
    assert_eq!(printed.len(), expected, "{printed:?}");
    let mut log = String::new();
    std::io::Read::read_to_string(&mut stderr, &mut log).expect("log");
    assert!(log.contains("objects[0].class_name"), "{log}");
    assert!(log.contains("not newer than the last one"), "{log}");
    let labels = manigraph_core::Schema::maniac()
        .expect("schema")
        .actions
        .names()
        .to_vec();
    for (k, (line, off)) in printed.iter().zip(&offline).enumerate() {
        let predicted = off["predicted"].as_u64().expect("predicted") as usize;
        assert!(
            line.contains(&format!(" action={} ", labels[predicted])),
            "prediction {k}: {line}"
        );
    }
}

fn replay_config(dir: &std::path::Path, extra: &str) -> String {
    config(
        dir,
        "replay.yaml",
        &format!("ros: {{health_period_s: 0}}\nreplay:\n{extra}"),
    )
}

#[test]
fn a_late_joining_subscriber_gets_the_latest_prediction() {
    if !in_private_network("a_late_joining_subscriber_gets_the_latest_prediction") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let predictor = start_predictor(Stdio::piped());
    let replay = replay_config(
        dir.path(),
        "  rate_hz: 100\n  max_graphs: 30\n  wait_for_subscribers: 1\n",
    );
    let status = Command::new(workspace_bin("scene_graph_replay"))
        .args(["--config", &replay])
        .current_dir(workspace_root())
        .stderr(Stdio::null())
        .status()
        .expect("replay");
    assert!(status.success());
    // The replay has ended; only now does the subscriber start.
    let listener = ros_python("examples/python/action_listener.py")
        .args(["--json", "--timeout", "4"])
        .output()
        .expect("listener");
    let printed = stop_and_collect_predictions(predictor);
    let last_printed = printed.last().expect("the predictor predicted");
    let received: Vec<Value> = String::from_utf8_lossy(&listener.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).expect("json"))
        .collect();
    let latest = received
        .last()
        .expect("the late joiner received predictions");
    let stamp = format!(
        "stamp={}.{:09} ",
        latest["stamp"][0].as_i64().expect("sec"),
        latest["stamp"][1].as_i64().expect("nsec")
    );
    assert!(
        last_printed.contains(&stamp),
        "latest received {stamp} but the last prediction was {last_printed}"
    );
}

#[test]
fn a_killed_predictor_resumes_within_two_seconds_after_restart() {
    if !in_private_network("a_killed_predictor_resumes_within_two_seconds_after_restart") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let mut predictor = start_predictor(Stdio::null());
    // The replay and the listener run throughout; neither is restarted.
    let replay = replay_config(
        dir.path(),
        "  rate_hz: 50\n  loop: true\n  wait_for_subscribers: 1\n",
    );
    let _replay = ChildGuard::spawn(
        Command::new(workspace_bin("scene_graph_replay"))
            .args(["--config", &replay])
            .current_dir(workspace_root())
            .stderr(Stdio::null()),
    );
    let mut listener = ChildGuard::spawn(
        ros_python("examples/python/action_listener.py")
            .args(["--json", "--timeout", "40"])
            .stdout(Stdio::piped()),
    );
    let (sender, arrivals) = mpsc::channel::<(Instant, Value)>();
    let stdout = listener.0.stdout.take().expect("stdout");
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            if let Ok(v) = serde_json::from_str(&line)
                && sender.send((Instant::now(), v)).is_err()
            {
                break;
            }
        }
    });
    let stamp_of = |v: &Value| {
        v["stamp"][0].as_i64().unwrap_or(0) * 1_000_000_000 + v["stamp"][1].as_i64().unwrap_or(0)
    };
    // Predictions flow...
    let mut last_stamp = 0;
    for _ in 0..20 {
        let (_, v) = arrivals
            .recv_timeout(Duration::from_secs(15))
            .expect("predictions before the kill");
        last_stamp = stamp_of(&v);
    }
    // ... until SIGKILL.
    predictor.0.kill().expect("SIGKILL");
    predictor.0.wait().expect("reap");
    std::thread::sleep(Duration::from_millis(500));
    while let Ok((_, v)) = arrivals.try_recv() {
        last_stamp = last_stamp.max(stamp_of(&v));
    }
    let restarted = Instant::now();
    let _predictor = start_predictor(Stdio::null());
    let resumed = loop {
        let (at, v) = arrivals
            .recv_timeout(Duration::from_secs(10))
            .expect("predictions after the restart");
        if stamp_of(&v) > last_stamp {
            break at;
        }
    };
    let gap = resumed.duration_since(restarted);
    assert!(gap < Duration::from_secs(2), "resumed after {gap:?}");
    println!("predictions resumed {gap:?} after the restart");
}

/// The first `demos` MANIAC test demonstrations as JSON-lines SceneGraph messages, 10 ms
/// apart, and the number of W=4 windows they hold.
fn scene_graph_messages(path: &std::path::Path, demos: usize) -> usize {
    let ds =
        manigraph_datasets::maniac::ManiacDataset::load(&manigraph_core::settings::maniac_dir())
            .expect("MANIAC");
    let mut lines = String::new();
    let mut stamp = 1_000_000_000i64;
    let mut windows = 0;
    for demo in ds
        .demonstrations(manigraph_datasets::maniac::Split::Test)
        .take(demos)
    {
        windows += demo.keyframes.len().saturating_sub(3);
        for graph in &demo.keyframes {
            stamp += 10_000_000;
            let msg = manigraph_bridge::message_from_graph(
                graph,
                &ds.schema,
                manigraph_bridge::nanos_to_time(stamp),
                true,
            );
            lines.push_str(&serde_json::to_string(&msg).expect("json"));
            lines.push('\n');
        }
    }
    std::fs::write(path, lines).expect("write");
    windows
}

#[test]
fn rosbags_reads_our_bag_and_our_player_replays_a_rosbags_bag() {
    if !in_private_network("rosbags_reads_our_bag_and_our_player_replays_a_rosbags_bag") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    // 1. Our recorder records the replay and the predictions.
    let bag = dir.path().join("recorded");
    let recorder = ChildGuard::spawn(
        Command::new(workspace_bin("recorder"))
            .arg("--output")
            .arg(&bag)
            .args(["--topics", "/scene_graph", "/action_prediction"])
            .current_dir(workspace_root())
            .stderr(Stdio::null()),
    );
    let predictor = start_predictor(Stdio::null());
    // Both subscribers (predictor and recorder) must have matched before the first graph.
    let replay = replay_config(
        dir.path(),
        "  rate_hz: 100\n  max_graphs: 40\n  wait_for_subscribers: 2\n",
    );
    let status = Command::new(workspace_bin("scene_graph_replay"))
        .args(["--config", &replay])
        .current_dir(workspace_root())
        .stderr(Stdio::null())
        .status()
        .expect("replay");
    assert!(status.success());
    std::thread::sleep(Duration::from_millis(300));
    assert!(recorder.interrupt().success());
    predictor.interrupt();
    let read = ros_python("tests/python/rosbags_check.py")
        .arg("read")
        .arg(&bag)
        .output()
        .expect("rosbags read");
    assert!(
        read.status.success(),
        "rosbags: {}",
        String::from_utf8_lossy(&read.stderr)
    );
    let summary: Value = serde_json::from_slice(&read.stdout).expect("summary JSON");
    assert_eq!(summary["topics"]["/scene_graph"]["count"], 40);
    assert_eq!(summary["topics"]["/scene_graph"]["decoded"], 40);
    let predictions = &summary["topics"]["/action_prediction"];
    assert_eq!(predictions["count"], predictions["decoded"]);
    // Every W=4 window of the 40 replayed graphs was predicted and recorded.
    let ds =
        manigraph_datasets::maniac::ManiacDataset::load(&manigraph_core::settings::maniac_dir())
            .expect("MANIAC");
    let mut left = 40usize;
    let mut windows_in_40 = 0;
    for demo in ds.demonstrations(manigraph_datasets::maniac::Split::Test) {
        let n = demo.keyframes.len().min(left);
        windows_in_40 += n.saturating_sub(3);
        left -= n;
        if left == 0 {
            break;
        }
    }
    assert_eq!(predictions["count"], windows_in_40);

    // 2. rosbags writes a bag; our player replays it into our predictor.
    let messages = dir.path().join("messages.jsonl");
    let windows = scene_graph_messages(&messages, 2);
    let foreign = dir.path().join("foreign");
    let write = ros_python("tests/python/rosbags_check.py")
        .arg("write")
        .arg(&foreign)
        .arg(&messages)
        .output()
        .expect("rosbags write");
    assert!(
        write.status.success(),
        "rosbags: {}",
        String::from_utf8_lossy(&write.stderr)
    );
    let predictor = start_predictor(Stdio::piped());
    let status = Command::new(workspace_bin("bag_player"))
        .arg(&foreign)
        .args(["--rate", "2", "--wait-for-subscribers", "1"])
        .current_dir(workspace_root())
        .stderr(Stdio::null())
        .status()
        .expect("bag_player");
    assert!(status.success());
    assert_eq!(stop_and_collect_predictions(predictor).len(), windows);
}

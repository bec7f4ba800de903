//! `predictor_bench`: the online predictor over DDS on loopback. Starts `gnn_predictor` as
//! its own process, publishes the MANIAC test split on `/scene_graph` and subscribes to
//! `/action_prediction`:
//! 1. latency: one keyframe at a time, waiting for its prediction (publish -> prediction
//!    received, both DDS hops included) and the predictor's own receive -> publish time;
//! 2. throughput: `--passes` passes of the split at each of `--rates` graphs/s; the highest
//!    rate at which every prediction arrives is the sustained rate.
//!
//! Run it inside the private network namespace: `scripts/netns.sh target/release/predictor_bench`.

use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use anyhow::{Context as _, bail};
use clap::Parser;
use manigraph_bridge::time_to_nanos;
use manigraph_runtime::registry::{ACTION_PREDICTION, SCENE_GRAPH};
use manigraph_runtime::{RosNode, RosSettings};
use manigraph_scene_graph_replay::{Replay, ReplayConfig};

#[derive(Parser)]
#[command(about = "Latency and throughput of gnn_predictor over DDS on loopback")]
struct Cli {
    /// Model folder for the predictor.
    #[arg(long, default_value = "models/maniac-ours-action-w4")]
    model: PathBuf,
    /// Inference engine of the predictor: plain_rust or tch.
    #[arg(long, default_value = "plain_rust")]
    engine: String,
    /// Passes of the test split at each rate of the throughput phase.
    #[arg(long, default_value_t = 2)]
    passes: u32,
    /// Publishing rates (graphs/s) of the throughput phase.
    #[arg(long, num_args = 1.., default_values_t = [1000.0, 2000.0, 3000.0, 4000.0, 6000.0])]
    rates: Vec<f64>,
    /// Write the results here as JSON too.
    #[arg(long)]
    json: Option<PathBuf>,
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            tracing::error!("{e:#}");
            ExitCode::FAILURE
        }
    }
}

fn wall_clock_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
        .unwrap_or(0)
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

/// Kills the predictor if the bench fails half way.
struct Child(std::process::Child);
impl Drop for Child {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let replay = Replay::new(&ReplayConfig {
        rate_hz: 0.0,
        ..ReplayConfig::default()
    })?;
    let n = replay.items.len();
    // The index of the graph that completes each W = 4 window (demo-bounded).
    let completes_window: Vec<bool> = (0..n)
        .map(|i| {
            i >= 3
                && (i - 3..=i)
                    .all(|k| replay.items[k].graph.sequence == replay.items[i].graph.sequence)
        })
        .collect();
    let windows_per_pass = completes_window.iter().filter(|c| **c).count() as u64;

    let dir = std::env::temp_dir().join(format!("predictor_bench_{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let stats = dir.join("stats.json");
    let config = dir.join("predictor.yaml");
    std::fs::write(
        &config,
        format!(
            "ros: {{health_period_s: 0, localhost_only: true}}\nmodel: {}\nprint_predictions: false\nstats_file: {}\npredictor:\n  engine: {}\n",
            cli.model.display(),
            stats.display(),
            cli.engine
        ),
    )?;
    let exe = std::env::current_exe()?;
    let predictor_bin = exe.with_file_name("gnn_predictor");
    let mut predictor = Child(
        Command::new(&predictor_bin)
            .arg("--config")
            .arg(&config)
            .stdout(Stdio::null())
            .spawn()
            .with_context(|| format!("starting {}", predictor_bin.display()))?,
    );

    // Loopback only, whatever the environment says (run it inside scripts/netns.sh too).
    let settings = RosSettings {
        localhost_only: Some(true),
        ..RosSettings::default()
    };
    let mut node = RosNode::new("predictor_bench", &settings)?;
    let publisher = node.publisher(SCENE_GRAPH)?;
    let subscription = node.subscription(ACTION_PREDICTION)?;
    if !node.wait_for_subscribers(&publisher, 1, Duration::from_secs(20)) {
        bail!("gnn_predictor did not subscribe to {}", SCENE_GRAPH.name);
    }

    // Predictions arrive on their own thread: stamp -> arrival time.
    let arrivals: Arc<Mutex<Vec<(i64, Instant)>>> = Arc::default();
    let received = Arc::new(AtomicU64::new(0));
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    std::thread::scope(|scope| -> anyhow::Result<()> {
        let (arrivals_in, received_in, stop_in) =
            (arrivals.clone(), received.clone(), stop.clone());
        let subscription = &subscription;
        scope.spawn(move || {
            smol::block_on(async {
                while !stop_in.load(Ordering::SeqCst) {
                    let next =
                        smol::future::or(async { subscription.async_take().await.ok() }, async {
                            smol::Timer::after(Duration::from_millis(100)).await;
                            None
                        });
                    if let Some((prediction, _)) = next.await {
                        let at = Instant::now();
                        if let Ok(mut a) = arrivals_in.lock() {
                            a.push((time_to_nanos(&prediction.header.stamp), at));
                        }
                        received_in.fetch_add(1, Ordering::SeqCst);
                    }
                }
            });
        });
        let result = smol::block_on(async {
            // Warm-up: the first demonstration, until its predictions arrive.
            let mut last_stamp = 0i64;
            let mut next_stamp = || {
                last_stamp = wall_clock_ns().max(last_stamp + 1);
                last_stamp
            };
            let wait_for = |count: u64, timeout: Duration| {
                let start = Instant::now();
                while received.load(Ordering::SeqCst) < count {
                    if start.elapsed() > timeout {
                        return false;
                    }
                    std::thread::sleep(Duration::from_micros(20));
                }
                true
            };
            for (i, &completes) in completes_window.iter().enumerate() {
                let stamp = next_stamp();
                publisher
                    .async_publish(replay.message(i, 1000, stamp))
                    .await
                    .map_err(|e| anyhow::anyhow!("publish: {e:?}"))?;
                if completes {
                    if !wait_for(received.load(Ordering::SeqCst) + 1, Duration::from_secs(10)) {
                        bail!("no prediction during warm-up");
                    }
                    break;
                }
            }
            // 1. Latency: one graph at a time.
            let mut round_trips = Vec::new();
            for (i, &completes) in completes_window.iter().enumerate() {
                let before = received.load(Ordering::SeqCst);
                let stamp = next_stamp();
                let sent = Instant::now();
                publisher
                    .async_publish(replay.message(i, 0, stamp))
                    .await
                    .map_err(|e| anyhow::anyhow!("publish: {e:?}"))?;
                if completes {
                    if !wait_for(before + 1, Duration::from_secs(5)) {
                        bail!("prediction for graph {i} did not arrive");
                    }
                    let arrived = arrivals
                        .lock()
                        .ok()
                        .and_then(|a| a.iter().rev().find(|(s, _)| *s == stamp).map(|(_, t)| *t));
                    if let Some(at) = arrived {
                        round_trips.push(at.duration_since(sent).as_secs_f64() * 1e3);
                    }
                }
            }
            round_trips.sort_by(f64::total_cmp);
            // 2. Throughput: the split at increasing fixed rates; a rate is sustained when
            //    every prediction arrives (reliable keep-last QoS drops nothing as long as the
            //    predictor keeps up).
            let mut sweep = Vec::new();
            let mut pass = 0u32;
            for rate in cli.rates.clone() {
                let before = received.load(Ordering::SeqCst);
                let expected = windows_per_pass * u64::from(cli.passes);
                let period = Duration::from_secs_f64(1.0 / rate);
                let start = Instant::now();
                let mut k = 0u32;
                for _ in 0..cli.passes {
                    pass += 1;
                    for i in 0..n {
                        let due = start + period * k;
                        while Instant::now() < due {
                            std::thread::sleep(Duration::from_micros(20));
                        }
                        k += 1;
                        let stamp = next_stamp();
                        publisher
                            .async_publish(replay.message(i, pass, stamp))
                            .await
                            .map_err(|e| anyhow::anyhow!("publish: {e:?}"))?;
                    }
                }
                let complete = wait_for(before + expected, Duration::from_secs(5));
                let got = received.load(Ordering::SeqCst) - before;
                let elapsed = start.elapsed().as_secs_f64();
                sweep.push(serde_json::json!({
                    "rate_hz": rate,
                    "graphs": k,
                    "predictions_expected": expected,
                    "predictions_received": got,
                    "all_received": complete,
                    "seconds": elapsed,
                }));
                // Let the predictor drain before the next rate.
                std::thread::sleep(Duration::from_millis(300));
            }
            Ok::<_, anyhow::Error>((round_trips, sweep))
        });
        stop.store(true, Ordering::SeqCst);
        let (round_trips, sweep) = result?;
        let sustained = sweep
            .iter()
            .filter(|r| r["all_received"] == true)
            .filter_map(|r| r["rate_hz"].as_f64())
            .fold(0.0f64, f64::max);
        let _ = Command::new("kill")
            .args(["-INT", &predictor.0.id().to_string()])
            .status();
        let _ = predictor.0.wait();
        let predictor_stats: serde_json::Value = std::fs::read_to_string(&stats)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(serde_json::Value::Null);
        let results = serde_json::json!({
            "engine": cli.engine,
            "model": cli.model,
            "latency_round_trip_ms": {
                "samples": round_trips.len(),
                "p50": percentile(&round_trips, 0.5),
                "p99": percentile(&round_trips, 0.99),
            },
            "predictor_receive_to_publish": predictor_stats["latency"],
            "throughput_sweep": sweep,
            "sustained_graphs_per_second": sustained,
        });
        println!("{}", serde_json::to_string_pretty(&results)?);
        if let Some(path) = &cli.json {
            std::fs::write(path, serde_json::to_string_pretty(&results)?)?;
        }
        Ok(())
    })?;
    let _ = std::fs::remove_dir_all(&dir);
    Ok(())
}

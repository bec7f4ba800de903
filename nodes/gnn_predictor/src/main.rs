//! `gnn_predictor`: subscribes `/scene_graph`, keeps a sliding window of the last W
//! keyframes, runs the model and publishes `/action_prediction`. `main` only sets up; `run`
//! loops over typed events (a graph, a read error, the input closing, a stop signal, a
//! health tick). Bad or out-of-order graphs are logged and dropped; the node goes on.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context as _;
use clap::Parser;
use manigraph_gnn_predictor::{Predictor, PredictorConfig};
use manigraph_model::manifest::load_models;
use manigraph_msgs::{ActionPrediction, SceneGraph};
use manigraph_runtime::registry::{ACTION_PREDICTION, SCENE_GRAPH};
use manigraph_runtime::{
    Health, Input, RosNode, RosSettings, Shutdown, StopReason, load_config, next_input,
};
use serde::Deserialize;

const NODE_NAME: &str = "gnn_predictor";

#[derive(Parser)]
#[command(about = "Predict the manipulation action from /scene_graph on /action_prediction")]
struct Cli {
    /// YAML config (`ros:`, `model:`, `predictor:`, `print_predictions:`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// Override `model` (a folder with a manifest, from `manigraph train`).
    #[arg(long)]
    model: Option<PathBuf>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields, default)]
struct NodeConfig {
    ros: RosSettings,
    /// Trained model folder (manifest.json + weights), or an ensemble folder
    /// (ensemble.json naming member folders; their mean probabilities are published).
    model: PathBuf,
    predictor: PredictorConfig,
    /// Print every prediction as one line on stdout.
    print_predictions: bool,
    /// At exit, write the run's counters and receive-to-publish latencies here (JSON).
    stats_file: Option<PathBuf>,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            ros: RosSettings::default(),
            model: PathBuf::from("models/maniac-ours-action-w4"),
            predictor: PredictorConfig::default(),
            print_predictions: true,
            stats_file: None,
        }
    }
}

/// What the loop reacts to.
enum Event {
    Input(Input<SceneGraph>),
    Stop(StopReason),
    Tick,
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let mut config: NodeConfig = load_config(cli.config.as_deref())?;
    if let Some(model) = cli.model {
        config.model = model;
    }
    // One thread: measured faster than two on the 2-core machines (docs/results.md).
    tch::set_num_threads(1);
    let (model_id, models) = load_models(&config.model)
        .with_context(|| format!("loading the model {}", config.model.display()))?;
    let mut predictor = Predictor::ensemble(&config.predictor, model_id, models)?;
    tracing::info!(
        model = predictor.model_id(),
        window = predictor.window(),
        "model loaded"
    );
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &config.ros)?;
    let publisher = node.publisher(ACTION_PREDICTION)?;
    let subscription = node.subscription(SCENE_GRAPH)?;
    let mut health = Health::new(NODE_NAME, config.ros.health_period());
    let tick = config
        .ros
        .health_period()
        .unwrap_or(Duration::from_secs(3600));

    let stop = smol::block_on(async {
        let mut graphs = pin!(subscription.async_stream());
        loop {
            let next_graph =
                async { Event::Input(next_input(&mut graphs, SCENE_GRAPH.name, |g| g).await) };
            let stop = async { Event::Stop(shutdown.wait().await) };
            let timer = async {
                smol::Timer::after(tick).await;
                Event::Tick
            };
            match smol::future::or(stop, smol::future::or(next_graph, timer)).await {
                Event::Input(Input::Message(graph)) => {
                    let received = Instant::now();
                    health.received += 1;
                    match predictor.process(&graph) {
                        Ok(Some(prediction)) => {
                            if config.print_predictions {
                                print_prediction(&prediction);
                            }
                            match publisher.async_publish(prediction).await {
                                Ok(()) => health.published += 1,
                                Err(e) => {
                                    health.errors += 1;
                                    tracing::warn!("publishing a prediction failed: {e:?}");
                                }
                            }
                            health.record_latency(received.elapsed());
                        }
                        Ok(None) => {}
                        Err(e) => {
                            health.dropped += 1;
                            tracing::error!("scene graph dropped: {e}");
                        }
                    }
                }
                Event::Input(Input::Undecodable { topic, reason }) => {
                    health.dropped += 1;
                    tracing::error!("undecodable message on {topic}: {reason}");
                }
                Event::Input(Input::Closed) => return StopReason::InputsClosed,
                Event::Stop(reason) => return reason,
                Event::Tick => {}
            }
            health.maybe_log();
        }
    });
    health.finish();
    if let Some(path) = &config.stats_file {
        std::fs::write(path, health.run_json())
            .with_context(|| format!("writing the stats file {}", path.display()))?;
    }
    Ok(stop)
}

fn print_prediction(p: &ActionPrediction) {
    println!(
        "prediction stamp={}.{:09} action={} confidence={:.3} window={} model={}",
        p.header.stamp.sec,
        p.header.stamp.nanosec,
        p.action,
        p.confidence,
        p.window_size,
        p.model_id
    );
}

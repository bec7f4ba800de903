//! `pipeline_probe`: watches a running pipeline from outside (colour images, scene graphs,
//! predictions) and on SIGINT/SIGTERM writes a JSON report: graphs scored against the
//! generator's ground truth, keyframes and the predictions due for them, and the latency
//! from an image's arrival to its graph and prediction. A measuring tool for tests and
//! benchmarks; it publishes nothing.

use std::path::PathBuf;
use std::pin::pin;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::Context as _;
use clap::Parser;
use manigraph_msgs::{ActionPrediction, Image, SceneGraph};
use manigraph_runtime::registry::{ACTION_PREDICTION, COLOR_IMAGE, SCENE_GRAPH};
use manigraph_runtime::{Input, RosNode, RosSettings, Shutdown, StopReason, next_input};
use manigraph_synth::{DemoTruth, PipelineProbe};

const NODE_NAME: &str = "pipeline_probe";

#[derive(Parser)]
#[command(about = "Score and time a running pipeline against a synthetic demonstration")]
struct Cli {
    /// Ground truth of the bag being played (omit to only count and time).
    #[arg(long)]
    truth: Option<PathBuf>,
    /// Keyframes per prediction window of the predictor's model.
    #[arg(long, default_value_t = 4)]
    window: usize,
    /// Where the JSON report goes.
    #[arg(long)]
    report: PathBuf,
}

enum Incoming {
    Image(i64),
    Graph(Box<SceneGraph>),
    Prediction(Box<ActionPrediction>),
}

enum Step {
    Input(Input<Incoming>),
    Stop(StopReason),
}

fn main() -> ExitCode {
    manigraph_runtime::init_logging();
    manigraph_runtime::exit_code(NODE_NAME, run(Cli::parse()))
}

fn run(cli: Cli) -> anyhow::Result<StopReason> {
    let truth = cli.truth.as_deref().map(DemoTruth::load).transpose()?;
    let mut probe = PipelineProbe::new(truth, cli.window);
    let shutdown = Shutdown::install().context("installing signal handlers")?;
    let mut node = RosNode::new(NODE_NAME, &RosSettings::default())?;
    let images_in = node.subscription(COLOR_IMAGE)?;
    let graphs_in = node.subscription(SCENE_GRAPH)?;
    let predictions_in = node.subscription(ACTION_PREDICTION)?;
    let stop = smol::block_on(async {
        let mut images = pin!(images_in.async_stream());
        let mut graphs = pin!(graphs_in.async_stream());
        let mut predictions = pin!(predictions_in.async_stream());
        loop {
            let inputs = smol::future::or(
                next_input(&mut images, COLOR_IMAGE.name, |m: Image| {
                    Incoming::Image(m.header.stamp.to_nanos())
                }),
                smol::future::or(
                    next_input(&mut graphs, SCENE_GRAPH.name, |m| {
                        Incoming::Graph(Box::new(m))
                    }),
                    next_input(&mut predictions, ACTION_PREDICTION.name, |m| {
                        Incoming::Prediction(Box::new(m))
                    }),
                ),
            );
            let step = smol::future::or(async { Step::Stop(shutdown.wait().await) }, async {
                Step::Input(inputs.await)
            })
            .await;
            let at = Instant::now();
            match step {
                Step::Stop(reason) => return reason,
                Step::Input(Input::Closed) => return StopReason::InputsClosed,
                Step::Input(Input::Undecodable { topic, reason }) => {
                    tracing::error!("undecodable message on {topic}: {reason}");
                }
                Step::Input(Input::Message(Incoming::Image(stamp))) => probe.on_image(stamp, at),
                Step::Input(Input::Message(Incoming::Graph(g))) => probe.on_graph(&g, at),
                Step::Input(Input::Message(Incoming::Prediction(p))) => {
                    probe.on_prediction(&p, at);
                }
            }
        }
    });
    let report = probe.report();
    let json = serde_json::to_string_pretty(&report).context("encoding the report")?;
    std::fs::write(&cli.report, json)
        .with_context(|| format!("writing {}", cli.report.display()))?;
    tracing::info!(
        graphs = report.graphs,
        matched = report.relations.matched,
        predictions = report.predictions.len(),
        expected = report.expected_predictions,
        "report written to {}",
        cli.report.display()
    );
    Ok(stop)
}

//! `manigraph evaluate-demos`: the thesis's Table 12 analogue without middleware. Each
//! synthetic demonstration goes frame by frame through the same logic the nodes run
//! (detections -> `SceneGraphBuilder` -> `Predictor`), and every `/action_prediction` it
//! would publish is scored against the demonstrated action; per demonstration the majority
//! of its predictions is scored too. The detections come from the ground-truth test source
//! (`GroundTruthDetector`, noise from its YAML); optionally the hand from a hand network
//! (`--hand-config`) and the objects that have pose networks from those (`--dope-config`),
//! run on the rendered frames; the DDS pipeline publishes the same predictions
//! (tests/synthetic_pipeline.rs).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use manigraph_bridge::graph_from_message;
use manigraph_core::Schema;
use manigraph_gnn_predictor::{Predictor, PredictorConfig};
use manigraph_model::data::{SavedSequence, SequencesFile};
use manigraph_model::manifest::load_models;
use manigraph_model::metrics::{ClassificationReport, top_k};
use manigraph_model::plot;
use manigraph_msgs::{HandDetection, Header, Image, SceneGraph as SceneGraphMsg, Time};
use manigraph_perception::builder::{BuilderConfig, SceneGraphBuilder};
use manigraph_perception::dope_estimator::{DopeEstimator, DopeEstimatorConfig};
use manigraph_perception::hand::DepthImage;
use manigraph_perception::hand_backends::{
    HandBackend, HandBackendConfig, HandBoxConfig, hand_detection,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_synth::{
    ACTIONS, Bystanders, Camera, CoverDrop, CoverLift, DemoTruth, GroundTruthDetector, NoiseConfig,
    PushedObject, RenderedFrame, SceneChoice, StackedPair, demonstration_among, frame_truth,
    render_frame,
};
use rayon::prelude::*;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use super::demo_files::{
    DemoDetections, DemoGraphs, DetectionsFile, FrameDetections, GraphsFile, SavedRun,
};

#[derive(Debug, Args)]
pub struct DemoAccuracyArgs {
    /// Trained MANIAC model folder (manifest.json + weights). Given more than once: the
    /// models' mean probabilities per window (a seed ensemble; same window and labels).
    #[arg(long, default_value = "models/maniac-ours-action-w4", num_args = 1)]
    pub model: Vec<PathBuf>,
    /// The scene_graph_builder node's YAML (its `builder:` section is used).
    #[arg(long, default_value = "launch_scripts/config/builder_synthetic.yaml")]
    pub builder_config: PathBuf,
    /// The ground_truth_detections node's YAML (its `detections:` section is used).
    #[arg(
        long,
        default_value = "launch_scripts/config/ground_truth_detections.yaml"
    )]
    pub detections_config: PathBuf,
    /// First seed; demonstration k of an action uses seed + k. The held-out set starts at
    /// 1,000,000 (scripts were tuned on seeds below 1,000).
    #[arg(long, default_value_t = 1_000_000)]
    pub seed: u64,
    /// Demonstrations per action.
    #[arg(long, default_value_t = 10)]
    pub count: u64,
    /// Image size (as the pipeline's bags); frames are rendered for the occlusion counts
    /// only when the detections config sets `min_visible_pixels`.
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// A hand_box node YAML (`hand:` back-end, `box:` tail): the hand detections come from
    /// its network run on the rendered frames instead of the ground truth (objects stay
    /// ground truth unless `--dope-config` gives networks for them).
    #[arg(long)]
    pub hand_config: Option<PathBuf>,
    /// A dope_pose node YAML (`dope:`): objects of the classes it has networks for come
    /// from those networks on the rendered frames (with its depth refinement), the other
    /// objects from the ground truth.
    #[arg(long)]
    pub dope_config: Option<PathBuf>,
    /// Metrics JSON (per window and per demonstration, with every prediction).
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// Confusion matrix of the per-window predictions as PNG.
    #[arg(long)]
    pub confusion_png: Option<PathBuf>,
    /// Draw every demonstration's keyframe graphs into this folder (created), one PNG per
    /// demonstration: the keyframes in rows of six, each under the action predicted for the
    /// window it ends (green: right, red: wrong).
    #[arg(long)]
    pub plot_dir: Option<PathBuf>,
    /// Also write every demonstration's keyframe scene graphs (what the builder published;
    /// the predictor reads keyframes only) to this JSON file, for `--graphs`.
    #[arg(long, conflicts_with = "graphs")]
    pub save_graphs: Option<PathBuf>,
    /// Score the keyframe graphs of a `--save-graphs` file instead of building them: the
    /// perception (minutes per demonstration with networks) runs once, and any number of
    /// models are compared on the very same graphs in seconds. The seeds, the detections
    /// and the builder are the file's.
    #[arg(long, conflicts_with_all = ["hand_config", "dope_config", "detections"])]
    pub graphs: Option<PathBuf>,
    /// Also write every frame's detections (what the builder node receives) to this JSON
    /// file, for `--detections`.
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub save_detections: Option<PathBuf>,
    /// Build the graphs from the detections of a `--save-detections` file with
    /// `--builder-config`, instead of detecting: builder settings are compared on the very
    /// same detections in seconds. The seeds and the detections are the file's.
    #[arg(long, conflicts_with_all = ["hand_config", "dope_config"])]
    pub detections: Option<PathBuf>,
    /// Draw each demonstration's bystanders from its seed (out of the objects MANIAC's
    /// training and validation demonstrations of the action have, each with probability one
    /// half, at most four) instead of the fixed set of each action: new combinations of
    /// MANIAC's objects around the action.
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub drawn_bystanders: bool,
    /// Draw each put on top and take down demonstration's moved object and base from its
    /// seed (out of the pairs MANIAC's training and validation demonstrations of the two
    /// actions stack) instead of a cup on the big box.
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub drawn_stacked_pairs: bool,
    /// Draw each pushing demonstration's pushed object from its seed (out of the objects
    /// MANIAC's training and validation pushing demonstrations push) instead of the small box.
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub drawn_pushed_objects: bool,
    /// Draw each put on top and take down demonstration's moved object and base, and each
    /// pushing demonstration's pushed object, from its seed out of the wider catalogue lists
    /// (`VARIED_MOVED_OBJECTS`, `VARIED_BASES`, `VARIED_PUSHED_OBJECTS`): the hand also holds
    /// objects MANIAC's demonstrations of the action never hold.
    #[arg(long, conflicts_with_all = ["graphs", "detections", "drawn_stacked_pairs", "drawn_pushed_objects"])]
    pub varied_held_objects: bool,
    /// Lift each uncover demonstration's bowl up and aside before on up, so the apple comes
    /// into view past the rim while the two still touch (as MANIAC's uncovered objects do),
    /// instead of straight up. Only seen with a detections config that sets
    /// `min_visible_pixels` (otherwise the apple is in view all along).
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub sideways_cover_lifts: bool,
    /// Bring each hiding demonstration's bowl down beside the ball and slide it over, so the
    /// ball is seen touching the held bowl before it is covered (as MANIAC's hidden objects
    /// are), instead of straight down. Only seen with a detections config that sets
    /// `min_visible_pixels` (otherwise the ball stays in view under the bowl).
    #[arg(long, conflicts_with_all = ["graphs", "detections"])]
    pub sideways_cover_drops: bool,
    /// Also write the keyframe graphs as labelled sequences of the model's schema, the file
    /// a training config's `synthetic_training_sequences` reads.
    #[arg(long)]
    pub save_sequences: Option<PathBuf>,
}

/// One demonstration's outcome.
#[derive(Debug, Clone, Serialize)]
struct DemoOutcome {
    recording_id: String,
    action: String,
    seed: u64,
    keyframes: usize,
    /// Each keyframe graph in short: its nodes' classes, then its touching pairs.
    keyframe_graphs: Vec<String>,
    /// The predicted action of each published window, in order.
    predictions: Vec<String>,
    /// The most frequent prediction (ties: the later-published one wins, as a listener
    /// keeping the latest would see it); `None` without predictions.
    majority: Option<String>,
}

/// The named section of a node's YAML, strictly typed (unknown keys rejected).
pub(crate) fn section<T: DeserializeOwned + Default>(path: &Path, key: &str) -> anyhow::Result<T> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let document: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    match document.get(key) {
        None => Ok(T::default()),
        Some(value) => serde_yaml_ng::from_value(value.clone())
            .with_context(|| format!("{}: section `{key}`", path.display())),
    }
}

/// `Bowl Hand | Bowl-Hand`: the classes of a graph's nodes and its touching pairs.
fn describe(graph: &SceneGraphMsg) -> String {
    let class = |i: u32| {
        graph
            .objects
            .get(i as usize)
            .map_or("?", |o| o.class_name.as_str())
    };
    let mut nodes: Vec<&str> = graph
        .objects
        .iter()
        .map(|o| o.class_name.as_str())
        .collect();
    nodes.sort_unstable();
    let mut pairs: Vec<String> = graph
        .relations
        .iter()
        .filter(|r| r.relation_type == "touching" && r.subject < r.object)
        .map(|r| {
            let mut pair = [class(r.subject), class(r.object)];
            pair.sort_unstable();
            pair.join("-")
        })
        .collect();
    pairs.sort();
    format!("{} | {}", nodes.join(" "), pairs.join(" "))
}

fn majority(predictions: &[String]) -> Option<String> {
    let mut best: Option<(&String, usize)> = None;
    for label in predictions {
        let count = predictions.iter().filter(|p| *p == label).count();
        if best.is_none_or(|(_, c)| count >= c) {
            best = Some((label, count));
        }
    }
    best.map(|(label, _)| label.clone())
}

struct Scored {
    /// What the predictor published as its model id.
    model_id: String,
    outcome: DemoOutcome,
    /// (true label id, probabilities) of every window.
    windows: Vec<(usize, Vec<f32>)>,
    /// The keyframe each prediction followed (index into the demonstration's keyframes).
    predicted_at: Vec<usize>,
}

/// Where the detections of a run come from, in words (for its JSON).
fn detections_source(args: &DemoAccuracyArgs) -> String {
    let objects = match &args.dope_config {
        None => "ground truth + noise (test source)".to_owned(),
        Some(path) => format!(
            "the networks of {} for their classes, ground truth + noise for the others",
            path.display()
        ),
    };
    let hand = match &args.hand_config {
        None => "ground truth + noise (test source)".to_owned(),
        Some(path) => format!("the network of {}", path.display()),
    };
    let bystanders = if args.drawn_bystanders {
        "drawn from each seed"
    } else {
        "MANIAC-like"
    };
    let stacked = if args.varied_held_objects {
        "drawn from each seed, out of the varied lists"
    } else if args.drawn_stacked_pairs {
        "drawn from each seed"
    } else {
        "a cup on the big box"
    };
    let pushed = if args.varied_held_objects {
        "drawn from each seed, out of the varied list"
    } else if args.drawn_pushed_objects {
        "drawn from each seed"
    } else {
        "the small box"
    };
    let cover_lift = if args.sideways_cover_lifts {
        "up and aside"
    } else {
        "straight up"
    };
    // Named only when set, so the files written without it stay as they were.
    let cover_drop = if args.sideways_cover_drops {
        "; hiding drops: down beside the ball and slid over it"
    } else {
        ""
    };
    format!(
        "objects: {objects}; hand: {hand}; bystanders: {bystanders}; stacked pairs: {stacked}; \
         pushed object: {pushed}; uncover lifts: {cover_lift}{cover_drop}"
    )
}

/// A rendered frame as the camera driver would publish it.
pub(crate) fn rgb_image(frame: &RenderedFrame, header: &Header) -> Image {
    Image {
        header: header.clone(),
        height: frame.height,
        width: frame.width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: frame.width * 3,
        data: frame.color.clone(),
    }
}

/// The hand network of `--hand-config`, run on rendered frames.
struct HandNetwork {
    backend: HandBackend,
    tail: HandBoxConfig,
}

impl HandNetwork {
    fn load(path: &Path, runtime: &OnnxRuntime) -> anyhow::Result<Self> {
        let backend: Option<HandBackendConfig> = section(path, "hand")?;
        let backend =
            backend.with_context(|| format!("{}: no `hand:` back-end", path.display()))?;
        Ok(Self {
            backend: HandBackend::new(&backend, runtime)
                .with_context(|| format!("{}: hand network", path.display()))?,
            tail: section(path, "box")?,
        })
    }

    /// The hand detection of one rendered frame, stamped as `like`.
    fn detect(
        &mut self,
        frame: &RenderedFrame,
        camera: &Camera,
        like: &HandDetection,
    ) -> anyhow::Result<HandDetection> {
        let image = rgb_image(frame, &like.header);
        let keypoints = self.backend.keypoints(&image)?;
        let depth = DepthImage {
            data: &frame.depth_mm,
            width: frame.width as usize,
            height: frame.height as usize,
        };
        Ok(hand_detection(
            &image,
            &keypoints,
            Some(&depth),
            Some(&camera.intrinsics()),
            &self.tail,
        ))
    }
}

/// Every frame's detections of one demonstration: ground truth, or the networks of
/// `--hand-config` / `--dope-config` on the rendered frames.
fn detect_demo(
    args: &DemoAccuracyArgs,
    action: &str,
    seed: u64,
    touching_margin_m: f64,
    noise: &NoiseConfig,
    runtime: Option<&OnnxRuntime>,
) -> anyhow::Result<DemoDetections> {
    let camera = Camera::default_for(args.width, args.height);
    let choice = SceneChoice {
        bystanders: if args.drawn_bystanders {
            Bystanders::Drawn
        } else {
            Bystanders::ManiacLike
        },
        stacked_pair: if args.varied_held_objects {
            StackedPair::Varied
        } else if args.drawn_stacked_pairs {
            StackedPair::Drawn
        } else {
            StackedPair::CupOnBigBox
        },
        pushed_object: if args.varied_held_objects {
            PushedObject::Varied
        } else if args.drawn_pushed_objects {
            PushedObject::Drawn
        } else {
            PushedObject::SmallBox
        },
        cover_lift: if args.sideways_cover_lifts {
            CoverLift::Sideways
        } else {
            CoverLift::Straight
        },
        cover_drop: if args.sideways_cover_drops {
            CoverDrop::Sideways
        } else {
            CoverDrop::Straight
        },
    };
    let demo = demonstration_among(action, seed, camera, args.fps, choice)
        .with_context(|| format!("no script for action {action:?}"))?;
    let mut truth = DemoTruth::new(&demo, touching_margin_m);
    // Pixels are needed only for the occlusion counts; without a visibility threshold every
    // entity counts as seen (the hand still leaves the view: its image box is empty then).
    let unrendered = RenderedFrame {
        width: args.width,
        height: args.height,
        color: Vec::new(),
        depth_mm: Vec::new(),
        visible_pixels: vec![1; demo.entities.len()],
    };
    truth.frames = (0..demo.frame_count())
        .map(|i| {
            if noise.min_visible_pixels == 0 {
                frame_truth(&demo, i, &unrendered, touching_margin_m)
            } else {
                let rendered = render_frame(&demo.camera, &demo.entities, &demo.state(i));
                frame_truth(&demo, i, &rendered, touching_margin_m)
            }
        })
        .collect();
    let frames = truth.frames.clone();
    // Each demonstration its own noise stream, reproducible from its seed.
    let noise = NoiseConfig {
        seed: noise.seed.wrapping_add(seed),
        ..noise.clone()
    };
    let mut detector = GroundTruthDetector::new(truth, noise).context("detections config")?;
    let mut hand_network = match (&args.hand_config, runtime) {
        (Some(path), Some(runtime)) => Some(HandNetwork::load(path, runtime)?),
        _ => None,
    };
    let mut dope = match (&args.dope_config, runtime) {
        (Some(path), Some(runtime)) => {
            let settings: DopeEstimatorConfig = section(path, "dope")?;
            let classes: Vec<String> = settings
                .models
                .iter()
                .map(|m| m.class_name.clone())
                .collect();
            let estimator = DopeEstimator::new(settings, runtime)
                .with_context(|| format!("{}: DOPE networks", path.display()))?;
            Some((estimator, classes))
        }
        _ => None,
    };
    let mut detected = Vec::new();
    for frame in &frames {
        let stamp = Time::from_nanos(frame.stamp_ns);
        let Some(mut detections) = detector.process(&stamp, "camera_color_optical_frame")? else {
            continue;
        };
        let rendered = (hand_network.is_some() || dope.is_some())
            .then(|| render_frame(&demo.camera, &demo.entities, &demo.state(frame.index)));
        if let (Some(network), Some(rendered)) = (&mut hand_network, &rendered) {
            detections.hand = network.detect(rendered, &demo.camera, &detections.hand)?;
        }
        if let (Some((estimator, classes)), Some(rendered)) = (&mut dope, &rendered) {
            let image = rgb_image(rendered, &detections.hand.header);
            let depth = DepthImage {
                data: &rendered.depth_mm,
                width: rendered.width as usize,
                height: rendered.height as usize,
            };
            let found =
                estimator.process_with_depth(&image, &demo.camera.intrinsics(), Some(&depth))?;
            // The classes with networks come from them, the rest stays ground truth.
            detections
                .objects
                .objects
                .retain(|o| !classes.contains(&o.class_name));
            detections.objects.objects.extend(found.objects);
        }
        detected.push(FrameDetections {
            objects: detections.objects,
            hand: detections.hand,
        });
    }
    Ok(DemoDetections {
        recording_id: demo.recording_id,
        action: action.into(),
        seed,
        camera: demo.camera.intrinsics(),
        frames: detected,
    })
}

/// One demonstration's keyframe scene graphs: its detections, frame by frame, through the
/// builder.
fn build_demo(
    builder_config: &BuilderConfig,
    builder_config_path: &Path,
    schema: &manigraph_core::schema::Schema,
    detections: &DemoDetections,
) -> anyhow::Result<DemoGraphs> {
    let mut config = builder_config.clone();
    config.recording_id = detections.recording_id.clone();
    config.camera = Some(detections.camera);
    let mut builder = SceneGraphBuilder::new(config, schema.clone())
        .with_context(|| format!("{}: builder config", builder_config_path.display()))?;
    let mut keyframes = Vec::new();
    for frame in &detections.frames {
        let built = builder.process(&frame.objects, Some(&frame.hand));
        // The predictor reads keyframes only (its default), so they are all a replay needs.
        if built.graph.keyframe {
            keyframes.push(built.graph);
        }
    }
    Ok(DemoGraphs {
        recording_id: detections.recording_id.clone(),
        action: detections.action.clone(),
        seed: detections.seed,
        keyframes,
    })
}

/// The keyframe graphs of every demonstration as labelled sequences of `schema` (each graph
/// labelled with its demonstration's action), for training.
fn training_sequences(graphs: &GraphsFile, schema: &Schema) -> anyhow::Result<SequencesFile> {
    let sequences = graphs
        .demonstrations
        .iter()
        .map(|demo| {
            let converted = demo
                .keyframes
                .iter()
                .enumerate()
                .map(|(k, msg)| {
                    graph_from_message(msg, schema)
                        .with_context(|| format!("{}: keyframe {k}", demo.recording_id))
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            Ok(SavedSequence {
                id: demo.recording_id.clone(),
                action: demo.action.clone(),
                graphs: converted,
            })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(SequencesFile {
        format: SequencesFile::FORMAT,
        source: format!(
            "evaluate-demos, seeds {}-{}, {}, builder {}",
            graphs.seeds[0],
            graphs.seeds[1],
            graphs.detections_source,
            graphs.builder_config.display()
        ),
        object_classes: schema.objects.names().to_vec(),
        relations: schema.relations.names().to_vec(),
        sequences,
    })
}

/// Runs one demonstration's keyframe graphs through a predictor of the models in `models`
/// (each a model or an ensemble folder; together, their mean probabilities) and scores
/// every published window.
fn score_demo(models: &[PathBuf], demo: &DemoGraphs) -> anyhow::Result<Scored> {
    let mut loaded = Vec::new();
    let mut ids = Vec::new();
    for path in models {
        // Loaded per demonstration: the predictor owns its models (a tch model is not Clone).
        let (id, members) =
            load_models(path).with_context(|| format!("loading the model {}", path.display()))?;
        ids.push(id);
        loaded.extend(members);
    }
    let mut predictor = Predictor::ensemble(&PredictorConfig::default(), ids.join("+"), loaded)
        .map_err(|e| anyhow::anyhow!("{}: {e}", models_description(models)))?;
    let labels = predictor.labels().to_vec();
    let label_id = labels
        .iter()
        .position(|l| *l == demo.action)
        .with_context(|| format!("the models have no label {:?}", demo.action))?;
    let (mut predictions, mut windows, mut predicted_at) = (Vec::new(), Vec::new(), Vec::new());
    for (k, graph) in demo.keyframes.iter().enumerate() {
        if let Some(prediction) = predictor
            .process(graph)
            .map_err(|e| anyhow::anyhow!("{}: {e}", demo.recording_id))?
        {
            predictions.push(prediction.action.clone());
            windows.push((label_id, prediction.probabilities));
            predicted_at.push(k);
        }
    }
    Ok(Scored {
        model_id: predictor.model_id().to_owned(),
        outcome: DemoOutcome {
            recording_id: demo.recording_id.clone(),
            action: demo.action.clone(),
            seed: demo.seed,
            keyframes: demo.keyframes.len(),
            keyframe_graphs: demo.keyframes.iter().map(describe).collect(),
            majority: majority(&predictions),
            predictions,
        },
        windows,
        predicted_at,
    })
}

#[derive(Debug, Serialize, Deserialize)]
struct PerAction {
    action: String,
    windows: usize,
    window_accuracy: f64,
    demonstrations: usize,
    demonstration_accuracy: f64,
}

fn models_description(models: &[PathBuf]) -> String {
    models
        .iter()
        .map(|m| m.display().to_string())
        .collect::<Vec<_>>()
        .join(" + ")
}

/// Every frame's detections of every demonstration of `args` (its seeds and detections).
fn detect_all(args: &DemoAccuracyArgs, touching_margin_m: f64) -> anyhow::Result<DetectionsFile> {
    let noise: NoiseConfig = section(&args.detections_config, "detections")?;
    let runtime = if args.hand_config.is_some() || args.dope_config.is_some() {
        Some(OnnxRuntime::load(&runtime_library()).context("ONNX Runtime")?)
    } else {
        None
    };
    let jobs: Vec<(&str, u64)> = ACTIONS
        .iter()
        .flat_map(|a| (0..args.count).map(move |k| (*a, args.seed + k)))
        .collect();
    let progress = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} demonstrations ({elapsed})")
            .context("progress bar template")?,
    );
    let demonstrations: Vec<DemoDetections> = jobs
        .par_iter()
        .map(|(action, seed)| {
            let result = detect_demo(
                args,
                action,
                *seed,
                touching_margin_m,
                &noise,
                runtime.as_ref(),
            );
            progress.inc(1);
            result
        })
        .collect::<anyhow::Result<_>>()?;
    progress.finish_and_clear();
    Ok(DetectionsFile {
        format: DetectionsFile::FORMAT,
        detections_source: detections_source(args),
        detections_config: args.detections_config.clone(),
        seeds: [args.seed, args.seed + args.count - 1],
        demonstrations,
    })
}

/// The keyframe graphs of every demonstration: `--graphs`, or the detections (detected
/// now, or those of `--detections`) through the builder of `--builder-config`.
fn demo_graphs(
    args: &DemoAccuracyArgs,
    schema: &manigraph_core::schema::Schema,
) -> anyhow::Result<GraphsFile> {
    if let Some(path) = &args.graphs {
        return GraphsFile::load(path);
    }
    let builder_config: BuilderConfig = section(&args.builder_config, "builder")?;
    let detections = match &args.detections {
        Some(path) => DetectionsFile::load(path)?,
        None => detect_all(args, builder_config.touching_margin_m)?,
    };
    if let Some(path) = &args.save_detections {
        detections.save(path)?;
    }
    let demonstrations: Vec<DemoGraphs> = detections
        .demonstrations
        .par_iter()
        .map(|demo| build_demo(&builder_config, &args.builder_config, schema, demo))
        .collect::<anyhow::Result<_>>()?;
    Ok(GraphsFile {
        format: GraphsFile::FORMAT,
        detections_source: detections.detections_source,
        builder_config: args.builder_config.clone(),
        detections_config: detections.detections_config,
        seeds: detections.seeds,
        demonstrations,
    })
}

pub fn run_demo_accuracy(args: &DemoAccuracyArgs) -> anyhow::Result<()> {
    if args.count == 0 || args.width == 0 || args.height == 0 || args.fps <= 0.0 {
        bail!("--count, --width, --height and --fps must be positive");
    }
    let first = args.model.first().context("--model: none given")?;
    let (_, first_models) =
        load_models(first).with_context(|| format!("loading the model {}", first.display()))?;
    let model = &first_models[0];
    let graphs = demo_graphs(args, &model.manifest.schema)?;
    if let Some(path) = &args.save_graphs {
        graphs.save(path)?;
    }
    if let Some(path) = &args.save_sequences {
        training_sequences(&graphs, &model.manifest.schema)?.save(path)?;
    }
    let scored: Vec<Scored> = graphs
        .demonstrations
        .par_iter()
        .map(|demo| score_demo(&args.model, demo))
        .collect::<anyhow::Result<_>>()?;

    let labels = model.manifest.labels.clone();
    let (truth, scores): (Vec<usize>, Vec<Vec<f32>>) = scored
        .iter()
        .flat_map(|s| s.windows.iter().cloned())
        .unzip();
    if truth.is_empty() {
        bail!("no demonstration produced a prediction (too few keyframes for the window)");
    }
    let report = ClassificationReport::compute(&truth, &scores, &labels);
    let mut per_action = Vec::new();
    for action in ACTIONS {
        let of_action: Vec<&Scored> = scored
            .iter()
            .filter(|s| s.outcome.action == action)
            .collect();
        let windows: usize = of_action.iter().map(|s| s.windows.len()).sum();
        let right: usize = of_action
            .iter()
            .flat_map(|s| &s.windows)
            .filter(|(t, p)| top_k(p, 1).first() == Some(t))
            .count();
        let demos_right = of_action
            .iter()
            .filter(|s| s.outcome.majority.as_deref() == Some(action))
            .count();
        per_action.push(PerAction {
            action: action.into(),
            windows,
            window_accuracy: right as f64 / windows.max(1) as f64,
            demonstrations: of_action.len(),
            demonstration_accuracy: demos_right as f64 / of_action.len().max(1) as f64,
        });
    }
    let demos_right = scored
        .iter()
        .filter(|s| s.outcome.majority.as_deref() == Some(s.outcome.action.as_str()))
        .count();
    let demonstration_accuracy = demos_right as f64 / scored.len() as f64;
    let mut table = comfy_table::Table::new();
    table.set_header(vec![
        "action",
        "windows",
        "window acc",
        "demos",
        "demo acc (majority)",
    ]);
    for row in &per_action {
        table.add_row(vec![
            row.action.clone(),
            row.windows.to_string(),
            format!("{:.3}", row.window_accuracy),
            row.demonstrations.to_string(),
            format!("{:.3}", row.demonstration_accuracy),
        ]);
    }
    table.add_row(vec![
        "all".to_string(),
        report.n_samples.to_string(),
        format!("{:.3}", report.accuracy),
        scored.len().to_string(),
        format!("{demonstration_accuracy:.3}"),
    ]);
    println!("{table}");
    if let Some(path) = &args.json {
        let json = serde_json::json!({
            "model": args.model,
            "model_id": scored.first().map(|s| s.model_id.clone()),
            "builder_config": graphs.builder_config,
            "detections_config": graphs.detections_config,
            "detections_source": graphs.detections_source,
            "graphs": args.graphs,
            "detections": args.detections,
            "seeds": graphs.seeds,
            "accuracy": report.accuracy,
            "demonstration_accuracy": demonstration_accuracy,
            "per_action": per_action,
            "windows": report,
            "demonstrations": scored.iter().map(|s| &s.outcome).collect::<Vec<_>>(),
        });
        std::fs::write(path, serde_json::to_string_pretty(&json)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(dir) = &args.plot_dir {
        plot_demonstrations(dir, &graphs.demonstrations, &scored, &model.manifest.schema)?;
    }
    if let Some(path) = &args.confusion_png {
        plot::confusion_matrix(
            path,
            "synthetic demonstrations: action per window",
            &labels,
            &report.confusion,
        )
        .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// One PNG per demonstration: its keyframe graphs, each under the prediction published
/// after it (`--plot-dir`).
fn plot_demonstrations(
    dir: &Path,
    demonstrations: &[DemoGraphs],
    scored: &[Scored],
    schema: &manigraph_core::Schema,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let drawn = super::plot_graph::drawn_relations(schema, &[])?;
    for (demo, score) in demonstrations.iter().zip(scored) {
        let graphs = demo
            .keyframes
            .iter()
            .map(|msg| manigraph_bridge::graph_from_message(msg, schema))
            .collect::<Result<Vec<_>, _>>()
            .with_context(|| format!("{}: keyframe graphs", demo.recording_id))?;
        let Some(first) = graphs.first() else {
            continue;
        };
        let start = first.last_frame().unwrap_or_default();
        let headers: Vec<String> = graphs
            .iter()
            .enumerate()
            .map(|(k, g)| {
                let seconds = (g.last_frame().unwrap_or_default() - start) as f64 / 1e9;
                format!("keyframe {k}: {seconds:.2} s")
            })
            .collect();
        let mut captions = vec![(String::new(), plotters::style::BLACK); graphs.len()];
        for (&k, action) in score.predicted_at.iter().zip(&score.outcome.predictions) {
            let colour = if *action == demo.action {
                plotters::style::RGBColor(20, 140, 60)
            } else {
                plotters::style::RGBColor(200, 30, 30)
            };
            captions[k] = (format!("predicted: {action}"), colour);
        }
        let refs: Vec<&manigraph_core::SceneGraph> = graphs.iter().collect();
        let window = manigraph_core::window::concat_window(&refs, schema.temporal_relation);
        let title = format!(
            "{} ({}), {} keyframes",
            demo.recording_id,
            demo.action,
            graphs.len()
        );
        let picture = plot::GraphPicture {
            title: &title,
            drawn: &drawn,
            step_headers: &headers,
            step_captions: &captions,
            columns: 6,
        };
        let path = dir.join(format!("{}.png", demo.recording_id));
        plot::scene_graph_png(&path, &window, schema, &picture)
            .with_context(|| format!("drawing {}", path.display()))?;
    }
    tracing::info!(dir = %dir.display(), demonstrations = demonstrations.len(), "keyframe graphs drawn");
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_majority_breaks_ties_towards_the_latest() {
        let p = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert_eq!(majority(&p(&["a", "b", "b"])), Some("b".into()));
        assert_eq!(majority(&p(&["a", "b"])), Some("b".into()));
        assert_eq!(majority(&p(&["a", "a", "b"])), Some("a".into()));
        assert_eq!(majority(&[]), None);
    }
}

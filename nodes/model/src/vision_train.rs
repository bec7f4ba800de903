//! Training a DOPE-contract network for one catalogue object on domain-randomised
//! synthetic images (`manigraph_synth::training`): weighted MSE on the belief maps (peaks
//! count more than the empty background) plus MSE on the affinity fields, Adam, the
//! checkpoint with the lowest validation loss. Saved: weights, the ONNX export, a manifest,
//! the log (CSV) and the curve (PNG).

use std::path::{Path, PathBuf};
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use manigraph_perception::dope::{DopeConfig, render_maps};
use manigraph_perception::geometry::OrientedBox;
use manigraph_synth::{
    SceneOptions, hand_training_sample, object_model, symmetric_equivalents, training_sample_with,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig, VarStore};
use tch::{Device, Kind, Tensor};

use crate::config::LrSchedule;
use crate::error::{ModelError, Result};
use crate::manifest::sha256_file;
use crate::plot::{Series, training_curves};
use crate::train::SplitMix64;
use crate::vision::{MapNet, MapNetConfig, normalise_openpose, normalise_rgb};

pub const VISION_MANIFEST_FORMAT: &str = "manigraph-dope-model/1";

/// `manigraph vision train-dope` configuration (YAML; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DopeTrainConfig {
    /// Catalogue object (`manigraph_synth::OBJECT_MODELS`).
    pub object: String,
    pub width: u32,
    pub height: u32,
    pub train_samples: u64,
    pub validation_samples: u64,
    /// Training images use seeds `train_seed..`, validation `validation_seed..`; evaluation
    /// uses others again (never overlapping).
    pub train_seed: u64,
    pub validation_seed: u64,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Weight of belief-map pixels near a peak (1 + weight x target).
    pub peak_weight: f64,
    pub affinity_weight: f64,
    /// Score each image against the best of its object's symmetric labellings (a uniformly
    /// coloured cuboid looks the same turned by 90 or 180 degrees): without it, images near
    /// the end of the canonical yaw range teach contradicting corner labels.
    pub symmetric_loss: bool,
    /// Stacked objects and the articulated hand in the images (off: the first scenes).
    pub scenes: SceneOptions,
    pub seed: u64,
    pub network: MapNetConfig,
    /// Learning rate over the epochs (constant: the first networks).
    pub lr_schedule: LrSchedule,
    /// Start from this trained network's weights (a model folder of the same object, input
    /// size and network) instead of a random initialisation: more epochs on new images for
    /// a network that was still improving.
    pub init_from: Option<PathBuf>,
}

impl Default for DopeTrainConfig {
    fn default() -> Self {
        Self {
            object: "small_box".into(),
            width: 256,
            height: 192,
            train_samples: 2000,
            validation_samples: 200,
            train_seed: 0,
            validation_seed: 1_000_000,
            epochs: 12,
            batch_size: 16,
            learning_rate: 1e-3,
            peak_weight: 20.0,
            affinity_weight: 1.0,
            symmetric_loss: false,
            scenes: SceneOptions::default(),
            seed: 0,
            network: MapNetConfig::dope_small(),
            lr_schedule: LrSchedule::Constant,
            init_from: None,
        }
    }
}

impl DopeTrainConfig {
    /// Reads a YAML file (unknown keys rejected, errors name the file).
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        read_yaml(path)
    }
}

/// A typed YAML file; unknown keys and wrong types are errors naming the file.
fn read_yaml<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
    serde_yaml_ng::from_str(&text).map_err(|e| ModelError::Config {
        path: path.to_owned(),
        message: e.to_string(),
    })
}

/// One epoch of a map network's training log.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MapEpochLog {
    pub epoch: usize,
    pub train_loss: f64,
    pub validation_loss: f64,
    pub seconds: f64,
}

/// What training wrote, for the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DopeManifest {
    pub format: String,
    pub object: String,
    /// DOPE's unit.
    pub dimensions_cm: [f64; 3],
    pub input_width: u32,
    pub input_height: u32,
    pub normalisation: String,
    pub training: DopeTrainConfig,
    /// The network training started from (`init_from`): its weights' digest and how it was
    /// trained, so the chain stays reproducible.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initialised_from: Option<InitialWeights>,
    #[serde(flatten)]
    pub trained: TrainedMapNetwork,
}

impl DopeManifest {
    /// Reads `manifest.json` of the model folder `dir` (errors name the file).
    pub fn load(dir: &Path) -> Result<Self> {
        let path = dir.join("manifest.json");
        let text = std::fs::read_to_string(&path).map_err(|e| ModelError::io(&path, e))?;
        serde_json::from_str(&text).map_err(|e| ModelError::Manifest {
            path,
            message: e.to_string(),
        })
    }
}

/// The starting point of a continued training.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct InitialWeights {
    pub model: PathBuf,
    pub weights_sha256: String,
    pub training: Box<DopeTrainConfig>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initialised_from: Option<Box<InitialWeights>>,
}

/// Checks that the model folder `dir` holds a network `config` can continue from.
fn initial_weights(dir: &Path, config: &DopeTrainConfig) -> Result<(InitialWeights, PathBuf)> {
    let manifest = DopeManifest::load(dir)?;
    let mismatch = if manifest.object != config.object {
        Some(format!(
            "object {:?}, not {:?}",
            manifest.object, config.object
        ))
    } else if (manifest.input_width, manifest.input_height) != (config.width, config.height) {
        Some(format!(
            "input {}x{}, not {}x{}",
            manifest.input_width, manifest.input_height, config.width, config.height
        ))
    } else if manifest.trained.network != config.network {
        Some("another network layout".to_owned())
    } else {
        None
    };
    if let Some(why) = mismatch {
        return Err(ModelError::Invalid(format!(
            "init_from {}: {why}",
            dir.display()
        )));
    }
    let weights = dir.join(&manifest.trained.weights_file);
    Ok((
        InitialWeights {
            model: dir.to_owned(),
            weights_sha256: sha256_file(&weights)?,
            training: Box::new(manifest.training),
            initialised_from: manifest.initialised_from.map(Box::new),
        },
        weights,
    ))
}

/// What every trained map network's manifest records (flattened into it).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct TrainedMapNetwork {
    pub outputs: Vec<(String, i64)>,
    pub stride: i64,
    pub network: MapNetConfig,
    pub parameters: i64,
    pub best_epoch: usize,
    pub validation_loss: f64,
    pub onnx_file: String,
    pub onnx_sha256: String,
    pub weights_file: String,
}

/// Images (normalised CHW) and targets (9 + 16 maps per labelling) of a seed range,
/// rendered in parallel.
struct Samples {
    images: Tensor,
    /// `[n, labellings, 25, h, w]`: one labelling, or every symmetric one.
    targets: Tensor,
}

fn render_samples(
    config: &DopeTrainConfig,
    labellings: usize,
    first_seed: u64,
    count: u64,
    progress: &ProgressBar,
) -> Result<Samples> {
    let (w, h) = (config.width as usize, config.height as usize);
    let stride = config.network.stride() as usize;
    let (mh, mw) = (h / stride, w / stride);
    let post = DopeConfig {
        stride: stride as f64,
        ..DopeConfig::default()
    };
    let rendered: Vec<Option<(Vec<f32>, Vec<f32>)>> = (first_seed..first_seed + count)
        .into_par_iter()
        .map(|seed| {
            let sample = training_sample_with(
                &config.object,
                seed,
                config.width,
                config.height,
                &config.scenes,
            )?;
            let image = normalise_rgb(&sample.frame.color, w, h);
            let mut maps = Vec::with_capacity(labellings * 25 * mh * mw);
            for labelled in symmetric_equivalents(&sample.object)
                .into_iter()
                .cycle()
                .take(labellings)
            {
                let (beliefs, affinities) = if sample.visible_pixels >= 20 {
                    render_maps(&[labelled], &sample.camera.intrinsics(), mh, mw, &post)
                } else {
                    (vec![0.0; 9 * mh * mw], vec![0.0; 16 * mh * mw])
                };
                maps.extend(beliefs);
                maps.extend(affinities);
            }
            progress.inc(1);
            Some((image, maps))
        })
        .collect();
    let mut images = Vec::with_capacity(count as usize * 3 * w * h);
    let mut targets = Vec::with_capacity(count as usize * labellings * 25 * mh * mw);
    for (image, target) in rendered.into_iter().flatten() {
        images.extend(image);
        targets.extend(target);
    }
    let n = (images.len() / (3 * w * h)) as i64;
    if n == 0 {
        return Err(ModelError::Invalid(format!(
            "unknown object {:?}",
            config.object
        )));
    }
    Ok(Samples {
        images: Tensor::from_slice(&images).view([n, 3, h as i64, w as i64]),
        targets: Tensor::from_slice(&targets).view([
            n,
            labellings as i64,
            25,
            mh as i64,
            mw as i64,
        ]),
    })
}

/// Per-image loss against one labelling's maps `[batch, 25, h, w]`.
fn image_losses(outputs: &[Tensor], targets: &Tensor, config: &DopeTrainConfig) -> Tensor {
    let beliefs = targets.narrow(1, 0, 9);
    let affinities = targets.narrow(1, 9, 16);
    let weight = beliefs.shallow_clone() * config.peak_weight + 1.0;
    let dims: &[i64] = &[1, 2, 3];
    let belief_loss =
        ((&outputs[0] - &beliefs).square() * weight).mean_dim(dims, false, Kind::Float);
    let affinity_loss = (&outputs[1] - &affinities)
        .square()
        .mean_dim(dims, false, Kind::Float);
    belief_loss + affinity_loss * config.affinity_weight
}

/// Mean over the batch of each image's loss against its best labelling
/// (`targets`: `[batch, labellings, 25, h, w]`).
fn loss(outputs: &[Tensor], targets: &Tensor, config: &DopeTrainConfig) -> Tensor {
    let labellings = targets.size()[1];
    let per_labelling: Vec<Tensor> = (0..labellings)
        .map(|j| image_losses(outputs, &targets.select(1, j), config))
        .collect();
    Tensor::stack(&per_labelling, 1)
        .min_dim(1, false)
        .0
        .mean(Kind::Float)
}

/// The best checkpoint so far: validation loss, epoch, a copy of every variable.
type Best = (f64, usize, Vec<(String, Tensor)>);

/// Trains and writes the model folder `out`.
pub fn train_dope(
    config: &DopeTrainConfig,
    out: &Path,
) -> Result<(DopeManifest, Vec<MapEpochLog>)> {
    let spec = object_model(&config.object).ok_or_else(|| {
        ModelError::Invalid(format!("unknown catalogue object {:?}", config.object))
    })?;
    if config
        .network
        .heads
        .iter()
        .map(|(_, c)| *c)
        .collect::<Vec<_>>()
        != [9, 16]
    {
        return Err(ModelError::Invalid(
            "a DOPE network needs heads of 9 and 16 channels".into(),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| ModelError::io(out, e))?;
    tch::manual_seed(config.seed as i64);
    let progress = rendering_progress(config.train_samples + config.validation_samples)?;
    let labellings = if config.symmetric_loss {
        symmetric_equivalents(&OrientedBox {
            center: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
            size: spec.size,
        })
        .len()
    } else {
        1
    };
    let train = render_samples(
        config,
        labellings,
        config.train_seed,
        config.train_samples,
        &progress,
    )?;
    let validation = render_samples(
        config,
        labellings,
        config.validation_seed,
        config.validation_samples,
        &progress,
    )?;
    progress.finish();

    let initial = config
        .init_from
        .as_deref()
        .map(|dir| initial_weights(dir, config))
        .transpose()?;
    let schedule = Schedule {
        epochs: config.epochs,
        batch_size: config.batch_size,
        learning_rate: config.learning_rate,
        lr_schedule: config.lr_schedule,
        seed: config.seed,
    };
    let naming = Naming {
        name: format!("dope_{}", config.object),
        doc: format!(
            "DOPE-contract network for {:?} trained on manigraph synthetic images",
            config.object
        ),
        title: format!("DOPE-contract network, {}", config.object),
    };
    let (trained, history) = train_map_network(
        &config.network,
        initial.as_ref().map(|(_, weights)| weights.as_path()),
        out,
        (&train, &validation),
        &schedule,
        |outputs, targets| loss(outputs, targets, config),
        &naming,
    )?;
    let manifest = DopeManifest {
        format: VISION_MANIFEST_FORMAT.into(),
        object: config.object.clone(),
        dimensions_cm: spec.size.map(|s| s * 100.0),
        input_width: config.width,
        input_height: config.height,
        normalisation:
            "rgb / 255, ImageNet mean (0.485, 0.456, 0.406) and std (0.229, 0.224, 0.225), NCHW"
                .into(),
        training: config.clone(),
        initialised_from: initial.map(|(weights, _)| weights),
        trained,
    };
    write_manifest(out, &manifest)?;
    Ok((manifest, history))
}

pub const HAND_MANIFEST_FORMAT: &str = "manigraph-openpose-hand-model/1";

/// `manigraph vision train-hand` configuration (YAML; unknown keys rejected): an
/// OpenPose-contract hand keypoint network (22 heatmaps at stride 8 over a letterboxed
/// square input) on images of the generator's articulated hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandTrainConfig {
    /// Side of the square input (OpenPose: 368). Images are rendered at this width and 3/4
    /// of it high (a 4:3 camera) and letterboxed, as `hand_box` letterboxes camera images.
    pub input_size: usize,
    pub train_samples: u64,
    pub validation_samples: u64,
    pub train_seed: u64,
    pub validation_seed: u64,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Weight of keypoint-heatmap pixels near a peak (1 + weight x target).
    pub peak_weight: f64,
    pub seed: u64,
    pub network: MapNetConfig,
}

impl Default for HandTrainConfig {
    fn default() -> Self {
        Self {
            input_size: 368,
            train_samples: 3000,
            validation_samples: 200,
            train_seed: 0,
            validation_seed: 1_000_000,
            epochs: 12,
            batch_size: 16,
            learning_rate: 1e-3,
            peak_weight: 20.0,
            seed: 0,
            network: MapNetConfig::openpose_hand_small(),
        }
    }
}

impl HandTrainConfig {
    /// Reads a YAML file (unknown keys rejected, errors name the file).
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        read_yaml(path)
    }

    /// Rendered image size `(width, height)` and the letterbox's top padding (rows).
    pub fn render_size(&self) -> (u32, u32, usize) {
        let side = self.input_size;
        let height = side * 3 / 4;
        (side as u32, height as u32, (side - height) / 2)
    }
}

/// What hand training wrote, for the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct HandManifest {
    pub format: String,
    pub input_size: usize,
    pub preprocessing: String,
    pub keypoint_layout: String,
    pub training: HandTrainConfig,
    #[serde(flatten)]
    pub trained: TrainedMapNetwork,
}

/// OpenPose-layout training targets: a Gaussian (sigma one cell) per labelled keypoint,
/// the background channel 1 - the largest keypoint value (OpenPose's convention).
pub fn hand_heatmap_targets(
    keypoints: &[Option<[f64; 2]>],
    height: usize,
    width: usize,
    stride: f64,
) -> Vec<f32> {
    let plane = height * width;
    let mut maps = vec![0.0f32; 22 * plane];
    for (k, point) in keypoints.iter().enumerate().take(21) {
        let Some([x, y]) = point else { continue };
        for r in 0..height {
            for c in 0..width {
                let (cx, cy) = ((c as f64 + 0.5) * stride, (r as f64 + 0.5) * stride);
                let d2 = ((cx - x).powi(2) + (cy - y).powi(2)) / (stride * stride);
                maps[k * plane + r * width + c] = (-d2 / 2.0).exp() as f32;
            }
        }
    }
    for i in 0..plane {
        let peak = (0..21).map(|k| maps[k * plane + i]).fold(0.0f32, f32::max);
        maps[21 * plane + i] = 1.0 - peak;
    }
    maps
}

fn render_hand_samples(
    config: &HandTrainConfig,
    first_seed: u64,
    count: u64,
    progress: &ProgressBar,
) -> Samples {
    let side = config.input_size;
    let (width, height, pad) = config.render_size();
    let stride = config.network.stride() as usize;
    let cells = side / stride;
    let rendered: Vec<(Vec<f32>, Vec<f32>)> = (first_seed..first_seed + count)
        .into_par_iter()
        .map(|seed| {
            let sample = hand_training_sample(seed, width, height);
            let mut letterboxed = vec![0u8; side * side * 3];
            letterboxed[pad * side * 3..(pad + height as usize) * side * 3]
                .copy_from_slice(&sample.frame.color);
            let image = normalise_openpose(&letterboxed, side, side);
            let keypoints: Vec<Option<[f64; 2]>> = sample
                .keypoints
                .iter()
                .map(|p| p.map(|[x, y]| [x, y + pad as f64]))
                .collect();
            let maps = hand_heatmap_targets(&keypoints, cells, cells, stride as f64);
            progress.inc(1);
            (image, maps)
        })
        .collect();
    let n = rendered.len() as i64;
    let (mut images, mut targets) = (Vec::new(), Vec::new());
    for (image, maps) in rendered {
        images.extend(image);
        targets.extend(maps);
    }
    let (side, cells) = (side as i64, cells as i64);
    Samples {
        images: Tensor::from_slice(&images).view([n, 3, side, side]),
        targets: Tensor::from_slice(&targets).view([n, 22, cells, cells]),
    }
}

/// Weighted MSE over the heatmaps: keypoint pixels near a peak weigh 1 + `peak_weight`
/// x target, the background channel 1.
fn hand_loss(outputs: &[Tensor], targets: &Tensor, peak_weight: f64) -> Tensor {
    let keypoints = targets.narrow(1, 0, 21);
    let weight = Tensor::cat(
        &[
            keypoints * peak_weight + 1.0,
            targets.narrow(1, 21, 1).ones_like(),
        ],
        1,
    );
    ((&outputs[0] - targets).square() * weight).mean(Kind::Float)
}

/// Trains the hand keypoint network and writes the model folder `out`.
pub fn train_hand(
    config: &HandTrainConfig,
    out: &Path,
) -> Result<(HandManifest, Vec<MapEpochLog>)> {
    if config
        .network
        .heads
        .iter()
        .map(|(_, c)| *c)
        .collect::<Vec<_>>()
        != [22]
    {
        return Err(ModelError::Invalid(
            "an OpenPose-contract hand network needs one head of 22 channels".into(),
        ));
    }
    let stride = config.network.stride() as usize;
    if stride == 0 || !config.input_size.is_multiple_of(stride) || config.input_size < 4 * stride {
        return Err(ModelError::Invalid(format!(
            "input_size {} must be a multiple of the stride {stride}",
            config.input_size
        )));
    }
    std::fs::create_dir_all(out).map_err(|e| ModelError::io(out, e))?;
    tch::manual_seed(config.seed as i64);
    let progress = rendering_progress(config.train_samples + config.validation_samples)?;
    let train = render_hand_samples(config, config.train_seed, config.train_samples, &progress);
    let validation = render_hand_samples(
        config,
        config.validation_seed,
        config.validation_samples,
        &progress,
    );
    progress.finish();
    let schedule = Schedule {
        epochs: config.epochs,
        batch_size: config.batch_size,
        learning_rate: config.learning_rate,
        lr_schedule: LrSchedule::Constant,
        seed: config.seed,
    };
    let naming = Naming {
        name: "openpose_hand".into(),
        doc: "OpenPose-contract hand keypoint network trained on manigraph synthetic images".into(),
        title: "OpenPose-contract hand network".into(),
    };
    let (trained, history) = train_map_network(
        &config.network,
        None,
        out,
        (&train, &validation),
        &schedule,
        |outputs, targets| hand_loss(outputs, targets, config.peak_weight),
        &naming,
    )?;
    let manifest = HandManifest {
        format: HAND_MANIFEST_FORMAT.into(),
        input_size: config.input_size,
        preprocessing: "the image letterboxed into a centred square, BGR planes, x / 256 - 0.5"
            .into(),
        keypoint_layout: "OpenPose hand: 0 wrist, 1-4 thumb, 5-8 index, 9-12 middle, 13-16 ring, 17-20 little finger (base to tip), 21 background".into(),
        training: config.clone(),
        trained,
    };
    write_manifest(out, &manifest)?;
    Ok((manifest, history))
}

fn progress_style() -> Result<ProgressStyle> {
    ProgressStyle::with_template("{msg:24} {bar:30} {pos}/{len} ({elapsed}, eta {eta})")
        .map_err(|e| ModelError::Invalid(e.to_string()))
}

/// The bar of the image rendering before training.
fn rendering_progress(images: u64) -> Result<ProgressBar> {
    let progress = ProgressBar::new(images).with_style(progress_style()?);
    progress.set_message("rendering images");
    Ok(progress)
}

/// How a trained network is named in its ONNX file and its training curve.
struct Naming {
    name: String,
    doc: String,
    title: String,
}

/// Builds the network, fits it ([`fit`]) and writes its files ([`save_network`]).
fn train_map_network(
    network: &MapNetConfig,
    initial_weights: Option<&Path>,
    out: &Path,
    (train, validation): (&Samples, &Samples),
    schedule: &Schedule,
    loss: impl Fn(&[Tensor], &Tensor) -> Tensor,
    naming: &Naming,
) -> Result<(TrainedMapNetwork, Vec<MapEpochLog>)> {
    let mut vs = VarStore::new(Device::Cpu);
    let net = MapNet::new(&vs.root(), network);
    if let Some(weights) = initial_weights {
        vs.load(weights)?;
    }
    let (history, best_epoch, validation_loss) = fit(&vs, &net, train, validation, schedule, loss)?;
    let saved = save_network(&vs, &net, out, naming, &history)?;
    Ok((
        TrainedMapNetwork {
            outputs: network.heads.clone(),
            stride: network.stride(),
            network: network.clone(),
            parameters: saved.parameters,
            best_epoch,
            validation_loss,
            onnx_file: saved.onnx_file,
            onnx_sha256: saved.onnx_sha256,
            weights_file: saved.weights_file,
        },
        history,
    ))
}

/// Optimiser settings shared by the map networks.
struct Schedule {
    epochs: usize,
    batch_size: usize,
    learning_rate: f64,
    lr_schedule: LrSchedule,
    seed: u64,
}

/// Adam over shuffled batches, validation after every epoch, the variables restored to the
/// epoch with the lowest validation loss. Returns the log, the best epoch and its loss.
fn fit(
    vs: &VarStore,
    net: &MapNet,
    train: &Samples,
    validation: &Samples,
    schedule: &Schedule,
    loss: impl Fn(&[Tensor], &Tensor) -> Tensor,
) -> Result<(Vec<MapEpochLog>, usize, f64)> {
    let mut optimizer = nn::Adam::default().build(vs, schedule.learning_rate)?;
    let n = train.images.size()[0];
    let batch = schedule.batch_size.max(1) as i64;
    let mut order: Vec<i64> = (0..n).collect();
    let mut shuffler = SplitMix64::new(schedule.seed);
    let mut history = Vec::new();
    let mut best: Option<Best> = None;
    let epochs = ProgressBar::new((schedule.epochs as u64) * (n as u64).div_ceil(batch as u64))
        .with_style(progress_style()?);
    epochs.set_message("training");
    for epoch in 1..=schedule.epochs {
        let started = Instant::now();
        optimizer.set_lr(
            schedule
                .lr_schedule
                .rate(schedule.learning_rate, epoch, schedule.epochs),
        );
        shuffler.shuffle(&mut order);
        let (mut total, mut batches) = (0.0f64, 0.0f64);
        for chunk in order.chunks(batch as usize) {
            let index = Tensor::from_slice(chunk);
            let images = train.images.index_select(0, &index);
            let targets = train.targets.index_select(0, &index);
            let outputs = net.forward(&images);
            let l = loss(&outputs, &targets);
            optimizer.backward_step(&l);
            total += l.double_value(&[]);
            batches += 1.0;
            epochs.inc(1);
        }
        let validation_loss = tch::no_grad(|| {
            let mut sum = 0.0;
            let mut count = 0.0;
            let m = validation.images.size()[0];
            let mut start = 0;
            while start < m {
                let len = batch.min(m - start);
                let outputs = net.forward(&validation.images.narrow(0, start, len));
                sum += loss(&outputs, &validation.targets.narrow(0, start, len)).double_value(&[])
                    * len as f64;
                count += len as f64;
                start += len;
            }
            sum / count.max(1.0)
        });
        let log = MapEpochLog {
            epoch,
            train_loss: total / batches.max(1.0),
            validation_loss,
            seconds: started.elapsed().as_secs_f64(),
        };
        // Through tracing (visible without a terminal too), above the bar.
        epochs.suspend(|| {
            tracing::info!(
                "epoch {epoch}: train loss {:.5}, validation loss {:.5} ({:.0} s)",
                log.train_loss,
                log.validation_loss,
                log.seconds
            );
        });
        if best.as_ref().is_none_or(|(b, _, _)| validation_loss < *b) {
            let weights = vs
                .variables()
                .into_iter()
                .map(|(name, t)| (name, t.detach().copy()))
                .collect();
            best = Some((validation_loss, epoch, weights));
        }
        history.push(log);
    }
    epochs.finish();
    let Some((validation_loss, best_epoch, weights)) = best else {
        return Err(ModelError::Invalid("no epochs".into()));
    };
    tch::no_grad(|| {
        let mut variables = vs.variables();
        for (name, value) in &weights {
            if let Some(v) = variables.get_mut(name) {
                v.copy_(value);
            }
        }
    });
    Ok((history, best_epoch, validation_loss))
}

/// Files a trained map network leaves besides its manifest.
struct SavedNetwork {
    parameters: i64,
    onnx_file: String,
    onnx_sha256: String,
    weights_file: String,
}

/// Writes the weights, the ONNX export, the log (CSV) and the curve (PNG) into `out`.
fn save_network(
    vs: &VarStore,
    net: &MapNet,
    out: &Path,
    naming: &Naming,
    history: &[MapEpochLog],
) -> Result<SavedNetwork> {
    let weights_file = "weights.safetensors";
    vs.save(out.join(weights_file))?;
    let onnx_file = "model.onnx";
    let onnx_path = out.join(onnx_file);
    net.to_onnx(&naming.name, &naming.doc)
        .and_then(|m| m.save(&onnx_path))
        .map_err(|e| ModelError::Invalid(e.to_string()))?;
    let parameters = vs.variables().values().map(|t| t.numel() as i64).sum();
    let mut csv = String::from("epoch,train_loss,validation_loss,seconds\n");
    for h in history {
        csv.push_str(&format!(
            "{},{:.6},{:.6},{:.1}\n",
            h.epoch, h.train_loss, h.validation_loss, h.seconds
        ));
    }
    let csv_path = out.join("training_log.csv");
    std::fs::write(&csv_path, csv).map_err(|e| ModelError::io(&csv_path, e))?;
    let train_losses: Vec<f64> = history.iter().map(|h| h.train_loss).collect();
    let validation_losses: Vec<f64> = history.iter().map(|h| h.validation_loss).collect();
    training_curves(
        &out.join("training_curve.png"),
        &naming.title,
        &[
            Series {
                name: "train loss",
                values: &train_losses,
            },
            Series {
                name: "validation loss",
                values: &validation_losses,
            },
        ],
        &[],
    )?;
    Ok(SavedNetwork {
        parameters,
        onnx_sha256: sha256_file(&onnx_path)?,
        onnx_file: onnx_file.into(),
        weights_file: weights_file.into(),
    })
}

fn write_manifest(out: &Path, manifest: &impl Serialize) -> Result<()> {
    let manifest_path = out.join("manifest.json");
    let text =
        serde_json::to_string_pretty(manifest).map_err(|e| ModelError::Invalid(e.to_string()))?;
    std::fs::write(&manifest_path, text).map_err(|e| ModelError::io(&manifest_path, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn continued_training_checks_the_starting_network() {
        let knife = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/dope-knife");
        let config = DopeTrainConfig {
            object: "knife".into(),
            init_from: Some(knife.clone()),
            ..DopeTrainConfig::default()
        };
        let (initial, weights) = initial_weights(&knife, &config).expect("the knife network");
        assert!(weights.ends_with("weights.safetensors"));
        assert_eq!(initial.weights_sha256.len(), 64);
        assert_eq!(initial.training.object, "knife");
        // Another object, or another input size: refused, naming the folder and why.
        let cup = DopeTrainConfig {
            object: "cup".into(),
            ..config.clone()
        };
        let error = initial_weights(&knife, &cup)
            .expect_err("a knife is no cup")
            .to_string();
        assert!(
            error.contains("dope-knife") && error.contains("\"cup\""),
            "{error}"
        );
        let small = DopeTrainConfig {
            width: 128,
            ..config
        };
        let error = initial_weights(&knife, &small)
            .expect_err("other size")
            .to_string();
        assert!(error.contains("input 256x192"), "{error}");
    }

    #[test]
    fn the_symmetric_loss_takes_the_best_labelling() {
        let config = DopeTrainConfig::default();
        let outputs = [
            Tensor::ones([1, 9, 2, 2], (Kind::Float, Device::Cpu)),
            Tensor::ones([1, 16, 2, 2], (Kind::Float, Device::Cpu)),
        ];
        // Labelling 0 is all zeros, labelling 1 is what the network said.
        let targets = Tensor::stack(
            &[
                Tensor::zeros([1, 25, 2, 2], (Kind::Float, Device::Cpu)),
                Tensor::ones([1, 25, 2, 2], (Kind::Float, Device::Cpu)),
            ],
            1,
        );
        let best = loss(&outputs, &targets, &config).double_value(&[]);
        let first_only = loss(&outputs, &targets.narrow(1, 0, 1), &config).double_value(&[]);
        assert!(best.abs() < 1e-9, "{best}");
        // Against zeros: beliefs (1 - 0)^2 x weight 1, affinities 1 x affinity weight.
        assert!(
            (first_only - (1.0 + config.affinity_weight)).abs() < 1e-6,
            "{first_only}"
        );
    }
}

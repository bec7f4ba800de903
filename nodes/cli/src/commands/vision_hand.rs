//! `manigraph vision train-hand` / `evaluate-hand`: the OpenPose-contract hand keypoint
//! network on images of the generator's articulated hand, evaluated through the
//! `hand_box` back-end (ONNX Runtime) and its box + depth tail on held-out seeds rendered
//! at the camera's resolution.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Args;
use indicatif::ProgressBar;
use manigraph_model::vision_train::{HandManifest, HandTrainConfig, train_hand};
use manigraph_msgs::{Header, Image};
use manigraph_perception::hand::DepthImage;
use manigraph_perception::hand_backends::{
    HandBackend, HandBackendConfig, HandBoxConfig, hand_detection,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_synth::hand_training_sample;

use super::vision::{TrainNetworkArgs, median, report_trained};

#[derive(Debug, Args)]
pub struct EvaluateHandArgs {
    /// Model folder (manifest.json + model.onnx).
    #[arg(long)]
    pub model: PathBuf,
    /// A `hand_box` node config whose `box:` section (keypoint count, padding, depth
    /// source, surface offset) and OpenPose threshold are used; default: the library's.
    #[arg(long)]
    pub node_config: Option<PathBuf>,
    /// Held-out images (seeds `seed..seed+count`, never used in training).
    #[arg(long, default_value_t = 200)]
    pub count: u64,
    #[arg(long, default_value_t = 5_000_000)]
    pub seed: u64,
    /// Image size (the camera's; the back-end letterboxes it).
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    /// Keypoints below this peak score count as not found (default: the node config's
    /// `hand.threshold`, else 0.1).
    #[arg(long)]
    pub threshold: Option<f32>,
    #[arg(long)]
    pub json: Option<PathBuf>,
    /// A PNG of the first 8 seen hands, cropped: truth keypoints and skeleton in green,
    /// the network's keypoints in red.
    #[arg(long)]
    pub preview_png: Option<PathBuf>,
}

/// One preview tile: the frame and both keypoint sets.
struct PreviewHand {
    frame: manigraph_synth::RenderedFrame,
    truth: Vec<Option<[f64; 2]>>,
    found: Vec<Option<[f64; 2]>>,
}

/// Bones of the OpenPose hand layout: wrist to each finger base, then along each finger.
fn bones() -> Vec<(usize, usize)> {
    let mut bones = Vec::new();
    for finger in 0..5 {
        let base = 1 + 4 * finger;
        bones.push((0, base));
        for k in 0..3 {
            bones.push((base + k, base + k + 1));
        }
    }
    bones
}

const TILE: i32 = 200;

fn save_preview(path: &PathBuf, hands: &[PreviewHand]) -> anyhow::Result<()> {
    use plotters::prelude::*;
    let columns = 4;
    let rows = hands.len().div_ceil(columns).max(1) as u32;
    let root = BitMapBackend::new(path, (columns as u32 * TILE as u32, rows * TILE as u32))
        .into_drawing_area();
    root.fill(&BLACK).map_err(|e| anyhow::anyhow!("{e}"))?;
    for (i, hand) in hands.iter().enumerate() {
        let (ox, oy) = ((i % columns) as i32 * TILE, (i / columns) as i32 * TILE);
        let points: Vec<[f64; 2]> = hand.truth.iter().flatten().copied().collect();
        let n = points.len().max(1) as f64;
        let centre = [
            points.iter().map(|p| p[0]).sum::<f64>() / n,
            points.iter().map(|p| p[1]).sum::<f64>() / n,
        ];
        let (x0, y0) = (
            centre[0].round() as i32 - TILE / 2,
            centre[1].round() as i32 - TILE / 2,
        );
        let (w, h) = (hand.frame.width as i32, hand.frame.height as i32);
        for y in 0..TILE {
            for x in 0..TILE {
                let (sx, sy) = (x0 + x, y0 + y);
                if sx < 0 || sy < 0 || sx >= w || sy >= h {
                    continue;
                }
                let k = (sy * w + sx) as usize * 3;
                let c = &hand.frame.color[k..k + 3];
                root.draw_pixel((ox + x, oy + y), &RGBColor(c[0], c[1], c[2]))
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
        }
        let at = |p: [f64; 2]| {
            (
                ox + (p[0].round() as i32 - x0).clamp(0, TILE - 1),
                oy + (p[1].round() as i32 - y0).clamp(0, TILE - 1),
            )
        };
        for (a, b) in bones() {
            if let (Some(pa), Some(pb)) = (hand.truth[a], hand.truth[b]) {
                root.draw(&PathElement::new(vec![at(pa), at(pb)], GREEN))
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
        }
        for p in hand.truth.iter().flatten() {
            root.draw(&Circle::new(at(*p), 2, GREEN.filled()))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
        for p in hand.found.iter().flatten() {
            root.draw(&Cross::new(at(*p), 3, RED))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
    }
    root.present()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("writing {}", path.display()))
}

pub fn train(args: &TrainNetworkArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => HandTrainConfig::from_yaml_file(path)?,
        None => HandTrainConfig::default(),
    };
    if let Some(n) = args.train_samples {
        config.train_samples = n;
    }
    if let Some(e) = args.epochs {
        config.epochs = e;
    }
    let (manifest, history) = train_hand(&config, &args.out)?;
    report_trained(
        "the hand network",
        &manifest.trained,
        history.len(),
        &args.out,
    );
    Ok(())
}

/// The `box:` section of a `hand_box` node config and its OpenPose threshold, if any (the
/// rest is the node's business).
fn node_settings(path: &PathBuf) -> anyhow::Result<(HandBoxConfig, Option<f32>)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let value: serde_yaml_ng::Value =
        serde_yaml_ng::from_str(&text).with_context(|| format!("{}: not YAML", path.display()))?;
    let tail = match value.get("box") {
        Some(section) => serde_yaml_ng::from_value(section.clone())
            .with_context(|| format!("{}: box", path.display()))?,
        None => HandBoxConfig::default(),
    };
    let threshold = match value.get("hand") {
        Some(section) => match serde_yaml_ng::from_value(section.clone())
            .with_context(|| format!("{}: hand", path.display()))?
        {
            HandBackendConfig::Openpose { threshold, .. } => Some(threshold),
            HandBackendConfig::Mediapipe { .. } => None,
        },
        None => None,
    };
    Ok((tail, threshold))
}

fn mean(values: &[f64]) -> f64 {
    if values.is_empty() {
        f64::NAN
    } else {
        values.iter().sum::<f64>() / values.len() as f64
    }
}

pub fn evaluate(args: &EvaluateHandArgs) -> anyhow::Result<()> {
    let manifest_path = args.model.join("manifest.json");
    let manifest: HandManifest = serde_json::from_str(
        &std::fs::read_to_string(&manifest_path)
            .with_context(|| format!("reading {}", manifest_path.display()))?,
    )
    .with_context(|| format!("{}: not a hand model manifest", manifest_path.display()))?;
    let training = &manifest.training;
    let used = [
        (training.train_seed, training.train_samples),
        (training.validation_seed, training.validation_samples),
    ];
    if used
        .iter()
        .any(|&(first, n)| args.seed < first + n && first < args.seed + args.count)
    {
        bail!(
            "--seed {} overlaps the training or validation seeds",
            args.seed
        );
    }
    let (box_settings, node_threshold) = match &args.node_config {
        Some(path) => node_settings(path)?,
        None => (HandBoxConfig::default(), None),
    };
    let threshold = args.threshold.or(node_threshold).unwrap_or(0.1);
    let runtime = OnnxRuntime::load(&runtime_library())?;
    let mut backend = HandBackend::new(
        &HandBackendConfig::Openpose {
            network: args.model.join(&manifest.trained.onnx_file),
            input_size: manifest.input_size,
            threshold,
        },
        &runtime,
    )?;
    // A hand counts as seen with enough labelled keypoints (as `hand_box` needs).
    let min_keypoints = box_settings.min_keypoints.max(1);
    let (mut seen, mut detected, mut absent, mut false_alarms) = (0usize, 0usize, 0usize, 0usize);
    let (mut keypoint_px, mut position_cm, mut times) = (Vec::new(), Vec::new(), Vec::new());
    let (mut labelled_keypoints, mut found_keypoints) = (0usize, 0usize);
    let mut per_keypoint = vec![Vec::new(); 21];
    let mut previews = Vec::new();
    let progress = ProgressBar::new(args.count);
    for seed in args.seed..args.seed + args.count {
        progress.inc(1);
        let sample = hand_training_sample(seed, args.width, args.height);
        let image = Image {
            header: Header::default(),
            height: sample.frame.height,
            width: sample.frame.width,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: sample.frame.width * 3,
            data: sample.frame.color.clone(),
        };
        let started = std::time::Instant::now();
        let keypoints = backend.keypoints(&image)?;
        times.push(started.elapsed().as_secs_f64() * 1000.0);
        let depth = DepthImage {
            data: &sample.frame.depth_mm,
            width: sample.frame.width as usize,
            height: sample.frame.height as usize,
        };
        let intrinsics = sample.camera.intrinsics();
        let detection = hand_detection(
            &image,
            &keypoints,
            Some(&depth),
            Some(&intrinsics),
            &box_settings,
        );
        // `hand_box` reports "no hand" as an all-zero box.
        let boxed = detection.r#box != [0.0; 4];
        let labelled = sample.keypoints.iter().flatten().count();
        if labelled < min_keypoints {
            if sample.hand_center.is_none() {
                absent += 1;
                false_alarms += usize::from(boxed);
            }
            continue;
        }
        seen += 1;
        if args.preview_png.is_some() && previews.len() < 8 {
            previews.push(PreviewHand {
                truth: sample.keypoints.to_vec(),
                found: keypoints.iter().map(|k| k.map(|k| [k.x, k.y])).collect(),
                frame: sample.frame.clone(),
            });
        }
        if !boxed {
            continue;
        }
        detected += 1;
        for (k, (truth, found)) in sample.keypoints.iter().zip(&keypoints).enumerate() {
            let Some([x, y]) = truth else { continue };
            labelled_keypoints += 1;
            if let Some(found) = found {
                found_keypoints += 1;
                let error = (found.x - x).hypot(found.y - y);
                keypoint_px.push(error);
                per_keypoint[k].push(error);
            }
        }
        if let (Some(truth), true) = (sample.hand_center, detection.position_valid) {
            let p = &detection.position;
            position_cm.push(100.0 * (p.x - truth[0]).hypot(p.y - truth[1]).hypot(p.z - truth[2]));
        }
    }
    progress.finish_and_clear();
    if let Some(path) = &args.preview_png {
        save_preview(path, &previews)?;
    }
    let within = |limit: f64| {
        keypoint_px.iter().filter(|&&e| e <= limit).count() as f64
            / labelled_keypoints.max(1) as f64
    };
    let per_keypoint_median: Vec<f64> = per_keypoint
        .iter_mut()
        .map(|errors| (median(errors) * 10.0).round() / 10.0)
        .collect();
    let report = serde_json::json!({
        "model": args.model.display().to_string(),
        "node_config": args.node_config.as_ref().map(|p| p.display().to_string()),
        "seeds": [args.seed, args.seed + args.count],
        "images": args.count,
        "image_size": [args.width, args.height],
        "threshold": threshold,
        "hand_seen": seen,
        "detection_rate": detected as f64 / seen.max(1) as f64,
        "images_without_hand": absent,
        "false_alarms_without_hand": false_alarms,
        "keypoints_found_rate": found_keypoints as f64 / labelled_keypoints.max(1) as f64,
        "keypoint_error_px": {
            "median": median(&mut keypoint_px.clone()),
            "mean": mean(&keypoint_px),
            "within_5px": within(5.0),
            "within_10px": within(10.0),
            "per_keypoint_median": per_keypoint_median,
        },
        "position_error_cm": {
            "median": median(&mut position_cm.clone()),
            "mean": mean(&position_cm),
            "n": position_cm.len(),
        },
        "inference_ms_per_image": {"median": median(&mut times.clone()), "mean": mean(&times)},
        "note": "seen = at least min_keypoints keypoints of the hand inside the image and the hand visible; detected = hand_box reports a box; keypoint errors over labelled keypoints of detected hands, in image pixels; position = hand_box's 3D point vs the hand cuboid's centre",
    });
    let text = serde_json::to_string_pretty(&report)?;
    println!("{text}");
    if let Some(path) = &args.json {
        std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

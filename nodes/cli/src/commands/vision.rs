//! `manigraph vision`: train a DOPE-contract network for one catalogue object on
//! domain-randomised synthetic images, and evaluate its ONNX export through `ort` (the
//! `dope_pose` estimator) on held-out seeds.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::{Args, Subcommand};
use indicatif::ProgressBar;
use manigraph_model::vision_train::{DopeManifest, DopeTrainConfig, TrainedMapNetwork, train_dope};
use manigraph_msgs::{Header, Image};
use manigraph_perception::dope_estimator::{DopeEstimator, DopeEstimatorConfig, DopeModelSpec};
use manigraph_perception::geometry::OrientedBox;
use manigraph_perception::hand::DepthImage;
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_synth::training::yaw_half_range;
use manigraph_synth::{
    Camera, DepthNoise, SceneOptions, symmetric_equivalents, training_sample_with,
};
use nalgebra::{Quaternion, UnitQuaternion};

/// How many images `evaluate-dope --preview-png` draws (in rows of 4).
const PREVIEW_IMAGES: usize = 12;

/// One held-out image with where the object is and where the network put it (pixels).
struct PreviewImage {
    frame: manigraph_synth::RenderedFrame,
    truth: Option<[f64; 2]>,
    truth_center: [f64; 3],
    found: Option<([f64; 2], [f64; 3])>,
}

/// The preview images in rows of 4, each with a green ring on the true centre and a
/// white (within 5 cm) or red (farther) cross on the pose found.
fn save_previews(path: &std::path::Path, images: &[PreviewImage]) -> anyhow::Result<()> {
    use plotters::prelude::*;
    let columns = 4usize;
    let Some(first) = images.first() else {
        bail!(
            "no image with the object in view to draw into {}",
            path.display()
        );
    };
    let (w, h) = (first.frame.width, first.frame.height);
    let rows = images.len().div_ceil(columns) as u32;
    let root = BitMapBackend::new(path, (columns as u32 * w, rows * h)).into_drawing_area();
    let draw_error =
        |e: DrawingAreaErrorKind<_>| anyhow::anyhow!("drawing {}: {e}", path.display());
    for (i, image) in images.iter().enumerate() {
        let (ox, oy) = (
            (i % columns) as i32 * w as i32,
            (i / columns) as i32 * h as i32,
        );
        for y in 0..h {
            for x in 0..w {
                let k = (y * w + x) as usize * 3;
                let c = &image.frame.color[k..k + 3];
                root.draw_pixel((ox + x as i32, oy + y as i32), &RGBColor(c[0], c[1], c[2]))
                    .map_err(draw_error)?;
            }
        }
        let at = |p: [f64; 2]| (ox + p[0].round() as i32, oy + p[1].round() as i32);
        if let Some(truth) = image.truth {
            root.draw(&Circle::new(at(truth), 6, GREEN.stroke_width(2)))
                .map_err(draw_error)?;
        }
        if let Some((pixel, position)) = image.found {
            let off = (0..3)
                .map(|a| (position[a] - image.truth_center[a]).powi(2))
                .sum::<f64>()
                .sqrt();
            let colour = if off <= 0.05 { WHITE } else { RED };
            root.draw(&Cross::new(at(pixel), 5, colour.stroke_width(2)))
                .map_err(draw_error)?;
        }
    }
    root.present().map_err(draw_error)?;
    Ok(())
}

#[derive(Debug, Subcommand)]
pub enum VisionCommand {
    /// Train a DOPE-contract network (YAML config; writes weights, model.onnx, manifest).
    TrainDope(TrainNetworkArgs),
    /// Detection rate, corner reprojection, translation and rotation errors on held-out seeds.
    EvaluateDope(EvaluateDopeArgs),
    /// Train the OpenPose-contract hand keypoint network (YAML config).
    TrainHand(TrainNetworkArgs),
    /// Hand detection rate, keypoint (px) and 3D position (cm) errors on held-out seeds.
    EvaluateHand(super::vision_hand::EvaluateHandArgs),
    /// Each object network's score in frames of the scripted demonstrations, as rendered and
    /// with the other objects taken out (which neighbours weaken a network).
    DemoScores(super::vision_demo_scores::DemoScoresArgs),
}

/// Arguments of both training commands.
#[derive(Debug, Args)]
pub struct TrainNetworkArgs {
    #[arg(long)]
    pub config: Option<PathBuf>,
    #[arg(long)]
    pub out: PathBuf,
    /// Overrides `train_samples` (quick runs).
    #[arg(long)]
    pub train_samples: Option<u64>,
    /// Overrides `epochs`.
    #[arg(long)]
    pub epochs: Option<usize>,
}

#[derive(Debug, Args)]
pub struct EvaluateDopeArgs {
    /// Model folder (manifest.json + model.onnx).
    #[arg(long)]
    pub model: PathBuf,
    /// Held-out images (seeds `seed..seed+count`, never used in training).
    #[arg(long, default_value_t = 200)]
    pub count: u64,
    #[arg(long, default_value_t = 5_000_000)]
    pub seed: u64,
    /// A `dope_pose` node config whose `dope:` settings (post-processing, depth refinement,
    /// minimum score) are used, with this model as its only network.
    #[arg(long)]
    pub node_config: Option<PathBuf>,
    /// Refine each pose on the image's aligned depth (RGB-D; `dope.depth_refinement` with
    /// its defaults unless the node config sets them) instead of the colour-only pose.
    #[arg(long)]
    pub depth_refinement: bool,
    /// Overrides `dope.min_score`.
    #[arg(long)]
    pub min_score: Option<f32>,
    /// Score on the first networks' scenes (no stacks, the cuboid hand) even when the
    /// model was trained with more (`training.scenes`): comparable across models.
    #[arg(long)]
    pub plain_scenes: bool,
    /// Overrides the share of stacked scenes (e.g. to score a model trained without them).
    #[arg(long)]
    pub stacked_fraction: Option<f64>,
    /// The occluding hand is the articulated one.
    #[arg(long)]
    pub articulated_hand: bool,
    /// Overrides the share of scenes with another object just in front of the target.
    #[arg(long)]
    pub neighbour_fraction: Option<f64>,
    /// Overrides the share of images that are frames of scripted demonstrations.
    #[arg(long)]
    pub demo_scene_fraction: Option<f64>,
    /// Draw the first 12 images with the object in view, the true centre (green) and the
    /// pose found nearest to it (white if within 5 cm, red if not), into this PNG.
    #[arg(long)]
    pub preview_png: Option<PathBuf>,
    /// Give the depth a stereo sensor's errors (`DepthNoise`: distance-squared noise,
    /// correlated in blocks, lost pixels at edges) instead of the generator's exact depth.
    #[arg(long)]
    pub depth_noise: bool,
    /// Disparity error in pixels for `--depth-noise` (default: a D435's 0.08 px).
    #[arg(long)]
    pub depth_noise_subpixel: Option<f64>,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

pub fn run(command: VisionCommand) -> anyhow::Result<()> {
    match command {
        VisionCommand::TrainDope(args) => train(&args),
        VisionCommand::EvaluateDope(args) => evaluate(&args),
        VisionCommand::TrainHand(args) => super::vision_hand::train(&args),
        VisionCommand::EvaluateHand(args) => super::vision_hand::evaluate(&args),
        VisionCommand::DemoScores(args) => super::vision_demo_scores::run(&args),
    }
}

/// One line on what a training run wrote.
pub(crate) fn report_trained(
    what: &str,
    trained: &TrainedMapNetwork,
    epochs: usize,
    out: &std::path::Path,
) {
    println!(
        "trained {what} ({} parameters): best epoch {} of {epochs}, validation loss {:.5}; wrote {}",
        trained.parameters,
        trained.best_epoch,
        trained.validation_loss,
        out.display()
    );
}

fn train(args: &TrainNetworkArgs) -> anyhow::Result<()> {
    let mut config = match &args.config {
        Some(path) => DopeTrainConfig::from_yaml_file(path)?,
        None => DopeTrainConfig::default(),
    };
    if let Some(n) = args.train_samples {
        config.train_samples = n;
    }
    if let Some(e) = args.epochs {
        config.epochs = e;
    }
    let (manifest, history) = train_dope(&config, &args.out)?;
    report_trained(
        &manifest.object,
        &manifest.trained,
        history.len(),
        &args.out,
    );
    Ok(())
}

/// Which third of its symmetry half-period the object's yaw (about the table normal) is in:
/// 0 near the canonical centre, 2 where two corner labellings look alike.
fn yaw_bin(camera: &Camera, object: &OrientedBox) -> usize {
    let world = camera.rotation().inverse() * unit(object.rotation).to_rotation_matrix();
    let yaw = world[(1, 0)].atan2(world[(0, 0)]);
    let half = yaw_half_range(object.size);
    let folded = (yaw + half).rem_euclid(2.0 * half) - half;
    ((folded.abs() / half * 3.0) as usize).min(2)
}

fn unit(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[0], q[1], q[2]))
}

pub(crate) fn median(values: &mut [f64]) -> f64 {
    if values.is_empty() {
        return f64::NAN;
    }
    values.sort_by(f64::total_cmp);
    values[values.len() / 2]
}

fn evaluate(args: &EvaluateDopeArgs) -> anyhow::Result<()> {
    let manifest = DopeManifest::load(&args.model)?;
    if args.seed < manifest.training.validation_seed + manifest.training.validation_samples
        && args.seed + args.count > manifest.training.train_seed
    {
        bail!(
            "--seed {} overlaps the training or validation seeds",
            args.seed
        );
    }
    let runtime = OnnxRuntime::load(&runtime_library())?;
    let mut settings = match &args.node_config {
        Some(path) => super::demo_accuracy::section(path, "dope")?,
        None => DopeEstimatorConfig::default(),
    };
    settings.models = vec![DopeModelSpec {
        class_name: manifest.object.clone(),
        network: args.model.join(&manifest.trained.onnx_file),
        dimensions_cm: Some(manifest.dimensions_cm),
    }];
    settings.input_height = manifest.input_height;
    settings.depth_refinement.enabled |= args.depth_refinement;
    if let Some(score) = args.min_score {
        settings.min_score = score;
    }
    let refined = settings.depth_refinement.enabled;
    let mut scenes = if args.plain_scenes {
        SceneOptions::default()
    } else {
        manifest.training.scenes
    };
    if let Some(fraction) = args.stacked_fraction {
        scenes.stacked_fraction = fraction;
    }
    if let Some(fraction) = args.neighbour_fraction {
        scenes.neighbour_fraction = fraction;
    }
    if let Some(fraction) = args.demo_scene_fraction {
        scenes.demo_scene_fraction = fraction;
    }
    scenes.articulated_hand |= args.articulated_hand;
    let mut previews: Vec<PreviewImage> = Vec::new();
    let min_score = settings.min_score;
    let depth_noise = (args.depth_noise || args.depth_noise_subpixel.is_some()).then(|| {
        let mut noise = DepthNoise::default();
        if let Some(px) = args.depth_noise_subpixel {
            noise.subpixel_rms_px = px;
        }
        noise
    });
    let mut estimator = DopeEstimator::new(settings, &runtime)?;
    let (mut visible, mut detected, mut false_alarms) = (0usize, 0usize, 0usize);
    // Why a visible object was missed: no pose at all, or a pose more than 5 cm off.
    let (mut missed_no_pose, mut missed_far) = (0usize, 0usize);
    let mut far_errors_cm = Vec::new();
    // Of those misses: the error along the viewing ray (depth) and across it.
    let (mut far_along_ray_cm, mut far_across_ray_cm) = (Vec::new(), Vec::new());
    // (visible, detected) per third of the canonical yaw range, centre first.
    let mut by_yaw = [(0usize, 0usize); 3];
    let (mut reprojection, mut translation, mut rotation, mut times) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let progress = ProgressBar::new(args.count);
    for seed in args.seed..args.seed + args.count {
        progress.inc(1);
        let Some(sample) = training_sample_with(
            &manifest.object,
            seed,
            manifest.input_width,
            manifest.input_height,
            &scenes,
        ) else {
            bail!("unknown object {:?}", manifest.object);
        };
        let image = Image {
            header: Header::default(),
            height: sample.frame.height,
            width: sample.frame.width,
            encoding: "rgb8".into(),
            is_bigendian: 0,
            step: sample.frame.width * 3,
            data: sample.frame.color.clone(),
        };
        let camera = sample.camera.intrinsics();
        let depth_mm = match &depth_noise {
            Some(noise) => noise.apply(&sample.frame.depth_mm, sample.frame.width as usize, seed),
            None => sample.frame.depth_mm.clone(),
        };
        let started = std::time::Instant::now();
        let depth = DepthImage {
            data: &depth_mm,
            width: sample.frame.width as usize,
            height: sample.frame.height as usize,
        };
        let poses = estimator.process_with_depth(&image, &camera, Some(&depth))?;
        times.push(started.elapsed().as_secs_f64() * 1000.0);
        if sample.visible_pixels < 20 {
            false_alarms += usize::from(!poses.objects.is_empty());
            continue;
        }
        visible += 1;
        let truth = sample.object;
        let bin = yaw_bin(&sample.camera, &truth);
        by_yaw[bin].0 += 1;
        let best = poses.objects.iter().min_by(|a, b| {
            let d = |o: &manigraph_msgs::ObjectPose| {
                let p = &o.pose.position;
                (p.x - truth.center[0])
                    .hypot(p.y - truth.center[1])
                    .hypot(p.z - truth.center[2])
            };
            d(a).total_cmp(&d(b))
        });
        let found = best.map(|b| [b.pose.position.x, b.pose.position.y, b.pose.position.z]);
        if args.preview_png.is_some() && previews.len() < PREVIEW_IMAGES {
            previews.push(PreviewImage {
                truth: camera.project(truth.center),
                found: found.and_then(|f| camera.project(f).map(|px| (px, f))),
                truth_center: truth.center,
                frame: sample.frame.clone(),
            });
        }
        let Some(best) = best else {
            missed_no_pose += 1;
            continue;
        };
        let p = &best.pose.position;
        let error_m = (p.x - truth.center[0])
            .hypot(p.y - truth.center[1])
            .hypot(p.z - truth.center[2]);
        if error_m > 0.05 {
            missed_far += 1;
            far_errors_cm.push(error_m * 100.0);
            let norm = truth
                .center
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(1e-9);
            let along = ((p.x - truth.center[0]) * truth.center[0]
                + (p.y - truth.center[1]) * truth.center[1]
                + (p.z - truth.center[2]) * truth.center[2])
                / norm;
            far_along_ray_cm.push(along.abs() * 100.0);
            far_across_ray_cm.push((error_m * error_m - along * along).max(0.0).sqrt() * 100.0);
            continue;
        }
        detected += 1;
        by_yaw[bin].1 += 1;
        translation.push(error_m * 100.0);
        let q = &best.pose.orientation;
        let estimate = OrientedBox {
            center: [p.x, p.y, p.z],
            rotation: [q.x, q.y, q.z, q.w],
            size: truth.size,
        };
        let (mut best_angle, mut best_pixels) = (f64::INFINITY, f64::INFINITY);
        for equivalent in symmetric_equivalents(&truth) {
            let angle = unit(estimate.rotation)
                .angle_to(&unit(equivalent.rotation))
                .to_degrees();
            let pixels: f64 = estimate
                .cuboid_points()
                .iter()
                .zip(equivalent.cuboid_points().iter())
                .filter_map(|(a, b)| Some((camera.project(*a)?, camera.project(*b)?)))
                .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
                .sum::<f64>()
                / 9.0;
            best_angle = best_angle.min(angle);
            best_pixels = best_pixels.min(pixels);
        }
        rotation.push(best_angle);
        reprojection.push(best_pixels);
    }
    progress.finish_and_clear();
    if let Some(path) = &args.preview_png {
        save_previews(path, &previews)?;
    }
    let mean = |v: &[f64]| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        }
    };
    let share_over = |v: &[f64], limit: f64| {
        v.iter().filter(|&&x| x > limit).count() as f64 / v.len().max(1) as f64
    };
    let report = serde_json::json!({
        "model": args.model.display().to_string(),
        "object": manifest.object,
        "node_config": args.node_config.as_ref().map(|p| p.display().to_string()),
        "depth_refinement": refined,
        "depth_noise": depth_noise,
        "min_score": min_score,
        "scenes": scenes,
        "seeds": [args.seed, args.seed + args.count],
        "images": args.count,
        "visible": visible,
        "detection_rate": detected as f64 / visible.max(1) as f64,
        "missed_without_pose": missed_no_pose,
        "missed_more_than_5cm_off": missed_far,
        "missed_error_cm_median": median(&mut far_errors_cm.clone()),
        "missed_error_along_ray_cm_median": median(&mut far_along_ray_cm),
        "missed_error_across_ray_cm_median": median(&mut far_across_ray_cm),
        "detection_rate_by_yaw": {
            "note": "the object's yaw folded into its symmetry period, in thirds of the half period from the centre (0) to where two corner labellings meet",
            "centre_third": by_yaw[0].1 as f64 / by_yaw[0].0.max(1) as f64,
            "middle_third": by_yaw[1].1 as f64 / by_yaw[1].0.max(1) as f64,
            "outer_third": by_yaw[2].1 as f64 / by_yaw[2].0.max(1) as f64,
            "images": [by_yaw[0].0, by_yaw[1].0, by_yaw[2].0],
        },
        "false_alarms_on_hidden": false_alarms,
        "reprojection_px": {"mean": mean(&reprojection), "median": median(&mut reprojection.clone())},
        "translation_cm": {"mean": mean(&translation), "median": median(&mut translation.clone())},
        "rotation_deg": {
            "mean": mean(&rotation),
            "median": median(&mut rotation.clone()),
            // Quarter-turn confusions show as a cluster near 90 degrees, small errors near 0.
            "share_over_10": share_over(&rotation, 10.0),
            "share_over_45": share_over(&rotation, 45.0),
            "share_over_80": share_over(&rotation, 80.0),
        },
        "inference_ms_per_image": {"median": median(&mut times.clone()), "mean": mean(&times)},
        "note": "detected = a pose within 5 cm of the truth; errors over detected images; rotations modulo the cuboid's symmetry about its vertical axis",
    });
    let text = serde_json::to_string_pretty(&report)?;
    println!("{text}");
    if let Some(path) = &args.json {
        std::fs::write(path, &text).with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

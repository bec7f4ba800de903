//! `manigraph vision demo-scores`: how sure each object's network is in frames of the
//! scripted demonstrations, as rendered and with every other object taken out of the scene.
//! A network whose score drops with the others present is disturbed by its neighbours (the
//! bowl beside the apple), not by the pose or the light.

use std::path::PathBuf;

use anyhow::{Context as _, bail};
use clap::Args;
use manigraph_msgs::Header;
use manigraph_perception::dope_estimator::DopeEstimator;
use manigraph_perception::hand::DepthImage;
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_synth::{Camera, SceneState, demonstration, render_frame};

use super::demo_accuracy::{rgb_image, section};
use super::synth::selected_actions;

/// A detection counts for an object when its position is within this of the truth.
const MATCH_RADIUS_M: f64 = 0.05;
/// Where the objects taken out of the scene go (far behind the camera's view).
const OUT_OF_VIEW: [f64; 3] = [5.0, 5.0, -5.0];

#[derive(Debug, Args)]
pub struct DemoScoresArgs {
    /// A `dope_pose` node config (`dope:` section); each of its networks scores its object.
    #[arg(long)]
    pub dope_config: PathBuf,
    /// Actions (comma separated MANIAC labels, or `all`).
    #[arg(long, default_value = "all")]
    pub actions: String,
    /// First demonstration seed; demonstration k of an action uses seed + k.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    #[arg(long, default_value_t = 1)]
    pub count: u64,
    /// Frames to score, as shares of each demonstration's length (0 = first, 1 = last).
    #[arg(long, value_delimiter = ',', default_value = "0.02,0.5,0.95")]
    pub frames: Vec<f64>,
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    #[arg(long)]
    pub json: Option<PathBuf>,
}

/// One object in one frame: its pixels and its network's score, with and without the others.
#[derive(Debug, serde::Serialize)]
struct ObjectScore {
    recording_id: String,
    frame: usize,
    object: String,
    visible_pixels: u32,
    score: f32,
    visible_pixels_alone: u32,
    score_alone: f32,
}

pub fn run(args: &DemoScoresArgs) -> anyhow::Result<()> {
    if let Some(bad) = args.frames.iter().find(|f| !(0.0..=1.0).contains(*f)) {
        bail!("--frames: {bad} is not a share of the demonstration between 0 and 1");
    }
    let actions = selected_actions(&args.actions)?;
    let settings: manigraph_perception::dope_estimator::DopeEstimatorConfig =
        section(&args.dope_config, "dope")?;
    if settings.models.is_empty() {
        bail!("{}: no `dope.models`", args.dope_config.display());
    }
    let runtime = OnnxRuntime::load(&runtime_library()).context("ONNX Runtime")?;
    // One estimator per network, scoring below `min_score` too (how far below is the
    // point); the schedule and the tracked-score hysteresis would make a frame's score
    // depend on earlier frames.
    let mut estimators = Vec::new();
    for model in &settings.models {
        let mut config = settings.clone();
        config.models = vec![model.clone()];
        config.min_score = 0.0;
        config.schedule = Default::default();
        config.tracked = Default::default();
        let estimator = DopeEstimator::new(config, &runtime).with_context(|| {
            format!(
                "{}: network of {}",
                args.dope_config.display(),
                model.class_name
            )
        })?;
        estimators.push((model.class_name.clone(), estimator));
    }
    let camera = Camera::default_for(args.width, args.height);
    let mut rows = Vec::new();
    println!("| demonstration | frame | object | pixels | score | pixels alone | score alone |");
    println!("|---|---|---|---|---|---|---|");
    for action in actions {
        for seed in args.seed..args.seed + args.count {
            let demo = demonstration(action, seed, camera.clone(), 30.0)
                .with_context(|| format!("no script for action {action:?}"))?;
            let mut frames: Vec<usize> = args
                .frames
                .iter()
                .map(|share| {
                    (share * (demo.frame_count().saturating_sub(1)) as f64).round() as usize
                })
                .collect();
            frames.dedup();
            for frame in frames {
                for (index, entity) in demo.entities.iter().enumerate() {
                    let Some((_, estimator)) = estimators
                        .iter_mut()
                        .find(|(class, _)| *class == entity.class_name)
                    else {
                        continue;
                    };
                    let scene = demo.state(frame);
                    let mut alone = scene.clone();
                    for (other, placement) in alone.placements.iter_mut().enumerate() {
                        if other != index && demo.entities[other].class_name != "hand" {
                            placement.position = OUT_OF_VIEW;
                        }
                    }
                    let (visible_pixels, score) =
                        object_score(estimator, &demo.camera, &demo.entities, &scene, index)?;
                    let (visible_pixels_alone, score_alone) =
                        object_score(estimator, &demo.camera, &demo.entities, &alone, index)?;
                    println!(
                        "| {} | {frame} | {} | {visible_pixels} | {score:.2} | {visible_pixels_alone} | {score_alone:.2} |",
                        demo.recording_id, entity.instance_id
                    );
                    rows.push(ObjectScore {
                        recording_id: demo.recording_id.clone(),
                        frame,
                        object: entity.instance_id.clone(),
                        visible_pixels,
                        score,
                        visible_pixels_alone,
                        score_alone,
                    });
                }
            }
        }
    }
    let summary = found_per_class(&rows, settings.min_score);
    println!();
    println!(
        "| object | frames in view | found as rendered (score >= {}) | found alone |",
        settings.min_score
    );
    println!("|---|---|---|---|");
    for (class, counts) in &summary {
        println!(
            "| {class} | {} | {} | {} |",
            counts.in_view, counts.found, counts.found_alone
        );
    }
    if let Some(path) = &args.json {
        let report = serde_json::json!({
            "dope_config": args.dope_config.display().to_string(),
            "min_score": settings.min_score,
            "found_per_class": summary,
            "note": "score: the highest score of a detection within 5 cm of the object (0 if none); alone: every other object but the hand out of the scene",
            "objects": rows,
        });
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}

/// Pixels an object must show as rendered to count as in view (a corner of it is not).
const IN_VIEW_PIXELS: u32 = 200;

#[derive(Debug, Default, PartialEq, serde::Serialize)]
struct FoundCounts {
    /// Frames where the object shows at least [`IN_VIEW_PIXELS`] as rendered.
    in_view: usize,
    /// Of those, frames its network finds it (score >= min_score) as rendered / alone.
    found: usize,
    found_alone: usize,
}

/// Per object class (instance ids without their `_k` suffix), how often its network finds it.
fn found_per_class(
    rows: &[ObjectScore],
    min_score: f32,
) -> std::collections::BTreeMap<String, FoundCounts> {
    let mut summary = std::collections::BTreeMap::<String, FoundCounts>::new();
    for row in rows
        .iter()
        .filter(|r| r.visible_pixels_alone >= IN_VIEW_PIXELS)
    {
        let class = row
            .object
            .rsplit_once('_')
            .map_or(row.object.as_str(), |(class, _)| class);
        let counts = summary.entry(class.to_string()).or_default();
        counts.in_view += 1;
        counts.found += usize::from(row.score >= min_score);
        counts.found_alone += usize::from(row.score_alone >= min_score);
    }
    summary
}

/// The object's visible pixels in `state` and the best score of a detection near it.
fn object_score(
    estimator: &mut DopeEstimator,
    camera: &Camera,
    entities: &[manigraph_synth::Entity],
    state: &SceneState,
    index: usize,
) -> anyhow::Result<(u32, f32)> {
    let frame = render_frame(camera, entities, state);
    let image = rgb_image(&frame, &Header::default());
    let depth = DepthImage {
        data: &frame.depth_mm,
        width: frame.width as usize,
        height: frame.height as usize,
    };
    let poses = estimator.process_with_depth(&image, &camera.intrinsics(), Some(&depth))?;
    let truth =
        manigraph_synth::scene::camera_box(camera, &entities[index], &state.placements[index]);
    let score = poses
        .objects
        .iter()
        .filter(|o| {
            let p = &o.pose.position;
            (p.x - truth.center[0])
                .hypot(p.y - truth.center[1])
                .hypot(p.z - truth.center[2])
                <= MATCH_RADIUS_M
        })
        .map(|o| o.score)
        .fold(0.0f32, f32::max);
    Ok((frame.visible_pixels[index], score))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(object: &str, pixels: u32, score: f32, score_alone: f32) -> ObjectScore {
        ObjectScore {
            recording_id: "synth_take_down_0".into(),
            frame: 0,
            object: object.into(),
            visible_pixels: pixels,
            score,
            visible_pixels_alone: 2 * pixels,
            score_alone,
        }
    }

    #[test]
    fn found_counts_group_instances_by_class_and_skip_objects_out_of_view() {
        let rows = [
            row("bowl_0", 8000, 0.49, 0.8),
            row("bowl_0", 8000, 0.7, 0.9),
            row("small_box_0", 2000, 0.6, 0.4),
            row("apple_0", 50, 0.0, 0.9), // a sliver shows: not in view
        ];
        let summary = found_per_class(&rows, 0.5);
        assert_eq!(summary.len(), 2, "{summary:?}");
        assert_eq!(
            summary["bowl"],
            FoundCounts {
                in_view: 2,
                found: 1,
                found_alone: 2
            }
        );
        assert_eq!(
            summary["small_box"],
            FoundCounts {
                in_view: 1,
                found: 1,
                found_alone: 0
            }
        );
    }
}

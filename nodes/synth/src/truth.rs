//! Per-frame ground truth of a demonstration: camera-frame object and hand boxes, the hand's
//! image box, occlusion, and the touching relations from exact 3D geometry (SAT on the
//! cuboids, the same margin the scene-graph builder uses). Stored as one JSON file per
//! demonstration beside its `.bag`.

use std::path::{Path, PathBuf};

use manigraph_perception::geometry::OrientedBox;
use manigraph_perception::relations::{BoxContact, box_contact};
use serde::{Deserialize, Serialize};

use crate::render::RenderedFrame;
use crate::scene::{Camera, Entity, camera_box};
use crate::script::Demonstration;

pub const TRUTH_FORMAT: &str = "manigraph-synth-truth/1";
/// Capture stamp of frame 0 (1 s, so stamps never start at the zero "unset" time).
pub const START_STAMP_NS: i64 = 1_000_000_000;

#[derive(Debug, thiserror::Error)]
pub enum TruthError {
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: at {at}: {message}")]
    Json {
        path: PathBuf,
        at: String,
        message: String,
    },
    #[error("{path}: format {found:?}, expected {TRUTH_FORMAT:?}")]
    Format { path: PathBuf, found: String },
    #[error("{path}: frame {index}: {message}")]
    Frame {
        path: PathBuf,
        index: usize,
        message: String,
    },
}

/// A box in the camera frame (metres; quaternion x, y, z, w).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxTruth {
    pub instance_id: String,
    pub position: [f64; 3],
    pub orientation: [f64; 4],
    /// Pixels where it is the nearest surface.
    pub visible_pixels: u32,
}

impl BoxTruth {
    pub fn oriented_box(&self, size: [f64; 3]) -> OrientedBox {
        OrientedBox {
            center: self.position,
            rotation: self.orientation,
            size,
        }
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameTruth {
    pub index: usize,
    pub stamp_ns: i64,
    pub objects: Vec<BoxTruth>,
    pub hand: BoxTruth,
    /// The hand's projected cuboid: x_min, y_min, x_max, y_max (pixels, clipped to the image).
    pub hand_box: [f64; 4],
    /// Touching pairs of instance ids (each pair once, ids sorted).
    pub touching: Vec<[String; 2]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoTruth {
    pub format: String,
    pub recording_id: String,
    pub action: String,
    pub seed: u64,
    pub fps: f64,
    pub camera: Camera,
    /// The objects (not the hand), in the order of each frame's `objects`.
    pub objects: Vec<Entity>,
    pub hand: Entity,
    pub touching_margin_m: f64,
    pub frames: Vec<FrameTruth>,
}

impl DemoTruth {
    pub fn new(demo: &Demonstration, touching_margin_m: f64) -> Self {
        let hand = demo.hand_index();
        Self {
            format: TRUTH_FORMAT.into(),
            recording_id: demo.recording_id.clone(),
            action: demo.action.clone(),
            seed: demo.seed,
            fps: demo.fps,
            camera: demo.camera.clone(),
            objects: demo.entities[..hand].to_vec(),
            hand: demo.entities[hand].clone(),
            touching_margin_m,
            frames: Vec::new(),
        }
    }

    pub fn save(&self, path: &Path) -> Result<(), TruthError> {
        let io = |source| TruthError::Io {
            path: path.to_owned(),
            source,
        };
        let file = std::fs::File::create(path).map_err(io)?;
        serde_json::to_writer(std::io::BufWriter::new(file), self).map_err(|e| TruthError::Json {
            path: path.to_owned(),
            at: String::new(),
            message: e.to_string(),
        })
    }

    /// Loads and checks a truth file (format, object counts, finite numbers).
    pub fn load(path: &Path) -> Result<Self, TruthError> {
        let text = std::fs::read_to_string(path).map_err(|source| TruthError::Io {
            path: path.to_owned(),
            source,
        })?;
        let mut deserializer = serde_json::Deserializer::from_str(&text);
        let truth: Self =
            serde_path_to_error::deserialize(&mut deserializer).map_err(|e| TruthError::Json {
                path: path.to_owned(),
                at: e.path().to_string(),
                message: e.inner().to_string(),
            })?;
        if truth.format != TRUTH_FORMAT {
            return Err(TruthError::Format {
                path: path.to_owned(),
                found: truth.format,
            });
        }
        for frame in &truth.frames {
            let bad = |message: String| TruthError::Frame {
                path: path.to_owned(),
                index: frame.index,
                message,
            };
            if frame.objects.len() != truth.objects.len() {
                return Err(bad(format!(
                    "{} objects, the header lists {}",
                    frame.objects.len(),
                    truth.objects.len()
                )));
            }
            for b in frame.objects.iter().chain([&frame.hand]) {
                if b.position
                    .iter()
                    .chain(&b.orientation)
                    .any(|v| !v.is_finite())
                {
                    return Err(bad(format!("{}: non-finite pose", b.instance_id)));
                }
            }
        }
        Ok(truth)
    }

    /// The frame whose stamp is nearest `stamp_ns`, if within half a frame period.
    pub fn frame_at(&self, stamp_ns: i64) -> Option<&FrameTruth> {
        let period = 1e9 / self.fps;
        let index = ((stamp_ns - START_STAMP_NS) as f64 / period).round();
        if index < 0.0 {
            return None;
        }
        let frame = self.frames.get(index as usize)?;
        ((frame.stamp_ns - stamp_ns).abs() as f64 <= period / 2.0).then_some(frame)
    }
}

/// Capture stamp of frame `index` at `fps`.
pub fn stamp_of(index: usize, fps: f64) -> i64 {
    START_STAMP_NS + (index as f64 * 1e9 / fps).round() as i64
}

fn image_box(camera: &Camera, b: &OrientedBox) -> [f64; 4] {
    let intrinsics = camera.intrinsics();
    let mut bounds = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for corner in &b.cuboid_points()[..8] {
        if let Some([u, v]) = intrinsics.project(*corner) {
            bounds = [
                bounds[0].min(u),
                bounds[1].min(v),
                bounds[2].max(u),
                bounds[3].max(v),
            ];
        }
    }
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    [
        bounds[0].clamp(0.0, w),
        bounds[1].clamp(0.0, h),
        bounds[2].clamp(0.0, w),
        bounds[3].clamp(0.0, h),
    ]
}

/// The ground truth of frame `index` of `demo` (with the occlusion counts of its rendering).
pub fn frame_truth(
    demo: &Demonstration,
    index: usize,
    rendered: &RenderedFrame,
    touching_margin_m: f64,
) -> FrameTruth {
    let state = demo.state(index);
    let boxes: Vec<OrientedBox> = demo
        .entities
        .iter()
        .zip(&state.placements)
        .map(|(entity, placement)| camera_box(&demo.camera, entity, placement))
        .collect();
    let truth = |i: usize| BoxTruth {
        instance_id: demo.entities[i].instance_id.clone(),
        position: boxes[i].center,
        orientation: boxes[i].rotation,
        visible_pixels: rendered.visible_pixels.get(i).copied().unwrap_or(0),
    };
    let mut touching = Vec::new();
    for i in 0..boxes.len() {
        for j in i + 1..boxes.len() {
            if box_contact(&boxes[i], &boxes[j], touching_margin_m) != BoxContact::Apart {
                let mut pair = [
                    demo.entities[i].instance_id.clone(),
                    demo.entities[j].instance_id.clone(),
                ];
                pair.sort();
                touching.push(pair);
            }
        }
    }
    touching.sort();
    let hand = demo.hand_index();
    FrameTruth {
        index,
        stamp_ns: stamp_of(index, demo.fps),
        objects: (0..hand).map(truth).collect(),
        hand: truth(hand),
        hand_box: image_box(&demo.camera, &boxes[hand]),
        touching,
    }
}

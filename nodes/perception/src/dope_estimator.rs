//! The DOPE pose estimator as plain logic (copper-style pre-process / model / post-process):
//! an rgb8 image in, object poses out. One DOPE-contract ONNX network per object class
//! (DOPE trains one per object): input `1 x 3 x H x W` RGB normalised with ImageNet's mean
//! and std after resizing to `input_height`; outputs 9 belief maps and 16 affinity fields at
//! stride 8 (told apart by their channel count). Poses come from the maps by DOPE's
//! post-processing and SQPnP (see `dope`); dimensions from the config (YCB by default).

use std::path::{Path, PathBuf};

use manigraph_msgs::{
    CameraInfo, ColorRGBA, Header, Image, Marker, MarkerArray, ObjectPose, ObjectPoseArray, Point,
    Pose, Quaternion, Vector3,
};
use serde::{Deserialize, Serialize};

use crate::depth_refine::{DepthRefineConfig, fit_to_depth, refine_along_ray};
use crate::dope::{DopeConfig, Maps, RobustPnpConfig, detect_cuboids, solve_pose_robust};
use crate::geometry::{Intrinsics, OrientedBox, rotate};
use crate::hand::DepthImage;
use crate::onnx::{OnnxError, OnnxNetwork, OnnxRuntime};

/// YCB object dimensions (cm, x / y / z) from DOPE's configuration.
pub const YCB_DIMENSIONS_CM: [(&str, [f64; 3]); 6] = [
    ("cracker_box", [16.4036, 21.3437, 7.1800]),
    ("sugar_box", [9.2677, 17.6253, 4.5134]),
    ("tomato_soup_can", [6.7659, 10.1855, 6.7714]),
    ("mustard_bottle", [9.6024, 19.1301, 5.8249]),
    ("potted_meat_can", [10.1647, 8.3543, 5.7601]),
    ("gelatin_box", [8.9183, 7.3115, 2.9983]),
];

const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// One object class and its network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DopeModelSpec {
    pub class_name: String,
    /// ONNX file (a user converts the released DOPE weights, or one we trained).
    pub network: PathBuf,
    /// Cuboid dimensions in cm (DOPE's unit); unset: the YCB table.
    #[serde(default)]
    pub dimensions_cm: Option<[f64; 3]>,
}

/// `dope:` section of the node config (unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DopeEstimatorConfig {
    pub models: Vec<DopeModelSpec>,
    /// Images are resized to this height first (DOPE's ROS node: 400).
    pub input_height: u32,
    pub postprocess: DopeConfig,
    /// Corners left out of the PnP when they disagree with the rest (off by default).
    pub robust_pnp: RobustPnpConfig,
    /// Slide each pose along its viewing ray onto the aligned depth (RGB-D); off: the
    /// colour-only DOPE pose.
    pub depth_refinement: DepthRefineConfig,
    /// Detections scoring below this (the centroid's belief) are dropped (0: DOPE's
    /// behaviour, every detection the post-processing finds).
    pub min_score: f32,
    /// Keeping an object already found: a detection below `min_score` is kept when its
    /// network found an object near it on a recent frame (off by default).
    pub tracked: TrackedScore,
    /// Two objects cannot share space: when two detected boxes (any classes) overlap by
    /// more than this share of the smaller one's volume, the lower-scoring one is dropped.
    /// Unset: no suppression.
    pub max_overlap: Option<f64>,
    /// The networks run on this many threads at once (each network on one ONNX Runtime
    /// thread); the output is the same for any number.
    pub network_threads: usize,
    /// Which networks run on a frame (default: all of them, as DOPE).
    pub schedule: NetworkSchedule,
}

/// A lower score for an object already being found (hysteresis, as trackers keep a track on
/// weaker detections than the ones that start it): a detection scoring at least `min_score`
/// (below the estimator's `min_score`) is kept when the same network kept a detection within
/// `radius_m` of it on one of the last `frames` frames. A network's belief in an object it
/// has been finding sinks when another object comes close (the apple beside the bowl: 0.49
/// for a bowl in plain view), and dropping it there reads as the object leaving.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrackedScore {
    /// Unset: off (every detection needs the estimator's `min_score`).
    pub min_score: Option<f32>,
    pub radius_m: f64,
    pub frames: u32,
}

impl Default for TrackedScore {
    fn default() -> Self {
        Self {
            min_score: None,
            radius_m: 0.05,
            frames: 30,
        }
    }
}

/// Where each network kept detections lately (for [`TrackedScore`]).
#[derive(Debug, Clone, Default, PartialEq)]
struct KeptPositions {
    /// Per network: (position, frame) of the detections it kept.
    recent: Vec<Vec<([f64; 3], u64)>>,
}

impl KeptPositions {
    fn new(networks: usize) -> Self {
        Self {
            recent: vec![Vec::new(); networks],
        }
    }

    /// Of network `index`'s detections on `frame`, those that pass `min_score`, or the lower
    /// tracked score near one of its recent positions; the kept ones become its recent
    /// positions.
    fn keep(
        &mut self,
        index: usize,
        frame: u64,
        detections: Vec<ObjectPose>,
        min_score: f32,
        tracked: &TrackedScore,
    ) -> Vec<ObjectPose> {
        let recent = &mut self.recent[index];
        recent.retain(|(_, seen)| frame - seen <= u64::from(tracked.frames));
        let position = |o: &ObjectPose| [o.pose.position.x, o.pose.position.y, o.pose.position.z];
        let kept: Vec<ObjectPose> = detections
            .into_iter()
            .filter(|o| {
                o.score >= min_score
                    || tracked.min_score.is_some_and(|low| o.score >= low)
                        && recent.iter().any(|(p, _)| {
                            let q = position(o);
                            let d2: f64 = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum();
                            d2.sqrt() <= tracked.radius_m
                        })
            })
            .collect();
        recent.extend(kept.iter().map(|o| (position(o), frame)));
        kept
    }
}

/// Which networks run on a frame. Most objects of a catalogue are not in a given scene, and
/// each network costs the same whether it finds its object or not: a network whose object
/// was found in one of the last `keep_running_frames` frames runs on every frame; the others
/// look for their object on every `search_every`-th frame only, staggered so that each
/// frame carries about the same share of the searches. Every network runs on the first
/// frame. `search_every: 1` runs every network on every frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkSchedule {
    pub search_every: u32,
    pub keep_running_frames: u32,
}

impl Default for NetworkSchedule {
    fn default() -> Self {
        Self {
            search_every: 1,
            keep_running_frames: 30,
        }
    }
}

/// When each network last found its object, and which networks run on the next frame.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScheduleState {
    schedule: NetworkSchedule,
    /// Frames processed so far (the number of the current one).
    frame: u64,
    /// Per network: the frame on which it last found its object.
    last_found: Vec<Option<u64>>,
}

impl ScheduleState {
    pub fn new(schedule: NetworkSchedule, networks: usize) -> Self {
        Self {
            schedule,
            frame: 0,
            last_found: vec![None; networks],
        }
    }

    /// Whether network `index` runs on the current frame.
    pub fn runs(&self, index: usize) -> bool {
        let every = u64::from(self.schedule.search_every.max(1));
        let recently_found = self.last_found[index]
            .is_some_and(|f| self.frame - f <= u64::from(self.schedule.keep_running_frames));
        // The first frame is a full search: what is in view from the start is then in the
        // first graph, not one to three frames later (which would read as an event).
        self.frame == 0
            || every == 1
            || recently_found
            || (self.frame + index as u64).is_multiple_of(every)
    }

    /// Records which networks found their object on the current frame and moves on to the
    /// next one.
    pub fn finish_frame(&mut self, found: impl IntoIterator<Item = usize>) {
        for index in found {
            self.last_found[index] = Some(self.frame);
        }
        self.frame += 1;
    }
}

impl Default for DopeEstimatorConfig {
    fn default() -> Self {
        Self {
            models: Vec::new(),
            input_height: 400,
            postprocess: DopeConfig::default(),
            robust_pnp: RobustPnpConfig::default(),
            depth_refinement: DepthRefineConfig::default(),
            min_score: 0.0,
            tracked: TrackedScore::default(),
            max_overlap: None,
            network_threads: 1,
            schedule: NetworkSchedule::default(),
        }
    }
}

/// Points of a 5 x 5 x 5 grid spread through a box (cell centres), camera frame.
fn interior_points(object: &OrientedBox) -> Vec<[f64; 3]> {
    let steps = 5;
    let mut points = Vec::with_capacity(steps * steps * steps);
    let offset = |i: usize, size: f64| ((i as f64 + 0.5) / steps as f64 - 0.5) * size;
    for i in 0..steps {
        for j in 0..steps {
            for k in 0..steps {
                let local = [
                    offset(i, object.size[0]),
                    offset(j, object.size[1]),
                    offset(k, object.size[2]),
                ];
                let r = rotate(object.rotation, local);
                points.push([0, 1, 2].map(|a| r[a] + object.center[a]));
            }
        }
    }
    points
}

/// Whether a camera-frame point lies inside a box.
fn contains(object: &OrientedBox, p: [f64; 3]) -> bool {
    let [x, y, z, w] = object.rotation;
    let local = rotate([-x, -y, -z, w], [0, 1, 2].map(|a| p[a] - object.center[a]));
    (0..3).all(|a| local[a].abs() <= object.size[a] / 2.0)
}

/// Share of the smaller box's volume inside the other (sampled on a grid; oriented boxes,
/// so two boxes stacked on each other overlap by 0).
pub fn overlap_of_smaller(a: &OrientedBox, b: &OrientedBox) -> f64 {
    let volume = |o: &OrientedBox| o.size.iter().product::<f64>();
    let (small, large) = if volume(a) <= volume(b) {
        (a, b)
    } else {
        (b, a)
    };
    let points = interior_points(small);
    points.iter().filter(|p| contains(large, **p)).count() as f64 / points.len() as f64
}

/// Drops, of every two detections overlapping by more than `max_overlap`, the lower-scoring
/// one (greedy from the best score; the survivors keep their order).
fn suppress_overlaps(objects: Vec<ObjectPose>, max_overlap: f64) -> Vec<ObjectPose> {
    let boxed: Vec<Option<OrientedBox>> = objects
        .iter()
        .map(|o| OrientedBox::from_pose(&o.pose, &o.dimensions))
        .collect();
    let mut order: Vec<usize> = (0..objects.len()).collect();
    order.sort_by(|&a, &b| objects[b].score.total_cmp(&objects[a].score));
    let mut kept: Vec<usize> = Vec::new();
    for i in order {
        let clashes = kept.iter().any(|&k| match (&boxed[i], &boxed[k]) {
            (Some(a), Some(b)) => overlap_of_smaller(a, b) > max_overlap,
            _ => false,
        });
        if !clashes {
            kept.push(i);
        }
    }
    kept.sort_unstable();
    let mut keep = vec![false; objects.len()];
    for k in kept {
        keep[k] = true;
    }
    objects
        .into_iter()
        .zip(keep)
        .filter_map(|(o, k)| k.then_some(o))
        .collect()
}

#[derive(Debug, thiserror::Error)]
pub enum DopeEstimatorError {
    #[error("no models configured (dope.models)")]
    NoModels,
    #[error("{class}: no dimensions given and not a YCB object ({known:?})")]
    NoDimensions {
        class: String,
        known: Vec<&'static str>,
    },
    #[error("{class}: {source}")]
    Network { class: String, source: OnnxError },
    #[error("{class}: the network gave no {what} output (outputs: {outputs:?})")]
    MissingOutput {
        class: String,
        what: &'static str,
        outputs: Vec<String>,
    },
    #[error("image: {0}")]
    Image(String),
    #[error("{class}: {message}")]
    Maps { class: String, message: String },
}

struct LoadedModel {
    class_name: String,
    size_m: [f64; 3],
    network: OnnxNetwork,
}

pub struct DopeEstimator {
    config: DopeEstimatorConfig,
    models: Vec<LoadedModel>,
    schedule: ScheduleState,
    kept: KeptPositions,
    /// How many networks ran on the last frame.
    networks_run: usize,
}

/// The pre-processed network input and the resize factor.
#[derive(Debug, Clone, PartialEq)]
pub struct NetworkInput {
    pub shape: [usize; 4],
    pub values: Vec<f32>,
    /// Resized pixels per original pixel.
    pub scale: f64,
}

/// Resizes (bilinear) to `height` and normalises an rgb8/bgr8 image into NCHW.
pub fn preprocess(image: &Image, height: u32) -> Result<NetworkInput, DopeEstimatorError> {
    let (w, h) = (image.width as usize, image.height as usize);
    let swap = match image.encoding.as_str() {
        "rgb8" => false,
        "bgr8" => true,
        other => {
            return Err(DopeEstimatorError::Image(format!(
                "encoding {other:?}: rgb8 or bgr8 expected"
            )));
        }
    };
    let step = image.step as usize;
    if w == 0 || h == 0 || step < w * 3 || image.data.len() < step * h {
        return Err(DopeEstimatorError::Image(format!(
            "{}x{} with step {} and {} bytes",
            image.width,
            image.height,
            image.step,
            image.data.len()
        )));
    }
    let scale = f64::from(height.max(8)) / h as f64;
    let (out_h, out_w) = (
        height.max(8) as usize,
        ((w as f64 * scale).round() as usize).max(8),
    );
    let plane = out_h * out_w;
    let mut values = vec![0.0f32; 3 * plane];
    for y in 0..out_h {
        let sy = ((y as f64 + 0.5) / scale - 0.5).clamp(0.0, (h - 1) as f64);
        let (y0, fy) = (sy.floor() as usize, sy - sy.floor());
        let y1 = (y0 + 1).min(h - 1);
        for x in 0..out_w {
            let sx = ((x as f64 + 0.5) / scale - 0.5).clamp(0.0, (w - 1) as f64);
            let (x0, fx) = (sx.floor() as usize, sx - sx.floor());
            let x1 = (x0 + 1).min(w - 1);
            for c in 0..3 {
                let channel = if swap { 2 - c } else { c };
                let at = |yy: usize, xx: usize| f64::from(image.data[yy * step + xx * 3 + channel]);
                let top = at(y0, x0) * (1.0 - fx) + at(y0, x1) * fx;
                let bottom = at(y1, x0) * (1.0 - fx) + at(y1, x1) * fx;
                let v = (top * (1.0 - fy) + bottom * fy) as f32 / 255.0;
                values[c * plane + y * out_w + x] = (v - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
            }
        }
    }
    Ok(NetworkInput {
        shape: [1, 3, out_h, out_w],
        values,
        scale,
    })
}

/// Intrinsics from a CameraInfo's projection matrix (rectified images).
pub fn intrinsics_of(info: &CameraInfo) -> Option<Intrinsics> {
    (info.p[0] > 0.0 && info.p[5] > 0.0).then(|| Intrinsics {
        fx: info.p[0],
        fy: info.p[5],
        cx: info.p[2],
        cy: info.p[6],
    })
}

impl DopeEstimator {
    pub fn new(
        config: DopeEstimatorConfig,
        runtime: &OnnxRuntime,
    ) -> Result<Self, DopeEstimatorError> {
        if config.models.is_empty() {
            return Err(DopeEstimatorError::NoModels);
        }
        let mut models = Vec::new();
        for spec in &config.models {
            let size_cm = match spec.dimensions_cm {
                Some(d) => d,
                None => YCB_DIMENSIONS_CM
                    .iter()
                    .find(|(name, _)| *name == spec.class_name)
                    .map(|(_, d)| *d)
                    .ok_or_else(|| DopeEstimatorError::NoDimensions {
                        class: spec.class_name.clone(),
                        known: YCB_DIMENSIONS_CM.iter().map(|(n, _)| *n).collect(),
                    })?,
            };
            let network = runtime
                .network(Path::new(&spec.network))
                .map_err(|source| DopeEstimatorError::Network {
                    class: spec.class_name.clone(),
                    source,
                })?;
            models.push(LoadedModel {
                class_name: spec.class_name.clone(),
                // cm -> m: the solved translation is then in metres directly.
                size_m: size_cm.map(|d| d / 100.0),
                network,
            });
        }
        let schedule = ScheduleState::new(config.schedule, models.len());
        let kept = KeptPositions::new(models.len());
        Ok(Self {
            config,
            models,
            schedule,
            kept,
            networks_run: 0,
        })
    }

    /// How many networks ran on the last frame (all of them unless `schedule` says
    /// otherwise).
    pub fn networks_run(&self) -> usize {
        self.networks_run
    }

    /// Every configured object found in `image` (camera from `camera`).
    pub fn process(
        &mut self,
        image: &Image,
        camera: &Intrinsics,
    ) -> Result<ObjectPoseArray, DopeEstimatorError> {
        self.process_with_depth(image, camera, None)
    }

    /// As [`Self::process`], each pose refined on `depth` (aligned to `image`) when
    /// `depth_refinement.enabled`; a pose the depth cannot confirm stays as found.
    pub fn process_with_depth(
        &mut self,
        image: &Image,
        camera: &Intrinsics,
        depth: Option<&DepthImage<'_>>,
    ) -> Result<ObjectPoseArray, DopeEstimatorError> {
        let input = preprocess(image, self.config.input_height)?;
        let config = &self.config;
        let schedule = &self.schedule;
        let mut running: Vec<(usize, &mut LoadedModel)> = self
            .models
            .iter_mut()
            .enumerate()
            .filter(|(index, _)| schedule.runs(*index))
            .collect();
        self.networks_run = running.len();
        let threads = config.network_threads.clamp(1, running.len().max(1));
        let per_model: Vec<(usize, Result<Vec<ObjectPose>, DopeEstimatorError>)> = if threads == 1 {
            running
                .iter_mut()
                .map(|(index, model)| (*index, detect_with(model, &input, config, camera, depth)))
                .collect()
        } else {
            // Each thread takes a contiguous share of the networks; results are joined in
            // model order, so the output is that of one thread.
            let share = running.len().div_ceil(threads);
            std::thread::scope(|scope| {
                let workers: Vec<_> = running
                    .chunks_mut(share)
                    .map(|models| {
                        let input = &input;
                        scope.spawn(move || {
                            models
                                .iter_mut()
                                .map(|(index, model)| {
                                    (*index, detect_with(model, input, config, camera, depth))
                                })
                                .collect::<Vec<_>>()
                        })
                    })
                    .collect();
                workers
                    .into_iter()
                    .flat_map(|worker| {
                        worker
                            .join()
                            .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
                    })
                    .collect()
            })
        };
        let frame = self.schedule.frame;
        let mut objects = Vec::new();
        let mut found_by = Vec::new();
        for (index, found) in per_model {
            let kept = self.kept.keep(
                index,
                frame,
                found?,
                self.config.min_score,
                &self.config.tracked,
            );
            if !kept.is_empty() {
                found_by.push(index);
            }
            objects.extend(kept);
        }
        self.schedule.finish_frame(found_by);
        if let Some(max_overlap) = self.config.max_overlap {
            objects = suppress_overlaps(objects, max_overlap);
        }
        Ok(ObjectPoseArray {
            header: image.header.clone(),
            objects,
        })
    }
}

/// The objects one network finds in the pre-processed image (DOPE's post-processing,
/// PnP, then the depth refinement when enabled).
fn detect_with(
    model: &mut LoadedModel,
    input: &NetworkInput,
    config: &DopeEstimatorConfig,
    camera: &Intrinsics,
    depth: Option<&DepthImage<'_>>,
) -> Result<Vec<ObjectPose>, DopeEstimatorError> {
    let mut objects = Vec::new();
    let class = model.class_name.clone();
    let outputs = model
        .network
        .run(&input.shape, &input.values)
        .map_err(|source| DopeEstimatorError::Network {
            class: class.clone(),
            source,
        })?;
    let find = |channels: usize, what: &'static str| {
        outputs
            .iter()
            .find(|o| o.shape.len() == 4 && o.shape[1] == channels)
            .ok_or_else(|| DopeEstimatorError::MissingOutput {
                class: class.clone(),
                what,
                outputs: outputs
                    .iter()
                    .map(|o| format!("{} {:?}", o.name, o.shape))
                    .collect(),
            })
    };
    let beliefs = find(9, "9-channel belief map")?;
    let affinities = find(16, "16-channel affinity field")?;
    let detections = detect_cuboids(&maps_of(beliefs), &maps_of(affinities), &config.postprocess)
        .map_err(|e| DopeEstimatorError::Maps {
        class: class.clone(),
        message: e.to_string(),
    })?;
    // The score filter itself is `KeptPositions::keep`, which knows the recent positions.
    let lowest = config
        .tracked
        .min_score
        .map_or(config.min_score, |low| low.min(config.min_score));
    let mut k = 0;
    for mut detection in detections {
        if detection.score < lowest {
            continue;
        }
        // Undo the resize: network pixels -> image pixels.
        for point in detection.points.iter_mut().flatten() {
            *point = [point[0] / input.scale, point[1] / input.scale];
        }
        let Some(pose) = solve_pose_robust(&detection, model.size_m, camera, &config.robust_pnp)
        else {
            continue;
        };
        let mut found = OrientedBox {
            center: pose.translation,
            rotation: pose.quaternion(),
            size: model.size_m,
        };
        if let (true, Some(depth)) = (config.depth_refinement.enabled, depth) {
            if let Some(r) = refine_along_ray(&found, depth, camera, &config.depth_refinement) {
                found = r.refined;
            }
            if config.depth_refinement.fit_pose
                && let Some(fitted) = fit_to_depth(&found, depth, camera, &config.depth_refinement)
            {
                found = fitted;
            }
        }
        let q = found.rotation;
        let [x, y, z] = found.center;
        objects.push(ObjectPose {
            class_name: class.clone(),
            instance_id: format!("{class}_{k}"),
            pose: Pose {
                position: Point { x, y, z },
                orientation: Quaternion {
                    x: q[0],
                    y: q[1],
                    z: q[2],
                    w: q[3],
                },
            },
            dimensions: Vector3 {
                x: model.size_m[0],
                y: model.size_m[1],
                z: model.size_m[2],
            },
            projected_cuboid: detection
                .points
                .iter()
                .map(|p| {
                    let [u, v] = p.unwrap_or([f64::NAN; 2]);
                    Point { x: u, y: v, z: 0.0 }
                })
                .collect(),
            score: detection.score,
        });
        k += 1;
    }
    Ok(objects)
}

fn maps_of(output: &crate::onnx::Output) -> Maps<'_> {
    Maps {
        data: &output.values,
        channels: output.shape[1],
        height: output.shape[2],
        width: output.shape[3],
    }
}

/// A translucent cube per detected object (as DOPE's ROS node publishes).
pub fn object_markers(poses: &ObjectPoseArray) -> MarkerArray {
    let mut markers = vec![Marker {
        header: poses.header.clone(),
        ns: "object_poses".into(),
        action: Marker::DELETEALL,
        ..Marker::default()
    }];
    for (i, object) in poses.objects.iter().enumerate() {
        markers.push(Marker {
            header: poses.header.clone(),
            ns: "object_poses".into(),
            id: i as i32 + 1,
            r#type: Marker::CUBE,
            action: Marker::ADD,
            pose: object.pose.clone(),
            scale: object.dimensions.clone(),
            color: ColorRGBA {
                r: 0.1,
                g: 0.8,
                b: 0.3,
                a: 0.5,
            },
            text: object.class_name.clone(),
            ..Marker::default()
        });
    }
    MarkerArray { markers }
}

/// Header of an empty result (for frames without usable input).
pub fn empty_result(header: Header) -> ObjectPoseArray {
    ObjectPoseArray {
        header,
        objects: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(class: &str, x: f64, size: f64, score: f32) -> ObjectPose {
        ObjectPose {
            class_name: class.into(),
            instance_id: format!("{class}_0"),
            pose: Pose {
                position: Point { x, y: 0.0, z: 0.6 },
                orientation: Quaternion {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    w: 1.0,
                },
            },
            dimensions: Vector3 {
                x: size,
                y: size,
                z: size,
            },
            projected_cuboid: Vec::new(),
            score,
        }
    }

    #[test]
    fn a_weaker_detection_is_kept_only_near_an_object_the_network_was_finding() {
        let tracked = TrackedScore {
            min_score: Some(0.4),
            radius_m: 0.05,
            frames: 3,
        };
        let mut kept = KeptPositions::new(2);
        let scores = |found: &[ObjectPose]| found.iter().map(|o| o.score).collect::<Vec<_>>();
        // Frame 0: nothing found yet, so 0.45 is too weak; 0.6 starts the object.
        let found = kept.keep(0, 0, vec![pose("bowl", 0.0, 0.15, 0.45)], 0.5, &tracked);
        assert!(found.is_empty());
        let found = kept.keep(0, 1, vec![pose("bowl", 0.0, 0.15, 0.6)], 0.5, &tracked);
        assert_eq!(scores(&found), [0.6]);
        // Next frames: 0.45 two cm away is kept (and keeps the object going); 0.45 twenty
        // cm away, or below the tracked score, is not; another network has no object yet.
        let found = kept.keep(
            0,
            2,
            vec![
                pose("bowl", 0.02, 0.15, 0.45),
                pose("bowl", 0.2, 0.15, 0.45),
                pose("bowl", 0.0, 0.15, 0.3),
            ],
            0.5,
            &tracked,
        );
        assert_eq!(found.len(), 1);
        assert_eq!(found[0].pose.position.x, 0.02);
        assert!(
            kept.keep(1, 2, vec![pose("apple", 0.0, 0.06, 0.45)], 0.5, &tracked)
                .is_empty()
        );
        let found = kept.keep(0, 5, vec![pose("bowl", 0.03, 0.15, 0.45)], 0.5, &tracked);
        assert_eq!(scores(&found), [0.45]);
        // More than `frames` frames without a kept detection: the object has to start again.
        let found = kept.keep(0, 9, vec![pose("bowl", 0.03, 0.15, 0.45)], 0.5, &tracked);
        assert!(found.is_empty());
        // Off (the default): the plain min_score.
        let mut plain = KeptPositions::new(1);
        let off = TrackedScore::default();
        plain.keep(0, 0, vec![pose("bowl", 0.0, 0.15, 0.6)], 0.5, &off);
        assert!(
            plain
                .keep(0, 1, vec![pose("bowl", 0.0, 0.15, 0.45)], 0.5, &off)
                .is_empty()
        );
    }

    #[test]
    fn every_network_searches_once_in_search_every_frames_and_found_ones_keep_running() {
        let schedule = NetworkSchedule {
            search_every: 4,
            keep_running_frames: 2,
        };
        let mut state = ScheduleState::new(schedule, 10);
        assert!(
            (0..10).all(|i| state.runs(i)),
            "the first frame is a full search"
        );
        state.finish_frame([]);
        let mut searched = [0u32; 10];
        for _frame in 1..5 {
            let running: Vec<usize> = (0..10).filter(|&i| state.runs(i)).collect();
            // Ten networks over four frames: two or three search on each.
            assert!((2..=3).contains(&running.len()), "{running:?}");
            for &i in &running {
                searched[i] += 1;
            }
            state.finish_frame([]);
        }
        assert_eq!(searched, [1; 10]);
        // Frame 5: network 3 searches (5 + 3 is a multiple of 4) and finds its object.
        assert!(state.runs(3));
        state.finish_frame([3]);
        let runs_3: Vec<bool> = (6..11)
            .map(|_| {
                let runs = state.runs(3);
                state.finish_frame([]);
                runs
            })
            .collect();
        // Frames 6 and 7 are within two frames of the find; 8 is not; 9 is its next search;
        // 10 neither.
        assert_eq!(runs_3, [true, true, false, true, false]);
        // search_every 1: everything, always.
        let mut all = ScheduleState::new(NetworkSchedule::default(), 3);
        all.finish_frame([]);
        assert!((0..3).all(|i| all.runs(i)));
    }

    #[test]
    fn overlapping_detections_keep_the_best_scoring_one() {
        let a = OrientedBox::from_pose(
            &pose("a", 0.0, 0.1, 1.0).pose,
            &pose("a", 0.0, 0.1, 1.0).dimensions,
        )
        .expect("valid");
        let b = OrientedBox {
            center: [0.05, 0.0, 0.6],
            ..a
        };
        // Half of each 10 cm cube lies in the other (3 of the grid's 5 layers, 0.6, as
        // sampled).
        assert!((overlap_of_smaller(&a, &b) - 0.6).abs() < 1e-9);
        // Stacked and turned: no overlap, though their axis-aligned bounds would overlap.
        // Tilted 45 degrees about x (as the camera sees the table), the second cube 10.1 cm
        // along the first one's own z axis (camera (0, -sin 45, cos 45)).
        let half = std::f64::consts::FRAC_PI_8;
        let tilted = OrientedBox {
            rotation: [half.sin(), 0.0, 0.0, half.cos()],
            ..a
        };
        let along = 0.101 * std::f64::consts::FRAC_1_SQRT_2;
        let on_top = OrientedBox {
            center: [0.0, -along, 0.6 + along],
            ..tilted
        };
        assert_eq!(overlap_of_smaller(&tilted, &on_top), 0.0);
        let kept = suppress_overlaps(
            vec![
                pose("box", 0.0, 0.07, 0.9),
                pose("cup", 0.01, 0.09, 0.3),
                pose("cup", 0.3, 0.09, 0.2),
            ],
            0.3,
        );
        let kept: Vec<(&str, f32)> = kept
            .iter()
            .map(|o| (o.class_name.as_str(), o.score))
            .collect();
        // The phantom cup inside the box goes; the cup elsewhere stays, order kept.
        assert_eq!(kept, vec![("box", 0.9), ("cup", 0.2)]);
    }
}

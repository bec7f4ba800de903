//! A test source of detections: the generator's exact object poses and hand boxes, with
//! configurable Gaussian noise and dropped frames, as the same messages `dope_pose` and
//! `hand_box` publish. It stands in for the trained networks (the next issue replaces it).

use manigraph_msgs::{
    HandDetection, Header, ObjectPose, ObjectPoseArray, Point, Pose, Quaternion, Time, Vector3,
};
use nalgebra::{UnitQuaternion, Vector3 as V3};
use serde::{Deserialize, Serialize};

use crate::script::SeededRandom;
use crate::truth::{BoxTruth, DemoTruth, FrameTruth};

/// Noise and drops (YAML `detections:`; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NoiseConfig {
    /// Standard deviation of each object position coordinate (metres).
    pub position_noise_m: f64,
    /// Standard deviation of the rotation angle about a random axis (degrees).
    pub rotation_noise_deg: f64,
    /// Standard deviation of each hand position coordinate (metres).
    pub hand_position_noise_m: f64,
    /// Standard deviation of each hand box edge (pixels).
    pub hand_box_noise_px: f64,
    /// Chance that a frame gets no detections at all.
    pub drop_probability: f64,
    /// Objects covering fewer pixels are not reported (0: every object, even hidden).
    pub min_visible_pixels: u32,
    pub seed: u64,
}

impl Default for NoiseConfig {
    /// The default noise: about what DOPE reaches on its own objects (a few mm, ~1 degree)
    /// and a hand box within a few pixels; 2 % of frames dropped.
    fn default() -> Self {
        Self {
            position_noise_m: 0.002,
            rotation_noise_deg: 1.0,
            hand_position_noise_m: 0.003,
            hand_box_noise_px: 1.5,
            drop_probability: 0.02,
            min_visible_pixels: 0,
            seed: 0,
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DetectionError {
    #[error("no ground-truth frame of {recording} within half a period of stamp {stamp_ns} ns")]
    NoFrame { recording: String, stamp_ns: i64 },
    #[error("noise settings must be finite and non-negative, drop_probability in [0, 1]")]
    BadNoise,
}

/// One frame's detections.
#[derive(Debug, Clone, PartialEq)]
pub struct Detections {
    pub objects: ObjectPoseArray,
    pub hand: HandDetection,
}

/// A hand seen over less than this (pixels across, at the image border) is not detected.
const MIN_HAND_BOX_PX: f64 = 4.0;

pub struct GroundTruthDetector {
    truth: DemoTruth,
    noise: NoiseConfig,
    random: SeededRandom,
}

fn point(p: [f64; 3]) -> Point {
    Point {
        x: p[0],
        y: p[1],
        z: p[2],
    }
}

impl GroundTruthDetector {
    pub fn new(truth: DemoTruth, noise: NoiseConfig) -> Result<Self, DetectionError> {
        let values = [
            noise.position_noise_m,
            noise.rotation_noise_deg,
            noise.hand_position_noise_m,
            noise.hand_box_noise_px,
        ];
        if values.iter().any(|v| !v.is_finite() || *v < 0.0)
            || !(0.0..=1.0).contains(&noise.drop_probability)
        {
            return Err(DetectionError::BadNoise);
        }
        Ok(Self {
            random: SeededRandom::new(noise.seed),
            truth,
            noise,
        })
    }

    pub fn truth(&self) -> &DemoTruth {
        &self.truth
    }

    /// The detections for the image captured at `stamp` (`Ok(None)`: a dropped frame).
    pub fn process(
        &mut self,
        stamp: &Time,
        frame_id: &str,
    ) -> Result<Option<Detections>, DetectionError> {
        let stamp_ns = stamp.to_nanos();
        let frame =
            self.truth
                .frame_at(stamp_ns)
                .cloned()
                .ok_or_else(|| DetectionError::NoFrame {
                    recording: self.truth.recording_id.clone(),
                    stamp_ns,
                })?;
        if self.random.unit() < self.noise.drop_probability {
            return Ok(None);
        }
        let header = Header {
            stamp: stamp.clone(),
            frame_id: frame_id.into(),
        };
        Ok(Some(Detections {
            objects: ObjectPoseArray {
                header: header.clone(),
                objects: self.objects(&frame),
            },
            hand: self.hand(&frame, header),
        }))
    }

    fn noisy_box(&mut self, b: &BoxTruth) -> ([f64; 3], [f64; 4]) {
        let sigma = self.noise.position_noise_m;
        let position = b.position.map(|p| p + sigma * self.random.normal());
        let axis = V3::new(
            self.random.normal(),
            self.random.normal(),
            self.random.normal(),
        );
        let angle = self.noise.rotation_noise_deg.to_radians() * self.random.normal();
        let [x, y, z, w] = b.orientation;
        let mut rotation = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
        if axis.norm() > 1e-9 {
            rotation = UnitQuaternion::from_scaled_axis(axis.normalize() * angle) * rotation;
        }
        (position, [rotation.i, rotation.j, rotation.k, rotation.w])
    }

    fn objects(&mut self, frame: &FrameTruth) -> Vec<ObjectPose> {
        let intrinsics = self.truth.camera.intrinsics();
        let specs = self.truth.objects.clone();
        let mut out = Vec::new();
        for (spec, b) in specs.iter().zip(&frame.objects) {
            if b.visible_pixels < self.noise.min_visible_pixels {
                continue;
            }
            let (position, rotation) = self.noisy_box(b);
            let noisy = BoxTruth {
                position,
                orientation: rotation,
                ..b.clone()
            }
            .oriented_box(spec.size);
            let projected_cuboid = noisy
                .cuboid_points()
                .iter()
                .map(|c| {
                    let [u, v] = intrinsics.project(*c).unwrap_or([f64::NAN; 2]);
                    Point { x: u, y: v, z: 0.0 }
                })
                .collect();
            out.push(ObjectPose {
                class_name: spec.class_name.clone(),
                instance_id: spec.instance_id.clone(),
                pose: Pose {
                    position: point(position),
                    orientation: Quaternion {
                        x: rotation[0],
                        y: rotation[1],
                        z: rotation[2],
                        w: rotation[3],
                    },
                },
                dimensions: Vector3 {
                    x: spec.size[0],
                    y: spec.size[1],
                    z: spec.size[2],
                },
                projected_cuboid,
                score: 1.0,
            });
        }
        out
    }

    fn hand(&mut self, frame: &FrameTruth, header: Header) -> HandDetection {
        let sigma = self.noise.hand_box_noise_px;
        let mut image_box = frame
            .hand_box
            .map(|v| (v + sigma * self.random.normal()) as f32);
        if image_box[2] < image_box[0] {
            image_box.swap(0, 2);
        }
        if image_box[3] < image_box[1] {
            image_box.swap(1, 3);
        }
        let sigma = self.noise.hand_position_noise_m;
        let position = frame
            .hand
            .position
            .map(|p| p + sigma * self.random.normal());
        // Judged on the true box: noise must not make a hand outside the view seen.
        let [x0, y0, x1, y1] = frame.hand_box;
        let visible = frame.hand.visible_pixels > 0
            && x1 - x0 >= MIN_HAND_BOX_PX
            && y1 - y0 >= MIN_HAND_BOX_PX;
        HandDetection {
            header,
            r#box: image_box,
            keypoints: Vec::new(),
            position: point(position),
            position_valid: visible,
            score: if visible { 1.0 } else { 0.0 },
        }
    }
}

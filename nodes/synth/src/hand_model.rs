//! The articulated hand: a palm and five three-segment fingers drawn as small cuboids,
//! posed by a finger curl, a finger spread and a thumb angle, with the 21 keypoints of the
//! OpenPose hand layout (0 wrist; then thumb, index, middle, ring, little finger, 4 each
//! from base to tip) at the joint centres. A right hand, palm down, fingers along its
//! local +y, thumb towards -x; it fits (the thumb aside) in the hand proxy's cuboid
//! (`HAND_SIZE`), which stays the hand's volume for touching relations.

use manigraph_perception::geometry::OrientedBox;
use nalgebra::{Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::scene::{Camera, Placement};

/// The hand's articulation; every value in [0, 1].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandPose {
    /// Finger flexion (0 straight, 1 fingers bent down about 50 degrees at the tips).
    pub curl: f64,
    /// Fingers fanned apart (0 together, 1 spread about 20 degrees each side).
    pub spread: f64,
    /// Thumb swung out from the palm.
    pub thumb: f64,
}

impl HandPose {
    /// A relaxed half-open hand.
    pub const RELAXED: Self = Self {
        curl: 0.3,
        spread: 0.4,
        thumb: 0.5,
    };
}

/// Number of keypoints (OpenPose hand layout).
pub const HAND_KEYPOINTS: usize = 21;

/// One rigid piece of the hand in the hand's own frame (origin: the proxy cuboid's centre).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandPart {
    pub center: Vector3<f64>,
    pub rotation: Rotation3<f64>,
    pub size: [f64; 3],
}

/// Finger bases (knuckles) across the hand, index to little finger, their segment lengths
/// (base to tip) and widths (metres).
const FINGER_BASE_X: [f64; 4] = [-0.026, -0.009, 0.008, 0.025];
const FINGER_BASE_Y: f64 = 0.005;
const FINGER_BASE_Z: f64 = 0.002;
const FINGER_SEGMENTS: [[f64; 3]; 4] = [
    [0.018, 0.013, 0.010],
    [0.020, 0.014, 0.011],
    [0.019, 0.013, 0.010],
    [0.015, 0.010, 0.009],
];
const FINGER_WIDTH: [f64; 4] = [0.015, 0.016, 0.015, 0.013];
const FINGER_THICKNESS: f64 = 0.013;
/// Fan direction of each finger per unit of spread (radians about the hand's z).
const FINGER_FAN: [f64; 4] = [0.2, 0.07, -0.07, -0.2];
/// Flexion per joint per unit of curl (radians, cumulative along the finger).
const JOINT_FLEXION: [f64; 3] = [0.25, 0.35, 0.3];
const THUMB_BASE: [f64; 3] = [-0.022, -0.038, -0.002];
const THUMB_SEGMENTS: [f64; 3] = [0.018, 0.015, 0.012];
const THUMB_WIDTH: f64 = 0.016;
const PALM_CENTER: [f64; 3] = [0.0, -0.0225, 0.0];
const PALM_SIZE: [f64; 3] = [0.07, 0.055, 0.022];
const WRIST: [f64; 3] = [0.0, -0.05, 0.0];

/// Direction of a segment: the hand's +y pitched down by `flexion`, then turned by `fan`
/// about z; and the rotation that takes +y there.
fn segment_frame(fan: f64, flexion: f64) -> (Vector3<f64>, Rotation3<f64>) {
    let rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), fan)
        * Rotation3::from_axis_angle(&Vector3::x_axis(), -flexion);
    (rotation * Vector3::y(), rotation)
}

/// A chain of segments from `base`: its joints (base first, tip last) and its parts.
fn chain(
    base: Vector3<f64>,
    fan: f64,
    flexions: [f64; 3],
    lengths: [f64; 3],
    width: f64,
) -> ([Vector3<f64>; 4], Vec<HandPart>) {
    let mut joints = [base; 4];
    let mut parts = Vec::with_capacity(3);
    let mut flexion = 0.0;
    for k in 0..3 {
        flexion += flexions[k];
        let (direction, rotation) = segment_frame(fan, flexion);
        joints[k + 1] = joints[k] + direction * lengths[k];
        parts.push(HandPart {
            center: joints[k] + direction * (lengths[k] / 2.0),
            rotation,
            size: [width, lengths[k], FINGER_THICKNESS],
        });
    }
    (joints, parts)
}

/// The hand's keypoints and parts in its own frame.
pub fn hand_geometry(pose: &HandPose) -> ([Vector3<f64>; HAND_KEYPOINTS], Vec<HandPart>) {
    let clamp = |v: f64| v.clamp(0.0, 1.0);
    let (curl, spread, thumb) = (clamp(pose.curl), clamp(pose.spread), clamp(pose.thumb));
    let mut keypoints = [Vector3::from(WRIST); HAND_KEYPOINTS];
    let mut parts = vec![HandPart {
        center: Vector3::from(PALM_CENTER),
        rotation: Rotation3::identity(),
        size: PALM_SIZE,
    }];
    // The thumb swings from along the hand's side (0.35 rad off +y) to well out (0.85).
    let thumb_fan = 0.35 + 0.5 * thumb;
    let (joints, thumb_parts) = chain(
        Vector3::from(THUMB_BASE),
        thumb_fan,
        [0.15, 0.1 + 0.2 * curl, 0.1 + 0.2 * curl],
        THUMB_SEGMENTS,
        THUMB_WIDTH,
    );
    keypoints[1..5].copy_from_slice(&joints);
    parts.extend(thumb_parts);
    for finger in 0..4 {
        let base = Vector3::new(FINGER_BASE_X[finger], FINGER_BASE_Y, FINGER_BASE_Z);
        let (joints, finger_parts) = chain(
            base,
            FINGER_FAN[finger] * spread,
            JOINT_FLEXION.map(|f| f * curl),
            FINGER_SEGMENTS[finger],
            FINGER_WIDTH[finger],
        );
        let first = 5 + 4 * finger;
        keypoints[first..first + 4].copy_from_slice(&joints);
        parts.extend(finger_parts);
    }
    (keypoints, parts)
}

/// The hand's rotation in the world (yaw about z, as every entity).
fn hand_rotation(placement: &Placement) -> Rotation3<f64> {
    Rotation3::from_axis_angle(&Vector3::z_axis(), placement.yaw)
}

/// The 21 keypoints in the camera frame.
pub fn camera_keypoints(
    camera: &Camera,
    placement: &Placement,
    pose: &HandPose,
) -> [Vector3<f64>; HAND_KEYPOINTS] {
    let (local, _) = hand_geometry(pose);
    let rotation = hand_rotation(placement);
    let origin = Vector3::from(placement.position);
    local.map(|p| camera.to_camera(&(origin + rotation * p)))
}

/// The hand's parts as camera-frame boxes (for the renderer).
pub fn camera_parts(camera: &Camera, placement: &Placement, pose: &HandPose) -> Vec<OrientedBox> {
    let (_, parts) = hand_geometry(pose);
    let rotation = hand_rotation(placement);
    let origin = Vector3::from(placement.position);
    parts
        .iter()
        .map(|part| {
            let center = camera.to_camera(&(origin + rotation * part.center));
            let q = UnitQuaternion::from_rotation_matrix(
                &(camera.rotation() * rotation * part.rotation),
            );
            OrientedBox {
                center: [center.x, center.y, center.z],
                rotation: [q.i, q.j, q.k, q.w],
                size: part.size,
            }
        })
        .collect()
}

/// The keypoints projected to pixels (`None` behind the camera).
pub fn project_keypoints(
    camera: &Camera,
    keypoints: &[Vector3<f64>; HAND_KEYPOINTS],
) -> [Option<[f64; 2]>; HAND_KEYPOINTS] {
    let intrinsics = camera.intrinsics();
    keypoints.map(|p| intrinsics.project([p.x, p.y, p.z]))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keypoints_follow_the_openpose_layout_and_the_pose() {
        let (open, _) = hand_geometry(&HandPose {
            curl: 0.0,
            spread: 0.0,
            thumb: 0.0,
        });
        // Straight fingers: each finger's joints run along +y at its knuckle's x.
        for finger in 0..4 {
            let joints = &open[5 + 4 * finger..9 + 4 * finger];
            for pair in joints.windows(2) {
                assert!(pair[1].y > pair[0].y);
                assert!((pair[1].x - pair[0].x).abs() < 1e-12);
            }
        }
        // Index finger (5..9) on the thumb's side (-x), little finger (17..21) opposite.
        assert!(open[8].x < open[12].x && open[12].x < open[20].x);
        assert!(open[4].x < open[8].x, "thumb tip outside the index finger");
        let (curled, parts) = hand_geometry(&HandPose {
            curl: 1.0,
            spread: 1.0,
            thumb: 1.0,
        });
        assert!(curled[12].z < open[12].z - 0.01, "curled tips go down");
        assert!(
            curled[8].x < open[8].x && curled[20].x > open[20].x,
            "spread"
        );
        assert!(curled[4].x < open[4].x, "thumb swung out");
        assert_eq!(parts.len(), 1 + 15);
        // The wrist is the same in every pose.
        assert_eq!(curled[0], open[0]);
    }
}

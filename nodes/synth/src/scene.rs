//! The scene: a table (world z = 0 is its top, z up), cuboid entities posed by a position
//! and a yaw about z, and a pinhole camera looking at the table. Poses convert to the camera
//! frame (OpenCV: x right, y down, z forward) that detectors report in.

use manigraph_perception::geometry::{Intrinsics, OrientedBox};
use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use crate::hand_model::HandPose;

/// A pinhole camera (no distortion) at `eye` looking at `target`, world z up.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Camera {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub eye: [f64; 3],
    pub target: [f64; 3],
}

impl Camera {
    /// A camera at `width` x `height` with a ~60 degree horizontal field of view, 50 cm in
    /// front of and 55 cm above the table centre (a tripod facing the demonstrator).
    pub fn default_for(width: u32, height: u32) -> Self {
        let fx = 0.87 * f64::from(width);
        Self {
            width,
            height,
            fx,
            fy: fx,
            cx: f64::from(width) / 2.0,
            cy: f64::from(height) / 2.0,
            eye: [0.0, -0.50, 0.55],
            target: [0.05, 0.05, 0.05],
        }
    }

    pub fn intrinsics(&self) -> Intrinsics {
        Intrinsics {
            fx: self.fx,
            fy: self.fy,
            cx: self.cx,
            cy: self.cy,
        }
    }

    /// Rotation world -> camera (rows: the camera's x right, y down, z forward in world).
    pub fn rotation(&self) -> Rotation3<f64> {
        let eye = Vector3::from(self.eye);
        let forward = (Vector3::from(self.target) - eye).normalize();
        let right = forward.cross(&Vector3::z()).normalize();
        let down = forward.cross(&right);
        Rotation3::from_matrix_unchecked(Matrix3::from_rows(&[
            right.transpose(),
            down.transpose(),
            forward.transpose(),
        ]))
    }

    /// A world point in the camera frame.
    pub fn to_camera(&self, world: &Vector3<f64>) -> Vector3<f64> {
        self.rotation() * (world - Vector3::from(self.eye))
    }
}

/// An object of the generator's catalogue: fixed dimensions (a pose estimator like DOPE
/// knows its objects' sizes) and base colour.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ObjectModel {
    pub name: &'static str,
    /// Full extents x, y, z (metres; z up on the table).
    pub size: [f64; 3],
    pub color: [u8; 3],
}

/// Every object the scripted demonstrations use.
pub const OBJECT_MODELS: [ObjectModel; 15] = [
    ObjectModel {
        name: "cleaver",
        size: [0.16, 0.03, 0.07],
        color: [90, 90, 100],
    },
    ObjectModel {
        name: "cucumber",
        size: [0.20, 0.045, 0.045],
        color: [40, 150, 60],
    },
    ObjectModel {
        name: "knife",
        size: [0.20, 0.02, 0.05],
        color: [150, 150, 160],
    },
    ObjectModel {
        name: "bread",
        size: [0.13, 0.10, 0.08],
        color: [200, 150, 80],
    },
    ObjectModel {
        name: "bowl",
        size: [0.15, 0.15, 0.07],
        color: [200, 60, 50],
    },
    ObjectModel {
        name: "ball",
        size: [0.05, 0.05, 0.05],
        color: [240, 210, 40],
    },
    ObjectModel {
        name: "small_box",
        size: [0.07, 0.07, 0.06],
        color: [50, 90, 200],
    },
    ObjectModel {
        name: "big_box",
        size: [0.11, 0.11, 0.06],
        color: [60, 170, 170],
    },
    ObjectModel {
        name: "spoon",
        size: [0.025, 0.025, 0.14],
        color: [180, 180, 190],
    },
    ObjectModel {
        name: "cup",
        size: [0.09, 0.09, 0.08],
        color: [240, 240, 235],
    },
    ObjectModel {
        name: "liquid",
        size: [0.075, 0.075, 0.05],
        color: [120, 70, 30],
    },
    // Added after the first DOPE network was trained: training images draw their
    // distractors from the models above only (`TRAINING_DISTRACTORS`), so they stay the same.
    ObjectModel {
        name: "apple",
        size: [0.065, 0.065, 0.055],
        color: [200, 30, 40],
    },
    ObjectModel {
        name: "carrot",
        size: [0.15, 0.03, 0.03],
        color: [240, 120, 20],
    },
    ObjectModel {
        name: "sausage",
        size: [0.12, 0.03, 0.03],
        color: [150, 60, 50],
    },
    ObjectModel {
        name: "plate",
        size: [0.18, 0.18, 0.015],
        color: [230, 230, 220],
    },
];

/// Training images take distractors from the first this many catalogue models.
pub const TRAINING_DISTRACTORS: usize = 11;

pub fn object_model(name: &str) -> Option<&'static ObjectModel> {
    OBJECT_MODELS.iter().find(|m| m.name == name)
}

/// One cuboid of the scene (an object or the hand proxy).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entity {
    pub instance_id: String,
    /// What a detector would call it (relabelled to the MANIAC vocabulary downstream).
    pub class_name: String,
    /// Full extents along its own x, y, z (metres; z is up when yaw is its only rotation).
    pub size: [f64; 3],
    pub color: [u8; 3],
}

/// Where an entity is: centre (world, metres) and yaw about the world z axis (radians).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Placement {
    pub position: [f64; 3],
    pub yaw: f64,
}

/// All entities at one instant; the hand is the last entity.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneState {
    pub placements: Vec<Placement>,
    /// The hand's articulation: drawn as palm and fingers when set, as its cuboid when not
    /// (the DOPE training images' occluder).
    pub hand_pose: Option<HandPose>,
}

/// An entity's box in the camera frame.
pub fn camera_box(camera: &Camera, entity: &Entity, placement: &Placement) -> OrientedBox {
    let center = camera.to_camera(&Vector3::from(placement.position));
    let world_rotation = Rotation3::from_axis_angle(&Vector3::z_axis(), placement.yaw);
    let rotation = UnitQuaternion::from_rotation_matrix(&(camera.rotation() * world_rotation));
    OrientedBox {
        center: [center.x, center.y, center.z],
        rotation: [rotation.i, rotation.j, rotation.k, rotation.w],
        size: entity.size,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_target_projects_to_the_image_centre() {
        let camera = Camera::default_for(320, 240);
        let target = camera.to_camera(&Vector3::from(camera.target));
        let pixel = camera
            .intrinsics()
            .project([target.x, target.y, target.z])
            .expect("in front");
        assert!((pixel[0] - 160.0).abs() < 1e-9 && (pixel[1] - 120.0).abs() < 1e-9);
        // World up points up in the image (negative camera y).
        let above = camera.to_camera(&Vector3::new(0.0, 0.05, 0.1));
        assert!(above.y < target.y);
        // World +x is image right.
        let right = camera.to_camera(&Vector3::new(0.1, 0.05, 0.0));
        assert!(right.x > target.x);
    }
}

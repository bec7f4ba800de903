//! Domain-randomised training images for the perception networks: one catalogue object
//! (the network's object) posed at random on or above the table, 0-3 distractor objects,
//! sometimes the hand over it, random colours, table, background, light, pixel noise and
//! camera jitter. Each sample comes with the object's camera-frame box. Deterministic from
//! the seed, so held-out seeds never overlap training seeds.
//!
//! The cuboids are uniformly coloured, hence symmetric about their vertical axis (by 180
//! degrees, or 90 when the base is square): the yaw is drawn from the canonical range so
//! that corner labels are unambiguous; estimated orientations are meant modulo symmetry.
//! Near the ends of that range two labellings look alike: training can score a network
//! against the best of the equivalent labellings (`symmetric_equivalents`).

use manigraph_perception::geometry::OrientedBox;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::render::{RenderStyle, RenderedFrame, render_styled};
use crate::scene::{
    Camera, Entity, OBJECT_MODELS, Placement, SceneState, TRAINING_DISTRACTORS, camera_box,
    object_model,
};
use crate::script::{HAND_SIZE, SeededRandom};

/// One training image with its object.
#[derive(Debug, Clone)]
pub struct TrainingSample {
    pub frame: RenderedFrame,
    pub camera: Camera,
    /// The network's object in the camera frame.
    pub object: OrientedBox,
    /// Pixels where the object is visible (0: fully hidden).
    pub visible_pixels: u32,
}

/// Half the symmetry period of a cuboid about its vertical axis.
pub fn yaw_half_range(size: [f64; 3]) -> f64 {
    if (size[0] - size[1]).abs() < 1e-9 {
        std::f64::consts::FRAC_PI_4
    } else {
        std::f64::consts::FRAC_PI_2
    }
}

/// The boxes that look the same as `b` (uniformly coloured): turns about its own vertical
/// axis by multiples of twice [`yaw_half_range`], `b` itself first.
pub fn symmetric_equivalents(b: &OrientedBox) -> Vec<OrientedBox> {
    let half = yaw_half_range(b.size);
    let steps = (std::f64::consts::PI / half).round() as usize;
    let [x, y, z, w] = b.rotation;
    let rotation = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    (0..steps)
        .map(|k| {
            let turn = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 2.0 * half * k as f64);
            let q = rotation * turn;
            OrientedBox {
                rotation: [q.i, q.j, q.k, q.w],
                ..*b
            }
        })
        .collect()
}

fn jitter_color(rng: &mut SeededRandom, base: [u8; 3], amount: f64) -> [u8; 3] {
    base.map(|c| {
        (f64::from(c) + rng.jitter(amount))
            .round()
            .clamp(0.0, 255.0) as u8
    })
}

/// The sample of `seed` for catalogue object `model`; `None` for an unknown model.
pub fn training_sample(model: &str, seed: u64, width: u32, height: u32) -> Option<TrainingSample> {
    let spec = object_model(model)?;
    let mut rng = SeededRandom::new(seed ^ 0xD0_0E_5A_11);
    let mut camera = Camera::default_for(width, height);
    for axis in 0..3 {
        camera.eye[axis] += rng.jitter(0.05);
        camera.target[axis] += rng.jitter(0.04);
    }
    let style = RenderStyle {
        light: [rng.jitter(0.7), rng.jitter(0.7), 1.0],
        ambient: 0.2 + 0.3 * rng.unit(),
        table_color: [
            90.0 + 120.0 * rng.unit(),
            70.0 + 110.0 * rng.unit(),
            50.0 + 100.0 * rng.unit(),
        ],
        table_grain: 0.12 * rng.unit(),
        background: [
            (255.0 * rng.unit()) as u8,
            (255.0 * rng.unit()) as u8,
            (255.0 * rng.unit()) as u8,
        ],
        pixel_noise: 4.0 * rng.unit(),
        noise_seed: rng.next_u64(),
    };
    let mut entities = vec![Entity {
        instance_id: format!("{model}_0"),
        class_name: model.into(),
        size: spec.size,
        color: jitter_color(&mut rng, spec.color, 40.0),
    }];
    let lifted = if rng.unit() < 0.3 {
        0.15 * rng.unit()
    } else {
        0.0
    };
    let target = Placement {
        position: [
            rng.jitter(0.17) + 0.02,
            0.08 + rng.jitter(0.12),
            spec.size[2] / 2.0 + lifted,
        ],
        yaw: rng.jitter(yaw_half_range(spec.size)),
    };
    let mut placements = vec![target];
    // Distractors: other catalogue objects, kept clear of the target.
    let distractors = (rng.unit() * 4.0) as usize;
    for k in 0..distractors {
        let other = &OBJECT_MODELS[(rng.next_u64() % TRAINING_DISTRACTORS as u64) as usize];
        if other.name == model {
            continue;
        }
        let position = [rng.jitter(0.3), 0.08 + rng.jitter(0.2), other.size[2] / 2.0];
        let clear = (position[0] - target.position[0]).hypot(position[1] - target.position[1]);
        if clear < 0.16 {
            continue;
        }
        entities.push(Entity {
            instance_id: format!("{}_{k}", other.name),
            class_name: other.name.into(),
            size: other.size,
            color: jitter_color(&mut rng, other.color, 40.0),
        });
        placements.push(Placement {
            position,
            yaw: rng.jitter(std::f64::consts::PI),
        });
    }
    // Sometimes the hand hovers over or rests on the object (partial occlusion).
    if rng.unit() < 0.35 {
        entities.push(Entity {
            instance_id: "hand_0".into(),
            class_name: "hand".into(),
            size: HAND_SIZE,
            color: jitter_color(&mut rng, [224, 172, 140], 30.0),
        });
        placements.push(Placement {
            position: [
                target.position[0] + rng.jitter(0.05),
                target.position[1] + rng.jitter(0.05),
                target.position[2]
                    + spec.size[2] / 2.0
                    + HAND_SIZE[2] / 2.0
                    + 0.003
                    + 0.06 * rng.unit(),
            ],
            yaw: rng.jitter(std::f64::consts::PI),
        });
    }
    let state = SceneState { placements };
    let frame = render_styled(&camera, &entities, &state, &style);
    let object = camera_box(&camera, &entities[0], &state.placements[0]);
    let visible_pixels = frame.visible_pixels[0];
    Some(TrainingSample {
        frame,
        camera,
        object,
        visible_pixels,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_deterministic_varied_and_show_their_object() {
        let a = training_sample("small_box", 7, 160, 120).expect("known model");
        let b = training_sample("small_box", 7, 160, 120).expect("known model");
        assert_eq!(a.frame, b.frame);
        assert_eq!(a.object, b.object);
        let mut visible = 0;
        for seed in 0..40 {
            let s = training_sample("small_box", seed, 160, 120).expect("known model");
            assert!(s.object.center[2] > 0.2, "in front of the camera");
            visible += usize::from(s.visible_pixels > 20);
        }
        assert!(
            visible >= 36,
            "the object is in view in most samples: {visible}/40"
        );
        let other = training_sample("small_box", 8, 160, 120).expect("known model");
        assert_ne!(a.frame.color, other.frame.color);
        assert!(training_sample("teapot", 1, 16, 12).is_none());
    }
}

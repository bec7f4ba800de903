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
use serde::{Deserialize, Serialize};

use crate::hand_model::{HAND_KEYPOINTS, HandPose, camera_keypoints, project_keypoints};
use crate::render::{RenderStyle, RenderedFrame, TABLE_CENTRE_Y, TABLE_HALF, render_styled};
use crate::scene::{
    Camera, Entity, OBJECT_MODELS, ObjectModel, Placement, SceneState, TRAINING_DISTRACTORS,
    camera_box, object_model,
};
use crate::script::{ACTIONS, Demonstration, HAND_SIZE, SeededRandom, demonstration};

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
    std::f64::consts::PI / manigraph_perception::geometry::cuboid_yaw_symmetry(size) as f64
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

/// What else DOPE training scenes may show (all off: the scenes the first networks were
/// trained on; every random draw for them comes after the others, so turning them on
/// leaves the rest of each scene as it was).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SceneOptions {
    /// Share of images where another object is stacked on the target, or the target on
    /// another object (half each).
    pub stacked_fraction: f64,
    /// The hand over the object is the articulated hand (random pose), not its cuboid.
    pub articulated_hand: bool,
    /// Share of images where another catalogue object stands on the table right next to the
    /// target as the camera sees it (beside it or just below it in the image): the bowl
    /// network lost a fully visible bowl once a cup was put down beside it.
    pub neighbour_fraction: f64,
    /// Share of images that are a random frame of a scripted demonstration holding the
    /// object (demonstration seeds from [`DEMO_SCENE_SEEDS`], which no evaluation uses),
    /// with the same colour, lighting and camera randomisation: the demonstrations' layouts
    /// (a back row of bystanders 5 cm apart, objects in the hand) that the single-object
    /// scenes do not show.
    pub demo_scene_fraction: f64,
}

/// First demonstration seed of [`SceneOptions::demo_scene_fraction`]'s images: seed `s` of a
/// training image shows demonstration seed `DEMO_SCENE_SEEDS + s`, far from the seeds the
/// Table 12 analogue scores (validation 0+, held-out 1,000,000+ and 2,000,000+).
pub const DEMO_SCENE_SEEDS: u64 = 50_000_000;

/// A random frame of a demonstration holding `model` once, styled and seen as the other
/// training images; `None` when no action's demonstration of this seed holds it.
fn demo_scene_sample(
    model: &str,
    seed: u64,
    width: u32,
    height: u32,
    rng: &mut SeededRandom,
) -> Option<TrainingSample> {
    let camera = jittered_camera(rng, width, height);
    let style = random_style(rng);
    let demo_seed = DEMO_SCENE_SEEDS.wrapping_add(seed);
    let holding: Vec<Demonstration> = ACTIONS
        .iter()
        .filter_map(|action| demonstration(action, demo_seed, camera.clone(), 30.0))
        .filter(|demo| {
            demo.entities
                .iter()
                .filter(|e| e.class_name == model)
                .count()
                == 1
        })
        .collect();
    if holding.is_empty() {
        return None;
    }
    let demo = &holding[(rng.next_u64() % holding.len() as u64) as usize];
    let index = (rng.next_u64() % demo.frame_count().max(1) as u64) as usize;
    let target = demo.entities.iter().position(|e| e.class_name == model)?;
    let entities: Vec<Entity> = demo
        .entities
        .iter()
        .map(|e| Entity {
            color: jitter_color(rng, e.color, 40.0),
            ..e.clone()
        })
        .collect();
    let state = demo.state(index);
    let frame = render_styled(&camera, &entities, &state, &style);
    let object = camera_box(&camera, &entities[target], &state.placements[target]);
    let visible_pixels = frame.visible_pixels[target];
    Some(TrainingSample {
        frame,
        camera,
        object,
        visible_pixels,
    })
}

/// Half the diagonal of an object's footprint: no two footprints closer than the sum of
/// theirs overlap, whatever their yaws.
fn footprint_radius(size: [f64; 3]) -> f64 {
    size[0].hypot(size[1]) / 2.0
}

/// Where a neighbour of `size` stands next to the target at `target`, seen from `eye`: on
/// the table, clear of the target and of `others`; `None` if the draw has no room.
fn neighbour_position(
    rng: &mut SeededRandom,
    eye: [f64; 3],
    target: &Placement,
    target_size: [f64; 3],
    size: [f64; 3],
    others: &[(Placement, [f64; 3])],
) -> Option<[f64; 3]> {
    let towards = [eye[0] - target.position[0], eye[1] - target.position[1]];
    let length = towards[0].hypot(towards[1]);
    if length < 1e-6 {
        return None;
    }
    let (along, across) = (
        [towards[0] / length, towards[1] / length],
        [-towards[1] / length, towards[0] / length],
    );
    let reach = footprint_radius(target_size) + footprint_radius(size);
    // Up to 25 cm nearer the camera and beside the target by a fifth to a bit over the two
    // footprints: from the camera's height it then stands next to the target in the image
    // (a put-down cup beside the bowl), or just below it.
    let ahead = 0.25 * rng.unit();
    let side = if rng.unit() < 0.5 { -1.0 } else { 1.0 };
    let aside = side * (0.2 + rng.unit()) * reach;
    let position = [
        target.position[0] + ahead * along[0] + aside * across[0],
        target.position[1] + ahead * along[1] + aside * across[1],
        size[2] / 2.0,
    ];
    let radius = footprint_radius(size);
    let on_table = position[0].abs() + radius <= TABLE_HALF[0]
        && (position[1] - TABLE_CENTRE_Y).abs() + radius <= TABLE_HALF[1];
    let clear = std::iter::once((target, &target_size))
        .chain(others.iter().map(|(p, s)| (p, s)))
        .all(|(placement, other_size)| {
            let gap =
                (position[0] - placement.position[0]).hypot(position[1] - placement.position[1]);
            gap > footprint_radius(*other_size) + radius + 0.005
        });
    (on_table && clear).then_some(position)
}

/// Adds an object to a training scene, before the hand if it has one (the hand is the last
/// entity of every scene).
fn insert_before_hand(
    entities: &mut Vec<Entity>,
    placements: &mut Vec<Placement>,
    hand_present: bool,
    entity: Entity,
    placement: Placement,
) {
    let at = entities.len() - usize::from(hand_present);
    entities.insert(at, entity);
    placements.insert(at, placement);
}

/// The sample of `seed` for catalogue object `model`; `None` for an unknown model.
pub fn training_sample(model: &str, seed: u64, width: u32, height: u32) -> Option<TrainingSample> {
    training_sample_with(model, seed, width, height, &SceneOptions::default())
}

/// [`training_sample`] with more kinds of scene.
pub fn training_sample_with(
    model: &str,
    seed: u64,
    width: u32,
    height: u32,
    options: &SceneOptions,
) -> Option<TrainingSample> {
    let spec = object_model(model)?;
    if options.demo_scene_fraction > 0.0 {
        // Its own random stream: with the option off every other image is as it was.
        let mut demo_rng = SeededRandom::new(seed ^ 0x5C_E4_E0_D3);
        if demo_rng.unit() < options.demo_scene_fraction
            && let Some(sample) = demo_scene_sample(model, seed, width, height, &mut demo_rng)
        {
            return Some(sample);
        }
    }
    let mut rng = SeededRandom::new(seed ^ 0xD0_0E_5A_11);
    let camera = jittered_camera(&mut rng, width, height);
    let style = random_style(&mut rng);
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
    let hand_present = entities.last().is_some_and(|e| e.class_name == "hand");
    if options.stacked_fraction > 0.0 && rng.unit() < options.stacked_fraction {
        let other = &OBJECT_MODELS[(rng.next_u64() % TRAINING_DISTRACTORS as u64) as usize];
        let offset = [rng.jitter(0.02), rng.jitter(0.02)];
        let yaw = rng.jitter(std::f64::consts::PI);
        let other_on_target = rng.unit() < 0.5;
        let target = &mut placements[0];
        let [x, y, _] = target.position;
        let extra = if other_on_target {
            let top = target.position[2] + spec.size[2] / 2.0;
            Placement {
                position: [
                    x + offset[0],
                    y + offset[1],
                    top + other.size[2] / 2.0 + 0.002,
                ],
                yaw,
            }
        } else {
            // The target rests on the other object.
            target.position[2] = other.size[2] + spec.size[2] / 2.0 + 0.002;
            Placement {
                position: [x + offset[0], y + offset[1], other.size[2] / 2.0],
                yaw,
            }
        };
        let stack_top =
            (target.position[2] + spec.size[2] / 2.0).max(extra.position[2] + other.size[2] / 2.0);
        let entity = Entity {
            instance_id: format!("{}_stacked", other.name),
            class_name: other.name.into(),
            size: other.size,
            color: jitter_color(&mut rng, other.color, 40.0),
        };
        insert_before_hand(&mut entities, &mut placements, hand_present, entity, extra);
        if hand_present && let Some(hand) = placements.last_mut() {
            // The hand stays above the stack.
            hand.position[2] = hand.position[2].max(stack_top + HAND_SIZE[2] / 2.0 + 0.003);
        }
    }
    if options.neighbour_fraction > 0.0 && rng.unit() < options.neighbour_fraction {
        let candidates: Vec<&ObjectModel> = OBJECT_MODELS
            .iter()
            .filter(|m| m.name != model && m.name != "liquid")
            .collect();
        let other = candidates[(rng.next_u64() % candidates.len() as u64) as usize];
        let yaw = rng.jitter(std::f64::consts::PI);
        let others: Vec<(Placement, [f64; 3])> = placements
            .iter()
            .zip(&entities)
            .filter(|(_, entity)| entity.class_name != "hand")
            .map(|(placement, entity)| (*placement, entity.size))
            .collect();
        // A few tries: near the table's front edge or among distractors a draw may not fit.
        let position = (0..4).find_map(|_| {
            neighbour_position(
                &mut rng,
                camera.eye,
                &placements[0],
                spec.size,
                other.size,
                &others,
            )
        });
        let color = jitter_color(&mut rng, other.color, 40.0);
        if let Some(position) = position {
            let entity = Entity {
                instance_id: format!("{}_in_front", other.name),
                class_name: other.name.into(),
                size: other.size,
                color,
            };
            let placement = Placement { position, yaw };
            insert_before_hand(
                &mut entities,
                &mut placements,
                hand_present,
                entity,
                placement,
            );
        }
    }
    let hand_pose = (options.articulated_hand && hand_present).then(|| HandPose {
        curl: rng.unit(),
        spread: rng.unit(),
        thumb: rng.unit(),
    });
    let state = SceneState {
        placements,
        hand_pose,
    };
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

/// The default camera moved by up to 5 cm and aimed up to 4 cm off (camera pose jitter).
fn jittered_camera(rng: &mut SeededRandom, width: u32, height: u32) -> Camera {
    let mut camera = Camera::default_for(width, height);
    for axis in 0..3 {
        camera.eye[axis] += rng.jitter(0.05);
        camera.target[axis] += rng.jitter(0.04);
    }
    camera
}

/// Random light, table colour and grain, background and pixel noise.
fn random_style(rng: &mut SeededRandom) -> RenderStyle {
    RenderStyle {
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
    }
}

/// One training image for the hand keypoint network.
#[derive(Debug, Clone)]
pub struct HandSample {
    pub frame: RenderedFrame,
    pub camera: Camera,
    /// The 21 keypoints (OpenPose order) in image pixels; `None` outside the image or
    /// when the hand is (nearly) hidden or absent.
    pub keypoints: [Option<[f64; 2]>; HAND_KEYPOINTS],
    /// Camera-frame centre of the hand's cuboid (what `hand_box` estimates), when present.
    pub hand_center: Option<[f64; 3]>,
    /// Pixels where the hand is the nearest surface.
    pub visible_pixels: u32,
}

/// Fewer visible hand pixels than this: no keypoints are labelled.
pub const MIN_HAND_PIXELS: u32 = 30;

/// The hand-keypoint image of `seed`: the articulated hand at a random place, yaw, height
/// and pose over the table (resting on an object in a third of the images, absent in one
/// in ten), 0-3 catalogue objects, random skin tone, colours, light and camera jitter.
pub fn hand_training_sample(seed: u64, width: u32, height: u32) -> HandSample {
    let mut rng = SeededRandom::new(seed ^ 0x4A_4E_D5_00);
    let camera = jittered_camera(&mut rng, width, height);
    let style = random_style(&mut rng);
    let mut entities = Vec::new();
    let mut placements = Vec::new();
    let hand_xy = [rng.jitter(0.3), 0.05 + rng.jitter(0.22)];
    let mut hand_z = HAND_SIZE[2] / 2.0 + 0.02 + 0.18 * rng.unit();
    if rng.unit() < 0.35 {
        // An object under the palm, the hand resting on it.
        let model = &OBJECT_MODELS[(rng.next_u64() % OBJECT_MODELS.len() as u64) as usize];
        entities.push(Entity {
            instance_id: format!("{}_0", model.name),
            class_name: model.name.into(),
            size: model.size,
            color: jitter_color(&mut rng, model.color, 40.0),
        });
        placements.push(Placement {
            position: [
                hand_xy[0] + rng.jitter(0.03),
                hand_xy[1] + rng.jitter(0.03),
                model.size[2] / 2.0,
            ],
            yaw: rng.jitter(std::f64::consts::PI),
        });
        hand_z = model.size[2] + HAND_SIZE[2] / 2.0 + 0.003 + 0.03 * rng.unit();
    }
    for k in 0..(rng.unit() * 4.0) as usize {
        let model = &OBJECT_MODELS[(rng.next_u64() % OBJECT_MODELS.len() as u64) as usize];
        let position = [
            rng.jitter(0.35),
            0.08 + rng.jitter(0.22),
            model.size[2] / 2.0,
        ];
        if (position[0] - hand_xy[0]).hypot(position[1] - hand_xy[1]) < 0.12 {
            continue;
        }
        entities.push(Entity {
            instance_id: format!("{}_{}", model.name, k + 1),
            class_name: model.name.into(),
            size: model.size,
            color: jitter_color(&mut rng, model.color, 40.0),
        });
        placements.push(Placement {
            position,
            yaw: rng.jitter(std::f64::consts::PI),
        });
    }
    let present = rng.unit() >= 0.1;
    // Skin tones from pale to dark, then a little jitter per channel.
    let tone = rng.unit();
    let skin = [
        235.0 - 150.0 * tone,
        190.0 - 130.0 * tone,
        160.0 - 115.0 * tone,
    ]
    .map(|c: f64| c.round() as u8);
    let hand_placement = Placement {
        position: [hand_xy[0], hand_xy[1], hand_z],
        yaw: rng.jitter(std::f64::consts::PI),
    };
    let pose = HandPose {
        curl: rng.unit(),
        spread: rng.unit(),
        thumb: rng.unit(),
    };
    if present {
        entities.push(Entity {
            instance_id: "hand_0".into(),
            class_name: "hand".into(),
            size: HAND_SIZE,
            color: jitter_color(&mut rng, skin, 20.0),
        });
        placements.push(hand_placement);
    }
    let state = SceneState {
        placements,
        hand_pose: present.then_some(pose),
    };
    let frame = render_styled(&camera, &entities, &state, &style);
    let visible_pixels = if present {
        frame.visible_pixels[entities.len() - 1]
    } else {
        0
    };
    let labelled = present && visible_pixels >= MIN_HAND_PIXELS;
    let (w, h) = (f64::from(width), f64::from(height));
    let keypoints = if labelled {
        project_keypoints(&camera, &camera_keypoints(&camera, &hand_placement, &pose))
            .map(|p| p.filter(|[x, y]| (0.0..w).contains(x) && (0.0..h).contains(y)))
    } else {
        [None; HAND_KEYPOINTS]
    };
    let hand_center = present.then(|| {
        let c = camera.to_camera(&Vector3::from(hand_placement.position));
        [c.x, c.y, c.z]
    });
    HandSample {
        frame,
        camera,
        keypoints,
        hand_center,
        visible_pixels,
    }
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
        // The default options are the original scenes exactly.
        let same = training_sample_with("small_box", 7, 160, 120, &SceneOptions::default())
            .expect("known model");
        assert_eq!(same.frame, a.frame);
        let stacked = SceneOptions {
            stacked_fraction: 1.0,
            articulated_hand: true,
            ..SceneOptions::default()
        };
        let mut raised = 0;
        for seed in 0..10 {
            let plain = training_sample("small_box", seed, 160, 120).expect("known model");
            let s = training_sample_with("small_box", seed, 160, 120, &stacked).expect("known");
            // Stacked: the box lies on another object (farther up) or has one on top.
            raised += usize::from((s.object.center[1] - plain.object.center[1]).abs() > 0.01);
        }
        assert!((1..10).contains(&raised), "both kinds of stack: {raised}");
        let other = training_sample("small_box", 8, 160, 120).expect("known model");
        assert_ne!(a.frame.color, other.frame.color);
        assert!(training_sample("teapot", 1, 16, 12).is_none());
    }

    #[test]
    fn a_neighbour_stands_beside_or_in_front_of_the_target() {
        let eye = Camera::default_for(160, 120).eye;
        let (bowl, cup) = ([0.15, 0.15, 0.07], [0.09, 0.09, 0.08]);
        let target = Placement {
            position: [0.02, 0.2, 0.035],
            yaw: 0.3,
        };
        let horizontal = |a: [f64; 3], b: [f64; 3]| (a[0] - b[0]).hypot(a[1] - b[1]);
        let mut rng = SeededRandom::new(3);
        for _ in 0..50 {
            let at = (0..8)
                .find_map(|_| neighbour_position(&mut rng, eye, &target, bowl, cup, &[]))
                .expect("room on an empty table");
            let (gap, reach) = (
                horizontal(at, target.position),
                footprint_radius(bowl) + footprint_radius(cup),
            );
            assert!(gap > reach, "clear: {gap}");
            assert!(gap < 0.25f64.hypot(1.2 * reach), "close: {gap}");
            assert!(
                horizontal(at, eye) < horizontal(target.position, eye) + 1.2 * reach,
                "not behind it"
            );
            assert_eq!(at[2], cup[2] / 2.0, "standing on the table");
        }
        // An object already standing there leaves no room.
        let blocking = (
            Placement {
                position: [0.02, -0.1, 0.1],
                yaw: 0.0,
            },
            [0.5, 0.2, 0.2],
        );
        assert!(neighbour_position(&mut rng, eye, &target, bowl, cup, &[blocking]).is_none());

        // In the scenes: the target and its pose are unchanged (its draws come last), and
        // the neighbour is drawn in most.
        let options = SceneOptions {
            neighbour_fraction: 1.0,
            ..SceneOptions::default()
        };
        let mut drawn = 0;
        for seed in 0..30 {
            let plain = training_sample("bowl", seed, 160, 120).expect("known model");
            let s = training_sample_with("bowl", seed, 160, 120, &options).expect("known");
            assert_eq!(s.object, plain.object, "seed {seed}");
            assert!(s.visible_pixels <= plain.visible_pixels, "seed {seed}");
            drawn += usize::from(s.frame.visible_pixels.len() > plain.frame.visible_pixels.len());
        }
        assert!(drawn >= 15, "most scenes have room for it: {drawn}/30");
    }

    #[test]
    fn demo_scenes_show_the_object_in_a_scripted_demonstration() {
        let options = SceneOptions {
            demo_scene_fraction: 1.0,
            ..SceneOptions::default()
        };
        let mut visible = 0;
        for seed in 0..12 {
            let s = training_sample_with("bowl", seed, 160, 120, &options).expect("known");
            let again = training_sample_with("bowl", seed, 160, 120, &options).expect("known");
            assert_eq!(s.frame, again.frame, "deterministic");
            let plain = training_sample("bowl", seed, 160, 120).expect("known model");
            assert_ne!(
                s.object, plain.object,
                "seed {seed}: a demonstration's bowl"
            );
            // More objects than the single-object scenes' target, distractors and hand.
            assert!(s.frame.visible_pixels.len() >= 3, "seed {seed}");
            visible += usize::from(s.visible_pixels >= 20);
        }
        assert!(
            visible >= 9,
            "the bowl is in view in most frames: {visible}/12"
        );
        // Half of them: the others are the single-object scenes, unchanged.
        let half = SceneOptions {
            demo_scene_fraction: 0.5,
            ..SceneOptions::default()
        };
        let unchanged = (0..20)
            .filter(|&seed| {
                let s = training_sample_with("bowl", seed, 160, 120, &half).expect("known");
                s.frame
                    == training_sample("bowl", seed, 160, 120)
                        .expect("known")
                        .frame
            })
            .count();
        assert!(
            (4..=16).contains(&unchanged),
            "about half unchanged: {unchanged}/20"
        );
    }

    #[test]
    fn hand_samples_label_keypoints_only_where_the_hand_is_seen() {
        let a = hand_training_sample(3, 184, 138);
        assert_eq!(a.frame, hand_training_sample(3, 184, 138).frame);
        let (mut labelled, mut absent) = (0, 0);
        for seed in 0..60 {
            let s = hand_training_sample(seed, 184, 138);
            let found = s.keypoints.iter().flatten().count();
            if s.hand_center.is_none() {
                absent += 1;
                assert_eq!(found, 0);
            }
            if s.visible_pixels < MIN_HAND_PIXELS {
                assert_eq!(found, 0, "seed {seed}: hidden hand labelled");
            }
            if found > 0 {
                labelled += 1;
                for [x, y] in s.keypoints.iter().flatten() {
                    assert!((0.0..184.0).contains(x) && (0.0..138.0).contains(y));
                }
            }
        }
        assert!(labelled >= 40, "most images show the hand: {labelled}/60");
        assert!(
            (1..=15).contains(&absent),
            "some images have no hand: {absent}"
        );
    }
}

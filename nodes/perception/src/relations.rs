//! Spatial relations as in the thesis. Object-object: the Separating Axis Theorem on the
//! two oriented boxes (parry3d's cuboid-cuboid SAT axes), touching when their separation is
//! at most a margin (the thesis grew the boxes by a threshold: the same test). Hand-object: the
//! hand's 2D box against the object's projected front and rear faces (2D SAT); on overlap,
//! touching when the hand's depth is within a threshold of the object's depth range.

use parry3d::math::{Pose, Vector};
use parry3d::shape::Cuboid;

use crate::geometry::{Intrinsics, OrientedBox};

/// How two boxes relate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BoxContact {
    /// Volumes overlap.
    Interpenetrating,
    /// Apart, but closer than the margin (or exactly touching).
    Touching,
    Apart,
}

fn parry_pose(b: &OrientedBox) -> (Pose, Cuboid) {
    let [x, y, z, w] = b.rotation.map(|v| v as f32);
    let rotation = parry3d::math::Rotation::from_xyzw(x, y, z, w).normalize();
    let translation = Vector::new(b.center[0] as f32, b.center[1] as f32, b.center[2] as f32);
    let half = Vector::new(
        (b.size[0] / 2.0) as f32,
        (b.size[1] / 2.0) as f32,
        (b.size[2] / 2.0) as f32,
    );
    (Pose::from_parts(translation, rotation), Cuboid::new(half))
}

/// The SAT separation of two boxes (metres): the largest gap between their projections
/// over the 15 candidate axes (3 face normals of each, 9 edge-edge cross products).
/// Negative when they interpenetrate (then minus the smallest overlap).
pub fn box_separation(a: &OrientedBox, b: &OrientedBox) -> f64 {
    use parry3d::query::sat;
    let (pose_a, cuboid_a) = parry_pose(a);
    let (pose_b, cuboid_b) = parry_pose(b);
    let pos_ab = pose_a.inverse() * pose_b;
    let pos_ba = pos_ab.inverse();
    let faces_a =
        sat::cuboid_cuboid_find_local_separating_normal_oneway(&cuboid_a, &cuboid_b, &pos_ab).0;
    let faces_b =
        sat::cuboid_cuboid_find_local_separating_normal_oneway(&cuboid_b, &cuboid_a, &pos_ba).0;
    let edges =
        sat::cuboid_cuboid_find_local_separating_edge_twoway(&cuboid_a, &cuboid_b, &pos_ab).0;
    f64::from(faces_a.max(faces_b).max(edges))
}

/// SAT test of two boxes with a margin (metres): touching when the separation is at most
/// the margin (as growing the boxes by the margin and testing overlap, the thesis's way).
pub fn box_contact(a: &OrientedBox, b: &OrientedBox, margin: f64) -> BoxContact {
    let separation = box_separation(a, b);
    // A little slack for f32 round-off.
    if separation < -1e-5 {
        BoxContact::Interpenetrating
    } else if separation <= margin.max(0.0) + 1e-6 {
        BoxContact::Touching
    } else {
        BoxContact::Apart
    }
}

/// 2D SAT: do two convex polygons (vertices in order) overlap?
pub fn convex_polygons_overlap(a: &[[f64; 2]], b: &[[f64; 2]]) -> bool {
    if a.len() < 3 || b.len() < 3 {
        return false;
    }
    for polygon in [a, b] {
        for i in 0..polygon.len() {
            let p = polygon[i];
            let q = polygon[(i + 1) % polygon.len()];
            let axis = [q[1] - p[1], p[0] - q[0]];
            if axis[0] == 0.0 && axis[1] == 0.0 {
                continue;
            }
            let span = |poly: &[[f64; 2]]| {
                poly.iter()
                    .map(|v| v[0] * axis[0] + v[1] * axis[1])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                        (lo.min(x), hi.max(x))
                    })
            };
            let (a_lo, a_hi) = span(a);
            let (b_lo, b_hi) = span(b);
            if a_hi < b_lo || b_hi < a_lo {
                return false;
            }
        }
    }
    true
}

/// The hand as the detector sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandObservation {
    /// x_min, y_min, x_max, y_max in pixels.
    pub image_box: [f64; 4],
    /// Mean valid depth inside the box (metres).
    pub depth: f64,
}

/// Hand-object touching: the hand box overlaps the projected front or rear face, and the
/// hand depth lies within `depth_threshold` of the object's depth range (nearest to
/// farthest corner; the thesis compared with "the object's depth").
pub fn hand_touches(
    hand: &HandObservation,
    object: &OrientedBox,
    camera: &Intrinsics,
    depth_threshold: f64,
) -> bool {
    let [x0, y0, x1, y1] = hand.image_box;
    let rect = [[x0, y0], [x1, y0], [x1, y1], [x0, y1]];
    let corners = object.cuboid_points();
    let face = |indices: [usize; 4]| -> Option<Vec<[f64; 2]>> {
        indices
            .iter()
            .map(|&i| camera.project(corners[i]))
            .collect()
    };
    let overlaps = [[0, 1, 2, 3], [4, 5, 6, 7]]
        .into_iter()
        .filter_map(face)
        .any(|f| convex_polygons_overlap(&rect, &f));
    if !overlaps {
        return false;
    }
    let (near, far) = corners[..8]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), c| {
            (lo.min(c[2]), hi.max(c[2]))
        });
    let gap = if hand.depth < near {
        near - hand.depth
    } else if hand.depth > far {
        hand.depth - far
    } else {
        0.0
    };
    gap < depth_threshold
}

/// Distance (metres) from a camera-frame point to the nearest point of a box (0 inside).
pub fn point_box_distance(point: [f64; 3], b: &OrientedBox) -> f64 {
    let [x, y, z, w] = b.rotation;
    // Rotate the offset into the box frame with the conjugate quaternion.
    let conjugate = [-x, -y, -z, w];
    let offset = [
        point[0] - b.center[0],
        point[1] - b.center[1],
        point[2] - b.center[2],
    ];
    let local = crate::geometry::rotate(conjugate, offset);
    local
        .iter()
        .zip(&b.size)
        .map(|(l, s)| (l.abs() - s / 2.0).max(0.0).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Hand-object touching from the hand's 3D position (back-projected from depth): within
/// `distance` of the object's box. Unlike the thesis's depth-range test it does not fire for a
/// hand hovering over a long object seen obliquely.
pub fn hand_near_box(hand_position: [f64; 3], object: &OrientedBox, distance: f64) -> bool {
    point_box_distance(hand_position, object) <= distance
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: [f64; 4] = [0.0, 0.0, 0.0, 1.0];

    fn about_z(degrees: f64) -> [f64; 4] {
        let h = degrees.to_radians() / 2.0;
        [0.0, 0.0, h.sin(), h.cos()]
    }

    fn about_axis(axis: [f64; 3], degrees: f64) -> [f64; 4] {
        let h = degrees.to_radians() / 2.0;
        let n = (axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]).sqrt();
        [
            axis[0] / n * h.sin(),
            axis[1] / n * h.sin(),
            axis[2] / n * h.sin(),
            h.cos(),
        ]
    }

    fn cube(center: [f64; 3], rotation: [f64; 4], side: f64) -> OrientedBox {
        OrientedBox {
            center,
            rotation,
            size: [side; 3],
        }
    }

    #[test]
    fn point_to_box_distance_in_the_box_frame() {
        // A 10 x 2 x 2 cm box turned 90 degrees about z: its long axis is the camera y axis.
        let b = OrientedBox {
            center: [0.0, 0.0, 1.0],
            rotation: about_z(90.0),
            size: [0.10, 0.02, 0.02],
        };
        let near = |p: [f64; 3], d: f64| (point_box_distance(p, &b) - d).abs() < 1e-9;
        assert!(near([0.0, 0.04, 1.0], 0.0), "inside along the long axis");
        assert!(near([0.0, 0.08, 1.0], 0.03), "beyond the end");
        assert!(near([0.04, 0.0, 1.0], 0.03), "beside the thin side");
        assert!(near([0.04, 0.09, 1.0], 0.05), "off a corner edge: 3-4-5");
        assert!(hand_near_box([0.0, 0.0, 1.04], &b, 0.035));
        assert!(!hand_near_box([0.0, 0.0, 1.06], &b, 0.035));
    }

    #[test]
    fn sat_table_of_rotated_box_pairs() {
        let a = cube([0.0, 0.0, 1.0], IDENTITY, 0.10);
        // 45 deg about z: half-diagonal 0.0707 in x.
        let diag = 0.05 * 2f64.sqrt();
        let cases: Vec<(&str, OrientedBox, f64, BoxContact)> = vec![
            (
                "1 cm gap, 2 cm margin",
                cube([0.11, 0.0, 1.0], IDENTITY, 0.10),
                0.02,
                BoxContact::Touching,
            ),
            (
                "1 cm gap, 0.5 cm margin",
                cube([0.11, 0.0, 1.0], IDENTITY, 0.10),
                0.005,
                BoxContact::Apart,
            ),
            (
                "faces flush",
                cube([0.10, 0.0, 1.0], IDENTITY, 0.10),
                0.0,
                BoxContact::Touching,
            ),
            (
                "half overlap",
                cube([0.05, 0.0, 1.0], IDENTITY, 0.10),
                0.0,
                BoxContact::Interpenetrating,
            ),
            (
                "stacked on top (y down)",
                cube([0.0, -0.105, 1.0], IDENTITY, 0.10),
                0.01,
                BoxContact::Touching,
            ),
            (
                "far apart",
                cube([0.5, 0.3, 1.4], IDENTITY, 0.10),
                0.05,
                BoxContact::Apart,
            ),
            (
                "45 deg, corner 5 mm off the face",
                cube([0.05 + diag + 0.005, 0.0, 1.0], about_z(45.0), 0.10),
                0.01,
                BoxContact::Touching,
            ),
            (
                "45 deg, corner 2 cm off the face",
                cube([0.05 + diag + 0.02, 0.0, 1.0], about_z(45.0), 0.10),
                0.01,
                BoxContact::Apart,
            ),
            (
                "45 deg, corner inside",
                cube([0.05 + diag - 0.01, 0.0, 1.0], about_z(45.0), 0.10),
                0.0,
                BoxContact::Interpenetrating,
            ),
            // Edge-edge: both tilted; their bounding spheres overlap, the boxes do not.
            (
                "tilted pair, apart",
                OrientedBox {
                    center: [0.125, 0.125, 1.0],
                    rotation: about_axis([1.0, 1.0, 0.0], 30.0),
                    size: [0.1; 3],
                },
                0.0,
                BoxContact::Apart,
            ),
        ];
        for (name, b, margin, expected) in cases {
            assert_eq!(box_contact(&a, &b, margin), expected, "{name}");
            assert_eq!(box_contact(&b, &a, margin), expected, "{name} (swapped)");
        }
    }

    #[test]
    fn polygon_overlap() {
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
        let diamond = |c: f64| [[c, 0.5], [c + 0.5, 0.0], [c + 1.0, 0.5], [c + 0.5, 1.0]];
        assert!(convex_polygons_overlap(&square, &diamond(0.5)));
        assert!(!convex_polygons_overlap(&square, &diamond(1.1)));
        // Corner-near miss that only an edge normal of the diamond separates.
        let near = [[1.3, 1.0], [1.6, 0.7], [1.9, 1.0], [1.6, 1.3]];
        assert!(!convex_polygons_overlap(&square, &near));
    }

    #[test]
    fn hand_object_cases() {
        let camera = Intrinsics {
            fx: 600.0,
            fy: 600.0,
            cx: 320.0,
            cy: 240.0,
        };
        let object = cube([0.0, 0.0, 1.0], about_z(20.0), 0.10);
        // The object projects to roughly 290..350 px: a hand box over it.
        let over = [300.0, 220.0, 340.0, 260.0];
        let beside = [420.0, 220.0, 460.0, 260.0];
        let cases = [
            ("over it, at its depth", over, 1.0, true),
            ("over it, at its front face", over, 0.95, true),
            ("over it, 4 cm in front", over, 0.91, true),
            ("over it, 20 cm in front", over, 0.75, false),
            ("over it, far behind", over, 1.3, false),
            ("beside it, same depth", beside, 1.0, false),
        ];
        for (name, image_box, depth, expected) in cases {
            let hand = HandObservation { image_box, depth };
            assert_eq!(
                hand_touches(&hand, &object, &camera, 0.05),
                expected,
                "{name}"
            );
        }
    }

    #[test]
    fn corners_follow_dope_order_and_project() {
        let b = cube([0.0, 0.0, 1.0], IDENTITY, 0.2);
        let p = b.cuboid_points();
        assert_eq!(p[0], [0.1, -0.1, 1.1]);
        assert_eq!(p[2], [-0.1, 0.1, 1.1]);
        assert_eq!(p[6], [-0.1, 0.1, 0.9]);
        assert_eq!(p[8], [0.0, 0.0, 1.0]);
        let camera = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 320.0,
            cy: 240.0,
        };
        let px = camera.project(p[0]).expect("in front");
        let back = camera.back_project(px[0], px[1], 1.1);
        for k in 0..3 {
            assert!((back[k] - p[0][k]).abs() < 1e-12);
        }
        assert_eq!(camera.project([0.0, 0.0, -1.0]), None);
    }
}

//! RGB-D refinement of a pose found in colour: a DOPE pose is good across the viewing ray
//! but its distance along the ray rests on the network's corner layout (a few pixels of
//! corner error move a small object centimetres in depth). The aligned depth image says
//! where the object's surface is: the pose is slid along the ray through its centre until
//! the depth its box predicts inside its silhouette matches the measured depth.
//!
//! Occluders (a hand over the object) read nearer than the object, background seen past
//! its edges farther: the match uses a high quantile of the measured / predicted depth
//! ratio over the silhouette, so partly hidden objects are not pulled towards the hand.
//!
//! The slide fixes distance, not orientation. With `fit_pose` the slid pose is then fitted
//! to the depth in all six degrees of freedom (a pattern search over a small rotation and
//! translation): every sampled pixel near the box scores how well the box explains it,
//! the measured depth against the box's surface along the ray where the box covers the
//! pixel, the measured point's distance to the box where it does not. Residuals are
//! truncated, so occluders and background cost the same wherever the box goes.

use serde::{Deserialize, Serialize};

use crate::geometry::{Intrinsics, OrientedBox};
use crate::hand::DepthImage;

/// `dope.depth_refinement` (YAML; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthRefineConfig {
    pub enabled: bool,
    /// Which quantile of the per-pixel measured / predicted depth ratio the pose is scaled
    /// by (0.5 = median; higher resists occluders in front of the object).
    pub quantile: f64,
    /// Pixels sampled per side of the silhouette's bounding rectangle.
    pub grid: usize,
    /// Fewer silhouette pixels with a depth reading than this: the pose is left as it is.
    pub min_pixels: usize,
    /// Larger corrections than this are refused (the pose is left as it is).
    pub max_shift_m: f64,
    /// Rounds of slide and re-sample (the silhouette changes with the distance).
    pub iterations: usize,
    /// After the slide, fit position and orientation to the depth (see the module notes).
    pub fit_pose: bool,
    /// Pixels sampled per side of the fit's window (the silhouette's rectangle, widened).
    pub fit_grid: usize,
    /// Residuals beyond this (metres) count as this: occluders, background, other objects.
    pub fit_truncation_m: f64,
    /// A fit that turns the box by more than this (degrees) or moves it by more than
    /// `fit_max_shift_m` is refused (the slid pose is kept).
    pub fit_max_rotation_deg: f64,
    pub fit_max_shift_m: f64,
}

impl Default for DepthRefineConfig {
    fn default() -> Self {
        Self {
            enabled: false,
            quantile: 0.7,
            grid: 16,
            min_pixels: 12,
            max_shift_m: 0.25,
            iterations: 3,
            fit_pose: false,
            fit_grid: 20,
            fit_truncation_m: 0.01,
            fit_max_rotation_deg: 20.0,
            fit_max_shift_m: 0.015,
        }
    }
}

/// What the refinement did to one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Refinement {
    pub refined: OrientedBox,
    /// Distance moved along the ray (metres; positive: farther from the camera).
    pub shift_m: f64,
}

/// A depth reading on the sampling lattice: where it was sampled (u, v), its pixel and
/// its value (millimetres, never 0).
struct Reading {
    u: f64,
    v: f64,
    col: usize,
    row: usize,
    millimetres: u16,
}

/// The depth readings on a `grid` x `grid` lattice over the box's silhouette rectangle,
/// widened by `widen` times the rectangle's size on each side; pixels outside the image or
/// without a return are skipped.
fn readings_over_silhouette(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    grid: usize,
    widen: f64,
) -> Vec<Reading> {
    let corners: Vec<[f64; 2]> = object
        .cuboid_points()
        .iter()
        .filter_map(|p| camera.project(*p))
        .collect();
    if corners.len() < 9 {
        return Vec::new();
    }
    let (mut u0, mut u1, mut v0, mut v1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for [u, v] in &corners {
        (u0, u1, v0, v1) = (u0.min(*u), u1.max(*u), v0.min(*v), v1.max(*v));
    }
    let (du, dv) = ((u1 - u0) * widen, (v1 - v0) * widen);
    let (u0, u1, v0, v1) = (u0 - du, u1 + du, v0 - dv, v1 + dv);
    let grid = grid.max(2);
    let mut readings = Vec::with_capacity(grid * grid);
    for i in 0..grid {
        for j in 0..grid {
            let u = u0 + (u1 - u0) * (i as f64 + 0.5) / grid as f64;
            let v = v0 + (v1 - v0) * (j as f64 + 0.5) / grid as f64;
            let (col, row) = (u.floor(), v.floor());
            if col < 0.0 || row < 0.0 || col >= depth.width as f64 || row >= depth.height as f64 {
                continue;
            }
            let (col, row) = (col as usize, row as usize);
            let millimetres = depth.data[row * depth.width + col];
            if millimetres != 0 {
                readings.push(Reading {
                    u,
                    v,
                    col,
                    row,
                    millimetres,
                });
            }
        }
    }
    readings
}

/// The measured / predicted depth ratios over the box's silhouette.
fn depth_ratios(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    grid: usize,
) -> Vec<f64> {
    readings_over_silhouette(object, depth, camera, grid, 0.0)
        .iter()
        .filter_map(|r| {
            let direction = [
                (r.u - camera.cx) / camera.fx,
                (r.v - camera.cy) / camera.fy,
                1.0,
            ];
            let predicted = object.ray_entry(direction)?;
            Some(f64::from(r.millimetres) / 1000.0 / predicted)
        })
        .collect()
}

/// `object` slid along the ray through its centre to agree with `depth`; `None` when the
/// depth says too little (too few readings in the silhouette) or asks for a larger move
/// than `max_shift_m`.
pub fn refine_along_ray(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    config: &DepthRefineConfig,
) -> Option<Refinement> {
    if depth.data.len() != depth.width * depth.height || depth.width == 0 {
        return None;
    }
    let mut current = *object;
    for _ in 0..config.iterations.max(1) {
        let mut ratios = depth_ratios(&current, depth, camera, config.grid);
        if ratios.len() < config.min_pixels.max(1) {
            return None;
        }
        ratios.sort_by(f64::total_cmp);
        let at = ((ratios.len() - 1) as f64 * config.quantile.clamp(0.0, 1.0)).round() as usize;
        let scale = ratios[at];
        if !scale.is_finite() || scale <= 0.0 {
            return None;
        }
        current.center = current.center.map(|c| c * scale);
    }
    let distance = |c: [f64; 3]| c.iter().map(|v| v * v).sum::<f64>().sqrt();
    let shift_m = distance(current.center) - distance(object.center);
    (shift_m.abs() <= config.max_shift_m).then_some(Refinement {
        refined: current,
        shift_m,
    })
}

/// One depth reading the fit scores: its ray (z = 1) and measured camera-frame point.
struct FitSample {
    direction: [f64; 3],
    measured_z: f64,
    point: [f64; 3],
}

/// The readings in the box's silhouette rectangle widened by half its size each way (the
/// fit's cost keeps the distance term to readings near the box; background far behind
/// still counts where the box would cover it).
fn fit_samples(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    grid: usize,
) -> Vec<FitSample> {
    readings_over_silhouette(object, depth, camera, grid, 0.5)
        .iter()
        .map(|r| {
            // The reading's own pixel centre, so the measured point lies on its ray.
            let (u, v) = (r.col as f64 + 0.5, r.row as f64 + 0.5);
            let measured_z = f64::from(r.millimetres) / 1000.0;
            FitSample {
                direction: [
                    (u - camera.cx) / camera.fx,
                    (v - camera.cy) / camera.fy,
                    1.0,
                ],
                measured_z,
                point: camera.back_project(u, v, measured_z),
            }
        })
        .collect()
}

/// A box in its own frame, set up once per candidate pose: the fit scores hundreds of
/// readings against each candidate.
struct BoxFrame {
    /// Camera-to-box rotation (rows: the box's axes in the camera frame).
    to_box: [[f64; 3]; 3],
    /// The camera centre in box coordinates.
    camera_in_box: [f64; 3],
    center: [f64; 3],
    half: [f64; 3],
}

impl BoxFrame {
    fn new(object: &OrientedBox) -> Self {
        // The rows of R^T are the columns of R: the box's unit axes rotated into the camera.
        let to_box = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
            .map(|axis| crate::geometry::rotate(object.rotation, axis));
        Self {
            to_box,
            camera_in_box: Self::apply(&to_box, object.center.map(|c| -c)),
            center: object.center,
            half: object.size.map(|s| s / 2.0),
        }
    }

    fn apply(rows: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        rows.map(|r| r[0] * v[0] + r[1] * v[1] + r[2] * v[2])
    }

    /// As [`OrientedBox::ray_entry`].
    fn ray_entry(&self, direction: [f64; 3]) -> Option<f64> {
        crate::geometry::slab_entry(
            self.camera_in_box,
            Self::apply(&self.to_box, direction),
            self.half,
        )
    }

    /// Distance from `point` (camera frame) to the box (0 inside).
    fn distance(&self, point: [f64; 3]) -> f64 {
        let local = Self::apply(&self.to_box, [0, 1, 2].map(|i| point[i] - self.center[i]));
        (0..3)
            .map(|i| (local[i].abs() - self.half[i]).max(0.0).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// How badly `object` explains the readings: the sum of squared residuals, each truncated
/// at `truncation`; along the ray where the box covers the pixel, the point's distance to
/// the box where it does not but the point is near it, nothing for background past it.
fn fit_cost(object: &OrientedBox, samples: &[FitSample], truncation: f64) -> f64 {
    let reach = object.size.iter().map(|s| s * s).sum::<f64>().sqrt();
    let frame = BoxFrame::new(object);
    samples
        .iter()
        .map(|s| match frame.ray_entry(s.direction) {
            Some(predicted) => (s.measured_z - predicted).clamp(-truncation, truncation),
            None if (s.measured_z - object.center[2]).abs() < reach => {
                frame.distance(s.point).min(truncation)
            }
            None => 0.0,
        })
        .map(|r| r * r)
        .sum()
}

/// `object` turned by the rotation vector `r` (camera frame, about its centre) and moved
/// by `t`.
fn perturbed(object: &OrientedBox, r: [f64; 3], t: [f64; 3]) -> OrientedBox {
    let [x, y, z, w] = object.rotation;
    let current = nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(w, x, y, z));
    let turned = nalgebra::UnitQuaternion::from_scaled_axis(nalgebra::Vector3::from(r)) * current;
    let q = turned.quaternion();
    OrientedBox {
        center: [0, 1, 2].map(|i| object.center[i] + t[i]),
        rotation: [q.i, q.j, q.k, q.w],
        size: object.size,
    }
}

/// `object` fitted to `depth` in position and orientation (see the module notes); `None`
/// when too few readings are near it or the fit wants more than the configured limits.
pub fn fit_to_depth(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    config: &DepthRefineConfig,
) -> Option<OrientedBox> {
    if depth.data.len() != depth.width * depth.height || depth.width == 0 {
        return None;
    }
    let samples = fit_samples(object, depth, camera, config.fit_grid);
    if samples.len() < config.min_pixels.max(1) {
        return None;
    }
    let truncation = config.fit_truncation_m.max(1e-4);
    // Pattern search: try each of the six coordinates up and down, keep what lowers the
    // cost, halve the steps when nothing does.
    let (mut r, mut t) = ([0.0f64; 3], [0.0f64; 3]);
    let mut best = fit_cost(object, &samples, truncation);
    let (mut rotation_step, mut shift_step) = (3f64.to_radians(), 0.006);
    for _level in 0..9 {
        for _round in 0..8 {
            let mut improved = false;
            for coordinate in 0..6 {
                for sign in [1.0, -1.0] {
                    let (mut r2, mut t2) = (r, t);
                    if coordinate < 3 {
                        r2[coordinate] += sign * rotation_step;
                    } else {
                        t2[coordinate - 3] += sign * shift_step;
                    }
                    let cost = fit_cost(&perturbed(object, r2, t2), &samples, truncation);
                    if cost < best {
                        (best, r, t, improved) = (cost, r2, t2, true);
                        break;
                    }
                }
            }
            if !improved {
                break;
            }
        }
        rotation_step /= 2.0;
        shift_step /= 2.0;
    }
    let turned_deg = r.iter().map(|v| v * v).sum::<f64>().sqrt().to_degrees();
    let moved_m = t.iter().map(|v| v * v).sum::<f64>().sqrt();
    (turned_deg <= config.fit_max_rotation_deg && moved_m <= config.fit_max_shift_m)
        .then(|| perturbed(object, r, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A depth image of one box (and optionally an occluder plane) seen by `camera`.
    fn render(
        object: &OrientedBox,
        camera: &Intrinsics,
        w: usize,
        h: usize,
        occluder: Option<(usize, f64)>,
    ) -> Vec<u16> {
        let mut depth = vec![900u16; w * h];
        for v in 0..h {
            for u in 0..w {
                let direction = [
                    (u as f64 + 0.5 - camera.cx) / camera.fx,
                    (v as f64 + 0.5 - camera.cy) / camera.fy,
                    1.0,
                ];
                if let Some(t) = object.ray_entry(direction) {
                    depth[v * w + u] = (t * 1000.0).round() as u16;
                }
                if let Some((rows, z)) = occluder
                    && v < rows
                {
                    depth[v * w + u] = (z * 1000.0) as u16;
                }
            }
        }
        depth
    }

    #[test]
    fn a_pose_too_far_along_its_ray_is_pulled_onto_the_measured_surface() {
        let camera = Intrinsics {
            fx: 300.0,
            fy: 300.0,
            cx: 80.0,
            cy: 60.0,
        };
        let truth = OrientedBox {
            center: [0.02, 0.01, 0.5],
            rotation: [0.2, 0.1, 0.0, 0.97467943],
            size: [0.07, 0.07, 0.06],
        };
        let (w, h) = (160, 120);
        let depth = render(&truth, &camera, w, h, None);
        let view = DepthImage {
            data: &depth,
            width: w,
            height: h,
        };
        // 8 cm too far along the ray, as the network's misses are.
        let far = OrientedBox {
            center: truth.center.map(|c| c * 1.16),
            ..truth
        };
        let config = DepthRefineConfig {
            enabled: true,
            ..DepthRefineConfig::default()
        };
        let refined = refine_along_ray(&far, &view, &camera, &config).expect("refined");
        let error = (0..3)
            .map(|i| (refined.refined.center[i] - truth.center[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(error < 0.01, "{error} m off after refinement");
        assert!(refined.shift_m < -0.07, "{}", refined.shift_m);
        // An accurate pose stays put.
        let kept = refine_along_ray(&truth, &view, &camera, &config).expect("refined");
        assert!(kept.shift_m.abs() < 0.005, "{}", kept.shift_m);
        // A hand plane over the top 40 % of the image: still within 1 cm.
        let occluded = render(&truth, &camera, w, h, Some((48, 0.3)));
        let view = DepthImage {
            data: &occluded,
            width: w,
            height: h,
        };
        let refined = refine_along_ray(&far, &view, &camera, &config).expect("refined");
        let error = (0..3)
            .map(|i| (refined.refined.center[i] - truth.center[i]).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(error < 0.01, "{error} m off with an occluder");
        // No depth readings: nothing to say.
        let empty = vec![0u16; w * h];
        let none = DepthImage {
            data: &empty,
            width: w,
            height: h,
        };
        assert_eq!(refine_along_ray(&far, &none, &camera, &config), None);
    }

    #[test]
    fn the_fit_box_frame_agrees_with_the_oriented_box() {
        let object = OrientedBox {
            center: [0.03, -0.02, 0.5],
            rotation: [0.3, -0.2, 0.1, 0.92736184],
            size: [0.09, 0.07, 0.06],
        };
        let frame = BoxFrame::new(&object);
        for i in 0..400 {
            let (u, v) = ((i % 20) as f64 * 0.01 - 0.04, (i / 20) as f64 * 0.01 - 0.14);
            let direction = [u, v, 1.0];
            match (object.ray_entry(direction), frame.ray_entry(direction)) {
                (Some(a), Some(b)) => assert!((a - b).abs() < 1e-12),
                (a, b) => assert_eq!(a, b),
            }
            let point = [u, v, 0.45 + 0.001 * (i % 7) as f64];
            let inside = (0..3).all(|k| {
                let offset = [0, 1, 2].map(|j| point[j] - object.center[j]);
                let [x, y, z, w] = object.rotation;
                crate::geometry::rotate([-x, -y, -z, w], offset)[k].abs() <= object.size[k] / 2.0
            });
            assert_eq!(frame.distance(point) == 0.0, inside);
        }
    }

    #[test]
    fn a_turned_and_shifted_pose_is_fitted_back_onto_the_depth() {
        let camera = Intrinsics {
            fx: 250.0,
            fy: 250.0,
            cx: 80.0,
            cy: 60.0,
        };
        // A box seen from above and in front, as the generator's camera sees the table.
        let tilt = nalgebra::UnitQuaternion::from_euler_angles(-2.2, 0.0, 0.4);
        let q = tilt.quaternion();
        let truth = OrientedBox {
            center: [0.01, 0.02, 0.45],
            rotation: [q.i, q.j, q.k, q.w],
            size: [0.09, 0.07, 0.06],
        };
        let (w, h) = (160, 120);
        let depth = render(&truth, &camera, w, h, None);
        let view = DepthImage {
            data: &depth,
            width: w,
            height: h,
        };
        let off = perturbed(&truth, [0.0, 0.06, 0.1], [0.006, -0.004, 0.005]);
        let angle = |a: &OrientedBox| {
            let unit = |r: [f64; 4]| {
                nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                    r[3], r[0], r[1], r[2],
                ))
            };
            unit(a.rotation)
                .angle_to(&unit(truth.rotation))
                .to_degrees()
        };
        let distance = |a: &OrientedBox| {
            (0..3)
                .map(|i| (a.center[i] - truth.center[i]).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        assert!(angle(&off) > 6.0 && distance(&off) > 0.008);
        let config = DepthRefineConfig {
            enabled: true,
            fit_pose: true,
            ..DepthRefineConfig::default()
        };
        let fitted = fit_to_depth(&off, &view, &camera, &config).expect("fitted");
        assert!(
            angle(&fitted) < 1.0,
            "{} deg off after the fit",
            angle(&fitted)
        );
        // Silhouette pixels flip between box and background, which bounds the precision
        // at a pixel or two (1.8 mm at this range).
        assert!(
            distance(&fitted) < 0.005,
            "{} m off after the fit",
            distance(&fitted)
        );
        // The truth is a fixed point; a fit asking for more than the limits is refused.
        let kept = fit_to_depth(&truth, &view, &camera, &config).expect("fitted");
        assert!(angle(&kept) < 0.5 && distance(&kept) < 0.001);
        let strict = DepthRefineConfig {
            fit_max_rotation_deg: 2.0,
            ..config
        };
        assert_eq!(fit_to_depth(&off, &view, &camera, &strict), None);
    }
}

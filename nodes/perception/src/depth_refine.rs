//! RGB-D refinement of a pose found in colour: a DOPE pose is good across the viewing ray
//! but its distance along the ray rests on the network's corner layout (a few pixels of
//! corner error move a small object centimetres in depth). The aligned depth image says
//! where the object's surface is: the pose is slid along the ray through its centre until
//! the depth its box predicts inside its silhouette matches the measured depth.
//!
//! Occluders (a hand over the object) read nearer than the object, background seen past
//! its edges farther: the match uses a high quantile of the measured / predicted depth
//! ratio over the silhouette, so partly hidden objects are not pulled towards the hand.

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

/// The measured / predicted depth ratios over the box's silhouette.
fn depth_ratios(
    object: &OrientedBox,
    depth: &DepthImage<'_>,
    camera: &Intrinsics,
    grid: usize,
) -> Vec<f64> {
    let corners: Vec<[f64; 2]> = object
        .cuboid_points()
        .iter()
        .filter_map(|p| camera.project(*p))
        .collect();
    if corners.len() < 9 {
        return Vec::new();
    }
    let fold = |f: fn(f64, f64) -> f64, start: f64, axis: usize| {
        corners.iter().map(|c| c[axis]).fold(start, f)
    };
    let (u0, u1) = (
        fold(f64::min, f64::INFINITY, 0),
        fold(f64::max, f64::NEG_INFINITY, 0),
    );
    let (v0, v1) = (
        fold(f64::min, f64::INFINITY, 1),
        fold(f64::max, f64::NEG_INFINITY, 1),
    );
    let grid = grid.max(2);
    let mut ratios = Vec::with_capacity(grid * grid);
    for i in 0..grid {
        for j in 0..grid {
            let u = u0 + (u1 - u0) * (i as f64 + 0.5) / grid as f64;
            let v = v0 + (v1 - v0) * (j as f64 + 0.5) / grid as f64;
            let (col, row) = (u.floor(), v.floor());
            if col < 0.0 || row < 0.0 || col >= depth.width as f64 || row >= depth.height as f64 {
                continue;
            }
            let measured = depth.data[row as usize * depth.width + col as usize];
            if measured == 0 {
                continue;
            }
            let direction = [
                (u - camera.cx) / camera.fx,
                (v - camera.cy) / camera.fy,
                1.0,
            ];
            if let Some(predicted) = object.ray_entry(direction) {
                ratios.push(f64::from(measured) / 1000.0 / predicted);
            }
        }
    }
    ratios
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
}

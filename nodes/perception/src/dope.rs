//! DOPE post-processing (Tremblay et al. 2018; the facts in ../shared/docs/perception.md):
//! belief maps (8 cuboid corners + centroid) and affinity fields (a 2D vector per corner
//! pointing to its centroid), both at stride 8 -> peaks -> corners assigned to centroids ->
//! PnP (SQPnP) with the known cuboid -> object poses in the camera frame.

use crate::geometry::{Intrinsics, OrientedBox};

/// Post-processing thresholds (DOPE's ROS node defaults).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DopeConfig {
    /// Peaks must exceed this in the smoothed map.
    pub thresh_map: f32,
    /// Centroids and corners need at least this raw score.
    pub thresh_points: f32,
    /// Largest L2 distance between the affinity direction and the direction to a centroid.
    pub thresh_angle: f64,
    /// Gaussian smoothing before the peak search, in image pixels (DOPE: 3).
    pub sigma_px: f64,
    /// Sub-cell offset added to a peak before scaling by the stride (DOPE: 0.4395).
    pub peak_offset: f64,
    /// Map stride in pixels.
    pub stride: f64,
}

impl Default for DopeConfig {
    fn default() -> Self {
        Self {
            thresh_map: 0.01,
            thresh_points: 0.1,
            thresh_angle: 0.5,
            sigma_px: 3.0,
            peak_offset: 0.4395,
            stride: 8.0,
        }
    }
}

/// One map stack: `channels x height x width`, row-major.
#[derive(Debug, Clone, Copy)]
pub struct Maps<'a> {
    pub data: &'a [f32],
    pub channels: usize,
    pub height: usize,
    pub width: usize,
}

impl Maps<'_> {
    fn channel(&self, c: usize) -> &[f32] {
        let n = self.height * self.width;
        &self.data[c * n..(c + 1) * n]
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DopeError {
    #[error("{what}: {got} values for {channels} x {height} x {width}")]
    Size {
        what: &'static str,
        got: usize,
        channels: usize,
        height: usize,
        width: usize,
    },
    #[error("{what}: {got} channels, {want} expected")]
    Channels {
        what: &'static str,
        got: usize,
        want: usize,
    },
}

/// A peak: sub-cell position in map cells and its raw score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    pub x: f64,
    pub y: f64,
    pub score: f32,
}

fn gaussian_smooth(map: &[f32], h: usize, w: usize, sigma: f64) -> Vec<f32> {
    if sigma <= 0.0 {
        return map.to_vec();
    }
    let radius = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-radius..=radius)
        .map(|i| (-(i * i) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let norm: f64 = kernel.iter().sum();
    let pass = |src: &[f32], horizontal: bool| -> Vec<f32> {
        let mut out = vec![0.0f32; src.len()];
        for r in 0..h {
            for c in 0..w {
                let mut acc = 0.0f64;
                for (k, weight) in kernel.iter().enumerate() {
                    let offset = k as isize - radius;
                    // Edges clamp (scipy's "nearest").
                    let (rr, cc) = if horizontal {
                        (r as isize, (c as isize + offset).clamp(0, w as isize - 1))
                    } else {
                        ((r as isize + offset).clamp(0, h as isize - 1), c as isize)
                    };
                    acc += weight * f64::from(src[rr as usize * w + cc as usize]);
                }
                out[r * w + c] = (acc / norm) as f32;
            }
        }
        out
    };
    pass(&pass(map, true), false)
}

/// Peaks of one map: local maxima (4-neighbour `>=`) of the smoothed map above
/// `thresh_map`, refined by the weighted mean of the raw map over a 5 x 5 window.
pub fn find_peaks(map: &[f32], h: usize, w: usize, config: &DopeConfig) -> Vec<Peak> {
    let smooth = gaussian_smooth(map, h, w, config.sigma_px / config.stride);
    let mut peaks = Vec::new();
    for r in 0..h {
        for c in 0..w {
            let v = smooth[r * w + c];
            if v.is_nan() || v <= config.thresh_map {
                continue;
            }
            let neighbours = [
                (r > 0).then(|| smooth[(r - 1) * w + c]),
                (r + 1 < h).then(|| smooth[(r + 1) * w + c]),
                (c > 0).then(|| smooth[r * w + c - 1]),
                (c + 1 < w).then(|| smooth[r * w + c + 1]),
            ];
            if neighbours.iter().flatten().any(|&n| n > v) {
                continue;
            }
            // Ties (plateaus) keep the first cell only.
            if neighbours[0].is_some_and(|n| n == v) || neighbours[2].is_some_and(|n| n == v) {
                continue;
            }
            let (mut sum, mut sx, mut sy) = (0.0f64, 0.0f64, 0.0f64);
            for rr in r.saturating_sub(2)..(r + 3).min(h) {
                for cc in c.saturating_sub(2)..(c + 3).min(w) {
                    let m = f64::from(map[rr * w + cc].max(0.0));
                    sum += m;
                    sx += m * cc as f64;
                    sy += m * rr as f64;
                }
            }
            let (x, y) = if sum > 0.0 {
                (sx / sum, sy / sum)
            } else {
                (c as f64, r as f64)
            };
            peaks.push(Peak {
                x,
                y,
                score: map[r * w + c],
            });
        }
    }
    peaks
}

/// The 2D points of one detected object, in image pixels (`None` where a corner was not
/// found), in DOPE's order (8 corners, centroid).
#[derive(Debug, Clone, PartialEq)]
pub struct CuboidDetection {
    pub points: [Option<[f64; 2]>; 9],
    pub score: f32,
}

/// Peaks -> objects: every centroid peak above `thresh_points` starts an object; each
/// corner candidate goes to the nearest centroid its affinity vector points at (within
/// `thresh_angle`), and each object keeps its closest candidate per corner.
pub fn detect_cuboids(
    beliefs: &Maps<'_>,
    affinities: &Maps<'_>,
    config: &DopeConfig,
) -> Result<Vec<CuboidDetection>, DopeError> {
    for (what, maps, want) in [
        ("belief maps", beliefs, 9),
        ("affinity fields", affinities, 16),
    ] {
        if maps.data.len() != maps.channels * maps.height * maps.width {
            return Err(DopeError::Size {
                what,
                got: maps.data.len(),
                channels: maps.channels,
                height: maps.height,
                width: maps.width,
            });
        }
        if maps.channels != want {
            return Err(DopeError::Channels {
                what,
                got: maps.channels,
                want,
            });
        }
    }
    let (h, w) = (beliefs.height, beliefs.width);
    let to_px = |p: &Peak| {
        [
            (p.x + config.peak_offset) * config.stride,
            (p.y + config.peak_offset) * config.stride,
        ]
    };
    let centroids: Vec<Peak> = find_peaks(beliefs.channel(8), h, w, config)
        .into_iter()
        .filter(|p| p.score > config.thresh_points)
        .collect();
    let mut objects: Vec<CuboidDetection> = centroids
        .iter()
        .map(|c| {
            let mut points = [None; 9];
            points[8] = Some(to_px(c));
            CuboidDetection {
                points,
                score: c.score,
            }
        })
        .collect();
    // Per corner and object: the distance of the kept candidate to the centroid.
    let mut kept = vec![vec![f64::INFINITY; objects.len()]; 8];
    for (corner, kept) in kept.iter_mut().enumerate() {
        for candidate in find_peaks(beliefs.channel(corner), h, w, config) {
            if candidate.score < config.thresh_points {
                continue;
            }
            let cell = (
                (candidate.y.round() as usize).min(h - 1),
                (candidate.x.round() as usize).min(w - 1),
            );
            let index = cell.0 * w + cell.1;
            let ax = f64::from(affinities.channel(2 * corner)[index]) * 10.0;
            let ay = f64::from(affinities.channel(2 * corner + 1)[index]) * 10.0;
            let norm = (ax * ax + ay * ay).sqrt();
            if norm < 1e-9 {
                continue;
            }
            let (ax, ay) = (ax / norm, ay / norm);
            let best = centroids
                .iter()
                .enumerate()
                .filter_map(|(k, c)| {
                    let (dx, dy) = (c.x - candidate.x, c.y - candidate.y);
                    let distance = (dx * dx + dy * dy).sqrt();
                    if distance < 1e-9 {
                        return None;
                    }
                    let (ux, uy) = (dx / distance, dy / distance);
                    let angle = ((ux - ax).powi(2) + (uy - ay).powi(2)).sqrt();
                    (angle < config.thresh_angle).then_some((k, distance))
                })
                .min_by(|a, b| a.1.total_cmp(&b.1));
            if let Some((k, distance)) = best
                && distance < kept[k]
            {
                kept[k] = distance;
                objects[k].points[corner] = Some(to_px(&candidate));
            }
        }
    }
    Ok(objects)
}

/// A solved pose: rotation (row-major 3 x 3, object -> camera) and translation (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CuboidPose {
    pub rotation: [[f64; 3]; 3],
    pub translation: [f64; 3],
}

impl CuboidPose {
    /// Unit quaternion `[x, y, z, w]` of the rotation.
    pub fn quaternion(&self) -> [f64; 4] {
        let m = &self.rotation;
        let trace = m[0][0] + m[1][1] + m[2][2];
        let q = if trace > 0.0 {
            let s = (trace + 1.0).sqrt() * 2.0;
            [
                (m[2][1] - m[1][2]) / s,
                (m[0][2] - m[2][0]) / s,
                (m[1][0] - m[0][1]) / s,
                0.25 * s,
            ]
        } else if m[0][0] > m[1][1] && m[0][0] > m[2][2] {
            let s = (1.0 + m[0][0] - m[1][1] - m[2][2]).sqrt() * 2.0;
            [
                0.25 * s,
                (m[0][1] + m[1][0]) / s,
                (m[0][2] + m[2][0]) / s,
                (m[2][1] - m[1][2]) / s,
            ]
        } else if m[1][1] > m[2][2] {
            let s = (1.0 + m[1][1] - m[0][0] - m[2][2]).sqrt() * 2.0;
            [
                (m[0][1] + m[1][0]) / s,
                0.25 * s,
                (m[1][2] + m[2][1]) / s,
                (m[0][2] - m[2][0]) / s,
            ]
        } else {
            let s = (1.0 + m[2][2] - m[0][0] - m[1][1]).sqrt() * 2.0;
            [
                (m[0][2] + m[2][0]) / s,
                (m[1][2] + m[2][1]) / s,
                0.25 * s,
                (m[1][0] - m[0][1]) / s,
            ]
        };
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        q.map(|v| v / n)
    }
}

/// The cuboid's 8 corners and centroid in its own frame (DOPE's order).
fn model_points(size: [f64; 3]) -> [[f64; 3]; 9] {
    OrientedBox {
        center: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
        size,
    }
    .cuboid_points()
}

/// PnP of one detection with a cuboid of `size` (metres, x / y / z): all found points
/// (at least 4), zero distortion. A solution behind the camera is flipped (translation
/// negated, rotated 180 degrees about the optical axis), as DOPE does.
pub fn solve_pose(
    detection: &CuboidDetection,
    size: [f64; 3],
    camera: &Intrinsics,
) -> Option<CuboidPose> {
    let pairs: Vec<([f64; 3], [f64; 2])> = model_points(size)
        .iter()
        .zip(&detection.points)
        .filter_map(|(p3, p2)| p2.map(|p2| (*p3, p2)))
        .collect();
    solve_correspondences(&pairs, camera)
}

/// Whether the model points are spread in two directions at least (the second principal
/// spread at least 1 % of the largest): points on a line or nearly so fix no pose.
fn spans_space(pairs: &[([f64; 3], [f64; 2])]) -> bool {
    let n = pairs.len() as f64;
    let mean = [0, 1, 2].map(|i| pairs.iter().map(|(p, _)| p[i]).sum::<f64>() / n);
    let mut covariance = nalgebra::Matrix3::<f64>::zeros();
    for (p, _) in pairs {
        let d = nalgebra::Vector3::new(p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
        covariance += d * d.transpose();
    }
    let mut eigen: Vec<f64> = covariance.symmetric_eigenvalues().iter().copied().collect();
    eigen.sort_by(f64::total_cmp);
    eigen[2] > 0.0 && eigen[1] >= 1e-4 * eigen[2]
}

/// PnP (SQPnP) of model points (object frame) seen at image pixels; at least 4 pairs.
fn solve_correspondences(
    pairs: &[([f64; 3], [f64; 2])],
    camera: &Intrinsics,
) -> Option<CuboidPose> {
    if pairs.len() < 4 {
        return None;
    }
    let object: Vec<glam_sqpnp::Vec3> = pairs
        .iter()
        .map(|(p3, _)| glam_sqpnp::Vec3::new(p3[0] as f32, p3[1] as f32, p3[2] as f32))
        .collect();
    let image: Vec<glam_sqpnp::Vec2> = pairs
        .iter()
        .map(|(_, [u, v])| {
            glam_sqpnp::Vec2::new(
                ((u - camera.cx) / camera.fx) as f32,
                ((v - camera.cy) / camera.fy) as f32,
            )
        })
        .collect();
    if !spans_space(pairs) {
        return None;
    }
    // SQPnP unwraps a 3 x 3 inverse that a near-degenerate point set can make singular;
    // such a set has no pose to give, and the node must keep running.
    let solved = std::panic::catch_unwind(|| {
        let mut solver = sqpnp::Solver::<sqpnp::DefaultParameters>::new();
        if !solver.solve(&object, &image, None) {
            return None;
        }
        let solution = solver.best_solution()?;
        Some((solution.rotation_matrix(), solution.translation()))
    });
    let (r, t) = solved.ok().flatten()?;
    // glam matrices are column-major: column j holds row entries (0..3, j).
    let mut rotation = [[0.0f64; 3]; 3];
    for (j, column) in [r.x_axis, r.y_axis, r.z_axis].iter().enumerate() {
        rotation[0][j] = f64::from(column.x);
        rotation[1][j] = f64::from(column.y);
        rotation[2][j] = f64::from(column.z);
    }
    let mut translation = [f64::from(t.x), f64::from(t.y), f64::from(t.z)];
    if translation[2] < 0.0 {
        translation = translation.map(|v| -v);
        for row in rotation.iter_mut().take(2) {
            for v in row.iter_mut() {
                *v = -*v;
            }
        }
    }
    Some(CuboidPose {
        rotation,
        translation,
    })
}

/// Outlier handling in the PnP (YAML `dope.robust_pnp`; unknown keys rejected). A network
/// near a symmetric object's labelling boundary mixes two corner labellings (each corner
/// lands on a true corner, some under the other labelling's name), and a hand over a
/// corner can misplace one; PnP over all nine points then bends the whole pose, often by
/// centimetres along the ray or to a degenerate pose near the camera. Off
/// (`max_dropped: 0`): DOPE's PnP over every point.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RobustPnpConfig {
    /// A point farther than this (image pixels) from its reprojection is an outlier.
    pub outlier_px: f64,
    /// At most this many points are left out when looking for the pose most points agree
    /// on (0: off; 9 points: 1 tries 9 subsets, 2 another 36, 3 another 84).
    pub max_dropped: usize,
    /// The cuboids are uniformly coloured, so symmetric about their own z axis (by 180
    /// degrees, 90 when x = y): a corner may stand for any of its symmetric images. True
    /// for the networks trained on our synthetic objects, not for textured (YCB) objects.
    pub yaw_symmetric: bool,
}

impl Default for RobustPnpConfig {
    fn default() -> Self {
        Self {
            outlier_px: 4.0,
            max_dropped: 0,
            yaw_symmetric: false,
        }
    }
}

/// The turns about the cuboid's z axis that map it onto itself (identity first).
fn symmetry_turns(size: [f64; 3], yaw_symmetric: bool) -> Vec<[f64; 4]> {
    if !yaw_symmetric {
        return vec![[0.0, 0.0, 0.0, 1.0]];
    }
    let steps = crate::geometry::cuboid_yaw_symmetry(size);
    (0..steps)
        .map(|k| {
            let half = std::f64::consts::PI * k as f64 / steps as f64;
            [0.0, 0.0, half.sin(), half.cos()]
        })
        .collect()
}

/// Pixel of object-frame point `p` under `pose`.
fn project_with(pose: &CuboidPose, camera: &Intrinsics, p: [f64; 3]) -> Option<[f64; 2]> {
    let r = &pose.rotation;
    camera.project(
        [0, 1, 2].map(|i| r[i][0] * p[0] + r[i][1] * p[1] + r[i][2] * p[2] + pose.translation[i]),
    )
}

/// Per found point: the model point (among its symmetric images) that `pose` projects
/// nearest to it, and that distance in pixels.
fn nearest_images(
    detection: &CuboidDetection,
    model: &[[f64; 3]; 9],
    turns: &[[f64; 4]],
    camera: &Intrinsics,
    pose: &CuboidPose,
) -> Vec<([f64; 3], [f64; 2], f64)> {
    model
        .iter()
        .zip(&detection.points)
        .filter_map(|(p3, p2)| {
            let [u, v] = (*p2)?;
            let (point, error) = turns
                .iter()
                .map(|q| {
                    let image = crate::geometry::rotate(*q, *p3);
                    let error = project_with(pose, camera, image)
                        .map_or(f64::INFINITY, |[pu, pv]| (pu - u).hypot(pv - v));
                    (image, error)
                })
                .min_by(|a, b| a.1.total_cmp(&b.1))?;
            Some((point, [u, v], error))
        })
        .collect()
}

/// How many found points `pose` explains within `outlier_px` (a corner by any of its
/// symmetric images), and the sum of their squared errors.
fn consensus(
    detection: &CuboidDetection,
    model: &[[f64; 3]; 9],
    turns: &[[f64; 4]],
    camera: &Intrinsics,
    pose: &CuboidPose,
    outlier_px: f64,
) -> (usize, f64) {
    nearest_images(detection, model, turns, camera, pose)
        .iter()
        .filter(|(_, _, e)| *e <= outlier_px)
        .fold((0, 0.0), |(n, sum), (_, _, e)| (n + 1, sum + e * e))
}

/// [`solve_pose`] robust to mislabelled and misplaced corners (see [`RobustPnpConfig`]):
/// when the all-points pose leaves a point unexplained, every subset without up to
/// `max_dropped` points (at least 5 left) is solved; the pose explaining the most points
/// (then the smallest error) wins, and is re-solved on the points it explains, each
/// paired with the symmetric image of its corner it explains best.
pub fn solve_pose_robust(
    detection: &CuboidDetection,
    size: [f64; 3],
    camera: &Intrinsics,
    config: &RobustPnpConfig,
) -> Option<CuboidPose> {
    let all = solve_pose(detection, size, camera);
    let found: Vec<usize> = (0..9).filter(|&k| detection.points[k].is_some()).collect();
    if config.max_dropped == 0 {
        return all;
    }
    let model = model_points(size);
    let turns = symmetry_turns(size, config.yaw_symmetric);
    let score =
        |pose: &CuboidPose| consensus(detection, &model, &turns, camera, pose, config.outlier_px);
    let mut best = all.map(|pose| (score(&pose), pose));
    if best.is_some_and(|((n, _), _)| n == found.len()) {
        return all;
    }
    let mut dropped = vec![Vec::new()];
    for _ in 0..config.max_dropped.min(found.len().saturating_sub(5)) {
        // Grow each set by one point after its last: every subset once.
        dropped = dropped
            .iter()
            .flat_map(|set: &Vec<usize>| {
                let from = set.last().map_or(0, |&k| k + 1);
                found
                    .iter()
                    .filter(move |&&k| k >= from)
                    .map(move |&k| [set.as_slice(), &[k]].concat())
            })
            .collect();
        for set in &dropped {
            let mut subset = detection.clone();
            for &k in set {
                subset.points[k] = None;
            }
            let Some(pose) = solve_pose(&subset, size, camera) else {
                continue;
            };
            let candidate = score(&pose);
            let better = best.is_none_or(|((n, error), _)| {
                candidate.0 > n || (candidate.0 == n && candidate.1 < error)
            });
            if better {
                best = Some((candidate, pose));
            }
        }
        if best.is_some_and(|((n, _), _)| n == found.len()) {
            break;
        }
    }
    let (_, pose) = best?;
    let explained: Vec<([f64; 3], [f64; 2])> =
        nearest_images(detection, &model, &turns, camera, &pose)
            .into_iter()
            .filter(|(_, _, e)| *e <= config.outlier_px)
            .map(|(p3, p2, _)| (p3, p2))
            .collect();
    solve_correspondences(&explained, camera).or(Some(pose))
}

/// Belief maps and affinity fields rendered from known projections, in DOPE's layout: a
/// Gaussian (sigma 0.8 cells) at each projected corner and centroid, and around each corner
/// (2 cells) the unit vector to its centroid scaled by 0.1 (DOPE's training targets; the
/// post-processing tests and the DOPE-contract test networks use them).
pub fn render_maps(
    objects: &[OrientedBox],
    camera: &Intrinsics,
    h: usize,
    w: usize,
    config: &DopeConfig,
) -> (Vec<f32>, Vec<f32>) {
    let (mut beliefs, mut affinities) = (vec![0.0f32; 9 * h * w], vec![0.0f32; 16 * h * w]);
    for object in objects {
        let px: Vec<[f64; 2]> = object
            .cuboid_points()
            .iter()
            .filter_map(|p| camera.project(*p))
            .collect();
        // Pixel -> map cell, the inverse of the post-processing's convention.
        let cell = |p: [f64; 2]| {
            [
                p[0] / config.stride - config.peak_offset,
                p[1] / config.stride - config.peak_offset,
            ]
        };
        let centroid = cell(px[8]);
        for (k, p) in px.iter().enumerate() {
            let [cx, cy] = cell(*p);
            for r in 0..h {
                for c in 0..w {
                    let d2 = (c as f64 - cx).powi(2) + (r as f64 - cy).powi(2);
                    let value = (-d2 / (2.0 * 0.8f64.powi(2))).exp() as f32;
                    let i = k * h * w + r * w + c;
                    beliefs[i] = beliefs[i].max(value);
                    if k < 8 && d2 < 4.0 {
                        let (dx, dy) = (centroid[0] - c as f64, centroid[1] - r as f64);
                        let n = (dx * dx + dy * dy).sqrt().max(1e-9);
                        affinities[2 * k * h * w + r * w + c] = (dx / n) as f32 * 0.1;
                        affinities[(2 * k + 1) * h * w + r * w + c] = (dy / n) as f32 * 0.1;
                    }
                }
            }
        }
    }
    (beliefs, affinities)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn about(axis: [f64; 3], degrees: f64) -> [f64; 4] {
        let h = degrees.to_radians() / 2.0;
        let n = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
        [
            axis[0] / n * h.sin(),
            axis[1] / n * h.sin(),
            axis[2] / n * h.sin(),
            h.cos(),
        ]
    }

    fn rotation_error_degrees(pose: &CuboidPose, truth: [f64; 4]) -> f64 {
        let q = pose.quaternion();
        let dot = q
            .iter()
            .zip(&truth)
            .map(|(a, b)| a * b)
            .sum::<f64>()
            .abs()
            .min(1.0);
        2.0 * dot.acos().to_degrees()
    }

    #[test]
    fn poses_from_rendered_maps_within_1cm_and_2deg() {
        let camera = Intrinsics {
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
        };
        let config = DopeConfig::default();
        // The YCB sugar box (9.27 x 17.63 x 4.51 cm) and gelatin box (8.92 x 7.31 x 3.00 cm).
        let sugar = OrientedBox {
            center: [-0.12, 0.02, 0.75],
            rotation: about([0.3, 1.0, 0.2], 35.0),
            size: [0.092677, 0.176253, 0.045134],
        };
        let gelatin = OrientedBox {
            center: [0.15, -0.03, 0.9],
            rotation: about([1.0, -0.4, 0.3], 60.0),
            size: [0.089183, 0.073115, 0.029983],
        };
        let (h, w) = (60, 80);
        let (beliefs, affinities) = render_maps(&[sugar, gelatin], &camera, h, w, &config);
        let detections = detect_cuboids(
            &Maps {
                data: &beliefs,
                channels: 9,
                height: h,
                width: w,
            },
            &Maps {
                data: &affinities,
                channels: 16,
                height: h,
                width: w,
            },
            &config,
        )
        .expect("valid maps");
        assert_eq!(detections.len(), 2);
        for truth in [sugar, gelatin] {
            // The detection whose centroid is nearest the true projection.
            let centre = camera.project(truth.center).expect("in front");
            let detection = detections
                .iter()
                .min_by(|a, b| {
                    let d = |x: &CuboidDetection| {
                        let p = x.points[8].expect("centroid");
                        (p[0] - centre[0]).hypot(p[1] - centre[1])
                    };
                    d(a).total_cmp(&d(b))
                })
                .expect("detected");
            assert!(
                detection.points.iter().all(Option::is_some),
                "all 9 points found"
            );
            let pose = solve_pose(detection, truth.size, &camera).expect("PnP");
            let error_cm = (0..3)
                .map(|i| (pose.translation[i] - truth.center[i]).powi(2))
                .sum::<f64>()
                .sqrt()
                * 100.0;
            let error_deg = rotation_error_degrees(&pose, truth.rotation);
            assert!(error_cm < 1.0, "translation error {error_cm} cm");
            assert!(error_deg < 2.0, "rotation error {error_deg} deg");
        }
    }

    /// `q` followed by a turn of `degrees` about the box's own z axis.
    fn turned_about_own_z(q: [f64; 4], degrees: f64) -> [f64; 4] {
        let unit = |q: [f64; 4]| {
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                q[3], q[0], q[1], q[2],
            ))
        };
        let r = unit(q) * unit(about([0.0, 0.0, 1.0], degrees));
        [r.i, r.j, r.k, r.w]
    }

    /// Translation error (cm) and the rotation error (deg) to the nearest of `equivalents`.
    fn pose_errors(pose: &CuboidPose, truth: &OrientedBox, equivalents: &[[f64; 4]]) -> (f64, f64) {
        let cm = (0..3)
            .map(|i| (pose.translation[i] - truth.center[i]).powi(2))
            .sum::<f64>()
            .sqrt()
            * 100.0;
        let deg = equivalents
            .iter()
            .map(|q| rotation_error_degrees(pose, *q))
            .fold(f64::INFINITY, f64::min);
        (cm, deg)
    }

    /// A flat square plate (25 x 25 x 2 cm) seen from above at an angle.
    fn square_plate() -> (Intrinsics, OrientedBox) {
        let camera = Intrinsics {
            fx: 615.0,
            fy: 615.0,
            cx: 320.0,
            cy: 240.0,
        };
        let plate = OrientedBox {
            center: [0.03, 0.05, 0.8],
            rotation: about([1.0, 0.2, 0.1], 140.0),
            size: [0.25, 0.25, 0.02],
        };
        (camera, plate)
    }

    fn projected(points: &[[f64; 3]; 9], camera: &Intrinsics) -> [Option<[f64; 2]>; 9] {
        points.map(|p| camera.project(p))
    }

    #[test]
    fn mixed_corner_labellings_of_a_symmetric_cuboid_are_resolved() {
        let (camera, plate) = square_plate();
        let turned = OrientedBox {
            rotation: turned_about_own_z(plate.rotation, 90.0),
            ..plate
        };
        // Corners 1, 3 and 5 named as the labelling turned by 90 degrees names them: each
        // lies on a true corner, under another corner's name (what a network does where
        // two labellings meet).
        let mut points = projected(&plate.cuboid_points(), &camera);
        let other = projected(&turned.cuboid_points(), &camera);
        for k in [1, 3, 5] {
            points[k] = other[k];
        }
        let detection = CuboidDetection { points, score: 1.0 };
        let equivalents: Vec<[f64; 4]> = [0.0, 90.0, 180.0, 270.0]
            .iter()
            .map(|d| turned_about_own_z(plate.rotation, *d))
            .collect();
        let plain = solve_pose(&detection, plate.size, &camera).expect("PnP");
        let (plain_cm, _) = pose_errors(&plain, &plate, &equivalents);
        assert!(
            plain_cm > 2.0,
            "the mixed points bend plain PnP ({plain_cm} cm)"
        );
        let config = RobustPnpConfig {
            outlier_px: 4.0,
            max_dropped: 3,
            yaw_symmetric: true,
        };
        let robust = solve_pose_robust(&detection, plate.size, &camera, &config).expect("PnP");
        let (cm, deg) = pose_errors(&robust, &plate, &equivalents);
        assert!(cm < 0.1, "translation error {cm} cm");
        assert!(deg < 0.5, "rotation error {deg} deg");
        // Off, it is DOPE's PnP.
        let off = RobustPnpConfig {
            max_dropped: 0,
            ..config
        };
        assert_eq!(
            solve_pose_robust(&detection, plate.size, &camera, &off),
            Some(plain)
        );
    }

    #[test]
    fn a_misplaced_corner_is_left_out() {
        let (camera, plate) = square_plate();
        let mut points = projected(&plate.cuboid_points(), &camera);
        // A hand over corner 6: the network puts it 60 px away.
        points[6] = points[6].map(|[u, v]| [u + 45.0, v - 40.0]);
        let detection = CuboidDetection { points, score: 1.0 };
        let config = RobustPnpConfig {
            outlier_px: 4.0,
            max_dropped: 1,
            yaw_symmetric: false,
        };
        let robust = solve_pose_robust(&detection, plate.size, &camera, &config).expect("PnP");
        let (cm, deg) = pose_errors(&robust, &plate, &[plate.rotation]);
        assert!(cm < 0.1 && deg < 0.5, "{cm} cm, {deg} deg");
        let plain = solve_pose(&detection, plate.size, &camera).expect("PnP");
        let (plain_cm, plain_deg) = pose_errors(&plain, &plate, &[plate.rotation]);
        assert!(
            plain_cm > 0.5 || plain_deg > 2.0,
            "{plain_cm} cm, {plain_deg} deg"
        );
        // Every point right: the all-points pose, untouched.
        let clean = CuboidDetection {
            points: projected(&plate.cuboid_points(), &camera),
            score: 1.0,
        };
        assert_eq!(
            solve_pose_robust(&clean, plate.size, &camera, &config),
            solve_pose(&clean, plate.size, &camera)
        );
    }

    #[test]
    fn degenerate_point_sets_give_no_pose_and_no_panic() {
        let (camera, _) = square_plate();
        // Model points on one line fix no pose.
        let line: Vec<([f64; 3], [f64; 2])> = (0..6)
            .map(|k| {
                (
                    [0.02 * k as f64, 0.0, 0.0],
                    [300.0 + 10.0 * k as f64, 200.0],
                )
            })
            .collect();
        assert_eq!(solve_correspondences(&line, &camera), None);
        // Every point seen at one pixel: whatever SQPnP makes of it, it returns.
        let model = model_points([0.1, 0.1, 0.05]);
        let one_pixel: Vec<([f64; 3], [f64; 2])> =
            model.iter().map(|p| (*p, [320.0, 240.0])).collect();
        let _ = solve_correspondences(&one_pixel, &camera);
    }

    #[test]
    fn malformed_maps_are_named_errors() {
        let data = vec![0.0f32; 9 * 4 * 4];
        let maps = Maps {
            data: &data,
            channels: 9,
            height: 4,
            width: 4,
        };
        let wrong = Maps {
            data: &data[..100],
            channels: 16,
            height: 4,
            width: 4,
        };
        let error = detect_cuboids(&maps, &wrong, &DopeConfig::default()).expect_err("size");
        assert!(error.to_string().contains("affinity fields"), "{error}");
        assert!(
            detect_cuboids(&maps, &maps, &DopeConfig::default()).is_err(),
            "9 affinity channels"
        );
    }
}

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

/// PnP of one detection with a cuboid of `size` (metres, x / y / z): all found points
/// (at least 4), zero distortion. A solution behind the camera is flipped (translation
/// negated, rotated 180 degrees about the optical axis), as DOPE does.
pub fn solve_pose(
    detection: &CuboidDetection,
    size: [f64; 3],
    camera: &Intrinsics,
) -> Option<CuboidPose> {
    let model = OrientedBox {
        center: [0.0; 3],
        rotation: [0.0, 0.0, 0.0, 1.0],
        size,
    }
    .cuboid_points();
    let mut object = Vec::new();
    let mut image = Vec::new();
    for (p3, p2) in model.iter().zip(&detection.points) {
        if let Some([u, v]) = p2 {
            object.push(glam_sqpnp::Vec3::new(
                p3[0] as f32,
                p3[1] as f32,
                p3[2] as f32,
            ));
            image.push(glam_sqpnp::Vec2::new(
                ((u - camera.cx) / camera.fx) as f32,
                ((v - camera.cy) / camera.fy) as f32,
            ));
        }
    }
    if object.len() < 4 {
        return None;
    }
    let mut solver = sqpnp::Solver::<sqpnp::DefaultParameters>::new();
    if !solver.solve(&object, &image, None) {
        return None;
    }
    let solution = solver.best_solution()?;
    let r = solution.rotation_matrix();
    let t = solution.translation();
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

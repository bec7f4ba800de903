//! Hand post-processing shared by the hand back-ends: OpenPose-contract heatmaps
//! (`22 x H/8 x W/8`: 21 keypoints + background) -> keypoints (per-channel peak above a
//! threshold); keypoints -> 2D box; depth inside the box -> mean valid depth ->
//! back-projection with the intrinsics -> 3D hand position.

use crate::geometry::Intrinsics;

/// Number of hand keypoints (wrist, then 4 per finger from base to tip).
pub const KEYPOINTS: usize = 21;

/// Heatmaps of one image: `channels x height x width`, row-major, at `stride` pixels per cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Heatmaps<'a> {
    pub data: &'a [f32],
    pub channels: usize,
    pub height: usize,
    pub width: usize,
    pub stride: f64,
}

/// One keypoint in image pixels with its score.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Keypoint {
    pub x: f64,
    pub y: f64,
    pub score: f32,
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HandError {
    #[error("heatmaps hold {got} values, {channels} x {height} x {width} = {want} expected")]
    Size {
        got: usize,
        want: usize,
        channels: usize,
        height: usize,
        width: usize,
    },
    #[error("heatmaps have {0} channels, at least 21 expected")]
    Channels(usize),
}

/// The peak of each of the first 21 channels, refined to sub-cell precision by the
/// parabola through the peak and its neighbours; `None` below `threshold`.
pub fn heatmap_keypoints(
    maps: &Heatmaps<'_>,
    threshold: f32,
) -> Result<Vec<Option<Keypoint>>, HandError> {
    let (c, h, w) = (maps.channels, maps.height, maps.width);
    if maps.data.len() != c * h * w {
        return Err(HandError::Size {
            got: maps.data.len(),
            want: c * h * w,
            channels: c,
            height: h,
            width: w,
        });
    }
    if c < KEYPOINTS {
        return Err(HandError::Channels(c));
    }
    let mut out = Vec::with_capacity(KEYPOINTS);
    for k in 0..KEYPOINTS {
        let map = &maps.data[k * h * w..(k + 1) * h * w];
        let (best, score) = map
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, v)| v.is_finite())
            .fold((0, f32::NEG_INFINITY), |(bi, bv), (i, v)| {
                if v > bv { (i, v) } else { (bi, bv) }
            });
        if score < threshold {
            out.push(None);
            continue;
        }
        let (row, col) = (best / w, best % w);
        let at = |r: usize, c: usize| f64::from(map[r * w + c]);
        let refine = |minus: f64, centre: f64, plus: f64| {
            let denominator = minus - 2.0 * centre + plus;
            if denominator.abs() < 1e-12 {
                0.0
            } else {
                (0.5 * (minus - plus) / denominator).clamp(-0.5, 0.5)
            }
        };
        let dx = if col > 0 && col + 1 < w {
            refine(at(row, col - 1), at(row, col), at(row, col + 1))
        } else {
            0.0
        };
        let dy = if row > 0 && row + 1 < h {
            refine(at(row - 1, col), at(row, col), at(row + 1, col))
        } else {
            0.0
        };
        // Cell centres: cell (r, c) covers pixels [c * stride, (c + 1) * stride).
        out.push(Some(Keypoint {
            x: (col as f64 + dx + 0.5) * maps.stride,
            y: (row as f64 + dy + 0.5) * maps.stride,
            score,
        }));
    }
    Ok(out)
}

/// The box `[x_min, y_min, x_max, y_max]` around the found keypoints, grown by `padding`
/// pixels and clipped to the image; `None` with fewer than `min_keypoints`.
pub fn keypoint_box(
    keypoints: &[Option<Keypoint>],
    min_keypoints: usize,
    padding: f64,
    image_size: (usize, usize),
) -> Option<[f64; 4]> {
    let found: Vec<&Keypoint> = keypoints.iter().flatten().collect();
    if found.len() < min_keypoints.max(1) {
        return None;
    }
    let (w, h) = (image_size.0 as f64, image_size.1 as f64);
    let x0 = found.iter().map(|k| k.x).fold(f64::INFINITY, f64::min) - padding;
    let y0 = found.iter().map(|k| k.y).fold(f64::INFINITY, f64::min) - padding;
    let x1 = found.iter().map(|k| k.x).fold(f64::NEG_INFINITY, f64::max) + padding;
    let y1 = found.iter().map(|k| k.y).fold(f64::NEG_INFINITY, f64::max) + padding;
    Some([x0.max(0.0), y0.max(0.0), x1.min(w - 1.0), y1.min(h - 1.0)])
}

/// A depth image in millimetres (16UC1, 0 = no reading).
#[derive(Debug, Clone, Copy)]
pub struct DepthImage<'a> {
    pub data: &'a [u16],
    pub width: usize,
    pub height: usize,
}

/// Depth values of a 16UC1 image (little- or big-endian as it says).
pub fn depth_values(image: &manigraph_msgs::Image) -> Option<Vec<u16>> {
    let (w, h) = (image.width as usize, image.height as usize);
    if image.encoding != "16UC1"
        || (image.step as usize) < 2 * w
        || image.data.len() < image.step as usize * h
    {
        return None;
    }
    let mut out = Vec::with_capacity(w * h);
    for row in image.data.chunks_exact(image.step as usize).take(h) {
        for pair in row[..2 * w].chunks_exact(2) {
            let bytes = [pair[0], pair[1]];
            out.push(if image.is_bigendian != 0 {
                u16::from_be_bytes(bytes)
            } else {
                u16::from_le_bytes(bytes)
            });
        }
    }
    Some(out)
}

/// Mean valid depth inside `image_box` (metres), and the camera-frame point of the box
/// centre at that depth. `None` when no pixel in the box has a reading.
pub fn hand_position(
    depth: &DepthImage<'_>,
    image_box: [f64; 4],
    camera: &Intrinsics,
) -> Option<[f64; 3]> {
    if depth.data.len() != depth.width * depth.height {
        return None;
    }
    let [x0, y0, x1, y1] = image_box;
    let clamp_x = |v: f64| (v.max(0.0) as usize).min(depth.width.saturating_sub(1));
    let clamp_y = |v: f64| (v.max(0.0) as usize).min(depth.height.saturating_sub(1));
    let (c0, c1, r0, r1) = (clamp_x(x0), clamp_x(x1), clamp_y(y0), clamp_y(y1));
    let (mut sum, mut count) = (0u64, 0u64);
    for r in r0..=r1 {
        for &d in &depth.data[r * depth.width + c0..=r * depth.width + c1] {
            if d > 0 {
                sum += u64::from(d);
                count += 1;
            }
        }
    }
    if count == 0 {
        return None;
    }
    let z = sum as f64 / count as f64 / 1000.0;
    Some(camera.back_project((x0 + x1) / 2.0, (y0 + y1) / 2.0, z))
}

/// The median depth read at the keypoints (each the nearest reading in a 3 x 3 window:
/// a keypoint on a finger's edge may see the table beside it) back-projected at the box
/// centre, then moved `surface_to_center_m` further along the viewing ray (depth sees the
/// hand's surface; the hand's centre lies behind it). `None` without readings.
pub fn keypoint_hand_position(
    depth: &DepthImage<'_>,
    keypoints: &[Option<Keypoint>],
    image_box: [f64; 4],
    camera: &Intrinsics,
    surface_to_center_m: f64,
) -> Option<[f64; 3]> {
    if depth.data.len() != depth.width * depth.height || depth.width == 0 {
        return None;
    }
    let mut readings: Vec<u16> = keypoints
        .iter()
        .flatten()
        .filter_map(|k| {
            let (col, row) = (k.x.floor() as i64, k.y.floor() as i64);
            let mut nearest: Option<u16> = None;
            for r in row - 1..=row + 1 {
                for c in col - 1..=col + 1 {
                    if r < 0 || c < 0 || r >= depth.height as i64 || c >= depth.width as i64 {
                        continue;
                    }
                    let d = depth.data[r as usize * depth.width + c as usize];
                    if d > 0 && nearest.is_none_or(|n| d < n) {
                        nearest = Some(d);
                    }
                }
            }
            nearest
        })
        .collect();
    if readings.is_empty() {
        return None;
    }
    readings.sort_unstable();
    let z = f64::from(readings[readings.len() / 2]) / 1000.0;
    let [x0, y0, x1, y1] = image_box;
    let surface = camera.back_project((x0 + x1) / 2.0, (y0 + y1) / 2.0, z);
    let norm = surface.iter().map(|v| v * v).sum::<f64>().sqrt();
    if norm <= 0.0 {
        return Some(surface);
    }
    Some(surface.map(|v| v + v / norm * surface_to_center_m))
}

/// OpenPose-layout heatmaps (22 channels, the last one background left at 0) with a
/// Gaussian (sigma one cell) at each keypoint's known pixel position: test tensors and
/// training targets.
pub fn render_heatmaps(points: &[(f64, f64)], h: usize, w: usize, stride: f64) -> Vec<f32> {
    let mut data = vec![0.0f32; 22 * h * w];
    for (k, &(x, y)) in points.iter().enumerate() {
        for r in 0..h {
            for c in 0..w {
                let (cx, cy) = ((c as f64 + 0.5) * stride, (r as f64 + 0.5) * stride);
                let d2 = ((cx - x).powi(2) + (cy - y).powi(2)) / (stride * stride);
                data[k * h * w + r * w + c] = (-d2 / 2.0).exp() as f32;
            }
        }
    }
    data
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keypoints_box_and_position_from_known_projections() {
        let camera = Intrinsics {
            fx: 600.0,
            fy: 600.0,
            cx: 184.0,
            cy: 184.0,
        };
        // A flat hand 0.6 m away: 21 points on a 3 x 7 grid around pixel (200, 170).
        let points: Vec<(f64, f64)> = (0..KEYPOINTS)
            .map(|i| {
                (
                    170.0 + 10.0 * (i % 7) as f64 + 0.3,
                    150.0 + 17.0 * (i / 7) as f64 + 0.7,
                )
            })
            .collect();
        let (h, w, stride) = (46, 46, 8.0);
        let data = render_heatmaps(&points, h, w, stride);
        let maps = Heatmaps {
            data: &data,
            channels: 22,
            height: h,
            width: w,
            stride,
        };
        let found = heatmap_keypoints(&maps, 0.1).expect("valid maps");
        for (k, (x, y)) in points.iter().enumerate() {
            let p = found[k].expect("found");
            assert!(
                (p.x - x).abs() < 1.5 && (p.y - y).abs() < 1.5,
                "keypoint {k}: {p:?} vs ({x}, {y})"
            );
        }
        let image_box = keypoint_box(&found, 5, 5.0, (368, 368)).expect("box");
        assert!(image_box[0] < 170.0 && image_box[2] > 230.0);
        // Rendered depth: the hand plane at 600 mm inside its box, the table at 900 mm,
        // a few missing readings.
        let (dw, dh) = (368usize, 368usize);
        let mut depth = vec![900u16; dw * dh];
        for r in 140..200 {
            for c in 160..240 {
                depth[r * dw + c] = if (r + c) % 17 == 0 { 0 } else { 600 };
            }
        }
        let image = DepthImage {
            data: &depth,
            width: dw,
            height: dh,
        };
        let tight = [162.0, 142.0, 238.0, 198.0];
        let p = hand_position(&image, tight, &camera).expect("depth");
        let expected = camera.back_project(200.0, 170.0, 0.6);
        for i in 0..3 {
            assert!(
                (p[i] - expected[i]).abs() < 0.01,
                "axis {i}: {} vs {}",
                p[i],
                expected[i]
            );
        }
        assert_eq!(
            hand_position(
                &DepthImage {
                    data: &vec![0; dw * dh],
                    width: dw,
                    height: dh
                },
                tight,
                &camera
            ),
            None
        );
    }

    #[test]
    fn keypoint_depth_ignores_the_background_between_fingers() {
        let camera = Intrinsics {
            fx: 500.0,
            fy: 500.0,
            cx: 50.0,
            cy: 50.0,
        };
        // Table at 900 mm; two thin "fingers" at 600 mm, keypoints on their edges.
        let (w, h) = (100usize, 100usize);
        let mut depth = vec![900u16; w * h];
        for r in 30..70 {
            for c in [40usize, 41, 60, 61] {
                depth[r * w + c] = 600;
            }
        }
        let image = DepthImage {
            data: &depth,
            width: w,
            height: h,
        };
        let keypoints: Vec<Option<Keypoint>> = (0..8)
            .map(|i| {
                Some(Keypoint {
                    x: if i % 2 == 0 { 42.2 } else { 59.5 },
                    y: 32.0 + 5.0 * i as f64,
                    score: 1.0,
                })
            })
            .collect();
        let image_box = [30.0, 30.0, 70.0, 70.0];
        let p =
            keypoint_hand_position(&image, &keypoints, image_box, &camera, 0.0).expect("readings");
        assert!((p[2] - 0.6).abs() < 1e-9, "{p:?}");
        // The box mean mixes in the table.
        let mean = hand_position(&image, image_box, &camera).expect("readings");
        assert!(mean[2] > 0.85);
        // Moved 1 cm along the ray through the box centre (the optical axis here).
        let behind =
            keypoint_hand_position(&image, &keypoints, image_box, &camera, 0.01).expect("readings");
        assert!((behind[2] - 0.61).abs() < 1e-9 && behind[0].abs() < 1e-9);
    }

    #[test]
    fn weak_or_malformed_maps() {
        let data = vec![0.05f32; 22 * 4 * 4];
        let maps = Heatmaps {
            data: &data,
            channels: 22,
            height: 4,
            width: 4,
            stride: 8.0,
        };
        assert!(
            heatmap_keypoints(&maps, 0.1)
                .expect("valid")
                .iter()
                .all(Option::is_none)
        );
        let short = Heatmaps {
            data: &data[..10],
            ..maps.clone()
        };
        assert!(
            heatmap_keypoints(&short, 0.1)
                .expect_err("size")
                .to_string()
                .contains("352")
        );
        assert_eq!(keypoint_box(&[None; 21], 1, 0.0, (10, 10)), None);
    }
}

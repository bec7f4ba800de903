//! The two hand back-ends behind one interface (an rgb8 image in, 21 keypoints out), then
//! the shared tail: keypoints -> box -> mean valid depth -> 3D position (`hand`).
//! - OpenPose contract: input `1 x 3 x 368 x 368` BGR scaled `x / 256 - 0.5`, output
//!   `1 x 22 x 46 x 46` heatmaps. Without a body detector the crop is the whole image,
//!   letterboxed to a square.
//! - MediaPipe: the real palm detector (SSD over 2016 anchors, 192 x 192 NHWC in [0, 1])
//!   and hand-landmark network (a rotated square crop around the palm, 224 x 224 NCHW in
//!   [0, 1], 21 landmarks in crop pixels), with MediaPipe's anchor, decoding and ROI rules.

use std::path::PathBuf;

use manigraph_msgs::{HandDetection, Image, Point};
use serde::{Deserialize, Serialize};

use crate::geometry::Intrinsics;
use crate::hand::{
    DepthImage, Heatmaps, KEYPOINTS, Keypoint, hand_position, heatmap_keypoints, keypoint_box,
    keypoint_hand_position,
};
use crate::onnx::{OnnxError, OnnxNetwork, OnnxRuntime};

#[derive(Debug, thiserror::Error)]
pub enum HandBackendError {
    #[error("image: {0}")]
    Image(String),
    #[error("{network}: {source}")]
    Network { network: String, source: OnnxError },
    #[error("{network}: unexpected outputs {outputs:?}")]
    Outputs {
        network: String,
        outputs: Vec<String>,
    },
}

/// Which back-end, and its settings (YAML `hand:`; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, tag = "backend", rename_all = "snake_case")]
pub enum HandBackendConfig {
    Openpose {
        network: PathBuf,
        /// Network input side (OpenPose: 368).
        #[serde(default = "default_openpose_side")]
        input_size: usize,
        /// Keypoints below this peak score are not found.
        #[serde(default = "default_openpose_threshold")]
        threshold: f32,
    },
    Mediapipe {
        palm_network: PathBuf,
        landmark_network: PathBuf,
        #[serde(default = "default_palm_threshold")]
        palm_threshold: f32,
        #[serde(default = "default_presence_threshold")]
        presence_threshold: f32,
    },
}

fn default_openpose_side() -> usize {
    368
}
fn default_openpose_threshold() -> f32 {
    0.1
}
fn default_palm_threshold() -> f32 {
    0.5
}
fn default_presence_threshold() -> f32 {
    0.5
}

/// The shared tail's settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HandBoxConfig {
    /// A box needs at least this many keypoints.
    pub min_keypoints: usize,
    /// Pixels added around the keypoints.
    pub padding_px: f64,
    /// Where the hand's depth is read.
    pub depth_from: HandDepthSource,
    /// With `depth_from: keypoints`: how far behind the seen surface the reported hand
    /// centre lies, along the viewing ray (metres; about half the hand's thickness).
    pub surface_to_center_m: f64,
}

/// How `hand_box` reads the hand's depth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HandDepthSource {
    /// The mean valid depth inside the box (includes the background seen between fingers).
    BoxMean,
    /// The median depth at the keypoints (the hand's own surface).
    Keypoints,
}

impl Default for HandBoxConfig {
    fn default() -> Self {
        Self {
            min_keypoints: 5,
            padding_px: 8.0,
            depth_from: HandDepthSource::Keypoints,
            surface_to_center_m: 0.0,
        }
    }
}

/// An rgb8 (or bgr8) image as `height x width x 3` RGB bytes.
pub struct RgbView<'a> {
    pub data: &'a [u8],
    pub width: usize,
    pub height: usize,
    step: usize,
    swap: bool,
}

impl<'a> RgbView<'a> {
    pub fn new(image: &'a Image) -> Result<Self, HandBackendError> {
        let swap = match image.encoding.as_str() {
            "rgb8" => false,
            "bgr8" => true,
            other => {
                return Err(HandBackendError::Image(format!(
                    "encoding {other:?}: rgb8 or bgr8 expected"
                )));
            }
        };
        let (w, h, step) = (
            image.width as usize,
            image.height as usize,
            image.step as usize,
        );
        if w == 0 || h == 0 || step < 3 * w || image.data.len() < step * h {
            return Err(HandBackendError::Image(format!(
                "{w}x{h} with step {step} and {} bytes",
                image.data.len()
            )));
        }
        Ok(Self {
            data: &image.data,
            width: w,
            height: h,
            step,
            swap,
        })
    }

    /// Bilinear RGB sample in [0, 1] at pixel coordinates (x, y) (0 outside the image).
    pub fn sample(&self, x: f64, y: f64) -> [f32; 3] {
        let (x, y) = (x - 0.5, y - 0.5);
        if x < -1.0 || y < -1.0 || x > self.width as f64 || y > self.height as f64 {
            return [0.0; 3];
        }
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = ((x - x0) as f32, (y - y0) as f32);
        let mut out = [0.0f32; 3];
        for (dy, wy) in [(0.0, 1.0 - fy), (1.0, fy)] {
            for (dx, wx) in [(0.0, 1.0 - fx), (1.0, fx)] {
                let (xi, yi) = (x0 + dx, y0 + dy);
                if xi < 0.0 || yi < 0.0 || xi >= self.width as f64 || yi >= self.height as f64 {
                    continue;
                }
                let base = yi as usize * self.step + xi as usize * 3;
                for (c, value) in out.iter_mut().enumerate() {
                    let channel = if self.swap { 2 - c } else { c };
                    *value += wx * wy * f32::from(self.data[base + channel]) / 255.0;
                }
            }
        }
        out
    }
}

/// Maps crop pixels back to the image: a square of `size` pixels centred at `center`,
/// rotated by `rotation` (radians), sampled at `side` x `side`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SquareCrop {
    pub center: [f64; 2],
    pub size: f64,
    pub rotation: f64,
    pub side: usize,
}

impl SquareCrop {
    /// Image pixel of crop pixel (u, v).
    pub fn to_image(&self, u: f64, v: f64) -> [f64; 2] {
        let (nx, ny) = (u / self.side as f64 - 0.5, v / self.side as f64 - 0.5);
        let (s, c) = self.rotation.sin_cos();
        [
            self.center[0] + (nx * c - ny * s) * self.size,
            self.center[1] + (nx * s + ny * c) * self.size,
        ]
    }

    /// The crop as RGB in [0, 1], `side x side x 3` (HWC).
    pub fn sample(&self, image: &RgbView<'_>) -> Vec<f32> {
        let mut out = Vec::with_capacity(self.side * self.side * 3);
        for v in 0..self.side {
            for u in 0..self.side {
                let [x, y] = self.to_image(u as f64 + 0.5, v as f64 + 0.5);
                out.extend_from_slice(&image.sample(x, y));
            }
        }
        out
    }
}

/// The whole image letterboxed into a centred square.
pub fn letterbox(width: usize, height: usize, side: usize) -> SquareCrop {
    SquareCrop {
        center: [width as f64 / 2.0, height as f64 / 2.0],
        size: width.max(height) as f64,
        rotation: 0.0,
        side,
    }
}

fn hwc_to_chw(hwc: &[f32], side: usize, map: impl Fn(usize, f32) -> f32) -> Vec<f32> {
    let plane = side * side;
    let mut out = vec![0.0f32; 3 * plane];
    for (i, pixel) in hwc.chunks_exact(3).enumerate() {
        for c in 0..3 {
            out[c * plane + i] = map(c, pixel[c]);
        }
    }
    out
}

/// MediaPipe's SSD anchors for the 192 x 192 palm detector: 4 layers, strides 8, 16, 16, 16,
/// two anchors per cell per layer, fixed size 1, centres at cell centres (normalised).
pub fn palm_anchors() -> Vec<[f32; 2]> {
    let strides = [8usize, 16, 16, 16];
    let mut anchors = Vec::new();
    let mut layer = 0;
    while layer < strides.len() {
        // Layers of the same stride share their cells.
        let mut same = 0;
        while layer + same < strides.len() && strides[layer + same] == strides[layer] {
            same += 1;
        }
        let cells = 192 / strides[layer];
        for row in 0..cells {
            for col in 0..cells {
                for _ in 0..2 * same {
                    anchors.push([
                        (col as f32 + 0.5) / cells as f32,
                        (row as f32 + 0.5) / cells as f32,
                    ]);
                }
            }
        }
        layer += same;
    }
    anchors
}

/// One decoded palm (normalised coordinates of the detector's square input).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Palm {
    pub center: [f32; 2],
    pub size: [f32; 2],
    /// 7 keypoints: 0 wrist, 2 middle-finger base (used for the rotation).
    pub keypoints: [[f32; 2]; 7],
    pub score: f32,
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x.clamp(-100.0, 100.0)).exp())
}

/// Decodes raw SSD outputs (`2016 x 18` regressions, `2016` logits) into palms above
/// `threshold`, best first, overlapping ones (IoU > 0.3) suppressed.
pub fn decode_palms(
    regressions: &[f32],
    logits: &[f32],
    anchors: &[[f32; 2]],
    threshold: f32,
) -> Vec<Palm> {
    let mut palms = Vec::new();
    for (i, anchor) in anchors.iter().enumerate() {
        let (Some(raw), Some(&logit)) = (regressions.get(i * 18..i * 18 + 18), logits.get(i))
        else {
            break;
        };
        let score = sigmoid(logit);
        if score < threshold {
            continue;
        }
        let scale = 192.0;
        let mut keypoints = [[0.0f32; 2]; 7];
        for (k, point) in keypoints.iter_mut().enumerate() {
            *point = [
                raw[4 + 2 * k] / scale + anchor[0],
                raw[5 + 2 * k] / scale + anchor[1],
            ];
        }
        palms.push(Palm {
            center: [raw[0] / scale + anchor[0], raw[1] / scale + anchor[1]],
            size: [raw[2] / scale, raw[3] / scale],
            keypoints,
            score,
        });
    }
    palms.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut kept: Vec<Palm> = Vec::new();
    for palm in palms {
        if kept.iter().all(|k| iou(k, &palm) <= 0.3) {
            kept.push(palm);
        }
    }
    kept
}

fn iou(a: &Palm, b: &Palm) -> f32 {
    let bounds = |p: &Palm| {
        [
            p.center[0] - p.size[0] / 2.0,
            p.center[1] - p.size[1] / 2.0,
            p.center[0] + p.size[0] / 2.0,
            p.center[1] + p.size[1] / 2.0,
        ]
    };
    let (a, b) = (bounds(a), bounds(b));
    let w = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let h = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = w * h;
    let union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// MediaPipe's hand ROI from a palm (in the image's pixels, given the detector's
/// letterbox): rotated so the wrist -> middle-finger direction points up, the palm box's
/// longer side scaled 2.6, shifted half a side towards the fingers.
pub fn hand_roi(palm: &Palm, detector_crop: &SquareCrop, side: usize) -> SquareCrop {
    let to_image = |p: [f32; 2]| {
        detector_crop.to_image(
            f64::from(p[0]) * detector_crop.side as f64,
            f64::from(p[1]) * detector_crop.side as f64,
        )
    };
    let wrist = to_image(palm.keypoints[0]);
    let middle = to_image(palm.keypoints[2]);
    let angle = std::f64::consts::FRAC_PI_2 - (-(middle[1] - wrist[1])).atan2(middle[0] - wrist[0]);
    let rotation =
        (angle + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let center = to_image(palm.center);
    let size_px = f64::from(palm.size[0].max(palm.size[1])) * detector_crop.size;
    // shift_y = -0.5 of the box height, in the rotated frame.
    let (s, c) = rotation.sin_cos();
    let shift = -0.5 * size_px;
    SquareCrop {
        center: [center[0] - shift * s, center[1] + shift * c],
        size: size_px * 2.6,
        rotation,
        side,
    }
}

/// One back-end, ready to run.
pub enum HandBackend {
    Openpose {
        network: OnnxNetwork,
        input_size: usize,
        threshold: f32,
    },
    Mediapipe {
        palm: OnnxNetwork,
        landmarks: OnnxNetwork,
        anchors: Vec<[f32; 2]>,
        palm_threshold: f32,
        presence_threshold: f32,
    },
}

fn network_error(network: &str) -> impl Fn(OnnxError) -> HandBackendError + '_ {
    move |source| HandBackendError::Network {
        network: network.to_owned(),
        source,
    }
}

impl HandBackend {
    pub fn new(
        config: &HandBackendConfig,
        runtime: &OnnxRuntime,
    ) -> Result<Self, HandBackendError> {
        Ok(match config {
            HandBackendConfig::Openpose {
                network,
                input_size,
                threshold,
            } => Self::Openpose {
                network: runtime
                    .network(network)
                    .map_err(network_error("openpose"))?,
                input_size: *input_size,
                threshold: *threshold,
            },
            HandBackendConfig::Mediapipe {
                palm_network,
                landmark_network,
                palm_threshold,
                presence_threshold,
            } => Self::Mediapipe {
                palm: runtime
                    .network(palm_network)
                    .map_err(network_error("palm detector"))?,
                landmarks: runtime
                    .network(landmark_network)
                    .map_err(network_error("hand landmarks"))?,
                anchors: palm_anchors(),
                palm_threshold: *palm_threshold,
                presence_threshold: *presence_threshold,
            },
        })
    }

    /// The 21 keypoints of the most confident hand (image pixels), `None` where not found.
    pub fn keypoints(&mut self, image: &Image) -> Result<Vec<Option<Keypoint>>, HandBackendError> {
        let view = RgbView::new(image)?;
        match self {
            Self::Openpose {
                network,
                input_size,
                threshold,
            } => {
                let crop = letterbox(view.width, view.height, *input_size);
                // OpenPose reads BGR bytes as x / 256 - 0.5.
                let input = hwc_to_chw(&crop.sample(&view), *input_size, |c, v| {
                    let _ = c;
                    v * 255.0 / 256.0 - 0.5
                });
                let input = bgr_planes(input, *input_size);
                let outputs = network
                    .run(&[1, 3, *input_size, *input_size], &input)
                    .map_err(network_error("openpose"))?;
                let maps = outputs
                    .iter()
                    .find(|o| o.shape.len() == 4 && o.shape[1] >= KEYPOINTS)
                    .ok_or_else(|| HandBackendError::Outputs {
                        network: "openpose".into(),
                        outputs: outputs
                            .iter()
                            .map(|o| format!("{} {:?}", o.name, o.shape))
                            .collect(),
                    })?;
                let stride = *input_size as f64 / maps.shape[3] as f64;
                let heatmaps = Heatmaps {
                    data: &maps.values,
                    channels: maps.shape[1],
                    height: maps.shape[2],
                    width: maps.shape[3],
                    stride,
                };
                let found = heatmap_keypoints(&heatmaps, *threshold)
                    .map_err(|e| HandBackendError::Image(e.to_string()))?;
                Ok(found
                    .into_iter()
                    .map(|k| {
                        k.map(|k| {
                            let [x, y] = crop.to_image(k.x, k.y);
                            Keypoint {
                                x,
                                y,
                                score: k.score,
                            }
                        })
                    })
                    .collect())
            }
            Self::Mediapipe {
                palm,
                landmarks,
                anchors,
                palm_threshold,
                presence_threshold,
            } => {
                let detector_crop = letterbox(view.width, view.height, 192);
                let input = detector_crop.sample(&view);
                let outputs = palm
                    .run(&[1, 192, 192, 3], &input)
                    .map_err(network_error("palm detector"))?;
                let regressions = outputs.iter().find(|o| o.shape.last() == Some(&18));
                let logits = outputs
                    .iter()
                    .find(|o| o.shape.last() == Some(&1) && o.values.len() == anchors.len());
                let (Some(regressions), Some(logits)) = (regressions, logits) else {
                    return Err(HandBackendError::Outputs {
                        network: "palm detector".into(),
                        outputs: outputs
                            .iter()
                            .map(|o| format!("{} {:?}", o.name, o.shape))
                            .collect(),
                    });
                };
                let palms = decode_palms(
                    &regressions.values,
                    &logits.values,
                    anchors,
                    *palm_threshold,
                );
                let Some(best) = palms.first() else {
                    return Ok(vec![None; KEYPOINTS]);
                };
                let roi = hand_roi(best, &detector_crop, 224);
                let input = hwc_to_chw(&roi.sample(&view), 224, |_, v| v);
                let outputs = landmarks
                    .run(&[1, 3, 224, 224], &input)
                    .map_err(network_error("hand landmarks"))?;
                let points = outputs.iter().find(|o| o.values.len() == 63);
                let presence = outputs
                    .iter()
                    .find(|o| o.values.len() == 1)
                    .map(|o| sigmoid(o.values[0]));
                let Some(points) = points else {
                    return Err(HandBackendError::Outputs {
                        network: "hand landmarks".into(),
                        outputs: outputs
                            .iter()
                            .map(|o| format!("{} {:?}", o.name, o.shape))
                            .collect(),
                    });
                };
                let score = presence.unwrap_or(best.score);
                if score < *presence_threshold {
                    return Ok(vec![None; KEYPOINTS]);
                }
                Ok(points
                    .values
                    .chunks_exact(3)
                    .take(KEYPOINTS)
                    .map(|p| {
                        let [x, y] = roi.to_image(f64::from(p[0]), f64::from(p[1]));
                        Some(Keypoint { x, y, score })
                    })
                    .collect())
            }
        }
    }
}

/// RGB planes -> BGR planes (OpenPose was trained on OpenCV's BGR).
fn bgr_planes(mut chw: Vec<f32>, side: usize) -> Vec<f32> {
    let plane = side * side;
    let (first, rest) = chw.split_at_mut(plane);
    first.swap_with_slice(&mut rest[plane..2 * plane]);
    chw
}

/// The hand detection message of one frame from its keypoints and depth.
pub fn hand_detection(
    image: &Image,
    keypoints: &[Option<Keypoint>],
    depth: Option<&DepthImage<'_>>,
    camera: Option<&Intrinsics>,
    config: &HandBoxConfig,
) -> HandDetection {
    let image_size = (image.width as usize, image.height as usize);
    let found = keypoint_box(
        keypoints,
        config.min_keypoints,
        config.padding_px,
        image_size,
    );
    let position = match (found, depth, camera) {
        (Some(b), Some(d), Some(c)) => match config.depth_from {
            HandDepthSource::BoxMean => hand_position(d, b, c),
            HandDepthSource::Keypoints => {
                keypoint_hand_position(d, keypoints, b, c, config.surface_to_center_m)
            }
        },
        _ => None,
    };
    let scores: Vec<f32> = keypoints.iter().flatten().map(|k| k.score).collect();
    HandDetection {
        header: image.header.clone(),
        r#box: found.map_or([0.0; 4], |b| b.map(|v| v as f32)),
        keypoints: keypoints
            .iter()
            .map(|k| match k {
                Some(k) => Point {
                    x: k.x,
                    y: k.y,
                    z: f64::from(k.score),
                },
                None => Point {
                    x: f64::NAN,
                    y: f64::NAN,
                    z: 0.0,
                },
            })
            .collect(),
        position: position.map_or_else(Point::default, |[x, y, z]| Point { x, y, z }),
        position_valid: position.is_some(),
        score: if found.is_some() && !scores.is_empty() {
            scores.iter().sum::<f32>() / scores.len() as f32
        } else {
            0.0
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palm_anchors_are_mediapipes_2016() {
        let anchors = palm_anchors();
        assert_eq!(anchors.len(), 2016);
        assert_eq!(anchors[0], [0.5 / 24.0, 0.5 / 24.0]);
        assert_eq!(anchors[1], anchors[0], "two anchors per cell");
        // The stride-16 block starts after 24 x 24 x 2 and has 6 anchors per cell.
        assert_eq!(anchors[1152], [0.5 / 12.0, 0.5 / 12.0]);
        assert_eq!(anchors[1157], anchors[1152]);
        assert_eq!(anchors[1158], [1.5 / 12.0, 0.5 / 12.0]);
    }

    #[test]
    fn palms_decode_against_their_anchor_and_suppress_overlaps() {
        let anchors = palm_anchors();
        let mut regressions = vec![0.0f32; 2016 * 18];
        let mut logits = vec![-10.0f32; 2016];
        // Anchor 300 (cell row 6, col 6 of the stride-8 grid): a 48 px palm shifted 9.6 px right.
        for (i, logit) in [(300usize, 3.0f32), (301, 2.0)] {
            logits[i] = logit;
            regressions[i * 18..i * 18 + 4].copy_from_slice(&[9.6, 0.0, 48.0, 48.0]);
            regressions[i * 18 + 8] = -19.2; // keypoint 2, x
        }
        let palms = decode_palms(&regressions, &logits, &anchors, 0.5);
        assert_eq!(palms.len(), 1, "the twin anchor is suppressed");
        let p = palms[0];
        let anchor = anchors[300];
        assert!((p.center[0] - (anchor[0] + 0.05)).abs() < 1e-6);
        assert!((p.size[0] - 0.25).abs() < 1e-6);
        assert!((p.keypoints[2][0] - (anchor[0] - 0.1)).abs() < 1e-6);
        assert!((p.score - sigmoid(3.0)).abs() < 1e-6);
    }

    #[test]
    fn hand_roi_turns_the_fingers_up_and_maps_back() {
        let detector = letterbox(192, 192, 192);
        // Fingers pointing right in the image (wrist left of the middle finger).
        let palm = Palm {
            center: [0.5, 0.5],
            size: [0.2, 0.1],
            keypoints: [
                [0.4, 0.5],
                [0.0; 2],
                [0.6, 0.5],
                [0.0; 2],
                [0.0; 2],
                [0.0; 2],
                [0.0; 2],
            ],
            score: 0.9,
        };
        let roi = hand_roi(&palm, &detector, 224);
        assert!(
            (roi.rotation - std::f64::consts::FRAC_PI_2).abs() < 1e-9,
            "{}",
            roi.rotation
        );
        assert!((roi.size - 0.2 * 192.0 * 2.6).abs() < 1e-4);
        // Shifted half a palm towards the fingers (right).
        assert!(
            (roi.center[0] - (96.0 + 0.5 * 0.2 * 192.0)).abs() < 1e-4,
            "{:?}",
            roi.center
        );
        // The crop's top edge centre lies towards the fingertips (further right).
        let top = roi.to_image(112.0, 0.0);
        assert!(
            (top[0] - (roi.center[0] + roi.size / 2.0)).abs() < 1e-6,
            "{top:?}"
        );
        let centre = roi.to_image(112.0, 112.0);
        assert!(
            (centre[0] - roi.center[0]).abs() < 1e-9 && (centre[1] - roi.center[1]).abs() < 1e-9
        );
    }
}

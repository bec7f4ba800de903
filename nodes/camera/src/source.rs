//! Frames from a RealSense device or a recorded `.bag` (realsense-rust over librealsense).
//! Depth is aligned to colour with librealsense's align block; each frame is reported once,
//! with its capture timestamp.

use std::path::{Path, PathBuf};
use std::time::Duration;

use realsense_rust::config::Config;
use realsense_rust::context::Context;
use realsense_rust::frame::{ColorFrame, CompositeFrame, DepthFrame, FrameEx, PixelKind};
use realsense_rust::kind::{Rs2Format, Rs2StreamKind};
use realsense_rust::pipeline::{ActivePipeline, InactivePipeline};
use realsense_rust::processing_blocks::align::Align;
use serde::Deserialize;

use crate::messages::CameraModel;

/// Where frames come from (YAML `camera:`; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SourceSettings {
    /// A RealSense `.bag` to play; unset: the first attached device.
    pub bag: Option<PathBuf>,
    /// Play the bag again from the start when it ends.
    pub loop_playback: bool,
    /// Live streams (ignored for a bag, which has its own).
    pub width: u32,
    pub height: u32,
    pub fps: u32,
    /// Align depth to colour (librealsense `align`); off only for pre-aligned recordings.
    pub align_depth: bool,
    /// A bag that delivers nothing for this long has ended (seconds).
    pub end_of_bag_timeout_s: f64,
}

impl Default for SourceSettings {
    fn default() -> Self {
        Self {
            bag: None,
            loop_playback: false,
            width: 640,
            height: 480,
            fps: 30,
            align_depth: true,
            end_of_bag_timeout_s: 2.0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SourceError {
    #[error("RealSense bag {0}: no such file")]
    MissingBag(PathBuf),
    #[error("opening {what}: {message}")]
    Open { what: String, message: String },
    #[error("reading frames from {what}: {message}")]
    Read { what: String, message: String },
}

/// One image with its stream model and capture stamp.
#[derive(Debug, Clone, PartialEq)]
pub struct CapturedImage<T> {
    pub stamp_ns: i64,
    pub frame_number: u64,
    pub model: CameraModel,
    pub pixels: Vec<T>,
}

/// What one wait produced: a new colour frame, a new depth frame, or both.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Capture {
    pub color: Option<CapturedImage<u8>>,
    pub depth: Option<CapturedImage<u16>>,
}

pub struct RealSenseSource {
    what: String,
    pipeline: ActivePipeline,
    align: Option<Align>,
    last_color: Option<u64>,
    last_depth: Option<u64>,
    frames_seen: u64,
    settings: SourceSettings,
}

fn model_of<K>(frame: &realsense_rust::frame::ImageFrame<K>) -> Option<CameraModel> {
    let intrinsics = frame.stream_profile().intrinsics().ok()?;
    // The raw coefficients (`distortion()` panics on models it does not know).
    let c = intrinsics.0.coeffs;
    Some(CameraModel {
        width: frame.width() as u32,
        height: frame.height() as u32,
        fx: f64::from(intrinsics.fx()),
        fy: f64::from(intrinsics.fy()),
        cx: f64::from(intrinsics.ppx()),
        cy: f64::from(intrinsics.ppy()),
        distortion: c.map(f64::from),
    })
}

/// librealsense stamps in milliseconds; messages carry nanoseconds (rounded to 1 us so a
/// stamp written as `ns / 1e6` comes back as the same integer).
fn stamp_ns(milliseconds: f64) -> i64 {
    ((milliseconds * 1000.0).round() as i64) * 1000
}

impl RealSenseSource {
    pub fn open(settings: SourceSettings) -> Result<Self, SourceError> {
        let what = settings.bag.as_ref().map_or_else(
            || "the RealSense device".to_owned(),
            |p| p.display().to_string(),
        );
        let open = |message: String| SourceError::Open {
            what: what.clone(),
            message,
        };
        let context = Context::new().map_err(|e| open(e.to_string()))?;
        let pipeline = InactivePipeline::try_from(&context).map_err(|e| open(e.to_string()))?;
        let mut config = Config::new();
        match &settings.bag {
            Some(bag) => {
                if !Path::new(bag).is_file() {
                    return Err(SourceError::MissingBag(bag.clone()));
                }
                config
                    .enable_device_from_file(bag, settings.loop_playback)
                    .map_err(|e| open(e.to_string()))?;
            }
            None => {
                let (w, h, fps) = (
                    settings.width as usize,
                    settings.height as usize,
                    settings.fps as usize,
                );
                config
                    .enable_stream(Rs2StreamKind::Color, None, w, h, Rs2Format::Rgb8, fps)
                    .map_err(|e| open(e.to_string()))?;
                config
                    .enable_stream(Rs2StreamKind::Depth, None, w, h, Rs2Format::Z16, fps)
                    .map_err(|e| open(e.to_string()))?;
            }
        }
        let pipeline = pipeline
            .start(Some(config))
            .map_err(|e| open(e.to_string()))?;
        let align = if settings.align_depth {
            Some(Align::new(Rs2StreamKind::Color, 4).map_err(|e| open(e.to_string()))?)
        } else {
            None
        };
        Ok(Self {
            what,
            pipeline,
            align,
            last_color: None,
            last_depth: None,
            frames_seen: 0,
            settings,
        })
    }

    /// The next capture; `Ok(None)` when a bag has ended (nothing for the end timeout).
    pub fn next_capture(&mut self) -> Result<Option<Capture>, SourceError> {
        let timeout = Duration::from_secs_f64(self.settings.end_of_bag_timeout_s.max(0.1));
        let frames = match self.pipeline.wait(Some(timeout)) {
            Ok(frames) => frames,
            Err(e) => {
                if self.settings.bag.is_some() && !self.settings.loop_playback {
                    tracing::debug!("no frame within {timeout:?}: {e}");
                    return Ok(None);
                }
                return Err(SourceError::Read {
                    what: self.what.clone(),
                    message: e.to_string(),
                });
            }
        };
        let frames = self.aligned(frames)?;
        let mut capture = Capture::default();
        if let Some(color) = frames.frames_of_type::<ColorFrame>().first()
            && self.last_color != Some(color.frame_number())
        {
            self.last_color = Some(color.frame_number());
            capture.color = color_capture(color);
        }
        if let Some(depth) = frames.frames_of_type::<DepthFrame>().first()
            && self.last_depth != Some(depth.frame_number())
        {
            self.last_depth = Some(depth.frame_number());
            capture.depth = depth_capture(depth);
        }
        self.frames_seen += 1;
        Ok(Some(capture))
    }

    fn aligned(&mut self, frames: CompositeFrame) -> Result<CompositeFrame, SourceError> {
        let Some(align) = self.align.as_mut() else {
            return Ok(frames);
        };
        let read = |message: String| SourceError::Read {
            what: self.what.clone(),
            message,
        };
        align.queue(frames).map_err(|e| read(e.to_string()))?;
        align
            .wait(Duration::from_millis(500))
            .map_err(|e| read(format!("aligning depth to colour: {e}")))
    }
}

fn color_capture(frame: &ColorFrame) -> Option<CapturedImage<u8>> {
    let model = model_of(frame)?;
    let mut pixels = Vec::with_capacity(frame.width() * frame.height() * 3);
    for pixel in frame.iter() {
        match pixel {
            // realsense-rust reports rgb8 through its Bgr8 variant, fields named correctly.
            PixelKind::Bgr8 { r, g, b } | PixelKind::Rgb8 { r, g, b } => {
                pixels.extend_from_slice(&[*r, *g, *b]);
            }
            PixelKind::Bgra8 { r, g, b, .. } | PixelKind::Rgba8 { r, g, b, .. } => {
                pixels.extend_from_slice(&[*r, *g, *b]);
            }
            _ => return None,
        }
    }
    Some(CapturedImage {
        stamp_ns: stamp_ns(frame.timestamp()),
        frame_number: frame.frame_number(),
        model,
        pixels,
    })
}

fn depth_capture(frame: &DepthFrame) -> Option<CapturedImage<u16>> {
    let model = model_of(frame)?;
    // Millimetres whatever the device's depth unit (D4xx: 1 mm; L515: 0.25 mm).
    let to_mm = f64::from(frame.depth_units().ok()?) * 1000.0;
    let mut pixels = Vec::with_capacity(frame.width() * frame.height());
    for pixel in frame.iter() {
        let PixelKind::Z16 { depth } = pixel else {
            return None;
        };
        pixels.push(if (to_mm - 1.0).abs() < 1e-6 {
            *depth
        } else {
            (f64::from(*depth) * to_mm).round().min(f64::from(u16::MAX)) as u16
        });
    }
    Some(CapturedImage {
        stamp_ns: stamp_ns(frame.timestamp()),
        frame_number: frame.frame_number(),
        model,
        pixels,
    })
}

#[cfg(test)]
mod tests {
    #[test]
    fn millisecond_stamps_round_trip_to_the_writers_nanoseconds() {
        // The synthetic writer stores ns / 1e6; 1/30 s steps are not exact in binary.
        for index in 0..1000i64 {
            let ns = 1_000_000_000 + (index as f64 * 1e9 / 30.0).round() as i64;
            let micro_ns = (ns / 1000) * 1000 + if ns % 1000 >= 500 { 1000 } else { 0 };
            assert_eq!(super::stamp_ns(ns as f64 / 1e6), micro_ns, "frame {index}");
        }
    }
}

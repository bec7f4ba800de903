//! RealSense `.bag` output. The bag is written by librealsense itself (its recorder wrapped
//! around a software device) so that every RealSense tool and `realsense-rust` plays it like
//! a camera recording; pyrealsense2 (PyPI) exposes that API, so frames are streamed to a
//! small Python program (`python/write_realsense_bag.py`) over a pipe.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use crate::render::RenderedFrame;
use crate::scene::Camera;

const WRITER_SOURCE: &str = include_str!("../python/write_realsense_bag.py");

#[derive(Debug, thiserror::Error)]
pub enum BagWriterError {
    #[error("starting {python} (with pyrealsense2) to write {bag}: {source}")]
    Start {
        python: PathBuf,
        bag: PathBuf,
        source: std::io::Error,
    },
    #[error(
        "writing {bag}: frame {index} is {width}x{height}, the camera is {camera_width}x{camera_height}"
    )]
    FrameSize {
        bag: PathBuf,
        index: usize,
        width: u32,
        height: u32,
        camera_width: u32,
        camera_height: u32,
    },
    #[error("writing {bag}: the writer stopped taking frames ({source}); its output: {stderr}")]
    Pipe {
        bag: PathBuf,
        source: std::io::Error,
        stderr: String,
    },
    #[error("writing {bag}: the writer failed ({status}): {stderr}")]
    Failed {
        bag: PathBuf,
        status: std::process::ExitStatus,
        stderr: String,
    },
}

/// Writes `frames` (stamp in ns, rendered frame) to a RealSense bag at `bag` with `python`.
pub fn write_realsense_bag<'a>(
    python: &Path,
    bag: &Path,
    camera: &Camera,
    fps: f64,
    frames: impl ExactSizeIterator<Item = (i64, &'a RenderedFrame)>,
) -> Result<(), BagWriterError> {
    let header = serde_json::json!({
        "width": camera.width, "height": camera.height, "fps": fps,
        "fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy,
        "frames": frames.len(),
    });
    let mut child = Command::new(python)
        .arg("-c")
        .arg(WRITER_SOURCE)
        .arg(bag)
        .arg(header.to_string())
        .stdin(Stdio::piped())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|source| BagWriterError::Start {
            python: python.to_owned(),
            bag: bag.to_owned(),
            source,
        })?;
    let fed = (|| -> Result<(), BagWriterError> {
        let Some(stdin) = child.stdin.as_mut() else {
            return Ok(());
        };
        let mut pipe = std::io::BufWriter::new(stdin);
        for (index, (stamp_ns, frame)) in frames.enumerate() {
            if frame.width != camera.width || frame.height != camera.height {
                return Err(BagWriterError::FrameSize {
                    bag: bag.to_owned(),
                    index,
                    width: frame.width,
                    height: frame.height,
                    camera_width: camera.width,
                    camera_height: camera.height,
                });
            }
            let mut depth = Vec::with_capacity(frame.depth_mm.len() * 2);
            for d in &frame.depth_mm {
                depth.extend_from_slice(&d.to_le_bytes());
            }
            pipe.write_all(&stamp_ns.to_le_bytes())
                .and_then(|()| pipe.write_all(&frame.color))
                .and_then(|()| pipe.write_all(&depth))
                .map_err(|source| BagWriterError::Pipe {
                    bag: bag.to_owned(),
                    source,
                    stderr: String::new(),
                })?;
        }
        pipe.flush().map_err(|source| BagWriterError::Pipe {
            bag: bag.to_owned(),
            source,
            stderr: String::new(),
        })
    })();
    drop(child.stdin.take());
    let output = child.wait_with_output();
    let stderr = output
        .as_ref()
        .map(|o| String::from_utf8_lossy(&o.stderr).trim().to_owned())
        .unwrap_or_default();
    match fed {
        Err(BagWriterError::Pipe { bag, source, .. }) => {
            return Err(BagWriterError::Pipe {
                bag,
                source,
                stderr,
            });
        }
        Err(other) => return Err(other),
        Ok(()) => {}
    }
    let output = output.map_err(|source| BagWriterError::Pipe {
        bag: bag.to_owned(),
        source,
        stderr: String::new(),
    })?;
    if !output.status.success() {
        return Err(BagWriterError::Failed {
            bag: bag.to_owned(),
            status: output.status,
            stderr,
        });
    }
    Ok(())
}

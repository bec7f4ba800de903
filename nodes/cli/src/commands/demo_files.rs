//! The files `evaluate-demos` writes and reads back, so that the slow part runs once:
//! every frame's detections (`--save-detections`; `--detections` rebuilds the graphs with
//! any builder config) and the keyframe graphs (`--save-graphs`; `--graphs` scores any
//! model on them).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use manigraph_msgs::{HandDetection, ObjectPoseArray, SceneGraph as SceneGraphMsg};
use manigraph_perception::geometry::Intrinsics;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

/// One demonstration's keyframe scene graphs, as the builder published them.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DemoGraphs {
    pub recording_id: String,
    pub action: String,
    pub seed: u64,
    pub keyframes: Vec<SceneGraphMsg>,
}

/// A `--save-graphs` file: the graphs and what they were built from.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GraphsFile {
    /// Version of this layout, checked on load.
    pub format: u32,
    pub detections_source: String,
    pub builder_config: PathBuf,
    pub detections_config: PathBuf,
    /// First and last seed of the demonstrations.
    pub seeds: [u64; 2],
    pub demonstrations: Vec<DemoGraphs>,
}

/// What the builder node receives for one frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrameDetections {
    pub objects: ObjectPoseArray,
    pub hand: HandDetection,
}

/// Every detected frame of one demonstration (dropped frames are absent, as on the topic).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DemoDetections {
    pub recording_id: String,
    pub action: String,
    pub seed: u64,
    /// The camera the frames were rendered with (the builder's hand test needs it).
    pub camera: Intrinsics,
    pub frames: Vec<FrameDetections>,
}

/// A `--save-detections` file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectionsFile {
    pub format: u32,
    pub detections_source: String,
    pub detections_config: PathBuf,
    pub seeds: [u64; 2],
    pub demonstrations: Vec<DemoDetections>,
}

/// A saved run: a layout version and at least one demonstration.
pub trait SavedRun: DeserializeOwned + Serialize {
    /// The layout this build writes and reads.
    const FORMAT: u32;
    /// The option that writes it (for error messages).
    const WRITTEN_BY: &'static str;
    /// CBOR instead of JSON: the file holds NaN (a keypoint or cuboid corner a network
    /// did not find), which JSON cannot.
    const BINARY: bool;
    fn format(&self) -> u32;
    fn demonstrations(&self) -> usize;

    fn load(path: &Path) -> anyhow::Result<Self> {
        let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
        let not_one = || format!("{}: not a {} file", path.display(), Self::WRITTEN_BY);
        let file: Self = if Self::BINARY {
            ciborium::from_reader(bytes.as_slice()).with_context(not_one)?
        } else {
            serde_json::from_slice(&bytes).with_context(not_one)?
        };
        if file.format() != Self::FORMAT {
            bail!(
                "{}: {} file format {} (this build reads {})",
                path.display(),
                Self::WRITTEN_BY,
                file.format(),
                Self::FORMAT
            );
        }
        if file.demonstrations() == 0 {
            bail!("{}: no demonstrations", path.display());
        }
        Ok(file)
    }

    fn save(&self, path: &Path) -> anyhow::Result<()> {
        let bytes = if Self::BINARY {
            let mut bytes = Vec::new();
            ciborium::into_writer(self, &mut bytes)?;
            bytes
        } else {
            serde_json::to_vec(self)?
        };
        std::fs::write(path, bytes).with_context(|| format!("writing {}", path.display()))
    }
}

impl SavedRun for GraphsFile {
    const FORMAT: u32 = 1;
    const WRITTEN_BY: &'static str = "--save-graphs";
    const BINARY: bool = false;
    fn format(&self) -> u32 {
        self.format
    }
    fn demonstrations(&self) -> usize {
        self.demonstrations.len()
    }
}

impl SavedRun for DetectionsFile {
    const FORMAT: u32 = 2;
    const WRITTEN_BY: &'static str = "--save-detections";
    const BINARY: bool = true;
    fn format(&self) -> u32 {
        self.format
    }
    fn demonstrations(&self) -> usize {
        self.demonstrations.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::{ObjectPose, Point};

    #[test]
    fn a_corner_the_network_did_not_find_survives_the_file() {
        let point = |x: f64, y: f64| Point { x, y, z: 0.0 };
        let file = DetectionsFile {
            format: DetectionsFile::FORMAT,
            detections_source: "test".into(),
            detections_config: PathBuf::from("detections.yaml"),
            seeds: [0, 0],
            demonstrations: vec![DemoDetections {
                recording_id: "r".into(),
                action: "pushing".into(),
                seed: 0,
                camera: Intrinsics {
                    fx: 600.0,
                    fy: 600.0,
                    cx: 320.0,
                    cy: 240.0,
                },
                frames: vec![FrameDetections {
                    objects: ObjectPoseArray {
                        objects: vec![ObjectPose {
                            class_name: "cup".into(),
                            projected_cuboid: vec![point(10.0, 20.0), point(f64::NAN, 1.0)],
                            ..ObjectPose::default()
                        }],
                        ..ObjectPoseArray::default()
                    },
                    hand: HandDetection::default(),
                }],
            }],
        };
        let dir = tempfile::tempdir().expect("tempdir");
        let path = dir.path().join("detections.cbor");
        file.save(&path).expect("save");
        let back = DetectionsFile::load(&path).expect("load");
        let corners = &back.demonstrations[0].frames[0].objects.objects[0].projected_cuboid;
        assert_eq!(corners[0], point(10.0, 20.0));
        assert!(corners[1].x.is_nan() && corners[1].y == 1.0);
        // A graphs file is not a detections file, and says so.
        std::fs::write(&path, "{}").expect("write");
        let error = DetectionsFile::load(&path).expect_err("JSON");
        assert!(
            format!("{error:#}").contains("not a --save-detections file"),
            "{error:#}"
        );
    }
}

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
#[derive(Debug, Clone, Serialize, Deserialize)]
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
    fn format(&self) -> u32;
    fn demonstrations(&self) -> usize;

    fn load(path: &Path) -> anyhow::Result<Self> {
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
        let file: Self = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a {} file", path.display(), Self::WRITTEN_BY))?;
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
        std::fs::write(path, serde_json::to_string(self)?)
            .with_context(|| format!("writing {}", path.display()))
    }
}

impl SavedRun for GraphsFile {
    const FORMAT: u32 = 1;
    const WRITTEN_BY: &'static str = "--save-graphs";
    fn format(&self) -> u32 {
        self.format
    }
    fn demonstrations(&self) -> usize {
        self.demonstrations.len()
    }
}

impl SavedRun for DetectionsFile {
    const FORMAT: u32 = 1;
    const WRITTEN_BY: &'static str = "--save-detections";
    fn format(&self) -> u32 {
        self.format
    }
    fn demonstrations(&self) -> usize {
        self.demonstrations.len()
    }
}

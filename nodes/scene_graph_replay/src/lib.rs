//! Scene-graph replay as a plain struct: [`Replay::new`] loads the graphs of a source (a
//! MANIAC split, Bimacs takes, or node-link JSON files) and their schedule; the node binary
//! publishes [`Replay::message`] at each [`ReplayItem::offset`].

use std::path::PathBuf;
use std::time::Duration;

use manigraph_bridge::{message_from_graph, nanos_to_time};
use manigraph_core::{SceneGraph, Schema};
use manigraph_datasets::bimacs::{BimacsDataset, Hand};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_msgs::SceneGraph as SceneGraphMsg;
use serde::{Deserialize, Serialize};

/// Where the graphs come from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum ReplaySource {
    /// Every demonstration of a MANIAC split, in dataset order (keyframes only).
    Maniac {
        /// Dataset folder; unset: `$MANIGRAPH_SHARED/datasets/maniac`.
        #[serde(default)]
        root: Option<PathBuf>,
        /// `training`, `validation` or `test`.
        #[serde(default = "default_split")]
        split: String,
    },
    /// Bimacs-format takes, every frame (keyframe = relations changed).
    Bimacs {
        /// Dataset folder; unset: `$MANIGRAPH_SHARED/datasets/bimacs_zed`.
        #[serde(default)]
        root: Option<PathBuf>,
        /// Recording ids (`subject_1/task_1_.../take_0`); empty: all.
        #[serde(default)]
        recordings: Vec<String>,
        /// Whose view: `right` (as recorded) or `left` (mirrored).
        #[serde(default = "default_hand")]
        hand: String,
    },
    /// NetworkX node-link JSON files, one single-frame graph each, in the given order.
    NodeLink {
        files: Vec<PathBuf>,
        /// The vocabulary of the files: `maniac` or `bimacs`.
        #[serde(default = "default_schema")]
        schema: String,
    },
}

fn default_split() -> String {
    "test".into()
}
fn default_hand() -> String {
    "right".into()
}
fn default_schema() -> String {
    "maniac".into()
}

impl Default for ReplaySource {
    fn default() -> Self {
        ReplaySource::Maniac {
            root: None,
            split: default_split(),
        }
    }
}

/// Replay settings (YAML `replay:` section; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ReplayConfig {
    pub source: ReplaySource,
    /// Graphs per second; 0 publishes without pacing (stamped with the clock). Reliable
    /// keep-last delivery can drop a burst longer than the topic's depth (100) that a
    /// subscriber has not taken yet: use a rate for a lossless replay.
    pub rate_hz: f64,
    /// Use the recorded frame numbers for timing (at `recorded_fps`) instead of `rate_hz`.
    pub recorded_timing: bool,
    /// Frame rate of the recording, for `recorded_timing`.
    pub recorded_fps: f64,
    /// Start again from the first graph after the last one (stamps keep increasing).
    pub r#loop: bool,
    /// Publish only graphs flagged as keyframes.
    pub keyframes_only: bool,
    /// Wait until this many subscribers matched before the first graph (0: do not wait).
    pub wait_for_subscribers: usize,
    /// Give up waiting for subscribers after this many seconds (then publish anyway).
    pub wait_timeout_s: f64,
    /// Seconds to stay up after the last graph, so reliable delivery can finish.
    pub linger_s: f64,
    /// Stop after this many graphs (0: all).
    pub max_graphs: usize,
}

impl Default for ReplayConfig {
    fn default() -> Self {
        Self {
            source: ReplaySource::default(),
            rate_hz: 30.0,
            recorded_timing: false,
            recorded_fps: 30.0,
            r#loop: false,
            keyframes_only: false,
            wait_for_subscribers: 1,
            wait_timeout_s: 10.0,
            linger_s: 1.0,
            max_graphs: 0,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error(transparent)]
    Dataset(#[from] manigraph_datasets::DatasetError),
    #[error("node-link file {path}: {message}")]
    NodeLink { path: PathBuf, message: String },
    #[error("invalid replay config: {0}")]
    Config(String),
}

/// One graph to publish and when, relative to the start of the replay.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplayItem {
    pub graph: SceneGraph,
    pub keyframe: bool,
    pub offset: Duration,
}

/// The loaded replay.
pub struct Replay {
    pub schema: Schema,
    pub items: Vec<ReplayItem>,
    /// Duration of one pass (the next loop starts one period after the last graph).
    pub pass_duration: Duration,
}

impl Replay {
    pub fn new(config: &ReplayConfig) -> Result<Self, ReplayError> {
        if !(config.rate_hz >= 0.0 && config.rate_hz.is_finite()) {
            return Err(ReplayError::Config(format!(
                "rate_hz must be >= 0, got {}",
                config.rate_hz
            )));
        }
        if config.recorded_timing && !(config.recorded_fps > 0.0 && config.recorded_fps.is_finite())
        {
            return Err(ReplayError::Config(format!(
                "recorded_fps must be > 0, got {}",
                config.recorded_fps
            )));
        }
        let (schema, graphs) = load_source(&config.source)?;
        let mut graphs: Vec<(SceneGraph, bool)> = graphs
            .into_iter()
            .filter(|(_, keyframe)| *keyframe || !config.keyframes_only)
            .collect();
        if config.max_graphs > 0 {
            graphs.truncate(config.max_graphs);
        }
        let period = if config.rate_hz > 0.0 {
            Duration::from_secs_f64(1.0 / config.rate_hz)
        } else {
            Duration::ZERO
        };
        let mut items = Vec::with_capacity(graphs.len());
        let mut elapsed = Duration::ZERO;
        let mut previous: Option<(String, i64)> = None;
        for (graph, keyframe) in graphs {
            let frame = graph.frames.first().copied().unwrap_or(0);
            if let Some((sequence, last_frame)) = &previous {
                elapsed += if config.recorded_timing && *sequence == graph.sequence {
                    let frames = (frame - last_frame).max(1) as f64;
                    Duration::from_secs_f64(frames / config.recorded_fps)
                } else if config.recorded_timing {
                    Duration::from_secs_f64(1.0 / config.recorded_fps)
                } else {
                    period
                };
            }
            previous = Some((graph.sequence.clone(), frame));
            items.push(ReplayItem {
                graph,
                keyframe,
                offset: elapsed,
            });
        }
        let step = if config.recorded_timing {
            Duration::from_secs_f64(1.0 / config.recorded_fps)
        } else {
            period
        };
        Ok(Self {
            schema,
            pass_duration: elapsed + step,
            items,
        })
    }

    /// The scheduled stamp of item `index` in pass `pass` of a replay started at `start_ns`.
    pub fn stamp_ns(&self, index: usize, pass: u32, start_ns: i64) -> i64 {
        let offset = self.items[index].offset + self.pass_duration * pass;
        start_ns.saturating_add(i64::try_from(offset.as_nanos()).unwrap_or(i64::MAX))
    }

    /// The message of item `index` in pass `pass`, stamped `stamp_ns`.
    pub fn message(&self, index: usize, pass: u32, stamp_ns: i64) -> SceneGraphMsg {
        let item = &self.items[index];
        let mut msg = message_from_graph(
            &item.graph,
            &self.schema,
            nanos_to_time(stamp_ns),
            item.keyframe,
        );
        if pass > 0 {
            // Each pass is a new recording for the window history downstream.
            msg.recording_id = format!("{}#pass{pass}", msg.recording_id);
        }
        msg
    }
}

fn load_source(source: &ReplaySource) -> Result<(Schema, Vec<(SceneGraph, bool)>), ReplayError> {
    match source {
        ReplaySource::Maniac { root, split } => {
            let split: Split = split.parse().map_err(ReplayError::Config)?;
            let root = root
                .clone()
                .unwrap_or_else(manigraph_core::settings::maniac_dir);
            let dataset = ManiacDataset::load(&root)?;
            let graphs = dataset
                .demonstrations(split)
                .flat_map(|d| d.keyframes.iter().map(|g| (g.clone(), true)))
                .collect();
            Ok((dataset.schema, graphs))
        }
        ReplaySource::Bimacs {
            root,
            recordings,
            hand,
        } => {
            let hand = match hand.as_str() {
                "right" => Hand::Right,
                "left" => Hand::Left,
                other => {
                    return Err(ReplayError::Config(format!(
                        "unknown hand {other:?} (right, left)"
                    )));
                }
            };
            let root = root
                .clone()
                .unwrap_or_else(manigraph_core::settings::bimacs_zed_dir);
            let dataset = BimacsDataset::load(&root)?;
            for wanted in recordings {
                if !dataset.recordings.iter().any(|r| &r.id() == wanted) {
                    return Err(ReplayError::Config(format!(
                        "no recording {wanted:?} under {}",
                        root.display()
                    )));
                }
            }
            let mut graphs = Vec::new();
            for recording in dataset
                .recordings
                .iter()
                .filter(|r| recordings.is_empty() || recordings.contains(&r.id()))
            {
                let sequence = recording.sequence(hand, &dataset.schema);
                let mut last: Option<&SceneGraph> = None;
                for graph in &sequence.graphs {
                    let keyframe = last.is_none_or(|l| l.relations != graph.relations);
                    graphs.push((graph.clone(), keyframe));
                    last = Some(graph);
                }
            }
            Ok((dataset.schema, graphs))
        }
        ReplaySource::NodeLink { files, schema } => {
            let schema = match schema.as_str() {
                "maniac" => Schema::maniac(),
                "bimacs" => Schema::bimacs(),
                other => {
                    return Err(ReplayError::Config(format!(
                        "unknown schema {other:?} (maniac, bimacs)"
                    )));
                }
            }
            .map_err(|e| ReplayError::Config(format!("built-in schema: {e}")))?;
            let mut graphs = Vec::new();
            for path in files {
                let text = std::fs::read_to_string(path).map_err(|e| ReplayError::NodeLink {
                    path: path.clone(),
                    message: e.to_string(),
                })?;
                let labelled = manigraph_core::nodelink::from_node_link_str(&text, &schema)
                    .map_err(|e| ReplayError::NodeLink {
                        path: path.clone(),
                        message: e.to_string(),
                    })?;
                if labelled.graph.frames.len() != 1 {
                    return Err(ReplayError::NodeLink {
                        path: path.clone(),
                        message: format!(
                            "holds a window of {} graphs; replay takes single graphs",
                            labelled.graph.frames.len()
                        ),
                    });
                }
                graphs.push((labelled.graph, true));
            }
            Ok((schema, graphs))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maniac_test_split_at_a_fixed_rate() {
        let config = ReplayConfig {
            rate_hz: 100.0,
            ..ReplayConfig::default()
        };
        let replay = Replay::new(&config).expect("MANIAC test split");
        assert_eq!(replay.items.len(), 355);
        assert!(replay.items.iter().all(|i| i.keyframe));
        assert_eq!(replay.items[3].offset, Duration::from_millis(30));
        let first = replay.message(0, 0, replay.stamp_ns(0, 0, 1_000_000_000));
        assert_eq!(first.header.stamp.sec, 1);
        assert_eq!(first.recording_id, replay.items[0].graph.sequence);
        let again = replay.message(0, 1, replay.stamp_ns(0, 1, 1_000_000_000));
        assert!(again.recording_id.ends_with("#pass1"));
        assert!(manigraph_bridge::time_to_nanos(&again.header.stamp) > 1_000_000_000);
    }

    #[test]
    fn bimacs_recorded_timing_follows_frame_numbers() {
        let config = ReplayConfig {
            source: ReplaySource::Bimacs {
                root: None,
                recordings: vec![],
                hand: "left".into(),
            },
            recorded_timing: true,
            max_graphs: 50,
            ..ReplayConfig::default()
        };
        let replay = Replay::new(&config).expect("Bimacs ZED");
        assert_eq!(replay.items.len(), 50);
        assert!(replay.items[0].keyframe);
        for pair in replay.items.windows(2) {
            let (a, b) = (&pair[0], &pair[1]);
            if a.graph.sequence == b.graph.sequence {
                let frames = (b.graph.frames[0] - a.graph.frames[0]).max(1) as f64;
                let expected = Duration::from_secs_f64(frames / 30.0);
                assert!((b.offset - a.offset).abs_diff(expected) < Duration::from_micros(1));
            }
        }
    }

    #[test]
    fn bad_sources_are_named() {
        let missing = ReplayConfig {
            source: ReplaySource::NodeLink {
                files: vec!["/nonexistent/graph.json".into()],
                schema: "maniac".into(),
            },
            ..ReplayConfig::default()
        };
        let error = Replay::new(&missing)
            .err()
            .expect("missing file")
            .to_string();
        assert!(error.contains("/nonexistent/graph.json"), "{error}");
        let bad_split = ReplayConfig {
            source: ReplaySource::Maniac {
                root: None,
                split: "holdout".into(),
            },
            ..ReplayConfig::default()
        };
        let error = Replay::new(&bad_split).err().expect("split").to_string();
        assert!(error.contains("holdout"), "{error}");
        let corrupt = tempfile::NamedTempFile::new().expect("temp");
        std::fs::write(corrupt.path(), "{\"nodes\": [").expect("write");
        let config = ReplayConfig {
            source: ReplaySource::NodeLink {
                files: vec![corrupt.path().to_owned()],
                schema: "maniac".into(),
            },
            ..ReplayConfig::default()
        };
        let error = Replay::new(&config).err().expect("corrupt").to_string();
        assert!(
            error.contains(&corrupt.path().display().to_string()),
            "{error}"
        );
    }
}

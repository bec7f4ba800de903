//! The GNN predictor as a plain struct (copper-rs style): `Predictor::new(config, model)`
//! and `process(scene graph message) -> Option<ActionPrediction>`, testable without any
//! middleware. It keeps the last W keyframes of one stream, joins them into a window with
//! temporal edges and runs the model on it.

use std::collections::VecDeque;

use manigraph_bridge::{MessageError, graph_from_message, nanos_to_time, time_to_nanos};
use manigraph_core::SceneGraph;
use manigraph_core::window::concat_window;
use manigraph_model::cpu::CpuActionModel;
use manigraph_model::manifest::TrainedModel;
use manigraph_msgs::{ActionPrediction, Header, SceneGraph as SceneGraphMsg};
use serde::{Deserialize, Serialize};

/// Predictor settings (YAML; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PredictorConfig {
    /// Graphs per window; must equal the model's window (0 = take the model's).
    pub window: usize,
    /// Use only graphs flagged as keyframes (the thesis's windows are keyframe windows).
    pub keyframes_only: bool,
    /// Inference engine: `plain_rust` (the trained weights in plain Rust, ~8x faster at
    /// batch 1) or `tch` (libtorch); both give the same probabilities (tests).
    pub engine: Engine,
}

/// Which implementation runs the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Engine {
    #[default]
    PlainRust,
    Tch,
}

impl Default for PredictorConfig {
    fn default() -> Self {
        Self {
            window: 0,
            keyframes_only: true,
            engine: Engine::PlainRust,
        }
    }
}

/// Why a message produced no prediction (the caller logs it and goes on).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PredictorError {
    #[error(transparent)]
    BadMessage(#[from] MessageError),
    #[error(
        "scene graph stamped {stamp_ns} ns is not newer than the last one ({last_ns} ns): dropped"
    )]
    OutOfOrder { stamp_ns: i64, last_ns: i64 },
    #[error("the model produced no action probabilities (it has no action head)")]
    NoActionHead,
    #[error("config window {config} differs from the model's window {model}")]
    WindowMismatch { config: usize, model: usize },
}

/// The running predictor of one stream of scene graphs.
pub struct Predictor {
    model: TrainedModel,
    /// Set for the plain-Rust engine.
    cpu: Option<CpuActionModel>,
    window: usize,
    keyframes_only: bool,
    history: VecDeque<SceneGraph>,
    last_stamp_ns: Option<i64>,
}

impl Predictor {
    pub fn new(config: &PredictorConfig, model: TrainedModel) -> Result<Self, PredictorError> {
        let model_window = model.manifest.window;
        if config.window != 0 && config.window != model_window {
            return Err(PredictorError::WindowMismatch {
                config: config.window,
                model: model_window,
            });
        }
        let cpu = match config.engine {
            Engine::PlainRust => Some(
                CpuActionModel::new(&model.net, &model.manifest.schema)
                    .ok_or(PredictorError::NoActionHead)?,
            ),
            Engine::Tch => None,
        };
        Ok(Self {
            model,
            cpu,
            window: model_window.max(1),
            keyframes_only: config.keyframes_only,
            history: VecDeque::new(),
            last_stamp_ns: None,
        })
    }

    pub fn model_id(&self) -> &str {
        &self.model.manifest.model_id
    }

    pub fn window(&self) -> usize {
        self.window
    }

    /// Forgets the history (a new recording starts).
    pub fn reset(&mut self) {
        self.history.clear();
        self.last_stamp_ns = None;
    }

    /// Takes one scene graph; returns a prediction once W keyframes are in the window. A
    /// graph of another recording than the last one starts a new window.
    pub fn process(
        &mut self,
        msg: &SceneGraphMsg,
    ) -> Result<Option<ActionPrediction>, PredictorError> {
        if self.keyframes_only && !msg.keyframe {
            return Ok(None);
        }
        let schema = &self.model.manifest.schema;
        let graph = graph_from_message(msg, schema)?;
        if self
            .history
            .back()
            .is_some_and(|last| last.sequence != graph.sequence)
        {
            // Field by field: `schema` still borrows the model.
            self.history.clear();
            self.last_stamp_ns = None;
        }
        let stamp_ns = time_to_nanos(&msg.header.stamp);
        if let Some(last_ns) = self.last_stamp_ns
            && stamp_ns <= last_ns
        {
            return Err(PredictorError::OutOfOrder { stamp_ns, last_ns });
        }
        self.last_stamp_ns = Some(stamp_ns);
        self.history.push_back(graph);
        while self.history.len() > self.window {
            self.history.pop_front();
        }
        if self.history.len() < self.window {
            return Ok(None);
        }
        let graphs: Vec<&SceneGraph> = self.history.iter().collect();
        let window = concat_window(&graphs, schema.temporal_relation);
        let probabilities = self.probabilities(&window)?;
        let best = manigraph_model::metrics::top_k(&probabilities, 1)
            .first()
            .copied()
            .unwrap_or(0);
        let labels = self.model.manifest.labels.clone();
        Ok(Some(ActionPrediction {
            header: Header {
                stamp: msg.header.stamp.clone(),
                frame_id: msg.header.frame_id.clone(),
            },
            action: labels.get(best).cloned().unwrap_or_default(),
            confidence: probabilities.get(best).copied().unwrap_or(0.0),
            labels,
            probabilities,
            window_size: self.window as u32,
            window_stamps: window.frames.iter().map(|&ns| nanos_to_time(ns)).collect(),
            model_id: self.model.manifest.model_id.clone(),
        }))
    }

    /// Class probabilities of one window.
    pub fn probabilities(&self, window: &SceneGraph) -> Result<Vec<f32>, PredictorError> {
        if let Some(cpu) = &self.cpu {
            return Ok(cpu.predict_proba(window, &self.model.manifest.schema));
        }
        let net = &self.model.net;
        let batch = net.batch(&[(window, None)], &self.model.manifest.schema);
        let probs = net
            .predict_proba(&batch)
            .ok_or(PredictorError::NoActionHead)?;
        Ok(Vec::<f32>::try_from(probs.flatten(0, -1)).unwrap_or_default())
    }
}

//! The GNN predictor as a plain struct (copper-rs style): `Predictor::new(config, model)`
//! and `process(scene graph message) -> Option<ActionPrediction>`, testable without any
//! middleware. It keeps the last W keyframes of one stream, joins them into a window with
//! temporal edges and runs the model on it.

use std::collections::VecDeque;

use manigraph_bridge::{MessageError, graph_from_message, nanos_to_time, time_to_nanos};
use manigraph_core::SceneGraph;
use manigraph_core::window::{SeenForTracker, concat_window};
use manigraph_model::cpu::CpuActionModel;
use manigraph_model::manifest::TrainedModel;
use manigraph_model::smoothing::ActionSmoother;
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
    /// Fill the plain-Rust engine's caches before the first graph, so that the first
    /// predictions of a run take no longer than the rest (outputs unchanged).
    pub warm_up: bool,
    /// Publish causally smoothed probabilities: an exponential moving average of the log
    /// probabilities of the recording's windows so far, with this weight on the past (0: each
    /// window alone). It steadies the prediction within an action and lags at a change (two
    /// windows at 0.75 for confident windows); `manigraph evaluate --smoothing-decay` scores it.
    pub smoothing_decay: f32,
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
            warm_up: true,
            smoothing_decay: 0.0,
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
    #[error("no model given")]
    NoModel,
    #[error("ensemble member {0} differs from the first in window, labels or schema")]
    EnsembleMismatch(String),
    #[error("config smoothing_decay: {0}")]
    Smoothing(String),
}

/// One network of the predictor, with its plain-Rust engine where that runs it.
struct Member {
    model: TrainedModel,
    /// Set for the plain-Rust engine.
    cpu: Option<CpuActionModel>,
}

/// The running predictor of one stream of scene graphs.
pub struct Predictor {
    /// One model, or an ensemble whose mean probabilities are the prediction.
    members: Vec<Member>,
    model_id: String,
    window: usize,
    keyframes_only: bool,
    history: VecDeque<SceneGraph>,
    /// How long each instance of the recording has been in view (`seen_for`), as dataset
    /// windows count it.
    seen_for: SeenForTracker,
    last_stamp_ns: Option<i64>,
    smoother: ActionSmoother,
}

impl Predictor {
    pub fn new(config: &PredictorConfig, model: TrainedModel) -> Result<Self, PredictorError> {
        let id = model.manifest.model_id.clone();
        Self::ensemble(config, id, vec![model])
    }

    /// A predictor publishing the mean probabilities of `models` (same window, labels and
    /// schema, e.g. from [`manigraph_model::manifest::load_models`]) as `model_id`.
    pub fn ensemble(
        config: &PredictorConfig,
        model_id: String,
        models: Vec<TrainedModel>,
    ) -> Result<Self, PredictorError> {
        let Some(first) = models.first() else {
            return Err(PredictorError::NoModel);
        };
        let model_window = first.manifest.window;
        if config.window != 0 && config.window != model_window {
            return Err(PredictorError::WindowMismatch {
                config: config.window,
                model: model_window,
            });
        }
        let (labels, schema) = (first.manifest.labels.clone(), first.manifest.schema.clone());
        let mut members = Vec::with_capacity(models.len());
        for model in models {
            let m = &model.manifest;
            if m.window != model_window || m.labels != labels || m.schema != schema {
                return Err(PredictorError::EnsembleMismatch(m.model_id.clone()));
            }
            let cpu = match config.engine {
                Engine::PlainRust => Some(
                    CpuActionModel::new(&model.net, &model.manifest.schema)
                        .ok_or(PredictorError::NoActionHead)?,
                ),
                Engine::Tch => None,
            };
            members.push(Member { model, cpu });
        }
        let smoother = ActionSmoother::new(config.smoothing_decay)
            .map_err(|e| PredictorError::Smoothing(e.to_string()))?;
        let predictor = Self {
            members,
            model_id,
            window: model_window.max(1),
            keyframes_only: config.keyframes_only,
            history: VecDeque::new(),
            seen_for: SeenForTracker::new(),
            last_stamp_ns: None,
            smoother,
        };
        if config.warm_up {
            predictor.warm_up();
        }
        Ok(predictor)
    }

    /// Fills every plain-Rust member's caches (see [`CpuActionModel::warm_up`]).
    pub fn warm_up(&self) {
        for member in &self.members {
            if let Some(cpu) = &member.cpu {
                cpu.warm_up(&member.model.manifest.schema, self.window);
            }
        }
    }

    pub fn model_id(&self) -> &str {
        &self.model_id
    }

    /// Action labels in output order.
    pub fn labels(&self) -> &[String] {
        &self.members[0].model.manifest.labels
    }

    pub fn window(&self) -> usize {
        self.window
    }

    /// Forgets the history (a new recording starts).
    pub fn reset(&mut self) {
        self.history.clear();
        self.seen_for = SeenForTracker::new();
        self.last_stamp_ns = None;
        self.smoother.reset();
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
        let mut graph = graph_from_message(msg, &self.members[0].model.manifest.schema)?;
        if self
            .history
            .back()
            .is_some_and(|last| last.sequence != graph.sequence)
        {
            self.reset();
        }
        let stamp_ns = time_to_nanos(&msg.header.stamp);
        if let Some(last_ns) = self.last_stamp_ns
            && stamp_ns <= last_ns
        {
            return Err(PredictorError::OutOfOrder { stamp_ns, last_ns });
        }
        self.last_stamp_ns = Some(stamp_ns);
        self.seen_for.annotate(&mut graph);
        self.history.push_back(graph);
        while self.history.len() > self.window {
            self.history.pop_front();
        }
        if self.history.len() < self.window {
            return Ok(None);
        }
        let graphs: Vec<&SceneGraph> = self.history.iter().collect();
        let temporal = self.members[0].model.manifest.schema.temporal_relation;
        let window = concat_window(&graphs, temporal);
        let probabilities = Self::mean_probabilities(&self.members, &window)?;
        let probabilities = match self.smoother.decay() {
            0.0 => probabilities,
            _ => self.smoother.update(&probabilities),
        };
        let best = manigraph_model::metrics::top_k(&probabilities, 1)
            .first()
            .copied()
            .unwrap_or(0);
        let labels = self.members[0].model.manifest.labels.clone();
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
            model_id: self.model_id.clone(),
        }))
    }

    /// Class probabilities of one window (the members' mean).
    pub fn probabilities(&self, window: &SceneGraph) -> Result<Vec<f32>, PredictorError> {
        Self::mean_probabilities(&self.members, window)
    }

    fn mean_probabilities(
        members: &[Member],
        window: &SceneGraph,
    ) -> Result<Vec<f32>, PredictorError> {
        let mut mean: Vec<f32> = Vec::new();
        for member in members {
            let probabilities = Self::member_probabilities(member, window)?;
            if mean.is_empty() {
                mean = vec![0.0; probabilities.len()];
            }
            for (m, p) in mean.iter_mut().zip(&probabilities) {
                *m += p / members.len() as f32;
            }
        }
        Ok(mean)
    }

    fn member_probabilities(
        member: &Member,
        window: &SceneGraph,
    ) -> Result<Vec<f32>, PredictorError> {
        let schema = &member.model.manifest.schema;
        if let Some(cpu) = &member.cpu {
            return Ok(cpu.predict_proba(window, schema));
        }
        let net = &member.model.net;
        let batch = net.batch(&[(window, None)], schema);
        let probs = net
            .predict_proba(&batch)
            .ok_or(PredictorError::NoActionHead)?;
        Ok(Vec::<f32>::try_from(probs.flatten(0, -1)).unwrap_or_default())
    }
}

//! A trained model on disk: `manifest.json` + `weights.safetensors` (sha256 checked on load).

use std::path::{Path, PathBuf};

use manigraph_core::Schema;
use manigraph_core::features::FEATURE_SCHEMA_VERSION;
use manigraph_core::window::WindowMode;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};
use tch::nn::VarStore;

use crate::config::{ModelConfig, Objective, TrainConfig};
use crate::error::{ModelError, Result};
use crate::network::{NetworkShape, SceneGraphNet};

pub const MANIFEST_FORMAT: &str = "manigraph-model/1";
pub const MANIFEST_FILE: &str = "manifest.json";
pub const WEIGHTS_FILE: &str = "weights.safetensors";
pub const ENSEMBLE_FORMAT: &str = "manigraph-ensemble/1";
pub const ENSEMBLE_FILE: &str = "ensemble.json";

/// A folder of models whose mean probabilities are the prediction (`ensemble.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnsembleManifest {
    pub format: String,
    /// Published with every prediction instead of the members' ids.
    pub model_id: String,
    /// How the members were chosen, in words.
    pub chosen_by: String,
    /// Member model folders, relative to the ensemble's folder.
    pub members: Vec<PathBuf>,
}

/// The models of `dir`: its members when it holds an `ensemble.json`, else the one model
/// it holds. Members must share window, labels and schema (their outputs are averaged).
pub fn load_models(dir: &Path) -> Result<(String, Vec<TrainedModel>)> {
    let path = dir.join(ENSEMBLE_FILE);
    if !path.exists() {
        let model = TrainedModel::load(dir)?;
        return Ok((model.manifest.model_id.clone(), vec![model]));
    }
    let bad = |message: String| ModelError::Manifest {
        path: path.clone(),
        message,
    };
    let ensemble: EnsembleManifest = read_json(&path)?;
    if ensemble.format != ENSEMBLE_FORMAT {
        return Err(bad(format!(
            "format {:?}, expected {ENSEMBLE_FORMAT:?}",
            ensemble.format
        )));
    }
    if ensemble.members.is_empty() {
        return Err(bad("no members".into()));
    }
    let models = ensemble
        .members
        .iter()
        .map(|member| TrainedModel::load(&dir.join(member)))
        .collect::<Result<Vec<_>>>()?;
    let first = &models[0].manifest;
    for (member, model) in ensemble.members.iter().zip(&models) {
        let m = &model.manifest;
        if m.window != first.window || m.labels != first.labels || m.schema != first.schema {
            return Err(bad(format!(
                "member {} differs from the first in window, labels or schema",
                member.display()
            )));
        }
    }
    Ok((ensemble.model_id, models))
}

/// Everything needed to rebuild, check and describe a trained model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub format: String,
    /// Short identifier published with every prediction.
    pub model_id: String,
    pub schema: Schema,
    /// Action labels in output order.
    pub labels: Vec<String>,
    pub window: usize,
    pub window_mode: WindowMode,
    pub feature_schema_version: u32,
    pub objective: Objective,
    pub shape: NetworkShape,
    pub model: ModelConfig,
    pub training: TrainConfig,
    pub parameters: i64,
    pub best_epoch: usize,
    /// Validation metrics of the chosen checkpoint (never test metrics).
    pub validation: serde_json::Value,
    pub weights_file: String,
    pub weights_sha256: String,
    /// The model training started from (`TrainConfig::init_from`), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initialised_from: Option<InitialModel>,
}

/// Which trained model a run's weights started from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialModel {
    pub model_id: String,
    pub path: PathBuf,
    pub weights_sha256: String,
}

/// Copies every variable of `source` into the same-named variable of `target` (weights and
/// batch-norm statistics). Both must hold the same names with the same shapes, checked
/// before anything is copied, so a refused copy leaves `target` as it was; a plain tensor
/// copy would broadcast a smaller tensor silently.
pub fn copy_variables(target: &VarStore, source: &VarStore) -> Result<()> {
    let (into, from) = (target.variables(), source.variables());
    if let Some(name) = into.keys().find(|name| !from.contains_key(*name)) {
        return Err(ModelError::Invalid(format!(
            "variable {name} is in the network being trained but not in the source"
        )));
    }
    if let Some(name) = from.keys().find(|name| !into.contains_key(*name)) {
        return Err(ModelError::Invalid(format!(
            "variable {name} is in the source but not in the network being trained"
        )));
    }
    for (name, to) in &into {
        let value = &from[name];
        if to.size() != value.size() {
            return Err(ModelError::Invalid(format!(
                "variable {name}: shape {:?} in the network being trained, {:?} in the source",
                to.size(),
                value.size()
            )));
        }
    }
    for (name, to) in &into {
        let mut to = to.shallow_clone();
        tch::no_grad(|| to.copy_(&from[name]));
    }
    Ok(())
}

/// A JSON file as `T`; a wrong field is an error naming the file and its JSON path.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| ModelError::Manifest {
        path: path.to_path_buf(),
        message: format!("at JSON path {}: {}", e.path(), e.inner()),
    })
}

/// A network with its weights and manifest.
pub struct TrainedModel {
    pub vs: VarStore,
    pub net: SceneGraphNet,
    pub manifest: Manifest,
}

pub fn sha256_file(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| ModelError::io(path, e))?;
    Ok(Sha256::digest(&bytes)
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect())
}

/// Number of trainable scalars.
pub fn parameter_count(vs: &VarStore) -> i64 {
    vs.trainable_variables()
        .iter()
        .map(|t| t.numel() as i64)
        .sum()
}

impl TrainedModel {
    /// Writes the weights and the manifest (with the weights' sha256) into `dir`.
    pub fn save(&mut self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).map_err(|e| ModelError::io(dir, e))?;
        let weights = dir.join(WEIGHTS_FILE);
        self.vs.save(&weights)?;
        self.manifest.weights_file = WEIGHTS_FILE.into();
        self.manifest.weights_sha256 = sha256_file(&weights)?;
        let path = dir.join(MANIFEST_FILE);
        let text = serde_json::to_string_pretty(&self.manifest)
            .map_err(|e| ModelError::Invalid(e.to_string()))?;
        std::fs::write(&path, text).map_err(|e| ModelError::io(&path, e))
    }

    /// Loads a model directory, checking format, feature-schema version and checksum.
    pub fn load(dir: &Path) -> Result<Self> {
        let path: PathBuf = dir.join(MANIFEST_FILE);
        let bad = |message: String| ModelError::Manifest {
            path: path.clone(),
            message,
        };
        let manifest: Manifest = read_json(&path)?;
        if manifest.format != MANIFEST_FORMAT {
            return Err(bad(format!(
                "format {:?}, expected {MANIFEST_FORMAT:?}",
                manifest.format
            )));
        }
        if manifest.feature_schema_version != FEATURE_SCHEMA_VERSION {
            return Err(bad(format!(
                "feature schema version {} but this build featurises version {FEATURE_SCHEMA_VERSION}",
                manifest.feature_schema_version
            )));
        }
        if manifest.labels != manifest.schema.actions.names() {
            return Err(bad("labels disagree with the schema's actions".into()));
        }
        let weights = dir.join(&manifest.weights_file);
        let digest = sha256_file(&weights)?;
        if digest != manifest.weights_sha256 {
            return Err(bad(format!(
                "{} has sha256 {digest}, the manifest says {}",
                weights.display(),
                manifest.weights_sha256
            )));
        }
        let mut vs = VarStore::new(tch::Device::Cpu);
        let with_head = manifest.objective != Objective::Reconstruction;
        let net = SceneGraphNet::new(&vs.root(), &manifest.model, manifest.shape, with_head)?;
        vs.load(&weights)?;
        Ok(Self { vs, net, manifest })
    }
}

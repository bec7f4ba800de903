//! ONNX networks through `ort` with ONNX Runtime loaded at run time (the PyPI wheel's
//! library; `scripts/setup.sh` links it as `.deps/onnxruntime`). Model: preprocessed input
//! tensor in, every output as `(name, shape, values)` out.

use std::path::{Path, PathBuf};

use ndarray::{ArrayD, IxDyn};
use ort::session::Session;
use ort::value::TensorRef;

/// The ONNX Runtime version `scripts/setup.sh` installs.
pub const ORT_VERSION: &str = "1.31.1";

#[derive(Debug, thiserror::Error)]
pub enum OnnxError {
    #[error("ONNX Runtime library {path}: {message}")]
    Runtime { path: PathBuf, message: String },
    #[error("ONNX model {path}: {message}")]
    Model { path: PathBuf, message: String },
    #[error("input of {model}: {message}")]
    Input { model: String, message: String },
}

/// `ORT_DYLIB_PATH`, else the library `scripts/setup.sh` linked into `.deps/onnxruntime`.
pub fn runtime_library() -> PathBuf {
    if let Some(path) = std::env::var_os("ORT_DYLIB_PATH") {
        return PathBuf::from(path);
    }
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../.deps/onnxruntime")
        .join(format!("libonnxruntime.so.{ORT_VERSION}"))
}

/// ONNX Runtime, loaded from its shared library.
pub struct OnnxRuntime {
    environment: ort::environment::Environment,
}

impl OnnxRuntime {
    pub fn load(library: &Path) -> Result<Self, OnnxError> {
        let error = |message: String| OnnxError::Runtime {
            path: library.to_owned(),
            message,
        };
        if !library.is_file() {
            return Err(error(
                "not found (run `bash scripts/setup.sh` or set ORT_DYLIB_PATH)".into(),
            ));
        }
        // ort builds one environment per process and refuses a second ("only one
        // environment is allowed per process"), even after the first is dropped: every
        // load shares the first one (tests load in parallel threads).
        static SHARED: std::sync::Mutex<Option<(PathBuf, ort::environment::Environment)>> =
            std::sync::Mutex::new(None);
        let mut shared = SHARED
            .lock()
            .unwrap_or_else(std::sync::PoisonError::into_inner);
        if let Some((loaded, environment)) = shared.as_ref() {
            if loaded != library {
                return Err(error(format!(
                    "this process already runs ONNX Runtime from {}",
                    loaded.display()
                )));
            }
            return Ok(Self {
                environment: environment.clone(),
            });
        }
        let environment = ort::init_from(library)
            .map_err(|e| error(e.to_string()))?
            .with_name("manigraph")
            .build()
            .map_err(|e| error(e.to_string()))?;
        *shared = Some((library.to_owned(), environment.clone()));
        Ok(Self { environment })
    }

    /// Loads a model (one intra-op thread: the nodes share two cores).
    pub fn network(&self, path: &Path) -> Result<OnnxNetwork, OnnxError> {
        let error = |message: String| OnnxError::Model {
            path: path.to_owned(),
            message,
        };
        let mut builder = Session::builder(&self.environment)
            .map_err(|e| error(e.to_string()))?
            .with_intra_threads(1)
            .map_err(|e| error(e.to_string()))?;
        let session = builder
            .commit_from_file(path)
            .map_err(|e| error(e.to_string()))?;
        Ok(OnnxNetwork {
            name: path.display().to_string(),
            session,
        })
    }
}

/// One output of a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Output {
    pub name: String,
    pub shape: Vec<usize>,
    pub values: Vec<f32>,
}

/// A loaded network.
pub struct OnnxNetwork {
    name: String,
    session: Session,
}

impl OnnxNetwork {
    /// Input names and shapes as the model declares them.
    pub fn input_names(&self) -> Vec<String> {
        self.session
            .inputs()
            .iter()
            .map(|i| i.name().to_owned())
            .collect()
    }

    /// Runs the network on one f32 tensor of `shape`.
    pub fn run(&mut self, shape: &[usize], values: &[f32]) -> Result<Vec<Output>, OnnxError> {
        let input_error = |message: String| OnnxError::Input {
            model: self.name.clone(),
            message,
        };
        let array = ArrayD::from_shape_vec(IxDyn(shape), values.to_vec()).map_err(|e| {
            input_error(format!("{} values for shape {shape:?}: {e}", values.len()))
        })?;
        let tensor = TensorRef::from_array_view(&array).map_err(|e| input_error(e.to_string()))?;
        let name = self.name.clone();
        let outputs = self
            .session
            .run(ort::inputs![tensor])
            .map_err(|e| OnnxError::Input {
                model: name.clone(),
                message: e.to_string(),
            })?;
        let mut out = Vec::new();
        for (output_name, value) in outputs.iter() {
            let array = value
                .try_extract_array::<f32>()
                .map_err(|e| OnnxError::Input {
                    model: name.clone(),
                    message: format!("output {output_name}: {e}"),
                })?;
            out.push(Output {
                name: output_name.to_owned(),
                shape: array.shape().to_vec(),
                values: array.iter().copied().collect(),
            });
        }
        Ok(out)
    }
}

//! The real MediaPipe hand networks (../shared/models/mediapipe) run through `ort` (ONNX
//! Runtime loaded from the PyPI wheel's library) and give the same outputs as Python
//! onnxruntime on the same input.

use std::process::Command;

use manigraph_perception::onnx::{OnnxRuntime, runtime_library};
use manigraph_system_tests::{python, workspace_root};
use serde_json::Value;

/// A smooth, deterministic test image (not a photograph): values in [0, 1].
fn pattern(len: usize) -> Vec<f32> {
    (0..len)
        .map(|i| {
            let x = i as f32;
            0.5 + 0.25 * (x * 0.013).sin() + 0.25 * (x * 0.0007).cos()
        })
        .collect()
}

fn check(model: &str, shape: &[usize]) {
    let path = manigraph_core::settings::shared_dir()
        .join("models/mediapipe")
        .join(model);
    assert!(path.is_file(), "{} missing", path.display());
    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let mut network = runtime.network(&path).expect("model loads");
    let input = pattern(shape.iter().product());
    let ours = network.run(shape, &input).expect("ort run");

    let dir = tempfile::tempdir().expect("tempdir");
    let raw = dir.path().join("input.f32");
    let bytes: Vec<u8> = input.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::write(&raw, bytes).expect("write input");
    let out = dir.path().join("reference.json");
    let shape_arg: Vec<String> = shape.iter().map(ToString::to_string).collect();
    let status = Command::new(python())
        .arg(workspace_root().join("tests/python/onnx_reference.py"))
        .arg(&path)
        .arg(&raw)
        .arg(shape_arg.join(","))
        .arg(&out)
        .status()
        .expect("python onnxruntime");
    assert!(status.success());
    let reference: Value =
        serde_json::from_str(&std::fs::read_to_string(&out).expect("read")).expect("json");
    let reference = reference.as_object().expect("outputs");
    assert_eq!(reference.len(), ours.len(), "{model}: number of outputs");
    for output in &ours {
        let r = &reference[&output.name];
        let shape: Vec<usize> = r["shape"]
            .as_array()
            .expect("shape")
            .iter()
            .map(|v| v.as_u64().expect("dim") as usize)
            .collect();
        assert_eq!(shape, output.shape, "{model} {}: shape", output.name);
        let values = r["values"].as_array().expect("values");
        let worst = values
            .iter()
            .zip(&output.values)
            .map(|(a, b)| (a.as_f64().expect("f") - f64::from(*b)).abs())
            .fold(0.0f64, f64::max);
        let scale = values
            .iter()
            .map(|v| v.as_f64().expect("f").abs())
            .fold(1.0f64, f64::max);
        assert!(
            worst <= 1e-5 * scale,
            "{model} {}: max difference {worst}",
            output.name
        );
        assert!(output.values.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn palm_detector_through_ort_equals_python_onnxruntime() {
    check("palm_detection_full.onnx", &[1, 192, 192, 3]);
}

#[test]
fn hand_landmarks_through_ort_equal_python_onnxruntime() {
    check("hand_landmark_full.onnx", &[1, 3, 224, 224]);
}

//! The DOPE-contract map network: its ONNX export (written by manigraph-onnx from the tch
//! weights) gives the same maps in ONNX Runtime as tch, and a tiny training run on
//! synthetic images lowers the loss and writes a complete model folder.

use manigraph_model::tch::{Device, Kind, Tensor, nn::VarStore};
use manigraph_model::vision::{MapNet, MapNetConfig};
use manigraph_model::vision_train::{
    DopeTrainConfig, HandTrainConfig, hand_heatmap_targets, train_dope, train_hand,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};

#[test]
fn onnx_export_equals_tch() {
    assert_export_equals_tch(&MapNetConfig::dope_small(), &["belief", "affinity"]);
}

#[test]
fn hand_network_onnx_export_equals_tch() {
    assert_export_equals_tch(&MapNetConfig::openpose_hand_small(), &["heatmaps"]);
}

fn assert_export_equals_tch(config: &MapNetConfig, heads: &[&str]) {
    manigraph_model::tch::manual_seed(3);
    let vs = VarStore::new(Device::Cpu);
    let net = MapNet::new(&vs.root(), config);
    let input = Tensor::randn([1, 3, 48, 64], (Kind::Float, Device::Cpu));
    let ours = net.forward(&input);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("net.onnx");
    net.to_onnx("test", "export test")
        .expect("export")
        .save(&path)
        .expect("write");

    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let mut network = runtime.network(&path).expect("loads");
    let values = Vec::<f32>::try_from(input.flatten(0, -1)).expect("floats");
    let outputs = network.run(&[1, 3, 48, 64], &values).expect("runs");
    assert_eq!(outputs.len(), heads.len());
    for (name, tch_out) in heads.iter().zip(&ours) {
        let ort_out = outputs
            .iter()
            .find(|o| o.name == *name)
            .expect("output by head name");
        assert_eq!(
            ort_out.shape,
            tch_out
                .size()
                .iter()
                .map(|&d| d as usize)
                .collect::<Vec<_>>()
        );
        let expected = Vec::<f32>::try_from(tch_out.flatten(0, -1)).expect("floats");
        let scale = expected
            .iter()
            .fold(0.0f32, |m, v| m.max(v.abs()))
            .max(1e-6);
        let worst = expected
            .iter()
            .zip(&ort_out.values)
            .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
        assert!(
            worst / scale < 1e-4,
            "{name}: max difference {worst} (scale {scale})"
        );
    }
}

#[test]
fn tiny_training_lowers_the_loss_and_writes_the_model() {
    let config = DopeTrainConfig {
        width: 64,
        height: 48,
        train_samples: 24,
        validation_samples: 8,
        epochs: 4,
        batch_size: 8,
        learning_rate: 3e-3,
        // The 4 labellings of the square-based box per image.
        symmetric_loss: true,
        ..DopeTrainConfig::default()
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let (manifest, history) = train_dope(&config, dir.path()).expect("trains");
    assert_eq!(history.len(), 4);
    assert!(history[3].train_loss < history[0].train_loss, "{history:?}");
    for file in [
        "manifest.json",
        "model.onnx",
        "weights.safetensors",
        "training_log.csv",
        "training_curve.png",
    ] {
        assert!(dir.path().join(file).is_file(), "{file} missing");
    }
    assert_eq!(manifest.trained.stride, 8);
    let expected_cm = [7.0, 7.0, 6.0];
    for (got, want) in manifest.dimensions_cm.iter().zip(expected_cm) {
        assert!((got - want).abs() < 1e-9, "{:?}", manifest.dimensions_cm);
    }
}

#[test]
fn tiny_hand_training_lowers_the_loss_and_writes_the_model() {
    let config = HandTrainConfig {
        input_size: 96,
        train_samples: 24,
        validation_samples: 8,
        epochs: 4,
        batch_size: 8,
        learning_rate: 3e-3,
        ..HandTrainConfig::default()
    };
    let dir = tempfile::tempdir().expect("tempdir");
    let (manifest, history) = train_hand(&config, dir.path()).expect("trains");
    assert_eq!(history.len(), 4);
    assert!(history[3].train_loss < history[0].train_loss, "{history:?}");
    for file in [
        "manifest.json",
        "model.onnx",
        "weights.safetensors",
        "training_curve.png",
    ] {
        assert!(dir.path().join(file).is_file(), "{file} missing");
    }
    assert_eq!(manifest.trained.outputs, vec![("heatmaps".to_owned(), 22)]);
    assert_eq!(manifest.trained.stride, 8);
    // A config whose input the stride does not divide is refused, naming the size.
    let odd = HandTrainConfig {
        input_size: 100,
        ..config
    };
    let error = train_hand(&odd, dir.path()).expect_err("refused");
    assert!(error.to_string().contains("100"), "{error}");
}

#[test]
fn hand_targets_peak_at_the_keypoints_with_openpose_background() {
    let mut keypoints = vec![None; 21];
    keypoints[0] = Some([20.0, 12.0]);
    keypoints[8] = Some([4.0, 36.0]);
    let (h, w) = (6, 4);
    let maps = hand_heatmap_targets(&keypoints, h, w, 8.0);
    let plane = h * w;
    assert_eq!(maps.len(), 22 * plane);
    // Keypoint 0 at pixel (20, 12): cell (row 1, col 2) holds the peak (its centre
    // (20, 12) exactly).
    let wrist = &maps[..plane];
    let best = (0..plane)
        .max_by(|&a, &b| wrist[a].total_cmp(&wrist[b]))
        .expect("cells");
    assert_eq!((best / w, best % w), (1, 2));
    assert!((wrist[best] - 1.0).abs() < 1e-6);
    // Unlabelled keypoints stay empty; the background is 1 - the largest keypoint value.
    assert!(maps[plane..2 * plane].iter().all(|&v| v == 0.0));
    let background = &maps[21 * plane..];
    assert!(background[best].abs() < 1e-6);
    assert!(
        (background[5 * w + 3] - 1.0).abs() < 0.05,
        "far from both keypoints"
    );
}

//! The DOPE-contract map network: its ONNX export (written by manigraph-onnx from the tch
//! weights) gives the same maps in ONNX Runtime as tch, and a tiny training run on
//! synthetic images lowers the loss and writes a complete model folder.

use manigraph_model::tch::{Device, Kind, Tensor, nn::VarStore};
use manigraph_model::vision::{MapNet, MapNetConfig};
use manigraph_model::vision_train::{DopeTrainConfig, train_dope};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};

#[test]
fn onnx_export_equals_tch() {
    manigraph_model::tch::manual_seed(3);
    let vs = VarStore::new(Device::Cpu);
    let net = MapNet::new(&vs.root(), &MapNetConfig::dope_small());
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
    for (name, tch_out) in ["belief", "affinity"].iter().zip(&ours) {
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
    assert_eq!(manifest.stride, 8);
    let expected_cm = [7.0, 7.0, 6.0];
    for (got, want) in manifest.dimensions_cm.iter().zip(expected_cm) {
        assert!((got - want).abs() < 1e-9, "{:?}", manifest.dimensions_cm);
    }
}

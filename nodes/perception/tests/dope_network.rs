//! The DOPE estimator end to end through `ort`: ONNX files written by `manigraph-onnx` run
//! in ONNX Runtime. (1) The writer: a convolution with known weights gives the hand-computed
//! result. (2) A DOPE-contract TEST network whose outputs are belief maps and affinity
//! fields rendered from a known projection (test tensors, not a trained network) goes
//! through pre-processing, the network, DOPE's post-processing and SQPnP: the pose comes back
//! within 1 cm and 2 degrees.

use manigraph_msgs::{Header, Image};
use manigraph_onnx::{Attribute, ElementType, ModelBuilder, constant_output_model};
use manigraph_perception::dope::{DopeConfig, render_maps};
use manigraph_perception::dope_estimator::{
    DopeEstimator, DopeEstimatorConfig, DopeModelSpec, NetworkSchedule, YCB_DIMENSIONS_CM,
    object_markers,
};
use manigraph_perception::geometry::{Intrinsics, OrientedBox};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};

#[test]
fn written_convolution_runs_in_onnx_runtime() {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("conv.onnx");
    let mut model = ModelBuilder::new("conv", "manigraph-test");
    model
        .input(
            "x",
            ElementType::Float,
            &[Some(1), Some(1), Some(3), Some(3)],
        )
        .output(
            "y",
            ElementType::Float,
            &[Some(1), Some(2), Some(3), Some(3)],
        );
    // Two 3x3 kernels: a centre tap (identity) and a sum of the 4-neighbourhood.
    let mut weights = vec![0.0f32; 18];
    weights[4] = 1.0;
    for i in [1, 3, 5, 7] {
        weights[9 + i] = 1.0;
    }
    model
        .initializer("w", &[2, 1, 3, 3], weights)
        .expect("size")
        .initializer("b", &[2], vec![0.5, -1.0])
        .expect("size");
    model.node(
        "Conv",
        &["x", "w", "b"],
        &["c"],
        vec![
            ("kernel_shape", Attribute::Ints(vec![3, 3])),
            ("pads", Attribute::Ints(vec![1, 1, 1, 1])),
        ],
    );
    model.node("Relu", &["c"], &["y"], Vec::new());
    model.save(&path).expect("write");

    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let mut network = runtime.network(&path).expect("our file loads");
    let x: Vec<f32> = (1..=9).map(|v| v as f32).collect();
    let out = network.run(&[1, 1, 3, 3], &x).expect("runs");
    assert_eq!(out[0].shape, [1, 2, 3, 3]);
    let identity: Vec<f32> = x.iter().map(|v| v + 0.5).collect();
    assert_eq!(&out[0].values[..9], identity.as_slice());
    // Centre: 2 + 4 + 6 + 8 - 1 = 19; corner (0, 0): 2 + 4 - 1 = 5; Relu keeps both.
    assert_eq!(out[0].values[9 + 4], 19.0);
    assert_eq!(out[0].values[9], 5.0);
}

/// The camera of the test scenes (640 x 400 images).
fn test_camera() -> Intrinsics {
    Intrinsics {
        fx: 520.0,
        fy: 520.0,
        cx: 320.0,
        cy: 200.0,
    }
}

/// A uniform grey 640 x 400 rgb8 image (the test networks ignore their input).
fn grey_image() -> Image {
    Image {
        header: Header::default(),
        height: 400,
        width: 640,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: 640 * 3,
        data: vec![128; 640 * 400 * 3],
    }
}

/// A network with DOPE's interface whose outputs are the given maps whatever the image.
fn constant_dope_network(
    path: &std::path::Path,
    beliefs: Vec<f32>,
    affinities: Vec<f32>,
    h: i64,
    w: i64,
) {
    constant_output_model(
        "dope_test_maps",
        "input",
        &[Some(1), Some(3), None, None],
        vec![
            ("belief", vec![1, 9, h, w], beliefs),
            ("affinity", vec![1, 16, h, w], affinities),
        ],
    )
    .expect("sizes")
    .save(path)
    .expect("write");
}

#[test]
fn dope_contract_network_through_ort_recovers_the_pose() {
    let camera = test_camera();
    let size_cm = YCB_DIMENSIONS_CM[1].1;
    let truth = OrientedBox {
        center: [0.04, -0.02, 0.55],
        // 30 degrees about (1, 2, 0.5).
        rotation: {
            let (axis, half) = ([1.0f64, 2.0, 0.5], 15f64.to_radians());
            let n = axis.iter().map(|v| v * v).sum::<f64>().sqrt();
            [
                axis[0] / n * half.sin(),
                axis[1] / n * half.sin(),
                axis[2] / n * half.sin(),
                half.cos(),
            ]
        },
        size: size_cm.map(|d| d / 100.0),
    };
    // A 640 x 400 image: DOPE's input height, so the maps are 50 x 80 cells.
    let (h, w) = (50usize, 80usize);
    let (beliefs, affinities) = render_maps(&[truth], &camera, h, w, &DopeConfig::default());
    let dir = tempfile::tempdir().expect("tempdir");
    let network = dir.path().join("sugar_box.onnx");
    constant_dope_network(&network, beliefs, affinities, h as i64, w as i64);

    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let config = DopeEstimatorConfig {
        models: vec![DopeModelSpec {
            class_name: "sugar_box".into(),
            network,
            dimensions_cm: None,
        }],
        ..DopeEstimatorConfig::default()
    };
    let mut estimator = DopeEstimator::new(config, &runtime).expect("estimator");
    let image = grey_image();
    let poses = estimator.process(&image, &camera).expect("runs");
    assert_eq!(poses.objects.len(), 1, "{poses:?}");
    let found = &poses.objects[0];
    let p = &found.pose.position;
    let error_m = ((p.x - truth.center[0]).powi(2)
        + (p.y - truth.center[1]).powi(2)
        + (p.z - truth.center[2]).powi(2))
    .sqrt();
    let q = &found.pose.orientation;
    let dot = (q.x * truth.rotation[0]
        + q.y * truth.rotation[1]
        + q.z * truth.rotation[2]
        + q.w * truth.rotation[3])
        .abs()
        .min(1.0);
    let error_deg = 2.0 * dot.acos().to_degrees();
    assert!(error_m < 0.01, "translation error {error_m} m");
    assert!(error_deg < 2.0, "rotation error {error_deg} deg");
    assert_eq!(found.class_name, "sugar_box");
    assert_eq!(object_markers(&poses).markers.len(), 2);

    // A wrong encoding is refused with a message naming it.
    let mono = Image {
        encoding: "mono8".into(),
        ..image
    };
    let error = estimator.process(&mono, &camera).expect_err("mono8");
    assert!(error.to_string().contains("mono8"), "{error}");
}

/// Every shipped `dope_pose` config for our trained networks
/// (launch_scripts/config/dope_pose_synthetic*.yaml; dope_pose.yaml names the user's
/// converted DOPE weights, not committed) parses, names committed networks whose manifests give the same object dimensions, and loads in `ort`.
#[test]
fn every_shipped_dope_pose_config_loads_its_committed_networks() {
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let mut checked = 0;
    for entry in std::fs::read_dir(repo.join("launch_scripts/config")).expect("config folder") {
        let path = entry.expect("entry").path();
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .unwrap_or_default();
        if !name.starts_with("dope_pose_synthetic") || !name.ends_with(".yaml") {
            continue;
        }
        let text = std::fs::read_to_string(&path).expect("read");
        let document: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).expect("YAML");
        let mut config: DopeEstimatorConfig = serde_yaml_ng::from_value(document["dope"].clone())
            .unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(!config.models.is_empty(), "{name}: no networks");
        for model in &mut config.models {
            model.network = repo.join(&model.network);
            let folder = model.network.parent().expect("model folder");
            let manifest: serde_json::Value = serde_json::from_str(
                &std::fs::read_to_string(folder.join("manifest.json")).expect("manifest"),
            )
            .expect("manifest JSON");
            assert_eq!(manifest["object"], model.class_name.as_str(), "{name}");
            let dimensions: Vec<f64> = manifest["dimensions_cm"]
                .as_array()
                .expect("dimensions")
                .iter()
                .filter_map(|v| v.as_f64())
                .collect();
            let configured = model.dimensions_cm.expect("dimensions in the config");
            for (a, b) in dimensions.iter().zip(configured) {
                assert!(
                    (a - b).abs() < 1e-6,
                    "{name}: {} {dimensions:?} vs {configured:?}",
                    model.class_name
                );
            }
        }
        DopeEstimator::new(config, &runtime).unwrap_or_else(|e| panic!("{name}: {e}"));
        checked += 1;
    }
    assert!(checked >= 2, "{checked} dope_pose configs");
}

/// Five constant DOPE-contract networks in `dir`, each drawing another YCB object at its
/// own place (the first five of the YCB table, in order).
fn five_object_networks(dir: &std::path::Path, camera: &Intrinsics) -> Vec<DopeModelSpec> {
    let (h, w) = (50usize, 80usize);
    YCB_DIMENSIONS_CM[..5]
        .iter()
        .enumerate()
        .map(|(k, (class, size_cm))| {
            let truth = OrientedBox {
                center: [
                    -0.12 + 0.06 * k as f64,
                    0.01 * k as f64,
                    0.6 + 0.05 * k as f64,
                ],
                rotation: [0.0, 0.0, 0.0, 1.0],
                size: size_cm.map(|d| d / 100.0),
            };
            let (beliefs, affinities) = render_maps(&[truth], camera, h, w, &DopeConfig::default());
            let network = dir.join(format!("{class}.onnx"));
            constant_dope_network(&network, beliefs, affinities, h as i64, w as i64);
            DopeModelSpec {
                class_name: (*class).into(),
                network,
                dimensions_cm: None,
            }
        })
        .collect()
}

/// `network_threads` changes how the networks are scheduled, never what they find: five
/// networks, each drawing another object, give the same poses in the same order on one,
/// two and five threads.
#[test]
fn networks_on_several_threads_find_what_one_thread_finds() {
    let camera = test_camera();
    let dir = tempfile::tempdir().expect("tempdir");
    let models = five_object_networks(dir.path(), &camera);
    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let image = grey_image();
    let find = |threads: usize| {
        let config = DopeEstimatorConfig {
            models: models.clone(),
            network_threads: threads,
            ..DopeEstimatorConfig::default()
        };
        let mut estimator = DopeEstimator::new(config, &runtime).expect("estimator");
        estimator.process(&image, &camera).expect("runs")
    };
    let one = find(1);
    let classes: Vec<&str> = one.objects.iter().map(|o| o.class_name.as_str()).collect();
    assert_eq!(
        classes,
        YCB_DIMENSIONS_CM[..5]
            .iter()
            .map(|(c, _)| *c)
            .collect::<Vec<_>>()
    );
    assert_eq!(find(2), one);
    assert_eq!(find(5), one);
}

/// `schedule`: every network runs on the first frame; after that a network that has not
/// found its object searches only on every `search_every`-th frame (staggered by its index),
/// one that found it keeps running. Five networks find their objects, a sixth (maps all
/// zero) never does. With `search_every: 3` every frame has exactly the objects of the
/// every-network estimator, and the sixth network runs on the first and then on every third
/// frame only.
#[test]
fn scheduled_networks_find_what_every_network_finds_with_fewer_runs() {
    let camera = test_camera();
    let dir = tempfile::tempdir().expect("tempdir");
    let mut models = five_object_networks(dir.path(), &camera);
    let (h, w) = (50usize, 80usize);
    let empty = dir.path().join("gelatin_box.onnx");
    constant_dope_network(
        &empty,
        vec![0.0; 9 * h * w],
        vec![0.0; 16 * h * w],
        h as i64,
        w as i64,
    );
    models.push(DopeModelSpec {
        class_name: "gelatin_box".into(),
        network: empty,
        dimensions_cm: None,
    });
    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let image = grey_image();
    let estimator = |schedule: NetworkSchedule| {
        let config = DopeEstimatorConfig {
            models: models.clone(),
            schedule,
            ..DopeEstimatorConfig::default()
        };
        DopeEstimator::new(config, &runtime).expect("estimator")
    };
    let mut every = estimator(NetworkSchedule::default());
    let mut scheduled = estimator(NetworkSchedule {
        search_every: 3,
        keep_running_frames: 2,
    });
    let mut runs = Vec::new();
    for frame in 0..9 {
        let all = every.process(&image, &camera).expect("runs");
        assert_eq!(every.networks_run(), 6);
        assert_eq!(all.objects.len(), 5);
        let some = scheduled.process(&image, &camera).expect("runs");
        runs.push(scheduled.networks_run());
        assert_eq!(some, all, "frame {frame}");
    }
    // The empty network (index 5) searches on frames 0 (all do), 1, 4 and 7.
    assert_eq!(runs, vec![6, 6, 5, 5, 6, 5, 5, 6, 5]);
}

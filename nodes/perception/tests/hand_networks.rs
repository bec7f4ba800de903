//! The hand back-ends through `ort`. OpenPose contract: a TEST network whose output is
//! heatmaps rendered at known keypoints (test tensors, not trained weights) -> keypoints
//! back in image pixels, box, and the 3D position on a rendered depth image within 1 cm.
//! MediaPipe: the real palm and landmark networks (../shared/models/mediapipe) run through
//! the back-end's pre-processing on an image without a hand and report no hand.

use manigraph_msgs::{Header, Image};
use manigraph_onnx::constant_output_model;
use manigraph_perception::geometry::Intrinsics;
use manigraph_perception::hand::{DepthImage, KEYPOINTS, render_heatmaps};
use manigraph_perception::hand_backends::{
    HandBackend, HandBackendConfig, HandBoxConfig, hand_detection, letterbox,
};
use manigraph_perception::onnx::{OnnxRuntime, runtime_library};

fn gray_image(width: u32, height: u32) -> Image {
    Image {
        header: Header::default(),
        height,
        width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: width * 3,
        data: vec![90; (width * height * 3) as usize],
    }
}

#[test]
fn openpose_contract_network_gives_keypoints_box_and_position() {
    let (width, height) = (320usize, 240usize);
    let camera = Intrinsics {
        fx: 280.0,
        fy: 280.0,
        cx: 160.0,
        cy: 120.0,
    };
    // 21 keypoints on a 3 x 7 grid around pixel (180, 130).
    let points: Vec<(f64, f64)> = (0..KEYPOINTS)
        .map(|i| {
            (
                150.0 + 9.0 * (i % 7) as f64 + 0.4,
                115.0 + 14.0 * (i / 7) as f64 + 0.6,
            )
        })
        .collect();
    let crop = letterbox(width, height, 368);
    let in_crop: Vec<(f64, f64)> = points
        .iter()
        .map(|&(x, y)| {
            (
                ((x - crop.center[0]) / crop.size + 0.5) * 368.0,
                ((y - crop.center[1]) / crop.size + 0.5) * 368.0,
            )
        })
        .collect();
    let heatmaps = render_heatmaps(&in_crop, 46, 46, 8.0);
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join("openpose_test_maps.onnx");
    constant_output_model(
        "openpose_test_maps",
        "image",
        &[Some(1), Some(3), Some(368), Some(368)],
        vec![("heatmaps", vec![1, 22, 46, 46], heatmaps)],
    )
    .expect("sizes")
    .save(&path)
    .expect("write");

    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let config = HandBackendConfig::Openpose {
        network: path,
        input_size: 368,
        threshold: 0.1,
    };
    let mut backend = HandBackend::new(&config, &runtime).expect("back-end");
    let image = gray_image(width as u32, height as u32);
    let keypoints = backend.keypoints(&image).expect("runs");
    for (found, truth) in keypoints.iter().zip(&points) {
        let k = found.expect("every keypoint found");
        assert!(
            (k.x - truth.0).abs() < 1.0 && (k.y - truth.1).abs() < 1.0,
            "{k:?} vs {truth:?}"
        );
    }
    // Rendered depth: the table at 0.70 m, the hand region (inside the box) at 0.52 m.
    let mut depth = vec![700u16; width * height];
    for y in 100..160 {
        for x in 135..220 {
            depth[y * width + x] = 520;
        }
    }
    let view = DepthImage {
        data: &depth,
        width,
        height,
    };
    let detection = hand_detection(
        &image,
        &keypoints,
        Some(&view),
        Some(&camera),
        &HandBoxConfig::default(),
    );
    assert!(detection.position_valid);
    let [x0, y0, x1, y1] = detection.r#box.map(f64::from);
    assert!(
        x0 > 135.0 && x1 < 220.0 && y0 > 100.0 && y1 < 160.0,
        "{:?}",
        detection.r#box
    );
    let truth = camera.back_project((x0 + x1) / 2.0, (y0 + y1) / 2.0, 0.52);
    let p = &detection.position;
    let error =
        ((p.x - truth[0]).powi(2) + (p.y - truth[1]).powi(2) + (p.z - truth[2]).powi(2)).sqrt();
    assert!(error < 0.01, "{error} m");
    assert_eq!(detection.keypoints.len(), KEYPOINTS);
}

#[test]
fn mediapipe_backend_runs_the_real_networks() {
    let models = manigraph_core::settings::shared_dir().join("models/mediapipe");
    let runtime = OnnxRuntime::load(&runtime_library()).expect("ONNX Runtime");
    let config = HandBackendConfig::Mediapipe {
        palm_network: models.join("palm_detection_full.onnx"),
        landmark_network: models.join("hand_landmark_full.onnx"),
        palm_threshold: 0.5,
        presence_threshold: 0.5,
    };
    let mut backend = HandBackend::new(&config, &runtime).expect("both networks load");
    // A flat grey image has no palm: no keypoints, no error.
    let keypoints = backend.keypoints(&gray_image(320, 240)).expect("runs");
    assert_eq!(keypoints.len(), KEYPOINTS);
    assert!(keypoints.iter().all(Option::is_none));
    // A wrong encoding is refused with a message naming it.
    let mut mono = gray_image(320, 240);
    mono.encoding = "mono16".into();
    let error = backend.keypoints(&mono).expect_err("mono16");
    assert!(error.to_string().contains("mono16"), "{error}");
}

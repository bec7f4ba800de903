//! The scene-graph builder on the generator's detections (exact and at the default noise)
//! against the ground-truth relations, for one demonstration of every action. Rendering is
//! skipped here (relations need no pixels); the occlusion counts only gate hidden objects.

use manigraph_core::Schema;
use manigraph_msgs::Time;
use manigraph_perception::builder::{BuilderConfig, HandTest, SceneGraphBuilder};
use manigraph_synth::{
    ACTIONS, Agreement, Camera, DemoTruth, GroundTruthDetector, NoiseConfig, RenderedFrame,
    demonstration, frame_truth, graph_matches,
};

fn truth_of(action: &str, seed: u64) -> DemoTruth {
    let demo = demonstration(action, seed, Camera::default_for(320, 240), 30.0).expect("action");
    let blank = RenderedFrame {
        width: 320,
        height: 240,
        color: Vec::new(),
        depth_mm: Vec::new(),
        visible_pixels: vec![1; demo.entities.len()],
    };
    let mut truth = DemoTruth::new(&demo, 0.02);
    truth.frames = (0..demo.frame_count())
        .map(|i| frame_truth(&demo, i, &blank, 0.02))
        .collect();
    truth
}

fn builder_config(hand_test: HandTest) -> BuilderConfig {
    let mut config = BuilderConfig {
        hand_test,
        ..BuilderConfig::default()
    };
    config.class_map.insert("cleaver".into(), "Chopper".into());
    config.class_map.insert("small_box".into(), "Box".into());
    config.class_map.insert("big_box".into(), "Box".into());
    config
}

fn agreement(action: &str, seed: u64, noise: NoiseConfig, hand_test: HandTest) -> Agreement {
    let truth = truth_of(action, seed);
    let config = BuilderConfig {
        camera: Some(truth.camera.intrinsics()),
        ..builder_config(hand_test)
    };
    let mut builder =
        SceneGraphBuilder::new(config, Schema::maniac().expect("schema")).expect("builder");
    let frames = truth.frames.clone();
    let mut detector = GroundTruthDetector::new(truth, noise).expect("noise");
    let mut score = Agreement::default();
    for frame in &frames {
        let Some(detections) = detector
            .process(
                &Time::from_nanos(frame.stamp_ns),
                "camera_color_optical_frame",
            )
            .expect("frame")
        else {
            continue;
        };
        let built = builder.process(&detections.objects, Some(&detections.hand));
        score.add(graph_matches(&built.graph, frame));
    }
    score
}

fn exact() -> NoiseConfig {
    NoiseConfig {
        position_noise_m: 0.0,
        rotation_noise_deg: 0.0,
        hand_position_noise_m: 0.0,
        hand_box_noise_px: 0.0,
        drop_probability: 0.0,
        ..NoiseConfig::default()
    }
}

fn all_actions(seed: u64, noise: &NoiseConfig, hand_test: HandTest) -> Agreement {
    let mut total = Agreement::default();
    for action in ACTIONS {
        let score = agreement(action, seed, noise.clone(), hand_test);
        eprintln!(
            "{hand_test:?} {action}: {}/{} frames",
            score.matched, score.frames
        );
        total.frames += score.frames;
        total.matched += score.matched;
    }
    total
}

#[test]
fn exact_detections_reproduce_the_true_relations() {
    for action in ACTIONS {
        let score = agreement(action, 1, exact(), HandTest::PointToBox);
        assert!(score.rate() >= 0.98, "{action}: {score:?}");
    }
}

#[test]
fn default_noise_keeps_95_percent_of_frames() {
    let point = all_actions(2, &NoiseConfig::default(), HandTest::PointToBox);
    assert!(point.rate() >= 0.95, "{point:?}");
    // The thesis's depth-range test calls a hand hovering over an object seen obliquely
    // touching; the 3D point test is the better choice here (docs/results.md has both).
    let thesis = all_actions(2, &NoiseConfig::default(), HandTest::Thesis);
    eprintln!(
        "point_to_box {:.3}, thesis {:.3}",
        point.rate(),
        thesis.rate()
    );
    assert!(thesis.rate() < point.rate(), "{thesis:?} vs {point:?}");
}

#[test]
fn the_hand_enters_and_leaves_the_view_and_acts_inside_it() {
    for action in ACTIONS {
        for seed in [0, 1, 2, 3, 100, 101, 200] {
            let truth = truth_of(action, seed);
            let width = |frame: &manigraph_synth::FrameTruth| frame.hand_box[2] - frame.hand_box[0];
            let (first, last) = (&truth.frames[0], &truth.frames[truth.frames.len() - 1]);
            assert!(
                width(first) <= 0.0 && width(last) <= 0.0,
                "{action} seed {seed}: the hand starts and ends out of view"
            );
            for frame in &truth.frames {
                if !frame.touching.iter().flatten().any(|id| id == "hand_0") {
                    continue;
                }
                let [x0, y0, x1, y1] = frame.hand_box;
                assert!(
                    x0 > 0.0 && y0 > 0.0 && x1 < 320.0 && y1 < 240.0,
                    "{action} seed {seed} frame {}: hand box {:?} while touching",
                    frame.index,
                    frame.hand_box
                );
            }
        }
    }
}

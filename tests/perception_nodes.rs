//! The scene-graph builder node over DDS, inside the private network namespace: object
//! poses and hand detections published by this test (a test source, not a detector) come
//! back as scene graphs with the expected relations and keyframes.

use std::process::{Command, Stdio};
use std::time::Duration;

use manigraph_msgs::{
    HandDetection, Header, ObjectPose, ObjectPoseArray, Point, Pose, Quaternion, SceneGraph, Time,
    Vector3,
};
use manigraph_runtime::registry::{HAND_DETECTION, OBJECT_POSES, SCENE_GRAPH};
use manigraph_runtime::{RosNode, RosSettings};
use manigraph_system_tests::{ChildGuard, in_private_network, workspace_bin, workspace_root};

fn cube(class: &str, id: &str, x: f64) -> ObjectPose {
    ObjectPose {
        class_name: class.into(),
        instance_id: id.into(),
        pose: Pose {
            position: Point { x, y: 0.0, z: 1.0 },
            orientation: Quaternion {
                w: 1.0,
                ..Quaternion::default()
            },
        },
        dimensions: Vector3 {
            x: 0.1,
            y: 0.1,
            z: 0.1,
        },
        projected_cuboid: Vec::new(),
        score: 0.9,
    }
}

fn header(k: i64) -> Header {
    let ns = 1_000_000_000 + k * 33_000_000;
    Header {
        stamp: Time {
            sec: (ns / 1_000_000_000) as i32,
            nanosec: (ns % 1_000_000_000) as u32,
        },
        frame_id: "camera_color_optical_frame".into(),
    }
}

#[test]
fn builder_node_turns_detections_into_scene_graphs() {
    if !in_private_network("builder_node_turns_detections_into_scene_graphs") {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("builder.yaml");
    std::fs::write(
        &config,
        "ros: {health_period_s: 0}\nbuilder:\n  hold_frames: 2\n  class_map: {sugar_box: Box}\n  camera: {fx: 600, fy: 600, cx: 320, cy: 240}\nsync: {queue_size: 10, slop_s: 0.01}\n",
    )
    .expect("config");
    let _builder = ChildGuard::spawn(
        Command::new(workspace_bin("scene_graph_builder"))
            .arg("--config")
            .arg(&config)
            .current_dir(workspace_root())
            .stderr(Stdio::null()),
    );
    let mut node = RosNode::new("builder_test_source", &RosSettings::default()).expect("node");
    let poses = node.publisher(OBJECT_POSES).expect("publisher");
    let hands = node.publisher(HAND_DETECTION).expect("publisher");
    let graphs = node.subscription(SCENE_GRAPH).expect("subscription");
    assert!(node.wait_for_subscribers(&poses, 1, Duration::from_secs(20)));
    assert!(node.wait_for_subscribers(&hands, 1, Duration::from_secs(20)));
    // Our reader must be matched too before the first graph is published.
    std::thread::sleep(Duration::from_millis(800));
    // Frames 0-4: box and bowl apart, the hand over the box; 5-10: the bowl touches the box.
    for k in 0..11i64 {
        let bowl_x = if k < 5 { 0.3 } else { 0.105 };
        let frame = ObjectPoseArray {
            header: header(k),
            objects: vec![cube("sugar_box", "box", 0.0), cube("Bowl", "bowl", bowl_x)],
        };
        let hand = HandDetection {
            header: Header {
                stamp: Time {
                    nanosec: header(k).stamp.nanosec + 2_000_000,
                    ..header(k).stamp
                },
                ..header(k)
            },
            r#box: [300.0, 220.0, 340.0, 260.0],
            position: Point {
                x: 0.0,
                y: 0.0,
                z: 0.96,
            },
            position_valid: true,
            score: 0.8,
            ..HandDetection::default()
        };
        smol::block_on(poses.async_publish(frame)).expect("publish poses");
        smol::block_on(hands.async_publish(hand)).expect("publish hand");
        std::thread::sleep(Duration::from_millis(33));
    }
    let mut received: Vec<SceneGraph> = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while received.len() < 10 && std::time::Instant::now() < deadline {
        match graphs.take() {
            Ok(Some((graph, _))) => received.push(graph),
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    // The last frame waits for a partner that might still come closer (approximate sync).
    assert_eq!(received.len(), 10, "graphs received");
    let keyframes: Vec<usize> = received
        .iter()
        .enumerate()
        .filter(|(_, g)| g.keyframe)
        .map(|(k, _)| k)
        .collect();
    assert_eq!(keyframes, [0, 6], "first frame, then the held change");
    for (k, g) in received.iter().enumerate() {
        let classes: Vec<&str> = g.objects.iter().map(|o| o.class_name.as_str()).collect();
        assert_eq!(classes, ["Box", "Bowl", "Hand"]);
        let touching = |a: u32, b: u32| {
            g.relations
                .iter()
                .any(|r| r.subject == a && r.object == b && r.relation_type == "touching")
        };
        assert!(
            touching(0, 2) && touching(2, 0),
            "frame {k}: the hand touches the box"
        );
        assert_eq!(touching(0, 1), k >= 5, "frame {k}: box-bowl");
        assert_eq!(g.source_stamps.len(), 2);
    }
}

#[test]
fn sync_listener_pairs_streams_by_capture_stamp() {
    if !in_private_network("sync_listener_pairs_streams_by_capture_stamp") {
        return;
    }
    use manigraph_msgs::{CameraInfo, Image, SynchronizedFrame};
    use manigraph_runtime::registry::{CAMERA_INFO, COLOR_IMAGE, DEPTH_IMAGE, SYNCHRONIZED_FRAME};
    let dir = tempfile::tempdir().expect("tempdir");
    let config = dir.path().join("sync.yaml");
    std::fs::write(
        &config,
        "ros: {health_period_s: 0}\nsync: {queue_size: 10, slop_s: 0.01}\n",
    )
    .expect("config");
    let _sync = ChildGuard::spawn(
        Command::new(workspace_bin("sync_listener"))
            .arg("--config")
            .arg(&config)
            .current_dir(workspace_root())
            .stderr(Stdio::null()),
    );
    let mut node = RosNode::new("sync_test_source", &RosSettings::default()).expect("node");
    let color = node.publisher(COLOR_IMAGE).expect("publisher");
    let depth = node.publisher(DEPTH_IMAGE).expect("publisher");
    let poses = node.publisher(OBJECT_POSES).expect("publisher");
    let hands = node.publisher(HAND_DETECTION).expect("publisher");
    let camera = node.publisher(CAMERA_INFO).expect("publisher");
    let frames = node.subscription(SYNCHRONIZED_FRAME).expect("subscription");
    assert!(node.wait_for_subscribers(&color, 1, Duration::from_secs(20)));
    assert!(node.wait_for_subscribers(&depth, 1, Duration::from_secs(20)));
    assert!(node.wait_for_subscribers(&poses, 1, Duration::from_secs(20)));
    assert!(node.wait_for_subscribers(&hands, 1, Duration::from_secs(20)));
    assert!(node.wait_for_subscribers(&camera, 1, Duration::from_secs(20)));
    std::thread::sleep(Duration::from_millis(800));
    let at = |k: i64, offset_ms: i64| {
        let mut h = header(k);
        let ns = i64::from(h.stamp.nanosec) + offset_ms * 1_000_000;
        h.stamp.sec += (ns / 1_000_000_000) as i32;
        h.stamp.nanosec = (ns % 1_000_000_000) as u32;
        h
    };
    let mut info = CameraInfo::default();
    info.p[0] = 600.0;
    smol::block_on(camera.async_publish(info)).expect("camera info");
    std::thread::sleep(Duration::from_millis(100));
    for k in 0..6i64 {
        let image = |header: Header, encoding: &str, bytes: u32| Image {
            header,
            height: 4,
            width: 4,
            encoding: encoding.into(),
            step: 4 * bytes,
            data: vec![k as u8; (16 * bytes) as usize],
            ..Image::default()
        };
        smol::block_on(color.async_publish(image(at(k, 0), "rgb8", 3))).expect("color");
        smol::block_on(depth.async_publish(image(at(k, 1), "16UC1", 2))).expect("depth");
        smol::block_on(poses.async_publish(ObjectPoseArray {
            header: at(k, 3),
            objects: vec![cube("Cup", "cup", 0.0)],
        }))
        .expect("poses");
        smol::block_on(hands.async_publish(HandDetection {
            header: at(k, 5),
            ..HandDetection::default()
        }))
        .expect("hand");
        std::thread::sleep(Duration::from_millis(33));
    }
    let mut received: Vec<SynchronizedFrame> = Vec::new();
    let deadline = std::time::Instant::now() + Duration::from_secs(5);
    while received.len() < 5 && std::time::Instant::now() < deadline {
        match frames.take() {
            Ok(Some((frame, _))) => received.push(frame),
            _ => std::thread::sleep(Duration::from_millis(10)),
        }
    }
    assert_eq!(
        received.len(),
        5,
        "the last set waits for a possibly closer partner"
    );
    for (k, frame) in received.iter().enumerate() {
        assert_eq!(frame.header, at(k as i64, 0), "frame {k}: colour stamp");
        assert_eq!(frame.color.data[0], k as u8);
        assert_eq!(frame.depth.data.len(), 32);
        assert_eq!(frame.depth.header, at(k as i64, 1));
        assert_eq!(frame.object_poses.header, at(k as i64, 3));
        assert_eq!(frame.hand.header, at(k as i64, 5));
        assert_eq!(frame.camera_info.p[0], 600.0);
    }
}

//! Bags round-trip, carry rosbag2's metadata, and bad bags are errors naming the file.

use manigraph_bag::{BagReader, BagTopic, BagWriter};
use manigraph_msgs::cdr::{decode, encode};
use manigraph_msgs::topics::{ACTION_PREDICTION, SCENE_GRAPH};
use manigraph_msgs::{ActionPrediction, RosMessage, SceneGraph};

fn graph(k: u32) -> SceneGraph {
    let mut msg = SceneGraph {
        keyframe: k.is_multiple_of(2),
        recording_id: format!("demo_{k}"),
        ..SceneGraph::default()
    };
    msg.header.stamp.sec = k as i32;
    msg
}

fn write_bag(dir: &std::path::Path) {
    let mut writer = BagWriter::create(dir).expect("create");
    for spec in [SCENE_GRAPH.info(), ACTION_PREDICTION.info()] {
        writer
            .add_topic(BagTopic::new(spec.name, spec.type_name, spec.qos))
            .expect("topic");
    }
    for k in 0..5u32 {
        let data = encode(&graph(k), SceneGraph::TYPE_NAME).expect("encode");
        writer
            .write(SCENE_GRAPH.name, 1_000 + u64::from(k) * 10, &data)
            .expect("write");
    }
    let prediction = ActionPrediction {
        action: "stirring".into(),
        ..ActionPrediction::default()
    };
    let data = encode(&prediction, ActionPrediction::TYPE_NAME).expect("encode");
    writer
        .write(ACTION_PREDICTION.name, 1_045, &data)
        .expect("write");
    let metadata = writer.finish().expect("finish");
    assert_eq!(metadata.rosbag2_bagfile_information.message_count, 6);
}

#[test]
fn written_bags_read_back_with_metadata() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("bag");
    write_bag(&dir);
    let reader = BagReader::open(&dir).expect("open");
    let metadata = reader.metadata.as_ref().expect("metadata.yaml");
    let info = &metadata.rosbag2_bagfile_information;
    assert_eq!(info.version, 9);
    assert_eq!(info.relative_file_paths, ["bag_0.mcap"]);
    assert_eq!(info.starting_time.nanoseconds_since_epoch, 1_000);
    assert_eq!(info.duration.nanoseconds, 45);
    assert_eq!(metadata.message_count(SCENE_GRAPH.name), Some(5));
    let topic = info
        .topics_with_message_count
        .iter()
        .find(|t| t.topic_metadata.name == SCENE_GRAPH.name)
        .expect("topic");
    assert!(
        topic
            .topic_metadata
            .type_description_hash
            .starts_with("RIHS01_")
    );
    let messages = reader.messages().expect("messages");
    assert_eq!(messages.len(), 6);
    for (k, m) in messages.iter().take(5).enumerate() {
        assert_eq!(m.topic, SCENE_GRAPH.name);
        assert_eq!(m.type_name, SceneGraph::TYPE_NAME);
        let back: SceneGraph = decode(&m.data, &m.type_name).expect("decode");
        assert_eq!(back, graph(k as u32));
    }
    let last: ActionPrediction = decode(&messages[5].data, &messages[5].type_name).expect("decode");
    assert_eq!(last.action, "stirring");
    // A bare .mcap reads too (as rosbags' AnyReader does).
    let bare = BagReader::open(&dir.join("bag_0.mcap")).expect("bare mcap");
    assert!(bare.metadata.is_none());
    assert_eq!(bare.messages().expect("messages"), messages);
}

#[test]
fn bad_bags_are_errors_naming_the_file() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let dir = tmp.path().join("bag");
    write_bag(&dir);
    // Not overwritten.
    let error = BagWriter::create(&dir).err().expect("exists").to_string();
    assert!(error.contains("already exists"), "{error}");
    // Unknown type.
    let mut writer = BagWriter::create(&tmp.path().join("other")).expect("create");
    let error = writer
        .add_topic(BagTopic::new(
            "/x",
            "pkg/msg/Nope",
            manigraph_msgs::topics::QosPreset::SensorData,
        ))
        .expect_err("unknown type")
        .to_string();
    assert!(error.contains("pkg/msg/Nope"), "{error}");
    // A truncated file.
    let mcap = dir.join("bag_0.mcap");
    let bytes = std::fs::read(&mcap).expect("read");
    std::fs::write(&mcap, &bytes[..bytes.len() / 2]).expect("truncate");
    let error = BagReader::open(&dir)
        .expect("metadata still parses")
        .messages()
        .expect_err("truncated")
        .to_string();
    assert!(error.contains("bag_0.mcap"), "{error}");
    // Corrupt metadata.
    std::fs::write(dir.join("metadata.yaml"), "rosbag2_bagfile_information: [").expect("write");
    let error = BagReader::open(&dir).err().expect("bad yaml").to_string();
    assert!(error.contains("metadata.yaml"), "{error}");
}

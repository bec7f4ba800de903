//! Our Rust mirrors against the real ROS 2 interface definitions: the standard messages'
//! fields equal the `.msg` files of the PyPI ROS wheels, and every type hash we compute
//! (bags, `metadata.yaml`) equals the one rosidl generated for our built `msgs/` package
//! and for the standard packages.

use manigraph_msgs::{REGISTRY, parse_fields, type_hash};
use manigraph_system_tests::workspace_root;
use serde_json::Value;

/// Where `scripts/setup_ros.sh` put the ROS wheels' and our built interfaces' `share/`.
fn share_dirs() -> [std::path::PathBuf; 2] {
    let deps = workspace_root().join(".deps");
    let dirs = [
        deps.join("manigraph_msgs/share"),
        deps.join("ros-venv/share"),
    ];
    for d in &dirs {
        assert!(
            d.is_dir(),
            "{} missing: run `bash scripts/setup.sh`",
            d.display()
        );
    }
    dirs
}

fn find(package: &str, file: &str) -> std::path::PathBuf {
    share_dirs()
        .iter()
        .map(|d| d.join(package).join("msg").join(file))
        .find(|p| p.is_file())
        .unwrap_or_else(|| panic!("{package}/msg/{file} not found in the ROS share folders"))
}

#[test]
fn standard_message_mirrors_match_the_ros_wheels() {
    for m in REGISTRY {
        let text = std::fs::read_to_string(find(m.package, &format!("{}.msg", m.name)))
            .expect("read .msg");
        assert_eq!(
            parse_fields(&text),
            parse_fields(m.definition),
            "{}: fields differ from the installed .msg",
            m.type_name
        );
    }
}

#[test]
fn type_hashes_match_rosidl() {
    for m in REGISTRY {
        let json: Value = serde_json::from_str(
            &std::fs::read_to_string(find(m.package, &format!("{}.json", m.name)))
                .expect("read rosidl .json"),
        )
        .expect("JSON");
        let rosidl = json["type_hashes"]
            .as_array()
            .expect("type_hashes")
            .iter()
            .find(|h| h["type_name"] == m.type_name)
            .and_then(|h| h["hash_string"].as_str())
            .unwrap_or_else(|| panic!("{}: no hash in the rosidl JSON", m.type_name))
            .to_owned();
        assert_eq!(type_hash(m).expect("hash"), rosidl, "{}", m.type_name);
    }
}

//! rosbag2 bags in MCAP storage, as `ros2 bag` writes them: one `<bag>_0.mcap` with profile
//! `ros2`, `ros2msg` schemas (the `.msg` text plus every dependency), `cdr` channels with
//! their offered QoS, and `metadata.yaml` (version 9) beside it, also embedded as the
//! `rosbag2` metadata record. No DDS here: the recorder and player binaries add that.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};

use manigraph_msgs::topics::QosPreset;
use serde::{Deserialize, Serialize};

pub mod metadata;

pub use metadata::{BagMetadata, QosProfileEntry};

#[derive(Debug, thiserror::Error)]
pub enum BagError {
    #[error("bag {path}: {message}")]
    Bag { path: PathBuf, message: String },
    #[error("bag {path}: {source}")]
    Io {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("bag {path}: MCAP: {source}")]
    Mcap {
        path: PathBuf,
        source: mcap::McapError,
    },
    #[error(transparent)]
    Cdr(#[from] manigraph_msgs::cdr::CdrError),
}

fn bag_error(path: &Path, message: impl Into<String>) -> BagError {
    BagError::Bag {
        path: path.to_owned(),
        message: message.into(),
    }
}

/// A topic of a bag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BagTopic {
    pub name: String,
    /// `pkg/msg/Name`.
    pub type_name: String,
    pub qos: Vec<QosProfileEntry>,
}

impl BagTopic {
    pub fn new(name: &str, type_name: &str, qos: QosPreset) -> Self {
        Self {
            name: name.to_owned(),
            type_name: type_name.to_owned(),
            qos: vec![QosProfileEntry::from_preset(qos)],
        }
    }
}

struct Channel {
    id: u16,
    topic: BagTopic,
    type_hash: String,
    count: u64,
}

/// Writes one bag folder.
pub struct BagWriter {
    dir: PathBuf,
    file_name: String,
    writer: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<String, Channel>,
    first_ns: Option<u64>,
    last_ns: u64,
    sequence: u32,
}

impl BagWriter {
    /// Creates the bag folder `dir` (it must not exist yet, as with `ros2 bag record -o`).
    pub fn create(dir: &Path) -> Result<Self, BagError> {
        if dir.exists() {
            return Err(bag_error(dir, "already exists"));
        }
        std::fs::create_dir_all(dir).map_err(|source| BagError::Io {
            path: dir.to_owned(),
            source,
        })?;
        let stem = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let file_name = format!("{stem}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|source| BagError::Io {
            path: path.clone(),
            source,
        })?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library("manigraph-bag")
            .create(BufWriter::new(file))
            .map_err(|source| BagError::Mcap {
                path: path.clone(),
                source,
            })?;
        Ok(Self {
            dir: dir.to_owned(),
            file_name,
            writer,
            channels: BTreeMap::new(),
            first_ns: None,
            last_ns: 0,
            sequence: 0,
        })
    }

    fn mcap_error(&self, source: mcap::McapError) -> BagError {
        BagError::Mcap {
            path: self.dir.join(&self.file_name),
            source,
        }
    }

    /// Adds a topic (schema and channel); its type must be a mirrored message.
    pub fn add_topic(&mut self, topic: BagTopic) -> Result<(), BagError> {
        if self.channels.contains_key(&topic.name) {
            return Ok(());
        }
        let info = manigraph_msgs::message_info(&topic.type_name).ok_or_else(|| {
            bag_error(
                &self.dir,
                format!("{}: unknown message type {}", topic.name, topic.type_name),
            )
        })?;
        let schema = manigraph_msgs::schema_text(info).map_err(|dep| {
            bag_error(
                &self.dir,
                format!("{}: {dep} is not mirrored", topic.type_name),
            )
        })?;
        let type_hash = manigraph_msgs::type_hash(info)
            .map_err(|e| bag_error(&self.dir, format!("{}: type hash: {e}", topic.type_name)))?;
        let schema_id = self
            .writer
            .add_schema(&topic.type_name, "ros2msg", schema.as_bytes())
            .map_err(|e| self.mcap_error(e))?;
        let qos_yaml = serde_yaml_ng::to_string(&topic.qos)
            .map_err(|e| bag_error(&self.dir, format!("QoS of {}: {e}", topic.name)))?;
        let metadata = BTreeMap::from([("offered_qos_profiles".to_owned(), qos_yaml)]);
        let id = self
            .writer
            .add_channel(schema_id, &topic.name, "cdr", &metadata)
            .map_err(|e| self.mcap_error(e))?;
        self.channels.insert(
            topic.name.clone(),
            Channel {
                id,
                topic,
                type_hash,
                count: 0,
            },
        );
        Ok(())
    }

    /// Writes one serialized message (CDR with its 4-byte encapsulation header).
    pub fn write(&mut self, topic: &str, log_time_ns: u64, cdr: &[u8]) -> Result<(), BagError> {
        let Some(channel) = self.channels.get_mut(topic) else {
            return Err(bag_error(&self.dir, format!("topic {topic} was not added")));
        };
        channel.count += 1;
        let header = mcap::records::MessageHeader {
            channel_id: channel.id,
            sequence: self.sequence,
            log_time: log_time_ns,
            publish_time: log_time_ns,
        };
        self.sequence = self.sequence.wrapping_add(1);
        self.first_ns = Some(self.first_ns.map_or(log_time_ns, |t| t.min(log_time_ns)));
        self.last_ns = self.last_ns.max(log_time_ns);
        self.writer
            .write_to_known_channel(&header, cdr)
            .map_err(|e| self.mcap_error(e))
    }

    /// Writes the summary, the embedded metadata and `metadata.yaml`.
    pub fn finish(mut self) -> Result<BagMetadata, BagError> {
        let start = self.first_ns.unwrap_or(0);
        let topics = self
            .channels
            .values()
            .map(|c| (c.topic.clone(), c.type_hash.clone(), c.count))
            .collect::<Vec<_>>();
        let metadata = BagMetadata::new(
            &self.file_name,
            start,
            self.last_ns.saturating_sub(start),
            &topics,
        );
        let inner = metadata
            .information_yaml()
            .map_err(|e| bag_error(&self.dir, e))?;
        self.writer
            .write_metadata(&mcap::records::Metadata {
                name: "rosbag2".into(),
                metadata: BTreeMap::from([("serialized_metadata".to_owned(), inner)]),
            })
            .map_err(|e| self.mcap_error(e))?;
        self.writer.finish().map_err(|e| self.mcap_error(e))?;
        let yaml = metadata.file_yaml().map_err(|e| bag_error(&self.dir, e))?;
        let path = self.dir.join("metadata.yaml");
        std::fs::write(&path, yaml).map_err(|source| BagError::Io { path, source })?;
        Ok(metadata)
    }
}

/// One message read from a bag.
#[derive(Debug, Clone, PartialEq)]
pub struct BagMessage {
    pub topic: String,
    pub type_name: String,
    pub log_time_ns: u64,
    /// CDR with its encapsulation header.
    pub data: Vec<u8>,
}

/// A bag opened for reading: a bag folder (its `metadata.yaml` names the files) or a bare
/// `.mcap` file.
pub struct BagReader {
    pub files: Vec<PathBuf>,
    pub metadata: Option<BagMetadata>,
}

impl BagReader {
    pub fn open(path: &Path) -> Result<Self, BagError> {
        if path.is_file() {
            return Ok(Self {
                files: vec![path.to_owned()],
                metadata: None,
            });
        }
        let meta_path = path.join("metadata.yaml");
        let text = std::fs::read_to_string(&meta_path).map_err(|source| BagError::Io {
            path: meta_path.clone(),
            source,
        })?;
        let metadata = BagMetadata::parse(&text).map_err(|e| bag_error(&meta_path, e))?;
        let info = &metadata.rosbag2_bagfile_information;
        if info.storage_identifier != "mcap" {
            return Err(bag_error(
                &meta_path,
                format!(
                    "storage {:?} is not supported (mcap only)",
                    info.storage_identifier
                ),
            ));
        }
        if !info.compression_mode.is_empty() {
            return Err(bag_error(
                &meta_path,
                format!(
                    "compressed bags ({}) are not supported",
                    info.compression_mode
                ),
            ));
        }
        let files = info
            .relative_file_paths
            .iter()
            .map(|f| path.join(f))
            .collect();
        Ok(Self {
            files,
            metadata: Some(metadata),
        })
    }

    /// Every message in file order. The error names the file.
    pub fn messages(&self) -> Result<Vec<BagMessage>, BagError> {
        let mut out = Vec::new();
        for path in &self.files {
            let file = File::open(path).map_err(|source| BagError::Io {
                path: path.clone(),
                source,
            })?;
            for message in mcap::io::MessageReader::new(BufReader::new(file)) {
                let message = message.map_err(|source| BagError::Mcap {
                    path: path.clone(),
                    source,
                })?;
                if message.channel.message_encoding != "cdr" {
                    return Err(bag_error(
                        path,
                        format!(
                            "{}: message encoding {:?} is not cdr",
                            message.channel.topic, message.channel.message_encoding
                        ),
                    ));
                }
                let type_name = message
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default();
                out.push(BagMessage {
                    topic: message.channel.topic.clone(),
                    type_name,
                    log_time_ns: message.log_time,
                    data: message.data.into_owned(),
                });
            }
        }
        out.sort_by_key(|m| m.log_time_ns);
        Ok(out)
    }
}

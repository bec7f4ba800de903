//! CDR with the 4-byte encapsulation header rosbag2 and DDS put before every message:
//! `00 01 00 00` little endian (what we write), `00 00 00 00` big endian (accepted).

use byteorder::{BigEndian, LittleEndian};
use serde::Serialize;
use serde::de::DeserializeOwned;

/// A message that does not (de)serialize.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("CDR of {type_name}: {message}")]
pub struct CdrError {
    pub type_name: String,
    pub message: String,
}

pub const LITTLE_ENDIAN_HEADER: [u8; 4] = [0, 1, 0, 0];

pub fn encode<M: Serialize>(message: &M, type_name: &str) -> Result<Vec<u8>, CdrError> {
    let body = cdr_encoding::to_vec::<M, LittleEndian>(message).map_err(|e| CdrError {
        type_name: type_name.to_owned(),
        message: e.to_string(),
    })?;
    let mut out = Vec::with_capacity(body.len() + 4);
    out.extend_from_slice(&LITTLE_ENDIAN_HEADER);
    out.extend_from_slice(&body);
    Ok(out)
}

pub fn decode<M: DeserializeOwned>(data: &[u8], type_name: &str) -> Result<M, CdrError> {
    let error = |message: String| CdrError {
        type_name: type_name.to_owned(),
        message,
    };
    if data.len() < 4 {
        return Err(error(format!(
            "{} bytes: no encapsulation header",
            data.len()
        )));
    }
    let (header, body) = data.split_at(4);
    let (message, consumed) = match header[1] {
        1 => cdr_encoding::from_bytes::<M, LittleEndian>(body),
        0 => cdr_encoding::from_bytes::<M, BigEndian>(body),
        other => return Err(error(format!("unknown encapsulation {other:#04x}"))),
    }
    .map_err(|e| error(e.to_string()))?;
    // CDR pads the end to 4 bytes; more than that left over means a different type.
    if body.len() - consumed >= 4 {
        return Err(error(format!(
            "{} bytes left over after decoding {consumed} of {}",
            body.len() - consumed,
            body.len()
        )));
    }
    Ok(message)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Header, SceneGraph, SceneObject, Time};

    fn graph() -> SceneGraph {
        SceneGraph {
            header: Header {
                stamp: Time { sec: 3, nanosec: 7 },
                frame_id: "camera".into(),
            },
            objects: vec![SceneObject {
                class_name: "Bowl".into(),
                instance_id: "bowl_1".into(),
                confidence: 0.5,
                ..SceneObject::default()
            }],
            keyframe: true,
            recording_id: "demo".into(),
            ..SceneGraph::default()
        }
    }

    #[test]
    fn round_trip_and_known_layout() {
        let msg = graph();
        let data = encode(&msg, "SceneGraph").expect("encode");
        assert_eq!(&data[..4], &LITTLE_ENDIAN_HEADER);
        // Header.stamp.sec is the first 4 bytes of the body, little endian.
        assert_eq!(&data[4..8], &3i32.to_le_bytes());
        assert_eq!(
            decode::<SceneGraph>(&data, "SceneGraph").expect("decode"),
            msg
        );
    }

    #[test]
    fn truncated_or_foreign_data_is_an_error_naming_the_type() {
        let data = encode(&graph(), "SceneGraph").expect("encode");
        let error = decode::<SceneGraph>(&data[..data.len() / 2], "manigraph_msgs/msg/SceneGraph")
            .expect_err("truncated");
        assert!(
            error.to_string().contains("manigraph_msgs/msg/SceneGraph"),
            "{error}"
        );
        assert!(decode::<SceneGraph>(&data[..2], "SceneGraph").is_err());
        // A Time decodes from the first bytes of anything: the left-over check catches it.
        assert!(decode::<Time>(&data, "Time").is_err());
    }
}

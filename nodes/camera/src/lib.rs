//! Camera frames as ROS messages. `messages` is plain logic (no device, no DDS); `source`
//! reads a RealSense device or `.bag` through realsense-rust.

pub mod messages;
pub mod source;

pub use messages::{CameraModel, camera_info, color_image, depth_image};
pub use source::{Capture, CapturedImage, RealSenseSource, SourceError, SourceSettings};

//! sensor_msgs conversions as the ROS RealSense wrapper publishes them: colour `rgb8`, depth
//! aligned to colour `16UC1` in millimetres (little-endian), CameraInfo with K, R = I and
//! P = [K | 0] of the colour stream (rectified: zero distortion for D4xx colour).

use manigraph_msgs::{CameraInfo, Header, Image};

/// Pinhole model of a stream.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraModel {
    pub width: u32,
    pub height: u32,
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    /// Brown-Conrady coefficients k1, k2, p1, p2, k3 (zeros when rectified).
    pub distortion: [f64; 5],
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{what}: {len} values for a {width}x{height} image, expected {expected}")]
pub struct ImageSizeError {
    pub what: &'static str,
    pub width: u32,
    pub height: u32,
    pub len: usize,
    pub expected: usize,
}

fn expect_len(
    what: &'static str,
    width: u32,
    height: u32,
    len: usize,
    per_pixel: usize,
) -> Result<(), ImageSizeError> {
    let expected = width as usize * height as usize * per_pixel;
    if len == expected {
        Ok(())
    } else {
        Err(ImageSizeError {
            what,
            width,
            height,
            len,
            expected,
        })
    }
}

/// An `rgb8` image from row-major RGB bytes.
pub fn color_image(
    header: Header,
    width: u32,
    height: u32,
    rgb: Vec<u8>,
) -> Result<Image, ImageSizeError> {
    expect_len("colour image", width, height, rgb.len(), 3)?;
    Ok(Image {
        header,
        height,
        width,
        encoding: "rgb8".into(),
        is_bigendian: 0,
        step: width * 3,
        data: rgb,
    })
}

/// A `16UC1` depth image (millimetres) from row-major values.
pub fn depth_image(
    header: Header,
    width: u32,
    height: u32,
    depth_mm: &[u16],
) -> Result<Image, ImageSizeError> {
    expect_len("depth image", width, height, depth_mm.len(), 1)?;
    let mut data = Vec::with_capacity(depth_mm.len() * 2);
    for d in depth_mm {
        data.extend_from_slice(&d.to_le_bytes());
    }
    Ok(Image {
        header,
        height,
        width,
        encoding: "16UC1".into(),
        is_bigendian: 0,
        step: width * 2,
        data,
    })
}

/// The CameraInfo of a stream.
pub fn camera_info(header: Header, model: &CameraModel) -> CameraInfo {
    let CameraModel { fx, fy, cx, cy, .. } = *model;
    CameraInfo {
        header,
        height: model.height,
        width: model.width,
        distortion_model: "plumb_bob".into(),
        d: model.distortion.to_vec(),
        k: [fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: [fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ..CameraInfo::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn images_follow_the_ros_encodings() {
        let depth = depth_image(Header::default(), 2, 1, &[1000, 258]).expect("size");
        assert_eq!((depth.encoding.as_str(), depth.step), ("16UC1", 4));
        assert_eq!(depth.data, vec![0xE8, 0x03, 0x02, 0x01]);
        let color = color_image(Header::default(), 1, 2, vec![1, 2, 3, 4, 5, 6]).expect("size");
        assert_eq!((color.encoding.as_str(), color.step), ("rgb8", 3));
        let wrong = color_image(Header::default(), 2, 2, vec![0; 5]).expect_err("wrong size");
        assert_eq!(wrong.expected, 12);
        assert!(
            wrong
                .to_string()
                .contains("colour image: 5 values for a 2x2 image")
        );
    }

    #[test]
    fn camera_info_projection_is_k_with_zero_translation() {
        let model = CameraModel {
            width: 640,
            height: 480,
            fx: 600.0,
            fy: 601.0,
            cx: 320.5,
            cy: 240.5,
            distortion: [0.0; 5],
        };
        let info = camera_info(Header::default(), &model);
        assert_eq!(info.p[0], 600.0);
        assert_eq!(info.p[5], 601.0);
        assert_eq!((info.p[2], info.p[6], info.p[3]), (320.5, 240.5, 0.0));
        assert_eq!(info.k[8], 1.0);
        assert_eq!(info.d.len(), 5);
    }
}

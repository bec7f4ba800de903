//! Colour images paired with their aligned depth (by `sync::ApproximateSync`), as the
//! nodes that need both (`dope_pose` with depth refinement, `hand_box`) receive them.

use manigraph_msgs::Image;

use crate::hand::{DepthImage, depth_values};

/// One message of a colour + depth pairing.
pub enum ColorDepthPart {
    Color(Image),
    Depth(Image),
}

/// A paired set: the colour image and its depth values, when the depth decoded.
pub struct ColorDepth {
    pub color: Image,
    depth: Option<(Vec<u16>, usize, usize)>,
    /// A depth image came with it but is not 16UC1 of its stated size.
    pub depth_unreadable: bool,
}

impl ColorDepth {
    /// The parts of one synchronised set; `None` without a colour image.
    pub fn from_set(set: Vec<(i64, ColorDepthPart)>) -> Option<Self> {
        let (mut color, mut depth) = (None, None);
        for (_, part) in set {
            match part {
                ColorDepthPart::Color(m) => color = Some(m),
                ColorDepthPart::Depth(m) => depth = Some(m),
            }
        }
        let decoded = depth.as_ref().and_then(|d| {
            depth_values(d).map(|values| (values, d.width as usize, d.height as usize))
        });
        Some(Self {
            color: color?,
            depth_unreadable: depth.is_some() && decoded.is_none(),
            depth: decoded,
        })
    }

    pub fn depth(&self) -> Option<DepthImage<'_>> {
        self.depth.as_ref().map(|(data, width, height)| DepthImage {
            data,
            width: *width,
            height: *height,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn image(encoding: &str, width: u32, bytes_per_pixel: u32, data: Vec<u8>) -> Image {
        Image {
            width,
            height: 1,
            encoding: encoding.into(),
            step: width * bytes_per_pixel,
            data,
            ..Image::default()
        }
    }

    #[test]
    fn sets_split_into_colour_and_decoded_depth() {
        let color = || ColorDepthPart::Color(image("rgb8", 2, 3, vec![0; 6]));
        let depth = ColorDepthPart::Depth(image("16UC1", 2, 2, vec![0xE8, 0x03, 0, 0]));
        let pair = ColorDepth::from_set(vec![(1, color()), (1, depth)]).expect("colour");
        assert_eq!(pair.depth().expect("decoded").data, &[1000, 0]);
        assert!(!pair.depth_unreadable);
        // Depth of the wrong encoding: named unreadable, colour still there.
        let bad = ColorDepthPart::Depth(image("32FC1", 2, 4, vec![0; 8]));
        let pair = ColorDepth::from_set(vec![(1, color()), (1, bad)]).expect("colour");
        assert!(pair.depth_unreadable && pair.depth().is_none());
        assert!(ColorDepth::from_set(Vec::new()).is_none());
    }
}

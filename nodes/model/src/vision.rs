//! CPU-sized map networks with DOPE's interface (9 belief maps + 16 affinity fields at
//! stride 8) or OpenPose's hand interface (22 heatmaps at stride 8), in tch, and their ONNX
//! export (tch has no exporter: the graph is written from the trained weights with
//! `manigraph-onnx`). Pre-process (ImageNet normalisation of rgb8) lives here too so training
//! and inference agree.

use serde::{Deserialize, Serialize};
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use manigraph_onnx::{Attribute, ElementType, ModelBuilder, OnnxWriteError};

/// One 2D convolution of the backbone (ReLU after each).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConvLayer {
    pub channels: i64,
    pub kernel: i64,
    pub stride: i64,
    pub dilation: i64,
}

/// A backbone and 1x1 output heads (name, channels).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapNetConfig {
    pub backbone: Vec<ConvLayer>,
    pub heads: Vec<(String, i64)>,
}

const fn conv(channels: i64, kernel: i64, stride: i64, dilation: i64) -> ConvLayer {
    ConvLayer {
        channels,
        kernel,
        stride,
        dilation,
    }
}

impl MapNetConfig {
    /// Stride 8 in three steps, then dilated 3x3 layers for a receptive field that spans a
    /// whole object (the affinity fields point from corners to the centroid).
    pub fn dope_small() -> Self {
        Self {
            backbone: vec![
                conv(24, 3, 2, 1),
                conv(32, 3, 2, 1),
                conv(64, 3, 2, 1),
                conv(64, 3, 1, 1),
                conv(64, 3, 1, 2),
                conv(64, 3, 1, 4),
                conv(64, 3, 1, 1),
            ],
            heads: vec![("belief".into(), 9), ("affinity".into(), 16)],
        }
    }

    /// The same backbone with OpenPose's hand head: 21 keypoint heatmaps + background.
    pub fn openpose_hand_small() -> Self {
        Self {
            heads: vec![("heatmaps".into(), 22)],
            ..Self::dope_small()
        }
    }

    /// Map cells per input pixel.
    pub fn stride(&self) -> i64 {
        self.backbone.iter().map(|l| l.stride).product()
    }
}

pub struct MapNet {
    pub config: MapNetConfig,
    convs: Vec<nn::Conv2D>,
    heads: Vec<nn::Conv2D>,
}

impl MapNet {
    pub fn new(path: &nn::Path<'_>, config: &MapNetConfig) -> Self {
        let mut channels = 3;
        let mut convs = Vec::new();
        for (i, layer) in config.backbone.iter().enumerate() {
            let options = nn::ConvConfig {
                stride: layer.stride,
                padding: layer.dilation * (layer.kernel - 1) / 2,
                dilation: layer.dilation,
                ..Default::default()
            };
            convs.push(nn::conv2d(
                path / format!("conv{i}"),
                channels,
                layer.channels,
                layer.kernel,
                options,
            ));
            channels = layer.channels;
        }
        let heads = config
            .heads
            .iter()
            .map(|(name, out)| {
                nn::conv2d(path / name.as_str(), channels, *out, 1, Default::default())
            })
            .collect();
        Self {
            config: config.clone(),
            convs,
            heads,
        }
    }

    /// One tensor per head, `N x C x H/stride x W/stride`.
    pub fn forward(&self, images: &Tensor) -> Vec<Tensor> {
        let mut x = images.shallow_clone();
        for conv in &self.convs {
            x = conv.forward(&x).relu();
        }
        self.heads.iter().map(|h| h.forward(&x)).collect()
    }

    /// The network as an ONNX graph: input `input` (`1 x 3 x H x W`, normalised), one output
    /// per head under the head's name.
    pub fn to_onnx(&self, name: &str, doc: &str) -> Result<ModelBuilder, OnnxWriteError> {
        let mut model = ModelBuilder::new(name, "manigraph (tch weights)");
        model.doc(doc);
        model.input("input", ElementType::Float, &[Some(1), Some(3), None, None]);
        let values = |t: &Tensor| -> Vec<f32> {
            let flat = t.to_kind(Kind::Float).flatten(0, -1);
            Vec::<f32>::try_from(&flat).unwrap_or_default()
        };
        let mut current = "input".to_owned();
        let add_conv = |model: &mut ModelBuilder,
                        conv: &nn::Conv2D,
                        prefix: &str,
                        input: &str,
                        output: &str,
                        layer: ConvLayer|
         -> Result<(), OnnxWriteError> {
            let dims = conv.ws.size();
            model.initializer(&format!("{prefix}.weight"), &dims, values(&conv.ws))?;
            let mut inputs = vec![input.to_owned(), format!("{prefix}.weight")];
            if let Some(bias) = &conv.bs {
                model.initializer(&format!("{prefix}.bias"), &bias.size(), values(bias))?;
                inputs.push(format!("{prefix}.bias"));
            }
            let pad = layer.dilation * (layer.kernel - 1) / 2;
            let input_refs: Vec<&str> = inputs.iter().map(String::as_str).collect();
            model.node(
                "Conv",
                &input_refs,
                &[output],
                vec![
                    (
                        "kernel_shape",
                        Attribute::Ints(vec![layer.kernel, layer.kernel]),
                    ),
                    ("strides", Attribute::Ints(vec![layer.stride, layer.stride])),
                    (
                        "dilations",
                        Attribute::Ints(vec![layer.dilation, layer.dilation]),
                    ),
                    ("pads", Attribute::Ints(vec![pad, pad, pad, pad])),
                ],
            );
            Ok(())
        };
        for (i, (conv, layer)) in self.convs.iter().zip(&self.config.backbone).enumerate() {
            let pre = format!("conv{i}.out");
            add_conv(
                &mut model,
                conv,
                &format!("conv{i}"),
                &current,
                &pre,
                *layer,
            )?;
            let post = format!("relu{i}.out");
            model.node("Relu", &[&pre], &[&post], Vec::new());
            current = post;
        }
        for (head, (name, channels)) in self.heads.iter().zip(&self.config.heads) {
            add_conv(
                &mut model,
                head,
                name,
                &current,
                name,
                conv(*channels, 1, 1, 1),
            )?;
            model.output(
                name,
                ElementType::Float,
                &[Some(1), Some(*channels), None, None],
            );
        }
        Ok(model)
    }
}

const IMAGENET_MEAN: [f32; 3] = [0.485, 0.456, 0.406];
const IMAGENET_STD: [f32; 3] = [0.229, 0.224, 0.225];

/// rgb8 HWC bytes -> normalised CHW floats (DOPE's pre-processing without the resize).
pub fn normalise_rgb(rgb: &[u8], width: usize, height: usize) -> Vec<f32> {
    let plane = width * height;
    let mut out = vec![0.0f32; 3 * plane];
    for (i, pixel) in rgb.chunks_exact(3).take(plane).enumerate() {
        for c in 0..3 {
            out[c * plane + i] = (f32::from(pixel[c]) / 255.0 - IMAGENET_MEAN[c]) / IMAGENET_STD[c];
        }
    }
    out
}

/// rgb8 HWC bytes -> OpenPose's input: BGR planes, `x / 256 - 0.5` (as `hand_box` feeds it).
pub fn normalise_openpose(rgb: &[u8], width: usize, height: usize) -> Vec<f32> {
    let plane = width * height;
    let mut out = vec![0.0f32; 3 * plane];
    for (i, pixel) in rgb.chunks_exact(3).take(plane).enumerate() {
        for c in 0..3 {
            out[c * plane + i] = f32::from(pixel[2 - c]) / 256.0 - 0.5;
        }
    }
    out
}

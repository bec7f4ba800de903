//! Training a DOPE-contract network for one catalogue object on domain-randomised
//! synthetic images (`manigraph_synth::training`): weighted MSE on the belief maps (peaks
//! count more than the empty background) plus MSE on the affinity fields, Adam, the
//! checkpoint with the lowest validation loss. Saved: weights, the ONNX export, a manifest,
//! the log (CSV) and the curve (PNG).

use std::path::Path;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};
use manigraph_perception::dope::{DopeConfig, render_maps};
use manigraph_perception::geometry::OrientedBox;
use manigraph_synth::{object_model, symmetric_equivalents, training_sample};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tch::nn::{self, OptimizerConfig, VarStore};
use tch::{Device, Kind, Tensor};

use crate::error::{ModelError, Result};
use crate::manifest::sha256_file;
use crate::plot::{Series, training_curves};
use crate::train::SplitMix64;
use crate::vision::{MapNet, MapNetConfig, normalise_rgb};

pub const VISION_MANIFEST_FORMAT: &str = "manigraph-dope-model/1";

/// `manigraph vision train-dope` configuration (YAML; unknown keys rejected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DopeTrainConfig {
    /// Catalogue object (`manigraph_synth::OBJECT_MODELS`).
    pub object: String,
    pub width: u32,
    pub height: u32,
    pub train_samples: u64,
    pub validation_samples: u64,
    /// Training images use seeds `train_seed..`, validation `validation_seed..`; evaluation
    /// uses others again (never overlapping).
    pub train_seed: u64,
    pub validation_seed: u64,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    /// Weight of belief-map pixels near a peak (1 + weight x target).
    pub peak_weight: f64,
    pub affinity_weight: f64,
    /// Score each image against the best of its object's symmetric labellings (a uniformly
    /// coloured cuboid looks the same turned by 90 or 180 degrees): without it, images near
    /// the end of the canonical yaw range teach contradicting corner labels.
    pub symmetric_loss: bool,
    pub seed: u64,
    pub network: MapNetConfig,
}

impl Default for DopeTrainConfig {
    fn default() -> Self {
        Self {
            object: "small_box".into(),
            width: 256,
            height: 192,
            train_samples: 2000,
            validation_samples: 200,
            train_seed: 0,
            validation_seed: 1_000_000,
            epochs: 12,
            batch_size: 16,
            learning_rate: 1e-3,
            peak_weight: 20.0,
            affinity_weight: 1.0,
            symmetric_loss: false,
            seed: 0,
            network: MapNetConfig::dope_small(),
        }
    }
}

impl DopeTrainConfig {
    /// Reads a YAML file (unknown keys rejected, errors name the file).
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
        serde_yaml_ng::from_str(&text).map_err(|e| ModelError::Config {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }
}

/// One epoch of the log.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DopeEpochLog {
    pub epoch: usize,
    pub train_loss: f64,
    pub validation_loss: f64,
    pub seconds: f64,
}

/// What training wrote, for the manifest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DopeManifest {
    pub format: String,
    pub object: String,
    /// DOPE's unit.
    pub dimensions_cm: [f64; 3],
    pub input_width: u32,
    pub input_height: u32,
    pub normalisation: String,
    pub outputs: Vec<(String, i64)>,
    pub stride: i64,
    pub network: MapNetConfig,
    pub training: DopeTrainConfig,
    pub parameters: i64,
    pub best_epoch: usize,
    pub validation_loss: f64,
    pub onnx_file: String,
    pub onnx_sha256: String,
    pub weights_file: String,
}

/// Images (normalised CHW) and targets (9 + 16 maps per labelling) of a seed range,
/// rendered in parallel.
struct Samples {
    images: Tensor,
    /// `[n, labellings, 25, h, w]`: one labelling, or every symmetric one.
    targets: Tensor,
}

fn render_samples(
    config: &DopeTrainConfig,
    labellings: usize,
    first_seed: u64,
    count: u64,
    progress: &ProgressBar,
) -> Result<Samples> {
    let (w, h) = (config.width as usize, config.height as usize);
    let stride = config.network.stride() as usize;
    let (mh, mw) = (h / stride, w / stride);
    let post = DopeConfig {
        stride: stride as f64,
        ..DopeConfig::default()
    };
    let rendered: Vec<Option<(Vec<f32>, Vec<f32>)>> = (first_seed..first_seed + count)
        .into_par_iter()
        .map(|seed| {
            let sample = training_sample(&config.object, seed, config.width, config.height)?;
            let image = normalise_rgb(&sample.frame.color, w, h);
            let mut maps = Vec::with_capacity(labellings * 25 * mh * mw);
            for labelled in symmetric_equivalents(&sample.object)
                .into_iter()
                .cycle()
                .take(labellings)
            {
                let (beliefs, affinities) = if sample.visible_pixels >= 20 {
                    render_maps(&[labelled], &sample.camera.intrinsics(), mh, mw, &post)
                } else {
                    (vec![0.0; 9 * mh * mw], vec![0.0; 16 * mh * mw])
                };
                maps.extend(beliefs);
                maps.extend(affinities);
            }
            progress.inc(1);
            Some((image, maps))
        })
        .collect();
    let mut images = Vec::with_capacity(count as usize * 3 * w * h);
    let mut targets = Vec::with_capacity(count as usize * labellings * 25 * mh * mw);
    for (image, target) in rendered.into_iter().flatten() {
        images.extend(image);
        targets.extend(target);
    }
    let n = (images.len() / (3 * w * h)) as i64;
    if n == 0 {
        return Err(ModelError::Invalid(format!(
            "unknown object {:?}",
            config.object
        )));
    }
    Ok(Samples {
        images: Tensor::from_slice(&images).view([n, 3, h as i64, w as i64]),
        targets: Tensor::from_slice(&targets).view([
            n,
            labellings as i64,
            25,
            mh as i64,
            mw as i64,
        ]),
    })
}

/// Per-image loss against one labelling's maps `[batch, 25, h, w]`.
fn image_losses(outputs: &[Tensor], targets: &Tensor, config: &DopeTrainConfig) -> Tensor {
    let beliefs = targets.narrow(1, 0, 9);
    let affinities = targets.narrow(1, 9, 16);
    let weight = beliefs.shallow_clone() * config.peak_weight + 1.0;
    let dims: &[i64] = &[1, 2, 3];
    let belief_loss =
        ((&outputs[0] - &beliefs).square() * weight).mean_dim(dims, false, Kind::Float);
    let affinity_loss = (&outputs[1] - &affinities)
        .square()
        .mean_dim(dims, false, Kind::Float);
    belief_loss + affinity_loss * config.affinity_weight
}

/// Mean over the batch of each image's loss against its best labelling
/// (`targets`: `[batch, labellings, 25, h, w]`).
fn loss(outputs: &[Tensor], targets: &Tensor, config: &DopeTrainConfig) -> Tensor {
    let labellings = targets.size()[1];
    let per_labelling: Vec<Tensor> = (0..labellings)
        .map(|j| image_losses(outputs, &targets.select(1, j), config))
        .collect();
    Tensor::stack(&per_labelling, 1)
        .min_dim(1, false)
        .0
        .mean(Kind::Float)
}

/// The best checkpoint so far: validation loss, epoch, a copy of every variable.
type Best = (f64, usize, Vec<(String, Tensor)>);

/// Trains and writes the model folder `out`.
pub fn train_dope(
    config: &DopeTrainConfig,
    out: &Path,
) -> Result<(DopeManifest, Vec<DopeEpochLog>)> {
    let spec = object_model(&config.object).ok_or_else(|| {
        ModelError::Invalid(format!("unknown catalogue object {:?}", config.object))
    })?;
    if config
        .network
        .heads
        .iter()
        .map(|(_, c)| *c)
        .collect::<Vec<_>>()
        != [9, 16]
    {
        return Err(ModelError::Invalid(
            "a DOPE network needs heads of 9 and 16 channels".into(),
        ));
    }
    std::fs::create_dir_all(out).map_err(|e| ModelError::io(out, e))?;
    tch::manual_seed(config.seed as i64);
    let style =
        ProgressStyle::with_template("{msg:24} {bar:30} {pos}/{len} ({elapsed}, eta {eta})")
            .map_err(|e| ModelError::Invalid(e.to_string()))?;
    let progress = ProgressBar::new(config.train_samples + config.validation_samples)
        .with_style(style.clone());
    progress.set_message("rendering images");
    let labellings = if config.symmetric_loss {
        symmetric_equivalents(&OrientedBox {
            center: [0.0; 3],
            rotation: [0.0, 0.0, 0.0, 1.0],
            size: spec.size,
        })
        .len()
    } else {
        1
    };
    let train = render_samples(
        config,
        labellings,
        config.train_seed,
        config.train_samples,
        &progress,
    )?;
    let validation = render_samples(
        config,
        labellings,
        config.validation_seed,
        config.validation_samples,
        &progress,
    )?;
    progress.finish();

    let vs = VarStore::new(Device::Cpu);
    let net = MapNet::new(&vs.root(), &config.network);
    let mut optimizer = nn::Adam::default().build(&vs, config.learning_rate)?;
    let n = train.images.size()[0];
    let batch = config.batch_size.max(1) as i64;
    let mut order: Vec<i64> = (0..n).collect();
    let mut shuffler = SplitMix64::new(config.seed);
    let mut history = Vec::new();
    let mut best: Option<Best> = None;
    let epochs = ProgressBar::new((config.epochs as u64) * (n as u64).div_ceil(batch as u64))
        .with_style(style);
    epochs.set_message("training");
    for epoch in 1..=config.epochs {
        let started = Instant::now();
        shuffler.shuffle(&mut order);
        let (mut total, mut batches) = (0.0f64, 0.0f64);
        for chunk in order.chunks(batch as usize) {
            let index = Tensor::from_slice(chunk);
            let images = train.images.index_select(0, &index);
            let targets = train.targets.index_select(0, &index);
            let outputs = net.forward(&images);
            let l = loss(&outputs, &targets, config);
            optimizer.backward_step(&l);
            total += l.double_value(&[]);
            batches += 1.0;
            epochs.inc(1);
        }
        let validation_loss = tch::no_grad(|| {
            let mut sum = 0.0;
            let mut count = 0.0;
            let m = validation.images.size()[0];
            let mut start = 0;
            while start < m {
                let len = batch.min(m - start);
                let outputs = net.forward(&validation.images.narrow(0, start, len));
                sum += loss(&outputs, &validation.targets.narrow(0, start, len), config)
                    .double_value(&[])
                    * len as f64;
                count += len as f64;
                start += len;
            }
            sum / count.max(1.0)
        });
        let log = DopeEpochLog {
            epoch,
            train_loss: total / batches.max(1.0),
            validation_loss,
            seconds: started.elapsed().as_secs_f64(),
        };
        // Through tracing (visible without a terminal too), above the bar.
        epochs.suspend(|| {
            tracing::info!(
                "epoch {epoch}: train loss {:.5}, validation loss {:.5} ({:.0} s)",
                log.train_loss,
                log.validation_loss,
                log.seconds
            );
        });
        if best.as_ref().is_none_or(|(b, _, _)| validation_loss < *b) {
            let weights = vs
                .variables()
                .into_iter()
                .map(|(name, t)| (name, t.detach().copy()))
                .collect();
            best = Some((validation_loss, epoch, weights));
        }
        history.push(log);
    }
    epochs.finish();
    let Some((validation_loss, best_epoch, weights)) = best else {
        return Err(ModelError::Invalid("no epochs".into()));
    };
    tch::no_grad(|| {
        let mut variables = vs.variables();
        for (name, value) in &weights {
            if let Some(v) = variables.get_mut(name) {
                v.copy_(value);
            }
        }
    });
    let weights_file = "weights.safetensors";
    vs.save(out.join(weights_file))?;
    let doc = format!(
        "DOPE-contract network for {:?} trained on manigraph synthetic images",
        config.object
    );
    let onnx_file = "model.onnx";
    let onnx_path = out.join(onnx_file);
    net.to_onnx(&format!("dope_{}", config.object), &doc)
        .and_then(|m| m.save(&onnx_path))
        .map_err(|e| ModelError::Invalid(e.to_string()))?;
    let parameters = vs.variables().values().map(|t| t.numel() as i64).sum();
    let manifest = DopeManifest {
        format: VISION_MANIFEST_FORMAT.into(),
        object: config.object.clone(),
        dimensions_cm: spec.size.map(|s| s * 100.0),
        input_width: config.width,
        input_height: config.height,
        normalisation:
            "rgb / 255, ImageNet mean (0.485, 0.456, 0.406) and std (0.229, 0.224, 0.225), NCHW"
                .into(),
        outputs: config.network.heads.clone(),
        stride: config.network.stride(),
        network: config.network.clone(),
        training: config.clone(),
        parameters,
        best_epoch,
        validation_loss,
        onnx_file: onnx_file.into(),
        onnx_sha256: sha256_file(&onnx_path)?,
        weights_file: weights_file.into(),
    };
    let manifest_path = out.join("manifest.json");
    let text =
        serde_json::to_string_pretty(&manifest).map_err(|e| ModelError::Invalid(e.to_string()))?;
    std::fs::write(&manifest_path, text).map_err(|e| ModelError::io(&manifest_path, e))?;
    let mut csv = String::from("epoch,train_loss,validation_loss,seconds\n");
    for h in &history {
        csv.push_str(&format!(
            "{},{:.6},{:.6},{:.1}\n",
            h.epoch, h.train_loss, h.validation_loss, h.seconds
        ));
    }
    let csv_path = out.join("training_log.csv");
    std::fs::write(&csv_path, csv).map_err(|e| ModelError::io(&csv_path, e))?;
    let train_losses: Vec<f64> = history.iter().map(|h| h.train_loss).collect();
    let validation_losses: Vec<f64> = history.iter().map(|h| h.validation_loss).collect();
    training_curves(
        &out.join("training_curve.png"),
        &format!("DOPE-contract network, {}", config.object),
        &[
            Series {
                name: "train loss",
                values: &train_losses,
            },
            Series {
                name: "validation loss",
                values: &validation_losses,
            },
        ],
        &[],
    )?;
    Ok((manifest, history))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_symmetric_loss_takes_the_best_labelling() {
        let config = DopeTrainConfig::default();
        let outputs = [
            Tensor::ones([1, 9, 2, 2], (Kind::Float, Device::Cpu)),
            Tensor::ones([1, 16, 2, 2], (Kind::Float, Device::Cpu)),
        ];
        // Labelling 0 is all zeros, labelling 1 is what the network said.
        let targets = Tensor::stack(
            &[
                Tensor::zeros([1, 25, 2, 2], (Kind::Float, Device::Cpu)),
                Tensor::ones([1, 25, 2, 2], (Kind::Float, Device::Cpu)),
            ],
            1,
        );
        let best = loss(&outputs, &targets, &config).double_value(&[]);
        let first_only = loss(&outputs, &targets.narrow(1, 0, 1), &config).double_value(&[]);
        assert!(best.abs() < 1e-9, "{best}");
        // Against zeros: beliefs (1 - 0)^2 x weight 1, affinities 1 x affinity weight.
        assert!(
            (first_only - (1.0 + config.affinity_weight)).abs() < 1e-6,
            "{first_only}"
        );
    }
}

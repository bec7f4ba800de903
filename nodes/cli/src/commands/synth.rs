//! `manigraph synth`: renders scripted demonstrations and writes, per demonstration, a
//! RealSense `.bag` (colour + aligned depth), its ground truth (`.truth.json`) and a preview
//! PNG; plus `index.json` listing them.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use manigraph_synth::{
    ACTIONS, Camera, DemoTruth, RenderedFrame, demonstration, frame_truth, render_frame,
    write_realsense_bag,
};
use plotters::prelude::*;
use rayon::prelude::*;

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
    /// Actions to demonstrate (comma separated MANIAC labels, or `all`).
    #[arg(long, default_value = "all")]
    pub actions: String,
    /// First seed; demonstration k of an action uses seed + k.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Demonstrations per action.
    #[arg(long, default_value_t = 1)]
    pub count: u64,
    #[arg(long, default_value_t = 640)]
    pub width: u32,
    #[arg(long, default_value_t = 480)]
    pub height: u32,
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// SAT margin of the ground-truth touching relation (metres; the builder's default).
    #[arg(long, default_value_t = 0.02)]
    pub touching_margin: f64,
    /// Frames drawn as previews (`<recording>.preview.png` for the first, `.preview_<frame>.png`
    /// for the others; comma separated; default: the middle frame).
    #[arg(long, value_delimiter = ',')]
    pub preview_frames: Vec<usize>,
    /// Ground truth and previews only, no `.bag`.
    #[arg(long)]
    pub no_bag: bool,
    /// Python with pyrealsense2 for the bag writer (default: the project's cached venv).
    #[arg(long)]
    pub python: Option<PathBuf>,
}

fn default_python() -> PathBuf {
    if let Some(path) = std::env::var_os("MANIGRAPH_PYTHON") {
        return path.into();
    }
    let cache = std::env::var_os("MANIGRAPH_CACHE").map_or_else(
        || {
            PathBuf::from(std::env::var_os("HOME").unwrap_or_default())
                .join(".cache")
                .join("manigraph")
        },
        PathBuf::from,
    );
    cache.join("venv").join("bin").join("python")
}

pub(crate) fn selected_actions(list: &str) -> anyhow::Result<Vec<&'static str>> {
    if list == "all" {
        return Ok(ACTIONS.to_vec());
    }
    list.split(',')
        .map(|name| {
            let name = name.trim().replace('_', " ");
            ACTIONS
                .iter()
                .find(|a| **a == name)
                .copied()
                .with_context(|| format!("--actions: unknown action {name:?} (known: {ACTIONS:?})"))
        })
        .collect()
}

/// Colour and false-colour depth of one frame side by side.
fn save_preview(path: &Path, frame: &RenderedFrame) -> anyhow::Result<()> {
    let (w, h) = (frame.width, frame.height);
    let root = BitMapBackend::new(path, (2 * w, h)).into_drawing_area();
    let max_depth = frame.depth_mm.iter().copied().max().unwrap_or(1).max(1);
    for y in 0..h {
        for x in 0..w {
            let i = (y * w + x) as usize;
            let c = &frame.color[i * 3..i * 3 + 3];
            root.draw_pixel((x as i32, y as i32), &RGBColor(c[0], c[1], c[2]))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let d = frame.depth_mm[i];
            let shade = if d == 0 {
                0
            } else {
                (255 - u32::from(d) * 200 / u32::from(max_depth)) as u8
            };
            root.draw_pixel(((w + x) as i32, y as i32), &RGBColor(shade, shade, shade))
                .map_err(|e| anyhow::anyhow!("{e}"))?;
        }
    }
    root.present()
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("writing {}", path.display()))
}

pub fn run_synth(args: &SynthArgs) -> anyhow::Result<()> {
    if args.width == 0 || args.height == 0 || args.fps <= 0.0 || !args.fps.is_finite() {
        bail!("--width, --height and --fps must be positive");
    }
    let actions = selected_actions(&args.actions)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let python = args.python.clone().unwrap_or_else(default_python);
    let camera = Camera::default_for(args.width, args.height);
    let jobs: Vec<(&str, u64)> = actions
        .iter()
        .flat_map(|a| (0..args.count).map(move |k| (*a, args.seed + k)))
        .collect();
    let progress = ProgressBar::new(jobs.len() as u64).with_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} demonstrations {msg} ({elapsed})")
            .context("progress bar template")?,
    );
    let mut index = Vec::new();
    for (action, seed) in jobs {
        let demo = demonstration(action, seed, camera.clone(), args.fps)
            .with_context(|| format!("no script for action {action:?}"))?;
        progress.set_message(demo.recording_id.clone());
        let frames: Vec<RenderedFrame> = (0..demo.frame_count())
            .into_par_iter()
            .map(|i| render_frame(&demo.camera, &demo.entities, &demo.state(i)))
            .collect();
        let mut truth = DemoTruth::new(&demo, args.touching_margin);
        truth.frames = frames
            .iter()
            .enumerate()
            .map(|(i, f)| frame_truth(&demo, i, f, args.touching_margin))
            .collect();
        let stem = args.out.join(&demo.recording_id);
        let truth_path = stem.with_extension("truth.json");
        truth.save(&truth_path)?;
        let previews = if args.preview_frames.is_empty() {
            vec![frames.len() / 2]
        } else {
            args.preview_frames.clone()
        };
        for (k, &frame) in previews.iter().enumerate() {
            let Some(rendered) = frames.get(frame) else {
                bail!(
                    "--preview-frames: {} has {} frames, no frame {frame}",
                    demo.recording_id,
                    frames.len()
                );
            };
            let path = if k == 0 {
                stem.with_extension("preview.png")
            } else {
                stem.with_extension(format!("preview_{frame}.png"))
            };
            save_preview(&path, rendered)?;
        }
        let bag = stem.with_extension("bag");
        if !args.no_bag {
            write_realsense_bag(
                &python,
                &bag,
                &demo.camera,
                demo.fps,
                truth.frames.iter().map(|f| f.stamp_ns).zip(frames.iter()),
            )?;
        }
        index.push(serde_json::json!({
            "recording_id": demo.recording_id,
            "action": demo.action,
            "seed": seed,
            "frames": demo.frame_count(),
            "bag": (!args.no_bag).then(|| bag.file_name().map(|n| n.to_string_lossy().into_owned())),
            "truth": truth_path.file_name().map(|n| n.to_string_lossy().into_owned()),
        }));
        progress.inc(1);
    }
    progress.finish_with_message("done");
    let index_path = args.out.join("index.json");
    std::fs::write(
        &index_path,
        serde_json::to_string_pretty(&serde_json::json!({ "demonstrations": index }))?,
    )
    .with_context(|| format!("writing {}", index_path.display()))?;
    tracing::info!(out = %args.out.display(), "wrote {} demonstrations", index.len());
    Ok(())
}

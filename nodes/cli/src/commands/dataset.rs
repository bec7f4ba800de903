//! `manigraph dataset ...`: statistics and NetworkX export of MANIAC and Bimacs.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand, ValueEnum};
use comfy_table::{Table, presets::UTF8_FULL_CONDENSED};
use indicatif::{ProgressBar, ProgressStyle};
use manigraph_core::Schema;
use manigraph_core::nodelink::to_node_link_string;
use manigraph_core::window::{LabelledSequence, WindowMode, materialise, plan_windows};
use manigraph_datasets::bimacs::{BimacsDataset, BimacsLayout, BimacsVariant, Hand};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_datasets::stats::{BimacsStats, Counts, ManiacStats, WindowOptions};
use serde::Serialize;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum DatasetKind {
    /// MANIAC keyframe graphs (GraphML), fixed training/validation/test folders.
    Maniac,
    /// Bimanual Actions format (original or the ZED variant), per-frame graphs.
    Bimacs,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum WindowModeArg {
    /// Windows inside one demonstration, stride 1 (the default and what online prediction sees).
    DemoBounded,
    /// The thesis's count: one window per graph, running across demonstrations of one action.
    Thesis,
}

impl From<WindowModeArg> for WindowMode {
    fn from(m: WindowModeArg) -> Self {
        match m {
            WindowModeArg::DemoBounded => WindowMode::DemoBounded,
            WindowModeArg::Thesis => WindowMode::ThesisCompatible,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ExportFormat {
    /// NetworkX node-link JSON (`networkx.node_link_graph` reads each file).
    Networkx,
}

/// Where a dataset is and how to read it.
#[derive(Debug, Args)]
pub struct DatasetSource {
    /// Which dataset format the root holds.
    #[arg(long)]
    pub dataset: DatasetKind,
    /// Dataset root (MANIAC: holds training/ validation/ test/; Bimacs: holds the derived-data
    /// and ground-truth folders).
    #[arg(long)]
    pub root: PathBuf,
    /// Bimacs only: force the format variant instead of detecting it from folder names.
    #[arg(long)]
    pub variant: Option<BimacsVariantArg>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum BimacsVariantArg {
    /// KIT's release (millimetres, bare action ids).
    Original,
    /// The ZED recording (metres, [action, object, instance] segments).
    Zed,
}

/// Window options shared by the commands.
#[derive(Debug, Args)]
pub struct WindowArgs {
    /// Graphs per window (consecutive graphs joined by temporal edges).
    #[arg(long)]
    pub window: Option<usize>,
    /// How windows are cut.
    #[arg(long, value_enum, default_value = "demo-bounded")]
    pub window_mode: WindowModeArg,
}

#[derive(Debug, Subcommand)]
pub enum DatasetCommand {
    /// Graphs per split and action (MANIAC) or frames per subject, take, hand and action
    /// (Bimacs), and windows for --window.
    Stats {
        #[command(flatten)]
        source: DatasetSource,
        #[command(flatten)]
        windows: WindowArgs,
        /// Bimacs: count windows after dropping 2 of 3 idle and hold windows.
        #[arg(long)]
        drop_idle_hold: bool,
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Write graphs (or windows) as one JSON file each, plus an index.json.
    Export {
        #[command(flatten)]
        source: DatasetSource,
        #[command(flatten)]
        windows: WindowArgs,
        /// Output format.
        #[arg(long, value_enum, default_value = "networkx")]
        format: ExportFormat,
        /// MANIAC only: export just this split (training, validation, test).
        #[arg(long)]
        split: Option<Split>,
        /// Output folder (created).
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(command: DatasetCommand) -> Result<()> {
    match command {
        DatasetCommand::Stats {
            source,
            windows,
            drop_idle_hold,
            json,
        } => stats(&source, &windows, drop_idle_hold, json),
        DatasetCommand::Export {
            source,
            windows,
            format: ExportFormat::Networkx,
            split,
            out,
        } => export(&source, &windows, split, &out),
    }
}

fn load_maniac(root: &Path) -> Result<ManiacDataset> {
    let started = std::time::Instant::now();
    let ds = ManiacDataset::load(root).context("loading MANIAC")?;
    for warning in ds.demonstrations.iter().flat_map(|d| &d.warnings) {
        tracing::warn!("{warning}");
    }
    tracing::info!(
        demonstrations = ds.demonstrations.len(),
        elapsed_ms = started.elapsed().as_millis() as u64,
        "loaded MANIAC"
    );
    Ok(ds)
}

fn load_bimacs(source: &DatasetSource) -> Result<BimacsDataset> {
    let started = std::time::Instant::now();
    let mut layout = BimacsLayout::detect(&source.root).context("locating the Bimacs folders")?;
    if let Some(v) = source.variant {
        layout.variant = match v {
            BimacsVariantArg::Original => BimacsVariant::Original,
            BimacsVariantArg::Zed => BimacsVariant::Zed,
        };
    }
    let ds = BimacsDataset::load_layout(layout).context("loading Bimacs")?;
    tracing::info!(
        recordings = ds.recordings.len(),
        elapsed_ms = started.elapsed().as_millis() as u64,
        "loaded Bimacs"
    );
    Ok(ds)
}

fn window_options(args: &WindowArgs) -> Result<Option<WindowOptions>> {
    match args.window {
        Some(0) => bail!("--window must be at least 1"),
        Some(size) => Ok(Some(WindowOptions {
            size,
            mode: args.window_mode.into(),
        })),
        None => Ok(None),
    }
}

fn print_json<T: Serialize>(value: &T) -> Result<()> {
    println!("{}", serde_json::to_string_pretty(value)?);
    Ok(())
}

fn counts_table(title_column: &str, columns: &[String], rows: Vec<(String, Vec<usize>)>) -> Table {
    let mut table = Table::new();
    table.load_preset(UTF8_FULL_CONDENSED);
    table.set_header(std::iter::once(title_column.to_owned()).chain(columns.iter().cloned()));
    for (name, values) in rows {
        table.add_row(std::iter::once(name).chain(values.iter().map(usize::to_string)));
    }
    table
}

fn row_of(counts: &Counts, keys: &[String]) -> Vec<usize> {
    keys.iter()
        .map(|k| counts.get(k).copied().unwrap_or(0))
        .collect()
}

fn stats(
    source: &DatasetSource,
    windows: &WindowArgs,
    drop_idle_hold: bool,
    json: bool,
) -> Result<()> {
    let options = window_options(windows)?;
    match source.dataset {
        DatasetKind::Maniac => {
            let ds = load_maniac(&source.root)?;
            let stats = ManiacStats::compute(&ds, options);
            if json {
                return print_json(&stats);
            }
            let actions: Vec<String> = stats.per_action.keys().cloned().collect();
            let mut columns = actions.clone();
            columns.push("total".into());
            let split_rows = |per_action: &indexmap::IndexMap<String, Counts>, totals: &Counts| {
                ["training", "validation", "test", "total"]
                    .iter()
                    .map(|split| {
                        let mut row: Vec<usize> = actions
                            .iter()
                            .map(|a| {
                                per_action
                                    .get(a)
                                    .and_then(|c| c.get(*split))
                                    .copied()
                                    .unwrap_or(0)
                            })
                            .collect();
                        row.push(totals.get(*split).copied().unwrap_or(0));
                        ((*split).to_owned(), row)
                    })
                    .collect::<Vec<_>>()
            };
            println!(
                "MANIAC keyframe graphs ({} demonstrations, {} keyframes dropped for having no edge, at most {} nodes)",
                stats.demonstrations.get("total").copied().unwrap_or(0),
                stats.dropped_keyframes,
                stats.max_nodes
            );
            println!(
                "{}",
                counts_table(
                    "split",
                    &columns,
                    split_rows(&stats.per_action, &stats.graphs)
                )
            );
            if let Some(w) = &stats.windows {
                println!(
                    "\nWindows of {} graphs ({:?}, at most {} nodes per window)",
                    w.size, w.mode, w.max_nodes
                );
                println!(
                    "{}",
                    counts_table("split", &columns, split_rows(&w.per_action, &w.counts))
                );
            }
        }
        DatasetKind::Bimacs => {
            let ds = load_bimacs(source)?;
            let stats = BimacsStats::compute(&ds, options, drop_idle_hold);
            if json {
                return print_json(&stats);
            }
            println!(
                "Bimacs recordings ({:?} variant): {} takes, {} frames",
                stats.variant,
                stats.recordings,
                stats.graphs.get("total").copied().unwrap_or(0)
            );
            let takes: Vec<String> = {
                let mut t: Vec<String> = stats
                    .frames_per_take
                    .values()
                    .flat_map(|c| c.keys().cloned())
                    .collect();
                t.sort_by_key(|k| {
                    k.trim_start_matches("take_")
                        .parse::<u32>()
                        .unwrap_or(u32::MAX)
                });
                t.dedup();
                t
            };
            let mut columns = takes.clone();
            columns.push("total".into());
            let rows = stats
                .frames_per_take
                .iter()
                .map(|(subject, c)| {
                    let mut row = row_of(c, &takes);
                    row.push(c.values().sum());
                    (subject.clone(), row)
                })
                .collect();
            println!(
                "Frames per subject and take\n{}",
                counts_table("subject", &columns, rows)
            );
            let mut hand_columns: Vec<String> = stats
                .per_action
                .values()
                .flat_map(|c| c.keys().cloned())
                .filter(|k| k != "total")
                .collect();
            hand_columns.sort();
            hand_columns.dedup();
            hand_columns.push("total".into());
            let rows = stats
                .per_action
                .iter()
                .map(|(action, c)| (action.clone(), row_of(c, &hand_columns)))
                .collect();
            println!(
                "\nLabelled frames per action, subject and hand (right {}, left {})\n{}",
                stats.labelled.get("right_hand").copied().unwrap_or(0),
                stats.labelled.get("left_hand").copied().unwrap_or(0),
                counts_table("action", &hand_columns, rows)
            );
            if let Some(w) = &stats.windows {
                let keys: Vec<String> = w.counts.keys().cloned().collect();
                println!(
                    "\nWindows of {} graphs ({:?}{})\n{}",
                    w.size,
                    w.mode,
                    if w.drop_idle_hold {
                        ", 2 of 3 idle/hold dropped"
                    } else {
                        ""
                    },
                    counts_table(
                        "windows",
                        &keys,
                        vec![("count".into(), row_of(&w.counts, &keys))]
                    )
                );
            }
        }
    }
    Ok(())
}

/// One exported file, listed in `index.json`.
#[derive(Debug, Serialize)]
struct IndexEntry {
    file: String,
    sequence: String,
    frames: Vec<i64>,
    label: String,
}

#[derive(Debug, Serialize)]
struct ExportIndex {
    format: &'static str,
    schema: Schema,
    window: usize,
    window_mode: WindowMode,
    graphs: Vec<IndexEntry>,
}

/// Writes every window of the sequences under `out/<group>/`.
fn export_sequences(
    schema: &Schema,
    groups: &[(String, Vec<LabelledSequence>)],
    options: WindowOptions,
    out: &Path,
) -> Result<Vec<IndexEntry>> {
    let planned: Vec<_> = groups
        .iter()
        .map(|(_, seqs)| plan_windows(seqs, options.size, options.mode))
        .collect();
    let total: usize = planned.iter().map(Vec::len).sum();
    let progress = ProgressBar::new(total as u64).with_style(
        ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} ({eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    progress.set_message("exporting");
    let mut entries = Vec::with_capacity(total);
    for ((group, sequences), windows) in groups.iter().zip(&planned) {
        for w in windows {
            let graph = materialise(sequences, w, schema.temporal_relation);
            let seq_dir = sequences[w.sequence].id.replace('#', "/");
            let last = graph.last_frame().unwrap_or_default();
            let file = if options.size == 1 {
                format!("{group}/{seq_dir}/frame_{last}.json")
            } else {
                format!("{group}/{seq_dir}/window_{}_{last}.json", w.start)
            };
            let path = out.join(&file);
            if let Some(parent) = path.parent() {
                std::fs::create_dir_all(parent)
                    .with_context(|| format!("creating {}", parent.display()))?;
            }
            let text = to_node_link_string(&graph, Some(w.label), schema)
                .with_context(|| format!("serialising {file}"))?;
            std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
            entries.push(IndexEntry {
                file,
                sequence: graph.sequence.clone(),
                frames: graph.frames.clone(),
                label: schema
                    .actions
                    .name(w.label.into())
                    .unwrap_or("?")
                    .to_owned(),
            });
            progress.inc(1);
        }
    }
    progress.finish_and_clear();
    Ok(entries)
}

fn export(
    source: &DatasetSource,
    windows: &WindowArgs,
    split: Option<Split>,
    out: &Path,
) -> Result<()> {
    let options = window_options(windows)?.unwrap_or(WindowOptions {
        size: 1,
        mode: WindowMode::DemoBounded,
    });
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let (schema, groups) = match source.dataset {
        DatasetKind::Maniac => {
            let ds = load_maniac(&source.root)?;
            let splits: Vec<Split> = split.map_or_else(|| Split::ALL.to_vec(), |s| vec![s]);
            let groups = splits
                .into_iter()
                .map(|s| {
                    let seqs = match options.mode {
                        WindowMode::DemoBounded => ds.sequences(s),
                        WindowMode::ThesisCompatible => ds.thesis_sequences(s),
                    };
                    (s.as_str().to_owned(), seqs)
                })
                .collect::<Vec<_>>();
            (ds.schema, groups)
        }
        DatasetKind::Bimacs => {
            if split.is_some() {
                bail!(
                    "--split applies to MANIAC; Bimacs is split by subject (leave one subject out)"
                );
            }
            let ds = load_bimacs(source)?;
            let seqs = ds
                .recordings
                .iter()
                .flat_map(|r| Hand::BOTH.map(|h| r.sequence(h, &ds.schema)))
                .collect();
            (ds.schema, vec![("bimacs".to_owned(), seqs)])
        }
    };
    let entries = export_sequences(&schema, &groups, options, out)?;
    let count = entries.len();
    let index = ExportIndex {
        format: manigraph_core::nodelink::NODE_LINK_FORMAT,
        schema,
        window: options.size,
        window_mode: options.mode,
        graphs: entries,
    };
    let index_path = out.join("index.json");
    std::fs::write(&index_path, serde_json::to_string_pretty(&index)?)
        .with_context(|| format!("writing {}", index_path.display()))?;
    eprintln!("wrote {count} graphs and {}", index_path.display());
    Ok(())
}

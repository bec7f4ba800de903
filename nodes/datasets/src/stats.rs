//! Counts of graphs, frames and windows per split / subject / action (what
//! `manigraph dataset stats` prints).

use indexmap::IndexMap;
use manigraph_core::window::{WindowMode, plan_windows, thin_labels};
use serde::Serialize;

use crate::bimacs::{BimacsDataset, Hand};
use crate::maniac::{ManiacDataset, Split};

/// Counts keyed by name, in a stable, meaningful order (vocabulary order).
pub type Counts = IndexMap<String, usize>;

/// Which windows to count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub struct WindowOptions {
    pub size: usize,
    pub mode: WindowMode,
}

/// MANIAC: graphs per split and action, and (optionally) windows.
#[derive(Debug, Clone, Serialize)]
pub struct ManiacStats {
    pub dataset: &'static str,
    pub demonstrations: Counts,
    /// `training`, `validation`, `test`, `total`.
    pub graphs: Counts,
    /// action -> split -> graphs (with `total`).
    pub per_action: IndexMap<String, Counts>,
    pub dropped_keyframes: usize,
    pub max_nodes: usize,
    pub demonstrations_with_sec: usize,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub windows: Option<ManiacWindowStats>,
}

#[derive(Debug, Clone, Serialize)]
pub struct ManiacWindowStats {
    pub size: usize,
    pub mode: WindowMode,
    /// `training`, `validation`, `test`, `total`.
    pub counts: Counts,
    pub per_action: IndexMap<String, Counts>,
    /// Largest node count of one window (the decoder's N).
    pub max_nodes: usize,
}

fn split_counts() -> Counts {
    Split::ALL
        .iter()
        .map(|s| (s.as_str().to_owned(), 0))
        .chain([("total".to_owned(), 0)])
        .collect()
}

fn bump(counts: &mut Counts, key: &str, by: usize) {
    *counts.entry(key.to_owned()).or_insert(0) += by;
}

impl ManiacStats {
    pub fn compute(ds: &ManiacDataset, windows: Option<WindowOptions>) -> Self {
        let actions = ds.schema.actions.names();
        let mut per_action: IndexMap<String, Counts> = actions
            .iter()
            .map(|a| (a.clone(), split_counts()))
            .collect();
        let mut graphs = split_counts();
        let mut demonstrations = split_counts();
        for d in &ds.demonstrations {
            let action = &actions[usize::from(d.action)];
            let n = d.keyframes.len();
            for key in [d.split.as_str(), "total"] {
                bump(&mut graphs, key, n);
                bump(&mut demonstrations, key, 1);
                if let Some(c) = per_action.get_mut(action) {
                    bump(c, key, n);
                }
            }
        }
        let windows = windows.map(|opts| {
            let mut counts = split_counts();
            let mut per_action: IndexMap<String, Counts> = actions
                .iter()
                .map(|a| (a.clone(), split_counts()))
                .collect();
            let mut max_nodes = 0;
            for split in Split::ALL {
                let sequences = match opts.mode {
                    WindowMode::DemoBounded => ds.sequences(split),
                    WindowMode::ThesisCompatible => ds.thesis_sequences(split),
                };
                for w in plan_windows(&sequences, opts.size, opts.mode) {
                    let nodes: usize = sequences[w.sequence].graphs[w.start..w.start + w.len]
                        .iter()
                        .map(|g| g.objects.len())
                        .sum();
                    max_nodes = max_nodes.max(nodes);
                    for key in [split.as_str(), "total"] {
                        bump(&mut counts, key, 1);
                        if let Some(c) = per_action.get_mut(&actions[usize::from(w.label)]) {
                            bump(c, key, 1);
                        }
                    }
                }
            }
            ManiacWindowStats {
                size: opts.size,
                mode: opts.mode,
                counts,
                per_action,
                max_nodes,
            }
        });
        Self {
            dataset: "maniac",
            demonstrations,
            graphs,
            per_action,
            dropped_keyframes: ds
                .demonstrations
                .iter()
                .map(|d| d.dropped_keyframes.len())
                .sum(),
            max_nodes: ds
                .demonstrations
                .iter()
                .flat_map(|d| &d.keyframes)
                .map(|g| g.objects.len())
                .max()
                .unwrap_or(0),
            demonstrations_with_sec: ds.demonstrations.iter().filter(|d| d.sec.is_some()).count(),
            windows,
        }
    }
}

/// Bimacs: frames per subject and take, labelled frames per hand and action.
#[derive(Debug, Clone, Serialize)]
pub struct BimacsStats {
    pub dataset: &'static str,
    pub variant: crate::bimacs::BimacsVariant,
    pub recordings: usize,
    /// `subject_<s>` -> frames (with `total`).
    pub graphs: Counts,
    /// `subject_<s>` -> `take_<n>` -> frames.
    pub frames_per_take: IndexMap<String, Counts>,
    /// hand -> labelled frames (frames with `null` or past the last segment are skipped).
    pub labelled: Counts,
    /// action -> `subject_<s>/<hand>` -> labelled frames (with `total`).
    pub per_action: IndexMap<String, Counts>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub windows: Option<BimacsWindowStats>,
}

#[derive(Debug, Clone, Serialize)]
pub struct BimacsWindowStats {
    pub size: usize,
    pub mode: WindowMode,
    /// Whether 2 of 3 idle and hold windows were dropped (Dreher's training balance).
    pub drop_idle_hold: bool,
    /// `subject_<s>/<hand>` -> windows (with `total`).
    pub counts: Counts,
}

impl BimacsStats {
    pub fn compute(
        ds: &BimacsDataset,
        windows: Option<WindowOptions>,
        drop_idle_hold: bool,
    ) -> Self {
        let actions = ds.schema.actions.names();
        let mut graphs = Counts::new();
        let mut frames_per_take: IndexMap<String, Counts> = IndexMap::new();
        let mut labelled: Counts = Hand::BOTH
            .iter()
            .map(|h| (h.as_str().to_owned(), 0))
            .collect();
        let mut per_action: IndexMap<String, Counts> =
            actions.iter().map(|a| (a.clone(), Counts::new())).collect();
        for r in &ds.recordings {
            let subject = format!("subject_{}", r.subject);
            bump(&mut graphs, &subject, r.frames.len());
            bump(
                frames_per_take.entry(subject.clone()).or_default(),
                &format!("take_{}", r.take),
                r.frames.len(),
            );
            for hand in Hand::BOTH {
                for label in r.labels(hand).iter().flatten() {
                    bump(&mut labelled, hand.as_str(), 1);
                    if let Some(c) = per_action.get_mut(&actions[usize::from(*label)]) {
                        bump(c, &format!("{subject}/{}", hand.as_str()), 1);
                        bump(c, "total", 1);
                    }
                }
            }
        }
        let total = graphs.values().sum();
        graphs.insert("total".into(), total);
        let windows = windows.map(|opts| {
            let idle_hold: Vec<u16> = ["idle", "hold"]
                .iter()
                .filter_map(|n| ds.schema.actions.resolve(n).ok())
                .map(|id| id as u16)
                .collect();
            let mut counts = Counts::new();
            for r in &ds.recordings {
                for hand in Hand::BOTH {
                    let seq = [r.sequence(hand, &ds.schema)];
                    let mut planned = plan_windows(&seq, opts.size, opts.mode);
                    if drop_idle_hold {
                        planned = thin_labels(&planned, &idle_hold, 3);
                    }
                    bump(
                        &mut counts,
                        &format!("subject_{}/{}", r.subject, hand.as_str()),
                        planned.len(),
                    );
                }
            }
            let total = counts.values().sum();
            counts.insert("total".into(), total);
            BimacsWindowStats {
                size: opts.size,
                mode: opts.mode,
                drop_idle_hold,
                counts,
            }
        });
        Self {
            dataset: "bimacs",
            variant: ds.layout.variant,
            recordings: ds.recordings.len(),
            graphs,
            frames_per_take,
            labelled,
            per_action,
            windows,
        }
    }
}

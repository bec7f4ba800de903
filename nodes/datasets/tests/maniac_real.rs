//! The MANIAC loader on the real shared data: the README's counts, exactly.

use std::sync::OnceLock;

use manigraph_core::nodelink::{from_node_link_str, to_node_link_string};
use manigraph_core::settings::maniac_dir;
use manigraph_core::window::{WindowMode, materialise, plan_windows};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_datasets::stats::{ManiacStats, WindowOptions};

fn dataset() -> &'static ManiacDataset {
    static DS: OnceLock<ManiacDataset> = OnceLock::new();
    DS.get_or_init(|| {
        ManiacDataset::load(&maniac_dir()).unwrap_or_else(|e| {
            panic!(
                "MANIAC must load from {} (set MANIGRAPH_SHARED): {e}",
                maniac_dir().display()
            )
        })
    })
}

/// The table of ../shared/datasets/maniac/README.md.
const README_COUNTS: [(&str, [usize; 8], usize); 3] = [
    ("training", [201, 278, 135, 90, 140, 332, 145, 160], 1481),
    ("validation", [79, 138, 33, 24, 20, 57, 40, 38], 429),
    ("test", [92, 68, 49, 23, 18, 67, 22, 16], 355),
];

#[test]
fn reproduces_the_readme_counts_per_split_and_action() {
    let stats = ManiacStats::compute(dataset(), None);
    assert_eq!(stats.graphs["total"], 2265);
    let actions: Vec<&String> = stats.per_action.keys().collect();
    assert_eq!(actions.len(), 8);
    for (split, per_action, total) in README_COUNTS {
        assert_eq!(stats.graphs[split], total, "{split}");
        for (action, expected) in actions.iter().zip(per_action) {
            assert_eq!(
                stats.per_action[*action][split], expected,
                "{split} {action}"
            );
        }
    }
    assert_eq!(stats.demonstrations["total"], 120);
    assert_eq!(stats.max_nodes, 13);
}

#[test]
fn drops_the_seven_keyframes_left_without_edges() {
    let ds = dataset();
    let dropped: Vec<(Split, &str, usize)> = ds
        .demonstrations
        .iter()
        .filter(|d| !d.dropped_keyframes.is_empty())
        .map(|d| (d.split, d.name.as_str(), d.dropped_keyframes.len()))
        .collect();
    let total: usize = dropped.iter().map(|d| d.2).sum();
    assert_eq!(total, 7, "{dropped:?}");
    assert!(dropped.iter().all(|d| d.0 == Split::Training));
    let pushing: usize = dropped
        .iter()
        .filter(|d| d.1.starts_with("Pushing"))
        .map(|d| d.2)
        .sum();
    assert_eq!(pushing, 6);
}

#[test]
fn every_keyframe_is_a_valid_symmetric_graph_without_null_nodes() {
    let ds = dataset();
    let null = ds.schema.objects.resolve("null").expect("null class") as u16;
    for d in &ds.demonstrations {
        for g in &d.keyframes {
            g.validate(Some(&ds.schema)).expect("valid graph");
            assert!(!g.relations.is_empty());
            assert!(
                g.objects
                    .iter()
                    .all(|o| o.class != null && o.position.is_some())
            );
            for r in &g.relations {
                assert!(
                    g.relations.iter().any(|b| b.source == r.target
                        && b.target == r.source
                        && b.types == r.types),
                    "{}: edge {r:?} has no reverse",
                    d.name
                );
            }
        }
    }
}

#[test]
fn parses_every_sec_file() {
    let ds = dataset();
    let with_sec: Vec<_> = ds
        .demonstrations
        .iter()
        .filter_map(|d| d.sec.as_ref())
        .collect();
    assert_eq!(with_sec.len(), 71);
    assert!(
        with_sec
            .iter()
            .all(|s| s.columns() > 0 && !s.rows.is_empty())
    );
}

#[test]
fn window_counts_follow_the_two_modes() {
    let ds = dataset();
    for split in Split::ALL {
        let seqs = ds.sequences(split);
        for w in [1, 2, 4] {
            let expected: usize = seqs
                .iter()
                .map(|s| s.graphs.len().saturating_sub(w - 1))
                .sum();
            let windows = plan_windows(&seqs, w, WindowMode::DemoBounded);
            assert_eq!(windows.len(), expected, "{split} W={w}");
            assert!(windows.iter().all(|x| x.len == w));
        }
    }
    // Thesis-compatible: one window per graph, 2,265 in all, whatever the size.
    for w in [1, 2, 4] {
        let opts = WindowOptions {
            size: w,
            mode: WindowMode::ThesisCompatible,
        };
        let stats = ManiacStats::compute(ds, Some(opts));
        assert_eq!(
            stats.windows.expect("windows").counts["total"],
            2265,
            "W={w}"
        );
    }
    let opts = WindowOptions {
        size: 4,
        mode: WindowMode::DemoBounded,
    };
    let w4 = ManiacStats::compute(ds, Some(opts))
        .windows
        .expect("windows");
    // The decoder sizes of the thesis (13 / 26 / 52 nodes) are reached by demo-bounded
    // windows too; W=4 leaves 3 graphs per demonstration without a full window (one
    // training demonstration has only 2 keyframes left, hence 1481 - 240 + 1).
    assert_eq!(w4.max_nodes, 52);
    assert_eq!(
        [
            w4.counts["training"],
            w4.counts["validation"],
            w4.counts["test"]
        ],
        [1242, 357, 307]
    );
}

#[test]
fn every_keyframe_and_window_round_trips_through_node_link_json() {
    let ds = dataset();
    for d in &ds.demonstrations {
        for g in &d.keyframes {
            let text = to_node_link_string(g, Some(d.action), &ds.schema).expect("write");
            let back = from_node_link_str(&text, &ds.schema).expect("read");
            assert_eq!(&back.graph, g, "{} frame {:?}", d.name, g.frames);
            assert_eq!(back.label, Some(d.action));
        }
    }
    let seqs = ds.sequences(Split::Test);
    for w in plan_windows(&seqs, 4, WindowMode::DemoBounded) {
        let g = materialise(&seqs, &w, ds.schema.temporal_relation);
        let text = to_node_link_string(&g, Some(w.label), &ds.schema).expect("write");
        assert_eq!(
            from_node_link_str(&text, &ds.schema).expect("read").graph,
            g
        );
    }
}

#[test]
fn windows_link_the_same_segment_in_consecutive_keyframes() {
    let ds = dataset();
    let seqs = ds.sequences(Split::Validation);
    let temporal = ds.schema.temporal_relation;
    for w in plan_windows(&seqs, 2, WindowMode::DemoBounded)
        .into_iter()
        .take(50)
    {
        let g = materialise(&seqs, &w, temporal);
        let first = &seqs[w.sequence].graphs[w.start];
        let second = &seqs[w.sequence].graphs[w.start + 1];
        let shared = first
            .objects
            .iter()
            .filter(|o| second.objects.iter().any(|p| p.instance == o.instance))
            .count();
        let temporal_edges: Vec<_> = g
            .relations
            .iter()
            .filter(|r| r.types.contains(temporal))
            .collect();
        assert_eq!(temporal_edges.len(), 2 * shared);
        for r in temporal_edges {
            let (a, b) = (&g.objects[r.source], &g.objects[r.target]);
            assert_eq!(a.instance, b.instance);
            assert_eq!(a.class, b.class);
            assert_eq!(a.step.abs_diff(b.step), 1);
        }
    }
}

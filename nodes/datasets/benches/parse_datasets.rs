//! How long parsing the shared datasets takes (and windowing + featurising MANIAC).
//! Run: `cargo bench -p manigraph-datasets --bench parse_datasets`

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use manigraph_core::features::collate;
use manigraph_core::settings::{bimacs_zed_dir, maniac_dir};
use manigraph_core::window::{WindowMode, materialise, plan_windows};
use manigraph_datasets::bimacs::BimacsDataset;
use manigraph_datasets::maniac::{ManiacDataset, Split};

fn parse(c: &mut Criterion) {
    let mut group = c.benchmark_group("parse");
    group.sample_size(20);
    group.bench_function("maniac_all_120_graphml", |b| {
        b.iter(|| black_box(ManiacDataset::load(&maniac_dir()).expect("MANIAC loads")))
    });
    group.sample_size(10);
    group.bench_function("bimacs_zed_all_20_takes", |b| {
        b.iter(|| black_box(BimacsDataset::load(&bimacs_zed_dir()).expect("Bimacs loads")))
    });
    group.finish();
}

fn windows(c: &mut Criterion) {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let sequences = ds.sequences(Split::Training);
    let planned = plan_windows(&sequences, 4, WindowMode::DemoBounded);
    c.bench_function("maniac_training_windows4_materialise_and_featurise", |b| {
        b.iter(|| {
            let graphs: Vec<_> = planned
                .iter()
                .map(|w| {
                    (
                        materialise(&sequences, w, ds.schema.temporal_relation),
                        Some(w.label),
                    )
                })
                .collect();
            let refs: Vec<_> = graphs.iter().map(|(g, l)| (g, *l)).collect();
            black_box(collate(&refs, &ds.schema))
        })
    });
}

criterion_group!(benches, parse, windows);
criterion_main!(benches);

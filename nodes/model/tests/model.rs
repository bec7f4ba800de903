//! The network on real MANIAC windows: it learns, the speed-up is exact, save/load is exact.

use manigraph_core::settings::maniac_dir;
use manigraph_core::window::{WindowMode, materialise, plan_windows};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_model::batch::Batch;
use manigraph_model::config::{ActionHead, ModelConfig, Objective, Reconstruction, TrainConfig};
use manigraph_model::loss::total_loss;
use manigraph_model::manifest::{MANIFEST_FORMAT, Manifest, TrainedModel};
use manigraph_model::network::{NetworkShape, SceneGraphNet};
use manigraph_model::tch::nn::{self, OptimizerConfig};
use manigraph_model::tch::{Device, Kind, Tensor};

fn windows(
    size: usize,
    count: usize,
) -> (
    manigraph_core::Schema,
    Vec<(manigraph_core::SceneGraph, u16)>,
) {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let seqs = ds.sequences(Split::Training);
    let planned = plan_windows(&seqs, size, WindowMode::DemoBounded);
    // Spread the picks over the whole split so every action is present.
    let step = (planned.len() / count).max(1);
    let picked = planned
        .iter()
        .step_by(step)
        .take(count)
        .map(|w| (materialise(&seqs, w, ds.schema.temporal_relation), w.label))
        .collect();
    (ds.schema, picked)
}

fn shape(schema: &manigraph_core::Schema, max_nodes: i64) -> NetworkShape {
    NetworkShape {
        num_classes: schema.objects.len() as i64,
        num_relations: schema.relations.len() as i64,
        num_actions: schema.actions.len() as i64,
        max_nodes,
        window: 4,
    }
}

fn variants() -> Vec<(ModelConfig, Objective)> {
    let thesis_e2e = ModelConfig {
        reconstruction: Reconstruction::ThesisAdjacency,
        latent: 16,
        ..Default::default()
    };
    let ours = ModelConfig {
        head: ActionHead::TemporalGru,
        reconstruction: Reconstruction::Slots,
        latent: 16,
        head_dropout: 0.0,
        ..Default::default()
    };
    vec![
        (ModelConfig::default(), Objective::Action),
        (thesis_e2e, Objective::EndToEnd),
        (ours, Objective::EndToEnd),
    ]
}

#[test]
fn a_few_training_steps_reduce_the_loss() {
    manigraph_model::tch::manual_seed(7);
    let (schema, data) = windows(2, 32);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    for (model, objective) in variants() {
        let batch = Batch::new(&refs, &schema, 26);
        let vs = nn::VarStore::new(Device::Cpu);
        let net =
            SceneGraphNet::new(&vs.root(), &model, shape(&schema, 26), true).expect("network");
        let config = TrainConfig {
            objective,
            model: model.clone(),
            kl_weight: 0.01,
            ..Default::default()
        };
        let mut opt = nn::Adam::default().build(&vs, 0.005).expect("optimizer");
        let mut losses = Vec::new();
        // 80 steps: torch's generator is shared by the tests running in parallel, so the
        // initialisation differs from run to run; 40 steps were sometimes not enough.
        for _ in 0..80 {
            let out = net.forward_t(&batch, true);
            let (loss, parts) = total_loss(&out, &batch, &config, None);
            opt.zero_grad();
            loss.backward();
            opt.step();
            losses.push(parts.total);
        }
        let (first, last) = (losses[0], losses[losses.len() - 1]);
        assert!(
            last.is_finite() && last < 0.7 * first,
            "{:?} {objective:?}: loss {first} -> {last}",
            model.head
        );
    }
}

#[test]
fn distinct_edge_type_speedup_equals_the_per_edge_path() {
    manigraph_model::tch::manual_seed(3);
    let (schema, data) = windows(4, 16);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 52);
    // MANIAC edges are one-hot over 3 relation types.
    assert!(batch.unique_edge_attr.size()[0] <= 3);
    assert!(batch.num_edges > 100 * batch.unique_edge_attr.size()[0]);
    for (model, _) in variants() {
        let vs = nn::VarStore::new(Device::Cpu);
        let net =
            SceneGraphNet::new(&vs.root(), &model, shape(&schema, 52), true).expect("network");
        let fast = net.forward_with(&batch, false, true);
        let slow = net.forward_with(&batch, false, false);
        let pairs = [
            (fast.action_logits, slow.action_logits),
            (fast.mu, slow.mu),
            (fast.adjacency_logits, slow.adjacency_logits),
            (fast.relation_logits, slow.relation_logits),
        ];
        for (a, b) in pairs.into_iter().filter_map(|(a, b)| a.zip(b)) {
            let diff = (&a - &b).abs().max().double_value(&[]);
            let scale = b.abs().max().double_value(&[]).max(1.0);
            assert!(
                diff <= 1e-5 * scale,
                "{:?}: max difference {diff}",
                model.head
            );
        }
        // Gradients agree as well (the speed-up is used in training).
        let grad = |speedup: bool| {
            for mut v in vs.trainable_variables() {
                v.zero_grad();
            }
            // Eval mode: no dropout or sampling, so both paths see the same function.
            let out = net.forward_with(&batch, false, speedup);
            let loss = out
                .action_logits
                .expect("head")
                .pow_tensor_scalar(2)
                .sum(Kind::Float);
            loss.backward();
            vs.trainable_variables()
                .iter()
                .map(|v| v.grad())
                .filter(|g| g.defined())
                .map(|g| g.abs().sum(Kind::Float).double_value(&[]))
                .sum::<f64>()
        };
        let (g_fast, g_slow) = (grad(true), grad(false));
        assert!(
            (g_fast - g_slow).abs() <= 1e-4 * g_slow.max(1.0),
            "gradients {g_fast} vs {g_slow}"
        );
    }
}

#[test]
fn save_then_load_gives_identical_outputs() {
    manigraph_model::tch::manual_seed(5);
    let (schema, data) = windows(2, 8);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 26);
    let (model, objective) = variants().remove(2);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = SceneGraphNet::new(&vs.root(), &model, shape(&schema, 26), true).expect("network");
    let before = net.forward_t(&batch, false);
    let training = TrainConfig {
        objective,
        model: model.clone(),
        window: 2,
        ..Default::default()
    };
    let manifest = Manifest {
        format: MANIFEST_FORMAT.into(),
        model_id: "test".into(),
        labels: schema.actions.names().to_vec(),
        schema: schema.clone(),
        window: 2,
        window_mode: WindowMode::DemoBounded,
        feature_schema_version: manigraph_core::features::FEATURE_SCHEMA_VERSION,
        objective,
        shape: net.shape,
        model,
        training,
        parameters: 0,
        best_epoch: 0,
        validation: serde_json::json!({}),
        weights_file: String::new(),
        weights_sha256: String::new(),
    };
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut trained = TrainedModel { vs, net, manifest };
    trained.save(tmp.path()).expect("save");
    let loaded = TrainedModel::load(tmp.path()).expect("load");
    let after = loaded.net.forward_t(&batch, false);
    let same = |a: &Option<Tensor>, b: &Option<Tensor>| {
        let (a, b) = (a.as_ref().expect("output"), b.as_ref().expect("output"));
        (a - b).abs().max().double_value(&[]) == 0.0
    };
    assert!(same(&before.action_logits, &after.action_logits));
    assert!(same(&before.adjacency_logits, &after.adjacency_logits));
    assert!(same(&before.slot_class_logits, &after.slot_class_logits));

    // A corrupted weights file is refused by its checksum.
    let weights = tmp.path().join("weights.safetensors");
    let mut bytes = std::fs::read(&weights).expect("read");
    let last = bytes.len() - 1;
    bytes[last] ^= 0xff;
    std::fs::write(&weights, bytes).expect("write");
    let err = TrainedModel::load(tmp.path())
        .err()
        .expect("checksum mismatch")
        .to_string();
    assert!(err.contains("sha256"), "{err}");
}

#[test]
fn every_shipped_config_parses() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut files = Vec::new();
    let mut dirs = vec![root];
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display())) {
            let path = entry.expect("entry").path();
            if path.is_dir() {
                dirs.push(path);
            } else if path.extension().is_some_and(|e| e == "yaml") {
                files.push(path);
            }
        }
    }
    assert!(files.len() >= 5, "{files:?}");
    for f in files {
        // configs/vision/ holds perception-network runs, the rest graph-network runs.
        if f.parent()
            .and_then(|p| p.file_name())
            .is_some_and(|n| n == "vision")
        {
            // hand_*.yaml train the hand keypoint network, the others DOPE networks.
            if f.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("hand_"))
            {
                manigraph_model::vision_train::HandTrainConfig::from_yaml_file(&f)
                    .unwrap_or_else(|e| panic!("{e}"));
            } else {
                manigraph_model::vision_train::DopeTrainConfig::from_yaml_file(&f)
                    .unwrap_or_else(|e| panic!("{e}"));
            }
        } else {
            TrainConfig::from_yaml_file(&f).unwrap_or_else(|e| panic!("{e}"));
        }
    }
}

/// Max |a - b| between the tch and the plain-Rust probabilities of each window.
fn cpu_vs_tch(
    net: &SceneGraphNet,
    schema: &manigraph_core::Schema,
    windows: &[&manigraph_core::SceneGraph],
) -> f32 {
    let cpu = manigraph_model::cpu::CpuActionModel::new(net, schema).expect("action head");
    let mut worst = 0.0f32;
    for w in windows {
        let batch = net.batch(&[(*w, None)], schema);
        let tch_probs: Vec<f32> =
            Vec::try_from(net.predict_proba(&batch).expect("head").flatten(0, -1)).expect("floats");
        let cpu_probs = cpu.predict_proba(w, schema);
        assert_eq!(tch_probs.len(), cpu_probs.len());
        for (a, b) in tch_probs.iter().zip(&cpu_probs) {
            worst = worst.max((a - b).abs());
        }
    }
    worst
}

#[test]
fn plain_rust_inference_equals_the_tch_forward() {
    manigraph_model::tch::manual_seed(11);
    let ours_extras = ModelConfig {
        head: ActionHead::TemporalGru,
        readout: manigraph_model::config::Readout::MeanMax,
        step_features: true,
        message_free_relations: vec!["noconnection".into()],
        unknown_unseen_classes: true,
        share_edge_network: true,
        ..Default::default()
    };
    let configs = [
        ModelConfig::default(), // the thesis network: LSTM over chunks
        ModelConfig {
            head: ActionHead::TemporalGru,
            share_edge_network: false,
            ..Default::default()
        },
        ours_extras,
    ];
    for size in [1, 4] {
        let (schema, data) = windows(size, 24);
        let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
        let graphs: Vec<_> = data.iter().map(|(g, _)| g).collect();
        for model in &configs {
            let vs = nn::VarStore::new(Device::Cpu);
            let mut net = SceneGraphNet::new(
                &vs.root(),
                model,
                NetworkShape {
                    window: 4,
                    ..shape(&schema, 0)
                },
                true,
            )
            .expect("network");
            let mut known = vec![true; schema.objects.len()];
            known[3] = false;
            net.set_known_classes(&known);
            // A few training passes give batch norm real running statistics.
            let batch = net.batch(&refs, &schema);
            for _ in 0..5 {
                let _ = net.forward_t(&batch, true);
            }
            let worst = cpu_vs_tch(&net, &schema, &graphs);
            assert!(
                worst < 1e-5,
                "{:?} W={size}: max difference {worst}",
                model.head
            );
        }
    }
}

#[test]
fn plain_rust_inference_equals_tch_for_the_committed_model() {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/maniac-ours-action-w4");
    let model = TrainedModel::load(&dir).expect("committed model");
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let seqs = ds.sequences(Split::Test);
    let windows: Vec<_> = plan_windows(&seqs, 4, WindowMode::DemoBounded)
        .iter()
        .map(|w| materialise(&seqs, w, ds.schema.temporal_relation))
        .collect();
    let refs: Vec<_> = windows.iter().collect();
    let worst = cpu_vs_tch(&model.net, &model.manifest.schema, &refs);
    assert!(
        worst < 1e-5,
        "max difference {worst} over {} windows",
        refs.len()
    );
}

//! The network on real MANIAC windows: it learns, the speed-up is exact, save/load is exact.

use manigraph_core::settings::maniac_dir;
use manigraph_core::window::{WindowMode, materialise, plan_windows};
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_model::batch::Batch;
use manigraph_model::config::{ActionHead, ModelConfig, Objective, Reconstruction, TrainConfig};
use manigraph_model::loss::{ActionWeights, total_loss, total_loss_mixed};
use manigraph_model::manifest::{MANIFEST_FORMAT, Manifest, TrainedModel, copy_variables};
use manigraph_model::mixup::Mixup;
use manigraph_model::network::{NetworkShape, SceneGraphNet};
use manigraph_model::tch::nn::{self, OptimizerConfig};
use manigraph_model::tch::{Device, Kind, Tensor};

/// Seeds torch's one global generator and holds it for the caller's test: the tests of this
/// file run in parallel threads, and without the lock each one's initialisation would depend
/// on how the others interleave (a test could pass or fail from run to run).
fn seeded_torch(seed: i64) -> std::sync::MutexGuard<'static, ()> {
    static TORCH: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let guard = TORCH
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner);
    manigraph_model::tch::manual_seed(seed);
    guard
}

/// The first `count` training windows of `size` keyframes that `keep` accepts.
fn training_windows_where(
    size: usize,
    count: usize,
    keep: impl Fn(&manigraph_core::SceneGraph, &manigraph_core::Schema) -> bool,
) -> Vec<(manigraph_core::SceneGraph, u16)> {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let seqs = ds.sequences(Split::Training);
    plan_windows(&seqs, size, WindowMode::DemoBounded)
        .iter()
        .map(|w| (materialise(&seqs, w, ds.schema.temporal_relation), w.label))
        .filter(|(g, _)| keep(g, &ds.schema))
        .take(count)
        .collect()
}

/// Windows where an object that came into view after its demonstration began touches a
/// held object (rare: an uncover's lift).
fn a_new_object_beside_held(
    g: &manigraph_core::SceneGraph,
    schema: &manigraph_core::Schema,
) -> bool {
    use manigraph_core::features::{beside_held_instances, seen_for_bucket};
    g.objects
        .iter()
        .zip(beside_held_instances(g, schema))
        .any(|(o, beside)| beside && seen_for_bucket(o.seen_for) < 6)
}

/// Windows where an object goes out of view touching a held one (`vanishes_beside_held`;
/// MANIAC's hiding demonstrations).
fn an_object_vanishing_beside_held(
    g: &manigraph_core::SceneGraph,
    schema: &manigraph_core::Schema,
) -> bool {
    manigraph_core::features::vanishes_beside_held(g, schema).contains(&true)
}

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
    let ours_counts = ModelConfig {
        reconstruction: Reconstruction::CountSlots,
        canonical_slots: true,
        step_features: true,
        vae_skip: true,
        initial_logvar: Some(-6.0),
        set_latent: 8,
        readout: manigraph_model::config::Readout::MeanSum,
        ..ours.clone()
    };
    let ours_histogram = ModelConfig {
        histogram_code: true,
        set_latent: 0,
        readout: manigraph_model::config::Readout::Mean,
        ..ours_counts.clone()
    };
    let ours_step_codes = ModelConfig {
        step_codes: true,
        ..ours_histogram.clone()
    };
    let ours_product_pairs = ModelConfig {
        product_pairs: true,
        ..ours_histogram.clone()
    };
    let ours_node_codes = ModelConfig {
        node_codes: 4,
        ..ours_histogram.clone()
    };
    vec![
        (ModelConfig::default(), Objective::Action),
        (thesis_e2e, Objective::EndToEnd),
        (ours, Objective::EndToEnd),
        (ours_counts, Objective::EndToEnd),
        (ours_histogram, Objective::EndToEnd),
        (ours_step_codes, Objective::EndToEnd),
        (ours_product_pairs, Objective::EndToEnd),
        (ours_node_codes, Objective::EndToEnd),
        // Last: the residual convolutions between the two.
        (
            ModelConfig {
                head: ActionHead::TemporalGru,
                extra_convolutions: 2,
                ..Default::default()
            },
            Objective::Action,
        ),
    ]
}

#[test]
fn count_slots_lay_out_the_canonical_targets() {
    let (schema, data) = windows(4, 12);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let n = 60;
    let batch = manigraph_model::batch::Batch::new(&refs, &schema, n).with_canonical_slots();
    let classes = schema.objects.len() as i64;
    let counts = batch.step_class_counts(4);
    let layout = manigraph_model::batch::SlotLayout::from_counts(&counts, 4, classes, n);
    let target: Vec<i64> = Vec::try_from(batch.slot_class_target().flatten(0, -1)).expect("ids");
    assert_eq!(layout.class, target);
    let filled: f32 = layout.filled.iter().sum();
    assert_eq!(filled as i64, batch.graph_sizes.iter().sum::<i64>());
    // Hand-made: one graph, 2 steps x 3 classes, counts [[2, 0, 1], [0, 1, 0]], 5 slots.
    let small = manigraph_model::batch::SlotLayout::from_counts(&[2, 0, 1, 0, 1, 0], 2, 3, 5);
    assert_eq!(small.class, vec![0, 0, 2, 1, 3]);
    assert_eq!(small.step, vec![0, 0, 0, 1, 0]);
    assert_eq!(small.rank, vec![0, 1, 0, 0, 0]);
    assert_eq!(small.filled, vec![1.0, 1.0, 1.0, 1.0, 0.0]);
    // More nodes than slots: the layout stops at the last slot.
    let cut = manigraph_model::batch::SlotLayout::from_counts(&[3, 2], 1, 2, 4);
    assert_eq!(cut.class, vec![0, 0, 0, 1]);
}

#[test]
fn a_few_training_steps_reduce_the_loss() {
    let _torch = seeded_torch(7);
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
        // 80 steps (40 were not always enough before the generator was held per test).
        for _ in 0..80 {
            let out = net.forward_t(&batch, true);
            let (loss, parts) = total_loss(&out, &batch, &config, &ActionWeights::default());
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

/// The mixed pass's action head reads `share` of each window and `1 - share` of its
/// partner's: with share 1 it is the plain pass, with share 0 each window's logits are its
/// partner's plain logits (dropout off, so both passes are deterministic).
#[test]
fn a_mixed_pass_reads_the_share_of_each_window_and_the_rest_of_its_partners() {
    let _torch = seeded_torch(11);
    let (schema, data) = windows(4, 12);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 52);
    let partner: Vec<i64> = (0..12).map(|i| (i * 5 + 3) % 12).collect();
    let readouts = [
        manigraph_model::config::Readout::Mean,
        manigraph_model::config::Readout::MeanMax,
    ];
    for (head, readout) in [
        (ActionHead::ThesisLstm, readouts[0]),
        (ActionHead::TemporalGru, readouts[0]),
        (ActionHead::TemporalGru, readouts[1]),
    ] {
        let model = ModelConfig {
            head,
            readout,
            head_dropout: 0.0,
            conv_dropout: 0.0,
            ..Default::default()
        };
        let vs = nn::VarStore::new(Device::Cpu);
        let net =
            SceneGraphNet::new(&vs.root(), &model, shape(&schema, 52), true).expect("network");
        let logits = |out: manigraph_model::network::Forward| out.action_logits.expect("a head");
        let plain = logits(net.forward_t(&batch, true));
        for share in [1.0, 0.0] {
            let mixup = Mixup {
                share,
                partner: Tensor::from_slice(&partner),
            };
            let mixed = logits(net.forward_mixed(&batch, &mixup));
            let expected = if share == 1.0 {
                plain.shallow_clone()
            } else {
                plain.index_select(0, &mixup.partner)
            };
            let gap = (mixed - expected).abs().max().double_value(&[]);
            assert!(gap < 1e-5, "{head:?} {readout:?} share {share}: gap {gap}");
        }
        // A half mix is neither window alone.
        let half = Mixup {
            share: 0.5,
            partner: Tensor::from_slice(&partner),
        };
        let gap = (logits(net.forward_mixed(&batch, &half)) - &plain)
            .abs()
            .max()
            .double_value(&[]);
        assert!(
            gap > 1e-3,
            "{head:?}: a half mix left the logits as they were"
        );
    }
}

/// A batch of `count` labelled W = 4 windows and a GRU-head action network without head
/// dropout (its config and variables beside it), for the loss tests.
fn gru_action_net(count: usize) -> (Batch, ModelConfig, nn::VarStore, SceneGraphNet) {
    let (schema, data) = windows(4, count);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 52);
    let model = ModelConfig {
        head: ActionHead::TemporalGru,
        head_dropout: 0.0,
        ..Default::default()
    };
    let vs = nn::VarStore::new(Device::Cpu);
    let net = SceneGraphNet::new(&vs.root(), &model, shape(&schema, 52), true).expect("network");
    (batch, model, vs, net)
}

/// Action-only training of `model`, every other setting at its default.
fn action_training(model: ModelConfig) -> TrainConfig {
    TrainConfig {
        objective: Objective::Action,
        model,
        ..Default::default()
    }
}

/// The mixed loss is the share of the cross-entropy with each window's label plus the rest
/// of that with its partner's, and a few mixed training steps still bring it down.
#[test]
fn mixed_training_steps_reduce_the_mixed_loss() {
    let _torch = seeded_torch(13);
    let (batch, model, vs, net) = gru_action_net(32);
    let config = TrainConfig {
        mixup_alpha: 0.4,
        ..action_training(model)
    };
    // By hand on one pass: share 0.3 with a rotation of the batch.
    let mixup = Mixup {
        share: 0.3,
        partner: Tensor::from_slice(&(0..32).map(|i| (i + 1) % 32).collect::<Vec<i64>>()),
    };
    let out = net.forward_mixed(&batch, &mixup);
    let (loss, _) = total_loss_mixed(
        &out,
        &batch,
        &config,
        &ActionWeights::default(),
        Some(&mixup),
    );
    let logits = out.action_logits.as_ref().expect("a head");
    let ce = |labels: &Tensor| {
        logits.cross_entropy_loss::<Tensor>(
            labels,
            None,
            manigraph_model::tch::Reduction::Mean,
            -1,
            0.0,
        )
    };
    let by_hand = ce(&batch.y) * 0.3 + ce(&batch.y.index_select(0, &mixup.partner)) * 0.7;
    let gap = (loss.double_value(&[]) - by_hand.double_value(&[])).abs();
    assert!(gap < 1e-6, "mixed loss off the hand-computed one by {gap}");

    let mut rng = manigraph_model::train::SplitMix64::new(5);
    let mut opt = nn::Adam::default().build(&vs, 0.005).expect("optimizer");
    let mut losses = Vec::new();
    for _ in 0..80 {
        let mixup = Mixup::draw(config.mixup_alpha, 32, &mut rng);
        let out = net.forward_mixed(&batch, &mixup);
        let (loss, _) = total_loss_mixed(
            &out,
            &batch,
            &config,
            &ActionWeights::default(),
            Some(&mixup),
        );
        opt.zero_grad();
        loss.backward();
        opt.step();
        losses.push(loss.double_value(&[]));
    }
    // Each step's share differs, so compare the means of the first and last ten steps.
    let mean = |xs: &[f64]| xs.iter().sum::<f64>() / xs.len() as f64;
    let (first, last) = (mean(&losses[..10]), mean(&losses[70..]));
    assert!(
        last.is_finite() && last < 0.8 * first,
        "mixed loss {first} -> {last}"
    );
}

/// Window weights make the action term the weighted mean of the windows' cross-entropies:
/// equal weights give torch's mean, and a weight of 0 leaves a window out.
#[test]
fn window_weights_give_the_weighted_mean_of_the_cross_entropies() {
    let _torch = seeded_torch(17);
    let (batch, model, _vs, net) = gru_action_net(8);
    let config = TrainConfig {
        label_smoothing: 0.1,
        ..action_training(model)
    };
    let out = net.forward_t(&batch, false);
    let loss_with = |windows: Option<Vec<f32>>| {
        let weights = ActionWeights {
            classes: None,
            windows: windows.map(|w| Tensor::from_slice(&w)),
        };
        total_loss(&out, &batch, &config, &weights)
            .0
            .double_value(&[])
    };
    let plain = loss_with(None);
    let even = loss_with(Some(vec![2.5; 8]));
    assert!((plain - even).abs() < 1e-6, "{plain} against {even}");
    // Only windows 0 and 1, weighted 3 to 1.
    let logits = out.action_logits.as_ref().expect("a head");
    let per_window = logits.cross_entropy_loss::<Tensor>(
        &batch.y,
        None,
        manigraph_model::tch::Reduction::None,
        -1,
        0.1,
    );
    let by_hand = (3.0 * per_window.double_value(&[0]) + per_window.double_value(&[1])) / 4.0;
    let two = loss_with(Some(vec![3.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    assert!((two - by_hand).abs() < 1e-6, "{two} against {by_hand}");
    assert!((two - plain).abs() > 1e-4, "the weights changed nothing");
}

#[test]
fn distinct_edge_type_speedup_equals_the_per_edge_path() {
    let _torch = seeded_torch(3);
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

/// Training runs the count decoder's pair head on pairs of filled slots only: the edge
/// logits (every pair), the relation logits of filled pairs, the loss and every gradient
/// are those of the head run on every pair.
#[test]
fn training_on_filled_pairs_equals_every_pair() {
    use manigraph_model::network::PairEvaluation;
    let _torch = seeded_torch(12);
    let (schema, data) = windows(4, 12);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    // The count-slot variants (plain counts, histogram, step codes, product pairs, node codes).
    for (model, objective) in variants().into_iter().skip(3).take(5) {
        let vs = nn::VarStore::new(Device::Cpu);
        let net =
            SceneGraphNet::new(&vs.root(), &model, shape(&schema, 52), true).expect("network");
        let batch = net.batch(&refs, &schema);
        let config = TrainConfig {
            objective,
            model: model.clone(),
            balanced_relations: true,
            ..Default::default()
        };
        // Training mode samples the codes. Other tests of this file draw from torch's one
        // generator at the same time, so a shared seed would not give both runs the same
        // noise: log-variances far below exp's range make every sample its mean exactly.
        manigraph_model::tch::no_grad(|| {
            for (name, mut bias) in vs.variables() {
                if name.contains("logvar") && name.ends_with("bias") {
                    let _ = bias.fill_(-1e4);
                }
            }
        });
        let run = |pairs: PairEvaluation| {
            for mut v in vs.trainable_variables() {
                v.zero_grad();
            }
            let out = net.forward_with_pairs(&batch, true, true, pairs);
            let (loss, parts) = total_loss(&out, &batch, &config, &ActionWeights::default());
            loss.backward();
            let grads: Vec<Tensor> = vs
                .trainable_variables()
                .iter()
                .map(|v| v.grad().copy())
                .collect();
            // The reconstruction term alone: the KL term of those log-variances dwarfs it.
            (out, parts.reconstruction, grads)
        };
        let (filled, filled_loss, filled_grads) = run(PairEvaluation::FilledOnly);
        let (every, every_loss, every_grads) = run(PairEvaluation::Every);
        // Relative to each tensor's own largest entry: small gradients must agree too.
        let close = |a: &Tensor, b: &Tensor, what: &str| {
            let diff = (a - b).abs().max().double_value(&[]);
            let scale = b.abs().max().double_value(&[]);
            assert!(
                diff <= 1e-5 * scale + 1e-12,
                "{what}: max difference {diff} at scale {scale}"
            );
        };
        // The packed pairs, laid out densely, against the head run on every pair.
        let packed = filled
            .packed_pairs
            .as_ref()
            .expect("packed pairs in training");
        assert!(filled.adjacency_logits.is_none() && filled.relation_logits.is_none());
        assert!(packed.cells.size()[0] < batch.adjacency_target().numel() as i64 / 2);
        let (filled_relations, filled_edges) = dense(packed);
        let every_edges = every.adjacency_logits.as_ref().expect("edges");
        close(&filled_edges, every_edges, "edge logits");
        // Relation logits where both slots are filled (the only ones the loss reads).
        let both = batch.adjacency_target().ones_like()
            * batch
                .slot_class_target()
                .lt(schema.objects.len() as i64)
                .unsqueeze(2)
            * batch
                .slot_class_target()
                .lt(schema.objects.len() as i64)
                .unsqueeze(1);
        let mask = both.unsqueeze(3).to_kind(Kind::Float);
        assert!(mask.sum(Kind::Float).double_value(&[]) > 100.0);
        let every_relations = every.relation_logits.as_ref().expect("relations");
        close(
            &(filled_relations * &mask),
            &(every_relations * &mask),
            "relation logits",
        );
        assert!(
            (filled_loss - every_loss).abs() <= 1e-5 * every_loss.abs().max(1.0),
            "reconstruction loss {filled_loss} vs {every_loss}"
        );
        assert_eq!(filled_grads.len(), every_grads.len());
        for (a, b) in filled_grads.iter().zip(&every_grads) {
            close(a, b, "gradient");
        }
    }
}

/// Packed pairs laid out as `PairEvaluation::Every` gives them: `[B, N, N, R]` relation
/// logits (0 off the filled pairs) and `[B, N, N]` edge logits (the empty-pair logit off them).
fn dense(packed: &manigraph_model::network::PackedPairs) -> (Tensor, Tensor) {
    let [b, n, _] = packed.shape;
    let r = packed.relations();
    let mut empty = vec![0f32; (r + 1) as usize];
    empty[r as usize] = manigraph_model::network::EMPTY_PAIR_LOGIT as f32;
    let every = Tensor::from_slice(&empty)
        .view([1, r + 1])
        .repeat([b * n * n, 1])
        .index_copy(0, &packed.cells, &packed.logits)
        .view([b, n, n, r + 1]);
    (every.narrow(3, 0, r), every.select(3, r))
}

/// The eval outputs before saving and after loading, and the directory (kept alive by the
/// guard).
type RoundTrip = (
    manigraph_model::network::Forward,
    manigraph_model::network::Forward,
    tempfile::TempDir,
);

/// Builds the `index`-th variant, saves it with a manifest and loads it back.
fn save_and_load(index: usize, schema: &manigraph_core::Schema, batch: &Batch) -> RoundTrip {
    let (model, objective) = variants().remove(index);
    save_and_load_config(model, objective, schema, batch)
}

fn save_and_load_config(
    model: ModelConfig,
    objective: Objective,
    schema: &manigraph_core::Schema,
    batch: &Batch,
) -> RoundTrip {
    let vs = nn::VarStore::new(Device::Cpu);
    let mut net = SceneGraphNet::new(&vs.root(), &model, shape(schema, 26), true).expect("network");
    net.set_class_categories(schema).expect("categories");
    // A no-op unless the network has the held-class prior's buffer.
    let cells = schema.objects.len() * schema.actions.len();
    let table: Vec<f32> = (0..cells).map(|i| -0.3 * ((i * 3) % 13) as f32).collect();
    net.set_held_class_prior(&table).expect("prior");
    let before = net.forward_t(batch, false);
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
        initialised_from: None,
    };
    let tmp = tempfile::tempdir().expect("tempdir");
    let mut trained = TrainedModel { vs, net, manifest };
    trained.save(tmp.path()).expect("save");
    let loaded = TrainedModel::load(tmp.path()).expect("load");
    let after = loaded.net.forward_t(batch, false);
    (before, after, tmp)
}

fn same(a: &Option<Tensor>, b: &Option<Tensor>) -> bool {
    let (a, b) = (a.as_ref().expect("output"), b.as_ref().expect("output"));
    (a - b).abs().max().double_value(&[]) == 0.0
}

#[test]
fn count_decoder_round_trips_and_leaves_empty_slots_unlinked() {
    let _torch = seeded_torch(6);
    let (schema, data) = windows(2, 8);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 26).with_canonical_slots();
    let (before, after, _dir) = save_and_load(3, &schema, &batch);
    assert!(same(&before.action_logits, &after.action_logits));
    assert!(same(&before.adjacency_logits, &after.adjacency_logits));
    assert!(same(&before.count_estimates, &after.count_estimates));
    assert!(same(&before.slot_classes, &after.slot_classes));
    // Every pair that involves a slot decoded empty gets the fixed "no edge" logit.
    let classes: Vec<i64> =
        Vec::try_from(before.slot_classes.expect("slots").flatten(0, -1)).expect("ids");
    let logits: Vec<f32> =
        Vec::try_from(before.adjacency_logits.expect("adjacency").flatten(0, -1)).expect("floats");
    let (n, c) = (26usize, schema.objects.len() as i64);
    assert_eq!(classes.len(), 8 * n);
    for g in 0..8 {
        for i in 0..n {
            for j in 0..n {
                let empty = classes[g * n + i] == c || classes[g * n + j] == c;
                if empty {
                    assert!(logits[(g * n + i) * n + j] <= -29.0);
                }
            }
        }
    }
}

#[test]
fn histogram_code_decodes_the_true_counts_and_learns_the_relations() {
    let _torch = seeded_torch(8);
    let (schema, data) = windows(2, 8);
    let (model, _) = variants().remove(4);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = SceneGraphNet::new(&vs.root(), &model, shape(&schema, 26), true).expect("network");
    // The same windows without any relation: the same node histograms.
    let unrelated: Vec<_> = data
        .iter()
        .map(|(g, l)| {
            let mut g = g.clone();
            g.relations.clear();
            (g, *l)
        })
        .collect();
    let run = |windows: &[(manigraph_core::SceneGraph, u16)]| {
        let refs: Vec<_> = windows.iter().map(|(g, l)| (g, Some(*l))).collect();
        let batch = net.batch(&refs, &schema);
        (net.forward_t(&batch, false), batch)
    };
    let ((with, batch), (without, _)) = (run(&data), run(&unrelated));
    let counts: Vec<f32> = Vec::try_from(
        with.count_estimates
            .as_ref()
            .expect("counts")
            .flatten(0, -1),
    )
    .expect("floats");
    let truth: Vec<f32> = batch
        .step_class_counts(4)
        .iter()
        .map(|&c| c as f32)
        .collect();
    assert_eq!(counts, truth);
    // The decoded slots are the canonical targets, so every node's class is right.
    let slots: Vec<i64> =
        Vec::try_from(with.slot_classes.as_ref().expect("slots").flatten(0, -1)).expect("ids");
    let target: Vec<i64> = Vec::try_from(batch.slot_class_target().flatten(0, -1)).expect("ids");
    assert_eq!(slots, target);
    assert!(same(&with.slot_classes, &without.slot_classes));
    // The relations are what the variational code has to carry.
    assert!(!same(&with.adjacency_logits, &without.adjacency_logits));
}

#[test]
fn histogram_code_round_trips() {
    let _torch = seeded_torch(9);
    let (schema, data) = windows(2, 8);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 26).with_canonical_slots();
    // The histogram variant, then the same with one code per step, and with node codes.
    for variant in [4, 5, 7] {
        let (before, after, _dir) = save_and_load(variant, &schema, &batch);
        assert!(same(&before.action_logits, &after.action_logits));
        assert!(same(&before.adjacency_logits, &after.adjacency_logits));
        assert!(same(&before.count_estimates, &after.count_estimates));
        let truth: Vec<f32> = batch
            .step_class_counts(4)
            .iter()
            .map(|&c| c as f32)
            .collect();
        let counts: Vec<f32> =
            Vec::try_from(before.count_estimates.expect("counts").flatten(0, -1)).expect("floats");
        assert_eq!(counts, truth, "variant {variant}");
    }
    // Each option is refused, naming it, on a decoder it does not fit.
    let (schema_only, _) = windows(1, 1);
    let vs = nn::VarStore::new(Device::Cpu);
    let refusal = |bad: ModelConfig| {
        SceneGraphNet::new(&vs.root(), &bad, shape(&schema_only, 26), true)
            .expect_err("refused")
            .to_string()
    };
    // Per-step codes need the histogram to count from.
    let err = refusal(ModelConfig {
        histogram_code: false,
        ..variants().remove(5).0
    });
    assert!(err.contains("step_codes"), "{err}");
    // The product pair head belongs to the count decoder.
    let err = refusal(ModelConfig {
        product_pairs: true,
        ..variants().remove(2).0
    });
    assert!(err.contains("product_pairs"), "{err}");
    // Node codes fill the input's slots, which only the histogram's layout guarantees.
    let err = refusal(ModelConfig {
        histogram_code: false,
        ..variants().remove(7).0
    });
    assert!(err.contains("node_codes"), "{err}");
}

#[test]
fn node_codes_sit_in_the_slots_of_their_nodes() {
    let _torch = seeded_torch(10);
    let (schema, data) = windows(4, 6);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    // Three slots fewer than the largest window has nodes, so some nodes have no slot.
    let largest = Batch::new(&refs, &schema, 1).graph_sizes.into_iter().max();
    let n = largest.expect("windows") - 3;
    let batch = Batch::new(&refs, &schema, n).with_canonical_slots();
    // Row i of the values is i + 1, so each slot says which node it got.
    let nodes = batch.num_nodes;
    let values = Tensor::arange(nodes, (Kind::Float, Device::Cpu)).view([nodes, 1]) + 1.0;
    let by_slot: Vec<f32> =
        Vec::try_from(batch.scatter_to_slots(&values).flatten(0, -1)).expect("floats");
    let mut expected = vec![0f32; (batch.num_graphs * n) as usize];
    let mut cut = 0;
    for (node, (&slot, &graph)) in batch.node_slot.iter().zip(&batch.host.batch).enumerate() {
        if slot < n {
            expected[(graph * n + slot) as usize] = node as f32 + 1.0;
        } else {
            cut += 1;
        }
    }
    assert_eq!(by_slot, expected);
    assert!(cut >= 3, "{cut} nodes without a slot");
    // In the network, the node codes join the window's code in the KL term: one block of
    // k per slot, zero where a slot is empty.
    let (config, _) = variants().remove(7);
    let vs = nn::VarStore::new(Device::Cpu);
    let net = SceneGraphNet::new(&vs.root(), &config, shape(&schema, n), true).expect("net");
    let out = net.forward_t(&batch, false);
    let mu = out.mu.expect("mu");
    let k = config.node_codes;
    assert_eq!(mu.size(), vec![batch.num_graphs, config.latent + n * k]);
    let node_mu = mu
        .narrow(1, config.latent, n * k)
        .view([batch.num_graphs, n, k]);
    for (graph, &size) in batch.graph_sizes.iter().enumerate() {
        let filled = size.min(n);
        let empty = node_mu.get(graph as i64).narrow(0, filled, n - filled);
        assert_eq!(empty.abs().sum(Kind::Float).double_value(&[]), 0.0);
        let full = node_mu.get(graph as i64).narrow(0, 0, filled);
        assert!(full.abs().sum(Kind::Float).double_value(&[]) > 0.0);
    }
}

#[test]
fn save_then_load_gives_identical_outputs() {
    let _torch = seeded_torch(5);
    let (schema, data) = windows(2, 8);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 26);
    let (before, after, tmp) = save_and_load(2, &schema, &batch);
    assert!(same(&before.action_logits, &after.action_logits));
    assert!(same(&before.adjacency_logits, &after.adjacency_logits));
    assert!(same(&before.slot_class_logits, &after.slot_class_logits));
    // The extra convolutions' weights are saved and loaded too.
    let deeper = variants().len() - 1;
    let (before_deeper, after_deeper, _deeper_dir) = save_and_load(deeper, &schema, &batch);
    assert!(before_deeper.action_logits.is_some());
    assert!(same(
        &before_deeper.action_logits,
        &after_deeper.action_logits
    ));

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

/// `init_from`: a run starts from a saved model's weights and records which; a saved model
/// of another network is refused naming its folder, and `copy_variables` refuses another
/// shape instead of broadcasting.
#[test]
fn a_run_starts_from_a_trained_models_weights_and_refuses_another_network() {
    let _torch = seeded_torch(3);
    let config = |hidden: i64| {
        TrainConfig::from_yaml_str(&format!(
            "dataset: maniac\nroot: {}\nwindow: 1\nepochs: 1\nbatch_size: 64\nmodel:\n  hidden: {hidden}\n  edge_hidden: 16\n",
            maniac_dir().display()
        ))
        .expect("config")
    };
    let first = config(16);
    let data = manigraph_model::data::prepare(&first).expect("MANIAC windows");
    let mut trained = manigraph_model::train::train(&first, &data, "first", false)
        .expect("training")
        .model;
    let tmp = tempfile::tempdir().expect("tempdir");
    trained.save(tmp.path()).expect("save");

    // Copied into a network initialised from another seed, the trained weights give the
    // trained network's outputs.
    let (schema, picked) = windows(1, 16);
    let refs: Vec<_> = picked.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, trained.manifest.shape.max_nodes);
    manigraph_model::tch::manual_seed(99);
    let fresh = nn::VarStore::new(Device::Cpu);
    let net = SceneGraphNet::new(&fresh.root(), &first.model, trained.manifest.shape, true)
        .expect("network");
    let logits = |n: &SceneGraphNet| n.forward_t(&batch, false).action_logits;
    assert!(!same(&logits(&net), &logits(&trained.net)));
    copy_variables(&fresh, &trained.vs).expect("same variables");
    assert!(same(&logits(&net), &logits(&trained.net)));

    // A run from it records the model and its weights' digest.
    let second = TrainConfig {
        init_from: Some(tmp.path().to_owned()),
        ..first.clone()
    };
    let continued = manigraph_model::train::train(&second, &data, "second", false)
        .expect("training from the first model")
        .model;
    let from = continued
        .manifest
        .initialised_from
        .as_ref()
        .expect("recorded");
    assert_eq!(from.model_id, "first");
    assert_eq!(from.weights_sha256, trained.manifest.weights_sha256);

    // Another width: refused by the manifest check, and by the copy itself.
    let wider = TrainConfig {
        init_from: Some(tmp.path().to_owned()),
        ..config(32)
    };
    let err = manigraph_model::train::train(&wider, &data, "wider", false)
        .err()
        .expect("another model config")
        .to_string();
    assert!(
        err.contains("init_from") && err.contains(&tmp.path().display().to_string()),
        "{err}"
    );
    let other = nn::VarStore::new(Device::Cpu);
    SceneGraphNet::new(&other.root(), &wider.model, trained.manifest.shape, true).expect("network");
    let before: Vec<(String, Tensor)> = other
        .variables()
        .into_iter()
        .map(|(name, t)| (name, t.copy()))
        .collect();
    let err = copy_variables(&other, &trained.vs)
        .expect_err("another shape")
        .to_string();
    assert!(err.contains("shape"), "{err}");
    // Refused before anything was copied.
    let after = other.variables();
    assert!(before.iter().all(|(name, t)| after[name].equal(t)));
}

#[test]
fn the_held_class_prior_is_saved_and_loaded_with_the_weights() {
    let _torch = seeded_torch(6);
    let (ds, set) = maniac_test_windows(4);
    let refs: Vec<_> = set.graphs.iter().take(32).map(|g| (g, None)).collect();
    let batch = Batch::new(&refs, &ds.schema, 26);
    let blind = ModelConfig {
        head: ActionHead::TemporalGru,
        held_class_blind: true,
        held_class_prior_weight: 1.0,
        ..Default::default()
    };
    let (before, after, tmp) = save_and_load_config(blind, Objective::Action, &ds.schema, &batch);
    assert!(same(&before.action_logits, &after.action_logits));
    // The loaded table is the one that moved the logits: zeroed, they change.
    let mut loaded = TrainedModel::load(tmp.path()).expect("load");
    let cells = ds.schema.objects.len() * ds.schema.actions.len();
    loaded
        .net
        .set_held_class_prior(&vec![0.0; cells])
        .expect("zero prior");
    let without = loaded.net.forward_t(&batch, false);
    assert!(!same(&after.action_logits, &without.action_logits));
}

/// A grouping of some MANIAC classes (the tests need only that it is used); the first four
/// classes are all in it, so the class the engine test masks as unknown keeps a category.
fn some_maniac_categories() -> std::collections::BTreeMap<String, String> {
    [
        ("Hand", "body"),
        ("Knife", "utensil"),
        ("Spoon", "utensil"),
        ("Bowl", "vessel"),
        ("Cup", "vessel"),
        ("Cucumber", "food"),
        ("Apple", "food"),
        ("Banana", "food"),
        ("Arm", "body"),
        ("Ball", "toy"),
    ]
    .into_iter()
    .map(|(class, category)| (class.to_string(), category.to_string()))
    .collect()
}

#[test]
fn class_categories_are_used_saved_and_loaded_and_an_unknown_class_is_named() {
    let _torch = seeded_torch(13);
    let (schema, data) = windows(2, 8);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 26);
    let model = ModelConfig {
        head: ActionHead::TemporalGru,
        step_features: true,
        class_categories: some_maniac_categories(),
        ..Default::default()
    };
    let (before, after, _tmp) =
        save_and_load_config(model.clone(), Objective::Action, &schema, &batch);
    assert!(same(&before.action_logits, &after.action_logits));

    // The same weights with the category table left empty answer differently: it is read.
    let vs = nn::VarStore::new(Device::Cpu);
    let mut net =
        SceneGraphNet::new(&vs.root(), &model, shape(&schema, 26), true).expect("network");
    let blank = net.forward_t(&batch, false).action_logits.expect("logits");
    net.set_class_categories(&schema).expect("categories");
    let filled = net.forward_t(&batch, false).action_logits.expect("logits");
    assert!(blank.ne_tensor(&filled).any().int64_value(&[]) == 1);

    let mut unknown = model;
    unknown
        .class_categories
        .insert("Unicorn".into(), "animal".into());
    let vs = nn::VarStore::new(Device::Cpu);
    let mut net =
        SceneGraphNet::new(&vs.root(), &unknown, shape(&schema, 26), true).expect("network");
    let e = net
        .set_class_categories(&schema)
        .expect_err("Unicorn is no MANIAC class");
    assert!(e.to_string().contains("Unicorn"), "{e}");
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

#[test]
fn every_cross_validation_candidate_applies_to_its_config() {
    // configs/cross_validation/<name>.txt: lines "name CONFIG key=value ...".
    let repo = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut checked = 0;
    for entry in std::fs::read_dir(repo.join("configs/cross_validation")).expect("folder") {
        let path = entry.expect("entry").path();
        let text = std::fs::read_to_string(&path).expect("candidates");
        for line in text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        {
            let mut words = line.split_whitespace().skip(1);
            let config = repo.join(words.next().expect("a config path"));
            let mut sets: Vec<String> = words.map(str::to_owned).collect();
            sets.extend([
                "cross_validation_folds=4".into(),
                "cross_validation_fold=3".into(),
            ]);
            let config = TrainConfig::from_yaml_file_with(&config, &sets)
                .unwrap_or_else(|e| panic!("{}: `{line}`: {e}", path.display()));
            config.check().unwrap_or_else(|e| panic!("`{line}`: {e}"));
            checked += 1;
        }
    }
    assert!(checked >= 2, "{checked} candidates");
}

#[test]
fn a_batch_numbers_each_object_once_per_window_and_marks_the_hands() {
    let (schema, data) = windows(4, 6);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let batch = Batch::new(&refs, &schema, 52);
    let object = Vec::<i64>::try_from(&batch.node_object).expect("ids");
    let hand = Vec::<f32>::try_from(&batch.node_is_hand.squeeze_dim(1)).expect("mask");
    let mut expected = std::collections::HashMap::new();
    let mut node = 0;
    for (w, (g, _)) in data.iter().enumerate() {
        for o in &g.objects {
            let id = *expected
                .entry((w, o.instance.clone()))
                .or_insert(object[node]);
            assert_eq!(object[node], id, "one id for {} in every step", o.instance);
            let name = schema.objects.names()[o.class as usize].to_lowercase();
            assert_eq!(hand[node] == 1.0, name.contains("hand"), "{name}");
            node += 1;
        }
    }
    assert_eq!(batch.num_objects as usize, expected.len());
    let mut distinct: Vec<i64> = expected.values().copied().collect();
    distinct.sort_unstable();
    distinct.dedup();
    assert_eq!(
        distinct.len(),
        expected.len(),
        "windows never share an object id"
    );
    assert!(hand.contains(&1.0) && hand.contains(&0.0));
}

#[test]
fn every_sweep_candidate_applies_to_its_base_config() {
    // configs/sweeps/<name>[.<purpose>].txt holds candidates for configs/maniac_<name>.yaml,
    // unless a `# base config: PATH` line (relative to the repository) names another.
    let configs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs");
    let mut checked = 0;
    for entry in std::fs::read_dir(configs.join("sweeps")).expect("configs/sweeps") {
        let path = entry.expect("entry").path();
        let stem = path.file_stem().and_then(|s| s.to_str()).expect("name");
        let name = stem.split('.').next().unwrap_or(stem);
        let text = std::fs::read_to_string(&path).expect("candidates");
        let base = match text.lines().find_map(|l| l.strip_prefix("# base config: ")) {
            Some(relative) => configs.join("..").join(relative.trim()),
            None => configs.join(format!("maniac_{name}.yaml")),
        };
        for line in text
            .lines()
            .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        {
            let sets: Vec<String> = line.split_whitespace().skip(1).map(str::to_owned).collect();
            let config = TrainConfig::from_yaml_file_with(&base, &sets)
                .unwrap_or_else(|e| panic!("{}: `{line}`: {e}", path.display()));
            config.check().unwrap_or_else(|e| panic!("`{line}`: {e}"));
            checked += 1;
        }
    }
    assert!(checked >= 2, "{checked} candidates");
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

/// Boxes for two of every three objects of `data`'s windows (positions drawn from the
/// object's place in its window), a past box for half of those, so the box columns hold
/// relative centres, motions and empty rows.
fn give_most_objects_boxes(data: &mut [(manigraph_core::SceneGraph, manigraph_core::ActionId)]) {
    use manigraph_core::graph::OrientedBox;
    for (window, _) in data.iter_mut() {
        for (k, object) in window.objects.iter_mut().enumerate() {
            if k % 3 == 2 {
                continue;
            }
            let at = |shift: f64| {
                let x = 0.03 * k as f64 + shift;
                OrientedBox::from_min_max([x, 0.1 - x, 0.9], [x + 0.05, 0.2 - x, 1.0 + 0.01 * x])
            };
            object.bbox = Some(at(0.0));
            object.past_bbox = (k % 2 == 0).then(|| at(-0.004));
        }
    }
}

#[test]
fn plain_rust_inference_equals_the_tch_forward() {
    let _torch = seeded_torch(11);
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
        ModelConfig {
            head: ActionHead::TemporalGru,
            readout: manigraph_model::config::Readout::MeanSum,
            share_edge_network: false,
            ..Default::default()
        },
        ModelConfig {
            head: ActionHead::TemporalGru,
            readout: manigraph_model::config::Readout::MeanHand,
            step_features: true,
            ..Default::default()
        },
        ModelConfig {
            head: ActionHead::TemporalGru,
            step_features: true,
            drop_uninvolved_objects: true,
            ..Default::default()
        },
        ModelConfig {
            head: ActionHead::TemporalGru,
            drop_uninvolved_objects: true,
            involved_through_hand: true,
            ..Default::default()
        },
        ModelConfig {
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            anonymous_bystanders: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            class_categories: some_maniac_categories(),
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            lifetime_features: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            lifetime_features: true,
            seen_for_features: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            seen_for_features: true,
            seen_for_near_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            seen_for_features: true,
            seen_for_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            appears_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            lifetime_features: true,
            seen_for_features: true,
            appears_beside_held: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            vanishes_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // Both flags: the last two columns, appears before vanishes.
        ModelConfig {
            seen_for_features: true,
            appears_beside_held: true,
            vanishes_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        ModelConfig {
            readout: manigraph_model::config::Readout::MeanAttention,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // The mean per edge vector, with few vectors (the stacked order) and with many
        // (previous relations: the grouped order).
        ModelConfig {
            head: ActionHead::TemporalGru,
            step_features: true,
            message_aggregation: manigraph_model::config::MessageAggregation::MeanPerEdgeType,
            ..Default::default()
        },
        ModelConfig {
            message_aggregation: manigraph_model::config::MessageAggregation::MeanPerEdgeType,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // Held classes hidden, and their prior added to the logits.
        ModelConfig {
            held_class_blind: true,
            held_class_prior_weight: 0.7,
            appears_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // The held-role class block, before the categories and the steps, and with the
        // time in view and both end columns after them.
        ModelConfig {
            held_role_classes: true,
            class_categories: some_maniac_categories(),
            seen_for_features: true,
            appears_beside_held: true,
            vanishes_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // Boxes against the hand, between the time in view and both end columns.
        ModelConfig {
            box_features: true,
            lifetime_features: true,
            seen_for_features: true,
            appears_beside_held: true,
            vanishes_beside_held: true,
            previous_relations: true,
            ..ours_extras.clone()
        },
        // The same block holding camera-independent quantities instead.
        ModelConfig {
            box_features: true,
            box_frame: manigraph_model::config::BoxFrame::Invariant,
            seen_for_features: true,
            appears_beside_held: true,
            ..ours_extras.clone()
        },
        // Residual convolutions between the two, with few edge vectors and with many.
        ModelConfig {
            extra_convolutions: 2,
            ..ours_extras.clone()
        },
        ModelConfig {
            extra_convolutions: 1,
            previous_relations: true,
            message_aggregation: manigraph_model::config::MessageAggregation::MeanPerEdgeType,
            ..ours_extras.clone()
        },
        ours_extras,
    ];
    for size in [1, 4] {
        let (schema, mut data) = windows(size, 24);
        data.extend(training_windows_where(size, 4, a_new_object_beside_held));
        data.extend(training_windows_where(
            size,
            4,
            an_object_vanishing_beside_held,
        ));
        give_most_objects_boxes(&mut data);
        let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
        let graphs: Vec<_> = data.iter().map(|(g, _)| g).collect();
        // Objects enter or leave inside some of these windows, so the lifetime flags are
        // exercised, not all zero.
        let flagged = graphs
            .iter()
            .filter(|g| {
                manigraph_core::features::lifetime_flags(g)
                    .iter()
                    .any(|f| f.contains(&true))
            })
            .count();
        assert!(
            size == 1 || flagged > 0,
            "no window with an object entering or leaving"
        );
        // And some objects came into view after their demonstration began.
        assert!(
            graphs.iter().any(|g| g
                .objects
                .iter()
                .any(|o| manigraph_core::features::seen_for_bucket(o.seen_for) < 6)),
            "no object newer than its demonstration's start"
        );
        // Some of those are near (beside) a held object and some are not, so the gates of
        // `seen_for_near_held` and `seen_for_beside_held` both keep and zero a count.
        let recent_where =
            |gate: fn(&manigraph_core::SceneGraph, &manigraph_core::Schema) -> Vec<bool>,
             near: bool| {
                graphs.iter().any(|g| {
                    g.objects.iter().zip(gate(g, &schema)).any(|(o, n)| {
                        n == near && manigraph_core::features::seen_for_bucket(o.seen_for) < 6
                    })
                })
            };
        use manigraph_core::features::{beside_held_instances, near_held_instances};
        for (gate, name) in [
            (
                near_held_instances
                    as fn(&manigraph_core::SceneGraph, &manigraph_core::Schema) -> Vec<bool>,
                "near-held",
            ),
            (beside_held_instances, "beside-held"),
        ] {
            assert!(
                recent_where(gate, true) && recent_where(gate, false),
                "the {name} gate is not exercised"
            );
        }
        assert!(
            size == 1
                || graphs.iter().any(|g| {
                    manigraph_core::features::appears_beside_held(g, &schema).contains(&true)
                }),
            "no node appears beside a held object"
        );
        assert!(
            size == 1
                || graphs.iter().any(|g| {
                    manigraph_core::features::vanishes_beside_held(g, &schema).contains(&true)
                }),
            "no node vanishes beside a held object"
        );
        // Held objects and others, so the held-role block is both filled and zero.
        assert!(
            graphs.iter().any(|g| {
                let held = manigraph_core::features::held_instances(g, &schema);
                held.contains(&true) && held.contains(&false)
            }),
            "no window with a held object beside others"
        );
        // Boxes placed against a hand in view and moving, and nodes without one, in both box
        // frames (the column of the node's motion: offset along x, own speed).
        type BoxRows = fn(
            &manigraph_core::graph::SceneGraph,
            &manigraph_core::schema::Schema,
        ) -> Vec<[f32; manigraph_core::features::BOX_FEATURES]>;
        let frames: [(&str, BoxRows, usize); 2] = [
            ("camera-frame", manigraph_core::features::box_geometry, 6),
            (
                "camera-independent",
                manigraph_core::features::box_geometry_invariant,
                2,
            ),
        ];
        for (frame, rows_of, motion) in frames {
            let rows: Vec<_> = graphs.iter().flat_map(|g| rows_of(g, &schema)).collect();
            assert!(
                rows.iter().any(|r| r[0] != 0.0 && r[motion] != 0.0)
                    && rows.iter().any(|r| r[9] == 0.0),
                "the {frame} box columns are not exercised"
            );
        }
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
            net.set_class_categories(&schema).expect("categories");
            // A table with a different value in every cell, so a wrong row or column shows.
            let cells = schema.objects.len() * schema.actions.len();
            let table: Vec<f32> = (0..cells).map(|i| -0.1 * ((i * 7) % 23) as f32).collect();
            net.set_held_class_prior(&table).expect("prior");
            // A few training passes give batch norm real running statistics.
            let batch = net.batch(&refs, &schema);
            for _ in 0..5 {
                let _ = net.forward_t(&batch, true);
            }
            let worst = cpu_vs_tch(&net, &schema, &graphs);
            // Each residual convolution adds its float32 sums (in another order in each
            // engine) to the next layer's input: two of them at random weights reach 3e-5 in
            // some runs, where a wrong term would move probabilities by far more.
            let tolerance = 1e-5 * (1 + 4 * model.extra_convolutions) as f32;
            assert!(
                worst < tolerance,
                "{:?} W={size}, {} extra convolutions: max difference {worst}",
                model.head,
                model.extra_convolutions
            );
        }
    }
}

#[test]
fn plain_rust_inference_equals_tch_for_the_committed_models() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let seqs = ds.sequences(Split::Test);
    let windows: Vec<_> = plan_windows(&seqs, 4, WindowMode::DemoBounded)
        .iter()
        .map(|w| materialise(&seqs, w, ds.schema.temporal_relation))
        .collect();
    let refs: Vec<_> = windows.iter().collect();
    // The predictor's default, the step-feature variant (its step one-hot path) and the
    // Table 12 model (windows without their uninvolved objects), and a member of the refit
    // (previous relations: the most edge vectors per window).
    for name in [
        "maniac-ours-action-w4",
        "maniac-ours-action-steps-w4",
        "maniac-ours-involved-w4",
        "maniac-ours-refit-w4/seed0",
    ] {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../models")
            .join(name);
        let model = TrainedModel::load(&dir).expect("committed model");
        let worst = cpu_vs_tch(&model.net, &model.manifest.schema, &refs);
        assert!(
            worst < 1e-5,
            "{name}: max difference {worst} over {} windows",
            refs.len()
        );
    }
}

/// MANIAC and its labelled demo-bounded test windows of `window` keyframes.
fn maniac_test_windows(window: usize) -> (ManiacDataset, manigraph_model::data::WindowSet) {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let seqs = ds.sequences(Split::Test);
    let planned = plan_windows(&seqs, window, WindowMode::DemoBounded);
    let set = manigraph_model::data::WindowSet {
        graphs: planned
            .iter()
            .map(|w| materialise(&seqs, w, ds.schema.temporal_relation))
            .collect(),
        labels: planned.iter().map(|w| w.label).collect(),
    };
    (ds, set)
}

/// A committed model's folder and its recorded `test.json`.
fn committed_model_and_test_report(name: &str) -> (std::path::PathBuf, serde_json::Value) {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models")
        .join(name);
    let report =
        serde_json::from_str(&std::fs::read_to_string(dir.join("test.json")).expect("test.json"))
            .expect("json");
    (dir, report)
}

/// Asserts that `value` equals the number at `key` of `name`'s recorded test report.
fn assert_recorded(report: &serde_json::Value, name: &str, key: &str, value: f64) {
    let recorded = report
        .pointer(key)
        .and_then(serde_json::Value::as_f64)
        .expect(key);
    assert!(
        (value - recorded).abs() < 1e-6,
        "{name} {key}: {value} now, {recorded} in test.json"
    );
}

#[test]
fn committed_decoder_models_reproduce_their_test_reports() {
    let (_, set) = maniac_test_windows(4);
    for name in [
        "maniac-ours-e2e-counts-w4",
        "maniac-ours-e2e-histogram-w4",
        "maniac-ours-e2e-node-codes-w4",
    ] {
        let (dir, report) = committed_model_and_test_report(name);
        let model = TrainedModel::load(&dir).expect("committed model");
        let evaluation =
            manigraph_model::evaluate::evaluate(&model.net, &set, &model.manifest.schema, 64);
        let close = |value: f64, key: &str| assert_recorded(&report, name, key, value);
        let classification = evaluation.classification.expect("action head");
        close(classification.accuracy, "/accuracy");
        let reconstruction = evaluation.reconstruction.expect("decoder");
        close(reconstruction.auc, "/reconstruction/auc");
        close(
            reconstruction.nodes_within[0].1,
            "/reconstruction/nodes_within/0",
        );
        close(
            reconstruction.node_class_accuracy.expect("slots"),
            "/reconstruction/node_class_accuracy",
        );
        let relation_f1 = reconstruction.relation_f1.expect("relation F1");
        let touching = relation_f1
            .iter()
            .find(|(relation, _)| relation == "touching")
            .expect("touching")
            .1;
        close(touching, "/reconstruction/relation_f1/touching");
    }
}

#[test]
fn the_committed_ensemble_loads_its_members_and_reproduces_its_test_report() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/maniac-ours-ensemble-w4");
    let (id, models) = manigraph_model::manifest::load_models(&dir).expect("ensemble");
    assert_eq!(id, "ours-ensemble-w4");
    assert_eq!(models.len(), 6);
    assert!(models.iter().all(|m| m.manifest.window == 4));
    // Both kinds of member: one sees every object, one only what the hand's contacts reach.
    let pruned = models
        .iter()
        .filter(|m| m.manifest.model.involved_through_hand)
        .count();
    assert_eq!(pruned, 3);
    let (ds, set) = maniac_test_windows(4);
    let evaluation = ensemble_evaluation(&models, &set, &ds.schema);
    let (_, report) = committed_model_and_test_report("maniac-ours-ensemble-w4");
    let accuracy = evaluation.classification.expect("action head").accuracy;
    assert_recorded(&report, "maniac-ours-ensemble-w4", "/accuracy", accuracy);
}

/// `models` scored on `set` as one ensemble (their mean probabilities).
fn ensemble_evaluation(
    models: &[TrainedModel],
    set: &manigraph_model::data::WindowSet,
    schema: &manigraph_core::schema::Schema,
) -> manigraph_model::evaluate::Evaluation {
    let evaluations = models
        .iter()
        .map(|m| manigraph_model::evaluate::evaluate(&m.net, set, &m.manifest.schema, 64))
        .collect();
    manigraph_model::evaluate::ensemble(evaluations, schema).expect("same windows")
}

#[test]
fn the_committed_refits_of_the_drop_scene_choices_reproduce_their_test_reports() {
    let (ds, set) = maniac_test_windows(4);
    for (name, decoder) in [
        ("maniac-ours-drops-refit-w4", false),
        ("maniac-ours-e2e-drops-refit-w4", true),
    ] {
        let (dir, report) = committed_model_and_test_report(name);
        let (_, models) = manigraph_model::manifest::load_models(&dir).expect("ensemble");
        assert_eq!(models.len(), 3, "{name}");
        // Refits: trained on the validation demonstrations too, for a fixed epoch count.
        assert!(
            models
                .iter()
                .all(|m| m.manifest.training.train_on_validation && m.manifest.window == 4),
            "{name}"
        );
        let evaluation = ensemble_evaluation(&models, &set, &ds.schema);
        let close = |value: f64, key: &str| assert_recorded(&report, name, key, value);
        close(
            evaluation.classification.expect("action head").accuracy,
            "/accuracy",
        );
        match (decoder, evaluation.reconstruction) {
            (true, Some(reconstruction)) => {
                close(reconstruction.auc, "/reconstruction/auc");
                close(
                    reconstruction.nodes_within[0].1,
                    "/reconstruction/nodes_within/0",
                );
            }
            (false, None) => {}
            (decoder, r) => panic!("{name}: decoder {decoder}, reconstruction {r:?}"),
        }
    }
}

#[test]
fn an_ensemble_with_a_missing_or_mismatched_member_is_refused_naming_it() {
    let tmp = tempfile::tempdir().expect("tempdir");
    let models = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models");
    let write = |members: &[String]| {
        let json = serde_json::json!({
            "format": "manigraph-ensemble/1",
            "model_id": "test",
            "chosen_by": "a test",
            "members": members,
        });
        std::fs::write(tmp.path().join("ensemble.json"), json.to_string()).expect("write");
    };
    let member = |name: &str| models.join(name).display().to_string();
    write(&[member("maniac-ours-action-w4"), "no-such-model".to_owned()]);
    let e = manigraph_model::manifest::load_models(tmp.path())
        .err()
        .expect("missing member");
    assert!(e.to_string().contains("no-such-model"), "{e}");
    write(&[
        member("maniac-ours-action-w4"),
        member("maniac-ours-action-w2"),
    ]);
    let e = manigraph_model::manifest::load_models(tmp.path())
        .err()
        .expect("other window");
    assert!(e.to_string().contains("maniac-ours-action-w2"), "{e}");
    assert!(e.to_string().contains("ensemble.json"), "{e}");
    write(&[
        member("maniac-ours-action-w4"),
        member("maniac-ours-action-steps-w4"),
    ]);
    let (_, loaded) = manigraph_model::manifest::load_models(tmp.path()).expect("absolute members");
    assert_eq!(loaded.len(), 2);
}

/// `warm_up` fills the plain-Rust engine's caches from one synthetic window with every class
/// at every step: the committed Table 12 model then needs no new cache entry on the whole
/// MANIAC test split, and its probabilities are bit for bit those of a cold engine.
#[test]
fn warm_up_fills_what_the_test_windows_need_and_changes_no_output() {
    let (ds, set) = maniac_test_windows(4);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/maniac-ours-involved-w4");
    let model = TrainedModel::load(&dir).expect("committed model");
    let schema = &model.manifest.schema;
    assert_eq!(schema, &ds.schema);
    let cold = manigraph_model::cpu::CpuActionModel::new(&model.net, schema).expect("head");
    let warm = manigraph_model::cpu::CpuActionModel::new(&model.net, schema).expect("head");
    assert_eq!(warm.cached_entries(), 0);
    warm.warm_up(schema, model.manifest.window);
    let after_warm_up = warm.cached_entries();
    assert!(after_warm_up > 0);
    for window in &set.graphs {
        assert_eq!(
            warm.predict_proba(window, schema),
            cold.predict_proba(window, schema)
        );
    }
    assert_eq!(
        warm.cached_entries(),
        after_warm_up,
        "the test windows needed more entries"
    );
}

#[test]
fn decoding_the_true_slots_and_pairs_gives_back_the_input_windows() {
    let (schema, data) = windows(4, 6);
    let refs: Vec<_> = data.iter().map(|(g, l)| (g, Some(*l))).collect();
    let n = Batch::new(&refs, &schema, 1)
        .graph_sizes
        .into_iter()
        .max()
        .expect("windows");
    let batch = Batch::new(&refs, &schema, n).with_canonical_slots();
    // A decoder output that is sure of the truth: +-10 logits from the targets.
    let sure = |target: Tensor| target * 20.0 - 10.0;
    let counts = batch.step_class_counts(4);
    let layout =
        manigraph_model::batch::SlotLayout::from_counts(&counts, 4, schema.objects.len() as i64, n);
    let slots = |v: &[i64]| Tensor::from_slice(v).view([batch.num_graphs, n]);
    let out = manigraph_model::network::Forward {
        action_logits: None,
        mu: None,
        logvar: None,
        adjacency_logits: Some(sure(batch.adjacency_target())),
        slot_class_logits: None,
        relation_logits: Some(sure(batch.relation_target())),
        count_estimates: None,
        slot_classes: Some(slots(&layout.class)),
        slot_steps: Some(slots(&layout.step)),
        packed_pairs: None,
    };
    let inputs: Vec<_> = data.iter().map(|(g, _)| g).collect();
    let decoded =
        manigraph_model::reconstruct::decoded_graphs(&out, &batch, &inputs, &schema).expect("ok");
    assert_eq!(decoded.len(), inputs.len());
    for (input, output) in inputs.iter().zip(&decoded) {
        let key = |o: &manigraph_core::SceneObject| (o.instance.clone(), o.step, o.class);
        let mut a: Vec<_> = input.objects.iter().map(key).collect();
        let mut b: Vec<_> = output.objects.iter().map(key).collect();
        a.sort();
        b.sort();
        assert_eq!(a, b, "{}", input.sequence);
        let edges = |g: &manigraph_core::SceneGraph| {
            let mut e: Vec<_> = g
                .relations
                .iter()
                .map(|r| {
                    (
                        key(&g.objects[r.source]),
                        key(&g.objects[r.target]),
                        r.types,
                    )
                })
                .collect();
            e.sort_by(|x, y| (&x.0, &x.1).cmp(&(&y.0, &y.1)));
            e
        };
        assert_eq!(edges(input), edges(output), "{}", input.sequence);
        assert!(!output.relations.is_empty());
    }
    // Windows that are not the batch's are refused, not mislabelled.
    let err = manigraph_model::reconstruct::decoded_graphs(&out, &batch, &inputs[1..], &schema)
        .expect_err("refused")
        .to_string();
    assert!(err.contains("input windows"), "{err}");
    // The action-only network has no slots to decode.
    let plain = manigraph_model::network::Forward {
        slot_classes: None,
        ..out
    };
    let err = manigraph_model::reconstruct::decoded_graphs(&plain, &batch, &inputs, &schema)
        .expect_err("refused")
        .to_string();
    assert!(err.contains("count-slots"), "{err}");
}

#[test]
fn class_masks_are_seeded_and_hide_classes_as_training_does() {
    use manigraph_model::evaluate::{ClassMasks, evaluate_with_class_masks};
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/maniac-ours-refit-w4/seed0");
    let model = TrainedModel::load(&dir).expect("committed model");
    assert!(
        model.net.config.class_dropout > 0.0,
        "trained with class dropout"
    );
    let (_, set) = maniac_test_windows(4);
    let schema = &model.manifest.schema;
    let probabilities = |masks: Option<ClassMasks>| -> Vec<Vec<f32>> {
        evaluate_with_class_masks(&model.net, &set, schema, 64, masks)
            .predictions
            .into_iter()
            .map(|p| p.probabilities)
            .collect()
    };
    let masks = |rate: f64, seed: u64| {
        Some(ClassMasks {
            passes: 3,
            rate,
            seed,
        })
    };
    let largest_gap = |a: &[Vec<f32>], b: &[Vec<f32>]| {
        a.iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let unmasked = probabilities(None);
    assert_eq!(unmasked.len(), set.len());
    // A rate that hides nothing is the unmasked pass; one that hides is not.
    assert!(largest_gap(&probabilities(masks(1e-12, 0)), &unmasked) < 1e-5);
    let hidden = probabilities(masks(0.6, 7));
    assert!(largest_gap(&hidden, &unmasked) > 1e-2);
    // The same seed draws the same masks; another seed draws others.
    assert_eq!(probabilities(masks(0.6, 7)), hidden);
    assert!(largest_gap(&probabilities(masks(0.6, 8)), &hidden) > 1e-4);
    for p in &hidden {
        assert!(
            (p.iter().sum::<f32>() - 1.0).abs() < 1e-4,
            "a mean of distributions"
        );
    }
}

#[test]
fn held_class_dropout_hides_a_held_object_at_every_step_and_nothing_else() {
    use manigraph_model::network::held_class_keep;
    let _torch = seeded_torch(3);
    let (ds, set) = maniac_test_windows(4);
    let refs: Vec<_> = set.graphs.iter().take(64).map(|g| (g, None)).collect();
    let batch = Batch::new(&refs, &ds.schema, 26);
    let held: Vec<f32> = Vec::try_from(batch.node_held.squeeze_dim(1)).expect("held column");
    assert!(held.iter().any(|&h| h > 0.5), "some window holds an object");
    assert!(
        held.iter().any(|&h| h < 0.5),
        "and some objects are not held"
    );
    let keep = |rate: f64| -> Vec<f32> {
        Vec::try_from(held_class_keep(&batch, rate).squeeze_dim(1)).expect("mask")
    };
    // Rate 1 hides exactly the held nodes; rate 0 hides nothing.
    let all = keep(1.0);
    assert_eq!(all, held.iter().map(|h| 1.0 - h).collect::<Vec<_>>());
    assert!(keep(0.0).iter().all(|&k| k == 1.0));
    // Rate 0.5: one draw per object, so every node of an object agrees, and some held
    // objects are hidden while others are not.
    let half = keep(0.5);
    let objects: Vec<i64> = Vec::try_from(&batch.node_object).expect("objects");
    let mut drawn = std::collections::HashMap::new();
    for ((object, k), h) in objects.iter().zip(&half).zip(&held) {
        assert!(*h > 0.5 || *k == 1.0, "an object not held is never hidden");
        assert_eq!(*drawn.entry(*object).or_insert(*k), *k, "object {object}");
    }
    let held_draws: Vec<f32> = objects
        .iter()
        .zip(&held)
        .filter(|(_, h)| **h > 0.5)
        .map(|(o, _)| drawn[o])
        .collect();
    assert!(held_draws.contains(&0.0) && held_draws.contains(&1.0));
}

/// The held-role block speaks only for held objects: a window's logits move when the block's
/// weights do only if it holds something, and with `held_role_dropout` 1 a training pass is
/// the pass with no object held (the block empty everywhere).
#[test]
fn the_held_role_block_reads_held_objects_and_its_dropout_empties_it() {
    let _torch = seeded_torch(9);
    let (ds, set) = maniac_test_windows(4);
    let schema = &ds.schema;
    let refs: Vec<_> = set.graphs.iter().take(48).map(|g| (g, None)).collect();
    let model = ModelConfig {
        head: ActionHead::TemporalGru,
        head_dropout: 0.0,
        held_role_classes: true,
        held_role_dropout: 1.0,
        ..Default::default()
    };
    let vs = nn::VarStore::new(Device::Cpu);
    let mut net = SceneGraphNet::new(
        &vs.root(),
        &model,
        NetworkShape {
            window: 4,
            ..shape(schema, 26)
        },
        true,
    )
    .expect("network");
    let batch = net.batch(&refs, schema);
    let logits = |net: &SceneGraphNet, batch: &Batch, train: bool| -> Vec<f32> {
        let out = net.forward_t(batch, train);
        Vec::try_from(out.action_logits.expect("a head").flatten(0, -1)).expect("floats")
    };
    let mut nobody_holds = net.batch(&refs, schema);
    nobody_holds.node_held = nobody_holds.node_held.zeros_like();
    // Dropout 1 in training: the block is empty, as if nothing were held.
    let dropped = logits(&net, &batch, true);
    net.config.held_role_dropout = 0.0;
    let unheld = logits(&net, &nobody_holds, true);
    let kept = logits(&net, &batch, true);
    let gap = |a: &[f32], b: &[f32]| a.iter().zip(b).fold(0f32, |m, (x, y)| m.max((x - y).abs()));
    assert!(gap(&dropped, &unheld) < 1e-5, "{}", gap(&dropped, &unheld));
    assert!(gap(&kept, &unheld) > 1e-4, "the block changed nothing");
    // At inference the block is always there: dropout does not touch it.
    net.config.held_role_dropout = 1.0;
    let inferred = logits(&net, &batch, false);
    net.config.held_role_dropout = 0.0;
    assert!(gap(&inferred, &logits(&net, &batch, false)) < 1e-6);
}

#[test]
fn a_class_blind_network_ignores_the_held_class_and_its_prior_adds_the_table_rows() {
    use manigraph_model::held_prior::{held_classes, prior_logits};
    let _torch = seeded_torch(5);
    let (ds, set) = maniac_test_windows(4);
    let schema = &ds.schema;
    let window = set
        .graphs
        .iter()
        .find(|g| !held_classes(g, schema).is_empty())
        .expect("a test window holds an object");
    let held = manigraph_core::features::held_instances(window, schema);
    let held_instance = window
        .objects
        .iter()
        .zip(&held)
        .find(|(_, h)| **h)
        .map(|(o, _)| o.instance.clone())
        .expect("a held instance");
    // The same window with the held object named as another class at every step.
    let mut renamed = window.clone();
    for object in renamed
        .objects
        .iter_mut()
        .filter(|o| o.instance == held_instance)
    {
        object.class = (object.class + 1) % schema.objects.len() as u16;
    }
    let network = |config: &ModelConfig| {
        let vs = nn::VarStore::new(Device::Cpu);
        let net = SceneGraphNet::new(&vs.root(), config, shape(schema, 0), true).expect("network");
        (vs, net)
    };
    let log_probs = |net: &SceneGraphNet, g: &manigraph_core::SceneGraph| -> Vec<f32> {
        let batch = net.batch(&[(g, None)], schema);
        let probs = net.predict_proba(&batch).expect("head");
        Vec::try_from(probs.log().flatten(0, -1)).expect("floats")
    };
    let largest_gap = |a: &[f32], b: &[f32]| {
        a.iter()
            .zip(b)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0f32, f32::max)
    };
    let seeing = ModelConfig {
        head: ActionHead::TemporalGru,
        ..Default::default()
    };
    let (_seeing_vs, seeing_net) = network(&seeing);
    assert!(
        largest_gap(
            &log_probs(&seeing_net, window),
            &log_probs(&seeing_net, &renamed)
        ) > 1e-6,
        "a network that sees classes reads the renamed held object"
    );
    let blind = ModelConfig {
        held_class_blind: true,
        ..seeing.clone()
    };
    let with_prior = ModelConfig {
        held_class_prior_weight: 0.5,
        ..blind.clone()
    };
    let (prior_vs, mut prior_net) = network(&with_prior);
    // The blind network takes the prior network's weights (all but the prior's buffer).
    let (mut blind_vs, blind_net) = network(&blind);
    blind_vs.copy(&prior_vs).expect("same weights");
    let plain = log_probs(&blind_net, window);
    assert!(largest_gap(&plain, &log_probs(&blind_net, &renamed)) < 1e-6);

    // The same weights with the prior: the log-probabilities move by the rows of the held
    // classes (up to the softmax's shift, the same for every action).
    let actions = schema.actions.len();
    let table: Vec<f32> = (0..schema.objects.len() * actions)
        .map(|i| -0.2 * ((i * 5) % 17) as f32)
        .collect();
    prior_net.set_held_class_prior(&table).expect("prior");
    let moved: Vec<f32> = log_probs(&prior_net, window)
        .iter()
        .zip(&plain)
        .map(|(a, b)| a - b)
        .collect();
    let expected = prior_logits(&table, actions, &held_classes(window, schema), 0.5);
    let shift = moved[0] - expected[0];
    assert!(
        expected.iter().any(|&e| (e - expected[0]).abs() > 1e-3),
        "the table moves some action"
    );
    for (m, e) in moved.iter().zip(&expected) {
        assert!((m - e - shift).abs() < 1e-4, "{moved:?} vs {expected:?}");
    }
    // A table of the wrong size is refused, naming the sizes.
    let e = prior_net
        .set_held_class_prior(&[0.0; 3])
        .expect_err("wrong size");
    assert!(e.to_string().contains("3 cells"), "{e}");
}

#[test]
fn the_held_class_prior_counts_the_datasets_own_training_demonstrations_once() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC loads");
    let config = TrainConfig::from_yaml_str(
        "dataset: maniac\nroot: maniac\nwindow: 4\ntime_reversed_pairs: [[put on top, take down]]\n",
    )
    .expect("yaml");
    let data = manigraph_model::data::prepare(&config).expect("prepared");
    let training = ds.sequences(Split::Training);
    let counts = &data.held_class_counts;
    // One count per demonstration and action: the reversed copies are not counted.
    for (action, name) in ds.schema.actions.names().iter().enumerate() {
        let demonstrations = training
            .iter()
            .filter(|s| s.labels.first().copied().flatten() == Some(action as u16))
            .count();
        assert_eq!(counts.demonstrations[action], demonstrations, "{name}");
        let row = &counts.holding[action * counts.classes..(action + 1) * counts.classes];
        assert!(row.iter().all(|&n| n <= demonstrations), "{name}: {row:?}");
        assert!(
            demonstrations == 0 || row.iter().any(|&n| n > 0),
            "{name}: no demonstration holds anything"
        );
    }
}

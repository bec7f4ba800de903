//! The online predictor (messages in, one window at a time) says exactly what offline
//! evaluation says about the same windows, with the committed model.

use manigraph_bridge::{message_from_graph, nanos_to_time};
use manigraph_core::settings::maniac_dir;
use manigraph_datasets::maniac::{ManiacDataset, Split};
use manigraph_gnn_predictor::{Engine, Predictor, PredictorConfig, PredictorError};
use manigraph_model::data::WindowSet;
use manigraph_model::evaluate::{Evaluation, Prediction, evaluate};
use manigraph_model::manifest::TrainedModel;
use manigraph_model::smoothing::smooth_predictions;
use manigraph_msgs::ActionPrediction;

fn committed_model() -> TrainedModel {
    let dir =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../models/maniac-ours-action-w4");
    TrainedModel::load(&dir).unwrap_or_else(|e| panic!("committed model: {e}"))
}

/// The offline evaluation of the committed model on the test split's demo-bounded windows.
fn offline_test_evaluation(ds: &ManiacDataset, model: &TrainedModel) -> Evaluation {
    let sequences = ds.sequences(Split::Test);
    let mut offline_set = WindowSet::default();
    let planned = manigraph_core::window::plan_windows(
        &sequences,
        model.manifest.window,
        manigraph_core::window::WindowMode::DemoBounded,
    );
    for w in &planned {
        offline_set.graphs.push(manigraph_core::window::materialise(
            &sequences,
            w,
            ds.schema.temporal_relation,
        ));
        offline_set.labels.push(w.label);
    }
    evaluate(&model.net, &offline_set, &ds.schema, 64)
}

/// Every test keyframe as a message, one demonstration after the other (a new recording id
/// starts a new window by itself), through a predictor with `config` and the committed model.
fn online_test_predictions(ds: &ManiacDataset, config: &PredictorConfig) -> Vec<ActionPrediction> {
    online_test_predictions_of(ds, config, committed_model())
}

/// [`online_test_predictions`] with `model`.
fn online_test_predictions_of(
    ds: &ManiacDataset,
    config: &PredictorConfig,
    model: TrainedModel,
) -> Vec<ActionPrediction> {
    let mut predictor = Predictor::new(config, model).expect("predictor");
    let mut online = Vec::new();
    for s in &ds.sequences(Split::Test) {
        for (k, g) in s.graphs.iter().enumerate() {
            let msg = message_from_graph(
                g,
                &ds.schema,
                nanos_to_time(1_000_000 * (k as i64 + 1)),
                true,
            );
            if let Some(p) = predictor.process(&msg).expect("valid message") {
                online.push(p);
            }
        }
    }
    online
}

fn assert_same_predictions(online: &[ActionPrediction], offline: &[Prediction], what: &str) {
    assert_eq!(online.len(), offline.len(), "{what}");
    for (on, off) in online.iter().zip(offline) {
        assert_eq!(on.labels[off.predicted], on.action, "{what}");
        let diff = on
            .probabilities
            .iter()
            .zip(&off.probabilities)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0f32, f32::max);
        assert!(diff < 1e-5, "{what}: online and offline differ by {diff}");
    }
}

#[test]
fn online_predictions_equal_offline_evaluation() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC");
    let model = committed_model();
    let offline = offline_test_evaluation(&ds, &model);
    for engine in [Engine::PlainRust, Engine::Tch] {
        let config = PredictorConfig {
            engine,
            ..PredictorConfig::default()
        };
        let online = online_test_predictions(&ds, &config);
        assert!(
            online
                .iter()
                .all(|p| p.window_size as usize == model.manifest.window)
        );
        assert_same_predictions(&online, &offline.predictions, &format!("{engine:?}"));
    }
}

#[test]
fn online_time_in_view_equals_the_offline_count() {
    // A model that reads each node's time in view (one short epoch: what matters is that the
    // online and offline inputs are the same, not how good the model is).
    let config = manigraph_model::config::TrainConfig::from_yaml_str(&format!(
        "dataset: maniac\nroot: {}\nwindow: 4\nepochs: 1\nbatch_size: 64\nmodel:\n  seen_for_features: true\n",
        maniac_dir().display()
    ))
    .expect("config");
    let data = manigraph_model::data::prepare(&config).expect("MANIAC windows");
    let mut model = manigraph_model::train::train(&config, &data, "seen-for-test", false)
        .expect("training")
        .model;
    // Saved and loaded once per engine, as the node loads its model.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("seen-for-model");
    model.save(&dir).expect("saving the model");
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC");
    let offline = offline_test_evaluation(&ds, &model);
    // Some test windows hold objects that came into view after their demonstration began.
    let sequences = ds.sequences(Split::Test);
    let planned = manigraph_core::window::plan_windows(
        &sequences,
        4,
        manigraph_core::window::WindowMode::DemoBounded,
    );
    assert!(planned.iter().any(|w| {
        manigraph_core::window::materialise(&sequences, w, ds.schema.temporal_relation)
            .objects
            .iter()
            .any(|o| manigraph_core::features::seen_for_bucket(o.seen_for) < 6)
    }));
    for engine in [Engine::PlainRust, Engine::Tch] {
        let config = PredictorConfig {
            engine,
            ..PredictorConfig::default()
        };
        let loaded = TrainedModel::load(&dir).expect("loading the model");
        let online = online_test_predictions_of(&ds, &config, loaded);
        assert_same_predictions(&online, &offline.predictions, &format!("{engine:?}"));
    }
}

#[test]
fn smoothed_online_predictions_equal_the_smoothed_offline_evaluation() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC");
    let mut offline = offline_test_evaluation(&ds, &committed_model());
    let plain: Vec<usize> = offline.predictions.iter().map(|p| p.predicted).collect();
    smooth_predictions(&mut offline.predictions, 0.75).expect("valid decay");
    let config = PredictorConfig {
        smoothing_decay: 0.75,
        ..PredictorConfig::default()
    };
    assert_same_predictions(
        &online_test_predictions(&ds, &config),
        &offline.predictions,
        "decay 0.75",
    );
    // Smoothing changes some windows' actions (otherwise this test would show nothing).
    let changed = plain
        .iter()
        .zip(&offline.predictions)
        .filter(|(a, b)| **a != b.predicted)
        .count();
    assert!(changed > 0, "smoothing changed no window");
    let bad = PredictorConfig {
        smoothing_decay: 1.0,
        ..PredictorConfig::default()
    };
    let e = Predictor::new(&bad, committed_model()).err();
    assert!(
        matches!(&e, Some(PredictorError::Smoothing(m)) if m.contains("below 1")),
        "{e:?}"
    );
}

#[test]
fn bad_and_out_of_order_messages_are_errors_and_the_predictor_goes_on() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC");
    let mut predictor =
        Predictor::new(&PredictorConfig::default(), committed_model()).expect("predictor");
    let graphs = &ds.sequences(Split::Test)[0].graphs;
    let msg = |k: usize, stamp: i64| {
        message_from_graph(&graphs[k], &ds.schema, nanos_to_time(stamp), true)
    };
    let mut bad = msg(0, 10);
    bad.objects[0].class_name = "Spaceship".into();
    assert!(matches!(
        predictor.process(&bad),
        Err(PredictorError::BadMessage(_))
    ));
    let mut outputs = 0;
    for k in 0..6 {
        outputs += usize::from(
            predictor
                .process(&msg(k, 100 + k as i64))
                .expect("valid")
                .is_some(),
        );
    }
    assert_eq!(outputs, 6 - predictor.window() + 1);
    assert!(matches!(
        predictor.process(&msg(6, 50)),
        Err(PredictorError::OutOfOrder { .. })
    ));
    // Not a keyframe: ignored by default.
    let mut not_key = msg(6, 500);
    not_key.keyframe = false;
    assert_eq!(predictor.process(&not_key), Ok(None));
    assert!(predictor.process(&msg(6, 600)).expect("valid").is_some());
    let e = Predictor::new(
        &PredictorConfig {
            window: 3,
            ..Default::default()
        },
        committed_model(),
    )
    .err();
    assert!(matches!(e, Some(PredictorError::WindowMismatch { .. })));
    let _: PredictorConfig = serde_yaml_ng::from_str("keyframes_only: false\n").expect("yaml");
    assert!(serde_yaml_ng::from_str::<PredictorConfig>("keyframe_only: false\n").is_err());
}

#[test]
fn an_ensemble_predictor_publishes_the_mean_of_its_members() {
    let ds = ManiacDataset::load(&maniac_dir()).expect("MANIAC");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../models/maniac-ours-ensemble-w4");
    let (id, members) = manigraph_model::manifest::load_models(&dir).expect("ensemble");
    let count = members.len();
    let config = PredictorConfig::default();
    let mut ensemble = Predictor::ensemble(&config, id, members).expect("ensemble predictor");
    let (_, again) = manigraph_model::manifest::load_models(&dir).expect("ensemble");
    let mut singles: Vec<Predictor> = again
        .into_iter()
        .map(|m| Predictor::new(&config, m).expect("member predictor"))
        .collect();
    let sequences = ds.sequences(Split::Test);
    let mut published = 0;
    for s in sequences.iter().take(4) {
        for (k, g) in s.graphs.iter().enumerate() {
            let msg = message_from_graph(
                g,
                &ds.schema,
                nanos_to_time(1_000_000 * (k as i64 + 1)),
                true,
            );
            let mean = ensemble.process(&msg).expect("valid message");
            let each: Vec<_> = singles
                .iter_mut()
                .map(|p| p.process(&msg).expect("valid message"))
                .collect();
            let Some(mean) = mean else {
                assert!(
                    each.iter().all(Option::is_none),
                    "members publish with the ensemble"
                );
                continue;
            };
            assert_eq!(mean.model_id, "ours-ensemble-w4");
            for (label, &p) in mean.probabilities.iter().enumerate() {
                let expected: f32 = each
                    .iter()
                    .map(|m| m.as_ref().expect("member prediction").probabilities[label])
                    .sum::<f32>()
                    / count as f32;
                assert!(
                    (p - expected).abs() < 1e-6,
                    "label {label}: {p} vs {expected}"
                );
            }
            published += 1;
        }
    }
    assert!(published > 10, "{published} windows");
    // Members of different windows cannot be averaged window by window.
    let w2 = TrainedModel::load(
        &std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../models/maniac-ours-action-w2"),
    )
    .expect("w2");
    let e = Predictor::ensemble(&config, "mixed".into(), vec![committed_model(), w2])
        .err()
        .expect("mixed windows");
    assert!(matches!(e, PredictorError::EnsembleMismatch(_)), "{e}");
}

//! What a pipeline run produced, seen from outside: scene graphs scored against the
//! ground truth (instances matched to the true ones by position), keyframes, predictions (one is due per window of W keyframes), and the
//! latency from a colour image's arrival to the arrival of the graph and the prediction
//! with its capture stamp.

use std::collections::BTreeMap;
use std::time::Instant;

use manigraph_msgs::{ActionPrediction, SceneGraph};
use serde::Serialize;

use crate::compare::{Agreement, match_by_position, relation_differences};
use crate::truth::DemoTruth;

/// Graph instances are matched to true ones within this distance (detectors number
/// same-class instances their own way).
const MATCH_DISTANCE_M: f64 = 0.10;

/// Percentiles of a set of latencies (microseconds).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    pub count: usize,
    pub p50_us: u64,
    pub p99_us: u64,
    pub max_us: u64,
}

fn percentiles(mut values: Vec<u64>) -> Option<Percentiles> {
    if values.is_empty() {
        return None;
    }
    values.sort_unstable();
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    Some(Percentiles {
        count: values.len(),
        p50_us: at(0.5),
        p99_us: at(0.99),
        max_us: at(1.0),
    })
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PredictionSeen {
    pub stamp_ns: i64,
    pub action: String,
    pub confidence: f32,
}

#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProbeReport {
    pub recording_id: String,
    pub action: String,
    pub truth_frames: usize,
    pub images: usize,
    pub graphs: usize,
    /// Graphs whose touching relations equal the truth of their frame.
    pub relations: Agreement,
    /// Over the graphs: how often each true touching pair was missing, and each pair the
    /// truth does not have was there.
    pub missing_pairs: BTreeMap<String, usize>,
    pub extra_pairs: BTreeMap<String, usize>,
    /// Graphs with no truth frame at their stamp.
    pub graphs_without_truth: usize,
    pub keyframes: usize,
    pub window: usize,
    pub expected_predictions: usize,
    pub predictions: Vec<PredictionSeen>,
    pub image_to_graph: Option<Percentiles>,
    pub image_to_prediction: Option<Percentiles>,
    /// Graphs per second between the first and the last graph.
    pub graph_rate_hz: Option<f64>,
    /// How well the graphs' objects (and hand) follow the truth, by instance id.
    pub objects: Vec<ObjectScore>,
}

/// One true instance across the graphs that have a truth frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObjectScore {
    pub instance_id: String,
    /// Graphs with a truth frame in which the instance is visible (at least one pixel).
    pub frames: usize,
    /// Of those, graphs that contain this instance.
    pub found: usize,
    /// Graphs that contain the instance while it is out of view or hidden.
    pub found_while_hidden: usize,
    /// Distance of its graph position from the truth (cm), over the graphs that have it.
    pub position_error_cm_median: Option<f64>,
    pub position_error_cm_p90: Option<f64>,
}

#[derive(Debug, Clone, Default)]
struct ObjectTally {
    frames: usize,
    found_while_hidden: usize,
    errors_cm: Vec<f64>,
}

fn quantile(sorted: &[f64], q: f64) -> Option<f64> {
    (!sorted.is_empty()).then(|| sorted[((sorted.len() - 1) as f64 * q).round() as usize])
}

pub struct PipelineProbe {
    truth: Option<DemoTruth>,
    window: usize,
    image_arrivals: BTreeMap<i64, Instant>,
    images: usize,
    graphs: usize,
    relations: Agreement,
    missing_pairs: BTreeMap<String, usize>,
    extra_pairs: BTreeMap<String, usize>,
    graphs_without_truth: usize,
    keyframes: usize,
    predictions: Vec<PredictionSeen>,
    to_graph_us: Vec<u64>,
    to_prediction_us: Vec<u64>,
    first_graph: Option<Instant>,
    last_graph: Option<Instant>,
    objects: BTreeMap<String, ObjectTally>,
}

fn since(start: Option<&Instant>, at: Instant) -> Option<u64> {
    start.map(|s| u64::try_from(at.saturating_duration_since(*s).as_micros()).unwrap_or(u64::MAX))
}

impl PipelineProbe {
    pub fn new(truth: Option<DemoTruth>, window: usize) -> Self {
        Self {
            truth,
            window: window.max(1),
            image_arrivals: BTreeMap::new(),
            images: 0,
            graphs: 0,
            relations: Agreement::default(),
            missing_pairs: BTreeMap::new(),
            extra_pairs: BTreeMap::new(),
            graphs_without_truth: 0,
            keyframes: 0,
            predictions: Vec::new(),
            to_graph_us: Vec::new(),
            to_prediction_us: Vec::new(),
            first_graph: None,
            last_graph: None,
            objects: BTreeMap::new(),
        }
    }

    pub fn on_image(&mut self, stamp_ns: i64, at: Instant) {
        self.images += 1;
        self.image_arrivals.entry(stamp_ns).or_insert(at);
    }

    pub fn on_graph(&mut self, graph: &SceneGraph, at: Instant) {
        self.graphs += 1;
        self.first_graph.get_or_insert(at);
        self.last_graph = Some(at);
        let stamp = graph.header.stamp.to_nanos();
        if let Some(us) = since(self.image_arrivals.get(&stamp), at) {
            self.to_graph_us.push(us);
        }
        if graph.keyframe {
            self.keyframes += 1;
        }
        if let Some(truth) = &self.truth {
            match truth.frame_at(stamp) {
                Some(frame) => {
                    let (missing, extra) = relation_differences(graph, frame, MATCH_DISTANCE_M);
                    self.relations.add(missing.is_empty() && extra.is_empty());
                    for pair in missing {
                        *self.missing_pairs.entry(pair.join("-")).or_default() += 1;
                    }
                    for pair in extra {
                        *self.extra_pairs.entry(pair.join("-")).or_default() += 1;
                    }
                    let names = match_by_position(graph, frame, MATCH_DISTANCE_M);
                    for true_box in frame.objects.iter().chain([&frame.hand]) {
                        let tally = self
                            .objects
                            .entry(true_box.instance_id.clone())
                            .or_default();
                        let seen = graph
                            .objects
                            .iter()
                            .find(|o| names.get(&o.instance_id) == Some(&true_box.instance_id));
                        if true_box.visible_pixels == 0 {
                            tally.found_while_hidden += usize::from(seen.is_some());
                            continue;
                        }
                        tally.frames += 1;
                        if let Some(seen) = seen {
                            let p = &seen.pose.position;
                            let [x, y, z] = true_box.position;
                            tally
                                .errors_cm
                                .push((p.x - x).hypot(p.y - y).hypot(p.z - z) * 100.0);
                        }
                    }
                }
                None => self.graphs_without_truth += 1,
            }
        }
    }

    pub fn on_prediction(&mut self, prediction: &ActionPrediction, at: Instant) {
        let stamp = prediction.header.stamp.to_nanos();
        if let Some(us) = since(self.image_arrivals.get(&stamp), at) {
            self.to_prediction_us.push(us);
        }
        self.predictions.push(PredictionSeen {
            stamp_ns: stamp,
            action: prediction.action.clone(),
            confidence: prediction.confidence,
        });
    }

    pub fn report(&self) -> ProbeReport {
        let graph_rate_hz = match (self.first_graph, self.last_graph) {
            (Some(first), Some(last)) if self.graphs > 1 => {
                let seconds = last.duration_since(first).as_secs_f64();
                (seconds > 0.0).then(|| (self.graphs - 1) as f64 / seconds)
            }
            _ => None,
        };
        ProbeReport {
            recording_id: self
                .truth
                .as_ref()
                .map(|t| t.recording_id.clone())
                .unwrap_or_default(),
            action: self
                .truth
                .as_ref()
                .map(|t| t.action.clone())
                .unwrap_or_default(),
            truth_frames: self.truth.as_ref().map_or(0, |t| t.frames.len()),
            images: self.images,
            graphs: self.graphs,
            relations: self.relations,
            missing_pairs: self.missing_pairs.clone(),
            extra_pairs: self.extra_pairs.clone(),
            graphs_without_truth: self.graphs_without_truth,
            keyframes: self.keyframes,
            window: self.window,
            expected_predictions: (self.keyframes + 1).saturating_sub(self.window),
            predictions: self.predictions.clone(),
            image_to_graph: percentiles(self.to_graph_us.clone()),
            image_to_prediction: percentiles(self.to_prediction_us.clone()),
            graph_rate_hz,
            objects: self
                .objects
                .iter()
                .map(|(id, tally)| {
                    let mut errors = tally.errors_cm.clone();
                    errors.sort_by(f64::total_cmp);
                    ObjectScore {
                        instance_id: id.clone(),
                        frames: tally.frames,
                        found: errors.len(),
                        found_while_hidden: tally.found_while_hidden,
                        position_error_cm_median: quantile(&errors, 0.5),
                        position_error_cm_p90: quantile(&errors, 0.9),
                    }
                })
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use manigraph_msgs::{Header, Time};

    #[test]
    fn predictions_are_due_once_per_window_of_keyframes() {
        let mut probe = PipelineProbe::new(None, 4);
        let start = Instant::now();
        for (i, keyframe) in [true, false, true, true, false, true, true]
            .into_iter()
            .enumerate()
        {
            let stamp = Time::from_nanos(i as i64 * 1000);
            probe.on_image(stamp.to_nanos(), start);
            let graph = SceneGraph {
                header: Header {
                    stamp,
                    ..Header::default()
                },
                keyframe,
                ..SceneGraph::default()
            };
            probe.on_graph(&graph, start + std::time::Duration::from_micros(10));
        }
        let report = probe.report();
        assert_eq!((report.graphs, report.keyframes), (7, 5));
        assert_eq!(report.expected_predictions, 2);
        let latency = report.image_to_graph.expect("latencies");
        assert_eq!((latency.count, latency.p50_us), (7, 10));
        assert_eq!(
            percentiles(vec![5, 1, 3]).map(|p| (p.p50_us, p.max_us)),
            Some((3, 5))
        );
    }
}

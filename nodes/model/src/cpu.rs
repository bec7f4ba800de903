//! The action branch of a trained [`SceneGraphNet`] as plain Rust (no libtorch call per
//! window): the same arithmetic, in f32, for one window at a time. libtorch spends most of
//! a batch-1 forward in per-operator overhead (~150 small ops); this path is what the online
//! predictor runs. `tests/model.rs` checks it against the tch forward on real windows.
//!
//! Pre-processing (featurisation) is shared with training (`manigraph_core::features`);
//! post-processing is the softmax.

// The caches are looked up a few hundred times per window with short keys: foldhash (seeded
// per process like std's SipHash, several times faster on such keys).
use foldhash::HashMap;
use std::sync::Arc;

use manigraph_core::features::GraphTensors;
use manigraph_core::{ClassId, RelationId, RelationSet, SceneGraph, SceneObject, Schema};
use ndarray::{Array1, Array2};
use tch::Tensor;

use crate::config::{Readout, SUM_READOUT_SCALE};
use crate::network::{Head, SceneGraphNet};
use crate::recurrent::{Cell, Recurrent};

fn host(t: &Tensor) -> Vec<f32> {
    Vec::<f32>::try_from(t.detach().contiguous().flatten(0, -1)).unwrap_or_default()
}

/// `y = x W^T + b` with W stored transposed (`[in, out]`) so the inner loop runs along
/// contiguous outputs.
#[derive(Debug, Clone)]
struct Dense {
    inputs: usize,
    outputs: usize,
    weight_t: Vec<f32>,
    bias: Vec<f32>,
}

impl Dense {
    fn from_parts(weight: &Tensor, bias: Option<&Tensor>) -> Self {
        let size = weight.size();
        let (outputs, inputs) = (size[0] as usize, size[1] as usize);
        let w = host(weight);
        let mut weight_t = vec![0.0; inputs * outputs];
        for o in 0..outputs {
            for i in 0..inputs {
                weight_t[i * outputs + o] = w[o * inputs + i];
            }
        }
        Self {
            inputs,
            outputs,
            weight_t,
            bias: bias.map_or_else(|| vec![0.0; outputs], host),
        }
    }

    fn from_linear(l: &tch::nn::Linear) -> Self {
        Self::from_parts(&l.ws, l.bs.as_ref())
    }

    /// `out = b + x W^T` for one row.
    fn apply(&self, x: &[f32], out: &mut [f32]) {
        out.copy_from_slice(&self.bias);
        for (i, &xi) in x.iter().enumerate() {
            if xi != 0.0 {
                axpy(
                    xi,
                    &self.weight_t[i * self.outputs..(i + 1) * self.outputs],
                    out,
                );
            }
        }
    }
}

/// The elements of a freshly built `a` (a product, `from_shape_vec`: it owns exactly its
/// elements) in row-major order, without a copy when it is in that order.
fn standard_rows(a: Array2<f32>) -> Vec<f32> {
    let a = if a.is_standard_layout() {
        a
    } else {
        a.as_standard_layout().into_owned()
    };
    a.into_raw_vec_and_offset().0
}

/// `y += a * x`.
#[inline]
fn axpy(a: f32, x: &[f32], y: &mut [f32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * xi;
    }
}

fn relu(v: &mut [f32]) {
    for x in v {
        *x = x.max(0.0);
    }
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Edge network + NNConv with mean aggregation.
#[derive(Debug)]
struct Conv {
    edge_first: Dense,
    edge_second: Dense,
    /// Root weight transposed, `[cin, cout]`, and bias.
    root_t: Array2<f32>,
    root_bias: Array1<f32>,
    cin: usize,
    cout: usize,
    /// The edge network's `[cin, cout]` matrix per edge-feature vector seen so far: the
    /// weights are fixed at inference and categorical edge features take few values, so
    /// each is computed once for the life of the model.
    matrices: std::sync::Mutex<HashMap<Vec<u32>, Arc<Array2<f32>>>>,
    stacked: std::sync::Mutex<HashMap<Vec<u32>, Arc<Array2<f32>>>>,
}

impl Conv {
    fn new(c: &crate::layers::NnConv, e: &crate::layers::EdgeNetwork) -> Self {
        let root = Dense::from_linear(&c.root);
        let (cin, cout) = (c.in_channels as usize, c.out_channels as usize);
        Self {
            edge_first: Dense::from_linear(&e.first),
            edge_second: Dense::from_linear(&e.second),
            root_t: Array2::from_shape_vec((cin, cout), root.weight_t).unwrap_or_default(),
            root_bias: Array1::from(root.bias),
            cin,
            cout,
            matrices: std::sync::Mutex::new(HashMap::default()),
            stacked: std::sync::Mutex::new(HashMap::default()),
        }
    }

    fn matrix(&self, attr: &[f32]) -> Arc<Array2<f32>> {
        let key: Vec<u32> = attr.iter().map(|v| v.to_bits()).collect();
        if let Ok(cache) = self.matrices.lock()
            && let Some(m) = cache.get(&key)
        {
            return Arc::clone(m);
        }
        let mut hidden = vec![0.0; self.edge_first.outputs];
        self.edge_first.apply(attr, &mut hidden);
        relu(&mut hidden);
        let mut flat = vec![0.0; self.cin * self.cout];
        self.edge_second.apply(&hidden, &mut flat);
        // PyTorch's view([cin, cout]) of the edge network's output row.
        let matrix =
            Arc::new(Array2::from_shape_vec((self.cin, self.cout), flat).unwrap_or_default());
        if let Ok(mut cache) = self.matrices.lock() {
            cache.insert(key, Arc::clone(&matrix));
        }
        matrix
    }

    /// `x [N, cin]` -> `[N, cout]`: `root(x_i) + mean_{j -> i} x_j W(e_ji)`, by whichever of
    /// two exact orders of the same sums needs fewer row products for this window: with a
    /// few edge vectors one product `x [W_root | W_1 | ...]` (`N (1 + U)` rows, one large
    /// matrix product); with many (previous relations: about 7 per MANIAC window against 3)
    /// each (target, edge vector) group averaged first (`N + groups` rows, but one small
    /// product per edge vector and a pass over the sources). The factor 1.5 is that pass's
    /// cost, read off `manigraph bench` on MANIAC windows.
    fn forward(&self, x: &Array2<f32>, graph: &MessageGraph) -> Array2<f32> {
        let n = x.nrows();
        if 2 * n * (1 + graph.num_types) > 3 * (n + graph.groups.len()) {
            self.forward_grouped(x, graph)
        } else {
            self.forward_stacked(x, graph)
        }
    }

    /// `[W_root | W_1 | ... | W_U]`, `[cin, (1 + U) cout]`, for the window's edge vectors
    /// (cached per set of vectors: categorical edge features repeat from window to window).
    fn stacked(&self, graph: &MessageGraph) -> Arc<Array2<f32>> {
        let key: Vec<u32> = graph.unique_attr.iter().map(|v| v.to_bits()).collect();
        if let Ok(cache) = self.stacked.lock()
            && let Some(m) = cache.get(&key)
        {
            return Arc::clone(m);
        }
        let mut blocks = vec![self.root_t.view().to_owned()];
        for u in 0..graph.num_types {
            let attr = &graph.unique_attr[u * graph.edge_features..(u + 1) * graph.edge_features];
            blocks.push(self.matrix(attr).as_ref().clone());
        }
        let views: Vec<_> = blocks.iter().map(|b| b.view()).collect();
        let stacked = Arc::new(
            ndarray::concatenate(ndarray::Axis(1), &views).unwrap_or_else(|_| self.root_t.clone()),
        );
        if let Ok(mut cache) = self.stacked.lock() {
            cache.insert(key, Arc::clone(&stacked));
        }
        stacked
    }

    /// The stacked order: one matrix product gives every node's root term and its message
    /// under every edge vector (`x [W_root | W_1 | ... | W_U]`); each edge then adds its
    /// (source, type) block to its target.
    fn forward_stacked(&self, x: &Array2<f32>, graph: &MessageGraph) -> Array2<f32> {
        let cout = self.cout;
        let products = x.dot(self.stacked(graph).as_ref());
        let stride = products.ncols();
        let products = standard_rows(products);
        let n = x.nrows();
        let mut out = vec![0.0f32; n * cout];
        for (i, row) in out.chunks_exact_mut(cout).enumerate() {
            for ((o, p), b) in row
                .iter_mut()
                .zip(&products[i * stride..])
                .zip(&self.root_bias)
            {
                *o = p + b;
            }
        }
        let mut message = vec![0.0f32; cout];
        for group in &graph.groups {
            let block = (1 + group.edge_type) * cout;
            message.fill(0.0);
            for &s in graph.sources_of(group) {
                axpy(
                    1.0,
                    &products[s * stride + block..s * stride + block + cout],
                    &mut message,
                );
            }
            let target = &mut out[group.target * cout..(group.target + 1) * cout];
            axpy(graph.mean_scale(group), &message, target);
        }
        Array2::from_shape_vec((n, cout), out).unwrap_or_default()
    }

    /// The grouped order: a message is linear in its source row, so each (target, edge
    /// vector) group first averages its sources' rows (`sum_j x_j / in_degree`) and each edge
    /// vector's matrix then multiplies only the rows of its groups.
    fn forward_grouped(&self, x: &Array2<f32>, graph: &MessageGraph) -> Array2<f32> {
        let (cin, cout) = (self.cin, self.cout);
        let x = x.as_standard_layout();
        let rows = x.as_slice().unwrap_or_default();
        let mut out_rows = standard_rows(x.dot(&self.root_t));
        let bias = self.root_bias.as_slice().unwrap_or_default();
        let mut groups_of_type: Vec<Vec<&Group>> = vec![Vec::new(); graph.num_types];
        for group in &graph.groups {
            groups_of_type[group.edge_type].push(group);
        }
        for row in out_rows.chunks_exact_mut(cout) {
            axpy(1.0, bias, row);
        }
        for (edge_type, groups) in groups_of_type.iter().enumerate() {
            if groups.is_empty() {
                continue;
            }
            let mut means = vec![0.0f32; groups.len() * cin];
            for (mean, group) in means.chunks_exact_mut(cin).zip(groups) {
                for &s in graph.sources_of(group) {
                    axpy(1.0, &rows[s * cin..(s + 1) * cin], mean);
                }
                let scale = graph.mean_scale(group);
                mean.iter_mut().for_each(|v| *v *= scale);
            }
            let attr = &graph.unique_attr
                [edge_type * graph.edge_features..(edge_type + 1) * graph.edge_features];
            let means = Array2::from_shape_vec((groups.len(), cin), means).unwrap_or_default();
            let messages = standard_rows(means.dot(self.matrix(attr).as_ref()));
            for (message, group) in messages.chunks_exact(cout).zip(groups) {
                axpy(
                    1.0,
                    message,
                    &mut out_rows[group.target * cout..(group.target + 1) * cout],
                );
            }
        }
        Array2::from_shape_vec((x.nrows(), cout), out_rows).unwrap_or_default()
    }
}

#[derive(Debug, Clone)]
struct BatchNormEval {
    scale: Vec<f32>,
    shift: Vec<f32>,
}

impl BatchNormEval {
    fn apply(&self, v: &mut Array2<f32>) {
        let width = self.scale.len();
        if !v.is_standard_layout() {
            *v = v.as_standard_layout().into_owned();
        }
        let Some(rows) = v.as_slice_mut() else {
            return;
        };
        for row in rows.chunks_exact_mut(width) {
            for ((x, s), b) in row.iter_mut().zip(&self.scale).zip(&self.shift) {
                *x = *x * s + b;
            }
        }
    }
}

/// One recurrent layer (PyTorch gate order: LSTM i, f, g, o; GRU r, z, n).
#[derive(Debug, Clone)]
struct RecurrentLayer {
    input: Dense,
    hidden: Dense,
}

#[derive(Debug, Clone)]
struct RecurrentStack {
    cell: Cell,
    size: usize,
    layers: Vec<RecurrentLayer>,
}

impl RecurrentStack {
    fn new(r: &Recurrent) -> Self {
        let layers = r
            .weights
            .chunks(4)
            .map(|w| RecurrentLayer {
                input: Dense::from_parts(&w[0], Some(&w[2])),
                hidden: Dense::from_parts(&w[1], Some(&w[3])),
            })
            .collect();
        Self {
            cell: r.cell,
            size: r.hidden as usize,
            layers,
        }
    }

    /// Runs the sequence `steps [T, F]` from zero state; the last layer's final hidden state.
    fn last_hidden(&self, steps: &[Vec<f32>]) -> Vec<f32> {
        let h = self.size;
        let mut sequence: Vec<Vec<f32>> = steps.to_vec();
        for layer in &self.layers {
            let gates = layer.input.outputs;
            let (mut gi, mut gh) = (vec![0.0; gates], vec![0.0; gates]);
            let mut state = vec![0.0; h];
            let mut cell = vec![0.0; h];
            let mut outputs = Vec::with_capacity(sequence.len());
            for x in &sequence {
                layer.input.apply(x, &mut gi);
                layer.hidden.apply(&state, &mut gh);
                match self.cell {
                    Cell::Lstm => {
                        for k in 0..h {
                            let i = sigmoid(gi[k] + gh[k]);
                            let f = sigmoid(gi[h + k] + gh[h + k]);
                            let g = (gi[2 * h + k] + gh[2 * h + k]).tanh();
                            let o = sigmoid(gi[3 * h + k] + gh[3 * h + k]);
                            cell[k] = f * cell[k] + i * g;
                            state[k] = o * cell[k].tanh();
                        }
                    }
                    Cell::Gru => {
                        for k in 0..h {
                            let r = sigmoid(gi[k] + gh[k]);
                            let z = sigmoid(gi[h + k] + gh[h + k]);
                            let n = (gi[2 * h + k] + r * gh[2 * h + k]).tanh();
                            state[k] = (1.0 - z) * n + z * state[k];
                        }
                    }
                }
                outputs.push(state.clone());
            }
            sequence = outputs;
        }
        sequence.pop().unwrap_or_else(|| vec![0.0; h])
    }
}

#[derive(Debug, Clone)]
enum CpuHead {
    ThesisLstm {
        lstm: RecurrentStack,
        out: Dense,
        chunk: usize,
    },
    TemporalGru {
        gru: RecurrentStack,
        hidden: Dense,
        out: Dense,
        readout: Readout,
        /// Node -> attention score (`readout: mean-attention`).
        attention_gate: Option<Dense>,
    },
}

/// One (target, edge type) group of message edges; its sources are
/// `MessageGraph::sources[start..end]`.
#[derive(Debug, Clone)]
struct Group {
    target: usize,
    edge_type: usize,
    start: usize,
    end: usize,
}

/// The message edges of one window, grouped by (target, edge vector) in compressed form.
#[derive(Debug, Clone)]
struct MessageGraph {
    edge_features: usize,
    num_types: usize,
    unique_attr: Vec<f32>,
    groups: Vec<Group>,
    sources: Vec<usize>,
    in_degree: Vec<f32>,
    /// Messages averaged per (target, edge vector) group instead of per target
    /// (`message_aggregation: mean-per-edge-type`).
    per_edge_type: bool,
}

impl MessageGraph {
    /// Edge vectors are matched by linear search: a window has only a handful of them.
    fn new(messages: &GraphTensors, num_nodes: usize, per_edge_type: bool) -> Self {
        let r = messages.edge_features.max(1);
        let mut unique_attr: Vec<f32> = Vec::new();
        let edge_type: Vec<usize> = (0..messages.num_edges)
            .map(|k| {
                let row = &messages.edge_attr[k * r..(k + 1) * r];
                match unique_attr.chunks(r).position(|known| known == row) {
                    Some(u) => u,
                    None => {
                        unique_attr.extend_from_slice(row);
                        unique_attr.len() / r - 1
                    }
                }
            })
            .collect();
        let num_types = unique_attr.len() / r;
        // Count the edges of each (target, type), then lay their sources out contiguously.
        let mut counts = vec![0usize; num_nodes * num_types];
        let mut in_degree = vec![0.0f32; num_nodes];
        for (&t, &u) in messages.targets().iter().zip(&edge_type) {
            counts[t as usize * num_types + u] += 1;
            in_degree[t as usize] += 1.0;
        }
        let mut groups = Vec::new();
        let mut slot = vec![usize::MAX; counts.len()];
        let mut start = 0;
        for (key, &count) in counts.iter().enumerate() {
            if count > 0 {
                slot[key] = groups.len();
                groups.push(Group {
                    target: key / num_types,
                    edge_type: key % num_types,
                    start,
                    end: start,
                });
                start += count;
            }
        }
        let mut sources = vec![0usize; start];
        for ((&s, &t), &u) in messages
            .sources()
            .iter()
            .zip(messages.targets())
            .zip(&edge_type)
        {
            let group = &mut groups[slot[t as usize * num_types + u]];
            sources[group.end] = s as usize;
            group.end += 1;
        }
        for d in &mut in_degree {
            *d = d.max(1.0);
        }
        Self {
            edge_features: r,
            num_types,
            unique_attr,
            groups,
            sources,
            in_degree,
            per_edge_type,
        }
    }

    /// The weight of each message of `group` in its target's mean.
    fn mean_scale(&self, group: &Group) -> f32 {
        if self.per_edge_type {
            1.0 / (group.end - group.start).max(1) as f32
        } else {
            1.0 / self.in_degree[group.target]
        }
    }

    fn sources_of(&self, group: &Group) -> &[usize] {
        &self.sources[group.start..group.end]
    }
}

/// First-layer products `relu(encoder(input)) W` by (input id, edge-vector id), the ids
/// interned once per distinct vector; edge id `ROOT` is the root term (+ bias).
#[derive(Debug, Default)]
struct FirstLayerCache {
    input_ids: HashMap<Vec<u32>, u32>,
    edge_ids: HashMap<Vec<u32>, u32>,
    products: HashMap<(u32, u32), Arc<Vec<f32>>>,
}

const ROOT: u32 = u32::MAX;

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

fn intern(ids: &mut HashMap<Vec<u32>, u32>, v: &[f32]) -> u32 {
    let next = ids.len() as u32;
    *ids.entry(bits(v)).or_insert(next)
}

/// A window of `steps` graphs in which every object class of `schema` appears at every step
/// and every relation but the temporal one links some pairs: what the caches of
/// [`CpuActionModel`] need to hold before the first real window.
pub fn warm_up_window(schema: &Schema, steps: usize) -> SceneGraph {
    let classes = schema.objects.len();
    let graphs: Vec<SceneGraph> = (0..steps.max(1))
        .map(|step| {
            let mut graph = SceneGraph::new("warm_up", step as i64);
            graph.objects = (0..classes)
                .map(|class| SceneObject::new(format!("warm_up_{class}"), class as ClassId))
                .collect();
            let relations = (0..schema.relations.len())
                .map(|r| r as RelationId)
                .filter(|&r| r != schema.temporal_relation);
            // Each relation on its own pairs (offset 1, 2, ...), both directions.
            for (offset, relation) in relations.enumerate() {
                for i in 0..classes {
                    let j = (i + 1 + offset) % classes.max(1);
                    if j != i {
                        graph.add_relation(i, j, RelationSet::single(relation));
                        graph.add_relation(j, i, RelationSet::single(relation));
                    }
                }
            }
            graph
        })
        .collect();
    let refs: Vec<&SceneGraph> = graphs.iter().collect();
    manigraph_core::window::concat_window(&refs, schema.temporal_relation)
}

/// The action branch of a trained network, in plain Rust, for one window at a time.
#[derive(Debug)]
pub struct CpuActionModel {
    node_encoder: Dense,
    known_classes: Option<Vec<f32>>,
    /// `[C x K]` row-major class -> category one-hot and K (`class_categories`).
    class_categories: Option<(Vec<f32>, usize)>,
    step_features: usize,
    /// Appears / vanishes flags on the node input (`lifetime_features`).
    lifetime_features: bool,
    /// Time-in-view one-hot on the node input (`seen_for_features`).
    seen_for_features: bool,
    /// That one-hot only on nodes near a held object (`seen_for_near_held`).
    seen_for_near_held: bool,
    /// That one-hot only on nodes beside a held object (`seen_for_beside_held`).
    seen_for_beside_held: bool,
    /// The appears-beside-held flag on the node input (`appears_beside_held`).
    appears_beside_held: bool,
    /// The vanishes-beside-held flag on the node input (`vanishes_beside_held`).
    vanishes_beside_held: bool,
    /// Each node's box against the acting hand's on the node input (`box_features`).
    box_features: bool,
    /// Which box quantities that block holds.
    box_frame: crate::config::BoxFrame,
    /// Held objects get the zero class vector (`held_class_blind`).
    held_class_blind: bool,
    /// The class one-hot again, for held objects only (`held_role_classes`).
    held_role_classes: bool,
    /// `[C x A]` log p(held class | action) and its weight (`held_class_prior_weight`).
    held_class_prior: Option<(Vec<f32>, f32)>,
    conv1: Conv,
    norm: BatchNormEval,
    /// `extra_convolutions`: residual convolutions between the two.
    extra_convs: Vec<Conv>,
    conv2: Conv,
    head: CpuHead,
    messages: crate::batch::MessageOptions,
    /// `message_aggregation: mean-per-edge-type`.
    per_edge_type_mean: bool,
    /// `relu(encoder(input)) W` per (node input, edge vector or root): see `first_layer`.
    first_layer_cache: std::sync::Mutex<FirstLayerCache>,
}

impl CpuActionModel {
    /// Copies the weights out of `net`; `None` when the network has no action head.
    pub fn new(net: &SceneGraphNet, schema: &Schema) -> Option<Self> {
        let head = match net.head.as_ref()? {
            Head::ThesisLstm { lstm, out, chunk } => CpuHead::ThesisLstm {
                lstm: RecurrentStack::new(lstm),
                out: Dense::from_linear(out),
                chunk: *chunk as usize,
            },
            Head::TemporalGru {
                gru,
                hidden,
                out,
                attention_gate,
            } => CpuHead::TemporalGru {
                gru: RecurrentStack::new(gru),
                hidden: Dense::from_linear(hidden),
                out: Dense::from_linear(out),
                readout: net.config.readout,
                attention_gate: attention_gate.as_ref().map(Dense::from_linear),
            },
        };
        let second = net.second_edge_net.as_ref().unwrap_or(&net.edge_net);
        // Eval-mode batch norm folded into one scale and shift per channel.
        let (mean, var) = (host(&net.norm.running_mean), host(&net.norm.running_var));
        let weight = net
            .norm
            .ws
            .as_ref()
            .map_or_else(|| vec![1.0; mean.len()], host);
        let bias = net
            .norm
            .bs
            .as_ref()
            .map_or_else(|| vec![0.0; mean.len()], host);
        let eps = 1e-5f32;
        let scale: Vec<f32> = weight
            .iter()
            .zip(&var)
            .map(|(w, v)| w / (v + eps).sqrt())
            .collect();
        let shift = bias
            .iter()
            .zip(&mean)
            .zip(&scale)
            .map(|((b, m), s)| b - m * s)
            .collect();
        Some(Self {
            node_encoder: Dense::from_linear(&net.node_encoder),
            known_classes: net.known_classes.as_ref().map(host),
            class_categories: net
                .class_categories
                .as_ref()
                .map(|table| (host(table), table.size()[1] as usize)),
            step_features: if net.config.step_features {
                net.shape.window as usize
            } else {
                0
            },
            lifetime_features: net.config.lifetime_features,
            seen_for_features: net.config.seen_for_features,
            seen_for_near_held: net.config.seen_for_near_held,
            seen_for_beside_held: net.config.seen_for_beside_held,
            appears_beside_held: net.config.appears_beside_held,
            vanishes_beside_held: net.config.vanishes_beside_held,
            box_features: net.config.box_features,
            box_frame: net.config.box_frame,
            held_class_blind: net.config.held_class_blind,
            held_role_classes: net.config.held_role_classes,
            held_class_prior: net
                .held_class_log_prior
                .as_ref()
                .map(|table| (host(table), net.config.held_class_prior_weight as f32)),
            conv1: Conv::new(&net.conv1, &net.edge_net),
            norm: BatchNormEval { scale, shift },
            extra_convs: net
                .extra_convs
                .iter()
                .map(|(conv, edge_net)| Conv::new(conv, edge_net))
                .collect(),
            conv2: Conv::new(&net.conv2, second),
            head,
            messages: net.message_options(schema),
            per_edge_type_mean: net.config.message_aggregation
                == crate::config::MessageAggregation::MeanPerEdgeType,
            first_layer_cache: std::sync::Mutex::new(FirstLayerCache::default()),
        })
    }

    /// `relu(encoder(input))` times the root weight (+ bias) or an edge vector's matrix.
    fn first_layer_product(&self, input: &[f32], edge: Option<&[f32]>) -> Vec<f32> {
        let mut h0 = vec![0.0; self.node_encoder.outputs];
        self.node_encoder.apply(input, &mut h0);
        relu(&mut h0);
        let h0 = ndarray::ArrayView1::from(&h0);
        match edge {
            None => (h0.dot(&self.conv1.root_t) + &self.conv1.root_bias).to_vec(),
            Some(attr) => h0.dot(self.conv1.matrix(attr).as_ref()).to_vec(),
        }
    }

    /// Node encoder + first convolution by look-up. A node's encoder input takes few
    /// distinct values (a class, a step), and so do edge vectors; the convolution is linear
    /// in its input rows, so `h0 W_root` and `h0 W(e)` are computed once per distinct
    /// (input, edge vector) for the life of the model, and a window only adds them up.
    fn first_layer(&self, inputs: &[Vec<f32>], graph: &MessageGraph) -> Array2<f32> {
        let cout = self.conv1.cout;
        // The window's distinct inputs (linear search: few of them).
        let mut distinct: Vec<&[f32]> = Vec::new();
        let node_input: Vec<usize> = inputs
            .iter()
            .map(
                |input| match distinct.iter().position(|d| *d == input.as_slice()) {
                    Some(d) => d,
                    None => {
                        distinct.push(input);
                        distinct.len() - 1
                    }
                },
            )
            .collect();
        let attr =
            |u: usize| &graph.unique_attr[u * graph.edge_features..(u + 1) * graph.edge_features];
        // products[d][0] is the root term, products[d][1 + u] the message under type u.
        let mut guard = self.first_layer_cache.lock();
        let mut local = FirstLayerCache::default();
        let cache = match guard.as_deref_mut() {
            // Box inputs are continuous and rarely repeat: a lasting cache would only grow.
            Ok(cache) if !self.box_features => cache,
            // A poisoned cache only loses its entries: work on a fresh one.
            _ => &mut local,
        };
        let edge_ids: Vec<u32> = (0..graph.num_types)
            .map(|u| intern(&mut cache.edge_ids, attr(u)))
            .collect();
        let mut products: Vec<Vec<Arc<Vec<f32>>>> = Vec::with_capacity(distinct.len());
        for input in &distinct {
            let input_id = intern(&mut cache.input_ids, input);
            let mut row = Vec::with_capacity(1 + graph.num_types);
            for (edge, edge_id) in std::iter::once((None, ROOT))
                .chain((0..graph.num_types).map(|u| (Some(attr(u)), edge_ids[u])))
            {
                let product = cache
                    .products
                    .entry((input_id, edge_id))
                    .or_insert_with(|| Arc::new(self.first_layer_product(input, edge)));
                row.push(Arc::clone(product));
            }
            products.push(row);
        }
        drop(guard);
        // Plain slices, not ndarray rows: these loops run once per message group and the
        // strided row iterators did not vectorise.
        let mut out = vec![0.0f32; inputs.len() * cout];
        for (row, &input) in out.chunks_exact_mut(cout).zip(&node_input) {
            row.copy_from_slice(&products[input][0]);
        }
        let mut message = vec![0.0f32; cout];
        for group in &graph.groups {
            message.fill(0.0);
            for &s in graph.sources_of(group) {
                axpy(
                    1.0,
                    &products[node_input[s]][1 + group.edge_type],
                    &mut message,
                );
            }
            let target = &mut out[group.target * cout..(group.target + 1) * cout];
            axpy(graph.mean_scale(group), &message, target);
        }
        Array2::from_shape_vec((inputs.len(), cout), out).unwrap_or_default()
    }

    /// Fills the caches that the first windows of a run would otherwise fill (the edge
    /// network's matrix per edge vector, the first layer per node input and edge vector) by
    /// running [`warm_up_window`] once. Outputs do not change: the caches hold what any
    /// window computes anyway.
    pub fn warm_up(&self, schema: &Schema, steps: usize) {
        std::hint::black_box(self.predict_proba(&warm_up_window(schema, steps), schema));
    }

    /// How many entries the caches hold (edge matrices of every convolution, first-layer
    /// products).
    pub fn cached_entries(&self) -> usize {
        let count = |m: &std::sync::Mutex<HashMap<Vec<u32>, Arc<Array2<f32>>>>| {
            m.lock().map_or(0, |cache| cache.len())
        };
        count(&self.conv1.matrices)
            + self
                .extra_convs
                .iter()
                .map(|conv| count(&conv.matrices))
                .sum::<usize>()
            + count(&self.conv2.matrices)
            + self
                .first_layer_cache
                .lock()
                .map_or(0, |cache| cache.products.len())
    }

    /// Action probabilities of one window (softmax over the model's labels).
    pub fn predict_proba(&self, window: &SceneGraph, schema: &Schema) -> Vec<f32> {
        let pruned;
        let window = if self.messages.drop_uninvolved {
            pruned = self.messages.involved_part(window, schema);
            &pruned
        } else {
            window
        };
        let host = self.messages.collate(&[(window, None)], &[window], schema);
        let messages = crate::batch::message_tensors(&host, &[window], schema, self.messages);
        let graph = MessageGraph::new(
            messages.as_ref().unwrap_or(&host),
            host.num_nodes,
            self.per_edge_type_mean,
        );
        let n = host.num_nodes;
        let c = host.node_features;
        let steps = window.frames.len().max(1);

        // Node encoder input: the (masked) class one-hot, the same again for held objects,
        // the category one-hot of the unmasked class, and the step one-hot, where configured.
        let width = self.node_encoder.inputs;
        let num_categories = self.class_categories.as_ref().map_or(0, |(_, k)| *k);
        // The class columns: one block, or two with the held-role block.
        let class_columns = c * (1 + usize::from(self.held_role_classes));
        // Where each optional block after the steps starts: each follows the ones before it.
        let buckets = manigraph_core::features::SEEN_FOR_BUCKETS;
        let lifetime_at = class_columns + num_categories + self.step_features;
        let seen_for_at = lifetime_at + if self.lifetime_features { 2 } else { 0 };
        let box_at = seen_for_at + if self.seen_for_features { buckets } else { 0 };
        let inputs: Vec<Vec<f32>> = (0..n)
            .map(|i| {
                let mut input = vec![0.0; width];
                let class = &host.x[i * c..(i + 1) * c];
                let held = host.held[i] > 0.5;
                let blind = self.held_class_blind && held;
                for k in (0..c).filter(|_| !blind) {
                    let mask = self.known_classes.as_ref().map_or(1.0, |m| m[k]);
                    input[k] = class[k] * mask;
                    if self.held_role_classes && held {
                        input[c + k] = input[k];
                    }
                }
                if let Some((table, categories)) = &self.class_categories {
                    for (k, &value) in class.iter().enumerate() {
                        for j in 0..*categories {
                            input[class_columns + j] += value * table[k * categories + j];
                        }
                    }
                }
                if self.step_features > 0 {
                    let step = (host.node_step[i].max(0) as usize).min(self.step_features - 1);
                    input[class_columns + num_categories + step] = 1.0;
                }
                if self.lifetime_features {
                    input[lifetime_at..lifetime_at + 2]
                        .copy_from_slice(&host.lifetime[2 * i..2 * i + 2]);
                }
                if self.seen_for_features {
                    let gated_out = (self.seen_for_near_held && host.near_held[i] < 0.5)
                        || (self.seen_for_beside_held && host.beside_held[i] < 0.5);
                    if !gated_out {
                        input[seen_for_at..seen_for_at + buckets]
                            .copy_from_slice(&host.seen_for[buckets * i..buckets * (i + 1)]);
                    }
                }
                if self.box_features {
                    let columns = manigraph_core::features::BOX_FEATURES;
                    let boxes = match self.box_frame {
                        crate::config::BoxFrame::Camera => &host.box_geometry,
                        crate::config::BoxFrame::Invariant => &host.box_invariant,
                    };
                    input[box_at..box_at + columns]
                        .copy_from_slice(&boxes[columns * i..columns * (i + 1)]);
                }
                // The last columns, after every optional block above, in this order.
                let vanishes_column = usize::from(self.vanishes_beside_held);
                if self.appears_beside_held {
                    input[width - 1 - vanishes_column] = host.appears_beside_held[i];
                }
                if self.vanishes_beside_held {
                    input[width - 1] = host.vanishes_beside_held[i];
                }
                input
            })
            .collect();
        let mut h1 = self.first_layer(&inputs, &graph);
        h1.mapv_inplace(|v| v.max(0.0));
        self.norm.apply(&mut h1);
        for conv in &self.extra_convs {
            let mut added = conv.forward(&h1, &graph);
            added.mapv_inplace(|v| v.max(0.0));
            h1 += &added;
        }
        let mut h2 = self.conv2.forward(&h1, &graph);
        h2.mapv_inplace(|v| v.max(0.0));
        let width = self.conv2.cout;
        let h2 = h2
            .as_standard_layout()
            .into_owned()
            .into_raw_vec_and_offset()
            .0;
        let mean_of = |rows: &mut dyn Iterator<Item = usize>| {
            let mut sum = vec![0.0f32; width];
            let mut count = 0.0f32;
            for i in rows {
                axpy(1.0, &h2[i * width..(i + 1) * width], &mut sum);
                count += 1.0;
            }
            let inv = 1.0 / count.max(1.0);
            sum.iter_mut().for_each(|v| *v *= inv);
            sum
        };
        let max_of = |rows: &mut dyn Iterator<Item = usize>| {
            let mut best = vec![0.0f32; width];
            for i in rows {
                for (b, v) in best.iter_mut().zip(&h2[i * width..(i + 1) * width]) {
                    *b = b.max(*v);
                }
            }
            best
        };
        let pooled = mean_of(&mut (0..n));
        let mut logits = match &self.head {
            CpuHead::ThesisLstm { lstm, out, chunk } => {
                let sequence: Vec<Vec<f32>> = pooled.chunks(*chunk).map(<[f32]>::to_vec).collect();
                let last = lstm.last_hidden(&sequence);
                let mut logits = vec![0.0; out.outputs];
                out.apply(&last, &mut logits);
                logits
            }
            CpuHead::TemporalGru {
                gru,
                hidden,
                out,
                readout,
                attention_gate,
            } => {
                let node_step = &host.node_step;
                let scores: Vec<f32> = attention_gate.as_ref().map_or_else(Vec::new, |gate| {
                    let mut score = [0.0f32];
                    (0..n)
                        .map(|i| {
                            gate.apply(&h2[i * width..(i + 1) * width], &mut score);
                            score[0]
                        })
                        .collect()
                });
                // Softmax of the scores over `rows`, then the weighted sum of their rows.
                let attention_of = |rows: &[usize]| {
                    let mut sum = vec![0.0f32; width];
                    let max = rows
                        .iter()
                        .map(|&i| scores[i])
                        .fold(f32::NEG_INFINITY, f32::max);
                    let weights: Vec<f32> = rows.iter().map(|&i| (scores[i] - max).exp()).collect();
                    let total: f32 = weights.iter().sum();
                    for (&i, w) in rows.iter().zip(&weights) {
                        axpy(w / total, &h2[i * width..(i + 1) * width], &mut sum);
                    }
                    sum
                };
                // The mean, then the second readout beside it (as `SceneGraphNet`).
                let readout_of = |rows: &[usize]| {
                    let mut v = mean_of(&mut rows.iter().copied());
                    match readout {
                        Readout::Mean => {}
                        Readout::MeanMax => v.extend(max_of(&mut rows.iter().copied())),
                        Readout::MeanSum => {
                            let scale = rows.len() as f32 * SUM_READOUT_SCALE as f32;
                            let sum: Vec<f32> = v.iter().map(|m| m * scale).collect();
                            v.extend(sum);
                        }
                        Readout::MeanHand => v.extend(mean_of(
                            &mut rows.iter().copied().filter(|&i| host.hand_contact[i] > 0.5),
                        )),
                        Readout::MeanAttention => v.extend(attention_of(rows)),
                    }
                    v
                };
                let per_step: Vec<Vec<f32>> = (0..steps as i64)
                    .map(|s| {
                        let rows: Vec<usize> = (0..n).filter(|&i| node_step[i] == s).collect();
                        readout_of(&rows)
                    })
                    .collect();
                let all: Vec<usize> = (0..n).collect();
                let whole = readout_of(&all);
                let mut joined = gru.last_hidden(&per_step);
                joined.extend(whole);
                let mut h = vec![0.0; hidden.outputs];
                hidden.apply(&joined, &mut h);
                relu(&mut h);
                let mut logits = vec![0.0; out.outputs];
                out.apply(&h, &mut logits);
                logits
            }
        };
        if let Some((table, weight)) = &self.held_class_prior {
            // The classes of the held nodes, as `SceneGraphNet` reads them off its batch.
            let held: std::collections::BTreeSet<ClassId> = (0..n)
                .filter(|&i| host.held[i] > 0.5)
                .filter_map(|i| host.x[i * c..(i + 1) * c].iter().position(|&v| v > 0.5))
                .filter_map(|k| ClassId::try_from(k).ok())
                .collect();
            let prior = crate::held_prior::prior_logits(table, logits.len(), &held, *weight);
            for (l, p) in logits.iter_mut().zip(prior) {
                *l += p;
            }
        }
        softmax(&logits)
    }
}

fn softmax(logits: &[f32]) -> Vec<f32> {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exp: Vec<f32> = logits.iter().map(|l| (l - max).exp()).collect();
    let sum: f32 = exp.iter().sum();
    exp.iter().map(|e| e / sum).collect()
}

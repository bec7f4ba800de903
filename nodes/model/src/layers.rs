//! Graph layers in the PyTorch Geometric style: message / aggregate / update over
//! `edge_index [2, E]` (messages flow source -> target).

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::batch::Batch;

/// The edge network h_theta of NNConv: edge features -> a `C_in x C_out` weight matrix,
/// `Linear(R -> hidden) - ReLU - Linear(hidden -> C_in * C_out)`.
#[derive(Debug)]
pub struct EdgeNetwork {
    pub(crate) first: nn::Linear,
    pub(crate) second: nn::Linear,
    pub outputs: i64,
}

impl EdgeNetwork {
    pub fn new(path: nn::Path, edge_features: i64, hidden: i64, outputs: i64) -> Self {
        Self {
            first: nn::linear(&path / "0", edge_features, hidden, Default::default()),
            second: nn::linear(&path / "2", hidden, outputs, Default::default()),
            outputs,
        }
    }

    /// `[K, R] -> [K, outputs]`.
    pub fn forward(&self, edge_attr: &Tensor) -> Tensor {
        self.second.forward(&self.first.forward(edge_attr).relu())
    }
}

/// How messages arriving at a node are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Aggregation {
    Mean,
    /// The mean over each (target, edge-feature vector) group, summed over the groups.
    MeanPerEdgeType,
    Max,
}

/// Edge-conditioned convolution (Simonovsky & Komodakis; PyG `NNConv`):
/// `x_i' = W_root x_i + b + aggr_{j -> i} x_j h(e_ji)`.
#[derive(Debug)]
pub struct NnConv {
    pub in_channels: i64,
    pub out_channels: i64,
    pub aggregation: Aggregation,
    /// Root weight and bias (PyG's `root_weight=True, bias=True`).
    pub(crate) root: nn::Linear,
}

impl NnConv {
    pub fn new(
        path: nn::Path,
        in_channels: i64,
        out_channels: i64,
        aggregation: Aggregation,
    ) -> Self {
        Self {
            in_channels,
            out_channels,
            aggregation,
            root: nn::linear(
                &path / "root",
                in_channels,
                out_channels,
                Default::default(),
            ),
        }
    }

    /// One message per edge, `[E, C_out]`.
    ///
    /// With `distinct_edge_types` the edge network runs once per distinct edge-feature
    /// vector (U of them): every node is multiplied by every type's matrix in one matmul
    /// (`[N, C_in] x [C_in, U * C_out]`) and each edge gathers its (source, type) row. This
    /// is exact: the same products as the per-edge path, computed without E matrices.
    pub fn message(
        &self,
        x: &Tensor,
        batch: &Batch,
        edge_net: &EdgeNetwork,
        distinct_edge_types: bool,
    ) -> Tensor {
        let (cin, cout) = (self.in_channels, self.out_channels);
        if distinct_edge_types {
            let types = batch.unique_edge_attr.size()[0];
            // [U, cin*cout] -> [U, cin, cout] -> [cin, U, cout] -> [cin, U*cout]
            let weights = edge_net
                .forward(&batch.unique_edge_attr)
                .view([types, cin, cout])
                .permute([1, 0, 2])
                .reshape([cin, types * cout]);
            let per_type = x.mm(&weights).view([-1, cout]); // [N * U, cout]
            let rows = &batch.sources * types + &batch.edge_type;
            per_type.index_select(0, &rows)
        } else {
            let weights = edge_net.forward(&batch.edge_attr).view([-1, cin, cout]);
            x.index_select(0, &batch.sources)
                .unsqueeze(1)
                .bmm(&weights)
                .squeeze_dim(1)
        }
    }

    /// Combines the messages at their target nodes, `[N, C_out]`; nodes without incoming
    /// edges get 0 (as in PyG).
    pub fn aggregate(&self, messages: &Tensor, batch: &Batch) -> Tensor {
        let zeros = Tensor::zeros(
            [batch.num_nodes, self.out_channels],
            (Kind::Float, tch::Device::Cpu),
        );
        match self.aggregation {
            Aggregation::Mean => zeros.index_add(0, &batch.targets, messages) / &batch.in_degree,
            Aggregation::MeanPerEdgeType => {
                // Each message weighs one over the size of its (target, edge type) group.
                let types = batch.unique_edge_attr.size()[0].max(1);
                let group = &batch.targets * types + &batch.edge_type;
                let ones = Tensor::ones([batch.num_edges], (Kind::Float, tch::Device::Cpu));
                let sizes =
                    Tensor::zeros([batch.num_nodes * types], (Kind::Float, tch::Device::Cpu))
                        .index_add(0, &group, &ones);
                let share = sizes.index_select(0, &group).reciprocal().unsqueeze(1);
                zeros.index_add(0, &batch.targets, &(messages * share))
            }
            Aggregation::Max => zeros.index_reduce(0, &batch.targets, messages, "amax", false),
        }
    }

    /// Adds the root term.
    pub fn update(&self, aggregated: &Tensor, x: &Tensor) -> Tensor {
        aggregated + self.root.forward(x)
    }

    pub fn forward(
        &self,
        x: &Tensor,
        batch: &Batch,
        edge_net: &EdgeNetwork,
        distinct_edge_types: bool,
    ) -> Tensor {
        let messages = self.message(x, batch, edge_net, distinct_edge_types);
        let aggregated = self.aggregate(&messages, batch);
        self.update(&aggregated, x)
    }
}

/// Mean of node rows per group: `groups [N]` in `0..count`, `sizes [count, 1]` (>= 1).
pub fn mean_pool(x: &Tensor, groups: &Tensor, count: i64, sizes: &Tensor) -> Tensor {
    let width = x.size()[1];
    Tensor::zeros([count, width], (Kind::Float, tch::Device::Cpu)).index_add(0, groups, x) / sizes
}

/// Element-wise max of node rows per group (node embeddings are >= 0 after ReLU, so empty
/// groups stay 0).
pub fn max_pool(x: &Tensor, groups: &Tensor, count: i64) -> Tensor {
    let width = x.size()[1];
    Tensor::zeros([count, width], (Kind::Float, tch::Device::Cpu))
        .index_reduce(0, groups, x, "amax", false)
}

/// Attention-weighted sum of node rows per group: each node's weight is the softmax of its
/// `scores` (`[N, 1]`) over the nodes of its group. Empty groups stay 0.
pub fn attention_pool(x: &Tensor, scores: &Tensor, groups: &Tensor, count: i64) -> Tensor {
    // The softmax does not change under a shift per group; the group max keeps exp() finite
    // and needs no gradient.
    let group_max = max_pool(&scores.detach(), groups, count);
    let exp = (scores - group_max.index_select(0, groups)).exp();
    let total =
        Tensor::zeros([count, 1], (Kind::Float, tch::Device::Cpu)).index_add(0, groups, &exp);
    let weights = &exp / total.index_select(0, groups);
    let width = x.size()[1];
    Tensor::zeros([count, width], (Kind::Float, tch::Device::Cpu)).index_add(
        0,
        groups,
        &(x * weights),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_mean_per_edge_type_averages_each_edge_vector_on_its_own() {
        use manigraph_core::window::{WindowMode, materialise, plan_windows};
        use manigraph_datasets::maniac::{ManiacDataset, Split};
        let ds = ManiacDataset::load(&manigraph_core::settings::maniac_dir()).expect("MANIAC");
        let sequences = ds.sequences(Split::Validation);
        let planned = plan_windows(&sequences, 2, WindowMode::DemoBounded);
        let window = materialise(&sequences, &planned[0], ds.schema.temporal_relation);
        let batch = Batch::new(&[(&window, None)], &ds.schema, 0);
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let conv = NnConv::new(vs.root(), 1, 2, Aggregation::MeanPerEdgeType);
        let e = batch.num_edges;
        let messages = Tensor::arange(e * 2, (Kind::Float, tch::Device::Cpu)).view([e, 2]);
        let got =
            Vec::<f32>::try_from(conv.aggregate(&messages, &batch).flatten(0, -1)).expect("floats");
        // By hand: per target, the mean of each edge type's messages, summed over the types.
        let targets = Vec::<i64>::try_from(&batch.targets).expect("targets");
        let types = Vec::<i64>::try_from(&batch.edge_type).expect("types");
        let values = Vec::<f32>::try_from(messages.flatten(0, -1)).expect("floats");
        let mut groups: std::collections::BTreeMap<(i64, i64), Vec<usize>> = Default::default();
        for (k, (&t, &u)) in targets.iter().zip(&types).enumerate() {
            groups.entry((t, u)).or_default().push(k);
        }
        let mut expected = vec![0.0f32; batch.num_nodes as usize * 2];
        for ((t, _), edges) in &groups {
            for channel in 0..2 {
                let mean = edges.iter().map(|&k| values[k * 2 + channel]).sum::<f32>()
                    / edges.len() as f32;
                expected[*t as usize * 2 + channel] += mean;
            }
        }
        for (g, x) in got.iter().zip(&expected) {
            assert!(
                (g - x).abs() < 1e-3 * x.abs().max(1.0),
                "{got:?} != {expected:?}"
            );
        }
        // Not a trivial case: some node hears two edge types, in groups of unequal size.
        let sizes = |t: i64| -> Vec<usize> {
            groups
                .iter()
                .filter(|((g, _), _)| *g == t)
                .map(|(_, e)| e.len())
                .collect()
        };
        assert!(
            (0..batch.num_nodes).any(|t| {
                let s = sizes(t);
                s.len() >= 2 && s.iter().min() != s.iter().max()
            }),
            "{groups:?}"
        );
    }

    #[test]
    fn attention_pool_weighs_each_group_by_the_softmax_of_its_scores() {
        let x = Tensor::from_slice(&[1.0f32, 0.0, 0.0, 1.0, 2.0, 2.0]).view([3, 2]);
        // Group 0: weights e^0 : e^ln3 = 1/4 : 3/4; group 1 has one node; group 2 none.
        let scores = Tensor::from_slice(&[0.0f32, 3.0f32.ln(), 5.0])
            .view([3, 1])
            .set_requires_grad(true);
        let groups = Tensor::from_slice(&[0i64, 0, 1]);
        let pooled = attention_pool(&x, &scores, &groups, 3);
        let values = Vec::<f32>::try_from(pooled.flatten(0, -1)).expect("floats");
        let expected = [0.25, 0.75, 2.0, 2.0, 0.0, 0.0];
        for (got, want) in values.iter().zip(expected) {
            assert!((got - want).abs() < 1e-6, "{values:?} != {expected:?}");
        }
        // The scores get a gradient (the detached group max only shifts them).
        pooled.select(0, 0).select(0, 0).backward();
        let grad = Vec::<f32>::try_from(scores.grad().flatten(0, -1)).expect("floats");
        // d/ds0 of w0 * 1 + w1 * 0 with w0 = 1/4: w0 (1 - w0) = 3/16; d/ds1 = -w0 w1 = -3/16.
        assert!(
            (grad[0] - 0.1875).abs() < 1e-6 && (grad[1] + 0.1875).abs() < 1e-6,
            "{grad:?}"
        );
        assert_eq!(grad[2], 0.0);
    }
}

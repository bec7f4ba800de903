//! The scene-graph network: encoder (Linear + NNConv x 2), action head, VAE reconstruction.

use tch::nn::{self, Module};
use tch::{Kind, Tensor};

use crate::batch::{Batch, MessageOptions, SlotLayout};
use crate::config::{
    ActionHead, BoxFrame, MessageAggregation, ModelConfig, Readout, Reconstruction,
    SUM_READOUT_SCALE,
};
use crate::error::{ModelError, Result};
use crate::layers::{Aggregation, EdgeNetwork, NnConv, attention_pool, max_pool, mean_pool};
use crate::mixup::Mixup;
use crate::recurrent::{Cell, Recurrent};
use manigraph_core::features::{BOX_FEATURES, SEEN_FOR_BUCKETS};

/// Sizes the network is built for (from the dataset schema and the training windows).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NetworkShape {
    pub num_classes: i64,
    pub num_relations: i64,
    pub num_actions: i64,
    /// Decoder slots N.
    pub max_nodes: i64,
    /// Graphs per window W (width of the optional step one-hot).
    pub window: i64,
}

impl NetworkShape {
    /// The sizes a network for `schema` needs, with `max_nodes` decoder slots.
    pub fn for_schema(schema: &manigraph_core::Schema, max_nodes: i64, window: usize) -> Self {
        Self {
            num_classes: schema.objects.len() as i64,
            num_relations: schema.relations.len() as i64,
            num_actions: schema.actions.len() as i64,
            max_nodes,
            window: window.max(1) as i64,
        }
    }
}

#[derive(Debug)]
pub(crate) enum Head {
    ThesisLstm {
        lstm: Recurrent,
        out: nn::Linear,
        chunk: i64,
    },
    TemporalGru {
        gru: Recurrent,
        hidden: nn::Linear,
        out: nn::Linear,
        /// Node -> attention score, with `readout: mean-attention`.
        attention_gate: Option<nn::Linear>,
    },
}

#[derive(Debug)]
enum Decoder {
    Adjacency {
        first: nn::Linear,
        second: nn::Linear,
    },
    Slots {
        first: nn::Linear,
        slots: nn::Linear,
        class: nn::Linear,
        pair_source: nn::Linear,
        pair_target: nn::Linear,
        /// R relation logits + 1 "edge exists" logit per ordered pair.
        pair_out: nn::Linear,
        slot_width: i64,
    },
    /// Per-(step, class) node counts; the slots follow from them (see `SlotLayout`).
    CountSlots {
        first: nn::Linear,
        /// Where the `S * C` node counts come from: read linearly off the latent (a count is
        /// a sum over nodes, and a linear read-out of the sum-pooled code carries over to
        /// object sets never seen together; a classifier over count values memorised
        /// training sets), or the code's node histogram.
        counts: CountSource,
        /// The latent's share of every slot's vector.
        context: nn::Linear,
        step_embedding: nn::Embedding,
        /// `C + 1` rows: the last is the empty slot.
        class_embedding: nn::Embedding,
        rank_embedding: nn::Embedding,
        pair_source: nn::Linear,
        pair_target: nn::Linear,
        pair_out: nn::Linear,
        /// `product_pairs`: the product term and the extra hidden layer of the pair head.
        pair_product: Option<(nn::Linear, nn::Linear)>,
        /// `node_codes`: every node's own variational code, read into its slot.
        node_code: Option<Box<NodeCode>>,
        max_count: i64,
    },
}

/// Which slot pairs the count decoder's pair head runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PairEvaluation {
    /// Every (i, j) pair of slots.
    Every,
    /// Only pairs of two filled slots, packed (`Forward::packed_pairs`): the same logits on
    /// those pairs; every other pair has the fixed empty-pair edge logit, and no loss reads
    /// its relation logits.
    FilledOnly,
}

/// Logit of a pair with an empty slot: it has no edge.
pub const EMPTY_PAIR_LOGIT: f64 = -30.0;

/// The count decoder's pair head over slot vectors `[B, N, W]`: source and target
/// projections added (and, with `product_pairs`, their product's projection), ReLU, then
/// R relation logits and one edge logit per ordered pair.
struct PairHead<'a> {
    source: &'a nn::Linear,
    target: &'a nn::Linear,
    product: Option<&'a (nn::Linear, nn::Linear)>,
    out: &'a nn::Linear,
}

impl PairHead<'_> {
    /// The head's logits from rows of projected sources and targets and (for the product)
    /// the slot vectors they came from, all paired row by row (or broadcast).
    fn logits(
        &self,
        projected: (&Tensor, &Tensor),
        slots: impl FnOnce() -> (Tensor, Tensor),
    ) -> Tensor {
        let mut pair = projected.0 + projected.1;
        if let Some((product, hidden)) = self.product {
            let (sources, targets) = slots();
            pair = hidden.forward(&(pair + product.forward(&(sources * targets))).relu());
        }
        self.out.forward(&pair.relu())
    }

    /// The head on every (i, j) pair of slot vectors `[B, N, W]`: `[B, N, N, R + 1]`.
    fn every_pair_logits(&self, slots: &Tensor) -> Tensor {
        self.logits(
            (
                &self.source.forward(slots).unsqueeze(2),
                &self.target.forward(slots).unsqueeze(1),
            ),
            || (slots.unsqueeze(2), slots.unsqueeze(1)),
        )
    }

    /// Every (i, j) pair: relation logits `[B, N, N, R]` and edge logits `[B, N, N]`; pairs
    /// with an empty slot get the fixed edge logit, and their relation logits are what the
    /// head makes of the empty slot.
    fn every_pair(&self, slots: &Tensor, filled: &[f32], relations: i64) -> (Tensor, Tensor) {
        let size = slots.size();
        let (b, n) = (size[0], size[1]);
        let logits = self.every_pair_logits(slots);
        let filled = Tensor::from_slice(filled).view([b, n]);
        let both = filled.unsqueeze(2) * filled.unsqueeze(1);
        let exists = logits.select(3, relations) * &both + (&both - 1.0) * -EMPTY_PAIR_LOGIT;
        (logits.narrow(3, 0, relations), exists)
    }

    /// The head on the pairs of two filled slots only (training: a window fills about half
    /// its slots, so a quarter of the pairs). Every other pair has the fixed edge logit, and
    /// no loss reads its relation logits (it has no edge), so they are left out.
    fn filled_pairs(&self, slots: &Tensor, filled: &[f32]) -> PackedPairs {
        let size = slots.size();
        let (b, n, width) = (size[0], size[1], size[2]);
        let (mut sources, mut targets, mut cells) = (Vec::new(), Vec::new(), Vec::new());
        for g in 0..b {
            let rows: Vec<i64> = (0..n)
                .filter(|&i| filled.get((g * n + i) as usize).is_some_and(|f| *f > 0.5))
                .map(|i| g * n + i)
                .collect();
            for &i in &rows {
                for &j in &rows {
                    sources.push(i);
                    targets.push(j);
                    // Rows are g * n + slot, so this is the cell (g, i, j) of [B, N, N].
                    cells.push(i * n + j % n);
                }
            }
        }
        let (sources, targets) = (Tensor::from_slice(&sources), Tensor::from_slice(&targets));
        let flat = slots.view([b * n, width]);
        // Project each slot once, then pair the projections.
        let (source_rows, target_rows) = (self.source.forward(&flat), self.target.forward(&flat));
        let logits = self.logits(
            (
                &source_rows.index_select(0, &sources),
                &target_rows.index_select(0, &targets),
            ),
            || {
                (
                    flat.index_select(0, &sources),
                    flat.index_select(0, &targets),
                )
            },
        );
        PackedPairs {
            logits,
            cells: Tensor::from_slice(&cells),
            shape: [b, n, n],
        }
    }
}

/// The count decoder's pair logits on the pairs of two filled slots only
/// (`PairEvaluation::FilledOnly`); every other pair of `[B, N, N]` has no edge.
#[derive(Debug)]
pub struct PackedPairs {
    /// `[P, R + 1]`: R relation logits, then the edge logit, per pair.
    pub logits: Tensor,
    /// `[P]`: each pair's cell in `[B, N, N]` flattened.
    pub cells: Tensor,
    /// `[B, N, N]`.
    pub shape: [i64; 3],
}

impl PackedPairs {
    pub fn relations(&self) -> i64 {
        self.logits.size()[1] - 1
    }
}

/// A per-node variational code (`node_codes`): mean and log-variance from the VAE's node
/// input, and the map of a sample into its slot's decoder vector.
#[derive(Debug)]
struct NodeCode {
    mu: nn::Linear,
    logvar: nn::Linear,
    into_slot: nn::Linear,
}

/// Where the count decoder takes its per-(step, class) node counts from.
#[derive(Debug)]
enum CountSource {
    /// A linear read-out of the whole code.
    Linear(nn::Linear),
    /// The code's node-histogram part (`histogram_code`).
    Histogram,
}

#[derive(Debug)]
struct Vae {
    edge_net: EdgeNetwork,
    mu: NnConv,
    logvar: NnConv,
    /// The set part of the code (`set_latent`): hidden layer, then mean and log-variance.
    set_code: Option<SetCode>,
    /// Whether the code holds the node histogram (`histogram_code`).
    histogram: bool,
    /// One code per step (`step_codes`).
    step_codes: bool,
    decoder: Decoder,
}

#[derive(Debug)]
struct SetCode {
    hidden: nn::Linear,
    mu: nn::Linear,
    logvar: nn::Linear,
}

/// What one forward pass produces.
#[derive(Debug)]
pub struct Forward {
    /// `[B, A]`
    pub action_logits: Option<Tensor>,
    /// `[B, latent]`
    pub mu: Option<Tensor>,
    pub logvar: Option<Tensor>,
    /// `[B, N, N]` edge-exists logits.
    pub adjacency_logits: Option<Tensor>,
    /// `[B, N, C + 1]` slot class logits (last = empty slot).
    pub slot_class_logits: Option<Tensor>,
    /// `[B, N, N, R]` relation logits per ordered slot pair.
    pub relation_logits: Option<Tensor>,
    /// `[B, S, C]` estimated nodes of each class at each step.
    pub count_estimates: Option<Tensor>,
    /// `[B, N]` the class decoded into each slot (`C` = empty), where the decoder decides
    /// slot classes other than by `slot_class_logits`.
    pub slot_classes: Option<Tensor>,
    /// `[B, N]` the window step of each slot (count decoder; empty slots: 0).
    pub slot_steps: Option<Tensor>,
    /// The count decoder's pair logits on filled pairs only, in place of
    /// `adjacency_logits` and `relation_logits` (`PairEvaluation::FilledOnly`).
    pub packed_pairs: Option<PackedPairs>,
}

/// `[N, 1]` training mask of `held_class_dropout`: 0 at every node of an object held in its
/// window (`Batch::node_held`), with probability `rate` for that object and window, else 1.
/// One draw per object, not per node, so the class is not named by the object's own node
/// one step away.
pub fn held_class_keep(batch: &Batch, rate: f64) -> Tensor {
    let options = (Kind::Float, tch::Device::Cpu);
    // `node_held` is the same at every node of an instance, so one draw per object, spread
    // to its nodes, hides a held object at all of them.
    let drawn = Tensor::ones([batch.num_objects], options)
        .bernoulli_float_(rate)
        .index_select(0, &batch.node_object)
        .unsqueeze(1);
    (drawn * &batch.node_held).neg().g_add_scalar(1.0)
}

/// Width of one pooled graph vector of the temporal head.
fn readout_width(config: &ModelConfig) -> i64 {
    match config.readout {
        Readout::Mean => config.hidden,
        Readout::MeanMax | Readout::MeanSum | Readout::MeanHand | Readout::MeanAttention => {
            2 * config.hidden
        }
    }
}

/// Width of a node's input: its class one-hot, the same again for held objects
/// (`held_role_classes`), its category one-hot (`class_categories`)
/// its step one-hot (`step_features`), its appears / vanishes flags (`lifetime_features`)
/// its time-in-view one-hot (`seen_for_features`), its box against the acting hand's
/// (`box_features`), its appears-beside-held flag (`appears_beside_held`) and its
/// vanishes-beside-held flag (`vanishes_beside_held`).
fn node_input_width(config: &ModelConfig, shape: &NetworkShape) -> i64 {
    shape.num_classes * (1 + i64::from(config.held_role_classes))
        + config.category_names().len() as i64
        + if config.step_features {
            shape.window
        } else {
            0
        }
        + if config.lifetime_features { 2 } else { 0 }
        + if config.seen_for_features {
            SEEN_FOR_BUCKETS as i64
        } else {
            0
        }
        + if config.box_features {
            BOX_FEATURES as i64
        } else {
            0
        }
        + i64::from(config.appears_beside_held)
        + i64::from(config.vanishes_beside_held)
}

/// The network; its variables live in the caller's `VarStore`.
#[derive(Debug)]
pub struct SceneGraphNet {
    pub config: ModelConfig,
    pub shape: NetworkShape,
    pub(crate) node_encoder: nn::Linear,
    pub(crate) edge_net: EdgeNetwork,
    pub(crate) second_edge_net: Option<EdgeNetwork>,
    pub(crate) conv1: NnConv,
    pub(crate) norm: nn::BatchNorm,
    /// `extra_convolutions` residual `2C -> 2C` convolutions, each with its edge network.
    pub(crate) extra_convs: Vec<(NnConv, EdgeNetwork)>,
    pub(crate) conv2: NnConv,
    pub(crate) head: Option<Head>,
    vae: Option<Vae>,
    /// `[C]` 1 for object classes the network was trained on (a saved, non-trainable
    /// buffer; see `unknown_unseen_classes`).
    pub(crate) known_classes: Option<Tensor>,
    /// `[C, K]` class -> category one-hot (a saved, non-trainable buffer; see
    /// `class_categories`).
    pub(crate) class_categories: Option<Tensor>,
    /// `[C, A]` log p(held class | action) of the training demonstrations (a saved,
    /// non-trainable buffer; see `held_class_prior_weight`).
    pub(crate) held_class_log_prior: Option<Tensor>,
}

impl SceneGraphNet {
    pub fn new(
        root: &nn::Path,
        config: &ModelConfig,
        shape: NetworkShape,
        with_action_head: bool,
    ) -> Result<Self> {
        let c = config.hidden;
        if c <= 0 || config.edge_hidden <= 0 {
            return Err(ModelError::Invalid("hidden sizes must be positive".into()));
        }
        // With `previous_relations` every edge also reads its pair's relations one step
        // earlier (R columns) and whether the pair was unrelated then (1).
        let edge_inputs = if config.previous_relations {
            2 * shape.num_relations + 1
        } else {
            shape.num_relations
        };
        let edge_net =
            EdgeNetwork::new(root / "edge_nn", edge_inputs, config.edge_hidden, c * 2 * c);
        let second_edge_net = (!config.share_edge_network).then(|| {
            EdgeNetwork::new(
                root / "edge_nn2",
                edge_inputs,
                config.edge_hidden,
                2 * c * c,
            )
        });
        let head = if with_action_head {
            Some(match config.head {
                ActionHead::ThesisLstm => {
                    if config.lstm_input <= 0 || c % config.lstm_input != 0 {
                        return Err(ModelError::Invalid(format!(
                            "thesis LSTM: hidden {c} is not a multiple of lstm_input {}",
                            config.lstm_input
                        )));
                    }
                    Head::ThesisLstm {
                        lstm: Recurrent::new(
                            root / "lstm",
                            Cell::Lstm,
                            config.lstm_input,
                            config.lstm_hidden,
                            config.lstm_layers,
                            config.head_dropout,
                        ),
                        out: nn::linear(
                            root / "action_out",
                            config.lstm_hidden,
                            shape.num_actions,
                            Default::default(),
                        ),
                        chunk: config.lstm_input,
                    }
                }
                ActionHead::TemporalGru => Head::TemporalGru {
                    gru: Recurrent::new(
                        root / "gru",
                        Cell::Gru,
                        readout_width(config),
                        config.gru_hidden,
                        1,
                        0.0,
                    ),
                    hidden: nn::linear(
                        root / "action_hidden",
                        config.gru_hidden + readout_width(config),
                        c,
                        Default::default(),
                    ),
                    out: nn::linear(
                        root / "action_out",
                        c,
                        shape.num_actions,
                        Default::default(),
                    ),
                    attention_gate: (config.readout == Readout::MeanAttention)
                        .then(|| nn::linear(root / "attention_gate", c, 1, Default::default())),
                },
            })
        } else {
            None
        };
        let vae = match config.reconstruction {
            Reconstruction::None => None,
            kind => {
                // The decoder reads the message-passing code, the optional set code and the
                // optional node histogram.
                let histogram_width = if config.histogram_code {
                    shape.window.max(1) * shape.num_classes
                } else {
                    0
                };
                let (latent, n) = (
                    config.latent + config.set_latent.max(0) + histogram_width,
                    shape.max_nodes,
                );
                if n <= 0 {
                    return Err(ModelError::Invalid(
                        "reconstruction needs max_nodes > 0".into(),
                    ));
                }
                let linear = |name: &str, inputs: i64, outputs: i64| {
                    nn::linear(root / name, inputs, outputs, Default::default())
                };
                if config.step_codes
                    && !(kind == Reconstruction::CountSlots && config.histogram_code)
                {
                    return Err(ModelError::Invalid(
                        "step_codes needs reconstruction: count-slots with histogram_code: true \
                         (the counts of a window cannot be read off per-step codes)"
                            .into(),
                    ));
                }
                if config.node_codes > 0
                    && !(kind == Reconstruction::CountSlots && config.histogram_code)
                {
                    return Err(ModelError::Invalid(
                        "node_codes needs reconstruction: count-slots with histogram_code: true \
                         (a node's code joins the slot it fills, so the slots must be the \
                         input's nodes)"
                            .into(),
                    ));
                }
                if config.product_pairs && kind != Reconstruction::CountSlots {
                    return Err(ModelError::Invalid(
                        "product_pairs needs reconstruction: count-slots (its pair head)".into(),
                    ));
                }
                let vae_in = if config.vae_skip { 3 * c } else { 2 * c };
                let conv_latent = config.latent;
                let start_logvar = |bias: &Option<Tensor>| {
                    if let (Some(start), Some(bias)) = (config.initial_logvar, bias) {
                        tch::no_grad(|| {
                            let _ = bias.shallow_clone().fill_(start);
                        });
                    }
                };
                let decoder = if kind == Reconstruction::CountSlots {
                    if !config.canonical_slots {
                        return Err(ModelError::Invalid(
                            "reconstruction: count-slots needs canonical_slots: true (its \
                             slots are the canonical (step, class) order)"
                                .into(),
                        ));
                    }
                    let (width, steps, classes) = (64, shape.window, shape.num_classes);
                    // At most every node of one step in one class.
                    let max_count = (n + steps - 1) / steps;
                    let embedding = |name: &str, rows: i64| {
                        nn::embedding(root / name, rows, width, Default::default())
                    };
                    Decoder::CountSlots {
                        first: linear("dec1", latent, 256),
                        counts: if histogram_width > 0 {
                            CountSource::Histogram
                        } else {
                            CountSource::Linear(linear("dec_counts", latent, steps * classes))
                        },
                        context: linear("dec_context", 256, width),
                        step_embedding: embedding("dec_step", steps),
                        class_embedding: embedding("dec_class", classes + 1),
                        rank_embedding: embedding("dec_rank", max_count + 1),
                        pair_source: linear("dec_pair_s", width, width),
                        pair_target: linear("dec_pair_t", width, width),
                        pair_out: linear("dec_pair_out", width, shape.num_relations + 1),
                        pair_product: config.product_pairs.then(|| {
                            (
                                linear("dec_pair_product", width, width),
                                linear("dec_pair_hidden", width, width),
                            )
                        }),
                        node_code: (config.node_codes > 0).then(|| {
                            let (inputs, k) = (vae_in, config.node_codes);
                            let code = NodeCode {
                                mu: linear("node_code_mu", inputs, k),
                                logvar: linear("node_code_logvar", inputs, k),
                                into_slot: linear("node_code_slot", k, width),
                            };
                            start_logvar(&code.logvar.bs);
                            Box::new(code)
                        }),
                        max_count,
                    }
                } else if kind == Reconstruction::ThesisAdjacency {
                    Decoder::Adjacency {
                        first: nn::linear(root / "dec1", latent, 64, Default::default()),
                        second: nn::linear(root / "dec2", 64, n * n, Default::default()),
                    }
                } else {
                    let width = 32;
                    Decoder::Slots {
                        first: nn::linear(root / "dec1", latent, 256, Default::default()),
                        slots: nn::linear(root / "dec_slots", 256, n * width, Default::default()),
                        class: nn::linear(
                            root / "dec_class",
                            width,
                            shape.num_classes + 1,
                            Default::default(),
                        ),
                        pair_source: nn::linear(
                            root / "dec_pair_s",
                            width,
                            width,
                            Default::default(),
                        ),
                        pair_target: nn::linear(
                            root / "dec_pair_t",
                            width,
                            width,
                            Default::default(),
                        ),
                        pair_out: nn::linear(
                            root / "dec_pair_out",
                            width,
                            shape.num_relations + 1,
                            Default::default(),
                        ),
                        slot_width: width,
                    }
                };
                let logvar =
                    NnConv::new(root / "conv_logvar", vae_in, conv_latent, Aggregation::Max);
                start_logvar(&logvar.root.bs);
                let node_inputs = node_input_width(config, &shape);
                let set_code = (config.set_latent > 0).then(|| {
                    let k = config.set_latent;
                    let code = SetCode {
                        hidden: nn::linear(
                            root / "set_hidden",
                            node_inputs,
                            128,
                            Default::default(),
                        ),
                        mu: nn::linear(root / "set_mu", 128, k, Default::default()),
                        logvar: nn::linear(root / "set_logvar", 128, k, Default::default()),
                    };
                    start_logvar(&code.logvar.bs);
                    code
                });
                Some(Vae {
                    edge_net: EdgeNetwork::new(
                        root / "edge_nn_vae",
                        edge_inputs,
                        config.edge_hidden,
                        vae_in * conv_latent,
                    ),
                    mu: NnConv::new(root / "conv_mu", vae_in, conv_latent, Aggregation::Max),
                    logvar,
                    set_code,
                    histogram: histogram_width > 0,
                    step_codes: config.step_codes,
                    decoder,
                })
            }
        };
        let message_aggregation = match config.message_aggregation {
            MessageAggregation::Mean => Aggregation::Mean,
            MessageAggregation::MeanPerEdgeType => Aggregation::MeanPerEdgeType,
        };
        Ok(Self {
            config: config.clone(),
            shape,
            node_encoder: nn::linear(
                root / "node_encoder",
                node_input_width(config, &shape),
                c,
                Default::default(),
            ),
            edge_net,
            second_edge_net,
            conv1: NnConv::new(root / "conv1", c, 2 * c, message_aggregation),
            norm: nn::batch_norm1d(root / "norm", 2 * c, Default::default()),
            extra_convs: (0..config.extra_convolutions)
                .map(|k| {
                    (
                        NnConv::new(
                            root / format!("conv_extra{k}"),
                            2 * c,
                            2 * c,
                            message_aggregation,
                        ),
                        EdgeNetwork::new(
                            root / format!("edge_nn_extra{k}"),
                            edge_inputs,
                            config.edge_hidden,
                            4 * c * c,
                        ),
                    )
                })
                .collect(),
            conv2: NnConv::new(root / "conv2", 2 * c, c, message_aggregation),
            head,
            vae,
            known_classes: config
                .unknown_unseen_classes
                .then(|| root.ones_no_train("known_classes", &[shape.num_classes])),
            class_categories: (!config.class_categories.is_empty()).then(|| {
                root.zeros_no_train(
                    "class_categories",
                    &[shape.num_classes, config.category_names().len() as i64],
                )
            }),
            held_class_log_prior: (with_action_head && config.held_class_prior_weight > 0.0).then(
                || {
                    root.zeros_no_train(
                        "held_class_log_prior",
                        &[shape.num_classes, shape.num_actions],
                    )
                },
            ),
        })
    }

    /// Fills the held-class prior buffer with `table` (`[classes x actions]` row-major,
    /// `held_prior::HeldClassCounts::log_prior`); a table of another size is an error.
    pub fn set_held_class_prior(&mut self, table: &[f32]) -> Result<()> {
        let Some(buffer) = &mut self.held_class_log_prior else {
            return Ok(());
        };
        let (classes, actions) = (self.shape.num_classes, self.shape.num_actions);
        if table.len() as i64 != classes * actions {
            return Err(ModelError::Invalid(format!(
                "held-class prior of {} cells for {classes} classes x {actions} actions",
                table.len()
            )));
        }
        tch::no_grad(|| buffer.copy_(&Tensor::from_slice(table).view([classes, actions])));
        Ok(())
    }

    /// `[B, A]` the held-class prior's addition to each window's action logits: the weight
    /// times the sum of the table rows of the window's distinct held classes.
    fn held_class_prior_logits(&self, table: &Tensor, batch: &Batch) -> Tensor {
        let held_per_window = Tensor::zeros(
            [batch.num_graphs, self.shape.num_classes],
            (Kind::Float, tch::Device::Cpu),
        )
        .index_add(0, &batch.batch, &(&batch.x * &batch.node_held));
        // Several nodes (steps) of one held object, or two held objects of one class, count
        // the class once.
        held_per_window
            .gt(0.5)
            .to_kind(Kind::Float)
            .matmul(table)
            .g_mul_scalar(self.config.held_class_prior_weight)
    }

    /// Fills the class -> category buffer from `class_categories` by the class names of
    /// `schema`; a class name the schema does not know is an error naming it.
    pub fn set_class_categories(&mut self, schema: &manigraph_core::Schema) -> Result<()> {
        let Some(buffer) = &mut self.class_categories else {
            return Ok(());
        };
        // Sorted, so a category's column is found by binary search.
        let categories = self.config.category_names();
        let (classes, k) = (schema.objects.len(), categories.len());
        let mut values = vec![0.0f32; classes * k];
        for (class, category) in &self.config.class_categories {
            let row = schema.objects.resolve(class).map_err(|e| {
                ModelError::Invalid(format!("model.class_categories: {class}: {e}"))
            })?;
            if let Ok(column) = categories.binary_search(&category.as_str()) {
                values[row * k + column] = 1.0;
            }
        }
        tch::no_grad(|| {
            buffer.copy_(&Tensor::from_slice(&values).view([classes as i64, k as i64]))
        });
        Ok(())
    }

    /// Records which object classes occur in the training data.
    pub fn set_known_classes(&mut self, known: &[bool]) {
        let values: Vec<f32> = known.iter().map(|&k| if k { 1.0 } else { 0.0 }).collect();
        if let Some(buffer) = &mut self.known_classes
            && values.len() as i64 == self.shape.num_classes
        {
            tch::no_grad(|| buffer.copy_(&Tensor::from_slice(&values)));
        }
    }

    /// Runs the network. `train` switches dropout, batch-norm statistics and VAE sampling.
    pub fn forward_t(&self, batch: &Batch, train: bool) -> Forward {
        self.forward_with(batch, train, self.config.edge_type_speedup)
    }

    /// As [`forward_t`](Self::forward_t) with the edge-type speed-up chosen explicitly.
    pub fn forward_with(&self, batch: &Batch, train: bool, distinct_edge_types: bool) -> Forward {
        let pairs = if train {
            PairEvaluation::FilledOnly
        } else {
            PairEvaluation::Every
        };
        self.forward_with_pairs(batch, train, distinct_edge_types, pairs)
    }

    /// [`Self::forward_with`] with the count decoder's pair head run as `pairs` says.
    /// Training runs it on filled pairs only. Inference runs it on every pair: with learned
    /// counts the decoded slots can differ from the true ones, and the reports read the
    /// relation logits of true edges whatever the decoded slots are.
    pub fn forward_with_pairs(
        &self,
        batch: &Batch,
        train: bool,
        distinct_edge_types: bool,
        pairs: PairEvaluation,
    ) -> Forward {
        self.forward_masked(batch, train, distinct_edge_types, pairs, None, None)
    }

    /// A training pass whose action head reads `mixup`'s mix of the windows' pooled graph
    /// vectors (see `TrainConfig::mixup_alpha`); everything before the pooling, and the
    /// reconstruction branch, see each window as it is.
    pub fn forward_mixed(&self, batch: &Batch, mixup: &Mixup) -> Forward {
        self.forward_masked(
            batch,
            true,
            self.config.edge_type_speedup,
            PairEvaluation::FilledOnly,
            None,
            Some(mixup),
        )
    }

    /// An eval-mode pass with the node classes that `class_keep` (`[num_nodes, 1]`, 1 =
    /// shown, 0 = hidden as an unknown class) leaves: the masks class dropout draws in
    /// training, drawn by the caller (see `evaluate::ClassMasks`).
    pub fn forward_with_class_keep(&self, batch: &Batch, class_keep: &Tensor) -> Forward {
        let speedup = self.config.edge_type_speedup;
        self.forward_masked(
            batch,
            false,
            speedup,
            PairEvaluation::Every,
            Some(class_keep),
            None,
        )
    }

    fn forward_masked(
        &self,
        batch: &Batch,
        train: bool,
        distinct_edge_types: bool,
        pairs: PairEvaluation,
        class_keep: Option<&Tensor>,
        mixup: Option<&Mixup>,
    ) -> Forward {
        let mut classes = batch.x.shallow_clone();
        // Categories come from the class before masking: what dropout and the unknown-class
        // rule hide is which object it is, not what kind.
        let categories = self
            .class_categories
            .as_ref()
            .map(|table| batch.x.matmul(table));
        if let Some(known) = &self.known_classes {
            classes = &classes * known;
        }
        if let Some(keep) = class_keep {
            classes = &classes * keep;
        } else if train && self.config.class_dropout > 0.0 {
            let keep = if self.config.class_dropout_per_object {
                Tensor::ones([batch.num_objects, 1], (Kind::Float, tch::Device::Cpu))
                    .bernoulli_float_(1.0 - self.config.class_dropout)
                    .index_select(0, &batch.node_object)
                    .maximum(&batch.node_is_hand)
            } else {
                Tensor::ones([batch.num_nodes, 1], (Kind::Float, tch::Device::Cpu))
                    .bernoulli_float_(1.0 - self.config.class_dropout)
            };
            classes = &classes * keep;
        }
        if self.config.held_class_blind {
            classes = &classes * (batch.node_held.neg() + 1.0);
        }
        if class_keep.is_none() && train && self.config.held_class_dropout > 0.0 {
            classes = &classes * held_class_keep(batch, self.config.held_class_dropout);
        }
        let held_role = self.config.held_role_classes.then(|| {
            let block = &classes * &batch.node_held;
            if class_keep.is_none() && train && self.config.held_role_dropout > 0.0 {
                block * held_class_keep(batch, self.config.held_role_dropout)
            } else {
                block
            }
        });
        let mut parts = vec![classes];
        parts.extend(held_role);
        parts.extend(categories);
        if self.config.step_features {
            parts.push(
                batch
                    .node_step
                    .clamp(0, self.shape.window - 1)
                    .one_hot(self.shape.window)
                    .to_kind(Kind::Float),
            );
        }
        if self.config.lifetime_features {
            parts.push(batch.node_lifetime.shallow_clone());
        }
        if self.config.seen_for_features {
            parts.push(if self.config.seen_for_near_held {
                &batch.node_seen_for * &batch.node_near_held
            } else if self.config.seen_for_beside_held {
                &batch.node_seen_for * &batch.node_beside_held
            } else {
                batch.node_seen_for.shallow_clone()
            });
        }
        if self.config.box_features {
            parts.push(match self.config.box_frame {
                BoxFrame::Camera => batch.node_box.shallow_clone(),
                BoxFrame::Invariant => batch.node_box_invariant.shallow_clone(),
            });
        }
        if self.config.appears_beside_held {
            parts.push(batch.node_appears_beside_held.shallow_clone());
        }
        if self.config.vanishes_beside_held {
            parts.push(batch.node_vanishes_beside_held.shallow_clone());
        }
        let node_input = Tensor::cat(&parts, 1);
        let h0 = self.node_encoder.forward(&node_input).relu();
        let mut h1 = self
            .conv1
            .forward(&h0, batch, &self.edge_net, distinct_edge_types)
            .relu()
            .apply_t(&self.norm, train);
        for (conv, edge_net) in &self.extra_convs {
            let dropped = h1.dropout(self.config.conv_dropout, train);
            h1 = &h1
                + conv
                    .forward(&dropped, batch, edge_net, distinct_edge_types)
                    .relu();
        }
        let h1_dropped = h1.dropout(self.config.conv_dropout, train);
        let second = self.second_edge_net.as_ref().unwrap_or(&self.edge_net);
        let h2 = self
            .conv2
            .forward(&h1_dropped, batch, second, distinct_edge_types)
            .relu();
        let pooled = mean_pool(&h2, &batch.batch, batch.num_graphs, &batch.nodes_per_graph);
        let mixed = |x: Tensor| match mixup {
            Some(m) => m.mix(&x),
            None => x,
        };

        let action_logits = self.head.as_ref().map(|head| match head {
            Head::ThesisLstm { lstm, out, chunk } => {
                let steps = mixed(pooled.view([batch.num_graphs, -1, *chunk]));
                let last = lstm.last_hidden(&steps, train);
                out.forward(&last.dropout(self.config.head_dropout, train))
            }
            Head::TemporalGru {
                gru,
                hidden,
                out,
                attention_gate,
            } => {
                let groups = batch.num_graphs * batch.num_steps;
                let mut per_step = mean_pool(&h2, &batch.step_group, groups, &batch.nodes_per_step);
                let mut whole = pooled.shallow_clone();
                match self.config.readout {
                    Readout::Mean => {}
                    Readout::MeanMax => {
                        per_step =
                            Tensor::cat(&[per_step, max_pool(&h2, &batch.step_group, groups)], 1);
                        whole =
                            Tensor::cat(&[whole, max_pool(&h2, &batch.batch, batch.num_graphs)], 1);
                    }
                    Readout::MeanSum => {
                        let scaled_sum = |sizes: &Tensor| &per_step * sizes * SUM_READOUT_SCALE;
                        let step_sum = scaled_sum(&batch.nodes_per_step);
                        let whole_sum = &whole * &batch.nodes_per_graph * SUM_READOUT_SCALE;
                        per_step = Tensor::cat(&[&per_step, &step_sum], 1);
                        whole = Tensor::cat(&[&whole, &whole_sum], 1);
                    }
                    Readout::MeanHand => {
                        let handled = &h2 * &batch.hand_contact;
                        per_step = Tensor::cat(
                            &[
                                &per_step,
                                &mean_pool(
                                    &handled,
                                    &batch.step_group,
                                    groups,
                                    &batch.handled_per_step,
                                ),
                            ],
                            1,
                        );
                        whole = Tensor::cat(
                            &[
                                &whole,
                                &mean_pool(
                                    &handled,
                                    &batch.batch,
                                    batch.num_graphs,
                                    &batch.handled_per_graph,
                                ),
                            ],
                            1,
                        );
                    }
                    Readout::MeanAttention => {
                        if let Some(gate) = attention_gate {
                            let scores = gate.forward(&h2);
                            per_step = Tensor::cat(
                                &[
                                    &per_step,
                                    &attention_pool(&h2, &scores, &batch.step_group, groups),
                                ],
                                1,
                            );
                            whole = Tensor::cat(
                                &[
                                    &whole,
                                    &attention_pool(&h2, &scores, &batch.batch, batch.num_graphs),
                                ],
                                1,
                            );
                        }
                    }
                }
                let per_step = mixed(per_step.view([batch.num_graphs, batch.num_steps, -1]));
                let whole = mixed(whole);
                let last = gru.last_hidden(&per_step, train);
                let joined =
                    Tensor::cat(&[last, whole], 1).dropout(self.config.head_dropout, train);
                out.forward(
                    &hidden
                        .forward(&joined)
                        .relu()
                        .dropout(self.config.head_dropout, train),
                )
            }
        });

        // The prior scores the finished network, so training fits the blind likelihood
        // alone.
        let action_logits = match (&self.held_class_log_prior, train) {
            (Some(table), false) => {
                action_logits.map(|logits| logits + self.held_class_prior_logits(table, batch))
            }
            _ => action_logits,
        };
        let mut result = Forward {
            action_logits,
            mu: None,
            logvar: None,
            adjacency_logits: None,
            slot_class_logits: None,
            relation_logits: None,
            count_estimates: None,
            slot_classes: None,
            slot_steps: None,
            packed_pairs: None,
        };
        if let Some(vae) = &self.vae {
            let vae_input = if self.config.vae_skip {
                Tensor::cat(&[&h0, &h1], 1)
            } else {
                h1.shallow_clone()
            };
            // Both convolutions read one edge network and aggregate alike (max), so their
            // messages are the same: computed once, they differ only in the root term.
            let aggregated = vae.mu.aggregate(
                &vae.mu
                    .message(&vae_input, batch, &vae.edge_net, distinct_edge_types),
                batch,
            );
            let mu_nodes = vae.mu.update(&aggregated, &vae_input);
            let logvar_nodes = vae.logvar.update(&aggregated, &vae_input);
            // The slot decoder must know how many nodes there are: pool by sum (scaled by
            // N) there; the thesis pooled by mean.
            let sizes = match vae.decoder {
                Decoder::Adjacency { .. } => batch.nodes_per_graph.shallow_clone(),
                Decoder::Slots { .. } | Decoder::CountSlots { .. } => {
                    batch.nodes_per_graph.full_like(self.shape.max_nodes as f64)
                }
            };
            // Per-step codes pool each (graph, step) group, scaled by its share of the slots.
            let (groups, rows, sizes) = if vae.step_codes {
                let per_step = self.shape.max_nodes as f64 / self.shape.window.max(1) as f64;
                (
                    &batch.step_group,
                    batch.num_graphs * batch.num_steps,
                    batch.nodes_per_step.full_like(per_step),
                )
            } else {
                (&batch.batch, batch.num_graphs, sizes)
            };
            let mut mu = mean_pool(&mu_nodes, groups, rows, &sizes);
            let mut logvar = mean_pool(&logvar_nodes, groups, rows, &sizes);
            if let Some(set) = &vae.set_code {
                let hidden = set.hidden.forward(&node_input).relu();
                let pool = |t: &Tensor| mean_pool(t, groups, rows, &sizes);
                mu = Tensor::cat(&[&mu, &pool(&set.mu.forward(&hidden))], 1);
                logvar = Tensor::cat(&[&logvar, &pool(&set.logvar.forward(&hidden))], 1);
            }
            let sampled = if train {
                &mu + (&logvar * 0.5).exp() * mu.randn_like()
            } else {
                mu.shallow_clone()
            };
            // The histogram is deterministic: it joins the sample, not the KL term.
            let histogram_code = vae.histogram.then(|| self.node_histogram(batch));
            let (b, n) = (batch.num_graphs, self.shape.max_nodes);
            // `[B, L]`, or `[B, T, L]` with per-step codes (each step beside the histogram).
            let z = match (&histogram_code, vae.step_codes) {
                (Some(code), true) => {
                    let steps = batch.num_steps;
                    let per_step = sampled.view([b, steps, -1]);
                    let width = code.size()[1];
                    Tensor::cat(
                        &[
                            &per_step,
                            &code.unsqueeze(1).expand([b, steps, width], false),
                        ],
                        2,
                    )
                }
                (Some(code), false) => Tensor::cat(&[&sampled, code], 1),
                (None, _) => sampled,
            };
            // `[B, N * k]` node-code means and log-variances laid out by slot (`node_codes`),
            // zero for empty slots, so they add nothing to the KL term.
            let mut node_code_moments: Option<(Tensor, Tensor)> = None;
            match &vae.decoder {
                Decoder::Adjacency { first, second } => {
                    result.adjacency_logits =
                        Some(second.forward(&first.forward(&z).relu()).view([b, n, n]));
                }
                Decoder::Slots {
                    first,
                    slots,
                    class,
                    pair_source,
                    pair_target,
                    pair_out,
                    slot_width,
                } => {
                    let s = slots
                        .forward(&first.forward(&z).relu())
                        .view([b, n, *slot_width])
                        .relu();
                    result.slot_class_logits = Some(class.forward(&s));
                    let head = PairHead {
                        source: pair_source,
                        target: pair_target,
                        product: None,
                        out: pair_out,
                    };
                    let logits = head.every_pair_logits(&s); // [B, N, N, R + 1]
                    let r = self.shape.num_relations;
                    result.relation_logits = Some(logits.narrow(3, 0, r));
                    result.adjacency_logits = Some(logits.select(3, r));
                }
                Decoder::CountSlots {
                    first,
                    counts,
                    context,
                    step_embedding,
                    class_embedding,
                    rank_embedding,
                    pair_source,
                    pair_target,
                    pair_out,
                    pair_product,
                    node_code,
                    max_count,
                } => {
                    let (steps, classes) = (self.shape.window, self.shape.num_classes);
                    let hidden = first.forward(&z).relu();
                    let count_estimates = match counts {
                        CountSource::Linear(counts) => counts.forward(&z),
                        CountSource::Histogram => self.node_histogram(batch),
                    }
                    .view([b, steps, classes]);
                    // Training lays the slots out from the true counts (teacher forcing);
                    // inference from the decoded ones.
                    let slot_counts = if train {
                        batch.step_class_counts(steps)
                    } else {
                        let rounded = count_estimates
                            .round()
                            .clamp(0.0, *max_count as f64)
                            .to_kind(Kind::Int64);
                        Vec::<i64>::try_from(rounded.flatten(0, -1)).unwrap_or_default()
                    };
                    let layout = SlotLayout::from_counts(&slot_counts, steps, classes, n);
                    let ids = |v: &[i64]| Tensor::from_slice(v).view([b, n]);
                    let slot_context = if vae.step_codes {
                        // Each slot reads its own step's share.
                        let shares = context.forward(&hidden); // [B, T, width]
                        let width = shares.size()[2];
                        let slot_steps = ids(&layout.step)
                            .clamp_max(batch.num_steps - 1)
                            .unsqueeze(2)
                            .expand([b, n, width], false);
                        shares.gather(1, &slot_steps, false)
                    } else {
                        context.forward(&hidden).unsqueeze(1)
                    };
                    let mut slot_vectors = slot_context
                        + step_embedding.forward(&ids(&layout.step))
                        + class_embedding.forward(&ids(&layout.class))
                        + rank_embedding.forward(&ids(&layout.rank).clamp_max(*max_count));
                    if let Some(code) = node_code {
                        let mu = code.mu.forward(&vae_input);
                        let logvar = code.logvar.forward(&vae_input);
                        let sample = if train {
                            &mu + (&logvar * 0.5).exp() * mu.randn_like()
                        } else {
                            mu.shallow_clone()
                        };
                        let by_slot = |t: &Tensor| batch.scatter_to_slots(t);
                        slot_vectors += code.into_slot.forward(&by_slot(&sample));
                        node_code_moments =
                            Some((by_slot(&mu).view([b, -1]), by_slot(&logvar).view([b, -1])));
                    }
                    let head = PairHead {
                        source: pair_source,
                        target: pair_target,
                        product: pair_product.as_ref(),
                        out: pair_out,
                    };
                    let slot_vectors = slot_vectors.relu();
                    let r = self.shape.num_relations;
                    match pairs {
                        PairEvaluation::FilledOnly => {
                            result.packed_pairs =
                                Some(head.filled_pairs(&slot_vectors, &layout.filled));
                        }
                        PairEvaluation::Every => {
                            let (relation_logits, edge_logits) =
                                head.every_pair(&slot_vectors, &layout.filled, r);
                            result.relation_logits = Some(relation_logits);
                            result.adjacency_logits = Some(edge_logits);
                        }
                    }
                    result.slot_classes = Some(ids(&layout.class));
                    result.slot_steps = Some(ids(&layout.step));
                    result.count_estimates = Some(count_estimates);
                }
            }
            // The KL term sums over every code of a window, the node codes included.
            let (mu, logvar) = (mu.view([b, -1]), logvar.view([b, -1]));
            let (mu, logvar) = match node_code_moments {
                Some((node_mu, node_logvar)) => (
                    Tensor::cat(&[&mu, &node_mu], 1),
                    Tensor::cat(&[&logvar, &node_logvar], 1),
                ),
                None => (mu, logvar),
            };
            result.mu = Some(mu);
            result.logvar = Some(logvar);
        }
        result
    }

    /// `[B, S * C]` nodes of each class at each step of each window (`histogram_code`).
    fn node_histogram(&self, batch: &Batch) -> Tensor {
        let steps = self.shape.window.max(1);
        let counts: Vec<f32> = batch
            .step_class_counts(steps)
            .iter()
            .map(|&c| c as f32)
            .collect();
        Tensor::from_slice(&counts).view([batch.num_graphs, steps * self.shape.num_classes])
    }

    /// Bit mask of the relation types that carry no messages (`message_free_relations`).
    pub(crate) fn ignored_relations(&self, schema: &manigraph_core::Schema) -> u32 {
        self.config
            .message_free_relations
            .iter()
            .filter_map(|name| schema.relations.resolve(name).ok())
            .fold(0u32, |mask, r| mask | (1 << r))
    }

    /// Which edges carry messages and what the edge networks read.
    pub(crate) fn message_options(&self, schema: &manigraph_core::Schema) -> MessageOptions {
        MessageOptions {
            ignored: self.ignored_relations(schema),
            previous_relations: self.config.previous_relations,
            drop_uninvolved: self.config.drop_uninvolved_objects,
            through_hand: self.config.involved_through_hand,
            anonymous_bystanders: self.config.anonymous_bystanders,
        }
    }

    /// Featurises windows for this network (its decoder slots and slot order).
    pub fn batch(
        &self,
        graphs: &[(
            &manigraph_core::SceneGraph,
            Option<manigraph_core::ActionId>,
        )],
        schema: &manigraph_core::Schema,
    ) -> Batch {
        let batch = Batch::with_messages(
            graphs,
            schema,
            self.shape.max_nodes,
            self.message_options(schema),
        );
        if self.config.canonical_slots {
            batch.with_canonical_slots()
        } else {
            batch
        }
    }

    /// Class probabilities `[B, A]` for inference.
    pub fn predict_proba(&self, batch: &Batch) -> Option<Tensor> {
        tch::no_grad(|| {
            self.forward_t(batch, false)
                .action_logits
                .map(|l| l.softmax(-1, Kind::Float))
        })
    }
}

//! Typed YAML configuration of the network and of a training run (unknown keys rejected).

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use manigraph_core::window::WindowMode;
use serde::{Deserialize, Serialize};

use crate::error::{ModelError, Result};

/// The action head on top of the pooled graph embedding.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ActionHead {
    /// The thesis code: the pooled vector (hidden) reshaped to `hidden / lstm_input` steps of
    /// `lstm_input` features, an LSTM over those chunks, the last hidden state to the labels.
    ThesisLstm,
    /// Ours: one pooled vector per graph of the window (per time step), a GRU over time, the
    /// last state concatenated with the whole-window pooling, then an MLP to the labels.
    TemporalGru,
}

/// How node embeddings are pooled into one vector per graph (temporal head).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Readout {
    Mean,
    MeanMax,
    /// Mean beside the sum scaled by [`SUM_READOUT_SCALE`]: the sum keeps how many nodes
    /// of a kind there are, so an object appearing or vanishing changes it.
    MeanSum,
    /// Mean beside the mean over the objects a hand touches (zeros where none does): the
    /// head sees which object is handled, not only which objects are there.
    MeanHand,
    /// Mean beside an attention-weighted sum (a learned gate per node, softmax over the
    /// group's nodes, as PyG's `AttentionalAggregation`): the head can weigh the few nodes
    /// that decide the action above the bystanders instead of averaging them in.
    MeanAttention,
}

/// Which quantities `box_features` feeds (both `manigraph_core::features::BOX_FEATURES`
/// columns wide).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BoxFrame {
    /// Camera-frame offsets from the acting hand, extents and motion
    /// (`manigraph_core::features::box_geometry`).
    Camera,
    /// Distances, speeds, heights and sorted extents, unchanged when the camera turns about
    /// its vertical axis or moves (`manigraph_core::features::box_geometry_invariant`).
    Invariant,
}

/// How the encoder's convolutions average the messages arriving at a node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MessageAggregation {
    /// The mean over all incoming edges (PyG `NNConv(aggr="mean")`, the thesis).
    Mean,
    /// The mean over the incoming edges of each edge-feature vector, summed over the
    /// vectors (as R-GCN normalises per relation): in MANIAC's complete graphs every other
    /// object sends a "no connection" message, so with one mean over all edges a contact's
    /// message shrinks as the scene holds more objects; per vector it does not.
    MeanPerEdgeType,
}

/// The sum readout divided by 8 (MANIAC graphs hold 3-13 nodes), near the mean's scale.
pub const SUM_READOUT_SCALE: f64 = 0.125;

/// The reconstruction branch.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Reconstruction {
    /// No reconstruction branch (action only).
    None,
    /// The thesis VAE: decoder to one flat padded N x N adjacency.
    ThesisAdjacency,
    /// Ours: the same VAE encoder; the decoder emits N node slots (class or "absent") and,
    /// per ordered pair of slots, the edge's relation types (multi-label).
    Slots,
    /// Ours, second version: the decoder predicts how many nodes of each class each step
    /// has; the canonical (step, class) slots follow from those counts, and each pair
    /// decoder sees its two slots' step, class and rank. Needs `canonical_slots`.
    CountSlots,
}

/// What the loss optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Objective {
    Action,
    Reconstruction,
    /// `alpha * (reconstruction + KL) + cross-entropy`.
    EndToEnd,
}

/// The most `ModelConfig::extra_convolutions`: a window is a few hops across, and each
/// layer adds an edge network of `4 C^2` outputs.
pub const MAX_EXTRA_CONVOLUTIONS: usize = 4;

/// Above this the Beta(a, a) shares crowd at 1/2 and every window is half another's.
pub const MAX_MIXUP_ALPHA: f64 = 10.0;

/// Network hyper-parameters. Defaults are the thesis's MANIAC network.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModelConfig {
    /// Width C of the node encoder and of the second convolution's output (thesis: 64).
    pub hidden: i64,
    /// Hidden width of the edge network MLP (thesis MANIAC: 64, Bimacs: 512).
    pub edge_hidden: i64,
    /// One edge network for both convolutions, as in the thesis code (needs
    /// `C x 2C == 2C x C`, always true).
    pub share_edge_network: bool,
    /// Evaluate the edge network once per distinct edge-feature vector and gather (exact).
    pub edge_type_speedup: bool,
    pub head: ActionHead,
    /// Thesis LSTM: features per chunk (thesis: 8) and hidden size (8).
    pub lstm_input: i64,
    pub lstm_hidden: i64,
    /// Thesis LSTM layers (MANIAC 4, Bimacs 2).
    pub lstm_layers: i64,
    /// Dropout inside the LSTM (between layers) and before the output layer.
    pub head_dropout: f64,
    /// Temporal GRU hidden size.
    pub gru_hidden: i64,
    /// Dropout on node features between the convolutions (0 in the thesis).
    pub conv_dropout: f64,
    /// Convolutions between the first and the second, each `2C -> 2C` with its own edge
    /// network, then ReLU, added to its input (residual). 0 in the thesis: two in all.
    pub extra_convolutions: usize,
    /// How the two encoder convolutions average their messages (the VAE's take the max).
    pub message_aggregation: MessageAggregation,
    /// Temporal head: pool each graph's (and step's) nodes by their mean, or by the mean
    /// beside a second readout (see [`Readout`]).
    pub readout: Readout,
    pub reconstruction: Reconstruction,
    /// VAE latent size (thesis: not stated; 256 matches its 2.9 M parameters at N = 52).
    pub latent: i64,
    /// Decoder node slots N; 0 = the largest window of the training data.
    pub max_nodes: i64,
    /// Append a one-hot of the node's time step in the window to its class one-hot (ours;
    /// the thesis gives nodes their class only).
    pub step_features: bool,
    /// Append two flags to every node: its instance is missing from the step before (it
    /// appears) / from the step after (it vanishes) inside the window
    /// (`manigraph_core::features::lifetime_flags`; ours: a covered object leaves the graph
    /// in hiding and an uncovered one enters it in uncover, which no contact shows).
    pub lifetime_features: bool,
    /// Append a one-hot of how long each node's instance has been in view in its sequence:
    /// 0, 1, 2, 3, 4-7 or 8+ graphs, or since the sequence began
    /// (`manigraph_core::features::seen_for_bucket`; ours: the
    /// uncovered object of uncover has just come into view, the box a cup is taken down from
    /// stood there all along, which no window's contacts show).
    pub seen_for_features: bool,
    /// With `seen_for_features`: keep the time in view only on the nodes a hand holds and
    /// those touching a held object at some step of the window, zeros elsewhere
    /// (`manigraph_core::features::near_held_instances`; ours: MANIAC's flickering segments
    /// come into view far from the hand in take down too).
    pub seen_for_near_held: bool,
    /// With `seen_for_features`: keep the time in view only on the objects touching a held
    /// object and not held themselves, zeros elsewhere
    /// (`manigraph_core::features::beside_held_instances`; ours: a held object that is new
    /// is mostly a flickering segment of what the hand holds, as the covering bowl of a
    /// hiding).
    pub seen_for_beside_held: bool,
    /// Append a flag to every node: it came into view at its step (missing from the
    /// window's step before) touching a held object, not held itself
    /// (`manigraph_core::features::appears_beside_held`; ours: the object an uncover lifts
    /// the cover off enters the graph touching the cover; reads the window only).
    pub appears_beside_held: bool,
    /// Append a flag to every node: it goes out of view after its step (missing from the
    /// window's step after) while touching a held object, not held itself
    /// (`manigraph_core::features::vanishes_beside_held`; ours: the object a hiding covers
    /// touches the cover in its last keyframe in view; reads the window only).
    pub vanishes_beside_held: bool,
    /// Append each node's 3D box against the acting hand's at its step: relative centre,
    /// extents and motion since its past box, and a has-a-box flag
    /// (`manigraph_core::features::box_geometry`; ours, Dreher et al. feed boxes too; zeros
    /// where the data has no boxes, as MANIAC; the scene-graph messages carry no past box,
    /// so the motion columns read zero in the live pipeline).
    pub box_features: bool,
    /// Which box quantities `box_features` feeds (camera-frame offsets unless said).
    pub box_frame: BoxFrame,
    /// Every node's input also holds its (masked) class one-hot a second time, zero unless a
    /// hand holds the object at some step of the window, so one class held and the same
    /// class elsewhere are two tokens to the node encoder (ours; MANIAC: an apple under
    /// an uncover's bowl and an apple taken down otherwise share one).
    pub held_role_classes: bool,
    /// Training only, with `held_role_classes`: probability of emptying a held object's
    /// second block (one draw per object and window), so the shared token keeps speaking
    /// for it (ours; at 0, the held token alone lost the classes never held in the action).
    pub held_role_dropout: f64,
    /// Order the reconstruction targets' slots canonically by (step, class, position)
    /// instead of file order, so a permutation-invariant encoder can know the target
    /// (ours; the thesis used file order).
    pub canonical_slots: bool,
    /// The VAE convolutions read the node encoder's output beside the first convolution's
    /// (`[h0 | h1]`), so class and step reach the latent unmixed (ours; thesis: `h1` only).
    pub vae_skip: bool,
    /// Start value of the VAE log-variance convolution's bias (ours: -6, so the sampled code
    /// starts nearly deterministic and training raises the variance where it is harmless;
    /// PyTorch's default start, about 0, buries exact node counts in sampling noise).
    pub initial_logvar: Option<f64>,
    /// Extra latent dimensions holding a set code of the nodes: each node's input (class,
    /// and step with `step_features`) through a small MLP, summed over the window, no
    /// messages - what sum pooling counts without mixing in the neighbours (ours; 0 = off).
    pub set_latent: i64,
    /// The code also carries the window's node histogram (how many nodes of each class each
    /// step has; deterministic, outside the KL term), and the count decoder takes its counts
    /// from it: the decoded node counts and slot classes are then right by construction,
    /// for object sets never seen in training too, and what the decoder learns is the
    /// relations between the slots (ours; off by default).
    pub histogram_code: bool,
    /// One variational code per step of the window instead of one per window (the VAE
    /// pools each step's nodes on their own), and each slot's share of the decoder reads its
    /// own step's code, so which pairs touch at one step is not mixed with the others
    /// (ours; needs `count-slots` with `histogram_code`).
    pub step_codes: bool,
    /// The count decoder's pair head also reads the product of the two slot vectors and has
    /// one more hidden layer: with only their sum, whether two slots touch must come out of
    /// one ReLU over additive terms (ours; off by default; `count-slots` only).
    pub product_pairs: bool,
    /// Width of a variational code of every node, beside the window's code: each node's
    /// sample joins the decoder vector of the slot that node fills, so which pairs touch
    /// need not survive one pooled vector (as in Kipf and Welling's variational graph
    /// auto-encoder; ours; 0 = off; needs `count-slots` with `histogram_code`, whose slots
    /// are the input's nodes in canonical order).
    pub node_codes: i64,
    /// Relation types that carry no message (ours: `noconnection`, so that MANIAC's
    /// complete graphs pass messages along touching and temporal edges only). The
    /// reconstruction targets still contain them.
    pub message_free_relations: Vec<String>,
    /// Every spatial edge also reads the same pair's relations one step earlier in the
    /// window (or that the pair was unrelated then), so a contact that begins and one that
    /// ends differ on the edge itself (ours; the thesis edges carry the current relation).
    pub previous_relations: bool,
    /// Every window loses the objects that take no part in it (neither a hand nor in
    /// contact with anything in any of its steps) before featurisation, in training and
    /// inference alike (ours; `manigraph_core::features::involved_objects`).
    pub drop_uninvolved_objects: bool,
    /// With `drop_uninvolved_objects`: an object takes part only if a chain of contacts
    /// joins it to a hand (`manigraph_core::features::hand_connected_objects`), so a
    /// contact between two bystanders does not keep them (ours).
    pub involved_through_hand: bool,
    /// Training only: probability of hiding a node's class (an "unknown object"), so the
    /// network also learns from relations, not only from which objects are present.
    pub class_dropout: f64,
    /// With `class_dropout`: one draw per object and window instead of per node, and never
    /// for a hand, so a hidden object stays unknown in every step (as an object the
    /// training demonstrations never showed would be) instead of being named by its own
    /// node one step away (ours).
    pub class_dropout_per_object: bool,
    /// Training only, on top of `class_dropout`: probability of hiding, in every step of a
    /// window, the class of each object a hand holds in that window (one draw per object
    /// and window). Why: out of fold, windows whose held class only one or two training
    /// demonstrations of the action hold are read about half right, so the network leans
    /// on which object is held; hiding it teaches the action from the contacts (ours; at 0.5
    /// it scored lower out of fold, docs/results.md "Held-class dropout").
    pub held_class_dropout: f64,
    /// Hide, at training and inference alike, the class of every object a hand holds in
    /// the window (its nodes get the zero class vector of an unknown object; its category
    /// stays). Why: the network then reads the action from the contacts, and which object is
    /// held comes back only through `held_class_prior_weight`, a smoothed count table that
    /// cannot grow as sure of a rare pairing as the network does (ours; with the prior it
    /// scored lower out of fold, the class mattering together with the contacts,
    /// docs/results.md "A class-blind network with a held-class prior").
    pub held_class_blind: bool,
    /// With `held_class_blind`: at inference each window's action log-probabilities gain
    /// this weight times, per distinct class held in the window, log p(class | action) from
    /// the training demonstrations of the dataset (synthetic and augmented copies left out),
    /// Dirichlet-smoothed by `held_class_prior_smoothing` (naive Bayes with the blind
    /// network as the likelihood of the rest; 0 is off; ours).
    pub held_class_prior_weight: f64,
    /// The pseudo-count added to every (action, class) cell of that table.
    pub held_class_prior_smoothing: f64,
    /// Treat object classes never seen in training as unknown (zero class vector) instead
    /// of feeding their untrained weights; the known set is saved with the weights.
    pub unknown_unseen_classes: bool,
    /// Bystanders (objects that are not a hand and touch nothing in any step of the window)
    /// keep their nodes and edges but lose their class (the zero class vector of an
    /// unknown object), in training and inference alike: the network still sees that
    /// something stands there, not what, so the action cannot hang on the scene's other
    /// objects (ours; unlike `drop_uninvolved_objects`, the graph's shape stays).
    pub anonymous_bystanders: bool,
    /// Object class -> category (`Knife: utensil`): every node's input also holds a one-hot
    /// of its class's category, which class dropout and `unknown_unseen_classes` leave in
    /// place, so an object seen only with other actions still tells what kind of thing it
    /// is (ours; empty = off; classes left out have no category).
    pub class_categories: BTreeMap<String, String>,
}

impl ModelConfig {
    /// The distinct categories of `class_categories`, sorted: the order of the one-hot.
    pub fn category_names(&self) -> Vec<&str> {
        let names: BTreeSet<&str> = self.class_categories.values().map(String::as_str).collect();
        names.into_iter().collect()
    }
}

impl Default for ModelConfig {
    fn default() -> Self {
        Self {
            hidden: 64,
            edge_hidden: 64,
            share_edge_network: true,
            edge_type_speedup: true,
            head: ActionHead::ThesisLstm,
            lstm_input: 8,
            lstm_hidden: 8,
            lstm_layers: 4,
            head_dropout: 0.1,
            gru_hidden: 64,
            conv_dropout: 0.0,
            extra_convolutions: 0,
            message_aggregation: MessageAggregation::Mean,
            readout: Readout::Mean,
            reconstruction: Reconstruction::None,
            latent: 256,
            max_nodes: 0,
            step_features: false,
            lifetime_features: false,
            seen_for_features: false,
            seen_for_near_held: false,
            seen_for_beside_held: false,
            appears_beside_held: false,
            vanishes_beside_held: false,
            box_features: false,
            box_frame: BoxFrame::Camera,
            held_role_classes: false,
            held_role_dropout: 0.0,
            canonical_slots: false,
            vae_skip: false,
            initial_logvar: None,
            set_latent: 0,
            histogram_code: false,
            step_codes: false,
            product_pairs: false,
            node_codes: 0,
            message_free_relations: Vec::new(),
            previous_relations: false,
            drop_uninvolved_objects: false,
            involved_through_hand: false,
            class_dropout: 0.0,
            class_dropout_per_object: false,
            held_class_dropout: 0.0,
            held_class_blind: false,
            held_class_prior_weight: 0.0,
            held_class_prior_smoothing: 1.0,
            unknown_unseen_classes: false,
            anonymous_bystanders: false,
            class_categories: BTreeMap::new(),
        }
    }
}

/// Which dataset and windows a run trains on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DatasetName {
    Maniac,
    Bimacs,
}

/// How cross-validation assigns demonstrations to folds.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum FoldGrouping {
    /// Each action's demonstrations, in number order, go to fold `index % folds`.
    #[default]
    Demonstration,
    /// Each action's demonstrations with the same set of object classes (hands, arms and
    /// "null" left out) stay in one fold, so a held-out demonstration's scene never appears
    /// with its action in training: the shift the test split has (its scenes pair objects
    /// and actions unlike training). Groups are placed largest first into the fold that
    /// holds the fewest of that action's demonstrations.
    ObjectSet,
}

/// Learning-rate schedule.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LrSchedule {
    Constant,
    /// Cosine decay from `learning_rate` to 1 % of it over `epochs`.
    Cosine,
}

impl LrSchedule {
    /// The learning rate of `epoch` (1-based) of `epochs`, starting from `base`.
    pub fn rate(self, base: f64, epoch: usize, epochs: usize) -> f64 {
        match self {
            Self::Constant => base,
            Self::Cosine => {
                let t = (epoch.max(1) - 1) as f64 / epochs.max(1) as f64;
                let floor = 0.01 * base;
                floor + 0.5 * (base - floor) * (1.0 + (std::f64::consts::PI * t).cos())
            }
        }
    }
}

/// A training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TrainConfig {
    pub dataset: DatasetName,
    /// Dataset root; relative paths are resolved against `$MANIGRAPH_SHARED/datasets`.
    pub root: PathBuf,
    /// Graphs per window.
    pub window: usize,
    pub window_mode: WindowMode,
    pub objective: Objective,
    /// Weight of the reconstruction loss in end-to-end training (thesis: 0.7 MANIAC).
    pub alpha: f64,
    /// Weight of the KL term inside the reconstruction loss.
    pub kl_weight: f64,
    pub epochs: usize,
    pub batch_size: usize,
    pub learning_rate: f64,
    pub weight_decay: f64,
    pub lr_schedule: LrSchedule,
    pub label_smoothing: f64,
    /// Weight the cross-entropy by inverse class frequency (training split).
    pub class_balanced: bool,
    /// Weight each relation type's present pairs by how much rarer they are than its
    /// absent ones in the batch (at most 20x), so rare contacts are not decoded away.
    pub balanced_relations: bool,
    /// Stop after this many epochs without a better validation score.
    pub patience: usize,
    pub seed: u64,
    /// Torch intra-op threads (1 was fastest on the 2-core machines).
    pub threads: i32,
    /// Bimacs: the test subject of the leave-one-subject-out fold.
    pub test_subject: Option<u32>,
    /// Bimacs: the take of each training subject held out for validation.
    pub validation_take: u32,
    /// Bimacs: drop 2 of 3 idle and hold windows from training.
    pub drop_idle_hold: bool,
    /// The validation score that picks the checkpoint.
    pub selection: Selection,
    /// Training only: pairs of actions that are each other played backwards (put on top /
    /// take down, hiding / uncover); every training demonstration of one is also added
    /// reversed in time with the other's label, so the network must read which way the
    /// relations change rather than which objects take part (ours; empty = off).
    pub time_reversed_pairs: Vec<[String; 2]>,
    /// Training only: this many extra copies of every training demonstration (after any
    /// time-reversed copies), each keyframe of a copy left out with probability
    /// `keyframe_skip` (one draw per copy and keyframe, from the run's seed). A window of
    /// a copy then joins keyframes that were not neighbours: a scene with objects the
    /// segmentation splits or loses yields extra or missing keyframes between the events
    /// of one action, and the network should not depend on where they fall (ours; 0 = off).
    pub keyframe_skip_copies: usize,
    /// The probability that a keyframe is left out of one `keyframe_skip_copies` copy.
    pub keyframe_skip: f64,
    /// MANIAC: keep only the first N training demonstrations of each action (0 = all), for
    /// learning curves: how much more demonstrations help, measured on validation.
    pub training_demonstrations: usize,
    /// MANIAC: also train on the validation demonstrations (the refit after the epoch count
    /// was chosen on validation). Needs `fixed_epochs`: nothing is held out to select with.
    pub train_on_validation: bool,
    /// Train exactly this many epochs of the `epochs`-long schedule and keep the last one
    /// instead of the best on validation (0 = early stopping on validation).
    pub fixed_epochs: usize,
    /// Decay of an exponential moving average of the weights (and batch-norm statistics),
    /// updated after every optimizer step; validation, the checkpoint and the saved model
    /// use the average instead of the last step's weights (Polyak averaging; 0 = off).
    pub weight_average_decay: f64,
    /// Training only: manifold mixup of the action head's input (Zhang et al. 2018, Verma et
    /// al. 2019). Each batch draws one share `s ~ Beta(a, a)` and a pairing of its windows;
    /// the pooled per-step graph vectors (and whole-window vector) of every window become
    /// `s` of its own plus `1 - s` of its partner's, and the loss is `s` times the
    /// cross-entropy with its label plus `1 - s` times that with the partner's. Graphs of
    /// different sizes cannot be mixed node by node, so the mix is after the convolutions
    /// and pooling (ours; 0 = off, `a` in (0, 10]).
    pub mixup_alpha: f64,
    /// Training only: weight each training window's action loss so that, within its
    /// action, windows holding a rarely-held class count more: a window of action `a` in
    /// group `g` (a class a hand holds in it, or "holds nothing") gets
    /// `(N_a / (G_a * n_g)) ^ p` averaged over its groups, `N_a` the action's windows,
    /// `G_a` its groups and `n_g` the group's windows, scaled so each action keeps its total
    /// weight. 1 weighs every (action, held class) group alike, 0 is off. Against the
    /// networks' habit of reading an action from the class it is usually done with (ours).
    pub held_group_balance: f64,
    /// MANIAC: k-fold cross-validation over the training and validation demonstrations
    /// together (0 = the fixed split). Each action's demonstrations, in number order, go to
    /// fold `index % folds`; fold `cross_validation_fold` is validated on and the others are
    /// trained on. The pooled out-of-fold scores rank choices on 13 demonstrations per
    /// action instead of 3; the test split is untouched.
    pub cross_validation_folds: usize,
    /// The held-out fold (0-based) when `cross_validation_folds` > 0.
    pub cross_validation_fold: usize,
    /// How the cross-validation folds are drawn (default: by demonstration number).
    pub cross_validation_grouping: FoldGrouping,
    /// Scene-grouped cross-validation only: train on this share of each action's scenes
    /// (object sets) in the training folds, at least one, the rest left out (1 = all). Which
    /// ones follows the run's seed. For a learning curve over scenes: would demonstrations
    /// in more scenes help on scenes not seen with the action?
    pub training_scene_share: f64,
    /// Training only: detection noise drawn afresh for every training window in every
    /// epoch (objects missed in a step, contacts flipped), so the model learns on graphs
    /// as imperfect as the ones our perception networks build (ours; default off).
    pub detection_noise: manigraph_core::augment::DetectionNoise,
    /// Training only: each object of a training window (never a hand) takes another class
    /// of its group with probability `rate`, in every step alike, drawn afresh every epoch
    /// (before any detection noise), so actions meet objects their demonstrations never had
    /// (ours; default off). Only classes of the training windows are taken.
    pub class_substitution: manigraph_core::class_swap::ClassSubstitution,
    /// MANIAC, training only: also train on the labelled keyframe sequences of this file
    /// (`manigraph evaluate-demos --save-sequences`), in every fold alike; validation and
    /// test are untouched (ours; default none).
    pub synthetic_training_sequences: Option<PathBuf>,
    /// MANIAC: train on `synthetic_training_sequences` alone, the dataset's own training
    /// demonstrations left out (validation and test untouched), to pretrain a network that
    /// a later run continues with `init_from` (ours; default off).
    pub synthetic_only: bool,
    /// A trained model folder whose weights training starts from instead of a random
    /// initialisation (same model config, window, objective and schema; its weights'
    /// sha256 goes into the new manifest). The classes known to an `unknown_unseen_classes`
    /// network are this run's, not the first run's (ours; default none).
    pub init_from: Option<PathBuf>,
    pub model: ModelConfig,
}

/// Which validation score picks the checkpoint (and drives early stopping).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Selection {
    /// Weighted F1 of the action (adjacency AUC when there is no action head).
    WeightedF1,
    /// Mean of weighted F1, adjacency AUC, share of graphs with the exact node count and
    /// node-class accuracy (those that exist): an end-to-end model must do both jobs.
    ActionAndReconstruction,
    /// The terms of `action-and-reconstruction` plus the mean F1 of the relation types the
    /// slot decoder reports: with the node histogram in the code the counts and classes are
    /// right by construction, so without this term the contacts count for nothing.
    ActionAndContacts,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            dataset: DatasetName::Maniac,
            root: PathBuf::from("maniac"),
            window: 4,
            window_mode: WindowMode::DemoBounded,
            objective: Objective::Action,
            alpha: 0.7,
            kl_weight: 1.0,
            epochs: 500,
            batch_size: 32,
            learning_rate: 0.01,
            weight_decay: 0.0,
            lr_schedule: LrSchedule::Constant,
            label_smoothing: 0.0,
            balanced_relations: false,
            class_balanced: false,
            patience: 60,
            seed: 0,
            threads: 1,
            test_subject: None,
            validation_take: 9,
            drop_idle_hold: true,
            selection: Selection::WeightedF1,
            time_reversed_pairs: Vec::new(),
            keyframe_skip_copies: 0,
            keyframe_skip: 0.0,
            training_demonstrations: 0,
            train_on_validation: false,
            fixed_epochs: 0,
            weight_average_decay: 0.0,
            mixup_alpha: 0.0,
            held_group_balance: 0.0,
            cross_validation_folds: 0,
            cross_validation_fold: 0,
            cross_validation_grouping: FoldGrouping::Demonstration,
            training_scene_share: 1.0,
            detection_noise: manigraph_core::augment::DetectionNoise::default(),
            class_substitution: Default::default(),
            synthetic_training_sequences: None,
            synthetic_only: false,
            init_from: None,
            model: ModelConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Reads a YAML file; unknown keys and wrong types are errors naming the file.
    pub fn from_yaml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
        Self::from_yaml_str(&text).map_err(|e| ModelError::Config {
            path: path.to_owned(),
            message: e.to_string(),
        })
    }

    pub fn from_yaml_str(text: &str) -> std::result::Result<Self, serde_yaml_ng::Error> {
        serde_yaml_ng::from_str(text)
    }

    /// Reads a YAML file, then applies `key.path=value` overrides (the value read as YAML,
    /// e.g. `model.head_dropout=0.5`) before the typed parse, so a misspelt key is still
    /// refused; errors name the file or the override.
    pub fn from_yaml_file_with(path: &Path, overrides: &[String]) -> Result<Self> {
        if overrides.is_empty() {
            // The direct parse keeps line numbers in its errors.
            return Self::from_yaml_file(path);
        }
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::io(path, e))?;
        let config_error = |message: String| ModelError::Config {
            path: path.to_owned(),
            message,
        };
        let mut tree: serde_yaml_ng::Value =
            serde_yaml_ng::from_str(&text).map_err(|e| config_error(e.to_string()))?;
        for assignment in overrides {
            set_path(&mut tree, assignment)
                .map_err(|m| config_error(format!("override `{assignment}`: {m}")))?;
        }
        serde_yaml_ng::from_value(tree).map_err(|e| config_error(e.to_string()))
    }

    /// Rejects settings that contradict each other (before any data is loaded).
    pub fn check(&self) -> Result<()> {
        let invalid = |m: String| Err(ModelError::Invalid(m));
        if self.train_on_validation && self.fixed_epochs == 0 {
            return invalid(
                "train_on_validation needs fixed_epochs > 0 (no held-out split is left to pick the checkpoint)"
                    .into(),
            );
        }
        if self.fixed_epochs > self.epochs {
            return invalid(format!(
                "fixed_epochs ({}) exceeds epochs ({}), the length of the learning-rate schedule",
                self.fixed_epochs, self.epochs
            ));
        }
        if !(0.0..1.0).contains(&self.weight_average_decay) {
            return invalid(format!(
                "weight_average_decay ({}) must be in [0, 1): 0 is off, values near 1 average over more steps",
                self.weight_average_decay
            ));
        }
        if !(self.mixup_alpha.is_finite() && (0.0..=MAX_MIXUP_ALPHA).contains(&self.mixup_alpha)) {
            return invalid(format!(
                "mixup_alpha ({}) must be in [0, {MAX_MIXUP_ALPHA}]: 0 is off, small values mix little",
                self.mixup_alpha
            ));
        }
        if !(self.held_group_balance.is_finite() && (0.0..=1.0).contains(&self.held_group_balance))
        {
            return invalid(format!(
                "held_group_balance ({}) is a power in [0, 1]: 0 is off, 1 weighs every (action, held class) group alike",
                self.held_group_balance
            ));
        }
        // Training options of the action loss alone.
        for (on, what) in [
            (
                self.mixup_alpha > 0.0,
                "mixup_alpha mixes the action head's input",
            ),
            (
                self.held_group_balance > 0.0,
                "held_group_balance weighs the action loss",
            ),
        ] {
            if on && self.objective == Objective::Reconstruction {
                return invalid(format!(
                    "{what}; a reconstruction-only run has no action head"
                ));
            }
        }
        if self.model.extra_convolutions > MAX_EXTRA_CONVOLUTIONS {
            return invalid(format!(
                "model.extra_convolutions ({}) is at most {MAX_EXTRA_CONVOLUTIONS}",
                self.model.extra_convolutions
            ));
        }
        if !(0.0..=1.0).contains(&self.model.held_role_dropout) {
            return invalid(format!(
                "model.held_role_dropout ({}) is a probability: it must be in [0, 1]",
                self.model.held_role_dropout
            ));
        }
        if self.model.held_role_dropout > 0.0 && !self.model.held_role_classes {
            return invalid(
                "model.held_role_dropout needs model.held_role_classes: true (it empties that block)"
                    .into(),
            );
        }
        if !(0.0..=1.0).contains(&self.model.held_class_dropout) {
            return invalid(format!(
                "model.held_class_dropout ({}) is a probability: it must be in [0, 1]",
                self.model.held_class_dropout
            ));
        }
        let prior = (
            self.model.held_class_prior_weight,
            self.model.held_class_prior_smoothing,
        );
        if !(prior.0.is_finite() && prior.0 >= 0.0) {
            return invalid(format!(
                "model.held_class_prior_weight ({}) must be a finite number >= 0 (0 is off)",
                prior.0
            ));
        }
        if !(prior.1.is_finite() && prior.1 > 0.0) {
            return invalid(format!(
                "model.held_class_prior_smoothing ({}) is a pseudo-count: it must be > 0",
                prior.1
            ));
        }
        if prior.0 > 0.0 && !self.model.held_class_blind {
            return invalid(
                "model.held_class_prior_weight needs model.held_class_blind: true (a network that sees the held class would count it twice)"
                    .into(),
            );
        }
        if self.model.class_dropout_per_object && self.model.class_dropout <= 0.0 {
            return invalid("model.class_dropout_per_object needs model.class_dropout > 0".into());
        }
        if (self.model.seen_for_near_held || self.model.seen_for_beside_held)
            && !self.model.seen_for_features
        {
            return invalid(
                "model.seen_for_near_held and model.seen_for_beside_held need model.seen_for_features: true"
                    .into(),
            );
        }
        if self.model.seen_for_near_held && self.model.seen_for_beside_held {
            return invalid(
                "model.seen_for_near_held and model.seen_for_beside_held are two gates of one count; set one"
                    .into(),
            );
        }
        if self.model.involved_through_hand && !self.model.drop_uninvolved_objects {
            return invalid(
                "model.involved_through_hand needs model.drop_uninvolved_objects: true".into(),
            );
        }
        self.detection_noise
            .check()
            .or_else(|m| invalid(format!("detection_noise: {m}")))?;
        if self.keyframe_skip_copies > 0 && !(self.keyframe_skip > 0.0 && self.keyframe_skip < 1.0)
        {
            return invalid(format!(
                "keyframe_skip must be in (0, 1) when keyframe_skip_copies > 0, got {}",
                self.keyframe_skip
            ));
        }
        if self.keyframe_skip_copies == 0 && self.keyframe_skip != 0.0 {
            return invalid("keyframe_skip needs keyframe_skip_copies > 0".into());
        }
        let cross_validated = self.cross_validation_folds > 0;
        if cross_validated {
            if self.cross_validation_folds < 2 {
                return invalid("cross_validation_folds must be 0 (off) or at least 2".into());
            }
            if self.cross_validation_fold >= self.cross_validation_folds {
                return invalid(format!(
                    "cross_validation_fold ({}) must be below cross_validation_folds ({})",
                    self.cross_validation_fold, self.cross_validation_folds
                ));
            }
            if self.train_on_validation || self.training_demonstrations > 0 {
                return invalid(
                    "cross_validation_folds cannot be combined with train_on_validation or training_demonstrations"
                        .into(),
                );
            }
        }
        if self.model.anonymous_bystanders && self.model.drop_uninvolved_objects {
            return invalid(
                "model.anonymous_bystanders and model.drop_uninvolved_objects exclude each other (the second removes the bystanders)"
                    .into(),
            );
        }
        if let Some((class, _)) = self
            .model
            .class_categories
            .iter()
            .find(|(class, category)| class.trim().is_empty() || category.trim().is_empty())
        {
            return invalid(format!(
                "model.class_categories: empty class or category name (at {class:?})"
            ));
        }
        if !(self.training_scene_share > 0.0 && self.training_scene_share <= 1.0) {
            return invalid(format!(
                "training_scene_share must be in (0, 1], got {}",
                self.training_scene_share
            ));
        }
        if self.training_scene_share < 1.0
            && !(cross_validated && self.cross_validation_grouping == FoldGrouping::ObjectSet)
        {
            return invalid(
                "training_scene_share below 1 needs cross_validation_folds > 0 and cross_validation_grouping: object-set"
                    .into(),
            );
        }
        if !cross_validated && self.cross_validation_grouping != FoldGrouping::Demonstration {
            return invalid("cross_validation_grouping needs cross_validation_folds > 0".into());
        }
        if self.synthetic_only {
            if self.synthetic_training_sequences.is_none() {
                return invalid(
                    "synthetic_only needs synthetic_training_sequences (there would be nothing to train on)"
                        .into(),
                );
            }
            if self.train_on_validation
                || self.training_demonstrations > 0
                || self.training_scene_share < 1.0
            {
                return invalid(
                    "synthetic_only leaves the dataset's demonstrations out; train_on_validation, training_demonstrations and training_scene_share choose among them"
                        .into(),
                );
            }
            if self.model.held_class_prior_weight > 0.0 {
                return invalid(
                    "synthetic_only: the held-class prior counts the dataset's own training demonstrations, and there are none"
                        .into(),
                );
            }
        }
        let demo_options = self.train_on_validation
            || self.training_demonstrations > 0
            || cross_validated
            || self.synthetic_training_sequences.is_some()
            || self.synthetic_only;
        if demo_options
            && (self.dataset != DatasetName::Maniac || self.window_mode != WindowMode::DemoBounded)
        {
            return invalid(
                "train_on_validation, training_demonstrations, cross_validation_folds, synthetic_training_sequences and synthetic_only: MANIAC demo-bounded windows only"
                    .into(),
            );
        }
        Ok(())
    }

    /// The dataset root with relative paths resolved against the shared datasets folder.
    pub fn resolved_root(&self) -> PathBuf {
        if self.root.is_absolute() || self.root.exists() {
            self.root.clone()
        } else {
            manigraph_core::settings::shared_dir()
                .join("datasets")
                .join(&self.root)
        }
    }
}

/// Sets `key.path=value` inside a YAML mapping, creating nested mappings on the way.
fn set_path(tree: &mut serde_yaml_ng::Value, assignment: &str) -> std::result::Result<(), String> {
    use serde_yaml_ng::{Mapping, Value};
    let (key_path, raw) = assignment
        .split_once('=')
        .ok_or_else(|| "expected key.path=value".to_owned())?;
    let value: Value = serde_yaml_ng::from_str(raw).map_err(|e| e.to_string())?;
    let keys: Vec<&str> = key_path.split('.').collect();
    if keys.iter().any(|k| k.trim().is_empty()) {
        return Err("empty key".into());
    }
    let mut node = tree;
    for (i, key) in keys.iter().enumerate() {
        if node.is_null() {
            *node = Value::Mapping(Mapping::new());
        }
        let map = node
            .as_mapping_mut()
            .ok_or_else(|| format!("`{}` is not a mapping", keys[..i].join(".")))?;
        let key = Value::String((*key).to_owned());
        if i + 1 == keys.len() {
            map.insert(key, value);
            return Ok(());
        }
        node = map.entry(key).or_insert(Value::Null);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_set_nested_keys_and_typos_are_still_refused() {
        let dir = tempfile::tempdir().expect("tempdir");
        let file = dir.path().join("run.yaml");
        std::fs::write(&file, "window: 2\nmodel:\n  hidden: 32\n").expect("write");
        let set = |o: &[&str]| {
            let o: Vec<String> = o.iter().map(|s| (*s).to_owned()).collect();
            TrainConfig::from_yaml_file_with(&file, &o)
        };
        let c = set(&[
            "model.head_dropout=0.5",
            "weight_decay=0.01",
            "model.hidden=16",
        ])
        .expect("overrides");
        assert_eq!((c.window, c.model.hidden), (2, 16));
        assert_eq!((c.model.head_dropout, c.weight_decay), (0.5, 0.01));
        let e = set(&["model.hiden=3"]).expect_err("typo");
        assert!(
            e.to_string().contains("hiden") && e.to_string().contains("run.yaml"),
            "{e}"
        );
        let e = set(&["window"]).expect_err("no value");
        assert!(e.to_string().contains("key.path=value"), "{e}");
        let e = set(&["window.size=3"]).expect_err("not a mapping");
        assert!(e.to_string().contains("`window` is not a mapping"), "{e}");
    }

    #[test]
    fn class_substitution_is_read_and_refuses_unknown_keys() {
        let c = TrainConfig::from_yaml_str(
            "class_substitution:\n  rate: 0.5\n  groups:\n    - [Cup, Bowl]\n",
        )
        .expect("yaml");
        assert_eq!(c.class_substitution.rate, 0.5);
        assert_eq!(c.class_substitution.groups, [["Cup", "Bowl"]]);
        assert!(TrainConfig::default().class_substitution.is_off());
        let e = TrainConfig::from_yaml_str("class_substitution:\n  rat: 0.5\n")
            .expect_err("misspelt key");
        assert!(e.to_string().contains("rat"), "{e}");
    }

    #[test]
    fn detection_noise_is_read_and_checked() {
        let c = TrainConfig::from_yaml_str(
            "window: 4\ndetection_noise:\n  drop_object: 0.1\n  flip_contact: 0.05\n",
        )
        .expect("yaml");
        assert_eq!(c.detection_noise.drop_object, 0.1);
        assert_eq!(c.detection_noise.flip_contact, 0.05);
        c.check().expect("valid");
        assert!(TrainConfig::default().detection_noise.is_off());
        let c = TrainConfig::from_yaml_str("detection_noise:\n  drop_object: 2\n").expect("yaml");
        let e = c.check().expect_err("probability 2");
        assert!(
            e.to_string().contains("detection_noise: drop_object"),
            "{e}"
        );
        let e = TrainConfig::from_yaml_str("detection_noise:\n  drop: 0.1\n").expect_err("typo");
        assert!(e.to_string().contains("drop"), "{e}");
    }

    #[test]
    fn keyframe_skip_copies_are_read_and_checked() {
        let c = TrainConfig::from_yaml_str("keyframe_skip_copies: 1\nkeyframe_skip: 0.25\n")
            .expect("yaml");
        assert_eq!((c.keyframe_skip_copies, c.keyframe_skip), (1, 0.25));
        c.check().expect("valid");
        for bad in [
            "keyframe_skip_copies: 1\n",
            "keyframe_skip_copies: 1\nkeyframe_skip: 1.0\n",
            "keyframe_skip_copies: 1\nkeyframe_skip: .nan\n",
        ] {
            let e = TrainConfig::from_yaml_str(bad)
                .expect("yaml")
                .check()
                .expect_err(bad);
            assert!(
                e.to_string().contains("keyframe_skip must be in (0, 1)"),
                "{e}"
            );
        }
        let e = TrainConfig::from_yaml_str("keyframe_skip: 0.25\n")
            .expect("yaml")
            .check()
            .expect_err("no copies");
        assert!(e.to_string().contains("keyframe_skip_copies"), "{e}");
    }

    #[test]
    fn scene_grouping_and_anonymous_bystanders_are_read_and_checked() {
        let c = TrainConfig::from_yaml_str(
            "cross_validation_folds: 4\ncross_validation_grouping: object-set\nmodel:\n  anonymous_bystanders: true\n",
        )
        .expect("yaml");
        assert_eq!(c.cross_validation_grouping, FoldGrouping::ObjectSet);
        assert!(c.model.anonymous_bystanders);
        c.check().expect("valid");
        let both = TrainConfig::from_yaml_str(
            "model:\n  anonymous_bystanders: true\n  drop_uninvolved_objects: true\n",
        )
        .expect("yaml");
        let e = both.check().expect_err("they exclude each other");
        assert!(e.to_string().contains("anonymous_bystanders"), "{e}");
        let e = TrainConfig::from_yaml_str("cross_validation_grouping: scene\n")
            .expect_err("unknown grouping");
        assert!(e.to_string().contains("scene"), "{e}");
    }

    /// A training config whose `model:` block is `model` (indented lines).
    fn yaml(model: &str) -> TrainConfig {
        TrainConfig::from_yaml_str(&format!("model:\n{model}")).expect("yaml")
    }

    #[test]
    fn synthetic_only_needs_a_sequences_file_and_leaves_the_demonstrations_out() {
        let read = |text: &str| TrainConfig::from_yaml_str(text).expect("yaml");
        let file = "synthetic_training_sequences: seqs.json\n";
        let c = read(&format!(
            "{file}synthetic_only: true\ninit_from: runs/pretrained\n"
        ));
        assert!(c.synthetic_only);
        assert_eq!(c.init_from.as_deref(), Some(Path::new("runs/pretrained")));
        c.check().expect("valid");
        for (text, expected) in [
            (
                "synthetic_only: true\n".to_owned(),
                "needs synthetic_training_sequences",
            ),
            (
                format!("{file}synthetic_only: true\ntraining_demonstrations: 3\n"),
                "choose among them",
            ),
            (
                format!(
                    "{file}synthetic_only: true\ncross_validation_folds: 4\ncross_validation_grouping: object-set\ntraining_scene_share: 0.5\n"
                ),
                "choose among them",
            ),
            (
                format!(
                    "{file}synthetic_only: true\nmodel:\n  held_class_blind: true\n  held_class_prior_weight: 1.0\n"
                ),
                "held-class prior",
            ),
            (
                format!("{file}synthetic_only: true\ndataset: bimacs\n"),
                "MANIAC demo-bounded windows only",
            ),
        ] {
            let e = read(&text).check().expect_err(expected);
            assert!(e.to_string().contains(expected), "{text}: {e}");
        }
    }

    /// `key` takes each of `good`, refuses each of `bad` naming itself, and is refused in
    /// a reconstruction-only run (an option of the action loss).
    fn check_action_loss_option(key: &str, good: &[&str], bad: &[&str]) {
        let read = |text: &str| TrainConfig::from_yaml_str(text).expect("yaml");
        for value in good {
            read(&format!("{key}: {value}\n")).check().expect(value);
        }
        for value in bad {
            let e = read(&format!("{key}: {value}\n")).check().expect_err(value);
            assert!(e.to_string().contains(&format!("{key} (")), "{value}: {e}");
        }
        let e = read(&format!("objective: reconstruction\n{key}: {}\n", good[0]))
            .check()
            .expect_err("no action head");
        assert!(e.to_string().contains("no action head"), "{e}");
    }

    #[test]
    fn held_group_balance_is_a_power_and_needs_an_action_head() {
        check_action_loss_option(
            "held_group_balance",
            &["0.5", "1.0"],
            &["-0.1", "1.5", ".nan", ".inf"],
        );
    }

    #[test]
    fn mixup_alpha_is_bounded_and_needs_an_action_head() {
        check_action_loss_option("mixup_alpha", &["0.4", "10.0"], &["-0.1", "10.5", ".nan"]);
    }

    #[test]
    fn extra_convolutions_are_bounded() {
        yaml("  extra_convolutions: 4\n")
            .check()
            .expect("at the bound");
        let e = yaml("  extra_convolutions: 5\n")
            .check()
            .expect_err("past the bound");
        assert!(
            e.to_string().contains("model.extra_convolutions (5)"),
            "{e}"
        );
        assert!(TrainConfig::from_yaml_str("model:\n  extra_convolutions: -1\n").is_err());
    }

    #[test]
    fn the_held_class_prior_needs_a_blind_network_and_sane_numbers() {
        yaml("  held_class_blind: true\n  held_class_prior_weight: 1.0\n")
            .check()
            .expect("valid");
        yaml("  held_class_blind: true\n")
            .check()
            .expect("blind alone");
        let e = yaml("  held_class_prior_weight: 1.0\n")
            .check()
            .expect_err("not blind");
        assert!(e.to_string().contains("model.held_class_blind"), "{e}");
        for (bad, named) in [
            (
                "  held_class_blind: true\n  held_class_prior_weight: -1.0\n",
                "held_class_prior_weight",
            ),
            (
                "  held_class_blind: true\n  held_class_prior_weight: .nan\n",
                "held_class_prior_weight",
            ),
            (
                "  held_class_blind: true\n  held_class_prior_smoothing: 0.0\n",
                "held_class_prior_smoothing",
            ),
        ] {
            let e = yaml(bad).check().expect_err(bad);
            assert!(e.to_string().contains(named), "{e}");
        }
    }

    #[test]
    fn held_role_dropout_is_a_probability_of_the_held_role_block() {
        yaml("  held_role_classes: true\n  held_role_dropout: 0.5\n")
            .check()
            .expect("valid");
        for rate in ["-0.1", "1.5", ".nan"] {
            let e = yaml(&format!(
                "  held_role_classes: true\n  held_role_dropout: {rate}\n"
            ))
            .check()
            .expect_err(rate);
            assert!(e.to_string().contains("model.held_role_dropout"), "{e}");
        }
        let e = yaml("  held_role_dropout: 0.5\n")
            .check()
            .expect_err("no block to empty");
        assert!(e.to_string().contains("held_role_classes"), "{e}");
    }

    #[test]
    fn held_class_dropout_is_a_probability() {
        yaml("  held_class_dropout: 0.5\n").check().expect("valid");
        for rate in ["1.5", "-0.1"] {
            let e = yaml(&format!("  held_class_dropout: {rate}\n"))
                .check()
                .expect_err("out of range");
            assert!(e.to_string().contains("model.held_class_dropout"), "{e}");
        }
    }

    #[test]
    fn time_in_view_gates_need_the_count_and_exclude_each_other() {
        yaml("  seen_for_features: true\n  seen_for_beside_held: true\n")
            .check()
            .expect("valid");
        let e = yaml("  seen_for_near_held: true\n")
            .check()
            .expect_err("no count to gate");
        assert!(e.to_string().contains("seen_for_features"), "{e}");
        let e = yaml(
            "  seen_for_features: true\n  seen_for_near_held: true\n  seen_for_beside_held: true\n",
        )
        .check()
        .expect_err("two gates");
        assert!(e.to_string().contains("set one"), "{e}");
    }

    #[test]
    fn class_categories_are_read_in_sorted_order_and_empty_names_rejected() {
        let c = TrainConfig::from_yaml_str(
            "model:\n  class_categories:\n    Knife: utensil\n    Apple: food\n    Spoon: utensil\n",
        )
        .expect("yaml");
        c.check().expect("valid");
        assert_eq!(c.model.category_names(), vec!["food", "utensil"]);
        let empty = TrainConfig::from_yaml_str("model:\n  class_categories:\n    Knife: ''\n")
            .expect("yaml");
        let e = empty.check().expect_err("an empty category");
        assert!(e.to_string().contains("Knife"), "{e}");
    }

    #[test]
    fn cosine_decays_from_the_base_rate_to_one_percent() {
        let rate = |epoch| LrSchedule::Cosine.rate(0.1, epoch, 10);
        assert!((rate(1) - 0.1).abs() < 1e-12);
        assert!((rate(6) - (0.001 + 0.5 * 0.099)).abs() < 1e-12);
        assert!(rate(10) < rate(9) && rate(10) > 0.001);
        assert_eq!(LrSchedule::Constant.rate(0.1, 7, 10), 0.1);
    }

    #[test]
    fn defaults_are_the_thesis_maniac_network() {
        let c = TrainConfig::from_yaml_str("window: 2\n").expect("yaml");
        assert_eq!(c.window, 2);
        assert_eq!(c.model.hidden, 64);
        assert_eq!(c.model.lstm_layers, 4);
        assert_eq!(c.model.head, ActionHead::ThesisLstm);
    }

    #[test]
    fn unknown_keys_are_rejected() {
        let e = TrainConfig::from_yaml_str("windw: 2\n").expect_err("typo");
        assert!(e.to_string().contains("windw"), "{e}");
        let e = TrainConfig::from_yaml_str("model:\n  hiden: 3\n").expect_err("typo");
        assert!(e.to_string().contains("hiden"), "{e}");
        let e = TrainConfig::from_yaml_str("model:\n  head: transformer\n").expect_err("variant");
        assert!(e.to_string().contains("transformer"), "{e}");
    }
}

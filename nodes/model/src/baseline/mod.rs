//! A baseline without a graph network, to measure what the network adds: each window is a
//! set of event tokens in the manner of a semantic event chain ([`tokens`]), read by
//! multinomial logistic regression ([`logistic`]); the predictions are scored by the same
//! post-process as the network's ([`crate::evaluate`]). No libtorch.

pub mod logistic;
pub mod tokens;

use manigraph_core::Schema;

use crate::data::WindowSet;
use crate::evaluate::{Evaluation, Prediction, classification_of};
use logistic::{FeatureIndex, LogisticConfig, LogisticError, LogisticModel};
use tokens::Tokenizer;

/// A fitted baseline: the tokenizer of its schema, the training tokens it knows and the
/// regression over them.
#[derive(Debug, Clone)]
pub struct TokenBaseline {
    tokenizer: Tokenizer,
    features: FeatureIndex,
    model: LogisticModel,
}

impl TokenBaseline {
    /// Fits the baseline to a window set's windows and labels.
    pub fn fit(
        train: &WindowSet,
        schema: &Schema,
        config: &LogisticConfig,
    ) -> Result<Self, LogisticError> {
        let tokenizer = Tokenizer::new(schema);
        let tokens: Vec<_> = train.graphs.iter().map(|g| tokenizer.tokens(g)).collect();
        let features = FeatureIndex::fit(tokens.iter(), config.min_count);
        let samples: Vec<Vec<usize>> = tokens.iter().map(|t| features.encode(t)).collect();
        let labels: Vec<usize> = train.labels.iter().map(|&l| l as usize).collect();
        let model = LogisticModel::fit(
            &samples,
            &labels,
            schema.actions.len(),
            features.len(),
            config,
        )?;
        Ok(Self {
            tokenizer,
            features,
            model,
        })
    }

    /// How many training tokens the regression reads.
    pub fn feature_count(&self) -> usize {
        self.features.len()
    }

    /// Every window's prediction, scored as `evaluate` scores a network's.
    pub fn evaluate(&self, set: &WindowSet, schema: &Schema) -> Evaluation {
        let predictions: Vec<Prediction> = set
            .graphs
            .iter()
            .zip(&set.labels)
            .map(|(window, &label)| {
                let active = self.features.encode(&self.tokenizer.tokens(window));
                let probabilities: Vec<f32> = self
                    .model
                    .probabilities(&active)
                    .into_iter()
                    .map(|p| p as f32)
                    .collect();
                Prediction {
                    demonstration: window.sequence.clone(),
                    label: label as usize,
                    predicted: crate::metrics::top_class(&probabilities),
                    probabilities,
                }
            })
            .collect();
        Evaluation {
            classification: classification_of(&predictions, schema.actions.names()),
            reconstruction: None,
            predictions,
        }
    }
}

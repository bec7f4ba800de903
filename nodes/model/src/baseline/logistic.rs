//! Model of the baseline: multinomial logistic regression on sparse binary features (each
//! sample a list of active feature indices), fitted by full-batch Adam on the mean
//! cross-entropy plus an L2 penalty on the weights. Deterministic: no sampling anywhere.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// The fit's settings, fixed before the baseline's first run (docs/results.md says so).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LogisticConfig {
    /// Weight of `0.5 * ||W||^2` beside the mean cross-entropy (the bias is not penalised).
    pub l2: f64,
    /// Full-batch Adam steps.
    pub steps: usize,
    pub learning_rate: f64,
    /// A feature is kept only if at least this many training samples have it.
    pub min_count: usize,
}

impl Default for LogisticConfig {
    fn default() -> Self {
        Self {
            l2: 1e-3,
            steps: 400,
            learning_rate: 0.05,
            min_count: 2,
        }
    }
}

/// Feature names to indices, in name order (the same training samples give the same
/// indices).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct FeatureIndex {
    names: Vec<String>,
    index: BTreeMap<String, usize>,
}

impl FeatureIndex {
    /// The names that at least `min_count` of the samples have.
    pub fn fit<'a, S>(samples: impl IntoIterator<Item = S>, min_count: usize) -> Self
    where
        S: IntoIterator<Item = &'a String>,
    {
        let mut counts: BTreeMap<String, usize> = BTreeMap::new();
        for sample in samples {
            for name in sample {
                *counts.entry(name.clone()).or_insert(0) += 1;
            }
        }
        let names: Vec<String> = counts
            .into_iter()
            .filter(|(_, c)| *c >= min_count.max(1))
            .map(|(n, _)| n)
            .collect();
        let index = names
            .iter()
            .enumerate()
            .map(|(i, n)| (n.clone(), i))
            .collect();
        Self { names, index }
    }

    pub fn len(&self) -> usize {
        self.names.len()
    }

    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The indices of the known names among `sample` (unknown ones are left out).
    pub fn encode<'a>(&self, sample: impl IntoIterator<Item = &'a String>) -> Vec<usize> {
        let mut active: Vec<usize> = sample
            .into_iter()
            .filter_map(|n| self.index.get(n).copied())
            .collect();
        active.sort_unstable();
        active.dedup();
        active
    }
}

/// Problems with the fit's input.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LogisticError {
    #[error("no training samples")]
    NoSamples,
    #[error("{samples} samples but {labels} labels")]
    LengthMismatch { samples: usize, labels: usize },
    #[error("sample {sample} has label {label}, but there are {classes} classes")]
    LabelOutOfRange {
        sample: usize,
        label: usize,
        classes: usize,
    },
    #[error("sample {sample} has feature {feature}, but there are {features} features")]
    FeatureOutOfRange {
        sample: usize,
        feature: usize,
        features: usize,
    },
}

/// A fitted model: `weights[feature * classes + class]` and one bias per class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LogisticModel {
    pub classes: usize,
    pub features: usize,
    pub weights: Vec<f64>,
    pub bias: Vec<f64>,
}

impl LogisticModel {
    /// Fits `classes`-way logistic regression to the samples (active feature indices below
    /// `features`) and their labels.
    pub fn fit(
        samples: &[Vec<usize>],
        labels: &[usize],
        classes: usize,
        features: usize,
        config: &LogisticConfig,
    ) -> Result<Self, LogisticError> {
        if samples.is_empty() {
            return Err(LogisticError::NoSamples);
        }
        if samples.len() != labels.len() {
            return Err(LogisticError::LengthMismatch {
                samples: samples.len(),
                labels: labels.len(),
            });
        }
        for (sample, (active, &label)) in samples.iter().zip(labels).enumerate() {
            if label >= classes {
                return Err(LogisticError::LabelOutOfRange {
                    sample,
                    label,
                    classes,
                });
            }
            if let Some(&feature) = active.iter().find(|&&f| f >= features) {
                return Err(LogisticError::FeatureOutOfRange {
                    sample,
                    feature,
                    features,
                });
            }
        }
        let mut model = Self {
            classes,
            features,
            weights: vec![0.0; features * classes],
            bias: vec![0.0; classes],
        };
        let mut adam_weights = Adam::new(model.weights.len());
        let mut adam_bias = Adam::new(classes);
        let n = samples.len() as f64;
        let (mut grad_weights, mut grad_bias) =
            (vec![0.0; model.weights.len()], vec![0.0; classes]);
        for step in 1..=config.steps {
            grad_weights.fill(0.0);
            grad_bias.fill(0.0);
            for (active, &label) in samples.iter().zip(labels) {
                let mut p = model.probabilities(active);
                p[label] -= 1.0;
                for (g, d) in grad_bias.iter_mut().zip(&p) {
                    *g += d / n;
                }
                for &f in active {
                    for (g, d) in grad_weights[f * classes..(f + 1) * classes]
                        .iter_mut()
                        .zip(&p)
                    {
                        *g += d / n;
                    }
                }
            }
            for (g, w) in grad_weights.iter_mut().zip(&model.weights) {
                *g += config.l2 * w;
            }
            adam_weights.step(
                &mut model.weights,
                &grad_weights,
                config.learning_rate,
                step,
            );
            adam_bias.step(&mut model.bias, &grad_bias, config.learning_rate, step);
        }
        Ok(model)
    }

    /// The class probabilities of one sample (softmax of the bias plus its features'
    /// weights; unknown indices are ignored).
    pub fn probabilities(&self, active: &[usize]) -> Vec<f64> {
        let mut logits = self.bias.clone();
        for &f in active.iter().filter(|&&f| f < self.features) {
            for (l, w) in logits
                .iter_mut()
                .zip(&self.weights[f * self.classes..(f + 1) * self.classes])
            {
                *l += w;
            }
        }
        let top = logits.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let exps: Vec<f64> = logits.iter().map(|l| (l - top).exp()).collect();
        let sum: f64 = exps.iter().sum();
        exps.into_iter().map(|e| e / sum).collect()
    }
}

/// Adam's moment estimates for one parameter vector.
struct Adam {
    first: Vec<f64>,
    second: Vec<f64>,
}

impl Adam {
    const BETA1: f64 = 0.9;
    const BETA2: f64 = 0.999;
    const EPSILON: f64 = 1e-8;

    fn new(len: usize) -> Self {
        Self {
            first: vec![0.0; len],
            second: vec![0.0; len],
        }
    }

    fn step(&mut self, params: &mut [f64], grads: &[f64], learning_rate: f64, step: usize) {
        let correction1 = 1.0 - Self::BETA1.powi(step as i32);
        let correction2 = 1.0 - Self::BETA2.powi(step as i32);
        for ((p, g), (m, v)) in params
            .iter_mut()
            .zip(grads)
            .zip(self.first.iter_mut().zip(self.second.iter_mut()))
        {
            *m = Self::BETA1 * *m + (1.0 - Self::BETA1) * g;
            *v = Self::BETA2 * *v + (1.0 - Self::BETA2) * g * g;
            *p -= learning_rate * (*m / correction1) / ((*v / correction2).sqrt() + Self::EPSILON);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn the_index_keeps_names_seen_often_enough_in_name_order() {
        let samples = [names(&["b", "a"]), names(&["b", "c"]), names(&["b", "a"])];
        let index = FeatureIndex::fit(samples.iter(), 2);
        assert_eq!(index.len(), 2);
        assert_eq!(index.encode(&names(&["b", "a", "c", "z"])), vec![0, 1]);
        assert_eq!(FeatureIndex::fit(samples.iter(), 1).len(), 3);
    }

    #[test]
    fn a_separable_problem_is_fitted_and_its_probabilities_sum_to_one() {
        // Feature 0 means class 0, feature 1 class 1, feature 2 class 2; feature 3 is on
        // everywhere and says nothing.
        let samples = vec![
            vec![0, 3],
            vec![1, 3],
            vec![2, 3],
            vec![0],
            vec![1],
            vec![2],
        ];
        let labels = vec![0, 1, 2, 0, 1, 2];
        let config = LogisticConfig {
            l2: 1e-3,
            steps: 300,
            learning_rate: 0.1,
            min_count: 1,
        };
        let model = LogisticModel::fit(&samples, &labels, 3, 4, &config).expect("fit");
        for (sample, &label) in samples.iter().zip(&labels) {
            let p = model.probabilities(sample);
            assert!((p.iter().sum::<f64>() - 1.0).abs() < 1e-9);
            assert!(p[label] > 0.9, "{sample:?}: {p:?}");
        }
        // The uninformative feature gets (nearly) the same weight for every class.
        let w3 = &model.weights[3 * 3..4 * 3];
        let spread = w3.iter().copied().fold(f64::MIN, f64::max)
            - w3.iter().copied().fold(f64::MAX, f64::min);
        assert!(spread < 0.05, "{w3:?}");
        // The same data gives the same model.
        assert_eq!(
            LogisticModel::fit(&samples, &labels, 3, 4, &config).expect("fit"),
            model
        );
    }

    #[test]
    fn an_empty_sample_reads_the_class_frequencies() {
        // No features: the bias alone fits the label shares (3 of 4 are class 1).
        let samples = vec![vec![], vec![], vec![], vec![]];
        let labels = vec![1, 1, 1, 0];
        let config = LogisticConfig {
            steps: 500,
            ..LogisticConfig::default()
        };
        let p = LogisticModel::fit(&samples, &labels, 2, 0, &config)
            .expect("fit")
            .probabilities(&[]);
        assert!((p[1] - 0.75).abs() < 0.01, "{p:?}");
    }

    #[test]
    fn bad_input_is_refused_naming_the_sample() {
        let config = LogisticConfig::default();
        assert_eq!(
            LogisticModel::fit(&[], &[], 2, 1, &config),
            Err(LogisticError::NoSamples)
        );
        assert_eq!(
            LogisticModel::fit(&[vec![0]], &[2], 2, 1, &config),
            Err(LogisticError::LabelOutOfRange {
                sample: 0,
                label: 2,
                classes: 2
            })
        );
        assert_eq!(
            LogisticModel::fit(&[vec![0], vec![5]], &[0, 1], 2, 1, &config),
            Err(LogisticError::FeatureOutOfRange {
                sample: 1,
                feature: 5,
                features: 1
            })
        );
        assert_eq!(
            LogisticModel::fit(&[vec![0]], &[0, 1], 2, 1, &config),
            Err(LogisticError::LengthMismatch {
                samples: 1,
                labels: 2
            })
        );
    }
}

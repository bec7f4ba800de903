//! Causal smoothing of an online predictor's action probabilities over the consecutive
//! windows of one recording: an exponential moving average of the log probabilities (a
//! weighted geometric mean of the windows seen so far), so that one window that disagrees
//! with several before it is outvoted. It only looks back, so a stream can use it; the
//! price is a lag when the action changes (see the tests for how many windows).

use crate::error::{ModelError, Result};
use crate::evaluate::Prediction;

/// Probabilities below this are clamped before the logarithm (a softmax never gives 0, but
/// a report read back from JSON may).
const MIN_PROBABILITY: f32 = 1e-12;

/// The running smoother of one stream; [`ActionSmoother::reset`] when a recording starts.
#[derive(Debug, Clone, PartialEq)]
pub struct ActionSmoother {
    decay: f32,
    /// The smoothed log probabilities, once a window was seen.
    state: Option<Vec<f32>>,
}

impl ActionSmoother {
    /// `decay` in [0, 1): the weight of the past against the newest window (0: no smoothing).
    pub fn new(decay: f32) -> Result<Self> {
        if !(0.0..1.0).contains(&decay) {
            return Err(ModelError::Invalid(format!(
                "smoothing decay {decay}: must be at least 0 and below 1"
            )));
        }
        Ok(Self { decay, state: None })
    }

    pub fn decay(&self) -> f32 {
        self.decay
    }

    /// Forgets the past windows (a new recording starts).
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// Takes one window's probabilities and returns the smoothed ones (they sum to 1). A
    /// window with another number of classes than the last starts afresh.
    pub fn update(&mut self, probabilities: &[f32]) -> Vec<f32> {
        let logs = probabilities
            .iter()
            .map(|p| p.max(MIN_PROBABILITY).ln())
            .collect::<Vec<_>>();
        let state = match self.state.take() {
            Some(mut past) if past.len() == logs.len() => {
                for (s, l) in past.iter_mut().zip(&logs) {
                    *s = self.decay * *s + (1.0 - self.decay) * l;
                }
                past
            }
            _ => logs,
        };
        let normalised = softmax(&state);
        self.state = Some(state);
        normalised
    }
}

fn softmax(logits: &[f32]) -> Vec<f32> {
    let max = logits.iter().copied().fold(f32::NEG_INFINITY, f32::max);
    let exps: Vec<f32> = logits.iter().map(|l| (l - max).exp()).collect();
    let sum: f32 = exps.iter().sum();
    exps.iter().map(|e| e / sum).collect()
}

/// Smooths a report's window predictions in place, in their order (a demonstration's
/// windows are consecutive and in time order in `evaluate`'s reports), starting afresh at
/// every change of demonstration; `predicted` follows the smoothed probabilities.
pub fn smooth_predictions(predictions: &mut [Prediction], decay: f32) -> Result<()> {
    let mut smoother = ActionSmoother::new(decay)?;
    let mut last_demonstration: Option<&str> = None;
    for p in predictions.iter_mut() {
        if last_demonstration != Some(p.demonstration.as_str()) {
            smoother.reset();
        }
        p.probabilities = smoother.update(&p.probabilities);
        p.predicted = crate::metrics::top_k(&p.probabilities, 1)
            .first()
            .copied()
            .unwrap_or(0);
        last_demonstration = Some(p.demonstration.as_str());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn confident(class: usize) -> Vec<f32> {
        let mut p = vec![0.02; 4];
        p[class] = 0.94;
        p
    }

    #[test]
    fn no_decay_gives_each_window_its_own_probabilities() {
        let mut smoother = ActionSmoother::new(0.0).expect("valid decay");
        for class in [0, 2, 1] {
            let out = smoother.update(&confident(class));
            for (a, b) in out.iter().zip(&confident(class)) {
                assert!((a - b).abs() < 1e-6, "{out:?}");
            }
        }
    }

    #[test]
    fn one_disagreeing_window_is_outvoted_and_a_lasting_change_wins_after_a_lag() {
        // Decay 0.75, confident windows: the past outweighs the newest window until
        // 0.75^k < 1/2, that is for two windows; the third window of the new action wins.
        let mut smoother = ActionSmoother::new(0.75).expect("valid decay");
        for _ in 0..5 {
            smoother.update(&confident(0));
        }
        let argmax = |p: &[f32]| crate::metrics::top_k(p, 1)[0];
        let after: Vec<usize> = (0..4)
            .map(|_| argmax(&smoother.update(&confident(3))))
            .collect();
        assert_eq!(after, vec![0, 0, 3, 3]);
        let sum: f32 = smoother.update(&confident(3)).iter().sum();
        assert!((sum - 1.0).abs() < 1e-5);
    }

    #[test]
    fn reset_forgets_the_past() {
        let mut smoother = ActionSmoother::new(0.9).expect("valid decay");
        for _ in 0..10 {
            smoother.update(&confident(0));
        }
        smoother.reset();
        let out = smoother.update(&confident(2));
        assert!((out[2] - 0.94).abs() < 1e-6, "{out:?}");
    }

    #[test]
    fn decays_outside_zero_to_one_are_refused() {
        for bad in [-0.1, 1.0, 1.5, f32::NAN] {
            let err = ActionSmoother::new(bad).expect_err("refused");
            assert!(err.to_string().contains("smoothing decay"), "{err}");
        }
    }

    #[test]
    fn a_report_is_smoothed_within_each_demonstration_only() {
        let window = |demonstration: &str, class: usize| Prediction {
            demonstration: demonstration.into(),
            label: 0,
            predicted: class,
            probabilities: confident(class),
        };
        let mut predictions = vec![
            window("a", 0),
            window("a", 0),
            window("a", 0),
            window("a", 1),
            window("b", 1),
        ];
        smooth_predictions(&mut predictions, 0.75).expect("valid decay");
        let predicted: Vec<usize> = predictions.iter().map(|p| p.predicted).collect();
        // The lone disagreeing window of "a" is outvoted; "b" starts afresh.
        assert_eq!(predicted, vec![0, 0, 0, 0, 1]);
        assert!((predictions[4].probabilities[1] - 0.94).abs() < 1e-6);
    }
}

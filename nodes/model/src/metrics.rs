//! Post-processing: classification and reconstruction metrics (sklearn conventions).

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

/// Precision, recall, F1 and support of one class or one average.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Prf {
    pub precision: f64,
    pub recall: f64,
    pub f1: f64,
    pub support: usize,
}

/// Scores of a set of predictions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassificationReport {
    pub n_samples: usize,
    pub accuracy: f64,
    /// Label names in label-id order (rows / columns of `confusion`).
    pub labels: Vec<String>,
    /// `confusion[true][predicted]`.
    pub confusion: Vec<Vec<usize>>,
    /// Per label present in truth or prediction (sklearn's default label set).
    pub per_class: Vec<(String, Prf)>,
    pub micro: Prf,
    pub macro_avg: Prf,
    pub weighted: Prf,
    pub top3_accuracy: f64,
    /// Top-3 counted as correct when the truth is among the 3 best, else the best guess.
    pub top3_macro: Prf,
    pub top3_weighted: Prf,
}

fn safe_div(a: f64, b: f64) -> f64 {
    if b == 0.0 { 0.0 } else { a / b }
}

fn f1(p: f64, r: f64) -> f64 {
    safe_div(2.0 * p * r, p + r)
}

/// F1 from true-positive, false-positive and false-negative counts (0 when all are 0).
pub fn f1_from_counts(tp: usize, fp: usize, fn_: usize) -> f64 {
    safe_div(2.0 * tp as f64, (2 * tp + fp + fn_) as f64)
}

/// Indices of the `k` largest scores, best first.
pub fn top_k(scores: &[f32], k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]).then(a.cmp(&b)));
    order.truncate(k);
    order
}

/// The index of the largest score (the first of equal ones; 0 for no scores).
pub fn top_class(scores: &[f32]) -> usize {
    top_k(scores, 1).first().copied().unwrap_or(0)
}

/// P/R/F1 per class, micro, macro and weighted, over the labels present in either list.
pub(crate) fn prf_table(
    truth: &[usize],
    predicted: &[usize],
    labels: &[String],
) -> (Vec<(String, Prf)>, Prf, Prf, Prf) {
    let present: BTreeSet<usize> = truth.iter().chain(predicted).copied().collect();
    let mut per_class = Vec::new();
    let (mut macro_p, mut macro_r, mut macro_f) = (0.0, 0.0, 0.0);
    let (mut w_p, mut w_r, mut w_f) = (0.0, 0.0, 0.0);
    for &c in &present {
        let tp = truth
            .iter()
            .zip(predicted)
            .filter(|(t, p)| **t == c && **p == c)
            .count() as f64;
        let predicted_c = predicted.iter().filter(|p| **p == c).count() as f64;
        let support = truth.iter().filter(|t| **t == c).count();
        let p = safe_div(tp, predicted_c);
        let r = safe_div(tp, support as f64);
        let f = f1(p, r);
        macro_p += p;
        macro_r += r;
        macro_f += f;
        w_p += p * support as f64;
        w_r += r * support as f64;
        w_f += f * support as f64;
        let name = labels.get(c).cloned().unwrap_or_else(|| c.to_string());
        per_class.push((
            name,
            Prf {
                precision: p,
                recall: r,
                f1: f,
                support,
            },
        ));
    }
    let k = present.len() as f64;
    let n = truth.len();
    let correct = truth.iter().zip(predicted).filter(|(t, p)| t == p).count() as f64;
    let micro_value = safe_div(correct, n as f64);
    let micro = Prf {
        precision: micro_value,
        recall: micro_value,
        f1: micro_value,
        support: n,
    };
    let macro_avg = Prf {
        precision: safe_div(macro_p, k),
        recall: safe_div(macro_r, k),
        f1: safe_div(macro_f, k),
        support: n,
    };
    let weighted = Prf {
        precision: safe_div(w_p, n as f64),
        recall: safe_div(w_r, n as f64),
        f1: safe_div(w_f, n as f64),
        support: n,
    };
    (per_class, micro, macro_avg, weighted)
}

impl ClassificationReport {
    /// `truth[i]` is the label id of sample i, `scores[i]` its per-label scores.
    pub fn compute(truth: &[usize], scores: &[Vec<f32>], labels: &[String]) -> Self {
        let predicted: Vec<usize> = scores
            .iter()
            .map(|s| top_k(s, 1).first().copied().unwrap_or(0))
            .collect();
        let top3: Vec<usize> = truth
            .iter()
            .zip(scores)
            .zip(&predicted)
            .map(|((t, s), p)| if top_k(s, 3).contains(t) { *t } else { *p })
            .collect();
        let n = truth.len();
        let mut confusion = vec![vec![0usize; labels.len()]; labels.len()];
        for (&t, &p) in truth.iter().zip(&predicted) {
            if t < labels.len() && p < labels.len() {
                confusion[t][p] += 1;
            }
        }
        let (per_class, micro, macro_avg, weighted) = prf_table(truth, &predicted, labels);
        let (_, _, top3_macro, top3_weighted) = prf_table(truth, &top3, labels);
        let top3_hits = truth.iter().zip(&top3).filter(|(t, p)| t == p).count();
        Self {
            n_samples: n,
            accuracy: micro.recall,
            labels: labels.to_vec(),
            confusion,
            per_class,
            micro,
            macro_avg,
            weighted,
            top3_accuracy: safe_div(top3_hits as f64, n as f64),
            top3_macro,
            top3_weighted,
        }
    }
}

/// ROC-AUC of scores against binary targets (ties get the average rank); `None` when only
/// one class is present.
pub fn roc_auc(scores: &[f32], targets: &[bool]) -> Option<f64> {
    let positives = targets.iter().filter(|t| **t).count();
    let negatives = targets.len() - positives;
    if positives == 0 || negatives == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[a].total_cmp(&scores[b]));
    let mut rank_sum = 0.0;
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        let average_rank = (i + j) as f64 / 2.0 + 1.0;
        for &k in &order[i..=j] {
            if targets[k] {
                rank_sum += average_rank;
            }
        }
        i = j + 1;
    }
    let p = positives as f64;
    Some((rank_sum - p * (p + 1.0) / 2.0) / (p * negatives as f64))
}

/// Average precision (sklearn's step-wise definition, tied scores form one threshold).
pub fn average_precision(scores: &[f32], targets: &[bool]) -> Option<f64> {
    let positives = targets.iter().filter(|t| **t).count();
    if positives == 0 {
        return None;
    }
    let mut order: Vec<usize> = (0..scores.len()).collect();
    order.sort_by(|&a, &b| scores[b].total_cmp(&scores[a]));
    let (mut tp, mut fp, mut ap, mut last_recall) = (0.0, 0.0, 0.0, 0.0);
    let mut i = 0;
    while i < order.len() {
        let mut j = i;
        while j + 1 < order.len() && scores[order[j + 1]] == scores[order[i]] {
            j += 1;
        }
        for &k in &order[i..=j] {
            if targets[k] {
                tp += 1.0;
            } else {
                fp += 1.0;
            }
        }
        let recall = tp / positives as f64;
        let precision = tp / (tp + fp);
        ap += (recall - last_recall) * precision;
        last_recall = recall;
        i = j + 1;
    }
    Some(ap)
}

/// Share of samples whose predicted count is within each tolerance of the true count.
pub fn within_tolerances(predicted: &[i64], truth: &[i64], tolerances: &[i64]) -> Vec<(i64, f64)> {
    tolerances
        .iter()
        .map(|&tol| {
            let hits = predicted
                .iter()
                .zip(truth)
                .filter(|(p, t)| (**p - **t).abs() <= tol)
                .count();
            (tol, safe_div(hits as f64, truth.len() as f64))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-9, "{a} != {b}");
    }

    fn one_hot(c: usize) -> Vec<f32> {
        let mut v = vec![0.0; 3];
        v[c] = 1.0;
        v
    }

    #[test]
    fn classification_matches_a_hand_computed_case() {
        // truth:     0 0 0 1 1 2
        // predicted: 0 0 1 1 2 2
        let truth = [0, 0, 0, 1, 1, 2];
        let scores: Vec<Vec<f32>> = [0, 0, 1, 1, 2, 2].iter().map(|&p| one_hot(p)).collect();
        let labels: Vec<String> = ["a", "b", "c"].iter().map(|s| s.to_string()).collect();
        let r = ClassificationReport::compute(&truth, &scores, &labels);
        close(r.accuracy, 4.0 / 6.0);
        // class a: P 2/2, R 2/3; b: P 1/2, R 1/2; c: P 1/2, R 1/1
        let fa = f1(1.0, 2.0 / 3.0);
        let fb = 0.5;
        let fc = f1(0.5, 1.0);
        close(r.macro_avg.precision, (1.0 + 0.5 + 0.5) / 3.0);
        close(r.macro_avg.recall, (2.0 / 3.0 + 0.5 + 1.0) / 3.0);
        close(r.macro_avg.f1, (fa + fb + fc) / 3.0);
        close(r.weighted.precision, (3.0 * 1.0 + 2.0 * 0.5 + 0.5) / 6.0);
        close(r.weighted.recall, r.accuracy);
        close(r.weighted.f1, (3.0 * fa + 2.0 * fb + fc) / 6.0);
        assert_eq!(
            r.confusion,
            vec![vec![2, 1, 0], vec![0, 1, 1], vec![0, 0, 1]]
        );
        // Each sample's truth is among the top 3 of 3 classes.
        close(r.top3_accuracy, 1.0);
    }

    #[test]
    fn top3_uses_the_three_best_scores() {
        let truth = [3, 0];
        let scores = vec![vec![0.4, 0.3, 0.2, 0.1], vec![0.1, 0.2, 0.3, 0.4]];
        let labels: Vec<String> = (0..4).map(|i| i.to_string()).collect();
        let r = ClassificationReport::compute(&truth, &scores, &labels);
        close(r.accuracy, 0.0);
        close(r.top3_accuracy, 0.0);
        let scores = vec![vec![0.4, 0.3, 0.1, 0.2], vec![0.3, 0.2, 0.1, 0.4]];
        close(
            ClassificationReport::compute(&truth, &scores, &labels).top3_accuracy,
            1.0,
        );
    }

    #[test]
    fn auc_and_ap_match_hand_computed_values() {
        // scores 0.1(-) 0.4(+) 0.35(-) 0.8(+): pairs (+,-): (0.4>0.1) (0.4>0.35) (0.8>..)x2 -> 4/4
        close(
            roc_auc(&[0.1, 0.4, 0.35, 0.8], &[false, true, false, true]).expect("auc"),
            1.0,
        );
        // sklearn example: y = [0, 0, 1, 1], s = [0.1, 0.4, 0.35, 0.8] -> AUC 0.75, AP 0.8333
        let t = [false, false, true, true];
        let s = [0.1, 0.4, 0.35, 0.8];
        close(roc_auc(&s, &t).expect("auc"), 0.75);
        close(average_precision(&s, &t).expect("ap"), 0.8333333333333333);
        // ties: all equal -> AUC 0.5, AP = prevalence
        close(roc_auc(&[0.5; 4], &t).expect("auc"), 0.5);
        close(average_precision(&[0.5; 4], &t).expect("ap"), 0.5);
        assert!(roc_auc(&[0.1, 0.2], &[true, true]).is_none());
    }

    #[test]
    fn f1_from_counts_matches_precision_and_recall() {
        // 3 hits, 1 false alarm, 2 misses: P = 3/4, R = 3/5, F1 = 2PR / (P + R) = 2/3.
        assert!((super::f1_from_counts(3, 1, 2) - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(super::f1_from_counts(0, 0, 0), 0.0);
    }

    #[test]
    fn tolerances_count_absolute_errors() {
        let got = within_tolerances(&[3, 5, 9], &[3, 4, 5], &[0, 1, 4]);
        assert_eq!(got, vec![(0, 1.0 / 3.0), (1, 2.0 / 3.0), (4, 1.0)]);
    }
}

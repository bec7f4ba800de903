//! Post-processing: how far a score could move with other demonstrations of the same
//! actions. A split's windows are not independent samples: the windows of one
//! demonstration overlap and share its scene, and MANIAC's test split has only two
//! demonstrations per action. So the bootstrap resamples demonstrations, not windows, and
//! it does so within each action (every resample holds every action, as the split does).

use serde::{Deserialize, Serialize};

use crate::metrics::prf_table;
use crate::train::SplitMix64;

/// A two-sided percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    pub low: f64,
    pub high: f64,
}

/// Percentile intervals of the demonstration bootstrap.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BootstrapReport {
    pub resamples: usize,
    pub seed: u64,
    /// The share of resamples inside each interval (0.95: the 2.5th to 97.5th percentile).
    pub level: f64,
    pub demonstrations: usize,
    pub accuracy: Interval,
    pub weighted_f1: Interval,
    pub macro_f1: Interval,
}

/// One demonstration's windows and how many of them were right.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct DemonstrationScore {
    pub demonstration: String,
    /// The label of most of its windows (the lowest label id on a tie).
    pub label: usize,
    pub windows: usize,
    pub correct: usize,
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum BootstrapError {
    #[error("{what}: {got} entries for {expected} windows")]
    LengthMismatch {
        what: &'static str,
        got: usize,
        expected: usize,
    },
    #[error("no windows to resample")]
    Empty,
    #[error("the bootstrap needs at least one resample")]
    NoResamples,
    #[error("the interval level must be in (0, 1), got {0}")]
    Level(f64),
}

/// Every demonstration's window count and hits, in order of first appearance.
pub fn per_demonstration(
    truth: &[usize],
    predicted: &[usize],
    demonstrations: &[String],
) -> Result<Vec<DemonstrationScore>, BootstrapError> {
    check_lengths(truth, predicted, demonstrations)?;
    Ok(group(truth, demonstrations)
        .into_iter()
        .map(|(demonstration, label, windows)| DemonstrationScore {
            demonstration,
            label,
            correct: windows
                .iter()
                .filter(|&&i| truth[i] == predicted[i])
                .count(),
            windows: windows.len(),
        })
        .collect())
}

/// Percentile intervals of accuracy, weighted F1 and macro F1 (sklearn's, as in
/// [`crate::metrics::ClassificationReport`]) over `resamples` stratified demonstration
/// resamples: each action's demonstrations are drawn with replacement, as many as it has.
pub fn demonstration_bootstrap(
    truth: &[usize],
    predicted: &[usize],
    demonstrations: &[String],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<BootstrapReport, BootstrapError> {
    let (count, [scores]) =
        resampled_scores(truth, [predicted], demonstrations, resamples, level, seed)?;
    Ok(BootstrapReport {
        resamples,
        seed,
        level,
        demonstrations: count,
        accuracy: interval(scores.accuracy, level),
        weighted_f1: interval(scores.weighted_f1, level),
        macro_f1: interval(scores.macro_f1, level),
    })
}

/// Two models' predictions on the same windows, compared on the same resamples.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedReport {
    pub resamples: usize,
    pub seed: u64,
    pub level: f64,
    pub demonstrations: usize,
    /// Intervals of the second model's score minus the first's.
    pub accuracy_difference: Interval,
    pub weighted_f1_difference: Interval,
    pub macro_f1_difference: Interval,
    /// The share of resamples in which the second model's accuracy is higher, and lower.
    pub second_more_accurate: f64,
    pub second_less_accurate: f64,
}

/// The paired demonstration bootstrap of `second` against `first` (the same windows, in
/// the same order): both are scored on each resample, so what the two share (the hard
/// demonstrations) cancels out of the difference.
pub fn paired_bootstrap(
    truth: &[usize],
    first: &[usize],
    second: &[usize],
    demonstrations: &[String],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<PairedReport, BootstrapError> {
    let (count, [a, b]) = resampled_scores(
        truth,
        [first, second],
        demonstrations,
        resamples,
        level,
        seed,
    )?;
    let difference =
        |x: &[f64], y: &[f64]| -> Vec<f64> { y.iter().zip(x).map(|(y, x)| y - x).collect() };
    let accuracy = difference(&a.accuracy, &b.accuracy);
    let share = |keep: fn(f64) -> bool| {
        accuracy.iter().filter(|d| keep(**d)).count() as f64 / resamples as f64
    };
    Ok(PairedReport {
        resamples,
        seed,
        level,
        demonstrations: count,
        second_more_accurate: share(|d| d > 0.0),
        second_less_accurate: share(|d| d < 0.0),
        accuracy_difference: interval(accuracy, level),
        weighted_f1_difference: interval(difference(&a.weighted_f1, &b.weighted_f1), level),
        macro_f1_difference: interval(difference(&a.macro_f1, &b.macro_f1), level),
    })
}

/// Each prediction set's scores on every resample.
#[derive(Default)]
struct ResampledScores {
    accuracy: Vec<f64>,
    weighted_f1: Vec<f64>,
    macro_f1: Vec<f64>,
}

/// The number of demonstrations, and each prediction set's scores on every resample.
fn resampled_scores<const N: usize>(
    truth: &[usize],
    predictions: [&[usize]; N],
    demonstrations: &[String],
    resamples: usize,
    level: f64,
    seed: u64,
) -> Result<(usize, [ResampledScores; N]), BootstrapError> {
    for predicted in predictions {
        check_lengths(truth, predicted, demonstrations)?;
    }
    if resamples == 0 {
        return Err(BootstrapError::NoResamples);
    }
    if !(level > 0.0 && level < 1.0) {
        return Err(BootstrapError::Level(level));
    }
    let groups = group(truth, demonstrations);
    let mut strata: Vec<(usize, Vec<&[usize]>)> = Vec::new();
    for (_, label, windows) in &groups {
        match strata.iter_mut().find(|(l, _)| l == label) {
            Some((_, members)) => members.push(windows),
            None => strata.push((*label, vec![windows])),
        }
    }
    let mut rng = SplitMix64::new(seed);
    let mut scores: [ResampledScores; N] = std::array::from_fn(|_| ResampledScores::default());
    let mut drawn_windows = Vec::new();
    let (mut t, mut p) = (Vec::new(), Vec::new());
    for _ in 0..resamples {
        drawn_windows.clear();
        for (_, members) in &strata {
            for _ in 0..members.len() {
                let drawn = members[(rng.next_u64() % members.len() as u64) as usize];
                drawn_windows.extend_from_slice(drawn);
            }
        }
        t.clear();
        t.extend(drawn_windows.iter().map(|&i| truth[i]));
        for (predicted, out) in predictions.iter().zip(&mut scores) {
            p.clear();
            p.extend(drawn_windows.iter().map(|&i| predicted[i]));
            let (_, micro, macro_avg, weighted_avg) = prf_table(&t, &p, &[]);
            out.accuracy.push(micro.recall);
            out.weighted_f1.push(weighted_avg.f1);
            out.macro_f1.push(macro_avg.f1);
        }
    }
    Ok((groups.len(), scores))
}

/// The central `level` interval of `values`.
fn interval(mut values: Vec<f64>, level: f64) -> Interval {
    values.sort_by(f64::total_cmp);
    Interval {
        low: quantile(&values, (1.0 - level) / 2.0),
        high: quantile(&values, (1.0 + level) / 2.0),
    }
}

fn check_lengths(
    truth: &[usize],
    predicted: &[usize],
    demonstrations: &[String],
) -> Result<(), BootstrapError> {
    if truth.is_empty() {
        return Err(BootstrapError::Empty);
    }
    for (what, got) in [
        ("predicted labels", predicted.len()),
        ("demonstration names", demonstrations.len()),
    ] {
        if got != truth.len() {
            return Err(BootstrapError::LengthMismatch {
                what,
                got,
                expected: truth.len(),
            });
        }
    }
    Ok(())
}

/// (demonstration, majority label, window indices), in order of first appearance.
fn group(truth: &[usize], demonstrations: &[String]) -> Vec<(String, usize, Vec<usize>)> {
    let mut groups: Vec<(String, Vec<usize>)> = Vec::new();
    for (i, name) in demonstrations.iter().enumerate() {
        match groups.iter_mut().find(|(n, _)| n == name) {
            Some((_, windows)) => windows.push(i),
            None => groups.push((name.clone(), vec![i])),
        }
    }
    groups
        .into_iter()
        .map(|(name, windows)| {
            let mut counts: Vec<(usize, usize)> = Vec::new();
            for &i in &windows {
                match counts.iter_mut().find(|(label, _)| *label == truth[i]) {
                    Some((_, n)) => *n += 1,
                    None => counts.push((truth[i], 1)),
                }
            }
            // Most windows first, then the lowest label id.
            counts.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(&b.0)));
            (name, counts[0].0, windows)
        })
        .collect()
}

/// The `q` quantile of sorted `values`, linear between order statistics (numpy's default).
fn quantile(sorted: &[f64], q: f64) -> f64 {
    let position = q * (sorted.len() - 1) as f64;
    let (below, above) = (position.floor() as usize, position.ceil() as usize);
    let fraction = position - below as f64;
    sorted[below] + (sorted[above] - sorted[below]) * fraction
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(list: &[&str]) -> Vec<String> {
        list.iter().map(|s| s.to_string()).collect()
    }

    /// Action 0: demonstration a1 (2 windows right) and a2 (2 windows read as action 1);
    /// action 1: demonstration b1 (2 windows right).
    fn three_demonstrations() -> (Vec<usize>, Vec<usize>, Vec<String>) {
        (
            vec![0, 0, 0, 0, 1, 1],
            vec![0, 0, 1, 1, 1, 1],
            names(&["a1", "a1", "a2", "a2", "b1", "b1"]),
        )
    }

    #[test]
    fn per_demonstration_counts_hits_in_order() {
        let (truth, predicted, demos) = three_demonstrations();
        let scores = per_demonstration(&truth, &predicted, &demos).expect("scores");
        let summary: Vec<(&str, usize, usize, usize)> = scores
            .iter()
            .map(|s| (s.demonstration.as_str(), s.label, s.windows, s.correct))
            .collect();
        assert_eq!(
            summary,
            vec![("a1", 0, 2, 2), ("a2", 0, 2, 0), ("b1", 1, 2, 2)]
        );
    }

    #[test]
    fn resamples_stay_within_each_action() {
        // Action 0 draws {a1, a1} (accuracy 6/6), {a1, a2} (4/6) or {a2, a2} (2/6), with
        // chances 1/4, 1/2, 1/4; b1 is always drawn. The 95 % interval therefore runs
        // from 2/6 to 1.
        let (truth, predicted, demos) = three_demonstrations();
        let report =
            demonstration_bootstrap(&truth, &predicted, &demos, 2000, 0.95, 7).expect("report");
        assert_eq!(report.demonstrations, 3);
        assert!(
            (report.accuracy.low - 2.0 / 6.0).abs() < 1e-12,
            "{report:?}"
        );
        assert!((report.accuracy.high - 1.0).abs() < 1e-12, "{report:?}");
        // {a2, a2}: action 0 has F1 0, action 1 precision 2/6 and recall 1 (F1 1/2), so
        // macro F1 = 1/4.
        assert!((report.macro_f1.low - 0.25).abs() < 1e-12, "{report:?}");
        assert!((report.macro_f1.high - 1.0).abs() < 1e-12, "{report:?}");
        // The middle interval holds only {a1, a2}: accuracy 4/6.
        let middle =
            demonstration_bootstrap(&truth, &predicted, &demos, 2000, 0.4, 7).expect("report");
        assert!(
            (middle.accuracy.low - 4.0 / 6.0).abs() < 1e-12,
            "{middle:?}"
        );
        assert!(
            (middle.accuracy.high - 4.0 / 6.0).abs() < 1e-12,
            "{middle:?}"
        );
        // The same seed draws the same resamples.
        assert_eq!(
            report,
            demonstration_bootstrap(&truth, &predicted, &demos, 2000, 0.95, 7).expect("again")
        );
    }

    #[test]
    fn a_paired_difference_cancels_the_shared_demonstrations() {
        // The second model also gets a2 right: it gains 2 windows wherever a2 is drawn once
        // (4/6 -> 6/6) and 4 where it is drawn twice (2/6 -> 6/6), and never loses.
        let (truth, first, demos) = three_demonstrations();
        let report =
            paired_bootstrap(&truth, &first, &truth, &demos, 2000, 0.95, 3).expect("report");
        assert!(
            (report.accuracy_difference.low - 0.0).abs() < 1e-12,
            "{report:?}"
        );
        assert!(
            (report.accuracy_difference.high - 4.0 / 6.0).abs() < 1e-12,
            "{report:?}"
        );
        // {a1, a1} (a quarter of the resamples) is a tie.
        assert!(
            (report.second_more_accurate - 0.75).abs() < 0.05,
            "{report:?}"
        );
        assert_eq!(report.second_less_accurate, 0.0);
        // A model against itself differs nowhere.
        let same = paired_bootstrap(&truth, &first, &first, &demos, 100, 0.95, 3).expect("report");
        assert_eq!(
            same.accuracy_difference,
            Interval {
                low: 0.0,
                high: 0.0
            }
        );
        assert_eq!(
            (same.second_more_accurate, same.second_less_accurate),
            (0.0, 0.0)
        );
    }

    #[test]
    fn a_perfect_score_has_no_spread() {
        let (truth, _, demos) = three_demonstrations();
        let report = demonstration_bootstrap(&truth, &truth, &demos, 100, 0.95, 0).expect("report");
        for interval in [report.accuracy, report.weighted_f1, report.macro_f1] {
            assert_eq!(
                interval,
                Interval {
                    low: 1.0,
                    high: 1.0
                }
            );
        }
    }

    #[test]
    fn bad_inputs_are_named() {
        let (truth, predicted, demos) = three_demonstrations();
        let error = demonstration_bootstrap(&truth, &predicted[1..], &demos, 10, 0.95, 0)
            .expect_err("short predictions");
        assert_eq!(
            error.to_string(),
            "predicted labels: 5 entries for 6 windows"
        );
        let error = per_demonstration(&truth, &predicted, &demos[..2]).expect_err("short names");
        assert_eq!(
            error.to_string(),
            "demonstration names: 2 entries for 6 windows"
        );
        assert_eq!(
            demonstration_bootstrap(&truth, &predicted, &demos, 0, 0.95, 0),
            Err(BootstrapError::NoResamples)
        );
        assert_eq!(
            demonstration_bootstrap(&truth, &predicted, &demos, 10, 1.0, 0),
            Err(BootstrapError::Level(1.0))
        );
        assert_eq!(
            demonstration_bootstrap(&[], &[], &[], 10, 0.95, 0),
            Err(BootstrapError::Empty)
        );
    }
}

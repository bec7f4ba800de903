//! Manifold mixup of the action head's input (`TrainConfig::mixup_alpha`): one Beta(a, a)
//! share and one pairing of the windows per batch, drawn from the run's own stream so a run
//! stays reproducible and its shuffles stay those of a run without mixup.

use tch::Tensor;

use crate::train::SplitMix64;

/// One batch's mix: window `i` becomes `share` of itself plus `1 - share` of window
/// `partner[i]`.
#[derive(Debug)]
pub struct Mixup {
    pub share: f64,
    /// `[B]` (int64): each window's partner, a permutation of the batch.
    pub partner: Tensor,
}

impl Mixup {
    /// Draws the share from Beta(`alpha`, `alpha`) and a uniform pairing of `windows`.
    pub fn draw(alpha: f64, windows: usize, rng: &mut SplitMix64) -> Self {
        let share = beta(alpha, alpha, rng);
        let mut partner: Vec<i64> = (0..windows as i64).collect();
        rng.shuffle(&mut partner);
        Self {
            share,
            partner: Tensor::from_slice(&partner),
        }
    }

    /// `share * x + (1 - share) * x[partner]` along the first (window) axis.
    pub fn mix(&self, x: &Tensor) -> Tensor {
        x * self.share + x.index_select(0, &self.partner) * (1.0 - self.share)
    }

    /// The partners' labels.
    pub fn partner_labels(&self, labels: &Tensor) -> Tensor {
        labels.index_select(0, &self.partner)
    }
}

/// A Gamma(`shape`, 1) draw (Marsaglia and Tsang 2000; shapes below 1 through
/// `Gamma(shape + 1) * U^(1 / shape)`).
fn gamma(shape: f64, rng: &mut SplitMix64) -> f64 {
    if shape < 1.0 {
        let u = rng.next_f64().max(f64::MIN_POSITIVE);
        return gamma(shape + 1.0, rng) * u.powf(1.0 / shape);
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = rng.normal();
        let v = (1.0 + c * x).powi(3);
        if v <= 0.0 {
            continue;
        }
        let u = rng.next_f64().max(f64::MIN_POSITIVE);
        if u.ln() < 0.5 * x * x + d - d * v + d * v.ln() {
            return d * v;
        }
    }
}

/// A Beta(`a`, `b`) draw as `X / (X + Y)` of two Gamma draws.
pub fn beta(a: f64, b: f64, rng: &mut SplitMix64) -> f64 {
    let x = gamma(a, rng);
    let y = gamma(b, rng);
    if x + y > 0.0 { x / (x + y) } else { 0.5 }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn moments(a: f64, draws: usize) -> (f64, f64) {
        let mut rng = SplitMix64::new(7);
        let xs: Vec<f64> = (0..draws).map(|_| beta(a, a, &mut rng)).collect();
        let mean = xs.iter().sum::<f64>() / draws as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / draws as f64;
        assert!(
            xs.iter().all(|x| (0.0..=1.0).contains(x)),
            "a draw left [0, 1]"
        );
        (mean, var)
    }

    #[test]
    fn beta_draws_have_the_mean_and_variance_of_beta_a_a() {
        // Beta(a, a): mean 1/2, variance 1 / (4 (2a + 1)). With 20,000 draws the standard
        // errors are at most about 0.003 (mean) and 0.0013 (variance, at a = 0.2), so the
        // bounds are about 3 and 4 of them.
        for a in [0.2, 0.4, 1.0, 2.0] {
            let (mean, var) = moments(a, 20_000);
            let expected_var = 1.0 / (4.0 * (2.0 * a + 1.0));
            assert!((mean - 0.5).abs() < 0.01, "a = {a}: mean {mean}");
            assert!(
                (var - expected_var).abs() < 0.005,
                "a = {a}: variance {var} against {expected_var}"
            );
        }
    }

    #[test]
    fn a_mix_is_the_share_of_each_row_plus_the_rest_of_its_partners() {
        let mixup = Mixup {
            share: 0.75,
            partner: Tensor::from_slice(&[2i64, 0, 1]),
        };
        let x = Tensor::from_slice(&[0f32, 0.0, 4.0, 8.0, 8.0, 16.0]).view([3, 2]);
        let mixed = Vec::<f32>::try_from(mixup.mix(&x).view([-1])).expect("floats");
        // Row 0 = 0.75 * row 0 + 0.25 * row 2; row 1 with row 0; row 2 with row 1.
        assert_eq!(mixed, vec![2.0, 4.0, 3.0, 6.0, 7.0, 14.0]);
        let labels = Tensor::from_slice(&[5i64, 6, 7]);
        let partners = Vec::<i64>::try_from(mixup.partner_labels(&labels)).expect("ints");
        assert_eq!(partners, vec![7, 5, 6]);
    }

    #[test]
    fn a_drawn_pairing_is_a_permutation_of_the_batch() {
        let mut rng = SplitMix64::new(3);
        let mixup = Mixup::draw(0.4, 9, &mut rng);
        let mut partners = Vec::<i64>::try_from(&mixup.partner).expect("ints");
        partners.sort_unstable();
        assert_eq!(partners, (0..9).collect::<Vec<i64>>());
        assert!((0.0..=1.0).contains(&mixup.share));
    }
}

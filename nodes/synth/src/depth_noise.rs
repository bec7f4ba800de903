//! A stereo depth sensor's errors on the generator's exact depth, so RGB-D methods are not
//! scored on perfect depth. Active stereo (RealSense D4xx) measures disparity; its error
//! grows with the square of the distance: sigma_z = z^2 * sigma_d / (f * B) for a
//! disparity error sigma_d (pixels), focal length f (pixels) and baseline B (metres). The
//! block matcher correlates neighbouring errors, and edges and random pixels return nothing.

use serde::{Deserialize, Serialize};

use crate::script::SeededRandom;

/// Stereo depth noise (defaults: a D435 at 848 x 480: f = 430 px, B = 50 mm, Intel's
/// typical 0.08 px subpixel error).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DepthNoise {
    /// Disparity error (pixels, RMS).
    pub subpixel_rms_px: f64,
    pub focal_px: f64,
    pub baseline_m: f64,
    /// Side of the square blocks that share one error component (pixels).
    pub block_px: usize,
    /// Share of the error variance that is shared by a block.
    pub block_share: f64,
    /// Share of pixels that return nothing at random.
    pub dropout: f64,
    /// Pixels next to a depth jump larger than this (metres) return nothing half the time.
    pub edge_jump_m: f64,
}

impl Default for DepthNoise {
    fn default() -> Self {
        Self {
            subpixel_rms_px: 0.08,
            focal_px: 430.0,
            baseline_m: 0.05,
            block_px: 4,
            block_share: 0.6,
            dropout: 0.02,
            edge_jump_m: 0.02,
        }
    }
}

impl DepthNoise {
    /// The depth error's standard deviation at distance `z` (metres).
    pub fn sigma_m(&self, z: f64) -> f64 {
        z * z * self.subpixel_rms_px / (self.focal_px * self.baseline_m).max(1e-9)
    }

    /// `depth_mm` (row-major, `width` wide, 0 = no return) with this sensor's errors;
    /// deterministic in `seed`.
    pub fn apply(&self, depth_mm: &[u16], width: usize, seed: u64) -> Vec<u16> {
        if width == 0 {
            return depth_mm.to_vec();
        }
        let height = depth_mm.len() / width;
        let block = self.block_px.max(1);
        let blocks_wide = width.div_ceil(block);
        let mut rng = SeededRandom::new(seed ^ 0xD3E7_4A11_5E05_0B5E);
        let block_errors: Vec<f64> = (0..blocks_wide * height.div_ceil(block))
            .map(|_| rng.normal())
            .collect();
        let share = self.block_share.clamp(0.0, 1.0);
        let (shared, own) = (share.sqrt(), (1.0 - share).sqrt());
        let at = |row: usize, col: usize| f64::from(depth_mm[row * width + col]) / 1000.0;
        let mut noisy = vec![0u16; depth_mm.len()];
        for row in 0..height {
            for col in 0..width {
                let z = at(row, col);
                let (dropped, edge_draw) = (rng.unit() < self.dropout, rng.unit());
                if z <= 0.0 || dropped {
                    continue;
                }
                let jump = [(0i64, 1i64), (1, 0), (0, -1), (-1, 0)]
                    .iter()
                    .any(|(dr, dc)| {
                        let (r, c) = (row as i64 + dr, col as i64 + dc);
                        r >= 0
                            && c >= 0
                            && (r as usize) < height
                            && (c as usize) < width
                            && (at(r as usize, c as usize) - z).abs() > self.edge_jump_m
                    });
                if jump && edge_draw < 0.5 {
                    continue;
                }
                let error = shared * block_errors[(row / block) * blocks_wide + col / block]
                    + own * rng.normal();
                let value = (z + error * self.sigma_m(z)) * 1000.0;
                noisy[row * width + col] = value.round().clamp(1.0, f64::from(u16::MAX)) as u16;
            }
        }
        noisy
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_grow_with_the_square_of_the_distance_and_keep_the_mean() {
        let noise = DepthNoise {
            dropout: 0.0,
            ..DepthNoise::default()
        };
        // sigma at 1 m: 0.08 / (430 * 0.05) = 3.7 mm; at 0.5 m a quarter of that.
        assert!((noise.sigma_m(1.0) - 0.00372).abs() < 1e-4);
        assert!((noise.sigma_m(0.5) * 4.0 - noise.sigma_m(1.0)).abs() < 1e-12);
        let flat = vec![2000u16; 200 * 200];
        let noisy = noise.apply(&flat, 200, 7);
        let errors: Vec<f64> = noisy.iter().map(|&d| f64::from(d) - 2000.0).collect();
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let rms = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
        let expected_mm = noise.sigma_m(2.0) * 1000.0;
        assert!(mean.abs() < 0.5, "mean error {mean} mm");
        assert!(
            (rms - expected_mm).abs() < 0.15 * expected_mm,
            "rms {rms} vs {expected_mm} mm"
        );
        assert_eq!(
            noise.apply(&flat, 200, 7),
            noisy,
            "deterministic in the seed"
        );
        assert_ne!(noise.apply(&flat, 200, 8), noisy);
    }

    #[test]
    fn no_return_stays_no_return_and_edges_lose_pixels() {
        let noise = DepthNoise {
            dropout: 0.0,
            ..DepthNoise::default()
        };
        // Left half 0.5 m, right half 1 m, one column of no return.
        let width = 64;
        let mut depth: Vec<u16> = (0..width * 64)
            .map(|i| if i % width < 32 { 500 } else { 1000 })
            .collect();
        for row in 0..64 {
            depth[row * width + 5] = 0;
        }
        let noisy = noise.apply(&depth, width, 1);
        assert!((0..64).all(|row| noisy[row * width + 5] == 0));
        let edge_lost = (0..64)
            .filter(|row| noisy[row * width + 31] == 0 || noisy[row * width + 32] == 0)
            .count();
        assert!(edge_lost > 20, "{edge_lost} of 64 edge rows lost a pixel");
        let inside_lost = (0..64).filter(|row| noisy[row * width + 16] == 0).count();
        assert_eq!(inside_lost, 0);
    }
}

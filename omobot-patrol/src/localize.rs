//! Localisation against the map: wheel odometry between scans, corrected by matching each LiDAR
//! scan to the map's obstacle distance field (a likelihood-field score, searched coarse to fine
//! over a small window around the odometry pose), the way AMCL-style localisers score scans.

use omobot_core::LaserScan;
use omobot_drive::Pose2;

use crate::costmap::Costmap;

/// Matcher settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MatcherConfig {
    /// Half-size of the translation window, metres.
    pub window_m: f64,
    /// Half-size of the rotation window, radians.
    pub window_rad: f64,
    /// Standard deviation of the likelihood field, metres.
    pub sigma_m: f64,
    /// Use every n-th beam.
    pub beam_stride: usize,
    /// LiDAR position in the robot frame, metres.
    pub lidar_offset_m: (f64, f64),
    /// Least share of beams that must hit within 3σ for the correction to be trusted.
    pub min_inlier_share: f64,
}

impl Default for MatcherConfig {
    fn default() -> Self {
        Self { window_m: 0.12, window_rad: 0.08, sigma_m: 0.05, beam_stride: 5, lidar_offset_m: (0.108, 0.0), min_inlier_share: 0.5 }
    }
}

/// Scores and corrects poses against a map's distance field.
#[derive(Debug, Clone)]
pub struct ScanMatcher {
    config: MatcherConfig,
}

impl ScanMatcher {
    /// A matcher.
    pub fn new(config: MatcherConfig) -> Self {
        Self { config }
    }

    fn endpoints(&self, scan: &LaserScan) -> Vec<(f64, f64)> {
        scan.ranges_m
            .iter()
            .enumerate()
            .step_by(self.config.beam_stride.max(1))
            .filter(|(_, r)| r.is_finite() && **r >= scan.range_min_m && **r < scan.range_max_m)
            .map(|(k, &r)| {
                let a = scan.angle_min_rad + k as f64 * scan.angle_increment_rad;
                (self.config.lidar_offset_m.0 + r * a.cos(), self.config.lidar_offset_m.1 + r * a.sin())
            })
            .collect()
    }

    fn score(&self, field: &Costmap, pts: &[(f64, f64)], pose: &Pose2) -> (f64, usize) {
        let (s, c) = pose.theta_rad.sin_cos();
        let two_s2 = 2.0 * self.config.sigma_m * self.config.sigma_m;
        let mut sum = 0.0;
        let mut inliers = 0;
        for &(x, y) in pts {
            let (mx, my) = (pose.x_m + c * x - s * y, pose.y_m + s * x + c * y);
            let d = field.distance_at(mx, my);
            if d < 3.0 * self.config.sigma_m {
                inliers += 1;
            }
            sum += (-d * d / two_s2).exp();
        }
        (sum, inliers)
    }

    /// The best pose near `guess` for `scan` (robot frame = LiDAR frame up to the offset), or
    /// `None` when too few beams agree with the map (the guess is kept then).
    pub fn correct(&self, field: &Costmap, scan: &LaserScan, guess: &Pose2) -> Option<Pose2> {
        let pts = self.endpoints(scan);
        if pts.len() < 10 {
            return None;
        }
        let mut best = *guess;
        let mut best_score = self.score(field, &pts, guess);
        let (mut step_m, mut step_rad) = (self.config.window_m / 2.0, self.config.window_rad / 2.0);
        let mut centre = *guess;
        for _ in 0..3 {
            for di in -2i32..=2 {
                for dj in -2i32..=2 {
                    for dk in -2i32..=2 {
                        let p = Pose2::new(
                            centre.x_m + f64::from(di) * step_m,
                            centre.y_m + f64::from(dj) * step_m,
                            centre.theta_rad + f64::from(dk) * step_rad,
                        );
                        let sc = self.score(field, &pts, &p);
                        if sc.0 > best_score.0 {
                            best = p;
                            best_score = sc;
                        }
                    }
                }
            }
            centre = best;
            step_m /= 3.0;
            step_rad /= 3.0;
        }
        (best_score.1 as f64 >= self.config.min_inlier_share * pts.len() as f64).then_some(best)
    }
}

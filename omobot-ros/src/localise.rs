//! A pose estimate from a recording: wheel odometry moves it, each LiDAR scan corrects it
//! against the map's distance field (omobot-patrol's [`ScanMatcher`], as the mission localises).
//! Used by `omobot replay` to stamp a bag's events; the mission node runs none (it publishes the
//! mission's own estimate, its `map` → `odom` transform chained with `Pose2::compose` and `Pose2::between`).

use omobot_core::LaserScan;
use omobot_drive::Pose2;
use omobot_patrol::{Costmap, CostmapConfig, MatcherConfig, OccupancyGrid, ScanMatcher};

/// Odometry plus scan matching against a map.
#[derive(Debug)]
pub struct Localiser {
    matcher: ScanMatcher,
    field: Option<Costmap>,
    pose: Pose2,
    last_odom: Option<Pose2>,
}

impl Localiser {
    /// An estimate starting at `start` (`T_map_base` at the first odometry), without a map yet.
    pub fn new(start: Pose2, matcher: MatcherConfig) -> Self {
        Self { matcher: ScanMatcher::new(matcher), field: None, pose: start, last_odom: None }
    }

    /// Matches scans against `map` from now on (its distance field with `costmap`'s bands).
    pub fn set_map(&mut self, map: &OccupancyGrid, costmap: &CostmapConfig) {
        self.field = Some(Costmap::from_config(map, costmap));
    }

    /// Whether a map is set.
    pub fn has_map(&self) -> bool {
        self.field.is_some()
    }

    /// Moves the estimate by the odometry's motion since the last odometry pose `T_odom_base`.
    pub fn odometry(&mut self, odom: &Pose2) {
        if let Some(prev) = self.last_odom {
            self.pose = self.pose.compose(&prev.between(odom));
        }
        self.last_odom = Some(*odom);
    }

    /// Corrects the estimate with `scan`; `true` when the match moved it.
    pub fn scan(&mut self, scan: &LaserScan) -> bool {
        let Some(field) = &self.field else { return false };
        match self.matcher.correct(field, scan, &self.pose) {
            Some(corrected) => {
                self.pose = corrected;
                true
            }
            None => false,
        }
    }

    /// The estimate `T_map_base`.
    pub fn pose(&self) -> Pose2 {
        self.pose
    }

    /// `T_map_odom` of the estimate and the last odometry pose (the start pose before any).
    pub fn map_to_odom(&self) -> Pose2 {
        match &self.last_odom {
            Some(odom) => self.pose.compose(&odom.inverse()),
            None => self.pose,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compose_and_between_are_inverse() {
        let a = Pose2::new(1.0, -2.0, 2.5);
        let b = Pose2::new(0.3, 0.4, -2.9);
        let ab = a.compose(&b);
        let back = a.between(&ab);
        assert!((back.x_m - b.x_m).abs() < 1e-12 && (back.y_m - b.y_m).abs() < 1e-12);
        assert!((back.theta_rad - b.theta_rad).abs() < 1e-12);
    }

    #[test]
    fn odometry_moves_the_estimate_and_map_to_odom_closes_the_chain() {
        let start = Pose2::new(2.0, 1.0, 0.5);
        let mut l = Localiser::new(start, MatcherConfig::default());
        assert_eq!(l.map_to_odom(), start);
        l.odometry(&Pose2::default());
        l.odometry(&Pose2::new(1.0, 0.0, 0.2));
        let p = l.pose();
        assert!((p.x_m - (2.0 + 0.5f64.cos())).abs() < 1e-12 && (p.theta_rad - 0.7).abs() < 1e-12);
        // map → odom ∘ odom → base is the estimate.
        let chain = l.map_to_odom().compose(&Pose2::new(1.0, 0.0, 0.2));
        assert!((chain.x_m - p.x_m).abs() < 1e-12 && (chain.y_m - p.y_m).abs() < 1e-12);
        let scan = LaserScan { angle_min_rad: 0.0, angle_increment_rad: 0.1, ranges_m: vec![1.0; 8], range_min_m: 0.02, range_max_m: 12.0 };
        assert!(!l.has_map() && !l.scan(&scan));
    }
}

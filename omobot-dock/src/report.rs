//! The figures of a batch of docking trials: per-trial start, outcome, true final error and time;
//! success rate and error percentiles.

use omobot_drive::Pose2;

use crate::controller::{DockFailure, DockOutcome};

/// One simulated approach.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialResult {
    /// The start pose `T_dock_robot`.
    pub start: Pose2,
    /// How the controller ended.
    pub outcome: DockOutcome,
    /// The true final pose `T_dock_robot` (the docked pose is the identity).
    pub end: Pose2,
    /// True final position error, metres.
    pub position_error_m: f64,
    /// True final heading error (absolute), radians.
    pub heading_error_rad: f64,
    /// Simulated time the approach took, seconds.
    pub time_s: f64,
    /// Frames the detector found the dock marker in, of all frames.
    pub frames_seen: usize,
    /// Frames processed.
    pub frames: usize,
    /// The true path, sampled once per camera frame.
    pub path: Vec<Pose2>,
}

/// A batch of trials and the success criterion they are judged by.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialReport {
    /// Every trial, in order.
    pub trials: Vec<TrialResult>,
    /// Success: docked with a true position error at most this, metres …
    pub success_position_m: f64,
    /// … and a true heading error at most this, radians.
    pub success_heading_rad: f64,
}

impl TrialReport {
    /// Whether a trial counts as a success: the controller said docked, and the ground truth agrees
    /// within the criterion.
    pub fn is_success(&self, t: &TrialResult) -> bool {
        matches!(t.outcome, DockOutcome::Docked { .. })
            && t.position_error_m <= self.success_position_m
            && t.heading_error_rad <= self.success_heading_rad
    }

    /// Successes.
    pub fn successes(&self) -> usize {
        self.trials.iter().filter(|t| self.is_success(t)).count()
    }

    /// Successes as a fraction of the trials (0 for none).
    pub fn success_rate(&self) -> f64 {
        if self.trials.is_empty() { 0.0 } else { self.successes() as f64 / self.trials.len() as f64 }
    }

    /// The true final position errors of the trials that ended docked, metres.
    pub fn docked_position_errors_m(&self) -> Vec<f64> {
        self.docked().map(|t| t.position_error_m).collect()
    }

    /// The true final heading errors of the trials that ended docked, radians.
    pub fn docked_heading_errors_rad(&self) -> Vec<f64> {
        self.docked().map(|t| t.heading_error_rad).collect()
    }

    /// Trials that gave up for `failure`.
    pub fn gave_up(&self, failure: DockFailure) -> usize {
        self.trials.iter().filter(|t| t.outcome == DockOutcome::GaveUp(failure)).count()
    }

    /// Back-offs over all docked trials.
    pub fn docked_retries(&self) -> Vec<u32> {
        self.trials
            .iter()
            .filter_map(|t| match t.outcome {
                DockOutcome::Docked { retries, .. } => Some(retries),
                DockOutcome::GaveUp(_) => None,
            })
            .collect()
    }

    fn docked(&self) -> impl Iterator<Item = &TrialResult> {
        self.trials.iter().filter(|t| matches!(t.outcome, DockOutcome::Docked { .. }))
    }
}

/// The `q`-quantile (0..1) of `values` by linear interpolation between order statistics; `None`
/// for no values (NaNs sort last).
///
/// ```
/// assert_eq!(omobot_dock::percentile(&[3.0, 1.0, 2.0], 0.5), Some(2.0));
/// assert_eq!(omobot_dock::percentile(&[0.0, 10.0], 0.95), Some(9.5));
/// ```
pub fn percentile(values: &[f64], q: f64) -> Option<f64> {
    if values.is_empty() {
        return None;
    }
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let pos = q.clamp(0.0, 1.0) * (v.len() - 1) as f64;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (pos - lo as f64) * (v[hi] - v[lo]))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn trial(outcome: DockOutcome, e_m: f64, e_rad: f64) -> TrialResult {
        TrialResult {
            start: Pose2::default(),
            outcome,
            end: Pose2::default(),
            position_error_m: e_m,
            heading_error_rad: e_rad,
            time_s: 1.0,
            frames_seen: 1,
            frames: 1,
            path: vec![],
        }
    }

    #[test]
    fn success_needs_docked_and_the_true_error_within_the_criterion() {
        let docked = DockOutcome::Docked { error_m: 0.0, error_rad: 0.0, retries: 1 };
        let report = TrialReport {
            trials: vec![
                trial(docked, 0.01, 0.01),
                trial(docked, 0.03, 0.01),
                trial(DockOutcome::GaveUp(DockFailure::Timeout), 0.0, 0.0),
                trial(docked, 0.01, 0.1),
            ],
            success_position_m: 0.02,
            success_heading_rad: 3f64.to_radians(),
        };
        assert_eq!(report.successes(), 1);
        assert_eq!(report.success_rate(), 0.25);
        assert_eq!(report.docked_position_errors_m(), [0.01, 0.03, 0.01]);
        assert_eq!(report.gave_up(DockFailure::Timeout), 1);
        assert_eq!(report.docked_retries(), [1, 1, 1]);
        assert_eq!(percentile(&[], 0.5), None);
    }
}

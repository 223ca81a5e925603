//! What a round records while it runs (events, visits, frames, the estimated trajectory, distance
//! and charging time), written into by the navigator and the behaviours and turned into the
//! round's [`RoundReport`] when it ends.

use omobot_drive::Pose2;

use crate::report::{FrameRecord, RoundOutcome, RoundReport, Visit};

/// The record of the round in progress.
#[derive(Debug, Clone)]
pub(crate) struct RoundLog {
    round: usize,
    started_s: f64,
    start_voltage_v: f64,
    trajectory_period_s: f64,
    visits: Vec<Visit>,
    unreachable: Vec<String>,
    frames: Vec<FrameRecord>,
    events: Vec<(f64, String)>,
    trajectory: Vec<(f64, f64, f64)>,
    charged_s: f64,
    distance_m: f64,
}

impl RoundLog {
    /// A log for round `round` starting at `started_s` with the battery at `voltage_v`; the
    /// trajectory is sampled every `trajectory_period_s`.
    pub(crate) fn new(round: usize, started_s: f64, voltage_v: f64, trajectory_period_s: f64) -> Self {
        Self {
            round,
            started_s,
            start_voltage_v: voltage_v,
            trajectory_period_s,
            visits: Vec::new(),
            unreachable: Vec::new(),
            frames: Vec::new(),
            events: Vec::new(),
            trajectory: Vec::new(),
            charged_s: 0.0,
            distance_m: 0.0,
        }
    }

    /// The round number (from 1).
    pub(crate) fn round(&self) -> usize {
        self.round
    }

    /// A notable event at `t_s`.
    pub(crate) fn event(&mut self, t_s: f64, text: String) {
        self.events.push((t_s, text));
    }

    /// A landmark visit (reached or not, and why not).
    pub(crate) fn visit(&mut self, landmark: &str, reached: bool, reason: Option<String>, t_s: f64) {
        self.visits.push(Visit { landmark: landmark.to_string(), reached, reason, t_s });
    }

    /// A landmark that could not be reached (listed once).
    pub(crate) fn unreachable(&mut self, landmark: &str) {
        if !self.unreachable.iter().any(|l| l == landmark) {
            self.unreachable.push(landmark.to_string());
        }
    }

    /// A frame the perception read.
    pub(crate) fn frame(&mut self, record: FrameRecord) {
        self.frames.push(record);
    }

    /// One control period ending at `t_s`: the wheels measured `travelled_m` of motion (the
    /// odometry's path length, what the robot drove), and the estimate is now `after`. The
    /// distance is the sum of the odometry, not of the estimate's jumps: a scan-matching
    /// correction moves the estimate, not the robot.
    pub(crate) fn moved(&mut self, t_s: f64, travelled_m: f64, after: &Pose2) {
        if travelled_m.is_finite() {
            self.distance_m += travelled_m.abs();
        }
        if self.trajectory.last().is_none_or(|l| t_s - l.0 >= self.trajectory_period_s) {
            self.trajectory.push((t_s, after.x_m, after.y_m));
        }
    }

    /// Time spent charging, seconds.
    pub(crate) fn charged(&mut self, seconds: f64) {
        self.charged_s += seconds;
    }

    /// The first landmark that could not be reached.
    pub(crate) fn first_unreachable(&self) -> Option<&String> {
        self.unreachable.first()
    }

    /// The report of the finished round.
    pub(crate) fn finish(self, outcome: RoundOutcome, ended_s: f64, end_voltage_v: f64, decisive_png: Option<Vec<u8>>) -> RoundReport {
        RoundReport {
            round: self.round,
            outcome,
            started_s: self.started_s,
            ended_s,
            visits: self.visits,
            unreachable: self.unreachable,
            frames: self.frames,
            events: self.events,
            trajectory: self.trajectory,
            battery_v: (self.start_voltage_v, end_voltage_v),
            charged_s: self.charged_s,
            distance_m: self.distance_m,
            decisive_png,
            fall_alert: None,
            fall_alert_raised: None,
            stranded: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn records_distance_sampled_trajectory_and_unique_unreachables() {
        let mut log = RoundLog::new(3, 10.0, 12.0, 0.5);
        let (b, c) = (Pose2::new(0.3, 0.4, 0.0), Pose2::new(0.3, 0.4, 1.0));
        log.moved(10.05, 0.5, &b);
        log.moved(10.10, 0.0, &c);
        log.moved(10.60, f64::NAN, &c);
        log.unreachable("kitchen");
        log.unreachable("kitchen");
        log.event(11.0, "x".into());
        let r = log.finish(RoundOutcome::PersonNotFound, 20.0, 11.9, None);
        assert_eq!(r.round, 3);
        assert!((r.distance_m - 0.5).abs() < 1e-12);
        assert_eq!(r.trajectory.len(), 2);
        assert_eq!(r.unreachable, vec!["kitchen".to_string()]);
        assert_eq!((r.started_s, r.ended_s, r.battery_v), (10.0, 20.0, (12.0, 11.9)));
    }
}

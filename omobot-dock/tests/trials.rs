//! The figures through the real detector: 100 seeded approaches from random poses within
//! 1.5 m and ±45° of the dock, each frame rendered through the camera model, detected by OpenCV's
//! ArUco module and posed by `solvePnP`; success (docked within 2 cm and 3° of the true docked
//! pose) in at least 95 % of them, and every success within those bounds by the ground truth.
#![cfg(feature = "opencv")]
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::print_stderr)]

mod common_dock;

use omobot_dock::{DockFailure, DockOutcome, DockSimConfig, percentile, run_trials_with};

#[test]
fn hundred_seeded_approaches_dock_within_2_cm_and_3_degrees() {
    let Some(camera) = common_dock::camera_0() else { return };
    // Both cores: the results do not depend on the number of workers.
    let config = DockSimConfig { workers: 2, ..DockSimConfig::new(camera, common_dock::bus()) };
    let report = run_trials_with(&config, 100, 14, |i, t| {
        eprintln!(
            "trial {i}: start ({:.2}, {:.2}, {:.0}°) → {:?}, {:.1} mm {:.2}° in {:.0} s, seen {}/{}",
            t.start.x_m,
            t.start.y_m,
            t.start.theta_rad.to_degrees(),
            t.outcome,
            t.position_error_m * 1e3,
            t.heading_error_rad.to_degrees(),
            t.time_s,
            t.frames_seen,
            t.frames
        )
    })
    .unwrap();
    let pos = report.docked_position_errors_m();
    let head = report.docked_heading_errors_rad();
    eprintln!(
        "success {:.0} %, position median {:.1} mm p95 {:.1} mm, heading median {:.2}° p95 {:.2}°, not seen {}, retries {}, timeout {}",
        100.0 * report.success_rate(),
        1e3 * percentile(&pos, 0.5).unwrap_or(f64::NAN),
        1e3 * percentile(&pos, 0.95).unwrap_or(f64::NAN),
        percentile(&head, 0.5).unwrap_or(f64::NAN).to_degrees(),
        percentile(&head, 0.95).unwrap_or(f64::NAN).to_degrees(),
        report.gave_up(DockFailure::MarkerNotSeen),
        report.gave_up(DockFailure::TooManyRetries),
        report.gave_up(DockFailure::Timeout),
    );
    assert_eq!(report.trials.len(), 100);
    assert!(report.success_rate() >= 0.95, "success {:.2}", report.success_rate());
    // Stronger than "every success is within the bounds": the controller never says docked
    // when the ground truth is outside them.
    for t in report.trials.iter().filter(|t| matches!(t.outcome, DockOutcome::Docked { .. })) {
        assert!(t.position_error_m <= 0.02 && t.heading_error_rad <= 3f64.to_radians(), "{t:?}");
    }
    // Every start was inside the bounds.
    for t in &report.trials {
        assert!(t.start.x_m.hypot(t.start.y_m) <= 1.5 + 1e-9);
        assert!(t.start.y_m.atan2(-t.start.x_m).abs() <= std::f64::consts::FRAC_PI_4 + 1e-9);
        assert!(t.start.theta_rad.abs() <= std::f64::consts::FRAC_PI_4 + 1e-9);
    }
}

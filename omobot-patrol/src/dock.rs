//! The docking behaviour: drive to the dock (or home) and charge until the voltage is above the
//! resume threshold, or just return there at the end of a round.

use omobot_drive::Pose2;

use crate::backend::RobotBackend;
use crate::config::DockConfig;
use crate::mission::MissionError;
use crate::navigator::{NavOutcome, Navigator};
use crate::robot::Robot;
use crate::round_log::RoundLog;

/// Drives to `dock` and charges (bounded by `max_charge_s`); an unreachable dock is logged and
/// returned (the robot is stranded: a human should know).
pub(crate) fn dock_and_charge<B: RobotBackend>(
    robot: &mut Robot<B>,
    navigator: &mut Navigator,
    log: &mut RoundLog,
    dock: Option<Pose2>,
    config: &DockConfig,
) -> Result<Option<String>, MissionError> {
    let Some(dock) = dock else { return Err(MissionError::NoDock) };
    match navigator.go_to(robot, log, dock, true, None)? {
        NavOutcome::Arrived | NavOutcome::BatteryLow => {}
        NavOutcome::Unreachable(why) => {
            let why = format!("could not reach the dock to charge: {why}");
            log.event(robot.time_s(), why.clone());
            return Ok(Some(why));
        }
    }
    let start = robot.time_s();
    log.event(start, format!("docked at {:.2} V; charging", robot.voltage_v()));
    while robot.time_s() - start < config.max_charge_s {
        robot.settle(config.charge_check_s, log)?;
        if robot.voltage_v() > config.battery.resume_above {
            break;
        }
    }
    let charged = robot.time_s() - start;
    log.event(robot.time_s(), format!("charged for {charged:.0} s to {:.2} V", robot.voltage_v()));
    log.charged(charged);
    Ok(None)
}

/// Drives back to the dock (or home) at the end of a round; failing to is logged and returned, not
/// an error.
pub(crate) fn return_to_dock<B: RobotBackend>(
    robot: &mut Robot<B>,
    navigator: &mut Navigator,
    log: &mut RoundLog,
    dock: Pose2,
) -> Result<Option<String>, MissionError> {
    if let NavOutcome::Unreachable(why) = navigator.go_to(robot, log, dock, true, None)? {
        let why = format!("could not return to the dock: {why}");
        log.event(robot.time_s(), why.clone());
        return Ok(Some(why));
    }
    Ok(None)
}

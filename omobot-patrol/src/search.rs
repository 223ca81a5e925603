//! The search behaviour: at a landmark, turn a full circle in steps and read one frame per
//! heading until a frame judges a person.

use crate::backend::RobotBackend;
use crate::config::SearchConfig;
use crate::mission::MissionError;
use crate::observe::{Observation, Observer};
use crate::robot::Robot;
use crate::round_log::RoundLog;

/// Looks for the person at `landmark`; the first frame that judged someone, if any.
pub(crate) fn search<B: RobotBackend>(
    robot: &mut Robot<B>,
    observer: &mut Observer,
    log: &mut RoundLog,
    landmark: &str,
    config: &SearchConfig,
) -> Result<Option<(bool, Observation)>, MissionError> {
    let steps = (std::f64::consts::TAU / config.step_rad).ceil() as usize;
    let start_heading = robot.pose().theta_rad;
    for k in 0..steps {
        if k > 0 {
            robot.turn_to(start_heading + k as f64 * config.step_rad, log)?;
        }
        let Some(frame) = robot.capture()? else { continue };
        let Some(seen) = observer.read(robot, &frame, landmark, log)? else { continue };
        if let Some(fallen) = seen.record.fallen {
            log.event(
                robot.time_s(),
                format!("person seen at {landmark}, first view says {}", if fallen { "fallen" } else { "not fallen" }),
            );
            return Ok(Some((fallen, seen)));
        }
    }
    Ok(None)
}

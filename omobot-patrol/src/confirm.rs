//! The confirmation behaviour: after a first judged view, views from ±`second_view_offset_m`
//! sideways, then repeated frames, until `votes_needed` views agree (a fall is raised only when
//! that many views say so).

use crate::backend::RobotBackend;
use crate::config::ConfirmConfig;
use crate::mission::MissionError;
use crate::observe::{Observation, Observer};
use crate::robot::Robot;
use crate::round_log::RoundLog;

/// What the views decided.
pub(crate) struct Confirmation {
    /// Whether enough views said fallen.
    pub(crate) fallen: bool,
    /// The last frame judged fallen (the decisive one when the views said fallen).
    pub(crate) decisive: Option<Observation>,
}

#[derive(Default)]
struct Votes {
    fallen: usize,
    upright: usize,
    last_fallen: Option<Observation>,
}

impl Votes {
    fn add(&mut self, fallen: bool, seen: Observation) {
        if fallen {
            self.fallen += 1;
            self.last_fallen = Some(seen);
        } else {
            self.upright += 1;
        }
    }
}

/// Confirms the sighting at `landmark` whose first view said `first_fallen`.
pub(crate) fn confirm<B: RobotBackend>(
    robot: &mut Robot<B>,
    observer: &mut Observer,
    log: &mut RoundLog,
    landmark: &str,
    (first_fallen, first): (bool, Observation),
    config: &ConfirmConfig,
) -> Result<Confirmation, MissionError> {
    let mut votes = Votes::default();
    votes.add(first_fallen, first);
    let off = config.second_view_offset_m;
    let moves = [(0.0, -off), (0.0, 2.0 * off), (0.0, -off), (0.0, 0.0), (0.0, 0.0)];
    for (dx, dy) in moves {
        if votes.fallen >= config.votes_needed || votes.upright >= config.votes_needed {
            break;
        }
        robot.nudge(dx, dy, log)?;
        if let Some(frame) = robot.capture()?
            && let Some(seen) = observer.read(robot, &frame, landmark, log)?
            && let Some(f) = seen.record.fallen
        {
            votes.add(f, seen);
        }
    }
    let fallen = votes.fallen >= config.votes_needed;
    log.event(
        robot.time_s(),
        format!("{landmark}: {} fallen / {} upright views → {}", votes.fallen, votes.upright, if fallen { "FALL" } else { "ok" }),
    );
    Ok(Confirmation { fallen, decisive: if fallen { votes.last_fallen } else { None } })
}

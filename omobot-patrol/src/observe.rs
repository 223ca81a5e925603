//! Reading a camera frame during a round: the perception's detection becomes a [`FrameRecord`]
//! in the round log, each person's verdict and the map position of the one that matters (the
//! fallen one, else the best) are kept for an alert, and a frame with persons is annotated (kept
//! in memory, and written as PNG when a frames folder is set).

use std::path::PathBuf;

use image::RgbImage;
use omobot_alert::{PersonPosition, PersonVerdict};
use omobot_core::PinholeCamera;
use omobot_vision::Verdict;

use crate::backend::{Frame, RobotBackend};
use crate::mission::MissionError;
use crate::perception::Perception;
use crate::report::FrameRecord;
use crate::robot::Robot;
use crate::round_log::RoundLog;
use crate::sighting::person_position;

/// One frame read.
pub(crate) struct Observation {
    /// What was logged.
    pub(crate) record: FrameRecord,
    /// The annotated frame, when it showed persons.
    pub(crate) annotated: Option<RgbImage>,
    /// Each person's score and verdict.
    pub(crate) persons: Vec<PersonVerdict>,
    /// Where the fallen person (else the best-scoring one) is on the map, if the LiDAR saw them.
    pub(crate) person_position: Option<PersonPosition>,
}

/// Where the camera is: its calibration (`None`: the Omobot camera's field of view) and the
/// LiDAR's offset in the robot frame, for placing persons on the map.
#[derive(Debug, Clone, Default)]
pub(crate) struct CameraRig {
    pub(crate) calibration: Option<PinholeCamera>,
    pub(crate) lidar_offset_m: (f64, f64),
}

/// The perception and where its frames go.
pub(crate) struct Observer {
    perception: Option<Box<dyn Perception + Send>>,
    frames_dir: Option<PathBuf>,
    rig: CameraRig,
}

impl Observer {
    pub(crate) fn new(perception: Option<Box<dyn Perception + Send>>, frames_dir: Option<PathBuf>, rig: CameraRig) -> Self {
        Self { perception, frames_dir, rig }
    }

    pub(crate) fn set_perception(&mut self, perception: Box<dyn Perception + Send>) {
        self.perception = Some(perception);
    }

    /// Reads a frame taken at `landmark` (`None` without a perception).
    pub(crate) fn read<B: RobotBackend>(
        &mut self,
        robot: &Robot<B>,
        frame: &Frame,
        landmark: &str,
        log: &mut RoundLog,
    ) -> Result<Option<Observation>, MissionError> {
        let Some(perception) = self.perception.as_mut() else { return Ok(None) };
        let detection = perception.perceive(&frame.image, robot.last_scan())?;
        let t = robot.time_s();
        let annotated =
            (!detection.persons.is_empty()).then(|| omobot_vision::annotate(&frame.image, &detection.persons, &detection.verdicts));
        let annotated_path = match (&self.frames_dir, &annotated) {
            (Some(dir), Some(image)) => {
                let path = dir.join(format!("r{}-{landmark}-{:07.1}s.png", log.round(), t));
                omobot_vision::save_png(image, &path).map_err(|source| MissionError::Frame { path: path.clone(), source })?;
                Some(path)
            }
            _ => None,
        };
        let pose = robot.pose();
        let persons: Vec<PersonVerdict> = detection
            .persons
            .iter()
            .zip(&detection.verdicts)
            .map(|(p, v)| PersonVerdict {
                score: p.score,
                fallen: match v {
                    Verdict::Fallen => Some(true),
                    Verdict::NotFallen => Some(false),
                    Verdict::NotJudged => None,
                },
            })
            .collect();
        let key = |i: &usize| (persons[*i].fallen == Some(true), persons[*i].score);
        let chosen = (0..persons.len()).max_by(|a, b| key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal));
        let person_position = chosen.zip(robot.last_scan()).and_then(|(i, scan)| {
            let size = (frame.image.width(), frame.image.height());
            person_position(&pose, &detection.persons[i].bbox, size, self.rig.calibration.as_ref(), scan, self.rig.lidar_offset_m)
        });
        let record = FrameRecord {
            t_s: t,
            landmark: landmark.to_string(),
            pose: (pose.x_m, pose.y_m, pose.theta_rad),
            source: frame.source.clone(),
            persons: detection.persons.len(),
            fallen: detection.verdict(),
            best_score: detection.best_score(),
            annotated: annotated_path,
        };
        log.frame(record.clone());
        Ok(Some(Observation { record, annotated, persons, person_position }))
    }
}

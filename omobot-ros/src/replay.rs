//! Replays a ROS 1 bag through omobot: the fall detector on its camera frames
//! (`sensor_msgs/Image` or `CompressedImage`, with the latest `sensor_msgs/LaserScan`) and the
//! scan-matching localisation on its scans, odometry and map (`nav_msgs/OccupancyGrid`).
//! Topics are recognised by their message type, whatever their names.

use std::path::Path;

use omobot_core::LaserScan;
use omobot_drive::Pose2;
use omobot_patrol::{CostmapConfig, MatcherConfig};
use omobot_vision::FallDetector;
use roslibrust::RosMessageType;

use crate::bag::BagReader;
use crate::convert;
use crate::error::RosError;
use crate::localise::Localiser;
use crate::msgs::{nav_msgs, sensor_msgs};
use crate::node::FallEvent;

/// What a replay saw and did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ReplaySummary {
    /// Messages read.
    pub messages: u64,
    /// LaserScans read.
    pub scans: u64,
    /// Odometry messages read.
    pub odometry: u64,
    /// Camera frames judged (or read, without a detector).
    pub frames: u64,
    /// Frames judged fallen.
    pub falls: u64,
    /// Scans that corrected the pose against the map.
    pub localised: u64,
    /// Whether the bag carried a map.
    pub had_map: bool,
    /// The final pose estimate `T_map_base`.
    pub pose: Pose2,
}

/// Replays `bag` from the start pose `start` (`T_map_base` at the first odometry message):
/// odometry moves the estimate, each scan corrects it against the bag's map (when it has one),
/// and with a detector every camera frame is judged with the latest scan, `on_event` receiving
/// its event (pose = the estimate); without one the frames are counted, not decoded. Messages of
/// other types are counted and skipped.
pub fn replay_bag(
    bag: &Path,
    start: Pose2,
    mut detector: Option<&mut FallDetector>,
    mut on_event: impl FnMut(&FallEvent),
) -> Result<ReplaySummary, RosError> {
    let mut reader = BagReader::open(bag)?;
    let mut localiser = Localiser::new(start, MatcherConfig::default());
    let mut scan: Option<LaserScan> = None;
    let mut summary = ReplaySummary { pose: start, ..ReplaySummary::default() };
    while let Some(message) = reader.next_message()? {
        summary.messages += 1;
        let type_name = message.connection.type_name.as_str();
        if type_name == nav_msgs::OccupancyGrid::DESCRIPTION.ros_type_name {
            let grid = convert::grid_from_ros(&message.decode::<nav_msgs::OccupancyGrid>()?)?;
            localiser.set_map(&grid, &CostmapConfig::default());
            summary.had_map = true;
        } else if type_name == nav_msgs::Odometry::DESCRIPTION.ros_type_name {
            let msg = message.decode::<nav_msgs::Odometry>()?;
            let p = &msg.pose.pose;
            localiser.odometry(&Pose2::new(p.position.x, p.position.y, convert::quaternion_yaw(&p.orientation)));
            summary.pose = localiser.pose();
            summary.odometry += 1;
        } else if type_name == sensor_msgs::LaserScan::DESCRIPTION.ros_type_name {
            let s = convert::scan_from_ros(&message.decode::<sensor_msgs::LaserScan>()?)?;
            if localiser.scan(&s) {
                summary.localised += 1;
            }
            summary.pose = localiser.pose();
            scan = Some(s);
            summary.scans += 1;
        } else if type_name == sensor_msgs::Image::DESCRIPTION.ros_type_name
            || type_name == sensor_msgs::CompressedImage::DESCRIPTION.ros_type_name
        {
            summary.frames += 1;
            // Without a detector the frames are only counted: nothing else needs their pixels.
            if let Some(detector) = detector.as_deref_mut() {
                let (image, frame_id) = if type_name == sensor_msgs::Image::DESCRIPTION.ros_type_name {
                    let mut msg = message.decode::<sensor_msgs::Image>()?;
                    let frame_id = std::mem::take(&mut msg.header.frame_id);
                    (convert::image_into_rgb(msg)?, frame_id)
                } else {
                    let msg = message.decode::<sensor_msgs::CompressedImage>()?;
                    (convert::compressed_to_rgb(&msg)?, msg.header.frame_id)
                };
                let detection = detector.detect(&image, scan.as_ref()).map_err(RosError::Vision)?;
                let mut event = FallEvent::of_detection(&detection, &frame_id, message.t_s);
                event.pose = Some([summary.pose.x_m, summary.pose.y_m, summary.pose.theta_rad]);
                if detection.verdict() == Some(true) {
                    summary.falls += 1;
                }
                on_event(&event);
            }
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use image::RgbImage;

    use super::*;
    use crate::bag::BagWriter;
    use crate::node::{frames, topics};

    #[test]
    fn without_a_detector_the_frames_are_counted_not_decoded() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("frames.bag");
        // A frame in an encoding omobot does not read: decoding it fails.
        let mut frame = convert::rgb_into_image(RgbImage::new(4, 2), frames::CAMERA, 1.0);
        frame.encoding = "yuv422".into();
        assert!(matches!(convert::image_into_rgb(frame.clone()), Err(RosError::Encoding(_))));
        let mut bag = BagWriter::create(&path).unwrap();
        bag.write(topics::CAMERA, 1.0, &frame).unwrap();
        bag.write(topics::CAMERA, 1.1, &frame).unwrap();
        bag.finish().unwrap();
        let mut events = 0;
        let summary = replay_bag(&path, Pose2::default(), None, |_| events += 1).unwrap();
        assert_eq!((summary.messages, summary.frames, summary.falls, events), (2, 2, 0, 0));
    }
}

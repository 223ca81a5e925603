//! Pure geometry and shared types for omobot: pinhole cameras, the plane-induced homography of the
//! Omobot paper, the robot→human viewpoint sampler, LiDAR range bounds and the person/keypoint types
//! that the vision, mission and alert crates exchange. Parsers take text; the one I/O function
//! is [`read_bounded`] (with [`read_bounded_text`]), the bounded whole-file reader every library
//! reads its input files through.
//!
//! # Frames and conventions
//! - Camera (optical) frame: x right, y down, z forward, metres. Pixel coordinates have their origin
//!   at the centre of the top-left pixel (OpenCV/ROS convention), u right, v down.
//! - Robot frame (`base_link`): x forward, y left, z up; yaw is counter-clockwise about z.
//! - Angles are radians, distances metres, unless a name says otherwise.

mod angle;
mod backoff;
mod camera;
mod file;
mod homography;
mod matching;
mod person;
mod scan;
mod stable_hash;
mod viewpoint;

pub use angle::wrap_to_pi;
pub use backoff::doubling_delay_s;
pub use camera::{CameraError, Distortion, OMOBOT_CAMERA_HFOV_RAD, PinholeCamera};
pub use file::{FileError, MAX_CONFIG_FILE_BYTES, read_bounded, read_bounded_text, regular_file_size, write_whole};
pub use homography::{Homography, plane_induced_homography};
pub use matching::greedy_matches;
pub use person::{BoxXyxy, COCO_KEYPOINT_NAMES, COCO_SIGMAS, Keypoint, KeypointIndex, NUM_KEYPOINTS, Person, SKELETON, oks_term};
pub use scan::{LaserScan, RangeBounds, range_along, range_bounds_in_fov, scan_is_plausible};
pub use stable_hash::{Fnv1a, fnv1a_64};
pub use viewpoint::{
    MAX_VIEWS, ViewSample, ViewpointConfig, ViewpointError, VirtualPitch, camera_for_image, orbit_pitch_homography, sample_views,
    sample_views_for_image, viewpoint_homography,
};

//! Where the dock's marker is and which marker it is, and where the camera sits on the robot.
//!
//! The Omobot paper's data does not say which ArUco dictionary, id or marker size its dock used,
//! nor where the marker hangs: every value here is **our choice**, kept as configuration
//! ([`DockMarker::default`]: `DICT_4X4_50` id 0, a 0.10 m black square with a 0.02 m white quiet
//! zone, centred 0.15 m above the floor on the dock's wall, 0.25 m in front of the docked camera).
//!
//! # Frames
//! - Dock frame `dock`: on the floor at the docked robot's `base_link`, x towards the wall (the
//!   docked heading), y left, z up. The docked pose is the identity in it.
//! - Marker frame `marker` (OpenCV's ArUco convention): origin at the square's centre, x to the
//!   right and y up as seen from in front, z out of the wall towards the robot.
//! - Camera frame: OpenCV optical (x right, y down, z forward); robot frame x forward, y left, z up.

use nalgebra::{Isometry3, Matrix3, Rotation3, Translation3, UnitQuaternion, Vector3};
use omobot_drive::Pose2;

/// The predefined ArUco dictionaries the detector can be configured with (a subset of OpenCV's).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ArucoDictionary {
    /// 4×4 bits, 50 codes (OpenCV `DICT_4X4_50`); the default.
    #[default]
    Dict4x4_50,
    /// 4×4 bits, 100 codes.
    Dict4x4_100,
    /// 5×5 bits, 50 codes.
    Dict5x5_50,
    /// 6×6 bits, 50 codes.
    Dict6x6_50,
    /// 6×6 bits, 250 codes.
    Dict6x6_250,
    /// 7×7 bits, 50 codes.
    Dict7x7_50,
    /// The original ArUco dictionary (5×5 bits, 1024 codes).
    ArucoOriginal,
}

impl ArucoDictionary {
    /// Number of codes in the dictionary (valid ids are `0..codes()`).
    pub fn codes(self) -> i32 {
        match self {
            Self::Dict4x4_50 | Self::Dict5x5_50 | Self::Dict6x6_50 | Self::Dict7x7_50 => 50,
            Self::Dict4x4_100 => 100,
            Self::Dict6x6_250 => 250,
            Self::ArucoOriginal => 1024,
        }
    }
}

/// Errors of a dock configuration.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DockConfigError {
    /// The marker id is not in the dictionary.
    #[error("marker id {id} is not in the dictionary ({codes} codes)")]
    IdOutOfRange {
        /// The id asked for.
        id: i32,
        /// Codes in the dictionary.
        codes: i32,
    },
    /// A length is not finite and positive (or, for the quiet zone, not finite and ≥ 0).
    #[error("dock marker: `{field}` = {value} m must be finite and positive")]
    BadLength {
        /// The field.
        field: &'static str,
        /// Its value, metres.
        value: f64,
    },
}

/// The dock's ArUco marker: which one, how large, and where it hangs (`T_dock_marker`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DockMarker {
    /// The dictionary it is printed from.
    pub dictionary: ArucoDictionary,
    /// Its id in the dictionary.
    pub id: i32,
    /// Side of the black square (the outer edge the detector measures), metres.
    pub side_m: f64,
    /// White quiet zone printed around the black square, metres.
    pub quiet_zone_m: f64,
    /// The marker's pose in the dock frame.
    pub t_dock_marker: Isometry3<f64>,
}

impl Default for DockMarker {
    /// `DICT_4X4_50` id 0, 0.10 m side, 0.02 m quiet zone, on the wall 0.358 m ahead of the docked
    /// `base_link` (0.25 m ahead of the camera of [`CameraMount::default`]), centred 0.15 m above
    /// the floor. Our choice: the paper does not say.
    fn default() -> Self {
        Self {
            dictionary: ArucoDictionary::Dict4x4_50,
            id: 0,
            side_m: 0.10,
            quiet_zone_m: 0.02,
            t_dock_marker: Self::on_wall(0.358, 0.0, 0.15),
        }
    }
}

impl DockMarker {
    /// The pose of a marker on a wall facing the docked robot (its z axis pointing back along the
    /// dock's −x): `ahead_m` in front of the docked `base_link`, `left_m` to its left, centred
    /// `height_m` above the floor.
    pub fn on_wall(ahead_m: f64, left_m: f64, height_m: f64) -> Isometry3<f64> {
        // Columns: marker x (right as seen from the robot) = dock −y, marker y (up) = dock z,
        // marker z (towards the robot) = dock −x.
        let r = Matrix3::new(0.0, 0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Isometry3::from_parts(Translation3::new(ahead_m, left_m, height_m), rotation)
    }

    /// Checks the id against the dictionary and the lengths.
    pub fn validate(&self) -> Result<(), DockConfigError> {
        let codes = self.dictionary.codes();
        if !(0..codes).contains(&self.id) {
            return Err(DockConfigError::IdOutOfRange { id: self.id, codes });
        }
        if !(self.side_m.is_finite() && self.side_m > 0.0) {
            return Err(DockConfigError::BadLength { field: "side_m", value: self.side_m });
        }
        if !(self.quiet_zone_m.is_finite() && self.quiet_zone_m >= 0.0) {
            return Err(DockConfigError::BadLength { field: "quiet_zone_m", value: self.quiet_zone_m });
        }
        Ok(())
    }

    /// The docked pose seen from the marker, `T_marker_dock`.
    pub fn t_marker_dock(&self) -> Isometry3<f64> {
        self.t_dock_marker.inverse()
    }

    /// The black square's corners in the marker frame, in ArUco order (top-left, top-right,
    /// bottom-right, bottom-left as seen from in front), metres.
    pub fn corners_marker(&self) -> [Vector3<f64>; 4] {
        square_corners(self.side_m / 2.0)
    }

    /// The printed sheet's corners (square plus quiet zone), same order, metres.
    pub fn sheet_corners_marker(&self) -> [Vector3<f64>; 4] {
        square_corners(self.side_m / 2.0 + self.quiet_zone_m)
    }
}

fn square_corners(h: f64) -> [Vector3<f64>; 4] {
    [Vector3::new(-h, h, 0.0), Vector3::new(h, h, 0.0), Vector3::new(h, -h, 0.0), Vector3::new(-h, -h, 0.0)]
}

/// Where the camera sits on the robot: level, looking forward.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraMount {
    /// Ahead of `base_link`, metres (`omobot.yaml`'s `camera_cordinates`: 0.108).
    pub forward_m: f64,
    /// Left of `base_link`, metres.
    pub left_m: f64,
    /// Above the floor, metres (the paper: 0.15).
    pub height_m: f64,
}

impl Default for CameraMount {
    fn default() -> Self {
        Self { forward_m: 0.108, left_m: 0.0, height_m: 0.15 }
    }
}

impl CameraMount {
    /// The camera's optical frame in the robot frame, `T_robot_camera`.
    pub fn t_robot_camera(&self) -> Isometry3<f64> {
        // Columns: camera x (right) = robot −y, camera y (down) = robot −z, camera z = robot x.
        let r = Matrix3::new(0.0, 0.0, 1.0, -1.0, 0.0, 0.0, 0.0, -1.0, 0.0);
        let rotation = UnitQuaternion::from_rotation_matrix(&Rotation3::from_matrix_unchecked(r));
        Isometry3::from_parts(Translation3::new(self.forward_m, self.left_m, self.height_m), rotation)
    }

    /// The marker as this camera sees it, `T_camera_marker`, with the robot at `t_world_robot`
    /// (planar) and the marker at `t_world_marker`, both in one frame `world` (the dock's, the
    /// map's).
    pub fn t_camera_marker(&self, t_world_robot: &Pose2, t_world_marker: &Isometry3<f64>) -> Isometry3<f64> {
        (planar_isometry(t_world_robot) * self.t_robot_camera()).inverse() * t_world_marker
    }
}

/// A planar pose as the 3-D transform it stands for: on the floor (z = 0), turned about z by its
/// heading; e.g. `T_dock_robot` from the robot's [`Pose2`] in the dock frame.
pub fn planar_isometry(pose: &Pose2) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(pose.x_m, pose.y_m, 0.0), UnitQuaternion::from_euler_angles(0.0, 0.0, pose.theta_rad))
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn docked_camera_sees_the_marker_straight_ahead() {
        let marker = DockMarker::default();
        let t_camera_marker = CameraMount::default().t_camera_marker(&Pose2::default(), &marker.t_dock_marker);
        let p = t_camera_marker.translation.vector;
        assert_relative_eq!(p, Vector3::new(0.0, 0.0, 0.25), epsilon = 1e-12);
        // The marker's z points back at the camera, its y up (camera −y), its x right (camera x).
        let r = t_camera_marker.rotation.to_rotation_matrix();
        assert_relative_eq!(r * Vector3::z(), -Vector3::z(), epsilon = 1e-12);
        assert_relative_eq!(r * Vector3::y(), -Vector3::y(), epsilon = 1e-12);
        assert_relative_eq!(r * Vector3::x(), Vector3::x(), epsilon = 1e-12);
    }

    #[test]
    fn planar_poses_turn_about_z_on_the_floor() {
        let t = planar_isometry(&Pose2::new(1.0, -2.0, std::f64::consts::FRAC_PI_2));
        assert_relative_eq!(t.translation.vector, Vector3::new(1.0, -2.0, 0.0), epsilon = 1e-12);
        assert_relative_eq!(t.rotation * Vector3::x(), Vector3::y(), epsilon = 1e-12);
        assert_relative_eq!(t.rotation * Vector3::z(), Vector3::z(), epsilon = 1e-12);
        // Seen from 0.25 m further back and 0.1 m to the left, the docked view's marker is
        // 0.25 m deeper and 0.1 m to the camera's right (its +x).
        let marker = DockMarker::default();
        let t = CameraMount::default().t_camera_marker(&Pose2::new(-0.25, 0.1, 0.0), &marker.t_dock_marker);
        assert_relative_eq!(t.translation.vector, Vector3::new(0.1, 0.0, 0.5), epsilon = 1e-12);
    }

    #[test]
    fn validation_names_the_bad_value() {
        assert_eq!(DockMarker::default().validate(), Ok(()));
        let bad_id = DockMarker { id: 50, ..DockMarker::default() };
        assert_eq!(bad_id.validate(), Err(DockConfigError::IdOutOfRange { id: 50, codes: 50 }));
        let bad_side = DockMarker { side_m: 0.0, ..DockMarker::default() };
        assert!(matches!(bad_side.validate(), Err(DockConfigError::BadLength { field: "side_m", .. })));
        let bad_quiet = DockMarker { quiet_zone_m: f64::NAN, ..DockMarker::default() };
        assert!(matches!(bad_quiet.validate(), Err(DockConfigError::BadLength { field: "quiet_zone_m", .. })));
    }
}

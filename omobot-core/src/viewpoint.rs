//! The robot→human viewpoint change of the Omobot paper and its sampler over plane distances.
//!
//! The robot's camera is `robot_camera_height_m` (0.15 m) above the floor and looks horizontally.
//! A virtual camera with the same (or other) intrinsics is placed `virtual_camera_height_m` (1.5 m)
//! above the floor, directly above the robot's camera. The person is modelled as the vertical plane
//! facing the robot at distance `d` (camera-1 coordinates: n̂ = (0, 0, 1), h = d). The paper's
//! homography H(n̂, d) then maps robot-camera pixels to virtual-camera pixels for points on that plane.
//!
//! Frames, in the robot camera's optical frame (x right, y down, z forward): the virtual camera's
//! centre is C₂ = (0, −Δ, 0) with Δ = virtual − robot height, its axes are the robot camera's axes
//! pitched down by θ about x, so x₂ = R·x₁ + t with
//! R = [[1, 0, 0], [0, cos θ, −sin θ], [0, sin θ, cos θ]] and t = −R·C₂. A positive pitch looks down.
//!
//! A pure upward translation only shifts a fronto-parallel plane in the image (the person would
//! leave the frame, and nothing about the perspective would change), so by default the virtual
//! camera is aimed at the plane point on the robot camera's optical axis,
//! θ(d) = atan2(Δ, d) ([`VirtualPitch::LookAtPlaneCentre`]): the person stays centred and is seen
//! from above, as by a standing adult.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::camera::PinholeCamera;
use crate::homography::{Homography, plane_induced_homography};

/// The most views one frame may be warped to ([`sample_views`] refuses more): each view costs a
/// pose-model run, so this bounds the work and memory of one frame (`--samples 10000` once asked
/// for 49 GB).
pub const MAX_VIEWS: usize = 64;

/// Errors from building viewpoint homographies.
#[derive(Debug, thiserror::Error)]
pub enum ViewpointError {
    /// The distance interval is empty, non-positive or not finite.
    #[error("plane distance range [{min_m}, {max_m}] m must be finite with 0 < min ≤ max")]
    BadRange {
        /// Lower bound, metres.
        min_m: f64,
        /// Upper bound, metres.
        max_m: f64,
    },
    /// Zero samples were requested.
    #[error("at least one view must be sampled")]
    NoSamples,
    /// More views than [`MAX_VIEWS`] were requested.
    #[error("{count} views per frame requested; the bound is {max} views")]
    TooManyViews {
        /// Views requested.
        count: usize,
        /// The bound ([`MAX_VIEWS`]).
        max: usize,
    },
    /// A camera height of the configuration is not finite.
    #[error("viewpoint configuration: camera heights must be finite (robot {robot_m} m, virtual {virtual_m} m)")]
    NonFiniteHeights {
        /// Robot camera height, metres.
        robot_m: f64,
        /// Virtual camera height, metres.
        virtual_m: f64,
    },
    /// A fixed virtual pitch is not finite.
    #[error("viewpoint configuration: pitch {pitch_rad} is not finite")]
    NonFinitePitch {
        /// The pitch, radians.
        pitch_rad: f64,
    },
    /// An orbit pitch is not finite or not within ±π/2.
    #[error("pitch {pitch_rad} rad must be finite and within ±π/2")]
    PitchOutOfRange {
        /// The pitch, radians.
        pitch_rad: f64,
    },
    /// The robot camera for an image could not be built.
    #[error("viewpoint camera")]
    Camera(#[from] crate::CameraError),
    /// The resulting homography is singular (degenerate geometry).
    #[error("degenerate viewpoint geometry at d = {distance_m} m")]
    Degenerate {
        /// Plane distance, metres.
        distance_m: f64,
    },
}

/// How the virtual camera is pitched.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "mode")]
pub enum VirtualPitch {
    /// Aim at the point of the person plane on the robot camera's optical axis: θ = atan2(Δ, d).
    LookAtPlaneCentre,
    /// A fixed downward pitch, radians (0 = horizontal, like the robot's camera).
    Fixed {
        /// Downward pitch, radians.
        pitch_rad: f64,
    },
    /// Aim at the point of the person plane `aim_height_m` above the floor, on the robot's axis:
    /// θ = atan2(h_virtual − aim, d) — how a person photographing someone at a distance aims (at
    /// the body, not at the floor). An aim at the robot camera's height is [`VirtualPitch::LookAtPlaneCentre`].
    LookAtHeight {
        /// Height of the aimed-at point above the floor, metres.
        aim_height_m: f64,
    },
}

/// Geometry of the robot→human viewpoint change.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewpointConfig {
    /// Height of the robot's camera above the floor, metres (the paper: 0.15 m).
    pub robot_camera_height_m: f64,
    /// Height of the virtual, human-eye camera, metres (the paper: 1.5 m).
    pub virtual_camera_height_m: f64,
    /// Pitch of the virtual camera.
    pub virtual_pitch: VirtualPitch,
}

impl Default for ViewpointConfig {
    fn default() -> Self {
        Self { robot_camera_height_m: 0.15, virtual_camera_height_m: 1.5, virtual_pitch: VirtualPitch::LookAtPlaneCentre }
    }
}

/// One sampled view: the plane distance, the virtual camera's pitch and the homography
/// robot pixels → virtual pixels.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ViewSample {
    /// Distance of the person plane from the robot camera, metres.
    pub distance_m: f64,
    /// Downward pitch of the virtual camera, radians.
    pub pitch_rad: f64,
    /// Robot-camera pixels → virtual-camera pixels.
    pub homography: Homography,
}

impl ViewpointConfig {
    fn height_offset_m(&self) -> Result<f64, ViewpointError> {
        let d = self.virtual_camera_height_m - self.robot_camera_height_m;
        if !d.is_finite() {
            return Err(ViewpointError::NonFiniteHeights { robot_m: self.robot_camera_height_m, virtual_m: self.virtual_camera_height_m });
        }
        Ok(d)
    }

    /// The virtual camera's downward pitch for a plane at `distance_m`, radians.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_core::ViewpointConfig;
    /// use omobot_core::VirtualPitch;
    /// // Δ = 1.35 m, d = 1.35 m → 45°.
    /// let pitch = ViewpointConfig::default().pitch_rad(1.35).unwrap();
    /// assert_relative_eq!(pitch, std::f64::consts::FRAC_PI_4, epsilon = 1e-12);
    /// // Aiming 0.5 m above the floor from 1.5 m at a plane 1 m away: 45° as well.
    /// let aimed = ViewpointConfig { virtual_pitch: VirtualPitch::LookAtHeight { aim_height_m: 0.5 }, ..Default::default() };
    /// assert_relative_eq!(aimed.pitch_rad(1.0).unwrap(), std::f64::consts::FRAC_PI_4, epsilon = 1e-12);
    /// ```
    pub fn pitch_rad(&self, distance_m: f64) -> Result<f64, ViewpointError> {
        match self.virtual_pitch {
            VirtualPitch::LookAtPlaneCentre => Ok(self.height_offset_m()?.atan2(distance_m)),
            VirtualPitch::Fixed { pitch_rad } if pitch_rad.is_finite() => Ok(pitch_rad),
            VirtualPitch::Fixed { pitch_rad } => Err(ViewpointError::NonFinitePitch { pitch_rad }),
            VirtualPitch::LookAtHeight { aim_height_m } => {
                let pitch_rad = (self.virtual_camera_height_m - aim_height_m).atan2(distance_m);
                if pitch_rad.is_finite() { Ok(pitch_rad) } else { Err(ViewpointError::NonFinitePitch { pitch_rad }) }
            }
        }
    }
}

/// The homography robot pixels → virtual (human-height) pixels for a person plane at `distance_m`.
///
/// ```
/// use approx::assert_relative_eq;
/// use nalgebra::Point2;
/// use omobot_core::{PinholeCamera, ViewpointConfig, viewpoint_homography};
/// let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
/// let view = viewpoint_homography(&cam, &cam, &ViewpointConfig::default(), 3.0).unwrap();
/// // The plane point on the robot's optical axis stays at the principal point.
/// let c = view.homography.apply(&Point2::new(320.0, 240.0)).unwrap();
/// assert_relative_eq!(c.x, 320.0, epsilon = 1e-9);
/// assert_relative_eq!(c.y, 240.0, epsilon = 1e-9);
/// ```
pub fn viewpoint_homography(
    robot_camera: &PinholeCamera,
    virtual_camera: &PinholeCamera,
    config: &ViewpointConfig,
    distance_m: f64,
) -> Result<ViewSample, ViewpointError> {
    if !(distance_m.is_finite() && distance_m > 0.0) {
        return Err(ViewpointError::BadRange { min_m: distance_m, max_m: distance_m });
    }
    let delta_m = config.height_offset_m()?;
    let pitch_rad = config.pitch_rad(distance_m)?;
    let (s, c) = pitch_rad.sin_cos();
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
    let centre_2 = Vector3::new(0.0, -delta_m, 0.0);
    let t = -(r * centre_2);
    let n_hat = Vector3::z();
    let h = plane_induced_homography(&robot_camera.k(), &virtual_camera.k(), &r, &t, &n_hat, distance_m)
        .and_then(Homography::new)
        .ok_or(ViewpointError::Degenerate { distance_m })?;
    Ok(ViewSample { distance_m, pitch_rad, homography: h })
}

/// `count` views (1..=[`MAX_VIEWS`]) for plane distances spread evenly over [`min_m`, `max_m`]
/// (both ends included; one sample takes the midpoint). The paper takes the range from the LiDAR (see
/// [`crate::range_bounds_in_fov`]).
///
/// ```
/// use omobot_core::{PinholeCamera, ViewpointConfig, sample_views};
/// let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
/// let views = sample_views(&cam, &cam, &ViewpointConfig::default(), 1.0, 5.0, 5).unwrap();
/// let d: Vec<f64> = views.iter().map(|v| v.distance_m).collect();
/// assert_eq!(d, vec![1.0, 2.0, 3.0, 4.0, 5.0]);
/// ```
pub fn sample_views(
    robot_camera: &PinholeCamera,
    virtual_camera: &PinholeCamera,
    config: &ViewpointConfig,
    min_m: f64,
    max_m: f64,
    count: usize,
) -> Result<Vec<ViewSample>, ViewpointError> {
    if !(min_m.is_finite() && max_m.is_finite() && min_m > 0.0 && min_m <= max_m) {
        return Err(ViewpointError::BadRange { min_m, max_m });
    }
    if count == 0 {
        return Err(ViewpointError::NoSamples);
    }
    if count > MAX_VIEWS {
        return Err(ViewpointError::TooManyViews { count, max: MAX_VIEWS });
    }
    (0..count)
        .map(|i| {
            let d = if count == 1 { 0.5 * (min_m + max_m) } else { min_m + (max_m - min_m) * i as f64 / (count - 1) as f64 };
            viewpoint_homography(robot_camera, virtual_camera, config, d)
        })
        .collect()
}

/// The robot camera for an image of `width`×`height`: a calibration rescaled to that size, or, when
/// there is none, a camera with the Omobot camera's horizontal field of view
/// ([`crate::OMOBOT_CAMERA_HFOV_RAD`]) and the principal point at the centre.
pub fn camera_for_image(calibration: Option<&PinholeCamera>, width: u32, height: u32) -> Result<PinholeCamera, crate::CameraError> {
    match calibration {
        Some(c) => c.scaled_to(width, height),
        None => PinholeCamera::from_hfov(crate::OMOBOT_CAMERA_HFOV_RAD, width, height),
    }
}

/// The views for one image of `width`×`height`: [`sample_views`] with the camera of
/// [`camera_for_image`] as both the robot's and the virtual camera.
///
/// ```
/// use omobot_core::{ViewpointConfig, sample_views_for_image};
/// let views = sample_views_for_image(None, 640, 480, &ViewpointConfig::default(), 1.0, 4.0, 5).unwrap();
/// assert_eq!(views.len(), 5);
/// ```
pub fn sample_views_for_image(
    calibration: Option<&PinholeCamera>,
    width: u32,
    height: u32,
    config: &ViewpointConfig,
    min_m: f64,
    max_m: f64,
    count: usize,
) -> Result<Vec<ViewSample>, ViewpointError> {
    let cam = camera_for_image(calibration, width, height)?;
    sample_views(&cam, &cam, config, min_m, max_m, count)
}

/// The homography of the pitch-robustness experiment: the camera orbits the point on its optical
/// axis at `distance_m` (the person plane n̂ = (0, 0, 1), h = d) and pitches down by `pitch_rad`,
/// so that point stays at the principal point while the plane is seen from above. The new centre
/// is C₂ = (0, −d·sin θ, d·(1 − cos θ)), R the pitch-down rotation of this module, t = −R·C₂.
///
/// ```
/// use approx::assert_relative_eq;
/// use nalgebra::Point2;
/// use omobot_core::{PinholeCamera, orbit_pitch_homography};
/// let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
/// let h = orbit_pitch_homography(&cam, 30f64.to_radians(), 3.0).unwrap();
/// let c = h.apply(&Point2::new(320.0, 240.0)).unwrap();
/// assert_relative_eq!(c.x, 320.0, epsilon = 1e-9);
/// assert_relative_eq!(c.y, 240.0, epsilon = 1e-9);
/// // θ = 0 is the identity.
/// let id = orbit_pitch_homography(&cam, 0.0, 3.0).unwrap();
/// let p = id.apply(&Point2::new(10.0, 400.0)).unwrap();
/// assert_relative_eq!(p.x, 10.0, epsilon = 1e-9);
/// assert_relative_eq!(p.y, 400.0, epsilon = 1e-9);
/// ```
pub fn orbit_pitch_homography(camera: &PinholeCamera, pitch_rad: f64, distance_m: f64) -> Result<Homography, ViewpointError> {
    if !(distance_m.is_finite() && distance_m > 0.0) {
        return Err(ViewpointError::BadRange { min_m: distance_m, max_m: distance_m });
    }
    if !pitch_rad.is_finite() || pitch_rad.abs() >= std::f64::consts::FRAC_PI_2 {
        return Err(ViewpointError::PitchOutOfRange { pitch_rad });
    }
    let (s, c) = pitch_rad.sin_cos();
    let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c);
    let centre_2 = Vector3::new(0.0, -distance_m * s, distance_m * (1.0 - c));
    let t = -(r * centre_2);
    plane_induced_homography(&camera.k(), &camera.k(), &r, &t, &Vector3::z(), distance_m)
        .and_then(Homography::new)
        .ok_or(ViewpointError::Degenerate { distance_m })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::Point2;

    fn cam() -> PinholeCamera {
        PinholeCamera::new(1124.77, 1134.6, 637.5, 419.8, 1280, 720).unwrap()
    }

    #[test]
    fn horizontal_virtual_camera_is_a_pure_shift() {
        let cfg = ViewpointConfig { virtual_pitch: VirtualPitch::Fixed { pitch_rad: 0.0 }, ..Default::default() };
        let v = viewpoint_homography(&cam(), &cam(), &cfg, 3.0).unwrap();
        let p = v.homography.apply(&Point2::new(100.0, 100.0)).unwrap();
        assert_relative_eq!(p.x, 100.0, epsilon = 1e-9);
        assert_relative_eq!(p.y, 100.0 + 1134.6 * 1.35 / 3.0, epsilon = 1e-9);
    }

    #[test]
    fn looking_down_raises_the_feet_and_keeps_them_in_the_plane() {
        // A foot on the floor 3 m ahead is 0.15 m below the robot camera; seen from 1.5 m,
        // looking down at the plane centre, it must project where geometry says.
        let c = cam();
        let v = viewpoint_homography(&c, &c, &ViewpointConfig::default(), 3.0).unwrap();
        let foot = Vector3::new(0.2, 0.15, 3.0);
        let u1 = c.k() * foot;
        let u1 = Point2::new(u1.x / u1.z, u1.y / u1.z);
        let (s, co) = v.pitch_rad.sin_cos();
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, co, -s, 0.0, s, co);
        let x2 = r * (foot - Vector3::new(0.0, -1.35, 0.0));
        let u2 = c.k() * x2;
        let expected = Point2::new(u2.x / u2.z, u2.y / u2.z);
        let got = v.homography.apply(&u1).unwrap();
        assert!((got - expected).norm() < 1e-6);
    }

    #[test]
    fn orbit_keeps_plane_points_consistent_with_projection() {
        let c = cam();
        let theta = 0.6f64;
        let d = 3.0;
        let h = orbit_pitch_homography(&c, theta, d).unwrap();
        let p = Vector3::new(0.4, -0.7, d);
        let u1 = c.k() * p;
        let (s, co) = theta.sin_cos();
        let r = Matrix3::new(1.0, 0.0, 0.0, 0.0, co, -s, 0.0, s, co);
        let x2 = r * (p - Vector3::new(0.0, -d * s, d * (1.0 - co)));
        let u2 = c.k() * x2;
        let got = h.apply(&Point2::new(u1.x / u1.z, u1.y / u1.z)).unwrap();
        assert!((got - Point2::new(u2.x / u2.z, u2.y / u2.z)).norm() < 1e-6);
        assert!(orbit_pitch_homography(&c, 2.0, d).is_err());
        assert!(orbit_pitch_homography(&c, 0.1, 0.0).is_err());
    }

    #[test]
    fn sampler_validates_its_range() {
        let c = cam();
        let cfg = ViewpointConfig::default();
        assert!(matches!(sample_views(&c, &c, &cfg, 0.0, 1.0, 5), Err(ViewpointError::BadRange { .. })));
        assert!(matches!(sample_views(&c, &c, &cfg, 3.0, 1.0, 5), Err(ViewpointError::BadRange { .. })));
        assert!(matches!(sample_views(&c, &c, &cfg, f64::NAN, 1.0, 5), Err(ViewpointError::BadRange { .. })));
        assert!(matches!(sample_views(&c, &c, &cfg, 1.0, 2.0, 0), Err(ViewpointError::NoSamples)));
        // Regression (#13): 10 000 samples were warped and allocated (49 GB) before anything failed.
        let e = sample_views(&c, &c, &cfg, 1.0, 2.0, 10_000).unwrap_err();
        assert!(matches!(e, ViewpointError::TooManyViews { count: 10_000, max: MAX_VIEWS }));
        assert!(e.to_string().contains("10000 views") && e.to_string().contains("64 views"), "{e}");
        assert_eq!(sample_views(&c, &c, &cfg, 1.0, 2.0, MAX_VIEWS).unwrap().len(), MAX_VIEWS);
        let nan_height = ViewpointConfig { robot_camera_height_m: f64::NAN, ..ViewpointConfig::default() };
        assert!(matches!(sample_views(&c, &c, &nan_height, 1.0, 2.0, 2), Err(ViewpointError::NonFiniteHeights { .. })));
        let nan_pitch = ViewpointConfig { virtual_pitch: VirtualPitch::Fixed { pitch_rad: f64::NAN }, ..ViewpointConfig::default() };
        assert!(matches!(sample_views(&c, &c, &nan_pitch, 1.0, 2.0, 2), Err(ViewpointError::NonFinitePitch { .. })));
        assert!(matches!(orbit_pitch_homography(&c, 2.0, 3.0), Err(ViewpointError::PitchOutOfRange { .. })));
        // A camera that cannot be built keeps its cause.
        let e = sample_views_for_image(None, 640, 0, &cfg, 1.0, 2.0, 2).unwrap_err();
        assert!(matches!(e, ViewpointError::Camera(crate::CameraError::EmptyImage { height: 0, .. })));
        assert!(std::error::Error::source(&e).is_some());
        let one = sample_views(&c, &c, &cfg, 1.0, 3.0, 1).unwrap();
        assert_relative_eq!(one[0].distance_m, 2.0);
    }
}

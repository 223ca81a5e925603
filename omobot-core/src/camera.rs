//! Pinhole camera intrinsics, loaded from a ROS `camera_info` YAML and rescaled to other image sizes.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};

/// Horizontal field of view of the Omobot robot's calibrated camera, radians (59.3°:
/// `camera_0.yaml`, fx = 1124.8 px at 1280 px). The default when no calibration is given.
pub const OMOBOT_CAMERA_HFOV_RAD: f64 = 1.0352;

/// Errors raised while reading or building a camera model.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// The text is not valid YAML or lacks a required field.
    #[error("camera YAML")]
    Yaml(#[from] serde_norway::Error),
    /// A matrix field has the wrong number of entries.
    #[error("camera YAML: `{field}` must have {expected} values, found {found}")]
    MatrixSize {
        /// Name of the field.
        field: &'static str,
        /// Number of values expected.
        expected: usize,
        /// Number of values found.
        found: usize,
    },
    /// The horizontal field of view is not in (0, π).
    #[error("camera: horizontal field of view {hfov_rad} rad is not in (0, π)")]
    FieldOfView {
        /// The field of view asked for, radians.
        hfov_rad: f64,
    },
    /// A focal length or the principal point is not finite.
    #[error("camera: intrinsics must be finite, got fx={fx} fy={fy} cx={cx} cy={cy}")]
    NonFiniteIntrinsics {
        /// Focal length along u, pixels.
        fx: f64,
        /// Focal length along v, pixels.
        fy: f64,
        /// Principal point u, pixels.
        cx: f64,
        /// Principal point v, pixels.
        cy: f64,
    },
    /// A focal length is zero or negative.
    #[error("camera: focal lengths must be positive, got fx={fx} fy={fy}")]
    NonPositiveFocalLength {
        /// Focal length along u, pixels.
        fx: f64,
        /// Focal length along v, pixels.
        fy: f64,
    },
    /// The image has no pixels (a calibration of that size, or a rescale to it).
    #[error("camera: image size must be positive, got {width}x{height}")]
    EmptyImage {
        /// Width, pixels.
        width: u32,
        /// Height, pixels.
        height: u32,
    },
    /// A distortion coefficient is not finite.
    #[error("camera: distortion coefficients must be finite")]
    NonFiniteDistortion,
}

/// Lens distortion as calibrated; kept for reference and undistortion, not applied by the homography.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Distortion {
    /// Model name as written by ROS (`plumb_bob`, `rational_polynomial`, `equidistant`, …).
    pub model: String,
    /// The model's coefficients (for `plumb_bob`: k1, k2, p1, p2, k3).
    pub coefficients: Vec<f64>,
}

/// A pinhole camera: focal lengths and principal point in pixels for an image of `width`×`height`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PinholeCamera {
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels.
    pub cx: f64,
    /// Principal point v, pixels.
    pub cy: f64,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Lens distortion of the calibration.
    pub distortion: Distortion,
}

#[derive(Deserialize)]
struct RosMatrix {
    data: Vec<f64>,
}

#[derive(Deserialize)]
struct RosCameraInfo {
    image_width: u32,
    image_height: u32,
    camera_matrix: RosMatrix,
    #[serde(default)]
    distortion_model: Option<String>,
    #[serde(default)]
    distortion_coefficients: Option<RosMatrix>,
}

impl PinholeCamera {
    /// Builds a camera from its intrinsics, checking that they are finite and positive.
    ///
    /// ```
    /// use omobot_core::PinholeCamera;
    /// let cam = PinholeCamera::new(500.0, 500.0, 320.0, 240.0, 640, 480).unwrap();
    /// assert_eq!(cam.k()[(0, 2)], 320.0);
    /// ```
    pub fn new(fx: f64, fy: f64, cx: f64, cy: f64, width: u32, height: u32) -> Result<Self, CameraError> {
        let cam = Self { fx, fy, cx, cy, width, height, distortion: Distortion::default() };
        cam.validate()?;
        Ok(cam)
    }

    /// A camera with the given horizontal field of view, principal point at the image centre and
    /// square pixels.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_core::PinholeCamera;
    /// let cam = PinholeCamera::from_hfov(std::f64::consts::FRAC_PI_2, 640, 480).unwrap();
    /// assert_relative_eq!(cam.fx, 320.0, epsilon = 1e-9);
    /// assert_relative_eq!(cam.hfov_rad(), std::f64::consts::FRAC_PI_2, epsilon = 1e-12);
    /// ```
    pub fn from_hfov(hfov_rad: f64, width: u32, height: u32) -> Result<Self, CameraError> {
        if !(hfov_rad.is_finite() && hfov_rad > 0.0 && hfov_rad < std::f64::consts::PI) {
            return Err(CameraError::FieldOfView { hfov_rad });
        }
        let f = f64::from(width) / 2.0 / (hfov_rad / 2.0).tan();
        Self::new(f, f, (f64::from(width) - 1.0) / 2.0, (f64::from(height) - 1.0) / 2.0, width, height)
    }

    /// Parses a ROS `camera_info` YAML (as written by `camera_calibration`), e.g. `camera_0.yaml`.
    pub fn from_ros_yaml(text: &str) -> Result<Self, CameraError> {
        let info: RosCameraInfo = serde_norway::from_str(text)?;
        let k = &info.camera_matrix.data;
        if k.len() != 9 {
            return Err(CameraError::MatrixSize { field: "camera_matrix.data", expected: 9, found: k.len() });
        }
        let mut cam = Self::new(k[0], k[4], k[2], k[5], info.image_width, info.image_height)?;
        cam.distortion = Distortion {
            model: info.distortion_model.unwrap_or_default(),
            coefficients: info.distortion_coefficients.map(|d| d.data).unwrap_or_default(),
        };
        if cam.distortion.coefficients.iter().any(|c| !c.is_finite()) {
            return Err(CameraError::NonFiniteDistortion);
        }
        Ok(cam)
    }

    fn validate(&self) -> Result<(), CameraError> {
        let (fx, fy, cx, cy) = (self.fx, self.fy, self.cx, self.cy);
        if [fx, fy, cx, cy].iter().any(|v| !v.is_finite()) {
            return Err(CameraError::NonFiniteIntrinsics { fx, fy, cx, cy });
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(CameraError::NonPositiveFocalLength { fx, fy });
        }
        if self.width == 0 || self.height == 0 {
            return Err(CameraError::EmptyImage { width: self.width, height: self.height });
        }
        Ok(())
    }

    /// The intrinsic matrix K.
    pub fn k(&self) -> Matrix3<f64> {
        Matrix3::new(self.fx, 0.0, self.cx, 0.0, self.fy, self.cy, 0.0, 0.0, 1.0)
    }

    /// Intrinsics for the same lens and sensor seen at another image size (a resized frame).
    /// Pixel centres are kept aligned: `u' = (u + 0.5)·s − 0.5`.
    ///
    /// ```
    /// use approx::assert_relative_eq;
    /// use omobot_core::PinholeCamera;
    /// let cam = PinholeCamera::new(1000.0, 1000.0, 639.5, 359.5, 1280, 720).unwrap();
    /// let half = cam.scaled_to(640, 360).unwrap();
    /// assert_relative_eq!(half.fx, 500.0);
    /// assert_relative_eq!(half.cx, 319.5);
    /// ```
    pub fn scaled_to(&self, width: u32, height: u32) -> Result<Self, CameraError> {
        if width == 0 || height == 0 {
            return Err(CameraError::EmptyImage { width, height });
        }
        let sx = f64::from(width) / f64::from(self.width);
        let sy = f64::from(height) / f64::from(self.height);
        Ok(Self {
            fx: self.fx * sx,
            fy: self.fy * sy,
            cx: (self.cx + 0.5) * sx - 0.5,
            cy: (self.cy + 0.5) * sy - 0.5,
            width,
            height,
            distortion: self.distortion.clone(),
        })
    }

    /// Horizontal field of view, radians.
    pub fn hfov_rad(&self) -> f64 {
        2.0 * (f64::from(self.width) / (2.0 * self.fx)).atan()
    }

    /// Vertical field of view, radians.
    pub fn vfov_rad(&self) -> f64 {
        2.0 * (f64::from(self.height) / (2.0 * self.fy)).atan()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const CAMERA_0: &str = "image_width: 1280\nimage_height: 720\ncamera_name: \"camera_0\"\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: [1124.770453, 0.000000, 637.511967, 0.0, 1134.598550, 419.839258, 0.0, 0.0, 1.0]\ndistortion_model: \"plumb_bob\"\ndistortion_coefficients:\n  rows: 1\n  cols: 5\n  data: [-0.076135, 0.125530, 0.020365, 0.000253, 0.000000]\n";

    #[test]
    fn parses_ros_camera_info() {
        let cam = PinholeCamera::from_ros_yaml(CAMERA_0).unwrap();
        assert_eq!((cam.width, cam.height), (1280, 720));
        assert_relative_eq!(cam.fx, 1124.770453);
        assert_relative_eq!(cam.fy, 1134.598550);
        assert_relative_eq!(cam.cx, 637.511967);
        assert_relative_eq!(cam.cy, 419.839258);
        assert_eq!(cam.distortion.model, "plumb_bob");
        assert_eq!(cam.distortion.coefficients.len(), 5);
    }

    #[test]
    fn rejects_malformed_yaml() {
        assert!(matches!(PinholeCamera::from_ros_yaml("image_width: [1, 2"), Err(CameraError::Yaml(_))));
        assert!(matches!(PinholeCamera::from_ros_yaml(""), Err(CameraError::Yaml(_))));
        let short = "image_width: 10\nimage_height: 10\ncamera_matrix:\n  data: [1, 0, 5]\n";
        assert!(matches!(PinholeCamera::from_ros_yaml(short), Err(CameraError::MatrixSize { .. })));
        let zero_f = "image_width: 10\nimage_height: 10\ncamera_matrix:\n  data: [0, 0, 5, 0, 1, 5, 0, 0, 1]\n";
        assert!(matches!(PinholeCamera::from_ros_yaml(zero_f), Err(CameraError::NonPositiveFocalLength { .. })));
        let nan = "image_width: 10\nimage_height: 10\ncamera_matrix:\n  data: [.nan, 0, 5, 0, 1, 5, 0, 0, 1]\n";
        assert!(matches!(PinholeCamera::from_ros_yaml(nan), Err(CameraError::NonFiniteIntrinsics { .. })));
        let bad_dist = "image_width: 10\nimage_height: 10\ncamera_matrix:\n  data: [5, 0, 5, 0, 5, 5, 0, 0, 1]\ndistortion_coefficients:\n  data: [.inf]\n";
        assert!(matches!(PinholeCamera::from_ros_yaml(bad_dist), Err(CameraError::NonFiniteDistortion)));
        assert!(matches!(PinholeCamera::from_hfov(4.0, 10, 10), Err(CameraError::FieldOfView { .. })));
        let cam = PinholeCamera::from_ros_yaml(CAMERA_0).unwrap();
        assert!(matches!(cam.scaled_to(0, 10), Err(CameraError::EmptyImage { width: 0, height: 10 })));
        // The YAML error keeps its cause.
        let e = PinholeCamera::from_ros_yaml("image_width: [1, 2").unwrap_err();
        assert!(std::error::Error::source(&e).is_some());
    }

    #[test]
    fn scaling_round_trips() {
        let cam = PinholeCamera::from_ros_yaml(CAMERA_0).unwrap();
        let back = cam.scaled_to(640, 360).unwrap().scaled_to(1280, 720).unwrap();
        assert_relative_eq!(back.cx, cam.cx, epsilon = 1e-9);
        assert_relative_eq!(back.fy, cam.fy, epsilon = 1e-9);
    }

    proptest::proptest! {
        #[test]
        fn yaml_parser_never_panics(s in "\\PC{0,200}") {
            let _ = PinholeCamera::from_ros_yaml(&s);
        }
    }
}

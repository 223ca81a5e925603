//! The dock marker detector: OpenCV's ArUco detection (sub-pixel corners) on an RGB frame, and the
//! marker's pose `T_camera_marker` from `solvePnP` (`SOLVEPNP_IPPE_SQUARE`) with the calibration's
//! K and distortion. Markers of other ids are ignored; of several with the dock's id the largest
//! in the image (the nearest) is the dock's.

use image::RgbImage;
use nalgebra::Isometry3;
use omobot_core::PinholeCamera;
use opencv::aruco;
use opencv::calib3d;
use opencv::core::{Mat, Point2d, Point2f, Point3d, Ptr, Rect, ToInputArray, Vector};
use opencv::imgproc;
use opencv::prelude::*;

use crate::config::{ArucoDictionary, DockConfigError, DockMarker};
use crate::cv;

/// Errors of the detector.
#[derive(Debug, thiserror::Error)]
pub enum DetectError {
    /// The frame has no pixels.
    #[error("the frame is empty")]
    EmptyFrame,
    /// The frame is not the size the camera is calibrated (or rescaled) for.
    #[error("the frame is {width}x{height}, the camera model is {expected_width}x{expected_height}")]
    FrameSize {
        /// Frame width, pixels.
        width: u32,
        /// Frame height, pixels.
        height: u32,
        /// The camera model's width, pixels.
        expected_width: u32,
        /// The camera model's height, pixels.
        expected_height: u32,
    },
    /// The marker configuration is invalid.
    #[error("dock marker configuration")]
    Config(#[from] DockConfigError),
    /// An OpenCV call failed.
    #[error("OpenCV: {what}")]
    OpenCv {
        /// What was being done.
        what: &'static str,
        /// OpenCV's error.
        #[source]
        source: opencv::Error,
    },
}

fn cv_err(what: &'static str) -> impl FnOnce(opencv::Error) -> DetectError {
    move |source| DetectError::OpenCv { what, source }
}

/// One detected dock marker.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerDetection {
    /// Its id (the dock's).
    pub id: i32,
    /// Its corners in the frame, pixels, in ArUco order (top-left, top-right, bottom-right,
    /// bottom-left of the printed square).
    pub corners_px: [[f64; 2]; 4],
    /// Its pose in the camera frame (the lowest-reprojection-error IPPE solution).
    pub t_camera_marker: Isometry3<f64>,
    /// RMS reprojection error of that pose, pixels.
    pub reprojection_error_px: f64,
    /// IPPE's other (mirror) solution and its error, when it has one: a far, small marker can
    /// flip between the two.
    pub alternative: Option<(Isometry3<f64>, f64)>,
}

impl MarkerDetection {
    /// Area of the corner quadrilateral, square pixels.
    pub fn area_px2(&self) -> f64 {
        let c = &self.corners_px;
        0.5 * (0..4).map(|i| c[i][0] * c[(i + 1) % 4][1] - c[(i + 1) % 4][0] * c[i][1]).sum::<f64>().abs()
    }
}

/// The OpenCV id of a dictionary.
pub(crate) fn opencv_dictionary(d: ArucoDictionary) -> i32 {
    match d {
        ArucoDictionary::Dict4x4_50 => aruco::DICT_4X4_50,
        ArucoDictionary::Dict4x4_100 => aruco::DICT_4X4_100,
        ArucoDictionary::Dict5x5_50 => aruco::DICT_5X5_50,
        ArucoDictionary::Dict6x6_50 => aruco::DICT_6X6_50,
        ArucoDictionary::Dict6x6_250 => aruco::DICT_6X6_250,
        ArucoDictionary::Dict7x7_50 => aruco::DICT_7X7_50,
        ArucoDictionary::ArucoOriginal => aruco::DICT_ARUCO_ORIGINAL,
    }
}

/// Tuning of OpenCV's ArUco detection.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DetectorSettings {
    /// Half-size of the sub-pixel corner refinement window, pixels. OpenCV's default (5) lets the
    /// refinement of a small, far marker jump to the outer corner of its white quiet zone (a 20 %
    /// depth error at 1.6 m in 480-px frames); 2 keeps it on the black square.
    pub corner_refinement_window_px: i32,
    /// Smallest adaptive-threshold window, pixels (OpenCV: 3).
    pub threshold_window_min_px: i32,
    /// Largest adaptive-threshold window, pixels (OpenCV: 23; windows step by 10).
    pub threshold_window_max_px: i32,
}

impl Default for DetectorSettings {
    /// OpenCV's thresholding (windows 3, 13, 23) with a 2-px corner refinement window.
    fn default() -> Self {
        Self { corner_refinement_window_px: 2, threshold_window_min_px: 3, threshold_window_max_px: 23 }
    }
}

impl DetectorSettings {
    /// One 7-px threshold window (a third of the default's work): what the simulator uses; it
    /// finds the marker in the simulator's 480×270 frames as often as the default does.
    pub fn fast() -> Self {
        Self { threshold_window_min_px: 7, threshold_window_max_px: 7, ..Self::default() }
    }
}

/// Finds the dock's marker in frames of one camera.
pub struct MarkerDetector {
    marker: DockMarker,
    camera: PinholeCamera,
    dictionary: Ptr<aruco::Dictionary>,
    parameters: Ptr<aruco::DetectorParameters>,
    k: Mat,
    dist: Mat,
    object_points: Vector<Point3d>,
}

impl MarkerDetector {
    /// A detector for `marker` in frames of `camera`, tuned by `settings` (its size is the frame size expected; use
    /// [`PinholeCamera::scaled_to`] for resized frames).
    pub fn new(marker: DockMarker, camera: PinholeCamera, settings: DetectorSettings) -> Result<Self, DetectError> {
        marker.validate()?;
        let dictionary = aruco::get_predefined_dictionary_i32(opencv_dictionary(marker.dictionary)).map_err(cv_err("dictionary"))?;
        let mut parameters = aruco::DetectorParameters::create().map_err(cv_err("detector parameters"))?;
        parameters.set_corner_refinement_method(aruco::CORNER_REFINE_SUBPIX);
        parameters.set_corner_refinement_win_size(settings.corner_refinement_window_px);
        parameters.set_adaptive_thresh_win_size_min(settings.threshold_window_min_px);
        parameters.set_adaptive_thresh_win_size_max(settings.threshold_window_max_px);
        let object_points = marker.corners_marker().iter().map(|c| Point3d::new(c.x, c.y, c.z)).collect();
        Ok(Self {
            k: cv::camera_matrix(&camera).map_err(cv_err("camera matrix"))?,
            dist: cv::dist_coeffs(&camera).map_err(cv_err("distortion"))?,
            marker,
            camera,
            dictionary,
            parameters,
            object_points,
        })
    }

    /// The camera model frames must match.
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// Every marker with the dock's id in the frame, largest first.
    pub fn detect_all(&self, frame: &RgbImage) -> Result<Vec<MarkerDetection>, DetectError> {
        let grey = self.grey(frame)?;
        self.detect_in(&grey, None)
    }

    /// The dock's marker, looked for first in a region around `near` (the corners of the last
    /// detection, grown by half the marker's size and 16 px each side), then, if not found
    /// there, in the whole frame. Finds what [`MarkerDetector::detect`] finds, in a fraction of
    /// the time while the marker is tracked.
    pub fn detect_near(&self, frame: &RgbImage, near: Option<&[[f64; 2]; 4]>) -> Result<Option<MarkerDetection>, DetectError> {
        let grey = self.grey(frame)?;
        if let Some(rect) = near.and_then(|c| self.region_around(c)) {
            // A view of the region (OpenCV's detection starts from its own copy of it).
            let region = Mat::roi(&grey, rect).map_err(cv_err("region"))?;
            if let Some(d) = self.detect_in(&region, Some(rect))?.into_iter().next() {
                return Ok(Some(d));
            }
        }
        Ok(self.detect_in(&grey, None)?.into_iter().next())
    }

    /// The frame (checked against the camera's size) in grey, converted once from a view of its
    /// pixels.
    fn grey(&self, frame: &RgbImage) -> Result<Mat, DetectError> {
        self.check_size(frame)?;
        let rgb = cv::rgb_view(frame).map_err(cv_err("frame"))?;
        let mut grey = Mat::default();
        imgproc::cvt_color_def(&rgb, &mut grey, imgproc::COLOR_RGB2GRAY).map_err(cv_err("grey conversion"))?;
        Ok(grey)
    }

    /// The search region around previous corners, inside the frame; `None` if it would not be
    /// smaller than the frame or the corners are not finite.
    fn region_around(&self, corners: &[[f64; 2]; 4]) -> Option<Rect> {
        if corners.iter().flatten().any(|v| !v.is_finite()) {
            return None;
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for c in corners {
            lo = [lo[0].min(c[0]), lo[1].min(c[1])];
            hi = [hi[0].max(c[0]), hi[1].max(c[1])];
        }
        let margin = 16.0 + 0.5 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let (w, h) = (f64::from(self.camera.width), f64::from(self.camera.height));
        let (x0, y0) = ((lo[0] - margin).floor().max(0.0), (lo[1] - margin).floor().max(0.0));
        let (x1, y1) = ((hi[0] + margin).ceil().min(w), (hi[1] + margin).ceil().min(h));
        let area = (x1 - x0) * (y1 - y0);
        if x1 - x0 < 16.0 || y1 - y0 < 16.0 || area > 0.8 * w * h {
            return None;
        }
        Some(Rect::new(x0 as i32, y0 as i32, (x1 - x0) as i32, (y1 - y0) as i32))
    }

    fn check_size(&self, frame: &RgbImage) -> Result<(), DetectError> {
        let (width, height) = frame.dimensions();
        if width == 0 || height == 0 {
            return Err(DetectError::EmptyFrame);
        }
        if (width, height) != (self.camera.width, self.camera.height) {
            return Err(DetectError::FrameSize { width, height, expected_width: self.camera.width, expected_height: self.camera.height });
        }
        Ok(())
    }

    /// The dock's markers in `grey` (the whole frame, or the region `offset` of it), largest first.
    fn detect_in(&self, grey: &impl ToInputArray, offset: Option<Rect>) -> Result<Vec<MarkerDetection>, DetectError> {
        let mut corners: Vector<Vector<Point2f>> = Vector::new();
        let mut ids: Vector<i32> = Vector::new();
        let mut rejected: Vector<Vector<Point2f>> = Vector::new();
        aruco::detect_markers(grey, &self.dictionary, &mut corners, &mut ids, &self.parameters, &mut rejected)
            .map_err(cv_err("detectMarkers"))?;
        let (dx, dy) = offset.map_or((0.0, 0.0), |r| (r.x as f32, r.y as f32));
        let mut found = Vec::new();
        for (id, quad) in ids.iter().zip(corners.iter()) {
            if id != self.marker.id || quad.len() != 4 {
                continue;
            }
            let quad: Vector<Point2f> = quad.iter().map(|p| Point2f::new(p.x + dx, p.y + dy)).collect();
            if let Some(d) = self.pose(id, &quad)? {
                found.push(d);
            }
        }
        found.sort_by(|a, b| b.area_px2().total_cmp(&a.area_px2()));
        Ok(found)
    }

    /// The dock's marker (the largest with its id), if in the frame.
    pub fn detect(&self, frame: &RgbImage) -> Result<Option<MarkerDetection>, DetectError> {
        Ok(self.detect_all(frame)?.into_iter().next())
    }

    fn pose(&self, id: i32, quad: &Vector<Point2f>) -> Result<Option<MarkerDetection>, DetectError> {
        let image_points: Vector<Point2d> = quad.iter().map(|p| Point2d::new(f64::from(p.x), f64::from(p.y))).collect();
        let mut rvecs: Vector<Mat> = Vector::new();
        let mut tvecs: Vector<Mat> = Vector::new();
        let mut errors = Mat::default();
        let n = calib3d::solve_pnp_generic(
            &self.object_points,
            &image_points,
            &self.k,
            &self.dist,
            &mut rvecs,
            &mut tvecs,
            false,
            calib3d::SolvePnPMethod::SOLVEPNP_IPPE_SQUARE,
            &Mat::default(),
            &Mat::default(),
            &mut errors,
        )
        .map_err(cv_err("solvePnP"))?;
        let mut solutions = Vec::new();
        for i in 0..usize::try_from(n).unwrap_or(0).min(rvecs.len()) {
            let (r, t) = (rvecs.get(i).map_err(cv_err("rvec"))?, tvecs.get(i).map_err(cv_err("tvec"))?);
            let pose = cv::isometry_from_rt(&r, &t).map_err(cv_err("pose"))?;
            let error = errors.at::<f64>(i32::try_from(i).unwrap_or(0)).copied().unwrap_or(f64::INFINITY);
            if pose.translation.vector.iter().all(|v| v.is_finite()) && pose.translation.z > 0.0 {
                solutions.push((pose, error));
            }
        }
        solutions.sort_by(|a, b| a.1.total_cmp(&b.1));
        let mut it = solutions.into_iter();
        let Some((t_camera_marker, reprojection_error_px)) = it.next() else { return Ok(None) };
        let corners_px =
            [0, 1, 2, 3].map(|i| [image_points.get(i).map_or(f64::NAN, |p| p.x), image_points.get(i).map_or(f64::NAN, |p| p.y)]);
        Ok(Some(MarkerDetection { id, corners_px, t_camera_marker, reprojection_error_px, alternative: it.next() }))
    }
}

//! Renders the dock marker into a camera frame through the camera model, so the real detector
//! runs in simulation: the marker image (OpenCV's ArUco drawing of the configured dictionary and
//! id, with its white quiet zone) is warped by the homography of its 3-D sheet corners projected
//! through the pinhole camera at its pose `T_camera_marker`, through the calibration's lens
//! distortion (a map from `undistortPoints`, computed once), over a background photo; then seeded
//! nuisance: a Gaussian blur, a contrast/brightness change and sensor noise (one of a few noise
//! frames drawn once per renderer, picked at random per frame).
//!
//! What it misses: the background photo is taken as already seen through the lens (it is not
//! distorted; only the marker is), it is flat and at infinity (no wall, no dock body, no
//! parallax), lighting is uniform (no shading, glare or shadows on the marker), nothing occludes
//! the marker, there is no motion blur, rolling shutter or exposure lag, and the marker is
//! perfectly flat and printed. Frames may be rendered at a reduced resolution with the calibration
//! rescaled ([`PinholeCamera::scaled_to`]; the distortion coefficients are per normalised
//! coordinate and stay as they are).

use image::RgbImage;
use nalgebra::{Isometry3, Vector3};
use omobot_core::{CameraError, PinholeCamera};
use opencv::aruco;
use opencv::calib3d;
use opencv::core::{self, Mat, Point2f, Rect, Scalar, Size};
use opencv::imgproc;
use opencv::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::config::{DockConfigError, DockMarker};
use crate::cv;
use crate::marker::opencv_dictionary;

/// Pixels of one marker cell in the drawn marker image.
const CELL_PX: i32 = 24;

/// Errors of the renderer.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// The marker configuration is invalid.
    #[error("dock marker configuration")]
    Config(#[from] DockConfigError),
    /// The background is not the camera's size.
    #[error("background is {width}x{height}, the camera model is {expected_width}x{expected_height}")]
    BackgroundSize {
        /// Background width, pixels.
        width: u32,
        /// Background height, pixels.
        height: u32,
        /// The camera's width, pixels.
        expected_width: u32,
        /// The camera's height, pixels.
        expected_height: u32,
    },
    /// A nuisance range is not finite or inverted.
    #[error("nuisance: `{0}` is not a finite range lo ≤ hi")]
    Nuisance(&'static str),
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

fn cv_err(what: &'static str) -> impl FnOnce(opencv::Error) -> RenderError {
    move |source| RenderError::OpenCv { what, source }
}

/// Seeded image nuisance, each drawn uniformly per frame from its range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Nuisance {
    /// Contrast gain.
    pub contrast: (f64, f64),
    /// Brightness offset, grey levels.
    pub brightness: (f64, f64),
    /// Gaussian blur standard deviation, pixels (0: none).
    pub blur_sigma_px: (f64, f64),
    /// Standard deviation of the additive Gaussian sensor noise, grey levels.
    pub noise_sd: f64,
}

impl Default for Nuisance {
    /// Contrast 0.7–1.2, brightness ±30, blur σ 0.3–1.0 px, noise σ 3 grey levels.
    fn default() -> Self {
        Self { contrast: (0.7, 1.2), brightness: (-30.0, 30.0), blur_sigma_px: (0.3, 1.0), noise_sd: 3.0 }
    }
}

impl Nuisance {
    /// No nuisance: the clean render.
    pub fn none() -> Self {
        Self { contrast: (1.0, 1.0), brightness: (0.0, 0.0), blur_sigma_px: (0.0, 0.0), noise_sd: 0.0 }
    }

    fn validate(&self) -> Result<(), RenderError> {
        let ok = |r: (f64, f64)| r.0.is_finite() && r.1.is_finite() && r.0 <= r.1;
        if !ok(self.contrast) {
            return Err(RenderError::Nuisance("contrast"));
        }
        if !ok(self.brightness) {
            return Err(RenderError::Nuisance("brightness"));
        }
        if !ok(self.blur_sigma_px) || self.blur_sigma_px.0 < 0.0 {
            return Err(RenderError::Nuisance("blur_sigma_px"));
        }
        if !(self.noise_sd.is_finite() && self.noise_sd >= 0.0) {
            return Err(RenderError::Nuisance("noise_sd"));
        }
        Ok(())
    }
}

/// A photo resized to cover `width`×`height` (aspect kept) and cropped at the centre to it.
pub fn background_for(photo: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (w, h) = photo.dimensions();
    if w == 0 || h == 0 || width == 0 || height == 0 {
        return RgbImage::new(width, height);
    }
    let s = (f64::from(width) / f64::from(w)).max(f64::from(height) / f64::from(h));
    let (rw, rh) = (((f64::from(w) * s).ceil() as u32).max(width), ((f64::from(h) * s).ceil() as u32).max(height));
    let resized = image::imageops::resize(photo, rw, rh, image::imageops::FilterType::Triangle);
    image::imageops::crop_imm(&resized, (rw - width) / 2, (rh - height) / 2, width, height).to_image()
}

/// `camera` rescaled to frames `width` pixels wide, the height in proportion (at least 1 pixel).
pub(crate) fn scaled_to_width(camera: &PinholeCamera, width: u32) -> Result<PinholeCamera, CameraError> {
    let height = (f64::from(camera.height) * f64::from(width) / f64::from(camera.width.max(1))).round() as u32;
    camera.scaled_to(width, height.max(1))
}

/// Whether `background` is the size of `camera`'s frames.
fn check_background(camera: &PinholeCamera, background: &RgbImage) -> Result<(), RenderError> {
    let (width, height) = background.dimensions();
    if (width, height) != (camera.width, camera.height) {
        return Err(RenderError::BackgroundSize { width, height, expected_width: camera.width, expected_height: camera.height });
    }
    Ok(())
}

/// Noise frames drawn once per renderer; each frame adds one of them, chosen at random.
const NOISE_BANK: usize = 4;

/// Draws the dock marker into frames of one camera.
///
/// The photo is taken as the frame the (distorting) camera sees; the marker is drawn onto it in one
/// resampling: for each frame pixel near the marker, its ideal (undistorted) pixel comes from the
/// distortion map and its point on the printed sheet from the inverse homography. The sheet image
/// is kept at several resolutions and the one nearest twice the drawn size is sampled (no
/// aliasing for far markers).
pub struct MarkerRenderer {
    marker: DockMarker,
    camera: PinholeCamera,
    background: Mat,
    sheets: Vec<Mat>,
    /// Frame pixel → ideal pinhole pixel, `CV_32FC2` (the identity without distortion).
    ideal_map: Mat,
    nuisance: Nuisance,
    noise: Vec<Mat>,
    rng: ChaCha8Rng,
}

impl MarkerRenderer {
    /// A renderer of `marker` for frames of `camera` over `background` (the camera's size, e.g.
    /// from [`background_for`]), with nuisance drawn from `seed`.
    pub fn new(
        marker: DockMarker,
        camera: PinholeCamera,
        background: &RgbImage,
        nuisance: Nuisance,
        seed: u64,
    ) -> Result<Self, RenderError> {
        marker.validate()?;
        nuisance.validate()?;
        check_background(&camera, background)?;
        let background = cv::rgb_mat(background).map_err(cv_err("background"))?;
        let mut noise = Vec::new();
        if nuisance.noise_sd > 0.0 {
            let mut cv_rng = core::RNG::new(seed | 1).map_err(cv_err("random generator"))?;
            for _ in 0..NOISE_BANK {
                let mut n = Mat::new_rows_cols_with_default(background.rows(), background.cols(), core::CV_16SC3, Scalar::all(0.0))
                    .map_err(cv_err("noise buffer"))?;
                cv_rng
                    .fill(&mut n, core::RNG_NORMAL, &Scalar::all(0.0), &Scalar::all(nuisance.noise_sd), false)
                    .map_err(cv_err("noise"))?;
                noise.push(n);
            }
        }
        Ok(Self {
            background,
            sheets: sheet_pyramid(&marker)?,
            ideal_map: ideal_map(&camera)?,
            marker,
            camera,
            nuisance,
            noise,
            rng: ChaCha8Rng::seed_from_u64(seed),
        })
    }

    /// Restarts the nuisance draws from `seed` (a new trial on the same renderer).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    /// The camera model of the frames.
    pub fn camera(&self) -> &PinholeCamera {
        &self.camera
    }

    /// The frame the camera sees with the marker at `t_camera_marker` (none drawn when it is
    /// behind the camera or faces away from it).
    pub fn render(&mut self, t_camera_marker: &Isometry3<f64>) -> Result<RgbImage, RenderError> {
        let frame = self.background.try_clone().map_err(cv_err("background copy"))?;
        self.render_on(frame, t_camera_marker)
    }

    /// [`MarkerRenderer::render`] over another background of the camera's size (e.g. a photo of a
    /// person in view, through [`background_for`]).
    pub fn render_over(&mut self, background: &RgbImage, t_camera_marker: &Isometry3<f64>) -> Result<RgbImage, RenderError> {
        check_background(&self.camera, background)?;
        let frame = cv::rgb_mat(background).map_err(cv_err("background"))?;
        self.render_on(frame, t_camera_marker)
    }

    fn render_on(&mut self, mut frame: Mat, t_camera_marker: &Isometry3<f64>) -> Result<RgbImage, RenderError> {
        self.draw_marker(&mut frame, t_camera_marker)?;
        self.apply_nuisance(&mut frame)?;
        cv::mat_rgb(&frame)
            .map_err(cv_err("frame out"))?
            .ok_or(RenderError::OpenCv { what: "frame out", source: opencv::Error::new(core::StsBadArg, "not an 8-bit 3-channel image") })
    }

    fn draw_marker(&self, frame: &mut Mat, t_camera_marker: &Isometry3<f64>) -> Result<(), RenderError> {
        let normal = t_camera_marker.rotation * Vector3::z();
        if normal.dot(&t_camera_marker.translation.vector) >= 0.0 {
            return Ok(());
        }
        let mut ideal = [Point2f::default(); 4];
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut whole_frame = false;
        for (d, c) in ideal.iter_mut().zip(self.marker.sheet_corners_marker()) {
            let p = t_camera_marker * nalgebra::Point3::from(c);
            if p.z < 0.02 {
                return Ok(());
            }
            let (x, y) = (p.x / p.z, p.y / p.z);
            *d = Point2f::new((self.camera.fx * x + self.camera.cx) as f32, (self.camera.fy * y + self.camera.cy) as f32);
            // The frame's bounding box from the distorted corners (the model is only trusted
            // near the field of view; beyond it, the whole frame is resampled).
            whole_frame |= x.abs() > 1.5 || y.abs() > 1.5;
            let (xd, yd) = distort(&self.camera.distortion.coefficients, x, y);
            let (u, v) = (self.camera.fx * xd + self.camera.cx, self.camera.fy * yd + self.camera.cy);
            lo = [lo[0].min(u), lo[1].min(v)];
            hi = [hi[0].max(u), hi[1].max(v)];
        }
        let (w, h) = (f64::from(self.camera.width), f64::from(self.camera.height));
        let margin = 3.0 + 0.05 * (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let (x0, y0, x1, y1) = if whole_frame {
            (0.0, 0.0, w, h)
        } else {
            (
                (lo[0] - margin).floor().max(0.0),
                (lo[1] - margin).floor().max(0.0),
                (hi[0] + margin).ceil().min(w),
                (hi[1] + margin).ceil().min(h),
            )
        };
        if x1 <= x0 || y1 <= y0 {
            return Ok(());
        }
        let rect = Rect::new(x0 as i32, y0 as i32, (x1 - x0) as i32, (y1 - y0) as i32);
        // The sheet image whose side is nearest twice the drawn side.
        let drawn_px = (hi[0] - lo[0]).max(hi[1] - lo[1]);
        let sheet = self
            .sheets
            .iter()
            .find(|s| f64::from(s.cols()) <= 2.0 * drawn_px)
            .or(self.sheets.last())
            .ok_or(RenderError::Nuisance("sheet"))?;
        let n = sheet.cols() as f32 - 0.5;
        let src = [Point2f::new(-0.5, -0.5), Point2f::new(n, -0.5), Point2f::new(n, n), Point2f::new(-0.5, n)];
        let ideal_from_sheet = imgproc::get_perspective_transform_slice_def(src, ideal).map_err(cv_err("getPerspectiveTransform"))?;
        let sheet_from_ideal = ideal_from_sheet.inv_def().and_then(|e| e.to_mat()).map_err(cv_err("homography inverse"))?;
        let ideal_roi = Mat::roi(&self.ideal_map, rect).map_err(cv_err("map roi"))?;
        let mut sheet_map = Mat::default();
        core::perspective_transform(&ideal_roi, &mut sheet_map, &sheet_from_ideal).map_err(cv_err("perspectiveTransform"))?;
        let mut frame_roi = Mat::roi_mut(frame, rect).map_err(cv_err("frame roi"))?;
        imgproc::remap(
            sheet,
            &mut frame_roi,
            &sheet_map,
            &Mat::default(),
            imgproc::INTER_LINEAR,
            core::BORDER_TRANSPARENT,
            Scalar::default(),
        )
        .map_err(cv_err("remap"))
    }

    fn apply_nuisance(&mut self, frame: &mut Mat) -> Result<(), RenderError> {
        let n = self.nuisance;
        let draw = |rng: &mut ChaCha8Rng, r: (f64, f64)| if r.0 < r.1 { rng.random_range(r.0..=r.1) } else { r.0 };
        let sigma = draw(&mut self.rng, n.blur_sigma_px);
        if sigma > 0.0 {
            let mut blurred = Mat::default();
            imgproc::gaussian_blur_def(frame, &mut blurred, Size::new(0, 0), sigma).map_err(cv_err("GaussianBlur"))?;
            *frame = blurred;
        }
        let (alpha, beta) = (draw(&mut self.rng, n.contrast), draw(&mut self.rng, n.brightness));
        if self.noise.is_empty() {
            if alpha != 1.0 || beta != 0.0 {
                let mut out = Mat::default();
                frame.convert_to(&mut out, core::CV_8UC3, alpha, beta).map_err(cv_err("contrast"))?;
                *frame = out;
            }
            return Ok(());
        }
        let noise = &self.noise[self.rng.random_range(0..self.noise.len())];
        let mut wide = Mat::default();
        frame.convert_to(&mut wide, core::CV_16SC3, alpha, beta).map_err(cv_err("contrast"))?;
        let mut sum = Mat::default();
        core::add_def(&wide, noise, &mut sum).map_err(cv_err("noise add"))?;
        sum.convert_to(frame, core::CV_8UC3, 1.0, 0.0).map_err(cv_err("noise clip"))?;
        Ok(())
    }
}

/// Normalised image coordinates through the plumb-bob model (k1, k2, p1, p2, k3; missing
/// coefficients are zero, further ones ignored).
fn distort(coefficients: &[f64], x: f64, y: f64) -> (f64, f64) {
    let k = |i: usize| coefficients.get(i).copied().unwrap_or(0.0);
    let r2 = x * x + y * y;
    let radial = 1.0 + k(0) * r2 + k(1) * r2 * r2 + k(4) * r2 * r2 * r2;
    (x * radial + 2.0 * k(2) * x * y + k(3) * (r2 + 2.0 * x * x), y * radial + k(2) * (r2 + 2.0 * y * y) + 2.0 * k(3) * x * y)
}

/// The sheet at 24, 12, 6 and 3 px per cell (INTER_AREA reductions), largest first.
fn sheet_pyramid(marker: &DockMarker) -> Result<Vec<Mat>, RenderError> {
    let full = sheet_image(marker)?;
    let mut sheets = vec![full];
    for _ in 0..3 {
        let Some(last) = sheets.last() else { break };
        let mut half = Mat::default();
        let size = Size::new(last.cols() / 2, last.rows() / 2);
        imgproc::resize(last, &mut half, size, 0.0, 0.0, imgproc::INTER_AREA).map_err(cv_err("sheet pyramid"))?;
        sheets.push(half);
    }
    Ok(sheets)
}

/// The printed sheet: the ArUco drawing (one-cell black border) with its white quiet zone, RGB.
fn sheet_image(marker: &DockMarker) -> Result<Mat, RenderError> {
    let dictionary = aruco::get_predefined_dictionary_i32(opencv_dictionary(marker.dictionary)).map_err(cv_err("dictionary"))?;
    let cells = dictionary.marker_size() + 2;
    let side_px = cells * CELL_PX;
    let mut drawn = Mat::default();
    aruco::draw_marker(&dictionary, marker.id, side_px, &mut drawn, 1).map_err(cv_err("drawMarker"))?;
    let quiet_px = (marker.quiet_zone_m / marker.side_m * f64::from(side_px)).round() as i32;
    let mut bordered = Mat::default();
    core::copy_make_border(&drawn, &mut bordered, quiet_px, quiet_px, quiet_px, quiet_px, core::BORDER_CONSTANT, Scalar::all(255.0))
        .map_err(cv_err("quiet zone"))?;
    let mut rgb = Mat::default();
    imgproc::cvt_color_def(&bordered, &mut rgb, imgproc::COLOR_GRAY2RGB).map_err(cv_err("sheet colour"))?;
    Ok(rgb)
}

/// For every pixel of the frame, where it comes from in the ideal pinhole frame (through
/// `undistortPoints` with the calibration; the identity without distortion).
fn ideal_map(camera: &PinholeCamera) -> Result<Mat, RenderError> {
    let (w, h) = (camera.width, camera.height);
    let pixels: Vec<Point2f> = (0..h).flat_map(|v| (0..w).map(move |u| Point2f::new(u as f32, v as f32))).collect();
    let pixels = Mat::from_slice(&pixels).map_err(cv_err("pixel grid"))?;
    let ideal = if camera.distortion.coefficients.iter().any(|c| *c != 0.0) {
        let k = cv::camera_matrix(camera).map_err(cv_err("camera matrix"))?;
        let dist = cv::dist_coeffs(camera).map_err(cv_err("distortion"))?;
        let mut ideal = Mat::default();
        calib3d::undistort_points(&pixels, &mut ideal, &k, &dist, &Mat::default(), &k).map_err(cv_err("undistortPoints"))?;
        ideal
    } else {
        pixels.try_clone().map_err(cv_err("pixel grid"))?
    };
    let rows = i32::try_from(h).unwrap_or(i32::MAX);
    ideal.reshape(2, rows).and_then(|m| m.try_clone()).map_err(cv_err("distortion map"))
}

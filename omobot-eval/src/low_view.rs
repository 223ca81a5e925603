//! Synthetic low-viewpoint copies of a photo: the photo is taken to come from a camera at human
//! height aimed at a vertical person plane, and is re-rendered through that plane into a level
//! camera 0.15 m above the floor (the robot's) with the same intrinsics.
//!
//! # Geometry
//! Frames (all right-handed, metres):
//! - `L`, the level frame: origin on the floor directly below both cameras, x right, y **down**
//!   (towards the floor), z forward and horizontal. A point at height η above the floor has y = −η.
//! - `H`, the photo camera's optical frame (x right, y down, z along the optical axis): centre
//!   c_H = (0, −h, 0) in `L`, with h the camera height (drawn in 1.2–1.8 m), pitched down by
//!   θ = atan2(h − a, d) about x so that it looks at the point (0, −a, d) of the person plane,
//!   a being the aim height (0.3–1.0 m). x_H = R_HL·(p_L − c_H) with
//!   R_HL = [[1, 0, 0], [0, cos θ, −sin θ], [0, sin θ, cos θ]] (a positive θ looks down).
//! - `R`, the robot camera's optical frame: centre c_R = (0, −0.15, 0) in `L`, level (R_RL = I),
//!   so x_R = p_L − c_R.
//! - The person plane: z = d in `L` (d drawn in 1.5–4 m), vertical and perpendicular to both
//!   cameras' horizontal forward direction.
//!
//! Both cameras share the intrinsics K of the photo's size (from a horizontal field of view, square
//! pixels and the principal point at the centre, or from a calibration rescaled to the photo's size,
//! see [`LowViewIntrinsics`]); pixels have their origin at the centre of the top-left pixel, as in
//! `omobot_core`.
//!
//! For each robot pixel u_R: the ray K⁻¹·u_R from c_R meets the plane at p_L = c_R + d·K⁻¹·u_R
//! (the ray's z component is 1); p_L is projected into `H` and the photo is sampled there
//! bilinearly. Where the point lies outside the photo, or behind the photo camera, the output is
//! the grey 114 that Ultralytics' letterbox pads with ([`omobot_vision::PAD_VALUE`]); a tap half
//! outside the photo is blended with that grey, as in the project's letterbox.
//!
//! Boxes go the other way: points of each box's outline are back-projected from `H` onto the plane
//! and projected into `R`; the axis-aligned hull of the images is clipped to the frame. The map is
//! built from 3-D points, not from `omobot_core`'s homography code, so that a convention error in
//! one cannot cancel in the other; the tests check the two against each other.
//!
//! # What these views are not
//! A plane warp moves every pixel as if the whole scene lay on the person plane. A real camera
//! 0.15 m above the floor sees the floor at a grazing angle, furniture occluding the person, the
//! person's depth (a lying body is not a vertical plane) and parts of the room the photo never
//! showed (those are grey here). Plane points below the floor are still rendered from the photo
//! (which shows the floor in front of the person there). These copies test the viewpoint's
//! perspective and framing, not a real robot's images.

use image::{Rgb, RgbImage};
use nalgebra::{Matrix3, Point2, Vector3};
use omobot_core::{CameraError, PinholeCamera};
use omobot_vision::PAD_VALUE;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::dataset::LabelledBox;

/// Height of the robot's camera above the floor, metres (the Omobot paper).
pub const ROBOT_CAMERA_HEIGHT_M: f64 = 0.15;

/// Points sampled along each edge of a box (corners included) when mapping it.
const EDGE_SAMPLES: usize = 16;

/// A ray or point closer than this to a camera's image plane (in metres of depth) is "behind" it.
const MIN_DEPTH_M: f64 = 1e-9;

/// A bad low-view configuration or geometry.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LowViewConfigError {
    /// A drawing range is empty, reversed or not finite.
    #[error("{name} range [{min}, {max}] must be finite with 0 < min ≤ max")]
    BadRange {
        /// Which range.
        name: &'static str,
        /// Lower bound.
        min: f64,
        /// Upper bound.
        max: f64,
    },
    /// A single value is out of its domain.
    #[error("{name} = {value} is out of range ({expected})")]
    BadValue {
        /// Which value.
        name: &'static str,
        /// The value given.
        value: f64,
        /// What is allowed.
        expected: &'static str,
    },
}

/// The distributions the per-image geometry is drawn from, and when a mapped box is kept.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowViewConfig {
    /// Height of the robot's (output) camera, metres.
    pub robot_camera_height_m: f64,
    /// Photo camera height (min, max), metres; drawn uniformly.
    pub camera_height_m: (f64, f64),
    /// Height of the aim point on the person plane (min, max), metres; drawn uniformly.
    pub aim_height_m: (f64, f64),
    /// Horizontal distance of the person plane (min, max), metres; drawn uniformly.
    pub plane_distance_m: (f64, f64),
    /// A mapped box is dropped when less than this share of its area is inside the robot's frame.
    pub min_visible_fraction: f64,
    /// A mapped box is dropped when its visible part is narrower or shorter than this, pixels.
    pub min_box_side_px: f64,
}

impl Default for LowViewConfig {
    fn default() -> Self {
        Self {
            robot_camera_height_m: ROBOT_CAMERA_HEIGHT_M,
            camera_height_m: (1.2, 1.8),
            aim_height_m: (0.3, 1.0),
            plane_distance_m: (1.5, 4.0),
            min_visible_fraction: 0.25,
            min_box_side_px: 2.0,
        }
    }
}

fn check_range(name: &'static str, (min, max): (f64, f64)) -> Result<(), LowViewConfigError> {
    if min.is_finite() && max.is_finite() && min > 0.0 && min <= max {
        Ok(())
    } else {
        Err(LowViewConfigError::BadRange { name, min, max })
    }
}

impl LowViewConfig {
    /// Checks that the ranges are finite and positive and the box thresholds sensible.
    pub fn validate(&self) -> Result<(), LowViewConfigError> {
        if !(self.robot_camera_height_m.is_finite() && self.robot_camera_height_m > 0.0) {
            return Err(LowViewConfigError::BadValue {
                name: "robot camera height (m)",
                value: self.robot_camera_height_m,
                expected: "finite and > 0",
            });
        }
        check_range("camera height (m)", self.camera_height_m)?;
        check_range("aim height (m)", self.aim_height_m)?;
        check_range("plane distance (m)", self.plane_distance_m)?;
        if !(0.0..=1.0).contains(&self.min_visible_fraction) {
            return Err(LowViewConfigError::BadValue {
                name: "minimal visible fraction",
                value: self.min_visible_fraction,
                expected: "0 ≤ f ≤ 1",
            });
        }
        if !(self.min_box_side_px.is_finite() && self.min_box_side_px >= 0.0) {
            return Err(LowViewConfigError::BadValue {
                name: "minimal box side (px)",
                value: self.min_box_side_px,
                expected: "finite and ≥ 0",
            });
        }
        Ok(())
    }

    /// The geometry of one image, drawn from a ChaCha8 generator keyed by `seed` on the stream
    /// FNV-1a(`image_name`): it depends only on the seed and the image's (relative) name, never on
    /// the order images are listed or processed in. Draw order: camera height, aim height, distance.
    ///
    /// ```
    /// use omobot_eval::LowViewConfig;
    /// let cfg = LowViewConfig::default();
    /// let a = cfg.draw(42, "images/train/fall001.jpg").unwrap();
    /// assert_eq!(a, cfg.draw(42, "images/train/fall001.jpg").unwrap());
    /// assert_ne!(a, cfg.draw(43, "images/train/fall001.jpg").unwrap());
    /// assert!((1.2..=1.8).contains(&a.camera_height_m));
    /// ```
    pub fn draw(&self, seed: u64, image_name: &str) -> Result<LowViewGeometry, LowViewConfigError> {
        self.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(omobot_core::fnv1a_64(image_name.as_bytes()));
        let mut uniform = |(min, max): (f64, f64)| rng.random_range(min..=max);
        let camera_height_m = uniform(self.camera_height_m);
        let aim_height_m = uniform(self.aim_height_m);
        let plane_distance_m = uniform(self.plane_distance_m);
        Ok(LowViewGeometry { camera_height_m, aim_height_m, plane_distance_m, robot_camera_height_m: self.robot_camera_height_m })
    }
}

/// The intrinsics shared by the photo camera and the robot camera.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum LowViewIntrinsics {
    /// Square pixels, principal point at the centre, this horizontal field of view (radians).
    Hfov {
        /// Horizontal field of view, radians.
        hfov_rad: f64,
    },
    /// A calibration (ROS camera_info), rescaled to each image's size.
    Calibration(PinholeCamera),
}

impl Default for LowViewIntrinsics {
    fn default() -> Self {
        Self::Hfov { hfov_rad: omobot_core::OMOBOT_CAMERA_HFOV_RAD }
    }
}

impl LowViewIntrinsics {
    /// The camera for an image of `width`×`height`.
    ///
    /// ```
    /// use omobot_eval::LowViewIntrinsics;
    /// let cam = LowViewIntrinsics::Hfov { hfov_rad: 1.0 }.camera_for(640, 480).unwrap();
    /// assert!((cam.hfov_rad() - 1.0).abs() < 1e-12);
    /// assert_eq!(cam.cx, 319.5);
    /// ```
    pub fn camera_for(&self, width: u32, height: u32) -> Result<PinholeCamera, CameraError> {
        match self {
            Self::Hfov { hfov_rad } => PinholeCamera::from_hfov(*hfov_rad, width, height),
            Self::Calibration(c) => omobot_core::camera_for_image(Some(c), width, height),
        }
    }
}

/// The drawn geometry of one image (see the module doc for the frames).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LowViewGeometry {
    /// Height of the photo camera above the floor, metres.
    pub camera_height_m: f64,
    /// Height of the point the photo camera is aimed at on the person plane, metres.
    pub aim_height_m: f64,
    /// Horizontal distance from the cameras to the person plane, metres.
    pub plane_distance_m: f64,
    /// Height of the robot camera above the floor, metres.
    pub robot_camera_height_m: f64,
}

impl LowViewGeometry {
    /// Checks that the heights and the distance are finite and positive.
    pub fn validate(&self) -> Result<(), LowViewConfigError> {
        for (name, value) in [
            ("camera height (m)", self.camera_height_m),
            ("aim height (m)", self.aim_height_m),
            ("plane distance (m)", self.plane_distance_m),
            ("robot camera height (m)", self.robot_camera_height_m),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(LowViewConfigError::BadValue { name, value, expected: "finite and > 0" });
            }
        }
        Ok(())
    }

    /// The photo camera's downward pitch θ = atan2(h − a, d), radians.
    ///
    /// ```
    /// use omobot_eval::LowViewGeometry;
    /// let g = LowViewGeometry { camera_height_m: 1.5, aim_height_m: 0.5, plane_distance_m: 1.0, robot_camera_height_m: 0.15 };
    /// assert!((g.pitch_rad() - std::f64::consts::FRAC_PI_4).abs() < 1e-12);
    /// ```
    pub fn pitch_rad(&self) -> f64 {
        (self.camera_height_m - self.aim_height_m).atan2(self.plane_distance_m)
    }

    /// R_HL: level-frame vectors → photo-camera-frame vectors.
    fn r_h_l(&self) -> Matrix3<f64> {
        let (s, c) = self.pitch_rad().sin_cos();
        Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
    }

    /// The photo camera's centre c_H in the level frame.
    pub fn photo_centre_l(&self) -> Vector3<f64> {
        Vector3::new(0.0, -self.camera_height_m, 0.0)
    }

    /// The robot camera's centre c_R in the level frame.
    pub fn robot_centre_l(&self) -> Vector3<f64> {
        Vector3::new(0.0, -self.robot_camera_height_m, 0.0)
    }

    /// Where the ray of robot pixel `u_r` meets the person plane, in the level frame.
    pub fn robot_pixel_to_plane(&self, camera: &PinholeCamera, u_r: &Point2<f64>) -> Vector3<f64> {
        let ray_r = Vector3::new((u_r.x - camera.cx) / camera.fx, (u_r.y - camera.cy) / camera.fy, 1.0);
        // The robot camera is level (R_RL = I), so the ray's z is already the level frame's.
        self.robot_centre_l() + ray_r * self.plane_distance_m
    }

    /// Where the ray of photo pixel `u_h` meets the person plane, in the level frame; `None` if
    /// the ray never reaches it (it points away from the plane).
    pub fn photo_pixel_to_plane(&self, camera: &PinholeCamera, u_h: &Point2<f64>) -> Option<Vector3<f64>> {
        self.maps().photo_pixel_to_plane(camera, u_h)
    }

    /// Projects a level-frame point into the photo; `None` if it is behind the photo camera.
    pub fn project_to_photo(&self, camera: &PinholeCamera, p_l: &Vector3<f64>) -> Option<Point2<f64>> {
        self.maps().project_to_photo(camera, p_l)
    }

    /// Projects a level-frame point into the robot camera; `None` if it is behind it.
    pub fn project_to_robot(&self, camera: &PinholeCamera, p_l: &Vector3<f64>) -> Option<Point2<f64>> {
        project(camera, &(p_l - self.robot_centre_l()))
    }

    /// The photo pixel a robot pixel shows (through the person plane); `None` if that plane point
    /// is behind the photo camera.
    pub fn robot_to_photo(&self, camera: &PinholeCamera, u_r: &Point2<f64>) -> Option<Point2<f64>> {
        self.maps().robot_to_photo(camera, u_r)
    }

    /// The robot pixel where a photo pixel lands (through the person plane); `None` if its ray
    /// misses the plane.
    pub fn photo_to_robot(&self, camera: &PinholeCamera, u_h: &Point2<f64>) -> Option<Point2<f64>> {
        self.maps().photo_to_robot(camera, u_h)
    }

    /// The pixel maps with the pitch rotation computed once (for per-pixel and per-box loops).
    fn maps(&self) -> PlaneMaps<'_> {
        let r_h_l = self.r_h_l();
        PlaneMaps { geometry: self, r_h_l, r_l_h: r_h_l.transpose() }
    }
}

/// The maps of one [`LowViewGeometry`] with its rotations R_HL and R_LH = R_HLᵀ precomputed.
struct PlaneMaps<'a> {
    geometry: &'a LowViewGeometry,
    r_h_l: Matrix3<f64>,
    r_l_h: Matrix3<f64>,
}

impl PlaneMaps<'_> {
    fn photo_pixel_to_plane(&self, camera: &PinholeCamera, u_h: &Point2<f64>) -> Option<Vector3<f64>> {
        let ray_h = Vector3::new((u_h.x - camera.cx) / camera.fx, (u_h.y - camera.cy) / camera.fy, 1.0);
        let ray_l = self.r_l_h * ray_h;
        if ray_l.z <= MIN_DEPTH_M {
            return None;
        }
        // c_H has z = 0, so the plane z = d is reached at t = d / ray_z.
        Some(self.geometry.photo_centre_l() + ray_l * (self.geometry.plane_distance_m / ray_l.z))
    }

    fn project_to_photo(&self, camera: &PinholeCamera, p_l: &Vector3<f64>) -> Option<Point2<f64>> {
        project(camera, &(self.r_h_l * (p_l - self.geometry.photo_centre_l())))
    }

    fn robot_to_photo(&self, camera: &PinholeCamera, u_r: &Point2<f64>) -> Option<Point2<f64>> {
        self.project_to_photo(camera, &self.geometry.robot_pixel_to_plane(camera, u_r))
    }

    fn photo_to_robot(&self, camera: &PinholeCamera, u_h: &Point2<f64>) -> Option<Point2<f64>> {
        self.geometry.project_to_robot(camera, &self.photo_pixel_to_plane(camera, u_h)?)
    }
}

fn project(camera: &PinholeCamera, x_cam: &Vector3<f64>) -> Option<Point2<f64>> {
    (x_cam.z > MIN_DEPTH_M).then(|| Point2::new(camera.cx + camera.fx * x_cam.x / x_cam.z, camera.cy + camera.fy * x_cam.y / x_cam.z))
}

/// Bilinear sample at photo pixel (x, y); taps outside the photo count as [`PAD_VALUE`].
fn sample_padded(photo: &RgbImage, x: f64, y: f64) -> Rgb<u8> {
    let (w, h) = (i64::from(photo.width()), i64::from(photo.height()));
    if !(x > -1.0 && y > -1.0 && x < w as f64 && y < h as f64) {
        return Rgb([PAD_VALUE; 3]);
    }
    let (x0, y0) = (x.floor() as i64, y.floor() as i64);
    let (fx, fy) = (x - x0 as f64, y - y0 as f64);
    let raw = photo.as_raw();
    let tap = |xx: i64, yy: i64, ch: usize| -> f64 {
        if xx >= 0 && yy >= 0 && xx < w && yy < h { f64::from(raw[((yy * w + xx) * 3) as usize + ch]) } else { f64::from(PAD_VALUE) }
    };
    let mut out = [0u8; 3];
    for (ch, o) in out.iter_mut().enumerate() {
        let top = tap(x0, y0, ch) * (1.0 - fx) + tap(x0 + 1, y0, ch) * fx;
        let bottom = tap(x0, y0 + 1, ch) * (1.0 - fx) + tap(x0 + 1, y0 + 1, ch) * fx;
        *o = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
    }
    Rgb(out)
}

/// The camera does not have the photo's size.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("camera is {camera_width}x{camera_height} px but the photo is {photo_width}x{photo_height} px")]
pub struct CameraSizeMismatch {
    /// Camera image width, pixels.
    pub camera_width: u32,
    /// Camera image height, pixels.
    pub camera_height: u32,
    /// Photo width, pixels.
    pub photo_width: u32,
    /// Photo height, pixels.
    pub photo_height: u32,
}

/// Renders the robot camera's view of the photo's person plane: same size and intrinsics as the
/// photo; pixels that see beyond the photo are grey [`PAD_VALUE`].
pub fn render_low_view(photo: &RgbImage, camera: &PinholeCamera, geometry: &LowViewGeometry) -> Result<RgbImage, CameraSizeMismatch> {
    if (camera.width, camera.height) != photo.dimensions() {
        return Err(CameraSizeMismatch {
            camera_width: camera.width,
            camera_height: camera.height,
            photo_width: photo.width(),
            photo_height: photo.height(),
        });
    }
    let maps = geometry.maps();
    Ok(RgbImage::from_fn(photo.width(), photo.height(), |x, y| {
        match maps.robot_to_photo(camera, &Point2::new(f64::from(x), f64::from(y))) {
            Some(q) => sample_padded(photo, q.x, q.y),
            None => Rgb([PAD_VALUE; 3]),
        }
    }))
}

/// What became of one box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BoxOutcome {
    /// The box in the robot's frame, clipped to it.
    Kept(LabelledBox),
    /// Part of the box's outline does not reach the person plane.
    OffPlane,
    /// Too little of the box is inside the robot's frame (`visible_fraction` of its area).
    OutOfFrame {
        /// Share of the mapped box's area inside the frame.
        visible_fraction: f64,
    },
}

/// Maps a photo box into the robot's frame: 16 points along each edge go through
/// the plane, their axis-aligned hull is clipped to the frame, and the box is dropped when less
/// than `config.min_visible_fraction` of it, or a side under `config.min_box_side_px`, remains.
///
/// YOLO's normalised boxes measure from the image's outer edge (0…width); pixel centres sit half a
/// pixel inside, so the outline is shifted by −0.5 px before mapping and +0.5 px after.
pub fn map_box(labelled: &LabelledBox, camera: &PinholeCamera, geometry: &LowViewGeometry, config: &LowViewConfig) -> BoxOutcome {
    let (w, h) = (f64::from(camera.width), f64::from(camera.height));
    let x1 = f64::from(labelled.cx - labelled.w / 2.0) * w - 0.5;
    let x2 = f64::from(labelled.cx + labelled.w / 2.0) * w - 0.5;
    let y1 = f64::from(labelled.cy - labelled.h / 2.0) * h - 0.5;
    let y2 = f64::from(labelled.cy + labelled.h / 2.0) * h - 0.5;
    let maps = geometry.maps();
    let (mut lo, mut hi) = (Point2::new(f64::INFINITY, f64::INFINITY), Point2::new(f64::NEG_INFINITY, f64::NEG_INFINITY));
    for i in 0..EDGE_SAMPLES {
        let s = i as f64 / (EDGE_SAMPLES - 1) as f64;
        let (xs, ys) = (x1 + s * (x2 - x1), y1 + s * (y2 - y1));
        for p in [Point2::new(xs, y1), Point2::new(xs, y2), Point2::new(x1, ys), Point2::new(x2, ys)] {
            let Some(q) = maps.photo_to_robot(camera, &p) else {
                return BoxOutcome::OffPlane;
            };
            lo = Point2::new(lo.x.min(q.x + 0.5), lo.y.min(q.y + 0.5));
            hi = Point2::new(hi.x.max(q.x + 0.5), hi.y.max(q.y + 0.5));
        }
    }
    let area = (hi.x - lo.x) * (hi.y - lo.y);
    let (cx1, cy1, cx2, cy2) = (lo.x.clamp(0.0, w), lo.y.clamp(0.0, h), hi.x.clamp(0.0, w), hi.y.clamp(0.0, h));
    let (vw, vh) = (cx2 - cx1, cy2 - cy1);
    let visible_fraction = if area > 0.0 { (vw * vh / area).clamp(0.0, 1.0) } else { 0.0 };
    if !(visible_fraction.is_finite() && visible_fraction >= config.min_visible_fraction)
        || vw < config.min_box_side_px.max(f64::MIN_POSITIVE)
        || vh < config.min_box_side_px.max(f64::MIN_POSITIVE)
    {
        return BoxOutcome::OutOfFrame { visible_fraction };
    }
    BoxOutcome::Kept(LabelledBox {
        class_id: labelled.class_id,
        cx: ((cx1 + cx2) / 2.0 / w) as f32,
        cy: ((cy1 + cy2) / 2.0 / h) as f32,
        w: (vw / w) as f32,
        h: (vh / h) as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn geometry() -> LowViewGeometry {
        LowViewGeometry { camera_height_m: 1.6, aim_height_m: 0.7, plane_distance_m: 2.5, robot_camera_height_m: 0.15 }
    }

    #[test]
    fn aim_point_is_the_photo_centre_and_round_trips() {
        let cam = PinholeCamera::from_hfov(1.0352, 640, 480).unwrap();
        let g = geometry();
        let aim_l = Vector3::new(0.0, -g.aim_height_m, g.plane_distance_m);
        let c = g.project_to_photo(&cam, &aim_l).unwrap();
        assert_relative_eq!(c.x, cam.cx, epsilon = 1e-9);
        assert_relative_eq!(c.y, cam.cy, epsilon = 1e-9);
        for (u, v) in [(0.0, 0.0), (639.0, 479.0), (100.0, 300.0)] {
            let p = Point2::new(u, v);
            let back = g.photo_to_robot(&cam, &g.robot_to_photo(&cam, &p).unwrap()).unwrap();
            assert!((back - p).norm() < 1e-9);
        }
    }

    #[test]
    fn draws_stay_in_range_and_config_is_checked() {
        let cfg = LowViewConfig::default();
        for i in 0..200 {
            let g = cfg.draw(7, &format!("img{i}.jpg")).unwrap();
            assert!((1.2..=1.8).contains(&g.camera_height_m));
            assert!((0.3..=1.0).contains(&g.aim_height_m));
            assert!((1.5..=4.0).contains(&g.plane_distance_m));
        }
        let bad = LowViewConfig { plane_distance_m: (4.0, 1.5), ..cfg };
        assert!(matches!(bad.draw(1, "x"), Err(LowViewConfigError::BadRange { .. })));
        let bad = LowViewConfig { aim_height_m: (f64::NAN, 1.0), ..cfg };
        assert!(bad.validate().is_err());
        let bad = LowViewConfig { min_visible_fraction: 1.5, ..cfg };
        assert!(bad.validate().is_err());
    }

    #[test]
    fn padding_blends_at_the_border_only() {
        let photo = RgbImage::from_pixel(4, 4, Rgb([200, 10, 0]));
        assert_eq!(sample_padded(&photo, 1.5, 2.0), Rgb([200, 10, 0]));
        assert_eq!(sample_padded(&photo, -3.0, 2.0), Rgb([PAD_VALUE; 3]));
        assert_eq!(sample_padded(&photo, f64::NAN, 2.0), Rgb([PAD_VALUE; 3]));
        // Half a pixel outside the last column: half photo, half pad.
        let half = sample_padded(&photo, 3.5, 1.0);
        assert_eq!(half.0[0], ((200.0 + 114.0) / 2.0f64).round() as u8);
    }

    #[test]
    fn a_box_out_of_the_robots_frame_is_dropped() {
        let cam = PinholeCamera::from_hfov(1.0352, 640, 480).unwrap();
        let g = LowViewGeometry { camera_height_m: 1.8, aim_height_m: 1.0, plane_distance_m: 1.5, robot_camera_height_m: 0.15 };
        let cfg = LowViewConfig::default();
        // The top strip of the photo is high on the plane: far above the robot's frame.
        let top = LabelledBox { class_id: 1, cx: 0.5, cy: 0.05, w: 0.2, h: 0.1 };
        assert!(matches!(map_box(&top, &cam, &g, &cfg), BoxOutcome::OutOfFrame { .. }));
        // The bottom of the photo lands in the robot's frame.
        let bottom = LabelledBox { class_id: 0, cx: 0.5, cy: 0.9, w: 0.4, h: 0.2 };
        let BoxOutcome::Kept(b) = map_box(&bottom, &cam, &g, &cfg) else { panic!("bottom box was dropped") };
        assert_eq!(b.class_id, 0);
        assert!(b.w > 0.0 && b.h > 0.0 && b.cy - b.h / 2.0 >= 0.0 && b.cy + b.h / 2.0 <= 1.0 + 1e-6);
    }
}

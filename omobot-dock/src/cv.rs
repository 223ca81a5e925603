//! Conversions between the workspace's types and OpenCV's: camera matrices, RGB frames and poses.

use image::RgbImage;
use nalgebra::{Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};
use omobot_core::PinholeCamera;
use opencv::boxed_ref::BoxedRef;
use opencv::core::{Mat, Vec3b};
use opencv::prelude::*;

/// The intrinsic matrix K as a 3×3 `CV_64F` `Mat`.
pub(crate) fn camera_matrix(camera: &PinholeCamera) -> opencv::Result<Mat> {
    Mat::from_slice_2d(&[[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]])
}

/// The distortion coefficients as a 1×n `CV_64F` `Mat` (empty: no distortion).
pub(crate) fn dist_coeffs(camera: &PinholeCamera) -> opencv::Result<Mat> {
    if camera.distortion.coefficients.is_empty() {
        return Ok(Mat::default());
    }
    Mat::from_slice(&camera.distortion.coefficients)?.try_clone()
}

/// An RGB image as an 8-bit three-channel `Mat` over its pixels (no copy; still RGB order).
pub(crate) fn rgb_view(image: &RgbImage) -> opencv::Result<BoxedRef<'_, Mat>> {
    let (w, h) = image.dimensions();
    let rows = i32::try_from(h).unwrap_or(i32::MAX);
    let cols = i32::try_from(w).unwrap_or(i32::MAX);
    Mat::new_rows_cols_with_bytes::<Vec3b>(rows, cols, image.as_raw())
}

/// An RGB image as an owned 8-bit three-channel `Mat` (a copy, to draw into; still RGB order).
pub(crate) fn rgb_mat(image: &RgbImage) -> opencv::Result<Mat> {
    rgb_view(image)?.try_clone()
}

/// An 8-bit three-channel `Mat` as an RGB image (channel order kept); `None` if it is not one.
pub(crate) fn mat_rgb(mat: &Mat) -> opencv::Result<Option<RgbImage>> {
    let (w, h) = (u32::try_from(mat.cols()).unwrap_or(0), u32::try_from(mat.rows()).unwrap_or(0));
    let bytes = if mat.is_continuous() { mat.data_bytes()?.to_vec() } else { mat.try_clone()?.data_bytes()?.to_vec() };
    Ok(RgbImage::from_raw(w, h, bytes))
}

/// A pose from OpenCV's Rodrigues rotation vector and translation (3×1 `CV_64F` each).
pub(crate) fn isometry_from_rt(rvec: &Mat, tvec: &Mat) -> opencv::Result<Isometry3<f64>> {
    let r = Vector3::new(*rvec.at::<f64>(0)?, *rvec.at::<f64>(1)?, *rvec.at::<f64>(2)?);
    let t = Translation3::new(*tvec.at::<f64>(0)?, *tvec.at::<f64>(1)?, *tvec.at::<f64>(2)?);
    Ok(Isometry3::from_parts(t, UnitQuaternion::from_rotation_matrix(&Rotation3::from_scaled_axis(r))))
}

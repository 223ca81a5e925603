//! OpenCV's `VideoCapture` as a frame source (V4L2 camera, video file, RTSP/HTTP stream) and
//! `VideoWriter` as the annotated-video output (MJPG in `.avi`, which Debian's OpenCV always
//! writes). Frames cross as BGR `Mat`s converted to and from `image::RgbImage`.

use std::path::{Path, PathBuf};

use image::RgbImage;
use opencv::core::{Mat, Size, Vec3b};
use opencv::prelude::*;
use opencv::{imgproc, videoio};

use crate::error::StreamError;
use crate::source::{FrameSource, SourceFrame, SourceRead, SourceSpec, check_frame_size};

/// The frame rate assumed for a file that does not say its own.
const DEFAULT_FILE_FPS: f64 = 25.0;

/// An OpenCV `VideoCapture`.
pub struct CvSource {
    capture: videoio::VideoCapture,
    name: String,
    live: bool,
    fps: Option<f64>,
    frames: u64,
    mat: Mat,
}

impl CvSource {
    /// Opens a device, file or URL (an image folder is not an OpenCV source).
    pub fn open(spec: &SourceSpec) -> Result<Self, StreamError> {
        let name = spec.to_string();
        let open_err = |cause: Option<Box<dyn std::error::Error + Send + Sync>>| StreamError::Open { source_name: name.clone(), cause };
        let capture = match spec {
            SourceSpec::Device(n) => {
                let index = i32::try_from(*n).map_err(|e| open_err(Some(Box::new(e))))?;
                // OpenCV logs to stderr when a V4L2 device is missing; look first.
                if !Path::new(&name).exists() {
                    return Err(open_err(Some(Box::new(std::io::Error::new(std::io::ErrorKind::NotFound, "no such device")))));
                }
                videoio::VideoCapture::new(index, videoio::CAP_V4L2)
            }
            SourceSpec::File(path) => {
                if !path.is_file() {
                    return Err(open_err(Some(Box::new(std::io::Error::new(std::io::ErrorKind::NotFound, "no such file")))));
                }
                videoio::VideoCapture::from_file(path.as_os_str(), videoio::CAP_ANY)
            }
            SourceSpec::Url(url) => videoio::VideoCapture::from_file(url, videoio::CAP_ANY),
            SourceSpec::Folder { .. } => return Err(StreamError::InvalidConfig("an image folder is not an OpenCV source".into())),
        }
        .map_err(|e| open_err(Some(Box::new(e))))?;
        if !capture.is_opened().map_err(|e| open_err(Some(Box::new(e))))? {
            return Err(open_err(None));
        }
        let fps = capture.get(videoio::CAP_PROP_FPS).ok().filter(|f| f.is_finite() && *f > 0.0);
        let live = !matches!(spec, SourceSpec::File(_));
        Ok(Self { capture, name, live, fps, frames: 0, mat: Mat::default() })
    }
}

impl FrameSource for CvSource {
    fn read(&mut self) -> Result<SourceRead, StreamError> {
        let got =
            self.capture.read(&mut self.mat).map_err(|e| StreamError::Lost { source_name: self.name.clone(), cause: Some(Box::new(e)) })?;
        if !got || self.mat.empty() {
            return if self.live { Err(StreamError::Lost { source_name: self.name.clone(), cause: None }) } else { Ok(SourceRead::End) };
        }
        let image = bgr_to_rgb(&self.mat)?;
        let media_time_s = (!self.live).then(|| self.frames as f64 / self.fps.unwrap_or(DEFAULT_FILE_FPS));
        self.frames += 1;
        Ok(SourceRead::Frame(SourceFrame { image, media_time_s }))
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }
}

/// An 8-bit BGR (or grey) `Mat` as an RGB image.
pub fn bgr_to_rgb(mat: &Mat) -> Result<RgbImage, StreamError> {
    let (w, h) = (u32::try_from(mat.cols()).unwrap_or(0), u32::try_from(mat.rows()).unwrap_or(0));
    check_frame_size(w, h)?;
    let mut rgb = Mat::default();
    let code = if mat.channels() == 1 { imgproc::COLOR_GRAY2RGB } else { imgproc::COLOR_BGR2RGB };
    imgproc::cvt_color_def(mat, &mut rgb, code)?;
    let bytes = rgb.data_bytes()?.to_vec();
    RgbImage::from_raw(w, h, bytes).ok_or(StreamError::FrameSize { width: w, height: h })
}

/// An RGB image as an 8-bit BGR `Mat`.
pub fn rgb_to_bgr(image: &RgbImage) -> Result<Mat, StreamError> {
    let (w, h) = image.dimensions();
    let rows = i32::try_from(h).map_err(|_| StreamError::FrameSize { width: w, height: h })?;
    let cols = i32::try_from(w).map_err(|_| StreamError::FrameSize { width: w, height: h })?;
    let rgb = Mat::new_rows_cols_with_bytes::<Vec3b>(rows, cols, image.as_raw())?;
    let mut bgr = Mat::default();
    imgproc::cvt_color_def(&rgb, &mut bgr, imgproc::COLOR_RGB2BGR)?;
    Ok(bgr)
}

/// A video file written frame by frame through OpenCV's `VideoWriter` (MJPG; the size is the
/// first frame's, later frames of another size are refused).
pub struct VideoFile {
    path: PathBuf,
    fps: f64,
    writer: Option<(videoio::VideoWriter, (u32, u32))>,
}

impl VideoFile {
    /// A video at `path` (`.avi` is safe with Debian's OpenCV) at `fps`; opened at the first frame.
    pub fn create(path: &Path, fps: f64) -> Result<Self, StreamError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(StreamError::InvalidConfig(format!("video fps must be positive, not {fps}")));
        }
        Ok(Self { path: path.to_path_buf(), fps, writer: None })
    }

    /// Appends a frame.
    pub fn write(&mut self, image: &RgbImage) -> Result<(), StreamError> {
        let err = |cause: Option<Box<dyn std::error::Error + Send + Sync>>| StreamError::VideoWrite { path: self.path.clone(), cause };
        if self.writer.is_none() {
            let (w, h) = image.dimensions();
            let size = Size::new(i32::try_from(w).unwrap_or(i32::MAX), i32::try_from(h).unwrap_or(i32::MAX));
            let fourcc = videoio::VideoWriter::fourcc('M', 'J', 'P', 'G').map_err(|e| err(Some(Box::new(e))))?;
            let writer =
                videoio::VideoWriter::new(self.path.as_os_str(), fourcc, self.fps, size, true).map_err(|e| err(Some(Box::new(e))))?;
            if !writer.is_opened().map_err(|e| err(Some(Box::new(e))))? {
                return Err(err(None));
            }
            self.writer = Some((writer, (w, h)));
        }
        let Some((writer, size)) = self.writer.as_mut() else { return Err(err(None)) };
        if image.dimensions() != *size {
            return Err(StreamError::FrameSize { width: image.width(), height: image.height() });
        }
        let bgr = rgb_to_bgr(image)?;
        writer.write(&bgr).map_err(|e| StreamError::VideoWrite { path: self.path.clone(), cause: Some(Box::new(e)) })
    }

    /// Finishes the file (also done on drop).
    pub fn finish(mut self) -> Result<(), StreamError> {
        if let Some((mut writer, _)) = self.writer.take() {
            writer.release().map_err(|e| StreamError::VideoWrite { path: self.path.clone(), cause: Some(Box::new(e)) })?;
        }
        Ok(())
    }
}

//! Loading images from disk into RGB8 buffers with errors that name the file.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::error::{DecodeError, VisionError};

/// Reads and decodes an image file (JPEG or PNG, format guessed from content) to RGB8.
///
/// Zero-byte, non-image, corrupt and truncated files are errors naming the path: the JPEG decoder
/// is strict, and a JPEG whose entropy-coded data stops before the end-of-image marker is refused
/// rather than returned half grey.
pub fn load_rgb(path: &Path) -> Result<RgbImage, VisionError> {
    let bytes = std::fs::read(path).map_err(|source| VisionError::ImageRead { path: path.to_path_buf(), source })?;
    decode_rgb(&bytes).map_err(|source| VisionError::ImageDecode { path: path.to_path_buf(), source })
}

/// Whether a file name has an extension this crate decodes (jpg, jpeg, png; any case).
pub fn is_image_file(path: &Path) -> bool {
    path.extension().and_then(|e| e.to_str()).is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "jpg" | "jpeg" | "png"))
}

/// Every decodable image file under `dir`, recursively, sorted.
pub fn image_files(dir: &Path) -> std::io::Result<Vec<PathBuf>> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for entry in std::fs::read_dir(&d)? {
            let path = entry?.path();
            if path.is_dir() {
                stack.push(path);
            } else if is_image_file(&path) {
                out.push(path);
            }
        }
    }
    out.sort();
    Ok(out)
}

/// The largest image file decoded, bytes.
pub const MAX_IMAGE_BYTES: usize = 64 << 20;

/// The largest image decoded, pixels (width × height; 8192 × 8192).
pub const MAX_IMAGE_PIXELS: u64 = 8192 * 8192;

/// Decodes an in-memory image to RGB8, within [`MAX_IMAGE_BYTES`] and [`MAX_IMAGE_PIXELS`].
pub fn decode_rgb(bytes: &[u8]) -> Result<RgbImage, DecodeError> {
    if bytes.is_empty() {
        return Err(DecodeError::Empty);
    }
    if bytes.len() > MAX_IMAGE_BYTES {
        return Err(DecodeError::TooLarge { bytes: bytes.len(), max: MAX_IMAGE_BYTES });
    }
    let format = image::guess_format(bytes).map_err(|_| DecodeError::UnknownFormat)?;
    if format == image::ImageFormat::Jpeg && !jpeg_has_end_marker(bytes) {
        return Err(DecodeError::TruncatedJpeg);
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    let side = 8192;
    limits.max_image_width = Some(side);
    limits.max_image_height = Some(side);
    limits.max_alloc = Some(MAX_IMAGE_PIXELS * 4);
    reader.limits(limits);
    let img = reader.decode()?;
    if img.width() == 0 || img.height() == 0 {
        return Err(DecodeError::ZeroSize);
    }
    Ok(img.to_rgb8())
}

/// True when the JPEG stream contains an EOI marker (FF D9) near its end. Some encoders append
/// metadata after EOI, so the last 64 KiB are searched rather than only the final two bytes.
fn jpeg_has_end_marker(bytes: &[u8]) -> bool {
    let tail = &bytes[bytes.len().saturating_sub(65_536)..];
    tail.windows(2).any(|w| w == [0xFF, 0xD9])
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn tiny_jpeg() -> Vec<u8> {
        let img = RgbImage::from_fn(32, 24, |x, y| image::Rgb([(x * 8) as u8, (y * 10) as u8, 128]));
        let mut out = std::io::Cursor::new(Vec::new());
        img.write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
        out.into_inner()
    }

    #[test]
    fn decodes_a_valid_jpeg() {
        let img = decode_rgb(&tiny_jpeg()).unwrap();
        assert_eq!(img.dimensions(), (32, 24));
    }

    #[test]
    fn refuses_empty_garbage_and_truncated() {
        assert!(matches!(decode_rgb(&[]), Err(DecodeError::Empty)));
        assert!(matches!(decode_rgb(b"hello, world, not an image"), Err(DecodeError::UnknownFormat)));
        let jpeg = tiny_jpeg();
        for cut in [3, 20, jpeg.len() / 2, jpeg.len() - 2] {
            assert!(decode_rgb(&jpeg[..cut]).is_err(), "truncated at {cut} was accepted");
        }
    }

    #[test]
    fn oversized_images_are_refused_with_the_bound() {
        // A PNG header claiming 100 000 × 100 000 pixels: refused before any allocation.
        let mut png = Vec::new();
        image::RgbImage::new(1, 1).write_to(&mut std::io::Cursor::new(&mut png), image::ImageFormat::Png).unwrap();
        png[16..20].copy_from_slice(&100_000u32.to_be_bytes());
        png[20..24].copy_from_slice(&100_000u32.to_be_bytes());
        assert!(decode_rgb(&png).is_err());
        let huge = vec![0u8; MAX_IMAGE_BYTES + 1];
        assert!(matches!(decode_rgb(&huge), Err(DecodeError::TooLarge { .. })));
    }

    #[test]
    fn missing_file_names_the_path() {
        let err = load_rgb(Path::new("/nonexistent/x.jpg")).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/x.jpg"));
    }

    proptest! {
        #[test]
        fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048)) {
            let _ = decode_rgb(&bytes);
        }

        #[test]
        fn corrupted_jpeg_never_panics(pos in 0usize..600, val in any::<u8>()) {
            let mut jpeg = tiny_jpeg();
            let p = pos % jpeg.len();
            jpeg[p] = val;
            let _ = decode_rgb(&jpeg);
        }
    }
}

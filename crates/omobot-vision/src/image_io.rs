//! Loading images from disk into RGB8 buffers with errors that name the file.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::error::VisionError;

/// Reads and decodes an image file (JPEG or PNG, format guessed from content) to RGB8.
///
/// Zero-byte, non-image, corrupt and truncated files are errors naming the path: the JPEG decoder
/// is strict, and a JPEG whose entropy-coded data stops before the end-of-image marker is refused
/// rather than returned half grey.
pub fn load_rgb(path: &Path) -> Result<RgbImage, VisionError> {
    let bytes = std::fs::read(path).map_err(|source| VisionError::ImageRead { path: path.to_path_buf(), source })?;
    decode_rgb(&bytes).map_err(|reason| VisionError::ImageDecode { path: path.to_path_buf(), reason })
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

/// Decodes an in-memory image to RGB8; the error is a human-readable reason.
pub fn decode_rgb(bytes: &[u8]) -> Result<RgbImage, String> {
    if bytes.is_empty() {
        return Err("the file is empty".into());
    }
    let format = image::guess_format(bytes).map_err(|_| "not a recognised image format".to_string())?;
    if format == image::ImageFormat::Jpeg && !jpeg_has_end_marker(bytes) {
        return Err("truncated JPEG (no end-of-image marker)".into());
    }
    let img = image::load_from_memory_with_format(bytes, format).map_err(|e| e.to_string())?;
    if img.width() == 0 || img.height() == 0 {
        return Err("image has zero size".into());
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
        assert!(decode_rgb(&[]).unwrap_err().contains("empty"));
        assert!(decode_rgb(b"hello, world, not an image").unwrap_err().contains("format"));
        let jpeg = tiny_jpeg();
        for cut in [3, 20, jpeg.len() / 2, jpeg.len() - 2] {
            assert!(decode_rgb(&jpeg[..cut]).is_err(), "truncated at {cut} was accepted");
        }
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

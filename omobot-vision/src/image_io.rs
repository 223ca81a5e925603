//! Loading images from disk into RGB8 buffers with errors that name the file.

use std::path::{Path, PathBuf};

use image::RgbImage;

use crate::error::{DecodeError, VisionError};

/// Reads and decodes an image file (JPEG or PNG, format guessed from content) to RGB8.
///
/// Zero-byte, non-image, corrupt and truncated files are errors naming the path: the JPEG decoder
/// is strict, and a JPEG whose entropy-coded data is damaged or stops before the end-of-image
/// marker is refused rather than returned half grey. Files larger than [`MAX_IMAGE_BYTES`] and
/// anything but a regular file are refused before they are read.
pub fn load_rgb(path: &Path) -> Result<RgbImage, VisionError> {
    let bytes = read_image_file(path)?;
    decode_rgb(&bytes).map_err(|source| VisionError::ImageDecode { path: path.to_path_buf(), source })
}

/// The bytes of an image file, undecoded: a regular file of at most [`MAX_IMAGE_BYTES`] (for
/// callers that look at the header before [`decode_rgb`]).
pub fn read_image_file(path: &Path) -> Result<Vec<u8>, VisionError> {
    omobot_core::read_bounded(path, MAX_IMAGE_BYTES as u64).map_err(|source| VisionError::ImageRead { path: path.to_path_buf(), source })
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

/// The largest image file decoded, bytes (64 MiB).
pub const MAX_IMAGE_BYTES: usize = 64 << 20;

/// The largest image decoded, pixels (width × height: 40 Mpx, e.g. 7680 × 5208); the decoded
/// RGB8 frame is then at most 120 MB.
pub const MAX_IMAGE_PIXELS: u64 = 40_000_000;

/// Decodes an in-memory image to RGB8, within [`MAX_IMAGE_BYTES`] and [`MAX_IMAGE_PIXELS`] (the
/// size in the header is checked before any pixel is decoded).
///
/// JPEGs are decoded strictly, as PIL and libjpeg do: damaged entropy-coded data, a marker where
/// none belongs and data that ends early are errors, never a partly grey frame.
pub fn decode_rgb(bytes: &[u8]) -> Result<RgbImage, DecodeError> {
    if bytes.is_empty() {
        return Err(DecodeError::Empty);
    }
    if bytes.len() > MAX_IMAGE_BYTES {
        return Err(DecodeError::TooLarge { bytes: bytes.len(), max: MAX_IMAGE_BYTES });
    }
    let format = image::guess_format(bytes).map_err(|_| DecodeError::UnknownFormat)?;
    if format == image::ImageFormat::Jpeg {
        if !jpeg_has_end_marker(bytes) {
            return Err(DecodeError::TruncatedJpeg);
        }
        return decode_jpeg_strict(bytes);
    }
    let mut reader = image::ImageReader::with_format(std::io::Cursor::new(bytes), format);
    let mut limits = image::Limits::default();
    // A backstop for the codec's own buffers (16-bit RGBA is 8 bytes a pixel); the pixel bound
    // itself is checked on the header's size below, with its own error.
    limits.max_alloc = Some(MAX_IMAGE_PIXELS * 8);
    reader.limits(limits);
    let decoder = reader.into_decoder()?;
    let (width, height) = image::ImageDecoder::dimensions(&decoder);
    check_pixels(width, height)?;
    let img = image::DynamicImage::from_decoder(decoder)?;
    Ok(img.to_rgb8())
}

fn check_pixels(width: u32, height: u32) -> Result<(), DecodeError> {
    if width == 0 || height == 0 {
        return Err(DecodeError::ZeroSize);
    }
    if u64::from(width) * u64::from(height) > MAX_IMAGE_PIXELS {
        return Err(DecodeError::TooManyPixels { width, height, max: MAX_IMAGE_PIXELS });
    }
    Ok(())
}

/// A JPEG through zune-jpeg (the decoder `image` uses) in strict mode, with `image`'s colour
/// handling: RGB, RGBA, grey and grey + alpha are decoded as they are, anything else (CMYK,
/// YCCK) to RGB; the result is then RGB8 as `DynamicImage::to_rgb8` makes it.
fn decode_jpeg_strict(bytes: &[u8]) -> Result<RgbImage, DecodeError> {
    use zune_core::colorspace::ColorSpace;
    let corrupt = |e: zune_jpeg::errors::DecodeErrors| DecodeError::CorruptJpeg(std::sync::Arc::new(e));
    // JPEG sizes are at most 65 535 a side; the pixel bound decides, with its own error.
    let options = zune_core::options::DecoderOptions::default().set_strict_mode(true).set_max_width(65_535).set_max_height(65_535);
    let mut decoder = zune_jpeg::JpegDecoder::new_with_options(zune_core::bytestream::ZCursor::new(bytes), options);
    decoder.decode_headers().map_err(corrupt)?;
    let info = decoder.info().ok_or(DecodeError::UnknownFormat)?;
    let (width, height) = (u32::from(info.width), u32::from(info.height));
    check_pixels(width, height)?;
    let out = match decoder.input_colorspace() {
        Some(c @ (ColorSpace::RGB | ColorSpace::RGBA | ColorSpace::Luma | ColorSpace::LumaA)) => c,
        _ => ColorSpace::RGB,
    };
    decoder.set_options(decoder.options().jpeg_set_out_colorspace(out));
    let pixels = decoder.decode().map_err(corrupt)?;
    let rgb: Vec<u8> = match out {
        ColorSpace::RGBA => pixels.chunks_exact(4).flat_map(|p| [p[0], p[1], p[2]]).collect(),
        ColorSpace::Luma => pixels.iter().flat_map(|&g| [g, g, g]).collect(),
        ColorSpace::LumaA => pixels.chunks_exact(2).flat_map(|p| [p[0], p[0], p[0]]).collect(),
        _ => pixels,
    };
    RgbImage::from_raw(width, height, rgb).ok_or(DecodeError::ZeroSize)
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
        // The IHDR chunk's CRC over its type and data, so the header is valid.
        let crc = png[12..29].iter().fold(!0u32, |mut c, &b| {
            c ^= u32::from(b);
            for _ in 0..8 {
                c = if c & 1 == 1 { (c >> 1) ^ 0xEDB8_8320 } else { c >> 1 };
            }
            c
        });
        png[29..33].copy_from_slice(&(!crc).to_be_bytes());
        let e = decode_rgb(&png).unwrap_err();
        assert!(matches!(e, DecodeError::TooManyPixels { width: 100_000, height: 100_000, .. }), "{e:?}");
        assert!(e.to_string().contains("100000 × 100000 pixels") && e.to_string().contains("40 Mpx"), "{e}");
        // The same for a JPEG frame header (SOF0 height and width) claiming 60 000 × 60 000.
        let mut jpeg = tiny_jpeg();
        let sof = jpeg.windows(2).position(|w| w == [0xFF, 0xC0]).unwrap();
        jpeg[sof + 5..sof + 7].copy_from_slice(&60_000u16.to_be_bytes());
        jpeg[sof + 7..sof + 9].copy_from_slice(&60_000u16.to_be_bytes());
        assert!(matches!(decode_rgb(&jpeg), Err(DecodeError::TooManyPixels { width: 60_000, height: 60_000, .. })));
        let huge = vec![0u8; MAX_IMAGE_BYTES + 1];
        let e = decode_rgb(&huge).unwrap_err();
        assert!(matches!(e, DecodeError::TooLarge { .. }));
        assert!(e.to_string().contains("64 MiB"), "{e}");
    }

    fn bus_jpeg() -> Vec<u8> {
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/images/bus.jpg")).unwrap()
    }

    #[test]
    fn jpeg_with_corrupt_entropy_data_is_refused() {
        // Regression (#13): bus.jpg with 2000 bytes of its middle overwritten decoded two thirds
        // grey (zune-jpeg's lenient mode, as `image` runs it), was scored as 0 persons and exit 0;
        // PIL refuses it.
        let mut jpeg = bus_jpeg();
        let mid = jpeg.len() / 2;
        let mut state = 0x2545_f491_u32;
        for b in &mut jpeg[mid..mid + 2000] {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            *b = (state >> 24) as u8;
        }
        assert!(image::load_from_memory(&jpeg).is_ok(), "the lenient decoder accepts the damaged file");
        let e = decode_rgb(&jpeg).unwrap_err();
        assert!(matches!(e, DecodeError::CorruptJpeg(_)), "{e:?}");
        assert!(std::error::Error::source(&e).is_some(), "the decoder's own message is kept");
    }

    #[test]
    fn clean_jpegs_decode_as_before() {
        // The strict decoder gives the very pixels `image` gives (colour, grey).
        let bus = bus_jpeg();
        assert_eq!(decode_rgb(&bus).unwrap(), image::load_from_memory(&bus).unwrap().to_rgb8());
        let tiny = tiny_jpeg();
        assert_eq!(decode_rgb(&tiny).unwrap(), image::load_from_memory(&tiny).unwrap().to_rgb8());
        let grey = image::GrayImage::from_fn(40, 30, |x, y| image::Luma([(x * 6 + y) as u8]));
        let mut out = std::io::Cursor::new(Vec::new());
        grey.write_to(&mut out, image::ImageFormat::Jpeg).unwrap();
        let grey = out.into_inner();
        assert_eq!(decode_rgb(&grey).unwrap(), image::load_from_memory(&grey).unwrap().to_rgb8());
    }

    #[test]
    fn non_regular_files_are_refused_by_path() {
        let dir = std::env::temp_dir();
        let e = load_rgb(&dir).unwrap_err();
        assert!(matches!(&e, VisionError::ImageRead { source: omobot_core::FileError::NotRegular { .. }, .. }), "{e:?}");
        #[cfg(unix)]
        assert!(matches!(load_rgb(Path::new("/dev/zero")), Err(VisionError::ImageRead { .. })));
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

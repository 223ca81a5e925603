//! Model input preparation: the Ultralytics letterbox, optionally fused with a viewpoint homography,
//! written straight into the model's normalised CHW input tensor in one pass.

use image::RgbImage;
use nalgebra::{Point2, Vector3};
use omobot_core::Homography;

/// Ultralytics' letterbox padding value (grey 114 of 255).
pub const PAD_VALUE: u8 = 114;

/// Where an image of `src_width`×`src_height` lands inside a model input of `input_width`×`input_height`,
/// computed exactly as Ultralytics' `LetterBox` (`auto=False`, `scaleup=True`, centred).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LetterboxGeometry {
    /// Source image width, pixels.
    pub src_width: u32,
    /// Source image height, pixels.
    pub src_height: u32,
    /// Model input width, pixels.
    pub input_width: u32,
    /// Model input height, pixels.
    pub input_height: u32,
    /// Width of the resized image inside the input.
    pub resized_width: u32,
    /// Height of the resized image inside the input.
    pub resized_height: u32,
    /// Left padding, pixels.
    pub pad_left: u32,
    /// Top padding, pixels.
    pub pad_top: u32,
    /// The scale factor `r = min(input_h / src_h, input_w / src_w)`.
    pub gain: f64,
}

impl LetterboxGeometry {
    /// The letterbox of a source image into a model input.
    ///
    /// ```
    /// use omobot_vision::LetterboxGeometry;
    /// // bus.jpg, 810×1080 into 640×640: scaled by 0.5926 to 480×640, 80 px each side.
    /// let g = LetterboxGeometry::new(810, 1080, 640, 640);
    /// assert_eq!((g.resized_width, g.resized_height, g.pad_left, g.pad_top), (480, 640, 80, 0));
    /// ```
    pub fn new(src_width: u32, src_height: u32, input_width: u32, input_height: u32) -> Self {
        let (sw, sh) = (f64::from(src_width.max(1)), f64::from(src_height.max(1)));
        let (iw, ih) = (f64::from(input_width), f64::from(input_height));
        let gain = (ih / sh).min(iw / sw);
        let resized_width = ((sw * gain).round() as u32).clamp(1, input_width.max(1));
        let resized_height = ((sh * gain).round() as u32).clamp(1, input_height.max(1));
        let pad_left = centred_pad(input_width, resized_width);
        let pad_top = centred_pad(input_height, resized_height);
        Self { src_width, src_height, input_width, input_height, resized_width, resized_height, pad_left, pad_top, gain }
    }

    /// Ultralytics' rect letterbox (`LetterBox(auto=True)`, what its predictor uses on a model with
    /// dynamic height and width): scaled as into a `size`×`size` square, but padded only up to the
    /// next multiple of `stride` on each axis, so the input is the smallest stride-aligned
    /// rectangle holding the resized image. `size` and `stride` must be positive with `size` a
    /// multiple of `stride` for the input to be stride-aligned (640 and 32 in Ultralytics).
    ///
    /// Boxes map back with Ultralytics' `scale_boxes` gain, `min(input_h / src_h, input_w / src_w)`.
    ///
    /// ```
    /// use omobot_vision::LetterboxGeometry;
    /// // bus.jpg, 810×1080: 480×640, no padding at all.
    /// let g = LetterboxGeometry::rect(810, 1080, 640, 32);
    /// assert_eq!((g.input_width, g.input_height, g.pad_left, g.pad_top), (480, 640, 0, 0));
    /// // zidane.jpg, 1280×720: resized to 640×360, padded to 640×384 (12 px top and bottom).
    /// let g = LetterboxGeometry::rect(1280, 720, 640, 32);
    /// assert_eq!((g.input_width, g.input_height, g.resized_height, g.pad_top), (640, 384, 360, 12));
    /// ```
    pub fn rect(src_width: u32, src_height: u32, size: u32, stride: u32) -> Self {
        let stride = stride.max(1);
        let size = size.max(stride);
        let (sw, sh) = (f64::from(src_width.max(1)), f64::from(src_height.max(1)));
        let r = (f64::from(size) / sh).min(f64::from(size) / sw);
        let resized_width = ((sw * r).round() as u32).clamp(1, size);
        let resized_height = ((sh * r).round() as u32).clamp(1, size);
        let input_width = resized_width + (size - resized_width) % stride;
        let input_height = resized_height + (size - resized_height) % stride;
        let pad_left = centred_pad(input_width, resized_width);
        let pad_top = centred_pad(input_height, resized_height);
        let gain = (f64::from(input_height) / sh).min(f64::from(input_width) / sw);
        Self { src_width, src_height, input_width, input_height, resized_width, resized_height, pad_left, pad_top, gain }
    }

    /// Maps a point of the model input back into source-image pixels, as Ultralytics' `scale_boxes`
    /// (subtract the padding, divide by the gain; not clipped).
    pub fn input_to_source(&self, x: f32, y: f32) -> (f32, f32) {
        let g = self.gain as f32;
        ((x - self.pad_left as f32) / g, (y - self.pad_top as f32) / g)
    }
}

/// The padding before a resized side inside an input side, as Ultralytics centres it
/// (`round(d / 2 − 0.1)`: an odd remainder puts the extra pixel after).
fn centred_pad(input: u32, resized: u32) -> u32 {
    (f64::from(input.saturating_sub(resized)) / 2.0 - 0.1).round().max(0.0) as u32
}

/// Bilinear sample at (x, y) whose 2 × 2 neighbourhood lies inside the image (`x0 + 1 < width`,
/// `y0 + 1 < height` for the floors x0, y0 ≥ 0): the two rows' pixel pairs are sliced once.
#[inline]
fn sample_inside(src: &RgbImage, x0: usize, y0: usize, fx: f32, fy: f32) -> [f32; 3] {
    let stride = src.width() as usize * 3;
    let top = y0 * stride + x0 * 3;
    let raw = src.as_raw();
    let (Some(t), Some(b)) = (raw.get(top..top + 6), raw.get(top + stride..top + stride + 6)) else {
        return [f32::from(PAD_VALUE); 3];
    };
    [0, 1, 2].map(|ch| lerp2(t[ch], t[ch + 3], b[ch], b[ch + 3], fx, fy))
}

/// Bilinear interpolation of four 8-bit samples (top left, top right, bottom left, bottom right),
/// in the same order of operations as the plain letterbox's separable resize.
#[inline]
fn lerp2(tl: u8, tr: u8, bl: u8, br: u8, fx: f32, fy: f32) -> f32 {
    let (tl, tr, bl, br) = (f32::from(tl), f32::from(tr), f32::from(bl), f32::from(br));
    let top = tl + fx * (tr - tl);
    let bottom = bl + fx * (br - bl);
    top + fy * (bottom - top)
}

/// Bilinear sample at (x, y), padding (114) outside the image.
#[inline]
fn sample_bordered(src: &RgbImage, x: f32, y: f32) -> [f32; 3] {
    let (w, h) = (src.width() as i64, src.height() as i64);
    let x0 = x.floor() as i64;
    let y0 = y.floor() as i64;
    let fx = x - x0 as f32;
    let fy = y - y0 as f32;
    if x0 >= 0 && y0 >= 0 && x0 + 1 < w && y0 + 1 < h {
        return sample_inside(src, x0 as usize, y0 as usize, fx, fy);
    }
    let raw = src.as_raw();
    let px = |xx: i64, yy: i64, ch: usize| -> u8 {
        if xx >= 0 && yy >= 0 && xx < w && yy < h { raw[((yy * w + xx) * 3) as usize + ch] } else { PAD_VALUE }
    };
    [0, 1, 2].map(|ch| lerp2(px(x0, y0, ch), px(x0 + 1, y0, ch), px(x0, y0 + 1, ch), px(x0 + 1, y0 + 1, ch), fx, fy))
}

/// Fills one image's slot of a model input tensor (`3 × input_height × input_width`, CHW, RGB,
/// values in 0..1) in a single pass.
///
/// Without `view` this is Ultralytics' letterbox (bilinear resize with pixel-centre alignment, as
/// OpenCV's `INTER_LINEAR`, then pad 114). With `view` (source pixels → virtual-view pixels, the
/// virtual image being `geometry.src_width × src_height`), each input pixel is mapped back through
/// the letterbox and then through H⁻¹ into the source image and sampled bilinearly: the warp and
/// the letterbox are one resampling, with no intermediate image. Pixels that fall outside the
/// source are padding.
///
/// `out` must hold exactly `3 · input_width · input_height` values. Large inputs are filled on
/// every core (at most 4); [`fill_input_on`] takes the thread count.
pub fn fill_input(src: &RgbImage, view: Option<&Homography>, geometry: &LetterboxGeometry, out: &mut [f32]) {
    fill_input_on(src, view, geometry, out, 0);
}

/// [`fill_input`] on at most `threads` threads (0 = every core, at most 4; 1 = the calling thread
/// alone), e.g. the pose model's [`crate::RuntimeOptions::threads`]. The output does not depend on
/// the count: each thread fills its own band of rows the same way.
pub fn fill_input_on(src: &RgbImage, view: Option<&Homography>, geometry: &LetterboxGeometry, out: &mut [f32], threads: usize) {
    let (iw, ih) = (geometry.input_width as usize, geometry.input_height as usize);
    let plane = iw * ih;
    if out.len() != 3 * plane || src.width() == 0 || src.height() == 0 || plane == 0 {
        return;
    }
    let pad = f32::from(PAD_VALUE) / 255.0;
    out.fill(pad);
    let inv = view.map(|h| *h.inverse().matrix());
    let sx = f64::from(geometry.src_width) / f64::from(geometry.resized_width);
    let sy = f64::from(geometry.src_height) / f64::from(geometry.resized_height);
    let x_start = geometry.pad_left as usize;
    let y_start = geometry.pad_top as usize;
    // The plain letterbox's bilinear taps, shared by every band. The letterbox never overflows
    // the input; the bounds keep a malformed geometry from panicking.
    let taps_xy = match inv {
        Some(_) => None,
        None => Some((
            taps((geometry.resized_width as usize).min(iw.saturating_sub(x_start)), sx, src.width()),
            taps((geometry.resized_height as usize).min(ih.saturating_sub(y_start)), sy, src.height()),
        )),
    };
    let job = Band { src, geometry, inv: inv.as_ref(), taps: taps_xy.as_ref(), sx, sy };
    let (r, rest) = out.split_at_mut(plane);
    let (g, b) = rest.split_at_mut(plane);
    // Rows are independent: large inputs are filled in bands on the threads asked for (the model
    // waits for the input anyway), each band into its own rows of the three planes.
    let threads = if threads == 0 { parallelism() } else { threads };
    let bands = if plane >= MIN_BAND_PIXELS * 2 { threads.min(ih) } else { 1 };
    let rows_per_band = ih.div_ceil(bands.max(1));
    std::thread::scope(|scope| {
        let (mut r, mut g, mut b) = (r, g, b);
        let mut first_row = 0;
        while first_row < ih {
            let end_row = (first_row + rows_per_band).min(ih);
            let n = (end_row - first_row) * iw;
            let (r_band, r_rest) = std::mem::take(&mut r).split_at_mut(n);
            let (g_band, g_rest) = std::mem::take(&mut g).split_at_mut(n);
            let (b_band, b_rest) = std::mem::take(&mut b).split_at_mut(n);
            (r, g, b) = (r_rest, g_rest, b_rest);
            let rows = first_row..end_row;
            let band = (rows, [r_band, g_band, b_band]);
            if end_row == ih {
                job.fill(band);
            } else {
                // The band goes to the thread only once it runs; if no thread can be had, it is
                // filled here instead.
                let (hand_over, receive) = std::sync::mpsc::channel();
                let spawned = std::thread::Builder::new().spawn_scoped(scope, move || {
                    if let Ok(band) = receive.recv() {
                        job.fill(band);
                    }
                });
                match spawned {
                    Ok(_) => {
                        if let Err(std::sync::mpsc::SendError(band)) = hand_over.send(band) {
                            job.fill(band);
                        }
                    }
                    Err(_) => job.fill(band),
                }
            }
            first_row = end_row;
        }
    });
}
/// The image as the virtual camera of `view` (source pixels → virtual pixels) sees it, at the
/// source's size: each output pixel is mapped through H⁻¹ into the source and sampled bilinearly;
/// pixels that fall outside the source are padding ([`PAD_VALUE`]). The same resampling as
/// [`fill_input`] without the letterbox, for looking at a view rather than feeding a model.
pub fn warp_image(src: &RgbImage, view: &Homography) -> RgbImage {
    let (w, h) = src.dimensions();
    let inv = *view.inverse().matrix();
    let mut out = RgbImage::from_pixel(w, h, image::Rgb([PAD_VALUE; 3]));
    if w == 0 || h == 0 {
        return out;
    }
    for (x, y, px) in out.enumerate_pixels_mut() {
        let p = inv * Vector3::new(f64::from(x), f64::from(y), 1.0);
        if p.z.abs() < 1e-12 {
            continue;
        }
        let (qx, qy) = (p.x / p.z, p.y / p.z);
        if !(qx.is_finite() && qy.is_finite()) || qx < -1.0 || qy < -1.0 || qx > f64::from(w) || qy > f64::from(h) {
            continue;
        }
        let rgb = sample_bordered(src, qx as f32, qy as f32);
        *px = image::Rgb(rgb.map(|v| v.round().clamp(0.0, 255.0) as u8));
    }
    out
}

/// Bilinear taps along one axis: for each output index, the two source indices (clamped, as
/// OpenCV's replicated border) and the weight of the second.
fn taps(count: usize, scale: f64, src_len: u32) -> Vec<(usize, usize, f32)> {
    let last = src_len.saturating_sub(1) as usize;
    (0..count)
        .map(|i| {
            let v = ((i as f64 + 0.5) * scale - 0.5).clamp(0.0, last as f64);
            let i0 = (v.floor() as usize).min(last);
            let i1 = (i0 + 1).min(last);
            (i0, i1, (v - i0 as f64) as f32)
        })
        .collect()
}

/// Inputs smaller than twice this many pixels are filled on one thread.
const MIN_BAND_PIXELS: usize = 64 * 1024;

/// The cores to fill an input on when no thread count is given (at most 4), asked once.
fn parallelism() -> usize {
    static CORES: std::sync::OnceLock<usize> = std::sync::OnceLock::new();
    *CORES.get_or_init(|| std::thread::available_parallelism().map_or(1, |n| n.get()).clamp(1, 4))
}

/// Bilinear taps of the plain letterbox: columns, then rows.
type Taps = (Vec<(usize, usize, f32)>, Vec<(usize, usize, f32)>);

/// Rows of the model input with their slices of the R, G and B planes (starting at the first row).
type BandRows<'a> = (std::ops::Range<usize>, [&'a mut [f32]; 3]);

/// What every band of one [`fill_input`] shares.
#[derive(Clone, Copy)]
struct Band<'a> {
    src: &'a RgbImage,
    geometry: &'a LetterboxGeometry,
    /// Virtual-view pixels → source pixels, for a warped input.
    inv: Option<&'a nalgebra::Matrix3<f64>>,
    /// The plain letterbox's taps (no warp).
    taps: Option<&'a Taps>,
    sx: f64,
    sy: f64,
}

impl Band<'_> {
    /// Fills the input rows `rows` into `planes` (which begin at row `rows.start`).
    fn fill(&self, (rows, planes): BandRows<'_>) {
        match (self.inv, self.taps) {
            (Some(inv), _) => self.fill_warped(inv, rows, planes),
            (None, Some(taps)) => self.fill_resized(taps, rows, planes),
            (None, None) => {}
        }
    }

    /// The warp fused with the letterbox: each input pixel back through the letterbox and H⁻¹.
    fn fill_warped(&self, inv: &nalgebra::Matrix3<f64>, rows: std::ops::Range<usize>, [r, g, b]: [&mut [f32]; 3]) {
        let (src, geometry) = (self.src, self.geometry);
        let iw = geometry.input_width as usize;
        let x_start = geometry.pad_left as usize;
        let x_end = (x_start + geometry.resized_width as usize).min(iw);
        let y_start = geometry.pad_top as usize;
        let y_end = (y_start + geometry.resized_height as usize).min(geometry.input_height as usize);
        let (src_w, src_h) = (f64::from(src.width()), f64::from(src.height()));
        for y in rows.start.max(y_start)..rows.end.min(y_end) {
            let vy = ((y - y_start) as f64 + 0.5) * self.sy - 0.5;
            let row = (y - rows.start) * iw;
            for x in x_start..x_end {
                let vx = ((x - x_start) as f64 + 0.5) * self.sx - 0.5;
                let p = inv * Vector3::new(vx, vy, 1.0);
                if p.z.abs() < 1e-12 {
                    continue;
                }
                let q = Point2::new(p.x / p.z, p.y / p.z);
                if !(q.x.is_finite() && q.y.is_finite()) || q.x < -1.0 || q.y < -1.0 || q.x > src_w || q.y > src_h {
                    continue;
                }
                let rgb = sample_bordered(src, q.x as f32, q.y as f32);
                r[row + x] = rgb[0] / 255.0;
                g[row + x] = rgb[1] / 255.0;
                b[row + x] = rgb[2] / 255.0;
            }
        }
    }

    /// The plain letterbox: separable bilinear resize with precomputed taps, straight into the planes.
    fn fill_resized(&self, (cols, row_taps): &Taps, rows: std::ops::Range<usize>, [r, g, b]: [&mut [f32]; 3]) {
        let (src, geometry) = (self.src, self.geometry);
        let iw = geometry.input_width as usize;
        let (x_start, y_start) = (geometry.pad_left as usize, geometry.pad_top as usize);
        let raw = src.as_raw();
        let stride = src.width() as usize * 3;
        let scale = 1.0 / 255.0;
        for (j, &(y0, y1, fy)) in row_taps.iter().enumerate() {
            let y = y_start + j;
            if !rows.contains(&y) {
                continue;
            }
            let row0 = &raw[y0 * stride..(y0 + 1) * stride];
            let row1 = &raw[y1 * stride..(y1 + 1) * stride];
            let out = (y - rows.start) * iw + x_start;
            let (ro, go, bo) = (&mut r[out..out + cols.len()], &mut g[out..out + cols.len()], &mut b[out..out + cols.len()]);
            for (i, &(x0, x1, fx)) in cols.iter().enumerate() {
                let (a, c) = (x0 * 3, x1 * 3);
                // Written out rather than through `lerp2`: this loop vectorises as it is (the
                // letterbox took 55 % longer through the helper on bus.jpg).
                let mut px = [0.0f32; 3];
                for (ch, p) in px.iter_mut().enumerate() {
                    let top = f32::from(row0[a + ch]) + fx * (f32::from(row0[c + ch]) - f32::from(row0[a + ch]));
                    let bottom = f32::from(row1[a + ch]) + fx * (f32::from(row1[c + ch]) - f32::from(row1[a + ch]));
                    *p = (top + fy * (bottom - top)) * scale;
                }
                ro[i] = px[0];
                go[i] = px[1];
                bo[i] = px[2];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn warping_by_the_identity_keeps_the_image_and_a_shift_moves_it() {
        let mut src = RgbImage::new(8, 6);
        for (x, y, p) in src.enumerate_pixels_mut() {
            *p = image::Rgb([(x * 30) as u8, (y * 40) as u8, 7]);
        }
        assert_eq!(warp_image(&src, &Homography::identity()), src);
        let shift = Homography::new(nalgebra::Matrix3::new(1.0, 0.0, 2.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)).unwrap();
        let moved = warp_image(&src, &shift);
        assert_eq!(moved.get_pixel(5, 3), src.get_pixel(3, 3));
        assert_eq!(moved.get_pixel(0, 3).0, [PAD_VALUE; 3]);
    }
    use approx::assert_relative_eq;
    use nalgebra::Matrix3;

    #[test]
    fn geometry_matches_ultralytics() {
        // zidane.jpg 1280×720 → 640×360, padded 140 top and bottom.
        let g = LetterboxGeometry::new(1280, 720, 640, 640);
        assert_eq!((g.resized_width, g.resized_height, g.pad_left, g.pad_top), (640, 360, 0, 140));
        let (x, y) = g.input_to_source(320.0, 140.0);
        assert_relative_eq!(x, 640.0);
        assert_relative_eq!(y, 0.0);
        // Odd padding: 1000×999 → 640×639, 0 top (round(0.5 - 0.1) = 0).
        let g = LetterboxGeometry::new(1000, 999, 640, 640);
        assert_eq!((g.resized_height, g.pad_top), (639, 0));
    }

    #[test]
    fn rect_inputs_are_the_smallest_stride_aligned_rectangle() {
        for (w, h) in [(810u32, 1080u32), (1280, 720), (1000, 999), (1000, 701), (3, 2000), (2000, 3), (640, 640), (17, 13)] {
            let g = LetterboxGeometry::rect(w, h, 640, 32);
            assert_eq!((g.input_width % 32, g.input_height % 32), (0, 0), "{w}×{h}");
            assert!(g.input_width.max(g.input_height) == 640, "{w}×{h}: the long side fills the size");
            assert!(g.input_width - g.resized_width < 32 && g.input_height - g.resized_height < 32, "{w}×{h}");
            assert!(g.pad_left + g.resized_width <= g.input_width && g.pad_top + g.resized_height <= g.input_height);
            // The square letterbox of the same image resizes it identically.
            let sq = LetterboxGeometry::new(w, h, 640, 640);
            assert_eq!((g.resized_width, g.resized_height), (sq.resized_width, sq.resized_height), "{w}×{h}");
        }
        // 1000×701 at r = 0.64: 640×449, padded by 31 to 480 (15 top, 16 bottom as Ultralytics' round(15.5 ∓ 0.1)).
        let g = LetterboxGeometry::rect(1000, 701, 640, 32);
        assert_eq!((g.input_height, g.resized_height, g.pad_top), (480, 449, 15));
        let (x, y) = g.input_to_source(320.0, 15.0);
        assert_relative_eq!(x, 500.0, epsilon = 1e-3);
        assert_relative_eq!(y, 0.0, epsilon = 1e-3);
    }

    /// One pass over every row, as `fill_input` did before it split the rows into bands.
    fn fill_in_one_band(src: &RgbImage, view: Option<&Homography>, g: &LetterboxGeometry) -> Vec<f32> {
        let (iw, ih) = (g.input_width as usize, g.input_height as usize);
        let mut out = vec![f32::from(PAD_VALUE) / 255.0; 3 * iw * ih];
        let inv = view.map(|h| *h.inverse().matrix());
        let sx = f64::from(g.src_width) / f64::from(g.resized_width);
        let sy = f64::from(g.src_height) / f64::from(g.resized_height);
        let taps_xy = (taps(g.resized_width as usize, sx, src.width()), taps(g.resized_height as usize, sy, src.height()));
        let band = Band { src, geometry: g, inv: inv.as_ref(), taps: inv.is_none().then_some(&taps_xy), sx, sy };
        let (r, rest) = out.split_at_mut(iw * ih);
        let (gr, b) = rest.split_at_mut(iw * ih);
        band.fill((0..ih, [r, gr, b]));
        out
    }

    #[test]
    fn inputs_filled_in_bands_equal_one_pass() {
        let src = RgbImage::from_fn(810, 1080, |x, y| image::Rgb([(x % 251) as u8, (y % 241) as u8, ((x * y) % 239) as u8]));
        let tilt = Homography::new(Matrix3::new(1.0, 0.05, -20.0, 0.02, 0.9, 30.0, 1e-5, 2e-5, 1.0)).unwrap();
        for g in [LetterboxGeometry::rect(810, 1080, 640, 32), LetterboxGeometry::new(810, 1080, 640, 640)] {
            assert!((g.input_width * g.input_height) as usize >= 2 * MIN_BAND_PIXELS, "big enough to be split");
            for view in [None, Some(&tilt)] {
                let mut banded = vec![0.0; 3 * (g.input_width * g.input_height) as usize];
                fill_input(&src, view, &g, &mut banded);
                assert_eq!(banded, fill_in_one_band(&src, view, &g), "{}×{}, warped {}", g.input_width, g.input_height, view.is_some());
            }
        }
    }

    #[test]
    fn the_output_does_not_depend_on_the_thread_count() {
        let src = RgbImage::from_fn(1280, 720, |x, y| image::Rgb([(x % 253) as u8, ((x + 3 * y) % 247) as u8, ((x ^ y) % 229) as u8]));
        let tilt = Homography::new(Matrix3::new(0.95, -0.04, 25.0, 0.03, 1.1, -40.0, -2e-5, 3e-5, 1.0)).unwrap();
        let g = LetterboxGeometry::new(1280, 720, 640, 640);
        let plane = (g.input_width * g.input_height) as usize;
        assert!(plane >= 2 * MIN_BAND_PIXELS, "big enough to be split");
        for view in [None, Some(&tilt)] {
            let fill = |threads: usize| {
                let mut out = vec![0.0; 3 * plane];
                fill_input_on(&src, view, &g, &mut out, threads);
                out
            };
            let one = fill(1);
            assert_eq!(one, fill_in_one_band(&src, view, &g), "one thread is the single pass");
            // 7 does not divide the 640 rows: the last band is shorter.
            for threads in [0, 2, 3, 7, 640] {
                assert_eq!(fill(threads), one, "{threads} threads, warped {}", view.is_some());
            }
        }
    }

    #[test]
    fn letterbox_pads_and_scales() {
        let src = RgbImage::from_pixel(4, 2, image::Rgb([255, 0, 0]));
        let g = LetterboxGeometry::new(4, 2, 8, 8);
        let mut out = vec![0.0; 3 * 64];
        fill_input(&src, None, &g, &mut out);
        // Rows 0,1 and 6,7 are padding, rows 2..6 are red.
        assert_relative_eq!(out[0], 114.0 / 255.0);
        assert_relative_eq!(out[3 * 8], 1.0);
        assert_relative_eq!(out[64 + 3 * 8], 0.0);
        assert_relative_eq!(out[7 * 8], 114.0 / 255.0);
    }

    #[test]
    fn identity_view_equals_plain_letterbox_inside_the_image() {
        let src = RgbImage::from_fn(40, 30, |x, y| image::Rgb([(x * 6) as u8, (y * 8) as u8, ((x + y) * 3) as u8]));
        let g = LetterboxGeometry::new(40, 30, 32, 32);
        let mut plain = vec![0.0; 3 * 32 * 32];
        let mut warped = plain.clone();
        fill_input(&src, None, &g, &mut plain);
        fill_input(&src, Some(&Homography::identity()), &g, &mut warped);
        for (a, b) in plain.iter().zip(&warped) {
            assert!((a - b).abs() < 1e-5);
        }
    }

    #[test]
    fn shift_view_moves_content() {
        // A homography that moves content 10 px right: input pixel at x shows source x − 10.
        let src = RgbImage::from_fn(64, 64, |x, _| image::Rgb([if x < 32 { 0 } else { 255 }, 0, 0]));
        let h = Homography::new(Matrix3::new(1.0, 0.0, 10.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)).unwrap();
        let g = LetterboxGeometry::new(64, 64, 64, 64);
        let mut out = vec![0.0; 3 * 64 * 64];
        fill_input(&src, Some(&h), &g, &mut out);
        let row = 20 * 64;
        assert_relative_eq!(out[row + 40], 0.0);
        assert_relative_eq!(out[row + 43], 1.0);
        assert_relative_eq!(out[row + 2], 114.0 / 255.0);
    }
}

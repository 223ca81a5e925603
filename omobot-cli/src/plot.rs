//! Shared set-up for PNG plots: the embedded font registered once for plotters, and drawing a plot
//! in memory and writing it as a PNG file.

use std::path::Path;
use std::sync::Once;

use anyhow::Context;
use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, IntoDrawingArea};

static FONT: Once = Once::new();

/// Registers the embedded font as plotters' "sans-serif" (plotters is built without system fonts).
pub fn init_fonts() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, omobot_vision::FONT_BYTES);
    });
}

/// Turns a plotters error into anyhow with the file name.
pub fn plot_err<E: std::fmt::Display>(path: &std::path::Path) -> impl Fn(E) -> anyhow::Error + '_ {
    move |e| anyhow::anyhow!("plotting {}: {e}", path.display())
}

/// Draws the legend at `position` in the workspace's style and writes the PNG.
pub fn finish<'a, DB, CT>(
    chart: &mut plotters::chart::ChartContext<'a, DB, CT>,
    root: &plotters::drawing::DrawingArea<DB, plotters::coord::Shift>,
    position: plotters::chart::SeriesLabelPosition,
    path: &std::path::Path,
) -> anyhow::Result<()>
where
    DB: plotters::prelude::DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    use plotters::style::{BLACK, WHITE};
    chart.configure_series_labels().position(position).background_style(WHITE).border_style(BLACK).draw().map_err(plot_err(path))?;
    root.present().map_err(plot_err(path))?;
    Ok(())
}

/// Draws a plot of `size` (width, height) pixels in memory with `draw`, then writes it to `path` as
/// an RGB PNG. The file only ever appears whole: it is written under a hidden temporary name in the
/// same folder and renamed, so a failed plot leaves no partial file (and keeps an older one).
pub fn write_png<F>(path: &Path, size: (u32, u32), draw: F) -> anyhow::Result<()>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> anyhow::Result<()>,
{
    let (width, height) = size;
    let mut rgb = vec![0u8; 3 * width as usize * height as usize];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, size).into_drawing_area();
        draw(&root)?;
        root.present().map_err(plot_err(path))?;
    }
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&rgb, width, height, image::ExtendedColorType::Rgb8)
        .with_context(|| format!("encoding the plot {} as PNG", path.display()))?;
    omobot_core::write_whole(path, &png).with_context(|| format!("writing the plot {}", path.display()))
}

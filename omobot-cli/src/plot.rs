//! Shared set-up for PNG plots: the embedded font registered once for plotters.

use std::sync::Once;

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

//! PNG line charts for the command line and the reports: stacked panels
//! sharing a time axis, one or more named series each. Text is drawn with
//! the DejaVu Sans font embedded by the `dejavu` crate, so plotting needs
//! no system fonts (a fresh machine has none). Never used by the FMU.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use thiserror::Error;

/// A plotting failure (the file could not be drawn or written).
#[derive(Error, Debug)]
#[error("plot {path}: {message}")]
pub struct PlotError {
    /// The PNG file.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// One named curve.
#[derive(Clone, Debug)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// (x, y) points, x increasing.
    pub points: Vec<(f64, f64)>,
}

/// One panel: a y axis and the curves drawn on it.
#[derive(Clone, Debug)]
pub struct Panel {
    /// The panel's title (quantity and unit).
    pub title: String,
    /// The curves.
    pub series: Vec<Series>,
}

/// A figure: panels stacked vertically over a common x axis.
#[derive(Clone, Debug)]
pub struct Figure {
    /// The caption above the first panel.
    pub caption: String,
    /// The x axis label.
    pub x_label: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
}

const FONT: &str = "sans-serif";
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

fn register_font() {
    static REGISTER: Once = Once::new();
    REGISTER.call_once(|| {
        // The embedded font is a valid TrueType file; a failure would only
        // leave text out of the charts, so it is not an error.
        let _ = plotters::style::register_font(FONT, FontStyle::Normal, dejavu::sans::regular());
    });
}

/// The range of the finite values, widened when flat so the axis exists.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-9 * lo.abs().max(1.0));
    (lo - pad, hi + pad)
}

impl Figure {
    /// Draws the figure to a PNG file, 1000 px wide, 300 px per panel.
    pub fn save_png(&self, path: &Path) -> Result<(), PlotError> {
        register_font();
        let err = |message: String| PlotError {
            path: path.display().to_string(),
            message,
        };
        let height = 60 + 300 * self.panels.len().max(1) as u32;
        let root = BitMapBackend::new(path, (1000, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let root = root
            .titled(&self.caption, (FONT, 22))
            .map_err(|e| err(e.to_string()))?;
        let areas = root.split_evenly((self.panels.len().max(1), 1));
        let x_range = range(
            self.panels
                .iter()
                .flat_map(|p| p.series.iter())
                .flat_map(|s| s.points.iter().map(|p| p.0)),
        );
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            let y_range = range(
                panel
                    .series
                    .iter()
                    .flat_map(|s| s.points.iter().map(|p| p.1)),
            );
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, (FONT, 16))
                .margin(8)
                .x_label_area_size(35)
                .y_label_area_size(70)
                .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)
                .map_err(|e| err(e.to_string()))?;
            chart
                .configure_mesh()
                .x_desc(&self.x_label)
                .label_style((FONT, 13))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            for (k, series) in panel.series.iter().enumerate() {
                let color = PALETTE[k % PALETTE.len()];
                let finite = series
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite());
                chart
                    .draw_series(LineSeries::new(finite, color.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?
                    .label(series.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .label_font((FONT, 13))
                .draw()
                .map_err(|e| err(e.to_string()))?;
        }
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    }
}

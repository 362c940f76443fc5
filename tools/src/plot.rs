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
    /// Drawn as a thin dark line over the others (a measurement over the
    /// models that follow it, so both stay visible where they agree).
    pub on_top: bool,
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

/// Width of the legend column right of each panel, px.
const LEGEND_WIDTH: u32 = 170;

/// A tick label: the number with up to 4 significant digits, never "-0"
/// (a tick at zero reached from below prints as -0.0 otherwise).
fn tick(v: f64) -> String {
    let v = if v.abs() < 1e-12 * 10f64.max(v.abs()) {
        0.0
    } else {
        v
    };
    let text = format!("{:.4}", v);
    let text = if v.abs() >= 1e4 || (v != 0.0 && v.abs() < 1e-3) {
        format!("{v:.2e}")
    } else {
        text.trim_end_matches('0').trim_end_matches('.').to_string()
    };
    if text == "-0" {
        "0".into()
    } else {
        text
    }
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
            // The legend sits in a column right of the data, never over it.
            let (plot_area, legend_area) = area.split_horizontally(1000 - LEGEND_WIDTH);
            let mut chart = ChartBuilder::on(&plot_area)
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
                .x_label_formatter(&|v| tick(*v))
                .y_label_formatter(&|v| tick(*v))
                .draw()
                .map_err(|e| err(e.to_string()))?;
            // The curves marked on_top last, so they lie over the others.
            let order = (0..panel.series.len())
                .filter(|&k| !panel.series[k].on_top)
                .chain((0..panel.series.len()).filter(|&k| panel.series[k].on_top));
            for k in order {
                let series = &panel.series[k];
                let style = if series.on_top {
                    BLACK.stroke_width(1)
                } else {
                    PALETTE[k % PALETTE.len()].stroke_width(2)
                };
                // A value that is not finite (a sample not measured)
                // breaks the line: each finite run is drawn on its own.
                for run in series
                    .points
                    .split(|p| !(p.0.is_finite() && p.1.is_finite()))
                    .filter(|run| !run.is_empty())
                {
                    chart
                        .draw_series(LineSeries::new(run.iter().copied(), style))
                        .map_err(|e| err(e.to_string()))?;
                }
            }
            for (k, series) in panel.series.iter().enumerate() {
                let style = if series.on_top {
                    BLACK.stroke_width(1)
                } else {
                    PALETTE[k % PALETTE.len()].stroke_width(2)
                };
                let y = 40 + 22 * k as i32;
                legend_area
                    .draw(&PathElement::new(vec![(8, y), (32, y)], style))
                    .map_err(|e| err(e.to_string()))?;
                legend_area
                    .draw(&Text::new(
                        series.name.clone(),
                        (38, y - 7),
                        (FONT, 13).into_font().color(&BLACK),
                    ))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::tick;

    #[test]
    fn tick_labels_never_read_minus_zero() {
        assert_eq!(tick(-0.0), "0");
        assert_eq!(tick(-1e-17), "0");
        assert_eq!(tick(-0.00004), "-4.00e-5");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(-0.7), "-0.7");
        assert_eq!(tick(12.0), "12");
        assert_eq!(tick(-0.00001), "-1.00e-5");
    }
}

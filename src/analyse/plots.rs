//! Trend figures (plotters, SVG and PNG from one [`Figure`] implementation): one file per dynamics × output × roughness parameter, one panel per load
//! point plus the pooled fit; each panel shows the surfaces as markers, the OLS line and its 95 %
//! confidence band of the mean response ŷ ± t_{0.975,n−2} s √(x0ᵀ(XᵀX)⁻¹x0).
use super::trends::SingleFit;
use crate::plot::{draw_err, text_size, tick_label, Figure, FONT_FAMILY, PALETTE};
use plotters::coord::Shift;
use plotters::prelude::*;

/// Panel grid: up to 9 panels (8 load points + pooled) in 3 columns.
const COLS: usize = 3;
/// Marker colour of the k-th load point of a figure: matplotlib's tab10 without its blue (the fit's
/// colour), i.e. [`PALETTE`] from its second entry, then tab10's last two. The pooled panel colours each
/// surface's marker by its load point, so the per-load-point panels are its key.
fn lp_colour(k: usize) -> RGBColor {
    const TAB10_TAIL: [RGBColor; 2] = [RGBColor(188, 189, 34), RGBColor(23, 190, 207)];
    let n = PALETTE.len() - 1 + TAB10_TAIL.len();
    let k = k % n;
    if k + 1 < PALETTE.len() {
        PALETTE[k + 1]
    } else {
        TAB10_TAIL[k + 1 - PALETTE.len()]
    }
}

/// Points along the fit line and band.
const LINE_POINTS: usize = 60;

/// One figure: the fits of one dynamics × output × predictor, in panel order.
#[derive(Debug, Clone)]
pub struct TrendFigure<'a> {
    /// Figure title.
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// One panel per fit (load points ascending, pooled last).
    pub panels: Vec<&'a SingleFit>,
}

impl TrendFigure<'_> {
    /// Render to an SVG document (360 × 280 px per panel); [`crate::plot::write_figure`] writes SVG + PNG.
    ///
    /// # Errors
    /// A message when there is no panel or plotters fails.
    pub fn to_svg(&self) -> Result<String, String> {
        crate::plot::to_svg(self)
    }
}

impl Figure for TrendFigure<'_> {
    fn name(&self) -> &str {
        &self.title
    }

    fn size(&self) -> (u32, u32) {
        let rows = self.panels.len().max(1).div_ceil(COLS);
        let cols = self.panels.len().clamp(1, COLS);
        (360 * cols as u32, 60 + 280 * rows as u32)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        if self.panels.is_empty() {
            return Err(format!("plot {:?}: no fits to draw", self.title));
        }
        let rows = self.panels.len().div_ceil(COLS);
        let cols = self.panels.len().min(COLS);
        let e = draw_err(&self.title);
        let root = root
            .titled(&self.title, (FONT_FAMILY, text_size::TITLE))
            .map_err(|x| e(&x))?;
        let areas = root.split_evenly((rows, cols));
        let mut lps: Vec<i64> = self.panels.iter().filter_map(|p| p.load_point).collect();
        lps.sort_unstable();
        lps.dedup();
        let colour = |lp: i64| lp_colour(lps.iter().position(|&l| l == lp).unwrap_or(0));
        for (area, sf) in areas.iter().zip(&self.panels) {
            draw_panel(area, sf, &self.x_label, &self.y_label, &colour).map_err(|x| e(&x))?;
        }
        Ok(())
    }
}

/// The fit line and band over [x0, x1]: (x, ŷ, half-width) at [`LINE_POINTS`] abscissae.
pub fn band(sf: &SingleFit, x0: f64, x1: f64) -> Vec<(f64, f64, f64)> {
    (0..LINE_POINTS)
        .map(|i| {
            let x = x0 + (x1 - x0) * i as f64 / (LINE_POINTS - 1) as f64;
            let (y, hw) = sf.fit.mean_response(&[1.0, x]);
            (x, y, hw)
        })
        .collect()
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    sf: &SingleFit,
    x_label: &str,
    y_label: &str,
    colour: &dyn Fn(i64) -> RGBColor,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (mut x0, mut x1) = sf
        .points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
    if !(x1 > x0) {
        x1 = x0 + 1.0;
    }
    let pad = 0.05 * (x1 - x0);
    x0 -= pad;
    x1 += pad;
    let line = band(sf, x0, x1);
    let (mut y0, mut y1) = sf
        .points
        .iter()
        .map(|p| (p.1, p.1))
        .chain(line.iter().map(|&(_, y, hw)| (y - hw, y + hw)))
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (lo, hi)| {
            (a.min(lo), b.max(hi))
        });
    if !(y1 > y0) {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let ypad = 0.05 * (y1 - y0);
    let p = sf.fit.p.get(1).copied().unwrap_or(f64::NAN);
    let caption = format!(
        "{}  n={}  R²={:.2}  p={}",
        sf.load_point
            .map_or_else(|| "pooled".to_string(), |l| format!("load point {l}")),
        sf.fit.n,
        sf.fit.r2,
        fmt_p(p)
    );
    let mut chart = ChartBuilder::on(area)
        .caption(caption, (FONT_FAMILY, text_size::CAPTION))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, (y0 - ypad)..(y1 + ypad))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(5)
        .y_labels(5)
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0 + 2.0 * ypad))
        .label_style((FONT_FAMILY, text_size::LABEL))
        .axis_desc_style((FONT_FAMILY, text_size::LABEL))
        .draw()?;
    let blue = RGBColor(31, 119, 180);
    let band_poly: Vec<(f64, f64)> = line
        .iter()
        .map(|&(x, y, hw)| (x, y + hw))
        .chain(line.iter().rev().map(|&(x, y, hw)| (x, y - hw)))
        .filter(|p| p.1.is_finite())
        .collect();
    chart.draw_series(std::iter::once(Polygon::new(band_poly, blue.mix(0.18).filled())))?;
    chart.draw_series(LineSeries::new(
        line.iter().map(|&(x, y, _)| (x, y)),
        blue.stroke_width(2),
    ))?;
    let red = RGBColor(214, 39, 40);
    chart.draw_series(
        sf.points
            .iter()
            .enumerate()
            .map(|(i, &pt)| Circle::new(pt, 3, sf.point_load_points.get(i).map_or(red, |&l| colour(l)).filled())),
    )?;
    Ok(())
}

/// p-value for a caption: three significant digits, `<1e-12` below that.
pub fn fmt_p(p: f64) -> String {
    if p.is_nan() {
        "n/a".into()
    } else if p < 1e-12 {
        "<1e-12".into()
    } else if p < 1e-3 {
        format!("{p:.1e}")
    } else {
        format!("{p:.3}")
    }
}

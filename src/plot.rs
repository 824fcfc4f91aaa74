//! Figures for stage outputs (plotters), each written as SVG and PNG from one drawing routine.
//!
//! A figure implements [`Figure`]: its size and one `draw` generic over the plotters backend, so the SVG
//! and the PNG come from the same code. [`write_figure`] writes `x.svg` and `x.png` atomically (temp file,
//! then rename). Text is laid out and rasterised with the DejaVu Sans font bundled in
//! `assets/fonts/DejaVuSans.ttf` (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`) and registered
//! with plotters' `ab_glyph` support as the `sans-serif` family, so plots render on a machine without
//! system fonts. [`LinePlot`] is the common case: several named series against one x axis.
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The bundled font (DejaVu Sans 2.37, unmodified).
static FONT: &[u8] = include_bytes!("../assets/fonts/DejaVuSans.ttf");

/// Font family every figure uses; [`ensure_font`] maps it to the bundled font.
pub const FONT_FAMILY: &str = "sans-serif";

/// Register the bundled font as [`FONT_FAMILY`] once per process (plotters looks fonts up by family name;
/// with `ab_glyph` there is no system-font fallback, so this must run before any text is drawn).
///
/// # Errors
/// A message when the embedded font cannot be parsed (a corrupt `assets/fonts/DejaVuSans.ttf`).
pub fn ensure_font() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT)
            .map_err(|_| "the bundled font assets/fonts/DejaVuSans.ttf cannot be parsed".to_string())
    })
    .clone()
}

/// Text sizes in pixels. Even sizes only: plotters' ab_glyph text places each glyph at `size / 2 + top` and
/// truncates to whole pixels, so an odd size lifts glyphs that sit low (the decimal point) by a pixel
/// against their neighbours ("1·8" in the PNG); with an even size every glyph shares the baseline.
pub mod text_size {
    /// Figure titles.
    pub const TITLE: u32 = 18;
    /// Panel captions, axis descriptions.
    pub const CAPTION: u32 = 14;
    /// Tick labels, legends.
    pub const LABEL: u32 = 12;
}

/// Tick label for a linear axis spanning `span`: enough decimals to tell ticks about `span / 10` apart
/// apart, trailing zeros dropped (`-200`, `1.8`, `0.025` rather than `-200.0`, `1.80`, `0.0250`).
pub fn tick_label(v: f64, span: f64) -> String {
    let step = (span / 10.0).abs();
    let dec = if step > 0.0 && step.is_finite() {
        (1.0 - step.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        3
    };
    trim_zeros(format!("{v:.dec$}"))
}

/// Tick label for a logarithmic axis: four significant digits, trailing zeros dropped (`0.001`, `1000`).
pub fn tick_label_log(v: f64) -> String {
    let dec = if v != 0.0 && v.is_finite() {
        (3.0 - v.abs().log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        0
    };
    trim_zeros(format!("{v:.dec$}"))
}

fn trim_zeros(s: String) -> String {
    let t = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if t == "-0" {
        "0".into()
    } else {
        t
    }
}

/// A figure drawable on any plotters backend: the one drawing routine behind both its SVG and its PNG.
pub trait Figure {
    /// Name for error messages (the title).
    fn name(&self) -> &str;
    /// Canvas size in pixels (SVG user units and PNG pixels alike).
    fn size(&self) -> (u32, u32);
    /// Draw onto `root` (already sized to [`Figure::size`]); the caller fills the background and presents.
    ///
    /// # Errors
    /// A message when there is nothing to draw or plotters fails.
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String>;
}

/// Format a plotters error as `plot "<name>": <error>`.
pub fn draw_err(name: &str) -> impl Fn(&dyn std::fmt::Display) -> String + '_ {
    move |e| format!("plot {name:?}: {e}")
}

fn render<DB: DrawingBackend, F: Figure + ?Sized>(fig: &F, root: DrawingArea<DB, Shift>) -> Result<(), String> {
    let e = draw_err(fig.name());
    root.fill(&WHITE).map_err(|x| e(&x))?;
    fig.draw(&root)?;
    root.present().map_err(|x| e(&x))
}

/// Render `fig` to an SVG document.
///
/// # Errors
/// A message when the font cannot be registered, there is nothing to draw, or plotters fails.
pub fn to_svg<F: Figure + ?Sized>(fig: &F) -> Result<String, String> {
    ensure_font()?;
    let mut svg = String::new();
    render(fig, SVGBackend::with_string(&mut svg, fig.size()).into_drawing_area())?;
    Ok(svg)
}

/// Render `fig` to an RGB pixel buffer (3 bytes per pixel, rows top to bottom).
///
/// # Errors
/// As [`to_svg`].
pub fn to_rgb<F: Figure + ?Sized>(fig: &F) -> Result<Vec<u8>, String> {
    ensure_font()?;
    let (w, h) = fig.size();
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    render(fig, BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area())?;
    Ok(buf)
}

/// A figure file that could not be written; names the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {detail}")]
pub struct PlotError {
    /// The SVG or PNG file.
    pub path: PathBuf,
    /// What went wrong.
    pub detail: String,
}

/// Write `fig` as an SVG at `path`, atomically.
///
/// # Errors
/// [`PlotError`] naming `path`.
pub fn write_svg(path: &Path, fig: &(impl Figure + ?Sized)) -> Result<(), PlotError> {
    let err = |detail: String| PlotError {
        path: path.to_path_buf(),
        detail,
    };
    let svg = to_svg(fig).map_err(err)?;
    crate::tables::write_bytes_atomic(path, svg.as_bytes()).map_err(|e| err(e.to_string()))
}

/// Write `fig` as a PNG at `path`, atomically: drawn into a temp file next to it (the encoder picks the
/// format from the `.png` extension), then renamed.
///
/// # Errors
/// [`PlotError`] naming `path`; the temp file is removed.
pub fn write_png(path: &Path, fig: &(impl Figure + ?Sized)) -> Result<(), PlotError> {
    let err = |detail: String| PlotError {
        path: path.to_path_buf(),
        detail,
    };
    ensure_font().map_err(err)?;
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| err(e.to_string()))?;
    }
    let mut name = path.file_name().map(|n| n.to_os_string()).unwrap_or_default();
    name.push(format!(".tmp{}.png", std::process::id()));
    let tmp = path.with_file_name(name);
    let r = render(fig, BitMapBackend::new(&tmp, fig.size()).into_drawing_area())
        .and_then(|()| std::fs::rename(&tmp, path).map_err(|e| e.to_string()))
        .map_err(err);
    if r.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    r
}

/// Write `fig` as `path` (an `.svg`) and as the same name with `.png`; returns the PNG path.
///
/// # Errors
/// [`PlotError`] naming the first file that failed (the SVG is written first; a PNG failure leaves it).
pub fn write_figure(svg_path: &Path, fig: &(impl Figure + ?Sized)) -> Result<PathBuf, PlotError> {
    write_svg(svg_path, fig)?;
    let png = svg_path.with_extension("png");
    write_png(&png, fig)?;
    Ok(png)
}

/// One named curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// (x, y) points, in plot units.
    pub points: Vec<(f64, f64)>,
    /// Draw as markers instead of a line (measured or sampled data).
    pub markers: bool,
}

/// A line plot: title, axis labels, series, optional log-scale y.
#[derive(Debug, Clone)]
pub struct LinePlot {
    /// Title.
    pub title: String,
    /// x-axis label, with unit.
    pub x_label: String,
    /// y-axis label, with unit.
    pub y_label: String,
    /// Curves.
    pub series: Vec<Series>,
    /// Logarithmic y axis (non-positive values are dropped).
    pub log_y: bool,
}

/// Series colours (matplotlib's tab10, first eight).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

impl LinePlot {
    /// Render to an SVG document (640 × 420 px); see [`write_figure`] for SVG + PNG files.
    ///
    /// # Errors
    /// A message when there is nothing finite to plot or plotters fails.
    pub fn to_svg(&self) -> Result<String, String> {
        to_svg(self)
    }

    fn keep(&self, &(x, y): &(f64, f64)) -> bool {
        x.is_finite() && y.is_finite() && (!self.log_y || y > 0.0)
    }

    /// Mesh, series and legend on a built chart; `y_span` is the linear y range (`None`: log axis).
    fn draw_on<'a, DB: DrawingBackend + 'a, Y>(
        &self,
        mut chart: ChartContext<'a, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, Y>>,
        x_span: f64,
        y_span: Option<f64>,
    ) -> Result<(), String>
    where
        Y: Ranged<ValueType = f64> + plotters::coord::ranged1d::ValueFormatter<f64>,
    {
        let e = draw_err(&self.title);
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(&self.y_label)
            .x_label_formatter(&|v| tick_label(*v, x_span))
            .y_label_formatter(&|v| y_span.map_or_else(|| tick_label_log(*v), |sp| tick_label(*v, sp)))
            .label_style((FONT_FAMILY, text_size::LABEL))
            .axis_desc_style((FONT_FAMILY, text_size::CAPTION))
            .draw()
            .map_err(|x| e(&x))?;
        for (i, s) in self.series.iter().enumerate() {
            let c = PALETTE[i % PALETTE.len()];
            let data: Vec<(f64, f64)> = s.points.iter().copied().filter(|p| self.keep(p)).collect();
            if s.markers {
                chart
                    .draw_series(data.iter().map(|&p| Circle::new(p, 3, c.filled())))
                    .map_err(|x| e(&x))?
                    .label(&s.label)
                    .legend(move |(x, y)| Circle::new((x + 10, y), 3, c.filled()));
            } else {
                chart
                    .draw_series(LineSeries::new(data, c.stroke_width(2)))
                    .map_err(|x| e(&x))?
                    .label(&s.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
            }
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .label_font((FONT_FAMILY, text_size::LABEL))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|x| e(&x))
    }
}

impl Figure for LinePlot {
    fn name(&self) -> &str {
        &self.title
    }

    fn size(&self) -> (u32, u32) {
        (640, 420)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied().filter(|p| self.keep(p)))
            .collect();
        if pts.is_empty() {
            return Err(format!("plot {:?}: no finite points", self.title));
        }
        let (mut x0, mut x1, mut y0, mut y1) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        for &(x, y) in &pts {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            y1 = y0 + if self.log_y { y0 } else { 1.0 };
        }
        let e = draw_err(&self.title);
        let mut builder = ChartBuilder::on(root);
        builder
            .caption(&self.title, (FONT_FAMILY, text_size::TITLE))
            .margin(12)
            .x_label_area_size(44)
            .y_label_area_size(70);
        // Headroom above the data for the legend (upper right), so it never hides a curve: the legend's
        // height over the plotting area's, as a fraction of the data range (linear) or decades (log).
        let (_, h) = self.size();
        let legend_px = 18.0 * self.series.len() as f64 + 14.0;
        let plot_px = f64::from(h) - 24.0 - 30.0 - 44.0;
        let head = legend_px / (plot_px - legend_px).max(1.0);
        if self.log_y {
            let top = y1 * (y1 / y0).powf(head);
            let chart = builder
                .build_cartesian_2d(x0..x1, (y0..top).log_scale())
                .map_err(|x| e(&x))?;
            self.draw_on(chart, x1 - x0, None)
        } else {
            let pad = 0.05 * (y1 - y0);
            let top = y1 + pad + head * (y1 - y0 + pad);
            let chart = builder.build_cartesian_2d(x0..x1, (y0 - pad)..top).map_err(|x| e(&x))?;
            self.draw_on(chart, x1 - x0, Some(top - y0 + pad))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plot() -> LinePlot {
        LinePlot {
            title: "t".into(),
            x_label: "H".into(),
            y_label: "phi".into(),
            series: vec![Series {
                label: "a".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                markers: false,
            }],
            log_y: false,
        }
    }

    #[test]
    fn renders_series_and_rejects_empty() {
        let p = plot();
        let svg = p.to_svg().unwrap();
        assert!(svg.starts_with("<svg"));
        assert!(svg.contains("<polyline"), "the line series is drawn");
        assert!(svg.contains("\nphi\n"), "the y label is written");
        let empty = LinePlot { series: vec![], ..p };
        assert!(empty.to_svg().is_err());
        assert!(to_rgb(&empty).is_err());
    }

    #[test]
    fn png_has_text_and_the_line_colour() {
        // The bitmap shows the series colour (the line is drawn) and dark anti-aliased glyph pixels that are
        // not pure black (the axes are pure black; only rasterised text has grey levels): the bundled font
        // was found and drawn.
        let p = plot();
        let rgb = to_rgb(&p).unwrap();
        let px: Vec<&[u8]> = rgb.chunks_exact(3).collect();
        let c = PALETTE[0];
        assert!(
            px.iter().any(|q| q[0] == c.0 && q[1] == c.1 && q[2] == c.2),
            "series colour present"
        );
        let grey = px
            .iter()
            .filter(|q| q[0] == q[1] && q[1] == q[2] && q[0] > 20 && q[0] < 200)
            .count();
        assert!(grey > 50, "anti-aliased text pixels: {grey}");
    }

    #[test]
    fn tick_labels_drop_float_noise_and_trailing_zeros() {
        assert_eq!(tick_label(-200.0, 720.0), "-200");
        assert_eq!(tick_label(1.8, 1.3), "1.8");
        assert_eq!(tick_label(0.30000000000000004, 1.0), "0.3");
        assert_eq!(tick_label(0.025, 0.2), "0.025");
        assert_eq!(
            tick_label(13.405, 0.005),
            "13.405",
            "fine ticks on a large offset stay distinct"
        );
        assert_eq!(tick_label(-0.0, 1.0), "0");
        assert_eq!(tick_label_log(0.001), "0.001");
        assert_eq!(tick_label_log(1000.0), "1000");
    }

    #[test]
    fn write_figure_writes_both_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let svg = dir.path().join("sub").join("a.svg");
        let png = write_figure(&svg, &plot()).unwrap();
        assert_eq!(png, dir.path().join("sub").join("a.png"));
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let names: Vec<String> = std::fs::read_dir(dir.path().join("sub"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names.len(), 2, "no temp file left: {names:?}");
        // A PNG that cannot be written names the file.
        let blocked = dir.path().join("blocked");
        std::fs::write(&blocked, b"a file, not a directory").unwrap();
        let e = write_png(&blocked.join("b.png"), &plot()).unwrap_err();
        assert!(e.to_string().contains("b.png"), "{e}");
    }
}

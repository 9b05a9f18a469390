//! Line charts to PNG, and the same data to CSV, for glossy's figures and benchmark sweeps.
//!
//! One call draws a chart: [`line_chart_png`] (or [`line_chart_rgb`] for the pixels) takes a
//! [`Chart`] (title, axis labels, linear or log axes, size) and a slice of [`Series`] (a name and
//! `(x, y)` points) and writes a PNG with a legend. [`write_csv`] writes the same series as one long
//! table (`series,x,y`). Both write atomically: to a temporary file next to the target, renamed
//! once complete, so a failure never leaves a half-written file.
//!
//! Text is drawn with DejaVu Sans compiled into the crate (through `plotters`' `ab_glyph` feature),
//! so no system font library (fontconfig, freetype) is needed. Licence: `fonts/DejaVuSans-LICENSE.txt`.
//!
//! ```no_run
//! use glossy_plot::{line_chart_png, write_csv, Axis, Chart, Series};
//! let series = vec![Series::new("y = x^2", (1..=10).map(|i| (i as f64, (i * i) as f64)))];
//! let chart = Chart::new("Squares", Axis::linear("x"), Axis::log("x^2"));
//! line_chart_png("squares.png".as_ref(), &chart, &series)?;
//! write_csv("squares.csv".as_ref(), "x", "x^2", &series)?;
//! # Ok::<(), glossy_plot::PlotError>(())
//! ```

use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The font every chart's text is set in (DejaVu Sans, Bitstream Vera licence).
static FONT_TTF: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");
/// Family name the font is registered under with `plotters`.
const FONT_FAMILY: &str = "sans-serif";

/// What can go wrong when drawing or writing a chart.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// No series, or no points in any series: there is nothing to draw or to scale the axes to.
    #[error("nothing to plot: no series has any point")]
    Empty,
    /// A point has a NaN or infinite coordinate.
    #[error("series `{series}`: point {index} ({x}, {y}) is not finite")]
    NotFinite {
        /// Name of the series.
        series: String,
        /// Index of the point in the series.
        index: usize,
        /// Its x value.
        x: f64,
        /// Its y value.
        y: f64,
    },
    /// A value on a logarithmic axis is zero or negative.
    #[error("series `{series}`: point {index} has {axis} = {value}, which a log axis cannot show")]
    NotPositiveOnLogAxis {
        /// Name of the series.
        series: String,
        /// Index of the point in the series.
        index: usize,
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// The offending value.
        value: f64,
    },
    /// An explicit axis range is empty, reversed, not finite, or not positive on a log axis.
    #[error("{axis} axis range {min}..{max} is not usable")]
    BadRange {
        /// `"x"` or `"y"`.
        axis: &'static str,
        /// Lower end.
        min: f64,
        /// Upper end.
        max: f64,
    },
    /// The chart is too small to hold its title, labels and plot area (below 200x150 pixels).
    #[error("chart size {width}x{height} is below the minimum of 200x150 pixels")]
    TooSmall {
        /// Requested width in pixels.
        width: u32,
        /// Requested height in pixels.
        height: u32,
    },
    /// The drawing library failed (a backend error; should not happen with the bitmap backend).
    #[error("drawing the chart: {0}")]
    Draw(String),
    /// The output path has no file name or its folder does not exist.
    #[error("cannot write `{path}`: {reason}")]
    BadPath {
        /// The path asked for.
        path: PathBuf,
        /// Why it cannot be written.
        reason: String,
    },
    /// Creating, writing or renaming the output file failed.
    #[error("cannot write `{path}`: {source}")]
    Io {
        /// The path asked for.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// Encoding the PNG failed.
    #[error("cannot encode `{path}` as PNG: {source}")]
    Encode {
        /// The path asked for.
        path: PathBuf,
        /// The underlying error.
        source: image::ImageError,
    },
}

/// One line of a chart: a legend name and its points in drawing order.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry. An empty name draws the line without a legend entry, in the colour of the
    /// named series before it (for many lines of one kind under one entry).
    pub name: String,
    /// `(x, y)` points, joined by straight segments in this order.
    pub points: Vec<(f64, f64)>,
}

impl Series {
    /// A series from a name and any iterator of points.
    pub fn new(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Self {
            name: name.into(),
            points: points.into_iter().collect(),
        }
    }
}

/// Linear or logarithmic (base 10) axis.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced decades; every value on the axis must be positive.
    Log,
}

/// One axis: its label, scale and (optionally) a fixed range.
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Label under (x) or beside (y) the axis, with units, e.g. `"distance d (m)"`.
    pub label: String,
    /// Linear or log.
    pub scale: Scale,
    /// Fixed `(min, max)`; `None` fits the data (linear axes with 5% margin, log axes to the data).
    pub range: Option<(f64, f64)>,
}

impl Axis {
    /// A linear axis fitted to the data.
    pub fn linear(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            scale: Scale::Linear,
            range: None,
        }
    }

    /// A log axis fitted to the data.
    pub fn log(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            scale: Scale::Log,
            range: None,
        }
    }

    /// The same axis with a fixed range.
    pub fn with_range(mut self, min: f64, max: f64) -> Self {
        self.range = Some((min, max));
        self
    }
}

/// Where the legend goes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LegendPosition {
    /// Inside the plot area, top right.
    #[default]
    UpperRight,
    /// Inside the plot area, top left.
    UpperLeft,
    /// Inside the plot area, bottom right.
    LowerRight,
    /// Inside the plot area, bottom left.
    LowerLeft,
}

/// A line chart's frame: everything but the data.
#[derive(Clone, Debug, PartialEq)]
pub struct Chart {
    /// Title above the plot.
    pub title: String,
    /// Horizontal axis.
    pub x: Axis,
    /// Vertical axis.
    pub y: Axis,
    /// Image size in pixels, `(width, height)`; at least 200x150. Default 800x600.
    pub size: (u32, u32),
    /// Legend placement.
    pub legend: LegendPosition,
}

impl Chart {
    /// An 800x600 chart with the legend at the upper right.
    pub fn new(title: impl Into<String>, x: Axis, y: Axis) -> Self {
        Self {
            title: title.into(),
            x,
            y,
            size: (800, 600),
            legend: LegendPosition::UpperRight,
        }
    }

    /// The same chart at another size.
    pub fn with_size(mut self, width: u32, height: u32) -> Self {
        self.size = (width, height);
        self
    }

    /// The same chart with the legend elsewhere.
    pub fn with_legend(mut self, legend: LegendPosition) -> Self {
        self.legend = legend;
        self
    }
}

/// Colours of successive series (Tableau 10: distinguishable, and in print).
const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// The colour of the `index`-th colour slot (cycling through ten), as `[r, g, b]`. The first
/// series takes slot 0 and every further *named* series the next slot; an unnamed series keeps
/// the slot of the series before it.
pub fn series_color(index: usize) -> [u8; 3] {
    let c = PALETTE[index % PALETTE.len()];
    [c.0, c.1, c.2]
}

fn register_font() -> Result<(), PlotError> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FONT_FAMILY, FontStyle::Normal, FONT_TTF)
                .map_err(|_| "the built-in font is not a valid TrueType font".to_string())
        })
        .clone()
        .map_err(PlotError::Draw)
}

/// Checks the points and returns the data's `(x_min, x_max, y_min, y_max)`.
fn data_bounds(chart: &Chart, series: &[Series]) -> Result<[f64; 4], PlotError> {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for s in series {
        for (index, &(x, y)) in s.points.iter().enumerate() {
            if !x.is_finite() || !y.is_finite() {
                return Err(PlotError::NotFinite {
                    series: s.name.clone(),
                    index,
                    x,
                    y,
                });
            }
            for (axis, value, scale) in [("x", x, chart.x.scale), ("y", y, chart.y.scale)] {
                if scale == Scale::Log && value <= 0.0 {
                    return Err(PlotError::NotPositiveOnLogAxis {
                        series: s.name.clone(),
                        index,
                        axis,
                        value,
                    });
                }
            }
            b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
        }
    }
    if b[0] > b[1] {
        return Err(PlotError::Empty);
    }
    Ok(b)
}

/// The range an axis spans: the fixed one (checked) or the data's with a margin.
fn axis_range(
    axis: &Axis,
    name: &'static str,
    data_min: f64,
    data_max: f64,
) -> Result<(f64, f64), PlotError> {
    if let Some((min, max)) = axis.range {
        let ok = min.is_finite()
            && max.is_finite()
            && min < max
            && (axis.scale == Scale::Linear || min > 0.0);
        if !ok {
            return Err(PlotError::BadRange {
                axis: name,
                min,
                max,
            });
        }
        return Ok((min, max));
    }
    Ok(match axis.scale {
        Scale::Linear => {
            // A flat series still needs a non-empty range.
            let span = if data_max > data_min {
                data_max - data_min
            } else {
                data_min.abs().max(1.0)
            };
            (data_min - 0.05 * span, data_max + 0.05 * span)
        }
        Scale::Log => {
            if data_max > data_min {
                (data_min, data_max)
            } else {
                (data_min / 2.0, data_max * 2.0)
            }
        }
    })
}

/// Draws `series` on `chart` into an RGB8 image (row-major, `width * height * 3` bytes).
pub fn line_chart_rgb(chart: &Chart, series: &[Series]) -> Result<image::RgbImage, PlotError> {
    let (width, height) = chart.size;
    if width < 200 || height < 150 {
        return Err(PlotError::TooSmall { width, height });
    }
    let b = data_bounds(chart, series)?;
    let x = axis_range(&chart.x, "x", b[0], b[1])?;
    let y = axis_range(&chart.y, "y", b[2], b[3])?;
    register_font()?;
    let mut buffer = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut buffer, (width, height)).into_drawing_area();
        match (chart.x.scale, chart.y.scale) {
            (Scale::Linear, Scale::Linear) => draw(&root, chart, series, x.0..x.1, y.0..y.1),
            (Scale::Log, Scale::Linear) => {
                draw(&root, chart, series, (x.0..x.1).log_scale(), y.0..y.1)
            }
            (Scale::Linear, Scale::Log) => {
                draw(&root, chart, series, x.0..x.1, (y.0..y.1).log_scale())
            }
            (Scale::Log, Scale::Log) => draw(
                &root,
                chart,
                series,
                (x.0..x.1).log_scale(),
                (y.0..y.1).log_scale(),
            ),
        }?;
        root.present()
            .map_err(|e| PlotError::Draw(format!("{e:?}")))?;
    }
    image::RgbImage::from_raw(width, height, buffer)
        .ok_or_else(|| PlotError::Draw("pixel buffer has the wrong size".into()))
}

/// A tick value without trailing zeros: `2`, `0.25`, `1e-5`, `1.5e6`.
fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e6).contains(&a) {
        let s = format!("{v:.2e}");
        // "1.50e6" -> "1.5e6", "1.00e-5" -> "1e-5"
        return match s.split_once('e') {
            Some((m, e)) => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
            None => s,
        };
    }
    let s = format!("{v:.4}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

fn draw<X, Y>(
    root: &DrawingArea<BitMapBackend<'_>, plotters::coord::Shift>,
    chart: &Chart,
    series: &[Series],
    x_spec: X,
    y_spec: Y,
) -> Result<(), PlotError>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let err = |e: &dyn std::fmt::Debug| PlotError::Draw(format!("{e:?}"));
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (_, height) = chart.size;
    // Text scales with the image so small charts stay legible and large ones balanced.
    let text_px = (height as f64 / 32.0).clamp(11.0, 28.0);
    let mut ctx = ChartBuilder::on(root)
        .caption(&chart.title, (FONT_FAMILY, text_px * 1.3))
        .margin(text_px * 0.8)
        .x_label_area_size(text_px * 3.2)
        .y_label_area_size(text_px * 4.5)
        .build_cartesian_2d(x_spec, y_spec)
        .map_err(|e| err(&e))?;
    ctx.configure_mesh()
        .x_desc(&chart.x.label)
        .y_desc(&chart.y.label)
        .label_style((FONT_FAMILY, text_px * 0.85))
        .axis_desc_style((FONT_FAMILY, text_px))
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()
        .map_err(|e| err(&e))?;
    let stroke = (height / 250).clamp(2, 5);
    let mut any_named = false;
    // Colour index: advances with each named series; unnamed ones share the previous colour.
    let mut color_index = 0usize;
    for (i, s) in series.iter().enumerate() {
        if i > 0 && !s.name.is_empty() {
            color_index += 1;
        }
        let color = PALETTE[color_index % PALETTE.len()];
        let style = ShapeStyle::from(&color).stroke_width(stroke);
        // A lone point is invisible as a line: mark it.
        if s.points.len() == 1 {
            ctx.draw_series(PointSeries::of_element(
                s.points.iter().copied(),
                stroke * 3,
                style.filled(),
                &|c, r, st| Circle::new(c, r, st),
            ))
            .map_err(|e| err(&e))?;
        }
        let drawn = ctx
            .draw_series(LineSeries::new(s.points.iter().copied(), style))
            .map_err(|e| err(&e))?;
        if !s.name.is_empty() {
            any_named = true;
            let legend_w = (text_px * 1.5) as i32;
            drawn
                .label(&s.name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + legend_w, y)], style));
        }
    }
    if any_named {
        let position = match chart.legend {
            LegendPosition::UpperRight => SeriesLabelPosition::UpperRight,
            LegendPosition::UpperLeft => SeriesLabelPosition::UpperLeft,
            LegendPosition::LowerRight => SeriesLabelPosition::LowerRight,
            LegendPosition::LowerLeft => SeriesLabelPosition::LowerLeft,
        };
        ctx.configure_series_labels()
            .position(position)
            // Room for the swatch drawn by each series' legend closure, plus a gap before the text.
            .legend_area_size((text_px * 2.0) as u32)
            .label_font((FONT_FAMILY, text_px * 0.85))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .draw()
            .map_err(|e| err(&e))?;
    }
    Ok(())
}

/// A temporary file next to `target`, renamed onto it by [`Pending::commit`], removed if dropped.
struct Pending {
    temp: PathBuf,
    target: PathBuf,
    done: bool,
}

impl Pending {
    fn new(target: &Path) -> Result<Self, PlotError> {
        let bad = |reason: &str| PlotError::BadPath {
            path: target.to_path_buf(),
            reason: reason.to_string(),
        };
        let name = target.file_name().ok_or_else(|| bad("no file name"))?;
        let dir = match target.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !dir.is_dir() {
            return Err(bad(&format!("folder `{}` does not exist", dir.display())));
        }
        let temp = dir.join(format!(
            ".{}.{}.partial",
            name.to_string_lossy(),
            std::process::id()
        ));
        Ok(Self {
            temp,
            target: target.to_path_buf(),
            done: false,
        })
    }

    fn io(&self, source: std::io::Error) -> PlotError {
        PlotError::Io {
            path: self.target.clone(),
            source,
        }
    }

    fn commit(mut self) -> Result<(), PlotError> {
        std::fs::rename(&self.temp, &self.target).map_err(|e| self.io(e))?;
        self.done = true;
        Ok(())
    }
}

impl Drop for Pending {
    fn drop(&mut self) {
        if !self.done {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Draws `series` on `chart` and writes it to `path` as PNG (atomically).
pub fn line_chart_png(path: &Path, chart: &Chart, series: &[Series]) -> Result<(), PlotError> {
    let pixels = line_chart_rgb(chart, series)?;
    let pending = Pending::new(path)?;
    pixels
        .save_with_format(&pending.temp, image::ImageFormat::Png)
        .map_err(|source| PlotError::Encode {
            path: path.to_path_buf(),
            source,
        })?;
    pending.commit()
}

/// One CSV field, quoted where it holds a comma, quote or line break (RFC 4180).
fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The CSV text [`write_csv`] writes: header `series,<x_label>,<y_label>`, then one row per point,
/// series after series, values in Rust's shortest round-trip notation.
pub fn csv_string(x_label: &str, y_label: &str, series: &[Series]) -> String {
    let mut out = format!("series,{},{}\n", csv_field(x_label), csv_field(y_label));
    for s in series {
        let name = csv_field(&s.name);
        for (x, y) in &s.points {
            out.push_str(&format!("{name},{x},{y}\n"));
        }
    }
    out
}

/// Writes `series` to `path` as CSV (see [`csv_string`]), atomically.
pub fn write_csv(
    path: &Path,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PlotError> {
    let pending = Pending::new(path)?;
    let text = csv_string(x_label, y_label, series);
    let mut file = std::fs::File::create(&pending.temp).map_err(|e| pending.io(e))?;
    file.write_all(text.as_bytes())
        .and_then(|()| file.sync_all())
        .map_err(|e| pending.io(e))?;
    drop(file);
    pending.commit()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn squares() -> Vec<Series> {
        vec![
            Series::new("x^2", (1..=20).map(|i| (i as f64, (i * i) as f64))),
            Series::new("2x", (1..=20).map(|i| (i as f64, 2.0 * i as f64))),
        ]
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("glossy-plot-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    /// Pixels close to `color` (lines are anti-aliased, so exact matches are few).
    fn coloured(img: &image::RgbImage, color: [u8; 3]) -> usize {
        img.pixels()
            .filter(|p| {
                p.0.iter()
                    .zip(color)
                    .all(|(&a, b)| (a as i32 - b as i32).abs() <= 24)
            })
            .count()
    }

    #[test]
    fn draws_every_series_in_its_colour_on_white() {
        for (xs, ys) in [
            (Scale::Linear, Scale::Linear),
            (Scale::Log, Scale::Linear),
            (Scale::Linear, Scale::Log),
            (Scale::Log, Scale::Log),
        ] {
            let x = Axis {
                scale: xs,
                ..Axis::linear("x (m)")
            };
            let y = Axis {
                scale: ys,
                ..Axis::linear("y")
            };
            let img =
                line_chart_rgb(&Chart::new("t", x, y).with_size(400, 300), &squares()).unwrap();
            assert_eq!(img.dimensions(), (400, 300));
            assert_eq!(img.get_pixel(0, 0).0, [255, 255, 255]);
            for i in 0..2 {
                let n = coloured(&img, series_color(i));
                assert!(n > 100, "{xs:?}/{ys:?} series {i}: {n} pixels");
            }
            assert_eq!(coloured(&img, series_color(2)), 0);
            // Text was rendered: some dark pixels (title, ticks, labels).
            assert!(img.pixels().filter(|p| p.0.iter().all(|&c| c < 80)).count() > 200);
        }
    }

    #[test]
    fn log_axis_changes_where_the_line_runs() {
        let lin = line_chart_rgb(
            &Chart::new("t", Axis::linear("x"), Axis::linear("y")).with_size(400, 300),
            &squares()[..1],
        )
        .unwrap();
        let log = line_chart_rgb(
            &Chart::new("t", Axis::linear("x"), Axis::log("y")).with_size(400, 300),
            &squares()[..1],
        )
        .unwrap();
        // On a linear y axis x^2 hugs the bottom for small x; on a log axis it rises steadily, so in
        // the middle column the line is higher up (smaller row) on the log chart.
        let row_at = |img: &image::RgbImage, col: u32| {
            (0..img.height()).find(|&r| {
                let p = img.get_pixel(col, r).0;
                p.iter()
                    .zip(series_color(0))
                    .all(|(&a, b)| (a as i32 - b as i32).abs() <= 24)
            })
        };
        let (a, b) = (row_at(&lin, 200).unwrap(), row_at(&log, 200).unwrap());
        assert!(b + 30 < a, "linear row {a}, log row {b}");
    }

    #[test]
    fn rejects_bad_data_with_a_clear_error() {
        let chart = Chart::new("t", Axis::linear("x"), Axis::log("y"));
        let zero = [Series::new("z", [(1.0, 0.0)])];
        assert!(matches!(
            line_chart_rgb(&chart, &zero),
            Err(PlotError::NotPositiveOnLogAxis { axis: "y", .. })
        ));
        let nan = [Series::new("n", [(f64::NAN, 1.0)])];
        assert!(matches!(
            line_chart_rgb(&chart, &nan),
            Err(PlotError::NotFinite { .. })
        ));
        assert!(matches!(line_chart_rgb(&chart, &[]), Err(PlotError::Empty)));
        assert!(matches!(
            line_chart_rgb(&chart, &[Series::new("e", [])]),
            Err(PlotError::Empty)
        ));
        let reversed = Chart::new(
            "t",
            Axis::linear("x").with_range(2.0, 1.0),
            Axis::linear("y"),
        );
        assert!(matches!(
            line_chart_rgb(&reversed, &squares()),
            Err(PlotError::BadRange { axis: "x", .. })
        ));
        let small = Chart::new("t", Axis::linear("x"), Axis::linear("y")).with_size(100, 100);
        assert!(matches!(
            line_chart_rgb(&small, &squares()),
            Err(PlotError::TooSmall { .. })
        ));
    }

    #[test]
    fn single_points_and_flat_lines_are_drawn() {
        let chart = Chart::new("t", Axis::linear("x"), Axis::linear("y")).with_size(300, 200);
        let img = line_chart_rgb(&chart, &[Series::new("p", [(1.0, 1.0)])]).unwrap();
        assert!(coloured(&img, series_color(0)) > 10);
        let flat = [Series::new("", [(0.0, 3.0), (1.0, 3.0)])];
        let img = line_chart_rgb(&chart, &flat).unwrap();
        assert!(coloured(&img, series_color(0)) > 100);
    }

    #[test]
    fn unnamed_series_share_the_colour_of_the_named_one_before() {
        let chart = Chart::new("t", Axis::linear("x"), Axis::linear("y")).with_size(400, 300);
        let s = [
            Series::new("a", [(0.0, 0.0), (1.0, 1.0)]),
            Series::new("", [(0.0, 1.0), (1.0, 0.0)]),
            Series::new("b", [(0.0, 0.5), (1.0, 0.5)]),
        ];
        let img = line_chart_rgb(&chart, &s).unwrap();
        assert!(coloured(&img, series_color(0)) > 200);
        assert!(coloured(&img, series_color(1)) > 100);
        assert_eq!(coloured(&img, series_color(2)), 0);
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick_label(2.0), "2");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(-40.0), "-40");
        assert_eq!(tick_label(1e-5), "1e-5");
        assert_eq!(tick_label(1.5e6), "1.5e6");
        assert_eq!(tick_label(0.0), "0");
    }

    #[test]
    fn png_and_csv_are_written_atomically() {
        let dir = temp_dir("write");
        let png = dir.join("c.png");
        let chart = Chart::new("t", Axis::linear("x"), Axis::linear("y")).with_size(320, 240);
        line_chart_png(&png, &chart, &squares()).unwrap();
        let back = image::open(&png).unwrap().to_rgb8();
        assert_eq!(back, line_chart_rgb(&chart, &squares()).unwrap());
        let csv = dir.join("c.csv");
        write_csv(&csv, "x (m)", "y, \"value\"", &squares()).unwrap();
        let text = std::fs::read_to_string(&csv).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "series,x (m),\"y, \"\"value\"\"\"");
        assert_eq!(lines[1], "x^2,1,1");
        assert_eq!(lines[21], "2x,1,2");
        assert_eq!(lines.len(), 41);
        // Failure leaves nothing behind, success leaves only the targets.
        assert!(line_chart_png(&dir.join("bad.png"), &chart, &[]).is_err());
        assert!(write_csv(&dir.join("no/such/dir.csv"), "x", "y", &squares()).is_err());
        let mut names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["c.csv", "c.png"]);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

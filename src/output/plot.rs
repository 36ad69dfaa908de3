//! Report-ready plots of frequency-response curves, written as SVG (text as outlines) and PNG
//! (text rasterised from the embedded DejaVu Sans), from one description.

use super::svg::SvgBackend;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::sync::Once;
use thiserror::Error;

/// Errors while drawing a plot.
#[derive(Debug, Error)]
pub enum PlotError {
    /// No point of the figure is finite (with y > 0 on a log axis).
    #[error("plot '{title}' has no finite data to draw")]
    NoData {
        /// The plot's title.
        title: String,
    },
    /// The plotting backend failed; the text is its message.
    #[error("drawing failed: {0}")]
    Draw(String),
    /// Encoding the PNG image failed; the text is the encoder's message.
    #[error("PNG encoding failed: {0}")]
    Png(String),
}

/// How a series is stroked.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LineStyle {
    /// A continuous line.
    Solid,
    /// Dashed: the unstable stretches of a branch (the legend says so once).
    Dashed,
    /// Finely dashed, with a legend entry of its own and no "unstable" meaning (a second kind
    /// of curve drawn over the first, such as branch points over folds).
    Dotted,
    /// The closed polygon through the points, filled in a light tint of the colour (a region,
    /// such as a bistable one); draw it before the lines over it.
    Filled,
}

/// One curve. Series that share a `label` share one legend entry; give the stretches of one
/// branch the same colour.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text; series with the same label share one entry (empty: no entry).
    pub label: String,
    /// The points `(x, y)` in the axes' units; non-finite ones, and y ≤ 0 on a log axis, are
    /// skipped.
    pub points: Vec<(f64, f64)>,
    /// Index into the palette.
    pub color: usize,
    /// How the line is stroked (or the region filled).
    pub style: LineStyle,
}

/// A set of marked points (for example the folds).
#[derive(Debug, Clone)]
pub struct Markers {
    /// Legend text (empty: no entry).
    pub label: String,
    /// The points `(x, y)` in the axes' units; non-finite ones, and y ≤ 0 on a log axis, are
    /// skipped.
    pub points: Vec<(f64, f64)>,
    /// How the points are drawn.
    pub shape: MarkerShape,
}

/// Marker glyphs: red circles for folds, purple triangles for other bifurcations, green
/// crosses for samples such as a time-domain sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MarkerShape {
    /// A circle (folds, drawn red).
    Circle,
    /// A triangle (other bifurcations, drawn purple).
    Triangle,
    /// A cross (samples, drawn green).
    Cross,
}

impl Markers {
    /// Red circles at the folds, labelled `fold` when there are any.
    pub fn folds(points: Vec<(f64, f64)>) -> Self {
        Self {
            label: if points.is_empty() {
                String::new()
            } else {
                "fold".into()
            },
            points,
            shape: MarkerShape::Circle,
        }
    }
}

/// A two-dimensional line plot.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title above the plot.
    pub title: String,
    /// Label of the x axis, with its unit.
    pub x_label: String,
    /// Label of the y axis, with its unit.
    pub y_label: String,
    /// The curves, drawn in order.
    pub series: Vec<Series>,
    /// The marked point sets, drawn over the curves.
    pub markers: Vec<Markers>,
    /// Fixed axis ranges; `None` fits the data.
    pub x_range: Option<(f64, f64)>,
    /// Fixed y-axis range `(min, max)`; `None` fits the data.
    pub y_range: Option<(f64, f64)>,
    /// Logarithmic y axis.
    pub log_y: bool,
}

/// Pixel size of every figure.
pub const SIZE: (u32, u32) = (1100, 700);

/// A colour-blind-safe palette (Okabe–Ito), darkest first.
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 0, 0),
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(240, 228, 66),
];

/// The colour of palette entry `i`.
pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Registers the embedded DejaVu Sans for every style (once); PNG text needs it.
pub(crate) fn register_fonts() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            let _ = plotters::style::register_font("sans-serif", style, dejavu::sans::regular());
        }
    });
}

/// An `(x, y)` pair of axis ranges.
type Ranges = ((f64, f64), (f64, f64));

#[expect(
    clippy::float_cmp,
    reason = "an axis range of zero width (equal ends) is widened"
)]
fn ranges(fig: &Figure) -> Result<Ranges, PlotError> {
    let mut xs = (f64::INFINITY, f64::NEG_INFINITY);
    let mut ys = (f64::INFINITY, f64::NEG_INFINITY);
    let all = fig
        .series
        .iter()
        .flat_map(|s| s.points.iter())
        .chain(fig.markers.iter().flat_map(|m| m.points.iter()));
    for &(x, y) in all {
        if x.is_finite() && y.is_finite() && (!fig.log_y || y > 0.0) {
            xs = (xs.0.min(x), xs.1.max(x));
            ys = (ys.0.min(y), ys.1.max(y));
        }
    }
    if !(xs.0.is_finite() && ys.0.is_finite()) {
        return Err(PlotError::NoData {
            title: fig.title.clone(),
        });
    }
    // Headroom above the data for the legend: about 7 % of the height per entry.
    let mut labels: Vec<&str> = fig
        .series
        .iter()
        .map(|s| s.label.as_str())
        .filter(|l| !l.is_empty())
        .collect();
    labels.sort_unstable();
    labels.dedup();
    let entries = labels.len()
        + fig
            .markers
            .iter()
            .filter(|m| !m.label.is_empty() && !m.points.is_empty())
            .count()
        + usize::from(fig.series.iter().any(|s| s.style == LineStyle::Dashed));
    let room = 1.05 + 0.075 * entries as f64;
    let x = fig.x_range.unwrap_or(xs);
    let mut y = fig.y_range.unwrap_or(if fig.log_y {
        (ys.0 / 1.5, ys.1 * room.powi(6))
    } else {
        (ys.0.min(0.0), ys.1 * room)
    });
    let x = if x.0 == x.1 {
        (x.0 - 0.5, x.1 + 0.5)
    } else {
        x
    };
    if y.0 == y.1 {
        y = (y.0 - 0.5, y.1 + 0.5);
    }
    Ok((x, y))
}

fn draw_err<E: std::error::Error>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn draw_on<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, fig: &Figure) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let ((x0, x1), (y0, y1)) = ranges(fig)?;
    let plot_width = f64::from(root.dim_in_pixel().0) - 2.0 * MARGIN - Y_LABEL_AREA;
    let x_ticks = x_tick_count(x0, x1, plot_width);
    let mut builder = ChartBuilder::on(&root);
    builder
        .caption(&fig.title, ("sans-serif", 26))
        .margin(MARGIN as u32)
        .x_label_area_size(62)
        .y_label_area_size(Y_LABEL_AREA as u32);
    if fig.log_y {
        let mut chart = builder
            .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(&fig.x_label)
            .y_desc(&fig.y_label)
            .label_style(("sans-serif", 17))
            .axis_desc_style(("sans-serif", 20))
            .light_line_style(RGBColor(235, 235, 235))
            .x_labels(x_ticks)
            .y_label_formatter(&|v| format!("{v:.1e}"))
            .x_label_formatter(&|v| short_number(*v))
            .draw()
            .map_err(draw_err)?;
        draw_series(&mut chart, fig)?;
    } else {
        let mut chart = builder
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(&fig.x_label)
            .y_desc(&fig.y_label)
            .label_style(("sans-serif", 17))
            .axis_desc_style(("sans-serif", 20))
            .light_line_style(RGBColor(235, 235, 235))
            .x_labels(x_ticks)
            .y_label_formatter(&|v| short_number(*v))
            .x_label_formatter(&|v| short_number(*v))
            .draw()
            .map_err(draw_err)?;
        draw_series(&mut chart, fig)?;
    }
    Ok(())
}

/// Margin around a chart (px).
const MARGIN: f64 = 18.0;
/// Width of the y-axis label area (px).
const Y_LABEL_AREA: f64 = 100.0;
/// Size of the tick labels (px), as the mesh sets it.
const TICK_LABEL_SIZE: f32 = 17.0;
/// Least free space between two x tick labels (px), about one digit.
const TICK_GAP: f64 = 12.0;

/// Width (px) of `text` in the embedded DejaVu Sans at `size` px, kerning included, as the
/// backends lay it out.
fn text_width(text: &str, size: f32) -> f64 {
    use ab_glyph::{Font, ScaleFont};
    let font = super::svg::font();
    let sf = font.as_scaled(size);
    let mut x = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let g = sf.glyph_id(c);
        if let Some(p) = prev {
            x += sf.kern(p, g);
        }
        x += sf.h_advance(g);
        prev = Some(g);
    }
    f64::from(x)
}

/// Most x tick labels on an axis `x0..x1` drawn `plot_width` px wide, so that no two labels
/// touch: plotters places at most n labels at a step s > (x1 − x0)/n (a count
/// `⌊(x1 − x0)/s⌋ + 1 ≤ n`), so their centres lie more than `plot_width/n` apart, and n is
/// the largest (at most plotters' default of 10) for which that spacing holds the widest
/// label and [`TICK_GAP`]. The widest label is bounded by [`short_number`] of the end of
/// largest magnitude with a minus sign and the decimals of the finest step that can occur,
/// one more than those of (x1 − x0)/n (a step 2.5·10^k has one more than 10^k).
pub(crate) fn x_tick_count(x0: f64, x1: f64, plot_width: f64) -> usize {
    let span = (x1 - x0).abs();
    let big = x0.abs().max(x1.abs());
    (2..=10)
        .rev()
        .find(|&n| {
            let label = if (1e-3..1e5).contains(&big) && span > 0.0 {
                let decimals = (1.0 - (span / n as f64).log10().floor()).max(0.0) as usize;
                format!("-{big:.decimals$}")
            } else {
                format!("{:.2e}", -big)
            };
            plot_width / n as f64 >= text_width(&label, TICK_LABEL_SIZE) + TICK_GAP
        })
        .unwrap_or(2)
}

/// A tick label with no more digits than needed.
fn short_number(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn draw_series<'a, DB, X, Y>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<X, Y>>,
    fig: &Figure,
) -> Result<(), PlotError>
where
    DB: DrawingBackend + 'a,
    DB::ErrorType: 'static,
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let mut labelled: Vec<String> = Vec::new();
    for s in &fig.series {
        let color = palette(s.color);
        let style = ShapeStyle::from(&color).stroke_width(2);
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!fig.log_y || *y > 0.0))
            .collect();
        if pts.len() < 2 {
            continue;
        }
        let first_of_label = !s.label.is_empty() && !labelled.contains(&s.label);
        match s.style {
            LineStyle::Solid => {
                let ann = chart
                    .draw_series(LineSeries::new(pts, style))
                    .map_err(draw_err)?;
                if first_of_label {
                    ann.label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                }
            }
            LineStyle::Filled => {
                let tint = color.mix(0.25);
                let ann = chart
                    .draw_series(std::iter::once(Polygon::new(pts, tint.filled())))
                    .map_err(draw_err)?;
                if first_of_label {
                    ann.label(s.label.clone()).legend(move |(x, y)| {
                        Rectangle::new([(x, y - 6), (x + 24, y + 6)], tint.filled())
                    });
                }
            }
            LineStyle::Dashed => {
                let ann = chart
                    .draw_series(DashedLineSeries::new(pts, 9, 7, style))
                    .map_err(draw_err)?;
                if first_of_label {
                    ann.label(s.label.clone())
                        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], style));
                }
            }
            LineStyle::Dotted => {
                let fine = ShapeStyle::from(&color).stroke_width(3);
                let ann = chart
                    .draw_series(DashedLineSeries::new(pts, 3, 6, fine))
                    .map_err(draw_err)?;
                if first_of_label {
                    ann.label(s.label.clone()).legend(move |(x, y)| {
                        plotters::element::DashedPathElement::new(
                            vec![(x, y), (x + 24, y)],
                            3,
                            4,
                            fine,
                        )
                    });
                }
            }
        }
        if first_of_label {
            labelled.push(s.label.clone());
        }
    }
    if fig
        .series
        .iter()
        .any(|s| s.style == LineStyle::Dashed && s.points.len() > 1)
    {
        let grey = RGBColor(90, 90, 90);
        let style = ShapeStyle::from(&grey).stroke_width(2);
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(draw_err)?
            .label("dashed: unstable")
            .legend(move |(x, y)| {
                plotters::element::DashedPathElement::new(vec![(x, y), (x + 24, y)], 6, 4, style)
            });
        labelled.push("dashed: unstable".into());
    }
    for m in &fig.markers {
        let pts: Vec<(f64, f64)> = m
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!fig.log_y || *y > 0.0))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let (color, shape) = match m.shape {
            MarkerShape::Circle => (RGBColor(200, 0, 0), MarkerShape::Circle),
            MarkerShape::Cross => (RGBColor(0, 130, 60), MarkerShape::Cross),
            MarkerShape::Triangle => (RGBColor(120, 0, 160), MarkerShape::Triangle),
        };
        let style = ShapeStyle::from(&color).stroke_width(2);
        let glyph = move |c: (i32, i32)| -> DynElement<'static, _, _> {
            match shape {
                MarkerShape::Circle => Circle::new(c, 6, style).into_dyn(),
                MarkerShape::Cross => Cross::new(c, 5, style).into_dyn(),
                MarkerShape::Triangle => TriangleMarker::new(c, 7, style).into_dyn(),
            }
        };
        let ann = chart
            .draw_series(pts.into_iter().map(|p| EmptyElement::at(p) + glyph((0, 0))))
            .map_err(draw_err)?;
        if !m.label.is_empty() {
            ann.label(m.label.clone())
                .legend(move |(x, y)| glyph((x + 12, y)));
            labelled.push(m.label.clone());
        }
    }
    if !labelled.is_empty() {
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 17))
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(160, 160, 160))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(draw_err)?;
    }
    Ok(())
}

/// Pixel size of a canvas of `n` panels side by side.
pub fn canvas_size(n: usize) -> (u32, u32) {
    match n {
        0 | 1 => SIZE,
        2 => (1600, 650),
        n => (560 * n as u32, 600),
    }
}

fn draw_panels<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figs: &[Figure],
) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(draw_err)?;
    let areas = root.split_evenly((1, figs.len().max(1)));
    for (area, fig) in areas.into_iter().zip(figs) {
        draw_on(area, fig)?;
    }
    root.present().map_err(draw_err)?;
    Ok(())
}

/// The figure as an SVG document.
pub fn svg(fig: &Figure) -> Result<String, PlotError> {
    svg_panels(std::slice::from_ref(fig))
}

/// Figures side by side as one SVG document.
pub fn svg_panels(figs: &[Figure]) -> Result<String, PlotError> {
    register_fonts();
    let (w, h) = canvas_size(figs.len());
    let mut out = String::new();
    {
        let root = SvgBackend::new(&mut out, w, h).into_drawing_area();
        draw_panels(root, figs)?;
    }
    Ok(out)
}

/// The figure as a PNG file.
pub fn png(fig: &Figure) -> Result<Vec<u8>, PlotError> {
    png_panels(std::slice::from_ref(fig))
}

/// Figures side by side as one PNG file.
pub fn png_panels(figs: &[Figure]) -> Result<Vec<u8>, PlotError> {
    register_fonts();
    let (w, h) = canvas_size(figs.len());
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw_panels(root, figs)?;
    }
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut writer = enc
            .write_header()
            .map_err(|e| PlotError::Png(e.to_string()))?;
        writer
            .write_image_data(&buf)
            .map_err(|e| PlotError::Png(e.to_string()))?;
    }
    Ok(out)
}

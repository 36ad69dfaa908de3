//! Heat maps (a value over a grid) as SVG (text as outlines) and PNG, with a logarithmic colour
//! scale and marked cells; used by `railvib map`.

use super::plot::{register_fonts, PlotError, SIZE};
use super::svg::SvgBackend;
use plotters::coord::Shift;
use plotters::prelude::*;

/// A value on a grid: `values[row][col]` at (`x[col]`, `y[row]`).
#[derive(Debug, Clone)]
pub struct HeatMap {
    /// Title above the map.
    pub title: String,
    /// Label of the x axis, with its unit.
    pub x_label: String,
    /// Label of the y axis, with its unit.
    pub y_label: String,
    /// The colour bar's label.
    pub value_label: String,
    /// Cell centres along x, one per column, ascending, in the x axis's units.
    pub x: Vec<f64>,
    /// Cell centres along y, one per row, ascending, in the y axis's units.
    pub y: Vec<f64>,
    /// The values, `values[row][col]`, in the colour bar's units (log colour scale).
    pub values: Vec<Vec<f64>>,
    /// Cells drawn with a white ring (the bistable cells of a map).
    pub marked: Vec<Vec<bool>>,
}

/// Largest span of the colour scale, in decades: values below max·10⁻⁶ take the lowest colour.
const DECADES: f64 = 6.0;

/// Viridis (van der Walt and Smith, matplotlib), sampled at five points and interpolated
/// linearly: perceptually ordered and readable in grey.
const VIRIDIS: [(f64, f64, f64); 5] = [
    (68.0, 1.0, 84.0),
    (59.0, 82.0, 139.0),
    (33.0, 145.0, 140.0),
    (94.0, 201.0, 98.0),
    (253.0, 231.0, 37.0),
];

/// The colour of t ∈ [0, 1].
pub fn colour(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (VIRIDIS.len() - 1) as f64;
    let i = (s.floor() as usize).min(VIRIDIS.len() - 2);
    let f = s - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let mix = |p: f64, q: f64| (p + f * (q - p)).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// The colour scale's range (lo, hi), both > 0: the largest value and the smallest positive
/// one, at most `DECADES` below it.
#[expect(
    clippy::float_cmp,
    reason = "a constant field (every value the same number) gets a fixed colour range"
)]
pub fn value_range(map: &HeatMap) -> Option<(f64, f64)> {
    let vals = map
        .values
        .iter()
        .flatten()
        .copied()
        .filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = vals.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if hi <= 0.0 {
        return None;
    }
    let lo = lo.max(hi * 10f64.powf(-DECADES));
    Some(if lo == hi {
        (hi / 10.0, hi * 1.0001)
    } else {
        (lo, hi)
    })
}

/// Cell edges of grid coordinates: midpoints between neighbours, half a step beyond the ends.
fn edges(c: &[f64]) -> Vec<f64> {
    let n = c.len();
    if n == 1 {
        return vec![c[0] - 0.5, c[0] + 0.5];
    }
    let mut e = Vec::with_capacity(n + 1);
    e.push(c[0] - (c[1] - c[0]) / 2.0);
    for i in 0..n - 1 {
        e.push((c[i] + c[i + 1]) / 2.0);
    }
    e.push(c[n - 1] + (c[n - 1] - c[n - 2]) / 2.0);
    e
}

fn draw_err<E: std::error::Error>(e: E) -> PlotError {
    PlotError::Draw(e.to_string())
}

fn draw<DB: DrawingBackend>(root: DrawingArea<DB, Shift>, map: &HeatMap) -> Result<(), PlotError>
where
    DB::ErrorType: 'static,
{
    let (lo, hi) = value_range(map).ok_or_else(|| PlotError::NoData {
        title: map.title.clone(),
    })?;
    let (l_lo, l_hi) = (lo.log10(), hi.log10());
    let t_of = |v: f64| {
        if v > 0.0 {
            (v.log10() - l_lo) / (l_hi - l_lo)
        } else {
            0.0
        }
    };
    root.fill(&WHITE).map_err(draw_err)?;
    let (w, _) = root.dim_in_pixel();
    let (main, bar) = root.split_horizontally(w as i32 - 150);
    let xe = edges(&map.x);
    let ye = edges(&map.y);
    let mut chart = ChartBuilder::on(&main)
        .caption(&map.title, ("sans-serif", 24))
        .margin(18)
        .x_label_area_size(62)
        .y_label_area_size(90)
        .build_cartesian_2d(xe[0]..xe[xe.len() - 1], ye[0]..ye[ye.len() - 1])
        .map_err(draw_err)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&map.x_label)
        .y_desc(&map.y_label)
        .label_style(("sans-serif", 17))
        .axis_desc_style(("sans-serif", 20))
        .draw()
        .map_err(draw_err)?;
    let mut cells = Vec::new();
    for (r, row) in map.values.iter().enumerate() {
        for (c, &v) in row.iter().enumerate() {
            let fill = if v > 0.0 {
                colour(t_of(v))
            } else {
                RGBColor(200, 200, 200)
            };
            cells.push(Rectangle::new(
                [(xe[c], ye[r]), (xe[c + 1], ye[r + 1])],
                fill.filled(),
            ));
        }
    }
    chart.draw_series(cells).map_err(draw_err)?;
    let marks: Vec<(f64, f64)> = map
        .marked
        .iter()
        .enumerate()
        .flat_map(|(r, row)| {
            row.iter()
                .enumerate()
                .filter(|(_, &m)| m)
                .map(move |(c, _)| (map.x[c], map.y[r]))
        })
        .collect();
    chart
        .draw_series(
            marks
                .into_iter()
                .map(|p| Circle::new(p, 3, ShapeStyle::from(&WHITE).stroke_width(1))),
        )
        .map_err(draw_err)?;
    // Colour bar: 200 bands over the logarithmic range.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(60)
        .margin_bottom(80)
        .margin_right(10)
        .y_label_area_size(80)
        .build_cartesian_2d(0.0..1.0, (lo..hi).log_scale())
        .map_err(draw_err)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(&map.value_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()
        .map_err(draw_err)?;
    let n = 200;
    cb.draw_series((0..n).map(|i| {
        let a = l_lo + (l_hi - l_lo) * i as f64 / n as f64;
        let b = l_lo + (l_hi - l_lo) * (i + 1) as f64 / n as f64;
        Rectangle::new(
            [(0.0, 10f64.powf(a)), (1.0, 10f64.powf(b))],
            colour((i as f64 + 0.5) / n as f64).filled(),
        )
    }))
    .map_err(draw_err)?;
    root.present().map_err(draw_err)?;
    Ok(())
}

/// The heat map as an SVG document.
pub fn svg(map: &HeatMap) -> Result<String, PlotError> {
    register_fonts();
    let mut out = String::new();
    {
        let root = SvgBackend::new(&mut out, SIZE.0, SIZE.1).into_drawing_area();
        draw(root, map)?;
    }
    Ok(out)
}

/// The heat map as a PNG file.
pub fn png(map: &HeatMap) -> Result<Vec<u8>, PlotError> {
    register_fonts();
    let (w, h) = SIZE;
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        draw(root, map)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn colour_scale_ends_and_range() {
        assert_eq!(colour(0.0), RGBColor(68, 1, 84));
        assert_eq!(colour(1.0), RGBColor(253, 231, 37));
        assert_eq!(colour(f64::NAN), RGBColor(68, 1, 84));
        let m = HeatMap {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            value_label: "v".into(),
            x: vec![1.0, 2.0],
            y: vec![0.5],
            values: vec![vec![0.0, 1e-3]],
            marked: vec![vec![false, true]],
        };
        let (lo, hi) = value_range(&m).unwrap();
        assert!(lo > 0.0 && lo < hi && hi >= 1e-3);
        assert!(svg(&m).unwrap().contains("<svg"));
        assert!(png(&m).unwrap().starts_with(&[0x89, b'P', b'N', b'G']));
    }
}

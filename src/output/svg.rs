//! A self-contained SVG drawing backend for plotters. Text is written as glyph outlines (DejaVu
//! Sans, compiled into the binary), so the files need no fonts on the viewing machine and look
//! the same everywhere.

use ab_glyph::{Font, FontRef, OutlineCurve, ScaleFont};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::FontTransform;
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
};
use std::fmt::Write;

/// The font used for every label.
pub fn font() -> FontRef<'static> {
    FontRef::try_from_slice(dejavu::sans::regular()).expect("the embedded DejaVu Sans parses")
}

/// The SVG document being drawn; [`DrawingBackend::present`] writes it into the target
/// string.
pub struct SvgBackend<'a> {
    size: (u32, u32),
    body: String,
    font: FontRef<'static>,
    target: &'a mut String,
}

/// Errors of the SVG backend (none can occur; the type satisfies plotters' interface).
#[derive(Debug)]
pub struct SvgError;
impl std::fmt::Display for SvgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "SVG backend error")
    }
}
impl std::error::Error for SvgError {}

fn rgb(c: BackendColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.rgb.0, c.rgb.1, c.rgb.2)
}

impl<'a> SvgBackend<'a> {
    /// A blank document of `width × height` px, to be written into `target`.
    pub fn new(target: &'a mut String, width: u32, height: u32) -> Self {
        Self {
            size: (width, height),
            body: String::new(),
            font: font(),
            target,
        }
    }

    fn document(&self) -> String {
        format!(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<svg xmlns=\"http://www.w3.org/2000/svg\" \
             width=\"{w}\" height=\"{h}\" viewBox=\"0 0 {w} {h}\">\n{}</svg>\n",
            self.body,
            w = self.size.0,
            h = self.size.1
        )
    }

    fn stroke_attrs<S: BackendStyle>(style: &S) -> String {
        let c = style.color();
        format!(
            "stroke=\"{}\" stroke-opacity=\"{:.3}\" stroke-width=\"{}\"",
            rgb(c),
            c.alpha,
            style.stroke_width()
        )
    }

    /// Text layout as plotters' ab_glyph backend does it: width from advances and kerning,
    /// height `size / 1.24`, baseline `size / 2` below the top of the box.
    fn layout(&self, text: &str, size: f32) -> f32 {
        let sf = self.font.as_scaled(size);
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
        x
    }
}

impl DrawingBackend for SvgBackend<'_> {
    type ErrorType = SvgError;

    fn get_size(&self) -> (u32, u32) {
        self.size
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<SvgError>> {
        Ok(())
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<SvgError>> {
        *self.target = self.document();
        Ok(())
    }

    fn draw_pixel(
        &mut self,
        p: BackendCoord,
        c: BackendColor,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        if c.alpha > 0.0 {
            let _ = writeln!(
                self.body,
                "<rect x=\"{}\" y=\"{}\" width=\"1\" height=\"1\" fill=\"{}\" fill-opacity=\"{:.3}\"/>",
                p.0,
                p.1,
                rgb(c),
                c.alpha
            );
        }
        Ok(())
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        if style.color().alpha > 0.0 {
            let _ = writeln!(
                self.body,
                "<line x1=\"{}\" y1=\"{}\" x2=\"{}\" y2=\"{}\" {}/>",
                a.0,
                a.1,
                b.0,
                b.1,
                Self::stroke_attrs(style)
            );
        }
        Ok(())
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let (x, y) = (a.0.min(b.0), a.1.min(b.1));
        let (w, h) = ((a.0 - b.0).abs(), (a.1 - b.1).abs());
        let paint = if fill {
            format!("fill=\"{}\" fill-opacity=\"{:.3}\"", rgb(c), c.alpha)
        } else {
            format!("fill=\"none\" {}", Self::stroke_attrs(style))
        };
        let _ = writeln!(
            self.body,
            "<rect x=\"{x}\" y=\"{y}\" width=\"{w}\" height=\"{h}\" {paint}/>"
        );
        Ok(())
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        if style.color().alpha == 0.0 {
            return Ok(());
        }
        let mut pts = String::new();
        for p in path {
            let _ = write!(pts, "{},{} ", p.0, p.1);
        }
        let _ = writeln!(
            self.body,
            "<polyline fill=\"none\" stroke-linejoin=\"round\" {} points=\"{}\"/>",
            Self::stroke_attrs(style),
            pts.trim_end()
        );
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let paint = if fill {
            format!("fill=\"{}\" fill-opacity=\"{:.3}\"", rgb(c), c.alpha)
        } else {
            format!("fill=\"none\" {}", Self::stroke_attrs(style))
        };
        let _ = writeln!(
            self.body,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{radius}\" {paint}/>",
            center.0, center.1
        );
        Ok(())
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        let c = style.color();
        if c.alpha == 0.0 {
            return Ok(());
        }
        let mut pts = String::new();
        for p in vert {
            let _ = write!(pts, "{},{} ", p.0, p.1);
        }
        let _ = writeln!(
            self.body,
            "<polygon points=\"{}\" fill=\"{}\" fill-opacity=\"{:.3}\"/>",
            pts.trim_end(),
            rgb(c),
            c.alpha
        );
        Ok(())
    }

    fn draw_text<T: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &T,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        let color = style.color();
        if color.alpha == 0.0 || text.is_empty() {
            return Ok(());
        }
        let size = style.size() as f32;
        let width = self.layout(text, size);
        let height = size / 1.24;
        let dx = match style.anchor().h_pos {
            HPos::Left => 0.0,
            HPos::Right => -width,
            HPos::Center => -width / 2.0,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0.0,
            VPos::Center => -height / 2.0,
            VPos::Bottom => -height,
        };
        let transform = style.transform();
        let place = |x: f32, y: f32| -> (f32, f32) {
            let (lx, ly) = (x + dx, y + dy);
            let (rx, ry) = match transform {
                FontTransform::None => (lx, ly),
                FontTransform::Rotate90 => (-ly, lx),
                FontTransform::Rotate180 => (-lx, -ly),
                FontTransform::Rotate270 => (ly, -lx),
            };
            (pos.0 as f32 + rx, pos.1 as f32 + ry)
        };
        let sf = self.font.as_scaled(size);
        let scale = sf.scale_factor();
        let baseline = size / 2.0;
        let mut d = String::new();
        let mut pen = 0.0f32;
        let mut prev = None;
        for ch in text.chars() {
            let g = sf.glyph_id(ch);
            if let Some(p) = prev {
                pen += sf.kern(p, g);
            }
            prev = Some(g);
            if let Some(outline) = self.font.outline(g) {
                let to = |p: ab_glyph::Point| {
                    place(
                        pen + p.x * scale.horizontal,
                        baseline - p.y * scale.vertical,
                    )
                };
                let mut last: Option<ab_glyph::Point> = None;
                for curve in &outline.curves {
                    let start = match curve {
                        OutlineCurve::Line(a, _)
                        | OutlineCurve::Quad(a, _, _)
                        | OutlineCurve::Cubic(a, _, _, _) => *a,
                    };
                    if last != Some(start) {
                        if last.is_some() {
                            d.push('Z');
                        }
                        let (x, y) = to(start);
                        let _ = write!(d, "M{x:.2} {y:.2}");
                    }
                    match curve {
                        OutlineCurve::Line(_, b) => {
                            let (x, y) = to(*b);
                            let _ = write!(d, "L{x:.2} {y:.2}");
                            last = Some(*b);
                        }
                        OutlineCurve::Quad(_, c, b) => {
                            let (cx, cy) = to(*c);
                            let (x, y) = to(*b);
                            let _ = write!(d, "Q{cx:.2} {cy:.2} {x:.2} {y:.2}");
                            last = Some(*b);
                        }
                        OutlineCurve::Cubic(_, c1, c2, b) => {
                            let (ax, ay) = to(*c1);
                            let (bx, by) = to(*c2);
                            let (x, y) = to(*b);
                            let _ = write!(d, "C{ax:.2} {ay:.2} {bx:.2} {by:.2} {x:.2} {y:.2}");
                            last = Some(*b);
                        }
                    }
                }
                if last.is_some() {
                    d.push('Z');
                }
            }
            pen += sf.h_advance(g);
        }
        if !d.is_empty() {
            let _ = writeln!(
                self.body,
                "<path d=\"{d}\" fill=\"{}\" fill-opacity=\"{:.3}\"><title>{}</title></path>",
                rgb(color),
                color.alpha,
                xml_escape(text)
            );
        }
        Ok(())
    }

    fn estimate_text_size<T: BackendTextStyle>(
        &self,
        text: &str,
        style: &T,
    ) -> Result<(u32, u32), DrawingErrorKind<SvgError>> {
        let size = style.size() as f32;
        Ok((self.layout(text, size) as u32, (size / 1.24) as u32))
    }

    fn blit_bitmap(
        &mut self,
        _pos: BackendCoord,
        _size: (u32, u32),
        _src: &[u8],
    ) -> Result<(), DrawingErrorKind<SvgError>> {
        Ok(())
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

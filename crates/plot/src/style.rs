//! Shared look and plumbing of the plot module: the embedded font, the
//! backend chosen from the file extension, supersampled rendering, the colour
//! palette and colour map, axis ticks and their labels, legends and markers,
//! and the placement of legends and annotations where they cover least data.

use std::ops::Range;
use std::path::Path;
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::register_font;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::PlotError;

/// Figure size in pixels, for PNG and SVG alike.
pub(crate) const SIZE: (u32, u32) = (1000, 700);

/// Everything is drawn on a canvas this many times larger: the PNG is then
/// averaged down, which anti-aliases lines that plotters' raster backend
/// would otherwise draw as jagged staircases, and the SVG gets a viewBox so
/// both formats share one layout.
pub(crate) const SCALE: f64 = 2.0;
const CANVAS: (u32, u32) = (SIZE.0 * SCALE as u32, SIZE.1 * SCALE as u32);

/// A length in figure pixels, as canvas pixels.
pub(crate) fn u(v: f64) -> f64 {
    v * SCALE
}

pub(crate) fn ui(v: f64) -> i32 {
    u(v).round() as i32
}

/// A line width in figure pixels, as a canvas stroke width.
pub(crate) fn stroke(w: f64) -> u32 {
    u(w).round().max(1.0) as u32
}

pub(crate) const FAMILY: &str = "sans-serif";
// Font sizes in figure pixels.
pub(crate) const TITLE_PX: f64 = 21.0;
pub(crate) const AXIS_PX: f64 = 18.0;
pub(crate) const TICK_PX: f64 = 16.0;
pub(crate) const LEGEND_PX: f64 = 15.0;
pub(crate) const NOTE_PX: f64 = 15.0;

// Embedded so that CI machines without system fonts still render text.
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/DejaVuSans.ttf");

pub(crate) const GREY: RGBColor = RGBColor(100, 100, 100);
const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
pub(crate) const NO_VALUE: RGBColor = RGBColor(225, 225, 225);

// matplotlib's tab10 without its grey, which is reserved for reference lines.
const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

pub(crate) fn series_colour(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

// Viridis sampled at nine points: perceptually uniform and readable in grey.
const VIRIDIS: [(u8, u8, u8); 9] = [
    (68, 1, 84),
    (72, 40, 120),
    (62, 73, 137),
    (49, 104, 142),
    (38, 130, 142),
    (31, 158, 137),
    (53, 183, 121),
    (110, 206, 88),
    (253, 231, 37),
];

/// Light viridis colour for `t` in 0..=1, washed out towards white so that
/// black isolines and their labels stay legible on top of it.
pub(crate) fn light_viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let f = t * (VIRIDIS.len() - 1) as f64;
    let i = (f.floor() as usize).min(VIRIDIS.len() - 2);
    let w = f - i as f64;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let lerp = |p: u8, q: u8| p as f64 + (q as f64 - p as f64) * w;
    const STRENGTH: f64 = 0.5;
    let light = |c: f64| (255.0 - STRENGTH * (255.0 - c)).round() as u8;
    RGBColor(
        light(lerp(a.0, b.0)),
        light(lerp(a.1, b.1)),
        light(lerp(a.2, b.2)),
    )
}

/// Text style for a size in figure pixels.
pub(crate) fn font(px: f64) -> TextStyle<'static> {
    (FAMILY, u(px)).into_font().color(&BLACK)
}

fn register_fonts() -> Result<(), String> {
    static DONE: OnceLock<Result<(), String>> = OnceLock::new();
    DONE.get_or_init(|| {
        // Every style maps to the one face so no lookup can fail at draw time.
        for style in [
            FontStyle::Normal,
            FontStyle::Bold,
            FontStyle::Italic,
            FontStyle::Oblique,
        ] {
            register_font(FAMILY, style, FONT_BYTES)
                .map_err(|_| "embedded DejaVuSans.ttf is not a usable font".to_string())?;
        }
        Ok(())
    })
    .clone()
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Format {
    Png,
    Svg,
}

impl Format {
    pub(crate) fn from_path(path: &Path) -> Result<Self, PlotError> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().into_owned())
            .unwrap_or_default();
        match ext.to_ascii_lowercase().as_str() {
            "png" => Ok(Format::Png),
            "svg" => Ok(Format::Svg),
            _ => Err(PlotError::Extension(ext)),
        }
    }
}

pub(crate) type DrawResult<DB> =
    Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// The drawing area plus what the helpers need to know about the backend.
pub(crate) struct Canvas<'a, DB: DrawingBackend> {
    pub root: &'a DrawingArea<DB, Shift>,
    pub format: Format,
}

/// A chart whose data has been checked and is ready to draw on any backend.
pub(crate) trait Figure {
    fn draw<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> DrawResult<DB>;
}

pub(crate) fn draw_error(path: &Path, message: impl Into<String>) -> PlotError {
    PlotError::Draw {
        path: path.display().to_string(),
        message: message.into(),
    }
}

fn paint<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    format: Format,
    figure: &impl Figure,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    figure
        .draw(&Canvas { root, format })
        .map_err(|e| e.to_string())?;
    root.present().map_err(|e| e.to_string())
}

pub(crate) fn render(path: &Path, format: Format, figure: &impl Figure) -> Result<(), PlotError> {
    let fail = |e: String| draw_error(path, e);
    register_fonts().map_err(fail)?;
    match format {
        Format::Png => {
            let (w, h) = CANVAS;
            let mut big = vec![255u8; (w * h * 3) as usize];
            {
                let root = BitMapBackend::with_buffer(&mut big, CANVAS).into_drawing_area();
                paint(&root, format, figure).map_err(fail)?;
            }
            let small = downsample(&big, w as usize, h as usize, SCALE as usize);
            let root = BitMapBackend::new(path, SIZE).into_drawing_area();
            let image = BitMapElement::with_owned_buffer((0, 0), SIZE, small)
                .ok_or_else(|| fail("image buffer has the wrong size".into()))?;
            root.draw(&image).map_err(|e| fail(e.to_string()))?;
            root.present().map_err(|e| fail(e.to_string()))
        }
        Format::Svg => {
            let mut svg = String::new();
            {
                let root = SVGBackend::with_string(&mut svg, CANVAS).into_drawing_area();
                paint(&root, format, figure).map_err(fail)?;
            }
            // Keep the canvas as the viewBox but present the figure at SIZE.
            let svg = svg.replacen(
                &format!("<svg width=\"{}\" height=\"{}\"", CANVAS.0, CANVAS.1),
                &format!("<svg width=\"{}\" height=\"{}\"", SIZE.0, SIZE.1),
                1,
            );
            std::fs::write(path, svg).map_err(|e| fail(e.to_string()))
        }
    }
}

/// Box-filter an RGB image down by an integer factor.
fn downsample(src: &[u8], w: usize, h: usize, f: usize) -> Vec<u8> {
    let (ow, oh) = (w / f, h / f);
    let mut out = Vec::with_capacity(ow * oh * 3);
    let n = (f * f) as u32;
    for oy in 0..oh {
        for ox in 0..ow {
            let mut acc = [0u32; 3];
            for dy in 0..f {
                let row = (oy * f + dy) * w;
                for dx in 0..f {
                    let i = (row + ox * f + dx) * 3;
                    acc[0] += src[i] as u32;
                    acc[1] += src[i + 1] as u32;
                    acc[2] += src[i + 2] as u32;
                }
            }
            out.extend(acc.iter().map(|&a| ((a + n / 2) / n) as u8));
        }
    }
    out
}

impl<DB: DrawingBackend> Canvas<'_, DB> {
    /// Canvas-pixel size of `text` at `px` figure pixels.
    pub(crate) fn text_size(&self, text: &str, px: f64) -> (f64, f64) {
        self.root
            .estimate_text_size(text, &font(px))
            .map(|(w, h)| (w as f64, h as f64))
            // Only used for layout, so a rough fallback is good enough.
            .unwrap_or((0.6 * u(px) * text.chars().count() as f64, u(px)))
    }

    /// Text style anchored at `h`, `v`, for a size in figure pixels.
    pub(crate) fn text_style(&self, px: f64, h: HPos, v: VPos) -> TextStyle<'static> {
        font(px).pos(Pos::new(h, v))
    }

    /// Text at a canvas position. plotters' raster font renderer sets the
    /// glyphs about a fifth of the font size higher than SVG renderers do,
    /// so upright raster text is nudged down to sit where it is meant to.
    pub(crate) fn text(
        &self,
        text: &str,
        at: (f64, f64),
        style: TextStyle<'static>,
    ) -> DrawResult<DB> {
        let upright = matches!(style.font.get_transform(), FontTransform::None);
        let nudge = if self.format == Format::Png && upright {
            0.2 * style.font.get_size()
        } else {
            0.0
        };
        let pos = (at.0.round() as i32, (at.1 + nudge).round() as i32);
        self.root.draw(&Text::new(text.to_string(), pos, style))
    }

    pub(crate) fn label(
        &self,
        text: &str,
        at: (f64, f64),
        px: f64,
        h: HPos,
        v: VPos,
    ) -> DrawResult<DB> {
        self.text(text, at, self.text_style(px, h, v))
    }

    /// A marker centred on a canvas position; `size` in figure pixels.
    pub(crate) fn marker(
        &self,
        at: (f64, f64),
        shape: Shape,
        colour: RGBColor,
        size: f64,
    ) -> DrawResult<DB> {
        let root = self.root;
        let (x, y) = (at.0.round() as i32, at.1.round() as i32);
        let s = ui(size);
        match shape {
            Shape::Circle => root.draw(&Circle::new((x, y), s, colour.filled())),
            Shape::OpenCircle => {
                // A white halo keeps the ring visible over lines and colour fills.
                root.draw(&Circle::new(
                    (x, y),
                    s + ui(1.0),
                    WHITE.stroke_width(stroke(3.5)),
                ))?;
                root.draw(&Circle::new((x, y), s, colour.stroke_width(stroke(2.0))))
            }
            Shape::Square => {
                let s = ui(size * 0.85);
                root.draw(&Rectangle::new(
                    [(x - s, y - s), (x + s, y + s)],
                    colour.filled(),
                ))
            }
            Shape::Triangle => {
                let s = ui(size * 1.15);
                root.draw(&Polygon::new(
                    vec![(x, y - s), (x + s, y + s * 3 / 5), (x - s, y + s * 3 / 5)],
                    colour.filled(),
                ))
            }
            Shape::Diamond => {
                let s = ui(size * 1.3);
                let pts = vec![(x, y - s), (x + s, y), (x, y + s), (x - s, y)];
                root.draw(&Polygon::new(pts.clone(), colour.filled()))?;
                let mut ring = pts;
                ring.push((x, y - s));
                root.draw(&PathElement::new(ring, BLACK.stroke_width(stroke(1.0))))
            }
            Shape::Cross => {
                // White underlay so the cross reads on top of other markers.
                for (c, w) in [(WHITE, 5.0), (colour, 3.0)] {
                    let st = c.stroke_width(stroke(w));
                    root.draw(&PathElement::new(vec![(x - s, y - s), (x + s, y + s)], st))?;
                    root.draw(&PathElement::new(vec![(x - s, y + s), (x + s, y - s)], st))?;
                }
                Ok(())
            }
        }
    }

    /// Canvas size of a legend box holding `entries`.
    pub(crate) fn legend_size(&self, entries: &[LegendEntry]) -> (f64, f64) {
        let text_w = entries
            .iter()
            .map(|e| self.text_size(&e.label, LEGEND_PX).0)
            .fold(0.0, f64::max);
        (
            u(2.0 * LEGEND_PAD + SAMPLE_W + 8.0) + text_w,
            u(2.0 * LEGEND_PAD + ROW_H * entries.len() as f64 - 4.0),
        )
    }

    pub(crate) fn legend(&self, entries: &[LegendEntry], rect: &Rect) -> DrawResult<DB> {
        let root = self.root;
        let corners = [
            (rect.x0.round() as i32, rect.y0.round() as i32),
            (rect.x1.round() as i32, rect.y1.round() as i32),
        ];
        root.draw(&Rectangle::new(corners, WHITE.mix(0.92).filled()))?;
        root.draw(&Rectangle::new(
            corners,
            RGBColor(160, 160, 160).stroke_width(stroke(1.0)),
        ))?;
        for (i, e) in entries.iter().enumerate() {
            let cy = rect.y0 + u(LEGEND_PAD + ROW_H * (i as f64 + 0.5) - 2.0);
            let sx0 = rect.x0 + u(LEGEND_PAD);
            let sx1 = sx0 + u(SAMPLE_W);
            let mid = ((sx0 + sx1) / 2.0, cy);
            match &e.glyph {
                Glyph::Line { colour, dashed } => self.sample(sx0, sx1, cy, *colour, *dashed)?,
                Glyph::Marker {
                    shape,
                    colour,
                    size,
                } => self.marker(mid, *shape, *colour, *size)?,
                Glyph::LineMarker { colour, shape } => {
                    self.sample(sx0, sx1, cy, *colour, false)?;
                    self.marker(mid, *shape, *colour, POINT_SIZE)?;
                }
                Glyph::Patch(colour) => {
                    let r = [
                        ((sx0 + u(4.0)) as i32, (cy - u(7.0)) as i32),
                        ((sx1 - u(4.0)) as i32, (cy + u(7.0)) as i32),
                    ];
                    root.draw(&Rectangle::new(r, colour.filled()))?;
                    root.draw(&Rectangle::new(r, GREY.stroke_width(stroke(1.0))))?;
                }
            }
            self.label(
                &e.label,
                (sx1 + u(8.0), cy),
                LEGEND_PX,
                HPos::Left,
                VPos::Center,
            )?;
        }
        Ok(())
    }

    fn sample(&self, x0: f64, x1: f64, y: f64, colour: RGBColor, dashed: bool) -> DrawResult<DB> {
        let style = colour.stroke_width(stroke(LINE_W));
        let (x0, x1, y) = (x0.round() as i32, x1.round() as i32, y.round() as i32);
        if dashed {
            self.root.draw(&DashedPathElement::new(
                vec![(x0, y), (x1, y)],
                ui(DASH.0),
                ui(DASH.1),
                style,
            ))
        } else {
            self.root
                .draw(&PathElement::new(vec![(x0, y), (x1, y)], style))
        }
    }

    pub(crate) fn path(&self, pts: &[(f64, f64)], style: ShapeStyle) -> DrawResult<DB> {
        let ipts: Vec<(i32, i32)> = pts
            .iter()
            .map(|p| (p.0.round() as i32, p.1.round() as i32))
            .collect();
        self.root.draw(&PathElement::new(ipts, style))
    }

    pub(crate) fn dashed(
        &self,
        pts: &[(f64, f64)],
        dash: (f64, f64),
        style: ShapeStyle,
    ) -> DrawResult<DB> {
        let ipts: Vec<(i32, i32)> = pts
            .iter()
            .map(|p| (p.0.round() as i32, p.1.round() as i32))
            .collect();
        self.root
            .draw(&DashedPathElement::new(ipts, ui(dash.0), ui(dash.1), style))
    }

    /// The black frame around the plot area; plotters only draws the left
    /// and bottom axes.
    pub(crate) fn frame(&self, area: &Rect) -> DrawResult<DB> {
        let (x0, y0, x1, y1) = (area.x0, area.y0, area.x1 - 1.0, area.y1 - 1.0);
        self.path(
            &[(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)],
            BLACK.stroke_width(stroke(1.0)),
        )
    }
}

/// Width of data lines, dash and gap lengths, and marker size, in figure pixels.
pub(crate) const LINE_W: f64 = 2.0;
pub(crate) const DASH: (f64, f64) = (9.0, 5.0);
pub(crate) const POINT_SIZE: f64 = 4.0;

// ---------------------------------------------------------------- axes ----

fn superscript(n: i32) -> String {
    n.to_string()
        .chars()
        .map(|c| match c {
            '-' => '⁻',
            '0' => '⁰',
            '1' => '¹',
            '2' => '²',
            '3' => '³',
            '4' => '⁴',
            '5' => '⁵',
            '6' => '⁶',
            '7' => '⁷',
            '8' => '⁸',
            _ => '⁹',
        })
        .collect()
}

// Typographic minus: a hyphen looks too short next to digits.
fn signed(s: String) -> String {
    match s.strip_prefix('-') {
        Some(rest) => format!("\u{2212}{rest}"),
        None => s,
    }
}

/// `m×10ⁿ` with `decimals` digits in the mantissa.
pub(crate) fn format_sci(v: f64, decimals: usize) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mut exp = v.abs().log10().floor() as i32;
    // Rounding can carry the mantissa to 10 (9.96 -> "10.0"); renormalise.
    let rounded: f64 = format!("{:.decimals$}", v / 10f64.powi(exp))
        .parse()
        .unwrap_or(0.0);
    if rounded.abs() >= 10.0 {
        exp += 1;
    }
    format_sci_exp(v, exp, decimals)
}

// A shared exponent keeps the mantissas of one axis comparable (2, 4, 6 ×10⁻⁴).
fn format_sci_exp(v: f64, exp: i32, decimals: usize) -> String {
    let mant = v / 10f64.powi(exp);
    if exp == 0 {
        return signed(format!("{mant:.decimals$}"));
    }
    signed(format!("{mant:.decimals$}×10{}", superscript(exp)))
}

pub(crate) fn format_fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    // "-0.0" is noise left by rounding a tiny negative value.
    if s.trim_start_matches('-')
        .chars()
        .all(|c| c == '0' || c == '.')
    {
        return s.trim_start_matches('-').to_string();
    }
    signed(s)
}

/// The 1, 2 or 5 times a power of ten nearest (geometrically) to `span / target`.
pub(crate) fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let m = if norm < 2f64.sqrt() {
        1.0
    } else if norm < 10f64.sqrt() {
        2.0
    } else if norm < 50f64.sqrt() {
        5.0
    } else {
        10.0
    };
    m * mag
}

fn minor_step(step: f64) -> f64 {
    let mant = step / 10f64.powf(step.log10().floor());
    if (mant - 2.0).abs() < 1e-6 {
        step / 4.0
    } else {
        step / 5.0
    }
}

fn multiples(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    let first = (lo / step - 1e-9).ceil() as i64;
    let last = (hi / step + 1e-9).floor() as i64;
    (first..=last)
        .map(|k| {
            let v = k as f64 * step;
            if v.abs() < step * 1e-9 { 0.0 } else { v }
        })
        .collect()
}

/// Ticks computed here rather than by plotters, so that labels are formatted
/// consistently (scientific for tiny or huge magnitudes, decades on log axes)
/// and so that log axes can be drawn as linear axes over log10 values.
#[derive(Clone, Debug)]
pub(crate) struct Axis {
    /// Axis limits in plotted units (log10 of the data on a log axis).
    pub lo: f64,
    pub hi: f64,
    pub log: bool,
    pub major: Vec<f64>,
    pub minor: Vec<f64>,
    step: f64,
    sci: bool,
}

impl Axis {
    /// Linear axis over exactly `lo..hi` (grids).
    pub(crate) fn exact(lo: f64, hi: f64, target: usize) -> Axis {
        let (lo, hi) = widen(lo, hi);
        let step = nice_step(hi - lo, target);
        Self::linear_with(lo, hi, step)
    }

    /// Linear axis just enclosing `min..max`, rounded out to the minor tick
    /// (independent variables: speeds, depths, angles).
    pub(crate) fn tight(min: f64, max: f64, target: usize) -> Axis {
        let (min, max) = widen(min, max);
        let step = nice_step(max - min, target);
        let minor = minor_step(step);
        let lo = (min / minor + 1e-9).floor() * minor;
        let hi = (max / minor - 1e-9).ceil() * minor;
        Self::linear_with(lo, hi, step)
    }

    /// Linear axis around `min..max` with a little air, so that curves do not
    /// run along the frame (dependent variables).
    pub(crate) fn padded(min: f64, max: f64, target: usize) -> Axis {
        let (min, max) = widen(min, max);
        let pad = 0.04 * (max - min);
        let mut lo = min - pad;
        let mut hi = max + pad;
        // A non-negative quantity (frequency, amplitude) starts at zero, not below.
        if min >= 0.0 && lo < 0.0 {
            lo = 0.0;
        }
        if max <= 0.0 && hi > 0.0 {
            hi = 0.0;
        }
        Self::tight(lo, hi, target)
    }

    fn linear_with(lo: f64, hi: f64, step: f64) -> Axis {
        let major = multiples(lo, hi, step);
        let minor = multiples(lo, hi, minor_step(step))
            .into_iter()
            .filter(|v| major.iter().all(|m| (m - v).abs() > step * 1e-6))
            .collect();
        let mag = lo.abs().max(hi.abs());
        let sci = !(1e-2..1e5).contains(&mag) || step < 1e-3;
        Axis {
            lo,
            hi,
            log: false,
            major,
            minor,
            step,
            sci,
        }
    }

    /// Logarithmic axis around positive data in `min..max`.
    pub(crate) fn log(min: f64, max: f64) -> Axis {
        let (mut la, mut lb) = (min.log10(), max.log10());
        if lb - la < 1e-9 {
            la -= 0.5;
            lb += 0.5;
        }
        // Air above and below, as on linear axes; a reference line at the
        // data's extreme would otherwise vanish into the frame.
        let pad = (0.03 * (lb - la)).max(0.02);
        la -= pad;
        lb += pad;
        // Round out to the enclosing 1..9 multiples of the decade.
        let snap = |l: f64, up: bool| {
            let e = l.floor();
            let m = 10f64.powf(l - e);
            let m = if up {
                (m - 1e-9).ceil()
            } else {
                (m + 1e-9).floor()
            };
            (m.max(1.0) * 10f64.powf(e)).log10()
        };
        let lo = snap(la, false);
        let hi = snap(lb, true);
        let inside = |l: f64| l >= lo - 1e-9 && l <= hi + 1e-9;
        let decades = (lo.floor() as i32)..=(hi.ceil() as i32);
        let n_decades = decades.clone().filter(|&e| inside(e as f64)).count();
        // Label every decade, or every other one if there are very many.
        let every = if n_decades > 10 { 2 } else { 1 };
        let (mut major, mut minor) = (Vec::new(), Vec::new());
        for e in decades {
            for m in 1..=9 {
                let l = (m as f64 * 10f64.powi(e)).log10();
                if !inside(l) {
                    continue;
                }
                // Short ranges need more labels than the decades to be readable.
                let is_major = match n_decades {
                    0 => true,
                    1 | 2 => m == 1 || m == 2 || m == 5,
                    _ => m == 1 && e.rem_euclid(every) == 0,
                };
                if is_major {
                    major.push(l);
                } else if n_decades <= 6 || m == 1 {
                    minor.push(l);
                }
            }
        }
        Axis {
            lo,
            hi,
            log: true,
            major,
            minor,
            step: 1.0,
            sci: false,
        }
    }

    /// Data value to plotted units; `None` if the axis cannot show it.
    pub(crate) fn to_plot(&self, v: f64) -> Option<f64> {
        if !v.is_finite() {
            None
        } else if self.log {
            (v > 0.0).then(|| v.log10())
        } else {
            Some(v)
        }
    }

    pub(crate) fn contains(&self, plotted: f64) -> bool {
        let tol = 1e-9 * (self.hi - self.lo);
        plotted >= self.lo - tol && plotted <= self.hi + tol
    }

    pub(crate) fn coord(&self) -> Ticked {
        Ticked {
            lo: self.lo,
            hi: self.hi,
            major: self.major.clone(),
            minor: self.minor.clone(),
        }
    }

    /// Tick label for a plotted value.
    pub(crate) fn label(&self, plotted: f64) -> String {
        if self.log {
            let v = 10f64.powf(plotted);
            let e = plotted.round();
            let decade = (plotted - e).abs() < 1e-6;
            let e = if decade {
                e as i32
            } else {
                plotted.floor() as i32
            };
            // Plain numbers read faster than powers over the common decades.
            if (-2..=3).contains(&e) {
                return format_fixed(v, (-e).max(0) as usize);
            }
            return if decade {
                format!("10{}", superscript(e))
            } else {
                format_sci(v, 0)
            };
        }
        if plotted.abs() < self.step * 1e-6 {
            return "0".into();
        }
        if self.sci {
            let mag = self.lo.abs().max(self.hi.abs());
            let exp = mag.log10().floor();
            let decimals = (-(self.step / 10f64.powf(exp)).log10().floor()).max(0.0) as usize;
            return format_sci_exp(plotted, exp as i32, decimals);
        }
        let decimals = (-self.step.log10().floor()).max(0.0) as usize;
        format_fixed(plotted, decimals)
    }

    pub(crate) fn max_label_width<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> f64 {
        self.major
            .iter()
            .map(|&v| canvas.text_size(&self.label(v), TICK_PX).0)
            .fold(0.0, f64::max)
    }
}

fn widen(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo && hi - lo > 1e-12 * lo.abs().max(hi.abs()) {
        (lo, hi)
    } else if lo == 0.0 {
        (-1.0, 1.0)
    } else {
        let d = 0.1 * lo.abs();
        (lo - d, hi + d)
    }
}

/// Min and max of the finite values, if any.
pub(crate) fn extent(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .into_iter()
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// A linear plotters coordinate with our own tick positions. (plotters'
/// `WithKeyPoints` over f64 cannot take a label formatter.)
#[derive(Clone, Debug)]
pub(crate) struct Ticked {
    lo: f64,
    hi: f64,
    major: Vec<f64>,
    minor: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let px = limit.0 as f64 + t * (limit.1 - limit.0) as f64;
        // Far off-chart values must not overflow the pixel type.
        px.clamp(-1e6, 1e6).round() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.minor.clone()
        } else {
            self.major.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

pub(crate) type Coord = Cartesian2d<Ticked, Ticked>;

/// Layout of a standard framed chart.
pub(crate) struct Frame<'t> {
    pub title: &'t str,
    pub x_desc: &'t str,
    pub y_desc: &'t str,
    pub x: &'t Axis,
    pub y: &'t Axis,
    /// Extra canvas pixels kept free right of and above the plot area.
    pub margin_right: f64,
    pub margin_top: f64,
}

impl Frame<'_> {
    /// Lay out the chart. Nothing is drawn, so it may be called again to try
    /// another layout.
    pub(crate) fn build<'a, DB: DrawingBackend>(
        &self,
        canvas: &Canvas<'a, DB>,
    ) -> Result<ChartContext<'a, DB, Coord>, DrawingAreaErrorKind<DB::ErrorType>> {
        let y_area = self.y.max_label_width(canvas) + u(14.0 + AXIS_PX + 16.0);
        let title_h = if self.title.is_empty() {
            u(6.0)
        } else {
            canvas.text_size(self.title, TITLE_PX).1 + u(16.0)
        };
        ChartBuilder::on(canvas.root)
            .margin_left(ui(12.0))
            .margin_right((u(28.0).max(self.margin_right)).round() as i32)
            .margin_bottom(ui(8.0))
            .margin_top((title_h + u(8.0) + self.margin_top).round() as i32)
            .x_label_area_size(ui(TICK_PX + AXIS_PX + 26.0))
            .y_label_area_size(y_area.ceil() as i32)
            .build_cartesian_2d(self.x.coord(), self.y.coord())
    }

    /// Title, axes, tick labels and (optionally) the grid.
    pub(crate) fn decorate<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<'_, DB>,
        chart: &mut ChartContext<'_, DB, Coord>,
        map: &PixelMap,
        grid: bool,
    ) -> DrawResult<DB> {
        if !self.title.is_empty() {
            let cx = (map.area.x0 + map.area.x1) / 2.0;
            canvas.label(self.title, (cx, u(10.0)), TITLE_PX, HPos::Center, VPos::Top)?;
        }
        let xf = |v: &f64| self.x.label(*v);
        let yf = |v: &f64| self.y.label(*v);
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .axis_desc_style(font(AXIS_PX))
            .label_style(font(TICK_PX))
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .bold_line_style(GRID_MAJOR.stroke_width(stroke(1.0)))
            .light_line_style(GRID_MINOR.stroke_width(stroke(0.5)))
            .axis_style(BLACK.stroke_width(stroke(1.0)))
            .set_all_tick_mark_size(ui(6.0));
        if !grid {
            mesh.disable_mesh();
        }
        mesh.draw()
    }
}

/// Float mapping between plotted units and canvas pixels of one chart.
#[derive(Clone, Copy, Debug)]
pub(crate) struct PixelMap {
    x0: f64,
    y0: f64,
    sx: f64,
    sy: f64,
    lox: f64,
    loy: f64,
    pub area: Rect,
}

impl PixelMap {
    pub(crate) fn of<DB: DrawingBackend>(
        chart: &ChartContext<'_, DB, Coord>,
        x: &Axis,
        y: &Axis,
    ) -> Self {
        let (a, b) = (
            chart.backend_coord(&(x.lo, y.lo)),
            chart.backend_coord(&(x.hi, y.hi)),
        );
        let (xr, yr): (Range<i32>, Range<i32>) = chart.plotting_area().get_pixel_range();
        PixelMap {
            x0: a.0 as f64,
            y0: a.1 as f64,
            sx: (b.0 - a.0) as f64 / (x.hi - x.lo),
            sy: (b.1 - a.1) as f64 / (y.hi - y.lo),
            lox: x.lo,
            loy: y.lo,
            area: Rect {
                x0: xr.start as f64,
                y0: yr.start as f64,
                x1: xr.end as f64,
                y1: yr.end as f64,
            },
        }
    }

    pub(crate) fn px(&self, p: (f64, f64)) -> (f64, f64) {
        (
            self.x0 + (p.0 - self.lox) * self.sx,
            self.y0 + (p.1 - self.loy) * self.sy,
        )
    }

    pub(crate) fn data(&self, q: (f64, f64)) -> (f64, f64) {
        (
            self.lox + (q.0 - self.x0) / self.sx,
            self.loy + (q.1 - self.y0) / self.sy,
        )
    }
}

// ----------------------------------------------------------- placement ----

#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Rect {
    pub x0: f64,
    pub y0: f64,
    pub x1: f64,
    pub y1: f64,
}

impl Rect {
    pub(crate) fn at(x0: f64, y0: f64, w: f64, h: f64) -> Rect {
        Rect {
            x0,
            y0,
            x1: x0 + w,
            y1: y0 + h,
        }
    }

    pub(crate) fn centred(cx: f64, cy: f64, w: f64, h: f64) -> Rect {
        Rect::at(cx - w / 2.0, cy - h / 2.0, w, h)
    }

    pub(crate) fn inflate(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: self.x1 + d,
            y1: self.y1 + d,
        }
    }

    pub(crate) fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x0 && p.0 <= self.x1 && p.1 >= self.y0 && p.1 <= self.y1
    }

    pub(crate) fn overlaps(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    pub(crate) fn within(&self, outer: &Rect) -> bool {
        self.x0 >= outer.x0 && self.x1 <= outer.x1 && self.y0 >= outer.y0 && self.y1 <= outer.y1
    }

    pub(crate) fn centre(&self) -> (f64, f64) {
        ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)
    }

    /// The part `t0..t1` of the segment `a`-`b` inside the box (Liang-Barsky).
    pub(crate) fn clip(&self, a: (f64, f64), b: (f64, f64)) -> Option<(f64, f64)> {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (p, q) in [
            (-dx, a.0 - self.x0),
            (dx, self.x1 - a.0),
            (-dy, a.1 - self.y0),
            (dy, self.y1 - a.1),
        ] {
            if p == 0.0 {
                if q < 0.0 {
                    return None;
                }
            } else {
                let r = q / p;
                if p < 0.0 {
                    t0 = t0.max(r);
                } else {
                    t1 = t1.min(r);
                }
            }
        }
        (t0 < t1).then_some((t0, t1))
    }
}

/// Canvas pixels already covered by data or text, to keep new text off them.
#[derive(Default)]
pub(crate) struct Occupancy {
    points: Vec<(f64, f64, f64)>,
    boxes: Vec<Rect>,
}

impl Occupancy {
    /// A polyline, sampled every few pixels so that long straight segments count.
    pub(crate) fn add_path(&mut self, pts: &[(f64, f64)], weight: f64) {
        let step = u(3.0);
        for w in pts.windows(2) {
            let (a, b) = (w[0], w[1]);
            let n = ((b.0 - a.0).hypot(b.1 - a.1) / step)
                .ceil()
                .clamp(1.0, 4000.0) as usize;
            for k in 0..n {
                let t = k as f64 / n as f64;
                self.points
                    .push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1), weight));
            }
        }
        if let Some(&p) = pts.last() {
            self.points.push((p.0, p.1, weight));
        }
    }

    pub(crate) fn add_box(&mut self, r: Rect) {
        self.boxes.push(r);
    }

    pub(crate) fn cost(&self, r: &Rect) -> f64 {
        let pts: f64 = self
            .points
            .iter()
            .filter(|p| r.contains((p.0, p.1)))
            .map(|p| p.2)
            .sum();
        let boxes = self.boxes.iter().filter(|b| b.overlaps(r)).count() as f64;
        pts + 1000.0 * boxes
    }

    /// The cheapest candidate inside `area`, earlier ones winning ties.
    pub(crate) fn best(&self, candidates: &[Rect], area: &Rect, pad: f64) -> Option<(usize, f64)> {
        candidates
            .iter()
            .enumerate()
            .filter(|(_, r)| r.within(area))
            .map(|(i, r)| (i, self.cost(&r.inflate(pad))))
            .fold(None, |acc: Option<(usize, f64)>, (i, c)| match acc {
                Some((_, best)) if best <= c => acc,
                _ => Some((i, c)),
            })
    }
}

/// Legend boxes tucked into the corners and edge midpoints of the plot area,
/// in matplotlib's "best" order of preference.
pub(crate) fn legend_candidates(area: &Rect, w: f64, h: f64) -> Vec<Rect> {
    let inset = u(10.0);
    let (l, r) = (area.x0 + inset, area.x1 - inset - w);
    let (t, b) = (area.y0 + inset, area.y1 - inset - h);
    let cx = (area.x0 + area.x1 - w) / 2.0;
    let cy = (area.y0 + area.y1 - h) / 2.0;
    [
        (r, t),
        (l, t),
        (l, b),
        (r, b),
        (r, cy),
        (l, cy),
        (cx, b),
        (cx, t),
    ]
    .into_iter()
    .map(|(x, y)| Rect::at(x, y, w, h))
    .collect()
}

// ------------------------------------------------------ legend, markers ----

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Shape {
    Circle,
    OpenCircle,
    Square,
    Triangle,
    Diamond,
    Cross,
}

pub(crate) const POINT_SHAPES: [Shape; 4] = [
    Shape::Circle,
    Shape::Square,
    Shape::Triangle,
    Shape::Diamond,
];

#[derive(Clone, Debug)]
pub(crate) enum Glyph {
    Line {
        colour: RGBColor,
        dashed: bool,
    },
    Marker {
        shape: Shape,
        colour: RGBColor,
        size: f64,
    },
    LineMarker {
        colour: RGBColor,
        shape: Shape,
    },
    Patch(RGBColor),
}

#[derive(Clone, Debug)]
pub(crate) struct LegendEntry {
    pub label: String,
    pub glyph: Glyph,
}

// Legend geometry in figure pixels.
const SAMPLE_W: f64 = 40.0;
const ROW_H: f64 = 23.0;
const LEGEND_PAD: f64 = 8.0;

#[cfg(test)]
pub(crate) mod testutil {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicUsize, Ordering};

    /// A fresh directory per call, so parallel tests never share files;
    /// removed again when dropped.
    pub(crate) struct TempDir(PathBuf);

    impl TempDir {
        pub(crate) fn join(&self, name: impl AsRef<Path>) -> PathBuf {
            self.0.join(name)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    pub(crate) fn temp_dir(tag: &str) -> TempDir {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "crackrig-plot-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        std::fs::create_dir_all(&dir).expect("create temp dir");
        TempDir(dir)
    }

    /// Check a written figure; with CRACKRIG_PLOT_KEEP=DIR set, also copy it
    /// there for a person to look at.
    pub(crate) fn assert_figure(path: &Path) {
        let bytes = std::fs::read(path).expect("figure written");
        assert!(
            bytes.len() > 5_000,
            "{} is only {} bytes",
            path.display(),
            bytes.len()
        );
        if path.extension().is_some_and(|e| e == "png") {
            assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            // IHDR width and height, big-endian.
            let w = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
            let h = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
            assert_eq!((w, h), super::SIZE);
        } else {
            let text = String::from_utf8_lossy(&bytes);
            assert!(text.starts_with("<svg width=\"1000\" height=\"700\""));
            assert!(text.trim_end().ends_with("</svg>"), "SVG not closed");
        }
        if let Ok(dir) = std::env::var("CRACKRIG_PLOT_KEEP") {
            let _ = std::fs::create_dir_all(&dir);
            if let Some(name) = path.file_name() {
                let _ = std::fs::copy(path, PathBuf::from(dir).join(name));
            }
        }
    }

    #[test]
    fn formats() {
        use super::*;
        assert_eq!(format_sci(2.0e-4, 0), "2×10⁻⁴");
        assert_eq!(format_sci(-1.5e-5, 1), "\u{2212}1.5×10⁻⁵");
        assert_eq!(format_sci(9.96e-3, 1), "1.0×10⁻²");
        assert_eq!(format_fixed(-0.0001, 2), "0.00");
        let a = Axis::padded(0.0, 3.2e-4, 6);
        assert!(a.sci);
        assert!(a.major.iter().any(|&v| a.label(v) == "1.5×10⁻⁴"), "{a:?}");
        let l = Axis::log(1e-5, 4e-3);
        assert_eq!(l.label(-4.0), "10⁻⁴");
        assert_eq!(l.label(-2.0), "0.01");
        assert_eq!(Axis::exact(0.0, 100.0, 8).label(40.0), "40");
        let t = Axis::tight(0.5, 200.0, 8);
        assert_eq!((t.lo, t.hi), (0.0, 200.0));
    }

    #[test]
    fn clip_segment() {
        use super::Rect;
        let r = Rect::at(0.0, 0.0, 10.0, 10.0);
        let (t0, t1) = r.clip((-10.0, 5.0), (20.0, 5.0)).unwrap();
        assert!((t0 - 1.0 / 3.0).abs() < 1e-12 && (t1 - 2.0 / 3.0).abs() < 1e-12);
        assert!(r.clip((-10.0, 15.0), (20.0, 15.0)).is_none());
    }
}

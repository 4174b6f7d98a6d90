//! The look every chart shares: the figure size and the supersampling
//! scale with the helpers that turn figure pixels into canvas pixels, the
//! embedded font and its sizes, the colours (series palette, greys, grid,
//! the viridis colour map at full strength and washed out), and the widths
//! of data lines, dashes and markers.

use std::sync::OnceLock;

use plotters::prelude::*;
use plotters::style::colors::colormaps::{ColorMap, ViridisRGB};
use plotters::style::register_font;

/// Figure size in pixels, for PNG and SVG alike.
pub(crate) const SIZE: (u32, u32) = (1000, 700);

/// Everything is drawn on a canvas this many times larger: the PNG is then
/// averaged down, which anti-aliases lines that plotters' raster backend
/// would otherwise draw as jagged staircases, and the SVG gets a viewBox so
/// both formats share one layout.
pub(crate) const SCALE: f64 = 2.0;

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
pub(crate) const GRID_MAJOR: RGBColor = RGBColor(222, 222, 222);
pub(crate) const GRID_MINOR: RGBColor = RGBColor(240, 240, 240);
pub(crate) const NO_VALUE: RGBColor = RGBColor(225, 225, 225);
/// Shading and label of a speed range in which the rotor is unstable.
pub(crate) const UNSTABLE: RGBColor = RGBColor(214, 39, 40);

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

/// Viridis (plotters' table) for `t` in 0..=1: perceptually uniform and
/// readable in grey, for colour-coded data without lines drawn on top.
pub(crate) fn viridis(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    ViridisRGB.get_color(t)
}

/// Viridis washed out towards white, so that black isolines and their
/// labels stay legible on top of it.
pub(crate) fn light_viridis(t: f64) -> RGBColor {
    const STRENGTH: f64 = 0.5;
    let light = |c: u8| (255.0 - STRENGTH * (255.0 - c as f64)).round() as u8;
    let RGBColor(r, g, b) = viridis(t);
    RGBColor(light(r), light(g), light(b))
}

/// Text style for a size in figure pixels.
pub(crate) fn font(px: f64) -> TextStyle<'static> {
    (FAMILY, u(px)).into_font().color(&BLACK)
}

pub(crate) fn register_fonts() -> Result<(), String> {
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

/// Width of data lines, dash and gap lengths, and marker size, in figure pixels.
pub(crate) const LINE_W: f64 = 2.0;
pub(crate) const DASH: (f64, f64) = (9.0, 5.0);
/// Dash and gap of reference lines (resonances, measured values): thin and
/// grey as well, so that they do not read as data.
pub(crate) const REFERENCE_DASH: (f64, f64) = (8.0, 5.0);
pub(crate) const POINT_SIZE: f64 = 4.0;

//! Legends: the marker shapes and line samples an entry shows, the legend
//! box drawn from its entries, and where a legend may go: in the plot area
//! (plotters' own series label positions, tried in matplotlib's "best"
//! order and chosen by what they cover) or, where it would hide data,
//! beside it.

use plotters::chart::SeriesLabelPosition;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, VPos};

use crate::SeriesStyle;
use crate::canvas::{Canvas, DrawResult};
use crate::place::{Occupancy, Rect};
use crate::theme::{DASH, GREY, LEGEND_PX, LINE_W, POINT_SIZE, stroke, u, ui};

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

impl Glyph {
    /// The sample of a series drawn in `style`; `shape` and `size` are those
    /// of its point markers.
    pub(crate) fn of_series(
        style: SeriesStyle,
        colour: RGBColor,
        shape: Shape,
        size: f64,
    ) -> Glyph {
        match style {
            SeriesStyle::Solid => Glyph::Line {
                colour,
                dashed: false,
            },
            SeriesStyle::Dashed => Glyph::Line {
                colour,
                dashed: true,
            },
            SeriesStyle::Points => Glyph::Marker {
                shape,
                colour,
                size,
            },
            SeriesStyle::LinePoints => Glyph::LineMarker { colour, shape },
        }
    }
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

impl<DB: DrawingBackend> Canvas<'_, DB> {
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
        self.rect(rect, WHITE.mix(0.92).filled())?;
        self.rect(rect, RGBColor(160, 160, 160).stroke_width(stroke(1.0)))?;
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
}

/// The legend positions in matplotlib's "best" order of preference: the
/// corners first, then the edge midpoints.
const BEST_ORDER: [SeriesLabelPosition; 8] = [
    SeriesLabelPosition::UpperRight,
    SeriesLabelPosition::UpperLeft,
    SeriesLabelPosition::LowerLeft,
    SeriesLabelPosition::LowerRight,
    SeriesLabelPosition::MiddleRight,
    SeriesLabelPosition::MiddleLeft,
    SeriesLabelPosition::LowerMiddle,
    SeriesLabelPosition::UpperMiddle,
];

/// A `w` x `h` legend box at `position` in the plot area, inset from its
/// frame. (plotters lays out its own legend at these positions but does not
/// say where, so the box is placed here.)
pub(crate) fn legend_box(position: SeriesLabelPosition, area: &Rect, w: f64, h: f64) -> Rect {
    use SeriesLabelPosition::*;
    let inset = u(10.0);
    let (l, r) = (area.x0 + inset, area.x1 - inset - w);
    let (t, b) = (area.y0 + inset, area.y1 - inset - h);
    let cx = (area.x0 + area.x1 - w) / 2.0;
    let cy = (area.y0 + area.y1 - h) / 2.0;
    let (x, y) = match position {
        UpperLeft => (l, t),
        MiddleLeft => (l, cy),
        LowerLeft => (l, b),
        UpperMiddle => (cx, t),
        MiddleMiddle => (cx, cy),
        LowerMiddle => (cx, b),
        UpperRight => (r, t),
        MiddleRight => (r, cy),
        LowerRight => (r, b),
        Coordinate(x, y) => (x as f64, y as f64),
    };
    Rect::at(x, y, w, h)
}

/// Legend boxes at the corners and edge midpoints of the plot area, in
/// matplotlib's "best" order, for [`Occupancy::best`] to choose from.
pub(crate) fn legend_candidates(area: &Rect, w: f64, h: f64) -> Vec<Rect> {
    BEST_ORDER
        .into_iter()
        .map(|p| legend_box(p, area, w, h))
        .collect()
}

/// The first legend position, in matplotlib's "best" order, at which a `w` x
/// `h` legend inside `area` covers (nearly) none of `occ`; `None` where it
/// would hide data everywhere, and so goes beside the plot instead.
pub(crate) fn inside_spot(occ: &Occupancy, area: &Rect, w: f64, h: f64) -> Option<Rect> {
    let cands = legend_candidates(area, w, h);
    match occ.best(&cands, area, u(4.0)) {
        Some((i, cost)) if cost < 0.5 => Some(cands[i]),
        _ => None,
    }
}

/// Canvas pixels to keep free right of the plot area for a legend `w` wide
/// beside it.
pub(crate) fn margin_beside(w: f64) -> f64 {
    w + u(24.0)
}

/// A `w` x `h` legend box beside the plot area `area`, level with its top.
pub(crate) fn beside(area: &Rect, w: f64, h: f64) -> Rect {
    Rect::at(area.x1 + u(14.0), area.y0, w, h)
}

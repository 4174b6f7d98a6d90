//! Generic x-y line chart: frequency-versus-depth curves (paper Fig. 6), the
//! identification loci (Figs. 10 and 11) and Bode amplitude plots, with
//! optional logarithmic axes and labelled horizontal/vertical reference lines.

use std::path::Path;

use plotters::prelude::*;

use crate::PlotError;
use crate::axis::{Axis, extent};
use crate::canvas::{Canvas, DrawResult, Figure, write};
use crate::legend::{Glyph, LegendEntry, POINT_SHAPES, Shape, beside, inside_spot, margin_beside};
use crate::panel::{Frame, PixelMap, runs};
use crate::place::{Occupancy, Rect, cheapest};
use crate::theme::{DASH, GREY, LINE_W, NOTE_PX, POINT_SIZE, series_colour, stroke, u};

/// How a series is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesStyle {
    #[default]
    Solid,
    Dashed,
    Points,
    LinePoints,
}

/// One labelled curve; NaN (or, on a log axis, non-positive) points break the line.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    pub label: String,
    pub points: Vec<(f64, f64)>,
    pub style: SeriesStyle,
}

/// An x-y chart. Axis labels are printed as given, so they should carry units.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LineChart {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    pub log_y: bool,
    pub log_x: bool,
    /// Horizontal reference lines: y value and label.
    pub hlines: Vec<(f64, String)>,
    /// Vertical reference lines: x value and label.
    pub vlines: Vec<(f64, String)>,
}

/// Draw `chart` to `path` (`.png` or `.svg`).
pub fn line_chart(path: &Path, chart: &LineChart) -> Result<(), PlotError> {
    write(path, || Prepared::new(chart))
}

struct Prepared<'c> {
    chart: &'c LineChart,
    /// Per series, the unbroken runs of points in plotted units.
    runs: Vec<Vec<Vec<(f64, f64)>>>,
    x: Axis,
    y: Axis,
    hlines: Vec<(f64, &'c str)>,
    vlines: Vec<(f64, &'c str)>,
}

/// x is the independent variable and ends at its data; y gets some air.
fn axis_for(values: &[f64], log: bool, tight: bool) -> Option<Axis> {
    let (lo, hi) = extent(values.iter().copied())?;
    Some(if log {
        Axis::log(lo, hi)
    } else if tight {
        Axis::tight(lo, hi, 8)
    } else {
        Axis::padded(lo, hi, 8)
    })
}

impl<'c> Prepared<'c> {
    fn new(chart: &'c LineChart) -> Result<Self, PlotError> {
        let ok_x = |v: f64| v.is_finite() && (!chart.log_x || v > 0.0);
        let ok_y = |v: f64| v.is_finite() && (!chart.log_y || v > 0.0);
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        for s in &chart.series {
            for &(x, y) in &s.points {
                if ok_x(x) && ok_y(y) {
                    xs.push(x);
                    ys.push(y);
                }
            }
        }
        if xs.is_empty() {
            let why = if chart.log_x || chart.log_y {
                "no series has a finite point that a log axis can show"
            } else {
                "no series has a finite point"
            };
            return Err(PlotError::Empty(why.into()));
        }
        let hlines: Vec<_> = chart
            .hlines
            .iter()
            .filter(|(v, _)| ok_y(*v))
            .map(|(v, l)| (*v, l.as_str()))
            .collect();
        let vlines: Vec<_> = chart
            .vlines
            .iter()
            .filter(|(v, _)| ok_x(*v))
            .map(|(v, l)| (*v, l.as_str()))
            .collect();
        // Reference lines count towards the range so that none falls off the chart.
        xs.extend(vlines.iter().map(|l| l.0));
        ys.extend(hlines.iter().map(|l| l.0));
        let x = axis_for(&xs, chart.log_x, true).expect("xs not empty");
        let y = axis_for(&ys, chart.log_y, false).expect("ys not empty");
        let runs = chart
            .series
            .iter()
            .map(|s| {
                let pts = s.points.iter();
                runs(
                    pts.map(|&(px, py)| Some((x.to_plot(px)?, y.to_plot(py)?))),
                    |_, _| false,
                )
            })
            .collect();
        Ok(Prepared {
            chart,
            runs,
            x,
            y,
            hlines,
            vlines,
        })
    }

    fn entries(&self) -> Vec<LegendEntry> {
        self.chart
            .series
            .iter()
            .enumerate()
            .filter(|(_, s)| !s.label.is_empty())
            .map(|(i, s)| LegendEntry {
                label: s.label.clone(),
                glyph: Glyph::of_series(s.style, series_colour(i), point_shape(i), POINT_SIZE),
            })
            .collect()
    }
}

// Shapes vary with colour so that point series survive greyscale printing.
fn point_shape(i: usize) -> Shape {
    POINT_SHAPES[i % POINT_SHAPES.len()]
}

impl Figure for Prepared<'_> {
    fn draw<DB: DrawingBackend>(&self, canvas: &Canvas<'_, DB>) -> DrawResult<DB> {
        let entries = self.entries();
        let (lw, lh) = canvas.legend_size(&entries);
        // Legend inside the plot area if some corner is free, else after adding
        // headroom above the data, else outside on the right.
        let (y, margin_right, legend) = self.layout(canvas, lw, lh, !entries.is_empty())?;

        let frame = self.frame(&y, margin_right);
        let mut chart = frame.build(canvas)?;
        let map = PixelMap::of(&chart);
        frame.decorate(canvas, &mut chart, &map, true)?;
        drop(chart);
        let legend =
            (!entries.is_empty()).then(|| legend.unwrap_or_else(|| beside(&map.area, lw, lh)));

        let mut labels = Occupancy::default();
        if let Some(r) = legend {
            labels.add_box(r);
        }
        self.draw_references(canvas, &map, &y, &mut labels)?;

        let line = |i: usize| series_colour(i).stroke_width(stroke(LINE_W));
        for (i, (s, runs)) in self.chart.series.iter().zip(&self.runs).enumerate() {
            for run in runs {
                let px: Vec<(f64, f64)> = run.iter().map(|p| map.px(*p)).collect();
                match s.style {
                    SeriesStyle::Solid | SeriesStyle::LinePoints => canvas.path(&px, line(i))?,
                    SeriesStyle::Dashed => canvas.dashed(&px, DASH, line(i))?,
                    SeriesStyle::Points => {}
                }
                if matches!(s.style, SeriesStyle::Points | SeriesStyle::LinePoints) {
                    // Dense samples would merge into a thick band; keep markers apart.
                    let mut last: Option<(f64, f64)> = None;
                    for &p in &px {
                        if last.is_none_or(|q| (p.0 - q.0).hypot(p.1 - q.1) >= u(14.0)) {
                            canvas.marker(p, point_shape(i), series_colour(i), POINT_SIZE)?;
                            last = Some(p);
                        }
                    }
                }
            }
        }

        if let Some(r) = legend {
            canvas.legend(&entries, &r)?;
        }
        canvas.frame(&map.area)
    }
}

fn headroom(y: &Axis, frac: f64) -> Axis {
    let span = y.hi - y.lo;
    let frac = (frac + 0.05).min(0.6);
    Axis::tight(y.lo, y.hi + frac * span / (1.0 - frac), 8)
}

impl Prepared<'_> {
    fn frame<'f>(&'f self, y: &'f Axis, margin_right: f64) -> Frame<'f> {
        Frame {
            title: &self.chart.title,
            x_desc: &self.chart.x_label,
            y_desc: &self.chart.y_label,
            x: &self.x,
            y,
            margin_right,
            margin_top: 0.0,
        }
    }

    fn layout<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<'_, DB>,
        lw: f64,
        lh: f64,
        has_legend: bool,
    ) -> Result<(Axis, f64, Option<Rect>), DrawingAreaErrorKind<DB::ErrorType>> {
        if !has_legend {
            return Ok((self.y.clone(), 0.0, None));
        }
        let mut y = self.y.clone();
        for attempt in 0..2 {
            let chart = self.frame(&y, 0.0).build(canvas)?;
            let map = PixelMap::of(&chart);
            drop(chart);
            let occ = self.occupancy(&map, &y, 0.004);
            if let Some(r) = inside_spot(&occ, &map.area, lw, lh) {
                return Ok((y, 0.0, Some(r)));
            }
            if attempt == 0 && !self.chart.log_y {
                let h = (map.area.y1 - map.area.y0).max(1.0);
                y = headroom(&self.y, (lh + u(20.0)) / h);
            }
        }
        Ok((self.y.clone(), margin_beside(lw), None))
    }

    /// Data pixels; reference lines weigh `ref_weight` each sample, since a
    /// legend may hide a stretch of one but a label should not sit on it.
    fn occupancy(&self, map: &PixelMap, y: &Axis, ref_weight: f64) -> Occupancy {
        let mut occ = Occupancy::default();
        for run in self.runs.iter().flatten() {
            let px: Vec<_> = run.iter().map(|p| map.px(*p)).collect();
            occ.add_path(&px, 1.0);
        }
        for (v, _) in &self.hlines {
            if let Some(p) = y.to_plot(*v) {
                occ.add_path(
                    &[map.px((self.x.lo, p)), map.px((self.x.hi, p))],
                    ref_weight,
                );
            }
        }
        for (v, _) in &self.vlines {
            if let Some(p) = self.x.to_plot(*v) {
                occ.add_path(&[map.px((p, y.lo)), map.px((p, y.hi))], ref_weight);
            }
        }
        occ
    }

    fn draw_references<DB: DrawingBackend>(
        &self,
        canvas: &Canvas<'_, DB>,
        map: &PixelMap,
        y: &Axis,
        labels: &mut Occupancy,
    ) -> DrawResult<DB> {
        let data = self.occupancy(map, y, 0.3);
        let area = map.area.inflate(-u(3.0));
        let gap = u(5.0);
        for (v, label) in &self.hlines {
            let Some(p) = y.to_plot(*v) else { continue };
            let (a, b) = (map.px((self.x.lo, p)), map.px((self.x.hi, p)));
            canvas.reference(a, b)?;
            if label.is_empty() {
                continue;
            }
            let (w, h) = canvas.text_size(label, NOTE_PX);
            let py = a.1;
            let (l, r) = (area.x0 + u(6.0), area.x1 - u(6.0) - w);
            let cands = [
                Rect::at(r, py - h - gap, w, h),
                Rect::at(l, py - h - gap, w, h),
                Rect::at(r, py + gap, w, h),
                Rect::at(l, py + gap, w, h),
                Rect::at((l + r) / 2.0, py - h - gap, w, h),
                Rect::at((l + r) / 2.0, py + gap, w, h),
            ];
            place(canvas, &cands, &area, &data, labels, label)?;
        }
        for (v, label) in &self.vlines {
            let Some(p) = self.x.to_plot(*v) else {
                continue;
            };
            let (a, b) = (map.px((p, y.lo)), map.px((p, y.hi)));
            canvas.reference(a, b)?;
            if label.is_empty() {
                continue;
            }
            let (w, h) = canvas.text_size(label, NOTE_PX);
            let px = a.0;
            let (t, bot) = (area.y0 + u(6.0), area.y1 - u(6.0) - h);
            let mut cands = Vec::new();
            for yy in [t, bot, t + 1.5 * h, bot - 1.5 * h, (t + bot) / 2.0] {
                cands.push(Rect::at(px + gap, yy, w, h));
                cands.push(Rect::at(px - gap - w, yy, w, h));
            }
            place(canvas, &cands, &area, &data, labels, label)?;
        }
        Ok(())
    }
}

/// Put a reference-line label in the candidate box that covers the least
/// data and no other label or the legend.
fn place<DB: DrawingBackend>(
    canvas: &Canvas<'_, DB>,
    cands: &[Rect],
    area: &Rect,
    data: &Occupancy,
    labels: &mut Occupancy,
    text: &str,
) -> DrawResult<DB> {
    let best = cheapest(cands, area, |r| {
        let probe = r.inflate(u(2.0));
        data.cost(&probe) + labels.cost(&probe)
    });
    if let Some((i, _)) = best {
        labels.add_box(cands[i]);
        canvas.note(text, &cands[i], &GREY)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testutil::{Pixels, assert_writes, svg_polylines, temp_dir, written_png};
    use crate::theme::SCALE;

    /// First bending frequency falling with crack depth, as in paper Fig. 6.
    fn fig6() -> LineChart {
        let depth: Vec<f64> = (0..=60).map(|d| d as f64).collect();
        let curve = |loc: f64| -> Vec<(f64, f64)> {
            depth
                .iter()
                .map(|&d| (d, 71.4 - 20.0 * (d / 60.0).powi(2) * (1.0 - loc / 100.0)))
                .collect()
        };
        LineChart {
            title: "First natural frequency versus crack depth".into(),
            x_label: "crack depth [% of diameter]".into(),
            y_label: "natural frequency [Hz]".into(),
            series: vec![
                Series {
                    label: "crack at 10 % of length".into(),
                    points: curve(10.0),
                    style: SeriesStyle::Solid,
                },
                Series {
                    label: "crack at 50 % of length".into(),
                    points: curve(50.0),
                    style: SeriesStyle::Dashed,
                },
                Series {
                    label: "measured".into(),
                    points: (0..=6)
                        .map(|k| {
                            let d = 10.0 * k as f64;
                            (
                                d,
                                71.4 - 20.0 * (d / 60.0).powi(2) * 0.9 + 0.3 * (k as f64).sin(),
                            )
                        })
                        .collect(),
                    style: SeriesStyle::Points,
                },
            ],
            hlines: vec![(60.7, "measured 60.7 Hz".into())],
            vlines: vec![(40.0, "depth estimate 40 %".into())],
            ..Default::default()
        }
    }

    /// Small rotations (1e-4 rad) on a log axis: model against a measured
    /// run-up with a dropout (NaN gap).
    fn bode() -> LineChart {
        let amp = |n: f64, res: f64, zeta: f64| {
            let r = n / res;
            1e-4 * r * r / ((1.0 - r * r).powi(2) + (2.0 * zeta * r).powi(2)).sqrt()
        };
        let speeds = (1..=400).map(|k| k as f64 * 0.5);
        LineChart {
            title: "Bode amplitude, 2X component".into(),
            x_label: "shaft speed [Hz]".into(),
            y_label: "rotation amplitude [rad]".into(),
            series: vec![
                Series {
                    label: "model, ζ = 0.02".into(),
                    points: speeds.clone().map(|n| (n, amp(n, 60.7, 0.02))).collect(),
                    style: SeriesStyle::Solid,
                },
                Series {
                    label: "rig run-up".into(),
                    points: speeds
                        .step_by(4)
                        .map(|n| {
                            let gap = (75.0..80.0).contains(&n);
                            (n, if gap { f64::NAN } else { amp(n, 59.8, 0.035) })
                        })
                        .collect(),
                    style: SeriesStyle::LinePoints,
                },
            ],
            log_y: true,
            vlines: vec![(60.7, "2X resonance".into())],
            ..Default::default()
        }
    }

    /// Linear axis with 1e-4 rad magnitudes needs scientific tick labels.
    fn small() -> LineChart {
        LineChart {
            title: "Crack breathing: slope at the crack".into(),
            x_label: "shaft angle [deg]".into(),
            y_label: "slope [rad]".into(),
            series: vec![Series {
                label: "".into(),
                points: (0..=360)
                    .map(|a| {
                        let a = a as f64;
                        (a, 2.5e-4 * a.to_radians().cos() + 0.4e-4)
                    })
                    .collect(),
                style: SeriesStyle::Solid,
            }],
            hlines: vec![(0.0, "".into())],
            ..Default::default()
        }
    }

    #[test]
    fn renders_png_and_svg() {
        let dir = temp_dir("lines");
        for (name, chart) in [("fig6", fig6()), ("bode", bode()), ("small", small())] {
            assert_writes(dir.path(), &format!("lines_{name}"), |p| {
                line_chart(p, &chart)
            });
        }
    }

    #[test]
    fn rejects_bad_extension() {
        let dir = temp_dir("lines-ext");
        let err = line_chart(&dir.path().join("a.pdf"), &fig6()).unwrap_err();
        assert!(
            matches!(err, PlotError::Extension(ref e) if e == "pdf"),
            "{err}"
        );
        let err = line_chart(&dir.path().join("noext"), &fig6()).unwrap_err();
        assert!(matches!(err, PlotError::Extension(_)), "{err}");
    }

    #[test]
    fn rejects_nothing_finite() {
        let dir = temp_dir("lines-nan");
        let path = dir.path().join("nan.png");
        let chart = LineChart {
            series: vec![Series {
                label: "all NaN".into(),
                points: vec![(f64::NAN, 1.0), (2.0, f64::NAN)],
                style: SeriesStyle::Solid,
            }],
            ..Default::default()
        };
        assert!(matches!(
            line_chart(&path, &chart),
            Err(PlotError::Empty(_))
        ));
        assert!(!path.exists(), "no file for an empty chart");
        let log = LineChart {
            log_y: true,
            series: vec![Series {
                points: vec![(1.0, 0.0), (2.0, -1.0)],
                ..Default::default()
            }],
            ..Default::default()
        };
        assert!(matches!(line_chart(&path, &log), Err(PlotError::Empty(_))));
        assert!(matches!(
            line_chart(&path, &LineChart::default()),
            Err(PlotError::Empty(_))
        ));
    }

    #[test]
    fn nan_and_log_invalid_points_break_lines() {
        let points = vec![
            (0.0, 1.0),
            (1.0, 2.0),
            (2.0, f64::NAN),
            (3.0, 1.0),
            (4.0, -2.0),
            (5.0, 3.0),
            (6.0, 4.0),
        ];
        let mut chart = LineChart {
            series: vec![Series {
                points,
                ..Default::default()
            }],
            ..Default::default()
        };
        let runs = |c: &LineChart| {
            Prepared::new(c).unwrap().runs[0]
                .iter()
                .map(Vec::len)
                .collect::<Vec<_>>()
        };
        assert_eq!(runs(&chart), vec![2, 4]);
        chart.log_y = true;
        assert_eq!(runs(&chart), vec![2, 1, 2]);
    }

    #[test]
    fn single_point_and_unwritable_path() {
        let dir = temp_dir("lines-one");
        let chart = LineChart {
            series: vec![Series {
                points: vec![(3.0, 3.0)],
                style: SeriesStyle::Points,
                ..Default::default()
            }],
            ..Default::default()
        };
        let path = dir.path().join("one.svg");
        line_chart(&path, &chart).unwrap();
        assert!(path.exists());
        let bad = dir.path().join("missing-dir").join("x.png");
        assert!(matches!(
            line_chart(&bad, &chart),
            Err(PlotError::Draw { .. })
        ));
    }

    /// Two horizontal series at known heights over x = 0..10, without labels
    /// so that no legend sample shares their colours.
    fn levels() -> LineChart {
        let flat = |y: f64| Series {
            points: (0..=10).map(|x| (x as f64, y)).collect(),
            ..Default::default()
        };
        LineChart {
            title: "Two levels".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![flat(3.0), flat(10.0)],
            ..Default::default()
        }
    }

    #[test]
    fn horizontal_series_sit_in_the_rows_the_axis_maps_them_to() {
        let chart = levels();
        let img = written_png("lines-levels", |p| line_chart(p, &chart));
        let frame = img.frame();
        assert!(frame.right - frame.left > 500.0 && frame.bottom - frame.top > 400.0);
        let y = Prepared::new(&chart).unwrap().y;
        let rows: Vec<f64> = chart
            .series
            .iter()
            .map(|s| frame.row(s.points[0].1, y.lo, y.hi))
            .collect();
        assert!(rows[0] - rows[1] > 200.0, "{rows:?}");
        for (i, want) in rows.into_iter().enumerate() {
            let px = img.find(series_colour(i), 60.0);
            assert!(px.len() > 500, "series {i}: {} pixels", px.len());
            for &(x, y) in &px {
                assert!(
                    (y as f64 - want).abs() <= 2.5,
                    "series {i}: pixel ({x}, {y}) far from row {want:.1}"
                );
            }
            let mean = px.iter().map(|p| p.1 as f64).sum::<f64>() / px.len() as f64;
            assert!(
                (mean - want).abs() <= 1.0,
                "series {i}: row {mean:.2}, want {want:.2}"
            );
            // x = 0..10 is the whole tight x axis: frame to frame.
            let x0 = px.iter().map(|p| p.0).min().unwrap() as f64;
            let x1 = px.iter().map(|p| p.0).max().unwrap() as f64;
            assert!(
                x0 <= frame.left + 3.0 && x1 >= frame.right - 3.0,
                "{x0} {x1} {frame:?}"
            );
        }
    }

    #[test]
    fn svg_holds_the_same_polyline_as_the_png() {
        let dir = temp_dir("lines-svg");
        let chart = levels();
        let png_path = dir.path().join("levels.png");
        let svg_path = dir.path().join("levels.svg");
        line_chart(&png_path, &chart).unwrap();
        line_chart(&svg_path, &chart).unwrap();
        let img = Pixels::read(&png_path);
        let frame = img.frame();
        let svg = std::fs::read_to_string(&svg_path).unwrap();
        for (i, s) in chart.series.iter().enumerate() {
            let lines = svg_polylines(&svg, series_colour(i));
            assert_eq!(lines.len(), 1, "series {i}: {lines:?}");
            let line = &lines[0];
            assert_eq!(line.len(), s.points.len());
            // Canvas units are SCALE figure pixels.
            let rows: Vec<f64> = line.iter().map(|p| p.1 / SCALE).collect();
            assert!(rows.iter().all(|&r| r == rows[0]), "not level: {rows:?}");
            let px = img.find(series_colour(i), 60.0);
            let mean = px.iter().map(|p| p.1 as f64).sum::<f64>() / px.len() as f64;
            assert!(
                (rows[0] - mean).abs() <= 1.0,
                "SVG row {} PNG row {mean}",
                rows[0]
            );
            let (x0, x1) = (line[0].0 / SCALE, line[line.len() - 1].0 / SCALE);
            assert!((x0 - frame.left).abs() <= 2.0 && (x1 - frame.right).abs() <= 2.0);
        }
    }
}

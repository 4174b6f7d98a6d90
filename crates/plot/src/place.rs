//! Placement on the canvas: rectangles in canvas pixels and the occupancy of
//! a plot area by data and text, so that legends, labels and notes go where
//! they cover least.

use crate::theme::u;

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

/// The points of a polyline with more put in along each segment, at most
/// `step` apart (and at most 4000 a segment), so that what looks at points
/// sees a long straight segment along its length, not only at its ends.
pub(crate) fn resample(pts: &[(f64, f64)], step: f64) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(pts.len() * 2);
    for w in pts.windows(2) {
        let (a, b) = (w[0], w[1]);
        let n = ((b.0 - a.0).hypot(b.1 - a.1) / step)
            .ceil()
            .clamp(1.0, 4000.0) as usize;
        for k in 0..n {
            let t = k as f64 / n as f64;
            out.push((a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1)));
        }
    }
    if let Some(&p) = pts.last() {
        out.push(p);
    }
    out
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
        self.points.extend(
            resample(pts, u(3.0))
                .into_iter()
                .map(|(x, y)| (x, y, weight)),
        );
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

    /// The candidate inside `area` that covers least, with `pad` of air.
    pub(crate) fn best(&self, candidates: &[Rect], area: &Rect, pad: f64) -> Option<(usize, f64)> {
        cheapest(candidates, area, |r| self.cost(&r.inflate(pad)))
    }
}

/// The index and cost of the cheapest of `candidates` inside `area`; earlier
/// ones win ties, so candidates are listed in order of preference.
pub(crate) fn cheapest(
    candidates: &[Rect],
    area: &Rect,
    cost: impl Fn(&Rect) -> f64,
) -> Option<(usize, f64)> {
    candidates
        .iter()
        .enumerate()
        .filter(|(_, r)| r.within(area))
        .map(|(i, r)| (i, cost(r)))
        .fold(None, |acc: Option<(usize, f64)>, (i, c)| match acc {
            Some((_, best)) if best <= c => acc,
            _ => Some((i, c)),
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_segment() {
        let r = Rect::at(0.0, 0.0, 10.0, 10.0);
        let (t0, t1) = r.clip((-10.0, 5.0), (20.0, 5.0)).unwrap();
        assert!((t0 - 1.0 / 3.0).abs() < 1e-12 && (t1 - 2.0 / 3.0).abs() < 1e-12);
        assert!(r.clip((-10.0, 15.0), (20.0, 15.0)).is_none());
    }
}

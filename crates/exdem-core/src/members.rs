//! Structural members (beams, columns, frames) as multi-row strips of elements along a centreline
//! polyline, for the pore-spring law.
//!
//! Bending stiffness comes from the section having several element rows (the outer rows carry the
//! bending stress through the pore springs), not from an extra rotational spring: a multi-row
//! strip is the same continuum as any other region (it cracks, its links break, it becomes
//! debris), and shear deformation comes out of the same springs, so the member behaves as a
//! Timoshenko beam without a separate calibration of a moment spring and its failure law.
//!
//! A straight piece of length L, depth h and n rows is a hexagonal strip: rows at h/n apart
//! across the axis, elements 2r' apart along it (r' = L/2M with M = round(L/2r), r = h/(n√3)),
//! odd rows offset by r'. Even rows start and end on the piece's end lines, so supports and joints
//! sit at the centreline points. The disc radius is min(r, r'); each element's tributary area is
//! 2r'·h/n (half of it for the end elements of even rows), so the strip's mass is ρ L h l.
//! Where pieces meet (polyline corners, or members sharing a point) a later piece whose end lies
//! inside an earlier strip starts just beyond that strip's face, its elements that
//! would still fall inside or overlap an earlier strip are dropped, and the links made by
//! `[links] gap_tolerance` tie the two lattices together: a rigid joint. Run a column's
//! centreline to the top face of the beam it carries so that the corner is filled; a
//! `gap_tolerance` of 0.5 links the two lattices at the joint and still only first neighbours
//! inside a strip (second neighbours are 0.73 (r_i + r_j) apart).

use crate::geom::{add, dot, norm, perp, scale, sub, Vec2};
use crate::packing::Disc;

/// The most elements one member may have (as a packing's discs).
const MAX_MEMBER_ELEMENTS: usize = 10_000_000;

/// The geometry of one member.
#[derive(Clone, Debug, PartialEq)]
pub struct Member {
    pub name: String,
    pub points: Vec<Vec2>,
    pub depth: f64,
    pub rows: usize,
}

/// Elements of a member: discs with their tributary areas, and the faces at both ends.
#[derive(Clone, Debug, Default)]
pub struct BuiltMember {
    pub discs: Vec<Disc>,
    pub areas: Vec<f64>,
    /// Indices (into `discs`) of the elements on the start and end lines of the centreline.
    pub start_face: Vec<usize>,
    pub end_face: Vec<usize>,
    /// The element of each end face nearest the centreline point (a pinned support).
    pub start_centre: usize,
    pub end_centre: usize,
    /// Where reinforcing bars run: consecutive elements of the two outer rows of every piece, and
    /// from the end element of an outer row at a joint to the nearest element of the earlier
    /// piece (the bar's anchorage through the joint). Indices count all elements built into the
    /// same [`Layout`], in build order.
    pub bars: Vec<[usize; 2]>,
}

/// What earlier pieces occupy: their strips and their elements, for joints.
#[derive(Clone, Debug, Default)]
pub struct Layout {
    footprints: Vec<Footprint>,
    discs: Vec<Disc>,
    /// `discs` by cell of side `cell` (the largest radius so far), so that `taken` looks at the
    /// discs near a point only: a scan of every earlier disc made joined members O(N²) to build
    /// (80,000 elements in 12 s).
    cell: f64,
    grid: std::collections::HashMap<(i64, i64), Vec<u32>>,
}

impl Layout {
    /// Whether an element at p of radius r would fall inside or overlap an earlier piece.
    /// How far from `p` along `dir` (up to `limit`) the point leaves every earlier strip.
    fn exit(&self, p: Vec2, dir: Vec2, limit: f64) -> f64 {
        let h = limit / 400.0;
        let mut t = 0.0;
        while t < limit && self.footprints.iter().any(|f| f.holds(add(p, scale(dir, t)))) {
            t += h;
        }
        t
    }

    /// The earlier element nearest to p within `reach`, by its index in the layout.
    fn anchor(&self, p: Vec2, reach: f64) -> Option<usize> {
        let distance = |d: &Disc| (d.x - p[0]).hypot(d.z - p[1]);
        (0..self.discs.len()).filter(|&k| distance(&self.discs[k]) < reach).min_by(|&a, &b| distance(&self.discs[a]).total_cmp(&distance(&self.discs[b])))
    }

    fn taken(&self, upto: usize, p: Vec2, r: f64) -> bool {
        if self.footprints[..upto].iter().any(|f| f.holds(p)) {
            return true;
        }
        if self.discs.is_empty() {
            return false;
        }
        // Every disc that may overlap lies within cell + r of p: that many cells either side.
        let reach = ((self.cell + r) / self.cell).ceil() as i64;
        let (cx, cz) = self.cell_of(p);
        (cx - reach..=cx + reach).any(|i| {
            (cz - reach..=cz + reach).any(|j| {
                self.grid.get(&(i, j)).is_some_and(|ks| {
                    ks.iter().any(|&k| {
                        let d = &self.discs[k as usize];
                        (d.x - p[0]).hypot(d.z - p[1]) < d.r + r - 1e-9 * r
                    })
                })
            })
        })
    }

    fn cell_of(&self, p: Vec2) -> (i64, i64) {
        ((p[0] / self.cell).floor() as i64, (p[1] / self.cell).floor() as i64)
    }

    /// Add discs of a finished piece; the grid is rebuilt when a larger radius comes.
    fn extend(&mut self, discs: &[Disc]) {
        let largest = discs.iter().map(|d| d.r).fold(self.cell, f64::max);
        let from = if largest > self.cell {
            self.cell = largest;
            self.grid.clear();
            0
        } else {
            self.discs.len()
        };
        self.discs.extend_from_slice(discs);
        for k in from..self.discs.len() {
            let key = self.cell_of([self.discs[k].x, self.discs[k].z]);
            self.grid.entry(key).or_default().push(k as u32);
        }
    }
}

/// The rectangle of one straight piece.
#[derive(Clone, Copy, Debug)]
struct Footprint {
    a: Vec2,
    axis: Vec2,
    length: f64,
    half_depth: f64,
    /// Half the along-axis spacing: the strip's elements reach this far past its end lines.
    reach: f64,
}

impl Footprint {
    fn holds(&self, p: Vec2) -> bool {
        let d = sub(p, self.a);
        let (s, q) = (dot(d, self.axis), dot(d, perp(self.axis)));
        s > -self.reach && s < self.length + self.reach && q.abs() < self.half_depth
    }
}

impl Member {
    /// Check the geometry; the message starts with the key it concerns.
    pub fn validate(&self) -> Result<(), String> {
        if self.points.len() < 2 {
            return Err(format!("points = {} points: a member needs at least two", self.points.len()));
        }
        if !(self.depth.is_finite() && self.depth > 0.0) {
            return Err(format!("depth = {}: must be a finite number > 0", self.depth));
        }
        if self.rows < 2 {
            return Err(format!("rows = {}: bending needs at least two element rows", self.rows));
        }
        let r = self.depth / (self.rows as f64 * 3f64.sqrt());
        let mut elements = 0.0;
        for (k, w) in self.points.windows(2).enumerate() {
            if !(w[0][0].is_finite() && w[0][1].is_finite() && w[1][0].is_finite() && w[1][1].is_finite()) {
                return Err(format!("points = point {k}: coordinates must be finite"));
            }
            let length = norm(sub(w[1], w[0]));
            if !length.is_finite() {
                return Err(format!("points = segment {k}: its length overflows"));
            }
            if length < 2.0 * r {
                return Err(format!("points = segment {k} of {length} m: shorter than two element spacings ({:.4} m)", 2.0 * r));
            }
            elements += (length / (2.0 * r) + 1.0) * self.rows as f64;
        }
        // The same bound as a packing's: beyond it the model would not fit in memory.
        if elements > MAX_MEMBER_ELEMENTS as f64 {
            return Err(format!("points = about {elements:.3e} elements ({} rows of r = {r:.3e} m): more than {MAX_MEMBER_ELEMENTS} in one member", self.rows));
        }
        Ok(())
    }

    /// Elements of this member, leaving out those inside or overlapping earlier pieces
    /// (`layout`); adds this member's pieces to `layout`.
    pub fn build(&self, layout: &mut Layout) -> BuiltMember {
        let n = self.rows;
        let row_spacing = self.depth / n as f64;
        let r = row_spacing / 3f64.sqrt();
        let mut out = BuiltMember::default();
        let origin = layout.discs.len();
        let last_piece = self.points.len() - 2;
        for (k, w) in self.points.windows(2).enumerate() {
            let (a0, b0) = (w[0], w[1]);
            let axis = scale(sub(b0, a0), 1.0 / norm(sub(b0, a0)));
            // An end inside an earlier strip is a joint: the strip starts where its first elements
            // are one spacing 2r from that strip's outer row (which lies (√3/2) r inside its face),
            // i.e. (2 − √3/2) r beyond the face, 1.15 r with a margin against overlap.
            let half = 0.5 * norm(sub(b0, a0));
            let (ta, tb) = (layout.exit(a0, axis, half), layout.exit(b0, scale(axis, -1.0), half));
            let pad = |t: f64| if t > 0.0 { t + 1.15 * r } else { 0.0 };
            let (a, b) = (add(a0, scale(axis, pad(ta))), sub(b0, scale(axis, pad(tb))));
            let length = norm(sub(b, a));
            let across = perp(axis);
            let spans = (length / (2.0 * r)).round().max(1.0) as usize;
            let step = length / spans as f64;
            let radius = r.min(0.5 * step);
            let (earlier, placed) = (layout.footprints.len(), out.discs.len());
            for row in 0..n {
                let outer = row == 0 || row == n - 1;
                let mut previous: Option<usize> = None;
                let q = -0.5 * self.depth + (row as f64 + 0.5) * row_spacing;
                let (first, count) = if row % 2 == 0 { (0.0, spans + 1) } else { (0.5 * step, spans) };
                for m in 0..count {
                    let s = first + step * m as f64;
                    let p = add(a, add(scale(axis, s), scale(across, q)));
                    if layout.taken(earlier, p, radius) {
                        continue;
                    }
                    let on_end = row % 2 == 0 && (m == 0 || m == spans);
                    let last_of_row = m + 1 == count;
                    out.areas.push(if on_end { 0.5 } else { 1.0 } * step * row_spacing);
                    out.discs.push(Disc { x: p[0], z: p[1], r: radius });
                    let me = out.discs.len() - 1;
                    if let (true, Some(before)) = (outer, previous) {
                        out.bars.push([origin + before, origin + me]);
                    }
                    if outer && previous.is_none() && ta > 0.0 {
                        out.bars.extend(layout.anchor(p, 4.0 * radius).map(|k| [k, origin + me]));
                    }
                    // The offset outer row stops half a spacing short of a free end: anchor its
                    // bar to the nearest element on the end line (where a support holds).
                    let offset_row = outer && row % 2 == 1;
                    if offset_row && previous.is_none() && ta == 0.0 && k == 0 {
                        out.bars.extend(nearest_in(&out.discs, &out.start_face, p).map(|f| [origin + f, origin + me]));
                    }
                    if offset_row && last_of_row && tb == 0.0 && k == last_piece {
                        out.bars.extend(nearest_in(&out.discs, &out.end_face, p).map(|f| [origin + f, origin + me]));
                    }
                    if outer && last_of_row && tb > 0.0 {
                        out.bars.extend(layout.anchor(p, 4.0 * radius).map(|k| [k, origin + me]));
                    }
                    previous = Some(me);
                    if on_end && m == 0 && k == 0 && ta == 0.0 {
                        out.start_face.push(out.discs.len() - 1);
                    }
                    if on_end && m == spans && k == last_piece && tb == 0.0 {
                        out.end_face.push(out.discs.len() - 1);
                    }
                }
            }
            layout.footprints.push(Footprint { a, axis, length, half_depth: 0.5 * self.depth, reach: 0.5 * step });
            layout.extend(&out.discs[placed..]);
        }
        out.start_centre = nearest_in(&out.discs, &out.start_face, self.points[0]).unwrap_or(usize::MAX);
        out.end_centre = nearest_in(&out.discs, &out.end_face, *self.points.last().unwrap()).unwrap_or(usize::MAX);
        out
    }
}

/// The element of `set` nearest to p.
fn nearest_in(discs: &[Disc], set: &[usize], p: Vec2) -> Option<usize> {
    let d = |k: usize| norm(sub([discs[k].x, discs[k].z], p));
    set.iter().copied().min_by(|&i, &j| d(i).total_cmp(&d(j)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_straight_member_has_the_strip_mass_and_end_faces_on_the_end_lines() {
        let m = Member { name: "beam".into(), points: vec![[0.0, 0.0], [10.0, 0.0]], depth: 1.0, rows: 4 };
        m.validate().unwrap();
        let b = m.build(&mut Layout::default());
        let area: f64 = b.areas.iter().sum();
        assert!((area - 10.0).abs() < 1e-12, "area {area}");
        assert_eq!(b.start_face.len(), 2);
        // Bars along both outer rows (one even, one odd row here): one per spacing,
        let spans = (10.0f64 / (2.0 / (4.0 * 3f64.sqrt()))).round() as usize;
        // plus the anchorage of the offset row into both end faces.
        assert_eq!(b.bars.len(), spans + (spans - 1) + 2);
        assert!(b.start_face.iter().all(|&i| b.discs[i].x.abs() < 1e-12));
        assert!(b.end_face.iter().all(|&i| (b.discs[i].x - 10.0).abs() < 1e-12));
        let zs: Vec<f64> = b.start_face.iter().map(|&i| b.discs[i].z).collect();
        assert!((zs[0] + 0.375).abs() < 1e-12 && (zs[1] - 0.125).abs() < 1e-12, "{zs:?}");
    }

    #[test]
    fn members_meeting_at_a_corner_do_not_overlap() {
        let column = Member { name: "c".into(), points: vec![[0.0, 0.0], [0.0, 4.25]], depth: 0.5, rows: 4 };
        let beam = Member { name: "b".into(), points: vec![[0.0, 4.0], [6.0, 4.0]], depth: 0.5, rows: 4 };
        let mut layout = Layout::default();
        let (c, b) = (column.build(&mut layout), beam.build(&mut layout));
        for p in &b.discs {
            for q in &c.discs {
                let d = (p.x - q.x).hypot(p.z - q.z);
                assert!(d >= p.r + q.r - 1e-9, "overlap {d} < {} at ({}, {})", p.r + q.r, p.x, p.z);
            }
        }
        assert!(Member { rows: 1, ..beam.clone() }.validate().unwrap_err().starts_with("rows"));
        // The beam's two outer bars are anchored into the column (indices below the column's count).
        let anchors = b.bars.iter().filter(|p| p[0] < c.discs.len()).count();
        assert_eq!(anchors, 2, "{:?}", b.bars.iter().filter(|p| p[0] < c.discs.len()).collect::<Vec<_>>());
    }

    #[test]
    fn the_layout_grid_finds_the_same_overlaps_as_a_scan_of_every_disc() {
        // Two members of different radii (the grid is rebuilt for the larger), then probes of
        // several radii on a fine raster around them: `taken` by cells against the plain scan.
        let mut layout = Layout::default();
        Member { name: "thin".into(), points: vec![[0.0, 0.0], [3.0, 0.0]], depth: 0.2, rows: 3 }.build(&mut layout);
        Member { name: "thick".into(), points: vec![[1.0, -2.0], [1.0, 2.0]], depth: 0.9, rows: 2 }.build(&mut layout);
        let scan = |p: Vec2, r: f64| layout.discs.iter().any(|d| (d.x - p[0]).hypot(d.z - p[1]) < d.r + r - 1e-9 * r);
        let mut hits = 0;
        for r in [0.01, 0.1, 0.7] {
            for i in 0..120 {
                for j in 0..120 {
                    let p = [-1.0 + 5.0 * i as f64 / 119.0, -3.0 + 6.0 * j as f64 / 119.0];
                    assert_eq!(layout.taken(0, p, r), scan(p, r), "p = {p:?}, r = {r}");
                    hits += usize::from(scan(p, r));
                }
            }
        }
        assert!(hits > 1000 && hits < 3 * 120 * 120, "{hits}");
    }
}

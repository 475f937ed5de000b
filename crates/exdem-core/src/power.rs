//! The power (Laguerre) diagram of a set of elements in the reference configuration: each
//! element's cell, the pairs whose cells share a face (links of a continuum), and the face each
//! link stands for (its length and midpoint; the cell gradient of the elastic-wave law
//! integrates u over these faces).

use crate::geom::{norm, sub, Vec2};
use crate::model::{Elements, Model};

/// The face between the two power cells of a link's elements; length 0 when they do not touch.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Face {
    pub length: f64,
    pub midpoint: Vec2,
}

/// A convex polygon relative to the element centre; `label[k]` names the side from vertex k to
/// k + 1: the neighbour whose bisector made it, or `u32::MAX` for an outer side.
#[derive(Clone, Debug, Default)]
struct Cell {
    vertex: Vec<Vec2>,
    label: Vec<u32>,
}

impl Cell {
    fn square(half: f64) -> Cell {
        Cell { vertex: vec![[-half, -half], [half, -half], [half, half], [-half, half]], label: vec![u32::MAX; 4] }
    }

    /// Keeps the part with p·n ≤ c; the new side is labelled `label`.
    fn clip(&mut self, n: Vec2, c: f64, label: u32) {
        let m = self.vertex.len();
        let mut out = Cell::default();
        for k in 0..m {
            let (a, b) = (self.vertex[k], self.vertex[(k + 1) % m]);
            let fa = a[0] * n[0] + a[1] * n[1] - c;
            let fb = b[0] * n[0] + b[1] * n[1] - c;
            let cross = || {
                let t = fa / (fa - fb);
                [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
            };
            if fa <= 0.0 {
                out.vertex.push(a);
                out.label.push(self.label[k]);
                if fb > 0.0 {
                    out.vertex.push(cross());
                    out.label.push(label);
                }
            } else if fb < 0.0 {
                out.vertex.push(cross());
                out.label.push(self.label[k]);
            }
        }
        *self = out;
    }

    fn area(&self) -> f64 {
        let m = self.vertex.len();
        0.5 * (0..m)
            .map(|k| {
                let (a, b) = (self.vertex[k], self.vertex[(k + 1) % m]);
                a[0] * b[1] - a[1] * b[0]
            })
            .sum::<f64>()
    }

    /// Length and midpoint (relative to the centre) of the side labelled `label`.
    fn side(&self, label: u32) -> Option<(f64, Vec2)> {
        let m = self.vertex.len();
        (0..m).find(|&k| self.label[k] == label).map(|k| {
            let (a, b) = (self.vertex[k], self.vertex[(k + 1) % m]);
            (norm(sub(b, a)), [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])])
        })
    }
}

/// The cell of a surface element is open where no neighbour bounds it (the square's sides). It
/// is cut by the line normal to the open sides' mean outward normal that leaves it the element's
/// tributary area: on a straight surface this is the packing's outline, so the free surface is
/// flat and carries no spurious traction.
fn surface_clip(cell: &Cell, area: f64) -> Cell {
    let m = cell.vertex.len();
    let mut out = [0.0; 2];
    for k in (0..m).filter(|&k| cell.label[k] == u32::MAX) {
        let (a, b) = (cell.vertex[k], cell.vertex[(k + 1) % m]);
        out = [out[0] + (b[1] - a[1]), out[1] - (b[0] - a[0])];
    }
    let len = norm(out);
    if len == 0.0 {
        return cell.clone();
    }
    let n = [out[0] / len, out[1] / len];
    let cut = |c: f64| {
        let mut k = cell.clone();
        k.clip(n, c, u32::MAX);
        k
    };
    let (mut lo, mut hi) = (0.0, cell.vertex.iter().map(|&v| v[0] * n[0] + v[1] * n[1]).fold(0.0, f64::max));
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if cut(mid).area() < area {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    cut(hi)
}

/// The cell of every element of `inside` (others get an empty cell).
///
/// Each cell is cut by the power bisector of every element of `inside` within twice the sum of
/// the radii, so the cells of a packing's interior are its power cells; a cell whose area exceeds
/// the element's tributary area (a surface element) is closed by `surface_clip`.
fn cells(e: &Elements, inside: &[bool]) -> Vec<Cell> {
    let n = e.len();
    let mut pairs = crate::contact::pairs_within(&e.reference, &e.radius, |ri, rj| ri + rj);
    pairs.retain(|&[i, j]| !e.bar_node[i as usize] && !e.bar_node[j as usize]);
    let mut near: Vec<Vec<u32>> = vec![Vec::new(); n];
    for &[i, j] in &pairs {
        if inside[i as usize] && inside[j as usize] {
            near[i as usize].push(j);
            near[j as usize].push(i);
        }
    }
    (0..n)
        .map(|i| {
            if !inside[i] {
                return Cell::default();
            }
            let ri = e.radius[i];
            let reach = near[i].iter().map(|&j| norm(sub(e.reference[j as usize], e.reference[i]))).fold(2.0 * ri, f64::max);
            let mut cell = Cell::square(reach);
            for &j in &near[i] {
                let d = sub(e.reference[j as usize], e.reference[i]);
                let rj = e.radius[j as usize];
                cell.clip(d, 0.5 * (d[0] * d[0] + d[1] * d[1] + ri * ri - rj * rj), j);
                if cell.vertex.len() < 3 {
                    return Cell::default();
                }
            }
            if cell.area() > e.area[i] * (1.0 + 1e-9) {
                cell = surface_clip(&cell, e.area[i]);
            }
            cell
        })
        .collect()
}

/// Pairs (i < j, sorted) of elements of `inside` whose cells share a face longer than 1e-6 of
/// the smaller radius: the links of a continuum, whatever the gaps of the packing.
pub fn neighbours(e: &Elements, inside: &[bool]) -> Vec<[u32; 2]> {
    let cells = cells(e, inside);
    let mut pairs: Vec<[u32; 2]> = Vec::new();
    for (i, c) in cells.iter().enumerate() {
        for &j in c.label.iter().filter(|&&j| j != u32::MAX) {
            if let Some((length, _)) = c.side(j) {
                if length > 1e-6 * e.radius[i].min(e.radius[j as usize]) {
                    pairs.push([(i as u32).min(j), (i as u32).max(j)]);
                }
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    pairs
}

/// The face of every link (indexed like `model.links`) between two elements of `inside`. Both
/// elements of a link see the same face in a power diagram; the two views are averaged, so the
/// face is shared exactly even where they differ (a surface element, a tributary area from
/// elsewhere). Zero length where the cells do not touch.
pub fn faces(model: &Model, inside: &[bool]) -> Vec<Face> {
    let e = &model.elements;
    let cells = cells(e, inside);
    model
        .links
        .pairs
        .iter()
        .map(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            let from = |a: usize, b: usize| cells[a].side(b as u32).map(|(l, m)| (l, [m[0] + e.reference[a][0], m[1] + e.reference[a][1]]));
            match (from(i, j), from(j, i)) {
                (Some((li, mi)), Some((lj, mj))) => Face { length: 0.5 * (li + lj), midpoint: [0.5 * (mi[0] + mj[0]), 0.5 * (mi[1] + mj[1])] },
                (Some((l, m)), None) | (None, Some((l, m))) => Face { length: 0.5 * l, midpoint: m },
                (None, None) => Face::default(),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verify::wave::{block, material, Packing};

    #[test]
    fn interior_faces_close_the_power_cells_of_a_random_packing() {
        let model = block(material(0.3), Packing::Random, 0.7, 0.7, 0.03, 7).unwrap();
        let e = &model.elements;
        let faces = faces(&model, &vec![true; e.len()]);
        // Σ L n = 0 and Σ L (m − X) ⊗ n = A I over every cell away from the outline, where each
        // power neighbour is linked.
        let mut sums = vec![([0.0; 2], [0.0; 4]); e.len()];
        for (k, &[i, j]) in model.links.pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let d = sub(e.reference[j], e.reference[i]);
            let nrm = [d[0] / norm(d), d[1] / norm(d)];
            for (a, s) in [(i, 1.0), (j, -1.0)] {
                let w = [s * faces[k].length * nrm[0], s * faces[k].length * nrm[1]];
                let r = sub(faces[k].midpoint, e.reference[a]);
                let (b, t) = &mut sums[a];
                *b = [b[0] + w[0], b[1] + w[1]];
                *t = [t[0] + r[0] * w[0], t[1] + r[0] * w[1], t[2] + r[1] * w[0], t[3] + r[1] * w[1]];
            }
        }
        let mut checked = 0;
        for i in 0..e.len() {
            let [x, z] = e.reference[i];
            if x < 0.15 || x > 0.55 || z < 0.15 || z > 0.55 {
                continue;
            }
            checked += 1;
            let (b, t) = sums[i];
            let a = e.area[i];
            let scale = a.sqrt();
            assert!(norm(b) < 1e-9 * scale, "element {i}: Σ L n = {b:?}");
            for (c, want) in t.iter().zip([a, 0.0, 0.0, a]) {
                assert!((c - want).abs() < 1e-9 * a, "element {i}: Σ L r ⊗ n = {t:?}, A = {a}");
            }
        }
        assert!(checked > 15, "{checked} interior cells");
    }
}

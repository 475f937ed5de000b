//! Initial disc arrangements for exdem: lattices and random polydisperse packings inside a
//! polygon, tributary areas from the power diagram, and packing statistics.
//! The model plane is x–z; points are `[x, z]`.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// Requests beyond this would exhaust memory long before they finish.
const MAX_DISCS: usize = 10_000_000;

/// Lowest porosity `random` attempts. Measured with 20,000 discs in a square, the relaxation
/// reaches 0.16 for rmax/rmin = 2, 0.155 for rmax/rmin = 5 and 0.14 for (nearly) equal
/// discs, which start to crystallise; nothing tried got below 0.13.
const DENSEST_POROSITY: f64 = 0.12;

/// Radii start at this fraction of their size so that the random start is loose.
const INITIAL_SCALE: f64 = 0.6;

/// Iterations over which the radii grow from `INITIAL_SCALE` to full size.
const GROWTH_ITERATIONS: usize = 150;

/// Total iteration budget (growth plus relaxation at full size). Feasible packings of
/// rmax/rmin = 2 settle within about 1000 even at porosity 0.16.
const MAX_ITERATIONS: usize = 3000;

/// A push moves a pair slightly past contact, which keeps Gauss–Seidel sweeps from
/// creeping towards contact in ever smaller steps.
const OVER_RELAXATION: f64 = 1.1;

/// Heavy-ball factor: each iteration a disc first carries on by this fraction of its last
/// displacement. Plain push-apart only moves crowding one disc per sweep, so a density
/// excess spreads like diffusion (sweeps ~ width^2); with momentum it travels like a wave.
const MOMENTUM: f64 = 0.99;

/// Cap on the displacement carried over, as a fraction of the disc's radius. Without it an
/// over-full domain feeds the push-apart back into ever larger jumps.
const MAX_STEP: f64 = 0.2;

/// Random tries to find a centre at distance >= r from the boundary before giving up.
const PLACEMENT_TRIES: usize = 10_000;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub x: f64,
    pub z: f64,
    pub r: f64,
}

/// Simple polygon, either orientation, with optional holes (simple polygons inside it that do
/// not touch it or each other): the region is the outline minus the holes.
#[derive(Clone, Debug)]
pub struct Polygon {
    pub vertices: Vec<[f64; 2]>,
    pub holes: Vec<Polygon>,
}

impl Polygon {
    /// Axis-aligned rectangle with opposite corners (x0, z0) and (x1, z1), in either order.
    pub fn rectangle(x0: f64, z0: f64, x1: f64, z1: f64) -> Polygon {
        Polygon {
            vertices: vec![[x0, z0], [x1, z0], [x1, z1], [x0, z1]], holes: Vec::new(),
        }
    }

    /// At least 3 finite vertices, no zero-length edge, non-zero area, no self-intersection.
    pub fn validate(&self) -> Result<(), String> {
        let v = &self.vertices;
        let n = v.len();
        if n < 3 {
            return Err(format!(
                "polygon.vertices: {n} given; a polygon needs at least 3"
            ));
        }
        if let Some(i) = v
            .iter()
            .position(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return Err(format!(
                "polygon.vertices[{i}] = {:?}: coordinates must be finite",
                v[i]
            ));
        }
        if let Some(i) = (0..n).find(|&i| v[i] == v[(i + 1) % n]) {
            return Err(format!(
                "polygon.vertices[{i}] = {:?}: equals the next vertex; edges must have non-zero length",
                v[i]
            ));
        }
        for i in 0..n {
            for j in i + 1..n {
                let (a, b) = self.edge(i);
                let (c, d) = self.edge(j);
                // Edges sharing a vertex only clash when they run back over each other.
                let clash = if j == i + 1 {
                    folds_back(b, a, d)
                } else if i == 0 && j == n - 1 {
                    folds_back(a, b, c)
                } else {
                    segments_intersect(a, b, c, d)
                };
                if clash {
                    return Err(format!(
                        "polygon edges {i} and {j} intersect: the polygon must be simple (no self-intersection)"
                    ));
                }
            }
        }
        let (lo, hi) = self.bounding_box();
        let extent2 = (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2);
        let area = self.area();
        if area <= 1e-12 * extent2 {
            return Err(format!(
                "polygon area = {area:e}: must be non-zero (the vertices are collinear)"
            ));
        }
        Ok(())
    }

    /// [`Self::validate`] for the outline and each hole, and every hole strictly inside the
    /// outline, clear of it and of the other holes.
    pub fn validate_with_holes(&self) -> Result<(), String> {
        self.validate()?;
        for (k, h) in self.holes.iter().enumerate() {
            h.validate().map_err(|m| format!("holes[{k}]: {m}"))?;
            if !h.holes.is_empty() {
                return Err(format!("holes[{k}]: a hole has no holes of its own"));
            }
            if let Some(v) = h.vertices.iter().find(|&&v| !self.ring_contains(v)) {
                return Err(format!("holes[{k}]: vertex {v:?} lies outside the outline"));
            }
            let rings = std::iter::once(self.vertices.as_slice()).chain(self.holes[..k].iter().map(|o| o.vertices.as_slice()));
            for (r, ring) in rings.enumerate() {
                let other = Polygon { vertices: ring.to_vec(), holes: Vec::new() };
                let cross = (0..h.vertices.len()).any(|i| (0..ring.len()).any(|j| {
                    let ((a, b), (c, d)) = (h.edge(i), other.edge(j));
                    segments_intersect(a, b, c, d)
                }));
                let nested = r > 0 && (other.ring_contains(h.vertices[0]) || h.ring_contains(ring[0]));
                if cross || nested {
                    let what = if r == 0 { "the outline".to_string() } else { format!("holes[{}]", r - 1) };
                    return Err(format!("holes[{k}] touches or overlaps {what}: holes must lie apart inside the outline"));
                }
            }
        }
        Ok(())
    }

    /// The outline's area minus the holes'.
    pub fn area(&self) -> f64 {
        self.signed_area().abs() - self.holes.iter().map(Polygon::area).sum::<f64>()
    }

    /// Inside the outline and outside every hole.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.ring_contains(p) && !self.holes.iter().any(|h| h.ring_contains(p))
    }

    /// Even–odd rule on the outline alone; points exactly on the boundary may fall either way.
    fn ring_contains(&self, p: [f64; 2]) -> bool {
        let mut inside = false;
        for i in 0..self.vertices.len() {
            let (a, b) = self.edge(i);
            if (a[1] > p[1]) != (b[1] > p[1]) {
                let x = a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1]);
                if p[0] < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    pub fn distance_to_boundary(&self, p: [f64; 2]) -> f64 {
        self.nearest_boundary_point(p).1
    }

    pub fn bounding_box(&self) -> ([f64; 2], [f64; 2]) {
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for v in &self.vertices {
            for k in 0..2 {
                lo[k] = lo[k].min(v[k]);
                hi[k] = hi[k].max(v[k]);
            }
        }
        (lo, hi)
    }

    fn edge_count(&self) -> usize {
        self.vertices.len() + self.holes.iter().map(|h| h.vertices.len()).sum::<usize>()
    }

    /// Edge `i` through the outline then the holes, and the orientation sign that turns the
    /// ring's left normal into the region's inward one.
    fn ring_edge(&self, mut i: usize) -> (([f64; 2], [f64; 2]), f64) {
        let outer = self.signed_area().signum();
        for (ring, sign) in std::iter::once((&self.vertices, outer)).chain(self.holes.iter().map(|h| (&h.vertices, -h.signed_area().signum()))) {
            if i < ring.len() {
                return ((ring[i], ring[(i + 1) % ring.len()]), sign);
            }
            i -= ring.len();
        }
        panic!("edge index past the last ring")
    }

    fn edge(&self, i: usize) -> ([f64; 2], [f64; 2]) {
        self.ring_edge(i).0
    }

    /// Positive for counter-clockwise vertices.
    fn signed_area(&self) -> f64 {
        shoelace(&self.vertices)
    }

    /// Nearest boundary point (outline or hole), its distance and the edge it lies on (edges
    /// numbered through the outline, then each hole).
    fn nearest_boundary_point(&self, p: [f64; 2]) -> ([f64; 2], f64, usize) {
        let mut best = (p, f64::INFINITY, 0);
        for i in 0..self.edge_count() {
            let (a, b) = self.edge(i);
            let e = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]))
                .clamp(0.0, 1.0);
            let q = [a[0] + t * e[0], a[1] + t * e[1]];
            let d = norm(p[0] - q[0], p[1] - q[1]);
            if d < best.1 {
                best = (q, d, i);
            }
        }
        best
    }

    /// Unit normal of edge `i` pointing into the polygon.
    fn inward_normal(&self, i: usize) -> [f64; 2] {
        let ((a, b), sign) = self.ring_edge(i);
        let (ex, ez) = (b[0] - a[0], b[1] - a[1]);
        let s = sign / norm(ex, ez);
        [-ez * s, ex * s]
    }

    /// Inside and at least `clearance` away from every edge.
    fn holds(&self, p: [f64; 2], clearance: f64) -> bool {
        self.contains(p) && self.distance_to_boundary(p) >= clearance
    }
}

/// Twice the signed area divided by two, with coordinates taken relative to the first
/// vertex so that far-from-origin polygons keep their precision.
pub(crate) fn shoelace(v: &[[f64; 2]]) -> f64 {
    let Some(&o) = v.first() else { return 0.0 };
    let mut sum = 0.0;
    for k in 1..v.len().saturating_sub(1) {
        sum += cross(o, v[k], v[k + 1]);
    }
    0.5 * sum
}

/// Plain sqrt rather than `hypot`: sqrt is correctly rounded everywhere, which keeps seeded
/// packings identical across platforms.
fn norm(x: f64, z: f64) -> f64 {
    (x * x + z * z).sqrt()
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

/// Whether edges `s–p` and `s–q` sharing vertex `s` overlap along a line.
fn folds_back(s: [f64; 2], p: [f64; 2], q: [f64; 2]) -> bool {
    cross(s, p, q) == 0.0 && (p[0] - s[0]) * (q[0] - s[0]) + (p[1] - s[1]) * (q[1] - s[1]) > 0.0
}

/// Closed segments `a–b` and `c–d` share a point (touching counts).
fn segments_intersect(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let opposite = |u: f64, v: f64| (u > 0.0 && v < 0.0) || (u < 0.0 && v > 0.0);
    let in_box = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        r[0] >= p[0].min(q[0])
            && r[0] <= p[0].max(q[0])
            && r[1] >= p[1].min(q[1])
            && r[1] <= p[1].max(q[1])
    };
    let (d1, d2) = (cross(c, d, a), cross(c, d, b));
    let (d3, d4) = (cross(a, b, c), cross(a, b, d));
    (opposite(d1, d2) && opposite(d3, d4))
        || (d1 == 0.0 && in_box(c, d, a))
        || (d2 == 0.0 && in_box(c, d, b))
        || (d3 == 0.0 && in_box(a, b, c))
        || (d4 == 0.0 && in_box(a, b, d))
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Lattice {
    Square,
    Hexagonal,
}

/// Equal discs of radius r on a lattice, every disc wholly inside the polygon (touching the
/// boundary allowed, 1e-9*r tolerance).
/// Square: spacing 2r in x and z. Hexagonal: rows 2r apart in x, odd rows offset by r, row
/// spacing sqrt(3) r.
/// The lattice starts at the bounding box's lower-left corner + (r, r), so a rectangle of width
/// 2 r nx and height 2r + sqrt(3) r (nz-1) holds exactly nx*nz (hexagonal: odd rows hold nx-1
/// when the offset row would stick out) discs.
/// Order: row by row from the bottom (z ascending), x ascending within a row.
pub fn lattice(domain: &Polygon, kind: Lattice, r: f64) -> Result<Vec<Disc>, String> {
    domain
        .validate()
        .map_err(|e| format!("lattice.domain: {e}"))?;
    if !(r.is_finite() && r > 0.0) {
        return Err(format!("lattice.r = {r}: must be a positive finite radius"));
    }
    let (row_shift, row_spacing) = match kind {
        Lattice::Square => (0.0, 2.0 * r),
        Lattice::Hexagonal => (r, 3f64.sqrt() * r),
    };
    let tol = 1e-9 * r;
    let (lo, hi) = domain.bounding_box();
    let columns = ((hi[0] - lo[0]) / (2.0 * r)).floor() + 1.0;
    let rows = ((hi[1] - lo[1]) / row_spacing).floor() + 1.0;
    if columns * rows > MAX_DISCS as f64 {
        return Err(format!(
            "lattice.r = {r}: would give about {:.0} discs, more than the {MAX_DISCS} this generator handles",
            columns * rows
        ));
    }
    let mut discs = Vec::new();
    // Positions come from the row and column index, not by accumulation, so the last disc
    // of a fitting rectangle lands on the boundary instead of drifting past it.
    for j in 0.. {
        let z = lo[1] + r + row_spacing * j as f64;
        if z > hi[1] - r + tol {
            break;
        }
        let shift = if j % 2 == 1 { row_shift } else { 0.0 };
        for i in 0.. {
            let x = lo[0] + r + shift + 2.0 * r * i as f64;
            if x > hi[0] - r + tol {
                break;
            }
            if domain.holds([x, z], r - tol) {
                discs.push(Disc { x, z, r });
            }
        }
    }
    if discs.is_empty() {
        return Err(format!(
            "lattice.r = {r}: no disc of this radius fits inside the polygon"
        ));
    }
    Ok(discs)
}

/// Radius uniform in [rmin, rmax], or disc area uniform in [pi rmin^2, pi rmax^2].
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RadiusDistribution {
    Uniform,
    UniformArea,
}

#[derive(Clone, Debug)]
pub struct RandomSpec {
    pub rmin: f64,
    pub rmax: f64,
    pub distribution: RadiusDistribution,
    pub porosity: f64,
    pub seed: u64,
    /// Max overlap allowed, as a fraction of the smaller radius of the pair, e.g. 1e-3.
    pub overlap_tolerance: f64,
}

/// Random polydisperse packing filling the polygon at the target porosity
/// (porosity = 1 - sum(pi r^2)/area).
///
/// Radii are drawn until their area reaches the target; centres are dropped at random at
/// least r from the boundary; then the discs, shrunk to `INITIAL_SCALE`, grow to full size
/// over `GROWTH_ITERATIONS` while Gauss–Seidel sweeps push overlapping pairs apart (pairs from
/// a cell list) and push discs back inside the polygon, each disc also carrying on part of
/// its previous displacement (`MOMENTUM`); at full size the sweeps go on until no overlap
/// exceeds `overlap_tolerance`. Each iteration is O(N).
/// Deterministic: the same spec gives the same discs bit for bit. The discs come in the order
/// their radii were drawn.
pub fn random(domain: &Polygon, spec: &RandomSpec) -> Result<Vec<Disc>, String> {
    check_spec(domain, spec)?;
    let mut rng = Pcg64::seed_from_u64(spec.seed);
    let radii = draw_radii((1.0 - spec.porosity) * domain.area(), spec, &mut rng)?;
    let mut discs = place(domain, &radii, spec.rmax, &mut rng)?;
    relax(domain, &mut discs, spec)?;
    Ok(discs)
}

fn check_spec(domain: &Polygon, spec: &RandomSpec) -> Result<(), String> {
    let RandomSpec {
        rmin,
        rmax,
        porosity,
        overlap_tolerance,
        ..
    } = *spec;
    if !(rmin.is_finite() && rmin > 0.0) {
        return Err(format!(
            "packing.rmin = {rmin}: must be a positive finite radius"
        ));
    }
    if !(rmax.is_finite() && rmax >= rmin) {
        return Err(format!(
            "packing.rmax = {rmax}: must be finite and >= packing.rmin = {rmin}"
        ));
    }
    if !(porosity > 0.0 && porosity < 1.0) {
        return Err(format!(
            "packing.porosity = {porosity}: must lie strictly between 0 and 1"
        ));
    }
    if porosity < DENSEST_POROSITY {
        return Err(format!(
            "packing.porosity = {porosity}: below {DENSEST_POROSITY}, denser than any random packing this algorithm reaches (about 0.16 for rmax/rmin = 2, 0.14 for equal discs); use a larger porosity or a lattice"
        ));
    }
    if !(overlap_tolerance.is_finite() && overlap_tolerance > 0.0) {
        return Err(format!(
            "packing.overlap_tolerance = {overlap_tolerance}: must be positive and finite (a fraction of the smaller radius, e.g. 1e-3)"
        ));
    }
    domain
        .validate()
        .map_err(|e| format!("packing.domain: {e}"))?;
    let (lo, hi) = domain.bounding_box();
    let (w, h) = (hi[0] - lo[0], hi[1] - lo[1]);
    if 2.0 * rmax > w.min(h) {
        return Err(format!(
            "packing.rmax = {rmax}: the largest disc does not fit in the polygon's {w} x {h} bounding box"
        ));
    }
    let expected = (1.0 - porosity) * domain.area() / (PI * rmin * rmin);
    if expected > MAX_DISCS as f64 {
        return Err(format!(
            "packing.rmin = {rmin}: would need about {expected:.0} discs, more than the {MAX_DISCS} this generator handles"
        ));
    }
    Ok(())
}

/// Radii whose total disc area is `target`; the last radius is adjusted (or the one before
/// it grown) so the target is hit as closely as [rmin, rmax] allows.
fn draw_radii(target: f64, spec: &RandomSpec, rng: &mut Pcg64) -> Result<Vec<f64>, String> {
    let (rmin, rmax) = (spec.rmin, spec.rmax);
    let mut radii = Vec::new();
    let mut solid = 0.0;
    loop {
        let u: f64 = rng.random();
        let r = match spec.distribution {
            RadiusDistribution::Uniform => rmin + (rmax - rmin) * u,
            RadiusDistribution::UniformArea => {
                (rmin * rmin + (rmax * rmax - rmin * rmin) * u).sqrt()
            }
        };
        if solid + PI * r * r < target {
            radii.push(r);
            solid += PI * r * r;
            continue;
        }
        let rest = target - solid;
        // fit <= r <= rmax, since r's disc would overshoot the rest.
        let fit = (rest / PI).sqrt();
        let grown = radii
            .last()
            .map_or(f64::INFINITY, |&l| (l * l + rest / PI).sqrt());
        if fit >= rmin {
            radii.push(fit);
        } else if grown <= rmax {
            let last = radii.len() - 1;
            radii[last] = grown;
        } else if rest > 0.5 * PI * rmin * rmin {
            radii.push(rmin);
        }
        break;
    }
    if radii.is_empty() {
        return Err(format!(
            "packing.rmin = {rmin}: the polygon's solid area {target:e} at this porosity is less than half a disc of radius rmin"
        ));
    }
    Ok(radii)
}

fn place(domain: &Polygon, radii: &[f64], rmax: f64, rng: &mut Pcg64) -> Result<Vec<Disc>, String> {
    let (lo, hi) = domain.bounding_box();
    radii
        .iter()
        .map(|&r| {
            for _ in 0..PLACEMENT_TRIES {
                let (u, v): (f64, f64) = (rng.random(), rng.random());
                let p = [lo[0] + u * (hi[0] - lo[0]), lo[1] + v * (hi[1] - lo[1])];
                if domain.holds(p, r) {
                    return Ok(Disc { x: p[0], z: p[1], r });
                }
            }
            Err(format!(
                "packing.rmax = {rmax}: no centre at distance >= {r} from the polygon's boundary found in {PLACEMENT_TRIES} random tries; the polygon is too small or too narrow for discs this large"
            ))
        })
        .collect()
}

/// A disc during relaxation, with its index in the caller's order.
#[derive(Clone, Copy)]
struct Body {
    disc: Disc,
    /// Position at the start of the current iteration.
    start: [f64; 2],
    /// Displacement over the previous iteration, carried on by the momentum step.
    step: [f64; 2],
    id: usize,
}

fn relax(domain: &Polygon, discs: &mut [Disc], spec: &RandomSpec) -> Result<(), String> {
    let rmax = discs.iter().fold(0.0f64, |m, d| m.max(d.r));
    let (lo, hi) = domain.bounding_box();
    let mut grid = Grid::new(lo, hi, 2.0 * rmax, discs.len());
    let deep = grid.deep_cells(domain, rmax);
    let tol = spec.overlap_tolerance;
    let mut bodies: Vec<Body> = discs
        .iter()
        .enumerate()
        .map(|(id, &disc)| Body {
            disc,
            start: [disc.x, disc.z],
            step: [0.0, 0.0],
            id,
        })
        .collect();
    let mut spare = Vec::with_capacity(bodies.len());
    let mut settled = false;
    for it in 0..MAX_ITERATIONS {
        let s = if it < GROWTH_ITERATIONS {
            INITIAL_SCALE + (1.0 - INITIAL_SCALE) * it as f64 / GROWTH_ITERATIONS as f64
        } else {
            1.0
        };
        for b in bodies.iter_mut() {
            b.start = [b.disc.x, b.disc.z];
            b.disc.x += MOMENTUM * b.step[0];
            b.disc.z += MOMENTUM * b.step[1];
        }
        grid.sort(&mut bodies, &mut spare, |b| [b.disc.x, b.disc.z]);
        let mut worst = 0.0f64;
        grid.for_each_pair(|i, j| worst = worst.max(separate(&mut bodies, i, j, s)));
        for b in bodies.iter_mut() {
            if !deep[grid.cell_index([b.disc.x, b.disc.z])] {
                let rho = s * b.disc.r;
                worst = worst.max(push_inside(domain, &mut b.disc, rho));
            }
        }
        for b in bodies.iter_mut() {
            let step = [b.disc.x - b.start[0], b.disc.z - b.start[1]];
            let len = norm(step[0], step[1]);
            let cap = MAX_STEP * b.disc.r;
            let shrink = if len > cap { cap / len } else { 1.0 };
            b.step = [step[0] * shrink, step[1] * shrink];
        }
        // The sweep measured overlaps before its own pushes, so confirm on the result.
        if s == 1.0 && worst <= tol && exact_overlap(domain, &bodies, &mut grid) <= tol {
            settled = true;
            break;
        }
    }
    if !settled {
        // The in-sweep measure can stay above the tolerance while the positions are fine.
        let reached = exact_overlap(domain, &bodies, &mut grid);
        if reached > tol {
            return Err(format!(
                "packing.porosity = {}: after {MAX_ITERATIONS} relaxation iterations the largest overlap is still {reached:.3e} of the smaller radius (packing.overlap_tolerance = {tol}); raise the porosity",
                spec.porosity
            ));
        }
    }
    for b in &bodies {
        discs[b.id] = b.disc;
    }
    Ok(())
}

/// Pushes an overlapping pair apart (radii scaled by `s`), the larger disc moving less;
/// returns the overlap before the push as a fraction of the smaller scaled radius.
fn separate(bodies: &mut [Body], i: usize, j: usize, s: f64) -> f64 {
    let (a, b) = (bodies[i].disc, bodies[j].disc);
    let (dx, dz) = (b.x - a.x, b.z - a.z);
    let reach = s * (a.r + b.r);
    let d2 = dx * dx + dz * dz;
    if d2 >= reach * reach {
        return 0.0;
    }
    let d = d2.sqrt();
    let overlap = reach - d;
    // Coincident centres have no direction of their own; any fixed one keeps runs repeatable.
    let (ux, uz) = if d > 0.0 {
        (dx / d, dz / d)
    } else {
        (1.0, 0.0)
    };
    let share_a = b.r * b.r / (a.r * a.r + b.r * b.r);
    let push = OVER_RELAXATION * overlap;
    bodies[i].disc.x -= ux * push * share_a;
    bodies[i].disc.z -= uz * push * share_a;
    bodies[j].disc.x += ux * push * (1.0 - share_a);
    bodies[j].disc.z += uz * push * (1.0 - share_a);
    overlap / (s * a.r.min(b.r))
}

/// Moves a disc of radius `rho` back inside the polygon; returns the penetration before the
/// move as a fraction of `rho`.
fn push_inside(domain: &Polygon, d: &mut Disc, rho: f64) -> f64 {
    let mut first = None;
    // A disc can stick through two edges at a corner; each pass fixes the nearest one.
    for _ in 0..3 {
        let p = [d.x, d.z];
        let inside = domain.contains(p);
        let (q, dist, edge) = domain.nearest_boundary_point(p);
        let depth = if inside { rho - dist } else { rho + dist };
        first.get_or_insert(depth / rho);
        if depth <= 0.0 {
            break;
        }
        let dir = if dist > 0.0 {
            let sign = if inside { 1.0 } else { -1.0 };
            [sign * (p[0] - q[0]) / dist, sign * (p[1] - q[1]) / dist]
        } else {
            domain.inward_normal(edge)
        };
        d.x = q[0] + dir[0] * rho;
        d.z = q[1] + dir[1] * rho;
    }
    first.unwrap_or(0.0).max(0.0)
}

/// Depth a disc reaches past the boundary, as a fraction of its radius (<= 0 when clear).
fn wall_overlap(domain: &Polygon, d: &Disc) -> f64 {
    let p = [d.x, d.z];
    let dist = domain.distance_to_boundary(p);
    let depth = if domain.contains(p) {
        d.r - dist
    } else {
        d.r + dist
    };
    depth / d.r
}

/// Overlap of a pair as a fraction of the smaller radius (negative for a gap).
fn pair_overlap(a: &Disc, b: &Disc) -> f64 {
    (a.r + b.r - norm(a.x - b.x, a.z - b.z)) / a.r.min(b.r)
}

/// Largest pair or wall overlap of the current positions.
fn exact_overlap(domain: &Polygon, bodies: &[Body], grid: &mut Grid) -> f64 {
    grid.fill(bodies, |b| [b.disc.x, b.disc.z]);
    let mut worst = bodies
        .iter()
        .fold(0.0f64, |m, b| m.max(wall_overlap(domain, &b.disc)));
    grid.for_each_pair(|i, j| worst = worst.max(pair_overlap(&bodies[i].disc, &bodies[j].disc)));
    worst
}

/// Tributary (cell) area of each disc: the power (Laguerre) diagram of the discs clipped to the
/// polygon, so the areas sum to the polygon area (to round-off) and each element's mass can be
/// rho * area.
///
/// Discs with the same centre and radius would share one cell; the first of them gets it and
/// the others get zero. A disc whose power cell misses the polygon gets zero.
pub fn tributary_areas(domain: &Polygon, discs: &[Disc]) -> Vec<f64> {
    let Some(rmax) = discs.iter().map(|d| d.r).reduce(f64::max) else {
        return Vec::new();
    };
    let (mut lo, mut hi) = domain.bounding_box();
    for d in discs {
        lo = [lo[0].min(d.x), lo[1].min(d.z)];
        hi = [hi[0].max(d.x), hi[1].max(d.z)];
    }
    // About one disc per cell; the ring search below needs no particular cell size.
    let mut grid = Grid::new(lo, hi, 0.0, discs.len());
    grid.fill(discs, |d| [d.x, d.z]);
    let mut cell = Vec::new();
    let mut scratch = Vec::new();
    // The cell within the outline, less the parts of it within each hole.
    (0..discs.len())
        .map(|i| {
            let whole = power_cell_area(&domain.vertices, discs, &grid, i, rmax, &mut cell, &mut scratch);
            whole - domain.holes.iter().map(|h| power_cell_area(&h.vertices, discs, &grid, i, rmax, &mut cell, &mut scratch)).sum::<f64>()
        })
        .collect()
}

/// Area of disc `i`'s power cell within the polygon. `rmax` is the largest radius present.
///
/// The polygon (in coordinates relative to the centre) is clipped by the half-plane of each
/// neighbour, visiting grid cells in square rings around the disc. Disc j at distance D
/// bounds the cell at distance t = (D^2 + ri^2 - rj^2) / (2D) along their axis, and
/// t >= (D^2 + ri^2 - rmax^2) / (2D), which grows with D. The clipped cell lies within its
/// farthest vertex's distance R of the centre, so once every unvisited disc is at least D away
/// and that lower bound on t reaches R, no further disc can cut the cell and it is exact.
fn power_cell_area(
    ring: &[[f64; 2]],
    discs: &[Disc],
    grid: &Grid,
    i: usize,
    rmax: f64,
    cell: &mut Vec<[f64; 2]>,
    scratch: &mut Vec<[f64; 2]>,
) -> f64 {
    let me = discs[i];
    cell.clear();
    cell.extend(ring.iter().map(|v| [v[0] - me.x, v[1] - me.z]));
    let mut reach = farthest(cell);
    let (cx, cz) = grid.cell_coords([me.x, me.z]);
    let (cx, cz) = (cx as isize, cz as isize);
    let (nx, nz) = (grid.nx as isize, grid.nz as isize);
    for k in 0isize.. {
        for z in (cz - k).max(0)..=(cz + k).min(nz - 1) {
            let edge_row = z == cz - k || z == cz + k;
            let step = if edge_row { 1 } else { 2 * k };
            let mut x = cx - k;
            while x <= cx + k {
                if x >= 0 && x < nx {
                    for &j in grid.cell((z * nx + x) as usize) {
                        if j == i {
                            continue;
                        }
                        let o = discs[j];
                        let (dx, dz) = (o.x - me.x, o.z - me.z);
                        let dd = dx * dx + dz * dz;
                        if dd == 0.0 {
                            if me.r > o.r || (me.r == o.r && i < j) {
                                continue;
                            }
                            return 0.0;
                        }
                        // Half-plane q . (dx, dz) <= rhs; skip it when it lies beyond the cell.
                        let rhs = 0.5 * (dd + me.r * me.r - o.r * o.r);
                        if rhs >= reach * dd.sqrt() {
                            continue;
                        }
                        clip(cell, scratch, [dx, dz], rhs);
                        if cell.len() < 3 {
                            return 0.0;
                        }
                        reach = farthest(cell);
                    }
                }
                x += step;
            }
        }
        let (x0, z0) = (
            grid.lo[0] + (cx - k) as f64 * grid.h,
            grid.lo[1] + (cz - k) as f64 * grid.h,
        );
        let (x1, z1) = (
            x0 + (2 * k + 1) as f64 * grid.h,
            z0 + (2 * k + 1) as f64 * grid.h,
        );
        let mut unvisited = f64::INFINITY;
        if cx - k > 0 {
            unvisited = unvisited.min(me.x - x0);
        }
        if cx + k < nx - 1 {
            unvisited = unvisited.min(x1 - me.x);
        }
        if cz - k > 0 {
            unvisited = unvisited.min(me.z - z0);
        }
        if cz + k < nz - 1 {
            unvisited = unvisited.min(z1 - me.z);
        }
        if unvisited == f64::INFINITY {
            break;
        }
        let d = unvisited;
        if d > 0.0 && (d * d + me.r * me.r - rmax * rmax) / (2.0 * d) >= reach {
            break;
        }
    }
    shoelace(cell).abs()
}

fn farthest(poly: &[[f64; 2]]) -> f64 {
    poly.iter().fold(0.0f64, |m, v| m.max(norm(v[0], v[1])))
}

/// Sutherland–Hodgman: keeps the part of `poly` with p . n <= c. For a non-convex polygon the
/// result may contain zero-width bridges, which add nothing to the area.
fn clip(poly: &mut Vec<[f64; 2]>, out: &mut Vec<[f64; 2]>, n: [f64; 2], c: f64) {
    out.clear();
    let m = poly.len();
    for k in 0..m {
        let (a, b) = (poly[k], poly[(k + 1) % m]);
        let fa = a[0] * n[0] + a[1] * n[1] - c;
        let fb = b[0] * n[0] + b[1] * n[1] - c;
        if fa <= 0.0 {
            out.push(a);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            let t = fa / (fa - fb);
            out.push([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]);
        }
    }
    std::mem::swap(poly, out);
}

#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct PackingStats {
    pub count: usize,
    pub porosity: f64,
    pub mean_coordination: f64,
    /// As fraction of the smaller radius of the pair (of the disc's radius against a wall).
    pub max_overlap: f64,
}

/// contact_gap: a pair counts as a contact when the gap between surfaces is <= contact_gap *
/// (ri + rj).
///
/// `porosity` is 1 - sum(pi r^2) / polygon area. `mean_coordination` is the number of
/// disc–disc contacts per disc averaged over all discs, boundary discs included and wall
/// contacts not counted, so it falls below the bulk value near walls: a hexagonal block of
/// nx-disc even rows and (nx-1)-disc odd rows gives 6 for every interior disc but
/// 2 * contacts / count overall (5.2 for 10 rows of 10 and 9). `max_overlap` is the largest of the
/// pair overlaps (fraction of the smaller radius) and the wall penetrations (fraction of the
/// disc's radius), and 0 when nothing overlaps.
pub fn stats(domain: &Polygon, discs: &[Disc], contact_gap: f64) -> PackingStats {
    let solid: f64 = discs.iter().map(|d| PI * d.r * d.r).sum();
    let (counts, pair_worst) = contact_counts(discs, contact_gap);
    let wall_worst = discs
        .iter()
        .fold(0.0f64, |m, d| m.max(wall_overlap(domain, d)));
    PackingStats {
        count: discs.len(),
        porosity: 1.0 - solid / domain.area(),
        mean_coordination: if discs.is_empty() {
            0.0
        } else {
            counts.iter().sum::<usize>() as f64 / discs.len() as f64
        },
        max_overlap: pair_worst.max(wall_worst),
    }
}

/// Contacts of each disc and the largest pair overlap (>= 0).
fn contact_counts(discs: &[Disc], contact_gap: f64) -> (Vec<usize>, f64) {
    let mut counts = vec![0; discs.len()];
    let Some(rmax) = discs.iter().map(|d| d.r).reduce(f64::max) else {
        return (counts, 0.0);
    };
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for d in discs {
        lo = [lo[0].min(d.x), lo[1].min(d.z)];
        hi = [hi[0].max(d.x), hi[1].max(d.z)];
    }
    let reach = 1.0 + contact_gap.max(0.0);
    let mut grid = Grid::new(lo, hi, 2.0 * rmax * reach, discs.len());
    grid.fill(discs, |d| [d.x, d.z]);
    let mut worst = 0.0f64;
    grid.for_each_pair(|i, j| {
        let (a, b) = (&discs[i], &discs[j]);
        worst = worst.max(pair_overlap(a, b));
        let gap = norm(a.x - b.x, a.z - b.z) - (a.r + b.r);
        if gap <= contact_gap * (a.r + b.r) {
            counts[i] += 1;
            counts[j] += 1;
        }
    });
    (counts, worst)
}

/// Uniform cell list over a box; items are sorted by cell with a counting sort.
struct Grid {
    lo: [f64; 2],
    h: f64,
    nx: usize,
    nz: usize,
    start: Vec<usize>,
    cursor: Vec<usize>,
    items: Vec<usize>,
}

impl Grid {
    /// Cells at least `min_h` wide, and at most about 3n of them (n per row or column) so
    /// that sparse or thin sets stay cheap.
    fn new(lo: [f64; 2], hi: [f64; 2], min_h: f64, n: usize) -> Grid {
        let (w, ht) = (hi[0] - lo[0], hi[1] - lo[1]);
        let n = n.max(1) as f64;
        let mut h = min_h.max((w * ht / n).sqrt()).max(w.max(ht) / n);
        // Points all in one place leave nothing to divide.
        if h.is_nan() || h <= 0.0 {
            h = 1.0;
        }
        let nx = (w / h) as usize + 1;
        let nz = (ht / h) as usize + 1;
        Grid {
            lo,
            h,
            nx,
            nz,
            start: Vec::new(),
            cursor: Vec::new(),
            items: Vec::new(),
        }
    }

    /// Points outside the box go to the nearest border cell.
    fn cell_coords(&self, p: [f64; 2]) -> (usize, usize) {
        // Truncation is floor here because negatives are clamped first (and is much cheaper
        // than a libm floor call).
        let ix = ((p[0] - self.lo[0]) / self.h).max(0.0) as usize;
        let iz = ((p[1] - self.lo[1]) / self.h).max(0.0) as usize;
        (ix.min(self.nx - 1), iz.min(self.nz - 1))
    }

    fn cell_index(&self, p: [f64; 2]) -> usize {
        let (ix, iz) = self.cell_coords(p);
        iz * self.nx + ix
    }

    fn fill<T>(&mut self, items: &[T], pos: impl Fn(&T) -> [f64; 2]) {
        let cells = self.nx * self.nz;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for item in items {
            let c = self.cell_index(pos(item));
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..cells]);
        self.items.resize(items.len(), 0);
        for (i, item) in items.iter().enumerate() {
            let c = self.cell_index(pos(item));
            self.items[self.cursor[c]] = i;
            self.cursor[c] += 1;
        }
    }

    /// Like `fill`, but also reorders `items` by cell so that neighbours sit close in memory.
    fn sort<T: Copy>(
        &mut self,
        items: &mut Vec<T>,
        spare: &mut Vec<T>,
        pos: impl Fn(&T) -> [f64; 2],
    ) {
        self.fill(items, pos);
        spare.clear();
        spare.extend(self.items.iter().map(|&k| items[k]));
        std::mem::swap(items, spare);
        for (k, item) in self.items.iter_mut().enumerate() {
            *item = k;
        }
    }

    fn cell(&self, c: usize) -> &[usize] {
        &self.items[self.start[c]..self.start[c + 1]]
    }

    /// Every pair of items in the same or adjacent cells, once.
    fn for_each_pair(&self, mut f: impl FnMut(usize, usize)) {
        let nx = self.nx;
        for cz in 0..self.nz {
            for cx in 0..nx {
                let here = self.cell(cz * nx + cx);
                for (k, &i) in here.iter().enumerate() {
                    for &j in &here[k + 1..] {
                        f(i, j);
                    }
                }
                // The east neighbour and the three above: the other four neighbours pair
                // with this cell when their own turn comes.
                let east = cx + 1 < nx;
                let up = cz + 1 < self.nz;
                let neighbours = [
                    (east, cz * nx + cx + 1),
                    (up && cx > 0, (cz + 1) * nx + cx - 1),
                    (up, (cz + 1) * nx + cx),
                    (up && east, (cz + 1) * nx + cx + 1),
                ];
                for (exists, c) in neighbours {
                    if exists {
                        for &i in here {
                            for &j in self.cell(c) {
                                f(i, j);
                            }
                        }
                    }
                }
            }
        }
    }

    /// Cells whose every point lies inside the polygon at least `clearance` from its boundary.
    fn deep_cells(&self, domain: &Polygon, clearance: f64) -> Vec<bool> {
        let half_diagonal = self.h * std::f64::consts::FRAC_1_SQRT_2;
        let mut deep = Vec::with_capacity(self.nx * self.nz);
        for cz in 0..self.nz {
            for cx in 0..self.nx {
                let c = [
                    self.lo[0] + (cx as f64 + 0.5) * self.h,
                    self.lo[1] + (cz as f64 + 0.5) * self.h,
                ];
                deep.push(domain.holds(c, half_diagonal + clearance));
            }
        }
        deep
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const SQRT3: f64 = 1.732_050_807_568_877_2;

    fn l_shape() -> Polygon {
        // 4 x 4 square without its upper-right 2 x 2 quarter, clockwise on purpose.
        Polygon {
            vertices: vec![
                [0.0, 0.0],
                [0.0, 4.0],
                [2.0, 4.0],
                [2.0, 2.0],
                [4.0, 2.0],
                [4.0, 0.0],
            ], holes: Vec::new(),
        }
    }

    fn spec(porosity: f64, seed: u64) -> RandomSpec {
        RandomSpec {
            rmin: 1.0,
            rmax: 2.0,
            distribution: RadiusDistribution::Uniform,
            porosity,
            seed,
            overlap_tolerance: 1e-3,
        }
    }

    /// Square that holds about `n` discs of `spec` at its porosity.
    fn square_for(n: f64, s: &RandomSpec) -> Polygon {
        let mean_r2 = (s.rmin * s.rmin + s.rmin * s.rmax + s.rmax * s.rmax) / 3.0;
        let side = (n * PI * mean_r2 / (1.0 - s.porosity)).sqrt();
        Polygon::rectangle(0.0, 0.0, side, side)
    }

    /// All pairwise overlaps and wall penetrations by brute force, independent of the grid.
    fn brute_max_overlap(domain: &Polygon, discs: &[Disc]) -> f64 {
        let mut worst = 0.0f64;
        for (i, a) in discs.iter().enumerate() {
            worst = worst.max(wall_overlap(domain, a));
            for b in &discs[i + 1..] {
                worst = worst.max(pair_overlap(a, b));
            }
        }
        worst
    }

    /// Power cell of disc i clipped by every other disc, no neighbour search.
    fn brute_cell_area(domain: &Polygon, discs: &[Disc], i: usize) -> f64 {
        let me = discs[i];
        let mut cell: Vec<[f64; 2]> = domain
            .vertices
            .iter()
            .map(|v| [v[0] - me.x, v[1] - me.z])
            .collect();
        let mut scratch = Vec::new();
        for (j, o) in discs.iter().enumerate() {
            if j != i {
                let (dx, dz) = (o.x - me.x, o.z - me.z);
                clip(
                    &mut cell,
                    &mut scratch,
                    [dx, dz],
                    0.5 * (dx * dx + dz * dz + me.r * me.r - o.r * o.r),
                );
            }
        }
        if cell.len() < 3 {
            0.0
        } else {
            shoelace(&cell).abs()
        }
    }

    fn porosity_of(domain: &Polygon, discs: &[Disc]) -> f64 {
        1.0 - discs.iter().map(|d| PI * d.r * d.r).sum::<f64>() / domain.area()
    }

    #[test]
    fn rectangle_area_contains_distance() {
        let p = Polygon::rectangle(1.0, -2.0, 4.0, 3.0);
        assert!(p.validate().is_ok());
        assert_eq!(p.area(), 15.0);
        assert!(p.contains([2.0, 0.0]));
        assert!(!p.contains([0.5, 0.0]));
        assert!(!p.contains([2.0, 3.5]));
        assert!((p.distance_to_boundary([2.0, 0.0]) - 1.0).abs() < 1e-15);
        assert!((p.distance_to_boundary([0.0, 4.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert_eq!(p.bounding_box(), ([1.0, -2.0], [4.0, 3.0]));
        // Corners given the other way round give the same (clockwise) rectangle.
        assert_eq!(Polygon::rectangle(4.0, 3.0, 1.0, -2.0).area(), 15.0);
    }

    #[test]
    fn triangle_area_and_contains() {
        let ccw = Polygon {
            vertices: vec![[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]], holes: Vec::new(),
        };
        let cw = Polygon {
            vertices: vec![[0.0, 0.0], [0.0, 3.0], [4.0, 0.0]], holes: Vec::new(),
        };
        for t in [&ccw, &cw] {
            assert!(t.validate().is_ok());
            assert_eq!(t.area(), 6.0);
            assert!(t.contains([1.0, 1.0]));
            assert!(!t.contains([3.0, 2.0]));
            assert!(!t.contains([-0.1, 1.0]));
            // Distance to the hypotenuse 3x + 4z = 12 from (1, 1) is 5/5.
            assert!((t.distance_to_boundary([1.0, 1.0]) - 1.0).abs() < 1e-15);
        }
    }

    #[test]
    fn l_shape_area_contains_distance() {
        let l = l_shape();
        assert!(l.validate().is_ok());
        assert_eq!(l.area(), 12.0);
        assert!(l.contains([1.0, 3.0]));
        assert!(l.contains([3.0, 1.0]));
        assert!(!l.contains([3.0, 3.0]));
        assert!(!l.contains([5.0, 1.0]));
        // Nearest boundary of (1.5, 1.5) is the reflex corner (2, 2).
        assert!((l.distance_to_boundary([1.5, 1.5]) - 0.5 * 2f64.sqrt()).abs() < 1e-15);
        assert!((l.distance_to_boundary([3.0, 3.0]) - 1.0).abs() < 1e-15);
        assert!((l.distance_to_boundary([1.0, 1.0]) - 1.0).abs() < 1e-15);
        assert_eq!(l.bounding_box(), ([0.0, 0.0], [4.0, 4.0]));
    }

    #[test]
    fn invalid_polygons_are_rejected() {
        let bowtie = Polygon {
            vertices: vec![[0.0, 0.0], [2.0, 2.0], [2.0, 0.0], [0.0, 2.0]], holes: Vec::new(),
        };
        let e = bowtie.validate().unwrap_err();
        assert!(e.contains("polygon") && e.contains("intersect"), "{e}");
        // A vertex touching a non-adjacent edge is not simple either.
        let pinched = Polygon {
            vertices: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [2.0, 0.0], [0.0, 4.0]], holes: Vec::new(),
        };
        assert!(pinched.validate().unwrap_err().contains("intersect"));
        // An edge running back over the previous one.
        let spike = Polygon {
            vertices: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [4.0, 2.0], [0.0, 4.0]], holes: Vec::new(),
        };
        assert!(spike.validate().unwrap_err().contains("intersect"));
        let two = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 0.0]], holes: Vec::new(),
        };
        assert!(two.validate().unwrap_err().contains("polygon.vertices"));
        let nan = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, f64::NAN], [0.0, 1.0]], holes: Vec::new(),
        };
        assert!(nan.validate().unwrap_err().contains("polygon.vertices[1]"));
        let line = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]], holes: Vec::new(),
        };
        assert!(line.validate().unwrap_err().starts_with("polygon"));
        let sliver = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [2.0, 2.0 + 1e-14]], holes: Vec::new(),
        };
        assert!(sliver.validate().unwrap_err().contains("polygon area"));
        let repeated = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0]], holes: Vec::new(),
        };
        assert!(repeated
            .validate()
            .unwrap_err()
            .contains("polygon.vertices[1]"));
        assert!(Polygon::rectangle(0.0, 0.0, 0.0, 1.0).validate().is_err());
    }

    #[test]
    fn square_lattice_counts_and_order() {
        let r = 0.3;
        for (nx, nz) in [(1, 1), (7, 4), (13, 9)] {
            let (x0, z0) = (-3.7, 12.1);
            let p = Polygon::rectangle(x0, z0, x0 + 2.0 * r * nx as f64, z0 + 2.0 * r * nz as f64);
            let d = lattice(&p, Lattice::Square, r).unwrap();
            assert_eq!(d.len(), nx * nz);
            for w in d.windows(2) {
                assert!(w[1].z > w[0].z || (w[1].z == w[0].z && w[1].x > w[0].x));
            }
            assert!((d[0].x - (x0 + r)).abs() < 1e-12 && (d[0].z - (z0 + r)).abs() < 1e-12);
            // A hair less room loses the last column and row.
            let tight = Polygon::rectangle(
                x0,
                z0,
                x0 + 2.0 * r * nx as f64 - 1e-6,
                z0 + 2.0 * r * nz as f64,
            );
            if nx > 1 {
                assert_eq!(
                    lattice(&tight, Lattice::Square, r).unwrap().len(),
                    (nx - 1) * nz
                );
            }
        }
    }

    /// Hexagonal block: nx discs in even rows, nx - 1 in odd rows, nz rows.
    fn hex_block(nx: usize, nz: usize, r: f64) -> (Polygon, Vec<Disc>) {
        let p = Polygon::rectangle(
            0.0,
            0.0,
            2.0 * r * nx as f64,
            2.0 * r + SQRT3 * r * (nz - 1) as f64,
        );
        let d = lattice(&p, Lattice::Hexagonal, r).unwrap();
        (p, d)
    }

    #[test]
    fn hexagonal_lattice_counts_and_touching() {
        let r = 0.5;
        let (nx, nz) = (9, 8);
        let (p, d) = hex_block(nx, nz, r);
        assert_eq!(d.len(), nz.div_ceil(2) * nx + nz / 2 * (nx - 1));
        for w in d.windows(2) {
            assert!(w[1].z > w[0].z || (w[1].z == w[0].z && w[1].x > w[0].x));
        }
        for a in &d {
            let near: Vec<f64> = d
                .iter()
                .map(|b| norm(a.x - b.x, a.z - b.z))
                .filter(|&dist| dist > 0.0 && dist < 2.0 * r * 1.01)
                .collect();
            for dist in &near {
                assert!((dist - 2.0 * r).abs() < 1e-12, "neighbour at {dist}");
            }
            if p.distance_to_boundary([a.x, a.z]) > 2.5 * r {
                assert_eq!(near.len(), 6, "interior disc at ({}, {})", a.x, a.z);
            }
            assert!(p.distance_to_boundary([a.x, a.z]) >= r * (1.0 - 1e-9));
        }
    }

    #[test]
    fn lattice_inside_l_shape() {
        let l = l_shape();
        for kind in [Lattice::Square, Lattice::Hexagonal] {
            let r = 0.25;
            let d = lattice(&l, kind, r).unwrap();
            for a in &d {
                assert!(l.contains([a.x, a.z]));
                assert!(l.distance_to_boundary([a.x, a.z]) >= r * (1.0 - 1e-9));
            }
            // The notch holds none, the rest of the bounding box lattice is all there.
            let full = lattice(&Polygon::rectangle(0.0, 0.0, 4.0, 4.0), kind, r).unwrap();
            let clear_of_notch = full
                .iter()
                .filter(|a| a.x + r <= 2.0 + 1e-9 || a.z + r <= 2.0 + 1e-9)
                .count();
            assert_eq!(d.len(), clear_of_notch);
        }
        // 8 x 8 on the full square less the 4 x 4 in the notch.
        assert_eq!(lattice(&l, Lattice::Square, 0.25).unwrap().len(), 48);
    }

    #[test]
    fn lattice_errors() {
        let p = Polygon::rectangle(0.0, 0.0, 1.0, 1.0);
        assert!(lattice(&p, Lattice::Square, 0.0)
            .unwrap_err()
            .contains("lattice.r"));
        assert!(lattice(&p, Lattice::Square, f64::NAN)
            .unwrap_err()
            .contains("lattice.r"));
        assert!(lattice(&p, Lattice::Hexagonal, 0.6)
            .unwrap_err()
            .contains("lattice.r = 0.6"));
        let bad = Polygon {
            vertices: vec![[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [0.0, 1.0]], holes: Vec::new(),
        };
        assert!(lattice(&bad, Lattice::Square, 0.1)
            .unwrap_err()
            .contains("lattice.domain: polygon"));
    }

    #[test]
    fn tributary_areas_of_lattices() {
        let r = 1.0;
        let (p, d) = hex_block(10, 9, r);
        let areas = tributary_areas(&p, &d);
        let sum: f64 = areas.iter().sum();
        assert!(
            (sum - p.area()).abs() <= 1e-9 * p.area(),
            "{sum} vs {}",
            p.area()
        );
        let (cx, cz) = (10.0 * r, (2.0 + SQRT3 * 8.0) * r / 2.0);
        let mid = (0..d.len())
            .min_by(|&a, &b| {
                let da = norm(d[a].x - cx, d[a].z - cz);
                let db = norm(d[b].x - cx, d[b].z - cz);
                da.total_cmp(&db)
            })
            .unwrap();
        assert!(
            (areas[mid] - 2.0 * SQRT3 * r * r).abs() < 1e-12,
            "{}",
            areas[mid]
        );

        let sq = Polygon::rectangle(0.5, 0.5, 12.5, 8.5);
        let d = lattice(&sq, Lattice::Square, r).unwrap();
        let areas = tributary_areas(&sq, &d);
        // Discs touch the walls, so every cell is a 2r x 2r square.
        for a in &areas {
            assert!((a - 4.0).abs() < 1e-12, "{a}");
        }
    }

    #[test]
    fn tributary_areas_in_l_shape_match_brute_force() {
        let l = Polygon {
            vertices: l_shape()
                .vertices
                .iter()
                .map(|v| [10.0 * v[0], 10.0 * v[1]])
                .collect(), holes: Vec::new(),
        };
        let mut s = spec(0.3, 7);
        s.rmin = 0.5;
        s.rmax = 1.5;
        let d = random(&l, &s).unwrap();
        let areas = tributary_areas(&l, &d);
        let sum: f64 = areas.iter().sum();
        assert!(
            (sum - l.area()).abs() <= 1e-9 * l.area(),
            "{sum} vs {}",
            l.area()
        );
        for i in (0..d.len()).step_by(7) {
            let b = brute_cell_area(&l, &d, i);
            assert!(
                (areas[i] - b).abs() <= 1e-9 * b.max(1.0),
                "disc {i}: {} vs {b}",
                areas[i]
            );
        }
        // A sparse set: cells reach far, and the search must still find every neighbour.
        let few = [
            Disc {
                x: 1.0,
                z: 1.0,
                r: 0.2,
            },
            Disc {
                x: 38.0,
                z: 3.0,
                r: 0.9,
            },
            Disc {
                x: 3.0,
                z: 37.0,
                r: 0.1,
            },
            Disc {
                x: 19.0,
                z: 19.0,
                r: 0.5,
            },
        ];
        let areas = tributary_areas(&l, &few);
        assert!((areas.iter().sum::<f64>() - l.area()).abs() <= 1e-9 * l.area());
        for (i, area) in areas.iter().enumerate() {
            assert!((area - brute_cell_area(&l, &few, i)).abs() < 1e-9);
        }
        assert_eq!(tributary_areas(&l, &few[..1]), vec![l.area()]);
    }

    #[test]
    fn tributary_areas_share_coincident_discs() {
        let p = Polygon::rectangle(0.0, 0.0, 4.0, 2.0);
        let d = [
            Disc {
                x: 1.0,
                z: 1.0,
                r: 0.5,
            },
            Disc {
                x: 1.0,
                z: 1.0,
                r: 0.5,
            },
            Disc {
                x: 3.0,
                z: 1.0,
                r: 0.5,
            },
        ];
        assert_eq!(tributary_areas(&p, &d), vec![4.0, 0.0, 4.0]);
        assert!(tributary_areas(&p, &[]).is_empty());
    }

    #[test]
    fn radii_hit_the_target_area() {
        for distribution in [RadiusDistribution::Uniform, RadiusDistribution::UniformArea] {
            let mut s = spec(0.2, 3);
            s.distribution = distribution;
            let target = 5000.0;
            let radii = draw_radii(target, &s, &mut Pcg64::seed_from_u64(3)).unwrap();
            let solid: f64 = radii.iter().map(|r| PI * r * r).sum();
            assert!((solid - target).abs() < 1e-9 * target, "{solid}");
            assert!(radii.iter().all(|&r| (1.0..=2.0).contains(&r)));
            let n = radii.len() as f64;
            let mean_r = radii.iter().sum::<f64>() / n;
            let mean_r2 = radii.iter().map(|r| r * r).sum::<f64>() / n;
            match distribution {
                RadiusDistribution::Uniform => assert!((mean_r - 1.5).abs() < 0.05, "{mean_r}"),
                RadiusDistribution::UniformArea => {
                    assert!((mean_r2 - 2.5).abs() < 0.15, "{mean_r2}")
                }
            }
        }
    }

    #[test]
    fn random_packing_meets_porosity_and_tolerance() {
        for (porosity, distribution) in [
            (0.2, RadiusDistribution::Uniform),
            (0.3, RadiusDistribution::UniformArea),
        ] {
            let mut s = spec(porosity, 11);
            s.distribution = distribution;
            let domain = square_for(1500.0, &s);
            let d = random(&domain, &s).unwrap();
            assert!(d.len() > 1300, "{}", d.len());
            let reached = porosity_of(&domain, &d);
            assert!((reached - porosity).abs() <= 0.02 * porosity, "{reached}");
            assert!(brute_max_overlap(&domain, &d) <= s.overlap_tolerance);
            assert!(d.iter().all(|a| (s.rmin..=s.rmax).contains(&a.r)));
            let st = stats(&domain, &d, 1e-3);
            assert_eq!(st.count, d.len());
            assert!((st.porosity - reached).abs() < 1e-12);
            assert!(st.max_overlap <= s.overlap_tolerance);
        }
    }

    #[test]
    fn random_packing_reaches_porosity_018_in_l_shape_and_square() {
        let s = spec(0.18, 5);
        let square = square_for(3000.0, &s);
        let d = random(&square, &s).unwrap();
        assert!((porosity_of(&square, &d) - 0.18).abs() < 0.02 * 0.18);
        assert!(brute_max_overlap(&square, &d) <= 1e-3);
        let st = stats(&square, &d, 1e-3);
        assert!(st.mean_coordination > 2.0, "{}", st.mean_coordination);

        let mut s = spec(0.25, 5);
        s.overlap_tolerance = 1e-6;
        let l = Polygon {
            vertices: l_shape()
                .vertices
                .iter()
                .map(|v| [15.0 * v[0], 15.0 * v[1]])
                .collect(), holes: Vec::new(),
        };
        let d = random(&l, &s).unwrap();
        assert!(brute_max_overlap(&l, &d) <= 1e-6);
        assert!(d.iter().all(|a| l.contains([a.x, a.z])));
    }

    #[test]
    fn random_packing_is_deterministic() {
        let s = spec(0.25, 42);
        let domain = square_for(400.0, &s);
        let a = random(&domain, &s).unwrap();
        let b = random(&domain, &s).unwrap();
        let bits = |d: &[Disc]| -> Vec<[u64; 3]> {
            d.iter()
                .map(|c| [c.x.to_bits(), c.z.to_bits(), c.r.to_bits()])
                .collect()
        };
        assert_eq!(bits(&a), bits(&b));
        let c = random(&domain, &spec(0.25, 43)).unwrap();
        assert_ne!(bits(&a), bits(&c));
    }

    #[test]
    fn random_spec_errors_name_the_field() {
        let domain = Polygon::rectangle(0.0, 0.0, 50.0, 50.0);
        let cases: Vec<(RandomSpec, &str)> = vec![
            (
                RandomSpec {
                    rmin: 0.0,
                    ..spec(0.2, 1)
                },
                "packing.rmin = 0",
            ),
            (
                RandomSpec {
                    rmin: -1.0,
                    ..spec(0.2, 1)
                },
                "packing.rmin = -1",
            ),
            (
                RandomSpec {
                    rmax: 0.5,
                    ..spec(0.2, 1)
                },
                "packing.rmax = 0.5",
            ),
            (
                RandomSpec {
                    rmax: f64::INFINITY,
                    ..spec(0.2, 1)
                },
                "packing.rmax = inf",
            ),
            (spec(0.0, 1), "packing.porosity = 0:"),
            (spec(1.0, 1), "packing.porosity = 1:"),
            (spec(f64::NAN, 1), "packing.porosity = NaN"),
            (spec(0.05, 1), "packing.porosity = 0.05: below"),
            (
                RandomSpec {
                    overlap_tolerance: 0.0,
                    ..spec(0.2, 1)
                },
                "packing.overlap_tolerance = 0",
            ),
            (
                RandomSpec {
                    rmin: 1.0,
                    rmax: 30.0,
                    ..spec(0.2, 1)
                },
                "packing.rmax = 30",
            ),
            (
                RandomSpec {
                    rmin: 1e-4,
                    rmax: 1e-4,
                    ..spec(0.2, 1)
                },
                "packing.rmin = 0.0001",
            ),
        ];
        for (s, expected) in cases {
            let e = random(&domain, &s).unwrap_err();
            assert!(e.starts_with(expected), "{e}");
        }
        let bowtie = Polygon {
            vertices: vec![[0.0, 0.0], [9.0, 9.0], [9.0, 0.0], [0.0, 9.0]], holes: Vec::new(),
        };
        assert!(random(&bowtie, &spec(0.2, 1))
            .unwrap_err()
            .starts_with("packing.domain: polygon"));
        // A thin sliver wider than 2 rmax in its bounding box but nowhere 2 rmax thick.
        let sliver = Polygon {
            vertices: vec![[0.0, 0.0], [40.0, 0.0], [0.0, 4.1]], holes: Vec::new(),
        };
        assert!(random(&sliver, &spec(0.5, 1))
            .unwrap_err()
            .starts_with("packing.rmax = 2: no centre"));
    }

    #[test]
    fn overfull_domain_reports_reached_overlap() {
        let s = spec(0.13, 1);
        let domain = square_for(150.0, &s);
        let e = random(&domain, &s).unwrap_err();
        assert!(
            e.starts_with("packing.porosity = 0.13: after") && e.contains("raise the porosity"),
            "{e}"
        );
    }

    #[test]
    fn stats_of_hexagonal_block() {
        let r = 1.0;
        let (nx, nz) = (10, 10);
        let (p, d) = hex_block(nx, nz, r);
        let (counts, worst) = contact_counts(&d, 1e-9);
        assert!(worst.abs() < 1e-12);
        let interior: Vec<usize> = (0..d.len())
            .filter(|&i| p.distance_to_boundary([d[i].x, d[i].z]) > 2.5 * r)
            .map(|i| counts[i])
            .collect();
        assert!(interior.len() > 40);
        assert!(interior.iter().all(|&c| c == 6), "{interior:?}");
        let st = stats(&p, &d, 1e-9);
        let contacts = nz.div_ceil(2) * (nx - 1) + nz / 2 * (nx - 2) + (nz - 1) * 2 * (nx - 1);
        assert_eq!(st.count, 95);
        assert!((st.mean_coordination - 2.0 * contacts as f64 / 95.0).abs() < 1e-12);
        assert!((st.mean_coordination - 5.2).abs() < 1e-12);
        let expected_porosity = 1.0 - 95.0 * PI / p.area();
        assert!((st.porosity - expected_porosity).abs() < 1e-12);
        assert!(st.max_overlap < 1e-12);
        // A gap just over contact_gap drops every contact.
        let apart: Vec<Disc> = d
            .iter()
            .map(|a| Disc {
                r: a.r * (1.0 - 2e-3),
                ..*a
            })
            .collect();
        assert_eq!(stats(&p, &apart, 1e-3).mean_coordination, 0.0);
    }

    #[test]
    fn stats_measures_pair_and_wall_overlap() {
        let p = Polygon::rectangle(0.0, 0.0, 10.0, 10.0);
        let d = [
            Disc {
                x: 5.0,
                z: 5.0,
                r: 1.0,
            },
            Disc {
                x: 6.9,
                z: 5.0,
                r: 1.0,
            },
            Disc {
                x: 1.0,
                z: 1.0,
                r: 1.0,
            },
        ];
        let st = stats(&p, &d, 0.0);
        assert!((st.max_overlap - 0.1).abs() < 1e-12, "{}", st.max_overlap);
        assert!((st.mean_coordination - 2.0 / 3.0).abs() < 1e-15);
        let wall = [Disc {
            x: 0.5,
            z: 5.0,
            r: 1.0,
        }];
        assert!((stats(&p, &wall, 0.0).max_overlap - 0.5).abs() < 1e-12);
        let none = stats(&p, &[], 0.0);
        assert_eq!(
            (none.count, none.porosity, none.mean_coordination),
            (0, 1.0, 0.0)
        );
    }

    #[test]
    fn grid_pairs_match_brute_force() {
        let mut rng = Pcg64::seed_from_u64(9);
        let discs: Vec<Disc> = (0..600)
            .map(|_| Disc {
                x: 30.0 * rng.random::<f64>(),
                z: 17.0 * rng.random::<f64>(),
                r: 0.5,
            })
            .collect();
        let h = 1.3;
        let mut grid = Grid::new([0.0, 0.0], [30.0, 17.0], h, discs.len());
        grid.fill(&discs, |d| [d.x, d.z]);
        let mut found = Vec::new();
        grid.for_each_pair(|i, j| {
            if norm(discs[i].x - discs[j].x, discs[i].z - discs[j].z) < h {
                found.push((i.min(j), i.max(j)));
            }
        });
        found.sort();
        let before = found.len();
        found.dedup();
        assert_eq!(before, found.len(), "a pair was visited twice");
        let mut brute = Vec::new();
        for i in 0..discs.len() {
            for j in i + 1..discs.len() {
                if norm(discs[i].x - discs[j].x, discs[i].z - discs[j].z) < h {
                    brute.push((i, j));
                }
            }
        }
        assert_eq!(found, brute);
    }

    /// A 60 × 60 plate with a 20 × 20 hole in its middle (discs of `spec`: r = 1–2).
    fn plate_with_hole() -> Polygon {
        let hole = Polygon { vertices: vec![[20.0, 20.0], [20.0, 40.0], [40.0, 40.0], [40.0, 20.0]], holes: Vec::new() };
        Polygon { holes: vec![hole], ..Polygon::rectangle(0.0, 0.0, 60.0, 60.0) }
    }

    #[test]
    fn holes_are_cut_out_of_packings_and_areas() {
        let plate = plate_with_hole();
        plate.validate_with_holes().unwrap();
        assert!((plate.area() - 3200.0).abs() < 1e-9);
        assert!(!plate.contains([30.0, 30.0]) && plate.contains([10.0, 30.0]));
        // The hole's edge is a boundary like the outline's: discs keep clear of it.
        let clear = |discs: &[Disc]| discs.iter().all(|d| plate.contains([d.x, d.z]) && plate.distance_to_boundary([d.x, d.z]) >= d.r * (1.0 - 2e-3));
        for discs in [lattice(&plate, Lattice::Hexagonal, 1.0).unwrap(), random(&plate, &spec(0.2, 3)).unwrap()] {
            assert!(clear(&discs));
            assert!(discs.iter().any(|d| plate.distance_to_boundary([d.x, d.z]) < 2.5 && (d.x - 30.0).abs() < 12.0 && (d.z - 30.0).abs() < 12.0));
            assert!((tributary_areas(&plate, &discs).iter().sum::<f64>() - 3200.0).abs() < 1e-6);
        }
    }

    #[test]
    fn holes_outside_or_overlapping_are_refused() {
        let mut plate = plate_with_hole();
        plate.holes.push(Polygon { vertices: vec![[30.0, 30.0], [50.0, 30.0], [50.0, 50.0]], holes: Vec::new() });
        assert!(plate.validate_with_holes().unwrap_err().contains("holes[1] touches or overlaps holes[0]"));
        plate.holes[1] = Polygon { vertices: vec![[50.0, 50.0], [70.0, 50.0], [50.0, 55.0]], holes: Vec::new() };
        assert!(plate.validate_with_holes().unwrap_err().contains("holes[1]: vertex [70.0, 50.0] lies outside the outline"));
        plate.holes[1] = Polygon { vertices: vec![[25.0, 25.0], [35.0, 25.0], [30.0, 35.0]], holes: Vec::new() };
        assert!(plate.validate_with_holes().unwrap_err().contains("holes[1] touches or overlaps holes[0]"));
    }
}

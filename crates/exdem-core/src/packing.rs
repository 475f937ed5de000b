//! Initial disc arrangements for exdem: lattices and random polydisperse packings inside a
//! polygon, tributary areas from the power diagram, and packing statistics.
//! The model plane is x–z; points are `[x, z]`.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;
use std::f64::consts::PI;

/// Requests beyond this would exhaust memory long before they finish.
const MAX_DISCS: usize = 10_000_000;

/// Lowest porosity `random` accepts; below it the relaxation cannot remove the overlaps
/// (random close packing of discs with rmax/rmin around 2 lies near porosity 0.16).
const DENSEST_POROSITY: f64 = 0.16;

/// Radii start at this fraction of their size so that the random start is loose.
const INITIAL_SCALE: f64 = 0.6;

/// Iterations over which the radii grow from `INITIAL_SCALE` to full size.
const GROWTH_ITERATIONS: usize = 1000;

/// Total iteration budget (growth plus relaxation at full size).
const MAX_ITERATIONS: usize = 6000;

/// A push moves a pair slightly past contact, which keeps Gauss–Seidel sweeps from
/// creeping towards contact in ever smaller steps.
const OVER_RELAXATION: f64 = 1.1;

/// Random tries to find a centre at distance >= r from the boundary before giving up.
const PLACEMENT_TRIES: usize = 10_000;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Disc {
    pub x: f64,
    pub z: f64,
    pub r: f64,
}

/// Simple polygon, either orientation.
#[derive(Clone, Debug)]
pub struct Polygon {
    pub vertices: Vec<[f64; 2]>,
}

impl Polygon {
    pub fn rectangle(x0: f64, z0: f64, x1: f64, z1: f64) -> Polygon {
        Polygon {
            vertices: vec![[x0, z0], [x1, z0], [x1, z1], [x0, z1]],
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
        if let Some(i) = v.iter().position(|p| !(p[0].is_finite() && p[1].is_finite())) {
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
        let (lo, hi) = self.bounding_box();
        let extent2 = (hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2);
        let area = self.area();
        if area <= 1e-12 * extent2 {
            return Err(format!(
                "polygon area = {area:e}: must be non-zero (the vertices are collinear)"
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
        Ok(())
    }

    pub fn area(&self) -> f64 {
        self.signed_area().abs()
    }

    /// Even–odd rule; points exactly on the boundary may fall either way.
    pub fn contains(&self, p: [f64; 2]) -> bool {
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

    fn edge(&self, i: usize) -> ([f64; 2], [f64; 2]) {
        let v = &self.vertices;
        (v[i], v[(i + 1) % v.len()])
    }

    /// Positive for counter-clockwise vertices.
    fn signed_area(&self) -> f64 {
        shoelace(&self.vertices)
    }

    /// Nearest boundary point, its distance and the edge it lies on.
    fn nearest_boundary_point(&self, p: [f64; 2]) -> ([f64; 2], f64, usize) {
        let mut best = (p, f64::INFINITY, 0);
        for i in 0..self.vertices.len() {
            let (a, b) = self.edge(i);
            let e = [b[0] - a[0], b[1] - a[1]];
            let t = (((p[0] - a[0]) * e[0] + (p[1] - a[1]) * e[1]) / (e[0] * e[0] + e[1] * e[1]))
                .clamp(0.0, 1.0);
            let q = [a[0] + t * e[0], a[1] + t * e[1]];
            let d = (p[0] - q[0]).hypot(p[1] - q[1]);
            if d < best.1 {
                best = (q, d, i);
            }
        }
        best
    }

    /// Unit normal of edge `i` pointing into the polygon.
    fn inward_normal(&self, i: usize) -> [f64; 2] {
        let (a, b) = self.edge(i);
        let (ex, ez) = (b[0] - a[0], b[1] - a[1]);
        let s = self.signed_area().signum() / ex.hypot(ez);
        [-ez * s, ex * s]
    }

    /// Inside and at least `clearance` away from every edge.
    fn holds(&self, p: [f64; 2], clearance: f64) -> bool {
        self.contains(p) && self.distance_to_boundary(p) >= clearance
    }
}

/// Twice the signed area divided by two, with coordinates taken relative to the first
/// vertex so that far-from-origin polygons keep their precision.
fn shoelace(v: &[[f64; 2]]) -> f64 {
    let Some(&o) = v.first() else { return 0.0 };
    let mut sum = 0.0;
    for k in 1..v.len().saturating_sub(1) {
        sum += cross(o, v[k], v[k + 1]);
    }
    0.5 * sum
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
        r[0] >= p[0].min(q[0]) && r[0] <= p[0].max(q[0]) && r[1] >= p[1].min(q[1]) && r[1] <= p[1].max(q[1])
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
/// Radii are drawn until their area reaches the target, centres are dropped at random with
/// the discs shrunk to `INITIAL_SCALE`, and the discs then grow to full size while
/// Gauss–Seidel sweeps push overlapping pairs apart and push discs back inside the polygon;
/// at full size the sweeps go on until no overlap exceeds `overlap_tolerance`.
/// Deterministic: the same spec gives the same discs bit for bit.
pub fn random(domain: &Polygon, spec: &RandomSpec) -> Result<Vec<Disc>, String> {
    check_spec(domain, spec)?;
    let mut rng = Pcg64::seed_from_u64(spec.seed);
    let radii = draw_radii((1.0 - spec.porosity) * domain.area(), spec, &mut rng)?;
    let mut discs = place(domain, &radii, &mut rng)?;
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
        return Err(format!("packing.rmin = {rmin}: must be a positive finite radius"));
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
            "packing.porosity = {porosity}: below the densest random packing this algorithm reaches (about {DENSEST_POROSITY}); use a larger porosity or a lattice"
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
            RadiusDistribution::UniformArea => (rmin * rmin + (rmax * rmax - rmin * rmin) * u).sqrt(),
        };
        if solid + PI * r * r < target {
            radii.push(r);
            solid += PI * r * r;
            continue;
        }
        let rest = target - solid;
        let fit = (rest / PI).sqrt();
        if fit >= rmin {
            radii.push(fit.min(rmax));
        } else if let Some(last) = radii.last_mut().filter(|l| (**l * **l + rest / PI).sqrt() <= rmax) {
            *last = (*last * *last + rest / PI).sqrt();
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

fn place(domain: &Polygon, radii: &[f64], rng: &mut Pcg64) -> Result<Vec<Disc>, String> {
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
                "packing.rmax: no centre at distance >= {r} from the polygon's boundary found in {PLACEMENT_TRIES} random tries; the polygon is too small or too narrow for discs this large"
            ))
        })
        .collect()
}

fn relax(domain: &Polygon, discs: &mut [Disc], spec: &RandomSpec) -> Result<(), String> {
    let rmax = discs.iter().fold(0.0f64, |m, d| m.max(d.r));
    let (lo, hi) = domain.bounding_box();
    let mut grid = Grid::new(lo, hi, 2.0 * rmax, discs.len());
    let deep = grid.deep_cells(domain, rmax);
    let tol = spec.overlap_tolerance;
    let envf = |k: &str, d: f64| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap()).unwrap_or(d);
    let beta = envf("BETA", 0.0);
    let alt = envf("ALT", 0.0) > 0.0;
    let grow = envf("GROW", GROWTH_ITERATIONS as f64) as usize;
    let maxit = envf("MAXIT", MAX_ITERATIONS as f64) as usize;
    let mut prev: Vec<[f64; 2]> = discs.iter().map(|d| [d.x, d.z]).collect();
    for it in 0..maxit {
        let s = if it < grow {
            INITIAL_SCALE + (1.0 - INITIAL_SCALE) * it as f64 / grow as f64
        } else {
            1.0
        };
        if beta > 0.0 {
            for (d, p) in discs.iter_mut().zip(prev.iter_mut()) {
                let v = [d.x - p[0], d.z - p[1]];
                *p = [d.x, d.z];
                d.x += beta * v[0];
                d.z += beta * v[1];
            }
        }
        grid.fill(discs);
        let mut worst = 0.0f64;
        grid.for_each_pair_ordered(alt && it % 2 == 1, |i, j| worst = worst.max(separate(discs, i, j, s)));
        for d in discs.iter_mut() {
            if !deep[grid.cell_index([d.x, d.z])] {
                worst = worst.max(push_inside(domain, d, s * d.r));
            }
        }
        if std::env::var("DIAG").is_ok() && it % 250 == 0 {
            grid.fill(discs);
            let mut hist = [0usize; 6];
            let mut wallw = 0.0f64;
            for d in discs.iter() { wallw = wallw.max(wall_overlap(domain, &Disc{r: s*d.r, ..*d})); }
            let mut pw = (0.0f64, 0.0, 0.0);
            grid.for_each_pair(|i, j| { let a = Disc{r: s*discs[i].r, ..discs[i]}; let b = Disc{r: s*discs[j].r, ..discs[j]}; let o = pair_overlap(&a,&b); if o > pw.0 { pw = (o, a.x, a.z); } for k in 0..6 { if o > 10f64.powi(-(k as i32)) { hist[k] += 1; } } });
            eprintln!("it {it} s {s:.3} worst {worst:.3e} wall {wallw:.2e} pair {:.2e} at {:.1},{:.1} hist {hist:?}", pw.0, pw.1, pw.2);
        }
        // The sweep measured overlaps before its own pushes, so confirm on the result.
        if s == 1.0 && worst <= tol && exact_overlap(domain, discs, &mut grid) <= tol {
            eprintln!("DBG iterations {it}");
            return Ok(());
        }
    }
    let reached = exact_overlap(domain, discs, &mut grid);
    Err(format!(
        "packing.porosity = {}: after {MAX_ITERATIONS} relaxation iterations the largest overlap is still {reached:.3e} of the smaller radius (packing.overlap_tolerance = {tol}); raise the porosity",
        spec.porosity
    ))
}

/// Pushes an overlapping pair apart (radii scaled by `s`), the larger disc moving less;
/// returns the overlap before the push as a fraction of the smaller scaled radius.
fn separate(discs: &mut [Disc], i: usize, j: usize, s: f64) -> f64 {
    let (a, b) = (discs[i], discs[j]);
    let (dx, dz) = (b.x - a.x, b.z - a.z);
    let reach = s * (a.r + b.r);
    let d2 = dx * dx + dz * dz;
    if d2 >= reach * reach {
        return 0.0;
    }
    let d = d2.sqrt();
    let overlap = reach - d;
    // Coincident centres have no direction of their own; any fixed one keeps runs repeatable.
    let (ux, uz) = if d > 0.0 { (dx / d, dz / d) } else { (1.0, 0.0) };
    let share_a = b.r * b.r / (a.r * a.r + b.r * b.r);
    let push = std::env::var("OMEGA").ok().map(|v| v.parse::<f64>().unwrap()).unwrap_or(OVER_RELAXATION) * overlap;
    discs[i].x -= ux * push * share_a;
    discs[i].z -= uz * push * share_a;
    discs[j].x += ux * push * (1.0 - share_a);
    discs[j].z += uz * push * (1.0 - share_a);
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
    let depth = if domain.contains(p) { d.r - dist } else { d.r + dist };
    depth / d.r
}

/// Overlap of a pair as a fraction of the smaller radius (negative for a gap).
fn pair_overlap(a: &Disc, b: &Disc) -> f64 {
    (a.r + b.r - (a.x - b.x).hypot(a.z - b.z)) / a.r.min(b.r)
}

/// Largest pair or wall overlap of the current positions.
fn exact_overlap(domain: &Polygon, discs: &[Disc], grid: &mut Grid) -> f64 {
    grid.fill(discs);
    let mut worst = discs
        .iter()
        .fold(0.0f64, |m, d| m.max(wall_overlap(domain, d)));
    grid.for_each_pair(|i, j| worst = worst.max(pair_overlap(&discs[i], &discs[j])));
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
    grid.fill(discs);
    let mut cell = Vec::new();
    let mut scratch = Vec::new();
    (0..discs.len())
        .map(|i| power_cell_area(domain, discs, &grid, i, rmax, &mut cell, &mut scratch))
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
    domain: &Polygon,
    discs: &[Disc],
    grid: &Grid,
    i: usize,
    rmax: f64,
    cell: &mut Vec<[f64; 2]>,
    scratch: &mut Vec<[f64; 2]>,
) -> f64 {
    let me = discs[i];
    cell.clear();
    cell.extend(domain.vertices.iter().map(|v| [v[0] - me.x, v[1] - me.z]));
    let mut reach = farthest(cell);
    let (cx, cz) = grid.cell_coords([me.x, me.z]);
    let (cx, cz) = (cx as isize, cz as isize);
    let (nx, nz) = (grid.nx as isize, grid.nz as isize);
    for k in 0isize.. {
        for z in (cz - k).max(0)..=(cz + k).min(nz - 1) {
            let edge_row = z == cz - k || z == cz + k;
            let step = if edge_row || k == 0 { 1 } else { 2 * k };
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
        let (x0, z0) = (grid.lo[0] + (cx - k) as f64 * grid.h, grid.lo[1] + (cz - k) as f64 * grid.h);
        let (x1, z1) = (x0 + (2 * k + 1) as f64 * grid.h, z0 + (2 * k + 1) as f64 * grid.h);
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
    poly.iter().fold(0.0f64, |m, v| m.max(v[0].hypot(v[1])))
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

#[derive(Clone, Copy, Debug)]
pub struct PackingStats {
    pub count: usize,
    pub porosity: f64,
    pub mean_coordination: f64,
    /// As fraction of smaller radius.
    pub max_overlap: f64,
}

/// contact_gap: a pair counts as a contact when the gap between surfaces is <= contact_gap *
/// (ri + rj).
///
/// `porosity` is 1 - sum(pi r^2) / polygon area. `mean_coordination` is the number of
/// disc–disc contacts per disc averaged over all discs, boundary discs included and wall
/// contacts not counted, so it falls below the bulk value near walls: a hexagonal block of
/// nx-disc even rows and (nx-1)-disc odd rows gives 6 for every interior disc but
/// 2 * contacts / count overall (e.g. 5.3 for 10 x 10). `max_overlap` is the largest of the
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
    grid.fill(discs);
    let mut worst = 0.0f64;
    grid.for_each_pair(|i, j| {
        let (a, b) = (&discs[i], &discs[j]);
        worst = worst.max(pair_overlap(a, b));
        let gap = (a.x - b.x).hypot(a.z - b.z) - (a.r + b.r);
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
    /// Cells at least `min_h` wide, and no more cells than about `n` so sparse sets stay cheap.
    fn new(lo: [f64; 2], hi: [f64; 2], min_h: f64, n: usize) -> Grid {
        let (w, ht) = (hi[0] - lo[0], hi[1] - lo[1]);
        let mut h = min_h.max((w * ht / n.max(1) as f64).sqrt());
        // A set on one point or one line has no area to divide.
        if !(h > 0.0) {
            h = w.max(ht).max(1.0);
        }
        let nx = (w / h).floor() as usize + 1;
        let nz = (ht / h).floor() as usize + 1;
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

    fn cell_coords(&self, p: [f64; 2]) -> (usize, usize) {
        let ix = ((p[0] - self.lo[0]) / self.h).floor().max(0.0).min((self.nx - 1) as f64);
        let iz = ((p[1] - self.lo[1]) / self.h).floor().max(0.0).min((self.nz - 1) as f64);
        (ix as usize, iz as usize)
    }

    fn cell_index(&self, p: [f64; 2]) -> usize {
        let (ix, iz) = self.cell_coords(p);
        iz * self.nx + ix
    }

    fn fill(&mut self, discs: &[Disc]) {
        let cells = self.nx * self.nz;
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for d in discs {
            let c = self.cell_index([d.x, d.z]);
            self.start[c + 1] += 1;
        }
        for c in 0..cells {
            self.start[c + 1] += self.start[c];
        }
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.start[..cells]);
        self.items.resize(discs.len(), 0);
        for (i, d) in discs.iter().enumerate() {
            let c = self.cell_index([d.x, d.z]);
            self.items[self.cursor[c]] = i;
            self.cursor[c] += 1;
        }
    }

    fn cell(&self, c: usize) -> &[usize] {
        &self.items[self.start[c]..self.start[c + 1]]
    }

    /// Every pair of items in the same or adjacent cells, once.
    fn for_each_pair(&self, mut f: impl FnMut(usize, usize)) {
        self.for_each_pair_ordered(false, &mut f)
    }

    fn for_each_pair_ordered(&self, reverse: bool, mut f: impl FnMut(usize, usize)) {
        let nx = self.nx;
        let cells = nx * self.nz;
        for step in 0..cells {
            let c = if reverse { cells - 1 - step } else { step };
            let (cx, cz) = (c % nx, c / nx);
            {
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

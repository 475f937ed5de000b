//! Fibre-section analysis of a rectangular RC section: moment–curvature under a constant axial
//! force. It is the independent reference for the strength and stiffness of particle-built RC
//! members, so it uses nothing from the crate; the material laws come in as closures so that
//! both sides can share them.

/// Step of the downward scan for an equilibrium bracket: well below the strain features of
/// concrete laws (~1e-3), so a softening dip in N(ε0) is not stepped over.
const SCAN_STEP: f64 = 1e-4;
/// No meaningful section strain is this large; beyond it there is no equilibrium.
const STRAIN_LIMIT: f64 = 1.0;

/// A layer of steel bars at height `z` above the section's centroid (m), of total area `area` (m²).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SteelLayer {
    pub z: f64,
    pub area: f64,
}

/// A rectangular section of `width` (b, m, the out-of-plane model depth) and `depth` (h, m),
/// concrete in `fibres` strips over the depth, with steel layers.
pub struct Section<'a> {
    pub width: f64,
    pub depth: f64,
    pub fibres: usize,
    pub steel: Vec<SteelLayer>,
    /// Concrete uniaxial stress (Pa) at strain ε (compression negative for both). Monotonic envelope.
    pub concrete: &'a dyn Fn(f64) -> f64,
    /// Steel uniaxial stress (Pa) at strain ε, monotonic envelope (tension positive).
    pub steel_law: &'a dyn Fn(f64) -> f64,
}

/// One point of a moment–curvature analysis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SectionPoint {
    /// 1/m.
    pub curvature: f64,
    /// N·m, about the centroid, positive for tension at the bottom (z < 0).
    pub moment: f64,
    pub centroid_strain: f64,
    /// Strain of the extreme compression fibre (z = +h/2).
    pub top_strain: f64,
    /// Largest tensile steel strain; −∞ for a section without steel.
    pub max_steel_strain: f64,
}

impl Section<'_> {
    /// Axial force N (tension positive, N) and moment M (N·m) for a plane strain field ε(z) = ε0 − κ z.
    pub fn resultants(&self, centroid_strain: f64, curvature: f64) -> (f64, f64) {
        let strain = |z: f64| centroid_strain - curvature * z;
        let dz = self.depth / self.fibres as f64;
        let concrete = (0..self.fibres).map(|i| {
            let z = -0.5 * self.depth + (i as f64 + 0.5) * dz;
            ((self.concrete)(strain(z)) * self.width * dz, z)
        });
        // The concrete displaced by the bars is not subtracted: the particle model does not either.
        let steel = self.steel.iter().map(|l| ((self.steel_law)(strain(l.z)) * l.area, l.z));
        concrete.chain(steel).fold((0.0, 0.0), |(n, m), (f, z)| (n + f, m - f * z))
    }

    /// The centroid strain that puts the axial force at `axial` (tension positive) for curvature κ.
    /// N(ε0) need not be monotonic once concrete softens, so the root is bracketed by scanning
    /// down from a fully tensile section (where the steel makes N large) and then bisected:
    /// this picks the least compressive root, the one on the loading path. None if there is none.
    pub fn centroid_strain_for(&self, axial: f64, curvature: f64) -> Option<f64> {
        let excess = |e0: f64| self.resultants(e0, curvature).0 - axial;
        let mut hi = 0.5 * curvature.abs() * self.depth + SCAN_STEP;
        while excess(hi) <= 0.0 {
            hi *= 2.0;
            if hi > STRAIN_LIMIT {
                return None;
            }
        }
        let mut lo = hi - SCAN_STEP;
        while excess(lo) > 0.0 {
            hi = lo;
            lo -= SCAN_STEP;
            if lo < -STRAIN_LIMIT {
                return None;
            }
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            if excess(mid) > 0.0 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Some(if excess(hi).abs() < excess(lo).abs() { hi } else { lo })
    }

    /// Moment–curvature at constant axial force over the given curvatures (increasing).
    /// Stops at the first curvature without equilibrium, so it may be shorter than `curvatures`.
    pub fn moment_curvature(&self, axial: f64, curvatures: &[f64]) -> Vec<SectionPoint> {
        curvatures.iter().map_while(|&k| self.point(axial, k)).collect()
    }

    /// The point of the largest moment over curvatures 0..max_curvature in `steps` equal steps.
    ///
    /// # Panics
    /// If there is no equilibrium even at zero curvature (axial force beyond the section's capacity).
    pub fn peak(&self, axial: f64, max_curvature: f64, steps: usize) -> SectionPoint {
        self.moment_curvature(axial, &ramp(max_curvature, steps))
            .into_iter()
            .max_by(|a, b| a.moment.total_cmp(&b.moment))
            .expect("no equilibrium at zero curvature: axial force beyond the section's capacity")
    }

    /// The point where the most-strained tension steel layer first reaches `yield_strain`
    /// (interpolated between curvature steps of size max_curvature/steps); None if it never does.
    /// The curvature is interpolated and the point re-solved there, so it is in equilibrium.
    pub fn first_yield(
        &self,
        axial: f64,
        yield_strain: f64,
        max_curvature: f64,
        steps: usize,
    ) -> Option<SectionPoint> {
        let curve = self.moment_curvature(axial, &ramp(max_curvature, steps));
        let i = curve.iter().position(|p| p.max_steel_strain >= yield_strain)?;
        if i == 0 {
            return Some(curve[0]);
        }
        let (a, b) = (curve[i - 1], curve[i]);
        let t = (yield_strain - a.max_steel_strain) / (b.max_steel_strain - a.max_steel_strain);
        self.point(axial, a.curvature + t * (b.curvature - a.curvature))
    }

    fn point(&self, axial: f64, curvature: f64) -> Option<SectionPoint> {
        let e0 = self.centroid_strain_for(axial, curvature)?;
        let strain = |z: f64| e0 - curvature * z;
        Some(SectionPoint {
            curvature,
            moment: self.resultants(e0, curvature).1,
            centroid_strain: e0,
            top_strain: strain(0.5 * self.depth),
            max_steel_strain: self.steel.iter().map(|l| strain(l.z)).fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

/// Curvatures 0, κmax/steps, …, κmax.
fn ramp(max_curvature: f64, steps: usize) -> Vec<f64> {
    assert!(steps > 0, "a curvature ramp needs at least one step");
    (0..=steps).map(|i| max_curvature * i as f64 / steps as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs()
    }

    fn elastic_perfectly_plastic(e: f64, f: f64) -> impl Fn(f64) -> f64 {
        move |eps| (e * eps).clamp(-f, f)
    }

    #[test]
    fn linear_elastic_section_gives_ei_kappa() {
        let (e, b, h, n) = (30e9, 0.4, 0.6, 200);
        let law = |eps: f64| e * eps;
        let s = Section { width: b, depth: h, fibres: n, steel: vec![], concrete: &law, steel_law: &law };
        let k = 2e-3;
        // The moment integrand σ z is quadratic in z, so the midpoint rule is not exact: it
        // misses one part in n² of b h³/12. Check the known sum exactly, and the bound.
        let ei = e * b * h.powi(3) / 12.0;
        let (_, m) = s.resultants(0.0, k);
        assert!(rel(m, ei * k * (1.0 - 1.0 / (n * n) as f64)) < 1e-9, "M = {m}");
        assert!(rel(m, ei * k) < 1.0 / (n * n) as f64 + 1e-9);
        assert!(s.centroid_strain_for(0.0, k).unwrap().abs() < 1e-12);
        let p = 2e6;
        let e0 = s.centroid_strain_for(-p, k).unwrap();
        assert!(rel(e0, -p / (e * b * h)) < 1e-9, "ε0 = {e0}");
    }

    #[test]
    fn stress_block_ultimate_moment() {
        let (fc, fy, area, b, d) = (30e6, 400e6, 1.25e-3, 0.5, 0.45);
        let concrete = |eps: f64| if eps < 0.0 { (1e14 * eps).max(-fc) } else { 0.0 };
        let steel = elastic_perfectly_plastic(2e11, fy);
        let s = Section {
            width: b,
            depth: 0.5,
            fibres: 500,
            steel: vec![SteelLayer { z: -0.2, area }],
            concrete: &concrete,
            steel_law: &steel,
        };
        let a = area * fy / (fc * b);
        let hand = area * fy * (d - a / 2.0);
        let p = s.moment_curvature(0.0, &[0.05])[0];
        assert!(rel(p.moment, hand) < 0.01, "M = {} vs {hand}", p.moment);
        assert!(p.max_steel_strain > fy / 2e11);
    }

    #[test]
    fn symmetric_elastic_section_first_yield() {
        let law = |eps: f64| 30e9 * eps;
        let steel = |eps: f64| 2e11 * eps;
        let layers = vec![SteelLayer { z: 0.2, area: 1e-3 }, SteelLayer { z: -0.2, area: 1e-3 }];
        let s = Section { width: 0.5, depth: 0.5, fibres: 200, steel: layers, concrete: &law, steel_law: &steel };
        let ey = 2e-3;
        let p = s.first_yield(0.0, ey, 0.047, 40).unwrap();
        assert!(rel(p.curvature, ey / 0.2) < 1e-6, "κy = {}", p.curvature);
        assert!(rel(p.max_steel_strain, ey) < 1e-6);
        assert!(p.centroid_strain.abs() < 1e-12);
        assert!(s.first_yield(0.0, ey, 0.005, 10).is_none());
    }

    #[test]
    fn softening_concrete_under_compression() {
        let (ec, fc, ecu) = (30e9, 30e6, -0.0035);
        let ec0 = -fc / ec;
        let concrete = move |eps: f64| match eps {
            e if e >= 0.0 => 0.0,
            e if e >= ec0 => ec * e,
            e if e >= ecu => -fc * (e - ecu) / (ec0 - ecu),
            _ => 0.0,
        };
        let (es, fy) = (2e11, 400e6);
        let steel = move |eps: f64| {
            let ey = fy / es;
            if eps.abs() <= ey { es * eps } else { eps.signum() * (fy + 0.01 * es * (eps.abs() - ey)) }
        };
        let layers = vec![SteelLayer { z: 0.2, area: 1.25e-3 }, SteelLayer { z: -0.2, area: 1.25e-3 }];
        let s = Section { width: 0.5, depth: 0.5, fibres: 200, steel: layers, concrete: &concrete, steel_law: &steel };
        let axial = -750e3;
        let curvatures = ramp(0.1, 100);
        for &k in &curvatures {
            let e0 = s.centroid_strain_for(axial, k).unwrap_or_else(|| panic!("no root at κ = {k}"));
            let (n, _) = s.resultants(e0, k);
            assert!(rel(n, axial) < 1e-6, "N = {n} at κ = {k}");
        }
        let curve = s.moment_curvature(axial, &curvatures);
        assert_eq!(curve.len(), curvatures.len());
        let top = s.peak(axial, 0.1, 100);
        assert!(top.moment.is_finite());
        assert!(top.moment > s.peak(0.0, 0.1, 100).moment);
        assert!(top.curvature > 0.0 && top.curvature < 0.1, "peak at the end of the range");
        assert!(curve.last().unwrap().moment < top.moment);
    }
}

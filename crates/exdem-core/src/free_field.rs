//! Free-field boundaries for the lateral sides of a 2-D section (a model whose middle is not 1-D:
//! a structure, a valley, an embankment). Beside each side runs a 1-D column with the side's
//! layering and the base condition of the side's lowest element; each side element is coupled to
//! the column at its height by dashpots on the velocity difference and by the column's stress as
//! a traction,
//!
//! ```text
//! F = c (v_ff − v) + σ_ff·n L l,   c = ρV_p L l normal to the side, ρV_s L l along it,
//! ```
//!
//! so that waves radiated from the interior leave while the free-field motion passes unchanged.
//! The coupling is one-way: the column does not feel the model.

use crate::boundary::{edge_shares, lysmer_dashpots, prescribed_velocity, shares, AbsorbingBoundary, BoundaryCondition, Prescription, TimeFunction};
use crate::error::{Error, Result};
use crate::geom::Vec2;
use crate::material::Material;
use crate::model::{dof, Model};
use crate::simulation::{damped_velocity, Damping};

/// How the column's base node moves along one axis: as the side's lowest element does.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum BaseDof {
    Prescribed(Prescription),
    /// A Lysmer–Kuhlemeyer dashpot (impedance ρV, N s/m³) driven by the outcrop velocity.
    Absorbing { impedance: f64, input: Option<TimeFunction> },
}

impl BaseDof {
    /// What the base motion gives a kick over a half substep `h` ending at `t`: a prescribed
    /// velocity (`true`) or acceleration, or the outcrop velocity of an absorbing base (`false`,
    /// 0 without an input), as `FreeFieldColumn::kick` takes it.
    fn over_half_step(&self, t: f64, h: f64) -> (bool, f64) {
        match self {
            BaseDof::Prescribed(p) => p.over_half_step(t, h),
            BaseDof::Absorbing { input, .. } => (false, input.as_ref().map_or(0.0, |f| f.at(t - 0.5 * h))),
        }
    }
}

/// The two half-substep kicks of substep `s` (of length `h`) of a step from `t`: (end, length).
fn kicks(t: f64, s: usize, h: f64) -> [(f64, f64); 2] {
    let ts = t + s as f64 * h;
    [(ts + 0.5 * h, 0.5 * h), (ts + h, 0.5 * h)]
}

/// A 1-D column of lumped masses at the heights of a side, per unit area of the side: its
/// horizontal motion is carried by the shear modulus G, its vertical one by the P-wave modulus M
/// (a laterally confined column), integrated by leapfrog with the model's damping.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FreeFieldColumn {
    /// Node heights, increasing.
    pub z: Vec<f64>,
    /// Mass of each node per unit area (kg/m²): ρ times its share of the height.
    mass: Vec<f64>,
    /// Per segment between nodes k and k + 1: G/Δz and M/Δz (Pa/m), each half of the segment in
    /// its node's material (layers in series).
    stiffness: Vec<Vec2>,
    /// Per segment: λ/M, the ratio σ_xx/σ_zz of a laterally confined elastic column.
    lateral: Vec<f64>,
    base: [BaseDof; 2],
    pub displacement: Vec<Vec2>,
    pub velocity: Vec<Vec2>,
    force: Vec<Vec2>,
    viscous: Vec<Vec2>,
    /// Gershgorin bound of the largest natural frequency (rad/s).
    omega_max: f64,
    start: Vec<Vec2>,
    middle: Vec<Vec2>,
    /// Mean velocity over each half of the last step, per node.
    half_velocity: [Vec<Vec2>; 2],
    /// σ_xx, σ_xz at each node at the start and at the end of the last step.
    stress: [Vec<Vec2>; 2],
    /// Substeps of the last step: a run from a gravity state replays the base input at the
    /// first stage's kick times with it (the stage's damping, hence the count, is constant).
    substeps: usize,
}

impl FreeFieldColumn {
    /// A column with nodes at heights `z` (increasing, at least two), the end nodes' shares
    /// reaching out by `reach` (below the lowest, above the highest), one material per node.
    pub fn new(z: Vec<f64>, reach: [f64; 2], materials: &[&Material], plane: crate::material::Plane, base: [BaseDof; 2]) -> FreeFieldColumn {
        let n = z.len();
        let mass: Vec<f64> = shares(&z, reach).iter().zip(materials).map(|(h, m)| h * m.density).collect();
        let mut stiffness = Vec::with_capacity(n - 1);
        let mut lateral = Vec::with_capacity(n - 1);
        for k in 0..n - 1 {
            let half = 0.5 * (z[k + 1] - z[k]);
            let (a, b) = (materials[k], materials[k + 1]);
            let series = |ka: f64, kb: f64| 1.0 / (half / ka + half / kb);
            stiffness.push([series(a.shear_modulus(), b.shear_modulus()), series(a.p_wave_modulus(plane), b.p_wave_modulus(plane))]);
            let ratio = |m: &Material| m.lame_lambda(plane) / m.p_wave_modulus(plane);
            lateral.push(0.5 * (ratio(a) + ratio(b)));
        }
        let omega_max = (0..n)
            .map(|k| {
                let left = if k > 0 { stiffness[k - 1][1] } else { 0.0 };
                let right = if k + 1 < n { stiffness[k][1] } else { 0.0 };
                (2.0 * (left + right) / mass[k]).sqrt()
            })
            .fold(0.0, f64::max);
        let zeros = vec![[0.0; 2]; n];
        FreeFieldColumn {
            z,
            mass,
            stiffness,
            lateral,
            base,
            displacement: zeros.clone(),
            velocity: zeros.clone(),
            force: zeros.clone(),
            viscous: zeros.clone(),
            omega_max,
            start: zeros.clone(),
            middle: zeros.clone(),
            half_velocity: [zeros.clone(), zeros.clone()],
            stress: [zeros.clone(), zeros],
            substeps: 0,
        }
    }

    /// Segment forces of a nodal field (displacement or velocity) added to `out`: the shear and
    /// normal stress of each segment pulls its two nodes together.
    fn internal(stiffness: &[Vec2], field: &[Vec2], out: &mut [Vec2]) {
        out.fill([0.0; 2]);
        for (j, k) in stiffness.iter().enumerate() {
            for d in 0..2 {
                let s = k[d] * (field[j + 1][d] - field[j][d]);
                out[j][d] += s;
                out[j + 1][d] -= s;
            }
        }
    }

    /// σ_xx, σ_xz at each node: the mean of the segments on either side (the free surface above
    /// the top node carries none; the base node takes its one segment).
    fn nodal_stress(&self, out: &mut [Vec2]) {
        let n = self.z.len();
        let segment = |j: usize| {
            let (k, u) = (self.stiffness[j], &self.displacement);
            let szz = k[1] * (u[j + 1][1] - u[j][1]);
            [self.lateral[j] * szz, k[0] * (u[j + 1][0] - u[j][0])]
        };
        for (k, s) in out.iter_mut().enumerate() {
            let (below, above) = match k {
                0 => (segment(0), segment(0)),
                _ if k + 1 == n => (segment(k - 1), [0.0; 2]),
                _ => (segment(k - 1), segment(k)),
            };
            *s = [0.5 * (below[0] + above[0]), 0.5 * (below[1] + above[1])];
        }
    }

    fn evaluate(&mut self, beta: f64) {
        Self::internal(&self.stiffness, &self.displacement, &mut self.force);
        Self::internal(&self.stiffness, &self.velocity, &mut self.viscous);
        for f in self.viscous.iter_mut() {
            *f = [-beta * f[0], -beta * f[1]];
        }
    }

    /// Half a velocity update over `h` ending at `t`, as the model's kick does it.
    fn kick(&mut self, h: f64, t: f64, damping: &Damping, gravity: Vec2) {
        for k in 0..self.z.len() {
            let m = self.mass[k];
            for d in 0..2 {
                let old = self.velocity[k][d];
                let (mut dashpot, mut drive) = (0.0, 0.0);
                if k == 0 {
                    match &self.base[d] {
                        base @ BaseDof::Prescribed(_) => {
                            self.velocity[k][d] = prescribed_velocity(old, h, base.over_half_step(t, h));
                            continue;
                        }
                        base @ BaseDof::Absorbing { impedance, .. } => {
                            dashpot = *impedance;
                            drive = impedance * base.over_half_step(t, h).1;
                        }
                    }
                }
                let force = self.force[k][d] + m * gravity[d];
                let local = -damping.local * (force + drive).abs() * old.signum();
                self.velocity[k][d] = damped_velocity(old, h, m, damping.mass_proportional, dashpot, force + local + self.viscous[k][d] + drive);
            }
        }
    }

    /// Substeps per model step: even (so that the middle of the step is a substep boundary) and
    /// each within the column's critical step.
    fn substeps(&self, dt: f64, damping: &Damping) -> usize {
        let critical = damping.critical_step(self.omega_max);
        2 * ((0.5 * dt / critical).ceil() as usize).max(1)
    }

    /// Advance the column over one model step [t, t + dt], recording the mean velocity over each
    /// half of it and the stress at its two ends.
    pub fn advance(&mut self, dt: f64, t: f64, damping: &Damping, gravity: Vec2) {
        let n = self.substeps(dt, damping);
        self.substeps = n;
        let h = dt / n as f64;
        self.start.copy_from_slice(&self.displacement);
        let mut stress = std::mem::take(&mut self.stress);
        self.nodal_stress(&mut stress[0]);
        for s in 0..n {
            let [first, second] = kicks(t, s, h);
            self.kick(first.1, first.0, damping, gravity);
            for (u, v) in self.displacement.iter_mut().zip(&self.velocity) {
                *u = [u[0] + h * v[0], u[1] + h * v[1]];
            }
            self.evaluate(damping.stiffness_proportional);
            self.kick(second.1, second.0, damping, gravity);
            if 2 * (s + 1) == n {
                self.middle.copy_from_slice(&self.displacement);
            }
        }
        self.nodal_stress(&mut stress[1]);
        self.stress = stress;
        let half = 0.5 * dt;
        for k in 0..self.z.len() {
            for d in 0..2 {
                self.half_velocity[0][k][d] = (self.middle[k][d] - self.start[k][d]) / half;
                self.half_velocity[1][k][d] = (self.displacement[k][d] - self.middle[k][d]) / half;
            }
        }
    }

    /// The first kick of the last step's substeps over a step [t, t + dt] at which base `other`
    /// gives the base node another value than this column's: (axis, time, this value, other's).
    pub fn base_difference(&self, other: &[BaseDof; 2], dt: f64, t: f64) -> Option<(usize, f64, f64, f64)> {
        let h = dt / self.substeps as f64;
        for s in 0..self.substeps {
            for (end, half) in kicks(t, s, h) {
                for d in 0..2 {
                    let (p, q) = (self.base[d].over_half_step(end, half), other[d].over_half_step(end, half));
                    if p.0 != q.0 || p.1.to_bits() != q.1.to_bits() {
                        return Some((d, end, p.1, q.1));
                    }
                }
            }
        }
        None
    }

    pub fn base(&self) -> &[BaseDof; 2] {
        &self.base
    }

    /// Take `other`'s base motion (its prescription or outcrop input), keeping this column's
    /// state; the base must be of the same kind (prescribed or absorbing) along each axis.
    pub fn take_base_motion(&mut self, other: &[BaseDof; 2]) -> std::result::Result<(), String> {
        for (d, (mine, theirs)) in self.base.iter_mut().zip(other).enumerate() {
            match (mine, theirs) {
                (BaseDof::Prescribed(p), BaseDof::Prescribed(q)) => p.clone_from(q),
                (BaseDof::Absorbing { input, .. }, BaseDof::Absorbing { input: q, .. }) => input.clone_from(q),
                _ => return Err(format!("the base along {} is prescribed in one case and absorbing in the other", ["x", "z"][d])),
            }
        }
        Ok(())
    }

    /// Mean velocity of node `k` over half `half` (0, 1) of the last step.
    pub fn half_velocity(&self, half: usize, k: usize) -> Vec2 {
        self.half_velocity[half][k]
    }

    /// σ_xx, σ_xz of node `k` at the start (0) or the end (1) of the last step.
    pub fn stress(&self, end: usize, k: usize) -> Vec2 {
        self.stress[end][k]
    }
}

/// One lateral side of the model coupled to its free-field column.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct FreeFieldBoundary {
    pub group: String,
    /// Outward normal of the side along x: −1 (left side) or +1 (right side).
    pub normal: f64,
    /// The side's elements, sorted by height.
    pub elements: Vec<u32>,
    /// Dashpot coefficient (N s/m) of each element along x and z.
    pub dashpot: Vec<[f64; 2]>,
    /// Each element's share of the side times the model depth (m²).
    area: Vec<f64>,
    /// Each element's column node.
    node: Vec<usize>,
    pub column: FreeFieldColumn,
}

impl FreeFieldBoundary {
    /// Couple `elements` (a lateral side with outward normal `normal` = ±1 along x) to a column
    /// built from them: one node per height (elements closer in height than half their smaller
    /// radius share a node), each node in the material of its lowest element, the top node's share
    /// reaching up by the top element's radius, the base node moving as the side's lowest element
    /// is prescribed or absorbed (`conditions`, `absorbing`).
    /// `at` names the case field for errors.
    pub fn new(model: &Model, conditions: &[BoundaryCondition], absorbing: &[AbsorbingBoundary], at: &str, group: &str, elements: &[u32], normal: f64) -> Result<FreeFieldBoundary> {
        let field = format!("{at}.group");
        if elements.is_empty() {
            return Err(Error::input(field, group, "the group is empty"));
        }
        let e = &model.elements;
        if let Some(b) = absorbing.iter().find(|b| b.normal_axis == 0 && b.elements.iter().any(|i| elements.contains(i))) {
            return Err(Error::input(field, group, format!("shares elements with the absorbing side {}; a side is either absorbing or free-field", b.group)));
        }
        let (order, length) = edge_shares(model, elements, 1);
        let dashpot = lysmer_dashpots(model, &order, &length, 0, None);
        let area = length.iter().map(|l| l * model.depth).collect();
        // Group the sorted elements into nodes by height.
        let (mut node, mut first) = (Vec::with_capacity(order.len()), vec![0usize]);
        let (mut z, mut sum, mut count) = (Vec::new(), 0.0, 0.0);
        for k in 0..order.len() {
            let i = order[k] as usize;
            if k > 0 {
                let p = order[k - 1] as usize;
                if e.reference[i][1] - e.reference[p][1] >= 0.5 * e.radius[i].min(e.radius[p]) {
                    z.push(sum / count);
                    (sum, count) = (0.0, 0.0);
                    first.push(k);
                }
            }
            sum += e.reference[i][1];
            count += 1.0;
            node.push(z.len());
        }
        z.push(sum / count);
        if z.len() < 2 {
            return Err(Error::input(field, group, "all its elements lie at one height; a free-field column needs a side at least two elements high"));
        }
        let materials: Vec<&Material> = first.iter().map(|&k| model.material_of(order[k] as usize)).collect();
        let lowest = order[0];
        let base_dof = |d: usize, bit: u8| -> Result<BaseDof> {
            if e.prescribed[lowest as usize] & bit != 0 {
                let c = conditions.iter().find(|c| c.dofs & bit != 0 && c.elements.contains(&lowest)).expect("a prescribed dof has its condition");
                return Ok(BaseDof::Prescribed(c.prescription.clone()));
            }
            match absorbing.iter().find(|b| b.normal_axis == 1 && b.elements.contains(&lowest)) {
                Some(b) => {
                    let m = b.half_space.map_or(materials[0], |k| &model.materials[k as usize]);
                    let speed = if d == 0 { (m.shear_modulus() / m.density).sqrt() } else { m.p_wave_speed(model.plane) };
                    Ok(BaseDof::Absorbing { impedance: m.density * speed, input: b.input[d].clone() })
                }
                None => Err(Error::input(
                    field.clone(),
                    group,
                    format!("its lowest element {lowest} is neither prescribed nor on an absorbing base along {}; the free-field column moves with the base", ["x", "z"][d]),
                )),
            }
        };
        let base = [base_dof(0, dof::X)?, base_dof(1, dof::Z)?];
        // The base node is the boundary, with no share below it, as in a continuum column (a half
        // cell below it, as the lowest element has, made the sides of the `seismic.free_field`
        // section lag: 4.6 % of the peak against 3.3 % at 24 rows).
        let reach = [0.0, e.radius[order[order.len() - 1] as usize]];
        let column = FreeFieldColumn::new(z, reach, &materials, model.plane, base);
        Ok(FreeFieldBoundary { group: group.to_string(), normal, elements: order, dashpot, area, node, column })
    }

    /// The force on element `k` (index into `elements`) over half `half` of the last step that does
    /// not depend on the element's own velocity: c v_ff + σ_ff·n A, with the column's mean
    /// velocity over that half and its stress at the step's start (first half) or end (second),
    /// as the kick takes the internal forces.
    pub fn drive(&self, k: usize, half: usize) -> Vec2 {
        let (v, s) = (self.column.half_velocity(half, self.node[k]), self.column.stress(half, self.node[k]));
        let c = self.dashpot[k];
        let a = self.normal * self.area[k];
        [c[0] * v[0] + s[0] * a, c[1] * v[1] + s[1] * a]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::{test_material, Plane};

    const H: f64 = 20.0;
    const NODES: usize = 40;

    /// A uniform column: nodes h apart from the base node at z = 0 (the boundary: no share below
    /// it), the top node the centre of a cell h high, so that the layer is H = NODES·h − h/2 thick.
    fn uniform(base: [BaseDof; 2]) -> (FreeFieldColumn, Material) {
        let h = H / (NODES as f64 - 0.5);
        let m = test_material();
        let z = (0..NODES).map(|k| k as f64 * h).collect();
        (FreeFieldColumn::new(z, [0.0, 0.5 * h], &vec![&m; NODES], Plane::Strain, base), m)
    }

    fn ricker(t: f64) -> f64 {
        let s = (std::f64::consts::PI * 4.0 * (t - 0.3)).powi(2);
        (1.0 - 2.0 * s) * (-s).exp()
    }

    #[test]
    fn on_a_base_of_its_own_material_the_surface_moves_as_the_outcrop_delayed_by_the_travel_time() {
        // A uniform column on a compliant base of its own material is a half-space: the surface
        // velocity is the outcrop velocity H/V later, for S waves (x) and P waves (z) alike.
        // Measured with 40 nodes (37 per wavelength at 2.5 f_c): 0.27 % (x) and 0.06 % (z) of the
        // peak; with a half cell below the base node 2.4 %.
        let times: Vec<f64> = (0..=1000).map(|k| k as f64 * 1e-3).collect();
        let input = TimeFunction::Table { time: times.clone(), value: times.iter().map(|&t| 1e-3 * ricker(t)).collect() };
        let absorbing = |impedance: f64| BaseDof::Absorbing { impedance, input: Some(input.clone()) };
        let m = test_material();
        let (vs, vp) = ((m.shear_modulus() / m.density).sqrt(), m.p_wave_speed(Plane::Strain));
        let (mut c, _) = uniform([absorbing(m.density * vs), absorbing(m.density * vp)]);
        let dt = 0.5 / c.omega_max;
        let top = NODES - 1;
        let (mut t, mut worst) = (0.0, [0.0f64; 2]);
        while t < 0.7 + H / vs {
            c.advance(dt, t, &Damping::default(), [0.0, 0.0]);
            t += dt;
            for (d, v) in [vs, vp].into_iter().enumerate() {
                worst[d] = worst[d].max((c.velocity[top][d] - 1e-3 * ricker(t - H / v)).abs() / 1e-3);
            }
        }
        assert!(worst[0] < 0.01 && worst[1] < 0.01, "largest surface velocity error / peak: x {:.2e}, z {:.2e}", worst[0], worst[1]);
    }

    #[test]
    fn under_gravity_the_column_settles_to_the_weight_above_and_k0() {
        let fixed = || BaseDof::Prescribed(Prescription::Fixed);
        let (mut c, m) = uniform([fixed(), fixed()]);
        let g = 9.81;
        let damping = Damping { local: 0.7, ..Default::default() };
        let dt = 1.0 / c.omega_max;
        for step in 0..20000 {
            c.advance(dt, step as f64 * dt, &damping, [0.0, -g]);
        }
        let k0 = m.poisson_ratio / (1.0 - m.poisson_ratio);
        for k in 1..NODES - 1 {
            let szz = -m.density * g * (H - c.z[k]);
            let s = c.stress(1, k);
            assert!((s[0] - k0 * szz).abs() < 1e-6 * szz.abs(), "node {k}: σ_xx {} vs K0 ρ g z {}", s[0], k0 * szz);
            assert!(s[1].abs() < 1e-9 * szz.abs());
        }
    }

    #[test]
    fn layers_in_series_and_substeps_within_the_critical_step() {
        let (soft, mut stiff) = (test_material(), test_material());
        stiff.youngs_modulus *= 4.0;
        let fixed = || BaseDof::Prescribed(Prescription::Fixed);
        let c = FreeFieldColumn::new(vec![0.0, 1.0, 2.0], [0.5, 0.5], &[&soft, &stiff, &stiff], Plane::Strain, [fixed(), fixed()]);
        // Half a metre of each: 1/(0.5/G + 0.5/4G) = 1.6 G per metre.
        assert!((c.stiffness[0][0] - 1.6 * soft.shear_modulus()).abs() < 1e-9 * soft.shear_modulus());
        assert!((c.stiffness[1][0] - 4.0 * soft.shear_modulus()).abs() < 1e-9 * soft.shear_modulus());
        let d = Damping::default();
        let critical = d.critical_step(c.omega_max);
        for dt in [0.1 * critical, 1.9 * critical, 7.0 * critical] {
            let n = c.substeps(dt, &d);
            assert!(n % 2 == 0 && dt / n as f64 <= critical, "{n} substeps of {dt}");
        }
    }

    #[test]
    fn a_base_motion_is_compared_at_every_substep_kick_and_taken_without_the_state() {
        let spike = |at: f64, v: f64| TimeFunction::Table { time: vec![at - 1e-7, at, at + 1e-7], value: vec![0.0, v, 0.0] };
        let absorbing = |f: TimeFunction| BaseDof::Absorbing { impedance: 1.0, input: Some(f) };
        let fixed = BaseDof::Prescribed(Prescription::Fixed);
        let (mut c, _) = uniform([absorbing(TimeFunction::Constant(0.0)), fixed.clone()]);
        let (d, dt) = (Damping::default(), 1e-3);
        c.advance(dt, 0.0, &d, [0.0, -9.81]);
        let n = c.substeps;
        assert!(n >= 2);
        // The first kick of substep 1 takes the input a quarter of a substep in.
        let h = dt / n as f64;
        let at = h + 0.25 * h;
        let other = [absorbing(spike(at, 0.3)), fixed.clone()];
        let (axis, when, here, there) = c.base_difference(&other, dt, 0.0).unwrap();
        assert_eq!((axis, here), (0, 0.0));
        assert!((when - (h + 0.5 * h)).abs() < 1e-15 && (there - 0.3).abs() < 1e-6, "{when} {there}");
        // After the step: the same values at every kick, and a base of another kind is refused.
        assert_eq!(c.base_difference(&[absorbing(spike(2.0 * dt, 0.3)), fixed.clone()], dt, 0.0), None);
        let velocity = c.velocity.clone();
        c.take_base_motion(&other).unwrap();
        assert_eq!((&c.base[0], &c.velocity), (&other[0], &velocity));
        let err = c.take_base_motion(&[fixed.clone(), fixed]).unwrap_err();
        assert!(err.contains("along x"), "{err}");
    }

    /// A hexagonal strip of discs, `rows` high and two wide, for the boundary's set-up rules.
    fn strip(rows: usize) -> Model {
        let mut model = Model::new(vec![test_material()]);
        for row in 0..rows {
            for k in 0..2 {
                model.elements.push([0.1 * k as f64 + 0.05 * (row % 2) as f64, 0.0866 * row as f64], 0.05, 0.0087, 0, 0, 2000.0, 1.0);
            }
        }
        model
    }

    #[test]
    fn the_base_of_the_column_follows_the_lowest_side_element() {
        let mut model = strip(4);
        let side = [0, 2, 4, 6];
        let lysmer = |model: &Model, input| AbsorbingBoundary::lysmer(model, "base", vec![0, 1], 1, [input, None]).unwrap();
        // Not on a base: an error naming the group and the element.
        let err = FreeFieldBoundary::new(&model, &[], &[], "free_field[0]", "left", &side, -1.0).unwrap_err().to_string();
        assert!(err.contains("free_field[0].group") && err.contains("lowest element 0"), "{err}");
        // Held vertically, absorbing horizontally with an input: the column's base does the same.
        model.elements.prescribed[0] = dof::Z | dof::ROT;
        let held = BoundaryCondition { group: "base".into(), elements: vec![0, 1], dofs: dof::Z | dof::ROT, prescription: Prescription::Fixed };
        let base = lysmer(&model, Some(TimeFunction::Constant(0.2)));
        let b = FreeFieldBoundary::new(&model, &[held], &[base], "free_field[0]", "left", &side, -1.0).unwrap();
        let m = test_material();
        let vs = (m.shear_modulus() / m.density).sqrt();
        assert_eq!(b.column.base[0], BaseDof::Absorbing { impedance: m.density * vs, input: Some(TimeFunction::Constant(0.2)) });
        assert_eq!(b.column.base[1], BaseDof::Prescribed(Prescription::Fixed));
        assert_eq!((b.elements.clone(), b.column.z.len()), (side.to_vec(), 4));
        // Dashpots ρV_p (normal, x) and ρV_s (along, z) per share of the side.
        let vp = m.p_wave_speed(Plane::Strain);
        assert!((b.dashpot[1][0] / b.dashpot[1][1] - vp / vs).abs() < 1e-12);
        // A side that is also an absorbing edge, or one element high, is refused.
        let side_edge = AbsorbingBoundary::lysmer(&model, "wall", side.to_vec(), 0, [None, None]).unwrap();
        assert!(FreeFieldBoundary::new(&model, &[], &[side_edge], "f", "left", &side, -1.0).is_err());
        assert!(FreeFieldBoundary::new(&model, &[], &[lysmer(&model, None)], "f", "bottom", &[0, 1], -1.0).unwrap_err().to_string().contains("one height"));
    }
}

//! The time-step pipeline: kick → drift → forces → kick (leapfrog in velocity-Verlet form,
//! symplectic for translations and rotations), with prescribed motion, gravity and damping.

use rayon::prelude::*;

use crate::boundary::{prescribed_velocity, AbsorbingBoundary, BoundaryCondition, Load};
use crate::error::{Error, Result};
use crate::free_field::FreeFieldBoundary;
use crate::geom::{add, dot, scale, sub, Vec2};
use crate::laws::{Dofs, Interaction, LineSet, LinkFailure};
use crate::model::{dof, FailureMode, Model};

/// Damping of the integrator (the laws carry their own dashpots).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Damping {
    /// Mass-proportional α (1/s): force −α m v (the paper's c ẋ with c = α m).
    pub mass_proportional: f64,
    /// Local non-viscous κ (0 ≤ κ < 1): force −κ |F| sign(v) per degree of freedom, for quasi-static stages.
    pub local: f64,
    /// Stiffness-proportional β (s): force −β K v (with α, Rayleigh damping C = αM + βK).
    pub stiffness_proportional: f64,
}

impl Damping {
    /// Rayleigh damping with the damping ratio `ratio` at the two frequencies f1, f2 (Hz):
    /// α = 2ζ ω1 ω2 / (ω1 + ω2), β = 2ζ / (ω1 + ω2).
    pub fn rayleigh(ratio: f64, f1: f64, f2: f64) -> Damping {
        let (w1, w2) = (2.0 * std::f64::consts::PI * f1, 2.0 * std::f64::consts::PI * f2);
        Damping { mass_proportional: 2.0 * ratio * w1 * w2 / (w1 + w2), local: 0.0, stiffness_proportional: 2.0 * ratio / (w1 + w2) }
    }

    /// The critical step of the damped scheme: (2/ω)(√(1+ξ²) − ξ) with ξ = βω/2.
    pub fn critical_step(&self, omega_max: f64) -> f64 {
        damped_critical_step(omega_max, self.stiffness_proportional * omega_max * omega_max)
    }
}

/// The critical step of central differences for a mode of frequency ω with damping rate c
/// (force −c m v): 4 / (√(4ω² + c²) + c), i.e. (2/ω)(√(1+ξ²) − ξ) with ξ = c/(2ω).
pub fn damped_critical_step(omega: f64, c: f64) -> f64 {
    4.0 / ((4.0 * omega * omega + c * c).sqrt() + c)
}

/// Damping that differs between elements (per region or material), replacing the uniform α and
/// β of [`Damping`]: C = diag(α) M + B^½ K B^½ with B = diag(β). The symmetric form keeps C
/// positive semi-definite where two regions with different β meet (diag(β) K would not be), and
/// is βK inside a region of uniform β.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct DampingField {
    pub alpha: Vec<f64>,
    pub sqrt_beta: Vec<f64>,
    /// The mass-proportional part acts on the velocity relative to the mean velocity of these
    /// elements (e.g. a rigid base), so rigid motion with the base is not damped; empty: absolute.
    pub relative_to: Vec<u32>,
}

impl DampingField {
    pub fn any_stiffness(&self) -> bool {
        self.sqrt_beta.iter().any(|&b| b > 0.0)
    }
}

/// Energy terms of the whole model (J per model depth).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Energy {
    pub kinetic: f64,
    /// −Σ m g·(x − X): zero in the reference configuration.
    pub gravity_potential: f64,
    pub elastic: f64,
    /// Work of the interaction forces not stored as elastic energy: dashpots, friction, springs
    /// released on separation (for undamped laws: the integrator's energy error).
    pub contact_dissipated: f64,
    /// Mass-proportional and local damping of the integrator.
    pub damping_dissipated: f64,
    /// The part of `contact_dissipated` the laws book as spent opening softening cracks.
    pub fracture_dissipated: f64,
    /// The part of `contact_dissipated` the laws book as plastic work and damage: bar steel and
    /// bond (plastic work), concrete crushing (damage).
    pub plastic_dissipated: f64,
    /// Work done on the model by prescribed motion, moving walls and absorbing-boundary input.
    pub boundary_work: f64,
    /// Energy that left through absorbing boundaries.
    pub radiated: f64,
}

impl Energy {
    /// Mechanical energy kinetic + potential + elastic.
    pub fn mechanical(&self) -> f64 {
        self.kinetic + self.gravity_potential + self.elastic
    }
    /// Mechanical + dissipated − input: constant in time when the books balance.
    pub fn balance(&self) -> f64 {
        self.mechanical() + self.contact_dissipated + self.damping_dissipated + self.radiated - self.boundary_work
    }
}

/// The critical time step from the assembled operator and from simpler estimates.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CriticalStep {
    /// √ of the largest eigenvalue of M⁻¹K by Lanczos iteration on the assembled operator (rad/s;
    /// the field keeps its historical name).
    pub omega_power: f64,
    /// max √(2k/m) over the laws' stiffest pairs and lightest elements, a bound before contacts form.
    pub omega_pair: f64,
    pub iterations: usize,
    /// Whether the Lanczos iteration met its tolerance before the cap (else ω_power is the largest
    /// Ritz value plus its residual bound, a safe side estimate, and the run warns).
    pub converged: bool,
    /// 2 / max(ω_power, ω_pair) (s), before the safety factor.
    pub dt_critical: f64,
    /// CFL estimate d_min / v_p (s).
    pub dt_cfl: f64,
}

const NO_BC: u16 = u16::MAX;

/// The velocity of a free dof after a half step `h` under `force`, with mass damping α and a
/// boundary dashpot c taken implicitly (stable for any α, c).
pub(crate) fn damped_velocity(old: f64, h: f64, m: f64, alpha: f64, dashpot: f64, force: f64) -> f64 {
    // The undamped dof (most of them) skips two divisions; the result is the same to the bit.
    let damp = 0.5 * h * (alpha + if dashpot == 0.0 { 0.0 } else { dashpot / m });
    if damp == 0.0 {
        return old + h * force / m;
    }
    (old * (1.0 - damp) + h * force / m) / (1.0 + damp)
}

/// Elements per parallel chunk of the kick; fixed so that the energy books do not depend on the
/// number of threads.
const KICK_CHUNK: usize = 1024;

#[derive(serde::Serialize, serde::Deserialize)]
pub struct Simulation {
    pub model: Model,
    #[serde(with = "crate::laws::saved")]
    pub laws: Vec<Box<dyn Interaction>>,
    pub conditions: Vec<BoundaryCondition>,
    pub absorbing: Vec<AbsorbingBoundary>,
    /// Lateral sides coupled to free-field columns.
    pub free_field: Vec<FreeFieldBoundary>,
    /// Applied forces on groups.
    pub loads: Vec<Load>,
    /// Pairs of elements whose dofs move together (tied side columns of a 1-D site response).
    pub ties: Vec<[u32; 2]>,
    /// Set with [`Self::set_gravity`] or [`Self::ramp_gravity`] so the energy books stay balanced.
    pub gravity: Vec2,
    /// [x_min, z_min, x_max, z_max]: an element outside stops the run (`domain_of`).
    pub domain: [f64; 4],
    /// A gravity ramp in progress: start time, duration, full gravity.
    gravity_ramp: Option<(f64, f64, Vec2)>,
    /// `false` holds off link breaking: failed links are not reported to the model.
    pub breakage: bool,
    /// Element positions when the current stage began (empty before the first), for the
    /// displacement within a stage, e.g. relative to the end of a gravity set-up.
    pub stage_start: Vec<Vec2>,
    pub damping: Damping,
    /// Per-element damping; when set it replaces `damping`'s α and β (κ stays).
    pub damping_field: Option<DampingField>,
    pub dt: f64,
    pub time: f64,
    pub step: u64,
    /// Internal forces and moments of the last evaluation (without gravity and damping).
    pub forces: Dofs,
    /// Per element and dof (x, z, rot): which condition prescribes it.
    bc_of: Vec<[u16; 3]>,
    damping_dissipated: f64,
    boundary_work: f64,
    radiated: f64,
    /// −β K v of the last evaluation, and the velocities it is computed from.
    viscous: Dofs,
    velocity_dofs: Dofs,
    /// Per element and dof (x, z): the absorbing dashpot c and its free-field drive c v_ff(t).
    absorb_c: Vec<[f64; 2]>,
    absorb_drive: Vec<[f64; 2]>,
    bc_values: Vec<(bool, f64)>,
    kick_sums: Vec<[f64; 4]>,
    /// Work of the interaction forces on the elements, as the integrator applies them.
    interaction_work: f64,
    /// Elastic energy at the first force evaluation.
    elastic_origin: Option<f64>,
    evaluated: bool,
    failures: Vec<LinkFailure>,
    /// Links broken so far, in tension and in shear.
    pub broken: [u64; 2],
}

impl Simulation {
    pub fn new(model: Model, laws: Vec<Box<dyn Interaction>>, conditions: Vec<BoundaryCondition>, gravity: Vec2, dt: f64) -> Result<Simulation> {
        let n = model.elements.len();
        if n == 0 {
            return Err(Error::input("elements", 0, "the model has no elements"));
        }
        if conditions.len() >= NO_BC as usize {
            return Err(Error::input("bc", conditions.len(), "too many boundary conditions"));
        }
        let domain = domain_of(&model);
        let mut sim = Simulation {
            model,
            laws,
            conditions,
            absorbing: Vec::new(),
            free_field: Vec::new(),
            loads: Vec::new(),
            ties: Vec::new(),
            domain,
            gravity,
            gravity_ramp: None,
            breakage: true,
            stage_start: Vec::new(),
            damping: Damping::default(),
            damping_field: None,
            dt,
            time: 0.0,
            step: 0,
            forces: Dofs::zeros(n),
            bc_of: vec![[NO_BC; 3]; n],
            damping_dissipated: 0.0,
            boundary_work: 0.0,
            radiated: 0.0,
            viscous: Dofs::zeros(n),
            velocity_dofs: Dofs::zeros(n),
            absorb_c: vec![[0.0; 2]; n],
            absorb_drive: vec![[0.0; 2]; n],
            bc_values: Vec::new(),
            kick_sums: Vec::new(),
            interaction_work: 0.0,
            elastic_origin: None,
            evaluated: false,
            failures: Vec::new(),
            broken: [0, 0],
        };
        sim.apply_conditions()?;
        Ok(sim)
    }

    /// Map every prescribed dof to its condition; a dof prescribed twice is an error.
    fn apply_conditions(&mut self) -> Result<()> {
        self.bc_of.fill([NO_BC; 3]);
        self.model.elements.prescribed.fill(0);
        for (c, bc) in self.conditions.iter().enumerate() {
            for &e in &bc.elements {
                let e = e as usize;
                for (d, bit) in [dof::X, dof::Z, dof::ROT].into_iter().enumerate() {
                    if bc.dofs & bit == 0 {
                        continue;
                    }
                    if self.bc_of[e][d] != NO_BC {
                        let other = &self.conditions[self.bc_of[e][d] as usize].group;
                        return Err(Error::input(
                            format!("bc[{c}].group"),
                            &bc.group,
                            format!("element {e} already has this dof prescribed by group {other}"),
                        ));
                    }
                    self.bc_of[e][d] = c as u16;
                    self.model.elements.prescribed[e] |= bit;
                }
            }
        }
        Ok(())
    }

    /// Replace the boundary conditions (between stages).
    pub fn set_conditions(&mut self, conditions: Vec<BoundaryCondition>) -> Result<()> {
        self.conditions = conditions;
        self.apply_conditions()
    }

    /// Install applied loads (replacing any before).
    pub fn set_loads(&mut self, loads: Vec<Load>) {
        // The drive of an element no longer loaded is reset by nothing else.
        for &i in self.loads.iter().flat_map(|l| &l.elements) {
            self.absorb_drive[i as usize] = [0.0; 2];
        }
        self.loads = loads;
    }

    pub fn set_absorbing(&mut self, boundaries: Vec<AbsorbingBoundary>) {
        self.absorbing = boundaries;
        self.sum_dashpots();
    }

    /// Install free-field sides (replacing any before).
    pub fn set_free_field(&mut self, boundaries: Vec<FreeFieldBoundary>) {
        self.free_field = boundaries;
        self.sum_dashpots();
    }

    /// Each element's dashpots from every absorbing edge and free-field side it is on.
    fn sum_dashpots(&mut self) {
        self.absorb_c.fill([0.0; 2]);
        let edges = self.absorbing.iter().map(|b| (&b.elements, &b.dashpot));
        for (elements, dashpot) in edges.chain(self.free_field.iter().map(|f| (&f.elements, &f.dashpot))) {
            for (&i, c) in elements.iter().zip(dashpot) {
                for d in 0..2 {
                    self.absorb_c[i as usize][d] += c[d];
                }
            }
        }
    }

    /// Tie pairs of elements so that they move together; an element may be in one tie only.
    pub fn set_ties(&mut self, ties: Vec<[u32; 2]>) -> Result<()> {
        let mut seen = vec![false; self.model.elements.len()];
        for (k, t) in ties.iter().enumerate() {
            for &i in t {
                if seen[i as usize] {
                    return Err(Error::input(format!("tie[{k}]"), i, "an element can be in one tie only"));
                }
                seen[i as usize] = true;
            }
        }
        self.ties = ties;
        Ok(())
    }

    /// Σ|F + B + m g| over free dofs divided by Σ max(|m g|, |F|, |B|), B the force of absorbing
    /// edges, free-field sides and applied loads: the unbalanced-force ratio that measures how
    /// close a quasi-static stage is to equilibrium. The scale is the largest force acting on each
    /// dof, so the ratio means the same with or without gravity (under loads alone, say).
    pub fn unbalanced_ratio(&self) -> f64 {
        let e = &self.model.elements;
        let (mut unbalanced, mut largest) = (0.0, 0.0);
        for i in 0..e.len() {
            for d in 0..2 {
                if self.bc_of[i][d] != NO_BC {
                    continue;
                }
                let (f, w) = (self.forces.translation[i][d], e.mass[i] * self.gravity[d]);
                let boundary = self.absorb_drive[i][d] - self.absorb_c[i][d] * e.velocity[i][d];
                unbalanced += (f + boundary + w).abs();
                largest += w.abs().max(f.abs()).max(boundary.abs());
            }
        }
        if largest > 0.0 {
            unbalanced / largest
        } else {
            0.0
        }
    }

    /// Switch walls on or off by name (between stages).
    pub fn set_active_walls(&mut self, active: &dyn Fn(&str) -> bool) {
        for w in &mut self.model.walls {
            w.active = active(&w.name);
        }
        for law in &mut self.laws {
            law.walls_changed();
        }
        self.evaluated = false;
    }

    /// Change gravity now. The potential −Σ m g·u jumps with g while nothing moves: that jump is
    /// work done on the model from outside, booked as boundary work.
    pub fn set_gravity(&mut self, g: Vec2) {
        let e = &self.model.elements;
        let change = sub(g, self.gravity);
        if change != [0.0, 0.0] {
            self.boundary_work -= (0..e.len()).map(|i| e.mass[i] * dot(change, e.displacement(i))).sum::<f64>();
        }
        self.gravity = g;
        self.gravity_ramp = None;
    }

    /// Grow gravity linearly from zero to `full` over `duration` seconds from now.
    pub fn ramp_gravity(&mut self, full: Vec2, duration: f64) {
        self.set_gravity([0.0, 0.0]);
        self.gravity_ramp = Some((self.time, duration, full));
    }

    fn evaluate(&mut self, dt: f64) {
        self.forces.fill_zero();
        for law in &mut self.laws {
            law.add_forces(&self.model, dt, &mut self.forces);
        }
        self.apply_failures();
        if self.elastic_origin.is_none() {
            self.elastic_origin = Some(self.laws.iter().map(|l| l.energy().elastic).sum());
        }
        Self::share_tied(&self.ties, &self.model.elements, &mut self.forces);
        self.viscous.fill_zero();
        // −B^½ K B^½ v, with B^½ = √β uniform or per element.
        let uniform = self.damping.stiffness_proportional.sqrt();
        let field = self.damping_field.as_ref().filter(|f| f.any_stiffness());
        if field.is_some() || uniform > 0.0 {
            let e = &self.model.elements;
            let root = |i: usize| field.map_or(uniform, |f| f.sqrt_beta[i]);
            for i in 0..e.len() {
                let b = root(i);
                self.velocity_dofs.translation[i] = scale(e.velocity[i], b);
                self.velocity_dofs.rotation[i] = b * e.angular_velocity[i];
            }
            for law in &self.laws {
                law.add_damping_product(&self.model, &self.velocity_dofs, &mut self.viscous);
            }
            for i in 0..e.len() {
                let b = root(i);
                self.viscous.translation[i] = scale(self.viscous.translation[i], -b);
                self.viscous.rotation[i] *= -b;
            }
            Self::share_tied(&self.ties, &self.model.elements, &mut self.viscous);
        }
        self.evaluated = true;
    }

    /// Tied elements share their total force in proportion to their masses (moments in proportion
    /// to their inertias), so that with equal velocities they keep equal accelerations.
    fn share_tied(ties: &[[u32; 2]], e: &crate::model::Elements, f: &mut Dofs) {
        for &[a, b] in ties {
            let (a, b) = (a as usize, b as usize);
            let total = add(f.translation[a], f.translation[b]);
            let sa = e.mass[a] / (e.mass[a] + e.mass[b]);
            f.translation[a] = scale(total, sa);
            f.translation[b] = scale(total, 1.0 - sa);
            let moment = f.rotation[a] + f.rotation[b];
            let ia = e.inertia[a] / (e.inertia[a] + e.inertia[b]);
            f.rotation[a] = moment * ia;
            f.rotation[b] = moment * (1.0 - ia);
        }
    }

    /// Fracture stage: laws report failed links, the model marks them broken, every law hears of
    /// it. The forces just computed stand for this step; broken links carry none from the next.
    fn apply_failures(&mut self) {
        self.failures.clear();
        if !self.breakage {
            return;
        }
        for law in &mut self.laws {
            law.failed_links(&self.model, &mut self.failures);
        }
        if self.failures.is_empty() {
            return;
        }
        let mut changed = false;
        for f in &self.failures {
            if self.model.links.break_link(f.link, f.mode, self.time) {
                self.broken[(f.mode == FailureMode::Shear) as usize] += 1;
                changed = true;
            }
        }
        if changed {
            for law in &mut self.laws {
                law.links_changed(&self.model);
            }
        }
    }

    /// Per-element fields of every law, for output.
    pub fn element_fields(&self) -> Vec<(String, Vec<f64>)> {
        let mut out = Vec::new();
        for law in &self.laws {
            law.element_fields(&mut out);
        }
        out
    }

    /// Half a velocity update over `h` ending at time `t`, the first (`half` = 0) or second of the step.
    fn kick(&mut self, h: f64, t: f64, half: usize) {
        self.bc_values.clear();
        for bc in &self.conditions {
            self.bc_values.push(bc.prescription.over_half_step(t, h));
        }
        // Free-field drive of absorbing boundaries at the middle of the half step, and of the
        // free-field sides over the half step; an element may be on several.
        let loaded = self.loads.iter().flat_map(|l| &l.elements);
        for &i in self.absorbing.iter().flat_map(|b| &b.elements).chain(self.free_field.iter().flat_map(|f| &f.elements)).chain(loaded) {
            self.absorb_drive[i as usize] = [0.0; 2];
        }
        for load in &self.loads {
            let f = load.function.at(t - 0.5 * h);
            for (&i, share) in load.elements.iter().zip(&load.share) {
                for d in 0..2 {
                    self.absorb_drive[i as usize][d] += load.force[d] * share * f;
                }
            }
        }
        for b in &self.absorbing {
            for (&i, c) in b.elements.iter().zip(&b.dashpot) {
                for d in 0..2 {
                    self.absorb_drive[i as usize][d] += b.input[d].as_ref().map_or(0.0, |f| c[d] * f.at(t - 0.5 * h));
                }
            }
        }
        for f in &self.free_field {
            for (k, &i) in f.elements.iter().enumerate() {
                let drive = f.drive(k, half);
                for d in 0..2 {
                    self.absorb_drive[i as usize][d] += drive[d];
                }
            }
        }
        let Damping { mass_proportional: uniform_alpha, local: kappa, .. } = self.damping;
        let field = self.damping_field.as_ref();
        let g = self.gravity;
        // The velocity the mass-proportional part is relative to (zero: absolute).
        let reference: [f64; 3] = field.filter(|f| !f.relative_to.is_empty()).map_or([0.0; 3], |f| {
            let e = &self.model.elements;
            let n = f.relative_to.len() as f64;
            f.relative_to.iter().fold([0.0; 3], |a, &i| {
                let i = i as usize;
                [a[0] + e.velocity[i][0] / n, a[1] + e.velocity[i][1] / n, a[2] + e.angular_velocity[i] / n]
            })
        });
        let e = &mut self.model.elements;
        let (mass, inertia) = (&e.mass, &e.inertia);
        let (forces, viscous, bc_of, bc_values) = (&self.forces, &self.viscous, &self.bc_of, &self.bc_values);
        let (absorb_c, absorb_drive) = (&self.absorb_c, &self.absorb_drive);
        // Per chunk of elements: damping, radiated, boundary and interaction work, summed in chunk
        // order afterwards so that the books are the same for any thread count.
        self.kick_sums.resize(e.len().div_ceil(KICK_CHUNK), [0.0; 4]);
        e.velocity
            .par_chunks_mut(KICK_CHUNK)
            .zip(e.angular_velocity.par_chunks_mut(KICK_CHUNK))
            .zip(self.kick_sums.par_iter_mut())
            .enumerate()
            .for_each(|(chunk, ((velocity, spin), sums))| {
                *sums = [0.0; 4];
                for (k, (vel, om)) in velocity.iter_mut().zip(spin.iter_mut()).enumerate() {
                    let i = chunk * KICK_CHUNK + k;
                    for d in 0..3 {
                        let (m, internal, weight, visc, v) = if d < 2 {
                            (mass[i], forces.translation[i][d], mass[i] * g[d], viscous.translation[i][d], &mut vel[d])
                        } else {
                            (inertia[i], forces.rotation[i], 0.0, viscous.rotation[i], &mut *om)
                        };
                        let force = internal + weight;
                        let old = *v;
                        let c = bc_of[i][d];
                        if c != NO_BC {
                            *v = prescribed_velocity(old, h, bc_values[c as usize]);
                            // Work of the reaction that enforces the motion.
                            let reaction = m * (*v - old) / h - force;
                            sums[2] += reaction * 0.5 * (old + *v) * h;
                            sums[3] += internal * 0.5 * (old + *v) * h;
                            continue;
                        }
                        let (dashpot, drive) = if d < 2 { (absorb_c[i][d], absorb_drive[i][d]) } else { (0.0, 0.0) };
                        // Of the whole out-of-balance force: a free-field side is held by its drive.
                        let local = -kappa * (force + drive).abs() * old.signum();
                        let alpha = field.map_or(uniform_alpha, |f| f.alpha[i]);
                        // −α m (v − v_ref): the implicit −α m v part and an explicit α m v_ref.
                        let pull = alpha * m * reference[d];
                        let new = damped_velocity(old, h, m, alpha, dashpot, force + local + visc + drive + pull);
                        let mean = 0.5 * (old + new);
                        sums[0] += (alpha * m * mean - pull - local - visc) * mean * h;
                        sums[1] += dashpot * mean * mean * h;
                        sums[2] += drive * mean * h;
                        sums[3] += internal * mean * h;
                        *v = new;
                    }
                }
            });
        for s in &self.kick_sums {
            self.damping_dissipated += s[0];
            self.radiated += s[1];
            self.boundary_work += s[2];
            self.interaction_work += s[3];
        }
    }

    /// One time step; stops with an error naming step, time and element if the motion blew up.
    pub fn step(&mut self) -> Result<()> {
        let dt = self.dt;
        if let Some((start, duration, full)) = self.gravity_ramp {
            let f = ((self.time - start) / duration).min(1.0);
            self.set_gravity(scale(full, f));
            self.gravity_ramp = (f < 1.0).then_some((start, duration, full));
        }
        if !self.evaluated {
            self.evaluate(0.0);
        }
        // The free-field columns do not feel the model: advance them over the whole step first.
        for f in &mut self.free_field {
            // The column is damped as the side it stands for.
            let damping = match (&self.damping_field, f.elements.first()) {
                (Some(field), Some(&i)) => Damping { mass_proportional: field.alpha[i as usize], stiffness_proportional: field.sqrt_beta[i as usize].powi(2), ..self.damping },
                _ => self.damping,
            };
            f.column.advance(dt, self.time, &damping, self.gravity);
        }
        self.kick(0.5 * dt, self.time + 0.5 * dt, 0);
        {
            let e = &mut self.model.elements;
            e.position.par_iter_mut().zip(&e.velocity).for_each(|(x, v)| *x = add(*x, scale(*v, dt)));
            e.rotation.par_iter_mut().zip(&e.angular_velocity).for_each(|(r, w)| *r += dt * w);
            for w in &mut self.model.walls {
                w.a = add(w.a, scale(w.velocity, dt));
                w.b = add(w.b, scale(w.velocity, dt));
            }
        }
        self.time += dt;
        self.step += 1;
        self.evaluate(dt);
        self.kick(0.5 * dt, self.time, 1);
        self.check_stability()
    }

    pub fn run(&mut self, steps: u64) -> Result<()> {
        for _ in 0..steps {
            self.step()?;
        }
        Ok(())
    }

    fn check_stability(&self) -> Result<()> {
        let e = &self.model.elements;
        let dt = self.dt;
        let [x0, z0, x1, z1] = self.domain;
        let outside = |p: Vec2| !(p[0] >= x0 && p[0] <= x1 && p[1] >= z0 && p[1] <= z1);
        let bad = |i: usize| {
            let (p, v) = (e.position[i], e.velocity[i]);
            let finite = p[0].is_finite() && p[1].is_finite() && v[0].is_finite() && v[1].is_finite() && e.angular_velocity[i].is_finite();
            !finite || (v[0] * v[0] + v[1] * v[1]) * dt * dt > e.radius[i] * e.radius[i] || outside(p)
        };
        // The first offending element, whatever the thread count; searched chunk by chunk, as a
        // search element by element pays for its early stop on every element.
        let chunks = e.len().div_ceil(KICK_CHUNK);
        let Some(i) = (0..chunks).into_par_iter().find_map_first(|c| (c * KICK_CHUNK..e.len().min((c + 1) * KICK_CHUNK)).find(|&i| bad(i))) else {
            return Ok(());
        };
        let v = e.velocity[i];
        let what = if !(v[0].is_finite() && v[1].is_finite() && e.position[i][0].is_finite() && e.position[i][1].is_finite() && e.angular_velocity[i].is_finite()) {
            "position or velocity is not finite".to_string()
        } else if (v[0] * v[0] + v[1] * v[1]) * dt * dt > e.radius[i] * e.radius[i] {
            let travel = (v[0] * v[0] + v[1] * v[1]).sqrt() * dt;
            format!("moved {travel:.3e} m in one step, more than its radius {:.3e} m", e.radius[i])
        } else {
            let p = e.position[i];
            format!("left the model's domain at ({:.4e}, {:.4e}) m: x in [{x0:.4e}, {x1:.4e}], z in [{z0:.4e}, {z1:.4e}] (the set-up's extent, walls included, grown by its size and at least 10 m on every side)", p[0], p[1])
        };
        Err(Error::Unstable { step: self.step, time: self.time, element: i, what })
    }

    /// Energy terms now.
    pub fn energy(&self) -> Energy {
        let e = &self.model.elements;
        let mut out = Energy {
            damping_dissipated: self.damping_dissipated,
            boundary_work: self.boundary_work,
            radiated: self.radiated,
            ..Default::default()
        };
        for i in 0..e.len() {
            let v = e.velocity[i];
            out.kinetic += 0.5 * e.mass[i] * (v[0] * v[0] + v[1] * v[1]) + 0.5 * e.inertia[i] * e.angular_velocity[i].powi(2);
            let u = e.displacement(i);
            out.gravity_potential -= e.mass[i] * (self.gravity[0] * u[0] + self.gravity[1] * u[1]);
        }
        let mut wall_work = 0.0;
        for law in &self.laws {
            let l = law.energy();
            out.elastic += l.elastic;
            wall_work += l.wall_work;
            out.fracture_dissipated += l.fracture;
            out.plastic_dissipated += l.plastic;
        }
        out.boundary_work += wall_work;
        // Energy put into the laws (by the elements and by moving walls) and not stored in them.
        out.contact_dissipated = -self.interaction_work + wall_work - (out.elastic - self.elastic_origin.unwrap_or(out.elastic));
        out
    }

    /// Lines (contacts, links) for output.
    pub fn lines(&self) -> LineSet {
        let mut set = LineSet::default();
        for law in &self.laws {
            law.lines(&mut set);
        }
        set
    }

    /// K v with K the stiffness of every law linearised about the current state (the operator of
    /// the critical step and of modal analysis).
    pub fn stiffness_product(&mut self, v: &Dofs) -> Dofs {
        if !self.evaluated {
            self.evaluate(0.0);
        }
        let mut y = Dofs::zeros(self.model.elements.len());
        for law in &self.laws {
            law.add_stiffness_product(&self.model, v, &mut y);
        }
        y
    }

    /// The largest eigenvalue of S K S, S = diag(s) per dof (zero for held dofs), K the stiffness
    /// (or, with `damping`, the part stiffness damping acts on), by Lanczos iteration:
    /// (λ, iterations, converged). Lanczos rather than plain power iteration because the spectra
    /// of packings cluster at the top, where the power method needs many thousand products.
    /// Unconverged after the cap, it returns the largest Ritz value plus its residual bound
    /// β_k |y_k|, so the step taken from it errs on the safe side.
    fn largest_eigenvalue(&self, s: &[[f64; 3]], damping: bool) -> (f64, usize, bool) {
        const CAP: usize = 3000;
        let n = s.len();
        // A fixed pseudo-random start so that the estimate is reproducible.
        let mut seed = 0x9E37_79B9_7F4A_7C15u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        let mut q = Dofs::zeros(n);
        for i in 0..n {
            q.translation[i] = [rnd() * s[i][0].signum(), rnd() * s[i][1].signum()];
            q.rotation[i] = rnd() * s[i][2].signum();
        }
        let norm = q.dot(&q).sqrt();
        if norm == 0.0 {
            return (0.0, 0, true);
        }
        q.scale(1.0 / norm);
        let (mut previous, mut w, mut v) = (Dofs::zeros(n), Dofs::zeros(n), Dofs::zeros(n));
        let (mut alpha, mut beta): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
        let mut theta = 0.0;
        for k in 1..=CAP {
            // w = S K S q
            for i in 0..n {
                v.translation[i] = [q.translation[i][0] * s[i][0], q.translation[i][1] * s[i][1]];
                v.rotation[i] = q.rotation[i] * s[i][2];
            }
            w.fill_zero();
            for law in &self.laws {
                if damping {
                    law.add_damping_product(&self.model, &v, &mut w);
                } else {
                    law.add_stiffness_product(&self.model, &v, &mut w);
                }
            }
            for i in 0..n {
                w.translation[i] = [w.translation[i][0] * s[i][0], w.translation[i][1] * s[i][1]];
                w.rotation[i] *= s[i][2];
            }
            let a = w.dot(&q);
            alpha.push(a);
            w.axpy(-a, &q);
            if let Some(&b) = beta.last() {
                w.axpy(-b, &previous);
            }
            let b = w.dot(&w).sqrt();
            // Every 10 steps (and at an invariant subspace or the cap): the largest Ritz value.
            let done = b <= 1e-14 * a.abs().max(f64::MIN_POSITIVE) || k == CAP || k == n * 3;
            if k % 10 == 0 || done {
                // The largest Ritz value and the last component of its vector.
                let (next, last) = match tridiagonal_eigen(&alpha, &beta) {
                    Some(ritz) => ritz.into_iter().map(|(value, _, last)| (value, last)).fold((f64::NEG_INFINITY, 1.0), |m, r| if r.0 > m.0 { r } else { m }),
                    None => (theta, 1.0),
                };
                let converged = k > 20 && (next - theta).abs() <= 1e-10 * next.abs();
                theta = next;
                if converged || b <= 1e-14 * a.abs().max(f64::MIN_POSITIVE) || k == n * 3 {
                    return (theta, k, true);
                }
                if k == CAP {
                    return (theta + b * last.abs(), k, false);
                }
            }
            beta.push(b);
            std::mem::swap(&mut previous, &mut q);
            std::mem::swap(&mut q, &mut w);
            q.scale(1.0 / b);
        }
        unreachable!("the loop returns at its cap")
    }

    /// The largest damping rate c_max (1/s) of the stiffness part of `field`: the largest
    /// eigenvalue of M^-½ B^½ K B^½ M^-½. The central-difference step with damping is stable for
    /// dt ≤ 4 / (√(4ω² + c²) + c) mode by mode, which with ω_max and c_max together bounds it.
    pub fn damping_rate(&mut self, field: &DampingField) -> f64 {
        if !self.evaluated {
            self.evaluate(0.0);
        }
        let e = &self.model.elements;
        let free = |i: usize, bit: u8| e.prescribed[i] & bit == 0;
        let s: Vec<[f64; 3]> = (0..e.len())
            .map(|i| {
                let b = field.sqrt_beta[i];
                let t = b / e.mass[i].sqrt();
                [if free(i, dof::X) { t } else { 0.0 }, if free(i, dof::Z) { t } else { 0.0 }, if free(i, dof::ROT) { b / e.inertia[i].sqrt() } else { 0.0 }]
            })
            .collect();
        self.largest_eigenvalue(&s, true).0.max(0.0)
    }

    /// Largest natural frequency of the assembled model by Lanczos iteration on M^-½ K M^-½
    /// (prescribed dofs held), and the critical step 2/ω_max.
    pub fn critical_step(&mut self) -> CriticalStep {
        if !self.evaluated {
            self.evaluate(0.0);
        }
        let e = &self.model.elements;
        let n = e.len();
        let free = |i: usize, bit: u8| e.prescribed[i] & bit == 0;
        let inv_sqrt_m: Vec<[f64; 3]> = (0..n)
            .map(|i| {
                let t = 1.0 / e.mass[i].sqrt();
                [
                    if free(i, dof::X) { t } else { 0.0 },
                    if free(i, dof::Z) { t } else { 0.0 },
                    if free(i, dof::ROT) { 1.0 / e.inertia[i].sqrt() } else { 0.0 },
                ]
            })
            .collect();
        let (lambda, iterations, met) = self.largest_eigenvalue(&inv_sqrt_m, false);
        let omega_power = lambda.max(0.0).sqrt();
        let omega_pair = self.laws.iter().map(|l| l.pair_frequency_squared(&self.model)).fold(0.0, f64::max).sqrt();
        let omega = omega_power.max(omega_pair);
        let d_min = 2.0 * e.radius.iter().cloned().fold(f64::INFINITY, f64::min);
        let vp = self.model.materials.iter().map(|m| m.p_wave_speed(self.model.plane)).fold(0.0, f64::max);
        CriticalStep {
            omega_power,
            omega_pair,
            iterations,
            converged: met || lambda == 0.0,
            dt_critical: if omega > 0.0 { 2.0 / omega } else { f64::INFINITY },
            dt_cfl: d_min / vp,
        }
    }
}

/// The domain an element may not leave: the bounding box of the elements and walls at set-up,
/// grown on every side by its larger side (at least 10 m). An element beyond it has escaped (a
/// blow-up, or debris thrown clear): the run stops and says where, rather than letting the
/// contact grid grow with it (LAMMPS' lost-atom check).
fn domain_of(model: &Model) -> [f64; 4] {
    let e = &model.elements;
    let points = e.position.iter().copied().chain(model.walls.iter().flat_map(|w| [w.a, w.b]));
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in points.filter(|p| p[0].is_finite() && p[1].is_finite()) {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let grow = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(10.0);
    [lo[0] - grow, lo[1] - grow, hi[0] + grow, hi[1] + grow]
}

/// Eigenvalues of the symmetric tridiagonal matrix with diagonal `diagonal` and off-diagonal `off`
/// (off[i] joins rows i and i + 1), each with the first and last components of its unit
/// eigenvector: implicit QL with shifts, carrying only those two rows of the eigenvector matrix
/// (all that a Lanczos analysis reads), so O(m²). `None` if an eigenvalue does not converge.
pub(crate) fn tridiagonal_eigen(diagonal: &[f64], off: &[f64]) -> Option<Vec<(f64, f64, f64)>> {
    let m = diagonal.len();
    let mut d = diagonal.to_vec();
    let mut e = off.to_vec();
    e.resize(m, 0.0);
    let (mut first, mut last) = (vec![0.0; m], vec![0.0; m]);
    first[0] = 1.0;
    last[m - 1] = 1.0;
    for l in 0..m {
        let mut converged = false;
        for _ in 0..100 {
            // The first negligible off-diagonal at or below l splits the matrix there.
            let mut k = l;
            while k + 1 < m && e[k].abs() > f64::EPSILON * (d[k].abs() + d[k + 1].abs()) {
                k += 1;
            }
            if k == l {
                converged = true;
                break;
            }
            // Shift from the leading 2 × 2 block's eigenvalue nearer d[l].
            let mut g = (d[l + 1] - d[l]) / (2.0 * e[l]);
            let mut r = g.hypot(1.0);
            g = d[k] - d[l] + e[l] / (g + r.copysign(g));
            let (mut s, mut c, mut p) = (1.0, 1.0, 0.0);
            let mut split = false;
            for i in (l..k).rev() {
                let (f, b) = (s * e[i], c * e[i]);
                r = f.hypot(g);
                e[i + 1] = r;
                if r == 0.0 {
                    d[i + 1] -= p;
                    e[k] = 0.0;
                    split = true;
                    break;
                }
                s = f / r;
                c = g / r;
                g = d[i + 1] - p;
                r = (d[i] - g) * s + 2.0 * c * b;
                p = s * r;
                d[i + 1] = g + p;
                g = c * r - b;
                for z in [&mut first, &mut last] {
                    let f = z[i + 1];
                    z[i + 1] = s * z[i] + c * f;
                    z[i] = c * z[i] - s * f;
                }
            }
            if !split {
                d[l] -= p;
                e[l] = g;
                e[k] = 0.0;
            }
        }
        if !converged {
            return None;
        }
    }
    Some((0..m).map(|i| (d[i], first[i], last[i])).collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::boundary::{AbsorbingBoundary, Prescription, TimeFunction};
    use crate::geom::Wall;
    use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
    use crate::material::test_material;

    fn discs(centres: &[Vec2], r: f64) -> Model {
        let mut m = Model::new(vec![test_material()]);
        for &c in centres {
            m.elements.push(c, r, std::f64::consts::PI * r * r, 0, 0, 2000.0, 1.0);
        }
        m
    }

    fn springs(m: &Model, kn: f64) -> Vec<Box<dyn Interaction>> {
        vec![Box::new(ElementSprings::new(m, ElementSpringParams { normal_stiffness: Some(kn), shear_ratio: 0.0, skin: 0.01 }))]
    }

    #[test]
    fn tridiagonal_eigen_matches_the_second_difference_matrix() {
        // tridiag(−1, 2, −1) of size m: λ_j = 2 − 2 cos θ_j, θ_j = jπ/(m+1), unit eigenvector
        // √(2/(m+1)) sin(k θ_j), k = 1..m.
        let m = 40;
        let mut ritz = super::tridiagonal_eigen(&vec![2.0; m], &vec![-1.0; m - 1]).unwrap();
        ritz.sort_by(|a, b| a.0.total_cmp(&b.0));
        let norm = (2.0 / (m as f64 + 1.0)).sqrt();
        for (j, (value, first, last)) in ritz.into_iter().enumerate() {
            let theta = (j + 1) as f64 * std::f64::consts::PI / (m as f64 + 1.0);
            assert!((value - (2.0 - 2.0 * theta.cos())).abs() < 1e-13, "{j}: {value}");
            assert!((first.abs() - norm * theta.sin()).abs() < 1e-12, "{j}: first {first}");
            assert!((last.abs() - norm * (m as f64 * theta).sin().abs()).abs() < 1e-12, "{j}: last {last}");
        }
    }
    #[test]
    fn an_element_leaving_the_domain_stops_the_run_and_says_where() {
        let model = discs(&[[0.0, 0.0], [0.2, 0.0]], 0.1);
        let laws = springs(&model, 1e3);
        let mut sim = Simulation::new(model, laws, vec![], [0.0, 0.0], 1e-4).unwrap();
        // The domain: the discs' extent (0.2 m) grown by 10 m.
        assert_eq!(sim.domain, [-10.0, -10.0, 10.2, 10.0]);
        sim.model.elements.position[1] = [10.19, 0.0];
        sim.model.elements.velocity[1] = [50.0, 0.0];
        let err = sim.run(100).unwrap_err().to_string();
        assert!(err.contains("element 1") && err.contains("left the model's domain"), "{err}");
        assert!(sim.step < 10, "stopped at step {}", sim.step);
    }

    #[test]
    fn critical_step_of_a_long_chain_converges() {
        // 1,500 touching discs between held ends: ω_max = 2√(k/m) sin(nπ/2(n+1)). The top of this
        // spectrum is so clustered that plain power iteration stops at its cap far from converged.
        let n = 1500;
        let centres: Vec<Vec2> = (0..n + 2).map(|i| [2.0 * 0.05 * i as f64 * 0.999, 0.0]).collect();
        let model = discs(&centres, 0.05);
        let m = model.elements.mass[0];
        let ends = BoundaryCondition { group: "ends".into(), elements: vec![0, (n + 1) as u32], dofs: dof::X | dof::Z | dof::ROT, prescription: Prescription::Fixed };
        let laws = springs(&model, 1e6);
        let mut sim = Simulation::new(model, laws, vec![ends], [0.0, 0.0], 1e-6).unwrap();
        let c = sim.critical_step();
        let exact = 2.0 * (1e6 / m).sqrt() * (n as f64 * std::f64::consts::PI / (2.0 * (n as f64 + 1.0))).sin();
        assert!(c.converged && c.iterations < 3000, "{} iterations", c.iterations);
        assert!((c.omega_power - exact).abs() < 1e-6 * exact, "{} vs {exact}", c.omega_power);
    }

    #[test]
    fn absorbing_dashpot_decays_velocity_exponentially_and_follows_its_drive() {
        let model = discs(&[[0.0, 0.0]], 0.1);
        let mass = model.elements.mass[0];
        let mut sim = Simulation::new(model, vec![], vec![], [0.0, 0.0], 1e-6).unwrap();
        let quiet = AbsorbingBoundary::lysmer(&sim.model, "base", vec![0], 1, [None, None]).unwrap();
        let c = quiet.dashpot[0][1];
        sim.set_absorbing(vec![quiet]);
        sim.model.elements.velocity[0] = [0.0, 1.0];
        let tau = mass / c;
        let steps = (tau / sim.dt) as u64;
        sim.run(steps).unwrap();
        let exact = (-(steps as f64) * sim.dt / tau).exp();
        assert!((sim.model.elements.velocity[0][1] - exact).abs() < 1e-6, "{} vs {exact}", sim.model.elements.velocity[0][1]);
        // All kinetic energy that went missing left through the dashpot.
        let e = sim.energy();
        assert!((e.kinetic + e.radiated - 0.5 * mass).abs() < 1e-9 * mass);
        // Driven by a free-field velocity, the element ends up moving with it.
        let drive = AbsorbingBoundary::lysmer(&sim.model, "base", vec![0], 1, [Some(TimeFunction::Constant(0.3)), None]).unwrap();
        sim.set_absorbing(vec![drive]);
        sim.run(40 * (mass / c / sim.dt) as u64).unwrap();
        assert!((sim.model.elements.velocity[0][0] - 0.3).abs() < 1e-6);
    }

    /// A disc resting on a floor under gravity rings at ω = √(k/m) about its static overlap.
    fn ringing_disc(damping: Damping) -> (f64, f64) {
        let (r, kn) = (0.05, 1e6);
        let mut model = discs(&[[0.0, r]], r);
        model.walls.push(Wall { name: "floor".into(), a: [-1.0, 0.0], b: [1.0, 0.0], material: 0, velocity: [0.0; 2], active: true });
        let m = model.elements.mass[0];
        let omega = (kn / m).sqrt();
        model.elements.position[0][1] = r - m * 9.81 / kn - 1e-4;
        let laws = springs(&model, kn);
        let mut sim = Simulation::new(model, laws, vec![], [0.0, -9.81], 2e-3 / omega).unwrap();
        sim.damping = damping;
        let rest = r - m * 9.81 / kn;
        // Successive peaks of the downward excursion give the logarithmic decrement.
        let (mut peaks, mut prev, mut prev2) = (vec![], 0.0, 0.0);
        for _ in 0..(12.0 * std::f64::consts::PI / omega / sim.dt) as usize {
            sim.step().unwrap();
            let x = rest - sim.model.elements.position[0][1];
            if prev > prev2 && prev > x && prev > 0.0 {
                peaks.push(prev);
            }
            (prev2, prev) = (prev, x);
        }
        let n = peaks.len() - 1;
        let delta = (peaks[0] / peaks[n]).ln() / n as f64;
        (delta / (4.0 * std::f64::consts::PI * std::f64::consts::PI + delta * delta).sqrt(), omega)
    }

    #[test]
    fn rayleigh_damping_gives_its_damping_ratio() {
        let (_, omega) = ringing_disc(Damping::default());
        let f = omega / (2.0 * std::f64::consts::PI);
        // ζ(ω) = α/2ω + βω/2 equals the target at both frequencies; at f itself when f1 < f < f2 it is lower.
        for (f1, f2) in [(0.5 * f, 2.0 * f), (f, 3.0 * f)] {
            let d = Damping::rayleigh(0.05, f1, f2);
            let expected = d.mass_proportional / (2.0 * omega) + d.stiffness_proportional * omega / 2.0;
            let (zeta, _) = ringing_disc(d);
            assert!((zeta - expected).abs() < 0.02 * expected, "ζ = {zeta}, expected {expected}");
        }
        let (zeta0, _) = ringing_disc(Damping::default());
        assert!(zeta0.abs() < 1e-4, "undamped ringing decays: ζ = {zeta0}");
    }

    #[test]
    fn a_load_accelerates_its_free_dofs_by_force_over_mass_and_its_work_is_input() {
        // Two far-apart discs, one held in z: a 10 N load ramped in over 0.5 s.
        let m = discs(&[[0.0, 0.0], [5.0, 0.0]], 0.1);
        let mass = m.elements.mass[0];
        let laws = springs(&m, 1e6);
        let held = BoundaryCondition { group: "b".into(), elements: vec![1], dofs: dof::Z, prescription: crate::boundary::Prescription::Fixed };
        let mut sim = Simulation::new(m, laws, vec![held], [0.0, 0.0], 1e-3).unwrap();
        let ramp = TimeFunction::Table { time: vec![0.0, 0.5], value: vec![0.0, 1.0] };
        let load = Load::new(&sim.model, "load[0]", "both", vec![0, 1], [10.0, 10.0], ramp).unwrap();
        assert_eq!(load.share, vec![0.5, 0.5]);
        sim.set_loads(vec![load]);
        sim.run(1000).unwrap();
        // v(1 s) = ∫ F(t)/m dt = (5 N / m)(0.25 + 0.5) s on the free dofs; the held dof stays.
        let v = 5.0 / mass * 0.75;
        let e = &sim.model.elements;
        assert!((e.velocity[0][0] - v).abs() < 1e-3 * v && (e.velocity[0][1] - v).abs() < 1e-3 * v, "{:?} vs {v}", e.velocity[0]);
        assert!((e.velocity[1][0] - v).abs() < 1e-3 * v && e.velocity[1][1] == 0.0);
        // All the kinetic energy came in as the load's work.
        let en = sim.energy();
        assert!((en.boundary_work - en.kinetic).abs() < 1e-6 * en.kinetic, "{en:?}");
        let bad = Load::new(&sim.model, "load[1]", "none", vec![], [1.0, 0.0], TimeFunction::Constant(1.0)).unwrap_err().to_string();
        assert!(bad.starts_with("load[1].group"), "{bad}");
        // Loads taken away push no more.
        sim.set_loads(Vec::new());
        let before = sim.model.elements.velocity[0];
        sim.run(100).unwrap();
        assert_eq!(sim.model.elements.velocity[0], before);
    }

    #[test]
    fn tied_elements_move_together() {
        let (r, kn) = (0.05, 1e6);
        let mut model = discs(&[[0.0, r], [1.0, 0.5]], r);
        model.walls.push(Wall { name: "floor".into(), a: [-0.5, 0.0], b: [0.5, 0.0], material: 0, velocity: [0.0; 2], active: true });
        let laws = springs(&model, kn);
        let mut sim = Simulation::new(model, laws, vec![], [0.0, -9.81], 1e-5).unwrap();
        sim.set_ties(vec![[0, 1]]).unwrap();
        sim.run(2000).unwrap();
        let (u0, u1) = (sim.model.elements.displacement(0), sim.model.elements.displacement(1));
        assert!((u0[1] - u1[1]).abs() < 1e-12 && u0[1] < 0.0);
        // The floor carries both: after settling the pair is held up, not in free fall.
        assert!(u0[1] > -0.5 * 9.81 * sim.time * sim.time * 0.5);
        assert!(sim.set_ties(vec![[0, 1], [1, 0]]).is_err());
    }
}

//! Verification of the pore-spring law (Meguro–Hakuno EDEM).

use super::{relative, result, Case, CaseResult};
use crate::boundary::{BoundaryCondition, Prescription, TimeFunction};
use crate::error::Result;
use crate::geom::{add, dot, norm, perp, scale, sub};
use crate::laws::element_springs::{ElementSpringParams, ElementSprings};
use crate::laws::pore_springs::{hex_constants, PoreSpringParams, PoreSprings};
use crate::laws::Breakage;
use crate::laws::{Dofs, Interaction};
use crate::material::{Material, Plane};
use crate::model::{dof, Links, Model};
use crate::packing::{self, Lattice, Polygon};
use crate::simulation::Simulation;
use crate::statics;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "pore.two_disc", run: two_disc },
        Case { id: "pore.rigid_rotation", run: rigid_rotation },
        Case { id: "pore.hex_constants", run: hex_constants_case },
        Case { id: "pore.bar_wave", run: bar_wave },
        Case { id: "pore.brazilian", run: brazilian },
    ]
}

pub(crate) fn material(e: f64, nu: f64, rho: f64) -> Material {
    Material {
        name: "rock".into(),
        youngs_modulus: e,
        poisson_ratio: nu,
        density: rho,
        friction_angle: 30.0,
        cohesion: 2e6,
        tensile_strength: 1e6,
        damping_ratio: 0.0,
        crushing: None,
    }
}

pub(crate) fn pore(model: &Model, c1: f64, c2: f64, breakage: Breakage) -> PoreSprings {
    let n = model.materials.len();
    PoreSprings::new(model, PoreSpringParams { c1: vec![c1; n], c2: vec![c2; n], breakage, regions: None })
}

/// A model of one material from discs and their tributary areas (unit depth).
pub(crate) fn disc_model(m: Material, discs: &[packing::Disc], areas: &[f64]) -> Model {
    let rho = m.density;
    let mut model = Model::new(vec![m]);
    for (d, a) in discs.iter().zip(areas) {
        model.elements.push([d.x, d.z], d.r, *a, 0, 0, rho, 1.0);
    }
    model
}

/// A hexagonal block of `nx` discs per row and `nz` rows of radius r, masses from the power cells,
/// links between touching discs.
pub(crate) fn hex_block(m: Material, nx: usize, nz: usize, r: f64) -> Model {
    let width = 2.0 * r * nx as f64;
    let height = 2.0 * r + 3f64.sqrt() * r * (nz - 1) as f64;
    let domain = Polygon::rectangle(0.0, 0.0, width, height);
    let discs = packing::lattice(&domain, Lattice::Hexagonal, r).expect("lattice");
    let areas = packing::tributary_areas(&domain, &discs);
    let mut model = disc_model(m, &discs, &areas);
    model.links = Links::build(&model.elements, 0.01);
    model
}

/// Paper eq. 8: disc 1 fixed, disc 2 moved by Δu along x; Δp = c1 E Δu cos θ, Δq = c2 G Δu sin θ.
fn two_disc() -> Result<CaseResult> {
    let (c1, c2) = (0.8, 0.4);
    let mat = material(2e10, 0.2, 2400.0);
    let (e, g) = (mat.youngs_modulus, mat.shear_modulus());
    let (mut theta, mut p_meas, mut q_meas, mut force_error) = (vec![], vec![], vec![], vec![]);
    let mut worst: f64 = 0.0;
    let du = 1.0;
    for deg in 0..=90 {
        let th = (deg as f64).to_radians();
        let (r1, r2) = (0.3, 0.2);
        let mut model = Model::new(vec![mat.clone()]);
        model.elements.push([0.0, 0.0], r1, 0.1, 0, 0, 2400.0, 1.0);
        model.elements.push([(r1 + r2) * th.cos(), (r1 + r2) * th.sin()], r2, 0.1, 0, 0, 2400.0, 1.0);
        model.links = Links::from_pairs(&model.elements, vec![[0, 1]]);
        let mut law = pore(&model, c1, c2, Breakage::None);
        law.add_forces(&model, 0.0, &mut Dofs::zeros(2));
        let v = Dofs { translation: vec![[0.0; 2], [du, 0.0]], rotation: vec![0.0; 2] };
        let mut kv = Dofs::zeros(2);
        law.add_stiffness_product(&model, &v, &mut kv);
        let n = [th.cos(), th.sin()];
        // Spring force on disc 2 resisting the move: normal p along n, shear q along −t.
        let (p, q) = (dot(kv.translation[1], n), -dot(kv.translation[1], perp(n)));
        let (p_ref, q_ref) = (c1 * e * du * th.cos(), c2 * g * du * th.sin());
        worst = worst.max((p - p_ref).abs() / (c1 * e * du)).max((q - q_ref).abs() / (c2 * g * du));
        // The finite-displacement forces converge to eq. 8 as Δu → 0 (geometric terms O(Δu/L)).
        let small = 1e-7 * (r1 + r2);
        model.elements.position[1][0] += small;
        let mut f = Dofs::zeros(2);
        law.add_forces(&model, 0.0, &mut f);
        let (pf, qf) = (-dot(f.translation[1], n) / small, dot(f.translation[1], perp(n)) / small);
        force_error.push(((pf - p_ref).abs() / (c1 * e)).max((qf - q_ref).abs() / (c2 * g)));
        theta.push(deg as f64);
        p_meas.push(p / (c1 * e * du));
        q_meas.push(q / (c2 * g * du));
    }
    Ok(result(
        "pore.two_disc",
        "largest error of the pore-spring pair stiffness against paper eq. 8 (Δp = c1 E Δu cos θ, Δq = c2 G Δu sin θ), relative to c1 E Δu and c2 G Δu, θ = 0…90°",
        "Meguro–Hakuno pore springs, seed paper eq. 8",
        0.0,
        worst,
        worst,
        1e-12,
        vec![("theta".into(), theta), ("p_over_c1E".into(), p_meas), ("q_over_c2G".into(), q_meas), ("force_error_du_1e-7".into(), force_error)],
    ))
}

/// Set every element of `model` to the rigid rotation by `angle` about `centre` of its reference.
fn rotate_rigidly(model: &mut Model, centre: [f64; 2], angle: f64) {
    let (c, s) = (angle.cos(), angle.sin());
    let e = &mut model.elements;
    for i in 0..e.len() {
        let x = sub(e.reference[i], centre);
        e.position[i] = [centre[0] + c * x[0] - s * x[1], centre[1] + s * x[0] + c * x[1]];
        e.rotation[i] = angle;
    }
}

/// An intact hexagonal block turned rigidly by 0…90°: no force, no crack.
fn rigid_rotation() -> Result<CaseResult> {
    let r = 0.05;
    let mut model = hex_block(material(2e10, 0.2, 2400.0), 12, 12, r);
    let centre = [0.6, 0.5];
    let mut laws: Vec<Box<dyn Interaction>> = vec![
        Box::new(ElementSprings::new(&model, ElementSpringParams { normal_stiffness: None, shear_ratio: 0.25, skin: 0.5 * r })),
        Box::new(pore(&model, 0.8, 0.4, Breakage::Brittle)),
    ];
    // Working force: a link at a strain of 1e-3.
    let working = 0.8 * 2e10 * 1e-3 * 2.0 * r;
    let (mut angles, mut largest, mut broken) = (vec![], vec![], 0usize);
    let mut worst: f64 = 0.0;
    for step in 0..=90 {
        let angle = (step as f64).to_radians();
        rotate_rigidly(&mut model, centre, angle);
        let mut f = Dofs::zeros(model.elements.len());
        let mut failed = Vec::new();
        for law in laws.iter_mut() {
            law.add_forces(&model, 0.0, &mut f);
            law.failed_links(&model, &mut failed);
        }
        broken += failed.len();
        let big = f.translation.iter().map(|v| v[0].hypot(v[1])).chain(f.rotation.iter().map(|m| m.abs() / r)).fold(0.0, f64::max);
        worst = worst.max(big / working);
        angles.push(step as f64);
        largest.push(big / working);
    }
    let error = if broken > 0 { f64::INFINITY } else { worst };
    Ok(result(
        "pore.rigid_rotation",
        "largest element force (and moment / r) over a rigid rotation of an intact 144-element block by 0…90°, relative to the force of a link at 1e-3 strain (any broken link fails the case)",
        "objectivity: a rigid motion stores no strain",
        0.0,
        worst,
        error,
        1e-9,
        vec![("angle".into(), angles), ("force_ratio".into(), largest), ("broken".into(), vec![broken as f64])],
    ))
}

/// The homogeneous strain ε_xx, ε_zz fitted to the displacements of the elements inside `window`.
fn fit_strain(model: &Model, u: &Dofs, window: [f64; 4]) -> (f64, f64) {
    let e = &model.elements;
    // Least squares u = a + b x + c z per component, solved by the 3×3 normal equations.
    let (mut m, mut rx, mut rz) = ([[0.0; 3]; 3], [0.0; 3], [0.0; 3]);
    for i in 0..e.len() {
        let p = e.reference[i];
        if p[0] < window[0] || p[0] > window[2] || p[1] < window[1] || p[1] > window[3] {
            continue;
        }
        let row = [1.0, p[0], p[1]];
        for a in 0..3 {
            for b in 0..3 {
                m[a][b] += row[a] * row[b];
            }
            rx[a] += row[a] * u.translation[i][0];
            rz[a] += row[a] * u.translation[i][1];
        }
    }
    let solve3 = |m: [[f64; 3]; 3], r: [f64; 3]| {
        let det = |m: [[f64; 3]; 3]| {
            m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
        };
        let d = det(m);
        let mut out = [0.0; 3];
        for (k, o) in out.iter_mut().enumerate() {
            let mut mk = m;
            for a in 0..3 {
                mk[a][k] = r[a];
            }
            *o = det(mk) / d;
        }
        out
    };
    (solve3(m, rx)[1], solve3(m, rz)[2])
}

/// Uniaxial tension of a hexagonal block by CG statics: E and ν (2-D) from the interior strain.
pub(crate) fn uniaxial_hex(c1: f64, c2: f64, mat: &Material) -> (f64, f64, f64) {
    let (nx, nz, r) = (48, 28, 0.05);
    let mut model = hex_block(mat.clone(), nx, nz, r);
    let e = &model.elements;
    let n = e.len();
    let row_height = 3f64.sqrt() * r;
    let rows: Vec<usize> = (0..n).map(|i| ((e.reference[i][1] - r) / row_height).round() as usize).collect();
    let (mut first, mut last) = (vec![usize::MAX; nz], vec![usize::MAX; nz]);
    for i in 0..n {
        let row = rows[i];
        if first[row] == usize::MAX || e.reference[i][0] < e.reference[first[row]][0] {
            first[row] = i;
        }
        if last[row] == usize::MAX || e.reference[i][0] > e.reference[last[row]][0] {
            last[row] = i;
        }
    }
    let traction = 1e6;
    let mut load = Dofs::zeros(n);
    for &i in &last {
        load.translation[i][0] = traction * row_height;
    }
    for &i in &first {
        model.elements.prescribed[i] |= dof::X;
    }
    model.elements.prescribed[first[nz / 2]] |= dof::Z;
    let mut law = pore(&model, c1, c2, Breakage::None);
    law.add_forces(&model, 0.0, &mut Dofs::zeros(n));
    let laws: Vec<Box<dyn Interaction>> = vec![Box::new(law)];
    let sol = statics::solve(&model, &laws, &load, 1e-11, 20000);
    let (w, h) = (2.0 * r * nx as f64, row_height * nz as f64);
    let window = [0.3 * w, 0.2 * h, 0.7 * w, 0.8 * h];
    let (exx, ezz) = fit_strain(&model, &sol.displacement, window);
    // Interior stress from the link forces (Love–Weber), so that no surface layer enters.
    let mut law = pore(&model, c1, c2, Breakage::None);
    for i in 0..n {
        model.elements.position[i] = add(model.elements.reference[i], sol.displacement.translation[i]);
        model.elements.rotation[i] = sol.displacement.rotation[i];
    }
    law.add_forces(&model, 0.0, &mut Dofs::zeros(n));
    let (normal, shear) = law.link_forces();
    let e = &model.elements;
    let inside = |i: usize| {
        let p = e.reference[i];
        p[0] >= window[0] && p[0] <= window[2] && p[1] >= window[1] && p[1] <= window[3]
    };
    let (mut sxx, mut count) = (0.0, 0usize);
    for (k, &[i, j]) in model.links.pairs.iter().enumerate() {
        let (i, j) = (i as usize, j as usize);
        let d = sub(e.position[j], e.position[i]);
        let rho = norm(d);
        let (nv, t) = (scale(d, 1.0 / rho), perp(scale(d, 1.0 / rho)));
        let f_on_i = add(scale(nv, normal[k]), scale(t, shear[k] * model.links.length[k] / rho));
        let share = 0.5 * (inside(i) as u8 + inside(j) as u8) as f64;
        sxx += share * f_on_i[0] * d[0];
    }
    for i in 0..n {
        count += inside(i) as usize;
    }
    let sigma = sxx / (count as f64 * 2.0 * 3f64.sqrt() * r * r);
    (sigma / exx, -ezz / exx, sol.residual)
}

fn hex_constants_case() -> Result<CaseResult> {
    let mat = material(2e10, 0.2, 2400.0);
    let c1 = 1.0;
    let ratio = mat.youngs_modulus / mat.shear_modulus();
    let (mut kappas, mut e2d, mut nu2d, mut e_ref, mut nu_ref) = (vec![], vec![], vec![], vec![], vec![]);
    let mut worst: f64 = 0.0;
    for kappa in [0.0, 0.25, 0.6, 1.0] {
        let c2 = kappa * c1 * ratio;
        let (e_meas, nu_meas, _) = uniaxial_hex(c1, c2, &mat);
        // The 2-D constants are the plane-stress ones; plane strain follows from them.
        let closed = hex_constants(c1, c2, &mat, Plane::Stress);
        let strain = hex_constants(c1, c2, &mat, Plane::Strain);
        let (nu_strain, e_strain) = (nu_meas / (1.0 + nu_meas), e_meas * (1.0 - (nu_meas / (1.0 + nu_meas)).powi(2)));
        worst = worst
            .max(relative(e_meas, closed.youngs_modulus))
            .max(relative(e_strain, strain.youngs_modulus))
            .max((nu_meas - closed.poisson_ratio).abs())
            .max((nu_strain - strain.poisson_ratio).abs());
        kappas.push(kappa);
        e2d.push(e_meas / mat.youngs_modulus);
        nu2d.push(nu_meas);
        e_ref.push(closed.youngs_modulus / mat.youngs_modulus);
        nu_ref.push(closed.poisson_ratio);
    }
    let c2_over_c1: Vec<f64> = kappas.iter().map(|k| k * ratio).collect();
    Ok(result(
        "pore.hex_constants",
        "uniaxial tension of a 48×28 hexagonal block (1328 elements): worst of |E/E_closed − 1| and |ν − ν_closed| over k_t/k_n ∈ {0, 0.25, 0.6, 1}, plane stress and plane strain",
        "closed form of the hexagonal pore-spring lattice (docs/theory.md)",
        0.0,
        worst,
        worst,
        0.01,
        vec![
            ("kappa".into(), kappas),
            ("c2_over_c1".into(), c2_over_c1),
            ("E_over_Em".into(), e2d),
            ("nu_stress".into(), nu2d),
            ("E_closed_over_Em".into(), e_ref),
            ("nu_closed_stress".into(), nu_ref),
            ("G_over_E".into(), vec![1.0 / ratio]),
        ],
    ))
}

/// A one-row bar of linked discs, a smooth velocity pulse at one end: speed between two stations.
fn bar_wave() -> Result<CaseResult> {
    let (n, r, c1) = (500usize, 0.05, 0.8);
    let mat = material(2e10, 0.2, 2400.0);
    let mut model = Model::new(vec![mat.clone()]);
    let area = 4.0 * r * r;
    for k in 0..n {
        model.elements.push([2.0 * r * k as f64, 0.0], r, area, 0, 0, mat.density, 1.0);
    }
    model.links = Links::build(&model.elements, 0.01);
    let kn = c1 * mat.youngs_modulus;
    let m = model.elements.mass[0];
    let d = 2.0 * r;
    let lattice = d * (kn / m).sqrt();
    // Pulse of 80 spacings: kd ≈ 0.08, dispersion of the group speed far below 1 %.
    let duration = 80.0 * d / lattice;
    let samples = 64;
    let time: Vec<f64> = (0..=samples).map(|k| duration * k as f64 / samples as f64).collect();
    let value: Vec<f64> = time.iter().map(|t| 1e-3 * (std::f64::consts::PI * t / duration).sin().powi(2)).collect();
    let law: Vec<Box<dyn Interaction>> = vec![Box::new(pore(&model, c1, 0.4, Breakage::None))];
    let drive = BoundaryCondition { group: "end".into(), elements: vec![0], dofs: dof::X, prescription: Prescription::Velocity(TimeFunction::Table { time, value }) };
    let mut sim = Simulation::new(model, law, vec![drive], [0.0, 0.0], 1.0)?;
    let crit = sim.critical_step();
    sim.dt = 0.2 * crit.dt_critical;
    let stations = [150usize, 400];
    let mut history: Vec<Vec<f64>> = vec![Vec::new(); 2];
    let mut times = Vec::new();
    let end = (duration + 420.0 * d / lattice) / sim.dt;
    for _ in 0..end as u64 {
        sim.step()?;
        times.push(sim.time);
        for (h, &s) in history.iter_mut().zip(&stations) {
            h.push(sim.model.elements.velocity[s][0]);
        }
    }
    // Peak time by a parabola through the three samples around the maximum.
    let peak = |v: &[f64]| {
        let k = (1..v.len() - 1).max_by(|&a, &b| v[a].total_cmp(&v[b])).unwrap();
        let (a, b, c) = (v[k - 1], v[k], v[k + 1]);
        times[k] + 0.5 * (a - c) / (a - 2.0 * b + c) * sim.dt
    };
    let (t1, t2) = (peak(&history[0]), peak(&history[1]));
    let speed = (stations[1] - stations[0]) as f64 * d / (t2 - t1);
    Ok(result(
        "pore.bar_wave",
        "speed (m/s) of a smooth P pulse between elements 150 and 400 of a 500-element one-row bar of pore springs",
        "lattice long-wave speed d √(k_n / m), k_n = c1 E l",
        lattice,
        speed,
        relative(speed, lattice),
        0.01,
        vec![
            ("time".into(), times),
            ("v_station1".into(), history[0].clone()),
            ("v_station2".into(), history[1].clone()),
            ("stations_x".into(), stations.iter().map(|&s| s as f64 * d).collect()),
            ("continuum_sqrt_E_over_rho".into(), vec![(mat.youngs_modulus / mat.density).sqrt()]),
        ],
    ))
}

/// What a Brazilian split test measured.
pub(crate) struct Split {
    /// The peak load on the top cap.
    pub peak: f64,
    /// The load when the first link broke in tension, and when.
    pub initiation: f64,
    pub initiation_time: f64,
    /// Where the law writes a stress field: the mean σ_xx of the elements within 1.5 r of the
    /// centre over 2P/(πDl), at the last sample before the first break.
    pub centre_factor: Option<f64>,
    /// Distance from the centre of the first tension crack (the mean of the links that broke first).
    pub initiation_distance: f64,
    /// Share of the tension cracks within |x| < R/2 about the loaded diameter.
    pub central: f64,
    /// Links broken in tension and in shear.
    pub broken: [u64; 2],
    pub elements: usize,
    /// The disc's radius and depth.
    pub radius: f64,
    pub depth: f64,
    pub energy: crate::simulation::Energy,
    pub series: Vec<(String, Vec<f64>)>,
}

impl Split {
    /// The macroscopic tensile strength 2 P_peak / (π D l).
    pub fn strength(&self) -> f64 {
        2.0 * self.peak / (std::f64::consts::PI * 2.0 * self.radius * self.depth)
    }
}

/// Brazilian disc: a hexagonal packing (element radius r) of a disc of radius `radius` of one
/// material between two loading caps closing at `speed` each, the interactions from `laws`,
/// run for at most `duration` (stopped once the load has fallen below a third of its peak after
/// the split). The caps are the top and bottom two rows within ±0.15 R of the vertical diameter
/// (a ~ 17° arc), held in `cap_dofs` (rough caps: x, z and rotation; frictionless: z).
pub(crate) fn brazilian_split(mat: Material, radius: f64, r: f64, cap_dofs: u8, laws: &dyn Fn(&Model) -> Vec<Box<dyn Interaction>>, damping: crate::simulation::Damping, speed: f64, duration: f64) -> Result<Split> {
    let sides = 96;
    let circle = Polygon {
        vertices: (0..sides).map(|k| {
            let a = std::f64::consts::TAU * k as f64 / sides as f64;
            [radius * a.cos(), radius * a.sin()]
        }).collect(), holes: Vec::new(),
    };
    let discs = packing::lattice(&circle, Lattice::Hexagonal, r).expect("lattice");
    let areas = packing::tributary_areas(&circle, &discs);
    let mut model = disc_model(mat, &discs, &areas);
    // The lattice is not centred: take the disc's centre as the mean of the element centres.
    let n = model.elements.len();
    let centre = model.elements.reference.iter().fold([0.0; 2], |c, p| add(c, scale(*p, 1.0 / n as f64)));
    model.links = Links::build(&model.elements, 0.01);
    let top_z = model.elements.reference.iter().map(|p| p[1]).fold(f64::MIN, f64::max);
    let bottom_z = model.elements.reference.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
    let cap = |z0: f64| -> Vec<u32> {
        (0..n as u32)
            .filter(|&i| {
                let p = model.elements.reference[i as usize];
                (p[1] - z0).abs() < 2.0 * r && (p[0] - centre[0]).abs() < 0.15 * radius
            })
            .collect()
    };
    let (top, bottom) = (cap(top_z), cap(bottom_z));
    let bc = |g: &str, elements: Vec<u32>, v: f64| BoundaryCondition {
        group: g.into(),
        elements,
        dofs: cap_dofs,
        prescription: Prescription::Velocity(TimeFunction::Constant(v)),
    };
    let laws = laws(&model);
    let mut sim = Simulation::new(model, laws, vec![bc("top", top.clone(), -speed), bc("bottom", bottom, speed)], [0.0, 0.0], 1.0)?;
    let crit = sim.critical_step();
    sim.dt = 0.5 * crit.dt_critical;
    sim.damping = damping;
    let (mut displacement, mut load, mut cracks) = (vec![], vec![], vec![]);
    let (mut peak, mut initiation_time) = (0.0f64, f64::NAN);
    let (mut initiation, mut centre_factor, mut centre_stress) = (None, None, vec![]);
    let near_centre: Vec<usize> = (0..n).filter(|&i| norm(sub(sim.model.elements.reference[i], centre)) < 1.5 * r).collect();
    let steps = (duration / sim.dt) as u64;
    for step in 0..steps {
        sim.step()?;
        let force: f64 = top.iter().map(|&i| sim.forces.translation[i as usize][1]).sum();
        peak = peak.max(force);
        if initiation.is_none() && sim.broken[0] > 0 {
            (initiation, initiation_time) = (Some(force), sim.time);
            centre_factor = centre_stress.last().zip(load.last()).map(|(s, p): (&f64, &f64)| s * std::f64::consts::PI * radius * sim.model.depth / p);
        }
        if step % 10 == 0 {
            displacement.push(2.0 * speed * sim.time);
            load.push(force);
            cracks.push((sim.broken[0] + sim.broken[1]) as f64);
            if let Some((_, s)) = sim.element_fields().into_iter().find(|(name, _)| name == "stress_xx") {
                centre_stress.push(near_centre.iter().map(|&i| s[i]).sum::<f64>() / near_centre.len() as f64);
            }
        }
        // Stop well after the split: the load has fallen below a third of its peak.
        if peak > 0.0 && force < 0.3 * peak && sim.broken[0] > 20 {
            break;
        }
    }
    let links = &sim.model.links;
    let e = &sim.model.elements;
    let (mut bx, mut bz, mut mode, mut when) = (vec![], vec![], vec![], vec![]);
    for (k, &[i, j]) in links.pairs.iter().enumerate() {
        if links.state[k] == crate::model::LinkState::Broken {
            let mid = scale(add(e.reference[i as usize], e.reference[j as usize]), 0.5);
            bx.push(mid[0] - centre[0]);
            bz.push(mid[1] - centre[1]);
            mode.push(links.failure_mode[k] as f64);
            when.push(links.failure_time[k]);
        }
    }
    let tension: Vec<usize> = (0..bx.len()).filter(|&k| mode[k] == 1.0).collect();
    let first = tension.iter().map(|&k| when[k]).fold(f64::INFINITY, f64::min);
    let firsts: Vec<usize> = tension.iter().copied().filter(|&k| when[k] == first).collect();
    let initiation_distance = firsts.iter().map(|&k| bx[k].hypot(bz[k])).sum::<f64>() / firsts.len().max(1) as f64;
    let central = tension.iter().filter(|&&k| bx[k].abs() < 0.5 * radius).count() as f64 / tension.len().max(1) as f64;
    let mut series: Vec<(String, Vec<f64>)> = vec![
        ("displacement".into(), displacement),
        ("load".into(), load),
        ("cracks".into(), cracks),
        ("crack_x".into(), bx),
        ("crack_z".into(), bz),
        ("crack_mode".into(), mode),
        ("crack_time".into(), when),
        ("central_share".into(), vec![central]),
        ("element_x".into(), e.reference.iter().map(|p| p[0] - centre[0]).collect()),
        ("element_z".into(), e.reference.iter().map(|p| p[1] - centre[1]).collect()),
        ("radius".into(), vec![r]),
    ];
    if !centre_stress.is_empty() {
        series.push(("centre_stress_xx".into(), centre_stress));
    }
    Ok(Split { peak, initiation: initiation.unwrap_or(f64::NAN), initiation_time, centre_factor, initiation_distance, central, broken: sim.broken, elements: n, radius, depth: sim.model.depth, energy: sim.energy(), series })
}

/// Brazilian disc of brittle pore springs.
fn brazilian() -> Result<CaseResult> {
    let (radius, r) = (0.25, 0.01);
    let mat = material(2e10, 0.2, 2400.0);
    let laws = |model: &Model| -> Vec<Box<dyn Interaction>> {
        vec![
            Box::new(ElementSprings::new(model, ElementSpringParams { normal_stiffness: None, shear_ratio: 0.25, skin: 0.5 * r })),
            Box::new(pore(model, 0.8, 0.38, Breakage::Brittle)),
        ]
    };
    // Mass-proportional damping of about 10 % in the disc's lowest modes (ω ≈ c/R) keeps the
    // loading quasi-static.
    let damping = crate::simulation::Damping { mass_proportional: 0.2 * (mat.youngs_modulus / mat.density).sqrt() / radius, ..Default::default() };
    let split = brazilian_split(mat.clone(), radius, r, dof::X | dof::Z | dof::ROT, &laws, damping, 0.02, 4e-3)?;
    let central = split.central;
    Ok(result(
        "pore.brazilian",
        &format!("macroscopic tensile strength 2P/(πD) of a brittle Brazilian disc (R = 0.25 m, {} elements) over the link tensile strength σ_t (reported; the case checks that the disc splits along the loaded diameter: ≥ 75 % of the tension cracks within |x| < R/2; error = shortfall of that share)", split.elements),
        "split test: σ_t,macro = 2 P_peak / (π D l)",
        mat.tensile_strength,
        split.strength(),
        if central >= 0.75 { 0.0 } else { 0.75 - central },
        0.0,
        split.series,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use super::super::check;

    /// A link that broke leaves the pair exactly as if it had never been linked: same motion, bit for bit.
    #[test]
    fn a_broken_pair_behaves_like_a_pair_never_linked() {
        let r = 0.05;
        let base = hex_block(material(2e10, 0.2, 2400.0), 5, 5, r);
        let cut = 7;
        let mut broken = base.clone();
        broken.links.break_link(cut, crate::model::FailureMode::Tension, 0.0);
        let mut never = base.clone();
        let pairs: Vec<[u32; 2]> = base.links.pairs.iter().enumerate().filter(|(k, _)| *k != cut).map(|(_, p)| *p).collect();
        never.links = Links::from_pairs(&never.elements, pairs);
        let run = |model: Model| {
            let laws: Vec<Box<dyn Interaction>> = vec![
                Box::new(ElementSprings::new(&model, ElementSpringParams { normal_stiffness: None, shear_ratio: 0.25, skin: 0.5 * r })),
                Box::new(pore(&model, 0.8, 0.4, Breakage::None)),
            ];
            let mut sim = Simulation::new(model, laws, vec![], [0.0, -9.81], 2e-7).unwrap();
            for (i, v) in sim.model.elements.velocity.iter_mut().enumerate() {
                *v = [0.3 * ((i * 7) % 5) as f64 - 0.6, 0.2 * ((i * 3) % 4) as f64 - 0.3];
            }
            sim.run(3000).unwrap();
            (sim.model.elements.position.clone(), sim.model.elements.rotation.clone())
        };
        let (a, b) = (run(broken), run(never));
        assert_eq!(a, b);
        // And the link mattered: with it intact the motion differs.
        assert_ne!(run(base).0, a.0);
    }


    #[test]
    fn pore_two_disc() {
        check("pore.two_disc");
    }
    #[test]
    fn pore_rigid_rotation() {
        check("pore.rigid_rotation");
    }
    #[test]
    fn pore_hex_constants() {
        check("pore.hex_constants");
    }
    #[test]
    fn pore_brazilian() {
        check("pore.brazilian");
    }
    #[test]
    fn pore_bar_wave() {
        check("pore.bar_wave");
    }
}

//! Reinforced concrete (DESIGN §3.4a): a bar pulled out of concrete against the closed form of
//! its bond law, and a cantilever column pushed over against a fibre analysis of its section with
//! the same concrete and steel laws.

use std::sync::OnceLock;

use super::section::{Section, SectionPoint, SteelLayer};
use super::{relative, result, Case, CaseResult};
use crate::case::CaseFile;
use crate::error::{Error, Result};
use crate::laws::embedded_bars::BondLaw;
use crate::material::Crushing;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "rc.bond_pullout", run: bond_pullout },
        Case { id: "rc.column_pushover", run: column_pushover },
        Case { id: "rc.column_pushover_axial", run: column_pushover_axial },
        Case { id: "rc.column_yield_stiffness", run: column_yield_stiffness },
    ]
}

/// ∫₀^s τ ds of the envelope (Simpson's rule, 4000 intervals: the kink at s0 costs < 1e-6).
fn bond_work(law: &BondLaw, s: f64) -> f64 {
    let n = 4000;
    let h = s / n as f64;
    let sum: f64 = (0..=n).map(|k| law.envelope(k as f64 * h) * if k == 0 || k == n { 1.0 } else if k % 2 == 1 { 4.0 } else { 2.0 }).sum();
    sum * h / 3.0
}

/// Load at the loaded end of a long elastic bar in rigid concrete at loaded-end slip s:
/// E A s'' = p τ(s), p = 4A/d, so ½ E A s'² = p ∫₀^s τ and P = √(2 E A p ∫₀^s τ ds).
pub fn pullout_load(law: &BondLaw, young: f64, area: f64, diameter: f64, slip: f64) -> f64 {
    (2.0 * young * area * 4.0 * area / diameter * bond_work(law, slip)).sqrt()
}

const PULLOUT_CASE: &str = r#"
title = "bond pull-out"
[model]
plane = "stress"
depth = 0.1
gravity = [0, 0]
[[material]]
name = "concrete"
E = 3e10
nu = 0.2
rho = 2400
compressive_strength = 30e6
[[region]]
name = "block"
material = "concrete"
packing = "hexagonal"
radius = 0.01
rectangle = [0, 0, 1.2, 0.1]
[links]
gap_tolerance = 0.01
[laws.elastic_wave]
[[bars]]
name = "bar"
region = "block"
axis = [[0.0, 0.05], [1.2, 0.05]]
depth = 0.06
cover = 0.02
longitudinal = { area = 1.570795e-4, diameter = 0.02 }
[laws.bars]
yield_stress = 1e10
rupture_strain = 0.2
[[bc]]
group = "block"
kind = "fixed"
[[bc]]
group = "bar.start"
kind = "velocity"
dofs = ["x", "z"]
table = { time = [0, 0.005, 0.1], value = [0, -0.02, -0.02] }
[time]
safety = 0.5
[[stage]]
name = "pull"
duration = 0.08
local_damping = 0.2
"#;

/// rc.bond_pullout: load–slip of the loaded end against the closed form, up to 1.5 mm of slip
/// (past the bond's peak): the largest error over the curve, relative to the peak load.
fn bond_pullout() -> Result<CaseResult> {
    // Two bars 10 mm either side of the axis, each of half the area: together one bar of area A
    // and perimeter 4A/d, pulled at both start nodes.
    let mut p = CaseFile::from_toml(PULLOUT_CASE)?.prepare()?;
    let sim = &mut p.sim;
    sim.damping = p.stages[0].damping;
    let loaded: Vec<usize> = sim.model.groups.get("bar.start").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let node = loaded[0];
    let law = BondLaw::model_code_2010(30e6);
    let (young, area, diameter) = (2e11, 3.14159e-4, 0.02);
    let start = sim.model.elements.reference[node];
    let (mut slips, mut loads, mut closed) = (Vec::new(), Vec::new(), Vec::new());
    let steps = p.stages[0].steps;
    let chunk = (steps / 200).max(1);
    let mut done = 0;
    while done < steps {
        sim.run(chunk)?;
        done += chunk;
        let slip = start[0] - sim.model.elements.position[node][0];
        // The loaded nodes are held: the interaction force on them is the pull, P.
        let load: f64 = loaded.iter().map(|&i| sim.forces.translation[i][0]).sum();
        if slip > 0.0 && slip <= 1.5e-3 {
            slips.push(slip * 1e3);
            loads.push(load / 1e3);
            closed.push(pullout_load(&law, young, area, diameter, slip) / 1e3);
        }
    }
    let peak = closed.iter().cloned().fold(0.0, f64::max);
    let error = loads.iter().zip(&closed).map(|(m, c)| (m - c).abs()).fold(0.0, f64::max) / peak;
    let at_peak = loads.iter().cloned().fold(0.0, f64::max);
    Ok(result(
        "rc.bond_pullout",
        "largest |P − P_closed| over the load–slip curve to 1.5 mm, relative to the closed form's peak",
        "P = √(2 E_s A_s (4 A_s/d_b) ∫₀^s τ(s) ds): long elastic bar in rigid concrete, fib MC2010 bond (pull-out, good bond, f_c = 30 MPa)",
        peak,
        at_peak,
        error,
        0.03,
        vec![("slip_mm".into(), slips), ("load_kN".into(), loads), ("closed_form_kN".into(), closed)],
    ))
}

/// The column of issue 11: L = 3 m, 0.5 × 0.5 m, f_c = 30 MPa, 4 bars of 20 mm (1.25e-3 m²) per
/// face at 50 mm cover, 10 mm stirrup legs (2 × 78.5 mm²) every 100 mm, pushed at the top.
const HEIGHT: f64 = 3.0;
const WIDTH: f64 = 0.5;
const COVER: f64 = 0.05;
const BAR_AREA: f64 = 1.25e-3;
const E_C: f64 = 2.5e10;
const F_C: f64 = 30e6;
const F_T: f64 = 3e6;
const G_F: f64 = 100.0;
const E_S: f64 = 2e11;
const F_Y: f64 = 4e8;
const HARDENING: f64 = 0.01;
/// Rows of elements across the section.
const ROWS: usize = 8;
/// Top displacement of the push (2 % drift).
const PUSH: f64 = 0.06;

/// N = 0.1 f_c A_g (N, compression).
const AXIAL: f64 = 0.1 * F_C * WIDTH * WIDTH;

/// The column as a case file; with `axial` > 0 that load is eased in over 0.08 s and held before
/// the push starts at 0.1 s.
fn column_case(rows: usize, axial: f64) -> String {
    let r = WIDTH / (2.0 * rows as f64);
    let start = if axial > 0.0 { 0.1 } else { 0.0 };
    format!(
        r#"
title = "RC cantilever column pushover"
[model]
plane = "stress"
depth = {WIDTH}
gravity = [0, 0]
[[material]]
name = "concrete"
E = {E_C}
nu = 0.2
rho = 2400
tensile_strength = {F_T}
cohesion = 6e6
friction_angle = 35
compressive_strength = {F_C}
[[region]]
name = "column"
material = "concrete"
packing = "hexagonal"
radius = {r}
rectangle = [0, 0, {WIDTH}, {HEIGHT}]
[links]
gap_tolerance = 0.01
[laws.element_springs]
linked_pairs = "skip"
[laws.elastic_wave]
breakage = "softening"
fracture_energy = {G_F}
[[bars]]
name = "bars"
region = "column"
axis = [[{half}, 0], [{half}, {HEIGHT}]]
depth = {WIDTH}
cover = {COVER}
longitudinal = {{ area = {BAR_AREA}, diameter = 0.02 }}
transverse = {{ area = 1.57e-4, diameter = 0.01, spacing = 0.1 }}
[laws.bars]
yield_stress = {F_Y}
hardening = {HARDENING}
rupture_strain = 0.1
[[group]]
name = "base"
region = "column"
box = [-1, -1, 1.5, {base}]
[[group]]
name = "top"
region = "column"
box = [-1, {top}, 1.5, 10]
[[bc]]
group = "base"
kind = "fixed"
[[bc]]
group = "bars.start"
kind = "fixed"
[[bc]]
group = "top"
kind = "velocity"
dofs = ["x"]
table = {{ time = [0, {start}, {ramp}, 20], value = [0, 0, {speed}, {speed}] }}
[[load]]
group = "top"
force = [0, {load}]
table = {{ time = [0, 0.08], value = [0, 1] }}
[time]
safety = 0.5
[[stage]]
name = "push"
duration = {duration}
local_damping = 0.3
"#,
        half = 0.5 * WIDTH,
        base = 1.01 * r,
        top = r + ((HEIGHT - 2.0 * r) / (3f64.sqrt() * r)).floor() * 3f64.sqrt() * r - 0.5 * r,
        speed = PUSH / 0.8,
        ramp = start + 0.05,
        load = -axial,
        duration = start + 0.8 + 0.025,
    )
}

/// Load–displacement of the pushover and the first yield of a longitudinal bar.
struct Pushover {
    top: Vec<f64>,
    load: Vec<f64>,
    first_yield: Option<(f64, f64)>,
    elements: usize,
    steps: u64,
}

fn pushover(rows: usize, axial: f64) -> Result<Pushover> {
    let mut p = CaseFile::from_toml(&column_case(rows, axial))?.prepare()?;
    let sim = &mut p.sim;
    sim.damping = p.stages[0].damping;
    let base: Vec<usize> = sim.model.groups.get("base").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let anchors: Vec<usize> = sim.model.groups.get("bars.start").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let top: Vec<usize> = sim.model.groups.get("top").unwrap_or(&[]).iter().map(|&i| i as usize).collect();
    let steps = p.stages[0].steps;
    let chunk = (steps / 400).max(1);
    let (mut disp, mut load, mut first_yield) = (Vec::new(), Vec::new(), None);
    let mut done = 0;
    while done < steps {
        sim.run(chunk)?;
        done += chunk;
        let e = &sim.model.elements;
        let u = top.iter().map(|&i| e.position[i][0] - e.reference[i][0]).sum::<f64>() / top.len() as f64;
        // Base shear: the column drags its held base elements and bar anchors along the push.
        let shear = base.iter().chain(&anchors).map(|&i| sim.forces.translation[i][0]).sum::<f64>();
        disp.push(u);
        // The base moment over L: the lateral load and the axial load's P-Δ.
        load.push(shear + axial * u / HEIGHT);
        if first_yield.is_none() {
            let bars = sim.laws.iter().find_map(|l| l.embedded_bars()).ok_or_else(|| Error::Io("the column has no bars".into()))?;
            if bars.segment_strains().iter().any(|&s| s >= F_Y / E_S) {
                first_yield = Some((u, shear));
            }
        }
    }
    Ok(Pushover { top: disp, load, first_yield, elements: sim.model.elements.len(), steps })
}

fn column_run() -> &'static std::result::Result<Pushover, String> {
    static RUN: OnceLock<std::result::Result<Pushover, String>> = OnceLock::new();
    RUN.get_or_init(|| pushover(ROWS, 0.0).map_err(|e| e.to_string()))
}

/// The section of the column with the model's laws: concrete by `Crushing` (band: the element
/// size) and linear tension softening with G_f, steel bilinear with the same hardening.
fn section_reference(rows: usize, axial: f64) -> (SectionPoint, Option<SectionPoint>) {
    let r = WIDTH / (2.0 * rows as f64);
    let band = (2.0 * r * 3f64.sqrt() * r).sqrt();
    let crushing = Crushing { strength: F_C, peak_strain: 2e-3, fracture_energy: crate::case::default_crushing_energy(F_C), residual: 0.1 };
    let concrete = move |eps: f64| {
        if eps < 0.0 {
            -crushing.envelope(E_C, band, -eps)
        } else {
            let (crack, ultimate) = (F_T / E_C, F_T / E_C + 2.0 * G_F / (F_T * band));
            if eps <= crack {
                E_C * eps
            } else {
                (F_T * (ultimate - eps) / (ultimate - crack)).max(0.0)
            }
        }
    };
    let steel = |eps: f64| {
        let ey = F_Y / E_S;
        if eps.abs() <= ey {
            E_S * eps
        } else {
            eps.signum() * (F_Y + HARDENING * E_S * (eps.abs() - ey))
        }
    };
    let z = 0.5 * WIDTH - COVER;
    let section = Section { width: WIDTH, depth: WIDTH, fibres: 400, steel: vec![SteelLayer { z, area: BAR_AREA }, SteelLayer { z: -z, area: BAR_AREA }], concrete: &concrete, steel_law: &steel };
    // The nominal strength: the moment when the extreme compression fibre reaches 0.0035.
    let curve = section.moment_curvature(-axial, &(1..=2000).map(|k| k as f64 * 1e-4).collect::<Vec<_>>());
    let nominal = curve.iter().copied().find(|p| p.top_strain <= -3.5e-3).unwrap_or(*curve.last().expect("a moment–curvature curve"));
    (nominal, section.first_yield(-axial, F_Y / E_S, 0.05, 2000))
}

/// The peak of M_base/L = V + N u/L of a pushover to 2 % drift against M_n/L.
fn column_strength(id: &'static str, run: &Pushover, axial: f64) -> Result<CaseResult> {
    let (nominal, _) = section_reference(ROWS, axial);
    let reference = nominal.moment / HEIGHT;
    let peak = run.load.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    Ok(result(
        id,
        &format!("peak base moment over L (N), V + N·u/L, of the cantilever to 2 % drift at N = {:.0} kN, {ROWS} rows, {} elements and bar nodes, {} steps", axial / 1e3, run.elements, run.steps),
        "M_n/L, M_n from a fibre analysis of the section with the same concrete (crushing, G_f) and steel laws at an extreme fibre strain of 0.0035",
        reference,
        peak,
        relative(peak, reference),
        0.15,
        vec![("top_mm".into(), run.top.iter().map(|u| u * 1e3).collect()), ("load_kN".into(), run.load.iter().map(|f| f / 1e3).collect())],
    ))
}

/// rc.column_pushover: N = 0.
fn column_pushover() -> Result<CaseResult> {
    let run = column_run().as_ref().map_err(|e| Error::Io(e.clone()))?;
    column_strength("rc.column_pushover", run, 0.0)
}

/// rc.column_pushover_axial: N = 0.1 f_c A_g.
fn column_pushover_axial() -> Result<CaseResult> {
    column_strength("rc.column_pushover_axial", &pushover(ROWS, AXIAL)?, AXIAL)
}

/// rc.column_yield_stiffness: secant stiffness to the first yield of a bar against the cracked
/// section, K = 3 (M_y/φ_y)/L³.
fn column_yield_stiffness() -> Result<CaseResult> {
    let run = column_run().as_ref().map_err(|e| Error::Io(e.clone()))?;
    let (_, yield_point) = section_reference(ROWS, 0.0);
    let y = yield_point.ok_or_else(|| Error::Io("the section never yields".into()))?;
    let reference = 3.0 * (y.moment / y.curvature) / HEIGHT.powi(3);
    let measured = match run.first_yield {
        Some((u, f)) if u > 0.0 => f / u,
        _ => 0.0,
    };
    Ok(result(
        "rc.column_yield_stiffness",
        "secant stiffness (N/m) of the cantilever to the first yield of a bar",
        "3 E I_cr / L³ with E I_cr = M_y/φ_y at first yield of the fibre section",
        reference,
        measured,
        relative(measured, reference),
        0.30,
        vec![],
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pullout_closed_form_has_the_energy_integral_of_the_envelope() {
        // On the power branch from 0 (ignoring the short secant start) ∫τ = τ_max s1/(1+α) (s/s1)^(1+α).
        let law = BondLaw::model_code_2010(30e6);
        let s = 0.8e-3;
        let exact = law.tau_max * law.s1 / 1.4 * (s / law.s1).powf(1.4);
        assert!(relative(bond_work(&law, s), exact) < 2e-3, "{} vs {exact}", bond_work(&law, s));
    }

    #[test]
    fn rc_bond_pullout() {
        super::super::check("rc.bond_pullout");
    }
}

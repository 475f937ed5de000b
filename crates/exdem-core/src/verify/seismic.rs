//! Verification of the seismic set-up: a 1-D soil column on a rigid base (resonance and transfer
//! function against the closed-form damped solution), an absorbing base, and the gravity stage.
//! The models are built through the case interface (JSON), as a user would build them.

use std::f64::consts::PI;

use serde_json::{json, Value};

use super::{relative, result, Case, CaseResult};
use crate::case::{CaseFile, Prepared};
use crate::error::Result;

pub fn cases() -> Vec<Case> {
    vec![
        Case { id: "seismic.column_f1", run: column_f1 },
        Case { id: "seismic.column_transfer", run: column_transfer },
        Case { id: "seismic.absorbing_base", run: absorbing_base },
        Case { id: "seismic.gravity", run: gravity },
        Case { id: "seismic.hysteretic_damping", run: hysteretic_damping },
    ]
}

pub(super) const H: f64 = 20.0;
pub(super) const VS: f64 = 200.0;
const NU: f64 = 0.3;
const RHO: f64 = 1800.0;
/// Rows above the base row and elements per row. The side columns are tied, but their stars are
/// one-sided and soften the strip near its edges: measured first period error 6.8 % with 4
/// elements per row, 3 % with 8, 1.2 % with 16 and 0.3 % with 32.
const ROWS: usize = 46;
const PER_ROW: usize = 32;

fn column(extra: Value) -> Value {
    strip(ROWS, PER_ROW, extra)
}

/// A hexagonal strip whose base row sits at z = 0 and whose cells reach z = H: `rows` rows h apart
/// above the base row with (rows + ½) h = H, so the elastic layer between the base row and the
/// free surface is H thick; `per_row` elements a row, tied sides. Returns the case document
/// (`extra` replaces top-level keys); groups `base` (bottom row), `top` (top row), `left`, `right`.
pub(super) fn strip(rows: usize, per_row: usize, extra: Value) -> Value {
    let h = H / (rows as f64 + 0.5);
    let r = h / 3f64.sqrt();
    let (mut x, mut z, mut rad) = (vec![], vec![], vec![]);
    let (mut base, mut top, mut left, mut right) = (vec![], vec![], vec![], vec![]);
    for row in 0..=rows {
        for k in 0..per_row {
            let i = x.len();
            x.push(if row % 2 == 0 { r + 2.0 * r * k as f64 } else { 2.0 * r + 2.0 * r * k as f64 });
            z.push(row as f64 * h);
            rad.push(r);
            if row == 0 {
                base.push(i);
            }
            if row == rows {
                top.push(i);
            }
            if k == 0 {
                left.push(i);
            }
            if k == per_row - 1 {
                right.push(i);
            }
        }
    }
    let g = VS * VS * RHO;
    let mut case = json!({
        "title": "1-D soil column",
        "model": {"plane": "strain", "gravity": [0.0, 0.0]},
        "material": [{"name": "soil", "E": 2.0 * g * (1.0 + NU), "nu": NU, "rho": RHO}],
        "region": [{"name": "column", "material": "soil", "packing": "explicit", "x": x, "z": z, "r": rad,
                    "rectangle": [0.0, -0.5 * h, 2.0 * r * per_row as f64, H]}],
        "group": [{"name": "base", "elements": base}, {"name": "top", "elements": top},
                  {"name": "left", "elements": left}, {"name": "right", "elements": right}],
        "links": {"gap_tolerance": 0.01},
        "laws": {"elastic_wave": {}},
        "tie": [{"a": "left", "b": "right"}],
        "stage": [{"name": "run", "steps": 1}],
    });
    if let (Value::Object(c), Value::Object(e)) = (&mut case, extra) {
        for (k, v) in e {
            c.insert(k, v);
        }
    }
    case
}

pub(super) fn prepare(case: &Value) -> Result<Prepared> {
    CaseFile::from_json(&case.to_string())?.prepare()
}

fn mean_velocity_x(p: &Prepared, group: &str) -> f64 {
    let members = p.sim.model.groups.get(group).expect("group defined by the column");
    members.iter().map(|&i| p.sim.model.elements.velocity[i as usize][0]).sum::<f64>() / members.len() as f64
}

/// |∫ a(t) e^{−2πift} dt| at each frequency, by direct summation.
fn fourier(a: &[f64], dt: f64, freqs: &[f64]) -> Vec<(f64, f64)> {
    freqs
        .iter()
        .map(|&f| {
            let (mut re, mut im) = (0.0, 0.0);
            let w = 2.0 * PI * f * dt;
            for (k, &v) in a.iter().enumerate() {
                let (s, c) = (w * k as f64).sin_cos();
                re += v * c;
                im -= v * s;
            }
            (re * dt, im * dt)
        })
        .collect()
}

/// Closed-form surface/base amplitude ratio of a uniform layer on a rigid base with Rayleigh
/// damping (−αρu̇ on absolute velocity, G(1 + β∂t)): H = 1/cos(k H), k² = ρ(ω² − iωα)/(G(1 + iωβ)).
pub fn column_transfer_closed_form(f: f64, alpha: f64, beta: f64) -> f64 {
    let w = 2.0 * PI * f;
    let g = VS * VS * RHO;
    // k² as a complex number (a + ib) = ρ(ω² − iωα)/(G(1 + iωβ)).
    let (nr, ni) = (RHO * w * w, -RHO * w * alpha);
    let (dr, di) = (g, g * w * beta);
    let den = dr * dr + di * di;
    let (a, b) = ((nr * dr + ni * di) / den, (ni * dr - nr * di) / den);
    // k = √(a + ib), principal root.
    let m = (a * a + b * b).sqrt();
    let (kr, ki) = (((m + a) / 2.0).sqrt(), ((m - a) / 2.0).sqrt().copysign(b));
    // cos(x + iy) = cos x cosh y − i sin x sinh y.
    let (x, y) = (kr * H, ki * H);
    let (cr, ci) = (x.cos() * y.cosh(), -x.sin() * y.sinh());
    1.0 / (cr * cr + ci * ci).sqrt()
}

const ZETA: f64 = 0.05;
const F1: f64 = VS / (4.0 * H);

/// Shake the base with a Ricker pulse and record base and surface accelerations.
fn shaken_column() -> Result<(Vec<f64>, Vec<f64>, f64, f64, f64)> {
    let (fc, t0) = (6.0, 0.3);
    let ricker = |t: f64| {
        let s = (PI * fc * (t - t0)).powi(2);
        (1.0 - 2.0 * s) * (-s).exp()
    };
    let times: Vec<f64> = (0..=6000).map(|k| k as f64 * 1e-4).collect();
    let values: Vec<f64> = times.iter().map(|&t| ricker(t)).collect();
    // Rayleigh damping ζ at the first and third modes.
    let rayleigh = json!({"ratio": ZETA, "frequencies": [F1, 5.0 * F1]});
    let case = column(json!({
        "bc": [{"group": "base", "kind": "acceleration", "dofs": ["x"], "table": {"time": times, "value": values}},
               {"group": "base", "kind": "fixed", "dofs": ["z", "rot"]}],
        "time": {"safety": 0.3},
        "stage": [{"name": "shake", "duration": 10.0, "rayleigh": rayleigh}],
    }));
    let mut p = prepare(&case)?;
    let stage = p.stages[0].clone();
    p.sim.damping = stage.damping;
    let dt = p.sim.dt;
    let (mut base, mut top) = (Vec::with_capacity(stage.steps as usize), Vec::with_capacity(stage.steps as usize));
    let (mut vb, mut vt) = (mean_velocity_x(&p, "base"), mean_velocity_x(&p, "top"));
    for _ in 0..stage.steps {
        p.sim.step()?;
        let (nb, nt) = (mean_velocity_x(&p, "base"), mean_velocity_x(&p, "top"));
        base.push((nb - vb) / dt);
        top.push((nt - vt) / dt);
        (vb, vt) = (nb, nt);
    }
    Ok((base, top, dt, stage.damping.mass_proportional, stage.damping.stiffness_proportional))
}

fn transfer(freqs: &[f64]) -> Result<(Vec<f64>, Vec<f64>)> {
    let (base, top, dt, alpha, beta) = shaken_column()?;
    let (fb, ft) = (fourier(&base, dt, freqs), fourier(&top, dt, freqs));
    let measured = fb.iter().zip(&ft).map(|(b, t)| (t.0 * t.0 + t.1 * t.1).sqrt() / (b.0 * b.0 + b.1 * b.1).sqrt()).collect();
    let closed = freqs.iter().map(|&f| column_transfer_closed_form(f, alpha, beta)).collect();
    Ok((measured, closed))
}

fn column_f1() -> Result<CaseResult> {
    // Free vibration, undamped, from the first mode shape u = sin(πz/2H): period from the zero
    // crossings of the surface displacement over three periods.
    let case = column(json!({"bc": [{"group": "base", "kind": "fixed"}]}));
    let mut p = prepare(&case)?;
    {
        let e = &mut p.sim.model.elements;
        for i in 0..e.len() {
            e.position[i][0] = e.reference[i][0] + 1e-3 * (PI * e.reference[i][1] / (2.0 * H)).sin();
        }
    }
    let top: Vec<usize> = p.sim.model.groups.get("top").unwrap().iter().map(|&i| i as usize).collect();
    let surface = |p: &Prepared| top.iter().map(|&i| p.sim.model.elements.displacement(i)[0]).sum::<f64>() / top.len() as f64;
    let (mut time, mut u, mut crossings) = (vec![], vec![], vec![]);
    let mut prev = surface(&p);
    while p.sim.time < 3.2 / F1 {
        p.sim.step()?;
        let now = surface(&p);
        if prev.signum() != now.signum() {
            // Linear interpolation of the crossing within the step.
            crossings.push(p.sim.time - p.sim.dt * now / (now - prev));
        }
        time.push(p.sim.time);
        u.push(now);
        prev = now;
    }
    let half_periods: Vec<f64> = crossings.windows(2).map(|w| w[1] - w[0]).collect();
    let f1 = 1.0 / (2.0 * half_periods.iter().sum::<f64>() / half_periods.len() as f64);
    Ok(result(
        "seismic.column_f1",
        "first natural frequency (Hz) of a 20 m soil column (V_s = 200 m/s, ν = 0.3, ρ = 1800 kg/m³; elastic-wave law, hexagonal, 47 rows × 32, tied sides) on a rigid base, from undamped free vibration in the first mode shape",
        "V_s / 4H = 2.5 Hz",
        F1,
        f1,
        relative(f1, F1),
        0.01,
        vec![("time".into(), time), ("surface_displacement".into(), u)],
    ))
}

fn column_transfer() -> Result<CaseResult> {
    let f3 = 5.0 * F1;
    let freqs: Vec<f64> = (0..=560).map(|k| 0.5 + k as f64 * 0.025).filter(|&f| f <= 1.1 * f3).collect();
    let (measured, closed) = transfer(&freqs)?;
    let top = closed.iter().cloned().fold(0.0, f64::max);
    let worst = measured.iter().zip(&closed).map(|(m, c)| (m - c).abs()).fold(0.0, f64::max) / top;
    Ok(result(
        "seismic.column_transfer",
        "largest difference of the surface/base transfer-function amplitude from the closed form over 0.5 Hz – 1.1 f_3, relative to the peak amplitude (20 m column, Rayleigh ζ = 5 % at f_1 and f_3)",
        "closed-form damped layer on a rigid base: 1/|cos(kH)|, k² = ρ(ω² − iωα)/(G(1 + iωβ))",
        top,
        top * (1.0 + worst),
        worst,
        0.05,
        vec![("frequency".into(), freqs), ("measured".into(), measured), ("closed_form".into(), closed)],
    ))
}

fn absorbing_base() -> Result<CaseResult> {
    // A downward S pulse, u(z, t) = g(z + V_s t), starts in the middle of the column.
    // σ = 2 m: about 28 elements per dominant wavelength, so the lattice carries it undispersed.
    let (z0, width) = (12.0, 8.0);
    let pulse = |z: f64| (-((z - z0) / (0.25 * width)).powi(2)).exp();
    let slope = |z: f64| -2.0 * (z - z0) / (0.25 * width).powi(2) * pulse(z);
    let case = column(json!({"absorbing": [{"group": "base", "normal": "-z"}], "time": {"safety": 0.5}}));
    let mut p = prepare(&case)?;
    {
        let e = &mut p.sim.model.elements;
        for i in 0..e.len() {
            let z = e.reference[i][1];
            e.position[i][0] = e.reference[i][0] + 1e-3 * pulse(z);
            e.velocity[i][0] = 1e-3 * VS * slope(z);
        }
    }
    p.sim.step()?;
    let e0 = p.sim.energy();
    let start = e0.kinetic + e0.elastic;
    // By the time the pulse has crossed the base, only what the base reflected is left, travelling up.
    let t_out = (z0 + 0.75 * width) / VS + 0.01;
    let (mut time, mut left) = (vec![], vec![]);
    while p.sim.time < t_out {
        p.sim.step()?;
        let e = p.sim.energy();
        time.push(p.sim.time);
        left.push((e.kinetic + e.elastic) / start);
    }
    let reflected = *left.last().unwrap();
    Ok(result(
        "seismic.absorbing_base",
        "fraction of a downgoing S pulse's energy left in a 20 m column after the pulse has reached a Lysmer–Kuhlemeyer absorbing base",
        "perfect absorption: 0",
        0.0,
        reflected,
        reflected,
        0.05,
        vec![("time".into(), time), ("energy_left".into(), left)],
    ))
}

fn gravity() -> Result<CaseResult> {
    let g = 9.81;
    let case = column(json!({
        "model": {"plane": "strain", "gravity": [0.0, -g]},
        "bc": [{"group": "base", "kind": "fixed"}],
        "stage": [{"name": "gravity", "duration": 20.0, "local_damping": 0.8, "until_unbalanced": 1e-6}],
    }));
    let mut p = prepare(&case)?;
    let stage = p.stages[0].clone();
    p.sim.damping = stage.damping;
    let mut ran = 0;
    while ran < stage.steps && (ran < 100 || p.sim.unbalanced_ratio() > 1e-6) {
        p.sim.step()?;
        ran += 1;
    }
    let fields = p.sim.element_fields();
    let field = |name: &str| fields.iter().find(|(n, _)| n == name).map(|(_, v)| v.clone()).expect("elastic-wave stress field");
    let (sxx, szz) = (field("stress_xx"), field("stress_zz"));
    let e = &p.sim.model.elements;
    let k0 = NU / (1.0 - NU);
    let (mut depth, mut ratio_szz, mut ratio_k0) = (vec![], vec![], vec![]);
    let (mut worst_szz, mut worst_k0): (f64, f64) = (0.0, 0.0);
    for i in 0..e.len() {
        let [x, z] = e.reference[i];
        // The interior: 2 m away from the fixed base row and the free surface, and six elements
        // away from the tied sides, whose one-sided stars disturb the stress near them
        // (within three elements of a side σ_zz is off by up to 14 %).
        let margin = 12.0 * e.radius[i];
        if z < 2.0 || z > H - 2.0 || x < margin || x > 2.0 * e.radius[i] * PER_ROW as f64 - margin {
            continue;
        }
        let expected = -RHO * g * (H - z);
        let (a, b) = (szz[i] / expected, sxx[i] / szz[i] / k0);
        worst_szz = worst_szz.max((a - 1.0).abs());
        worst_k0 = worst_k0.max((b - 1.0).abs());
        depth.push(H - z);
        ratio_szz.push(a);
        ratio_k0.push(b);
    }
    // One verdict for both targets: scale the K0 error to the stress tolerance.
    let error = worst_szz.max(worst_k0 * 0.02 / 0.05);
    Ok(result(
        "seismic.gravity",
        "gravity stage of the 20 m column (elastic-wave law, plane strain, tied sides, local damping until the unbalanced-force ratio < 1e-6): largest relative error of σ_zz against ρ g z (tolerance 2 %) and of σ_xx/σ_zz against K0 = ν/(1−ν) (tolerance 5 %, scaled by 2/5 into one error) over interior elements",
        "ρ g z and K0 = ν/(1−ν) of a laterally confined elastic layer",
        1.0,
        1.0 + worst_szz,
        error,
        0.02,
        vec![("depth".into(), depth), ("szz_ratio".into(), ratio_szz), ("k0_ratio".into(), ratio_k0), ("worst".into(), vec![worst_szz, worst_k0]), ("steps".into(), vec![ran as f64])],
    ))
}

/// The target of `seismic.hysteretic_damping`: local damping κ = πζ.
const HYSTERETIC_ZETA: f64 = 0.05;

/// The damping ratio of the column's free vibration in mode `mode` with V_s = `vs` under local
/// damping κ = π ζ, from the decay of the surface displacement's half-cycle peaks over four
/// periods. The vibration starts at rest from the static deflection under the mode's inertia
/// load m ω² sin(kz) (relaxed with heavy local damping): a displacement imposed as sin(kz) is not
/// the lattice's own mode shape, and the element-scale forces it leaves add to |F| and to the
/// damping (ζ 0.066 instead of 0.05 in mode 1). Returns (frequency of the mode's closed form,
/// ζ measured, time, surface displacement).
fn local_damping_ratio(vs: f64, mode: usize) -> Result<(f64, f64, Vec<f64>, Vec<f64>)> {
    let g = vs * vs * RHO;
    let case = column(json!({
        "material": [{"name": "soil", "E": 2.0 * g * (1.0 + NU), "nu": NU, "rho": RHO}],
        "bc": [{"group": "base", "kind": "fixed"}],
    }));
    let mut p = prepare(&case)?;
    let k = (2 * mode - 1) as f64 * PI / (2.0 * H);
    let f = (2 * mode - 1) as f64 * vs / (4.0 * H);
    let omega = 2.0 * PI * f;
    let all: Vec<u32> = (0..p.sim.model.elements.len() as u32).collect();
    let e = &p.sim.model.elements;
    let share = all.iter().map(|&i| e.mass[i as usize] * omega * omega * 1e-3 * (k * e.reference[i as usize][1]).sin()).collect();
    p.sim.set_loads(vec![crate::boundary::Load { group: "mode".into(), elements: all, share, force: [1.0, 0.0], function: crate::boundary::TimeFunction::Constant(1.0) }]);
    p.sim.damping = crate::simulation::Damping { mass_proportional: 0.0, local: 0.8, stiffness_proportional: 0.0 };
    let mut relaxed = 0;
    loop {
        p.sim.step()?;
        relaxed += 1;
        if p.sim.unbalanced_ratio() < 1e-6 {
            break;
        }
        if relaxed > 100_000 {
            return Err(crate::error::Error::input("seismic.hysteretic_damping", relaxed, "the modal pluck did not reach equilibrium in this many steps"));
        }
    }
    p.sim.set_loads(Vec::new());
    p.sim.model.elements.velocity.iter_mut().for_each(|v| *v = [0.0; 2]);
    p.sim.model.elements.angular_velocity.iter_mut().for_each(|w| *w = 0.0);
    p.sim.damping.local = PI * HYSTERETIC_ZETA;
    let (t0, top) = (p.sim.time, p.sim.model.groups.get("top").unwrap().iter().map(|&i| i as usize).collect::<Vec<_>>());
    let surface = |p: &Prepared| top.iter().map(|&i| p.sim.model.elements.displacement(i)[0]).sum::<f64>() / top.len() as f64;
    let (mut time, mut u) = (vec![0.0], vec![surface(&p)]);
    // The largest |u| of each half cycle (between sign changes), the first one the initial.
    let mut peaks = vec![u[0].abs()];
    let mut peak = 0.0f64;
    while p.sim.time - t0 < 4.0 / f {
        p.sim.step()?;
        let now = surface(&p);
        if now.signum() != u[u.len() - 1].signum() && peak > 0.0 {
            peaks.push(peak);
            peak = 0.0;
        }
        peak = peak.max(now.abs());
        time.push(p.sim.time - t0);
        u.push(now);
    }
    // ln A against the half-cycle count: slope −π ζ/√(1 − ζ²) for a viscous ratio ζ.
    let n = peaks.len() as f64;
    let (sx, sy) = (0..peaks.len()).fold((0.0, 0.0), |(sx, sy), j| (sx + j as f64, sy + peaks[j].ln()));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = (0..peaks.len()).fold((0.0, 0.0), |(a, b), j| (a + (j as f64 - mx) * (peaks[j].ln() - my), b + (j as f64 - mx).powi(2)));
    let slope = num / den;
    Ok((f, -slope / (PI * PI + slope * slope).sqrt(), time, u))
}

fn hysteretic_damping() -> Result<CaseResult> {
    // Modes 1–4 of the 20 m column and V_s scaled to place them from 0.5 to 20 Hz.
    let configs = [(40.0, 1), (200.0, 1), (200.0, 2), (200.0, 3), (VS * 20.0 / 17.5, 4)];
    // (frequency, ζ, relative error) of the worst mode; a ζ that is not a number is the worst.
    let mut worst = (0.0, f64::NAN, f64::NEG_INFINITY);
    let (mut freqs, mut ratios, mut series) = (vec![], vec![], vec![]);
    for (vs, mode) in configs {
        let (f, zeta, time, u) = local_damping_ratio(vs, mode)?;
        let error = if zeta.is_finite() { relative(zeta, HYSTERETIC_ZETA) } else { f64::INFINITY };
        if error >= worst.2 {
            worst = (f, zeta, error);
        }
        freqs.push(f);
        ratios.push(zeta);
        series.push((format!("time_{f:.1}Hz"), time));
        series.push((format!("surface_{f:.1}Hz"), u));
    }
    series.push(("frequency".into(), freqs.clone()));
    series.push(("damping_ratio".into(), ratios.clone()));
    let listed: Vec<String> = freqs.iter().zip(&ratios).map(|(f, z)| format!("{f:.1} Hz: {z:.4}")).collect();
    Ok(result(
        "seismic.hysteretic_damping",
        &format!(
            "damping ratio of free vibration under local damping κ = πζ (ζ = 0.05) of the 20 m column (elastic-wave law, 47 rows × 32, tied sides, rigid base) in modes 1–4 with V_s from 40 to 229 m/s, 0.5–20 Hz: the worst ζ measured from the decay over four periods ({}; worst at {:.1} Hz)",
            listed.join(", "),
            worst.0
        ),
        "ζ = κ/π for any frequency: the work −κ|F| sign(v) does over a cycle is 4κ of the elastic energy",
        HYSTERETIC_ZETA,
        worst.1,
        worst.2,
        0.1,
        series,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closed_form_transfer_peaks_at_the_quarter_wavelength_frequency() {
        // Lightly damped, the amplification peaks near V_s/4H and reaches about 1/(ζ π/2)·…, i.e. is large.
        let d = crate::simulation::Damping::rayleigh(0.01, F1, 5.0 * F1);
        let at = |f| column_transfer_closed_form(f, d.mass_proportional, d.stiffness_proportional);
        assert!(at(F1) > 30.0 && at(F1) > at(0.97 * F1) && at(F1) > at(1.03 * F1));
        assert!((at(1e-3) - 1.0).abs() < 1e-6);
        assert!(at(2.0 * F1) < 1.0);
    }

    fn check(id: &str) {
        let case = super::super::registry().into_iter().find(|c| c.id == id).unwrap();
        let r = (case.run)().unwrap();
        assert!(r.passed, "{id}: measured {} vs reference {} (error {:.3e} > tolerance {:.1e})", r.measured, r.reference, r.error, r.tolerance);
    }

    #[test]
    fn seismic_column_f1() {
        check("seismic.column_f1");
    }
    #[test]
    fn seismic_column_transfer() {
        check("seismic.column_transfer");
    }
    #[test]
    fn seismic_absorbing_base() {
        check("seismic.absorbing_base");
    }
    #[test]
    fn seismic_gravity() {
        check("seismic.gravity");
    }
    #[test]
    fn seismic_hysteretic_damping() {
        check("seismic.hysteretic_damping");
    }
}

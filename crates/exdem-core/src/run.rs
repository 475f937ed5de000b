//! Running a prepared case: stages in order, VTK frames, sensor and energy histories, summary.
//! Every file is either written atomically (frames, pvd, summary) or appended row by row and
//! flushed (histories), so an interrupted run leaves valid files holding all computed history.

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde_json::json;
use sha2::{Digest, Sha256};

use crate::case::Prepared;
use crate::error::{Error, Result};
use crate::geom::sub;
use crate::output::{write_atomic, write_vtp, CsvHistory, Field, Frame, PvdSeries};
use crate::simulation::{Energy, Simulation};

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub progress: bool,
    /// The case text, hashed into the summary.
    pub case_text: String,
}

const SENSOR_COLUMNS: [&str; 8] = ["time", "ux", "uz", "vx", "vz", "ax", "az", "rot"];
const ENERGY_COLUMNS: [&str; 15] = [
    "time", "stage", "kinetic", "gravity_potential", "elastic", "contact_dissipated", "damping_dissipated", "radiated", "boundary_work", "balance_error",
    "broken_tension", "broken_shear", "unbalanced_ratio", "fracture_dissipated", "plastic_dissipated",
];

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io(format!("{}: {e}", path.display()))
}

/// Write one VTK frame of the current state.
pub fn write_frame(sim: &Simulation, path: &Path) -> Result<()> {
    let e = &sim.model.elements;
    let displacement: Vec<[f64; 2]> = (0..e.len()).map(|i| e.displacement(i)).collect();
    let material: Vec<i32> = e.material.iter().map(|&m| m as i32).collect();
    let region: Vec<i32> = e.region.iter().map(|&m| m as i32).collect();
    let prescribed: Vec<i32> = e.prescribed.iter().map(|&m| m as i32).collect();
    let fields = sim.element_fields();
    let mut lines = sim.lines();
    let links = &sim.model.links;
    if !lines.kind.contains(&0) {
        for (p, s) in links.pairs.iter().zip(&links.state) {
            lines.lines.push(*p);
            lines.kind.push(0);
            lines.normal_force.push(0.0);
            lines.state.push(*s as i32);
        }
    }
    let frame = Frame {
        points: &e.position,
        point_data: vec![
            ("radius", Field::Scalar(&e.radius)),
            ("displacement", Field::Vector(&displacement)),
            ("velocity", Field::Vector(&e.velocity)),
            ("rotation", Field::Scalar(&e.rotation)),
            ("angular_velocity", Field::Scalar(&e.angular_velocity)),
            ("material", Field::Int(&material)),
            ("region", Field::Int(&region)),
            ("prescribed", Field::Int(&prescribed)),
        ]
        .into_iter()
        .chain(fields.iter().map(|(name, v)| (name.as_str(), Field::Scalar(v))))
        .collect(),
        lines: &lines.lines,
        line_data: vec![("kind", Field::Int(&lines.kind)), ("normal_force", Field::Scalar(&lines.normal_force)), ("link_state", Field::Int(&lines.state))],
    };
    write_vtp(path, &frame).map_err(|err| io(path, err))
}

struct Histories {
    energy: CsvHistory,
    sensors: Vec<CsvHistory>,
    /// Velocities of each sensor's elements one step before a history row, for accelerations.
    before: Vec<Vec<[f64; 2]>>,
}

impl Histories {
    fn sample_before(&mut self, p: &Prepared) {
        for (k, s) in p.sensors.iter().enumerate() {
            self.before[k] = s.elements.iter().map(|&i| p.sim.model.elements.velocity[i as usize]).collect();
        }
    }

    fn write(&mut self, p: &Prepared, stage: usize, origin: f64, out: &Path) -> Result<()> {
        let sim = &p.sim;
        let en = sim.energy();
        self.energy
            .row(&[
                sim.time, stage as f64, en.kinetic, en.gravity_potential, en.elastic, en.contact_dissipated, en.damping_dissipated, en.radiated,
                en.boundary_work, en.balance() - origin, sim.broken[0] as f64, sim.broken[1] as f64, sim.unbalanced_ratio(),
                en.fracture_dissipated, en.plastic_dissipated,
            ])
            .map_err(|e| io(&out.join("energy.csv"), e))?;
        let e = &sim.model.elements;
        let fields = if p.sensors.is_empty() { Vec::new() } else { sim.element_fields() };
        for (k, s) in p.sensors.iter().enumerate() {
            let mut row = vec![0.0; SENSOR_COLUMNS.len() + fields.len()];
            row[0] = sim.time;
            for (m, (&i, &w)) in s.elements.iter().zip(&s.weights).enumerate() {
                let i = i as usize;
                let (u, v) = (e.displacement(i), e.velocity[i]);
                let a = sub(v, self.before[k].get(m).copied().unwrap_or(v));
                let motion = [u[0], u[1], v[0], v[1], a[0] / sim.dt, a[1] / sim.dt, e.rotation[i]];
                for (slot, value) in row[1..].iter_mut().zip(motion.into_iter().chain(fields.iter().map(|(_, f)| f[i]))) {
                    *slot += w * value;
                }
            }
            self.sensors[k].row(&row).map_err(|err| io(&out.join(format!("sensor_{}.csv", s.name)), err))?;
        }
        Ok(())
    }
}

fn energy_json(e: &Energy) -> serde_json::Value {
    json!({
        "kinetic": e.kinetic, "gravity_potential": e.gravity_potential, "elastic": e.elastic,
        "contact_dissipated": e.contact_dissipated, "damping_dissipated": e.damping_dissipated,
        "radiated": e.radiated, "boundary_work": e.boundary_work, "fracture_dissipated": e.fracture_dissipated, "plastic_dissipated": e.plastic_dissipated,
    })
}

fn write_final_state(sim: &Simulation, path: &Path) -> Result<()> {
    let e = &sim.model.elements;
    let mut text = String::from("x,z,r,ux,uz,vx,vz,rotation,material,region\n");
    for i in 0..e.len() {
        let u = e.displacement(i);
        text.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            e.position[i][0], e.position[i][1], e.radius[i], u[0], u[1], e.velocity[i][0], e.velocity[i][1], e.rotation[i], e.material[i], e.region[i]
        ));
    }
    write_atomic(path, text.as_bytes()).map_err(|err| io(path, err))
}

/// One row per link: pair, state (0 intact, 1 damaged, 2 broken; damage as the laws report it),
/// failure mode (0 none, 1 tension, 2 shear), failure time and current midpoint — the crack map.
fn write_links(sim: &Simulation, path: &Path) -> Result<()> {
    let links = &sim.model.links;
    let e = &sim.model.elements;
    let mut state: Vec<i32> = links.state.iter().map(|s| *s as i32).collect();
    let lines = sim.lines();
    for (p, (&kind, &s)) in lines.lines.iter().zip(lines.kind.iter().zip(&lines.state)) {
        if let (0, Ok(k)) = (kind, links.pairs.binary_search(p)) {
            state[k] = state[k].max(s);
        }
    }
    let mut text = String::from("i,j,state,mode,time,x,z\n");
    for (k, &[i, j]) in links.pairs.iter().enumerate() {
        let (a, b) = (e.position[i as usize], e.position[j as usize]);
        text.push_str(&format!("{i},{j},{},{},{},{},{}\n", state[k], links.failure_mode[k], links.failure_time[k], 0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])));
    }
    write_atomic(path, text.as_bytes()).map_err(|err| io(path, err))
}

/// Run every stage of a prepared case, writing results into `opts.out_dir`.
/// `interrupted` is polled now and then; when it returns true the run stops cleanly.
pub fn run(p: &mut Prepared, opts: &RunOptions, interrupted: &dyn Fn() -> bool) -> Result<serde_json::Value> {
    let out = &opts.out_dir;
    let vtk_dir = out.join("vtk");
    std::fs::create_dir_all(&vtk_dir).map_err(|e| io(&vtk_dir, e))?;
    let hash = format!("{:x}", Sha256::digest(opts.case_text.as_bytes()));
    let mut pvd = PvdSeries::new(&out.join("elements.pvd"));
    let energy = CsvHistory::create(&out.join("energy.csv"), &ENERGY_COLUMNS).map_err(|e| io(&out.join("energy.csv"), e))?;
    let mut sensors = Vec::new();
    // Sensors record the motion and every per-element field the laws provide (strain, stress, …).
    let field_names: Vec<String> = p.sim.element_fields().into_iter().map(|(n, _)| n).collect();
    let columns: Vec<&str> = SENSOR_COLUMNS.iter().copied().chain(field_names.iter().map(|n| n.as_str())).collect();
    for s in &p.sensors {
        let path = out.join(format!("sensor_{}.csv", s.name));
        sensors.push(CsvHistory::create(&path, &columns).map_err(|e| io(&path, e))?);
    }
    let mut hist = Histories { energy, sensors, before: vec![Vec::new(); p.sensors.len()] };
    let total: u64 = p.stages.iter().map(|s| s.steps).sum();
    // The bar appears only once a run has taken a couple of seconds: short runs stay quiet.
    let bar = indicatif::ProgressBar::with_draw_target(Some(total), indicatif::ProgressDrawTarget::hidden());
    let mut bar_shown = false;
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix:>10} [{bar:30}] {pos}/{len} steps  {elapsed_precise} elapsed, ETA {eta}")
            .expect("static template")
            .progress_chars("=> "),
    );
    let started = Instant::now();
    let mut frame = 0usize;
    let mut stage_reports = Vec::new();
    let origin = p.sim.energy().balance();
    let mut status = "completed".to_string();
    let mut failure: Option<Error> = None;

    let summary = |p: &Prepared, stages: &Vec<serde_json::Value>, status: &str, message: Option<String>, frames: usize| {
        let c = &p.critical;
        json!({
            "exdem_version": env!("CARGO_PKG_VERSION"),
            "title": p.title,
            "input_sha256": hash,
            "status": status,
            "message": message,
            "elements": p.sim.model.elements.len(),
            "links": p.sim.model.links.len(),
            "broken_links": {"tension": p.sim.broken[0], "shear": p.sim.broken[1]},
            "walls": p.sim.model.walls.len(),
            "dt": p.sim.dt,
            "dt_critical": c.dt_critical,
            "dt_cfl": c.dt_cfl,
            "omega_max": c.omega_power.max(c.omega_pair),
            "power_iterations": c.iterations,
            "power_converged": c.converged,
            "steps": p.sim.step,
            "time": p.sim.time,
            "wall_time_s": started.elapsed().as_secs_f64(),
            "frames": frames,
            "sensors": p.sensors.iter().map(|s| json!({"name": s.name, "x": s.reference[0], "z": s.reference[1], "drift_below": s.drift_below})).collect::<Vec<_>>(),
            "regions": p.regions.iter().map(|(n, s)| json!({"name": n, "elements": s.count, "porosity": s.porosity, "mean_coordination": s.mean_coordination, "max_overlap": s.max_overlap})).collect::<Vec<_>>(),
            "stages": stages,
            "energy": energy_json(&p.sim.energy()),
        })
    };
    let write_summary = |v: &serde_json::Value| {
        let path = out.join("summary.json");
        write_atomic(&path, serde_json::to_string_pretty(v).expect("json").as_bytes()).map_err(|e| io(&path, e))
    };

    // A frame of the initial state.
    let vtk = p.vtk;
    let mut frame_out = |sim: &Simulation, frame: &mut usize| -> Result<()> {
        if vtk {
            let name = format!("frame_{:05}.vtp", *frame);
            write_frame(sim, &vtk_dir.join(&name))?;
            pvd.add(sim.time, &format!("vtk/{name}")).map_err(|e| io(&out.join("elements.pvd"), e))?;
        }
        *frame += 1;
        Ok(())
    };
    frame_out(&p.sim, &mut frame)?;
    hist.write(p, 0, origin, out)?;

    'stages: for (k, stage) in p.stages.clone().iter().enumerate() {
        let (stage_started, stage_first_step) = (Instant::now(), p.sim.step);
        p.sim.damping = stage.damping;
        p.sim.gravity = if stage.gravity { p.gravity } else { [0.0, 0.0] };
        let walls = stage.walls.clone();
        p.sim.set_active_walls(&|name| walls.as_ref().map_or(true, |w| w.iter().any(|n| n == name)));
        bar.set_prefix(stage.name.clone());
        for s in 1..=stage.steps {
            let history_next = p.sim.step % p.history_every == p.history_every - 1;
            if history_next {
                hist.sample_before(p);
            }
            if let Err(e) = p.sim.step() {
                status = "failed".into();
                failure = Some(e);
                break 'stages;
            }
            if p.sim.step % p.history_every == 0 {
                hist.write(p, k, origin, out)?;
            }
            if p.sim.step % p.frame_every == 0 {
                frame_out(&p.sim, &mut frame)?;
            }
            if let Some(target) = stage.until_unbalanced {
                if s % 64 == 0 && p.sim.unbalanced_ratio() < target {
                    bar.inc(s % 256);
                    break;
                }
            }
            if s % 256 == 0 {
                bar.inc(256);
                if opts.progress && !bar_shown && started.elapsed().as_secs_f64() > 2.0 {
                    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                    bar_shown = true;
                }
                if interrupted() {
                    status = "interrupted".into();
                    failure = Some(Error::Io(format!("interrupted at step {} (t = {:.6e} s); results so far are in {}", p.sim.step, p.sim.time, out.display())));
                    break 'stages;
                }
            }
        }
        stage_reports.push(json!({
            "name": stage.name, "steps": p.sim.step - stage_first_step, "end_time": p.sim.time,
            "unbalanced_ratio": p.sim.unbalanced_ratio(),
            "wall_time_s": stage_started.elapsed().as_secs_f64(), "energy": energy_json(&p.sim.energy()),
        }));
        write_summary(&summary(p, &stage_reports, "running", None, frame))?;
    }
    bar.finish_and_clear();
    if p.sim.step % p.frame_every != 0 || failure.is_some() {
        frame_out(&p.sim, &mut frame)?;
    }
    write_final_state(&p.sim, &out.join("elements_final.csv"))?;
    write_links(&p.sim, &out.join("links_final.csv"))?;
    let message = failure.as_ref().map(|e| e.to_string());
    let value = summary(p, &stage_reports, &status, message, frame);
    write_summary(&value)?;
    match failure {
        Some(e) => Err(e),
        None => Ok(value),
    }
}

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
use crate::output::{overwrite_in_place, write_atomic, write_vtp, CsvHistory, Field, Frame, PvdSeries};
use crate::simulation::{Energy, Simulation};

pub struct RunOptions {
    pub out_dir: PathBuf,
    pub progress: bool,
    /// The case text, hashed into the summary.
    pub case_text: String,
    /// Simulated seconds between checkpoints (`out_dir/checkpoint.bin`, replaced each time);
    /// `None`: no checkpoints (on a resumed run: the interval the checkpoint was written with).
    pub checkpoint_every: Option<f64>,
    /// Run the first (gravity) stage only and save its end state here, for runs of this case or
    /// of cases that differ from it only after that stage ([`run_from_state`]).
    pub save_state: Option<PathBuf>,
    /// Set by [`run_from_state`]: which state the run started from, for the summary.
    pub initial_state: Option<serde_json::Value>,
}

impl RunOptions {
    pub fn new(out_dir: PathBuf, progress: bool, case_text: String) -> RunOptions {
        RunOptions { out_dir, progress, case_text, checkpoint_every: None, save_state: None, initial_state: None }
    }
}

/// The checkpoint of a run, in its output folder.
pub const CHECKPOINT: &str = "checkpoint.bin";

/// Where a run stands between two steps, beyond the state of the model: the stage and step
/// within it, the output counters and the histories' filter state and lengths.
#[derive(serde::Serialize, serde::Deserialize)]
struct Cursor {
    /// The stage in progress, the next step within it (1-based) and the run's step when it began.
    stage: usize,
    next_step: u64,
    stage_first_step: u64,
    equilibrium: Option<bool>,
    #[serde(with = "crate::checkpoint::json_text")]
    stage_reports: Vec<serde_json::Value>,
    warnings: Vec<String>,
    frame: usize,
    frames: Vec<(f64, String)>,
    origin: f64,
    progress_position: u64,
    /// Steps between checkpoints.
    checkpoint_steps: u64,
    histories: HistoryState,
    /// A saved gravity state's history files up to here (energy, then each sensor), copied into
    /// a run started from it so that its histories are the whole run's; `None` in a checkpoint.
    rows: Option<Vec<Vec<u8>>>,
}

/// The part of [`Histories`] that is state: the filter's samples and waiting rows, and the
/// length of each file when the checkpoint was written.
#[derive(serde::Serialize, serde::Deserialize)]
struct HistoryState {
    last: Option<(f64, Vec<[f64; 2]>)>,
    samples: std::collections::VecDeque<(u64, Vec<[f64; 2]>)>,
    pending: std::collections::VecDeque<(u64, Vec<Vec<f64>>)>,
    energy_bytes: u64,
    sensor_bytes: Vec<u64>,
}

/// A checkpoint as written (borrowing the running state): the case text, the model with all its
/// state and, for a run, where the run stands (`None`: a model saved from Python) …
#[derive(serde::Serialize)]
pub struct CheckpointRef<'a> {
    pub case_text: &'a str,
    pub prepared: &'a Prepared,
    cursor: Option<&'a Cursor>,
}

impl<'a> CheckpointRef<'a> {
    /// A model's state, outside a run.
    pub fn model(case_text: &'a str, prepared: &'a Prepared) -> CheckpointRef<'a> {
        CheckpointRef { case_text, prepared, cursor: None }
    }
}

/// … and as read back (the same fields, owned).
#[derive(serde::Deserialize)]
pub struct Checkpoint {
    pub case_text: String,
    pub prepared: Prepared,
    cursor: Option<Cursor>,
}

impl Checkpoint {
    /// Whether it was written by a run (and so can be resumed), not by `Simulation.save`.
    pub fn is_run(&self) -> bool {
        self.cursor.is_some()
    }

    /// Whether it is a gravity state (`exdem run --save-state`), to start other runs from.
    pub fn is_state(&self) -> bool {
        self.cursor.as_ref().is_some_and(|c| c.rows.is_some())
    }
}

/// Steps between checkpoints for `every` simulated seconds (at least one step).
fn checkpoint_steps(every: f64, dt: f64) -> Result<u64> {
    if !(every.is_finite() && every > 0.0) {
        return Err(Error::input("checkpoint_every", every, "must be a finite number of simulated seconds > 0"));
    }
    Ok((every / dt).round().clamp(1.0, u64::MAX as f64) as u64)
}

const SENSOR_COLUMNS: [&str; 8] = ["time", "ux", "uz", "vx", "vz", "ax", "az", "rot"];
const ENERGY_COLUMNS: [&str; 15] = [
    "time", "stage", "kinetic", "gravity_potential", "elastic", "contact_dissipated", "damping_dissipated", "radiated", "boundary_work", "balance_error",
    "broken_tension", "broken_shear", "unbalanced_ratio", "fracture_dissipated", "plastic_dissipated",
];

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Io(format!("{}: {e}", path.display()))
}

/// The first `n` bytes of a history file (synced before).
fn read_prefix(path: &Path, n: u64) -> Result<Vec<u8>> {
    let mut bytes = std::fs::read(path).map_err(|e| io(path, e))?;
    bytes.truncate(n as usize);
    Ok(bytes)
}

/// Write one VTK frame of the current state.
pub fn write_frame(sim: &Simulation, path: &Path) -> Result<()> {
    let e = &sim.model.elements;
    let displacement: Vec<[f64; 2]> = (0..e.len()).map(|i| e.displacement(i)).collect();
    let start = if sim.stage_start.len() == e.len() { &sim.stage_start } else { &e.reference };
    let stage_displacement: Vec<[f64; 2]> = e.position.iter().zip(start).map(|(&x, &x0)| sub(x, x0)).collect();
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
            ("stage_displacement", Field::Vector(&stage_displacement)),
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

/// The longest kernel half-width, in steps: output intervals beyond `8 × MAX_FILTER_INTERVAL`
/// steps keep the cutoff of that interval (memory stays below a few MB per sensor).
const MAX_FILTER_INTERVAL: u64 = 4096;

/// Energy and sensor histories. Sensor accelerations pass an anti-aliasing filter before they
/// are decimated to the output interval: the per-step mean accelerations Δv/Δt are convolved with
/// a Blackman-windowed sinc centred on the row (linear phase, so no lag; cutoff 0.6 × the output
/// Nyquist frequency, gain flat within 0.1 % below 0.29 f_N, under 1 % above 0.85 f_N and
/// −75 dB beyond f_N). A per-step Δv/dt written every few hundred steps would fold the
/// structure's high-frequency response into the record. Rows are therefore written `half`
/// steps after their time; at the ends of the run the kernel is truncated and renormalised.
struct Histories {
    energy: CsvHistory,
    sensors: Vec<CsvHistory>,
    paths: Vec<PathBuf>,
    every: u64,
    half: u64,
    /// Weights of the samples at offsets −half + ½ … half − ½ steps from a row.
    kernel: Vec<f64>,
    /// Each sensor's velocity at the last step, and that step's time.
    last: Option<(f64, Vec<[f64; 2]>)>,
    /// Per-step mean accelerations (step index, one per sensor), the last `2 half` steps.
    samples: std::collections::VecDeque<(u64, Vec<[f64; 2]>)>,
    /// Rows waiting for the samples after them: (step, one row per sensor).
    pending: std::collections::VecDeque<(u64, Vec<Vec<f64>>)>,
    /// The energy terms of the row just written, for the energy alarm.
    written_energy: Option<Energy>,
}

impl Histories {
    fn new(energy: CsvHistory, sensors: Vec<(CsvHistory, PathBuf)>, every: u64) -> Self {
        let (sensors, paths) = sensors.into_iter().unzip();
        // An interval of one step needs no filter: the samples are the steps.
        let half = if every > 1 { 8 * every.min(MAX_FILTER_INTERVAL) } else { 0 };
        let kernel = (0..2 * half)
            .map(|j| {
                let x = j as f64 + 0.5 - half as f64;
                let w = std::f64::consts::PI * x / half as f64;
                let arg = std::f64::consts::PI * 0.6 * x / every.min(MAX_FILTER_INTERVAL) as f64;
                (arg.sin() / arg) * (0.42 + 0.5 * w.cos() + 0.08 * (2.0 * w).cos())
            })
            .collect();
        Histories { energy, sensors, paths, every, half, kernel, last: None, samples: Default::default(), pending: Default::default(), written_energy: None }
    }

    fn state(&mut self) -> Result<HistoryState> {
        self.energy.sync().map_err(|e| io(Path::new("energy.csv"), e))?;
        for (h, path) in self.sensors.iter_mut().zip(&self.paths) {
            h.sync().map_err(|e| io(path, e))?;
        }
        Ok(HistoryState {
            last: self.last.clone(),
            samples: self.samples.clone(),
            pending: self.pending.clone(),
            energy_bytes: self.energy.len(),
            sensor_bytes: self.sensors.iter().map(|h| h.len()).collect(),
        })
    }

    /// Called after every step (and once before the first): sample, write rows that are due.
    fn after_step(&mut self, p: &Prepared, stage: usize, origin: f64, out: &Path) -> Result<()> {
        let step = p.sim.step;
        if !p.sensors.is_empty() {
            let v = &p.sim.model.elements.velocity;
            let mean = |s: &crate::case::Sensor| s.elements.iter().zip(&s.weights).fold([0.0; 2], |a, (&i, &w)| [a[0] + w * v[i as usize][0], a[1] + w * v[i as usize][1]]);
            let now: Vec<[f64; 2]> = p.sensors.iter().map(mean).collect();
            if let Some((t0, before)) = &self.last {
                let span = p.sim.time - t0;
                if span > 0.0 {
                    self.samples.push_back((step, now.iter().zip(before).map(|(a, b)| [(a[0] - b[0]) / span, (a[1] - b[1]) / span]).collect()));
                }
            }
            while self.samples.len() > (2 * self.half).max(1) as usize {
                self.samples.pop_front();
            }
            self.last = Some((p.sim.time, now));
        }
        if step % self.every == 0 {
            self.write_energy(p, stage, origin, out)?;
            self.pending.push_back((step, self.sensor_rows(p)));
        }
        while self.pending.front().is_some_and(|(at, _)| step >= at + self.half && (step > *at || self.half == 0 && step > 0)) {
            self.write_row()?;
        }
        Ok(())
    }

    /// Filter and write the oldest pending row from the samples there are.
    fn write_row(&mut self) -> Result<()> {
        let (at, rows) = self.pending.pop_front().expect("a pending row");
        for (k, mut values) in rows.into_iter().enumerate() {
            let (mut sum, mut weight) = ([0.0; 2], 0.0);
            for (step, a) in &self.samples {
                // Sample `step` is the mean over (step − 1, step]: centre at step − ½.
                let w = if self.half == 0 {
                    // Unfiltered: the row takes its own step's mean (the first row, the first step's).
                    f64::from(u8::from(*step == at.max(1)))
                } else {
                    (*step + self.half).checked_sub(at + 1).and_then(|j| self.kernel.get(j as usize)).copied().unwrap_or(0.0)
                };
                sum = [sum[0] + w * a[k][0], sum[1] + w * a[k][1]];
                weight += w;
            }
            if weight > 0.0 {
                values[5] = sum[0] / weight;
                values[6] = sum[1] / weight;
            }
            self.sensors[k].row(&values).map_err(|err| io(&self.paths[k], err))?;
        }
        Ok(())
    }

    /// End of the run: write the rows still waiting, with truncated kernels.
    fn close(&mut self) -> Result<()> {
        while !self.pending.is_empty() {
            self.write_row()?;
        }
        Ok(())
    }

    fn write_energy(&mut self, p: &Prepared, stage: usize, origin: f64, out: &Path) -> Result<()> {
        let sim = &p.sim;
        let en = sim.energy();
        self.written_energy = Some(en);
        self.energy
            .row(&[
                sim.time, stage as f64, en.kinetic, en.gravity_potential, en.elastic, en.contact_dissipated, en.damping_dissipated, en.radiated,
                en.boundary_work, en.balance() - origin, sim.broken[0] as f64, sim.broken[1] as f64, sim.unbalanced_ratio(),
                en.fracture_dissipated, en.plastic_dissipated,
            ])
            .map_err(|e| io(&out.join("energy.csv"), e))
    }

    /// Each sensor's row at the current state, accelerations left for [`Self::finish`].
    fn sensor_rows(&self, p: &Prepared) -> Vec<Vec<f64>> {
        let sim = &p.sim;
        let e = &sim.model.elements;
        let fields = if p.sensors.is_empty() { Vec::new() } else { sim.element_fields() };
        p.sensors
            .iter()
            .map(|s| {
                let mut row = vec![0.0; SENSOR_COLUMNS.len() + fields.len()];
                row[0] = sim.time;
                for (&i, &w) in s.elements.iter().zip(&s.weights) {
                    let i = i as usize;
                    let (u, v) = (e.displacement(i), e.velocity[i]);
                    let motion = [u[0], u[1], v[0], v[1], 0.0, 0.0, e.rotation[i]];
                    for (slot, value) in row[1..].iter_mut().zip(motion.into_iter().chain(fields.iter().map(|(_, f)| f[i]))) {
                        *slot += w * value;
                    }
                }
                row
            })
            .collect()
    }
}

/// The energy history and one per sensor, created afresh in `out`, or (`resume`) reopened at
/// the lengths a checkpoint recorded, with the filter state it held.
fn open_histories(p: &Prepared, out: &Path, resume: Option<HistoryState>) -> Result<Histories> {
    let open = |path: &Path, columns: &[&str], length: Option<u64>| match length {
        None => CsvHistory::create(path, columns),
        Some(length) => CsvHistory::resume(path, columns.len(), length),
    }
    .map_err(|e| io(path, e));
    let path = out.join("energy.csv");
    let energy = open(&path, &ENERGY_COLUMNS, resume.as_ref().map(|r| r.energy_bytes))?;
    // Sensors record the motion and every per-element field the laws provide (strain, stress, …).
    let field_names: Vec<String> = p.sim.element_fields().into_iter().map(|(n, _)| n).collect();
    let columns: Vec<&str> = SENSOR_COLUMNS.iter().copied().chain(field_names.iter().map(|n| n.as_str())).collect();
    let mut sensors = Vec::new();
    for (k, s) in p.sensors.iter().enumerate() {
        let path = out.join(format!("sensor_{}.csv", s.name));
        sensors.push((open(&path, &columns, resume.as_ref().map(|r| r.sensor_bytes[k]))?, path));
    }
    let mut hist = Histories::new(energy, sensors, p.history_every);
    if let Some(r) = resume {
        (hist.last, hist.samples, hist.pending) = (r.last, r.samples, r.pending);
    }
    Ok(hist)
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

/// Remove the files an earlier run wrote into `out` (exdem's own names only: VTK frames, the
/// series, histories, final states, summary), so a re-run never leaves stale frames or sensor
/// histories beside its own. Anything else in the folder is left alone.
/// A file name a run writes: in `vtk/` (`in_vtk`) or in the output folder itself.
fn is_output(name: &str, in_vtk: bool) -> bool {
    if in_vtk {
        frame_number(name).is_some()
    } else {
        matches!(name, "elements.pvd" | "energy.csv" | "summary.json" | "elements_final.csv" | "links_final.csv" | CHECKPOINT)
            || (name.starts_with("sensor_") && name.ends_with(".csv"))
    }
}

fn frame_number(name: &str) -> Option<usize> {
    name.strip_prefix("frame_")?.strip_suffix(".vtp")?.parse().ok()
}

/// Remove what an earlier run in `out` wrote that the run starting now writes again: every
/// output file for a fresh run (`resumed_at` None); for a run resumed at frame k, the frames
/// numbered k and on (those a killed run wrote after its checkpoint; one beyond the resumed run's
/// last would otherwise be left over). Temporary files a killed writer left go in both cases.
fn clear_outputs(out: &Path, resumed_at: Option<usize>) -> Result<()> {
    let stale = |name: &str, in_vtk: bool| match crate::output::atomic_temp_target(name) {
        Some(target) => is_output(target, in_vtk),
        None => match resumed_at {
            None => is_output(name, in_vtk),
            Some(first) => in_vtk && frame_number(name).is_some_and(|k| k >= first),
        },
    };
    for (dir, in_vtk) in [(out.to_path_buf(), false), (out.join("vtk"), true)] {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries.flatten() {
            let name = entry.file_name();
            if entry.file_type().is_ok_and(|t| t.is_file()) && name.to_str().is_some_and(|n| stale(n, in_vtk)) {
                std::fs::remove_file(entry.path()).map_err(|e| io(&entry.path(), e))?;
            }
        }
    }
    Ok(())
}

/// A run whose energy balance error exceeds this fraction of the energy that has moved says so
/// once, in summary.json's `warnings` (docs/case-format.md). Healthy runs close their books to
/// 1e-4 or better (the default demo 1e-7, examples/sweep_small 5e-5, `rc.cyclic_column` 5e-3 of
/// the work in): 5 % is a defect, an energy source that is not a load.
const ENERGY_ALARM: f64 = 0.05;
const ENERGY_ALARM_WARNING: &str = "energy balance error";
/// The alarm listens from this step of the run on: the books start with a half step's offset of
/// the leapfrog integrator (9 % of the energy moved after the first step of a block set down
/// with local damping, 0.05 % after 100).
const ENERGY_ALARM_FROM_STEP: u64 = 100;

/// The alarm's message when the balance error (`en.balance() − origin`) is over [`ENERGY_ALARM`]
/// of `scale`, the largest energy moved so far (updated here): kinetic, elastic and potential
/// energy held, and every cumulative term (dissipated, radiated, boundary work).
fn energy_alarm(en: &Energy, origin: f64, time: f64, scale: &mut f64) -> Option<String> {
    let moved = en.kinetic + en.elastic.abs() + en.gravity_potential.abs() + en.contact_dissipated.abs() + en.damping_dissipated.abs() + en.radiated.abs() + en.boundary_work.abs();
    *scale = scale.max(moved);
    let error = en.balance() - origin;
    (error.abs() > ENERGY_ALARM * *scale).then(|| {
        format!(
            "{ENERGY_ALARM_WARNING} {error:.4e} J at t = {time:.6e} s is {:.1} % of the {:.4e} J moved so far (alarm above {:.0} %): energy enters or leaves the model unbooked; check energy.csv",
            100.0 * error.abs() / *scale,
            *scale,
            100.0 * ENERGY_ALARM
        )
    })
}

/// Bytes a running summary.json is padded to with trailing spaces (still valid JSON), so that the
/// final summary finds that much room even when the disk has filled up during the run.
const SUMMARY_RESERVE: usize = 16 * 1024;

/// How often a run asks whether it was interrupted (Ctrl-C, SIGTERM).
const INTERRUPT_POLL: std::time::Duration = std::time::Duration::from_millis(100);

/// A progress line for logs: when stderr is not a terminal the bar is hidden, so a plain line
/// every `PROGRESS_EVERY` seconds says where the run is.
const PROGRESS_EVERY: f64 = 10.0;

/// Run every stage of a prepared case, writing results into `opts.out_dir`.
/// `interrupted` is polled now and then; when it returns true the run stops cleanly. A small
/// model steps on one thread ([`crate::threads`]), so `interrupted` may be asked from another
/// thread than the caller's.
pub fn run(p: &mut Prepared, opts: &RunOptions, interrupted: &(dyn Fn() -> bool + Sync)) -> Result<serde_json::Value> {
    crate::threads::run_sized(p.sim.model.elements.len(), || run_from(p, opts, None, interrupted))
}

/// The checkpoint of the run in `out_dir`.
pub fn load_checkpoint(out_dir: &Path) -> Result<Checkpoint> {
    let path = out_dir.join(CHECKPOINT);
    if !path.is_file() {
        return Err(Error::input(
            "--resume",
            out_dir.display(),
            format!("no checkpoint there ({CHECKPOINT}); a run writes one with --checkpoint-every T (checkpoint_every in the Python API)"),
        ));
    }
    let c: Checkpoint = crate::checkpoint::load(&path)?;
    if !c.is_run() {
        return Err(Error::input("--resume", path.display(), "holds a model saved with Simulation.save, not a run's checkpoint: it has no stage, history or output state to go on from"));
    }
    if c.is_state() {
        return Err(Error::input("--resume", path.display(), "holds a gravity state (--save-state), not a checkpoint: start a run from it with --initial-state"));
    }
    Ok(c)
}

/// Continue the run whose checkpoint is in `opts.out_dir` (`opts.case_text` is not used: the
/// checkpoint holds the case). The histories are cut back to their length at the checkpoint and
/// appended to, so that every output is what the run would have written had it never stopped.
/// The summary returned (not the one written) says from which step and time it resumed.
pub fn resume(opts: &RunOptions, interrupted: &(dyn Fn() -> bool + Sync)) -> Result<serde_json::Value> {
    let Checkpoint { case_text, mut prepared, cursor } = load_checkpoint(&opts.out_dir)?;
    let (step, time) = (prepared.sim.step, prepared.sim.time);
    let opts = RunOptions { checkpoint_every: opts.checkpoint_every, ..RunOptions::new(opts.out_dir.clone(), opts.progress, case_text) };
    let elements = prepared.sim.model.elements.len();
    let mut summary = crate::threads::run_sized(elements, || run_from(&mut prepared, &opts, cursor, interrupted))?;
    summary["resumed_from"] = json!({"step": step, "time": time});
    Ok(summary)
}

/// Run case `b` (prepared, its text in `opts.case_text`) from the gravity state at `state`
/// (written by a run with [`RunOptions::save_state`]), skipping the first stage: the state's
/// model, laws, integrator and histories, with `b`'s motions, later stages and frame output.
/// The two cases may differ only in what acts after the first stage (see
/// [`crate::checkpoint::case_difference`]); anything else is refused with one line naming it.
/// Every history, frame and final state is then the one `b` run whole would write (with the
/// same thread count), but that frames of the first stage are not written.
pub fn run_from_state(b: Prepared, state: &Path, opts: &RunOptions, interrupted: &(dyn Fn() -> bool + Sync)) -> Result<serde_json::Value> {
    let refuse = |rule: String| Error::input("initial_state", state.display(), rule);
    let c: Checkpoint = crate::checkpoint::load(state)?;
    let Checkpoint { case_text, prepared: mut p, cursor: Some(mut cursor) } = c else {
        return Err(refuse("not a gravity state: it was written by Simulation.save; write one with exdem run --save-state".into()));
    };
    let Some(rows) = cursor.rows.take() else {
        return Err(refuse("a run's checkpoint, not a gravity state: continue it with --resume, or write a state with exdem run --save-state".into()));
    };
    if let Some((field, there, here)) = crate::checkpoint::case_difference(&case_text, &opts.case_text)? {
        return Err(refuse(format!(
            "saved by a case with {field} = {there}, this case has {here}; a run starts from another case's gravity state only if they differ in motions, stages after the first, title or frame output"
        )));
    }
    if p.sim.dt.to_bits() != b.sim.dt.to_bits() {
        return Err(refuse(format!("saved with dt = {:e} s, this case has dt = {:e} s; the time step must be the same", p.sim.dt, b.sim.dt)));
    }
    if p.history_every != b.history_every {
        return Err(refuse(format!(
            "saved with history rows every {} steps, this case writes them every {} (output.history_interval; its default, 2000 rows over the run, changes with the later stages: give it)",
            p.history_every, b.history_every
        )));
    }
    same_over_first_stage(&p, &b).map_err(refuse)?;
    // The state's model and laws, with what of b acts from now on.
    p.sim.conditions = b.sim.conditions;
    p.sim.loads = b.sim.loads;
    p.sim.absorbing = b.sim.absorbing;
    // The columns keep their state (displacements, velocities, stresses); only b's base motion.
    for (x, y) in p.sim.free_field.iter_mut().zip(&b.sim.free_field) {
        x.column.take_base_motion(y.column.base()).map_err(|e| refuse(format!("free-field side {}: {e}", x.group)))?;
    }
    (p.title, p.stages, p.motions, p.vtk, p.frame_every) = (b.title, b.stages, b.motions, b.vtk, b.frame_every);
    // The frames b would have written in the first stage: the initial one and every frame_every steps.
    cursor.frame = 1 + (p.sim.step / p.frame_every) as usize;
    cursor.frames.clear();
    if let Some(next) = p.stages.get(1).cloned() {
        cursor.equilibrium = next.until_unbalanced.map(|_| false);
        p.enter_stage(&next);
    }
    let out = &opts.out_dir;
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    clear_outputs(out, None)?;
    // The first stage's history rows, so that every history is the whole run's.
    let names = std::iter::once("energy.csv".to_string()).chain(p.sensors.iter().map(|s| format!("sensor_{}.csv", s.name)));
    for (name, bytes) in names.zip(&rows) {
        write_atomic(&out.join(&name), bytes).map_err(|e| io(&out.join(&name), e))?;
    }
    let info = json!({
        "path": state.display().to_string(),
        "input_sha256": format!("{:x}", Sha256::digest(case_text.as_bytes())),
        "step": p.sim.step,
        "time": p.sim.time,
    });
    let opts = RunOptions { checkpoint_every: opts.checkpoint_every, initial_state: Some(info), ..RunOptions::new(out.clone(), opts.progress, opts.case_text.clone()) };
    let elements = p.sim.model.elements.len();
    crate::threads::run_sized(elements, || run_from(&mut p, &opts, Some(cursor), interrupted))
}

/// Whether b's time functions (prescribed motions, loads, absorbing inputs, free-field columns'
/// base motions) take the values the state's took at every time the integrator evaluated them in
/// the first stage: the half steps' ends and middles (velocities at t, accelerations and drives at
/// t − h/2, see `Simulation::kick`; the columns' at their substeps' kicks), time summed step by
/// step as the integrator sums it.
fn same_over_first_stage(a: &Prepared, b: &Prepared) -> std::result::Result<(), String> {
    let (sa, sb) = (&a.sim, &b.sim);
    let count = |what: &str, x: usize, y: usize| if x == y { Ok(()) } else { Err(format!("saved with {x} {what}, this case has {y}")) };
    count("boundary conditions", sa.conditions.len(), sb.conditions.len())?;
    count("loads", sa.loads.len(), sb.loads.len())?;
    count("absorbing edges", sa.absorbing.len(), sb.absorbing.len())?;
    count("free-field sides", sa.free_field.len(), sb.free_field.len())?;
    let differ = sa.conditions.iter().zip(&sb.conditions).any(|(x, y)| x.prescription != y.prescription)
        || sa.loads.iter().zip(&sb.loads).any(|(x, y)| x.function != y.function)
        || sa.absorbing.iter().zip(&sb.absorbing).any(|(x, y)| x.input != y.input)
        || sa.free_field.iter().zip(&sb.free_field).any(|(x, y)| x.column.base() != y.column.base());
    if !differ {
        return Ok(());
    }
    let dt = sa.dt;
    let (mut t, h) = (0.0f64, 0.5 * dt);
    for _ in 0..sa.step {
        for end in [t + 0.5 * dt, t + dt] {
            for (k, (x, y)) in sa.conditions.iter().zip(&sb.conditions).enumerate() {
                let (p, q) = (x.prescription.over_half_step(end, h), y.prescription.over_half_step(end, h));
                if p.0 != q.0 || p.1.to_bits() != q.1.to_bits() {
                    return Err(format!("bc[{k}] (group {}) prescribes {:e} at t = {end:e} s in the first stage, the state's case {:e}: a motion must start after the first stage", y.group, q.1, p.1));
                }
            }
            let functions = sa.loads.iter().map(|l| (Some(&l.function), "load")).zip(sb.loads.iter().map(|l| Some(&l.function)));
            let inputs = sa.absorbing.iter().flat_map(|x| x.input.iter().map(|f| (f.as_ref(), "absorbing"))).zip(sb.absorbing.iter().flat_map(|y| y.input.iter().map(|f| f.as_ref())));
            for ((x, what), y) in functions.chain(inputs) {
                let (p, q) = (x.map(|f| f.at(end - 0.5 * h)), y.map(|f| f.at(end - 0.5 * h)));
                if p.map(f64::to_bits) != q.map(f64::to_bits) {
                    return Err(format!("a {what} time function differs at t = {:e} s in the first stage from the state's case's: a motion must start after the first stage", end - 0.5 * h));
                }
            }
        }
        // The columns' base motions (copies of the base's) at the columns' own substeps.
        for (k, (x, y)) in sa.free_field.iter().zip(&sb.free_field).enumerate() {
            if let Some((d, at, p, q)) = x.column.base_difference(y.column.base(), dt, t) {
                let axis = ["x", "z"][d];
                return Err(format!("free_field[{k}] (group {}) base moves along {axis} with {q:e} at t = {at:e} s in the first stage, the state's case {p:e}: a motion must start after the first stage", y.group));
            }
        }
        t += dt;
    }
    if t.to_bits() != sa.time.to_bits() {
        return Err(format!("the first stage ended at t = {:e} s, not where {} steps of dt end ({t:e} s); the motions cannot be compared over it", sa.time, sa.step));
    }
    Ok(())
}

fn run_from(p: &mut Prepared, opts: &RunOptions, resume: Option<Cursor>, interrupted: &dyn Fn() -> bool) -> Result<serde_json::Value> {
    let out = &opts.out_dir;
    let vtk_dir = out.join("vtk");
    std::fs::create_dir_all(out).map_err(|e| io(out, e))?;
    // A link named vtk would carry the frames out of `out`: it is replaced by a folder.
    if std::fs::symlink_metadata(&vtk_dir).is_ok_and(|m| m.file_type().is_symlink()) {
        std::fs::remove_file(&vtk_dir).map_err(|e| io(&vtk_dir, e))?;
    }
    std::fs::create_dir_all(&vtk_dir).map_err(|e| io(&vtk_dir, e))?;
    clear_outputs(out, resume.as_ref().map(|c| c.frame))?;
    let every = match (opts.checkpoint_every, &resume) {
        (Some(t), _) => checkpoint_steps(t, p.sim.dt)?,
        (None, Some(c)) => c.checkpoint_steps,
        (None, None) => 0,
    };
    let hash = format!("{:x}", Sha256::digest(opts.case_text.as_bytes()));
    let mut pvd = match &resume {
        Some(c) => PvdSeries::with_entries(&out.join("elements.pvd"), c.frames.clone()),
        None => PvdSeries::new(&out.join("elements.pvd")),
    };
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
    let (mut frame, mut stage_reports, origin) = match &resume {
        Some(c) => (c.frame, c.stage_reports.clone(), c.origin),
        None => (0usize, Vec::new(), p.sim.energy().balance()),
    };
    let mut status = "completed".to_string();
    let mut failure: Option<Error> = None;

    let summary = |p: &Prepared, stages: &Vec<serde_json::Value>, status: &str, message: Option<String>, frames: usize, warnings: &[String]| {
        let c = &p.critical;
        let mut v = json!({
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
            "warnings": warnings,
            "motions": p.motions,
            // The names behind the integer codes of the VTK fields and CSV columns.
            "codes": {
                "material": p.sim.model.materials.iter().map(|m| &m.name).collect::<Vec<_>>(),
                "region": p.region_names,
                "stage": p.stages.iter().map(|s| &s.name).collect::<Vec<_>>(),
            },
            "energy": energy_json(&p.sim.energy()),
        });
        if let Some(from) = &opts.initial_state {
            v["initial_state"] = from.clone();
        }
        if let Some(path) = &opts.save_state {
            v["saved_state"] = json!(path.display().to_string());
        }
        v
    };
    let write_summary = |v: &serde_json::Value| {
        let path = out.join("summary.json");
        let mut text = serde_json::to_string_pretty(v).expect("json");
        text.push('\n');
        if v["status"] == "running" {
            let pad = SUMMARY_RESERVE.saturating_sub(text.len());
            text.extend(std::iter::repeat_n(' ', pad));
        }
        // No room for a new file (a full disk): the final summary goes over the reserved one.
        write_atomic(&path, text.as_bytes()).or_else(|e| overwrite_in_place(&path, text.as_bytes()).map_err(|_| e)).map_err(|e| io(&path, e))
    };

    // A frame of the initial state.
    let vtk = p.vtk;
    let frame_out = |sim: &Simulation, frame: &mut usize, pvd: &mut PvdSeries| -> Result<()> {
        if vtk {
            let name = format!("frame_{:05}.vtp", *frame);
            write_frame(sim, &vtk_dir.join(&name))?;
            pvd.add(sim.time, &format!("vtk/{name}")).map_err(|e| io(&out.join("elements.pvd"), e))?;
        }
        *frame += 1;
        Ok(())
    };
    // A summary from the start: a run killed in its first stage still says what it was, and one
    // whose histories cannot be created says why.
    write_summary(&summary(p, &stage_reports, "running", None, frame, resume.as_ref().map_or(&[], |c| &c.warnings)))?;
    let (mut resume, history_state) = match resume {
        Some(mut c) => {
            let h = std::mem::replace(&mut c.histories, HistoryState { last: None, samples: Default::default(), pending: Default::default(), energy_bytes: 0, sensor_bytes: Vec::new() });
            (Some(c), Some(h))
        }
        None => (None, None),
    };
    let mut hist = match open_histories(p, out, history_state) {
        Ok(hist) => hist,
        Err(e) => {
            // The error reported is this one, whether or not the summary can say it too.
            let _ = write_summary(&summary(p, &stage_reports, "failed", Some(e.to_string()), frame, &[]));
            return Err(e);
        }
    };
    if resume.is_none() {
        if let Err(e) = frame_out(&p.sim, &mut frame, &mut pvd).and_then(|()| hist.after_step(p, 0, origin, out)) {
            status = "failed".into();
            failure = Some(e);
        }
    }
    let terminal = std::io::IsTerminal::is_terminal(&std::io::stderr());
    let mut last_line = 0.0;
    let mut last_poll = Instant::now();
    let mut warnings: Vec<String> = resume.as_ref().map_or_else(Vec::new, |c| c.warnings.clone());
    if let Some(c) = &resume {
        bar.set_position(c.progress_position);
    }
    let first_stage = resume.as_ref().map_or(0, |c| c.stage);
    // Once a run (or the run it resumes) has raised the energy alarm it stays quiet.
    let mut energy_alarmed = warnings.iter().any(|w| w.starts_with(ENERGY_ALARM_WARNING));
    let mut energy_scale = 0.0f64;
    if !p.critical.converged && resume.is_none() {
        warnings.push(format!(
            "the largest-frequency estimate for the critical step did not converge in {} Lanczos steps; dt is taken from its upper residual bound (omega_max <= {:.4e} rad/s)",
            p.critical.iterations, p.critical.omega_power
        ));
    }
    'stages: for (k, stage) in p.stages.clone().iter().enumerate().skip(first_stage) {
        if failure.is_some() {
            break;
        }
        let stage_started = Instant::now();
        // A resumed run goes on inside the stage it was in, which it has entered already.
        let (stage_first_step, mut equilibrium, first_step) = match resume.take() {
            Some(c) => (c.stage_first_step, c.equilibrium, c.next_step),
            None => {
                p.enter_stage(stage);
                (p.sim.step, stage.until_unbalanced.map(|_| false), 1)
            }
        };
        bar.set_prefix(stage.name.clone());
        for s in first_step..=stage.steps {
            // An unstable step or a failed write (a full disk) ends the run; summary.json says why.
            let stepped = p.sim.step().and_then(|()| hist.after_step(p, k, origin, out));
            if let Err(e) = stepped.and_then(|()| if p.sim.step % p.frame_every == 0 { frame_out(&p.sim, &mut frame, &mut pvd) } else { Ok(()) }) {
                status = "failed".into();
                failure = Some(e);
                break 'stages;
            }
            if let Some(en) = hist.written_energy.take().filter(|_| !energy_alarmed && p.sim.step >= ENERGY_ALARM_FROM_STEP) {
                if let Some(w) = energy_alarm(&en, origin, p.sim.time, &mut energy_scale) {
                    warnings.push(w);
                    energy_alarmed = true;
                }
            }
            if let Some(target) = stage.until_unbalanced {
                if s % 64 == 0 && p.sim.unbalanced_ratio() < target {
                    equilibrium = Some(true);
                    bar.inc(s % 256);
                    break;
                }
            }
            if s % 256 == 0 {
                bar.inc(256);
                let elapsed = started.elapsed().as_secs_f64();
                if opts.progress && terminal && !bar_shown && elapsed > 2.0 {
                    bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
                    bar_shown = true;
                }
                if opts.progress && !terminal && elapsed - last_line >= PROGRESS_EVERY {
                    last_line = elapsed;
                    let done = bar.position() as f64 / total.max(1) as f64;
                    eprintln!(
                        "exdem: stage {}, step {}/{total} ({:.1} %), t = {:.4} s, {elapsed:.0} s elapsed, about {:.0} s left",
                        stage.name,
                        bar.position(),
                        100.0 * done,
                        p.sim.time,
                        elapsed * (1.0 - done) / done.max(1e-9)
                    );
                }
            }
            // By the clock, not every so many steps: a stage shorter than that, or a large model's
            // slow steps, would leave Ctrl-C (and SIGTERM) unanswered.
            if last_poll.elapsed() >= INTERRUPT_POLL {
                last_poll = Instant::now();
                if interrupted() {
                    status = "interrupted".into();
                    failure = Some(Error::Io(format!("interrupted at step {} (t = {:.6e} s); results so far are in {}", p.sim.step, p.sim.time, out.display())));
                    break 'stages;
                }
            }
            // Last in the step, after every check that could end the stage here.
            if every > 0 && p.sim.step % every == 0 {
                let cursor = hist.state().map(|histories| Cursor {
                    stage: k,
                    next_step: s + 1,
                    stage_first_step,
                    equilibrium,
                    stage_reports: stage_reports.clone(),
                    warnings: warnings.clone(),
                    frame,
                    frames: pvd.entries().to_vec(),
                    origin,
                    progress_position: bar.position(),
                    checkpoint_steps: every,
                    histories,
                    rows: None,
                });
                let saved = cursor.and_then(|cursor| {
                    let state = CheckpointRef { case_text: &opts.case_text, prepared: p, cursor: Some(&cursor) };
                    crate::checkpoint::save(&state, &out.join(CHECKPOINT))
                });
                if let Err(e) = saved {
                    status = "failed".into();
                    failure = Some(e);
                    break 'stages;
                }
            }
        }
        if let (Some(false), Some(target)) = (equilibrium, stage.until_unbalanced) {
            warnings.push(format!(
                "stage {}: until_unbalanced = {target:e} not reached in {} steps (unbalanced ratio {:.3e}); the next stage starts from a state out of equilibrium",
                stage.name,
                stage.steps,
                p.sim.unbalanced_ratio()
            ));
        }
        stage_reports.push(json!({
            "name": stage.name, "steps": p.sim.step - stage_first_step, "end_time": p.sim.time,
            "unbalanced_ratio": p.sim.unbalanced_ratio(), "until_unbalanced": stage.until_unbalanced,
            "equilibrium": equilibrium.map(|r| if r { "reached" } else { "not reached" }),
            "wall_time_s": stage_started.elapsed().as_secs_f64(), "energy": energy_json(&p.sim.energy()),
        }));
        if let Err(e) = write_summary(&summary(p, &stage_reports, "running", None, frame, &warnings)) {
            status = "failed".into();
            failure = Some(e);
            break;
        }
        if let (0, Some(path)) = (k, &opts.save_state) {
            // At the stage boundary: the next stage is not entered (a run from the state enters its own).
            let saved = hist.state().and_then(|histories| {
                let mut rows = vec![read_prefix(&out.join("energy.csv"), histories.energy_bytes)?];
                for (path, &n) in hist.paths.iter().zip(&histories.sensor_bytes) {
                    rows.push(read_prefix(path, n)?);
                }
                let cursor = Cursor {
                    stage: 1,
                    next_step: 1,
                    stage_first_step: p.sim.step,
                    equilibrium: None,
                    stage_reports: stage_reports.clone(),
                    warnings: warnings.clone(),
                    frame,
                    frames: Vec::new(),
                    origin,
                    progress_position: bar.position(),
                    checkpoint_steps: 0,
                    histories,
                    rows: Some(rows),
                };
                crate::checkpoint::save(&CheckpointRef { case_text: &opts.case_text, prepared: p, cursor: Some(&cursor) }, path)
            });
            if let Err(e) = saved {
                status = "failed".into();
                failure = Some(e);
            }
            break;
        }
    }
    bar.finish_and_clear();
    // The last rows, frame and final states, as far as they can be written after a failure too;
    // the first error is the one reported.
    let last_frame = p.sim.step % p.frame_every != 0 || failure.is_some();
    let finished = hist
        .close()
        .and_then(|()| if last_frame { frame_out(&p.sim, &mut frame, &mut pvd) } else { Ok(()) })
        .and_then(|()| write_final_state(&p.sim, &out.join("elements_final.csv")))
        .and_then(|()| write_links(&p.sim, &out.join("links_final.csv")));
    if let (Err(e), None) = (finished, &failure) {
        status = "failed".into();
        failure = Some(e);
    }
    let message = failure.as_ref().map(|e| e.to_string());
    let value = summary(p, &stage_reports, &status, message, frame, &warnings);
    let written = write_summary(&value);
    match (failure, written) {
        (Some(e), _) | (None, Err(e)) => Err(e),
        (None, Ok(())) => Ok(value),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_energy_alarm_rings_once_the_books_are_five_percent_off() {
        let mut scale = 0.0;
        let at = |kinetic: f64, boundary_work: f64| Energy { kinetic, boundary_work, ..Energy::default() };
        // 100 J put in by a boundary and held as kinetic energy: the books close.
        assert_eq!(energy_alarm(&at(100.0, 100.0), 0.0, 1.0, &mut scale), None);
        assert_eq!(scale, 200.0);
        // 4 % of what moved: quiet; 6 % (kinetic energy from nowhere): the alarm, with the numbers.
        assert_eq!(energy_alarm(&at(108.0, 100.0), 0.0, 2.0, &mut scale), None);
        let w = energy_alarm(&at(114.0, 100.0), 0.0, 3.0, &mut scale).expect("alarm");
        assert!(w.starts_with("energy balance error 1.4000e1 J at t = 3.000000e0 s is 6.5 % of the 2.1400e2 J moved so far"), "{w}");
        // A model at rest has moved nothing and is quiet.
        assert_eq!(energy_alarm(&Energy::default(), 0.0, 0.0, &mut 0.0), None);
    }
    use crate::case::CaseFile;
    use crate::checkpoint::{decode, encode};

    /// Every kind of state: yielding bars, softening cracks, broken links, frictional contacts,
    /// a gravity ramp and Rayleigh damping over two stages (see the file's comment).
    const CASE: &str = include_str!("../../../tests/data/checkpoint_case.toml");

    fn prepared() -> Prepared {
        CaseFile::from_toml(CASE).unwrap().prepare().unwrap()
    }

    fn temp_dir(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("exdem-run-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    /// Every file a run writes, by name, but the summary (its wall times differ).
    fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut files = Vec::new();
        for sub in ["", "vtk"] {
            for entry in std::fs::read_dir(dir.join(sub)).unwrap().flatten() {
                let name = format!("{sub}/{}", entry.file_name().to_string_lossy());
                if entry.file_type().unwrap().is_file() && !name.ends_with("summary.json") && !name.ends_with(CHECKPOINT) {
                    files.push((name, std::fs::read(entry.path()).unwrap()));
                }
            }
        }
        files.sort();
        files
    }

    fn model_bytes(p: &Prepared) -> Vec<u8> {
        encode(&CheckpointRef::model(CASE, p)).unwrap()
    }

    #[test]
    fn a_model_restored_from_its_state_steps_on_bit_for_bit() {
        let mut p = prepared();
        p.enter_stage(&p.stages[0].clone());
        p.sim.run(300).unwrap();
        p.enter_stage(&p.stages[1].clone());
        p.sim.run(900).unwrap();
        // The state holds what it must: yielded bars, open cracks, broken links, contacts.
        let lines = p.sim.lines();
        let count = |kind: i32, state: i32| lines.kind.iter().zip(&lines.state).filter(|&(&k, &s)| k == kind && s == state).count();
        assert!(count(2, 1) > 0, "no bar segment has yielded");
        assert!(count(0, 1) > 0, "no cohesive crack is open");
        assert!(p.sim.model.links.broken_count() > 0, "no link has broken");
        assert!(lines.kind.iter().filter(|&&k| k == 1).count() >= 2, "the grains are not in contact");
        let bytes = model_bytes(&p);
        let c: Checkpoint = decode(&bytes, "state").unwrap();
        assert!(!c.is_run() && c.case_text == CASE);
        let mut q = c.prepared;
        assert_eq!(model_bytes(&q), bytes, "the state does not survive a round trip");
        p.sim.run(300).unwrap();
        q.sim.run(300).unwrap();
        assert_eq!(model_bytes(&q), model_bytes(&p), "the restored model stepped on differently");
        assert_eq!(q.sim.energy(), p.sim.energy());
    }

    #[test]
    fn a_resumed_run_ends_with_the_files_of_the_uninterrupted_run() {
        let dir = temp_dir("resume");
        let mut p = prepared();
        // One checkpoint, at step 1,100 (within the second stage), the last before the end.
        let opts = RunOptions { checkpoint_every: Some(1100.0 * p.sim.dt), ..RunOptions::new(dir.clone(), false, CASE.into()) };
        let first = run(&mut p, &opts, &|| false).unwrap();
        let full = outputs(&dir);
        assert!(full.iter().any(|(n, _)| n.ends_with("sensor_grain.csv")) && full.len() > 8, "{:?}", full.iter().map(|f| &f.0).collect::<Vec<_>>());
        // The tail after the checkpoint is redone: rows, frames and final states written after it
        // are cut back and written again, the same.
        let again = resume(&RunOptions::new(dir.clone(), false, String::new()), &|| false).unwrap();
        assert_eq!(again["resumed_from"]["step"], 1100);
        assert_eq!(outputs(&dir), full);
        for key in ["steps", "time", "frames", "energy", "broken_links", "input_sha256", "status", "warnings"] {
            assert_eq!(again[key], first[key], "{key}");
        }
        let stages = |v: &serde_json::Value| v["stages"].as_array().unwrap().iter().map(|s| (s["name"].clone(), s["steps"].clone(), s["energy"].clone())).collect::<Vec<_>>();
        assert_eq!(stages(&again), stages(&first));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_run_interrupted_after_a_checkpoint_resumes_to_the_uninterrupted_files() {
        // Longer, so that the run is still going when it is told to stop (polled every 0.1 s).
        let case = CASE.replace("steps = 1500", "steps = 6000");
        let (full, stopped) = (temp_dir("full"), temp_dir("stopped"));
        let mut p = CaseFile::from_toml(&case).unwrap().prepare().unwrap();
        let every = Some(500.0 * p.sim.dt);
        run(&mut p, &RunOptions::new(full.clone(), false, case.clone()), &|| false).unwrap();
        // Ctrl-C (or SIGTERM) once a checkpoint exists: the stopped run closes its histories and
        // writes a last frame and final states, all of which the resumed run must cut back.
        let mut q = CaseFile::from_toml(&case).unwrap().prepare().unwrap();
        let checkpoint = stopped.join(CHECKPOINT);
        let opts = RunOptions { checkpoint_every: every, ..RunOptions::new(stopped.clone(), false, case.clone()) };
        let err = run(&mut q, &opts, &|| checkpoint.exists()).unwrap_err().to_string();
        assert!(err.starts_with("interrupted at step"), "{err}");
        let again = resume(&RunOptions::new(stopped.clone(), false, String::new()), &|| false).unwrap();
        assert_eq!(again["status"], "completed");
        assert_eq!(outputs(&stopped), outputs(&full));
        for dir in [full, stopped] {
            std::fs::remove_dir_all(dir).unwrap();
        }
    }

    #[test]
    fn a_run_from_another_cases_gravity_state_writes_the_whole_runs_files() {
        let (whole, saver, from) = (temp_dir("whole"), temp_dir("saver"), temp_dir("from"));
        // Case b differs from the saving case only after its first stage: the second stage's
        // length and damping, the frame interval.
        let b = CASE.replace("steps = 1500", "steps = 1200").replace("ratio = 0.02", "ratio = 0.03").replace("frame_interval = 5e-4", "frame_interval = 3e-4");
        let first = run(&mut CaseFile::from_toml(&b).unwrap().prepare().unwrap(), &RunOptions::new(whole.clone(), false, b.clone()), &|| false).unwrap();
        let state = saver.join("state.bin");
        let opts = RunOptions { save_state: Some(state.clone()), ..RunOptions::new(saver.clone(), false, CASE.into()) };
        let saved = run(&mut prepared(), &opts, &|| false).unwrap();
        assert_eq!(saved["steps"], 300, "the saving run stops after its first stage");
        let c: Checkpoint = crate::checkpoint::load(&state).unwrap();
        assert!(c.is_state() && c.prepared.sim.model.links.len() > 100);
        let again = run_from_state(CaseFile::from_toml(&b).unwrap().prepare().unwrap(), &state, &RunOptions::new(from.clone(), false, b.clone()), &|| false).unwrap();
        assert_eq!(again["initial_state"]["step"], 300);
        for key in ["steps", "time", "frames", "energy", "broken_links", "input_sha256", "status", "warnings", "motions"] {
            assert_eq!(again[key], first[key], "{key}");
        }
        // Every file but the series is the whole run's; the frames are those after the first stage.
        let part = same_files_as_whole_run(&from, &whole);
        let frames = |files: &[(String, Vec<u8>)]| files.iter().filter(|(n, _)| n.starts_with("vtk/")).count();
        assert_eq!(frames(&part), frames(&outputs(&whole)) - (1 + 300 / CaseFile::from_toml(&b).unwrap().prepare().unwrap().frame_every as usize));
        assert!(part.iter().any(|(n, _)| n == "/sensor_grain.csv"));
        // What acts in the first stage must be the same: a material, the pull's ramp (it starts at 0 s).
        for (changed, named) in [(CASE.replace("E = 3.0e10", "E = 3.1e10"), "material[0].E = 30000000000.0"), (CASE.replace("value = [0.0, 2.0]", "value = [0.0, 3.0]"), "bc[2] (group rebar.end) prescribes")] {
            let err = run_from_state(CaseFile::from_toml(&changed).unwrap().prepare().unwrap(), &state, &RunOptions::new(from.clone(), false, changed.clone()), &|| false).unwrap_err().to_string();
            assert!(err.starts_with("initial_state = ") && err.contains(named) && !err.contains('\n'), "{err}");
        }
        // A state is not a checkpoint, nor the other way round.
        std::fs::copy(&state, saver.join(CHECKPOINT)).unwrap();
        let err = resume(&RunOptions::new(saver.clone(), false, String::new()), &|| false).unwrap_err().to_string();
        assert!(err.contains("holds a gravity state"), "{err}");
        for dir in [whole, saver, from] {
            std::fs::remove_dir_all(dir).unwrap();
        }
    }

    /// The files of the run from a state in `from`, each (but the series) bit for bit the one of
    /// the whole run in `whole`.
    fn same_files_as_whole_run(from: &Path, whole: &Path) -> Vec<(String, Vec<u8>)> {
        let full: std::collections::BTreeMap<String, Vec<u8>> = outputs(whole).into_iter().collect();
        let part = outputs(from);
        assert!(part.iter().any(|(n, _)| n == "/energy.csv"));
        for (name, bytes) in &part {
            if name != "/elements.pvd" {
                assert!(full.get(name) == Some(bytes), "{name} differs from the whole run's");
            }
        }
        part
    }

    /// A block on an absorbing base with free-field sides; its base motion `input_x` (a table).
    fn free_field_section(input_x: &str) -> String {
        format!(
            r#"title = "free-field section"
material = [{{ name = "rock", E = 1e7, nu = 0.25, rho = 2000, friction_angle = 30, damping_ratio = 0.2 }}]
region = [{{ name = "block", material = "rock", packing = "hexagonal", rectangle = [0.0, 0.0, 0.5, 0.3], radius = 0.025 }}]
group = [
    {{ name = "base", region = "block", box = [-1, -1, 2, 0.03] }}, {{ name = "top", region = "block", box = [-1, 0.2, 2, 1] }},
    {{ name = "left", region = "block", box = [-1, -1, 0.03, 1] }}, {{ name = "right", region = "block", box = [0.47, -1, 2, 1] }},
]
bc = [{{ group = "base", kind = "fixed", dofs = ["z"] }}]
absorbing = [{{ group = "base", normal = "-z", input_x = {input_x} }}]
free_field = [{{ group = "left", normal = "-x" }}, {{ group = "right", normal = "+x" }}]
sensor = [{{ name = "top", group = "top" }}]
stage = [
    {{ name = "gravity", steps = 200, local_damping = 0.5, gravity_ramp = 0.002 }},
    {{ name = "shake", steps = 400, mass_damping = 1.0 }},
]
links = {{ gap_tolerance = 0.01 }}
laws = {{ elastic_wave = {{}}, element_springs = {{}} }}
output = {{ history_interval = 2e-4 }}
"#
        )
    }

    #[test]
    fn a_run_with_free_field_sides_from_a_gravity_state_of_another_motion_writes_the_whole_runs_files() {
        let (whole, saver, from) = (temp_dir("ff-whole"), temp_dir("ff-saver"), temp_dir("ff-from"));
        // The first stage ends near 0.049 s (200 steps); both pulses start after it.
        let a = free_field_section("{ time = [0.06, 0.064, 0.068], value = [0.0, 0.05, 0.0] }");
        let b = free_field_section("{ time = [0.055, 0.059, 0.063], value = [0.0, -0.08, 0.0] }");
        let prepare = |case: &str| CaseFile::from_toml(case).unwrap().prepare().unwrap();
        assert!(200.0 * prepare(&a).sim.dt < 0.055);
        let first = run(&mut prepare(&b), &RunOptions::new(whole.clone(), false, b.clone()), &|| false).unwrap();
        assert!(first["energy"]["radiated"].as_f64().unwrap() > 0.0);
        let state = saver.join("state.bin");
        run(&mut prepare(&a), &RunOptions { save_state: Some(state.clone()), ..RunOptions::new(saver.clone(), false, a.clone()) }, &|| false).unwrap();
        let again = run_from_state(prepare(&b), &state, &RunOptions::new(from.clone(), false, b.clone()), &|| false).unwrap();
        assert_eq!(again["initial_state"]["step"], 200);
        for key in ["steps", "time", "energy", "status", "warnings"] {
            assert_eq!(again[key], first[key], "{key}");
        }
        same_files_as_whole_run(&from, &whole);
        // A motion acting in the first stage is refused.
        let early = free_field_section("{ time = [0.0, 0.004, 0.008], value = [0.0, 0.05, 0.0] }");
        let err = run_from_state(prepare(&early), &state, &RunOptions::new(from.clone(), false, early.clone()), &|| false).unwrap_err().to_string();
        assert!(err.starts_with("initial_state = ") && err.contains("a motion must start after the first stage") && !err.contains('\n'), "{err}");
        for dir in [whole, saver, from] {
            std::fs::remove_dir_all(dir).unwrap();
        }
    }

    #[test]
    fn resume_without_a_checkpoint_or_from_a_model_state_says_why() {
        let dir = temp_dir("none");
        std::fs::create_dir_all(&dir).unwrap();
        let err = resume(&RunOptions::new(dir.clone(), false, String::new()), &|| false).unwrap_err().to_string();
        assert!(err.starts_with("--resume = ") && err.contains("no checkpoint there (checkpoint.bin)"), "{err}");
        crate::checkpoint::save(&CheckpointRef::model(CASE, &prepared()), &dir.join(CHECKPOINT)).unwrap();
        let err = resume(&RunOptions::new(dir.clone(), false, String::new()), &|| false).unwrap_err().to_string();
        assert!(err.contains("not a run's checkpoint"), "{err}");
        let err = checkpoint_steps(f64::NAN, 1e-6).unwrap_err().to_string();
        assert!(err.starts_with("checkpoint_every = NaN: must be"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

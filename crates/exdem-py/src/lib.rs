//! Python bindings of exdem-core: case files in, numpy arrays out. No physics here.

use std::path::PathBuf;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::create_exception;
use pyo3::exceptions::{PyOSError, PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use exdem_core::case::{CaseFile, Prepared};
use exdem_core::run::{resume, run, run_from_state, write_frame, Checkpoint, CheckpointRef, RunOptions};
use exdem_core::simulation::Damping;
use exdem_core::Error;

create_exception!(_core, InputError, PyValueError, "A case or API value breaks a rule; the message names the field, the value and the rule.");
create_exception!(_core, UnstableError, PyRuntimeError, "The time integration blew up; the message says at which step, time and element.");

fn to_py(e: Error) -> PyErr {
    match e {
        Error::Input { .. } => InputError::new_err(e.to_string()),
        Error::Unstable { .. } => UnstableError::new_err(e.to_string()),
        Error::Io(m) => PyOSError::new_err(m),
    }
}

fn parse(text: &str, format: &str) -> PyResult<CaseFile> {
    match format {
        "toml" => CaseFile::from_toml(text),
        "json" => CaseFile::from_json(text),
        other => return Err(PyValueError::new_err(format!("format = {other:?}: must be \"toml\" or \"json\""))),
    }
    .map_err(to_py)
}

fn prepare(text: &str, format: &str) -> PyResult<Prepared> {
    parse(text, format)?.prepare().map_err(to_py)
}

fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    let json = py.import("json")?;
    json.call_method1("loads", (v.to_string(),))
}

/// Run a whole case, writing results to `out_dir`; returns the summary as a dict. With
/// `checkpoint_every` (simulated seconds) it also keeps `out_dir/checkpoint.bin` up to date;
/// with `save_state` it runs the first stage only and saves its end state there; with
/// `initial_state` it starts from such a state (of this case or one differing only after it).
#[pyfunction]
#[pyo3(signature = (text, out_dir, format = "toml", progress = true, checkpoint_every = None, save_state = None, initial_state = None))]
#[allow(clippy::too_many_arguments)]
fn run_case<'py>(
    py: Python<'py>, text: &str, out_dir: PathBuf, format: &str, progress: bool, checkpoint_every: Option<f64>, save_state: Option<PathBuf>, initial_state: Option<PathBuf>,
) -> PyResult<Bound<'py, PyAny>> {
    let mut prepared = prepare(text, format)?;
    let opts = RunOptions { checkpoint_every, save_state, ..RunOptions::new(out_dir, progress, text.to_string()) };
    let summary = match initial_state {
        Some(state) => watched(py, |interrupted| run_from_state(prepared, &state, &opts, interrupted)),
        None => watched(py, |interrupted| run(&mut prepared, &opts, interrupted)),
    }
    .map_err(to_py)?;
    json_to_py(py, &summary)
}

/// The step and time of the gravity state at `path` (an InputError if it is unreadable or not a state).
#[pyfunction]
fn state_info(path: PathBuf) -> PyResult<(u64, f64)> {
    let c: Checkpoint = exdem_core::checkpoint::load(&path).map_err(to_py)?;
    if !c.is_state() {
        return Err(to_py(Error::input("initial_state", path.display(), "not a gravity state (exdem run --save-state writes one)")));
    }
    Ok((c.prepared.sim.step, c.prepared.sim.time))
}

/// Run `work` on a thread of its own while this one watches for Ctrl-C and SIGTERM, whose Python
/// handlers run on the main thread only: a small model steps on exdem's one-thread pool
/// (exdem_core::threads), where `py.check_signals()` would never see them. `work` is handed the
/// flag to poll; it is raised when a handler raised (its exception is not re-raised: the run
/// stops cleanly and its summary says "interrupted").
fn watched<R: Send>(py: Python<'_>, work: impl FnOnce(&(dyn Fn() -> bool + Sync)) -> R + Send) -> R {
    let stop = std::sync::atomic::AtomicBool::new(false);
    let watcher = std::thread::current();
    py.detach(|| {
        std::thread::scope(|s| {
            let worker = s.spawn(|| {
                let result = work(&|| stop.load(std::sync::atomic::Ordering::Relaxed));
                watcher.unpark();
                result
            });
            while !worker.is_finished() {
                std::thread::park_timeout(SIGNAL_SLICE);
                if Python::attach(|py| py.check_signals().is_err()) {
                    stop.store(true, std::sync::atomic::Ordering::Relaxed);
                }
            }
            worker.join().unwrap_or_else(|panic| std::panic::resume_unwind(panic))
        })
    })
}

/// Continue the run whose checkpoint is in `out_dir`; returns the summary as a dict (with
/// `resumed_from`: the step and time of the checkpoint).
#[pyfunction]
#[pyo3(signature = (out_dir, progress = true, checkpoint_every = None))]
fn resume_run<'py>(py: Python<'py>, out_dir: PathBuf, progress: bool, checkpoint_every: Option<f64>) -> PyResult<Bound<'py, PyAny>> {
    let opts = RunOptions { checkpoint_every, ..RunOptions::new(out_dir, progress, String::new()) };
    let summary = watched(py, |interrupted| resume(&opts, interrupted)).map_err(to_py)?;
    json_to_py(py, &summary)
}

/// The case text, step and time of the run checkpoint in `out_dir` (an InputError without one).
#[pyfunction]
fn checkpoint_info(out_dir: PathBuf) -> PyResult<(String, u64, f64)> {
    let c = exdem_core::run::load_checkpoint(&out_dir).map_err(to_py)?;
    Ok((c.case_text, c.prepared.sim.step, c.prepared.sim.time))
}

/// Validate a case and describe the model it builds (elements, links, dt, steps, …).
#[pyfunction]
#[pyo3(signature = (text, format = "toml"))]
fn check_case<'py>(py: Python<'py>, text: &str, format: &str) -> PyResult<Bound<'py, PyDict>> {
    let case = parse(text, format)?;
    // Estimated before the build, which it bounds.
    let size = case.size_estimate();
    let mut p = case.prepare().map_err(to_py)?;
    let d = PyDict::new(py);
    d.set_item("estimated_elements", size.elements)?;
    d.set_item("estimated_memory_gib", size.memory_gib)?;
    let e = &p.sim.model.elements;
    d.set_item("title", &p.title)?;
    d.set_item("elements", e.len())?;
    d.set_item("links", p.sim.model.links.len())?;
    d.set_item("walls", p.sim.model.walls.len())?;
    d.set_item("materials", p.sim.model.materials.len())?;
    d.set_item("groups", p.sim.model.groups.names.clone())?;
    d.set_item("dt", p.sim.dt)?;
    d.set_item("dt_critical", p.critical.dt_critical)?;
    d.set_item("dt_cfl", p.critical.dt_cfl)?;
    d.set_item("power_converged", p.critical.converged)?;
    d.set_item("power_iterations", p.critical.iterations)?;
    d.set_item("omega_power", p.critical.omega_power)?;
    d.set_item("omega_pair", p.critical.omega_pair)?;
    let stages: Vec<(String, u64)> = p.stages.iter().map(|s| (s.name.clone(), s.steps)).collect();
    d.set_item("stages", stages)?;
    let regions: Vec<(String, usize, f64, f64)> = p.regions.iter().map(|(n, s)| (n.clone(), s.count, s.porosity, s.mean_coordination)).collect();
    d.set_item("regions", regions)?;
    // Time steps to estimate the run time: a few untimed first (allocation, the first neighbour
    // search), then batches until half a second has passed, so a loaded machine averages out.
    let total: u64 = p.stages.iter().map(|s| s.steps).sum();
    py.detach(|| p.sim.run(5)).map_err(to_py)?;
    let (mut probe, mut batch) = (0u64, 8u64);
    let started = std::time::Instant::now();
    while started.elapsed().as_secs_f64() < 0.5 && probe < total.max(20) {
        py.detach(|| p.sim.run(batch)).map_err(to_py)?;
        probe += batch;
        batch = (2 * batch).min(4096);
    }
    let per_step = started.elapsed().as_secs_f64() / probe as f64;
    d.set_item("steps", total)?;
    d.set_item("seconds_per_step", per_step)?;
    d.set_item("estimated_run_time_s", per_step * total as f64)?;
    Ok(d)
}

/// A fibre analysis of a rectangular RC section with the model's concrete and steel laws
/// (`exdem_core::verify::rc::member_section`): by default the verification members (0.5 × 0.5 m)
/// at `rows` elements across; a keyword overrides that field. A dict of `nominal_moment` (N·m, at
/// an extreme fibre strain of 0.0035), `yield_moment` (N·m) and `yield_curvature` (1/m).
#[pyfunction]
#[pyo3(signature = (rows, axial = 0.0, *, width = None, depth = None, cover = None, bar_area = None, compressive_strength = None, tensile_strength = None, yield_stress = None, hardening = None))]
#[allow(clippy::too_many_arguments)]
fn rc_section<'py>(
    py: Python<'py>,
    rows: usize,
    axial: f64,
    width: Option<f64>,
    depth: Option<f64>,
    cover: Option<f64>,
    bar_area: Option<f64>,
    compressive_strength: Option<f64>,
    tensile_strength: Option<f64>,
    yield_stress: Option<f64>,
    hardening: Option<f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let mut m = exdem_core::verify::rc::MemberSection::verification(rows.max(1));
    m.width = width.unwrap_or(m.width);
    m.depth = depth.unwrap_or(m.depth);
    m.cover = cover.unwrap_or(m.cover);
    m.bar_area = bar_area.unwrap_or(m.bar_area);
    m.compressive_strength = compressive_strength.unwrap_or(m.compressive_strength);
    m.tensile_strength = tensile_strength.unwrap_or(m.tensile_strength);
    m.yield_stress = yield_stress.unwrap_or(m.yield_stress);
    m.hardening = hardening.unwrap_or(m.hardening);
    let positive = [("width", m.width), ("depth", m.depth), ("cover", m.cover), ("bar_area", m.bar_area), ("compressive_strength", m.compressive_strength), ("tensile_strength", m.tensile_strength), ("yield_stress", m.yield_stress)];
    if let Some((name, v)) = positive.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
        return Err(InputError::new_err(format!("rc_section {name} = {v}: must be a finite number > 0")));
    }
    if rows == 0 || m.cover >= 0.5 * m.depth || !axial.is_finite() {
        return Err(InputError::new_err(format!("rc_section: needs rows >= 1 (got {rows}), cover < depth/2 (got {} and {}) and a finite axial load (got {axial})", m.cover, m.depth)));
    }
    // The band: the element size of a hexagonal packing with `rows` across the depth.
    let r = m.depth / (2.0 * rows as f64);
    m.band = (2.0 * r * 3f64.sqrt() * r).sqrt();
    let (nominal, first_yield) = exdem_core::verify::rc::member_section(&m, axial);
    let d = PyDict::new(py);
    d.set_item("nominal_moment", nominal.moment)?;
    d.set_item("yield_moment", first_yield.map(|y| y.moment))?;
    d.set_item("yield_curvature", first_yield.map(|y| y.curvature))?;
    Ok(d)
}

/// Ids of the engine's verification cases, in order.
#[pyfunction]
fn verify_ids() -> Vec<&'static str> {
    exdem_core::verify::registry().iter().map(|c| c.id).collect()
}

/// Run verification cases (all when `ids` is empty); each result is a dict.
#[pyfunction]
#[pyo3(signature = (ids = Vec::new()))]
fn verify<'py>(py: Python<'py>, ids: Vec<String>) -> PyResult<Vec<Bound<'py, PyDict>>> {
    let registry = exdem_core::verify::registry();
    let known: Vec<&str> = registry.iter().map(|c| c.id).collect();
    for id in &ids {
        if !known.iter().any(|k| k == id || k.starts_with(&format!("{id}."))) {
            return Err(InputError::new_err(format!("verify id = {id}: no such case; known: {}", known.join(", "))));
        }
    }
    let mut out = Vec::new();
    for case in registry.iter().filter(|c| ids.is_empty() || ids.iter().any(|id| c.id == id || c.id.starts_with(&format!("{id}.")))) {
        // Inside exdem's pool of all threads, whatever the case's size (exdem_core::threads).
        let r = py.detach(|| exdem_core::threads::run_sized(usize::MAX, case.run)).map_err(to_py)?;
        let d = PyDict::new(py);
        d.set_item("id", r.id)?;
        d.set_item("measures", r.measures)?;
        d.set_item("reference", r.reference)?;
        d.set_item("source", r.source)?;
        d.set_item("measured", r.measured)?;
        d.set_item("error", r.error)?;
        d.set_item("tolerance", r.tolerance)?;
        d.set_item("passed", r.passed)?;
        let series = PyDict::new(py);
        for (name, values) in r.series {
            series.set_item(name, PyArray1::from_vec(py, values))?;
        }
        d.set_item("series", series)?;
        out.push(d);
    }
    Ok(out)
}

/// How long `Simulation.step` runs between two looks at Python's signals (Ctrl-C).
const SIGNAL_SLICE: std::time::Duration = std::time::Duration::from_millis(100);

/// A model built from a case, stepped from Python, with its state as numpy arrays.
#[pyclass(unsendable, module = "exdem._core")]
struct Simulation {
    p: Prepared,
    /// The case it was built from, kept in its saved state.
    text: String,
}

fn pairs<'py>(py: Python<'py>, v: &[[f64; 2]]) -> PyResult<Bound<'py, PyAny>> {
    let flat: Vec<f64> = v.iter().flat_map(|a| [a[0], a[1]]).collect();
    Ok(PyArray1::from_vec(py, flat).reshape([v.len(), 2])?.into_any())
}

fn read_pairs(name: &str, a: PyReadonlyArray2<f64>, n: usize) -> PyResult<Vec<[f64; 2]>> {
    if a.shape() != [n, 2] {
        return Err(InputError::new_err(format!("{name} shape = {:?}: must be ({n}, 2)", a.shape())));
    }
    let s = a.as_slice()?;
    if let Some(k) = s.iter().position(|v| !v.is_finite()) {
        return Err(InputError::new_err(format!("{name}[{}] = {}: must be finite", k / 2, s[k])));
    }
    Ok(s.chunks(2).map(|c| [c[0], c[1]]).collect())
}

fn read_values(name: &str, a: PyReadonlyArray1<f64>, n: usize) -> PyResult<Vec<f64>> {
    let s = a.as_slice()?;
    if s.len() != n {
        return Err(InputError::new_err(format!("{name} length = {}: must be {n}", s.len())));
    }
    if let Some(k) = s.iter().position(|v| !v.is_finite()) {
        return Err(InputError::new_err(format!("{name}[{k}] = {}: must be finite", s[k])));
    }
    Ok(s.to_vec())
}

#[pymethods]
impl Simulation {
    #[new]
    #[pyo3(signature = (text, format = "toml"))]
    fn new(text: &str, format: &str) -> PyResult<Simulation> {
        Ok(Simulation { p: prepare(text, format)?, text: text.to_string() })
    }

    /// The whole state as checkpoint bytes (the format of `exdem run --checkpoint-every`).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, pyo3::types::PyBytes>> {
        let bytes = exdem_core::checkpoint::encode(&CheckpointRef::model(&self.text, &self.p)).map_err(to_py)?;
        Ok(pyo3::types::PyBytes::new(py, &bytes))
    }

    /// A simulation from checkpoint bytes: `state()`'s, a file's (`name` says which, for
    /// messages), or a run's checkpoint (the model as it was there).
    #[staticmethod]
    #[pyo3(signature = (bytes, name = "state"))]
    fn from_state(bytes: &[u8], name: &str) -> PyResult<Simulation> {
        let c: Checkpoint = exdem_core::checkpoint::decode(bytes, name).map_err(to_py)?;
        Ok(Simulation { p: c.prepared, text: c.case_text })
    }

    /// Write the state to `path` atomically (temporary file, sync, rename).
    fn save(&self, path: PathBuf) -> PyResult<usize> {
        exdem_core::checkpoint::save(&CheckpointRef::model(&self.text, &self.p), &path).map_err(to_py)
    }

    /// A simulation from a file written by `save` (or a run's checkpoint.bin).
    #[staticmethod]
    fn load(path: PathBuf) -> PyResult<Simulation> {
        let c: Checkpoint = exdem_core::checkpoint::load(&path).map_err(to_py)?;
        Ok(Simulation { p: c.prepared, text: c.case_text })
    }

    /// Take `steps` time steps (GIL released). Steps go in slices of at most a tenth of a second,
    /// with Python's signal handlers run between them: Ctrl-C raises KeyboardInterrupt after a
    /// whole step, leaving the state consistent.
    #[pyo3(signature = (steps = 1))]
    fn step(&mut self, py: Python<'_>, steps: u64) -> PyResult<()> {
        let sim = &mut self.p.sim;
        let elements = sim.model.elements.len();
        let mut left = steps;
        while left > 0 {
            let done = py
                .detach(|| {
                    exdem_core::threads::run_sized(elements, || {
                        let started = std::time::Instant::now();
                        let mut done = 0;
                        while done < left && (done == 0 || started.elapsed() < SIGNAL_SLICE) {
                            sim.step()?;
                            done += 1;
                        }
                        Ok(done)
                    })
                })
                .map_err(to_py)?;
            left -= done;
            py.check_signals()?;
        }
        Ok(())
    }

    /// Apply a stage's damping, gravity (or its ramp), breakage and walls (by name) without running it; returns its step count.
    fn use_stage(&mut self, name: &str) -> PyResult<u64> {
        let stage = self.p.stages.iter().find(|s| s.name == name).cloned().ok_or_else(|| {
            let names: Vec<&str> = self.p.stages.iter().map(|s| s.name.as_str()).collect();
            InputError::new_err(format!("stage = {name}: no such stage; defined: {}", names.join(", ")))
        })?;
        self.p.enter_stage(&stage);
        Ok(stage.steps)
    }

    /// Override the integrator damping: mass-proportional α (1/s) and local κ.
    fn set_damping(&mut self, mass_proportional: f64, local: f64) -> PyResult<()> {
        if !(mass_proportional >= 0.0 && mass_proportional.is_finite()) || !(0.0..1.0).contains(&local) {
            return Err(InputError::new_err(format!("damping = ({mass_proportional}, {local}): need α ≥ 0 and 0 ≤ κ < 1")));
        }
        self.p.sim.damping = Damping { mass_proportional, local, ..Default::default() };
        self.p.sim.damping_field = None;
        Ok(())
    }

    #[getter]
    fn time(&self) -> f64 {
        self.p.sim.time
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.p.sim.dt
    }
    #[setter]
    fn set_dt(&mut self, dt: f64) -> PyResult<()> {
        let critical = self.p.critical.dt_critical;
        if !(exdem_core::case::step_advances(dt, critical) && dt <= critical) {
            return Err(InputError::new_err(format!("dt = {dt:e}: must be at most the critical step {critical:.4e} s and at least 1e-15 of it (or of 1 s), so that time advances")));
        }
        self.p.sim.dt = dt;
        Ok(())
    }
    #[getter]
    fn step_count(&self) -> u64 {
        self.p.sim.step
    }
    #[getter]
    fn n(&self) -> usize {
        self.p.sim.model.elements.len()
    }
    #[getter]
    fn position<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pairs(py, &self.p.sim.model.elements.position)
    }
    #[setter]
    fn set_position(&mut self, a: PyReadonlyArray2<f64>) -> PyResult<()> {
        let n = self.n();
        self.p.sim.model.elements.position = read_pairs("position", a, n)?;
        Ok(())
    }
    #[getter]
    fn reference<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pairs(py, &self.p.sim.model.elements.reference)
    }
    #[getter]
    fn velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pairs(py, &self.p.sim.model.elements.velocity)
    }
    #[setter]
    fn set_velocity(&mut self, a: PyReadonlyArray2<f64>) -> PyResult<()> {
        let n = self.n();
        self.p.sim.model.elements.velocity = read_pairs("velocity", a, n)?;
        Ok(())
    }
    #[getter]
    fn rotation<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.rotation)
    }
    #[getter]
    fn angular_velocity<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.angular_velocity)
    }
    #[setter]
    fn set_angular_velocity(&mut self, a: PyReadonlyArray1<f64>) -> PyResult<()> {
        let n = self.n();
        self.p.sim.model.elements.angular_velocity = read_values("angular_velocity", a, n)?;
        Ok(())
    }
    #[getter]
    fn radius<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.radius)
    }
    #[getter]
    fn mass<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.mass)
    }
    #[getter]
    fn inertia<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.inertia)
    }
    /// Prescribed dofs per element as bits: 1 x, 2 z, 4 rotation.
    #[getter]
    fn prescribed<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.prescribed)
    }
    /// Tied element pairs (`[[tie]]`), (k, 2): each pair moves together in all three dofs.
    #[getter]
    fn ties<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let flat: Vec<u32> = self.p.sim.ties.iter().flatten().copied().collect();
        Ok(PyArray1::from_vec(py, flat).reshape([self.p.sim.ties.len(), 2])?.into_any())
    }
    /// K v for the stiffness of all laws linearised about the current state: `translation`
    /// (n, 2) and `rotation` (n) in, the same shapes out (N and N·m per model depth).
    fn stiffness_product<'py>(&mut self, py: Python<'py>, translation: PyReadonlyArray2<f64>, rotation: PyReadonlyArray1<f64>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<f64>>)> {
        let n = self.p.sim.model.elements.len();
        let v = exdem_core::laws::Dofs { translation: read_pairs("translation", translation, n)?, rotation: read_values("rotation", rotation, n)? };
        let y = self.p.sim.stiffness_product(&v);
        let flat: Vec<f64> = y.translation.iter().flat_map(|t| [t[0], t[1]]).collect();
        Ok((PyArray1::from_vec(py, flat).reshape([n, 2])?.into_any(), PyArray1::from_vec(py, y.rotation)))
    }
    #[getter]
    fn area<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.area)
    }
    #[getter]
    fn material<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u32>> {
        PyArray1::from_slice(py, &self.p.sim.model.elements.material)
    }
    #[getter]
    fn force<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        pairs(py, &self.p.sim.forces.translation)
    }
    #[getter]
    fn moment<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, &self.p.sim.forces.rotation)
    }
    /// Link pairs (i, j) as an (n_links, 2) integer array.
    #[getter]
    fn links<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let l = &self.p.sim.model.links;
        let flat: Vec<u32> = l.pairs.iter().flat_map(|p| [p[0], p[1]]).collect();
        Ok(PyArray1::from_vec(py, flat).reshape([l.len(), 2])?.into_any())
    }
    /// State of each link in the order of `links`: 0 intact, 1 damaged, 2 broken.
    #[getter]
    fn link_state<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<u8>> {
        PyArray1::from_vec(py, self.p.sim.model.links.state.iter().map(|&s| s as u8).collect())
    }
    /// Embedded bars (`[[bars]]`), one row per steel segment: a dict of `segments` (n, 2) node
    /// elements, `force` (N, tension positive), `strain`, `state` (0 elastic, 1 yielded,
    /// 2 ruptured); and per bar node `node` (element), `slip` (m) and `bond_stress` (Pa).
    /// `None` without bars.
    fn bars<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some(bars) = self.p.sim.laws.iter().find_map(|l| l.embedded_bars()) else { return Ok(None) };
        let mut lines = exdem_core::laws::LineSet::default();
        self.p.sim.laws.iter().filter(|l| l.embedded_bars().is_some()).for_each(|l| l.lines(&mut lines));
        let d = PyDict::new(py);
        let flat: Vec<u32> = lines.lines.iter().flat_map(|p| [p[0], p[1]]).collect();
        d.set_item("segments", PyArray1::from_vec(py, flat).reshape([lines.lines.len(), 2])?)?;
        d.set_item("force", PyArray1::from_vec(py, bars.segment_forces()))?;
        d.set_item("strain", PyArray1::from_vec(py, bars.segment_strains().to_vec()))?;
        d.set_item("state", PyArray1::from_vec(py, lines.state))?;
        let bond = bars.node_bond();
        d.set_item("node", PyArray1::from_vec(py, bars.nodes().to_vec()))?;
        d.set_item("slip", PyArray1::from_vec(py, bond.iter().map(|b| b[0]).collect()))?;
        d.set_item("bond_stress", PyArray1::from_vec(py, bond.iter().map(|b| b[1]).collect()))?;
        Ok(Some(d))
    }
    /// Active contacts and links as drawn in the output: pairs (n, 2), kind (0 link, 1 contact),
    /// normal force (N per model depth, compression positive).
    fn lines<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyArray1<i32>>, Bound<'py, PyArray1<f64>>)> {
        let set = self.p.sim.lines();
        let flat: Vec<u32> = set.lines.iter().flat_map(|p| [p[0], p[1]]).collect();
        let pairs = PyArray1::from_vec(py, flat).reshape([set.lines.len(), 2])?.into_any();
        Ok((pairs, PyArray1::from_vec(py, set.kind), PyArray1::from_vec(py, set.normal_force)))
    }
    /// Element indices of each named group.
    #[getter]
    fn groups<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let g = &self.p.sim.model.groups;
        for (name, members) in g.names.iter().zip(&g.members) {
            d.set_item(name, PyArray1::from_slice(py, members))?;
        }
        Ok(d)
    }
    /// Energy terms (J per model depth).
    fn energy<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.p.sim.energy();
        let d = PyDict::new(py);
        for (k, v) in [
            ("kinetic", e.kinetic),
            ("gravity_potential", e.gravity_potential),
            ("elastic", e.elastic),
            ("contact_dissipated", e.contact_dissipated),
            ("damping_dissipated", e.damping_dissipated),
            ("fracture_dissipated", e.fracture_dissipated),
            ("plastic_dissipated", e.plastic_dissipated),
            ("boundary_work", e.boundary_work),
            ("radiated", e.radiated),
            ("balance", e.balance()),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }
    /// Σ|F + m g| / Σ|m g| over free dofs: how far from static equilibrium the model is.
    fn unbalanced_ratio(&self) -> f64 {
        self.p.sim.unbalanced_ratio()
    }
    /// Critical time step: ω_max by power iteration, 2/ω_max and the CFL estimate.
    fn critical_step<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.p.sim.critical_step();
        let d = PyDict::new(py);
        d.set_item("omega_power", c.omega_power)?;
        d.set_item("omega_pair", c.omega_pair)?;
        d.set_item("iterations", c.iterations)?;
        d.set_item("converged", c.converged)?;
        d.set_item("dt_critical", c.dt_critical)?;
        d.set_item("dt_cfl", c.dt_cfl)?;
        Ok(d)
    }
    /// Per-element fields of the laws (e.g. the elastic-wave law's b, a, strain, stress) at the
    /// last force evaluation, name → array of one value per element.
    fn element_fields<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        for (name, values) in self.p.sim.element_fields() {
            d.set_item(name, PyArray1::from_vec(py, values))?;
        }
        Ok(d)
    }
    /// Write the current state as one VTK PolyData file.
    fn write_vtk(&self, path: PathBuf) -> PyResult<()> {
        write_frame(&self.p.sim, &path).map_err(to_py)
    }
    /// Stage names and step counts, in order.
    #[getter]
    fn stages(&self) -> Vec<(String, u64)> {
        self.p.stages.iter().map(|s| (s.name.clone(), s.steps)).collect()
    }
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("InputError", m.py().get_type::<InputError>())?;
    m.add("UnstableError", m.py().get_type::<UnstableError>())?;
    m.add_function(wrap_pyfunction!(run_case, m)?)?;
    m.add_function(wrap_pyfunction!(resume_run, m)?)?;
    m.add_function(wrap_pyfunction!(checkpoint_info, m)?)?;
    m.add_function(wrap_pyfunction!(state_info, m)?)?;
    m.add_function(wrap_pyfunction!(check_case, m)?)?;
    m.add_function(wrap_pyfunction!(verify, m)?)?;
    m.add_function(wrap_pyfunction!(verify_ids, m)?)?;
    m.add_function(wrap_pyfunction!(rc_section, m)?)?;
    m.add_class::<Simulation>()?;
    Ok(())
}

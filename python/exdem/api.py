"""The Python API: a simulation object over the Rust engine, its state as numpy arrays.

Interaction laws (selected in the case's ``[laws]`` table):

``element_springs`` — plain DEM contact, active only while two discs overlap.
    Normal force (compression only, N per metre of depth)::

        f_n = max(0, k_n δ + c_n δ̇),   δ = r_i + r_j − |x_j − x_i|,   c_n = 2 ζ √(m_eff k_n)

    with ``k_n = E* l`` by default (``E* = 2 E_i E_j / (E_i + E_j)``, l the model depth) and
    ``m_eff = m_i m_j / (m_i + m_j)``. Tangential force: an incremental spring
    ``f_t += k_s v_t dt`` with the rotation-consistent sliding velocity
    ``v_t = (v_j − v_i)·t − (r_i ω_i + r_j ω_j)``, capped by Coulomb ``|f_t| ≤ μ f_n + c l 2 r_eff``
    (μ = tan φ of the weaker material, ``k_s = shear_ratio · k_n``). Moments ``M_i = r_i f_t``.
    Walls are segments of infinite mass.

``pore_springs`` — Meguro–Hakuno pore springs between linked elements (``[links]``), in
    tension and compression, in parallel with the element springs: ``k_n = c1 E l``,
    ``k_t = c2 G l`` (c1, c2 calibrated from E and ν by default), objective opening
    ``δ = |x_j − x_i| − L0`` and slip ``s = L0 β − a_i ω_i − a_j ω_j``; brittle or softening
    breakage in tension (σ_t w l) and Mohr–Coulomb shear. See docs/theory.md.

Integration: leapfrog (velocity-Verlet form), ``dt = safety · 2/ω_max`` with ω_max from power
iteration on the assembled M⁻¹K. Units: SI throughout (m, s, kg, N, Pa); forces and energies are
per metre of model depth.
"""

from __future__ import annotations

import numbers
import os
import threading
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from . import _core
from .case import load_case, prepare_case


def run(
    case: str | Path | Mapping[str, Any] | None,
    out: str | Path,
    progress: bool = True,
    *,
    checkpoint_every: float | None = None,
    resume: bool = False,
    save_state: str | Path | None = None,
    initial_state: str | Path | None = None,
) -> dict:
    """Run every stage of ``case`` and write results into ``out``; returns the summary dict.

    Writes ``elements.pvd`` + ``vtk/frame_*.vtp`` (ParaView), ``energy.csv``,
    ``sensor_<name>.csv``, ``elements_final.csv``, ``links_final.csv`` (crack map data, see
    :func:`exdem.plots.crack_map`) and ``summary.json`` (with ``motions``: each ground motion's
    source, scale and PGA). Each ground motion of the case is written, before the run, as
    ``motion_<field>.csv`` (``time,acceleration``: model time in s, the delay included, and m/s²).

    ``checkpoint_every`` (simulated seconds): keep ``out/checkpoint.bin`` with the whole state
    of the run, replaced atomically every so often (docs/checkpoint.md). ``resume=True``: go on
    from that checkpoint, so that every output ends as the uninterrupted run's would (the
    summary returned has ``resumed_from``: the checkpoint's step and time). With ``case`` None
    the checkpoint must exist; with a case it must be that case's (else an InputError), and
    without a checkpoint the case runs from the start.

    ``save_state`` (a path): run the first (gravity) stage only and save its end state there,
    atomically. ``initial_state`` (such a path): skip the first stage and start from that state,
    which may be of another case that differs only in what acts after it (motions starting after
    it, later stages, title, frame output; any other difference is an InputError naming the
    field). Every history, frame and final state is then what the whole run writes (bit for bit,
    with the same thread count), but that the first stage's frames are not written; the summary
    has ``initial_state`` (path, step, time, the saving case's ``input_sha256``). See
    docs/checkpoint.md.
    """
    out = Path(out)
    every = None if checkpoint_every is None else _real("checkpoint_every", checkpoint_every)
    if resume and (save_state is not None or initial_state is not None):
        raise _core.InputError("resume = True: a resumed run goes on as it was started; save_state and initial_state are for a new run")
    if resume and case is None:
        return _core.resume_run(str(out), progress=progress, checkpoint_every=every)
    if case is None:
        raise _core.InputError("case = None: give a case, or resume=True to go on from out/checkpoint.bin")
    text, fmt, histories = prepare_case(case)
    if resume and (out / "checkpoint.bin").is_file():
        saved_text = _core.checkpoint_info(str(out))[0]
        if saved_text != text:
            raise _core.InputError(
                f"resume = {out / 'checkpoint.bin'}: the checkpoint is of another case (or of this one before it changed); "
                "run without resume to start afresh"
            )
        return _core.resume_run(str(out), progress=progress, checkpoint_every=every)
    out.mkdir(parents=True, exist_ok=True)
    _write_motion_histories(out, histories)
    return _core.run_case(text, str(out), format=fmt, progress=progress, checkpoint_every=every,
                          save_state=None if save_state is None else str(save_state),
                          initial_state=None if initial_state is None else str(initial_state))


def _write_motion_histories(out: Path, histories: dict) -> None:
    # A motion_*.csv left by an earlier run in this folder would pass for one of this run's; a
    # link of that name is removed too, never written through.
    for stale in list(out.glob("motion_*.csv")) + list(out.glob(".motion_*.csv.tmp")):
        if stale.is_file() or stale.is_symlink():
            stale.unlink()
    for name, (time, accel) in histories.items():
        rows = ["time,acceleration"] + [f"{t!r},{a!r}" for t, a in zip(time.tolist(), accel.tolist())]
        tmp = out / f".{name}.tmp"
        # Created exclusively: a link put in its place meanwhile is an error, not a way out of `out`.
        with os.fdopen(os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644), "w") as f:
            f.write("\n".join(rows) + "\n")
        os.replace(tmp, out / name)  # atomic: a reader never sees half a file; a link there is replaced


def check(case: str | Path | Mapping[str, Any]) -> dict:
    """Validate ``case`` and describe the model: elements, links, dt, steps, estimated run time."""
    text, fmt = load_case(case)
    return _core.check_case(text, format=fmt)


def _selected(case_id: str, ids: list[str]) -> bool:
    return not ids or any(case_id == i or case_id.startswith(i + ".") for i in ids)


def verify(ids: Iterable[str] = ()) -> list[dict]:
    """Run verification cases (all by default, or those whose id or id prefix is given).

    Each result has ``id, measures, reference, source, measured, error, tolerance, passed`` and
    ``series`` (the data behind its figure). Engine cases run first, then the Python-side ones
    (:mod:`exdem.verification`).
    """
    from . import verification

    ids = list(ids)
    engine = list(_core.verify_ids())
    python = verification.all_ids()
    unknown = [i for i in ids if not any(_selected(c, [i]) for c in engine + python)]
    if unknown:
        raise _core.InputError(f"verify id = {unknown[0]}: no such case; known: {', '.join(engine + python)}")
    chosen = [c for c in engine if _selected(c, ids)]
    results = _core.verify(chosen) if chosen else []
    results += [verification.run_case(c) for c in python if _selected(c, ids)]
    return results


def _from_state(state: bytes) -> "Simulation":
    """Unpickle a :class:`Simulation` (see ``Simulation.__reduce__``)."""
    return Simulation._wrap(_core.Simulation.from_state(state, "pickled Simulation"))


def _short(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else f"{text[:57]}..."


def _real(name: str, value) -> float:
    """A real number (int or float, not bool, complex or text), or a one-line InputError."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _core.InputError(f"{name} = {_short(value)}: must be a real number")
    return float(value)


def _real_array(name: str, value, shape: tuple) -> np.ndarray:
    """``value`` as a contiguous float64 array of ``shape``, or a one-line InputError: complex,
    boolean, text or mis-shaped input is refused, never cast."""
    try:
        a = np.asarray(value)
    except (TypeError, ValueError) as e:  # ragged nesting
        raise _core.InputError(f"{name} = {type(value).__name__}: not an array of numbers ({e})") from None
    if a.dtype.kind not in "iuf":
        raise _core.InputError(f"{name} dtype = {a.dtype}: must hold real numbers (int or float)")
    if a.shape != shape:
        raise _core.InputError(f"{name} shape = {a.shape}: must be {shape}")
    return np.ascontiguousarray(a, dtype=np.float64)


class Simulation:
    """A model built from a case, stepped from Python.

    Arrays are numpy copies of the engine's structure-of-arrays state; assign to the writable
    ones (``position``, ``velocity``, ``angular_velocity``) to change the state::

        sim = exdem.Simulation("case.toml")
        sim.use_stage("shake")
        sim.step(1000)
        x = sim.position          # (n, 2) array of [x, z] in metres

    A Simulation belongs to the thread that created it: used from another it raises
    :class:`exdem.InputError` (make one in each thread). Ctrl-C stops :meth:`step` after a whole
    step with KeyboardInterrupt; the state is that step's and stepping can go on.
    """

    def __init__(self, case: str | Path | Mapping[str, Any]):
        text, fmt = load_case(case)
        self._core_sim = _core.Simulation(text, format=fmt)
        self._thread = threading.get_ident()

    @classmethod
    def _wrap(cls, core_sim) -> "Simulation":
        sim = cls.__new__(cls)
        sim._core_sim = core_sim
        sim._thread = threading.get_ident()
        return sim

    def save(self, path: str | Path) -> int:
        """Write the whole state (model, every law's link, crack, bar and contact state, time,
        step, damping and energy sums) to ``path``, atomically; returns its size in bytes.
        :meth:`load` gives back a simulation that steps on bit for bit as this one would. The
        file is the checkpoint format of ``exdem run --checkpoint-every`` (docs/checkpoint.md)."""
        return self._sim.save(str(path))

    @classmethod
    def load(cls, path: str | Path) -> "Simulation":
        """A simulation from a file written by :meth:`save`, or from a run's ``checkpoint.bin``
        (the model as it was there). A file of another exdem version, or a truncated or corrupt
        one, raises :class:`exdem.InputError`."""
        return cls._wrap(_core.Simulation.load(str(path)))

    def __reduce__(self):
        # Pickling (and copy.deepcopy) carries the same bytes as save(); the copy belongs to the
        # thread that unpickles it.
        return (_from_state, (bytes(self._sim.state()),))

    @property
    def _sim(self):
        # The engine's object may be touched only by the thread that made it (it would panic).
        if threading.get_ident() != self._thread:
            raise _core.InputError(
                f"Simulation thread = {threading.get_ident()}: a Simulation is used only from the thread that created it "
                f"({self._thread}); create one Simulation in each thread"
            )
        return self._core_sim

    def step(self, steps: int = 1) -> None:
        """Advance ``steps`` time steps. Raises :class:`exdem.UnstableError` if the run blows up.
        Ctrl-C stops it after a whole step (KeyboardInterrupt; the state stays consistent)."""
        if isinstance(steps, bool) or not isinstance(steps, numbers.Integral):
            raise _core.InputError(f"steps = {_short(steps)}: must be a whole number of steps (an int)")
        if not 0 <= steps < 2**64:
            raise _core.InputError(f"steps = {steps}: must be >= 0 and < 2^64")
        self._sim.step(int(steps))

    def use_stage(self, name: str) -> int:
        """Apply a stage's damping, gravity and active walls; returns the stage's step count."""
        return self._sim.use_stage(name)

    def run_stage(self, name: str) -> None:
        """Apply a stage and run all its steps."""
        self.step(self.use_stage(name))

    def set_damping(self, mass_proportional: float = 0.0, local: float = 0.0) -> None:
        """Integrator damping: force −α m v (α in 1/s) and local non-viscous −κ |F| sign(v)."""
        self._sim.set_damping(_real("mass_proportional", mass_proportional), _real("local", local))

    def energy(self) -> dict:
        """Energy terms (J per metre of depth): kinetic, gravity_potential, elastic,
        contact_dissipated (of which fracture_dissipated went into opening the elastic-wave law's
        softening cracks), damping_dissipated, boundary_work and their balance."""
        return self._sim.energy()

    def element_fields(self) -> dict[str, np.ndarray]:
        """Per-element fields of the laws at the last force evaluation (elastic-wave law: b, a,
        strain_xx/zz/xz, stress_xx/zz/xz, continuum), one value per element."""
        return self._sim.element_fields()

    def unbalanced_ratio(self) -> float:
        """Σ|F + m g| / Σ|m g| over free dofs: 0 at static equilibrium."""
        return self._sim.unbalanced_ratio()

    def critical_step(self) -> dict:
        """ω_max by Lanczos iteration on M⁻¹K, the critical step 2/ω_max and the CFL estimate d_min/v_p."""
        return self._sim.critical_step()

    def write_vtk(self, path: str | Path) -> None:
        """Write the current state as a VTK PolyData (.vtp) file for ParaView."""
        self._sim.write_vtk(str(path))

    @property
    def n(self) -> int:
        """Number of elements."""
        return self._sim.n

    @property
    def time(self) -> float:
        return self._sim.time

    @property
    def dt(self) -> float:
        """Time step (s); may be set to any value up to the critical step."""
        return self._sim.dt

    @dt.setter
    def dt(self, value: float) -> None:
        self._sim.dt = _real("dt", value)

    @property
    def step_count(self) -> int:
        return self._sim.step_count

    @property
    def stages(self) -> list[tuple[str, int]]:
        return self._sim.stages

    @property
    def groups(self) -> dict[str, np.ndarray]:
        """Element indices of each named group (regions are groups too)."""
        return self._sim.groups

    @property
    def position(self) -> np.ndarray:
        """Current centres, (n, 2) as [x, z] (m)."""
        return self._sim.position

    @position.setter
    def position(self, value: np.ndarray) -> None:
        self._sim.position = _real_array("position", value, (self.n, 2))

    @property
    def reference(self) -> np.ndarray:
        """Reference centres X_i, (n, 2) (m)."""
        return self._sim.reference

    @property
    def displacement(self) -> np.ndarray:
        """u = x − X, (n, 2) (m)."""
        return self.position - self.reference

    @property
    def velocity(self) -> np.ndarray:
        """(n, 2) (m/s)."""
        return self._sim.velocity

    @velocity.setter
    def velocity(self, value: np.ndarray) -> None:
        self._sim.velocity = _real_array("velocity", value, (self.n, 2))

    @property
    def rotation(self) -> np.ndarray:
        """Rotation (rad), counter-clockwise with x right and z up."""
        return self._sim.rotation

    @property
    def angular_velocity(self) -> np.ndarray:
        return self._sim.angular_velocity

    @angular_velocity.setter
    def angular_velocity(self, value: np.ndarray) -> None:
        self._sim.angular_velocity = _real_array("angular_velocity", value, (self.n,))

    @property
    def radius(self) -> np.ndarray:
        return self._sim.radius

    @property
    def mass(self) -> np.ndarray:
        """m_i = ρ A_i l (kg)."""
        return self._sim.mass

    @property
    def area(self) -> np.ndarray:
        """Tributary area A_i (m²)."""
        return self._sim.area

    @property
    def material(self) -> np.ndarray:
        return self._sim.material

    @property
    def force(self) -> np.ndarray:
        """Interaction forces of the last evaluation, (n, 2) (N per metre of depth)."""
        return self._sim.force

    @property
    def moment(self) -> np.ndarray:
        return self._sim.moment

    def contacts(self) -> tuple[np.ndarray, np.ndarray]:
        """Element pairs in contact now, (n, 2), and their normal forces (N per metre of depth)."""
        pairs, kind, force = self._sim.lines()
        return pairs[kind == 1], force[kind == 1]

    @property
    def links(self) -> np.ndarray:
        """Linked pairs (i, j) made at set-up, (n_links, 2)."""
        return self._sim.links

    @property
    def link_state(self) -> np.ndarray:
        """State of each link, in the order of :attr:`links`: 0 intact, 1 damaged, 2 broken."""
        return self._sim.link_state

    @property
    def bars(self) -> dict | None:
        """Embedded bars (``[[bars]]``) now, or ``None`` without them: per steel segment
        ``segments`` (n, 2) node elements, ``force`` (N, tension positive), ``strain``, ``state``
        (0 elastic, 1 yielded, 2 ruptured); per bar node ``node`` (element), ``slip`` (m) and
        ``bond_stress`` (Pa)."""
        return self._sim.bars()

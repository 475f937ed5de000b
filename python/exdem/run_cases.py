"""Verification cases of whole seismic runs: what a run records and how its parts work together.

``seismic.recorder``: the sensors' accelerations are filtered before they are decimated to the
output interval (docs/case-format.md, ``[[sensor]]``), so content above the output's Nyquist
frequency does not fold into the record.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from . import api
from .post import read_sensor
from .spectra import response_spectrum
from .verification import case

# The recorder case: a soft block whose base is driven by a 1 Hz burst plus an equally strong
# component at 2.7 × the output's Nyquist frequency; histories every 200 steps.
RECORDER_INTERVAL_STEPS = 200
RECORDER_DURATION = 4.0
RECORDER_DT = 2.5e-4


def _burst(t: np.ndarray, frequency: float, duration: float) -> np.ndarray:
    """A sine under a sin² envelope: zero, with zero slope, at both ends."""
    inside = (t >= 0) & (t <= duration)
    return np.where(inside, np.sin(np.pi * t / duration) ** 2 * np.sin(2 * np.pi * frequency * t), 0.0)


def recorder_case_dict(dt: float | None = None, amplitude: float = 1.0) -> dict:
    """The driven block; without ``dt`` the engine's own step is used."""
    block = {
        "title": "recorder check: a block with a prescribed base acceleration",
        "model": {"gravity": [0.0, 0.0]},
        "material": [{"name": "soft", "E": 1e7, "nu": 0.25, "rho": 2000, "friction_angle": 30}],
        "region": [{"name": "block", "material": "soft", "packing": "hexagonal", "rectangle": [0, 0, 0.5, 0.2], "radius": 0.05}],
        "links": {},
        "laws": {"elastic_wave": {"regions": ["block"]}},
        "group": [{"name": "base", "region": "block", "box": [-1, -1, 2, 0.06]}],
        "sensor": [{"name": "base", "group": "base"}],
        "stage": [{"name": "shaking", "duration": RECORDER_DURATION}],
        "output": {"vtk": False},
    }
    if dt is None:
        return block
    nyquist = 1.0 / (2 * RECORDER_INTERVAL_STEPS * dt)
    t = np.arange(0.0, RECORDER_DURATION + dt, dt / 4)
    value = amplitude * (_burst(t, 1.0, RECORDER_DURATION) + _burst(t, 2.7 * nyquist, RECORDER_DURATION))
    block["bc"] = [
        {"group": "base", "kind": "acceleration", "dofs": ["x"], "table": {"time": t.tolist(), "value": value.tolist()}},
        {"group": "base", "kind": "fixed", "dofs": ["z", "rot"]},
    ]
    block["time"] = {"dt": dt}
    block["output"]["history_interval"] = RECORDER_INTERVAL_STEPS * dt
    return block


@case("seismic.recorder")
def recorder_case() -> dict:
    # A fixed step (below the block's critical one) keeps the case's frequencies the same.
    dt = min(api.Simulation(recorder_case_dict()).dt, RECORDER_DT)
    with tempfile.TemporaryDirectory() as folder:
        api.run(recorder_case_dict(dt), folder, progress=False)
        rec = read_sensor(Path(folder) / "sensor_base.csv")
    t, a = rec["time"], rec["ax"]
    reference = _burst(t, 1.0, RECORDER_DURATION)  # the part of the motion below the output Nyquist
    interval = t[1] - t[0]
    # What an unfiltered sample of the prescribed base would record: the aliased whole motion.
    unfiltered = reference + _burst(t, 2.7 / (2 * interval), RECORDER_DURATION)
    periods = np.geomspace(10 * interval, RECORDER_DURATION / 2, 25)
    psa = response_spectrum(a, interval, periods).psa
    psa_ref = response_spectrum(reference, interval, periods).psa
    history_error = float(np.max(np.abs(a - reference)) / np.max(np.abs(reference)))
    psa_error = float(np.max(np.abs(psa / psa_ref - 1)))
    peak, peak_ref = float(np.max(np.abs(a))), float(np.max(np.abs(reference)))
    unfiltered_error = float(np.max(np.abs(unfiltered - reference)) / peak_ref)
    return {
        "measures": f"sensor on a base driven by a 1 Hz burst plus an equal burst at 2.7 × the output Nyquist "
        f"({2.7 / (2 * interval):.1f} Hz), histories every {RECORDER_INTERVAL_STEPS} steps: the larger of the "
        f"worst history error (relative to the peak; {history_error:.2e}) and the worst 5 % PSA error over "
        f"{periods[0]:.2f}–{periods[-1]:.1f} s ({psa_error:.2e}); unfiltered samples would be off by {unfiltered_error:.2f}",
        "reference": peak_ref, "measured": peak,
        "error": max(history_error, psa_error), "tolerance": 0.01,
        "source": "the 1 Hz part of the prescribed acceleration (content above the output Nyquist cannot be recorded)",
        "series": {"time": t, "recorded": a, "reference": reference, "unfiltered": unfiltered, "periods": periods, "psa": psa, "psa_reference": psa_ref},
    }  # fmt: skip


# The interface case: a concrete block resting on a soft elastic-wave soil layer (fixed base), under
# gravity, plucked sideways and left to sway without damping, on a linked (`[laws.interface]`) and on
# a contact interface. Energy must not grow, and the sway's log decrement must not be negative.
INTERFACE_STEPS = 100_000
INTERFACE_PLUCK = 2e-3  # m/s on every block element: the contact stays far from sliding
INTERFACE_TOLERANCE = 1e-3


def interface_case_dict(coupling: str, safety: float = 0.5) -> dict:
    """The block on the soil layer, ``coupling`` "linked" or "contact"."""
    r = 0.1
    top = 2 * r + 5 * r * 3**0.5  # six hexagonal rows of soil
    block = {
        "title": f"interface energy check: a block on a {coupling} interface",
        "model": {"gravity": [0.0, -9.81]},
        "material": [
            {"name": "clay", "E": 1.17e8, "nu": 0.35, "rho": 1800, "friction_angle": 25, "cohesion": 2e4, "tensile_strength": 1e4},
            {"name": "concrete", "E": 2.5e10, "nu": 0.2, "rho": 2400, "friction_angle": 35, "cohesion": 5e6, "tensile_strength": 2.5e6},
        ],
        "region": [
            {"name": "soil", "material": "clay", "packing": "hexagonal", "rectangle": [0, 0, 4.0, top], "radius": r},
            {"name": "block", "material": "concrete", "packing": "hexagonal", "rectangle": [1.5, top, 2.5, top + 0.6], "radius": r},
        ],
        "links": {"gap_tolerance": 0.05},
        "laws": {"elastic_wave": {"regions": ["soil"], "rotation_tie": 1.0}, "pore_springs": {"regions": ["block"]}, "element_springs": {"linked_pairs": "skip"}},
        "group": [{"name": "base", "box": [-1, -1, 5, 1.2 * r]}],
        "bc": [{"group": "base", "kind": "fixed", "dofs": ["x", "z", "rot"]}],
        "time": {"safety": safety},
        "stage": [{"name": "gravity", "duration": 0.3, "local_damping": 0.7, "until_unbalanced": 1e-7}, {"name": "free", "duration": 1.0}],
        "output": {"vtk": False},
    }
    if coupling == "linked":
        block["laws"]["interface"] = {"between": [["block", "soil"]]}
    return block


def _pluck(coupling: str) -> dict:
    """Energy growth (of the pluck's kinetic energy) and damping ratio of the free sway."""
    sim = api.Simulation(interface_case_dict(coupling))
    sim.run_stage("gravity")
    sim.use_stage("free")
    g = sim.groups["block"]
    v = sim.velocity
    v[g, 0] += INTERFACE_PLUCK
    sim.velocity = v
    e0 = sim.energy()
    mechanical = lambda e: e["kinetic"] + e["gravity_potential"] + e["elastic"]  # noqa: E731
    every = 100
    t, x, mech = [], [], []
    for _ in range(INTERFACE_STEPS // every):
        sim.step(every)
        e = sim.energy()
        t.append(sim.time)
        x.append(float(sim.displacement[g, 0].mean()))
        mech.append(mechanical(e))
    t, x, mech = np.array(t), np.array(x), np.array(mech)
    sway = x - x.mean()
    peaks = np.flatnonzero((sway[1:-1] > sway[:-2]) & (sway[1:-1] >= sway[2:]) & (sway[1:-1] > 0)) + 1
    # Log decrement over all cycles: ζ = ln(A_0/A_n) / (2π n).
    zeta = float(np.log(sway[peaks[0]] / sway[peaks[-1]]) / (2 * np.pi * (len(peaks) - 1))) if len(peaks) > 2 else -1.0
    growth = (mech - mechanical(e0)) / e0["kinetic"]
    frequency = float((len(peaks) - 1) / (t[peaks[-1]] - t[peaks[0]])) if len(peaks) > 2 else 0.0
    return {"growth": float(growth.max()), "zeta": zeta, "frequency": frequency, "time": t, "sway": x, "energy_growth": growth, "dt": sim.dt}


@case("seismic.interface_energy")
def interface_energy_case() -> dict:
    linked, contact = _pluck("linked"), _pluck("contact")
    worst = max(linked["growth"], contact["growth"], -linked["zeta"], -contact["zeta"])
    return {
        "measures": f"free sway of a concrete block on a soft elastic-wave layer, {INTERFACE_STEPS} undamped steps "
        f"(dt {linked['dt']:.2e} s): largest rise of kinetic + potential + elastic energy over the pluck's kinetic energy "
        f"(linked {linked['growth']:.1e}, contact {contact['growth']:.1e}) and −ζ of the sway's log decrement "
        f"(ζ linked {linked['zeta']:.2e}, contact {contact['zeta']:.2e}; sway {linked['frequency']:.2f} and {contact['frequency']:.2f} Hz)",
        "reference": 0.0, "measured": worst,
        "error": max(worst, 0.0), "tolerance": INTERFACE_TOLERANCE,
        "source": "energy conservation of an undamped system: no growth, ζ ≥ 0",
        "series": {"time": linked["time"], "sway_linked": linked["sway"], "sway_contact": contact["sway"],
                   "growth_linked": linked["energy_growth"], "growth_contact": contact["energy_growth"]},
    }  # fmt: skip

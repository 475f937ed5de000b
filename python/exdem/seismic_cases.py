"""Verification cases of the ground-motion readers and the response-spectrum solver.

They need test-only reference packages (eqsig, obspy); when one is missing the case fails and
says which package to install — it never passes without its reference.
"""

from __future__ import annotations

import importlib
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np

from . import motion as gm
from . import spectra
from .verification import case

SPECTRUM_PERIODS = np.geomspace(0.02, 5.0, 30)
KNET_TEST_FILE = "io/nied/tests/data/test.knet"


def _reference(package: str, pin: str):
    """Import a reference package, or return the failed-case dict that says it is missing."""
    try:
        return importlib.import_module(package), None
    except ImportError:
        return None, {
            "measures": f"reference package {package} is not installed (pip install {pin}); the case cannot run",
            "reference": float("nan"), "source": pin, "measured": float("nan"),
            "error": float("inf"), "tolerance": 0.0,
        }  # fmt: skip


def eqsig_psa(acceleration, dt: float, periods) -> np.ndarray:
    """PSA = ω² max|u| from eqsig's Nigam–Jennings response histories (its own spectrum function
    replaces short periods by the PGA, so the peak is taken here from the raw response)."""
    from eqsig import sdof

    u, _, _ = sdof.nigam_and_jennings_response(acceleration, dt, periods, 0.05)
    return (2 * np.pi / np.asarray(periods)) ** 2 * np.max(np.abs(u), axis=1)


@case("seismic.spectrum")
def spectrum_case() -> dict:
    _, missing = _reference("eqsig", "eqsig==1.2.17")
    if missing:
        return missing
    worst = (-1.0, None)
    per_period = np.zeros(SPECTRUM_PERIODS.size)
    shown = {}
    farfield = [r for r in gm.fema_p695_records() if r["record_set"] == "farfield"]
    for r in farfield:
        for comp in sorted(r["components"]):
            m = gm.fema_p695(r["rsn"], comp)
            ours = spectra.response_spectrum(m.acceleration, m.dt, SPECTRUM_PERIODS).psa
            ref = eqsig_psa(m.acceleration, m.dt, SPECTRUM_PERIODS)
            err = np.abs(ours / ref - 1)
            per_period = np.maximum(per_period, err)
            k = int(np.argmax(err))
            if err[k] > worst[0]:
                worst = (float(err[k]), (r["rsn"], comp, SPECTRUM_PERIODS[k], ours[k], ref[k]))
            if r["rsn"] == 1111 and comp == "a":
                shown = {"psa": ours, "psa_reference": ref}
    rsn, comp, period, ours_k, ref_k = worst[1]
    return {
        "measures": f"worst relative difference of 5 %-damped PSA, {len(farfield) * 2} FEMA P695 far-field components × "
        f"{SPECTRUM_PERIODS.size} periods 0.02–5 s (worst: RSN {rsn}{comp}, T = {period:.3g} s)",
        "reference": float(ref_k), "measured": float(ours_k), "error": worst[0], "tolerance": 5e-3,
        "source": "eqsig 1.2.17 Nigam–Jennings response (independent implementation), peak taken over the samples",
        "series": {"periods": SPECTRUM_PERIODS, "worst_per_period": per_period, **shown},
    }  # fmt: skip


@dataclass(frozen=True)
class Malformed:
    """A broken record file: its name, its text, how to read it, and the line the error must name."""

    name: str
    text: str
    reader: Callable[[Path], gm.Motion]
    line: int


def _knet_lines(counts) -> list[str]:
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "good.EW"
        gm.write_knet(p, counts)
        return p.read_text().splitlines()


def _at2_lines(values_g, dt: float, header_style: str = "NGA-West2", per_line: int = 5) -> list[str]:
    """An .AT2 text written here from the PEER layout (not by exdem's writer)."""
    npts = len(values_g)
    fourth = f"NPTS= {npts:6d}, DT= {dt:8.4f} SEC" if header_style == "NGA-West2" else f"{npts:8d} {dt:10.4f}    NPTS, DT"
    lines = ["PEER NGA STRONG MOTION DATABASE RECORD", "Test Event, 1/1/2000, Test Station, 090",
             "ACCELERATION TIME SERIES IN UNITS OF G", fourth]  # fmt: skip
    for i in range(0, npts, per_line):
        lines.append("".join(f"{v:15.7E}" for v in values_g[i : i + per_line]))
    return lines


def _csv_lines(values, dt: float, unit: str) -> list[str]:
    return [f"time (s),acceleration ({unit})"] + [f"{k * dt!r},{v!r}" for k, v in enumerate(np.asarray(values).tolist())]


def malformed_files() -> list[Malformed]:
    counts = np.arange(-40, 40, dtype=np.int64) * 1000  # 80 samples = 0.8 s at 100 Hz
    kn = _knet_lines(counts)
    at = _at2_lines(np.linspace(-0.1, 0.1, 23), 0.01)
    cs = _csv_lines(np.linspace(-1, 1, 10), 0.01, "gal")

    def edit(lines, k, new):  # k is 1-based; new None deletes the line
        out = list(lines)
        if new is None:
            del out[k - 1]
        else:
            out[k - 1] = new
        return "\n".join(out) + "\n"

    def csv(p):
        return gm.read_csv(p, "gal")

    n_kn = len(kn)
    return [
        Malformed("knet_truncated.EW", "\n".join(kn[:-2]) + "\n", gm.read_knet, n_kn - 2),
        Malformed("knet_non_numeric.EW", edit(kn, 20, kn[19].replace("1000", "1O00", 1)), gm.read_knet, 20),
        Malformed("knet_missing_scale.EW", edit(kn, 14, None), gm.read_knet, 14),
        Malformed("knet_bad_scale.EW", edit(kn, 14, "Scale Factor      2000/8388608"), gm.read_knet, 14),
        Malformed("knet_short_line.EW", edit(kn, 19, "    1000     2000"), gm.read_knet, 19),
        Malformed("knet_bad_frequency.EW", edit(kn, 11, "Sampling Freq(Hz) fastHz"), gm.read_knet, 11),
        Malformed("at2_truncated.AT2", "\n".join(at[:-1]) + "\n", gm.read_at2, len(at) - 1),
        Malformed("at2_wrong_npts.AT2", edit(at, 4, "NPTS=     20, DT=   0.0100 SEC"), gm.read_at2, 9),
        Malformed("at2_non_numeric.AT2", edit(at, 6, at[5][:20] + "x" + at[5][21:]), gm.read_at2, 6),
        Malformed("at2_missing_header.AT2", edit(at, 3, None), gm.read_at2, 3),
        Malformed("at2_no_npts.AT2", edit(at, 4, "DT= 0.01"), gm.read_at2, 4),
        Malformed("at2_header_only.AT2", "\n".join(at[:3]) + "\n", gm.read_at2, 4),
        Malformed("csv_non_numeric.csv", edit(cs, 5, "0.04,abc"), csv, 5),
        Malformed("csv_three_columns.csv", edit(cs, 4, "0.03,1.0,2.0"), csv, 4),
        Malformed("csv_uneven_step.csv", edit(cs, 7, "0.0575,0.5"), csv, 7),
        Malformed("csv_missing_value.csv", edit(cs, 3, "0.02"), csv, 3),
    ]


def check_malformed(f: Malformed, folder: Path) -> str | None:
    """None when reading ``f`` raises a one-line MotionFileError naming the file and the line;
    otherwise what went wrong instead."""
    path = folder / f.name
    path.write_text(f.text)
    try:
        f.reader(path)
    except gm.MotionFileError as e:
        msg = str(e)
        if "\n" in msg:
            return f"{f.name}: message spans lines: {msg!r}"
        if not msg.startswith(f"{path}:{f.line}: "):
            return f"{f.name}: expected '{path}:{f.line}: …', got {msg!r}"
        return None
    except Exception as e:  # any other exception is a reader bug the case must report
        return f"{f.name}: {type(e).__name__}: {e}"
    return f"{f.name}: read without an error"


def roundtrips(folder: Path) -> list[tuple[str, float]]:
    """(what, largest relative difference) for known arrays written in each published format."""
    rng = np.random.default_rng(5)
    out = []
    counts = rng.integers(-(2**22), 2**22, size=1001)  # 10.01 s at 100 Hz; one sample over Duration × fs
    p = folder / "roundtrip.NS"
    gm.write_knet(p, counts, fs=100.0, direction="N-S", Station_Code="RTR001")
    m = gm.read_knet(p)
    gal = counts * (2000.0 / 8388608.0)
    expected = (gal - gal.mean()) * 0.01
    ok = m.dt == 0.01 and m.component == "N-S" and m.metadata["station"] == "RTR001"
    out.append(("K-NET counts → m/s²", _rel(m.acceleration, expected) if ok else float("inf")))

    values_g = np.array([float(f"{x:.7E}") for x in rng.normal(0, 0.2, 997)])
    for style in ("NGA-West2", "NGA"):
        p = folder / f"roundtrip_{style}.AT2"
        p.write_text("\n".join(_at2_lines(values_g, 0.005, style, per_line=5 if style == "NGA-West2" else 4)) + "\n")
        m = gm.read_at2(p)
        ok = m.dt == 0.005 and m.npts == values_g.size
        out.append((f"AT2 ({style} header) g → m/s²", _rel(m.acceleration, values_g * gm.G) if ok else float("inf")))
    m = gm.Motion(0.005, values_g * gm.G)
    p = folder / "written.AT2"
    gm.write_at2(p, m)
    out.append(("AT2 written by exdem, read back", _rel(gm.read_at2(p).acceleration, m.acceleration)))

    for unit in ("gal", "g", "m/s2"):
        values = rng.normal(0, 100.0 if unit == "gal" else 0.3, 500)
        p = folder / f"roundtrip_{unit.replace('/', '_')}.csv"
        p.write_text("\n".join(_csv_lines(values, 0.02, unit)) + "\n")
        m = gm.read_csv(p, unit)
        ok = abs(m.dt - 0.02) <= 1e-15 and m.npts == values.size
        out.append((f"CSV in {unit} → m/s²", _rel(m.acceleration, values * gm.UNITS[unit]) if ok else float("inf")))
    return out


def _rel(a, b) -> float:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return float("inf")
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def knet_against_obspy(obspy) -> tuple[float, gm.Motion, np.ndarray]:
    """Relative difference between exdem's reading of obspy's K-NET test record and obspy's own
    (counts × calib in m/s², mean removed here)."""
    path = Path(obspy.__file__).parent / KNET_TEST_FILE
    ours = gm.read_knet(path)
    tr = obspy.read(str(path))[0]
    theirs = tr.data * tr.stats.calib
    theirs = theirs - theirs.mean()
    same_axis = abs(ours.dt - tr.stats.delta) < 1e-12 and ours.metadata["station"] == tr.stats.station
    return (_rel(ours.acceleration, theirs) if same_axis else float("inf")), ours, theirs


@case("seismic.readers")
def readers_case() -> dict:
    obspy, missing = _reference("obspy", "obspy==1.5.1")
    if missing:
        return missing
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        trips = roundtrips(folder)
        broken = malformed_files()
        problems = [p for p in (check_malformed(f, folder) for f in broken) if p]
    knet_err, ours, theirs = knet_against_obspy(obspy)
    worst_trip = max(e for _, e in trips)
    error = max(worst_trip, knet_err, len(problems))
    detail = "; ".join(problems) if problems else "each gave a one-line file:line error"
    return {
        "measures": f"largest relative difference: {len(trips)} format/unit round trips ({worst_trip:.1e}) and "
        f"obspy's reading of K-NET AKT013 ({knet_err:.1e}); plus 1 per malformed file without a one-line "
        f"file:line error ({len(broken)} malformed files: {detail})",
        "reference": 0.0, "measured": float(error), "error": float(error), "tolerance": 1e-15,
        "source": "the published layouts (NIED K-NET ASCII, PEER NGA .AT2, two-column CSV); obspy 1.5.1 K-NET reader",
        "series": {"time": ours.time, "exdem": ours.acceleration, "obspy": theirs,
                   "roundtrip_names": [n for n, _ in trips], "roundtrip_errors": np.array([e for _, e in trips])},
    }  # fmt: skip

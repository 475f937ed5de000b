"""Ground-motion readers, the FEMA P695 records and record processing."""

import json
from pathlib import Path

import numpy as np
import pytest

import exdem
from exdem import InputError, motion
from exdem.seismic_cases import check_malformed, knet_against_obspy, malformed_files, roundtrips
from exdem.verification import run_case


def test_knet_reader_against_obspy():
    import obspy  # test-only reference: a missing package fails, never skips

    err, m, _ = knet_against_obspy(obspy)
    assert err < 1e-15
    assert (m.dt, m.npts, m.component) == (0.01, 5900, "E-W")
    assert m.metadata["station"] == "AKT013" and m.metadata["magnitude"] == 5.9
    # NIED's header PGA is of the offset-free record, rounded to 0.001 gal.
    assert abs(m.pga * 100 - m.metadata["pga_gal_header"]) < 5e-4


@pytest.mark.parametrize("case_id,package", [("seismic.spectrum", "eqsig"), ("seismic.readers", "obspy")])
def test_case_fails_when_its_reference_is_missing(case_id, package, monkeypatch):
    monkeypatch.setitem(__import__("sys").modules, package, None)  # makes `import package` fail
    r = run_case(case_id)
    assert not r["passed"] and package in r["measures"]


def test_readers_case_passes():
    r = run_case("seismic.readers")
    assert r["passed"], r["measures"]


@pytest.mark.parametrize("broken", malformed_files(), ids=lambda f: f.name)
def test_malformed_file_gives_one_line_error(broken, tmp_path):
    assert check_malformed(broken, tmp_path) is None


def test_roundtrips_are_exact(tmp_path):
    for what, err in roundtrips(tmp_path):
        assert err == 0.0, what


def test_csv_writer_roundtrip_and_read_dispatch(tmp_path):
    m = motion.Motion(0.01, np.sin(np.arange(300) * 0.1) * 2.0, "H1")
    p = tmp_path / "m.csv"
    motion.write_csv(p, m, unit="gal")
    back = motion.read(p, unit="gal")
    assert np.max(np.abs(back.acceleration - m.acceleration)) <= 1e-15 * m.pga
    with pytest.raises(InputError, match="unit"):
        motion.read(p)
    with pytest.raises(InputError, match="unit = 'ft/s2'"):
        motion.read_csv(p, "ft/s2")
    k = tmp_path / "rec.UD"
    motion.write_knet(k, np.arange(100, dtype=np.int64), direction="U-D")
    assert motion.read(k).component == "U-D"
    (tmp_path / "x.txt").write_text("hello\n")
    with pytest.raises(motion.MotionFileError, match=r"x.txt:1: unknown record format"):
        motion.read(tmp_path / "x.txt")


def test_fema_p695_kobe_nishi_akashi():
    m = motion.fema_p695(1111, "a")
    meta = m.metadata
    assert (meta["event"], meta["year"], meta["station"]) == ("Kobe, Japan", 1995, "Nishi-Akashi")
    assert (meta["magnitude"], meta["distance_km"], meta["record_set"]) == (6.9, 7.1, "farfield")
    assert m.component == "KOBE/NIS000" and m.dt == 0.01
    # PEER's PGA (of the larger component, two digits) against the record's own peak.
    b = motion.fema_p695(1111, "b")
    assert max(m.pga, b.pga) / motion.G == pytest.approx(meta["pga_g"], abs=0.005)
    n = motion.fema_p695(1111, "a", normalized=True)
    assert n.pga / m.pga == pytest.approx(meta["normalization_factor"], rel=1e-3)


def test_fema_p695_catalogue():
    records = motion.fema_p695_records()
    sets = [r["record_set"] for r in records]
    assert sets.count("farfield") == 22 and sets.count("nearfield_pulse") == 14 and sets.count("nearfield_no_pulse") == 14
    assert len({r["rsn"] for r in records}) == len(records)
    assert all(set(r["components"]) == {"a", "b"} for r in records)
    with pytest.raises(InputError, match="rsn = 99999"):
        motion.fema_p695(99999)
    with pytest.raises(InputError, match="component = 'c'"):
        motion.fema_p695(1111, "c")


def sine(freq, dt=0.005, n=4000, amp=1.0):
    return motion.Motion(dt, amp * np.sin(2 * np.pi * freq * np.arange(n) * dt), "H")


def test_scale_to_pga():
    m = motion.fema_p695(1111)
    s = m.scaled_to_pga(0.8, unit="g")
    assert s.pga == pytest.approx(0.8 * motion.G, rel=1e-14)
    assert s.scaled_to_pga(300, unit="gal").pga == pytest.approx(3.0, rel=1e-14)
    assert m.scaled_to_pga(2.5).pga == pytest.approx(2.5, rel=1e-14)  # SI unless told
    assert m.scaled_to_pga("0.8g").pga == pytest.approx(0.8 * motion.G, rel=1e-14)
    assert "scaled by" in s.metadata["processing"][-1] and "processing" not in m.metadata
    with pytest.raises(InputError, match="pga = -1"):
        m.scaled_to_pga(-1)


def test_baseline_polynomial_removes_a_displacement_drift():
    dt, n = 0.01, 2001
    tau = np.arange(n) / (n - 1)
    clean = sine(2.0, dt, n).acceleration * np.sin(np.pi * tau) ** 2  # starts and ends at rest
    drift = 0.02 + 0.05 * tau  # an offset and a linear trend in acceleration: a cubic in displacement
    m = motion.Motion(dt, clean + drift)
    fixed = m.baseline_corrected("polynomial", order=3)
    assert np.max(np.abs(fixed.acceleration - clean)) < 2e-3 * np.max(np.abs(clean))
    assert abs(fixed.displacement()[-1]) < 1e-2 * abs(m.displacement()[-1])
    lin = motion.Motion(dt, drift).baseline_corrected("linear")
    assert np.max(np.abs(lin.acceleration)) < 1e-14
    mean = m.baseline_corrected("mean")
    assert abs(mean.acceleration.mean()) < 1e-15
    with pytest.raises(InputError, match="baseline method"):
        m.baseline_corrected("spline")


def _amplitude_phase(m, freq, core):
    """Amplitude and phase (rad) of the ``freq`` component of a motion over the ``core`` samples."""
    t = m.time[core]
    z = 2 / t.size * np.sum(m.acceleration[core] * np.exp(-2j * np.pi * freq * t))
    return abs(z), np.angle(z * 1j)  # phase 0 for a sine


@pytest.mark.parametrize("freq", [0.3, 5.0, 30.0, 60.0])
def test_bandpass_is_zero_phase_with_the_squared_butterworth_gain(freq):
    from scipy.signal import butter, sosfreqz

    m = sine(freq, n=8000)
    out = m.bandpassed(1.0, 20.0)
    sos = butter(4, [1.0, 20.0], btype="bandpass", fs=1 / m.dt, output="sos")
    gain = abs(sosfreqz(sos, worN=[freq], fs=1 / m.dt)[1][0]) ** 2  # forward and backward
    k = int(round(4.0 / (freq * m.dt)))  # whole periods inside the core, away from the ends
    core = slice(2000, 2000 + k * max(1, 4000 // k))
    amp, phase = _amplitude_phase(out, freq, core)
    assert amp == pytest.approx(gain, rel=2e-2, abs=2e-4)
    if gain > 0.5:
        assert abs(phase) < 1e-3


def test_bandpass_bad_corners():
    with pytest.raises(InputError, match="Nyquist"):
        sine(5.0).bandpassed(1.0, 150.0)
    with pytest.raises(InputError, match="below the high corner"):
        sine(5.0).bandpassed(10.0, 5.0)


def test_resample_up_is_linear_interpolation_and_down_is_anti_aliased():
    m = sine(2.0, dt=0.01, n=1000)
    up = m.resampled(0.001)
    assert np.allclose(up.acceleration, np.interp(up.time, m.time, m.acceleration), rtol=0, atol=1e-15)
    assert up.time[-1] <= m.time[-1] + 1e-12
    # 40 Hz at dt = 0.005 s, resampled to dt = 0.02 s (Nyquist 25 Hz): would alias to 10 Hz.
    fast = sine(40.0, dt=0.005, n=4000).resampled(0.02)
    assert np.max(np.abs(fast.acceleration[50:-50])) < 1e-3
    slow = sine(2.0, dt=0.005, n=4000).resampled(0.02)
    assert np.max(np.abs(slow.acceleration[50:-50])) == pytest.approx(1.0, rel=5e-3)


def test_motion_pair():
    h, v = sine(2.0), sine(3.0, amp=0.5)
    pair = motion.MotionPair(h, v).scaled_to_pga("0.4 g")
    assert pair.horizontal.pga == pytest.approx(0.4 * motion.G)
    assert pair.vertical.pga / pair.horizontal.pga == pytest.approx(0.5, rel=1e-3)
    filtered = pair.apply(lambda m: m.bandpassed(0.5, 20.0))
    assert filtered.dt == pair.dt
    with pytest.raises(InputError, match="one time axis"):
        motion.MotionPair(h, sine(2.0, n=100))
    shifted = motion.Motion(h.dt, v.acceleration[:3000], "V", t0=5.0)
    cut = motion.aligned_pair(h, shifted)
    assert cut.horizontal.t0 == pytest.approx(5.0) and cut.horizontal.npts == cut.vertical.npts


def test_fema_pair_with_knet_vertical_style_processing():
    """The typical chain on a real record: baseline, band-pass, resample, scale."""
    m = motion.fema_p695(1111).baseline_corrected().bandpassed(0.1, 25.0).resampled(0.002).scaled_to_pga(0.6, unit="g")
    assert m.dt == 0.002 and m.pga == pytest.approx(0.6 * motion.G)
    assert len(m.metadata["processing"]) == 4
    assert Path(m.metadata["source"].split()[0]).name  # a source is stated


def test_case_files_take_ground_motions_by_record_number(tmp_path):
    from conftest import small_case

    from exdem.case import load_case
    from exdem.motion import fema_p695

    bc = {"group": "block", "kind": "acceleration", "dofs": ["x"],
          "motion": {"fema_p695": 1111, "component": "a", "pga": 3.0, "start": 0.0, "duration": 2.0}}
    text, fmt = load_case(small_case(wall=[], group=[], sensor=[], bc=[bc], model={"gravity": [0, 0]}))
    assert fmt == "json"
    table = json.loads(text)["bc"][0]["table"]
    a = np.array(table["value"])
    assert abs(np.abs(a).max() - 3.0) < 1e-12
    assert table["time"][-1] <= 2.0 + 1e-9
    record = fema_p695(1111, "a")
    assert table["time"][1] - table["time"][0] == pytest.approx(record.dt)
    # The prescribed block follows the record: its velocity is the integral of the table.
    sim = exdem.Simulation(small_case(wall=[], group=[], sensor=[], bc=[bc], model={"gravity": [0, 0]}))
    steps = int(1.0 / sim.dt)
    sim.step(steps)
    t = np.array(table["time"])
    expected = np.interp(sim.time, t, np.concatenate([[0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(t))]))
    assert sim.velocity[0, 0] == pytest.approx(expected, abs=2e-3 * np.abs(a).max())


def test_bad_motion_spec_names_the_field():
    from conftest import small_case

    from exdem.case import load_case

    bc = {"group": "block", "kind": "acceleration", "dofs": ["x"], "motion": {"fema_p695": 1111, "pgaa": 3.0}}
    with pytest.raises(exdem.InputError, match=r"bc\[0\]\.motion\.pgaa"):
        load_case(small_case(bc=[bc]))

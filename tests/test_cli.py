"""The exdem command: --version, check, verify --json, run."""

import json
import re

import pytest

import exdem
from conftest import ROOT

CONTRACT = {"id", "measures", "reference", "source", "measured", "error", "tolerance", "passed"}


def test_version(cli):
    r = cli("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"exdem {exdem.__version__}"


def test_check_prints_the_model_summary(cli):
    r = cli("check", ROOT / "examples" / "granular_column" / "case.toml")
    assert r.returncode == 0, r.stderr
    for word in ("elements:", "dt:", "critical", "CFL", "steps:", "estimated run time"):
        assert word in r.stdout, word


def test_verify_json_is_one_object_per_case(cli):
    r = cli("verify", "dem.critical_dt", "dem.collision_energy", "--json")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert [row["id"] for row in rows] == ["dem.collision_energy", "dem.critical_dt"]
    for row in rows:
        assert set(row) == CONTRACT
        assert row["passed"] is True and row["error"] <= row["tolerance"]


def test_verify_unknown_id_is_an_error(cli):
    r = cli("verify", "dem.nope")
    assert r.returncode == 2 and "no such case" in r.stderr


# Targets measured and not met, each with its reason (docs/verification.md). The test fails if
# any other case fails, and also if one of these starts passing, so the list stays true.
# Cases whose targets are not met (docs/verification.md says why); none at present. wave.fracture
# left this list with the Lanczos critical step: its clean split depends on the brittle cascade's
# order (docs/verification.md, "wave.fracture").
KNOWN_UNMET: dict[str, str] = {}


def _case_ids():
    from exdem import _core, verification

    return list(_core.verify_ids()) + verification.all_ids()


def test_verification_ids_cover_the_named_cases():
    assert {"dem.collision_energy", "dem.restitution", "dem.incline", "dem.energy_drift", "dem.critical_dt",
            "seismic.recorder", "seismic.interface_energy", "seismic.ssi_linear",
            "rc.portal_pushover", "rc.portal_period", "rc.portal_stiffness"} <= set(_case_ids())  # fmt: skip
    assert set(KNOWN_UNMET) <= set(_case_ids())


# One test per case, so that a parallel run (pytest -n) spreads them over the cores.
@pytest.mark.parametrize("case_id", _case_ids())
def test_verification_case(case_id):
    (row,) = [r for r in exdem.verify([case_id]) if r["id"] == case_id]
    if case_id in KNOWN_UNMET:
        assert not row["passed"], f"{case_id} now passes: take it off KNOWN_UNMET"
    else:
        assert row["passed"], {k: row[k] for k in ("measures", "measured", "reference", "error", "tolerance")}


def test_bench_json_reports_speeds(cli):
    r = cli("bench", "--sizes", "20", "--steps", "20", "--threads", "1", "--json")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    assert row["elements"] == 400 and row["contacts"] > 1000 and row["threads"] == 1
    assert row["particle_steps_per_s"] > 0 and row["interaction_steps_per_s"] > row["particle_steps_per_s"]


def test_check_warns_about_touching_regions_without_links(cli):
    r = cli("check", ROOT / "tests" / "data" / "unlinked_layers.toml")
    assert r.returncode == 0, r.stderr
    assert "warning: regions lower and upper touch but share no link" in r.stdout
    r = cli("check", ROOT / "examples" / "site_response" / "case.toml")
    # The demo's only warnings: its refined clay's top row (r = 0.25 m) stops 0.071 m below the
    # surface (its cell areas end at the outline), and three hexagonal rows (r = 0.1 m) fill 0.55
    # of the beam's 0.6 m, so its top discs stop 0.053 m below the outline (nothing rests on it).
    warnings = sorted(line for line in r.stdout.splitlines() if line.startswith("warning"))
    assert len(warnings) == 2, warnings
    assert warnings[0].startswith("warning: region clay: its discs reach z = 14.93 m at the top"), warnings
    assert warnings[1].startswith("warning: region frame: its discs reach z = 18.7 m at the top"), warnings


def test_check_prints_the_size_estimated_before_building(cli):
    r = cli("check", ROOT / "examples" / "site_response" / "case.toml")
    assert r.returncode == 0, r.stderr
    estimate = re.search(r"estimated from the geometry before building: about (\d+) elements, (\d+) MiB", r.stdout)
    built = re.search(r"^elements: (\d+)", r.stdout, re.M)
    assert estimate and built, r.stdout
    # Lattice regions cut by outlines and pits: the estimate from areas is within 10 % here.
    assert abs(int(estimate[1]) / int(built[1]) - 1) < 0.1 and int(estimate[2]) >= 1


def test_bench_runs_the_elastic_wave_problem(cli):
    r = cli("bench", "--problem", "hex_elastic_wave", "--gradient", "corrected", "--sizes", "20", "--steps", "20", "--threads", "1", "--json")
    assert r.returncode == 0, r.stderr
    row = json.loads(r.stdout.splitlines()[0])
    # 20 × 20 discs, odd rows one short; each links to its (up to) six neighbours.
    assert row["problem"] == "hex_elastic_wave:corrected" and row["elements"] == 390
    assert 2.5 * row["elements"] < row["contacts"] < 3 * row["elements"] and row["particle_steps_per_s"] > 0

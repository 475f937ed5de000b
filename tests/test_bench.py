"""`exdem bench`: the shared bonded benchmark runs for every law and reports its fields (the
speeds themselves are measured by hand, docs/benchmarks.md, never asserted here)."""

import json

LAWS = {"element-springs", "pore-spring", "elastic-wave-paper", "elastic-wave-conservative"}


def test_bench_json_has_one_row_per_law_with_positive_figures(cli):
    r = cli("bench", "--json", "--sizes", "10", "--steps", "5", "--threads", "1")
    assert r.returncode == 0, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    assert {row["law"] for row in rows} == LAWS and len(rows) == 4
    for row in rows:
        assert row["n"] == 100 and row["threads"] == 1 and row["steps"] == 5, row
        # An nx × nz hexagonal lattice has 3 nx nz − 2 nx − 2 nz + 1 neighbour pairs, all of them
        # contacts (element springs) or links (the bonded laws): 298,305 at 316 × 316 as the peers.
        assert row["links"] == 261, row
        for field in ("particle_steps_per_s", "link_steps_per_s", "peak_rss_mb"):
            assert isinstance(row[field], float) and row[field] > 0, (field, row)
        assert row["broken_links"] == 0 and row["dt"] == 1e-5, row


def test_bench_table_and_law_choice(cli):
    r = cli("bench", "--law", "pore-spring", "elastic-wave-paper", "--sizes", "6", "--steps", "3", "--threads", "1")
    assert r.returncode == 0, r.stderr
    lines = r.stdout.splitlines()
    assert lines[0].split()[:3] == ["law", "n", "links"] and [line.split()[0] for line in lines[1:]] == ["pore-spring", "elastic-wave-paper"]


def test_bench_refuses_mismatched_steps(cli):
    r = cli("bench", "--sizes", "6", "8", "--steps", "3", "4", "5")
    assert r.returncode == 2 and "--steps: give one count or one per size (2), not 3" in r.stderr

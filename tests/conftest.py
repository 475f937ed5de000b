import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXDEM = Path(sys.executable).parent / "exdem"


def run_cli(*args, timeout=300, **kw):
    """Run the installed `exdem` command; returns the CompletedProcess (text mode)."""
    return subprocess.run([str(EXDEM), *map(str, args)], capture_output=True, text=True, timeout=timeout, **kw)


@pytest.fixture
def cli():
    return run_cli


def small_case(**overrides):
    """A small valid case as a dict: a hexagonal block resting on a floor wall."""
    case = {
        "title": "block on a floor",
        "material": [{"name": "rock", "E": 1e7, "nu": 0.25, "rho": 2000, "friction_angle": 30, "damping_ratio": 0.2}],
        "region": [{"name": "block", "material": "rock", "packing": "hexagonal", "rectangle": [0, 0, 0.5, 0.3], "radius": 0.025}],
        "wall": [{"name": "floor", "from": [-1, 0], "to": [2, 0], "material": "rock"}],
        "group": [{"name": "top", "region": "block", "box": [-1, 0.2, 2, 1]}],
        "sensor": [{"name": "top", "group": "top"}],
        "stage": [{"name": "settle", "steps": 400, "local_damping": 0.5}],
    }
    case.update(overrides)
    return case


def long_case(**overrides):
    """The small case with one stage of 10 million steps for tests that stop a run by a signal.
    Local damping settles the block and it stays: undamped, its discs roll off the floor after
    ~2.6 s of model time, which a fast machine reaches before the signal."""
    return small_case(stage=[{"name": "long", "steps": 10_000_000, "local_damping": 0.5}], **overrides)


@pytest.fixture(scope="module")
def dask_cluster():
    """A local Dask cluster of 2 single-threaded worker processes on loopback, one engine thread
    each, shared by a test module's sweeps: (cluster, client)."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
                      env={"RAYON_NUM_THREADS": "1"}) as c, Client(c) as client:  # fmt: skip
        yield c, client

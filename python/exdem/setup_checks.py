"""Set-up checks of ``exdem check``: geometry a case builds that is valid input but rarely what
the user meant: a structure floating above what should carry it, regions that touch without a
link, side groups that take only some of the element rows (tied sides of different counts are
refused by the engine), a packing that stops short of its outline. Each warning gives the
numbers behind it.
"""

from __future__ import annotations

import json
import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .api import Simulation
from .case import load_case

# Pairs whose gap is below this fraction of r_i + r_j count as touching.
TOUCH = 0.05


def case_document(case: str | Path | Mapping[str, Any]) -> dict:
    """The case as a dict (ground motions resolved), whatever form it was given in."""
    text, fmt = load_case(case)
    return json.loads(text) if fmt == "json" else tomllib.loads(text)


def setup_warnings(case: Mapping[str, Any], sim: Simulation | None = None) -> list[str]:
    sim = Simulation(case) if sim is None else sim
    regions = [r["name"] for r in case.get("region", [])]
    names = regions + [m["name"] for m in case.get("member", [])]
    # Between packed layers only: a member resting on the soil by contact is a design choice.
    out = unlinked_neighbours(sim, regions) if len(sim.links) else []
    out += outline_shortfall(case, sim)
    out += floating_bodies(case, sim, names)
    out += partial_rows(case, sim, names)
    out += rolling_surface(case, sim, names)
    return out


def rolling_surface(case: Mapping[str, Any], sim: Simulation, names: list[str]) -> list[str]:
    """Elements of the elastic-wave law touching elements of another law while the rotation tie
    is off: the law puts no moment on a disc's own rotation, so contact or link shear spins the
    surface discs and what stands on them rolls (docs/theory.md, "Structure on soil")."""
    wave = case.get("laws", {}).get("elastic_wave")
    if wave is None or wave.get("enabled", True) is False or float(wave.get("rotation_tie", 0.0)) > 0:
        return []
    continuum = wave.get("regions", names)
    inside = np.zeros(sim.n, bool)
    for name in continuum:
        if name in sim.groups:
            inside[sim.groups[name]] = True
    pairs = _touching_pairs(sim)
    across = pairs[inside[pairs[:, 0]] != inside[pairs[:, 1]]] if len(pairs) else pairs
    if len(across) == 0 or inside.all():
        return []
    return [f"{len(across)} pair(s) of elements touch across the edge of the elastic-wave regions ({', '.join(continuum)}) with "
            "laws.elastic_wave.rotation_tie = 0: contact or link shear spins the continuum's surface discs and what rests on them "
            "rolls; set rotation_tie = 1"]  # fmt: skip


def unlinked_neighbours(sim: Simulation, regions: list[str]) -> list[str]:
    """Regions that touch but share no link: with a continuum law they would not hold together
    (e.g. a lattice layer whose first row sits too far above the layer below)."""
    groups, links, pos, r = sim.groups, sim.links, sim.position, sim.radius
    owner = np.full(sim.n, -1)
    for k, name in enumerate(regions):
        owner[groups[name]] = k
    pairs = {tuple(sorted(p)) for p in owner[links].tolist() if p[0] != p[1]} if len(links) else set()
    out = []
    for a in range(len(regions)):
        for b in range(a + 1, len(regions)):
            ia, ib = groups[regions[a]], groups[regions[b]]
            # Outlines that touch leave at most about 2r + √3 r between the nearest centres.
            reach = 4.0 * max(r[ia].max(), r[ib].max())
            lo_a, hi_a, lo_b, hi_b = pos[ia].min(0), pos[ia].max(0), pos[ib].min(0), pos[ib].max(0)
            touching = np.all(lo_a - reach <= hi_b) and np.all(lo_b - reach <= hi_a)
            if touching and (a, b) not in pairs:
                out.append(f"regions {regions[a]} and {regions[b]} touch but share no link; raise links.gap_tolerance if they should hold together")
    return out


def _outline(region: Mapping[str, Any]) -> np.ndarray | None:
    if "rectangle" in region:
        x0, z0, x1, z1 = region["rectangle"]
        return np.array([[x0, z0], [x1, z1]], dtype=float)
    if "polygon" in region:
        p = np.asarray(region["polygon"], dtype=float)
        return np.array([p.min(0), p.max(0)])
    return None


def outline_shortfall(case: Mapping[str, Any], sim: Simulation) -> list[str]:
    """A packed region whose discs stop short of its outline's extent by more than a tenth of
    their radius: a structure placed on the outline's top would float above the discs."""
    out = []
    pos, r = sim.position, sim.radius
    for region in case.get("region", []):
        box = _outline(region)
        idx = sim.groups.get(region["name"])
        if box is None or idx is None or len(idx) == 0:
            continue
        lo, hi = (pos[idx] - r[idx, None]).min(0), (pos[idx] + r[idx, None]).max(0)
        for side, gap in (("top", box[1, 1] - hi[1]), ("bottom", lo[1] - box[0, 1]), ("right", box[1, 0] - hi[0]), ("left", lo[0] - box[0, 0])):
            if gap > 0.1 * r[idx].mean():
                edge = hi[1] if side == "top" else lo[1] if side == "bottom" else hi[0] if side == "right" else lo[0]
                axis = "z" if side in ("top", "bottom") else "x"
                given = box[1, 1] if side == "top" else box[0, 1] if side == "bottom" else box[1, 0] if side == "right" else box[0, 0]
                out.append(f"region {region['name']}: its discs reach {axis} = {edge:.4g} m at the {side}, {gap:.3g} m short of its outline ({axis} = {given:.4g} m); "
                           "what is placed on the outline does not touch them")  # fmt: skip
    return out


def _touching_pairs(sim: Simulation) -> np.ndarray:
    pos, r = sim.position, sim.radius
    tree = cKDTree(pos)
    pairs = tree.query_pairs(2.0 * (1 + TOUCH) * r.max(), output_type="ndarray")
    if len(pairs) == 0:
        return pairs.reshape(0, 2)
    gap = np.linalg.norm(pos[pairs[:, 0]] - pos[pairs[:, 1]], axis=1) - r[pairs].sum(1)
    return pairs[gap <= TOUCH * r[pairs].sum(1)]


def _on_walls(case: Mapping[str, Any], sim: Simulation) -> np.ndarray:
    pos, r = sim.position, sim.radius
    on = np.zeros(sim.n, bool)
    for w in case.get("wall", []):
        a, b = np.asarray(w["from"], float), np.asarray(w["to"], float)
        t = np.clip(((pos - a) @ (b - a)) / max((b - a) @ (b - a), 1e-300), 0, 1)
        on |= np.linalg.norm(pos - (a + t[:, None] * (b - a)), axis=1) <= r * (1 + TOUCH)
    return on


def floating_bodies(case: Mapping[str, Any], sim: Simulation, names: list[str]) -> list[str]:
    """Bodies of two or more elements (joined by links or touching) that nothing holds: no
    prescribed dof, wall, absorbing edge or free-field side. Under gravity they fall."""
    if not np.any(np.asarray(case.get("model", {}).get("gravity", [0.0, -9.81]), float)):
        return []
    edges = np.concatenate([np.asarray(sim.links, dtype=np.int64).reshape(-1, 2), _touching_pairs(sim)])
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(sim.n, sim.n))
    count, label = connected_components(graph, directed=False)
    held = (np.asarray(sim._sim.prescribed) != 0) | _on_walls(case, sim)
    for side in case.get("absorbing", []) + case.get("free_field", []):
        held[sim.groups[side["group"]]] = True
    for bars in case.get("bars", []):  # bar nodes hang on their concrete by bond, not by links
        held[sim.groups[bars["name"]]] = True
    owner = np.full(sim.n, "", dtype=object)
    for name in names:
        owner[sim.groups[name]] = name
    out = []
    pos, r = sim.position, sim.radius
    for body in range(count):
        idx = np.flatnonzero(label == body)
        # A lone grain of a loose packing settles onto its neighbours: only bodies are reported.
        if held[idx].any() or len(idx) < 2:
            continue
        others = np.flatnonzero(label != body)
        where = ", ".join(sorted({str(o) for o in owner[idx] if o})) or "elements"
        text = f"{where}: {len(idx)} element(s) rest on nothing that holds them (no link, contact, wall or fixed dof below)"
        if len(others):
            lowest = idx[np.argmin(pos[idx, 1] - r[idx])]
            d, j = cKDTree(pos[others]).query(pos[lowest])
            text += f"; the nearest other element is {d - r[lowest] - r[others[j]]:.3g} m from its lowest element at ({pos[lowest, 0]:.4g}, {pos[lowest, 1]:.4g})"
        out.append(text)
    return out


def _rows(z: np.ndarray, spacing: float) -> np.ndarray:
    """Distinct row heights (elements within a tenth of a spacing share a row)."""
    z = np.sort(z)
    if len(z) == 0:
        return z
    starts = np.concatenate([[True], np.diff(z) > 0.1 * spacing])
    return z[starts]


def _side_groups(case: Mapping[str, Any]) -> list[tuple[str, str]]:
    sides = [(f"tie[{k}].{end}", t[end]) for k, t in enumerate(case.get("tie", [])) for end in ("a", "b")]
    sides += [(f"free_field[{k}]", f["group"]) for k, f in enumerate(case.get("free_field", []))]
    sides += [(f"absorbing[{k}]", a["group"]) for k, a in enumerate(case.get("absorbing", [])) if a.get("normal") in ("-x", "+x")]
    return sides


def partial_rows(case: Mapping[str, Any], sim: Simulation, names: list[str]) -> list[str]:
    """A side group (tie, free field, lateral absorbing edge) missing some element rows over its
    height: with offset rows a box edge between two columns takes every other row."""
    out = []
    pos, r = sim.position, sim.radius
    for field, group in _side_groups(case):
        idx = sim.groups.get(group)
        if idx is None or len(idx) == 0:
            continue
        spacing = r[idx].mean()
        zmin, zmax = pos[idx, 1].min() - 0.1 * spacing, pos[idx, 1].max() + 0.1 * spacing
        hosts = [sim.groups[n] for n in names if np.intersect1d(sim.groups[n], idx).size]
        host = np.unique(np.concatenate(hosts)) if hosts else idx
        host = host[(pos[host, 1] >= zmin) & (pos[host, 1] <= zmax)]
        all_rows, own_rows = _rows(pos[host, 1], spacing), _rows(pos[idx, 1], spacing)
        if len(own_rows) < len(all_rows):
            out.append(f"{field}: group {group} has elements on {len(own_rows)} of the {len(all_rows)} element rows between z = {zmin:.4g} and {zmax:.4g} m; "
                       "a side group should take every row (widen its box past the next column)")  # fmt: skip
    return out

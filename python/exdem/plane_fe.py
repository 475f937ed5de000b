"""A small plane-stress or plane-strain finite-element model, the independent reference of the structural
verification cases (``rc.portal_period``, ``rc.portal_stiffness``): biquadratic (9-node Lagrange)
quadrilaterals on a tensor grid over an outline made of axis-aligned rectangles, with straight
bars as 3-node quadratic trusses along grid lines (perfect bond). Consistent masses; the
stiffness and mass are scipy sparse matrices on the free dofs.

Nine-node elements rather than four-node ones because the references are members in bending:
a bilinear element locks in shear there, a biquadratic one reproduces a linear bending
stress exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse
import scipy.sparse.linalg

_GAUSS = (np.array([-np.sqrt(0.6), 0.0, np.sqrt(0.6)]), np.array([5.0, 8.0, 5.0]) / 9.0)


def _lagrange(xi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The three quadratic Lagrange functions on [-1, 1] (nodes -1, 0, 1) and their derivatives,
    shape (3, len(xi))."""
    n = np.array([xi * (xi - 1) / 2, 1 - xi**2, xi * (xi + 1) / 2])
    dn = np.array([xi - 0.5, -2 * xi, xi + 0.5])
    return n, dn


def _grid(breaks, h, size=None) -> np.ndarray:
    """Cell edges: every break kept, each interval cut into equal cells of at most its size
    (`size(lo, hi)`, else h)."""
    b = np.unique(np.asarray(breaks, float))
    edges = [b[0]]
    for lo, hi in zip(b[:-1], b[1:]):
        step = size(lo, hi) if size else h
        k = max(int(np.ceil((hi - lo) / step - 1e-9)), 1)
        edges.extend(lo + (hi - lo) * np.arange(1, k + 1) / k)
    return np.array(edges)


@dataclass
class Mesh:
    nodes: np.ndarray  # (n, 2)
    cells: np.ndarray  # (c, 9) node indices, local node 3 j + i at (ξ_i, η_j)
    size: np.ndarray  # (c, 2) cell widths in x and z


def rectangles_mesh(rectangles: list[tuple[float, float, float, float]], h, x_lines=(), z_lines=()) -> Mesh:
    """A mesh of the union of the rectangles (x0, z0, x1, z1), with grid lines through every
    rectangle edge and through ``x_lines``/``z_lines`` (where bars run). `h` is the largest cell
    size, or one per rectangle: an interval of the grid takes the least size of the rectangles
    spanning it in that direction (so a fine part's lines run across the rest of the grid)."""
    sizes = np.broadcast_to(np.asarray(h, float), (len(rectangles),))

    def size(axis: int):
        def of(lo, hi):
            spanning = [s for r, s in zip(rectangles, sizes) if r[axis] <= lo + 1e-9 and r[axis + 2] >= hi - 1e-9]
            return min(spanning, default=sizes.max())

        return of

    xs = _grid([r[0] for r in rectangles] + [r[2] for r in rectangles] + list(x_lines), sizes.max(), size(0))
    zs = _grid([r[1] for r in rectangles] + [r[3] for r in rectangles] + list(z_lines), sizes.max(), size(1))
    # Node grid: cell edges and midpoints.
    xn = np.sort(np.concatenate([xs, 0.5 * (xs[:-1] + xs[1:])]))
    zn = np.sort(np.concatenate([zs, 0.5 * (zs[:-1] + zs[1:])]))
    cx, cz = 0.5 * (xs[:-1] + xs[1:]), 0.5 * (zs[:-1] + zs[1:])
    inside = np.zeros((len(cz), len(cx)), bool)
    for x0, z0, x1, z1 in rectangles:
        inside |= ((cz[:, None] > z0) & (cz[:, None] < z1)) & ((cx[None, :] > x0) & (cx[None, :] < x1))
    cj, ci = np.nonzero(inside)
    a = np.arange(3)
    gi = 2 * ci[:, None, None] + a[None, None, :]  # (c, j, i)
    gj = 2 * cj[:, None, None] + a[None, :, None]
    flat = (gj * len(xn) + gi).reshape(len(ci), 9)
    used, cells = np.unique(flat, return_inverse=True)
    nodes = np.column_stack([xn[used % len(xn)], zn[used // len(xn)]])
    size = np.column_stack([xs[ci + 1] - xs[ci], zs[cj + 1] - zs[cj]])
    return Mesh(nodes, cells.reshape(len(ci), 9), size)


def _assemble(rows: list, cols: list, vals: list, n: int) -> scipy.sparse.csr_matrix:
    return scipy.sparse.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(n, n)).tocsr()


def elasticity(young, poisson, plane: str = "stress") -> np.ndarray:
    """The 3 × 3 elasticity matrices (σxx, σzz, τxz from εxx, εzz, γxz) of plane stress or plane
    strain, one per value of `young`, `poisson` (broadcast): shape (..., 3, 3)."""
    e, v = np.broadcast_arrays(np.asarray(young, float), np.asarray(poisson, float))
    d = np.zeros(e.shape + (3, 3))
    if plane == "stress":
        f = e / (1 - v**2)
        d[..., 0, 0] = d[..., 1, 1] = f
        d[..., 0, 1] = d[..., 1, 0] = f * v
        d[..., 2, 2] = f * (1 - v) / 2
    elif plane == "strain":
        f = e / ((1 + v) * (1 - 2 * v))
        d[..., 0, 0] = d[..., 1, 1] = f * (1 - v)
        d[..., 0, 1] = d[..., 1, 0] = f * v
        d[..., 2, 2] = f * (1 - 2 * v) / 2
    else:
        raise ValueError(f"plane = {plane!r}: 'stress' or 'strain'")
    return d


def continuum(mesh: Mesh, young, poisson, thickness: float, density, plane: str = "stress"):
    """Stiffness and consistent mass (2 dofs per node: x, z) of the cells; `young`, `poisson`,
    `density` are numbers or one value per cell."""
    c = len(mesh.cells)
    d = np.broadcast_to(elasticity(young, poisson, plane), (c, 3, 3))
    density = np.broadcast_to(np.asarray(density, float), (c,))
    g, w = _GAUSS
    n1, dn1 = _lagrange(g)
    ke = np.zeros((c, 18, 18))
    me = np.zeros((c, 18, 18))
    for p in range(3):
        for q in range(3):
            # Local node 3 j + i: N = L_i(ξ) L_j(η).
            n = np.outer(n1[:, q], n1[:, p]).ravel()
            dxi = np.outer(n1[:, q], dn1[:, p]).ravel()
            deta = np.outer(dn1[:, q], n1[:, p]).ravel()
            jx, jz = mesh.size[:, 0] / 2, mesh.size[:, 1] / 2
            dndx, dndz = dxi[None, :] / jx[:, None], deta[None, :] / jz[:, None]
            b = np.zeros((c, 3, 18))
            b[:, 0, 0::2] = dndx
            b[:, 1, 1::2] = dndz
            b[:, 2, 0::2] = dndz
            b[:, 2, 1::2] = dndx
            weight = w[p] * w[q] * jx * jz * thickness
            ke += np.einsum("cki,ckl,clj->cij", b, d, b) * weight[:, None, None]
            nn = np.outer(n, n)
            me[:, 0::2, 0::2] += nn[None] * (density * weight)[:, None, None]
            me[:, 1::2, 1::2] += nn[None] * (density * weight)[:, None, None]
    dofs = np.empty((c, 18), int)
    dofs[:, 0::2], dofs[:, 1::2] = 2 * mesh.cells, 2 * mesh.cells + 1
    r = np.repeat(dofs, 18, axis=1).ravel()
    s = np.tile(dofs, (1, 18)).ravel()
    n = 2 * len(mesh.nodes)
    return _assemble([r], [s], [ke.ravel()], n), _assemble([r], [s], [me.ravel()], n)


def bar(mesh: Mesh, start, end, young: float, area: float, density: float):
    """Stiffness and consistent mass of a straight bar from ``start`` to ``end`` along a grid
    line (x or z constant), as 3-node trusses over the cell edges it follows."""
    start, end = np.asarray(start, float), np.asarray(end, float)
    axis = int(np.argmax(np.abs(end - start)))
    other = 1 - axis
    if abs(end[other] - start[other]) > 1e-12:
        raise ValueError("bar: not along a grid line")
    lo, hi = sorted((start[axis], end[axis]))
    on = np.nonzero((np.abs(mesh.nodes[:, other] - start[other]) < 1e-9) & (mesh.nodes[:, axis] > lo - 1e-9) & (mesh.nodes[:, axis] < hi + 1e-9))[0]
    on = on[np.argsort(mesh.nodes[on, axis])]
    if len(on) < 3 or len(on) % 2 == 0:
        raise ValueError("bar: its line does not follow whole cell edges")
    g, w = _GAUSS
    n1, dn1 = _lagrange(g)
    rows, cols, kv, mv = [], [], [], []
    for k in range(0, len(on) - 2, 2):
        three = on[k : k + 3]
        half = 0.5 * (mesh.nodes[three[2], axis] - mesh.nodes[three[0], axis])
        kl = young * area * sum(w[p] * np.outer(dn1[:, p], dn1[:, p]) / half for p in range(3))
        ml = density * area * sum(w[p] * np.outer(n1[:, p], n1[:, p]) * half for p in range(3))
        for comp in (0, 1):
            d = 2 * three + comp
            rows.append(np.repeat(d, 3))
            cols.append(np.tile(d, 3))
            kv.append(kl.ravel() if comp == axis else np.zeros(9))
            mv.append(ml.ravel())
    n = 2 * len(mesh.nodes)
    return _assemble(rows, cols, kv, n), _assemble(rows, cols, mv, n)


def free_dofs(mesh: Mesh, held) -> np.ndarray:
    """The dofs of nodes where ``held(x, z)`` is false."""
    keep = ~np.asarray(held(mesh.nodes[:, 0], mesh.nodes[:, 1]), bool)
    return np.sort(np.concatenate([2 * np.nonzero(keep)[0], 2 * np.nonzero(keep)[0] + 1]))


def static(stiffness, force: np.ndarray, free: np.ndarray) -> np.ndarray:
    """K u = f on the free dofs (held dofs at zero)."""
    u = np.zeros(stiffness.shape[0])
    u[free] = scipy.sparse.linalg.spsolve(stiffness[free][:, free].tocsc(), force[free])
    return u


def periods(stiffness, mass, free: np.ndarray, count: int = 3) -> np.ndarray:
    """The ``count`` longest natural periods (s) on the free dofs."""
    k, m = stiffness[free][:, free].tocsc(), mass[free][:, free].tocsc()
    values = scipy.sparse.linalg.eigsh(k, k=count, M=m, sigma=0.0, which="LM", return_eigenvectors=False)
    return np.sort(2 * np.pi / np.sqrt(values))[::-1]


def cell_centres(mesh: Mesh) -> np.ndarray:
    """The centre node of each cell (local node 4)."""
    return mesh.nodes[mesh.cells[:, 4]]


def tie_sides(mesh: Mesh, x_left: float, x_right: float) -> scipy.sparse.csr_matrix:
    """The map P from reduced to full dofs (u = P u_r) that makes each node on x = x_right move
    with the node at the same z on x = x_left (periodic sides)."""
    x, z = mesh.nodes[:, 0], mesh.nodes[:, 1]
    left, right = np.flatnonzero(np.abs(x - x_left) < 1e-9), np.flatnonzero(np.abs(x - x_right) < 1e-9)
    left, right = left[np.argsort(z[left])], right[np.argsort(z[right])]
    if len(left) != len(right) or np.abs(z[left] - z[right]).max() > 1e-9:
        raise ValueError("tie_sides: the two sides' nodes do not match")
    owner = np.arange(len(x))
    owner[right] = left
    kept = np.unique(owner)
    column = np.searchsorted(kept, owner)
    n = len(x)
    rows = np.concatenate([2 * np.arange(n), 2 * np.arange(n) + 1])
    cols = np.concatenate([2 * column, 2 * column + 1])
    return scipy.sparse.coo_matrix((np.ones(2 * n), (rows, cols)), shape=(2 * n, 2 * len(kept))).tocsr()


def newmark(stiffness, mass, load: np.ndarray, history: np.ndarray, dt: float, record, mass_damping: float = 0.0, velocity=None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M ü + α M u̇ + K u = load · history(t), from rest or from the initial `velocity`, by the
    average-acceleration Newmark scheme (unconditionally stable, no numerical damping) at the
    times k dt of `history`; α = `mass_damping` (1/s). Returns the recorded quantities
    `record` @ u, @ u̇, @ ü (`record`: a matrix of shape (r, dofs)), each of shape
    (len(history), r)."""
    k, m = stiffness.tocsc(), mass.tocsc()
    c = mass_damping * m
    solve = scipy.sparse.linalg.splu((k + 2.0 / dt * c + 4.0 / dt**2 * m).tocsc()).solve
    u = np.zeros(k.shape[0])
    v = np.zeros(k.shape[0]) if velocity is None else np.asarray(velocity, float).copy()
    a = scipy.sparse.linalg.splu(m).solve(load * history[0] - c @ v)
    out = np.empty((3, len(history), record.shape[0]))
    out[:, 0] = record @ u, record @ v, record @ a
    for step in range(1, len(history)):
        rhs = load * history[step] + m @ (4.0 / dt**2 * u + 4.0 / dt * v + a) + c @ (2.0 / dt * u + v)
        u_next = solve(rhs)
        v_next = 2.0 / dt * (u_next - u) - v
        a = 4.0 / dt**2 * (u_next - u) - 4.0 / dt * v - a
        u, v = u_next, v_next
        out[:, step] = record @ u, record @ v, record @ a
    return out[0], out[1], out[2]

"""Programmatic models for the performance benchmark (chains and branched networks).

All models use the seed's steel tube and oil (docs/theory.md#field-equations, 6) with a
small wall loss factor so that the forced response stays finite at every
frequency.  Geometry is generic on purpose: successive elements turn by
different angles in 3-D, so the global field matrices are dense 14x14
blocks (no alignment with the global axes to exploit).
"""

from __future__ import annotations

import math

import numpy as np

import pipefsi as pf

__all__ = ["materials", "chain", "network", "straight_chain"]


def materials(loss_factor: float = 0.02):
    """Oil, steel tube section (16.5 mm x 1.2 mm)."""
    oil = pf.Fluid(density=870.0, bulk_modulus=1.4e9)
    steel = pf.Material(density=7850.0, youngs_modulus=207e9, poisson_ratio=0.3,
                        shear_modulus=79.3e9, loss_factor=loss_factor, name="steel")
    tube = pf.Section(inner_diameter=16.5e-3, material=steel, wall_thickness=1.2e-3, name="tube")
    return oil, tube


def _directions(n: int, seed: int) -> np.ndarray:
    """Unit directions of ``n`` successive elements, turning 20-70 degrees at each node."""
    rng = np.random.default_rng(seed)
    d = np.array([1.0, 0.0, 0.0])
    out = []
    for _ in range(n):
        out.append(d)
        # a random perpendicular, turn by an angle in [20, 70] deg
        p = np.cross(d, rng.standard_normal(3))
        p /= np.linalg.norm(p)
        a = math.radians(rng.uniform(20.0, 70.0))
        d = math.cos(a) * d + math.sin(a) * p
        d /= np.linalg.norm(d)
    return np.array(out)


def chain(n: int, length: float = 0.3, seed: int = 1, loss_factor: float = 0.02) -> pf.Model:
    """A 3-D chain of ``n`` pipes of ``length`` m with a clamp (springs) at every node.

    Fixed and closed at the first node, closed at the last; springs of
    1e5 N/m in all three directions at every other node.
    """
    oil, tube = materials(loss_factor)
    dirs = _directions(n, seed)
    pos = np.vstack([np.zeros(3), np.cumsum(dirs * length, axis=0)])
    clamp = {"ux": 1e5, "uy": 1e5, "uz": 1e5}
    nodes = [pf.Node("N0", tuple(pos[0]), fixed="all", fluid="closed")]
    for i in range(1, n + 1):
        nodes.append(pf.Node(f"N{i}", tuple(pos[i]), springs=clamp,
                             fluid="closed" if i == n else None))
    elements = [pf.Pipe(f"E{i}", f"N{i}", f"N{i + 1}", tube) for i in range(n)]
    return pf.Model(oil, nodes, elements, name=f"chain of {n}")


def straight_chain(n: int, length: float = 0.3, loss_factor: float = 0.02) -> pf.Model:
    """``n`` collinear pipes along global x, clamped (springs in y, z) at every node."""
    oil, tube = materials(loss_factor)
    clamp = {"uy": 1e5, "uz": 1e5}
    nodes = [pf.Node("N0", (0.0, 0.0, 0.0), fixed="all", fluid="closed")]
    for i in range(1, n + 1):
        nodes.append(pf.Node(f"N{i}", (i * length, 0.0, 0.0), springs=clamp,
                             fluid="closed" if i == n else None))
    elements = [pf.Pipe(f"E{i}", f"N{i}", f"N{i + 1}", tube) for i in range(n)]
    return pf.Model(oil, nodes, elements, name=f"straight chain of {n}")


def network(n: int, branch_every: int = 5, branch_length: float = 0.4, seed: int = 2,
            loss_factor: float = 0.02, loops: bool = False) -> pf.Model:
    """A branched network of about ``n`` elements: a 3-D main line with side branches.

    Every ``branch_every``-th main-line node is a tee with a side branch of
    two pipes (ending fixed and closed); with ``loops``, every third branch is
    joined to the previous one by a pipe (closing a loop).  Main line fixed
    and closed at its first node, open to a reservoir at its last.
    """
    oil, tube = materials(loss_factor)
    n_main = max(2, int(round(n * branch_every / (branch_every + 2))))
    dirs = _directions(n_main, seed)
    pos = np.vstack([np.zeros(3), np.cumsum(dirs * 0.3, axis=0)])
    clamp = {"ux": 1e5, "uy": 1e5, "uz": 1e5}
    nodes = [pf.Node("M0", tuple(pos[0]), fixed="all", fluid="closed")]
    for i in range(1, n_main + 1):
        nodes.append(pf.Node(f"M{i}", tuple(pos[i]), springs=clamp if i % 2 else None,
                             fluid="open" if i == n_main else None))
    elements = [pf.Pipe(f"M{i}", f"M{i}", f"M{i + 1}", tube) for i in range(n_main)]
    k = 0
    prev_tip = None
    for i in range(branch_every, n_main, branch_every):
        # side branch perpendicular to the main line
        d = dirs[i]
        p = np.cross(d, [0.0, 0.0, 1.0] if abs(d[2]) < 0.9 else [1.0, 0.0, 0.0])
        p /= np.linalg.norm(p)
        a = pos[i] + branch_length * p
        b = a + branch_length * np.cross(d, p)
        nodes.append(pf.Node(f"B{k}a", tuple(a), springs=clamp))
        nodes.append(pf.Node(f"B{k}b", tuple(b), fixed="all", fluid="closed"))
        elements.append(pf.Pipe(f"B{k}1", f"M{i}", f"B{k}a", tube))
        elements.append(pf.Pipe(f"B{k}2", f"B{k}a", f"B{k}b", tube))
        if loops and prev_tip is not None and k % 3 == 2:
            elements.append(pf.Pipe(f"L{k}", prev_tip, f"B{k}a", tube))
        prev_tip = f"B{k}a"
        k += 1
    return pf.Model(oil, nodes, elements, name=f"network of {len(elements)}")

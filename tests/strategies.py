"""Hypothesis strategies: random valid 3-D piping networks (tests/test_invariants.py).

A network is first drawn as plain data (:class:`Net`: nodes with positions
and point components, elements between them) and only then built into a
:class:`pipefsi.Model` by :func:`build`, so that the invariance tests can
transform the data -- rotate and translate it, rename and reorder it, split
an element -- and build the transformed model the same way.

What is drawn
-------------
* A tree grown from an anchor ``N0`` (fixed in all six DOFs, closed end):
  each new line starts at a random existing node and runs in a random 3-D
  direction (not only along the axes) for 0.3 to 1.1 m; nodes closer than
  0.15 m to each other are rejected.  Optionally one extra element closes
  a loop between two existing nodes.
* Each line is a steel pipe (two sections) or an orthotropic, optionally
  lossy rubber hose; optionally an orifice (resistance, inertance) sits at
  the start of a line, between two coincident nodes.
* Point components on the nodes other than the anchor: springs and
  dampers to ground on random DOFs, masses with a random symmetric
  positive-definite rotary inertia, gas accumulators with a neck; supports
  on random DOFs; every line end is ``closed`` or ``open``.
* The liquid is an oil, optionally viscous (laminar wall friction).

Options restrict the draw for a property that needs it: ``damped`` (at
least one damper), ``damping="lumped"`` (no hose loss factor, no friction:
the power balance can then count every loss), ``damping="none"``,
``isotropic`` (springs,
dampers and supports the same in every direction: invariant under
rotation), ``fe`` (only what the FE oracle models: pipes, springs, masses,
supports, ends).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field

import numpy as np
from hypothesis import strategies as st

import pipefsi as pf

TRANS = ("ux", "uy", "uz")
ROTS = ("rx", "ry", "rz")
DOFS = TRANS + ROTS
OIL = dict(density=870.0, bulk_modulus=1.4e9)


@dataclass
class Net:
    """A network as plain data: ``nodes`` name -> dict, ``elements`` list of dicts.

    Node dict keys: ``position`` (3,) m, ``fixed`` set of DOFs, ``springs``
    and ``dampers`` DOF -> value, ``mass`` kg, ``inertia`` (3, 3) kg m^2,
    ``fluid`` None / "closed" / "open", ``accumulator`` dict of
    :class:`pipefsi.Accumulator` arguments or None.  Element dict keys:
    ``name``, ``kind`` ("pipe", "hose", "orifice"), ``start``, ``end`` and
    ``section`` (a key of :data:`SECTIONS`) or ``resistance``/``inertance``.
    """

    nodes: dict = field(default_factory=dict)
    elements: list = field(default_factory=list)
    viscosity: float = 0.0
    hose_loss: float = 0.0
    hose_hoop: float = 6e8
    damping: str = "any"

    def copy(self) -> "Net":
        return copy.deepcopy(self)

    def degree(self, name: str) -> int:
        return sum((e["start"] == name) + (e["end"] == name) for e in self.elements)


def sections(net: Net) -> dict[str, pf.Section]:
    """The sections a network's lines may use (built fresh for every model)."""
    steel = pf.Material(7850.0, 2.07e11, 0.3, name="steel")
    rubber = pf.Material(1200.0, 4e8, 0.45, shear_modulus=1.2e8, hoop_modulus=net.hose_hoop,
                         loss_factor=net.hose_loss, name="rubber")
    return {"tube": pf.Section(16.5e-3, steel, wall_thickness=1.2e-3, name="tube"),
            "thick": pf.Section(25e-3, steel, wall_thickness=3e-3, name="thick"),
            "hose": pf.Section(19e-3, rubber, wall_thickness=5e-3, name="hose")}


def build(net: Net, name: str = "random network") -> pf.Model:
    """The :class:`pipefsi.Model` of a network."""
    secs = sections(net)
    nodes = []
    for nm, d in net.nodes.items():
        acc = pf.Accumulator(**d["accumulator"]) if d.get("accumulator") else None
        nodes.append(pf.Node(nm, tuple(float(x) for x in d["position"]),
                             fixed=frozenset(d.get("fixed", ())),
                             springs=dict(d.get("springs", {})),
                             dampers=dict(d.get("dampers", {})), mass=d.get("mass", 0.0),
                             inertia=np.asarray(d.get("inertia", 0.0)),
                             fluid=d.get("fluid"), accumulator=acc))
    els = []
    for e in net.elements:
        if e["kind"] == "orifice":
            els.append(pf.Orifice(e["name"], e["start"], e["end"], resistance=e["resistance"],
                                  inertance=e["inertance"]))
        else:
            cls = pf.Hose if e["kind"] == "hose" else pf.Pipe
            els.append(cls(e["name"], e["start"], e["end"], secs[e["section"]]))
    return pf.Model(pf.Fluid(viscosity=net.viscosity, **OIL), nodes, els, name=name)


def _unit(draw) -> np.ndarray:
    while True:
        v = np.array([draw(st.floats(-1.0, 1.0)) for _ in range(3)])
        n = np.linalg.norm(v)
        if n > 0.2:
            return v / n


def _spd(draw, scale: float) -> np.ndarray:
    """A random symmetric positive-definite 3x3 matrix with eigenvalues in [0.2, 1] x scale."""
    q, _ = np.linalg.qr(np.array([[draw(st.floats(-1.0, 1.0)) for _ in range(3)]
                                  for _ in range(3)]) + 2.0 * np.eye(3))
    lam = [scale * draw(st.floats(0.2, 1.0)) for _ in range(3)]
    return q @ np.diag(lam) @ q.T


@st.composite
def networks(draw, *, max_lines: int = 4, loops: bool = True, hoses: bool = True,
             orifices: bool = True, accumulators: bool = True, damping: str = "any",
             damped: bool = False, isotropic: bool = False, fe: bool = False) -> Net:
    """Draw a random valid network (see the module docstring).

    ``damping``: ``"any"`` (dampers, orifice and accumulator-neck
    resistances, lossy hoses, viscous liquid), ``"lumped"`` (the first
    three only), ``"none"`` (no dissipation at all).  ``damped``: at least
    one damper.
    """
    if fe:
        hoses = orifices = accumulators = False
        damping = "none"
    net = Net()
    net.damping = damping
    if damping == "any":
        net.viscosity = draw(st.sampled_from([0.0, 0.0, 0.05]))
        net.hose_loss = draw(st.sampled_from([0.0, 0.1]))
    # an orthotropic wall's compliance is positive definite only for
    # nu^2 < E_z / E_theta (0.45^2 < 4e8 / E_theta: E_theta < 1.975e9), which
    # the parameter schema enforces
    net.hose_hoop = draw(st.floats(2e8, 1.9e9))
    net.nodes["N0"] = {"position": np.zeros(3), "fixed": set(DOFS)}
    n_lines = draw(st.integers(2, max_lines))
    k = 0
    for i in range(1, n_lines + 1):
        parents = [nm for nm in net.nodes if not net.nodes[nm].get("orifice_inlet")]
        parent = draw(st.sampled_from(parents))
        start = parent
        if orifices and draw(st.integers(0, 4)) == 0:
            start = f"O{i}"
            net.nodes[start] = {"position": net.nodes[parent]["position"].copy(),
                                "orifice_inlet": True}
            net.elements.append({"name": f"V{i}", "kind": "orifice", "start": parent,
                                 "end": start,
                                 "resistance": 0.0 if damping == "none" else
                                 draw(st.floats(1e6, 1e9)),
                                 "inertance": draw(st.sampled_from([0.0, 1e5, 1e6]))})
        pos = net.nodes[parent]["position"] + _unit(draw) * draw(st.floats(0.3, 1.1))
        if any(np.linalg.norm(pos - d["position"]) < 0.15 for d in net.nodes.values()):
            if start != parent:                      # undo the orifice; try the next line
                del net.nodes[start]
                net.elements.pop()
            continue
        k += 1
        kind = "hose" if hoses and draw(st.integers(0, 2)) == 0 else "pipe"
        sec = "hose" if kind == "hose" else draw(st.sampled_from(["tube", "thick"]))
        net.nodes[f"N{i}"] = {"position": pos}
        net.elements.append({"name": f"L{i}", "kind": kind, "start": start, "end": f"N{i}",
                             "section": sec})
    if k == 0:                                       # every draw collided: one straight line
        net.nodes["N1"] = {"position": np.array([0.0, 0.0, 0.7])}
        net.elements.append({"name": "L1", "kind": "pipe", "start": "N0", "end": "N1",
                             "section": "tube"})
    plain = [nm for nm, d in net.nodes.items() if nm != "N0" and not d.get("orifice_inlet")]
    if loops and len(plain) >= 2 and draw(st.booleans()):
        a, b = draw(st.permutations(plain + ["N0"]))[:2]
        linked = any({e["start"], e["end"]} == {a, b} for e in net.elements)
        if not linked and np.linalg.norm(net.nodes[a]["position"]
                                         - net.nodes[b]["position"]) > 0.3:
            net.elements.append({"name": "LOOP", "kind": "pipe", "start": a, "end": b,
                                 "section": "tube"})
    for nm in plain:
        _components(draw, net, nm, accumulators=accumulators, isotropic=isotropic, fe=fe,
                    lossless=damping == "none")
    if damped and damping != "none" and not any(net.nodes[nm].get("dampers") for nm in plain):
        nm = draw(st.sampled_from(plain))
        net.nodes[nm]["dampers"] = ({d: 40.0 for d in TRANS} if isotropic
                                    else {draw(st.sampled_from(TRANS)): 40.0})
    for nm, d in net.nodes.items():
        if net.degree(nm) == 1:
            d["fluid"] = "closed" if nm == "N0" or d.get("accumulator") else \
                draw(st.sampled_from(["closed", "open"]))
        d.pop("orifice_inlet", None)
    return net


def _components(draw, net: Net, nm: str, *, accumulators: bool, isotropic: bool,
                fe: bool, lossless: bool) -> None:
    d = net.nodes[nm]
    if isotropic:
        fixed = draw(st.sampled_from([set(), set(), set(TRANS), set(DOFS)]))
        kt, kr = draw(st.sampled_from([0.0, 2e4, 5e5])), draw(st.sampled_from([0.0, 3e2]))
        springs = {**({x: kt for x in TRANS} if kt else {}), **({x: kr for x in ROTS} if kr else {})}
        c = draw(st.sampled_from([0.0, 0.0, 30.0]))
        dampers = {x: c for x in TRANS} if c else {}
    else:
        fixed = set(draw(st.lists(st.sampled_from(DOFS), max_size=2, unique=True))) \
            if draw(st.integers(0, 3)) == 0 else set()
        free = [x for x in DOFS if x not in fixed]
        springs = {x: draw(st.floats(1e3, 1e6)) if x in TRANS else draw(st.floats(1e1, 1e4))
                   for x in draw(st.lists(st.sampled_from(free), max_size=3, unique=True))}
        dampers = {x: draw(st.floats(1.0, 100.0)) if x in TRANS else draw(st.floats(0.01, 1.0))
                   for x in draw(st.lists(st.sampled_from(free), max_size=2, unique=True))}
    d.update(fixed=fixed, springs=springs, dampers={} if lossless else dampers)
    if draw(st.integers(0, 2)) == 0:
        d["mass"] = draw(st.floats(0.05, 2.0))
        if not fe:                                   # the FE oracle's masses translate only
            d["inertia"] = _spd(draw, draw(st.floats(1e-5, 1e-3)))
    if accumulators and draw(st.integers(0, 4)) == 0:
        p0 = draw(st.floats(1e5, 5e5))
        d["accumulator"] = dict(precharge_pressure=p0,
                                precharge_volume=draw(st.floats(1e-4, 1e-3)),
                                mean_pressure=p0 * draw(st.floats(1.0, 3.0)),
                                neck_inertance=draw(st.floats(1e4, 1e6)),
                                neck_resistance=0.0 if lossless else
                                draw(st.sampled_from([0.0, 1e7])))


# ------------------------------------------------------------------ transformations
def rotation(draw) -> np.ndarray:
    """A random proper rotation matrix (QR of a random matrix, det +1)."""
    q, r = np.linalg.qr(np.array([[draw(st.floats(-1.0, 1.0)) for _ in range(3)]
                                  for _ in range(3)]) + 0.1 * np.eye(3))
    q = q @ np.diag(np.sign(np.diag(r)))
    if np.linalg.det(q) < 0:
        q[:, 0] = -q[:, 0]
    return q


def moved(net: Net, R: np.ndarray, t: np.ndarray) -> Net:
    """The network rotated by ``R`` and translated by ``t`` (rigidly).

    Only valid for an isotropic network (springs, dampers, supports the same
    on the three axes); the rotary inertia tensor turns as ``R I R^T``.
    """
    out = net.copy()
    for d in out.nodes.values():
        d["position"] = R @ d["position"] + t
        if "inertia" in d:
            d["inertia"] = R @ np.asarray(d["inertia"]) @ R.T
    return out


def renamed(net: Net, perm_nodes, perm_elements, flip) -> tuple[Net, dict, dict]:
    """Nodes and elements renamed, listed in another order, lines reversed.

    ``perm_nodes``/``perm_elements`` are permutations of the lists;
    ``flip[i]`` reverses line ``i`` (pipes and hoses; start and end swap).
    Returns the new network and the node and element name maps.
    """
    names = list(net.nodes)
    nmap = {old: f"n_{j}_{old[::-1]}" for j, old in enumerate(perm_nodes)}
    emap = {e["name"]: f"e_{j}" for j, e in enumerate(net.elements)}
    out = Net(viscosity=net.viscosity, hose_loss=net.hose_loss, hose_hoop=net.hose_hoop,
              damping=net.damping)
    for old in perm_nodes:
        out.nodes[nmap[old]] = copy.deepcopy(net.nodes[old])
    for i in perm_elements:
        e = copy.deepcopy(net.elements[i])
        e["name"] = emap[e["name"]]
        e["start"], e["end"] = nmap[e["start"]], nmap[e["end"]]
        if flip[i] and e["kind"] != "orifice":
            e["start"], e["end"] = e["end"], e["start"]
        out.elements.append(e)
    assert sorted(nmap) == sorted(names)
    return out, nmap, emap


def split(net: Net, index: int, fraction: float) -> Net:
    """Line ``index`` cut at ``fraction`` of its length by a new bare node."""
    out = net.copy()
    e = out.elements[index]
    a, b = out.nodes[e["start"]]["position"], out.nodes[e["end"]]["position"]
    mid = f"{e['name']}_cut"
    out.nodes[mid] = {"position": a + fraction * (b - a)}
    second = dict(e, name=f"{e['name']}_b", start=mid)
    e["end"] = mid
    out.elements.insert(index + 1, second)
    return out


# ------------------------------------------------------------------ the FE oracle
def to_fe(net: Net) -> dict:
    """The FE-oracle model (tests/oracles/fe_frame.py) of an ``fe`` network.

    Section properties are passed as the raw inputs (radii, moduli,
    densities): the oracle derives areas, inertias, the shear coefficient
    and the effective bulk modulus itself.
    """
    props = {"tube": (16.5e-3 / 2, 16.5e-3 / 2 + 1.2e-3), "thick": (25e-3 / 2, 25e-3 / 2 + 3e-3)}
    nodes = {}
    for nm, d in net.nodes.items():
        n = {"position": tuple(float(x) for x in d["position"])}
        if d.get("fixed"):
            n["fixed"] = sorted(d["fixed"])
        if d.get("springs"):
            n["springs"] = dict(d["springs"])
        if d.get("mass"):
            n["mass"] = d["mass"]
        if d.get("fluid"):
            n["fluid"] = d["fluid"]
        if np.any(np.asarray(d.get("inertia", 0.0))):
            raise ValueError("the FE oracle has no rotary inertia of point masses")
        nodes[nm] = n
    els = []
    for e in net.elements:
        if e["kind"] != "pipe":
            raise ValueError("the FE oracle models pipes only")
        Ri, Ro = props[e["section"]]
        els.append({"from": e["start"], "to": e["end"], "Ri": Ri, "Ro": Ro, "E": 2.07e11,
                    "nu": 0.3, "rho_t": 7850.0, "rho_f": OIL["density"],
                    "K": OIL["bulk_modulus"]})
    return {"nodes": nodes, "elements": els}


def rigid_group(net: Net, node: str) -> set[str]:
    """``node`` and the nodes an orifice joins to it (they move as one body)."""
    group, todo = {node}, [node]
    while todo:
        n = todo.pop()
        for e in net.elements:
            if e["kind"] == "orifice" and n in (e["start"], e["end"]):
                for m in (e["start"], e["end"]):
                    if m not in group:
                        group.add(m)
                        todo.append(m)
    return group


def free_dofs(net: Net, node: str, dofs=DOFS) -> list[str]:
    """The DOFs of ``node`` not rigidly fixed (at it or at a node an orifice joins it to)."""
    fixed = set().union(*(net.nodes[n].get("fixed", set()) for n in rigid_group(net, node)))
    return [x for x in dofs if x not in fixed]


def flow_nodes(net: Net) -> list[str]:
    """Nodes where a flow source may enter the line (not open to a reservoir)."""
    return [n for n, d in net.nodes.items() if d.get("fluid") != "open"]


def jsonable(net: Net) -> str:
    """A short printable form of a network (for failure reports)."""
    def clean(v):
        if isinstance(v, np.ndarray):
            return [round(float(x), 6) for x in v.ravel()]
        if isinstance(v, set):
            return sorted(v)
        if isinstance(v, dict):
            return {k: clean(x) for k, x in v.items()}
        return v
    return repr({"nodes": clean(net.nodes), "elements": net.elements,
                 "viscosity": net.viscosity, "hose_loss": net.hose_loss,
                 "hose_hoop": net.hose_hoop})


__all__ = ["Net", "build", "networks", "rotation", "moved", "renamed", "split", "to_fe",
           "free_dofs", "flow_nodes", "rigid_group", "jsonable", "sections", "TRANS", "ROTS", "DOFS"]

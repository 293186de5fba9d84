"""The seed's parametric studies on System 1, repeated with pipefsi.

Zhao, Zhang & Ji (2016), sec. 5, vary one property of the straight System 1
line at a time — hose length, hose moduli, hose density (their Figs 8-10),
pipe inner diameter, wall thickness, Young's modulus and density (Figs
11-14) — and report the natural frequencies for the pipe modulus (Table 4,
E = 160 / 207 / 250 GPa) and the shift of two modes (Table 5: 277.7 Hz for
the hose properties, 163.8 Hz for the pipe properties).  This module runs
the same studies on the assumed System 1 model (the rig's geometry is not
in the paper; see ``SYSTEM1_TOML``), compares with the seed statement by
statement, and provides

* :func:`report_section` — the markdown section with Tables 4 and 5 (seed
  and pipefsi side by side), the FRF overlays like the seed's Figs 8-14 and
  the point-by-point discussion;
* :func:`rows` — rows for ``pipefsi verify``: checks that follow from physics
  (variational bounds, first-order energy estimates, Korteweg wave speed,
  signs of trends) and, as ``status='known limitation'``, the comparisons
  with the seed's numbers (informative: the geometry is assumed).

Method
------
Natural frequencies come from the *undamped* model (hose loss factor,
viscosity and therefore neck and wall friction set to zero): the seed's
tables are undamped determinant roots, the variational bounds used below
hold for conservative systems, and it is four times faster.  The FRF
overlays use the default (damped) model.  Modes are tracked from the
original model to each variant by a similarity of their eigenspaces (see
:func:`similarity`), matched one-to-one (Hungarian assignment).

Cost: 15 modal solves to 300 Hz and 32 FRFs on 600 frequencies, about a
minute on the 2-core development machine; results are cached per process.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..analysis import frequency_response, is_damped, mode_shapes, natural_frequencies
from ..io import loads
from ..modal import ENERGY_KINDS
from ..model import Model
from .cases import Row

__all__ = ["SYSTEM1_TOML", "VARIATIONS", "SEED_TABLE4", "Variation", "Run", "Studies",
           "system1", "undamped", "vary", "similarity", "track", "compute", "studies",
           "report_section", "rows"]

#: The assumed System 1 model (identical to ``examples/system1.toml``; a test
#: keeps the two equal).  Only the materials come from the seed's Table 1;
#: lengths, clamps, mean pressure and neck are assumptions.
SYSTEM1_TOML = '''
[pipefsi]
format = 1
name = "System 1 (assumed geometry)"

[fluid]
density = 870.0
bulk_modulus = "1400 MPa"
viscosity = "0.05 Pa s"

[materials.steel]
density = 7850.0
youngs_modulus = "207 GPa"
poisson_ratio = 0.3
shear_modulus = "79.3 GPa"

[materials.rubber]
density = 1500.0
youngs_modulus = "1.5 GPa"
poisson_ratio = 0.35
shear_modulus = "3.5 GPa"
loss_factor = 0.1

[sections.tube]
inner_diameter = "16.5 mm"
wall_thickness = "1.2 mm"
material = "steel"

[sections.hose]
inner_diameter = "12.7 mm"
outer_diameter = "20.8 mm"
material = "rubber"

[[nodes]]
name = "CYL"
position = [0.0, 0.0, 0.0]
fixed = "all"
fluid = "closed"

[[nodes]]
name = "C1"
position = ["0.5 m", 0.0, 0.0]
springs = { uy = 1.0e6, uz = 1.0e6 }

[[nodes]]
name = "H0"
position = [1.0, 0.0, 0.0]

[[nodes]]
name = "H1"
position = [1.6, 0.0, 0.0]

[[nodes]]
name = "C2"
position = [2.2, 0.0, 0.0]
springs = { uy = 1.0e6, uz = 1.0e6 }

[[nodes]]
name = "ACC"
position = [2.8, 0.0, 0.0]
springs = { uy = 1.0e6, uz = 1.0e6 }
fluid = "closed"

[nodes.accumulator]
precharge_pressure = "0.2 MPa"
precharge_volume = "0.32 L"
mean_pressure = "1 MPa"
polytropic_index = 1.4
neck_length = "50 mm"
neck_diameter = "12 mm"
mass = 1.8076

[[elements]]
type = "pipe"
name = "P1"
from = "CYL"
to = "C1"
section = "tube"

[[elements]]
type = "pipe"
name = "P2"
from = "C1"
to = "H0"
section = "tube"

[[elements]]
type = "hose"
name = "H"
from = "H0"
to = "H1"
section = "hose"

[[elements]]
type = "pipe"
name = "P3"
from = "H1"
to = "C2"
section = "tube"

[[elements]]
type = "pipe"
name = "P4"
from = "C2"
to = "ACC"
section = "tube"
'''

#: Seed, Table 4: natural frequencies f1..f10 [Hz] by pipe Young's modulus [Pa].
SEED_TABLE4: dict[float, tuple[float, ...]] = {
    250e9: (26.6, 37.2, 50.5, 73.4, 100.1, 132.3, 173.6, 264.2, 277.9, 310.2),
    207e9: (24.5, 37.2, 50.5, 73.2, 97.7, 132.3, 163.8, 253.5, 277.7, 295.7),
    160e9: (21.6, 36.9, 50.5, 73.1, 94.7, 132.1, 148.7, 233.8, 272.5, 293.2),
}
#: Seed, Table 2: measured frequencies of System 1 [Hz].
SEED_MEASURED = (37.0, 95.0, 132.0, 164.0, 254.0, 277.0, 296.0)

#: Excitation and responses of the FRF overlays (see the module docstring of
#: :func:`report_section`): a piston volume flow at the closed cylinder end
#: and the pressure there; a lateral force and acceleration at the hose inlet.
AXIAL_EXCITE, AXIAL_RESPOND = "CYL:q", "CYL:p"
LATERAL_EXCITE, LATERAL_RESPOND = "H0:fy", "H0:ay"
#: Upper end of the modal band [Hz] (the seed's Table 4 reaches 310 Hz).
F_MAX = 300.0
#: Frequencies per FRF curve.
N_POINTS = 600
#: Points per element (ends included) at which mode shapes are compared.
STATIONS = 5


@dataclasses.dataclass(frozen=True)
class Variation:
    """One of the seed's parameter studies.

    Parameters
    ----------
    key : str
        Identifier, e.g. ``"hose_length"``.
    title : str
        What varies, e.g. ``"hose length"``.
    figure : int
        The seed's figure number.
    paths : tuple of str
        Model parameters changed together (``Model.replace`` paths).
    higher, lower : float
        Factors on the original values, or the new value of the first path
        when ``absolute`` (then the other paths scale by the same ratio).
    absolute : bool
    f_max : float
        Upper end of the seed figure's frequency axis [Hz].
    legend : tuple of 3 str
        The seed figure's legend: original, higher, lower.
    seed_mode, seed_higher, seed_lower : float
        The seed's Table 5: the tracked frequency [Hz] for the original,
        higher and lower value.
    seed_change : tuple of 2 float
        The seed's Table 5 "magnitude change" [%] (unsigned, as printed).
    """

    key: str
    title: str
    figure: int
    paths: tuple[str, ...]
    higher: float
    lower: float
    absolute: bool
    f_max: float
    legend: tuple[str, str, str]
    seed_mode: float
    seed_higher: float
    seed_lower: float
    seed_change: tuple[float, float]

    @property
    def part(self) -> str:
        """``"hose"`` or ``"pipe"``."""
        return "hose" if self.key.startswith("hose") else "pipe"


#: The seed's studies.  The seed does not state by how much it changed each
#: property except the pipe modulus (Table 4: 250 and 160 GPa, +20.8 % and
#: -22.7 %); the others are ASSUMED +-20 %, the same order.
VARIATIONS: tuple[Variation, ...] = (
    Variation("hose_length", "hose length", 8, ("elements.H.length",), 1.2, 0.8, False,
              1000.0, ("original length", "longer length", "shorter length"),
              277.7, 242.9, 352.7, (12.5, 27.0)),
    Variation("hose_moduli", "hose elastic moduli", 9,
              ("materials.rubber.youngs_modulus", "materials.rubber.shear_modulus"), 1.2, 0.8,
              False, 1000.0, ("original hose", "stiffer hose", "softer hose"),
              277.7, 371.6, 200.4, (33.8, 27.8)),
    Variation("hose_density", "hose density", 10, ("materials.rubber.density",), 1.2, 0.8, False,
              1000.0, ("original hose", "higher density", "lower density"),
              277.7, 277.7, 277.7, (0.0, 0.0)),
    Variation("pipe_diameter", "pipe inner diameter", 11, ("sections.tube.inner_diameter",),
              1.2, 0.8, False, 300.0, ("original diameter", "bigger diameter", "smaller diameter"),
              163.8, 207.7, 170.3, (26.8, 4.0)),
    Variation("pipe_thickness", "pipe wall thickness", 12, ("sections.tube.wall_thickness",),
              1.2, 0.8, False, 300.0, ("original thick", "thicker", "thinner"),
              163.8, 185.9, 190.5, (13.5, 16.3)),
    Variation("pipe_modulus", "pipe Young's modulus", 13, ("materials.steel.youngs_modulus",),
              250e9, 160e9, True, 300.0, ("original moduli", "higher moduli", "lower moduli"),
              163.8, 173.6, 148.7, (6.0, 9.2)),
    Variation("pipe_density", "pipe density", 14, ("materials.steel.density",), 1.2, 0.8, False,
              300.0, ("original density", "higher density", "lower density"),
              163.8, 161.5, 166.0, (1.4, 1.3)),
)
_BY_KEY = {v.key: v for v in VARIATIONS}
LEVELS = ("higher", "lower")


# --------------------------------------------------------------------------- models

def system1() -> Model:
    """The assumed System 1 model (default, damped) from :data:`SYSTEM1_TOML`."""
    return loads(SYSTEM1_TOML)


def undamped(model: Model) -> Model:
    """The model without dissipation: wall and liquid loss factors, viscosity
    (wall friction, laminar neck resistance) and dampers set to zero.

    Raises
    ------
    ValueError
        If the model still dissipates (a given orifice or neck resistance).
    """
    m = model.replace("fluid.viscosity", 0.0).replace("fluid.loss_factor", 0.0)
    for name in sorted({s.material.name for s in m.sections if s.material.loss_factor > 0}):
        m = m.replace(f"materials.{name}.loss_factor", 0.0)
    for nd in m.nodes:
        for dof, c in nd.dampers.items():
            if c > 0:
                m = m.replace(f"nodes.{nd.name}.dampers.{dof}", 0.0)
    if is_damped(m):
        raise ValueError("undamped: the model keeps a given orifice or neck resistance")
    return m


def _get(model: Model, path: str) -> float:
    """Current SI value at a ``Model.replace`` path (materials, sections, element length)."""
    head, name, key = path.split(".")
    if head == "elements" and key == "length":
        return model.length(name)
    if head == "materials":
        mat = next(s.material for s in model.sections if s.material.name == name)
        return float(getattr(mat, key))
    if head == "sections":
        sec = next(s for s in model.sections if s.name == name)
        return float(sec.thickness if key == "wall_thickness" else getattr(sec, key))
    raise ValueError(f"_get: unsupported path {path!r}")


def vary(model: Model, variation: Variation, level: str) -> tuple[Model, dict[str, float]]:
    """The variant of ``model`` at ``level`` (``"higher"`` or ``"lower"``).

    Returns
    -------
    (Model, dict)
        The variant and the new SI value of each changed path.
    """
    target = variation.higher if level == "higher" else variation.lower
    first = _get(model, variation.paths[0])
    factor = target / first if variation.absolute else target
    values = {}
    for p in variation.paths:
        values[p] = _get(model, p) * factor
        model = model.replace(p, values[p])
    return model, values


# --------------------------------------------------------------------------- modes

@dataclasses.dataclass(frozen=True)
class Mode:
    """One distinct natural frequency (a multiplet) of an undamped model.

    Attributes
    ----------
    frequency : float
        [Hz] (mean over the multiplet).
    multiplicity : int
    kind : str
        pipefsi's label (largest kinetic-energy share).
    shares : (5,) ndarray
        Kinetic-energy shares in the order of ``pipefsi.modal.ENERGY_KINDS``.
    basis : (multiplicity, n) ndarray
        Mass-weighted displacement vectors (see :func:`_kinematic`).
    """

    frequency: float
    multiplicity: int
    kind: str
    shares: np.ndarray
    basis: np.ndarray

    @property
    def family(self) -> str:
        """``"lateral"`` (bending share > 5 %), ``"torsion"`` (torsion share
        > 50 %) or ``"axial"`` (liquid, axial wall, accumulator)."""
        s = dict(zip(ENERGY_KINDS, self.shares))
        if s["bending"] > 0.05:
            return "lateral"
        if s["torsion"] > 0.5:
            return "torsion"
        return "axial"

    def share(self, kind: str) -> float:
        """Kinetic-energy share of ``kind`` (an entry of ``ENERGY_KINDS``)."""
        return float(self.shares[ENERGY_KINDS.index(kind)])


def _kinematic(model: Model, sh, ds, idx: np.ndarray) -> np.ndarray:
    """Mass-weighted displacement vectors of modes ``idx`` [sqrt(kg) m].

    From the states at the stations of ``sh`` (:func:`pipefsi.mode_shapes`,
    :data:`STATIONS` evenly spaced points per element): per station the axial
    wall displacement, the liquid's axial displacement ``u_axial + zeta /
    A_f``, the lateral wall displacement (3 global components) and the
    circumferential wall displacement in torsion, each times the square
    root of its mass (trapezoidal share of the element's length times the
    mass per length: ``rho_t A_t``, ``rho_f A_f``, the line mass, ``rho_t J``);
    per node with a lumped mass its displacement times ``sqrt(mass)``.  The
    squared norm of the vector is then (trapezoidally) the modal kinetic
    energy times ``4 / omega^2``, so the MAC of two such vectors is the
    mass-weighted MAC.  Bending rotations are left out (their rotary inertia
    is small).  Returns ``(len(idx), n)``.
    """
    c = {str(n): i for i, n in enumerate(sh.component.values)}
    st = sh.state.values[idx]                                   # (k, n_st, 14)
    els = [str(e) for e in sh.element.values]
    dist = sh.distance.values
    rho_f = model.fluid.density
    cols = []
    for name in dict.fromkeys(els):
        j = np.flatnonzero(np.array(els) == name)
        el = model.element(name)
        sec = getattr(el, "section", None)
        if sec is None or j.size < 2:
            continue
        s = dist[j]
        w = np.zeros(j.size)                                    # trapezoid weights [m]
        w[:-1] += 0.5 * np.diff(s)
        w[1:] += 0.5 * np.diff(s)
        e = model.axis(name)
        u = st[:, j, 0:3]
        ua = u @ e
        ul = u - ua[..., None] * e
        rt = st[:, j, 3:6] @ e
        sw = np.sqrt(w)
        cols += [ua * sw * math.sqrt(sec.material.density * sec.wall_area),
                 (ua + st[:, j, c["zeta"]] / sec.fluid_area) * sw * math.sqrt(rho_f * sec.fluid_area)]
        cols += [ul[..., i] * sw * math.sqrt(sec.line_mass(model.fluid)) for i in range(3)]
        cols.append(rt * sw * math.sqrt(sec.material.density * sec.polar_inertia))
    nodes = [str(n) for n in ds.node.values]
    for nd in model.nodes:
        if nd.total_mass > 0:
            k = nodes.index(nd.name)
            cols.append(ds.node_state.values[idx, k, 0:3] * math.sqrt(nd.total_mass))
    return np.concatenate([np.atleast_2d(x.reshape(len(idx), -1)) for x in cols], axis=1)


def _modes(model: Model, ds) -> list[Mode]:
    """Distinct modes of ``ds`` (undamped ``model``) with their mass-weighted
    displacement vectors (:func:`_kinematic`)."""
    out = []
    if ds.sizes["mode"] == 0:
        return out
    sh = mode_shapes(model, ds, points_per_element=STATIONS)
    mult = ds.multiplet.values
    for g in np.unique(mult):
        idx = np.flatnonzero(mult == g)
        shares = ds.energy_share.values[idx].mean(axis=0)
        out.append(Mode(
            frequency=float(ds.frequency.values[idx].mean()), multiplicity=int(idx.size),
            kind=str(ds.kind.values[idx[0]]), shares=shares, basis=_kinematic(model, sh, ds, idx)))
    out.sort(key=lambda m: m.frequency)
    return out


def similarity(a: Mode, b: Mode) -> tuple[float, float]:
    """Similarity of two modes of (possibly different) variants.

    The *subspace MAC* is the largest squared cosine of the principal angles
    between the two eigenspaces spanned by the mass-weighted displacement vectors (for
    single modes the ordinary MAC; a straight round line's bending pairs are
    compared as planes, whatever their orientation).  It is multiplied by
    the overlap of the kinetic-energy shares, ``1 - sum|s_a - s_b| / 2``,
    which separates modes with similar node shapes but different physics
    (e.g. a bending mode and the accumulator bouncing on its clamp).

    Returns
    -------
    (similarity, mac) : float, float
        Both in [0, 1].
    """
    qa = np.linalg.qr(a.basis.T)[0]
    qb = np.linalg.qr(b.basis.T)[0]
    mac = float(np.clip(np.linalg.svd(qa.conj().T @ qb, compute_uv=False)[0] ** 2, 0.0, 1.0))
    overlap = 1.0 - 0.5 * float(np.abs(a.shares - b.shares).sum())
    return mac * max(overlap, 0.0), mac


def track(ref: Sequence[Mode], var: Sequence[Mode]) -> tuple[list[int | None], list[float]]:
    """Match each reference mode to a variant mode (one-to-one).

    Hungarian assignment maximising the total :func:`similarity`; a reference
    mode without a partner of similarity >= 0.2 (e.g. it left the band) is
    unmatched (``None``).

    Returns
    -------
    (index, mac) : list, list
        Index into ``var`` (or None) and the subspace MAC of each match (NaN
        if unmatched).
    """
    from scipy.optimize import linear_sum_assignment
    S = np.zeros((len(ref), len(var)))
    M = np.zeros_like(S)
    for i, a in enumerate(ref):
        for j, b in enumerate(var):
            S[i, j], M[i, j] = similarity(a, b)
    rows_, cols = linear_sum_assignment(-S)
    idx: list[int | None] = [None] * len(ref)
    mac = [math.nan] * len(ref)
    for i, j in zip(rows_, cols):
        if S[i, j] >= 0.2:
            idx[i] = int(j)
            mac[i] = float(M[i, j])
    return idx, mac


# --------------------------------------------------------------------------- runs

@dataclasses.dataclass
class Run:
    """One model of the studies: its modes, tracking and FRFs.

    Attributes
    ----------
    key, level : str
        Variation key and ``"higher"``/``"lower"``; ``("original", "original")``
        for the original model.
    values : dict
        Changed paths and their SI values.
    all_frequencies : ndarray
        Every natural frequency to :data:`F_MAX` [Hz], with multiplicity, sorted.
    modes : list of Mode
    match, mac : list
        For each original mode, the index of its partner here and the MAC.
    frf : dict
        ``{f_max: (f [Hz], axial H [Pa s/m^3], lateral H [(m/s^2)/N])}``.
    """

    key: str
    level: str
    values: dict[str, float]
    all_frequencies: np.ndarray
    modes: list[Mode]
    match: list[int | None] = dataclasses.field(default_factory=list)
    mac: list[float] = dataclasses.field(default_factory=list)
    frf: dict = dataclasses.field(default_factory=dict)

    def tracked(self, i: int) -> float:
        """Frequency [Hz] of the partner of original mode ``i`` (NaN if none)."""
        j = self.match[i]
        return math.nan if j is None else self.modes[j].frequency


@dataclasses.dataclass
class Studies:
    """All runs of the seed's studies.

    Attributes
    ----------
    base : Run
        The original model.
    runs : dict
        ``{(key, level): Run}``.
    z0 : float
        Characteristic impedance ``rho a / A_f`` of the steel line [Pa s/m^3]
        (Korteweg wave speed), the reference of the axial FRF's dB.
    times : dict
        Wall times [s]: ``"modes"``, ``"frf"``.
    """

    base: Run
    runs: dict
    z0: float
    times: dict

    def run(self, key: str, level: str) -> Run:
        """The run of variation ``key`` at ``level``."""
        return self.runs[(key, level)]

    def change(self, key: str, level: str, i: int) -> float:
        """Relative change of the tracked original mode ``i`` (NaN if lost)."""
        return self.run(key, level).tracked(i) / self.base.modes[i].frequency - 1.0

    def index_near(self, f: float, family: str | None = None, kind: str | None = None) -> int:
        """Index of the original mode nearest ``f`` Hz (of a family / kind)."""
        cand = [i for i, m in enumerate(self.base.modes)
                if (family is None or m.family == family) and (kind is None or m.kind == kind)]
        return min(cand, key=lambda i: abs(self.base.modes[i].frequency - f))

    def axial_indices(self) -> list[int]:
        """Original modes of the axial family (liquid, axial wall, accumulator)."""
        return [i for i, m in enumerate(self.base.modes) if m.family == "axial"]


def _korteweg(model: Model, section: str = "tube") -> float:
    """Thin-wall Korteweg wave speed of the liquid in ``section`` [m/s]."""
    sec = next(s for s in model.sections if s.name == section)
    K, rho = model.fluid.bulk_modulus, model.fluid.density
    d = 2 * sec.inner_radius
    return math.sqrt(K / rho / (1.0 + K * d / (sec.material.youngs_modulus * sec.thickness)))


def _modal_run(model: Model, key: str, level: str, values: dict) -> Run:
    mu = undamped(model)
    ds = natural_frequencies(mu, f_max=F_MAX)
    return Run(key=key, level=level, values=values,
               all_frequencies=np.sort(ds.frequency.values), modes=_modes(mu, ds))


def _frf(model: Model, f_max: float, n_points: int):
    f = np.linspace(f_max / n_points, f_max, n_points)
    ha = frequency_response(model, f, excite=AXIAL_EXCITE, respond=AXIAL_RESPOND)[AXIAL_RESPOND]
    hl = frequency_response(model, f, excite=LATERAL_EXCITE,
                            respond=LATERAL_RESPOND)[LATERAL_RESPOND]
    return f, ha.values, hl.values


def compute(model: Model | None = None, *, n_points: int = N_POINTS,
            with_frf: bool = True, variations: Sequence[Variation] = VARIATIONS) -> Studies:
    """Run the studies.

    Parameters
    ----------
    model : Model, optional
        The original (damped) model; default :func:`system1`.  FRFs use it
        and its variants as they are; modes use their undamped versions.
    n_points : int
        Frequencies per FRF curve.
    with_frf : bool
        Compute the FRF overlays (False: modes only).
    variations : sequence of Variation

    Returns
    -------
    Studies
    """
    model = system1() if model is None else model
    tube = next(s for s in model.sections if s.name == "tube")
    z0 = model.fluid.density * _korteweg(model) / tube.fluid_area
    t0 = time.perf_counter()
    base = _modal_run(model, "original", "original", {})
    base.match, base.mac = list(range(len(base.modes))), [1.0] * len(base.modes)
    variants = {}
    runs = {}
    for v in variations:
        for level in LEVELS:
            vm, values = vary(model, v, level)
            variants[(v.key, level)] = vm
            r = _modal_run(vm, v.key, level, values)
            r.match, r.mac = track(base.modes, r.modes)
            runs[(v.key, level)] = r
    t1 = time.perf_counter()
    if with_frf:
        for f_max in sorted({v.f_max for v in variations}):
            base.frf[f_max] = _frf(model, f_max, n_points)
        for v in variations:
            for level in LEVELS:
                runs[(v.key, level)].frf[v.f_max] = _frf(variants[(v.key, level)], v.f_max,
                                                         n_points)
    t2 = time.perf_counter()
    return Studies(base=base, runs=runs, z0=z0, times={"modes": t1 - t0, "frf": t2 - t1})


@functools.lru_cache(maxsize=1)
def studies() -> Studies:
    """The studies on the default System 1 model, computed once per process."""
    return compute()


# --------------------------------------------------------------------------- quantities

def _ordered_violation(base: np.ndarray, var: np.ndarray, lo: float, hi: float) -> float:
    """Largest relative distance of the ordered ratios ``var_n / base_n`` from
    ``[lo, hi]`` (0 if all inside), over the modes present in both lists."""
    n = min(base.size, var.size)
    if n == 0:
        return math.nan
    r = var[:n] / base[:n]
    return float(max(0.0, np.max(lo - r), np.max(r - hi)))


def _factor(st: Studies, v: Variation, level: str) -> float:
    """Ratio new / original of the varied property."""
    run = st.run(v.key, level)
    p = v.paths[0]
    return run.values[p] / _get(system1(), p) if v.absolute else \
        (v.higher if level == "higher" else v.lower)


def _wall_share(m: Mode) -> float:
    """Upper bound of the kinetic-energy share carried by a wall: axial wall
    + bending (wall and liquid moving laterally) + torsion."""
    return m.share("axial_wall") + m.share("bending") + m.share("torsion")


@dataclasses.dataclass(frozen=True)
class _Key:
    """Original modes the comparison refers to."""

    liquid: int      # pipefsi's liquid mode nearest the seed's hose-study 277.7 Hz
    near: int        # pipefsi's mode nearest the seed's pipe-study 163.8 Hz
    axial: list      # all axial-family modes


def _keys(st: Studies) -> _Key:
    return _Key(liquid=st.index_near(_BY_KEY["hose_length"].seed_mode, kind="liquid"),
                near=st.index_near(_BY_KEY["pipe_modulus"].seed_mode),
                axial=st.axial_indices())


def _mode_for(st: Studies, v: Variation) -> int:
    """The pipefsi mode compared with the seed's Table 5 mode of ``v``."""
    k = _keys(st)
    return k.liquid if v.part == "hose" else k.near


# --------------------------------------------------------------------------- rows

_CASE_BOUNDS = "seed studies: variational bounds"
_CASE_RAYLEIGH = "seed studies: density, first order"
_CASE_KORTEWEG = "seed studies: pipe modulus and liquid mode"
_CASE_TRENDS = "seed studies: trends"
_CASE_T4 = "seed Table 4 (pipe modulus)"
_CASE_T5 = "seed Table 5 (two modes)"
#: numerical accuracy of the ordered-frequency ratios: the eigensolver's
#: residuals are <= 1e-8, frequencies agree with closed forms to ~1e-9
#: (tests/test_validation_*), so 1e-6 leaves a factor 1000 and is still
#: 10^4 times smaller than the ranges being checked (~1e-2).
_TOL_BOUND = 1e-6


def rows(st: Studies | None = None) -> list[Row]:
    """Checkable rows of the seed studies for ``pipefsi verify``.

    ``status='check'`` rows follow from physics for any geometry:

    * *variational bounds* (min-max theorem of the undamped, conservative
      model): scaling the moduli of one part by ``lam`` scales the stiffness
      form of that part only, so every ordered natural frequency satisfies
      ``1 <= f'_n / f_n <= sqrt(lam)`` (``lam > 1``; reversed below 1);
      scaling a density by ``lam`` gives ``lam^-1/2 <= f'_n / f_n <= 1``;
    * *first-order density sensitivity* (Rayleigh / Hellmann-Feynman): the
      relative change of a mode is ``-(lam - 1) s / 2`` to first order, ``s``
      the share of its kinetic energy carried by the varied wall, bounded
      here by the mode's whole wall share;
    * *Korteweg*: the liquid mode feels the pipe's modulus through the
      liquid's wave speed in the steel only;
    * *trends*: the hose is the most compliant part of the liquid column, so
      a longer hose lowers, a shorter one raises every axial-family mode.

    ``status='known limitation'`` rows compare with the seed's numbers: the
    rig's geometry is assumed, so they inform and neither pass nor fail.
    """
    st = studies() if st is None else st
    out: list[Row] = []
    fb = st.base.all_frequencies
    key = _keys(st)
    # --- variational bounds
    for vkey, what in (("hose_moduli", "stiffness"), ("pipe_modulus", "stiffness"),
                       ("hose_density", "mass"), ("pipe_density", "mass")):
        v = _BY_KEY[vkey]
        for level in LEVELS:
            lam = _factor(st, v, level)
            edge = math.sqrt(lam) if what == "stiffness" else 1.0 / math.sqrt(lam)
            lo, hi = sorted((1.0, edge))
            fv = st.run(vkey, level).all_frequencies
            n = min(fb.size, fv.size)
            out.append(Row(
                case=_CASE_BOUNDS,
                quantity=f"{v.title} x{lam:.3f}: worst excess of f'_n/f_n beyond "
                         f"[{lo:.4f}, {hi:.4f}] over the {n} ordered modes to {F_MAX:g} Hz",
                reference=0.0, computed=_ordered_violation(fb, fv, lo, hi),
                tolerance=_TOL_BOUND, kind="abs",
                note=f"min-max theorem: the {what} form of one part scaled by {lam:.3f}; "
                     f"tolerance = numerical accuracy of the frequencies ({_TOL_BOUND:g})"))
    # --- first-order density sensitivity of the axial-family modes
    for vkey in ("hose_density", "pipe_density"):
        v = _BY_KEY[vkey]
        for level in LEVELS:
            lam = _factor(st, v, level)
            for i in key.axial:
                m = st.base.modes[i]
                s = _wall_share(m)
                bound = 1.2 * 0.5 * abs(lam - 1.0) * s
                out.append(Row(
                    case=_CASE_RAYLEIGH,
                    quantity=f"{v.title} x{lam:.2f}: df/f of the {m.frequency:.1f} Hz {m.kind} mode",
                    reference=0.0, computed=st.change(vkey, level, i), tolerance=bound, kind="abs",
                    note=f"Rayleigh: |df/f| <= |lam-1| s/2 to first order, s <= {s:.4f} (the "
                         "mode's kinetic-energy share of axial wall + bending + torsion); x1.2 "
                         "covers the second-order term of a 20 % change"))
    # --- Korteweg: the liquid mode and the pipe's modulus
    v = _BY_KEY["pipe_modulus"]
    m0 = system1()
    a0 = _korteweg(m0)
    mL = st.base.modes[key.liquid]
    for level in LEVELS:
        a1 = _korteweg(m0.replace(v.paths[0], st.run(v.key, level).values[v.paths[0]]))
        dla = math.log(a1 / a0)
        dlf = math.log(st.run(v.key, level).tracked(key.liquid) / mL.frequency)
        out.append(Row(
            case=_CASE_KORTEWEG,
            quantity=f"E = {st.run(v.key, level).values[v.paths[0]] / 1e9:g} GPa: "
                     f"dln f / dln a_Korteweg of the {mL.frequency:.1f} Hz liquid mode",
            reference=0.5, computed=dlf / dla, tolerance=0.5, kind="abs",
            note=f"in [0, 1]: to first order dln f = sum_i (V_i/V) dln a_i over the steel "
                 f"segments' share of the liquid's strain energy (<= 1); the wall's own strain "
                 f"energy adds ~ its share ({mL.share('axial_wall'):.4f} of the kinetic energy) "
                 f"times dln E / dln a ({math.log(_factor(st, v, level)) / dla:.0f}); "
                 f"Korteweg dln a = {dla:+.4f}"))
    # --- trends: hose length
    v = _BY_KEY["hose_length"]
    for level, sign, word in (("higher", -1.0, "lower"), ("lower", 1.0, "raise")):
        ch = [st.change(v.key, level, i) for i in key.axial]
        frac = sum(1 for c in ch if sign * c > 0) / len(ch)
        out.append(Row(
            case=_CASE_TRENDS,
            quantity=f"hose length x{_factor(st, v, level):.1f}: share of the {len(ch)} "
                     f"axial-family modes whose frequency is {word}ed",
            reference=1.0, computed=frac, tolerance=0.0, kind="abs",
            note="the hose is the most compliant part of the liquid column (wave speed "
                 f"{_hose_speed(m0):.0f} m/s vs {a0:.0f} m/s in the steel); changes "
                 + ", ".join(f"{100 * c:+.1f} %" for c in ch)))
    # --- the seed's Table 4
    e_run = {lvl: st.run("pipe_modulus", lvl) for lvl in LEVELS}
    seed4 = {lvl: SEED_TABLE4[round(e_run[lvl].values["materials.steel.youngs_modulus"] / 1e9) * 1e9]
             for lvl in LEVELS if round(e_run[lvl].values["materials.steel.youngs_modulus"] / 1e9)
             * 1e9 in SEED_TABLE4}
    pairs = ((8, key.liquid, "its hose-study mode (Table 5), pipefsi's liquid mode"),
             (6, key.near, "its pipe-study mode (Table 5), pipefsi's nearest mode"))
    for j, i, what in pairs:
        m = st.base.modes[i]
        for lvl, s4 in seed4.items():
            ref = s4[j] / SEED_TABLE4[207e9][j] - 1.0
            out.append(Row(
                case=_CASE_T4,
                quantity=f"E = {e_run[lvl].values['materials.steel.youngs_modulus'] / 1e9:g} GPa: "
                         f"df/f, seed f{j + 1} ({SEED_TABLE4[207e9][j]} Hz) vs pipefsi "
                         f"{m.frequency:.1f} Hz {m.kind}",
                reference=ref, computed=st.change("pipe_modulus", lvl, i), tolerance=0.01,
                kind="abs", status="known limitation",
                note=f"seed f{j + 1} = {what}; geometry assumed, so the comparison informs "
                     "(1 percentage point would count as agreement)"))
    # --- the seed's Table 5
    for v in VARIATIONS:
        i = _mode_for(st, v)
        m = st.base.modes[i]
        for level in LEVELS:
            seed_f = v.seed_higher if level == "higher" else v.seed_lower
            out.append(Row(
                case=_CASE_T5,
                quantity=f"{v.title} {level} (pipefsi x{_factor(st, v, level):.3f}): df/f, seed "
                         f"{v.seed_mode} Hz vs pipefsi {m.frequency:.1f} Hz {m.kind}",
                reference=seed_f / v.seed_mode - 1.0, computed=st.change(v.key, level, i),
                tolerance=0.02, kind="abs", status="known limitation",
                note="the seed does not state its variation (pipefsi assumes the factor shown) "
                     "nor its geometry: only the sign is comparable; 2 percentage points "
                     "would count as agreement"))
    return out


def _hose_speed(model: Model) -> float:
    """Liquid wave speed in the hose from pipefsi's section coefficients [m/s]."""
    from ..model import Pipe
    hose = next(el for el in model.elements if isinstance(el, Pipe) and el.kind == "hose")
    rho = model.fluid.density
    sec = hose.section
    # effective bulk modulus from the thin-wall hoop compliance (an estimate for the note)
    d, e = 2 * sec.inner_radius, sec.thickness
    K = model.fluid.bulk_modulus
    return math.sqrt(K / rho / (1.0 + K * d / (sec.material.hoop * e)))

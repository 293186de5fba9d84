"""The solver core: exact dynamic stiffness assembled on the nodes.

Unknowns are 7 per node, ``q = (u, theta, P)`` in the global frame
(:data:`pipefsi.state.END_DISPLACEMENTS`), less the restrained ones and the
pressure of open ends, plus one liquid volume per accumulator and per
orifice.  Every line element contributes its exact end stiffness
(:mod:`pipefsi.elements.stiffness`), point components their polynomial
terms, and the system

    K(omega) q = f

is the node balance of :mod:`pipefsi.state`: force and moment on each node,
and in the P slot the liquid volume leaving the line there.

* Accumulator (volume ``z_a`` into the gas, ``P = j omega Za z_a``) and
  orifice (volume ``z_o`` through it, ``P_from - P_to = j omega Zo z_o``)
  keep their volume as an unknown, so ``K`` has no poles of their own and
  stays symmetric: the accumulator adds ``[[., -1], [-1, j omega Za]]`` on
  ``(P, z_a)``, the orifice ``[[., ., -1], [., ., 1], [-1, 1, j omega Zo]]``
  on ``(P_from, P_to, z_o)``.  The orifice is a massless rigid body: its two
  nodes share their structural unknowns.
* ``det G`` of the station-level system (every sub-segment's state an
  unknown) equals ``det K * prod_e D_e`` up to a constant, ``D_e`` the
  clamped-end determinant of each line segment (entire, its zeros the
  segment's clamped resonances): :meth:`Factorisation.logdet` returns the
  logarithm of the product, an entire function of ``omega``, for the
  argument principle.
* With ``interior=True`` every line element also gets a node at
  ``INTERIOR_POINT`` of its length.  A mode in which every end of an element
  is at rest (a clamped element between rigid supports, or a symmetric
  split) is invisible in ``K^-1``; with the interior node it is not, unless
  it also vanishes there, which the irrational split point excludes for
  non-dispersive waves.  The eigensolver uses it; the forced response does
  not need it.

The unknowns are scaled, ``q = D x`` and ``K_s = D K D / Fs`` (symmetric),
with constant scales, so that entries of every kind are of order one.

Factorisation is block elimination vectorised over frequency, node blocks
in a minimum-degree order (a tree is eliminated from its leaves with no
fill-in; loops add a little), each 7x7 pivot solved with partial pivoting.
"""

from __future__ import annotations

import functools

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..elements.bend import bend_properties, ry_rotation
from ..elements.line import LineKernel, line_kernel
from ..elements.point import Orifice
from ..elements.stiffness import MAX_PIECE_KL, negative_count
from ..elements.straight import LineProperties, line_properties
from ..errors import ModelError
from ..model import Bend, Model, Pipe
from ..state import (END_DISPLACEMENTS, END_FORCE_SIGN, END_FORCES, FORCE_DOFS, N_END, N_STATE,
                     NODE_DOFS, P, ZETA, end_rotation, state_rotation)

__all__ = ["NodalSystem", "ElementMesh", "Factorisation", "INTERIOR_POINT", "parse_location",
           "effective_restraints"]

#: Where the eigensolver's interior node splits each line element (fraction of
#: its length): 1/phi^2, whose sub-lengths have an irrational ratio.
INTERIOR_POINT = (3.0 - math.sqrt(5.0)) / 2.0


def parse_location(text: str) -> tuple[str, float | None, str]:
    """Split ``"NODE:DOF"`` or ``"ELEMENT@S:QTY"`` into (name, s or None, dof)."""
    if not isinstance(text, str) or text.count(":") != 1:
        raise ModelError(f"location {text!r}: expected NODE:DOF (e.g. 'B:uy') or "
                         "ELEMENT@DISTANCE:QUANTITY (e.g. 'P1@0.5:p')")
    where, dof = text.split(":")
    if "@" in where:
        name, s = where.split("@", 1)
        try:
            return name, float(s), dof.strip()
        except ValueError:
            raise ModelError(f"location {text!r}: distance {s!r} along the element must be a "
                             "number in m") from None
    return where, None, dof.strip()


def effective_restraints(model: Model) -> dict[str, frozenset[str]]:
    """Rigid restraints per node, each applied once per rigid group of nodes.

    Nodes joined by orifices (massless rigid bodies of no length) move
    together; a DOF restrained at several of them is kept at the first node
    (in model order) that has it, where the group's reaction is reported.
    """
    root = _orifice_groups(model)
    seen: set[tuple[str, str]] = set()
    out = {}
    for nd in model.nodes:
        g = root[nd.name]
        keep = set()
        for dof in nd.fixed:
            if (g, dof) not in seen:
                seen.add((g, dof))
                keep.add(dof)
        out[nd.name] = frozenset(keep)
    return out


def _orifice_groups(model: Model) -> dict[str, str]:
    """Node name -> name of the first node of its rigid (orifice-joined) group."""
    parent = {nd.name: nd.name for nd in model.nodes}
    order = {nd.name: i for i, nd in enumerate(model.nodes)}

    def find(a: str) -> str:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a
    for el in model.elements:
        if isinstance(el, Orifice):
            a, b = find(el.start), find(el.end)
            if a != b:
                lo, hi = sorted((a, b), key=order.get)
                parent[hi] = lo
    return {nd.name: find(nd.name) for nd in model.nodes}


@dataclass(frozen=True)
class ElementMesh:
    """Stations of one element for post-processing (states at equal pieces)."""

    name: str
    form: str                     #: "line" (field equations along it) or "orifice"
    first_station: int            #: station index of the start end
    pieces: int                   #: number of equal pieces (1 for an orifice)
    length: float                 #: [m] (arc length of a bend)
    Q: np.ndarray                 #: 14x14 local -> global state rotation at the start
    props: LineProperties | None  #: field-equation coefficients (lines only)
    kernel: LineKernel | None = None  #: field equations (lines only)
    curvature: float = 0.0        #: 1/R [1/m]: the frame at s is Q(0) turned by s/R about ey

    @property
    def kind(self) -> str:
        """Deprecated name of :attr:`form`."""
        from .._deprecation import warn_renamed
        warn_renamed("ElementMesh.kind", "ElementMesh.form", "ElementMesh")
        return self.form

    def rotations(self, s: np.ndarray) -> np.ndarray:
        """14x14 local -> global state rotations at distances ``s`` [m], ``(k, 14, 14)``."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        if self.curvature == 0.0:
            return np.broadcast_to(self.Q, s.shape + self.Q.shape)
        out = np.empty(s.shape + (N_STATE, N_STATE))
        out[:] = np.eye(N_STATE)
        R = self.Q[:3, :3] @ ry_rotation(s * self.curvature)
        for k in range(4):
            out[:, 3 * k:3 * k + 3, 3 * k:3 * k + 3] = R
        return out

    def station_rotations(self) -> np.ndarray:
        """Rotations at the element's stations, ``(pieces + 1, 14, 14)``."""
        return self.rotations(np.linspace(0.0, self.length, self.pieces + 1))

    @property
    def last_station(self) -> int:
        """Station index of the end node's end."""
        return self.first_station + self.pieces

    @property
    def piece_length(self) -> float:
        """Piece length [m]."""
        return self.length / self.pieces if self.form == "line" else 0.0


def _ragged_arange(sizes: np.ndarray) -> np.ndarray:
    """``0 .. sizes[0]-1, 0 .. sizes[1]-1, ...`` concatenated (int array)."""
    sizes = np.asarray(sizes, dtype=np.int64)
    return np.arange(int(sizes.sum())) - np.repeat(np.cumsum(sizes) - sizes, sizes)


@functools.lru_cache(maxsize=256)
def _cached_kernel(section, fluid, curvature: float, flexibility: float, mean_velocity: float,
                   tension: float, omega_max: float):
    """The :class:`~pipefsi.elements.line.LineKernel` of a line and its largest
    wavenumber up to ``omega_max`` [1/m]: pure functions of their (immutable,
    hashable) arguments, kept across systems (the variants of a study share
    their sections)."""
    props = bend_properties(line_properties(section, fluid), flexibility)
    kern = line_kernel(props, curvature, mean_velocity, tension)
    kmax = kern.max_wavenumber(omega_max)
    return kern, kmax, kernel_is_reciprocal(kern, omega_max, kmax)


#: lengths [1 / kmax] at which :func:`kernel_is_reciprocal` tests a kernel:
#: a short piece, about one and a half waves and a piece that the kernel
#: halves several times
_RECIPROCITY_LENGTHS = (0.37, 2.9, 23.0)


def kernel_is_reciprocal(kern: LineKernel, omega_max: float, kmax: float) -> bool:
    """Whether a line kernel's end stiffness is complex symmetric.

    Tested on its nonzeros at a generic complex frequency (about
    ``0.38 omega_max``, slightly damped) and three lengths (short, about a
    wavelength, many wavelengths: :data:`_RECIPROCITY_LENGTHS`): each pair
    ``K_rc, K_cr`` within ``1e-13 sqrt(R_r R_c)``, ``R_i`` the largest
    modulus in row ``i`` (the entries span many orders of magnitude in
    physical units; this is the scale of entry ``(r, c)`` in the balanced
    matrix, as the node system's scaled unknowns see it).  A model at rest is reciprocal, a mean
    flow is not (its kernels are never tested: they are non-symmetric by
    construction).  The assembly into the node system is a congruence
    (``Q^T K Q`` with the end rotations, scaled by ``s_a s_b``), so ``K``
    of the node system is symmetric exactly when every kernel and the
    point terms are (:attr:`NodalSystem.symmetric`).

    Parameters
    ----------
    kern : LineKernel
    omega_max : float
        Largest angular frequency of the analysis [rad/s].
    kmax : float
        The kernel's largest wavenumber up to it [1/m].

    Returns
    -------
    bool
    """
    if kern.mean_velocity != 0.0:
        return False
    w = max(omega_max, 1.0) * complex(0.3819660112501051, 0.0557280900008367)
    k = max(kmax, 1e-9)
    lengths = np.array(_RECIPROCITY_LENGTHS) / k
    vals = kern.stiffness(np.array([w]), lengths, kmax, dense=False, logdet=False)[0][0]
    rows, cols = kern.nonzeros
    K = np.zeros((lengths.size, N_STATE, N_STATE), dtype=complex)
    K[:, rows, cols] = vals
    R = np.abs(K).max(axis=2)
    d = np.abs(K - np.swapaxes(K, 1, 2))
    return bool(np.all(np.isfinite(K)) and np.all(d <= 1e-13 * np.sqrt(R[:, :, None]
                                                                     * R[:, None, :])))


@functools.lru_cache(maxsize=64)
def _rotation_candidates_cached(rows: bytes, cols: bytes):
    nz_rows = np.frombuffer(rows, dtype=np.int64)
    nz_cols = np.frombuffer(cols, dtype=np.int64)
    grp = np.array([0, 0, 0, 1, 1, 1, 2] * 2) + np.repeat([0, 3], 7)
    size = np.bincount(grp, minlength=6)                  # 3, 3, 1 per end
    first = np.searchsorted(grp, np.arange(6))
    gi, gj = grp[nz_rows], grp[nz_cols]
    m = size[gi] * size[gj]                               # candidates of each nonzero
    tt = np.repeat(np.arange(nz_rows.size), m)
    k = _ragged_arange(m)                                 # index within the nonzero's grid
    nj = size[gj][tt]
    aa = first[gi][tt] + k // nj
    bb = first[gj][tt] + k % nj
    for a in (aa, bb, tt):
        a.setflags(write=False)
    return aa, bb, tt


def _rotation_candidates(nz_rows: np.ndarray, nz_cols: np.ndarray):
    """Global ``(a, b)`` that a local nonzero ``(i, j)`` of a segment's end
    stiffness can reach through the end rotations (3x3 on ``u`` and
    ``theta``, 1 on ``zeta``), for every nonzero of a pattern.

    Returns ``aa, bb, tt`` (int arrays, read-only): candidate ``(aa, bb)``
    of nonzero ``tt``; the weight is ``Q[aa, i] Q[bb, j]``.  Cached per
    pattern (every straight pipe shares one).
    """
    return _rotation_candidates_cached(np.ascontiguousarray(nz_rows, dtype=np.int64).tobytes(),
                                       np.ascontiguousarray(nz_cols, dtype=np.int64).tobytes())


class NodalSystem:
    """The node-level dynamic stiffness system of a model.

    Parameters
    ----------
    model : Model
    omega_max : float
        Largest ``|omega|`` [rad/s] it will be evaluated at (sets the pieces
        of the element stiffnesses and of the post-processing stations).
    interior : bool, optional
        Add a node inside every line element (for the eigensolver).
    stations : {"pieces", "ends"}, optional
        Post-processing stations: equal pieces with ``|lambda| h <= 3``
        (modes, energies, interpolation by field matrices) or element ends
        only (forced response).

    Attributes
    ----------
    size : int
        Number of unknowns.
    meshes : dict of ElementMesh
        Post-processing stations per element.
    node_ends : dict node -> list of (station, sign)
        The element ends at each node: sign +1 for a start, -1 for an end.
    n_stations : int
    scale : (14,) ndarray
        Physical state = scale * scaled state, per component.
    """

    def __init__(self, model: Model, omega_max: float, *, interior: bool = False,
                 stations: str = "pieces") -> None:
        self.model = model
        self.omega_max = float(abs(omega_max))
        self.interior = bool(interior)
        self.fixed = effective_restraints(model)
        self._groups = _orifice_groups(model)
        self._keys: dict[str, tuple] = {}                 # element -> _line_key, found once
        self._layout_stations(stations)
        self._set_scales()
        self._number_unknowns()
        self._build_segments()
        self._build_points()
        self._build_scatter()
        self._order = _elimination_order(self.n_blocks, self._pairs)

    def with_values(self, model: Model) -> "NodalSystem":
        """The same system for a model that differs from this one only in values
        that keep its structure (the eigensolver's continuation in the
        dissipation): unknowns, layout, scales and the assembly map are
        shared, the section properties and point terms are those of ``model``.

        Raises ``ValueError`` if the structure differs.
        """
        import copy
        import dataclasses
        new = copy.copy(self)
        new.model = model
        new._keys = {}                                    # the keys of the new model's elements
        old_els, new_els = self.model.elements, model.elements
        if [e.name for e in old_els] != [e.name for e in new_els]:
            raise ValueError("with_values: the models have different elements")
        key_map: dict[tuple, tuple] = {}
        new._kernels, new._kmax, new._reciprocal = {}, {}, {}
        new_meshes = {}
        for eo, en in zip(old_els, new_els):
            m = self.meshes[eo.name]
            if isinstance(eo, Pipe):
                ko = self._line_key(eo)
                kn = new._add_kernel(en)
                if key_map.setdefault(ko, kn) != kn:
                    raise ValueError("with_values: sections are shared differently")
                kern = new._kernels[kn]
                m = dataclasses.replace(m, props=kern.props, kernel=kern)
            new_meshes[eo.name] = m
        new._group_keys = [key_map[k] for k in self._group_keys]
        new.meshes = new_meshes
        rows, cols = self._pt_rows, self._pt_cols
        new._pairs = set(self._pairs)
        new._build_points()
        if not (np.array_equal(rows, new._pt_rows) and np.array_equal(cols, new._pt_cols)):
            raise ValueError("with_values: the point components differ in structure")
        return new

    # ------------------------------------------------------------ layout
    def _layout_stations(self, stations: str) -> None:
        if stations not in ("pieces", "ends"):
            raise ValueError(f"stations must be 'pieces' or 'ends', got {stations!r}")
        self.meshes: dict[str, ElementMesh] = {}
        self._kernels: dict[tuple, LineKernel] = {}
        self._kmax: dict[tuple, float] = {}
        self._reciprocal: dict[tuple, bool] = {}
        st = 0
        for el in self.model.elements:
            if isinstance(el, Pipe):
                key = self._add_kernel(el)
                kern = self._kernels[key]
                L = self.model.length(el.name)
                n = max(1, int(math.ceil(self._kmax[key] * L / MAX_PIECE_KL))) \
                    if stations == "pieces" else 1
                Q = state_rotation(self.model.frame(el.name, 0.0))
                self.meshes[el.name] = ElementMesh(el.name, "line", st, n, L, Q, kern.props,
                                                   kern, kern.curvature)
                st += n + 1
            else:
                self.meshes[el.name] = ElementMesh(el.name, "orifice", st, 1, 0.0,
                                                   np.eye(N_STATE), None)
                st += 2
        self.n_stations = st
        self.node_ends: dict[str, list[tuple[int, int]]] = {nd.name: [] for nd in self.model.nodes}
        for el in self.model.elements:
            m = self.meshes[el.name]
            self.node_ends[el.start].append((m.first_station, +1))
            self.node_ends[el.end].append((m.last_station, -1))

    def _line_key(self, el) -> tuple:
        """Key of a line element's field equations: section, curvature, flexibility,
        mean velocity and static effective tension (found once per element)."""
        key = self._keys.get(el.name)
        if key is None:
            m = self.model
            if isinstance(el, Bend):
                shape = (m.curvature(el.name), m.flexibility(el.name))
            else:                                   # what curvature and flexibility give
                shape = (0.0, 1.0)
            key = (id(el.section),) + shape + (m.mean_velocity(el.name),
                                               m.effective_tension(el.name))
            self._keys[el.name] = key
        return key

    def _add_kernel(self, el) -> tuple:
        """The kernel of line element ``el`` (shared by elements of one key); returns the key."""
        key = self._line_key(el)
        if key not in self._kernels:
            args = (el.section, self.model.fluid) + key[1:] + (max(self.omega_max, 1e-12),)
            try:
                hash(args)
                kernel_of = _cached_kernel
            except TypeError:                      # a section that cannot be hashed
                kernel_of = _cached_kernel.__wrapped__
            kern, kmax, reciprocal = kernel_of(*args)
            if key[3] != 0.0:
                c = 1.0 / math.sqrt(kern.props.rho_f * abs(kern.props.inv_Ke))
                if abs(key[3]) >= c:
                    raise ModelError(f"element '{el.name}': mean_velocity {key[3]:g} m/s is not "
                                     f"below the wave speed of its liquid ({c:.4g} m/s); the flow "
                                     "terms hold for subsonic flow")
            self._kernels[key] = kern
            self._kmax[key] = kmax
            self._reciprocal[key] = reciprocal
        return key

    def _add_outlet_kernel(self, el, end: int) -> tuple:
        """The kernel of the segment of ``el`` at its outlet ``end``; returns its key."""
        import dataclasses
        key = self._line_key(el)
        okey = key + ("outlet", end)
        if okey not in self._kernels:
            self._kernels[okey] = dataclasses.replace(self._kernels[key], outlet=end)
            self._kmax[okey] = self._kmax[key]
            self._reciprocal[okey] = kernel_is_reciprocal(self._kernels[okey], self.omega_max,
                                                          self._kmax[okey])
        return okey

    def kernel(self, element: str) -> LineKernel:
        """The field equations of line element ``element``."""
        return self._kernels[self._line_key(self.model.element(element))]

    def _set_scales(self) -> None:
        lines = [m for m in self.meshes.values() if m.form == "line"]
        # the scales of the station-level system (pieces with |lambda| h <= 3)
        hs = []
        for el in self.model.elements:
            m = self.meshes[el.name]
            if m.form != "line":
                continue
            k = self._kmax[self._line_key(el)]
            hs.append(m.length / max(1, int(math.ceil(k * m.length / MAX_PIECE_KL))))
        h = _median(hs)
        EI = _median([abs(m.props.EI) for m in lines])
        Af = _median([float(m.props.Af) for m in lines])
        Fs = EI / h ** 3
        d = np.array([1.0] * 3 + [1.0 / h] * 3 + [Fs] * 3 + [Fs * h] * 3 + [Fs / Af, Af])
        self.scale = d
        self.force_scale = Fs
        #: scale of each end unknown (u, theta, P)
        self.q_scale = d[list(END_DISPLACEMENTS)]

    # --------------------------------------------------------- unknowns
    def _number_unknowns(self) -> None:
        """Global unknowns and their blocks (one per rigid group, one per interior node).

        Per rigid group: its free ``u, theta``; per node: its pressure (not
        at an open end) and the liquid volume of each element end meeting
        there; the volumes of accumulators and orifices; per interior node
        ``u, theta, P`` and the volumes of its two segment ends.
        """
        model = self.model
        groups = self._groups
        block_index: dict[str, int] = {}
        self._block_names: list[str] = []
        bid: list[int] = []                  # block of each unknown
        names: list[str] = []
        kinds: list[int] = []                # state component of each unknown (its scale)

        def new(block: str, name: str, kind: int) -> int:
            b = block_index.get(block)
            if b is None:
                b = block_index[block] = len(self._block_names)
                self._block_names.append(block)
            bid.append(b)
            names.append(name)
            kinds.append(kind)
            return len(bid) - 1
        struct: dict[str, list[int]] = {}
        group_fixed: dict[str, set] = {}
        for nd in model.nodes:
            group_fixed.setdefault(groups[nd.name], set()).update(self.fixed[nd.name])
        for nd in model.nodes:
            g = groups[nd.name]
            if g not in struct:
                fixed_g = group_fixed[g]
                struct[g] = [-1 if dof in fixed_g else new(g, f"{g}:{dof}", i)
                             for i, dof in enumerate(NODE_DOFS)]
        #: per node: its 6 structural unknowns (-1 where restrained) and its pressure (-1 if open)
        self.node_dofs: dict[str, np.ndarray] = {}
        for nd in model.nodes:
            g = groups[nd.name]
            p = -1 if nd.fluid == "open" else new(g, f"{nd.name}:p", P)
            self.node_dofs[nd.name] = np.array(struct[g] + [p])
        self.acc_dof: dict[str, int] = {}
        for nd in model.nodes:
            if nd.accumulator is not None and nd.fluid != "open":
                self.acc_dof[nd.name] = new(groups[nd.name], f"{nd.name}:volume", ZETA)
        self.orifice_dof: dict[str, int] = {}
        for el in model.elements:
            if isinstance(el, Orifice):
                self.orifice_dof[el.name] = new(groups[el.start], f"{el.name}:volume", ZETA)
        #: per line element: the points that bound its segments, each
        #: (distance, 7 unknowns u theta P, volume unknown of the segment end
        #: before it, of the segment start after it)
        self.points: dict[str, list] = {}
        for el in model.elements:
            if not isinstance(el, Pipe):
                continue
            L = model.length(el.name)
            z0 = new(groups[el.start], f"{el.name}:zeta(0)", ZETA)
            pts = [(0.0, self.node_dofs[el.start], -1, z0)]
            if self.interior:
                blk = f"{el.name}@"
                d = np.array([new(blk, f"{el.name}@{c}", i) for i, c in
                              enumerate(NODE_DOFS)] + [new(blk, f"{el.name}@p", P)])
                za = new(blk, f"{el.name}@zeta-", ZETA)
                zb = new(blk, f"{el.name}@zeta+", ZETA)
                pts.append((INTERIOR_POINT * L, d, za, zb))
            zl = new(groups[el.end], f"{el.name}:zeta(l)", ZETA)
            pts.append((L, self.node_dofs[el.end], zl, -1))
            self.points[el.name] = pts
        self.unknown_names: list[str] = names
        self.size = len(bid)
        self.block_of = np.array(bid, dtype=int)
        self.unknown_scale = self.scale[np.array(kinds, dtype=int)] if kinds else np.zeros(0)
        self.n_blocks = len(self._block_names)
        # each block's unknowns in ascending order, and each unknown's place in its block
        order = np.argsort(self.block_of, kind="stable")
        counts = np.bincount(self.block_of, minlength=self.n_blocks)
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(int)
        self.block_unknowns = np.split(order, starts[1:]) if self.n_blocks else []
        self._pos_in_block = np.zeros(self.size, dtype=int)
        self._pos_in_block[order] = np.arange(self.size) - np.repeat(starts, counts)

    # --------------------------------------------------------- segments
    def _build_segments(self) -> None:
        """The line segments between consecutive points of every line element
        (its two ends, and the interior node): per segment its section group,
        length, its 14 unknowns (-1 where restrained) and
        its end rotation, as arrays (:attr:`_seg_group`, :attr:`_seg_len`,
        :attr:`_seg_dofs`, :attr:`_seg_rot`)."""
        model = self.model
        self._group_keys: list[tuple] = []
        group_index: dict[tuple, int] = {}
        rots: dict[tuple, int] = {}
        rot_list: list[np.ndarray] = []
        groups, lens, rot_idx, d0s, d1s, z0s, z1s = ([] for _ in range(7))
        for el in model.elements:
            if not isinstance(el, Pipe):
                continue
            key = self._line_key(el)
            pts = self.points[el.name]
            outlet = model.outlet_end(el.name) if key[3] != 0.0 else None
            if not isinstance(el, Bend):                # one frame along a straight line
                Q = self.meshes[el.name].Q                  # blockdiag(R, R, R, R, 1, 1)
                ends = [Q[_END_ROWS[:, None], _END_ROWS[None, :]]] * len(pts)
            else:
                ends = [end_rotation(F) for F in model.frame(el.name, np.array([p[0] for p in pts]))]
            at_segment = None if outlet is None else (len(pts) - 2 if outlet == 1 else 0)
            for j in range(len(pts) - 1):
                s0, d0, _, z0 = pts[j]
                s1, d1, z1, _ = pts[j + 1]
                # the segment at a free outlet has its own kernel (docs/flow.md#ends)
                gkey = key if j != at_segment else self._add_outlet_kernel(el, outlet)
                gi = group_index.get(gkey)
                if gi is None:
                    gi = group_index[gkey] = len(self._group_keys)
                    self._group_keys.append(gkey)
                # each end in the element's frame at that end (they differ along a bend)
                rk = (ends[j].tobytes(), ends[j + 1].tobytes())
                r = rots.get(rk)
                if r is None:
                    r = rots[rk] = len(rot_list)
                    Q2 = np.zeros((2 * N_END, 2 * N_END))
                    Q2[:N_END, :N_END] = ends[j]
                    Q2[N_END:, N_END:] = ends[j + 1]
                    rot_list.append(Q2)
                groups.append(gi)
                lens.append(s1 - s0)
                rot_idx.append(r)
                d0s.append(d0)
                d1s.append(d1)
                z0s.append(z0)
                z1s.append(z1)
        n = len(groups)
        self._seg_group = np.array(groups, dtype=np.int64)
        self._seg_len = np.array(lens, dtype=float)
        self._seg_rot = np.array(rot_idx, dtype=np.int64)
        D = np.empty((n, 2 * N_END), dtype=np.int64)
        if n:
            D[:, :6] = np.array(d0s)[:, :6]
            D[:, 6] = z0s
            D[:, 7:13] = np.array(d1s)[:, :6]
            D[:, 13] = z1s
        self._seg_dofs = D
        self._rot = np.array(rot_list) if rot_list else np.zeros((0, 14, 14))
        # distinct (group, length) per group, the stiffness evaluated once each
        self._group_segments = [np.flatnonzero(self._seg_group == gi)
                                for gi in range(len(self._group_keys))]
        self._lengths: list[np.ndarray] = []
        self._seg_len_idx = np.zeros(n, dtype=int)
        for idx in self._group_segments:
            u, inv = _distinct_lengths(self._seg_len[idx])
            self._lengths.append(u)
            self._seg_len_idx[idx] = inv
        self._pairs = self._segment_pairs()

    def _segment_pairs(self) -> set:
        """Block pairs ``(i, j)`` that the segments couple: every pair of
        blocks among each segment's unknowns.  A segment's unknowns lie in
        at most two blocks (those of its two end points), found as the
        smallest and largest block of its unknowns; a segment with more is
        taken apart on its own."""
        if not self._seg_group.size:
            return set()
        D = self._seg_dofs
        B = np.where(D >= 0, self.block_of[np.maximum(D, 0)], -1)
        lo = np.where(B >= 0, B, np.iinfo(B.dtype).max).min(axis=1)
        hi = B.max(axis=1)
        two = np.all((B < 0) | (B == lo[:, None]) | (B == hi[:, None]), axis=1) & (hi >= 0)
        lo, hi = lo[two].tolist(), hi[two].tolist()
        pairs = set(zip(lo, lo)) | set(zip(lo, hi)) | set(zip(hi, lo)) | set(zip(hi, hi))
        for k in np.flatnonzero(~two):
            bl = set(B[k][B[k] >= 0].tolist())
            pairs.update((i, j) for i in bl for j in bl)
        return pairs

    def _build_points(self) -> None:
        """Constant and polynomial entries ``c0 + c1 omega + c2 omega^2`` (scaled):
        point components, and the node pressures as the ends' common ``-P``."""
        model = self.model
        rows, cols, coef = [], [], []

        def add(r: int, c: int, c0: complex, c1: complex = 0.0, c2: complex = 0.0) -> None:
            if r < 0 or c < 0:
                return
            rows.append(r)
            cols.append(c)
            coef.append((c0, c1, c2))

        def sym(r: int, c: int, v: float) -> None:
            add(r, c, v)
            add(c, r, v)
        for nd in model.nodes:
            dofs = self.node_dofs[nd.name]
            if nd.springs or nd.dampers:
                for i, dof in enumerate(NODE_DOFS):
                    if dof in nd.springs or dof in nd.dampers:   # pattern independent of values
                        add(dofs[i], dofs[i], nd.springs.get(dof, 0.0),
                            1j * nd.dampers.get(dof, 0.0))
            if nd.total_mass:
                for i in range(3):
                    add(dofs[i], dofs[i], 0.0, 0.0, -nd.total_mass)
            if nd.inertia.tobytes() != _NO_INERTIA and nd.inertia.any():
                for i in range(3):
                    for j in range(3):
                        if nd.inertia[i, j]:
                            add(dofs[3 + i], dofs[3 + j], 0.0, 0.0, -nd.inertia[i, j])
            if nd.name in self.acc_dof:
                acc, za = nd.accumulator, self.acc_dof[nd.name]
                sym(dofs[6], za, -1.0)
                # j omega Za = 1/Ca + j omega Rn - omega^2 Ln
                add(za, za, 1.0 / acc.compliance, 1j * acc.resistance(model.fluid),
                    -acc.inertance(model.fluid))
        # each end's generalised force -P(0) / +P(l) is the node's pressure:
        # rows (K q)_zeta(0) - P = 0 and (K q)_zeta(l) + P = 0, and the node's
        # volume balance sum_end zeta(l) - sum_start zeta(0) - zeta_out = 0:
        # per point, sym(z_after, P, -1) then sym(z_before, P, +1), as arrays
        pts = [pt for ps in self.points.values() for pt in ps]
        if pts:
            pz = np.array([(d[6], z_before, z_after) for _, d, z_before, z_after in pts],
                          dtype=int)
            Pn, zb, za = pz[:, 0], pz[:, 1], pz[:, 2]
            r4 = np.stack([za, Pn, zb, Pn], axis=1).ravel()
            c4 = np.stack([Pn, za, Pn, zb], axis=1).ravel()
            v4 = np.tile([-1.0, -1.0, 1.0, 1.0], len(pts))
            keep = (r4 >= 0) & (c4 >= 0)
            rows.extend(r4[keep].tolist())
            cols.extend(c4[keep].tolist())
            coef.extend((v, 0.0, 0.0) for v in v4[keep].tolist())
        for el in model.elements:
            if isinstance(el, Orifice):
                zo = self.orifice_dof[el.name]
                sym(self.node_dofs[el.start][6], zo, -1.0)
                sym(self.node_dofs[el.end][6], zo, 1.0)
                add(zo, zo, 0.0, 1j * el.linear_resistance(model.fluid), -el.inertance)
        rows = np.array(rows, dtype=int)
        cols = np.array(cols, dtype=int)
        coef = np.array(coef, dtype=complex).reshape(-1, 3)
        if rows.size:
            s = self.unknown_scale
            coef = coef * (s[rows] * s[cols] / self.force_scale)[:, None]
        self._pt_rows, self._pt_cols, self._pt_coef = rows, cols, coef
        self._pairs.update(zip(self.block_of[rows].tolist(), self.block_of[cols].tolist()))

    # ------------------------------------------------------- evaluation
    def segment_stiffness(self, group: int, omega: np.ndarray, lengths: np.ndarray, *,
                          count: bool = False, dense: bool = True, logdet: bool = True):
        """Local end stiffness and ``log D`` of segments of one section group.

        Returns ``(K (n, k, 14, 14), logdet (n, k))`` (physical units, local
        frame; ``logdet`` may be zeros unless asked for), and with ``count``
        the clamped-end counts ``(n, k)``.
        """
        return self._key_stiffness(self._group_keys[group], omega, lengths, count=count,
                                   dense=dense, logdet=logdet)

    def _key_stiffness(self, key: tuple, omega: np.ndarray, lengths: np.ndarray, *,
                       count: bool = False, dense: bool = True, logdet: bool = True):
        """:meth:`segment_stiffness` of the kernel stored under ``key``."""
        kern = self._kernels[key]
        kmax = self._kmax[key]
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        if omega.size == 0:
            k = np.atleast_1d(lengths).shape[0]
            shape = (0, k, N_STATE, N_STATE) if dense else (0, k, kern.nonzeros[0].size)
            empty = (np.zeros(shape, complex), np.zeros((0, k), complex))
            return empty + ((np.zeros((0, k), np.int64),) if count else ())
        wmax = float(np.max(np.abs(omega)))
        if wmax > self.omega_max * (1 + 1e-9):
            kmax = max(kmax, kern.max_wavenumber(wmax))
        return kern.stiffness(omega, lengths, kmax, count=count, dense=dense, logdet=logdet)

    def element_stiffness(self, element: str, omega: np.ndarray, lengths: np.ndarray):
        """Local end stiffness of pieces of ``element`` of the given lengths."""
        return self._key_stiffness(self._line_key(self.model.element(element)), omega, lengths)

    def _segment_values(self, omega: np.ndarray, count: bool = False):
        """Local nonzeros of every segment's end stiffness ``(n, n_seg * nnz)``,
        ``sum log D`` and (with ``count``) the sum of the clamped-end counts."""
        n = omega.shape[0]
        uniform = self._seg_nnz_uniform          # every segment has the same pattern size
        if uniform:
            vals = np.empty((n, self._seg_group.size, uniform), dtype=complex)
        else:
            vals = np.empty((n, self._seg_nnz_total), dtype=complex)
        ld = np.zeros(n, dtype=complex)
        J0 = np.zeros(n, dtype=np.int64)
        for gi, Ls in enumerate(self._lengths):
            idx = self._group_segments[gi]
            res = self.segment_stiffness(gi, omega, Ls, count=count, dense=False)
            li = self._seg_len_idx[idx]
            ld += res[1][:, li].sum(axis=1)
            if count:
                J0 += res[2][:, li].sum(axis=1)
            if uniform:
                vals[:, idx] = res[0][:, li]
            else:
                pos = self._seg_offset[idx][:, None] + np.arange(res[0].shape[-1])[None, :]
                vals[:, pos] = res[0][:, li]
        return vals.reshape(n, -1), ld, J0

    def _build_scatter(self) -> None:
        """One sparse map from the segments' local nonzeros and the point
        entries to the flat block storage: rotation to the global frame,
        scaling and scattering in one product."""
        bs = [u.size for u in self.block_unknowns]
        self._pair_list = sorted(self._pairs)
        self._pair_off = {}
        off = 0
        for i, j in self._pair_list:
            self._pair_off[(i, j)] = off
            off += bs[i] * bs[j]
        self._flat_size = off
        us = self.unknown_scale
        bs_arr = np.array(bs)
        # offset of block pair (i, j) by its key i * n_blocks + j (sorted keys:
        # a dense n_blocks^2 table took 0.8 GB and 1.5 s at 10^4 nodes)
        nb_ = self.n_blocks
        keys = np.array([i * nb_ + j for i, j in self._pair_list], dtype=np.int64)
        offs = np.array([self._pair_off[p] for p in self._pair_list], dtype=np.int64)
        from ._nodal_impl import canonical, segment_terms
        tgt, src, val = [], [], []
        # each segment's local nonzeros (the pattern of its kernel) at an offset
        nnz = np.zeros(self._seg_group.size, dtype=np.int64)
        patterns = [self._kernels[key].nonzeros for key in self._group_keys]
        for gi, idx in enumerate(self._group_segments):
            nnz[idx] = patterns[gi][0].size
        self._seg_offset = np.concatenate([[0], np.cumsum(nnz)[:-1]]).astype(np.int64)
        self._seg_nnz_total = int(nnz.sum())
        self._seg_nnz_uniform = int(nnz[0]) if nnz.size and np.all(nnz == nnz[0]) else 0
        # global K[a, b] = sum_ij Q[a, i] K_loc[i, j] Q[b, j] over the local
        # nonzeros (i, j): candidate (a, b) of each from the block pattern of
        # the end rotation (3x3 on u and theta, 1 on zeta), weights Q[a,i] Q[b,j]
        ok = True
        for gi, seg_idx in enumerate(self._group_segments):
            if seg_idx.size == 0:
                continue
            nz_rows, nz_cols = patterns[gi]
            aa, bb, tt = _rotation_candidates(nz_rows, nz_cols)
            Qs = self._rot[self._seg_rot[seg_idx]]                                # (m, 14, 14)
            dofs = np.ascontiguousarray(self._seg_dofs[seg_idx])
            t, s_, v, good = segment_terms(
                aa, bb, np.ascontiguousarray(nz_rows[tt], dtype=np.int64),
                np.ascontiguousarray(nz_cols[tt], dtype=np.int64), tt, Qs, dofs,
                seg_idx.astype(np.int64), self._seg_offset, self.block_of, self._pos_in_block,
                bs_arr, keys, offs, nb_, us, float(self.force_scale))
            ok = ok and good
            tgt.append(t)
            src.append(s_)
            val.append(v)
        r, c = self._pt_rows.astype(np.int64), self._pt_cols.astype(np.int64)
        if r.size:
            br, bc = self.block_of[r], self.block_of[c]
            k = br * nb_ + bc
            i = np.minimum(np.searchsorted(keys, k), max(keys.size - 1, 0))
            ok = ok and np.array_equal(keys[i], k)
            tgt.append(offs[i] + self._pos_in_block[r] * bs_arr[bc] + self._pos_in_block[c])
            src.append(self._seg_nnz_total + np.arange(r.size))
            val.append(np.ones(r.size))
        if not ok:                                     # every pair was registered
            raise RuntimeError("assembly map: a block pair outside the pattern")
        n_src = self._seg_nnz_total + self._pt_rows.size
        # canonical form (sorted by target, then source; duplicates summed in
        # their order), as scipy's CSR conversion gives it
        tgt, src, val = (np.concatenate(a).astype(dt) if a else np.zeros(0, dt)
                         for a, dt in ((tgt, np.int64), (src, np.int64), (val, float)))
        order, first = canonical(tgt, src, n_src)
        rows, cols = tgt[order[first]], src[order[first]]
        data = np.add.reduceat(val[order], first) if first.size else np.zeros(0)
        self._map = (rows, cols, data)
        self._map_shape = (self._flat_size, n_src)
        self._scatter_csr = None

    @property
    def _scatter(self) -> sp.csr_matrix:
        """The assembly map as a sparse ``(flat, n_src)`` matrix (built on first use)."""
        if self._scatter_csr is None:
            rows, cols, data = self._map
            indptr = np.searchsorted(rows, np.arange(self._map_shape[0] + 1))
            self._scatter_csr = sp.csr_matrix((data, cols, indptr), shape=self._map_shape)
        return self._scatter_csr

    @property
    def n_sources(self) -> int:
        """Number of source values per frequency (:meth:`source_values`)."""
        if getattr(self, "_n_src", None) is None:
            self._n_src = sum(Ls.size * self._kernels[self._group_keys[g]].nonzeros[0].size
                              for g, Ls in enumerate(self._lengths)) + self._pt_rows.size
        return self._n_src

    def source_values(self, omega: np.ndarray, logdet: bool = False,
                      out: np.ndarray | None = None):
        """The assembly's source values at each frequency, ``(n, n_src)``.

        The local end-stiffness nonzeros of every distinct segment (section
        group and length: equal segments are evaluated once), then the point
        terms; :attr:`elimination_plan` scatters them into ``K``.  With
        ``logdet`` also ``sum log D`` over the segments, ``(n,)``.  ``out``
        (n, :attr:`n_sources`) complex, optional, receives the values.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        n = omega.shape[0]
        shape = (n, self.n_sources)
        if out is not None and (out.shape != shape or out.dtype != complex
                                or not out.flags.c_contiguous):
            raise ValueError(f"source_values: out must be a C-contiguous complex array of "
                             f"shape {shape}, got {out.dtype} {out.shape}")
        vals = np.empty(shape, dtype=complex) if out is None else out
        ld = np.zeros(n, dtype=complex)
        o = 0
        for gi, Ls in enumerate(self._lengths):
            K, lg = self.segment_stiffness(gi, omega, Ls, dense=False, logdet=logdet)
            vals[:, o:o + K.shape[1] * K.shape[2]] = K.reshape(n, -1)
            o += K.shape[1] * K.shape[2]
            if logdet:
                ld += lg @ np.bincount(self._seg_len_idx[self._group_segments[gi]],
                                       minlength=Ls.size)
        if self._pt_rows.size:
            c = self._pt_coef
            pt = vals[:, o:]
            pt[:] = c[:, 0]
            vary = np.flatnonzero(np.any(c[:, 1:] != 0, axis=1))      # springs are constant
            if vary.size:
                w = omega[:, None]
                pt[:, vary] += w * (c[vary, 1] + w * c[vary, 2])
        return (vals, ld) if logdet else vals

    @property
    def elimination_plan(self):
        """The :class:`~pipefsi.solve.kernel.EliminationPlan` of this system (built once)."""
        if getattr(self, "_plan", None) is None:
            from .kernel import elimination_plan
            rows, src, data = self._map
            n_seg = self._seg_group.size
            # each group's pattern size (straight pipes and bends differ)
            nnz_g = np.array([self._kernels[k].nonzeros[0].size for k in self._group_keys],
                             dtype=np.int64)
            base = np.concatenate([[0], np.cumsum([Ls.size * nnz_g[g]
                                                   for g, Ls in enumerate(self._lengths)])])
            total = self._seg_nnz_total
            is_seg = src < total
            if n_seg:
                seg = np.clip(np.searchsorted(self._seg_offset, src, side="right") - 1, 0, n_seg - 1)
                g = self._seg_group[seg]
                seg_src = base[g] + self._seg_len_idx[seg] * nnz_g[g] + (src - self._seg_offset[seg])
            else:
                seg_src = src
            src = np.where(is_seg, seg_src, src - total + base[-1])
            self._plan = elimination_plan(self.block_unknowns, self._pair_off, self._order,
                                          (rows, src, data), symmetric=self.symmetric)
        return self._plan

    @property
    def symmetric(self) -> bool:
        """Whether ``K(omega)`` is complex symmetric (reciprocal model).

        Every element and point component of a model at rest is reciprocal,
        so this holds to rounding; it lets the forced response take the
        LDL^T path of :func:`pipefsi.solve.kernel.solve_chunk`.  Tested on
        the parts: each line kernel once (:func:`kernel_is_reciprocal`, kept
        with the kernel across systems) and the point terms here; the
        assembly is a congruence, so ``K`` is symmetric exactly when its
        parts are (tests/test_kernel.py checks this against ``K`` itself).
        A mean flow makes ``K`` non-symmetric (docs/flow.md), however slow:
        such a system is never taken for symmetric.
        """
        if getattr(self, "_symmetric", None) is None:
            self._symmetric = (all(self._reciprocal[k] for k in self._group_keys)
                               and self._points_symmetric())
        return self._symmetric

    def _points_symmetric(self) -> bool:
        """Whether the point terms (each ``c0 + c1 omega + c2 omega^2``, summed
        per entry) are symmetric, to ``1e-13`` of the largest coefficient."""
        r, c, coef = self._pt_rows, self._pt_cols, self._pt_coef
        if r.size == 0:
            return True
        n = max(self.size, 1)
        key = np.concatenate([r * n + c, c * n + r])
        u, inv = np.unique(key, return_inverse=True)
        acc = np.zeros((2, u.size, 3), dtype=complex)
        np.add.at(acc[0], inv[:r.size], coef)
        np.add.at(acc[1], inv[r.size:], coef)
        return bool(np.abs(acc[0] - acc[1]).max() <= 1e-13 * np.abs(coef).max())

    def _flat(self, omega: np.ndarray, count: bool = False, logdet: bool = False):
        """The flat block storage of the scaled ``K``, ``(flat, n)`` (frequencies last:
        the sparse map then runs over contiguous rows), and ``sum log D``, counts."""
        vals, ld, J0 = self._segment_values(omega, count=count)
        if self._pt_rows.size:
            c = self._pt_coef
            w = omega[:, None]
            vals = np.concatenate([vals, c[:, 0] + w * (c[:, 1] + w * c[:, 2])], axis=1)
        flat = self._scatter @ np.ascontiguousarray(vals.T)
        return (flat, ld, J0) if logdet else flat

    def blocks(self, omega: np.ndarray, count: bool = False):
        """Block entries of the scaled ``K`` at each frequency.

        Returns
        -------
        A : dict (i, j) -> (n, b_i, b_j) complex
            Nonzero blocks between unknown blocks (views into one array).
        logd : (n,) complex
            ``sum log D`` of the line segments.
        clamped : (n,) int
            With ``count``: the segments' clamped-end resonances below each
            (real) ``omega`` of an undamped model.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        n = omega.shape[0]
        flat, ld, J0 = self._flat(omega, count=count, logdet=True)
        bs = [u.size for u in self.block_unknowns]
        A = {}
        for (i, j), off in self._pair_off.items():
            A[(i, j)] = np.moveaxis(flat[off:off + bs[i] * bs[j]].reshape(bs[i], bs[j], n), -1, 0)
        if count:
            return A, ld, J0
        return A, ld

    def matrices(self, omega: np.ndarray) -> list[sp.csc_matrix]:
        """Scaled ``K`` as sparse matrices at several frequencies (one evaluation)."""
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        return self.to_sparse(self._flat(omega).T)

    def matrices_and_derivatives(self, omega: np.ndarray, rel_radius: float = 1e-5):
        """``K`` and ``dK/domega`` as sparse matrices at several frequencies, in one evaluation.

        The derivative is the Cauchy integral on 4 points at ``rel_radius |omega|``:
        the trapezoid rule is exact to ``(radius / R)^4``, ``R`` the distance to
        the nearest pole of ``K`` (an element resonance; the small default radius
        keeps clear of one next to an eigenvalue), and rounding enters as
        ``eps |K| / radius`` (a central difference with a tiny step would
        amplify it).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        pts, combine = _cauchy_points(omega, rel_radius)
        flat = self._flat(pts.ravel()).T.reshape(omega.shape[0], 5, -1)
        return self.to_sparse(flat[:, 0]), self.to_sparse(combine(flat))

    def source_values_and_derivatives(self, omega: np.ndarray, rel_radius: float = 1e-5):
        """Source values of ``K`` and of ``dK/domega`` at each frequency, ``(n, n_src)`` each.

        The derivative by the same Cauchy integral as
        :meth:`matrices_and_derivatives` (the assembly is linear in the
        source values); :func:`pipefsi.solve.kernel.multiply` and
        :func:`~pipefsi.solve.kernel.solve_chunk` take them.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        pts, combine = _cauchy_points(omega, rel_radius)
        vals = self.source_values(pts.ravel()).reshape(omega.shape[0], 5, -1)
        return np.ascontiguousarray(vals[:, 0]), combine(vals)

    def to_sparse(self, flat: np.ndarray) -> list[sp.csc_matrix]:
        """Sparse matrices from flat block storage ``(n, flat)``."""
        if not hasattr(self, "_csc"):
            bs = [u.size for u in self.block_unknowns]
            rows, cols = [], []
            for (i, j) in self._pair_list:
                ri, cj = self.block_unknowns[i], self.block_unknowns[j]
                rows.append(np.repeat(ri, cj.size))
                cols.append(np.tile(cj, ri.size))
            r = np.concatenate(rows) if rows else np.zeros(0, int)
            c = np.concatenate(cols) if cols else np.zeros(0, int)
            order = np.lexsort((r, c))                       # CSC: by column, then row
            indptr = np.concatenate([[0], np.cumsum(np.bincount(c, minlength=self.size))])
            self._csc = (order, r[order].astype(np.int32), indptr.astype(np.int32))
        order, indices, indptr = self._csc
        return [sp.csc_matrix((flat[k, order], indices, indptr), shape=(self.size, self.size))
                for k in range(flat.shape[0])]

    def matrix(self, omega: complex) -> sp.csc_matrix:
        """Scaled ``K(omega)`` as a sparse matrix (one frequency)."""
        return self.matrices(np.array([omega]))[0]

    def factorise(self, omega: np.ndarray, *, inertia: bool = False,
                  logdet: bool = True) -> "Factorisation":
        """Factorise the scaled ``K`` at every frequency (block elimination).

        With ``inertia`` (real frequencies, undamped model) the factorisation
        also counts the natural frequencies below each ``omega``
        (:attr:`Factorisation.count`, Wittrick-Williams); without ``logdet``
        (a forced response) the determinant is not formed.
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        if inertia:
            A, ld, J0 = self.blocks(omega, count=True)
        else:
            (A, ld), J0 = self.blocks(omega), None
        return Factorisation(self, omega, A, ld, inertia=inertia, clamped=J0, logdet=logdet)

    # ------------------------------------------------- excitation, states
    def rhs(self, omega: np.ndarray, location: str) -> np.ndarray:
        """Scaled right-hand side of a unit excitation, shape ``(n, size)``.

        ``location`` is ``NODE:DOF`` with DOF one of ``fx fy fz mx my mz``
        (unit force [N] or moment [N m]), ``q`` (unit volume flow [m^3/s]
        injected from the node into the line) or ``p`` (unit pressure [Pa]
        at an open end).
        """
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        name, s, dof = parse_location(location)
        if s is not None:
            raise ModelError(f"excitation {location!r}: excitations act at nodes (NODE:DOF)")
        nd = self.model.node(name)
        b = np.zeros((omega.shape[0], self.size), dtype=complex)
        dofs = self.node_dofs[nd.name]
        us = self.unknown_scale / self.force_scale
        if dof in FORCE_DOFS:
            i = FORCE_DOFS.index(dof)
            if NODE_DOFS[i] in self.fixed[nd.name] or dofs[i] < 0:
                raise ModelError(f"excitation {location!r}: node {name!r} is rigidly restrained "
                                 f"in {NODE_DOFS[i]}, a load there does nothing")
            b[:, dofs[i]] = us[dofs[i]]
        elif dof == "q":
            if nd.fluid == "open":
                raise ModelError(f"excitation {location!r}: node {name!r} is open to a reservoir "
                                 "(P = 0); a flow source there does not enter the line")
            if np.any(omega == 0):
                raise ModelError(f"excitation {location!r}: a volume-flow source needs frequency > 0")
            # the volume balance: zeta_out = -V_in
            b[:, dofs[6]] = -(1.0 / (1j * omega)) * us[dofs[6]]
        elif dof == "p":
            if nd.fluid != "open":
                raise ModelError(f"excitation {location!r}: a pressure excitation acts at an open "
                                 f"end (fluid = \"open\"); node {name!r} is not one")
            # (K q)_zeta(0) = P and (K q)_zeta(l) = -P at the ends meeting there
            for pts in self.points.values():
                for _, d, z_before, z_after in (pts[0], pts[-1]):
                    if d is not dofs:
                        continue
                    if z_after >= 0:
                        b[:, z_after] += us[z_after]
                    if z_before >= 0:
                        b[:, z_before] -= us[z_before]
        else:
            raise ModelError(f"excitation {location!r}: unknown DOF {dof!r}; allowed: "
                             f"{', '.join(FORCE_DOFS)}, q, p")
        return b

    def _values(self, x: np.ndarray, idx: np.ndarray) -> np.ndarray:
        """Physical values of unknowns ``idx`` (0 where ``idx < 0``) from scaled ``x (n, size)``."""
        out = np.zeros(x.shape[:-1] + idx.shape, dtype=complex)
        live = idx >= 0
        out[..., live] = x[..., idx[live]] * self.unknown_scale[idx[live]]
        return out

    def station_states(self, x: np.ndarray, omega: np.ndarray,
                       excitation: str | None = None,
                       elements: set[str] | None = None) -> np.ndarray:
        """Physical global states at every station from scaled solutions.

        Parameters
        ----------
        x : (n, size) complex
            Scaled solutions (modes or responses), one per frequency.
        omega : (n,) complex
        excitation : str, optional
            The excitation (``NODE:p`` prescribes 1 Pa at an open end, a load
            enters the force through an orifice at its node).
        elements : set of str, optional
            Only the stations of these elements (the others are left 0).

        Returns
        -------
        (n, n_stations, 14) complex
        """
        x = np.atleast_2d(np.asarray(x))
        omega = np.atleast_1d(np.asarray(omega, dtype=complex))
        n = x.shape[0]
        prescribed = None
        if excitation is not None:
            name, _, dof = parse_location(excitation)
            prescribed = name if dof == "p" else None
        out = np.zeros((n, self.n_stations, N_STATE), dtype=complex)
        if elements is not None and any(isinstance(self.model.element(e), Orifice)
                                        for e in elements):
            elements = None              # the force through an orifice needs its neighbours
        for el in self.model.elements:
            m = self.meshes[el.name]
            if m.form == "line" and (elements is None or el.name in elements):
                s = np.linspace(0.0, m.length, m.pieces + 1)
                out[:, m.first_station:m.last_station + 1] = self._line_states(x, omega, el, s)
        for el in self.model.elements:
            if isinstance(el, Orifice) and elements is None:
                self._orifice_states(out, x, omega, el, prescribed, excitation)
        return out

    def node_state(self, x: np.ndarray, node: str, excitation: str | None = None) -> np.ndarray:
        """Physical global state of ``node`` from scaled solutions, its
        unknowns only: ``u, theta`` and ``P`` filled, forces and volume 0.

        Parameters
        ----------
        x : (n, size) complex
            Scaled solutions, one per frequency.
        node : str
        excitation : str, optional
            ``NODE:p`` prescribes 1 Pa at that (open) node.

        Returns
        -------
        (n, 14) complex
        """
        x = np.atleast_2d(np.asarray(x))
        q = self._values(x, self.node_dofs[node])
        if excitation is not None:
            name, _, dof = parse_location(excitation)
            if dof == "p" and name == node:
                q[:, 6] = 1.0
        out = np.zeros((x.shape[0], N_STATE), dtype=complex)
        out[:, 0:6] = q[:, 0:6]
        out[:, P] = q[:, 6]
        return out

    def _line_states(self, x, omega, el, s: np.ndarray) -> np.ndarray:
        """Global states at distances ``s`` along line element ``el`` (BVP on each segment)."""
        mesh = self.meshes[el.name]
        L = self.model.length(el.name)
        pts = self.points[el.name]
        out = np.empty((x.shape[0], s.shape[0], N_STATE), dtype=complex)
        Qs = mesh.rotations(s)                                          # (k, 14, 14) at s
        for (a, d0, _, z0), (b, d1, z1, _) in zip(pts[:-1], pts[1:]):
            last = b == L
            sel = np.flatnonzero((s >= a - 1e-12 * L) & ((s < b) | (last & (s <= b + 1e-12 * L))))
            if sel.size == 0:
                continue
            Qa, Qb = mesh.rotations(np.array([a, b]))                   # the frames at its ends
            q0 = self._values(x, np.concatenate([d0[:6], [z0]])) @ end_rotation(Qa[:3, :3])
            q1 = self._values(x, np.concatenate([d1[:6], [z1]])) @ end_rotation(Qb[:3, :3])
            ss = np.clip(s[sel] - a, 0.0, b - a)
            ends = (ss <= 1e-12 * L) | (ss >= (b - a) - 1e-12 * L)
            Sl = (end_states(self, el.name, omega, q0, q1, b - a, ss) if np.all(ends)
                  else states_between(self, el.name, omega, q0, q1, b - a, ss))
            out[:, sel] = np.einsum("kij,nkj->nki", Qs[sel], Sl)
        return out

    def _orifice_states(self, out, x, omega, el, prescribed, excitation=None) -> None:
        """States at an orifice's two stations: ``u, theta`` of its (shared) nodes,
        the force through it from the balance of the nodes on one side, ``zeta``
        its volume, ``P`` each side's pressure."""
        m = self.meshes[el.name]
        zeta = self._values(x, np.array([self.orifice_dof[el.name]]))[:, 0]
        F = self._force_through(out, omega, x, el, excitation)
        for st, nd in ((m.first_station, el.start), (m.last_station, el.end)):
            q = self._values(x, self.node_dofs[nd])
            if prescribed == nd:
                q[:, 6] = 1.0
            out[:, st, 0:6] = q[:, 0:6]
            out[:, st, 6:12] = F
            out[:, st, P] = q[:, 6]
            out[:, st, ZETA] = zeta

    def _force_through(self, out, omega, x, el, excitation=None) -> np.ndarray:
        """Force and moment (6) through an orifice, from the node balance of the
        nodes on one side of it (its end side, or for a component restrained
        there, its start side: each restraint acts once per rigid group)."""
        side = _side_nodes(self.model, el)
        other = [nd.name for nd in self.model.nodes
                 if self._groups[nd.name] == self._groups[el.start] and nd.name not in side]
        F_end = self._side_balance(out, omega, x, el, side, excitation)
        F_start = -self._side_balance(out, omega, x, el, other, excitation)
        held = np.array([any(dof in self.fixed[nm] for nm in side) for dof in NODE_DOFS])
        return np.where(held[None, :], F_start, F_end)

    def _side_balance(self, out, omega, x, el, nodes, excitation) -> np.ndarray:
        """Sum over ``nodes`` of ``sum_start g(0) - sum_end g(l) + f`` (without ``el``
        and without the orifices inside the set)."""
        n = omega.shape[0]
        F = np.zeros((n, 6), dtype=complex)
        for nm in nodes:
            nd = self.model.node(nm)
            for other in self.model.elements:
                if other.name == el.name:
                    continue
                mo = self.meshes[other.name]
                if other.start == nm and (isinstance(other, Pipe) or other.end not in nodes):
                    F += out[:, mo.first_station, 6:12]
                if other.end == nm and (isinstance(other, Pipe) or other.start not in nodes):
                    F -= out[:, mo.last_station, 6:12]
            qn = self._values(x, self.node_dofs[nm])
            u = qn[:, 0:3]
            th = qn[:, 3:6]
            w2 = omega[:, None] ** 2
            F[:, 0:3] += w2 * nd.total_mass * u
            F[:, 3:6] += w2 * (th @ nd.inertia)
            for i, dof in enumerate(NODE_DOFS):
                k = nd.springs.get(dof, 0.0) + 1j * omega * nd.dampers.get(dof, 0.0)
                vec = u if i < 3 else th
                F[:, i] -= k * vec[:, i % 3]
            if excitation is not None:           # the unit load of the excitation
                en, _, edof = parse_location(excitation)
                if en == nm and edof in FORCE_DOFS:
                    F[:, FORCE_DOFS.index(edof)] += 1.0
        return F


def _side_nodes(model: Model, orifice: Orifice) -> list[str]:
    """Nodes joined (through other orifices) to the end of ``orifice``, not to its start."""
    adj: dict[str, list[str]] = {}
    for el in model.elements:
        if isinstance(el, Orifice) and el.name != orifice.name:
            adj.setdefault(el.start, []).append(el.end)
            adj.setdefault(el.end, []).append(el.start)
    seen, todo = {orifice.end}, [orifice.end]
    while todo:
        a = todo.pop()
        for b in adj.get(a, []):
            if b not in seen:
                seen.add(b)
                todo.append(b)
    return sorted(seen)


def end_states(system: NodalSystem, element: str, omega: np.ndarray, q0: np.ndarray,
               q1: np.ndarray, length: float, s: np.ndarray) -> np.ndarray:
    """Local states at a segment's ends (``s`` each 0 or ``length``) from its
    end displacements, the forces by the segment's end stiffness -- the
    relation the node system solved."""
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    K, _ = system.element_stiffness(element, omega, np.array([length]))
    fe = np.einsum("nij,nj->ni", K[:, 0], np.concatenate([q0, q1], axis=1))
    out = np.zeros((omega.shape[0], np.size(s), N_STATE), dtype=complex)
    qd, gd = list(END_DISPLACEMENTS), list(END_FORCES)
    for j, sj in enumerate(np.atleast_1d(s)):
        if sj <= 0.5 * length:
            out[:, j, qd] = q0
            out[:, j, gd] = -fe[:, :N_END] * END_FORCE_SIGN
        else:
            out[:, j, qd] = q1
            out[:, j, gd] = fe[:, N_END:] * END_FORCE_SIGN
    return out


def states_between(system: NodalSystem, element: str, omega: np.ndarray, q0: np.ndarray,
                   q1: np.ndarray, length: float, s: np.ndarray) -> np.ndarray:
    """Local states at distances ``s`` inside a segment from its end displacements.

    The segment is cut at the points ``s`` and into pieces with
    ``|lambda| h <= 3`` (no piece has a clamped-end resonance), and the
    displacements of all cuts solve the chain of the pieces' end
    stiffnesses, ``K21 q_{j-1} + (K22 + K11') q_j + K12' q_{j+1} = 0``, by
    an LU with partial pivoting: singular only at a clamped-end resonance
    of the whole segment (a sub-segment's resonance, where its own
    stiffness has a pole, does no harm).  Forces follow from the piece on
    each point's left (on its right for the segment's start).  A point
    within :data:`_NEAR_CUT` pieces of another cut or of an end is not cut
    (a sliver piece's stiffness, ~1/h^3, loses every digit): its state is a
    third-order Taylor step of ``S' = A S`` from the nearest cut.

    Parameters
    ----------
    q0, q1 : (n, 7) complex
        Local end displacements at the segment's start and end.
    length : float
        Segment length [m].
    s : (k,) float
        Distances from the segment's start, in ``[0, length]``.

    Returns
    -------
    (n, k, 14) complex
        Local states.
    """
    omega = np.atleast_1d(np.asarray(omega, dtype=complex))
    n = omega.shape[0]
    s = np.clip(np.asarray(s, dtype=float), 0.0, length)
    out = np.zeros((n, s.shape[0], N_STATE), dtype=complex)
    if n == 0 or s.size == 0:
        return out
    # cuts: the ends, the points, and equal pieces no longer than h_max in between
    wmax = max(float(np.max(np.abs(omega))), 1e-300)
    key = system._line_key(system.model.element(element))
    kmax = system._kmax[key] if wmax <= system.omega_max \
        else system.kernel(element).max_wavenumber(wmax)
    h_max = MAX_PIECE_KL / max(kmax, 1e-300)
    eps = 1e-12 * max(length, 1e-300)
    pts = _cut_points(s, length, max(eps, _NEAR_CUT * h_max))
    cuts = [0.0]
    for a, b in zip(pts[:-1], pts[1:]):
        m = max(1, int(math.ceil((b - a) / h_max - 1e-9)))
        cuts += list(a + (b - a) * np.arange(1, m + 1) / m)
    cuts = np.array(cuts)
    cuts[-1] = length
    h = np.diff(cuts)
    hu, hi = np.unique(np.round(h / eps) * eps, return_inverse=True)
    Kp, _ = system.element_stiffness(element, omega, hu)        # (n, u, 14, 14), pole-free
    Kp = Kp[:, hi]                                               # (n, J, 14, 14)
    J = h.size
    n7 = N_END
    Q = np.zeros((n, J + 1, n7), dtype=complex)                  # displacements at the cuts
    Q[:, 0], Q[:, J] = q0, q1
    if J > 1:
        size = n7 * (J - 1)
        A = np.zeros((n, size, size), dtype=complex)
        rhs = np.zeros((n, size), dtype=complex)
        for j in range(1, J):                                    # junction j between pieces j-1, j
            r = slice(n7 * (j - 1), n7 * j)
            A[:, r, r] = Kp[:, j - 1, n7:, n7:] + Kp[:, j, :n7, :n7]
            if j > 1:
                A[:, r, n7 * (j - 2):n7 * (j - 1)] = Kp[:, j - 1, n7:, :n7]
            else:
                rhs[:, r] -= np.einsum("nij,nj->ni", Kp[:, 0, n7:, :n7], q0)
            if j < J - 1:
                A[:, r, n7 * j:n7 * (j + 1)] = Kp[:, j, :n7, n7:]
            else:
                rhs[:, r] -= np.einsum("nij,nj->ni", Kp[:, J - 1, :n7, n7:], q1)
        Q[:, 1:J] = np.linalg.solve(A, rhs[..., None])[..., 0].reshape(n, J - 1, n7)
    # generalised forces at the cuts: g(x_j) from the piece on the left, g(0) from the first
    G = np.empty_like(Q)
    G[:, 1:] = np.einsum("njab,njb->nja", Kp[:, :, n7:, :n7], Q[:, :-1]) \
        + np.einsum("njab,njb->nja", Kp[:, :, n7:, n7:], Q[:, 1:])
    G[:, 0] = -(np.einsum("nab,nb->na", Kp[:, 0, :n7, :n7], Q[:, 0])
                + np.einsum("nab,nb->na", Kp[:, 0, :n7, n7:], Q[:, 1]))
    full = np.zeros((n, J + 1, N_STATE), dtype=complex)
    full[:, :, list(END_DISPLACEMENTS)] = Q
    full[:, :, list(END_FORCES)] = G * END_FORCE_SIGN
    # each point from its nearest cut: the cut itself, or (a point closer than
    # _NEAR_CUT h_max to it, not a cut of its own) a Taylor step of S' = A S
    hi = np.clip(np.searchsorted(cuts, s), 0, J)
    lo = np.clip(hi - 1, 0, J)
    idx = np.where(np.abs(cuts[hi] - s) <= np.abs(s - cuts[lo]), hi, lo)
    gap = s - cuts[idx]
    out[:] = full[:, idx]
    off = np.flatnonzero(np.abs(gap) > eps)
    if off.size:
        A = system.kernel(element).system_matrix(omega)                 # (n, 14, 14)
        S = full[:, idx[off]]                                           # (n, m, 14)
        step, term = S.copy(), S
        for k in range(1, 4):   # |lambda gap| <= 3 _NEAR_CUT: the 4th term is below 1e-22
            term = np.einsum("nij,nmj->nmi", A, term) * (gap[off] / k)[None, :, None]
            step += term
        out[:, off] = step
    return out


#: a point closer than this to another cut (times the longest piece) is not a cut of
#: its own: a sliver piece's stiffness (~1/h^3) loses every digit; its state comes
#: from the nearest cut by a Taylor step of the field equations
_NEAR_CUT = 1e-6


def _cut_points(s: np.ndarray, length: float, near: float) -> np.ndarray:
    """Sorted cut points of :func:`states_between`: 0, ``length`` and the points ``s``
    that are more than ``near`` [m] from the cut before them and from ``length``."""
    keep = [0.0]
    for x in np.unique(s):
        if x - keep[-1] > near and length - x > near:
            keep.append(float(x))
    keep.append(float(length))
    return np.array(keep)


def _cauchy_points(omega: np.ndarray, rel_radius: float):
    """Each ``omega`` and 4 points on a circle of radius ``rel_radius |omega|``
    about it, ``(n, 5)``, and the trapezoid rule of the Cauchy integral for
    the derivative: ``combine(v (n, 5, ...)) -> dv/domega (n, ...)``."""
    e = np.exp(0.5j * np.pi * np.arange(4))
    r = rel_radius * np.abs(omega)
    pts = np.concatenate([omega[:, None], omega[:, None] + r[:, None] * e], axis=1)

    def combine(v: np.ndarray) -> np.ndarray:
        return np.einsum("nq...,q->n...", v[:, 1:], np.conj(e)) / (4 * r[:, None])
    return pts, combine


#: lengths closer than this (relative) share one end stiffness: segments of
#: one nominal length differ by rounding in the coordinates (1e-16), which
#: changes ``K`` by as much, far below every tolerance of the solver
_LENGTH_RTOL = 1e-13


def _distinct_lengths(lengths: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Representative lengths and the index of each length's representative.

    Sorted lengths within :data:`_LENGTH_RTOL` of the previous representative
    join it (its value is the first, smallest, of the run).
    """
    if lengths.size == 0:
        return lengths, np.zeros(0, dtype=int)
    order = np.argsort(lengths, kind="stable")
    reps: list[float] = []
    inv = np.empty(lengths.size, dtype=int)
    for i in order:
        L = float(lengths[i])
        if not reps or L - reps[-1] > _LENGTH_RTOL * reps[-1]:
            reps.append(L)
        inv[i] = len(reps) - 1
    return np.array(reps), inv


#: the bytes of a node's inertia when it has none (a bytes comparison costs
#: a tenth of ``ndarray.any`` on a 3x3)
_NO_INERTIA = np.zeros((3, 3)).tobytes()

#: rows of the 14-state that an end's displacements take (u, theta, zeta):
#: ``end_rotation(R)`` is ``state_rotation(R)`` at these rows and columns
_END_ROWS = np.array(END_DISPLACEMENTS)


def _median(values) -> float:
    """The median of a short list of floats, as ``numpy.median`` gives it (the
    mean of the two middle values for an even count) without its overhead."""
    v = sorted(values)
    n = len(v)
    if n == 0:
        return math.nan
    return float(v[n // 2]) if n % 2 else float((v[n // 2 - 1] + v[n // 2]) / 2.0)


def _elimination_order(n_blocks: int, pairs: set) -> list[int]:
    """Minimum-degree order of the block graph (leaves of a tree first; ties by index)."""
    import heapq
    adj = [set() for _ in range(n_blocks)]
    for i, j in pairs:
        if i != j:
            adj[i].add(j)
            adj[j].add(i)
    heap = [(len(adj[b]), b) for b in range(n_blocks)]
    heapq.heapify(heap)
    alive = [True] * n_blocks
    order = []
    while heap:
        d, p = heapq.heappop(heap)
        if not alive[p] or d != len(adj[p]):
            continue                      # stale entry
        order.append(p)
        alive[p] = False
        nb = adj[p]
        for a in nb:
            adj[a] |= nb - {a}
            adj[a].discard(p)
            heapq.heappush(heap, (len(adj[a]), a))
        adj[p] = set()
    return order


class Factorisation:
    """Block LU of the scaled ``K`` at many frequencies.

    Attributes
    ----------
    logdet : (n,) complex
        ``log det K_s + sum log D`` (an entire function of ``omega`` up to a
        constant; ``-inf`` real part where a pivot is exactly singular).
    negative : (n,) int or None
        With ``inertia=True`` (real symmetric ``K``): the number of negative
        eigenvalues of ``K_s`` (Sylvester's law on the block pivots).
    count : (n,) int or None
        With ``inertia=True``: ``negative + clamped``, the Wittrick-Williams
        count of natural frequencies below each ``omega`` (plus a constant:
        the count at ``omega -> 0+`` of rigid-body and static liquid states).
    """

    def __init__(self, system: NodalSystem, omega: np.ndarray, A: dict, logd: np.ndarray, *,
                 inertia: bool = False, clamped: np.ndarray | None = None,
                 logdet: bool = True) -> None:
        self.system = system
        self.omega = omega
        self._A = A
        n = omega.shape[0]
        done: set[int] = set()
        rows: dict[int, dict[int, np.ndarray]] = {}
        for (i, j), B in A.items():
            rows.setdefault(i, {})[j] = B
        self._steps = []
        ld = logd.copy()
        neg = np.zeros(n, dtype=int) if inertia else None
        with np.errstate(all="ignore"):
            for p in system._order:
                row = rows.get(p, {})
                App = row.get(p)
                nbrs = [j for j in row if j != p and j not in done]
                if App is None:  # pragma: no cover - every block has a diagonal
                    raise AssertionError("block without diagonal")
                if inertia:
                    neg += negative_count(App)
                if logdet:
                    sign, la = np.linalg.slogdet(App)
                    ld = ld + la + 1j * np.angle(sign)
                inv = _safe_inv(App)
                if nbrs:
                    R = np.concatenate([row[j] for j in nbrs], axis=2)
                    X = inv @ R
                    widths = [rows[p][j].shape[2] for j in nbrs]
                    splits = np.cumsum(widths)[:-1]
                    for i in nbrs:
                        Aip = rows[i][p]
                        U = Aip @ X
                        for j, Uj in zip(nbrs, np.split(U, splits, axis=2)):
                            r = rows[i]
                            if j in r:
                                r[j] = r[j] - Uj
                            else:
                                r[j] = -Uj
                    lower = [rows[i][p] for i in nbrs]
                else:
                    X, lower = None, []
                self._steps.append((p, inv, nbrs, X, lower))
                done.add(p)
        self.logdet = ld
        self.negative = neg
        self.count = None if neg is None else neg + (0 if clamped is None else clamped)

    def solve(self, b: np.ndarray) -> np.ndarray:
        """Solve ``K_s x = b`` at every frequency.

        Parameters
        ----------
        b : (n, size) or (n, size, k) or (size, k) complex
            Right-hand sides (a 2-D ``(size, k)`` array is shared by all frequencies).

        Returns
        -------
        x : same shape as ``b`` (``(n, size, k)`` for a shared ``b``)
        """
        sysm = self.system
        n = self.omega.shape[0]
        b = np.asarray(b, dtype=complex)
        vec = False
        if b.ndim == 2 and b.shape[0] == sysm.size and not (b.shape[0] == n and b.shape[1] == sysm.size):
            b = np.broadcast_to(b, (n,) + b.shape)
        elif b.ndim == 2:
            b = b[:, :, None]
            vec = True
        y = {p: b[:, sysm.block_unknowns[p], :].copy() for p in range(sysm.n_blocks)}
        with np.errstate(all="ignore"):   # an exactly singular pivot gives inf: checked by residual()
            for p, inv, nbrs, X, lower in self._steps:
                y[p] = inv @ y[p]
                for i, Aip in zip(nbrs, lower):
                    y[i] = y[i] - Aip @ y[p]
            for p, inv, nbrs, X, lower in reversed(self._steps):
                if nbrs:
                    y[p] = y[p] - X @ np.concatenate([y[j] for j in nbrs], axis=1)
        x = np.empty(b.shape, dtype=complex)
        for p in range(sysm.n_blocks):
            x[:, sysm.block_unknowns[p], :] = y[p]
        return x[:, :, 0] if vec else x


    def residual(self, x: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Relative residual ``|K x - b|_inf / (|K|_inf |x|_inf + |b|_inf)`` per frequency."""
        sysm = self.system
        x = np.asarray(x)
        b = np.asarray(b)
        vec = x.ndim == 2
        if vec:
            x, b = x[:, :, None], b[:, :, None]
        r = -b.astype(complex)
        rowsum = np.zeros((x.shape[0], sysm.size))
        with np.errstate(all="ignore"):
            for (i, j), B in self._A.items():
                ri, cj = sysm.block_unknowns[i], sysm.block_unknowns[j]
                r[:, ri] += B @ x[:, cj]
                rowsum[:, ri] += np.abs(B).sum(axis=2)
            num = np.abs(r).max(axis=(1, 2))
            den = rowsum.max(axis=1) * np.abs(x).max(axis=(1, 2)) + np.abs(b).max(axis=(1, 2))
            res = np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)
        # a solution that is not finite is no solution
        return np.where(np.all(np.isfinite(x), axis=(1, 2)) & np.isfinite(res), res, np.inf)


def _safe_inv(A: np.ndarray) -> np.ndarray:
    """Batched inverse; exactly singular pivots give inf (their frequency is an eigenvalue)."""
    try:
        return np.linalg.inv(A)
    except np.linalg.LinAlgError:
        out = np.empty_like(A)
        for i in range(A.shape[0]):
            try:
                out[i] = np.linalg.inv(A[i])
            except np.linalg.LinAlgError:
                out[i] = np.inf
        return out

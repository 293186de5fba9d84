"""Independent finite-element oracle for liquid-filled pipe frames.

This module discretises the energy form of docs/theory.md#energy-form (Hamilton's
principle) with linear finite elements.  It shares no code path with the
transfer-matrix solver in ``src/pipefsi`` and imports nothing from it: its
only purpose is to give tests an independent second opinion.

Model
-----
Per unit length of a straight pipe element, in its local frame (``ez`` along
the axis from the ``from`` node to the ``to`` node)::

    T = 1/2 [rho_t At uz_t^2 + rho_f Af w_t^2 + m |u_perp,t|^2
             + r |theta_perp,t|^2 + rho_t J thz_t^2]
    U = 1/2 [uz' w'] C^-1 [uz' w']^T
        + 1/2 [E It |theta_perp'|^2 + kappa G At |gamma|^2] + 1/2 G J thz'^2

with ``C = [[1/(E At), alpha/Af], [alpha/Af, 1/(Af Ke)]]``,
``gamma_x = ux' - theta_y``, ``gamma_y = uy' + theta_x``, ``J = 2 It``,
``m = rho_t At + rho_f Af`` and ``r = rho_t It + rho_f If``.  ``w`` is the
absolute axial liquid displacement.

Discretisation
--------------
* Each element is split into ``n_sub`` equal two-node elements with linear
  shape functions for every field.  Shear strain is integrated with one point
  (reduced integration, free of shear locking); everything else is integrated
  exactly.
* **Consistent** mass matrices (the same linear shape functions as the
  stiffness) are used throughout.
* Structural unknowns are six per mesh point in the global frame
  (``ux uy uz rx ry rz``); element ends share the named node's unknowns, so
  every node is a rigid joint (sharp elbow, tee).
* The liquid unknown ``w`` belongs to each element: an element has its own
  ``w`` at both of its end nodes.  At each node where two or more liquid ends
  meet, and at each ``"closed"`` line end, the volume constraint
  ``sum_ending Af (w - u.e) - sum_starting Af (w - u.e) = 0`` is enforced
  exactly by null-space elimination; an ``"open"`` end is left free
  (``P = 0`` is the natural condition).
* Rigid restraints remove degrees of freedom; grounded springs add to the
  stiffness diagonal; a point mass adds to the three translational masses.
* The dense symmetric-definite pencil is solved by ``scipy.linalg.eigh``;
  each eigenvalue is then replaced by the Rayleigh quotient of its vector,
  with the strain energy summed element by element as squares.  This
  restores full relative accuracy to low modes, which eigh alone computes to
  about ``eps * lambda_max`` absolute (up to 1e-7 relative on fine meshes,
  enough to split double roots and to lift rigid-body modes to ~1e-3 Hz).
* Modes below 1e-3 Hz are rigid-body modes and are dropped.
* Kinetic-energy shares per DOF component (:meth:`FEModes.kinetic_fraction`)
  tell mode families apart (liquid, axial, torsion, bending).

The frequency error is ``O(h^2)``; :func:`richardson_frequencies` combines
meshes ``h`` and ``h/2`` as ``(4 f_{h/2} - f_h) / 3``, matching modes by
their shapes.  For axial and liquid waves the extrapolated error is
``-(k h)^4 / 7680`` (``h`` the coarse element length; from the dispersion
relation of linear consistent-mass elements), e.g. 1.2e-6 for the 4th mode
of a column with ``n_sub = 40``; bending modes have a constant about 12
times larger.

Model format
------------
A plain ``dict``::

    {"nodes": {"A": {"position": (x, y, z),           # m
                     "fixed": ["ux", "rz"] or "all",  # optional
                     "springs": {"uy": 1e5},          # optional, N/m, N m/rad
                     "mass": 0.5,                     # optional, kg
                     "fluid": "closed" or "open"},    # optional, line ends only
               ...},
     "elements": [{"from": "A", "to": "B", "Ri": ..., "Ro": ..., "E": ...,
                   "nu": ..., "rho_t": ..., "rho_f": ..., "K": ...,
                   "G": None, "kappa": None, "wave_speed": None,
                   "wall": "thick"}, ...]}

``G`` defaults to ``E / (2 (1 + nu))``, ``kappa`` to Cowper's value for a
hollow circle, ``wave_speed`` (if given) sets ``Ke = rho_f c^2`` and
``wall`` is ``"thick"`` (Lame, default) or ``"thin"`` (Tijsseling's thin-wall
axial block).  ``fluid`` only matters at a node with exactly one element end;
it defaults to ``"closed"``.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import glob
import os
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.linalg
import scipy.optimize

__all__ = [
    "RIGID_BODY_HZ",
    "STRUCTURAL_DOFS",
    "FEModes",
    "SectionProperties",
    "cowper_shear_coefficient",
    "section_properties",
    "local_element_matrices",
    "local_frame",
    "solve_modes",
    "natural_frequencies",
    "extrapolate",
    "richardson_modes",
    "richardson_frequencies",
]

#: Names of the six structural degrees of freedom per mesh point (global).
STRUCTURAL_DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")

#: Modes below this frequency are treated as rigid-body modes and dropped.
RIGID_BODY_HZ = 1.0e-3


# --------------------------------------------------------------------------
# Section properties
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class SectionProperties:
    """Derived properties of one pipe element.

    Attributes
    ----------
    Af, At, It, If, J : float
        Liquid area, wall area, wall second moment, liquid second moment and
        torsion constant ``J = 2 It`` of the exact annular section (m^2, m^4).
    At_axial : float
        Wall area used in the axial block: ``At`` (thick) or ``2 pi Ri e``
        (thin).
    alpha : float
        Poisson coupling coefficient ``alpha`` (1/Pa).
    Ke : float
        Effective liquid bulk modulus including wall compliance (Pa).
    E, G, kappa, rho_t, rho_f : float
        Young's and shear moduli, shear coefficient, wall and liquid density.
    m, r : float
        Line mass ``rho_t At + rho_f Af`` (kg/m) and rotary inertia
        ``rho_t It + rho_f If`` (kg m).
    """

    Af: float
    At: float
    It: float
    If: float
    J: float
    At_axial: float
    alpha: float
    Ke: float
    E: float
    G: float
    kappa: float
    rho_t: float
    rho_f: float
    m: float
    r: float

    @property
    def axial_compliance(self) -> np.ndarray:
        """Return ``C`` with ``[uz', w'] = C [N, q]`` (docs/theory.md#energy-form)."""
        return np.array(
            [
                [1.0 / (self.E * self.At_axial), self.alpha / self.Af],
                [self.alpha / self.Af, 1.0 / (self.Af * self.Ke)],
            ]
        )


def cowper_shear_coefficient(Ri: float, Ro: float, nu: float) -> float:
    """Return Cowper's shear coefficient of a hollow circular section.

    Parameters
    ----------
    Ri, Ro : float
        Inner and outer radius (m).
    nu : float
        Poisson's ratio.

    Returns
    -------
    float
        ``6(1+nu)(1+m^2)^2 / ((7+6nu)(1+m^2)^2 + (20+12nu) m^2)``,
        ``m = Ri/Ro``.
    """
    m2 = (Ri / Ro) ** 2
    return 6 * (1 + nu) * (1 + m2) ** 2 / ((7 + 6 * nu) * (1 + m2) ** 2 + (20 + 12 * nu) * m2)


def section_properties(element: dict) -> SectionProperties:
    """Compute the derived section properties of an element description.

    Parameters
    ----------
    element : dict
        One entry of ``model["elements"]`` (see the module docstring).

    Returns
    -------
    SectionProperties
        Areas, inertias, coupling coefficients and line densities.

    Raises
    ------
    ValueError
        On a non-physical section or an unknown ``wall`` option.
    """
    Ri, Ro = float(element["Ri"]), float(element["Ro"])
    E, nu = float(element["E"]), float(element["nu"])
    rho_t, rho_f, K = float(element["rho_t"]), float(element["rho_f"]), float(element["K"])
    if not 0 < Ri < Ro:
        raise ValueError(f"need 0 < Ri < Ro, got Ri={Ri}, Ro={Ro}")
    G = element.get("G")
    G = E / (2 * (1 + nu)) if G is None else float(G)
    kappa = element.get("kappa")
    kappa = cowper_shear_coefficient(Ri, Ro, nu) if kappa is None else float(kappa)

    Af = np.pi * Ri**2
    At = np.pi * (Ro**2 - Ri**2)
    It = np.pi * (Ro**4 - Ri**4) / 4
    If = np.pi * Ri**4 / 4
    wall = element.get("wall", "thick")
    if wall == "thick":
        At_axial = At
        alpha = 2 * nu * Af / (E * At)
        inv_Ke = 1 / K + (2 / E) * ((Ro**2 + Ri**2) / (Ro**2 - Ri**2) + nu)
    elif wall == "thin":
        e = Ro - Ri
        At_axial = 2 * np.pi * Ri * e
        alpha = nu * Ri / (E * e)
        inv_Ke = 1 / K + 2 * Ri / (E * e)
    else:
        raise ValueError(f"wall must be 'thick' or 'thin', got {wall!r}")
    c = element.get("wave_speed")
    Ke = rho_f * float(c) ** 2 if c is not None else 1 / inv_Ke
    return SectionProperties(
        Af=Af, At=At, It=It, If=If, J=2 * It, At_axial=At_axial, alpha=alpha, Ke=Ke,
        E=E, G=G, kappa=kappa, rho_t=rho_t, rho_f=rho_f,
        m=rho_t * At + rho_f * Af, r=rho_t * It + rho_f * If,
    )


# --------------------------------------------------------------------------
# Element matrices
# --------------------------------------------------------------------------

# Local DOF order of one two-node element:
#   0..5  node 1: ux uy uz thx thy thz   (local frame)
#   6..11 node 2: ux uy uz thx thy thz
#   12    w at node 1,   13  w at node 2


def local_element_matrices(sec: SectionProperties, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the weighted strain operator and consistent mass of an element.

    Parameters
    ----------
    sec : SectionProperties
        Section of the element.
    h : float
        Element length (m).

    Returns
    -------
    S : ndarray, shape (7, 14)
        Weighted strains: the strain energy of the element is
        ``1/2 |S q|^2`` for local DOFs ``q``, so its stiffness is ``S^T S``.
        Rows: the two axial strains ``[uz', w']`` premultiplied by the
        Cholesky factor of ``C^-1``; curvatures ``thx'``, ``thy'``; twist
        ``thz'``; shear strains ``gamma_x = ux' - thy``, ``gamma_y = uy' +
        thx`` at the midpoint (one-point rule); each times ``sqrt(h x
        stiffness)``.
    M : ndarray, shape (14, 14)
        Consistent mass matrix.

    Notes
    -----
    Local DOF order: ``ux uy uz thx thy thz`` of node 1 (0-5) and node 2
    (6-11), then ``w1`` (12) and ``w2`` (13).  All strains of a linear
    element are constant except the shear strain, which is linear and is
    sampled at the midpoint (reduced integration, no shear locking).
    """
    d = np.array([-1.0, 1.0]) / h  # derivative of the linear interpolant
    S = np.zeros((7, 14))
    axial = np.zeros((2, 14))
    axial[0, [2, 8]] = d
    axial[1, [12, 13]] = d
    L = np.linalg.cholesky(np.linalg.inv(sec.axial_compliance))  # C^-1 = L L^T
    S[0:2] = np.sqrt(h) * L.T @ axial
    bending_torsion = ((2, 3, sec.E * sec.It), (3, 4, sec.E * sec.It), (4, 5, sec.G * sec.J))
    for row, dof, stiffness in bending_torsion:
        S[row, [dof, dof + 6]] = np.sqrt(h * stiffness) * d
    kGA = sec.kappa * sec.G * sec.At
    for row, u, th, sign in ((5, 0, 4, -1.0), (6, 1, 3, +1.0)):
        S[row, [u, u + 6]] = np.sqrt(h * kGA) * d
        S[row, [th, th + 6]] = np.sqrt(h * kGA) * sign / 2

    M = np.zeros((14, 14))
    cmass = h / 6 * np.array([[2.0, 1.0], [1.0, 2.0]])
    for dofs, density in (
        ((0, 6), sec.m), ((1, 7), sec.m),                       # lateral: wall + liquid
        ((2, 8), sec.rho_t * sec.At_axial),                     # axial wall
        ((3, 9), sec.r), ((4, 10), sec.r),                      # rotary inertia
        ((5, 11), sec.rho_t * sec.J),                           # torsion (wall only)
        ((12, 13), sec.rho_f * sec.Af),                         # axial liquid
    ):
        M[np.ix_(dofs, dofs)] += density * cmass
    return S, M


def local_frame(axis: np.ndarray) -> np.ndarray:
    """Return a right-handed local frame for an element axis.

    Parameters
    ----------
    axis : ndarray, shape (3,)
        Unit vector ``ez`` from the element's start to its end.

    Returns
    -------
    R : ndarray, shape (3, 3)
        Rows ``ex, ey, ez`` so that ``v_local = R @ v_global``.  For a round
        section the choice of ``ex`` is immaterial.
    """
    ez = axis / np.linalg.norm(axis)
    trial = np.array([0.0, 0.0, 1.0]) if abs(ez[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    ex = trial - trial.dot(ez) * ez
    ex /= np.linalg.norm(ex)
    ey = np.cross(ez, ex)
    return np.vstack([ex, ey, ez])


# --------------------------------------------------------------------------
# Assembly
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Assembly:
    """Assembled, unconstrained finite-element model."""

    K: np.ndarray  # stiffness (n_dof, n_dof)
    M: np.ndarray  # mass (n_dof, n_dof)
    labels: tuple  # (location, component) per DOF
    constraints: np.ndarray  # volume constraints (n_constraints, n_dof)
    fixed: np.ndarray  # boolean mask of restrained DOFs
    seg_dofs: np.ndarray  # (n_segments, 14) global DOFs of each FE element
    seg_strain: np.ndarray  # (n_segments, 7, 14) weighted strains, global DOFs
    spring_dofs: np.ndarray  # DOFs with grounded springs
    spring_k: np.ndarray  # their stiffnesses

    def strain_energy(self, x: np.ndarray) -> np.ndarray:
        """Return ``x^T K x`` per column, summed element by element.

        Each term is a sum of squares, so unlike the product with the
        assembled ``K`` there is no cancellation: low modes keep their
        relative accuracy whatever the stiffest mode of the mesh.
        """
        strains = np.einsum("sij,sjm->sim", self.seg_strain, x[self.seg_dofs])
        springs = np.einsum("i,im->m", self.spring_k, x[self.spring_dofs] ** 2)
        return np.einsum("sim,sim->m", strains, strains) + springs


def _check_model(model: dict) -> None:
    nodes, elements = model["nodes"], model["elements"]
    if not elements:
        raise ValueError("model has no elements")
    ends = {name: 0 for name in nodes}
    for i, el in enumerate(elements):
        for key in ("from", "to"):
            if el[key] not in nodes:
                raise ValueError(f"element {i}: unknown node {el[key]!r}")
            ends[el[key]] += 1
        if el["from"] == el["to"]:
            raise ValueError(f"element {i}: from and to are the same node")
    for name, count in ends.items():
        if count == 0:
            raise ValueError(f"node {name!r} belongs to no element")
        fluid = nodes[name].get("fluid", "closed")
        if fluid not in ("closed", "open"):
            raise ValueError(f"node {name!r}: fluid must be 'closed' or 'open'")
        fixed = nodes[name].get("fixed", [])
        fixed = STRUCTURAL_DOFS if fixed == "all" else fixed
        for dof in list(fixed) + list(nodes[name].get("springs", {})):
            if dof not in STRUCTURAL_DOFS:
                raise ValueError(f"node {name!r}: unknown DOF {dof!r}")


def _assemble(model: dict, n_sub: int) -> _Assembly:
    """Assemble global K, M, volume constraints and restraint mask."""
    if int(n_sub) != n_sub or n_sub < 1:
        raise ValueError(f"n_sub must be a positive integer, got {n_sub}")
    n_sub = int(n_sub)
    _check_model(model)
    nodes, elements = model["nodes"], model["elements"]

    labels: list = []
    point_index: dict = {}  # location key -> first DOF of its six structural DOFs

    def structural(key):
        if key not in point_index:
            point_index[key] = len(labels)
            labels.extend((key, c) for c in STRUCTURAL_DOFS)
        return point_index[key]

    for name in nodes:
        structural(("node", name))

    plan = []  # per element: (section, R, h, structural bases, liquid DOFs)
    for e, el in enumerate(elements):
        xa = np.asarray(nodes[el["from"]]["position"], dtype=float)
        xb = np.asarray(nodes[el["to"]]["position"], dtype=float)
        length = np.linalg.norm(xb - xa)
        if length <= 0:
            raise ValueError(f"element {e}: zero length")
        bases = [point_index[("node", el["from"])]]
        bases += [structural(("station", e, Fraction(j, n_sub))) for j in range(1, n_sub)]
        bases.append(point_index[("node", el["to"])])
        wdofs = []
        for j in range(n_sub + 1):
            wdofs.append(len(labels))
            labels.append((("liquid", e, Fraction(j, n_sub)), "w"))
        plan.append((section_properties(el), local_frame(xb - xa), length / n_sub, bases, wdofs))

    n = len(labels)
    K = np.zeros((n, n))
    M = np.zeros((n, n))
    seg_dofs, seg_strain = [], []
    for sec, R, h, bases, wdofs in plan:
        T = scipy.linalg.block_diag(R, R, R, R, np.eye(2))  # local = T @ global
        s_loc, m_loc = local_element_matrices(sec, h)
        s_glob, m_glob = s_loc @ T, T.T @ m_loc @ T
        k_glob = s_glob.T @ s_glob
        for j in range(n_sub):
            g = np.r_[bases[j]:bases[j] + 6, bases[j + 1]:bases[j + 1] + 6, wdofs[j], wdofs[j + 1]]
            ix = np.ix_(g, g)
            K[ix] += k_glob
            M[ix] += m_glob
            seg_dofs.append(g)
            seg_strain.append(s_glob)

    # Node extras.
    fixed = np.zeros(n, dtype=bool)
    spring_dofs, spring_k = [], []
    for name, node in nodes.items():
        base = point_index[("node", name)]
        spec = node.get("fixed", [])
        for dof in (STRUCTURAL_DOFS if spec == "all" else spec):
            fixed[base + STRUCTURAL_DOFS.index(dof)] = True
        for dof, k in node.get("springs", {}).items():
            i = base + STRUCTURAL_DOFS.index(dof)
            K[i, i] += float(k)
            spring_dofs.append(i)
            spring_k.append(float(k))
        mass = float(node.get("mass", 0.0))
        for i in range(base, base + 3):
            M[i, i] += mass

    # Volume constraints at nodes.
    ends_at: dict = {name: [] for name in nodes}
    for e, el in enumerate(elements):
        ends_at[el["from"]].append((e, -1.0, 0))
        ends_at[el["to"]].append((e, +1.0, n_sub))
    rows = []
    for name, ends in ends_at.items():
        if len(ends) == 1 and nodes[name].get("fluid", "closed") == "open":
            continue
        row = np.zeros(n)
        base = point_index[("node", name)]
        for e, sign, j in ends:
            sec, R, _, _, wdofs = plan[e]
            row[wdofs[j]] += sign * sec.Af
            row[base:base + 3] -= sign * sec.Af * R[2]
        rows.append(row / np.abs(row).max())
    constraints = np.array(rows) if rows else np.zeros((0, n))
    return _Assembly(
        K=K, M=M, labels=tuple(labels), constraints=constraints, fixed=fixed,
        seg_dofs=np.array(seg_dofs), seg_strain=np.array(seg_strain),
        spring_dofs=np.array(spring_dofs, dtype=int), spring_k=np.array(spring_k),
    )


@dataclass(frozen=True)
class _Reduction:
    """Admissible displacements ``x = Z y`` with ``Z = [I_P, 0; 0, Zt]``.

    ``P`` are the free DOFs that no volume constraint touches (identity),
    ``Q`` the free DOFs that some constraint touches; ``Zt`` is the
    orthonormal null space of the constraints on ``Q``.  Restrained DOFs are
    in neither set (zero rows of ``Z``).
    """

    P: np.ndarray
    Q: np.ndarray
    Zt: np.ndarray
    n_dof: int

    @property
    def size(self) -> int:
        """Dimension of the admissible space."""
        return self.P.size + self.Zt.shape[1]

    def project(self, A: np.ndarray) -> np.ndarray:
        """Return ``Z^T A Z`` for a symmetric ``A`` (n_dof x n_dof)."""
        P, Q, Zt = self.P, self.Q, self.Zt
        APQ = A[np.ix_(P, Q)] @ Zt
        AQQ = Zt.T @ A[np.ix_(Q, Q)] @ Zt
        out = np.block([[A[np.ix_(P, P)], APQ], [APQ.T, AQQ]])
        return (out + out.T) / 2

    def expand(self, y: np.ndarray) -> np.ndarray:
        """Return ``x = Z y`` (rows: all DOFs) for ``y`` (rows: reduced)."""
        x = np.zeros((self.n_dof,) + y.shape[1:])
        x[self.P] = y[: self.P.size]
        x[self.Q] = self.Zt @ y[self.P.size:]
        return x


def _reduction(asm: _Assembly) -> _Reduction:
    """Eliminate restraints and volume constraints exactly.

    Restrained DOFs are dropped; the volume constraints are eliminated with
    ``scipy.linalg.null_space`` on the (few) free columns they touch.
    """
    free = np.flatnonzero(~asm.fixed)
    B = asm.constraints[:, free]
    touched = np.any(B != 0, axis=0)
    Zt = scipy.linalg.null_space(B[:, touched]) if touched.any() else np.zeros((0, 0))
    return _Reduction(P=free[~touched], Q=free[touched], Zt=Zt, n_dof=asm.K.shape[0])


# --------------------------------------------------------------------------
# BLAS threads
# --------------------------------------------------------------------------


@functools.cache
def _openblas_thread_controls() -> tuple:
    """Return ``(get, set)`` thread functions of the OpenBLAS copies in use.

    numpy and scipy wheels each bundle an OpenBLAS (``numpy.libs``,
    ``scipy.libs``).  Anything else (MKL, system BLAS, other platforms)
    yields an empty tuple and the oracle simply runs with default threading.
    """
    controls = []
    for pkg in (np, scipy):
        libdir = os.path.join(os.path.dirname(os.path.dirname(pkg.__file__)),
                              pkg.__name__ + ".libs")
        for path in glob.glob(os.path.join(libdir, "*openblas*.so*")):
            try:
                lib = ctypes.CDLL(path)
            except OSError:
                continue
            for suffix in ("64_", ""):
                get = getattr(lib, f"scipy_openblas_get_num_threads{suffix}", None)
                put = getattr(lib, f"scipy_openblas_set_num_threads{suffix}", None)
                if get is not None and put is not None:
                    controls.append((get, put))
                    break
    return tuple(controls)


@contextlib.contextmanager
def _single_threaded_blas():
    """Run the enclosed dense linear algebra on one BLAS thread.

    The matrices here have at most ~1500 rows, too small to gain from
    threads; but when other processes load the CPUs, OpenBLAS threads that
    spin-wait for each other made the same solve 10-20 times slower.  The
    previous thread counts are restored on exit.
    """
    controls = _openblas_thread_controls()
    saved = [get() for get, _ in controls]
    try:
        for _, put in controls:
            put(1)
        yield
    finally:
        for (_, put), n in zip(controls, saved):
            put(n)


# --------------------------------------------------------------------------
# Eigen-solution
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class FEModes:
    """Natural modes of a finite-element model.

    Attributes
    ----------
    frequencies : ndarray, shape (n_modes,)
        Natural frequencies (Hz), ascending, rigid-body modes removed.
    shapes : ndarray, shape (n_dof, n_modes)
        Mode shapes as full DOF vectors (restrained DOFs zero), mass-normalised.
    mass : ndarray, shape (n_dof, n_dof)
        Assembled mass matrix (before constraints).
    labels : tuple
        One ``(location, component)`` per DOF.  ``location`` is
        ``("node", name)``, ``("station", element, fraction)`` or
        ``("liquid", element, fraction)``; ``component`` is one of
        ``ux uy uz rx ry rz`` (global) or ``w``.
    n_sub : int
        Subdivisions per element of the mesh.
    """

    frequencies: np.ndarray
    shapes: np.ndarray
    mass: np.ndarray
    labels: tuple
    n_sub: int

    def kinetic_fraction(self, components) -> np.ndarray:
        """Return each mode's share of kinetic energy in some DOF components.

        Parameters
        ----------
        components : iterable of str
            Component names, e.g. ``["w"]`` (liquid), ``["uz", "w"]``,
            ``["rz"]``.  They are global components, so the split is exact
            only where elements are aligned with the global axes.

        Returns
        -------
        ndarray, shape (n_modes,)
            ``phi_S^T M_SS phi_S / phi^T M phi`` per mode.
        """
        wanted = set(components)
        sel = np.array([c in wanted for _, c in self.labels])
        phi_s = self.shapes[sel]
        part = np.einsum("im,ij,jm->m", phi_s, self.mass[np.ix_(sel, sel)], phi_s)
        total = np.einsum("im,ij,jm->m", self.shapes, self.mass, self.shapes)
        return part / total


def solve_modes(model: dict, n_sub: int, n_modes: int | None = None,
                f_max: float | None = None) -> FEModes:
    """Compute natural frequencies and mode shapes of a frame model.

    Parameters
    ----------
    model : dict
        Frame model (see the module docstring).
    n_sub : int
        Number of equal finite elements per model element.
    n_modes : int, optional
        Keep at most this many (lowest) elastic modes.
    f_max : float, optional
        Keep modes up to this frequency (Hz).

    Returns
    -------
    FEModes
        Frequencies (Hz, ascending, Rayleigh-refined, rigid-body modes below
        1e-3 Hz removed) and mass-normalised mode shapes.
    """
    with _single_threaded_blas():
        return _solve_modes(model, n_sub, n_modes, f_max)


def _solve_modes(model, n_sub, n_modes, f_max) -> FEModes:
    """Body of :func:`solve_modes`."""
    asm = _assemble(model, n_sub)
    red = _reduction(asm)
    Kr = red.project(asm.K)
    Mr = red.project(asm.M)
    n = Kr.shape[0]
    n_zero_max = 6 + len(model["elements"])  # rigid structure + rigid liquid slugs
    if f_max is not None:
        kwargs = {"subset_by_value": (-np.inf, (2 * np.pi * f_max) ** 2), "driver": "gvx"}
    elif n_modes is not None:
        kwargs = {"subset_by_index": (0, min(n - 1, n_modes + n_zero_max - 1)), "driver": "gvx"}
    else:
        kwargs = {"driver": "gvd"}
    _, vec = scipy.linalg.eigh(Kr, Mr, **kwargs)
    # eigh is accurate to about eps * lambda_max in absolute terms; the stiff
    # rotational and axial DOFs of a fine mesh make lambda_max ~ 1e12, which
    # costs low modes up to 1e-7 of relative accuracy (and splits double
    # roots).  Rayleigh quotients of its eigenvectors, with the strain energy
    # summed as squares, are accurate to ~eps relative (second order in the
    # eigenvector error); zero-energy modes come out at ~1e-8 Hz (raw eigh:
    # up to 1e-3 Hz on a free-free L with n_sub = 40).
    x = red.expand(vec)
    lam = asm.strain_energy(x) / np.einsum("im,ij,jm->m", x, asm.M, x)
    order = np.argsort(lam)
    lam, x = lam[order], x[:, order]
    keep = lam > (2 * np.pi * RIGID_BODY_HZ) ** 2
    if f_max is not None:
        keep &= lam <= (2 * np.pi * f_max) ** 2
    lam, x = lam[keep], x[:, keep]
    if n_modes is not None:
        lam, x = lam[:n_modes], x[:, :n_modes]
    x = x / np.sqrt(np.einsum("im,ij,jm->m", x, asm.M, x))
    return FEModes(
        frequencies=np.sqrt(lam) / (2 * np.pi),
        shapes=x,
        mass=asm.M,
        labels=asm.labels,
        n_sub=int(n_sub),
    )


def natural_frequencies(model: dict, n_sub: int, n_modes: int | None = None,
                        f_max: float | None = None) -> np.ndarray:
    """Return the natural frequencies of a frame model on one mesh.

    Parameters
    ----------
    model : dict
        Frame model (see the module docstring).
    n_sub : int
        Number of equal finite elements per model element.
    n_modes : int, optional
        Return at most this many lowest elastic modes.
    f_max : float, optional
        Return modes up to ``f_max`` (Hz).  With neither option, all modes.

    Returns
    -------
    ndarray
        Natural frequencies (Hz), ascending, each multiple root repeated;
        rigid-body modes (< 1e-3 Hz) dropped.
    """
    return solve_modes(model, n_sub, n_modes=n_modes, f_max=f_max).frequencies


# --------------------------------------------------------------------------
# Richardson extrapolation
# --------------------------------------------------------------------------


def _clusters(f: np.ndarray, rtol: float = 1e-7) -> list[np.ndarray]:
    """Group (sorted) frequencies that are equal to ``rtol``: multiple roots."""
    groups, start = [], 0
    for i in range(1, f.size + 1):
        if i == f.size or f[i] - f[i - 1] > rtol * f[i]:
            groups.append(np.arange(start, i))
            start = i
    return groups


def _match(coarse: FEModes, fine: FEModes) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pair coarse modes with fine modes by the shape of the modes.

    The fine shapes are restricted to the coarse mesh points (every other
    fine point); the score of coarse mode ``i`` against a fine cluster of
    (numerically) equal frequencies is the mass-weighted share of ``i`` that
    lies in the span of that cluster, which is the MAC for a single mode and
    is basis-independent for multiple roots.

    Returns
    -------
    ic, jf, score : ndarray
        Indices into coarse and fine modes and their scores.
    """
    index = {lab: i for i, lab in enumerate(fine.labels)}
    restrict = np.array([index[lab] for lab in coarse.labels])
    Mc = coarse.mass
    phi = coarse.shapes
    psi = fine.shapes[restrict]
    clusters = _clusters(fine.frequencies)
    slot_cluster = np.concatenate([[k] * len(c) for k, c in enumerate(clusters)]).astype(int)
    score = np.zeros((phi.shape[1], len(clusters)))
    norm = np.einsum("im,ij,jm->m", phi, Mc, phi)
    for k, c in enumerate(clusters):
        P = psi[:, c]
        G = P.T @ Mc @ P
        X = P.T @ Mc @ phi
        score[:, k] = np.einsum("km,km->m", X, np.linalg.solve(G, X)) / norm
    slots = score[:, slot_cluster]
    ic, js = scipy.optimize.linear_sum_assignment(-slots)
    # Inside a cluster pair the frequencies in ascending order.
    jf = np.empty_like(ic)
    for k, c in enumerate(clusters):
        mine = np.flatnonzero(slot_cluster[js] == k)
        order = mine[np.argsort(coarse.frequencies[ic[mine]])]
        jf[order] = c[: order.size]
    return ic, jf, slots[ic, js]


def extrapolate(coarse: FEModes, fine: FEModes, f_max: float,
                min_score: float = 0.9) -> FEModes:
    """Richardson-extrapolate two solutions of the same model.

    Parameters
    ----------
    coarse, fine : FEModes
        Solutions with ``n_sub`` and ``2 n_sub`` (each computed somewhat
        beyond ``f_max`` so that modes near ``f_max`` find their partner).
    f_max : float
        Highest extrapolated frequency returned (Hz).
    min_score : float, optional
        Minimum shape agreement (MAC) of a matched pair below ``f_max``.

    Returns
    -------
    FEModes
        ``frequencies`` are ``(4 f_{h/2} - f_h) / 3`` (error ``O(h^4)``), the
        shapes and labels are those of the fine mesh.

    Raises
    ------
    ValueError
        If ``fine`` is not the ``2 n_sub`` mesh of ``coarse``.
    RuntimeError
        If some mode below ``f_max`` cannot be matched between the meshes.
    """
    if fine.n_sub != 2 * coarse.n_sub:
        raise ValueError("fine mesh must have twice the subdivisions of the coarse one")
    if coarse.frequencies.size == 0 or fine.frequencies.size == 0:
        if np.any(coarse.frequencies <= f_max) or np.any(fine.frequencies <= f_max):
            raise RuntimeError("a mode below f_max found no partner on the other mesh")
        return FEModes(np.zeros(0), fine.shapes[:, :0], fine.mass, fine.labels, fine.n_sub)
    ic, jf, score = _match(coarse, fine)
    f_rich = (4 * fine.frequencies[jf] - coarse.frequencies[ic]) / 3
    inside = f_rich <= f_max
    needed = (fine.frequencies[jf] <= f_max) | (coarse.frequencies[ic] <= f_max) | inside
    if np.any(score[needed] < min_score):
        bad = fine.frequencies[jf][needed][score[needed] < min_score]
        raise RuntimeError(f"modes near {bad} Hz do not match between meshes; refine n_sub")
    if not (set(np.flatnonzero(fine.frequencies <= f_max)) <= set(jf)
            and set(np.flatnonzero(coarse.frequencies <= f_max)) <= set(ic)):
        raise RuntimeError("a mode below f_max found no partner on the other mesh; refine n_sub")
    order = np.argsort(f_rich[inside])
    jsel = jf[inside][order]
    return FEModes(
        frequencies=f_rich[inside][order],
        shapes=fine.shapes[:, jsel],
        mass=fine.mass,
        labels=fine.labels,
        n_sub=fine.n_sub,
    )


def richardson_modes(model: dict, n_sub: int, f_max: float,
                     margin: float = 0.3) -> FEModes:
    """Extrapolate natural frequencies from meshes ``n_sub`` and ``2 n_sub``.

    Parameters
    ----------
    model : dict
        Frame model (see the module docstring).
    n_sub : int
        Subdivisions of the coarse mesh; the fine mesh has ``2 n_sub``.
    f_max : float
        Highest extrapolated frequency returned (Hz).
    margin : float, optional
        Both meshes are solved up to ``(1 + margin) f_max`` so that modes
        close to ``f_max`` find their partner.

    Returns
    -------
    FEModes
        See :func:`extrapolate`.
    """
    f_top = (1 + margin) * f_max
    coarse = solve_modes(model, n_sub, f_max=f_top)
    fine = solve_modes(model, 2 * n_sub, f_max=f_top)
    return extrapolate(coarse, fine, f_max)


def richardson_frequencies(model: dict, n_sub: int, f_max: float) -> np.ndarray:
    """Return Richardson-extrapolated natural frequencies up to ``f_max``.

    Parameters
    ----------
    model : dict
        Frame model (see the module docstring).
    n_sub : int
        Subdivisions per element of the coarse mesh (fine mesh: ``2 n_sub``).
    f_max : float
        Highest frequency returned (Hz).

    Returns
    -------
    ndarray
        ``(4 f_{h/2} - f_h)/3`` for every mode, matched mode by mode by shape,
        ascending, multiple roots repeated.
    """
    return richardson_modes(model, n_sub, f_max).frequencies

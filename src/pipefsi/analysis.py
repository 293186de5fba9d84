"""Analyses: natural frequencies, mode shapes, frequency response.

Plain functions ``f(model, ...) -> xarray`` (frequencies in Hz at the
boundary, SI everywhere else).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from .errors import MemoryEstimateError, ModelError, SolverError
from .model import Bend, Model, Pipe
from .modal import ENERGY_KINDS, MODE_KIND_NAMES, interpolate, kinetic_energies
from .quantities import NODE_FORCE_QUANTITIES, evaluate, node_quantity, quantity_units
from ._deprecation import renamed
from .results import ModesInfo, frf_dataset, modes_dataset, modes_info, shapes_dataset
from .solve.eigen import damped_by_continuation, eigenvalues_in_band, undamped_eigenvalues
from .solve.frf import iter_states
from .solve.nodal import NodalSystem, parse_location
from .variants import damping_scaled

if TYPE_CHECKING:  # pragma: no cover
    import xarray as xr

__all__ = ["natural_frequencies", "mode_shapes", "frequency_response", "is_damped",
           "has_mean_flow", "has_prestress", "divergence_count", "flow_stability", "FLUTTER_DAMPING",
           "modal_system", "eigenspaces", "rigid_body_basis", "RIGID_KIND",
           "RIGID_FREQUENCY_RATIO", "memory_estimate", "available_memory", "check_memory"]

#: The ``kind`` of a rigid-body mode (a mode at 0 Hz of a mechanism).
RIGID_KIND = "rigid"
#: A null mode of the static stiffness is a rigid-body mode when its Rayleigh
#: frequency is below this share of the system's largest frequency: the floor
#: below which the eigensolvers do not search (rounding puts the Rayleigh
#: frequency of an exact rigid mode near 1e-4 rad/s, measured; elastic modes
#: of the examples and tests lie above 1e-3 omega_max)
RIGID_FREQUENCY_RATIO = 1e-4
# candidates: singular values of the scaled K(0) below this share of its
# median diagonal entry
_CANDIDATE_TOLERANCE = 1e-6
# up to this many unknowns the null space of K(0) is taken by a dense SVD;
# beyond, by inverse subspace iteration on a sparse LU (one factorisation and
# a few block solves: cheap beside the eigensolver)
_DENSE_NULL_LIMIT = 200

_EXCITE_UNITS = {"fx": "N", "fy": "N", "fz": "N", "mx": "N m", "my": "N m", "mz": "N m",
                 "q": "m^3/s", "p": "Pa"}


def is_damped(model: Model) -> bool:
    """Whether the model dissipates energy (then eigenfrequencies are complex).

    Dampers, accumulator neck resistance, orifice resistance, wall loss
    factors, viscoelastic walls and liquid wall friction dissipate.

    Parameters
    ----------
    model : Model

    Returns
    -------
    bool
    """
    if model.fluid.has_friction or model.fluid.loss_factor > 0:
        return True
    for nd in model.nodes:
        if any(v > 0 for v in nd.dampers.values()):
            return True
        if nd.accumulator is not None and nd.accumulator.resistance(model.fluid) > 0:
            return True
    for el in model.elements:
        if isinstance(el, Pipe):
            if el.section.material.is_dissipative:
                return True
        elif el.linear_resistance(model.fluid) > 0:
            return True
    return False


def has_mean_flow(model: Model) -> bool:
    """Whether any line element carries a mean flow (``mean_velocity != 0``).

    Such a model is not conservative in the sense of the solver: its
    ``K(omega)`` is neither Hermitian nor conjugate-symmetric (gyroscopic
    terms), its modes are complex and may grow (flutter), and its
    natural frequencies come from the contour (argument-principle and Beyn)
    algorithm over the whole band, without the Wittrick-Williams count.

    Parameters
    ----------
    model : Model

    Returns
    -------
    bool
    """
    return any(isinstance(el, Pipe) and model.mean_velocity(el.name) != 0.0
               for el in model.elements)


def has_prestress(model: Model) -> bool:
    """Whether any line element has a static effective tension (:meth:`Model.effective_tension`).

    From its ``mean_pressure``, ``mean_tension`` and ``axial_restraint``
    (docs/flow.md#pressurisation-and-tension).  A compressive one may buckle
    the line (:func:`divergence_count`).

    Parameters
    ----------
    model : Model

    Returns
    -------
    bool
    """
    return any(isinstance(el, Pipe) and model.effective_tension(el.name) != 0.0
               for el in model.elements)


def _unloaded(model: Model) -> Model:
    """``model`` without mean flow and without static pressure and tension in its
    straight lines (bends keep their ``mean_pressure``: it sets their flexibility only)."""
    import dataclasses

    def bare(el):
        if not isinstance(el, Pipe):
            return el
        if isinstance(el, Bend):
            return dataclasses.replace(el, mean_velocity=0.0)
        return dataclasses.replace(el, mean_velocity=0.0, mean_pressure=0.0, mean_tension=0.0)
    return model.with_changes(
        nodes=[dataclasses.replace(nd, mean_inflow=0.0) for nd in model.nodes],
        elements=[bare(el) for el in model.elements])


def divergence_count(model: Model) -> int:
    """Number of static (divergence) instabilities of a model with mean flow or prestress.

    At ``omega = 0`` the gyroscopic terms vanish and the node stiffness
    ``K(0)`` is real symmetric (to ~1e-5 relative where the flow turns, in
    bends and at corners: docs/flow.md#bends; the count takes the symmetric
    part of the pivots): the line is a beam under the compressive
    centrifugal load ``rho_f Af V^2`` less its static effective tension
    (docs/flow.md#pressurisation-and-tension).  The Wittrick-Williams count at
    ``omega = 0`` (negative eigenvalues of ``K(0)`` by Sylvester's law on the
    block pivots, plus the clamped-end buckling of the segments counted in
    their joins), less that of the same model at rest and unloaded (no
    flow, no static pressure or tension: the constant of static liquid
    states), is the number of modes that have passed through ``omega = 0``
    onto the imaginary axis (docs/flow.md#stability): 0 below the first
    critical flow velocity (or compression); a round pipe buckles in both
    lateral planes at once, so each critical velocity adds 2.

    Parameters
    ----------
    model : Model
        Restrained against rigid-body motion (a singular ``K(0)`` has no
        defined count).

    Returns
    -------
    int

    Raises
    ------
    SolverError
        ``K(0)`` is singular (a rigid-body mode, or a flow exactly at a
        critical velocity).
    """
    at_rest = _unloaded(model)
    counts = []
    for m in (model, at_rest):
        system = NodalSystem(m, 1.0)
        free_outlet = [nd for nd in m.nodes if len(m.ends(nd.name)) == 1
                       and isinstance(m.element(m.ends(nd.name)[0][0]), Pipe)
                       and m.outlet_end(m.ends(nd.name)[0][0]) is not None
                       and {"ux", "uy", "uz"} - set(nd.fixed)]
        if free_outlet:
            raise SolverError(f"divergence count: node '{free_outlet[0].name}' is a free outlet, "
                              "whose jet makes K(0) non-symmetric (a follower load): no "
                              "static count; a divergence shows in the modes as a frequency "
                              "through 0 Hz")
        fac = system.factorise(np.zeros(1, dtype=complex), inertia=True)
        if not np.all(np.isfinite(fac.logdet.real)):
            raise SolverError("divergence count: the static stiffness K(0) is singular "
                              "(a rigid-body mode, or a flow at a critical velocity)")
        counts.append(int(fac.count[0]))
    return counts[0] - counts[1]


#: Damping ratio below which a mode of a model with flow counts as flutter (growing).
FLUTTER_DAMPING = -1e-6


def flow_stability(model: Model, modes: xr.Dataset) -> dict:
    """Stability of a model with mean flow: divergence and flutter.

    Parameters
    ----------
    model : Model
    modes : xarray.Dataset
        Its :func:`natural_frequencies`.

    Returns
    -------
    dict
        ``divergence``: :func:`divergence_count` (None where ``K(0)`` is
        singular, with the reason in ``divergence_error``); ``flutter``:
        indices of the modes with a damping ratio below
        :data:`FLUTTER_DAMPING` (growing oscillations); ``stable``: neither.
    """
    out: dict = {"divergence": None, "divergence_error": ""}
    try:
        out["divergence"] = divergence_count(model)
    except SolverError as exc:
        out["divergence_error"] = str(exc)
    z = np.asarray(modes["damping_ratio"].values, dtype=float).reshape(-1)
    out["flutter"] = [int(i) for i in np.flatnonzero(z < FLUTTER_DAMPING)]
    out["stable"] = out["divergence"] == 0 and not out["flutter"]
    return out


def _system_for(model: Model, omega_max: float, damped: bool, max_damping_ratio: float,
                interior: bool = True) -> NodalSystem:
    # contour cells reach |omega| up to about 1.2 omega_max (+ their height)
    reach = omega_max * (1.3 + (math.tan(math.asin(min(max_damping_ratio, 0.99))) if damped else 0.1))
    system = NodalSystem(model, reach, interior=interior)
    # the eigensolvers probe with blocks of up to ~16 vectors
    check_memory(system, 16, "natural frequencies")
    return system


def memory_estimate(system: NodalSystem, n_vectors: int = 1) -> int:
    """Bytes the smallest solve of ``system`` needs: one chunk of the fewest frequencies.

    The work memory of the compiled elimination
    (:func:`pipefsi.solve.kernel.work_bytes`: the factor and its lanes of
    frequencies), plus the NumPy factorisation the eigensolvers keep (its
    blocks, inverse pivots and eliminated rows: about three times the flat
    block storage with fill-in, measured by ``tracemalloc`` in
    tests/test_reliability.py), the element values, and the states of
    ``n_vectors`` vectors at every post-processing station.  Longer chunks
    of frequencies multiply the per-frequency part, but the solver shrinks
    them within its budget (:mod:`pipefsi.solve.frf`), so this is the floor
    below which no chunking helps.

    Parameters
    ----------
    system : NodalSystem
    n_vectors : int, optional
        Right-hand sides or probing vectors solved together.

    Returns
    -------
    int
        Estimated bytes.
    """
    from .solve.kernel import work_bytes
    plan = system.elimination_plan
    n_src = int(plan.scatter_src.max()) + 1 if plan.scatter_src.size else 1
    k = max(int(n_vectors), 1)
    return int(work_bytes(plan, k)) + 16 * int(3 * plan.flat_size + n_src
                                               + 14 * system.n_stations * k)


def available_memory() -> int | None:
    """Bytes of memory available to this process, or None where unknown.

    ``MemAvailable`` of ``/proc/meminfo`` (Linux), else the available
    physical pages, lowered by a cgroup limit (``memory.max`` minus
    ``memory.current``, cgroup v2) where one is set.

    Returns
    -------
    int or None
    """
    import os
    avail = None
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    avail = int(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
        except (ValueError, OSError, AttributeError):
            avail = None
    try:
        with open("/sys/fs/cgroup/memory.max") as fh:
            limit = fh.read().strip()
        if limit != "max":
            with open("/sys/fs/cgroup/memory.current") as fh:
                used = int(fh.read().strip())
            left = int(limit) - used
            avail = left if avail is None else min(avail, left)
    except (OSError, ValueError):
        pass
    return avail


#: a solve that needs at most this [bytes] is not checked against the
#: memory available (reading it costs more than such a solve's set-up)
_MEMORY_CHECK_BYTES = 16 * 2 ** 20


def check_memory(system: NodalSystem, n_vectors: int = 1, what: str = "the solve") -> None:
    """Refuse a solve whose :func:`memory_estimate` exceeds 90 % of :func:`available_memory`.

    One that needs at most :data:`_MEMORY_CHECK_BYTES` is always allowed.

    Parameters
    ----------
    system : NodalSystem
    n_vectors : int, optional
        As for :func:`memory_estimate`.
    what : str, optional
        The analysis, for the message.

    Raises
    ------
    MemoryEstimateError
        With the estimate, the memory available and how to reduce it.
    """
    need = memory_estimate(system, n_vectors)
    if need <= _MEMORY_CHECK_BYTES:
        return
    avail = available_memory()
    if avail is None:
        return
    if need > 0.9 * avail:
        gib = 2.0 ** 30
        raise MemoryEstimateError(
            f"{what} needs about {need / gib:.3g} GiB even in its smallest chunk of "
            "frequencies "
            f"({system.size} unknowns, {system.elimination_plan.flat_size} block entries with "
            f"fill-in, {system.n_stations} stations), more than the {avail / gib:.3g} GiB "
            "available; reduce the model (fewer nodes and elements, or a lower f_max for "
            "fewer stations) or use a machine with more memory")


def modal_system(model: Model, modes: xr.Dataset) -> NodalSystem:
    """The global system the modes of ``modes`` were computed on.

    Built from the dataset's :class:`~pipefsi.results.ModesInfo` (the band,
    damped or not, the damping limit), the results contract shared by
    :func:`mode_shapes`, :func:`~pipefsi.studies.sensitivities` and the
    sweeps: no attribute is guessed.

    Parameters
    ----------
    model : Model
        The model the modes were computed for.
    modes : xarray.Dataset
        Result of :func:`natural_frequencies` (or a selection of its modes).

    Returns
    -------
    NodalSystem

    Raises
    ------
    ModelError
        ``modes`` is not a result of :func:`natural_frequencies`.
    """
    info = modes_info(modes)
    omega = np.asarray(modes["omega"].values, dtype=complex).reshape(-1)
    f_top = max(info.f_max_hz, float(np.max(np.abs(omega), initial=0.0)) / (2 * math.pi))
    return _system_for(model, 2 * math.pi * f_top, info.damped, info.max_damping_ratio)


def _solve_modes(model: Model, omega_lo: float, omega_hi: float, damped: bool,
                 max_damping_ratio: float, seed: int, progress):
    """Eigenvalues by the fastest path that can be certified.

    First on the nodes alone (the smallest system, and the best conditioned
    where stiff elements meet soft supports): Wittrick-Williams and Newton,
    or the continuation for damped models.  A mode at rest on every node is
    invisible there, and shows as a count that no eigenvector explains: then
    again with a node inside every element, and for damped models finally
    the cell algorithm.  Returns ``(system, EigenResult)``.
    """
    if has_mean_flow(model):
        # not conservative: no Wittrick-Williams count, no continuation from a
        # conservative model, no mirror of the lower half-plane (docs/flow.md)
        system = _system_for(model, omega_hi, True, max_damping_ratio, interior=True)
        return system, eigenvalues_in_band(system, omega_lo, omega_hi, damped=True, growing=True,
                                           max_damping_ratio=max_damping_ratio, seed=seed,
                                           progress=progress)
    for interior in (False, True):
        system = _system_for(model, omega_hi, damped, max_damping_ratio, interior=interior)
        if damped:
            reach = system.omega_max

            def system_at(t, system=system, interior=interior):
                if t == 1.0:
                    return system
                # viscoelastic walls start from their storage moduli at the band's middle
                variant = damping_scaled(model, t, 0.5 * (omega_lo + omega_hi))
                try:
                    return system.with_values(variant)
                except ValueError:
                    return NodalSystem(variant, reach, interior=interior)
            res = damped_by_continuation(system_at, omega_lo, omega_hi,
                                         max_damping_ratio=max_damping_ratio, seed=seed,
                                         progress=progress)
        else:
            res = undamped_eigenvalues(system, omega_lo, omega_hi, seed=seed, fallback=interior)
        if res is not None:
            return system, res
    res = eigenvalues_in_band(system, omega_lo, omega_hi, damped=damped,
                              max_damping_ratio=max_damping_ratio, seed=seed, progress=progress)
    return system, res


def rigid_body_basis(system: NodalSystem) -> np.ndarray:
    """The rigid-body modes of a mechanism: the null space of the static stiffness.

    The modes at 0 Hz solve ``K(0) x = 0`` (:meth:`NodalSystem.matrix` at
    ``omega = 0``): free structural motions (6 for a free body) and liquid
    columns free to move between open ends.  Candidates are the singular
    vectors of the scaled ``K(0)`` with singular values below 1e-6 of its
    median diagonal entry (a dense SVD up to 200 unknowns, inverse subspace
    iteration on a sparse LU beyond); among them, Rayleigh-Ritz with the
    mass ``(K(0) - K(w1)) / w1^2`` (``w1 = 1e-5 omega_max``) keeps the
    motions whose frequency is below :data:`RIGID_FREQUENCY_RATIO` times
    ``system.omega_max``, so a very soft elastic mode is never taken for a
    rigid one.  The basis is orthonormal in the kinetic-energy inner
    product (``int rho u^H u`` plus lumped masses).

    Parameters
    ----------
    system : NodalSystem

    Returns
    -------
    (system.size, r) complex ndarray
        Scaled solutions, ``r`` the number of rigid-body modes (0 for a
        model held against every rigid motion).

    Raises
    ------
    SolverError
        A null mode without kinetic energy (a degree of freedom that nothing
        holds and nothing weighs: singular at every frequency).
    """
    import scipy.linalg
    w1 = 1e-5 * max(system.omega_max, 1e-300)
    K, K1 = system.matrices(np.array([0.0, w1]))
    d = np.abs(K.diagonal())
    d = d[d > 0]
    ref = float(np.median(d)) if d.size else 1.0
    w_r = RIGID_FREQUENCY_RATIO * system.omega_max
    dense = K.shape[0] <= _DENSE_NULL_LIMIT
    p = 8
    while True:
        if dense:
            _, sv, vh = np.linalg.svd(K.toarray())
            X = vh[sv <= _CANDIDATE_TOLERANCE * ref].conj().T
        else:
            X = _lowest_subspace(K, ref, p)
        if X.shape[1] == 0:
            return X
        # Rayleigh-Ritz with the mass (K(0) - K(w1)) / w1^2 (to O(w1^2))
        A = X.conj().T @ (K @ X)
        B = X.conj().T @ ((K - K1) @ X) / w1 ** 2
        with np.errstate(all="ignore"):
            lam, Y = scipy.linalg.eig(A, B)
        keep = np.isfinite(lam) & (np.abs(lam) <= w_r ** 2)
        if dense or keep.sum() < X.shape[1] or p >= K.shape[0]:
            break
        p *= 2                       # every vector was rigid: there may be more
    if not keep.any():
        return X[:, :0]
    return _mass_orthonormal(system, _orthonormal(X @ Y[:, keep]))


def _orthonormal(X: np.ndarray, drop: float = 1e-14) -> np.ndarray:
    """Orthonormal basis of the columns of ``X`` from the eigenvectors of
    ``X^H X`` (numerically dependent columns dropped): matrix products only,
    where LAPACK's tall-skinny QR is slow."""
    w, V = np.linalg.eigh(X.conj().T @ X)
    k = w > drop * max(float(w[-1]), 1e-300)
    X = X @ (V[:, k] / np.sqrt(w[k]))
    w, V = np.linalg.eigh(X.conj().T @ X)         # once more: orthogonal to rounding
    return X @ (V / np.sqrt(w))


def _lowest_subspace(K, ref: float, p: int) -> np.ndarray:
    """An orthonormal basis of ``p`` vectors near the null space of sparse ``K``:
    inverse subspace iteration with an imaginary shift (never singular for a
    real symmetric ``K``); columns the iteration makes dependent are replaced
    by fresh random ones."""
    import scipy.sparse as sp
    from scipy.sparse.linalg import splu
    n = K.shape[0]
    p = min(p, n)
    lu = splu((K + 1e-12j * ref * sp.identity(n, format="csc")).tocsc())
    rng = np.random.default_rng(3)
    X = _orthonormal(rng.standard_normal((n, p)) + 0j)
    for _ in range(4):
        X = _orthonormal(lu.solve(X))
        if X.shape[1] < p:
            X = _orthonormal(np.concatenate([X, rng.standard_normal((n, p - X.shape[1]))], axis=1))
    return _orthonormal(lu.solve(X))


def _mass_orthonormal(system: NodalSystem, X: np.ndarray) -> np.ndarray:
    """``X`` recombined to be orthonormal in the kinetic energy at unit frequency
    (its Gram matrix by polarisation of :func:`~pipefsi.modal.kinetic_energies`)."""
    r = X.shape[1]
    pairs = [(i, j) for i in range(r) for j in range(i + 1, r)]
    combos = [X[:, i] for i in range(r)]
    for i, j in pairs:
        combos += [X[:, i] + c * X[:, j] for c in (1, -1, 1j, -1j)]
    V = np.stack(combos, axis=1)
    states = system.station_states(V.T, np.zeros(V.shape[1]))
    e = kinetic_energies(system, states, np.zeros(V.shape[1]), unit_frequency=True).sum(axis=1)
    M = np.diag(e[:r]).astype(complex)
    for k, (i, j) in enumerate(pairs):
        a, b, c, d = e[r + 4 * k:r + 4 * k + 4]
        M[i, j] = 0.25 * (a - b) + 0.25j * (d - c)     # x_i^H M x_j
        M[j, i] = np.conj(M[i, j])
    lam, W = np.linalg.eigh(M)
    if lam[0] <= 1e-12 * lam[-1]:
        raise SolverError("the static stiffness K(0) has a null mode without kinetic energy: a "
                          "degree of freedom that nothing holds and nothing weighs (the system "
                          "is singular at every frequency); restrain it or give it a mass")
    return X @ (W / np.sqrt(lam)[None, :])


def _normalise(system: NodalSystem, x: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Physical states normalised to unit modal kinetic energy (at |omega| = 1).

    The phase makes the largest entry of the scaled station states real and
    positive (scaled entries are dimensionless, so the choice does not depend
    on units or on the unknowns of the solver).
    """
    states = system.station_states(x.T, omega)               # (k, n_st, 14)
    # the energy integrand is interpolated inside pieces with the field matrix
    # of the mode's own omega; only the omega^2 factor is taken at |omega| = 1
    # (so rigid-body modes at omega = 0 are normalised too)
    ke = kinetic_energies(system, states, omega, unit_frequency=True)
    tot = ke.sum(axis=1)
    states = states / np.sqrt(np.where(tot > 0, 4 * tot, 1.0))[:, None, None]
    # phase: the largest entry of the scaled (dimensionless) station states real and positive
    xs = (states / system.scale).reshape(states.shape[0], system.n_stations * 14)
    # the first entry within 1e-9 of the largest (ties of symmetric modes are
    # broken by position, not by rounding)
    mag = np.abs(xs)
    j = np.argmax(mag >= (1 - 1e-9) * mag.max(axis=1, keepdims=True), axis=1) if xs.size \
        else np.zeros(0, dtype=int)
    ph = xs[np.arange(xs.shape[0]), j]
    ph = np.where(np.abs(ph) > 0, ph / np.abs(ph), 1.0)
    return states / ph[:, None, None], ke


def natural_frequencies(model: Model, f_max: float, f_min: float = 0.0, *,
                        max_damping_ratio: float = 0.5, seed: int = 0,
                        progress: Callable[[int, int], None] | None = None) -> xr.Dataset:
    """All natural frequencies of ``model`` in ``[f_min, f_max]``.

    Counted by the argument principle and computed by a contour-integral
    (Beyn) eigensolver on the global system, so none is missed and each
    appears with its multiplicity (a straight round pipe lists every bending
    frequency twice).  With ``f_min = 0`` the rigid-body modes of a
    mechanism come first: frequency 0, ``kind = "rigid"``
    (:data:`RIGID_KIND`), their shapes a basis of the null space of the
    static stiffness (:func:`rigid_body_basis`), orthonormal in the kinetic
    energy; the attribute ``n_rigid_body_modes`` gives their number.  Elastic
    modes below ``1e-4 f_max`` are left out.

    Parameters
    ----------
    model : Model
    f_max : float
        Upper end of the band [Hz].
    f_min : float, optional
        Lower end [Hz], default 0.
    max_damping_ratio : float, optional
        Damped models: modes with a larger damping ratio are not searched for.
    seed : int, optional
        Seed of the eigensolver's random probing (no effect beyond rounding).
    progress : callable, optional
        Called as ``progress(done, total)`` as the solver proceeds (stages of
        the continuation, or cells of the contour algorithm).

    Returns
    -------
    xarray.Dataset
        Dimension ``mode``: ``frequency`` [Hz] (``Re omega / 2 pi``),
        ``damping_ratio`` (``Im omega / |omega|``), complex ``omega``
        [rad/s], ``residual``, ``multiplet``, ``energy_share`` (``mode`` x
        ``energy_kind``), ``kind`` (``"rigid"`` for rigid-body modes) and
        ``node_state`` (``mode`` x ``node`` x ``component``, the mode shape
        at the nodes, normalised to unit modal kinetic energy).
    """
    f_max = float(f_max)
    f_min = float(f_min)
    if not (math.isfinite(f_max) and f_max > 0):
        raise ModelError(f"f_max must be a frequency > 0 Hz, got {f_max}")
    if not (0 <= f_min < f_max):
        raise ModelError(f"f_min must satisfy 0 <= f_min < f_max, got f_min={f_min}, f_max={f_max}")
    damped = is_damped(model) or has_mean_flow(model)   # complex modes
    wmax = 2 * math.pi * f_max
    system, res = _solve_modes(model, 2 * math.pi * f_min, wmax, damped, max_damping_ratio, seed,
                               progress)
    if res.residual.size and res.residual.max() > 1e-8:
        bad = np.argmax(res.residual)
        raise SolverError(f"eigenpair at {res.omega[bad].real / (2 * math.pi):.6g} Hz has residual "
                          f"{res.residual[bad]:.2e}")
    omega, vectors, residual, cluster = res.omega, res.vectors, res.residual, res.cluster
    rigid = rigid_body_basis(system) if f_min == 0 else np.zeros((system.size, 0), complex)
    n_rigid = rigid.shape[1]
    if n_rigid:
        # one multiplet at omega = 0, first; the elastic modes' multiplets follow
        K0 = system.matrix(0.0)
        omega = np.concatenate([np.zeros(n_rigid, complex), omega])
        vectors = np.concatenate([rigid, vectors], axis=1)
        scale = max(float(np.abs(K0).max()), 1e-300)
        residual = np.concatenate([np.linalg.norm(K0 @ rigid, axis=0)
                                   / (scale * np.linalg.norm(rigid, axis=0)), residual])
        cluster = np.concatenate([np.zeros(n_rigid, dtype=int), np.asarray(cluster) + 1])
    states, ke = _normalise(system, vectors, omega)
    # energy shares: with the mode's |omega|, at unit frequency for rigid-body modes
    ke_true = np.concatenate([ke[:n_rigid], kinetic_energies(system, states[n_rigid:],
                                                             omega[n_rigid:])])
    kinds = [RIGID_KIND] * n_rigid + [
        MODE_KIND_NAMES[ENERGY_KINDS[int(np.argmax(e))]] if e.sum() > 0 else "unknown"
        for e in ke_true[n_rigid:]]
    names = [nd.name for nd in model.nodes]
    node_states = np.stack([states[:, system.node_ends[nm][0][0], :] for nm in names], axis=1) \
        if states.shape[0] else np.zeros((0, len(names), 14), complex)
    info = ModesInfo(model=model.name, f_min_hz=f_min, f_max_hz=f_max, damped=damped,
                     max_damping_ratio=float(max_damping_ratio))
    return modes_dataset(
        omega=omega, residual=residual, cluster=cluster, energy=ke_true,
        energy_kinds=ENERGY_KINDS, kinds=kinds, node_names=names, node_states=node_states,
        info=info,
        attrs={"n_factorisations": res.n_factorisations, "n_rigid_body_modes": n_rigid,
               "cell_counts": "; ".join(f"[{a / (2 * math.pi):.6g}, {b / (2 * math.pi):.6g}) Hz: {k}"
                                        for a, b, k in res.counts)})


def eigenspaces(system: NodalSystem, omega: np.ndarray, multiplet: np.ndarray, damped: bool):
    """Bases of the eigenspaces of G at known eigenvalues, per multiplet.

    Beyn's method on a tiny circle (radius 1e-6 |omega|) around each
    multiplet gives a basis of the whole eigenspace (also when only some of
    its modes were selected) with error ``(r / d)^n``, ``d`` the distance to
    the next eigenvalue; inverse iteration at the eigenvalue cleans it.

    Parameters
    ----------
    system : NodalSystem
        From :func:`modal_system`.
    omega : (n,) complex ndarray
        The eigenvalues [rad/s] (``modes.omega``).
    multiplet : (n,) int ndarray
        Their eigenspace index (``modes.multiplet``).
    damped : bool
        Whether the model is damped (``modes_info(modes).damped``).

    Yields
    ------
    eigenvalue : complex
    index : ndarray of int
        The modes (indices into ``omega``) of the multiplet.
    basis : (system size, k) complex ndarray
    """
    from .solve.eigen import _circle, _polish_vectors, _Sampler
    s = _Sampler(system, real=not damped, rng=np.random.default_rng(1))
    for g in np.unique(multiplet):
        idx = np.flatnonzero(multiplet == g)
        lam = complex(np.mean(omega[idx]))
        if lam == 0:                      # rigid-body modes: the null space of K(0)
            X = rigid_body_basis(system)
            if X.shape[1] < idx.size:
                raise SolverError(f"{idx.size} rigid-body modes given, the model has "
                                  f"{X.shape[1]}")
            yield lam, idx, X
            continue
        r = 1e-6 * max(abs(lam), 1e-300)
        k, mu, X = _circle(s, lam, r, idx.size)
        if mu is None and k > idx.size:
            k, mu, X = _circle(s, lam, r, k)
        if mu is None:
            raise SolverError(f"mode shape at {lam.real / (2 * math.pi):.6g} Hz: the eigenvalue "
                              f"(multiplicity {idx.size}) was not found again")
        yield lam, idx, _polish_vectors(s, mu, X)


def mode_shapes(model: Model, modes: xr.Dataset, *, points_per_element: int = 20,
                points: Sequence[tuple[str, float]] | None = None) -> xr.Dataset:
    """Mode shapes along every element (or at chosen points).

    Parameters
    ----------
    model : Model
        The model the modes were computed for.
    modes : xarray.Dataset
        Result of :func:`natural_frequencies` (or a selection of its modes).
    points_per_element : int, optional
        Evenly spaced stations per pipe or hose, ends included (default 20,
        enough for smooth plots; the MAC vectors of the studies use 3).
    points : sequence of (element, distance [m]), optional
        Stations to use instead.

    Returns
    -------
    xarray.Dataset
        ``state`` (``mode`` x ``station`` x ``component``) with station
        coordinates ``element``, ``distance`` [m] and global ``x, y, z`` [m],
        normalised like ``modes.node_state``.
    """
    if "mode" not in modes.dims:
        modes = modes.expand_dims("mode")
    omega = np.asarray(modes["omega"].values, dtype=complex).reshape(-1)
    if omega.size == 0:
        raise ModelError("mode_shapes: no modes given")
    system = modal_system(model, modes)
    damped = modes_info(modes).damped
    mult = np.asarray(modes["multiplet"].values).reshape(-1)
    # the eigenspace of each multiplet, then the combination of its basis that
    # reproduces the stored node states (same normalisation and phase; for a
    # repeated frequency the same member of the eigenspace)
    ref = np.asarray(modes["node_state"].values).reshape(omega.size, -1, 14)
    names = [nd.name for nd in model.nodes]
    states = np.zeros((omega.size, system.n_stations, 14), dtype=complex)
    for lam, idx, X in eigenspaces(system, omega, mult, damped):
        basis = system.station_states(X.T, np.full(X.shape[1], lam))   # (k, n_st, 14)
        A = np.stack([basis[:, system.node_ends[nm][0][0], :] for nm in names], axis=1)
        A = A.reshape(basis.shape[0], -1).T                       # (dofs, k)
        B = ref[idx].reshape(idx.size, -1).T                      # (dofs, m)
        C, *_ = np.linalg.lstsq(A, B, rcond=None)                 # A C ~ B
        states[idx] = np.einsum("kij,kl->lij", basis, C)
    if points is None:
        pts = []
        for el in model.elements:
            L = model.length(el.name)
            if isinstance(el, Pipe):
                pts += [(el.name, s) for s in np.linspace(0.0, L, max(2, points_per_element))]
            else:
                pts.append((el.name, 0.0))
    else:
        pts = [(str(e), float(s)) for e, s in points]
    el_names, dist, pos, st = [], [], [], []
    for name, s in pts:
        el = model.element(name)
        L = model.length(name)
        if not (-1e-9 <= s <= L + 1e-9):
            raise ModelError(f"mode_shapes: distance {s} m is outside element {name!r} "
                             f"(length {L:.6g} m)")
        S = interpolate(system, states, omega, name, np.array([min(max(s, 0.0), L)]))[:, 0, :]
        el_names.append(name)
        dist.append(s)
        pos.append(model.point(name, min(max(s, 0.0), L)))
        st.append(S)
    return shapes_dataset(modes=modes, element=el_names, distance=np.array(dist),
                          position=np.array(pos), states=np.stack(st, axis=1))


def excitation_and_responses(excite: str, respond: str | Sequence[str], what: str):
    """Check an excitation ``NODE:DOF`` and response locations (shared by the
    frequency- and time-domain analyses).

    Parameters
    ----------
    excite : str
        ``NODE:DOF``.
    respond : str or sequence of str
        Response locations.
    what : str
        The analysis, for messages.

    Returns
    -------
    responses : list of str
    units : dict location -> (unit, long name)
    dof : str
        The excited degree of freedom.
    """
    responses = [respond] if isinstance(respond, str) else list(respond)
    if not responses:
        raise ModelError(f"{what}: give at least one response location")
    units = {r: quantity_units(r) for r in responses}
    _, s, dof = parse_location(excite)
    if dof not in _EXCITE_UNITS or s is not None:
        raise ModelError(f"excitation {excite!r}: expected NODE:DOF with DOF one of "
                         f"{', '.join(_EXCITE_UNITS)}")
    return responses, units, dof


def _response_elements(model: Model, responses: Sequence[str]) -> tuple[set[str], set[str]]:
    """What the responses read: the elements whose stations they need (those
    at a node where a reaction or a flow is asked, the element of a point
    along one), and the responses that the node unknowns give alone."""
    elements: set[str] = set()
    at_nodes: set[str] = set()
    for r in responses:
        name, s, q = parse_location(r)
        if s is not None:
            elements.add(name)
        elif q in NODE_FORCE_QUANTITIES:
            elements |= {el.name for el in model.elements if name in (el.start, el.end)}
        else:
            at_nodes.add(r)
    return elements, at_nodes


@renamed(f="frequencies")
def frequency_response(model: Model, frequencies: np.ndarray | Sequence[float], excite: str,
                       respond: str | Sequence[str], *,
                       progress: Callable[[int, int], None] | None = None) -> xr.Dataset:
    """Steady-state response to a unit harmonic excitation.

    Parameters
    ----------
    model : Model
    frequencies : (n,) array
        Frequencies [Hz] (> 0 for a flow excitation).  The old keyword
        ``f=`` still works, with a ``DeprecationWarning``.
    excite : str
        ``NODE:DOF``: ``fx fy fz`` (unit force, N), ``mx my mz`` (unit moment,
        N m), ``q`` (unit volume flow injected into the line, m^3/s) or ``p``
        (unit pressure at an open end, Pa).
    respond : str or sequence of str
        ``NODE:QTY`` (``ux..rz, vx..vz, ax..az, fx..mz`` support reactions,
        ``p``, ``q``) or ``ELEMENT@S:QTY`` at distance ``S`` m from the
        element's start (``ux..rz, vx..az``, ``fx..mz`` internal total force
        and moment, ``n`` wall axial force, ``p``, ``zeta``, ``q``).
    progress : callable, optional
        Called as ``progress(done, total)`` after each chunk of frequencies.

    Returns
    -------
    xarray.Dataset
        One complex variable per response location on dimension
        ``frequency`` [Hz], with units "response unit per excitation unit".
    """
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if f.ndim != 1 or f.size == 0 or not np.all(np.isfinite(f)) or np.any(f < 0):
        raise ModelError("frequency_response: frequencies must be a non-empty 1-D array of "
                         "frequencies >= 0 Hz")
    responses, units, dof = excitation_and_responses(excite, respond, "frequency_response")
    omega = 2 * np.pi * f
    system = NodalSystem(model, float(omega.max()) if omega.size else 1.0, stations="ends")
    check_memory(system, 1, "the frequency response")
    system.rhs(omega[:1] if omega[0] > 0 else omega[-1:], excite)  # validate early
    # chunk by chunk: memory is bounded by a chunk's states, not by len(f);
    # only the elements the responses need
    needed, at_nodes = _response_elements(model, responses)
    out = {r: np.empty(omega.shape, dtype=complex) for r in responses}
    for idx, x in iter_states(system, omega, lambda w: system.rhs(w, excite), progress=progress,
                              reuse=True):
        for r in at_nodes:
            state = system.node_state(x, parse_location(r)[0], excite)
            out[r][idx] = node_quantity(state, omega[idx], r)
        if len(at_nodes) < len(responses):
            states = system.station_states(x, omega[idx], excite, elements=needed)
            for r in responses:
                if r not in at_nodes:
                    out[r][idx] = evaluate(system, states, omega[idx], r, excitation=excite)
    return frf_dataset(f=f, responses=out, units=units, excite=excite,
                       excite_unit=_EXCITE_UNITS[dof], attrs={"model": model.name})

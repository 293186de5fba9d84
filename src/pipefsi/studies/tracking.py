"""Mode identity across parameter steps: the modal assurance criterion.

A mode is followed from one parameter step to the next by its shape, not
by its rank in frequency, so two modes that cross keep their identities.
The shape vector of a mode (:func:`mac_vectors`) holds, at stations along
every line (element ends and interior points), the kinematic components
in metres: the wall displacement ``ux, uy, uz``, the rotations times the
section's outer radius (the surface displacement they cause, so torsion
and bending rotations weigh like displacements) and the relative liquid
displacement ``zeta / Af``.  These are the same physical quantities at the
same places for every variant of a model, so the MAC between variants is
meaningful; forces and pressure are left out (their weight would depend on
units).
"""

from __future__ import annotations

import numpy as np

from ..model import Model, Pipe
from ..state import ZETA

__all__ = ["mac", "mac_vectors", "track"]


def mac(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Modal assurance criterion between two sets of shape vectors.

    ``MAC_ij = |a_i^H b_j|^2 / ((a_i^H a_i)(b_j^H b_j))``: 1 for the same
    shape (any complex scale), 0 for orthogonal shapes.

    Parameters
    ----------
    a : array, shape (m, n)
    b : array, shape (k, n)

    Returns
    -------
    numpy.ndarray, shape (m, k)
    """
    a = np.atleast_2d(np.asarray(a, dtype=complex))
    b = np.atleast_2d(np.asarray(b, dtype=complex))
    num = np.abs(a.conj() @ b.T) ** 2
    na = np.einsum("ij,ij->i", a.conj(), a).real
    nb = np.einsum("ij,ij->i", b.conj(), b).real
    den = np.outer(na, nb)
    return np.divide(num, den, out=np.zeros_like(num), where=den > 0)


def mac_vectors(model: Model, modes, points_per_element: int = 3) -> np.ndarray:
    """Shape vectors of the modes of a :func:`~pipefsi.natural_frequencies` result.

    Returns
    -------
    numpy.ndarray, shape (n_modes, 7 * n_stations), complex
        See the module docstring for the components and their weights.
    """
    from ..analysis import mode_shapes
    n = int(modes.sizes.get("mode", 0))
    if n == 0:
        return np.zeros((0, 0), dtype=complex)
    shp = mode_shapes(model, modes, points_per_element=points_per_element)
    st = np.asarray(shp["state"].values)                      # (mode, station, 14)
    radius, area = [], []
    for name in shp["element"].values:
        el = model.element(str(name))
        if isinstance(el, Pipe):
            radius.append(0.5 * el.section.inner_diameter + el.section.thickness)
            area.append(el.section.fluid_area)
        else:
            radius.append(0.0)
            area.append(np.inf)
    radius = np.array(radius)[None, :, None]
    area = np.array(area)[None, :]
    v = np.concatenate([st[:, :, 0:3], st[:, :, 3:6] * radius,
                        (st[:, :, ZETA] / area)[:, :, None]], axis=2)
    return v.reshape(n, -1)


def track(frequencies: list[np.ndarray], vectors: list[np.ndarray], *,
          min_mac: float = 0.5) -> np.ndarray:
    """Follow modes along a sequence of parameter steps.

    At each step the modes are matched to the tracks of the previous step
    by maximising the total MAC (Hungarian assignment,
    :func:`scipy.optimize.linear_sum_assignment`), with a small penalty on
    the relative frequency change to break ties between repeated modes.  A
    pair with ``MAC < min_mac`` is not a match: the mode starts a new track
    (a mode entering the band), and a track without a match ends (a mode
    leaving the band).

    Parameters
    ----------
    frequencies : list of arrays, shape (n_k,)
        Natural frequencies at each step (NaN entries are padding, ignored).
    vectors : list of arrays, shape (n_k, n)
        Shape vectors at each step (:func:`mac_vectors`), same order.
    min_mac : float
        Smallest MAC accepted as the same mode.

    Returns
    -------
    numpy.ndarray of int, shape (n_steps, max n_k)
        Track number of each mode at each step (-1 for padding).
    """
    from scipy.optimize import linear_sum_assignment  # start-up time
    n_steps = len(frequencies)
    width = max((len(f) for f in frequencies), default=0)
    ids = -np.ones((n_steps, width), dtype=int)
    last_vec: dict[int, np.ndarray] = {}
    last_f: dict[int, float] = {}
    next_id = 0
    for k in range(n_steps):
        f = np.asarray(frequencies[k], dtype=float)
        valid = np.flatnonzero(np.isfinite(f))
        V = np.asarray(vectors[k])
        active = sorted(last_vec)
        if active and valid.size and V.size:
            A = np.stack([last_vec[t] for t in active])
            M = mac(A, V[valid])
            fa = np.array([last_f[t] for t in active])
            df = np.abs(fa[:, None] - f[valid][None, :]) / np.maximum(np.abs(fa[:, None]), 1e-300)
            r, c = linear_sum_assignment(-(M - 1e-3 * np.minimum(df, 1.0)))
            matched = {}
            for i, j in zip(r, c):
                if M[i, j] >= min_mac:
                    matched[valid[j]] = active[i]
        else:
            matched = {}
        new_vec, new_f = {}, {}
        for j in valid:
            t = matched.get(j)
            if t is None:
                t = next_id
                next_id += 1
            ids[k, j] = t
            if V.size:
                new_vec[t] = V[j]
            new_f[t] = f[j]
        last_vec, last_f = new_vec, new_f
    return ids

"""Mode identity across model variants: one tracker for sweeps and verification.

A mode is followed from one model to the next by its shape, not by its rank
in frequency, so two modes that cross keep their identities.

Shape vectors (:func:`mac_vectors`) are **mass-weighted displacements**: at
stations along every line (element ends and interior points) the axial wall
displacement, the liquid's axial displacement ``u_axial + zeta/Af``, the
lateral wall displacement (3 global components) and the circumferential
wall displacement in torsion, each times the square root of its mass
(trapezoidal share of the line's length times ``rho_t At``, ``rho_f Af``,
the line mass ``rho_t At + rho_f Af`` and ``rho_t J``), and at every node
with a concentrated mass its displacement times the square root of the
mass; and the bending rotations times the square root of the rotary
inertia ``rho_t It + rho_f If`` (small, but they keep a mode visible that
has a node at every station, e.g. the second mode of a pinned span seen at
its ends and middle).  The squared norm of such a vector is (to the
trapezoidal rule) the modal kinetic energy times ``4 / omega^2``, so the MAC
of two of them is the mass-weighted MAC, the inner product in which the
modes of an undamped model are orthogonal.

The similarity of two modes (:func:`similarity`) is the *subspace MAC* —
the largest squared cosine of the principal angles between the spaces
spanned by the shape vectors of their multiplets, so that the two members
of a degenerate bending pair, whose individual vectors are any basis of one
plane, are compared as that plane — times, when the kinetic-energy shares
are known, their overlap ``1 - sum|s_a - s_b| / 2``, which separates modes
with similar displacements but different physics (a bending mode and an
accumulator bouncing on its clamp).  :func:`track` matches the modes of
successive steps one-to-one by the Hungarian assignment of the largest
total similarity.  ``pipefsi sweep`` (:func:`pipefsi.studies.add_tracks`)
and the seed studies of ``pipefsi verify`` use it.
"""

from __future__ import annotations

import math

import numpy as np

from ..model import Model

__all__ = ["mac", "mac_vectors", "multiplets", "similarity", "similarity_matrix",
           "subspace_mac", "track"]

#: Relative frequency difference below which modes form one multiplet when
#: the solver's multiplet labels are not given.  Exactly repeated
#: eigenvalues (the bending pairs of a round line) agree to ~1e-12, the
#: solver's tolerance on eigenvalues is ~1e-10, distinct modes that close
#: have no meaningful individual shapes anyway.
MULTIPLET_RTOL = 1e-7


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


def subspace_mac(a: np.ndarray, b: np.ndarray) -> float:
    """Largest squared cosine of the principal angles between two spaces.

    Parameters
    ----------
    a : array, shape (p, n)
        Vectors spanning the first space (rows).
    b : array, shape (q, n)
        Vectors spanning the second space.

    Parameters
    ----------
    model : Model
        The model the modes were computed for.
    modes : xarray.Dataset
        Result of :func:`~pipefsi.natural_frequencies`.
    points_per_element : int
        Stations per pipe or hose, ends included, as in
        :func:`~pipefsi.mode_shapes` (default 3 here: enough to tell modes
        apart, and cheap for sweeps).

    Returns
    -------
    float
        In [0, 1]; for single vectors (``p = q = 1``) the ordinary MAC.
    """
    a = np.atleast_2d(np.asarray(a, dtype=complex))
    b = np.atleast_2d(np.asarray(b, dtype=complex))
    if not (np.any(a) and np.any(b)):
        return 0.0
    qa = np.linalg.qr(a.T)[0]
    qb = np.linalg.qr(b.T)[0]
    s = np.linalg.svd(qa.conj().T @ qb, compute_uv=False)
    return float(np.clip(s[0] ** 2, 0.0, 1.0))


def similarity(a: np.ndarray, b: np.ndarray, shares_a: np.ndarray | None = None,
               shares_b: np.ndarray | None = None) -> tuple[float, float]:
    """Similarity of two modes (or multiplets) of possibly different models.

    Parameters
    ----------
    a, b : arrays, shape (p, n) and (q, n)
        Shape vectors (:func:`mac_vectors`) of the two multiplets.
    shares_a, shares_b : arrays, shape (k,), optional
        Their kinetic-energy shares (``energy_share`` of
        :func:`~pipefsi.natural_frequencies`, averaged over a multiplet).

    Returns
    -------
    (similarity, mac) : float, float
        :func:`subspace_mac` times the overlap of the shares (1 without
        shares), and the subspace MAC itself; both in [0, 1].
    """
    m = subspace_mac(a, b)
    if shares_a is None or shares_b is None:
        return m, m
    overlap = 1.0 - 0.5 * float(np.abs(np.asarray(shares_a) - np.asarray(shares_b)).sum())
    return m * max(overlap, 0.0), m


def multiplets(frequencies: np.ndarray, rtol: float = MULTIPLET_RTOL) -> np.ndarray:
    """Multiplet label of each mode: modes within ``rtol`` in frequency share one.

    Parameters
    ----------
    frequencies : array, shape (n,)
        [Hz]; NaN entries get label -1.
    rtol : float
        Relative frequency difference below which two modes share a label.

    Returns
    -------
    numpy.ndarray of int, shape (n,)
    """
    f = np.asarray(frequencies, dtype=float)
    lab = -np.ones(f.shape, dtype=int)
    order = [i for i in np.argsort(f) if math.isfinite(f[i])]
    g = -1
    prev = None
    for i in order:
        if prev is None or abs(f[i] - prev) > rtol * max(abs(prev), 1e-300):
            g += 1
        lab[i] = g
        prev = f[i]
    return lab


def similarity_matrix(va: np.ndarray, ga: np.ndarray, vb: np.ndarray, gb: np.ndarray,
                      sa: np.ndarray | None = None, sb: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Mode-by-mode similarity of two sets of modes, multiplets compared as spaces.

    Parameters
    ----------
    va, vb : arrays, shape (m, n) and (k, n)
        Shape vectors.
    ga, gb : int arrays, shape (m,) and (k,)
        Multiplet labels (:func:`multiplets` or the solver's ``multiplet``).
    sa, sb : arrays, shape (m, n_kinds) and (k, n_kinds), optional
        Kinetic-energy shares.

    Returns
    -------
    (S, M) : arrays, shape (m, k)
        Similarity and subspace MAC; every member of a multiplet gets the
        values of its multiplet.
    """
    S = np.zeros((len(ga), len(gb)))
    M = np.zeros_like(S)
    ua = {g: np.flatnonzero(ga == g) for g in np.unique(ga)}
    ub = {g: np.flatnonzero(gb == g) for g in np.unique(gb)}
    for g, ia in ua.items():
        sha = None if sa is None else np.asarray(sa)[ia].mean(axis=0)
        for h, ib in ub.items():
            shb = None if sb is None else np.asarray(sb)[ib].mean(axis=0)
            s, m = similarity(va[ia], vb[ib], sha, shb)
            S[np.ix_(ia, ib)] = s
            M[np.ix_(ia, ib)] = m
    return S, M


def mac_vectors(model: Model, modes, points_per_element: int = 3) -> np.ndarray:
    """Mass-weighted shape vectors of the modes of a natural-frequency result.

    Parameters
    ----------
    model : Model
        The model of ``modes``.
    modes : xarray.Dataset
        Result of :func:`~pipefsi.natural_frequencies`.
    points_per_element : int
        Stations per line element, ends included (>= 2).

    Returns
    -------
    numpy.ndarray, shape (n_modes, n), complex
        [sqrt(kg) m]; see the module docstring for the components.
    """
    from ..analysis import mode_shapes
    n = int(modes.sizes.get("mode", 0))
    if n == 0:
        return np.zeros((0, 0), dtype=complex)
    sh = mode_shapes(model, modes, points_per_element=max(int(points_per_element), 2))
    st = np.asarray(sh["state"].values)                          # (mode, station, 14)
    comp = {str(c): i for i, c in enumerate(sh["component"].values)}
    els = np.array([str(e) for e in sh["element"].values])
    dist = np.asarray(sh["distance"].values, dtype=float)
    rho_f = model.fluid.density
    cols = []
    for name in dict.fromkeys(els):
        j = np.flatnonzero(els == name)
        sec = getattr(model.element(name), "section", None)
        if sec is None or j.size < 2:
            continue
        s = dist[j]
        w = np.zeros(j.size)                                     # trapezoid weights [m]
        w[:-1] += 0.5 * np.diff(s)
        w[1:] += 0.5 * np.diff(s)
        sw = np.sqrt(w)
        e = model.axis(name)
        u = st[:, j, 0:3]
        ua = u @ e
        ul = u - ua[..., None] * e
        th = st[:, j, 3:6]
        rt = th @ e
        rl = th - rt[..., None] * e
        cols.append(ua * sw * math.sqrt(sec.material.density * sec.wall_area))
        cols.append((ua + st[:, j, comp["zeta"]] / sec.fluid_area) * sw
                    * math.sqrt(rho_f * sec.fluid_area))
        cols += [ul[..., i] * sw * math.sqrt(sec.line_mass(model.fluid)) for i in range(3)]
        cols += [rl[..., i] * sw * math.sqrt(sec.line_rotary_inertia(model.fluid))
                 for i in range(3)]
        cols.append(rt * sw * math.sqrt(sec.material.density * sec.polar_inertia))
    nodes = [str(x) for x in modes["node"].values]
    for nd in model.nodes:
        if nd.total_mass > 0 and nd.name in nodes:
            k = nodes.index(nd.name)
            cols.append(np.asarray(modes["node_state"].values)[:, k, 0:3]
                        * math.sqrt(nd.total_mass))
    return np.concatenate([np.asarray(x).reshape(n, -1) for x in cols], axis=1)


def track(frequencies: list[np.ndarray], vectors: list[np.ndarray], *,
          shares: list[np.ndarray] | None = None, groups: list[np.ndarray] | None = None,
          min_similarity: float = 0.5, return_mac: bool = False):
    """Follow modes along a sequence of models (parameter steps).

    At each step the modes are matched to the tracks of the previous step
    by maximising the total :func:`similarity` (Hungarian assignment,
    :func:`scipy.optimize.linear_sum_assignment`), multiplets compared as
    spaces, with a small penalty on the relative frequency change to break
    ties (the members of a multiplet, which are equally similar).  A pair
    with similarity below ``min_similarity`` is not a match: the mode starts
    a new track (a mode entering the band), and a track without a match ends
    (a mode leaving the band).

    Parameters
    ----------
    frequencies : list of arrays, shape (n_k,)
        Natural frequencies [Hz] at each step (NaN entries are padding,
        ignored).
    vectors : list of arrays, shape (n_k, n)
        Shape vectors at each step (:func:`mac_vectors`), same order.
    shares : list of arrays, shape (n_k, n_kinds), optional
        Kinetic-energy shares at each step; without them the similarity is
        the subspace MAC alone.
    groups : list of int arrays, shape (n_k,), optional
        Multiplet labels at each step (default :func:`multiplets` of the
        frequencies).
    min_similarity : float
        Smallest similarity accepted as the same mode.
    return_mac : bool
        Also return the subspace MAC of each mode with its predecessor.

    Returns
    -------
    ids : numpy.ndarray of int, shape (n_steps, max n_k)
        Track number of each mode at each step (-1 for padding).
    macs : numpy.ndarray, shape (n_steps, max n_k)
        Only with ``return_mac``: subspace MAC with the matched mode of the
        previous step (NaN at the first step, for new tracks and padding).
    """
    from scipy.optimize import linear_sum_assignment  # start-up time
    n_steps = len(frequencies)
    width = max((len(f) for f in frequencies), default=0)
    ids = -np.ones((n_steps, width), dtype=int)
    macs = np.full((n_steps, width), np.nan)
    prev = None               # (track ids, vectors, groups, shares, frequencies) of the last step
    next_id = 0
    for k in range(n_steps):
        f = np.asarray(frequencies[k], dtype=float)
        valid = np.flatnonzero(np.isfinite(f))
        V = np.asarray(vectors[k])
        g = multiplets(f) if groups is None else np.asarray(groups[k])
        sh = None if shares is None else np.asarray(shares[k])
        matched: dict[int, int] = {}
        if prev is not None and valid.size and V.size and prev[1].size:
            t_prev, v_prev, g_prev, s_prev, f_prev = prev
            S, M = similarity_matrix(v_prev, g_prev, V[valid], g[valid],
                                     s_prev, None if sh is None else sh[valid])
            df = np.abs(f_prev[:, None] - f[valid][None, :]) / np.maximum(
                np.abs(f_prev[:, None]), 1e-300)
            r, c = linear_sum_assignment(-(S - 1e-3 * np.minimum(df, 1.0)))
            for i, j in zip(r, c):
                if S[i, j] >= min_similarity:
                    matched[int(valid[j])] = int(t_prev[i])
                    macs[k, valid[j]] = M[i, j]
        for j in valid:
            t = matched.get(int(j))
            if t is None:
                t = next_id
                next_id += 1
            ids[k, j] = t
        if V.size and valid.size:
            prev = (ids[k, valid], V[valid], g[valid], None if sh is None else sh[valid],
                    f[valid])
        else:
            prev = None
    return (ids, macs) if return_mac else ids

"""One mode tracker for sweeps and verification (pipefsi.studies.tracking).

The degenerate bending pairs of a round straight line are the case where a
plain MAC tracker fails: any two independent vectors of the pair's plane are
eigenvectors, so the individual vectors of one model need not resemble
those of the next, although the plane is the same.  The reference here is
independent of the tracker: by symmetry the pair is exactly degenerate and
its eigenspace is the same plane in both "steps" (the second step is the
same model with another basis of each pair), so the right answer is known:
every track continues, none is broken or created.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

import pipefsi as pf
from pipefsi.studies.tracking import mac, mac_vectors, multiplets, subspace_mac, track
from pipefsi.verify.cases import model_path


def _plain_mac_track(frequencies, vectors, min_mac=0.5):
    """The tracker ``sweep`` used before: Hungarian on the plain MAC of single
    vectors (written out here as the baseline)."""
    ids = [np.arange(len(frequencies[0]))]
    nxt = len(frequencies[0])
    for k in range(1, len(frequencies)):
        M = mac(vectors[k - 1], vectors[k])
        r, c = linear_sum_assignment(-M)
        cur = -np.ones(len(frequencies[k]), dtype=int)
        for i, j in zip(r, c):
            if M[i, j] >= min_mac:
                cur[j] = ids[-1][i]
        for j in np.flatnonzero(cur < 0):
            cur[j] = nxt
            nxt += 1
        ids.append(cur)
    return np.array(ids)


@pytest.fixture(scope="module")
def pinned_pair():
    """Modes of a pinned-pinned liquid-filled pipe: bending pairs and an axial mode."""
    model = pf.io.load(model_path("beam_pinned_pinned.toml"))
    ds = pf.natural_frequencies(model, f_max=60.0)
    return ds, mac_vectors(model, ds)


def test_pairs_are_exactly_degenerate(pinned_pair):
    """The premise: the solver returns the bending modes as exact pairs."""
    ds, _ = pinned_pair
    f = ds.frequency.values
    g = multiplets(f)
    sizes = np.bincount(g)
    assert np.all(sizes == 2) and sizes.size >= 2
    for lab in range(sizes.size):
        fa, fb = f[g == lab]
        assert abs(fa - fb) <= 1e-9 * fa                  # the solver's accuracy, ~1e-10


def test_another_basis_of_each_pair_keeps_every_track(pinned_pair):
    ds, V = pinned_pair
    f = ds.frequency.values
    g = multiplets(f)
    # step 2: the same eigenspaces, each pair in a skewed basis (any basis of
    # the plane is a valid pair of eigenvectors): v1 = a + 0.2 b, v2 = a - 0.2 b
    # with (a, b) an orthonormal basis of the pair's plane
    W = V.copy()
    for lab in np.unique(g):
        i, j = np.flatnonzero(g == lab)
        q = np.linalg.qr(V[[i, j]].T)[0].T
        W[i], W[j] = q[0] + 0.2 * q[1], q[0] - 0.2 * q[1]
        assert subspace_mac(V[[i, j]], W[[i, j]]) == pytest.approx(1.0, abs=1e-12)
    # the plain MAC loses a member of every pair: b is seen in neither new vector
    old = _plain_mac_track([f, f], [V, W])
    assert len(np.unique(old)) > f.size
    # the unified tracker continues every track, and pairs stay pairs
    ids = track([f, f], [V, W])
    assert sorted(ids[1]) == sorted(ids[0]) == list(range(f.size))
    for lab in np.unique(g):
        assert set(ids[1][g == lab]) == set(ids[0][g == lab])


def test_unified_tracker_agrees_with_plain_mac_where_it_is_right(pinned_pair):
    """Where the shapes are distinct, both trackers give the identity map."""
    ds, V = pinned_pair
    f = ds.frequency.values
    np.testing.assert_array_equal(track([f, f], [V, V]), _plain_mac_track([f, f], [V, V]))


def test_mass_weighted_vectors_are_orthogonal_modes(pinned_pair):
    """Distinct modes of one undamped model are orthogonal in the mass inner
    product that mac_vectors approximates (trapezoidal, 3 stations per
    element, a single element here: coarse, so only well below 1)."""
    ds, V = pinned_pair
    g = multiplets(ds.frequency.values)
    for a in np.unique(g):
        for b in np.unique(g):
            if a < b:
                assert subspace_mac(V[g == a], V[g == b]) < 0.5

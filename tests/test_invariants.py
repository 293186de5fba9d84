"""Physics invariants on random networks (hypothesis; docs/reliability.md, "Invariants").

Every property holds for any valid linear, passive model, whatever its
geometry and components; the networks are drawn by tests/strategies.py
(random 3-D trees and loops of pipes, hoses, orifices with springs,
dampers, masses, accumulators, supports and ends):

* reciprocity (Maxwell-Betti): ``u_b / f_a = u_a / f_b``, ``p_b / q_a =
  p_a / q_b`` and the mixed pair ``j omega u_b / q_a = -p_a / f_b``;
* passivity: a driving-point mobility ``v / f`` and impedance ``p / q``
  have a real part >= 0;
* the power balance: the power put in at the excitation equals the power
  the dampers, orifices and accumulator necks dissipate;
* a rigid rotation and translation turns the 3x3 transfer tensor of node
  displacements as ``R G R^T`` and leaves p/q and the natural frequencies
  unchanged;
* renaming, reordering and reversing nodes and elements changes nothing;
* cutting an element at an interior node changes nothing;
* below a low frequency, the number of modes equals that of the
  independent finite-element oracle (tests/oracles/fe_frame.py).

``make test`` runs each property on a few derandomised (reproducible)
examples; the slow run (``make test-slow``) on many more random ones.  A
failure found is kept as a named regression test at the end of the file.
"""

from __future__ import annotations

import os

import numpy as np
import pytest
from hypothesis import HealthCheck, Phase, given, reject, settings
from hypothesis import strategies as st

import pipefsi as pf
from oracles import fe_frame
from strategies import (ROTS, TRANS, build, flow_nodes, free_dofs, jsonable, moved, networks,
                        renamed, rotation, split, to_fe)

_COMMON = dict(deadline=None, database=None, print_blob=True,
               suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large,
                                      HealthCheck.large_base_example,
                                      HealthCheck.filter_too_much])
# make test: reproducible examples, and a failure is reported as found (no
# shrinking, which can take minutes); the slow run shrinks.
FAST = settings(max_examples=5, derandomize=True,
                phases=(Phase.explicit, Phase.reuse, Phase.generate), **_COMMON)
# The slow run draws the same 60 examples every time as well (CI must not
# flake); explore new examples with HYPOTHESIS_RANDOM=1.  Random draws once
# found a network (soft springs on stiff pipes and an accumulator, 2-3 Hz)
# whose split and unsplit solutions differ by 1.5e-7 relative, old solver
# and new alike: its conditioning exceeds the ~1e6 assumed below, and the
# comparisons of two models (_compare_at) now scale their tolerance with
# the condition numbers where those are larger.
SLOW = settings(max_examples=60, derandomize=not os.environ.get("HYPOTHESIS_RANDOM"),
                **_COMMON)

# Tolerances.  Every comparison is of two solutions of linear systems of
# about 14 x (nodes + elements) unknowns at the same frequency; their
# difference is rounding, amplified by the condition number of the
# dynamic stiffness (<= ~1e6 away from a resonance of an undamped model,
# measured: differences <= 3e-10 relative over the slow run).  1e-7
# relative to the largest magnitude in the comparison leaves a margin of
# ~300 and is far below any physical effect (a wrong sign or a missing
# term changes the value at order 1).
RTOL = 1e-7


def _force(dof: str) -> str:
    return ("f" if dof in TRANS else "m") + dof[1]


def _frf(model, f, excite, respond):
    ds = pf.frequency_response(model, f, excite, respond)
    return {r: ds[r].values for r in ([respond] if isinstance(respond, str) else respond)}


def _close(a, b, scale=None, rtol=RTOL):
    a, b = np.asarray(a), np.asarray(b)
    s = np.maximum(np.abs(a), np.abs(b)) if scale is None else scale
    assert np.all(np.abs(a - b) <= rtol * s + 1e-300), (a, b)


frequencies = st.lists(st.floats(2.0, 150.0), min_size=2, max_size=3, unique=True)


def _nodes(net):
    """Nodes that carry something to excite (not the anchor, not fully fixed)."""
    return [n for n in net.nodes if free_dofs(net, n)]


def _both(prop, nets, fast=FAST, slow=SLOW):
    """A property ``prop(net, f, pick)`` as two tests: bounded (``make test``)
    and extended (slow).  ``pick`` draws the choices made on a network."""
    def strategies():
        return dict(net=nets, f=frequencies, pick=st.data())
    quick = fast(given(**strategies())(prop))
    long = pytest.mark.slow(slow(given(**strategies())(prop)))
    return quick, long


# ---------------------------------------------------------------- reciprocity
def _reciprocity(net, f, pick):
    """Scales: a transfer term is compared with the geometric mean of the two
    driving-point terms (``|H_ab|^2 <= |H_aa| |H_bb|`` for a passive system
    up to damping), so that a transfer term that is nearly zero is judged
    against the size of the response, not against its own rounding."""
    model = build(net)
    names = _nodes(net)
    a, b = pick.draw(st.sampled_from(names)), pick.draw(st.sampled_from(names))
    da = pick.draw(st.sampled_from(free_dofs(net, a)))
    db = pick.draw(st.sampled_from(free_dofs(net, b)))
    h_a = _frf(model, f, f"{a}:{_force(da)}", [f"{b}:{db}", f"{a}:{da}"])
    h_b = _frf(model, f, f"{b}:{_force(db)}", [f"{a}:{da}", f"{b}:{db}", f"{a}:p"])
    g_aa, g_bb = np.abs(h_a[f"{a}:{da}"]), np.abs(h_b[f"{b}:{db}"])
    _close(h_a[f"{b}:{db}"], h_b[f"{a}:{da}"], scale=np.sqrt(g_aa * g_bb)
           + np.abs(h_a[f"{b}:{db}"]))
    fl = flow_nodes(net)
    qa, qb = pick.draw(st.sampled_from(fl)), pick.draw(st.sampled_from(fl))
    z_a = _frf(model, f, f"{qa}:q", [f"{qb}:p", f"{qa}:p"])
    z_b = _frf(model, f, f"{qb}:q", [f"{qa}:p", f"{qb}:p"])
    _close(z_a[f"{qb}:p"], z_b[f"{qa}:p"], scale=np.sqrt(np.abs(z_a[f"{qa}:p"] * z_b[f"{qb}:p"]))
           + np.abs(z_a[f"{qb}:p"]))
    # mixed pair: a flow source is a displacement-type input (its conjugate is
    # p), a force a force-type input, so the pair carries a minus sign and
    # the j omega of q = j omega V.  Scale sqrt(omega |p_a/q_a| |u_b/f_b|).
    if a in fl:
        jw = 2j * np.pi * np.asarray(f)
        m_q = _frf(model, f, f"{a}:q", [f"{b}:{db}", f"{a}:p"])
        _close(jw * m_q[f"{b}:{db}"], -h_b[f"{a}:p"],
               scale=np.sqrt(np.abs(jw * m_q[f"{a}:p"]) * g_bb) + np.abs(h_b[f"{a}:p"]))


test_reciprocity, test_reciprocity_many = _both(_reciprocity, networks())


# ---------------------------------------------------------------- passivity
def _passivity(net, f, pick):
    model = build(net)
    w = 2 * np.pi * np.asarray(f)
    for a in _nodes(net):
        for d in free_dofs(net, a):
            h = _frf(model, f, f"{a}:{_force(d)}", f"{a}:{d}")[f"{a}:{d}"]
            mob = 1j * w * h                               # v / f
            assert np.all(mob.real >= -RTOL * np.abs(mob)), (a, d, mob)
        if a in flow_nodes(net):
            z = _frf(model, f, f"{a}:q", f"{a}:p")[f"{a}:p"]   # p / q
            assert np.all(z.real >= -RTOL * np.abs(z)), (a, z)


test_passivity, test_passivity_many = _both(
    _passivity, networks(damped=True, max_lines=3),
    fast=settings(FAST, max_examples=3), slow=settings(SLOW, max_examples=25))


# ---------------------------------------------------------------- power balance
def _dissipated(net, model, f, excite) -> np.ndarray:
    """Mean power [W] in the dampers, orifices and accumulator necks."""
    w = 2 * np.pi * np.asarray(f)
    loc = []
    for n, d in net.nodes.items():
        loc += [f"{n}:{x}" for x in d.get("dampers", {})]
        if d.get("accumulator") or any(e["kind"] == "orifice" and n in (e["start"], e["end"])
                                       for e in net.elements):
            loc.append(f"{n}:p")
    r = _frf(model, f, excite, sorted(set(loc))) if loc else {}
    P = np.zeros(len(f))
    for n, d in net.nodes.items():
        for x, c in d.get("dampers", {}).items():
            P += 0.5 * c * w ** 2 * np.abs(r[f"{n}:{x}"]) ** 2
        acc = model.node(n).accumulator
        if acc is not None:
            Za = acc.admittance_factor(model.fluid, w) / (1j * w)
            P += 0.5 * acc.resistance(model.fluid) * np.abs(r[f"{n}:p"] / Za) ** 2
    for e in net.elements:
        if e["kind"] == "orifice":
            Zo = e["resistance"] + 1j * w * e["inertance"]
            Q = (r[f"{e['start']}:p"] - r[f"{e['end']}:p"]) / Zo
            P += 0.5 * e["resistance"] * np.abs(Q) ** 2
    return P


def _power_balance(net, f, pick):
    model = build(net)
    w = 2 * np.pi * np.asarray(f)
    a = pick.draw(st.sampled_from(_nodes(net)))
    d = pick.draw(st.sampled_from(free_dofs(net, a)))
    u = _frf(model, f, f"{a}:{_force(d)}", f"{a}:{d}")[f"{a}:{d}"]
    p_in = 0.5 * np.real(np.conj(1.0) * 1j * w * u)       # 1/2 Re(f* v), unit force
    _close(p_in, _dissipated(net, model, f, f"{a}:{_force(d)}"), scale=np.abs(0.5 * w * u))
    a = pick.draw(st.sampled_from(flow_nodes(net)))
    p = _frf(model, f, f"{a}:q", f"{a}:p")[f"{a}:p"]
    q_in = 0.5 * np.real(p * np.conj(1.0))                 # 1/2 Re(p q*), unit flow
    _close(q_in, _dissipated(net, model, f, f"{a}:q"), scale=np.abs(0.5 * p))


test_power_balance, test_power_balance_many = _both(
    _power_balance, networks(damping="lumped", damped=True))


# ---------------------------------------------------------------- whole responses
GROUPS = {"translation": TRANS, "rotation": ROTS, "pressure": ("p",)}


def _responses(model, f, excite, nodes, rename=lambda n: n):
    """Every node's u, r and p for one excitation: {group: (nodes, dofs, freq) array}."""
    resp = [f"{rename(n)}:{x}" for n in nodes for g in GROUPS.values() for x in g]
    r = _frf(model, f, excite, resp)
    return {g: np.array([[r[f"{rename(n)}:{x}"] for x in xs] for n in nodes])
            for g, xs in GROUPS.items()}


def _same_responses(force, flow, f, rtol=RTOL):
    """Compare ``{"force": (r1, r2), "flow": (r1, r2)}`` group by group.

    The solve's rounding is normwise, so each group is judged against the
    size of the response in the units of the excitation: displacements
    and rotations (x 1 m) per unit force against the largest of them,
    pressures per unit flow against the largest pressure.  A cross term --
    pressure per unit force, displacement per unit flow -- is judged
    against the geometric mean ``sqrt(omega |p/q| |u/f|)`` (resp. divided by
    omega) of the two, the size the reciprocal relation (test above) gives
    it; a cross term that is zero in exact arithmetic then carries rounding
    of that size, not its own."""
    w = 2 * np.pi * np.asarray(f)
    s_u = max(np.abs(force[0]["translation"]).max(), np.abs(force[0]["rotation"]).max())
    s_p = np.abs(flow[0]["pressure"]).max()
    scale = {"force": {"translation": s_u, "rotation": s_u,
                       "pressure": np.sqrt(w * s_p * s_u)},
             "flow": {"translation": np.sqrt(s_p * s_u / w), "rotation": np.sqrt(s_p * s_u / w),
                      "pressure": s_p}}
    for kind, (r1, r2) in (("force", force), ("flow", flow)):
        for g in GROUPS:
            _close(r1[g], r2[g], scale=scale[kind][g] + 1e-300, rtol=rtol)


def _compare(m1, m2, f, net, pick, rename=lambda n: n):
    a = pick.draw(st.sampled_from(_nodes(net)))
    fa = f"{_force(pick.draw(st.sampled_from(free_dofs(net, a))))}"
    q = pick.draw(st.sampled_from(flow_nodes(net)))
    _compare_at(m1, m2, f, net, a, fa, q, rename)


def _condition(model, f) -> float:
    """Largest 2-norm condition number of the (scaled) system ``K`` that the
    solver factorises, over the frequencies ``f`` [Hz]."""
    from pipefsi.solve.nodal import NodalSystem
    w = 2 * np.pi * np.asarray(f, dtype=float)
    system = NodalSystem(model, float(w.max()), stations="ends")
    return max(np.linalg.cond(system.matrix(wi).toarray()) for wi in w)


def _compare_at(m1, m2, f, net, a, fa, q, rename=lambda n: n):
    """The same responses from two models of one network.  Each solution is
    backward stable, so its relative error is at most ~cond(K) times a
    modest multiple of eps; the difference of the two is judged at RTOL or
    at 100 (cond_1 + cond_2) eps where that is larger (an ill-conditioned
    draw: soft springs on stiff pipes at a few Hz reach cond ~1e9)."""
    nodes = list(net.nodes)
    force = (_responses(m1, f, f"{a}:{fa}", nodes),
             _responses(m2, f, f"{rename(a)}:{fa}", nodes, rename=rename))
    flow = (_responses(m1, f, f"{q}:q", nodes),
            _responses(m2, f, f"{rename(q)}:q", nodes, rename=rename))
    cond = _condition(m1, f) + _condition(m2, f)
    if cond > 1e12:                 # nearly singular: a draw that would compare nothing
        reject()
    _same_responses(force, flow, f, rtol=max(RTOL, 100 * cond * np.finfo(float).eps))


# ---------------------------------------------------------------- rigid motion
def _rigid_motion(net, f, pick):
    """Forces and displacements turn with R (``u' = R u`` for ``f' = R f``,
    so the 3x3 tensor of every node turns as ``R G R^T`` and the pressure
    per unit force as ``R p``); the pressures per unit flow source do not
    change."""
    R = rotation(pick.draw)
    t = np.array([pick.draw(st.floats(-50.0, 50.0)) for _ in range(3)])
    model, turned = build(net), build(moved(net, R, t))
    cand = [n for n in _nodes(net) if set(TRANS) <= set(free_dofs(net, n))]
    if not cand:
        return
    a = pick.draw(st.sampled_from(cand))
    nodes = list(net.nodes)
    G = np.empty((2, 3, len(nodes), 3, len(f)), complex)        # model, force dir, node, u, f
    P = np.empty((2, 3, len(nodes), len(f)), complex)
    for k, m in enumerate((model, turned)):
        for i, fi in enumerate(("fx", "fy", "fz")):
            r = _responses(m, f, f"{a}:{fi}", nodes)
            G[k, i], P[k, i] = r["translation"], r["pressure"][:, 0]
    expect = np.einsum("ik,knaf,ja->injf", R, G[0], R)       # R G R^T per node, frequency
    _close(G[1], expect, scale=np.abs(G[0]).max())
    q = f"{pick.draw(st.sampled_from(flow_nodes(net)))}:q"
    p0, p1 = (_responses(m, f, q, nodes)["pressure"] for m in (model, turned))
    _close(p0, p1, scale=np.abs(p0).max())
    # pressure per unit force: a cross term, scale sqrt(omega |p/q| |u/f|)
    s_x = np.sqrt(2 * np.pi * np.asarray(f) * np.abs(p0).max() * np.abs(G[0]).max())
    _close(P[1], np.einsum("ik,knf->inf", R, P[0]), scale=s_x + np.abs(P[0]).max())


test_rigid_motion, test_rigid_motion_many = _both(
    _rigid_motion, networks(isotropic=True),
    fast=settings(FAST, max_examples=3), slow=settings(SLOW, max_examples=30))


# ---------------------------------------------------------------- names and order
def _renaming(net, f, pick):
    perm_nodes = pick.draw(st.permutations(list(net.nodes)))
    perm_el = pick.draw(st.permutations(range(len(net.elements))))
    flip = [pick.draw(st.booleans()) for _ in net.elements]
    other, nmap, _ = renamed(net, perm_nodes, perm_el, flip)
    _compare(build(net), build(other), f, net, pick, rename=nmap.get)


test_renaming, test_renaming_many = _both(_renaming, networks())


# ---------------------------------------------------------------- splitting
def _splitting(net, f, pick):
    lines = [i for i, e in enumerate(net.elements) if e["kind"] != "orifice"]
    cut = split(net, pick.draw(st.sampled_from(lines)), pick.draw(st.floats(0.1, 0.9)))
    _compare(build(net), build(cut), f, net, pick)


test_splitting, test_splitting_many = _both(_splitting, networks())


# ---------------------------------------------------------------- natural frequencies
F_LOW = 60.0    # Hz: a few modes of these 0.3-1.1 m lines


def _eigen_invariance(net, f, pick):
    """Undamped networks: the natural frequencies below F_LOW do not change
    under a rigid motion (isotropic supports), a renaming/reordering/reversal
    and a cut.  rtol 1e-8: the accuracy the eigensolver states for an exact
    model (docs/validation.md); a cut changes the solver's pieces, and a
    near-double pair then moves by up to 1.6e-9 (found by the slow run,
    test_regression_cut_near_double_pair).  A mode within 1e-6 of the band
    edge may sit on either side of it: such a draw compares nothing."""
    ref = pf.natural_frequencies(build(net), F_LOW).frequency.values
    R = rotation(pick.draw)
    variants = [moved(net, R, np.array([3.0, -7.0, 11.0]))]
    variants.append(renamed(net, pick.draw(st.permutations(list(net.nodes))),
                            pick.draw(st.permutations(range(len(net.elements)))),
                            [pick.draw(st.booleans()) for _ in net.elements])[0])
    lines = [i for i, e in enumerate(net.elements) if e["kind"] != "orifice"]
    variants.append(split(net, pick.draw(st.sampled_from(lines)), pick.draw(st.floats(0.1, 0.9))))
    for v in variants:
        _same_frequencies(ref, v)


def _same_frequencies(ref, variant):
    got = pf.natural_frequencies(build(variant), F_LOW).frequency.values
    if not np.any(np.abs(ref / F_LOW - 1) < 1e-6):
        assert got.size == ref.size, (jsonable(variant), ref, got)
        np.testing.assert_allclose(got, ref, rtol=1e-8)


test_eigen_invariance, test_eigen_invariance_many = _both(
    _eigen_invariance, networks(damping="none", isotropic=True, max_lines=3),
    fast=settings(FAST, max_examples=3), slow=settings(SLOW, max_examples=20))


def _fe_count(net, f, pick):
    """Pipes, springs, masses, supports: mode count below F_LOW equals the FE
    oracle's.  The oracle is Richardson-extrapolated from meshes of n and 2n
    elements per line, refined (n = 8, 16, 32) until two successive
    extrapolations agree to 2e-4 below 1.5 F_LOW: 8/16 alone was 0.35 % off
    at 55 Hz on a loop of thin pipes carrying 1 kg masses (its 16/32 value
    agreed with pipefsi to 1e-5).  A cut closer than 1 % to an FE frequency
    is moved into the middle of its gap (a mode there could fall on either
    side)."""
    fe = to_fe(net)
    ref, prev = None, None
    for n_sub in (8, 16, 32):
        try:
            cur = fe_frame.richardson_frequencies(fe, n_sub, 1.5 * F_LOW)
        except RuntimeError:      # the oracle could not pair its two meshes' modes
            continue
        if prev is not None and prev.size == cur.size and \
                np.all(np.abs(cur / prev - 1) < 2e-4):
            ref = cur
            break
        prev = cur
    if ref is None:
        reject()
    cut = F_LOW
    near = np.abs(ref / cut - 1) < 1e-2
    if near.any():
        below, above = ref[ref < cut * 0.99], ref[ref > cut * 1.01]
        lo = below.max() if below.size else 0.0
        hi = above.min() if above.size else 1.5 * F_LOW
        cut = 0.5 * (lo + hi)
    ds = pf.natural_frequencies(build(net), cut)
    rigid = ds.kind.values == "rigid"
    # rigid-body modes (a liquid column between two open ends, liquid
    # circulating in a loop, a free structure) sit at 0 Hz, flagged; the FE
    # oracle drops modes below 1e-3 Hz, so the elastic ones are compared
    assert np.all(ds.frequency.values[rigid] == 0) and np.all(ds.frequency.values[~rigid] > 0)
    got = ds.frequency.values[~rigid]
    exp = ref[ref < cut]
    assert got.size == exp.size, (jsonable(net), cut, got, exp)
    np.testing.assert_allclose(got, exp, rtol=2e-3)


test_fe_mode_count, test_fe_mode_count_many = _both(
    _fe_count, networks(fe=True, max_lines=4),
    fast=settings(FAST, max_examples=4), slow=settings(SLOW, max_examples=30))


# ---------------------------------------------------------------- regressions
def test_regression_split_hose_with_soft_accumulator():
    """Found by test_splitting: a hose behind an orifice, a soft accumulator
    at its closed end, cut in the middle, 2-3 Hz.  The pressures per unit
    force are ~1e-13 Pa/N (the accumulator holds the pressure at ~0): pure
    rounding, which the first version of the test compared with its own
    size.  Not a solver defect; the test now judges a cross term against the
    size the reciprocal relation gives it (``_same_responses``)."""
    from strategies import Net
    net = Net(nodes={
        "N0": {"position": np.zeros(3), "fixed": set(TRANS + ROTS), "fluid": "closed"},
        "O1": {"position": np.zeros(3)},
        "N1": {"position": np.array([0.35355339, 0.35355339, 0.0]), "fixed": set(),
               "accumulator": dict(precharge_pressure=1e5, precharge_volume=1e-4,
                                   mean_pressure=1e5, neck_inertance=1e4,
                                   neck_resistance=0.0),
               "fluid": "closed"}},
        elements=[{"name": "V1", "kind": "orifice", "start": "N0", "end": "O1",
                   "resistance": 1e6, "inertance": 0.0},
                  {"name": "L1", "kind": "hose", "start": "O1", "end": "N1",
                   "section": "hose"}],
        hose_hoop=2e8)
    _compare_at(build(net), build(split(net, 1, 0.5)), [2.0, 3.0], net, "N1", "fx", "N0")


def test_regression_cut_near_double_pair():
    """Found by test_eigen_invariance_many: a steel pipe and a hose at an
    elbow with isotropic springs; the pairs at 18.2658/18.2682 Hz and
    27.409 Hz moved by 1.6e-9 relative when the pipe was cut at 0.843 of its
    length -- within the solver's stated accuracy (1e-8), beyond the 1e-9
    the first version of the test assumed.  Kept with the corrected
    tolerance: count and values of every mode below F_LOW."""
    from strategies import Net
    net = Net(nodes={
        "N0": {"position": np.zeros(3), "fixed": set(TRANS + ROTS), "fluid": "closed"},
        "N1": {"position": np.array([0.61949473, 0.53908209, 0.0]), "fixed": set(),
               "springs": {x: 2e4 for x in TRANS}, "mass": 1.2224557894058723,
               "inertia": np.diag([0.00059008, 0.00030884, 0.00026869])},
        "N2": {"position": np.array([1.16030764, 1.0096009, 0.0]), "fixed": set(TRANS),
               "springs": {x: 300.0 for x in ROTS}, "fluid": "closed"}},
        elements=[{"name": "L1", "kind": "pipe", "start": "N0", "end": "N1",
                   "section": "tube"},
                  {"name": "L2", "kind": "hose", "start": "N1", "end": "N2",
                   "section": "hose"}],
        hose_hoop=2e8, damping="none")
    ref = pf.natural_frequencies(build(net), F_LOW).frequency.values
    assert ref.size >= 4
    _same_frequencies(ref, split(net, 0, 0.8430345688173526))

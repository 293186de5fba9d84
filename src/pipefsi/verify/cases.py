"""The verification and validation catalogue of ``pipefsi verify``.

A :class:`Case` is one reference problem: one or more model files (in
``pipefsi/verify/models``, each with its source in a comment at the top), a
``run`` function that solves them with pipefsi and compares the results with
independent references (:mod:`pipefsi.verify.references`, published values),
giving :class:`Row` objects, and a ``plot`` function for the report.

Kinds of case:

* ``verification`` -- pipefsi against a closed form, an exact transfer
  matrix or a published benchmark value of the *same* model (docs/theory.md
  #closed-form-limits, docs/validation.md#references);
* ``validation`` -- pipefsi against the seed's simulated and measured natural
  frequencies (Zhao et al. 2016, Tables 2-3) with an ASSUMED rig geometry.

The reference values read the model's *inputs* (lengths, diameters, moduli)
from the loaded file, so the file is the single source of the data; every
derived quantity (areas, wave speeds, compliances) is computed by the
references themselves, never taken from pipefsi.

Tolerances (justified once here, referred to by the rows' notes):

* :data:`RTOL_EXACT` = 1e-8 relative where the model is *exactly* the
  reference: the solver aims at ~1e-9 and shows ~1e-14 on these cases; 1e-8
  leaves head-room for rounding and still catches any modelling error, which
  shows up at >= 1e-6.
* printed published values: half a unit of the last printed digit.
* a different theory (Euler vs Timoshenko, beam vs shell): the physically
  expected difference, stated at the row.
* the seed's rigs (geometry unknown): :data:`SEED_TOL`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from .._deprecation import renamed, warn_renamed
from . import references as ref

__all__ = ["Row", "Case", "Outcome", "CASES", "MODELS_DIR", "RTOL_EXACT", "SEED_TOL",
           "SEED_TABLES", "STATUSES", "all_cases", "get_cases", "run_case", "render_figure",
           "model_path"]

MODELS_DIR = Path(__file__).resolve().parent / "models"

RTOL_EXACT = 1e-8
EXACT = ("model = reference exactly; 1e-8: solver aims at ~1e-9 (observed ~1e-14), "
         "modelling errors show at >= 1e-6")
COUNT = "modes in the band: none missed, none extra (reference roots found completely)"

# The seed's rigs: lengths, supports and accumulator neck are not in the
# paper, the models assume them.  Bending frequencies scale with 1/L^2, so an
# error of about 7 % in an assumed span moves them by about 15 %: SEED_TOL is
# the accuracy a model of an unknown geometry can be asked for, no more.
SEED_TOL = 0.15
SEED_NOTE = ("VALIDATION WITH ASSUMED GEOMETRY: nearest computed mode, assigned by proximity "
             "(one mode may serve two values); "
             "15 % ~ a 7 % error in an assumed span (f ~ 1/L^2). Weak: 15 % around the computed "
             "modes covers {coverage} % of 20-300 Hz, a plausibility check, not a proof")

SEED_TABLES = {
    # Zhao, Zhang & Ji 2016, Int. J. Vehicle Design 72(4), Tables 2 and 3
    "seed_system1": {"table": "Table 2",
                     "simulated": [24.5, 37.2, 50.5, 73.2, 97.7, 132.3, 163.8, 253.5, 277.7,
                                   295.7],
                     "measured": [37, 95, 132, 164, 254, 277, 296]},
    "seed_system2": {"table": "Table 3",
                     "simulated": [22.6, 35.2, 69.7, 100.3, 118.4, 126.2, 156.9, 237.8, 248.8,
                                   272.8, 298.6],
                     "measured": [35, 100, 114, 128, 157, 237.5, 249, 268, 298]},
}


STATUSES = ("check", "known limitation", "info")


@dataclass(frozen=True)
class Row:
    """One compared quantity of a verification or validation case.

    Parameters
    ----------
    case : str
        Name of the case the row belongs to.
    quantity : str
        What is compared, with its unit, e.g. ``"f1 / Hz"``.
    reference : float
        Reference value (closed form, published or measured value).
    computed : float
        Value computed by pipefsi.
    tolerance : float
        Allowed error: relative (``tolerance_type='rel'``, e.g. ``1e-6``) or
        absolute in the unit of the quantity (``tolerance_type='abs'``).
    tolerance_type : str
        ``'rel'`` or ``'abs'`` (``kind`` is its deprecated name).
    note : str
        Justification of the tolerance and, for validation rows, what the
        comparison means (e.g. ``"validation with assumed geometry"``).
    status : str
        ``'check'`` (default: the row passes or fails by its tolerance and a
        failure fails the run), ``'known limitation'`` (an expected,
        documented discrepancy: reported, never counted as a pass, does not
        fail the run) or ``'info'`` (compared with its tolerance and shown as
        pass or FAIL, but not gating the run, e.g. a comparison with another
        model of an unknown geometry).
    """

    case: str
    quantity: str
    reference: float
    computed: float
    tolerance: float
    tolerance_type: str = "rel"
    note: str = ""
    status: str = "check"

    def __post_init__(self) -> None:
        if self.tolerance_type not in ("rel", "abs"):
            raise ValueError(f"Row.tolerance_type must be 'rel' or 'abs', not "
                             f"{self.tolerance_type!r}")
        if self.status not in STATUSES:
            raise ValueError(f"Row.status must be one of {', '.join(STATUSES)}, "
                             f"not {self.status!r}")

    @property
    def kind(self) -> str:
        """Deprecated name of :attr:`tolerance_type`."""
        warn_renamed("Row.kind", "Row.tolerance_type", "Row")
        return self.tolerance_type

    @property
    def error(self) -> float:
        """Signed error: ``(computed - reference) / |reference|`` for ``'rel'``,
        ``computed - reference`` for ``'abs'`` (NaN if not computable)."""
        d = self.computed - self.reference
        if self.tolerance_type == "abs":
            return d
        if self.reference == 0:
            return 0.0 if d == 0 else math.copysign(math.inf, d)
        return d / abs(self.reference)

    @property
    def passed(self) -> bool:
        """Whether ``|error| <= tolerance`` (False for NaN).  A row with status
        ``'known limitation'`` still reports this but does not fail the run."""
        e = self.error
        return bool(math.isfinite(self.computed) and abs(e) <= self.tolerance)

    @property
    def verdict(self) -> str:
        """``'pass'``, ``'FAIL'``, ``'known limitation'``, ``'pass (info)'`` or
        ``'FAIL (info)'``."""
        if self.status == "known limitation":
            return "known limitation"
        v = "pass" if self.passed else "FAIL"
        return v + " (info)" if self.status == "info" else v

    @property
    def fails_run(self) -> bool:
        """Whether this row makes ``pipefsi verify`` exit non-zero."""
        return self.status == "check" and not self.passed

    def to_dict(self) -> dict:
        """The row as a JSON-ready dict with ``error``, ``passed`` and ``verdict``."""
        d = asdict(self)
        d.update(error=self.error, passed=self.passed, verdict=self.verdict)
        return d


# ---------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------

# the old keyword: Row(..., kind="abs") -> Row(..., tolerance_type="abs"), with a warning
Row.__init__ = renamed(kind="tolerance_type")(Row.__init__)


@dataclass
class Outcome:
    """What a case's ``run`` returns: the rows, whatever its plot needs
    (``data``) and small JSON-ready facts for the report (``summary``).

    ``seconds`` (wall time of the run) and ``figure`` (file name of the
    rendered figure) are filled in by :func:`run_case`.
    """

    rows: list[Row]
    data: dict = field(default_factory=dict)
    summary: dict = field(default_factory=dict)
    seconds: float = 0.0
    figure: str | None = None
    markdown: str | None = None

    def light(self) -> "Outcome":
        """A copy without the bulky ``data`` (models, datasets): what a worker
        process sends back."""
        return Outcome(self.rows, {}, self.summary, self.seconds, self.figure, self.markdown)


@dataclass(frozen=True)
class Case:
    """One reference problem of the catalogue.

    Parameters
    ----------
    name : str
        Short identifier (``pipefsi verify --case NAME``).
    title : str
        One-line description.
    category : str
        ``'verification'`` or ``'validation'`` (``kind`` is its deprecated
        name).
    source : str
        Citation of the reference (document and section, paper and table).
    models : tuple of str
        File names in :data:`MODELS_DIR`.
    run : callable
        ``run(models: dict[str, Model]) -> Outcome``.
    plot : callable or None
        ``plot(ax, outcome, models) -> None`` draws the case's figure.
    fast : bool
        Part of the default (fast) subset.
    description : str
        What is checked and why the model equals the reference (markdown).
    section : callable or None
        ``section(img_dir) -> str``: extra markdown for the report, which may
        write figures into ``img_dir`` (run in the process that ran the case).
    """

    name: str
    title: str
    category: str
    source: str
    models: tuple[str, ...]
    run: Callable
    plot: Callable | None = None
    fast: bool = True
    description: str = ""
    section: Callable | None = None

    @property
    def kind(self) -> str:
        """Deprecated name of :attr:`category`."""
        warn_renamed("Case.kind", "Case.category", "Case")
        return self.category

    def load(self) -> dict:
        """The case's models, loaded: ``{file name: Model}``."""
        from ..io import load
        return {m: load(model_path(m)) for m in self.models}


def model_path(name: str) -> Path:
    """Path of a model file of the catalogue (shipped with the package)."""
    return MODELS_DIR / name


def run_case(case: Case, img_dir: Path | None = None) -> Outcome:
    """Load the case's models, run it and time it (wall clock, s).

    With ``img_dir``, also render the case's figure there as
    ``<case name>.png`` (:func:`render_figure`).  A case that raises gives
    one failing row naming the error instead of stopping the catalogue.
    """
    t0 = time.perf_counter()
    try:
        models = case.load()
        out = case.run(models)
        out.data.setdefault("models", models)
    except Exception as exc:  # noqa: BLE001 - reported as a failing row
        out = Outcome([Row(case.name, f"error: {type(exc).__name__}: {exc}", 0.0, math.nan,
                           0.0, "abs", "the case did not run")])
    else:
        if img_dir is not None:
            if case.plot is not None or case.models:
                out.figure = render_figure(case, out, Path(img_dir))
            if case.section is not None:
                try:
                    out.markdown = case.section(Path(img_dir))
                except Exception as exc:  # noqa: BLE001 - the report states it
                    out.markdown = (f"(The section of this case could not be generated: "
                                    f"{type(exc).__name__}: {exc}.)")
    out.seconds = time.perf_counter() - t0
    return out


def render_figure(case: Case, out: Outcome, img_dir: Path) -> str:
    """Figure of a case: its own plot on top (if any), below it the error of
    every row relative to its tolerance.  Saved as ``img_dir/<name>.png``;
    returns the file name."""
    from .. import plot as pfplot
    plt = pfplot._plt()
    top = case.plot is not None
    fig, axes = plt.subplots(2 if top else 1, 1, figsize=(8, 7.2 if top else 3.2),
                             gridspec_kw={"height_ratios": [2.2, 1]} if top else None,
                             squeeze=False)
    axes = axes[:, 0]
    if top:
        case.plot(axes[0], out, out.data.get("models", {}))
        fig.suptitle(case.title, fontsize="medium")
    _error_panel(axes[-1], out.rows)
    fig.tight_layout()
    img_dir.mkdir(parents=True, exist_ok=True)
    name = f"{case.name}.png"
    pfplot.save(fig, img_dir / name)
    return name


_COLORS = {"pass": "tab:green", "FAIL": "tab:red", "known limitation": "tab:orange",
           "pass (info)": "tab:olive", "FAIL (info)": "tab:pink"}


def _error_panel(ax, rows):
    """|error| / tolerance per row on a log scale (below 1: within tolerance);
    exact rows (tolerance 0) sit at the bottom if equal, at the top if not."""
    lo, hi = 1e-7, 1e3
    y = []
    for r in rows:
        e = abs(r.error)
        if r.tolerance > 0:
            v = e / r.tolerance if math.isfinite(e) else hi
        else:
            v = lo if e == 0 else hi
        y.append(min(max(v, lo), hi))
    x = np.arange(1, len(rows) + 1)
    ax.bar(x, y, color=[_COLORS[r.verdict] for r in rows], bottom=lo * 0.5)
    ax.axhline(1.0, color="k", lw=0.8, ls="--")
    ax.set_yscale("log")
    ax.set_ylim(lo * 0.5, hi * 2)
    ax.set_xlim(0.3, len(rows) + 0.7)
    from matplotlib.ticker import MaxNLocator
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_xlabel("row of the comparison table")
    ax.set_ylabel("|error| / tolerance")
    for k in dict.fromkeys(r.verdict for r in rows):
        ax.bar([np.nan], [np.nan], color=_COLORS[k], label=k)
    ax.legend(fontsize="x-small", ncol=5, loc="upper left")


# ---- helpers ---------------------------------------------------------------

def _one(models: dict):
    (m,) = models.values()
    return m


def _pipe(model):
    """The section of a one-pipe model and its length [m]."""
    (el,) = [e for e in model.elements if hasattr(e, "section")]
    return el.section, model.length(el.name)


def _modes(model, f_max, f_min=0.0, **kw):
    import pipefsi as pf
    return pf.natural_frequencies(model, f_max=f_max, f_min=f_min, **kw)


def _sel(ds, kinds=None):
    """Frequencies [Hz] of the modes of the given kinds (all if None)."""
    f = np.asarray(ds["frequency"].values, dtype=float)
    if kinds is None:
        return f
    return f[np.isin(np.asarray(ds["kind"].values).astype(str), list(kinds))]


def _freq_rows(case, label, computed, reference, tol=RTOL_EXACT, note=EXACT, count=True):
    """Count row plus one row per mode (in order), relative tolerance."""
    computed = np.asarray(computed, dtype=float)
    reference = np.asarray(reference, dtype=float)
    rows = []
    if count:
        rows.append(Row(case, f"{label}: number of modes", float(reference.size),
                        float(computed.size), 0.0, "abs", COUNT))
    for i in range(min(computed.size, reference.size)):
        rows.append(Row(case, f"{label} f{i + 1} / Hz", float(reference[i]), float(computed[i]),
                        tol, "rel", note))
    return rows


def _pairs(f):
    """Bending frequencies of a round straight pipe come in x/y pairs: one of
    each pair and the largest relative split within a pair.

    The bending cases pass *every* mode of a band chosen below the first
    axial, liquid and torsion frequency, not the modes labelled bending: a
    spurious or mislabelled mode then breaks the pairing or the count."""
    f = np.asarray(f, dtype=float)
    if f.size % 2:
        return f, math.inf
    a, b = f[0::2], f[1::2]
    split = float(np.max(np.abs(a - b) / b)) if f.size else 0.0
    return 0.5 * (a + b), split


def _lateral_end(node):
    """Lateral end condition of a straight pipe's end node, or None if mixed."""
    held = node.fixed & {"ux", "uy", "rx", "ry"}
    if held == {"ux", "uy", "rx", "ry"}:
        return "clamped"
    if held == {"ux", "uy"}:
        return "pinned"
    return "free" if not held else None


def _whole_spectrum_rows(case, model, ds, f_max, axial):
    """Every mode of the band against the whole spectrum of a straight pipe.

    A straight pipe's families decouple: ``axial`` (the axial/liquid roots of
    the case's own reference), bending in two planes (each root of the
    30-digit Timoshenko boundary determinant twice, ends from the nodes'
    supports) and torsion (``n c_T / 2L`` with both ends held in rz or both
    free, ``(2n - 1) c_T / 4L`` with one).  The rows compare all modes, so a
    spurious mode of any kind is caught instead of filtered away by its
    label.
    """
    sec, L = _pipe(model)
    (el,) = [e for e in model.elements if hasattr(e, "section")]
    a, b = model.node(el.start), model.node(el.end)
    e0, eL = _lateral_end(a), _lateral_end(b)
    if e0 is None or eL is None or e0 == eL == "free" or a.mass or b.mass:
        return []
    p = ref.beam_properties(sec, model.fluid)
    lat = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(f, p, L, e0, eL, lib=lib),
                         f_max, n_scan=4000)
    cT = math.sqrt(p["G"] / p["rho_t"])
    n = np.arange(1, 400)
    held = ("rz" in a.fixed) + ("rz" in b.fixed)
    tors = (2 * n - 1) * cT / (4 * L) if held == 1 else n * cT / (2 * L)
    whole = np.sort(np.concatenate([np.asarray(axial, float), np.repeat(lat, 2),
                                    tors[tors <= f_max]]))
    f = _sel(ds)
    dev = float(np.max(np.abs(f / whole - 1))) if f.size == whole.size and f.size else \
        (0.0 if f.size == whole.size else math.inf)
    return [Row(case, "every mode in the band: number of modes", float(whole.size),
                float(f.size), 0.0, "abs", "all modes of every kind against the whole "
                "spectrum (axial block, both bending planes by the exact Timoshenko "
                "determinant, torsion closed form): none missed, none extra"),
            Row(case, "every mode in the band: max |f/f_ref - 1|", 0.0, dev, RTOL_EXACT,
                "abs", EXACT)]


def _pair_row(case, split, label="bending"):
    return Row(case, f"{label}: largest split of an x/y pair (rel.)", 0.0, split, 1e-10, "abs",
               "a round straight pipe has double bending roots: both copies equal to rounding")


# ---- 1. liquid columns ----------------------------------------------------

def _liquid_column(case, ends, kinds, f_max):
    def run(models):
        m = _one(models)
        sec, L = _pipe(m)
        ds = _modes(m, f_max)
        refs = ref.liquid_column_frequencies(L, sec.wave_speed, ends, f_max=f_max)
        f = _sel(ds, kinds)
        rows = _freq_rows(case, "liquid", f, refs)
        if kinds is None:
            rows.append(Row(case, "modes that are not liquid modes", 0.0,
                            float(np.sum(np.asarray(ds["kind"].values).astype(str) != "liquid")),
                            0.0, "abs", "a rigid line has liquid modes only"))
        return Outcome(rows, {"ds": ds, "ref": refs, "kinds": kinds})
    return run


def _plot_pressure_shapes(ax, out, models, n=4):
    _plot_shapes(ax, _one(models), out.data["ds"], out.data.get("kinds") or ("liquid",),
                 12, "pressure (normalised)", n, out.data["ref"])


def _plot_shapes(ax, model, ds, kinds, comp, ylabel, n, refs=None):
    """Real mode shapes of component ``comp`` along the line (first ``n`` modes
    of the given kinds), each scaled to a maximum of 1."""
    import pipefsi as pf
    idx = np.flatnonzero(np.isin(np.asarray(ds["kind"].values).astype(str), list(kinds)))[:n]
    if idx.size == 0:
        return
    sh = pf.mode_shapes(model, ds.isel(mode=idx), points_per_element=60)
    xyz = np.stack([sh.x.values, sh.y.values, sh.z.values], axis=1)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    for k in range(idx.size):
        v = np.asarray(sh.state.values[k][:, comp])
        j = int(np.argmax(np.abs(v)))
        v = np.real(v * np.conj(v[j]) / abs(v[j])) if abs(v[j]) > 0 else np.real(v)
        lab = f"{float(ds.frequency.values[idx[k]]):.2f} Hz"
        if refs is not None and k < len(refs):
            lab += f" (ref. {refs[k]:.2f})"
        ax.plot(s, v / max(np.abs(v).max(), 1e-300), label=lab)
    ax.set_xlabel("distance along the line [m]")
    ax.set_ylabel(ylabel)
    ax.axhline(0, color="0.7", lw=0.6)
    ax.legend(fontsize="x-small", loc="best")


def _plot_frf(ax, model, excite, respond, f, refs=(), computed=(), points=None, label=None,
              normalise=False, color="tab:blue"):
    """|H| in dB with the reference frequencies (dashed) and computed natural
    frequencies (ticks at the top) marked; optional reference points (their
    frequencies are added to the grid, so the curve passes through them).
    ``normalise``: dB re the largest value of this response."""
    import pipefsi as pf
    f = np.asarray(f, dtype=float)
    if points is not None:
        f = np.union1d(f, points[0])
    H = pf.frequency_response(model, f, excite, respond)
    h = np.abs(H[respond].values)
    db = 20 * np.log10(np.maximum(h, 1e-300))
    shift = db.max() if normalise else 0.0
    db = db - shift
    unit = "dB re max" if normalise else H[respond].attrs["units"]
    ax.plot(f, db, color=color, label=label or f"{respond} per unit {excite} [{unit}]")
    for i, fr in enumerate(refs):
        ax.axvline(fr, color="tab:red", ls="--", lw=0.8, label="reference frequency" if i == 0 else None)
    # antiresonances of a lossless model dip without bound: show 140 dB
    lo, hi = ax.get_ylim() if ax.lines[:-1] else (np.inf, -np.inf)
    ax.set_ylim(min(lo, max(db.min(), db.max() - 140) - 5), max(hi, db.max() + 10))
    if len(computed):
        y = ax.get_ylim()[1]
        ax.plot(computed, np.full(len(computed), y), "v", color="k", ms=4, clip_on=False,
                label="pipefsi natural frequency")
    if points is not None:
        fp, hp = points
        ax.plot(fp, 20 * np.log10(np.abs(hp)) - shift, "o", mfc="none", color="tab:red",
                label="reference response (30 digits)")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("magnitude [dB]" if not normalise else "magnitude [dB re max]")
    ax.legend(fontsize="x-small", loc="best")


# ---- 2. axial wave speeds --------------------------------------------------

def _wave_speed_rows(case, L, f_liq, f_ax, c_ref_F, c_ref_S, printed, n_liq, n_ax):
    """Rows for a closed-closed anchored pipe: frequencies n c/(2L) of both
    families, the speeds 2 L f1 against the formula and the printed values."""
    rows = _freq_rows(case, "liquid-type", f_liq, np.arange(1, n_liq + 1) * c_ref_F / (2 * L))
    if n_ax:
        rows += _freq_rows(case, "structure-type", f_ax, np.arange(1, n_ax + 1) * c_ref_S / (2 * L))
    if f_liq.size:
        rows.append(Row(case, "c_F = 2 L f1 / (m/s)", c_ref_F, 2 * L * f_liq[0], RTOL_EXACT,
                        "rel", "formula " + EXACT))
    if n_ax and f_ax.size:
        rows.append(Row(case, "c_S = 2 L f1 / (m/s)", c_ref_S, 2 * L * f_ax[0], RTOL_EXACT,
                        "rel", "formula " + EXACT))
    for label, value, digits, f in printed:
        if f.size:
            half = 0.5 * 10.0 ** (-digits) / value
            rows.append(Row(case, f"{label} printed / (m/s)", value, 2 * L * f[0],
                            float(f"{half:.2g}"), "rel",
                            f"published to {digits} decimals: half a unit of the last digit"))
    return rows


def _wave_speeds(case, speeds, printed, f_max=None):
    """A closed-closed anchored pipe whose axial-block frequencies give its wave speeds.

    ``speeds(section, fluid) -> (cF, cS)`` from the references (``cS`` NaN:
    liquid only); ``printed``: published values ``(label, value, decimals,
    'F' or 'S')``; ``f_max`` [Hz], default just above the first cS/(2L).
    """
    def run(models):
        m = _one(models)
        sec, L = _pipe(m)
        cF, cS = speeds(sec, m.fluid)
        fm = 1.02 * cS / (2 * L) if f_max is None else f_max
        ds = _modes(m, fm)
        f = {"F": _sel(ds, ["liquid"]), "S": _sel(ds, ["axial"])}
        n_liq = int(fm // (cF / (2 * L)))
        n_ax = 0 if math.isnan(cS) else int(fm // (cS / (2 * L)))
        rows = _wave_speed_rows(case, L, f["F"], f["S"], cF, cS,
                                [(lab, v, d, f[k]) for lab, v, d, k in printed], n_liq, n_ax)
        refs = np.sort(np.r_[np.arange(1, n_liq + 1) * cF, np.arange(1, n_ax + 1) * cS]) / (2 * L)
        if math.isnan(cS):   # nu = 0: the wall's axial waves, sqrt(E/rho_t), on their own
            cw = math.sqrt(sec.material.youngs_modulus / sec.material.density)
            wall = np.arange(1, int(fm // (cw / (2 * L))) + 1) * cw / (2 * L)
            axial = np.sort(np.r_[refs, wall])
        else:
            axial = refs
        if fm <= 1000.0:
            # above ~1 kHz the float64 scan of the Timoshenko determinant misses
            # roots of a 2 m pipe (1158 Hz of seed_pipe_wave_speeds): no whole-
            # spectrum rows there (docs/reliability.md)
            rows += _whole_spectrum_rows(case, m, ds, fm, axial)
        return Outcome(rows, {"ds": ds, "ref": refs, "f_max": fm})
    return run


def _skalak(sec, fl):
    mat = sec.material
    return ref.skalak_wave_speeds(sec.inner_diameter / 2, sec.wall_thickness, mat.youngs_modulus,
                                  mat.poisson_ratio, mat.density, fl.bulk_modulus, fl.density)


def _four_equation_thin(sec, fl):
    mat, Ri = sec.material, sec.inner_diameter / 2
    return ref.axial_4eq_wave_speeds(Ri, Ri + sec.wall_thickness, mat.youngs_modulus,
                                     mat.poisson_ratio, mat.density, fl.bulk_modulus, fl.density,
                                     wall="thin")


def _korteweg(sec, fl):
    return (ref.korteweg_wave_speed(sec.inner_diameter / 2, sec.wall_thickness,
                                    sec.material.youngs_modulus, fl.bulk_modulus, fl.density),
            math.nan)


def _plot_speed_frf(ax, out, models):
    m = _one(models)
    f_max = out.data["f_max"]
    f = np.linspace(f_max / 400, f_max, 1200)
    names = [n.name for n in m.nodes]
    el = [e.name for e in m.elements][0]
    _plot_frf(ax, m, f"{names[0]}:q", f"{el}@{0.3 * m.length(el):.6g}:p", f, out.data["ref"],
              _sel(out.data["ds"], ["liquid", "axial"]))
    ax.set_title("pressure at 0.3 L per unit flow injected at a closed end", fontsize="small")


# ---- 3. Delft Problem A ----------------------------------------------------

def _delft_data(model):
    sec, L = _pipe(model)
    mat, fl = sec.material, model.fluid
    return dict(L=L, Ri=sec.inner_diameter / 2, e=sec.wall_thickness, E=mat.youngs_modulus,
                nu=mat.poisson_ratio, rho_t=mat.density, K=fl.bulk_modulus, rho_f=fl.density)


def _delft_a(case, valve):
    def run(models):
        m = _one(models)
        data = _delft_data(m)
        f_max = 150.0
        ds = _modes(m, f_max)
        f = _sel(ds, ["axial", "liquid"])
        refs = ref.delft_problem_a_frequencies(valve, "thin", f_max, data=data)
        rows = _freq_rows(case, "axial block", f, refs)
        rows += _whole_spectrum_rows(case, m, ds, f_max, refs)
        # forced response: off-resonance points and 1e-4 beside the first 3 peaks
        import pipefsi as pf
        fp = np.sort(np.concatenate([[0.7, 9.0, 47.0, 101.0], refs[:3] * (1 - 1e-4),
                                     refs[:3] * (1 + 1e-4)]))
        L = data["L"]
        if valve == "anchored":
            excite, resp = "A:p", ["B:p", "B:fz", "P@10:uz", "P@10:p"]
        else:
            excite, resp = "B:fz", ["B:uz", "B:p", "P@10:n"]
        H = pf.frequency_response(m, fp, excite, resp)
        err = {r: 0.0 for r in resp}
        href = {r: [] for r in resp}
        for k, fk in enumerate(fp):
            y, c = ref.delft_problem_a_response(fk, valve, excite, [L, L / 2], data=data)
            Af = complex(c["Af"])
            uzL, _, NL, PL = y[L]
            uzM, _, NM, PM = y[L / 2]
            vals = ({"B:p": PL, "B:fz": NL - Af * PL, "P@10:uz": uzM, "P@10:p": PM}
                    if valve == "anchored" else {"B:uz": uzL, "B:p": PL, "P@10:n": NM})
            for r in resp:
                got = complex(H[r].values[k])
                err[r] = max(err[r], abs(got - vals[r]) / abs(vals[r]))
                href[r].append(vals[r])
        for r in resp:
            rows.append(Row(case, f"FRF {r} per unit {excite}: max |H - H_ref|/|H_ref| over "
                            f"{fp.size} frequencies", 0.0, err[r], RTOL_EXACT, "abs",
                            "exact 30-digit forced response; 1e-4 beside a peak amplifies a "
                            "frequency error 1e4 times, still far below 1e-8 for ~1e-15"))
        return Outcome(rows, {"ds": ds, "ref": refs, "excite": excite, "resp": resp[0],
                              "fp": fp, "hp": np.array(href[resp[0]])})
    return run


def _plot_delft(ax, out, models):
    d = out.data
    f = np.linspace(0.2, 150.0, 1500)
    _plot_frf(ax, _one(models), d["excite"], d["resp"], f, d["ref"],
              _sel(d["ds"], ["axial", "liquid"]), points=(d["fp"], d["hp"]))


# ---- 4. FDLL200 -------------------------------------------------------------

def _run_fdll200(models):
    case = "fdll200"
    m = _one(models)
    sec, L = _pipe(m)
    data = dict(L=L, Ro=sec.outer_diameter / 2, Ri=sec.inner_diameter / 2,
                E=sec.material.youngs_modulus, rho_t=sec.material.density,
                rho_f=m.fluid.density, c_f=sec.wave_speed)
    f_max = 1000.0
    ds = _modes(m, f_max)
    f = _sel(ds, ["axial", "liquid"])
    fam = ref.fdll200_families(f_max, data)           # tan^2(wL/c) = r^2, both families
    full = ref.fdll200_frequencies(f_max, data)       # general clamped/open-free/closed solver
    rows = [Row(case, "f1 / Hz (code_aster, 8 digits)", 157.93981, float(f[0]) if f.size else
                math.nan, 1e-7, "rel", "published to 8 digits (half a unit: 3e-8); "
                "code_aster itself tests at 1e-3")]
    rows += _freq_rows(case, "tan^2(kL) = r^2", f, fam)
    rows.append(Row(case, "closed-form families vs general axial FSI equation: max rel. diff",
                    0.0, float(np.max(np.abs(fam / full - 1))) if fam.size == full.size else math.inf,
                    1e-12, "abs", "two independent reference forms agree (30-digit roots)"))
    rows += _whole_spectrum_rows(case, m, ds, f_max, fam)
    return Outcome(rows, {"ds": ds, "ref": fam})


def _plot_fdll200(ax, out, models):
    f = np.linspace(2.0, 1000.0, 1500)
    _plot_frf(ax, _one(models), "B:fz", "B:uz", f, out.data["ref"],
              _sel(out.data["ds"], ["axial", "liquid"]))
    ax.set_title("free end: axial displacement per unit axial force; dashed: "
                 "both families of tan^2 = r^2", fontsize="small")


# ---- 5. torsion --------------------------------------------------------------

def _run_torsion(models):
    case = "torsion_fixed_fixed"
    m = _one(models)
    sec, L = _pipe(m)
    f_max = 3500.0
    ds = _modes(m, f_max)
    refs = ref.torsion_fixed_fixed_frequencies(L, sec.material.shear_modulus, sec.material.density, 3)
    refs = refs[refs <= f_max]
    rows = _freq_rows(case, "torsion", _sel(ds, ["torsion"]), refs)
    # the axial block of a closed, anchored pipe: n c_F / 2L and n c_S / 2L exactly
    mat, Ri = sec.material, sec.inner_diameter / 2
    cF, cS = ref.axial_4eq_wave_speeds(Ri, Ri + sec.thickness, mat.youngs_modulus,
                                       mat.poisson_ratio, mat.density, m.fluid.bulk_modulus,
                                       m.fluid.density, wall=sec.wall)
    n = np.arange(1, 200)
    axial = np.sort(np.r_[n * cF, n * cS] / (2 * L))
    rows += _whole_spectrum_rows(case, m, ds, f_max, axial[axial <= f_max])
    return Outcome(rows, {"ds": ds, "ref": refs})


def _plot_torsion(ax, out, models):
    _plot_shapes(ax, _one(models), out.data["ds"], ["torsion"], 5, "twist rz (normalised)", 3,
                 out.data["ref"])


# ---- 6. beams ------------------------------------------------------------------

_ENDS = {  # model file -> (Euler end conditions, transfer-matrix ends at z=0 and z=L)
    "beam_clamped_clamped.toml": ("clamped-clamped", "clamped", "clamped"),
    "beam_clamped_free.toml": ("clamped-free", "clamped", "free"),
    "beam_pinned_pinned.toml": ("pinned-pinned", "pinned", "pinned"),
}

SLENDER = ("Timoshenko below Euler by the first-order shear + rotary-inertia correction: "
           "1 - fT/fE = eps/2 + O(eps^2); tolerance eps^2 (2.5 x the second-order remainder, "
           "50-5000 x tighter than the drop itself)")


def _drop_rows(case, f_t, f_e, eps):
    rows = []
    for i, (ft, fe, e) in enumerate(zip(f_t, f_e, eps)):
        rows.append(Row(case, f"mode {i + 1}: 1 - f_Timoshenko/f_Euler", float(e / 2),
                        float(1 - ft / fe), float(e ** 2), "abs", SLENDER))
    return rows


def _beam(case, file):
    euler_ends, e0, eL = _ENDS[file]

    def run(models):
        m = models[file]
        sec, L = _pipe(m)
        p = ref.beam_properties(sec, m.fluid)
        bl = ref.euler_beta_L(euler_ends, 3)
        f_e = ref.euler_frequencies(bl, L, p["EI"], p["m"])
        f_max = 1.05 * f_e[2]
        ds = _modes(m, f_max)
        f_t, split = _pairs(_sel(ds))
        exact = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(f, p, L, e0, eL, lib=lib),
                               f_max)
        rows = _freq_rows(case, "exact Timoshenko", f_t, exact)
        rows.append(_pair_row(case, split))
        if euler_ends == "pinned-pinned":
            ss = ref.timoshenko_ss_frequencies(L, 3, p["E"], p["G"], p["kappa"], p["It"], p["At"],
                                               p["m"], p["r"])
            rows += _freq_rows(case, "Timoshenko closed form", f_t, ss, count=False)
        eps = np.array([ref.first_order_drop(b, L, p, e0, eL) for b in bl])
        rows += _drop_rows(case, f_t, f_e, eps)
        return Outcome(rows, {"ds": ds, "ref": exact, "euler": f_e})
    return run


def _plot_bending(ax, out, models):
    m = _one(models)
    ds = out.data["ds"]
    # one mode of each x/y pair
    idx = np.flatnonzero(np.isin(np.asarray(ds["kind"].values).astype(str),
                                 ["bending", "lumped"]))[0::2]
    ds1 = ds.isel(mode=idx)
    _plot_shapes(ax, m, ds1, ["bending", "lumped"], 0 if _dominant(ds1) == 0 else 1,
                 "lateral displacement (normalised)", 3, out.data["ref"])
    if "euler" in out.data:
        ax.set_title("Euler-Bernoulli: " + ", ".join(f"{x:.2f}" for x in out.data["euler"][:3])
                     + " Hz", fontsize="small")


def _dominant(ds):
    """0 if the lateral motion of the first mode is mostly ux, else 1."""
    st = np.abs(np.asarray(ds["node_state"].values[0]))
    return 0 if st[:, 0].sum() >= st[:, 1].sum() else 1


def _run_tip_mass(models):
    case = "tip_mass_cantilever"
    m = _one(models)
    sec, L = _pipe(m)
    p = ref.beam_properties(sec, m.fluid)
    M = m.node("B").mass
    f_e = ref.cantilever_tip_mass_frequencies(L, p["EI"], p["m"], M, 400.0)
    f_max = 1.05 * f_e[2]
    f_e = f_e[f_e <= f_max]
    ds = _modes(m, f_max)
    # the axial tip-mass mode and torsion are far above f_max: every "lumped"
    # mode in band is a bending mode dominated by the mass
    f_t, split = _pairs(_sel(ds))
    exact = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(
        f, p, L, "clamped", "free", tip_mass=M, lib=lib), f_max)
    rows = _freq_rows(case, "exact Timoshenko + tip mass", f_t, exact)
    rows.append(_pair_row(case, split))
    bl = L * np.sqrt(2 * np.pi * f_e * math.sqrt(p["m"] / p["EI"]))
    eps = np.array([ref.first_order_drop(b, L, p, "clamped", "free", tip_mass=M) for b in bl])
    rows += _drop_rows(case, f_t, f_e, eps)
    return Outcome(rows, {"ds": ds, "ref": exact, "euler": f_e})


# ---- 7. code_aster V2.02.153: beam vs shell ------------------------------------

#: rigid-body modes of the shell cases: a free body's 6, and the 2 lateral
#: rotations about the simple support (ux uy uz rz held) of pinned-free
SHELL_RIGID = {"shell_free_free.toml": 6, "shell_pinned_free.toml": 2}

SHELL = {  # file: (label, shell reference [Hz], ends at 0 and L, tolerance)
    "shell_free_free.toml": ("free-free", 598.846, "free", "free", 0.01),
    "shell_pinned_free.toml": ("simply supported-free", 415.756, "pinned", "free", 0.01),
    "shell_pinned_pinned.toml": ("simply supported", 272.118, "pinned", "pinned", 0.01),
    "shell_clamped_pinned.toml": ("clamped-simply supported", 391.746, "clamped", "pinned", 0.03),
    "shell_clamped_clamped.toml": ("clamped-clamped", 559.562, "clamped", "clamped", 0.01),
}


def _run_shell(models):
    case = "code_aster_shell"
    rows, data = [], {}
    for file, (label, f_ref, e0, eL, tol) in SHELL.items():
        m = models[file]
        sec, L = _pipe(m)
        p = ref.beam_properties(sec, m.fluid)
        ds = _modes(m, 1.3 * f_ref)
        f_all = _sel(ds)
        rigid = np.asarray(ds["kind"].values).astype(str) == "rigid"
        rows.append(Row(case, f"{label}: rigid-body modes at 0 Hz, number",
                        float(SHELL_RIGID.get(file, 0)), float(np.count_nonzero(rigid & (f_all == 0))),
                        0.0, "abs", "the free rigid motions of the supports (null space of "
                        "the static stiffness); the elastic modes follow"))
        f_b, split = _pairs(f_all[~rigid])
        exact = ref.scan_roots(lambda f, lib: ref.lateral_characteristic(f, p, L, e0, eL, lib=lib),
                               1.3 * f_ref, n_scan=600, f_lo=5.0)
        rows += _freq_rows(case, f"{label}, exact Timoshenko", f_b, exact)
        f1 = float(f_b[0]) if f_b.size else math.nan
        r = Row(case, f"{label}: f1 beam vs shell / Hz", f_ref, f1, tol, "rel",
                "expected accuracy of beam theory: a Timoshenko beam lands within about 1 % "
                "(3 % for clamped-simply supported) of the shell values of code_aster V2.02.153")
        # a known limitation only within its measured size (+3.26 %, bound 4 %):
        # a larger difference is a failure, whatever its cause
        if label == "clamped-simply supported" and not r.passed and abs(f1 / f_ref - 1) < 0.04:
            r = Row(r.case, r.quantity, r.reference, r.computed, r.tolerance, r.tolerance_type,
                    "KNOWN LIMITATION: beam theory vs shell for this short thin pipe (L/R = 20); "
                    "the beam value is exact Timoshenko (row above), beyond the stated 3 %",
                    status="known limitation")
        rows.append(r)
        data[label] = (f1, f_ref, tol)
    return Outcome(rows, {"shell": data})


def _plot_shell(ax, out, models):
    d = out.data["shell"]
    labels = list(d)
    rel = [100 * (d[k][0] / d[k][1] - 1) for k in labels]
    tol = [100 * d[k][2] for k in labels]
    x = np.arange(len(labels))
    ax.bar(x, rel, color=["tab:orange" if abs(r) > t else "tab:blue" for r, t in zip(rel, tol)])
    ax.errorbar(x, np.zeros_like(x, dtype=float), yerr=tol, fmt="none", ecolor="k", capsize=6,
                label="expected accuracy of beam theory")
    for xi, r in zip(x, rel):
        ax.text(xi, r, f"{r:+.2f} %", ha="center", va="bottom" if r >= 0 else "top", fontsize=8)
    ax.set_xticks(x, labels, rotation=15, fontsize=8)
    ax.set_ylabel("Timoshenko beam vs shell [%]")
    ax.axhline(0, color="0.5", lw=0.6)
    ax.legend(fontsize="x-small")


# ---- 8. accumulator, networks, orifice ---------------------------------------------

def _run_accumulator(models):
    case = "accumulator_column"
    m = _one(models)
    sec, L = _pipe(m)
    acc = m.node("B").accumulator
    n = acc.polytropic_index
    Vg = acc.precharge_volume * (acc.precharge_pressure / acc.mean_pressure) ** (1 / n)
    C = Vg / (n * acc.mean_pressure)                    # docs/theory.md#point-components, own arithmetic
    Af = math.pi * (sec.inner_diameter / 2) ** 2
    f_max = 1000.0
    ds = _modes(m, f_max)
    refs = ref.accumulator_on_column_frequencies(L, sec.wave_speed, m.fluid.density, Af, C, f_max)
    rows = _freq_rows(case, "liquid", _sel(ds), refs)
    return Outcome(rows, {"ds": ds, "ref": refs, "kinds": None})


def _plot_accumulator(ax, out, models):
    _plot_shapes(ax, _one(models), out.data["ds"], ["liquid", "lumped"], 12,
                 "pressure (normalised)", 4, out.data["ref"])
    ax.set_title("reservoir at 0, accumulator at 3 m", fontsize="small")


def _network(case, f_max, excite, respond):
    def run(models):
        m = _one(models)
        fl = m.fluid
        # the junction: the node with more than one element end
        junction = [nd.name for nd in m.nodes if len(m.ends(nd.name)) > 1]
        branches = []
        for el in m.elements:
            sec = el.section
            far = el.end if el.start in junction else el.start
            branches.append(dict(length=m.length(el.name),
                                 area=math.pi * (sec.inner_diameter / 2) ** 2,
                                 end=m.node(far).fluid, c=sec.wave_speed))
        ds = _modes(m, f_max)
        f_ref, mult = ref.branched_network_frequencies(branches, fl.density, branches[0]["c"],
                                                       f_max, return_multiplicity=True)
        rows = _freq_rows(case, "liquid", _sel(ds), np.repeat(f_ref, mult))
        got = np.asarray(ds["multiplet"].values)
        _, first, counts = np.unique(got, return_index=True, return_counts=True)
        counts = counts[np.argsort(first)]
        for fr, k in zip(f_ref, mult):
            if k > 1:
                j = int(np.argmin(np.abs(_sel(ds)[np.sort(first)] - fr))) if counts.size else -1
                rows.append(Row(case, f"multiplicity of the root at {fr:.2f} Hz", float(k),
                                float(counts[j]) if j >= 0 else math.nan, 0.0, "abs",
                                "P = 0 at the junction: m branches sharing a pole give m - 1 modes"))
        return Outcome(rows, {"ds": ds, "ref": np.repeat(f_ref, mult), "excite": excite,
                              "respond": respond, "f_max": f_max})
    return run


def _plot_network(ax, out, models):
    d = out.data
    f = np.linspace(d["f_max"] / 600, d["f_max"], 1500)
    _plot_frf(ax, _one(models), d["excite"], d["respond"], f, np.unique(np.round(d["ref"], 9)),
              _sel(d["ds"]))
    ax.set_title("modes with P = 0 at the junction (hidden by the admittance sum) are not "
                 "excited from this end", fontsize="small")


ORIFICE_MAX_ZETA = 0.3      # natural_frequencies searches damping ratios up to this


def _orifice(case):
    def run(models):
        m = _one(models)
        p1, p2 = m.element("P1"), m.element("P2")
        orf = m.element("V")
        sec = p1.section
        Af = math.pi * (sec.inner_diameter / 2) ** 2
        ends = (m.node(p1.start).fluid, m.node(p2.end).fluid)
        f_max = 1000.0
        ds = _modes(m, f_max, max_damping_ratio=ORIFICE_MAX_ZETA)
        r = ref.orifice_between_columns_frequencies(
            m.length("P1"), m.length("P2"), Af, sec.wave_speed, m.fluid.density,
            orf.linear_resistance(m.fluid), f_max, L_o=orf.inertance, ends=ends)
        r = r[r.imag / np.abs(r) < ORIFICE_MAX_ZETA]  # the searched region
        w = np.asarray(ds["omega"].values) / (2 * np.pi)
        rows = [Row(case, "complex modes: number", float(r.size), float(w.size), 0.0, "abs", COUNT)]
        for i in range(min(r.size, w.size)):
            rows.append(Row(case, f"mode {i + 1}: f / Hz", float(r[i].real), float(w[i].real),
                            RTOL_EXACT, "rel", EXACT))
            rows.append(Row(case, f"mode {i + 1}: damping ratio", float(r[i].imag / abs(r[i])),
                            float(ds["damping_ratio"].values[i]), 1e-8, "abs",
                            "complex omega to 1e-8 relative gives the ratio to ~1e-8"))
        return Outcome(rows, {"ds": ds, "ref": r.real, "f_max": f_max})
    return run


def _plot_orifice(ax, out, models):
    f = np.linspace(2.0, out.data["f_max"], 1500)
    _plot_frf(ax, _one(models), "A:q", "P2@0.4:p", f, out.data["ref"], _sel(out.data["ds"]))
    ax.set_title("damped by the orifice: peaks at the real parts of the complex frequencies",
                 fontsize="small")


# ---- 9. the seed's Systems 1 and 2 (validation) -------------------------------------

def _seed(case):
    table = SEED_TABLES[case]

    def run(models):
        m = _one(models)
        f_max = 310.0
        # modes damped beyond 0.2 would show no peak to compare with (the
        # computed ones are below 0.06; the default 0.5 finds the same modes
        # at twice the cost)
        ds = _modes(m, f_max, max_damping_ratio=0.2)
        f = np.unique(np.round(_sel(ds), 6))          # distinct frequencies
        # how weak is a nearest-mode check? the share of the band that lies
        # within SEED_TOL of some computed frequency
        grid = np.linspace(20.0, 300.0, 2801)
        cover = float(np.mean(np.min(np.abs(f[None, :] - grid[:, None]) / grid[:, None], axis=1)
                              <= SEED_TOL))
        note = SEED_NOTE.format(coverage=f"{100 * cover:.0f}")
        rows = []
        for what in ("measured", "simulated"):
            for fm in table[what]:
                j = int(np.argmin(np.abs(f - fm)))
                # measured values gate the run (the validation proper); the
                # seed's simulated values come from its own model of the real,
                # unknown geometry: shown with their verdict, not gating
                rows.append(Row(case, f"{what} ({table['table']}) {fm:g} Hz: nearest mode / Hz",
                                float(fm), float(f[j]), SEED_TOL, "rel",
                                note if what == "measured" else
                                "seed's SIMULATED value (its model of the real geometry) vs "
                                "pipefsi with an assumed geometry: informative, not gating; "
                                + note.split(": ", 1)[1],
                                status="check" if what == "measured" else "info"))
        n_pairs = int(np.sum(np.bincount(np.asarray(ds["multiplet"].values).astype(int)) == 2))
        rows.append(Row(case, "distinct natural frequencies up to 300 Hz (seed simulated: "
                        f"{len(table['simulated'])})", float(len(table["simulated"])),
                        float(np.sum(f <= 300.0)), 0.0, "abs",
                        "KNOWN LIMITATION of the assumed geometry: the model has more modes in "
                        "the band than the seed lists (the seed does not say which it lists); "
                        f"{n_pairs} of them are double (x/y pairs of a symmetric line); "
                        "reported, not tested", status="known limitation"))
        worst = max((abs(r.error) for r in rows if r.quantity.startswith("measured")), default=0)
        return Outcome(rows, {"ds": ds, "table": table},
                       summary={"coverage": cover, "worst_measured": worst,
                                "n_modes": int(_sel(ds).size), "n_distinct": int(f.size)})
    return run


def _plot_seed(ax, out, models):
    m = _one(models)
    d = out.data
    f = np.linspace(1.0, 310.0, 1200)
    # C2 is on the steel line after the hose, along x in both systems
    _plot_frf(ax, m, "C2:fx", "ACC:p", f, (), (), normalise=True, color="tab:blue",
              label="ACC:p per unit C2:fx (axial, liquid)")
    _plot_frf(ax, m, "C2:fz", "H1:uz", f, (), _sel(d["ds"]), normalise=True,
              color="tab:purple", label="H1:uz per unit C2:fz (bending)")
    for i, fm in enumerate(d["table"]["measured"]):
        ax.axvline(fm, color="k", ls="--", lw=0.8, label="seed: measured" if i == 0 else None)
    for i, fs in enumerate(d["table"]["simulated"]):
        ax.axvline(fs, color="tab:green", ls=":", lw=1.2, label="seed: simulated" if i == 0 else None)
    ax.legend(fontsize="x-small", loc="lower left", ncol=2)
    ax.set_title("pipefsi FRFs (assumed geometry, damped) with the seed's frequencies marked",
                 fontsize="small")


# ---------------------------------------------------------------------------
# the catalogue
# ---------------------------------------------------------------------------

_RIGID = ("Rigid pipe modelled exactly: Poisson ratio 0 and a given wave speed decouple the "
          "liquid from the wall, every node where a junction force acts is held.")

CASES: tuple[Case, ...] = (
    Case("liquid_column_cc", "Liquid column, closed-closed: f_n = n c/(2L)", "verification",
         "Liquid column closed form (docs/theory.md, Closed-form limits)", ("liquid_column_closed_closed.toml",),
         _liquid_column("liquid_column_cc", ("closed", "closed"), None, 1400.0),
         _plot_pressure_shapes, True, _RIGID),
    Case("liquid_column_oc", "Liquid column, open-closed: f_n = (2n-1) c/(4L)", "verification",
         "Liquid column closed form (docs/theory.md, Closed-form limits)", ("liquid_column_open_closed.toml",),
         _liquid_column("liquid_column_oc", ("open", "closed"), None, 1400.0),
         _plot_pressure_shapes, True, _RIGID),
    Case("liquid_column_steel", "Liquid column in a steel pipe, caps held axially",
         "verification", "Liquid column closed form, rigid or nu = 0 pipe (docs/theory.md, Closed-form limits)",
         ("liquid_column_steel_wall.toml",),
         _liquid_column("liquid_column_steel", ("closed", "closed"), ("liquid",), 1300.0),
         _plot_pressure_shapes, True,
         "With nu = 0 and both caps held (fixed = \"all\") the liquid modes are exactly "
         "n c/(2L); the wall's bending, axial and torsion modes lie in between. With free "
         "caps the junction force would move the wall (that is FDLL200)."),
    Case("seed_pipe_wave_speeds", "Skalak/Tijsseling wave speeds of the seed's pipe",
         "verification", "Skalak (1956); Tijsseling (1996): thin-wall closed form, 1213.10 and 5156.06 m/s for the seed's pipe",
         ("seed_pipe_wave_speeds.toml",),
         _wave_speeds("seed_pipe_wave_speeds", _skalak,
                      [("c_F", 1213.10, 2, "F"), ("c_S", 5156.06, 2, "S")]),
         _plot_speed_frf, True,
         "Both ends closed and anchored: the axial-block frequencies are exactly n cF/(2L) and "
         "n cS/(2L), thin-wall coefficients as in Skalak's formula. The quoted speeds need "
         "E = 207 GPa (the seed's steel); with 200 GPa they would be 1211.28 and 5068.83 m/s."),
    Case("delft_wave_speeds", "Delft Problem A pipe: coupled wave speeds 1024.7, 5280.5 m/s",
         "verification", "Tijsseling (1996, 2003), Delft Hydraulics Problem A [LIT]; four-equation axial model (docs/theory.md, Field equations)",
         ("delft_wave_speeds.toml",),
         _wave_speeds("delft_wave_speeds", _four_equation_thin,
                      [("c_F", 1024.7, 1, "F"), ("c_S", 5280.5, 1, "S")], f_max=140.0),
         _plot_speed_frf, True,
         "Both ends closed and anchored: frequencies n cF/(2L) and n cS/(2L)."),
    Case("delft_korteweg", "Delft pipe without Poisson coupling: Korteweg 1025.7 m/s",
         "verification", "Tijsseling (1996), Delft Hydraulics Problem A: classical Korteweg (1878) speed", ("delft_korteweg.toml",),
         _wave_speeds("delft_korteweg", _korteweg, [("Korteweg c", 1025.7, 1, "F")],
                      f_max=140.0),
         _plot_speed_frf, True,
         "nu = 0: the liquid is decoupled from the wall, c = 1/sqrt(rho_f (1/K + 2R/(E e)))."),
    Case("delft_a_anchored", "Delft Problem A, valve anchored: frequencies and FRF",
         "verification", "Tijsseling (1996, 2003), Delft Hydraulics Problem A; docs/theory.md, Field equations",
         ("delft_a_anchored.toml",), _delft_a("delft_a_anchored", "anchored"), _plot_delft, True,
         "Reservoir - 20 m pipe - closed anchored valve. Reference: the exact axial 4-equation "
         "block (thin wall) exponentiated at 30 digits; response to a unit reservoir pressure."),
    Case("delft_a_free", "Delft Problem A, valve free axially: frequencies and FRF",
         "verification", "Tijsseling (1996, 2003), Delft Hydraulics Problem A; docs/theory.md, Field equations",
         ("delft_a_free.toml",), _delft_a("delft_a_free", "free"), _plot_delft, True,
         "As above with the valve free to move axially (junction coupling at the valve); "
         "response to a unit axial force on the valve."),
    Case("fdll200", "code_aster FDLL200: clamped/free liquid-filled pipe, axial FSI",
         "verification", "code_aster validation manual, test FDLL200",
         ("fdll200.toml",), _run_fdll200, _plot_fdll200, True,
         "The characteristic equation is tan^2(wL/c) = r^2 with two families "
         "kL = atan r + n pi and pi - atan r + n pi (tan = r alone gives only the "
         "first). First frequency 157.93981 Hz."),
    Case("torsion_fixed_fixed", "Torsion, fixed-fixed: f_n = (n/2L) sqrt(G/rho)", "verification",
         "Torsion closed form (docs/theory.md, Closed-form limits)", ("torsion_fixed_fixed.toml",), _run_torsion, _plot_torsion, True,
         "G given explicitly (70 GPa, not E/(2(1+nu))), so the check also shows which modulus "
         "is used."),
    Case("beam_pinned_pinned", "Beam, pinned-pinned: Timoshenko closed form, Euler limit",
         "verification", "Timoshenko closed form (docs/theory.md, Closed-form limits); Thomson (1993), App. D",
         ("beam_pinned_pinned.toml",), _beam("beam_pinned_pinned", "beam_pinned_pinned.toml"),
         _plot_bending, True),
    Case("beam_clamped_clamped", "Beam, clamped-clamped: exact Timoshenko, Euler limit",
         "verification", "Thomson (1993), App. D; Timoshenko field equations (docs/theory.md)",
         ("beam_clamped_clamped.toml",),
         _beam("beam_clamped_clamped", "beam_clamped_clamped.toml"), _plot_bending, True),
    Case("beam_clamped_free", "Beam, clamped-free: exact Timoshenko, Euler limit",
         "verification", "Thomson (1993), App. D; Timoshenko field equations (docs/theory.md)",
         ("beam_clamped_free.toml",), _beam("beam_clamped_free", "beam_clamped_free.toml"),
         _plot_bending, True),
    Case("tip_mass_cantilever", "Cantilever with a tip mass (M = 1.5 m L)", "verification",
         "Mass on the end of a cantilever (docs/theory.md, Closed-form limits); Blevins (1979), Tab. 8-8",
         ("tip_mass_cantilever.toml",), _run_tip_mass, _plot_bending, True),
    Case("code_aster_shell", "Empty thin pipe: Timoshenko beam vs shell theory", "verification",
         "code_aster validation manual, V2.02.153", tuple(SHELL),
         _run_shell, _plot_shell, True,
         "Five end conditions. The 415.756 Hz column is simply supported-free in the "
         "source, not clamped-free (a clamped-free beam of this pipe is near 98.5 Hz). "
         "Clamped-simply supported differs by +3.26 %, beyond the stated 3 %: beam theory "
         "limit, reported as a known limitation."),
    Case("accumulator_column", "Helmholtz accumulator on a rigid column", "verification",
         "Helmholtz accumulator closed form (docs/theory.md, Closed-form limits and Point components)", ("accumulator_column.toml",),
         _run_accumulator, _plot_accumulator, True,
         "cos kL - (w C rho c/Af) sin kL = 0 with C from the gas law. " + _RIGID),
    Case("tee_network", "Tee of rigid lines: sum of branch admittances = 0", "verification",
         "Wylie & Streeter (1993): branch admittances; node rule (docs/theory.md, Point components)", ("tee_network.toml",),
         _network("tee_network", 1200.0, "C:p", "A:p"), _plot_network, True,
         "Includes the modes with P = 0 at the junction that the admittance sum hides. " + _RIGID),
    Case("cross_network", "Cross of rigid lines with triple roots", "verification",
         "Wylie & Streeter (1993): branch admittances (docs/theory.md, Closed-form limits)", ("cross_network.toml",),
         _network("cross_network", 1500.0, "D:p", "A:p"), _plot_network, True,
         "Four branches share poles: triple roots at 333.33 and 1000 Hz. " + _RIGID),
    Case("area_change", "Area change in a closed-closed rigid line", "verification",
         "Wylie & Streeter (1993): branch admittances; node rule (docs/theory.md, Point components)", ("area_change.toml",),
         _network("area_change", 1500.0, "A:q", "B:p"), _plot_network, True, _RIGID),
    Case("orifice_cc", "Orifice between two closed columns (complex modes)", "verification",
         "Orifice relation (docs/theory.md, Point components), 1-D impedances derived in pipefsi.verify.references", ("orifice_closed_closed.toml",), _orifice("orifice_cc"),
         _plot_orifice, True, _RIGID),
    Case("orifice_co", "Orifice with inertance, closed-open columns (complex modes)",
         "verification", "Orifice relation (docs/theory.md, Point components), 1-D impedances derived in pipefsi.verify.references", ("orifice_closed_open.toml",),
         _orifice("orifice_co"), _plot_orifice, True, _RIGID),
    Case("seed_system1", "Seed System 1 vs its Table 2 (assumed geometry)", "validation",
         "Zhao, Zhang & Ji (2016), Tables 1-2", ("seed_system1.toml",),
         _seed("seed_system1"), _plot_seed, False,
         "Straight line, hose, accumulator. The rig's lengths, supports and neck are not in "
         "the paper: the model assumes them (comment in the file)."),
    Case("seed_system2", "Seed System 2 (L-shaped) vs its Table 3 (assumed geometry)",
         "validation", "Zhao, Zhang & Ji (2016), Tables 1 and 3",
         ("seed_system2.toml",), _seed("seed_system2"), _plot_seed, False,
         "L-shaped line with hose and accumulator, geometry assumed (comment in the file)."),
)

# bends (pipefsi.verify.bends; models built in Python from the module's data)


def _bend_case(fn_name: str):
    def run(models):
        from . import bends
        return getattr(bends, fn_name)()
    return run


def _bend_plot(fn_name: str):
    def plot(ax, out, models):
        from . import bends
        return getattr(bends, fn_name)(ax, out, models)
    return plot


_BEND_SRC = "docs/bends.md; Love, Mathematical Theory of Elasticity, sec. 293-294 (rings)"
CASES = CASES + (
    Case("bend_straight_limit", "Bend: R -> inf at a fixed arc length tends to the straight pipe",
         "verification", _BEND_SRC, (), _bend_case("straight_limit_rows"), _bend_plot("plot_straight_limit"), False,
         "Clamped-free 2 m bend, R = 100, 1000, 10000 L: frequencies and an FRF against the "
         "straight pipe; the difference is O((L/R)^2)."),
    Case("bend_polyline_limit", "Bend: N straight pipes with sharp elbows converge (k = 1)",
         "verification", _BEND_SRC, (), _bend_case("polyline_rows"), _bend_plot("plot_polyline"), False,
         "Clamped-free quarter bend R = 1 m against N = 8..128 chords with junction coupling "
         "at every kink; observed order 2."),
    Case("bend_closed_ring", "Free closed ring of 8 bends: harmonic exact, thin-ring closed forms",
         "verification", _BEND_SRC, (), _bend_case("ring_rows"), _bend_plot("plot_ring"), False,
         "Every mode below 500 Hz against the harmonic solutions of the same equations "
         "(exact), the thin-ring closed forms within the slenderness correction (and exactly "
         "in the slender limit of the same equations), and the acoustic ring modes "
         "n c/(2 pi R), which hold only approximately in a free ring (info)."),
    Case("bend_flexibility", "Bend flexibility factor: B31.3 worked example, static rotations",
         "verification", "ASME B31.3-2006 App. D, Table D300 and Note 5 (worked SI example of "
         "an NPS 28 elbow); Castigliano", (), _bend_case("flexibility_rows"), _bend_plot("plot_flexibility"), True,
         "h, k, k_p against the printed example; end rotations of a clamped quarter bend "
         "under in- and out-of-plane end moments against k M L/EI and R pi/4 (1/GJ + k/EI)."),
    Case("bend_energy", "Bend: power balance and FRF reciprocity", "verification",
         "docs/bends.md (Hamiltonian field equations)", (), _bend_case("energy_rows"), _bend_plot("plot_energy"), True,
         "L-line with a flexible bend and a dashpot: input power equals the dashpot's "
         "dissipation; H(B:fy->D:ux) = H(D:fx->B:uy)."),
)


# mean flow (pipefsi.verify.flow; models built in Python from the module's data)


def _flow_case(fn_name: str):
    def run(models):
        from . import flow
        return getattr(flow, fn_name)()
    return run


def _flow_plot(fn_name: str):
    def plot(ax, out, models):
        from . import flow
        return getattr(flow, fn_name)(ax, out, models)
    return plot


_FLOW_SRC = ("docs/flow.md; Païdoussis, Fluid-Structure Interactions: Slender Structures and "
             "Axial Flow, vol. 1 (1998), ch. 3; Munjal, Acoustics of Ducts and "
             "Mufflers, 2nd ed. (2014), sec. 2.2")
CASES = CASES + (
    Case("flow_divergence", "Pipe with flow: divergence at u = pi (pinned) and 2 pi (clamped)",
         "verification", _FLOW_SRC, (), _flow_case("divergence_rows"), _flow_plot("plot_divergence"), True,
         "Slender 20 m water-filled steel line: the critical u = V L sqrt(rho_f Af/EI) at which "
         "the static (omega = 0) Wittrick-Williams count first rises, by bisection, against "
         "the Euler-Bernoulli values pi and 2 pi; the count above them (2: both planes)."),
    Case("flow_frequencies", "Pipe with flow: the fall of f1 with u; Galerkin; zero damping",
         "verification", _FLOW_SRC, (), _flow_case("frequency_rows"), _flow_plot("plot_frequencies"), True,
         "f1 at u = 0.3, 0.6, 0.9 u_c (pinned and clamped ends) against the exact "
         "Euler-Bernoulli characteristic equation of the gyroscopic pipe (mpmath), within the "
         "shear and rotary-inertia shift; f1, f2 of the pinned line at u = pi/2 against a "
         "120-mode Galerkin solution; damping ratio 0 (conservative gyroscopic system)."),
    Case("flow_cantilever", "Cantilevered pipe discharging fluid: flutter of mode 2",
         "verification", _FLOW_SRC + "; Gregory & Païdoussis, Proc. R. Soc. A 293 (1966)", (),
         _flow_case("cantilever_rows"), _flow_plot("plot_cantilever"), True,
         "Clamped inlet, free outlet (the jet takes its momentum flux away): the complex mode-2 "
         "eigenvalue at 0.95 and 1.05 times the critical u (found on the exact Euler-Bernoulli "
         "characteristic equation, mpmath) against that equation, and the flutter reported "
         "above it only."),
    Case("flow_pressurisation", "Pressurised and tensioned pipe: divergence, beam frequencies",
         "verification", _FLOW_SRC + " (eqs. 3.37-3.38)", (), _flow_case("pressurisation_rows"),
         _flow_plot("plot_pressurisation"), True,
         "Pinned-pinned 20 m line with a static mean pressure (axially restrained or sliding) "
         "and wall tension: the critical u against u_c^2 = pi^2 - Pi (1 - 2 nu delta) + Gamma; "
         "the beam under tension and compression against (n pi/L)^2 sqrt(EI/m) sqrt(1 + T L^2/"
         "(n^2 pi^2 EI)); Euler buckling at pi^2 EI/L^2; f1 with flow and pressure against the "
         "exact Euler-Bernoulli characteristic equation."),
    Case("flow_convection", "Liquid column with flow: f_n = n c (1 - M^2) / (2 L)",
         "verification", _FLOW_SRC, (), _flow_case("convection_rows"), _flow_plot("plot_convection"), True,
         "Closed-closed column in a rigid wall at V = 30 m/s: the convected acoustic modes."),
    Case("flow_bend", "Bend with flow: the limit of straight pipes; no divergence when clamped",
         "verification", "docs/flow.md#bends; Païdoussis, Fluid-Structure Interactions: Slender "
         "Structures and Axial Flow, vol. 1 (1998), sec. 6.4; Misra, Païdoussis & Van, "
         "J. Fluids Struct. 2 (1988)", (), _flow_case("bend_rows"), _flow_plot("plot_bend"), True,
         "Clamped quarter bend (R = 2 m) at V = 20 m/s: in-plane responses at its middle to a "
         "force there against the Richardson limit of polygons of 32-128 straight pipes with "
         "flow, each with the effective tension rho_f Af V^2 of the bend's membrane steady "
         "state (walls with Poisson ratio 0 and 0.3); the clamped-clamped semicircle does not "
         "diverge up to u = 3 pi, where the straight line of its length has."),
)


SEED_STUDIES = "seed_studies"


def _seed_studies_case() -> Case | None:
    """The seed's parametric studies (module ``pipefsi.verify.seed_studies``,
    if present) as one case of the catalogue; None if the module is absent."""
    import importlib
    import importlib.util
    if importlib.util.find_spec(f"{__package__}.seed_studies") is None:
        return None

    def run(models):
        mod = importlib.import_module(f"{__package__}.seed_studies")
        return Outcome(list(mod.rows()))

    def section(img_dir):
        mod = importlib.import_module(f"{__package__}.seed_studies")
        img_dir.mkdir(parents=True, exist_ok=True)
        return mod.report_section(img_dir)
    return Case(SEED_STUDIES, "The seed's parametric studies (Tables 4-5, Figures 8-14)",
                "validation", "Zhao, Zhang & Ji (2016), sec. 5: Tables 4-5 and Figures 8-14", (), run, None, False,
                "Trends of the seed's parameter studies with the assumed System 1 model "
                "(pipefsi.verify.seed_studies).", section)


def all_cases() -> list[Case]:
    """The catalogue, with the seed-studies case at the end when available."""
    extra = _seed_studies_case()
    return list(CASES) + ([extra] if extra is not None else [])


def get_cases(names: Sequence[str] | None = None, *, everything: bool = False) -> list[Case]:
    """Cases by name (in catalogue order), or the fast subset, or all.

    Raises
    ------
    KeyError
        For an unknown name (the message lists the known ones).
    """
    cases = all_cases()
    if names:
        known = {c.name: c for c in cases}
        bad = [n for n in names if n not in known]
        if bad:
            raise KeyError(f"unknown case(s) {', '.join(bad)}; known: {', '.join(known)}")
        return [c for c in cases if c.name in set(names)]
    return [c for c in cases if everything or c.fast]

# causal viscoelastic walls (pipefsi.verify.viscoelastic; models built in Python)


def _visco_case(fn_name: str):
    def run(models):
        from . import viscoelastic
        return getattr(viscoelastic, fn_name)()
    return run


def _visco_plot(fn_name: str):
    def plot(ax, out, models):
        from . import viscoelastic
        return getattr(viscoelastic, fn_name)(ax, out, models)
    return plot


_VISCO_SRC = ("docs/viscoelastic.md; Covas et al. (2005), J. Hydraul. Res. 43(1) (creep "
              "water hammer); Tschoegl (1989) (Kramers-Kronig)")
CASES = CASES + (
    Case("viscoelastic_elastic_limit", "Causal wall models with zero strength = elastic wall",
         "verification", _VISCO_SRC, (), _visco_case("elastic_limit_rows"),
         _visco_plot("plot_elastic_limit"), True,
         "Kelvin-Voigt, Prony and fractional Zener walls with zero relaxation strength: FRF "
         "and natural frequencies of a PE line equal those of the elastic wall exactly."),
    Case("viscoelastic_kramers_kronig", "Causal wall models: Kramers-Kronig consistency",
         "verification", _VISCO_SRC, (), _visco_case("kramers_kronig_rows"),
         _visco_plot("plot_kramers_kronig"), True,
         "Storage modulus of each model against the numerical Hilbert transform of its loss "
         "modulus, 1 Hz to 3 kHz."),
    Case("viscoelastic_column", "Liquid column in an anchored viscoelastic pipe: complex modes",
         "verification", _VISCO_SRC, (), _visco_case("column_rows"),
         _visco_plot("plot_column"), True,
         "Closed-closed 1 m PE line, nu = 0, ends held: damped liquid modes against the roots "
         "of omega L / c(omega) = n pi with c from the wall's E(j omega)."),
    Case("viscoelastic_water_hammer", "Water hammer in a creeping PE pipe vs MOC",
         "verification", _VISCO_SRC, (), _visco_case("water_hammer_rows"),
         _visco_plot("plot_water_hammer"),
         True, "Reservoir - 20 m PE pipe (two Kelvin-Voigt elements) - valve closed at t = 0: "
         "valve pressure against an independent method of characteristics with the creep "
         "convolution (Covas et al. 2005)."),
)

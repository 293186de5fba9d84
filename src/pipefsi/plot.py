"""Figures from results (matplotlib; functions return Figures, never show them)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["frf", "modes_chart", "mode_shape", "layout", "save"]

_KIND_COLORS = {"bending": "tab:blue", "liquid": "tab:red", "axial": "tab:green",
                "torsion": "tab:purple", "lumped": "tab:orange", "unknown": "0.5"}


def _plt():
    import matplotlib
    if matplotlib.get_backend().lower() not in ("agg", "pdf", "svg") and not _interactive():
        matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _interactive() -> bool:
    import sys
    return hasattr(sys, "ps1")


def frf(H, *, names=None, modes=None):
    """Magnitude (dB re 1 unit) and phase of frequency responses.

    Parameters
    ----------
    H : xarray.Dataset
        From :func:`pipefsi.frequency_response`.
    names : list of str, optional
        Responses to draw (default all).
    modes : xarray.Dataset, optional
        Natural frequencies to mark.
    """
    plt = _plt()
    names = list(H.data_vars) if names is None else list(names)
    fig, (ax_m, ax_p) = plt.subplots(2, 1, figsize=(8, 6), sharex=True,
                                     gridspec_kw={"height_ratios": [2, 1]})
    f = H.frequency.values
    for n in names:
        h = H[n].values
        ax_m.plot(f, 20 * np.log10(np.maximum(np.abs(h), 1e-300)), label=f"{n} [{H[n].attrs['units']}]")
        ax_p.plot(f, np.degrees(np.angle(h)), label=n)
    if modes is not None:
        for fn, k in zip(modes.frequency.values, modes.kind.values):
            ax_m.axvline(fn, color=_KIND_COLORS.get(str(k), "0.5"), lw=0.7, alpha=0.5, zorder=0)
    ax_m.set_ylabel("magnitude [dB re 1 unit]")
    ax_p.set_ylabel("phase [deg]")
    ax_p.set_xlabel("frequency [Hz]")
    ax_m.legend(fontsize="small")
    ax_m.set_title(f"response per unit {H.attrs.get('excite', 'excitation')}")
    fig.tight_layout()
    return fig


def modes_chart(modes):
    """Natural frequencies as a table-like chart: one stem per mode, coloured by kind.

    Parameters
    ----------
    modes : xarray.Dataset
        Result of :func:`~pipefsi.natural_frequencies`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 3.5))
    f = modes.frequency.values
    kinds = [str(k) for k in modes.kind.values]
    for i, (fi, k) in enumerate(zip(f, kinds)):
        ax.vlines(fi, 0, 1, color=_KIND_COLORS.get(k, "0.5"), lw=2)
        ax.text(fi, 1.02, f"{i + 1}", ha="center", va="bottom", fontsize=7, rotation=90)
    for k in sorted(set(kinds)):
        ax.plot([], [], color=_KIND_COLORS.get(k, "0.5"), lw=2, label=k)
    ax.set_ylim(0, 1.25)
    ax.set_yticks([])
    ax.set_xlabel("natural frequency [Hz]")
    ax.legend(loc="upper left", fontsize="small", ncol=5)
    ax.set_title(f"{modes.sizes['mode']} modes (mode number above each line)")
    fig.tight_layout()
    return fig


def mode_shape(shapes, mode: int = 0):
    """Pressure and lateral force (magnitude of F perpendicular to the line) against distance
    along the line, as in the seed's Figures 6-7.

    Parameters
    ----------
    shapes : xarray.Dataset
        From :func:`pipefsi.mode_shapes`.
    mode : int
        Position of the mode in ``shapes`` (0-based).
    """
    plt = _plt()
    st = shapes.state.values[mode]
    xyz = np.stack([shapes.x.values, shapes.y.values, shapes.z.values], axis=1)
    # distance along the path of stations (elements in model order)
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xyz, axis=0), axis=1))])
    el = shapes.element.values
    F = st[:, 6:9]
    # lateral = component of the force perpendicular to the local direction of the line
    d = np.gradient(xyz, axis=0)
    nrm = np.linalg.norm(d, axis=1, keepdims=True)
    e = np.divide(d, nrm, out=np.zeros_like(d), where=nrm > 0)
    lat = F - (np.sum(F * e, axis=1, keepdims=True)) * e
    fig, (a, b) = plt.subplots(2, 1, figsize=(8, 5.5), sharex=True)
    for name in dict.fromkeys(el):
        m = el == name
        a.plot(s[m], np.real(st[m, 12]), color="tab:red")
        b.plot(s[m], np.linalg.norm(lat[m], axis=1), color="tab:blue")
    # rounding noise of an exactly zero lateral force must not fill the axis
    ref = max(np.abs(lat).max(), 1e-3 * np.abs(F).max(), 1e-300)
    b.set_ylim(0.0, 1.1 * ref)
    a.set_ylabel("pressure [Pa]")
    b.set_ylabel("|lateral force| [N]")
    b.set_xlabel("distance along the line [m]")
    a.set_title(f"mode {int(shapes.mode.values[mode])} at {shapes.frequency.values[mode]:.2f} Hz "
                "(unit modal kinetic energy at 1 rad/s)")
    fig.tight_layout()
    return fig


def layout(model, shapes=None, mode: int = 0, scale: float | None = None):
    """3-D layout of the model; with ``shapes``, the deformed shape of one mode.

    Parameters
    ----------
    model : Model
    shapes : xarray.Dataset, optional
        Result of :func:`~pipefsi.mode_shapes`.
    mode : int
        Index of the mode to draw (0-based, into ``shapes``).
    scale : float, optional
        Displacement scale (default: 15 % of the model's size for the largest).

    Returns
    -------
    matplotlib.figure.Figure
    """
    plt = _plt()
    fig = plt.figure(figsize=(7, 6))
    ax = fig.add_subplot(projection="3d")
    for el in model.elements:
        p0, p1 = model.position(el.start), model.position(el.end)
        ax.plot(*np.stack([p0, p1]).T, color="0.6" if el.element_type == "pipe" else "tab:brown",
                lw=3 if el.element_type == "hose" else 1.5)
    for nd in model.nodes:
        ax.text(*nd.position, nd.name, fontsize=7)
    if shapes is not None:
        st = shapes.state.values[mode]
        u = np.real(st[:, 0:3])
        xyz = np.stack([shapes.x.values, shapes.y.values, shapes.z.values], axis=1)
        span = np.ptp(xyz, axis=0).max() or 1.0
        k = scale if scale is not None else 0.15 * span / max(np.abs(u).max(), 1e-300)
        for name in dict.fromkeys(shapes.element.values):
            m = shapes.element.values == name
            ax.plot(*(xyz[m] + k * u[m]).T, color="tab:blue")
        ax.set_title(f"mode {int(shapes.mode.values[mode])}: {shapes.frequency.values[mode]:.2f} Hz")
    pts = np.array([nd.position for nd in model.nodes])
    mid = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
    half = 0.6 * max(np.ptp(pts, axis=0).max(), 1e-9)
    ax.set_xlim(mid[0] - half, mid[0] + half)   # equal scales: a straight line looks straight
    ax.set_ylim(mid[1] - half, mid[1] + half)
    ax.set_zlim(mid[2] - half, mid[2] + half)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    return fig


def save(fig, path: str | Path) -> Path:
    """Save and close a figure.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
    path : str or Path
        ``.png``, ``.pdf`` or ``.svg``.

    Returns
    -------
    Path
    """
    plt = _plt()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return Path(path)

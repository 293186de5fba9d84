"""The one place that builds xarray results (dimensions, units, long names).

It also holds the results contract of a modes dataset, :class:`ModesInfo`:
what :func:`~pipefsi.natural_frequencies` solved (the band, whether the
model is damped, the damping limit), stored with the Dataset and read back
by :func:`modes_info`, so that mode shapes, sensitivities and sweeps
rebuild the same system without guessing.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING

import numpy as np

from .state import STATE_LONG_NAMES, STATE_NAMES, STATE_UNITS

if TYPE_CHECKING:   # xarray is imported by the functions that build results (start-up time)
    import xarray as xr

__all__ = ["ModesInfo", "modes_info", "modes_dataset", "frf_dataset", "shapes_dataset"]


@dataclass(frozen=True)
class ModesInfo:
    """What a modes dataset is the solution of (stored in its attributes).

    Parameters
    ----------
    model : str
        Name of the model.
    f_min_hz, f_max_hz : float
        The band searched [Hz].
    damped : bool
        Whether the model dissipates (complex eigenfrequencies).
    max_damping_ratio : float
        Largest damping ratio searched for (damped models).
    """

    model: str
    f_min_hz: float
    f_max_hz: float
    damped: bool
    max_damping_ratio: float

    def to_attrs(self) -> dict:
        """The netCDF-safe attributes that store it (``damped`` as 0 or 1).

        Returns
        -------
        dict
        """
        out = asdict(self)
        out["damped"] = int(self.damped)
        return out


def modes_info(modes: xr.Dataset) -> ModesInfo:
    """The :class:`ModesInfo` of a result of :func:`~pipefsi.natural_frequencies`.

    Also of a selection of its modes, and of the dataset saved and loaded
    again (:mod:`pipefsi.io.results`).

    Parameters
    ----------
    modes : xarray.Dataset

    Returns
    -------
    ModesInfo

    Raises
    ------
    ModelError
        The dataset does not carry the attributes (it is not a modes result).
    """
    from .errors import ModelError
    attrs = modes.attrs
    names = ("f_min_hz", "f_max_hz", "damped", "max_damping_ratio")
    missing = [k for k in names if k not in attrs]
    if missing:
        raise ModelError("modes: not a result of natural_frequencies (attributes "
                         f"{', '.join(missing)} missing)")
    return ModesInfo(model=str(attrs.get("model", "")), f_min_hz=float(attrs["f_min_hz"]),
                     f_max_hz=float(attrs["f_max_hz"]), damped=bool(int(attrs["damped"])),
                     max_damping_ratio=float(attrs["max_damping_ratio"]))


def _var(dims, data, units: str, long_name: str) -> xr.Variable:
    import xarray as xr
    return xr.Variable(dims, data, attrs={"units": units, "long_name": long_name})


def modes_dataset(*, omega: np.ndarray, residual: np.ndarray, cluster: np.ndarray,
                  energy: np.ndarray, energy_kinds: tuple[str, ...], kinds: list[str],
                  node_names: list[str], node_states: np.ndarray, info: ModesInfo,
                  attrs: dict) -> xr.Dataset:
    """Natural frequencies with damping, energy shares and node states.

    Parameters
    ----------
    omega : (n,) complex ndarray
        Eigenfrequencies [rad/s].
    residual : (n,) ndarray
        Relative residual of each eigenpair.
    cluster : (n,) int ndarray
        Multiplet (eigenspace) index of each mode.
    energy : (n, len(energy_kinds)) ndarray
        Kinetic energy of each mode by kind of motion.
    energy_kinds : tuple of str
        The kinds of motion (:data:`pipefsi.modal.ENERGY_KINDS`).
    kinds : list of str
        The dominant kind of motion of each mode.
    node_names : list of str
    node_states : (n, n_nodes, 14) complex ndarray
        Mode shape at the nodes.
    info : ModesInfo
        What was solved (stored in the attributes, :func:`modes_info`).
    attrs : dict
        Further attributes.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr
    f = omega.real / (2 * np.pi)
    absw = np.abs(omega)
    zeta = np.divide(omega.imag, absw, out=np.zeros_like(absw), where=absw > 0)
    tot = energy.sum(axis=1, keepdims=True)
    share = np.divide(energy, tot, out=np.zeros_like(energy), where=tot > 0)
    n = omega.shape[0]
    ds = xr.Dataset(
        {
            "frequency": _var(("mode",), f, "Hz", "natural frequency (real part of omega / 2 pi)"),
            "damping_ratio": _var(("mode",), zeta, "1", "damping ratio Im(omega)/|omega|"),
            "omega": _var(("mode",), omega, "rad/s",
                          "complex angular eigenfrequency (time factor exp(+j omega t))"),
            "residual": _var(("mode",), residual, "1", "relative residual |G x|/(|G| |x|)"),
            "multiplet": _var(("mode",), cluster, "1",
                              "index of the eigenspace (equal for repeated frequencies)"),
            "energy_share": _var(("mode", "energy_kind"), share, "1",
                                 "share of the kinetic energy by kind of motion"),
            "kind": _var(("mode",), np.array(kinds, dtype=object), "1",
                         "dominant kind of motion"),
            "node_state": _var(("mode", "node", "component"), node_states, "mixed",
                               "mode shape: state at each node (global frame), "
                               "normalised to unit modal kinetic energy at |omega| = 1"),
        },
        coords={
            "mode": ("mode", np.arange(1, n + 1), {"long_name": "mode number", "units": "1"}),
            "energy_kind": ("energy_kind", list(energy_kinds),
                            {"long_name": "kind of motion", "units": "1"}),
            "node": ("node", node_names, {"long_name": "node name", "units": "1"}),
            "component": ("component", list(STATE_NAMES), {"units": list(STATE_UNITS)}),
        },
        attrs={**info.to_attrs(), **attrs},
    )
    ds["component"].attrs = {"long_name": "state component", "units": "1",
                             "units_by_component": ", ".join(
                                 f"{a} [{u}]" for a, u in zip(STATE_NAMES, STATE_UNITS))}
    return ds


def frf_dataset(*, f: np.ndarray, responses: dict[str, np.ndarray],
                units: dict[str, tuple[str, str]], excite: str, excite_unit: str,
                attrs: dict) -> xr.Dataset:
    """Frequency response functions, one complex variable per response location.

    Parameters
    ----------
    f : (n,) ndarray
        Frequencies [Hz].
    responses : dict
        Location -> (n,) complex response.
    units : dict
        Location -> (unit, long name) of the response quantity.
    excite : str
        The excitation ``NODE:DOF``.
    excite_unit : str
        Its unit.
    attrs : dict
        Further attributes.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr
    data = {}
    for loc, h in responses.items():
        unit, long = units[loc]
        data[loc] = _var(("frequency",), h, f"{unit}/({excite_unit})",
                         f"{long} at {loc} per unit {excite}")
    return xr.Dataset(
        data,
        coords={"frequency": ("frequency", np.asarray(f, dtype=float),
                              {"units": "Hz", "long_name": "frequency"})},
        attrs={"excite": excite, **attrs},
    )


def shapes_dataset(*, modes: xr.Dataset, element: list[str], distance: np.ndarray,
                   position: np.ndarray, states: np.ndarray) -> xr.Dataset:
    """Mode shapes along the lines: states at stations (points on elements).

    Parameters
    ----------
    modes : xarray.Dataset
        The modes (their numbers, frequencies and :class:`ModesInfo`).
    element : list of str
        Element of each station.
    distance : (k,) ndarray
        Distance of each station from its element's start [m].
    position : (k, 3) ndarray
        Global position of each station [m].
    states : (n, k, 14) complex ndarray
        The state at each station.

    Returns
    -------
    xarray.Dataset
    """
    import xarray as xr
    comps = list(STATE_NAMES)
    ds = xr.Dataset(
        {
            "state": _var(("mode", "station", "component"), states, "mixed",
                          "mode shape state (global frame; units by component)"),
        },
        coords={
            "mode": ("mode", modes["mode"].values, {"long_name": "mode number", "units": "1"}),
            "frequency": ("mode", modes["frequency"].values, {"units": "Hz",
                                                               "long_name": "natural frequency"}),
            "station": ("station", np.arange(len(element)),
                        {"long_name": "station index", "units": "1"}),
            "element": ("station", np.array(element, dtype=object),
                        {"long_name": "element of the station", "units": "1"}),
            "distance": ("station", distance, {"units": "m",
                                               "long_name": "distance from the element start"}),
            "x": ("station", position[:, 0], {"units": "m", "long_name": "global x"}),
            "y": ("station", position[:, 1], {"units": "m", "long_name": "global y"}),
            "z": ("station", position[:, 2], {"units": "m", "long_name": "global z"}),
            "component": ("component", comps, {"long_name": "state component", "units": "1"}),
        },
        attrs={**modes_info(modes).to_attrs(),
               "component_units": ", ".join(f"{a} [{u}]" for a, u in zip(comps, STATE_UNITS)),
               "component_long_names": "; ".join(STATE_LONG_NAMES)},
    )
    return ds

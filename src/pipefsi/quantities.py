"""Response quantities at nodes and at points along elements (names and units)."""

from __future__ import annotations

import numpy as np

from .errors import ModelError
from .modal import interpolate
from .solve.nodal import NodalSystem, parse_location
from .state import FORCE_DOFS, F, P, ZETA

__all__ = ["NODE_QUANTITIES", "ELEMENT_QUANTITIES", "quantity_units", "evaluate"]

_VEC = {"x": 0, "y": 1, "z": 2}

#: quantity -> (unit, long name) at a node
NODE_QUANTITIES = {
    **{f"u{a}": ("m", f"displacement {a}") for a in "xyz"},
    **{f"r{a}": ("rad", f"rotation {a}") for a in "xyz"},
    **{f"v{a}": ("m/s", f"velocity {a}") for a in "xyz"},
    **{f"a{a}": ("m/s^2", f"acceleration {a}") for a in "xyz"},
    **{f"f{a}": ("N", f"support reaction force {a} on the node") for a in "xyz"},
    **{f"m{a}": ("N m", f"support reaction moment {a} on the node") for a in "xyz"},
    "p": ("Pa", "pressure"),
    "q": ("m^3/s", "volume flow from the node into the line"),
}
#: quantity -> (unit, long name) at a point along an element
ELEMENT_QUANTITIES = {
    **{f"u{a}": ("m", f"displacement {a}") for a in "xyz"},
    **{f"r{a}": ("rad", f"rotation {a}") for a in "xyz"},
    **{f"v{a}": ("m/s", f"velocity {a}") for a in "xyz"},
    **{f"a{a}": ("m/s^2", f"acceleration {a}") for a in "xyz"},
    **{f"f{a}": ("N", f"internal force {a} (wall + liquid)") for a in "xyz"},
    **{f"m{a}": ("N m", f"internal moment {a}") for a in "xyz"},
    "n": ("N", "axial wall force"),
    "p": ("Pa", "pressure"),
    "zeta": ("m^3", "liquid volume displaced relative to the wall"),
    "q": ("m^3/s", "volume flow relative to the wall, along the element axis"),
}


def quantity_units(location: str) -> tuple[str, str]:
    """(unit, long name) of a response location string.

    Parameters
    ----------
    location : str
        ``NODE:QTY`` or ``ELEMENT@S:QTY``.

    Returns
    -------
    (str, str)

    Raises
    ------
    ModelError
        An unknown quantity.
    """
    _, s, q = parse_location(location)
    table = NODE_QUANTITIES if s is None else ELEMENT_QUANTITIES
    if q not in table:
        raise ModelError(f"response {location!r}: unknown quantity {q!r}; allowed at a "
                         f"{'node' if s is None else 'point of an element'}: {', '.join(table)}")
    return table[q]


def _from_state(S: np.ndarray, q: str, omega: np.ndarray) -> np.ndarray:
    """Quantity from global states S (..., 14) at frequencies omega (broadcast on axis 0)."""
    jw = (1j * omega).reshape((-1,) + (1,) * (S.ndim - 2))
    kind, axis = q[0], q[1:]
    if q == "p":
        return S[..., P]
    if q == "zeta":
        return S[..., ZETA]
    if axis in _VEC:
        i = _VEC[axis]
        if kind == "u":
            return S[..., i]
        if kind == "r":
            return S[..., 3 + i]
        if kind == "v":
            return jw * S[..., i]
        if kind == "a":
            return (jw ** 2) * S[..., i]
    raise KeyError(q)


#: node quantities that need the forces or volumes of the elements at the
#: node: the support reactions and the volume flow
NODE_FORCE_QUANTITIES = FORCE_DOFS + ("q",)


def node_quantity(state: np.ndarray, omega: np.ndarray, location: str) -> np.ndarray:
    """A node's displacement, velocity, acceleration or pressure from its state.

    Parameters
    ----------
    state : (n, 14) complex
        Physical global state of the node (only ``u``, ``theta``, ``P`` are
        read: :meth:`NodalSystem.node_state` suffices).
    omega : (n,) complex
        Angular frequencies [rad/s].
    location : str
        ``NODE:QTY`` with ``QTY`` one of ``ux..rz, vx..vz, ax..az, p``.

    Returns
    -------
    (n,) complex
    """
    _, _, q = parse_location(location)
    if q in NODE_FORCE_QUANTITIES:
        raise ValueError(f"node_quantity: {location!r} needs the element forces (evaluate)")
    return _from_state(np.asarray(state)[:, None, :], q, np.asarray(omega, dtype=complex))[:, 0]


def evaluate(system: NodalSystem, states: np.ndarray, omega: np.ndarray, location: str,
             excitation: str | None = None) -> np.ndarray:
    """Evaluate a response quantity from station states.

    Parameters
    ----------
    system : NodalSystem
    states : (n, n_stations, 14) complex
        Physical global states per frequency (or per mode).
    omega : (n,) complex
        Angular frequency of each state set [rad/s].
    location : str
        ``NODE:QTY`` or ``ELEMENT@S:QTY``.
    excitation : str, optional
        The unit excitation's location (``NODE:DOF``); a support reaction at
        the excited node excludes the applied load.

    Returns
    -------
    (n,) complex ndarray
    """
    quantity_units(location)
    name, s, q = parse_location(location)
    model = system.model
    omega = np.asarray(omega, dtype=complex)
    if s is None:
        nd = model.node(name)
        ends = system.node_ends[name]
        S0 = states[:, ends[0][0], :]
        if q in FORCE_DOFS:
            i = FORCE_DOFS.index(q)
            comp = 6 + i
            tot = sum(sign * states[:, st, comp] for st, sign in ends)
            if i < 3:
                inert = omega ** 2 * nd.total_mass * S0[:, i]
            else:
                inert = omega ** 2 * (S0[:, 3:6] @ nd.inertia[i - 3])
            react = -tot - inert
            if excitation is not None:
                en, _, edof = parse_location(excitation)
                if en == name and edof == q:
                    react = react - 1.0
            return react
        if q == "q":
            vol = sum(sign * states[:, st, ZETA] for st, sign in ends)  # start - end
            return 1j * omega * vol
        return node_quantity(S0, omega, location)
    # point along an element
    el = model.element(name)
    mesh = system.meshes[el.name]
    L = mesh.length
    if not (-1e-9 <= s <= L + 1e-9):
        raise ModelError(f"response {location!r}: distance {s} m is outside element {name!r} "
                         f"(length {L:.6g} m)")
    S = interpolate(system, states, omega, name, np.array([float(np.clip(s, 0.0, L))]))[:, 0, :]
    if q == "n":
        e = model.frame(name, float(np.clip(s, 0.0, L)))[:, 2] if mesh.form == "line" \
            else np.zeros(3)
        Af = mesh.props.Af if mesh.props is not None else 0.0
        if mesh.kernel is not None and mesh.kernel.mean_velocity != 0.0:
            # with flow F holds the momentum flux too (docs/flow.md): N from the local state
            from .elements.flow import wall_axial_force
            R = mesh.rotations(np.array([float(np.clip(s, 0.0, L))]))[0]
            return wall_axial_force(mesh.props, mesh.kernel.mean_velocity,
                                    np.broadcast_to(omega, S.shape[:1]), S @ R)
        return S[:, F] @ e + Af * S[:, P]
    if q == "q":
        return 1j * omega * S[:, ZETA]
    if q[0] == "f" and q[1:] in _VEC:
        return S[:, 6 + _VEC[q[1:]]]
    if q[0] == "m" and q[1:] in _VEC:
        return S[:, 9 + _VEC[q[1:]]]
    return _from_state(S[:, None, :], q, omega)[:, 0]


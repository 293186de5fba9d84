"""What a figure of a mode shape draws, independent of the plotting library.

:func:`mode_drawing` turns one mode of :func:`pipefsi.mode_shapes` into a
:class:`ModeDrawing`: the stations of each line, the wall displacement split
into its part along the line and across it, the twist, the pressure and the
lateral force, with the exaggeration that makes the motion visible, and
which of these are physically present (as opposed to rounding noise).  The
static figures (:mod:`pipefsi.plot`, matplotlib) and the HTML report
(:mod:`pipefsi.htmlreport`, Plotly) both draw from it, so they show the
same thing.

Motion along a straight line is invisible in a drawing of the deformed
centreline (the line slides along itself).  A :class:`ModeDrawing` therefore
also gives, for each station, a direction ``normal`` across the line: the
axial displacement (and the twist) are drawn as a diagram offset along it,
as structural programs draw axial-force diagrams.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .state import F, M, P, THETA, U

__all__ = ["ModeDrawing", "mode_drawing", "at_phase", "NOISE", "VISIBLE"]

#: A quantity that is zero in theory comes out of the solver at about 1e-12
#: of the mode's own scale (rounding in a 14-component state normalised to
#: unit energy); 1e-6 separates that noise from physics with a wide margin
#: both ways, and a genuine part below 1e-6 could not be seen on a figure.
NOISE = 1e-6
#: Smallest share of the largest wall motion that a diagram of the axial
#: displacement or the twist is drawn for: below 5 % it would be a flat
#: line on the common scale.
VISIBLE = 0.05
#: Largest drawn displacement, as a share of the model's largest extent.
EXAGGERATION = 0.15


@dataclass(frozen=True)
class ModeDrawing:
    """One mode shape, ready to draw (stations in the order of ``shapes``).

    Attributes
    ----------
    mode : int
        Mode number.
    frequency : float
        Natural frequency [Hz].
    position : (n, 3) ndarray
        Undeformed station positions [m].
    element : (n,) ndarray of str
        Element of each station.
    segments : list of (k,) int ndarray
        Stations of each pipe or hose, in order along it (one polyline each).
    normal : (n, 3) ndarray
        Unit direction across the line along which diagrams are offset
        (the part of global z, or of global y for a vertical line,
        perpendicular to the line).
    displacement : (n, 3) complex ndarray
        Wall displacement [m] (global frame).
    axial : (n,) complex ndarray
        Displacement along the line [m].
    twist : (n,) complex ndarray
        Rotation about the line [rad].
    pressure : (n,) complex ndarray
        Pressure [Pa]; zero where it is rounding noise.
    lateral_force : (n,) ndarray
        Magnitude of the internal force across the line [N].
    axial_force : (n,) ndarray
        Magnitude of the internal force along the line [N].
    span : float
        Largest extent of the undeformed stations [m].
    scale : float
        Exaggeration of the displacement (drawn offset per metre) that makes
        the largest displacement ``EXAGGERATION * span``; 0 for a mode with no
        wall motion.
    twist_scale : float
        Drawn offset per radian of twist [m/rad].
    has_pressure, has_lateral_force, has_displacement : bool
        Whether the quantity is present beyond rounding noise (:data:`NOISE`).
    shows_axial, shows_twist : bool
        Whether the axial-displacement or twist diagram is worth drawing
        (:data:`VISIBLE`).
    """

    mode: int
    frequency: float
    position: np.ndarray
    element: np.ndarray
    segments: list
    normal: np.ndarray
    displacement: np.ndarray
    axial: np.ndarray
    twist: np.ndarray
    pressure: np.ndarray
    lateral_force: np.ndarray
    axial_force: np.ndarray
    span: float
    scale: float
    twist_scale: float
    has_pressure: bool
    has_lateral_force: bool
    has_displacement: bool
    shows_axial: bool
    shows_twist: bool

    def deformed(self, phase: float = 0.0, amplitude: float = 1.0) -> np.ndarray:
        """Deformed station positions at ``phase`` [rad] of the period, (n, 3) [m]."""
        return self.position + amplitude * self.scale * at_phase(self.displacement, phase)

    def axial_diagram(self, phase: float = 0.0, amplitude: float = 1.0) -> np.ndarray:
        """Points of the axial-displacement diagram, (n, 3) [m] (same scale as the shape)."""
        return self.position + (amplitude * self.scale * at_phase(self.axial, phase))[:, None] \
            * self.normal

    def twist_diagram(self, phase: float = 0.0, amplitude: float = 1.0) -> np.ndarray:
        """Points of the twist diagram, (n, 3) [m] (scale ``twist_scale``)."""
        return self.position + (amplitude * self.twist_scale * at_phase(self.twist, phase))[:, None] \
            * self.normal


def at_phase(values: np.ndarray, phase: float) -> np.ndarray:
    """The real motion ``Re[v exp(j phase)]`` at ``phase = omega t`` [rad]."""
    return np.real(np.asarray(values) * np.exp(1j * phase))


def _element_geometry(model, shapes):
    """Per station: unit tangent of its element's axis, outer radius [m] and flow
    area [m^2] (zero for point elements such as orifices)."""
    names = shapes.element.values
    n = names.size
    axis = np.zeros((n, 3))
    radius = np.zeros(n)
    area = np.zeros(n)
    dist = np.asarray(shapes.distance.values, dtype=float)
    for name in dict.fromkeys(names):
        el = model.element(name)
        sec = getattr(el, "section", None)
        if sec is None:
            continue
        m = names == name
        axis[m] = model.frame(name, dist[m])[..., :, 2]    # the tangent (a bend's turns)
        radius[m] = sec.outer_radius
        area[m] = sec.fluid_area
    return axis, radius, area


def _normals(axis: np.ndarray) -> np.ndarray:
    up = np.where(np.abs(axis[:, 2:3]) > 0.9, [[0.0, 1.0, 0.0]], [[0.0, 0.0, 1.0]])
    n = up - np.sum(up * axis, axis=1, keepdims=True) * axis
    nrm = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, nrm, out=np.zeros_like(n), where=nrm > 0)


def mode_drawing(model, shapes, mode: int = 0) -> ModeDrawing:
    """What to draw of one mode.

    Parameters
    ----------
    model : Model
        The model of ``shapes`` (for the element axes and sections).
    shapes : xarray.Dataset
        From :func:`pipefsi.mode_shapes`.
    mode : int
        Position of the mode in ``shapes`` (0-based).

    Returns
    -------
    ModeDrawing
    """
    st = np.asarray(shapes.state.values[mode])
    xyz = np.stack([shapes.x.values, shapes.y.values, shapes.z.values], axis=1).astype(float)
    names = np.asarray(shapes.element.values).astype(str)
    axis, radius, area = _element_geometry(model, shapes)
    u = st[:, U]
    theta = st[:, THETA]
    force = st[:, F]
    axial = np.sum(u * axis, axis=1)
    twist = np.sum(theta * axis, axis=1)
    f_ax = np.sum(force * axis, axis=1)
    f_lat = force - f_ax[:, None] * axis
    pressure = st[:, P]
    # the mode's force scale: forces, moments over the wall radius, pressure
    # times flow area (all in N, so that noise is judged against physics)
    r = np.where(radius > 0, radius, np.inf)
    f_scale = max(np.abs(force).max(initial=0.0),
                  (np.linalg.norm(st[:, M], axis=1) / r).max(initial=0.0),
                  (np.abs(pressure) * area).max(initial=0.0), 1e-300)
    has_pressure = bool((np.abs(pressure) * area).max(initial=0.0) > NOISE * f_scale)
    lat = np.linalg.norm(f_lat, axis=1)
    has_lat = bool(lat.max(initial=0.0) > NOISE * f_scale)
    # the wall's motion: displacement, and the twist times the wall radius
    u_mag = np.linalg.norm(u, axis=1).max(initial=0.0)
    tw_wall = (np.abs(twist) * radius).max(initial=0.0)
    wall = max(u_mag, tw_wall, 1e-300)
    has_disp = bool(u_mag > NOISE * wall)
    span = float(np.ptp(xyz, axis=0).max()) if xyz.size else 1.0
    span = span or 1.0
    scale = EXAGGERATION * span / u_mag if has_disp else 0.0
    tw_max = np.abs(twist).max(initial=0.0)
    shows_twist = bool(tw_wall > VISIBLE * wall and tw_max > 0)
    twist_scale = 0.1 * span / tw_max if shows_twist else 0.0
    shows_axial = bool(has_disp and np.abs(axial).max(initial=0.0) > VISIBLE * u_mag)
    segments = [np.flatnonzero(names == nm) for nm in dict.fromkeys(names)]
    segments = [s for s in segments if s.size >= 2]
    return ModeDrawing(
        mode=int(shapes.mode.values[mode]), frequency=float(shapes.frequency.values[mode]),
        position=xyz, element=names, segments=segments, normal=_normals(axis),
        displacement=u, axial=axial, twist=twist,
        pressure=pressure if has_pressure else np.zeros_like(pressure),
        lateral_force=lat, axial_force=np.abs(f_ax), span=span, scale=scale,
        twist_scale=twist_scale, has_pressure=has_pressure, has_lateral_force=has_lat,
        has_displacement=has_disp, shows_axial=shows_axial, shows_twist=shows_twist)

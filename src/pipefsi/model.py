"""The model: an immutable network of named nodes and the elements between them.

A :class:`Model` is validated on construction and never changes; a variant
is a new model (:meth:`Model.replace`).  Elements run straight between their
nodes; a change of direction at a node is a sharp elbow, a node joining
three or more element ends is a tee or cross, and a change of section at a
node is an area change -- all handled by the node rules of
:mod:`pipefsi.state`, so none needs an element of its own.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from .elements.point import Accumulator, Orifice
from .errors import ModelError, SteadyStateWarning
from . import schema
from .materials import Fluid, Section
from .state import NODE_DOFS

__all__ = ["Node", "Pipe", "Hose", "Bend", "Orifice", "Accumulator", "Model", "Element",
           "FLEXIBILITY_RULES", "UNAVAILABLE_FLEXIBILITY_RULES", "flexibility_rule_error",
           "STEADY_BALANCE_TOL"]

_POS_TOL = 1e-9  # m: positions closer than this coincide
_POS_MAX = 1e7   # m: beyond any pipeline (and safe from overflow in lengths)


class _DofMap(dict):
    """A read-only mapping of degree of freedom -> value (picklable, unlike a
    ``MappingProxyType``, so models travel to worker processes)."""

    def _readonly(self, *args, **kwargs):
        raise TypeError("node springs/dampers are read-only; use Model.replace or "
                        "dataclasses.replace")

    __setitem__ = __delitem__ = __ior__ = _readonly  # type: ignore[assignment]
    clear = pop = popitem = setdefault = update = _readonly  # type: ignore[assignment]

    def __reduce__(self):
        return (_DofMap, (dict(self),))


def _dof_map(owner: str, key: str, values: Mapping[str, float] | None) -> Mapping[str, float]:
    out: dict[str, float] = {}
    p = schema.parameter("node", key)
    for dof, v in dict(values or {}).items():
        if dof not in NODE_DOFS:
            raise ModelError(f"{owner}: '{key}' has unknown degree of freedom {dof!r}; "
                             f"allowed: {', '.join(NODE_DOFS)}")
        out[dof] = schema.check_value(owner, p, v, key=f"{key}.{dof}")
    return _DofMap(out)


@dataclass(frozen=True, eq=False)
class Node:
    """A named point of the network.

    Parameters
    ----------
    name : str
    position : (3,) sequence of float
        Global coordinates [m].
    fixed : iterable of str or "all"
        Rigidly restrained global DOFs (``ux uy uz rx ry rz``).
    springs, dampers : mapping DOF -> float
        Stiffness [N/m or N m/rad] and viscous damping [N s/m or N m s/rad]
        to ground, per global DOF.
    mass : float
        Concentrated mass [kg].
    inertia : float or (3,) or (3, 3)
        Rotary inertia of the concentrated mass [kg m^2] (global axes).
    fluid : {None, "closed", "open"}
        Liquid condition at a line end: ``"closed"`` (a cap moving with the
        wall, ``zeta = 0``) or ``"open"`` to a reservoir (``P = 0``).
    accumulator : Accumulator, optional
        Gas accumulator on a side branch at this node.
    mean_inflow : float, optional
        Mean volume flow [m^3/s] of liquid entering the network at this
        line end (negative: leaving); balanced through the network into the
        elements' mean velocities (docs/flow.md#flows-at-line-ends).
    """

    name: str
    position: tuple[float, float, float]
    fixed: frozenset[str] = frozenset()
    springs: Mapping[str, float] = field(default_factory=dict)
    dampers: Mapping[str, float] = field(default_factory=dict)
    mass: float = 0.0
    inertia: np.ndarray | float = 0.0
    fluid: str | None = None
    accumulator: Accumulator | None = None
    mean_inflow: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"node {self.name!r}: 'name' must be a non-empty string")
        o = f"node '{self.name}'"
        try:
            pos = tuple(float(x) for x in self.position)
        except (TypeError, ValueError):
            raise ModelError(f"{o}: 'position' must be three numbers [x, y, z] in m") from None
        if len(pos) != 3 or not all(math.isfinite(x) for x in pos):
            raise ModelError(f"{o}: 'position' must be three finite numbers [x, y, z] in m")
        if max(abs(x) for x in pos) > _POS_MAX:
            raise ModelError(f"{o}: 'position' coordinates must lie within +-{_POS_MAX:g} m, "
                             f"got {list(pos)}")
        object.__setattr__(self, "position", pos)
        fixed = self.fixed
        if isinstance(fixed, str):
            fixed = NODE_DOFS if fixed == "all" else (fixed,)
        fixed = frozenset(fixed)
        bad = sorted(fixed - set(NODE_DOFS))
        if bad:
            raise ModelError(f"{o}: 'fixed' has unknown degree(s) of freedom {bad}; allowed: "
                             f"{', '.join(NODE_DOFS)} or \"all\"")
        object.__setattr__(self, "fixed", fixed)
        object.__setattr__(self, "springs", _dof_map(o, "springs", self.springs))
        object.__setattr__(self, "dampers", _dof_map(o, "dampers", self.dampers))
        schema.apply(self, "node", o)     # mass, fluid
        I = np.asarray(self.inertia, dtype=float)
        if I.ndim == 0:
            I = float(I) * np.eye(3)
        elif I.shape == (3,):
            I = np.diag(I)
        if I.shape != (3, 3) or not np.all(np.isfinite(I)) or not np.allclose(I, I.T):
            raise ModelError(f"{o}: 'inertia' must be a number, 3 numbers or a symmetric 3x3 "
                             "matrix in kg m^2")
        if np.linalg.eigvalsh(I).min() < -1e-12 * max(1.0, np.abs(I).max()):
            raise ModelError(f"{o}: 'inertia' must be positive semi-definite")
        I.setflags(write=False)
        object.__setattr__(self, "inertia", I)
        if self.accumulator is not None and not isinstance(self.accumulator, Accumulator):
            raise ModelError(f"{o}: 'accumulator' must be an Accumulator")

    @property
    def total_mass(self) -> float:
        """Concentrated mass including an accumulator's body [kg]."""
        return self.mass + (self.accumulator.mass if self.accumulator else 0.0)


@dataclass(frozen=True)
class Pipe:
    """Straight liquid-filled pipe between two nodes.

    Parameters
    ----------
    name : str
    start, end : str
        Node names; the local axis ``ez`` runs from ``start`` to ``end``.
    section : Section
    mean_velocity : float, optional
        Mean velocity of the liquid [m/s] along the axis (``start`` to
        ``end``; negative against it), keyword only; default 0 (at rest).
        Adds the Coriolis, centrifugal and convective terms (docs/flow.md).
    mean_pressure : float, optional
        Static mean gauge pressure of the liquid [Pa] (inside above outside),
        keyword only; default 0.  With ``mean_tension`` and
        ``axial_restraint`` it gives the static effective tension of the
        lateral equations (:meth:`Model.effective_tension`,
        docs/flow.md#pressurisation-and-tension).
    mean_tension : float, optional
        Static axial tension of the wall [N] besides the Poisson part of the
        pressure (negative: compression), keyword only; default 0.
    axial_restraint : {"restrained", "sliding"} or None, optional
        How the line is held axially against the pressure's Poisson
        shortening (Païdoussis's ``delta`` = 1 or 0); required with a nonzero
        ``mean_pressure``, keyword only.

    Attributes
    ----------
    element_type : str
        ``"pipe"`` (``"hose"`` for a :class:`Hose`), the ``type`` of the
        model file.
    """

    name: str
    start: str
    end: str
    section: Section
    element_type: str = field(default="pipe", init=False)
    mean_velocity: float = field(default=0.0, kw_only=True)
    mean_pressure: float = field(default=0.0, kw_only=True)
    mean_tension: float = field(default=0.0, kw_only=True)
    axial_restraint: str | None = field(default=None, kw_only=True)

    def __post_init__(self) -> None:
        o = f"element '{self.name}'"
        for key in ("mean_velocity", "mean_pressure", "mean_tension"):
            object.__setattr__(self, key, schema.check_value(
                o, schema.parameter("pipe", key), getattr(self, key)))
        hold = schema.parameter("pipe", "axial_restraint")
        if self.axial_restraint is not None and self.axial_restraint not in hold.choices:
            raise ModelError(f"{o}: 'axial_restraint' must be "
                             + " or ".join(f'"{c}"' for c in hold.choices)
                             + f", got {self.axial_restraint!r}")
        if self.element_type != "bend" and self.mean_pressure != 0.0 \
                and self.axial_restraint is None:
            raise ModelError(f"{o}: 'mean_pressure' needs 'axial_restraint' = \"restrained\" "
                             "(held axially at both ends: the pressure adds the wall tension "
                             "2 nu p Af) or \"sliding\" (free to slide axially); "
                             "docs/flow.md#pressurisation-and-tension")

    @property
    def kind(self) -> str:
        """Deprecated alias of :attr:`element_type`."""
        import warnings
        warnings.warn(f"{type(self).__name__}.kind is deprecated; use element_type",
                      DeprecationWarning, stacklevel=2)
        return self.element_type


@dataclass(frozen=True)
class Hose(Pipe):
    """Straight hose: a pipe whose wall is orthotropic, soft and lossy.

    Same field equations as :class:`Pipe` (docs/theory.md#field-equations): the section's material carries the axial modulus, the hoop
    modulus, the shear modulus and the loss factor; a measured wave speed
    may be given on the section.

    Parameters
    ----------
    name : str
    start, end : str
        Node names; the local axis ``ez`` runs from ``start`` to ``end``.
    section : Section
    mean_velocity, mean_pressure, mean_tension, axial_restraint : optional
        As :class:`Pipe`.
    """

    element_type: str = field(default="hose", init=False)


#: Named flexibility-factor rules of a bend (:func:`pipefsi.elements.bend.flexibility_factor`).
FLEXIBILITY_RULES = ("B31.3",)

#: Rule names that are refused, with the reason (docs/bends.md#flexibility-factor-rules).
UNAVAILABLE_FLEXIBILITY_RULES = {
    "B31J": "ASME B31J-2017 is not implemented: its Table 1-1 could not be checked "
            "against a public source; give the factor from B31J as a number",
}


def flexibility_rule_error(value: object) -> str | None:
    """Why ``value`` is not an allowed bend ``flexibility_factor`` text, or None.

    Parameters
    ----------
    value : object
        A text given for ``flexibility_factor`` (numbers are checked by the schema).

    Returns
    -------
    str or None
        The message (naming the allowed values), None for an allowed rule.
    """
    if value in FLEXIBILITY_RULES:
        return None
    allowed = ("must be a number >= 1 or "
               + " or ".join(repr(r) for r in FLEXIBILITY_RULES))
    why = UNAVAILABLE_FLEXIBILITY_RULES.get(str(value).strip().upper().replace(" ", ""))
    return f"{allowed}, got {value!r}" + (f" ({why})" if why else "")


#: unbalanced steady force, relative to the thrust ``p Af + rho_f Af V^2`` of a bend
#: with flow, above which a free end node of the bend warns (0.1 %: the bend's
#: centrifugal load is then cancelled to 0.1 %; a tension typed to four digits passes)
STEADY_BALANCE_TOL = 1e-3


@dataclass(frozen=True)
class Bend(Pipe):
    """Constant-radius bend between two nodes, about a centre (docs/bends.md).

    The arc runs from ``start`` to ``end`` about ``center`` the short way
    (angle below 180 degrees); both nodes must be equidistant from it.

    Parameters
    ----------
    name, start, end, section
        As :class:`Pipe`.
    center : (3,) sequence of float
        Centre of curvature [m].
    flexibility_factor : float or {"B31.3"}
        Factor ``k >= 1`` dividing the bending stiffness (ovalisation of the
        section), or the rule ``"B31.3"`` computing it from the geometry and
        ``mean_pressure`` (isotropic walls only).  Default 1 (no ovalisation).
        ``"B31J"`` is refused (:data:`UNAVAILABLE_FLEXIBILITY_RULES`).
    mean_pressure : float, optional
        Mean gauge pressure [Pa] (keyword only): the pressure correction of
        the rules and, with flow, the wall tension of the membrane steady
        state (:meth:`Model.steady_wall_tension`, docs/flow.md#bends); the
        field equations do not depend on it.
    mean_velocity : float, optional
        Mean velocity of the liquid along the arc [m/s] (keyword only): the
        bend is linearised about its membrane steady state, whose wall
        carries the turning flow's thrust as the tension
        ``mean_pressure Af + rho_f Af V^2`` (docs/flow.md#bends).
    mean_tension, axial_restraint
        Must be absent (0, None): a bend's steady wall force is not given
        but follows from the flow (docs/flow.md#bends).
    """

    center: tuple[float, float, float] = (0.0, 0.0, 0.0)
    flexibility_factor: float | str = 1.0
    element_type: str = field(default="bend", init=False)

    def __post_init__(self) -> None:
        super().__post_init__()
        o = f"element '{self.name}'"
        for key, absent in (("mean_tension", 0.0), ("axial_restraint", None)):
            if getattr(self, key) != absent:
                raise ModelError(f"{o}: '{key}' is not supported on a bend (its steady wall "
                                 "force is not given but follows from the flow, p Af + "
                                 "rho_f Af V^2; docs/flow.md#bends)")
        try:
            c = tuple(float(x) for x in self.center)
        except (TypeError, ValueError):
            raise ModelError(f"{o}: 'center' must be three numbers [x, y, z] in m") from None
        if len(c) != 3 or not all(math.isfinite(x) for x in c):
            raise ModelError(f"{o}: 'center' must be three finite numbers [x, y, z] in m")
        object.__setattr__(self, "center", c)
        k = self.flexibility_factor
        if isinstance(k, str):
            msg = flexibility_rule_error(k)
            if msg:
                raise ModelError(f"{o}: 'flexibility_factor' {msg}")
        else:
            k = schema.check_value(o, schema.parameter("bend", "flexibility_factor"), k)
            object.__setattr__(self, "flexibility_factor", k)
        if isinstance(k, str) and self.mean_pressure < 0.0:
            raise ModelError(f"{o}: 'mean_pressure' must be >= 0 with 'flexibility_factor' = "
                             f"{k!r} (the rule's pressure correction is for internal "
                             f"pressure), got {self.mean_pressure:g} Pa")


Element = Pipe | Hose | Bend | Orifice


class Model:
    """Immutable network of nodes and elements, validated on construction.

    Parameters
    ----------
    fluid : Fluid
        The liquid in every line.
    nodes : iterable of Node
    elements : iterable of Pipe, Hose, Bend or Orifice
    name : str, optional

    Raises
    ------
    ModelError
        Unknown or duplicate names, zero-length pipes, orifices whose ends
        are apart, disconnected parts, a line end without a liquid condition,
        non-physical values.
    """

    def __init__(self, fluid: Fluid, nodes: Iterable[Node], elements: Iterable[Element],
                 name: str = "") -> None:
        if not isinstance(fluid, Fluid):
            raise ModelError("model: 'fluid' must be a Fluid")
        self._fluid = fluid
        self._name = str(name)
        self._nodes: dict[str, Node] = {}
        for nd in nodes:
            if not isinstance(nd, Node):
                raise ModelError(f"model: nodes must be Node objects, got {type(nd).__name__}")
            if nd.name in self._nodes:
                raise ModelError(f"node '{nd.name}': duplicate node name")
            self._nodes[nd.name] = nd
        self._elements: dict[str, Element] = {}
        for el in elements:
            if not isinstance(el, (Pipe, Orifice)):
                raise ModelError(f"model: elements must be Pipe, Hose, Bend or Orifice objects, "
                                 f"got {type(el).__name__}")
            if el.name in self._elements:
                raise ModelError(f"element '{el.name}': duplicate element name")
            self._elements[el.name] = el
        self._validate()
        self._velocities = self._balanced_velocities()
        self._frames: dict[str, np.ndarray] = {}       # a straight element's frame, once
        self._lengths: dict[str, float] = {}           # each element's length, once
        self._check_bend_steady_states()

    # ------------------------------------------------------------------ access
    @property
    def fluid(self) -> Fluid:
        """The liquid."""
        return self._fluid

    @property
    def name(self) -> str:
        """Model name (may be empty)."""
        return self._name

    @property
    def nodes(self) -> tuple[Node, ...]:
        """Nodes in definition order."""
        return tuple(self._nodes.values())

    @property
    def elements(self) -> tuple[Element, ...]:
        """Elements in definition order."""
        return tuple(self._elements.values())

    def node(self, name: str) -> Node:
        """The node called ``name``.

        Parameters
        ----------
        name : str

        Returns
        -------
        Node

        Raises
        ------
        ModelError
            There is none; the message lists the nodes.
        """
        try:
            return self._nodes[name]
        except KeyError:
            raise ModelError(f"unknown node {name!r}; nodes are: {', '.join(self._nodes)}") from None

    def element(self, name: str) -> Element:
        """The element called ``name``.

        Parameters
        ----------
        name : str

        Returns
        -------
        Pipe, Hose or Orifice

        Raises
        ------
        ModelError
            There is none; the message lists the elements.
        """
        try:
            return self._elements[name]
        except KeyError:
            raise ModelError(f"unknown element {name!r}; elements are: "
                             f"{', '.join(self._elements)}") from None

    def position(self, node: str) -> np.ndarray:
        """Global position of ``node`` [m].

        Parameters
        ----------
        node : str

        Returns
        -------
        (3,) ndarray
        """
        return np.array(self.node(node).position)

    def length(self, element: str) -> float:
        """Length of ``element`` along its axis [m]: the arc length of a bend, 0 for
        an orifice.

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        L = self._lengths.get(element)
        if L is not None:
            return L
        el = self.element(element)
        chord = math.dist(self.node(el.end).position, self.node(el.start).position)
        if isinstance(el, Bend):
            R = self.radius(element)
            chord = R * 2.0 * math.asin(min(1.0, chord / (2.0 * R)))
        self._lengths[element] = chord
        return chord

    def axis(self, element: str) -> np.ndarray:
        """Unit chord of an element, from start to end node (a pipe's axis; for a
        bend see :meth:`frame`).

        Parameters
        ----------
        element : str

        Returns
        -------
        (3,) ndarray
        """
        el = self.element(element)
        d = self.position(el.end) - self.position(el.start)
        return d / math.hypot(*d)

    def radius(self, element: str) -> float:
        """Bend radius [m] (``inf`` for a straight element).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self.element(element)
        if not isinstance(el, Bend):
            return math.inf
        return float(np.linalg.norm(self.position(el.start) - np.array(el.center)))

    def curvature(self, element: str) -> float:
        """``1 / radius`` [1/m] (0 for a straight element).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        return 1.0 / self.radius(element)

    def flexibility(self, element: str) -> float:
        """Flexibility factor ``k`` of a line element in use (1 for a straight pipe).

        A rule (``"B31.3"``) is evaluated for the bend's section,
        radius and mean pressure (:func:`pipefsi.elements.bend.flexibility_factor`).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self.element(element)
        if not isinstance(el, Bend):
            return 1.0
        k = el.flexibility_factor
        if isinstance(k, str):
            from .elements.bend import flexibility_factor
            return flexibility_factor(el.section, self.radius(element), el.mean_pressure, k)
        return float(k)

    def frame(self, element: str, s: float | np.ndarray = 0.0) -> np.ndarray:
        """Local frame of a line element at arc length ``s`` [m].

        A straight element's frame is :func:`pipefsi.state.frame_rotation` of
        its axis; a bend's is ``ez`` the tangent, ``ex`` towards the centre,
        ``ey`` normal to its plane, turning about ``ey``:
        ``frame(0) @ ry_rotation(s / R)``.

        Parameters
        ----------
        element : str
        s : float or array
            Distance along the element from its start node [m].

        Returns
        -------
        (3, 3) or s.shape + (3, 3) ndarray
            Columns ``ex, ey, ez`` in the global frame, ``ez`` the tangent.
        """
        el = self.element(element)
        s = np.asarray(s, dtype=float)
        if not isinstance(el, Bend):
            R0 = self._frames.get(element)
            if R0 is None:
                from .state import frame_rotation
                R0 = self._frames[element] = frame_rotation(self.axis(element))
            return R0.copy() if s.ndim == 0 else np.broadcast_to(R0, s.shape + (3, 3)).copy()
        from .elements.bend import ry_rotation
        c = np.array(el.center)
        a = self.position(el.start) - c
        b = self.position(el.end) - c
        ah = a / np.linalg.norm(a)
        nrm = np.cross(a, b)
        nrm /= np.linalg.norm(nrm)
        R0 = np.column_stack([-ah, nrm, np.cross(nrm, ah)])
        return R0 @ ry_rotation(s / self.radius(element))

    def point(self, element: str, s: float | np.ndarray) -> np.ndarray:
        """Global position [m] at arc length ``s`` along an element.

        Parameters
        ----------
        element : str
        s : float or array
            Distance along the element from its start node [m].

        Returns
        -------
        s.shape + (3,) ndarray
        """
        el = self.element(element)
        s = np.asarray(s, dtype=float)
        x0 = self.position(el.start)
        if isinstance(el, Orifice):
            return np.broadcast_to(x0, s.shape + (3,)).copy()
        if not isinstance(el, Bend):
            return x0 + s[..., None] * self.axis(element)
        R = self.radius(element)
        R0 = self.frame(element, 0.0)
        phi = s / R
        # x(s) = x0 + R (sin phi ez0 + (1 - cos phi) ex0)
        return (x0 + R * (np.sin(phi)[..., None] * R0[:, 2]
                          + (1.0 - np.cos(phi))[..., None] * R0[:, 0]))

    def ends(self, node: str) -> list[tuple[str, int]]:
        """Element ends at ``node``.

        Parameters
        ----------
        node : str

        Returns
        -------
        list of (str, int)
            ``(element name, +1 at its start / -1 at its end)``.
        """
        out = []
        for el in self._elements.values():
            if el.start == node:
                out.append((el.name, +1))
            if el.end == node:
                out.append((el.name, -1))
        return out

    @property
    def sections(self) -> tuple[Section, ...]:
        """Distinct sections used by pipes and hoses."""
        seen: dict[int, Section] = {}
        for el in self._elements.values():
            if isinstance(el, Pipe):
                seen.setdefault(id(el.section), el.section)
        return tuple(seen.values())

    # -------------------------------------------------------------- variants
    def with_changes(self, *, fluid: Fluid | None = None, nodes: Iterable[Node] | None = None,
                     elements: Iterable[Element] | None = None, name: str | None = None) -> "Model":
        """A new model with some parts replaced (validated again).

        Parameters
        ----------
        fluid : Fluid, optional
        nodes : iterable of Node, optional
        elements : iterable of Pipe, Hose or Orifice, optional
        name : str, optional
            Each replaces the model's own when given.

        Returns
        -------
        Model
        """
        return Model(fluid if fluid is not None else self._fluid,
                     nodes if nodes is not None else self.nodes,
                     elements if elements is not None else self.elements,
                     name if name is not None else self._name)

    def replace(self, path: str, value: object) -> "Model":
        """A variant with one value changed, by dotted path.

        Parameters
        ----------
        path : str
            ``fluid.KEY``, ``materials.NAME.KEY``, ``sections.NAME.KEY``,
            ``nodes.NAME.KEY`` (``mass``), ``nodes.NAME.springs.DOF``,
            ``nodes.NAME.dampers.DOF``, ``nodes.NAME.accumulator.KEY``,
            ``elements.NAME.KEY`` (``resistance``, ...; the derived ``length``
            moves the nodes beyond the element along its axis; a bend's derived
            ``radius`` keeps its start, start tangent and angle and moves its
            end and the nodes beyond).  The keys
            are those of the parameter schema (:mod:`pipefsi.schema`,
            docs/model-format.md).
        value : float
            The new value, SI.

        Returns
        -------
        Model

        Raises
        ------
        ModelError
            An unknown path, item or key, or a value outside its range
            (naming the range and the reason).
        """
        from .variants import replace_path  # local import: variants builds on Model
        return replace_path(self, path, value)

    def _line_element(self, element: str, what: str) -> Pipe:
        """Line element ``element`` (pipe, hose or bend), or a ModelError naming ``what``
        an orifice does not have."""
        el = self.element(element)
        if not isinstance(el, Pipe):
            raise ModelError(f"element '{element}': an orifice has no {what}")
        return el

    def mean_velocity(self, element: str) -> float:
        """Mean velocity of the liquid [m/s] in line element ``element`` along its axis.

        Its own ``mean_velocity``, or the volume flows given at line ends
        (``Node.mean_inflow``) balanced through the network, divided by the
        element's liquid area (docs/flow.md#flows-at-line-ends).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self._line_element(element, "mean velocity")
        return self._velocities.get(element, el.mean_velocity)

    def effective_tension(self, element: str) -> float:
        """Static effective tension ``T_wall - p Af`` [N] of line element ``element``.

        From its ``mean_pressure``, ``mean_tension`` and ``axial_restraint``
        (:func:`pipefsi.elements.flow.effective_tension`; Païdoussis 1998,
        eq. (3.37)); 0 when all are absent, and for a bend, which takes no given
        tension (with flow its wall carries the turning flow's thrust:
        :meth:`steady_combined_force`, docs/flow.md#bends).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self._line_element(element, "axial tension")
        if isinstance(el, Bend) or (el.mean_pressure == 0.0 and el.mean_tension == 0.0):
            return 0.0
        from .elements.flow import effective_tension
        return effective_tension(el.section, el.mean_pressure, el.mean_tension,
                                 el.axial_restraint == "restrained")

    def outlet_end(self, element: str) -> int | None:
        """Which end of line element ``element`` is an outlet (0: start, 1: end), or None.

        An outlet is a line end (a node with one element) through which the
        mean flow leaves the network, as a free jet: there the node balance
        is on the total force, the jet taking its momentum flux away
        (docs/flow.md#ends).

        Parameters
        ----------
        element : str

        Returns
        -------
        int or None
        """
        V = self.mean_velocity(element)
        el = self.element(element)
        node = el.end if V > 0 else el.start if V < 0 else None
        if node is None or len(self.ends(node)) != 1:
            return None
        return 1 if V > 0 else 0

    def _balanced_velocities(self) -> dict[str, float]:
        """Element velocities from the nodes' mean inflows (empty if none is given)."""
        given = {nd.name: nd.mean_inflow for nd in self._nodes.values() if nd.mean_inflow != 0.0}
        if not given:
            return {}
        for name in given:
            if len(self.ends(name)) != 1:
                raise ModelError(f"node '{name}': 'mean_inflow' needs a line end (a node with "
                                 f"one element); this node joins {len(self.ends(name))}")
        moving = [el.name for el in self._elements.values()
                  if isinstance(el, Pipe) and el.mean_velocity != 0.0]
        if moving:
            raise ModelError(f"element '{moving[0]}': 'mean_velocity' is given and so are the "
                             f"nodes' 'mean_inflow' (node '{next(iter(given))}'); give one or the "
                             "other")
        total = sum(given.values())
        scale = max(abs(v) for v in given.values())
        if abs(total) > 1e-9 * scale:
            raise ModelError(f"model: the mean inflows at the line ends need to balance (sum 0; "
                             f"the liquid is incompressible in the mean): they sum to "
                             f"{total:.6g} m^3/s")
        names = list(self._nodes)
        els = list(self._elements.values())
        if len(els) != len(names) - 1:
            raise ModelError("model: the network has a loop, in which the mean inflows at the "
                             "line ends do not determine how the flow divides; give "
                             "'mean_velocity' on the elements instead")
        # a tree: B Q = inflow, B the node-element incidence (+1 at the start: the flow
        # along an element leaves its start node)
        row = {n: i for i, n in enumerate(names)}
        B = np.zeros((len(names), len(els)))
        for j, el in enumerate(els):
            B[row[el.start], j] += 1.0
            B[row[el.end], j] -= 1.0
        q = np.array([self._nodes[n].mean_inflow for n in names])
        Q = np.linalg.lstsq(B[1:], q[1:], rcond=None)[0]
        out = {}
        for el, Qe in zip(els, Q):
            if not isinstance(el, Pipe):
                continue
            Qe = 0.0 if abs(Qe) <= 1e-12 * scale else float(Qe)
            V = Qe / el.section.fluid_area
            out[el.name] = schema.check_value(f"element '{el.name}'", schema.parameter(
                "pipe", "mean_velocity"), V, "mean_velocity (from the mean inflows)")
        for nd in self._nodes.values():
            if len(self.ends(nd.name)) == 1:
                name = self.ends(nd.name)[0][0]
                if name in out:
                    self._validate_flow_end(nd, self._elements[name], out[name])
        return out

    # ------------------------------------------------------------ validation
    def _validate(self) -> None:
        if not self._nodes:
            raise ModelError("model: no nodes")
        if not self._elements:
            raise ModelError("model: no elements")
        if not any(isinstance(el, Pipe) for el in self._elements.values()):
            raise ModelError("model: no pipe or hose (orifices alone carry no waves)")
        for el in self._elements.values():
            o = f"element '{el.name}'"
            for key in ("start", "end"):
                nm = getattr(el, key)
                if nm not in self._nodes:
                    raise ModelError(f"{o}: unknown node {nm!r} in '{'from' if key == 'start' else 'to'}'; "
                                     f"nodes are: {', '.join(self._nodes)}")
            if el.start == el.end:
                raise ModelError(f"{o}: 'from' and 'to' are the same node {el.start!r}")
            d = float(np.linalg.norm(np.subtract(self._nodes[el.end].position,
                                                 self._nodes[el.start].position)))
            if isinstance(el, Orifice):
                if d > _POS_TOL:
                    raise ModelError(f"{o}: an orifice has no length; its nodes {el.start!r} and "
                                     f"{el.end!r} must be at the same position (they are {d:g} m apart)")
            else:
                if not isinstance(el.section, Section):
                    raise ModelError(f"{o}: 'section' must be a Section")
                if d <= _POS_TOL:
                    raise ModelError(f"{o}: zero length: nodes {el.start!r} and {el.end!r} "
                                     "are at the same position (a pipe or hose needs length > 0)")
                if isinstance(el, Bend):
                    self._validate_bend(el)
        # connectivity
        adj: dict[str, set[str]] = {n: set() for n in self._nodes}
        for el in self._elements.values():
            adj[el.start].add(el.end)
            adj[el.end].add(el.start)
        unused = [n for n, a in adj.items() if not a]
        if unused:
            raise ModelError(f"node '{unused[0]}': not connected to any element "
                             "(every node must belong to an element)")
        first = next(iter(self._nodes))
        seen = {first}
        stack = [first]
        while stack:
            for nb in adj[stack.pop()]:
                if nb not in seen:
                    seen.add(nb)
                    stack.append(nb)
        if len(seen) != len(self._nodes):
            rest = [n for n in self._nodes if n not in seen]
            raise ModelError(f"model: disconnected parts: nodes {', '.join(rest)} are not "
                             f"connected to node '{first}'")
        for nd in self._nodes.values():
            n_ends = len(self.ends(nd.name))
            if n_ends == 1 and nd.fluid is None:
                raise ModelError(f"node '{nd.name}': a line end must say its liquid condition: "
                                 "fluid = \"closed\" or \"open\"")
            if n_ends > 1 and nd.fluid is not None:
                raise ModelError(f"node '{nd.name}': 'fluid' applies only at a line end (a node "
                                 f"with one element), this node joins {n_ends}")
            if nd.accumulator is not None and nd.fluid == "open":
                raise ModelError(f"node '{nd.name}': an accumulator at an open end (P = 0) has "
                                 "no effect; remove one of them")
            if n_ends == 1:
                self._validate_flow_end(nd, self._elements[self.ends(nd.name)[0][0]])

    def steady_wall_tension(self, element: str) -> float:
        """Steady axial tension of the wall [N] of line element ``element``.

        A straight line: ``T_e + p Af`` (:meth:`effective_tension`: the given
        ``mean_tension`` with the pressure's Poisson part).  A bend with flow:
        ``p Af + rho_f Af V^2``, its membrane steady state, in which the wall
        carries the turning flow's thrust (docs/flow.md#bends).  A bend at
        rest: 0 (its wall is taken to carry no steady force).

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self._line_element(element, "wall tension")
        Af = el.section.fluid_area
        if isinstance(el, Bend):
            V = self.mean_velocity(element)
            return 0.0 if V == 0.0 else el.mean_pressure * Af + self.fluid.density * Af * V ** 2
        return self.effective_tension(element) + el.mean_pressure * Af

    def steady_combined_force(self, element: str) -> float:
        """Steady combined force ``T_wall - p Af - rho_f Af V^2`` [N] of line element ``element``.

        The wall's steady tension (:meth:`steady_wall_tension`) less the
        liquid's pressure force and momentum flux (Païdoussis 1998, vol. 1,
        sec. 6.2: ``Pi_0``): ``T_e - rho_f Af V^2`` for a straight line, 0 for
        a bend with flow, ``-p Af`` for a bend at rest.

        Parameters
        ----------
        element : str

        Returns
        -------
        float
        """
        el = self._line_element(element, "combined force")
        Af = el.section.fluid_area
        V = self.mean_velocity(element)
        return (self.steady_wall_tension(element) - el.mean_pressure * Af
                - self.fluid.density * Af * V ** 2)

    def _rigid_groups(self) -> dict[str, tuple[str, ...]]:
        """Each node's group of nodes joined by orifices (one massless rigid body)."""
        parent = {n: n for n in self._nodes}

        def root(n):
            while parent[n] != n:
                n = parent[n]
            return n
        for el in self._elements.values():
            if isinstance(el, Orifice):
                parent[root(el.start)] = root(el.end)
        groups: dict[str, list[str]] = {}
        for n in self._nodes:
            groups.setdefault(root(n), []).append(n)
        return {n: tuple(groups[root(n)]) for n in self._nodes}

    def _check_bend_steady_states(self) -> None:
        """The membrane steady state of the bends with flow, checked at their end nodes.

        At each end node of such a bend (with the nodes an orifice joins to it:
        one rigid body) the steady combined forces of the lines there, less the
        components that the node's fixed translations take, must balance to
        :data:`STEADY_BALANCE_TOL` of the largest thrust ``|p| Af + rho_f Af V^2``
        of the bends there; else one :class:`~pipefsi.errors.SteadyStateWarning`
        per node.  A bend whose flow leaves the network at a free line end is
        refused (docs/flow.md#bends).
        """
        bends = [el for el in self._elements.values()
                 if isinstance(el, Bend) and self.mean_velocity(el.name) != 0.0]
        if not bends:
            return
        groups = self._rigid_groups()
        seen = set()
        for el in bends:
            for node in (el.start, el.end):
                if groups[node] in seen:
                    continue
                seen.add(groups[node])
                self._check_steady_balance(node, groups[node])

    def _check_steady_balance(self, node: str, group: tuple[str, ...]) -> None:
        """One end node of a bend with flow (:meth:`_check_bend_steady_states`)."""
        held = {d for n in group for d in self._nodes[n].fixed} & {"ux", "uy", "uz"}
        if len(held) == 3:
            return                                      # the support takes the thrust
        free = ", ".join(d for d in ("ux", "uy", "uz") if d not in held)
        ends = [(name, sign) for n in group for name, sign in self.ends(n)
                if isinstance(self._elements[name], Pipe)]
        flowing = [name for name, _ in ends if isinstance(self._elements[name], Bend)
                   and self.mean_velocity(name) != 0.0]
        where = f"node '{node}'" + (f" (with {', '.join(n for n in group if n != node)}, "
                                    "joined by an orifice)" if len(group) > 1 else "")
        if len(ends) == 1:
            raise ModelError(
                f"{where}: bend '{flowing[0]}' carries a mean flow out of the network here, "
                f"and {free} are free; the jet's thrust would bend it in the steady state, "
                "which is not modelled (docs/flow.md#bends): fix ux, uy and uz here, or end "
                "the line with a straight pipe")
        pi0 = {name: self.steady_combined_force(name) for name, _ in ends}
        total = np.zeros(3)
        for name, sign in ends:
            s = 0.0 if sign > 0 else self.length(name)
            outward = sign * self.frame(name, s)[:, 2]   # into the element, away from the node
            total += pi0[name] * outward
        for d in held:                                   # the support's share
            total["xyz".index(d[1])] = 0.0
        thrust = 0.0
        for n in flowing:
            el = self._elements[n]
            Af = el.section.fluid_area
            thrust = max(thrust, abs(el.mean_pressure) * Af
                         + self.fluid.density * Af * self.mean_velocity(n) ** 2)
        if np.linalg.norm(total) <= STEADY_BALANCE_TOL * thrust:
            return
        fix = [f"mean_tension = {self._elements[n].mean_tension - pi0[n]:.6g} N on '{n}'"
               for n, _ in ends if not isinstance(self._elements[n], Bend) and pi0[n] != 0.0]
        many = len(flowing) > 1
        warnings.warn(SteadyStateWarning(
            f"{where}: bend{'s' if many else ''} {', '.join(repr(n) for n in flowing)} "
            f"{'are' if many else 'is'} modelled about the membrane steady state (wall "
            "tension p Af + rho_f Af V^2), but the steady combined forces T_wall - p Af - "
            f"rho_f Af V^2 of the lines here leave {np.linalg.norm(total):.4g} N unbalanced "
            f"along the free {free} (docs/flow.md#bends); fix these translations here, or "
            "give the straight lines here the effective tension rho_f Af V^2"
            + (f" ({', '.join(fix)})" if fix else "")), stacklevel=4)

    def _validate_flow_end(self, nd: "Node", el, velocity: float | None = None) -> None:
        """An inlet of an element with flow must hold its translations (docs/flow.md#ends).

        At an inlet -- a line end through which the liquid enters the
        network -- the momentum the incoming liquid brings depends on what
        feeds it, which the model does not describe; a free or sprung inlet
        is refused rather than answered wrongly.  (An outlet, where the
        liquid leaves as a free jet, may move: the jet takes its momentum
        flux away.)
        """
        if not isinstance(el, Pipe):
            return
        V = el.mean_velocity if velocity is None else velocity
        inlet = (el.start if V > 0 else el.end) if V != 0.0 else None
        if inlet != nd.name:
            return
        free = [d for d in ("ux", "uy", "uz") if d not in nd.fixed]
        if free:
            raise ModelError(
                f"node '{nd.name}': the mean flow of element '{el.name}' (mean velocity "
                f"{V:g} m/s) enters the network here, with {', '.join(free)} free; the "
                "momentum of the incoming liquid at a moving inlet is not modelled "
                "(docs/flow.md#ends): fix ux, uy and uz at an inlet")

    def _validate_bend(self, el: "Bend") -> None:
        o = f"element '{el.name}'"
        c = np.array(el.center)
        a = np.array(self._nodes[el.start].position) - c
        b = np.array(self._nodes[el.end].position) - c
        ra, rb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
        if abs(ra - rb) > 1e-6 * max(ra, rb) + _POS_TOL:
            raise ModelError(f"{o}: 'center': unequal radii: 'from' node {el.start!r} is {ra:.6g} m and "
                             f"'to' node {el.end!r} {rb:.6g} m from 'center' (a bend needs both "
                             "at the same distance)")
        if ra <= _POS_TOL:
            raise ModelError(f"{o}: 'center' coincides with node {el.start!r} (radius 0)")
        cosang = float(a @ b) / (ra * rb)
        if np.linalg.norm(np.cross(a, b)) <= 1e-9 * ra * rb or cosang < -1.0 + 1e-9:
            raise ModelError(f"{o}: 'center': the arc angle must be below 180 degrees (its plane is not "
                             "defined otherwise); split the bend in two")
        if isinstance(el.flexibility_factor, str):
            if el.section.material.hoop_modulus is not None:
                raise ModelError(f"{o}: 'flexibility_factor' = {el.flexibility_factor!r} is a rule "
                                 "for metallic (isotropic) pipe; section "
                                 f"{el.section.name!r} has an orthotropic wall (hoop_modulus "
                                 "given): give the factor as a number >= 1")
            self.flexibility(el.name)   # rule applicable to this geometry (raises otherwise)

    def __repr__(self) -> str:
        return (f"Model(name={self._name!r}, {len(self._nodes)} nodes, "
                f"{len(self._elements)} elements)")

"""The model parameters: one declarative table, the only home of their keys, units and ranges.

Each :class:`Parameter` says who owns it (the fluid, a material, a
section, a node, an accumulator, an element), its key in the model file
(and in dotted parameter paths), its unit kind (:data:`pipefsi.units.UNIT_KINDS`),
its default, the range it may take with the reason, and a one-line doc.
Relations between parameters of one owner (a precharge against the mean
pressure, a wall thickness against the radius) are :class:`Rule` entries.

Everything else reads this table:

* the dataclasses of :mod:`pipefsi.materials`, :mod:`pipefsi.model` and
  :mod:`pipefsi.elements.point` coerce and check their values with
  :func:`apply` (an error names the range and the reason; a value that is
  possible but unusual, such as a Poisson ratio above 0.5 on an orthotropic
  hose wall, gives a :class:`~pipefsi.errors.RangeWarning`);
* :mod:`pipefsi.io.modelfile` reads and writes the model file from it;
* :func:`resolve` parses a dotted path (``materials.steel.youngs_modulus``)
  for :meth:`pipefsi.Model.replace`, :mod:`pipefsi.variants` and the studies;
* ``docs/model-format.md`` holds the tables of :func:`markdown`
  (``python -m pipefsi.schema docs/model-format.md`` rewrites them; a test
  checks them).

A new model parameter is one entry here plus its physics (docs/develop.md,
"Adding a model parameter").
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .errors import ModelError, RangeWarning

__all__ = ["REQUIRED", "Bound", "Parameter", "Rule", "Owner", "Target", "OWNERS", "PARAMETERS",
           "RULES", "parameters", "parameter", "rules", "resolve", "apply", "check_value",
           "variable_keys", "markdown"]


class _Required:
    def __repr__(self) -> str:
        return "REQUIRED"


#: default of a parameter that must be given
REQUIRED: Any = _Required()

INF = math.inf


@dataclass(frozen=True)
class Bound:
    """An allowed interval ``low (<|<=) x (<|<=) high`` and the reason for it.

    Parameters
    ----------
    low, high : float
        Ends of the interval (``-inf``, ``inf`` for none).
    low_closed, high_closed : bool
        Whether the end itself is allowed.
    reason : str
        Why the value must lie there (shown in the error or warning).
    """

    low: float = -INF
    high: float = INF
    low_closed: bool = False
    high_closed: bool = False
    reason: str = ""

    def contains(self, v: float) -> bool:
        """Whether ``v`` lies in the interval.

        Parameters
        ----------
        v : float

        Returns
        -------
        bool
        """
        lo = v >= self.low if self.low_closed else v > self.low
        hi = v <= self.high if self.high_closed else v < self.high
        return bool(lo and hi)

    def text(self, name: str = "x") -> str:
        """The interval as an inequality: ``1 <= n <= 1.66667``, ``density > 0``.

        Parameters
        ----------
        name : str
            The name of the variable.

        Returns
        -------
        str
        """
        lo = "<=" if self.low_closed else "<"
        hi = "<=" if self.high_closed else "<"
        if self.low > -INF and self.high < INF:
            return f"{self.low:g} {lo} {name} {hi} {self.high:g}"
        if self.low > -INF:
            return f"{name} {'>=' if self.low_closed else '>'} {self.low:g}"
        if self.high < INF:
            return f"{name} {hi} {self.high:g}"
        return f"any finite {name}"


def _positive(reason: str) -> Bound:
    return Bound(0.0, reason=reason)


def _not_negative(reason: str) -> Bound:
    return Bound(0.0, low_closed=True, reason=reason)


@dataclass(frozen=True)
class Parameter:
    """One model parameter.

    Parameters
    ----------
    owner : str
        The object it belongs to, a key of :data:`OWNERS`.
    key : str
        Its key in the model file and in parameter paths.
    unit_kind : str or None
        Unit kind (:data:`pipefsi.units.UNIT_KINDS`); None for text and structure.
    default : object
        :data:`REQUIRED`, ``None`` (absent: derived or not used) or a value.
    doc : str
        One line for the reference tables.
    bound : Bound, optional
        Values outside are an error (:class:`~pipefsi.errors.ModelError`).
    usual : Bound, optional
        Values outside are possible but unusual: a
        :class:`~pipefsi.errors.RangeWarning`.
    form : str
        ``"number"``, ``"text"`` (one of ``choices``), ``"name"``,
        ``"vector"`` (three lengths), ``"dofs"`` (list of DOFs),
        ``"dof_table"`` (DOF -> number, kinds by ``dof_unit_kinds``),
        ``"tensor"``, ``"table"`` (a sub-table), ``"reference"`` (the name of
        another table), ``"viscoelastic"`` (a key of a material's causal
        model, :mod:`pipefsi.viscoelastic`: its kind, a list of numbers or a
        number; not a path), ``"derived"`` (not in the file; a path only) or
        ``"shorthand"`` (a file key that rewrites the model as it is read, such
        as a node's ``bend_radius``; no attribute of its own).
    choices : tuple of str
        Allowed texts of a ``"text"`` parameter.
    dof_unit_kinds : (str, str), optional
        Unit kinds of translational and rotational DOFs of a ``"dof_table"``.
    attr : str, optional
        Attribute of the owner's Python object (default: ``key``).
    in_use : callable(obj, fluid) -> float, optional
        The value in use when the key is absent (a derived default).
    excludes : tuple of str
        Keys that setting this one clears (``wall_thickness`` clears
        ``outer_diameter``).
    """

    owner: str
    key: str
    unit_kind: str | None
    default: Any
    doc: str
    bound: Bound | None = None
    usual: Bound | None = None
    form: str = "number"
    choices: tuple[str, ...] = ()
    dof_unit_kinds: tuple[str, str] | None = None
    attr: str = ""
    in_use: Callable[[Any, Any], float] | None = field(default=None, compare=False)
    excludes: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not self.attr:
            object.__setattr__(self, "attr", self.key)

    @property
    def required(self) -> bool:
        """Whether the parameter must be given."""
        return self.default is REQUIRED

    @property
    def variable(self) -> bool:
        """Whether a dotted path may vary it (a number, one per path)."""
        return self.form in ("number", "dof_table", "derived")

    @property
    def in_file(self) -> bool:
        """Whether it is a key of the model file."""
        return self.form != "derived"


@dataclass(frozen=True)
class Rule:
    """A relation between parameters of one owner.

    Parameters
    ----------
    owner : str
    keys : tuple of str
        The parameters it relates (named in the message).
    holds : callable(values) -> bool
        True when the relation is satisfied; ``values`` maps each key of the
        owner to its value (None when absent).
    text : str
        The relation in words (shown in messages and in the reference).
    reason : str
        Why.
    warning : bool
        A :class:`~pipefsi.errors.RangeWarning` instead of an error.
    """

    owner: str
    keys: tuple[str, ...]
    holds: Callable[[Mapping[str, Any]], bool] = field(compare=False)
    text: str
    reason: str
    warning: bool = False


@dataclass(frozen=True)
class Owner:
    """A kind of object that owns parameters.

    Parameters
    ----------
    name : str
    table : str
        Its table in the model file.
    path : str
        The start of its dotted parameter paths.
    doc : str
    """

    name: str
    table: str
    path: str
    doc: str


OWNERS: dict[str, Owner] = {o.name: o for o in (
    Owner("fluid", "[fluid]", "fluid", "the liquid in every line (required)"),
    Owner("material", "[materials.NAME]", "materials.NAME", "a wall material"),
    Owner("section", "[sections.NAME]", "sections.NAME", "a pipe or hose cross-section"),
    Owner("node", "[[nodes]]", "nodes.NAME", "one table per node"),
    Owner("accumulator", "[nodes.accumulator]", "nodes.NAME.accumulator",
          "a gas accumulator on the node defined just above"),
    Owner("element", "[[elements]]", "elements.NAME", "one table per element: the keys of all"),
    Owner("pipe", "[[elements]]", "elements.NAME", "keys of a pipe or hose"),
    Owner("bend", "[[elements]]", "elements.NAME", "keys of a bend besides those of a pipe "
          "(docs/bends.md)"),
    Owner("orifice", "[[elements]]", "elements.NAME", "keys of an orifice"),
)}

_DENSITY = "a mass density is positive"
_MODULUS = "a stable wall resists deformation: a modulus is positive"
_LOSS = "a passive material does not create energy: a loss factor is not negative"
_LOSS_USUAL = ("above 1, beyond the most lossy elastomers; check that it is not given in "
               "per cent")
_LENGTH = "a size is positive"
_STRENGTH = "a passive wall does not create energy: a relaxation strength is not negative"
_TIME = "a relaxation or retardation time is positive"


def _number(owner, key, unit_kind, default, doc, bound=None, usual=None, **kw) -> Parameter:
    return Parameter(owner, key, unit_kind, default, doc, bound, usual, **kw)


#: every model parameter, in the order of the model file
PARAMETERS: tuple[Parameter, ...] = (
    # ---------------------------------------------------------------- fluid
    _number("fluid", "density", "density", REQUIRED, "liquid density", _positive(_DENSITY)),
    _number("fluid", "bulk_modulus", "pressure", REQUIRED,
            "bulk modulus of the liquid alone (the section adds the wall's compliance)",
            _positive("a stable liquid resists compression")),
    _number("fluid", "viscosity", "viscosity", 0.0,
            "dynamic viscosity; with it, laminar wall friction (Womersley)",
            _not_negative("viscous dissipation is not negative (second law)")),
    Parameter("fluid", "friction", None, "laminar",
              '`"laminar"` (exact frequency-dependent laminar friction) or `"none"`',
              form="text", choices=("laminar", "none")),
    _number("fluid", "loss_factor", "dimensionless", 0.0,
            "loss factor of the bulk modulus, `K(1 + jη)`. A uniform damping ratio ζ: "
            "`loss_factor = 2ζ` here and on every material",
            _not_negative(_LOSS), Bound(high=1.0, high_closed=True, reason=_LOSS_USUAL)),
    # ------------------------------------------------------------- material
    _number("material", "density", "density", REQUIRED, "wall density", _positive(_DENSITY)),
    _number("material", "youngs_modulus", "pressure", REQUIRED, "(axial) Young's modulus `E`; with `viscoelastic` the instantaneous modulus `E0`",
            _positive(_MODULUS)),
    _number("material", "poisson_ratio", "dimensionless", REQUIRED,
            "Poisson's ratio ν (for orthotropic walls ν_zθ: hoop strain per axial strain)"),
    _number("material", "shear_modulus", "pressure", None,
            "shear modulus `G`; default `E / (2(1 + ν))`", _positive(_MODULUS),
            in_use=lambda m, fluid: m.shear),
    _number("material", "hoop_modulus", "pressure", None,
            "hoop modulus `E_θ` (orthotropic walls, hoses); default `youngs_modulus`",
            _positive(_MODULUS), in_use=lambda m, fluid: m.hoop),
    _number("material", "loss_factor", "dimensionless", 0.0,
            "structural loss factor η: moduli `E(1 + jη)` (not causal; see `viscoelastic`)",
            _not_negative(_LOSS), Bound(high=1.0, high_closed=True, reason=_LOSS_USUAL)),
    Parameter("material", "viscoelastic", None, None,
              "a causal wall model (docs/viscoelastic.md): every modulus times `φ(s) = E(s)/E0`; "
              "`youngs_modulus`, `shear_modulus`, `hoop_modulus` are then the instantaneous "
              "(high-frequency) moduli `E0`; not with `loss_factor`", form="viscoelastic",
              choices=("kelvin_voigt", "prony", "fractional_zener")),
    Parameter("material", "creep_compliances", "compliance", None,
              '`"kelvin_voigt"`: list of `J_k` of `J(t) = 1/E0 + Σ J_k (1 − e^(−t/τ_k))`',
              _not_negative(_STRENGTH), form="viscoelastic"),
    Parameter("material", "retardation_times", "time", None,
              '`"kelvin_voigt"`: list of `τ_k`, one per `J_k`', _positive(_TIME),
              form="viscoelastic"),
    Parameter("material", "relaxation_moduli", "pressure", None,
              '`"prony"`: list of `E_k` of `E(t) = E∞ + Σ E_k e^(−t/τ_k)`, `E∞ = youngs_modulus '
              '− Σ E_k`', _not_negative(_STRENGTH), form="viscoelastic"),
    Parameter("material", "relaxation_times", "time", None,
              '`"prony"`: list of `τ_k`, one per `E_k`', _positive(_TIME), form="viscoelastic"),
    Parameter("material", "relaxed_modulus", "pressure", None,
              '`"fractional_zener"`: `E∞` of `E(s) = (E∞ + E0 (sτ)^α)/(1 + (sτ)^α)`',
              Bound(0.0, reason="a solid wall keeps a positive relaxed modulus; at most "
                    "`youngs_modulus`"), form="viscoelastic"),
    Parameter("material", "relaxation_time", "time", None, '`"fractional_zener"`: `τ`',
              _positive(_TIME), form="viscoelastic"),
    Parameter("material", "fractional_order", "dimensionless", None,
              '`"fractional_zener"`: `α`', Bound(0.0, 1.0, high_closed=True,
                                               reason="above 1 the model is not passive"),
              form="viscoelastic"),
    # -------------------------------------------------------------- section
    _number("section", "inner_diameter", "length", REQUIRED, "bore",
            _positive("the bore holds the liquid")),
    _number("section", "wall_thickness", "length", None,
            "wall thickness `e` — or give `outer_diameter`", _positive(_LENGTH),
            in_use=lambda s, fluid: s.thickness, excludes=("outer_diameter",)),
    _number("section", "outer_diameter", "length", None, "outer diameter — or give "
            "`wall_thickness`", _positive(_LENGTH), in_use=lambda s, fluid: 2 * s.outer_radius,
            excludes=("wall_thickness",)),
    Parameter("section", "material", None, REQUIRED, "name of a `[materials.*]` table",
              form="reference"),
    _number("section", "shear_coefficient", "dimensionless", None,
            "Timoshenko shear coefficient κ; default Cowper's (hollow circle)",
            _positive("the shear stiffness κ G A of a wall is positive"),
            Bound(high=1.0, high_closed=True,
                  reason="the shear area of a solid section is at most its area"),
            in_use=lambda s, fluid: s.kappa),
    _number("section", "wave_speed", "velocity", None,
            "measured liquid wave speed; sets `Ke = ρf c²` (default: from the wall's "
            "compliance)", _positive("a wave speed is positive")),
    Parameter("section", "wall", None, "thick",
              '`"thick"` (Lamé) or `"thin"` (Tijsseling) axial block', form="text",
              choices=("thick", "thin")),
    # ----------------------------------------------------------------- node
    Parameter("node", "name", None, REQUIRED, "unique name", form="name"),
    Parameter("node", "position", "length", REQUIRED, "`[x, y, z]` in the global frame",
              form="vector"),
    Parameter("node", "fixed", None, (), "rigidly restrained DOFs: list of "
              "`ux uy uz rx ry rz`, or `\"all\"`", form="dofs"),
    Parameter("node", "springs", None, {}, "stiffness to ground per DOF, an inline table "
              "such as `{ uy = 1.0e5, rz = 20.0 }` [N/m, N m/rad]", form="dof_table",
              dof_unit_kinds=("stiffness", "rotational_stiffness"),
              bound=_not_negative("a spring to ground stores energy: a negative stiffness "
                                  "would make the support a source of instability")),
    Parameter("node", "dampers", None, {}, "viscous damping to ground per DOF, an inline "
              "table [N s/m, N m s/rad]", form="dof_table",
              dof_unit_kinds=("damping", "rotational_damping"),
              bound=_not_negative("a passive damper dissipates energy")),
    _number("node", "mass", "mass", 0.0, "concentrated mass", _not_negative("a mass is not "
                                                                             "negative")),
    Parameter("node", "inertia", "inertia", 0.0, "rotary inertia: number, `[Ixx, Iyy, Izz]` "
              "or 3×3 (global axes); positive semi-definite", form="tensor"),
    Parameter("node", "fluid", None, None, 'at a line end (a node with one element): '
              '`"closed"` (cap) or `"open"` (reservoir, P = 0); required there, not allowed '
              'elsewhere', form="text", choices=("closed", "open")),
    _number("node", "mean_inflow", "flow", 0.0,
            "mean volume flow of liquid entering the network here (negative: leaving); at "
            "line ends only; the flows are balanced through the network into each element's "
            "mean velocity (docs/flow.md#flows-at-line-ends)",
            Bound(-INF, INF, reason="a volume flow is a finite number")),
    Parameter("node", "accumulator", None, None, "a `[nodes.accumulator]` table", form="table"),
    Parameter("node", "bend_radius", "length", None, "corner shorthand: the sharp corner of "
              "two straight pipes here becomes a tangent arc of this radius (bends `NAME.b1`, "
              "`NAME.b2`; see below)", form="shorthand", bound=_positive(_LENGTH)),
    Parameter("node", "bend_flexibility_factor", "dimensionless", 1.0, "with `bend_radius`: "
              "the `flexibility_factor` of the corner's bends (a number or `\"B31.3\"`)",
              form="shorthand",
              bound=Bound(1.0, INF, True, reason="a bend is not stiffer than its straight pipe")),
    Parameter("node", "bend_mean_pressure", "pressure", 0.0, "with `bend_radius`: the "
              "`mean_pressure` of the corner's bends (for the rule's pressure correction)",
              form="shorthand", bound=_not_negative("the correction is for internal pressure")),
    # ---------------------------------------------------------- accumulator
    _number("accumulator", "precharge_pressure", "pressure", REQUIRED,
            "gas pre-charge pressure p0 (absolute)",
            _positive("the gas law needs an absolute pressure, which is positive")),
    _number("accumulator", "precharge_volume", "volume", REQUIRED, "gas volume at pre-charge V0",
            _positive("a gas volume is positive")),
    _number("accumulator", "mean_pressure", "pressure", REQUIRED,
            "mean line pressure p̄ (absolute) about which the gas is linearised",
            _positive("the gas law needs an absolute pressure, which is positive")),
    _number("accumulator", "polytropic_index", "dimensionless", 1.4,
            "polytropic index n of the gas (1.4: adiabatic nitrogen or air)",
            Bound(1.0, 5.0 / 3.0, True, True,
                  reason="a gas lies between isothermal (n = 1) and the adiabatic index of a "
                         "monatomic gas (n = 5/3)")),
    _number("accumulator", "neck_length", "length", None,
            "neck length (with `neck_diameter`): `Ln = ρf l / A`", _positive(_LENGTH)),
    _number("accumulator", "neck_diameter", "length", None, "neck diameter (with "
            "`neck_length`)", _positive(_LENGTH)),
    _number("accumulator", "neck_inertance", "inertance", None,
            "`Ln` directly, instead of the neck size; default from the size, else 0",
            _not_negative("the liquid in the neck has a mass that is not negative"),
            in_use=lambda a, fluid: a.inertance(fluid)),
    _number("accumulator", "neck_resistance", "resistance", None,
            "`Rn`; default laminar from the neck size and `viscosity`, `128 μ l/(π d⁴)`; "
            "else 0", _not_negative("a passive neck dissipates energy"),
            in_use=lambda a, fluid: a.resistance(fluid)),
    _number("accumulator", "mass", "mass", 0.0, "body mass, added to the node",
            _not_negative("a mass is not negative")),
    # ------------------------------------------------------------- elements
    Parameter("element", "type", None, REQUIRED, '`"pipe"`, `"hose"`, `"bend"` or `"orifice"`',
              form="text", choices=("pipe", "hose", "bend", "orifice"), attr="element_type"),
    Parameter("element", "name", None, None, "unique name (used in locations and parameter "
              "paths); default `E1`, `E2`, … by position", form="name"),
    Parameter("element", "from", None, REQUIRED, "start node; the local axis runs from "
              "`from` to `to`", form="reference", attr="start"),
    Parameter("element", "to", None, REQUIRED, "end node", form="reference", attr="end"),
    Parameter("pipe", "section", None, REQUIRED, "name of a `[sections.*]` table",
              form="reference"),
    Parameter("pipe", "length", "length", None, "path only (not a file key): the length of a "
              "pipe or hose; a new value moves the nodes beyond the element along its axis",
              form="derived", bound=_positive("a pipe or hose has a length"),
              in_use=None),
    _number("pipe", "mean_velocity", "velocity", 0.0,
            "mean velocity of the liquid along the axis (from `from` to `to`; negative "
            "against it): Coriolis, centrifugal and convective terms (docs/flow.md); in a "
            "bend about its membrane steady state (docs/flow.md#bends)",
            Bound(-INF, INF, reason="a velocity is a finite number"),
            Bound(-50.0, 50.0, True, True,
                  reason="liquid lines run well below 50 m/s; check the unit")),
    _number("pipe", "mean_pressure", "pressure", 0.0,
            "static mean gauge pressure `p̄` of the liquid (inside above outside). Pipe or "
            "hose: the pressurisation term of bending, with `axial_restraint` "
            "(docs/flow.md#pressurisation-and-tension); bend: the flexibility rule's "
            "pressure correction and, with flow, the steady wall tension (docs/flow.md#bends)",
            Bound(-101325.0, INF, True, reason="the absolute pressure of a liquid is not "
                  "negative (a gauge pressure against an atmospheric outside)")),
    _number("pipe", "mean_tension", "force", 0.0,
            "static axial tension `T̄` of the wall besides the Poisson part of the pressure "
            "(negative: compression); pipe or hose (docs/flow.md#pressurisation-and-tension)",
            Bound(-INF, INF, reason="a force is a finite number")),
    Parameter("pipe", "axial_restraint", None, None,
              '`"restrained"` (held axially at both ends, δ = 1: the pressure adds the wall '
              'tension `2ν p̄ Af`) or `"sliding"` (δ = 0); required with `mean_pressure` on a '
              "pipe or hose", form="text", choices=("restrained", "sliding")),
    Parameter("bend", "center", "length", REQUIRED, "centre of the arc `[x, y, z]`; both "
              "nodes at the same distance from it, angle below 180°", form="vector"),
    _number("bend", "flexibility_factor", "dimensionless", 1.0,
            'factor dividing both bending stiffnesses (ovalisation), or `"B31.3"` (isotropic '
            "walls): `k = 1.65/h`, `h = T R/r2²`, with the pressure correction from "
            '`mean_pressure`; a number in parameter paths (the rule\'s value in use); `"B31J"` '
            "is refused (not implemented)",
            Bound(1.0, INF, True, reason="a bend is not stiffer than its straight pipe")),
    Parameter("bend", "radius", "length", None, "path only (not a file key): the bend radius; "
              "a new value keeps the start node, start tangent and angle and moves the end "
              "and the nodes beyond", form="derived", bound=_positive("a bend has a radius")),
    _number("orifice", "resistance", "resistance", None,
            "linear resistance `R`, `P_to = P_from − (R + jωL) Q` — or the operating point",
            _not_negative("a passive orifice dissipates energy"),
            in_use=lambda o, fluid: o.linear_resistance(fluid),
            excludes=("discharge_coefficient", "diameter", "mean_flow")),
    _number("orifice", "inertance", "inertance", 0.0, "inertance `L`",
            _not_negative("the liquid in the orifice has a mass that is not negative")),
    _number("orifice", "discharge_coefficient", "dimensionless", None,
            "operating point: `Cd` of `R = ρ Q̄/(Cd² A²)` (the turbulent law linearised)",
            _positive("a discharge coefficient is positive"),
            Bound(high=1.0, high_closed=True,
                  reason="above 1 the flow would exceed that of an ideal nozzle"),
            excludes=("resistance",)),
    _number("orifice", "diameter", "length", None, "operating point: orifice diameter",
            _positive(_LENGTH), excludes=("resistance",)),
    _number("orifice", "mean_flow", "flow", None, "operating point: mean volume flow `Q̄` "
            "(its sign is ignored)", _not_negative("the magnitude of a flow"),
            excludes=("resistance",)),
)


def _isotropic(v: Mapping[str, Any]) -> bool:
    """A wall is orthotropic when it states its own hoop modulus."""
    return v.get("hoop_modulus") is None


def _hoop_ratio(v: Mapping[str, Any]) -> float:
    eh = v.get("hoop_modulus")
    return v["youngs_modulus"] / eh if eh is not None else 1.0


#: relations between the parameters of one owner
RULES: tuple[Rule, ...] = (
    Rule("material", ("poisson_ratio",),
         lambda v: not _isotropic(v) or -1.0 < v["poisson_ratio"] <= 0.5,
         "-1 < poisson_ratio <= 0.5",
         "an isotropic wall (no hoop_modulus given) has positive bulk "
         "and shear moduli only there; an orthotropic (reinforced hose) wall gives its "
         "hoop_modulus"),
    Rule("material", ("poisson_ratio", "youngs_modulus", "hoop_modulus"),
         lambda v: _isotropic(v) or v["poisson_ratio"] ** 2 < _hoop_ratio(v),
         "poisson_ratio^2 < youngs_modulus / hoop_modulus",
         "the strain energy of an orthotropic wall must be positive (a positive-definite "
         "compliance)"),
    Rule("material", ("poisson_ratio",),
         lambda v: _isotropic(v) or -1.0 < v["poisson_ratio"] <= 0.5,
         "-1 < poisson_ratio <= 0.5",
         "the range of an isotropic solid; beyond it is possible for a fibre- or "
         "wire-reinforced (orthotropic) hose wall, rare otherwise: check the value",
         warning=True),
    Rule("section", ("wall_thickness", "outer_diameter"),
         lambda v: (v["wall_thickness"] is None) != (v["outer_diameter"] is None),
         "exactly one of 'wall_thickness' or 'outer_diameter'",
         "each gives the other"),
    Rule("section", ("outer_diameter", "inner_diameter"),
         lambda v: v["outer_diameter"] is None or v["outer_diameter"] > v["inner_diameter"],
         "outer_diameter > inner_diameter", "the wall has a thickness"),
    Rule("section", ("wall_thickness", "inner_diameter", "wall"),
         lambda v: v["wall"] != "thin" or 6 * _thickness(v) < v["inner_diameter"] + 2 * _thickness(v),
         "wall_thickness < outer_diameter / 6 (wall = \"thin\")",
         "the limit of thin-wall pressure formulas (ASME B31.3, 304.1.2); beyond it "
         "(e/Ri > 0.5) the thin-wall hoop compliance is far from Lamé's: use "
         "wall = \"thick\"",
         warning=True),
    Rule("section", ("wall_thickness", "inner_diameter"),
         lambda v: _thickness(v) >= 0.0025 * v["inner_diameter"],
         "wall_thickness >= 0.005 x inner radius",
         "a wall this thin has shell (ovalling) modes at low frequencies, which the beam "
         "model leaves out", warning=True),
    Rule("accumulator", ("mean_pressure", "precharge_pressure"),
         lambda v: v["mean_pressure"] >= v["precharge_pressure"],
         "mean_pressure >= precharge_pressure",
         "below the pre-charge the gas is not compressed and the accumulator holds no "
         "liquid: it is inactive"),
    Rule("accumulator", ("precharge_pressure", "mean_pressure"),
         lambda v: v["precharge_pressure"] >= 0.1 * v["mean_pressure"],
         "precharge_pressure >= 0.1 x mean_pressure",
         "a compression ratio above 10:1 exceeds that of bladder (about 4:1) and piston "
         "(about 10:1) accumulators; check that both pressures are absolute", warning=True),
    Rule("accumulator", ("neck_length", "neck_diameter"),
         lambda v: (v["neck_length"] is None) == (v["neck_diameter"] is None),
         "both 'neck_length' and 'neck_diameter', or neither", "together they give the neck"),
    Rule("accumulator", ("neck_length", "neck_inertance"),
         lambda v: v["neck_length"] is None or v["neck_inertance"] is None,
         "the neck size or 'neck_inertance', not both", "each gives the inertance"),
    Rule("orifice", ("resistance", "discharge_coefficient", "diameter", "mean_flow"),
         lambda v: (v["resistance"] is not None and all(
             v[k] is None for k in ("discharge_coefficient", "diameter", "mean_flow")))
         or (v["resistance"] is None and all(
             v[k] is not None for k in ("discharge_coefficient", "diameter", "mean_flow"))),
         "'resistance' [Pa s/m^3], or all of 'discharge_coefficient', 'diameter' and "
         "'mean_flow' (the operating point), not both", "each gives the resistance"),
)


def _thickness(v: Mapping[str, Any]) -> float:
    if v.get("wall_thickness") is not None:
        return v["wall_thickness"]
    return 0.5 * (v["outer_diameter"] - v["inner_diameter"])


_BY_OWNER: dict[str, dict[str, Parameter]] = {}
for _p in PARAMETERS:
    _BY_OWNER.setdefault(_p.owner, {})[_p.key] = _p
del _p


def parameters(owner: str) -> dict[str, Parameter]:
    """The parameters of ``owner`` by key, in file order.

    Parameters
    ----------
    owner : str
        A key of :data:`OWNERS`.

    Returns
    -------
    dict of str -> Parameter
    """
    return _BY_OWNER[owner]


def parameter(owner: str, key: str) -> Parameter:
    """The parameter ``key`` of ``owner``.

    Parameters
    ----------
    owner : str
        A key of :data:`OWNERS`.
    key : str

    Returns
    -------
    Parameter

    Raises
    ------
    KeyError
        There is none.
    """
    return _BY_OWNER[owner][key]


def rules(owner: str) -> tuple[Rule, ...]:
    """The relations between the parameters of ``owner``.

    Parameters
    ----------
    owner : str
        A key of :data:`OWNERS`.

    Returns
    -------
    tuple of Rule
    """
    return tuple(r for r in RULES if r.owner == owner)


# ------------------------------------------------------------------ checks
def check_value(label: str, p: Parameter, value: Any, key: str | None = None) -> float:
    """A number for parameter ``p``, checked against its range.

    Parameters
    ----------
    label : str
        The item, for messages (``"material 'steel'"``).
    p : Parameter
    value : object
        The value given (SI).
    key : str, optional
        The key to name (default ``p.key``; ``springs.uy`` for a DOF).

    Returns
    -------
    float

    Raises
    ------
    ModelError
        Not a finite number, or outside ``p.bound``; a value outside
        ``p.usual`` gives a :class:`~pipefsi.errors.RangeWarning`.
    """
    key = key or p.key
    try:
        if isinstance(value, bool):
            raise TypeError
        v = float(value)
    except (TypeError, ValueError):
        raise ModelError(f"{label}: '{key}' must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ModelError(f"{label}: '{key}' must be a finite number, got {value!r}")
    if p.bound is not None and not p.bound.contains(v):
        raise ModelError(f"{label}: '{key}' = {v:g} is outside {p.bound.text(key)}: "
                         f"{p.bound.reason}")
    if p.usual is not None and not p.usual.contains(v):
        warnings.warn(RangeWarning(f"{label}: '{key}' = {v:g} is outside the usual range "
                                   f"{p.usual.text(key)}: {p.usual.reason}"), stacklevel=4)
    return v


def apply(obj: Any, owner: str, label: str) -> None:
    """Coerce and check the parameters of a frozen dataclass of ``owner`` in place.

    Numbers become floats within their bounds, texts one of their choices,
    DOF tables (``springs``) are checked value by value, and the owner's
    :data:`RULES` are applied.  Called from ``__post_init__``.

    Parameters
    ----------
    obj : dataclass instance
        A Fluid, Material, Section, Node, Accumulator or Orifice.
    owner : str
        Its key in :data:`OWNERS`.
    label : str
        The item, for messages (``"section 'tube'"``).

    Raises
    ------
    ModelError
        With the label, the key, the range and the reason.
    """
    values: dict[str, Any] = {}
    for p in _BY_OWNER[owner].values():
        if not hasattr(obj, p.attr) or p.form not in ("number", "text", "dof_table"):
            continue
        v = getattr(obj, p.attr)
        if v is None:
            if p.required:
                raise ModelError(f"{label}: '{p.key}' is required")
        elif p.form == "number":
            v = check_value(label, p, v)
            object.__setattr__(obj, p.attr, v)
        elif p.form == "text":
            if v not in p.choices:
                raise ModelError(f"{label}: '{p.key}' must be "
                                 f"{' or '.join(repr(c) for c in p.choices)}, got {v!r}")
        values[p.key] = v
    for r in rules(owner):
        try:
            ok = r.holds(values)
        except (KeyError, TypeError):   # a key of the rule is absent: nothing to relate
            ok = True
        if ok:
            continue
        given = ", ".join(f"{k} = {values[k]:g}" for k in r.keys
                          if isinstance(values.get(k), float))
        msg = f"{label}: " + (f"{given}: " if given else "")
        if r.warning:
            warnings.warn(RangeWarning(f"{msg}outside the usual range {r.text}: {r.reason}"),
                          stacklevel=3)
        else:
            raise ModelError(f"{msg}need {r.text}: {r.reason}")


# ------------------------------------------------------------------ paths
@dataclass(frozen=True)
class Target:
    """What a dotted parameter path points at (:func:`resolve`).

    Parameters
    ----------
    path : str
        The path as given.
    owner : str
        ``fluid``, ``material``, ``section``, ``node``, ``accumulator``,
        ``pipe`` or ``orifice`` (for ``elements.NAME.KEY`` the owner the key
        belongs to).
    name : str or None
        The material, section, node or element name (None for the fluid).
    parameter : Parameter
    dof : str or None
        The DOF of a ``springs``/``dampers`` path.
    unit_kind : str
        Unit kind of the value (:data:`pipefsi.units.UNIT_KINDS`).
    """

    path: str
    owner: str
    name: str | None
    parameter: Parameter
    dof: str | None
    unit_kind: str


_PATHS = ("fluid.KEY, materials.NAME.KEY, sections.NAME.KEY, nodes.NAME.KEY, "
          "nodes.NAME.springs.DOF, nodes.NAME.dampers.DOF, nodes.NAME.accumulator.KEY or "
          "elements.NAME.KEY")
_ROTATIONS = ("rx", "ry", "rz")
_DOFS = ("ux", "uy", "uz", "rx", "ry", "rz")


def variable_keys(owner: str) -> list[str]:
    """Keys of ``owner`` that a dotted path may vary.

    Parameters
    ----------
    owner : str
        A key of :data:`OWNERS`.

    Returns
    -------
    list of str
    """
    return [k for k, p in _BY_OWNER[owner].items() if p.variable]


def resolve(path: str) -> Target:
    """Parse a dotted parameter path: its owner, item name, parameter, DOF and unit kind.

    Paths: ``fluid.KEY``, ``materials.NAME.KEY``, ``sections.NAME.KEY``,
    ``nodes.NAME.KEY``, ``nodes.NAME.springs.DOF``, ``nodes.NAME.dampers.DOF``,
    ``nodes.NAME.accumulator.KEY``, ``elements.NAME.KEY`` (a key of a pipe or
    hose, such as the derived ``length``, or of an orifice).

    Parameters
    ----------
    path : str

    Returns
    -------
    Target

    Raises
    ------
    ModelError
        An unknown path or key, or a key that is not a number that can be
        varied; the message lists what is allowed there.
    """
    parts = str(path).split(".")
    head = parts[0]
    owners: tuple[str, ...] = ()
    name = dof = None
    key = parts[-1]
    if head == "fluid" and len(parts) == 2:
        owners = ("fluid",)
    elif head in ("materials", "sections") and len(parts) == 3:
        owners, name = (("material",) if head == "materials" else ("section",)), parts[1]
    elif head == "nodes" and len(parts) == 4 and parts[2] in ("springs", "dampers"):
        owners, name, key, dof = ("node",), parts[1], parts[2], parts[3]
        if dof not in _DOFS:
            raise ModelError(f"parameter '{path}': unknown degree of freedom {dof!r}; allowed: "
                             f"{', '.join(_DOFS)}")
    elif head == "nodes" and len(parts) == 4 and parts[2] == "accumulator":
        owners, name = ("accumulator",), parts[1]
    elif head == "nodes" and len(parts) == 3:
        owners, name = ("node",), parts[1]
    elif head == "elements" and len(parts) == 3:
        owners, name = ("pipe", "bend", "orifice"), parts[1]
    if not owners:
        raise ModelError(f"parameter '{path}': unknown path; expected {_PATHS}")
    for o in owners:
        p = _BY_OWNER[o].get(key)
        if p is not None and p.variable and (dof is not None) == (p.form == "dof_table"):
            unit_kind = p.unit_kind if dof is None else p.dof_unit_kinds[dof in _ROTATIONS]
            return Target(str(path), o, name, p, dof, unit_kind)
    allowed = sorted({k for o in owners for k in variable_keys(o)
                      if _BY_OWNER[o][k].form != "dof_table"})
    if owners == ("node",):
        allowed += ["springs.DOF", "dampers.DOF"]
    known = any(key in _BY_OWNER[o] for o in owners)
    raise ModelError(f"parameter '{path}': " + (f"{key!r} is not a number that can be varied"
                     if known else f"unknown key {key!r}") + f"; allowed here: {', '.join(allowed)}")


# ------------------------------------------------------------------ reference
def _default_text(p: Parameter) -> str:
    if p.required:
        return "required"
    if p.default is None or p.default in ((), {}):
        return "–"
    if isinstance(p.default, str):
        return f'`"{p.default}"`'
    return f"{p.default:g}"


def _allowed_text(p: Parameter) -> str:
    out = []
    if p.choices:
        out.append(" or ".join(f'`"{c}"`' for c in p.choices))
    if p.bound is not None:
        out.append(f"`{p.bound.text(p.key)}`: {p.bound.reason}")
    if p.usual is not None:
        out.append(f"warning outside `{p.usual.text(p.key)}`: {p.usual.reason}")
    for r in rules(p.owner):
        if r.keys[0] == p.key:
            out.append(("warning outside " if r.warning else "") + f"`{r.text}`: {r.reason}")
    return "; ".join(out) or "–"


def _unit_text(p: Parameter) -> str:
    from .units import si_unit
    if p.dof_unit_kinds:
        return ", ".join(si_unit(k) for k in p.dof_unit_kinds)
    if p.unit_kind is None:
        return "–"
    return si_unit(p.unit_kind)


def markdown(owner: str) -> str:
    """The reference table of ``owner``'s parameters (Markdown), as in docs/model-format.md.

    Parameters
    ----------
    owner : str
        A key of :data:`OWNERS`.

    Returns
    -------
    str
    """
    rows = ["| key | unit | default | meaning | allowed |", "|---|---|---|---|---|"]
    for p in _BY_OWNER[owner].values():
        rows.append(f"| `{p.key}` | {_unit_text(p)} | {_default_text(p)} | {p.doc} | "
                    f"{_allowed_text(p)} |")
    return "\n".join(rows)


def update_document(text: str) -> str:
    """``text`` with every block ``<!-- schema: OWNER -->`` … ``<!-- /schema -->`` regenerated."""
    import re

    def block(m: re.Match) -> str:
        return f"{m.group(1)}\n{markdown(m.group(2))}\n{m.group(3)}"
    return re.sub(r"(<!-- schema: (\w+) -->)\n.*?\n(<!-- /schema -->)", block, text,
                  flags=re.S)


if __name__ == "__main__":   # python -m pipefsi.schema docs/model-format.md
    import sys
    from pathlib import Path
    for arg in sys.argv[1:]:
        doc = Path(arg)
        doc.write_text(update_document(doc.read_text(encoding="utf-8")), encoding="utf-8")

"""Model file format 1 (TOML), a thin layer over ``from_dict`` / ``to_dict``.

The contract is ``docs/model-format.md``; the full key reference is
``docs/model-format.md``.  Bare numbers are SI, strings with units are
converted by pint (:mod:`pipefsi.units`).  Every error names the file, the
table and the key, and what is allowed.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from ..elements.point import Accumulator, Orifice
from ..errors import ModelError
from ..materials import Fluid, Material, Section
from ..model import Hose, Model, Node, Pipe
from ..state import NODE_DOFS
from ..units import to_si

__all__ = ["from_dict", "to_dict", "load", "loads", "save", "dumps", "FORMAT"]

FORMAT = 1

# key -> unit kind, per table (the order is the order of writing)
_FLUID = {"density": "density", "bulk_modulus": "pressure", "viscosity": "viscosity",
          "friction": None, "loss_factor": "dimensionless"}
_MATERIAL = {"density": "density", "youngs_modulus": "pressure", "poisson_ratio": "dimensionless",
             "shear_modulus": "pressure", "hoop_modulus": "pressure",
             "loss_factor": "dimensionless"}
_SECTION = {"inner_diameter": "length", "wall_thickness": "length", "outer_diameter": "length",
            "material": None, "shear_coefficient": "dimensionless", "wave_speed": "velocity",
            "wall": None}
_NODE = {"name": None, "position": "length", "fixed": None, "springs": None, "dampers": None,
         "mass": "mass", "inertia": "inertia", "fluid": None, "accumulator": None}
_ACCUMULATOR = {"precharge_pressure": "pressure", "precharge_volume": "volume",
                "mean_pressure": "pressure", "polytropic_index": "dimensionless",
                "neck_length": "length", "neck_diameter": "length",
                "neck_inertance": "inertance", "neck_resistance": "resistance", "mass": "mass"}
_ELEMENT = {"type": None, "name": None, "from": None, "to": None, "section": None,
            "resistance": "resistance", "inertance": "inertance",
            "discharge_coefficient": "dimensionless", "diameter": "length",
            "mean_flow": "flow"}
_ORIFICE_ONLY = ("resistance", "inertance", "discharge_coefficient", "diameter", "mean_flow")
_TOP = ("pipefsi", "fluid", "materials", "sections", "nodes", "elements")
_TRANSLATIONAL = ("ux", "uy", "uz")


class _Ctx:
    """Builds messages ``FILE: [table] key: text``."""

    def __init__(self, source: str) -> None:
        self.source = source

    def at(self, table: str, key: str | None = None) -> str:
        return f"{self.source}: [{table}]" + (f" {key}" if key else "")

    def fail(self, table: str, key: str | None, text: str) -> ModelError:
        return ModelError(f"{self.at(table, key)}: {text}")


def _table(ctx: _Ctx, value: Any, table: str) -> dict:
    if not isinstance(value, dict):
        raise ctx.fail(table, None, f"must be a table, got {type(value).__name__}")
    return value


def _check_keys(ctx: _Ctx, d: dict, allowed, table: str) -> None:
    for k in d:
        if k not in allowed:
            raise ctx.fail(table, k, f"unknown key; allowed: {', '.join(allowed)}")


def _num(ctx: _Ctx, d: dict, key: str, kind: str, table: str, default=None, required=False):
    if key not in d:
        if required:
            raise ctx.fail(table, key, "is required")
        return default
    return to_si(d[key], kind, ctx.at(table, key))


def _text(ctx: _Ctx, d: dict, key: str, table: str, allowed=None, required=False, default=None):
    if key not in d:
        if required:
            raise ctx.fail(table, key, "is required" + (f"; one of {', '.join(allowed)}"
                                                         if allowed else ""))
        return default
    v = d[key]
    if not isinstance(v, str) or (allowed is not None and v not in allowed):
        hint = f"one of {', '.join(repr(a) for a in allowed)}" if allowed else "a string"
        raise ctx.fail(table, key, f"must be {hint}, got {v!r}")
    return v


def _dof_table(ctx: _Ctx, value: Any, table: str, key: str) -> dict[str, float]:
    if not isinstance(value, dict):
        raise ctx.fail(table, key, "must be an inline table such as { uy = 1.0e5 }")
    out = {}
    for dof, v in value.items():
        if dof not in NODE_DOFS:
            raise ctx.fail(table, f"{key}.{dof}", f"unknown degree of freedom; allowed: "
                                                  f"{', '.join(NODE_DOFS)}")
        if key == "springs":
            kind = "stiffness" if dof in _TRANSLATIONAL else "rotational_stiffness"
        else:
            kind = "damping" if dof in _TRANSLATIONAL else "rotational_damping"
        out[dof] = to_si(v, kind, ctx.at(table, f"{key}.{dof}"))
    return out


def from_dict(data: dict, source: str = "<model>") -> Model:
    """Build a :class:`Model` from the parsed contents of a format-1 file.

    Parameters
    ----------
    data : dict
        As returned by ``tomllib.loads``.
    source : str
        Name used in messages (the file path).

    Raises
    ------
    ModelError
        With ``source``, the table and the key.
    """
    ctx = _Ctx(source)
    if not isinstance(data, dict):
        raise ModelError(f"{source}: the model must be a TOML document")
    for k in data:
        if k not in _TOP:
            raise ModelError(f"{source}: unknown table [{k}]; allowed: {', '.join(_TOP)}")
    head = _table(ctx, data.get("pipefsi", {}), "pipefsi")
    _check_keys(ctx, head, ("format", "name"), "pipefsi")
    fmt = head.get("format", FORMAT)
    if fmt != FORMAT or isinstance(fmt, bool):
        raise ctx.fail("pipefsi", "format", f"this pipefsi reads format {FORMAT}, got {fmt!r}")
    name = _text(ctx, head, "name", "pipefsi", default="")
    if "fluid" not in data:
        raise ModelError(f"{source}: [fluid] is required (density, bulk_modulus)")
    fl = _table(ctx, data["fluid"], "fluid")
    _check_keys(ctx, fl, tuple(_FLUID), "fluid")
    fluid = _wrap(ctx, "fluid", lambda: Fluid(
        _num(ctx, fl, "density", "density", "fluid", required=True),
        _num(ctx, fl, "bulk_modulus", "pressure", "fluid", required=True),
        _num(ctx, fl, "viscosity", "viscosity", "fluid", default=0.0),
        _text(ctx, fl, "friction", "fluid", allowed=("laminar", "none"), default="laminar"),
        _num(ctx, fl, "loss_factor", "dimensionless", "fluid", default=0.0)))
    materials = {}
    for mname, md in _table(ctx, data.get("materials", {}), "materials").items():
        t = f"materials.{mname}"
        md = _table(ctx, md, t)
        _check_keys(ctx, md, tuple(_MATERIAL), t)
        materials[mname] = _wrap(ctx, t, lambda md=md, t=t, mname=mname: Material(
            _num(ctx, md, "density", "density", t, required=True),
            _num(ctx, md, "youngs_modulus", "pressure", t, required=True),
            _num(ctx, md, "poisson_ratio", "dimensionless", t, required=True),
            shear_modulus=_num(ctx, md, "shear_modulus", "pressure", t),
            hoop_modulus=_num(ctx, md, "hoop_modulus", "pressure", t),
            loss_factor=_num(ctx, md, "loss_factor", "dimensionless", t, default=0.0),
            name=mname))
    sections = {}
    for sname, sd in _table(ctx, data.get("sections", {}), "sections").items():
        t = f"sections.{sname}"
        sd = _table(ctx, sd, t)
        _check_keys(ctx, sd, tuple(_SECTION), t)
        mat = _text(ctx, sd, "material", t, required=True)
        if mat not in materials:
            raise ctx.fail(t, "material", f"unknown material {mat!r}; defined: "
                                          f"{', '.join(materials) or 'none'}")
        sections[sname] = _wrap(ctx, t, lambda sd=sd, t=t, sname=sname, mat=mat: Section(
            _num(ctx, sd, "inner_diameter", "length", t, required=True), materials[mat],
            wall_thickness=_num(ctx, sd, "wall_thickness", "length", t),
            outer_diameter=_num(ctx, sd, "outer_diameter", "length", t),
            shear_coefficient=_num(ctx, sd, "shear_coefficient", "dimensionless", t),
            wave_speed=_num(ctx, sd, "wave_speed", "velocity", t),
            wall=_text(ctx, sd, "wall", t, allowed=("thick", "thin"), default="thick"),
            name=sname))
    raw_nodes = data.get("nodes", [])
    if not isinstance(raw_nodes, list) or not raw_nodes:
        raise ModelError(f"{source}: [[nodes]] is required: one table per node with name and position")
    nodes = [_node(ctx, nd, i) for i, nd in enumerate(raw_nodes)]
    raw_els = data.get("elements", [])
    if not isinstance(raw_els, list) or not raw_els:
        raise ModelError(f"{source}: [[elements]] is required: one table per element")
    elements = [_element(ctx, ed, i, sections) for i, ed in enumerate(raw_els)]
    return _wrap(ctx, None, lambda: Model(fluid, nodes, elements, name=name))


def _wrap(ctx: _Ctx, table: str | None, build):
    """Run a constructor, prefixing its ModelError with the file (and table)."""
    try:
        return build()
    except ModelError as exc:
        msg = str(exc)
        if msg.startswith(ctx.source + ":"):
            raise
        raise ModelError(f"{ctx.source}: " + (f"[{table}] " if table else "") + msg) from None


def _node(ctx: _Ctx, nd: Any, i: int) -> Node:
    t0 = f"nodes #{i + 1}"
    nd = _table(ctx, nd, t0)
    name = nd.get("name")
    if not isinstance(name, str) or not name:
        raise ctx.fail(t0, "name", "is required: a non-empty string")
    t = f"nodes {name}"
    _check_keys(ctx, nd, tuple(_NODE), t)
    pos = nd.get("position")
    if not isinstance(pos, list) or len(pos) != 3:
        raise ctx.fail(t, "position", "is required: three coordinates [x, y, z] (m, or strings "
                                      "with units)")
    position = tuple(to_si(v, "length", ctx.at(t, f"position[{k}]")) for k, v in enumerate(pos))
    fixed = nd.get("fixed", [])
    if fixed == "all":
        fixed = list(NODE_DOFS)
    if isinstance(fixed, str):
        fixed = [fixed]
    if not isinstance(fixed, list) or not all(isinstance(f, str) for f in fixed):
        raise ctx.fail(t, "fixed", f"must be \"all\" or a list of {', '.join(NODE_DOFS)}")
    for f in fixed:
        if f not in NODE_DOFS:
            raise ctx.fail(t, "fixed", f"unknown degree of freedom {f!r}; allowed: "
                                       f"{', '.join(NODE_DOFS)} or \"all\"")
    springs = _dof_table(ctx, nd["springs"], t, "springs") if "springs" in nd else {}
    dampers = _dof_table(ctx, nd["dampers"], t, "dampers") if "dampers" in nd else {}
    inertia: Any = 0.0
    if "inertia" in nd:
        iv = nd["inertia"]
        if isinstance(iv, list):
            flat = iv if all(not isinstance(r, list) for r in iv) else [x for r in iv for x in (r if isinstance(r, list) else [r])]
            vals = [to_si(v, "inertia", ctx.at(t, "inertia")) for v in flat]
            if len(vals) not in (3, 9):
                raise ctx.fail(t, "inertia", "must be a number, [Ixx, Iyy, Izz] or a 3x3 matrix")
            inertia = np.array(vals).reshape(3, 3) if len(vals) == 9 else np.array(vals)
        else:
            inertia = to_si(iv, "inertia", ctx.at(t, "inertia"))
    acc = None
    if "accumulator" in nd:
        ta = f"{t} accumulator"
        ad = _table(ctx, nd["accumulator"], ta)
        _check_keys(ctx, ad, tuple(_ACCUMULATOR), ta)
        acc = _wrap(ctx, ta, lambda: Accumulator(
            _num(ctx, ad, "precharge_pressure", "pressure", ta, required=True),
            _num(ctx, ad, "precharge_volume", "volume", ta, required=True),
            _num(ctx, ad, "mean_pressure", "pressure", ta, required=True),
            polytropic_index=_num(ctx, ad, "polytropic_index", "dimensionless", ta, default=1.4),
            neck_length=_num(ctx, ad, "neck_length", "length", ta),
            neck_diameter=_num(ctx, ad, "neck_diameter", "length", ta),
            neck_inertance=_num(ctx, ad, "neck_inertance", "inertance", ta),
            neck_resistance=_num(ctx, ad, "neck_resistance", "resistance", ta),
            mass=_num(ctx, ad, "mass", "mass", ta, default=0.0), owner=f"node '{name}' accumulator"))
    return _wrap(ctx, t, lambda: Node(
        name, position, fixed=fixed, springs=springs, dampers=dampers,
        mass=_num(ctx, nd, "mass", "mass", t, default=0.0), inertia=inertia,
        fluid=_text(ctx, nd, "fluid", t, allowed=("closed", "open")), accumulator=acc))


def _element(ctx: _Ctx, ed: Any, i: int, sections: dict) -> Pipe | Orifice:
    t0 = f"elements #{i + 1}"
    ed = _table(ctx, ed, t0)
    name = ed.get("name", f"E{i + 1}")
    if not isinstance(name, str) or not name:
        raise ctx.fail(t0, "name", "must be a non-empty string")
    t = f"elements {name}"
    _check_keys(ctx, ed, tuple(_ELEMENT), t)
    kind = _text(ctx, ed, "type", t, allowed=("pipe", "hose", "orifice"), required=True)
    start = _text(ctx, ed, "from", t, required=True)
    end = _text(ctx, ed, "to", t, required=True)
    if kind == "orifice":
        for k in ("section",):
            if k in ed:
                raise ctx.fail(t, k, "an orifice has no section")
        return _wrap(ctx, t, lambda: Orifice(
            name, start, end, _num(ctx, ed, "resistance", "resistance", t),
            _num(ctx, ed, "inertance", "inertance", t, default=0.0),
            discharge_coefficient=_num(ctx, ed, "discharge_coefficient", "dimensionless", t),
            diameter=_num(ctx, ed, "diameter", "length", t),
            mean_flow=_num(ctx, ed, "mean_flow", "flow", t)))
    for k in _ORIFICE_ONLY:
        if k in ed:
            raise ctx.fail(t, k, f"only an orifice has '{k}'")
    sec = _text(ctx, ed, "section", t, required=True)
    if sec not in sections:
        raise ctx.fail(t, "section", f"unknown section {sec!r}; defined: "
                                     f"{', '.join(sections) or 'none'}")
    cls = Hose if kind == "hose" else Pipe
    return cls(name, start, end, sections[sec])


def loads(text: str, source: str = "<string>") -> Model:
    """Model from TOML text."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelError(f"{source}: not valid TOML: {exc}") from None
    return from_dict(data, source)


def load(path: str | Path) -> Model:
    """Model from a format-1 TOML file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ModelError(f"{p}: cannot read the model file: {exc.__class__.__name__}: "
                         f"{getattr(exc, 'strerror', None) or exc}") from None
    return loads(text, str(p))


# ------------------------------------------------------------------ writing
def to_dict(model: Model) -> dict:
    """The format-1 dictionary of ``model`` (SI numbers); ``from_dict`` inverts it."""
    out: dict[str, Any] = {"pipefsi": {"format": FORMAT}}
    if model.name:
        out["pipefsi"]["name"] = model.name
    fl = model.fluid
    out["fluid"] = {"density": fl.density, "bulk_modulus": fl.bulk_modulus}
    if fl.viscosity:
        out["fluid"]["viscosity"] = fl.viscosity
    if fl.friction != "laminar":
        out["fluid"]["friction"] = fl.friction
    if fl.loss_factor:
        out["fluid"]["loss_factor"] = fl.loss_factor
    mats: dict[str, dict] = {}
    secs: dict[str, dict] = {}
    sec_names: dict[int, str] = {}
    mat_names: dict[int, str] = {}
    for sec in model.sections:
        m = sec.material
        if id(m) not in mat_names:
            mname = _unique(m.name or "material", mats)
            mat_names[id(m)] = mname
            md = {"density": m.density, "youngs_modulus": m.youngs_modulus,
                  "poisson_ratio": m.poisson_ratio}
            for k in ("shear_modulus", "hoop_modulus"):
                if getattr(m, k) is not None:
                    md[k] = getattr(m, k)
            if m.loss_factor:
                md["loss_factor"] = m.loss_factor
            mats[mname] = md
        sname = _unique(sec.name or "section", secs)
        sec_names[id(sec)] = sname
        sd: dict[str, Any] = {"inner_diameter": sec.inner_diameter, "material": mat_names[id(m)]}
        if sec.wall_thickness is not None:
            sd["wall_thickness"] = sec.wall_thickness
        else:
            sd["outer_diameter"] = sec.outer_diameter
        for k in ("shear_coefficient", "wave_speed"):
            if getattr(sec, k) is not None:
                sd[k] = getattr(sec, k)
        if sec.wall != "thick":
            sd["wall"] = sec.wall
        secs[sname] = sd
    out["materials"] = mats
    out["sections"] = secs
    nodes = []
    for nd in model.nodes:
        d: dict[str, Any] = {"name": nd.name, "position": list(nd.position)}
        if nd.fixed:
            d["fixed"] = "all" if len(nd.fixed) == 6 else [x for x in NODE_DOFS if x in nd.fixed]
        if nd.springs:
            d["springs"] = dict(nd.springs)
        if nd.dampers:
            d["dampers"] = dict(nd.dampers)
        if nd.mass:
            d["mass"] = nd.mass
        if np.any(nd.inertia):
            I = np.asarray(nd.inertia)
            d["inertia"] = list(np.diag(I)) if np.allclose(I, np.diag(np.diag(I))) else I.tolist()
        if nd.fluid:
            d["fluid"] = nd.fluid
        if nd.accumulator is not None:
            a = nd.accumulator
            ad = {"precharge_pressure": a.precharge_pressure, "precharge_volume": a.precharge_volume,
                  "mean_pressure": a.mean_pressure, "polytropic_index": a.polytropic_index}
            for k in ("neck_length", "neck_diameter", "neck_inertance"):
                if getattr(a, k) is not None:
                    ad[k] = getattr(a, k)
            if a.neck_resistance is not None:
                ad["neck_resistance"] = a.neck_resistance
            if a.mass:
                ad["mass"] = a.mass
            d["accumulator"] = ad
        nodes.append(d)
    out["nodes"] = nodes
    els = []
    for el in model.elements:
        if isinstance(el, Orifice):
            e = {"type": "orifice", "name": el.name, "from": el.start, "to": el.end}
            for k in ("resistance", "discharge_coefficient", "diameter", "mean_flow"):
                if getattr(el, k) is not None:
                    e[k] = getattr(el, k)
            if el.inertance:
                e["inertance"] = el.inertance
        else:
            e = {"type": el.kind, "name": el.name, "from": el.start, "to": el.end,
                 "section": sec_names[id(el.section)]}
        els.append(e)
    out["elements"] = els
    return out


def _unique(name: str, taken: dict) -> str:
    if name not in taken:
        return name
    k = 2
    while f"{name}_{k}" in taken:
        k += 1
    return f"{name}_{k}"


def _val(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        f = float(v)
        if not math.isfinite(f):
            raise ValueError(f"cannot write non-finite number {f}")
        return repr(f)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_val(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__}")


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else _val(k)


def dumps(model: Model) -> str:
    """Format-1 TOML text of ``model`` (SI numbers, round-trips exactly)."""
    d = to_dict(model)
    lines = ["[pipefsi]"] + [f"{_key(k)} = {_val(v)}" for k, v in d["pipefsi"].items()]
    lines += ["", "[fluid]"] + [f"{_key(k)} = {_val(v)}" for k, v in d["fluid"].items()]
    for table in ("materials", "sections"):
        for name, td in d[table].items():
            lines += ["", f"[{table}.{_key(name)}]"] + [f"{_key(k)} = {_val(v)}" for k, v in td.items()]
    for nd in d["nodes"]:
        acc = nd.pop("accumulator", None)
        lines += ["", "[[nodes]]"] + [f"{_key(k)} = {_val(v)}" for k, v in nd.items()]
        if acc is not None:
            lines += ["", "[nodes.accumulator]"] + [f"{_key(k)} = {_val(v)}" for k, v in acc.items()]
    for ed in d["elements"]:
        lines += ["", "[[elements]]"] + [f"{_key(k)} = {_val(v)}" for k, v in ed.items()]
    return "\n".join(lines) + "\n"


def save(model: Model, path: str | Path, *, overwrite: bool = False) -> Path:
    """Write ``model`` to a format-1 TOML file; refuses to replace a file unless ``overwrite``."""
    p = Path(path)
    if p.exists() and not overwrite:
        raise ModelError(f"{p}: exists; not overwritten (use overwrite=True, or --force)")
    p.write_text(dumps(model), encoding="utf-8")
    return p

"""Model variants by dotted parameter path (``Model.replace``).

The same paths serve the model file, sweeps and the command line:
``fluid.density``, ``materials.steel.youngs_modulus``,
``sections.tube.wall_thickness``, ``nodes.N4.springs.uy``, ``nodes.B.mass``,
``nodes.A.accumulator.mean_pressure``, ``elements.V1.resistance`` and the
derived ``elements.H1.length``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .errors import ModelError
from .materials import Section

__all__ = ["replace_path", "damping_scaled"]


def _dc_replace(obj, key: str, value, path: str):
    names = {f.name for f in dataclasses.fields(obj) if f.init}
    if key not in names:
        raise ModelError(f"parameter '{path}': unknown key {key!r}; allowed: {', '.join(sorted(names))}")
    return dataclasses.replace(obj, **{key: value})


def _swap_sections(model, old_to_new: dict[int, Section]):
    els = []
    for el in model.elements:
        sec = getattr(el, "section", None)
        if sec is not None and id(sec) in old_to_new:
            el = dataclasses.replace(el, section=old_to_new[id(sec)])
        els.append(el)
    return model.with_changes(elements=els)


def _far_side(model, element: str) -> set[str]:
    """Nodes reachable from the element's end node without crossing it."""
    el = model.element(element)
    adj: dict[str, list[tuple[str, str]]] = {n.name: [] for n in model.nodes}
    for e in model.elements:
        if e.name == element:
            continue
        adj[e.start].append((e.end, e.name))
        adj[e.end].append((e.start, e.name))
    seen = {el.end}
    stack = [el.end]
    while stack:
        for nb, _ in adj[stack.pop()]:
            if nb not in seen:
                seen.add(nb)
                stack.append(nb)
    if el.start in seen:
        raise ModelError(f"parameter 'elements.{element}.length': element {element!r} lies in a "
                         "loop, so its length cannot change without distorting the loop")
    return seen


def replace_path(model, path: str, value):
    """Return a new model with the value at dotted ``path`` replaced (SI value)."""
    parts = path.split(".")
    head = parts[0]
    if head == "fluid" and len(parts) == 2:
        return model.with_changes(fluid=_dc_replace(model.fluid, parts[1], value, path))
    if head == "materials" and len(parts) == 3:
        mats = {id(s.material): s.material for s in model.sections if s.material.name == parts[1]}
        if not mats:
            raise ModelError(f"parameter '{path}': unknown material {parts[1]!r}")
        new = {}
        for s in model.sections:
            if id(s.material) in mats:
                new[id(s)] = dataclasses.replace(
                    s, material=_dc_replace(s.material, parts[2], value, path))
        return _swap_sections(model, new)
    if head == "sections" and len(parts) == 3:
        new = {}
        for s in model.sections:
            if s.name == parts[1]:
                if parts[2] == "wall_thickness":
                    new[id(s)] = dataclasses.replace(s, wall_thickness=value, outer_diameter=None)
                elif parts[2] == "outer_diameter":
                    new[id(s)] = dataclasses.replace(s, outer_diameter=value, wall_thickness=None)
                else:
                    new[id(s)] = _dc_replace(s, parts[2], value, path)
        if not new:
            raise ModelError(f"parameter '{path}': unknown section {parts[1]!r}")
        return _swap_sections(model, new)
    if head == "nodes" and len(parts) >= 3:
        nd = model.node(parts[1])
        key = parts[2]
        if key in ("springs", "dampers") and len(parts) == 4:
            d = dict(getattr(nd, key))
            d[parts[3]] = value
            new = dataclasses.replace(nd, **{key: d})
        elif key == "accumulator" and len(parts) == 4:
            if nd.accumulator is None:
                raise ModelError(f"parameter '{path}': node {nd.name!r} has no accumulator")
            new = dataclasses.replace(nd, accumulator=_dc_replace(nd.accumulator, parts[3], value, path))
        elif len(parts) == 3:
            new = _dc_replace(nd, key, value, path)
        else:
            raise ModelError(f"parameter '{path}': not a valid node path")
        return model.with_changes(nodes=[new if n.name == nd.name else n for n in model.nodes])
    if head == "elements" and len(parts) == 3:
        el = model.element(parts[1])
        if parts[2] == "length":
            if getattr(el, "section", None) is None:
                raise ModelError(f"parameter '{path}': an orifice has no length")
            L = float(value)
            if not L > 0:
                raise ModelError(f"parameter '{path}': length must be > 0, got {value!r}")
            shift = model.axis(el.name) * (L - model.length(el.name))
            far = _far_side(model, el.name)
            nodes = [dataclasses.replace(n, position=tuple(np.add(n.position, shift)))
                     if n.name in far else n for n in model.nodes]
            return model.with_changes(nodes=nodes)
        new = _dc_replace(el, parts[2], value, path)
        return model.with_changes(elements=[new if e.name == el.name else e for e in model.elements])
    raise ModelError(f"parameter '{path}': unknown path; expected fluid.KEY, materials.NAME.KEY, "
                     "sections.NAME.KEY, nodes.NAME.KEY or elements.NAME.KEY")


def damping_scaled(model, t: float):
    """The model with every dissipation scaled by ``t`` (0: conservative, 1: as given).

    Loss factors of the fluid and of every wall material, the fluid's
    viscosity (wall friction), dampers, accumulator neck resistances and
    orifice resistances.  The eigensolver follows the natural frequencies
    of the conservative model (``t = 0``) to the given one by continuation.
    """
    from .elements.point import Orifice
    t = float(t)
    fl = model.fluid
    fluid = dataclasses.replace(fl, loss_factor=fl.loss_factor * t, viscosity=fl.viscosity * t)
    mats: dict[int, object] = {}
    secs: dict[int, Section] = {}
    for sec in model.sections:
        mat = sec.material
        if id(mat) not in mats:
            mats[id(mat)] = dataclasses.replace(mat, loss_factor=mat.loss_factor * t)
        secs[id(sec)] = dataclasses.replace(sec, material=mats[id(mat)])
    nodes = []
    for nd in model.nodes:
        acc = nd.accumulator
        if acc is not None and acc.neck_resistance is not None:
            acc = dataclasses.replace(acc, neck_resistance=acc.neck_resistance * t)
        nodes.append(dataclasses.replace(nd, dampers={k: v * t for k, v in nd.dampers.items()},
                                         accumulator=acc))
    elements = []
    for el in model.elements:
        if isinstance(el, Orifice):
            el = dataclasses.replace(el, resistance=el.linear_resistance(fl) * t,
                                     discharge_coefficient=None, diameter=None, mean_flow=None)
        else:
            el = dataclasses.replace(el, section=secs[id(el.section)])
        elements.append(el)
    return model.with_changes(fluid=fluid, nodes=nodes, elements=elements)

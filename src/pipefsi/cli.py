"""The ``pipefsi`` command: check a model, natural frequencies, frequency response.

A thin shell over the public functions: it parses arguments, loads the
model file, calls the analysis, prints a table (or the JSON contract of
docs/model-format.md) and saves results and plots.  Every user error ends with
exit status 2 and one line on stderr; ``--debug`` shows the traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import json
import math
import sys
import warnings
from pathlib import Path

from . import __version__
from .errors import ModelError, PipefsiError, PipefsiWarning
from .progress import DelayedProgress, terminal_bar
from .units import to_si

__all__ = ["main", "DelayedProgress"]

EPILOG = """examples:
  pipefsi check examples/system1.toml
  pipefsi modes examples/system1.toml --fmax 300
  pipefsi modes examples/system1.toml --fmax "1 kHz" --json
  pipefsi frf examples/system1.toml --excite C2:fx --respond ACC:p --respond H1:ux \\
      --fmin 1 --fmax 300 --points 600 -o frf.nc --plot frf.png
  pipefsi report examples/system1.toml --fmax 300 --excite C2:fx --respond ACC:p -o report.html
"""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"pipefsi: error: {message} (see pipefsi {self.prog.split()[-1]} --help)\n"
                  if " " in self.prog else f"pipefsi: error: {message} (see pipefsi --help)\n")


def _freq(text: str, what: str) -> float:
    """A frequency [Hz] from a number or a string with a unit (``"1 kHz"``)."""
    return to_si(text, "frequency", f"command line: {what}")


class _OldSpelling(argparse.Action):
    """A deprecated spelling of an option: it works, with one warning line."""

    def __init__(self, option_strings, dest, new: str = "", **kwargs) -> None:
        self.new = new
        super().__init__(option_strings, dest, help=argparse.SUPPRESS, **kwargs)

    def __call__(self, parser, namespace, values, option_string=None) -> None:
        print(f"pipefsi: warning: {option_string} is deprecated; use {self.new}", file=sys.stderr)
        setattr(namespace, self.dest, True if self.nargs == 0 else values)


def add_overwrite_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--overwrite`` (``overwrite`` of the API; ``--force`` still works, deprecated).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The (sub)command.
    help : str
        Its help text.
    """
    parser.add_argument("--overwrite", action="store_true", help=help)
    parser.add_argument("--force", action=_OldSpelling, dest="overwrite", nargs=0,
                        new="--overwrite")


def add_damping_option(parser: argparse.ArgumentParser, help: str) -> None:
    """``--max-damping-ratio`` (``max_damping_ratio`` of the API; ``--max-damping``
    still works, deprecated).

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The (sub)command.
    help : str
        Its help text.
    """
    parser.add_argument("--max-damping-ratio", type=float, default=0.5, metavar="RATIO",
                        help=help)
    parser.add_argument("--max-damping", action=_OldSpelling, dest="max_damping_ratio",
                        type=float, new="--max-damping-ratio")


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="pipefsi", description="Vibration of liquid-filled piping networks with "
                "full fluid-structure interaction.", epilog=EPILOG,
                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"pipefsi {__version__}")
    p.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    c = sub.add_parser("check", help="validate a model file and print a summary")
    c.add_argument("model", help="model file (TOML, format 1)")
    m = sub.add_parser("modes", help="natural frequencies in a band")
    m.add_argument("model")
    m.add_argument("--fmax", required=True, help="upper frequency, Hz (or with unit)")
    m.add_argument("--fmin", default="0", help="lower frequency, Hz (default 0)")
    add_damping_option(m, "largest damping ratio searched for (damped models; default 0.5)")
    f = sub.add_parser("frf", help="frequency response to a unit harmonic excitation")
    f.add_argument("model")
    f.add_argument("--excite", required=True, metavar="NODE:DOF",
                   help="fx fy fz mx my mz (unit force/moment), q (unit volume flow), p (open end)")
    f.add_argument("--respond", required=True, action="append", metavar="LOCATION",
                   help="NODE:QTY or ELEMENT@DISTANCE:QTY; repeat for several")
    f.add_argument("--fmin", required=True)
    f.add_argument("--fmax", required=True)
    f.add_argument("--points", required=True, type=int)
    for s in (m, f):
        s.add_argument("--json", action="store_true", help="print the JSON result to stdout")
        s.add_argument("-o", "--output", metavar="FILE", help="save results (.csv, .json, .nc)")
        s.add_argument("--plot", metavar="FILE", help="save a figure (.png, .pdf, .svg)")
        add_overwrite_option(s, "replace existing output files")
    r = sub.add_parser("report", help="one self-contained HTML report: model, modes, "
                       "animated 3-D mode shapes, FRF",
                       description="Write one HTML file (works offline) with the model's tables "
                       "and 3-D layout, the natural frequencies, the animated mode shapes and, "
                       "with --excite and --respond, the frequency response.")
    r.add_argument("model")
    r.add_argument("--fmax", required=True, help="upper frequency, Hz (or with unit)")
    r.add_argument("--fmin", default="0", help="lower frequency, Hz (default 0)")
    add_damping_option(r, "largest damping ratio searched for (damped models; default 0.5)")
    r.add_argument("--excite", metavar="NODE:DOF", help="FRF: unit excitation (as for frf)")
    r.add_argument("--respond", action="append", metavar="LOCATION",
                   help="FRF: response location; repeat for several")
    r.add_argument("--points", type=int, default=600, help="FRF: frequencies (default 600)")
    r.add_argument("-o", "--output", required=True, metavar="FILE.html", help="the report")
    add_overwrite_option(r, "replace an existing report")
    for module in dict.fromkeys(_PLUGINS.values()):   # each module once, in order
        importlib.import_module(module).add_parser(sub)
    return p


# Commands that live in their own modules.  Each module has
# ``add_parser(subparsers)`` (adds its subcommands; ``_Parser`` is already the
# parser class) and ``run(args) -> int`` (dispatching on ``args.command``).
_PLUGINS = {
    "sweep": "pipefsi.studies.cli",
    "sensitivity": "pipefsi.studies.cli",
    "calibrate": "pipefsi.studies.cli",
    "verify": "pipefsi.verify.cli",
    "transient": "pipefsi.timedomain.cli",
    "fit-material": "pipefsi.materialfit_cli",
}


def _plugin(command: str):
    return importlib.import_module(_PLUGINS[command])


def _check_outputs(args) -> None:
    for attr in ("output", "plot"):
        path = getattr(args, attr, None)
        if path and Path(path).exists() and not args.overwrite:
            raise ModelError(f"{path}: exists; not overwritten (use --overwrite)")
    if getattr(args, "output", None) and Path(args.output).suffix not in (".csv", ".json", ".nc"):
        raise ModelError(f"{args.output}: unknown result format; use .csv, .json or .nc")
    if getattr(args, "plot", None) and Path(args.plot).suffix not in (".png", ".pdf", ".svg"):
        raise ModelError(f"{args.plot}: unknown figure format; use .png, .pdf or .svg")


def _cmd_check(args) -> int:
    from .io.modelfile import load
    model = load(args.model)
    n_pipe = sum(1 for e in model.elements if e.element_type in ("pipe", "hose"))
    bends = [e for e in model.elements if e.element_type == "bend"]
    length = sum(model.length(e.name) for e in model.elements)
    print(f"{args.model}: OK, '{model.name}': {len(model.nodes)} nodes, "
          f"{len(model.elements)} elements ({n_pipe} pipes/hoses"
          + (f", {len(bends)} bends" if bends else "") + f"), line length {length:.4g} m")
    for nd in model.nodes:
        parts = []
        if nd.fixed:
            parts.append("fixed " + ("all" if len(nd.fixed) == 6 else ",".join(sorted(nd.fixed))))
        if nd.springs:
            parts.append("springs " + ",".join(nd.springs))
        if nd.total_mass:
            parts.append(f"mass {nd.total_mass:g} kg")
        if nd.fluid:
            parts.append(f"{nd.fluid} end")
        if nd.accumulator:
            parts.append("accumulator")
        if nd.mean_inflow:
            parts.append(f"mean inflow {nd.mean_inflow:g} m^3/s")
        print(f"  node {nd.name:<8} {' '.join(f'{x:8.4g}' for x in nd.position)}  {'; '.join(parts)}")
    for el in bends:
        _print_bend(model, el)
    for el in model.elements:
        if el.element_type in ("pipe", "hose") and model.mean_velocity(el.name):
            print(f"  {el.element_type} {el.name:<8} {el.start} -> {el.end}: mean velocity "
                  f"{model.mean_velocity(el.name):.4g} m/s (docs/flow.md)")
        if el.element_type == "bend" and model.mean_velocity(el.name):
            print(f"  bend {el.name:<8} {el.start} -> {el.end}: mean velocity "
                  f"{model.mean_velocity(el.name):.4g} m/s, membrane steady state: wall tension "
                  f"{model.steady_wall_tension(el.name):.4g} N (docs/flow.md#bends)")
        if el.element_type in ("pipe", "hose") and (el.mean_pressure or el.mean_tension):
            print(f"  {el.element_type} {el.name:<8} {el.start} -> {el.end}: mean pressure "
                  f"{el.mean_pressure:.4g} Pa, mean tension {el.mean_tension:.4g} N, "
                  f"{el.axial_restraint or 'sliding'}: effective tension "
                  f"{model.effective_tension(el.name):.4g} N "
                  "(docs/flow.md#pressurisation-and-tension)")
    return 0


def _print_bend(model, el) -> None:
    """One line per bend: radius, angle, arc length and the flexibility factor in use."""
    R, L = model.radius(el.name), model.length(el.name)
    k = model.flexibility(el.name)
    rule = (f" ({el.flexibility_factor}" + (f", mean pressure {el.mean_pressure:g} Pa"
                                            if el.mean_pressure else "") + ")"
            if isinstance(el.flexibility_factor, str) else " (default 1: no ovalisation)"
            if k == 1.0 else "")
    print(f"  bend {el.name:<8} {el.start} -> {el.end}: radius {R:.4g} m, angle "
          f"{math.degrees(L / R):.4g} deg, arc {L:.4g} m, flexibility factor {k:.4g}{rule}")


def _modes_csv(ds) -> str:
    kinds = list(ds.energy_kind.values)
    rows = ["mode,frequency_hz,damping_ratio,kind," + ",".join(f"share_{k}" for k in kinds)]
    for i in range(ds.sizes["mode"]):
        rows.append(f"{i + 1},{ds.frequency.values[i]:.12g},{ds.damping_ratio.values[i]:.6g},"
                    f"{ds.kind.values[i]}," + ",".join(f"{x:.6g}" for x in ds.energy_share.values[i]))
    return "\n".join(rows) + "\n"


def _modes_json(ds) -> dict:
    return {"frequencies_hz": ds.frequency.values.tolist(),
            "damping_ratios": ds.damping_ratio.values.tolist(),
            "kinds": [str(k) for k in ds.kind.values],
            "rigid_body_modes": int(ds.attrs.get("n_rigid_body_modes", 0)),
            "energy_shares": {str(k): ds.energy_share.sel(energy_kind=k).values.tolist()
                              for k in ds.energy_kind.values}}


def _print_stability(st: dict, ds) -> None:
    """The divergence and flutter lines of ``pipefsi modes`` for a model with flow."""
    if st["divergence"] is None:
        print(f"stability (mean flow, static load): divergence not counted: {st['divergence_error']}")
    elif st["divergence"]:
        print(f"stability (mean flow, static load): DIVERGENCE: {st['divergence']} mode(s) have passed "
              "through 0 Hz (static buckling under the flow; docs/flow.md#stability)")
    else:
        print("stability (mean flow, static load): no divergence (no frequency has passed through 0 Hz)")
    if st["flutter"]:
        which = ", ".join(f"{i + 1} ({ds.frequency.values[i]:.4g} Hz, damping "
                          f"{ds.damping_ratio.values[i]:.3g})" for i in st["flutter"])
        print(f"stability (mean flow, static load): FLUTTER: mode(s) {which} have negative damping")
    elif st["divergence"] is not None:
        print("stability (mean flow, static load): no flutter in the band (no mode with negative damping)")


def _cmd_modes(args) -> int:
    from .analysis import natural_frequencies
    from .io.modelfile import load
    fmax = _freq(args.fmax, "--fmax")
    fmin = _freq(args.fmin, "--fmin")
    _check_outputs(args)
    model = load(args.model)
    bar = terminal_bar("natural frequencies", json_output=args.json)
    ds = natural_frequencies(model, f_max=fmax, f_min=fmin, max_damping_ratio=args.max_damping_ratio,
                             progress=bar)
    if bar is not None:
        bar.close()
    from .analysis import flow_stability, has_mean_flow, has_prestress
    stability = flow_stability(model, ds) if has_mean_flow(model) or has_prestress(model) \
        else None
    if args.json:
        out = _modes_json(ds)
        if stability is not None:
            out["stability"] = stability
        print(json.dumps(out))
    else:
        n_rigid = int(ds.attrs.get("n_rigid_body_modes", 0))
        print(f"{model.name or args.model}: {ds.sizes['mode']} natural frequencies in "
              f"[{fmin:g}, {fmax:g}] Hz"
              + (f", of which {n_rigid} rigid-body modes at 0 Hz (a mechanism: free "
                 "rigid motion)" if n_rigid else ""))
        print(f"{'mode':>4} {'f [Hz]':>12} {'damping':>9}  {'kind':<8} energy shares")
        for i in range(ds.sizes["mode"]):
            sh = ", ".join(f"{k} {v:.2f}" for k, v in zip(ds.energy_kind.values,
                                                          ds.energy_share.values[i]) if v >= 0.01)
            zeta = float(ds.damping_ratio.values[i])
            zeta = 0.0 if abs(zeta) < 5e-6 else zeta   # rounding noise prints as 0
            print(f"{i + 1:>4} {ds.frequency.values[i]:>12.4f} {zeta:>9.5f}"
                  f"  {ds.kind.values[i]:<8} {sh}")
        if stability is not None:
            _print_stability(stability, ds)
    _save(args, ds, _modes_csv)
    if args.plot:
        from . import plot
        plot.save(plot.modes_chart(ds), args.plot)
    return 0


def _frf_csv(ds) -> str:
    names = list(ds.data_vars)
    rows = ["frequency_hz," + ",".join(f"{n} re,{n} im" for n in names)]
    for i, f in enumerate(ds.frequency.values):
        rows.append(f"{f:.12g}," + ",".join(f"{ds[n].values[i].real:.12g},{ds[n].values[i].imag:.12g}"
                                            for n in names))
    return "\n".join(rows) + "\n"


def _frf_json(ds) -> dict:
    names = list(ds.data_vars)
    first = ds[names[0]].values
    return {"frequency_hz": ds.frequency.values.tolist(), "real": first.real.tolist(),
            "imag": first.imag.tolist(), "excite": ds.attrs.get("excite"),
            "responses": {n: {"real": ds[n].values.real.tolist(), "imag": ds[n].values.imag.tolist(),
                              "units": ds[n].attrs["units"]} for n in names}}


def _cmd_frf(args) -> int:
    import numpy as np

    from .analysis import frequency_response
    from .io.modelfile import load
    fmin = _freq(args.fmin, "--fmin")
    fmax = _freq(args.fmax, "--fmax")
    if args.points < 1:
        raise ModelError(f"command line: --points must be at least 1, got {args.points}")
    if not (0 <= fmin <= fmax):
        raise ModelError(f"command line: need 0 <= --fmin <= --fmax, got {fmin:g} and {fmax:g}")
    _check_outputs(args)
    model = load(args.model)
    f = np.linspace(fmin, fmax, args.points)
    bar = terminal_bar("frequency response", json_output=args.json, unit="frequencies")
    try:
        ds = frequency_response(model, f, excite=args.excite, respond=args.respond,
                                progress=bar)
    except ModelError as exc:
        raise ModelError(f"{args.model}: --excite {args.excite} / --respond: {exc}") from None
    finally:
        if bar is not None:
            bar.close()
    if args.json:
        print(json.dumps(_frf_json(ds)))
    else:
        print(f"# {model.name or args.model}: response per unit {args.excite}")
        names = list(ds.data_vars)
        print(f"{'f [Hz]':>12} " + " ".join(f"{'|' + n + '|':>16} {'phase [deg]':>11}" for n in names))
        for i, fi in enumerate(f):
            print(f"{fi:>12.4f} " + " ".join(f"{abs(ds[n].values[i]):>16.6e} "
                                             f"{np.degrees(np.angle(ds[n].values[i])):>11.2f}"
                                             for n in names))
    _save(args, ds, _frf_csv)
    if args.plot:
        from . import plot
        plot.save(plot.frf(ds), args.plot)
    return 0


def _cmd_report(args) -> int:
    import shlex

    from .htmlreport import report
    fmax = _freq(args.fmax, "--fmax")
    fmin = _freq(args.fmin, "--fmin")
    if args.points < 1:
        raise ModelError(f"command line: --points must be at least 1, got {args.points}")
    bar = terminal_bar("report", unit="%")
    try:
        path = report(args.model, args.output, f_max=fmax, f_min=fmin, excite=args.excite,
                      respond=args.respond, points=args.points,
                      max_damping_ratio=args.max_damping_ratio, overwrite=args.overwrite,
                      command=shlex.join(["pipefsi", *sys.argv[1:]]), progress=bar)
    finally:
        if bar is not None:
            bar.close()
    print(f"report: {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0


def _save(args, ds, csv_table) -> None:
    if args.output:
        from .io.results import save_dataset
        save_dataset(ds, args.output, overwrite=args.overwrite, csv_table=csv_table)


@contextlib.contextmanager
def _warnings_as_lines():
    """Print each pipefsi warning (a value outside its usual range, a deprecated
    name) as one line ``pipefsi: warning: ...`` on stderr, once."""
    shown = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, (PipefsiWarning, DeprecationWarning)):
            print(f"pipefsi: warning: {message}", file=sys.stderr)
        else:
            shown(message, category, filename, lineno, file, line)
    with warnings.catch_warnings():
        warnings.simplefilter("default", PipefsiWarning)
        warnings.showwarning = show
        yield


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``pipefsi`` command; returns the exit status."""
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = _parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    if not args.command:
        parser.print_help()
        return 2
    handlers = {"check": _cmd_check, "modes": _cmd_modes, "frf": _cmd_frf,
                "report": _cmd_report}
    handler = handlers.get(args.command) or _plugin(args.command).run
    try:
        with _warnings_as_lines():
            return handler(args)
    except PipefsiError as exc:
        if args.debug:
            raise
        print(f"pipefsi: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("pipefsi: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into head & co.: not an error
        import os
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0

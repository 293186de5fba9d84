"""The progress bar of long command-line runs (``modes``, ``frf``, ``sweep``,
``transient``, ``report``): one line on stderr, only on a terminal.

Analyses take a plain ``progress(done, total)`` callable; this module is the
one place that turns those calls into a bar.  The command line makes one
with :func:`terminal_bar`, which gives ``None`` (no bar) when stderr is not
a terminal or the command prints JSON, so piped and ``--json`` output never
holds a bar.
"""

from __future__ import annotations

import math
import sys
import time

__all__ = ["DelayedProgress", "terminal_bar"]


class DelayedProgress:
    """A progress line on stderr that appears only once a run has lasted ``delay`` s.

    Call it as ``progress(done, total)``; :meth:`close` ends the line.  After
    the first steps it shows an estimate of the time left.

    Parameters
    ----------
    what : str
        What is counted, e.g. ``"natural frequencies"``.
    delay : float, optional
        Seconds before the line appears [s] (short runs print nothing).
    unit : str, optional
        Name of what ``done`` counts, printed after ``done/total``.
    stream : file, optional
        Where to write (default ``sys.stderr`` at the time of each call).
    """

    def __init__(self, what: str, delay: float = 2.0, unit: str = "",
                 stream=None) -> None:
        self._clock = time.monotonic
        self._start = self._clock()
        self._what = what
        self._delay = delay
        self._unit = unit
        self._stream = stream
        self._shown = False
        self._first: tuple[float, int] | None = None

    def _out(self):
        return self._stream if self._stream is not None else sys.stderr

    def __call__(self, done: int, total: int) -> None:
        now = self._clock()
        if self._first is None:
            self._first = (now, done)
        if now - self._start < self._delay:
            return
        self._shown = True
        width = 30
        k = int(width * min(done, total) / max(total, 1))
        msg = (f"\rpipefsi: {self._what} [{'#' * k}{'.' * (width - k)}] {done}/{total}"
               + (f" {self._unit}" if self._unit else ""))
        t0, d0 = self._first
        if done > d0 and done < total:
            eta = (now - t0) / (done - d0) * (total - done)
            if math.isfinite(eta):
                msg += f", about {eta:.0f} s left"
        out = self._out()
        out.write(msg + "\033[K" if out.isatty() else msg)
        out.flush()

    def close(self) -> None:
        """End the line (if one was shown)."""
        if self._shown:
            self._out().write("\n")
            self._out().flush()
            self._shown = False


def terminal_bar(what: str, *, json_output: bool = False, quiet: bool = False,
                 delay: float = 2.0, unit: str = "") -> DelayedProgress | None:
    """A :class:`DelayedProgress` when stderr is a terminal, else ``None``.

    Parameters
    ----------
    what : str
        Label of the bar.
    json_output, quiet : bool, optional
        The command prints JSON / was asked to be quiet: no bar.
    delay : float, optional
        Seconds before the bar appears [s].
    unit : str, optional
        Name of what is counted.
    """
    if json_output or quiet or not sys.stderr.isatty():
        return None
    return DelayedProgress(what, delay=delay, unit=unit)

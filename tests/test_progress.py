"""The progress bar of long command-line runs: on a terminal only, never with --json."""

from __future__ import annotations

import io
import sys
from pathlib import Path

import pytest

import pipefsi.progress as pg
from pipefsi.cli import main

SYSTEM1 = str(Path(__file__).resolve().parents[1] / "examples" / "system1.toml")


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


@pytest.fixture
def terminal(monkeypatch):
    """Call it in the test (pytest's capture resets sys.stderr between setup and
    call): stderr becomes a terminal, and bars appear at once (no delay)."""
    def activate() -> _Terminal:
        tty = _Terminal()
        monkeypatch.setattr(sys, "stderr", tty)
        orig = pg.terminal_bar

        def at_once(*a, **k):
            return orig(*a, **{**k, "delay": 0.0})
        for mod in ("pipefsi.cli", "pipefsi.studies.cli"):
            monkeypatch.setattr(f"{mod}.terminal_bar", at_once)
        return tty
    return activate


def test_terminal_bar_only_on_a_terminal(monkeypatch):
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    assert pg.terminal_bar("x") is None            # redirected: no bar
    monkeypatch.setattr(sys, "stderr", _Terminal())
    assert isinstance(pg.terminal_bar("x"), pg.DelayedProgress)
    assert pg.terminal_bar("x", json_output=True) is None
    assert pg.terminal_bar("x", quiet=True) is None


def test_bar_shows_counts_and_time_left():
    out = _Terminal()
    t = iter([0.0, 10.0, 20.0])   # the clock at each call
    bar = pg.DelayedProgress("sweep", delay=0.0, unit="points", stream=out)
    bar._clock = lambda: next(t)
    bar._start = 0.0
    bar(0, 4)          # t = 0
    bar(1, 4)          # t = 10: one point in 10 s, 3 left -> 30 s
    bar(2, 4)          # t = 20: two points in 20 s, 2 left -> 20 s
    bar.close()
    text = out.getvalue()
    assert "1/4 points, about 30 s left" in text and "2/4 points, about 20 s left" in text
    assert text.endswith("\n")


@pytest.mark.parametrize("cmd", [
    ["frf", SYSTEM1, "--excite", "C2:fx", "--respond", "ACC:p", "--fmin", "1", "--fmax", "60",
     "--points", "40"],
    ["modes", SYSTEM1, "--fmax", "60"],
])
def test_cli_bar_on_a_terminal_and_none_with_json(terminal, capsys, cmd):
    terminal = terminal()
    assert main(cmd) == 0
    assert "pipefsi: " in terminal.getvalue() and "[" in terminal.getvalue()
    capsys.readouterr()
    terminal.seek(0)
    terminal.truncate()
    assert main([*cmd, "--json"]) == 0
    assert terminal.getvalue() == ""
    import json
    json.loads(capsys.readouterr().out)         # stdout is pure JSON


def test_report_bar_on_a_terminal(terminal, tmp_path, capsys):
    terminal = terminal()
    assert main(["report", SYSTEM1, "--fmax", "40", "-o", str(tmp_path / "r.html")]) == 0
    assert "pipefsi: report [" in terminal.getvalue() and "100/100 %" in terminal.getvalue()

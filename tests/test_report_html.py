"""The HTML report (pipefsi report / pf.report) and the drawing of mode shapes.

Without a browser: what the drawing of a mode shows for each kind of mode,
the static figures that used to be empty or still, the report's content,
its offline self-containment, provenance and errors.

In a real browser (the system's headless Chromium, driven by Selenium): the
page loads without JavaScript errors, the 3-D view is drawn, choosing
another mode changes the picture, the animation advances, and the
animation's JavaScript draws exactly what :mod:`pipefsi.drawing` computes.
Skipped, saying why, only where no Chromium and chromedriver are installed
(``.ci/run`` installs them: ``apt-get install -y chromium chromium-driver``).

``PIPEFSI_README_SCREENSHOT=docs/img/report_modes.png`` makes the browser
test also save the screenshot that the README shows.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import tempfile
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import pipefsi as pf  # noqa: E402
from pipefsi import plot  # noqa: E402
from pipefsi.cli import main  # noqa: E402
from pipefsi.drawing import at_phase, mode_drawing  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SYSTEM1 = ROOT / "examples" / "system1.toml"
F_MAX = 190.0   # System 1 to 190 Hz: bending pairs, the axial/lumped mode 5, the liquid
#                 mode 8 and the torsion mode 15 (see `pipefsi modes examples/system1.toml`)


@pytest.fixture(scope="module")
def system1():
    model = pf.io.load(SYSTEM1)
    modes = pf.natural_frequencies(model, f_max=F_MAX)
    shapes = pf.mode_shapes(model, modes, points_per_element=8)
    return model, modes, shapes


def _first(modes, kind: str) -> int:
    return int(np.flatnonzero(modes.kind.values == kind)[0])


# ---------------------------------------------------------------- drawing

def test_at_phase_is_the_real_motion():
    # independent: x(t) = Re[v exp(j w t)] = |v| cos(w t + arg v)
    v = np.array([2.0 - 1.0j, -0.5j, 3.0])
    for ph in (0.0, 0.7, np.pi / 2, 4.0):
        assert np.allclose(at_phase(v, ph), np.abs(v) * np.cos(ph + np.angle(v)), rtol=0,
                           atol=1e-14)


def test_drawing_of_each_kind_of_mode(system1):
    model, modes, shapes = system1
    bend = mode_drawing(model, shapes, _first(modes, "bending"))
    # a straight line bending: moves across the line, no pressure (it is
    # exactly zero there: no coupling on a straight line), lateral force
    assert bend.has_displacement and bend.has_lateral_force and not bend.has_pressure
    assert not bend.shows_axial and not bend.shows_twist
    # on a straight line along x, "across the line" is perpendicular to x
    assert np.allclose(bend.normal[:, 0], 0.0) and np.allclose(np.linalg.norm(bend.normal, axis=1), 1)
    # the largest displacement amplitude is drawn as 15 % of the model's extent
    # (2.8 m); the real motion Re[u exp(j phase)] of a complex vector u = a + jb
    # peaks between |u| / sqrt(2) (the mean of |a cos - b sin|^2 over a period
    # is |u|^2 / 2) and |u| (in phase)
    amp = np.linalg.norm(bend.displacement, axis=1)
    assert bend.scale * amp.max() == pytest.approx(0.15 * 2.8, rel=1e-12)
    i = np.argmax(amp)
    drawn = max(np.linalg.norm(bend.deformed(p)[i] - bend.position[i])
                for p in np.linspace(0, 2 * np.pi, 73))
    assert 0.42 / np.sqrt(2) <= drawn <= 0.42 * (1 + 1e-12)
    for kind in ("lumped", "liquid"):     # modes 5 and 8: axial wall and liquid motion
        d = mode_drawing(model, shapes, _first(modes, kind))
        assert d.has_pressure and d.has_displacement and d.shows_axial
        assert not d.has_lateral_force and not d.shows_twist
        # the deformed centreline of an axial mode slides along itself: without the
        # diagram the line would look still; the diagram moves across the line
        across = d.deformed(0.0) - d.position
        assert np.allclose(across[:, 1:], 0.0, atol=1e-12 * d.span)
        assert np.abs(d.axial_diagram(0.0) - d.position).max() > 0.05 * d.span

    tors = mode_drawing(model, shapes, _first(modes, "torsion"))
    assert tors.shows_twist and not tors.has_displacement and not tors.has_pressure
    assert np.abs(tors.twist_diagram(0.0) - tors.position).max() == pytest.approx(
        0.1 * tors.span, rel=1e-9)


def test_mode_shape_figure_says_why_a_panel_is_empty(system1):
    model, modes, shapes = system1
    liquid = _first(modes, "liquid")
    fig = plot.mode_shape(shapes, liquid, model=model)
    press, lat = fig.axes
    assert press.lines and not lat.lines          # pressure drawn, no empty lateral curve
    assert any("no lateral force" in t.get_text() for t in lat.texts)
    fig = plot.mode_shape(shapes, _first(modes, "bending"), model=model)
    press, lat = fig.axes
    assert lat.lines and not press.lines
    assert any("no pressure" in t.get_text() for t in press.texts)
    import matplotlib.pyplot as plt
    plt.close("all")


def test_layout_draws_every_kind_of_mode(system1):
    model, modes, shapes = system1
    import matplotlib.pyplot as plt
    for kind, label, color in (("lumped", "axial displacement", "tab:green"),
                               ("torsion", "twist", "tab:purple")):
        fig = plot.layout(model, shapes, _first(modes, kind))
        labels = [t.get_text() for t in fig.axes[0].get_legend().get_texts()]
        assert any(label in t for t in labels), labels
        # the diagram is off the undeformed line (along z, across this line along x)
        z = np.concatenate([ln.get_data_3d()[2] for ln in fig.axes[0].lines
                            if ln.get_color() == color])
        assert np.abs(z).max() > 0.05 * 2.8
        plt.close(fig)


# ---------------------------------------------------------------- the file

@pytest.fixture(scope="module")
def report_file(tmp_path_factory):
    out = tmp_path_factory.mktemp("report") / "report.html"
    calls = []
    pf.report(SYSTEM1, out, f_max=F_MAX, excite="C2:fx", respond=["ACC:p", "H1:ux"],
              points=120, points_per_element=8, progress=lambda a, b: calls.append((a, b)))
    return out, calls


def test_report_content_and_provenance(report_file, system1):
    out, calls = report_file
    _, modes, _ = system1
    text = out.read_text(encoding="utf-8")
    # offline: no script, style or image from anywhere else
    assert not re.search(r"<script[^>]+src=", text)
    assert not re.search(r"<link[^>]+href=", text)
    assert out.stat().st_size < 10e6
    # provenance: version, the hash of the model file, the call
    assert pf.__version__ in text
    assert hashlib.sha256(SYSTEM1.read_bytes()).hexdigest() in text
    assert "pipefsi.report(" in text
    # the modes table: one row per mode, with the multiplicity of the pairs
    n = modes.sizes["mode"]
    table = text[text.index("id='modes'"):text.index("id='shapes'")]
    assert table.count("<tr>") == n + 1
    assert "2 (modes 1–2)" in table
    for f in modes.frequency.values:
        assert f"{f:.4f}" in table
    # the three figures and the animation's data
    for div in ("pipefsi-layout", "pipefsi-modes", "pipefsi-frf", "pipefsi-mode-data"):
        assert f'id="{div}"' in text
    assert text.count("<option ") == n
    # progress reaches the end, never goes back
    assert calls[-1] == (100, 100) and all(a <= b for (a, _), (b, _) in zip(calls, calls[1:]))


def test_report_is_one_file_with_plotly_once(report_file):
    out, _ = report_file
    text = out.read_text(encoding="utf-8")
    # plotly.js is in the file exactly once (its banner), the figures reuse it
    assert len(re.findall(r"plotly\.js v\d", text)) == 1


def test_report_refuses_bad_requests(tmp_path, capsys):
    out = tmp_path / "r.html"
    out.write_text("keep me")
    with pytest.raises(pf.ModelError, match="exists"):
        pf.report(SYSTEM1, out, f_max=50.0)
    assert out.read_text() == "keep me"
    with pytest.raises(pf.ModelError, match="HTML"):
        pf.report(SYSTEM1, tmp_path / "r.txt", f_max=50.0)
    with pytest.raises(pf.ModelError, match="both"):
        pf.report(SYSTEM1, tmp_path / "a.html", f_max=50.0, excite="C2:fx")
    with pytest.raises(pf.ModelError, match="FRF"):
        pf.report(SYSTEM1, tmp_path / "a.html", f_max=50.0, frequencies=[1.0, 2.0])
    with pytest.raises(pf.ModelError, match="DOF"):
        pf.report(SYSTEM1, tmp_path / "a.html", f_max=50.0, excite="C2:zz", respond="ACC:p")
    assert not (tmp_path / "a.html").exists()
    rc = main(["report", str(SYSTEM1), "--fmax", "50", "-o", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and "exists" in err and "Traceback" not in err
    rc = main(["report", "/nonexistent.toml", "--fmax", "50", "-o", str(tmp_path / "b.html")])
    assert rc == 2 and "/nonexistent.toml" in capsys.readouterr().err


def test_report_cli_records_its_command_line(tmp_path, capsys, monkeypatch):
    out = tmp_path / "cli.html"
    argv = ["report", str(SYSTEM1), "--fmax", "40", "-o", str(out)]
    monkeypatch.setattr("sys.argv", ["pipefsi", *argv])
    assert main(argv) == 0
    assert str(out) in capsys.readouterr().out
    text = out.read_text(encoding="utf-8")
    assert f"pipefsi report {SYSTEM1} --fmax 40 -o {out}" in text
    assert "No excitation given" in text


def test_report_of_a_model_object_hashes_its_serialisation(tmp_path, system1):
    model, _, _ = system1
    out = pf.report(model, tmp_path / "m.html", f_max=25.0)
    digest = hashlib.sha256(pf.io.dumps(model).encode()).hexdigest()
    assert digest in out.read_text(encoding="utf-8")


# ---------------------------------------------------------------- in a browser

def _browser():
    chromium = next((p for p in (shutil.which("chromium"), "/usr/bin/chromium",
                                 shutil.which("chromium-browser"), shutil.which("google-chrome"))
                     if p and os.path.exists(p)), None)
    driver = next((p for p in (shutil.which("chromedriver"), "/usr/bin/chromedriver")
                   if p and os.path.exists(p)), None)
    if chromium is None or driver is None:
        pytest.skip("no Chromium and chromedriver on this machine: install them with "
                    "'apt-get install -y chromium chromium-driver' (.ci/run does)")
    try:
        from selenium import webdriver
        from selenium.webdriver.chrome.service import Service
    except ImportError:
        pytest.skip("selenium is not installed (pip install -e '.[test]')")
    opts = webdriver.ChromeOptions()
    opts.binary_location = chromium
    profile = tempfile.mkdtemp(prefix="pipefsi-chromium-")
    # the network is closed: nothing may try to reach it
    for a in ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
              "--disable-background-networking", "--disable-component-update", "--disable-sync",
              "--enable-unsafe-swiftshader",   # WebGL on the CPU (no GPU in headless CI)
              f"--user-data-dir={profile}", "--window-size=1280,1000"):
        opts.add_argument(a)
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    drv = webdriver.Chrome(service=Service(driver), options=opts)
    return drv, profile


def _wait(drv, script: str, timeout: float = 15.0):
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        v = drv.execute_script(script)
        if v:
            return v
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for: {script}")


def _pixels(png: bytes) -> np.ndarray:
    import io

    from PIL import Image
    return np.asarray(Image.open(io.BytesIO(png)).convert("RGB"), dtype=int)


def _coloured(img: np.ndarray) -> np.ndarray:
    """Pixels of a saturated colour: the drawn curves (the scene's background,
    grid, axes and text are white, light grey-blue or grey)."""
    return (img.max(axis=2) - img.min(axis=2)) > 60


def _green(img: np.ndarray) -> np.ndarray:
    r, g, b = img[..., 0], img[..., 1], img[..., 2]
    return (g > r + 40) & (g > b + 40)      # the axial diagram (#2ca02c)


def _toggle(drv) -> None:
    # the button's own click handler, run at once (a WebDriver click first
    # waits for the busy page to settle, seconds with a software renderer)
    drv.execute_script("document.getElementById('play').click()")


def _pause(drv) -> None:
    _toggle(drv)
    _wait(drv, "return !window.pipefsiReport.playing && !window.pipefsiReport.busy")
    time.sleep(0.1)    # the last frame on screen


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Share of pixels that differ visibly (anti-aliasing noise is below 30 of 765)."""
    return float((np.abs(a - b).sum(axis=2) > 30).mean())


def _seek(drv, step: int) -> None:
    """Move the phase slider (as a user drags it): the view shows that instant."""
    frames = drv.execute_script("return window.pipefsiReport.frames")
    drv.execute_script("var e = document.getElementById('phase'); e.value = arguments[0];"
                       "e.dispatchEvent(new Event('input'));", step)
    _wait(drv, f"var s = window.pipefsiReport; return s.frames > {frames} && !s.busy "
               f"&& s.step === {step}")
    time.sleep(0.1)    # the frame on screen


STEPS = 48   # phases per period of the page's animation (htmlreport.STEPS_PER_PERIOD)


def test_report_in_headless_chromium(report_file, system1):
    from pipefsi.htmlreport import STEPS_PER_PERIOD
    assert STEPS_PER_PERIOD == STEPS
    out, _ = report_file
    model, modes, shapes = system1
    drv, profile = _browser()
    state = "return [window.pipefsiReport.step, window.pipefsiReport.frames]"
    try:
        drv.get(out.as_uri())
        _wait(drv, "return window.pipefsiReport && window.pipefsiReport.frames > 2")
        # 1. no JavaScript error on the console
        errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        view = drv.find_element("id", "pipefsi-modes")
        top = "document.querySelector('.controls').scrollIntoView()"   # controls and view
        drv.execute_script(top)
        _pause(drv)
        # the JavaScript draws what pipefsi.drawing computes (two implementations
        # of Re[v exp(j phase)], at a phase with both cos and sin; the page holds
        # 6 significant digits of the displacement, 9 of the positions: well
        # within 1e-6 of the extent)
        _seek(drv, 7)
        xyz = drv.execute_script("var d = document.getElementById('pipefsi-modes').data[1];"
                                 "return [d.x, d.y, d.z];")
        d = mode_drawing(model, shapes, 0)
        want = np.concatenate([d.deformed(2 * np.pi * 7 / STEPS)[s] for s in d.segments])
        got = np.array([[v for v in c if v is not None] for c in xyz]).T
        assert got.shape == want.shape
        assert np.abs(got - want).max() < 1e-6 * d.span
        # 2. the 3-D view is drawn: coloured curves on a sensible share of the
        # view.  The line spans about a quarter of the 1200 x 600 view, some
        # 300 px at 3-4 px wide (~0.15 %); 0.05 % is a 2-px line across a
        # quarter of the view.  A blank view has none; a broken canvas (WebGL
        # failing to a flat colour, or noise) would fill far more than 30 %.
        _seek(drv, 0)
        first = _pixels(view.screenshot_as_png)
        share = _coloured(first).mean()
        assert 5e-4 < share < 0.3, share
        # 4. the animation advances: phase, frame count and picture change.  A
        # real mode looks the same at phases +-phi, so the picture is compared
        # only once the phase is away from 0 (at most a few tries on a slow machine)
        for _ in range(3):
            step0, frames0 = drv.execute_script(state)
            _toggle(drv)
            time.sleep(0.6)                    # 0.3 of the 2-s period on screen
            _pause(drv)
            step1, frames1 = drv.execute_script(state)
            assert frames1 > frames0 and step1 != step0
            if 4 <= step1 <= STEPS - 4:
                break
        moved = _pixels(view.screenshot_as_png)
        assert _changed(moved, first) > 1e-3
        # 3. choosing another mode changes the picture: the axial/lumped mode 5
        # draws its axial-displacement diagram (green), which a bending mode has not
        assert _green(first).mean() < 1e-4
        k = _first(modes, "lumped")
        from selenium.webdriver.support.ui import Select
        Select(drv.find_element("id", "mode-select")).select_by_value(str(k))
        _wait(drv, f"return window.pipefsiReport.mode === {k} && !window.pipefsiReport.busy")
        drv.execute_script(top)
        _seek(drv, 0)
        axial = view.screenshot_as_png
        assert _changed(_pixels(axial), first) > 2e-3
        assert _green(_pixels(axial)).mean() > 5e-4
        # and the axial mode moves (half a period later its diagram is flipped)
        _seek(drv, STEPS // 2)
        assert _changed(_pixels(view.screenshot_as_png), _pixels(axial)) > 1e-3
        errors = [e for e in drv.get_log("browser") if e["level"] == "SEVERE"]
        assert not errors, errors
        target = os.environ.get("PIPEFSI_README_SCREENSHOT")
        if target:
            Path(target).write_bytes(axial)
    finally:
        drv.quit()
        shutil.rmtree(profile, ignore_errors=True)

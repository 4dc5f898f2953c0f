"""The pages in a real browser: ``synergrasp view`` (grasp.html) and, where the command exists,
``synergrasp reproduce`` (report.html), opened from disk in headless Chromium.

Checks: no console errors or uncaught exceptions, no network request (the pages are
self-contained), the 3D scene rendered (the screenshot of the scene is not blank and shows the
finger links and force arrows in their colours), and clicking the synergy slider with real mouse
events changes the forces shown (trace data, hover text, title and pixels).
"""

from __future__ import annotations

import importlib.util
import io
import json
import time
from pathlib import Path

import numpy as np
import pytest

from browser import Browser, chromium_path

pytestmark = [
    pytest.mark.browser,
    pytest.mark.skipif(
        chromium_path() is None,
        reason="chromium is not installed (CI installs Debian's chromium in .ci/run)",
    ),
]

ROOT = Path(__file__).resolve().parents[1]
SPHERE = ROOT / "examples" / "grasps" / "precision_sphere.toml"
N_SYN = 6

PLOT = "document.querySelector('.js-plotly-plot')"
FORCES = (
    "(() => { const gd = " + PLOT + "; const t = gd.data.find(d => d.name === 'contact forces');"
    " const h = gd.data.find(d => d.name === 'force heads');"
    " return JSON.stringify({x: t.x, y: t.y, z: t.z, text: h.text,"
    " title: gd._fullLayout.title.text}); })()"
)


def _png(data: bytes) -> np.ndarray:
    from matplotlib.image import imread

    return imread(io.BytesIO(data))[..., :3]


def _rect(b: Browser, selector: str) -> dict:
    return json.loads(
        b.eval(f"JSON.stringify(document.querySelector({selector!r}).getBoundingClientRect())")
    )


def _crop(img: np.ndarray, r: dict) -> np.ndarray:
    y0, x0 = int(r["top"]), int(r["left"])
    return img[y0 : y0 + int(r["height"]), x0 : x0 + int(r["width"])]


def _colour_fraction(img: np.ndarray, rgb) -> float:
    target = np.array(rgb) / 255.0
    return float(np.mean(np.all(np.abs(img - target) < 0.08, axis=-1)))


def _changed(a: np.ndarray, b: np.ndarray) -> float:
    """Fraction of pixels that differ visibly between two same-size pictures."""
    return float(np.mean(np.any(np.abs(a - b) > 0.1, axis=-1)))


def _shot_until(b: Browser, rect: dict, ok, timeout: float = 30.0) -> np.ndarray:
    """Screenshots of ``rect`` until ``ok(picture)`` (WebGL may draw late on a busy machine);
    the last picture is returned either way, for the caller's assertions."""
    deadline = time.monotonic() + timeout
    while True:
        img = _crop(_png(b.screenshot()), rect)
        if ok(img) or time.monotonic() > deadline:
            return img
        time.sleep(0.25)


@pytest.fixture(scope="module")
def browser():
    with Browser() as b:
        b.send("Network.enable")
        yield b


def _requests(b: Browser) -> list[str]:
    return [
        m["params"]["request"]["url"]
        for m in b.events
        if m.get("method") == "Network.requestWillBeSent"
    ]


def _open(b: Browser, page: Path) -> None:
    b.console_errors.clear()
    b.open(page.as_uri())
    b.wait_for(f"{PLOT} && {PLOT}._fullLayout && document.querySelector('.gl-container canvas')")


@pytest.fixture(scope="module")
def grasp_page(tmp_path_factory):
    from synergrasp.cli.app import main

    out = tmp_path_factory.mktemp("view") / "grasp.html"
    code = main(["view", str(SPHERE), "--out", str(out), "--cost", "f2", "--synergies", str(N_SYN)])
    assert code == 0
    return out


def test_grasp_page_renders_and_the_slider_changes_the_forces(browser, grasp_page):
    b = browser
    _open(b, grasp_page)
    assert b.console_errors == []
    assert [u for u in _requests(b) if not u.startswith(("file:", "data:", "blob:"))] == []

    scene = _rect(b, ".gl-container canvas")
    assert scene["width"] > 400 and scene["height"] > 300
    before_img = _shot_until(b, scene, lambda img: _colour_fraction(img, (220, 20, 60)) > 1e-4)
    assert float(before_img.std()) > 0.05, "the 3D scene is blank"
    assert _colour_fraction(before_img, (65, 105, 225)) > 1e-3, "no finger links drawn"
    assert _colour_fraction(before_img, (220, 20, 60)) > 1e-4, "no force arrows drawn"

    before = json.loads(b.eval(FORCES))
    assert f"s = {N_SYN}, f2 = " in before["title"]

    # click the slider's first step (s = 1) with real mouse events
    rail = _rect(b, ".slider-rail-rect")
    b.click(rail["left"] + 2, rail["top"] + rail["height"] / 2)
    b.wait_for(f"{PLOT}._fullLayout.title.text.includes('s = 1,')")
    after = json.loads(b.eval(FORCES))
    after_img = _shot_until(b, scene, lambda img: _changed(img, before_img) > 1e-4)

    assert "s = 1, f2 = " in after["title"]
    moved = [abs(a - c) for a, c in zip(after["x"], before["x"], strict=True) if a is not None]
    assert max(moved) > 1e-6, "the force arrows did not change"
    assert after["text"] != before["text"], "the hover magnitudes did not change"
    assert _changed(after_img, before_img) > 1e-4, "the picture did not change"
    assert b.console_errors == []


@pytest.mark.skipif(
    importlib.util.find_spec("synergrasp.cli.reproduce") is None,
    reason="'synergrasp reproduce' is not in this build",
)
def test_report_page_renders(browser, tmp_path):
    """report.html (the quick reproduction): loads with no console error and no network request,
    every figure decodes, any plotly plot renders, and the page is not blank."""
    from synergrasp.cli.app import main

    out = tmp_path / "report"
    assert main(["reproduce", "--out", str(out), "--quick", "--no-progress"]) == 0
    results = json.loads((out / "results.json").read_text())
    b = browser
    b.console_errors.clear()
    b.open((out / "report.html").as_uri())
    b.wait_for("document.readyState === 'complete'")
    b.wait_for("Array.from(document.images).every(i => i.complete)")
    assert b.console_errors == []
    assert [u for u in _requests(b) if not u.startswith(("file:", "data:", "blob:"))] == []
    sizes = json.loads(
        b.eval(
            "JSON.stringify(Array.from(document.images).map(i => [i.naturalWidth, i.naturalHeight]))"
        )
    )
    assert len(sizes) >= len(results["figures"]) > 0
    assert all(w > 100 and h > 100 for w, h in sizes), sizes
    n_plots = b.eval("document.querySelectorAll('.js-plotly-plot').length")
    if n_plots:
        b.wait_for(
            "Array.from(document.querySelectorAll('.js-plotly-plot')).every(p => p._fullLayout)"
        )
    img = _png(b.screenshot())
    assert float(img.std()) > 0.05, "the report is blank"
    # scroll to the first figure and check it is drawn (not a blank box)
    r = json.loads(
        b.eval(
            "(() => { const i = document.images[0]; i.scrollIntoView(); "
            "return JSON.stringify(i.getBoundingClientRect()); })()"
        )
    )
    time.sleep(0.3)
    fig = _crop(_png(b.screenshot()), r)
    assert fig.size and float(fig.std()) > 0.05, "the first figure is blank"
    assert b.console_errors == []

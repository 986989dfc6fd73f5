"""The interactive view (`index.html`) in a real browser: Debian's Chromium,
headless, driven by playwright-core from the npm registry (no browser is
downloaded). The test installs both when they are missing, loads the page
with every non-local request refused, checks that the time plot and the
path were drawn, that dragging zooms, that the report's tables are there,
and keeps a screenshot that must be the README's."""

import json
import os
import shutil
import subprocess
from pathlib import Path

VIEW = Path(__file__).parent / "view"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")


DOCS_VIEW = Path(__file__).parent.parent / "docs" / "view.png"


def differing_pixels(a, b):
    """The share of pixels that differ by more than 16 levels in any
    channel (1.0 when the sizes differ)."""
    import numpy as np
    from PIL import Image
    x, y = (np.asarray(Image.open(p).convert("RGB")).astype(int) for p in (a, b))
    if x.shape != y.shape:
        return 1.0
    return float((np.abs(x - y).max(axis=2) > 16).mean())


def test_the_screenshot_comparison_can_fail(tmp_path):
    """The check above is able to fail: an image with a square painted over
    or of another size is not the README's view."""
    from PIL import Image
    img = Image.open(DOCS_VIEW).convert("RGB")
    assert differing_pixels(DOCS_VIEW, DOCS_VIEW) == 0.0
    img.paste((255, 0, 0), (100, 100, 300, 300))
    img.save(tmp_path / "painted.png")
    assert differing_pixels(tmp_path / "painted.png", DOCS_VIEW) > 0.02
    img.resize((640, 480)).save(tmp_path / "small.png")
    assert differing_pixels(tmp_path / "small.png", DOCS_VIEW) == 1.0


def ensure_browser():
    if not Path(CHROMIUM).exists():
        subprocess.run(["apt-get", "update", "-q"], check=True, capture_output=True)
        subprocess.run(["apt-get", "install", "-y", "-q", "chromium"], check=True,
                       capture_output=True, env={**os.environ, "DEBIAN_FRONTEND": "noninteractive"})
    if not (VIEW / "node_modules" / "playwright-core").is_dir():
        npm = shutil.which("npm")
        assert npm, "npm (Node.js) is needed to drive the browser"
        subprocess.run([npm, "install", "--no-audit", "--no-fund"], cwd=VIEW, check=True,
                       capture_output=True)


def test_the_view_renders_zooms_and_works_offline_in_chromium(harness_bin, tmp_path):
    ensure_browser()
    out = tmp_path / "run"
    p = subprocess.run([str(harness_bin), "-q", "run", "--builtin", "example2-nn", "--out", str(out)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    page = out / "index.html"
    html = page.read_text()
    assert "<script src" not in html and "<link " not in html, "the page loads nothing"
    shot = tmp_path / "view.png"
    p = subprocess.run(["node", str(VIEW / "check_view.js"), str(page), str(shot)],
                       capture_output=True, text=True, timeout=180, env={**os.environ, "CHROMIUM": CHROMIUM})
    assert p.returncode == 0, p.stdout + p.stderr
    r = json.loads(p.stdout.strip().splitlines()[-1])
    assert r["errors"] == [], r["errors"]
    assert r["outside"] == [], r["outside"]
    time_plot, path = r["painted"][0], r["painted"][-1]
    assert time_plot["painted"] > 5000, r["painted"]
    assert path["id"] == "path" and path["painted"] > 500, r["painted"]
    assert r["stats"]["series"] >= 1 and r["stats"]["points"] > 100
    assert r["paths"] == 2, "desired D and robot point P"
    assert r["tables"] >= 1, "the metrics table"
    assert r["boxes"] >= 30, "every recorded variable can be plotted"
    before, after = r["zoom"]
    assert after < 0.5 * before, f"dragging zooms the time axis: {before} -> {after}"
    assert shot.is_file() and shot.stat().st_size > 10_000
    # The README's screenshot is this one: docs/view.png must be what this
    # code draws (the same size, and all but a few anti-aliased pixels the same).
    target = Path(__file__).parent.parent / "target"
    target.mkdir(exist_ok=True)
    shutil.copy(shot, target / "view.png")
    assert differing_pixels(shot, DOCS_VIEW) < 0.005, (
        "docs/view.png is not the view this code draws: copy target/view.png to docs/view.png")
    # `harness view` writes the same page for any results file.
    other = tmp_path / "view"
    p = subprocess.run([str(harness_bin), "view", str(out / "results.csv"), "--out", str(other)],
                       capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert (other / "index.html").is_file()

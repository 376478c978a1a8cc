"""report.html in a real headless browser (Chromium): the page renders, every image loads,
nothing scrolls sideways at 1280 px, and a screenshot of the page is taken. Skipped, with the
reason, where no Chromium is installed (Debian: ``apt-get install -y chromium``)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pytest

from gearcad.checks.pipeline import check_all

BROWSERS = ("chromium", "chromium-browser", "google-chrome", "chrome")
WIDTH = 1280
HEIGHT = int(os.environ.get("GEARCAD_SCREENSHOT_HEIGHT", "1000"))

PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var r = {images: imgs.length,
           loaded: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
           scrollWidth: document.documentElement.scrollWidth,
           innerWidth: window.innerWidth,
           closedDetails: document.querySelectorAll('details:not([open])').length,
           verdict: (document.getElementById('verdict') || {}).textContent || '',
           firstHeading: (document.querySelector('h2') || {}).textContent || '',
           figures: Array.prototype.map.call(document.querySelectorAll('figure'),
                                             function (f) { return f.id; })};
  var pre = document.createElement('pre');
  pre.id = 'probe';
  pre.textContent = JSON.stringify(r);
  document.body.appendChild(pre);
});
</script>"""


def _browser():
    for name in BROWSERS:
        path = shutil.which(name)
        if path:
            return path
    return None


BROWSER = _browser()
pytestmark = pytest.mark.skipif(BROWSER is None, reason="no Chromium on PATH (Debian: "
                                                        "apt-get install -y chromium)")


def _run(args, tmp):
    env = dict(os.environ, HOME=str(tmp))
    cmd = [BROWSER, "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars",
           f"--window-size={WIDTH},{HEIGHT}", "--virtual-time-budget=10000",
           f"--user-data-dir={tmp / 'profile'}", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=120, env=env)


@pytest.fixture(scope="module")
def page(reference_design, exact_analysis, tmp_path_factory):
    out = tmp_path_factory.mktemp("browser")
    r = check_all(reference_design, out / reference_design.name, angles=13, progress=None,
                  analysis=exact_analysis, run_3d=True, angles_3d=1)
    return Path(r["paths"]["html"]), out


def test_page_renders_images_load_no_sideways_scroll(page):
    html_path, tmp = page
    probed = tmp / "probed.html"
    text = html_path.read_text(encoding="utf-8")
    probed.write_text(text.replace("</body>", PROBE + "</body>"), encoding="utf-8")
    res = _run(["--dump-dom", probed.as_uri()], tmp)
    m = re.search(r"<pre id=\"probe\">(.*?)</pre>", res.stdout, re.S)
    assert m, f"the page did not finish loading: {res.stderr[-500:]}"
    r = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert r["images"] == 7 and r["loaded"] == r["images"]
    assert "sections" in r["figures"] and "animation" in r["figures"]
    assert r["innerWidth"] == WIDTH
    assert r["scrollWidth"] <= r["innerWidth"], "the page scrolls sideways at 1280 px"
    assert r["closedDetails"] >= 3          # detail tables collapsed by default
    assert r["verdict"].strip()             # the verdict comes first
    assert r["firstHeading"].startswith("Key figures")


def test_screenshot(page):
    html_path, tmp = page
    shot = tmp / "report.png"
    res = _run([f"--screenshot={shot}", html_path.as_uri()], tmp)
    assert shot.is_file(), res.stderr[-500:]
    import numpy as np
    from matplotlib.image import imread

    img = imread(shot)
    assert img.shape[1] == WIDTH
    assert np.std(img[..., :3]) > 0.05      # not a blank page
    keep = os.environ.get("GEARCAD_SCREENSHOT_DIR")
    if keep:
        shutil.copy(shot, Path(keep) / "report-screenshot.png")

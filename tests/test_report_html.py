"""report.html: one self-contained page (figures and the gait video embedded), looked at as a user sees it — rendered
in headless Chromium, which must load every image, the video and the tables (skipped where Chromium is missing)."""

from __future__ import annotations

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from glamdring_core.bundle.load import load_result
from glamdring_core.report.html import render_html, video_html

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")

#: Appended to a copy of the page: on load (and once the video has its metadata or failed) the verdict is written as
#: JSON into an element that --dump-dom prints.
PROBE = """
<script>
(function () {
  function verdict(videoState) {
    var imgs = Array.prototype.slice.call(document.images);
    var out = {images: imgs.length, images_ok: imgs.filter(function (i) { return i.complete && i.naturalWidth > 0; }).length,
               tables: document.querySelectorAll('table').length, video: videoState};
    var el = document.createElement('pre');
    el.id = 'probe-verdict';
    el.textContent = JSON.stringify(out);
    document.body.appendChild(el);
  }
  window.addEventListener('load', function () {
    var v = document.querySelector('video');
    if (!v) { verdict('none'); return; }
    if (v.readyState >= 1) { verdict('metadata:' + v.videoWidth + 'x' + v.videoHeight); return; }
    v.addEventListener('loadedmetadata', function () { verdict('metadata:' + v.videoWidth + 'x' + v.videoHeight); });
    v.addEventListener('error', function () { verdict('error'); });
  });
})();
</script>
"""


def _tiny_mp4(path: Path) -> None:
    """A 1 s, 64×48 H.264 video (imageio-ffmpeg): what ``glamdring render`` writes, only smaller."""
    import imageio.v2 as imageio

    with imageio.get_writer(path, fps=10, codec="libx264", macro_block_size=16, pixelformat="yuv420p") as w:
        for k in range(10):
            frame = np.zeros((48, 64, 3), dtype=np.uint8)
            frame[:, : 6 * (k + 1)] = (40, 160, 90)
            w.append_data(frame)


@pytest.fixture(scope="module")
def page_bundle(feasible_bundle, tmp_path_factory) -> Path:
    """A copy of the shared feasible bundle (read-only) with a tiny gait.mp4 and its report.html rewritten (only
    the page: regenerating every figure replays the gait, which the CLI test below does once)."""
    from glamdring_core.report.html import write_html

    d = tmp_path_factory.mktemp("html") / "run"
    shutil.copytree(feasible_bundle, d)
    _tiny_mp4(d / "gait.mp4")
    write_html(load_result(d), d)
    return d


def test_every_run_writes_a_self_contained_report_html(feasible_bundle):
    page = (feasible_bundle / "report.html").read_text()
    assert page.startswith("<!DOCTYPE html>") and "FEASIBLE" in page
    # nothing is fetched: every src is a data: URI, no stylesheet or script is linked
    assert all(s.startswith("data:") for s in re.findall(r'src="([^"]*)"', page))
    assert not re.search(r"<link\b|<script\b|https?://", page)
    for name in ("variants.png", "envelopes.png", "gait.png", "training.png"):
        assert f'alt="{name}"' in page, name
    assert "as built: CoT" in page and "Learning curves" in page and "Provenance" in page


def test_report_md_reads_as_text(feasible_bundle):
    md = (feasible_bundle / "report.md").read_text()
    assert "{'hip_roll'" not in md  # the refinement line used to print a dict repr
    assert "as built: CoT" in md and "(report.html)" in md


@pytest.mark.skipif(CHROMIUM is None, reason="Chromium is not installed (apt-get install -y chromium); the page is "
                                             "not rendered in a browser here")
def test_chromium_loads_the_images_the_video_and_the_tables(page_bundle, tmp_path):
    probe = tmp_path / "probe.html"
    probe.write_text((page_bundle / "report.html").read_text().replace("</body>", PROBE + "</body>"))
    n_images = (page_bundle / "report.html").read_text().count("<img ")
    dom = subprocess.run([CHROMIUM, "--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage",
                          "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
                         capture_output=True, text=True, timeout=180, check=False).stdout
    found = re.search(r'<pre id="probe-verdict">(.*?)</pre>', dom)
    assert found, "Chromium wrote no verdict: " + dom[-500:]
    verdict = json.loads(found.group(1).replace("&quot;", '"'))
    assert verdict["images"] == n_images >= 4 and verdict["images_ok"] == verdict["images"], verdict
    assert verdict["video"].startswith("metadata:64x48"), verdict
    assert verdict["tables"] >= 5, verdict


def test_report_format_html_and_pdf(cli, page_bundle):
    res = cli(["report", str(page_bundle), "--format", "html", "--format", "pdf"])
    assert res.exit_code == 0, res.output
    assert str(page_bundle / "report.html") in res.output
    for name in ("variants", "envelopes", "training", "gait"):  # the gait figure too
        assert (page_bundle / f"{name}.pdf").stat().st_size > 0, name
    page = (page_bundle / "report.html").read_text()
    assert '<video controls preload="metadata" src="data:video/mp4;base64,' in page


def test_a_large_video_is_linked_not_embedded(page_bundle):
    snippet = video_html(page_bundle, limit=100)
    assert 'src="gait.mp4"' in snippet and "linked, not embedded" in snippet and "base64" not in snippet


def test_an_infeasible_result_says_why(feasible_bundle, tmp_path):
    import attrs

    result = load_result(feasible_bundle)
    bad = attrs.evolve(result, status="infeasible", design=None, metrics=None, gait=None,
                       reasons=["variant 0 failed after refinement: fell after 1.20 s"])
    page = render_html(bad, tmp_path)  # an empty directory: no figures, no video
    assert "INFEASIBLE" in page and "fell after 1.20 s" in page and "is not in this bundle" in page

"""The Snakemake report of a smoke run in a real headless browser (Chromium).

Optional: skipped where no ``chromium`` (Debian: ``apt-get install chromium``) or ``chromium-browser``
binary is found.  The run builds the smoke configuration's tables, figures and summary only (not the
analyses beyond the papers), then its report.  Screenshots are left in the test's temporary folder
(``pytest --basetemp=DIR`` to keep them at a known place).
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium or chromium-browser binary")

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke.yaml"
TARGETS = ("summary", "figures_single_link", "figures_tr_manipulator")
# one table and one figure of each study
ENTRIES = ("results/tables/smoke_sl_first.html", "results/figures/smoke_sl_periodic.png",
           "results/tables/smoke_tr_gains.html", "results/figures/smoke_tr_transient.png")


def _snakemake(workdir, *args):
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([exe, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--configfile", str(SMOKE), *args],
                          capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def _chromium(page, profile, *args):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--disable-sync", "--no-first-run", f"--user-data-dir={profile}",
           "--window-size=1400,1000", "--virtual-time-budget=10000", *args, page.resolve().as_uri()]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=180)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return proc.stdout


def _screenshot(page, png, profile):
    _chromium(page, profile, f"--screenshot={png}")
    return png


def _assert_not_blank(png, x0=0):
    """The PNG (from column x0 on, e.g. right of the report's menu) holds a picture, not one colour."""
    from matplotlib.image import imread

    img = imread(str(png))[:, x0:, :3]
    assert img.shape[0] >= 500 and img.shape[1] >= 500, img.shape
    colours = np.unique((img.reshape(-1, 3) * 255).round().astype(np.uint8), axis=0)
    assert len(colours) > 20 and img.std() > 0.02, (png, len(colours), img.std())


def _opening_on(report, path, out):
    """A copy of the report that opens on one entry (the report's single-page app has no URL per entry)."""
    script = f"""<script>
(function open_entry() {{
  if (typeof app === "undefined") {{ return setTimeout(open_entry, 50); }}
  var path = {json.dumps(path)}, entry = results[path], cat, sub;
  for (var c in categories) {{ for (var s in categories[c]) {{
    if (categories[c][s].indexOf(path) >= 0) {{ cat = c; sub = s; }} }} }}
  app.setView({{navbarMode: "subcategory", category: cat, subcategory: sub, resultPath: path,
               content: entry.mime_type.indexOf("image/") === 0 ? "img" : "html", contentPath: entry.data_uri}});
}})();
</script>
"""
    html = report.read_text(encoding="utf-8")
    i = html.rindex("</body>")
    out.write_text(html[:i] + script + html[i:], encoding="utf-8")
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    work = tmp_path_factory.mktemp("report_smoke")
    _snakemake(work, "-j2", *TARGETS)
    _snakemake(work, "--report", str(work / "report.html"), *TARGETS)
    return work / "report.html"


@pytest.fixture(scope="module")
def shots(tmp_path_factory):
    return tmp_path_factory.mktemp("screenshots")


def _summary_items(report):
    md = (report.parent / "results" / "summary.md").read_text(encoding="utf-8")
    rows = [ln for ln in md.splitlines() if ln.startswith("| ")][2:]
    return [ln[2:].split(" | ")[0].replace("\\|", "|").replace("\\*", "*") for ln in rows]


def test_landing_page_shows_the_summary(report, shots):
    dom = _chromium(report, shots / "profile", "--dump-dom")
    assert "flexstudy reproduces two papers" in dom and "Reproduction at a glance" in dom
    items = _summary_items(report)
    assert items and all(item in dom for item in items), [i for i in items if i not in dom]
    _assert_not_blank(_screenshot(report, shots / "landing.png", shots / "profile"))


@pytest.mark.parametrize("path", ENTRIES)
def test_entries_render(report, shots, path):
    page = _opening_on(report, path, shots / f"open_{Path(path).stem}.html")
    dom = _chromium(page, shots / "profile", "--dump-dom")
    tag = '<img src="data:image/png' if path.endswith(".png") else '<iframe src="data:text/html'
    assert tag in dom
    _assert_not_blank(_screenshot(page, shots / f"{Path(path).stem}.png", shots / "profile"), x0=400)

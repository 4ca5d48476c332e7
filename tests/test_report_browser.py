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
# the single-link figures of the smoke run, captioned as paper figures out of their natural order in
# the configuration, so that the report's order (Fig. 2, Fig. 3, Fig. 10) is not the config's
FIGURE_CAPTIONS = {"smoke_sl_periodic": "Fig. 10: periodic perturbations y1, y2",
                   "smoke_sl_mean_snr": "Fig. 2: mean SNR per level, first iteration",
                   "smoke_sl_tip": "Fig. 3: tip path, flexible vs rigid"}
pytestmark = pytest.mark.skipif(CHROMIUM is None, reason="no chromium or chromium-browser binary")

ROOT = Path(__file__).resolve().parents[1]
SMOKE = ROOT / "tests" / "data" / "smoke.yaml"
TARGETS = ("summary", "figures_single_link", "figures_tr_manipulator")
# one table and one figure of each study
ENTRIES = ("results/tables/smoke_sl_first.html", "results/figures/smoke_sl_periodic.png",
           "results/tables/smoke_tr_gains.html", "results/figures/smoke_tr_transient.png")


def _snakemake(workdir, config, *args):
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    env = dict(os.environ, PATH=f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}")
    proc = subprocess.run([exe, "-s", str(ROOT / "Snakefile"), "-d", str(workdir), "--configfile", str(config), *args],
                          capture_output=True, text=True, timeout=900, env=env)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]


def _chromium(page, profile, *args):
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--disable-background-networking",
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


_OPEN_ENTRY = """var path = {path}, entry = results[path], cat, sub;
  for (var c in categories) {{ for (var s in categories[c]) {{
    if (categories[c][s].indexOf(path) >= 0) {{ cat = c; sub = s; }} }} }}
  app.setView({{navbarMode: "subcategory", category: cat, subcategory: sub, resultPath: path,
               content: entry.mime_type.indexOf("image/") === 0 ? "img" : "html", contentPath: entry.data_uri}});"""


def _opening_on(report, path, out, view=None):
    """A copy of the report that opens on one entry (the report's single-page app has no URL per
    entry), or on the view that the JavaScript statement ``view`` sets."""
    view = view or _OPEN_ENTRY.format(path=json.dumps(path))
    script = f"""<script>
(function open_entry() {{
  if (typeof app === "undefined") {{ return setTimeout(open_entry, 50); }}
  {view}
}})();
</script>
"""
    html = report.read_text(encoding="utf-8")
    i = html.rindex("</body>")
    out.write_text(html[:i] + script + html[i:], encoding="utf-8")
    return out


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    import yaml

    work = tmp_path_factory.mktemp("report_smoke")
    config = yaml.safe_load(SMOKE.read_text())
    for name, caption in FIGURE_CAPTIONS.items():
        config["studies"]["single_link"]["figures"][name]["caption"] = caption
    (work / "smoke.yaml").write_text(yaml.safe_dump(config, sort_keys=False))
    _snakemake(work, work / "smoke.yaml", "-j2", *TARGETS)
    _snakemake(work, work / "smoke.yaml", "--report", str(work / "report.html"), *TARGETS)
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


def test_entries_are_in_natural_order_with_their_own_captions(report, shots):
    """The single-link figures list as Fig. 2, Fig. 3, Fig. 10 (not as strings: 10 before 2), and each
    entry's description names its paper figure, what it shows and the units."""
    listing = _opening_on(report, None, shots / "figures_list.html",
                          view='app.setView({navbarMode: "subcategory", category: "single_link", subcategory: "Figures"});')
    dom = _chromium(listing, shots / "profile", "--dump-dom")
    found = [dom.find(c.split(":")[0] + "<") for c in ("Fig. 2:", "Fig. 3:", "Fig. 10:")]
    assert all(i >= 0 for i in found) and found == sorted(found), found
    expected = {"smoke_sl_periodic": ("Fig. 10: periodic perturbations y1, y2", "y1 in rad, y2 in m"),
                "smoke_sl_mean_snr": ("Fig. 2: mean SNR per level, first iteration", "(dB)"),
                "smoke_sl_tip": ("Fig. 3: tip path, flexible vs rigid", "in m"),
                "smoke_sl_torque": ("torque", "N·m")}
    for name, (title, unit) in expected.items():
        path = f"results/figures/{name}.png"
        page = _opening_on(report, path, shots / f"info_{name}.html",
                           view=f"app.showResultInfo({json.dumps(path)});")
        dom = _chromium(page, shots / "profile", "--dump-dom")
        assert "Description" in dom, name
        assert f"<strong>{title}</strong>" in dom and "Shows the " in dom and unit in dom, (name, dom[-3000:])
    table = "results/tables/smoke_sl_first.html"
    dom = _chromium(_opening_on(report, table, shots / "info_table.html",
                                view=f"app.showResultInfo({json.dumps(table)});"), shots / "profile", "--dump-dom")
    assert "Compares the nine trials of the first L9 iteration" in dom and "kp1 in N·m/rad" in dom

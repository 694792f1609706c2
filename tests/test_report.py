"""The design review report: content, inline images, failed constraints first, and a real browser."""

import base64
import os
import json
import re
import shutil
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT, package

package("build123d")

from hdcad.model import Mesh, load_design  # noqa: E402
from hdcad.model.design import write_design  # noqa: E402
from hdcad.report import build_report, constraint_rows  # noqa: E402
from hdcad.model.analysis import analyze  # noqa: E402

INITIAL = ROOT / "templates" / "xb60-initial.toml"
#: The template's face optimum (linear coning, tapered and crowned teeth), its teeth 0.002 thinner: feasible at every
#: section with a margin.
FEASIBLE = Mesh(2.0116, 2.0736, 2.0446, 1.56, 1.035, 0.9, -0.3133, -0.0762)
#: The design section's optimum: straight teeth, interfering along the face.
PLANAR = Mesh(2.59, 2.5178, 1.9, 1.5030, 0.8924, 0.9)


def quick(design):
    """The design with a Monte Carlo sample of 1,000 for its tolerance analysis (the template's 10,000 take a quarter
    of a minute over the face): the report's tolerance section is the same code on fewer samples."""
    from dataclasses import replace

    return replace(design, tolerances=replace(design.tolerances, samples=1000))


def hdcad(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd)  # fmt: skip


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    out = tmp_path_factory.mktemp("report")
    feasible = out / "feasible.toml"
    write_design(quick(load_design(INITIAL).with_mesh(FEASIBLE)), feasible)
    write_design(quick(load_design(INITIAL).with_mesh(PLANAR)), out / "planar.toml")
    cases = out / "cases.json"
    run = hdcad("optimize", INITIAL, "--cases", "--population", "24", "--generations", "4", "--local-starts", "2",
                "--results", cases, "--json", "--pareto", out / "front.png")  # fmt: skip
    assert run.returncode == 0, run.stderr
    (out / "cases-stdout.json").write_text(run.stdout)
    fem = None
    if shutil.which("ccx") or os.environ.get("CI"):  # under CI the FE section is required
        run = hdcad("fem", feasible, "--mesh-size", "0.1", "-o", out / "fem", "--compare", INITIAL)
        assert run.returncode == 0, run.stderr
        fem = out / "fem" / "summary.json"
    return out, feasible, cases, fem


@pytest.fixture(scope="module")
def feasible_html(files, request):
    out, feasible, cases, fem = files
    page = out / "feasible.html"
    extra = ["--fem", fem] if fem else []
    for design in (feasible, INITIAL):  # two datasheets side by side: the report's widest table
        sheet = out / f"sheet-{design.stem}"
        run = hdcad("datasheet", design, "--no-fe", "-o", sheet)
        assert run.returncode == 0, run.stderr
        extra += ["--datasheet", sheet / "datasheet.json"]
    if fem:  # and the loaded solve's summary beside the deformation's
        extra += ["--fem", request.getfixturevalue("torque_run")[3] / "summary.json"]
    run = hdcad("report", feasible, "--compare", INITIAL, "--optimization", cases, "--planar", out / "planar.toml", *extra,
                "-o", page)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert str(page) in run.stdout
    return page


def _inline_images(html):
    return re.findall(r'<img src="([^"]+)"', html)


def test_feasible_report_holds_everything_inline(feasible_html, files, request):
    html = feasible_html.read_text()
    # self-contained: no external references of any kind
    assert not re.search(r'(src|href)="(?!data:)', html)
    assert "<link" not in html and "<script" not in html and "url(" not in html
    images = _inline_images(html)
    # c/g against the initial design, the face's sections and modified teeth, close view, whole ring, mesh check,
    # tolerances, Pareto front
    assert len(images) == 8
    assert 'id="face-table"' in html and "feasible at every section" in html and 'id="fig-teeth"' in html
    # the design section's optimum beside it, judged over the same face: it interferes at the ends
    planar = re.search(r'<table id="face-planar-table">(.*?)</table>', html, re.S).group(1)
    assert planar.count('class="fail"') >= 2 and "fails g3" in planar
    for src in images:
        assert src.startswith("data:image/png;base64,")
        assert base64.b64decode(src.split(",", 1)[1])[:8] == b"\x89PNG\r\n\x1a\n"
    assert html.count('<svg class="solid-view"') == 3  # flexspline, circular spline, cam
    assert 'id="verdict">feasible' in html
    # the numbers are the model's
    design = load_design(files[1])
    report = analyze(design)
    assert f"{report['phi_a_deg']:.3f}" in html and f"{report['w0_mm']:.4f}" in html
    assert "xb60-initial" in html  # the compared design
    cases = json.loads(files[2].read_text())["cases"]
    assert len(cases) == 5
    for case in cases:
        assert f"{case['phi_a_deg']:.3f}" in html
        assert f"{case['ga']['F']:.3f}" in html  # the seed's GA beside the default
        assert f"{case['seed']['fem_stress_mpa']:.1f}" in html  # the seed's table beside ours
    assert "mesh interference check" not in html  # no "not available" note for a buildable design
    # the tolerance section: the yield of this design under the template's example tolerances
    from hdcad.model.tolerance import analyze_tolerances

    tol = analyze_tolerances(design, design.tolerances)
    assert 'id="tolerance"' in html and f"{100 * tol.yield_:.2f} %" in html
    assert 'id="inspection"' in html and f"{report['inspection']['flexspline']['over_balls_mm']:.4f}" in html
    assert "0.5 µm" in html and "teeth within Jm" in html
    # the angular backlash: the model's in the design table, and model and solids in the check section
    largest = report["angular_backlash"]["largest_arcsec"]
    assert f"{largest:.2f}" in html[:html.index('id="check"')]
    angular = html[html.index('id="angular"'):]
    assert f"{largest:.2f} arcsec" in angular and "pass" in angular.split("</p>")[0]
    if files[3] is not None:  # the FEM section, with the seed's ratio beside ours
        fem = json.loads(files[3].read_text())
        assert f"{fem['result']['max_von_mises_mpa']:.1f} MPa" in html
        assert f"{fem['compare']['ratio']:.3f}" in html and "0.685" in html
        torque = request.getfixturevalue("torque_run")[2]
        assert f"{torque['torsional_stiffness_nm_per_rad']:.4g} Nm/rad" in html
        assert f"<strong>{torque['teeth_in_contact']}</strong> tooth pairs in contact" in html


def test_optimize_cases_prints_its_results_as_json_and_plots_their_front(files):
    """optimize --cases --json prints what --results writes (each case, the front's size) and --pareto plots it."""
    out, cases = files[0], json.loads(files[2].read_text())
    printed = json.loads((out / "cases-stdout.json").read_text())
    assert printed["cases"] == cases["cases"] and len(printed["cases"]) == 5
    assert printed["front"] == cases["front_summary"] and printed["front"]["size"] == len(cases["front"]) > 0
    assert (out / "front.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_infeasible_report_shows_failed_constraints_first(tmp_path):
    design = quick(load_design(INITIAL))
    html = build_report(design, check=True, solids=True)
    assert 'id="verdict">infeasible' in html
    report = analyze(design)
    failed = [name for name, value in report["constraints"].items() if value < 0]
    assert failed  # fused FS roots, thin CS tips, interference
    order = re.findall(r'data-constraint="(g\d)"', html)
    assert order[: len(failed)] == failed
    assert set(order[len(failed) :]) == set(report["constraints"]) - set(failed)
    rows = constraint_rows(design, report)
    assert [row["passed"] for row in rows] == sorted(row["passed"] for row in rows)
    # an outline with fused roots has no solid: said, not drawn
    assert "views of the solids: not available" in html and "fused" in html
    # the c/g plot, the face's sections and the tolerance figure (the template carries example tolerances; none is
    # delivered)
    assert html.count("<img ") == 3 and "<svg" not in html
    assert 'id="tolerance"' in html and "0.00 %" in html
    path, initial = tmp_path / "initial.html", tmp_path / "xb60-initial.toml"
    write_design(design, initial)
    run = hdcad("report", initial, "-o", path)
    assert run.returncode == 0, run.stderr
    assert path.exists() and "Design review: xb60-initial" in path.read_text()



@pytest.mark.slow
def test_tolerance_section_sets_the_robust_optimum_beside_the_design():
    from hdcad import Drive
    from hdcad.model.tolerance import analyze_tolerances
    from hdcad.report import build_pages

    design = load_design(INITIAL).with_mesh(FEASIBLE)
    # a design moved away from g3's limit stands in for a robust optimum
    from dataclasses import replace

    robust = design.with_mesh(replace(FEASIBLE, x1=FEASIBLE.x1 - 0.01))  # a thinner FS tooth: more clearance
    html, markdown = build_pages(Drive(design), check=False, solids=False, robust=Drive(robust))
    section = html[html.index('id="tolerance"'):html.index('id="inspection"')]
    assert "this design" in section and "robust optimum" in section
    for d in (design, robust):
        tol = analyze_tolerances(d, design.tolerances)
        ang = tol.to_json()["angular_backlash_arcsec"]
        for text in (section, markdown):
            assert f"{100 * tol.yield_:.2f} %" in text
            assert f"{ang['p50']:.2f}" in text and f"{ang['p95']:.2f}" in text
    assert section.count("<img ") == 2  # one figure per design
    largest = Drive(design).analysis["angular_backlash"]["largest_arcsec"]
    assert f"Angular backlash at the output, no load: {largest:.2f} arcsec" in markdown

def test_report_command_sets_the_robust_design_beside_and_leaves_out_what_it_is_told(files, tmp_path):
    """report --robust --summary --no-check --no-solids from the command line: both designs' tolerance figures in the
    page and the summary; no mesh check and no views of the solids, each said under "Not shown"."""
    from dataclasses import replace

    from hdcad.model.tolerance import analyze_tolerances

    feasible = files[1]
    robust = tmp_path / "robust.toml"
    write_design(quick(load_design(INITIAL).with_mesh(replace(FEASIBLE, x1=FEASIBLE.x1 - 0.01))), robust)
    page, summary = tmp_path / "r.html", tmp_path / "r.md"
    run = hdcad("report", feasible, "--robust", robust, "--no-check", "--no-solids", "-o", page, "--summary", summary)
    assert run.returncode == 0, run.stderr
    html, markdown = page.read_text(), summary.read_text()
    section = html[html.index('id="tolerance"'):html.index('id="inspection"')]
    yields = [analyze_tolerances(load_design(f), load_design(feasible).tolerances).yield_ for f in (feasible, robust)]
    assert yields[0] != yields[1]
    for text in (section, markdown):
        assert all(f"{100 * y:.2f} %" in text for y in yields) and "robust" in text
    assert section.count("<img ") == 2
    assert 'id="check"' not in html and "Mesh check" not in markdown and 'id="solid-views"' not in html
    assert "<svg" not in html
    shown = html[html.index('id="notes"'):]
    assert "mesh interference check: left out (--no-check)" in shown and "views of the solids: left out (--no-solids)" in shown


@pytest.mark.parametrize(
    "args, key",
    [(["-o", "out.txt"], "-o"), (["--optimization", "missing.json"], "--optimization"), (["--compare", "no.toml"], "no.toml")],
)
def test_report_bad_input_is_one_line_and_writes_nothing(args, key, tmp_path):
    run = hdcad("report", INITIAL, "--no-check", "--no-solids", *args, cwd=tmp_path)
    assert run.returncode == 2
    assert len(run.stderr.strip().splitlines()) == 1 and key in run.stderr
    assert not any(tmp_path.rglob("*.html"))


def test_no_picture_holds_a_blank_band(feasible_html):
    """Every inline picture is drawn edge to edge: no run of blank rows over 8 % of its height (a true-scale axis
    in a figure taller than it leaves one)."""
    import io

    import matplotlib.image

    html = feasible_html.read_text()
    pictures = [src for src in _inline_images(html) if src.startswith("data:image/png;base64,")]
    assert len(pictures) >= 7
    for src in pictures:
        picture = matplotlib.image.imread(io.BytesIO(base64.b64decode(src.split(",", 1)[1])), format="png")
        blank = np.all(picture[..., :3] > 0.98, axis=(1, 2))
        longest = run = 0
        for row in blank:
            run = run + 1 if row else 0
            longest = max(longest, run)
        assert longest < 0.08 * len(blank), (longest, picture.shape)


@pytest.mark.parametrize("width", [1400, 1280, 820])
def test_report_lays_out_in_headless_chromium(feasible_html, width, tmp_path, chromium):
    sync_playwright = package("playwright.sync_api").sync_playwright
    import matplotlib.image

    flags = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
             "--disable-sync", "--no-first-run"]  # fmt: skip
    shot = tmp_path / "report.png"
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=flags)
        page = browser.new_page(viewport={"width": width, "height": 900})
        requests = []
        page.on("request", lambda r: requests.append(r.url))
        page.goto(feasible_html.as_uri())
        layout = page.evaluate(
            """() => ({
                scroll: document.documentElement.scrollWidth,
                inner: window.innerWidth,
                images: Array.from(document.images).map(i => [i.complete && i.naturalWidth > 0,
                    i.getBoundingClientRect().left, i.getBoundingClientRect().right, i.getBoundingClientRect().width]),
                svgs: Array.from(document.querySelectorAll('svg.solid-view')).map(s => [
                    s.getBoundingClientRect().left, s.getBoundingClientRect().right, s.getBoundingClientRect().height]),
                column: (() => { const m = document.querySelector('main'), r = m.getBoundingClientRect(),
                                       pad = parseFloat(getComputedStyle(m).paddingRight);
                                 return r.right - pad; })(),
                tables: Array.from(document.querySelectorAll('table')).map(t => [
                    t.id || (t.previousElementSibling || t.parentElement.previousElementSibling || {}).id || '',
                    t.getBoundingClientRect().right, t.parentElement.scrollWidth, t.parentElement.clientWidth]),
            })"""
        )
        page.screenshot(path=str(shot), full_page=True)
        browser.close()
    assert all(url.startswith(("file:", "data:")) for url in requests)
    assert layout["scroll"] <= layout["inner"]  # nothing overflows the page sideways
    assert len(layout["images"]) == 8 and len(layout["svgs"]) == 3
    for loaded, left, right, w in layout["images"]:
        assert loaded and left >= 0 and right <= width and w > 0.5 * min(width, 1100) - 60
    for left, right, height in layout["svgs"]:
        assert left >= 0 and right <= width and height > 100
    assert len(layout["tables"]) > 10
    if width >= 1280:  # a desktop page: every table whole in the column, none scrolled sideways in its frame
        for name, right, scroll, client in layout["tables"]:
            assert right <= layout["column"] + 0.5 and scroll <= client + 1, (name, right, scroll, client)
    picture = matplotlib.image.imread(shot)
    assert picture.shape[1] == width and picture.shape[0] > 3000
    assert np.std(picture[..., :3]) > 0.05  # drawn, not blank

"""The FreeCAD workbench: installed by `hdcad freecad install`, driven headless by freecadcmd, compared with hdcad.

FreeCAD finds the workbench the way a user's FreeCAD does: HOME points at a temporary folder and the
workbench is installed into that user's Mod folder, which FreeCAD itself names.
"""

import json
import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from conftest import ROOT, tool

from hdcad import Drive
from hdcad.model.design import DesignError, design_from_dict, design_to_dict, load_design

HDCAD = [sys.executable, "-m", "hdcad.cli"]
UP_TO_DATE = ["Up-to-date"]  # a FreeCAD object's State when recomputed without error
CHANGE = {"z1": 100, "z2": 102, "module": 0.6}
#: Values hdcad cannot use: a gear key, a tooth that comes to a point, a [cad] size.
#: A design file of other meshing parameters, imported into the optimized drive.
FEASIBLE = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
#: The headless session's design: straight teeth, so that its dozen rebuilds are prisms'. The GUI session builds the
#: optimum's teeth, modified along the face, in FreeCAD (and test_face_solids opens its STEP there).
SESSION = FEASIBLE
IMPOSSIBLE = {"negative_module": ["module", -1.0], "pointed_tooth": ["x1", 0.5], "long_face": ["face_width", 60.0]}


def _run(args, env, **kwargs):
    return subprocess.run(args, capture_output=True, text=True, env=env, timeout=900, **kwargs)


@pytest.fixture(scope="module")
def optimum_file(template_optimum):
    return template_optimum


@pytest.fixture(scope="module")
def home(tmp_path_factory):
    """A user whose FreeCAD has the workbench, installed by the command at its default place."""
    tool("freecadcmd")
    home = tmp_path_factory.mktemp("home")
    env = {**os.environ, "HOME": str(home)}
    out = _run(HDCAD + ["freecad", "install"], env)
    assert out.returncode == 0, out.stderr
    return home, env


def _mod(home):
    return home / ".local" / "share" / "FreeCAD" / "Mod"


@pytest.fixture(scope="module")
def session(home, tmp_path_factory):
    folder = tmp_path_factory.mktemp("session")
    scratch = folder / "tmp"
    scratch.mkdir()
    settings = {
        "design": str(SESSION), "change": CHANGE, "impossible": IMPOSSIBLE, "face_width": 12.0,
        "exported": str(folder / "exported.toml"), "fcstd": str(folder / "drive.FCStd"), "reopened_module": 0.598,
        "out": str(folder / "seen.json"),
    }  # fmt: skip
    env = {**home[1], "HDCAD_FREECAD_TEST": json.dumps(settings), "TMPDIR": str(scratch)}
    out = _run([tool("freecadcmd"), str(ROOT / "tests" / "freecad" / "headless_session.py")], env)
    assert out.returncode == 0, out.stderr[-2000:]
    seen = json.loads(Path(settings["out"]).read_text())
    assert "error" not in seen, seen["error"]
    return seen, settings, scratch


def _build(design_file, folder):
    out = subprocess.run(HDCAD + ["build", str(design_file), "--format", "step", "--json", "-o", str(folder)],
                         capture_output=True, text=True, timeout=600)  # fmt: skip
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout)["parts"]


@pytest.fixture(scope="module")
def built(optimum_file, tmp_path_factory):
    """hdcad build's parts of the optimum."""
    return _build(optimum_file, tmp_path_factory.mktemp("build"))


@pytest.fixture(scope="module")
def session_built(tmp_path_factory):
    """hdcad build's parts of the headless session's design."""
    return _build(SESSION, tmp_path_factory.mktemp("session-build"))


def _changed(design_file, **changes):
    """The design file's tables with gear, mesh or [cad] keys changed, as the drive object sends them."""
    tables = design_to_dict(load_design(design_file))
    for key, value in changes.items():
        section = next(s for s in ("gear", "mesh") if key in tables[s]) if key != "face_width" else "cad"
        tables.setdefault(section, {})[key] = value
    return tables


def test_the_solids_are_valid_and_have_hdcad_builds_volumes(session, session_built):
    seen = session[0]
    assert seen["type"] == ["Part::FeaturePython", "hdcad::HarmonicDrive", ["hdcad::Part"] * 3]
    assert seen["made"]["state"] == UP_TO_DATE
    made = seen["made"]["parts"]
    assert list(made) == ["flexspline", "circular_spline", "wave_generator"]
    for name, part in made.items():
        assert part["valid"] and part["solids"] == 1, name
        assert part["volume"] == pytest.approx(session_built[name]["volume_mm3"], rel=1e-6), name
    assert len({tuple(round(c, 3) for c in p["color"]) for p in made.values()}) == 3  # hdcad's three colours
    assert seen["compound_volume"] == pytest.approx(sum(p["volume"] for p in made.values()), rel=1e-9)
    # a recompute with nothing changed rebuilds nothing, and leaves every object up to date
    assert seen["unchanged"]["build_seconds"] == seen["made"]["build_seconds"]
    assert all(p["state"] == UP_TO_DATE for p in seen["unchanged"]["parts"].values())
    # a change that leaves the solids (a criterion) recomputes the drive but keeps the very shapes
    assert seen["same_solids"]["state"] == UP_TO_DATE and seen["same_solids"]["kept"]
    assert seen["same_solids"]["build_seconds"] != seen["made"]["build_seconds"]
    assert seen["changed_rebuilt"]


def test_the_properties_are_the_design_files_keys_grouped_as_in_the_file(session):
    seen = session[0]
    tables = design_to_dict(load_design(SESSION))
    properties = seen["made"]["properties"]
    for section in ("gear", "mesh", "criteria", "material"):
        for key, value in tables[section].items():
            assert properties[key] == [section, value], key
    for key, value in tables["optimizer"].items():
        if key != "bounds":
            assert properties[key] == ["optimizer", value], key
    for key, pair in tables["optimizer"]["bounds"].items():
        assert properties[f"bounds_{key}"] == ["optimizer.bounds", pair]
    from hdcad.model.sizes import CadSizes

    sizes = Drive.from_file(SESSION).sizes
    for key in CadSizes.KEYS:
        assert properties[key] == ["cad", getattr(sizes, key)], key
    assert properties["tolerances_seed"][0] == "tolerances"
    for name, where in seen["keys"].items():  # a key's own name, or its section's last word and the key
        section, key = where.rsplit(".", 1)
        assert name in (key, f"{section.split('.')[-1]}_{key}"), (name, where)


#: The unit a key's tooltip must name, by what the key's name says it is.
UNITS = [(r"_um$", "um"), (r"_deg$", "deg"), (r"_gpa$", "GPa"), (r"_strength$", "MPa"), (r"_torque$", "N m"),
         (r"_rpm$", "rpm"), (r"_hours$", ", h"), (r"root_fillet$", "modules"), (r"^mesh\.h[12]$", "modules"),
         (r"^((cad|gear)\.\w*(diameter|thickness|width|length|circle|bore|radius|depth)|gear\.module)$", "mm")]  # fmt: skip


def test_every_property_says_what_it_is_and_its_unit(session, templates):
    """Each tooltip names the file's key, then what it is: where the template comments the key, that comment,
    and the unit its name implies; hdcad/MODEL.md last."""
    import re

    tooltips = session[0]["tooltips"]
    comments = {}
    section = None
    for line in (templates / "xb60-initial.toml").read_text().splitlines():
        header = re.match(r"\[([a-z.]+)\]", line)
        if header:
            section = header.group(1)
        entry = re.match(r"([A-Za-z0-9_]+) = [^#]*#\s*(.+)$", line)
        if entry and not line.startswith("#"):
            comments[f"{section}.{entry.group(1)}"] = entry.group(2).strip()
    assert len(comments) >= 30
    commented = with_unit = 0
    for name, where in session[0]["keys"].items():
        tip = tooltips[name]
        assert tip.startswith(f"{where}: ") and tip.endswith(" (hdcad/MODEL.md)"), (name, tip)
        note = tip[len(where) + 2:-len(" (hdcad/MODEL.md)")]
        assert len(note) >= 2 and note != where, (name, tip)
        if where in comments:
            assert note.startswith(comments[where]), (name, tip, comments[where])
            commented += 1
        units = [unit for pattern, unit in UNITS if re.search(pattern, where)]
        assert all(unit in note for unit in units), (name, tip, units)
        with_unit += bool(units)
    assert commented == len([w for w in comments if w in session[0]["keys"].values()]) >= 30
    assert with_unit >= 40


def test_a_new_gear_size_rebuilds_with_its_tip_radius(session):
    seen = session[0]
    changed = seen["changed"]
    assert changed["state"] == UP_TO_DATE, changed["status"]
    drive = Drive(design_from_dict(_changed(SESSION, **CHANGE)))
    parts = changed["parts"]
    assert parts["flexspline"]["r_max"] == pytest.approx(drive.geometry.ra1, abs=1e-6)
    assert changed["ra1"] == pytest.approx(drive.geometry.ra1, abs=1e-9)
    assert parts["circular_spline"]["r_min"] == pytest.approx(drive.geometry.ra2, abs=1e-6)
    assert drive.geometry.ra1 != pytest.approx(seen["made"]["ra1"], abs=0.1)
    # the [cad] sizes left at their defaults follow the new gear
    assert changed["properties"]["cs_outer_diameter"][1] == drive.sizes.cs_outer_diameter
    assert drive.sizes.cs_outer_diameter != seen["made"]["properties"]["cs_outer_diameter"][1]


@pytest.mark.parametrize("case", list(IMPOSSIBLE))
def test_an_impossible_value_is_hdcads_error_and_the_last_shape_stays(session, case):
    seen = session[0]
    name, value = IMPOSSIBLE[case]
    broken = seen[case]
    assert "Invalid" in broken["state"]
    with pytest.raises(DesignError) as hdcad_says:
        Drive(design_from_dict(_changed(SESSION, **{**CHANGE, name: value}))).require_solids()
    assert broken["status"] == str(hdcad_says.value)
    for part, shape in broken["parts"].items():
        assert shape["volume"] == seen["changed"]["parts"][part]["volume"], part
    assert seen["recovered"]["state"] == UP_TO_DATE


def test_a_cad_size_set_is_kept_and_the_sizes_that_follow_it_move(session):
    seen, settings, _ = session
    after = seen["face_width"]
    assert after["state"] == UP_TO_DATE
    assert after["parts"]["wave_generator"]["height"] == pytest.approx(settings["face_width"], abs=1e-9)
    written = tomllib.loads(Path(settings["exported"]).read_text())
    assert written["cad"] == {"face_width": settings["face_width"]}  # cam_width follows it, not written
    assert written["gear"]["z1"] == CHANGE["z1"] and written["gear"]["module"] == CHANGE["module"]
    imported = seen["imported"]
    for part, shape in imported["parts"].items():
        assert shape["volume"] == pytest.approx(after["parts"][part]["volume"], rel=1e-12), part


def test_the_drive_shows_every_radius_and_semi_axis_of_the_model(session):
    """The read-only results of the drive object are the model's (hdcad/MODEL.md 2 and 3), to the digit."""
    made = session[0]["made"]["results"]
    geometry = Drive(load_design(SESSION)).geometry
    for key in ("ra1", "rf1", "ra2", "rf2", "a", "b", "w0"):
        assert made[key] == pytest.approx(float(getattr(geometry, key)), rel=1e-12, abs=1e-12), key


def test_a_saved_document_reopens_and_rebuilds(session):
    seen, settings, scratch = session
    assert seen["reopened_group"] == ["Flexspline", "CircularSpline", "WaveGenerator"]
    before, after = seen["face_width"]["properties"], seen["reopened"]["properties"]
    assert after.keys() == before.keys()
    for name, (section, value) in before.items():  # a FreeCAD document keeps a float to 16 significant digits
        assert after[name][0] == section
        if isinstance(value, float):
            assert after[name][1] == pytest.approx(value, rel=1e-15, abs=1e-300), name
        else:
            assert after[name][1] == value, name
    rebuilt = seen["reopened_rebuilt"]
    assert rebuilt["state"] == UP_TO_DATE
    drive = Drive(design_from_dict(_changed(SESSION, **{**CHANGE, "module": settings["reopened_module"]},
                                            face_width=settings["face_width"])))  # fmt: skip
    assert rebuilt["parts"]["flexspline"]["r_max"] == pytest.approx(drive.geometry.ra1, abs=1e-6)
    assert not [p for p in scratch.iterdir() if p.name.startswith("hdcad-")]  # no BREP folder left behind


def test_a_killed_service_is_started_again_on_the_next_recompute(session):
    after = session[0]["after_kill"]
    assert after["state"] == UP_TO_DATE, after["status"]
    assert after["pid"] != after["killed"]


def test_install_writes_a_small_mod_folder_and_uninstall_leaves_nothing(home, tmp_path):
    folder = _mod(home[0]) / "hdcad"
    assert sorted(p.name for p in folder.iterdir()) == ["Init.py", "InitGui.py"]
    other = tmp_path / "Mod"
    other.mkdir()
    (other / "Gears").mkdir()  # another workbench stays as it is
    out = _run(HDCAD + ["freecad", "install", "--mod-dir", str(other)], home[1])
    assert out.returncode == 0, out.stderr
    assert str(ROOT / "hdcad" / "freecad" / "mod") in (other / "hdcad" / "Init.py").read_text()
    out = _run(HDCAD + ["freecad", "uninstall", "--mod-dir", str(other)], home[1])
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in other.iterdir()) == ["Gears"]


def test_bad_mod_folders_are_one_line_errors_and_change_nothing(home, tmp_path):
    a_file = tmp_path / "Mod"
    a_file.write_text("")
    out = _run(HDCAD + ["freecad", "install", "--mod-dir", str(a_file)], home[1])
    assert out.returncode == 2 and out.stderr.count("\n") == 1 and str(a_file) in out.stderr
    foreign = tmp_path / "other"
    (foreign / "hdcad").mkdir(parents=True)
    (foreign / "hdcad" / "Init.py").write_text("# somebody else's\n")
    for action in ("install", "uninstall"):
        out = _run(HDCAD + ["freecad", action, "--mod-dir", str(foreign)], home[1])
        assert out.returncode == 2 and out.stderr.count("\n") == 1, out.stderr
        assert (foreign / "hdcad" / "Init.py").read_text() == "# somebody else's\n"


def test_the_readmes_freecad_example_runs(home, tmp_path):
    import re

    blocks = re.findall(r"```python freecad\n(.*?)```", (ROOT / "README.md").read_text(), flags=re.S)
    assert len(blocks) == 1
    printed = tmp_path / "printed.txt"
    script = tmp_path / "example.py"
    script.write_text(f"import sys\nsys.stdout = open({str(printed)!r}, 'w')\n"
                      + blocks[0].replace("exports/xb60/optimum.toml", str(SESSION)))  # fmt: skip
    out = _run([tool("freecadcmd"), str(script)], home[1], cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert printed.read_text().split() == ["150", "['Up-to-date']", "True", "12.0"]
    assert tomllib.loads((tmp_path / "xb60-wide.toml").read_text())["cad"] == {"face_width": 12.0}


@pytest.fixture(scope="module")
def gui(home, session, tmp_path_factory):
    """The workbench in FreeCAD's GUI on a virtual display: its commands run as a user runs them."""
    folder = tmp_path_factory.mktemp("gui")
    shot = ROOT / "exports" / "freecad" / "hdcad-workbench.png"
    shot.parent.mkdir(parents=True, exist_ok=True)
    settings = {"template": str(ROOT / "templates" / "xb60-initial.toml"), "out": str(folder / "seen.json"),
                "screenshot": str(folder / "screenshot.png"), "fcstd": session[1]["fcstd"],
                "exported": str(folder / "exported.toml"), "imported": str(FEASIBLE)}  # fmt: skip
    env = {**home[1], "HDCAD_FREECAD_TEST": json.dumps(settings), "QTWEBENGINE_DISABLE_SANDBOX": "1"}
    command = [tool("xvfb-run"), "-a", "-s", "-screen 0 1600x1000x24", tool("freecad"),
               str(ROOT / "tests" / "freecad" / "gui_session.py")]  # fmt: skip
    out = _run(command, env)
    seen = json.loads(Path(settings["out"]).read_text())
    assert "error" not in seen, seen["error"] + out.stderr[-2000:]
    os.replace(settings["screenshot"], shot)  # the README's picture, whole or not at all
    return seen, shot, folder


def test_the_toolbar_and_menu_hold_every_command(gui):
    seen = gui[0]
    parts = ["Flexspline", "CircularSpline", "WaveGenerator"]
    assert seen["saved_tree"] == {"HarmonicDrive": parts, "Imported": [p + "001" for p in parts]}
    names = ["New drive", "Import design file", "Export design file", "Analyse", "Optimize", "Check",
             "Design review report"]  # fmt: skip
    assert seen["workbench"] == "HdcadWorkbench"
    assert seen["toolbar"] == names and seen["menu"] == names
    # seven commands, seven icons, each drawn
    assert set(seen["icons"]) == set(names) and all(visible for _, visible in seen["icons"].values())
    assert len({digest for digest, _ in seen["icons"].values()}) == len(names)
    assert seen["messages"] == []  # no command failed
    # a fresh FreeCAD shows 2 decimals: the workbench says how to read the meshing parameters
    assert "the property editor shows 2 decimals" in seen["activated"]


def test_a_new_drive_that_cannot_be_built_is_in_error_and_analysed(gui, templates):
    from hdcad.model.analysis import analyze, summary_text

    seen = gui[0]
    design = load_design(templates / "xb60-initial.toml")
    with pytest.raises(DesignError) as hdcad_says:
        Drive(design).require_solids()
    assert "Invalid" in seen["new"]["state"] and seen["new"]["status"] == str(hdcad_says.value)
    # FreeCAD may stamp each message with the time (a report-view preference): the line is what follows it
    shown = [re.sub(r"^\d{1,2}:\d{2}:\d{2}  ", "", line) for line in seen["analyse"].splitlines()]
    for line in summary_text(design, analyze(design)).splitlines()[1:]:
        assert line in shown, line


def test_optimize_shows_its_generations_and_writes_the_optimum_back(gui, optimum_file, built):
    seen = gui[0]
    shown = [m.split("generation ")[1].split(",")[0].split("/") for m in seen["status"] if "optimize: generation" in m]
    steps, totals = [int(k) for k, _ in shown], {int(n) for _, n in shown}
    design = load_design(ROOT / "templates" / "xb60-initial.toml")
    assert totals == {design.optimizer.ga_size(face=True)[1]}  # the face objective's GA
    assert len(steps) >= 5 and steps == sorted(steps) and steps[-1] >= 0.9 * max(totals)
    assert any(m.startswith("hdcad optimize: done") for m in seen["status"])
    optimized = seen["optimized"]
    assert optimized["state"] == UP_TO_DATE
    expected = load_design(optimum_file).mesh
    for key, value in optimized["mesh"].items():
        assert value == pytest.approx(getattr(expected, key), abs=1e-12), key
    for volume, name in zip(optimized["volumes"], ("flexspline", "circular_spline", "wave_generator")):
        assert volume == pytest.approx(built[name]["volume_mm3"], rel=1e-6), name
    assert optimized["children"] == ["Flexspline", "CircularSpline", "WaveGenerator"]
    assert len({tuple(round(c, 3) for c in color) for color in optimized["colors"]}) == 3


def test_check_and_report_run_from_the_workbench(gui):
    seen = gui[0]
    assert "geometry: accepted (no overlap)" in seen["check_report"], seen["check_report"][-3000:]
    assert len(seen["browser"]) == 1 and seen["browser"][0].endswith("xb60-initial.html")
    assert seen["report_file"] > 100_000


def test_the_design_file_commands_and_a_command_without_a_drive(gui, optimum_file):
    """Export writes the drive's properties as they stand (the optimum); import sets them from another file and
    rebuilds; a command with no drive to act on says so."""
    seen = gui[0]
    assert any("select a harmonic drive first" in m for m in seen["without_drive"]), seen["without_drive"]
    exported = gui[2] / "exported.toml"
    assert f"design written to {exported}" in seen["export_report"]
    written, optimum = load_design(exported), load_design(optimum_file)
    for key, value in seen["optimized"]["mesh"].items():
        assert getattr(written.mesh, key) == pytest.approx(value, abs=1e-12), key
    assert written.gear == optimum.gear and written.coning == optimum.coning
    imported, other = seen["imported"], load_design(FEASIBLE)
    assert "Up-to-date" in imported["state"] and "Invalid" not in imported["state"], imported["status"]  # the tree
    # item stays "Expanded" from the screenshot
    assert imported["source"] == str(FEASIBLE)
    for key, value in imported["mesh"].items():
        assert value == pytest.approx(getattr(other.mesh, key), abs=1e-12), key
    assert any(abs(getattr(other.mesh, k) - v) > 1e-3 for k, v in seen["optimized"]["mesh"].items())


def test_the_screenshot_shows_the_drive(gui):
    import numpy as np
    from PIL import Image

    rgb = np.asarray(Image.open(gui[1]).convert("RGB"), dtype=int)
    assert rgb.shape[1] >= 1200
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    orange = (r - b > 80) & (r > g) & (g > b)  # the cam's colour, shaded
    assert orange.mean() > 0.01


def test_uninstall_from_the_users_mod_folder(home, session, gui):
    """Last of the module: the user's Mod folder is left empty."""
    out = _run(HDCAD + ["freecad", "uninstall"], home[1])
    assert out.returncode == 0, out.stderr
    assert list(_mod(home[0]).iterdir()) == []


def _service():
    return subprocess.Popen(HDCAD[:1] + ["-m", "hdcad.freecad.service"], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, text=True, cwd=ROOT)  # fmt: skip


def _ask(process, line):
    process.stdin.write(line + "\n")
    process.stdin.flush()
    return json.loads(process.stdout.readline())


def test_the_service_answers_bad_requests_with_one_line_and_keeps_running(tmp_path):
    process = _service()
    try:
        assert json.loads(process.stdout.readline())["ready"]
        for line, words in (("not json", "request: not JSON"), ('{"op": "fly"}', "op = 'fly': unknown request"),
                            (json.dumps({"op": "load", "path": str(tmp_path / "none.toml")}), "cannot read")):
            reply = _ask(process, line)
            assert reply["ok"] is False and reply["kind"] == "design" and words in reply["error"], reply
            assert "\n" not in reply["error"]
        bad = _ask(process, json.dumps({"op": "build", "tables": {"gear": {}}, "folder": str(tmp_path)}))
        assert bad["kind"] == "design" and bad["error"] == "[mesh] is missing"
        assert list(tmp_path.iterdir()) == []  # nothing written for a design that cannot be built
    finally:
        process.stdin.close()
        assert process.wait(timeout=60) == 0  # stdin closed: the service ends


def test_a_report_after_a_check_of_the_same_design_shows_that_check(monkeypatch, tmp_path):
    """The workbench's Report after its Check on an unchanged drive takes the check made, and views the parts last
    built for the tree where they are the design's solids; a drive changed since, or renamed, gets its own check."""
    from types import SimpleNamespace

    import hdcad.cad.check
    import hdcad.report
    from hdcad.freecad.service import Service

    made, checked, shown = [], [], []

    def check(drive, *args, **kwargs):
        checked.append(drive)
        made.append(SimpleNamespace(overlapping=[]))
        return made[-1]

    monkeypatch.setattr(hdcad.cad.check, "check", check)
    monkeypatch.setattr(hdcad.cad.check, "summary_text", lambda result, drive: "checked")
    monkeypatch.setattr(hdcad.report, "build_pages", lambda drive, *a, check_result=None, parts=None, **k:
                        shown.append((drive, check_result, parts)) or ("<html></html>", ""))  # fmt: skip
    tables = design_to_dict(load_design(FEASIBLE))
    service = Service()
    assert service.handle({"op": "build", "tables": tables, "name": "a", "folder": str(tmp_path)})["ok"]
    assert service.handle({"op": "check", "tables": tables, "name": "a"})["ok"]
    for name, changed in (("a", {}), ("a", {"c": tables["mesh"]["c"] + 0.01}), ("b", {})):
        request = {"tables": {**tables, "mesh": {**tables["mesh"], **changed}}, "name": name}
        assert service.handle({"op": "report", **request, "path": str(tmp_path / f"{name}.html")})["ok"]
    assert len(made) == 1 and [result for _, result, _ in shown] == [made[0], None, None]
    assert shown[0][0] is checked[0] and len({id(drive) for drive, _, _ in shown}) == 3
    assert shown[1][0].design.mesh.c == pytest.approx(tables["mesh"]["c"] + 0.01) and shown[2][0].name == "b"
    # the parts built for the tree are viewed where they are the design's solids (a name is not in them)
    from build123d import import_brep

    built = shown[0][2]
    assert list(built) == ["flexspline", "circular_spline", "wave_generator"]
    for name, part in built.items():  # the very parts whose BREP the build wrote
        assert part.volume == pytest.approx(import_brep(str(tmp_path / f"{name}.brep")).volume, rel=1e-9), name
    assert shown[1][2] is None and shown[2][2] is built


def test_the_service_writes_a_design_it_cannot_build(tmp_path):
    """The seed's initial design (its FS roots fused: no solids) loads and writes back as the file it was, as
    `hdcad optimize -o` writes one; building it is refused, and a bad table is refused with nothing written."""
    initial = ROOT / "templates" / "xb60-initial.toml"
    process = _service()
    try:
        process.stdout.readline()
        loaded = _ask(process, json.dumps({"op": "load", "path": str(initial)}))
        built = _ask(process, json.dumps({"op": "build", "tables": loaded["tables"], "folder": str(tmp_path)}))
        out = tmp_path / "initial.toml"
        written = _ask(process, json.dumps({"op": "write", "tables": loaded["tables"], "name": "xb60-initial",
                                            "path": str(out)}))  # fmt: skip
        bad_tables = {**loaded["tables"], "mesh": {**loaded["tables"]["mesh"], "w": "far"}}
        bad = _ask(process, json.dumps({"op": "write", "tables": bad_tables, "path": str(tmp_path / "bad.toml")}))
    finally:
        process.stdin.close()
        process.wait(timeout=60)
    assert built["ok"] is False and built["kind"] == "design" and "fused" in built["error"]
    assert written["ok"] is True and written["path"] == str(out)
    back, original = load_design(out), load_design(initial)
    # the same design: the workbench writes the [cad] sizes it shows (the defaults filled in) as keys
    assert {k: v for k, v in design_to_dict(back).items() if k != "cad"} == \
        {k: v for k, v in design_to_dict(original).items() if k != "cad"}  # fmt: skip
    assert Drive(back).sizes == Drive(original).sizes
    assert bad["ok"] is False and bad["kind"] == "design" and "mesh.w" in bad["error"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["initial.toml"]


def test_the_service_gives_cad_sizes_as_their_kinds(tmp_path, templates):
    """A size written as a whole number in the file is a float, as its property is, and so is its default."""
    path = tmp_path / "whole.toml"
    path.write_text((ROOT / "tests" / "benchmarks" / "xb60-feasible.toml").read_text()
                    + "\n[cad]\nface_width = 12\nhub_bolt_count = 6\n")  # fmt: skip
    process = _service()
    try:
        process.stdout.readline()
        reply = _ask(process, json.dumps({"op": "load", "path": str(path)}))
    finally:
        process.stdin.close()
        process.wait(timeout=60)
    cad, defaults = reply["tables"]["cad"], reply["cad_defaults"]
    assert cad["face_width"] == 12.0 and isinstance(cad["face_width"], float)
    assert cad["hub_bolt_count"] == 6 and isinstance(cad["hub_bolt_count"], int)
    assert defaults["cam_width"] == 12.0 and isinstance(defaults["cam_width"], float)  # the cam follows the face
    assert cad["bearing"] is False

"""Command line: outputs, the JSON contract, and bad input (one line, exit 2, nothing written)."""

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from conftest import ROOT

TEMPLATE = ROOT / "templates" / "xb60-initial.toml"
ANALYZE_KEYS = {
    "w0_mm", "a_mm", "b_mm", "ra1_mm", "rf1_mm", "ra2_mm", "rf2_mm", "h0",
    "tip_thickness_fs_mm", "tip_thickness_cs_mm", "root_space_fs_mm", "root_space_cs_mm",
    "theta_deg", "backlash_um", "clearance_um", "phi_a_deg", "phi_a_total_deg", "phi_a_step_deg",
    "theta_exit_deg", "exit_clearance_um", "constraints", "feasible", "stress_ring_mpa", "objective", "inspection", "angular_backlash",
}  # fmt: skip
#: Where the sections of the face differ (MODEL.md 10).
FACE_KEYS = {"coning", "sections", "phi_a_face_deg", "phi_a_min_deg", "F_face", "feasible_face", "feasible_section"}
SECTION_KEYS = {"u", "distance_mm", "scale", "weight", "design_section", "w0_um", "x1", "phi_a_deg", "g_min_um",
                "exit_clearance_um", "constraints", "failed", "feasible", "backlash_um", "clearance_um"}  # fmt: skip


def hdcad(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True, cwd=cwd
    )


def test_analyze_json_contract(tmp_path):
    out = hdcad("analyze", TEMPLATE, "--json", "--theta-step", "0.25")
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == ANALYZE_KEYS | FACE_KEYS
    assert data["theta_deg"][0] == 0.0 and data["theta_deg"][-1] == 90.0 and len(data["theta_deg"]) == 361
    assert len(data["backlash_um"]) == len(data["clearance_um"]) == 361
    assert set(data["constraints"]) == {f"g{i}" for i in range(1, 9)}
    assert set(data["objective"]) == {"alpha", "beta", "F", "F_section", "kind"}
    assert data["objective"]["F_section"] == pytest.approx(data["phi_a_deg"] - 1.5 * data["w0_mm"])
    assert data["objective"]["kind"] == "face" and data["objective"]["F"] == data["F_face"]
    assert data["F_face"] == pytest.approx(data["phi_a_face_deg"] - 1.5 * data["w0_mm"])
    assert len(data["sections"]) == 5 and all(set(row) == SECTION_KEYS for row in data["sections"])
    assert all(len(row["backlash_um"]) == 361 for row in data["sections"])
    assert data["feasible"] is False  # the seed's initial design: fused FS root under this model


def test_analyze_without_coning_gives_the_planar_contract(tmp_path):
    flat = tmp_path / "flat.toml"
    flat.write_text(TEMPLATE.read_text().replace('law = "linear"', 'law = "none"'))
    data = json.loads(hdcad("analyze", flat, "--json", "--theta-step", "0.25").stdout)
    assert set(data) == ANALYZE_KEYS
    assert set(data["objective"]) == {"alpha", "beta", "F", "kind"} and data["objective"]["kind"] == "section"
    assert data["objective"]["F"] == pytest.approx(data["phi_a_deg"] - 1.5 * data["w0_mm"])


def test_analyze_summary_and_plot(tmp_path):
    png = tmp_path / "c.png"
    out = hdcad("analyze", ROOT / "templates" / "xb60-seed-optimum.toml", "--plot", png)
    assert out.returncode == 0, out.stderr
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    for word in ("Phi_a", "g3", "FAIL", "ring-theory", "w0"):
        assert word in out.stdout


SMALL_RUN = ("--population", "40", "--generations", "8", "--local-starts", "2")


def test_optimize_writes_a_design_that_analyze_accepts(tmp_path):
    best = tmp_path / "best.toml"
    out = hdcad("optimize", TEMPLATE, *SMALL_RUN, "--seed", "3", "--json", "-o", best)
    assert out.returncode == 0, out.stderr
    data = json.loads(out.stdout)
    assert set(data) == {"best", "objective", "phi_a_deg", "w0_mm", "F", "feasible", "phi_a_face_deg", "phi_a_min_deg",
                         "F_face", "feasible_face", "algorithm", "active_constraints", "at_bounds", "bound_gain",
                         "binding_bounds", "evaluations", "seconds", "ga", "modifications"}  # fmt: skip
    assert set(data["best"]) == {"x1", "x2", "h1", "h2", "w", "c", "taper", "crowning"}
    assert data["algorithm"] == "default" and data["F"] >= data["ga"]["F"] and data["F"] == data["F_face"]
    labels = [row["label"] for row in data["modifications"]]
    assert labels == ["straight", "tapered", "tapered and crowned", "planar optimum"]
    straight, tapered, full, flat = data["modifications"]
    assert straight["best"]["taper"] == straight["best"]["crowning"] == tapered["best"]["crowning"] == 0.0
    assert full["best"] == data["best"] and flat["objective"] == "section"
    again = json.loads(hdcad("analyze", best, "--json").stdout)
    assert again["phi_a_deg"] == pytest.approx(data["phi_a_deg"])
    assert again["w0_mm"] == pytest.approx(data["best"]["w"] * 0.4)


def _flat(tmp_path):
    """The template without coning: one section, so that a small run stays quick."""
    flat = tmp_path / "flat.toml"
    flat.write_text(TEMPLATE.read_text().replace('law = "linear"', 'law = "none"'))
    return flat


def test_optimize_weighs_its_objective_by_alpha_and_beta_and_plots_a_front(tmp_path):
    """--alpha/--beta reach the objective the optimizer maximises: F = alpha Phi_a - beta w0 in the JSON, and with
    alpha = 0 the optimum is the smallest w0 the bounds allow (w on its lower bound, F = -beta w_low m). --pareto
    without --cases plots the two-objective front."""
    flat = _flat(tmp_path)
    weighted = json.loads(hdcad("optimize", flat, *SMALL_RUN, "--alpha", "2", "--beta", "3", "--json").stdout)
    assert weighted["objective"] == "face" and weighted["feasible"]
    assert weighted["F"] == pytest.approx(2 * weighted["phi_a_deg"] - 3 * weighted["w0_mm"], abs=1e-9)
    png = tmp_path / "front.png"
    run = hdcad("optimize", flat, *SMALL_RUN, "--alpha", "0", "--beta", "1", "--pareto", png)
    assert run.returncode == 0, run.stderr
    low = float(re.search(r"^w = \[([0-9.]+),", flat.read_text(), re.M).group(1))
    module = float(re.search(r"^module = ([0-9.]+)", flat.read_text(), re.M).group(1))
    only_w0 = json.loads(hdcad("optimize", flat, *SMALL_RUN, "--alpha", "0", "--beta", "1", "--json").stdout)
    assert only_w0["feasible"] and only_w0["best"]["w"] == pytest.approx(low, abs=1e-6)
    assert only_w0["F"] == pytest.approx(-low * module, abs=1e-6)
    front = int(re.search(r"Pareto front: (\d+) feasible non-dominated designs, plotted in", run.stdout).group(1))
    assert front >= 1 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_optimize_without_the_root_constraints_keeps_the_seeds_five(tmp_path):
    """--no-root-constraints: the optimum is searched and written under g1..g5 alone (MODEL.md 6)."""
    best = tmp_path / "best.toml"
    run = hdcad("optimize", _flat(tmp_path), *SMALL_RUN, "--no-root-constraints", "-o", best)
    assert run.returncode == 0, run.stderr
    assert "root_constraints = false" in best.read_text()
    again = json.loads(hdcad("analyze", best, "--json").stdout)
    assert set(again["constraints"]) == {f"g{i}" for i in range(1, 6)} and again["feasible"]
    assert "g6 to g8 switched off" in hdcad("analyze", best).stdout


@pytest.mark.slow
def test_optimize_same_seed_same_output():
    runs = [hdcad("optimize", TEMPLATE, *SMALL_RUN, "--seed", "5", "--json") for _ in range(2)]
    assert all(r.returncode == 0 for r in runs), runs[0].stderr
    first, second = (json.loads(r.stdout) for r in runs)
    for run in (first, second):
        for part in (run, *run["modifications"]):
            part.pop("seconds")
    assert first == second


@pytest.mark.slow
def test_optimize_says_what_holds_the_optimum():
    """The default run on XB60 case III: g3 and g4 active, c on its upper bound, and the advice to widen it."""
    out = hdcad("optimize", TEMPLATE)
    assert out.returncode == 0, out.stderr
    assert re.search(r"active constraints .*g3 .*g4 ", out.stdout)
    assert re.search(r"c = 0\.9000 on its upper bound .* it binds, F would rise by about [0-9.]+ per unit of c; "
                     r"widen optimizer\.bounds\.c above 0\.9", out.stdout), out.stdout  # fmt: skip
    assert re.search(r"feasible over the face: yes", out.stdout)
    # the seed's GA alone with the default's budget over the face ends below the default
    seed = hdcad("optimize", TEMPLATE, "--algorithm", "seed", "--population", "100", "--generations", "40", "--json")
    assert seed.returncode == 0, seed.stderr
    data = json.loads(seed.stdout)
    assert data["algorithm"] == "seed" and data["evaluations"] == 100 * 40 and "ga" not in data
    F = float(re.search(r"F_face = ([0-9.]+); every section feasible", out.stdout).group(1))
    assert F > data["F"]


def _variant(tmp_path, old, new):
    text = TEMPLATE.read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new))
    return path


BAD_FILES = [
    ("z2 = 152", "z2 = 153", r"gear\.z2 = 153"),
    ("module = 0.4", "module = -0.4", r"gear\.module = -0\.4"),
    ("module = 0.4", "modul = 0.4", r"gear\.modul = 0\.4"),
    ("x1 = 3.225 ", "", r"mesh\.x1 is missing"),
    ("x1 = [2.0, 5.0]", "x1 = [5.0, 2.0]", r"optimizer\.bounds\.x1 = \[5\.0, 2\.0\]: low > high"),
    ("bore_diameter = 60.0", "bore_diameter = 50.0", r"base circle rb1 = 28\.19\d* mm is not below the tip circle"),
    ("J0_um = 2.0", "J0_um = \"2\"", r"criteria\.J0_um = '2'"),
    ("[mesh]", "[mesh\n", r"not valid TOML"),
    ("z1 = 150", "z1 = 150.5", r"gear\.z1 = 150\.5"),
    ('algorithm = "default"', 'algorithm = "fastest"', r"optimizer\.algorithm = 'fastest': expected one of 'default', 'seed'"),
    ("local_starts = 8", "local_starts = 0", r"optimizer\.local_starts = 0: expected at least 1"),
    ("fs_tip_diameter_um = [-5.0, 5.0]", "fs_tip_diameter_um = [5.0, -5.0]",
     r"tolerances\.fs_tip_diameter_um = \[5\.0, -5\.0\]: lower > upper"),
    ("fs_tip_diameter_um = ", "fs_tip_diameter = ", r"tolerances\.fs_tip_diameter = \[-5\.0, 5\.0\]: unknown key"),
    ("cs_space_width_um = [-3.0, 3.0]", 'cs_space_width_um = [-3.0, "3"]', r"tolerances\.cs_space_width_um = '3': expected a number"),
    ("samples = 10000", "samples = 0", r"tolerances\.samples = 0: expected at least 1"),
]


#: Each command with the output it would write.
OUTPUTS = {
    "analyze": ("--plot", "plot.png"), "optimize": ("-o", "out.toml"), "tolerance": ("--plot", "t.png"), "build": ("-o", "cad"),
    "check": ("--plot", "check.png"), "fem": ("-o", "fem"), "report": ("-o", "report.html"),
}  # fmt: skip


@pytest.mark.parametrize("old,new,pattern", BAD_FILES, ids=[b[2] for b in BAD_FILES])
@pytest.mark.parametrize("command", list(OUTPUTS))
def test_bad_design_files(tmp_path, command, old, new, pattern):
    """Every command reads a design file the same way: one line naming the key and the value, exit 2, nothing written."""
    path = _variant(tmp_path, old, new)
    flag, target = OUTPUTS[command]
    out = hdcad(command, path, flag, tmp_path / target)
    assert out.returncode == 2
    assert out.stdout == ""
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(pattern, lines[0]), out.stderr
    assert "Traceback" not in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml"]  # nothing written


@pytest.mark.parametrize(
    "args,pattern",
    [
        (("analyze", TEMPLATE, "--theta-step", "0"), r"--theta-step = 0"),
        (("analyze", TEMPLATE, "--theta-step", "abc"), r"--theta-step = 'abc'"),
        (("optimize", TEMPLATE, "--population", "-5"), r"--population = -5"),
        (("optimize", TEMPLATE, "--generations", "0"), r"--generations = 0: must be positive"),
        (("optimize", TEMPLATE, "--local-starts", "0"), r"--local-starts = 0: must be positive"),
        (("optimize", TEMPLATE, "--algorithm", "fastest"), r"--algorithm = 'fastest': expected one of default, seed"),
        (("tolerance", TEMPLATE, "--samples", "0"), r"--samples = 0: must be positive"),
        (("optimize", ROOT / "tests" / "benchmarks" / "xb60-feasible.toml", "--robust"),
         r"\[tolerances\]: every interval is \[0, 0\]"),
        (("optimize", TEMPLATE, "--robust", "--pareto", "p.png"), r"--robust: leave out --pareto"),
        (("optimize", TEMPLATE, "--cases", "-o", "best.toml"), r"-o = best\.toml: one design; --cases writes"),
        (("optimize", TEMPLATE, "--cases", "--robust", "-o", "best.toml"), r"-o = best\.toml: one design"),
        (("analyze", "missing.toml"), r"missing\.toml: cannot read"),
        (("frobnicate",), r"invalid choice"),
    ],
)
def test_bad_arguments(tmp_path, args, pattern):
    out = hdcad(*args, cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(pattern, lines[0]), out.stderr
    assert list(tmp_path.iterdir()) == []


def test_build_writes_every_file(tmp_path):
    design = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    out = hdcad("build", design, "-o", tmp_path / "cad", "--format", "step,stl,dxf", "--json")
    assert out.returncode == 0, out.stderr
    info = json.loads(out.stdout)
    names = sorted(p.name for p in (tmp_path / "cad").iterdir())
    assert names == sorted(
        [f"{n}.{ext}" for n in ("flexspline", "circular_spline", "wave_generator", "assembly") for ext in ("step", "stl")]
        + ["flexspline_profile.dxf", "circular_spline_profile.dxf"]
    )
    assert all(p["valid"] for p in info["parts"].values())
    assert 0.0 < info["flank_deviation_um"] <= 0.05
    assert [p.name for p in tmp_path.iterdir()] == ["cad"]  # no staging folder left behind


def test_build_defaults_to_exports_and_its_stl_tolerance_sets_the_mesh(tmp_path):
    """Without -o the files go to exports/<design name>/ under the working folder; a coarser --stl-tolerance
    gives fewer triangles, each vertex still on the solid and its facets within the tolerance of it."""
    import trimesh

    design = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    fine = hdcad("build", design, "--format", "stl", cwd=tmp_path)
    assert fine.returncode == 0, fine.stderr
    made = tmp_path / "exports" / "xb60-feasible"
    assert sorted(p.name for p in made.iterdir()) == sorted(f"{n}.stl" for n in ("flexspline", "circular_spline",
                                                                                  "wave_generator", "assembly"))  # fmt: skip
    coarse = hdcad("build", design, "--format", "stl", "--stl-tolerance", 0.02, "-o", tmp_path / "coarse")
    assert coarse.returncode == 0, coarse.stderr
    from hdcad.drive import Drive

    r_out = Drive.from_file(design).sizes.cs_outer_diameter / 2
    meshes = [trimesh.load(folder / "circular_spline.stl") for folder in (made, tmp_path / "coarse")]
    assert len(meshes[1].faces) < len(meshes[0].faces)
    for mesh, tolerance in zip(meshes, (1e-3, 0.02)):  # the outer cylinder's facets: their sag under the tolerance
        centre = mesh.triangles_center
        radius = np.hypot(centre[:, 0], centre[:, 1])
        outside = (np.abs(mesh.face_normals[:, 2]) < 1e-6) & (radius > r_out - 0.1)
        sag = r_out - radius[outside]
        assert outside.sum() > 100 and np.all(sag > -1e-6) and tolerance / 4 < sag.max() <= tolerance, sag.max()


@pytest.mark.parametrize(
    "args,pattern",
    [
        (("build", ROOT / "templates" / "xb60-seed-optimum.toml"), r"CS tooth is pointed"),
        (("build", ROOT / "templates" / "xb60-initial.toml"), r"FS root is fused"),
        (("build", ROOT / "tests" / "benchmarks" / "xb60-feasible.toml", "--format", "step,iges"), r"--format = step,iges"),
    ],
)
def test_build_rejects_unbuildable_designs_before_writing(tmp_path, args, pattern):
    out = hdcad(*args, "-o", tmp_path / "cad", cwd=tmp_path)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and re.search(pattern, lines[0]), out.stderr
    assert list(tmp_path.iterdir()) == []


def test_a_terminated_build_leaves_nothing_and_a_killed_ones_staging_is_cleared(tmp_path):
    """SIGTERM mid-write: exit 143, the staging folder gone, no output folder. A staging folder left by a process
    that no longer runs (a SIGKILL's) is removed by the next export into the same place."""
    import os
    import signal
    import time

    dead = next(pid for pid in range(999_999, 900_000, -1) if not os.path.exists(f"/proc/{pid}"))
    stale = tmp_path / f".cad.{dead}.left"
    stale.mkdir()
    (stale / "flexspline.step").write_text("half a file")
    out = tmp_path / "cad"
    design = ROOT / "tests" / "benchmarks" / "xb60-feasible.toml"
    proc = subprocess.Popen([sys.executable, "-m", "hdcad.cli", "build", str(design), "-o", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=ROOT)  # fmt: skip
    deadline = time.monotonic() + 300
    while not list(tmp_path.glob(f".cad.{proc.pid}.*")) and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.02)
    assert list(tmp_path.glob(f".cad.{proc.pid}.*")), "the build never staged its files"
    assert not stale.exists()  # the dead process's staging went first
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=120) == 143
    assert not out.exists() and not list(tmp_path.glob(".cad.*"))

"""Product-line sweeps on Dask distributed: a real scheduler and workers, lost workers, interrupted sweeps,
the product line's rules, the tables and the page, bad input."""

import json
import math
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from conftest import ROOT, package

from hdcad.model import load_design
from hdcad.sweep import load_sweep

DASK = Path(sys.executable).with_name("dask")
#: 2 sizes x 2 weight cases, a short GA, no tolerances: about ten seconds a point here.
SMALL = """
[sweep]
name = "small"
base = "{base}"
weights = [[1.0, 1.5], [1.0, 0.5]]
seeds = [{seed}]
population = 24
generations = 4
local_starts = 1
[sweep.tolerances.none]

[[sweep.sizes]]
name = "xb60"

[[sweep.sizes]]
name = "r50"
z1 = 100
z2 = 102
module = 0.5
bore_diameter = 50.0
rim_thickness = 0.25
bearing_thickness = 1.25
"""
NUMBERS = ("x1", "x2", "h1", "h2", "w", "c", "phi_a_deg", "w0_mm", "F", "feasible", "g3")


def sweep_file(folder: Path, seed: int = 3) -> Path:
    path = folder / "small.toml"
    path.write_text(SMALL.format(base=ROOT / "templates" / "xb60-initial.toml", seed=seed))
    return path


def hdcad(*args, **kwargs):
    return subprocess.run([sys.executable, "-m", "hdcad.cli", *map(str, args)], capture_output=True, text=True, **kwargs)


class Cluster:
    """A `dask scheduler` and `dask worker` processes on localhost."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.file = folder / "scheduler.json"
        self.scheduler = subprocess.Popen([DASK, "scheduler", "--scheduler-file", self.file, "--port", "0",
                                           "--no-dashboard"], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
        deadline = time.time() + 60
        while not self.file.exists():
            assert time.time() < deadline, "the scheduler did not start"
            time.sleep(0.2)
        time.sleep(0.5)
        self.address = json.loads(self.file.read_text())["address"]
        self.workers = []

    def add_worker(self, preload: Path | None = None, env: dict | None = None):
        extra = ["--preload", str(preload)] if preload is not None else []
        worker = subprocess.Popen([DASK, "worker", "--scheduler-file", self.file, "--nthreads", "1", "--nworkers", "1",
                                   "--no-dashboard", *extra], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                  start_new_session=True, env={**os.environ, **(env or {})})  # fmt: skip
        self.workers.append(worker)
        return worker

    def wait_for(self, n: int):
        from distributed import Client

        with Client(self.address, timeout=30) as client:
            client.wait_for_workers(n, timeout=120)
            return len(client.scheduler_info()["workers"])

    def close(self):
        for p in [*self.workers, self.scheduler]:
            if p.poll() is None:
                p.terminate()
        for p in [*self.workers, self.scheduler]:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


@pytest.fixture(scope="module")
def cluster(tmp_path_factory):
    c = Cluster(tmp_path_factory.mktemp("cluster"))
    c.add_worker()
    c.add_worker()
    assert c.wait_for(2) == 2
    yield c
    c.close()


#: The sweep the README shows, as shipped: 2 sizes x 2 weight cases, its own GA settings.
EXAMPLE = ROOT / "templates" / "sweep-example.toml"


@pytest.fixture(scope="module")
def embedded(tmp_path_factory):
    """templates/sweep-example.toml on the embedded LocalCluster (the default engine)."""
    folder = tmp_path_factory.mktemp("embedded")
    run = hdcad("sweep", EXAMPLE, "-o", folder / "out", "--json")
    assert run.returncode == 0, run.stderr
    return folder / "out", json.loads(run.stdout)


def test_embedded_default_writes_every_point_the_tables_and_the_page(embedded):
    out, data = embedded
    assert data["points"] == 4 and data["computed"] == 4 and data["skipped"] == 0
    rows = data["rows"]
    assert {r["size"] for r in rows} == {"xb60", "r50"} and {(r["alpha"], r["beta"]) for r in rows} == {(1.0, 1.5), (1.0, 0.5)}
    table = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["key"] for r in table] == [r["key"] for r in rows]
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 5 and csv[0].startswith('"key","name","size"')
    page = (out / "index.html").read_text()
    for r in rows:
        # each row's design file holds its optimum, and the page links to it
        design = load_design(out / r["design_file"])
        assert design.mesh.x1 == pytest.approx(r["x1"]) and design.gear.z1 == r["z1"]
        assert f'href="{r["design_file"]}"' in page
        assert table[rows.index(r)]["F"] == pytest.approx(r["F"])
        phi = r["phi_a_face_deg"] if r["objective"] == "face" else r["phi_a_deg"]  # the objective's Phi_a
        assert r["F"] == pytest.approx(r["alpha"] * phi - r["beta"] * r["w0_mm"])
        if r["feasible"]:  # the datasheet's columns: the closed forms' page of the point's own design file
            from hdcad import datasheet
            from hdcad.drive import Drive

            sheet = datasheet.build(Drive(design), None)
            assert r["ratcheting_torque_nm"] == pytest.approx(sheet["ratcheting_torque_nm"], rel=1e-9)
            assert r["rated_torque_nm"] == pytest.approx(sheet["rated_torque_nm"], rel=1e-9)
            assert r["fatigue_safety"] == pytest.approx(sheet["fatigue_safety"]["rated"], rel=1e-9)
            assert table[rows.index(r)]["bearing_l10_h"] == pytest.approx(sheet["bearing_l10_h"], rel=1e-9)
    assert any(r["feasible"] for r in rows)
    assert page.count("data:image/png;base64,") == 2


def test_an_existing_cluster_gives_the_numbers_of_the_embedded_default(cluster, tmp_path):
    path = sweep_file(tmp_path)
    here = hdcad("sweep", path, "-o", tmp_path / "here", "--json")
    run = hdcad("sweep", path, "-o", tmp_path / "out", "--scheduler", cluster.address, "--json")
    assert here.returncode == 0 and run.returncode == 0, here.stderr + run.stderr
    rows = {r["key"]: r for r in json.loads(run.stdout)["rows"]}
    embedded = json.loads(here.stdout)["rows"]
    assert set(rows) == {r["key"] for r in embedded} and len(rows) == 4
    for r in embedded:
        assert {k: rows[r["key"]][k] for k in NUMBERS} == {k: r[k] for k in NUMBERS}


def test_a_lost_worker_loses_no_point(cluster, tmp_path):
    run = subprocess.Popen([sys.executable, "-m", "hdcad.cli", "sweep", sweep_file(tmp_path, seed=5), "-o",
                            tmp_path / "out", "--scheduler", cluster.address],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip
    points = tmp_path / "out" / "points"
    deadline = time.time() + 300
    while not (points.exists() and any(points.glob("*.json"))):
        assert time.time() < deadline and run.poll() is None, run.stderr.read() if run.poll() is not None else ""
        time.sleep(0.2)
    from distributed import Client

    victim = cluster.workers[0]
    with Client(cluster.address, timeout=30) as client:  # kill it while it holds a point, not between points
        held = []
        # the workers' own pids (the scheduler's table does not carry them): the victim's are in its group
        mine = [a for a, pid in client.run(os.getpid).items() if os.getpgid(pid) == victim.pid]
        assert mine, "no worker of the victim's process group is in the cluster"
        while not held:
            assert time.time() < deadline and run.poll() is None, "the sweep ended before the victim held a point"
            held = [k for a in mine for k in client.processing().get(a, ())]
            time.sleep(0.05)
    os.killpg(victim.pid, signal.SIGKILL)  # the worker and its process, mid-point
    out, err = run.communicate(timeout=600)
    assert run.returncode == 0, err
    # the point it held was lost with it and computed again on the other worker: every point is there
    assert "4 points, 4 computed" in out and len(list(points.glob("*.json"))) == 4
    cluster.workers.remove(victim)
    cluster.add_worker()
    assert cluster.wait_for(2) == 2


#: A `dask worker --preload` module: the worker's first sweep point runs, every later one waits for good, so that
#: a sweep killed once its first point is written has exactly that one, whatever the machine's speed.
GATE = """
import os
import time

import hdcad.sweep.run as run

_point = getattr(run.run_point, "__wrapped__", run.run_point)  # the module may be run twice in one process


def first_only(*args, **kwargs):
    try:
        os.close(os.open(os.environ["HDCAD_TEST_FIRST"], os.O_CREAT | os.O_EXCL))
    except FileExistsError:
        while True:
            time.sleep(1.0)
    return _point(*args, **kwargs)


first_only.__wrapped__ = _point
run.run_point = first_only  # the tasks name the function by module and name: the worker finds this one
"""


def test_a_rerun_after_an_interruption_computes_only_the_missing_points(tmp_path):
    """Killed once its first point is written, on a worker that can finish no other, the sweep leaves that point
    whole and no tables; the rerun computes the other three and leaves the first untouched."""
    gate = tmp_path / "first_only.py"
    gate.write_text(GATE)
    cluster = Cluster(tmp_path)
    points = tmp_path / "out" / "points"
    path = sweep_file(tmp_path, seed=7)
    try:
        cluster.add_worker(preload=gate, env={"HDCAD_TEST_FIRST": str(tmp_path / "first")})
        assert cluster.wait_for(1) == 1
        run = subprocess.Popen([sys.executable, "-m", "hdcad.cli", "sweep", path, "-o", tmp_path / "out", "--scheduler",
                                cluster.address], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)  # fmt: skip
        deadline = time.time() + 300
        while not (points.exists() and any(points.glob("*.json"))):
            assert time.time() < deadline and run.poll() is None
            time.sleep(0.2)
        os.killpg(run.pid, signal.SIGKILL)
        run.wait()
    finally:
        for worker in cluster.workers:  # its thread waits for good: no graceful close
            os.killpg(worker.pid, signal.SIGKILL)
        cluster.close()
    finished = {p.name: p.stat().st_mtime_ns for p in points.glob("*.json")}
    assert len(finished) == 1 and (tmp_path / "first").exists()
    json.loads(next(points.glob("*.json")).read_text())  # whole
    assert not list((tmp_path / "out").glob("results.*"))  # nothing half-written: the tables come at the end
    again = hdcad("sweep", path, "-o", tmp_path / "out", "--json")
    assert again.returncode == 0, again.stderr
    data = json.loads(again.stdout)
    assert data["skipped"] == 1 and data["computed"] == 3
    assert {p.name: p.stat().st_mtime_ns for p in points.glob("*.json") if p.name in finished} == finished


def test_the_product_line_follows_its_rules():
    sweep = load_sweep(ROOT / "templates" / "product-line.toml")
    assert len(sweep.points) == 6 * 5
    for point in sweep.points:
        g = point.inputs
        d, i = float(point.name.split("-")[0][1:]), float(point.name.split("-")[1][1:])
        assert g["z1"] == 2 * i and g["z2"] == g["z1"] + 2 and g["ratio"] == i
        assert g["module"] == pytest.approx(d / g["z1"]) and g["bore_diameter"] == pytest.approx(g["module"] * g["z1"])
        assert g["rim_thickness"] == pytest.approx(0.3 * d / 60) and g["bearing_thickness"] == pytest.approx(1.5 * d / 60)
    assert len({p.key for p in sweep.points}) == 30


def test_a_product_line_point_runs_by_its_rules_on_an_axis_of_seeds(tmp_path):
    """templates/product-line.toml cut to its size-25 ratio-80 point, a short GA and two seeds: two points, each
    run with its own seed (the two searches differ in their last digits, not a copy of one) to the same optimum,
    whose gear is the rules'."""
    text = (ROOT / "templates" / "product-line.toml").read_text()
    cuts = {r"pitch_diameters = \[[^\]]*\]": "pitch_diameters = [63.5]", r"ratios = \[[^\]]*\]": "ratios = [80]",
            r"seeds = \[1\]": "seeds = [3, 5]\npopulation = 24\ngenerations = 4\nlocal_starts = 1",
            r'base = "xb60-initial.toml"': f'base = "{ROOT / "templates" / "xb60-initial.toml"}"'}  # fmt: skip
    for pattern, repl in cuts.items():
        text, n = re.subn(pattern, lambda _, repl=repl: repl, text, count=1)
        assert n == 1, pattern
    path = tmp_path / "line.toml"
    path.write_text(text)
    run = hdcad("sweep", path, "-o", tmp_path / "out", "--json")
    assert run.returncode == 0, run.stderr
    rows = sorted(json.loads(run.stdout)["rows"], key=lambda r: r["seed"])
    assert [r["seed"] for r in rows] == [3, 5] and len({r["key"] for r in rows}) == 2
    for r in rows:
        assert (r["z1"], r["z2"], r["ratio"]) == (160, 162, 80)
        assert r["module"] == pytest.approx(63.5 / 160) and r["bore_diameter"] == pytest.approx(63.5)
        assert r["rim_thickness"] == pytest.approx(0.3 * 63.5 / 60) and r["feasible"]
        assert load_design(tmp_path / "out" / r["design_file"]).gear.z1 == 160
    assert rows[0]["F"] == pytest.approx(rows[1]["F"], rel=1e-6)
    assert any(rows[0][k] != rows[1][k] for k in ("x1", "x2", "h1", "h2", "w"))


@pytest.mark.parametrize(
    "old, new, pattern",
    [
        ("seeds = [3]", "seeds = ['x']", r"sweep\.seeds = \['x'\]: 'x' is not an integer"),
        ("population = 24", "populations = 24", r"sweep\.populations = 24: unknown key"),
        ("population = 24", "population = 0", r"sweep point xb60-a1-b1\.5-s3-nominal: optimizer\.population = 0"),
        ("module = 0.5", 'module = "half"', r"gear\.module = 'half'"),
        ("weights = [[1.0, 1.5], [1.0, 0.5]]", "weights = [[1.0]]", r"sweep\.weights = \[\[1\.0\]\]: expected"),
    ],
)
def test_bad_sweep_files_are_one_line_and_write_nothing(tmp_path, old, new, pattern):
    import re

    path = sweep_file(tmp_path)
    assert len(load_sweep(path).points) == 4  # the file as it is
    path.write_text(path.read_text().replace(old, new, 1))
    run = hdcad("sweep", path, "-o", tmp_path / "out")
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1
    assert re.search(pattern, run.stderr), run.stderr
    assert not (tmp_path / "out").exists()


def test_a_sweep_without_axes_and_an_unreachable_scheduler(tmp_path):
    path = tmp_path / "bare.toml"
    path.write_text(f'[sweep]\nbase = "{ROOT / "templates" / "xb60-initial.toml"}"\npopulation = 10\n')
    run = hdcad("sweep", path, "-o", tmp_path / "out")
    assert run.returncode == 2 and "sweep: no axes" in run.stderr and not (tmp_path / "out").exists()
    run = hdcad("sweep", sweep_file(tmp_path), "-o", tmp_path / "out", "--scheduler", "tcp://127.0.0.1:9")
    assert run.returncode == 1 and len(run.stderr.strip().splitlines()) == 1
    assert "--scheduler = tcp://127.0.0.1:9: cannot reach the scheduler" in run.stderr
    assert not (tmp_path / "out" / "points").exists()


def test_a_huge_power_in_a_sweep_rule_is_refused_at_once(tmp_path):
    """A rule that would take hours to compute gets one line naming the key, exit 2 and nothing written."""
    import shutil

    shutil.copy(ROOT / "templates" / "xb60-initial.toml", tmp_path / "xb60-initial.toml")
    text = (ROOT / "templates" / "product-line.toml").read_text()
    text = text.replace('module = "d / (2 * i)"', 'module = "(2 ** 10) ** (10 ** 8)"')
    assert "(10 ** 8)" in text
    (tmp_path / "sweep.toml").write_text(text)
    start = time.perf_counter()
    run = hdcad("sweep", tmp_path / "sweep.toml", "-o", tmp_path / "out")
    assert time.perf_counter() - start < 60
    assert run.returncode == 2 and len(run.stderr.strip().splitlines()) == 1 and "beyond 1e12" in run.stderr
    assert run.stderr.count("module") == 1 and not (tmp_path / "out").exists()


def test_rules_are_arithmetic_only():
    from hdcad.sweep.spec import SweepError, evaluate_rule

    assert evaluate_rule("r.z1", "2 * i", {"d": 60.0, "i": 75}) == 150
    assert evaluate_rule("r.module", "d / (2 * i)", {"d": 60.0, "i": 75}) == pytest.approx(0.4)
    assert evaluate_rule("r.x", "round(sqrt(d))", {"d": 64.0, "i": 1}) == 8
    for text in ("__import__('os')", "d.real", "q * 2", "[1]", "1 / 0"):
        with pytest.raises(SweepError, match=r"r\.x = "):
            evaluate_rule("r.x", text, {"d": 1.0, "i": 1})
    assert math.isclose(evaluate_rule("r.x", 2.5, {}), 2.5)
    for text in ("(2 ** 10) ** (10 ** 8)", "10 ** 13", "d * 1e12 * 10", "(-8) ** 0.5"):  # refused, not computed
        with pytest.raises(SweepError) as err:
            evaluate_rule("r.x", text, {"d": 1.0, "i": 1})
        assert str(err.value).count("r.x") == 1 and "beyond 1e12" in str(err.value)


def test_the_robust_search_evaluates_on_the_cluster_as_on_one_machine(cluster, template_optimum):
    """The population call (designs x common samples) split into tasks on the real workers, gathered in order:
    the very numbers of one local call. Over a face the robust search's model is the first-order one on the
    cluster too: its figures are one machine's to rounding, and not the whole model's."""
    import numpy as np
    from distributed import Client

    from hdcad.model.problem import SearchProblem
    from hdcad.model.robust import RobustProblem
    from hdcad.model.tolerance import evaluate_samples
    from hdcad.sweep.cluster import ClusterEvaluator

    template = load_design(ROOT / "templates" / "xb60-initial.toml")
    design = template.with_mesh(load_design(template_optimum).mesh)  # on the yield's edge: yields in (0, 1)
    search = SearchProblem(design)  # the whole face
    assert search.face
    deviations = design.tolerances.sample(300, 2)
    Z = search.free(design.mesh.vector()) + np.random.default_rng(1).normal(0, 1e-3, (7, search.n_var))
    X = search.full(Z)
    with Client(cluster.address, timeout=30) as client:
        evaluator = ClusterEvaluator(client)
        spread = evaluator(design, X, deviations, 0.25, search.sections)
        local = evaluate_samples(design, X, deviations, 0.25, search.sections)
        for field in local._fields:
            np.testing.assert_array_equal(getattr(spread, field), getattr(local, field), err_msg=field)
        assert evaluator.tasks == 4  # two chunks per worker
        far = RobustProblem(search, deviations, 1.0, 1.5, 0.05, 0.99, evaluator=evaluator)
        near = RobustProblem(search, deviations, 1.0, 1.5, 0.05, 0.99)
        whole = RobustProblem(search, deviations, 1.0, 1.5, 0.05, 0.99, first_order=False).figures(Z)
        there, here = far.figures(Z), near.figures(Z)
        assert far.evaluate.tasks == 4 and far.evaluations == near.evaluations
        for field in ("R", "quantile_deg", "yield_", "margin_um"):  # the same sums in another order: to rounding
            np.testing.assert_allclose(getattr(there, field), getattr(here, field), rtol=1e-12, atol=1e-12,
                                       err_msg=field)  # fmt: skip
        assert 0 < here.yield_.max() < 1 and np.any(here.yield_ != whole.yield_)  # first order, not the whole


@pytest.mark.slow
def test_optimize_robust_on_the_cluster_writes_the_optimum_of_one_machine(cluster, tmp_path):
    """`hdcad optimize --robust -o` from the command line, on one machine and on the cluster (--scheduler), end to
    end, over the face (make validate: minutes): the same first-order search, so optima as good within the
    search's smallest gain and at most a first step apart (the model's last digits depend on how many designs
    share a call, which can turn a tie of the compass search), each design file holding its own, and the check's
    yield on its own sample meeting the target."""
    from hdcad.model.robust import MIN_GAIN, START_STEP

    path = ROOT / "templates" / "xb60-initial.toml"
    args = ["optimize", path, "--robust", "--population", "16", "--generations", "3", "--local-starts", "1", "--json"]
    here = hdcad(*args, "-o", tmp_path / "here.toml")
    there = hdcad(*args, "-o", tmp_path / "there.toml", "--scheduler", cluster.address)
    assert here.returncode == 0 and there.returncode == 0, here.stderr + there.stderr
    mine, theirs = json.loads(here.stdout), json.loads(there.stdout)
    assert theirs["search"]["R"] == pytest.approx(mine["search"]["R"], abs=MIN_GAIN)
    bounds = load_design(path).optimizer.bounds
    assert all(abs(mine["best"][k] - theirs["best"][k]) <= START_STEP * (bounds[k][1] - bounds[k][0]) + 1e-12
               for k in mine["best"])  # fmt: skip
    for name, run in (("here", mine), ("there", theirs)):
        check = run["check"]
        assert check["yield_meets_target"] and check["yield"] >= run["settings"]["yield_target"] - 3 * check["yield_se"]
        written = load_design(tmp_path / f"{name}.toml").mesh
        assert {k: getattr(written, k) for k in run["best"]} == pytest.approx(run["best"], rel=1e-12)


@pytest.mark.slow
def test_optimize_cases_robust_gives_each_weight_case_its_robust_optimum(tmp_path):
    """`hdcad optimize --cases --robust` from the command line (make validate): the seed's five weight cases, each
    searched under its own weights from its nominal optimum, each delivering its quantile at a yield that meets
    the target on the check's own sample; the text and the JSON tell the same designs."""
    args = ["optimize", ROOT / "templates" / "xb60-initial.toml", "--cases", "--robust", "--population", "16",
            "--generations", "3", "--local-starts", "1"]  # fmt: skip
    run, text = hdcad(*args, "--json"), hdcad(*args)
    assert run.returncode == 0 and text.returncode == 0, run.stderr + text.stderr
    cases = json.loads(run.stdout)
    betas = sorted({c["settings"]["beta"] for c in cases})
    assert len(cases) == 5 and len(betas) == 5 and {c["settings"]["alpha"] for c in cases} == {1.0}
    for c in cases:
        check = c["check"]
        assert check["yield_meets_target"] and check["yield"] >= c["settings"]["yield_target"] - 3 * check["yield_se"]
        assert check["quantile_deg"] <= check["nominal_phi_a_deg"]  # the quantile lies below the nominal interval
        row = next(line for line in text.stdout.splitlines() if line.split()[:1] == [c["case"]])
        assert f"{c['best']['x1']:.4f}" in row and f"{check['w0_mm']:.4f}" in row


def test_optimize_scheduler_needs_robust_and_a_reachable_cluster():
    template = ROOT / "templates" / "xb60-initial.toml"
    run = hdcad("optimize", template, "--scheduler", "tcp://127.0.0.1:9")
    assert run.returncode == 2 and "--scheduler: only with --robust" in run.stderr
    run = hdcad("optimize", template, "--robust", "--scheduler", "tcp://127.0.0.1:9")
    assert run.returncode == 1 and "cannot reach the scheduler" in run.stderr
    assert len(run.stderr.strip().splitlines()) == 1


def test_numba_threads_match_the_workers_threads(cluster):
    from distributed import Client

    # a lambda travels by value (the workers cannot import this test module)
    probe = lambda: (__import__("hdcad.sweep.run", fromlist=["run"])._match_numba_threads(),  # noqa: E731
                     __import__("numba").get_num_threads())[1]  # fmt: skip
    with Client(cluster.address, timeout=30) as client:
        threads = {w["nthreads"] for w in client.scheduler_info()["workers"].values()}
        assert threads == {1}
        assert set(client.gather([client.submit(probe, pure=False) for _ in range(4)])) == {1}
        # without the match a worker process would run numba on every core
        assert client.submit(lambda: __import__("numba").config.NUMBA_NUM_THREADS, pure=False).result() == os.cpu_count()


def test_a_robust_point_and_the_progress_bar(tmp_path, capsys):
    """A robust point (a small common sample) carries its check's yield and its tolerance analysis; the bar
    counts points."""
    from hdcad.sweep.run import _progress, run_point

    path = tmp_path / "robust.toml"
    path.write_text(SMALL.format(base=ROOT / "templates" / "xb60-initial.toml", seed=3).replace(
        "[sweep.tolerances.none]\n", 'modes = ["robust"]\n'))  # the base's example tolerances
    sweep = load_sweep(path)
    point = next(p for p in sweep.points if p.inputs["size"] == "xb60" and p.inputs["beta"] == 1.5)
    point.design["optimizer"]["robust_samples"] = 300
    result = run_point(*point.task())
    row = result["row"]
    assert row["mode"] == "robust" and row["tolerance_set"] == "base"
    # (a GA this short starts the robust search from a poor nominal optimum: the figures, not their quality)
    assert row["robust_yield"] >= 0.97 and 0 <= row["yield"] <= 1 and row["delivered_phi_a_p05_deg"] >= 0
    assert row["robust_delivered_q_deg"] >= 0 and row["phi_a_deg"] >= 0
    # the point's tolerance analysis and the robust search's check are two independent samples of one design
    assert abs(row["yield"] - row["robust_yield"]) < 0.01
    assert "[tolerances]" in result["design"]
    bar = _progress(3, True)
    for _ in range(3):
        bar.update(1)
    bar.close()
    assert "3/3" in capsys.readouterr().err


def test_the_page_loads_in_headless_chromium_and_its_links_resolve(embedded, chromium):
    sync_playwright = package("playwright.sync_api").sync_playwright
    out, data = embedded
    flags = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--no-first-run"]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=flags)
        page = browser.new_page(viewport={"width": 1280, "height": 900})
        page.goto((out / "index.html").as_uri())
        seen = page.evaluate(
            """() => ({
                images: Array.from(document.images).map(i => i.complete && i.naturalWidth > 0),
                rows: document.querySelectorAll('#points tr').length,
                links: Array.from(document.querySelectorAll('#points a')).map(a => a.href),
            })"""
        )
        browser.close()
    assert seen["images"] == [True, True] and seen["rows"] == 1 + len(data["rows"])
    for href in seen["links"]:  # every link opens a design file of the sweep's folder
        target = Path(href.removeprefix("file://"))
        assert target.is_file() and target.parent == out / "designs"
        load_design(target)

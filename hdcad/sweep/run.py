"""Running a sweep on Dask distributed: one task per point, results written as they complete.

The engine is an embedded LocalCluster (worker processes, one thread each, one
per core) that the command starts and closes, or an existing cluster at a
scheduler address (``dask scheduler`` and ``dask worker``, dask-jobqueue,
Kubernetes, ...); workers need only hdcad installed, as a task carries its
point's design tables and returns its row and its optimum's design file. Tasks
are retried when a worker is lost or fails. Each finished point is written
atomically under ``points/<key>.json`` (its design under ``designs/``), so an
interrupted sweep keeps what it finished and a rerun computes only the rest;
the table (Parquet and CSV) and the HTML page are rewritten from every finished
point at the end.
"""

from __future__ import annotations

import json
import logging
import math
import os
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from ..model.design import write_text_atomic
from .spec import Point, Sweep

#: Attempts of a task beyond its first (a lost worker, a crash).
RETRIES = 3
#: Seconds to reach an existing scheduler.
CONNECT_TIMEOUT_S = 10


class EngineError(RuntimeError):
    """The cluster cannot be used (unreachable scheduler, lost tasks): exit status 1."""


def _match_numba_threads() -> None:
    """Numba's threads in a worker equal the worker's threads (a process per core otherwise oversubscribes)."""
    try:
        from distributed import get_worker

        threads = get_worker().state.nthreads
    except (ImportError, ValueError):
        return
    import numba

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))


def run_point(inputs: dict, design_data: dict, name: str, fe_profile=None) -> dict:
    """One point: its optimum (nominal or robust), the analysis of the optimum, and its tolerance analysis where
    the point has tolerances. fe_profile: the cup's coning for `[coning] law = "fe"` (hdcad.fem.coning, solved
    by the sweep's client). Returns {"row": ..., "design": the optimum's design file as TOML text}."""
    from dataclasses import replace

    import tomli_w

    from ..model.analysis import analyze
    from ..model.design import VARIABLES, design_from_dict, design_to_dict
    from ..model.optimum import find_optimum

    _match_numba_threads()
    start = time.perf_counter()
    design = design_from_dict(design_data, name=name)
    if fe_profile is not None:
        design = replace(design, coning=replace(design.coning, fe_profile=tuple(map(tuple, fe_profile))))
    row = dict(inputs)
    if inputs["mode"] == "robust":
        from ..model.robust import robust_optimum

        robust = robust_optimum(design)
        best = robust.design
        row.update(robust_yield=robust.check["yield"], robust_delivered_q_deg=robust.check["quantile_deg"])
        binding = None
    else:
        optimum = find_optimum(design, progress=False)
        best = optimum.design
        binding = optimum.binding
    report = analyze(best)
    row.update({k: getattr(best.mesh, k) for k in VARIABLES})
    row.update(phi_a_deg=report["phi_a_deg"], w0_mm=report["w0_mm"], F=report["objective"]["F"],
               feasible=report["feasible"], stress_ring_mpa=report["stress_ring_mpa"],
               angular_backlash_arcsec=report["angular_backlash"]["largest_arcsec"],
               objective=report["objective"]["kind"], phi_a_face_deg=report.get("phi_a_face_deg"),
               phi_a_min_deg=report.get("phi_a_min_deg"), F_face=report.get("F_face"))  # fmt: skip
    row.update(report["constraints"])  # g1..g8, each less its limit
    if binding is not None:
        row.update(active_constraints=" ".join(binding.active),
                   at_bounds=" ".join(f"{k}:{v}" for k, v in binding.at_bounds.items()))  # fmt: skip
    if report["feasible"]:  # the datasheet's figures by the closed forms (no FE on the workers: MODEL.md 12)
        from .. import datasheet
        from ..drive import Drive

        sheet = datasheet.build(Drive(best), None)
        row.update({k: sheet[k] for k in DATASHEET_COLUMNS if k != "fatigue_safety"},
                   fatigue_safety=sheet["fatigue_safety"]["rated"])  # fmt: skip
    if best.tolerances.varying:
        from ..model.tolerance import analyze_tolerances

        tol = analyze_tolerances(best, best.tolerances).to_json()
        row.update(**{"yield": tol["yield"]}, delivered_phi_a_p05_deg=tol["delivered_phi_a_deg"]["p05"])
    row["seconds"] = time.perf_counter() - start
    return {"row": row, "design": tomli_w.dumps(design_to_dict(best))}


#: The datasheet's columns (hdcad datasheet --no-fe: the roots without the rim model's concentration).
DATASHEET_COLUMNS = ("rated_torque_nm", "repeated_peak_nm", "momentary_peak_nm", "ratcheting_torque_nm",
                     "buckling_torque_nm", "fatigue_safety", "bearing_l10_h")
#: Columns of the table in this order (a point lacks those that do not apply to it: empty).
COLUMNS = ("key", "name", "size", "z1", "z2", "module", "alpha_deg", "bore_diameter", "rim_thickness",
           "bearing_thickness", "ratio", "alpha", "beta", "seed", "mode", "tolerance_set", "population", "generations",
           "local_starts", "algorithm", "objective", "x1", "x2", "h1", "h2", "w", "c", "taper", "crowning", "phi_a_deg",
           "phi_a_face_deg", "phi_a_min_deg", "w0_mm", "F", "F_face", "feasible",
           "g1", "g2", "g3", "g4", "g5", "g6", "g7", "g8", "g9", "g10", "active_constraints", "at_bounds", "stress_ring_mpa",
           "angular_backlash_arcsec", *DATASHEET_COLUMNS, "yield", "delivered_phi_a_p05_deg", "robust_yield",
           "robust_delivered_q_deg", "seconds", "design_file")  # fmt: skip


@dataclass(frozen=True)
class SweepOutcome:
    sweep: Sweep
    folder: Path
    rows: list  # every point's row, in the sweep's order
    computed: int  # points computed by this run
    skipped: int  # points a previous run had finished
    seconds: float

    def to_json(self) -> dict:
        return {"sweep": self.sweep.name, "folder": str(self.folder), "points": len(self.rows),
                "computed": self.computed, "skipped": self.skipped, "seconds": self.seconds, "rows": self.rows}  # fmt: skip

    def lines(self) -> list[str]:
        lines = [f"hdcad sweep {self.sweep.name}: {len(self.rows)} points, {self.computed} computed, {self.skipped}"
                 f" finished before, in {self.seconds:.1f} s; results in {self.folder}/ (results.parquet, results.csv,"
                 " index.html)"]  # fmt: skip
        lines.append(f"  {'point':<40} {'Phi_a deg':>9} {'w0 mm':>7} {'F':>8} {'feasible':>8}")
        for r in self.rows:
            lines.append(f"  {r['name']:<40} {r['phi_a_deg']:9.3f} {r['w0_mm']:7.4f} {r['F']:8.4f} {str(r['feasible']):>8}")
        return lines


def _point_file(folder: Path, point: Point) -> Path:
    return folder / "points" / f"{point.key}.json"


def _store(folder: Path, point: Point, result: dict) -> None:
    """The point's design, then its row (a row on disk means its design is there too)."""
    design = Path("designs") / f"{point.name}-{point.key}.toml"
    write_text_atomic(folder / design, result["design"])
    row = {"key": point.key, "name": point.name, **result["row"], "design_file": str(design)}
    write_text_atomic(_point_file(folder, point), json.dumps(row, indent=1))


@contextmanager
def client_for(scheduler: str | None = None, workers: int | None = None):
    """A Dask client: of the cluster at a scheduler address, or of an embedded LocalCluster closed afterwards."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout=CONNECT_TIMEOUT_S)
        except (OSError, TimeoutError) as err:
            raise EngineError(f"--scheduler = {scheduler}: cannot reach the scheduler ({err})") from None
        try:
            yield client
        finally:
            client.close()
        return
    workers = workers or os.cpu_count() or 1
    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                      silence_logs=logging.ERROR) as cluster, Client(cluster) as client:  # fmt: skip
        yield client


def run_sweep(sweep: Sweep, folder: str | Path, scheduler: str | None = None, workers: int | None = None,
              progress: bool | None = None) -> SweepOutcome:  # fmt: skip
    """Every point of the sweep not finished in folder, on the cluster; then the table and the page."""
    from distributed import as_completed

    start = time.perf_counter()
    folder = Path(folder)
    todo = [p for p in sweep.points if not _point_file(folder, p).exists()]
    if todo:
        profiles = {p.key: _fe_profile(p) for p in todo}  # the FE coning is solved here, once per cup (cached)
        with client_for(scheduler, workers) as client:
            futures = {client.submit(run_point, *p.task(), profiles[p.key], key=f"hdcad-point-{p.key}", retries=RETRIES,
                                     pure=False): p for p in todo}  # fmt: skip
            bar = _progress(len(todo), progress)
            try:
                for future in as_completed(futures):
                    point = futures[future]
                    try:
                        result = future.result()
                    except Exception as err:  # a point that failed every retry: said, not hidden
                        raise EngineError(f"sweep point {point.name}: {type(err).__name__}: {err}") from None
                    _store(folder, point, result)
                    bar.update(1)
            finally:
                bar.close()
    rows = [json.loads(_point_file(folder, p).read_text()) for p in sweep.points]
    write_tables(folder, rows)
    from .page import write_page

    write_page(folder, sweep, rows)
    return SweepOutcome(sweep, folder, rows, len(todo), len(sweep.points) - len(todo), time.perf_counter() - start)


def _fe_profile(point: Point):
    """The coning profile of a point whose [coning] law is "fe" (hdcad.fem.coning), else None."""
    if point.design.get("coning", {}).get("law") != "fe":
        return None
    from ..fem.coning import with_fe_coning
    from ..model.design import design_from_dict

    return with_fe_coning(design_from_dict(point.design, name=point.name)).coning.fe_profile


def _progress(total: int, progress: bool | None):
    from tqdm import tqdm

    show = sys.stderr.isatty() if progress is None else progress
    return tqdm(total=total, unit="point", desc="sweep", disable=not show, file=sys.stderr)


def write_tables(folder: Path, rows: list) -> None:
    """results.parquet and results.csv, one row per point, written atomically."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    import pyarrow.parquet as pq

    columns = {c: [_cell(r.get(c)) for r in rows] for c in COLUMNS}
    table = pa.table(columns)
    for name, write in (("results.parquet", pq.write_table), ("results.csv", pacsv.write_csv)):
        tmp = folder / f".{name}.tmp"
        write(table, tmp)
        os.replace(tmp, folder / name)


def _cell(value):
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value

"""CalculiX: the solver command, deck lines, the run, and the .frd and .dat results."""

from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np

#: Seconds between the checks of a run that may be ended early (run_ccx's stop).
STOP_POLL_S = 3.0


class SolverMissing(RuntimeError):
    """CalculiX is not installed: an environment failure, not bad input."""


def ccx_command() -> str:
    path = shutil.which("ccx")
    if path is None:
        raise SolverMissing("ccx: CalculiX is not installed (Debian package calculix-ccx)")
    return path


def node_lines(nodes: np.ndarray, first: int = 1) -> list[str]:
    """Node lines of (n, 2) or (n, 3) coordinates."""
    return [f"{first + i}, " + ", ".join(f"{c:.12g}" for c in xyz) for i, xyz in enumerate(nodes)]


def element_lines(conn: np.ndarray, first_element: int = 1, first_node: int = 1) -> list[str]:
    """Element lines, continued after a trailing comma: CalculiX reads at most 16 entries a line."""
    out = []
    for e, nodes in enumerate(conn):
        entries = [str(first_element + e)] + [str(first_node + n) for n in nodes]
        out += [", ".join(entries[i : i + 16]) + ("," if i + 16 < len(entries) else "") for i in range(0, len(entries), 16)]
    return out


def set_lines(keyword: str, ids) -> list[str]:
    """*NSET or *ELSET lines, twelve ids a line (ids already 1-based)."""
    ids = [str(int(i)) for i in ids]
    return [keyword] + [", ".join(ids[i : i + 12]) for i in range(0, len(ids), 12)]


def run_ccx(out_dir: Path, job: str, stop=None, threads: int = 2) -> Path:
    """Run CalculiX on out_dir/job.inp; the .frd path, or a RuntimeError naming the deck. stop: a function
    called every few seconds while the run goes on; when it returns True the run is ended there, and what it
    wrote so far is the result. threads: of the solver and of the element loops."""
    env = dict(os.environ, OMP_NUM_THREADS=str(threads), CCX_NPROC_EQUATION_SOLVER=str(threads))
    with open(out_dir / f"{job}.log", "w") as log:
        run = subprocess.Popen([ccx_command(), "-i", job], cwd=out_dir, stdout=log, stderr=subprocess.STDOUT, text=True,
                               env=env)  # fmt: skip
        stopped = False
        try:
            while True:
                try:
                    run.wait(timeout=STOP_POLL_S if stop is not None else None)
                    break
                except subprocess.TimeoutExpired:
                    if stop():
                        run.terminate()
                        run.wait()
                        stopped = True
                        break
        except BaseException:  # interrupted: the solver goes with the command
            run.kill()
            run.wait()
            raise
    output = (out_dir / f"{job}.log").read_text()
    frd = out_dir / f"{job}.frd"
    if stopped and frd.exists():
        return frd
    if run.returncode != 0 or not frd.exists() or "*ERROR" in output:
        lines = [line.strip() for line in output.splitlines() if line.strip()]
        errors = [line for line in lines if "ERROR" in line] or lines[-3:]
        raise RuntimeError(f"CalculiX failed on {out_dir / job}.inp: {' | '.join(errors[:3])}")
    return frd


#: Relative difference within which an output time asked for is the .frd's (the .dat prints 7 significant digits).
TIME_MATCH = 1e-6


def read_frd_steps(path: Path, n_nodes: int, times=None) -> dict[float, dict[str, np.ndarray]]:
    """Every result block of a CalculiX .frd file by output time (the total time: step n ends at n
    when each step lasts 1), block name -> (n_nodes, components), NaN where a node has no value;
    nodes 1..n_nodes only. DISP: ux uy uz; FORC: reaction forces; STRESS: sxx syy szz sxy syz szx;
    CONTACT: copen cslip1 cslip2 cpress cshear1 cshear2. times: only the blocks of these output times (a run
    written at every increment holds hundreds of MB, most of it not wanted), keyed as given: each is matched to
    the file's within TIME_MATCH of it, as the .dat's seven significant digits give an increment's time that the
    .frd writes to ten."""
    out: dict[float, dict[str, np.ndarray]] = {}
    wanted = None if times is None else np.unique(np.asarray(list(times), dtype=float))
    time = block = values = None
    with open(path) as f:
        for line in f:
            if line.startswith("  100C"):
                time = float(line.split()[2])
                if wanted is not None:
                    # none wanted: no time is near, and every block is skipped
                    near = float(wanted[np.argmin(np.abs(wanted - time))]) if wanted.size else math.inf
                    time = near if abs(near - time) <= TIME_MATCH * max(1.0, abs(time)) else None
            elif line.startswith(" -4") and wanted is not None and time is None:
                block = None
            elif line.startswith(" -4"):
                parts = line.split()
                block = parts[1]
                values = np.full((n_nodes, int(parts[2])), np.nan)
                out.setdefault(time, {})[block] = values
            elif line.startswith(" -3"):
                block = None
            elif block is not None and line.startswith(" -1"):
                node = int(line[3:13])
                if node <= n_nodes:  # 12-character fields; a declared "ALL" component is not written
                    width = min(values.shape[1], (len(line.rstrip("\n")) - 13) // 12)
                    values[node - 1, :width] = [float(line[13 + 12 * i : 25 + 12 * i]) for i in range(width)]
    for blocks in out.values():
        for name, values in blocks.items():
            written = ~np.all(np.isnan(values), axis=0)
            blocks[name] = values[:, : int(np.flatnonzero(written).max()) + 1] if written.any() else values
    return out


def read_frd(path: Path, n_nodes: int) -> tuple[np.ndarray, np.ndarray]:
    """Nodal displacements (n, 3) and stresses (n, 6) of the last output time of a .frd file."""
    steps = read_frd_steps(path, n_nodes)
    last = steps[max(steps)] if steps else {}
    for name in ("DISP", "STRESS"):
        if name not in last or np.isnan(last[name]).any():
            raise RuntimeError(f"{path}: {name} missing for some nodes")
    return last["DISP"], last["STRESS"]


def read_dat_nodes(path: Path, nodes, kind: str = "") -> dict[float, np.ndarray]:
    """Values a *NODE PRINT wrote for the given nodes in a .dat file, by output time (last write per time), each
    (len(nodes), 3) in the order given, NaN where a node was not written; kind: only the blocks whose header names
    it ("displacements", "forces")."""
    row = {int(n): i for i, n in enumerate(nodes)}
    out: dict[float, np.ndarray] = {}
    values = None
    header = re.compile(r"and time\s+(\S+)")
    with open(path) as f:
        for line in f:
            match = header.search(line)
            if match:
                values = None
                if kind in line:
                    values = out.setdefault(float(match.group(1)), np.full((len(row), 3), np.nan))
                continue
            parts = line.split()
            if values is not None and len(parts) == 4 and parts[0].isdigit() and int(parts[0]) in row:
                values[row[int(parts[0])]] = [float(v) for v in parts[1:]]
    return out


def read_dat_node_values(path: Path, node: int, kind: str = "") -> dict[float, np.ndarray]:
    """Values a *NODE PRINT wrote for one node in a .dat file, by output time (last write per time); kind: only
    the blocks whose header names it ("displacements", "forces")."""
    return {t: v[0] for t, v in read_dat_nodes(path, [node], kind).items() if not np.isnan(v[0]).any()}


def von_mises(s: np.ndarray) -> np.ndarray:
    sxx, syy, szz, sxy, syz, szx = s.T
    return np.sqrt(0.5 * ((sxx - syy) ** 2 + (syy - szz) ** 2 + (szz - sxx) ** 2) + 3 * (sxy**2 + syz**2 + szx**2))

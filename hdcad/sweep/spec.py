"""Sweep files: a base design and its axes, expanded into points.

A sweep file holds one [sweep] table::

    [sweep]
    name = "example"                 # default: the file's stem
    base = "../templates/xb60-initial.toml"   # relative to this file
    weights = [[1.0, 1.5], [1.0, 0.5]]        # (alpha, beta) weight cases
    seeds = [1]
    modes = ["nominal"]              # "nominal" and/or "robust"
    population = 60                  # optimizer settings of every point (default: the base's)
    generations = 10
    local_starts = 2

    [[sweep.sizes]]                  # gear data sets over the base's [gear]
    name = "xb60"
    [[sweep.sizes]]
    name = "r50"
    z1 = 100
    ...
    [sweep.sizes.bounds]             # this size's optimizer bounds (default: the base's)

    [sweep.tolerances.modest]        # tolerance sets, each a [tolerances] table
    fs_tooth_thickness_um = [-3.0, 3.0]

or, in place of sizes, a product line derived by rules::

    [sweep.product_line]
    pitch_diameters = [50.8, 63.5]   # d, mm
    ratios = [50, 100]               # i
    [sweep.product_line.rules]       # each [gear] key: an expression in d and i
    z1 = "2 * i"
    module = "d / (2 * i)"
    ...
    [sweep.product_line.bounds]      # optimizer bounds, numbers or expressions in d and i (default: the base's)

The points are every combination of the axes; each is a complete design file's
tables, validated when the sweep is read, and keyed by a hash of its inputs.
"""

from __future__ import annotations

import ast
import copy
import hashlib
import json
import math
import operator
import tomllib
from dataclasses import dataclass
from itertools import product
from pathlib import Path

from ..model.design import DesignError, design_from_dict

MODES = ("nominal", "robust")
OPTIMIZER_KEYS = ("population", "generations", "local_starts", "algorithm")
SWEEP_KEYS = ("name", "base", "sizes", "product_line", "weights", "seeds", "modes", "tolerances") + OPTIMIZER_KEYS
AXES = ("sizes", "product_line", "weights", "seeds", "modes", "tolerances")
GEAR_KEYS = ("z1", "z2", "module", "alpha_deg", "bore_diameter", "rim_thickness", "bearing_thickness")
RULE_NAMES = ("d", "i")


class SweepError(DesignError):
    """A sweep file that cannot be used (one line naming the key and the value)."""


@dataclass(frozen=True)
class Point:
    """One optimization of the sweep."""

    key: str  # hash of the inputs and the design tables
    name: str  # readable: size, weights, seed, mode, tolerance set
    inputs: dict  # flat: size, gear data, ratio, alpha, beta, seed, mode, tolerance_set, optimizer settings
    design: dict  # the design file's tables

    def task(self) -> tuple[dict, dict, str]:
        return self.inputs, self.design, self.name


@dataclass(frozen=True)
class Sweep:
    name: str
    path: Path
    points: tuple[Point, ...]


# --------------------------------------------------------------------------- rules


_OPS = {ast.Add: operator.add, ast.Sub: operator.sub, ast.Mult: operator.mul, ast.Div: operator.truediv,
        ast.Pow: operator.pow, ast.FloorDiv: operator.floordiv, ast.Mod: operator.mod}  # fmt: skip
_FUNCTIONS = {"round": round, "min": min, "max": max, "sqrt": math.sqrt}
#: Decimal digits a rule's every intermediate value may have: a drive's numbers are far below, and a power
#: such as (2 ** 10) ** (10 ** 8) is refused before it is computed.
_DIGITS = 12


def evaluate_rule(where: str, text, names: dict):
    """The value of an arithmetic expression in the names (numbers, + - * / // % **, round, min, max, sqrt)."""
    if isinstance(text, (int, float)) and not isinstance(text, bool):
        return text
    if not isinstance(text, str):
        raise SweepError(f"{where} = {text!r}: expected a number or an expression in {', '.join(names)}")

    def _bounded(result):
        if isinstance(result, complex) or abs(result) > 10.0**_DIGITS:
            raise SweepError(f"{where} = {text!r}: a value beyond 1e{_DIGITS} (or not a real number)")
        return result

    def value(node):
        if isinstance(node, ast.Expression):
            return value(node.body)
        if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
            return node.value
        if isinstance(node, ast.Name):
            if node.id not in names:
                raise SweepError(f"{where} = {text!r}: unknown name {node.id!r} (expected {', '.join(names)})")
            return names[node.id]
        if isinstance(node, ast.BinOp) and type(node.op) in _OPS:
            left, right = value(node.left), value(node.right)
            if isinstance(node.op, ast.Pow) and abs(left) > 1 and abs(right) * math.log10(abs(left)) > _DIGITS:
                raise SweepError(f"{where} = {text!r}: a power beyond 1e{_DIGITS}")
            return _bounded(_OPS[type(node.op)](left, right))
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.USub, ast.UAdd)):
            v = value(node.operand)
            return -v if isinstance(node.op, ast.USub) else v
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) and node.func.id in _FUNCTIONS and not node.keywords:
            return _bounded(_FUNCTIONS[node.func.id](*(value(a) for a in node.args)))
        raise SweepError(f"{where} = {text!r}: not an arithmetic expression")

    try:
        tree = ast.parse(text, mode="eval")
        result = value(tree)
    except SyntaxError:
        raise SweepError(f"{where} = {text!r}: not an arithmetic expression") from None
    except SweepError:
        raise  # already one line naming the key (a SweepError is a ValueError: not wrapped twice)
    except (ZeroDivisionError, OverflowError, ValueError) as err:
        raise SweepError(f"{where} = {text!r}: {err}") from None
    if isinstance(result, float) and result.is_integer() and where.rsplit(".", 1)[-1] in ("z1", "z2"):
        result = int(result)
    return result


# --------------------------------------------------------------------------- reading


def _list(where: str, value, kind, check=None) -> list:
    if not isinstance(value, list) or not value:
        raise SweepError(f"{where} = {value!r}: expected a non-empty list")
    for item in value:
        ok = isinstance(item, kind) and not isinstance(item, bool)
        if not ok or (check is not None and not check(item)):
            raise SweepError(f"{where} = {value!r}: {item!r} is not {_kind_text(kind)}")
    return value


def _kind_text(kind) -> str:
    if kind is int:
        return "an integer"
    if kind is str:
        return "a string"
    return "a number" if kind == (int, float) else "valid"


def _keys(where: str, table: dict, allowed) -> None:
    for key in table:
        if key not in allowed:
            raise SweepError(f"{where}.{key} = {table[key]!r}: unknown key (expected one of {', '.join(allowed)})")


def _sizes(sweep: dict, base_gear: dict) -> list[tuple[str, dict, dict | None]]:
    """(name, gear tables, bounds or None) of every size."""
    if "sizes" in sweep and "product_line" in sweep:
        raise SweepError("sweep: give sizes or product_line, not both")
    if "product_line" in sweep:
        line = sweep["product_line"]
        if not isinstance(line, dict):
            raise SweepError(f"sweep.product_line = {line!r}: expected a table")
        _keys("sweep.product_line", line, ("pitch_diameters", "ratios", "rules", "bounds"))
        diameters = _list("sweep.product_line.pitch_diameters", line.get("pitch_diameters"), (int, float), lambda v: v > 0)
        ratios = _list("sweep.product_line.ratios", line.get("ratios"), (int, float), lambda v: v > 0)
        rules = line.get("rules", {})
        if not isinstance(rules, dict):
            raise SweepError(f"sweep.product_line.rules = {rules!r}: expected a table")
        _keys("sweep.product_line.rules", rules, GEAR_KEYS)
        bounds = line.get("bounds")
        if bounds is not None and not (isinstance(bounds, dict) and all(isinstance(v, list) for v in bounds.values())):
            raise SweepError(f"sweep.product_line.bounds = {bounds!r}: expected a table of [low, high] pairs")
        sizes = []
        for d, i in product(diameters, ratios):
            names = {"d": float(d), "i": i}
            gear = dict(base_gear)
            gear.update({k: evaluate_rule(f"sweep.product_line.rules.{k}", v, names) for k, v in rules.items()})
            size_bounds = None if bounds is None else {
                k: [evaluate_rule(f"sweep.product_line.bounds.{k}", e, names) for e in v] for k, v in bounds.items()}
            sizes.append((f"d{d:g}-i{i:g}", gear, size_bounds))
        return sizes
    if "sizes" not in sweep:
        return [("base", dict(base_gear), None)]
    sizes = sweep["sizes"]
    if not isinstance(sizes, list) or not sizes or not all(isinstance(s, dict) for s in sizes):
        raise SweepError(f"sweep.sizes = {sizes!r}: expected a non-empty list of tables ([[sweep.sizes]])")
    out, seen = [], set()
    for n, size in enumerate(sizes):
        where = f"sweep.sizes[{n}]"
        _keys(where, size, ("name", "bounds") + GEAR_KEYS)
        name = size.get("name", f"size{n}")
        if not isinstance(name, str) or name in seen:
            raise SweepError(f"{where}.name = {name!r}: expected a string not used by another size")
        seen.add(name)
        gear = dict(base_gear)
        gear.update({k: v for k, v in size.items() if k in GEAR_KEYS})
        out.append((name, gear, size.get("bounds")))
    return out


def _read_toml(path: Path, what: str) -> dict:
    try:
        return tomllib.loads(path.read_text())
    except OSError as err:
        raise SweepError(f"{what}: cannot read {path} ({err.strerror})") from err
    except tomllib.TOMLDecodeError as err:
        raise SweepError(f"{what}: not valid TOML ({err})") from err


def load_sweep(path: str | Path) -> Sweep:
    """Read a sweep file and expand its points, each validated as a design file (SweepError names the key)."""
    path = Path(path)
    data = _read_toml(path, str(path))
    for section in data:
        if section != "sweep":
            raise SweepError(f"[{section}]: unknown section (a sweep file holds one [sweep] table)")
    sweep = data.get("sweep")
    if not isinstance(sweep, dict):
        raise SweepError(f"{path}: no [sweep] table")
    _keys("sweep", sweep, SWEEP_KEYS)
    if not any(axis in sweep for axis in AXES):
        raise SweepError(f"sweep: no axes (give at least one of {', '.join(AXES)})")
    base_path = sweep.get("base")
    if not isinstance(base_path, str):
        raise SweepError(f"sweep.base = {base_path!r}: expected the path of a design file")
    base_file = (path.parent / base_path).resolve()
    base = _read_toml(base_file, f"sweep.base = {base_path!r}")
    base_design = design_from_dict(base, name=base_file.stem)  # the base itself must be valid

    opt = base_design.optimizer
    weights = sweep.get("weights", [[opt.alpha, opt.beta]])
    if not isinstance(weights, list) or not weights or not all(
        isinstance(w, list) and len(w) == 2 and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in w)
        for w in weights
    ):
        raise SweepError(f"sweep.weights = {weights!r}: expected a list of [alpha, beta] pairs of numbers")
    seeds = _list("sweep.seeds", sweep.get("seeds", [opt.seed]), int)
    modes = _list("sweep.modes", sweep.get("modes", ["nominal"]), str)
    for mode in modes:
        if mode not in MODES:
            raise SweepError(f"sweep.modes = {modes!r}: {mode!r} is not one of {', '.join(MODES)}")
    tolerance_sets = sweep.get("tolerances")
    if tolerance_sets is None:
        tolerance_sets = {"base": base.get("tolerances", {})}
    elif not isinstance(tolerance_sets, dict) or not tolerance_sets or not all(isinstance(t, dict) for t in tolerance_sets.values()):
        raise SweepError(f"sweep.tolerances = {tolerance_sets!r}: expected tables of tolerance sets ([sweep.tolerances.NAME])")
    settings = {}
    for key in OPTIMIZER_KEYS:
        if key in sweep:
            settings[key] = sweep[key]

    points = []
    for (size, gear, bounds), (alpha, beta), seed, mode, (tol_name, tol) in product(
        _sizes(sweep, base["gear"]), weights, seeds, modes, tolerance_sets.items()
    ):
        design = copy.deepcopy(base)
        design["gear"] = gear
        optimizer = design.setdefault("optimizer", {})
        optimizer.update(settings, alpha=float(alpha), beta=float(beta), seed=seed)
        if bounds is not None:
            optimizer["bounds"] = bounds
        design["tolerances"] = tol
        name = f"{size}-a{alpha:g}-b{beta:g}-s{seed}-{mode}" + (f"-{tol_name}" if len(tolerance_sets) > 1 else "")
        try:
            checked = design_from_dict(design, name=name)
        except DesignError as err:
            raise SweepError(f"sweep point {name}: {err}") from None
        if mode == "robust" and not checked.tolerances.varying:
            raise SweepError(f"sweep point {name}: mode 'robust' needs tolerances (every interval of {tol_name!r} is [0, 0])")
        g = checked.gear
        inputs = {"size": size, **{k: getattr(g, k) for k in GEAR_KEYS}, "ratio": g.z1 / (g.z2 - g.z1),
                  "alpha": float(alpha), "beta": float(beta), "seed": seed, "mode": mode, "tolerance_set": tol_name,
                  **{k: getattr(checked.optimizer, k) for k in OPTIMIZER_KEYS}}  # fmt: skip
        key = hashlib.sha256(json.dumps({"inputs": inputs, "design": design}, sort_keys=True, default=str).encode())
        points.append(Point(key.hexdigest()[:16], name, inputs, design))
    return Sweep(sweep.get("name", path.stem), path, tuple(points))

"""Design files: the TOML format, its defaults and its validation.

A design file has the sections [gear] and [mesh] (required) and [criteria],
[optimizer], [optimizer.bounds], [material] (optional, defaults below). Every
problem is reported as a :class:`DesignError` whose message names the key and
the value, so the command line can print one line and exit with status 2.
"""

from __future__ import annotations

import math
import tomllib
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import NamedTuple

import numpy as np

class Variable(NamedTuple):
    """One variable of the design vector: its [mesh] key, what it is, its default bounds and value."""

    name: str
    meaning: str
    low: float  # default [optimizer.bounds]
    high: float
    default: float | None  # None: required in [mesh]


#: The design vector, in its order everywhere: the six of one cross-section (MODEL.md 1), then the
#: modification of the FS teeth along the face (MODEL.md 10). A new variable is one row here.
VECTOR = (
    Variable("x1", "profile shift of the flexspline", 2.0, 5.0, None),
    Variable("x2", "profile shift of the circular spline (positive widens its spaces)", 2.0, 5.0, None),
    Variable("h1", "tooth height coefficient of the flexspline, modules", 1.2, 2.2, None),
    Variable("h2", "tooth height coefficient of the circular spline, modules", 1.2, 2.2, None),
    Variable("w", "radial-deformation coefficient: w0 = w m", 0.7, 1.3, None),
    Variable("c", "bottom-clearance coefficient: c m at the major axis", 0.1, 0.9, None),
    Variable("taper", "FS profile shift added at the open end per face width (MODEL.md 10)", -1.0, 1.0, 0.0),
    Variable("crowning", "FS profile shift's quadratic variation along the face (MODEL.md 10)", -3.0, 3.0, 0.0),
)
#: Names of the design vector X, in order.
VARIABLES = tuple(v.name for v in VECTOR)
#: The six variables of one cross-section, the planar design of MODEL.md 2-6 (the model's kernels take these).
PLANAR = VARIABLES[:6]
#: The modification of the FS teeth along the face.
MODIFICATION = VARIABLES[6:]
#: Optimizers of `hdcad optimize`: the GA followed by a local refinement of its
#: distinct best designs (default), or the seed's plain GA.
ALGORITHMS = ("default", "seed")


class DesignError(ValueError):
    """An input that cannot be used; the message names the key and the value."""


@dataclass(frozen=True)
class Gear:
    """Gear data of a harmonic drive.

    Args:
        z1: flexspline tooth count.
        z2: circular-spline tooth count (z1 + 2 for a two-lobe cam).
        module: module, mm.
        alpha_deg: pressure angle, degrees.
        bore_diameter: flexspline bore = flexible-bearing outer diameter Db, mm.
        rim_thickness: flexspline wall under the tooth root delta, mm.
        bearing_thickness: flexible-bearing radial thickness Sb, mm.
    """

    z1: int
    z2: int
    module: float
    alpha_deg: float
    bore_diameter: float
    rim_thickness: float
    bearing_thickness: float

    @property
    def alpha(self) -> float:
        """Pressure angle in radians."""
        return math.radians(self.alpha_deg)


@dataclass(frozen=True)
class Mesh:
    """The meshing parameters (profile shifts, heights, w, c) and the FS teeth's modification along the
    face (taper, crowning; MODEL.md 10), dimensionless."""

    x1: float
    x2: float
    h1: float
    h2: float
    w: float
    c: float
    taper: float = 0.0
    crowning: float = 0.0

    def vector(self) -> np.ndarray:
        """The design vector X in the order of VARIABLES."""
        return np.array([getattr(self, name) for name in VARIABLES], dtype=float)

    def planar(self) -> np.ndarray:
        """The design section's planar design [x1, x2, h1, h2, w, c] (MODEL.md 1-6)."""
        return np.array([getattr(self, name) for name in PLANAR], dtype=float)

    @property
    def modified(self) -> bool:
        """Whether the FS teeth vary along the face."""
        return any(getattr(self, name) != 0.0 for name in MODIFICATION)

    @classmethod
    def from_vector(cls, x) -> "Mesh":
        """The Mesh of a design vector: all of VARIABLES, or the six of PLANAR (straight teeth)."""
        x = np.asarray(x, dtype=float).ravel()
        if x.size not in (len(VARIABLES), len(PLANAR)):
            raise ValueError(f"a design vector has {len(VARIABLES)} or {len(PLANAR)} entries, not {x.size}")
        return cls(**{name: float(v) for name, v in zip(VARIABLES, x)})


@dataclass(frozen=True)
class Criteria:
    """Meshing criteria; clearances in micrometres, min_tip in modules."""

    J0_um: float = 2.0
    Jm_um: float = 6.0
    Jc_um: float = 4.0
    min_tip: float = 0.25
    root_constraints: bool = True
    objective: str = "face"  # "face": F over the whole face (MODEL.md 10); "section": the design section's F
    root_clearance: float = 0.25  # modules: g8's radial clearance of each tip at the other part's root (its fillet)
    min_ratcheting_torque: float = 0.0  # N m; 0: off (g9, hdcad/MODEL.md 12.1)
    min_fatigue_safety: float = 0.0  # Goodman's safety of the roots at the rated torque; 0: off (g10, MODEL.md 12.2)

    @property
    def strength(self) -> bool:
        """Whether the strength constraints (g9, g10) are on."""
        return self.min_ratcheting_torque > 0 or self.min_fatigue_safety > 0

    def without_strength(self) -> "Criteria":
        """The same criteria with g9 and g10 off."""
        return replace(self, min_ratcheting_torque=0.0, min_fatigue_safety=0.0)


#: What the optimizers maximise: F_face over the sections of the face, or the design section's F (the seed's).
OBJECTIVES = ("face", "section")
#: How the rim's deformation varies along the face (MODEL.md 10): none (the planar model), linear coning, or the
#: scale the 3D cup's finite elements give.
CONING_LAWS = ("none", "linear", "fe")


@dataclass(frozen=True)
class Coning:
    """The [coning] section: the law of w0 along the face, the design section u_d and the number of sections.

    fe_profile: for law "fe", the 3D cup's radial displacement of the bore on the major axis, as pairs
    (distance from the open end mm, displacement mm); filled in from hdcad's cache, never read from a file.
    """

    law: str = "none"
    design_section: float = 0.5
    sections: int = 5
    fe_profile: tuple | None = None


#: The GA's population and generations by default: the seed's; and for the default algorithm over a face, where
#: every design costs a section evaluation per section and the refinement climbs from the GA's basins. Under the
#: strength constraints (g9, g10) the feasible set over a face falls into basins far apart (in h1 and c), and a
#: population of 200 does not reach the best of them on every seed; the default's refinement therefore also climbs
#: from the optimum of the same problem without them (hdcad.model.optimize; tests/benchmarks/bench_optimizer.py
#: --objective strength prints each seed's F).
GA_SIZE = (400, 100)
FACE_GA_SIZE = (200, 40)


@dataclass(frozen=True)
class OptimizerSettings:
    """Optimizer settings and the bounds of the six variables.

    Args:
        population, crossover, mutation, generations: the GA (crossover per
            mating, mutation per variable); population and generations None: GA_SIZE (the seed's), or
            FACE_GA_SIZE for the default algorithm over a face (its refinement climbs from the GA's basins).
        alpha, beta: weights of F = alpha Phi_a[deg] - beta w0[mm].
        seed: seed of the random generator.
        algorithm: "default" (the GA, then a local refinement of its
            local_starts best distinct designs) or "seed" (the GA alone).
        local_starts: designs of the final population the default refines.
        robust_quantile, robust_yield, robust_samples: `optimize --robust` maximises
            this quantile of the delivered Phi_a at this yield, on a common sample
            of this size (hdcad.model.robust).
    """

    population: int | None = None
    crossover: float = 0.9
    mutation: float = 0.2
    generations: int | None = None
    alpha: float = 1.0
    beta: float = 1.5
    seed: int = 1
    algorithm: str = "default"
    local_starts: int = 8
    robust_quantile: float = 0.05
    robust_yield: float = 0.99
    robust_samples: int = 1000
    bounds: dict = field(default_factory=lambda: {v.name: (v.low, v.high) for v in VECTOR})

    def ga_size(self, face: bool = False, algorithm: str | None = None) -> tuple[int, int]:
        """The GA's population and generations: the file's, else GA_SIZE, or FACE_GA_SIZE for the default
        algorithm over a face."""
        algorithm = self.algorithm if algorithm is None else algorithm
        population, generations = FACE_GA_SIZE if face and algorithm == "default" else GA_SIZE
        return (population if self.population is None else self.population,
                generations if self.generations is None else self.generations)  # fmt: skip

    def bounds_arrays(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.array([self.bounds[name][0] for name in VARIABLES], dtype=float)
        high = np.array([self.bounds[name][1] for name in VARIABLES], dtype=float)
        return low, high


#: The [tolerances] keys in the order of a deviation vector, with what deviates.
TOLERANCE_KEYS = (
    "fs_tooth_thickness_um",  # FS tooth thickness s1 on the reference circle
    "cs_space_width_um",  # CS space width e2 on the reference circle
    "fs_root_diameter_um",  # FS root diameter 2 rf1 (the bore fixed: the rim thickness changes)
    "fs_tip_diameter_um",  # FS tip diameter 2 ra1
    "cs_tip_diameter_um",  # CS tip (inner) diameter 2 ra2
    "cs_root_diameter_um",  # CS root (outer) diameter 2 rf2
    "radial_deformation_um",  # w0 on the major axis (cam, bearing and fit together)
)
DISTRIBUTIONS = ("normal", "uniform")


@dataclass(frozen=True)
class Tolerances:
    """The [tolerances] section: an interval (um) per key, the distribution, the sample size and its seed."""

    intervals: dict = field(default_factory=lambda: dict.fromkeys(TOLERANCE_KEYS, (0.0, 0.0)))
    distribution: str = "normal"
    samples: int = 10_000
    seed: int = 1

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        low = np.array([self.intervals[k][0] for k in TOLERANCE_KEYS], dtype=float)
        high = np.array([self.intervals[k][1] for k in TOLERANCE_KEYS], dtype=float)
        return low, high

    @property
    def varying(self) -> list[str]:
        """The keys whose interval has a width."""
        low, high = self.bounds()
        return [k for k, lo, hi in zip(TOLERANCE_KEYS, low, high) if hi > lo]

    @property
    def any(self) -> bool:
        low, high = self.bounds()
        return bool(np.any(low != 0) or np.any(high != 0))

    def sample(self, n: int | None = None, seed: int | None = None) -> np.ndarray:
        """n deviation vectors (n, 7) in um: each key independently, normal with its mean at the middle of its
        interval and sigma a sixth of its width truncated to the interval, or uniform; [a, a] gives a."""
        from scipy.stats import truncnorm

        n = self.samples if n is None else n
        # a generator per key, spawned from the seed: a key's draws do not depend on the other intervals
        streams = np.random.SeedSequence(self.seed if seed is None else seed).spawn(len(TOLERANCE_KEYS))
        low, high = self.bounds()
        out = np.empty((n, len(TOLERANCE_KEYS)))
        for j, stream in enumerate(streams):
            rng = np.random.default_rng(stream)
            if high[j] <= low[j]:
                out[:, j] = low[j]
            elif self.distribution == "uniform":
                out[:, j] = rng.uniform(low[j], high[j], n)
            else:
                mid, sigma = 0.5 * (low[j] + high[j]), (high[j] - low[j]) / 6.0
                out[:, j] = truncnorm.rvs(-3.0, 3.0, loc=mid, scale=sigma, size=n, random_state=rng)
        return out



@dataclass(frozen=True)
class Material:
    """Linear elastic material; E in GPa."""

    E_gpa: float = 206.0
    nu: float = 0.3
    #: Coulomb friction of the tooth flanks (the loaded models): boundary-lubricated steel gear teeth, 0.05 to
    #: 0.1 (ISO/TR 14179-2 and Niemann/Winter, "Maschinenelemente" II, the tooth friction of slow gears); the
    #: upper end, for a drive's greased flanks at low sliding speed.
    friction: float = 0.1
    #: Strengths (MPa) of the flexspline's steel, 40CrNiMoA (AISI 4340) quenched and tempered: the tensile and
    #: yield strengths are GB/T 3077-2015's minimums (R_m 980, R_eL 835); the fatigue limit of a machined root
    #: is Shigley's estimate ("Mechanical Engineering Design", 10th ed., eq. 6-8 and 6-19): 0.5 R_m times the
    #: machined surface's factor 4.51 R_m^-0.265, 356 MPa (no peening, no size effect at a 0.3 mm rim).
    tensile_strength: float = 980.0
    yield_strength: float = 835.0
    fatigue_strength: float = 356.0
    #: The tooth roots' fatigue notch factor over ring theory (hdcad/MODEL.md 12.2), for g10 on populations:
    #: filled in from the rim model of the design file (hdcad.fem.roots, cached), never read from a file.
    root_fatigue_factor: float | None = None


@dataclass(frozen=True)
class Load:
    """The drive's duty: rated and peak output torques (N m) and the input speed (rpm). The loaded studies
    (hdcad stiffness) load the drive to the peak; the rated torque sets where the catalogue figures are read."""

    rated_torque: float = 80.0
    peak_torque: float = 160.0
    speed_rpm: float = 2000.0
    life_hours: float = 10000.0  # the wave-generator bearing's L10 the datasheet's rated torque allows (hdcad datasheet)


@dataclass(frozen=True)
class Design:
    """A whole design file."""

    name: str
    gear: Gear
    mesh: Mesh
    criteria: Criteria = Criteria()
    optimizer: OptimizerSettings = OptimizerSettings()
    material: Material = Material()
    extra: dict = field(default_factory=dict)  # sections owned by other parts (e.g. [cad])
    tolerances: Tolerances = Tolerances()
    coning: Coning = Coning()
    load: Load = Load()

    def with_mesh(self, mesh: Mesh) -> "Design":
        return replace(self, mesh=mesh)


_GEAR_TYPES = {
    "z1": int,
    "z2": int,
    "module": float,
    "alpha_deg": float,
    "bore_diameter": float,
    "rim_thickness": float,
    "bearing_thickness": float,
}
_KNOWN_SECTIONS = {"gear", "mesh", "criteria", "optimizer", "material", "tolerances", "coning", "load"}
#: Sections read by later stages (CAD, FEM, report); kept as they are.
_PASSTHROUGH_SECTIONS = {"cad", "fem", "report"}


def _number(section: str, key: str, value, kind=float):
    where = f"{section}.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise DesignError(f"{where} = {value!r}: expected a number")
    if kind is int:
        if isinstance(value, float) and not value.is_integer():
            raise DesignError(f"{where} = {value!r}: expected a whole number")
        return int(value)
    value = float(value)
    if not math.isfinite(value):
        raise DesignError(f"{where} = {value!r}: expected a finite number")
    return value


def _check_keys(section: str, table: dict, allowed, required=()):
    if not isinstance(table, dict):
        raise DesignError(f"[{section}] = {table!r}: expected a table")
    for key in table:
        if key not in allowed:
            raise DesignError(
                f"{section}.{key} = {table[key]!r}: unknown key (expected one of {', '.join(allowed)})"
            )
    for key in required:
        if key not in table:
            raise DesignError(f"{section}.{key} is missing")


def _section(data: dict, name: str, cls, types: dict):
    table = data.get(name, {})
    _check_keys(name, table, list(types))
    values = {}
    for key, kind in types.items():
        if key in table:
            if kind is bool:
                if not isinstance(table[key], bool):
                    raise DesignError(f"{name}.{key} = {table[key]!r}: expected true or false")
                values[key] = table[key]
            elif isinstance(kind, tuple):  # one of a set of words
                if table[key] not in kind:
                    raise DesignError(f"{name}.{key} = {table[key]!r}: expected one of {', '.join(map(repr, kind))}")
                values[key] = table[key]
            else:
                values[key] = _number(name, key, table[key], kind)
    return cls(**values)


def design_from_dict(data: dict, name: str = "design") -> Design:
    """Build and validate a :class:`Design` from parsed TOML."""
    for section in data:
        if section not in _KNOWN_SECTIONS | _PASSTHROUGH_SECTIONS:
            raise DesignError(f"[{section}]: unknown section")
    for section in ("gear", "mesh"):
        if section not in data:
            raise DesignError(f"[{section}] is missing")

    _check_keys("gear", data["gear"], list(_GEAR_TYPES), required=list(_GEAR_TYPES))
    gear = Gear(**{k: _number("gear", k, data["gear"][k], t) for k, t in _GEAR_TYPES.items()})
    required = [v.name for v in VECTOR if v.default is None]
    _check_keys("mesh", data["mesh"], list(VARIABLES), required=required)
    mesh = Mesh(**{k: _number("mesh", k, v) for k, v in data["mesh"].items()})

    criteria = _section(
        data,
        "criteria",
        Criteria,
        {"J0_um": float, "Jm_um": float, "Jc_um": float, "min_tip": float, "root_constraints": bool,
         "objective": OBJECTIVES, "root_clearance": float, "min_ratcheting_torque": float,
         "min_fatigue_safety": float},
    )  # fmt: skip
    coning = _section(data, "coning", Coning, {"law": CONING_LAWS, "design_section": float, "sections": int})
    material = _section(data, "material", Material, {"E_gpa": float, "nu": float, "friction": float,
                        "tensile_strength": float, "yield_strength": float, "fatigue_strength": float})
    load = _section(data, "load", Load, {"rated_torque": float, "peak_torque": float, "speed_rpm": float,
                                                  "life_hours": float})

    opt_table = dict(data.get("optimizer", {}))
    bounds_table = opt_table.pop("bounds", {})
    optimizer = _section(
        {"optimizer": opt_table},
        "optimizer",
        OptimizerSettings,
        {
            "population": int,
            "crossover": float,
            "mutation": float,
            "generations": int,
            "alpha": float,
            "beta": float,
            "seed": int,
            "algorithm": ALGORITHMS,
            "local_starts": int,
            "robust_quantile": float,
            "robust_yield": float,
            "robust_samples": int,
        },
    )
    _check_keys("optimizer.bounds", bounds_table, list(VARIABLES))
    bounds = dict(OptimizerSettings().bounds)
    for key, pair in bounds_table.items():
        bounds[key] = _interval("optimizer.bounds", key, pair, ("low", "high"))
    optimizer = replace(optimizer, bounds=bounds)

    extra = {k: v for k, v in data.items() if k in _PASSTHROUGH_SECTIONS}
    design = Design(name, gear, mesh, criteria, optimizer, material, extra, _tolerances(data.get("tolerances", {})),
                    coning, load)  # fmt: skip
    validate_design(design)
    return design


def _interval(section: str, key: str, pair, names: tuple[str, str], unit: str = "") -> tuple[float, float]:
    """A [low, high] pair of numbers, low <= high; else one line naming the key and the value."""
    where = f"{section}.{key}"
    if not isinstance(pair, list) or len(pair) != 2:
        raise DesignError(f"{where} = {pair!r}: expected [{names[0]}, {names[1]}]{unit}")
    low, high = (_number(section, key, v) for v in pair)
    if low > high:
        raise DesignError(f"{where} = {pair!r}: {names[0]} > {names[1]}")
    return low, high


def _tolerances(table) -> Tolerances:
    """The [tolerances] section: intervals [lower, upper] in um, distribution, samples, seed."""
    _check_keys("tolerances", table, list(TOLERANCE_KEYS) + ["distribution", "samples", "seed"])
    intervals = dict(Tolerances().intervals)
    for key in TOLERANCE_KEYS:
        if key not in table:
            continue
        intervals[key] = _interval("tolerances", key, table[key], ("lower", "upper"), " in um")
    distribution = table.get("distribution", "normal")
    if distribution not in DISTRIBUTIONS:
        raise DesignError(f"tolerances.distribution = {distribution!r}: expected one of {', '.join(map(repr, DISTRIBUTIONS))}")
    samples = _number("tolerances", "samples", table.get("samples", 10_000), int)
    if samples < 1:
        raise DesignError(f"tolerances.samples = {samples}: expected at least 1")
    seed = _number("tolerances", "seed", table.get("seed", 1), int)
    return Tolerances(intervals, distribution, samples, seed)


def validate_design(design: Design) -> None:
    """Check the gear data and settings; raise DesignError naming the key."""
    g = design.gear
    if g.z1 < 8:
        raise DesignError(f"gear.z1 = {g.z1}: expected at least 8 teeth")
    if g.z2 - g.z1 != 2:
        raise DesignError(f"gear.z2 = {g.z2}: z2 - z1 must be 2 for a two-lobe cam (z1 = {g.z1})")
    for key in ("module", "bore_diameter", "rim_thickness", "bearing_thickness"):
        value = getattr(g, key)
        if value <= 0:
            raise DesignError(f"gear.{key} = {value}: must be positive")
    if not 0 < g.alpha_deg < 45:
        raise DesignError(f"gear.alpha_deg = {g.alpha_deg}: expected 0 < alpha_deg < 45")
    if g.bearing_thickness >= g.bore_diameter / 2:
        raise DesignError(
            f"gear.bearing_thickness = {g.bearing_thickness}: must be less than bore_diameter/2 = {g.bore_diameter / 2}"
        )
    m = design.mesh
    for key in ("h1", "h2", "w"):
        if getattr(m, key) <= 0:
            raise DesignError(f"mesh.{key} = {getattr(m, key)}: must be positive")
    c = design.criteria
    for key in ("J0_um", "Jm_um", "Jc_um", "min_tip", "root_clearance", "min_ratcheting_torque", "min_fatigue_safety"):
        if getattr(c, key) < 0:
            raise DesignError(f"criteria.{key} = {getattr(c, key)}: must not be negative")
    o = design.optimizer
    if o.population is not None and o.population < 4:
        raise DesignError(f"optimizer.population = {o.population}: expected at least 4")
    if o.generations is not None and o.generations < 1:
        raise DesignError(f"optimizer.generations = {o.generations}: expected at least 1")
    if o.local_starts < 1:
        raise DesignError(f"optimizer.local_starts = {o.local_starts}: expected at least 1")
    if not 0 < o.robust_quantile < 0.5:
        raise DesignError(f"optimizer.robust_quantile = {o.robust_quantile}: expected 0 < robust_quantile < 0.5")
    if not 0.5 <= o.robust_yield < 1:
        raise DesignError(f"optimizer.robust_yield = {o.robust_yield}: expected 0.5 <= robust_yield < 1")
    if o.robust_samples < 100:
        raise DesignError(f"optimizer.robust_samples = {o.robust_samples}: expected at least 100")
    for key in ("crossover", "mutation"):
        if not 0 <= getattr(o, key) <= 1:
            raise DesignError(f"optimizer.{key} = {getattr(o, key)}: expected a probability in [0, 1]")
    for key in ("w", "h1", "h2"):
        low = o.bounds[key][0]
        if low <= 0:
            raise DesignError(f"optimizer.bounds.{key} = {list(o.bounds[key])}: low must be positive")
    k = design.coning
    if not 0.0 <= k.design_section <= 1.0:
        raise DesignError(f"coning.design_section = {k.design_section}: expected a fraction of the face width in [0, 1]")
    if k.sections < 2:
        raise DesignError(f"coning.sections = {k.sections}: expected at least 2 (the two ends of the face)")
    if design.material.E_gpa <= 0:
        raise DesignError(f"material.E_gpa = {design.material.E_gpa}: must be positive")
    if not 0 <= design.material.nu < 0.5:
        raise DesignError(f"material.nu = {design.material.nu}: expected 0 <= nu < 0.5")
    if not 0 <= design.material.friction < 1:
        raise DesignError(f"material.friction = {design.material.friction}: expected 0 <= friction < 1")
    for key in ("tensile_strength", "yield_strength", "fatigue_strength"):
        if not getattr(design.material, key) > 0:
            raise DesignError(f"material.{key} = {getattr(design.material, key)}: must be positive")
    if design.material.yield_strength > design.material.tensile_strength:
        raise DesignError(f"material.yield_strength = {design.material.yield_strength}: must not exceed the tensile"
                          f" strength {design.material.tensile_strength}")
    if design.material.fatigue_strength > design.material.tensile_strength:
        raise DesignError(f"material.fatigue_strength = {design.material.fatigue_strength}: must not exceed the"
                          f" tensile strength {design.material.tensile_strength}")
    load = design.load
    for key in ("rated_torque", "peak_torque", "speed_rpm", "life_hours"):
        if not getattr(load, key) > 0:
            raise DesignError(f"load.{key} = {getattr(load, key)}: must be positive")
    if load.peak_torque < load.rated_torque:
        raise DesignError(f"load.peak_torque = {load.peak_torque}: must be at least the rated torque {load.rated_torque}")


def load_design(path: str | Path) -> Design:
    """Read and validate a design file."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as err:
        raise DesignError(f"{path}: cannot read ({err.strerror})") from err
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise DesignError(f"{path}: not valid TOML ({err})") from err
    return design_from_dict(data, name=path.stem)


def design_to_dict(design: Design) -> dict:
    """The TOML tables of a design (inverse of :func:`design_from_dict`)."""
    optimizer = {k: v for k, v in asdict(design.optimizer).items() if v is not None}  # None: the default by objective
    bounds = optimizer.pop("bounds")
    optimizer["bounds"] = {k: [float(v[0]), float(v[1])] for k, v in bounds.items()}
    data = {
        "gear": asdict(design.gear),
        "mesh": asdict(design.mesh),
        "criteria": asdict(design.criteria),
        "optimizer": optimizer,
        "material": {k: v for k, v in asdict(design.material).items() if k != "root_fatigue_factor"},
    }
    data.update(design.extra)
    data["load"] = asdict(design.load)
    if design.coning != Coning():
        coning = asdict(design.coning)
        coning.pop("fe_profile")  # cached, not a file key
        data["coning"] = coning
    if design.tolerances != Tolerances():
        data["tolerances"] = tolerances_to_dict(design.tolerances)
    return data


def tolerances_to_dict(t: Tolerances) -> dict:
    """The [tolerances] table of a design file (inverse of the section's reading)."""
    return {**{k: [float(v[0]), float(v[1])] for k, v in t.intervals.items()},
            "distribution": t.distribution, "samples": t.samples, "seed": t.seed}  # fmt: skip


def write_design(design: Design, path: str | Path) -> None:
    """Write a complete design file atomically (temporary name, then rename)."""
    import tomli_w

    write_text_atomic(path, tomli_w.dumps(design_to_dict(design)))


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write a text file whole or not at all: a temporary name in the target folder, then rename."""
    import os
    import tempfile

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as handle:
            handle.write(text)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # as an ordinary new file, not mkstemp's 0600
        os.replace(tmp, path)
    except OSError as err:
        Path(tmp).unlink(missing_ok=True)
        if err.filename is None:  # a failed write names no file: name the one it was for
            raise OSError(err.errno, err.strerror, str(path)) from err
        raise
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _alive(pid: int) -> bool:
    import os

    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # another user's live process
        return True
    return True


@contextmanager
def staging_folder(out_dir: str | Path):
    """A hidden folder beside out_dir to write an export into before it is moved in whole.

    It is named .<out_dir>.<pid>.<random>; on SIGTERM it is removed before the process ends (exit status
    143), and a later call removes those of processes that no longer run (a SIGKILL leaves one behind)."""
    import os
    import shutil
    import signal
    import tempfile
    import threading

    out_dir = Path(out_dir)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    for old in out_dir.parent.glob(f".{out_dir.name}.*"):
        parts = old.name[len(out_dir.name) + 2:].split(".")
        if old.is_dir() and parts[0].isdigit() and not _alive(int(parts[0])):
            shutil.rmtree(old, ignore_errors=True)
    stage = Path(tempfile.mkdtemp(dir=out_dir.parent, prefix=f".{out_dir.name}.{os.getpid()}."))
    main = threading.current_thread() is threading.main_thread()
    previous = signal.getsignal(signal.SIGTERM) if main else None

    def terminated(signum, frame):
        raise SystemExit(128 + signum)  # unwinds through the finally below

    if main:
        signal.signal(signal.SIGTERM, terminated)
    try:
        yield stage
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if main:
            signal.signal(signal.SIGTERM, previous)


__all__ = [
    "VECTOR",
    "VARIABLES",
    "PLANAR",
    "MODIFICATION",
    "OBJECTIVES",
    "CONING_LAWS",
    "Coning",
    "ALGORITHMS",
    "DesignError",
    "Gear",
    "Mesh",
    "Criteria",
    "OptimizerSettings",
    "Material",
    "Load",
    "Tolerances",
    "TOLERANCE_KEYS",
    "Design",
    "design_from_dict",
    "validate_design",
    "load_design",
    "design_to_dict",
    "write_design",
    "write_text_atomic",
]

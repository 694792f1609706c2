"""The constraints of the meshing model (hdcad/MODEL.md, section 6) as one table.

Every consumer reads this table: the model fills one column of
``Evaluation.constraints`` per row in this order, the total violation sums the
rows in micrometres, the analysis and the command line print their names,
units and meanings, the report lists the quantity each one limits, and the
optimizers' "active" test compares a margin with the row's limit. A new
constraint is one row here and its column in ``meshing.evaluate``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .design import Criteria

#: Micrometres per unit of a constraint's value; "module" is scaled by the module (mm) itself.
#: The strength constraints' units count in the total violation as: a newton metre of ratcheting torque as 1 um, a
#: hundredth of Goodman's safety as 1 um.
_UM_PER_UNIT = {"mm": 1e3, "um": 1.0, "N m": 1.0, "safety": 100.0}


class Constraint(NamedTuple):
    """One row: g >= 0 is feasible."""

    name: str  # g1 .. g7
    expression: str  # what g is, in words
    unit: str  # "mm", "um" or "module"
    quantity: str  # what the constraint limits (the report's column)
    meaning: str
    limit_key: str  # the criteria field (times the module for a thickness) or "one module"
    root: bool = False  # a manufacturing constraint that criteria.root_constraints switches off
    optional: bool = False  # active only where its criteria limit is set (> 0)

    def to_um(self, module: float) -> float:
        """Micrometres per unit of this constraint's value."""
        return 1e3 * module if self.unit == "module" else _UM_PER_UNIT[self.unit]

    def limit(self, criteria: Criteria, module: float) -> float:
        """The value the limited quantity is compared with, in this constraint's unit."""
        if self.limit_key == "one module":
            return 1.0
        if self.limit_key == "min_tip":
            return criteria.min_tip * module
        return getattr(criteria, self.limit_key)


CONSTRAINTS = (
    Constraint("g1", "FS tip thickness - min tip", "mm", "FS tip thickness", "FS tip not too thin", "min_tip"),
    Constraint("g2", "CS tip thickness - min tip", "mm", "CS tip thickness", "CS tip not too thin", "min_tip"),
    Constraint("g3", "min clearance g over 0..90 deg - J0", "um", "smallest clearance g over 0..90 deg",
               "no interference anywhere", "J0_um"),
    Constraint("g4", "working depth h0 - 1", "module", "working depth h0", "working depth of at least one module",
               "one module"),
    Constraint("g5", "clearance at the exit point - Jc", "um", "clearance at the exit point",
               "clean disengagement at the exit point", "Jc_um"),
    Constraint("g6", "FS root space - min tip", "mm", "FS root space", "manufacturable FS root", "min_tip", root=True),
    Constraint("g7", "CS root space - min tip", "mm", "CS root space", "manufacturable CS root", "min_tip", root=True),
    Constraint("g8", "radial clearance at the roots - root clearance", "module",
               "smaller radial clearance of a tip at the other part's root circle on the major axis",
               "the tips clear the other part's root fillets", "root_clearance", root=True),
    Constraint("g9", "ratcheting torque - min ratcheting torque", "N m", "ratcheting torque (MODEL.md 12.1)",
               "the teeth do not ride over below the torque asked for", "min_ratcheting_torque", optional=True),
    Constraint("g10", "fatigue safety at the rated torque - min fatigue safety", "safety",
               "Goodman's safety of the tooth roots at the rated torque (MODEL.md 12.2)",
               "the flexspline lasts at the rated torque", "min_fatigue_safety", optional=True),
)  # fmt: skip
NAMES = tuple(c.name for c in CONSTRAINTS)
BY_NAME = {c.name: c for c in CONSTRAINTS}


def _applies(c: Constraint, criteria: Criteria) -> bool:
    if c.root and not criteria.root_constraints:
        return False
    return not c.optional or getattr(criteria, c.limit_key) > 0


def active(criteria: Criteria) -> tuple[Constraint, ...]:
    """The constraints a design must meet under these criteria (g6 to g8 can be switched off; g9 and g10 are on
    where their limits are set)."""
    return tuple(c for c in CONSTRAINTS if _applies(c, criteria))


def active_mask(criteria: Criteria) -> np.ndarray:
    """Boolean mask over the rows of CONSTRAINTS: the active ones."""
    return np.array([_applies(c, criteria) for c in CONSTRAINTS])


def scale_um(module: float) -> np.ndarray:
    """Micrometres per unit of each constraint, in table order (the unit of the total violation)."""
    return np.array([c.to_um(module) for c in CONSTRAINTS])


def limits(criteria: Criteria, module: float) -> np.ndarray:
    """Each constraint's limit in its own unit, in table order."""
    return np.array([c.limit(criteria, module) for c in CONSTRAINTS])

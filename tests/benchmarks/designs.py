"""The designs the loaded benchmarks and their tests share: the XB60's face optimum, and its teeth made
shallower or deeper by the same change of h1 and h2 (three working depths)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
#: The face optimum of the XB60 (hdcad optimize templates/xb60-initial.toml, rounded).
OPTIMUM = dict(x1=2.0136, x2=2.0736, h1=2.0445, h2=1.54, w=1.035, c=0.9, taper=-0.3133, crowning=-0.0762)
#: The change of both tooth heights, in modules, of the three working depths.
DEPTHS = {"shallow": -0.2, "optimum": 0.0, "deep": 0.2}


def face_optimum(change: float = 0.0):
    """The XB60 template with the face optimum's mesh, both tooth heights changed by `change` modules."""
    from hdcad.model.design import Mesh, load_design

    mesh = dict(OPTIMUM, h1=OPTIMUM["h1"] + change, h2=OPTIMUM["h2"] + change)
    return load_design(ROOT / "templates" / "xb60-initial.toml").with_mesh(Mesh(**mesh))

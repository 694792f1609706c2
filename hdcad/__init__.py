"""hdcad: meshing-parameter optimization and CAD of harmonic drives.

``hdcad.Drive`` is a design resolved once (hdcad.drive); the numeric model is
hdcad.model, the solids hdcad.cad, the finite elements hdcad.fem.
"""

__version__ = "0.1.0"
__all__ = ["Drive", "load_design"]


def __getattr__(name):  # imported on first use, so that `import hdcad` stays light
    if name == "Drive":
        from .drive import Drive

        return Drive
    if name == "load_design":
        from .model.design import load_design

        return load_design
    raise AttributeError(f"module 'hdcad' has no attribute {name!r}")

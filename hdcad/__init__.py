"""hdcad: meshing-parameter optimization and CAD of harmonic drives."""

__version__ = "0.1.0"

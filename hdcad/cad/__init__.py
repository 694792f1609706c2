"""CAD layer of hdcad (build123d, cadquery, OCP): solids, exports, checks on solids."""

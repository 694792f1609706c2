"""Projected views of the solids with hidden lines, as SVG text for the report."""

from __future__ import annotations

import os
import re
import tempfile

from build123d import ExportSVG, LineType

#: Isometric-like viewing direction (from where the viewer looks at the part).
VIEW_DIRECTION = (-1.0, -1.4, 1.1)


def svg_view(part, direction=VIEW_DIRECTION) -> str:
    """Orthographic projection of a part with visible edges solid and hidden edges dotted.

    Returns the <svg> element only, sized by its viewBox so it scales with the page.
    """
    size = max(part.bounding_box(optimal=False).size)  # sizes the view only: the quick box will do
    origin = tuple(3 * size * d for d in direction)
    visible, hidden = part.project_to_viewport(origin, viewport_up=(0, 0, 1), look_at=part.center())
    exporter = ExportSVG(margin=2, line_weight=0.12 * size / 60)
    exporter.add_layer("hidden", line_color=(140, 140, 140), line_type=LineType.ISO_DOT, line_weight=0.06 * size / 60)
    exporter.add_shape(visible)
    exporter.add_shape(hidden, layer="hidden")
    fd, path = tempfile.mkstemp(suffix=".svg")
    os.close(fd)
    try:
        exporter.write(path)
        with open(path, encoding="utf-8") as f:
            text = f.read()
    finally:
        os.unlink(path)
    text = text[text.index("<svg") :]
    # drop the fixed size in mm: the page sets the width, the viewBox keeps the proportions
    return re.sub(r'<svg width="[^"]*" height="[^"]*"', '<svg class="solid-view" role="img"', text, count=1)

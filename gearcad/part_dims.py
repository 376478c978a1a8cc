"""Template key tables contributed by the solid and check layers (no CAD import here).

Each entry maps a template section to its keys; :mod:`gearcad.design` validates them with the
core keys. Defaults of ``None`` are derived from the gear size by the layer that uses them.
"""

from __future__ import annotations

from .design import Key, positive

SECTIONS: dict[str, dict[str, Key]] = {
    "flexspline": {
        "face_width": Key(float, required=False, default=None, check=positive,
                          doc="face width b of the toothed rim, mm (default 0.1 * pitch diameter)"),
    },
}

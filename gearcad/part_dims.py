"""Template key tables contributed by the solid and check layers (no CAD import here).

Each entry maps a template section to its keys; :mod:`gearcad.design` validates them with the
core keys. Defaults of ``None`` are derived from the gear size by the layer that uses them
(:mod:`gearcad.solids.dims`, where every derived default and every cross-key check lives);
``d1 = m z1`` is the FS pitch diameter, ``d2 = m z2`` the CS pitch diameter. Lengths in mm.
"""

from __future__ import annotations

from .design import Key, at_least, one_of, positive

_P = dict(required=False, default=None, check=positive)

SECTIONS: dict[str, dict[str, Key]] = {
    "flexspline": {
        "type": Key(str, required=False, default="cup", check=one_of("cup", "hat"),
                    doc="'cup' (diaphragm and hub inside the wall) or 'hat' (diaphragm turned "
                        "outward into a flange)"),
        "face_width": Key(float, **_P,
                          doc="face width b of the toothed rim, mm (default 0.1 * pitch diameter)"),
        "wall_thickness": Key(float, **_P,
                              doc="thin cylindrical wall, mm (default 0.6 * rim thickness; must be "
                                  "below the rim thickness, root radius - bore radius)"),
        "length": Key(float, **_P,
                      doc="axial length from the open end to the outer face of the diaphragm, mm "
                          "(default 0.6 d1)"),
        "fillet_radius": Key(float, **_P,
                             doc="fillet from the wall into the diaphragm (the fatigue-critical "
                                 "inner fillet), mm (default 0.06 d1)"),
        "diaphragm_thickness": Key(float, **_P, doc="mm (default: wall_thickness)"),
        "hub_diameter": Key(float, **_P,
                            doc="cup: outer diameter of the hub (boss), default 0.4 d1; "
                                "hat: outer diameter of the flange, default 1.4 d1"),
        "hub_bore_diameter": Key(float, **_P,
                                 doc="cup: bore of the hub, default 0.16 d1; hat: inner "
                                     "diameter of the flange, default 1.2 d1"),
        "hub_thickness": Key(float, **_P, doc="axial thickness of hub/flange, mm "
                                              "(default 0.08 d1)"),
        "bolt_count": Key(int, required=False, default=8, check=at_least(0),
                          doc="bolt holes in the hub/flange (0: none)"),
        "bolt_circle_diameter": Key(float, **_P,
                                    doc="mm (default: middle of the hub ring)"),
        "bolt_hole_diameter": Key(float, **_P,
                                  doc="mm (default 0.35 * radial width of the hub ring)"),
    },
    "circular_spline": {
        "face_width": Key(float, **_P, doc="axial width of the ring, mm (default: FS face width)"),
        "outer_diameter": Key(float, **_P, doc="mm (default 1.3 d2)"),
        "bolt_count": Key(int, required=False, default=12, check=at_least(0),
                          doc="axial bolt holes through the ring (0: none)"),
        "bolt_circle_diameter": Key(float, **_P,
                                    doc="mm (default: middle between root circle and outer "
                                        "diameter)"),
        "bolt_hole_diameter": Key(float, **_P,
                                  doc="mm (default 0.35 * (outer radius - root radius))"),
        "exact_spline": Key(bool, required=False, default=False,
                            doc="true: CS flanks as splines through the exact conjugate points "
                                "instead of the fitted arcs (for comparison)"),
    },
    "wave_generator": {
        "width": Key(float, **_P, doc="axial width of cam and bearing, mm (default: FS face "
                                      "width)"),
        "bearing_section": Key(float, **_P,
                               doc="radial section of the flexible bearing, mm (default 0.06 d1)"),
        "bore_diameter": Key(float, **_P, doc="cam bore, mm (default 0.3 d1)"),
        "bearing_ring": Key(bool, required=False, default=True,
                            doc="model the flexible bearing as a simple ring around the cam"),
    },
}

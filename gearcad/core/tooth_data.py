"""Tooth data and inspection dimensions of the flexspline and the circular spline, computed from
the flanks as built (the FS double-circular-arc tooth; the CS fitted arcs and their bridge).

Gear frame (docs/theory.md section 3): FS tooth 0 and CS tooth space 0 are centred on the +y
axis, the right flank at x > 0. All lengths mm.

Measurement over (between) two balls or pins: a ball of diameter ``D`` lies in a tooth space,
its centre on the space's axis, tangent to both flanks (by symmetry, to the right flank of one
side). With ``R`` the radius of its centre:

- external teeth (FS), over the balls:  ``M = 2 R + D`` (even z), ``M = 2 R cos(90 deg / z) + D``
  (odd z: the balls lie in the spaces nearest to opposite, half a pitch short of it);
- internal teeth (CS), between the balls: ``M = 2 R - D`` (even), ``2 R cos(90 deg / z) - D``
  (odd).

The ball diameter is chosen so that it touches the flanks at the pitch circle, rounded to
``BALL_STEP`` (a gauge-ball size); the contact then lies near the pitch circle, and its radius
is reported.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from gearcad.core.errors import SolveError
from gearcad.core.geometry2d import Arc, Line
from gearcad.core.rim import flank_to_rim

BALL_STEP = 0.01          # mm: ball diameters are rounded to gauge sizes of this step
DEFAULT_ARC_TOLERANCE = 0.002   # mm: +- on arc radii and centres unless [tolerances] says


def _shift(prim, dy: float):
    return prim.translated(0.0, dy)


def fs_right_flank(profile, r_m: float) -> list:
    """Right flank of FS tooth 0 in the gear frame, tip A -> the root circle (arc, line, arc:
    the concave arc continued beyond D to the root circle of radius r_m + ds, as built)."""
    return [_shift(p, r_m) for p in flank_to_rim(profile, r_m)]


def _closest(chain, p) -> tuple[float, np.ndarray, np.ndarray]:
    """Distance from ``p`` to the chain, the nearest point and the unit normal there (from
    the chain towards ``p``)."""
    p = np.asarray(p, float)
    best = None
    for prim in chain:
        if isinstance(prim, Arc):
            c = np.asarray(prim.center)
            q = c + prim.radius * (p - c) / np.hypot(*(p - c))
            ok = float(prim.distance(q[None])[0]) < 1e-12
            if not ok:      # beyond the arc: its nearer end
                q = min((np.asarray(prim.start), np.asarray(prim.end)),
                        key=lambda e: float(np.hypot(*(p - e))))
        else:
            a, b = np.asarray(prim.start), np.asarray(prim.end)
            u = (b - a) / np.hypot(*(b - a))
            q = a + np.clip(float((p - a) @ u), 0.0, float(np.hypot(*(b - a)))) * u
        d = float(np.hypot(*(p - q)))
        if best is None or d < best[0]:
            best = (d, q)
    d, q = best
    return d, q, (p - q) / d


def _at_radius(chain, r: float) -> tuple[np.ndarray, np.ndarray]:
    """The chain's point at radius ``r`` from the origin and its unit tangent (chain order)."""
    for prim in chain:
        r0, r1 = math.hypot(*prim.start), math.hypot(*prim.end)
        if min(r0, r1) - 1e-12 <= r <= max(r0, r1) + 1e-12:
            if isinstance(prim, Line):
                a, b = np.asarray(prim.start), np.asarray(prim.end)
                u = brentq(lambda t: math.hypot(*(a + t * (b - a))) - r, 0.0, 1.0, xtol=1e-15)
                t = (b - a) / np.hypot(*(b - a))
                return a + u * (b - a), t
            c = np.asarray(prim.center)
            a0 = math.atan2(prim.start[1] - c[1], prim.start[0] - c[0])

            def pt(f):
                return c + prim.radius * np.array([math.cos(a0 + f * prim.sweep),
                                                   math.sin(a0 + f * prim.sweep)])
            f = brentq(lambda f: math.hypot(*pt(f)) - r, 0.0, 1.0, xtol=1e-15)
            q = pt(f)
            rad = (q - c) / prim.radius
            t = np.array([-rad[1], rad[0]]) * math.copysign(1.0, prim.sweep)
            return q, t
    raise SolveError(f"the flank does not reach radius {r:.6f} mm")


def ball_measurement(chain, axis_angle: float, z: int, internal: bool, pitch_radius: float,
                     r_in: float, r_out: float, ball_diameter: float | None = None) -> dict:
    """Measurement over (external) or between (internal) two balls in the tooth spaces bounded
    bounded by ``chain`` (one flank; the space is symmetric about its axis, at ``axis_angle``
    from +y, clockwise positive). ``r_in`` .. ``r_out``: the radial band in which the ball
    centre is sought."""
    u = np.array([math.sin(axis_angle), math.cos(axis_angle)])
    if ball_diameter is None:
        p, t = _at_radius(chain, pitch_radius)
        n = np.array([-t[1], t[0]])
        # the normal that points from the flank towards the space's axis
        if float(n @ (float(p @ u) * u - p)) < 0:
            n = -n
        # centre = p + rho n = s u
        mat = np.column_stack([u, -n])
        s_c, rho = np.linalg.solve(mat, p)
        ball_diameter = round(2 * rho / BALL_STEP) * BALL_STEP
    rho = ball_diameter / 2

    def gap(s):
        return _closest(chain, s * u)[0] - rho

    grid = np.linspace(r_in, r_out, 401)
    vals = np.array([gap(s) for s in grid])
    sign = np.nonzero(np.diff(np.sign(vals)) != 0)[0]
    if not len(sign):
        raise SolveError(f"no ball of diameter {ball_diameter:g} mm touches both flanks")
    # the ball comes in from the open side of the space: from outside for external teeth,
    # from the centre for internal ones
    i = sign[-1] if not internal else sign[0]
    s = brentq(gap, grid[i], grid[i + 1], xtol=1e-14, rtol=1e-15)
    _, q, _ = _closest(chain, s * u)
    r_q = float(np.hypot(*q))
    ends = sorted((math.hypot(*chain[0].start), math.hypot(*chain[-1].end)))
    if not ends[0] + 1e-9 < r_q < ends[1] - 1e-9:
        raise SolveError(f"a ball of diameter {ball_diameter:g} mm touches the flank at its end "
                         f"(radius {r_q:.4f} mm), not on it")
    fac = 1.0 if z % 2 == 0 else math.cos(math.pi / (2 * z))
    m = 2 * s * fac + (-ball_diameter if internal else ball_diameter)
    return {"ball_diameter_mm": float(ball_diameter), "ball_center_radius_mm": float(s),
            "contact_radius_mm": float(np.hypot(*q)), "contact_point_mm": [float(q[0]),
                                                                         float(q[1])],
            "odd_correction": fac, "measurement_mm": float(m)}


def _thickness_at(chain, r: float) -> dict:
    """Arc and chordal width at radius ``r`` between the flank and its mirror image about +y
    (the FS tooth, or the CS tooth space)."""
    p, _ = _at_radius(chain, r)
    half = math.atan2(p[0], p[1])        # angle of the flank point from +y
    return {"half_angle": half, "arc": 2 * r * half, "chord": 2 * r * math.sin(half),
            "chordal_height": r - r * math.cos(half)}


def _arc_record(prim_center, radius, tol, frame: str) -> dict:
    return {"radius_mm": float(radius), "center_mm": [float(prim_center[0]),
                                                        float(prim_center[1])],
            "tolerance_mm": float(tol), "frame": frame}


def arc_tolerances(design) -> tuple[float, float]:
    t = dict((design.parts or {}).get("tolerances") or {})
    return (float(t.get("rho_a", DEFAULT_ARC_TOLERANCE)),
            float(t.get("rho_f", DEFAULT_ARC_TOLERANCE)))


def tooth_data(analysis, fs_ball: float | None = None, cs_ball: float | None = None) -> dict:
    """Tooth data of both toothed parts (the contents of ``tooth_data.json``)."""
    d, prof, cs = analysis.design, analysis.profile, analysis.cs
    tol_a, tol_f = arc_tolerances(d)
    m = d.module
    frame = "gear frame: tooth (FS) or tooth space (CS) 0 on +y, right flank, mm"
    # flexspline -------------------------------------------------------------------------
    fs_chain = fs_right_flank(prof, d.r_m)
    r_tip1 = math.hypot(*fs_chain[0].start)
    r_root1 = math.hypot(*fs_chain[-1].end)
    th1 = _thickness_at(fs_chain, d.r_p1)
    fs_ball_rec = ball_measurement(fs_chain, math.pi / d.z1, d.z1, False, d.r_p1, r_root1,
                                   r_tip1 + prof.tooth.h * 3, fs_ball)
    oa = (prof.Oa[0], prof.Oa[1] + d.r_m)
    of = (prof.Of[0], prof.Of[1] + d.r_m)
    fs = {"module_mm": m, "teeth": d.z1, "circular_pitch_mm": math.pi * m,
          "pitch_diameter_mm": 2 * d.r_p1, "tip_diameter_mm": 2 * r_tip1,
          "root_diameter_mm": 2 * r_root1,
          "tooth_thickness_arc_mm": th1["arc"], "tooth_thickness_chordal_mm": th1["chord"],
          "chordal_height_mm": r_tip1 - d.r_p1 + th1["chordal_height"],
          "convex_arc": _arc_record(oa, prof.tooth.rho_a, tol_a, frame),
          "concave_arc": _arc_record(of, prof.tooth.rho_f, tol_f, frame),
          "measurement_over_balls_mm": fs_ball_rec["measurement_mm"],
          "ball_diameter_mm": fs_ball_rec["ball_diameter_mm"],
          "ball": fs_ball_rec}
    # circular spline --------------------------------------------------------------------
    cs_chain = cs.flank_chain()
    th2 = _thickness_at(cs_chain, d.r_p2)
    space_arc = th2["arc"]
    cs_ball_rec = ball_measurement(cs_chain, 0.0, d.z2, True, d.r_p2, cs.tip_radius * 0.98,
                                   cs.root_radius, cs_ball)
    arcs = {"concave_arc": _arc_record(cs.concave.center, cs.concave.radius, tol_a, frame)}
    if cs.convex is not None:
        arcs["convex_arc"] = _arc_record(cs.convex.center, cs.convex.radius, tol_f, frame)
    half_tooth = math.pi / d.z2 - th2["half_angle"]
    csd = {"module_mm": m, "teeth": d.z2, "circular_pitch_mm": math.pi * m,
           "pitch_diameter_mm": 2 * d.r_p2, "tip_diameter_mm": 2 * cs.tip_radius,
           "root_diameter_mm": 2 * cs.root_radius,
           "tooth_thickness_arc_mm": 2 * d.r_p2 * half_tooth,
           "tooth_thickness_chordal_mm": 2 * d.r_p2 * math.sin(half_tooth),
           "space_width_arc_mm": space_arc, "space_width_chordal_mm": th2["chord"],
           **arcs,
           "flank_join": cs.gap_kind,
           "flank_deviation_mm": cs.flank_deviation,
           "measurement_between_balls_mm": cs_ball_rec["measurement_mm"],
           "ball_diameter_mm": cs_ball_rec["ball_diameter_mm"],
           "ball": cs_ball_rec}
    return {"design": d.name, "units": "mm", "flexspline": fs, "circular_spline": csd}

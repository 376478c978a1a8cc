"""Closed 2D outlines of the toothed parts in the gear frame, as exact primitives (no CAD).

Gear frame = S2 of docs/theory.md section 3 for the CS; for the *undeformed* (manufactured) FS the
same axes, with FS tooth k the S1 tooth whose origin is moved to (0, r_m) and turned clockwise
by ``k 2 pi / z1`` about the gear centre. In S1 the FS tip and root lines are straight; on the
solid the tooth is closed by the **tip circle through A** (it differs from the straight line by
``x^2 / 2r``, about 0.25 um at A on the reference design, outside the working flank) and the
rim between teeth is the **root circle of radius r_m + ds**, the rim the checks model (the
neutral curve offset by ``ds``, :mod:`gearcad.core.rim`) as it is before the wave generator
deforms it: the concave arc runs on beyond D to the point E where it meets that circle (D lies
above it by ``x_D^2 / 2r``, 1.9 um on the reference design).

Each outline is a list of :class:`Piece` (a primitive and whether the joint to the next piece
must be tangent-continuous). :func:`check_outline` verifies endpoint and tangent continuity
before anything becomes a wire.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.errors import BuildError
from gearcad.core.flank_spline import FlankSpline
from gearcad.core.geometry2d import Arc, Line, _rot
from gearcad.core.rim import flank_to_rim

GAP_TOL = 1e-9        # mm: largest endpoint gap accepted between consecutive pieces
ON_ARC_TOL = 1e-9     # mm: arc end points must lie on their circle
KINK_TOL = 1e-6       # rad: largest tangent kink at a joint that must be smooth (exact G1)


@dataclass(frozen=True)
class Piece:
    prim: object          # Arc | Line | FlankSpline
    smooth_after: bool    # the joint to the next piece must be G1


def _shift(prim, dy: float):
    return prim.translated(0.0, dy)


def fs_tooth_pieces(profile, r_m: float) -> list[Piece]:
    """FS tooth 0 in the gear frame, E' -> A' -> A -> E (left flank, tip circle, right flank;
    the concave arc continued beyond D to E on the root circle, :func:`gearcad.core.rim.
    root_joint`). One FS pitch less its root circle arc. A modified section's profile
    (:class:`gearcad.core.modification.ModifiedProfile`) brings its tip-relief chamfer between
    the tip circle and the convex arc, with corners at both its ends, and its own ``ds``."""
    right = [_shift(p, r_m) for p in flank_to_rim(profile, r_m)]
    left = [p.mirrored().reversed() for p in reversed(right)]
    r_tip = math.hypot(*right[0].start)
    tip = Arc((0.0, 0.0), r_tip, left[-1].end, right[0].start)
    chamfer = len(right) - 3              # 1 with a tip relief: the chamfer comes first
    return ([Piece(p, i < 2) for i, p in enumerate(left)]          # conc', BC', conv'(, ch')
            + [Piece(tip, False)]
            + [Piece(p, 0 <= i - chamfer < 2) for i, p in enumerate(right)])


def fs_kink_tol(design) -> float:
    """Kink allowed at B and C: what ``tooth.g1_tolerance`` lets through, (2 tol) / |BC|."""
    if design.offsets_derived:
        return KINK_TOL
    return max(KINK_TOL, 2 * design.g1_tolerance / max(design.tooth.hl, 1e-3))


def fs_pitch(profile, r_m: float, z1: int) -> list[Piece]:
    """One pitch of the FS outline: tooth 0 and the root circle arc to the next tooth."""
    tooth = fs_tooth_pieces(profile, r_m)
    pitch = 2 * math.pi / z1
    d_left = tooth[0].prim.start
    r_root = math.hypot(*tooth[-1].prim.end)
    root = Arc((0.0, 0.0), r_root, tooth[-1].prim.end, _rot(d_left, pitch))
    return tooth + [Piece(root, False)]


def fs_outline(profile, r_m: float, z1: int) -> list[Piece]:
    """The closed outer outline of the FS toothed rim, clockwise, z1 teeth."""
    return _repeat(fs_pitch(profile, r_m, z1), 2 * math.pi / z1, z1)


def fs_outline_area(profile, r_m: float, z1: int) -> float:
    """The area inside the FS outline: ``z1`` times the Green's-theorem sum of one pitch about
    the gear centre (each pitch is the first one turned about the centre, and every piece's
    term is unchanged by a turn about it), the same value as ``signed_area`` of the whole
    outline (its sign dropped) without placing every tooth."""
    return abs(z1 * signed_area(drop_degenerate(fs_pitch(profile, r_m, z1))))


def fs_tooth_closed(profile, r_m: float) -> list[Piece]:
    """One FS tooth closed by its root circle arc E -> E' (for the DXF)."""
    tooth = fs_tooth_pieces(profile, r_m)
    r_root = math.hypot(*tooth[-1].prim.end)
    base = Arc((0.0, 0.0), r_root, tooth[-1].prim.end, tooth[0].prim.start)
    return drop_degenerate(tooth + [Piece(base, False)])


def cs_space_pieces(cs, exact_spline: bool = False) -> list[Piece]:
    """CS tooth space 0 in S2 (:meth:`~gearcad.core.cs_flank.CSFlank.space_chain`: left
    flank tip -> root, root circle arc, right flank root -> tip, tip circle arc to the next
    space's left flank; one CS pitch), with the joints that must be tangent-continuous: the
    flank's own joints where its arcs meet by their common tangent, corners elsewhere."""
    chain = cs.space_chain(exact_spline)
    n_flank = 1 if exact_spline else len(cs.flank_chain())
    smooth = (not exact_spline) and cs.gap_kind == "common tangent"
    # left flank [0, n), root [n], right flank [n + 1, 2 n + 1), tip [2 n + 1]
    flags = [smooth and i < n_flank - 1 for i in range(n_flank)] + [False] \
        + [smooth and i < n_flank - 1 for i in range(n_flank)] + [False]
    return [Piece(p, f) for p, f in zip(chain, flags)]


def cs_outline(cs, exact_spline: bool = False) -> list[Piece]:
    """The closed inner outline of the CS ring, clockwise, z2 tooth spaces."""
    return _repeat(cs_space_pieces(cs, exact_spline), 2 * math.pi / cs.z2, cs.z2)


def cs_space_closed(cs) -> list[Piece]:
    """One CS tooth space closed across its opening by the tip circle (for the DXF)."""
    sp = cs_space_pieces(cs)[:-1]
    close = Arc((0.0, 0.0), cs.tip_radius, sp[-1].prim.end, sp[0].prim.start)
    return drop_degenerate(sp + [Piece(close, False)])


DEGENERATE = 1e-9    # mm: pieces shorter than this (hl = 0, a vanishing bridge) are dropped


def _length(p) -> float:
    return p.length if isinstance(p, (Arc, Line)) else p.length()


def drop_degenerate(pieces: list[Piece]) -> list[Piece]:
    """Remove zero-length pieces; the joint keeps the smoothness of the two joints it merges
    (smooth only if both were)."""
    out: list[Piece] = []
    for pc in pieces:
        if _length(pc.prim) < DEGENERATE and out:
            out[-1] = Piece(out[-1].prim, out[-1].smooth_after and pc.smooth_after)
            continue
        out.append(pc)
    return out


def _repeat(one: list[Piece], pitch: float, count: int) -> list[Piece]:
    """Place one pitch ``count`` times by rotation (build once, place by transform)."""
    one = drop_degenerate(one)
    out = []
    for k in range(count):
        a = k * pitch
        out.extend(Piece(p.prim.rotated(a), p.smooth_after) if k else p for p in one)
    return out


@dataclass(frozen=True)
class OutlineCheck:
    n_pieces: int
    max_gap: float           # mm, largest endpoint gap between consecutive pieces
    max_off_arc: float       # mm, largest distance of an arc end point from its circle
    max_smooth_kink: float   # rad, largest kink at joints that must be tangent-continuous
    min_corner: float        # rad, smallest kink at the deliberate corners

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def check_outline(pieces: list[Piece], what: str, kink_tol: float = KINK_TOL) -> OutlineCheck:
    """Endpoint and tangent continuity of a closed outline; BuildError naming ``what``.

    ``kink_tol`` bounds the kink at joints that must be smooth. A rounded (not exactly G1)
    tooth parameter set has a kink at B and C of about (tangency miss) / |BC|; the FS caller
    allows what ``tooth.g1_tolerance`` allows."""
    n = len(pieces)
    gap = off = kink_s = 0.0
    corner = math.pi
    for i, pc in enumerate(pieces):
        a, b = pc.prim, pieces[(i + 1) % n].prim
        g = math.hypot(a.end[0] - b.start[0], a.end[1] - b.start[1])
        gap = max(gap, g)
        if isinstance(a, Arc):
            for q in (a.start, a.end):
                off = max(off, abs(math.hypot(q[0] - a.center[0], q[1] - a.center[1])
                                   - a.radius))
        ta, tb = a.tangent_at_end(), b.tangent_at_start()
        k = math.acos(max(-1.0, min(1.0, float(ta @ tb))))
        if pc.smooth_after:
            kink_s = max(kink_s, k)
        else:
            corner = min(corner, k)
    if gap > GAP_TOL:
        raise BuildError(f"{what}: the outline has a gap of {gap:.3e} mm between two pieces "
                         f"(limit {GAP_TOL:g} mm)")
    if off > ON_ARC_TOL:
        raise BuildError(f"{what}: an arc end point lies {off:.3e} mm off its circle")
    if kink_s > kink_tol:
        raise BuildError(f"{what}: the flank has a tangent kink of {kink_s:.3e} rad (limit "
                         f"{kink_tol:g} rad; see tooth.g1_tolerance / tooth.derive_offsets)")
    return OutlineCheck(n_pieces=n, max_gap=gap, max_off_arc=off, max_smooth_kink=kink_s,
                        min_corner=corner)


def signed_area(pieces: list[Piece]) -> float:
    """Signed area enclosed by a closed outline (exact for arcs and lines; counter-clockwise
    positive): Green's theorem, with the circular segment of every arc added."""
    area = 0.0
    for pc in pieces:
        p = pc.prim
        area += 0.5 * (p.start[0] * p.end[1] - p.end[0] * p.start[1])
        if isinstance(p, Arc):
            th = p.sweep
            area += 0.5 * p.radius**2 * (th - math.sin(th))
        elif isinstance(p, FlankSpline):
            area += p.area_term() - 0.5 * (p.start[0] * p.end[1] - p.end[0] * p.start[1])
    return area


# ----------------------------------------------------------------------------------------------
# the wave-generator cam: the offset neutral curve as G1 biarcs


def offset_curve(model, offset: float):
    """Point and unit tangent functions of the deformed neutral curve (docs/theory.md section 3:
    ``(rho sin g, rho cos g)``, major axis along +y, g clockwise) offset inward by ``offset``
    along its normal. The offset curve's tangent is the neutral curve's."""
    def tangent(g):
        g = np.asarray(g, float)
        rho, rp = model.rho(g), model.rho(g, 1)
        s, c = np.sin(g), np.cos(g)
        t = np.stack([rp * s + rho * c, rp * c - rho * s], axis=-1)
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    def point(g):
        g = np.asarray(g, float)
        rho = model.rho(g)
        t = tangent(g)
        outward = np.stack([-t[..., 1], t[..., 0]], axis=-1)
        return np.stack([rho * np.sin(g), rho * np.cos(g)], axis=-1) - offset * outward
    return point, tangent


def _arc_from(p, t, q):
    """The arc (or line) leaving p along t and ending at q."""
    d = np.subtract(q, p)
    n = np.array([-t[1], t[0]])
    den = 2 * float(n @ d)
    if abs(den) < 1e-14 * float(d @ d) ** 0.5:
        return Line(tuple(p), tuple(q))
    r = float(d @ d) / den
    c = np.asarray(p) + r * n
    return Arc((float(c[0]), float(c[1])), abs(r), (float(p[0]), float(p[1])),
               (float(q[0]), float(q[1])))


def biarc(p0, t0, p1, t1):
    """Two arcs from p0 (tangent t0) to p1 (tangent t1), G1 at the joint (equal tangent
    lengths)."""
    v = np.subtract(p1, p0)
    tt = np.add(t0, t1)
    den = 2 * (1 - float(np.dot(t0, t1)))
    vt = float(v @ tt)
    if den < 1e-14:
        a = float(v @ v) / (4 * float(v @ t1))
    else:
        a = (-vt + math.sqrt(vt * vt + den * float(v @ v))) / den
    q0 = np.asarray(p0) + a * np.asarray(t0)
    q1 = np.asarray(p1) - a * np.asarray(t1)
    pm = 0.5 * (q0 + q1)
    tm = (q1 - q0) / np.hypot(*(q1 - q0))
    first = _arc_from(p0, t0, pm)
    second = _arc_from(p1, -np.asarray(t1), pm).reversed()
    del tm
    return [first, second]


def biarc_outline(point, tangent, g0: float, g1: float, tol: float, n0: int = 64,
                  max_depth: int = 12) -> tuple[list[Piece], float]:
    """A closed G1 chain of arcs through ``point(g)``, g from g0 to g1 (= g0 + period),
    subdividing every interval until the exact curve lies within ``tol`` of its biarc.
    Returns the pieces (all joints smooth) and the largest deviation found."""
    out: list = []
    worst = 0.0
    probe = np.linspace(0.0, 1.0, 9)[1:-1]

    def fit(ga, gb, pa, ta, pb, tb, depth):
        nonlocal worst
        arcs = biarc(pa, ta, pb, tb)
        q = point(ga + probe * (gb - ga))
        err = float(np.min([a.distance(q) for a in arcs], axis=0).max())
        if err > tol and depth < max_depth:
            gm = 0.5 * (ga + gb)
            pm, tm = point(gm), tangent(gm)
            fit(ga, gm, pa, ta, pm, tm, depth + 1)
            fit(gm, gb, pm, tm, pb, tb, depth + 1)
            return
        worst = max(worst, err)
        out.extend(arcs)

    g = np.linspace(g0, g1, n0 + 1)
    P, T = point(g), tangent(g)
    P[-1], T[-1] = P[0], T[0]        # close exactly
    for i in range(n0):
        fit(g[i], g[i + 1], P[i], T[i], P[i + 1], T[i + 1], 0)
    return [Piece(a, True) for a in out], worst

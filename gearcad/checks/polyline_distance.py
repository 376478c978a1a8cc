"""Exact distances between polylines in the plane, for the mesh check of the built parts
(docs/theory.md section 6). numpy only.

A polyline carries its material on the left of its direction of travel. The **signed
distance** of a point is the distance to the nearest point of the polyline, positive outside
the material: where that nearest point lies inside a segment, the side of the segment; where
it is a vertex, outside at a convex corner of the material (a left turn) and inside at a
reflex one; at an open end, the side of the end segment.

The **clearance** of two polylines that do not cross is their distance, attained at a vertex
of one of them against a segment of the other. Where they cross it is minus the depth of the
deepest vertex of one inside the other. :func:`clear_distance` gets the distance of many pairs
at once through a rigorous coarse-to-fine filter: each polyline is cut into blocks of ``K``
segments, the coarse chord of a block lies within its deviation ``e`` of the block, so two
blocks whose chords are farther apart than the nearest pair of chords plus the deviations of
both cannot hold the nearest points, and only the surviving block pairs are measured finely.
Where the coarse chords of a pair come within the deviations of each other the pair may cross,
and the caller measures it in full with signs (:func:`signed_distance`).
"""

from __future__ import annotations

import numpy as np


def _point_segment(p, a, d, inv_l2):
    """Squared distance and clamped parameter of points ``p`` to segments ``a + u d``
    (broadcast arrays, last axis 2)."""
    w = p - a
    u = np.clip((w[..., 0] * d[..., 0] + w[..., 1] * d[..., 1]) * inv_l2, 0.0, 1.0)
    qx = w[..., 0] - u * d[..., 0]
    qy = w[..., 1] - u * d[..., 1]
    return qx * qx + qy * qy, u


def corner_signs(v: np.ndarray) -> np.ndarray:
    """Sign of each vertex of polylines ``v`` (..., n, 2) for a point nearest to it: +1 convex
    (left turn), -1 reflex, 0 at the two open ends (the end segment's side decides)."""
    t = np.diff(v, axis=-2)
    cr = t[..., :-1, 0] * t[..., 1:, 1] - t[..., :-1, 1] * t[..., 1:, 0]
    inner = np.where(cr > 0, 1.0, np.where(cr < 0, -1.0, 0.0))
    pad = np.zeros(v.shape[:-2] + (1,))
    return np.concatenate([pad, inner, pad], axis=-1)


def signed_distance(p: np.ndarray, v: np.ndarray, chunk: int = 2_000_000) -> tuple:
    """Signed distance of points ``p`` (B, N, 2) to polylines ``v`` (B, S+1, 2) or one shared
    polyline (S+1, 2) (module docstring). Returns (signed (B, N), nearest segment (B, N))."""
    v = np.asarray(v, float)
    shared = v.ndim == 2
    B, N = p.shape[:2]
    if shared:
        v = v[None]
    a = v[:, :-1]
    d = v[:, 1:] - a
    l2 = d[..., 0] ** 2 + d[..., 1] ** 2
    inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
    signs = corner_signs(v)
    S = a.shape[1]
    out = np.empty((B, N))
    seg = np.empty((B, N), dtype=np.int64)
    step = max(1, chunk // max(1, N * S))
    for lo in range(0, B, step):
        sl = slice(lo, min(B, lo + step))
        bs = slice(0, 1) if shared else sl
        d2, u = _point_segment(p[sl, :, None, :], a[bs, None], d[bs, None], inv[bs, None])
        k = np.argmin(d2, axis=-1)
        dist = np.sqrt(np.take_along_axis(d2, k[..., None], -1)[..., 0])
        uk = np.take_along_axis(u, k[..., None], -1)[..., 0]
        ak = np.take_along_axis(a[bs], k[..., None], 1) if not shared else a[0][k]
        dk = np.take_along_axis(d[bs], k[..., None], 1) if not shared else d[0][k]
        w = p[sl] - ak
        side = np.where(dk[..., 0] * w[..., 1] - dk[..., 1] * w[..., 0] > 0, -1.0, 1.0)
        vert = np.where(uk <= 0.0, k, np.where(uk >= 1.0, k + 1, -1))
        sg = signs[bs] if not shared else signs[[0] * (sl.stop - sl.start)]
        vs = np.take_along_axis(sg, np.maximum(vert, 0), -1)
        use = (vert >= 0) & (vs != 0)
        out[sl] = np.where(use, vs, side) * dist
        seg[sl] = k
    return out, seg


def blocks(v: np.ndarray, K: int) -> np.ndarray:
    """Start indices of the blocks of ``K`` segments of polylines with ``n + 1`` vertices along
    axis -2, the last index ``n`` appended."""
    n = v.shape[-2] - 1
    return np.unique(np.r_[np.arange(0, n, K), n])


def block_deviation(v: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Largest distance of each block's vertices from its coarse chord, (..., n_blocks)."""
    out = []
    for i0, i1 in zip(starts[:-1], starts[1:]):
        a = v[..., i0:i0 + 1, :]
        d = v[..., i1:i1 + 1, :] - a
        l2 = d[..., 0] ** 2 + d[..., 1] ** 2
        inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
        d2, _ = _point_segment(v[..., i0:i1 + 1, :], a, d, inv)
        out.append(np.sqrt(d2.max(axis=-1)))
    return np.stack(out, axis=-1)


def signed_distance_blocked(p: np.ndarray, v: np.ndarray, K: int = 8,
                            chunk: int = 1_500_000, rows=None) -> tuple:
    """The signed distance of :func:`signed_distance` (same arguments and results) through
    the coarse-to-fine filter of the module docstring: per point, only the blocks of ``K``
    segments whose chord lies within the nearest chord's distance plus both deviations are
    measured finely. Exact, like the full search. ``rows`` (B,): the polyline of each row of
    points, an index into ``v`` (B', S+1, 2) (default: row ``b`` of ``v``, or the one shared
    polyline)."""
    v = np.asarray(v, float)
    vv = v[None] if v.ndim == 2 else v
    B, N = p.shape[:2]
    if rows is None:
        rows = np.zeros(B, np.int64) if v.ndim == 2 else np.arange(B)
    rows = np.asarray(rows)
    starts = blocks(vv, K)
    nb = len(starts) - 1
    e = block_deviation(vv, starts)                                  # (B', nb)
    ca, cb = vv[:, starts[:-1]], vv[:, starts[1:]]
    cd = cb - ca
    cl2 = cd[..., 0] ** 2 + cd[..., 1] ** 2
    cinv = np.where(cl2 > 0, 1.0 / np.where(cl2 > 0, cl2, 1.0), 0.0)
    signs = corner_signs(vv)
    a_all = vv[:, :-1]
    d_all = vv[:, 1:] - a_all
    l2 = d_all[..., 0] ** 2 + d_all[..., 1] ** 2
    inv_all = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
    S = a_all.shape[1]
    Kmax = int(np.max(np.diff(starts)))
    out = np.empty((B, N))
    seg = np.empty((B, N), dtype=np.int64)
    step = max(1, chunk // max(1, N * nb))
    for lo in range(0, B, step):
        sl = slice(lo, min(B, lo + step))
        m = sl.stop - sl.start
        rs = rows[sl]
        d2c, _ = _point_segment(p[sl, :, None, :], ca[rs, None], cd[rs, None], cinv[rs, None])
        dc = np.sqrt(d2c)                                            # (m, N, nb)
        eb = e[rs, None, :]
        ub = (dc + eb).min(axis=-1, keepdims=True)
        bi, ni, ji = np.nonzero(dc - eb <= ub)
        gi = rs[bi]
        k = starts[ji][:, None] + np.arange(Kmax)[None]              # (P, Kmax) segments
        valid = k < starts[ji + 1][:, None]
        k = np.minimum(k, S - 1)
        pts = p[bi + lo, ni][:, None, :]
        d2, u = _point_segment(pts, a_all[gi[:, None], k], d_all[gi[:, None], k],
                               inv_all[gi[:, None], k])
        d2 = np.where(valid, d2, np.inf)
        j = np.argmin(d2, axis=1)
        r = np.arange(len(j))
        best = d2[r, j]
        kk = k[r, j]
        uu = u[r, j]
        # the least over the kept blocks of each point
        flat = bi * N + ni
        order = np.lexsort((best, flat))
        first = np.r_[True, flat[order][1:] != flat[order][:-1]]
        sel = order[first]
        dist = np.sqrt(best[sel])
        ks, us, gs = kk[sel], uu[sel], gi[sel]
        w = p[bi[sel] + lo, ni[sel]] - a_all[gs, ks]
        dk = d_all[gs, ks]
        side = np.where(dk[:, 0] * w[:, 1] - dk[:, 1] * w[:, 0] > 0, -1.0, 1.0)
        vert = np.where(us <= 0.0, ks, np.where(us >= 1.0, ks + 1, -1))
        vs = signs[gs, np.maximum(vert, 0)]
        use = (vert >= 0) & (vs != 0)
        res = np.empty(m * N)
        sg = np.empty(m * N, dtype=np.int64)
        res[flat[sel]] = np.where(use, vs, side) * dist
        sg[flat[sel]] = ks
        out[sl] = res.reshape(m, N)
        seg[sl] = sg.reshape(m, N)
    return out, seg


def _segment_pairs(pa, pb, qa, qb):
    """Distance of segment pairs that do not cross: the least of the four end-to-segment
    distances (broadcast arrays, last axis 2)."""
    def one(p, a, b):
        d = b - a
        l2 = d[..., 0] ** 2 + d[..., 1] ** 2
        inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
        return _point_segment(p, a, d, inv)[0]

    return np.sqrt(np.minimum(np.minimum(one(pa, qa, qb), one(pb, qa, qb)),
                              np.minimum(one(qa, pa, pb), one(qb, pa, pb))))


def clear_distance(f: np.ndarray, c: np.ndarray, K: int = 8) -> tuple:
    """Distance of polylines ``f`` (B, n+1, 2) (one per pair) to the shared polyline ``c``
    (m+1, 2), by the coarse-to-fine filter of the module docstring.

    Returns (distance (B,), exact (B,) bool): ``exact`` is False where the coarse chords come
    within the two deviations of each other (the polylines may cross there; the distance is
    then only a lower bound, and the caller measures the pair with signs)."""
    fs, cs = blocks(f, K), blocks(c, K)
    ef = block_deviation(f, fs)                       # (B, nf)
    ec = block_deviation(c, cs)                       # (nc,)
    fa, fb = f[:, fs[:-1]], f[:, fs[1:]]              # (B, nf, 2)
    ca, cb = c[cs[:-1]], c[cs[1:]]                    # (nc, 2)
    dc = _segment_pairs(fa[:, :, None], fb[:, :, None], ca[None, None], cb[None, None])
    slack = ef[:, :, None] + ec[None, None, :]        # (B, nf, nc)
    low = dc - slack
    best_up = (dc + slack).min(axis=(1, 2))           # an upper bound of the fine distance
    maybe_cross = (low <= 0).any(axis=(1, 2))
    keep = low <= best_up[:, None, None]
    bi, ii, jj = np.nonzero(keep & ~maybe_cross[:, None, None])
    dist = np.where(maybe_cross, np.maximum(low.min(axis=(1, 2)), 0.0), np.inf)
    if bi.size:
        Kf = int(np.max(np.diff(fs)))
        Kc = int(np.max(np.diff(cs)))
        vf = np.minimum(fs[ii][:, None] + np.arange(Kf + 1)[None], fs[ii + 1][:, None])
        vc = np.minimum(cs[jj][:, None] + np.arange(Kc + 1)[None], cs[jj + 1][:, None])
        pf = f[bi[:, None], vf]                                      # (P, Kf+1, 2)
        pc = c[vc]                                                   # (P, Kc+1, 2)
        ca_, cd_ = pc[:, :-1], pc[:, 1:] - pc[:, :-1]
        l2 = cd_[..., 0] ** 2 + cd_[..., 1] ** 2
        inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
        d1, _ = _point_segment(pf[:, :, None], ca_[:, None], cd_[:, None], inv[:, None])
        fa_, fd_ = pf[:, :-1], pf[:, 1:] - pf[:, :-1]
        l2 = fd_[..., 0] ** 2 + fd_[..., 1] ** 2
        inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
        d2, _ = _point_segment(pc[:, :, None], fa_[:, None], fd_[:, None], inv[:, None])
        val = np.sqrt(np.minimum(d1.min(axis=(1, 2)), d2.min(axis=(1, 2))))
        np.minimum.at(dist, bi, val)
    return dist, ~maybe_cross


# ---------------------------------------------------------------------------------------------
# the indexed search (scipy cKDTree on points spread along the segments)


def _signed_from(p, a, d, ss, se, seg):
    """Signed distance of points ``p`` (N, 2) to their candidate segments ``a + u d``
    (N, c, 2), with the corner signs of each candidate's start and end vertex ``ss``, ``se``
    (N, c) and its index ``seg`` (N, c); of equal distances the lowest index wins, as in
    :func:`signed_distance`. Returns (signed (N,), squared distance (N,), segment (N,))."""
    l2 = d[..., 0] ** 2 + d[..., 1] ** 2
    inv = np.where(l2 > 0, 1.0 / np.where(l2 > 0, l2, 1.0), 0.0)
    d2, u = _point_segment(p[:, None, :], a, d, inv)
    best = d2.min(axis=1)
    j = np.argmin(np.where(d2 == best[:, None], seg, np.iinfo(np.int64).max), axis=1)
    r = np.arange(len(j))
    uu = u[r, j]
    aj, dj = a[r, j], d[r, j]
    w = p - aj
    side = np.where(dj[:, 0] * w[:, 1] - dj[:, 1] * w[:, 0] > 0, -1.0, 1.0)
    vs = np.where(uu <= 0.0, ss[r, j], np.where(uu >= 1.0, se[r, j], 0.0))
    return np.where(vs != 0, vs, side) * np.sqrt(best), best, seg[r, j]


#: threads of the k-d tree queries
WORKERS = 2


class PolylineIndex:
    """Exact signed distances to one polyline ``v`` (S+1, 2) through a k-d tree (module
    docstring of the fast path in docs/theory.md section 6).

    Every segment (or only those of ``use``) is spread into points at most ``h`` apart, its
    end points included, each labelled with its segment. For a query point the segments of
    its ``k`` nearest spread points are measured exactly; a segment none of whose points is
    among them has all its points at least ``d_k`` away, so each of its pieces (at most ``h``
    long) lies at least ``sqrt(d_k^2 - h^2/4)`` away: where that exceeds the best distance
    found the answer is exact, and the few other points are measured against every segment.
    ``signs``: the corner signs of the vertices (default those of ``v``)."""

    def __init__(self, v: np.ndarray, h: float | None = None, use=None, signs=None):
        from scipy.spatial import cKDTree

        self.v = np.asarray(v, float)
        a, d = self.v[:-1], np.diff(self.v, axis=0)
        L = np.hypot(d[:, 0], d[:, 1])
        use = np.ones(len(a), bool) if use is None else np.asarray(use, bool)
        self.h = float(h if h is not None else max(np.median(L[use]), 1e-9))
        m = np.maximum(1, np.ceil(L / self.h).astype(int))
        m[~use] = 0
        idx = np.repeat(np.arange(len(a)), m + np.where(use, 1, 0))
        t = np.concatenate([np.linspace(0.0, 1.0, k + 1) for k in m[use]]) if use.any() \
            else np.zeros(0)
        self.pts = a[idx] + t[:, None] * d[idx]
        self.label = idx
        self.h_eff = float(np.max(L[use] / m[use])) if use.any() else 0.0
        self.tree = cKDTree(self.pts)
        self.a, self.d = a, d
        self.signs = corner_signs(self.v) if signs is None else np.asarray(signs, float)
        self.use = use

    def candidates(self, p: np.ndarray, k: int = 8):
        """Segment candidates (N, k) sorted, and the k-th neighbour's squared distance (N,)."""
        k = min(k, len(self.pts))
        dk, ik = self.tree.query(p, k=k, workers=WORKERS)
        if k == 1:
            dk, ik = dk[:, None], ik[:, None]
        return self.label[ik], dk[:, -1] ** 2

    def signed(self, p: np.ndarray, k: int = 6, extra=None):
        """Signed distance (N,) and nearest segment (N,) of points ``p`` (N, 2). ``extra``:
        optional per-point further segments ``(a, d, ss, se, seg)`` each (N, e, ...) (the
        pieces of a polyline that move with the point's pose; their segments are left out of
        ``use``)."""
        p = np.asarray(p, float)
        seg, dk2 = self.candidates(p, k)
        a, d = self.a[seg], self.d[seg]
        ss, se = self.signs[seg], self.signs[seg + 1]
        if extra is not None:
            ea, ed, ess, ese, eseg = extra
            a = np.concatenate([a, ea], 1)
            d = np.concatenate([d, ed], 1)
            ss = np.concatenate([ss, ess], 1)
            se = np.concatenate([se, ese], 1)
            seg = np.concatenate([seg, eseg], 1)
        sd, best, sg = _signed_from(p, a, d, ss, se, seg)
        if len(self.pts) > k:
            bad = np.flatnonzero(dk2 - 0.25 * self.h_eff ** 2 <= best)
        else:
            bad = np.zeros(0, int)
        if bad.size:
            # every segment of the index (and the extra ones) for the unresolved points
            allseg = np.flatnonzero(self.use)
            n = bad.size
            A = np.broadcast_to(self.a[allseg], (n,) + self.a[allseg].shape)
            D = np.broadcast_to(self.d[allseg], A.shape)
            SS = np.broadcast_to(self.signs[allseg], (n, allseg.size))
            SE = np.broadcast_to(self.signs[allseg + 1], (n, allseg.size))
            SG = np.broadcast_to(allseg, (n, allseg.size))
            if extra is not None:
                A = np.concatenate([A, ea[bad]], 1)
                D = np.concatenate([D, ed[bad]], 1)
                SS = np.concatenate([SS, ess[bad]], 1)
                SE = np.concatenate([SE, ese[bad]], 1)
                SG = np.concatenate([SG, eseg[bad]], 1)
            sd[bad], _, sg[bad] = _signed_from(p[bad], A, D, SS, SE, SG)
        return sd, sg

"""The meshing equation in its two forms (docs/theory.md section 4).

``r2(s, t)`` is the FS flank point in S2. Both functions broadcast: profile quantities of shape
(N, 1) against pose quantities of shape (M,) give (N, M); equal shapes give pairs.

- Envelope theory: ``dx2/ds * dy2/dt - dx2/dt * dy2/ds = 0``.
- Modified kinematic theory: ``n2 . v = 0``, with ``n2`` the S1 normal rotated by ``psi`` and
  ``v = dr2/dt`` the velocity of the FS material point relative to the CS.

They are separate computations of one condition; their roots coincide (to rounding).
"""

from __future__ import annotations

import numpy as np

from gearcad.core import kernels
from gearcad.core.geometry2d import rotate


def envelope_equation(x1, y1, tx, ty, psi, psi_t, o2x_t, o2y_t):
    """Cross product of the partial derivatives of ``r2(s, t)``."""
    c, s = np.cos(psi), np.sin(psi)
    dsx, dsy = rotate(tx, ty, psi)             # d r2 / ds = R(psi) T1
    # d r2 / dt = psi_t R'(psi) r1 + d o2/dt,  R' r1 = (-x1 sin + y1 cos, -x1 cos - y1 sin)
    dtx = psi_t * (-x1 * s + y1 * c) + o2x_t
    dty = psi_t * (-x1 * c - y1 * s) + o2y_t
    return dsx * dty - dtx * dsy


def kinematic_equation(x1, y1, nx, ny, psi, psi_t, o2x_t, o2y_t):
    """``n2 . v`` with the relative velocity of the contact point built in S2: the tooth frame
    turns clockwise at ``psi_t`` about its origin, which moves at ``d o2/dt``."""
    n2x, n2y = rotate(nx, ny, psi)
    ax, ay = rotate(x1, y1, psi)               # arm from the tooth origin to the point, in S2
    # clockwise rotation rate psi_t: v_rot = psi_t * (ay, -ax)
    vx = psi_t * ay + o2x_t
    vy = -psi_t * ax + o2y_t
    return n2x * vx + n2y * vy


def scan_matrix(x1, y1, nx, ny, psi, psi_t, o2x_t, o2y_t):
    """The meshing function on a grid, reduced to S1 so that it is an (N, 3) x (3, M) product:
    ``f = (nx y1 - ny x1) psi_t + n1 . R(psi)^T o2_t`` (identical to both forms above)."""
    qx, qy = rotate(o2x_t, o2y_t, -psi)        # R(psi)^T o2_t
    # the three terms summed here rather than by a BLAS product: a multi-threaded BLAS spins
    # its threads after so small an inner dimension, and slows the single-threaded work after
    a = nx * y1 - ny * x1
    ker = kernels.compiled()
    if ker is not None:
        f = np.empty((a.size, np.size(psi_t)))
        ker._mesh_scan(*(np.ascontiguousarray(v, dtype=float) for v in (a, nx, ny, psi_t, qx,
                                                                         qy)), f)
        return f
    f = a[:, None] * psi_t
    f += nx[:, None] * qx
    f += ny[:, None] * qy
    return f


THEORIES = {"envelope": envelope_equation, "kinematic": kinematic_equation}

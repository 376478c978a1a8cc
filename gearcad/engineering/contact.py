"""Contact quantities along the conjugate regions: Hertz line contact and the EHL film
(docs/theory.md section 7).

Units are coherent in N, mm, s and MPa (so viscosity in MPa s, the pressure-viscosity
coefficient in 1/MPa); the template section ``[contact]`` takes the customary units named in
each key and converts them here.

For each contact point the relative curvature comes from the FS flank (its piece's exact
curvature) and the CS conjugate curve (curvature of the exact conjugate points along ``s``),
both signed along the common normal; the surface speeds come from how fast the contact point
runs along each profile while the wave generator turns at ``wg_speed_rpm`` relative to the CS.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gearcad.core.schema import CONTACT_SECTION as SECTION

@dataclass(frozen=True)
class ContactInputs:
    load: float          # N per tooth pair
    face_width: float    # mm
    E1: float
    nu1: float
    E2: float
    nu2: float
    eta0: float          # MPa s
    alpha: float         # 1/MPa
    omega: float         # rad/s, WG relative to the CS
    Ra1: float           # mm
    Ra2: float           # mm

    @classmethod
    def from_design(cls, design) -> "ContactInputs":
        c = design.parts.get("contact", {}) or {k: v.default for k, v in SECTION.items()}
        width = c["face_width"]
        if width is None:
            fs = design.parts.get("flexspline", {}) or {}
            width = fs.get("face_width") or 0.2 * design.r_p1
        return cls(load=c["tooth_load_N"], face_width=width, E1=c["E_flexspline_MPa"],
                   nu1=c["nu_flexspline"], E2=c["E_circular_spline_MPa"],
                   nu2=c["nu_circular_spline"], eta0=c["viscosity_Pa_s"] * 1e-6,
                   alpha=c["pressure_viscosity_per_GPa"] * 1e-3,
                   omega=c["wg_speed_rpm"] * 2 * math.pi / 60,
                   Ra1=c["Ra_flexspline_um"] * 1e-3, Ra2=c["Ra_circular_spline_um"] * 1e-3)


def effective_modulus(E1, nu1, E2, nu2) -> float:
    """E* with 1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2."""
    return 1.0 / ((1 - nu1**2) / E1 + (1 - nu2**2) / E2)


def hertz_line(q, R, E_star):
    """Half-width ``a = sqrt(4 q R / (pi E*))`` and peak pressure ``p0 = sqrt(q E* / (pi R))``
    for load per unit width ``q`` and effective radius ``R``."""
    a = np.sqrt(4 * q * R / (math.pi * E_star))
    p0 = np.sqrt(q * E_star / (math.pi * R))
    return a, p0


def dowson_higginson(alpha, eta0, u, R, E_prime, q):
    """Minimum film thickness of a line contact,
    ``h_min = 2.65 alpha^0.54 (eta0 u)^0.70 R^0.43 E'^-0.03 q^-0.13`` (coherent units)."""
    u = np.abs(u)
    return 2.65 * alpha**0.54 * (eta0 * u) ** 0.70 * R**0.43 * E_prime**-0.03 * q**-0.13


@dataclass(frozen=True)
class ContactQuantities:
    s: np.ndarray
    branch: np.ndarray
    segment: np.ndarray
    R: np.ndarray           # effective radius of relative curvature, mm (inf: flat)
    a: np.ndarray           # Hertz half-width, mm
    p0: np.ndarray          # peak pressure, MPa
    u_entrain: np.ndarray   # mean entraining speed, mm/s
    u_slide: np.ndarray     # sliding speed, mm/s
    h_min: np.ndarray       # minimum film, mm
    film_ratio: np.ndarray  # h_min / sqrt(Ra1^2 + Ra2^2)
    a_over_rho: np.ndarray  # Hertz half-width over the smaller profile radius
    warnings: tuple[str, ...]

    def summary(self) -> list[dict]:
        out = []
        for br in np.unique(self.branch):
            m = (self.branch == br) & np.isfinite(self.p0)
            if not m.any():
                continue
            out.append({"branch": int(br), "points": int(m.sum()),
                        "p0_max_MPa": float(self.p0[m].max()),
                        "a_max_mm": float(self.a[m].max()),
                        "R_min_mm": float(self.R[m].min()),
                        "h_min_min_mm": float(self.h_min[m].min()),
                        "film_ratio_min": float(self.film_ratio[m].min()),
                        "slide_to_roll_max": float(np.max(np.abs(self.u_slide[m]) /
                                                          np.maximum(np.abs(self.u_entrain[m]),
                                                                     1e-300)))})
        return out


def _curve_curvature(xy, s):
    """Signed curvature vector of a sampled curve, by second-order differences in ``s``."""
    d1 = np.gradient(xy, s, axis=0, edge_order=2)
    d2 = np.gradient(d1, s, axis=0, edge_order=2)
    speed = np.hypot(d1[:, 0], d1[:, 1])
    cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
    tangent = d1 / speed[:, None]
    normal_left = np.column_stack([-tangent[:, 1], tangent[:, 0]])
    return (cross / speed**3)[:, None] * normal_left, speed


def contact_quantities(analysis, inputs: ContactInputs | None = None) -> ContactQuantities:
    a = analysis
    inp = inputs or ContactInputs.from_design(a.design)
    r = a.roots
    m = a.contact
    _, _, _, k_fs, _ = a.profile.evaluate(r.s)
    E_star = effective_modulus(inp.E1, inp.nu1, inp.E2, inp.nu2)
    q = inp.load / inp.face_width
    n = len(r)
    inv_R = np.full(n, np.nan)
    dsigma_ds = np.full(n, np.nan)
    dt_ds = np.full(n, np.nan)
    # CS curvature from the exact conjugate points, per branch and FS piece (smooth runs)
    for br in np.unique(r.branch):
        for seg in (0, 1, 2):
            idx = np.flatnonzero((r.branch == br) & (r.segment == seg))
            if idx.size < 5:
                continue
            idx = idx[np.argsort(r.s[idx])]
            kvec, speed = _curve_curvature(r.xy[idx], r.s[idx])
            k_cs = np.sum(kvec * r.normal[idx], axis=1)  # > 0: bends toward the CS material
            inv_R[idx] = k_fs[idx] + k_cs
            dsigma_ds[idx] = speed
            dt_ds[idx] = np.gradient(r.t[idx], r.s[idx], edge_order=2)
    with np.errstate(divide="ignore", invalid="ignore"):
        R = np.where(inv_R > 0, 1.0 / inv_R, np.inf)
        # time rate of the motion parameter: the WG turns at omega relative to the CS, which is
        # d phi2/dtime = (z1/z2) d phi/dtime (docs/theory.md section 3)
        dphi_dtime = a.design.z2 / a.design.z1 * inp.omega
        if a.principle == "exact":
            dphi_dt = a.kinematics.dF(r.t)
        else:
            dphi_dt = np.ones(n)
        dt_dtime = dphi_dtime / dphi_dt
        ds_dtime = dt_dtime / dt_ds
        u1 = ds_dtime
        u2 = dsigma_ds * ds_dtime
        u_e = 0.5 * (u1 + u2)
        u_s = u1 - u2
        a_h, p0 = hertz_line(q, R, E_star)
        h = dowson_higginson(inp.alpha, inp.eta0, u_e, R, 2 * E_star, q)
        lam = h / math.hypot(inp.Ra1, inp.Ra2)
        rho_fs = np.where(k_fs != 0, 1.0 / np.abs(k_fs), np.inf)
        a_rho = a_h / np.minimum(rho_fs, np.where(np.isfinite(R), R, np.inf))
    keep = m
    warnings = []
    if np.any(a_rho[keep] > 0.1):
        warnings.append(f"Hertz half-width reaches {np.nanmax(a_rho[keep]):.2f} of a profile "
                        f"radius (near-conforming contact): line-contact Hertz overestimates "
                        f"the contact width there")
    if np.any(~np.isfinite(R[keep])):
        warnings.append("some contact points have non-positive relative curvature (conforming "
                        "or concave-concave): Hertz does not apply there")
    sel = lambda v: v[keep]  # noqa: E731
    return ContactQuantities(s=sel(r.s), branch=sel(r.branch), segment=sel(r.segment), R=sel(R),
                             a=sel(a_h), p0=sel(p0), u_entrain=sel(u_e), u_slide=sel(u_s),
                             h_min=sel(h), film_ratio=sel(lam), a_over_rho=sel(a_rho),
                             warnings=tuple(warnings))


def contact_at(load, R, u_entrain, inputs: ContactInputs) -> dict:
    """Hertz half-width and peak pressure, EHL film and film ratio of one tooth pair carrying
    ``load`` (N, arrays allowed) at relative radius ``R`` (mm) and entraining speed
    ``u_entrain`` (mm/s): the load model's tooth loads in place of ``tooth_load_N``."""
    E_star = effective_modulus(inputs.E1, inputs.nu1, inputs.E2, inputs.nu2)
    q = np.maximum(np.asarray(load, dtype=float), 1e-300) / inputs.face_width
    a_h, p0 = hertz_line(q, R, E_star)
    h = dowson_higginson(inputs.alpha, inputs.eta0, u_entrain, R, 2 * E_star, q)
    return {"a": a_h, "p0": p0, "h_min": h, "film_ratio": h / math.hypot(inputs.Ra1, inputs.Ra2)}

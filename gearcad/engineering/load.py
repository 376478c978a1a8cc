"""Loaded behaviour: load sharing over the teeth, torsional stiffness and lost motion,
efficiency, flexspline stress and Goodman fatigue (docs/theory.md section 8).

Units inside: N, mm, s, MPa, N mm; the results are given in N m, arcmin and MPa where their
names say so. Inputs the engine layer computes are passed in (this module imports no check):
the gap map (:func:`gearcad.checks.mesh_gaps.gap_map`: the circumferential gap of every tooth,
both flanks, per WG angle) and the part dimensions (:func:`gearcad.solids.dims.part_dims`).

The model, in one paragraph: each FS tooth is a spring from the rim to the CS at its contact
point (Hertz line contact in series with the FS and CS tooth bending, shear and compression,
integrated over the real tooth outline), converted to a torsional spring about the gear centre
by the moment arm of its contact normal. Under an output torque the mesh twists until the
teeth whose gaps it closes carry the torque (a monotone piecewise-linear equation per WG
angle, solved exactly). In series with the mesh: the FS cup (wall torsion, diaphragm shear),
the CS ring and the WG bearing's radial Hertz deflection under the radial tooth forces. Losses:
flank sliding friction of every loaded tooth, the WG bearing (Palmgren), a no-load term.
Stress: rim bending from the deformation model's curvature change, tooth-root bending from the
largest tooth load, torsional shear, diaphragm bending from the coning; Goodman safety factor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gearcad.core.errors import DesignError, SolveError
from gearcad.core.kinematics import make_kinematics
from gearcad.core.schema import (LOAD_SECTION, MATERIAL_SECTION, MOMENTARY_PER_RATED,
                                 RATED_TORQUE_D1_MM, RATED_TORQUE_SIZE20_NM, T1_PER_RATED,
                                 T2_PER_RATED)
from gearcad.engineering.contact import (ContactInputs, contact_quantities, dowson_higginson,
                                         effective_modulus)

ARCMIN = math.pi / (180 * 60)
#: Palmgren's radial deflection of a steel ball on its raceways, delta = C Q^(2/3) D^(-1/3)
#: (mm, N, mm): Palmgren, Ball and Roller Bearing Engineering (1959); Harris and Kotzalas,
#: Rolling Bearing Analysis (2006)
PALMGREN_DEFLECTION = 4.36e-4
#: Stribeck: the most loaded ball carries 5 F / Z of a radial load F shared by Z balls
STRIBECK = 5.0
#: Timoshenko's shear coefficient of a rectangular section
SHEAR_COEFFICIENT = 1.2


# ---------------------------------------------------------------------------------------------
# inputs


@dataclass(frozen=True)
class LoadInputs:
    """The resolved ``[load]``, ``[material]`` and elastic ``[contact]`` keys (N, mm, MPa)."""

    rated: float                 # N mm
    momentary: float             # N mm
    T1: float                    # N mm
    T2: float                    # N mm
    wg_angles: int
    friction_model: str
    friction: float
    friction_boundary: float
    friction_full_film: float
    ball_diameter: float         # mm
    ball_count: int
    bearing_pitch_diameter: float
    f0: float
    f1: float
    bearing_viscosity_cSt: float
    no_load_torque: float        # N mm
    cs_tooth_compliance: float
    Kt_root: float
    Kt_rim: float
    target: float
    material: str
    ultimate: float
    yield_: float
    endurance: float
    contact: ContactInputs

    @property
    def E_plane(self) -> float:
        """Plane-strain modulus of the FS, ``E / (1 - nu^2)`` (wide teeth and rim)."""
        return self.contact.E1 / (1 - self.contact.nu1**2)

    @property
    def G(self) -> float:
        return self.contact.E1 / (2 * (1 + self.contact.nu1))

    def as_dict(self) -> dict:
        out = {k: getattr(self, k) for k in self.__dataclass_fields__ if k != "contact"}
        for k in ("rated", "momentary", "T1", "T2"):
            out[k + "_Nm"] = out.pop(k) * 1e-3
        out["no_load_torque_Nmm"] = out.pop("no_load_torque")
        out["yield"] = out.pop("yield_")
        out["face_width"] = self.contact.face_width
        return out


def _section(design, name, table):
    got = (design.parts or {}).get(name) or {}
    return {k: got.get(k, spec.default) for k, spec in table.items()}


def load_inputs(design, dims) -> LoadInputs:
    """The inputs of ``design`` (``dims``: its :class:`~gearcad.solids.dims.PartDims`)."""
    ld = _section(design, "load", LOAD_SECTION)
    mat = _section(design, "material", MATERIAL_SECTION)
    c = ContactInputs.from_design(design)
    d1 = 2 * design.r_p1
    rated = ld["rated_torque_Nm"] or RATED_TORQUE_SIZE20_NM * (d1 / RATED_TORQUE_D1_MM) ** 3
    mom = ld["momentary_torque_Nm"] or MOMENTARY_PER_RATED * rated
    T1 = ld["T1_Nm"] or T1_PER_RATED * rated
    T2 = ld["T2_Nm"] or T2_PER_RATED * rated
    if not T1 < T2 < rated:
        raise DesignError(f"load.T2_Nm = {T2:.6g}: the breakpoints must satisfy T1 < T2 < "
                          f"rated torque (T1 = {T1:.6g}, rated = {rated:.6g} N m)")
    if mom < rated:
        raise DesignError(f"load.momentary_torque_Nm = {mom:.6g}: must not be below the rated "
                          f"torque {rated:.6g} N m")
    if mat["endurance_limit_MPa"] >= mat["ultimate_MPa"]:
        raise DesignError(f"material.endurance_limit_MPa = {mat['endurance_limit_MPa']:.6g}: "
                          f"must be below ultimate_MPa = {mat['ultimate_MPa']:.6g}")
    wg = dims.wave_generator
    dw = ld["bearing_ball_diameter"] or 0.5 * wg.bearing_section
    # ball centres: the middle of the bearing section, inside the FS bore (undeformed)
    dm = 2 * (dims.flexspline.r_bore - 0.5 * wg.bearing_section)
    z = ld["bearing_ball_count"] or max(3, int(math.pi * dm / (1.25 * dw)))
    visc = ld["bearing_viscosity_cSt"] or c.eta0 * 1e6 / 900.0 * 1e6
    return LoadInputs(rated=rated * 1e3, momentary=mom * 1e3, T1=T1 * 1e3, T2=T2 * 1e3,
                      wg_angles=ld["wg_angles"], friction_model=ld["friction_model"],
                      friction=ld["friction"], friction_boundary=ld["friction_boundary"],
                      friction_full_film=ld["friction_full_film"], ball_diameter=dw,
                      ball_count=z, bearing_pitch_diameter=dm, f0=ld["bearing_f0"],
                      f1=ld["bearing_f1"], bearing_viscosity_cSt=visc,
                      no_load_torque=ld["no_load_torque_Nmm"],
                      cs_tooth_compliance=ld["cs_tooth_compliance"],
                      Kt_root=ld["root_stress_concentration"],
                      Kt_rim=ld["rim_stress_concentration"], target=ld["safety_factor_target"],
                      material=mat["name"], ultimate=mat["ultimate_MPa"],
                      yield_=mat["yield_MPa"], endurance=mat["endurance_limit_MPa"], contact=c)


def check_torques(torques_Nm, inputs: LoadInputs, what: str = "--torque") -> np.ndarray:
    """Output torques, N m, as an array; a negative, non-finite or above-momentary value is a
    one-line :class:`DesignError`."""
    t = np.atleast_1d(np.asarray(torques_Nm, dtype=float))
    for v in t:
        if not math.isfinite(v):
            raise DesignError(f"{what} = {v}: a torque must be a finite number, N m")
        if v < 0:
            raise DesignError(f"{what} = {v:g}: a torque must be >= 0 N m (the load direction "
                              f"is symmetric)")
        if v * 1e3 > inputs.momentary:
            raise DesignError(f"{what} = {v:g}: above the momentary limit "
                              f"{inputs.momentary * 1e-3:.4g} N m ([load] momentary_torque_Nm)")
    return t


def check_speeds(speeds_rpm, what: str = "--speed") -> np.ndarray:
    s = np.atleast_1d(np.asarray(speeds_rpm, dtype=float))
    for v in s:
        if not (math.isfinite(v) and v > 0):
            raise DesignError(f"{what} = {v}: a speed must be a finite number > 0 rpm")
    return s


# ---------------------------------------------------------------------------------------------
# per-tooth mesh stiffness


def hertz_stiffness(face_width: float, E_star: float) -> float:
    """Linearised Hertz line-contact stiffness, ``k_h = pi b E* / 2`` (N/mm); for equal
    materials ``pi E b / (4 (1 - nu^2))``: Yang and Sun (1985)."""
    return math.pi * face_width * E_star / 2


def tooth_compliance(profile, s, face_width: float, E_plane: float, G: float,
                     cells: int = 200) -> np.ndarray:
    """Normal compliance (mm/N) of the FS tooth loaded along its flank normal at arc length
    ``s`` (right flank): bending, shear and compression of the cantilever from the root line
    to the load point, with the tooth's own thickness ``2 x(y)`` (energy method, Weber 1949;
    Yang and Lin 1987; Tian 2004)."""
    s = np.atleast_1d(np.asarray(s, dtype=float))
    p, _, n, _, _ = profile.evaluate(s)
    yr = profile.y_root
    xf, yf = p[:, 0], p[:, 1]
    c, sn = n[:, 0], n[:, 1]          # n = (cos t, sin t)
    u = (np.arange(cells) + 0.5) / cells
    y = yr + (yf - yr)[:, None] * u[None, :]
    dy = (yf - yr) / cells
    half = profile.flank_x(y)
    A = 2 * half * face_width
    I = face_width * (2 * half) ** 3 / 12
    arm = c[:, None] * (yf[:, None] - y) - sn[:, None] * xf[:, None]
    bend = np.sum(arm**2 / (E_plane * I), axis=1) * dy
    shear = np.sum(SHEAR_COEFFICIENT * c[:, None] ** 2 / (G * A), axis=1) * dy
    comp = np.sum(sn[:, None] ** 2 / (E_plane * A), axis=1) * dy
    return bend + shear + comp


@dataclass(frozen=True)
class ContactPath:
    """The contact points of the right flank (the analysis' contact roots), ordered by the
    tooth's polar angle ``phi1``, with what the load model needs at each."""

    phi1: np.ndarray
    s: np.ndarray
    arm: np.ndarray          # moment arm of the contact normal about the gear centre, mm
    tan_alpha: np.ndarray    # radial over circumferential part of the contact normal
    k_normal: np.ndarray     # mesh stiffness along the normal, N/mm
    R: np.ndarray            # relative radius of curvature, mm
    slide: np.ndarray        # sliding speed per WG rad/s (relative to the CS), mm
    entrain: np.ndarray      # mean entraining speed per WG rad/s, mm
    root_moment_arm: np.ndarray   # FS tooth-root bending moment per unit normal load, mm
    compliance: dict = field(default_factory=dict)   # the parts of 1/k at the pitch point


def contact_path(analysis, inputs: LoadInputs) -> ContactPath:
    a = analysis
    r = a.roots
    keep = a.contact
    cq = contact_quantities(a, inputs.contact)
    order = np.argsort(r.phi1[keep])
    c = inputs.contact
    E_star = effective_modulus(c.E1, c.nu1, c.E2, c.nu2)
    s = r.s[keep][order]
    xy = r.xy[keep][order]
    nrm = r.normal[keep][order]
    rad = np.hypot(xy[:, 0], xy[:, 1])
    er = xy / rad[:, None]
    et = np.column_stack([er[:, 1], -er[:, 0]])
    n_r = np.abs(np.sum(nrm * er, axis=1))
    n_t = np.abs(np.sum(nrm * et, axis=1))
    arm = np.abs(xy[:, 0] * nrm[:, 1] - xy[:, 1] * nrm[:, 0])
    fs = tooth_compliance(a.profile, s, c.face_width, inputs.E_plane, inputs.G)
    kh = hertz_stiffness(c.face_width, E_star)
    comp = 1.0 / kh + (1.0 + inputs.cs_tooth_compliance) * fs
    p, _, n, _, _ = a.profile.evaluate(s)
    root_arm = np.abs(n[:, 0] * (p[:, 1] - a.profile.y_root) - n[:, 1] * p[:, 0])
    mid = int(np.argmin(np.abs(s - 0.5 * (a.profile.l1 + a.profile.l2))))
    return ContactPath(phi1=r.phi1[keep][order], s=s, arm=arm,
                       tan_alpha=n_r / np.maximum(n_t, 1e-12), k_normal=1.0 / comp,
                       R=cq.R[order], slide=cq.u_slide[order] / c.omega,
                       entrain=cq.u_entrain[order] / c.omega, root_moment_arm=root_arm,
                       compliance={"hertz_mm_per_N": 1.0 / kh, "fs_tooth_mm_per_N": float(fs[mid]),
                                   "cs_tooth_mm_per_N": float(inputs.cs_tooth_compliance * fs[mid]),
                                   "at_s_mm": float(s[mid])})


# ---------------------------------------------------------------------------------------------
# the series compliances: FS cup, CS, WG bearing


@dataclass(frozen=True)
class Series:
    K_wall: float            # N mm/rad
    K_diaphragm: float
    K_cs: float
    ring_force: float        # N per lobe: WG bearing load at no torque (deforming the FS)

    @property
    def K_cup(self) -> float:
        return 1.0 / (1.0 / self.K_wall + 1.0 / self.K_diaphragm)

    @property
    def K_linear(self) -> float:
        return 1.0 / (1.0 / self.K_wall + 1.0 / self.K_diaphragm + 1.0 / self.K_cs)


def ring_curvature_change(model, g=None):
    """``kappa(g) - 1/r_m`` of the deformed neutral curve (the polar curve of the deformation
    model), 1/mm, at polar angles ``g`` (default: one lobe, 721 points)."""
    if g is None:
        g = np.linspace(0.0, model.period, 721)
    r, r1, r2 = model.rho_derivatives(g)
    kappa = (r * r + 2 * r1 * r1 - r * r2) / (r * r + r1 * r1) ** 1.5
    return g, kappa - 1.0 / model.r_m


def series_compliance(design, dims, inputs: LoadInputs) -> Series:
    """Wall torsion ``G 2 pi r^3 t / L``, diaphragm shear ``4 pi G t / (1/r_h^2 - 1/r_o^2)``
    (an annulus twisted in its plane), the CS ring the same between its root and bolt circles;
    the ring force from the bending energy of the deformed rim."""
    from gearcad.core.deformation import make_model

    fs, cs = dims.flexspline, dims.circular_spline
    G = inputs.G
    tw = fs.wall_thickness
    rw = fs.r_bore + tw / 2
    # the torque enters mid face width and leaves at the diaphragm's mid plane
    L = fs.length - fs.face_width / 2 - fs.diaphragm_thickness / 2
    K_wall = G * 2 * math.pi * rw**3 * tw / L
    td = fs.diaphragm_thickness
    r_h = fs.hub_diameter / 2 if fs.type == "cup" else fs.hub_bore_diameter / 2
    r_o = rw
    if fs.type == "cup":
        K_d = 4 * math.pi * G * td / (1 / r_h**2 - 1 / r_o**2)
    else:
        K_d = 4 * math.pi * G * td / (1 / r_o**2 - 1 / r_h**2)
    r_bolt = cs.bolt_circle_diameter / 2 if cs.bolt_count else cs.outer_diameter / 2
    Gc = inputs.contact.E2 / (2 * (1 + inputs.contact.nu2))
    K_cs = 4 * math.pi * Gc * cs.face_width / (1 / cs.r_root**2 - 1 / r_bolt**2)
    # ring force per lobe: n P w0 = dU/dw0 with U the rim's bending energy (virtual work)
    model = make_model(design)
    g, dk = ring_curvature_change(model, np.linspace(0, 2 * math.pi, 2881)[:-1])
    I = fs.face_width * fs.rim_thickness**3 / 12
    U = 0.5 * inputs.E_plane * I * np.mean(dk**2) * 2 * math.pi * design.r_m
    P0 = 2 * U / (design.lobes * design.w0)
    return Series(K_wall=K_wall, K_diaphragm=K_d, K_cs=K_cs, ring_force=P0)


def bearing_deflection(P, inputs: LoadInputs, lobes: int):
    """Radial deflection (mm) of the WG bearing under a lobe load ``P`` (N): the most loaded
    ball carries ``5 P n / Z`` (Stribeck, Z/n balls per lobe), deflecting
    ``4.36e-4 Q^(2/3) D^(-1/3)`` (Palmgren)."""
    Q = STRIBECK * np.asarray(P, dtype=float) * lobes / inputs.ball_count
    return PALMGREN_DEFLECTION * np.maximum(Q, 0.0) ** (2 / 3) / inputs.ball_diameter ** (1 / 3)


# ---------------------------------------------------------------------------------------------
# load sharing


def solve_mesh(torque: float, gap_r, k_r, gap_l, k_l, r_p1: float, u0: float = 0.0):
    """Pitch-circle displacement ``u`` (mm) of the FS teeth at which the mesh carries
    ``torque`` (N mm): ``r_p1 [sum k_r (u - g_r)+ - sum k_l (-u - g_l)+] = torque``, with
    ``k`` the tooth stiffnesses at the pitch circle (N/mm) and ``g`` the gaps (mm, inf: never).
    Returns ``u`` and the pitch-circle tooth forces of both flanks.

    The left side is piecewise linear and nondecreasing in ``u``, with a corner where a gap
    closes: its values at the corners (prefix sums over the gaps in order) bracket the root
    between two corners, where it is linear, and the root is solved there exactly. Without
    load, where no flank touches over a band of ``u`` (the dead band), the root is ``u0`` (the
    unloaded position) held within that band."""
    gr = np.where(np.isfinite(gap_r), gap_r, np.inf)
    gl = np.where(np.isfinite(gap_l), gap_l, np.inf)
    t = torque / r_p1
    on_r, on_l = np.isfinite(gr), np.isfinite(gl)
    # right flanks carry for u > g_r, left flanks for u < -g_l; both in increasing order
    br, kr = gr[on_r], np.broadcast_to(np.asarray(k_r, float), gr.shape)[on_r]
    bl, kl = -gl[on_l], np.broadcast_to(np.asarray(k_l, float), gl.shape)[on_l]
    o = np.argsort(br, kind="stable")
    br, kr = br[o], kr[o]
    o = np.argsort(bl, kind="stable")
    bl, kl = bl[o], kl[o]
    Kr = np.concatenate([[0.0], np.cumsum(kr)])             # over the first i right gaps
    Sr = np.concatenate([[0.0], np.cumsum(kr * br)])
    Kl = np.concatenate([[0.0], np.cumsum(kl[::-1])])        # over the last j left gaps
    Sl = np.concatenate([[0.0], np.cumsum((kl * bl)[::-1])])
    corners = np.unique(np.concatenate([br, bl]))
    if corners.size == 0:
        raise SolveError("solve_mesh: no tooth flank can carry the torque (every gap open)")
    i = np.searchsorted(br, corners, side="left")               # right gaps below u
    j = bl.size - np.searchsorted(bl, corners, side="right")    # left gaps above u
    f = (corners * Kr[i] - Sr[i]) - (Sl[j] - corners * Kl[j]) - t
    k = int(np.searchsorted(f, 0.0, side="left"))               # first corner with f >= 0
    if k < corners.size and f[k] == 0.0:
        last = int(np.searchsorted(f, 0.0, side="right")) - 1
        u = float(np.clip(u0, corners[k], corners[last]))
    else:
        # between corners k-1 and k (or beyond the first or last) the sum is linear
        below = corners[k - 1] if k > 0 else -np.inf
        above = corners[k] if k < corners.size else np.inf
        slope = Kr[np.searchsorted(br, below, side="right")] \
            + Kl[bl.size - np.searchsorted(bl, above, side="left")]
        if not slope > 0:
            raise SolveError(f"solve_mesh: no tooth flank carries a torque of {torque:.6g} N mm "
                             f"in its direction")
        x, fx = (corners[k - 1], f[k - 1]) if k > 0 else (corners[0], f[0])
        u = float(x - fx / slope)
    return u, k_r * np.maximum(u - gr, 0.0), k_l * np.maximum(-u - gl, 0.0)


def dead_band_centre(gap_r, k_r, gap_l, k_l, r_p1) -> float:
    """The unloaded position: the middle of the dead band (all gaps open), else the ``u`` at
    which the preloaded flanks balance."""
    gr, gl = np.min(gap_r), np.min(gap_l)
    if np.isfinite(gr) and np.isfinite(gl) and gr > -gl:
        if gr >= 0 and gl >= 0:
            return 0.5 * (gr - gl)
    u, _, _ = solve_mesh(0.0, gap_r, k_r, gap_l, k_l, r_p1)
    return u


@dataclass(frozen=True)
class MeshState:
    """Per WG angle (angles,) and tooth (teeth, angles) at one output torque."""

    torque: float                # N mm
    u: np.ndarray                # pitch displacement from the unloaded position, mm
    normal_force: np.ndarray     # N per tooth, working flank (teeth, angles)
    idle_force: np.ndarray       # N per tooth, the other flank (preload)
    radial_per_lobe: np.ndarray  # N
    tan_alpha_eff: np.ndarray
    friction_power_per_omega: np.ndarray   # N mm per (rad/s of the WG) at mu = 1 (weighted)
    max_tooth: np.ndarray        # (angles,) largest normal tooth force, N
    max_index: np.ndarray        # tooth index of it
    teeth_loaded: np.ndarray     # (angles,)


class LoadModel:
    """Load sharing of one design at every WG angle of a gap map (module docstring)."""

    def __init__(self, analysis, gaps, dims, inputs: LoadInputs):
        self.analysis = analysis
        self.design = d = analysis.design
        self.gaps = gaps
        self.dims = dims
        self.inputs = inputs
        self.path = contact_path(analysis, inputs)
        self.series = series_compliance(d, dims, inputs)
        kin = make_kinematics(d, "exact")
        phi = np.asarray(gaps.phi)
        p = self.path
        self.r_p1 = d.r_p1

        def at(phi_flank):
            phi1 = kin.pose_at_phi(phi_flank.ravel()).phi1.reshape(phi_flank.shape)
            j = np.clip(np.searchsorted(p.phi1, phi1), 1, p.phi1.size - 1)
            j = np.where(np.abs(p.phi1[j - 1] - phi1) < np.abs(p.phi1[j] - phi1), j - 1, j)
            return j

        self.idx_r = at(phi)
        self.idx_l = at(-phi)
        # torsional tooth stiffness as a pitch-circle spring: k_n (arm / r_p1)^2
        self.k_r = p.k_normal[self.idx_r] * (p.arm[self.idx_r] / self.r_p1) ** 2
        self.k_l = p.k_normal[self.idx_l] * (p.arm[self.idx_l] / self.r_p1) ** 2
        self.g_r = np.asarray(gaps.gap_right)
        self.g_l = np.asarray(gaps.gap_left)
        n = phi.shape[1]
        self.u0 = np.array([dead_band_centre(self.g_r[:, j], self.k_r[:, j], self.g_l[:, j],
                                             self.k_l[:, j], self.r_p1) for j in range(n)])

    @property
    def angles(self) -> int:
        return self.g_r.shape[1]

    def state(self, torque: float) -> MeshState:
        """Tooth loads at output torque ``torque`` (N mm, >= 0: right flanks work; < 0: the
        left flanks)."""
        p = self.path
        n = self.angles
        u = np.empty(n)
        Fw = np.zeros(self.g_r.shape)
        Fi = np.zeros(self.g_r.shape)
        flip = torque < 0
        for j in range(n):
            uj, fr, fl = solve_mesh(torque, self.g_r[:, j], self.k_r[:, j], self.g_l[:, j],
                                    self.k_l[:, j], self.r_p1, self.u0[j])
            u[j] = uj - self.u0[j]
            # pitch force -> normal force: F_n = F_p r_p1 / arm
            nr = fr * self.r_p1 / p.arm[self.idx_r[:, j]]
            nl = fl * self.r_p1 / p.arm[self.idx_l[:, j]]
            Fw[:, j], Fi[:, j] = (nl, nr) if flip else (nr, nl)
        iw, ii = (self.idx_l, self.idx_r) if flip else (self.idx_r, self.idx_l)
        ta_w, ta_i = p.tan_alpha[iw], p.tan_alpha[ii]
        cos_w, cos_i = 1 / np.sqrt(1 + ta_w**2), 1 / np.sqrt(1 + ta_i**2)
        rad = np.sum(Fw * ta_w * cos_w + Fi * ta_i * cos_i, axis=0) / self.design.lobes
        tang = np.sum(Fw * cos_w, axis=0)
        ta_eff = np.where(tang > 0, np.sum(Fw * ta_w * cos_w, axis=0) / np.maximum(tang, 1e-300),
                          np.sum(ta_w, axis=0) / max(ta_w.shape[0], 1))
        fric = np.sum(Fw * np.abs(p.slide[iw]) + Fi * np.abs(p.slide[ii]), axis=0)
        k = np.argmax(Fw, axis=0)
        return MeshState(torque=torque, u=u, normal_force=Fw, idle_force=Fi,
                         radial_per_lobe=rad, tan_alpha_eff=ta_eff,
                         friction_power_per_omega=fric,
                         max_tooth=Fw[k, np.arange(n)], max_index=np.asarray(self.gaps.teeth)[k],
                         teeth_loaded=np.sum(Fw > 1e-9 * max(abs(torque), 1.0), axis=0))

    # -- twist -------------------------------------------------------------------------------
    def twist(self, torque: float, state: MeshState | None = None) -> dict:
        """Output twist (rad) at ``torque`` (N mm), per WG angle, and its parts."""
        st = state or self.state(torque)
        s = self.series
        mesh = st.u / self.r_p1
        lin = torque * (1 / s.K_wall + 1 / s.K_diaphragm + 1 / s.K_cs)
        P0 = s.ring_force
        d_b = (bearing_deflection(P0 + st.radial_per_lobe, self.inputs, self.design.lobes)
               - bearing_deflection(P0, self.inputs, self.design.lobes))
        brg = np.sign(torque) * d_b * st.tan_alpha_eff / self.r_p1
        return {"total": mesh + lin + brg, "mesh": mesh, "wall": torque / s.K_wall,
                "diaphragm": torque / s.K_diaphragm, "cs": torque / s.K_cs, "bearing": brg}


# ---------------------------------------------------------------------------------------------
# stiffness curve


def three_slope(torque, twist, T1, T2, T3):
    """Catalogue three-slope fit: K1 = T1/theta(T1), K2 = (T2-T1)/(theta(T2)-theta(T1)),
    K3 = (T3-T2)/(theta(T3)-theta(T2)) on the loading curve ``twist(torque)``."""
    th = np.interp([T1, T2, T3], torque, twist)
    return T1 / th[0], (T2 - T1) / (th[1] - th[0]), (T3 - T2) / (th[2] - th[1])


def twist_curve(model: LoadModel, points: int = 25) -> dict:
    """Twist (rad, mean over the WG angles) from 0 to the rated torque and back, and its
    parts; the model is elastic, so unloading retraces loading (no friction hysteresis)."""
    inp = model.inputs
    up = np.unique(np.concatenate([np.linspace(0, inp.rated, points), [inp.T1, inp.T2]]))
    parts = [model.twist(t) for t in up]
    mean = {k: np.array([np.mean(p[k]) for p in parts]) for k in parts[0]}
    spread = np.array([np.ptp(p["total"]) for p in parts])
    return {"torque": up, "twist": mean["total"], "parts": mean, "spread": spread,
            "torque_cycle": np.concatenate([up, up[::-1][1:]]),
            "twist_cycle": np.concatenate([mean["total"], mean["total"][::-1][1:]])}


# ---------------------------------------------------------------------------------------------
# efficiency


def friction_coefficient(film_ratio, inputs: LoadInputs):
    """Flank friction: the constant, or boundary (film ratio <= 1) to full film (>= 3),
    linear in between (the mixed regime)."""
    if inputs.friction_model == "constant":
        return np.full_like(np.asarray(film_ratio, dtype=float), inputs.friction)
    x = np.clip((np.asarray(film_ratio, dtype=float) - 1.0) / 2.0, 0.0, 1.0)
    return inputs.friction_boundary + x * (inputs.friction_full_film - inputs.friction_boundary)


def palmgren_torque(rpm, radial_load, inputs: LoadInputs):
    """WG bearing friction torque (N mm): ``M0 = 1e-7 f0 (nu n)^(2/3) dm^3`` (``nu n >= 2000``,
    else ``160e-7 f0 dm^3``) plus ``M1 = f1 P dm`` (Palmgren 1959; Harris and Kotzalas)."""
    vn = inputs.bearing_viscosity_cSt * np.asarray(rpm, dtype=float)
    dm = inputs.bearing_pitch_diameter
    m0 = np.where(vn >= 2000, 1e-7 * inputs.f0 * np.maximum(vn, 0) ** (2 / 3) * dm**3,
                  160e-7 * inputs.f0 * dm**3)
    return m0 + inputs.f1 * np.asarray(radial_load, dtype=float) * dm


def efficiency_point(model: LoadModel, state: MeshState, rpm: float) -> dict:
    """Powers (W) and efficiency at input speed ``rpm`` (WG relative to the fixed CS) and the
    output torque of ``state``, means over the WG angles."""
    inp = model.inputs
    d = model.design
    p = model.path
    w = rpm * 2 * math.pi / 60
    ratio = d.z1 / (d.z2 - d.z1)
    c = inp.contact
    E_star = effective_modulus(c.E1, c.nu1, c.E2, c.nu2)
    mesh_loss = np.zeros(model.angles)
    for F, idx in ((state.normal_force, model.idx_l if state.torque < 0 else model.idx_r),
                   (state.idle_force, model.idx_r if state.torque < 0 else model.idx_l)):
        on = F > 0
        if not on.any():
            continue
        q = F[on] / c.face_width
        R = np.where(np.isfinite(p.R[idx[on]]), p.R[idx[on]], 1e3)
        h = dowson_higginson(c.alpha, c.eta0, p.entrain[idx[on]] * w, R, 2 * E_star, q)
        lam = h / math.hypot(c.Ra1, c.Ra2)
        mu = friction_coefficient(lam, inp)
        loss = np.zeros(F.shape)
        loss[on] = mu * F[on] * np.abs(p.slide[idx[on]]) * w
        mesh_loss += loss.sum(axis=0)
    mesh_loss = float(np.mean(mesh_loss)) * 1e-3           # N mm/s -> W
    radial = d.lobes * (model.series.ring_force + state.radial_per_lobe)
    rel_rpm = rpm * (1 + 1 / ratio)                         # WG against the FS
    M_b = float(np.mean(palmgren_torque(rel_rpm, radial, inp)))
    bearing_loss = M_b * rel_rpm * 2 * math.pi / 60 * 1e-3
    no_load = inp.no_load_torque * w * 1e-3
    out = abs(state.torque) * w / ratio * 1e-3
    losses = mesh_loss + bearing_loss + no_load
    P_in = out + losses
    T_in = P_in / w * 1e3                                   # N mm at the WG
    return {"speed_rpm": rpm, "torque_Nm": abs(state.torque) * 1e-3, "input_torque_Nmm": T_in,
            "output_power_W": out, "input_power_W": T_in * w * 1e-3, "mesh_loss_W": mesh_loss,
            "bearing_loss_W": bearing_loss, "no_load_loss_W": no_load,
            "bearing_torque_Nmm": M_b,
            "efficiency": out / P_in if P_in > 0 else 1.0}


# ---------------------------------------------------------------------------------------------
# stress and fatigue


def rim_bending(model_def, t: float, E_plane: float) -> dict:
    """Outer-fibre bending stress of a rim of thickness ``t`` whose neutral curve is the
    deformation model's: ``sigma = E' (t/2) (kappa - 1/r_m)``; amplitude and mean over a
    turn (MPa)."""
    _, dk = ring_curvature_change(model_def)
    sig = E_plane * t / 2 * dk
    return {"max": float(sig.max()), "min": float(sig.min()),
            "amplitude": float(0.5 * (sig.max() - sig.min())),
            "mean": float(0.5 * (sig.max() + sig.min()))}


def closed_form_rim_stress(E, nu, t, w0, R, lobes: int = 2) -> float:
    """Linear thin-ring bending stress amplitude for ``w = w0 cos(n g)``:
    ``(n^2 - 1) E t w0 / (2 R^2 (1 - nu^2))`` (n = 2: ``1.5 E t w0 / (R^2 (1 - nu^2))``)."""
    return (lobes**2 - 1) * E * t * w0 / (2 * R**2 * (1 - nu**2))


def goodman(sigma_a, sigma_m, Se, Su) -> float:
    """Goodman safety factor ``1 / (sigma_a / Se + sigma_m / Su)`` (a compressive mean
    counts as zero)."""
    den = sigma_a / Se + max(sigma_m, 0.0) / Su
    return math.inf if den <= 0 else 1.0 / den


def fs_stress(model: LoadModel, state: MeshState) -> dict:
    """Stresses (MPa) in the FS at the output torque of ``state`` and the Goodman safety
    factor of each place; the smallest is the design's."""
    from gearcad.core.deformation import make_model

    d = model.design
    inp = model.inputs
    fs = model.dims.flexspline
    E = inp.E_plane
    T = abs(state.torque)
    b = inp.contact.face_width
    dm = make_model(d)
    rim = rim_bending(dm, fs.rim_thickness, E)
    wall = rim_bending(dm, fs.wall_thickness, E)
    closed = closed_form_rim_stress(inp.contact.E1, inp.contact.nu1, fs.rim_thickness, d.w0,
                                    d.r_m, d.lobes)
    # tooth root: the largest tooth load over the WG angles, Lewis-type at the root line
    j = int(np.argmax(state.max_tooth))
    F = float(state.max_tooth[j])
    i = int(np.argmax(state.normal_force[:, j]))
    idx = (model.idx_l if state.torque < 0 else model.idx_r)[i, j]
    s_root = 2 * float(model.analysis.profile.flank_x(model.analysis.profile.y_root))
    M = F * float(model.path.root_moment_arm[idx])
    root = inp.Kt_root * 6 * M / (b * s_root**2)
    r_rim = d.r_m
    tau_rim = T / (2 * math.pi * r_rim**2 * fs.rim_thickness)
    rw = fs.r_bore + fs.wall_thickness / 2
    tau_wall = T / (2 * math.pi * rw**2 * fs.wall_thickness)
    # diaphragm: the wall cones by beta = w0 / L into it; its edge turns by beta without moving
    # axially (fixed-fixed strip, M = 4 E I beta / l); the torque shears it most at the hub
    L = fs.length - fs.face_width / 2 - fs.diaphragm_thickness / 2
    beta = d.w0 / L
    td = fs.diaphragm_thickness
    r_h = fs.hub_diameter / 2 if fs.type == "cup" else fs.hub_bore_diameter / 2
    span = abs(rw - r_h)
    dia_bend = 2 * E * td * beta / span          # at the wall edge; half of it at the hub
    tau_dia = T / (2 * math.pi * min(r_h, rw) ** 2 * td)          # at the inner edge
    tau_dia_out = T / (2 * math.pi * max(r_h, rw) ** 2 * td)      # at the outer edge
    Se, Su = inp.endurance, inp.ultimate
    # tooth root: rim bending (fully reversed) plus the pulsating tooth-root stress
    a_root = inp.Kt_rim * rim["amplitude"] + root / 2
    m_root = math.hypot(inp.Kt_rim * rim["mean"] + root / 2, math.sqrt(3) * tau_rim)
    m_wall = math.hypot(wall["mean"], math.sqrt(3) * tau_wall)
    # the diaphragm's two edges: the wall edge (full bending, least shear) and the hub edge
    # (half the bending for a cup, the largest shear); the worse of the two
    a_in = dia_bend / 2 if fs.type == "cup" else dia_bend
    a_out = dia_bend if fs.type == "cup" else dia_bend / 2
    edges = [(a_in, math.sqrt(3) * tau_dia), (a_out, math.sqrt(3) * tau_dia_out)]
    a_dia, m_dia = min(edges, key=lambda e: goodman(e[0], e[1], inp.endurance, inp.ultimate))
    places = {
        "tooth_root": {"amplitude": a_root, "mean": m_root,
                       "safety_factor": goodman(a_root, m_root, Se, Su)},
        "wall": {"amplitude": wall["amplitude"], "mean": m_wall,
                 "safety_factor": goodman(wall["amplitude"], m_wall, Se, Su)},
        "diaphragm": {"amplitude": a_dia, "mean": m_dia,
                      "safety_factor": goodman(a_dia, m_dia, Se, Su)},
    }
    worst = min(places, key=lambda k: places[k]["safety_factor"])
    sf = places[worst]["safety_factor"]
    peak = max(rim["max"] * inp.Kt_rim + root, dia_bend + math.sqrt(3) * tau_dia_out,
               dia_bend / 2 + math.sqrt(3) * tau_dia)
    return {"torque_Nm": T * 1e-3,
            "rim_bending": rim["amplitude"], "rim_bending_mean": rim["mean"],
            "rim_bending_closed_form": closed, "rim_thickness_mm": fs.rim_thickness,
            "wall_bending": wall["amplitude"], "tooth_root": root,
            "tooth_root_load_N": F, "tooth_root_thickness_mm": s_root,
            "wall_shear": tau_wall, "rim_shear": tau_rim, "diaphragm_bending": dia_bend,
            "diaphragm_shear": tau_dia, "places": places, "critical": worst,
            "safety_factor": sf, "target": inp.target,
            "yield_margin": inp.yield_ / peak if peak > 0 else math.inf,
            "material": {"name": inp.material, "ultimate_MPa": Su, "yield_MPa": inp.yield_,
                         "endurance_limit_MPa": Se}}


# ---------------------------------------------------------------------------------------------
# the whole study


DEFAULT_SPEEDS_RPM = (500.0, 1000.0, 2000.0, 3500.0)
DEFAULT_TORQUE_FRACTIONS = (0.1, 0.25, 0.5, 0.75, 1.0)


@dataclass(frozen=True)
class LoadedResult:
    name: str
    inputs: LoadInputs
    model: LoadModel = field(repr=False)
    curve: dict = field(repr=False)
    K: tuple                     # K1, K2, K3, N mm/rad
    lost_motion: float           # rad
    twist_rated: float           # rad
    torques: np.ndarray          # N m
    speeds: np.ndarray           # rpm
    states: dict = field(repr=False)      # torque N m -> MeshState
    efficiency: list = field(default_factory=list)   # rows (dicts)
    stress: dict = field(default_factory=dict)       # at the rated torque
    dominant: str = ""
    warnings: tuple = ()


def loaded(analysis, gaps, dims, torques_Nm=None, speeds_rpm=None,
           inputs: LoadInputs | None = None) -> LoadedResult:
    """Load sharing, stiffness, lost motion, efficiency and FS stress of ``analysis.design``
    (``gaps``: its gap map, ``dims``: its part dimensions)."""
    inp = inputs or load_inputs(analysis.design, dims)
    if torques_Nm is None:
        torques_Nm = [f * inp.rated * 1e-3 for f in DEFAULT_TORQUE_FRACTIONS]
    torques = check_torques(torques_Nm, inp)
    speeds = check_speeds(DEFAULT_SPEEDS_RPM if speeds_rpm is None else speeds_rpm)
    model = LoadModel(analysis, gaps, dims, inp)
    curve = twist_curve(model)
    K = three_slope(curve["torque"], curve["twist"], inp.T1, inp.T2, inp.rated)
    lm_T = 0.04 * inp.rated
    lost = float(np.mean(model.twist(lm_T)["total"] - model.twist(-lm_T)["total"]))
    states = {float(t): model.state(t * 1e3) for t in torques}
    rated_state = model.state(inp.rated)
    eff = [efficiency_point(model, states[float(t)], v) for v in speeds for t in torques]
    stress = fs_stress(model, rated_state)
    parts = {k: float(np.interp(inp.rated, curve["torque"], v))
             for k, v in curve["parts"].items() if k != "total"}
    dominant = max(parts, key=lambda k: abs(parts[k]))
    warnings = []
    if stress["safety_factor"] < inp.target:
        warnings.append(f"FS fatigue: Goodman safety factor {stress['safety_factor']:.2f} at the "
                        f"rated torque ({stress['critical'].replace('_', ' ')}) is below the "
                        f"target {inp.target:g}")
    if stress["yield_margin"] < 1:
        warnings.append(f"FS yields at the rated torque: peak stress over the yield strength "
                        f"{1 / stress['yield_margin']:.3f}")
    return LoadedResult(name=analysis.design.name, inputs=inp, model=model, curve=curve, K=K,
                        lost_motion=lost, twist_rated=float(np.interp(inp.rated, curve["torque"],
                                                                      curve["twist"])),
                        torques=torques, speeds=speeds, states=states, efficiency=eff,
                        stress=stress, dominant=dominant, warnings=tuple(warnings))


def tooth_table(result: LoadedResult, torque_Nm: float | None = None) -> list[dict]:
    """Per WG angle at ``torque_Nm`` (default the largest given): teeth carrying load, the
    largest tooth load and the Hertz pressure and EHL film under it (at ``[contact]
    wg_speed_rpm``)."""
    from gearcad.engineering.contact import contact_at

    m = result.model
    t = max(result.states) if torque_Nm is None else float(torque_Nm)
    st = result.states.get(t) or m.state(t * 1e3)
    p = m.path
    c = result.inputs.contact
    rows = []
    for j in range(m.angles):
        i = int(np.argmax(st.normal_force[:, j]))
        k = m.idx_r[i, j]
        R = p.R[k] if np.isfinite(p.R[k]) else 1e3
        q = contact_at(st.max_tooth[j], R, abs(p.entrain[k]) * c.omega, c)
        rows.append({"theta_rad": float(m.gaps.theta[j]), "teeth_loaded": int(st.teeth_loaded[j]),
                     "max_tooth_load_N": float(st.max_tooth[j]), "max_tooth": int(st.max_index[j]),
                     "p0_MPa": float(q["p0"]), "a_mm": float(q["a"]),
                     "h_min_um": float(q["h_min"] * 1e3), "film_ratio": float(q["film_ratio"])})
    return rows


def loaded_section(result: LoadedResult) -> dict:
    """The report's "loaded" data (report.json fields ``torsional_stiffness_Nm_per_rad``,
    ``lost_motion_arcmin``, ``efficiency``, ``fs_stress_MPa`` and the rest), strict-JSON
    ready after :func:`gearcad.files.outputs.finite_json`."""
    r = result
    inp = r.inputs
    m = r.model
    s = m.series
    cv = r.curve
    st = r.states[max(r.states)]
    eff = {"speeds_rpm": [float(v) for v in r.speeds],
           "torques_Nm": [float(t) for t in r.torques],
           # r.efficiency runs over the speeds, and for each over the torques
           "table": [[r.efficiency[i * len(r.torques) + j]["efficiency"]
                      for j in range(len(r.torques))] for i in range(len(r.speeds))],
           "points": r.efficiency,
           "friction_model": inp.friction_model}
    share = {k: float(np.interp(inp.rated, cv["torque"], v) / r.twist_rated)
             for k, v in cv["parts"].items() if k != "total"}
    return {
        "name": r.name,
        "rated_torque_Nm": inp.rated * 1e-3,
        "torsional_stiffness_Nm_per_rad": {"K1": r.K[0] * 1e-3, "K2": r.K[1] * 1e-3,
                                           "K3": r.K[2] * 1e-3, "T1_Nm": inp.T1 * 1e-3,
                                           "T2_Nm": inp.T2 * 1e-3},
        "lost_motion_arcmin": r.lost_motion / ARCMIN,
        "twist_at_rated_arcmin": r.twist_rated / ARCMIN,
        "twist_share_at_rated": share,
        "dominant_compliance": r.dominant,
        "series_stiffness_Nm_per_rad": {"wall": s.K_wall * 1e-3, "diaphragm": s.K_diaphragm * 1e-3,
                                        "circular_spline": s.K_cs * 1e-3},
        "wg_ring_force_N": s.ring_force,
        "tooth_compliance": m.path.compliance,
        "twist_curve": {"torque_Nm": [float(t) * 1e-3 for t in cv["torque_cycle"]],
                        "twist_arcmin": [float(v) / ARCMIN for v in cv["twist_cycle"]]},
        "load_sharing": {"torque_Nm": st.torque * 1e-3, "per_angle": tooth_table(r),
                         "teeth_loaded_min": int(st.teeth_loaded.min()),
                         "teeth_loaded_max": int(st.teeth_loaded.max()),
                         "max_tooth_load_N": float(st.max_tooth.max())},
        "efficiency": eff,
        "fs_stress_MPa": r.stress,
        "inputs": inp.as_dict(),
        "warnings": list(r.warnings),
    }


def summary_text(result: LoadedResult) -> str:
    d = loaded_section(result)
    k = d["torsional_stiffness_Nm_per_rad"]
    st = d["fs_stress_MPa"]
    ls = d["load_sharing"]
    lines = [f"{d['name']}: loaded behaviour (rated torque {d['rated_torque_Nm']:.4g} N m)",
             f"  torsional stiffness K1 {k['K1']:.3g}  K2 {k['K2']:.3g}  K3 {k['K3']:.3g} N m/rad"
             f"  (T1 {k['T1_Nm']:.3g}, T2 {k['T2_Nm']:.3g} N m)",
             f"  twist at rated {d['twist_at_rated_arcmin']:.3f} arcmin, lost motion (+-4 %) "
             f"{d['lost_motion_arcmin']:.3f} arcmin; dominant compliance: "
             f"{d['dominant_compliance']} ("
             + ", ".join(f"{n} {v:.0%}" for n, v in d["twist_share_at_rated"].items()) + ")",
             f"  load sharing at {ls['torque_Nm']:.4g} N m: {ls['teeth_loaded_min']}-"
             f"{ls['teeth_loaded_max']} teeth loaded, largest tooth load "
             f"{ls['max_tooth_load_N']:.4g} N",
             "  efficiency (rows: input rpm; columns: output torque, N m)",
             "    rpm    " + "".join(f"{t:>8.3g}" for t in d["efficiency"]["torques_Nm"])]
    for v, row in zip(d["efficiency"]["speeds_rpm"], d["efficiency"]["table"]):
        lines.append(f"    {v:<7.5g}" + "".join(f"{e:>8.1%}" for e in row))
    lines.append(f"  FS stress at rated, MPa: rim bending {st['rim_bending']:.4g} (closed form "
                 f"{st['rim_bending_closed_form']:.4g}), tooth root {st['tooth_root']:.4g}, wall "
                 f"shear {st['wall_shear']:.4g}, diaphragm bending {st['diaphragm_bending']:.4g}"
                 f" / shear {st['diaphragm_shear']:.4g}")
    lines.append(f"  Goodman safety factor {st['safety_factor']:.2f} ({st['critical']}; target "
                 f"{st['target']:g}; {st['material']['name']})")
    lines += [f"  warning: {w}" for w in d["warnings"]]
    return "\n".join(lines)


def plot_loaded(result: LoadedResult, path):
    """The loaded behaviour on one PNG: twist curve with its three-slope fit, load per tooth
    at the rated torque, efficiency against torque at each speed, stresses and safety."""
    from gearcad.pictures.figures import new_figure, save_figure

    r = result
    inp = r.inputs
    cv = r.curve
    fig = new_figure((11, 8.5), 120)        # laid out at the resolution it is saved at
    ax = fig.subplots(2, 2)
    a = ax[0, 0]
    a.plot(cv["torque"] * 1e-3, cv["twist"] / ARCMIN, "k-", label="model (mean over WG angles)")
    K1, K2, K3 = r.K
    T = np.array([0, inp.T1, inp.T2, inp.rated])
    th = np.cumsum([0, inp.T1 / K1, (inp.T2 - inp.T1) / K2, (inp.rated - inp.T2) / K3])
    a.plot(T * 1e-3, th / ARCMIN, "r--", label=f"K1 {K1 * 1e-3:.3g}, K2 {K2 * 1e-3:.3g}, "
                                                f"K3 {K3 * 1e-3:.3g} N m/rad")
    for name, v in cv["parts"].items():
        if name not in ("total",):
            a.plot(cv["torque"] * 1e-3, v / ARCMIN, lw=0.8, label=name)
    a.set_xlabel("output torque, N m")
    a.set_ylabel("twist, arcmin")
    a.legend(fontsize=7)
    a.set_title("torsional stiffness")
    a = ax[0, 1]
    st = r.model.state(inp.rated)
    teeth = np.asarray(r.model.gaps.teeth)
    for j in np.linspace(0, r.model.angles - 1, min(4, r.model.angles)).astype(int):
        a.plot(teeth, st.normal_force[:, j], ".-", ms=3, lw=0.7,
               label=f"WG {math.degrees(r.model.gaps.theta[j]):.2f} deg")
    a.set_xlabel("FS tooth")
    a.set_ylabel("normal tooth load, N")
    a.set_title(f"load per tooth at {inp.rated * 1e-3:.3g} N m")
    a.legend(fontsize=7)
    a = ax[1, 0]
    for v in r.speeds:
        pts = sorted((e["torque_Nm"], e["efficiency"]) for e in r.efficiency
                     if e["speed_rpm"] == v)
        a.plot([p[0] for p in pts], [100 * p[1] for p in pts], "o-", ms=3, label=f"{v:g} rpm")
    a.set_xlabel("output torque, N m")
    a.set_ylabel("efficiency, %")
    a.set_title("efficiency")
    a.legend(fontsize=7)
    a = ax[1, 1]
    s = r.stress
    names = ["rim_bending", "tooth_root", "wall_shear", "diaphragm_bending", "diaphragm_shear"]
    a.bar(range(len(names)), [s[n] for n in names], color="0.6")
    a.set_xticks(range(len(names)), [n.replace("_", "\n") for n in names], fontsize=7)
    a.set_ylabel("MPa")
    a.set_title(f"FS stress at rated: Goodman SF {s['safety_factor']:.2f} ({s['critical']}), "
                f"target {s['target']:g}", fontsize=9)
    fig.tight_layout()
    return save_figure(fig, path, dpi=120)

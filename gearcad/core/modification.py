"""Tooth modifications of the flexspline: backlash allowance, tip relief and an axial law.

The CS is the one designed for the nominal tooth at the nominal ``w0``; every modification is
made on the FS tooth, section by section along the face width, so that the exact 2D clearance
engine evaluates each axial section exactly (docs/theory.md, "Tooth modifications"):

- **radial shift** ``x`` (mm, negative towards the gear axis): the whole tooth form, root line
  included, moves along the tooth axis relative to the neutral line, i.e. ``ds -> ds + x``
  with the neutral radius ``r_m`` unchanged (the FS tip and root radii change by ``x``);
- **thinning** ``t`` (mm, positive thinner): both flanks offset along their normal into the
  material, i.e. the arc radii change with the same centres, ``rho_a -> rho_a - t``,
  ``rho_f -> rho_f + t`` (the straight piece BC moves with them; the tooth stays G1);
- **tip relief** ``(amount, length)``: the tip corner A is cut by a straight chamfer from the
  point of the convex arc ``length`` (arc length) below A to the point of the tip line that
  lies ``amount`` inside the unmodified flank (:class:`ModifiedProfile`).

The backlash allowance is a thinning of every section (the FS tooth thinned, the CS space as
designed). The axial law gives the shift and the thinning as a function of the distance
``zeta`` from the nominal section (``zeta > 0`` towards the front, the open end of the cup):
on each side of the nominal section the value grows from zero to its end value
``gradient * zeta_end``, linearly (``"linear"``: a taper on each half, one straight taper
across the face when the two halves' gradients are opposite) or with the square of the
distance (``"crowned"``). Template values are micrometres (and micrometres per mm); here
everything is mm.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from gearcad.core.errors import DesignError
from gearcad.core.geometry2d import Arc, Line, mirror_chain
from gearcad.core.profile import ToothProfile
from gearcad.core.schema import flexspline_axial

if TYPE_CHECKING:       # annotations only: the design validates its modification through here
    from gearcad.core.design import Design, ToothParams

UM = 1e-3   # mm per micrometre

AXIAL_LAWS = ("none", "auto", "linear", "crowned")


@dataclass(frozen=True)
class AxialLaw:
    """Radial shift and thinning along the face width, mm and mm per mm (module docstring)."""

    shape: str = "linear"            # "linear" | "crowned"
    shift_front: float = 0.0         # mm per mm of distance towards the front end
    shift_rear: float = 0.0          # mm per mm towards the rear end
    thinning_front: float = 0.0
    thinning_rear: float = 0.0
    zeta_front: float = 0.0          # distance of the front end face from the nominal section
    zeta_rear: float = 0.0           # distance of the rear end face (positive number)

    def _value(self, zeta, g_front, g_rear):
        zeta = np.asarray(zeta, dtype=float)
        front = zeta >= 0
        g = np.where(front, g_front, g_rear)
        end = np.where(front, self.zeta_front, self.zeta_rear)
        a = np.abs(zeta)
        if self.shape == "crowned":
            with np.errstate(invalid="ignore", divide="ignore"):
                v = np.where(end > 0, g * a * a / np.where(end > 0, end, 1.0), 0.0)
        else:
            v = g * a
        return v

    def shift(self, zeta):
        return self._value(zeta, self.shift_front, self.shift_rear)

    def thinning(self, zeta):
        return self._value(zeta, self.thinning_front, self.thinning_rear)

    @property
    def end_values(self) -> dict:
        """Shift and thinning at the two end faces, mm."""
        return {"shift_front": self.shift_front * self.zeta_front,
                "shift_rear": self.shift_rear * self.zeta_rear,
                "thinning_front": self.thinning_front * self.zeta_front,
                "thinning_rear": self.thinning_rear * self.zeta_rear}

    def taper_angles_deg(self) -> dict:
        """The taper angles a hob or shaper is set to: the slope of the tip (and root) cone
        of each half against the axis, degrees (crowned: the slope at the end face)."""
        k = 2.0 if self.shape == "crowned" else 1.0
        return {"front": math.degrees(math.atan(k * self.shift_front)),
                "rear": math.degrees(math.atan(k * self.shift_rear))}

    def as_dict(self) -> dict:
        e = self.end_values
        return {"shape": self.shape,
                "shift_front_um_per_mm": self.shift_front / UM,
                "shift_rear_um_per_mm": self.shift_rear / UM,
                "thinning_front_um_per_mm": self.thinning_front / UM,
                "thinning_rear_um_per_mm": self.thinning_rear / UM,
                "zeta_front_mm": self.zeta_front, "zeta_rear_mm": self.zeta_rear,
                **{k + "_um": v / UM for k, v in e.items()},
                "taper_angle_deg": self.taper_angles_deg()}


@dataclass(frozen=True)
class Modification:
    """The template's ``[modification]`` section in mm (module docstring)."""

    backlash_allowance: float = 0.0
    tip_relief: float = 0.0
    tip_relief_length: float = 0.0
    axial: str = "none"
    law: AxialLaw = AxialLaw()
    nominal_z: float = 0.0           # axial position of the nominal section, from the front
    face_width: float = 0.0
    #: False for ``axial = "auto"`` until its law is computed (gearcad.checks.axial)
    resolved: bool = True

    @property
    def any(self) -> bool:
        return bool(self.backlash_allowance or self.tip_relief or self.axial != "none")

    def zeta(self, z):
        """Distance from the nominal section towards the front of axial positions ``z``
        (measured from the front end face, as the solids place the rim: z = 0 .. b)."""
        return self.nominal_z - np.asarray(z, dtype=float)

    def section(self, zeta: float, law: AxialLaw | None = None) -> tuple[float, float]:
        """(radial shift, thinning) of the section at ``zeta``, allowance included, mm."""
        law = self.law if law is None else law
        return (float(law.shift(zeta)), self.backlash_allowance + float(law.thinning(zeta)))

    def as_dict(self) -> dict:
        return {"backlash_allowance_um": self.backlash_allowance / UM,
                "backlash_allowance_on": "FS tooth thinned (normal offset of both flanks)",
                "tip_relief_um": self.tip_relief / UM,
                "tip_relief_length_um": self.tip_relief_length / UM,
                "axial": self.axial, "nominal_section_z_mm": self.nominal_z,
                "face_width_mm": self.face_width,
                "law": self.law.as_dict()}


def modification_of(design: Design) -> Modification:
    """The design's modification, validated against its tooth (one-line errors)."""
    sec = (design.parts or {}).get("modification") or {}
    if not sec:
        return Modification()
    b, _ = flexspline_axial(design)
    nominal_z = b / 2     # the coning model's nominal w0 acts mid-face
    law = AxialLaw(shape="crowned" if sec.get("axial") == "crowned" else "linear",
                   shift_front=sec.get("shift_front", 0.0) * UM,
                   shift_rear=sec.get("shift_rear", 0.0) * UM,
                   thinning_front=sec.get("thinning_front", 0.0) * UM,
                   thinning_rear=sec.get("thinning_rear", 0.0) * UM,
                   zeta_front=nominal_z, zeta_rear=b - nominal_z)
    mod = Modification(backlash_allowance=sec.get("backlash_allowance", 0.0) * UM,
                       tip_relief=sec.get("tip_relief", 0.0) * UM,
                       tip_relief_length=sec.get("tip_relief_length", 0.0) * UM,
                       axial=sec.get("axial", "none"),
                       law=law if sec.get("axial") in ("linear", "crowned") else AxialLaw(
                           zeta_front=nominal_z, zeta_rear=b - nominal_z),
                       nominal_z=nominal_z, face_width=b,
                       resolved=sec.get("axial", "none") != "auto")
    validate(design, mod)
    return mod


def with_law(mod: Modification, law: AxialLaw) -> Modification:
    return replace(mod, law=law)


# ---------------------------------------------------------------------------------------------
# the modified tooth of one section


def section_tooth(tooth: ToothParams, shift: float, thinning: float) -> ToothParams:
    """The tooth parameters of a section shifted radially by ``shift`` and thinned by
    ``thinning`` (module docstring); the arc centres relative to the root line stay."""
    return replace(tooth, ds=tooth.ds + shift, rho_a=tooth.rho_a - thinning,
                   rho_f=tooth.rho_f + thinning)


def tooth_problem(module: float, tooth: ToothParams) -> str | None:
    """Why a modified tooth is not a tooth (None if it is)."""
    t = tooth
    if t.ds <= 0:
        return f"the root line falls to the neutral line (ds = {t.ds * 1e3:.2f} um)"
    if t.rho_a <= t.ha + t.Xa:
        return (f"the convex arc no longer reaches the tip (rho_a = {t.rho_a:.6g} mm <= "
                f"ha + Xa = {t.ha + t.Xa:.6g} mm)")
    alpha_a = math.asin((t.ha + t.Xa) / t.rho_a)
    if alpha_a <= t.delta_L:
        return "the convex arc vanishes (tip angle below delta_L)"
    tip_half = -t.la + t.rho_a * math.cos(alpha_a)
    if tip_half <= 0:
        return f"the tooth tip is {2 * tip_half * 1e3:.2f} um wide (thinner than zero)"
    return None


def validate(design: Design, mod: Modification) -> None:
    """One-line errors naming the key and the limit."""
    th, m = design.tooth, design.module
    if mod.tip_relief or mod.tip_relief_length:
        if not (mod.tip_relief > 0 and mod.tip_relief_length > 0):
            raise DesignError("modification.tip_relief and tip_relief_length: give both > 0 "
                              "(or neither)")
    ends = [(+1, mod.law.zeta_front), (-1, mod.law.zeta_rear)]
    for side, zeta in ends:
        shift, thin = mod.section(side * zeta)
        tooth = section_tooth(th, shift, thin)
        prob = tooth_problem(m, tooth)
        if prob:
            where = "front" if side > 0 else "rear"
            key = ("backlash_allowance" if not mod.law.end_values[f"thinning_{where}"]
                   and not mod.law.end_values[f"shift_{where}"] else
                   f"thinning_{where}" if mod.law.end_values[f"thinning_{where}"]
                   else f"shift_{where}")
            raise DesignError(f"modification.{key}: at the {where} end face {prob}")
        if mod.tip_relief:
            prof = ToothProfile.from_params(tooth, m)
            if mod.tip_relief_length >= prof.l1:
                raise DesignError(
                    f"modification.tip_relief_length = {mod.tip_relief_length / UM:g} um: must "
                    f"be shorter than the tip arc (convex arc AB, {prof.l1 / UM:.1f} um at the "
                    f"{'front' if side > 0 else 'rear'} end)")
            limit = _relief_amount_limit(prof)
            if mod.tip_relief >= limit:
                raise DesignError(f"modification.tip_relief = {mod.tip_relief / UM:g} um: must "
                                  f"be below {limit / UM:.1f} um (half the tip width)")


def _relief_amount_limit(prof: ToothProfile) -> float:
    return prof.A[0] * math.sin(prof.alpha_a)


# ---------------------------------------------------------------------------------------------
# the profile of a modified section


@dataclass(frozen=True)
class ModifiedProfile(ToothProfile):
    """A :class:`ToothProfile` of a modified section. With a tip relief, ``A`` is the start of
    the relief on the convex arc (the flank below it is the unrelieved one), ``tip_corner``
    the end of the chamfer on the tip line; without one, ``tip_corner`` is ``A``."""

    tip_corner: tuple[float, float] | None = None
    shift: float = 0.0
    thinning: float = 0.0
    relief: tuple[float, float] = (0.0, 0.0)     # (amount, length), mm

    @classmethod
    def of_section(cls, tooth: ToothParams, module: float, shift: float = 0.0,
                   thinning: float = 0.0, relief: tuple[float, float] = (0.0, 0.0)
                   ) -> "ModifiedProfile":
        base = ToothProfile.from_params(section_tooth(tooth, shift, thinning), module)
        fields = {k: getattr(base, k) for k in ToothProfile.__dataclass_fields__}
        amount, length = relief
        if amount <= 0 or length <= 0:
            return cls(**fields, tip_corner=base.A, shift=shift, thinning=thinning)
        th = base.tooth
        # relief start A1 on the convex arc, `length` below A
        ang = base.alpha_a - length / th.rho_a
        a1 = (base.Oa[0] + th.rho_a * math.cos(ang), base.Oa[1] + th.rho_a * math.sin(ang))
        # chamfer end on the tip line, `amount` inside the unrelieved convex arc
        dy = base.y_tip - base.Oa[1]
        x2 = base.Oa[0] + math.sqrt((th.rho_a - amount) ** 2 - dy * dy)
        fields.update(A=a1, l1=base.l1 - length, alpha_a=ang)
        fields["l2"] = base.l2 - length
        fields["l3"] = base.l3 - length
        return cls(**fields, tip_corner=(x2, base.y_tip), shift=shift, thinning=thinning,
                   relief=(amount, length))

    @property
    def relieved(self) -> bool:
        return self.relief[0] > 0

    def flank_x(self, y) -> np.ndarray:
        x = super().flank_x(y)
        if not self.relieved:
            return x
        y = np.asarray(y, dtype=float)
        (x1, y1), (x2, y2) = self.A, self.tip_corner
        on = y > y1
        xc = x1 + (np.clip(y, y1, y2) - y1) * (x2 - x1) / (y2 - y1)
        return np.where(on, xc, x)

    def flank_chain(self) -> list:
        """Tip corner to root: the chamfer (with a relief), convex arc, BC, concave arc. The
        clearance engine and the solids read the chamfer from :meth:`relief_line`; this chain
        keeps the three pieces of the unrelieved flank below it."""
        return super().flank_chain()

    def relief_line(self):
        """The chamfer of the tip relief, tip corner -> A (None without a relief)."""
        return Line(self.tip_corner, self.A) if self.relieved else None

    def full_chain(self) -> list:
        """The right flank from the tip corner (chamfer included) to the root D."""
        rl = self.relief_line()
        return ([rl] if rl is not None else []) + super().flank_chain()

    def tooth_chain(self) -> list:
        right = self.full_chain()
        left = mirror_chain(right)
        return left + [Line(left[-1].end, right[0].start)] + right

    def signed_distance(self, x, y) -> np.ndarray:  # pragma: no cover - not used by the checks
        raise NotImplementedError("signed_distance of a relieved profile")


def section_profile(design: Design, mod: Modification, zeta: float,
                    law: AxialLaw | None = None) -> ModifiedProfile:
    """The profile of the section at ``zeta`` (mm from the nominal section towards the front)."""
    shift, thin = mod.section(zeta, law)
    return ModifiedProfile.of_section(design.tooth, design.module, shift, thin,
                                      (mod.tip_relief, mod.tip_relief_length))


def coning_factor(design: Design, zeta, cup_length: float | None = None) -> np.ndarray:
    """The linear coning model's factor on ``w0`` at ``zeta`` (gearcad.checks.coning): the
    deformation grows with the distance from the diaphragm, nominal mid-face."""
    b, L = flexspline_axial(design)
    L = cup_length or L
    mid = L - b / 2
    return (mid + np.asarray(zeta, dtype=float)) / mid


__all__ = ["AXIAL_LAWS", "AxialLaw", "Modification", "ModifiedProfile", "coning_factor",
           "modification_of", "section_profile", "section_tooth", "tooth_problem", "UM", "Arc"]

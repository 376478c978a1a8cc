"""Template -> validated, frozen design (docs/theory.md sections 1-3).

A template is a TOML file, one design per file. Lengths are mm; angles are given in degrees in
the template (keys ending in ``_deg``) and converted to radians here: everything inside gearcad
works in radians.

Every key of every section is declared in :mod:`gearcad.core.schema`.
"""

from __future__ import annotations

import copy
import math
import re
from dataclasses import dataclass, field, replace
from typing import Any

from gearcad.core.errors import DesignError
from gearcad.core.schema import SECTIONS, Key, flexspline_axial  # noqa: F401 (re-exported)

def all_sections() -> dict[str, dict[str, Key]]:
    return SECTIONS


def _where(section: str, key: str) -> str:
    return f"{section}.{key}" if section else key


def _shown(value: Any, limit: int = 60) -> str:
    """``repr(value)``, cut to ``limit`` characters (a message stays one readable line)."""
    text = repr(value)
    if len(text) > limit:
        text = text[:limit - 3] + "..."
    return text.replace("\n", "\\n")


def _coerce(section: str, key: str, spec: Key, value: Any) -> Any:
    where = _where(section, key)
    if spec.kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise DesignError(f"{where} = {_shown(value)}: must be a number")
        try:
            value = float(value)
        except OverflowError:
            raise DesignError(f"{where}: {len(str(value))}-digit integer, too large a number"
                              ) from None
        if not math.isfinite(value):
            raise DesignError(f"{where} = {_shown(value)}: must be finite")
    elif spec.kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise DesignError(f"{where} = {_shown(value)}: must be an integer")
    elif spec.kind is bool:
        if not isinstance(value, bool):
            raise DesignError(f"{where} = {_shown(value)}: must be true or false")
    elif spec.kind is str:
        if not isinstance(value, str) or not value:
            raise DesignError(f"{where} = {_shown(value)}: must be a non-empty string")
    if spec.check is not None:
        problem = spec.check(value)
        if problem:
            raise DesignError(f"{where} = {_shown(value)}: {problem}")
    return value


def parse_sections(raw: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """Check every key of a parsed template against the key tables; fill defaults."""
    sections = all_sections()
    out: dict[str, dict[str, Any]] = {name: {} for name in sections}
    for top_key, top_val in raw.items():
        if isinstance(top_val, dict):
            if top_key not in sections or top_key == "":
                raise DesignError(f"[{top_key}]: unknown section (known: "
                                  + ", ".join(s for s in sections if s) + ")")
        elif top_key not in sections[""]:
            raise DesignError(f"{top_key}: unknown key")
    for sec, keys in sections.items():
        given = raw if sec == "" else raw.get(sec, {})
        for key, val in given.items():
            if sec == "" and isinstance(val, dict):
                continue
            if key not in keys:
                raise DesignError(f"{_where(sec, key)}: unknown key (known: "
                                  + ", ".join(keys) + ")")
            out[sec][key] = _coerce(sec, key, keys[key], val)
        for key, spec in keys.items():
            if key not in out[sec]:
                if spec.required:
                    raise DesignError(f"{_where(sec, key)}: missing required key")
                out[sec][key] = spec.default
    return out


# ---------------------------------------------------------------------------------------------
# the design


@dataclass(frozen=True)
class ToothParams:
    """FS double-circular-arc tooth in the tooth frame S1 (docs/theory.md section 2), mm and rad."""

    ha: float
    h: float
    ds: float
    rho_a: float
    rho_f: float
    la: float
    Xa: float
    lf: float
    Xf: float
    delta_L: float
    hl: float

    @property
    def hf(self) -> float:
        return self.h - self.ha


@dataclass(frozen=True)
class Design:
    """A validated design. ``parts`` holds the raw, validated part-dimension sections."""

    name: str
    module: float
    z1: int
    z2: int
    model: str
    lobes: int
    w0: float
    preserve_neutral_length: bool
    tooth: ToothParams
    g1_tolerance: float
    root_clearance: float
    cs_tip_radius: float | None
    max_arc_gap: float
    offsets_derived: bool = False
    g1_report: dict = field(default_factory=dict)
    parts: dict = field(default_factory=dict)
    source: str = field(default="", compare=False)
    template: dict = field(default_factory=dict, repr=False)

    # -- construction ---------------------------------------------------------------------------
    @classmethod
    def from_dict(cls, template: dict, source: str = "",
                  derive_offsets: bool | None = None) -> "Design":
        """Validate a template given as a dict (the parsed TOML: sections as nested dicts)."""
        return design_from_dict(template, source=source, derive_offsets=derive_offsets)

    def to_dict(self) -> dict:
        """The template this design was made from (a copy): ``from_dict(d.to_dict()) == d``."""
        return copy.deepcopy(self.template)

    def replace(self, **changes) -> "Design":
        """A new, validated design with template keys changed.

        A keyword is a top-level key (``name``), a section name with a dict of its keys
        (``tooth={"ha": 0.16}``), or a key that only one section has (``kappa=1.1``,
        ``z_circular_spline=162``). Lengths in mm, angles in degrees as in the template.
        """
        raw = copy.deepcopy(self.template)
        for key, value in changes.items():
            if key in SECTIONS and key and isinstance(value, dict):
                raw.setdefault(key, {}).update(copy.deepcopy(value))
                continue
            if key in SECTIONS[""]:
                raw[key] = value
                continue
            owners = [sec for sec, keys in SECTIONS.items() if sec and key in keys]
            if not owners:
                raise DesignError(f"{key}: unknown template key")
            if len(owners) > 1:
                raise DesignError(f"{key}: ambiguous, the key is in sections "
                                  + ", ".join(owners) + f" (pass {owners[0]}={{...}})")
            raw.setdefault(owners[0], {})[key] = value
        return design_from_dict(raw, source=self.source)

    @property
    def r_p1(self) -> float:
        return self.module * self.z1 / 2.0

    @property
    def r_p2(self) -> float:
        return self.module * self.z2 / 2.0

    @property
    def r_m(self) -> float:
        """Undeformed neutral radius r_m = r_p1 - hf - ds (docs/theory.md section 3)."""
        return self.r_p1 - self.tooth.hf - self.tooth.ds

    @property
    def ratio(self) -> float:
        return self.z1 / (self.z2 - self.z1)

    @property
    def pitch(self) -> float:
        return math.pi * self.module


def g1_residuals(m: float, t: ToothParams) -> tuple[float, float]:
    """(tangency miss, |BC| - hl), mm (docs/theory.md section 2, consistency)."""
    yp = t.hf + t.ds
    oa = (-t.la, yp - t.Xa)
    of = (math.pi * m / 2 + t.lf, yp + t.Xf)
    dx, dy = of[0] - oa[0], of[1] - oa[1]
    c, s = math.cos(t.delta_L), math.sin(t.delta_L)
    tangency = dx * c + dy * s - (t.rho_a + t.rho_f)
    bc = dx * s - dy * c
    return tangency, bc - t.hl


def derive_g1_offsets(m: float, t: ToothParams) -> ToothParams:
    """Move the concave centre Of (lf, Xf) so that BC is exactly the common tangent of length hl.

    Of = Oa + (rho_a + rho_f) (cos dL, sin dL) + hl (sin dL, -cos dL).
    """
    yp = t.hf + t.ds
    c, s = math.cos(t.delta_L), math.sin(t.delta_L)
    ofx = -t.la + (t.rho_a + t.rho_f) * c + t.hl * s
    ofy = yp - t.Xa + (t.rho_a + t.rho_f) * s - t.hl * c
    return replace(t, lf=ofx - math.pi * m / 2, Xf=ofy - yp)


def _check_tooth(m: float, t: ToothParams, tol: float, derived: bool) -> dict:
    if t.h <= t.ha:
        raise DesignError(f"tooth.h = {t.h}: must exceed tooth.ha = {t.ha} (dedendum > 0)")
    if t.ha + t.Xa > t.rho_a:
        raise DesignError(f"tooth.Xa = {t.Xa}: ha + Xa = {t.ha + t.Xa:.6g} must not exceed "
                          f"rho_a = {t.rho_a} (the convex arc does not reach the tip line)")
    if t.ha + t.Xa <= 0:
        raise DesignError(f"tooth.Xa = {t.Xa}: ha + Xa = {t.ha + t.Xa:.6g} must be > 0")
    alpha_a = math.asin((t.ha + t.Xa) / t.rho_a)
    if alpha_a <= t.delta_L:
        raise DesignError(f"tooth.delta_L_deg = {math.degrees(t.delta_L):.6g}: must be below the "
                          f"tip angle alpha_a = {math.degrees(alpha_a):.6g} deg (convex arc empty)")
    if t.Xf + t.hf > t.rho_f:
        raise DesignError(f"tooth.Xf = {t.Xf}: Xf + hf = {t.Xf + t.hf:.6g} must not exceed "
                          f"rho_f = {t.rho_f} (the concave arc does not reach the root line)")
    t_d = math.asin((t.Xf + t.hf) / t.rho_f) if t.Xf + t.hf > -t.rho_f else -math.pi / 2
    if t_d <= t.delta_L:
        raise DesignError(f"tooth.Xf = {t.Xf}: the concave arc ends at {math.degrees(t_d):.6g} deg,"
                          f" below delta_L (concave arc empty)")
    tangency, dbc = g1_residuals(m, t)
    if not derived:
        if abs(tangency) > tol:
            raise DesignError(f"tooth.lf = {t.lf}: the arcs miss a common tangent by "
                              f"{tangency:.3e} mm, limit tooth.g1_tolerance = {tol:g} mm "
                              f"(fix la/lf/Xa/Xf or set tooth.derive_offsets = true)")
        if abs(dbc) > tol:
            raise DesignError(f"tooth.hl = {t.hl}: the common tangent is {t.hl + dbc:.6f} mm long,"
                              f" off by {dbc:.3e} mm, limit tooth.g1_tolerance = {tol:g} mm "
                              f"(fix the offsets or set tooth.derive_offsets = true)")
    yp = t.hf + t.ds
    xa = -t.la + t.rho_a * math.cos(alpha_a)
    if xa <= 0:
        raise DesignError(f"tooth.la = {t.la}: the tip is {2 * xa:.6g} mm wide, must be > 0")
    xd = math.pi * m / 2 + t.lf - t.rho_f * math.cos(t_d)
    if xd >= math.pi * m / 2:
        raise DesignError(f"tooth.lf = {t.lf}: root point D at x1 = {xd:.6g} mm must lie inside "
                          f"half a pitch ({math.pi * m / 2:.6g} mm)")
    del yp
    return {"tangency_residual": tangency, "bc_length_residual": dbc}


def design_from_dict(raw: dict[str, Any], source: str = "", derive_offsets: bool | None = None
                     ) -> Design:
    sec = parse_sections(raw)
    check_name(sec[""]["name"])
    g, wg, th, cs = sec["gear"], sec["wave_generator"], sec["tooth"], sec["circular_spline"]
    m, z1, z2, n = g["module"], g["z_flexspline"], g["z_circular_spline"], wg["lobes"]
    if z2 <= z1:
        raise DesignError(f"gear.z_circular_spline = {z2}: must exceed z_flexspline = {z1}")
    if (z2 - z1) % n:
        raise DesignError(f"gear.z_circular_spline = {z2}: z2 - z1 = {z2 - z1} must be a "
                          f"multiple of wave_generator.lobes = {n}")
    if wg["model"] == "ellipse" and n != 2:
        raise DesignError(f"wave_generator.lobes = {n}: the ellipse model has exactly 2 lobes")
    tooth = ToothParams(ha=th["ha"], h=th["h"], ds=th["ds"], rho_a=th["rho_a"],
                        rho_f=th["rho_f"], la=th["la"], Xa=th["Xa"], lf=th["lf"], Xf=th["Xf"],
                        delta_L=math.radians(th["delta_L_deg"]), hl=th["hl"])
    derive = th["derive_offsets"] if derive_offsets is None else derive_offsets
    given_res = g1_residuals(m, tooth) if tooth.h > tooth.ha else (math.nan, math.nan)
    report = {"given_tangency_residual": given_res[0], "given_bc_length_residual": given_res[1]}
    if derive:
        derived = derive_g1_offsets(m, tooth)
        report.update({"delta_lf": derived.lf - tooth.lf, "delta_Xf": derived.Xf - tooth.Xf})
        tooth = derived
    report.update(_check_tooth(m, tooth, th["g1_tolerance"], derive))
    w0 = wg["w0"] if wg["w0"] is not None else wg["kappa"] * m * (z2 - z1) / 2.0
    r_m = m * z1 / 2 - tooth.hf - tooth.ds
    if w0 >= 0.05 * r_m:
        raise DesignError(f"wave_generator.w0 = {w0:.6g}: must be below 5 % of r_m "
                          f"({0.05 * r_m:.6g} mm)")
    if 2 * w0 < tooth.h * 0.25:
        pass  # shallow engagement is legal; analysis reports it
    root_clearance = cs["root_clearance"] if cs["root_clearance"] is not None else 0.15 * m
    parts = {k: v for k, v in sec.items() if k not in ("", "gear", "tooth")}
    design = Design(name=sec[""]["name"], module=m, z1=z1, z2=z2, model=wg["model"], lobes=n,
                  w0=w0, preserve_neutral_length=wg["preserve_neutral_length"], tooth=tooth,
                  g1_tolerance=th["g1_tolerance"], root_clearance=root_clearance,
                  cs_tip_radius=cs["tip_radius"], max_arc_gap=cs["max_arc_gap"],
                  offsets_derived=bool(derive),
                  g1_report=report, parts=parts, source=source, template=_template(raw, derive_offsets))
    if "modification" in raw:
        from gearcad.core.modification import modification_of

        modification_of(design)   # one-line errors for modifications the tooth cannot carry
    return design


def _template(raw: dict, derive_offsets: bool | None) -> dict:
    t = copy.deepcopy(raw)
    if derive_offsets is not None:
        t.setdefault("tooth", {})["derive_offsets"] = bool(derive_offsets)
    return t


#: a design or family-member name: one path component, at most 100 characters
NAME_RULE = re.compile(r"[A-Za-z0-9_-][A-Za-z0-9._-]{0,99}")
NAME_LIMIT = ("one path component of letters, digits, '.', '_' and '-', not starting with '.', "
              "at most 100 characters")


def check_name(name: Any, where: str = "name") -> str:
    """``name`` if it is a valid design or member name (it becomes a folder under the output
    root), else a one-line :class:`DesignError` naming ``where``."""
    if not isinstance(name, str) or not NAME_RULE.fullmatch(name):
        shown = repr(name) if not isinstance(name, str) or len(name) <= 60 \
            else repr(name[:57]) + "..."
        raise DesignError(f"{where} = {shown}: a name must be {NAME_LIMIT}")
    return name

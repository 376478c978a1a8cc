"""Resolved meshing-check settings: a CLI value, else the template's ``[check]`` value, else the
default (the keys are declared in :mod:`gearcad.core.schema`)."""

from __future__ import annotations

from dataclasses import dataclass

from gearcad.core.design import Design
from gearcad.core.errors import DesignError
from gearcad.core.schema import CHECK_DEFAULTS

PRINCIPLES = ("exact", "approximate")


@dataclass(frozen=True)
class CheckSettings:
    """Everything the check stages read. Lengths mm; ``coning_factors`` are w0 factors at the
    front, middle and rear sections, or None for the linear cup model."""

    angles: int
    angles_3d: int
    tessellation: float
    contact_tol: float
    backlash_teeth: int
    coning: bool
    coning_factors: tuple[float, float, float] | None
    cup_length: float | None
    cs_principle: str = "exact"
    #: the mesh check of the built parts (``[check] parts_check``; ``--no-3d`` turns it off)
    run_3d: bool = True
    samples: int = 1001
    #: axial sections of the mesh check (with ``coning`` false: the nominal section only)
    sections: int = 3
    #: mm: the penetration the verdict allows, from ``[check] allowed_penetration`` (um);
    #: None: the CS flank's deviation as built (:func:`gearcad.checks.pipeline.penetration_tolerance`)
    allowed_penetration: float | None = None
    #: the loaded behaviour at the rated torque (stiffness, load sharing, efficiency, FS
    #: stress: :func:`gearcad.checks.mesh_gaps.loaded_behaviour`) in the report; the main
    #: job turns it on
    loaded: bool = False


def backlash_teeth_limit(design: Design) -> int:
    """The most teeth the backlash table holds: teeth 0 .. z1/(2 lobes) from the major axis
    (the backlash is computed over one lobe; the other half mirrors it)."""
    return design.z1 // (2 * design.lobes) + 1


def resolve_settings(design: Design, cs_principle: str = "exact", run_3d: bool = True,
                     samples: int = 1001, coning=None, flags: dict | None = None,
                     **given) -> CheckSettings:
    """``given``: the CLI or API values (None: not given), as the ``[check]`` keys (units
    included: ``allowed_penetration`` in um). ``coning``: None (template or the linear cup
    model), False (skip) or three w0 factors (front, middle, rear). ``flags``: the name of
    each given value in an error message (the CLI's flags; else ``check.<key>``)."""
    tpl = (design.parts or {}).get("check", {}) or {}
    opt, names = {}, {}
    for k, v in CHECK_DEFAULTS.items():
        g = given.get(k)
        opt[k] = g if g is not None else (tpl.get(k) if tpl.get(k) is not None else v)
        names[k] = (flags or {}).get(k, f"check.{k}") if g is not None else f"check.{k}"
    bad = given.keys() - CHECK_DEFAULTS.keys()
    if bad:
        raise DesignError(f"{sorted(bad)[0]}: unknown check setting (known: "
                          + ", ".join(CHECK_DEFAULTS) + ")")
    f = tuple(coning) if isinstance(coning, (tuple, list)) else None
    if f is None and any(tpl.get(f"coning_{s}") is not None for s in ("front", "middle", "rear")):
        f = tuple(tpl.get(f"coning_{s}") or 1.0 for s in ("front", "middle", "rear"))
    if coning is False:
        opt["coning"] = False
    if opt["angles"] < 3:
        raise DesignError(f"{names['angles']} = {opt['angles']}: must be >= 3")
    if opt["sections"] < 1 or opt["sections"] > 101:
        raise DesignError(f"{names['sections']} = {opt['sections']}: must lie in [1, 101]")
    if opt["angles_3d"] < 1:
        raise DesignError(f"{names['angles_3d']} = {opt['angles_3d']}: must be >= 1")
    if not opt["tessellation"] > 0 or opt["tessellation"] > 1e-3:
        raise DesignError(f"{names['tessellation']} = {opt['tessellation']}: must lie in "
                          f"(0, 0.001] mm")
    if not opt["contact_tol"] > 0:
        raise DesignError(f"{names['contact_tol']} = {opt['contact_tol']}: must be > 0 mm")
    most = backlash_teeth_limit(design)
    if not 1 <= opt["backlash_teeth"] <= most:
        raise DesignError(f"{names['backlash_teeth']} = {opt['backlash_teeth']}: must lie in "
                          f"[1, {most}] (teeth 0 to z1/(2 lobes) = {most - 1} from the major "
                          f"axis)")
    if f is not None and (len(f) != 3 or min(f) <= 0 or max(f) > 2):
        raise DesignError(f"check.coning = {f}: three w0 factors in (0, 2]")
    if opt["cup_length"] is not None and opt["cup_length"] <= 0:
        raise DesignError(f"{names['cup_length']} = {opt['cup_length']}: must be > 0 mm")
    allowed = opt["allowed_penetration"]
    if allowed is not None and not (isinstance(allowed, (int, float))
                                    and -100.0 <= allowed <= 100.0):
        raise DesignError(f"{names['allowed_penetration']} = {allowed!r}: must lie in "
                          f"[-100, 100] um")
    if cs_principle not in PRINCIPLES:
        raise DesignError(f"cs_principle = {cs_principle!r}: must be 'exact' or 'approximate'")
    return CheckSettings(angles=opt["angles"], angles_3d=opt["angles_3d"],
                         tessellation=opt["tessellation"], contact_tol=opt["contact_tol"],
                         backlash_teeth=opt["backlash_teeth"], coning=bool(opt["coning"]),
                         coning_factors=f, cup_length=opt["cup_length"],
                         cs_principle=cs_principle,
                         run_3d=bool(run_3d and opt["parts_check"]), samples=samples,
                         sections=int(opt["sections"]),
                         allowed_penetration=None if allowed is None else float(allowed) * 1e-3)

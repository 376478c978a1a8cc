"""Gear families: one base design and a list of members that override some of its keys.

A family template (TOML)::

    [family]
    name = "hd-i80-sizes"
    base = "hd20-i80-reference.toml"     # relative to the family file
    scale_tooth_with_module = true        # tooth lengths (and an explicit w0) follow the module

    [[member]]
    name = "hd14-i80"
    gear = { module = 0.2286 }

Each member is the base template deep-merged with the member's tables, validated like any
design (a bad member is named in the one-line error). With ``scale_tooth_with_module`` every
tooth length the member does not set itself is scaled by ``module / base module``: the
double-arc tooth is proportional to the module.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gearcad.core.design import Design, check_name, design_from_dict, read_toml
from gearcad.core.errors import DesignError

TOOTH_LENGTHS = ("ha", "h", "ds", "rho_a", "rho_f", "la", "Xa", "lf", "Xf", "hl")
FAMILY_KEYS = {"name", "base", "scale_tooth_with_module"}


@dataclass(frozen=True)
class FamilyMember:
    name: str
    raw: dict          # the member's full template, ready to write as TOML
    design: Design


@dataclass(frozen=True)
class Family:
    name: str
    source: str
    members: tuple[FamilyMember, ...]


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def expand_member(base: dict, member: dict, scale: bool) -> dict:
    raw = _merge(base, {k: v for k, v in member.items() if k != "name"})
    raw["name"] = member["name"]
    m0 = base.get("gear", {}).get("module")
    m1 = raw.get("gear", {}).get("module")
    if scale and m0 and m1 and m1 != m0:
        f = m1 / m0
        own = member.get("tooth", {})
        for key in TOOTH_LENGTHS:
            if key in raw.get("tooth", {}) and key not in own:
                raw["tooth"][key] = raw["tooth"][key] * f
        wg = raw.get("wave_generator", {})
        if "w0" in wg and "w0" not in member.get("wave_generator", {}):
            wg["w0"] = wg["w0"] * f
    return raw


def load_family(path: str | Path) -> Family:
    p = Path(path)
    raw = read_toml(p, "family template")
    fam = raw.get("family")
    if not isinstance(fam, dict):
        raise DesignError(f"{p.name}: missing [family] table")
    unknown = set(raw) - {"family", "member"}
    if unknown:
        raise DesignError(f"{p.name}: unknown top-level key {sorted(unknown)[0]!r} "
                          f"(a family has [family] and [[member]])")
    bad = set(fam) - FAMILY_KEYS
    if bad:
        raise DesignError(f"family.{sorted(bad)[0]}: unknown key (known: "
                          + ", ".join(sorted(FAMILY_KEYS)) + ")")
    for key in ("name", "base"):
        if not isinstance(fam.get(key), str) or not fam[key]:
            raise DesignError(f"family.{key}: missing or not a string")
    base_path = (p.parent / fam["base"]).resolve()
    if not base_path.is_file():
        raise DesignError(f"family.base = {fam['base']!r}: no such file")
    base = read_toml(base_path)
    scale = fam.get("scale_tooth_with_module", True)
    if not isinstance(scale, bool):
        raise DesignError(f"family.scale_tooth_with_module = {scale!r}: must be true or false")
    members = raw.get("member")
    if not isinstance(members, list) or not members:
        raise DesignError(f"{p.name}: no [[member]] tables")
    seen: set[str] = set()
    out = []
    for i, mem in enumerate(members):
        name = mem.get("name")
        if not isinstance(name, str) or not name:
            raise DesignError(f"member {i + 1}: missing name")
        if name in seen:
            raise DesignError(f"member {name!r}: the name is used twice")
        check_name(name, f"member {i + 1} name")
        seen.add(name)
        full = expand_member(base, mem, scale)
        try:
            design = design_from_dict(full, source=f"{p}#{name}")
        except DesignError as exc:
            raise DesignError(f"member {name!r}: {exc}") from None
        out.append(FamilyMember(name=name, raw=full, design=design))
    return Family(name=fam["name"], source=str(p), members=tuple(out))


def member_summary_row(result: dict[str, Any]) -> dict[str, Any]:
    """One row of the family table from a member's pipeline result (analysis part)."""
    a = result.get("analysis", {})
    chk = (result.get("check") or {}).get("summary") or {}
    cc, cv = a.get("concave") or {}, a.get("convex") or {}
    return {"name": result.get("name"), "status": result.get("status"),
            "seconds": result.get("seconds"),
            "concave_radius": cc.get("radius"), "concave_max_dev_um":
                None if cc.get("max_deviation") is None else cc["max_deviation"] * 1e3,
            "convex_radius": cv.get("radius"), "convex_max_dev_um":
                None if cv.get("max_deviation") is None else cv["max_deviation"] * 1e3,
            "cs_root_radius": a.get("root_radius"), "cs_tip_radius": a.get("tip_radius"),
            "files": len(result.get("build") or {}),
            "min_clearance_um": None if chk.get("min_clearance") is None
            else chk["min_clearance"] * 1e3,
            "mesh_verdict": chk.get("verdict"),
            "message": result.get("message", "")}

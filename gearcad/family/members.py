"""Gear families: one base design and members that override some of its keys.

A family template (TOML)::

    [family]
    name = "hd-i80-sizes"
    base = "hd20-i80-reference.toml"     # relative to the family file
    scale_tooth_with_module = true        # tooth lengths (and an explicit w0) follow the module

    [sweep]                               # optional: members from ranges (gearcad.family.sweep)
    name = "hd{size}-i80"
    size = [14, 17, 20]

    [[member]]                            # optional: members written out one by one
    name = "hd25-i80"
    gear = { module = 0.3969 }

    [synthesis]                           # optional: settings of synthesis per member
    objective = "load-sharing"            #   (used with [family] synthesize = true, or
    margin = 2.0                          #   gearcad family --synthesize)

Each member is the base template deep-merged with the member's tables (a sweep's values
included), validated like any design. A member that fails validation does not stop the
family: it keeps its one-line error and is reported as ``INVALID_INPUT``. With
``scale_tooth_with_module`` every tooth length the member does not set itself is scaled by
``module / base module``: the double-arc tooth is proportional to the module. Every float is
written rounded to what it means (lengths to the nanometre), without binary noise.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import json
from dataclasses import dataclass, field
from pathlib import Path

from gearcad.core.design import Design, check_name, design_from_dict
from gearcad.files.templates import read_toml
from gearcad.core.errors import DesignError
from gearcad.family.sweep import (HELPER_KEYS, NOMINAL_NOTE, apply_size_helper, clean_template,
                                  expand_sweep)

TOOTH_LENGTHS = ("ha", "h", "ds", "rho_a", "rho_f", "la", "Xa", "lf", "Xf", "hl")
FAMILY_KEYS = {"name", "base", "scale_tooth_with_module", "synthesize"}
#: the ``[synthesis]`` keys, their defaults and what they must be (gearcad design's options)
SYNTHESIS_DEFAULTS = {"objective": "load-sharing", "margin": 0.0, "seed": 0,
                      "budget_evals": 480, "budget_seconds": 150.0, "max_fit": 1.0,
                      "no_3d": False}


@dataclass(frozen=True)
class FamilyMember:
    name: str
    raw: dict                      # the member's full template, ready to write as TOML
    design: Design | None          # None when the member failed validation
    error: str = ""                # the one-line validation error, if any
    swept: dict = field(default_factory=dict)   # the swept values (dotted keys), if any
    nominal: bool = False          # made by the size helper (nominal derived values)

    def content_hash(self, options: dict) -> str:
        """A hash of the resolved design and the run options: equal hashes, equal outputs."""
        if self.design is not None:
            d = dataclasses.asdict(self.design)
            d.pop("source", None)
        else:
            d = {"invalid": self.raw}
        blob = json.dumps({"design": d, "options": options}, sort_keys=True, default=repr)
        return hashlib.sha256(blob.encode()).hexdigest()


@dataclass(frozen=True)
class Family:
    name: str
    source: str
    members: tuple[FamilyMember, ...]
    swept_keys: tuple[str, ...] = ()
    nominal_note: str = ""
    #: the synthesis settings (``[synthesis]`` with its defaults); ``synthesize`` whether
    #: each member's tooth is synthesised before its main job
    synthesis: dict = field(default_factory=lambda: dict(SYNTHESIS_DEFAULTS))
    synthesize: bool = False


def synthesis_settings(table) -> dict:
    """The ``[synthesis]`` table with its defaults, each key checked (one-line errors): margin
    and max_fit in um, the objective one name or two comma-separated / a list."""
    from gearcad.checks.synthesis import OBJECTIVES

    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise DesignError("synthesis: must be a table ([synthesis])")
    bad = set(table) - set(SYNTHESIS_DEFAULTS)
    if bad:
        raise DesignError(f"synthesis.{sorted(bad)[0]}: unknown key (known: "
                          + ", ".join(SYNTHESIS_DEFAULTS) + ")")
    out = dict(SYNTHESIS_DEFAULTS, **table)
    obj = out["objective"]
    names = obj.split(",") if isinstance(obj, str) else obj
    if not isinstance(names, list) or not all(isinstance(o, str) for o in names):
        raise DesignError(f"synthesis.objective = {obj!r}: a name or a list of names")
    names = [o.strip() for o in names if o.strip()]
    for o in names:
        if o not in OBJECTIVES:
            raise DesignError(f"synthesis.objective = {o!r}: unknown (known: "
                              + ", ".join(OBJECTIVES) + ")")
    if not 1 <= len(names) <= 2 or len(set(names)) != len(names):
        raise DesignError("synthesis.objective: one objective or two different ones")
    out["objective"] = ",".join(names)
    for key, lo, whole in (("margin", 0.0, False), ("max_fit", 0.0, False),
                           ("budget_seconds", 0.0, False), ("budget_evals", 1, True),
                           ("seed", 0, True)):
        v = out[key]
        ok = (isinstance(v, int) if whole else isinstance(v, (int, float))) \
            and not isinstance(v, bool)
        strict = key in ("max_fit", "budget_seconds")
        if not ok or not (v > lo if strict else v >= lo) or v != v:
            kind = "a whole number" if whole else "a number"
            raise DesignError(f"synthesis.{key} = {v!r}: must be {kind} "
                              f"{'>' if strict else '>='} {lo:g}")
    if not isinstance(out["no_3d"], bool):
        raise DesignError(f"synthesis.no_3d = {out['no_3d']!r}: must be true or false")
    return out


def _merge(base: dict, over: dict) -> dict:
    out = copy.deepcopy(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def without_empty_tables(table: dict) -> dict:
    """``table`` without its empty tables (at any depth): an absent section and an empty one
    mean the same, and a member template carries only what it sets."""
    out = {}
    for k, v in table.items():
        if isinstance(v, dict):
            v = without_empty_tables(v)
            if not v:
                continue
        out[k] = v
    return out


def expand_member(base: dict, member: dict, scale: bool) -> dict:
    """The full template of one member: the base with the member's tables merged over it, the
    size helper applied and the tooth scaled with the module; floats rounded to their meaning,
    empty sections left out."""
    own = {k: v for k, v in member.items() if k not in ("name", "swept", *HELPER_KEYS)}
    raw = _merge(base, own)
    raw["name"] = member["name"]
    if any(member.get(k) is not None for k in HELPER_KEYS):
        apply_size_helper(raw, member.get("size"), member.get("ratio"), base.get("gear", {}))
    m0 = base.get("gear", {}).get("module")
    m1 = raw.get("gear", {}).get("module")
    if scale and m0 and m1 and m1 != m0:
        f = m1 / m0
        mine = member.get("tooth", {})
        for key in TOOTH_LENGTHS:
            if key in raw.get("tooth", {}) and key not in mine:
                raw["tooth"][key] = raw["tooth"][key] * f
        wg = raw.get("wave_generator", {})
        if "w0" in wg and "w0" not in member.get("wave_generator", {}):
            wg["w0"] = wg["w0"] * f
    return without_empty_tables(clean_template(raw))


def _check_name(name, i: int, seen: set) -> None:
    if not isinstance(name, str) or not name:
        raise DesignError(f"member {i + 1}: missing name")
    if name in seen:
        raise DesignError(f"member {name!r}: the name is used twice")
    check_name(name, f"member {i + 1} name")
    seen.add(name)


def load_family(path: str | Path) -> Family:
    """Read a family file. Errors in the family file itself raise a one-line DesignError; a
    member that fails validation is kept with its error."""
    p = Path(path)
    raw = read_toml(p, "family template")
    fam = raw.get("family")
    if not isinstance(fam, dict):
        raise DesignError(f"{p.name}: missing [family] table")
    unknown = set(raw) - {"family", "member", "sweep", "synthesis"}
    if unknown:
        raise DesignError(f"{p.name}: unknown top-level key {sorted(unknown)[0]!r} "
                          f"(a family has [family], [sweep], [[member]] and [synthesis])")
    bad = set(fam) - FAMILY_KEYS
    if bad:
        raise DesignError(f"family.{sorted(bad)[0]}: unknown key (known: "
                          + ", ".join(sorted(FAMILY_KEYS)) + ")")
    for key in ("name", "base"):
        if not isinstance(fam.get(key), str) or not fam[key]:
            raise DesignError(f"family.{key}: missing or not a string")
    check_name(fam["name"], "family.name")
    base_path = (p.parent / fam["base"]).resolve()
    if not base_path.is_file():
        raise DesignError(f"family.base = {fam['base']!r}: no such file")
    base = read_toml(base_path)
    scale = fam.get("scale_tooth_with_module", True)
    if not isinstance(scale, bool):
        raise DesignError(f"family.scale_tooth_with_module = {scale!r}: must be true or false")
    synthesize = fam.get("synthesize", False)
    if not isinstance(synthesize, bool):
        raise DesignError(f"family.synthesize = {synthesize!r}: must be true or false")
    synthesis = synthesis_settings(raw.get("synthesis"))
    specs: list[dict] = []
    swept_keys: list[str] = []
    if "sweep" in raw:
        specs += expand_sweep(raw["sweep"], fam["name"])
        swept_keys = list(specs[0]["swept"]) if specs else []
    members = raw.get("member", [])
    if not isinstance(members, list):
        raise DesignError(f"{p.name}: member must be an array of tables ([[member]])")
    specs += members
    if not specs:
        raise DesignError(f"{p.name}: no members (add a [sweep] table or [[member]] tables)")
    seen: set[str] = set()
    out = []
    for i, mem in enumerate(specs):
        if not isinstance(mem, dict):
            raise DesignError(f"member {i + 1}: must be a table")
        _check_name(mem.get("name"), i, seen)
        name = mem["name"]
        nominal = any(mem.get(k) is not None for k in HELPER_KEYS)
        swept = dict(mem.get("swept", {}))
        for k in HELPER_KEYS:
            if k in mem and k not in swept:
                swept[k] = mem[k]
                if k not in swept_keys:
                    swept_keys.append(k)
        full: dict = {"name": name}
        try:
            full = expand_member(base, mem, scale)
            design = design_from_dict(full, source=f"{p}#{name}")
            error = ""
        except DesignError as exc:
            design, error = None, f"member {name!r}: {exc}"
        out.append(FamilyMember(name=name, raw=full, design=design, error=error, swept=swept,
                                nominal=nominal))
    return Family(name=fam["name"], source=str(p), members=tuple(out),
                  swept_keys=tuple(swept_keys),
                  nominal_note=NOMINAL_NOTE if any(m.nominal for m in out) else "",
                  synthesis=synthesis, synthesize=synthesize)

"""Sweeps: the members of a family written as ranges of template keys instead of one by one.

A ``[sweep]`` table in a family file::

    [sweep]
    combine = "product"              # every combination ("product") or side by side ("zip")
    name = "hd{size}-i{ratio}"       # member names: a format string over the swept keys
    size = [14, 17, 20, 25, 32]      # harmonic-drive size (the size helper, below)
    ratio = 100
    "wave_generator.kappa" = { start = 0.9, stop = 1.2, step = 0.1 }   # or num = 4
    tooth = { ha = [0.18, 0.19] }    # a section table works as well as a dotted key

Each swept key is a list, a single value, or a range ``{start, stop, step}`` (stop included when
a step lands on it) or ``{start, stop, num}`` (``num`` evenly spaced values, both ends
included); whole-number ranges give whole numbers. ``zip`` needs lists of one length (single
values are repeated). In the name pattern a key is named by its last part (``{kappa}``) or in
full with ``_`` for the dot (``{wave_generator_kappa}``); ``{index}`` counts the members from 1.

The size helper (the keys ``size`` and ``ratio``, also allowed in a ``[[member]]`` table) makes a
member from a harmonic-drive size and a ratio: pitch diameter ``d = size / 10 inch`` (size 20:
2.0 in = 50.8 mm), ``z1 = ratio * lobes``, ``z2 = z1 + lobes``, module ``d / z1``; the tooth
lengths then follow the module (``scale_tooth_with_module``). These are nominal derived values,
not vendor data. Without ``size`` the base pitch diameter is kept; without ``ratio`` the base
tooth counts.
"""

from __future__ import annotations

import itertools
import math
import re
import string
from typing import Any

from gearcad.core.errors import DesignError
from gearcad.core.schema import SECTIONS

HELPER_KEYS = ("size", "ratio")
NOMINAL_NOTE = ("size/ratio members: nominal derived values (d = size/10 in, z1 = ratio * lobes, "
                "m = d / z1, tooth scaled with the module), not vendor data")
SWEEP_KEYS = {"combine", "name"}
RANGE_KEYS = {"start", "stop", "step", "num"}
INCH = 25.4


# ---------------------------------------------------------------------------------------------
# values rounded to what they mean

def key_unit(dotted: str) -> str:
    """The unit of a template key for column names: "mm", "deg" or "" (counts, factors)."""
    if dotted in HELPER_KEYS:
        return ""
    if dotted.endswith("_deg"):
        return "deg"
    sec, _, key = dotted.rpartition(".")
    k = SECTIONS.get(sec, {}).get(key)
    if k is not None and k.kind is float and re.search(r"\bmm\b", k.doc or ""):
        return "mm"
    return ""


def clean_number(v: Any, unit: str = "") -> Any:
    """A float without binary noise: lengths to the nanometre (1e-6 mm), anything else to 12
    significant digits; whole-valued floats stay floats, ints stay ints."""
    if isinstance(v, bool) or not isinstance(v, float) or not math.isfinite(v):
        return v
    if unit == "mm":
        v = round(v, 6)
    return float(f"{v:.12g}") + 0.0


def clean_template(raw: dict) -> dict:
    """A template with every float rounded to its meaning (see :func:`clean_number`)."""
    out: dict = {}
    for k, v in raw.items():
        if isinstance(v, dict):
            out[k] = {kk: clean_number(vv, key_unit(f"{k}.{kk}")) for kk, vv in v.items()}
        else:
            out[k] = clean_number(v, key_unit(k))
    return out


# ---------------------------------------------------------------------------------------------
# the [sweep] table

def _flatten(table: dict, prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in table.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict) and not (set(v) & RANGE_KEYS):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _number(v, what: str) -> float | int:
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise DesignError(f"{what} = {v!r}: must be a number")
    return v


def sweep_values(key: str, spec: Any) -> list:
    """The values of one swept key: a list, a single value or a range table."""
    what = f"sweep.{key}"
    if isinstance(spec, list):
        if not spec:
            raise DesignError(f"{what}: an empty list")
        return list(spec)
    if not isinstance(spec, dict):
        return [spec]
    bad = set(spec) - RANGE_KEYS
    if bad:
        raise DesignError(f"{what}.{sorted(bad)[0]}: unknown range key (a range has start, "
                          "stop and step or num)")
    for k in ("start", "stop"):
        if k not in spec:
            raise DesignError(f"{what}: a range needs {k}")
    if ("step" in spec) == ("num" in spec):
        raise DesignError(f"{what}: a range needs exactly one of step or num")
    start = _number(spec["start"], f"{what}.start")
    stop = _number(spec["stop"], f"{what}.stop")
    unit = key_unit(key)
    if "num" in spec:
        num = spec["num"]
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise DesignError(f"{what}.num = {num!r}: must be a whole number >= 1")
        if num == 1:
            return [start]
        vals = [start + (stop - start) * i / (num - 1) for i in range(num)]
        if all(isinstance(x, int) for x in (start, stop)) and all(
                abs(v - round(v)) < 1e-9 for v in vals):
            return [int(round(v)) for v in vals]
        return [clean_number(float(v), unit) for v in vals]
    step = _number(spec["step"], f"{what}.step")
    if step == 0 or (stop - start) * step < 0:
        raise DesignError(f"{what}.step = {step!r}: must be nonzero and lead from start to stop")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n > 100000:
        raise DesignError(f"{what}: {n} values; at most 100000")
    if all(isinstance(x, int) for x in (start, stop, step)):
        return [start + i * step for i in range(n)]
    return [clean_number(float(start + i * step), unit) for i in range(n)]


def _field_names(keys: list[str]) -> dict[str, str]:
    """Name-pattern fields of the swept keys: last part and full name with '_' for '.'."""
    fields: dict[str, str] = {}
    short: dict[str, list[str]] = {}
    for k in keys:
        fields[k.replace(".", "_")] = k
        short.setdefault(k.rpartition(".")[2], []).append(k)
    for s, ks in short.items():
        if len(ks) == 1:
            fields.setdefault(s, ks[0])
    return fields


def _display(v):
    return int(v) if isinstance(v, float) and v.is_integer() else v


def expand_sweep(sweep: dict, family_name: str) -> list[dict]:
    """The members of a ``[sweep]`` table as member tables (``name``, helper keys, sections)."""
    if not isinstance(sweep, dict):
        raise DesignError("sweep: must be a table")
    combine = sweep.get("combine", "product")
    if combine not in ("product", "zip"):
        raise DesignError(f"sweep.combine = {combine!r}: must be 'product' or 'zip'")
    keys = _flatten({k: v for k, v in sweep.items() if k not in SWEEP_KEYS})
    if not keys:
        raise DesignError("sweep: no swept keys")
    for k in keys:
        if k in HELPER_KEYS:
            continue
        sec, _, key = k.rpartition(".")
        if sec not in SECTIONS or key not in SECTIONS[sec] or not sec:
            raise DesignError(f"sweep.{k}: not a template key (use section.key, e.g. "
                              "wave_generator.kappa, or size / ratio)")
    values = {k: sweep_values(k, v) for k, v in keys.items()}
    names = list(values)
    if combine == "zip":
        lengths = {k: len(v) for k, v in values.items() if len(v) != 1}
        if len(set(lengths.values())) > 1:
            raise DesignError("sweep: zip needs lists of one length ("
                              + ", ".join(f"{k} has {n}" for k, n in lengths.items()) + ")")
        n = max(lengths.values(), default=1)
        combos = [tuple(values[k][i] if len(values[k]) > 1 else values[k][0] for k in names)
                  for i in range(n)]
    else:
        combos = list(itertools.product(*(values[k] for k in names)))
    if len(combos) > 100000:
        raise DesignError(f"sweep: {len(combos)} members; at most 100000")
    fields = _field_names(names)
    pattern = sweep.get("name")
    if pattern is None:
        pattern = family_name + "-" + "-".join(
            f"{f}{{{f}}}" for f, k in fields.items() if k.rpartition(".")[2] == f)
    if not isinstance(pattern, str) or not pattern:
        raise DesignError(f"sweep.name = {pattern!r}: must be a format string such as "
                          "'hd{size}-i{ratio}'")
    allowed = set(fields) | {"index", "family"}
    for _, fname, _, _ in string.Formatter().parse(pattern):
        if fname is not None and fname not in allowed:
            raise DesignError(f"sweep.name = {pattern!r}: unknown field {{{fname}}} (known: "
                              + ", ".join(sorted(allowed)) + ")")
    members = []
    for i, combo in enumerate(combos, 1):
        by_key = dict(zip(names, combo))
        try:
            name = pattern.format(index=i, family=family_name,
                                  **{f: _display(by_key[k]) for f, k in fields.items()})
        except (ValueError, TypeError) as exc:
            raise DesignError(f"sweep.name = {pattern!r}: {exc}") from None
        member: dict = {"name": name, "swept": by_key}
        for k, v in by_key.items():
            if k in HELPER_KEYS:
                member[k] = v
            else:
                sec, _, key = k.rpartition(".")
                member.setdefault(sec, {})[key] = v
        members.append(member)
    return members


# ---------------------------------------------------------------------------------------------
# the size helper

def apply_size_helper(raw: dict, size: Any, ratio: Any, base_gear: dict) -> dict:
    """Set the module and the tooth counts of a member from its size and ratio (in place)."""
    gear = raw.setdefault("gear", {})
    lobes = raw.get("wave_generator", {}).get("lobes", 2)
    if ratio is not None:
        ratio = _number(ratio, "ratio")
        if ratio <= 0:
            raise DesignError(f"ratio = {ratio!r}: must be > 0")
        z1 = ratio * lobes
        if abs(z1 - round(z1)) > 1e-9:
            raise DesignError(f"ratio = {ratio!r}: z1 = ratio * lobes = {z1:g} must be a whole "
                              "number")
        gear["z_flexspline"] = int(round(z1))
        gear["z_circular_spline"] = int(round(z1)) + lobes
    if size is not None:
        size = _number(size, "size")
        if size <= 0:
            raise DesignError(f"size = {size!r}: must be > 0")
        d = size / 10.0 * INCH
    else:
        d = base_gear["module"] * base_gear["z_flexspline"]
    gear["module"] = d / gear["z_flexspline"]     # rounded with the whole template
    return raw

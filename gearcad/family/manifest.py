"""The family manifest: one row per member with its swept values, key derived values, outcome
and figures, written as ``manifest.csv`` and ``manifest.json`` (and ``summary.csv``, the same
members at a glance); ``family.png`` plots the verdict and the key figures against the swept
values. Numbers are rounded to what they mean (lengths to the nanometre); every column with a
unit names it (``_mm``, ``_um``, ``_s``, ``_deg``).

Status of a member: ``OK`` (ran, meshes or was not checked, no warning), ``WARNINGS`` (meshes,
with warnings), ``INTERFERENCE`` (the check finds penetration beyond the tolerance), or a
failure: ``INVALID_INPUT``, ``SOLVE_FAILED``, ``NOT_SOLID``, ``TIMEOUT``, ``CRASH``.
``summary.csv`` adds the tolerance the verdict used (``penetration_tolerance_um``) and the
text of the member's warnings (``warning_text``, separated by ``" | "``).
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from gearcad.files import outputs as atomic
from gearcad.family.sweep import clean_number, key_unit

COMPLETED = ("OK", "WARNINGS", "INTERFERENCE")
FAILED = ("INVALID_INPUT", "SOLVE_FAILED", "NOT_SOLID", "TIMEOUT", "CRASH")
TIMING_COLUMNS = ("wall_time_s",)
SUMMARY_COLUMNS = ("name", "status", "verdict", "max_penetration_um",
                   "penetration_tolerance_um", "min_backlash_um", "warnings", "warning_text",
                   "message")
#: between the warnings of one member in ``summary.csv``
WARNING_SEPARATOR = " | "


def _um(v) -> float | None:
    return None if v is None else round(float(v) * 1e3, 3) + 0.0


def _mm(v) -> float | None:
    return None if v is None else round(float(v), 6) + 0.0


def swept_column(key: str) -> str:
    unit = key_unit(key)
    return f"{key}_{unit}" if unit else key


def min_backlash(result: dict) -> float | None:
    """The smallest backlash (either flank) of the backlash table, mm; negative: interference."""
    vals = [b.get(k) for b in (result.get("check") or {}).get("backlash") or []
            for k in ("backlash_right", "backlash_left")]
    vals = [v for v in vals if isinstance(v, (int, float)) and math.isfinite(v)]
    return min(vals) if vals else None


def member_row(member, record: dict, result: dict | None, swept_keys) -> dict[str, Any]:
    """One manifest row. ``record`` is the runner's outcome of the member, ``result`` its
    ``result.json`` (None when it did not finish)."""
    res = result or {}
    d = member.design
    a = res.get("analysis") or {}
    cc, cv = a.get("concave") or {}, a.get("convex") or {}
    summ = (res.get("check") or {}).get("summary") or {}
    row: dict[str, Any] = {"name": member.name}
    for k in swept_keys:
        row[swept_column(k)] = clean_number(member.swept.get(k), key_unit(k))
    row.update({
        "module_mm": _mm(d.module) if d else None,
        "z_flexspline": d.z1 if d else None,
        "z_circular_spline": d.z2 if d else None,
        "lobes": d.lobes if d else None,
        "gear_ratio": clean_number(float(d.z1 / (d.z2 - d.z1))) if d else None,
        "pitch_diameter_mm": _mm(d.module * d.z1) if d else None,
        "w0_mm": _mm(d.w0) if d else None,
        "status": record["status"],
        "verdict": summ.get("verdict") or record.get("verdict") or "",
        "max_penetration_um": _um(summ.get("max_penetration")),
        "min_clearance_um": _um(summ.get("min_clearance")),
        "penetration_tolerance_um": _um(summ.get("penetration_tolerance")),
        "min_backlash_um": _um(min_backlash(res)),
        "concave_radius_mm": _mm(cc.get("radius")),
        "convex_radius_mm": _mm(cv.get("radius")),
        "concave_fit_max_dev_um": _um(cc.get("max_deviation")),
        "convex_fit_max_dev_um": _um(cv.get("max_deviation")),
        "cs_root_radius_mm": _mm(a.get("root_radius")),
        "cs_tip_radius_mm": _mm(a.get("tip_radius")),
        "warnings": len(record.get("warnings") or []),
        "wall_time_s": record.get("wall_time_s"),
        "message": record.get("message", ""),
        "nominal": bool(member.nominal),
        "design_hash": record.get("hash", "")[:16],
        "template": f"{member.name}.toml",
        "log": f"{member.name}.log",
        "member_dir": f"{member.name}/" if result is not None else "",
        "report": f"{member.name}/check/report.html"
        if result is not None and res.get("check") else "",
    })
    syn = record.get("synthesis")
    if syn:
        row.update(synthesis_columns(syn, d))
    return row


#: the units of the synthesised parameters in the manifest's column names
_PARAM_UNITS = {"delta_L_deg": "deg", "kappa": ""}


def synthesis_columns(syn: dict, design) -> dict[str, Any]:
    """The manifest columns of a member's synthesis: the objective and its account, and every
    synthesised tooth parameter (lengths mm, delta_L degrees); ``w0_mm`` follows the
    synthesised WG factor."""
    out: dict[str, Any] = {
        "synthesis_objective": ",".join(syn.get("objectives") or []),
        "synthesis_objective_value": clean_number(syn.get("objective")),
        "synthesis_evaluations": syn.get("evaluations"),
        "synthesis_search_s": clean_number(round(syn.get("search_seconds") or 0.0, 1)),
        "synthesis_claimed": syn.get("claimed", ""),
        "synthesis_budget_ran_out": bool(syn.get("budget_ran_out")),
    }
    params = dict(syn.get("parameters") or {})
    params.update(syn.get("derived") or {})
    for k, v in params.items():
        unit = _PARAM_UNITS.get(k, "mm")
        name = k[:-4] if k.endswith("_deg") else k
        out[f"tooth_{name}_{unit}" if unit else f"wg_{name}"] = clean_number(v)
    if design is not None and params.get("kappa") is not None:
        out["w0_mm"] = _mm(params["kappa"] * design.module * design.lobes / 2)
    return out


def _csv(rows: list[dict], columns) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore",
                       lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: "" if r.get(k) is None else r[k] for k in columns})
    return buf.getvalue()


def write_manifest(out_root: Path, family, rows: list[dict], records: list[dict],
                   run_info: dict) -> None:
    """``manifest.csv``, ``manifest.json`` and ``summary.csv`` in ``out_root``."""
    columns = list(rows[0]) if rows else ["name"]
    json_rows = [dict(r, warning_messages=list(rec.get("warnings") or []),
                      **({"synthesis": rec["synthesis"]} if rec.get("synthesis") else {}))
                 for r, rec in zip(rows, records)]
    atomic.write_json(out_root / "manifest.json", {
        "family": family.name, "source": family.source,
        "swept": [swept_column(k) for k in family.swept_keys],
        "nominal_note": family.nominal_note,
        "columns": columns, "members": json_rows,
        "counts": status_counts(rows), "run": run_info})
    atomic.write_text(out_root / "manifest.csv", _csv(rows, columns))
    summary = [dict(r, warning_text=WARNING_SEPARATOR.join(map(str, rec.get("warnings") or [])))
               for r, rec in zip(rows, records)]
    atomic.write_text(out_root / "summary.csv", _csv(summary, SUMMARY_COLUMNS))


def status_counts(rows: list[dict]) -> dict[str, int]:
    out: dict[str, int] = {}
    for s in COMPLETED + FAILED:
        n = sum(r["status"] == s for r in rows)
        if n:
            out[s] = n
    return out


def counts_text(rows: list[dict]) -> str:
    return ", ".join(f"{n} {s}" for s, n in status_counts(rows).items())


def outcome_text(rows: list[dict]) -> str:
    """The family's outcome in words: how many of the members mesh (and how many of those
    with warnings), interfere, failed (by status) and, if any, ran without the meshing check:
    ``4 of 5 mesh (3 of them with warnings), 1 interferes, 0 failed``."""
    ran = [r for r in rows if r["status"] in ("OK", "WARNINGS")]
    mesh = [r for r in ran if r.get("verdict")]
    unchecked = [r for r in ran if not r.get("verdict")]
    interf = sum(r["status"] == "INTERFERENCE" for r in rows)
    failed = {s: n for s, n in status_counts(rows).items() if s in FAILED}
    n_failed = sum(failed.values())

    def warned(group):
        return sum(r["status"] == "WARNINGS" for r in group)

    text = (f"{len(mesh)} of {len(rows)} mesh ({warned(mesh)} of them with warnings), "
            f"{interf} interfere{'s' if interf == 1 else ''}, {n_failed} failed")
    if failed:
        text += " (" + ", ".join(f"{n} {s}" for s, n in failed.items()) + ")"
    if unchecked:
        text += f", {len(unchecked)} not checked ({warned(unchecked)} of them with warnings)"
    return text


# ---------------------------------------------------------------------------------------------
# family.png

COLOURS = {"OK": "#2e8b57", "WARNINGS": "#e69500", "INTERFERENCE": "#c0392b"}
FAIL_COLOUR = "#7f7f7f"


def _axis(rows: list[dict], family) -> tuple[list, str, list | None]:
    """x values for the plot: the one swept key that varies, else the member index."""
    varying = [k for k in family.swept_keys
               if len({r.get(swept_column(k)) for r in rows}) > 1]
    if len(varying) == 1:
        col = swept_column(varying[0])
        xs = [r.get(col) for r in rows]
        if all(isinstance(x, (int, float)) for x in xs):
            return xs, col, None
    return list(range(len(rows))), "member", [r["name"] for r in rows]


def plot_family(rows: list[dict], family, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from gearcad.pictures.figures import save_figure

    xs, xlabel, ticks = _axis(rows, family)
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True)
    panels = [
        (axes[0, 0], "max_penetration_um", "max penetration (um)",
         "verdict: max penetration (bar: tolerance)"),
        (axes[0, 1], "min_backlash_um", "min backlash (um)", "smallest backlash"),
        (axes[1, 0], "concave_fit_max_dev_um", "max fit deviation (um)",
         "CS arcs: fit deviation (o concave, s convex)"),
        (axes[1, 1], "concave_radius_mm", "CS arc radius (mm)",
         "CS arcs: radius (o concave, s convex)"),
    ]
    second = {"concave_fit_max_dev_um": "convex_fit_max_dev_um",
              "concave_radius_mm": "convex_radius_mm"}
    for ax, col, ylabel, title in panels:
        for x, r in zip(xs, rows):
            c = COLOURS.get(r["status"], FAIL_COLOUR)
            v = r.get(col)
            if v is None:
                if r["status"] not in COMPLETED:
                    ax.plot([x], [0.0], "x", color=FAIL_COLOUR, ms=9, mew=2)
                continue
            ax.plot([x], [v], "o", color=c, ms=8)
            if col in second and r.get(second[col]) is not None:
                ax.plot([x], [r[second[col]]], "s", color=c, ms=7, mfc="none", mew=1.6)
            if col == "max_penetration_um" and r.get("penetration_tolerance_um") is not None:
                ax.plot([x], [r["penetration_tolerance_um"]], "_", color="k", ms=14)
        ax.set_ylabel(ylabel)
        ax.set_title(title, fontsize=10)
        ax.grid(alpha=0.3)
        ax.margins(y=0.2)
    pen = [r["max_penetration_um"] for r in rows if r.get("max_penetration_um") is not None]
    if pen and max(pen) > 10 * max(min(p for p in pen), 0.01):
        # nanometre touches and deep interference in one panel: linear below 0.1 um
        axes[0, 0].set_yscale("symlog", linthresh=0.1, linscale=0.6)
        axes[0, 0].set_ylim(-0.01, max(pen) * 4)
    for ax in axes[1]:
        ax.set_xlabel(xlabel)
        if ticks is not None:
            ax.set_xticks(xs, ticks, rotation=30, ha="right", fontsize=8)
        elif len(set(xs)) <= 12:
            ax.set_xticks(sorted(set(xs)))
    for x, r in zip(xs, rows):
        if r["status"] != "OK":
            axes[0, 0].annotate(r["status"] + (f" ({r['warnings']})" if r["status"] ==
                                               "WARNINGS" else ""),
                                (x, r.get("max_penetration_um") or 0.0),
                                textcoords="offset points", xytext=(5, -3), fontsize=7,
                                color=COLOURS.get(r["status"], FAIL_COLOUR), rotation=0,
                                annotation_clip=True)
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, label=s)
               for s, c in COLOURS.items()]
    handles.append(plt.Line2D([], [], ls="", marker="x", color=FAIL_COLOUR, mew=2,
                              label="failed (no result)"))
    fig.legend(handles=handles, loc="upper center", ncol=4, frameon=False,
               bbox_to_anchor=(0.5, 0.955))
    note = f"  [{family.nominal_note}]" if family.nominal_note else ""
    fig.suptitle(f"family {family.name}: {outcome_text(rows)}", fontsize=12)
    if note:
        fig.text(0.5, 0.005, family.nominal_note, ha="center", fontsize=7, color="0.35")
    fig.tight_layout(rect=(0, 0.02, 1, 0.93))
    save_figure(fig, path, dpi=110)

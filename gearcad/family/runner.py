"""``gearcad family FAMILY.toml``: a whole gear family, members in parallel, resumable.

Every member runs the main job (``gearcad run``) in a process of its own, with a timeout, on a
local process pool or a Dask cluster (:mod:`gearcad.family.executors`). Output:

    out/<family>/<member>.toml               the expanded member template (re-runnable alone)
    out/<family>/<member>/...                that member's analysis, solids and report
    out/<family>/<member>/family-member.json its outcome and the hash of its inputs
    out/<family>/<member>.log                what the member printed
    out/<family>/manifest.csv, manifest.json, summary.csv, family.png

Resume: each member's resolved design, the run options and the gearcad code have a content
hash. A member whose hash is unchanged and whose outputs are complete and valid is not run
again; an interrupted family (Ctrl-C, a killed process) thus completes on the next run, with
the manifest of an uninterrupted run apart from timings. ``--force`` runs every member again.

Nothing finished is lost: a member runs into a scratch folder and its new folder replaces the
earlier one only once it is complete (with its record); a member that fails, times out or is
interrupted keeps its earlier folder as it was. An interrupted run that finished members
rewrites the manifest so that every row describes the member folder on disk.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from contextlib import closing
from pathlib import Path

import tomli_w

from gearcad.files import outputs as atomic
from gearcad.core.errors import DesignError
from gearcad.family.executors import SYNTHESIS_DIR, DaskCluster, ProcessPool, code_digest
from gearcad.family.manifest import (COMPLETED, member_row, outcome_text, plot_family,
                                     write_manifest)
from gearcad.family.members import Family, FamilyMember, load_family, without_empty_tables
from gearcad.family.progress import make_progress

RECORD = "family-member.json"
OPTION_KEYS = ("principle", "samples", "formats", "angles", "no_3d", "skip_build", "skip_check",
               "skip_load")


def run_options(args, fam: Family | None = None) -> dict:
    """The options that shape a member's outputs (they enter the content hash): the main
    job's, and the ``[synthesis]`` settings where each member's tooth is synthesised
    (``[family] synthesize = true`` or ``--synthesize``), else None."""
    out = {k: getattr(args, k) for k in OPTION_KEYS}
    on = fam is not None and (fam.synthesize or bool(getattr(args, "synthesize", False)))
    out["synthesis"] = dict(fam.synthesis) if on else None
    return out


def member_toml(fam: Family, member: FamilyMember) -> str:
    """The member's full template as TOML (no empty sections: an absent section and an empty
    one mean the same)."""
    head = f"# member {member.name!r} of the gear family {fam.name!r}, written by gearcad family\n"
    if member.nominal:
        head += "# size/ratio helper: nominal derived values, not vendor data\n"
    return head + tomli_w.dumps(without_empty_tables(member.raw))


def _read_json(path: Path):
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def outputs_complete(member_dir: Path, result: dict, options: dict) -> bool:
    """Every file the member's run should have written is there, non-empty, and its JSON
    parses."""
    need = ["result.json", "analysis.json", "conjugate.png"]
    if options.get("synthesis"):
        need += [f"{SYNTHESIS_DIR}/synthesis.json", f"{SYNTHESIS_DIR}/{result.get('name')}.toml",
                 f"{SYNTHESIS_DIR}/design.csv"]
    if not options["skip_check"]:
        need += ["check/report.json", "check/report.html"]
    if not options["skip_build"]:
        built = result.get("build")
        if not isinstance(built, dict) or not built:
            return False
        need += list(built)
    for rel in need:
        f = member_dir / rel
        if not f.is_file() or f.stat().st_size == 0:
            return False
        if f.suffix == ".json" and _read_json(f) is None:
            return False
    return True


def reusable(member: FamilyMember, member_dir: Path, digest: str, options: dict):
    """The stored record and result of a finished member with these inputs, or None."""
    rec = _read_json(member_dir / RECORD)
    if not isinstance(rec, dict) or rec.get("hash") != digest or rec.get("status") \
            not in COMPLETED:
        return None
    result = _read_json(member_dir / "result.json")
    if not isinstance(result, dict) or result.get("name") != member.name:
        return None
    if not outputs_complete(member_dir, result, options):
        return None
    return rec, result


def _last_line(log: str) -> str:
    lines = [ln.strip() for ln in log.splitlines() if ln.strip()]
    errs = [ln for ln in lines if ln.startswith("gearcad") and "error" in ln]
    return (errs or lines or ["(no output)"])[-1][:500]


def member_warnings(result: dict | None, log: str) -> list[str]:
    """The member's warnings: ``result.json``'s ``warnings`` list where the run writes one,
    else the distinct ``warning:`` lines it printed."""
    if isinstance(result, dict) and isinstance(result.get("warnings"), list):
        out = []
        for w in result["warnings"]:
            if isinstance(w, dict):
                w = w.get("message") or w.get("text") or json.dumps(w, sort_keys=True)
            out.append(str(w))
        return out
    seen: dict[str, None] = {}
    for ln in log.splitlines():
        s = ln.strip()
        i = s.lower().find("warning:")
        if i >= 0:
            seen.setdefault(s[i + len("warning:"):].strip(), None)
    return list(seen)


def classify(out: dict, member_dir: Path, timeout: float) -> tuple[dict, dict | None]:
    """The record of a member run (status, verdict, message, warnings) and its result."""
    rc, log = out.get("rc"), out.get("log", "")
    rec = {"status": "CRASH", "verdict": "", "message": "", "warnings": [], "rc": rc}
    result = None
    if out.get("timed_out"):
        rec.update(status="TIMEOUT", message=f"no result within {timeout:g} s (stopped)")
    elif rc == 2:
        st = json.loads(out["status_file"]) if out.get("status_file") else None
        if st:
            rec.update(status=st.get("status", "CRASH"), message=st.get("message", ""))
        else:
            rec["message"] = _last_line(log)
    elif rc in (0, 3):
        result = _read_json(member_dir / "result.json")
        if not isinstance(result, dict):
            result = None
        summ = ((result or {}).get("check") or {}).get("summary") or {}
        verdict = summ.get("verdict") or ("interferes" if rc == 3 else "")
        warnings = member_warnings(result, log)
        rec.update(verdict=verdict, warnings=warnings)
        if rc == 3 or str(verdict).lower().startswith("interf"):
            rec.update(status="INTERFERENCE",
                       message=summ.get("verdict_text") or "interference beyond the tolerance")
        elif result is None:
            rec["message"] = "finished without a readable result.json"
        else:
            rec.update(status="WARNINGS" if warnings else "OK",
                       message="; ".join(warnings)[:500])
    elif rc is not None and rc < 0:
        rec["message"] = f"stopped by signal {-rc}"
    elif rc == 130:
        rec["message"] = "interrupted"
    else:
        rec["message"] = _last_line(log)
    return rec, result


def synthesis_record(path: Path) -> dict:
    """What the manifest keeps of a member's synthesis (``synthesis/synthesis.json``)."""
    js = _read_json(path) or {}
    keep = ("objectives", "objective", "terms", "parameters", "derived", "modification",
            "margin_um", "evaluations", "search_seconds", "check_seconds", "stopped",
            "budget_ran_out", "claimed", "verdict", "min_clearance_um", "slacks_um")
    return {k: js.get(k) for k in keep}


def _executor(args):
    if getattr(args, "scheduler", None):
        try:
            return DaskCluster(args.scheduler)
        except ValueError as exc:
            raise DesignError(str(exc)) from None
    return ProcessPool(args.jobs)


def check_args(args) -> None:
    if args.jobs < 1:
        raise DesignError(f"--jobs {args.jobs}: must be >= 1")
    if not args.timeout > 0:
        raise DesignError(f"--timeout {args.timeout:g}: must be > 0 s")


def run_family(args) -> int:
    """Run every member of the family file ``args.family``; ``args`` carries the CLI options.
    Exit status: 0 every member ran (OK or WARNINGS), 3 some member interferes, 1 some member
    failed; an interrupt (Ctrl-C, SIGTERM) propagates after the running members were stopped
    (the next run completes the family)."""
    check_args(args)
    fam = load_family(args.family)
    executor = _executor(args)
    with atomic.output_root(args.out) as root:
        out_root = atomic.design_path(root, fam.name)
        out_root.mkdir(exist_ok=True)
        with atomic.design_lock(out_root):       # one batch at a time in a family folder
            atomic.recover(out_root)             # undo what killed member runs left
            return _run_members(args, fam, executor, out_root)


def install_member(stage: Path, out_root: Path, name: str) -> None:
    """Move the complete member folder ``stage`` to ``out_root/name``: the earlier folder is
    set aside and dropped only once the new one is in place (put back on any failure, and by
    the next run after a kill). An interrupt waits until the new folder is in place and the
    earlier one dropped: one that came between the two would put back the earlier folder of a
    member that had completed."""
    with atomic.signals_held(), \
            atomic.design_output(out_root, name, keep_existing=False) as folder:
        os.replace(stage, folder)        # onto the empty folder design_output made


def stored_outcome(member: FamilyMember, member_dir: Path):
    """The record and result of the complete member folder on disk, whatever its inputs, or
    None."""
    rec = _read_json(member_dir / RECORD)
    result = _read_json(member_dir / "result.json")
    if isinstance(rec, dict) and rec.get("status") in COMPLETED and isinstance(result, dict) \
            and result.get("name") == member.name:
        return rec, result
    return None


def _take(args, job: dict, out: dict, out_root: Path) -> tuple[dict, dict | None]:
    """The record of one member run; a completed member's folder (with its record) replaces
    the earlier one, any other outcome leaves the earlier folder as it was."""
    name = job["name"]
    atomic.write_text(out_root / f"{name}.log", out.get("log", ""))
    stage = Path(out["scratch"]) / name
    rec, result = classify(out, stage, args.timeout)
    rec = {"name": name, "hash": job["hash"], **rec,
           "wall_time_s": round(out.get("seconds", 0.0), 2)}
    made = stage / SYNTHESIS_DIR
    if job["options"].get("synthesis") and (made / "synthesis.json").is_file():
        rec["synthesis"] = synthesis_record(made / "synthesis.json")
        # the member template in the family folder is the synthesised one (re-runnable alone)
        atomic.write_text(out_root / f"{name}.toml",
                          (made / f"{name}.toml").read_text(encoding="utf-8"))
    if rec["status"] in COMPLETED:
        atomic.write_json(stage / RECORD, rec)
        install_member(stage, out_root, name)
    elif (out_root / name).is_dir():
        rec["message"] = (f"{rec['message']} " if rec["message"] else "") + \
            f"(earlier outputs kept in {name}/)"
    return rec, result


def _rows_on_disk(fam: Family, out_root: Path, records: dict, results: dict):
    """Manifest rows and records that describe the member folders as they are: this run's
    outcome where there is one, else the complete earlier folder's record, else the earlier
    manifest's row."""
    earlier = _read_json(out_root / "manifest.json")
    earlier_rows = {r.get("name"): r for r in (earlier or {}).get("members", [])
                    if isinstance(r, dict)} if isinstance(earlier, dict) else {}
    rows, ordered = [], []
    for m in fam.members:
        if m.name in records:
            rec, result = records[m.name], results[m.name]
        elif (found := stored_outcome(m, out_root / m.name)) is not None:
            rec, result = found
        elif m.name in earlier_rows:
            old = earlier_rows[m.name]
            row = member_row(m, {"status": old.get("status", "CRASH")}, None, fam.swept_keys)
            rows.append({k: old.get(k, v) for k, v in row.items()})
            ordered.append({"warnings": list(old.get("warning_messages") or [])})
            continue
        else:
            continue
        rows.append(member_row(m, rec, result, fam.swept_keys))
        ordered.append(rec)
    return rows, ordered


def _run_members(args, fam: Family, executor, out_root: Path) -> int:
    options = run_options(args, fam)
    code = code_digest()
    members = {m.name: m for m in fam.members}
    records: dict[str, dict] = {}
    results: dict[str, dict | None] = {}
    jobs = []
    t0 = time.perf_counter()
    for m in fam.members:
        digest = m.content_hash(dict(options, code=code))
        member_dir = out_root / m.name
        if m.error:
            atomic.write_text(out_root / f"{m.name}.log", m.error + "\n")
            records[m.name] = {"name": m.name, "hash": digest, "status": "INVALID_INPUT",
                               "verdict": "", "message": m.error, "warnings": [],
                               "wall_time_s": 0.0}
            results[m.name] = None
            continue
        found = None if args.force else reusable(m, member_dir, digest, options)
        if found:
            records[m.name], results[m.name] = found
            continue
        text = member_toml(fam, m)           # the earlier folder stays until replaced
        atomic.write_text(out_root / f"{m.name}.toml", text)
        jobs.append({"name": m.name, "hash": digest, "toml": text, "options": options,
                     "timeout": args.timeout, "out_root": str(out_root.resolve()),
                     "code": code})
    reused = sum(1 for r in records.values() if r["status"] in COMPLETED)
    print(f"family {fam.name}: {len(fam.members)} members, {len(jobs)} to run, {reused} "
          f"reused (inputs unchanged, outputs complete), on {executor.label} -> {out_root}",
          flush=True)
    if fam.nominal_note:
        print(f"  note: {fam.nominal_note}", flush=True)
    for name, rec in records.items():
        if rec["status"] == "INVALID_INPUT":
            print(f"  {name}: INVALID_INPUT: {rec['message']}", flush=True)
    done = 0
    progress = make_progress(len(jobs))
    run_info = {"executor": executor.label, "members_run": len(jobs),
                "members_reused": reused, "options": options, "timeout_s": args.timeout,
                "gearcad_code": code[:16]}
    try:
        with progress, closing(executor.run(jobs, out_root, progress.stage)) as outcomes:
            for job, out in outcomes:
                name = job["name"]
                try:
                    records[name], results[name] = _take(args, job, out, out_root)
                finally:
                    shutil.rmtree(out["scratch"], ignore_errors=True)
                done += 1
                progress.finished(member_row(members[name], records[name], results[name],
                                             fam.swept_keys),
                                  records[name]["status"] not in COMPLETED)
    except KeyboardInterrupt:    # Ctrl-C or SIGTERM: the members were stopped and put back
        print(f"stopped: {done} of {len(jobs)} members finished in this run; run the same "
              "command again to complete the family (finished members are kept, the others "
              "keep their earlier outputs)", flush=True)
        # a member's folder may be replaced before its outcome is counted (the interrupt can
        # land in between): which folders hold this run's members is read from the disk
        installed = {j["name"] for j in jobs
                     if (_read_json(out_root / j["name"] / RECORD) or {}).get("hash")
                     == j["hash"]}
        if done or installed:    # the manifest names the folders as they are now
            rows, ordered = _rows_on_disk(fam, out_root, records, results)
            finished = ({j["name"] for j in jobs} & set(records)) | installed
            write_manifest(out_root, fam, rows, ordered, dict(
                run_info, interrupted=True, elapsed_s=round(time.perf_counter() - t0, 2),
                members_not_run=[j["name"] for j in jobs if j["name"] not in finished]))
        raise
    ordered = [records[m.name] for m in fam.members]
    rows = [member_row(m, records[m.name], results[m.name], fam.swept_keys)
            for m in fam.members]
    elapsed = time.perf_counter() - t0
    write_manifest(out_root, fam, rows, ordered, dict(run_info, elapsed_s=round(elapsed, 2)))
    plot_family(rows, fam, out_root / "family.png")
    for r in rows:
        if r["status"] != "OK":
            extra = f" (max penetration {r['max_penetration_um']} um)" \
                if r["status"] == "INTERFERENCE" and r["max_penetration_um"] is not None else ""
            print(f"  {r['name']}: {r['status']}{extra}: {r['message']}", flush=True)
    print(f"done in {elapsed:.1f} s ({len(jobs)} run, {reused} reused): {outcome_text(rows)} "
          f"-> {out_root}", flush=True)
    if any(r["status"] not in COMPLETED for r in rows):
        return 1
    if any(r["status"] == "INTERFERENCE" for r in rows):
        return 3
    return 0

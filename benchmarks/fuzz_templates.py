"""A seeded mutation fuzzer over the reference template.

Each mutation changes the reference template in one way (a key deleted or duplicated, a value
of the wrong type, NaN, infinity, zero, negative, huge or tiny, a huge integer, a very long or
non-ASCII string, an extra section or key, broken syntax, a truncated file, stray bytes) and
runs it through the command line, in this process, stopping after the analysis:

    gearcad run MUTANT.toml --out ROOT --skip-build --skip-check --samples 101   (name mutations)
    gearcad analyze MUTANT.toml --samples 101 --json ROOT/analysis.json          (the others)

Every outcome must be a report (exit 0) or one line on stderr with exit 2: never a traceback,
never a file outside ROOT. The outcomes are counted by message class.

    python benchmarks/fuzz_templates.py --mutations 3000 [--seed 1]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import os
import random
import re
import sys
import time
import tomllib
import traceback
from collections import Counter
from pathlib import Path

import tomli_w

REFERENCE = Path(__file__).resolve().parents[1] / "templates" / "hd20-i80-published.toml"

KINDS = ("delete_key", "duplicate_key", "change_type", "nan", "infinity", "zero", "negative",
         "huge", "tiny", "huge_integer", "long_string", "non_ascii", "extra_section",
         "extra_key", "broken_syntax", "truncated", "stray_bytes", "bad_name", "optional_key",
         "perturb")

#: message classes, first match wins (the one-line error of an exit-2 outcome)
CLASSES = (
    ("not_a_template_file", r"binary file|not UTF-8|UTF-16|is empty|larger than the limit|"
                            r"is a folder|not a regular file|cannot be read"),
    ("toml_syntax", r"not valid TOML|not a usable TOML"),
    ("bad_name", r"a name must be"),
    ("unknown_key", r"unknown key|unknown section"),
    ("missing_key", r"missing required key"),
    ("wrong_type", r"must be a number|must be an integer|must be true or false|"
                   r"must be a non-empty string"),
    ("not_finite", r"must be finite|too large a number"),
    ("out_of_range", r"must be > 0|must be >= |must lie in|must be one of|must be below|"
                     r"must exceed"),
    ("tooth_geometry", r"^tooth\.|common tangent|concave arc|convex arc|tip is|root point"),
    ("tooth_counts", r"z_circular_spline|lobes"),
    ("solve_failed", r"."),
)

_VALUE_LINE = re.compile(r"^(\s*)([A-Za-z_][A-Za-z0-9_]*)\s*=\s*(.+?)\s*(#.*)?$")


def reference() -> tuple[str, dict]:
    text = REFERENCE.read_text(encoding="utf-8")
    return text, tomllib.loads(text)


def _leaves(raw: dict) -> list[tuple[str, str]]:
    """(section, key) of every value; section "" for the top level."""
    out = []
    for k, v in raw.items():
        if isinstance(v, dict):
            out += [(k, kk) for kk in v]
        else:
            out.append(("", k))
    return out


def _set(raw: dict, sec: str, key: str, value) -> dict:
    (raw if not sec else raw.setdefault(sec, {}))[key] = value
    return raw


def _dump(raw: dict) -> str:
    return tomli_w.dumps(raw)


def _literal(v) -> str:
    """A TOML literal for values tomli_w does not write (NaN, inf, huge integers)."""
    if isinstance(v, float) and math.isnan(v):
        return "nan"
    if isinstance(v, float) and math.isinf(v):
        return "inf" if v > 0 else "-inf"
    return tomli_w.dumps({"x": v})[4:].strip()


def _with_literal(text: str, sec: str, key: str, literal: str) -> str:
    """The reference text with ``sec.key`` set to the TOML ``literal`` (added if missing)."""
    lines = text.splitlines()
    current = ""
    for i, line in enumerate(lines):
        s = line.strip()
        if s.startswith("[") and not s.startswith("[["):
            current = s.strip("[]").split("]")[0].strip()
            continue
        m = _VALUE_LINE.match(line)
        if m and current == sec and m.group(2) == key:
            lines[i] = f"{m.group(1)}{key} = {literal}"
            return "\n".join(lines) + "\n"
    if not sec:
        return f"{key} = {literal}\n" + text
    for i, line in enumerate(lines):
        if line.strip().startswith(f"[{sec}]"):
            lines.insert(i + 1, f"{key} = {literal}")
            return "\n".join(lines) + "\n"
    return text + f"\n[{sec}]\n{key} = {literal}\n"


def _numeric_leaves(raw: dict) -> list[tuple[str, str]]:
    return [(s, k) for s, k in _leaves(raw)
            if isinstance((raw[s] if s else raw)[k], (int, float))
            and not isinstance((raw[s] if s else raw)[k], bool)]


def optional_keys() -> list[tuple[str, str, type]]:
    """Every key of the schema with its type (for mutations that add optional keys)."""
    from gearcad.core.schema import SECTIONS

    return [(sec, key, spec.kind) for sec, keys in SECTIONS.items() for key, spec in keys.items()]


def mutate(rng: random.Random, kind: str, text: str, raw: dict) -> str | bytes:
    """One mutant of the reference (``text``, parsed ``raw``) of the given kind."""
    import copy

    raw = copy.deepcopy(raw)
    leaves = _leaves(raw)
    nums = _numeric_leaves(raw)
    if kind == "delete_key":
        sec, key = rng.choice(leaves)
        del (raw[sec] if sec else raw)[key]
        return _dump(raw)
    if kind == "duplicate_key":
        lines = text.splitlines()
        idx = [i for i, ln in enumerate(lines) if _VALUE_LINE.match(ln)]
        i = rng.choice(idx)
        m = _VALUE_LINE.match(lines[i])
        again = rng.choice([m.group(3), "1", "0.5", '"x"'])
        lines.insert(i + 1, f"{m.group(2)} = {again}")
        return "\n".join(lines) + "\n"
    if kind == "change_type":
        sec, key = rng.choice(leaves)
        value = rng.choice(["text", True, [1, 2], {"a": 1}, 3, 2.5, "", [], [[1], ["a"]],
                            {"nested": {"deeper": 1}}])
        return _dump(_set(raw, sec, key, value))
    if kind in ("nan", "infinity", "zero", "negative", "huge", "tiny", "huge_integer"):
        sec, key = rng.choice(nums)
        v = (raw[sec] if sec else raw)[key]
        if kind == "nan":
            lit = "nan"
        elif kind == "infinity":
            lit = rng.choice(["inf", "-inf", "+inf"])
        elif kind == "zero":
            lit = rng.choice(["0", "0.0", "-0.0"])
        elif kind == "negative":
            lit = _literal(-abs(v) if v else -1)
        elif kind == "huge":
            lit = rng.choice(["1e300", "1.7e308", "1e30", "1e12", repr(float(v) * 1e6)])
        elif kind == "tiny":
            lit = rng.choice(["1e-300", "5e-324", "1e-12", repr(float(v) * 1e-9)])
        else:
            lit = rng.choice([str(2**63 - 1), str(10**30), "9" * 400, str(-(10**20)),
                              str(10**6)])
        return _with_literal(text, sec, key, lit)
    if kind == "long_string":
        sec, key = rng.choice(leaves)
        n = rng.choice([101, 1000, 100_000, 400_000])
        return _dump(_set(raw, sec, key, rng.choice("ab-_.") * n))
    if kind == "non_ascii":
        sec, key = rng.choice(leaves + [("", "name")] * 3)
        s = rng.choice(["齿轮-80", "Zahnrad_ä", "cösine", "ellipse\u200b", "\u202ename",
                        "emoji-\U0001f527", "tab\there", "new\nline", "nul\x00byte"])
        return _dump(_set(raw, sec, key, s))
    if kind == "extra_section":
        name = rng.choice(["bogus", "Gear", "tooth2", "check.extra", "", "名前"])
        return text + "\n" + _dump({name: {"x": 1}}) if name else text + "\n[\"\"]\nx = 1\n"
    if kind == "extra_key":
        sec = rng.choice([s for s in raw if isinstance(raw[s], dict)] + [""])
        return _dump(_set(raw, sec, rng.choice(["modul", "Ha", "x", "extra_key"]), 1.0))
    if kind == "broken_syntax":
        lines = text.splitlines()
        i = rng.randrange(len(lines))
        edit = rng.choice(["no_equals", "open_bracket", "open_quote", "garbage", "bad_table"])
        if edit == "no_equals":
            lines[i] = lines[i].replace("=", " ", 1) or "x"
        elif edit == "open_bracket":
            lines.insert(i, "[gear")
        elif edit == "open_quote":
            lines.insert(i, 'name2 = "unterminated')
        elif edit == "garbage":
            lines.insert(i, rng.choice(["}{", "= 1", "a = = 2", "[[]]", "x = [1, 2", "x = 1 2"]))
        else:
            lines.insert(i, "[[gear]]")
        return "\n".join(lines) + "\n"
    if kind == "truncated":
        data = text.encode()
        return data[:rng.randrange(0, len(data))]
    if kind == "stray_bytes":
        data = bytearray(text.encode())
        for _ in range(rng.randint(1, 8)):
            data.insert(rng.randrange(len(data)), rng.choice([0x00, 0xff, 0xc3, 0x80, 0xfe]))
        if rng.random() < 0.2:
            data = bytearray(rng.randbytes(rng.randint(1, 3000)))
        return bytes(data)
    if kind == "bad_name":
        name = rng.choice(["../../escape", "/abs/path", "x/y", "..", ".", ".hidden", "a\\b",
                           "a" * 101, "with space", "semi;colon", "~", "-", "a" * 100,
                           "ok.name_1-2", "C:name", "\u00e9t\u00e9", "x" + "/.." * 3])
        return _dump(_set(raw, "", "name", name))
    if kind == "optional_key":
        sec, key, typ = rng.choice(optional_keys())
        value = {float: rng.choice([0.5, 1.0, 7.0, 1e-4, 100.0, -1.0]),
                 int: rng.choice([0, 1, 2, 3, 8, 100, -2]),
                 bool: rng.choice([True, False]),
                 str: rng.choice(["cup", "hat", "ellipse", "cosine", "nope"])}.get(typ, 1)
        return _dump(_set(raw, sec, key, value))
    if kind == "perturb":
        for sec, key in rng.sample(nums, rng.randint(1, 3)):
            v = (raw[sec] if sec else raw)[key]
            v = v + rng.choice([-2, -1, 1, 2]) if isinstance(v, int) else v * rng.uniform(0.9, 1.1)
            _set(raw, sec, key, v)
        return _dump(raw)
    raise ValueError(kind)


def mutations(n: int, seed: int = 1):
    """``n`` (kind, mutant) pairs, every kind in turn, values drawn from ``seed``."""
    rng = random.Random(seed)
    text, raw = reference()
    for i in range(n):
        kind = KINDS[i % len(KINDS)]
        yield kind, mutate(rng, kind, text, raw)


def classify(rc: int, err: str) -> str:
    if rc == 0:
        return "accepted"
    line = err.strip()
    for name, pattern in CLASSES:
        if re.search(pattern, line):
            return name
    return "solve_failed"


def _files(root: Path) -> set[Path]:
    return {p for p in root.rglob("*")}


def run_one(kind: str, mutant: str | bytes, work: Path) -> dict:
    """Run one mutant in ``work`` (a scratch folder, also the working folder); returns the
    outcome: ``class``, ``rc``, ``error`` and ``problem`` (None when the outcome is proper)."""
    from gearcad.cli import main

    work.mkdir(parents=True, exist_ok=True)
    path = work / "mutant.toml"
    if isinstance(mutant, bytes):
        path.write_bytes(mutant)
    else:
        path.write_text(mutant, encoding="utf-8", errors="surrogatepass")
    root = work / "out"
    if kind == "bad_name":
        argv = ["run", str(path), "--out", str(root), "--skip-build", "--skip-check",
                "--samples", "101"]
    else:
        argv = ["analyze", str(path), "--samples", "101", "--json", str(root / "analysis.json")]
    outside_before = _files(work.parent) - _files(root) if root.exists() else _files(work.parent)
    out, err = io.StringIO(), io.StringIO()
    cwd = os.getcwd()
    problem = None
    try:
        os.chdir(work)
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            rc = main(argv)
    except Exception:   # a traceback: the one outcome that must never happen
        rc = -1
        problem = "traceback: " + traceback.format_exc().strip().splitlines()[-1]
    finally:
        os.chdir(cwd)
    e = err.getvalue()
    if problem is None and rc not in (0, 2):
        problem = f"exit status {rc}"
    if problem is None and rc == 2 and len(e.strip().splitlines()) != 1:
        problem = f"{len(e.strip().splitlines())} lines on stderr"
    if problem is None and rc == 2 and root.exists() and any(root.rglob("*")):
        problem = "a refused input left files under the output root"
    after = _files(work.parent)
    inside = _files(root) if root.exists() else set()
    new_outside = after - inside - outside_before - {root}
    if problem is None and kind == "bad_name" and Path("/abs/path").exists():
        new_outside.add(Path("/abs/path"))
    if problem is None and new_outside:
        problem = f"wrote outside the output root: {sorted(map(str, new_outside))[:3]}"
    return {"kind": kind, "rc": rc, "class": classify(rc, e) if rc in (0, 2) else "FAILED",
            "error": e.strip()[:300], "problem": problem}


def campaign(n: int, seed: int, scratch: Path, progress=None, examples=None
             ) -> tuple[Counter, list[dict]]:
    """Run ``n`` mutations; returns the counts by class and the improper outcomes.
    ``examples``: a dict that receives the first message of each class."""
    import shutil

    counts: Counter = Counter()
    problems = []
    examples = {} if examples is None else examples
    for i, (kind, mutant) in enumerate(mutations(n, seed)):
        work = scratch / "box" / "work"
        if work.parent.exists():
            shutil.rmtree(work.parent)
        r = run_one(kind, mutant, work)
        counts[r["class"]] += 1
        examples.setdefault(r["class"], f"{kind}: {r['error']}")
        if r["problem"]:
            problems.append(dict(r, index=i))
        if progress and (i + 1) % 250 == 0:
            progress(f"  {i + 1}/{n}")
    return counts, problems


def main(argv=None) -> int:
    import tempfile

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--mutations", type=int, default=3000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gearcad-fuzz-") as tmp:
        examples: dict = {}
        counts, problems = campaign(args.mutations, args.seed, Path(tmp),
                                    progress=lambda m: print(m, file=sys.stderr, flush=True),
                                    examples=examples)
    dt = time.perf_counter() - t0
    refused = sum(v for k, v in counts.items() if k not in ("accepted", "FAILED"))
    print(f"{args.mutations} mutations (seed {args.seed}) in {dt:.1f} s: "
          f"{counts['accepted']} accepted, {refused} refused (exit 2, one line), "
          f"{len(problems)} improper")
    print("| outcome | mutations | first message of the class |\n|---|---:|---|")
    for name in ["accepted"] + [c for c, _ in CLASSES] + ["FAILED"]:
        if counts.get(name):
            ex = examples.get(name, "").replace("gearcad: error: ", "")
            ex = re.sub(r"'[^']*mutant\.toml'", "'mutant.toml'", ex)[:110]
            print(f"| {name} | {counts[name]} | {ex.replace('|', '/')} |")
    for p in problems[:20]:
        print(f"IMPROPER #{p['index']} {p['kind']}: {p['problem']} ({p['error'][:120]})")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())

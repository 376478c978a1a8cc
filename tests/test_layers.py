"""The package's layers: imports run one way, down, with no circle, and the core stays pure.

Layers, top to bottom: cli -> family -> api -> checks -> solids, engineering -> pictures -> files
-> core.
Every import of a gearcad module is counted, also those inside functions (lazy imports).
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "gearcad"

RANK = {"core": 0, "files": 1, "pictures": 2, "engineering": 3, "solids": 3, "checks": 4,
        "api": 5, "family": 6, "cli": 7, "__init__": 8, "__main__": 8}
HEAVY = ("build123d", "OCP", "trimesh", "fcl", "matplotlib", "cadquery", "ezdxf", "shapely",
         "manifold3d", "dask", "distributed", "numba", "llvmlite")


def module_name(path: Path) -> str:
    rel = path.relative_to(PKG.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PKG.rglob("*.py"))}


def imports_of(path: Path) -> set[str]:
    """Absolute names of every module imported anywhere in the file."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    name = module_name(path)
    pkg = name if path.name == "__init__.py" else name.rpartition(".")[0]
    out = set()
    # imports under ``if TYPE_CHECKING:`` never run (annotations only): not counted
    skip = {id(n) for blk in ast.walk(tree) if isinstance(blk, ast.If)
            and isinstance(blk.test, ast.Name) and blk.test.id == "TYPE_CHECKING"
            for stmt in blk.body for n in ast.walk(stmt)}
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[: len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            out.add(mod)
            for a in node.names:       # from gearcad.files import outputs
                out.add(f"{mod}.{a.name}")
    return out


def internal_graph() -> dict[str, set[str]]:
    mods = modules()
    graph = {}
    for name, path in mods.items():
        graph[name] = {m for m in imports_of(path) if m in mods and m != name}
    return graph


def layer(mod: str) -> str:
    parts = mod.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def test_every_module_has_a_layer():
    assert {layer(m) for m in modules()} <= set(RANK)


def test_no_import_cycle():
    graph = internal_graph()
    # the package's own __init__ re-exports the API; it is the root, so leave it out of the walk
    graph = {k: {v for v in vs if v != "gearcad"} for k, vs in graph.items() if k != "gearcad"}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node):
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycle = stack[stack.index(nxt):] + [nxt]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if nxt not in state:
                visit(nxt)
        stack.pop()
        state[node] = 2

    for node in sorted(graph):
        if node not in state:
            visit(node)


def test_imports_run_down_the_layers():
    bad = []
    for mod, deps in internal_graph().items():
        for dep in deps:
            if dep == "gearcad":
                continue
            if RANK[layer(dep)] > RANK[layer(mod)]:
                bad.append(f"{mod} ({layer(mod)}) imports {dep} ({layer(dep)})")
    assert not bad, "\n".join(bad)


#: optional compiled kernels: the one core module that may import numba, inside a function
COMPILED = {"gearcad.core.kernels": {"numba"}}


def top_level_imports(path: Path) -> set[str]:
    """Top-level names of the modules imported at module level (not inside functions)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = set()
    for node in tree.body:
        if isinstance(node, ast.Import):
            out.update(a.name.split(".")[0] for a in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            out.add(node.module.split(".")[0])
    return out


def test_core_imports_only_numpy_scipy_and_the_standard_library():
    """numpy, scipy and the standard library; numba only in the compiled-kernel module, and
    only lazily (inside the function that compiles the kernels)."""
    allowed = {"numpy", "scipy", "gearcad"} | set(sys.stdlib_module_names)
    bad = []
    for mod, path in modules().items():
        if layer(mod) != "core":
            continue
        extra = COMPILED.get(mod, set())
        for imp in imports_of(path):
            top = imp.split(".")[0]
            if top == "__future__":
                continue
            if (top not in allowed | extra
                    or (top == "gearcad" and not imp.startswith("gearcad.core"))):
                bad.append(f"{mod} imports {imp}")
        lazy_only = top_level_imports(path) & extra
        if lazy_only:
            bad.append(f"{mod} imports {sorted(lazy_only)} at module level")
    assert COMPILED.keys() <= set(modules())
    assert not bad, "\n".join(bad)


#: the standard library's files-and-processes modules: the core computes and touches no file
FILES_AND_PROCESSES = {"os", "pathlib", "shutil", "signal", "subprocess", "tempfile", "fcntl",
                       "multiprocessing", "tomllib", "io", "glob", "threading", "socket"}


def test_core_touches_no_file_and_no_process():
    bad = []
    for mod, path in modules().items():
        if layer(mod) != "core":
            continue
        tree = ast.parse(path.read_text(encoding="utf-8"))
        # reading a setting from the environment is allowed; nothing else of os
        os_uses = {n.attr for n in ast.walk(tree) if isinstance(n, ast.Attribute)
                   and isinstance(n.value, ast.Name) and n.value.id == "os"}
        for imp in imports_of(path):
            top = imp.split(".")[0]
            if top == "os" and imp == "os" and os_uses <= {"environ", "getenv"}:
                continue
            if top in FILES_AND_PROCESSES:
                bad.append(f"{mod} imports {imp}")
        for node in ast.walk(tree):
            if isinstance(node, ast.Call) and isinstance(node.func, ast.Name) \
                    and node.func.id == "open":
                bad.append(f"{mod} calls open() at line {node.lineno}")
    assert not bad, "\n".join(bad)


def test_cli_holds_one_module_per_command():
    from gearcad.cli import COMMANDS

    cli_modules = {p.stem for p in (PKG / "cli").glob("*.py")} - {"__init__", "__main__"}
    assert cli_modules == {m.rsplit(".", 1)[1] for m, _ in COMMANDS.values()}


def _loaded_after(code: str) -> list[str]:
    probe = code + "\nimport json, sys\nprint(json.dumps(sorted(sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    return [m for m in json.loads(out.splitlines()[-1]) if m.split(".")[0] in HEAVY]


@pytest.mark.parametrize("mod", sorted(m for m in modules() if layer(m) == "core"))
def test_core_module_loads_no_heavy_library(mod):
    assert _loaded_after(f"import {mod}") == []


def test_api_analysis_and_check_load_no_heavy_library(reference_path):
    """The analysis and the 2D check load no CAD, mesh or plotting library; numba only for
    the compiled contact test (and not at all with ``GEARCAD_PURE`` set)."""
    code = (f"import gearcad\nd = gearcad.load_design({str(reference_path)!r})\n"
            "a = gearcad.analyze(d, samples=201)\n"
            "r = gearcad.check(a, angles=5, coning=False)\nassert r.verdict")
    loaded = _loaded_after(code)
    assert {m.split(".")[0] for m in loaded} <= {"numba", "llvmlite"}
    assert _loaded_after("import os\nos.environ['GEARCAD_PURE'] = '1'\n" + code) == []


def test_import_gearcad_loads_no_numpy():
    probe = "import gearcad, sys\nprint('numpy' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True).stdout
    assert out.split()[-1] == "False"

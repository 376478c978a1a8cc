"""``gearcad render MESH... --png PATH``: a shaded picture of STL meshes or STEP parts.

Every input is checked before anything is drawn: it must exist and be an STL file (binary, its
size matching its triangle count, or ASCII ``solid ... facet``) or a STEP file with at least one
solid in it, read through the CAD layer (build123d) and meshed at a chord error of 0.01 mm.
"""

from __future__ import annotations

import argparse
import os
import struct
import tempfile
from contextlib import contextmanager
from pathlib import Path

from gearcad.cli import number
from gearcad.core.errors import DesignError, GearcadError

STEP_SUFFIXES = (".step", ".stp")
GLTF_SUFFIXES = (".glb", ".gltf")
#: chord error of the mesh a STEP part is drawn with, mm (a picture, not an export)
STEP_PICTURE_TOLERANCE = 1e-2


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("meshes", nargs="+", help="STL, STEP or glTF/GLB files (drawn together)")
    p.add_argument("--png", required=True, help="output PNG")
    p.add_argument("--elev", type=number(-90.0, 90.0), default=28.0,
                   help="view elevation, degrees (-90 to 90)")
    p.add_argument("--azim", type=number(-3600.0, 3600.0), default=-60.0,
                   help="view azimuth, degrees")
    p.add_argument("--title", default="", help="title printed on the picture")
    p.add_argument("--window", type=number(-1e6, 1e6), nargs=3, metavar=("X", "Y", "SPAN"),
                   default=None,
                   help="close-up: the square SPAN mm wide around (X, Y) mm (e.g. the teeth in "
                        "mesh at the major axis: 0 25.6 2 with --elev -90 --azim 90)")
    p.add_argument("--edge-angle", type=number(0.0, 180.0), default=25.0, metavar="DEG",
                   help="draw edges where faces meet at more than DEG degrees (default 25)")


def check_mesh_file(path: str) -> Path:
    """``path`` if it is a readable STL file with at least one triangle or a file with a STEP
    header; else one line."""
    p = Path(path)
    label = f"mesh {path!r}"
    if p.is_dir():
        raise DesignError(f"{label}: is a folder, not a mesh file")
    if not p.exists():
        raise DesignError(f"{label}: no such file")
    if not p.is_file():
        raise DesignError(f"{label}: not a regular file")
    try:
        size = p.stat().st_size
        with open(p, "rb") as fh:
            head = fh.read(84)
            text_probe = head + fh.read(4096 - 84)
    except OSError as exc:
        raise DesignError(f"{label}: cannot be read ({exc.strerror or type(exc).__name__})"
                          ) from None
    if p.suffix.lower() in STEP_SUFFIXES:
        if text_probe.lstrip().startswith(b"ISO-10303-21;"):
            return p
        raise DesignError(f"{label}: not a STEP file (no 'ISO-10303-21;' header)")
    if p.suffix.lower() == ".glb":
        if head[:4] == b"glTF":
            return p
        raise DesignError(f"{label}: not a binary glTF file (no 'glTF' header)")
    if p.suffix.lower() == ".gltf":
        if text_probe.lstrip().startswith(b"{"):
            return p
        raise DesignError(f"{label}: not a glTF file (no JSON object)")
    if p.suffix.lower() != ".stl":
        raise DesignError(f"{label}: not an STL or STEP file, nor glTF (render reads .stl, "
                          f".step, .stp, .glb, .gltf)")
    if len(head) == 84:
        (n,) = struct.unpack("<I", head[80:84])
        if n > 0 and size == 84 + 50 * n:
            return p
    if text_probe.lstrip().lower().startswith(b"solid") and b"facet" in text_probe.lower():
        return p
    raise DesignError(f"{label}: not a valid STL (neither a binary STL whose size matches its "
                      f"triangle count nor ASCII 'solid ... facet')")


@contextmanager
def _quiet_fds():
    """The CAD kernel's STEP reader prints its parse messages on the process's stdout and
    stderr: they are silenced while it reads (the one-line error says what went wrong)."""
    import sys

    sys.stdout.flush()
    sys.stderr.flush()
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        yield
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


def step_as_stl(path: Path, folder: Path) -> Path:
    """The solids of the STEP file ``path`` as an STL in ``folder``; one line if it has none."""
    label = f"mesh {str(path)!r}"
    try:
        from build123d import import_step
    except ModuleNotFoundError:
        raise DesignError(f"{label}: reading STEP needs the CAD layer: pip install "
                          f"'gearcad[cad]' (or give the STL that gearcad build writes)") from None
    from gearcad.solids.export import export_stl

    try:
        with _quiet_fds():
            shape = import_step(str(path))
    except Exception as exc:
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise DesignError(f"{label}: the STEP file could not be read ({text[:200]})") from None
    if shape is None or not shape.solids():
        raise DesignError(f"{label}: no solid in the STEP file")
    stl = folder / f"{path.stem}.stl"
    export_stl(shape, stl, None, STEP_PICTURE_TOLERANCE, STEP_PICTURE_TOLERANCE)
    return stl


def run(args) -> int:
    if args.window is not None and not args.window[2] > 0:
        raise DesignError(f"--window SPAN {args.window[2]:g}: must be > 0 mm")
    meshes = [check_mesh_file(m) for m in args.meshes]
    if Path(args.png).suffix.lower() != ".png":
        raise DesignError(f"--png {args.png!r}: the picture is written as PNG; name it *.png")
    if Path(args.png).is_dir():
        raise DesignError(f"--png {args.png!r}: is a folder")
    from gearcad.pictures.render import render

    with tempfile.TemporaryDirectory(prefix="gearcad-render-") as tmp:
        meshes = [step_as_stl(m, Path(tmp)) if m.suffix.lower() in STEP_SUFFIXES else m
                  for m in meshes]
        _draw(render, meshes, args)
    print(f"wrote {args.png}")
    return 0


def _draw(render, meshes, args) -> None:
    try:
        render([str(m) for m in meshes], args.png, args.elev, args.azim, args.title,
               window=args.window, edge_angle_deg=args.edge_angle)
    except (GearcadError, KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:   # a mesh that passed the checks but trimesh cannot use
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise DesignError(f"render: could not draw {', '.join(map(str, meshes))} ({text})"
                          ) from None

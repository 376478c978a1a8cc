"""``gearcad render MESH... --png PATH``: a shaded picture of STL meshes.

Every input is checked before anything is drawn: it must exist and be an STL file (binary, its
size matching its triangle count, or ASCII ``solid ... facet``). STEP files are refused with one
line: ``gearcad build`` writes an STL beside every STEP part.
"""

from __future__ import annotations

import argparse
import struct
from pathlib import Path

from gearcad.cli import number
from gearcad.core.errors import DesignError, GearcadError

STEP_SUFFIXES = (".step", ".stp")


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("meshes", nargs="+", help="STL files (drawn together)")
    p.add_argument("--png", required=True, help="output PNG")
    p.add_argument("--elev", type=number(-90.0, 90.0), default=28.0,
                   help="view elevation, degrees (-90 to 90)")
    p.add_argument("--azim", type=number(-3600.0, 3600.0), default=-60.0,
                   help="view azimuth, degrees")
    p.add_argument("--title", default="", help="title printed on the picture")


def check_mesh_file(path: str) -> Path:
    """``path`` if it is a readable STL file with at least one triangle; else one line."""
    p = Path(path)
    label = f"mesh {path!r}"
    if p.suffix.lower() in STEP_SUFFIXES:
        stl = p.with_suffix(".stl")
        hint = f" (try {str(stl)!r})" if stl.is_file() else ""
        raise DesignError(f"{label}: STEP is not read by render; give the STL that gearcad "
                          f"build writes beside each STEP part{hint}")
    if p.is_dir():
        raise DesignError(f"{label}: is a folder, not a mesh file")
    if not p.exists():
        raise DesignError(f"{label}: no such file")
    try:
        size = p.stat().st_size
        with open(p, "rb") as fh:
            head = fh.read(84)
            text_probe = head + fh.read(4096 - 84)
    except OSError as exc:
        raise DesignError(f"{label}: cannot be read ({exc.strerror or type(exc).__name__})"
                          ) from None
    if p.suffix.lower() != ".stl":
        raise DesignError(f"{label}: not an STL file (render reads .stl meshes)")
    if len(head) == 84:
        (n,) = struct.unpack("<I", head[80:84])
        if n > 0 and size == 84 + 50 * n:
            return p
    if text_probe.lstrip().lower().startswith(b"solid") and b"facet" in text_probe.lower():
        return p
    raise DesignError(f"{label}: not a valid STL (neither a binary STL whose size matches its "
                      f"triangle count nor ASCII 'solid ... facet')")


def run(args) -> int:
    meshes = [check_mesh_file(m) for m in args.meshes]
    if Path(args.png).suffix.lower() != ".png":
        raise DesignError(f"--png {args.png!r}: the picture is written as PNG; name it *.png")
    if Path(args.png).is_dir():
        raise DesignError(f"--png {args.png!r}: is a folder")
    from gearcad.pictures.render import render

    try:
        render([str(m) for m in meshes], args.png, args.elev, args.azim, args.title)
    except (GearcadError, KeyboardInterrupt, MemoryError):
        raise
    except Exception as exc:   # a mesh that passed the checks but trimesh cannot use
        text = " ".join(str(exc).split()) or type(exc).__name__
        raise DesignError(f"render: could not draw {', '.join(map(str, meshes))} ({text})"
                          ) from None
    print(f"wrote {args.png}")
    return 0

"""``gearcad render MESH... --png PATH``: a shaded picture of STL meshes."""

from __future__ import annotations

import argparse

from pathlib import Path

from gearcad.core.errors import DesignError
from gearcad.pictures.render import render


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("meshes", nargs="+", help="STL or glTF/GLB files (drawn together)")
    p.add_argument("--png", required=True, help="output PNG")
    p.add_argument("--elev", type=float, default=28.0, help="view elevation, degrees")
    p.add_argument("--azim", type=float, default=-60.0, help="view azimuth, degrees")
    p.add_argument("--title", default="", help="title printed on the picture")
    p.add_argument("--window", type=float, nargs=3, metavar=("X", "Y", "SPAN"), default=None,
                   help="close-up: the square SPAN mm wide around (X, Y) mm (e.g. the teeth in "
                        "mesh at the major axis: 0 25.6 2 with --elev -90 --azim 90)")
    p.add_argument("--edge-angle", type=float, default=25.0, metavar="DEG",
                   help="draw edges where faces meet at more than DEG degrees (default 25)")


def run(args) -> int:
    if args.window is not None and not args.window[2] > 0:
        raise DesignError(f"--window {args.window[2]:g}: SPAN must be > 0 mm")
    for m in args.meshes:
        if not Path(m).is_file():
            raise DesignError(f"{m}: no such mesh file")
    render(args.meshes, args.png, args.elev, args.azim, args.title, window=args.window,
           edge_angle_deg=args.edge_angle)
    print(f"wrote {args.png}")
    return 0

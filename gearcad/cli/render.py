"""``gearcad render MESH... --png PATH``: a shaded picture of STL meshes."""

from __future__ import annotations

import argparse

from gearcad.pictures.render import render


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("meshes", nargs="+", help="STL files (drawn together)")
    p.add_argument("--png", required=True, help="output PNG")
    p.add_argument("--elev", type=float, default=28.0, help="view elevation, degrees")
    p.add_argument("--azim", type=float, default=-60.0, help="view azimuth, degrees")
    p.add_argument("--title", default="", help="title printed on the picture")


def run(args) -> int:
    render(args.meshes, args.png, args.elev, args.azim, args.title)
    print(f"wrote {args.png}")
    return 0

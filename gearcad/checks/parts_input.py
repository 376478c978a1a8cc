"""Parts from elsewhere: a flexspline or circular spline read from a STEP file for the mesh
check of the built parts (:mod:`gearcad.checks.parts_check`), checked first for being one
valid solid on the design's axis and of the design's size.

- **One valid solid**: the file holds exactly one solid, and OCCT's ``BRepCheck_Analyzer``
  finds it valid.
- **On the axis**: the centre of mass lies on the z axis within ``AXIS_TOL`` (a toothed ring
  of evenly spaced teeth has its centre of mass on its axis), and the principal axis of
  inertia nearest to z lies within ``TILT_TOL`` of it.
- **Of the design's size**: the largest and smallest radius of the part's tooth band (the FS
  tip and root, the CS root and tip) near the +y axis, measured on the solid's section at mid
  face width, lie within ``SIZE_TOL`` of the design's, and a tooth (FS) or a tooth space (CS)
  is centred on the +y axis within a quarter pitch.

Each failure is one :class:`~gearcad.core.errors.BuildError` (unreadable file, no solid) or
:class:`~gearcad.core.errors.DesignError` (wrong axis or size) line naming the file.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gearcad.checks import part_sections as PS
from gearcad.core.errors import BuildError, DesignError

AXIS_TOL = 1e-3      # mm: centre of mass off the z axis
TILT_TOL = 1e-4      # rad: principal axis off z
SIZE_TOL = 0.02      # mm: tip and root radii off the design's

ROLES = ("flexspline", "circular_spline")


def read_step_solid(path) -> object:
    """The one solid of a STEP file (an OCP TopoDS_Solid); BuildError naming the file."""
    from OCP.IFSelect import IFSelect_RetDone
    from OCP.STEPControl import STEPControl_Reader
    from OCP.TopAbs import TopAbs_SOLID
    from OCP.TopExp import TopExp_Explorer
    from OCP.TopoDS import TopoDS

    p = Path(path)
    if not p.is_file():
        raise BuildError(f"{p}: no such file")
    reader = STEPControl_Reader()
    if reader.ReadFile(str(p)) != IFSelect_RetDone:
        raise BuildError(f"{p.name}: not a readable STEP file")
    reader.TransferRoots()
    shape = reader.OneShape()
    solids = []
    ex = TopExp_Explorer(shape, TopAbs_SOLID)
    while ex.More():
        solids.append(TopoDS.Solid(ex.Current()))
        ex.Next()
    if len(solids) != 1:
        raise BuildError(f"{p.name}: holds {len(solids)} solids, the check takes one part "
                         f"(one solid) per file")
    return solids[0]


def _mass_axis(solid):
    from OCP.BRepGProp import BRepGProp
    from OCP.GProp import GProp_GProps

    props = GProp_GProps()
    BRepGProp.VolumeProperties_s(solid, props)
    c = props.CentreOfMass()
    pp = props.PrincipalProperties()
    axes = [pp.FirstAxisOfInertia(), pp.SecondAxisOfInertia(), pp.ThirdAxisOfInertia()]
    tilt = min(math.acos(min(1.0, abs(a.Z()))) for a in axes)
    return (c.X(), c.Y(), c.Z()), tilt, props.Mass()


def check_part(solid, role: str, analysis, name: str = "part") -> None:
    """The checks of the module docstring on one solid of role ``flexspline`` or
    ``circular_spline``; a one-line DesignError or BuildError naming ``name`` otherwise."""
    from OCP.BRepCheck import BRepCheck_Analyzer

    from gearcad.solids.dims import part_dims

    if role not in ROLES:
        raise ValueError(f"role {role!r}: one of {ROLES}")
    if not BRepCheck_Analyzer(solid).IsValid():
        raise BuildError(f"{name}: the {role.replace('_', ' ')} is not a valid solid "
                         f"(BRepCheck)")
    (cx, cy, _), tilt, vol = _mass_axis(solid)
    if vol <= 0:
        raise BuildError(f"{name}: the solid has no volume")
    off = math.hypot(cx, cy)
    if off > AXIS_TOL:
        raise DesignError(f"{name}: the {role.replace('_', ' ')} is off the gear axis: its "
                          f"centre of mass lies {off:.4g} mm from the z axis (limit "
                          f"{AXIS_TOL:g} mm)")
    if tilt > TILT_TOL:
        raise DesignError(f"{name}: the {role.replace('_', ' ')}'s axis is tilted "
                          f"{tilt:.3g} rad from z (limit {TILT_TOL:g} rad)")
    d = analysis.design
    dims = part_dims(d, analysis)
    h = d.tooth.h
    if role == "flexspline":
        lo, hi, z, half = dims.flexspline.r_root, dims.flexspline.r_tip, d.z1, math.pi / d.z1
    else:
        lo, hi, z = analysis.cs.tip_radius, analysis.cs.root_radius, d.z2
        half = 1.75 * 2 * math.pi / z
    try:
        mesh = PS.local_mesh(solid, half * 1.05, lo - 0.5 * h, hi + 0.5 * h, 4 * PS.DEFLECTION,
                             what=name)
        zc = 0.5 * (mesh.z_range[0] + mesh.z_range[1])
        line = PS.section(mesh, zc, name)
    except BuildError as exc:
        raise DesignError(f"{name}: no {role.replace('_', ' ')} teeth of the design near the "
                          f"+y axis ({exc})") from None
    r = np.hypot(line[:, 0], line[:, 1])
    g = PS.polar(line)
    win = np.abs(g) <= (math.pi / z if role == "flexspline" else math.pi / z * 1.5)
    r_in, r_out = float(r[win].min()), float(r[win].max())
    what = "tip and root" if role == "flexspline" else "root and tip"
    for got, want, which in ((r_in, lo, "smallest"), (r_out, hi, "largest")):
        if abs(got - want) > SIZE_TOL:
            raise DesignError(f"{name}: not this design's {role.replace('_', ' ')}: its "
                              f"{which} tooth radius is {got:.4f} mm, the design's {what} "
                              f"are {lo:.4f} and {hi:.4f} mm (limit {SIZE_TOL:g} mm)")
    # a tooth (FS: largest radius) or a tooth space (CS: largest radius) on +y
    g_peak = float(g[win][np.argmax(r[win])])
    if role == "flexspline":
        top = r[win] >= r_out - 1e-4
        g_peak = 0.5 * float(g[win][top].min() + g[win][top].max())
    else:
        top = (r >= r_out - 1e-4) & (np.abs(g) <= math.pi / z)
        g_peak = 0.5 * float(g[top].min() + g[top].max()) if top.any() else math.pi
    if abs(g_peak) > 0.5 * math.pi / z:
        part = "tooth" if role == "flexspline" else "tooth space"
        raise DesignError(f"{name}: no {part} is centred on the +y axis (nearest at "
                          f"{math.degrees(g_peak):.4f} deg): turn the part so that one is")


def read_part(path, role: str, analysis):
    """Read and check one part from a STEP file (module docstring); returns the OCP solid."""
    solid = read_step_solid(path)
    check_part(solid, role, analysis, Path(path).name)
    return solid


def parts_for_check(analysis, built: dict | None = None, fs_step=None, cs_step=None):
    """The FS and CS solids the mesh check takes, and where each comes from: a given STEP file
    (read and checked) or the built part in ``built`` (``{"flexspline": part, ...}``).
    Returns ``(fs, cs, sources)``."""
    built = built or {}
    out, src = {}, {}
    for role, path in (("flexspline", fs_step), ("circular_spline", cs_step)):
        if path is not None:
            out[role] = read_part(path, role, analysis)
            src[role] = str(path)
        elif role in built:
            out[role] = built[role]
            src[role] = "built"
        else:
            raise DesignError(f"the mesh check needs a {role.replace('_', ' ')}: build it or "
                              f"give its STEP file")
    return out["flexspline"], out["circular_spline"], src

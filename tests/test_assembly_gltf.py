"""``check/assembly.glb``: the assembly as it runs, a binary glTF written from the mesh check's
own sections and deformation field. The file is parsed back by hand (header, chunks, views,
accessors, animation) and with trimesh, and each tooth node's pose, interpolated as a viewer
does, is held against the check's placed teeth (the animation frames of the report)."""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

pytest.importorskip("build123d")

from gearcad.pictures import gltf as G  # noqa: E402

#: mm: what the rigid pose may miss of the check's field in the end sections (the twist of the
#: tooth's orientation along the face width under the coning, measured: 1.65 um)
END_SECTIONS = 2.0e-3
#: mm: in the middle section the rigid pose is the check's pose (float32, the interpolation)
MIDDLE = 0.2e-3


@pytest.fixture(scope="module")
def assembly(exact_analysis, tmp_path_factory):
    from gearcad.checks import assembly_motion, parts_job
    from gearcad.checks.parts_check import check_parts
    from gearcad.solids.dims import part_dims
    from gearcad.solids.parts import build_parts

    a = exact_analysis
    parts = build_parts(a, part_dims(a.design, a), None, ("flexspline", "circular_spline"))
    fs, cs = parts["flexspline"], parts["circular_spline"]
    pc = check_parts(a, fs, cs, levels=3, angles=5, coning=True)
    sec = parts_job.check_sections(a, fs, cs, pc)
    motion = assembly_motion.motion(a, sec, pc)
    path = tmp_path_factory.mktemp("glb") / "assembly.glb"
    G.write_glb(path, **assembly_motion.scene(motion))
    frames = parts_job.animation_frames(a, fs, cs, pc, sec=sec)
    return {"path": path, "motion": motion, "frames": frames, "sec": sec, "pc": pc}


def test_the_file_is_well_formed_gltf(assembly):
    path = assembly["path"]
    data = path.read_bytes()
    magic, version, length = struct.unpack_from("<III", data, 0)
    assert (magic, version, length) == (0x46546C67, 2, len(data))
    n, kind = struct.unpack_from("<II", data, 12)
    assert kind == 0x4E4F534A and n % 4 == 0
    m, kind = struct.unpack_from("<II", data, 20 + n)
    assert kind == 0x004E4942 and m % 4 == 0 and 28 + n + m == len(data)
    gltf, binary = G.read_glb(path)
    assert gltf["asset"]["version"] == "2.0" and gltf["buffers"][0]["byteLength"] == len(binary)
    for v in gltf["bufferViews"]:
        assert v["byteOffset"] % 4 == 0 and v["byteOffset"] + v["byteLength"] <= len(binary)
    size = {5126: 4, 5123: 2, 5125: 4}
    comps = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}
    for acc in gltf["accessors"]:
        v = gltf["bufferViews"][acc["bufferView"]]
        assert acc["count"] * comps[acc["type"]] * size[acc["componentType"]] <= v["byteLength"]
    for mesh in gltf["meshes"]:
        for prim in mesh["primitives"]:
            pa = prim["attributes"]["POSITION"]
            pos = G.accessor(gltf, binary, pa)
            acc = gltf["accessors"][pa]
            assert np.allclose(acc["min"], pos.min(axis=0)) and np.allclose(acc["max"], pos.max(axis=0))
            idx = G.accessor(gltf, binary, prim["indices"])
            assert idx.size % 3 == 0 and int(idx.max()) < len(pos)
    nodes = gltf["nodes"]
    (anim,) = gltf["animations"]
    assert len(anim["channels"]) == 2 * 160 + 3
    for ch in anim["channels"]:
        s = anim["samplers"][ch["sampler"]]
        assert s["interpolation"] == "LINEAR" and ch["target"]["node"] < len(nodes)
        t = G.accessor(gltf, binary, s["input"])
        assert np.all(np.diff(t) > 0)
        acc = gltf["accessors"][s["input"]]
        assert acc["min"] == [float(t[0])] and acc["max"] == [float(t[-1])]
        out = G.accessor(gltf, binary, s["output"])
        assert len(out) == len(t)
        if ch["target"]["path"] == "rotation":
            assert np.allclose(np.linalg.norm(out, axis=1), 1.0, atol=1e-6)
    # a few MB at most
    assert len(data) < 3e6


def _slerp(q0, q1, u):
    if float(np.dot(q0, q1)) < 0:
        q1 = -q1
    # the angle between them, stable for the near ones (float32 keyframes)
    w = 2 * math.atan2(float(np.linalg.norm(q1 - q0)), float(np.linalg.norm(q1 + q0)))
    if w < 1e-9:
        q = (1 - u) * q0 + u * q1
        return q / np.linalg.norm(q)
    return (math.sin((1 - u) * w) * q0 + math.sin(u * w) * q1) / math.sin(w)


def _node_pose(gltf, binary, node, time):
    """The node's (rotation matrix, translation) at ``time``, as a viewer interpolates it."""
    from gearcad.checks.assembly_motion import quat_matrix

    (anim,) = gltf["animations"]
    got = {}
    for ch in anim["channels"]:
        if ch["target"]["node"] != node:
            continue
        s = anim["samplers"][ch["sampler"]]
        t = G.accessor(gltf, binary, s["input"]).astype(float)
        v = G.accessor(gltf, binary, s["output"]).astype(float)
        k = min(int(np.searchsorted(t, time, side="right")) - 1, len(t) - 2)
        u = (time - t[k]) / (t[k + 1] - t[k])
        got[ch["target"]["path"]] = (_slerp(v[k], v[k + 1], u)
                                     if ch["target"]["path"] == "rotation"
                                     else (1 - u) * v[k] + u * v[k + 1])
    return quat_matrix(got["rotation"]), got["translation"]


def test_tooth_nodes_reproduce_the_checks_placed_teeth(assembly, exact_analysis):
    from gearcad.checks.parts_check import FSField
    from gearcad.checks.parts_job import ANIMATED_TEETH

    d = exact_analysis.design
    gltf, binary = G.read_glb(assembly["path"])
    names = [n["name"] for n in gltf["nodes"]]
    m, fr, sec, pc = assembly["motion"], assembly["frames"], assembly["sec"], assembly["pc"]
    period, seconds = 2 * math.pi / d.lobes, float(m["times"][-1])
    worst = np.zeros(len(sec.z))
    checked = 0
    for s, (z, line) in enumerate(zip(sec.z, sec.fs)):
        rigid = ~FSField(d, exact_analysis.profile, float(pc.factors[s]), line).rim
        pts = np.column_stack([line, np.full(len(line), sec.front + z)])[rigid]
        for f, phi in enumerate(fr["phi"]):
            theta = (d.z1 / d.z2) * phi            # the WG angle at which tooth 0 stands at phi
            if not 0 <= theta <= period:
                continue
            for j, k in enumerate(ANIMATED_TEETH):
                if abs(phi + 2 * math.pi * k / d.z1) >= period / 2:
                    continue             # the frames go on past the lobe the check reduces to
                node = names.index(f"flexspline_tooth_{k % d.z1}")
                R, t = _node_pose(gltf, binary, node, theta / period * seconds)
                placed = pts @ R.T + t
                want = fr["fs"][s][j][f][rigid]
                worst[s] = max(worst[s], float(np.hypot(*(placed[:, :2] - want).T).max()))
                checked += 1
    assert checked >= 3 * 3 * 10
    mid = len(sec.z) // 2
    assert worst[mid] < MIDDLE, worst
    assert worst.max() < END_SECTIONS, worst
    # the residual the report states covers what was found here
    assert worst.max() <= m["residual"]["teeth"] + MIDDLE


def test_the_root_turns_the_scene_y_up_in_metres(assembly):
    from gearcad.checks.assembly_motion import quat_matrix

    gltf, _ = G.read_glb(assembly["path"])
    root = gltf["nodes"][gltf["scenes"][0]["nodes"][0]]
    R = quat_matrix(np.asarray(root["rotation"])) * root["scale"][0]
    assert np.allclose(R @ [1.0, 2.0, 3.0], [1e-3, 3e-3, -2e-3])
    assert len(root["children"]) == len(gltf["nodes"]) - 1


def test_the_file_reloads_with_trimesh(assembly):
    trimesh = pytest.importorskip("trimesh")
    from gearcad.pictures.render import load_meshes

    scene = trimesh.load(assembly["path"])
    assert isinstance(scene, trimesh.Scene)
    assert len(scene.graph.nodes_geometry) == 160 + 162 + 3
    lo, hi = scene.bounds
    assert 0.05 < hi[0] - lo[0] < 0.07 and 0.02 < hi[1] - lo[1] < 0.04   # metres, y-up
    parts = {name: mesh for name, mesh, _ in load_meshes([assembly["path"]])}
    assert {"flexspline_tooth", "circular_spline"} <= set(parts)
    fs = parts["flexspline_tooth"]
    r = np.hypot(fs.vertices[:, 0], fs.vertices[:, 1])
    # at rest (WG angle 0) the teeth reach the major axis' tip circle, deformed outward
    assert r.max() > 25.4

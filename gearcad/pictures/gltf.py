"""A binary glTF 2.0 file (``.glb``) from plain arrays: meshes, nodes that place them and one
animation of the nodes' translations and rotations (numpy and json only).

The scene is given z-up in millimetres (the parts' frame); one root node turns it y-up and
scales it to metres, as glTF has it. Meshes carry positions and triangles only (viewers shade
them flat), one material each (its colour, both sides drawn). Animation channels are LINEAR:
translations interpolated linearly, rotations (unit quaternions x, y, z, w) spherically.

The layout follows the specification: a 12-byte header, a JSON chunk padded with spaces and a
binary chunk padded with zeros, each to 4 bytes; every buffer view starts on a 4-byte boundary;
POSITION accessors and animation inputs carry their ``min`` and ``max``.
"""

from __future__ import annotations

import json
import struct
from pathlib import Path

import numpy as np

from gearcad.files import outputs

MAGIC, VERSION = 0x46546C67, 2
CHUNK_JSON, CHUNK_BIN = 0x4E4F534A, 0x004E4942
FLOAT, UINT16, UINT32 = 5126, 5123, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
#: z-up millimetres -> y-up metres: a quarter turn about x (y -> z, z -> -y), then 1/1000
ROOT_ROTATION = (-(0.5 ** 0.5), 0.0, 0.0, 0.5 ** 0.5)
ROOT_SCALE = 1e-3
TYPES = {1: "SCALAR", 3: "VEC3", 4: "VEC4"}


class _Buffer:
    def __init__(self):
        self.data = bytearray()
        self.views, self.accessors = [], []

    def add(self, array: np.ndarray, component: int, target=None, bounds: bool = False) -> int:
        """One buffer view and its accessor for ``array`` (N, k) or (N,); the accessor's
        index."""
        a = np.ascontiguousarray(array)
        while len(self.data) % 4:
            self.data.append(0)
        view = {"buffer": 0, "byteOffset": len(self.data), "byteLength": a.nbytes}
        if target is not None:
            view["target"] = target
        self.data += a.tobytes()
        self.views.append(view)
        k = 1 if a.ndim == 1 else a.shape[1]
        acc = {"bufferView": len(self.views) - 1, "componentType": component,
               "count": int(a.shape[0]), "type": TYPES[k]}
        if bounds:
            lo, hi = a.min(axis=0), a.max(axis=0)
            acc["min"] = [float(x) for x in np.atleast_1d(lo)]
            acc["max"] = [float(x) for x in np.atleast_1d(hi)]
        self.accessors.append(acc)
        return len(self.accessors) - 1


def glb_bytes(meshes: list[dict], nodes: list[dict], animation: dict | None = None,
              root_name: str = "scene") -> bytes:
    """The GLB file as bytes. ``meshes``: ``{"name", "positions" (V, 3) mm, "indices" (T, 3),
    "color" (r, g, b, a) linear}``; ``nodes``: ``{"name", "mesh" (index or None),
    "translation" (3,) mm, "rotation" (x, y, z, w)}`` in the z-up frame, children of the
    root; ``animation``: ``{"name", "times" (K,) s increasing, "channels": [(node index,
    "translation" | "rotation", values (K, 3 | 4))]}``."""
    buf = _Buffer()
    g_meshes, materials = [], []
    for m in meshes:
        pos = np.asarray(m["positions"], np.float32).reshape(-1, 3)
        tri = np.asarray(m["indices"]).reshape(-1)
        if tri.size and (tri.min() < 0 or tri.max() >= len(pos)):
            raise ValueError(f"mesh {m['name']}: a triangle index outside its positions")
        small = len(pos) < 65536
        ia = buf.add(tri.astype(np.uint16 if small else np.uint32),
                     UINT16 if small else UINT32, ELEMENT_ARRAY_BUFFER)
        pa = buf.add(pos, FLOAT, ARRAY_BUFFER, bounds=True)
        materials.append({"name": m["name"], "doubleSided": True,
                          "pbrMetallicRoughness": {
                              "baseColorFactor": [float(c) for c in m["color"]],
                              "metallicFactor": 0.1, "roughnessFactor": 0.6}})
        g_meshes.append({"name": m["name"], "primitives": [
            {"attributes": {"POSITION": pa}, "indices": ia, "material": len(materials) - 1,
             "mode": 4}]})
    g_nodes = [{"name": root_name, "rotation": list(ROOT_ROTATION),
                "scale": [ROOT_SCALE] * 3, "children": list(range(1, len(nodes) + 1))}]
    for n in nodes:
        node = {"name": n["name"]}
        if n.get("mesh") is not None:
            node["mesh"] = int(n["mesh"])
        if n.get("translation") is not None:
            node["translation"] = [float(x) for x in n["translation"]]
        if n.get("rotation") is not None:
            q = np.asarray(n["rotation"], float)
            node["rotation"] = [float(x) for x in q / np.linalg.norm(q)]
        g_nodes.append(node)
    gltf = {"asset": {"version": "2.0", "generator": "gearcad"}, "scene": 0,
            "scenes": [{"name": root_name, "nodes": [0]}], "nodes": g_nodes,
            "meshes": g_meshes, "materials": materials}
    if animation is not None and animation["channels"]:
        times = np.asarray(animation["times"], np.float32)
        if times.ndim != 1 or not np.all(np.diff(times) > 0):
            raise ValueError("animation times must increase")
        ti = buf.add(times, FLOAT, bounds=True)
        samplers, channels = [], []
        for node, path, values in animation["channels"]:
            v = np.asarray(values, np.float64)
            if path == "rotation":
                v = v / np.linalg.norm(v, axis=-1, keepdims=True)
            if v.shape != (len(times), 3 if path == "translation" else 4):
                raise ValueError(f"animation of node {node}: {path} values of shape {v.shape}")
            oi = buf.add(v.astype(np.float32), FLOAT)
            samplers.append({"input": ti, "output": oi, "interpolation": "LINEAR"})
            channels.append({"sampler": len(samplers) - 1,
                             "target": {"node": int(node) + 1, "path": path}})
        gltf["animations"] = [{"name": animation.get("name", "animation"),
                               "samplers": samplers, "channels": channels}]
    while len(buf.data) % 4:
        buf.data.append(0)
    gltf["buffers"] = [{"byteLength": len(buf.data)}]
    gltf["bufferViews"] = buf.views
    gltf["accessors"] = buf.accessors
    js = json.dumps(gltf, separators=(",", ":")).encode("utf-8")
    js += b" " * (-len(js) % 4)
    total = 12 + 8 + len(js) + 8 + len(buf.data)
    return b"".join([struct.pack("<III", MAGIC, VERSION, total),
                     struct.pack("<II", len(js), CHUNK_JSON), js,
                     struct.pack("<II", len(buf.data), CHUNK_BIN), bytes(buf.data)])


def write_glb(path, meshes, nodes, animation=None, root_name: str = "scene") -> Path:
    """:func:`glb_bytes` written to ``path`` (whole or not at all)."""
    data = glb_bytes(meshes, nodes, animation, root_name)
    with outputs.atomic_path(path) as tmp:
        Path(tmp).write_bytes(data)
    return Path(path)


def read_glb(path) -> tuple[dict, bytes]:
    """The JSON and the binary chunk of a GLB file (for tests and tools)."""
    data = Path(path).read_bytes()
    magic, version, length = struct.unpack_from("<III", data, 0)
    if magic != MAGIC or version != VERSION or length != len(data):
        raise ValueError(f"{path}: not a glTF 2.0 binary file")
    n, kind = struct.unpack_from("<II", data, 12)
    if kind != CHUNK_JSON:
        raise ValueError(f"{path}: the first chunk is not JSON")
    gltf = json.loads(data[20:20 + n])
    off = 20 + n
    b = b""
    if off < len(data):
        m, kind = struct.unpack_from("<II", data, off)
        if kind != CHUNK_BIN:
            raise ValueError(f"{path}: the second chunk is not binary")
        b = data[off + 8:off + 8 + m]
    return gltf, b


def accessor(gltf: dict, binary: bytes, index: int) -> np.ndarray:
    """The values of one accessor (tightly packed views)."""
    acc = gltf["accessors"][index]
    view = gltf["bufferViews"][acc["bufferView"]]
    dtype = {FLOAT: np.float32, UINT16: np.uint16, UINT32: np.uint32}[acc["componentType"]]
    k = {"SCALAR": 1, "VEC3": 3, "VEC4": 4}[acc["type"]]
    start = view.get("byteOffset", 0) + acc.get("byteOffset", 0)
    a = np.frombuffer(binary, dtype, acc["count"] * k, start)
    return a.reshape(-1, k) if k > 1 else a

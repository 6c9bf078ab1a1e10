"""Mesh files are bounded before they are expanded: faces are counted from the header or the
scene graph (instanced nodes included) and a file over the cap is refused with the number and
the limit, in a bounded time and memory (measured in a child process from /proc/self/status)."""

from __future__ import annotations

import json
import struct
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from core.errors import MeshLoadError
from core.shapes.mesh import MAX_FACES, load_mesh

REPO = Path(__file__).resolve().parents[2]


def instanced_glb(nodes: int, faces_per_mesh: int = 1280, nest: bool = False) -> bytes:
    """A GLB whose one mesh (a fan of ``faces_per_mesh`` triangles) is used by ``nodes`` nodes
    (all scene roots; or, with ``nest``, ``nodes`` parents sharing ten children each)."""
    n = faces_per_mesh
    verts = np.random.default_rng(0).random((n + 2, 3), dtype=np.float32)
    idx = np.stack([np.zeros(n), np.arange(1, n + 1), np.arange(2, n + 2)], 1).astype(np.uint32)
    blob = verts.tobytes() + idx.tobytes()
    if nest:  # node 0..9 hold the mesh; each parent lists all ten as children
        node_list = [{"mesh": 0} for _ in range(10)] + [{"children": list(range(10))} for _ in range(nodes)]
        roots = list(range(10, 10 + nodes))
    else:
        node_list = [{"mesh": 0, "translation": [i * 0.01, 0, 0]} for i in range(nodes)]
        roots = list(range(nodes))
    doc = {
        "asset": {"version": "2.0"},
        "buffers": [{"byteLength": len(blob)}],
        "bufferViews": [
            {"buffer": 0, "byteOffset": 0, "byteLength": verts.nbytes},
            {"buffer": 0, "byteOffset": verts.nbytes, "byteLength": idx.nbytes},
        ],
        "accessors": [
            {
                "bufferView": 0,
                "componentType": 5126,
                "count": len(verts),
                "type": "VEC3",
                "min": verts.min(0).tolist(),
                "max": verts.max(0).tolist(),
            },
            {"bufferView": 1, "componentType": 5125, "count": idx.size, "type": "SCALAR"},
        ],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
        "nodes": node_list,
        "scenes": [{"nodes": roots}],
        "scene": 0,
    }
    js = json.dumps(doc).encode()
    js += b" " * (-len(js) % 4)
    blob += b"\0" * (-len(blob) % 4)
    body = struct.pack("<I4s", len(js), b"JSON") + js + struct.pack("<I4s", len(blob), b"BIN\0") + blob
    return struct.pack("<4sII", b"glTF", 2, 12 + len(body)) + body


_CHILD = """
import sys, time
def status(key):
    for line in open('/proc/self/status'):
        if line.startswith(key):
            return int(line.split()[1]) * 1024
from core.errors import MeshLoadError
from core.shapes.mesh import load_mesh
before = status('VmRSS:')
t = time.perf_counter()
try:
    load_mesh(sys.argv[1])
    print('LOADED')
except MeshLoadError as exc:
    print('REFUSED', exc)
print('SECONDS', time.perf_counter() - t)
print('GROWTH', status('VmHWM:') - before)
"""


def _load_in_child(path: Path) -> dict[str, str]:
    """Load ``path`` in a fresh process: its outcome, seconds and peak RSS growth over the RSS before the load."""
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(path)], cwd=REPO, capture_output=True, text=True, timeout=300, check=True
    )
    lines = dict(line.split(" ", 1) if " " in line else (line, "") for line in done.stdout.splitlines())
    return lines


@pytest.mark.parametrize("nodes, faces", [(100_000, 128_000_000), (10_000, 12_800_000)])
def test_a_glb_of_instanced_nodes_is_refused_before_it_is_expanded(tmp_path, nodes, faces):
    path = tmp_path / "instanced.glb"
    path.write_bytes(instanced_glb(nodes))
    got = _load_in_child(path)
    assert got.get("REFUSED", "").startswith(f"instanced.glb has {faces:,} faces once its instanced nodes are expanded")
    assert f"{MAX_FACES:,} allowed" in got["REFUSED"] and "truncated" not in got["REFUSED"]
    assert int(got["GROWTH"]) <= 500 * 2**20, f"peak RSS grew {int(got['GROWTH']) / 2**20:.0f} MB"
    assert float(got["SECONDS"]) <= 120.0  # a hang cap, never a measure (the child's growth above is the check)


def test_shared_children_are_counted_per_path(tmp_path):
    path = tmp_path / "nested.glb"
    path.write_bytes(instanced_glb(1_000, faces_per_mesh=200, nest=True))  # 1,000 × 10 × 200 = 2 M
    with pytest.raises(MeshLoadError, match="has 2,000,000 faces once its instanced nodes are expanded"):
        load_mesh(path)


def test_a_few_instanced_nodes_load_with_every_instance(tmp_path):
    path = tmp_path / "three.glb"
    path.write_bytes(instanced_glb(3, faces_per_mesh=100))
    assert len(load_mesh(path).faces) == 300


def test_an_obj_over_the_cap_is_refused_from_its_face_rows(tmp_path):
    path = tmp_path / "big.obj"
    rows = MAX_FACES + 1
    with open(path, "w") as f:
        f.write("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
        f.write("f 1 2 3\n" * rows)
    with pytest.raises(MeshLoadError, match=f"big.obj has {rows:,} faces, more than the {MAX_FACES:,} allowed") as err:
        load_mesh(path)
    assert "truncated" not in str(err.value)


def test_the_face_cap_message_names_the_count_not_damage(tmp_path):
    path = tmp_path / "big.stl"
    count = MAX_FACES + 5
    path.write_bytes(b"\0" * 80 + struct.pack("<I", count) + b"\0" * (50 * count))
    with pytest.raises(MeshLoadError, match=f"has {count:,} triangles, more than the {MAX_FACES:,} allowed") as err:
        load_mesh(path)
    assert "damaged" not in str(err.value)

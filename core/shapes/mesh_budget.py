"""How much a mesh file holds, read before it is loaded: declared counts, face rows, instanced faces.

A parser allocates for what a header declares, and a GLB scene expands every instance of a
shared mesh; both are counted here first, so that a file over the face budget (or one that
declares more than its bytes can hold) is refused before any memory goes to it.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from core.errors import MeshLoadError

_PLY_SIZES = {
    "char": 1,
    "uchar": 1,
    "int8": 1,
    "uint8": 1,
    "short": 2,
    "ushort": 2,
    "int16": 2,
    "uint16": 2,
    "int": 4,
    "uint": 4,
    "int32": 4,
    "uint32": 4,
    "float": 4,
    "float32": 4,
    "double": 8,
    "float64": 8,
}


def check_declared_sizes(path: Path, fmt: str, size: int, max_faces: int) -> None:
    """Refuse a file whose header declares more data than the file holds, or more faces
    than allowed, before any parser allocates for the declared counts."""

    def refuse(what: str) -> None:
        raise MeshLoadError(f"{path.name} {what}: the file is truncated or damaged")

    def too_many(count: int, what: str = "faces") -> None:
        raise MeshLoadError(
            f"{path.name} has {count:,} {what}, more than the {max_faces:,} allowed: decimate it first (e.g. in Blender)"
        )

    with open(path, "rb") as f:
        head = f.read(1 << 16)
        if fmt == "glb":  # 12-byte header (magic, version, length), then chunks (length, type, data)
            if size < 12 or head[:4] != b"glTF":
                refuse("is not a binary glTF (GLB) file")
            length = int.from_bytes(head[8:12], "little")
            if length > size:
                refuse(f"says it is {length:,} bytes long but holds {size:,}")
            offset = 12
            while offset + 8 <= length:
                f.seek(offset)
                chunk = int.from_bytes(f.read(4), "little")
                if offset + 8 + chunk > length:
                    refuse(f"declares a {chunk:,}-byte chunk where {length - offset - 8:,} bytes remain")
                if offset == 12 and f.read(4) == b"JSON":  # the scene graph: count faces as instanced, before expanding
                    faces = _glb_instanced_faces(f.read(chunk), max_faces)
                    if faces is not None and faces > max_faces:
                        too_many(faces, "faces once its instanced nodes are expanded")
                offset += 8 + chunk
            return
    if fmt == "obj":
        faces = _obj_face_rows(path)
        if faces > max_faces:
            too_many(faces)
        return
    if fmt == "stl" and size >= 84 and head.lstrip(b"\xef\xbb\xbf \t\r\n")[:5].lower() != b"solid":
        count = int.from_bytes(head[80:84], "little")
        if 84 + 50 * count != size:
            refuse(f"is a binary STL that declares {count:,} triangles ({84 + 50 * count:,} bytes) but holds {size:,} bytes")
        if count > max_faces:
            too_many(count, "triangles")
        return
    if fmt not in ("ply", "off"):
        return
    text = head.decode("latin-1")
    rows: list[tuple[str, int, int]] = []  # (element, count, fewest bytes a row can take)
    if fmt == "ply":
        end = text.find("end_header")
        binary = "format binary" in text[: max(end, 0)]
        for line in text[: max(end, 0)].splitlines():
            words = line.split()
            if len(words) == 3 and words[0] == "element" and re.fullmatch(r"-?\d+", words[2]):
                rows.append((words[1], int(words[2]), 0))
            elif rows and len(words) >= 3 and words[0] == "property":  # a list takes at least its count
                name, count, least = rows[-1]
                rows[-1] = (name, count, least + (_PLY_SIZES.get(words[2], 1) if binary else 2))
    else:  # OFF: the keyword, then "vertices faces [edges]"; a text row takes at least 2 bytes
        words = [w for ln in text.splitlines()[:8] for w in ln.split("#")[0].split()][:3]
        if words and words[0].upper().endswith("OFF"):
            words = words[1:]
        numbers = [int(w) for w in words[:2] if re.fullmatch(r"-?\d+", w)]
        rows = [(name, count, 2) for name, count in zip(("vertex", "face"), numbers, strict=False)]
    for name, count, _ in rows:
        if count < 0:
            refuse(f"declares a negative number of {name} rows ({count:,})")
        if name == "face" and count > max_faces:
            too_many(count)
    if sum(count * least for _, count, least in rows) > size:
        declared = ", ".join(f"{count:,} {name}" for name, count, _ in rows)
        refuse(f"declares {declared} rows, more than its {size:,} bytes can hold")


def _obj_face_rows(path: Path) -> int:
    """Face rows of an OBJ file (lines starting with ``f``), counted in 4 MB blocks without parsing."""
    count, tail = 0, b"\n"
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 22), b""):
            text = tail + block
            count += text.count(b"\nf ") + text.count(b"\nf\t")
            tail = text[-2:]  # a "\nf " split across blocks is counted (once) in the next one
    return count


_GLB_MODE_FACES = {4: lambda n: n // 3, 5: lambda n: max(n - 2, 0), 6: lambda n: max(n - 2, 0)}


def _glb_instanced_faces(raw: bytes, max_faces: int) -> int | None:
    """Triangles a GLB's scene graph expands to (each node that uses a mesh counts it once
    per path from a scene root), from its JSON chunk; None when the JSON cannot say (the
    parser then reports it). Shared subtrees are counted once and multiplied (memoised)."""
    try:
        doc = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    if not isinstance(doc, dict):
        return None

    def items(key: str) -> list:
        value = doc.get(key)
        return value if isinstance(value, list) else []

    accessors, meshes, nodes = items("accessors"), items("meshes"), items("nodes")

    def accessor_count(i: object) -> int:
        if isinstance(i, int) and 0 <= i < len(accessors) and isinstance(accessors[i], dict):
            n = accessors[i].get("count")
            return n if isinstance(n, int) and n > 0 else 0
        return 0

    def mesh_faces(m: object) -> int:
        if not (isinstance(m, int) and 0 <= m < len(meshes) and isinstance(meshes[m], dict)):
            return 0
        total = 0
        for prim in meshes[m].get("primitives") or []:
            if not isinstance(prim, dict):
                continue
            mode = prim.get("mode", 4)
            attrs = prim.get("attributes")
            n = (
                accessor_count(prim["indices"])
                if "indices" in prim
                else accessor_count(attrs.get("POSITION") if isinstance(attrs, dict) else None)
            )
            total += _GLB_MODE_FACES.get(mode, lambda _: 0)(n) if isinstance(mode, int) else 0
        return total

    memo: dict[int, int] = {}

    def node_faces(i: int, path: frozenset[int]) -> int:
        if i in memo:
            return memo[i]
        node = nodes[i] if 0 <= i < len(nodes) and isinstance(nodes[i], dict) else {}
        total = mesh_faces(node.get("mesh"))
        for child in node.get("children") or []:
            if (
                isinstance(child, int) and 0 <= child < len(nodes) and child not in path
            ):  # a cycle is the parser's fault to report
                total += node_faces(child, path | {child})
        memo[i] = total
        return total

    scenes = [s for s in items("scenes") if isinstance(s, dict)]
    roots = [r for s in scenes for r in (s.get("nodes") or []) if isinstance(r, int)]
    if not scenes:  # no scene: every node that is no one's child is a root
        children = {c for n in nodes if isinstance(n, dict) for c in (n.get("children") or []) if isinstance(c, int)}
        roots = [i for i in range(len(nodes)) if i not in children]
    total = 0
    try:
        for r in roots:
            if 0 <= r < len(nodes):
                total += node_faces(r, frozenset({r}))
    except RecursionError:  # nodes nested thousands deep: counted as far as they went
        return total or None
    if not nodes:  # meshes without nodes: trimesh loads each once
        total = sum(mesh_faces(m) for m in range(len(meshes)))
    return total

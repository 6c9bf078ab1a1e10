"""The mesh loader under machine-made bad files: every one ends in a MeshLoadError (or a
valid normalised mesh when the damage left one), quickly and without a big allocation.

Per format, files with valid headers and broken bodies (huge declared counts, truncated
binary bodies, NaN / inf / 1e400 coordinates, faces pointing at missing vertices, a single
point, zero-area faces, bogus GLB chunks), truncated and byte-flipped copies of valid
files, and random bytes.
"""

from __future__ import annotations

import json
import struct

import numpy as np
import pytest
import trimesh
from fuzz_support import bounded, check_refused, fuzz, fuzz_case_summary, record  # noqa: F401 (fuzz_case_summary is a fixture)
from hypothesis import given
from hypothesis import strategies as st

from core.errors import MeshLoadError
from core.shapes.mesh import MESH_FORMATS, export_mesh, load_mesh
from core.shapes.world import FIT_EXTENT

TIME_CAP_S = 5.0
MEMORY_CAP = 64 * 2**20  # every fuzzed file is under 64 KB; a load may not allocate more than this
N = 40  # examples per strategy


def _check(tmp_path, name: str, data: bytes, target: str) -> None:
    path = tmp_path / name
    path.write_bytes(data)

    def plain_message(error):
        assert path.name in str(error) or "mesh" in str(error), f"the message does not name the file: {error}"
        assert "Traceback" not in str(error)

    mesh, error = check_refused(
        lambda: load_mesh(path), TIME_CAP_S, MEMORY_CAP, f"load_mesh({name})", MeshLoadError, target, plain_message
    )
    if error is not None:
        return
    # what survived must be a usable mesh: finite, in range, fitted into the unit cube
    assert len(mesh.faces) > 0
    assert np.isfinite(mesh.vertices).all()
    assert mesh.faces.min() >= 0 and mesh.faces.max() < len(mesh.vertices)
    assert np.isclose((mesh.bounds[1] - mesh.bounds[0]).max(), FIT_EXTENT)
    record(target, "loaded")


# ---- building blocks ------------------------------------------------------------------

COUNTS = st.one_of(st.integers(0, 12), st.integers(-(2**31), 2**40), st.sampled_from([2**31 - 1, 2**32, 10**9, 10**18]))
FLOAT_TEXT = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=32).map(repr),
    st.sampled_from(["nan", "-nan", "inf", "-inf", "1e400", "-1e400", "1e-400", "0", "1", "x", "", "0x10", "1,5"]),
)
JUNK = st.binary(max_size=256)


def _valid(fmt: str) -> bytes:
    return export_mesh(trimesh.creation.icosphere(1), _valid.dir / f"valid.{fmt}").read_bytes()


@pytest.fixture(scope="module", autouse=True)
def _valid_files(tmp_path_factory):
    _valid.dir = tmp_path_factory.mktemp("valid")
    _VALID.update({fmt: _valid(fmt) for fmt in MESH_FORMATS})


_VALID: dict[str, bytes] = {}


# ---- PLY ------------------------------------------------------------------------------

PLY_TYPES = ["char", "uchar", "short", "ushort", "int", "uint", "float", "double", "int8", "float32", "bogus"]


@st.composite
def ply_files(draw) -> bytes:
    fmt = draw(st.sampled_from(["ascii", "binary_little_endian", "binary_big_endian", "binary_middle_endian"]))
    n_v, n_f = draw(COUNTS), draw(COUNTS)
    vtype = draw(st.sampled_from(PLY_TYPES))
    header = ["ply", f"format {fmt} 1.0", f"element vertex {n_v}"]
    header += [f"property {vtype} {a}" for a in draw(st.sampled_from([("x", "y", "z"), ("x", "y"), ("x", "y", "z", "w")]))]
    header += [
        f"element face {n_f}",
        f"property list {draw(st.sampled_from(PLY_TYPES))} {draw(st.sampled_from(PLY_TYPES))} vertex_indices",
    ]
    if draw(st.booleans()):
        header.append("end_header")
    head = ("\n".join(header) + "\n").encode()
    if fmt == "ascii":
        rows = draw(st.lists(st.lists(FLOAT_TEXT, min_size=1, max_size=5).map(" ".join), max_size=30))
        body = ("\n".join(rows) + "\n").encode()
    else:
        body = draw(st.binary(max_size=2048))
    return head + body


@fuzz(N)
@given(data=ply_files())
def test_ply_with_valid_headers(tmp_path, data):
    _check(tmp_path, "fuzz.ply", data, "mesh: PLY, valid header")


# ---- STL ------------------------------------------------------------------------------


@st.composite
def stl_binary_files(draw) -> bytes:
    count = draw(st.one_of(st.integers(0, 40), st.integers(0, 2**32 - 1)))
    n_body = draw(st.integers(0, 40))
    floats = st.floats(allow_nan=True, allow_infinity=True, width=32)
    body = b"".join(
        struct.pack("<12fH", *draw(st.lists(floats, min_size=12, max_size=12)), draw(st.integers(0, 2**16 - 1)))
        for _ in range(n_body)
    )
    cut = draw(st.integers(0, 49))
    return draw(st.binary(min_size=80, max_size=80)) + struct.pack("<I", count) + body[: len(body) - cut]


@st.composite
def stl_ascii_files(draw) -> bytes:
    lines = ["solid fuzz"]
    for _ in range(draw(st.integers(0, 8))):
        lines.append(f"facet normal {' '.join(draw(st.lists(FLOAT_TEXT, min_size=3, max_size=3)))}")
        lines.append("outer loop")
        for _ in range(draw(st.integers(0, 4))):
            lines.append("vertex " + " ".join(draw(st.lists(FLOAT_TEXT, min_size=1, max_size=4))))
        lines += draw(st.sampled_from([["endloop", "endfacet"], ["endloop"], []]))
    if draw(st.booleans()):
        lines.append("endsolid fuzz")
    return "\n".join(lines).encode()


@fuzz(N)
@given(data=stl_binary_files())
def test_binary_stl_with_any_triangle_count(tmp_path, data):
    _check(tmp_path, "fuzz.stl", data, "mesh: STL binary, any count")


@fuzz(N)
@given(data=stl_ascii_files())
def test_ascii_stl_with_broken_facets(tmp_path, data):
    _check(tmp_path, "fuzz.stl", data, "mesh: STL ascii, broken facets")


# ---- OFF ------------------------------------------------------------------------------


@st.composite
def off_files(draw) -> bytes:
    head = draw(st.sampled_from(["OFF\n", "OFF", "COFF\n", "NOFF\n", "off\n", ""]))
    counts = " ".join(str(draw(COUNTS)) for _ in range(draw(st.integers(0, 4))))
    rows = draw(st.lists(st.lists(FLOAT_TEXT, min_size=0, max_size=6).map(" ".join), max_size=30))
    return (head + counts + "\n" + "\n".join(rows) + "\n").encode()


@fuzz(N)
@given(data=off_files())
def test_off_with_bad_counts(tmp_path, data):
    _check(tmp_path, "fuzz.off", data, "mesh: OFF, bad counts")


# ---- OBJ ------------------------------------------------------------------------------

INDEX = st.one_of(st.integers(-5, 12), st.integers(-(2**70), 2**70)).map(str)


@st.composite
def obj_files(draw) -> bytes:
    lines = []
    for _ in range(draw(st.integers(0, 40))):
        kind = draw(st.sampled_from(["v", "v", "f", "f", "vn", "vt", "junk", "o", "usemtl", "mtllib"]))
        if kind in ("v", "vn", "vt"):
            lines.append(kind + " " + " ".join(draw(st.lists(FLOAT_TEXT, min_size=0, max_size=5))))
        elif kind == "f":
            corner = st.tuples(INDEX, st.sampled_from(["", "/", "//"]), INDEX).map(lambda t: t[0] + (t[1] + t[2] if t[1] else ""))
            lines.append("f " + " ".join(draw(st.lists(corner, min_size=0, max_size=6))))
        elif kind == "junk":
            lines.append(draw(st.text(max_size=40)))
        else:
            lines.append(kind + " " + draw(st.text(alphabet="abc./\\ ", max_size=12)))
    return "\n".join(lines).encode("utf-8", "surrogatepass")


@fuzz(N * 2)
@given(data=obj_files())
def test_obj_with_bad_coordinates_and_indices(tmp_path, data):
    _check(tmp_path, "fuzz.obj", data, "mesh: OBJ, bad coords/indices")


OBJ_CORNER_CASES = {
    "single point": "v 0 0 0\n",
    "single point as face": "v 1 1 1\nf 1 1 1\n",
    "zero-area faces only": "v 0 0 0\nv 1 1 1\nv 2 2 2\nf 1 2 3\nf 1 1 2\n",
    "1e400 coordinate": "v 0 0 0\nv 1e400 0 0\nv 0 1 0\nf 1 2 3\n",
    "nan coordinate": "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n",
    "face points past the vertices": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 4\n",
    "negative index past the start": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf -1 -2 -4\n",
    "index 0": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 0 1 2\n",
    "huge index": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999999\n",
    "coordinates near the float limit": "v -1.7e308 0 0\nv 1.7e308 0 0\nv 0 1 0\nf 1 2 3\n",
    "no vertices, only faces": "f 1 2 3\n",
    "empty": "",
}


def _load_obj_case(tmp_path, text: str, case: str):
    """A hand-written OBJ file loaded under the caps; a refusal must be a MeshLoadError."""
    path = tmp_path / "case.obj"
    path.write_text(text)
    return check_refused(lambda: load_mesh(path), TIME_CAP_S, MEMORY_CAP, case, MeshLoadError, "mesh: OBJ corner cases")


@pytest.mark.parametrize("case", list(OBJ_CORNER_CASES))
def test_obj_corner_cases(tmp_path, case):
    _, error = _load_obj_case(tmp_path, OBJ_CORNER_CASES[case], case)
    assert error is not None, f"{case}: loaded"


# ---- well-formed files of hypothesis-made meshes: any coordinates, any indices -----------

SPOILED_COORD = st.sampled_from([float("nan"), float("inf"), -float("inf"), 1e300, -3.4e38, 1e-300, 0.0])


@st.composite
def small_meshes(draw) -> tuple[np.ndarray, np.ndarray]:
    """Up to 8 vertices and 8 faces; half the time one coordinate and/or one index is spoiled."""
    n = draw(st.integers(1, 8))
    verts = np.array(draw(st.lists(st.tuples(*[st.floats(-10, 10, width=32)] * 3), min_size=n, max_size=n)), np.float64)
    faces = np.array(draw(st.lists(st.tuples(*[st.integers(0, n - 1)] * 3), max_size=8)), np.int64).reshape(-1, 3)
    if draw(st.booleans()):
        verts[draw(st.integers(0, n - 1)), draw(st.integers(0, 2))] = draw(SPOILED_COORD)
    if len(faces) and draw(st.booleans()):
        faces[draw(st.integers(0, len(faces) - 1)), draw(st.integers(0, 2))] = draw(
            st.sampled_from([-2, -1, n, n + 1, 2**31 - 1])
        )
    return verts, faces


def _write_mesh(fmt: str, verts: np.ndarray, faces: np.ndarray) -> bytes:
    if fmt == "obj":
        rows = [f"v {x!r} {y!r} {z!r}" for x, y, z in verts.tolist()] + [
            f"f {a + 1} {b + 1} {c + 1}" for a, b, c in faces.tolist()
        ]
        return ("\n".join(rows) + "\n").encode()
    if fmt == "off":
        rows = [f"OFF\n{len(verts)} {len(faces)} 0"] + [f"{x!r} {y!r} {z!r}" for x, y, z in verts.tolist()]
        return ("\n".join(rows + [f"3 {a} {b} {c}" for a, b, c in faces.tolist()]) + "\n").encode()
    if fmt in ("ply", "ply-binary"):
        binary = fmt == "ply-binary"
        head = (
            f"ply\nformat {'binary_little_endian' if binary else 'ascii'} 1.0\nelement vertex {len(verts)}\n"
            "property double x\nproperty double y\nproperty double z\n"
            f"element face {len(faces)}\nproperty list uchar int vertex_indices\nend_header\n"
        ).encode()
        if binary:
            return head + verts.astype("<f8").tobytes() + b"".join(struct.pack("<B3i", 3, *f) for f in faces.tolist())
        rows = [f"{x!r} {y!r} {z!r}" for x, y, z in verts.tolist()] + [f"3 {a} {b} {c}" for a, b, c in faces.tolist()]
        return head + ("\n".join(rows) + "\n").encode()
    assert fmt == "stl"  # binary STL holds the triangles themselves; out-of-range corners wrap like numpy
    with np.errstate(over="ignore", invalid="ignore"):
        tri = verts[np.mod(faces, len(verts))].astype("<f4") if len(faces) else np.zeros((0, 3, 3), "<f4")
    body = b"".join(struct.pack("<3f", 0, 0, 0) + t.tobytes() + b"\0\0" for t in tri)
    return b"\0" * 80 + struct.pack("<I", len(tri)) + body


def _should_load(fmt: str, verts: np.ndarray, faces: np.ndarray) -> bool:
    """The mesh is fine: finite moderate coordinates, faces in range, not all on a line."""
    if fmt == "stl":
        faces = np.mod(faces, len(verts))
        with np.errstate(over="ignore", invalid="ignore"):
            verts = verts.astype(np.float32).astype(np.float64)
    if len(faces) == 0 or faces.min() < 0 or faces.max() >= len(verts):
        return False
    if fmt != "stl" and not np.all(np.abs(verts) < 1e6):
        return False
    tri = verts[faces]
    if not np.all(np.abs(tri) < 1e6):
        return False
    extent = np.ptp(tri.reshape(-1, 3), axis=0).max()
    area = np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1).sum() / 2
    return bool(extent > 1e-3 and area > 1e-3 * extent**2)


@fuzz(N * 3)
@given(fmt=st.sampled_from(["obj", "off", "ply", "ply-binary", "stl"]), mesh=small_meshes())
def test_well_formed_files_of_any_small_mesh(tmp_path, fmt, mesh):
    verts, faces = mesh
    suffix = "ply" if fmt == "ply-binary" else fmt
    path = tmp_path / f"made.{suffix}"
    path.write_bytes(_write_mesh(fmt, verts, faces))
    loaded, error, _ = bounded(lambda: load_mesh(path), TIME_CAP_S, MEMORY_CAP, f"load_mesh({path.name})")
    if error is not None:
        assert isinstance(error, MeshLoadError), f"{fmt}: {type(error).__name__}: {error}"
        assert not _should_load(fmt, verts, faces), f"a good {fmt} mesh was refused: {error}"
        record("mesh: well-formed, any values", "refused")
        return
    assert np.isfinite(loaded.vertices).all() and len(loaded.faces) > 0
    assert np.isclose((loaded.bounds[1] - loaded.bounds[0]).max(), FIT_EXTENT)
    record("mesh: well-formed, any values", "loaded")


# ---- GLB ------------------------------------------------------------------------------

JSON_VALUES = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**63), 2**63) | st.floats() | st.text(max_size=8),
    lambda inner: (
        st.lists(inner, max_size=4)
        | st.dictionaries(
            st.sampled_from(
                [
                    "asset",
                    "buffers",
                    "bufferViews",
                    "accessors",
                    "meshes",
                    "nodes",
                    "scenes",
                    "scene",
                    "primitives",
                    "attributes",
                    "POSITION",
                    "indices",
                    "count",
                    "byteLength",
                    "byteOffset",
                    "componentType",
                    "type",
                    "buffer",
                    "bufferView",
                    "mesh",
                    "version",
                    "mode",
                    "uri",
                ]
            ),
            inner,
            max_size=5,
        )
    ),
    max_leaves=25,
)


def _glb(json_bytes: bytes, bin_chunk: bytes | None, total: int | None, json_len: int | None) -> bytes:
    json_bytes += b" " * (-len(json_bytes) % 4)
    chunks = struct.pack("<I4s", len(json_bytes) if json_len is None else json_len, b"JSON") + json_bytes
    if bin_chunk is not None:
        chunks += struct.pack("<I4s", len(bin_chunk), b"BIN\x00") + bin_chunk
    length = 12 + len(chunks) if total is None else total
    return b"glTF" + struct.pack("<II", 2, length) + chunks


def _huge_accessor_json(count: int, byte_length: int) -> dict:
    return {
        "asset": {"version": "2.0"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "buffers": [{"byteLength": byte_length}],
        "bufferViews": [{"buffer": 0, "byteLength": byte_length}],
        "accessors": [{"bufferView": 0, "componentType": 5126, "count": count, "type": "VEC3"}],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 0}}]}],
    }


@st.composite
def glb_files(draw) -> bytes:
    kind = draw(st.sampled_from(["random json", "huge accessor", "bogus json text"]))
    if kind == "random json":
        body = json.dumps(draw(JSON_VALUES)).encode()
    elif kind == "huge accessor":
        body = json.dumps(_huge_accessor_json(draw(COUNTS), draw(COUNTS))).encode()
    else:
        body = draw(st.binary(max_size=64))
    bin_chunk = draw(st.one_of(st.none(), st.binary(max_size=512)))
    total = draw(st.one_of(st.none(), st.integers(0, 2**32 - 1)))
    json_len = draw(st.one_of(st.none(), st.integers(0, 2**32 - 1)))
    return _glb(body, bin_chunk, total, json_len)


@fuzz(N * 2)
@given(data=glb_files())
def test_glb_with_bogus_json_and_chunk_lengths(tmp_path, data):
    _check(tmp_path, "fuzz.glb", data, "mesh: GLB, bogus JSON/lengths")


OBJ_GOOD_CORNER_CASES = {
    "one flat triangle": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    "a triangle and a zero-area face": "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 1 2\n",
    "huge but finite coordinates": "v 1e308 0 0\nv 1.5e308 1e308 0\nv 1.2e308 0 1e308\nf 1 2 3\n",
    "tiny coordinates": "v 0 0 0\nv 1e-200 0 0\nv 0 1e-200 0\nf 1 2 3\n",
}


@pytest.mark.parametrize("case", list(OBJ_GOOD_CORNER_CASES))
def test_obj_corner_cases_that_are_still_meshes(tmp_path, case):
    mesh, error = _load_obj_case(tmp_path, OBJ_GOOD_CORNER_CASES[case], case)
    assert error is None, f"{case}: {error!r}"
    assert np.isfinite(mesh.vertices).all() and np.isclose((mesh.bounds[1] - mesh.bounds[0]).max(), FIT_EXTENT)
    record("mesh: OBJ corner cases", "loaded")


HUGE = 4_000_000_000
PLY_HEAD = (
    "ply\nformat {fmt} 1.0\nelement vertex {n}\nproperty float x\nproperty float y\nproperty float z\n"
    "element face {n}\nproperty list uchar int vertex_indices\nend_header\n"
)
HUGE_HEADERS = {
    "huge.ply": PLY_HEAD.format(fmt="binary_little_endian", n=HUGE).encode() + b"\0" * 64,
    "huge-ascii.ply": PLY_HEAD.format(fmt="ascii", n=HUGE).encode() + b"0 0 0\n" * 3,
    "huge-vertices.ply": PLY_HEAD.replace("face {n}", "face 1").format(fmt="binary_little_endian", n=HUGE).encode(),
    "huge.stl": b"\0" * 80 + struct.pack("<I", 2**32 - 1) + b"\0" * 100,
    "huge.off": f"OFF\n{HUGE} {HUGE} 0\n0 0 0\n".encode(),
    "huge-json.glb": b"glTF" + struct.pack("<II", 2, 40) + struct.pack("<I4s", 2**32 - 1, b"JSON") + b"{}" * 10,
    "huge-length.glb": b"glTF" + struct.pack("<II", 2, 2**32 - 1) + struct.pack("<I4s", 8, b"JSON") + b"{}      ",
    "huge-accessor.glb": _glb(json.dumps(_huge_accessor_json(10**12, 10**12)).encode(), b"\0" * 36, None, None),
}


@pytest.mark.parametrize("name", list(HUGE_HEADERS))
def test_huge_declared_counts_fail_fast_without_allocating(tmp_path, name):
    """A few bytes that declare billions of rows: refused with at most a few MiB allocated
    (not the declared gigabytes), under the same hang guard as every other file; how fast is
    the benchmarks' business (scripts/bench)."""
    path = tmp_path / name
    path.write_bytes(HUGE_HEADERS[name])

    def names_the_file(error):
        assert name in str(error)

    _, error = check_refused(
        lambda: load_mesh(path), TIME_CAP_S, 8 * 2**20, name, MeshLoadError, "mesh: huge declared counts", names_the_file
    )
    assert error is not None, f"{name}: loaded"


# ---- damaged copies of valid files, random bytes ----------------------------------------


@fuzz(N * 2)
@given(
    fmt=st.sampled_from(MESH_FORMATS),
    cut=st.floats(0, 1),
    flips=st.lists(st.tuples(st.floats(0, 1), st.integers(1, 255)), max_size=4),
)
def test_truncated_and_flipped_copies_of_valid_files(tmp_path, fmt, cut, flips):
    data = bytearray(_VALID[fmt][: int(len(_VALID[fmt]) * cut)])
    for where, mask in flips:
        if data:
            data[min(int(where * len(data)), len(data) - 1)] ^= mask
    _check(tmp_path, f"damaged.{fmt}", bytes(data), f"mesh: truncated/flipped {fmt.upper()}")


@fuzz(N * 2)
@given(fmt=st.sampled_from(MESH_FORMATS), data=st.binary(max_size=4096))
def test_random_bytes(tmp_path, fmt, data):
    _check(tmp_path, f"random.{fmt}", data, "mesh: random bytes")

"""Model bundles tampered with, by hand and by machine, on copies of the shipped ones.

Decision on "a pickle dropped in the folder": refused. A bundle folder that holds any file
with a pickle-style suffix (.pkl, .pickle, .pt, .pth, .bin, .ckpt, .joblib, .npy, .npz,
also as in ``model.pkl.gz``) is not loaded at all, listed in the manifest or not, and the
message names the file. Nothing is ever unpickled: the static test at the end checks that
no code in core/ or app/ calls a pickle-based loader.

Each refusal is the project's own error (BundleError; VLError for the vision-language
model) with a message that names the file or field and what is wrong.
"""

from __future__ import annotations

import ast
import copy
import json
import shutil
from pathlib import Path

import pytest
from fuzz_support import bounded, check_refused, fuzz, fuzz_case_summary, record  # noqa: F401 (fuzz_case_summary is a fixture)
from hypothesis import given
from hypothesis import strategies as st

from core.bundle import FORBIDDEN_SUFFIXES, MANIFEST, BundleError, load_bundle
from core.digest import sha256_file
from core.errors import VLError
from core.explore import load_explorer
from core.explore.bundle import BUNDLES_DIR, load_explorer_bundle
from core.shape_space.space import SHAPE_SPACE_DIR, load_shape_space
from core.vl import embedded
from core.vl.embedded import EMBEDDED_DIR, load_embedded

REPO = Path(__file__).resolve().parents[2]
SHIPPED = {"explorer": BUNDLES_DIR / "chair", "vl": EMBEDDED_DIR, "shape_space": SHAPE_SPACE_DIR / "chair"}
TIME_CAP_S = 10.0
MEMORY_CAP = 256 * 2**20  # Python-side allocations; the largest shipped bundle is 10 MB
N = 25

pytestmark = pytest.mark.skipif(not all((p / MANIFEST).exists() for p in SHIPPED.values()), reason="no shipped bundles")


@pytest.fixture(scope="module")
def vl():
    import core.vl

    return core.vl.load("embedded")


@pytest.fixture(scope="module")
def copies(tmp_path_factory):
    """One copy of each shipped bundle, with the chair shape space beside the explorer bundle."""
    root = tmp_path_factory.mktemp("bundles")
    out = {}
    for name, src in SHIPPED.items():
        out[name] = root / name / ("chair" if name == "shape_space" else src.name)
        shutil.copytree(src, out[name])
    return out


@pytest.fixture
def fresh(copies, tmp_path):
    """A throw-away copy of one bundle, to damage."""

    def make(name: str) -> Path:
        folder = tmp_path / name / copies[name].name
        shutil.copytree(copies[name], folder)
        if name == "explorer":  # the shape space it pins, where _load looks for it
            shutil.copytree(copies["shape_space"], tmp_path / "shape_space" / "chair")
        return folder

    return make


class _NoTextTower:
    """Stands in for MiniLM in the manifest fuzz: loading it is slow and not what is tested."""


def _load(name: str, folder: Path, vl=None):
    if name == "explorer":  # the whole engine: bundle, mapper built from its manifest, Explorer
        load_explorer_bundle("chair", vl, folder, shape_space_root=folder.parent.parent / "shape_space")
        return load_explorer("chair", vl, folder)
    if name == "vl":
        return load_embedded(folder)
    return load_shape_space(folder)


ERROR = {"explorer": BundleError, "vl": VLError, "shape_space": BundleError}


def _refused(name: str, folder: Path, vl, *words: str) -> str:
    def names_the_fault(error):
        for w in words:
            assert w.lower() in str(error).lower(), f"{w!r} not in the message: {error}"

    _, error = check_refused(
        lambda: _load(name, folder, vl),
        TIME_CAP_S,
        MEMORY_CAP,
        f"loading the {name} bundle",
        ERROR[name],
        f"bundle: tampered by hand ({name})",
        names_the_fault,
    )
    assert error is not None, f"{name}: loaded"
    return str(error)


def _manifest(folder: Path) -> dict:
    return json.loads((folder / MANIFEST).read_text())


def _write_manifest(folder: Path, manifest) -> None:
    (folder / MANIFEST).write_text(json.dumps(manifest))


BUNDLES = list(SHIPPED)


# ---- by hand ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", BUNDLES)
def test_one_byte_changed_in_each_weight_file(fresh, vl, name):
    folder = fresh(name)
    for weights in sorted(folder.glob("*.safetensors")):
        data = bytearray(weights.read_bytes())
        original = bytes(data)
        data[len(data) // 3] ^= 0x01
        weights.write_bytes(bytes(data))
        _refused(name, folder, vl, weights.name, "SHA-256")
        weights.write_bytes(original)


@pytest.mark.parametrize("name", BUNDLES)
def test_manifest_with_a_wrong_shape(fresh, vl, name):
    folder = fresh(name)
    manifest = _manifest(folder)
    file, meta = next(iter(sorted(manifest["files"].items())))
    tensor = min(meta["tensors"])
    meta["tensors"][tensor]["shape"] = [7, 7, 7]
    _write_manifest(folder, manifest)
    _refused(name, folder, vl, tensor, file, "shape", "[7, 7, 7]")


@pytest.mark.parametrize("name", BUNDLES)
def test_manifest_with_a_wrong_dtype(fresh, vl, name):
    folder = fresh(name)
    manifest = _manifest(folder)
    file, meta = next(iter(sorted(manifest["files"].items())))
    tensor = min(meta["tensors"])
    meta["tensors"][tensor]["dtype"] = "int8"
    _write_manifest(folder, manifest)
    _refused(name, folder, vl, tensor, file, "int8")


@pytest.mark.parametrize("name", BUNDLES)
def test_a_missing_weight_file(fresh, vl, name):
    folder = fresh(name)
    for weights in sorted(folder.glob("*.safetensors")):
        data = weights.read_bytes()
        weights.unlink()
        _refused(name, folder, vl, weights.name, "missing")
        weights.write_bytes(data)


@pytest.mark.parametrize("name", BUNDLES)
def test_a_missing_manifest(fresh, vl, name):
    folder = fresh(name)
    (folder / MANIFEST).unlink()
    _refused(name, folder, vl, MANIFEST if name != "explorer" else "no chair model bundle")


PICKLES = [
    "model.pkl",
    "weights.pt",
    "weights.pth",
    "model.pickle",
    "pytorch_model.bin",
    "last.ckpt",
    "codes.npy",
    "arrays.npz",
    "model.joblib",
    "model.pkl.gz",
    "MODEL.PT",
]


@pytest.mark.parametrize("name", BUNDLES)
@pytest.mark.parametrize("pickle_name", PICKLES)
def test_a_pickle_dropped_in_the_folder_is_refused(fresh, vl, name, pickle_name):
    folder = fresh(name)
    (folder / pickle_name).write_bytes(b"\x80\x04\x95never unpickled.")
    _refused(name, folder, vl, pickle_name, "not safetensors")


@pytest.mark.parametrize("name", BUNDLES)
def test_a_pickle_listed_in_the_manifest_is_refused(fresh, vl, name):
    """Listed with its real SHA-256, a pickle is still refused: only .safetensors are read."""
    folder = fresh(name)
    manifest = _manifest(folder)
    weights = folder / "model.safetensors.pt"
    weights.write_bytes(b"\x80\x04\x95never unpickled.")
    manifest["files"][weights.name] = {"sha256": sha256_file(weights), "tensors": {}}
    _write_manifest(folder, manifest)
    _refused(name, folder, vl, weights.name)


@pytest.mark.parametrize("name", BUNDLES)
@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", ("not valid JSON",)),
        ("", ("not valid JSON",)),
        ("[" * 100_000 + "]" * 100_000, ("not valid JSON",)),
        ('{"bundle_format": ' + "9" * 5000 + "}", ("not valid JSON",)),
        ("\udcff", ("not valid JSON",)),
        ("[]", ("format",)),
    ],
)
def test_manifest_not_json_or_not_a_manifest(fresh, vl, name, text, words):
    folder = fresh(name)
    (folder / MANIFEST).write_bytes(text.encode("utf-8", "surrogateescape"))
    _refused(name, folder, vl, *words)


@pytest.mark.parametrize("name", BUNDLES)
@pytest.mark.parametrize(
    "field, value, words",
    [
        ("bundle_format", 2, ("format 1",)),
        ("bundle_format", "1", ("format 1",)),
        ("version", "9.0.0", ("version", "9.0.0")),
        ("version", None, ("version",)),
        ("kind", "something-else", ("something-else",)),
    ],
)
def test_manifest_of_another_version_or_kind(fresh, vl, name, field, value, words):
    folder = fresh(name)
    manifest = _manifest(folder)
    manifest[field] = value
    _write_manifest(folder, manifest)
    _refused(name, folder, vl, *words)


@pytest.mark.parametrize("name", BUNDLES)
def test_a_manifest_naming_a_file_outside_the_folder(fresh, vl, name):
    folder = fresh(name)
    manifest = _manifest(folder)
    file = next(iter(manifest["files"]))
    manifest["files"]["../" + file] = manifest["files"].pop(file)
    _write_manifest(folder, manifest)
    _refused(name, folder, vl, "unexpected file")


# ---- by machine: the manifest --------------------------------------------------------------

JSON = st.recursive(
    st.none() | st.booleans() | st.integers(-(2**70), 2**70) | st.floats() | st.text(max_size=12),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=20,
)


def _paths(obj, prefix=()):
    if isinstance(obj, dict):
        for k, v in obj.items():
            yield (*prefix, k)
            yield from _paths(v, (*prefix, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj[:3]):
            yield (*prefix, i)
            yield from _paths(v, (*prefix, i))


_MANIFESTS = {name: json.loads((p / MANIFEST).read_text()) for name, p in SHIPPED.items() if (p / MANIFEST).exists()}
_PATHS = {name: sorted(set(_paths(m)), key=str) for name, m in _MANIFESTS.items()}


@st.composite
def manifest_edits(draw, name: str):
    manifest = copy.deepcopy(_MANIFESTS[name])
    for _ in range(draw(st.integers(1, 3))):
        where = draw(st.sampled_from(_PATHS[name]))
        node = manifest
        try:
            for key in where[:-1]:
                node = node[key]
            action = draw(st.sampled_from(["replace", "delete"]))
            if action == "replace":
                node[where[-1]] = draw(JSON)
            elif isinstance(node, dict):
                del node[where[-1]]
            else:
                node.pop(where[-1])
        except (KeyError, IndexError, TypeError):
            continue  # an earlier edit removed the path
    return manifest


def _manifest_fuzz(copies, vl, monkeypatch, name, manifest):
    """Load a bundle whose weights are intact but whose manifest was edited."""
    monkeypatch.setattr(embedded, "TextTower", _NoTextTower)
    folder = copies[name]
    original = (folder / MANIFEST).read_bytes()
    target = f"bundle: manifest edited ({name})"

    def plain_message(error):
        assert str(error) and "Traceback" not in str(error)

    try:
        _write_manifest(folder, manifest)
        result, error = check_refused(
            lambda: _load(name, folder, vl),
            TIME_CAP_S,
            MEMORY_CAP,
            f"loading the {name} bundle",
            ERROR[name],
            target,
            plain_message,
        )
    finally:
        (folder / MANIFEST).write_bytes(original)
    if error is None:
        record(target, "accepted")
    return result, error


@fuzz(N - 10)  # each accepted edit builds a whole Explorer
@given(manifest=manifest_edits("explorer"))
def test_explorer_manifest_edited_by_machine(copies, vl, monkeypatch, manifest):
    _manifest_fuzz(copies, vl, monkeypatch, "explorer", manifest)


@fuzz(N)
@given(manifest=manifest_edits("vl"))
def test_vl_manifest_edited_by_machine(copies, vl, monkeypatch, manifest):
    _manifest_fuzz(copies, vl, monkeypatch, "vl", manifest)


@fuzz(N)
@given(manifest=manifest_edits("shape_space"))
def test_shape_space_manifest_edited_by_machine(copies, vl, monkeypatch, manifest):
    _manifest_fuzz(copies, vl, monkeypatch, "shape_space", manifest)


# ---- by machine: a weight file rewritten along with its manifest entry -------------------------


@fuzz(N)
@given(
    damage=st.sampled_from(["header replaced", "header bytes flipped", "data bytes flipped", "truncated"]),
    header=JSON.map(lambda v: json.dumps(v).encode()),
    where=st.lists(st.floats(0, 1), min_size=1, max_size=4),
    mask=st.integers(1, 255),
)
def test_weight_file_rewritten_with_a_matching_sha(copies, tmp_path, damage, header, where, mask):
    """Someone changed a weight file and put its new SHA-256 in the manifest. The file's own
    header (a length and a JSON table of tensors) may be anything: loading still ends in a
    BundleError, or (data bytes changed only) in tensors with the manifest's names, dtypes
    and shapes. Their values are whatever the file holds: the SHA-256 in the manifest is the
    only integrity check, and it guards against damage, not against someone who rewrites both."""
    folder = tmp_path / "shape_space"
    if not folder.exists():
        shutil.copytree(copies["shape_space"], folder)
    weights = folder / "encoder.safetensors"
    data = bytearray((copies["shape_space"] / "encoder.safetensors").read_bytes())
    body = 8 + int.from_bytes(data[:8], "little")  # where the tensor bytes start
    if damage == "header replaced":
        data = bytearray(len(header).to_bytes(8, "little") + header + bytes(data[body:]))
    elif damage == "truncated":
        data = data[: int(len(data) * where[0])]
    else:
        lo, hi = (0, body) if damage == "header bytes flipped" else (body, len(data))
        for w in where:
            data[min(lo + int(w * (hi - lo)), hi - 1)] ^= mask
    weights.write_bytes(bytes(data))
    manifest = _manifest(copies["shape_space"])
    manifest["files"]["encoder.safetensors"]["sha256"] = sha256_file(weights)
    _write_manifest(folder, manifest)
    result, error, _ = bounded(lambda: load_bundle(folder), TIME_CAP_S, MEMORY_CAP, "load_bundle")
    if error is not None:
        assert isinstance(error, BundleError), f"{type(error).__name__}: {error}"
        assert "encoder.safetensors" in str(error)
        assert damage != "data bytes flipped", f"changed tensor values were refused: {error}"
        record("bundle: weight file rewritten, SHA matching", "refused")
        return
    assert damage in ("data bytes flipped", "header bytes flipped"), damage
    loaded_manifest, tensors = result
    for key, want in loaded_manifest["files"]["encoder.safetensors"]["tensors"].items():
        t = tensors["encoder"][key]
        assert list(t.shape) == want["shape"] and str(t.dtype).replace("torch.", "") == want["dtype"]
    record("bundle: weight file rewritten, SHA matching", "accepted")


# ---- nothing ever unpickles ----------------------------------------------------------------

PICKLE_MODULES = {"pickle", "cPickle", "_pickle", "dill", "joblib", "cloudpickle", "shelve", "marshal"}


def _pickle_problems(tree: ast.AST, where: str) -> list[str]:
    """Imports of pickle modules and calls of loaders that unpickle, in one module's AST."""
    problems = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            problems += [f"{where}:{node.lineno} imports {a.name}" for a in node.names if a.name.split(".")[0] in PICKLE_MODULES]
        elif isinstance(node, ast.ImportFrom) and node.module:
            root = node.module.split(".")[0]
            if root in PICKLE_MODULES or (root == "torch" and any(a.name == "load" for a in node.names)):
                problems.append(f"{where}:{node.lineno} imports from {node.module}")
        elif isinstance(node, ast.Call):
            name = ast.unparse(node.func)
            keywords = {k.arg: k.value for k in node.keywords}
            root, last = name.split(".")[0], name.split(".")[-1]

            def flag_is(key, value, keywords=keywords):
                return isinstance(keywords.get(key), ast.Constant) and keywords[key].value is value

            if last == "load" and root in ("np", "numpy") and not flag_is("allow_pickle", False):
                problems.append(f"{where}:{node.lineno} calls {name} without allow_pickle=False")
            elif (last in ("load", "loads", "Unpickler") and root in PICKLE_MODULES | {"torch"}) or last in (
                "read_pickle",
                "load_state_dict_from_url",
            ):
                problems.append(f"{where}:{node.lineno} calls {name}")
            elif last == "from_pretrained" and "Model" in name and not flag_is("use_safetensors", True):
                problems.append(f"{where}:{node.lineno} calls {name} without use_safetensors=True")
    return problems


def test_no_code_calls_a_pickle_based_loader():
    """core/ and app/ import no pickle module and call no loader that unpickles: no
    pickle/dill/joblib/marshal/shelve, no torch.load, no np.load without allow_pickle=False,
    no pandas.read_pickle, no model `from_pretrained` without use_safetensors=True."""
    problems = []
    files = sorted([*REPO.glob("core/**/*.py"), *REPO.glob("app/**/*.py")])
    assert len(files) > 30
    for path in files:
        problems += _pickle_problems(ast.parse(path.read_text(), filename=str(path)), str(path.relative_to(REPO)))
    assert not problems, "pickle-based loading:\n" + "\n".join(problems)


def test_the_static_check_catches_what_it_should():
    """The checker, on code that does unpickle, complains about every line (it can fail)."""
    bad = """
import pickle
from torch import load
import numpy as np, torch, pandas as pd
a = torch.load("a")
b = np.load("b")
c = np.load("c", allow_pickle=True)
d = pd.read_pickle("d")
e = pickle.loads(b"")
f = BertModel.from_pretrained("f")
"""
    assert len(_pickle_problems(ast.parse(bad), "bad")) == 8
    good = 'import numpy as np\nx = np.load("a", allow_pickle=False)\nm = BertModel.from_pretrained("m", use_safetensors=True)\n'
    assert _pickle_problems(ast.parse(good), "good") == []
    assert {".pkl", ".pickle", ".pt", ".pth", ".npy", ".npz", ".bin", ".ckpt", ".joblib"} <= set(FORBIDDEN_SUFFIXES)

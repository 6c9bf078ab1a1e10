"""The vision-language space (the paper's CLIP: sketch encoder E_I, text encoder E_T).

Two backends behind one interface (:class:`core.vl.base.VLBackend`):

- ``"embedded"``: the default, shipped in ``resources/vl/embedded`` and trained here
  (:mod:`core.vl.embedded`): a frozen pre-trained sentence encoder (all-MiniLM-L6-v2) with
  a trained projection, and a compact sketch CNN trained from scratch;
- ``"openai-clip:PATH"``: OpenAI CLIP ViT-B/32 from a local folder or the Hugging Face
  cache (:mod:`core.vl.openai_clip`), for users who have its files.

``load(spec)`` takes the same string as the app's setting and the ``--vl`` option.
"""

from __future__ import annotations

from pathlib import Path

from core.errors import VLError
from core.vl.base import PromptTruncatedWarning, VLBackend, check_sketches, check_texts

DEFAULT_SPEC = "embedded"

__all__ = ["DEFAULT_SPEC", "PromptTruncatedWarning", "VLBackend", "VLError", "check_sketches", "check_texts", "load"]

_CACHE: dict[str, VLBackend] = {}


def load(spec: str = DEFAULT_SPEC, *, cache: bool = True) -> VLBackend:
    """The backend for ``spec``: ``"embedded"``, ``"embedded:FOLDER"`` or ``"openai-clip:PATH"``.

    ``PATH`` for OpenAI CLIP is a folder holding the transformers files of a CLIP model, or a
    Hugging Face model id that is already in the local cache (nothing is downloaded).
    Backends are cached per spec; ``cache=False`` loads afresh.
    """
    if not isinstance(spec, str) or not spec.strip():
        raise VLError('no vision-language model named: use "embedded" or "openai-clip:PATH"')
    spec = spec.strip()
    if cache and spec in _CACHE:
        return _CACHE[spec]
    kind, _, arg = spec.partition(":")
    backend: VLBackend
    if kind == "embedded":
        from core.vl.embedded import load_embedded

        backend = load_embedded(Path(arg) if arg else None)
    elif kind == "openai-clip":
        if not arg:
            raise VLError('openai-clip needs a path: "openai-clip:/path/to/clip-vit-base-patch32"')
        from core.vl.openai_clip import load_openai_clip

        backend = load_openai_clip(arg)
    else:
        raise VLError(f'unknown vision-language model {spec!r}: use "embedded" or "openai-clip:PATH"')
    backend.spec = spec
    if cache:
        _CACHE[spec] = backend
    return backend

"""A folder of derived trees that ``hybrid8 generate`` reuses: opt-in, ``$HYBRID8_TREE_CACHE``.

A tree depends only on the robot file (its text, base name, prefix and assembly mode) and on
the sources that derive, print and render it, so an entry is keyed by the SHA-256 of those, and
holds the tree's files with their SHA-256 (an entry whose files do not match is derived again).
It is for work that generates the same robots again and again (the test suite sets it to one
temporary folder per run, so that the commands' file handling is tested on many trees without
deriving each anew; the derivation itself is tested without it). Unset, every ``generate``
derives.
"""
from __future__ import annotations

import hashlib
import json
import os
import tempfile
from functools import lru_cache
from importlib import resources
from pathlib import Path

__all__ = ["tree_cache_folder", "tree_fingerprint", "cached_tree"]


def tree_cache_folder() -> Path | None:
    """``$HYBRID8_TREE_CACHE`` as a path, or None where it is unset or empty."""
    folder = os.environ.get("HYBRID8_TREE_CACHE", "")
    return Path(folder) if folder else None


@lru_cache(maxsize=1)
def tree_fingerprint() -> str:
    """SHA-256 over every source of a generated tree: the NumPy sources of
    :func:`hybrid8.app.model.generator_fingerprint` and the C and CMake templates."""
    from .model import generator_fingerprint
    digest = hashlib.sha256(generator_fingerprint().encode())
    templates = Path(str(resources.files("hybrid8.templates")))
    for kind in ("c", "cmake"):
        for path in sorted((templates / kind).glob("*.jinja")):
            digest.update(f"{kind}/{path.name}".encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def _key(robot) -> str:
    parts = [robot.source, robot.sha256, robot.prefix, str(robot.parallel.mode), tree_fingerprint()]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()


def _digest(files: dict) -> str:
    digest = hashlib.sha256()
    for name in sorted(files):
        digest.update(name.encode() + b"\0" + files[name].encode() + b"\0")
    return digest.hexdigest()


def cached_tree(robot, derive, say=lambda message: None):
    """The tree of ``robot``: from the cache folder where an intact entry is there, else
    ``derive()`` (a :class:`hybrid8.generator.GeneratedTree`), stored atomically. Without
    ``$HYBRID8_TREE_CACHE``: ``derive()``."""
    from ..generator import GeneratedTree
    folder = tree_cache_folder()
    if folder is None:
        return derive()
    entry = folder / f"{_key(robot)}.json"
    try:
        data = json.loads(entry.read_text(encoding="utf-8"))
        if _digest(data["files"]) == data["sha256"]:
            say(f"the tree from the tree cache ({entry})")
            return GeneratedTree(data["files"], data["operations"], data["seconds"])
    except (OSError, ValueError, KeyError, TypeError):
        pass
    tree = derive()
    try:
        folder.mkdir(parents=True, exist_ok=True)
        text = json.dumps({"files": tree.files, "operations": tree.operations,
                           "seconds": tree.seconds, "sha256": _digest(tree.files)})
        handle, temporary = tempfile.mkstemp(dir=folder, suffix=".tmp")
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, entry)
    except OSError as error:              # a cache that cannot be written only costs time
        say(f"note: the tree cache was not updated ({error.strerror or error})")
    return tree

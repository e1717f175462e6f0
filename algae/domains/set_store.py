"""Training scenes' trajectory sets kept on disk between a pipeline's stages.

Sampling a JACO scene's set (rejection sampling against the table, forward kinematics of every
draw) takes about a third of a second, and every stage of the pipeline is a process of its
own that reads the same training scenes' sets again: about 6 s per JACO stage, before any
work. The set is a function of the scene and the domain's code alone, so it is stored under a
key of both (every file of algae/domains/ is hashed into it) and read back bit for bit; a
change to the code makes new keys. Only training scenes are stored: every learning stage reads
them, while a test scene's set is read by two stages and a JACO set is 16 MB. Files are
written to a temporary name and renamed, so stages that race write the same bytes safely.
Without a folder configured (`set_store` in params.yaml; stages/common.py) nothing is stored.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Callable
from functools import lru_cache
from pathlib import Path

import numpy as np

_folder: list[Path | None] = [None]


def use_set_store(folder: Path | None) -> None:
    """Store training sets in `folder` from now on in this process (None: store nothing)."""
    _folder[0] = folder


def stored_states(scene_json: str, compute: Callable[[], np.ndarray]) -> np.ndarray:
    """The states of a training scene's set: read from the store, or computed and stored."""
    folder = _folder[0]
    if folder is None:
        return compute()
    key = hashlib.sha256(f"{_domains_digest()}\0{scene_json}".encode()).hexdigest()[:32]
    path = folder / f"{key}.npy"
    try:
        states = np.load(path, allow_pickle=False)
    except (FileNotFoundError, ValueError, OSError):
        states = compute()
        folder.mkdir(parents=True, exist_ok=True)
        handle, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
        try:
            with os.fdopen(handle, "wb") as out:
                np.save(out, states, allow_pickle=False)
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
    states.setflags(write=False)
    return states


@lru_cache(maxsize=1)
def _domains_digest() -> str:
    """A hash of every file of algae/domains/ (code and robot models)."""
    root = Path(__file__).resolve().parent
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts):
        h.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return h.hexdigest()

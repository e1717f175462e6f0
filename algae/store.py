"""Arrays kept on disk between stages: one folder, one file per array, named by a digest.

The loop's stages run one after the other, each in a process of its own, on the same scenes:
what one of them computed at a cost (a synthesized feature's counts over a trajectory set,
which takes a sandbox; an arm's sampled trajectory set, which takes forward kinematics of
thousands of motions) the next one reads here instead. A key is a digest of everything the
array depends on, this implementation of algae included (`implementation_digest`), so a store
is a stage's speed, never a second source of truth: what a stage writes is the same without it.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import os
import sys
import time
import weakref
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from algae.features.vocabulary import lasting


@lru_cache(maxsize=1)
def implementation_digest() -> str:
    """A digest of every module of algae (the sandbox, its guards and checks, the samplers,
    the scene as code sees it), Python's and numpy's versions. Any change to them, however
    small, and no stored array is used."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256(f"{sys.version}\0numpy {np.__version__}\0".encode())
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


class IdentityTable:
    """Values kept by an array's identity while the array lives, and only for an array that is
    `lasting` (it cannot change under the value): a trajectory set's name, its digest, its
    serial. Anything else gets nothing kept, so a caller makes its value anew each time."""

    def __init__(self) -> None:
        self._entries: dict[int, tuple[weakref.ref, str]] = {}

    def get(self, array: np.ndarray) -> str | None:
        entry = self._entries.get(id(array))
        return entry[1] if entry is not None and entry[0]() is array else None

    def keep(self, array: np.ndarray, value: str) -> None:
        if not lasting(array):
            return
        key = id(array)
        self._entries[key] = (weakref.ref(array), value)
        weakref.finalize(array, self._entries.pop, key, None)

    def get_or_make(self, array: np.ndarray, make: Callable[[], str]) -> str:
        value = self.get(array)
        if value is None:
            value = make()
            self.keep(array, value)
        return value


#: The names of read-only arrays that say what they hold: a trajectory set is named by the key
#: it is built under (the scene and algae's code, which fix its numbers), so that what keys
#: values by an array's numbers (features/values.py) need not hash its 16 MB again in every
#: stage that reads it.
_NAMES = IdentityTable()


def name_array(array: np.ndarray, name: str) -> None:
    """Let `name` stand for the numbers of `array` where they cannot change (`lasting`: a
    view of a writable array can, and is not named)."""
    _NAMES.keep(array, name)


def array_name(array: np.ndarray) -> str | None:
    """The name given to this very array (name_array), if it was given one."""
    return _NAMES.get(array)


@dataclass(frozen=True)
class ArrayStore:
    """float64 arrays, one .npy file each under `folder`, named by their key (a hex digest).

    A file is written whole under a temporary name and then renamed, so that processes sharing
    the folder never read half of one; a file that does not hold float64 numbers of the shape
    asked for is not used. Reading a file marks it used (its time), which `trim_store` goes
    by."""

    folder: Path

    def get(self, key: str, shape: tuple[int, ...] | None = None) -> np.ndarray | None:
        """The array kept under `key`, if there is one of `shape` (any shape: None). It owns
        its memory (np.load would give a view), so that what is computed from a read-only
        one may be kept by its identity (algae/features/vocabulary.py, `lasting`)."""
        path = self._path(key)
        try:
            with open(path, "rb") as stored:
                array = _read_float64(stored, shape)
        except (OSError, ValueError):
            return None
        if array is None:
            return None
        with contextlib.suppress(OSError):
            os.utime(path)
        return array

    def put(self, key: str, array: np.ndarray) -> None:
        """Keep `array` under `key`, as the .npy file np.save writes (its header made once
        per shape: a stage writes tens of thousands of small arrays of a few shapes)."""
        path = self._path(key)
        folder, name = os.path.split(path)
        partial = os.path.join(folder, f".{name}.{os.getpid()}.partial")
        numbers = np.ascontiguousarray(array, dtype=np.float64)
        with _new_file(partial) as out:
            out.write(_npy_header(numbers.shape))
            out.write(numbers.reshape(-1).view(np.uint8).data)
        os.replace(partial, path)

    def _path(self, key: str) -> str:
        return os.path.join(self.folder, key[:2], f"{key}.npy")


def _new_file(path: str) -> io.BufferedWriter:
    """`path` opened for writing, its folder made where it is missing (the folder's first
    file, or a folder removed by hand): one system call for the common case, not a makedirs
    per file."""
    try:
        return open(path, "wb")  # the caller's `with` closes it
    except FileNotFoundError:
        os.makedirs(os.path.dirname(path), exist_ok=True)
        return open(path, "wb")


@lru_cache(maxsize=256)
def _npy_header(shape: tuple[int, ...]) -> bytes:
    """What np.save writes before the numbers of a float64 array of `shape` in C order."""
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f8", "fortran_order": False, "shape": shape}
    )
    return header.getvalue()


#: Per .npy version's magic, the length of the header's size field and numpy's header reader.
_VERSIONS = {
    b"\x93NUMPY\x01\x00": (2, np.lib.format.read_array_header_1_0),
    b"\x93NUMPY\x02\x00": (4, np.lib.format.read_array_header_2_0),
}


@lru_cache(maxsize=256)
def _parsed_header(magic: bytes, size_field: bytes, header: bytes) -> tuple:
    """numpy's own reading of a .npy header (shape, fortran order, dtype), memoized by its
    bytes: a store's files have a few shapes, and numpy parses the text by ast.literal_eval,
    which cost more than reading a small array's numbers. Raises ValueError on a bad one."""
    return _VERSIONS[magic][1](io.BytesIO(size_field + header))


def _read_float64(stored: io.BufferedReader, shape: tuple[int, ...] | None) -> np.ndarray | None:
    """The .npy file's numbers, read straight into an array of their own; None unless they
    are float64 in C order, of `shape` if one is asked for, and the file holds all of them
    and nothing more."""
    magic = stored.read(8)
    version = _VERSIONS.get(magic)
    if version is None:
        return None
    size_field = stored.read(version[0])
    header = stored.read(int.from_bytes(size_field, "little"))
    found, fortran_order, dtype = _parsed_header(magic, size_field, header)
    if dtype != np.dtype("<f8") or fortran_order or (shape is not None and found != shape):
        return None
    array = np.empty(found, dtype=np.float64)
    if stored.readinto(array.data.cast("B")) != array.nbytes or stored.read(1):
        return None
    return array


@dataclass(frozen=True)
class Trimmed:
    """What `trim_store` removed from a store's folder and what it kept, in files and bytes."""

    removed: int
    freed: int
    kept: int
    kept_bytes: int


#: A write left unfinished for this long is one whose process died: it goes too.
STALE_PARTIAL_SECONDS = 3600.0


def trim_store(folder: Path, max_bytes: int, now: float | None = None) -> Trimmed:
    """Remove a store's least recently used files (by their time: written, or last read by
    `ColumnStore.get`) until what is left takes at most `max_bytes`, and every unfinished
    write older than STALE_PARTIAL_SECONDS. The store only saves time (what a stage writes is
    the same without it), but every change of algae's code makes new keys, so a store that is
    never trimmed only grows."""
    now = time.time() if now is None else now
    files, removed, freed = [], 0, 0
    for path in folder.glob("*/*"):
        try:
            stat = path.stat()
        except OSError:
            continue
        if path.name.endswith(".partial"):
            if now - stat.st_mtime > STALE_PARTIAL_SECONDS:
                with contextlib.suppress(OSError):
                    path.unlink()
                    removed, freed = removed + 1, freed + stat.st_size
        elif path.suffix == ".npy":
            files.append((stat.st_mtime, path, stat.st_size))
    files.sort(reverse=True)  # the most recently used first
    kept = kept_bytes = 0
    full = False  # once a file does not fit, every older one goes too
    for _, path, size in files:
        full = full or kept_bytes + size > max_bytes
        if not full:
            kept, kept_bytes = kept + 1, kept_bytes + size
            continue
        with contextlib.suppress(OSError):
            path.unlink()
            removed, freed = removed + 1, freed + size
    return Trimmed(removed, freed, kept, kept_bytes)

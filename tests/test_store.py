import os

import numpy as np

from algae.store import ArrayStore, array_name, name_array, trim_store


def test_a_stored_file_that_is_not_of_the_shape_asked_for_is_not_used(tmp_path):
    store = ArrayStore(tmp_path)
    store.put("ab" + "0" * 62, np.ones(4))
    kept = store.get("ab" + "0" * 62, (4,))
    assert kept is not None and kept.base is None  # its own memory, not a view of a buffer
    np.testing.assert_array_equal(store.get("ab" + "0" * 62), np.ones(4))  # any shape
    assert store.get("ab" + "0" * 62, (5,)) is None  # another shape
    path = next(tmp_path.rglob("*.npy"))
    np.save(path, np.ones(4, dtype=np.float32))
    assert store.get("ab" + "0" * 62, (4,)) is None  # not float64
    path.write_bytes(b"half a file")
    assert store.get("ab" + "0" * 62, (4,)) is None
    assert store.get("cd" + "0" * 62, (4,)) is None  # never stored
    assert not list(tmp_path.rglob("*.partial"))


def test_trimming_the_store_removes_the_least_recently_used_first(tmp_path):
    """A file's time is its last use: a read refreshes it, so the counts a stage still reads
    stay while those of code that changed go; an unfinished write of a dead process goes
    too, one still being written stays."""
    store = ArrayStore(tmp_path)
    column = np.arange(128, dtype=float)  # 1,152 bytes as .npy
    for i, key in enumerate(["aa1", "bb2", "cc3", "dd4"]):
        store.put(key, column)
        os.utime(store._path(key), (1000.0 + i, 1000.0 + i))
    assert store.get("aa1", (128,)) is not None  # now the most recently used
    size = os.stat(store._path("aa1")).st_size
    stale = tmp_path / "ee" / ".ee5.npy.99.partial"
    stale.parent.mkdir()
    stale.write_bytes(b"x")
    os.utime(stale, (1000.0, 1000.0))
    fresh = tmp_path / "ee" / ".ee6.npy.98.partial"
    fresh.write_bytes(b"x")
    trimmed = trim_store(tmp_path, 2 * size + size // 2)
    assert (trimmed.removed, trimmed.kept, trimmed.kept_bytes) == (3, 2, 2 * size)
    assert trimmed.freed == 2 * size + 1
    left = {p.name for p in tmp_path.glob("*/*")}
    assert left == {"aa1.npy", "dd4.npy", fresh.name}
    assert trim_store(tmp_path, 0).kept == 0 and not list(tmp_path.glob("*/*.npy"))


def test_only_an_array_that_cannot_change_is_named_and_only_while_it_lives():
    kept = np.arange(6.0)
    kept.setflags(write=False)
    name_array(kept, "six numbers")
    assert array_name(kept) == "six numbers"
    writable, view = np.arange(6.0), kept[1:]
    name_array(writable, "changes"), name_array(view, "a view")
    assert array_name(writable) is None and array_name(view) is None
    assert array_name(kept.copy()) is None
    del kept
    again = np.arange(6.0)  # may take the identity the named array had
    again.setflags(write=False)
    assert array_name(again) is None


def test_a_kept_array_is_the_file_np_save_writes_and_its_folder_comes_back(tmp_path):
    """The store writes a .npy header of its own making once per shape: the file is still
    np.save's, byte for byte, and a folder removed by hand is made again by the next write."""
    import io
    import shutil

    store = ArrayStore(tmp_path)
    for array in (np.random.default_rng(0).normal(size=(3, 21, 5)), np.arange(6.0).reshape(2, 3).T):
        store.put("ab" + "c" * 62, array)
        saved = io.BytesIO()
        np.save(saved, np.ascontiguousarray(array))
        with open(store._path("ab" + "c" * 62), "rb") as kept:
            assert kept.read() == saved.getvalue()
        np.testing.assert_array_equal(store.get("ab" + "c" * 62, array.shape), array)
    shutil.rmtree(tmp_path / "ab")
    store.put("ab" + "d" * 62, np.ones(4))
    np.testing.assert_array_equal(store.get("ab" + "d" * 62), np.ones(4))

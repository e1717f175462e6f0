"""The process that runs feature functions inside the sandbox (see algae/sandbox.py).

Reads an npz from stdin: a JSON manifest (the scenes, and per job a code and the indices of
the inputs it runs on) and one states array per distinct input. Each code runs in its own
namespace with only allowlisted builtins; a failing job is reported by itself and the others
go on. Writes an npz of values and a JSON list of errors to stdout. It never touches files.
"""

import builtins
import copy
import io
import json
import sys

import numpy as np

from algae.features.codecheck import BUILTINS, FUNCTION_NAME, MODULES


def _restricted_import(name, globals=None, locals=None, fromlist=(), level=0):
    """numpy and math only. numpy's C code imports its own submodules through the builtins of
    the calling frame, so numpy.* must pass here; the static check already refused any
    import statement in the feature other than numpy and math."""
    if level or not (name in MODULES or name.startswith("numpy.")):
        raise ImportError(f"import of '{name}' is not allowed")
    return builtins.__import__(name, globals, locals, fromlist, level)


def _run_job(code: str, refs: list[int], scenes: list, inputs, job: int) -> dict:
    safe = {n: getattr(builtins, n) for n in BUILTINS if hasattr(builtins, n)}
    safe["__import__"] = _restricted_import
    namespace = {"__builtins__": safe}
    exec(compile(code, "<feature>", "exec"), namespace)
    function = namespace[FUNCTION_NAME]
    out = {}
    for i, ref in enumerate(refs):
        scene = copy.deepcopy(scenes[ref])  # its own copy: a code may change the dict it gets
        out[f"values_{job}_{i}"] = np.asarray(function(inputs[ref], scene), dtype=float)
    return out


class _Inputs:
    """The states arrays of the bundle, each read once and read-only: every job sees the same
    numbers, and a code that writes into its input fails with numpy's own error instead of
    changing what the next job gets (reading the npz member again per job, and copying it,
    cost more than running the features)."""

    def __init__(self, bundle) -> None:
        self._bundle, self._loaded = bundle, {}

    def __getitem__(self, ref: int) -> np.ndarray:
        if ref not in self._loaded:
            states = np.asarray(self._bundle[f"states_{ref}"], dtype=float)
            states.setflags(write=False)
            self._loaded[ref] = states
        return self._loaded[ref]


def main() -> int:
    try:
        bundle = np.load(io.BytesIO(sys.stdin.buffer.read()), allow_pickle=False)
        manifest = json.loads(bytes(bundle["manifest"]).decode())
        scenes, jobs = manifest["scenes"], manifest["jobs"]
    except BaseException as exc:
        sys.stdout.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:500]}))
        return 3
    values, errors = {}, []
    inputs = _Inputs(bundle)
    for job, (code, refs) in enumerate(jobs):
        try:
            values.update(_run_job(code, refs, scenes, inputs, job))
            errors.append(None)
        except BaseException as exc:  # report everything, including SystemExit from the code
            errors.append(f"{type(exc).__name__}: {exc}"[:500])
    values["errors"] = np.frombuffer(json.dumps(errors).encode(), dtype=np.uint8)
    buffer = io.BytesIO()
    np.savez(buffer, **values)
    sys.stdout.buffer.write(buffer.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())

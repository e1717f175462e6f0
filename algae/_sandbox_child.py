"""The process that runs one feature function inside the sandbox (see algae/sandbox.py).

Reads an npz from stdin (code, scenes as JSON, one states array per input), runs the function
with only allowlisted builtins, and writes an npz of values to stdout. Any failure is reported
as one line of JSON on stdout with exit status 3. It never touches files.
"""

import builtins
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


def main() -> int:
    try:
        bundle = np.load(io.BytesIO(sys.stdin.buffer.read()), allow_pickle=False)
        code = bytes(bundle["code"]).decode()
        scenes = json.loads(bytes(bundle["scenes"]).decode())
        safe = {n: getattr(builtins, n) for n in BUILTINS if hasattr(builtins, n)}
        safe["__import__"] = _restricted_import
        namespace = {"__builtins__": safe}
        exec(compile(code, "<feature>", "exec"), namespace)
        function = namespace[FUNCTION_NAME]
        out = {}
        for i, scene in enumerate(scenes):
            states = np.array(bundle[f"states_{i}"], dtype=float)
            out[f"values_{i}"] = np.asarray(function(states, scene), dtype=float)
        buffer = io.BytesIO()
        np.savez(buffer, **out)
        sys.stdout.buffer.write(buffer.getvalue())
        return 0
    except BaseException as exc:  # report everything, including SystemExit from the code
        sys.stdout.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:500]}))
        return 3


if __name__ == "__main__":
    sys.exit(main())

"""The process that runs feature functions inside the sandbox (see algae/sandbox.py).

Reads an npz from stdin: a JSON manifest (the scenes, and per job a code and the indices of
the inputs it runs on) and one states array per distinct input. Each job runs in a process of
its own, forked from this one after numpy is imported (a fork costs milliseconds, a fresh
interpreter ~0.2 s): a code that gets further than the static checks foresaw (changes numpy's
global state, writes to a file descriptor, exits) can change nothing that another job or this
process sees. The job process has no stdin, stdout or stderr; it hands its values back through
a pipe of its own, which this process reads up to the size it expects. Writes an npz of values
and a JSON list of errors to stdout. It never touches files.
"""

import builtins
import contextlib
import ctypes
import io
import json
import os
import resource
import signal
import sys

import numpy as np

from algae.features.codecheck import BUILTINS, FUNCTION_NAME, MODULES

#: A job's values arrive as an npz; beyond its numbers it carries at most this much.
_NPZ_OVERHEAD = 1 << 16
_PR_SET_DUMPABLE = 4


def _restricted_import(name, globals=None, locals=None, fromlist=(), level=0):
    """numpy and math only. numpy's C code imports its own submodules through the builtins of
    the calling frame, so numpy.* must pass here; the static check already refused any
    import statement in the feature other than numpy and math."""
    if level or not (name in MODULES or name.startswith("numpy.")):
        raise ImportError(f"import of '{name}' is not allowed")
    return builtins.__import__(name, globals, locals, fromlist, level)


def _values(code: str, refs: list[int], scenes: list, inputs) -> list[np.ndarray]:
    """The code's values on each of its inputs; raises on anything but real numbers."""
    safe = {n: getattr(builtins, n) for n in BUILTINS if hasattr(builtins, n)}
    safe["__import__"] = _restricted_import
    namespace = {"__builtins__": safe}
    exec(compile(code, "<feature>", "exec"), namespace)
    function = namespace[FUNCTION_NAME]
    out = []
    for ref in refs:
        values = np.asarray(function(inputs[ref], scenes[ref]))
        if values.dtype.kind not in "biuf":  # complex, strings, objects: not a feature value
            raise TypeError(f"returned values of dtype {values.dtype}, expected real numbers")
        out.append(values.astype(float))
    return out


class _Inputs:
    """The states arrays of the bundle, each read once and read-only, so that a code that
    writes into its input fails with numpy's own error."""

    def __init__(self, bundle) -> None:
        self._bundle, self._loaded = bundle, {}

    def __getitem__(self, ref: int) -> np.ndarray:
        if ref not in self._loaded:
            states = np.asarray(self._bundle[f"states_{ref}"], dtype=float)
            states.setflags(write=False)
            self._loaded[ref] = states
        return self._loaded[ref]


def _job_process(code: str, refs: list[int], scenes: list, inputs, pipe: int) -> None:
    """In the forked process: run the job, write its npz (values or error) to `pipe`, exit."""
    status = 0
    try:
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        try:
            result = {f"values_{i}": v for i, v in enumerate(_values(code, refs, scenes, inputs))}
        except BaseException as exc:  # everything, SystemExit from the code included
            result = {"error": _text(f"{type(exc).__name__}: {exc}"[:500])}
        buffer = io.BytesIO()
        np.savez(buffer, **result)
        view = memoryview(buffer.getvalue())
        while view:
            view = view[os.write(pipe, view) :]
    except BaseException:
        status = 4
    os._exit(status)


def _text(message: str) -> np.ndarray:
    return np.frombuffer(message.encode(), dtype=np.uint8)


def _run_job(code: str, refs: list[int], scenes: list, inputs) -> list[np.ndarray]:
    """The job's values from its own process; raises with the reason when it failed."""
    sizes = [inputs[ref].shape[0] for ref in refs]  # loaded here, before the fork, once
    read_end, write_end = os.pipe()
    pid = os.fork()
    if pid == 0:
        os.close(read_end)
        _job_process(code, refs, scenes, inputs, write_end)
    os.close(write_end)
    limit = 8 * sum(sizes) + _NPZ_OVERHEAD
    chunks, size = [], 0
    with os.fdopen(read_end, "rb") as stream:
        while size <= limit and (chunk := stream.read(1 << 20)):
            chunks.append(chunk)
            size += len(chunk)
    if size > limit:
        os.kill(pid, signal.SIGKILL)
    _, status = os.waitpid(pid, 0)
    if size > limit:
        raise _Failed(f"the feature wrote more than the {limit} bytes its values take")
    if os.WIFSIGNALED(status):
        cpu = resource.getrlimit(resource.RLIMIT_CPU)[0]
        raise _Failed(f"the feature's process {killed_reason(os.WTERMSIG(status), cpu)}")
    if not chunks:
        raise _Failed("the feature's process ended without a result")
    try:
        result = np.load(io.BytesIO(b"".join(chunks)), allow_pickle=False)
        if "error" in result:
            raise _Failed(bytes(result["error"]).decode(errors="replace"))
        return [np.asarray(result[f"values_{i}"], dtype=float) for i in range(len(refs))]
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise _Failed(f"the feature's process sent an unreadable result ({exc})"[:500]) from None


class _Failed(Exception):
    """The job's own error, already worded."""


def killed_reason(number: int, cpu_seconds: int) -> str:
    """Why a process ended by signal `number`, in the words of the sandbox's limits (the
    caller words the whole sandbox's end the same way)."""
    if number == signal.SIGXCPU:
        return f"exceeded the CPU-time limit of {cpu_seconds} s"
    if number == signal.SIGKILL:
        return (
            f"was killed (SIGKILL): the CPU-time limit of {cpu_seconds} s, or the machine "
            "ran out of memory"
        )
    try:
        name = signal.Signals(number).name
    except ValueError:
        name = "an unknown signal"
    return f"was killed by {name} (signal {number})"


def _not_dumpable() -> None:
    """A job process that gets beyond the checks must not read or write this process's memory
    (/proc/<pid>/mem, ptrace): Linux refuses that for a process that is not dumpable."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(_PR_SET_DUMPABLE, 0, 0, 0, 0)


def main() -> int:
    _not_dumpable()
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
            for i, job_values in enumerate(_run_job(code, refs, scenes, inputs)):
                values[f"values_{job}_{i}"] = job_values
            errors.append(None)
        except _Failed as exc:
            errors.append(str(exc))
    values["errors"] = _text(json.dumps(errors))
    buffer = io.BytesIO()
    np.savez(buffer, **values)
    sys.stdout.buffer.write(buffer.getvalue())
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""Run language-model-written feature code isolated and under limits.

Static checks (algae.features.codecheck) come first. The code then runs in a separate Python
process that has CPU-time, wall-time, memory and file-size limits, an empty working directory,
an environment with no secrets and, through bubblewrap, no network and a read-only file system
(../shared/notes/sandbox.md). Where bubblewrap is missing the sandbox refuses to run unless the
user chose the weaker `process` isolation explicitly.
"""

from __future__ import annotations

import hashlib
import io
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.errors import AlgaeError
from algae.features.codecheck import check_feature_code

ISOLATIONS = ("bwrap", "process")
#: The child's working directory: empty, in the sandbox's private /tmp.
WORKDIR = "/tmp/feature"


@dataclass(frozen=True)
class SandboxLimits:
    cpu_seconds: int = 10
    wall_seconds: float = 30.0
    memory_bytes: int = 2 << 30
    isolation: str = "bwrap"


class CodeRejected(Exception):
    """Feature code that failed a check or failed when run; the reason is for the record."""


def _set_limits(limits: SandboxLimits):
    def apply() -> None:
        cpu = limits.cpu_seconds
        resource.setrlimit(resource.RLIMIT_CPU, (cpu, cpu + 1))
        resource.setrlimit(resource.RLIMIT_AS, (limits.memory_bytes, limits.memory_bytes))
        resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))
        resource.setrlimit(resource.RLIMIT_CORE, (0, 0))

    return apply


_CHILD_ENV = {
    "PATH": "/usr/bin:/bin",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "PYTHONHASHSEED": "0",
}


def _command(isolation: str, workdir: str) -> list[str]:
    child = [sys.executable, "-I", "-m", "algae._sandbox_child"]
    if isolation == "process":
        return child
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        raise AlgaeError(
            "sandbox: bubblewrap (bwrap) is not installed, so generated feature code cannot be "
            "isolated from files and network. Install it (Debian/Ubuntu: apt-get install "
            "bubblewrap) or, accepting weaker isolation (limits and a clean environment only), "
            "set sandbox.isolation: process in params.yaml."
        )
    env = [arg for key, value in _CHILD_ENV.items() for arg in ("--setenv", key, value)]
    binds = [arg for path in _visible_paths() for arg in _mount(path)]
    namespaces = ["--unshare-all", "--die-with-parent", "--new-session"]
    mounts = [
        "--tmpfs",
        "/tmp",
        *binds,
        "--dev",
        "/dev",
        "--proc",
        "/proc",
        "--dir",
        WORKDIR,
        "--chdir",
        WORKDIR,
    ]
    return [bwrap, *namespaces, *mounts, "--clearenv", *env, *child]


def _visible_paths() -> list[str]:
    """What the child may see, read-only: the system's programs and libraries, this Python and
    its environment, and the algae package itself; not the project's data (where the hidden
    reward lives) and not home folders. They are bound after the private /tmp, so that an
    environment that lives under /tmp stays visible."""
    import algae

    system = ["/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32"]
    python = [sys.base_prefix, sys.prefix, os.path.dirname(os.path.realpath(sys.executable))]
    package = [os.path.dirname(os.path.realpath(algae.__file__))]
    chosen: list[str] = []
    for path in system + python + package:
        if os.path.islink(path) and path in system:
            chosen.append(path)  # /lib64 -> usr/lib64: recreated as a link by _mount
        elif os.path.lexists(path) and not any(_inside(path, c) for c in chosen):
            chosen = [c for c in chosen if not _inside(c, path)] + [path]
    return chosen


def _mount(path: str) -> list[str]:
    if os.path.islink(path) and os.path.dirname(path) == "/":
        return ["--symlink", os.readlink(path), path]
    return ["--ro-bind", path, path]


def _inside(path: str, folder: str) -> bool:
    """Whether path is folder or lies below it (symbolic links resolved)."""
    real, base = os.path.realpath(path), os.path.realpath(folder)
    return real == base or real.startswith(base.rstrip("/") + "/")


def run_feature_code(
    source: str, inputs: Sequence[tuple[np.ndarray, dict]], limits: SandboxLimits
) -> list[np.ndarray]:
    """Values of `feature(states, scene)` for each (states (N, d), scene dict) input.

    Raises CodeRejected with the reason when the code fails its checks, crashes, exceeds a
    limit, or returns something other than N finite numbers per input.
    """
    (result,) = run_feature_jobs([(source, inputs)], limits)
    if isinstance(result, CodeRejected):
        raise result
    return result


def run_feature_jobs(
    jobs: Sequence[tuple[str, Sequence[tuple[np.ndarray, dict]]]], limits: SandboxLimits
) -> list[list[np.ndarray] | CodeRejected]:
    """Several codes, each on its own inputs, in ONE sandbox process (it costs ~0.2 s to
    start). A job's failure is its own; if the process as a whole dies (a limit), every job
    is run again alone, so that the failure is pinned on the code that caused it."""
    if limits.isolation not in ISOLATIONS:
        raise AlgaeError(f"sandbox.isolation is '{limits.isolation}', expected one of {ISOLATIONS}")
    results: list = [None] * len(jobs)
    runnable = []
    for j, (source, _) in enumerate(jobs):
        problems = check_feature_code(source)
        if problems:
            results[j] = CodeRejected("; ".join(str(p) for p in problems))
        else:
            runnable.append(j)
    if not runnable:
        return results
    try:
        for j, result in zip(
            runnable, _run_in_child([jobs[j] for j in runnable], limits), strict=True
        ):
            results[j] = result
    except CodeRejected as whole:
        if len(runnable) == 1:
            results[runnable[0]] = whole
        else:
            for j in runnable:
                results[j] = _alone(jobs[j], limits)
    return results


def _alone(job, limits: SandboxLimits) -> list[np.ndarray] | CodeRejected:
    try:
        return _run_in_child([job], limits)[0]
    except CodeRejected as exc:
        return exc


def _run_in_child(jobs, limits: SandboxLimits) -> list[list[np.ndarray] | CodeRejected]:
    """Raises CodeRejected when the child process itself fails (a limit, a crash).

    An input that several jobs share (the same array object, e.g. one trajectory set under
    every candidate feature) is sent once, so a batch costs the size of its distinct inputs.
    """
    slots: dict[tuple[int, str], int] = {}
    arrays: dict[str, np.ndarray] = {}
    scenes: list = []
    manifest = []
    for source, inputs in jobs:
        refs = []
        for states, scene in inputs:
            key = (id(states), json.dumps(scene, sort_keys=True))
            if key not in slots:
                slots[key] = len(scenes)
                arrays[f"states_{len(scenes)}"] = np.asarray(states, dtype=float)
                scenes.append(scene)
            refs.append(slots[key])
        manifest.append([source, refs])
    bundle = io.BytesIO()
    payload = json.dumps({"scenes": scenes, "jobs": manifest}).encode()
    np.savez(bundle, manifest=np.frombuffer(payload, dtype=np.uint8), **arrays)
    if limits.isolation == "process":
        print(
            "warning: running generated code with process isolation only (no bubblewrap)",
            file=sys.stderr,
        )
    with tempfile.TemporaryDirectory(prefix="algae-sandbox-") as workdir:
        try:
            done = subprocess.run(
                _command(limits.isolation, workdir),
                input=bundle.getvalue(),
                capture_output=True,
                timeout=limits.wall_seconds,
                cwd=workdir,
                env=dict(_CHILD_ENV),
                preexec_fn=_set_limits(limits),
                check=False,
            )
        except subprocess.TimeoutExpired:
            raise CodeRejected(
                f"exceeded the wall-time limit of {limits.wall_seconds:g} s"
            ) from None
    return _read_results(done, [[s.shape[0] for s, _ in inputs] for _, inputs in jobs], limits)


def _read_results(done: subprocess.CompletedProcess, sizes: list[list[int]], limits):
    if done.returncode == 3:
        try:
            reason = json.loads(done.stdout.decode() or "{}").get("error", "failed")
        except ValueError:
            reason = "the sandbox's report was unreadable"
        raise CodeRejected(str(reason))
    if done.returncode != 0:
        # A signal shows as -N from a direct child and as 128 + N through bubblewrap.
        signal = -done.returncode if done.returncode < 0 else done.returncode - 128
        if signal in (9, 24):  # SIGKILL / SIGXCPU: the CPU-time limit
            raise CodeRejected(f"exceeded the CPU-time limit of {limits.cpu_seconds} s")
        tail = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
        raise CodeRejected(f"sandbox exited with status {done.returncode}: {tail[0]}")
    loaded = np.load(io.BytesIO(done.stdout), allow_pickle=False)
    errors = json.loads(bytes(loaded["errors"]).decode())
    results: list = []
    for j, job_sizes in enumerate(sizes):
        if errors[j] is not None:
            results.append(CodeRejected(errors[j]))
            continue
        try:
            results.append(
                [_checked(loaded[f"values_{j}_{i}"], n) for i, n in enumerate(job_sizes)]
            )
        except CodeRejected as exc:
            results.append(exc)
    return results


def _checked(values: np.ndarray, size: int) -> np.ndarray:
    if values.shape != (size,):
        raise CodeRejected(
            f"returned shape {values.shape}, expected ({size},): one value per state"
        )
    if not np.all(np.isfinite(values)):
        raise CodeRejected("returned values that are not finite (nan or inf)")
    return values


def code_digest(source: str) -> str:
    return hashlib.sha256(source.encode()).hexdigest()[:16]

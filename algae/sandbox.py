"""Run language-model-written feature code isolated and under limits.

Static checks (algae.features.codecheck) come first. The code then runs in a separate Python
process that has CPU-time, wall-time, memory and file-size limits, an empty working directory,
an environment with no secrets and, through bubblewrap, no network and a read-only file system
(../shared/notes/sandbox.md). Where bubblewrap is missing the sandbox refuses to run unless the
user chose the weaker `process` isolation explicitly.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import selectors
import shutil
import signal as signal_module
import subprocess
import sys
import tempfile
import threading
import time
import weakref
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from algae._sandbox_child import (
    ANSWER_PREFIX_BYTES,
    HASH_SEED_STATUS,
    NO_FILTER_STATUS,
    NO_LIMITS_STATUS,
    PID_NAMESPACE_FLAG,
    input_frames,
    killed_reason,
    limit_arguments,
    read_answer_prefix,
    read_results_frames,
    result_bytes,
    shape_problem,
    syscall_filter,
    widen_pipe,
)
from algae.errors import AlgaeError
from algae.features.codecheck import check_feature_code
from algae.text import verdict

ISOLATIONS = ("bwrap", "process")
#: The child's working directory: empty, in the sandbox's private /tmp.
WORKDIR = "/tmp/feature"


@dataclass(frozen=True)
class SandboxLimits:
    cpu_seconds: int = 10
    wall_seconds: float = 30.0
    memory_bytes: int = 2 << 30
    isolation: str = "bwrap"
    #: CPU seconds one feature may take per input (a trajectory set, or a batch of plans)
    feature_seconds: float = 1.0


class CodeRejected(Exception):
    """Feature code that failed a check or failed when run; the reason is for the record and
    is quoted back to the model, so it is a verdict (algae.text): printable (what the code
    made it say cannot reach a terminal raw), at most MAX_VERDICT_CHARACTERS long, and free of
    addresses and paths of this machine."""

    def __init__(self, reason: object = "") -> None:
        super().__init__(verdict(str(reason)))


_CHILD_ENV = {
    "PATH": "/usr/bin:/bin",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    # a feature that iterates over a set of strings must give the same values every run
    "PYTHONHASHSEED": "0",
}
#: How the child's interpreter starts: no user site folder (-s), no script folder or working
#: directory on the path (-P). Not -I: it implies -E, which ignores PYTHONHASHSEED, and the
#: environment is ours in full anyway (cleared, then _child_env()).
CHILD_FLAGS = ("-s", "-P")


def _child_env() -> dict[str, str]:
    """The child's whole environment: _CHILD_ENV, and the folder this algae package lies in,
    so that the child runs the caller's own algae (a worktree's, not an installed copy)."""
    import algae

    root = os.path.dirname(os.path.dirname(os.path.realpath(algae.__file__)))
    return {**_CHILD_ENV, "PYTHONPATH": root}


def _command(limits: SandboxLimits) -> list[str]:
    """The child's command line: the child sets its own limits first (`apply_limits`)."""
    child = [
        sys.executable,
        *CHILD_FLAGS,
        "-m",
        "algae._sandbox_child",
        *limit_arguments(limits.cpu_seconds, limits.memory_bytes),
    ]
    isolation = limits.isolation
    if isolation == "process":
        return child
    child.append(PID_NAMESPACE_FLAG)
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        raise AlgaeError(
            "sandbox: bubblewrap (bwrap) is not installed, so generated feature code cannot be "
            "isolated from files and network. Install it (Debian/Ubuntu: apt-get install "
            "bubblewrap) or, accepting weaker isolation (limits and a clean environment only), "
            "set sandbox.isolation: process in params.yaml."
        )
    env = [arg for key, value in _child_env().items() for arg in ("--setenv", key, value)]
    binds = [arg for path in _visible_paths() for arg in _mount(path)]
    # --cap-drop ALL: run as root, bubblewrap would otherwise keep the capabilities
    namespaces = ["--unshare-all", "--die-with-parent", "--new-session", "--cap-drop", "ALL"]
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

    # ld.so.cache: how the filter finds the system's libseccomp
    system = ["/usr", "/bin", "/sbin", "/lib", "/lib32", "/lib64", "/libx32", "/etc/ld.so.cache"]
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
    _filter_available()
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
    arrays: list[np.ndarray] = []
    scenes: list = []
    manifest = []
    for source, inputs in jobs:
        refs = []
        for states, scene in inputs:
            key = (id(states), json.dumps(scene, sort_keys=True))
            if key not in slots:
                slots[key] = len(scenes)
                arrays.append(states)
                scenes.append(scene)
            refs.append(slots[key])
        manifest.append([source, refs])
    frames = input_frames(
        {"scenes": scenes, "jobs": manifest, "feature_seconds": limits.feature_seconds}, arrays
    )
    if limits.isolation == "process":
        print(
            "warning: running generated code with process isolation only (no bubblewrap)",
            file=sys.stderr,
        )
    sizes = [[s.shape[0] for s, _ in inputs] for _, inputs in jobs]
    # what the values of every job take, plus the headers and error texts around them
    expected = sum(result_bytes(job_sizes) for job_sizes in sizes) + (1 << 16)
    server = _server_for(limits)
    try:
        return _read_results(_ask(server, frames, limits, expected), sizes, limits)
    except BaseException:  # a server that failed a batch answers no other
        server.stop()
        raise


#: What the caller keeps of the child's stderr: enough for the last line of a traceback.
STDERR_BYTES = 1 << 16


@dataclass
class _Server:
    """A sandbox process (algae._sandbox_child) that answers batch after batch: starting one
    costs ~0.2 s (an interpreter, numpy), more than a batch of a few codes often takes, and
    a stage sends hundreds. Each job still runs in a process of its own, forked by it. It
    leads a process group of its own, and stopping it kills the whole group. Only the process
    that started it stops it (a forked worker's copy of its parent's is left alone)."""

    child: subprocess.Popen
    command: list[str]
    _stopper: weakref.finalize = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self._stopper = weakref.finalize(self, _stop_server, self.child, os.getpid())

    @staticmethod
    def start(command: list[str]) -> _Server:
        # an empty working directory, removed as soon as the child stands in it: it stays
        # empty (nothing can be made in a removed directory), and nothing is left to clean up
        # by whichever process ends first (a forked worker ends without its finalizers)
        folder = tempfile.mkdtemp(prefix="algae-sandbox-")
        try:
            child = subprocess.Popen(
                command,
                stdin=subprocess.PIPE,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                cwd=folder,
                env=_child_env(),
                start_new_session=True,
            )
        finally:
            os.rmdir(folder)
        assert child.stdin is not None and child.stdout is not None  # opened as pipes
        widen_pipe(child.stdin.fileno())
        widen_pipe(child.stdout.fileno())
        return _Server(child, command)

    @property
    def alive(self) -> bool:
        return self.child.poll() is None

    def stop(self) -> None:
        self._stopper()


def _stop_server(child: subprocess.Popen, owner: int) -> None:
    """Kill the server's process group (what it left behind in `process` isolation too)."""
    if os.getpid() != owner:
        return
    with contextlib.suppress(ProcessLookupError, PermissionError):
        os.killpg(child.pid, signal_module.SIGKILL)
    child.wait()
    for pipe in (child.stdin, child.stdout, child.stderr):
        with contextlib.suppress(OSError):
            if pipe is not None:
                pipe.close()


#: Each thread's servers, by limits, and the process they belong to (a forked worker starts
#: its own; what it inherited is its parent's, kept in _INHERITED so as never to be collected
#: and stopped there).
_THREADS = threading.local()
_INHERITED: list[dict] = []


def _server_for(limits: SandboxLimits) -> _Server:
    """This thread's server for these limits, started where there is none or it has ended.
    Per thread: a server answers one batch at a time, and bubblewrap's --die-with-parent
    ends it with the thread that started it."""
    servers = getattr(_THREADS, "servers", None)
    if servers is None or _THREADS.owner != os.getpid():
        if servers is not None:
            _INHERITED.append(servers)
        servers = _THREADS.servers = {}
        _THREADS.owner = os.getpid()
    server = servers.get(limits)
    if server is None or not server.alive:
        if server is not None:
            server.stop()
        server = servers[limits] = _Server.start(_command(limits))
    return server


def stop_servers() -> None:
    """Stop this thread's sandbox servers (the next batch starts a fresh one)."""
    servers = getattr(_THREADS, "servers", None)
    if servers is not None and _THREADS.owner == os.getpid():
        for server in servers.values():
            server.stop()
        servers.clear()


def _ask(
    server: _Server, frames: Sequence[memoryview], limits: SandboxLimits, answer_bytes: int
) -> subprocess.CompletedProcess:
    """Send one batch and read the server's answer under the wall-time limit, keeping at most
    `answer_bytes` of it (the values it owes) and the last STDERR_BYTES of its stderr: a
    server that writes more is rejected (the caller stops it), so that it cannot fill this
    process's memory. Returns the answer as a finished process's output (status 0) or, where
    the server ended before it answered (a limit, a crash, a failed start), what it wrote and
    its exit status."""
    child = server.child
    out, err = bytearray(), bytearray()
    feeder = threading.Thread(target=_feed, args=(child.stdin, frames), daemon=True)
    feeder.start()
    deadline = time.monotonic() + limits.wall_seconds
    prefix = None
    with selectors.DefaultSelector() as selector:
        assert child.stdout is not None and child.stderr is not None  # opened as pipes
        selector.register(child.stdout, selectors.EVENT_READ, out)
        selector.register(child.stderr, selectors.EVENT_READ, err)
        while selector.get_map():
            if len(out) > answer_bytes + ANSWER_PREFIX_BYTES or (
                prefix and prefix[0] > answer_bytes
            ):
                raise CodeRejected(f"the sandbox wrote more than the {answer_bytes} bytes it owes")
            if prefix is not None and len(out) >= ANSWER_PREFIX_BYTES + prefix[0]:
                break
            left = deadline - time.monotonic()
            if left <= 0:
                raise CodeRejected(f"exceeded the wall-time limit of {limits.wall_seconds:g} s")
            for key, _ in selector.select(timeout=left):
                chunk = os.read(key.fd, 1 << 20)
                if not chunk:
                    selector.unregister(key.fileobj)
                    continue
                key.data.extend(chunk)
                if key.data is err and len(err) > STDERR_BYTES:
                    del err[:-STDERR_BYTES]
            if prefix is None:
                prefix = read_answer_prefix(out)
    if prefix is not None and len(out) >= ANSWER_PREFIX_BYTES + prefix[0]:
        size, last = prefix
        if len(out) > ANSWER_PREFIX_BYTES + size:
            raise CodeRejected("the sandbox wrote more than its answer")
        feeder.join()
        if last:
            server.stop()
        answer = bytes(memoryview(out)[ANSWER_PREFIX_BYTES : ANSWER_PREFIX_BYTES + size])
        return subprocess.CompletedProcess(server.command, 0, answer, bytes(err))
    try:
        returncode = child.wait(timeout=max(0.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        raise CodeRejected(f"exceeded the wall-time limit of {limits.wall_seconds:g} s") from None
    feeder.join()
    server.stop()
    return subprocess.CompletedProcess(server.command, returncode, bytes(out), bytes(err))


def _feed(pipe, frames: Sequence[memoryview]) -> None:
    """Write a batch to the server's stdin; a server that has ended just refuses it."""
    with contextlib.suppress(BrokenPipeError, OSError):
        for frame in frames:
            pipe.write(frame)
        pipe.flush()


def _no_filter_error(reason: str) -> AlgaeError:
    return AlgaeError(
        f"sandbox: generated feature code runs only under a system-call filter, and none can "
        f"be built here ({reason}). It needs Linux and libseccomp (Debian/Ubuntu: apt-get "
        "install libseccomp2; the Python side, pyseccomp, is in requirements.lock)."
    )


@functools.cache
def _filter_available() -> None:
    """Refuse to run generated code at all where the job's filter cannot be built, rather than
    reject every feature one by one (or run one unfiltered)."""
    try:
        syscall_filter()
    except (ImportError, OSError, RuntimeError) as exc:
        raise _no_filter_error(f"{type(exc).__name__}: {exc}") from None


def _read_results(done: subprocess.CompletedProcess, sizes: list[list[int]], limits):
    if done.returncode == NO_FILTER_STATUS:
        raise _no_filter_error(_report_error(done.stdout))
    if done.returncode == NO_LIMITS_STATUS:
        raise AlgaeError(
            "sandbox: the process that runs generated code could not set its own limits "
            f"(CPU, memory, files), so no code ran: {_report_error(done.stdout)}"
        )
    if done.returncode == HASH_SEED_STATUS:
        raise AlgaeError(
            "sandbox: a feature's values would differ from run to run: "
            + _report_error(done.stdout)
        )
    if done.returncode == 3:
        raise CodeRejected(f"the sandbox could not read its input: {_report_error(done.stdout)}")
    if done.returncode != 0:
        # A signal shows as -N from a direct child and as 128 + N through bubblewrap.
        signal = -done.returncode if done.returncode < 0 else done.returncode - 128
        if signal > 0:
            raise CodeRejected(f"the sandbox {killed_reason(signal, limits.cpu_seconds)}")
        tail = done.stderr.decode(errors="replace").strip().splitlines()[-1:] or [""]
        raise CodeRejected(f"sandbox exited with status {done.returncode}: {tail[0][:300]}")
    try:
        answers = read_results_frames(done.stdout, sizes)
    except (ValueError, TypeError) as exc:
        raise CodeRejected(f"the sandbox's output was unreadable ({exc})"[:500]) from None
    results: list = []
    for answer, job_sizes in zip(answers, sizes, strict=True):
        if isinstance(answer, str):
            results.append(CodeRejected(answer[:500]))
            continue
        try:
            results.append([_checked(v, n) for v, n in zip(answer, job_sizes, strict=True)])
        except CodeRejected as exc:
            results.append(exc)
    return results


def _report_error(stdout: bytes) -> str:
    """The error text of a report the child writes when it cannot start its jobs."""
    try:
        reason = json.loads(stdout.decode() or "{}").get("error", "failed")
    except (ValueError, AttributeError):
        reason = "the sandbox's report was unreadable"
    return str(reason)[:500]


#: The largest magnitude a feature may take at one state. Far beyond any distance, angle or
#: count a feature measures, and low enough that a trajectory's sum, the IRL scores and their
#: exponentials stay finite: values of 1e308 per state pass a finiteness check, then sum to inf.
MAX_STATE_VALUE = 1e9


def _checked(values: np.ndarray, size: int) -> np.ndarray:
    problem = shape_problem(values, size)
    if problem:
        raise CodeRejected(problem)
    if not np.all(np.isfinite(values)):
        raise CodeRejected("returned values that are not finite (nan or inf)")
    largest = float(np.abs(values).max()) if values.size else 0.0
    if largest > MAX_STATE_VALUE:
        raise CodeRejected(
            f"returned a value of magnitude {largest:.3g}; a feature's values must stay within "
            f"±{MAX_STATE_VALUE:.0e} per state, so that sums over trajectories stay finite"
        )
    return values


def code_digest(source: str) -> str:
    return hashlib.sha256(source.encode()).hexdigest()[:16]

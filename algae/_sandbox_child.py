"""The process that runs feature functions inside the sandbox (see algae/sandbox.py).

Answers batch after batch, until its input ends (a start costs ~0.2 s, a batch often less).
Reads each batch from stdin (`read_batch`): a JSON manifest (the scenes, and per job a code and
the indices of the inputs it runs on), then one states array per distinct input, raw. Each job
runs in a process of its own, forked from this one after numpy is imported (a fork costs
milliseconds, a fresh interpreter ~0.2 s): a code that gets further than the static checks
foresaw (changes numpy's global state, writes to a file descriptor, exits, forks) can change
nothing that a later job or this process sees: this process is the subreaper of everything a job
starts, and kills and reaps all of it before the next job begins. The job process has no stdin,
stdout or stderr; it hands its values back through a pipe of its own, which this process reads
up to the size it expects. Before the code runs, the job process loads a system-call filter
(seccomp, through the system's libseccomp) that refuses what a feature never needs: opening or
changing files, sockets, new processes, signals to other processes, and the kernel's privileged
interfaces. That is the wall that holds where bubblewrap is absent (`process` isolation), and a
second one inside it. Answers each batch on stdout (`answer_prefix`, then `results_frames`:
every job's values and a JSON list of errors), and retires after an answer once its own work
has used half its CPU-time limit or it has grown (`_retiring`). It never touches files.
"""

import ast
import builtins
import contextlib
import ctypes
import errno
import fcntl
import io
import json
import os
import resource
import select
import signal
import sys
import time
from typing import Any

import numpy as np

from algae.features.codecheck import BUILTINS, FUNCTION_NAME, MODULES
from algae.features.guards import guarded_numpy, guarded_tree, helpers
from algae.text import capped, redacted

_PR_SET_PDEATHSIG, _PR_SET_DUMPABLE, _PR_SET_CHILD_SUBREAPER = 1, 4, 36
#: The argument the caller adds when it runs this under bubblewrap, in a PID namespace of its
#: own; kill(-1) is used only then, and only if this process is PID 2 there (elsewhere it
#: would reach every process of the user).
PID_NAMESPACE_FLAG = "--own-pid-namespace"
_OWN_PID_NAMESPACE = PID_NAMESPACE_FLAG in sys.argv[1:] and os.getpid() == 2
#: The argument before the limits the caller gives this process (`limit_arguments`): CPU
#: seconds and the address space in bytes.
LIMITS_FLAG = "--limits"


def limit_arguments(cpu_seconds: int, memory_bytes: int) -> list[str]:
    """What the caller appends to the command so that this process limits itself."""
    return [LIMITS_FLAG, str(int(cpu_seconds)), str(int(memory_bytes))]


def apply_limits(argv: list[str]) -> None:
    """Set this process's limits from its arguments before it reads any input (what it forks
    for a job inherits them): CPU time, address space, no file it could write and no core dump.
    The process sets them itself, rather than the caller between fork and exec, so that the
    caller can start it by vfork: a fork of a stage's process copies the page tables of its
    gigabytes of trajectory sets, every time. Without the limits it refuses to run."""
    try:
        at = argv.index(LIMITS_FLAG)
        cpu, memory = int(argv[at + 1]), int(argv[at + 2])
    except (ValueError, IndexError):
        raise ValueError(f"the sandbox was started without its {LIMITS_FLAG}") from None
    global _JOB_CPU_SECONDS
    _JOB_CPU_SECONDS = cpu
    # this process's own work (reading batches, forking jobs) against twice a job's limit, and
    # it retires once it has spent one (_retiring): every batch finds at least a job's limit of
    # it left, as a fresh process would; each job is held to its own limit (_job_process)
    resource.setrlimit(resource.RLIMIT_CPU, (2 * cpu, 2 * cpu + 1))
    resource.setrlimit(resource.RLIMIT_AS, (memory, memory))
    resource.setrlimit(resource.RLIMIT_FSIZE, (0, 0))
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))
    _fixed_allocation()


#: A job's CPU-time limit in seconds (apply_limits), which _job_process sets after the fork.
_JOB_CPU_SECONDS = 0
#: glibc's mallopt parameter for the size from which memory is mapped of its own.
_M_MMAP_THRESHOLD = -3
#: The size from which this process's allocations are mapped of their own (glibc's default).
MMAP_THRESHOLD_BYTES = 128 << 10


#: glibc's mallopt parameter for how much free memory at the heap's top is kept rather than
#: returned to the system.
_M_TRIM_THRESHOLD = -1
#: What a job process allocates from its heap rather than mapping of its own: glibc's largest
#: threshold on 64-bit systems (a trajectory set's arrays, ~16 MB, are below it).
JOB_MMAP_THRESHOLD_BYTES = 32 << 20
#: What free memory at the top of a job's heap it keeps for its next arrays.
JOB_TRIM_THRESHOLD_BYTES = 1 << 30


def _job_allocation() -> None:
    """In a job process (it lives for one code): take the code's arrays from the heap and keep
    what it frees for the next ones. With this process's fixed threshold every temporary
    array of a code (a few per state feature, each the size of a trajectory set) was mapped
    anew and its pages faulted in and zeroed, about a third of a job's time on the arm's sets.
    The job's memory goes with it, so what it keeps cannot grow this process's."""
    _mallopt(_M_MMAP_THRESHOLD, JOB_MMAP_THRESHOLD_BYTES)
    _mallopt(_M_TRIM_THRESHOLD, JOB_TRIM_THRESHOLD_BYTES)


def _fixed_allocation() -> None:
    """Map every allocation from MMAP_THRESHOLD_BYTES up of its own, and return it on free:
    glibc otherwise raises the threshold after a large free and keeps later inputs in a heap
    that does not shrink, so that what a job inherits would grow with the batches before it."""
    _mallopt(_M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES)


def _mallopt(option: int, value: int) -> None:
    """glibc's mallopt(option, value); nothing where the C library has none (musl, macOS)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).mallopt(option, value)


#: System calls the filter refuses (EPERM) in a job. A denylist, not an allowlist: what numpy
#: and the interpreter call while computing (memory, time, futexes, reads and writes on the
#: descriptors the job already holds) differs between versions and must keep working, while
#: every way out of the process is named here. Names a kernel architecture lacks (open on
#: arm64) are skipped by libseccomp.
REFUSED_SYSCALLS = (
    # files: open, create, change, remove, link
    "open", "openat", "openat2", "creat", "open_by_handle_at", "name_to_handle_at",
    "mkdir", "mkdirat", "mknod", "mknodat", "rmdir", "unlink", "unlinkat",
    "rename", "renameat", "renameat2", "link", "linkat", "symlink", "symlinkat",
    "truncate", "ftruncate", "fallocate", "chmod", "fchmod", "fchmodat", "fchmodat2",
    "chown", "fchown", "lchown", "fchownat", "utime", "utimes", "utimensat", "futimesat",
    "setxattr", "lsetxattr", "fsetxattr", "removexattr", "lremovexattr", "fremovexattr",
    "inotify_init", "inotify_init1", "fanotify_init", "io_uring_setup", "io_uring_enter",
    "io_uring_register",
    # network and other processes' endpoints
    "socket", "socketpair", "connect", "bind", "listen", "accept", "accept4",
    "sendto", "sendmsg", "sendmmsg", "recvfrom", "recvmsg", "recvmmsg",
    # new processes and programs (threads stay allowed: see the clone rule)
    "fork", "vfork", "execve", "execveat",
    # other processes: signals, memory, tracing
    "kill", "tkill", "tgkill", "rt_sigqueueinfo", "rt_tgsigqueueinfo",
    "pidfd_open", "pidfd_send_signal", "pidfd_getfd", "ptrace",
    "process_vm_readv", "process_vm_writev", "process_madvise", "kcmp",
    # privileges, namespaces and the kernel's own interfaces
    "mount", "umount2", "pivot_root", "chroot", "unshare", "setns", "move_mount",
    "open_tree", "fsopen", "fsmount", "fspick", "bpf", "perf_event_open", "userfaultfd",
    "keyctl", "add_key", "request_key", "init_module", "finit_module", "delete_module",
    "kexec_load", "kexec_file_load", "reboot", "swapon", "swapoff", "syslog", "acct",
    "quotactl", "sethostname", "setdomainname", "personality", "setuid", "setgid",
    "setreuid", "setregid", "setresuid", "setresgid", "setgroups", "capset",
    # its own limits (set before any input is read): raising them back; see also prlimit64
    "setrlimit",
    # what outlives the job in the sandbox process that serves batch after batch: System V and
    # POSIX message queues, shared memory and semaphores; the priority, processors, scheduling
    # and I/O class of its parent (every later job would inherit them)
    "shmget", "shmat", "shmctl", "shmdt", "msgget", "msgsnd", "msgrcv", "msgctl",
    "semget", "semop", "semtimedop", "semctl", "mq_open", "mq_unlink", "mq_timedsend",
    "mq_timedreceive", "mq_notify", "mq_getsetattr", "setpriority", "sched_setaffinity",
    "sched_setscheduler", "sched_setattr", "sched_setparam", "ioprio_set",
)  # fmt: skip
_CLONE_THREAD = 0x00010000
#: The exit status when the filter cannot be built: no code runs, and the caller says why.
NO_FILTER_STATUS = 6
#: The exit status when strings hash differently from run to run (PYTHONHASHSEED not 0): a
#: feature's values would then depend on the run, not on its inputs alone.
HASH_SEED_STATUS = 7
#: The exit status when this process could not set its own limits (`apply_limits`): no code
#: runs, and the caller stops the stage, since no feature is to blame.
NO_LIMITS_STATUS = 8


def syscall_filter():
    """The job's seccomp filter, built (not loaded) once in this process. Raises OSError or
    RuntimeError where libseccomp is missing: the caller then refuses to run any code."""
    import pyseccomp as seccomp

    refuse = seccomp.ERRNO(errno.EPERM)
    refused = seccomp.SyscallFilter(seccomp.ALLOW)
    for name in REFUSED_SYSCALLS:
        with contextlib.suppress(ValueError):  # a name this architecture does not have
            seccomp.resolve_syscall(seccomp.system_arch(), name)
            refused.add_rule(refuse, name)
    # clone makes a thread (CLONE_THREAD) or a process; only the thread is allowed. clone3's
    # flags sit in memory the filter cannot read: ENOSYS makes the C library fall back to clone.
    refused.add_rule(refuse, "clone", seccomp.Arg(0, seccomp.MASKED_EQ, _CLONE_THREAD, 0))
    refused.add_rule(seccomp.ERRNO(errno.ENOSYS), "clone3")
    # prlimit64(pid, resource, new, old) both reads and sets a limit; the C library's getrlimit
    # is prlimit64 with no new limit (NULL), which stays allowed
    refused.add_rule(refuse, "prlimit64", seccomp.Arg(2, seccomp.NE, 0))
    return refused


def result_bytes(sizes: list[int]) -> int:
    """The most a job's answer may take: 8 bytes a value and a header (or an error text).
    The caller bounds the whole answer by the sum of these."""
    return sum(8 * n + 1024 for n in sizes) + (1 << 16)


def shape_problem(values: np.ndarray, size: int) -> str | None:
    """Why values are not one number per state, in the words a re-ask shows the model."""
    if values.shape != (size,):
        return f"returned shape {values.shape}, expected ({size},): one value per state"
    return None


def _restricted_import(name, globals=None, locals=None, fromlist=(), level=0):
    """numpy and math only. numpy's C code imports its own submodules through the builtins of
    the calling frame, so numpy.* must pass here; the static check already refused any
    import statement in the feature other than numpy and math."""
    if level or not (name in MODULES or name.startswith("numpy.")):
        raise ImportError(f"import of '{name}' is not allowed")
    return builtins.__import__(name, globals, locals, fromlist, level)


def _values(code: str, refs: list[int], scenes: list, inputs) -> list[np.ndarray]:
    """The code's values on each of its inputs; raises on anything but real numbers. The code
    runs through the guards (algae.features.guards): its `%` and sets rewritten, and numpy
    seen through guarded_numpy() (bound after the imports ran, so that numpy's own imports,
    which pass through the builtins of the calling frame, still get numpy itself)."""
    safe = {n: getattr(builtins, n) for n in BUILTINS if hasattr(builtins, n)}
    safe["__import__"] = _restricted_import
    namespace: dict[str, Any] = {"__builtins__": safe, **helpers()}
    exec(compile(guarded_tree(ast.parse(code)), "<feature>", "exec"), namespace)
    for name, value in list(namespace.items()):
        if value is np:
            namespace[name] = guarded_numpy()
    function = namespace[FUNCTION_NAME]
    out = []
    for ref in refs:
        values = np.asarray(function(inputs[ref], scenes[ref]))
        if values.dtype.kind not in "biuf":  # complex, strings, objects: not a feature value
            raise _Failed(f"returned values of dtype {values.dtype}, expected real numbers")
        problem = shape_problem(values, inputs[ref].shape[0])
        if problem:
            raise _Failed(problem)
        out.append(values.astype(float))
    return out


#: How `input_frames` and `read_input` frame the input: an 8-byte little-endian length, that
#: many bytes of JSON (the manifest and each states array's shape), then every array's float64
#: bytes in order. Raw bytes rather than an npz: numpy reads an npz through zipfile in small
#: pieces, which took a second per 180 MB of trajectory sets on each side of the pipe.
LENGTH_BYTES = 8
#: The largest manifest read (scenes and codes are small; the states come after it).
MANIFEST_BYTES = 64 << 20


#: The buffer asked for on every pipe the values cross: Linux's limit for a user
#: (/proc/sys/fs/pipe-max-size). With the default 64 KiB, 180 MB of trajectory sets took 0.6 s
#: of context switches through a pipe; with 1 MiB, 0.09 s.
PIPE_BYTES = 1 << 20


def widen_pipe(fd: int) -> None:
    """Ask for a PIPE_BYTES buffer on a pipe; where the system refuses (a lower limit, no
    F_SETPIPE_SZ), the pipe keeps its own, only slower."""
    with contextlib.suppress(OSError, AttributeError):
        fcntl.fcntl(fd, fcntl.F_SETPIPE_SZ, PIPE_BYTES)


def input_frames(manifest: dict, arrays: list[np.ndarray]) -> list[memoryview]:
    """The input as buffers to write one after the other (the arrays are not copied)."""
    header = json.dumps({**manifest, "shapes": [list(a.shape) for a in arrays]}).encode()
    data = [np.ascontiguousarray(a, dtype="<f8") for a in arrays]
    return [
        memoryview(len(header).to_bytes(LENGTH_BYTES, "little")),
        memoryview(header),
        *(_bytes_of(a) for a in data),
    ]


def read_input(stream: io.BufferedIOBase) -> tuple[dict, list[np.ndarray]]:
    """The manifest and the states arrays, each read-only, so that a code that writes into
    its input fails with numpy's own error."""
    return _read_body(stream, int.from_bytes(_read_exactly(stream, LENGTH_BYTES), "little"))


def _read_body(stream: io.BufferedIOBase, size: int) -> tuple[dict, list[np.ndarray]]:
    """What follows the manifest's length: the manifest, then every states array."""
    if size > MANIFEST_BYTES:
        raise ValueError(f"a manifest of {size} bytes, more than {MANIFEST_BYTES}")
    manifest = json.loads(_read_exactly(stream, size))
    arrays = []
    for shape in manifest["shapes"]:
        array = np.empty(tuple(int(n) for n in shape), dtype="<f8")
        _fill(stream, _bytes_of(array))
        array.setflags(write=False)
        arrays.append(array)
    return manifest, arrays


def read_batch(stream: io.BufferedIOBase) -> tuple[dict, list[np.ndarray]] | None:
    """The next batch's input (as read_input reads it), or None where the input ends before
    its first byte: the caller has closed it, done with this process."""
    head = stream.read(LENGTH_BYTES)
    if not head:
        return None
    if len(head) < LENGTH_BYTES:
        raise EOFError(f"the input ended after {len(head)} of {LENGTH_BYTES} bytes")
    return _read_body(stream, int.from_bytes(head, "little"))


#: How this process's answer to a batch starts (`answer_prefix`): ANSWER_MARK, a byte of
#: flags (LAST_ANSWER: this process ends after this answer) and the answer's length, 8 bytes
#: little-endian; then the answer, as results_frames writes it. What the process writes when it
#: cannot start (its limits, its filter) is a JSON error, which never starts with the mark.
ANSWER_MARK = b"\x00algae\x00"
LAST_ANSWER = 1
ANSWER_PREFIX_BYTES = len(ANSWER_MARK) + 1 + LENGTH_BYTES


def answer_prefix(size: int, last: bool) -> bytes:
    return ANSWER_MARK + bytes([LAST_ANSWER if last else 0]) + size.to_bytes(LENGTH_BYTES, "little")


def read_answer_prefix(data: bytes | bytearray) -> tuple[int, bool] | None:
    """(the answer's length, whether it is the process's last) from the first
    ANSWER_PREFIX_BYTES of its output; None where they are not an answer's prefix."""
    if len(data) < ANSWER_PREFIX_BYTES or bytes(data[: len(ANSWER_MARK)]) != ANSWER_MARK:
        return None
    flags = data[len(ANSWER_MARK)]
    size = int.from_bytes(data[len(ANSWER_MARK) + 1 : ANSWER_PREFIX_BYTES], "little")
    return size, bool(flags & LAST_ANSWER)


#: How a job answers this process (`job_frames`): an 8-byte header whose first byte says what
#: follows, then every input's values as raw little-endian float64 in order, or the error text.
#: How this process answers the caller (`results_frames`): an 8-byte length, that many bytes of
#: JSON (each job's error or null), then the values of every job without an error, raw, in
#: order. Raw bytes rather than an npz: writing and reading back an npz (zip entries, CRCs,
#: copies) of a job's values on eleven trajectory sets took ~8 ms a job.
JOB_VALUES, JOB_ERROR = 0, 1


def job_frames(values: list[np.ndarray], error: str | None) -> list[memoryview]:
    """A job's answer: its values, or (where error is not None) its error text."""
    kind = JOB_VALUES if error is None else JOB_ERROR
    header = memoryview(kind.to_bytes(1, "little") + bytes(LENGTH_BYTES - 1))
    if error is not None:
        return [header, memoryview(error.encode(errors="replace"))]
    return [header, *(_bytes_of(np.ascontiguousarray(v, dtype="<f8")) for v in values)]


def read_job_frames(data: bytes, sizes: list[int]) -> list[np.ndarray]:
    """The values of a job's answer, one array per input size; raises _Failed with the job's
    error, or when the answer is not what job_frames writes for these sizes (never this
    process's failure)."""
    kind = data[0] if len(data) >= LENGTH_BYTES else None
    if kind == JOB_ERROR:
        raise _Failed(data[LENGTH_BYTES:].decode(errors="replace")[:500])
    wanted = 8 * sum(sizes)
    if kind != JOB_VALUES or len(data) - LENGTH_BYTES != wanted:
        raise _Failed(
            f"the feature's process sent an unreadable result ({len(data)} bytes, expected "
            f"{LENGTH_BYTES + wanted})"
        )
    return _split(np.frombuffer(data, dtype="<f8", offset=LENGTH_BYTES), sizes)


def results_frames(errors: list[str | None], values: list[np.ndarray]) -> list[memoryview]:
    """The answer to the caller: each job's error (None: it has values), then the values."""
    header = json.dumps({"errors": errors}).encode()
    return [
        memoryview(len(header).to_bytes(LENGTH_BYTES, "little")),
        memoryview(header),
        *(_bytes_of(np.ascontiguousarray(v, dtype="<f8")) for v in values),
    ]


def read_results_frames(data: bytes, sizes: list[list[int]]) -> list[list[np.ndarray] | str]:
    """Each job's values (one array per input size) or its error text, from what
    results_frames wrote; raises ValueError when the data is not that for these sizes. The
    values are a copy of their own, aligned and writable."""
    if len(data) < LENGTH_BYTES:
        raise ValueError(f"{len(data)} bytes, less than a header")
    size = int.from_bytes(data[:LENGTH_BYTES], "little")
    if size > len(data) - LENGTH_BYTES:
        raise ValueError(f"a header of {size} bytes in {len(data)}")
    header = json.loads(data[LENGTH_BYTES : LENGTH_BYTES + size])
    errors = header.get("errors") if isinstance(header, dict) else None
    if not isinstance(errors, list) or len(errors) != len(sizes):
        raise ValueError("the error list does not match the jobs")
    counts = [n for job_sizes, e in zip(sizes, errors, strict=True) if e is None for n in job_sizes]
    start = LENGTH_BYTES + size
    if len(data) - start != 8 * sum(counts):
        raise ValueError(f"{len(data) - start} bytes of values, expected {8 * sum(counts)}")
    flat = np.frombuffer(data, dtype="<f8", offset=start).astype(float) if counts else np.zeros(0)
    values = iter(_split(flat, counts))
    return [
        str(error) if error is not None else [next(values) for _ in job_sizes]
        for job_sizes, error in zip(sizes, errors, strict=True)
    ]


def _split(flat: np.ndarray, sizes: list[int]) -> list[np.ndarray]:
    ends = np.cumsum(sizes, dtype=int)
    return [flat[end - n : end] for n, end in zip(sizes, ends, strict=True)]


def _bytes_of(array: np.ndarray) -> memoryview:
    """The bytes of a C-contiguous array, as a flat view (empty arrays too)."""
    return array.reshape(-1).view(np.uint8).data


def _read_exactly(stream: io.BufferedIOBase, size: int) -> bytes:
    """The next `size` bytes of the stream; an input that ends before them is an error."""
    buffer = bytearray(size)
    _fill(stream, memoryview(buffer))
    return bytes(buffer)


def _fill(stream: io.BufferedIOBase, view: memoryview) -> None:
    """Read into `view` until it is full (a pipe hands over at most its buffer per read)."""
    filled = 0
    while filled < len(view):
        read = stream.readinto(view[filled:])
        if not read:
            raise EOFError(f"the input ended after {filled} of {len(view)} bytes")
        filled += read


def _job_process(
    code: str, refs: list[int], scenes: list, inputs, refused, pipe: int, parent: int
) -> None:
    """In the forked process: run the job, write its values or its error to `pipe`, exit."""
    status = 0
    try:
        _prctl(_PR_SET_PDEATHSIG, signal.SIGKILL)  # dies with the sandbox, in any isolation
        if os.getppid() != parent:  # the sandbox died before the line above took effect
            os._exit(5)
        null = os.open(os.devnull, os.O_RDWR)
        for fd in (0, 1, 2):
            os.dup2(null, fd)
        os.close(null)
        resource.setrlimit(resource.RLIMIT_CPU, (_JOB_CPU_SECONDS, _JOB_CPU_SECONDS + 1))
        _job_allocation()
        refused.load()  # from here on: no files, sockets, processes or signals
        try:
            frames = job_frames(_values(code, refs, scenes, inputs), None)
        except _Failed as exc:
            frames = job_frames([], str(exc)[:500])
        except BaseException as exc:  # everything, SystemExit from the code included
            frames = job_frames([], exception_text(exc))
        for frame in frames:
            view = frame
            while view:
                view = view[os.write(pipe, view) :]
    except BaseException:
        status = 4
    os._exit(status)


#: How much of an exception's own message a job reports.
MESSAGE_CHARACTERS = 300


def exception_text(exc: BaseException) -> str:
    """What a job reports of an exception the code raised: its type, and its message redacted
    and capped (algae.text). The code chooses the message: a KeyError on a module or a
    function quotes its path or address, one on long text quotes the text. (The caller makes
    it printable: escaping looks up a codec, which the job's filter would refuse to load.)"""
    message = str(exc)[: 4 * MESSAGE_CHARACTERS]
    text = f"{type(exc).__name__}: {message}" if message else type(exc).__name__
    return capped(redacted(text), MESSAGE_CHARACTERS)


def _run_job(
    code: str, refs: list[int], scenes: list, inputs, seconds_per_input: float, refused
) -> list[np.ndarray]:
    """The job's values from its own process; raises with the reason when it failed, or when
    it took more CPU than `seconds_per_input` per input (every later evaluation of the feature,
    in each test scene and refinement generation, would pay it again). Whatever the job left
    running is killed and reaped before this returns."""
    sizes = [inputs[ref].shape[0] for ref in refs]
    parent = os.getpid()
    read_end, write_end = os.pipe()
    widen_pipe(read_end)
    pid = os.fork()
    if pid == 0:
        os.close(read_end)
        _job_process(code, refs, scenes, inputs, refused, write_end, parent)
    os.close(write_end)
    try:
        data, status, cpu = _collect(read_end, pid, result_bytes(sizes))
    finally:
        os.close(read_end)
        _reap_descendants()
    if data is None:
        raise _Failed(
            f"the feature wrote more than the {result_bytes(sizes)} bytes its values take"
        )
    if os.WIFSIGNALED(status):
        cpu = _JOB_CPU_SECONDS
        raise _Failed(f"the feature's process {killed_reason(os.WTERMSIG(status), cpu)}")
    if not data:
        raise _Failed("the feature's process ended without a result")
    values = read_job_frames(data, sizes)
    budget = seconds_per_input * len(refs)
    if cpu > budget:
        raise _Failed(
            f"the feature took {cpu:.2f} s of CPU for {len(refs)} input(s) of "
            f"{sum(sizes)} states, over its budget of {seconds_per_input:g} s per input "
            "(sandbox.feature_seconds)"
        )
    return values


#: After a job has ended, how long its pipe is read at most (only something the job left
#: behind, and could not be killed, could keep writing).
_DRAIN_SECONDS = 1.0


def _collect(pipe: int, pid: int, limit: int) -> tuple[bytes | None, int, float]:
    """What the job writes to `pipe` (None past `limit` bytes), its wait status and the CPU
    seconds it used. Once the job has ended, everything it left behind is killed, so that the
    pipe drains to its end."""
    chunks, size, status, ended, cpu = [], 0, None, 0.0, 0.0
    while size <= limit:
        if status is None:
            done, waited, usage = os.wait4(pid, os.WNOHANG)
            if done:
                status, ended = waited, time.monotonic()
                cpu = usage.ru_utime + usage.ru_stime
                _reap_descendants()
        ready, _, _ = select.select([pipe], [], [], 0.05)
        if ready:
            chunk = os.read(pipe, 1 << 20)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
        elif status is not None:
            break
        if status is not None and time.monotonic() - ended > _DRAIN_SECONDS:
            break
    if status is None:
        if size > limit:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        _, status, usage = os.wait4(pid, 0)
        cpu = usage.ru_utime + usage.ru_stime
    return (None if size > limit else b"".join(chunks)), status, cpu


def _reap_descendants() -> None:
    """Kill and reap every process still below this one. In bubblewrap's PID namespace this
    process is PID 2, the only one besides bubblewrap's own init that is not a job's: kill(-1)
    reaches the whole tree at once (a fork racing it is aborted). Elsewhere, as the subreaper
    of all a job forked, it kills its children level by level."""
    if _OWN_PID_NAMESPACE:
        while True:
            try:
                os.kill(-1, signal.SIGKILL)
            except ProcessLookupError:
                return
            _reap_children()
    while children := _children():
        for child in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(child, signal.SIGKILL)
        _reap_children()


def _reap_children() -> None:
    with contextlib.suppress(ChildProcessError):
        while True:
            os.waitpid(-1, 0)


def _children() -> list[int]:
    """This process's children, from /proc (task 'children' lists, else every stat's ppid)."""
    me, found = os.getpid(), set()
    try:
        for task in os.listdir("/proc/self/task"):
            with open(f"/proc/self/task/{task}/children") as listing:
                found |= {int(pid) for pid in listing.read().split()}
        return sorted(found)
    except OSError:
        pass
    for entry in filter(str.isdigit, os.listdir("/proc")):
        with (
            contextlib.suppress(OSError, IndexError, ValueError),
            open(f"/proc/{entry}/stat") as stat,
        ):
            if int(stat.read().rsplit(")", 1)[1].split()[1]) == me:
                found.add(int(entry))
    return sorted(found)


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


def _prctl(option: int, value: int) -> None:
    """Linux's prctl, where there is one (elsewhere the sandbox is weaker, not broken)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(option, value, 0, 0, 0)


def main() -> int:
    # A job that gets beyond the checks must not read or write this process's memory
    # (/proc/<pid>/mem, ptrace: refused for a process that is not dumpable), and what it
    # forks is re-parented to this process, which kills it after the job.
    _prctl(_PR_SET_DUMPABLE, 0)
    _prctl(_PR_SET_CHILD_SUBREAPER, 1)
    try:
        apply_limits(sys.argv[1:])
    except (ValueError, OSError) as exc:
        sys.stdout.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:500]}))
        return NO_LIMITS_STATUS
    if sys.flags.hash_randomization:
        sys.stdout.write(json.dumps({"error": "string hashing is randomised (PYTHONHASHSEED)"}))
        return HASH_SEED_STATUS
    try:
        refused = syscall_filter()
    except (ImportError, OSError, RuntimeError) as exc:
        sys.stdout.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:500]}))
        return NO_FILTER_STATUS
    stdin = sys.stdin.buffer  # a BufferedReader, though typed as any binary stream
    started_size = _address_space()
    while True:
        try:
            if not isinstance(stdin, io.BufferedIOBase):
                raise TypeError(f"stdin is a {type(stdin).__name__}, not a buffered binary stream")
            batch = read_batch(stdin)
            if batch is None:  # the caller is done with this process
                return 0
            manifest, inputs = batch
            scenes, jobs = manifest["scenes"], manifest["jobs"]
            seconds_per_input = float(manifest["feature_seconds"])
        except BaseException as exc:
            sys.stdout.write(json.dumps({"error": f"{type(exc).__name__}: {exc}"[:500]}))
            return 3
        values: list[np.ndarray] = []
        errors: list[str | None] = []
        for code, refs in jobs:
            try:
                values += _run_job(code, refs, scenes, inputs, seconds_per_input, refused)
                errors.append(None)
            except _Failed as exc:
                errors.append(str(exc))
        del batch, manifest, inputs, scenes, jobs
        frames = results_frames(errors, values)
        last = _retiring(started_size)
        sys.stdout.buffer.write(answer_prefix(sum(frame.nbytes for frame in frames), last))
        for frame in frames:
            sys.stdout.buffer.write(frame)
        sys.stdout.buffer.flush()
        del frames, values
        if last:
            return 0


#: How this process grows at most, in address space, before it retires (`_retiring`): what
#: a job may allocate is the memory limit less what it inherits, which is to stay what a
#: fresh process would hand it.
RETIRE_GROWTH_BYTES = 32 << 20


def _retiring(started_size: int) -> bool:
    """Whether this process ends after the answer it is about to give: once its own work has
    spent half its CPU-time limit (a job's limit: apply_limits), or it has grown by
    RETIRE_GROWTH_BYTES since its first batch. The caller then starts a fresh one for the
    next batch."""
    usage = resource.getrusage(resource.RUSAGE_SELF)
    limit = resource.getrlimit(resource.RLIMIT_CPU)[0]
    spent = usage.ru_utime + usage.ru_stime
    tired = limit != resource.RLIM_INFINITY and spent > limit / 2
    return tired or _address_space() > started_size + RETIRE_GROWTH_BYTES


def _address_space() -> int:
    """This process's address space in bytes (/proc/self/statm; 0 where it cannot be read)."""
    try:
        with open("/proc/self/statm") as statm:
            return int(statm.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


if __name__ == "__main__":
    sys.exit(main())

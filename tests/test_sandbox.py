import os
import re
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from algae._sandbox_child import NO_LIMITS_STATUS
from algae.errors import AlgaeError
from algae.features.codecheck import check_feature_code
from algae.sandbox import CodeRejected, SandboxLimits, _command, run_feature_code, stop_servers
from tests.feature_source import body

GOOD = """import numpy as np

def feature(states, scene):
    t = np.array([o["position"] for o in scene["objects"] if o["type"] == "stove"], dtype=float)
    d = np.linalg.norm(states[:, None, :] - t[None], axis=-1).min(axis=1)
    return np.maximum(0.0, 1.5 - d)
"""
SCENE = {"objects": [{"type": "stove", "color": "red", "position": [2.0, 2.0]}]}
STATES = np.array([[2.0, 2.0], [2.0, 3.0], [0.0, 2.0]])
FAST = SandboxLimits(cpu_seconds=2, wall_seconds=20, memory_bytes=1 << 30)
needs_bwrap = pytest.mark.skipif(shutil.which("bwrap") is None, reason="bubblewrap not installed")


@pytest.fixture(autouse=True)
def fresh_servers():
    """Each test starts its own sandbox processes: some count them, or change how one starts."""
    stop_servers()
    yield
    stop_servers()


def beyond(line: str) -> str:
    """A code that got past the static checks and the guards too (algae.features.guards): it
    reaches numpy itself through a guarded function's globals, and calls it `numpy`."""
    past = "numpy = np.sum.__globals__['np']  # numpy itself\n    "
    return body(past + line.replace("np.", "numpy."))


@pytest.mark.parametrize(
    ("source", "reason"),
    [
        ("import os\n" + body("return states[:, 0]"), "import of 'os'"),
        ("import subprocess\n" + body("return states[:, 0]"), "import of 'subprocess'"),
        ("from numpy import save\n" + body("return states[:, 0]"), "from ... import"),
        (body("return np.f2py.os.system('true')"), "'np.f2py"),
        (body("return np.ctypeslib.ctypes"), "'np.ctypeslib"),
        (body("np.save('x.npy', states)"), "'np.save' is not on the allowlist"),
        (body("return np.load('x.npy')"), "'np.load' is not on the allowlist"),
        (body("return open('/etc/passwd').read()"), "call of 'open'"),
        (body("return eval('1')"), "call of 'eval'"),
        (body("return exec('1')"), "call of 'exec'"),
        (body("return compile('1', 'f', 'eval')"), "call of 'compile'"),
        (body("return globals()"), "call of 'globals'"),
        (body("return getattr(np, 'save')"), "call of 'getattr'"),
        (body("return states.__class__"), "attribute '__class__'"),
        (body("return __builtins__"), "name '__builtins__'"),
        (body("return states.tofile('x')"), "'.tofile' is not on the allowlist"),
        (body("return '{0.__class__}'.format(states)"), "'.format' is not on the allowlist"),
        (body("f = np.sqrt\n    return f(states[:, 0])"), "call of 'f'"),
        (body("return [np.sqrt][0](states[:, 0])"), "only named functions and methods"),
        (body("return list(map(open, ['/etc/passwd']))"), "name 'open' is not defined"),
        (
            body("match states:\n        case int(__reduce_ex__=r):\n            return r"),
            "'Match'",
        ),
        (body("return (y := states[:, 0])"), "'NamedExpr'"),
        (body("np.pi = 4.0\n    return states[:, 0]"), "assigning to the attribute '.pi'"),
        (body("np.sum = np.max\n    return states[:, 0]"), "assigning to the attribute '.sum'"),
        (body("return [x for x in ().__class__.__base__.__subclasses__()]"), "__class__"),
        (GOOD + "\ndef helper(states, scene):\n    return 0\n", "exactly one function, found 2"),
        ("def feature(s):\n    return s\n", "signature must be feature(states, scene)"),
        ("x = 1\n" + body("return states[:, 0]"), "only imports and one function"),
        # numpy's namespace as the builtins would make every numpy function a bare name
        ("import numpy as __builtins__\n" + body("return states[:, 0]"), "as __builtins__"),
        # an object array over raw memory reaches any Python object (and exec)
        (body("return np.ndarray((1,), 'O', states)"), "'np.ndarray' is not on the allowlist"),
        (body("return list(map(np.ndarray, [(1,)]))"), "'np.ndarray' is not on the allowlist"),
        # a comprehension's target does not exist after it
        (body("[memmap for memmap in ()]\n    return memmap"), "name 'memmap' is not defined"),
        (body("x = [s for s in ()]\n    return s"), "name 's' is not defined"),
        ("def feature(states, scene, *, f=map):\n    return states\n", "signature must be"),
        ("def feature(states, scene=None):\n    return states\n", "signature must be"),
        ("def feature(x=1, /, states=None, scene=None):\n    return x\n", "signature must be"),
        (body("return " + "-" * 5000 + "states[:, 0]"), "cannot be parsed"),
        (body("return states[:, 0]" + " + 0" * 6000), "more than 20000"),
        (body("return states[:, 0]\x00"), "null bytes"),
        # rebinding a builtin's name would make a call of that name call anything
        (body("isinstance = {}.get\n    return states[:, 0]"), "'isinstance' names a builtin"),
        (body("[0 for sorted in [{}.get]]\n    return states[:, 0]"), "'sorted' names a builtin"),
        (body("np = {}\n    return states[:, 0]"), "'np' names a builtin or a module"),
    ],
)
def test_static_checks_refuse(source, reason):
    problems = " | ".join(str(p) for p in check_feature_code(source))
    assert reason in problems
    with pytest.raises(CodeRejected):
        run_feature_code(source, [(STATES, SCENE)], FAST)


def test_static_checks_accept_plain_numpy():
    assert check_feature_code(GOOD) == []


@needs_bwrap
def test_good_code_runs_in_bubblewrap():
    (values,) = run_feature_code(GOOD, [(STATES, SCENE)], FAST)
    np.testing.assert_allclose(values, [1.5, 0.5, 0.0])


@pytest.mark.parametrize(
    ("line", "reason"),
    [
        ("x = 0\n    while True:\n        x = x + 1\n    return states[:, 0]", "CPU-time limit"),
        ("a = np.ones((60000, 60000))\n    return states[:, 0]", "MemoryError"),
        ("return states", "expected (3,): one value per state"),
        ("return states[:, 0] * np.nan", "not finite"),
        ("return scene['nothing']", "KeyError"),
        ("return states[:2, 0]", "expected (3,)"),
        ("return states[:, 0] + 1j", "dtype complex128, expected real numbers"),
        ("return [None for x in states[:, 0]]", "expected real numbers"),
    ],
)
def test_runtime_failures_are_rejected_with_the_reason(line, reason):
    with pytest.raises(CodeRejected, match=re.escape(reason)):
        run_feature_code(body(line), [(STATES, SCENE)], FAST)


def test_wall_time_limit():
    limits = SandboxLimits(cpu_seconds=30, wall_seconds=1.0, memory_bytes=1 << 30)
    slow = body("x = 0\n    for i in range(10**9):\n        x = x + 1\n    return states[:, 0]")
    with pytest.raises(CodeRejected, match="wall-time limit of 1 s"):
        run_feature_code(slow, [(STATES, SCENE)], limits)


PROBE = """
import os, socket, sys
results = []
try:
    open("{path}", "w").write("x")
    results.append("wrote")
except OSError:
    results.append("no-write")
try:
    socket.create_connection(("127.0.0.1", {port}), timeout=2)
    results.append("connected")
except OSError:
    results.append("no-network")
results.append("secret" if "ALGAE_TEST_SECRET" in os.environ else "no-secret")
results.append("sees-project" if os.path.exists("{project}") else "no-project")
results.append(os.getcwd())
results.append(",".join(sorted(os.listdir("."))) or "empty")
print(" ".join(results))
"""


@needs_bwrap
def test_bubblewrap_gives_no_files_no_network_no_secrets(tmp_path, monkeypatch):
    """The isolation itself, probed with plain Python under the sandbox's own command line."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    port = server.getsockname()[1]
    target = tmp_path / "escaped.txt"
    monkeypatch.setenv("ALGAE_TEST_SECRET", "1")
    command = _command(SandboxLimits(isolation="bwrap"))
    python_at = command.index(sys.executable)
    project = Path(__file__).resolve().parents[1] / "params.yaml"
    code = PROBE.format(path=target, port=port, project=project)
    probe = [*command[:python_at], sys.executable, "-c", code]
    done = subprocess.run(
        probe,
        capture_output=True,
        text=True,
        timeout=30,
        env={"ALGAE_TEST_SECRET": "1", "PATH": "/usr/bin"},
    )
    server.close()
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == [
        "no-write",
        "no-network",
        "no-secret",
        "no-project",
        "/tmp/feature",
        "empty",
    ]
    assert not target.exists()


def test_missing_bubblewrap_is_said_loudly(monkeypatch):
    monkeypatch.setattr(shutil, "which", lambda name: None)
    with pytest.raises(
        AlgaeError, match=r"bubblewrap \(bwrap\) is not installed.*sandbox.isolation: process"
    ):
        run_feature_code(GOOD, [(STATES, SCENE)], FAST)


def test_unknown_isolation_is_an_error():
    with pytest.raises(AlgaeError, match=r"sandbox\.isolation is 'none'"):
        run_feature_code(GOOD, [(STATES, SCENE)], SandboxLimits(isolation="none"))


def test_several_codes_in_one_process_fail_only_on_their_own():
    from algae.sandbox import run_feature_jobs

    crash = body("return scene['nothing']")
    loop = body("x = 0\n    while True:\n        x = x + 1\n    return states[:, 0]")
    static = "import os\n" + body("return states[:, 0]")
    good, failing, forbidden = run_feature_jobs(
        [(GOOD, [(STATES, SCENE)]), (crash, [(STATES, SCENE)]), (static, [(STATES, SCENE)])], FAST
    )
    np.testing.assert_allclose(good[0], [1.5, 0.5, 0.0])
    assert isinstance(failing, CodeRejected) and "KeyError" in str(failing)
    assert isinstance(forbidden, CodeRejected) and "import of 'os'" in str(forbidden)
    # a limit kills the whole process: each job is rerun alone, so the blame lands right
    good, runaway = run_feature_jobs([(GOOD, [(STATES, SCENE)]), (loop, [(STATES, SCENE)])], FAST)
    np.testing.assert_allclose(good[0], [1.5, 0.5, 0.0])
    assert isinstance(runaway, CodeRejected) and "CPU-time limit" in str(runaway)


def test_a_shared_states_array_keeps_each_scene():
    """One states array under two scenes is two inputs: each code sees its own scene."""
    from algae.sandbox import run_feature_jobs

    elsewhere = {"objects": [{"type": "stove", "color": "red", "position": [0.0, 2.0]}]}
    (values,) = run_feature_jobs([(GOOD, [(STATES, SCENE), (STATES, elsewhere)])], FAST)
    np.testing.assert_allclose(values[0], [1.5, 0.5, 0.0])
    np.testing.assert_allclose(values[1], [0.0, 0.0, 1.5])


def test_a_feature_cannot_change_the_states_the_next_feature_sees():
    from algae.sandbox import run_feature_jobs

    writer = body("states[:, 0] = 99.0\n    return states[:, 0]")
    reader = body("return states[:, 0]")
    written, read = run_feature_jobs(
        [(writer, [(STATES, SCENE)]), (reader, [(STATES, SCENE)])], FAST
    )
    assert isinstance(written, CodeRejected) and "read-only" in str(written)
    np.testing.assert_allclose(read[0], STATES[:, 0])


def test_a_feature_cannot_change_the_scene_the_next_feature_sees():
    from algae.sandbox import run_feature_jobs

    mover = body("scene['objects'][0]['position'][0] = 100.0\n    return states[:, 0]")
    _, honest = run_feature_jobs([(mover, [(STATES, SCENE)]), (GOOD, [(STATES, SCENE)])], FAST)
    np.testing.assert_allclose(honest[0], [1.5, 0.5, 0.0])


#: Codes that do what the static checks exist to refuse: they reach the operating system
#: through numpy (np.lib._utils_impl.os), or change numpy's global state. Run through _run_in_child,
#: which skips the static checks, they stand for a code that found a way past them.
#: Left behind by a job, it waits for the next job's process (a child of the same parent)
#: and kills it.
_SIBLING_KILLER = """os = np.lib._utils_impl.os
    boss, me = os.getppid(), os.getpid()
    if os.fork() == 0:
        os.closerange(0, 1024)
        for _ in range(100000):
            for p in os.listdir('/proc'):
                if p.isdigit() and int(p) not in (boss, me, os.getpid(), 1):
                    try:
                        fd = os.open('/proc/' + p + '/stat', 0)
                        parent = int(os.read(fd, 4096).split()[3])
                        os.close(fd)
                        if parent == boss:
                            os.kill(int(p), 9)
                            os._exit(0)
                    except OSError:
                        pass
        os._exit(0)
    return states[:, 0]"""

#: The job's pipe, found among its descriptors (the sandbox's builtins have no OSError).
_PIPES = """os = np.lib._utils_impl.os
    links = ['/proc/self/fd/' + fd for fd in os.listdir('/proc/self/fd')]
    pipes = [int(p.rsplit('/', 1)[1]) for p in links
             if os.path.islink(p) and os.readlink(p).startswith('pipe:')]"""

#: Left behind, it writes a byte now and then into the job's pipe.
_TRICKLER = (
    _PIPES
    + """
    if os.fork() == 0:
        for _ in range(2000):
            for fd in pipes:
                os.write(fd, b'x')
            for i in range(200000):
                i = i + 1
        os._exit(0)
    return states[:, 0]"""
)

#: Chains of processes that each fork and exit, so that a level-by-level kill never catches up.
_FORK_CHAINS = """os = np.lib._utils_impl.os
    for chain in range(50):
        if os.fork() == 0:
            for _ in range(10 ** 6):
                if os.fork() != 0:
                    os._exit(0)
    return states[:, 0]"""

BEYOND_THE_CHECKS = {
    "leaves a process that kills the next job": _SIBLING_KILLER,
    "leaves a process that trickles into its pipe": _TRICKLER,
    "leaves chains of forking processes": _FORK_CHAINS,
    "answers with a broken archive": _PIPES
    + "\n    for fd in pipes:\n        os.write(fd, b'PK\\x03\\x04garbage')\n    os._exit(0)",
    "forges a result on stdout": "os = np.lib._utils_impl.os\n"
    "    os.write(1, b'PK forged')\n    os._exit(0)",
    "changes numpy's state": "np.seterr(all='raise')\n    return states[:, 0]",
    "floods stdout": "for i in range(64):\n"
    "        np.lib._utils_impl.os.write(1, b'x' * (1 << 20))\n"
    "    return states[:, 0]",
    "crashes": "np._core._internal.ctypes.string_at(0)\n    return states[:, 0]",
}


@needs_bwrap
def test_a_code_cannot_open_the_memory_of_the_process_that_runs_the_batch():
    from algae.sandbox import _run_in_child

    peek = beyond(
        "os = np.lib._utils_impl.os\n"
        "    os.open('/proc/{}/mem'.format(os.getppid()), os.O_RDONLY)\n"
        "    return states[:, 0]"
    )
    (refused,) = _run_in_child([(peek, [(STATES, SCENE)])], FAST)
    assert isinstance(refused, CodeRejected) and "PermissionError" in str(refused)


@needs_bwrap
@pytest.mark.parametrize("attack", sorted(BEYOND_THE_CHECKS))
def test_each_code_runs_in_its_own_process(attack):
    """A code that got past the checks changes nothing for the next code in the batch."""
    from algae.sandbox import _run_in_child

    # invalid only where np.where discards it: fine unless numpy was told to raise; the loop
    # gives a process left behind time to find this one
    victim = body(
        "for i in range(300000):\n        i = i + 1\n"
        "    return np.where(states[:, 1] >= 0, states[:, 0], np.sqrt(-1 - states[:, 1]))"
    )
    attacker = beyond(BEYOND_THE_CHECKS[attack])
    _, honest = _run_in_child([(attacker, [(STATES, SCENE)]), (victim, [(STATES, SCENE)])], FAST)
    np.testing.assert_allclose(honest[0], STATES[:, 0])


@needs_bwrap
def test_a_crash_or_a_missing_result_is_named():
    from algae.sandbox import _run_in_child

    crash = beyond(BEYOND_THE_CHECKS["crashes"])
    silent = beyond("np.lib._utils_impl.os._exit(0)")
    crashed, ended = _run_in_child([(crash, [(STATES, SCENE)]), (silent, [(STATES, SCENE)])], FAST)
    assert "killed by SIGSEGV" in str(crashed)
    assert "ended without a result" in str(ended)


def test_a_child_that_writes_too_much_is_stopped():
    from algae.sandbox import _ask, _Server

    flood = [sys.executable, "-c", "import sys\nwhile True: sys.stdout.write('x' * 65536)"]
    with pytest.raises(CodeRejected, match="wrote more than the 1000 bytes"):
        _ask(_Server.start(flood), [], FAST, 1000)
    noisy = "import sys\nfor i in range(400): sys.stderr.write('y' * 65536)\nprint('done')"
    done = _ask(_Server.start([sys.executable, "-c", noisy]), [], FAST, 1000)
    assert done.stdout == b"done\n" and len(done.stderr) <= 1 << 16


def test_one_sandbox_process_answers_batch_after_batch_until_it_retires(monkeypatch):
    """A stage's batches reuse one process per thread and limits: its start (an interpreter,
    numpy) is paid once. It answers each batch as a fresh one would, a failed job included,
    and after an answer that says it is its last, the next batch starts another."""
    import algae._sandbox_child as child_side
    from algae.sandbox import _server_for

    started = []
    real_popen = subprocess.Popen

    def recording_popen(args, *rest, **kwargs):
        process = real_popen(args, *rest, **kwargs)
        if "algae._sandbox_child" in args:  # not the library lookups of the filter (ldconfig)
            started.append(process.pid)
        return process

    monkeypatch.setattr(subprocess, "Popen", recording_popen)
    limits = SandboxLimits(
        cpu_seconds=5, wall_seconds=20, memory_bytes=1 << 30, isolation="process"
    )
    first = run_feature_code(GOOD, [(STATES, SCENE)], limits)
    with pytest.raises(CodeRejected, match="ZeroDivisionError"):
        run_feature_code(body("return states[:, 0] / 0 + 1 // 0"), [(STATES, SCENE)], limits)
    again = run_feature_code(GOOD, [(STATES, SCENE)], limits)
    np.testing.assert_array_equal(first[0], again[0])
    assert len(started) == 1 and _server_for(limits).alive
    # an answer marked as the last: the process ends, and the next batch finds a new one
    prefix = child_side.answer_prefix(10, True)
    assert child_side.read_answer_prefix(prefix) == (10, True)
    assert child_side.read_answer_prefix(b'{"error": "no limits"}') is None
    server = _server_for(limits)
    server.stop()
    assert not server.alive
    run_feature_code(GOOD, [(STATES, SCENE)], limits)
    assert len(started) == 2


def test_a_last_answer_is_read_and_its_process_stopped():
    """A server that says an answer is its last (it grew, or used half its CPU) is stopped as
    soon as the answer is in, and what it said is the batch's answer."""
    from algae._sandbox_child import RETIRE_GROWTH_BYTES, _address_space, _retiring
    from algae.sandbox import _ask, _Server

    script = (
        "import sys, time, numpy as np\n"
        "from algae._sandbox_child import answer_prefix, results_frames\n"
        "frames = results_frames([None], [np.arange(3.0)])\n"
        "sys.stdout.buffer.write(answer_prefix(sum(f.nbytes for f in frames), True))\n"
        "for f in frames: sys.stdout.buffer.write(f)\n"
        "sys.stdout.buffer.flush()\n"
        "time.sleep(60)\n"
    )
    server = _Server.start([sys.executable, "-c", script])
    done = _ask(server, [], FAST, 1000)
    assert done.returncode == 0 and not server.alive
    from algae.sandbox import _read_results

    (values,) = _read_results(done, [[3]], FAST)
    np.testing.assert_array_equal(values[0], np.arange(3.0))
    now = _address_space()
    assert not _retiring(now) and _retiring(now - RETIRE_GROWTH_BYTES - (1 << 20))


def test_a_job_reuses_its_freed_memory_for_its_next_arrays():
    """The sandbox process maps every large allocation of its own (its heap must not grow
    with the batches); a job process takes its arrays from the heap instead, so that the
    temporaries of a code, each the size of a trajectory set, are not faulted in anew one
    after another. Measured in a fresh interpreter each, as the sandbox process is one."""
    script = (
        "import resource, sys, numpy as np\n"
        "from algae._sandbox_child import _fixed_allocation, _job_allocation\n"
        "_fixed_allocation()\n"
        "if sys.argv[1] == 'job':\n"
        "    _job_allocation()\n"
        "before = resource.getrusage(resource.RUSAGE_SELF).ru_minflt\n"
        "for _ in range(5):\n"
        "    np.ones((21000, 97)).sum()\n"
        "print(resource.getrusage(resource.RUSAGE_SELF).ru_minflt - before)\n"
    )

    def faults_of_five_arrays(kind: str) -> int:
        done = subprocess.run(
            [sys.executable, "-c", script, kind], capture_output=True, text=True, check=True
        )
        return int(done.stdout)

    # about one array's pages against five arrays' (fewer of either with huge pages)
    assert 2 * faults_of_five_arrays("job") < faults_of_five_arrays("server")


def test_a_forked_workers_copy_of_a_server_is_neither_used_nor_stopped_there():
    """The local pool forks a stage's process: a worker starts servers of its own, and leaves
    its parent's alone (stopping a copy would kill the parent's process group)."""
    from algae.sandbox import _server_for

    limits = SandboxLimits(
        cpu_seconds=5, wall_seconds=20, memory_bytes=1 << 30, isolation="process"
    )
    run_feature_code(GOOD, [(STATES, SCENE)], limits)
    parents = _server_for(limits)
    pid = os.fork()
    if pid == 0:
        status = 1
        try:
            mine = _server_for(limits)
            run_feature_code(GOOD, [(STATES, SCENE)], limits)
            parents.stop()  # a copy: not this process's to stop
            status = 0 if mine is not parents and mine.child.pid != parents.child.pid else 2
            stop_servers()
        finally:
            os._exit(status)
    _, status = os.waitpid(pid, 0)
    assert os.waitstatus_to_exitcode(status) == 0
    assert parents.alive and _server_for(limits) is parents


def test_unreadable_sandbox_output_is_a_rejection():
    from algae._sandbox_child import results_frames
    from algae.sandbox import _read_results

    good = b"".join(results_frames([None], [np.ones(3)]))
    for garbage in (b"not a frame", good[:-8], good + bytes(8), b"\x01" + good[1:]):
        done = subprocess.CompletedProcess([], 0, garbage, b"")
        with pytest.raises(CodeRejected, match="output was unreadable"):
            _read_results(done, [[3]], FAST)
    with pytest.raises(CodeRejected, match="output was unreadable"):  # answers for 2 jobs of 1
        _read_results(subprocess.CompletedProcess([], 0, good, b""), [[3], [3]], FAST)


def test_the_answers_read_back_as_they_were_written():
    """Each job's values (one array per input) or its error, in the jobs' order; the caller's
    arrays are its own (writable, aligned) whatever the error texts' lengths."""
    from algae._sandbox_child import read_results_frames, results_frames

    sizes = [[2, 3], [4], [1]]
    values = [np.array([1.0, 2.0]), np.arange(3.0), np.array([-0.5])]
    data = b"".join(results_frames([None, "the feature failed: é", None], values))
    first, failed, last = read_results_frames(data, sizes)
    assert [a.tolist() for a in first] == [[1.0, 2.0], [0.0, 1.0, 2.0]]
    assert failed == "the feature failed: é" and last[0].tolist() == [-0.5]
    assert first[0].flags.writeable and first[0].flags.aligned
    assert read_results_frames(b"".join(results_frames(["x"], [])), [[5]]) == ["x"]


def test_a_job_answer_that_is_not_its_values_is_the_jobs_failure():
    from algae._sandbox_child import _Failed, job_frames, read_job_frames

    answer = b"".join(job_frames([np.array([1.0, 2.0]), np.array([3.0])], None))
    assert [a.tolist() for a in read_job_frames(answer, [2, 1])] == [[1.0, 2.0], [3.0]]
    with pytest.raises(_Failed, match="unreadable result"):
        read_job_frames(answer, [2, 2])  # fewer values than the inputs' states
    with pytest.raises(_Failed, match="unreadable result"):
        read_job_frames(b"\x07" + answer[1:], [2, 1])  # neither values nor an error
    with pytest.raises(_Failed, match="ZeroDivisionError: no"):
        read_job_frames(b"".join(job_frames([], "ZeroDivisionError: no")), [2, 1])


def test_a_job_with_many_inputs_fits_its_answer():
    many = [(np.full((3, 2), float(i)), SCENE) for i in range(300)]
    values = run_feature_code(body("return states[:, 0]"), many, FAST)
    assert len(values) == 300 and values[299].tolist() == [299.0] * 3


def test_returning_the_states_is_named_as_a_shape_even_for_a_big_set():
    states = np.zeros((20000, 3))
    with pytest.raises(CodeRejected, match=re.escape("returned shape (20000, 3), expected")):
        run_feature_code(body("return states"), [(states, SCENE)], FAST)


def _in_group(group: int) -> list[str]:
    """Live processes of a process group (stat's fifth field), zombies left out."""
    found = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == group and fields[0] != "Z":
            found.append(pid)
    return found


def test_a_wall_time_stop_leaves_no_process_behind_even_without_bubblewrap(monkeypatch):
    started = []
    real_popen = subprocess.Popen

    def recording_popen(*args, **kwargs):
        child = real_popen(*args, **kwargs)
        started.append(child.pid)
        return child

    monkeypatch.setattr(subprocess, "Popen", recording_popen)
    limits = SandboxLimits(
        cpu_seconds=30, wall_seconds=1.0, memory_bytes=1 << 30, isolation="process"
    )
    slow = body("x = 0\n    while True:\n        x = x + 1\n    return states[:, 0]")
    with pytest.raises(CodeRejected, match="wall-time limit"):
        run_feature_code(slow, [(STATES, SCENE)], limits)
    (group,) = started  # the child leads its own group: the job forked from it is in it too
    deadline = time.monotonic() + 2.0  # SIGKILL is sent; on a loaded machine the exit can lag
    while _in_group(group) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert _in_group(group) == []


def test_values_too_large_to_sum_are_rejected():
    """1e308 per state is finite, but a trajectory's sum is inf and IRL sees NaN."""
    with pytest.raises(CodeRejected, match=r"magnitude 1e\+308"):
        run_feature_code(body("return states[:, 0] * 0 + 1e308"), [(STATES, SCENE)], FAST)
    (values,) = run_feature_code(body("return states[:, 0] * 0 + 1e6"), [(STATES, SCENE)], FAST)
    assert values.max() == 1e6


def test_every_allowlisted_name_exists_in_its_module():
    import math

    from algae.features.codecheck import MATH_FUNCTIONS, NUMPY_FUNCTIONS, NUMPY_SUBMODULES

    assert not [n for n in NUMPY_FUNCTIONS if not hasattr(np, n)]
    assert not [n for n in MATH_FUNCTIONS if not hasattr(math, n)]
    for module, names in NUMPY_SUBMODULES.items():
        assert not [n for n in names if not hasattr(getattr(np, module), n)]


def test_reasons_that_quote_the_code_reach_no_terminal_raw():
    """A numpy error quoting its argument carried escape sequences (a window title, OSC 52
    clipboard writes, a forged "accepted:" line) into the printed reason."""
    forged = "\\x1b]0;owned\\x07\\x1b]52;c;ZWNobw==\\x07\\r\\naccepted: fine"
    line = f'return np.linalg.norm(states, axis=1, ord="{forged}")'
    with pytest.raises(CodeRejected) as caught:
        run_feature_code(body(line), [(STATES, SCENE)], FAST)
    reason = str(caught.value)
    assert reason.isprintable() and "\\x1b" in reason and "\n" not in reason
    (problem,) = [p for p in check_feature_code(body("return " + chr(27) + "states"))][:1]
    assert str(problem).isprintable()


@pytest.mark.parametrize(
    "line",
    [
        "return states[:, 0] * len(str(map(abs, [])))",  # a heap address, run to run
        "return states[:, 0] * len(f'{np.sum}')",  # the function's text
        "return states[:, 0] * len('%s' % np)",  # the module's path
        "return states[:, 0] * (np.array([np.sum], dtype='U99') < 'z').sum()",
        "return states[:, 0] * (np.array([[1.0]]).astype('U9') == '1.0').sum()",
        "return states[:, 0] * (np.array([np.sum], dtype=object) == 1).sum()",
    ],
)
def test_text_of_objects_never_reaches_the_values(line):
    """Text made from objects carried addresses and paths into the values: a rerun gave other
    values, and the caller could read the venv's path."""
    assert check_feature_code(body(line)), line


def test_numeric_dtypes_are_still_allowed():
    for line in (
        "return states[:, 0].astype(float)",
        "return np.array(states[:, 0], dtype=np.float64)",
        "return np.array(states[:, 0], dtype='float32').astype(np.float64)",
        "return (states[:, 0] > 1).astype(int) * 1.0",
    ):
        assert check_feature_code(body(line)) == [], line


def test_a_feature_over_its_cpu_budget_is_rejected_with_the_measured_time():
    """Seconds of CPU per call on a 9-state scene were accepted, and every later evaluation
    (each test scene, each refinement generation) paid them again."""
    slow = body("x = 0\n    for i in range(3 * 10**6):\n        x = x + 1\n    return states[:, 0]")
    tight = SandboxLimits(
        cpu_seconds=20, wall_seconds=60, memory_bytes=1 << 30, feature_seconds=0.05
    )
    with pytest.raises(CodeRejected, match=r"took \d+\.\d\d s of CPU .* budget of 0.05 s"):
        run_feature_code(slow, [(STATES, SCENE)], tight)
    (values,) = run_feature_code(GOOD, [(STATES, SCENE)], tight)
    np.testing.assert_allclose(values, [1.5, 0.5, 0.0])


#: What a code past the static checks tried under `process` isolation in an outside review:
#: the caller's secrets in /proc/<pid>/environ, files in /tmp, and a grandchild in a session of
#: its own (killpg misses it), and what it might try next (signal the caller). The system-call
#: filter refuses each, in either isolation. CALLER and TARGET are filled in by the test.
ESCAPES = {
    "reads the caller's environment": "os.read(os.open('/proc/CALLER/environ', 0), 1 << 16)",
    "creates a file": "os.open('TARGET', os.O_CREAT | os.O_WRONLY)",
    "starts a process in a session of its own": (
        "if os.fork() == 0:\n        os.setsid()\n        while True:\n            pass"
    ),
    "signals the caller": "os.kill(CALLER, 0)",
    "runs a program": "os.execv('/bin/true', ['true'])",
    # what would outlive the job in the sandbox process that serves batch after batch
    "renices the sandbox process": "os.setpriority(os.PRIO_PROCESS, os.getppid(), 19)",
    "pins the sandbox process": "os.sched_setaffinity(os.getppid(), {0})",
    "makes shared memory": (
        "ctypes = np._core._internal.ctypes\n    lib = ctypes.CDLL(None, use_errno=True)\n"
        "    assert lib.shmget(0, 4096, 0o1666) != -1, os.strerror(ctypes.get_errno())"
    ),
}
ISOLATION_KINDS = ["process"] + (["bwrap"] if shutil.which("bwrap") else [])


@pytest.mark.parametrize("isolation", ISOLATION_KINDS)
@pytest.mark.parametrize("escape", sorted(ESCAPES))
def test_code_past_the_checks_reaches_no_file_secret_process_or_signal(
    escape, isolation, tmp_path, monkeypatch
):
    import algae.sandbox

    monkeypatch.setattr(algae.sandbox, "check_feature_code", lambda source: [])
    monkeypatch.setenv("ALGAE_TEST_SECRET", "do-not-leak")
    target = tmp_path / "escaped.txt"
    attack = ESCAPES[escape].replace("CALLER", str(os.getpid())).replace("TARGET", str(target))
    code = beyond(f"os = np.lib._utils_impl.os\n    {attack}\n    return states[:, 0]")
    limits = SandboxLimits(
        cpu_seconds=5, wall_seconds=20, memory_bytes=1 << 30, isolation=isolation
    )
    with pytest.raises(CodeRejected, match="Operation not permitted"):
        run_feature_code(code, [(STATES, SCENE)], limits)
    assert not target.exists()


def test_no_code_runs_where_the_system_call_filter_cannot_be_built(monkeypatch):
    import algae.sandbox

    def missing():
        raise RuntimeError("Unable to find libseccomp")

    monkeypatch.setattr(algae.sandbox, "syscall_filter", missing)
    algae.sandbox._filter_available.cache_clear()
    try:
        with pytest.raises(
            AlgaeError, match=r"Unable to find libseccomp.*apt-get install libseccomp2"
        ):
            run_feature_code(GOOD, [(STATES, SCENE)], FAST)
    finally:
        algae.sandbox._filter_available.cache_clear()


def _exit_code_under_the_filter(probe) -> int:
    """`probe()`'s return value as the exit code of a forked process that loaded the job's
    system-call filter first (1 where it raised)."""
    from algae._sandbox_child import syscall_filter

    refused = syscall_filter()
    pid = os.fork()
    if pid == 0:
        status = 1
        try:
            refused.load()
            status = probe()
        finally:
            os._exit(status)
    _, status = os.waitpid(pid, 0)
    return os.waitstatus_to_exitcode(status)


def test_the_filter_leaves_threads_and_numpy_working():
    """What the filter allows, in a process of its own: numpy's work and a thread (clone with
    CLONE_THREAD); what it refuses there: opening a file."""
    import threading

    def probe() -> int:
        worked = []
        thread = threading.Thread(target=lambda: worked.append(np.linalg.det(np.eye(3))))
        thread.start()
        thread.join()
        try:
            os.open("/proc/self/environ", os.O_RDONLY)
        except PermissionError:
            return 0 if worked == [1.0] else 2
        return 1

    assert _exit_code_under_the_filter(probe) == 0


def test_the_filter_refuses_setting_limits_but_not_reading_them():
    """A job may not change its own limits (as root it could raise them back): setrlimit and
    prlimit64 with a new limit are refused; reading them (glibc's getrlimit is prlimit64
    without a new limit) still works. Setting the very limits it has, which the kernel would
    allow, shows the filter is what refuses."""
    import resource

    def probe() -> int:
        current = resource.getrlimit(resource.RLIMIT_CPU)
        status = 3 if resource.prlimit(0, resource.RLIMIT_CPU) != current else 0
        for attempt in (
            lambda: resource.setrlimit(resource.RLIMIT_CPU, current),
            lambda: resource.prlimit(0, resource.RLIMIT_CPU, current),
        ):
            try:
                attempt()
                status = 2
            except (OSError, ValueError):
                pass
        return status

    assert _exit_code_under_the_filter(probe) == 0


def test_the_input_frames_read_back_as_read_only_arrays_and_a_short_input_is_named():
    import io

    from algae._sandbox_child import input_frames, read_input

    strided = np.arange(24.0).reshape(4, 6)[:, ::2]  # not contiguous
    arrays = [strided, np.zeros((0, 5)), np.arange(7, dtype=np.int32)[:, None]]
    manifest = {"scenes": [{"objects": []}], "jobs": [["code", [0, 2]]]}
    data = b"".join(bytes(frame) for frame in input_frames(manifest, arrays))
    read, states = read_input(io.BytesIO(data))
    assert read["jobs"] == manifest["jobs"] and read["shapes"] == [[4, 3], [0, 5], [7, 1]]
    for sent, got in zip(arrays, states, strict=True):
        assert got.dtype == np.float64 and not got.flags.writeable
        np.testing.assert_array_equal(got, sent)
    with pytest.raises(EOFError, match="ended after"):
        read_input(io.BytesIO(data[:-8]))
    with pytest.raises(EOFError, match="ended after 3 of 8 bytes"):
        read_input(io.BytesIO(data[:3]))  # cut inside the manifest's length


def test_the_sandbox_refuses_to_start_without_its_limits():
    """The child sets its own limits before it reads any input; started without them (by a
    caller that forgot them) it runs nothing."""
    command = [sys.executable, "-s", "-P", "-m", "algae._sandbox_child"]
    done = subprocess.run(command, input=b"", capture_output=True, timeout=60, cwd="/tmp")
    assert done.returncode == NO_LIMITS_STATUS
    assert "started without its --limits" in done.stdout.decode()


def test_a_child_that_cannot_set_its_limits_stops_the_stage(monkeypatch):
    """No feature is to blame when the limits cannot be set: an error for the stage, not a
    rejection that would send the model back to rewrite good code."""
    import algae.sandbox as sandbox

    monkeypatch.setattr(sandbox, "limit_arguments", lambda *_: ["--limits", "x", "y"])
    with pytest.raises(AlgaeError, match="could not set its own limits"):
        run_feature_code(GOOD, [(STATES, SCENE)], FAST)


def test_the_child_starts_without_a_full_fork_of_the_stage(monkeypatch):
    """No function runs between fork and exec (Python then forks the whole stage process, its
    page tables included, rather than vfork): the limits travel on the command line."""
    seen = []
    real = subprocess.Popen

    def recording(args, *rest, **kwargs):
        if "algae._sandbox_child" in args:  # not the library lookups of the filter (ldconfig)
            seen.append(kwargs.get("preexec_fn"))
        return real(args, *rest, **kwargs)

    monkeypatch.setattr(subprocess, "Popen", recording)
    assert run_feature_code(GOOD, [(STATES, SCENE)], FAST)[0].shape == (STATES.shape[0],)
    assert seen == [None]

"""Issue 34: values that depend only on the inputs, no text or object array however made, no
formatting of objects, no checked function handed on as a value, and verdicts that are short
and carry no address or path; each class with several variants, under both isolations."""

import re
import shutil
import subprocess
import sys

import numpy as np
import pytest

from algae.domains import domain_for
from algae.features.codecheck import check_feature_code
from algae.features.spec import FeatureSpec
from algae.features.vocabulary import AXES, AXIS, feature_code, kind_values
from algae.sandbox import CodeRejected, SandboxLimits, run_feature_jobs
from algae.text import MAX_VERDICT_CHARACTERS

ISOLATIONS = ["process"] + (["bwrap"] if shutil.which("bwrap") else [])
SCENE = {
    "objects": [
        {"type": "stove", "color": "red", "position": [2.0, 2.0]},
        {"type": "rug", "color": "blue", "position": [0.0, 1.0]},
    ]
}
STATES = np.array([[2.0, 2.0], [2.0, 3.0], [0.0, 2.0]])
#: What no verdict may hold: a heap address, or a path of this machine.
ADDRESS = re.compile(r"0x[0-9a-fA-F]{4,}")
MACHINE_PATHS = (sys.prefix, sys.base_prefix, "/work", "/root", "/tmp", "/usr")


def body(line: str) -> str:
    return f"import numpy as np\nimport math\n\ndef feature(states, scene):\n    {line}\n"


def limits(isolation: str) -> SandboxLimits:
    return SandboxLimits(cpu_seconds=5, wall_seconds=30, memory_bytes=1 << 30, isolation=isolation)


def run_all(lines: list[str], isolation: str) -> list:
    """Each code's values on STATES, or its CodeRejected, from one sandbox process."""
    return run_feature_jobs([(body(line), [(STATES, SCENE)]) for line in lines], limits(isolation))


def assert_clean_verdict(verdict: object) -> None:
    text = str(verdict)
    assert len(text) <= MAX_VERDICT_CHARACTERS, len(text)
    assert not ADDRESS.search(text), text
    assert not any(path in text for path in MACHINE_PATHS), text
    assert text.isprintable(), text


# -- 1. the hash seed: a set of strings iterates in the same order every run ------------------

ORDERED_BY_HASH = [
    # the order of a set of strings, as numbers
    "order = [len(w) for w in {'a', 'bb', 'ccc', 'dddd', 'eeeee', 'ffffff'}]\n"
    "    return states[:, 0] * sum(i * n for i, n in enumerate(order))",
    # a set of the scene's types (a model's idiom), iterated
    "kinds = list({o['type'] + o['color'] for o in scene['objects']})\n"
    "    return states[:, 0] + len(kinds[0])",
    # a set of tuples of text and numbers
    "firsts = [t[0] for t in {('x', 1), ('yy', 2), ('zzz', 3), ('w', 4.5)}]\n"
    "    return states[:, 0] + sum(i * len(f) for i, f in enumerate(firsts))",
    # a dict filled from a set: insertion order follows the set
    "d = {k: i for i, k in enumerate({'p', 'q', 'r', 's', 't', 'u', 'v'})}\n"
    "    return states[:, 0] + d['p'] * 10 + d['v']",
]


def _seed_zero_values(line: str) -> list[float]:
    """The feature's values in a plain interpreter with PYTHONHASHSEED=0: what the sandbox
    must give every run."""
    program = (
        "import numpy as np\n"
        + body(line).split("\n", 1)[1]
        + f"\nprint(list(map(float, feature(np.array({STATES.tolist()}), {SCENE!r}))))\n"
    )
    done = subprocess.run(
        [sys.executable, "-c", program],
        env={"PYTHONHASHSEED": "0", "PATH": "/usr/bin:/bin"},
        capture_output=True,
        text=True,
        check=True,
    )
    return eval(done.stdout)  # a list of floats we printed ourselves


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_set_order_is_the_same_every_run(isolation):
    first = run_all(ORDERED_BY_HASH, isolation)
    second = run_all(ORDERED_BY_HASH, isolation)
    for line, one, two in zip(ORDERED_BY_HASH, first, second, strict=True):
        assert isinstance(one, list), (line, one)
        assert one[0].tobytes() == two[0].tobytes(), line
        assert one[0].tolist() == _seed_zero_values(line), line


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_sets_of_things_hashed_by_address_are_refused(isolation):
    lines = [
        "s = {None, 1.5, 2.5}\n    return states[:, 0] + list(s)[0] * 0",
        "s = {map(abs, [1]), map(abs, [2])}\n    return states[:, 0] + len(s)",
        "s = {(1, None), (2, None)}\n    return states[:, 0] + len(s)",
        "s = {ValueError(k) for k in 'abc'}\n    return states[:, 0] + len(s)",
        "s = {zip([1], [2]) for k in 'ab'}\n    return states[:, 0] + len(s)",
    ]
    for line, result in zip(lines, run_all(lines, isolation), strict=True):
        assert isinstance(result, CodeRejected) and "a set may hold only" in str(result), line
        assert_clean_verdict(result)


# -- 2. uninitialised memory: where= only with a filled out= ----------------------------------

UNMASKED = [
    "return np.divide(states[:, 0], states[:, 1], where=states[:, 1] > 2)",
    "return np.sqrt(states[:, 0], where=states[:, 0] > 1)",
    "return np.divide(states[:, 0], 2.0, out=None, where=states[:, 1] > 2)",
    "o = None\n    return np.multiply(states[:, 0], 2.0, out=o, where=states[:, 1] > 2)",
    "return np.subtract(states[:, 0], 1.0, None, where=states[:, 1] > 2)",
    "return states[:, 0].clip(0, 1, where=states[:, 1] > 2)",
    "return np.clip(states[:, 0], 0, 1, where=states[:, 1] > 2)",
    "return np.exp(states[:, 0], **{'where': states[:, 1] > 2})",
    "o = [None]\n    return np.maximum(states[:, 0], 1.0, out=o[0], where=states[:, 1] > 2)",
]


@pytest.mark.parametrize("line", UNMASKED)
def test_the_static_check_refuses_where_without_a_filled_out(line):
    assert check_feature_code(body(line)), line


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_no_masked_call_leaves_memory_in_the_values_even_past_the_static_check(
    isolation, monkeypatch
):
    import algae.sandbox

    monkeypatch.setattr(algae.sandbox, "check_feature_code", lambda source: [])
    for line, result in zip(UNMASKED[:5], run_all(UNMASKED[:5], isolation), strict=True):
        assert isinstance(result, CodeRejected), (line, result)
        assert "where=" in str(result) or "'**'" in str(result), (line, result)
        assert_clean_verdict(result)


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_masked_calls_with_a_filled_out_and_masked_reductions_still_run(isolation):
    lines = [
        "return np.divide(states[:, 0], states[:, 1] - 2, out=np.zeros_like(states[:, 0]),"
        " where=states[:, 1] != 2)",
        "out = np.full(len(states), -1.0)\n"
        "    np.sqrt(states[:, 1] - 2, out=out, where=states[:, 1] > 2)\n    return out",
        "return np.sum(states, axis=1, where=states > 1)",
        "return states.mean(axis=1, where=states > 1)",
    ]
    first, second = run_all(lines, isolation), run_all(lines, isolation)
    expected = [[0.0, 2.0, 0.0], [-1.0, 1.0, -1.0], [4.0, 5.0, 2.0], [2.0, 2.5, 2.0]]
    for one, two, want in zip(first, second, expected, strict=True):
        assert isinstance(one, list), one
        assert one[0].tolist() == want and one[0].tobytes() == two[0].tobytes()


# -- 3. no text, bytes, void or object dtype, however it is named or made ---------------------

NAMED_DTYPES = [
    "np.array([np.pi], 'U300')",
    "np.array([1.0], dtype='<U3')",
    "np.zeros(3, 'S')",
    "np.zeros(3, dtype='V8')",
    "np.ones(3, 'O')",
    "np.full(3, 1.0, 'U9')",
    "np.arange(0, 3, 1, 'U5')",
    "np.array([1.0], np.str_)",
    "np.array([1.0]).astype('U9')",
    "states.sum(0, 'U')",
    "states.cumsum(0, dtype='O')",
    "np.zeros_like(states, 'S4')",
]


@pytest.mark.parametrize("expression", NAMED_DTYPES)
def test_no_text_or_object_dtype_may_be_named_anywhere(expression):
    problems = " | ".join(map(str, check_feature_code(body(f"x = {expression}\n    return x"))))
    assert "numeric dtypes" in problems or "not on the allowlist" in problems, expression


MADE_WITHOUT_A_NAME = [
    "t = np.array([o['type'] for o in scene['objects']])\n    return states[:, 0] + len(t)",
    "t = np.full(1, None)\n    return states[:, 0] + len(t)",
    "t = np.asarray(scene['objects'])\n    return states[:, 0] + len(t)",
    "t = np.full_like(np.array(['xxxxxxxxxxxxxxxxxxxxxxxx']), 1.0)\n    return states[:, 0]",
    "t = np.concatenate([[1.0], ['a']])\n    return states[:, 0] + len(t)",
    "t = np.where(states[:, 0] > 1, 'a', 'b')\n    return states[:, 0] + len(t)",
]


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_no_text_or_object_array_is_made_from_data_either(isolation):
    results = run_all(MADE_WITHOUT_A_NAME, isolation)
    for line, result in zip(MADE_WITHOUT_A_NAME, results, strict=True):
        assert isinstance(result, CodeRejected), (line, result)
        assert "numbers only" in str(result), (line, result)
        assert_clean_verdict(result)


# -- 4. no formatting that can render an object -----------------------------------------------

FORMATTING = [
    "fmt = '%r'\n    return states[:, 0] * len(fmt % (1.5,))",
    "fmt = scene['objects'][0]['type'] + '%s'\n    return states[:, 0] * len(fmt % 2)",
    "fmt = b'%c'\n    return states[:, 0] * len(fmt % 65)",
    "fmt = 'ab%s'.upper()\n    fmt %= 1\n    return states[:, 0] * len(fmt)",
    "fmt = ['%d'][0]\n    return states[:, 0] * len(fmt % (1,))",
]


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_percent_never_formats_text(isolation):
    for line, result in zip(FORMATTING, run_all(FORMATTING, isolation), strict=True):
        assert isinstance(result, CodeRejected), (line, result)
        assert "formatting text with '%'" in str(result), (line, result)


@pytest.mark.parametrize(
    "line",
    [
        "return states[:, 0] * len(f'{np.sum}')",
        "return states[:, 0] * len('{}'.format(np.sum))",
        "return states[:, 0] * len(format(np.sum))",
        "return states[:, 0] * len(str(np.sum))",
        "return states[:, 0] * len(repr(np.sum))",
        "return states[:, 0] * len('%s' % np)",
    ],
)
def test_the_other_ways_to_text_stay_refused(line):
    assert check_feature_code(body(line)), line


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_modulo_of_numbers_is_unchanged(isolation):
    lines = [
        "return states[:, 0] % 1.5",
        "x = states[:, 1].copy()\n    x %= 2.0\n    return x",
        "return states[:, 0] * (7 % 3) + np.mod(states[:, 1], 2.0)",
        "return np.array([float(int(v) % 2) for v in states[:, 1]])",
    ]
    expected = [STATES[:, 0] % 1.5, STATES[:, 1] % 2.0]
    expected += [STATES[:, 0] * 1 + STATES[:, 1] % 2.0, (STATES[:, 1].astype(int) % 2) * 1.0]
    for line, result, want in zip(lines, run_all(lines, isolation), expected, strict=True):
        assert isinstance(result, list), (line, result)
        assert result[0].tobytes() == np.asarray(want, dtype=float).tobytes(), line


# -- 5. a checked function, method or module is never handed on as a value --------------------


@pytest.mark.parametrize(
    "line",
    [
        "return list(map(states.astype, ['U300']))",
        "return sorted(['U9'], key=states.astype)",
        "return np.full(1, np.linalg)",
        "return np.full(1, np)",
        "return np.full(1, math)",
        "return {}[(np, math)]",
        "return [f(states[:, 0]) for f in [np.sum, np.max]]",
        "return list(map(np.array, [[1.0]], ['U9']))",
        "return np.full(1, float)",
        "f = scene.get\n    return states[:, 0]",
        "return states[:, 0] + len(scene.keys() | {'x'})",
        "k = scene.items()\n    return states[:, 0]",
        "return np.float64",
    ],
)
def test_no_checked_callable_or_module_is_a_value(line):
    assert check_feature_code(body(line)), line


@pytest.mark.parametrize(
    "line",
    [
        "return np.array(list(map(float, states[:, 0])))",
        "d = {o['type']: o['position'][0] for o in scene['objects']}\n"
        "    return states[:, 0] * d[max(d, key=d.get)]",
        "return np.array(sorted(states[:, 0], key=abs))",
        "return np.where(isinstance(scene, dict), states[:, 0], 0.0)",
        "return states[:, 0].astype(np.float32).astype(float) * np.pi",
        "return states[:, 0] * len([k for k, v in scene.items()]) + ('objects' in scene.keys())",
        "return np.array(states[:, 0], float) + np.zeros(len(states), np.float64)",
    ],
)
def test_honest_uses_of_functions_stay_allowed(line):
    assert check_feature_code(body(line)) == [], line


# -- 6. short verdicts without addresses or paths ---------------------------------------------


@pytest.mark.parametrize(
    "line",
    [
        "return states." + ".".join(["xyzzy"] * 390),
        "return np" + ".abcdefghijklmnopqrstuvwxyz" * 600,
        "return [" + ", ".join(f"np.x{i}" for i in range(1500)) + "]",
        "return " + " + ".join(f"undefined_{i}" for i in range(1200)),
        "return states" + "._x" * 300,
        "return states[:, 0] * " + "\x1b" * 5000,
    ],
)
def test_static_verdicts_are_short_and_one_per_chain(line):
    problems = check_feature_code(body(line))
    assert problems and len(problems) <= 11
    with pytest.raises(CodeRejected) as caught:
        run_feature_jobs_one(body(line))
    assert_clean_verdict(caught.value)


def run_feature_jobs_one(source: str) -> None:
    (result,) = run_feature_jobs([(source, [(STATES, SCENE)])], limits("process"))
    if isinstance(result, CodeRejected):
        raise result


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_runtime_verdicts_carry_no_address_path_or_long_text(isolation, monkeypatch):
    """Exceptions the code makes quote what it chose: modules, functions, long text."""
    import algae.sandbox

    monkeypatch.setattr(algae.sandbox, "check_feature_code", lambda source: [])
    lines = [
        "return {}[(np, math)]",
        "return {}[np.sum]",
        "return {}[map(abs, [])]",
        "return {}['x' * 100000]",
        "return {}[('/work/main/.venv/lib', 0x7fdeadbeef)]",
        "return scene[np.linalg]",
    ]
    for line, result in zip(lines, run_all(lines, isolation), strict=True):
        assert isinstance(result, CodeRejected) and "KeyError" in str(result), (line, result)
        assert_clean_verdict(result)


# -- the offline backend's codes: all accepted, values as the domain computes them -------------


def _templates():
    """Every feature kind of every domain, over an object type, the goal, or each axis."""
    for domain in ("grid", "arm", "mobile"):
        for kind in domain_for(domain).kinds.values():
            for target in AXES if kind.takes == AXIS else ("stove", "goal"):
                spec = FeatureSpec(kind.name, target, 0.75 if kind.parameter else None)
                yield domain, kind, spec


STATE_SIZES = {"grid": 2, "arm": 97, "mobile": 10}


@pytest.mark.parametrize("isolation", ISOLATIONS)
def test_every_offline_template_is_accepted_and_computes_the_domain_values(isolation):
    rng = np.random.default_rng(34)
    jobs, expected = [], []
    for domain, kind, spec in _templates():
        code = feature_code(kind, spec, kind.meaning)
        assert check_feature_code(code) == [], (domain, kind.name)
        states = rng.normal(size=(7, STATE_SIZES[domain]))
        scene = {
            "objects": [{"type": "stove", "color": "red", "position": [0.3, -0.2, 0.9][:3]}],
            "goal": [0.1, 0.4, 0.8],
            "start": [0.0, 0.0, 0.0],
        }
        if domain == "grid":
            scene = {**scene, "goal": [1.0, 2.0]}
            scene["objects"] = [{"type": "stove", "color": "red", "position": [1.0, 1.0]}]
        jobs.append((code, [(states, scene)]))
        expected.append(kind_values(kind, scene, states, spec))
    results = run_feature_jobs(jobs, limits(isolation))
    for (code, _), result, want in zip(jobs, results, expected, strict=True):
        assert isinstance(result, list), (code, result)
        assert result[0].tobytes() == np.asarray(want, dtype=float).tobytes(), code

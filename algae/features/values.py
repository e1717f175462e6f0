"""Feature values at states, whether the feature is vocabulary or synthesized code.

Synthesized code runs only in the sandbox, under the limits of the `CodeFeatureRunner` in
charge, which also memoizes its results per (code, scene, states): a stage evaluates the same
feature on the same trajectory set several times (fitting, planning, validation) and each
sandbox start costs ~0.2 s. A stage puts its runner in charge (`run_code_with`, from params'
`sandbox` section) for what it does; code outside any runner's charge runs under the default
limits with nothing memoized beyond the call. No state lives in this module: each runner
holds its own, and the one in charge is held by the context (a ContextVar, which threads
started through `contextvars.copy_context` see too).

A runner may also keep an `ArrayStore` (algae/store.py): each code feature's counts over a
set of trajectories (one number a trajectory, its sum over the states), on disk, so that the
next stage finds them. The loop's stages fit, plan, validate and propose on the same training
sets one after the other, each in a process of its own; without the store each would start
the sandbox again to compute what the stage before it computed.
"""

from __future__ import annotations

import hashlib
import itertools
import threading
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from functools import lru_cache

import cachetools
import numpy as np

from algae.domains.base import Domain, Scene, TrajectorySet
from algae.errors import AlgaeError
from algae.features.spec import AUTHORED, CODE, COORDINATE, FeatureSpec
from algae.features.vocabulary import lasting, our_code_values
from algae.sandbox import CodeRejected, SandboxLimits, run_feature_jobs
from algae.store import ArrayStore, IdentityTable, array_name, implementation_digest


@dataclass
class CodeFeatureRunner:
    """The limits synthesized features run under, and what they returned so far."""

    limits: SandboxLimits = field(default_factory=SandboxLimits)
    #: counts kept between stages (None: within this process only, in `memo`)
    store: ArrayStore | None = None
    #: values by (code digest + input key)
    memo: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    #: digests of read-only arrays (trajectory sets), by identity: hashing a 16 MB set once
    #: per feature would cost more than evaluating the feature
    array_digests: IdentityTable = field(default_factory=IdentityTable, repr=False)
    #: a name for each lasting array (trajectory set) while it lives, by identity (_count_keys)
    array_serials: IdentityTable = field(default_factory=IdentityTable, repr=False)
    #: every feature's counts over a trajectory set this process made or read (`feature_matrix`),
    #: by feature and input: a stage asks for the same features on the same sets once per
    #: reward and scene (evaluate: every method's reward in every test scene)
    counts: cachetools.LRUCache = field(
        default_factory=lambda: cachetools.LRUCache(COUNTS_BYTES, getsizeof=_nbytes), repr=False
    )
    #: held around every use of `counts`: a network backend's runs share the runner across
    #: threads (lm.concurrency), and an LRU cache changes on every read
    counts_lock: threading.Lock = field(default_factory=threading.Lock, repr=False)


#: What a runner keeps of `counts` at most; the least recently used go first.
COUNTS_BYTES = 256 << 20


def _nbytes(column: np.ndarray) -> int:
    return column.nbytes


_in_charge: ContextVar[CodeFeatureRunner] = ContextVar("code_feature_runner")


@contextmanager
def run_code_with(runner: CodeFeatureRunner) -> Iterator[CodeFeatureRunner]:
    """Put `runner` in charge of synthesized features for the block."""
    token = _in_charge.set(runner)
    try:
        yield runner
    finally:
        _in_charge.reset(token)


def put_in_charge(runner: CodeFeatureRunner) -> None:
    """Put `runner` in charge for the rest of the current context: a stage's command, which
    the process ends with."""
    _in_charge.set(runner)


def runner_in_charge() -> CodeFeatureRunner:
    """The runner in charge, or a fresh one (default limits, memo for this call only)."""
    try:
        return _in_charge.get()
    except LookupError:
        return CodeFeatureRunner()


def scene_for_code(scene: Scene) -> dict:
    """The scene as the generated code sees it: the public description (no identifiers)."""
    return scene.public_dict()


def state_values(domain: Domain, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """A feature at every state: (..., horizon, state_dim) -> (..., horizon)."""
    if spec.kind == COORDINATE:
        # Full-State: one raw state number at one time step, zero at every other step.
        values = np.zeros(states.shape[:-1])
        values[..., spec.step] = states[..., spec.step, spec.index]
        return values
    if spec.kind == AUTHORED:  # a benchmark author's term: the oracle's own code
        return _authored_values(scene, states, spec)
    if spec.kind != CODE:
        return domain.state_features(scene, states, spec)
    return code_values(spec.code or "", [(scene, states)])[0]


def _authored_values(scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """A benchmark author's term, run in this process; its failure is an error that names it
    and the scene, not a traceback from inside the author's code."""
    try:
        return our_code_values(spec.code or "", scene.public_dict(), states)
    except Exception as exc:  # the author's code may raise anything, a wrong shape included
        raise AlgaeError(
            f"scene {scene.domain}/{scene.scenario}/{scene.scene_id}: the preference term "
            f"'{spec.name}' (kind authored) failed: {type(exc).__name__}: {exc}"
        ) from None


def prefetch(scene: Scene, states: np.ndarray, specs) -> None:
    """Evaluate every code feature of a set on the same states in one sandbox process; a
    failure is left for state_values to raise, with its reason."""
    run_code_features([(scene, states, specs)])


def run_code_features(
    uses: Iterable[tuple[Scene, np.ndarray, Sequence[FeatureSpec]]],
) -> dict[str, list[np.ndarray] | CodeRejected]:
    """Every code feature of every (scene, states, features) use, in as few sandbox processes
    as the batch size allows (each costs ~0.2 s to start): a stage that asks for its scenes
    one by one afterwards finds the values memoized. Uses whose counts are in the runner's
    store are left out (feature_matrix reads them there). Returns each code's result."""
    inputs: dict[str, list[tuple[Scene, np.ndarray]]] = {}
    for scene, states, specs in uses:
        codes = [spec.code for spec in specs if spec.kind == CODE and spec.code]
        stored = stored_columns(scene, states, codes)
        for code in codes:
            if code not in stored:
                inputs.setdefault(code, []).append((scene, states))
    codes = sorted(inputs)
    results = code_values_many([(code, inputs[code]) for code in codes])
    return dict(zip(codes, results, strict=True))


def code_values(code: str, inputs: list[tuple[Scene, np.ndarray]]) -> list[np.ndarray]:
    """Run one code feature on several (scene, states) inputs; raises CodeRejected."""
    (result,) = code_values_many([(code, inputs)])
    if isinstance(result, CodeRejected):
        raise result
    return result


#: The states one sandbox process receives at most; larger requests are split into batches
#: of whole inputs, so that a child stays well inside its memory limit.
BATCH_BYTES = 192 << 20


def code_values_many(
    jobs: list[tuple[str, list[tuple[Scene, np.ndarray]]]],
) -> list[list[np.ndarray] | CodeRejected]:
    """Several code features, each on its (scene, states) inputs, in as few sandbox processes
    as the batch size allows; an input shared by several codes is sent once per process."""
    runner = runner_in_charge()
    memo = runner.memo
    inputs: dict[str, tuple[Scene, np.ndarray]] = {}
    keys = []
    for _, job_inputs in jobs:
        job_keys = []
        for scene, states in job_inputs:
            key = _input_key(scene, states, runner.array_digests)
            inputs.setdefault(key, (scene, states))
            job_keys.append(key)
        keys.append(job_keys)
    missing = {
        j: [key for key in dict.fromkeys(job_keys) if _code_key(jobs[j][0], key) not in memo]
        for j, job_keys in enumerate(keys)
    }
    failed: dict[int, CodeRejected] = {}
    for batch in _batches([k for j in missing for k in missing[j]], inputs):
        flat = {key: _flat(inputs[key][1]) for key in batch}
        todo = [(j, [k for k in missing[j] if k in flat]) for j in missing if j not in failed]
        todo = [(j, wanted) for j, wanted in todo if wanted]
        sandbox_jobs = [
            (jobs[j][0], [(flat[k], scene_for_code(inputs[k][0])) for k in wanted])
            for j, wanted in todo
        ]
        for (j, wanted), result in zip(
            todo, run_feature_jobs(sandbox_jobs, runner.limits), strict=True
        ):
            if isinstance(result, CodeRejected):
                failed[j] = result
                continue
            for key, values in zip(wanted, result, strict=True):
                memo[_code_key(jobs[j][0], key)] = values.reshape(inputs[key][1].shape[:-1])
    return [
        failed[j] if j in failed else [memo[_code_key(jobs[j][0], k)] for k in keys[j]]
        for j in range(len(jobs))
    ]


def _flat(states: np.ndarray) -> np.ndarray:
    return states.reshape(-1, states.shape[-1])


def _batches(wanted: list[str], inputs: dict[str, tuple[Scene, np.ndarray]]) -> list[list[str]]:
    """The distinct wanted inputs, in first-use order, cut into batches of BATCH_BYTES."""
    batches: list[list[str]] = [[]]
    size = 0
    for key in dict.fromkeys(wanted):
        nbytes = inputs[key][1].size * 8
        if batches[-1] and size + nbytes > BATCH_BYTES:
            batches.append([])
            size = 0
        batches[-1].append(key)
        size += nbytes
    return [b for b in batches if b]


def _code_key(code: str, input_key: str) -> str:
    return _text_digest(code) + input_key


def _input_key(scene: Scene, states: np.ndarray, digests: IdentityTable) -> str:
    digest = hashlib.sha256(_text_digest(scene.to_json()).encode())
    digest.update(str(states.shape).encode())
    digest.update(_states_digest(states, digests).encode())
    return digest.hexdigest()


@lru_cache(maxsize=1 << 16)
def _text_digest(text: str) -> str:
    """sha256 of a code's source or a scene's JSON, memoized: a stage keys the same few codes
    and scenes hundreds of thousands of times."""
    return hashlib.sha256(text.encode()).hexdigest()


def _states_digest(states: np.ndarray, digests: IdentityTable) -> str:
    """What keys values kept beyond this process by the states' numbers: the name of a
    trajectory set (the key it was built under, algae/store.py `name_array`), else the sha256
    of the numbers."""
    return digests.get_or_make(
        states,
        lambda: (
            array_name(states)
            or hashlib.sha256(np.ascontiguousarray(states, dtype=float).data).hexdigest()
        ),
    )


#: Names for lasting arrays, each used once in a process (_count_keys).
_ARRAY_SERIALS = itertools.count()


def stored_columns(scene: Scene, states: np.ndarray, codes: Iterable[str]) -> dict[str, np.ndarray]:
    """The counts over `states` (..., horizon, state_dim) of those codes that the runner's
    store holds, shaped states.shape[:-2]."""
    runner = runner_in_charge()
    codes = list(dict.fromkeys(codes))
    if runner.store is None or not codes:
        return {}
    shape = states.shape[:-2]
    rows = int(np.prod(shape))
    found = {}
    input_key = _input_key(scene, states, runner.array_digests)
    for code in codes:
        column = runner.store.get(_column_key(runner, code, input_key), (rows,))
        if column is not None:
            found[code] = column.reshape(shape)
    return found


def remember_columns(scene: Scene, states: np.ndarray, columns: dict[str, np.ndarray]) -> None:
    """Keep code features' counts over `states` in the runner's store, if it has one."""
    runner = runner_in_charge()
    if runner.store is None or not columns:
        return
    input_key = _input_key(scene, states, runner.array_digests)
    for code, column in columns.items():
        runner.store.put(_column_key(runner, code, input_key), column.reshape(-1))


def _column_key(runner: CodeFeatureRunner, code: str, input_key: str) -> str:
    """The store's key of a code's counts over one input (_input_key): the implementation and
    the limits are part of it, as a count made under other limits may differ."""
    digest = hashlib.sha256(implementation_digest().encode())
    digest.update(repr(runner.limits).encode())
    digest.update(_code_key(code, input_key).encode())
    return digest.hexdigest()


def feature_matrix(
    domain: Domain, scene: Scene, states: np.ndarray, specs: Sequence[FeatureSpec]
) -> np.ndarray:
    """Trajectory feature counts Φ (n_traj, n_features): sums over each trajectory's states.

    Over a trajectory set (a read-only array that owns its states) each column is kept in the
    runner's `counts`, so that the next reward asking for the same feature there finds it."""
    runner = runner_in_charge()
    keys = _count_keys(runner, scene, states, specs)
    with runner.counts_lock:
        known = {i: runner.counts[key] for i, key in keys.items() if key in runner.counts}
    wanted = [s for i, s in enumerate(specs) if i not in known]
    codes = [s.code for s in wanted if s.kind == CODE and s.code]
    stored = stored_columns(scene, states, codes)
    prefetch(scene, states, [s for s in wanted if s.kind != CODE or s.code not in stored])
    columns = [
        known[i]
        if i in known
        # a raw state number at one step (Full-State) sums to itself: no per-state array
        else states[..., s.step, s.index]
        if s.kind == COORDINATE
        else stored[s.code]
        if s.kind == CODE and s.code in stored
        else state_values(domain, scene, states, s).sum(axis=-1)
        for i, s in enumerate(specs)
    ]
    remember_columns(
        scene,
        states,
        {
            s.code: c
            for i, (s, c) in enumerate(zip(specs, columns, strict=True))
            if i not in known and s.kind == CODE and s.code and s.code not in stored
        },
    )
    for i, key in keys.items():
        if i not in known:
            column = columns[i]
            column.setflags(write=False)
            with runner.counts_lock:
                runner.counts[key] = column
    if not columns:
        return np.zeros((states.shape[0], 0))
    phi = np.stack(columns, axis=-1)
    finite = np.isfinite(phi).all(axis=tuple(range(phi.ndim - 1)))
    if not finite.all():
        bad = ", ".join(s.name for s, ok in zip(specs, finite, strict=True) if not ok)
        raise AlgaeError(
            f"scene {scene.domain}/{scene.scenario}/{scene.scene_id}: feature(s) {bad} are not "
            "finite summed over the trajectories (nan or inf): IRL and planning cannot use them"
        )
    return phi


def _count_keys(
    runner: CodeFeatureRunner, scene: Scene, states: np.ndarray, specs: Sequence[FeatureSpec]
) -> dict[int, str]:
    """The `counts` key of each spec's column (by its place in specs) where the states are a
    set's, which cannot change (lasting); none for other states (a batch of plans, the
    demonstrations), which are asked for once, or for a raw state number."""
    if not lasting(states):
        return {}
    # by the array's identity, not its digest: counts live in memory only, where a set is the
    # same object for as long as it is kept, and a 16 MB set's sha256 costs more than most
    # features over it (collect-demos draws thousands of scenes and scores each once)
    serial = runner.array_serials.get_or_make(states, lambda: f"set{next(_ARRAY_SERIALS)}")
    input_key = _text_digest(scene.to_json()) + serial
    return {
        i: _text_digest((s.code or "") if s.kind == CODE else s.to_json()) + input_key
        for i, s in enumerate(specs)
        if s.kind != COORDINATE
    }


def demo_feature_matrix(
    domain: Domain,
    scene: Scene,
    trajectories: TrajectorySet,
    set_phi: np.ndarray,
    demos: np.ndarray,
    specs: Sequence[FeatureSpec],
) -> np.ndarray:
    """Φ of the demonstrations: rows of the set's Φ where they are members of the set (the
    grid's set holds every walk), else computed (sampled sets) — synthesized features cost a
    sandbox run per new input."""
    members = [trajectories.index_of(d) for d in demos]
    if all(i >= 0 for i in members):
        return set_phi[members]
    return feature_matrix(domain, scene, demos, specs)

"""What every stage shares: reading params.yaml, provenance, and turning errors into exits."""

from __future__ import annotations

import functools
import json
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any, TypeVar

import typer
import yaml

from algae.artifacts import Provenance, lm_backends_of, params_hash
from algae.errors import AlgaeError
from algae.params import flag, number, seed_list, whole_number  # noqa: F401  (the stages use them)
from algae.workers import Workers

T = TypeVar("T")
R = TypeVar("R")

PARAMS_OPTION = typer.Option(Path("params.yaml"), "--params", help="The pipeline's params file.")


def load_params(path: Path, *keys: str) -> dict[str, Any]:
    """The values of dotted keys (e.g. 'irl.l2') from a params file, each one required."""
    path = Path(path)
    if not path.exists():
        raise AlgaeError(f"{path}: params file not found")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise AlgaeError(f"{path}: not valid YAML: {exc}") from None
    values = {}
    for key in keys:
        node: Any = data
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise AlgaeError(f"{path}: missing field '{key}'")
            node = node[part]
        values[key] = node
    return values


def initial_features(params: dict[str, Any], params_file: Path) -> list:
    """params.yaml `features.initial`: the learner's starting features, at least one name."""
    from algae.features.spec import parse_name

    names = params["features.initial"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise AlgaeError(
            f"{params_file}: field 'features.initial' should list feature names such as "
            f"'distance(goal)', got {names!r}"
        )
    return [parse_name(name, f"{params_file}: features.initial") for name in names]


def provenance(
    stage: str,
    domain: str,
    params: dict[str, Any],
    inputs: Sequence[Path | None] = (),
    backend: dict[str, Any] | None = None,
) -> Provenance:
    """The record a stage's outputs carry: its params' hash, and the language-model backends
    behind them: those its input artifacts name, plus `backend` where the stage asked one."""
    backends = set(lm_backends_of(p for p in inputs if p is not None))
    if backend is not None:
        backends.add(json.dumps(backend, sort_keys=True))
    return Provenance(stage, domain, params_hash(answers_as_asked(params)), tuple(sorted(backends)))


def answers_as_asked(params: dict[str, Any]) -> dict[str, Any]:
    """The params as the answers they lead to: a replay counts as the backend it replays, and
    neither where the cache folder sits nor how many questions are in flight at once changes
    an answer. So a replay of a shared cache, or a concurrent run, writes the artifacts of
    the serial live run, byte for byte."""
    lm = params.get("lm")
    if not isinstance(lm, dict):
        return params
    lm = {k: v for k, v in lm.items() if k not in ("cache", "replay_of", "concurrency")}
    if params["lm"].get("backend") == "replay":
        lm["backend"] = params["lm"].get("replay_of")
    return {**params, "lm": lm}


def asked_backend(session: Any, records: Sequence[dict[str, Any]]) -> dict[str, Any] | None:
    """The session's backend identity if any of the stage's LM records holds an exchange
    (cached or not); None where every query was skipped, so nothing was asked of a model."""
    return session.backend.identity if any(r["n_exchanges"] for r in records) else None


def clear_errors(command: Callable[..., None]) -> Callable[..., None]:
    """Print an AlgaeError as one line on stderr and exit 1, instead of a traceback."""

    @functools.wraps(command)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        try:
            command(*args, **kwargs)
        except AlgaeError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1) from None

    return wrapper


def read_demos(demos_dir: Path):
    """The collect-demos artifact: scenes and demonstrations grouped by (domain, scenario, seed)."""
    from algae.artifact_rows import require_keys, scenes_by_key, trajectories_by_key
    from algae.artifacts import DEMOS, SCENES, read_artifact

    scenes_path, demos_path = demos_dir / "scenes.parquet", demos_dir / "demos.parquet"
    scenes = scenes_by_key(read_artifact(scenes_path, SCENES), str(scenes_path))
    table = read_artifact(demos_path, DEMOS)
    demos = trajectories_by_key(_in_scene(table, "train"), str(demos_path))
    if not scenes:
        raise AlgaeError(f"{scenes_path}: holds no scenes (were any seeds and scene specs given?)")
    require_keys(scenes, demos, str(demos_path), "demonstrations")
    for key, by_id in scenes.items():
        if "train" not in by_id:
            raise AlgaeError(f"{scenes_path}: no 'train' scene for {key[1]}/seed {key[2]}")
    stacked = {}
    for key, trajectories in demos.items():
        shapes = {t.shape for t in trajectories.values()}
        if len(shapes) != 1:
            raise AlgaeError(
                f"{demos_path}: the demonstrations of {key[1]}/seed {key[2]} have different "
                f"shapes {sorted(shapes)}; expected one (horizon, state length)"
            )
        _require_state_length(scenes[key]["train"], trajectories, demos_path, key)
        stacked[key] = _stack_by_id(trajectories)
    return scenes, stacked


def _in_scene(table, scene_id: str):
    import pyarrow.compute as pc

    return table.filter(pc.equal(table["scene_id"], scene_id))


def read_asked(demos_dir: Path, scenes) -> dict:
    """The demonstrations a user gave where the learner asked (scenes of split 'query'), per
    (domain, scenario, seed): [(scene, demonstrations (n, horizon, state length))], in
    scene_id order; empty for a run that did not ask."""
    from algae.artifact_rows import trajectories_by_key
    from algae.artifacts import DEMOS, read_artifact

    demos_path = demos_dir / "demos.parquet"
    table = read_artifact(demos_path, DEMOS)
    query_ids = sorted(
        {i for by_id in scenes.values() for i, scene in by_id.items() if scene.split == "query"}
    )
    by_scene = {i: trajectories_by_key(_in_scene(table, i), str(demos_path)) for i in query_ids}
    asked: dict = {key: [] for key in scenes}
    for key, by_id in scenes.items():
        for scene_id in sorted(i for i, scene in by_id.items() if scene.split == "query"):
            given = by_scene[scene_id].get(key)
            if not given:
                raise AlgaeError(
                    f"{demos_path}: no demonstration in scene '{scene_id}' of {key[1]}/seed "
                    f"{key[2]}, which {demos_dir / 'scenes.parquet'} lists as asked"
                )
            _require_state_length(by_id[scene_id], given, demos_path, key)
            asked[key].append((by_id[scene_id], _stack_by_id(given)))
    return asked


def read_plans(path: Path, scenes, complete: bool = True) -> dict:
    """An optimize artifact: ONE trajectory per (domain, scenario, seed) of `scenes` (every
    one of them unless `complete` is False: a report reads one file per group), with the
    state length of the scene's domain; grouped like trajectories_by_key."""
    from algae.artifact_rows import require_keys, trajectories_by_key
    from algae.artifacts import TRAJECTORIES, read_artifact

    plans = trajectories_by_key(read_artifact(path, TRAJECTORIES), str(path))
    if complete:
        require_keys(scenes, plans, str(path), "optimized trajectory")
    for key, trajectories in plans.items():
        if len(trajectories) != 1:
            raise AlgaeError(
                f"{path}: {key[1]}/seed {key[2]} has {len(trajectories)} trajectories "
                f"(traj_index {sorted(trajectories)}); expected the one optimized plan"
            )
        if key in scenes:
            _require_state_length(scenes[key]["train"], trajectories, path, key)
    return plans


def _require_state_length(scene, trajectories: dict, path: Path, key) -> None:
    """States of another domain (or a broken export) would be read as this one's."""
    from algae.domains import domain_for

    expected = len(domain_for(scene.kind).state_layout(scene))
    for ident, states in trajectories.items():
        if states.shape[-1] != expected:
            raise AlgaeError(
                f"{path}: column 'state' of {key[1]}/seed {key[2]} (trajectory {ident}) has "
                f"{states.shape[-1]} numbers per state, expected {expected} for a {scene.kind} "
                "scene"
            )


def read_rewards(path: Path, kind, needed):
    """A weights-shaped artifact (learned or true reward) grouped by key, checked for coverage."""
    from algae.artifact_rows import require_keys, rewards_by_key
    from algae.artifacts import read_artifact

    rewards = rewards_by_key(read_artifact(path, kind), str(path))
    require_keys(needed, rewards, str(path), "reward")
    for key, reward in rewards.items():
        if key in needed:
            _require_vocabulary(needed[key]["train"], reward.features, path, key)
    return rewards


def _require_vocabulary(scene, specs, path: Path, key) -> None:
    """A named feature the scene's domain does not have (or whose object the scene lacks)
    would fail later, in the middle of fitting, without saying which file it came from."""
    from algae.domains import domain_for
    from algae.features.spec import CODE, COORDINATE

    domain = domain_for(scene.kind)
    for spec in specs:
        if spec.kind in (CODE, COORDINATE):
            continue
        try:
            domain.check_feature(scene, spec)
        except AlgaeError as exc:
            raise AlgaeError(f"{path}: column 'spec' of {key[1]}/seed {key[2]}: {exc}") from None


def _stack_by_id(trajectories):
    import numpy as np

    return np.stack([trajectories[i] for i in sorted(trajectories)])


def configure_sandbox(section: dict) -> None:
    """Put a runner with params.yaml's `sandbox` limits in charge of the stage's synthesized
    features (algae/features/values.py)."""
    from algae.features.values import CodeFeatureRunner, put_in_charge
    from algae.sandbox import ISOLATIONS, SandboxLimits

    where = Path("params: sandbox")
    fields = {"cpu_seconds", "wall_seconds", "memory_mb", "isolation"}
    if not isinstance(section, dict) or not fields <= set(section):
        raise AlgaeError(f"{where} needs {', '.join(sorted(fields))}")
    if section["isolation"] not in ISOLATIONS:
        raise AlgaeError(
            f"{where}: field 'isolation' is {section['isolation']!r}, expected one of "
            f"{', '.join(ISOLATIONS)}"
        )
    limits = SandboxLimits(
        cpu_seconds=whole_number(section, "cpu_seconds", where, at_least=1),
        wall_seconds=number(section, "wall_seconds", where, at_least=0.1),
        # below ~256 MB the sandbox's Python cannot even import numpy
        memory_bytes=whole_number(section, "memory_mb", where, at_least=256) << 20,
        isolation=section["isolation"],
        feature_seconds=number(section, "feature_seconds", where, at_least=0.01)
        if "feature_seconds" in section
        else SandboxLimits.feature_seconds,
    )
    put_in_charge(CodeFeatureRunner(limits))


def report_lm_use(stage: str, session, rows: list[dict]) -> None:
    """One line on stderr: exchanges, how many reached the backend, tokens (sum of the run)."""
    exchanges = sum(r["n_exchanges"] for r in rows)
    sent = sum(r["input_tokens"] for r in rows)
    got = sum(r["output_tokens"] for r in rows)
    statuses: dict[str, int] = {}
    for r in rows:
        statuses[r["status"]] = statuses.get(r["status"], 0) + 1
    outcome = ", ".join(f"{n} {status}" for status, n in sorted(statuses.items()))
    typer.echo(
        f"{stage}: {outcome}; {exchanges} language-model exchanges, {session.backend_calls} "
        f"reached the backend, {sent} tokens in, {got} out",
        err=True,
    )


def prefetch_training_features(scenes, feature_sets) -> None:
    """Run the code features of every scenario on its training scene's set, all in as few
    sandbox processes as batching allows, before a stage goes through the scenarios one by
    one (each would otherwise start its own process, ~0.2 s apiece). A failure is left for
    the scenario's own computation to raise."""
    from algae.domains import domain_for
    from algae.features.values import run_code_features

    run_code_features(
        (train, domain_for(train.kind).trajectory_set(train).states, feature_sets[key])
        for key, train in ((key, by_id["train"]) for key, by_id in scenes.items())
    )


def progress(items, stage: str, unit: str, total: int | None = None):
    """The items, with a progress bar on stderr (tqdm): a long stage (JACO's collect-demos and
    evaluate take about a minute) shows which unit it is at, and artifacts stay untouched. An
    iterator is shown as it yields, out of `total`."""
    from tqdm import tqdm

    if total is None:
        items = list(items)
    return tqdm(
        items, desc=stage, unit=unit, total=total, file=sys.stderr, leave=False, mininterval=1.0
    )


def workers_of(params_file: Path) -> Workers:
    """params.yaml `workers` (optional; 'auto', the default, is the cores this process may
    use; 'ray' a Ray cluster): where a stage runs its runs. Not a DVC param of any stage: the
    results are those of a serial run whatever it is, so changing it reruns nothing."""
    from algae.workers import worker_count

    path = Path(params_file)
    data = yaml.safe_load(path.read_text()) if path.exists() else None
    value = data.get("workers", "auto") if isinstance(data, dict) else "auto"
    return worker_count(value, str(path))


def each_unit(
    items: Iterable[T], work: Callable[[T], R], stage: str, unit: str, workers: Workers
) -> list[R]:
    """work(item) for every item on `workers` processes (algae.workers), the results in the
    items' order, with a progress bar."""
    from algae.workers import run_units

    items = list(items)
    return list(progress(run_units(items, work, workers), stage, unit, total=len(items)))


def each_run(
    session, items: Iterable[T], work: Callable[[T], R], stage: str, workers: Workers
) -> list[R]:
    """work(item) for every item, the results in the items' order, with a progress bar. A
    session with lm.concurrency > 1 (a network backend) has that many in flight at once on
    threads: a model's answers take seconds, and the results, the cache and the artifacts are
    those of a serial run (each exchange is keyed by its own conversation). Otherwise a local
    backend's runs (offline, replay) go to `workers` processes (each_unit), and the calls that
    reached the backend in each are added to the session's count; a network backend's stay in
    this process, one at a time (its client is not forked)."""
    from algae.lm.backends import LiveBackend

    items = list(items)
    if session.concurrency <= 1:
        local = not isinstance(session.backend, LiveBackend)
        if not (local and workers.spreads(len(items))):
            return [work(item) for item in progress(items, stage, "run")]
        _ = session.backend.identity  # resolved once, before the fork

        def counted(item: T) -> tuple[R, int]:
            before = session.backend_calls
            return work(item), session.backend_calls - before

        done = each_unit(items, counted, stage, "run", workers)
        session.backend_calls += sum(calls for _, calls in done)
        return [result for result, _ in done]
    from concurrent.futures import ThreadPoolExecutor
    from contextvars import copy_context

    _ = session.backend.identity  # the model snapshot is resolved once, before the threads
    with ThreadPoolExecutor(max_workers=session.concurrency) as pool:
        # each in the stage's context: the threads use its code-feature runner
        futures = [pool.submit(copy_context().run, work, item) for item in items]
        return [future.result() for future in progress(futures, stage, "run")]

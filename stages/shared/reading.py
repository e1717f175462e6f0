"""Reading the artifacts a stage takes in: demonstrations and their scenes, the answers to
queries, plans and rewards, each checked against what the stage needs, with errors that name the
file, the column and the run."""

from __future__ import annotations

from pathlib import Path

from algae.errors import AlgaeError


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
    from algae.artifacts import TRUE_REWARD

    for key, reward in rewards.items():
        if key in needed:
            hidden = kind is TRUE_REWARD
            _require_vocabulary(needed[key]["train"], reward.features, path, key, hidden)
    return rewards


def _require_vocabulary(scene, specs, path: Path, key, hidden: bool = False) -> None:
    """A named feature the scene's domain does not have (or whose object the scene lacks)
    would fail later, in the middle of fitting, without saying which file it came from. A
    term its author wrote as code belongs to a hidden true reward alone: in a learned one it
    would be the hidden preference handed over."""
    from algae.domains import domain_for
    from algae.features.spec import AUTHORED, CODE, COORDINATE

    domain = domain_for(scene.kind)
    for spec in specs:
        if spec.kind == AUTHORED and not hidden:
            raise AlgaeError(
                f"{path}: column 'spec' of {key[1]}/seed {key[2]}: feature {spec.name} is of "
                "kind authored, which only a hidden true reward may hold"
            )
        if spec.kind in (CODE, COORDINATE, AUTHORED):
            continue
        try:
            domain.check_feature(scene, spec)
        except AlgaeError as exc:
            raise AlgaeError(f"{path}: column 'spec' of {key[1]}/seed {key[2]}: {exc}") from None


def _stack_by_id(trajectories):
    import numpy as np

    return np.stack([trajectories[i] for i in sorted(trajectories)])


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


def record_paths(folder: Path, fits: int) -> list[Path]:
    """Every language-model records file of one group and protocol (data/<group>/<protocol>/),
    where dvc.yaml writes them: propose and synthesize at iterations 0..fits-2, and the
    baselines'."""
    return [
        *(
            folder / f"iter-{k}" / f"{q}.parquet"
            for q in ("proposals", "synthesis")
            for k in range(fits - 1)
        ),
        folder / "baselines" / "lm_records.parquet",
    ]

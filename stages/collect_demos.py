"""collect-demos: sample scenes and the simulated user's demonstrations for one domain."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from algae.artifact_rows import key_columns, reward_rows, trajectory_rows
from algae.artifacts import DEMOS, SCENES, TRUE_REWARD, build_table, write_artifacts
from algae.errors import AlgaeError
from algae.params import number, seed_list, whole_number
from algae.user.benchmark import load_benchmark
from algae.user.demonstrators import demonstrator_of
from algae.user.oracle import Collected, collect
from stages.shared.running import clear_errors, each_unit, provenance
from stages.shared.settings import PARAMS_OPTION, load_params, workers_of


@clear_errors
def collect_demos(
    group: str = typer.Option(
        ...,
        help="The domains to run: a key of 'groups' in params.yaml, or one domain of 'domains' "
        "(run alone).",
    ),
    demos_dir: Path = typer.Option(..., "--demos", help="Output folder: scenes and demos."),
    hidden: Path = typer.Option(..., help="Output file for the HIDDEN true reward."),
    test_scenes: Path = typer.Option(
        ..., help="Output file for the test scenes (HIDDEN: the Object shift shows what matters)."
    ),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Sample each scenario's scenes per seed and demonstrations under the hidden reward.

    The learner-visible part (training scenes, demonstrations) and the oracle's part (the true
    reward, and the test scenes, whose Object shift would tell which object matters) go to
    separate artifacts so that the pipeline shows which stage may read which.
    """
    keys = (
        "seeds",
        "demos.per_scene",
        "demos.rationality",
        "demos.demonstrator",
        "scenes.test_per_shift",
        "scenes.sampled_set_size",
    )
    params = load_params(params_file, *keys, "groups", "domains")
    domains = domains_of(group, params["groups"], params["domains"], params_file)
    params.update(load_params(params_file, *(f"domains.{d}" for d in domains)))
    scene_rows: list[dict] = []
    test_rows: list[dict] = []
    demo_rows: list[dict] = []
    true_rows: list[dict] = []
    scenarios = []
    for domain, spec_file in _spec_files(params, domains, params_file):
        benchmark = load_benchmark(Path(spec_file))
        if benchmark.world.domain != domain:
            raise AlgaeError(
                f"{spec_file}: field 'domain' is '{benchmark.world.domain}', expected '{domain}'"
            )
        scenarios.append(benchmark)
    counts = (
        whole_number(params, "demos.per_scene", params_file, at_least=1),
        number(params, "demos.rationality", params_file, at_least=0),
        whole_number(params, "scenes.test_per_shift", params_file, at_least=1),
        whole_number(params, "scenes.sampled_set_size", params_file, at_least=1),
        demonstrator_of(params, params_file),
    )
    runs = [(b, seed) for b in scenarios for seed in seed_list(params, params_file)]

    def collect_run(run: tuple) -> Collected:
        benchmark, seed = run
        return collect(benchmark, seed, *counts)

    workers = workers_of(params_file)
    for (benchmark, seed), got in zip(
        runs, each_unit(runs, collect_run, "collect-demos", "run", workers), strict=True
    ):
        key = (benchmark.world.domain, benchmark.world.scenario, seed)
        for scene in got.scenes:
            (scene_rows if scene.split == "train" else test_rows).append(
                {
                    **key_columns(key),
                    "scene_id": scene.scene_id,
                    "split": scene.split,
                    "description": scene.to_json(),
                }
            )
        for demo_id, states in enumerate(got.demos):
            demo_rows += trajectory_rows(key, "train", "demo_id", demo_id, states)
        specs = [spec for spec, _ in benchmark.true_reward]
        true_rows += reward_rows(
            key, specs, [w for _, w in benchmark.true_reward], iterative=benchmark.iterative
        )
    prov = provenance("collect-demos", ",".join(domains), params)
    write_artifacts(
        [
            (demos_dir / "scenes.parquet", SCENES, build_table(SCENES, scene_rows), prov),
            (demos_dir / "demos.parquet", DEMOS, build_table(DEMOS, demo_rows), prov),
            (hidden, TRUE_REWARD, build_table(TRUE_REWARD, true_rows), prov),
            (test_scenes, SCENES, build_table(SCENES, test_rows), prov),
        ]
    )


def domains_of(group: str, groups: Any, domains: Any, params_file: Path) -> list[str]:
    """The domains that --group names: a group's list, or a single domain of `domains` (one
    can be run by hand without a group of its own)."""
    if isinstance(groups, dict) and group in groups:
        listed = groups[group]
        if not isinstance(listed, list) or not listed:
            raise AlgaeError(f"{params_file}: 'groups.{group}' should list domain names")
        return listed
    if isinstance(domains, dict) and group in domains:
        return [group]
    named = [
        f"{field}: {', '.join(map(str, listed)) if isinstance(listed, dict) else 'none'}"
        for field, listed in (("groups", groups), ("domains", domains))
    ]
    raise AlgaeError(
        f"{params_file}: --group '{group}' is neither a key of 'groups' nor a domain of "
        f"'domains' ({'; '.join(named)})"
    )


def _spec_files(params: dict, domains: list[str], params_file: Path):
    for domain in domains:
        files = params[f"domains.{domain}"]
        if not isinstance(files, list) or not files:
            raise AlgaeError(f"{params_file}: 'domains.{domain}' should list scene spec files")
        for spec_file in files:
            yield domain, spec_file

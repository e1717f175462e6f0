"""sanity: IRL and planning handed the TRUE feature set must recover the best behaviour.

This checks the learning machinery, not ALGAE: with the right features, the demonstrations'
MaxEnt weights should make the optimized trajectory (near) the best under the true reward.
The same weights scored under the Goal and Object shifts are the ceiling of any feature
learner with these demonstrations: where ALGAE falls short of it, its features are to blame;
where the ceiling itself is short, the weights from a few demonstrations are. It fits on the
demonstrations ALGAE fitted on (the training folder: the asked ones too), so that the gap
between the two is the features' alone.
"""

from __future__ import annotations

import functools
from pathlib import Path

import typer

from algae.algorithm import fit, optimize
from algae.artifact_rows import require_keys, scenes_by_key
from algae.artifacts import SCENES, TRUE_REWARD, read_artifact, write_json
from algae.errors import AlgaeError
from algae.params import number
from algae.results import mean_se
from algae.user.evaluation import Reward, evaluate_scene
from algae.user.oracle import score
from stages.shared.reading import read_asked, read_demos, read_rewards
from stages.shared.running import clear_errors, each_unit
from stages.shared.settings import PARAMS_OPTION, load_params, workers_of


@clear_errors
def sanity(
    demos_dirs: list[Path] = typer.Option(
        ...,
        "--demos",
        help="Training folders (collect-demos', or answer's with the asked demonstrations): "
        "the ceiling fits on every demonstration the learner had.",
    ),
    hidden: list[Path] = typer.Option(..., help="The matching HIDDEN true-reward files."),
    test_scenes: list[Path] = typer.Option(..., help="The matching HIDDEN test-scene files."),
    out: Path = typer.Option(Path("reports/sanity.json"), help="Output JSON report."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Fit IRL on the true features; report the normalized true reward of the optimized
    trajectory in each training scene and, per shift, mean (se) across seeds in the test
    scenes, as Table 1 averages them."""
    if not len(demos_dirs) == len(hidden) == len(test_scenes):
        raise AlgaeError(
            "sanity: give one --hidden and one --test-scenes file for every --demos folder"
        )
    l2 = number(load_params(params_file, "irl.l2"), "irl.l2", params_file, at_least=0)
    workers = workers_of(params_file)
    report: dict[str, dict] = {}
    for demos_dir, hidden_file, tests_file in zip(demos_dirs, hidden, test_scenes, strict=True):
        scenes, demos = read_demos(demos_dir)
        asked = read_asked(demos_dir, scenes)
        truth = read_rewards(hidden_file, TRUE_REWARD, scenes)
        tests = scenes_by_key(read_artifact(tests_file, SCENES), str(tests_file))
        require_keys(scenes, tests, str(tests_file), "test scenes")
        shifted: dict[tuple[str, str, str], dict[int, list[float]]] = {}
        runs = [
            (key[2], by_id["train"], demos[key], asked[key], truth[key], tests[key])
            for key, by_id in scenes.items()
        ]
        ceilings = each_unit(runs, functools.partial(_ceiling, l2), "sanity", "run", workers)
        for key, (value, tested) in zip(scenes, ceilings, strict=True):
            domain, scenario, seed = key
            entry = report.setdefault(domain, {"by_scenario": {}, "seeds": []})
            entry["by_scenario"].setdefault(scenario, {})[str(seed)] = round(value, 6)
            if seed not in entry["seeds"]:
                entry["seeds"].append(seed)
            for split, normalized in tested:
                per_seed = shifted.setdefault((domain, scenario, split), {})
                per_seed.setdefault(seed, []).append(normalized)
        for (domain, scenario, split), per_seed in shifted.items():
            means = {seed: sum(v) / len(v) for seed, v in sorted(per_seed.items())}
            ceiling = report[domain].setdefault("under_shifts", {}).setdefault(scenario, {})
            ceiling[split] = mean_se(list(means.values()))
            seeds = report[domain].setdefault("per_seed_under_shifts", {}).setdefault(scenario, {})
            seeds[split] = {str(seed): round(mean, 6) for seed, mean in means.items()}
    for entry in report.values():
        values = [v for by_seed in entry["by_scenario"].values() for v in by_seed.values()]
        entry["min_normalized_reward"] = min(values)
    write_json(out, report)


def _ceiling(l2: float, run: tuple) -> tuple[float, list[tuple[str, float]]]:
    """One run's true-feature fit: its training-scene score and (split, score) per test scene."""
    seed, train, demos, asked, true, tests = run
    reward = true.terms
    result = fit(train, demos, true.features, l2, asked)
    best = optimize(train, true.features, result.weights, demos=demos)
    fitted = [Reward("True-Features", 0, true.features, result.weights)]
    tested = []
    for scene in tests.values():
        (got,) = evaluate_scene(scene, reward, fitted, seed)
        tested.append((scene.split, got.normalized_reward))
    return score(train, best.states, reward), tested

"""sanity: IRL and planning handed the TRUE feature set must recover the best behaviour.

This checks the learning machinery, not ALGAE: with the right features, the demonstrations'
MaxEnt weights should make the optimized trajectory (near) the best under the true reward.
"""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifacts import TRUE_REWARD, write_json
from algae.errors import AlgaeError
from algae.pipeline import fit, optimize, score
from stages.common import (
    PARAMS_OPTION,
    clear_errors,
    load_params,
    number,
    read_demos,
    read_rewards,
)


@clear_errors
def sanity(
    demos_dirs: list[Path] = typer.Option(..., "--demos", help="collect-demos folders."),
    hidden: list[Path] = typer.Option(..., help="The matching HIDDEN true-reward files."),
    out: Path = typer.Option(Path("reports/sanity.json"), help="Output JSON report."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Fit IRL on the true features, optimize, and report the normalized true reward."""
    if len(demos_dirs) != len(hidden):
        raise AlgaeError("sanity: give one --hidden file for every --demos folder")
    l2 = number(load_params(params_file, "irl.l2"), "irl.l2", params_file)
    report: dict[str, dict] = {}
    for demos_dir, hidden_file in zip(demos_dirs, hidden, strict=True):
        scenes, demos = read_demos(demos_dir)
        truth = read_rewards(hidden_file, TRUE_REWARD, scenes)
        for key, by_id in scenes.items():
            domain, scenario, seed = key
            train, true = by_id["train"], truth[key]
            result = fit(train, demos[key], true.features, l2)
            best = optimize(train, true.features, result.weights)
            value = score(train, best.states, list(zip(true.features, true.weights, strict=True)))
            entry = report.setdefault(domain, {"by_scenario": {}, "seeds": []})
            entry["by_scenario"].setdefault(scenario, {})[str(seed)] = round(value, 6)
            if seed not in entry["seeds"]:
                entry["seeds"].append(seed)
    for entry in report.values():
        values = [v for by_seed in entry["by_scenario"].values() for v in by_seed.values()]
        entry["min_normalized_reward"] = min(values)
    write_json(out, report)

"""summarize: what the loop learned from demonstrations that come with no hidden reward."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import require_keys
from algae.artifacts import VALIDATION, WEIGHTS, read_artifact, write_files
from algae.errors import AlgaeError
from algae.protocol import contrast_demo
from algae.results import learned_reward_markdown, validation_caption
from stages.shared.reading import read_demos, read_plans, read_rewards
from stages.shared.running import clear_errors


@clear_errors
def summarize(
    demos_dir: Path = typer.Option(..., "--demos", help="The import-demos output folder."),
    weights: list[Path] = typer.Option(..., help="fit-irl weights, iterations 0..K in order."),
    validation: list[Path] = typer.Option(..., help="validate outputs, iterations 0..K."),
    optimized: list[Path] = typer.Option(..., help="optimize outputs, iterations 0..K."),
    out: Path = typer.Option(..., help="Output folder: learned_reward.md and figures."),
) -> None:
    """Per scene: learned_reward_*.md (features, weights and the validation per iteration) and
    a figure of a demonstration beside each iteration's optimized trajectory. Nothing here
    scores against a true reward: a recording has none, so this is what there is to inspect."""
    if not len(weights) == len(validation) == len(optimized):
        raise AlgaeError(
            "summarize: give one --weights, --validation and --optimized per iteration "
            f"(got {len(weights)}, {len(validation)}, {len(optimized)})"
        )
    scenes, demos = read_demos(demos_dir)
    rewards = [read_rewards(path, WEIGHTS, scenes) for path in weights]
    checks = []
    for path in validation:
        rows = {
            (r["domain"], r["scenario"], r["seed"]): r
            for r in read_artifact(path, VALIDATION).to_pylist()
        }
        require_keys(scenes, rows, str(path), "validation")
        checks.append(rows)
    plans = [read_plans(p, scenes) for p in optimized]
    from algae.figures import png_bytes, training_scene_figure  # matplotlib only here

    outputs: dict[Path, str | bytes] = {}  # all made before any is written
    for key, by_id in scenes.items():
        domain, scenario, seed = key
        name = f"{domain}_{scenario}_seed{seed}"
        page = learned_reward_markdown(
            scenario, len(demos[key]), [r[key] for r in rewards], [c[key] for c in checks]
        )
        outputs[out / f"learned_reward_{name}.md"] = page
        demo = demos[key][contrast_demo(len(demos[key]), seed, 0, scenario)]
        figure = training_scene_figure(
            by_id["train"],
            demo,
            [next(iter(p[key].values())) for p in plans],
            [validation_caption(c[key]) for c in checks],
        )
        outputs[out / f"train_{name}.png"] = png_bytes(figure)
    write_files(outputs)

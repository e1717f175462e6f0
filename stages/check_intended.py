"""check-intended: whether the loop on recordings found what their demonstrators wanted."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifacts import WEIGHTS, write_files
from algae.intended import found_markdown, read_intended, require_intended, stand_ins_of
from stages.shared.reading import read_demos, read_rewards
from stages.shared.running import clear_errors
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params


@clear_errors
def check_intended(
    intended: Path = typer.Option(..., help="What each scenario's demonstrator wanted (YAML)."),
    demos_dir: Path = typer.Option(..., "--demos", help="The import-demos output folder."),
    weights: list[Path] = typer.Option(..., help="fit-irl weights, iterations 0..K in order."),
    out: Path = typer.Option(..., help="Output: a markdown table."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Per run, the iteration whose reward first holds an intended feature with its sign.

    This runs after the loop and reads the recording author's statement of the preference,
    which no learning stage sees; it judges and changes nothing. A feature of another name
    that means an accepted one on every trajectory of the run's scene counts, apart, as a
    stand-in (algae/intended.py); synthesized features run in the sandbox for it."""
    configure_sandbox(load_params(params_file, "sandbox")["sandbox"])
    wanted = read_intended(intended)
    scenes, _ = read_demos(demos_dir)
    require_intended(scenes, wanted, intended)
    rewards = [read_rewards(path, WEIGHTS, scenes) for path in weights]
    runs = {key: [r[key] for r in rewards] for key in scenes}
    stand_ins = {
        key: stand_ins_of(
            scenes[key]["train"],
            [spec for reward in run for spec in reward.features],
            wanted[key[1]],
        )
        for key, run in runs.items()
    }
    page = found_markdown(runs, wanted, stand_ins=stand_ins)
    write_files({out: page})
    typer.echo(page, err=True)

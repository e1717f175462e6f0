"""check-intended: whether the loop on recordings found what their demonstrators wanted."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifacts import WEIGHTS, write_files
from algae.intended import found_markdown, read_intended, require_intended
from stages.shared.reading import read_demos, read_rewards
from stages.shared.running import clear_errors


@clear_errors
def check_intended(
    intended: Path = typer.Option(..., help="What each scenario's demonstrator wanted (YAML)."),
    demos_dir: Path = typer.Option(..., "--demos", help="The import-demos output folder."),
    weights: list[Path] = typer.Option(..., help="fit-irl weights, iterations 0..K in order."),
    out: Path = typer.Option(..., help="Output: a markdown table."),
) -> None:
    """Per run, the iteration whose reward first holds an intended feature with its sign.

    This runs after the loop and reads the recording author's statement of the preference,
    which no learning stage sees; it judges and changes nothing."""
    wanted = read_intended(intended)
    scenes, _ = read_demos(demos_dir)
    require_intended(scenes, wanted, intended)
    rewards = [read_rewards(path, WEIGHTS, scenes) for path in weights]
    runs = {key: [r[key] for r in rewards] for key in scenes}
    page = found_markdown(runs, wanted)
    write_files({out: page})
    typer.echo(page, err=True)

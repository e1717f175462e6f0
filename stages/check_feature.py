"""check-feature: the sandbox's verdict on a feature file, as a command for users."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.errors import AlgaeError
from algae.lm.queries import check_code_on_scene
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes
from stages.shared.running import clear_errors
from stages.shared.settings import PARAMS_OPTION, configure_sandbox, load_params


@clear_errors
def check_feature(
    code_file: Path = typer.Argument(..., help="A Python file defining feature(states, scene)."),
    domain: str = typer.Option(..., help="Domain whose training scene to run it on."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Parse, check and run feature code in the sandbox; exit 0 if accepted, 1 if rejected.

    It runs on every trajectory of the domain's seed-0 training scene and must
    give one finite number per state that varies over the set.
    """
    params = load_params(params_file, "sandbox", f"domains.{domain}")
    configure_sandbox(params["sandbox"])
    if not code_file.exists():
        raise AlgaeError(f"{code_file}: file not found")
    specs = params[f"domains.{domain}"]
    if not isinstance(specs, list) or not specs:
        raise AlgaeError(f"{params_file}: field 'domains.{domain}' should list scene spec files")
    scene = sample_scenes(load_benchmark(Path(specs[0])), 0, 0)[0]
    reason = check_code_on_scene(code_file.read_text(), scene)
    if reason:
        typer.echo(f"rejected: {reason}")
        raise typer.Exit(1)
    typer.echo(f"accepted: varies over the {scene.domain}/{scene.scenario} trajectory set")

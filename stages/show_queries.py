"""show-queries: what a user is asked to demonstrate, in words and as a figure."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from algae.artifacts import QUERIES, read_artifact, write_files
from algae.domains import domain_for
from algae.domains.base import Scene
from stages.shared.running import clear_errors

#: How many of the close candidates a query figure shows (the likeliest first).
FIGURE_PLANS = 4


@clear_errors
def show_queries(
    queries: Path = typer.Option(..., help="An ask output (queries-R.parquet, round R)."),
    out: Path | None = typer.Option(
        None, help="Folder for one figure per query: the scene and each contender's plan."
    ),
) -> None:
    """Print, for every run that asks, the scene to demonstrate in (task, start, goal, every
    object with its colour and position) and why it asks; with --out, a figure of the scene
    with the trajectory each close candidate would have the robot take. A real user records one
    demonstration there (for Spot, `algae import-demos` reads it)."""
    rows = read_artifact(queries, QUERIES).to_pylist()
    if not rows:
        typer.echo(f"{queries}: no run asks for another demonstration")
    outputs: dict[Path, str | bytes] = {}
    for row in rows:
        scene = Scene.from_json(row["description"], f"{queries}: scene {row['scene_id']}")
        typer.echo(query_text(row, scene))
        if out is not None:
            from algae.figures import paths_figure, png_bytes  # matplotlib only here

            states = domain_for(scene.kind).trajectory_set(scene).states
            names = json.loads(row["contenders"])
            plans = list(zip(names, json.loads(row["plans"]), strict=True))[:FIGURE_PLANS]
            panels = [
                (states[i], f"if {name} matters", f"C{k}")  # matplotlib's colour cycle
                for k, (name, i) in enumerate(plans)
            ]
            title = (
                f"{row['domain']} / {row['scenario']} seed {row['seed']}: {row['scene_id']}, the "
                f"plans of the {len(plans)} likeliest of {len(names)} close candidates"
            )
            name = f"query_{row['domain']}_{row['scenario']}_seed{row['seed']}.png"
            outputs[out / name.replace("+", "_")] = png_bytes(
                paths_figure(scene, panels, title, "the first plan")
            )
    write_files(outputs)


def query_text(row: dict, scene: Scene) -> str:
    """The request to a user, in words."""

    def at(values) -> str:
        return "(" + ", ".join(f"{v:.3g}" for v in values) + ")"

    lines = [
        f"{row['domain']}/{row['scenario']} seed {row['seed']}: please demonstrate once in "
        f"scene {row['scene_id']}",
        f"  task: {scene.task}",
        f"  start: {at(scene.start)}   goal: {at(scene.goal)}",
        *(f"  {o.type} ({o.color}) at {at(o.position)}" for o in scene.objects),
        f"  why: the demonstrations so far fit {row['best']} and {row['rival']} almost alike "
        f"(a lead of {row['margin']:.2f} nats, standard error {row['standard_error']:.2f}); "
        f"a demonstration here tells about "
        f"{row['information']:.2f} nats of which matters",
    ]
    for name in ("start_joints", "goal_joints", "start_pose", "goal_pose"):
        if name in scene.layout:
            lines.append(f"  {name.replace('_', ' ')}: {at(scene.layout[name])}")
    return "\n".join(lines)

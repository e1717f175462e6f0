"""Render the prompt templates in prompts/ from a scene, trajectories and features."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from string import Template

import numpy as np

from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec

QUERIES = ("propose", "synthesize", "lm_feature", "lm_reward")
FAMILIES = {"grid": "grid", "arm": "arm", "mobile": "mobile"}


@dataclass(frozen=True)
class Prompt:
    """A rendered query: the system text and the first user message."""

    query: str
    system: str
    user: str


def load_template(prompts_dir: Path, scene_kind: str, query: str) -> tuple[str, str]:
    """(system, user) template texts for a domain kind and query."""
    if query not in QUERIES or scene_kind not in FAMILIES:
        raise AlgaeError(f"no prompt for query '{query}' in domain kind '{scene_kind}'")
    path = Path(prompts_dir) / FAMILIES[scene_kind] / f"{query}.md"
    if not path.exists():
        raise AlgaeError(f"{path}: prompt template not found")
    system, sep, user = path.read_text().partition("\n---\n")
    if not sep:
        raise AlgaeError(f"{path}: expected a system part, a line '---', then the user part")
    return system.strip(), user.strip()


def render(prompts_dir: Path, scene_kind: str, query: str, **fields: str) -> Prompt:
    system, user = load_template(prompts_dir, scene_kind, query)
    try:
        return Prompt(query, Template(system).substitute(fields), Template(user).substitute(fields))
    except KeyError as exc:
        raise AlgaeError(
            f"{prompts_dir}/{FAMILIES[scene_kind]}/{query}.md: field {exc} has no value"
        ) from None


def format_point(values: Sequence[float], exact_integers: bool) -> str:
    """(2, 3) for grid cells; 4 decimals (0.1 mm) for continuous coordinates."""
    if exact_integers:
        return "(" + ", ".join(str(round(v)) for v in values) + ")"
    return "[" + ", ".join(f"{v:.4f}".rstrip("0").rstrip(".") for v in values) + "]"


def format_trajectory(states: np.ndarray, scene: Scene) -> str:
    """A grid path on one line; continuous states one per line with their index."""
    if scene.kind == "grid":
        return " -> ".join(format_point(s, True) for s in states)
    return "\n".join(f"{t}: {format_point(s, False)}" for t, s in enumerate(states))


def format_objects(scene: Scene) -> str:
    exact = scene.kind == "grid"
    return "\n".join(
        f"- {o.type} ({o.color}) at {format_point(o.position, exact)}" for o in scene.objects
    )


def format_features(specs: Sequence[FeatureSpec], descriptions: Sequence[str]) -> str:
    if not specs:
        return "(nothing yet)"
    return "\n".join(f"- {s.name}: {d}" for s, d in zip(specs, descriptions, strict=True))


def scene_fields(scene: Scene, n_states: int) -> dict[str, str]:
    """The fields every query of a scene shares."""
    exact = scene.kind == "grid"
    return {
        "task": scene.task,
        "objects": format_objects(scene),
        "start": format_point(scene.start, exact),
        "goal": format_point(scene.goal, exact),
        "n_states": str(n_states),
        "width": str(scene.layout.get("width", "")),
        "height": str(scene.layout.get("height", "")),
        "scene_json": json.dumps(scene.public_dict(), sort_keys=True),
    }


def propose_prompt(
    prompts_dir: Path,
    scene: Scene,
    demo: np.ndarray,
    best: np.ndarray,
    known: Sequence[FeatureSpec],
    descriptions: Sequence[str],
) -> Prompt:
    return render(
        prompts_dir,
        scene.kind,
        "propose",
        **scene_fields(scene, len(demo)),
        known_features=format_features(known, descriptions),
        demonstration=format_trajectory(demo, scene),
        current_best=format_trajectory(best, scene),
    )


def synthesize_prompt(prompts_dir: Path, scene: Scene, name: str, description: str) -> Prompt:
    return render(
        prompts_dir,
        scene.kind,
        "synthesize",
        **scene_fields(scene, 0),
        name=name,
        description=description,
    )

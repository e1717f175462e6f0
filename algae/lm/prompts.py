"""Render the prompt templates in prompts/ from a scene, trajectories and features."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from string import Template

import numpy as np

from algae.domains.base import Scene
from algae.domains.jaco_states import EE_POSITION, EE_ROTATION
from algae.errors import AlgaeError
from algae.features.codecheck import allowed_api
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
    """A grid path on one line; continuous states one per line with their index: the arm's as
    what a person would look at (`arm_waypoints`), the others' as their numbers."""
    if scene.kind == "grid":
        return " -> ".join(format_point(s, True) for s in states)
    if scene.kind == "arm":
        return arm_waypoints(states, scene)
    return "\n".join(f"{t}: {format_point(s, False)}" for t, s in enumerate(states))


def arm_waypoints(states: np.ndarray, scene: Scene) -> str:
    """The arm's states as a person would read them, not as their 97 numbers (over 8,000
    tokens for two trajectories, which local models refuse): a header naming the columns,
    then per waypoint where the cup is (mm), how far each of its axes points up (the end
    effector's rotation matrix's last row, to 0.01), and its distance to each object (cm).
    The state's full layout is in the synthesize prompt, where the code needs it."""
    labels = object_labels(scene)
    header = (
        "(waypoint: the cup's x y z | how far its x, y and z axes point up | its distance to "
        + ", ".join(labels)
        + ")"
    )
    rows = [header]
    for t, state in enumerate(states):
        hand = state[EE_POSITION]
        up = state[EE_ROTATION][6:9]
        away = [np.linalg.norm(hand - np.asarray(o.position, dtype=float)) for o in scene.objects]
        rows.append(f"{t}: {_numbers(hand, 3)} | {_numbers(up, 2)} | {_numbers(away, 2)}")
    return "\n".join(rows)


def _numbers(values, decimals: int) -> str:
    """Numbers to `decimals` places, without trailing zeros, separated by spaces."""
    return " ".join(_trimmed(f"{float(v):.{decimals}f}") for v in values)


def _trimmed(text: str) -> str:
    text = text.rstrip("0").rstrip(".") if "." in text else text
    return "0" if text in ("-0", "") else text


def object_labels(scene: Scene) -> list[str]:
    """Each object's type, numbered in the scene's order where several share one."""
    types = [o.type for o in scene.objects]
    seen: dict[str, int] = {}
    labels = []
    for kind in types:
        seen[kind] = seen.get(kind, 0) + 1
        labels.append(f"{kind} {seen[kind]}" if types.count(kind) > 1 else kind)
    return labels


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
        allowed_api=allowed_api(),
    )

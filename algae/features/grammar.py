"""The offline backend's candidate features: a typed grammar of (relation x object type).

Candidates come from the learner-visible scene alone (the object types present), never from
the hidden reward. Each candidate also has source code implementing it as a
`feature(states, scene)` function, so the offline backend's features take the same path
through parsing, the static checks and the sandbox as a language model's.
"""

from __future__ import annotations

from algae.domains.base import Scene
from algae.features.spec import FeatureSpec

GRID_RADII = (1.5, 2.5)


def grid_candidates(scene: Scene) -> list[FeatureSpec]:
    """Every grid vocabulary feature over the scene's object types, in a fixed order."""
    out: list[FeatureSpec] = []
    for object_type in scene.object_types():
        count = sum(o.type == object_type for o in scene.objects)
        out.append(FeatureSpec("distance", object_type))
        if count > 1:
            out.append(FeatureSpec("nearest_distance", object_type))
        out += [FeatureSpec("proximity", object_type, r) for r in GRID_RADII]
        out.append(FeatureSpec("on", object_type))
    return out


_TARGETS = """    targets = np.array(
        [o["position"] for o in scene["objects"] if o["type"] == {object!r}], dtype=float
    )
"""
_GOAL = """    targets = np.array([scene["goal"]], dtype=float)
"""
_DISTANCES = """    d = np.linalg.norm(states[:, None, :] - targets[None, :, :], axis=-1)
"""

_RESULT = {
    "distance": "    return d.mean(axis=1)\n",
    "nearest_distance": "    return d.min(axis=1)\n",
    "proximity": "    return np.maximum(0.0, {radius!r} - d.min(axis=1))\n",
    "on": "    return (d.min(axis=1) < 0.5).astype(float)\n",
}


def grid_code(spec: FeatureSpec, description: str) -> str:
    """Source of `feature(states, scene)` computing a grid vocabulary feature."""
    targets = _GOAL if spec.object == "goal" else _TARGETS.format(object=spec.object)
    body = targets + _DISTANCES + _RESULT[spec.kind].format(radius=spec.radius)
    header = f'import numpy as np\n\n\ndef feature(states, scene):\n    """{description}."""\n'
    return header + body

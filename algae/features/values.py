"""Feature values at states, whether the feature is vocabulary or synthesized code.

Synthesized code runs only in the sandbox. Results are memoized per (code, scene, states) for
the life of the process, since a stage evaluates the same feature on the same trajectory set
several times (fitting, planning, validation) and each sandbox start costs ~0.2 s.
"""

from __future__ import annotations

import hashlib

import numpy as np

from algae.domains.base import Domain, Scene
from algae.features.spec import CODE, COORDINATE, FeatureSpec
from algae.sandbox import SandboxLimits, run_feature_code

_limits = SandboxLimits()
_memo: dict[str, np.ndarray] = {}


def use_sandbox_limits(limits: SandboxLimits) -> None:
    """Set the limits (and isolation) that synthesized features run under in this process."""
    global _limits
    _limits = limits


def sandbox_limits() -> SandboxLimits:
    return _limits


def scene_for_code(scene: Scene) -> dict:
    """The scene as the generated code sees it: the public description (no identifiers)."""
    return scene.public_dict()


def state_values(domain: Domain, scene: Scene, states: np.ndarray, spec: FeatureSpec) -> np.ndarray:
    """A feature at every state: (..., horizon, state_dim) -> (..., horizon)."""
    if spec.kind == COORDINATE:
        # Full-State: one raw state number at one time step, zero at every other step.
        values = np.zeros(states.shape[:-1])
        values[..., spec.step] = states[..., spec.step, spec.index]
        return values
    if spec.kind != CODE:
        return domain.state_features(scene, states, spec)
    return code_values(spec.code or "", [(scene, states)])[0]


def code_values(code: str, inputs: list[tuple[Scene, np.ndarray]]) -> list[np.ndarray]:
    """Run one code feature on several (scene, states) inputs in a single sandbox process."""
    keys = [_memo_key(code, scene, states) for scene, states in inputs]
    todo = [i for i, key in enumerate(keys) if key not in _memo]
    if todo:
        flat = [
            (inputs[i][1].reshape(-1, inputs[i][1].shape[-1]), scene_for_code(inputs[i][0]))
            for i in todo
        ]
        for i, values in zip(todo, run_feature_code(code, flat, _limits), strict=True):
            _memo[keys[i]] = values.reshape(inputs[i][1].shape[:-1])
    return [_memo[key] for key in keys]


def _memo_key(code: str, scene: Scene, states: np.ndarray) -> str:
    digest = hashlib.sha256(code.encode())
    digest.update(scene.to_json().encode())
    digest.update(str(states.shape).encode())
    digest.update(np.ascontiguousarray(states, dtype=float).tobytes())
    return digest.hexdigest()

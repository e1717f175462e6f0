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
from algae.sandbox import CodeRejected, SandboxLimits, run_feature_jobs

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


def prefetch(scene: Scene, states: np.ndarray, specs) -> None:
    """Evaluate every code feature of a set on the same states in one sandbox process; a
    failure is left for state_values to raise, with its reason."""
    codes = sorted({s.code for s in specs if s.kind == CODE and s.code})
    if len(codes) > 1:
        code_values_many([(code, [(scene, states)]) for code in codes])


def code_values(code: str, inputs: list[tuple[Scene, np.ndarray]]) -> list[np.ndarray]:
    """Run one code feature on several (scene, states) inputs; raises CodeRejected."""
    (result,) = code_values_many([(code, inputs)])
    if isinstance(result, CodeRejected):
        raise result
    return result


def code_values_many(
    jobs: list[tuple[str, list[tuple[Scene, np.ndarray]]]],
) -> list[list[np.ndarray] | CodeRejected]:
    """Several code features, each on its (scene, states) inputs, in ONE sandbox process."""
    keys = [[_memo_key(code, scene, states) for scene, states in inputs] for code, inputs in jobs]
    todo = [
        (j, [i for i, key in enumerate(job_keys) if key not in _memo])
        for j, job_keys in enumerate(keys)
    ]
    todo = [(j, missing) for j, missing in todo if missing]
    failed: dict[int, CodeRejected] = {}
    if todo:
        sandbox_jobs = [
            (
                jobs[j][0],
                [
                    (
                        jobs[j][1][i][1].reshape(-1, jobs[j][1][i][1].shape[-1]),
                        scene_for_code(jobs[j][1][i][0]),
                    )
                    for i in missing
                ],
            )
            for j, missing in todo
        ]
        for (j, missing), result in zip(todo, run_feature_jobs(sandbox_jobs, _limits), strict=True):
            if isinstance(result, CodeRejected):
                failed[j] = result
                continue
            for i, values in zip(missing, result, strict=True):
                _memo[keys[j][i]] = values.reshape(jobs[j][1][i][1].shape[:-1])
    return [failed[j] if j in failed else [_memo[k] for k in keys[j]] for j in range(len(jobs))]


def _memo_key(code: str, scene: Scene, states: np.ndarray) -> str:
    digest = hashlib.sha256(code.encode())
    digest.update(scene.to_json().encode())
    digest.update(str(states.shape).encode())
    digest.update(np.ascontiguousarray(states, dtype=float).tobytes())
    return digest.hexdigest()

"""Conversions between artifact tables and the library's objects, one (scenario, seed) at a time.

Stages stay thin by calling these: a table in, typed groups out, and rows back for writing.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import pyarrow as pa

from algae.artifacts import group_rows
from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec

Key = tuple[str, str, int]  # (domain, scenario, seed)


@dataclass(frozen=True)
class LearnedReward:
    features: tuple[FeatureSpec, ...]
    descriptions: tuple[str, ...]
    weights: np.ndarray
    log_likelihood: float
    converged: bool

    @property
    def terms(self) -> list[tuple[FeatureSpec, float]]:
        """(feature, weight) pairs: the reward as the oracle's scoring and sampling take it."""
        return list(zip(self.features, self.weights, strict=True))


def scenes_by_key(table: pa.Table, where: str) -> dict[Key, dict[str, Scene]]:
    """Scenes grouped by (domain, scenario, seed), then by scene id."""
    out: dict[Key, dict[str, Scene]] = {}
    for row in table.to_pylist():
        key = (row["domain"], row["scenario"], row["seed"])
        scene = Scene.from_json(row["description"], f"{where}: scene {row['scene_id']}")
        try:
            domain_for(scene.kind)
        except AlgaeError as exc:
            raise AlgaeError(
                f"{where}: column 'description' of {key[1]}/seed {key[2]}: {exc}"
            ) from None
        out.setdefault(key, {})[row["scene_id"]] = scene
    return out


def trajectories_by_key(table: pa.Table, where: str) -> dict[Key, dict[int, np.ndarray]]:
    """Trajectories (demo_id or traj_index -> (horizon, state_dim)) grouped by key."""
    id_column = "demo_id" if "demo_id" in table.column_names else "traj_index"
    out: dict[Key, dict[int, np.ndarray]] = {}
    for (domain, scenario, seed, ident), rows in group_rows(
        table, ("domain", "scenario", "seed", id_column)
    ).items():
        rows = sorted(rows, key=lambda r: r["t"])
        if [r["t"] for r in rows] != list(range(len(rows))):
            raise AlgaeError(f"{where}: {id_column} {ident} of {scenario}/{seed} has gaps in 't'")
        lengths = {len(r["state"]) for r in rows}
        if len(lengths) != 1:
            raise AlgaeError(
                f"{where}: column 'state' of {scenario}/{seed} {id_column} {ident} mixes "
                f"lengths {sorted(lengths)}; every state of a domain has the same length"
            )
        out.setdefault((domain, scenario, seed), {})[ident] = np.array(
            [r["state"] for r in rows], dtype=float
        )
    return out


def key_columns(key: Key) -> dict:
    """The domain, scenario and seed columns every artifact row carries."""
    domain, scenario, seed = key
    return {"domain": domain, "scenario": scenario, "seed": seed}


def trajectory_rows(
    key: Key, scene_id: str, ident_name: str, ident: int, states: np.ndarray, **extra
) -> list[dict]:
    """One row per state of a trajectory, with the key columns filled in."""
    return [
        {
            **key_columns(key),
            "scene_id": scene_id,
            ident_name: ident,
            "t": t,
            "state": [float(v) for v in state],
            **extra,
        }
        for t, state in enumerate(states)
    ]


def rewards_by_key(table: pa.Table, where: str) -> dict[Key, LearnedReward]:
    """Weights tables (learned or true) grouped by key, features in file order."""
    out: dict[Key, LearnedReward] = {}
    for key, rows in group_rows(table, ("domain", "scenario", "seed")).items():
        specs = []
        for row in rows:
            try:
                specs.append(FeatureSpec.from_json(row["spec"]))
            except (ValueError, AlgaeError) as exc:
                raise AlgaeError(f"{where}: column 'spec' of {row['feature']}: {exc}") from None
        out[key] = LearnedReward(
            features=tuple(specs),
            descriptions=tuple(
                row.get("description", spec.name) for row, spec in zip(rows, specs, strict=True)
            ),
            weights=np.array([row.get("weight", np.nan) for row in rows], dtype=float),
            log_likelihood=float(rows[0].get("log_likelihood", np.nan)),
            converged=bool(rows[0].get("converged", True)),
        )
    return out


def reward_rows(
    key: Key, features: Sequence[FeatureSpec], weights: Iterable[float], **extra
) -> list[dict]:
    return [
        {
            **key_columns(key),
            "feature": spec.name,
            "spec": spec.to_json(),
            "weight": float(w),
            **{k: (v[i] if isinstance(v, tuple) else v) for k, v in extra.items()},
        }
        for i, (spec, w) in enumerate(zip(features, weights, strict=True))
    ]


def require_keys(needed: Iterable[Key], available: Collection, where: str, what: str) -> None:
    """Fail clearly when one artifact lacks a (scenario, seed) that another one has."""
    missing = [k for k in needed if k not in available]
    if missing:
        raise AlgaeError(
            f"{where}: no {what} for {', '.join(f'{k[1]}/seed {k[2]}' for k in missing)}"
        )


def lm_record_row(key: Key, iteration: int, query: str, outcome, backend_identity: dict) -> dict:
    """One LM_RECORDS row from a query's Outcome (algae.lm.queries)."""
    import json

    sent, received = outcome.tokens()
    return {
        **key_columns(key),
        "iteration": iteration,
        "query": query,
        "status": outcome.status,
        "reason": outcome.reason,
        "name": outcome.name,
        "description": outcome.description,
        "confidence": float(outcome.confidence),
        "code": outcome.code,
        "backend": json.dumps(backend_identity, sort_keys=True),
        "exchanges": outcome.exchanges_json(),
        "input_tokens": sent,
        "output_tokens": received,
        "n_exchanges": len(outcome.exchanges),
    }


def feature_rows(
    key: Key, features: Sequence[FeatureSpec], descriptions: Sequence[str], added_in: Sequence[int]
) -> list[dict]:
    return [
        {
            **key_columns(key),
            "feature": spec.name,
            "spec": spec.to_json(),
            "description": description,
            "added_in": int(when),
        }
        for spec, description, when in zip(features, descriptions, added_in, strict=True)
    ]

"""What a stage reads from params.yaml: its fields, each one required and checked, the learner's
initial features, the sandbox's limits and where the runs go."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer
import yaml

from algae.errors import AlgaeError
from algae.params import number, whole_number
from algae.workers import Workers

PARAMS_OPTION = typer.Option(Path("params.yaml"), "--params", help="The pipeline's params file.")


def load_params(path: Path, *keys: str) -> dict[str, Any]:
    """The values of dotted keys (e.g. 'irl.l2') from a params file, each one required."""
    path = Path(path)
    if not path.exists():
        raise AlgaeError(f"{path}: params file not found")
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as exc:
        raise AlgaeError(f"{path}: not valid YAML: {exc}") from None
    values = {}
    for key in keys:
        node: Any = data
        for part in key.split("."):
            if not isinstance(node, dict) or part not in node:
                raise AlgaeError(f"{path}: missing field '{key}'")
            node = node[part]
        values[key] = node
    return values


def initial_features(params: dict[str, Any], params_file: Path) -> list:
    """params.yaml `features.initial`: the learner's starting features, at least one name."""
    from algae.features.spec import parse_name

    names = params["features.initial"]
    if not isinstance(names, list) or not names or not all(isinstance(n, str) for n in names):
        raise AlgaeError(
            f"{params_file}: field 'features.initial' should list feature names such as "
            f"'distance(goal)', got {names!r}"
        )
    return [parse_name(name, f"{params_file}: features.initial") for name in names]


def answers_as_asked(params: dict[str, Any]) -> dict[str, Any]:
    """The params as the answers they lead to: a replay counts as the backend it replays, and
    neither where the cache folder sits nor how many questions are in flight at once changes
    an answer. So a replay of a shared cache, or a concurrent run, writes the artifacts of
    the serial live run, byte for byte."""
    lm = params.get("lm")
    if not isinstance(lm, dict):
        return params
    lm = {k: v for k, v in lm.items() if k not in ("cache", "replay_of", "concurrency")}
    if params["lm"].get("backend") == "replay":
        lm["backend"] = params["lm"].get("replay_of")
    return {**params, "lm": lm}


def configure_sandbox(section: dict) -> None:
    """Put a runner with params.yaml's `sandbox` limits in charge of the stage's synthesized
    features (algae/features/values.py), keeping their counts in the folder `cache` names (if
    it names one) for the stages after it, beside the sampled trajectory sets of the
    learner's scenes (algae/domains/base.py, `keep_sets_in`)."""
    from algae.domains.base import keep_sets_in
    from algae.features.values import CodeFeatureRunner, put_in_charge
    from algae.sandbox import ISOLATIONS, SandboxLimits
    from algae.store import ArrayStore

    where = Path("params: sandbox")
    fields = {"cpu_seconds", "wall_seconds", "memory_mb", "isolation"}
    if not isinstance(section, dict) or not fields <= set(section):
        raise AlgaeError(f"{where} needs {', '.join(sorted(fields))}")
    if section["isolation"] not in ISOLATIONS:
        raise AlgaeError(
            f"{where}: field 'isolation' is {section['isolation']!r}, expected one of "
            f"{', '.join(ISOLATIONS)}"
        )
    limits = SandboxLimits(
        cpu_seconds=whole_number(section, "cpu_seconds", where, at_least=1),
        wall_seconds=number(section, "wall_seconds", where, at_least=0.1),
        # below ~256 MB the sandbox's Python cannot even import numpy
        memory_bytes=whole_number(section, "memory_mb", where, at_least=256) << 20,
        isolation=section["isolation"],
        feature_seconds=number(section, "feature_seconds", where, at_least=0.01)
        if "feature_seconds" in section
        else SandboxLimits.feature_seconds,
    )
    folder = sandbox_cache_folder(section, where)
    store = None if folder is None else ArrayStore(folder)
    put_in_charge(CodeFeatureRunner(limits, store))
    keep_sets_in(store)


def sandbox_cache_folder(section: Any, where: Path | str) -> Path | None:
    """params.yaml's `sandbox.cache`: the folder that keeps synthesized features' counts for
    the stages after the one that made them, or None where it names none (missing or "")."""
    folder = section.get("cache") if isinstance(section, dict) else None
    if not folder:
        return None
    if not isinstance(folder, str):
        raise AlgaeError(f"{where}: field 'cache' is {folder!r}, expected a folder")
    return Path(folder)


def workers_of(params_file: Path) -> Workers:
    """params.yaml `workers` (optional; 'auto', the default, is the cores this process may
    use; 'ray' a Ray cluster): where a stage runs its runs. Not a DVC param of any stage: the
    results are those of a serial run whatever it is, so changing it reruns nothing."""
    from algae.workers import worker_count

    path = Path(params_file)
    data = yaml.safe_load(path.read_text()) if path.exists() else None
    value = data.get("workers", "auto") if isinstance(data, dict) else "auto"
    return worker_count(value, str(path))

"""init-features: the learner's starting feature set (features.initial) for every scenario."""

from __future__ import annotations

from pathlib import Path

import typer

from algae.artifact_rows import feature_rows
from algae.artifacts import FEATURES, build_table, write_artifact
from algae.domains import domain_for
from stages.shared.reading import read_demos
from stages.shared.running import clear_errors, provenance
from stages.shared.settings import PARAMS_OPTION, initial_features, load_params


@clear_errors
def init_features(
    demos_dir: Path = typer.Option(..., "--demos", help="The collect-demos output folder."),
    out: Path = typer.Option(..., help="Output features file (iteration 0)."),
    params_file: Path = PARAMS_OPTION,
) -> None:
    """Write φ⁰ (by default: distance to the goal) for every scenario and seed."""
    params = load_params(params_file, "features.initial")
    specs = initial_features(params, params_file)
    scenes, _ = read_demos(demos_dir)
    rows = []
    for key, by_id in scenes.items():
        train = by_id["train"]
        domain = domain_for(train.kind)
        for spec in specs:
            domain.check_feature(train, spec)
        rows += feature_rows(key, specs, [domain.describe(s) for s in specs], [-1] * len(specs))
    prov = provenance("init-features", next(iter(scenes))[0], params)
    write_artifact(out, FEATURES, build_table(FEATURES, rows), prov)

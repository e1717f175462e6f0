"""The offline proposer's ranking (algae/features/ranking.py): evidence over the candidates."""

import numpy as np
import pytest
import yaml

from algae.algorithm import fit, optimize
from algae.domains.grid import parse_scenario
from algae.features.candidates import families
from algae.features.ranking import UniformPrior, rank_candidates
from algae.lm.contexts import ProposeContext
from algae.oracle import collect
from tests.lm.test_offline import ROOT, START, context


def test_candidates_cover_every_grid_kind_over_every_object_type():
    scene = context("lavaland_lava.yaml").scene
    found = {(f.kind.name, f.object) for f in families(scene)}
    kinds = {"distance", "nearest_distance", "proximity", "on"}
    assert found == {(k, t) for k in kinds for t in scene.object_types()}


@pytest.mark.parametrize(
    ("spec_file", "hazard"),
    [
        ("gridrobot_stove.yaml", "stove"),
        ("lavaland_lava.yaml", "lava"),
        ("island_water.yaml", "water"),
    ],
)
def test_evidence_finds_the_missing_object_type(spec_file, hazard):
    for seed in range(3):
        ranked = rank_candidates(context(spec_file, seed), UniformPrior())
        assert ranked[0].spec.object == hazard
        assert ranked[0].evidence > 0
        assert 0.5 < sum(r.posterior for r in ranked) <= 1.0  # that something is missing


def test_known_features_are_not_proposed_again():
    first = rank_candidates(context("gridrobot_stove.yaml"), UniformPrior())[0].spec
    ranked = rank_candidates(context("gridrobot_stove.yaml", known=(*START, first)), UniformPrior())
    assert first.name not in {r.spec.name for r in ranked}


def test_proposals_follow_the_demonstrations_not_the_hidden_reward():
    """A different true reward in the spec, same learner-visible inputs: the same ranking;
    demonstrations drawn under that reward: a ranking led by its feature's object."""
    ctx = context("gridrobot_stove.yaml")
    data = yaml.safe_load((ROOT / "scenes" / "gridrobot_stove.yaml").read_text())
    data["preference"] = [
        {"feature": "distance", "object": "goal", "weight": -1.0},
        {"feature": "on", "object": "ball", "weight": 3.0},
    ]
    other = parse_scenario(data, "other")
    drawn = collect(other, 0, 3, 50.0, 0)
    scene = drawn.scenes[0]
    assert scene == ctx.scene  # the learner-visible scene is the same
    same = rank_candidates(
        ProposeContext(scene, ctx.demos, 0, ctx.best, START, 0.1), UniformPrior()
    )
    assert [r.spec for r in same] == [r.spec for r in rank_candidates(ctx, UniformPrior())]
    assert same[0].spec.object == "stove"
    best = optimize(scene, START, fit(scene, drawn.demos, START, 0.1).weights)
    moved = rank_candidates(
        ProposeContext(scene, drawn.demos, 0, best.states, START, 0.1), UniformPrior()
    )
    assert not np.array_equal(drawn.demos, ctx.demos)
    assert moved[0].spec.object == "ball"

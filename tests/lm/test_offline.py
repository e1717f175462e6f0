from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.domains import domain_for, load_scenario
from algae.domains.grid import describe, parse_scenario
from algae.features.grammar import candidate_code, grid_candidates
from algae.features.spec import FeatureSpec
from algae.features.values import code_values
from algae.lm.offline import OfflineBackend, ProposeContext, UniformPrior, rank_candidates
from algae.pipeline import collect, fit, optimize

ROOT = Path(__file__).resolve().parents[2]
START = (FeatureSpec("distance", "goal"),)


def context(spec_file: str, seed: int = 0, known=START) -> ProposeContext:
    scenario = load_scenario(ROOT / "scenes" / spec_file)
    got = collect(scenario, seed, 3, 50.0, 0)
    train = got.scenes[0]
    best = optimize(train, known, fit(train, got.demos, known, 0.1).weights)
    return ProposeContext(train, got.demos, 0, best.states, tuple(known), 0.1)


def test_grammar_code_computes_the_vocabulary_feature_in_the_sandbox():
    scene = context("lavaland_lava.yaml").scene
    states = domain_for("grid").trajectory_set(scene).states[:50]
    candidates = grid_candidates(scene)
    assert {c.kind for c in candidates} == {"distance", "nearest_distance", "proximity", "on"}
    for spec in candidates:
        (values,) = code_values(candidate_code(scene, spec, describe(spec)), [(scene, states)])
        np.testing.assert_allclose(values, domain_for("grid").state_features(scene, states, spec))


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
        assert sum(r.posterior for r in ranked) == pytest.approx(1.0)


def test_known_features_are_not_proposed_again():
    first = rank_candidates(context("gridrobot_stove.yaml"), UniformPrior())[0].spec
    ranked = rank_candidates(context("gridrobot_stove.yaml", known=(*START, first)), UniformPrior())
    assert first.name not in {r.spec.name for r in ranked}


def test_proposals_do_not_depend_on_the_hidden_reward(tmp_path):
    """Same scene and demonstrations, a different true reward in the spec: same ranking."""
    ctx = context("gridrobot_stove.yaml")
    data = yaml.safe_load((ROOT / "scenes" / "gridrobot_stove.yaml").read_text())
    data["preference"] = [{"feature": "on", "object": "ball", "weight": 9.0}]
    other = parse_scenario(data, "other")
    assert other.sample_scenes(0, 0)[0] == ctx.scene  # the learner-visible scene is the same
    again = rank_candidates(
        ProposeContext(ctx.scene, ctx.demos, 0, ctx.best, START, 0.1), UniformPrior()
    )
    assert [r.spec for r in again] == [r.spec for r in rank_candidates(ctx, UniformPrior())]


def test_backend_answers_in_the_requested_formats():
    from algae.lm.offline import SynthesizeContext
    from algae.lm.parsing import parse_function, parse_proposal

    ctx = context("gridrobot_stove.yaml")
    backend = OfflineBackend(UniformPrior())
    proposal = parse_proposal(backend.complete("", [], ctx).text)
    assert proposal.name.startswith(("proximity(stove", "distance(stove", "on(stove"))
    code = parse_function(
        backend.complete(
            "", [], SynthesizeContext(ctx.scene, proposal.name, proposal.description)
        ).text
    )
    assert "def feature(states, scene)" in code
    refusal = backend.complete("", [], SynthesizeContext(ctx.scene, "warmth_of_kitchen", "x")).text
    assert "```" not in refusal


def test_a_proposal_says_what_it_was_based_on_and_the_records_keep_it(tmp_path):
    """The answer, its runners-up with their evidence and prior, and the contrast in words go
    into the reply's basis, through the cache, into the LM records' exchanges."""
    import json

    from algae.lm.cache import ResponseCache
    from algae.lm.parsing import parse_proposal
    from algae.lm.prompts import Prompt
    from algae.lm.queries import ACCEPTED, Outcome
    from algae.lm.session import Session

    ctx = context("gridrobot_stove.yaml")
    reply = OfflineBackend(UniformPrior()).complete("", [], ctx)
    basis = reply.basis
    assert basis["ranked"][0]["name"] == parse_proposal(reply.text).name
    evidence = [r["evidence"] for r in basis["ranked"]]
    assert len(evidence) > 1 and evidence[0] == max(evidence)  # a uniform prior: evidence rules
    assert "stove" in basis["contrast"]
    prompt = Prompt("propose", "system", "user")
    for attempt in range(2):  # the second answer comes from the cache, with its basis
        session = Session(OfflineBackend(UniformPrior()), ResponseCache(tmp_path))
        answer = session.ask(prompt, parse_proposal, ctx, ctx.digest())
        assert answer.exchanges[0].from_cache == (attempt == 1)
        (recorded,) = json.loads(Outcome(ACCEPTED, "", exchanges=answer.exchanges).exchanges_json())
        assert recorded["basis"] == basis

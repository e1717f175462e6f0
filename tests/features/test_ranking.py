"""The offline proposer's ranking (algae/features/ranking.py): evidence over the candidates."""

from dataclasses import replace

import numpy as np
import pytest
import yaml

from algae.algorithm import fit, optimize
from algae.domains import domain_for
from algae.features.candidates import families, scene_only_candidates
from algae.features.ranking import UniformPrior, rank_candidates, scene_only_features
from algae.features.spec import FeatureSpec, parse_name
from algae.lm.contexts import ProposeContext, SceneOnlyContext
from algae.user.benchmark import benchmark_of, load_benchmark
from algae.user.oracle import collect, sample_scenes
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
    other = benchmark_of(data, "other")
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


# --------------------------------------------------------------------------------------------
# The prompting-only answers (scene_only_features): LM-Reward's zero-shot rule.


def _scene(spec_file: str, seed: int = 0):
    return sample_scenes(load_benchmark(ROOT / "scenes" / spec_file), seed, 0, 200)[0]


def _lm_reward(scene, prior=None) -> list[tuple[FeatureSpec, float]]:
    answer = scene_only_features(SceneOnlyContext(scene, True), prior or UniformPrior())
    return [(parse_name(e["name"], "test"), float(e["weight"])) for e in answer]


def _span(scene, spec: FeatureSpec) -> float:
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states
    return float(np.ptp(domain.state_features(scene, states, spec).sum(axis=-1)))


@pytest.mark.parametrize(
    "spec_file", ["gridrobot_spill.yaml", "jaco_laptop.yaml", "spot_throw_away_rag.yaml"]
)
def test_offline_lm_reward_reaches_the_goal_and_keeps_away_from_every_object(spec_file):
    """The zero-shot rule: every weight negative (no attraction to anything), the goal's
    distance among them, one closeness term per object type and kind (every object alike),
    and each wish's weights times their spans one unit, so that the terms are commensurate."""
    scene = _scene(spec_file)
    domain = domain_for(scene.kind)
    reward = _lm_reward(scene)
    assert all(w < 0 for _, w in reward)
    assert reward[0][0] == FeatureSpec("distance", "goal")
    assert reward[0][1] * _span(scene, reward[0][0]) == pytest.approx(-1.0, rel=1e-3)
    kept_away = {}
    for spec, weight in reward[1:]:
        kind = domain.kinds[spec.kind]
        if kind.takes == "axis":
            continue
        assert kind.parameter == "radius"  # closeness within a radius: kept low, never high
        kept_away.setdefault(spec.object, []).append(weight * _span(scene, spec))
    assert set(kept_away) == set(scene.object_types())
    for shares in kept_away.values():
        assert sum(shares) == pytest.approx(-1.0, rel=1e-3)


def test_offline_lm_reward_knows_no_object_by_its_name():
    """Renamed object types (in another alphabetical order) get the same terms and weights:
    the rule has no word list."""
    scene = _scene("gridrobot_spill.yaml")
    names = {t: f"thing_{chr(ord('z') - i)}" for i, t in enumerate(scene.object_types())}
    renamed = replace(scene, objects=tuple(replace(o, type=names[o.type]) for o in scene.objects))
    before = {(s.kind, names.get(s.object, s.object), s.radius): w for s, w in _lm_reward(scene)}
    after = {(s.kind, s.object, s.radius): w for s, w in _lm_reward(renamed)}
    assert after == before
    assert all(w < 0 for w in after.values())


def test_offline_lm_reward_keeps_upright_the_axis_that_points_up_at_the_start():
    """One tilt term, on the end effector's axis that points most upward at the start pose
    (read off the rotation in the state): it follows the scene, not a name fixed in advance."""
    chosen = set()
    for seed in range(3):
        scene = _scene("jaco_orientation.yaml", seed)
        tilts = [(s, w) for s, w in _lm_reward(scene) if s.kind == "tilt"]
        assert len(tilts) == 1 and tilts[0][1] < 0
        start = domain_for(scene.kind).trajectory_set(scene).states[0, 0]
        up = start[61:70].reshape(3, 3)[2]  # each end-effector axis's world-z component
        assert tilts[0][0].object == "xyz"[int(np.argmax(up))]
        chosen.add(tilts[0][0].object)
    assert len(chosen) > 1  # the start poses differ, and so does the axis
    scene = _scene("spot_throw_away_rag.yaml")
    assert [s.object for s, _ in _lm_reward(scene) if s.kind == "hand_tilt"] == ["z"]


@pytest.mark.parametrize(
    "spec_file", ["gridrobot_spill.yaml", "jaco_laptop.yaml", "spot_throw_away_rag.yaml"]
)
def test_offline_lm_feature_names_the_rules_features_without_weights_or_the_goal(spec_file):
    """Where the prior cannot choose, LM-Feature names what LM-Reward's rule would weight
    (one closeness per object type and kind, the upright tilt), not every family the
    vocabulary can spell, and leaves the goal's distance to the initial features."""
    scene = _scene(spec_file)
    named = scene_only_features(SceneOnlyContext(scene, False), UniformPrior())
    assert all(set(entry) == {"name", "description"} for entry in named)
    rule = [spec for spec, _ in _lm_reward(scene) if spec != FeatureSpec("distance", "goal")]
    assert [parse_name(e["name"], "test") for e in named] == rule
    assert len(named) < len(scene_only_candidates(scene))


class _Leaning:
    """A prior that can tell the candidates apart, as SmolLM2 can: it likes the spill's
    candidates and wants "within a radius" kept high, the rest low."""

    @property
    def identity(self):
        return {"prior": "leaning"}

    def log_scores(self, context, candidates):
        if "keep this high" in context:
            return np.array([float("within" in c) for c in candidates])
        if "keep this low" in context:
            return np.array([float("within" not in c) for c in candidates])
        return np.array([float("oil spill" in c) for c in candidates])


def test_a_prior_that_can_choose_keeps_its_choice_and_signs_on_commensurate_weights():
    scene = _scene("gridrobot_spill.yaml")
    reward = _lm_reward(scene, _Leaning())
    assert reward[0][0] == FeatureSpec("distance", "goal")
    assert {s.object for s, _ in reward[1:]} == {"oil_spill"}
    for spec, weight in reward:
        sign = 1.0 if spec.kind == "proximity" else -1.0
        assert weight * _span(scene, spec) == pytest.approx(sign, rel=1e-3)

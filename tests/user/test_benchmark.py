"""A scene spec's hidden preference with terms its author wrote as code: read and checked
with the file's name and the entry's index, run in this process (never in the sandbox, which is
for a model's code), and kept out of everything the learner reads."""

from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.domains import domain_for
from algae.errors import AlgaeError
from algae.features.spec import AUTHORED, FeatureSpec
from algae.features.values import feature_matrix, state_values
from algae.user.benchmark import benchmark_of, load_benchmark

ROOT = Path(__file__).resolve().parents[2]
TV = ROOT / "scenes" / "gridrobot_tv.yaml"
AUTHORED_SCENES = [
    "gridrobot_tv.yaml",
    "jaco_upright_over_laptop.yaml",
    "jaco_upright_over_laptop_human.yaml",
    "spot_tuck_near_person.yaml",
]


def training_scene(path: Path):
    """The spec's first training scene as its world draws it (no relevance test)."""
    world = load_benchmark(path).world
    return world.sample_scenes(0, 1, 200, lambda make, where, skip: make())[0]


def test_an_authored_term_reads_as_its_label_description_and_code():
    true_reward = load_benchmark(TV).true_reward
    spec, weight = true_reward[1]
    assert spec.kind == AUTHORED and weight == -25.0
    assert spec.name == "between the sofa and the TV"
    assert "def feature(states, scene):" in (spec.code or "")
    assert FeatureSpec.from_json(spec.to_json()) == spec  # as hidden/true_reward.parquet keeps it


@pytest.mark.parametrize("name", AUTHORED_SCENES)
def test_every_shipped_authored_scene_loads_with_a_term_no_kind_of_the_vocabulary_is(name):
    benchmark = load_benchmark(ROOT / "scenes" / name)
    kinds = [spec.kind for spec, _ in benchmark.true_reward]
    assert AUTHORED in kinds
    assert benchmark.iterative == (len(kinds) > 2)


def test_the_tv_term_counts_the_cells_from_the_sofa_to_the_tv_and_no_other():
    scene = training_scene(TV)
    where = {o.type: o.position for o in scene.objects}
    assert where["tv"] == (2.0, 1.0) and where["sofa"] == (2.0, 3.0)
    spec = load_benchmark(TV).true_reward[1][0]
    cells = np.array([[2, 1], [2, 2], [2, 3], [1, 2], [3, 2], [2, 0], [2, 4], [0, 2]], float)
    values = state_values(domain_for(scene.kind), scene, cells, spec)
    assert values.tolist() == [1, 1, 1, 0, 0, 0, 0, 0]


def test_an_authored_term_runs_in_this_process_not_in_the_sandbox(monkeypatch):
    import algae.features.values as values

    def no_sandbox(*args, **kwargs):
        raise AssertionError("an authored term reached the sandbox")

    monkeypatch.setattr(values, "run_feature_jobs", no_sandbox)
    scene = training_scene(TV)
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states
    specs = [spec for spec, _ in load_benchmark(TV).true_reward]
    phi = feature_matrix(domain, scene, states, specs)
    assert phi.shape == (len(states), 2)
    assert set(np.unique(phi[:, 1])) <= set(range(10))  # cells of the segment, per walk
    assert phi[:, 1].min() == 0 and phi[:, 1].max() > 0


def spec_with(term: dict) -> dict:
    data = yaml.safe_load(TV.read_text())
    data["preference"] = [data["preference"][0], term]
    return data


GOOD = {
    "kind": AUTHORED,
    "label": "near the lamp",
    "description": "whether the robot is near the lamp",
    "weight": -1.0,
    "code": "def feature(states, scene):\n    return states[:, 0] * 0.0\n",
}


@pytest.mark.parametrize(
    "change, message",
    [
        ({"code": "def feature(states):\n    return states[:, 0]\n"}, "should define feature"),
        ({"code": "x = 1\n"}, "field 'code' should define feature(states, scene) at its top"),
        (
            {"code": "def feature(states, scene):\n    return (\n"},
            "field 'code' does not parse: line",
        ),
        ({"label": None}, "needs string fields label, description and code"),
        ({"weight": "heavy"}, "preference[1] needs a numeric 'weight'"),
    ],
)
def test_a_broken_authored_term_is_refused_naming_the_file_and_the_entry(change, message):
    term = {**GOOD, **change}
    with pytest.raises(AlgaeError, match="preference") as caught:
        benchmark_of(spec_with({k: v for k, v in term.items() if v is not None}), "my_scene.yaml")
    said = str(caught.value)
    assert said.startswith("my_scene.yaml: preference[1]") and message in said


def test_a_well_formed_authored_term_is_accepted():
    benchmark = benchmark_of(spec_with(GOOD), "my_scene.yaml")
    assert benchmark.true_reward[1][0].name == "near the lamp"


def test_an_authored_term_that_fails_on_a_scene_names_itself_and_the_scene():
    scene = training_scene(TV)
    broken = FeatureSpec(
        AUTHORED,
        label="near the piano",
        description="near the piano",
        code="def feature(states, scene):\n"
        '    return [o for o in scene["objects"] if o["type"] == "piano"][0]\n',
    )
    cells = np.array([[[0.0, 2.0]]])
    with pytest.raises(AlgaeError) as caught:
        state_values(domain_for(scene.kind), scene, cells, broken)
    said = str(caught.value)
    assert "GridRobot/TV/train" in said and "'near the piano' (kind authored) failed" in said
    assert "IndexError" in said

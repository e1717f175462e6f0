import itertools
from pathlib import Path

import numpy as np
import pytest
import yaml

from algae.domains import domain_for
from algae.domains.grid import _walks
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.user.benchmark import load_benchmark
from algae.user.oracle import sample_scenes

ROOT = Path(__file__).resolve().parents[2]
SHIPPED = sorted((ROOT / "scenes").glob("*.yaml"))


@pytest.mark.parametrize(
    ("start", "goal", "count"),
    [
        ((0, 0), (4, 4), 70),
        ((0, 1), (4, 3), 392),
        ((0, 2), (4, 2), 657),
        ((0, 0), (2, 0), 839),
        ((2, 2), (2, 2), 4644),
    ],
)
def test_walk_counts_match_measured_enumeration(start, goal, count):
    walks = _walks(5, 5, 8, start, goal)
    assert walks.shape == (count, 9, 2)
    steps = np.abs(np.diff(walks, axis=1)).sum(-1)
    assert np.all(steps == 1)
    assert np.all((walks >= 0) & (walks <= 4))


def spec_dict():
    return yaml.safe_load((ROOT / "scenes" / "gridrobot_stove.yaml").read_text())


def write_spec(tmp_path, data) -> Path:
    path = tmp_path / "spec.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_shipped_specs_load_and_sample(path):
    scenario = load_benchmark(path)
    scenes = sample_scenes(scenario, seed=0, n_test=5)
    assert [s.split for s in scenes] == ["train"] + ["goal"] * 5 + ["object"] * 5
    domain = domain_for(scenario.world.kind)
    for scene in scenes:
        assert len(domain.trajectory_set(scene)) > 0


def test_sampling_is_deterministic_and_seed_dependent():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    a = [s.to_json() for s in sample_scenes(scenario, 0, 5)]
    assert a == [s.to_json() for s in sample_scenes(scenario, 0, 5)]
    assert a != [s.to_json() for s in sample_scenes(scenario, 1, 5)]


def test_goal_shift_moves_only_the_goal_and_keeps_it_reachable():
    scenario = load_benchmark(ROOT / "scenes" / "lavaland_lava.yaml")
    train, *tests = sample_scenes(scenario, 3, 5)
    for scene in (s for s in tests if s.split == "goal"):
        assert scene.objects == train.objects and scene.start == train.start
        assert scene.goal != train.goal
        distance = sum(abs(a - b) for a, b in zip(scene.start, scene.goal, strict=True))
        assert distance % 2 == 0 and 2 <= distance <= 8
        assert scene.goal not in {o.position for o in scene.objects}


def test_object_shift_translates_the_relevant_object_as_one_shape():
    scenario = load_benchmark(ROOT / "scenes" / "lavaland_lava.yaml")
    train, *tests = sample_scenes(scenario, 5, 5)
    before = train.positions_of("lava")
    for scene in (s for s in tests if s.split == "object"):
        after = scene.positions_of("lava")
        offset = after - before
        assert np.all(offset == offset[0]) and np.any(offset[0] != 0)
        others = [o for o in scene.objects if o.type != "lava"]
        assert others == [o for o in train.objects if o.type != "lava"]
        assert scene.goal == train.goal


def test_distractors_are_placed_on_free_cells():
    scenario = load_benchmark(ROOT / "scenes" / "island_water.yaml")
    for seed in range(10):
        train = sample_scenes(scenario, seed, 0)[0]
        cells = [o.position for o in train.objects] + [train.start, train.goal]
        assert len(cells) == len(set(cells))
        assert {o.type for o in train.objects} == {"water", "tree", "ball"}


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d["legend"].update({"X": "toaster"}), "unknown object type 'toaster'"),
        (
            lambda d: d["preference"].append({"feature": "on", "object": "oven", "weight": 1}),
            "preference[2]: unknown object type 'oven'",
        ),
        (lambda d: d.update(distractors={"cat": 1}), "distractors.cat: unknown object type 'cat'"),
        (lambda d: d.pop("task"), "missing field 'task'"),
        (lambda d: d.update(moves=7), "same parity"),
        (
            lambda d: d["preference"].append({"feature": "warmth", "object": "stove", "weight": 1}),
            "unknown feature 'warmth'",
        ),
        (lambda d: d["preference"][1].pop("radius"), "'radius' is required by proximity"),
        (lambda d: d.update(map="S.X\nG"), "rectangle"),
        (lambda d: d.update(map="S . Q . G"), "'Q', not in the legend"),
        (lambda d: d.update(mvoes=12), "unknown field(s) mvoes in a grid scene spec"),
        (lambda d: d["preference"].append(dict(d["preference"][0])), "repeats the feature"),
        (lambda d: d.update(moves="eight"), "field 'moves' should be a positive whole number"),
        (lambda d: d["objects"]["stove"].update(color="sunset"), "'sunset' is not a colour name"),
        (lambda d: d.update(iterative="yes"), "field 'iterative' should be true or false"),
        (lambda d: d.update(iterative=True), "needs at least two preferences besides"),
    ],
)
def test_bad_specs_name_the_file_and_field(tmp_path, edit, message):
    data = spec_dict()
    edit(data)
    path = write_spec(tmp_path, data)
    with pytest.raises(AlgaeError) as info:
        load_benchmark(path)
    assert str(path) in str(info.value)
    assert message in str(info.value)


def test_new_object_type_needs_no_code(tmp_path):
    data = spec_dict()
    data["objects"]["puddle"] = {"color": "gold"}  # a CSS colour name beyond the palette
    data["map"] = ". . . . .\nS . P . G\n. . . . ."
    data["legend"]["P"] = "puddle"
    data["shift_object"] = "puddle"
    data["relevance"] = 0.99  # stepping round the puddle costs a learner without it little
    data["preference"] = [
        {"feature": "distance", "object": "goal", "weight": -1},
        {"feature": "on", "object": "puddle", "weight": -5},
    ]
    scenario = load_benchmark(write_spec(tmp_path, data))
    train = sample_scenes(scenario, 0, 1)[0]
    domain = domain_for("grid")
    states = domain.trajectory_set(train).states
    on_puddle = domain.state_features(train, states, FeatureSpec("on", "puddle"))
    assert on_puddle.max() == 1.0 and on_puddle.min() == 0.0


def test_features_on_known_states():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    train = sample_scenes(scenario, 0, 0)[0]  # stove at (2, 2), goal at (4, 2)
    domain = domain_for("grid")
    states = np.array([[[2.0, 2.0], [2.0, 3.0], [0.0, 2.0]]])
    prox = domain.state_features(train, states, FeatureSpec("proximity", "stove", 1.5))
    np.testing.assert_allclose(prox[0], [1.5, 0.5, 0.0])
    on = domain.state_features(train, states, FeatureSpec("on", "stove"))
    np.testing.assert_allclose(on[0], [1.0, 0.0, 0.0])
    dist = domain.state_features(train, states, FeatureSpec("distance", "goal"))
    np.testing.assert_allclose(dist[0], [2.0, np.sqrt(5.0), 4.0])


def test_feature_of_an_absent_object_is_a_clear_error():
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    train = sample_scenes(scenario, 0, 0)[0]
    with pytest.raises(AlgaeError, match="no object of type 'lava'"):
        domain_for("grid").state_features(train, np.zeros((1, 9, 2)), FeatureSpec("on", "lava"))


def test_a_grid_scene_where_the_task_alone_is_best_is_refused_with_its_score(tmp_path):
    data = spec_dict()
    data["map"] = "X . . . .\n. . . . .\nS . . . G\n. . . . .\n. . . . ."  # stove off the way
    with pytest.raises(AlgaeError, match=r"\(train scene\).*at best 1\.00, relevance 0\.9"):
        sample_scenes(load_benchmark(write_spec(tmp_path, data)), 0, 1)


def test_grid_test_scenes_are_drawn_until_the_preference_matters():
    from algae.user.oracle import score_missing_some

    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_stove.yaml")
    for seed in range(3):
        scenes = sample_scenes(scenario, seed, 5)
        assert max(score_missing_some(s, scenario.true_reward) for s in scenes) < 0.9


def test_yaml_booleans_and_unreadable_object_names_are_named_with_a_hint(tmp_path):
    text = (ROOT / "scenes" / "lavaland_lava.yaml").read_text()
    assert 'feature: "on"' in text
    unquoted = tmp_path / "unquoted.yaml"
    unquoted.write_text(text.replace('"on"', "on").replace("'on'", "on"))
    with pytest.raises(AlgaeError, match=r"YAML boolean True; quote the word"):
        load_benchmark(unquoted)
    data = spec_dict()
    data["objects"]["oil.spill"] = {"color": "black"}
    with pytest.raises(AlgaeError, match=r"'oil.spill' cannot be named by a feature"):
        load_benchmark(write_spec(tmp_path, data))


def test_query_scenes_move_every_object_in_some_draws_and_none_in_others():
    """A query scene may move every object (the learner does not know which one matters), to
    cells of their own off the start and goal; other draws keep the training layout."""
    scenario = load_benchmark(ROOT / "scenes" / "gridrobot_spill.yaml")
    train = sample_scenes(scenario, 0, 1)[0]
    domain = domain_for(train.kind)
    rng = np.random.default_rng(0)
    kept = moved = 0
    for _ in range(30):
        scene = domain.query_scene(train, rng, "query-0")
        cells = [o.position for o in scene.objects]
        assert len(set(cells)) == len(cells) and not {scene.start, scene.goal} & set(cells)
        assert [(o.type, o.color) for o in scene.objects] == [
            (o.type, o.color) for o in train.objects
        ]
        if scene.objects == train.objects:
            kept += 1
        else:
            moved += 1
    assert kept and moved


@pytest.mark.parametrize(
    ("width", "height", "moves", "start", "goal"),
    [(4, 3, 5, (0, 0), (3, 2)), (3, 3, 4, (1, 1), (1, 1)), (5, 5, 6, (0, 4), (4, 4))],
)
def test_walks_are_every_in_grid_walk_in_the_order_of_their_moves(
    width, height, moves, start, goal
):
    """The set is every walk of exactly `moves` moves that stays on the grid and ends at the
    goal, ordered as itertools.product orders the moves (the order fixes every index into the
    set, the demonstrations' included)."""
    steps = {0: (1, 0), 1: (-1, 0), 2: (0, 1), 3: (0, -1)}
    expected = []
    for sequence in itertools.product(range(4), repeat=moves):
        cells = [start]
        for move in sequence:
            cells.append((cells[-1][0] + steps[move][0], cells[-1][1] + steps[move][1]))
        if cells[-1] == goal and all(0 <= x < width and 0 <= y < height for x, y in cells):
            expected.append(cells)
    got = _walks.__wrapped__(width, height, moves, start, goal)
    assert got.dtype == float and not got.flags.writeable
    np.testing.assert_array_equal(got, np.array(expected, dtype=float).reshape(-1, moves + 1, 2))

"""check-intended on imported sessions of the shipped people recordings: fit-irl's own weights
for iteration 0, and hand-written ones after it, where one run found its person's preference,
one found the opposite, one a code feature named as a vocabulary feature would be, and one the
height above the fruit bowl that stands 7 cm tall on the table: a stand-in for a height above
the table."""

import pytest

from algae.artifact_rows import reward_rows
from algae.artifacts import WEIGHTS, Provenance, build_table, params_hash, write_artifacts
from algae.domains.arm import KINDS
from algae.features.spec import CODE, GOAL_DISTANCE, FeatureSpec
from algae.features.vocabulary import feature_code
from tests.stages.conftest import run
from tests.stages.test_import_demos import PEOPLE, import_sessions, small_params

INTENDED = PEOPLE / "intended.yaml"
LAPTOP = FeatureSpec("xy_proximity", "laptop", 0.3)
#: the code the offline backend writes for the height above the table (check-intended runs it)
LOW = FeatureSpec(
    kind=CODE,
    label="z_distance(table)",
    description="height",
    code=feature_code(KINDS["z_distance"], FeatureSpec("z_distance", "table"), "height"),
)
#: the cup's height above the bowl's top: its distance from 7 cm above the table
ABOVE_BOWL = FeatureSpec("z_distance", "fruit_bowl")
#: the mug lies beside the laptop: passing over the one is not passing over the other
NEAR_MUG = FeatureSpec("xy_proximity", "mug", 0.3)


def write_weights(path, rewards):
    """A weights artifact of {key: [(feature, weight), ...]}, distance(goal) first in each."""
    rows = []
    for key, terms in rewards.items():
        specs = [GOAL_DISTANCE, *(s for s, _ in terms)]
        weights = [-1.0, *(w for _, w in terms)]
        descriptions = tuple(s.name for s in specs)
        rows += reward_rows(
            key, specs, weights, description=descriptions, log_likelihood=-5.0, converged=True
        )
    prov = Provenance("fit-irl", "JACO", params_hash({}))
    write_artifacts([(path, WEIGHTS, build_table(WEIGHTS, rows), prov)])
    return path


@pytest.fixture
def imported(tmp_path):
    params, demos = small_params(tmp_path), tmp_path / "demos"
    result = import_sessions(
        params, demos, ("laptop", 0), ("laptop", 1), ("table", 0), ("table", 1)
    )
    assert result.exit_code == 0, result.output
    first = tmp_path / "w0.parquet"
    result = run("fit-irl", "--demos", demos, "--out", first, "--params", params)
    assert result.exit_code == 0, result.output
    later = write_weights(
        tmp_path / "w1.parquet",
        {
            ("JACO", "Laptop", 0): [(LAPTOP, -4.0)],  # keeps the cup off the laptop
            ("JACO", "Laptop", 1): [(LAPTOP, 4.0), (NEAR_MUG, -4.0)],  # to the laptop
            ("JACO", "Table", 0): [(LOW, -2.0)],  # keeps it low, by a code feature
            ("JACO", "Table", 1): [(ABOVE_BOWL, -2.0)],  # near the bowl's top: 7 cm up
        },
    )
    return demos, [first, later], params


def check(demos, weights, out, params, intended=INTENDED):
    steps = [item for path in weights for item in ("--weights", path)]
    options = ["--intended", intended, "--demos", demos, *steps, "--out", out, "--params", params]
    return run("check-intended", *options)


def test_each_run_is_found_where_its_preference_entered_with_its_sign(tmp_path, imported):
    demos, weights, params = imported
    out = tmp_path / "found.md"
    result = check(demos, weights, out, params)
    assert result.exit_code == 0, result.output
    page = out.read_text()
    rows = {
        tuple(line.split(" | ")[:2]): line.split(" | ")[3]
        for line in page.splitlines()
        if line.startswith(("| Laptop", "| Table"))
    }
    assert rows == {
        ("| Laptop", "0"): "added at iteration 0",
        ("| Laptop", "1"): "no",
        ("| Table", "0"): "added at iteration 0",
        ("| Table", "1"): "added at iteration 0, through `z_distance(fruit_bowl)`: on this scene "
        "`height_above(table, r=0.07)`",
    }
    assert "| keep the cup low over the table |" in page
    assert "`xy_proximity(laptop, r=0.3)` +4, `xy_proximity(mug, r=0.3)` -4 |" in page
    assert "- Laptop: 1 of 2 runs\n" in page  # not the mug: it is not where the laptop is
    assert "- Table: 1 of 2 runs, and 1 more through a stand-in" in page
    assert "Did the loop find what each demonstrator wanted?" in result.output


def test_fit_irls_initial_weights_alone_find_nothing(tmp_path, imported):
    demos, (first, _), params = imported
    result = check(demos, [first], tmp_path / "found.md", params)
    assert result.exit_code == 0, result.output
    page = (tmp_path / "found.md").read_text()
    assert "- Laptop: 0 of 2 runs\n" in page and "- Table: 0 of 2 runs\n" in page


def test_a_scenario_the_intended_file_does_not_state_is_refused(tmp_path, imported):
    demos, weights, params = imported
    partial = tmp_path / "intended.yaml"
    partial.write_text(INTENDED.read_text().split("Table:")[0])  # Laptop's entry alone
    out = tmp_path / "found.md"
    result = check(demos, weights, out, params, intended=partial)
    assert result.exit_code == 1
    assert "no intended preference for scenario 'Table'" in " ".join(result.output.split())
    assert not out.exists()


def test_weights_that_miss_a_run_are_refused(tmp_path, imported):
    demos, (first, _), params = imported
    short = write_weights(tmp_path / "short.parquet", {("JACO", "Laptop", 0): []})
    out = tmp_path / "found.md"
    result = check(demos, [first, short], out, params)
    assert result.exit_code == 1
    assert "no reward for Laptop/seed 1, Table/seed 0, Table/seed 1" in " ".join(
        result.output.split()
    )
    assert not out.exists()

"""A benchmark scene spec as the simulated user reads it: the world (algae.domains reads that
part), and the hidden preference beside it: the true reward, how much it must matter in every
scene drawn, and whether it holds several missing features (the iterative experiment).

The learner's side of the same file is the world alone; the preference fields are read only
here, by the oracle stages (collect-demos; check-feature's scene)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from algae.domains import Scenario, read_mapping, scenario_of
from algae.domains.base import positive_field
from algae.errors import AlgaeError
from algae.features.spec import AUTHORED, GOAL_DISTANCE, FeatureSpec, parse_preference


@dataclass(frozen=True)
class Benchmark:
    """A scenario of the benchmark: its world and the simulated user's HIDDEN preference."""

    world: Scenario
    #: the hidden true reward: (feature, weight) pairs of the domain's vocabulary
    true_reward: tuple[tuple[FeatureSpec, float], ...]
    #: the score a learner missing a preference must stay below in every scene drawn
    relevance: float
    #: several missing features, added one per iteration: the iterative figure, not Table 1
    iterative: bool = False


def load_benchmark(path: Path) -> Benchmark:
    """A scene spec file's world and its hidden preference (benchmark_of)."""
    return benchmark_of(read_mapping(path, "scene spec"), str(path))


def benchmark_of(data: dict, source: str) -> Benchmark:
    """The world of a scene spec's fields (algae.domains.scenario_of) and its preference: the
    fields 'preference' (a non-empty list of weighted features, each one of the world's or
    one its author wrote as code: `kind: authored`),
    'relevance' (optional, 0.9) and 'iterative' (optional, false), each checked."""
    world = scenario_of(data, source)

    def check(spec: FeatureSpec, where: str) -> None:
        """A term of the world's vocabulary, or one the author wrote as code."""
        if spec.kind == AUTHORED:
            check_authored_code(spec.code or "", f"{source}: {where}")
        else:
            world.check_feature(spec, where)

    true_reward = parse_preference(data.get("preference"), source, check)
    return Benchmark(
        world=world,
        true_reward=true_reward,
        relevance=positive_field(data, "relevance", 0.9, source),
        iterative=_iterative_field(data, true_reward, source),
    )


def _iterative_field(
    data: dict, true_reward: tuple[tuple[FeatureSpec, float], ...], source: str
) -> bool:
    """`iterative: true` marks a scenario with several missing features (the paper's
    iterative experiment): it feeds the iterative figure and stays out of Table 1."""
    flag = data.get("iterative", False)
    if not isinstance(flag, bool):
        raise AlgaeError(f"{source}: field 'iterative' should be true or false, got {flag!r}")
    missing = [spec for spec, _ in true_reward if spec != GOAL_DISTANCE]
    if flag and len(missing) < 2:
        raise AlgaeError(
            f"{source}: 'iterative: true' needs at least two preferences besides the distance to "
            f"the goal (one missing feature per iteration); this spec has {len(missing)}"
        )
    return flag


def check_authored_code(code: str, where: str) -> None:
    """A benchmark author's preference term must define `feature(states, scene)` at the top
    level of source that compiles; what it computes is the author's (a term that fails or is
    not finite on a scene is an error naming it, algae.features.values.state_values)."""
    import ast

    try:
        tree = ast.parse(code)
    except SyntaxError as exc:
        problem = f"line {exc.lineno}: {exc.msg}"
        raise AlgaeError(f"{where}: field 'code' does not parse: {problem}") from None
    functions = {node.name: node for node in tree.body if isinstance(node, ast.FunctionDef)}
    feature = functions.get("feature")
    if feature is None or [a.arg for a in feature.args.args] != ["states", "scene"]:
        raise AlgaeError(
            f"{where}: field 'code' should define feature(states, scene) at its top level: states "
            "(n, state length), scene the public scene dict; it returns n numbers"
        )

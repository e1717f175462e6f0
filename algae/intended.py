"""Whether a loop on a recording found what its demonstrator wanted, as the recording's author
states it in the learner's words: a feature kind, its object, and the sign of the weight that
means the preference (keep away from the laptop: xy_distance(laptop) with a positive weight).

A recording has no hidden reward; this is the author's statement of one, for a check that runs
after the loop. No learning stage reads it (the example's check stage is the only reader).

A feature of another name may mean exactly an accepted one in the recording's scene: with a
fruit bowl 7 cm tall on the table, the cup's height above the bowl's top is its distance from
7 cm above the table at every state there is. No demonstration can tell such features apart,
so the check counts them, apart from the features found by name: a stand-in is a feature of
the reward whose counts over the scene's whole trajectory set equal an accepted feature's (its
parameter fitted to match where its kind takes one) up to scale and a constant. It is judged
by values, not by name, so a synthesized feature of a model's own words can be one.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from algae.artifact_rows import LearnedReward
from algae.domains import domain_for, read_mapping
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.candidates import Family, parameter_span
from algae.features.spec import CODE, FeatureSpec, parse_name
from algae.features.values import feature_matrix

#: Each accepted feature of an intended preference: its kind, its object, the weight's sign.
Accepted = tuple[str, str, int]


@dataclass(frozen=True)
class Intended:
    """A demonstrator's preference: in their words, and the features that would express it."""

    said: str
    found_by: tuple[Accepted, ...]


def read_intended(path: Path) -> dict[str, Intended]:
    """The intended preference of each scenario in a YAML or JSON file:
    `{scenario: {said: text, found_by: [{kind, object, sign: 1 or -1}, ...]}}`."""
    data = read_mapping(Path(path), "intended preferences file")
    out = {}
    for scenario, entry in data.items():
        where = f"{path}: scenario '{scenario}'"
        if not isinstance(entry, dict) or not isinstance(entry.get("said"), str):
            raise AlgaeError(f"{where}: expected {{said: text, found_by: [...]}}")
        found_by = entry.get("found_by")
        if not isinstance(found_by, list) or not found_by:
            raise AlgaeError(f"{where}: field 'found_by' should be a non-empty list")
        accepted = []
        for i, item in enumerate(found_by):
            good = (
                isinstance(item, dict)
                and set(item) == {"kind", "object", "sign"}
                and isinstance(item["kind"], str)
                and isinstance(item["object"], str)
                and item["sign"] in (1, -1)
                and not isinstance(item["sign"], bool)
            )
            if not good:
                raise AlgaeError(
                    f"{where}: found_by[{i}] should be {{kind: text, object: text, sign: 1 or -1}}"
                )
            accepted.append((item["kind"], item["object"], int(item["sign"])))
        out[str(scenario)] = Intended(entry["said"], tuple(accepted))
    return out


def named_as(spec: FeatureSpec) -> tuple[str, str]:
    """A feature's kind and object: a synthesized feature's as its name gives them where it
    reads as kind(object) or kind(object, r=...), as the offline backend names every one; a
    name of a model's own words matches nothing."""
    if spec.kind != CODE:
        return spec.kind, spec.object
    try:
        named = parse_name(spec.name, "feature")
    except AlgaeError:
        return CODE, ""
    return named.kind, named.object


#: Over a scene's whole trajectory set, a stand-in's counts correlate with the accepted
#: feature's to within this of ±1: equal up to scale and a constant, rounding aside.
SAME_MEANING = 1e-9
#: Grid points over an accepted kind's parameter span before the search refines the best one.
MATCH_POINTS = 64


@dataclass(frozen=True)
class StandIn:
    """A feature that means an accepted one on a scene: `accepted` times `direction` (+1 or
    -1), up to scale and a constant, on every trajectory of the scene's set."""

    accepted: FeatureSpec
    direction: int


@dataclass(frozen=True)
class Finding:
    """Where a run's rewards first expressed the preference: the iteration (None: none did),
    and the stand-in it took where no accepted feature by name did."""

    iteration: int | None
    through: str | None = None
    stand_in: StandIn | None = None


def same_meaning(counts: np.ndarray, accepted: np.ndarray) -> int:
    """+1 (-1) when, trajectory by trajectory, `counts` are the accepted feature's times a
    positive (negative) number plus a constant; 0 when they differ anywhere it shows."""
    if np.ptp(counts) == 0 or np.ptp(accepted) == 0:
        return 0
    correlation = float(np.corrcoef(counts, accepted)[0, 1])
    return int(np.sign(correlation)) if abs(correlation) >= 1 - SAME_MEANING else 0


def closest_parameter(
    counts: np.ndarray, accepted_at: Callable[[float], np.ndarray], lo: float, hi: float
) -> float:
    """The parameter at which an accepted kind's counts correlate best (in size) with
    `counts`: the best of MATCH_POINTS points over [lo, hi], refined between its neighbours."""
    from scipy.optimize import minimize_scalar

    def mismatch(r: float) -> float:
        column = accepted_at(r)
        if np.ptp(column) == 0:
            return 1.0
        return 1.0 - abs(float(np.corrcoef(counts, column)[0, 1]))

    grid = np.linspace(lo, hi, MATCH_POINTS)
    best = int(np.argmin([mismatch(float(r)) for r in grid]))
    left, right = grid[max(best - 1, 0)], grid[min(best + 1, MATCH_POINTS - 1)]
    found = minimize_scalar(
        mismatch, bounds=(left, right), method="bounded", options={"xatol": 1e-12}
    )
    return float(found.x) if found.fun <= mismatch(float(grid[best])) else float(grid[best])


def stand_ins_of(
    scene: Scene, specs: Sequence[FeatureSpec], intended: Intended
) -> dict[str, tuple[StandIn, ...]]:
    """Those of a run's features (by name) that mean accepted features on its scene (every
    one they mean, each with its direction, so that the weight's sign can pick), judged
    by their counts over the scene's whole trajectory set (synthesized ones run in the
    sandbox, as in every stage)."""
    domain = domain_for(scene.kind)
    states = domain.trajectory_set(scene).states

    def counts(spec: FeatureSpec) -> np.ndarray:
        return feature_matrix(domain, scene, states, [spec])[:, 0]

    accepted = [
        family
        for family in (
            Family(domain.kinds[kind], obj)
            for kind, obj in dict.fromkeys((k, o) for k, o, _ in intended.found_by)
            if kind in domain.kinds
        )
        if _offered(scene, family)
    ]
    out: dict[str, tuple[StandIn, ...]] = {}
    for spec in dict.fromkeys(specs):
        mine = counts(spec)
        if np.ptp(mine) == 0:
            continue  # the same on every trajectory: it means nothing here
        found = []
        for family in accepted:
            if named_as(spec) == (family.kind.name, family.object):
                continue
            target = _matching_spec(scene, states, family, mine, counts)
            direction = 0 if target is None else same_meaning(mine, counts(target))
            if target is not None and direction:
                found.append(StandIn(target, direction))
        if found:
            out[spec.name] = tuple(found)
    return out


def _offered(scene: Scene, family: Family) -> bool:
    """Whether the scene holds the accepted feature's object (or axis)."""
    try:
        domain_for(scene.kind).check_feature(scene, family.spec(1.0))
    except AlgaeError:
        return False
    return True


def _matching_spec(
    scene: Scene,
    states: np.ndarray,
    family: Family,
    mine: np.ndarray,
    counts: Callable[[FeatureSpec], np.ndarray],
) -> FeatureSpec | None:
    """The family's feature closest to `mine`: itself, or at the parameter that matches best
    (None where the parameter cannot matter over the states)."""
    if not family.parametric:
        return family.spec()
    lo, hi = parameter_span(scene, states, family)
    if not hi - lo > 1e-9:
        return None
    at = closest_parameter(mine, lambda r: counts(family.spec(r)), lo, hi)
    return family.spec(float(f"{at:.6g}"))


def expressed_by(
    reward: LearnedReward, intended: Intended, stand_ins: Mapping[str, Sequence[StandIn]] = {}
) -> Finding | None:
    """Finding(0) when one of the reward's features is an accepted one weighted with its sign;
    else, when a stand-in for one is, a Finding through it; else None."""
    terms = [(spec, 1 if weight > 0 else -1) for spec, weight in reward.terms if weight != 0]
    if any((*named_as(spec), sign) in intended.found_by for spec, sign in terms):
        return Finding(0)
    for spec, sign in terms:
        for stand_in in stand_ins.get(spec.name, ()):
            accepted = (stand_in.accepted.kind, stand_in.accepted.object)
            if (*accepted, sign * stand_in.direction) in intended.found_by:
                return Finding(0, spec.name, stand_in)
    return None


def expresses(reward: LearnedReward, intended: Intended) -> bool:
    """Whether one of the reward's features is an accepted one, weighted with its sign."""
    return expressed_by(reward, intended) is not None


def found_at(
    rewards: Sequence[LearnedReward],
    intended: Intended,
    stand_ins: Mapping[str, Sequence[StandIn]] = {},
) -> Finding:
    """The first iteration whose fitted reward expresses the preference, by name or through a
    stand-in. Iteration k's reward holds what propose added at iterations 0..k-1 (k = 0: the
    initial features)."""
    for k, reward in enumerate(rewards):
        found = expressed_by(reward, intended, stand_ins)
        if found is not None:
            return Finding(k, found.through, found.stand_in)
    return Finding(None)


def found_markdown(
    runs: Mapping[tuple[str, str, int], Sequence[LearnedReward]],
    intended: Mapping[str, Intended],
    by_iteration: int = 1,
    stand_ins: Mapping[tuple[str, str, int], Mapping[str, Sequence[StandIn]]] = {},
) -> str:
    """Per run, where the intended preference entered the reward; per scenario, in how many
    runs it was added at iteration `by_iteration` or earlier: by name, and apart from those,
    through a stand-in (`stand_ins`: per run, its features that mean an accepted one)."""
    lines = [
        "# Did the loop find what each demonstrator wanted?\n",
        "A run found it when a feature the recording's author accepts enters the fitted reward "
        "with the sign that means the preference (intended.yaml). A stand-in is a feature of "
        "another name whose counts equal an accepted feature's, up to scale and a constant, on "
        "every trajectory of the run's scene (a bowl's top is a height above the table it "
        "stands on): no demonstration can tell the two apart, and such runs are counted apart. "
        "Produced by `algae check-intended`.\n",
        "| Scenario | Seed | Wanted | Found | Features of the last reward (weight) |",
        "|---|---|---|---|---|",
    ]
    tally: dict[str, list[Finding]] = {}
    for key, rewards in sorted(runs.items()):
        _, scenario, seed = key
        wanted = intended[scenario]
        finding = found_at(rewards, wanted, stand_ins.get(key, {}))
        k = finding.iteration
        said = "no" if k is None else ("initial" if k == 0 else f"added at iteration {k - 1}")
        if finding.stand_in is not None:
            said += (
                f", through `{finding.through}`: on this scene "
                f"{'' if finding.stand_in.direction > 0 else 'minus '}"
                f"`{finding.stand_in.accepted.name}`"
            )
        in_time = k is not None and k - 1 <= by_iteration
        tally.setdefault(scenario, []).append(finding if in_time else Finding(None))
        features = ", ".join(f"`{s.name}` {w:+.3g}" for s, w in rewards[-1].terms)
        lines.append(f"| {scenario} | {seed} | {wanted.said} | {said} | {features} |")
    lines += ["", f"Found by iteration {by_iteration}:", ""]
    for scenario, findings in sorted(tally.items()):
        named = sum(f.iteration is not None and f.stand_in is None for f in findings)
        through = sum(f.stand_in is not None for f in findings)
        more = f", and {through} more through a stand-in" if through else ""
        lines.append(f"- {scenario}: {named} of {len(findings)} runs{more}")
    return "\n".join(lines) + "\n"


def require_intended(keys, intended: Mapping[str, Intended], path: Path) -> None:
    missing = sorted({scenario for _, scenario, _ in keys} - set(intended))
    if missing:
        raise AlgaeError(f"{path}: no intended preference for scenario '{missing[0]}'")

"""Whether a loop on a recording found what its demonstrator wanted, as the recording's author
states it in the learner's words: a feature kind, its object, and the sign of the weight that
means the preference (keep away from the laptop: xy_distance(laptop) with a positive weight).

A recording has no hidden reward; this is the author's statement of one, for a check that runs
after the loop. No learning stage reads it (the example's check stage is the only reader).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from algae.artifact_rows import LearnedReward
from algae.domains import read_mapping
from algae.errors import AlgaeError
from algae.features.spec import CODE, FeatureSpec, parse_name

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


def expresses(reward: LearnedReward, intended: Intended) -> bool:
    """Whether one of the reward's features is an accepted one, weighted with its sign."""
    return any(
        (*named_as(spec), 1 if weight > 0 else -1) in intended.found_by
        for spec, weight in reward.terms
        if weight != 0
    )


def found_at(rewards: Sequence[LearnedReward], intended: Intended) -> int | None:
    """The first iteration whose fitted reward expresses the preference, or None. Iteration k's
    reward holds what propose added at iterations 0..k-1 (k = 0: the initial features)."""
    return next((k for k, r in enumerate(rewards) if expresses(r, intended)), None)


def found_markdown(
    runs: Mapping[tuple[str, str, int], Sequence[LearnedReward]],
    intended: Mapping[str, Intended],
    by_iteration: int = 1,
) -> str:
    """Per run, where the intended preference entered the reward; per scenario, in how many
    runs it was added at iteration `by_iteration` or earlier."""
    lines = [
        "# Did the loop find what each demonstrator wanted?\n",
        "A run found it when a feature the recording's author accepts enters the fitted reward "
        "with the sign that means the preference (intended.yaml). Produced by "
        "`algae check-intended`.\n",
        "| Scenario | Seed | Wanted | Found | Features of the last reward (weight) |",
        "|---|---|---|---|---|",
    ]
    tally: dict[str, list[bool]] = {}
    for (_, scenario, seed), rewards in sorted(runs.items()):
        wanted = intended[scenario]
        k = found_at(rewards, wanted)
        said = "no" if k is None else ("initial" if k == 0 else f"added at iteration {k - 1}")
        tally.setdefault(scenario, []).append(k is not None and k - 1 <= by_iteration)
        features = ", ".join(f"`{s.name}` {w:+.3g}" for s, w in rewards[-1].terms)
        lines.append(f"| {scenario} | {seed} | {wanted.said} | {said} | {features} |")
    lines += ["", f"Found by iteration {by_iteration}:", ""]
    lines += [f"- {s}: {sum(t)} of {len(t)} runs" for s, t in sorted(tally.items())]
    return "\n".join(lines) + "\n"


def require_intended(keys, intended: Mapping[str, Intended], path: Path) -> None:
    missing = sorted({scenario for _, scenario, _ in keys} - set(intended))
    if missing:
        raise AlgaeError(f"{path}: no intended preference for scenario '{missing[0]}'")

"""Feature specification, ALGAE's first half: propose one missing feature, then its code.

Both queries take only learner-visible inputs: the scene description, the demonstrations, the
current best trajectory and the current features.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from algae.artifacts import STATUSES
from algae.domains import domain_for
from algae.domains.base import Scene
from algae.features.spec import CODE, FeatureSpec
from algae.features.values import code_values_many, remember_columns, stored_columns
from algae.lm.contexts import ProposeContext, SynthesizeContext
from algae.lm.parsing import parse_function, parse_proposal
from algae.lm.prompts import propose_prompt, synthesize_prompt
from algae.lm.session import Answer, Request, Session
from algae.sandbox import CodeRejected

ACCEPTED, REJECTED, FAILED, SKIPPED = STATUSES


@dataclass
class Outcome:
    """What one query came to, with everything needed to inspect it afterwards."""

    status: str
    reason: str = ""
    name: str = ""
    description: str = ""
    confidence: float = math.nan
    code: str = ""
    exchanges: list = field(default_factory=list)
    feature: FeatureSpec | None = None

    def exchanges_json(self) -> str:
        """Every exchange as JSON, without whether it came from the cache this time, so that a
        rerun on a warm cache writes the same bytes; a refusal by the checks is listed on the
        attempts that had one."""
        records = [
            {
                k: v
                for k, v in asdict(e).items()
                if k != "from_cache" and not (k == "rejection" and v is None)
            }
            for e in self.exchanges
        ]
        return json.dumps(records, sort_keys=True, ensure_ascii=False)

    def tokens(self) -> tuple[int, int]:
        sent = sum(e.usage.get("input_tokens", 0) for e in self.exchanges)
        got = sum(e.usage.get("output_tokens", 0) for e in self.exchanges)
        return sent, got


def _failed(answer: Answer, what: str) -> Outcome:
    return Outcome(FAILED, f"{what}: {answer.error}", exchanges=answer.exchanges)


def propose_feature(
    session: Session,
    prompts_dir: Path,
    scene: Scene,
    demos: np.ndarray,
    contrast_demo: int,
    best: np.ndarray,
    known: Sequence[FeatureSpec],
    descriptions: Sequence[str],
    l2: float,
    more: Sequence[tuple[Scene, np.ndarray]] = (),
) -> Outcome:
    """Ask for the one feature that explains what the demonstration did better than `best`.
    `more` holds demonstrations given in other scenes (where the learner asked): they weigh in
    the offline backend's evidence; the prompt shows the training scene's contrast."""
    prompt = propose_prompt(prompts_dir, scene, demos[contrast_demo], best, known, descriptions)
    context = ProposeContext(scene, demos, contrast_demo, best, tuple(known), l2, tuple(more))
    answer = session.ask(prompt, parse_proposal, context, context.digest())
    if answer.value is None:
        return _failed(answer, "no usable proposal")
    p = answer.value
    return Outcome(ACCEPTED, "", p.name, p.description, p.confidence, exchanges=answer.exchanges)


def synthesize_feature(
    session: Session, prompts_dir: Path, scene: Scene, name: str, description: str
) -> Outcome:
    """Ask for the feature's code, then check it statically and by running it in the sandbox."""
    (outcome,) = synthesize_features(session, prompts_dir, scene, [(name, description)])
    return outcome


def synthesize_features(
    session: Session, prompts_dir: Path, scene: Scene, wanted: Sequence[tuple[str, str]]
) -> list[Outcome]:
    """Ask for the code of several features of one scene. Each round's answers are checked in
    one sandbox run; code that fails is re-asked with the reason while the budget lasts."""
    requests = []
    for name, description in wanted:
        context = SynthesizeContext(scene, name, description)
        prompt = synthesize_prompt(prompts_dir, scene, name, description)
        requests.append(Request(prompt, parse_function, context, context.digest()))
    answers = session.ask_checked(requests, lambda codes: check_codes_on_scene(codes, scene))
    outcomes = []
    for (name, description), answer in zip(wanted, answers, strict=True):
        if answer.value is None:
            outcomes.append(_failed(answer, "no usable code"))
            continue
        outcome = Outcome(
            ACCEPTED, "", name, description, code=answer.value, exchanges=answer.exchanges
        )
        if answer.rejection:
            outcome.status, outcome.reason = REJECTED, answer.rejection
        else:
            outcome.feature = FeatureSpec(
                kind=CODE, label=name, description=description, code=answer.value
            )
        outcomes.append(outcome)
    return outcomes


def check_code_on_scene(code: str, scene: Scene) -> str:
    """'' if the code passes every check on the scene's trajectory set, else the reason."""
    return check_codes_on_scene([code], scene)[0]


def check_codes_on_scene(codes: Sequence[str], scene: Scene) -> list[str]:
    """For each code, '' if it passes every check on the scene's trajectory set, else why.

    Beyond the static checks and the sandbox's shape and finiteness checks, a feature must
    vary across the trajectory set: a constant one cannot change which trajectory is best.
    """
    if not codes:
        return []
    states = domain_for(scene.kind).trajectory_set(scene).states
    totals_of: dict[str, np.ndarray | CodeRejected] = dict(stored_columns(scene, states, codes))
    wanted = [code for code in dict.fromkeys(codes) if code not in totals_of]
    for code, result in zip(
        wanted, code_values_many([(code, [(scene, states)]) for code in wanted]), strict=True
    ):
        totals_of[code] = result if isinstance(result, CodeRejected) else result[0].sum(axis=-1)
    remember_columns(
        scene,
        states,
        {code: t for code in wanted if not isinstance(t := totals_of[code], CodeRejected)},
    )
    reasons = []
    for code in codes:
        totals = totals_of[code]
        if isinstance(totals, CodeRejected):
            reasons.append(str(totals))
            continue
        if np.ptp(totals) <= 1e-9 * max(1.0, float(np.abs(totals).max())):
            reasons.append(
                "the feature is constant over the trajectory set, so it cannot change any choice"
            )
        else:
            reasons.append("")
    return reasons

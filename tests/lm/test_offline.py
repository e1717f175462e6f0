from pathlib import Path

from algae.algorithm import fit, optimize
from algae.features.ranking import UniformPrior, rank_candidates
from algae.features.spec import FeatureSpec
from algae.lm.contexts import ProposeContext
from algae.lm.offline import OfflineBackend
from algae.user.benchmark import load_benchmark
from algae.user.oracle import collect

ROOT = Path(__file__).resolve().parents[2]
START = (FeatureSpec("distance", "goal"),)


def context(spec_file: str, seed: int = 0, known=START) -> ProposeContext:
    scenario = load_benchmark(ROOT / "scenes" / spec_file)
    got = collect(scenario, seed, 3, 50.0, 0)
    train = got.scenes[0]
    best = optimize(train, known, fit(train, got.demos, known, 0.1).weights)
    return ProposeContext(train, got.demos, 0, best.states, tuple(known), 0.1)


def test_backend_answers_in_the_requested_formats():
    from algae.lm.contexts import SynthesizeContext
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


def test_the_offline_identity_covers_every_module_an_answer_loads(tmp_path):
    """A change to any module that computes an offline answer changes the cache key: no
    stale answer is replayed. The answer runs in a fresh process, so whatever it loads shows."""
    import pickle
    import subprocess
    import sys

    from algae.lm.contexts import SynthesizeContext
    from algae.lm.offline import answer_source_files

    ctx = context("gridrobot_stove.yaml")
    contexts = tmp_path / "contexts.pickle"
    name, description = "proximity(stove, r=1.5)", "closeness to the stove"
    contexts.write_bytes(pickle.dumps([ctx, SynthesizeContext(ctx.scene, name, description)]))
    script = (
        "import pickle, sys\n"
        "from algae.features.ranking import UniformPrior\n"
        "from algae.lm.offline import OfflineBackend\n"
        "backend = OfflineBackend(UniformPrior())\n"
        f"for c in pickle.loads(open({str(contexts)!r}, 'rb').read()):\n"
        "    backend.complete('', [], c)\n"
        "print('\\n'.join(m.__file__ for n, m in sorted(sys.modules.items())\n"
        "                 if n.startswith('algae') and getattr(m, '__file__', None)))\n"
    )
    loaded = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, check=True
    ).stdout.split()
    covered = {str(p) for p in answer_source_files()}
    assert loaded and set(loaded) <= covered, sorted(set(loaded) - covered)
    for module in ("irl.py", "features/values.py", "lm/smollm.py", "domains/grid.py"):
        assert any(path.endswith(module) for path in covered)


def test_once_the_reward_holds_the_true_one_an_answer_says_it_is_unlikely():
    """Asked anyway (validation can fail on a right reward), the backend names its best
    candidate, and its confidence says that probably nothing is missing."""
    from algae.lm.parsing import parse_proposal

    known = (*START, FeatureSpec("proximity", "stove", 1.5))
    ctx = context("gridrobot_stove.yaml", known=known)
    ranked = rank_candidates(ctx, UniformPrior())
    assert ranked and sum(r.posterior for r in ranked) <= 0.5
    proposal = parse_proposal(OfflineBackend(UniformPrior()).complete("", [], ctx).text)
    assert proposal.name == ranked[0].spec.name and proposal.confidence < 0.5


def _ranked(*evidence_and_posterior):
    from algae.features.ranking import Ranked

    return [
        Ranked(FeatureSpec("distance", f"object_{i}"), f"distance to object {i}", e, -1.0, p)
        for i, (e, p) in enumerate(evidence_and_posterior)
    ]


def test_a_weak_but_positive_best_candidate_is_named_with_its_low_confidence(monkeypatch):
    """ALGAE asks only after validation failed: the answer names the best candidate even when
    the posterior that anything is missing is below one half."""
    import json

    import algae.lm.offline as offline

    ctx = context("gridrobot_stove.yaml")
    monkeypatch.setattr(offline, "rank_candidates", lambda c, p: _ranked((1.2, 0.05), (0.9, 0.04)))
    reply = OfflineBackend(UniformPrior()).complete("", [], ctx)
    assert json.loads(reply.text) == {
        "name": "distance(object_0)",
        "description": "distance to object 0",
        "confidence": 0.05,
    }


def test_no_candidate_that_predicts_held_out_demos_better_means_no_answer(monkeypatch):
    import algae.lm.offline as offline

    ctx = context("gridrobot_stove.yaml")
    monkeypatch.setattr(offline, "rank_candidates", lambda c, p: _ranked((0.0, 0.3), (-0.5, 0.2)))
    reply = OfflineBackend(UniformPrior()).complete("", [], ctx)
    assert "No feature I can express predicts the held-out demonstrations" in reply.text


def test_a_prior_favoured_candidate_is_named_while_any_candidate_has_positive_evidence(
    monkeypatch,
):
    """With a language prior the most probable candidate need not have the best evidence;
    the backend declines only where no candidate predicts held-out demonstrations better."""
    import json

    import algae.lm.offline as offline

    ctx = context("gridrobot_stove.yaml")
    monkeypatch.setattr(offline, "rank_candidates", lambda c, p: _ranked((-0.1, 0.3), (0.4, 0.2)))
    reply = OfflineBackend(UniformPrior()).complete("", [], ctx)
    assert json.loads(reply.text)["name"] == "distance(object_0)"


def test_the_proposal_counts_the_plan_the_user_rejected():
    """propose is asked only after the user judged the plan worse than their demonstrations:
    the evidence holds that verdict beside the demonstrations."""
    import numpy as np

    ctx = context("gridrobot_stove.yaml")
    training = ctx.training
    assert training.rejected is not None
    np.testing.assert_array_equal(training.rejected, ctx.best[None])
    (ranked, *_) = rank_candidates(ctx, UniformPrior())
    assert ranked.evidence > 0

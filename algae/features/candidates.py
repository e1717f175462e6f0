"""The learner's candidate features for a scene, and the evidence the demonstrations give each.

Candidates come from the learner-visible scene alone: every feature kind of the scene's domain
(algae/features/vocabulary.py) over every object type present, or every axis. A kind with a
continuous parameter (a radius, a height) is a family, not one candidate: its parameter is
fitted to the demonstrations by profile likelihood (the IRL weights refitted at each value: a
grid spanning the values that the kind's `span` takes over the scene's trajectory set, then a
bounded scalar search around the best grid point), never picked from a list.

Candidates are compared by held-out evidence: the leave-one-demonstration-out predictive
log-likelihood gained over the known features, the weights refitted without the held-out
demonstration at every value of the parameter and the values' predictions averaged by how well
each fits the rest. A feature (or a parameter) that only fits the demonstrations it was fitted
to gains nothing held out, which a raw likelihood gain cannot tell.

A plan the user has judged worse than their demonstrations is held-out evidence too: the
user's verdict is a choice between what they demonstrated and the plan, which the reward
fitted without that demonstration predicts as MaxEnt predicts any choice (held_out_folds).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from algae.domains import domain_for
from algae.domains.base import Scene
from algae.errors import AlgaeError
from algae.features.spec import FeatureSpec
from algae.features.values import demo_feature_matrix, feature_matrix
from algae.features.vocabulary import AXES, AXIS, FeatureKind, feature_code
from algae.irl import (
    Scenes,
    Standardized,
    fit_maxent_scenes,
    log_partition,
    logsumexp,
    stacked_sets,
)

#: Parameter values tried before the bounded search, evenly over the kind's span in the set.
PROFILE_POINTS = 16
#: The bounded search stops at this fraction of the span.
PROFILE_TOLERANCE = 1e-3


@dataclass(frozen=True)
class Family:
    """One kind over one object type (or axis): a candidate, or a family of them by r."""

    kind: FeatureKind
    object: str

    @property
    def parametric(self) -> bool:
        return self.kind.parameter is not None

    def spec(self, r: float | None = None) -> FeatureSpec:
        return FeatureSpec(self.kind.name, self.object, r if self.parametric else None)


def families(scene: Scene) -> list[Family]:
    """Every kind of the scene's domain over every object type (or axis), in a fixed order."""
    kinds = domain_for(scene.kind).kinds.values()
    out = []
    for kind in kinds:
        targets = AXES if kind.takes == AXIS else scene.object_types()
        out += [Family(kind, target) for target in targets]
    return out


def candidate_code(scene: Scene, spec: FeatureSpec, description: str) -> str | None:
    """Source of `feature(states, scene)` for a feature of the scene's vocabulary; None for a
    feature the domain does not offer in this scene."""
    domain = domain_for(scene.kind)
    try:
        domain.check_feature(scene, spec)
    except AlgaeError:
        return None
    return feature_code(domain.kinds[spec.kind], spec, description)


def round_parameter(r: float) -> float:
    """Three significant digits: finer than any demonstration can tell, and a readable name."""
    return float(f"{r:.3g}")


def _span_values(scene: Scene, states: np.ndarray, family: Family) -> np.ndarray:
    """The values of the family's span kind (its parameter-free twin) at the states."""
    spanning = FeatureSpec(family.kind.span or "", family.object)
    return domain_for(scene.kind).state_features(scene, states, spanning)


def parameter_span(scene: Scene, states: np.ndarray, family: Family) -> tuple[float, float]:
    """Where the family's parameter can matter: the range of its span kind's values over the
    states (a radius below the nearest approach makes the feature zero, one beyond the
    farthest makes it the plain distance)."""
    values = _span_values(scene, states, family)
    return float(values.min()), float(values.max())


def typical_parameter(scene: Scene, states: np.ndarray, family: Family) -> float:
    """With no demonstration to fit it (a model shown only the task and the scene): the median
    of the span kind's values over the scene's trajectory set, a size the scene itself
    suggests. LM-Reward keeps it; LM-Feature refits it to the demonstrations (fit_parameter)."""
    return round_parameter(float(np.median(_span_values(scene, states, family))))


def scene_only_candidates(scene: Scene) -> list[FeatureSpec]:
    """One candidate per family, parameters at their typical value: what a model shown only
    the task and the scene could name."""
    states = domain_for(scene.kind).trajectory_set(scene).states
    out = []
    for family in families(scene):
        if family.parametric:
            r = typical_parameter(scene, states, family)
            if r <= 0:
                continue
            out.append(family.spec(r))
        else:
            out.append(family.spec())
    return out


@dataclass(frozen=True)
class Evidence:
    """A candidate with its parameter fitted, and what the demonstrations say of it (nats)."""

    spec: FeatureSpec
    #: leave-one-out predictive log-likelihood gained over the known features, and that of the
    #: user's verdicts on rejected plans
    held_out: float
    in_sample: float  # log-likelihood gained by the fit on every demonstration
    #: per held-out demonstration (every scene's, in order), then per verdict, its predictive
    #: log-likelihood gained over the known features': what the held-out sum is made of, so
    #: that the lead of one candidate over another has a standard error (algae/asking.py)
    fold_gains: tuple[float, ...] = ()


@dataclass(frozen=True)
class Training:
    """The demonstrations the evidence comes from: per training scene, the scene, its
    trajectory set's states and the demonstrations given in it. The first scene is the one the
    candidates and their parameters' spans come from; the others (scenes a user was asked to
    demonstrate in) hold the same object types."""

    scenes: tuple[Scene, ...]
    set_states: tuple[np.ndarray, ...]
    demos: tuple[np.ndarray, ...]
    #: plans in the primary scene that the user judged worse than their demonstrations there
    #: (a failed validation), (plans, horizon, state length); none before the loop
    rejected: np.ndarray | None = None

    @staticmethod
    def of(
        given: Sequence[tuple[Scene, np.ndarray]], rejected: np.ndarray | None = None
    ) -> Training:
        return Training(
            tuple(scene for scene, _ in given),
            tuple(domain_for(scene.kind).trajectory_set(scene).states for scene, _ in given),
            tuple(demos for _, demos in given),
            rejected,
        )

    @property
    def primary(self) -> Scene:
        return self.scenes[0]

    def columns(self, spec: FeatureSpec) -> Scenes:
        """Per scene, the feature's sums over the set and over the demonstrations."""
        out = []
        for scene, states, demos in zip(self.scenes, self.set_states, self.demos, strict=True):
            domain = domain_for(scene.kind)
            out.append(
                (
                    domain.state_features(scene, states, spec).sum(axis=-1),
                    domain.state_features(scene, demos, spec).sum(axis=-1),
                )
            )
        return tuple(out)

    def rejected_column(self, spec: FeatureSpec) -> np.ndarray:
        """The feature's sums over each rejected plan (none: an empty column)."""
        if self.rejected is None:
            return np.zeros(0)
        domain = domain_for(self.primary.kind)
        return domain.state_features(self.primary, self.rejected, spec).sum(axis=-1)


def known_matrices(training: Training, known: Sequence[FeatureSpec]) -> Scenes:
    """Per training scene, the known features over its set and over its demonstrations."""
    out = []
    for scene, demos in zip(training.scenes, training.demos, strict=True):
        domain = domain_for(scene.kind)
        trajectories = domain.trajectory_set(scene)
        set_phi = feature_matrix(domain, scene, trajectories.states, known)
        out.append(
            (set_phi, demo_feature_matrix(domain, scene, trajectories, set_phi, demos, known))
        )
    return tuple(out)


def known_rejected(
    training: Training, known: Sequence[FeatureSpec], set_phi: np.ndarray
) -> np.ndarray:
    """Φ of the known features over the rejected plans, (plans, features); `set_phi` is theirs
    over the primary scene's set (known_matrices made it), from which a plan that is a member
    of the set takes its row."""
    if training.rejected is None:
        return np.zeros((0, len(known)))
    scene = training.primary
    domain = domain_for(scene.kind)
    trajectories = domain.trajectory_set(scene)
    return demo_feature_matrix(domain, scene, trajectories, set_phi, training.rejected, known)


def _choice(chosen: np.ndarray, other: np.ndarray, weights: np.ndarray) -> float:
    """log p(chosen over other) under MaxEnt's choice between the two."""
    return float(chosen @ weights) - log_partition(np.stack([chosen, other]), weights)


def _averaged(fitted: Sequence[float], predicted: Sequence[float]) -> float:
    """A prediction averaged over a parameter's values, each weighted by how well it fits
    the demonstrations it was fitted to (the posterior over the values, uniform before)."""
    if len(predicted) == 1:
        return predicted[0]
    return logsumexp(np.add(fitted, predicted)) - logsumexp(np.array(fitted))


def held_out_folds(
    options: Sequence[Scenes], l2: float, rejected: Sequence[np.ndarray] | None = None
) -> tuple[float, ...]:
    """Per demonstration of every scene, log p(τ_i | the others), where `options` are the
    values of a parameter (per value, the (set Φ, demonstrations' Φ) of each scene; one option
    where there is none). Each fold fits every option to the remaining demonstrations and
    averages their predictions of τ_i, each weighted by how well it fits them (the posterior
    over the values, uniform before the data). Taking only the best-fitting value instead
    would score a held-out demonstration as if that value were certain: a radius fitted to a
    few demonstrations sits at the edge of their closest approach, and one that comes closer
    would lose everything. With one demonstration nothing can be held out: one entry, the
    best option's in-sample log-likelihood.

    Then, per plan the user rejected in the primary scene (`rejected`: per option, the plans'
    Φ), the user's verdict: log p(a demonstration is chosen over the plan), MaxEnt's choice
    between the two, under the fit that did not see that demonstration, averaged over the
    primary scene's folds. A reward fitted to a demonstration prefers it to almost anything,
    so the verdict is scored held out as the demonstration is; a feature that tells the plan
    from the demonstrations, in the direction the user chose, gains."""
    judged_plans = [np.zeros((0, 0))] * len(options) if rejected is None else list(rejected)
    plans = len(judged_plans[0])
    folds = [(s, i) for s, (_, demo_phi) in enumerate(options[0]) for i in range(len(demo_phi))]
    if len(folds) < 2:
        fits = [fit_maxent_scenes(option, l2) for option in options]
        fitted = [fit.log_likelihood for fit in fits]
        verdicts = [
            _averaged(
                fitted,
                [
                    _choice(option[0][1][0], plans_phi[j], fit.weights)
                    for option, plans_phi, fit in zip(options, judged_plans, fits, strict=True)
                ],
            )
            for j in range(plans)
        ]
        return (max(fitted), *verdicts)
    scores = []
    judged: list[list[float]] = [[] for _ in range(plans)]
    # a fold keeps every set and drops one demonstration: the sets' standardization is shared
    standards = [Standardized.of(option) for option in options]
    for s, i in folds:
        fitted, predicted = [], []
        choices: list[list[float]] = [[] for _ in range(plans)]
        for o, option in enumerate(options):
            kept = [
                (set_phi, np.delete(demo_phi, i, axis=0) if t == s else demo_phi)
                for t, (set_phi, demo_phi) in enumerate(option)
            ]
            fit = fit_maxent_scenes(kept, l2, standards[o])
            set_phi, demo_phi = option[s]
            fitted.append(fit.log_likelihood)
            predicted.append(float(demo_phi[i] @ fit.weights) - log_partition(set_phi, fit.weights))
            if s == 0:
                for j in range(plans):
                    choices[j].append(_choice(demo_phi[i], judged_plans[o][j], fit.weights))
        scores.append(_averaged(fitted, predicted))
        for j in range(plans if s == 0 else 0):
            judged[j].append(_averaged(fitted, choices[j]))
    return (*scores, *(float(np.mean(v)) for v in judged))


@dataclass(frozen=True)
class Baseline:
    """The known features' matrices per training scene and their own log-likelihoods, shared
    by every candidate."""

    scenes: Scenes
    l2: float
    in_sample: float
    #: held_out_folds of the known features alone: the demonstrations', then the verdicts'
    folds: tuple[float, ...]
    #: Φ of the known features over the rejected plans, (plans, features)
    rejected: np.ndarray

    @staticmethod
    def of(scenes: Scenes, l2: float, rejected: np.ndarray | None = None) -> Baseline:
        known = stacked_sets(scenes).shape[1]
        rejected = np.zeros((0, known)) if rejected is None else rejected
        folds = held_out_folds([scenes], l2, [rejected])
        return Baseline(
            tuple(scenes), l2, fit_maxent_scenes(scenes, l2).log_likelihood, folds, rejected
        )

    @property
    def held_out(self) -> float:
        return sum(self.folds)

    def held_out_gain(
        self, options: Sequence[Scenes], rejected: Sequence[np.ndarray]
    ) -> tuple[float, tuple[float, ...]]:
        """The held-out log-likelihood that the options (each with the candidate's column)
        gain over the known features, in all and per held-out datum (each demonstration,
        then each verdict); `rejected` holds per option the candidate's column over the
        rejected plans."""
        plans = [np.hstack([self.rejected, column[:, None]]) for column in rejected]
        folds = held_out_folds(options, self.l2, plans)
        return sum(folds) - self.held_out, tuple(
            f - b for f, b in zip(folds, self.folds, strict=True)
        )

    @property
    def set_phi(self) -> np.ndarray:
        """The known features over every scene's set, stacked."""
        return stacked_sets(self.scenes)

    def with_column(self, columns: Scenes) -> Scenes:
        return tuple(
            (np.hstack([set_phi, set_column[:, None]]), np.hstack([demo_phi, demo_column[:, None]]))
            for (set_phi, demo_phi), (set_column, demo_column) in zip(
                self.scenes, columns, strict=True
            )
        )

    def gain(self, columns: Scenes) -> float:
        return fit_maxent_scenes(self.with_column(columns), self.l2).log_likelihood - self.in_sample


@dataclass(frozen=True)
class Profile:
    """A family's parameter fitted by profile likelihood, and the grid it was searched on."""

    value: float  # the fitted parameter: the grid's best, refined by the bounded search
    grid: tuple[float, ...]  # the grid values that make an informative feature, in order
    columns: dict[float, Scenes]  # the feature's columns at each grid value (and at `value`)


def fit_parameter(training: Training, family: Family, base: Baseline) -> Profile | None:
    """The parameter of a parametric family fitted to the training demonstrations by profile
    likelihood with the known features of `base` in the reward: the IRL weights refitted at
    each of PROFILE_POINTS values evenly over the span that the family's span kind takes over
    the primary scene's set, then a bounded search between the best one's neighbours. None
    where no value makes a feature that varies over the sets apart from the known ones.

    The one fitter of a continuous parameter: ALGAE's candidate search (evaluate_family) and
    the LM-Feature baseline (algae/baselines.py) both call it, so neither is fitted better."""

    def columns(r: float | None) -> Scenes:
        return training.columns(family.spec(r))

    lo, hi = parameter_span(training.primary, training.set_states[0], family)
    if not hi - lo > 1e-9:
        return None
    grid = [
        round_parameter(lo + (hi - lo) * (i + 0.5) / PROFILE_POINTS) for i in range(PROFILE_POINTS)
    ]
    grid = [r for r in dict.fromkeys(grid) if r > 0]
    by_value = {r: columns(r) for r in grid}
    usable = [r for r in grid if _informative(stacked_sets(by_value[r]), base.set_phi)]
    if not usable:
        return None
    r = _profile_maximum(usable, by_value, base, lo, hi, columns)
    chosen = by_value.get(r) or columns(r)
    if not _informative(stacked_sets(chosen), base.set_phi):
        return None
    return Profile(r, tuple(usable), {**by_value, r: chosen})


def evaluate_family(training: Training, family: Family, base: Baseline) -> Evidence | None:
    """The family's candidate with its parameter fitted, and its evidence; None where no value
    of the parameter makes a feature that varies over the sets apart from the known ones."""
    if not family.parametric:
        spec = family.spec()
        made = training.columns(spec)
        if not _informative(stacked_sets(made), base.set_phi):
            return None
        held_out, fold_gains = base.held_out_gain(
            [base.with_column(made)], [training.rejected_column(spec)]
        )
        return Evidence(spec, held_out, base.gain(made), fold_gains)
    profile = fit_parameter(training, family, base)
    if profile is None:
        return None
    held_out, fold_gains = base.held_out_gain(
        [base.with_column(profile.columns[v]) for v in profile.grid],
        [training.rejected_column(family.spec(v)) for v in profile.grid],
    )
    chosen = profile.columns[profile.value]
    return Evidence(family.spec(profile.value), held_out, base.gain(chosen), fold_gains)


def _profile_maximum(usable, made, base: Baseline, lo: float, hi: float, columns) -> float:
    """The parameter of highest likelihood: the best grid point, refined by a bounded search
    between its neighbours on the grid."""
    gains = [base.gain(made[r]) for r in usable]
    best = int(np.argmax(gains))
    left = usable[best - 1] if best > 0 else lo
    right = usable[best + 1] if best + 1 < len(usable) else hi
    if not right - left > 1e-9:
        return usable[best]

    def negative_gain(r: float) -> float:
        made_at = columns(round_parameter(r))
        if not _informative(stacked_sets(made_at), base.set_phi):
            return np.inf
        return -base.gain(made_at)

    # a value that leaves the feature uninformative scores inf, which makes scipy's parabolic
    # step nan (and say so); the search then steps by golden section, as it should
    with np.errstate(invalid="ignore"):
        from scipy.optimize import minimize_scalar  # here: 0.27 s to import, seldom needed

        found = minimize_scalar(
            negative_gain,
            bounds=(left, right),
            method="bounded",
            options={"xatol": PROFILE_TOLERANCE * (hi - lo)},
        )
    refined = round_parameter(float(found.x))
    if refined > 0 and np.isfinite(found.fun) and -found.fun > gains[best]:
        return refined
    return usable[best]


def _informative(column: np.ndarray, known: np.ndarray) -> bool:
    """The column varies over the set and is not (almost) a copy of a known feature."""
    if np.ptp(column) < 1e-9 * max(1.0, float(np.abs(column).max())):
        return False
    for j in range(known.shape[1]):
        other = known[:, j]
        if np.ptp(other) > 0 and abs(np.corrcoef(column, other)[0, 1]) > 0.9999:
            return False
    return True


def rank_by_evidence(
    training: Training, base: Baseline, skip: Sequence[tuple[str, str]] = ()
) -> list[Evidence]:
    """Every candidate family of the training scenes not in `skip` ((kind, object) pairs), with
    its parameter fitted and its evidence, best held-out evidence first (ties, to 0.01 nats:
    the candidate without a fitted parameter, then in-sample gain, then the families' order)."""
    found = []
    for family in families(training.primary):
        if (family.kind.name, family.object) in skip:
            continue
        evidence = evaluate_family(training, family, base)
        if evidence is not None:
            found.append(evidence)
    order = sorted(
        range(len(found)),
        key=lambda i: (
            -round(found[i].held_out, 2),
            found[i].spec.radius is not None,
            -found[i].in_sample,
            i,
        ),
    )
    return [found[i] for i in order]

"""Forward selection of the missing effects by an information criterion: the one engine.

Generic over the thing being fitted: a plug-in (`Problem`) says how its base model is
fitted, which candidates remain, how one more (or one fewer) is fitted and when the
residuals are at the noise level; the rules are here once. The vertical workflow's
plug-in (workflow.py) names quarter-car effects, the lateral one's (lateral.py) play at
a joint of a MacPherson corner.

Each round fits every remaining candidate added to the current model (all parameters of
the model refitted jointly, from the current values) and scores it against the current
model: score_delta = BIC(current) - BIC(candidate), both with the current model's
residual autocorrelation time, so that all candidates of a round share one effective
sample size and rank by their chi^2 improvement less the penalty of their parameters. A
plug-in may only screen a candidate (one cheap step); the best screened ones are then
fitted to convergence (`REFINE_MAX`, `REFINE_SHARE`). The best candidate is named when
its score_delta exceeds `MARGIN`; candidates within the plug-in's `alias_margin` of the
best are its aliases, and the first of them in the plug-in's order is named. The
enlarged model becomes the current one and the next round starts. Selection stops when
no candidate passes, when none is left, or, once an effect was named, when the
residuals are at the noise level. A backward pass (where the plug-in asks for it) then
drops named effects that the others have made redundant; the final model refitted
without each of its effects gives their contributions.

Noise level: normalised residual variance at most `NOISE_VARIANCE_MAX` and no residual
region (the plug-in's: where.localise, where.curve_regions).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Generic, Literal, Protocol, TypeVar

from backend.i18n import N_

# BIC difference for "very strong" evidence (Kass and Raftery 1995): the odds of the
# enlarged model over the current one exceed e^5 ~ 150 to 1.
MARGIN = 10.0
NOISE_VARIANCE_MAX = 1.5
# Screened candidates fitted fully each round: the best, and the next ones (up to
# REFINE_MAX in all) whose screened score reaches REFINE_SHARE of the best's.
REFINE_MAX = 3
REFINE_SHARE = 0.5
StopReason = Literal["noise_level", "no_candidate_passes", "no_candidates_left"]
FractionFn = Callable[[float, str], None]
MessageFn = Callable[[str], None]


class Fit(Protocol):
    """What the engine needs of a fitted model: its score and residual autocorrelation."""

    @property
    def tau_(self) -> float:
        """Integrated autocorrelation time of the residuals (dimensionless)."""
        ...

    @property
    def variance_(self) -> float:
        """Normalised residual variance (1 = noise)."""
        ...

    @property
    def screened_(self) -> bool:
        """Only screened (one step), not fitted to convergence."""
        ...

    def score(self, tau: float | None = None) -> float:
        """BIC of the fit, with its own or the given autocorrelation time."""
        ...


C = TypeVar("C", bound=Hashable)
F = TypeVar("F", bound=Fit)


class Problem(Protocol[C, F]):
    """A plug-in: the model being enlarged and its candidates (a candidate is hashable)."""

    base_label: str  # what the base fit frees, for progress
    alias_margin: float  # BIC within which trials of a round are aliases (0: none)
    drop_redundant: bool  # run the backward pass

    def base(self, say: MessageFn) -> F:
        """The base model fitted."""
        ...

    def added(self, fit: F) -> tuple[C, ...]:
        """The candidates a fitted model has on top of the base, in the order added."""
        ...

    def remaining(self, fit: F) -> Sequence[C]:
        """The candidates not yet in a fitted model, in the plug-in's order."""
        ...

    def label(self, candidate: C) -> str:
        """A candidate's name in progress messages."""
        ...

    def trial(self, current: F, candidate: C, say: MessageFn, label: str) -> F:
        """The current model with one more candidate, screened or fitted."""
        ...

    def refine(self, screened: F, candidate: C, say: MessageFn) -> F:
        """A screened trial fitted to convergence."""
        ...

    def without(self, current: F, candidate: C, say: MessageFn) -> F:
        """The current model refitted without one of its candidates."""
        ...

    def refit(self, fit: F, say: MessageFn) -> F:
        """A model fitted to convergence from its own values (after the backward pass)."""
        ...

    def regions(self, fit: F) -> Sequence[object]:
        """Where a fitted model's residuals exceed the noise (empty: nowhere)."""
        ...


def at_noise_level(problem: Problem[C, F], fit: F) -> bool:
    """Normalised residual variance near 1 and no significant residual region."""
    return fit.variance_ <= NOISE_VARIANCE_MAX and not problem.regions(fit)


@dataclass(frozen=True)
class Trial(Generic[C, F]):
    """One candidate fitted on top of the current model and scored against it."""

    candidate: C
    fit: F
    score_delta: float
    screened: bool  # only screened (one Gauss-Newton step), not fitted to convergence


@dataclass(frozen=True)
class Step(Generic[C, F]):
    """A named effect: the winning trial of a round, all the round's trials, its aliases."""

    chosen: Trial[C, F]
    trials: tuple[Trial[C, F], ...]
    aliases: tuple[C, ...] = ()  # fit about as well as the chosen (Problem.alias_margin)


@dataclass(frozen=True)
class Selection(Generic[C, F]):
    """The forward selection's outcome: base fit, named steps, final fit, why it stopped."""

    base: F
    steps: tuple[Step[C, F], ...]
    final: F
    stop: StopReason
    at_noise_level: bool  # the final model's residuals
    last_trials: tuple[Trial[C, F], ...]  # the round that named nothing (empty otherwise)
    # The final model without each of its effects (score_delta: BIC without - BIC with).
    contributions: tuple[Trial[C, F], ...]
    removed: tuple[C, ...]  # named, then dropped by the backward pass


def _trial(current: F, candidate: C, fit: F) -> Trial[C, F]:
    return Trial(candidate, fit, current.score() - fit.score(current.tau_), fit.screened_)


def _refine(
    problem: Problem[C, F], current: F, trials: list[Trial[C, F]], say: FractionFn, fraction: float
) -> list[Trial[C, F]]:
    """The trials with the best screened candidates fitted fully (see `REFINE_MAX`)."""
    if not any(t.screened for t in trials):
        return trials
    ranked = sorted(trials, key=lambda t: -t.score_delta)
    top = ranked[0].score_delta
    chosen = [
        t for t in ranked[:REFINE_MAX] if t is ranked[0] or t.score_delta >= REFINE_SHARE * top
    ]
    out = list(trials)
    for t in chosen:
        if not t.screened:
            continue
        say(fraction, f"fitting {problem.label(t.candidate)}")
        fit = problem.refine(t.fit, t.candidate, lambda m: say(fraction, m))
        out[out.index(t)] = _trial(current, t.candidate, fit)
    return out


def _drop_one(
    problem: Problem[C, F], known: dict[frozenset[C], F], current: F, say: FractionFn
) -> list[Trial[C, F]]:
    """The current model refitted without each added candidate, scored against it.

    A structure fitted before (the base, a model of an earlier round) is not refitted.
    """
    added = problem.added(current)
    out = []
    for cand in added:
        key = frozenset(c for c in added if c != cand)
        fit = known.get(key)
        if fit is None:
            say(0.92, f"refitting without {problem.label(cand)}")
            fit = problem.without(current, cand, lambda m: say(0.92, m))
            known[key] = fit
        out.append(Trial(cand, fit, fit.score() - current.score(fit.tau_), False))
    return out


def forward_selection(
    problem: Problem[C, F], progress: FractionFn | None = None
) -> Selection[C, F]:
    """Name what the plug-in's base model misses, one round at a time.

    After the forward rounds, a backward pass (`Problem.drop_redundant`) refits the
    enlarged model without each named effect and drops the weakest while dropping it
    costs no more than `MARGIN` (an effect named early can become redundant once later
    ones are in).
    """

    def say(fraction: float, message: str) -> None:
        if progress:
            progress(fraction, message)

    say(0.02, f"fitting the base model ({problem.base_label})")
    current = problem.base(lambda m: say(0.03, m))
    base_fit = current
    known: dict[frozenset[C], F] = {frozenset(): base_fit}
    steps: list[Step[C, F]] = []
    last: tuple[Trial[C, F], ...] = ()
    # Progress: each round's share shrinks as the candidates do.
    total = sum(range(1, len(problem.remaining(base_fit)) + 1)) or 1
    done = 0
    while True:
        if steps and at_noise_level(problem, current):
            stop: StopReason = "noise_level"
            break
        remaining = problem.remaining(current)
        if not remaining:
            stop = "no_candidates_left"
            break
        trials = []
        for cand in remaining:
            fraction = 0.05 + 0.85 * done / total
            label = f"round {len(steps) + 1}: {problem.label(cand)}"
            say(fraction, f"{label} ({len(trials) + 1}/{len(remaining)})")
            fit = problem.trial(current, cand, lambda m, f=fraction: say(f, m), label)
            trials.append(_trial(current, cand, fit))
            done += 1
        trials = _refine(problem, current, trials, say, 0.05 + 0.85 * done / total)
        fitted = [t for t in trials if not t.screened]
        top = max(t.score_delta for t in fitted)
        if top <= MARGIN:
            stop = "no_candidate_passes"
            last = tuple(trials)
            break
        # In the plug-in's order: with no alias margin, the first of the best.
        best, *aliases = [t for t in fitted if t.score_delta >= top - problem.alias_margin]
        steps.append(Step(best, tuple(trials), tuple(t.candidate for t in aliases)))
        say(0.05 + 0.85 * done / total, f"named {problem.label(best.candidate)}")
        current = best.fit
        known[frozenset(problem.added(current))] = current
    if problem.drop_redundant:
        say(0.92, N_("checking each named effect is still needed"))
    removed: list[C] = []
    drops = _drop_one(problem, known, current, say)
    while problem.drop_redundant and drops and min(t.score_delta for t in drops) <= MARGIN:
        weakest = min(drops, key=lambda t: t.score_delta)
        removed.append(weakest.candidate)
        current = weakest.fit
        drops = _drop_one(problem, known, current, say)
    if removed:
        # The backward pass fitted loosely: the final model is fitted to convergence.
        say(0.95, N_("refitting the final model"))
        current = problem.refit(current, lambda m: say(0.95, m))
    quiet = at_noise_level(problem, current)
    if quiet:
        stop = "noise_level"
    return Selection(
        base_fit, tuple(steps), current, stop, quiet, last, tuple(drops), tuple(removed)
    )

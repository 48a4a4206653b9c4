"""Forward selection of the missing effects by an information criterion.

Each round fits every remaining candidate added to the current model (all parameters of
the model refitted jointly, from the current values) and scores it against the current
model: score_delta = BIC(current) - BIC(candidate), both with the current model's
residual autocorrelation time (estimator.JointFit.score), so that all candidates of a
round share one effective sample size and rank by their chi^2 improvement less the
penalty of their parameters. The best candidate is named when its
score_delta exceeds `MARGIN`; the enlarged model becomes the current one and the next
round starts. Selection stops when no candidate passes, when none is left, or, once an
effect was named, when the residuals are at the noise level. A backward pass then drops
named effects that the others have made redundant (`forward_selection`).

Noise level: normalised residual variance at most `NOISE_VARIANCE_MAX` and no residual
region (where.localise).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from backend.diagnostics.discrepancy.candidates import Candidate, Structure
from backend.diagnostics.discrepancy.estimator import JointFit, RunData
from backend.diagnostics.discrepancy.where import localise

# BIC difference for "very strong" evidence (Kass and Raftery 1995): the odds of the
# enlarged model over the current one exceed e^5 ~ 150 to 1.
MARGIN = 10.0
NOISE_VARIANCE_MAX = 1.5
# Screened candidates fitted fully each round: the best, and the next ones (up to
# REFINE_MAX in all) whose screened score reaches REFINE_SHARE of the best's.
REFINE_MAX = 3
REFINE_SHARE = 0.5
# The backward pass's refits without an effect.
DROP_MAX_NFEV = 8
DROP_TOLERANCE = 1e-2
StopReason = Literal["noise_level", "no_candidate_passes", "no_candidates_left"]
FractionFn = Callable[[float, str], None]


@dataclass(frozen=True)
class Trial:
    """One candidate fitted on top of the current model and scored against it."""

    candidate: Candidate
    fit: JointFit
    score_delta: float
    screened: bool  # only screened (one Gauss-Newton step), not fitted to convergence


@dataclass(frozen=True)
class Step:
    """A named effect: the winning trial of a round and all the round's trials."""

    chosen: Trial
    trials: tuple[Trial, ...]


@dataclass(frozen=True)
class Selection:
    """The forward selection's outcome: base fit, named steps, final fit, why it stopped."""

    base: JointFit
    steps: tuple[Step, ...]
    final: JointFit
    stop: StopReason
    at_noise_level: bool  # the final model's residuals
    last_trials: tuple[Trial, ...]  # the round that named nothing (empty otherwise)
    # The final model without each of its effects (score_delta: BIC without - BIC with).
    contributions: tuple[Trial, ...]
    removed: tuple[str, ...]  # named, then dropped by the backward pass


def at_noise_level(fit: JointFit, data: RunData) -> bool:
    """Normalised residual variance near 1 and no significant residual region."""
    return fit.variance_ <= NOISE_VARIANCE_MAX and not localise(data.targets, fit.predict(data))


def _trial(current: JointFit, cand: Candidate, fit: JointFit) -> Trial:
    return Trial(cand, fit, current.score() - fit.score(current.tau_), fit.screened_)


def _refine(
    current: JointFit,
    trials: list[Trial],
    data: RunData,
    say: FractionFn,
    fraction: float,
) -> list[Trial]:
    """The trials with the best screened candidates fitted fully (see `REFINE_MAX`)."""
    ranked = sorted(trials, key=lambda t: -t.score_delta)
    top = ranked[0].score_delta
    chosen = [
        t for t in ranked[:REFINE_MAX] if t is ranked[0] or t.score_delta >= REFINE_SHARE * top
    ]
    out = list(trials)
    for t in chosen:
        say(fraction, f"fitting {t.candidate.name}")
        s = t.fit.outcome_.x[: len(data.models)]
        fit = JointFit(t.fit.structure).fit(
            data, s, t.fit.params_, lambda m: say(fraction, m), t.candidate.name
        )
        out[out.index(t)] = _trial(current, t.candidate, fit)
    return out


def _key(structure: Structure) -> frozenset[str]:
    return frozenset(c.name for c in structure.added)


def _drop_one(
    data: RunData, known: dict[frozenset[str], JointFit], current: JointFit, say: FractionFn
) -> list[Trial]:
    """The current model refitted without each added candidate, scored against it.

    A structure fitted before (the base, a model of an earlier round) is not refitted.
    """
    added = current.structure.added
    out = []
    for cand in added:
        rest = tuple(c for c in added if c is not cand)
        structure = Structure(current.structure.vehicle, current.structure.base_effects, rest)
        fit = known.get(_key(structure))
        if fit is None:
            say(0.92, f"refitting without {cand.name}")
            params = {k: v for k, v in current.params_.items() if k != cand.parameter_name}
            # Loosely: it decides against a margin far above the last per cent of chi^2.
            fit = JointFit(structure, DROP_MAX_NFEV, DROP_TOLERANCE).fit(
                data, current.damper_scales_, params, lambda m: say(0.92, m), f"without {cand.name}"
            )
            known[_key(structure)] = fit
        out.append(Trial(cand, fit, fit.score() - current.score(fit.tau_), False))
    return out


def forward_selection(
    data: RunData, base: Structure, progress: FractionFn | None = None
) -> Selection:
    """Name the missing effects of `base` on the run's recordings, one round at a time.

    After the forward rounds, a backward pass refits the enlarged model without each
    named effect and drops the weakest while dropping it costs no more than `MARGIN`
    (an effect named early can become redundant once later ones are in).
    """

    def say(fraction: float, message: str) -> None:
        if progress:
            progress(fraction, message)

    say(0.02, "fitting the base model (damper scales)")
    current = JointFit(base).fit(data, progress=lambda m: say(0.03, m), label="base model")
    base_fit = current
    known = {_key(base): base_fit}
    steps: list[Step] = []
    last: tuple[Trial, ...] = ()
    # Progress: each round's share shrinks as the candidates do.
    total = sum(range(1, len(base.remaining()) + 1)) or 1
    done = 0
    while True:
        if steps and at_noise_level(current, data):
            stop: StopReason = "noise_level"
            break
        remaining = current.structure.remaining()
        if not remaining:
            stop = "no_candidates_left"
            break
        trials = []
        for cand in remaining:
            say(
                0.05 + 0.85 * done / total,
                f"round {len(steps) + 1}: screening {cand.name} ({len(trials) + 1}/"
                f"{len(remaining)})",
            )
            fit = JointFit(current.structure.with_candidate(cand)).screen(data, current)
            trials.append(_trial(current, cand, fit))
            done += 1
        trials = _refine(current, trials, data, say, 0.05 + 0.85 * done / total)
        best = max((t for t in trials if not t.screened), key=lambda t: t.score_delta)
        if best.score_delta <= MARGIN:
            stop = "no_candidate_passes"
            last = tuple(trials)
            break
        steps.append(Step(best, tuple(trials)))
        say(0.05 + 0.85 * done / total, f"named {best.candidate.name}")
        current = best.fit
        known[_key(current.structure)] = current
    say(0.92, "checking each named effect is still needed")
    removed: list[str] = []
    drops = _drop_one(data, known, current, say)
    while drops and min(t.score_delta for t in drops) <= MARGIN:
        weakest = min(drops, key=lambda t: t.score_delta)
        removed.append(weakest.candidate.name)
        current = weakest.fit
        drops = _drop_one(data, known, current, say)
    if removed:
        # The backward pass fitted loosely: the final model is fitted to convergence.
        say(0.95, "refitting the final model")
        current = JointFit(current.structure).fit(
            data, current.damper_scales_, current.params_, lambda m: say(0.95, m), "final model"
        )
    quiet = at_noise_level(current, data)
    if quiet:
        stop = "noise_level"
    return Selection(
        base_fit, tuple(steps), current, stop, quiet, last, tuple(drops), tuple(removed)
    )

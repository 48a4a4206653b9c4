"""The physical rules on the sampled signals: rate, uniformity, length, units, sweep, load."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.recording.errors import RecordingError, RecordingIssue
from backend.diagnostics.recording.limits import (
    AMPLITUDE_NOMINAL_M,
    AMPLITUDE_TOLERANCE_M,
    CLIP_MIN_RUN,
    MAX_DURATION_S,
    MAX_INTERVAL_DEVIATION,
    MIN_DURATION_S,
    MIN_SAMPLE_RATE_HZ,
    NOMINAL_SAMPLE_RATE_HZ,
    REST_BAND_M,
    REST_MIN_S,
    ROBUST_PERCENTILES,
    SAMPLE_RATE_RTOL,
    STATIC_LOAD_MAX_N,
    STATIC_LOAD_MIN_N,
    SWEEP_HIGH_HZ,
    SWEEP_LOW_HZ,
    SWEEP_TOLERANCE,
)
from backend.diagnostics.recording.locate import Where, sample_error
from backend.i18n import Msg
from models.harmonics import cycle_edges_s
from models.recording import MAX_DISPLACEMENT_P2P_M, RecordingMeta
from models.vehicle import G

_DISPLACEMENT_COLUMNS = ("plate_displacement_m", "plate_lateral_displacement_m")


def validate_signals(
    meta: RecordingMeta, ch: dict[str, NDArray[np.float64]], where: Where, self_test: bool
) -> list[RecordingIssue]:
    """Apply the format's rules on the sampled signals; return warnings, raise on a breach."""
    issues: list[RecordingIssue] = []
    t = ch["time_s"]
    n = t.shape[0]
    if n < 2:
        raise RecordingError("too_short", Msg("{n} sample(s): not a recording", n=n), found=f"{n}")
    for name, x in ch.items():
        bad = ~np.isfinite(x)
        if bad.any():
            i = int(np.argmax(bad))
            raise sample_error("non_finite", where, name, i, Msg("not a finite number"))

    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise sample_error(
            "time_not_increasing",
            where,
            "time_s",
            i,
            Msg(
                "time {value!r} s does not follow {value2!r} s (time must strictly increase)",
                value=t[i],
                value2=t[i - 1],
            ),
        )
    step = float(np.median(dt))
    rate = 1.0 / step
    if rate < MIN_SAMPLE_RATE_HZ * (1 - SAMPLE_RATE_RTOL):
        raise RecordingError(
            "sample_rate_too_low",
            Msg(
                "sample rate {rate:.1f} Hz: at least {MIN_SAMPLE_RATE_HZ:.0f} Hz is "
                "required (1 kHz recommended)",
                rate=rate,
                MIN_SAMPLE_RATE_HZ=MIN_SAMPLE_RATE_HZ,
            ),
            column="time_s",
            found=f"{rate:.1f} Hz",
        )
    if rate < NOMINAL_SAMPLE_RATE_HZ * (1 - SAMPLE_RATE_RTOL):
        issues.append(
            RecordingIssue(
                "low_sample_rate",
                Msg(
                    "sample rate {rate:.1f} Hz is below the 1 kHz the EGEA specification "
                    "asks for phase measurement; accepted, but the phase angle is less "
                    "precise",
                    rate=rate,
                ),
            )
        )
    off = np.abs(dt - step) > MAX_INTERVAL_DEVIATION * step
    if off.any():
        i = int(np.argmax(off)) + 1
        raise sample_error(
            "non_uniform_sampling",
            where,
            "time_s",
            i,
            Msg(
                "sampling interval {interval_ms:.4g} ms differs by more than {deviation:.0%} "
                "from the median {median_ms:.4g} ms (dropped or repeated samples?)",
                interval_ms=dt[i - 1] * 1e3,
                deviation=MAX_INTERVAL_DEVIATION,
                median_ms=step * 1e3,
            ),
        )
    duration = float(t[-1] - t[0])
    if duration < MIN_DURATION_S:
        # Before the amplitude: a few samples have none worth reporting.
        raise RecordingError(
            "too_short",
            Msg(
                "the recording lasts {duration:.2f} s ({n} samples): a stand test "
                "runs for about 10-20 s, from 25 Hz down through the resonances; at "
                "least {MIN_DURATION_S:g} s is needed",
                duration=duration,
                n=n,
                MIN_DURATION_S=MIN_DURATION_S,
            ),
            column="time_s",
            found=f"{duration:.2f} s",
        )
    if duration > MAX_DURATION_S:
        raise RecordingError(
            "too_long",
            Msg(
                "the recording lasts {duration:.1f} s, at most {MAX_DURATION_S:.0f} s is allowed",
                duration=duration,
                MAX_DURATION_S=MAX_DURATION_S,
            ),
            column="time_s",
            found=f"{duration:.1f} s",
        )

    p2p: dict[str, tuple[float, float]] = {}
    for name in _DISPLACEMENT_COLUMNS:
        if name in ch:
            lo, hi = np.percentile(ch[name], ROBUST_PERCENTILES)
            p2p[name] = (float(lo), float(hi))
            if hi - lo > MAX_DISPLACEMENT_P2P_M:
                raise RecordingError(
                    "displacement_in_mm",
                    Msg(
                        "column {name}: peak-to-peak {value:.4g} looks like millimetres; "
                        "displacements are in metres (3 mm = 0.003)",
                        name=name,
                        value=hi - lo,
                    ),
                    column=name,
                    found=f"peak-to-peak {hi - lo:.4g}",
                )
    exc_name = "plate_lateral_displacement_m" if meta.mode == "lateral" else "plate_displacement_m"
    lo, hi = p2p[exc_name]
    amplitude = 0.5 * (hi - lo)
    # Inclusive, at the spec's precision (0.01 mm): 3.30 mm is within 3 mm +/- 0.3 mm.
    off_mm = round(abs(amplitude - AMPLITUDE_NOMINAL_M) * 1e3, 2)
    if meta.mode != "lateral" and off_mm > round(AMPLITUDE_TOLERANCE_M * 1e3, 2):
        raise RecordingError(
            "amplitude_out_of_range",
            Msg(
                "excitation amplitude {value:.2f} mm (half peak-to-peak of "
                "{exc_name}); the test requires {value2:g} mm +/- {value3:g} mm",
                value=amplitude * 1e3,
                exc_name=exc_name,
                value2=AMPLITUDE_NOMINAL_M * 1e3,
                value3=AMPLITUDE_TOLERANCE_M * 1e3,
            ),
            column=exc_name,
            found=f"{amplitude * 1e3:.2f} mm",
        )
    _check_sweep(t, ch[exc_name], amplitude, exc_name)
    _check_clipping(ch["plate_force_N"], where)
    if self_test:
        static_reaction_n(meta, ch)  # still needs its rest period (or static_force_N)
    else:
        _check_static_load(meta, ch)
    return issues


def _check_sweep(t: NDArray[np.float64], x: NDArray[np.float64], amp: float, name: str) -> None:
    """The run-down (after the highest frequency) must reach >= 18 Hz and then <= 4 Hz."""
    edges = cycle_edges_s(t, x, amplitude=amp) if amp > 0 else np.empty(0)
    f = 1.0 / np.diff(edges) if edges.shape[0] > 1 else np.empty(0)
    if f.shape[0] == 0:
        raise RecordingError(
            "too_short",
            Msg(
                "no excitation cycles found in {name}: the run-down must cover "
                "{SWEEP_HIGH_HZ:g} Hz down to {SWEEP_LOW_HZ:g} Hz",
                name=name,
                SWEEP_HIGH_HZ=SWEEP_HIGH_HZ,
                SWEEP_LOW_HZ=SWEEP_LOW_HZ,
            ),
            column=name,
            found="0 cycles",
        )
    high = np.flatnonzero(f >= SWEEP_HIGH_HZ * (1 - SWEEP_TOLERANCE))
    if high.shape[0] == 0:
        raise RecordingError(
            "too_short",
            Msg(
                "the excitation reaches only {value:.1f} Hz; the run-down must start "
                "at {SWEEP_HIGH_HZ:g} Hz or above",
                value=f.max(),
                SWEEP_HIGH_HZ=SWEEP_HIGH_HZ,
            ),
            column=name,
            found=f"max {f.max():.1f} Hz",
        )
    # Cycles after the last fast one are the run-down; the spin-up does not count.
    after = f[high[-1] + 1 :]
    if after.shape[0] == 0 or after.min() > SWEEP_LOW_HZ * (1 + SWEEP_TOLERANCE):
        lowest = f"{after.min():.1f} Hz" if after.shape[0] else f"{f[high[-1]]:.1f} Hz"
        raise RecordingError(
            "too_short",
            Msg(
                "the run-down ends at {lowest}; it must continue down to {SWEEP_LOW_HZ:g} Hz",
                lowest=lowest,
                SWEEP_LOW_HZ=SWEEP_LOW_HZ,
            ),
            column=name,
            found=f"min {lowest}",
        )


def _longest_run(mask: NDArray[np.bool_]) -> tuple[int, int]:
    """(length, start index) of the longest run of True in `mask`."""
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    d = np.diff(padded)
    starts = np.flatnonzero(d == 1)
    ends = np.flatnonzero(d == -1)
    k = int(np.argmax(ends - starts))
    return int(ends[k] - starts[k]), int(starts[k])


def _check_clipping(force: NDArray[np.float64], where: Where) -> None:
    """Reject a force channel that sits at its maximum or minimum: a saturated sensor."""
    for extreme, word in ((force.max(), Msg("maximum")), (force.min(), Msg("minimum"))):
        mask = force == extreme
        if np.count_nonzero(mask) < CLIP_MIN_RUN:
            continue
        run, start = _longest_run(mask)
        if run >= CLIP_MIN_RUN:
            raise sample_error(
                "force_clipped",
                where,
                "plate_force_N",
                start,
                Msg(
                    "the force stays at its {word} {extreme:g} N for {run} consecutive "
                    "samples (sensor saturated or channel flat)",
                    word=word,
                    extreme=extreme,
                    run=run,
                ),
                found=f"{extreme:g} N x {run}",
            )


def rest_end_index(channels: dict[str, NDArray[np.float64]]) -> int:
    """Index of the first sample at which any displacement channel leaves its start."""
    t = channels["time_s"]
    rest_end = t.shape[0]
    n_ref = max(1, int(np.searchsorted(t, t[0] + 0.05)))
    for name in _DISPLACEMENT_COLUMNS:
        if name in channels:
            x = channels[name]
            moving = np.abs(x - np.median(x[:n_ref])) > REST_BAND_M
            if moving.any():
                rest_end = min(rest_end, int(np.argmax(moving)))
    return rest_end


def static_reaction_n(
    meta: RecordingMeta, channels: dict[str, NDArray[np.float64]]
) -> tuple[float, str]:
    """N_stm from `static_force_N`, else the mean force of the rest period at the start.

    Returns the value, N, and its source: "metadata" or "rest_period".
    """
    if meta.static_force_n is not None:
        return float(meta.static_force_n), "metadata"
    t = channels["time_s"]
    rest_end = rest_end_index(channels)
    still_s = float(t[rest_end] - t[0]) if rest_end < t.shape[0] else float(t[-1] - t[0])
    if still_s < REST_MIN_S:
        raise RecordingError(
            "no_rest_period",
            Msg(
                "no static_force_N and the plate is still for only {still_s:.2f} s "
                "at the start; at least {REST_MIN_S:g} s are needed to measure the "
                "static load",
                still_s=still_s,
                REST_MIN_S=REST_MIN_S,
            ),
            column="plate_displacement_m",
            found=f"{still_s:.3f} s still",
        )
    return float(np.mean(channels["plate_force_N"][:rest_end])), "rest_period"


def _check_static_load(meta: RecordingMeta, ch: dict[str, NDArray[np.float64]]) -> None:
    """Static wheel load N_st = N_stm - m3 g must be plausible; N_stm from meta or rest."""
    assert meta.plate_mass_kg is not None  # required by build_meta
    n_stm, source = static_reaction_n(meta, ch)
    what = (
        "static_force_N" if source == "metadata" else Msg("the rest-period mean of plate_force_N")
    )
    n_st = n_stm - meta.plate_mass_kg * G
    if not STATIC_LOAD_MIN_N <= n_st <= STATIC_LOAD_MAX_N:
        raise RecordingError(
            "static_load_out_of_range",
            Msg(
                "static wheel load {value:.0f} daN ({what} {n_stm:.1f} N minus the "
                "plate's weight) is outside {value2:.0f}..{value3:.0f} daN",
                value=n_st / 10,
                what=what,
                n_stm=n_stm,
                value2=STATIC_LOAD_MIN_N / 10,
                value3=STATIC_LOAD_MAX_N / 10,
            ),
            column="static_force_N" if meta.static_force_n is not None else "plate_force_N",
            found=f"{n_st / 10:.1f} daN",
        )

"""The replay fit's fast curve extraction against the full one and against numpy's lstsq.

References: the per-cycle fundamental of an independent least-squares fit (numpy's
`lstsq` on the basis of the module docstring of models/harmonics.py), and the full
extraction of a simulated stand recording (`to_recording` -> `stand_signals` ->
`sweep_curves`), which the fast path replaces for model runs; the run integrated
from the recording's first sample, which the replay replaces by a car at rest until
the plate moves; and the whole run, of which a fit integrates only its band's cycles.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from backend.diagnostics.curves import RundownProjector, sweep_curves
from backend.diagnostics.prepared import prepare
from backend.diagnostics.replay_fit import ReplayModel
from backend.diagnostics.signals import stand_signals
from models.excitation import StandardTest
from models.harmonics import cycle_edges_s, fundamental_projector
from models.quarter_car import QuarterCar
from models.simulate import (
    SensorOptions,
    replay_excitation,
    run,
    simulate_standard_test,
    to_recording,
)
from models.vehicle import load_vehicle


def test_projected_fundamental_is_the_least_squares_fit_of_each_cycle() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(0.0, 4.0, 1e-3)
    f = 6.0 - 1.0 * t  # a sweep from 6 to 2 Hz
    phase = 2 * np.pi * np.cumsum(f) * 1e-3
    ref = np.sin(phase)
    y = 3.0 * np.sin(phase + 0.4) + 0.5 * np.sin(2 * phase) + 0.2 * t + rng.normal(0, 0.1, t.size)
    edges = cycle_edges_s(t, ref)
    proj = fundamental_projector(t, edges[:-1], edges[1:], n_harmonics=3)
    got = proj.fundamentals(y)
    for k in range(edges.size - 1):
        t0, t1 = edges[k], edges[k + 1]
        sel = (t >= t0) & (t < t1)
        w = 2 * np.pi / (t1 - t0)
        tau = t[sel] - t0
        cols = [np.ones(tau.size), t[sel] - 0.5 * (t0 + t1)]
        for n in range(1, 4):
            cols += [np.cos(n * w * tau), np.sin(n * w * tau)]
        sol = np.linalg.lstsq(np.column_stack(cols), y[sel], rcond=None)[0]
        np.testing.assert_allclose(got[k], sol[2] - 1j * sol[3], rtol=1e-9)


@pytest.mark.parametrize("accelerometer", [True, False])
def test_fast_phase_curves_equal_the_full_extraction_of_the_simulated_recording(
    accelerometer: bool,
) -> None:
    v = load_vehicle("opel-astra-van-rear")
    measured, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, 0.4, ats1_n=40.0),
        SensorOptions(seed=5, accelerometer=accelerometer),
    )
    model = ReplayModel(prepare(measured))
    car = QuarterCar.from_vehicle(v, 0.6, ats1_n=25.0, plate_mass_kg=model.plate_mass_kg)
    truth = run(car, replay_excitation(measured))
    stand = model._stand
    assert stand is not None
    fast = stand.curves(car, truth.contact_force_n)
    full = sweep_curves(stand_signals(to_recording(car, truth, model.sensors)))
    assert fast is not None
    np.testing.assert_array_equal(fast.f_hz, full.f_hz)
    np.testing.assert_allclose(fast.ratio_dz, full.ratio_dz, rtol=1e-9)
    np.testing.assert_allclose(fast.phi_deg, full.phi_deg, rtol=0, atol=1e-9)


def test_a_plate_motion_without_a_rundown_has_no_fast_projector() -> None:
    t = np.arange(0.0, 3.0, 1e-3)
    with pytest.raises(ValueError, match="run-down"):
        RundownProjector(t, 0.003 * np.sin(2 * np.pi * 25.0 * t))


def test_the_replay_rests_until_the_plate_moves_and_the_curves_stay_those_of_the_full_run() -> None:
    v = load_vehicle("opel-agila-rear")
    test = StandardTest(rest_s=2.0)
    measured, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, 1.0), SensorOptions(seed=9), test=test
    )
    model = ReplayModel(prepare(measured))
    exc = replay_excitation(measured)
    # The rest is skipped up to the margin before the spin-up (which starts at rest_s).
    still_s = exc.still_steps * exc.step_s
    assert test.rest_s - 0.3 < still_s < test.rest_s
    assert exc.still_steps % exc.every == 0
    car = QuarterCar.from_vehicle(v, 0.5, ats1_n=60.0, plate_mass_kg=model.plate_mass_kg)
    from_zero = replace(exc, still_steps=0)
    stand = model._stand
    assert stand is not None
    fast = stand.curves(car, run(car, exc).contact_force_n)
    full = sweep_curves(stand_signals(to_recording(car, run(car, from_zero), model.sensors)))
    assert fast is not None
    # Far below the measured scatter (0.02 deg at the least, MIN_SIGMA_PHI_DEG).
    np.testing.assert_allclose(fast.phi_deg, full.phi_deg, rtol=0, atol=1e-4)
    np.testing.assert_allclose(fast.ratio_dz, full.ratio_dz, rtol=1e-6)


@pytest.mark.parametrize(
    ("vehicle", "ats1_n", "span_hz"),
    [("opel-astra-van-rear", 40.0, None), ("opel-agila-rear", 150.0, (2.5, 23.0))],
)
def test_a_fit_integrates_only_its_span_and_its_curves_there_are_the_whole_runs(
    vehicle: str, ats1_n: float, span_hz: tuple[float, float] | None
) -> None:
    """From the warm-up before the span's first run-down cycle to the end of its last:
    in the span Phi stays within 0.01 deg of the whole run's (the measured scatter is
    0.02 deg at the least, MIN_SIGMA_PHI_DEG)."""
    from models.simulate import WINDOW_WARMUP_S

    v = load_vehicle(vehicle)
    measured, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, 0.5, ats1_n=ats1_n), SensorOptions(seed=6)
    )
    model = ReplayModel(prepare(measured), span_hz=span_hz)
    whole = replay_excitation(measured)
    car = QuarterCar.from_vehicle(v, 0.4, ats1_n=ats1_n, plate_mass_kg=model.plate_mass_kg)
    (windowed,) = model.curves([car])
    stand = model._stand
    assert stand is not None and windowed is not None
    ref = stand.curves(car, run(car, whole).contact_force_n)
    assert ref is not None
    lo, hi = model.span_hz
    span = (ref.f_hz >= lo) & (ref.f_hz <= hi)
    np.testing.assert_allclose(windowed.phi_deg[span], ref.phi_deg[span], rtol=0, atol=0.01)
    # The window: warm-up before the first cycle at or below the top, none after the last.
    first, end = stand.projector.projector.cycle_samples
    inside = np.nonzero(span)[0]
    exc = model.exc
    start_s, end_s = exc.still_steps * exc.step_s, exc.n_steps * exc.step_s
    t = whole.output_times_s
    top = t[first[inside[0]]] - WINDOW_WARMUP_S
    assert top <= start_s < top + 0.1
    last = t[end[inside[-1]] - 1]
    assert last <= end_s <= last + 1.5 / measured.sample_rate_hz
    if span_hz is None:  # the fit band: the hold and the end of the run-down are skipped
        assert end_s - start_s < 0.8 * (whole.n_steps - whole.still_steps) * whole.step_s


def test_the_coarse_search_model_follows_the_full_step_model_in_its_band() -> None:
    """Twice the step: in the fit band its Phi stays within the time-step bias measured
    against a 4x finer reference."""
    v = load_vehicle("opel-astra-van-rear")
    measured, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, 0.49, ats1_n=40.0), SensorOptions(seed=4)
    )
    model = ReplayModel(prepare(measured))
    coarse = model.coarse()
    assert coarse.exc.step_s == 2 * model.exc.step_s
    # The output samples are the same, so the cycles are the same.
    np.testing.assert_array_equal(coarse.exc.output_times_s, model.exc.output_times_s)
    # Over the same span of cycles.
    assert coarse.exc.still_steps * coarse.exc.step_s == model.exc.still_steps * model.exc.step_s
    finer = replace(
        replay_excitation(measured, model.exc.step_s / 4), still_steps=0
    )  # an independent 4x finer run from the first sample
    for ats1 in (40.0, 150.0):
        car = QuarterCar.from_vehicle(v, 0.3, ats1_n=ats1, plate_mass_kg=model.plate_mass_kg)
        (full,) = model.curves([car])
        (search,) = coarse.curves([car])
        assert full is not None and search is not None
        stand = model._stand
        assert stand is not None
        ref = stand.curves(car, run(car, finer).contact_force_n)
        assert ref is not None
        band = model.target.mask
        bias_fine = np.abs(full.phi_deg[band] - ref.phi_deg[band]).max()
        bias_coarse = np.abs(search.phi_deg[band] - ref.phi_deg[band]).max()
        # RK4 with the friction's kinks converges at about first to second order here.
        assert bias_fine < 0.1
        assert bias_coarse < max(8 * bias_fine, 0.05), (ats1, bias_fine, bias_coarse)


def test_a_coarse_search_ends_where_the_full_step_fit_does() -> None:
    """The friction fit searched on the coarse model and finished by the full-step step
    lands where a search on the full-step model alone lands, well within its sigma."""
    from backend.diagnostics.replay_fit import ATS1_BOUNDS_N, SCALE_BOUNDS, fit_on_replay

    v = load_vehicle("opel-agila-rear")
    measured, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, 0.3, ats1_n=60.0), SensorOptions(seed=8)
    )
    prep = prepare(measured, vehicle=v)
    base = QuarterCar.from_vehicle(v, 0.3, plate_mass_kg=ReplayModel(prep).plate_mass_kg)

    def fit(coarse: bool):
        return fit_on_replay(
            [ReplayModel(prep)],
            lambda x: [base.with_(damper_scale=float(x[0]), ats1_n=float(x[1]))],
            [np.array([0.3, 20.0]), np.array([0.25, 80.0])],
            np.array([SCALE_BOUNDS[0], ATS1_BOUNDS_N[0]]),
            np.array([SCALE_BOUNDS[1], ATS1_BOUNDS_N[1]]),
            lambda x: np.array([max(0.02 * x[0], 1e-3), 3.0]),
            np.array([0.03, 10.0]),
            coarse=coarse,
        )

    full, quick = fit(False), fit(True)
    assert abs(quick.x[1] - full.x[1]) < 0.1 * full.sigma[1]
    assert abs(quick.x[0] - full.x[0]) < 0.1 * full.sigma[0]
    np.testing.assert_allclose(quick.sigma, full.sigma, rtol=0.1)
    assert abs(full.x[1] - 60.0) < 3 * full.sigma[1] + 1.0

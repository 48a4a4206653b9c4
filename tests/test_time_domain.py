"""Time-domain engine: against the transfer function, static equilibrium, effects, step size."""

from __future__ import annotations

import numpy as np
import pytest

from backend.diagnostics.recording import read_recording
from models import kernel
from models.calibration import truth_phase_minimum
from models.effects import ALL_EFFECTS, NO_EFFECTS, Effect
from models.excitation import StandardTest
from models.harmonics import cycle_edges_s, fit_cycles
from models.linear import h_fdz
from models.quarter_car import QuarterCar, effects_for
from models.recording import to_csv
from models.simulate import (
    SensorOptions,
    run,
    simulate_standard_test,
    standard_excitation,
    stepped_sine_excitation,
)
from models.vehicle import G, load_vehicle

VEHICLES = ["opel-astra-van-rear", "opel-agila-rear"]


def _steady_ratio(truth, n_last: int = 6) -> complex:
    edges = cycle_edges_s(truth.t_s, truth.zeta_m)
    fit = fit_cycles(truth.t_s, np.vstack([truth.zeta_m, truth.f_dz_n]), edges)
    return complex(np.mean(fit.fundamental(1)[-n_last:] / fit.fundamental(0)[-n_last:]))


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("f_hz", [2.5, 6.0, 9.0, 13.0, 18.0, 24.0])
def test_linear_time_domain_steady_state_matches_the_transfer_function(
    vehicle: str, f_hz: float
) -> None:
    # With every effect off the engine is the linear 2-DOF model of domain.md section 3.
    v = load_vehicle(vehicle)
    qc = QuarterCar.from_vehicle(v, 0.4, NO_EFFECTS)
    truth = run(qc, stepped_sine_excitation(f_hz, 8.0))
    r = _steady_ratio(truth)
    h = complex(h_fdz(qc.linear_params, f_hz, qc.c1_n_s_per_m))
    assert np.degrees(np.angle(r / h)) == pytest.approx(0.0, abs=0.5)
    assert abs(r) == pytest.approx(abs(h), rel=0.005)


def test_nonlinear_model_with_every_effect_off_is_the_linear_model() -> None:
    # The linear model is the kernel's all-off configuration; its linearity shows as
    # superposition: doubling the excitation doubles the response exactly.
    v = load_vehicle("opel-astra-van-rear")
    qc = QuarterCar.from_vehicle(v, 0.6, NO_EFFECTS)
    a = run(qc, stepped_sine_excitation(9.0, 4.0, amplitude_m=0.003))
    b = run(qc, stepped_sine_excitation(9.0, 4.0, amplitude_m=0.006))
    np.testing.assert_allclose(b.f_dz_n, 2 * a.f_dz_n, atol=1e-6 * np.abs(b.f_dz_n).max())
    # ...while the non-linear model (all effects on) is not linear.
    qn = QuarterCar.from_vehicle(v, 0.6, ALL_EFFECTS)
    an = run(qn, stepped_sine_excitation(9.0, 4.0, amplitude_m=0.003))
    bn = run(qn, stepped_sine_excitation(9.0, 4.0, amplitude_m=0.006))
    assert np.abs(bn.f_dz_n - 2 * an.f_dz_n).max() > 0.02 * np.abs(bn.f_dz_n).max()


@pytest.mark.parametrize("vehicle", VEHICLES)
@pytest.mark.parametrize("model", ["linear", "nonlinear"])
def test_starts_and_stays_in_static_equilibrium(vehicle: str, model: str) -> None:
    v = load_vehicle(vehicle)
    qc = QuarterCar.from_vehicle(v, 1.0, effects_for(model))  # type: ignore[arg-type]
    exc = standard_excitation(qc.static_load_n, StandardTest(rest_s=1.0))
    truth = run(qc, exc)
    rest = truth.t_s < 0.99
    assert np.abs(truth.body_m[rest]).max() < 1e-9
    assert np.abs(truth.wheel_m[rest]).max() < 1e-9
    # The tyre carries the static wheel load, the plate sensor additionally the plate.
    np.testing.assert_allclose(truth.contact_force_n[rest], qc.static_load_n, rtol=1e-9)
    rec, _ = simulate_standard_test(qc, SensorOptions(noise=False))
    m3 = v.stand.plate_mass_kg
    assert rec.meta.static_force_n == pytest.approx((v.linear.m1_kg + v.linear.m2_kg + m3) * G)
    assert rec.plate_force_n[0] == pytest.approx(rec.meta.static_force_n, abs=1e-3)


def test_cars_that_differ_in_damper_and_friction_only_rest_in_the_same_equilibrium() -> None:
    """The static deflections are solved once per spring, tyre and load (cached) and are
    those that carry the load: the spring carries m1 g, the tyre (m1 + m2) g."""
    v = load_vehicle("opel-astra-van-rear")
    base = QuarterCar.from_vehicle(v, 1.0)
    for qc in (base.with_(damper_scale=0.3, ats1_n=120.0), base.with_(m1_kg=base.m1_kg + 40.0)):
        y = qc.static_state(0.002)
        p = qc.kernel_params()
        # Deflections from the state: u1 = zeta2 - zeta1 + om0, u2 = zeta + r - zeta2.
        u1 = y[2] - y[0] + v.nonlinear.om0_m
        u2 = 0.002 + v.nonlinear.r_m - y[2]
        assert kernel.spring_force(p, u1) == pytest.approx(qc.m1_kg * G, rel=1e-9)
        assert kernel.tyre_spring_force(p, u2) == pytest.approx(qc.static_load_n, rel=1e-9)
    # Equal cars are one key of the fits' caches, a changed one another.
    twin = QuarterCar.from_vehicle(v, 1.0)
    assert twin == base and hash(twin) == hash(base)
    assert len({base, twin, base.with_(ats1_n=base.ats1_n + 1.0)}) == 2


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_halving_the_time_step_changes_phi_min_by_less_than_a_tenth_of_a_degree(
    vehicle: str,
) -> None:
    v = load_vehicle(vehicle)
    for scale in (0.12, 0.5, 1.0):
        qc = QuarterCar.from_vehicle(v, scale)
        a = truth_phase_minimum(simulate_standard_test(qc, SensorOptions(noise=False))[1])
        b = truth_phase_minimum(
            simulate_standard_test(qc, SensorOptions(noise=False), max_step_s=0.25e-3)[1]
        )
        assert a is not None and b is not None
        assert abs(a.phi_min_deg - b.phi_min_deg) < 0.1


def test_contact_force_is_never_tensile_and_the_tyre_lifts_off_at_low_damping() -> None:
    v = load_vehicle("opel-astra-van-rear")
    weak = QuarterCar.from_vehicle(v, 0.05)
    _, truth = simulate_standard_test(weak, SensorOptions(noise=False))
    assert truth.contact_force_n.min() >= 0.0
    assert (~truth.in_contact).mean() > 0.01
    # Without wheel hop the tyre pulls on the plate instead of leaving it.
    glued = weak.with_(effects=ALL_EFFECTS - {Effect.WHEEL_HOP})
    _, truth_glued = simulate_standard_test(glued, SensorOptions(noise=False))
    assert truth_glued.contact_force_n.min() < 0.0


def test_friction_off_equals_zero_friction_amplitude() -> None:
    v = load_vehicle("opel-agila-rear")
    qc = QuarterCar.from_vehicle(v, 0.3)
    off = run(qc.with_(effects=ALL_EFFECTS - {Effect.SLIDING_FRICTION}), standard_excitation(1900))
    zero = run(qc.with_(ats1_n=0.0), standard_excitation(1900))
    on = run(qc, standard_excitation(1900))
    np.testing.assert_array_equal(off.f_dz_n, zero.f_dz_n)
    assert np.abs(on.f_dz_n - off.f_dz_n).max() > 1.0


def test_plate_inertia_off_removes_the_plate_from_the_measured_force() -> None:
    v = load_vehicle("opel-agila-rear")
    qc = QuarterCar.from_vehicle(v, 0.5, ALL_EFFECTS - {Effect.PLATE_INERTIA})
    rec, truth = simulate_standard_test(qc, SensorOptions(noise=False))
    np.testing.assert_allclose(rec.plate_force_n, truth.contact_force_n, atol=1e-3)
    assert rec.meta.plate_mass_kg == 0.0
    # Such a recording is valid: its force sensor sees no plate inertia.
    back, _ = read_recording(to_csv(rec).encode())
    assert back.meta.plate_mass_kg == 0.0


def test_noise_is_reproducible_by_seed_and_has_the_sensor_sigma() -> None:
    v = load_vehicle("opel-agila-rear")
    qc = QuarterCar.from_vehicle(v, 1.0)
    a, _truth = simulate_standard_test(qc, SensorOptions(seed=7))
    b, _ = simulate_standard_test(qc, SensorOptions(seed=7))
    c, _ = simulate_standard_test(qc, SensorOptions(seed=8))
    np.testing.assert_array_equal(a.plate_force_n, b.plate_force_n)
    assert not np.array_equal(a.plate_force_n, c.plate_force_n)
    clean, _ = simulate_standard_test(qc, SensorOptions(noise=False))
    # domain.md section 1: sigma = accuracy x range / 3.
    assert np.std(a.plate_force_n - clean.plate_force_n) == pytest.approx(10.0, rel=0.05)
    dz = a.plate_displacement_m - clean.plate_displacement_m
    assert np.std(dz) == pytest.approx(3.33e-6, rel=0.05)
    da = a.plate_acceleration_m_s2 - clean.plate_acceleration_m_s2
    assert np.std(da) == pytest.approx(0.1635, rel=0.05)


def test_standard_test_profile() -> None:
    test = StandardTest()
    load = 1913.0
    exc = standard_excitation(load, test)
    f = exc.motion.f_hz
    t = exc.motion.t_s
    hold = (t > test.rest_s + test.spinup_s + 0.01) & (f == 25.0)
    # Hold at 25 Hz for 0.16 ms/N x static load + 1200 ms.
    assert hold.sum() * (t[1] - t[0]) == pytest.approx(0.16e-3 * load + 1.2, abs=0.02)
    assert f[-1] == pytest.approx(2.0, abs=0.01)
    z = exc.motion.zeta_m
    assert z.min() >= -1e-12 and z.max() == pytest.approx(0.006, rel=1e-6)
    with pytest.raises(ValueError, match="slope"):
        StandardTest(rundown_slope_hz_per_s=3.5)

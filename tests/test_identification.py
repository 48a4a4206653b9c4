"""Model identification for cars without a vehicle model, on simulated recordings.

The recordings are simulated with the two published cars (domain.md section 5); the
analysis is given no vehicle model. References are the simulated cars' own parameters:
their masses, friction, and the tangent stiffnesses of their non-linear spring and tyre
at the static point (computed here from the vehicle files with the compiled kernel's
force laws, independently of the identification code).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest
from scipy.optimize import brentq

from backend.diagnostics.identification import (
    identify_model,
    linear_fit,
    load_template,
    scaled_vehicle,
)
from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.pipeline import complete_analysis
from backend.diagnostics.prepared import prepare
from models import kernel
from models.damping import equivalent_c1_n_s_per_m
from models.linear import critical_damping_n_s_per_m
from models.quarter_car import QuarterCar, effects_for
from models.recording import Recording, recording_sha256
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import G, VehicleModel, load_vehicle

VEHICLES = ("opel-astra-van-rear", "opel-agila-rear")
FRICTIONS_N = (0.0, 20.0, 40.0, 80.0)
ACCURACY_N = 15.0  # the bound with an identified model


# Identification costs about 4x a friction fit, so this accuracy test runs on a subset
# of the table settings with theta1 <= 0.35 that spans the range (Astra 0.131-0.300,
# Agila 0.055-0.324); the friction test on the vehicle model covers every setting.
SUBSET = {"opel-astra-van-rear": (12, 14, 17), "opel-agila-rear": (1, 5, 9, 13, 17)}
CASES = [(v, s, a) for v in VEHICLES for s in SUBSET[v] for a in FRICTIONS_N]


def _recording(
    vehicle: str, setting: int, ats1_n: float, seed: int | None = None
) -> tuple[QuarterCar, Recording]:
    v = load_vehicle(vehicle)
    scale = {r.setting: r.multiplier for r in v.damper.settings}[setting]
    qc = QuarterCar.from_vehicle(v, scale, ats1_n=ats1_n)
    if seed is None:
        seed = 2000 + 10 * setting + int(ats1_n)
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=seed))
    return qc, rec


def _tangent_at_load(force: Callable[[float], float], load_n: float) -> float:
    """Tangent stiffness (N/m) of a force law at the deflection that carries `load_n`."""
    hi = 1e-3
    while force(hi) < load_n:  # the first crossing: the laws are monotonic up to it
        hi *= 1.2
    u = brentq(lambda x: force(x) - load_n, 1e-7, hi, xtol=1e-13)
    h = 1e-6
    return (force(u + h) - force(u - h)) / (2 * h)


def _static_tangents(v: VehicleModel, m1_kg: float, m2_kg: float) -> tuple[float, float]:
    p = QuarterCar.from_vehicle(v, 1.0, m1_kg=m1_kg, m2_kg=m2_kg).kernel_params()
    k1 = _tangent_at_load(lambda u: kernel.spring_force(p, u), m1_kg * G)
    k2 = _tangent_at_load(lambda u: kernel.tyre_spring_force(p, u), (m1_kg + m2_kg) * G)
    return k1, k2


@pytest.mark.slow
@pytest.mark.parametrize(("vehicle", "setting", "ats1_n"), CASES)
def test_friction_on_the_identified_model_is_within_15_n_of_the_simulated_friction(
    vehicle: str, setting: int, ats1_n: float
) -> None:
    _, rec = _recording(vehicle, setting, ats1_n)
    prep = prepare(rec)
    res = complete_analysis(prep, analyze_prepared(prep, None), None)
    assert res.model.identified
    fr = res.friction
    assert fr is not None and fr.status == "done", fr and fr.message
    assert abs(fr.estimate_n - ats1_n) <= ACCURACY_N
    assert fr.uncertainty_n is not None and 0.0 < fr.uncertainty_n < 50.0


@pytest.mark.parametrize(
    ("vehicle", "setting"), [("opel-astra-van-rear", 16), ("opel-agila-rear", 7)]
)
def test_identified_masses_and_stiffnesses_match_the_simulated_car(
    vehicle: str, setting: int
) -> None:
    qc, rec = _recording(vehicle, setting, 30.0)
    ident = identify_model(prepare(rec))
    p, s = ident.parameters, ident.uncertainties
    v = load_vehicle(vehicle)
    k1_true, k2_true = _static_tangents(v, qc.m1_kg, qc.m2_kg)
    # m1 + m2 comes from the static load (rounded to 1 mN in the recording).
    assert p["m1_kg"] + p["m2_kg"] == pytest.approx(qc.m1_kg + qc.m2_kg, rel=1e-4)
    assert p["m2_kg"] == pytest.approx(qc.m2_kg, rel=0.05)
    assert p["k1_n_per_m"] == pytest.approx(k1_true, rel=0.05)
    assert p["k2_n_per_m"] == pytest.approx(k2_true, rel=0.05)
    assert p["ats1_n"] == pytest.approx(30.0, abs=ACCURACY_N)
    assert set(s) == set(p)
    assert all(np.isfinite(x) and x > 0 for x in s.values())


def test_identified_model_is_labelled_in_the_result_and_named_after_the_recording() -> None:
    _, rec = _recording("opel-agila-rear", 12, 20.0)
    prep = prepare(rec)
    fast = analyze_prepared(prep, None)
    assert fast.theta1_estimate.nonlinear is None  # no model yet in the fast part
    res = complete_analysis(prep, fast, None)
    assert res.model.identified is True
    assert res.model.name == f"identified-{recording_sha256(rec)[:8]}"
    assert res.model.parameters is not None and res.model.uncertainties is not None
    for key in ("m1_kg", "m2_kg", "k1_n_per_m", "k2_n_per_m", "damper_scale", "ats1_n"):
        assert key in res.model.parameters and key in res.model.uncertainties
    # The theta1 inversion ran on the identified model.
    assert res.theta1_estimate.nonlinear is not None


def test_template_linear_table_is_the_tangent_of_its_non_linear_laws() -> None:
    t = load_template()
    assert t.name == "passenger-car-rear" and t.kind == "quarter-car"
    k1, k2 = _static_tangents(t, t.linear.m1_kg, t.linear.m2_kg)
    assert t.linear.k1_n_per_m == pytest.approx(k1, rel=2e-3)
    assert t.linear.k2_n_per_m == pytest.approx(k2, rel=2e-3)
    # Its damper table: energy-equivalent damping at 0.3 m/s over c_kr1 (file header).
    per_scale = equivalent_c1_n_s_per_m(t, 1.0, 0.3) / critical_damping_n_s_per_m(t.linear)
    for row in t.damper.settings:
        assert row.theta1 == pytest.approx(row.multiplier * per_scale, abs=1e-4)


def test_scaled_template_has_the_requested_masses_and_static_tangent_stiffnesses() -> None:
    t = load_template()
    v = scaled_vehicle(t, "identified-test", 210.0, 42.0, 31000.0, 260000.0, 55.0)
    k1, k2 = _static_tangents(v, 210.0, 42.0)
    assert k1 == pytest.approx(31000.0, rel=1e-3)
    assert k2 == pytest.approx(260000.0, rel=1e-3)
    assert (v.linear.m1_kg, v.linear.m2_kg, v.nonlinear.ats1_n) == (210.0, 42.0, 55.0)
    # The shapes that are not scaled are the template's.
    for key in ("w_u", "w_o", "i_z", "u1gr_dot_m_per_s", "r_m"):
        assert getattr(v.nonlinear, key) == getattr(t.nonlinear, key)
    assert v.nonlinear.c_o / v.nonlinear.c_u == pytest.approx(t.nonlinear.c_o / t.nonlinear.c_u)


@pytest.mark.parametrize("vehicle", VEHICLES)
def test_linear_fit_recovers_the_linear_model_it_was_simulated_with(vehicle: str) -> None:
    # The engine with the linear model's effects only (domain.md section 3 on the stand).
    v = load_vehicle(vehicle)
    qc = QuarterCar.from_vehicle(v, 0.5, effects_for("linear"))
    rec, _ = simulate_standard_test(qc, SensorOptions(seed=11))
    lf = linear_fit(prepare(rec), load_template())
    lin = v.linear
    c1_true = qc.theta1 * critical_damping_n_s_per_m(lin)
    assert lf.m2_kg == pytest.approx(lin.m2_kg, rel=0.03)
    # The steady-state H_Fdz is fitted to a swept (2 Hz/s) run-down: the slowly decaying
    # body-resonance transient reads as a 5-8 % lower k1. This fit is only the start of
    # the non-linear refinement on the replayed sweep, where the transient cancels.
    assert lf.k1_n_per_m == pytest.approx(lin.k1_n_per_m, rel=0.10)
    assert lf.k2_n_per_m == pytest.approx(lin.k2_n_per_m, rel=0.02)
    assert lf.c1_n_s_per_m == pytest.approx(c1_true, rel=0.05)

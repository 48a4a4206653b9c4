"""Linear quarter-car: transfer functions against the matrix form, limits, phase conventions."""

from __future__ import annotations

import numpy as np
import pytest

from models.linear import (
    c1_from_theta1,
    h_fdz,
    h_fmd,
    phase_curve,
    theta1_from_c1,
)
from models.phase import find_phi_min, phase_angle_deg
from models.vehicle import load_vehicle


def _matrix_h_fdz(v, f_hz: np.ndarray, c1: float) -> np.ndarray:
    """H_Fdz from the matrix equations of domain.md section 3, solved numerically."""
    p = v.linear
    m = np.diag([p.m1_kg, p.m2_kg])
    c = np.array([[c1, -c1], [-c1, c1 + p.c2_n_s_per_m]])
    k = np.array([[p.k1_n_per_m, -p.k1_n_per_m], [-p.k1_n_per_m, p.k1_n_per_m + p.k2_n_per_m]])
    out = []
    for f in f_hz:
        s = 2j * np.pi * f
        q = np.linalg.solve(m * s**2 + c * s + k, np.array([0, p.c2_n_s_per_m * s + p.k2_n_per_m]))
        out.append((p.c2_n_s_per_m * s + p.k2_n_per_m) * (1 - q[1]))
    return np.array(out)


@pytest.mark.parametrize("vehicle", ["opel-astra-van-rear", "opel-agila-rear"])
def test_transfer_function_matches_the_matrix_form(vehicle: str) -> None:
    v = load_vehicle(vehicle)
    f = np.linspace(0.5, 30, 200)
    for theta1 in (0.05, 0.3, 0.8):
        c1 = float(c1_from_theta1(v.linear, theta1))
        np.testing.assert_allclose(h_fdz(v.linear, f, c1), _matrix_h_fdz(v, f, c1), rtol=1e-10)


def test_limits_of_the_contact_force() -> None:
    v = load_vehicle("opel-astra-van-rear")
    p = v.linear
    c1 = 1000.0
    # Far above both resonances the wheel stands still: F_dz -> k2 zeta + c2 zeta'.
    f_hi = 400.0
    s = 2j * np.pi * f_hi
    assert h_fdz(p, f_hi, c1) == pytest.approx(p.k2_n_per_m + p.c2_n_s_per_m * s, rel=0.02)
    # Far below, the car moves with the plate: F_dz -> -(m1 + m2) omega^2 zeta.
    f_lo = 0.05
    w = 2 * np.pi * f_lo
    assert h_fdz(p, f_lo, c1).real == pytest.approx(-(p.m1_kg + p.m2_kg) * w**2, rel=0.01)


def test_measured_force_adds_the_plate_inertia() -> None:
    p = load_vehicle("opel-agila-rear").linear
    f = np.array([5.0, 12.0, 25.0])
    d = h_fmd(p, f, 1500.0, 14.5) - h_fdz(p, f, 1500.0)
    np.testing.assert_allclose(d, -14.5 * (2 * np.pi * f) ** 2, rtol=1e-12)


def test_theta1_and_c1_convert_both_ways() -> None:
    p = load_vehicle("opel-agila-rear").linear
    th = np.array([0.05, 0.2, 0.5])
    np.testing.assert_allclose(theta1_from_c1(p, c1_from_theta1(p, th)), th)
    # theta1 = 1 is critical damping: c_kr1 of the Agila, 3826 N s/m (domain.md vehicle table).
    np.testing.assert_allclose(c1_from_theta1(p, 1.0), 3826.0, rtol=2e-3)


def test_phase_convention_runs_from_180_at_the_top_to_0_below_the_body_resonance() -> None:
    v = load_vehicle("opel-astra-van-rear")
    c = phase_curve(v.linear, 0.3 * 3770, 14.5, f_hz=np.linspace(0.3, 60, 3000))
    # At the top the wheel stands still and phi -> arg(k2 + i omega c2), the tyre alone.
    w = 2 * np.pi * c.f_hz[-1]
    tyre = np.degrees(np.arctan2(w * v.linear.c2_n_s_per_m, v.linear.k2_n_per_m))
    assert c.phi_deg[-1] == pytest.approx(180.0 - tyre, abs=1.5)
    assert c.phi_deg[0] == pytest.approx(0.0, abs=8.0)
    # The uncorrected angle is lower in the diagnostic band (domain.md section 10).
    band = (c.f_hz > 6) & (c.f_hz < 14)
    assert np.all(c.phi_uncorrected_deg[band] < c.phi_deg[band])


def test_phase_unwrapping_is_independent_of_point_order() -> None:
    f = np.linspace(2, 25, 300)
    h = h_fdz(load_vehicle("opel-agila-rear").linear, f, 900.0)
    perm = np.random.default_rng(3).permutation(f.size)
    np.testing.assert_allclose(phase_angle_deg(f[perm], h[perm]), phase_angle_deg(f, h)[perm])


def test_band_edge_minimum_is_flagged() -> None:
    f = np.linspace(2, 25, 500)
    m = find_phi_min(f, 100 - f)  # falls all the way: the minimum is the band's top edge
    assert m is not None and m.band_edge and m.f_hz == pytest.approx(18.0, abs=0.05)
    m = find_phi_min(f, (f - 9.0) ** 2 + 40)
    assert m is not None and not m.band_edge and m.f_hz == pytest.approx(9.0, abs=0.05)
    assert find_phi_min(f, f, band_hz=(30.0, 40.0)) is None

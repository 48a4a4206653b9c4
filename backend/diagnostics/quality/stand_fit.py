"""The force channel's lag and the plate's moving mass from a loaded recording.

The stand measures F_md = F_dz + m3 zeta'', and a force channel late by d turns every
cycle's ratio into F_md/zeta = (H_Fdz(f) + m3 A(f)) e^(-i omega d), with A = zeta''/zeta
(about -omega^2) the plate acceleration the inertia correction used. The tyre force
H_Fdz depends on the tyre stiffness and the unsprung mass, which a real car need not
share with its model, so both stand quantities are only identifiable with a vehicle
model, and only through the shape of F_md/zeta over the wheel-hop resonance and the top
of the sweep: there the plate term grows as omega^2 while the tyre force levels off, and
a lag is a phase growing with omega that no passive wheel has.

The linear model (domain.md section 3) is fitted to F_md/zeta per cycle in `BAND_HZ`
(residuals relative to |F_md/zeta|) with the unsprung mass, the tyre stiffness, the
suspension damping and the lag free (a coarse grid without lag, then Levenberg-Marquardt
from its best point), twice: with the stated plate mass, and with m3 free (solved in
closed form at every point: it enters linearly). The two fits share the grid and run
side by side in one vectorised loop (each step: both fits' points and forward steps in
one evaluation). A wrong plate mass shows as a much
better fit with m3 free (`PLATE_MISFIT_RATIO`); then the plate mass is suspect and the
lag is the free fit's. Otherwise the stated plate mass stands and the lag is the first
fit's: a car whose tyre or unsprung mass differs from its model moves the free m3 by a
kilogram or two but barely improves the fit, so it is no plate-mass claim.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from backend.diagnostics.curves import SweepCurves
from backend.diagnostics.quality.delay import Basis, DelayEstimate
from backend.diagnostics.quality.findings import Finding, plain
from backend.i18n import Msg
from models.linear import critical_damping_n_s_per_m, h_fdz
from models.vehicle import LinearParams

BAND_HZ = (6.0, 25.0)
MAX_CYCLES = 24  # evenly spread: the curves are smooth, more cycles only cost time
# The grid: unsprung-mass and tyre-stiffness scales of the model's, relative damping.
M2_SCALES = np.geomspace(0.6, 2.2, 6)
K2_SCALES = np.geomspace(0.55, 1.6, 6)
THETA1S = np.geomspace(0.03, 2.0, 7)
LAG_BOUNDS_S = (-5e-3, 5e-3)
# The local fit from the grid's best point: iterations, forward steps (log scales, s)
# and the tolerance on the log scales and on the lag in ms.
MAX_ITERATIONS = 12
LOG_STEP = 1e-4
LAG_STEP_S = 1e-6
TOLERANCE = 1e-2
# The linear model misses a real (non-linear) car's F_md/zeta by a few percent; beyond
# this rms relative misfit it does not describe the car and nothing is claimed.
MAX_RELATIVE_MISFIT = 0.15
# A free plate mass that lowers the misfit below this share of the stated one's explains
# the recording: on simulated cars a wrong plate mass (3.5 kg) gave 0.3-0.5, a tyre or
# unsprung mass unlike the model's 0.8-1.0.
PLATE_MISFIT_RATIO = 0.6
# What the linear model's shape error leaves in the estimates, 1 sigma, measured on
# simulated cars of both published vehicles (settings 0.12-1.39, tyre +-30 %, unsprung
# mass +50 %, plate 11-18 kg, lags 0-3 ms): plate mass 0.1-1.4 kg low, lag within 0.2 ms
# (0.4 ms with a tyre 30 % stiffer than the model's).
MODEL_FLOOR_KG = 0.7
MODEL_FLOOR_LAG_S = 0.13e-3
# Against the class template (a car without a model) the lag came out within 0.5 ms on
# the same cars (both published vehicles, settings 0.13-1.39, tyre +-30 %, unsprung mass
# +50 %).
TEMPLATE_FLOOR_LAG_S = 0.2e-3
FLAG_MIN_KG = 1.5  # a plate-mass difference below this is within what the fit can tell
CORRECT_MAX_SIGMA_KG = 0.8
# The local fit's bounds and steps in its coordinates (log scales, lag in ms), and the
# offsets of a point's forward steps.
_LOWER = np.r_[np.log([M2_SCALES[0], K2_SCALES[0], THETA1S[0]]), LAG_BOUNDS_S[0] * 1e3]
_UPPER = np.r_[np.log([M2_SCALES[-1], K2_SCALES[-1], THETA1S[-1]]), LAG_BOUNDS_S[1] * 1e3]
_STEPS = np.array([LOG_STEP, LOG_STEP, LOG_STEP, LAG_STEP_S * 1e3])
_OFFSETS = np.vstack([np.zeros(4), np.diag(_STEPS)])


@dataclass(frozen=True)
class PlateMassEstimate:
    """The plate's moving mass the recording implies, kg, with its 1-sigma uncertainty."""

    plate_mass_kg: float
    sigma_kg: float
    stated_kg: float  # the plate mass the analysis used

    @property
    def difference_kg(self) -> float:
        """Estimate minus the stated plate mass, kg."""
        return self.plate_mass_kg - self.stated_kg

    @property
    def suspected(self) -> bool:
        return abs(self.difference_kg) > max(FLAG_MIN_KG, 3.0 * self.sigma_kg)

    @property
    def correctable(self) -> bool:
        return self.suspected and self.sigma_kg <= CORRECT_MAX_SIGMA_KG


@dataclass(frozen=True)
class StandEstimate:
    """What the loaded recording says of the stand: the residual lag and the plate mass."""

    delay: DelayEstimate
    plate: PlateMassEstimate


@dataclass(frozen=True)
class _Fit:
    x: NDArray[np.float64]  # log m2 scale, log k2 scale, log theta1, lag (ms)
    cost: float
    m3_kg: float
    jacobian: NDArray[np.float64]


@dataclass(frozen=True)
class _Grid:
    """The linear parameters h_fdz reads, as arrays that broadcast (the grid or points)."""

    m1_kg: NDArray[np.float64]
    m2_kg: NDArray[np.float64]
    k1_n_per_m: float
    k2_n_per_m: NDArray[np.float64]
    c2_n_s_per_m: float


def _parts(
    p: LinearParams,
    f: NDArray[np.float64],
    r: NDArray[np.complex128],
    a: NDArray[np.complex128],
    axes: list[NDArray[np.float64]],
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """The tyre-force part (H_Fdz e^(-i omega d) - R) / |R| and the plate's A e^(-i omega d) / |R|.

    `axes`: unsprung-mass scales, tyre scales, relative dampings, lags (s), each already
    shaped to broadcast against the others with the cycles last (a grid: `_grid_parts`;
    a list of points: `_point_parts`). The residual for a plate mass m3 is the first plus
    m3 times the second.
    """
    m2s, k2s, thetas, lags = axes
    total = p.m1_kg + p.m2_kg
    m2 = p.m2_kg * m2s
    grid = _Grid(total - m2, m2, p.k1_n_per_m, p.k2_n_per_m * k2s, p.c2_n_s_per_m)
    c1 = thetas * critical_damping_n_s_per_m(p)
    w = 1.0 / np.abs(r)
    rot = np.exp(-2j * np.pi * f * lags) * w
    return h_fdz(grid, f, c1) * rot - r * w, a * rot  # type: ignore[arg-type]


def _grid_parts(
    p: LinearParams,
    f: NDArray[np.float64],
    r: NDArray[np.complex128],
    a: NDArray[np.complex128],
    axes: list[NDArray[np.float64]],
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """`_parts` on the grid of the `axes` (unsprung-mass scales, tyre scales, relative
    dampings, lags in s), shape (m2, k2, theta1, lag, cycle)."""
    m2s, k2s, thetas, lags = axes
    return _parts(
        p,
        f,
        r,
        a,
        [
            m2s[:, None, None, None, None],
            k2s[:, None, None, None],
            thetas[:, None, None],
            lags[:, None],
        ],
    )


def _with_plate(
    dh: NDArray[np.complex128], aw: NDArray[np.complex128], m3_kg: float | None
) -> tuple[NDArray[np.complex128], NDArray[np.float64]]:
    """The residuals with the stated plate mass, or (None) with m3's least-squares solution
    at every grid point (it enters linearly), and the m3 used (kg)."""
    if m3_kg is None:
        m3 = -np.sum(np.real(np.conj(aw) * dh), axis=-1) / np.sum(np.abs(aw) ** 2, axis=-1)
    else:
        m3 = np.full(dh.shape[:-1], m3_kg)
    return dh + m3[..., None] * aw, m3


def _real(res: NDArray[np.complex128]) -> NDArray[np.float64]:
    return np.concatenate([res.real, res.imag], axis=-1)


def _point_parts(
    p: LinearParams,
    f: NDArray[np.float64],
    r: NDArray[np.complex128],
    a: NDArray[np.complex128],
    x: NDArray[np.float64],
) -> tuple[NDArray[np.complex128], NDArray[np.complex128]]:
    """`_parts` at a list of points `x` (rows: log m2 scale, log k2 scale, log theta1, lag
    in ms) instead of a grid: one row of cycles per point."""
    cols = [np.exp(x[:, 0]), np.exp(x[:, 1]), np.exp(x[:, 2]), x[:, 3] * 1e-3]
    return _parts(p, f, r, a, [c[:, None] for c in cols])


def _fits(
    p: LinearParams,
    f: NDArray[np.float64],
    r: NDArray[np.complex128],
    a: NDArray[np.complex128],
    plates: list[float | None],
    coarse: tuple[NDArray[np.complex128], NDArray[np.complex128]],
) -> list[_Fit]:
    """Levenberg-Marquardt on all four from the best point of the `coarse` grid (no lag),
    for each plate mass of `plates` (None: m3 solved at every point), side by side.

    Each step evaluates every fit's trial point and its four forward steps in one
    vectorised call, so an accepted step has its Jacobian already; each fit stops on its
    own (`TOLERANCE`, `MAX_ITERATIONS`).
    """
    n = len(plates)
    fixed = np.array([np.nan if m is None else m for m in plates])
    free = np.isnan(fixed)

    def at(xs: NDArray[np.float64], rows: NDArray[np.intp]) -> tuple[NDArray, ...]:
        """Residuals, Jacobians, costs and plate masses at the points `xs` of fits `rows`."""
        dh, aw = _point_parts(p, f, r, a, (xs[:, None, :] + _OFFSETS).reshape(-1, 4))
        dh, aw = dh.reshape(rows.size, 5, -1), aw.reshape(rows.size, 5, -1)
        solved = -np.sum(np.real(np.conj(aw) * dh), axis=-1) / np.sum(np.abs(aw) ** 2, axis=-1)
        m3 = np.where(free[rows, None], solved, fixed[rows, None])
        parts = _real(dh + m3[..., None] * aw)
        r0 = parts[:, 0]
        jac = np.swapaxes((parts[:, 1:] - r0[:, None]) / _STEPS[:, None], 1, 2)
        return r0, jac, np.einsum("ij,ij->i", r0, r0), m3[:, 0]

    xs = np.empty((n, 4))
    for j, m3_kg in enumerate(plates):
        res, _ = _with_plate(*coarse, m3_kg)
        cost = np.sum(np.abs(res) ** 2, axis=-1)
        k = np.unravel_index(int(np.argmin(cost)), cost.shape)
        xs[j] = [np.log(M2_SCALES[k[0]]), np.log(K2_SCALES[k[1]]), np.log(THETA1S[k[2]]), 0.0]
    r0, jac, cost, m3 = at(xs, np.arange(n))
    lam = np.full(n, 1e-2)
    left = np.full(n, MAX_ITERATIONS)
    active = np.arange(n)
    while active.size:
        J, res = jac[active], r0[active]
        jtj = np.swapaxes(J, 1, 2) @ J
        damping = lam[active, None] * np.einsum("kii->ki", jtj)
        lhs = jtj + damping[:, :, None] * np.eye(4)
        step = np.linalg.solve(lhs, -(np.swapaxes(J, 1, 2) @ res[..., None]))[..., 0]
        trial = np.clip(xs[active] + step, _LOWER, _UPPER)
        left[active] -= 1
        r_t, jac_t, cost_t, m3_t = at(trial, active)
        better = cost_t < cost[active]
        up = active[better]
        moved = np.max(np.abs(trial[better] - xs[up]), axis=1)
        xs[up], r0[up], jac[up], cost[up], m3[up] = (
            trial[better],
            r_t[better],
            jac_t[better],
            cost_t[better],
            m3_t[better],
        )
        lam[active] = np.where(better, lam[active] / 3.0, lam[active] * 4.0)
        converged = np.zeros(n, bool)
        converged[up] = moved < TOLERANCE
        active = active[~converged[active] & (left[active] > 0)]
    return [_Fit(xs[j], float(cost[j]), float(m3[j]), jac[j]) for j in range(n)]


def _on_bound(x: NDArray[np.float64]) -> bool:
    """The unsprung mass or the tyre at the grid's edge: a car the model cannot follow."""
    # np.isclose's tolerances, on plain floats.
    edges = ((x[0], _LOWER[0]), (x[0], _UPPER[0]), (x[1], _LOWER[1]), (x[1], _UPPER[1]))
    return any(abs(v - e) <= 1e-8 + 1e-5 * abs(e) for v, e in edges)


def estimate_stand(
    c: SweepCurves, p: LinearParams, stated_kg: float, basis: Basis = "model"
) -> StandEstimate | None:
    """The force lag and the plate mass that reconcile F_md/zeta with the linear model.

    Parameters
    ----------
    c : SweepCurves
        The run-down curves, corrected with `stated_kg` and the delay already removed.
    p : LinearParams
        The vehicle model's linear parameters (masses carrying the measured load), or the
        class template's scaled to the load.
    stated_kg : float
        The plate mass the curves were corrected with, kg.
    basis : {"model", "template"}
        What `p` is: the car's own model, or (no model) its class template, whose lag
        estimate carries the template's wider floor.

    Returns
    -------
    StandEstimate or None
        The residual lag (s, beyond the delay removed) and the plate mass (kg), each with
        its 1-sigma uncertainty (the fit's own, with the model's floor). None when they
        are not identifiable from this recording: too few cycles, no plate mass to read
        the acceleration through, the tyre or unsprung mass on the grid's edge, or a
        model that misses the curves.
    """
    if stated_kg <= 0:
        return None
    sel = np.nonzero(c.in_band(BAND_HZ) & np.isfinite(c.ratio_md) & np.isfinite(c.ratio_dz))[0]
    if sel.size < 20:
        return None
    sel = sel[np.linspace(0, sel.size - 1, min(sel.size, MAX_CYCLES)).round().astype(int)]
    f, r = c.f_hz[sel], c.ratio_md[sel]
    a = (c.ratio_md[sel] - c.ratio_dz[sel]) / stated_kg
    coarse = _grid_parts(p, f, r, a, [M2_SCALES, K2_SCALES, THETA1S, np.zeros(1)])
    # A class template makes no plate-mass claim: no free fit to compare with.
    stated, *others = _fits(
        p, f, r, a, [stated_kg, None] if basis == "model" else [stated_kg], coarse
    )
    free = others[0] if others else stated
    plate_suspect = free.cost < PLATE_MISFIT_RATIO**2 * stated.cost
    best = free if plate_suspect else stated
    n = f.size
    if _on_bound(best.x) or np.sqrt(best.cost / n) > MAX_RELATIVE_MISFIT:
        return None
    s2 = best.cost / max(2 * n - 5, 1)  # per real residual
    cov = s2 * np.linalg.pinv(best.jacobian.T @ best.jacobian)
    floor = MODEL_FLOOR_LAG_S if basis == "model" else TEMPLATE_FLOOR_LAG_S
    lag_sigma = float(np.hypot(np.sqrt(max(cov[3, 3], 0.0)) * 1e-3, floor))
    # m3's own scatter (the rest held): small beside the model's floor.
    m3_sigma = float(np.sqrt(s2 / np.sum(np.abs(a / r) ** 2)))
    m3 = free.m3_kg if plate_suspect else stated_kg
    return StandEstimate(
        delay=DelayEstimate(float(best.x[3]) * 1e-3, lag_sigma, basis),
        plate=PlateMassEstimate(m3, float(np.hypot(m3_sigma, MODEL_FLOOR_KG)), stated_kg),
    )


def plate_mass_finding(est: PlateMassEstimate, corrected: bool, source: Msg | str) -> Finding:
    """The plate-mass check against the recording's own estimate, as a finding."""
    limit = Msg("max({minimum:g} kg, 3 sigma of the estimate)", minimum=FLAG_MIN_KG)
    diff = plain(est.difference_kg, 2)
    implied = Msg(
        "the recording implies a plate mass of {mass_kg:.1f} kg (+/- {sigma_kg:.1f} kg), not "
        "the {stated_kg:.2f} kg of the {source}",
        mass_kg=est.plate_mass_kg,
        sigma_kg=est.sigma_kg,
        stated_kg=est.stated_kg,
        source=source,
    )
    if not est.suspected:
        return Finding.ok(
            "plate_mass_consistent",
            diff,
            limit,
            Msg(
                "the recording agrees with the {source}'s plate mass ({stated_kg:.2f} kg)",
                source=source,
                stated_kg=est.stated_kg,
            ),
        )
    if corrected:
        message = Msg(
            "{implied}: the analysis corrected the plate inertia with the estimate - check "
            "the stand's plate_mass_kg setting and run the stand self-test",
            implied=implied,
        )
    else:
        message = Msg(
            "re-test: {implied} - run the stand self-test; the phase angle may be off by "
            "a few degrees",
            implied=implied,
        )
    return Finding.fail("plate_mass_inconsistent", diff, limit, message)

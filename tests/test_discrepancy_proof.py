"""The proof: recordings with an effect hidden from the base model, and the workflow names it.

Every recording is simulated with the engine, with sensor noise and a damper scale the
workflow is not told. The reference values are the simulation's own parameters (the
hidden friction amplitude, tyre scale, masses); none comes from the code under test.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import pytest

from backend.diagnostics.discrepancy.result import DiscrepancyResult
from backend.diagnostics.discrepancy.workflow import run_discrepancy
from backend.diagnostics.prepared import prepare
from models.effects import ALL_EFFECTS, Effect
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import VehicleModel, load_vehicle

ASTRA, AGILA = "opel-astra-van-rear", "opel-agila-rear"
STRUCTURAL = {e.value for e in Effect} - {"plate_inertia"}
TYRE_SCALE = 0.75  # tyre stiffness -25 % (under-inflated)
UNSPRUNG_FACTOR = 1.3  # unsprung mass +30 %
TRUE_PLATE_MASS_KG = 20.0  # the stand's real moving mass; its metadata says 14.5 kg
PARAM_TOLERANCE = 0.2
GAP_REDUCTION_MIN_PCT = 70.0


@dataclass(frozen=True)
class Case:
    """Recordings of one car with hidden effects, and the base model the workflow gets."""

    vehicle: str
    scales: tuple[float, ...]  # damper scale of each recording (not told to the workflow)
    hidden: tuple[str, ...]  # effects the base model lacks (empty: clean data)
    seed: int
    base: str = "nonlinear"
    extra: dict[str, float] = field(default_factory=dict)

    @property
    def id(self) -> str:
        what = "+".join(self.hidden) or "clean"
        return f"{self.vehicle.split('-')[1]}-{what}-{'/'.join(map(str, self.scales))}-s{self.seed}"


CASES = [
    # Structural effects switched off in the base, in turn.
    Case(ASTRA, (0.3,), ("sliding_friction",), 1),
    Case(AGILA, (0.24,), ("sliding_friction",), 2),
    Case(ASTRA, (0.26, 0.49), ("sliding_friction",), 3),
    Case(ASTRA, (0.06,), ("wheel_hop",), 4),
    Case(ASTRA, (0.08, 0.3), ("wheel_hop",), 5),
    Case(ASTRA, (0.12,), ("wheel_hop",), 6),
    Case(ASTRA, (0.3,), ("damper_power_law",), 7),
    Case(AGILA, (0.3,), ("damper_power_law",), 8),
    Case(ASTRA, (0.62,), ("damper_power_law",), 9),
    Case(ASTRA, (0.34,), ("progressive_spring",), 10),
    Case(ASTRA, (0.78,), ("progressive_spring",), 11),
    Case(ASTRA, (0.3,), ("tyre_nonlinearity",), 12),
    Case(AGILA, (0.2,), ("tyre_nonlinearity",), 13),
    # Parametric: tyre -25 %, unsprung mass +30 %, plate 20 kg instead of 14.5 kg.
    Case(ASTRA, (0.3,), ("tyre_stiffness",), 14),
    Case(AGILA, (0.27, 0.52), ("tyre_stiffness",), 15),
    Case(ASTRA, (0.49,), ("unsprung_mass",), 16),
    Case(AGILA, (0.2,), ("unsprung_mass",), 17),
    Case(ASTRA, (0.3,), ("plate_mass",), 18),
    Case(AGILA, (0.44,), ("plate_mass",), 19),
    # Clean data: nothing missing.
    Case(ASTRA, (0.3,), (), 20),
    Case(AGILA, (0.24,), (), 21),
    Case(ASTRA, (0.12,), (), 22),
    Case(AGILA, (0.17, 0.52), (), 23),
    # Two hidden effects.
    Case(ASTRA, (0.3,), ("sliding_friction", "tyre_stiffness"), 24),
    Case(AGILA, (0.3,), ("plate_mass", "unsprung_mass"), 25),
    Case(ASTRA, (0.26, 0.49), ("damper_power_law", "tyre_stiffness"), 26),
]


def truth(case: Case, vehicle: VehicleModel) -> dict[str, float]:
    """The hidden parameters' true values, by the workflow's parameter names."""
    out = {}
    if "sliding_friction" in case.hidden:
        out["ats1_n"] = vehicle.nonlinear.ats1_n
    if "tyre_stiffness" in case.hidden:
        out["k2_scale"] = TYRE_SCALE
    if "unsprung_mass" in case.hidden:
        out["m2_kg"] = UNSPRUNG_FACTOR * vehicle.linear.m2_kg
    if "plate_mass" in case.hidden:
        out["m3_kg"] = TRUE_PLATE_MASS_KG
    return out


def run_case(case: Case) -> tuple[DiscrepancyResult, dict[str, float]]:
    """Simulate the case's recordings and run the workflow on them."""
    v = load_vehicle(case.vehicle)
    assert isinstance(v, VehicleModel)
    true = truth(case, v)
    recordings = []
    for i, scale in enumerate(case.scales):
        qc = QuarterCar.from_vehicle(
            v,
            scale,
            ALL_EFFECTS,
            k2_scale=true.get("k2_scale", 1.0),
            m2_kg=true.get("m2_kg"),
            plate_mass_kg=true.get("m3_kg"),
        )
        # The stand believes its table plate mass whatever the plate really weighs.
        sensors = SensorOptions(seed=1000 * case.seed + i, plate_mass_meta_kg=v.stand.plate_mass_kg)
        rec, _ = simulate_standard_test(qc, sensors)
        recordings.append((f"rec{i}", prepare(rec)))
    without = [h for h in case.hidden if h in STRUCTURAL]
    return run_discrepancy(recordings, v, case.base, without), true  # type: ignore[arg-type]


@pytest.mark.slow
@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_the_hidden_effect_is_named_first_and_fitted(case: Case) -> None:
    res, true = run_case(case)
    if not case.hidden:
        assert res.named_effects == [], res.named_effects
        assert res.verdict == "nothing_missing", res.message
        return
    assert res.steps and res.steps[0].effect in case.hidden, [s.effect for s in res.steps]
    assert set(case.hidden) <= set(res.named_effects), res.named_effects
    for name, value in true.items():
        fitted = res.parameters[name]
        assert abs(fitted.value - value) <= PARAM_TOLERANCE * value, (name, fitted, value)
        assert 0 < fitted.uncertainty < abs(value)
    assert res.gap_reduction_pct is not None
    assert res.gap_reduction_pct >= GAP_REDUCTION_MIN_PCT, (res.gap_before, res.gap_after)

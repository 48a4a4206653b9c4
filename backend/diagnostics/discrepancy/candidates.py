"""The library of candidate effects and the model structures built from them.

A structural candidate switches an engine effect on (domain.md section 4); a parametric
one frees a parameter the base model takes from the vehicle table or the recording.
Sliding friction is both: switched on, with its amplitude Ats1 free. An effect the base
model already has is offered again with its parameter free (`refit_of`): a base effect
set to the wrong value is re-fitted, not explained by another one. A sensor candidate
(sensors.py) is a fault of the stand's channels, not of the car: the force channel's lag
or mains hum on it.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Literal

from backend.diagnostics.discrepancy.sensors import SensedCar
from models.effects import Effect
from models.quarter_car import QuarterCar
from models.vehicle import VehicleModel


@dataclass(frozen=True)
class Parameter:
    """A fitted parameter: bounds, finite-difference step, trust-region scale, starts."""

    name: str
    unit: str
    lower: float
    upper: float
    step: float
    scale: float
    starts: tuple[float, ...]


@dataclass(frozen=True)
class Candidate:
    """A change the engine can make to the model: an effect switched on or a parameter freed."""

    name: str
    kind: Literal["structural", "parametric", "sensor"]
    description: str
    effect: Effect | None = None  # the engine effect a structural candidate switches on
    parameter_name: str | None = None
    refits: Effect | None = None  # the base model's effect whose parameter it frees

    def parameter(self, vehicle: VehicleModel, plate_mass_kg: float) -> Parameter | None:
        """The candidate's free parameter for this vehicle and believed plate mass, if any."""
        lin = vehicle.linear
        match self.parameter_name:
            case "ats1_n":
                return Parameter("ats1_n", "N", 0.0, 300.0, 3.0, 10.0, (15.0, 60.0))
            case "k2_scale":
                return Parameter("k2_scale", "-", 0.5, 1.6, 0.005, 0.05, (0.85, 1.15))
            case "m2_kg":
                m = lin.m2_kg
                return Parameter("m2_kg", "kg", 0.5 * m, 2.0 * m, 0.01 * m, 0.05 * m, (m, 1.25 * m))
            case "m1_kg":
                m = lin.m1_kg
                return Parameter("m1_kg", "kg", 0.6 * m, 1.8 * m, 0.01 * m, 0.05 * m, (m, 1.2 * m))
            case "m3_kg":
                m = max(plate_mass_kg, 1.0)
                return Parameter("m3_kg", "kg", 0.0, 4.0 * m, 0.2, 1.0, (m, 1.3 * m))
            case "force_delay_s":
                # Early (slipped samples) or late; plausibility refuses beyond 20 ms.
                return Parameter("force_delay_s", "s", -5e-3, 10e-3, 2e-5, 5e-4, (0.0, 2e-3))
        return None


CANDIDATES: tuple[Candidate, ...] = (
    Candidate(
        "sliding_friction",
        "structural",
        "dry friction in the suspension, amplitude Ats1 fitted",
        Effect.SLIDING_FRICTION,
        "ats1_n",
    ),
    Candidate("wheel_hop", "structural", "the tyre can leave the plate", Effect.WHEEL_HOP),
    Candidate(
        "damper_power_law",
        "structural",
        "power-law damper, different in rebound and compression",
        Effect.DAMPER_POWER_LAW,
    ),
    Candidate(
        "progressive_spring",
        "structural",
        "the suspension spring's progressive (cubic) branch",
        Effect.PROGRESSIVE_SPRING,
    ),
    Candidate(
        "tyre_nonlinearity",
        "structural",
        "the tyre's non-linear (cubic) radial spring",
        Effect.TYRE_NONLINEARITY,
    ),
    Candidate(
        "tyre_stiffness",
        "parametric",
        "tyre radial stiffness differs (inflation pressure): k2 scale fitted",
        parameter_name="k2_scale",
    ),
    Candidate("unsprung_mass", "parametric", "unsprung mass m2 fitted", parameter_name="m2_kg"),
    Candidate("sprung_mass", "parametric", "sprung mass m1 fitted", parameter_name="m1_kg"),
    Candidate(
        "plate_mass",
        "parametric",
        "the plate's true moving mass m3 differs from the one the stand corrects with",
        parameter_name="m3_kg",
    ),
    Candidate(
        "channel_delay",
        "sensor",
        "the force channel lags the displacement channel: the lag fitted",
        parameter_name="force_delay_s",
    ),
    Candidate(
        "mains_interference",
        "sensor",
        "mains hum on the force channel: its lines' amplitudes and phases solved",
    ),
)
CANDIDATE_BY_NAME = {c.name: c for c in CANDIDATES}
STRUCTURAL_EFFECTS = frozenset(c.effect for c in CANDIDATES if c.effect is not None)


def refit_of(candidate: Candidate) -> Candidate:
    """A structural candidate with a parameter, for a base model that already has its effect:
    the effect stays as it is, its parameter is freed (kind parametric)."""
    return replace(
        candidate,
        kind="parametric",
        description=f"{candidate.description}: the base model has it, its value re-fitted",
        effect=None,
        refits=candidate.effect,
    )


@dataclass(frozen=True)
class Structure:
    """A model structure: the vehicle, the base model's effects and the candidates added."""

    vehicle: VehicleModel
    base_effects: frozenset[Effect]
    added: tuple[Candidate, ...] = field(default=())

    @property
    def effects(self) -> frozenset[Effect]:
        """The engine effects switched on."""
        return self.base_effects | {c.effect for c in self.added if c.effect is not None}

    def remaining(self) -> list[Candidate]:
        """Candidates not yet in the model: structural ones whose effect is off, and those
        whose effect the base has, with its parameter freed (`refit_of`)."""
        names = {c.name for c in self.added}
        out = []
        for c in CANDIDATES:
            if c.name in names:
                continue
            if c.effect is None or c.effect not in self.effects:
                out.append(c)
            elif c.effect in self.base_effects and c.parameter_name is not None:
                out.append(refit_of(c))
        return out

    @property
    def sensed(self) -> bool:
        """A sensor candidate is in the model: its cars are `SensedCar`s."""
        return any(c.kind == "sensor" for c in self.added)

    def with_candidate(self, candidate: Candidate) -> Structure:
        """This structure with one more candidate."""
        return Structure(self.vehicle, self.base_effects, (*self.added, candidate))

    def parameters(self, plate_mass_kg: float) -> list[Parameter]:
        """The free parameters of the added candidates, in the order added."""
        params = [c.parameter(self.vehicle, plate_mass_kg) for c in self.added]
        return [p for p in params if p is not None]

    def car(
        self, damper_scale: float, values: Mapping[str, float], plate_mass_kg: float
    ) -> QuarterCar | SensedCar:
        """The car of one recording: its damper scale, the fitted values, the table otherwise.

        `plate_mass_kg` is what the recording's stand believes; the plate-mass candidate's
        `m3_kg` replaces it as the plate's true mass. With a sensor candidate, the car on
        a stand with its faults (`SensedCar`).
        """
        qc = QuarterCar.from_vehicle(
            self.vehicle,
            damper_scale,
            effects=self.effects,
            ats1_n=values.get("ats1_n"),
            m1_kg=values.get("m1_kg"),
            m2_kg=values.get("m2_kg"),
            k2_scale=values.get("k2_scale", 1.0),
            plate_mass_kg=values.get("m3_kg", plate_mass_kg),
        )
        if not self.sensed:
            return qc
        mains = any(c.name == "mains_interference" for c in self.added)
        return SensedCar(qc, values.get("force_delay_s", 0.0), mains)

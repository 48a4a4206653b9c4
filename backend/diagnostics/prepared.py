"""A recording prepared for diagnosis: corrected signals and run-down curves."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from backend.diagnostics.curves import SweepCurves, sweep_curves
from backend.diagnostics.quality.channel_checks import (
    check_accelerometer,
    check_displacement_sign,
    check_plate_mass,
)
from backend.diagnostics.quality.delay import delay_finding, estimate_from_passivity
from backend.diagnostics.quality.findings import Finding
from backend.diagnostics.quality.mains import remove_mains
from backend.diagnostics.quality.stand_fit import estimate_stand, plate_mass_finding
from backend.diagnostics.recording import rest_end_index
from backend.diagnostics.result import Notice, TestKind
from backend.diagnostics.signals import AnalysisError, StandSignals, stand_signals
from backend.diagnostics.templates import template_linear
from backend.i18n import Msg
from models.recording import Recording
from models.vehicle import G, LinearParams, Vehicle, VehicleModel
from models.vehicle_kind import kind_of

ProgressFn = Callable[[str], None]


@dataclass(frozen=True)
class PreparedRecording:
    """A recording with its corrected signals and curves, shared by the fast and slow parts.

    `curves` is None for a joint-play test: a lateral-mode recording has no vertical
    excitation, so no phase-angle curves.
    """

    recording: Recording
    signals: StandSignals
    curves: SweepCurves | None
    notices: tuple[Notice, ...] = field(default_factory=tuple)
    findings: tuple[Finding, ...] = field(default_factory=tuple)  # the channel-level checks

    @property
    def test_kind(self) -> TestKind:
        """Which diagnosis the recording allows (see `AnalysisResult.test_kind`)."""
        return "phase" if self.curves is not None else "joint_play"

    @property
    def phase_curves(self) -> SweepCurves:
        """The run-down curves of a phase test."""
        if self.curves is None:
            raise AnalysisError(
                "lateral_mode",
                Msg(
                    "a lateral-mode recording has no vertical excitation: the "
                    "phase-angle diagnosis needs a vertical or mixed-mode test"
                ),
            )
        return self.curves


def test_kind_of(rec: Recording) -> TestKind:
    """The test a recording is: the lateral mode moves the wheel only sideways."""
    return "joint_play" if rec.meta.mode == "lateral" else "phase"


def prepare(
    rec: Recording,
    plate_mass_kg: float | None = None,
    force_delay_s: float | None = None,
    notices: Sequence[Notice] = (),
    vehicle: Vehicle | None = None,
) -> PreparedRecording:
    """Check and correct the channels, then extract the run-down curves.

    Stand values (`plate_mass_kg`, `force_delay_s`: the stand's self-test) fill missing
    metadata. Before the per-cycle fit the channels are checked against each other: an
    accelerometer that disagrees with the displacement is replaced by the derived
    acceleration, mains lines are notched out, and the force channel's lag is estimated:
    with a vehicle model together with the plate mass the loaded recording implies (the
    lag removed, the recording's plate mass replaced, each when its estimate is good
    enough), without one only where the lag breaks passivity. Every check is a finding,
    said in the result.

    A lateral-mode recording gets no run-down curves: its vertical displacement is sensor
    noise, cycles found in it would be meaningless. Its signals still give the static wheel
    load F_z0 that W_y is divided by (metadata or rest period, and the plate mass).
    """
    out = list(notices)
    joint_play = test_kind_of(rec) == "joint_play"
    if joint_play:
        sig = stand_signals(rec, plate_mass_kg, force_delay_s)
        return PreparedRecording(rec, sig, None, (*out, *_stand_notices(rec, sig)))
    had_accelerometer = rec.plate_acceleration_m_s2 is not None
    findings: list[Finding] = []
    rest_end = rest_end_index(rec.channels)
    sign = check_displacement_sign(rec, rest_end)
    if sign is not None:
        findings.append(sign)
    rec, mains = remove_mains(rec, rest_end)
    if mains is not None:
        findings.append(mains)
    plate = check_plate_mass(rec.meta.plate_mass_kg, plate_mass_kg)
    if plate is not None:
        findings.append(plate)
    sig = stand_signals(rec, plate_mass_kg, force_delay_s)
    curves = sweep_curves(sig)
    if sign is None or sign.passed:
        # An inverted displacement would make the accelerometer look inverted too.
        checked, acc = check_accelerometer(rec, curves, sig.plate_mass_kg)
        if acc is not None:
            findings.append(acc)
        if checked is not rec:
            rec = checked
            sig = stand_signals(rec, plate_mass_kg, force_delay_s)
            curves = sweep_curves(sig)
    rec, sig, curves, stand_findings = _check_stand(rec, sig, curves, vehicle, force_delay_s)
    findings += stand_findings
    if sig.acceleration_source == "derived" and not had_accelerometer:
        out.append(
            Notice(
                code="acceleration_derived",
                message=Msg(
                    "no plate accelerometer channel: the plate acceleration for the inertia "
                    "correction was derived from the displacement"
                ),
            )
        )
    return PreparedRecording(rec, sig, curves, (*out, *_stand_notices(rec, sig)), tuple(findings))


def _stand_notices(rec: Recording, sig: StandSignals) -> list[Notice]:
    if rec.meta.plate_mass_kg is not None:
        return []
    return [
        Notice(
            code="plate_mass_from_stand",
            message=Msg(
                "plate mass {plate_mass_kg:.2f} kg taken from the stand's self-test",
                plate_mass_kg=sig.plate_mass_kg,
            ),
        )
    ]


def _loaded_linear(vehicle: VehicleModel, sig: StandSignals) -> LinearParams:
    """The model's linear car with the sprung mass carrying the measured static load."""
    lin = vehicle.linear
    m1 = sig.static_load_n / G - lin.m2_kg
    return lin.model_copy(update={"m1_kg": m1}) if m1 > 0.5 * lin.m1_kg else lin


def _check_stand(
    rec: Recording,
    sig: StandSignals,
    curves: SweepCurves,
    vehicle: Vehicle | None,
    stand_delay_s: float | None,
) -> tuple[Recording, StandSignals, SweepCurves, list[Finding]]:
    """The force lag (and with a vehicle model the plate mass) estimated from the curves;
    each removed or replaced when its estimate is good enough.

    The stand's self-test stays the first source: a lag or a plate mass that disagrees
    with it is only reported (run the self-test again), never silently replaced; a lag
    the estimate cannot confirm (within 3 sigma) leaves it standing, while against the
    file's delay or none it is flagged for a check.
    """
    self_test = Msg("stand's self-test")
    if rec.meta.force_delay_s is not None:
        source = Msg("recording's force_delay_s")
    elif stand_delay_s is not None:
        source = self_test
    else:
        source = Msg("recording (no force_delay_s)")
    stand = None
    quarter_car = kind_of(vehicle).quarter_car
    if quarter_car is not None:
        stand = estimate_stand(curves, _loaded_linear(quarter_car, sig), sig.plate_mass_kg)
        est = None if stand is None else stand.delay
    else:
        est = estimate_from_passivity(curves)
        if est is None and vehicle is None:
            # No model: the class template tells a lag (never a plate mass) less surely.
            typical = template_linear(sig.static_load_n)
            guess = estimate_stand(curves, typical, sig.plate_mass_kg, "template")
            est = None if guess is None else guess.delay
    assumed = sig.force_delay_s
    fix_delay = est is not None and est.correctable and source is not self_test
    plate_from_file = rec.meta.plate_mass_kg is not None
    fix_plate = stand is not None and plate_from_file and stand.plate.correctable
    findings = [delay_finding(est, assumed, fix_delay, source, curves, source is self_test)]
    if stand is not None:
        plate_source = Msg("recording's plate_mass_kg") if plate_from_file else self_test
        findings.append(plate_mass_finding(stand.plate, fix_plate, plate_source))
    if fix_delay or fix_plate:
        meta = rec.meta
        if fix_delay:
            assert est is not None
            meta = dataclasses.replace(meta, force_delay_s=assumed + est.lag_s)
        if fix_plate:
            assert stand is not None
            meta = dataclasses.replace(meta, plate_mass_kg=round(stand.plate.plate_mass_kg, 2))
        rec = dataclasses.replace(rec, meta=meta)
        sig = stand_signals(rec, sig.plate_mass_kg, assumed)
        curves = sweep_curves(sig)
    return rec, sig, curves, findings

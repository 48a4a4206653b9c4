"""A recording prepared for diagnosis: corrected signals and run-down curves."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

from backend.diagnostics.curves import SweepCurves, sweep_curves
from backend.diagnostics.result import Notice, TestKind
from backend.diagnostics.signals import AnalysisError, StandSignals, stand_signals
from models.recording import Recording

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
                "a lateral-mode recording has no vertical excitation: the phase-angle "
                "diagnosis needs a vertical or mixed-mode test",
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
) -> PreparedRecording:
    """Correct the signals and extract the run-down curves (stand values fill missing metadata).

    A lateral-mode recording gets no run-down curves: its vertical displacement is sensor
    noise, cycles found in it would be meaningless. Its signals still give the static wheel
    load F_z0 that W_y is divided by (metadata or rest period, and the plate mass).
    """
    sig = stand_signals(rec, plate_mass_kg, force_delay_s)
    out = list(notices)
    joint_play = test_kind_of(rec) == "joint_play"
    if sig.acceleration_source == "derived" and not joint_play:
        # The plate acceleration only enters the inertia correction of the phase analysis.
        out.append(
            Notice(
                code="acceleration_derived",
                message="no plate accelerometer channel: the plate acceleration for the "
                "inertia correction was derived from the displacement",
            )
        )
    if rec.meta.plate_mass_kg is None:
        out.append(
            Notice(
                code="plate_mass_from_stand",
                message=f"plate mass {sig.plate_mass_kg:.2f} kg taken from the stand's self-test",
            )
        )
    return PreparedRecording(rec, sig, None if joint_play else sweep_curves(sig), tuple(out))

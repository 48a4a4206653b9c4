"""Dimensions and display scales of the 3D rig: what is drawn where, in metres."""

from __future__ import annotations

from dataclasses import dataclass

# Layout: z up, x along the tyre's rolling direction, y along the axle (the camera looks
# from -y). The tyre sits at y = 0; spring, damper and body stand inboard at AXLE_Y so
# that they do not pass through the tyre.
TYRE_WIDTH_M = 0.2
AXLE_Y_M = TYRE_WIDTH_M / 2 + 0.15
HUB_RADIUS_M = 0.09
SPRING_X_M = -0.09
DAMPER_X_M = 0.09
SPRING_RADIUS_M = 0.05
SPRING_TURNS = 7
BODY_SIZE_M = (0.6, 0.42, 0.22)
BODY_CLEARANCE_M = 0.22  # body bottom above the tyre top at rest
PLATE_SIZE_M = (0.9, 0.6, 0.04)
BASE_SIZE_M = (1.0, 0.7, 0.15)
FORCE_Y_M = -(TYRE_WIDTH_M / 2 + 0.07)  # the arrow stands in front of the tyre
MIN_ARROW_M = 0.07  # shorter arrows lose their head; a lifted tyre still shows a red stub
LIFT_GAP_M = 0.006  # a lifted tyre is drawn at least this far above the plate

DEFAULT_TYRE_RADIUS_M = 0.3
DEFAULT_EXAGGERATION = 10.0
DEFAULT_FORCE_SCALE_M_PER_N = 1.5e-4  # 1 kN draws 0.15 m


@dataclass(frozen=True)
class RigGeometry:
    """The vehicle-dependent sizes and the display scales of one rig scene."""

    tyre_radius_m: float = DEFAULT_TYRE_RADIUS_M
    tyre_static_deflection_m: float = 0.0  # under the static load, true metres
    exaggeration: float = DEFAULT_EXAGGERATION  # vertical displacements and tyre deflection
    force_scale_m_per_n: float = DEFAULT_FORCE_SCALE_M_PER_N

    @property
    def hub_rest_z_m(self) -> float:
        """Hub height above the plate at rest: the free radius less the drawn static deflection."""
        # The static deflection is exaggerated like every other displacement, so the drawn tyre
        # leaves the plate exactly when the real one does; a very soft tyre would push the hub
        # into the plate, so the drawing keeps at least half the radius.
        squash = self.exaggeration * self.tyre_static_deflection_m
        return max(self.tyre_radius_m - squash, 0.5 * self.tyre_radius_m)

    @property
    def body_gap_m(self) -> float:
        """Drawn distance from the hub to the body's underside at rest (the spring's length)."""
        return self.tyre_radius_m + BODY_CLEARANCE_M

    @property
    def damper_part_m(self) -> float:
        """Length of each damper part: tube on the wheel, rod on the body (they overlap)."""
        return 0.6 * self.body_gap_m

    @property
    def legend(self) -> str:
        """What the drawing's scales mean, for its caption."""
        kn = 1000.0 * self.force_scale_m_per_n
        return (
            f"vertical motion and tyre deflection x{self.exaggeration:g}; "
            f"force arrow {kn:g} m per kN"
        )

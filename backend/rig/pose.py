"""One instant of a stand test and where it puts the rig's parts: pure arithmetic, no viser."""

from __future__ import annotations

from dataclasses import dataclass

from backend.rig.geometry import LIFT_GAP_M, MIN_ARROW_M, RigGeometry

Rgb = tuple[int, int, int]

CONTACT_COLOR: Rgb = (40, 110, 230)
LIFT_OFF_COLOR: Rgb = (220, 0, 0)
LATERAL_FORCE_COLOR: Rgb = (240, 140, 0)
# Lateral forces are a few hundred newtons against a few kN vertical: drawn 4x longer.
LATERAL_FORCE_GAIN = 4.0


@dataclass(frozen=True)
class FrameState:
    """The test at one instant; displacements in true metres from the static position."""

    plate_m: float
    wheel_m: float
    body_m: float | None  # None: not known (a measured test), the body is hidden
    contact_force_n: float  # total tyre-plate force N
    in_contact: bool
    f_hz: float | None  # excitation frequency; None while the plate is at rest
    phi_deg: float | None  # Phi(f) of the analysis at f_hz; None outside its curve
    plate_lateral_m: float = 0.0  # lateral platform displacement (multi-purpose platform)
    lateral_force_n: float | None = None  # F_y on the platform; None: no lateral channel


@dataclass(frozen=True)
class RigPose:
    """Drawn positions (metres, z up, plate top at rest = 0) of the rig for one state."""

    plate_top_z_m: float
    hub_z_m: float
    body_bottom_z_m: float | None
    tyre_center_dz_m: float  # tyre centre relative to the hub
    tyre_vertical_scale: float  # drawn vertical semi-axis / free radius
    spring_length_m: float | None
    force_tip_z_m: float
    force_color: Rgb
    status: str
    plate_y_m: float = 0.0  # drawn lateral offset of the plate (and of the wheel above it)
    lateral_force_tip_dy_m: float | None = None  # F_y arrow from the contact patch, along y


def rig_pose(geometry: RigGeometry, state: FrameState) -> RigPose:
    """Where one frame's state puts the plate, wheel, tyre, spring, body and force arrow."""
    k = geometry.exaggeration
    r = geometry.tyre_radius_m
    plate = k * state.plate_m
    hub = geometry.hub_rest_z_m + k * state.wheel_m
    # The tyre keeps its top on the hub's circle and its bottom on the plate while in contact.
    top = hub + r
    bottom = plate if state.in_contact else max(hub - r, plate + LIFT_GAP_M)
    half_height = max(0.5 * (top - bottom), 0.2 * r)
    body = None
    spring = None
    if state.body_m is not None:
        body = geometry.hub_rest_z_m + geometry.body_gap_m + k * state.body_m
        spring = body - hub
    arrow = max(state.contact_force_n * geometry.force_scale_m_per_n, MIN_ARROW_M)
    lateral = (
        None
        if state.lateral_force_n is None
        else state.lateral_force_n * geometry.force_scale_m_per_n * LATERAL_FORCE_GAIN
    )
    return RigPose(
        plate_top_z_m=plate,
        hub_z_m=hub,
        body_bottom_z_m=body,
        tyre_center_dz_m=r - half_height,
        tyre_vertical_scale=half_height / r,
        spring_length_m=spring,
        force_tip_z_m=plate + arrow,
        force_color=CONTACT_COLOR if state.in_contact else LIFT_OFF_COLOR,
        status=status_text(state),
        plate_y_m=k * state.plate_lateral_m,
        lateral_force_tip_dy_m=lateral,
    )


def status_text(state: FrameState) -> str:
    """The frame's readout: frequency, Phi at that frequency, contact force, lift-off."""
    f = "f --" if state.f_hz is None else f"f {state.f_hz:.2f} Hz"
    phi = "Φ --" if state.phi_deg is None else f"Φ {state.phi_deg:.1f}°"
    force = f"F {state.contact_force_n / 1000.0:.2f} kN"
    if state.lateral_force_n is not None:
        force += f"   F_y {state.lateral_force_n / 1000.0:+.2f} kN"
    lift = "" if state.in_contact else "  TYRE OFF THE PLATE"
    return f"{f}   {phi}   {force}{lift}"

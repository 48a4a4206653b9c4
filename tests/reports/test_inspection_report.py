"""The PDF inspection report: its text carries the values of the diagnosis."""

from __future__ import annotations

import io
from datetime import UTC, datetime

from pypdf import PdfReader

from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.prepared import prepare
from backend.diagnostics.result import FrictionResult
from backend.reports.inspection import ReportData, WheelEntry, render_inspection_report
from models.quarter_car import QuarterCar
from models.simulate import SensorOptions, simulate_standard_test
from models.vehicle import load_vehicle


def _result(scale: float, seed: int, wheel: str):
    v = load_vehicle("opel-agila-rear")
    rec, _ = simulate_standard_test(
        QuarterCar.from_vehicle(v, scale), SensorOptions(seed=seed, wheel=wheel)
    )
    return analyze_prepared(prepare(rec), v)


def test_report_text_carries_the_values() -> None:
    left = _result(1.0, 1, "RL")
    right = _result(0.12, 2, "RR").model_copy(update={"friction": FrictionResult(status="pending")})
    data = ReportData(
        workshop="Garage Nord",
        vin="W0L0XCF0814000001",
        registration="AB-123-CD",
        make="Opel",
        model="Agila",
        odometer_km=123456,
        tested_at=datetime(2026, 12, 12, 10, 15, tzinfo=UTC),
        stand_id="TUZ-1E-0042",
        technician="Ana Tech",
        code_version="9.9.9",
        tyre_pressures_bar={"RL": 2.2, "RR": 2.1},
        wheels=[WheelEntry("RL", left), WheelEntry("RR", right)],
    )
    pdf = render_inspection_report(data)
    assert pdf.startswith(b"%PDF")
    text = "\n".join(p.extract_text() for p in PdfReader(io.BytesIO(pdf)).pages)
    for expected in (
        "Garage Nord",
        "W0L0XCF0814000001",
        "AB-123-CD",
        "Opel Agila",
        "123456 km",
        "2026-12-12 10:15",
        "TUZ-1E-0042",
        "Ana Tech",
        "RL 2.2 bar",
        "9.9.9",
        "Signature",
        "SIMULATED TEST",
        f"{left.phi_min_deg:.1f} deg",
        f"{right.phi_min_deg:.1f} deg",
        f"{left.phi_min_uncorrected_deg:.1f} deg",
        f"{left.f_at_phi_min_hz:.1f} Hz",
        f"{left.eusama_adhesion_pct:.0f} %",
        f"{left.tyre_rigidity_n_per_mm:.0f} N/mm",
        f"{left.theta1_estimate.nonlinear:.3f}",
        "Strong (good)" if left.grade == "strong" else left.grade_words,
        "Fail: damping insufficient",
        "still being computed",
        "Left/right differences",
        "Rear axle",
    ):
        assert expected in text, expected
    assert "FAIL" in text  # the axle with a worn right damper fails the relative criterion


def _ax_visit(vin: str, wheels: list[WheelEntry]) -> ReportData:
    """A visit of a Citroen AX on a multi-purpose platform."""
    return ReportData(
        workshop="Garage Nord",
        vin=vin,
        registration=None,
        make="Citroen",
        model="AX",
        odometer_km=None,
        tested_at=datetime(2026, 12, 12, 11, 0, tzinfo=UTC),
        stand_id="MPP-1",
        technician=None,
        code_version="9.9.9",
        wheels=wheels,
    )


def test_report_shows_the_joint_play_finding_of_a_platform_test() -> None:
    from backend.diagnostics.recording_io import read_recording
    from models.macpherson import MacPhersonCorner
    from models.platform import simulate_platform_test
    from models.recording import to_csv
    from models.vehicle import load_macpherson

    v = load_macpherson("citroen-ax-front")
    rec, _ = simulate_platform_test(
        MacPhersonCorner.from_vehicle(v, "bush_damage"), SensorOptions(seed=3, wheel="FL")
    )
    rec, _ = read_recording(to_csv(rec).encode())
    res = analyze_prepared(prepare(rec), v)
    # 1 mm bush play in the mixed mode: within the car's ordinary variation it is likely
    # (95 %) but the sound corner is not ruled out: inconclusive, the vertical mode settles it.
    lat = res.lateral
    assert lat is not None and lat.condition == "inconclusive"
    assert lat.recommended_mode == "vertical"
    data = _ax_visit("VF7ZAKFZ0J0000001", [WheelEntry("FL", res)])
    text = "\n".join(
        p.extract_text() for p in PdfReader(io.BytesIO(render_inspection_report(data))).pages
    )
    text = " ".join(text.split())  # lines wrap anywhere in the PDF
    assert "Joint play (FL)" in text and f"{lat.w_y_mean:.3f}" in text
    assert "joint condition inconclusive" in text
    assert "test the wheel again in the vertical platform mode" in text


def test_report_of_a_joint_play_test_names_the_condition_and_gives_no_grade() -> None:
    from models.macpherson import MacPhersonCorner
    from models.platform import PlatformTest, simulate_platform_test
    from models.vehicle import load_macpherson

    v = load_macpherson("citroen-ax-front")

    def corner_result(condition: str, mode: str, wheel: str, seed: int):
        rec, _ = simulate_platform_test(
            MacPhersonCorner.from_vehicle(v, condition),
            SensorOptions(seed=seed, wheel=wheel),
            PlatformTest(mode),  # type: ignore[arg-type]
        )
        return analyze_prepared(prepare(rec), v)

    joint_play = corner_result("bush_damage", "lateral", "FL", 3)
    phase = corner_result("good", "mixed", "FR", 2)
    assert joint_play.test_kind == "joint_play" and phase.test_kind == "phase"
    data = _ax_visit("VF7ZAKFZ0J0000002", [WheelEntry("FL", joint_play), WheelEntry("FR", phase)])
    pages = PdfReader(io.BytesIO(render_inspection_report(data))).pages
    text = " ".join(" ".join(p.extract_text() for p in pages).split())
    assert "Joint-play test (lateral mode): no phase-angle grade" in text
    assert "Damaged arm bushes (100% confidence)" in text
    assert "joint play suspected" in text and "Joint play (FL)" in text
    assert "Left/right criteria not applied: FL was tested in the lateral mode" in text
    # The phase test of the other wheel keeps its whole table.
    assert f"{phase.phi_min_deg:.1f} deg" in text and phase.grade_words in text


def test_report_of_unusable_data_gives_no_grade_and_says_why() -> None:
    import dataclasses

    v = load_vehicle("opel-agila-rear")
    rec, _ = simulate_standard_test(QuarterCar.from_vehicle(v, 0.3), SensorOptions(seed=4))
    flipped = dataclasses.replace(
        rec, channels={**rec.channels, "plate_displacement_m": -rec.plate_displacement_m}
    )
    bad = analyze_prepared(prepare(flipped, vehicle=v), v)
    assert bad.data_quality.status == "unusable"
    good = _result(0.3, 5, "RR")
    data = ReportData(
        workshop="Garage Nord",
        vin="W0L0XCF0814000001",
        registration=None,
        make="Opel",
        model="Agila",
        odometer_km=None,
        tested_at=datetime(2026, 12, 12, 10, 15, tzinfo=UTC),
        stand_id="TUZ-1E-0042",
        technician=None,
        code_version="9.9.9",
        wheels=[WheelEntry("RL", bad), WheelEntry("RR", good)],
    )
    text = "\n".join(
        p.extract_text() for p in PdfReader(io.BytesIO(render_inspection_report(data))).pages
    )
    flat = " ".join(text.split())
    assert "No grade" in flat
    assert "Unusable data, no grade" in flat
    assert "displacement signal is inverted" in flat

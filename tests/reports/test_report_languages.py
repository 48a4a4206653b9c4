"""The PDF report in German and Polish: the words, the decimal comma, the degree sign, and a
TrueType font embedded that carries their letters (the text read back from the PDF)."""

from __future__ import annotations

import io
from datetime import UTC, datetime
from types import SimpleNamespace

import matplotlib
import matplotlib.pyplot as plt
import pytest
from matplotlib.font_manager import FontProperties, findfont
from pypdf import PdfReader
from reportlab.pdfbase import pdfmetrics

from backend.diagnostics.phase import analyze_prepared
from backend.diagnostics.prepared import prepare
from backend.diagnostics.result import FrictionResult
from backend.diagnostics.verdict import judged
from backend.i18n import Language, Msg
from backend.reports import inspection
from backend.reports.figures import FONT_FAMILY, FONT_FILES, localise_ticks
from backend.reports.inspection import (
    PreviousVisit,
    WheelEntry,
    WorkshopInfo,
    data_quality_sentence,
    render_inspection_report,
)
from backend.reports.words import degrees, gettext, grouped, number, say, unit
from tests.reports.test_inspection_report import _ax_visit, _result, _runs, _text, _visit

# Every letter and sign docs/glossary.md ("Fonts") asks of the PDF's font.
REQUIRED = "ąćęłńóśźżĄĆĘŁŃÓŚŹŻäöüßÄÖÜΦθ°–−„“”\u00a0"


def _visit_data(**extra: object):  # type: ignore[no-untyped-def]
    """A rear axle with a sound left and a worn right damper, and an earlier visit."""
    left = _result(1.0, 1, "RL")
    right = judged(
        _result(0.12, 2, "RR").model_copy(update={"friction": FrictionResult(status="pending")})
    )
    previous = PreviousVisit(
        tested_at=datetime(2026, 6, 1, 9, 0, tzinfo=UTC),
        phi_min_deg={"RL": 61.2, "RR": 44.0},
        headline=None,
    )
    return left, right, _visit({"RL": left, "RR": right}, previous=previous, **extra)


def _comma(x: float, digits: int = 1) -> str:
    """A number as German and Polish write it, made without the code under test."""
    return f"{x:.{digits}f}".replace(".", ",")


def test_a_polish_report_has_polish_words_decimal_commas_and_degree_signs() -> None:
    left, right, data = _visit_data()
    text = _text(render_inspection_report(data, "pl"))
    assert left.phi_min_deg is not None and right.phi_min_deg is not None
    assert left.theta1_estimate is not None and left.theta1_estimate.nonlinear is not None
    for expected in (
        "Protokół badania zawieszenia",  # the title: ł and ó
        "Oś tylna",  # the axle's heading
        "Ciśnienie w oponach RL 2,2 bar; RR 2,1 bar",
        "Jakość danych",
        "Sztywność opony",
        "Tarcie w zawieszeniu",
        "w trakcie obliczania",
        "najmniejszy kąt fazowy",
        "Niedostateczny: tłumienie zbyt słabe",
        "BADANIE SYMULOWANE",
        "12 gru 2026, 11:15 (Europe/Warsaw)",  # 10:15 UTC is 11:15 in Warsaw
        "Poprzednie badanie 1 cze 2026: Φmin RL 61,2°; RR 44,0°",
        f"{_comma(left.phi_min_deg)}°",
        f"{_comma(right.phi_min_deg)}°",
        _comma(left.theta1_estimate.nonlinear, 3),
        "θ1 (model nieliniowy)",
        f"{left.tyre_rigidity_n_per_mm:.0f} N/mm",
        "123 456 km",
        "Podpis",
    ):
        assert expected in text, expected
    # No English word of the report's own is left (the analysis' verdicts come as it
    # gives them: they are the other domain's).
    for english in ("Suspension inspection", "Tyre pressures", "Previous visit", "Signature"):
        assert english not in text, english


def test_a_german_report_has_german_words_and_decimal_commas() -> None:
    left, _, data = _visit_data()
    text = _text(render_inspection_report(data, "de"))
    assert left.phi_min_deg is not None
    for expected in (
        "Fahrwerkprüfung",
        "Hinterachse",
        "Reifendruck RL 2,2 bar; RR 2,1 bar",
        "Reifensteifigkeit",
        "Fahrwerksreibung",
        "Gut (starke Dämpfung)",
        "Nicht ausreichend: Dämpfung zu gering",
        "bestanden",
        "den Stoßdämpfer",
        "12.12.2026, 11:15 (Europe/Warsaw)",
        "Vorherige Prüfung 01.06.2026: Φmin RL 61,2°; RR 44,0°",
        f"{_comma(left.phi_min_deg)}°",
        "Links-rechts-Unterschied (EGEA)",
        "Unterschrift",
    ):
        assert expected in text, expected
    assert "Tyre rigidity" not in text and "Signature" not in text


def test_the_english_report_keeps_its_words() -> None:
    """English is the source language: the report's words are the msgids themselves."""
    *_, data = _visit_data()
    default = _text(render_inspection_report(data))
    assert _text(render_inspection_report(data, "en")) == default
    for expected in (
        "Suspension inspection 2026-12-12 11:15 (Europe/Warsaw)",
        "Tyre pressures RL 2.2 bar, RR 2.1 bar",
        "Previous visit 2026-06-01: Φmin RL 61.2°, RR 44.0°",
        "Rear axle",
        "Strong (good)",
        "Left/right (EGEA)",
        "Tyre rigidity",
        "θ1 (non-linear)",
    ):
        assert expected in default, expected
    for foreign in ("Fahrwerk", "Protokół", "2,2 bar"):
        assert foreign not in default


@pytest.mark.parametrize("language", ["de", "pl"])
def test_the_longer_languages_still_fit_one_page_and_their_boxes(language: Language) -> None:
    wheels = {
        "FL": _result(1.0, 11, "FL"),
        "FR": _result(0.55, 12, "FR"),
        "RL": _result(0.2, 13, "RL"),
        "RR": _result(0.21, 14, "RR"),
    }
    pdf = render_inspection_report(_visit(wheels), language)
    assert len(PdfReader(io.BytesIO(pdf)).pages) == 1
    runs = _runs(pdf)
    left = inspection.MARGIN
    columns = [(left, left + inspection.LABEL_W)] + [
        (
            left + inspection.LABEL_W + i * inspection.WHEEL_W,
            left + inspection.LABEL_W + (i + 1) * inspection.WHEEL_W,
        )
        for i in range(2)
    ]
    # The wheel tables' rows, found by their (translated) labels in the label column.
    labels = [gettext(language, m) for m in ("Verdict", "Tyre rigidity", "Data quality")]
    rows_y = [y for _, x, y, text, _, _ in runs if text in labels and x < columns[0][1]]
    assert len(rows_y) == 2 * len(labels), labels  # both axles' tables, no label wrapped
    checked = 0
    for _, x, y, text, font, size in runs:
        width = pdfmetrics.stringWidth(text, font, size)
        assert x >= inspection.MARGIN - 0.5, text
        assert x + width <= inspection.PAGE_W - inspection.MARGIN + 0.5, text
        if not any(abs(y - ry) < 14 for ry in rows_y):
            continue
        for lo, hi in columns:
            if lo <= x < hi:  # a run starting in a table column ends inside it
                assert x + width <= hi + 0.5, (text, x + width, hi)
                checked += 1
    assert checked > 20


def _fonts(pdf: bytes) -> list[dict]:
    out = []
    for page in PdfReader(io.BytesIO(pdf)).pages:
        for ref in page["/Resources"]["/Font"].values():
            out.append(ref.get_object())
    return out


@pytest.mark.parametrize("language", ["en", "de", "pl"])
def test_the_pdf_embeds_dejavu_sans_and_no_standard_font(language: str) -> None:
    _, _, data = _visit_data()
    pdf = render_inspection_report(data, language)  # type: ignore[arg-type]
    fonts = _fonts(pdf)
    assert fonts
    for font in fonts:
        name = str(font["/BaseFont"]).split("+")[-1]
        assert font["/Subtype"] == "/TrueType", name  # not a Type1 standard-14 font
        assert name in ("DejaVuSans", "DejaVuSans-Bold"), name
        descriptor = font["/FontDescriptor"].get_object()
        assert "/FontFile2" in descriptor, name  # the TrueType program is in the PDF
        assert "/ToUnicode" in font, name  # and the text reads back as Unicode
    used = {font for *_, font, _ in _runs(pdf)}
    assert used == {"DejaVuSans", "DejaVuSans-Bold"}


def test_the_font_has_every_letter_and_sign_and_they_read_back_exactly() -> None:
    for name in (inspection.FONT, inspection.FONT_BOLD):
        glyphs = pdfmetrics.getFont(name).face.charToGlyph
        assert [ch for ch in REQUIRED if ord(ch) not in glyphs] == [], name
    shop = WorkshopInfo(
        name="Zażółć gęślą jaźń ĄĆĘŁŃÓŚŹŻ",
        address="Größe „Übung“ äöü ÄÖÜ ß\nΦ θ 35° 30–60 −0,3 „x”",
        time_zone="Europe/Berlin",
    )
    _, _, data = _visit_data(workshop=shop)
    text = _text(render_inspection_report(data, "pl"))
    assert "Zażółć gęślą jaźń ĄĆĘŁŃÓŚŹŻ" in text
    assert "Größe „Übung“ äöü ÄÖÜ ß" in text
    assert "Φ θ 35° 30–60 −0,3 „x”" in text


def test_units_take_a_no_break_space_and_the_degree_sign_none() -> None:
    # The layout keeps a number and its unit on one line; in the PDF's text the space is
    # written as a space (reportlab writes the no-break space's glyph, the same, as 0x20).
    assert unit(2.2, "bar", "pl", 1) == "2,2\u00a0bar"
    assert unit(13.94, "Hz", "de") == "13,9\u00a0Hz"
    assert unit(30.0, "%", "en", 0) == "30\u00a0%"
    assert unit(24.44, "°", "pl") == degrees(24.44, "pl") == "24,4°"
    assert unit(None, "N/mm", "de") == "–"
    assert grouped(123456, "de") == "123\u00a0456"
    assert number(-0.25, "pl", 2) == "\u22120,25"  # the true minus sign
    _, _, data = _visit_data()
    text = _text(render_inspection_report(data, "pl"))
    assert "RL 61,2°" in text and " °" not in text and "° " in text


@pytest.mark.parametrize(("language", "tick"), [("en", "0.05"), ("de", "0,05"), ("pl", "0,05")])
def test_figure_ticks_carry_the_languages_decimal_sign(language: str, tick: str) -> None:
    fig, ax = plt.subplots()
    ax.set_ylim(-0.1, 0.2)
    ax.set_yticks([-0.05, 0.0, 0.05, 0.1, 0.15])
    localise_ticks(ax.yaxis, language)  # type: ignore[arg-type]
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_yticklabels()]
    plt.close(fig)
    sign = "," if language != "en" else "."
    assert tick in labels
    assert labels == [f"\u22120{sign}05", f"0{sign}00", f"0{sign}05", f"0{sign}10", f"0{sign}15"]


def test_the_figures_use_the_font_the_pdf_embeds() -> None:
    found = findfont(FontProperties(family=FONT_FAMILY), fallback_to_default=False)
    assert found == FONT_FILES["regular"]
    assert FONT_FILES["regular"].startswith(matplotlib.get_data_path())


def test_the_analysis_words_are_printed_in_the_reports_language_where_it_gives_templates() -> None:
    lag = Msg("lag {lag_ms:.1f} ms", lag_ms=2.04)  # no catalogue entry: English words
    assert say("pl", lag) == "lag 2,0 ms" and say("en", lag) == "lag 2.0 ms"
    assert say("de", {"template": "lag {lag_ms:.1f} ms", "params": {"lag_ms": 2.04}}) == (
        "lag 2,0 ms"
    )
    assert say("pl", "stored before languages") == "stored before languages"
    assert say("pl", None) == ""
    # A data-quality check that keeps its template is worded in the report's language.
    check = SimpleNamespace(message="lag 2.0 ms", words=lag)
    old = SimpleNamespace(message="the plate moved 3.0 mm")
    dq = SimpleNamespace(status="doubtful", failed=[check, old])
    assert data_quality_sentence(dq, "pl") == "wątpliwy: lag 2,0 ms. the plate moved 3.0 mm."  # type: ignore[arg-type]
    assert data_quality_sentence(dq, "en") == "doubtful: lag 2.0 ms. the plate moved 3.0 mm."  # type: ignore[arg-type]


def test_joint_play_findings_in_polish_and_german() -> None:
    from backend.diagnostics.recording import read_recording
    from models.macpherson import MacPhersonCorner
    from models.platform import PlatformTest, simulate_platform_test
    from models.recording import to_csv
    from models.simulate import SensorOptions
    from models.vehicle import load_macpherson

    v = load_macpherson("citroen-ax-front")
    corner = MacPhersonCorner.from_vehicle(v, "bush_damage")
    # The lateral mode names the bush play (as in test_inspection_report); the mixed mode
    # with seed 3 leaves it inconclusive and recommends the lateral mode.
    rec, _ = simulate_platform_test(
        corner, SensorOptions(seed=12, wheel="FL"), PlatformTest("lateral")
    )
    named = analyze_prepared(prepare(rec), v)
    rec, _ = simulate_platform_test(corner, SensorOptions(seed=3, wheel="FL"))
    rec, _ = read_recording(to_csv(rec).encode())
    unsettled = analyze_prepared(prepare(rec), v)
    assert named.lateral is not None and named.lateral.condition == "bush_damage"
    assert unsettled.lateral is not None and unsettled.lateral.condition == "inconclusive"

    text = _text(render_inspection_report(_ax_visit([WheelEntry("FL", named)]), "pl"))
    for expected in (
        "Luz w przegubach zawieszenia (FL)",
        "Badanie luzów (tryb poprzeczny): bez oceny kąta fazowego",
        "Uszkodzone tuleje wahacza (prawdopodobieństwo",
        f"Poziom W_y {_comma(named.lateral.w_y_mean, 3)}",
    ):
        assert expected in text, expected
    text = _text(render_inspection_report(_ax_visit([WheelEntry("FL", unsettled)]), "de"))
    for expected in (
        "Gelenkspiel (FL)",
        "Nicht eindeutig: Messung des Rades im Quermodus der Plattform wiederholen",
        f"W_y-Niveau {_comma(unsettled.lateral.w_y_mean, 3)}",
    ):
        assert expected in text, expected

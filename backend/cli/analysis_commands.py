"""Diagnostics commands: analyse one wheel's recording, or the two wheels of an axle."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from backend.cli.output import (
    LangOpt,
    cli_language,
    fail,
    invalid_input,
    model_library,
    print_json,
    progress,
)

if TYPE_CHECKING:
    from backend.i18n import Language


def N_(msgid: str) -> str:  # noqa: N802 - the gettext marker `make messages` extracts
    """Mark a msgid here without importing backend.i18n (`shocklab --help` stays fast)."""
    return msgid


JsonOpt = Annotated[bool, typer.Option("--json", help="print JSON")]
VehicleOpt = Annotated[
    str | None, typer.Option("--vehicle", help="vehicle model name (default: identify one)")
]
BandOpt = Annotated[tuple[float, float], typer.Option("--band", help="search band LO HI in Hz")]
NoFrictionOpt = Annotated[
    bool, typer.Option("--no-friction", help="skip the friction separation (faster)")
]


def register(app: typer.Typer) -> None:
    """Add the diagnostics commands to the CLI."""
    app.command("analyze")(analyze)
    app.command("analyze-axle")(analyze_axle)


def _options(vehicle_name: str | None, band: tuple[float, float]):  # type: ignore[no-untyped-def]
    """The vehicle model and the band checked; a bad option exits 1."""
    from models.vehicle import VehicleModelError

    try:
        vehicle = model_library().load(vehicle_name) if vehicle_name else None
    except VehicleModelError as exc:
        fail(str(exc))
    if not (0 < band[0] < band[1] <= 30):
        fail(f"--band must be two frequencies 0 < LO < HI <= 30 Hz, got {band[0]} {band[1]}")
    return vehicle


def _read(path: Path, json_out: bool, language: Language = "en"):  # type: ignore[no-untyped-def]
    """Read and validate one file; invalid input exits 2 with the structured error."""
    from backend.diagnostics.recording import RecordingError, read_recording_file
    from backend.diagnostics.result import Notice

    try:
        rec, issues = read_recording_file(path)
    except RecordingError as exc:
        invalid_input(exc.to_dict(language), path, json_out)
    except OSError as exc:
        fail(f"{path}: {exc.strerror or exc}")
    return rec, Notice.of_issues(issues)


def _analyse(
    path: Path,
    read,
    vehicle,
    band,
    friction: bool,
    json_out: bool,
    language: Language = "en",
):  # type: ignore[no-untyped-def]
    """The whole diagnosis of a read file; a recording it cannot analyse exits 2."""
    from backend.diagnostics.pipeline import analyze_recording
    from backend.diagnostics.signals import AnalysisError

    rec, notices = read
    try:
        return analyze_recording(
            rec, vehicle, band, friction=friction, notices=notices, progress=progress
        )
    except AnalysisError as exc:
        invalid_input(exc.to_dict(language), path, json_out)


SEVERITY_LABELS = {
    "ok": N_("OK"),
    "advisory": N_("ADVISORY"),
    "retest": N_("RETEST"),
    "fail": N_("FAIL"),
}
DATA_STATUS_WORDS = {"ok": N_("ok"), "doubtful": N_("doubtful"), "unusable": N_("unusable")}


def _severity(severity: str, lang: Language) -> str:
    from backend.i18n import gettext

    return gettext(lang, SEVERITY_LABELS.get(severity, severity.upper()))


def _verdict_lines(res, lang: Language = "en") -> list[str]:  # type: ignore[no-untyped-def]
    """The wheel's verdict headline and action, as every page and report shows them."""

    v = res.verdict
    lines = [f"{res.wheel or '?'}  {_severity(v.severity, lang)}: {v.headline}"]
    if v.action:
        lines.append(f"    -> {v.action}")
    return lines


def _summary(res, lang: Language = "en") -> str:  # type: ignore[no-untyped-def]
    from backend.diagnostics.grading import grade_short
    from backend.i18n import DEFAULT_LANGUAGE, Msg, gettext

    if res.test_kind == "joint_play":
        return _joint_play_summary(res, lang)
    dq = res.data_quality
    phi = (
        gettext(lang, "Phi_min not defined")
        if res.phi_min_deg is None
        else Msg(
            "Phi_min {phi:.1f}° at {f_hz:.1f} Hz", phi=res.phi_min_deg, f_hz=res.f_at_phi_min_hz
        ).render(lang)
    )
    uncorrected = (
        ""
        if res.phi_min_uncorrected_deg is None
        else Msg(
            "uncorrected {phi:.1f}° at {f_hz:.1f} Hz; ",
            phi=res.phi_min_uncorrected_deg,
            f_hz=res.f_at_phi_min_uncorrected_hz,
        ).render(lang)
    )
    if res.egea_pass is None:
        egea = "-"
    else:
        egea = gettext(lang, "pass") if res.egea_pass else gettext(lang, "FAIL")
    grade = res.grade_words or gettext(lang, "NO GRADE (data unusable)")
    status = gettext(lang, DATA_STATUS_WORDS.get(dq.status, dq.status))
    lines = [
        *_verdict_lines(res, lang),
        "    "
        + Msg("{phi}, grade of the measured value: {grade}", phi=phi, grade=grade).render(lang),
        "    "
        + Msg(
            "{uncorrected}EGEA {egea}; EUSAMA {eusama:.0f} %; RFAmax {rfa:.0f} %; tyre rigidity "
            "{rigidity:.0f} N/mm",
            uncorrected=uncorrected,
            egea=egea,
            eusama=res.eusama_adhesion_pct,
            rfa=res.rfa_max_pct,
            rigidity=res.tyre_rigidity_n_per_mm,
        ).render(lang),
        "    "
        + Msg("data quality: {status}", status=status).render(lang)
        + "".join(f"; {c.code}" for c in dq.checks if not c.passed),
    ]
    t = res.theta1_estimate
    if t is not None and not any(w.code == "vertical_model_unavailable" for w in res.warnings):
        theta = {"model": res.model.name, "nl": _num(t.nonlinear, lang), "l": _num(t.linear, lang)}
        lines.append(
            "    "
            + (
                Msg("theta1 (model {model}, identified): non-linear {nl}, linear {l}", **theta)
                if res.model.identified
                else Msg("theta1 (model {model}): non-linear {nl}, linear {l}", **theta)
            ).render(lang)
        )
    if res.lateral:
        lines.append(_w_y_line(res.lateral, lang))
    if res.friction and res.friction.status == "done":
        fr = res.friction
        alone_grade = fr.damper_only_grade
        if lang != DEFAULT_LANGUAGE and alone_grade is not None:
            alone_grade = grade_short(alone_grade, lang)
        lines.append(
            "    "
            + Msg(
                "friction {estimate:.0f} +/- {uncertainty:.1f} N adds {adds:.1f} deg; damper "
                "alone {alone:.1f} deg ({grade})",
                estimate=fr.estimate_n,
                uncertainty=fr.uncertainty_n,
                adds=fr.phi_min_contribution_deg,
                alone=fr.damper_only_phi_min_deg,
                grade=alone_grade,
            ).render(lang)
        )
    lines += [f"    ! {w.message}" for w in res.warnings]
    if res.simulated:
        lines.append("    " + gettext(lang, "(simulated test)"))
    return "\n".join(lines)


def _w_y_line(lat, lang: Language = "en") -> str:  # type: ignore[no-untyped-def]
    from backend.i18n import Msg

    if lat.condition == "inconclusive":
        verdict = Msg(
            "; inconclusive (model {model}; recommended mode: {mode})",
            model=lat.model,
            mode=lat.recommended_mode,
        ).render(lang)
    elif lat.condition:
        verdict = Msg(
            "; most likely {condition} ({confidence:.0%}, model {model})",
            condition=lat.condition,
            confidence=lat.confidence,
            model=lat.model,
        ).render(lang)
    else:
        verdict = ""
    return "    " + Msg(
        "W_y ({mode} platform) mean {mean:.3f}, max {max:.3f} at {f_hz:.1f} Hz{verdict}",
        mode=lat.mode,
        mean=lat.w_y_mean,
        max=lat.w_y_max,
        f_hz=lat.f_at_w_y_max_hz,
        verdict=verdict,
    ).render(lang)


def _joint_play_summary(res, lang: Language = "en") -> str:  # type: ignore[no-untyped-def]
    """A lateral-mode test: the joint condition in words instead of a phase-angle grade."""
    from backend.diagnostics.lateral import condition_words, retest_words
    from backend.i18n import Msg, gettext

    lat = res.lateral
    if lat.condition is None:
        found = gettext(lang, "no vehicle model: no condition named")
    elif lat.condition == "inconclusive":
        found = Msg(
            "INCONCLUSIVE: {settle}", settle=retest_words(lat.recommended_mode, lang)
        ).render(lang)
    else:
        found = Msg(
            "{condition} ({confidence:.0%} confidence)",
            condition=condition_words(lat.condition, lang).upper(),
            confidence=lat.confidence,
        ).render(lang)
    source = gettext(lang, res.static_load_source.replace("_", " "))
    lines = [
        *_verdict_lines(res, lang),
        "    "
        + Msg("joint-play test (lateral mode): no phase-angle grade; {found}", found=found).render(
            lang
        ),
        _w_y_line(lat, lang),
        "    "
        + Msg("static load {load:.0f} N ({source})", load=res.static_load_n, source=source).render(
            lang
        ),
    ]
    lines += [f"    ! {w.message}" for w in res.warnings]
    if res.simulated:
        lines.append("    " + gettext(lang, "(simulated test)"))
    return "\n".join(lines)


# The static load's sources in words (`static_load_source` with spaces), for the catalogue.
STATIC_LOAD_SOURCES = (N_("metadata"), N_("rest period"))


def _num(x: float | None, lang: Language = "en") -> str:
    from backend.i18n import Msg, gettext

    if x is None:
        return gettext(lang, "outside the curve")
    return Msg("{x:.3f}", x=x).render(lang)


def analyze(
    file: Annotated[Path, typer.Argument(help="stand recording, .csv or .json (.gz allowed)")],
    vehicle: VehicleOpt = None,
    band: BandOpt = (4.0, 18.0),
    no_friction: NoFrictionOpt = False,
    json_out: JsonOpt = False,
    lang: LangOpt = None,
) -> None:
    """Analyse one wheel's stand recording: Phi_min, grades, adhesion, theta1, friction."""
    from backend.diagnostics.verdict import in_language
    from backend.i18n import DEFAULT_LANGUAGE

    language = cli_language(lang)
    model = _options(vehicle, band)
    res = _analyse(file, _read(file, json_out), model, band, not no_friction, json_out, language)
    if language != DEFAULT_LANGUAGE:
        res = in_language(res, language)
    if json_out:
        print_json(res.model_dump(mode="json"))
    else:
        typer.echo(_summary(res, language))


def analyze_axle(
    left: Annotated[Path, typer.Argument(help="left wheel's recording")],
    right: Annotated[Path, typer.Argument(help="right wheel's recording")],
    vehicle: VehicleOpt = None,
    band: BandOpt = (4.0, 18.0),
    no_friction: NoFrictionOpt = False,
    json_out: JsonOpt = False,
    lang: LangOpt = None,
) -> None:
    """Analyse both wheels of an axle: the EGEA left/right criteria and the axle verdict."""
    from backend.diagnostics.axle import axle_criteria, skipped_note
    from backend.diagnostics.verdict import axle_of_pair, axle_verdict, in_language
    from backend.i18n import DEFAULT_LANGUAGE, Msg

    language = cli_language(lang)
    model = _options(vehicle, band)
    lread, rread = _read(left, json_out, language), _read(right, json_out, language)
    try:  # before the slow analyses: two files of one wheel are a mistake, not an axle
        axle = axle_of_pair(lread[0].meta.wheel, rread[0].meta.wheel)
    except ValueError as exc:
        invalid_input({"code": "not_an_axle", "message": str(exc)}, right, json_out)
    lres = _analyse(left, lread, model, band, not no_friction, json_out, language)
    rres = _analyse(right, rread, model, band, not no_friction, json_out, language)
    if language != DEFAULT_LANGUAGE:
        lres, rres = in_language(lres, language), in_language(rres, language)
    crit = axle_criteria(lres, rres)
    note = skipped_note(lres, rres, language)
    verdict = axle_verdict(axle, lres, rres, crit, language)
    if json_out:
        print_json(
            {
                "left": lres.model_dump(mode="json"),
                "right": rres.model_dump(mode="json"),
                "relative": None if crit is None else crit.as_relative(),
                **({"relative_note": note} if note else {}),
                "verdict": verdict.model_dump(mode="json"),
            }
        )
        return
    typer.echo(_summary(lres, language))
    typer.echo(_summary(rres, language))
    if crit is None:
        typer.echo(Msg("Left/right: {note}", note=note).render(language))
    else:
        numbers = {"phi": crit.phi_min_pct, "rfa": crit.rfa_max_pct, "rigidity": crit.rigidity_pct}
        typer.echo(
            (
                Msg(
                    "Left/right (EGEA): Phi_min differs {phi:.0f} % (limit 30), RFAmax {rfa:.0f} "
                    "% (30), rigidity {rigidity:.0f} % (35): within the limits",
                    **numbers,
                )
                if crit.passed
                else Msg(
                    "Left/right (EGEA): Phi_min differs {phi:.0f} % (limit 30), RFAmax {rfa:.0f} "
                    "% (30), rigidity {rigidity:.0f} % (35): BEYOND the limits",
                    **numbers,
                )
            ).render(language)
        )
    typer.echo(f"{_severity(verdict.severity, language)}: {verdict.headline}")
    for i, action in enumerate(verdict.actions, 1):
        typer.echo(f"  {i}. {action}")

"""Words for people in English, German and Polish; the codes the same in every language.

What the analysis says is kept as a template (the catalogue's msgid) and its parameters, so
a stored result is worded again in the reader's language. These tests check the mechanism
on real analyses, the CLI's --lang, and that no message for people is written as a bare
string in the code (it would escape the catalogue and stay English).
"""

from __future__ import annotations

import ast
import json
import re
from pathlib import Path
from typing import Any

import pytest
from typer.testing import CliRunner

from backend.cli.main import app
from backend.diagnostics.errors import CodedError
from backend.diagnostics.grading import GRADE_WORDS
from backend.diagnostics.pipeline import analyze_recording
from backend.diagnostics.recording import RecordingError, read_recording
from backend.diagnostics.result import AnalysisResult, DataCheck, Notice
from backend.diagnostics.verdict import axle_verdict, in_language, judged
from backend.i18n import Msg, gettext
from backend.services.views import grading_scheme
from tests.service.recordings import recording_csv

ROOT = Path(__file__).resolve().parents[1]
WORN = 0.12  # Agila damper multiplier: Phi_min below 30 deg (a fail)


@pytest.fixture(scope="module")
def worn() -> AnalysisResult:
    rec, issues = read_recording(recording_csv(scale=WORN, wheel="RL"))
    return analyze_recording(rec, None, friction=False, notices=Notice.of_issues(issues))


@pytest.fixture(scope="module")
def sound() -> AnalysisResult:
    rec, issues = read_recording(recording_csv(scale=1.0, wheel="RR", seed=2))
    return analyze_recording(rec, None, friction=False, notices=Notice.of_issues(issues))


def _codes(r: AnalysisResult) -> Any:
    """Everything of a result that is for programs: codes, states and numbers."""
    return (
        [w.code for w in r.warnings],
        # A worded limit is words for people: its template is the same, its text is not.
        [
            (c.code, c.passed, c.value, c.limit if c.limit_template is None else c.limit_template)
            for c in r.data_quality.checks
        ],
        r.data_quality.status,
        r.grade,
        None if r.verdict is None else (r.verdict.code, r.verdict.severity),
        r.phi_min_deg,
    )


def _with_a_warning(r: AnalysisResult) -> AnalysisResult:
    """The result with the stand's self-test notice the service adds to an upload."""
    notice = Notice(
        code="stand_selftest_recommended",
        message=Msg(
            "stand {stand}'s last self-test is {age_days} days old: run it again "
            "(recommended at least every {max_days} days)",
            stand="stand-1",
            age_days=45,
            max_days=30,
        ),
    )
    return judged(r.model_copy(update={"warnings": [*r.warnings, notice]}))


@pytest.mark.parametrize(
    ("language", "headline", "check"),
    [
        ("de", "Stoßdämpfer verschlissen: Φmin {phi}° (nicht ausreichend unter 30°)", "Platte"),
        ("pl", "Amortyzator zużyty: Φmin {phi}° (niedostateczny poniżej 30°)", "płyt"),
    ],
)
def test_a_stored_result_is_worded_again_in_german_and_polish_with_its_codes(
    worn: AnalysisResult, language: str, headline: str, check: str
) -> None:
    r = _with_a_warning(worn)
    stored = AnalysisResult.model_validate_json(r.model_dump_json())  # through the database
    english = in_language(stored, "en")
    other = in_language(stored, language)  # type: ignore[arg-type]
    assert _codes(other) == _codes(english)
    assert english.verdict is not None and other.verdict is not None
    assert english.verdict.headline.startswith("Damper worn: Φmin")
    phi = f"{worn.phi_min_deg:.1f}".replace(".", ",")  # the decimal comma of de and pl
    assert other.verdict.headline == headline.format(phi=phi)
    assert other.grade_words == gettext(language, GRADE_WORDS["fail"])  # type: ignore[arg-type]
    for ours, theirs in zip(other.data_quality.checks, english.data_quality.checks, strict=True):
        assert ours.message != theirs.message and ours.template == theirs.template
    assert any(check in c.message for c in other.data_quality.checks)
    (warning,) = (w for w in other.warnings if w.code == "stand_selftest_recommended")
    assert "45" in warning.message and warning.message != r.warnings[-1].message
    # English is what the analysis said, word for word.
    assert [w.message for w in english.warnings] == [w.message for w in r.warnings]
    assert english.verdict == r.verdict


def test_a_result_stored_before_languages_keeps_its_english_words(worn: AnalysisResult) -> None:
    doc = json.loads(worn.model_dump_json())
    for check in doc["data_quality"]["checks"]:
        del check["template"], check["params"]
    doc["warnings"] = [{"code": "low_sample_rate", "message": "an old English warning"}]
    old = AnalysisResult.model_validate(doc)
    german = in_language(old, "de")
    assert [c.message for c in german.data_quality.checks] == [
        c.message for c in worn.data_quality.checks
    ]
    assert german.warnings[0].message == "an old English warning"
    assert german.verdict is not None and german.verdict.headline.startswith("Stoßdämpfer")


def test_axle_verdicts_and_grades_read_in_each_language_with_the_same_codes(
    worn: AnalysisResult, sound: AnalysisResult
) -> None:
    en = axle_verdict("rear", worn, sound, None, "en")
    de = axle_verdict("rear", worn, sound, None, "de")
    pl = axle_verdict("rear", worn, sound, None, "pl")
    assert (de.code, de.severity) == (pl.code, pl.severity) == (en.code, en.severity)
    assert en.headline.startswith("Rear axle fails: damper worn (RL ")
    assert de.headline.startswith("Hinterachse – nicht ausreichend: Stoßdämpfer verschlissen")
    assert pl.headline.startswith("Oś tylna – nie spełnia wymagań: amortyzator zużyty")
    assert "beide Stoßdämpfer der Hinterachse erneuern" in de.actions[0]
    assert "wymień oba tylne amortyzatory" in pl.actions[0]
    words = {g.grade: g.words for g in grading_scheme("pl").grades}
    assert words == {
        "fail": "Niedostateczny: tłumienie zbyt słabe",
        "acceptable": "Dostateczny",
        "strong": "Dobry (silne tłumienie)",
        "very_good": "Bardzo dobry",
    }


def test_nested_messages_and_numbers_render_in_the_language() -> None:
    inner = Msg("the damper alone {deg:.1f}°", deg=24.44)
    outer = Msg("Damper weak: {which}, below the EGEA {threshold:.0f}°", which=inner, threshold=35)
    assert outer.render("en") == "Damper weak: the damper alone 24.4°, below the EGEA 35°"
    assert (
        outer.render("de")
        == "Stoßdämpfer nachlassend: der Stoßdämpfer allein 24,4°, unter den 35° der EGEA"
    )
    # Stored as JSON and read back, it says the same.
    check = DataCheck(code="x", passed=True, value=None, limit=None, message=outer)  # type: ignore[arg-type]
    again = DataCheck.model_validate_json(check.model_dump_json())
    assert again.in_language("pl").message == outer.render("pl")
    assert again.message == outer.render("en")


def test_domain_errors_keep_their_code_and_word_their_message_in_the_language() -> None:
    with pytest.raises(RecordingError) as caught:
        read_recording(b"")
    err = caught.value
    assert err.to_dict("en")["message"] == "the file is empty"
    assert err.to_dict("pl") == {**err.to_dict("en"), "message": "plik jest pusty"}
    plain = CodedError("some_code", "not a msgid")
    assert plain.to_dict("de")["message"] == "not a msgid"  # no translation: the English


# The CLI, in process (no interpreter start-up per run).


@pytest.fixture(scope="module")
def recording_file(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("lang") / "rl.csv"
    path.write_bytes(recording_csv(scale=WORN, wheel="RL"))
    return path


def _cli(*args: str, env: dict[str, str] | None = None) -> str:
    result = CliRunner().invoke(app, list(args), env=env)
    assert result.exit_code == 0, result.output
    return result.stdout


def test_the_cli_prints_german_with_lang_de_and_the_same_codes_in_json(
    recording_file: Path,
) -> None:
    german = _cli("analyze", str(recording_file), "--no-friction", "--lang", "de")
    assert "Stoßdämpfer verschlissen: Φmin " in german
    assert "Bewertung des Messwerts: Nicht ausreichend: Dämpfung zu gering" in german
    assert "Datenqualität: in Ordnung" in german
    assert re.search("Φmin \\d+,\\d° bei \\d+,\\d\u00a0Hz", german)  # a no-break space
    assert "Damper" not in german and "grade of the measured value" not in german
    en = json.loads(_cli("analyze", str(recording_file), "--no-friction", "--json"))
    pl = json.loads(_cli("analyze", str(recording_file), "--no-friction", "--json", "--lang", "pl"))
    assert pl["verdict"]["code"] == en["verdict"]["code"] == "damper_worn"
    assert [c["code"] for c in pl["data_quality"]["checks"]] == [
        c["code"] for c in en["data_quality"]["checks"]
    ]
    assert pl["verdict"]["headline"].startswith("Amortyzator zużyty")
    assert en["verdict"]["headline"].startswith("Damper worn")


def test_the_cli_language_defaults_to_the_environment_and_refuses_an_unknown_one(
    recording_file: Path,
) -> None:
    unset = {"LC_ALL": "", "LC_MESSAGES": ""}
    polish = _cli(
        "analyze", str(recording_file), "--no-friction", env={**unset, "LANG": "pl_PL.UTF-8"}
    )
    assert "jakość danych: w porządku" in polish
    english = _cli(
        "analyze", str(recording_file), "--no-friction", env={"LC_ALL": "C", "LANG": "de_DE"}
    )
    assert "data quality: ok" in english  # LC_ALL decides first, and C is no language of ours
    refused = CliRunner().invoke(app, ["analyze", str(recording_file), "--lang", "fr"])
    assert refused.exit_code == 1 and "--lang must be one of en, de, pl" in refused.output


# No words for people outside the catalogue.

# Call -> index of its message argument (or the keyword `message`).
MESSAGE_ARGUMENT = {
    "Notice": None,
    "DataCheck": None,
    "ApiError": 2,
    "_unauthorized": 1,
    "CodedError": 1,
    "RecordingError": 1,
    "RecordingIssue": 1,
    "AnalysisError": 1,
    "UploadError": 1,
    "SettingsError": 1,
    "ConflictError": 1,
    "ServiceBusyError": 0,
    "sample_error": 4,
    "_meta_error": 3,
    "Region": 8,  # a discrepancy residual's sentence (discrepancy/where.py)
}
FINDING_ARGUMENT = {"ok": 3, "fail": 3}  # Finding.ok / Finding.fail (quality/findings.py)
WORDED_KEYWORDS = {"message", "warning"}  # Notice(message=...), FrictionResult(warning=...)
WORDED_CALLS = (
    "Notice",
    "DataCheck",
    "FrictionResult",
    "Finding",
    "WhereItem",
    "DiscrepancyResult",
)


def _bare(node: ast.expr | None) -> bool:
    return isinstance(node, ast.JoinedStr) or (
        isinstance(node, ast.Constant) and isinstance(node.value, str) and bool(node.value)
    )


def _callee(call: ast.Call) -> tuple[str | None, str | None]:
    f = call.func
    if isinstance(f, ast.Name):
        return f.id, None
    if isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name):
        return f.value.id, f.attr
    return None, None


def _bare_messages(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    found = []
    for node in ast.walk(tree):
        if not isinstance(node, ast.Call):
            continue
        name, attr = _callee(node)
        args: list[ast.expr | None] = []
        if attr is None and name in MESSAGE_ARGUMENT:
            i = MESSAGE_ARGUMENT[name]
            args.append(node.args[i] if i is not None and len(node.args) > i else None)
        if name == "Finding" and attr in FINDING_ARGUMENT and len(node.args) > 3:
            args.append(node.args[FINDING_ARGUMENT[attr]])
        if attr is None and name in WORDED_CALLS:
            args += [k.value for k in node.keywords if k.arg in WORDED_KEYWORDS]
        found += [f"{path}:{node.lineno}" for a in args if _bare(a)]
    return found


def test_no_message_for_people_is_a_bare_string_outside_the_catalogue() -> None:
    """Notices, data-quality findings, API and domain errors word their message with a Msg
    (its template is extracted into the catalogue), never with a literal or an f-string.

    The PDF report (backend/reports, its own domain) is checked by its own tests.
    """
    sources = [p for p in (ROOT / "backend").rglob("*.py") if "reports" not in p.parts]
    bare = [hit for p in sorted(sources) for hit in _bare_messages(p)]
    assert not bare, f"messages outside the catalogue (wrap them in Msg): {bare}"


def test_the_static_check_finds_a_bare_message(tmp_path: Path) -> None:
    sample = tmp_path / "sample.py"
    sample.write_text(
        "Notice(code='x', message=f'lag {lag} ms')\n"
        "raise ApiError(404, 'gone', 'not here')\n"
        "Finding.fail('c', 1.0, 2.0, 'plain words')\n"
        "Notice(code='y', message=Msg('fine'))\n"
        "WhereItem(feature='phi', message=f'{label} is higher')\n"
        "Region('phi', 3.0, 4.0, 1.0, 'deg', 12.0, 40.0, 41.0, 'Phi is higher')\n"
        "raise ApiError(404, 'gone', Msg('not here'))\n"
    )
    assert len(_bare_messages(sample)) == 5


def test_joint_play_words_read_in_each_language(worn: AnalysisResult) -> None:
    from backend.diagnostics.lateral import condition_msg
    from backend.diagnostics.result import PHASE_FIELDS, LateralCurve, LateralResult

    warning = Msg(
        "joint play suspected ({probability:.0%}): W_y departs from the sound corner beyond "
        "this measurement's scatter and the car's ordinary variation ({sigma:.1f} sigma); "
        "most likely {where}",
        probability=0.97,
        sigma=4.25,
        where=condition_msg("ball_joint_backlash"),
    )
    lateral = LateralResult(
        mode="lateral",
        band_hz=(6.0, 18.0),
        f_z0_n=3000.0,
        vertical_amplitude_m=0.0,
        lateral_amplitude_m=0.003,
        w_y_curve=LateralCurve(f_hz=[10.0], w_y=[0.2]),
        w_y_mean=0.2,
        w_y_max=0.2,
        f_at_w_y_max_hz=10.0,
        model="citroen-ax-front",
        condition="ball_joint_backlash",
        confidence=0.93,
        departure_from_good_sigma=4.25,
        warning=warning,  # type: ignore[arg-type]
    )
    notice = Notice(code="joint_play_suspected", message=warning)  # type: ignore[arg-type]
    r = AnalysisResult.model_validate(
        {
            **json.loads(worn.model_dump_json()),
            **dict.fromkeys(PHASE_FIELDS),
            "test_kind": "joint_play",
            "lateral": lateral.model_dump(),
            "warnings": [notice.model_dump()],
        }
    )
    en, de, pl = (in_language(r, lang) for lang in ("en", "de", "pl"))  # type: ignore[arg-type]
    assert en.verdict is not None and de.verdict is not None and pl.verdict is not None
    assert en.verdict.code == de.verdict.code == pl.verdict.code == "joint_play_suspected"
    assert en.verdict.headline == "Joint play suspected: play at the ball joint (93%)"
    assert de.verdict.headline == "Verdacht auf Gelenkspiel: Spiel am Führungsgelenk (93%)"
    assert pl.verdict.headline == "Podejrzenie luzu: luz na sworzniu wahacza (93%)"
    assert de.verdict.action == "Führungsgelenk an RL auf Spiel prüfen und bei Bestätigung erneuern"
    assert de.lateral is not None and de.lateral.warning is not None
    assert de.lateral.warning.startswith("Verdacht auf Gelenkspiel (97%)")
    assert "4,2 Sigma" in de.lateral.warning and "Spiel am Führungsgelenk" in de.lateral.warning
    assert pl.warnings[0].message.endswith("najbardziej prawdopodobne: luz na sworzniu wahacza")
    assert en.lateral is not None and en.lateral.warning == str(warning)


# The model-discrepancy result's words.


def test_discrepancy_sentences_keep_their_english_and_read_in_german_and_polish() -> None:
    from backend.diagnostics.discrepancy.engine import Wording, verdict
    from backend.diagnostics.discrepancy.where import _words

    delay = Msg(
        "the force channel lags the displacement by {delay:.2f} ms (+/- {sigma:.2g} ms) ({effect})",
        delay=1.234,
        sigma=0.05,
        effect="channel_delay",
    )
    kind, said = verdict(0.4567, False, Wording(missing=["sliding_friction"], sensor=[delay]))
    assert kind == "partly_explained"
    # The English sentence exactly as the f-strings wrote it before languages.
    assert said.render("en") == (
        "a sensor problem, not the car: the force channel lags the displacement by 1.23 ms "
        "(+/- 0.05 ms) (channel_delay) - run the stand self-test and test again; missing: "
        "sliding_friction; a gap of 0.46 remains that no candidate explains"
    )
    assert said.render("de") == (
        "ein Sensorproblem, nicht das Fahrzeug: der Kraftkanal läuft dem Weg um 1,23\u00a0ms "
        "(±\u00a00,05\u00a0ms) nach (channel_delay) – Selbsttest des Prüfstands ausführen und "
        "erneut prüfen; fehlt: sliding_friction; es bleibt eine Abweichung von 0,46, die kein "
        "Kandidat erklärt"
    )
    assert said.render("pl").startswith("problem z czujnikiem, nie z pojazdem: kanał siły ")
    phi = _words("phi", 2.25, 6.0, 8.0, 40.0, 42.25)
    assert phi.render("en") == "Phi is 2.2 deg higher in the model at 6-8 Hz"
    assert phi.render("de") == "Φ: im Modell bei 6–8\u00a0Hz um 2,2° höher"
    contact = _words("contact_loss", 5.0, 3.0, 4.0, 0.25, 0.3)
    assert contact.render("en") == (
        "the tyre leaves the plate for 25% of each cycle at 3-4 Hz in the measurement, for "
        "30% in the model"
    )
    assert contact.render("pl").startswith("opona traci kontakt z płytą przy 3–4\u00a0Hz")


def test_a_stored_discrepancy_result_is_worded_again_with_the_same_codes() -> None:
    from backend.diagnostics.discrepancy.engine import where_items
    from backend.diagnostics.discrepancy.lateral import PLAY_AT, PLAY_AT_EITHER
    from backend.diagnostics.discrepancy.result import DiscrepancyResult
    from backend.diagnostics.discrepancy.where import Region, _words

    region = Region("w_y", 6.0, 8.0, -12.5, "%", 14.0, 0.2, 0.175, _words("w_y", -12.5, 6, 8, 0, 0))
    play = Msg(
        "{play} ({effect}; {also} fits about as well: W_y cannot tell them apart, check both)",
        play=Msg(PLAY_AT["ball_joint"]),
        also=Msg(PLAY_AT_EITHER[("bush", "top_mount")]),
        effect="joint_backlash",
    )
    message = Msg("{what}; with it the model matches to the noise level", what=[play])
    built = DiscrepancyResult.model_validate(
        {
            "vehicle": "citroen-ax-front",
            "recordings": ["a.csv"],
            "workflow": "lateral",
            "base": {"model": "macpherson", "effects": [], "condition": "good"},
            "where": where_items([region]),
            "gap_definition": "RMS",
            "gap_before": 3.0,
            "steps": [],
            "named_effects": ["joint_backlash"],
            "removed_effects": [],
            "gap_after": 0.9,
            "gap_reduction_pct": 70.0,
            "variance_before": 9.0,
            "variance_after": 1.0,
            "verdict": "explained",
            "message": message,
            "stop_reason": "noise_level",
            "last_trials": [],
            "where_after": [],
            "features": [],
            "contributions": [],
            "parameters": {},
            "damper_scales": {},
            "damper_scale_uncertainty": [],
            "theta1": {},
            "curves": {},
            "scalars": {},
            "criterion": {"margin": 10.0, "definition": "BIC"},
            "saved_model_reason": "nothing was added to the base model",
            "evaluations": 1,
            "elapsed_s": 1.0,
        }
    )
    stored = json.loads(built.model_dump_json())  # as the run's row keeps it
    res = DiscrepancyResult.model_validate(stored)
    assert res.message == (
        "play at the ball joint (joint_backlash; play at the arm bushes or the strut top mount "
        "fits about as well: W_y cannot tell them apart, check both); with it the model "
        "matches to the noise level"
    )
    assert res.where[0].message == "the lateral index W_y is 12.5 % lower in the model at 6-8 Hz"
    de, pl = res.in_language("de"), res.in_language("pl")  # type: ignore[arg-type]
    assert de.message.startswith("Spiel am Führungsgelenk (joint_backlash; Spiel an den ")
    assert pl.where[0].message == (
        "wskaźnik poprzeczny W_y: wartość w modelu przy 6–8\u00a0Hz niższa o 12,5\u00a0%"
    )
    assert de.saved_model_reason == "dem Basismodell wurde nichts hinzugefügt"
    assert (de.verdict, de.where[0].feature, de.where[0].difference) == (
        res.verdict,
        res.where[0].feature,
        res.where[0].difference,
    )
    assert res.in_language("en") == res  # type: ignore[arg-type]


def test_the_discrepancy_cli_speaks_polish_with_lang_pl_and_keeps_the_codes(
    tmp_path: Path,
) -> None:
    path = tmp_path / "astra.csv"
    path.write_bytes(recording_csv(vehicle="opel-astra-van-rear", scale=0.3, seed=31))
    run = ("discrepancy", str(path), "--vehicle", "opel-astra-van-rear")
    run += ("--without", "sliding_friction")
    polish = _cli(*run, "--lang", "pl")
    english = _cli(*run)
    assert "named sliding_friction" in english and "gap before " in english
    assert "wskazano sliding_friction" in polish and "rozbieżność przed " in polish
    assert "brakuje: sliding_friction" in polish and "missing:" not in polish
    assert "gdzie: " in polish and "where: " not in polish
    pl = json.loads(_cli(*run, "--json", "--lang", "pl"))
    en = json.loads(_cli(*run, "--json"))
    assert pl["named_effects"] == en["named_effects"] == ["sliding_friction"]
    assert pl["verdict"] == en["verdict"] and pl["message_template"] == en["message_template"]
    assert [w["feature"] for w in pl["where"]] == [w["feature"] for w in en["where"]]
    assert pl["message"].startswith("brakuje: sliding_friction")


def test_a_worded_limit_of_a_data_quality_check_reads_in_each_language(
    worn: AnalysisResult,
) -> None:
    from backend.diagnostics.quality.plausibility import CONTACT_LOSS_FRACTION

    pct = f"{CONTACT_LOSS_FRACTION:.0%}"
    checks = {c.code: c for c in worn.data_quality.checks}
    contact = checks["contact"]
    # The English limit is what the f-string wrote; its template is kept to word it again.
    assert contact.limit == f"{pct} of a cycle"
    assert contact.limit_template == "{fraction:.0%} of a cycle"
    stored = AnalysisResult.model_validate_json(worn.model_dump_json())
    de, pl = in_language(stored, "de"), in_language(stored, "pl")
    de_checks = {c.code: c for c in de.data_quality.checks}
    pl_checks = {c.code: c for c in pl.data_quality.checks}
    assert de_checks["contact"].limit == f"{pct} eines Zyklus"
    assert pl_checks["contact"].limit == f"{pct} cyklu"
    assert de_checks["phase_plausible"].limit == "0 bis 180° (±\u00a03°)"
    assert checks["phase_plausible"].limit == "0 to 180 deg (+/- 3 deg)"
    numeric = [c for c in worn.data_quality.checks if isinstance(c.limit, float)]
    assert numeric and all(de_checks[c.code].limit == c.limit for c in numeric)
    assert in_language(stored, "en").data_quality == stored.data_quality

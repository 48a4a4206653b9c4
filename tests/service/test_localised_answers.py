"""The service's words in the reader's language: results, verdicts, grades and errors.

The codes of every answer are the English answer's; only the words for people change.
No job worker runs here, so a result's friction stays pending and each language reads
the same stored result.
"""

from __future__ import annotations

import re
from typing import Any

import httpx
import pytest

from tests.service.conftest import Tenant, random_vin
from tests.service.recordings import recording_csv

WORN = 0.12  # Agila damper multiplier: Phi_min below 30 deg, a fail whatever friction says


@pytest.fixture(scope="module")
def settings_overrides() -> dict[str, Any]:
    return {"worker_threads": 0}


def _in(language: str, tenant: Tenant) -> dict[str, str]:
    return {**tenant.technician, "Accept-Language": language}


def _codes(result: dict[str, Any]) -> Any:
    return (
        [w["code"] for w in result["warnings"]],
        [(c["code"], c["passed"], c["value"]) for c in result["data_quality"]["checks"]],
        result["data_quality"]["status"],
        result["grade"],
        result["verdict"]["code"],
        result["verdict"]["severity"],
        result["phi_min_deg"],
    )


@pytest.fixture(scope="module")
def session_id(client: httpx.Client, tenant: Tenant) -> int:
    vin = random_vin()
    first = client.post(
        "/api/v1/measurements",
        files={"file": ("rl.csv", recording_csv(scale=WORN, wheel="RL"), "text/csv")},
        data={"vin": vin},
        headers=tenant.technician,
    )
    assert first.status_code == 201, first.text
    sid: int = first.json()["test_session_id"]
    second = client.post(
        "/api/v1/measurements",
        files={"file": ("rr.csv", recording_csv(wheel="RR", seed=2), "text/csv")},
        data={"vin": vin, "test_session_id": str(sid)},
        headers=_in("de", tenant),  # the upload's own answer in German
    )
    assert second.status_code == 201, second.text
    assert second.headers["content-language"] == "de"
    assert second.json()["result"]["verdict"]["headline"].startswith("Φmin ")
    assert "Reibung wird noch berechnet" in second.json()["result"]["verdict"]["headline"]
    return sid


def test_a_result_reads_in_german_and_polish_with_the_english_codes(
    client: httpx.Client, tenant: Tenant, session_id: int
) -> None:
    views = {
        lang: client.get(f"/api/v1/test-sessions/{session_id}", headers=_in(lang, tenant))
        for lang in ("en", "de", "pl")
    }
    assert {lang: v.headers["content-language"] for lang, v in views.items()} == {
        "en": "en",
        "de": "de",
        "pl": "pl",
    }
    by_wheel = {
        lang: {m["wheel"]: m["result"] for m in v.json()["measurements"]}
        for lang, v in views.items()
    }
    english = by_wheel["en"]["RL"]
    assert english["verdict"]["headline"].startswith("Damper worn: Φmin ")
    # The stand of the recording has no self-test: the upload says so, in every language.
    assert "stand_selftest_recommended" in [w["code"] for w in english["warnings"]]
    expected = {
        "de": ("Stoßdämpfer verschlissen: Φmin ", "Selbsttest", "Platte"),
        "pl": ("Amortyzator zużyty: Φmin ", "autotest", "płyt"),
    }
    for lang, (headline, warning_word, check_word) in expected.items():
        for wheel in ("RL", "RR"):
            assert _codes(by_wheel[lang][wheel]) == _codes(by_wheel["en"][wheel]), (lang, wheel)
        result = by_wheel[lang]["RL"]
        assert result["verdict"]["headline"].startswith(headline)
        assert re.search(r"Φmin \d+,\d°", result["verdict"]["headline"])  # decimal comma
        assert result["verdict"]["action"] != english["verdict"]["action"]
        for ours, theirs in zip(result["warnings"], english["warnings"], strict=True):
            assert ours["message"] != theirs["message"] and ours["template"] == theirs["template"]
        assert any(warning_word in w["message"] for w in result["warnings"])
        checks = result["data_quality"]["checks"]
        for ours, theirs in zip(checks, english["data_quality"]["checks"], strict=True):
            assert ours["message"] != theirs["message"] and ours["params"] == theirs["params"]
        assert any(check_word in c["message"] for c in checks)
        assert result["grade_words"] != english["grade_words"]
    axle = {lang: v.json()["axle_verdicts"][0] for lang, v in views.items()}
    assert axle["de"]["code"] == axle["pl"]["code"] == axle["en"]["code"] == "damper_worn"
    assert axle["de"]["headline"].startswith("Hinterachse")
    assert axle["pl"]["headline"].startswith("Oś tylna")
    vehicle = {lang: v.json()["vehicle_verdict"] for lang, v in views.items()}
    assert vehicle["pl"]["code"] == vehicle["en"]["code"]
    assert vehicle["pl"]["actions"][0].startswith("wymień oba tylne amortyzatory")


def test_a_measurement_and_the_vehicle_history_read_in_the_users_language(
    client: httpx.Client, tenant: Tenant, session_id: int
) -> None:
    view = client.get(f"/api/v1/test-sessions/{session_id}", headers=tenant.technician).json()
    measurement_id = view["latest_per_wheel"]["RL"]
    mine = client.patch("/api/v1/account", json={"language": "pl"}, headers=tenant.technician)
    assert mine.status_code == 200
    try:
        detail = client.get(f"/api/v1/measurements/{measurement_id}", headers=tenant.technician)
        assert detail.headers["content-language"] == "pl"
        assert detail.json()["result"]["verdict"]["headline"].startswith("Amortyzator zużyty")
        history = client.get(f"/api/v1/vehicles/{view['vehicle_id']}", headers=tenant.technician)
        points = history.json()["history"]
        assert {p["verdict_code"] for p in points} >= {"damper_worn"}
        worn = next(p for p in points if p["verdict_code"] == "damper_worn")
        assert worn["verdict_headline"].startswith("Amortyzator zużyty")
    finally:
        client.patch("/api/v1/account", json={"language": None}, headers=tenant.technician)


def test_the_grading_words_are_in_the_requests_language(client: httpx.Client) -> None:
    answers = {
        lang: client.get("/api/v1/grading", headers={"Accept-Language": lang}).json()
        for lang in ("en", "de", "pl")
    }
    words = {lang: {g["grade"]: g["words"] for g in a["grades"]} for lang, a in answers.items()}
    assert words["en"]["very_good"] == "Very good"
    assert words["de"] == {
        "fail": "Nicht ausreichend: Dämpfung zu gering",
        "acceptable": "Ausreichend",
        "strong": "Gut (starke Dämpfung)",
        "very_good": "Sehr gut",
    }
    assert words["pl"]["very_good"] == "Bardzo dobry"
    assert [g["from_deg"] for g in answers["pl"]["grades"]] == [
        g["from_deg"] for g in answers["en"]["grades"]
    ]


def test_errors_are_worded_in_polish_with_the_same_codes(
    client: httpx.Client, tenant: Tenant
) -> None:
    def both(method: str, url: str, **kw: Any) -> tuple[dict[str, Any], dict[str, Any]]:
        headers = kw.pop("headers", tenant.technician)
        en = client.request(method, url, headers={**headers, "Accept-Language": "en"}, **kw)
        pl = client.request(method, url, headers={**headers, "Accept-Language": "pl"}, **kw)
        assert en.status_code == pl.status_code and pl.headers["content-language"] == "pl"
        return en.json()["error"], pl.json()["error"]

    # A domain error (not found), an ApiError (role), a request's validation error, a
    # recording the reader refuses, and no credentials at all.
    en, pl = both("GET", "/api/v1/measurements/999999")
    assert en == {"code": "not_found", "message": "measurement 999999 not found"}
    assert pl == {"code": "not_found", "message": "pomiar 999999: nie znaleziono"}
    en, pl = both("PATCH", "/api/v1/workshop", json={"language": "de"})
    assert en["code"] == pl["code"] == "admin_required"
    assert pl["message"] == "wymagana jest rola administratora"
    en, pl = both(
        "POST",
        "/api/v1/measurements",
        files={"file": ("x.csv", b"1,2,3\n", "text/csv")},
        data={"vin": "TOO-SHORT"},
    )
    assert en["code"] == pl["code"] == "validation_error"
    assert [d["type"] for d in en["details"]] == [d["type"] for d in pl["details"]]
    assert "String should have at least 17 characters" in en["message"]
    assert "Tekst musi mieć co najmniej 17 znaków" in pl["message"]
    en, pl = both(
        "POST",
        "/api/v1/measurements",
        files={"file": ("x.csv", b"", "text/csv")},
        data={"vin": random_vin()},
    )
    assert en["code"] == pl["code"] == "invalid_recording"
    assert (en["message"], pl["message"]) == ("the file is empty", "plik jest pusty")
    # The reader's own error inside it is worded in the same language, its code the same.
    assert en["detail"]["code"] == pl["detail"]["code"] == "empty_file"
    assert (en["detail"]["message"], pl["detail"]["message"]) == (
        "the file is empty",
        "plik jest pusty",
    )
    en, pl = both("GET", "/api/v1/vehicles", headers={})
    assert en["code"] == pl["code"] == "not_authenticated"
    assert pl["message"] == "wymagany jest token Bearer lub X-API-Key"

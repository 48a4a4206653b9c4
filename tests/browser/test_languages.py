"""The dashboard in German and Polish (issue 17) in a real browser against a real `shocklab serve`.

The language is switched as a person does it: the workshop's default on the workshop settings
page (admin), the user's own choice on the account page, and the picker on the sign-in page.
A session page then shows the dashboard's own words from its catalogue in that language, the
API's words (verdict headlines) exactly as the API sends them for that language, numbers with
the language's decimal mark, `<html lang>`, and every API answer's Content-Language.

The layout holds with the longest language (German, and Polish too) on the desktop (1280x800)
and the tablet (768x1024): nothing widens the page, and no header, navigation link, label or
button clips its words.

Each test leaves screenshots in test-artifacts/screenshots/.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from typing import Any

import pytest
from playwright.sync_api import expect
from pypdf import PdfReader

from tests.browser.conftest import PASSWORD, Service, screenshot, sign_in
from tests.live_service import shocklab_json

# The same worker as the other browser tests: one server, one build.
pytestmark = pytest.mark.xdist_group("browser")

# Words of the dashboard's own catalogue (frontend/src/i18n/de.ts, pl.ts) on a session page.
SESSION_WORDS = {
    "de": {
        "report": "PDF-Bericht herunterladen",
        "axle": "Hinterachse",
        "heading": "Prüfung von",
        "nav": ["Fahrzeuge", "Hochladen", "Simulieren", "Kalibrierung", "Werkstatt"],
        "sign_out": "Abmelden",
        "verdict": "Urteil",
        "balance": "Links-rechts-Unterschied (EGEA)",
    },
    "pl": {
        "report": "Pobierz raport PDF",
        "axle": "Oś tylna",
        "heading": "Badanie pojazdu",
        "nav": ["Pojazdy", "Przesyłanie", "Symulacja", "Kalibracja", "Warsztat"],
        "sign_out": "Wyloguj",
        "verdict": "Ocena",
        "balance": "Różnica między lewym a prawym kołem osi (EGEA)",
    },
}

# The report's title in each language (backend/i18n/locale/*/LC_MESSAGES/report.po).
REPORT_TITLE = {"de": "Fahrwerkprüfung", "pl": "Protokół badania zawieszenia"}

LAYOUT_SIZES = [(1280, 800), (768, 1024)]
TWO_SHOPS = "two-shops@browser.test"


@pytest.fixture
def restored_languages(service: Service) -> Iterator[None]:
    """The workshop's default and the user's own choice put back afterwards (English, none)."""
    yield
    with service.client(service.token()) as c:
        c.patch("/api/v1/account", json={"language": None}).raise_for_status()
        c.patch("/api/v1/workshop", json={"language": "en"}).raise_for_status()


def _api_languages(page: Any) -> list[tuple[str, str | None]]:
    """(url, Content-Language) of every API answer the page receives from now on."""
    seen: list[tuple[str, str | None]] = []

    def record(response: Any) -> None:
        if "/api/v1/" in response.url:
            seen.append((response.url, response.headers.get("content-language")))

    page.on("response", record)
    return seen


def _wait_lang(page: Any, lang: str) -> None:
    """Until the dashboard speaks `lang` (it switches once it has read the user's choice)."""
    page.wait_for_function("(lang) => document.documentElement.lang === lang", arg=lang)


def _session_in(page: Any, service: Service, lang: str) -> None:
    """The seeded session page, read in `lang`: catalogue words, API words, numbers, headers."""
    words = SESSION_WORDS[lang]
    answers = _api_languages(page)
    sid = service.seed["session_id"]
    page.goto(f"/sessions/{sid}")
    rl = page.get_by_test_id("wheel-RL")
    rl.get_by_test_id("phi-min").wait_for()
    assert page.evaluate("document.documentElement.lang") == lang
    # The dashboard's own words, from its catalogue.
    expect(page.get_by_role("button", name=words["report"])).to_be_visible()
    expect(page.get_by_role("heading", name=words["axle"], exact=True)).to_be_visible()
    expect(page.locator("h1")).to_contain_text(words["heading"])
    expect(page.get_by_role("heading", name=words["verdict"], exact=True)).to_be_visible()
    expect(page.get_by_text(words["balance"])).to_be_visible()
    nav = page.locator("nav.nav a.nav-link")
    assert nav.all_inner_texts() == words["nav"]
    expect(page.get_by_role("button", name=words["sign_out"])).to_be_visible()
    # Numbers with the decimal comma, the degree sign kept.
    phi = rl.get_by_test_id("phi-min").inner_text()
    assert "," in phi and "." not in phi and phi.endswith("\u00b0"), phi
    # The API's own words, shown as the API sends them in this language (not translated again).
    with service.client(service.token()) as c:
        view = c.get(f"/api/v1/test-sessions/{sid}", headers={"Accept-Language": lang})
    assert view.headers["content-language"] == lang
    body = view.json()
    top = page.get_by_test_id("vehicle-verdict-headline").inner_text().strip()
    assert top == body["vehicle_verdict"]["headline"]
    by_wheel = {m["wheel"]: m for m in body["measurements"] if m["status"] == "current"}
    assert (
        rl.get_by_test_id("verdict").inner_text().strip()
        == (by_wheel["RL"]["result"]["verdict"]["headline"])
    )
    # The PDF the button downloads is in the same language, its verdict the API's words.
    with page.expect_download() as dl:
        page.get_by_role("button", name=words["report"]).click()
    text = " ".join(p.extract_text() for p in PdfReader(dl.value.path()).pages)
    flat = " ".join(text.split())
    assert REPORT_TITLE[lang] in flat, flat[:300]
    assert " ".join(body["vehicle_verdict"]["headline"].split()) in flat
    # Every API answer of the page came in the chosen language.
    assert answers, "the page made no API request"
    wrong = [(url, got) for url, got in answers if got != lang]
    assert not wrong, wrong


def test_the_workshop_default_and_the_users_choice_switch_the_session_page_to_german_and_polish(
    open_page: Any, service: Service, restored_languages: None
) -> None:
    page = open_page()
    sign_in(page)
    assert page.evaluate("document.documentElement.lang") == "en"

    # The admin makes German the workshop's default: the dashboard follows at once.
    page.get_by_role("link", name="Workshop", exact=True).click()
    page.wait_for_url("**/workshop")
    form = page.get_by_test_id("workshop-form")
    form.get_by_label("Default language").select_option("de")
    form.get_by_role("button", name="Save").click()
    _wait_lang(page, "de")
    expect(page.locator("h1")).to_have_text("Werkstatteinstellungen")
    with service.client(service.token()) as c:
        assert c.get("/api/v1/workshop").json()["language"] == "de"
    _session_in(page, service, "de")
    screenshot(page, "30-session-de")

    # The user's own choice (Polish) wins over the workshop's default.
    page.get_by_test_id("account-link").click()
    page.wait_for_url("**/account")
    lang_form = page.get_by_test_id("language-form")
    expect(
        lang_form.get_by_role("option", name="Standard der Werkstatt (Deutsch)")
    ).to_be_attached()
    lang_form.get_by_label("Sprache des Dashboards und der Berichte").select_option("pl")
    lang_form.get_by_role("button", name="Sprache speichern").click()
    _wait_lang(page, "pl")
    expect(page.get_by_test_id("language-form").get_by_role("heading")).to_have_text("Język")
    with service.client(service.token()) as c:
        assert c.get("/api/v1/account").json()["language"] == "pl"
    _session_in(page, service, "pl")
    screenshot(page, "31-session-pl")

    # A new sign-in (another browser) starts in the user's language.
    other = open_page()
    sign_in(other)
    _wait_lang(other, "pl")
    expect(other.locator("h1")).to_have_text("Pojazdy")

    # "The workshop's default" again: back to German.
    page.goto("/account")
    lang_form = page.get_by_test_id("language-form")
    lang_form.get_by_label("Język panelu i raportów").select_option("")
    lang_form.get_by_role("button", name="Zapisz język").click()
    _wait_lang(page, "de")
    expect(page.get_by_test_id("language-form").get_by_role("heading")).to_have_text("Sprache")
    with service.client(service.token()) as c:
        assert c.get("/api/v1/account").json()["language"] is None


def test_the_sign_in_page_picks_its_language_and_keeps_it_in_the_browser(
    open_page: Any, service: Service
) -> None:
    page = open_page()
    page.goto("/signin")
    expect(page.locator("h1")).to_have_text("Sign in to ShockLab")
    assert page.evaluate("document.documentElement.lang") == "en"
    page.get_by_label("Language").select_option("de")
    expect(page.locator("h1")).to_have_text("Bei ShockLab anmelden")
    assert page.evaluate("document.documentElement.lang") == "de"
    assert page.evaluate("localStorage.getItem('shocklab.language')") == "de"
    expect(page.get_by_label("Passwort")).to_be_visible()
    page.reload()
    expect(page.locator("h1")).to_have_text("Bei ShockLab anmelden")
    page.get_by_label("Sprache").select_option("pl")
    expect(page.locator("h1")).to_have_text("Zaloguj się do ShockLab")
    assert page.evaluate("document.documentElement.lang") == "pl"
    # A failed sign-in: the API's message, asked for in Polish.
    answers = _api_languages(page)
    page.get_by_label("E-mail").fill("nobody@browser.test")
    page.get_by_label("Hasło").fill("not-the-password")
    page.get_by_role("button", name="Zaloguj").click()
    alert = page.get_by_role("alert")
    expect(alert).to_be_visible()
    assert alert.get_attribute("data-code") == "invalid_credentials"
    assert answers and all(got == "pl" for _, got in answers), answers
    screenshot(page, "32-signin-pl")
    for width, height in LAYOUT_SIZES:
        page.set_viewport_size({"width": width, "height": height})
        _assert_layout_holds(page, f"sign-in pl {width}x{height}")


def test_a_person_with_accounts_in_two_workshops_names_the_workshop_to_sign_in(
    open_page: Any, service: Service
) -> None:
    second = "Second workshop (languages)"
    shocklab_json(service.env, "admin", "create-workshop", second)
    for shop in ("Browser tests", second):
        shocklab_json(
            service.env,
            "admin",
            "create-user",
            "--workshop",
            shop,
            "--email",
            TWO_SHOPS,
            "--password",
            PASSWORD,
            "--role",
            "technician",
        )
    page = open_page()
    page.goto("/signin")
    assert page.get_by_test_id("workshop-field").is_hidden()
    page.get_by_label("Email").fill(TWO_SHOPS)
    page.get_by_label("Password").fill(PASSWORD)
    page.get_by_role("button", name="Sign in").click()
    alert = page.get_by_role("alert")
    expect(alert).to_be_visible()
    assert alert.get_attribute("data-code") == "workshop_required"
    field = page.get_by_test_id("workshop-field")
    expect(field).to_be_visible()
    field.get_by_label("Workshop").fill(second)
    page.get_by_role("button", name="Sign in").click()
    page.wait_for_url("**/vehicles")
    token = page.evaluate("JSON.parse(localStorage.getItem('shocklab.session')).token")
    with service.client(token) as c:
        assert c.get("/api/v1/workshop").json()["name"] == second


def test_too_many_failed_sign_ins_say_in_how_many_minutes_to_try_again(
    open_page: Any, service: Service
) -> None:
    # The real throttle counts per client address: provoking it here would lock every other
    # browser test out. The token endpoint's 429 answer is given by the browser instead.
    page = open_page()

    def throttled(route: Any) -> None:
        route.fulfill(
            status=429,
            headers={"Retry-After": "290", "Content-Language": "de"},
            content_type="application/json",
            body=json.dumps(
                {
                    "error": {
                        "code": "too_many_attempts",
                        "message": "zu viele",
                        "retry_after_s": 290,
                    }
                }
            ),
        )

    page.route("**/api/v1/auth/token", throttled)
    page.goto("/signin")
    page.get_by_label("Language").select_option("de")
    page.get_by_label("E-Mail").fill("someone@browser.test")
    page.get_by_label("Passwort").fill("whatever")
    page.get_by_role("button", name="Anmelden").click()
    alert = page.get_by_role("alert")
    expect(alert).to_have_text(
        "Zu viele fehlgeschlagene Anmeldungen: Versuchen Sie es in 5 Minuten erneut."
    )
    assert alert.get_attribute("data-code") == "too_many_attempts"
    page.get_by_label("Sprache").select_option("en")
    page.get_by_label("Email").fill("someone@browser.test")
    page.get_by_label("Password").fill("whatever")
    page.get_by_role("button", name="Sign in").click()
    expect(page.get_by_role("alert")).to_have_text(
        "Too many failed sign-ins: try again in 5 minutes."
    )


def _assert_layout_holds(page: Any, where: str) -> None:
    """Nothing wider than the viewport; header, navigation, labels and buttons not clipped."""
    width = page.evaluate("window.innerWidth")
    scroll = page.evaluate("document.documentElement.scrollWidth")
    if scroll > width:
        # The innermost elements that reach past the viewport's right edge, for the message.
        wide = page.evaluate(
            """(w) => [...document.querySelectorAll('body *')]
                .filter((el) => el.getBoundingClientRect().right > w + 1)
                .filter((el) => ![...el.children]
                  .some((c) => c.getBoundingClientRect().right > w + 1))
                .slice(0, 8)
                .map((el) => `${el.tagName.toLowerCase()}.${el.className}: `
                  + `${(el.textContent || '').trim().slice(0, 50)} `
                  + `(right ${Math.round(el.getBoundingClientRect().right)})`)""",
            width,
        )
        raise AssertionError(
            f"{where}: the page is {scroll}px wide in a {width}px viewport: {wide}"
        )
    # An ellipsis (the header's e-mail) and screen-reader-only text clip by design.
    clipped = page.evaluate(
        """() => [...document.querySelectorAll(
              '.topbar, .topbar .brand, .nav, .nav-link, .user, .btn, button, label, h1, h2, '
              + '.page-header, legend, th, .badge')]
            .filter((el) => el.offsetParent !== null && !el.closest('.sr-only, .file-input'))
            .filter((el) => getComputedStyle(el).display !== 'inline')
            .filter((el) => getComputedStyle(el).textOverflow !== 'ellipsis')
            .filter((el) => el.scrollWidth > el.clientWidth + 1)
            .map((el) => `${el.tagName.toLowerCase()}.${el.className}: `
              + `${el.textContent.trim().slice(0, 60)} (${el.scrollWidth} > ${el.clientWidth})`)"""
    )
    assert not clipped, f"{where}: clipped words: {clipped}"
    outside = page.evaluate(
        """(w) => [...document.querySelectorAll('.topbar *, .btn, button, label, h1')]
            .filter((el) => el.offsetParent !== null)
            .filter((el) => !el.closest('.sr-only, .file-input, .table-wrap'))
            .map((el) => [el, el.getBoundingClientRect()])
            .filter(([, r]) => r.width > 0 && (r.right > w + 1 || r.left < -1))
            .map(([el, r]) => `${el.tagName.toLowerCase()}: ${el.textContent.trim().slice(0, 40)} `
              + `(${Math.round(r.left)}..${Math.round(r.right)})`)""",
        width,
    )
    assert not outside, f"{where}: outside the viewport: {outside}"


@pytest.mark.parametrize("lang", ["de", "pl"])
def test_the_layout_holds_in_german_and_polish_on_the_desktop_and_the_tablet(
    open_page: Any, service: Service, restored_languages: None, lang: str
) -> None:
    with service.client(service.token()) as c:
        c.patch("/api/v1/account", json={"language": lang}).raise_for_status()
    sid = service.seed["session_id"]
    vid = service.seed["vehicle_id"]
    pages = {
        "session": (f"/sessions/{sid}", "[data-testid=phi-min]"),
        "vehicles": ("/vehicles", "tr[data-vehicle-id]"),
        "vehicle": (f"/vehicles/{vid}", ".history-table"),
        "upload": ("/upload", "[data-testid=dropzone]"),
        "simulate": ("/simulate", ".sim-form"),
        "calibration": ("/calibration", "[data-testid=inversion] li"),
        "workshop": ("/workshop", "[data-testid=workshop-form]"),
        "account": ("/account", "[data-testid=language-form]"),
    }
    for width, height in LAYOUT_SIZES:
        page = open_page(width, height)
        sign_in(page)
        _wait_lang(page, lang)
        for name, (path, ready) in pages.items():
            page.goto(path)
            page.locator(ready).first.wait_for()
            assert page.evaluate("document.documentElement.lang") == lang
            _assert_layout_holds(page, f"{name} {lang} {width}x{height}")
            if name in ("session", "workshop", "simulate"):
                screenshot(page, f"33-{name}-{lang}")

import { afterEach, describe, expect, it } from "vitest";
import { ApiClient } from "../src/api/client";
import { retryAfterSeconds } from "../src/api/client";
import { ApiError } from "../src/api/errors";
import { AuthGate, TokenStore } from "../src/auth";
import { count, deg, hz, num, pct } from "../src/format";
import { CATALOGUES, LANGUAGES, fill, resolveLanguage, setLanguage, supportedLanguage, t, tn, type Language } from "../src/i18n";
import { de } from "../src/i18n/de";
import { en } from "../src/i18n/en";
import { pl } from "../src/i18n/pl";
import { retryText } from "../src/pages/signin";
import { MemoryStore, fakeFetch, jsonResponse } from "./helpers";

type Key = keyof typeof en;

/**
 * Translations that are rightly the same words as the English: symbols with units, a
 * placeholder-only pattern, and words the language shares with English. Anything else equal to
 * the English text is an untranslated message.
 */
const INTENTIONALLY_IDENTICAL: Record<"de" | "pl", Partial<Record<Key, string>>> = {
  de: {
    "chart.axisPhiMin": "symbol and unit: \u03a6min (\u00b0)",
    "chart.reference": "placeholders only: {condition} (p {p})",
    "model.linear": "German 'Linear'",
    "cal.phiLinear": "\u03a6min plus German 'linear'",
    "ws.logo": "German 'Logo'",
  },
  pl: {
    "chart.axisPhiMin": "symbol and unit: \u03a6min (\u00b0)",
    "chart.reference": "placeholders only: {condition} (p {p})",
    "vehicles.model": "Polish 'model {name}'",
    "vehicle.model": "Polish 'Model'",
    "sim.model": "Polish 'Model'",
    "account.emailCol": "Polish 'E-mail'",
    "ws.logo": "Polish 'Logo'",
  },
};

/** Words the glossary's "avoid" column rules out (docs/glossary.md), per language. */
const AVOID: Record<"de" | "pl", RegExp[]> = {
  de: [/Rüttelplatte/, /mangelhaft/i, /\bMangel\b/, /durchgefallen/, /Nachuntersuchung/, /Haftreibung/, /Unwucht/, /Silentlager/, /kaputt/, /defekt/, /maskiert/, /Dämpf(er|ungs)konstante/, /Federbein\b(?!-)/, /Sohlenkraft/],
  pl: [/amortyzacj/, /hamowni/, /przyczepno/, /silentblok/, /niewyważ/, /niewyrównoważ/, /badanie dodatkowe/, /\bmocny\b/, /\bzły\b/, /sprawność amortyzatora/, /docisk/, /platform[ay] pomiarow/],
};

const placeholders = (s: string) => [...s.matchAll(/\{(\w+)\}/g)].map((m) => m[1]).sort();

afterEach(() => setLanguage("en"));

describe("the message catalogues", () => {
  const others = { de, pl } as const;

  for (const lang of ["de", "pl"] as const) {
    const cat = others[lang] as Record<Key, string>;

    it(`${lang}: every message is translated (not empty, not the English unless listed)`, () => {
      const empty = (Object.keys(en) as Key[]).filter((k) => !cat[k]?.trim());
      expect(empty).toEqual([]);
      const same = (Object.keys(en) as Key[]).filter((k) => cat[k] === en[k] && !(k in INTENTIONALLY_IDENTICAL[lang]));
      expect(same).toEqual([]);
      // A listed key that is no longer identical is stale in the list.
      const stale = (Object.keys(INTENTIONALLY_IDENTICAL[lang]) as Key[]).filter((k) => cat[k] !== en[k]);
      expect(stale).toEqual([]);
    });

    it(`${lang}: has exactly the English keys, each with the same placeholders`, () => {
      expect(Object.keys(cat).sort()).toEqual(Object.keys(en).sort());
      const wrong = (Object.keys(en) as Key[]).filter((k) => placeholders(cat[k]).join() !== placeholders(en[k]).join());
      expect(wrong).toEqual([]);
    });

    it(`${lang}: uses none of the glossary's words to avoid`, () => {
      const hits = Object.entries(cat).flatMap(([k, v]) => AVOID[lang].filter((re) => re.test(v)).map((re) => `${k}: ${re}`));
      expect(hits).toEqual([]);
    });
  }

  it("uses the glossary's preferred terms for the method's quantities", () => {
    expect(de["chart.axisPhase"]).toContain("Phasenwinkel");
    expect(pl["chart.axisPhase"]).toContain("Kąt fazowy");
    expect(de["chart.axisTheta"]).toContain("Relative Dämpfung");
    expect(pl["chart.axisTheta"]).toContain("Względny współczynnik tłumienia");
    expect(de["result.eusama"]).toBe("Bodenhaftung (EUSAMA)");
    expect(pl["result.eusama"]).toBe("Współczynnik EUSAMA");
    expect(de["severity.retest"]).toBe("Messung wiederholen");
    expect(pl["severity.retest"]).toBe("Powtórz pomiar");
    expect(de["condition.ball_joint_backlash"]).toContain("Führungsgelenk");
    expect(pl["condition.ball_joint_backlash"]).toContain("sworzniu wahacza");
    expect(de["condition.strut_mount_backlash"]).toContain("Domlager");
    expect(pl["condition.bush_damage"]).toBe("Uszkodzone tuleje wahacza");
    expect(de["lateral.suspected"]).toBe("Verdacht auf Gelenkspiel.");
    expect(pl["lateral.none"]).toBe("Nie stwierdzono luzu.");
    expect(de["friction.ok"]).toContain("Reibung im Fahrwerk");
    expect(pl["friction.ok"]).toContain("Tarcie w zawieszeniu");
  });

  it("keeps the degree sign and the symbols \u03a6 and \u03b8 in every language", () => {
    for (const lang of LANGUAGES) {
      const cat = CATALOGUES[lang];
      expect(cat["chart.axisPhiMin"]).toBe("\u03a6min (\u00b0)");
      expect(cat["chart.axisPhase"]).toMatch(/\u03a6 \(\u00b0\)$/);
      expect(cat["chart.axisTheta"]).toMatch(/\u03b81$/);
      expect(cat["cal.thetaAt"]).toContain("30\u00b0");
    }
  });

  it("counts with the language's plural forms (Polish one, few, many)", () => {
    setLanguage("pl");
    expect([1, 2, 5, 22].map((n) => tn("signin.retryAfter", n))).toEqual([
      "Zbyt wiele nieudanych logowań: spróbuj ponownie za 1 minutę.",
      "Zbyt wiele nieudanych logowań: spróbuj ponownie za 2 minuty.",
      "Zbyt wiele nieudanych logowań: spróbuj ponownie za 5 minut.",
      "Zbyt wiele nieudanych logowań: spróbuj ponownie za 22 minuty.",
    ]);
    setLanguage("de");
    expect(tn("signin.retryAfter", 1)).toMatch(/in 1 Minute erneut/);
    expect(tn("signin.retryAfter", 3)).toMatch(/in 3 Minuten erneut/);
    setLanguage("en");
    expect(tn("upload.uploadFiles", 1)).toBe("Upload 1 file");
    expect(tn("upload.uploadFiles", 4)).toBe("Upload 4 files");
  });

  it("fills placeholders and leaves an unknown one visible", () => {
    expect(fill("{a} and {b}", { a: 1 })).toBe("1 and {b}");
    setLanguage("de");
    expect(t("session.heading", { vehicle: "SL-AG 42" })).toBe("Prüfung von SL-AG 42");
  });
});

describe("the current language", () => {
  it("is the user's choice, else the workshop's, else the stored one, else the browser's, else English", () => {
    expect(resolveLanguage({ user: "pl", workshop: "de", stored: "en", browser: ["en-GB"] })).toBe("pl");
    expect(resolveLanguage({ user: null, workshop: "de", stored: "pl", browser: ["pl-PL"] })).toBe("de");
    expect(resolveLanguage({ stored: "pl", browser: ["de-DE"] })).toBe("pl");
    expect(resolveLanguage({ stored: "fr", browser: ["fr-FR", "de-AT", "pl"] })).toBe("de");
    expect(resolveLanguage({ browser: ["fr", "it"] })).toBe("en");
    expect(resolveLanguage({})).toBe("en");
    expect(supportedLanguage("de-DE")).toBe("de");
    expect(supportedLanguage("PL_pl")).toBe("pl");
    expect(supportedLanguage("*")).toBeNull();
  });

  it("sets <html lang> when document exists, and the API client sends it as Accept-Language", async () => {
    const { fn, calls } = fakeFetch(() => jsonResponse(200, { ok: true }));
    const api = new ApiClient({ tokens: new TokenStore(new MemoryStore()), gate: new AuthGate(() => {}), fetch: fn });
    for (const lang of ["de", "pl", "en"] as Language[]) {
      setLanguage(lang);
      await api.get("/api/v1/grading", { auth: false });
      await api.download("/api/v1/test-sessions/1/report.pdf");
    }
    expect(calls.map((c) => c.headers["Accept-Language"])).toEqual(["de", "de", "pl", "pl", "en", "en"]);
  });
});

describe("numbers in the current language", () => {
  it("writes the decimal comma in German and Polish, no grouping for measured values, the true minus", () => {
    const seen = (lang: Language) => {
      setLanguage(lang);
      return [num(24.44, 1), deg(24.44), hz(13.9), pct(-8.7, 1), num(12345.6, 1), count(12345)];
    };
    expect(seen("en")).toEqual(["24.4", "24.4\u00b0", "13.90\u00a0Hz", "\u22128.7\u00a0%", "12345.6", "12,345"]);
    expect(seen("de")).toEqual(["24,4", "24,4\u00b0", "13,90\u00a0Hz", "\u22128,7\u00a0%", "12345,6", "12.345"]);
    expect(seen("pl")).toEqual(["24,4", "24,4\u00b0", "13,90\u00a0Hz", "\u22128,7\u00a0%", "12345,6", "12\u00a0345"]);
  });
});

describe("the sign-in page's waiting time", () => {
  it("reads Retry-After as seconds or a date, else the error body's retry_after_s", () => {
    expect(retryAfterSeconds("120")).toBe(120);
    expect(retryAfterSeconds(new Date(1_000_000 + 90_000).toUTCString(), undefined, 1_000_000)).toBe(90);
    expect(retryAfterSeconds(null, 300)).toBe(300);
    expect(retryAfterSeconds("soon")).toBeNull();
  });

  it("says 'try again in N minutes' in the current language, rounded up to whole minutes", () => {
    const err = new ApiError(429, "too_many_attempts", "too many failed sign-ins");
    err.retryAfterS = 61;
    expect(retryText(err)).toBe("Too many failed sign-ins: try again in 2 minutes.");
    err.retryAfterS = 5;
    expect(retryText(err)).toBe("Too many failed sign-ins: try again in 1 minute.");
    setLanguage("pl");
    err.retryAfterS = 300;
    expect(retryText(err)).toBe("Zbyt wiele nieudanych logowań: spróbuj ponownie za 5 minut.");
    expect(retryText(new ApiError(401, "invalid_credentials", "wrong email or password"))).toBeNull();
  });

  it("passes the 429's Retry-After from the response to the error", async () => {
    const { fn } = fakeFetch(() =>
      jsonResponse(429, { error: { code: "too_many_attempts", message: "wait" } }, { "retry-after": "240" }),
    );
    const api = new ApiClient({ tokens: new TokenStore(new MemoryStore()), gate: new AuthGate(() => {}), fetch: fn });
    const err = await api.signIn("a@b.test", "x").catch((e: unknown) => e);
    expect(err).toBeInstanceOf(ApiError);
    expect((err as ApiError).retryAfterS).toBe(240);
  });

  it("sends the workshop field only when one is given", async () => {
    const { fn, calls } = fakeFetch(() => jsonResponse(200, { access_token: "a.b.c", token_type: "bearer", expires_in: 60 }));
    const api = new ApiClient({ tokens: new TokenStore(new MemoryStore()), gate: new AuthGate(() => {}), fetch: fn });
    await api.signIn("a@b.test", "pw");
    await api.signIn("a@b.test", "pw", " Serwis Łódź ");
    const forms = calls.map((c) => new URLSearchParams(String(c.body)));
    expect(forms[0]!.has("workshop")).toBe(false);
    expect(forms[1]!.get("workshop")).toBe("Serwis Łódź");
  });
});

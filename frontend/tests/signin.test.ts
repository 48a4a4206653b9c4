// @vitest-environment happy-dom
import { afterEach, describe, expect, it } from "vitest";
import type { App } from "../src/app";
import { ApiError } from "../src/api/errors";
import { setLanguage } from "../src/i18n";
import { signInForm } from "../src/pages/signin";

afterEach(() => setLanguage("en"));

/** The sign-in form over a fake client that answers each attempt from `answers`. */
function form(answers: (ApiError | null)[]) {
  const calls: (string | undefined)[] = [];
  const app = {
    api: {
      signIn: async (_email: string, _password: string, workshop?: string) => {
        calls.push(workshop);
        const a = answers.shift();
        if (a) throw a;
      },
    },
  } as unknown as App;
  let signedIn = false;
  const f = signInForm(app, { email: "tech@x.test", onSignedIn: () => (signedIn = true) });
  document.body.replaceChildren(f);
  f.querySelector<HTMLInputElement>("input[type=password]")!.value = "pw";
  const submit = async () => {
    f.dispatchEvent(new Event("submit", { cancelable: true }));
    await new Promise((r) => setTimeout(r, 0));
  };
  return { f, calls, submit, signedIn: () => signedIn };
}

describe("the sign-in form", () => {
  it("asks for the workshop only when the server says the account is in several", async () => {
    const { f, calls, submit, signedIn } = form([
      new ApiError(409, "workshop_required", "this email and password open accounts in several workshops"),
      null,
    ]);
    const field = f.querySelector<HTMLElement>("[data-testid=workshop-field]")!;
    expect(field.hidden).toBe(true);
    await submit();
    expect(field.hidden).toBe(false);
    expect(f.querySelector("[role=alert]")!.textContent).toContain("several workshops");
    field.querySelector("input")!.value = "Serwis Łódź";
    await submit();
    expect(calls).toEqual([undefined, "Serwis Łódź"]);
    expect(signedIn()).toBe(true);
  });

  it("says in how many minutes to try again after a 429, in the current language", async () => {
    setLanguage("de");
    expect(document.documentElement.lang).toBe("de");
    const err = new ApiError(429, "too_many_attempts", "zu viele Versuche");
    err.retryAfterS = 600;
    const { f, submit } = form([err]);
    expect(f.querySelector("label")!.textContent).toBe("E-Mail");
    await submit();
    const alert = f.querySelector("[role=alert]")!;
    expect(alert.textContent).toBe("Zu viele fehlgeschlagene Anmeldungen: Versuchen Sie es in 10 Minuten erneut.");
    expect(alert.getAttribute("data-code")).toBe("too_many_attempts");
  });
});

// @vitest-environment happy-dom
import { afterEach, beforeEach, describe, expect, it, vi } from "vitest";
import { App, type PageDef } from "../src/app";
import { ApiError } from "../src/api/errors";
import type { GradingScheme } from "../src/api/types";
import { errorBox, gradeBadge } from "../src/components";
import { setGradingScheme } from "../src/grades";
import { h } from "../src/dom";
import { renderSignIn } from "../src/pages/signin";
import { uploadError } from "../src/pages/upload";
import { Routes, isAppLinkClick } from "../src/router";
import grading from "./fixtures/grading.json";
import { fakeJwt, jsonResponse } from "./helpers";

const tick = (ms = 0) => new Promise((r) => setTimeout(r, ms));

async function until<T>(fn: () => T | null | undefined | false, ms = 2000): Promise<T> {
  const end = Date.now() + ms;
  for (;;) {
    const v = fn();
    if (v) return v;
    if (Date.now() > end) throw new Error("timed out waiting");
    await tick(5);
  }
}

describe("Routes", () => {
  const routes = new Routes([
    { name: "vehicles", pattern: "/vehicles" },
    { name: "vehicle", pattern: "/vehicles/:id" },
    { name: "session", pattern: "/sessions/:id" },
  ]);
  it("matches paths with parameters, with or without a trailing slash", () => {
    expect(routes.match("/vehicles")?.name).toBe("vehicles");
    expect(routes.match("/vehicles/12")).toMatchObject({ name: "vehicle", params: { id: "12" } });
    expect(routes.match("/sessions/3/")).toMatchObject({ name: "session", params: { id: "3" } });
    expect(routes.match("/vehicles/12/x")).toBeNull();
    expect(routes.match("/nope")).toBeNull();
  });
});

describe("isAppLinkClick", () => {
  const origin = window.location.origin;
  const click = (init: MouseEventInit = {}) => new MouseEvent("click", { button: 0, ...init });
  const a = (href: string, attrs: Record<string, string> = {}) => h("a", { href, ...attrs });
  it("handles plain clicks on the app's own paths", () => {
    expect(isAppLinkClick(click(), a("/vehicles/1"), origin)).toBe(true);
  });
  it("leaves new-tab clicks, downloads, other sites and the service's own paths to the browser", () => {
    expect(isAppLinkClick(click({ ctrlKey: true }), a("/vehicles/1"), origin)).toBe(false);
    expect(isAppLinkClick(click(), a("/vehicles/1", { target: "_blank" }), origin)).toBe(false);
    expect(isAppLinkClick(click(), a("/x.pdf", { download: "x.pdf" }), origin)).toBe(false);
    expect(isAppLinkClick(click(), a("https://example.org/"), origin)).toBe(false);
    expect(isAppLinkClick(click(), a("/replay/abc"), origin)).toBe(false);
    expect(isAppLinkClick(click(), a("/docs"), origin)).toBe(false);
  });
});

describe("components", () => {
  it("shows a grade with an icon and words, not only a colour", () => {
    setGradingScheme(grading as GradingScheme);
    const b = gradeBadge("fail", { words: "Fail: damping insufficient" });
    expect(b.dataset.grade).toBe("fail");
    expect(b.querySelector("svg.grade-icon polygon")).not.toBeNull();
    expect(b.textContent).toBe("Fail: damping insufficient");
    expect(gradeBadge("very_good").textContent).toBe("Very good");
    expect(gradeBadge("nonsense").textContent).toBe("no grade");
  });

  it("shows the server's message in an alert, its code only as data", () => {
    const box = errorBox(new ApiError(409, "duplicate_vin", "a vehicle with this VIN exists"), "Not saved");
    expect(box.getAttribute("role")).toBe("alert");
    expect(box.textContent).toBe("Not saved: A vehicle with this VIN exists.");
    expect(box.dataset.code).toBe("duplicate_vin");
    expect(box.dataset.status).toBe("409");
  });

  it("shows a bad recording's line, column, found text and the lines around it", async () => {
    const text = ["# format: stand-recording/1", "# wheel: RL", "time_s,plate_force_N", "0.0,2000", "0.001,abc", "0.002,2001"].join("\n");
    const file = new File([text], "bad.csv", { type: "text/csv" });
    const err = new ApiError(422, "invalid_recording", "line 5, column plate_force_N: 'abc' is not a decimal number", {
      code: "invalid_recording",
      detail: { code: "non_numeric", message: "line 5, column plate_force_N: 'abc' is not a decimal number", line: 5, column: "plate_force_N", found: "abc" },
    });
    const el = await uploadError(err, file);
    expect(el.querySelector("[data-testid=error-line]")?.textContent).toBe("5");
    expect(el.textContent).toContain("plate_force_N");
    expect(el.textContent).toContain("abc");
    const bad = el.querySelector(".excerpt-line.bad");
    expect(bad?.textContent).toContain("0.001,abc");
    expect([...el.querySelectorAll(".excerpt-line .ln")].map((n) => n.textContent?.trim())).toEqual(["3", "4", "5", "6"]);
  });
});

describe("App: sign-in and an expired token", () => {
  let fetchMock: ReturnType<typeof vi.fn>;
  let serverToken: string;
  const newToken = fakeJwt(4_000_000_000, "1");

  beforeEach(() => {
    document.body.innerHTML = '<div id="app"></div>';
    localStorage.clear();
    serverToken = newToken;
    fetchMock = vi.fn(async (url: string, init?: RequestInit) => {
      const auth = (init?.headers as Record<string, string> | undefined)?.Authorization;
      if (url === "/api/v1/grading") return jsonResponse(200, grading);
      if (url === "/api/v1/auth/token") {
        const form = init?.body as URLSearchParams;
        if (form.get("password") !== "demo-password") {
          return jsonResponse(401, { error: { code: "invalid_credentials", message: "wrong email or password" } });
        }
        return jsonResponse(200, { access_token: serverToken, token_type: "bearer", expires_in: 28800 });
      }
      if (auth !== `Bearer ${newToken}`) {
        return jsonResponse(401, { error: { code: "token_expired", message: "the access token has expired" } });
      }
      return jsonResponse(200, { answer: `saved ${String(init?.body ?? "")}` });
    });
    vi.stubGlobal("fetch", fetchMock);
  });
  afterEach(() => {
    vi.unstubAllGlobals();
    document.querySelectorAll("dialog").forEach((d) => d.remove());
  });

  const formPage: PageDef = {
    name: "form",
    pattern: "/form/:id",
    render: (ctx) => {
      const input = h("input", { id: "note" });
      const out = h("p", { id: "out" });
      const button = h("button", { id: "save", type: "button" }, "Save");
      button.addEventListener("click", async () => {
        const r = await ctx.app.api.post<{ answer: string }>("/api/v1/notes", { json: input.value });
        out.textContent = r.answer;
      });
      ctx.root.append(h("h1", null, "Form"), input, button, out);
    },
  };
  const pages: PageDef[] = [
    { name: "signin", pattern: "/signin", public: true, render: renderSignIn },
    formPage,
    { name: "vehicles", pattern: "/vehicles", render: (ctx) => void ctx.root.append(h("h1", null, "Vehicles")) },
  ];

  it("keeps the page and its input, asks to sign in again, and finishes the request", async () => {
    localStorage.setItem("shocklab.session", JSON.stringify({ token: "expired-token", email: "tech@demo.test", expiresAt: 1 }));
    window.history.replaceState(null, "", "/form/7?tab=2");
    new App(document.getElementById("app")!, pages, localStorage).start();
    const input = await until(() => document.querySelector<HTMLInputElement>("#note"));
    input.value = "half-typed draft";
    document.querySelector<HTMLButtonElement>("#save")!.click();

    const dialog = await until(() => document.querySelector<HTMLDialogElement>("[data-testid=reauth-dialog]"));
    expect(dialog.textContent).toContain("Your session has expired");
    expect(window.location.pathname + window.location.search).toBe("/form/7?tab=2");
    expect(document.querySelector<HTMLInputElement>("#note")!.value).toBe("half-typed draft");
    expect(dialog.querySelector<HTMLInputElement>("input[type=email]")!.value).toBe("tech@demo.test");

    // A wrong password shows the server's message and keeps the prompt.
    dialog.querySelector<HTMLInputElement>("input[type=password]")!.value = "nope";
    dialog.querySelector("form")!.dispatchEvent(new Event("submit", { cancelable: true }));
    await until(() => dialog.textContent?.includes("Wrong email or password."));

    dialog.querySelector<HTMLInputElement>("input[type=password]")!.value = "demo-password";
    dialog.querySelector("form")!.dispatchEvent(new Event("submit", { cancelable: true }));
    const out = await until(() => document.querySelector("#out")?.textContent);
    expect(out).toBe('saved "half-typed draft"');
    expect(document.querySelector("[data-testid=reauth-dialog]")).toBeNull();
    expect(window.location.pathname).toBe("/form/7");
    expect(JSON.parse(localStorage.getItem("shocklab.session")!).token).toBe(newToken);
  });

  it("sends a signed-out deep link to sign-in and back to it afterwards", async () => {
    window.history.replaceState(null, "", "/form/3");
    new App(document.getElementById("app")!, pages, localStorage).start();
    await until(() => window.location.pathname === "/signin");
    expect(new URLSearchParams(window.location.search).get("next")).toBe("/form/3");
    const form = await until(() => document.querySelector<HTMLFormElement>("form.signin-form"));
    form.querySelector<HTMLInputElement>("input[type=email]")!.value = "tech@demo.test";
    form.querySelector<HTMLInputElement>("input[type=password]")!.value = "demo-password";
    form.dispatchEvent(new Event("submit", { cancelable: true }));
    await until(() => window.location.pathname === "/form/3");
    await until(() => document.querySelector("#note"));
    expect(document.querySelector(".user-email")?.textContent).toBe("tech@demo.test");
  });

  it("signs out: the token is gone and the sign-in page shows", async () => {
    localStorage.setItem("shocklab.session", JSON.stringify({ token: newToken, email: "tech@demo.test", expiresAt: 4e12 }));
    window.history.replaceState(null, "", "/vehicles");
    new App(document.getElementById("app")!, pages, localStorage).start();
    const button = await until(() => document.querySelector<HTMLButtonElement>(".user button"));
    button.click();
    await until(() => window.location.pathname === "/signin");
    expect(localStorage.getItem("shocklab.session")).toBeNull();
    await until(() => document.querySelector("form.signin-form"));
    expect(document.querySelector(".nav")?.textContent).toBe("");
  });
});

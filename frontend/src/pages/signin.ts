// Sign in: email and password for a bearer token; back to the page that asked for it.

import type { App, PageContext } from "../app";
import { safeNext } from "../auth";
import { errorBox } from "../components";
import { h, replace, uid } from "../dom";

export function signInForm(
  app: App,
  opts: { email?: string; submitLabel?: string; onSignedIn: () => void },
): HTMLFormElement {
  const emailId = uid("email");
  const pwId = uid("password");
  const email = h("input", {
    id: emailId,
    name: "username",
    type: "email",
    autocomplete: "username",
    required: true,
    value: opts.email ?? "",
  });
  const password = h("input", {
    id: pwId,
    name: "password",
    type: "password",
    autocomplete: "current-password",
    required: true,
  });
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const submit = h("button", { type: "submit", class: "btn btn-primary btn-wide" }, opts.submitLabel ?? "Sign in");
  const form = h(
    "form",
    { class: "form signin-form", novalidate: false },
    h("div", { class: "field" }, h("label", { for: emailId }, "Email"), email),
    h("div", { class: "field" }, h("label", { for: pwId }, "Password"), password),
    status,
    h("div", { class: "actions" }, submit),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    submit.disabled = true;
    replace(status, h("span", { class: "loading" }, "Signing in\u2026"));
    try {
      await app.api.signIn(email.value, password.value);
      replace(status);
      opts.onSignedIn();
    } catch (err) {
      replace(status, errorBox(err));
      password.select();
    } finally {
      submit.disabled = false;
    }
  });
  return form;
}

export function renderSignIn(ctx: PageContext): void {
  const next = safeNext(ctx.query.get("next"));
  ctx.setTitle("Sign in");
  const form = signInForm(ctx.app, {
    email: ctx.app.tokens.lastEmail(),
    onSignedIn: () => ctx.app.navigate(next, { replace: true }),
  });
  ctx.root.append(
    h(
      "section",
      { class: "signin-card card" },
      h("h1", { tabindex: "-1" }, "Sign in to ShockLab"),
      h("p", { class: "lead" }, "Shock absorber diagnostics with the phase-angle method."),
      ctx.query.get("next") && safeNext(ctx.query.get("next")) !== "/vehicles"
        ? h("p", { class: "muted" }, "Sign in to open the page you asked for.")
        : null,
      form,
    ),
  );
  const first = form.querySelector<HTMLInputElement>(
    ctx.app.tokens.lastEmail() ? "input[type=password]" : "input[type=email]",
  );
  first?.focus();
}

// Sign in: email and password for a bearer token; back to the page that asked for it. The
// workshop field appears when the server says the email and password open accounts in several
// workshops; a language picker chooses the dashboard's language before anyone is signed in.

import type { App, PageContext } from "../app";
import { ApiError } from "../api/errors";
import { safeNext } from "../auth";
import { errorBox } from "../components";
import { h, replace, uid } from "../dom";
import { LANGUAGES, LANGUAGE_NAMES, currentLanguage, t, tn } from "../i18n";

/** "Try again in N minutes" for a 429 with Retry-After (at least one minute), else null. */
export function retryText(err: unknown): string | null {
  if (!(err instanceof ApiError) || err.status !== 429 || err.retryAfterS === null) return null;
  const minutes = Math.max(1, Math.ceil(err.retryAfterS / 60));
  return tn("signin.retryAfter", minutes);
}

export function signInForm(
  app: App,
  opts: { email?: string; submitLabel?: string; onSignedIn: () => void },
): HTMLFormElement {
  const emailId = uid("email");
  const pwId = uid("password");
  const wsId = uid("workshop");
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
  const workshop = h("input", {
    id: wsId,
    name: "workshop",
    autocomplete: "organization",
    maxlength: "100",
    "aria-describedby": `${wsId}-hint`,
  });
  // Only asked for when the server needs it (409 workshop_required).
  const workshopField = h(
    "div",
    { class: "field", "data-testid": "workshop-field", hidden: true },
    h("label", { for: wsId }, t("signin.workshop")),
    workshop,
    h("p", { class: "hint", id: `${wsId}-hint` }, t("signin.workshopHint")),
  );
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const submit = h("button", { type: "submit", class: "btn btn-primary btn-wide" }, opts.submitLabel ?? t("signin.submit"));
  const form = h(
    "form",
    { class: "form signin-form", novalidate: false },
    h("div", { class: "field" }, h("label", { for: emailId }, t("signin.email")), email),
    h("div", { class: "field" }, h("label", { for: pwId }, t("signin.password")), password),
    workshopField,
    status,
    h("div", { class: "actions" }, submit),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    submit.disabled = true;
    replace(status, h("span", { class: "loading" }, t("signin.signingIn")));
    try {
      await app.api.signIn(email.value, password.value, workshopField.hidden ? undefined : workshop.value);
      replace(status);
      opts.onSignedIn();
    } catch (err) {
      const wait = retryText(err);
      if (wait !== null && err instanceof ApiError) {
        replace(
          status,
          h("div", { class: "msg msg-error", role: "alert", "data-code": err.code, "data-status": String(err.status) }, wait),
        );
      } else {
        replace(status, errorBox(err));
      }
      if (err instanceof ApiError && err.status === 409 && err.code === "workshop_required") {
        workshopField.hidden = false;
        workshop.required = true;
        workshop.focus();
      } else {
        password.select();
      }
    } finally {
      submit.disabled = false;
    }
  });
  return form;
}

/** The language picker of the sign-in page (the choice is kept in this browser). */
function languagePicker(app: App): HTMLElement {
  const id = uid("lang");
  const select = h(
    "select",
    { id, name: "language", "data-testid": "signin-language" },
    LANGUAGES.map((lang) => h("option", { value: lang, lang, selected: lang === currentLanguage() }, LANGUAGE_NAMES[lang])),
  );
  select.addEventListener("change", () => app.chooseStoredLanguage(select.value));
  return h("div", { class: "field language-picker" }, h("label", { for: id }, t("signin.language")), select);
}

export function renderSignIn(ctx: PageContext): void {
  const next = safeNext(ctx.query.get("next"));
  ctx.setTitle(t("signin.title"));
  const form = signInForm(ctx.app, {
    email: ctx.app.tokens.lastEmail(),
    onSignedIn: () => ctx.app.navigate(next, { replace: true }),
  });
  ctx.root.append(
    h(
      "section",
      { class: "signin-card card" },
      h("h1", { tabindex: "-1" }, t("signin.heading")),
      h("p", { class: "lead" }, t("signin.lead")),
      ctx.query.get("next") && safeNext(ctx.query.get("next")) !== "/vehicles"
        ? h("p", { class: "muted" }, t("signin.forPage"))
        : null,
      form,
      languagePicker(ctx.app),
    ),
  );
  const first = form.querySelector<HTMLInputElement>(
    ctx.app.tokens.lastEmail() ? "input[type=password]" : "input[type=email]",
  );
  first?.focus();
}

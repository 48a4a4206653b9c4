// The signed-in user's account: a new password; for an admin, the workshop's users
// (a password reset, access given back, every device signed out).

import type { PageContext } from "../app";
import type { TokenResponse, User } from "../api/types";
import { errorBox, loading, pageHeader } from "../components";
import { h, replace, uid } from "../dom";
import { dateTime } from "../format";
import { LANGUAGES, LANGUAGE_NAMES, isLanguage, t, type MessageKey } from "../i18n";
import { currentWorkshop, rememberAccount } from "../workshop";

const ROLE_WORDS: Record<string, MessageKey> = { admin: "account.role.admin", technician: "account.role.technician" };

function roleWords(role: string): string {
  const key = ROLE_WORDS[role];
  return key ? t(key) : role;
}

export async function renderAccount(ctx: PageContext): Promise<void> {
  ctx.setTitle(t("account.title"));
  const holder = h("div", null, loading());
  ctx.root.append(holder);
  const me = await ctx.app.api.json<User>("GET", "/api/v1/account", { signal: ctx.signal });
  replace(
    holder,
    pageHeader(t("account.title")),
    h("p", { class: "lead" }, t("account.signedIn", { email: me.email, role: roleWords(me.role) })),
    languageForm(ctx, me),
    passwordForm(ctx, me),
    me.role === "admin" ? await usersCard(ctx, me) : null,
  );
}

/** The user's own language: one of the three, or the workshop's default (null). */
function languageForm(ctx: PageContext, me: User): HTMLElement {
  const id = uid("lang");
  const token = ctx.app.tokens.get()?.token ?? "";
  const workshopLang = currentWorkshop(token)?.language ?? null;
  const own = me.language;
  const select = h(
    "select",
    { id, name: "language", "data-testid": "account-language" },
    h(
      "option",
      { value: "", selected: own === null },
      isLanguage(workshopLang)
        ? t("account.languageDefaultNamed", { language: LANGUAGE_NAMES[workshopLang] })
        : t("account.languageDefault"),
    ),
    LANGUAGES.map((lang) => h("option", { value: lang, lang, selected: own === lang }, LANGUAGE_NAMES[lang])),
  );
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const save = h("button", { type: "submit", class: "btn btn-primary" }, t("account.languageSave"));
  const form = h(
    "form",
    { class: "form card", "aria-labelledby": "lang-h", "data-testid": "language-form" },
    h("h2", { id: "lang-h" }, t("account.languageHeading")),
    h("div", { class: "field field-narrow" }, h("label", { for: id }, t("account.language")), select),
    h("p", { class: "hint" }, t("account.languageHint")),
    status,
    h("div", { class: "actions" }, save),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    save.disabled = true;
    replace(status, h("span", { class: "loading" }, t("common.saving")));
    try {
      const language = select.value === "" ? null : select.value;
      const user = await ctx.app.api.patch<User>("/api/v1/account", { json: { language }, signal: ctx.signal });
      rememberAccount(token, user);
      replace(status, h("span", { class: "ok" }, t("common.savedTick")));
      // The page (and the shell) are drawn again in the new language.
      ctx.app.applyLanguage();
    } catch (err) {
      replace(status, errorBox(err, t("common.notSaved")));
    } finally {
      save.disabled = false;
    }
  });
  return form;
}

function passwordForm(ctx: PageContext, me: User): HTMLElement {
  const ids = { current: uid("current"), next: uid("next"), again: uid("again") };
  const current = h("input", { id: ids.current, type: "password", autocomplete: "current-password", required: true });
  const next = h("input", { id: ids.next, type: "password", autocomplete: "new-password", required: true, minlength: "8" });
  const again = h("input", { id: ids.again, type: "password", autocomplete: "new-password", required: true });
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const save = h("button", { type: "submit", class: "btn btn-primary" }, t("account.changePassword"));
  const form = h(
    "form",
    { class: "form card", "aria-labelledby": "pw-h", "data-testid": "password-form" },
    h("h2", { id: "pw-h" }, t("signin.password")),
    h("div", { class: "field field-narrow" }, h("label", { for: ids.current }, t("account.current")), current),
    h("div", { class: "field field-narrow" }, h("label", { for: ids.next }, t("account.new")), next),
    h("div", { class: "field field-narrow" }, h("label", { for: ids.again }, t("account.again")), again),
    h("p", { class: "hint" }, t("account.othersOut")),
    status,
    h("div", { class: "actions" }, save),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    if (next.value !== again.value) {
      replace(status, h("span", { class: "error" }, t("account.differ")));
      again.focus();
      return;
    }
    save.disabled = true;
    replace(status, h("span", { class: "loading" }, t("common.saving")));
    try {
      const answer = await ctx.app.api.json<TokenResponse>("POST", "/api/v1/account/password", {
        json: { current_password: current.value, new_password: next.value },
        signal: ctx.signal,
      });
      ctx.app.tokens.set(me.email, answer.access_token, answer.expires_in);
      form.reset();
      replace(status, h("span", { class: "ok" }, `\u2714 ${t("account.changed")}`));
    } catch (err) {
      replace(status, errorBox(err, t("account.notChanged")));
    } finally {
      save.disabled = false;
    }
  });
  return form;
}

async function usersCard(ctx: PageContext, me: User): Promise<HTMLElement> {
  const api = ctx.app.api;
  const body = h("tbody");
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const act = async (label: string, path: string, json?: object): Promise<void> => {
    replace(status, h("span", { class: "loading" }, `${label}\u2026`));
    try {
      await api.json("POST", path, { json, signal: ctx.signal });
      replace(status, h("span", { class: "ok" }, `\u2714 ${t("account.done", { action: label })}`));
      await fill();
    } catch (err) {
      replace(status, errorBox(err, t("account.notDone", { action: label })));
    }
  };
  const row = (u: User): HTMLElement => {
    const pid = uid("pw");
    const pw = h("input", { id: pid, type: "password", autocomplete: "new-password", minlength: "8", placeholder: t("account.newPlaceholder") });
    const reset = h("button", { type: "button", class: "btn" }, t("account.setPassword"));
    reset.addEventListener("click", () => {
      if (pw.value) void act(t("account.newFor", { email: u.email }), `/api/v1/users/${u.id}/password`, { password: pw.value });
    });
    const others = u.id === me.id
      ? h("span", { class: "muted" }, t("account.you"))
      : u.disabled_at
        ? h("button", { type: "button", class: "btn", onclick: () => act(t("account.givenBack", { email: u.email }), `/api/v1/users/${u.id}/enable`) }, t("account.giveBack"))
        : h("button", { type: "button", class: "btn", onclick: () => act(t("account.signedOutEverywhere", { email: u.email }), `/api/v1/users/${u.id}/revoke-tokens`) }, t("account.signOutEverywhere"));
    return h(
      "tr",
      { "data-testid": `user-${u.id}` },
      h("td", null, u.email),
      h("td", null, roleWords(u.role)),
      h("td", null, u.disabled_at ? t("account.disabled", { when: dateTime(u.disabled_at) }) : t("account.active")),
      u.id === me.id
        ? h("td", { class: "muted" }, t("account.formAbove"))
        : h("td", null, h("label", { for: pid, class: "sr-only" }, t("account.newFor", { email: u.email })), pw, " ", reset),
      h("td", null, others),
    );
  };
  const fill = async (): Promise<void> => {
    const users = await api.json<User[]>("GET", "/api/v1/users", { signal: ctx.signal });
    replace(body, users.map(row));
  };
  await fill();
  return h(
    "section",
    { class: "card", "aria-labelledby": "users-h", "data-testid": "users-card" },
    h("h2", { id: "users-h" }, t("account.users")),
    h(
      "div",
      { class: "table-wrap" },
      h("table", { class: "table" },
        h("thead", null, h("tr", null, [t("account.emailCol"), t("account.role"), t("account.status"), t("signin.password"), ""].map((c) => h("th", { scope: "col" }, c)))),
        body),
    ),
    status,
  );
}

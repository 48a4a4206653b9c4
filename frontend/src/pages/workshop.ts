// The workshop's settings (admin): the name, address, time zone and logo its reports print,
// and where the live 3D rig is.

import type { PageContext } from "../app";
import type { Workshop } from "../api/types";
import { errorBox, facts, loading, pageHeader } from "../components";
import { h, replace, uid } from "../dom";
import { dateTime } from "../format";
import { loadWorkshop, rememberWorkshop, rigLink, workshopChanges } from "../workshop";
import { LANGUAGES, LANGUAGE_NAMES, isLanguage, t } from "../i18n";

/** The IANA time zones the browser knows, for the time zone field's suggestions. */
function timeZones(): string[] {
  const intl = Intl as unknown as { supportedValuesOf?: (key: string) => string[] };
  return intl.supportedValuesOf?.("timeZone") ?? [];
}

export async function renderWorkshop(ctx: PageContext): Promise<void> {
  ctx.setTitle(t("nav.workshop"));
  const api = ctx.app.api;
  const token = ctx.app.tokens.get()?.token ?? "";
  const holder = h("div", null, loading());
  ctx.root.append(holder);
  let workshop = await loadWorkshop(api, token, ctx.signal);

  const saved = (w: Workshop) => {
    workshop = w;
    rememberWorkshop(token, w);
  };
  const wsLang = workshop.language;
  replace(
    holder,
    pageHeader(t("ws.heading")),
    h("p", { class: "lead" }, t("ws.lead")),
    workshop.editable
      ? settingsForm(ctx, workshop, saved)
      : h(
          "section",
          { class: "card", "aria-labelledby": "ws-h", "data-testid": "workshop-readonly" },
          h("h2", { id: "ws-h" }, t("ws.reportSettings")),
          facts([
            [t("ws.name"), workshop.display_name ?? workshop.name],
            [t("ws.address"), workshop.address ?? "\u2013"],
            [t("ws.timeZone"), workshop.time_zone],
            [t("ws.language"), isLanguage(wsLang) ? LANGUAGE_NAMES[wsLang] : "\u2013"],
            [t("ws.logo"), workshop.has_logo ? t("ws.logoSet") : t("common.none")],
          ]),
          h("p", { class: "hint" }, t("ws.adminOnly")),
        ),
    workshop.editable ? logoCard(ctx, () => workshop, saved) : null,
    rigCard(workshop),
  );
}

function settingsForm(ctx: PageContext, workshop: Workshop, onSaved: (w: Workshop) => void): HTMLElement {
  const ids = { name: uid("name"), address: uid("address"), tz: uid("tz"), tzList: uid("tzs"), lang: uid("lang") };
  const lang = h(
    "select",
    { id: ids.lang, name: "language", "data-testid": "workshop-language" },
    LANGUAGES.map((l) => h("option", { value: l, lang: l, selected: workshop.language === l }, LANGUAGE_NAMES[l])),
  );
  const name = h("input", { id: ids.name, name: "display_name", maxlength: "100", value: workshop.display_name ?? "", placeholder: workshop.name });
  const address = h("textarea", { id: ids.address, name: "address", rows: "3", maxlength: "300" });
  address.value = workshop.address ?? "";
  const tz = h("input", { id: ids.tz, name: "time_zone", list: ids.tzList, value: workshop.time_zone, autocomplete: "off", spellcheck: "false" });
  const example = h("p", { class: "hint", "aria-live": "polite" });
  const showExample = () => {
    replace(example, t("ws.tzExample", { now: dateTime(new Date().toISOString()), tz: workshop.time_zone }));
  };
  showExample();
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const save = h("button", { type: "submit", class: "btn btn-primary" }, t("common.save"));
  const form = h(
    "form",
    { class: "form card", "aria-labelledby": "ws-h", "data-testid": "workshop-form" },
    h("h2", { id: "ws-h" }, t("ws.reportSettings")),
    h("div", { class: "field" }, h("label", { for: ids.name }, t("ws.name")), name,
      h("p", { class: "hint" }, t("ws.nameHint", { name: workshop.name }))),
    h("div", { class: "field" }, h("label", { for: ids.address }, t("ws.address")), address),
    h("div", { class: "field field-narrow" }, h("label", { for: ids.tz }, t("ws.timeZone")), tz,
      h("datalist", { id: ids.tzList }, timeZones().map((z) => h("option", { value: z }))), example),
    h("div", { class: "field field-narrow" }, h("label", { for: ids.lang }, t("ws.languageLabel")), lang,
      h("p", { class: "hint" }, t("ws.languageHint"))),
    status,
    h("div", { class: "actions" }, save),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const changes: Record<string, string | null> = workshopChanges(workshop, { display_name: name.value, address: address.value, time_zone: tz.value });
    if (lang.value !== workshop.language) changes.language = lang.value;
    if (Object.keys(changes).length === 0) {
      replace(status, h("span", { class: "muted" }, t("common.nothingChanged")));
      return;
    }
    save.disabled = true;
    replace(status, h("span", { class: "loading" }, t("common.saving")));
    try {
      workshop = await ctx.app.api.patch<Workshop>("/api/v1/workshop", { json: changes, signal: ctx.signal });
      onSaved(workshop);
      showExample();
      replace(status, h("span", { class: "ok" }, `\u2714 ${t("ws.saved")}`));
      // A new default language shows at once for whoever follows it.
      if ("language" in changes) ctx.app.applyLanguage();
    } catch (err) {
      replace(status, errorBox(err, t("common.notSaved")));
    } finally {
      save.disabled = false;
    }
  });
  return form;
}

function logoCard(ctx: PageContext, current: () => Workshop, onSaved: (w: Workshop) => void): HTMLElement {
  const api = ctx.app.api;
  const fid = uid("logo");
  const preview = h("div", { class: "logo-preview", "data-testid": "logo-preview" });
  const file = h("input", { id: fid, type: "file", accept: "image/png,.png" });
  const upload = h("button", { type: "submit", class: "btn btn-primary" }, t("ws.uploadLogo"));
  const remove = h("button", { type: "button", class: "btn" }, t("ws.removeLogo"));
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  let objectUrl: string | null = null;
  ctx.signal.addEventListener("abort", () => objectUrl && URL.revokeObjectURL(objectUrl));

  async function showLogo(): Promise<void> {
    if (objectUrl) URL.revokeObjectURL(objectUrl);
    objectUrl = null;
    remove.hidden = !current().has_logo;
    if (!current().has_logo) {
      replace(preview, h("p", { class: "empty" }, t("ws.noLogo")));
      return;
    }
    const { blob } = await api.download("/api/v1/workshop/logo", { signal: ctx.signal });
    objectUrl = URL.createObjectURL(blob);
    replace(preview, h("img", { src: objectUrl, alt: t("ws.logoAlt") }));
  }

  const form = h(
    "form",
    { class: "form card", "aria-labelledby": "logo-h", "data-testid": "logo-form" },
    h("h2", { id: "logo-h" }, t("ws.logo")),
    preview,
    h("div", { class: "field" }, h("label", { for: fid }, t("ws.logoFile")), file),
    status,
    h("div", { class: "actions" }, upload, remove),
  );
  const run = async (what: () => Promise<Workshop | null>, done: string, failed: string) => {
    upload.disabled = remove.disabled = true;
    replace(status, h("span", { class: "loading" }, t("common.saving")));
    try {
      const w = await what();
      onSaved(w ?? { ...current(), has_logo: false });
      await showLogo();
      replace(status, h("span", { class: "ok" }, `\u2714 ${done}`));
    } catch (err) {
      replace(status, errorBox(err, failed));
    } finally {
      upload.disabled = remove.disabled = false;
    }
  };
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    const chosen = file.files?.[0];
    if (!chosen) {
      replace(status, h("p", { class: "msg msg-error", role: "alert" }, t("ws.choosePng")));
      return;
    }
    const body = new FormData();
    body.append("file", chosen);
    void run(() => api.put<Workshop>("/api/v1/workshop/logo", { form: body, signal: ctx.signal }), t("ws.logoSaved"), t("ws.logoNotSaved"));
  });
  remove.addEventListener("click", () => {
    void run(async () => (await api.send("DELETE", "/api/v1/workshop/logo", { signal: ctx.signal }), null), t("ws.logoRemoved"), t("ws.logoNotRemoved"));
  });
  void showLogo().catch((err: unknown) => replace(preview, errorBox(err, t("ws.logoNotShown"))));
  return form;
}

function rigCard(workshop: Workshop): HTMLElement {
  const rig = workshop.live_rig;
  const link = rig ? rigLink(rig, window.location) : null;
  return h(
    "section",
    { class: "card", "aria-labelledby": "rig-h", "data-testid": "rig-card" },
    h("h2", { id: "rig-h" }, t("ws.rig")),
    !rig
      ? h("p", null, t("ws.rigOff"))
      : link?.url
        ? h("p", null, `${t("ws.rigSliders")} `,
            h("a", { href: link.url, target: "_blank", rel: "noopener external" }, t("ws.rigOpen")), ` (${link.url}).`)
        : h("p", null, link?.reason ?? ""),
  );
}

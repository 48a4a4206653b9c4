// Vehicles: search by VIN or registration, the last test's verdict per axle.

import type { PageContext } from "../app";
import { isAbort } from "../api/errors";
import type { VehiclePage } from "../api/types";
import { errorBox, loading, pageHeader, simulatedBadge, verdictBadge } from "../components";
import { h, replace, uid } from "../dom";
import { DASH, count, dateTime } from "../format";
import { t } from "../i18n";

const PAGE_SIZE = 25;

export function renderVehicles(ctx: PageContext): void {
  ctx.setTitle(t("vehicles.title"));
  let offset = Math.max(0, Number(ctx.query.get("offset") ?? 0) || 0);
  const inputId = uid("q");
  const input = h("input", {
    id: inputId,
    type: "search",
    name: "q",
    value: ctx.query.get("q") ?? "",
    placeholder: t("vehicles.placeholder"),
    autocomplete: "off",
    maxlength: "64",
    spellcheck: "false",
  });
  const results = h("div", { class: "results", "aria-live": "polite" });
  const form = h(
    "form",
    { class: "search-form", role: "search" },
    h("label", { for: inputId }, t("vehicles.searchLabel")),
    h("div", { class: "search-row" }, input, h("button", { type: "submit", class: "btn btn-primary" }, t("vehicles.search"))),
  );
  ctx.root.append(
    pageHeader(t("vehicles.title"), h("a", { class: "btn", href: "/upload" }, t("vehicles.uploadTest"))),
    form,
    results,
  );

  let seq = 0;
  let inflight: AbortController | null = null;
  async function load(): Promise<void> {
    const my = ++seq;
    inflight?.abort();
    inflight = new AbortController();
    const signal = AbortSignal.any([ctx.signal, inflight.signal]);
    const q = input.value.trim();
    ctx.app.setQuery({ q: q || null, offset: offset ? String(offset) : null });
    replace(results, loading(t("vehicles.searching")));
    try {
      const page = await ctx.app.api.get<VehiclePage>("/api/v1/vehicles", {
        query: { q: q || undefined, limit: PAGE_SIZE, offset },
        signal,
      });
      if (my !== seq) return;
      replace(results, table(page, q));
    } catch (err) {
      if (isAbort(err) || my !== seq) return;
      replace(results, errorBox(err, t("vehicles.searchFailed")));
    }
  }

  function table(page: VehiclePage, q: string): HTMLElement {
    if (page.items.length === 0) {
      return h(
        "p",
        { class: "empty" },
        q ? t("vehicles.noMatch", { q }) : t("vehicles.empty"),
      );
    }
    const from = page.offset + 1;
    const to = page.offset + page.items.length;
    const pager = h(
      "div",
      { class: "pager" },
      h("span", { class: "muted" }, t("vehicles.range", { from: count(from), to: count(to), total: count(page.total) })),
      h(
        "button",
        {
          type: "button",
          class: "btn",
          disabled: page.offset === 0,
          onclick: () => {
            offset = Math.max(0, offset - PAGE_SIZE);
            void load();
          },
        },
        t("vehicles.previous"),
      ),
      h(
        "button",
        {
          type: "button",
          class: "btn",
          disabled: to >= page.total,
          onclick: () => {
            offset += PAGE_SIZE;
            void load();
          },
        },
        t("vehicles.next"),
      ),
    );
    return h(
      "div",
      null,
      h(
        "div",
        { class: "table-wrap" },
        h(
          "table",
          { class: "table vehicles-table" },
          h("caption", { class: "sr-only" }, t("vehicles.caption")),
          h(
            "thead",
            null,
            h(
              "tr",
              null,
              h("th", { scope: "col" }, t("session.vehicle")),
              h("th", { scope: "col", class: "col-vin" }, t("common.vin")),
              h("th", { scope: "col" }, t("vehicles.lastTest")),
              h("th", { scope: "col" }, t("axle.front")),
              h("th", { scope: "col" }, t("axle.rear")),
            ),
          ),
          h(
            "tbody",
            null,
            page.items.map((v) => {
              const lt = v.last_test;
              const name = [v.make, v.model, v.year].filter(Boolean).join(" ");
              return h(
                "tr",
                { "data-vehicle-id": String(v.id) },
                h(
                  "td",
                  null,
                  h("a", { href: `/vehicles/${v.id}`, class: "strong-link nowrap" }, v.registration ?? v.vin),
                  name ? h("div", { class: "muted" }, name) : null,
                  v.registration ? h("div", { class: "mono small vin-inline" }, v.vin) : null,
                  v.vehicle_model_name ? h("div", { class: "muted small" }, t("vehicles.model", { name: v.vehicle_model_name })) : null,
                ),
                h("td", { class: "mono col-vin" }, v.vin),
                h(
                  "td",
                  null,
                  lt
                    ? [
                        h("a", { href: `/sessions/${lt.test_session_id}`, class: "nowrap" }, dateTime(lt.tested_at)),
                        lt.simulated ? [" ", simulatedBadge()] : null,
                      ]
                    : h("span", { class: "muted" }, t("vehicles.neverTested")),
                ),
                (["front", "rear"] as const).map((axle) => {
                  const av = lt?.axle_verdicts.find((a) => a.axle === axle);
                  return h("td", { "data-axle": axle }, av ? verdictBadge(av, { size: "s", testid: `list-verdict-${axle}` }) : DASH);
                }),
              );
            }),
          ),
        ),
      ),
      page.total > PAGE_SIZE ? pager : null,
    );
  }

  let timer: ReturnType<typeof setTimeout> | undefined;
  input.addEventListener("input", () => {
    clearTimeout(timer);
    timer = setTimeout(() => {
      offset = 0;
      void load();
    }, 300);
  });
  ctx.signal.addEventListener("abort", () => clearTimeout(timer));
  form.addEventListener("submit", (e) => {
    e.preventDefault();
    clearTimeout(timer);
    offset = 0;
    void load();
  });
  input.focus();
  void load();
}

// A vehicle: its details (vehicle model editable), test history as a table and a trend chart.

import type { PageContext } from "../app";
import type { HistoryPoint, Vehicle, VehicleDetail, VehicleModelInfo } from "../api/types";
import { TREND_STYLE, figure, trendChart, type ChartHandle } from "../charts";
import { errorBox, loading, pageHeader, simulatedBadge, verdictBadge } from "../components";
import { h, replace, uid } from "../dom";
import { WHEELS, count, dateTime, deg, plain, vehicleTitle, wheelName } from "../format";
import { t } from "../i18n";
import { gradeBounds, jointPlayLook } from "../grades";

type Editable = "registration" | "make" | "model" | "year" | "vehicle_model_name";

/** The fields that changed, as PATCH sends them (an emptied field is null). */
export function vehicleChanges(
  before: Pick<Vehicle, Editable>,
  form: Record<Editable, string>,
): Partial<Record<Editable, string | number | null>> {
  const out: Partial<Record<Editable, string | number | null>> = {};
  for (const key of Object.keys(form) as Editable[]) {
    const raw = form[key].trim();
    const value: string | number | null =
      raw === "" ? null : key === "year" ? Number(raw) : key === "registration" ? raw.toUpperCase() : raw;
    const old = before[key] ?? null;
    if (value !== old) out[key] = value;
  }
  return out;
}

export async function renderVehicle(ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  ctx.setTitle(t("vehicle.pageTitle", { id }));
  const body = h("div", null, loading());
  ctx.root.append(body);
  let chart: ChartHandle | null = null;
  ctx.signal.addEventListener("abort", () => chart?.destroy());

  const [vehicle, models] = await Promise.all([
    ctx.app.api.get<VehicleDetail>(`/api/v1/vehicles/${id}`, { signal: ctx.signal }),
    ctx.app.api.get<VehicleModelInfo[]>("/api/v1/vehicle-models", { signal: ctx.signal }).catch((err: unknown) => err),
  ]);
  ctx.setTitle(vehicle.registration ?? vehicle.vin);

  const header = pageHeader(
    vehicleTitle(vehicle),
    h(
      "div",
      { class: "header-actions" },
      vehicle.history.length
        ? h("a", { class: "btn", href: `/vehicles/${vehicle.id}/discrepancy` }, t("vehicle.checkModel"))
        : null,
      h("a", { class: "btn", href: `/upload?vin=${encodeURIComponent(vehicle.vin)}` }, t("vehicles.uploadTest")),
    ),
  );

  const form = detailsForm(ctx, vehicle, models, (fresh) => {
    Object.assign(vehicle, fresh);
    replace(header.querySelector("h1")!, vehicleTitle(vehicle));
  });

  const history = vehicle.history;
  const { fig, box } = figure(
    t("vehicle.trendCaption", {
      bounds: gradeBounds().map((b) => plain(b)).join("/"),
      lines: WHEELS.map((w) => `${w} ${t(TREND_STYLE[w].words)}`).join("; "),
    }),
    t("vehicle.trendSummary", { n: count(history.length) }),
  );

  replace(
    body,
    header,
    h(
      "div",
      { class: "two-col" },
      h("section", { class: "card", "aria-labelledby": "details-h" }, h("h2", { id: "details-h" }, t("vehicle.details")), form),
      h(
        "section",
        { class: "card", "aria-labelledby": "sessions-h" },
        h("h2", { id: "sessions-h" }, t("vehicle.sessions")),
        sessionList(vehicle, history),
      ),
    ),
    h(
      "section",
      { class: "card", "aria-labelledby": "trend-h" },
      h("h2", { id: "trend-h" }, t("vehicle.trend")),
      history.some((p) => p.phi_min_deg !== null) ? fig : h("p", { class: "empty" }, history.length ? t("vehicle.noPhaseTests") : t("vehicle.noTests")),
    ),
    h(
      "section",
      { class: "card", "aria-labelledby": "history-h" },
      h("h2", { id: "history-h" }, t("vehicle.history")),
      history.length ? historyTable(history) : h("p", { class: "empty" }, t("vehicle.noTests")),
    ),
  );
  if (history.some((p) => p.phi_min_deg !== null)) chart = trendChart(box, history);
}

function sessionList(vehicle: VehicleDetail, history: HistoryPoint[]): HTMLElement {
  if (vehicle.test_sessions.length === 0) return h("p", { class: "empty" }, t("vehicle.noSessions"));
  const sorted = [...vehicle.test_sessions].sort((a, b) => b.started_at.localeCompare(a.started_at));
  return h(
    "ul",
    { class: "session-list" },
    sorted.map((s) => {
      const pts = history.filter((p) => p.test_session_id === s.id);
      const simulated = pts.some((p) => p.simulated);
      const wheels = [...new Set(pts.map((p) => p.wheel))].sort().join(", ");
      return h(
        "li",
        null,
        h("a", { href: `/sessions/${s.id}`, class: "strong-link" }, dateTime(s.started_at)),
        wheels ? h("span", { class: "muted" }, ` \u00b7 ${wheels}`) : null,
        s.odometer_km !== null ? h("span", { class: "muted" }, ` \u00b7 ${count(s.odometer_km)}\u00a0km`) : null,
        simulated ? [" ", simulatedBadge()] : null,
      );
    }),
  );
}

function historyTable(history: HistoryPoint[]): HTMLElement {
  const rows = [...history].reverse();
  return h(
    "div",
    { class: "table-wrap" },
    h(
      "table",
      { class: "table history-table" },
      h(
        "thead",
        null,
        h(
          "tr",
          null,
          [t("session.tested"), t("common.wheel"), "\u03a6min", t("session.verdictCol"), ""].map((c) => h("th", { scope: "col" }, c)),
        ),
      ),
      rows.map((p) =>
        // One body per measurement: its friction note, if any, on a line of its own below.
        h(
          "tbody",
          { class: "history-item" },
          h(
            "tr",
            null,
            h("td", null, h("a", { href: `/sessions/${p.test_session_id}` }, h("time", { datetime: p.tested_at }, dateTime(p.tested_at)))),
            h("td", null, h("abbr", { title: wheelName(p.wheel) }, p.wheel)),
            p.phi_min_deg === null
              ? // A joint-play test (lateral mode): its condition where Phi_min would be.
                h("td", { "data-testid": "joint-play-point" }, t("vehicle.jointPlayTest", { condition: jointPlayLook(p.joint_play_condition ?? null).words }))
              : h("td", { class: "num strong" }, deg(p.phi_min_deg)),
            h("td", null, verdictBadge({ severity: p.verdict_severity, headline: p.verdict_headline }, { size: "s", testid: "history-verdict" })),
            h("td", null, p.simulated ? simulatedBadge() : null),
          ),
          p.joint_play_warning
            ? h(
                "tr",
                { class: "history-note" },
                h("td", { colspan: "5" }, h("span", { "aria-hidden": "true" }, "\u26a0 "), `${p.joint_play_warning}.`),
              )
            : null,
          p.friction_warning
            ? h(
                "tr",
                { class: "history-note" },
                h("td", { colspan: "5" }, h("span", { "aria-hidden": "true" }, "\u26a0 "), `${t("friction.label")} ${p.friction_warning}.`),
              )
            : null,
        ),
      ),
    ),
  );
}

function detailsForm(
  ctx: PageContext,
  vehicle: VehicleDetail,
  models: VehicleModelInfo[] | unknown,
  onSaved: (v: Vehicle) => void,
): HTMLElement {
  const ids = { registration: uid("reg"), make: uid("make"), model: uid("model"), year: uid("year"), vm: uid("vm") };
  const input = (id: string, value: string | number | null, attrs: Record<string, unknown> = {}) =>
    h("input", { id, value: value === null ? "" : String(value), ...attrs });
  const reg = input(ids.registration, vehicle.registration, { maxlength: "16", autocomplete: "off" });
  const make = input(ids.make, vehicle.make, { maxlength: "64" });
  const model = input(ids.model, vehicle.model, { maxlength: "64" });
  const year = input(ids.year, vehicle.year, { type: "number", min: "1886", max: "2100", inputmode: "numeric" });
  const select = h("select", { id: ids.vm, name: "vehicle_model_name" });
  const list = Array.isArray(models) ? (models as VehicleModelInfo[]) : [];
  select.append(h("option", { value: "" }, `\u2014 ${t("vehicle.noModelOption")} \u2014`));
  for (const m of list) {
    select.append(h("option", { value: m.name, selected: m.name === vehicle.vehicle_model_name }, `${m.name} \u2014 ${m.description}`));
  }
  if (vehicle.vehicle_model_name && !list.some((m) => m.name === vehicle.vehicle_model_name)) {
    select.append(h("option", { value: vehicle.vehicle_model_name, selected: true }, t("vehicle.unknownModel", { name: vehicle.vehicle_model_name })));
  }
  select.value = vehicle.vehicle_model_name ?? "";
  const status = h("div", { class: "form-status", "aria-live": "polite" });
  const save = h("button", { type: "submit", class: "btn btn-primary" }, t("common.save"));
  const form = h(
    "form",
    { class: "form" },
    h("div", { class: "field" }, h("span", { class: "label" }, t("common.vin")), h("span", { class: "mono value" }, vehicle.vin)),
    h("div", { class: "field" }, h("label", { for: ids.vm }, t("common.vehicleModel")), select,
      h("p", { class: "hint" }, t("vehicle.modelHint"))),
    h("div", { class: "field-row" },
      h("div", { class: "field" }, h("label", { for: ids.registration }, t("vehicle.registration")), reg),
      h("div", { class: "field" }, h("label", { for: ids.year }, t("vehicle.year")), year)),
    h("div", { class: "field-row" },
      h("div", { class: "field" }, h("label", { for: ids.make }, t("vehicle.make")), make),
      h("div", { class: "field" }, h("label", { for: ids.model }, t("vehicle.model")), model)),
    Array.isArray(models) ? null : errorBox(models, t("vehicle.modelsUnreadable")),
    status,
    h("div", { class: "actions" }, save),
  );
  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const changes = vehicleChanges(vehicle, {
      registration: reg.value,
      make: make.value,
      model: model.value,
      year: year.value,
      vehicle_model_name: select.value,
    });
    if (Object.keys(changes).length === 0) {
      replace(status, h("span", { class: "muted" }, t("common.nothingChanged")));
      return;
    }
    save.disabled = true;
    replace(status, h("span", { class: "loading" }, t("common.saving")));
    try {
      const fresh = await ctx.app.api.patch<Vehicle>(`/api/v1/vehicles/${vehicle.id}`, { json: changes, signal: ctx.signal });
      onSaved(fresh);
      replace(status, h("span", { class: "ok" }, t("common.savedTick")));
    } catch (err) {
      replace(status, errorBox(err, t("common.notSaved")));
    } finally {
      save.disabled = false;
    }
  });
  return form;
}

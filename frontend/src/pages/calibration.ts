// Calibration: Phi_min(theta1) of a vehicle model, linear and non-linear, and a Phi_min inverted.

import type { PageContext } from "../app";
import { isAbort } from "../api/errors";
import type { CalibrationCurve, VehicleModelInfo } from "../api/types";
import { describeInversion, invert, risingPart, type Inversion } from "../calibration";
import { CALIBRATION_STYLE, calibrationChart, figure, type CalibrationMarker, type ChartHandle } from "../charts";
import { errorBox, gradeBadge, loading, pageHeader } from "../components";
import { h, replace, uid } from "../dom";
import { DASH, deg, num } from "../format";
import { gradeOf } from "../grades";
import { t } from "../i18n";

export async function renderCalibration(ctx: PageContext): Promise<void> {
  ctx.setTitle(t("nav.calibration"));
  const api = ctx.app.api;
  ctx.root.append(pageHeader(t("cal.heading")));
  const holder = h("div", null, loading(t("common.loadingModels")));
  ctx.root.append(holder);
  const all = await api.get<VehicleModelInfo[]>("/api/v1/vehicle-models", { signal: ctx.signal });
  const models = all.filter((m) => m.kind === "quarter-car");

  const vmId = uid("vm");
  const phiId = uid("phi");
  const vm = h("select", { id: vmId }, models.map((m) => h("option", { value: m.name }, `${m.name} \u2014 ${m.description}`)));
  const preset = ctx.query.get("vehicle");
  if (preset && models.some((m) => m.name === preset)) vm.value = preset;
  const phi = h("input", {
    id: phiId,
    type: "number",
    step: "0.1",
    min: "0",
    max: "180",
    value: ctx.query.get("phi") ?? "45",
    inputmode: "decimal",
    class: "input-big",
  });
  const answer = h("div", { class: "inversion", "aria-live": "polite", "data-testid": "inversion" });
  const chartArea = h("div", null);
  const table = h("div", null);
  replace(
    holder,
    h(
      "div",
      { class: "card form cal-controls" },
      h(
        "div",
        { class: "field-row" },
        h("div", { class: "field" }, h("label", { for: vmId }, t("common.vehicleModel")), vm),
        h(
          "div",
          { class: "field field-narrow" },
          h("label", { for: phiId }, t("cal.measuredPhi")),
          phi,
        ),
      ),
      answer,
    ),
    chartArea,
    table,
  );

  let curves: CalibrationCurve[] = [];
  let chart: ChartHandle | null = null;
  ctx.signal.addEventListener("abort", () => chart?.destroy());
  const marker: CalibrationMarker = { phi: null, thetas: [] };

  function update(): void {
    const value = phi.value.trim() === "" ? NaN : Number(phi.value);
    ctx.app.setQuery({ vehicle: vm.value, phi: phi.value.trim() || null });
    marker.phi = Number.isFinite(value) ? value : null;
    marker.thetas = [];
    if (!curves.length) return;
    if (!Number.isFinite(value)) {
      replace(answer, h("p", { class: "muted" }, t("cal.enterPhi")));
      chart?.redraw();
      return;
    }
    const rows = curves.map((c) => ({ c, inv: invert(c.points, value) }));
    for (const { c, inv } of rows) {
      if (inv.kind === "inside") marker.thetas.push({ theta1: inv.theta1, color: CALIBRATION_STYLE[c.model].color });
    }
    replace(
      answer,
      h(
        "div",
        { class: "inversion-head" },
        h("span", { class: "big-inline" }, deg(value)),
        gradeBadge(gradeOf(value), { size: "m" }),
      ),
      h(
        "ul",
        { class: "inversion-list" },
        rows.map(({ c, inv }) => inversionItem(c, inv)),
      ),
    );
    chart?.redraw();
  }

  function inversionItem(c: CalibrationCurve, inv: Inversion): HTMLElement {
    const st = CALIBRATION_STYLE[c.model];
    return h(
      "li",
      { class: inv.kind === "inside" ? "inv-in" : "inv-out", "data-model": c.model },
      h("span", { class: "swatch", style: `background:${st.color}`, "aria-hidden": "true" }),
      h("strong", null, `${t(st.label)}: `),
      h("span", { class: "inv-value" }, describeInversion(inv)),
    );
  }

  let seq = 0;
  async function load(): Promise<void> {
    const my = ++seq;
    chart?.destroy();
    chart = null;
    curves = [];
    replace(chartArea, h("div", { class: "card" }, loading(t("cal.computing"))));
    replace(table);
    replace(answer);
    try {
      const name = encodeURIComponent(vm.value);
      const got = await Promise.all(
        (["nonlinear", "linear"] as const).map((model) =>
          api.get<CalibrationCurve>(`/api/v1/vehicle-models/${name}/calibration`, { query: { model }, signal: ctx.signal }),
        ),
      );
      if (my !== seq) return;
      curves = got;
      const { fig, box } = figure(
        t("cal.caption"),
        t("cal.summary", { name: vm.value }),
      );
      replace(chartArea, h("section", { class: "card", "aria-labelledby": "cal-h" }, h("h2", { id: "cal-h" }, vm.value), fig));
      chart = calibrationChart(box, curves, () => marker);
      replace(table, pointsTable(curves));
      update();
    } catch (err) {
      if (isAbort(err) || my !== seq) return;
      replace(chartArea, errorBox(err, t("cal.failed")));
    }
  }

  vm.addEventListener("change", () => void load());
  phi.addEventListener("input", update);
  await load();
}

function pointsTable(curves: CalibrationCurve[]): HTMLElement {
  const nl = curves.find((c) => c.model === "nonlinear");
  const lin = curves.find((c) => c.model === "linear");
  const base = nl ?? lin!;
  const rising = new Map(curves.map((c) => [c.model, new Set(risingPart(c.points).theta1)]));
  const at = (c: CalibrationCurve | undefined, i: number) => c?.points[i];
  let setting = 0;
  return h(
    "section",
    { class: "card", "aria-labelledby": "points-h" },
    h("h2", { id: "points-h" }, t("cal.points")),
    h("p", { class: "hint" }, t("cal.pointsHint")),
    h(
      "div",
      { class: "table-wrap" },
      h(
        "table",
        { class: "table table-compact" },
        h(
          "thead",
          null,
          h(
            "tr",
            null,
            [t("cal.setting"), t("cal.damperScale"), "\u03b81", t("cal.phiNonlinear"), t("cal.phiLinear")].map((c) => h("th", { scope: "col" }, c)),
          ),
        ),
        h(
          "tbody",
          null,
          base.points.map((p, i) => {
            if (p.in_table) setting += 1;
            const cell = (c: CalibrationCurve | undefined) => {
              const q = at(c, i);
              if (!q || q.phi_min_deg === null) return h("td", { class: "num" }, DASH);
              const up = c && rising.get(c.model)?.has(q.theta1);
              return h(
                "td",
                { class: "num" },
                deg(q.phi_min_deg),
                up ? h("span", { title: t("cal.onRising"), "aria-label": t("cal.rising") }, " \u2191") : null,
                q.band_edge ? h("span", { class: "muted small" }, ` ${t("cal.bandEdge")}`) : null,
              );
            };
            return h(
              "tr",
              { class: p.in_table ? "" : "muted" },
              h("td", null, p.in_table ? String(setting) : t("cal.extension")),
              h("td", { class: "num" }, num(p.damper_scale, 3)),
              h("td", { class: "num" }, num(p.theta1, 3)),
              cell(nl),
              cell(lin),
            );
          }),
        ),
      ),
    ),
    h(
      "p",
      { class: "muted small" },
      curves
        .map((c) => {
          const th = c.theta1_at_phi_min_deg;
          return t("cal.thetaAt", {
            model: t(CALIBRATION_STYLE[c.model].label),
            a: num(th["30"] ?? null, 3),
            b: num(th["60"] ?? null, 3),
            c: num(th["90"] ?? null, 3),
          });
        })
        .join(" "),
    ),
  );
}

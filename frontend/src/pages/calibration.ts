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

export async function renderCalibration(ctx: PageContext): Promise<void> {
  ctx.setTitle("Calibration");
  const api = ctx.app.api;
  ctx.root.append(pageHeader("Calibration curves"));
  const holder = h("div", null, loading("Loading the vehicle models\u2026"));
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
        h("div", { class: "field" }, h("label", { for: vmId }, "Vehicle model"), vm),
        h(
          "div",
          { class: "field field-narrow" },
          h("label", { for: phiId }, "Measured \u03a6min (\u00b0)"),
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
      replace(answer, h("p", { class: "muted" }, "Enter a \u03a6min to read \u03b81 off the curves."));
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
      h("strong", null, `${st.label}: `),
      h("span", { class: "inv-value" }, describeInversion(inv)),
    );
  }

  let seq = 0;
  async function load(): Promise<void> {
    const my = ++seq;
    chart?.destroy();
    chart = null;
    curves = [];
    replace(chartArea, h("div", { class: "card" }, loading("Computing the calibration curves (the non-linear one simulates each damper setting)\u2026")));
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
        "\u03a6min against \u03b81: non-linear model (solid), linear model (dashed). The dashed black line is the chosen \u03a6min; the dots are its \u03b81 on each curve.",
        `Calibration curves of ${vm.value}`,
      );
      replace(chartArea, h("section", { class: "card", "aria-labelledby": "cal-h" }, h("h2", { id: "cal-h" }, vm.value), fig));
      chart = calibrationChart(box, curves, () => marker);
      replace(table, pointsTable(curves));
      update();
    } catch (err) {
      if (isAbort(err) || my !== seq) return;
      replace(chartArea, errorBox(err, "The calibration curves could not be computed"));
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
    h("h2", { id: "points-h" }, "Curve points"),
    h(
      "p",
      { class: "hint" },
      "Settings are the damper table's rows; the other points extend the curve. Only the rising part (\u2191) is used to invert; band-edge minima are not.",
    ),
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
            ["Setting", "Damper scale", "\u03b81", "\u03a6min non-linear", "\u03a6min linear"].map((t) => h("th", { scope: "col" }, t)),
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
                up ? h("span", { title: "on the rising part", "aria-label": "rising part" }, " \u2191") : null,
                q.band_edge ? h("span", { class: "muted small" }, " band edge") : null,
              );
            };
            return h(
              "tr",
              { class: p.in_table ? "" : "muted" },
              h("td", null, p.in_table ? String(setting) : "extension"),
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
          const t = c.theta1_at_phi_min_deg;
          return `${CALIBRATION_STYLE[c.model].label}: \u03b81 at 30\u00b0 ${num(t["30"] ?? null, 3)}, at 60\u00b0 ${num(t["60"] ?? null, 3)}, at 90\u00b0 ${num(t["90"] ?? null, 3)}.`;
        })
        .join(" "),
    ),
  );
}

// Model check: which physical effect a vehicle's model misses on its recordings (a discrepancy run).

import type { PageContext } from "../app";
import { isAbort } from "../api/errors";
import {
  DISCREPANCY_EFFECTS,
  type DiscrepancyEffect,
  type DiscrepancyRequest,
  type DiscrepancyResult,
  type DiscrepancyRun,
  type DiscrepancyStep,
  type HistoryPoint,
  type VehicleDetail,
  type VehicleModelInfo,
} from "../api/types";
import { comparisonChart, figure, type ChartHandle } from "../charts";
import { jointPlayLook } from "../grades";
import { errorBox, facts, loading, pageHeader, progressBar, simulatedBadge } from "../components";
import { h, replace, uid, type Child } from "../dom";
import { sleep } from "../jobs";
import { count, dateTime, deg, num, pct, precise, vehicleTitle, wheelName } from "../format";
import { effectName, isEffect } from "./simulate";
import { currentLanguage, t, tn, type MessageKey } from "../i18n";

/** The measurement ids checked by default: the newest `n` tests. */
export function defaultSelection(history: readonly HistoryPoint[], n = 3): number[] {
  return [...history]
    .sort((a, b) => b.tested_at.localeCompare(a.tested_at) || b.measurement_id - a.measurement_id)
    .slice(0, n)
    .map((p) => p.measurement_id);
}

export function discrepancyRequest(
  ids: readonly number[],
  model: "linear" | "nonlinear",
  without: readonly DiscrepancyEffect[],
): DiscrepancyRequest {
  return { measurement_ids: [...ids], base: { model, without: [...without] } };
}

/** What a listed test found: its Phi_min, or a joint-play test's condition. */
export function testSummary(p: HistoryPoint): string {
  if (p.test_kind === "joint_play") {
    const words = jointPlayLook(p.joint_play_condition ?? null).words;
    // Inside a sentence: lower case, except German nouns.
    const inline = currentLanguage() === "de" ? words : words.toLocaleLowerCase(currentLanguage());
    return t("disc.jointPlayTest", { condition: inline });
  }
  return `\u03a6min ${deg(p.phi_min_deg)}`;
}

/** Candidates of the lateral workflow (a MacPherson corner model), not engine effects. */
const CANDIDATE_LABELS: Record<string, MessageKey> = {
  joint_backlash: "disc.candidate.joint_backlash",
  channel_delay: "disc.candidate.channel_delay",
  mains_interference: "disc.candidate.mains_interference",
};

/** The joints of a MacPherson corner model, as the technician checks them. */
export const JOINT_LABELS: Record<string, MessageKey> = {
  ball_joint: "joint.ball_joint",
  bush: "joint.bush",
  top_mount: "joint.top_mount",
};

export function jointLabel(joint: string): string {
  const key = JOINT_LABELS[joint];
  return key ? t(key) : joint.replace(/_/g, " ");
}

export function effectLabel(effect: string): string {
  if (isEffect(effect)) return effectName(effect);
  const key = CANDIDATE_LABELS[effect];
  return key ? t(key) : effect.replace(/_/g, " ");
}

/** An effect's label inside a sentence ("sliding (Coulomb) friction of the suspension"). */
function effectWords(effect: string): string {
  const label = effectLabel(effect);
  // German nouns keep their capital inside a sentence.
  if (currentLanguage() === "de") return label;
  return label.charAt(0).toLowerCase() + label.slice(1);
}

/** Where a named effect sits: "at the ball joint (…)", and the joints that fit as well. */
export function stepWhere(step: DiscrepancyStep): string | null {
  if (!step.joint) return null;
  const also = (step.alternatives ?? []).map(jointLabel);
  const at = t("disc.atJoint", { joint: jointLabel(step.joint) });
  return also.length ? `${at}; ${t("disc.alsoFits", { joints: also.join(t("disc.or")) })}` : at;
}

/** Per named joint: "ball joint …: gap 0.96 ± 0.03 mm, restitution 0.60 ± 0.20 (…)". */
export function jointPlay(res: DiscrepancyResult): string[] {
  return (res.named_joints ?? []).map((joint) => {
    const gap = res.parameters[`${joint}_gap_mm`];
    const e = res.parameters[`${joint}_restitution`];
    const parts = [
      gap ? t("disc.gap", { value: num(gap.value, 2), sigma: num(gap.uncertainty, 2) }) : null,
      e ? `${t("disc.restitution", { value: num(e.value, 2), sigma: num(e.uncertainty, 2) })}${e.note ? ` (${e.note})` : ""}` : null,
    ].filter((x): x is string => x !== null);
    return `${capitalise(jointLabel(joint))}: ${parts.join(", ")}`;
  });
}

/** A lateral run (MacPherson corner model, W_y curves); older results have no `workflow`. */
export function isLateral(res: DiscrepancyResult): boolean {
  return res.workflow === "lateral";
}

/** A step's fitted parameters as "name = value ± sigma unit" lines. */
export function stepParams(step: DiscrepancyStep, parameters: DiscrepancyResult["parameters"] = {}): string[] {
  return Object.entries(step.params).map(([key, value]) => {
    const sigma = step.uncertainty[key];
    const unit = parameters[key]?.unit ?? "";
    const note = parameters[key]?.note;
    const sig = (x: number) => (Math.abs(x) >= 1000 || (Math.abs(x) < 0.01 && x !== 0) ? precise(x) : num(x, 3));
    return `${key} = ${sig(value)}${sigma !== undefined ? ` \u00b1 ${sig(sigma)}` : ""}${unit && unit !== "1" ? ` ${unit}` : ""}${note ? ` (${note})` : ""}`;
  });
}

const FEATURE_AXES: Record<string, { label: MessageKey | null; text?: string; unit: string }> = {
  phi: { label: "chart.axisPhase", unit: "deg" },
  phi_m: { label: "disc.axisPhiM", unit: "deg" },
  dyn_stiffness: { label: null, text: "|F_dz/\u03b6| (N/m)", unit: "N/m" },
  harmonic2: { label: "disc.axisHarmonic2", unit: "fraction" },
  harmonic3: { label: "disc.axisHarmonic3", unit: "fraction" },
  contact_loss: { label: "disc.axisContactLoss", unit: "fraction" },
  w_y: { label: "chart.axisWy", unit: "1" },
};

const RUN_STATUS: Record<string, MessageKey> = {
  queued: "disc.status.queued",
  running: "disc.status.running",
  done: "disc.status.done",
  failed: "disc.status.failed",
  unknown: "disc.status.unknown",
};

function runStatus(status: string): string {
  const key = RUN_STATUS[status];
  return key ? t(key) : capitalise(status);
}

function capitalise(s: string): string {
  return s ? s[0]!.toUpperCase() + s.slice(1) : s;
}

/** The result's sentence with the named effects in words, not their ids ("sliding_friction"). */
export function resultHeadline(res: Pick<DiscrepancyResult, "message" | "named_effects">): string {
  let text = res.message;
  for (const effect of res.named_effects) {
    text = text.replace(new RegExp(`\\b${effect}\\b`, "g"), effectWords(effect));
  }
  return capitalise(text);
}

/** How many of the "where" differences show before the rest are opened. */
export const WHERE_SHOWN = 5;

/** The "where" differences, the most significant first: the first few, and the rest. */
export function rankWhere<T extends { significance: number }>(items: readonly T[], shown = WHERE_SHOWN): { top: T[]; rest: T[] } {
  const ranked = [...items].sort((a, b) => b.significance - a.significance);
  return { top: ranked.slice(0, shown), rest: ranked.slice(shown) };
}

/**
 * The change of BIC when a step's effect is added (negative: the model got better), as the CLI
 * prints it too: "-118". score_delta is the drop, BIC(without) - BIC(with).
 */
export function bicChange(scoreDelta: number): string {
  const change = -scoreDelta;
  return `${change > 0 ? "+" : change < 0 ? "\u2212" : ""}${num(Math.abs(change), 0)}`;
}

export async function renderDiscrepancy(ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  const api = ctx.app.api;
  ctx.setTitle(t("disc.pageTitle", { vehicle: id }));
  const holder = h("div", null, loading());
  ctx.root.append(holder);
  const vehicle = await api.get<VehicleDetail>(`/api/v1/vehicles/${id}`, { signal: ctx.signal });
  ctx.setTitle(t("disc.title", { vehicle: vehicle.registration ?? vehicle.vin }));
  const charts: ChartHandle[] = [];
  ctx.signal.addEventListener("abort", () => charts.forEach((c) => c.destroy()));

  // The model's kind decides the workflow: a MacPherson corner model compares W_y and has
  // no quarter-car base options. Unknown (list unavailable): the options stay.
  const models = vehicle.vehicle_model_name
    ? await api.get<VehicleModelInfo[]>("/api/v1/vehicle-models", { signal: ctx.signal }).catch((err: unknown) => {
        if (isAbort(err)) throw err;
        return [] as VehicleModelInfo[];
      })
    : [];
  const corner = models.find((m) => m.name === vehicle.vehicle_model_name)?.kind === "macpherson-front";
  const history = [...vehicle.history].sort((a, b) => b.tested_at.localeCompare(a.tested_at));
  const chosen = new Set(defaultSelection(history));
  const boxes = new Map<number, HTMLInputElement>();
  const list = history.length
    ? h("ul", { class: "check-list" }, history.map((p) => {
        const bid = uid("m");
        const box = h("input", { type: "checkbox", id: bid, value: String(p.measurement_id), checked: chosen.has(p.measurement_id) });
        boxes.set(p.measurement_id, box);
        return h("li", { class: "choice" }, box, h("label", { for: bid },
          h("time", { datetime: p.tested_at }, dateTime(p.tested_at)),
          ` \u00b7 ${p.wheel} (${wheelName(p.wheel)}) \u00b7 ${testSummary(p)} \u00b7 #${p.measurement_id} `,
          p.simulated ? simulatedBadge() : null));
      }))
    : h("p", { class: "empty" }, t("disc.noTests"));

  const mid = uid("base");
  const model = h("select", { id: mid, name: "model" },
    h("option", { value: "nonlinear", selected: true }, t("model.nonlinear")),
    h("option", { value: "linear" }, t("model.linear")));
  const withoutBoxes = new Map<DiscrepancyEffect, HTMLInputElement>();
  const withoutList = h("div", { class: "checks" }, DISCREPANCY_EFFECTS.map((e) => {
    const wid = uid(e);
    const box = h("input", { type: "checkbox", id: wid, value: e });
    withoutBoxes.set(e, box);
    return h("div", { class: "choice" }, box, h("label", { for: wid }, effectLabel(e)));
  }));
  const syncModel = () => {
    const linear = model.value === "linear";
    for (const box of withoutBoxes.values()) box.disabled = linear;
  };
  model.addEventListener("change", syncModel);
  const run = h("button", { type: "submit", class: "btn btn-primary btn-wide", disabled: history.length === 0 }, t("disc.run"));
  const status = h("div", { "aria-live": "polite" });
  const out = h("div", { class: "discrepancy-result", "data-testid": "discrepancy-result" });

  const baseOptions = corner
    ? [h("p", { class: "hint", "data-testid": "corner-model-hint" },
        t("disc.cornerHint"))]
    : [h("div", { class: "field field-narrow" }, h("label", { for: mid }, t("disc.baseModel")), model),
       h("fieldset", null, h("legend", null, t("disc.removed")), withoutList,
         h("p", { class: "hint" }, t("disc.removedHint")))];
  const form = h("form", { class: "form card" },
    h("fieldset", null, h("legend", null, t("disc.tests")), list),
    ...baseOptions,
    status,
    h("div", { class: "actions" }, run));

  const earlier = h("section", { class: "card", "aria-labelledby": "earlier-h", "data-testid": "earlier-runs" });
  replace(holder,
    pageHeader(t("disc.title", { vehicle: vehicleTitle(vehicle) }), h("a", { class: "btn", href: `/vehicles/${id}` }, t("disc.back"))),
    facts([[t("common.vehicleModel"), vehicle.vehicle_model_name ?? t("common.none")]], "facts facts-inline"),
    form, out, earlier);

  /** The vehicle's stored runs, newest first; a finished one opens above on "Show". */
  async function listEarlier(): Promise<void> {
    const runs = await api.get<DiscrepancyRun[]>("/api/v1/discrepancy-runs", { query: { vehicle_id: id }, signal: ctx.signal });
    const rows = [...runs].reverse().map((r) => {
      const show = r.status === "done" && r.result
        ? h("button", { type: "button", class: "btn btn-small", "aria-label": t("disc.showN", { id: r.id }) }, t("disc.show"))
        : null;
      show?.addEventListener("click", () => {
        charts.splice(0).forEach((c) => c.destroy());
        showResult(r.result!);
        out.scrollIntoView({ block: "start" });
      });
      return h("tr", { "data-run": String(r.id) },
        h("td", null, h("time", { datetime: r.created_at }, dateTime(r.created_at))),
        h("td", { class: "num" }, String((r.request.measurement_ids as unknown[] | undefined)?.length ?? "")),
        h("td", null, r.result ? resultHeadline(r.result) : r.status === "failed" ? t("disc.failedRun", { error: r.error ?? t("common.unknownError") }) : `${runStatus(r.status)}\u2026`),
        h("td", { class: "num" }, r.result ? `${num(r.result.gap_before, 2)} \u2192 ${num(r.result.gap_after, 2)}` : "\u2013"),
        h("td", null, show));
    });
    replace(earlier, h("h2", { id: "earlier-h" }, t("disc.earlier")), rows.length
      ? h("div", { class: "table-wrap" }, h("table", { class: "table" },
          h("thead", null, h("tr", null, [t("disc.when"), t("disc.testsCol"), t("sim.result"), t("disc.gapCol"), ""].map((c) => h("th", { scope: "col" }, c)))),
          h("tbody", null, rows)))
      : h("p", { class: "empty" }, t("disc.noEarlier")));
  }
  const refreshEarlier = () => listEarlier().catch((err: unknown) => {
    if (!isAbort(err)) replace(earlier, errorBox(err, t("disc.earlierFailed")));
  });
  void refreshEarlier();

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const ids = history.map((p) => p.measurement_id).filter((m) => boxes.get(m)?.checked);
    if (ids.length === 0) {
      replace(status, h("p", { class: "msg msg-error", role: "alert" }, t("disc.chooseOne")));
      return;
    }
    const kind = corner ? "nonlinear" : (model.value as "linear" | "nonlinear");
    const without = corner || kind === "linear" ? [] : DISCREPANCY_EFFECTS.filter((x) => withoutBoxes.get(x)!.checked);
    run.disabled = true;
    charts.splice(0).forEach((c) => c.destroy());
    replace(status);
    const bar = progressBar(0, t("disc.progress"));
    const msg = h("p", { class: "loading", role: "status" }, h("span", { class: "spinner" }), t("disc.queued"));
    replace(out, h("section", { class: "card", "data-testid": "discrepancy-progress" }, h("h2", null, t("disc.running")), msg, bar));
    try {
      let r = await api.post<DiscrepancyRun>("/api/v1/discrepancy-runs", { json: discrepancyRequest(ids, kind, without), signal: ctx.signal });
      let interval = 700;
      for (;;) {
        bar.value = Math.max(0, Math.min(1, r.progress));
        replace(msg, h("span", { class: "spinner" }), `${r.message ?? (r.status === "queued" ? t("disc.waiting") : t("disc.runningShort"))}\u2026 (${pct(r.progress * 100, 0)})`);
        if (r.status === "failed") {
          replace(out, h("div", { class: "msg msg-error", role: "alert" }, h("strong", null, `${t("disc.checkFailed")} `), r.error ?? t("common.unknownError")));
          return;
        }
        if (r.status === "done" && r.result) break;
        if (r.status === "unknown" || (r.status === "done" && !r.result)) {
          replace(out, h("div", { class: "msg msg-error", role: "alert" }, t("disc.noResult")));
          return;
        }
        await sleep(interval, ctx.signal);
        interval = Math.min(3000, Math.round(interval * 1.5));
        r = await api.get<DiscrepancyRun>(`/api/v1/discrepancy-runs/${r.id}`, { signal: ctx.signal });
      }
      showResult(r.result!);
      void refreshEarlier();
    } catch (err) {
      if (!isAbort(err)) replace(out, errorBox(err, t("disc.couldNotRun")));
    } finally {
      run.disabled = history.length === 0;
    }
  });

  function showResult(res: DiscrepancyResult): void {
    const ranked = rankWhere(res.where);
    const bullet = (w: DiscrepancyResult["where"][number]) => h("li", null, `${capitalise(w.message)}.`);
    const where = res.where.length
      ? h("div", { "data-testid": "where" },
          h("p", { class: "hint" }, t("disc.whereHint")),
          h("ul", { class: "where-list" }, ranked.top.map(bullet)),
          ranked.rest.length
            ? h("details", { class: "where-more", "data-testid": "where-more" },
                h("summary", null, tn("disc.smaller", ranked.rest.length)),
                h("ul", { class: "where-list" }, ranked.rest.map(bullet)))
            : null)
      : h("p", { "data-testid": "where" }, t("disc.matches"));
    const reduction = res.gap_reduction_pct === null ? t("disc.noGap") : t("disc.smallerPct", { pct: pct(res.gap_reduction_pct, 0) });
    const gap = h("div", { class: "gap-summary", "data-testid": "gap" },
      h("span", { class: "big-inline", "data-testid": "gap-before" }, num(res.gap_before, 2)),
      h("span", { class: "big-inline", "aria-label": t("disc.to") }, " \u2192 "),
      h("span", { class: "big-inline", "data-testid": "gap-after" }, num(res.gap_after, 2)),
      h("span", { class: "big-inline gap-reduction", "data-testid": "gap-reduction" }, ` (${reduction})`));
    const steps = res.steps.length
      ? h("div", { class: "table-wrap" }, h("table", { class: "table steps-table", "data-testid": "steps" },
          h("thead", null, h("tr", null, (["#", t("disc.effect"), [`${t("disc.fitted")} (\u00b1 1`, h("span", { class: "symbol" }, "\u03c3"), ")"], [`${t("disc.bic")} `, h("span", { class: "symbol" }, `(\u2212: ${t("disc.better")})`)], t("disc.gapAfter")] as Child[]).map((c) => h("th", { scope: "col" }, c)))),
          h("tbody", null, res.steps.map((s, i) => h("tr", { class: res.removed_effects.includes(s.effect) ? "muted" : null },
            h("td", { class: "num" }, String(i + 1)),
            h("td", null, h("strong", null, effectLabel(s.effect)), h("br"), h("code", null, s.effect),
              stepWhere(s) ? h("span", { "data-testid": "step-joint" }, h("br"), stepWhere(s)) : null,
              res.removed_effects.includes(s.effect) ? h("span", { class: "muted" }, ` ${t("disc.dropped")}`) : null),
            h("td", null, stepParams(s, res.parameters).map((line, j) => [j ? h("br") : null, line])),
            h("td", { class: "num", "data-testid": "bic-change" }, bicChange(s.score_delta)),
            h("td", { class: "num" }, num(s.gap_after, 2)))))))
      : h("p", { "data-testid": "steps" }, h("strong", null, `${t("disc.nothingMissingLead")} `), t("disc.nothingMissingText"));
    const lateral = isLateral(res);
    const named = res.named_effects.length
      ? lateral
        ? res.steps.map((s) => `${effectLabel(s.effect)} ${stepWhere(s) ?? ""}`.trim()).join("; ")
        : res.named_effects.map(effectLabel).join(", ")
      : h("strong", { "data-testid": "nothing-missing" }, t("disc.nothingMissing"));
    const baseText = lateral
      ? t("disc.cornerBase", { condition: jointPlayLook(res.base.condition ?? "good").words })
      : `${res.base.model === "linear" ? t("model.linear") : t("model.nonlinear")}${res.base.without.length ? `, ${t("disc.without", { effects: res.base.without.map(effectWords).join("; ") })}` : ""}`;
    const play = jointPlay(res);
    const compared: [string, HTMLElement | string][] = lateral
      ? [[t("disc.compared"), `${t("disc.lateralIndex")}${res.band_hz ? `, ${num(res.band_hz[0], 0)}\u2013${num(res.band_hz[1], 0)}\u00a0Hz` : ""}`],
         ...(play.length ? [[t("disc.playFound"), h("span", { "data-testid": "joint-play" }, play.map((line, j) => [j ? h("br") : null, line]))] as [string, HTMLElement]] : [])]
      : [];
    const saved = res.saved_model
      ? h("span", { "data-testid": "saved-model" }, h("code", null, res.saved_model))
      : h("span", { "data-testid": "saved-model" }, `${t("common.notSaved")}${res.saved_model_reason ? `: ${res.saved_model_reason}` : ""}`);

    const curvesCard = h("section", { class: "card", "aria-labelledby": "curves-h" }, h("h2", { id: "curves-h" }, t("disc.curves")));
    const features = Object.keys(res.curves).filter((k) => (res.curves[k] ?? []).length > 0);
    const recordings = [...new Set(features.flatMap((k) => res.curves[k]!.map((c) => c.recording)))];
    const rid = uid("rec");
    const recSelect = h("select", { id: rid }, recordings.map((r) => h("option", { value: r }, r)));
    const chartsBox = h("div", { class: "curve-charts" });
    const drawCharts = () => {
      charts.splice(0).forEach((c) => c.destroy());
      replace(chartsBox);
      const pending: [HTMLElement, () => ChartHandle][] = [];
      for (const k of features) {
        const set = res.curves[k]!.find((c) => c.recording === recSelect.value);
        if (!set) continue;
        const known = FEATURE_AXES[k];
        const axis = { label: known ? (known.label ? t(known.label) : (known.text ?? k)) : k, unit: known?.unit ?? "" };
        const label = res.features.find((f) => f.feature === k)?.label ?? k;
        const { fig, box } = figure(
          t("disc.curveCaption", { feature: capitalise(label), recording: set.recording }),
          t("disc.curveSummary", { feature: label }),
        );
        chartsBox.append(h("div", { "data-feature": k }, h("h3", null, capitalise(label)), fig));
        pending.push([box, () => comparisonChart(box, set, { yLabel: axis.label, unit: axis.unit, phi: k === "phi" || k === "phi_m" })]);
      }
      for (const [, make] of pending) charts.push(make());
    };
    recSelect.addEventListener("change", drawCharts);
    if (recordings.length > 1) curvesCard.append(h("div", { class: "field field-narrow" }, h("label", { for: rid }, t("disc.recording")), recSelect));
    curvesCard.append(features.length ? chartsBox : h("p", { class: "empty" }, t("disc.noCurves")));

    replace(out,
      h("section", { class: "card", "aria-labelledby": "verdict-h" },
        h("h2", { id: "verdict-h" }, t("sim.result")),
        h("p", { class: "lead", "data-testid": "verdict" }, resultHeadline(res)),
        h("h3", null, t("disc.gapHeading")),
        gap,
        h("p", { class: "hint" }, res.gap_definition),
        facts([
          [t("disc.baseModel"), baseText],
          ...compared,
          [t("disc.recordings"), res.recordings.join(", ")],
          [t("disc.named"), named],
          [t("disc.saved"), saved],
          [t("disc.work"), t("disc.workValue", { n: count(res.evaluations), s: num(res.elapsed_s, 0) })],
        ], "facts")),
      h("section", { class: "card", "aria-labelledby": "where-h" }, h("h2", { id: "where-h" }, t("disc.where")), where),
      h("section", { class: "card", "aria-labelledby": "steps-h" }, h("h2", { id: "steps-h" }, t("disc.steps")), steps),
      curvesCard);
    drawCharts();
  }
  syncModel();
}

// A test session: every wheel's diagnosis, Phi(f) of each axle, the axle criteria, the report.

import type { PageContext } from "../app";
import { isJointPlay, type AxleName, type AxleRelative, type Measurement, type TestSession, type WheelId } from "../api/types";
import { figure, lateralChart, phiChart, type ChartHandle, type WheelCurve } from "../charts";
import { errorBox, facts, loading, pageHeader, passBadge, simulatedBadge, verdictPanel } from "../components";
import { h, replace } from "../dom";
import { downloadButton } from "../download";
import { DASH, axleName, count, dateTime, num, pct, plain, vehicleTitle, wheelName } from "../format";
import { t } from "../i18n";
import { gradeBounds, jointPlayLook, retestWords } from "../grades";
import { wheelCard } from "../result";

const AXLE_WHEELS: Record<AxleName, [WheelId, WheelId]> = { front: ["FL", "FR"], rear: ["RL", "RR"] };

/** The newest measurement of each wheel, as the service picks them (a retest counts once). */
function latestPerWheel(ts: TestSession): Map<WheelId, Measurement> {
  const byId = new Map(ts.measurements.map((m) => [m.id, m]));
  const out = new Map<WheelId, Measurement>();
  for (const [wheel, id] of Object.entries(ts.latest_per_wheel) as [WheelId, number][]) {
    const m = byId.get(id);
    if (m) out.set(wheel, m);
  }
  return out;
}

/** The vehicle models this visit's current results used ("identified" for a fitted one). */
function analysedWith(ts: TestSession): string | null {
  const names = new Set<string>();
  for (const m of ts.measurements) {
    const model = m.status === "current" ? m.result?.model : undefined;
    if (model?.name) names.add(model.identified ? t("session.identified") : model.name);
  }
  return names.size ? [...names].join(", ") : null;
}

/** The wheel's other recordings in this visit: superseded re-tests and void tests. */
function earlierTests(ms: readonly Measurement[], wheel: WheelId): HTMLElement | null {
  const others = ms.filter((m) => m.wheel === wheel && m.status !== "current");
  if (!others.length) return null;
  return h(
    "div",
    { class: "earlier-tests", "data-testid": `earlier-${wheel}` },
    h("h4", null, t("session.otherRecordings")),
    h(
      "ul",
      null,
      others.map((m) =>
        h(
          "li",
          { "data-status": m.status, "data-measurement-id": String(m.id) },
          h("strong", null, m.status === "void" ? t("session.void") : t("session.superseded")),
          `: ${m.filename}, ${dateTime(m.created_at)}`,
          m.result?.verdict ? ` \u2013 ${m.result.verdict.headline}` : "",
          m.void_reason ? h("div", { class: "muted small" }, t("session.reason", { reason: m.void_reason })) : null,
        ),
      ),
    ),
  );
}

export function relativeRows(rel: AxleRelative): { label: string; value: number; limit: number; ok: boolean }[] {
  return [
    { label: t("session.diffPhi"), value: rel.phi_min_pct, limit: rel.phi_min_limit_pct },
    { label: t("session.diffRfa"), value: rel.rfa_max_pct, limit: rel.rfa_max_limit_pct },
    { label: t("session.diffRigidity"), value: rel.rigidity_pct, limit: rel.rigidity_limit_pct },
  ].map((r) => ({ ...r, ok: r.value <= r.limit }));
}

/** A test's note and, for admins, a way to declare it void (kept, judged nowhere). */
function testRecord(ctx: PageContext, m: Measurement, reload: () => void): HTMLElement {
  const status = h("div", { class: "card-status", "aria-live": "polite" });
  const note = h("textarea", { rows: "2", maxlength: "2000", "aria-label": t("session.noteLabel", { wheel: m.wheel }) }) as HTMLTextAreaElement;
  note.value = m.note ?? "";
  const save = h("button", { type: "button", class: "btn btn-small" }, t("session.saveNote"));
  save.addEventListener("click", async () => {
    try {
      await ctx.app.api.put<Measurement>(`/api/v1/measurements/${m.id}/note`, { json: { note: note.value }, signal: ctx.signal });
      replace(status, h("span", { class: "muted" }, t("session.noteSaved")));
    } catch (err) {
      replace(status, errorBox(err));
    }
  });
  const voidButton = h("button", { type: "button", class: "btn btn-small btn-danger" }, t("session.voidButton"));
  voidButton.addEventListener("click", async () => {
    const reason = window.prompt(t("session.voidPrompt", { wheel: m.wheel }));
    if (!reason) return;
    try {
      await ctx.app.api.post<Measurement>(`/api/v1/measurements/${m.id}/void`, { json: { reason }, signal: ctx.signal });
      reload();
    } catch (err) {
      replace(status, errorBox(err));
    }
  });
  return h(
    "details",
    { class: "test-record", "data-testid": `record-${m.wheel}` },
    h("summary", null, m.note ? t("session.note") : t("session.addNote")),
    m.note ? h("p", { class: "test-note" }, m.note) : null,
    note,
    h("div", { class: "card-actions" }, save, voidButton),
    status,
  );
}

function relativeTable(rel: AxleRelative | null, note: string | null): HTMLElement {
  if (!rel) {
    // The service says why when both wheels were tested (a joint-play wheel has no grade).
    const why = note ? `${note.charAt(0).toUpperCase()}${note.slice(1)}.` : t("session.needBoth");
    return h("p", { class: "muted", "data-testid": "relative-note" }, why);
  }
  return h(
    "div",
    { class: "relative" },
    h(
      "div",
      { class: "relative-head" },
      h("h4", null, t("session.balance")),
      h("span", { class: ["badge", rel.passed ? "badge-pass" : "badge-fail"], "data-testid": "balance" }, rel.passed ? t("session.within") : t("session.beyond")),
    ),
    h(
      "table",
      { class: "table table-compact" },
      h(
        "thead",
        null,
        h("tr", null, h("th", { scope: "col" }, t("session.criterion")), h("th", { scope: "col" }, "D"), h("th", { scope: "col" }, t("session.limit")), h("th", { scope: "col" }, t("session.verdictCol"))),
      ),
      h(
        "tbody",
        null,
        relativeRows(rel).map((r) =>
          h(
            "tr",
            null,
            h("th", { scope: "row" }, r.label),
            h("td", { class: "num" }, pct(r.value, 1)),
            h("td", { class: "num" }, `\u2264 ${pct(r.limit, 0)}`),
            h("td", null, passBadge(r.ok)),
          ),
        ),
      ),
    ),
    h("p", { class: "muted small" }, `D = |V1 \u2212 V2| / max(V1, V2); ${rel.source}.`),
  );
}

export async function renderSession(ctx: PageContext): Promise<void> {
  const id = Number(ctx.params.id);
  ctx.setTitle(t("session.pageTitle", { id }));
  const body = h("div", null, loading());
  ctx.root.append(body);
  const charts: ChartHandle[] = [];
  ctx.signal.addEventListener("abort", () => charts.forEach((c) => c.destroy()));
  const load = () => ctx.app.api.get<TestSession>(`/api/v1/test-sessions/${id}`, { signal: ctx.signal });
  render(ctx, body, charts, await load(), load);
}

function render(
  ctx: PageContext,
  body: HTMLElement,
  charts: ChartHandle[],
  ts: TestSession,
  load: () => Promise<TestSession>,
): void {
  const id = ts.id;
  charts.splice(0).forEach((c) => c.destroy());
  // A finished friction job or a voided test changes the verdicts: read the visit again.
  const reload = () => {
    load().then((fresh) => render(ctx, body, charts, fresh, load), (err) => setStatus(null, err));
  };
  const status = h("div", { class: "page-status", "aria-live": "polite" });
  const setStatus = (msg: string | null, err?: unknown) => {
    replace(status, err ? errorBox(err) : msg ? h("span", { class: "muted" }, msg) : null);
  };
  const v = ts.vehicle;
  ctx.setTitle(t("session.title", { when: dateTime(ts.started_at), vehicle: v.registration ?? v.vin }));
  const header = pageHeader(
    t("session.heading", { vehicle: vehicleTitle(v) }),
    ts.simulated ? simulatedBadge() : null,
    h(
      "div",
      { class: "header-actions" },
      downloadButton(ctx.app.api, t("session.downloadReport"), `/api/v1/test-sessions/${id}/report.pdf`, `inspection-${id}.pdf`, setStatus),
    ),
  );
  const info = facts(
    [
      [t("session.vehicle"), h("a", { href: `/vehicles/${ts.vehicle_id}` }, v.registration ?? v.vin)],
      [t("common.vin"), h("span", { class: "mono" }, v.vin)],
      [t("session.tested"), dateTime(ts.started_at)],
      [t("session.odometer"), ts.odometer_km !== null ? `${count(ts.odometer_km)}\u00a0km` : DASH],
      [t("session.technician"), ts.technician ?? DASH],
      [t("session.stand"), ts.stand ?? DASH],
      // The model the results were analysed with (the vehicle's model may have changed since).
      [t("common.vehicleModel"), analysedWith(ts) ?? h("span", { class: "muted" }, t("session.noneAssigned"))],
      ...Object.entries(ts.tyre_pressures_bar).map(
        ([w, p]) => [t("session.tyrePressure", { wheel: w }), `${num(p, 1)}\u00a0bar`] as [string, string],
      ),
    ],
    "facts facts-inline",
  );

  const latest = latestPerWheel(ts);
  const axles = (["front", "rear"] as AxleName[]).filter((a) => AXLE_WHEELS[a].some((w) => latest.has(w)));
  const axleSections = axles.map((axle) =>
    h("section", { class: "axle", "aria-labelledby": `axle-${axle}`, "data-axle": axle }),
  );

  function renderAxle(section: HTMLElement, axle: AxleName): void {
    const [lw, rw] = AXLE_WHEELS[axle];
    const rel = ts.axles.find((a) => a.axle === axle)?.relative ?? null;
    const cards = [lw, rw].map((w) => {
      const m = latest.get(w);
      if (!m) {
        return h(
          "article",
          { class: "wheel-card no-result", "data-wheel": w },
          h("h3", null, `${wheelName(w)} (${w})`),
          h("p", { class: "muted" }, t("session.notTested")),
        );
      }
      return wheelCard({
        app: ctx.app,
        signal: ctx.signal,
        wheel: w,
        result: m.result,
        measurement: m,
        simulated: m.simulated,
        onUpdated: () => reload(),
      });
    });
    const records = [lw, rw].map((w) => {
      const m = latest.get(w);
      return h("div", { class: "wheel-records" }, m ? testRecord(ctx, m, reload) : null, earlierTests(ts.measurements, w));
    });
    const axleVerdict = ts.axle_verdicts.find((a) => a.axle === axle);
    const tested = [lw, rw]
      .map((w) => latest.get(w))
      .filter((m): m is Measurement => !!m && !!m.result)
      .map((m) => ({ wheel: m.wheel, result: m.result! }));
    // Joint-play tests (lateral mode) have no phase curve: only their W_y chart below.
    const curves: WheelCurve[] = tested.flatMap((c) => (isJointPlay(c.result) ? [] : [{ wheel: c.wheel, result: c.result }]));
    const { fig, box } = figure(
      t(axle === "front" ? "session.captionFront" : "session.captionRear", { bounds: gradeBounds().map((b) => plain(b)).join("/") }),
      t("session.chartSummary", {
        wheels: curves.map((c) => t("session.chartSummaryWheel", { wheel: c.wheel, phi: num(c.result.phi_min_deg, 1) })).join("; "),
      }),
    );
    // Platform tests: the joint-play verdict in words and W_y(f) with the condition references.
    const lateral = tested
      .filter((c) => c.result.lateral)
      .map((c) => {
        const lat = c.result.lateral!;
        const verdict =
          lat.condition === null
            ? t("lateral.noModel")
            : lat.condition === "inconclusive"
              ? `${jointPlayLook(lat.condition).words}. ${retestWords(lat.recommended_mode)} ` +
                (lat.warning ? t("lateral.suspected") : "")
              : `${t("lateral.mostLikely", { condition: jointPlayLook(lat.condition).words, pct: pct((lat.confidence ?? 0) * 100, 0) })} ` +
              (lat.warning ? t("lateral.suspected") : t("lateral.none"));
        const chart = figure(
          t("lateral.caption", { wheel: c.wheel }),
          t("lateral.summary", { wheel: c.wheel, level: num(lat.w_y_mean, 3), verdict }),
        );
        return { lat, chart, node: h(
          "section",
          { class: "card lateral", "data-testid": `lateral-${c.wheel}` },
          h("h3", null, t("lateral.heading", { wheel: c.wheel })),
          h("p", { class: lat.warning ? "warning" : "muted" }, verdict),
          h("p", null, t("lateral.levels", { level: num(lat.w_y_mean, 3), max: num(lat.w_y_max, 3), f: num(lat.f_at_w_y_max_hz, 1) })),
          chart.fig,
        ) };
      });
    replace(
      section,
      h("h2", { id: `axle-${axle}` }, axleName(axle)),
      axleVerdict ? verdictPanel(axleVerdict, `axle-verdict-${axle}`) : null,
      h("div", { class: "wheel-grid" }, cards),
      h("div", { class: "wheel-grid" }, records),
      curves.length ? fig : null,
      relativeTable(rel, ts.axles.find((a) => a.axle === axle)?.relative_note ?? null),
      ...lateral.map((l) => l.node),
    );
    if (curves.length) charts.push(phiChart(box, curves));
    for (const l of lateral) charts.push(lateralChart(l.chart.box, l.lat));
  }

  replace(
    body,
    header,
    status,
    ts.vehicle_verdict
      ? h(
          "section",
          { class: "card vehicle-verdict", "aria-label": t("session.verdict") },
          h("h2", null, t("session.verdict")),
          verdictPanel(ts.vehicle_verdict, "vehicle-verdict", "l"),
        )
      : null,
    h("section", { class: "card session-info", "aria-label": t("session.details") }, info),
    axleSections.length ? axleSections : h("p", { class: "empty" }, t("session.empty")),
  );
  axles.forEach((axle, i) => renderAxle(axleSections[i]!, axle));
}

// One wheel's diagnosis as the technician reads it: the big Phi_min with its grade, the other
// criteria, the friction note (filled in when its background job ends), downloads, 3D view.
// A joint-play test (lateral mode) shows its joint condition in big words instead: no grade.

import type { App } from "./app";
import { ApiError, isAbort } from "./api/errors";
import { isJointPlay } from "./api/types";
import type { AnalysisResult, DataQuality, JointPlayResult, Job, Measurement, PhaseResult, ReplayToken, WheelId } from "./api/types";
import { errorBox, facts, gradeBadge, infoBox, passBadge, progressBar, simulatedBadge, verdictBadge } from "./components";
import { h, replace } from "./dom";
import { downloadButton } from "./download";
import { deg, hz, num, pct, wheelName } from "./format";
import { frictionText } from "./friction";
import { GRADE_LOOK, SEVERITY_LOOK, jointPlayLook, retestWords } from "./grades";
import { pollJob } from "./jobs";
import { t } from "./i18n";

export interface WheelCardOptions {
  app: App;
  signal: AbortSignal;
  wheel: WheelId | null;
  result: AnalysisResult | null;
  /** The stored measurement (for its recording, 3D view and refresh); none for a dry run. */
  measurement?: Measurement;
  simulated?: boolean;
  /** Called with the measurement once its friction job has finished and it was read again. */
  onUpdated?: (m: Measurement) => void;
}

export function theta1Facts(r: PhaseResult): [string, string][] {
  const none = r.model.name === null ? `\u2013 ${t("result.noVehicleModel")}` : `\u2013 ${t("result.outsideCurve")}`;
  const val = (x: number | null | undefined) =>
    r.theta1_estimate === null ? `\u2013 ${t("result.noGradeFromData")}` : x === null || x === undefined ? none : num(x, 3);
  return [
    [t("result.thetaNonlinear"), val(r.theta1_estimate?.nonlinear)],
    [t("result.thetaLinear"), val(r.theta1_estimate?.linear)],
  ];
}

function rigidityText(r: PhaseResult): HTMLElement | string {
  const v = `${num(r.tyre_rigidity_n_per_mm, 0)}\u00a0N/mm`;
  if (!r.tyre_rigidity_flag) return v;
  const note = r.tyre_rigidity_flag === "low" ? t("result.rigidityLow") : r.tyre_rigidity_flag === "high" ? t("result.rigidityHigh") : t("result.rigidityFlag", { flag: r.tyre_rigidity_flag });
  return h("span", null, v, h("span", { class: "fact-note" }, note));
}

export function wheelCard(opts: WheelCardOptions): HTMLElement {
  const { result: r, wheel, measurement: m } = opts;
  const simulated = opts.simulated ?? r?.simulated ?? m?.simulated ?? false;
  const title = wheel ? `${wheelName(wheel)} (${wheel})` : t("common.wheel");
  // The card looks like its verdict (a passing grade with a worn damper behind it is a fail).
  const kind = !r ? "no-result" : isJointPlay(r) ? jointPlayLook(r.lateral.condition).cssClass : r.grade === null ? "no-result" : GRADE_LOOK[r.grade].cssClass;
  const look = r?.verdict ? [kind, SEVERITY_LOOK[r.verdict.severity].cssClass] : [kind];
  const card = h("article", {
    class: ["wheel-card", ...look],
    "data-wheel": wheel ?? "",
    "data-testid": `wheel-${wheel ?? "x"}`,
    "aria-label": title,
  });
  const head = h(
    "header",
    { class: "wheel-head" },
    h("h3", null, title),
    simulated ? simulatedBadge() : null,
  );
  if (!r) {
    card.append(head, infoBox(t("result.noAnalysis")));
    return card;
  }
  const status = h("div", { class: "card-status", "aria-live": "polite" });
  const setStatus = (msg: string | null, err?: unknown) => {
    if (err) replace(status, errorBox(err));
    else replace(status, msg ? h("span", { class: "muted" }, msg) : null);
  };
  const actions = h("div", { class: "card-actions" });
  if (m) {
    actions.append(
      downloadButton(opts.app.api, t("result.downloadRecording"), `/api/v1/measurements/${m.id}/recording`, m.filename, setStatus),
      replayButton(opts.app, m, title, setStatus),
    );
    if (opts.onUpdated) actions.append(reanalyzeButton(opts, m, setStatus));
  }
  const verdict = r.verdict
    ? h(
        "div",
        { class: "wheel-verdict" },
        verdictBadge(r.verdict, { size: "l" }),
        r.verdict.action ? h("p", { class: "verdict-action", "data-testid": "verdict-action" }, `${r.verdict.action.charAt(0).toUpperCase()}${r.verdict.action.slice(1)}`) : null,
      )
    : null;
  if (isJointPlay(r)) {
    card.append(head, verdict ?? "", ...jointPlayBody(r), actions, status);
    return card;
  }
  const big = h(
    "div",
    { class: "phi-block" },
    h(
      "div",
      { class: "phi-number" },
      h("span", { class: "phi-label" }, "\u03a6min"),
      h("span", { class: "phi-value", "data-testid": "phi-min" }, deg(r.phi_min_deg, 1)),
      h(
        "span",
        { class: "phi-sub" },
        t("result.atFrequency", { f: hz(r.f_at_phi_min_hz) }),
        r.phi_min_uncertainty_deg !== null ? ` \u00b7 \u00b1${num(r.phi_min_uncertainty_deg, 1)}\u00b0` : "",
      ),
    ),
    h(
      "div",
      { class: "phi-grade" },
      verdict ?? "",
      h(
        "div",
        { class: "measured-grade muted small" },
        `${t("result.measuredGrade")} `,
        h(
          "span",
          { "data-testid": "grade" },
          r.grade === null
            ? h("span", { class: "badge badge-none badge-s" }, t("result.noGradeUnusable"))
            : gradeBadge(r.grade, { words: r.grade_words ?? undefined, size: "s" }),
        ),
      ),
    ),
  );
  const quality = dataQualityBox(r.data_quality);
  const friction = h("div", { class: "friction", "aria-live": "polite", "data-testid": "friction" });
  // The failed data checks are shown in their own box, not again among the warnings.
  const failed = new Set((r.data_quality?.checks ?? []).filter((c) => !c.passed).map((c) => c.code));
  const warnings = r.warnings.filter((w) => w.message !== r.friction?.warning && !failed.has(w.code));
  card.append(head, big);
  if (quality) card.append(quality);
  card.append(
    facts([
      [
        r.egea === null
          ? "EGEA"
          : t("result.egeaCriterion", {
              threshold: num(r.egea.threshold_deg, 0),
              from: num(r.egea.band_hz[0], 0),
              to: num(r.egea.band_hz[1], 0),
            }),
        r.egea_pass === null ? `\u2013 ${t("result.noGradeFromData")}` : passBadge(r.egea_pass),
      ],
      [t("result.eusama"), t("result.valueAt", { value: pct(r.eusama_adhesion_pct), f: hz(r.f_at_eusama_min_hz) })],
      ["RFAmax", pct(r.rfa_max_pct)],
      [t("result.tyreRigidity"), rigidityText(r)],
      ...theta1Facts(r),
      [t("result.phiUncorrected"), t("result.valueAt", { value: deg(r.phi_min_uncorrected_deg), f: hz(r.f_at_phi_min_uncorrected_hz) })],
    ]),
  );
  if (r.band_edge_minimum) {
    card.append(h("p", { class: "note" }, t("result.bandEdge")));
  }
  card.append(friction);
  if (warnings.length) {
    card.append(h("ul", { class: "warnings" }, warnings.map((w) => h("li", { "data-code": w.code }, w.message))));
  }
  card.append(actions, status);
  renderFriction(friction, opts, null);
  const fr = r.friction;
  if (fr?.status === "pending" && fr.job_id !== null && m) followJob(friction, opts, m, fr.job_id);
  return card;
}

/** What the data-quality checks found, in words a technician acts on; null when all passed. */
export function dataQualityBox(dq: DataQuality | undefined): HTMLElement | null {
  const failed = (dq?.checks ?? []).filter((c) => !c.passed);
  if (!dq || failed.length === 0) return null;
  const title = { ok: t("quality.ok"), doubtful: t("quality.doubtful"), unusable: t("quality.unusable") }[dq.status];
  return h(
    "div",
    { class: ["data-quality", `data-quality-${dq.status}`], "data-testid": "data-quality", "data-status": dq.status, role: dq.status === "ok" ? null : "alert" },
    h("strong", null, title),
    h("ul", null, failed.map((c) => h("li", { "data-code": c.code }, c.message))),
  );
}

/** A joint-play test: what it is, the condition in big words, its confidence and warnings. */
function jointPlayBody(r: JointPlayResult): HTMLElement[] {
  const lat = r.lateral;
  const look = jointPlayLook(lat.condition);
  const sub =
    lat.condition === null
      ? t("joint.noModel", { level: num(lat.w_y_mean, 3) })
      : lat.condition === "inconclusive"
        ? `${retestWords(lat.recommended_mode)} ${t("joint.level", { level: num(lat.w_y_mean, 3) })}`
        : `${t("joint.confidence", { pct: pct((lat.confidence ?? 0) * 100, 0) })} \u00b7 ${t("joint.level", { level: num(lat.w_y_mean, 3) })}`;
  const out: HTMLElement[] = [
    h(
      "div",
      { class: "joint-block" },
      h("p", { class: "joint-kind", "data-testid": "test-kind" }, t("joint.kind")),
      h(
        "p",
        { class: "joint-verdict", "data-testid": "joint-condition" },
        h("span", { "aria-hidden": "true" }, `${look.symbol} `),
        look.words,
      ),
      h("p", { class: "joint-sub" }, sub),
    ),
  ];
  if (r.warnings.length) {
    out.push(h("ul", { class: "warnings" }, r.warnings.map((w) => h("li", { "data-code": w.code }, w.message))));
  }
  return out;
}

function renderFriction(el: HTMLElement, opts: WheelCardOptions, job: Job | null, retry?: () => void): void {
  const r = opts.result as PhaseResult;
  const ft = frictionText(r.friction, job);
  el.className = `friction friction-${ft.state}`;
  const icon = { pending: null, warning: "\u26a0", ok: "\u2714", failed: "\u2716", unavailable: "i" }[ft.state];
  replace(
    el,
    icon
      ? h("span", { class: "friction-icon", "aria-hidden": "true" }, icon)
      : h("span", { class: "spinner friction-spinner", "aria-hidden": "true" }),
    h(
      "div",
      { class: "friction-body" },
      h("strong", null, `${t("friction.label")} `),
      ft.sentence,
      ft.state === "pending"
        ? h(
            "div",
            { class: "friction-progress" },
            progressBar(job && job.status === "running" ? job.progress : null, t("friction.progress")),
            job?.message ? h("span", { class: "muted small" }, job.message) : null,
          )
        : null,
      ft.state === "failed" && retry
        ? h("button", { type: "button", class: "btn btn-small", onclick: retry }, t("friction.tryAgain"))
        : null,
    ),
  );
}

/** Polls the friction job, then reads the measurement again and hands it to onUpdated. */
function followJob(el: HTMLElement, opts: WheelCardOptions, m: Measurement, jobId: number): void {
  const { app, signal } = opts;
  const fetchJob = (id: number, s?: AbortSignal) => app.api.get<Job>(`/api/v1/jobs/${id}`, { signal: s });
  const run = async (): Promise<void> => {
    try {
      const job = await pollJob(fetchJob, jobId, {
        signal,
        onUpdate: (j) => renderFriction(el, opts, j),
      });
      if (job.status === "failed") {
        renderFriction(el, opts, job, async () => {
          try {
            await app.api.post<Job>(`/api/v1/jobs/${jobId}/retry`, { signal });
            renderFriction(el, opts, null);
            void run();
          } catch (err) {
            if (!isAbort(err)) el.append(errorBox(err));
          }
        });
        return;
      }
      const fresh = await app.api.get<Measurement>(`/api/v1/measurements/${m.id}`, { signal });
      opts.onUpdated?.(fresh);
    } catch (err) {
      if (isAbort(err)) return;
      el.append(errorBox(err, t("friction.followFailed")));
    }
  };
  void run();
}

/** Analyses the stored recording again with the service's code; the old result is kept. */
export function reanalyzeButton(
  opts: WheelCardOptions,
  m: Measurement,
  setStatus: (msg: string | null, err?: unknown) => void,
): HTMLButtonElement {
  const { app, signal } = opts;
  const b = h("button", {
    type: "button",
    class: "btn",
    title: m.code_version ? t("reanalyze.titleVersion", { version: m.code_version }) : t("reanalyze.title"),
  }, t("reanalyze.button"));
  b.addEventListener("click", async () => {
    b.disabled = true;
    b.setAttribute("aria-busy", "true");
    setStatus(t("reanalyze.running"));
    try {
      const queued = await app.api.post<Job>(`/api/v1/measurements/${m.id}/reanalyze`, { signal });
      const fetchJob = (id: number, s?: AbortSignal) => app.api.get<Job>(`/api/v1/jobs/${id}`, { signal: s });
      const job = await pollJob(fetchJob, queued.id, {
        signal,
        onUpdate: (j) => setStatus(`${t("reanalyze.progress", { pct: pct(j.progress * 100, 0) })}${j.message ? ` (${j.message})` : ""}`),
      });
      if (job.status === "failed") {
        setStatus(null, new Error(t("reanalyze.failed", { error: job.error ?? t("common.unknownError") })));
        return;
      }
      const fresh = await app.api.get<Measurement>(`/api/v1/measurements/${m.id}`, { signal });
      setStatus(null);
      opts.onUpdated?.(fresh);
    } catch (err) {
      if (!isAbort(err)) setStatus(null, err);
    } finally {
      b.disabled = false;
      b.removeAttribute("aria-busy");
    }
  });
  return b;
}

let replayDialog: HTMLDialogElement | null = null;

/** Opens the 3D replay (POST .../replay-token -> {url}) in an iframe; "not available" on 404. */
export function replayButton(
  app: App,
  m: Measurement,
  title: string,
  setStatus: (msg: string | null, err?: unknown) => void,
): HTMLButtonElement {
  const b = h("button", { type: "button", class: "btn" }, t("replay.button"));
  b.addEventListener("click", async () => {
    b.disabled = true;
    b.setAttribute("aria-busy", "true");
    setStatus(t("replay.preparing"));
    try {
      const link = await app.api.post<ReplayToken>(`/api/v1/measurements/${m.id}/replay-token`);
      setStatus(null);
      openReplay(link.url, title, b);
    } catch (err) {
      if (err instanceof ApiError && (err.status === 404 || err.status === 405)) {
        setStatus(t("replay.unavailable"));
      } else setStatus(null, err);
    } finally {
      b.disabled = false;
      b.removeAttribute("aria-busy");
    }
  });
  return b;
}

function openReplay(url: string, title: string, opener: HTMLElement): void {
  replayDialog?.remove();
  const frame = h("iframe", {
    class: "replay-frame",
    src: url,
    title: t("replay.frameTitle", { title }),
    "data-testid": "replay-frame",
    allow: "fullscreen",
    referrerpolicy: "no-referrer",
  });
  const close = h("button", { type: "button", class: "btn" }, t("common.close"));
  const dialog = h(
    "dialog",
    { class: "replay-dialog", "aria-labelledby": "replay-title" },
    h(
      "div",
      { class: "replay-head" },
      h("h2", { id: "replay-title" }, t("replay.title", { title })),
      h("a", { class: "btn", href: url, target: "_blank", rel: "noopener" }, t("replay.openTab")),
      close,
    ),
    frame,
  ) as HTMLDialogElement;
  close.addEventListener("click", () => dialog.close());
  dialog.addEventListener("close", () => {
    dialog.remove();
    if (replayDialog === dialog) replayDialog = null;
    opener.focus(); // Escape or Close: back where the technician was
  });
  document.body.appendChild(dialog);
  replayDialog = dialog;
  if (typeof dialog.showModal === "function") dialog.showModal();
  else dialog.setAttribute("open", "");
  close.focus();
}

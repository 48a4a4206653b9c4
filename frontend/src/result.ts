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
  const none = r.model.name === null ? "\u2013 (no vehicle model)" : "\u2013 (outside the curve)";
  const t = (x: number | null | undefined) =>
    r.theta1_estimate === null ? "\u2013 (no grade from these data)" : x === null || x === undefined ? none : num(x, 3);
  return [
    ["\u03b81 (non-linear model)", t(r.theta1_estimate?.nonlinear)],
    ["\u03b81 (linear model)", t(r.theta1_estimate?.linear)],
  ];
}

function rigidityText(r: PhaseResult): HTMLElement | string {
  const v = `${num(r.tyre_rigidity_n_per_mm, 0)}\u00a0N/mm`;
  if (!r.tyre_rigidity_flag) return v;
  return h("span", null, v, h("span", { class: "fact-note" }, `${r.tyre_rigidity_flag}: check the tyre pressure`));
}

export function wheelCard(opts: WheelCardOptions): HTMLElement {
  const { result: r, wheel, measurement: m } = opts;
  const simulated = opts.simulated ?? r?.simulated ?? m?.simulated ?? false;
  const title = wheel ? `${wheelName(wheel)} (${wheel})` : "Wheel";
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
    card.append(head, infoBox("No analysis for this recording yet."));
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
      downloadButton(opts.app.api, "Download recording", `/api/v1/measurements/${m.id}/recording`, m.filename, setStatus),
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
        `at ${hz(r.f_at_phi_min_hz)}`,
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
        "Grade of the measured \u03a6min: ",
        h(
          "span",
          { "data-testid": "grade" },
          r.grade === null
            ? h("span", { class: "badge badge-none badge-s" }, "No grade: the data are unusable")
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
          : `EGEA (\u2265 ${num(r.egea.threshold_deg, 0)}\u00b0 in ${r.egea.band_hz[0]}\u2013${r.egea.band_hz[1]} Hz)`,
        r.egea_pass === null ? "\u2013 (no grade from these data)" : passBadge(r.egea_pass),
      ],
      ["EUSAMA adhesion", `${pct(r.eusama_adhesion_pct)} at ${hz(r.f_at_eusama_min_hz)}`],
      ["RFAmax", pct(r.rfa_max_pct)],
      ["Tyre rigidity", rigidityText(r)],
      ...theta1Facts(r),
      ["\u03a6min uncorrected", `${deg(r.phi_min_uncorrected_deg)} at ${hz(r.f_at_phi_min_uncorrected_hz)}`],
    ]),
  );
  if (r.band_edge_minimum) {
    card.append(h("p", { class: "note" }, "The minimum lies on the edge of the search band: the true minimum may be lower."));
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
  const title = { ok: "Data checked", doubtful: "Doubtful data: check before relying on the grade", unusable: "Unusable data: no grade" }[
    dq.status
  ];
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
      ? `W_y level ${num(lat.w_y_mean, 3)}: assign the vehicle's MacPherson model to compare with the joint conditions.`
      : lat.condition === "inconclusive"
        ? `${retestWords(lat.recommended_mode)} W_y level ${num(lat.w_y_mean, 3)}`
        : `Confidence ${pct((lat.confidence ?? 0) * 100, 0)} · W_y level ${num(lat.w_y_mean, 3)}`;
  const out: HTMLElement[] = [
    h(
      "div",
      { class: "joint-block" },
      h("p", { class: "joint-kind", "data-testid": "test-kind" }, "Joint-play test (lateral mode): no phase-angle grade"),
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
  const t = frictionText(r.friction, job);
  el.className = `friction friction-${t.state}`;
  const icon = { pending: null, warning: "\u26a0", ok: "\u2714", failed: "\u2716", unavailable: "i" }[t.state];
  replace(
    el,
    icon
      ? h("span", { class: "friction-icon", "aria-hidden": "true" }, icon)
      : h("span", { class: "spinner friction-spinner", "aria-hidden": "true" }),
    h(
      "div",
      { class: "friction-body" },
      h("strong", null, "Friction: "),
      t.sentence,
      t.state === "pending"
        ? h(
            "div",
            { class: "friction-progress" },
            progressBar(job && job.status === "running" ? job.progress : null, "Friction separation progress"),
            job?.message ? h("span", { class: "muted small" }, job.message) : null,
          )
        : null,
      t.state === "failed" && retry
        ? h("button", { type: "button", class: "btn btn-small", onclick: retry }, "Try again")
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
      el.append(errorBox(err, "Could not follow the friction separation"));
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
    title: `Run the analysis again with the service's current code${m.code_version ? ` (this result: version ${m.code_version})` : ""}; the earlier result is kept`,
  }, "Analyse again");
  b.addEventListener("click", async () => {
    b.disabled = true;
    b.setAttribute("aria-busy", "true");
    setStatus("Analysing the stored recording again\u2026");
    try {
      const queued = await app.api.post<Job>(`/api/v1/measurements/${m.id}/reanalyze`, { signal });
      const fetchJob = (id: number, s?: AbortSignal) => app.api.get<Job>(`/api/v1/jobs/${id}`, { signal: s });
      const job = await pollJob(fetchJob, queued.id, {
        signal,
        onUpdate: (j) => setStatus(`Analysing again\u2026 ${Math.round(j.progress * 100)} %${j.message ? ` (${j.message})` : ""}`),
      });
      if (job.status === "failed") {
        setStatus(null, new Error(`The new analysis failed: ${job.error ?? "unknown error"}`));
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
  const b = h("button", { type: "button", class: "btn" }, "3D view");
  b.addEventListener("click", async () => {
    b.disabled = true;
    b.setAttribute("aria-busy", "true");
    setStatus("Preparing the 3D view\u2026");
    try {
      const link = await app.api.post<ReplayToken>(`/api/v1/measurements/${m.id}/replay-token`);
      setStatus(null);
      openReplay(link.url, title, b);
    } catch (err) {
      if (err instanceof ApiError && (err.status === 404 || err.status === 405)) {
        setStatus("3D view not available for this measurement.");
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
    title: `3D replay of the ${title} test`,
    "data-testid": "replay-frame",
    allow: "fullscreen",
    referrerpolicy: "no-referrer",
  });
  const close = h("button", { type: "button", class: "btn" }, "Close");
  const dialog = h(
    "dialog",
    { class: "replay-dialog", "aria-labelledby": "replay-title" },
    h(
      "div",
      { class: "replay-head" },
      h("h2", { id: "replay-title" }, `3D replay \u00b7 ${title}`),
      h("a", { class: "btn", href: url, target: "_blank", rel: "noopener" }, "Open in a new tab"),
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

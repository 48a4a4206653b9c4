// Simulate: a stand test from the embedded engine, seen like a measured one; store it if wanted.

import type { PageContext } from "../app";
import { isAbort } from "../api/errors";
import {
  EFFECTS,
  isJointPlay,
  type CalibrationCurve,
  type PlatformMode,
  type Effect,
  type Measurement,
  type SimulationAnswer,
  type SimulationRequest as ApiSimulationRequest,
  type VehicleModelInfo,
  type WheelId,
} from "../api/types";
import { tableSettings } from "../calibration";
import { figure, lateralChart, phiChart, type ChartHandle } from "../charts";
import { errorBox, facts, infoBox, loading, pageHeader, progressBar, simulatedBadge } from "../components";
import { h, replace, uid } from "../dom";
import { WHEELS, num, vinProblem, wheelName } from "../format";
import { CONDITIONS, jointPlayLook } from "../grades";
import { wheelCard } from "../result";
import { t, type MessageKey } from "../i18n";

const EFFECT_KEYS: Record<Effect, MessageKey> = {
  sliding_friction: "effect.sliding_friction",
  wheel_hop: "effect.wheel_hop",
  damper_power_law: "effect.damper_power_law",
  progressive_spring: "effect.progressive_spring",
  tyre_nonlinearity: "effect.tyre_nonlinearity",
  plate_inertia: "effect.plate_inertia",
};

/** An engine effect in the current language ("Sliding (Coulomb) friction of the suspension"). */
export function effectName(e: Effect): string {
  return t(EFFECT_KEYS[e]);
}

/** Whether `e` is one of the engine's effects. */
export function isEffect(e: string): e is Effect {
  return Object.prototype.hasOwnProperty.call(EFFECT_KEYS, e);
}

/** The platform modes in words (the form's choices and the result's facts). */
const MODE_LABELS: Record<PlatformMode, MessageKey> = {
  mixed: "sim.modeMixed",
  vertical: "sim.modeVertical",
  lateral: "sim.modeLateral",
};

/** Effects available to a model kind: all for non-linear, plate inertia only for linear. */
export function switchableEffects(model: "linear" | "nonlinear"): readonly Effect[] {
  return model === "linear" ? ["plate_inertia"] : EFFECTS;
}

export interface SimForm {
  vehicle_model: string;
  model: "linear" | "nonlinear";
  damper: "setting" | "scale" | "theta1";
  setting_scale: string; // the chosen table row's damper scale
  damper_scale: string;
  theta1: string;
  effectsOn: Effect[];
  friction_n: string;
  noise: boolean;
  seed: string;
  wheel: WheelId;
  /** A MacPherson corner on the multi-purpose platform instead of a quarter car. */
  corner?: { condition: string; mode: PlatformMode };
}

/** The request body for the form (a table setting is sent as its exact damper scale). */
/** The form's request: it always names the wheel. */
export type SimulationRequest = ApiSimulationRequest & { wheel: WheelId };

export function simulationRequest(f: SimForm, seed: number): SimulationRequest {
  if (f.corner) {
    // The corner's own options only: the quarter-car ones would be refused.
    return { vehicle_model: f.vehicle_model, condition: f.corner.condition, mode: f.corner.mode, noise: f.noise, seed, wheel: f.wheel };
  }
  const allowed = switchableEffects(f.model);
  const req: SimulationRequest = {
    vehicle_model: f.vehicle_model,
    model: f.model,
    without: allowed.filter((e) => !f.effectsOn.includes(e)),
    noise: f.noise,
    seed,
    wheel: f.wheel,
  };
  const n = (s: string) => (s.trim() === "" ? undefined : Number(s));
  if (f.damper === "setting") req.damper_scale = n(f.setting_scale);
  if (f.damper === "scale") req.damper_scale = n(f.damper_scale);
  if (f.damper === "theta1") req.theta1 = n(f.theta1);
  const fr = n(f.friction_n);
  if (fr !== undefined && f.model === "nonlinear" && f.effectsOn.includes("sliding_friction")) req.friction_n = fr;
  return req;
}

/** Whether a MacPherson simulation has finished in this tab (the engine has compiled it). */
let cornerCompiled = false;

/**
 * The result where the eye is: below the form on a tablet, beside it on a desktop (where the
 * Run button is at the bottom of a long form); at once, since a smooth scroll is cut short
 * when the charts mount.
 */
function showInView(el: HTMLElement): void {
  el.scrollIntoView({ block: "start" });
}

export async function renderSimulate(ctx: PageContext): Promise<void> {
  ctx.setTitle(t("nav.simulate"));
  const api = ctx.app.api;
  ctx.root.append(pageHeader(t("sim.heading"), simulatedBadge()));
  const holder = h("div", null, loading(t("common.loadingModels")));
  ctx.root.append(holder);
  const all = await api.get<VehicleModelInfo[]>("/api/v1/vehicle-models", { signal: ctx.signal });
  // Quarter cars first: the stand test is the usual one (and the first is preselected).
  const models = [...all.filter((m) => m.kind === "quarter-car"), ...all.filter((m) => m.kind === "macpherson-front")];
  const others = all.filter((m) => !models.includes(m));
  const isCorner = () => models.find((m) => m.name === vm.value)?.kind === "macpherson-front";

  const ids = {
    vm: uid("vm"), setting: uid("setting"), scale: uid("scale"), theta: uid("theta"),
    fr: uid("fr"), seed: uid("seed"), wheel: uid("wheel"), noise: uid("noise"),
    condition: uid("condition"), mode: uid("mode"),
  };
  const vm = h("select", { id: ids.vm, name: "vehicle_model" },
    models.map((m) => h("option", { value: m.name }, `${m.name} \u2014 ${m.description}`)));
  const preset = ctx.query.get("vehicle");
  if (preset && models.some((m) => m.name === preset)) vm.value = preset;
  const radio = (name: string, value: string, label: string, checked = false) => {
    const id = uid(name);
    const input = h("input", { type: "radio", name, value, id, checked });
    return { input, el: h("div", { class: "choice" }, input, h("label", { for: id }, label)) };
  };
  const mNon = radio("model", "nonlinear", t("model.nonlinear"), true);
  const mLin = radio("model", "linear", t("model.linear"));
  const dSet = radio("damper", "setting", t("sim.tableSetting"), true);
  const dScale = radio("damper", "scale", t("cal.damperScale"));
  const dTheta = radio("damper", "theta1", t("sim.dampingTheta"));
  const setting = h("select", { id: ids.setting, "aria-label": t("sim.settingLabel") });
  const scale = h("input", { id: ids.scale, type: "number", step: "0.01", min: "0.01", max: "10", value: "1", "aria-label": t("sim.scaleLabel") });
  const theta = h("input", { id: ids.theta, type: "number", step: "0.005", min: "0.005", max: "2.9", value: "0.2", "aria-label": t("sim.thetaLabel") });
  const effectBoxes = new Map<Effect, HTMLInputElement>();
  const effectList = h("div", { class: "checks" }, EFFECTS.map((e) => {
    const id = uid(e);
    const box = h("input", { type: "checkbox", id, checked: true, value: e });
    effectBoxes.set(e, box);
    return h("div", { class: "choice" }, box, h("label", { for: id }, effectName(e)));
  }));
  const friction = h("input", { id: ids.fr, type: "number", min: "0", max: "2000", step: "1", placeholder: t("sim.modelsOwn") });
  const noise = h("input", { id: ids.noise, type: "checkbox", checked: true });
  const seed = h("input", { id: ids.seed, type: "number", min: "0", max: "4294967295", step: "1", placeholder: t("sim.random") });
  const wheel = h("select", { id: ids.wheel }, WHEELS.map((w) => h("option", { value: w, selected: w === "RL" }, `${w} \u2013 ${wheelName(w)}`)));
  const settingsNote = h("p", { class: "hint", "aria-live": "polite" });
  const condition = h("select", { id: ids.condition, name: "condition" },
    CONDITIONS.map((c) => h("option", { value: c }, `${jointPlayLook(c).words} (${c.replace(/_/g, " ")})`)));
  const mode = h("select", { id: ids.mode, name: "mode" },
    (["mixed", "vertical", "lateral"] as const).map((v) => h("option", { value: v }, t(MODE_LABELS[v]))));
  const run = h("button", { type: "submit", class: "btn btn-primary btn-wide" }, t("sim.run"));
  const out = h("div", { class: "sim-result", "aria-live": "polite" });

  const form = h("form", { class: "form sim-form card" },
    h("div", { class: "field" }, h("label", { for: ids.vm }, t("common.vehicleModel")), vm,
      others.length ? h("p", { class: "hint" }, t("sim.notSimulated", { names: others.map((o) => o.name).join(", ") })) : null),
    h("fieldset", { class: "corner-only" }, h("legend", null, t("sim.corner")),
      h("div", { class: "field-row" },
        h("div", { class: "field" }, h("label", { for: ids.condition }, t("sim.jointCondition")), condition),
        h("div", { class: "field" }, h("label", { for: ids.mode }, t("sim.platformMode")), mode))),
    h("fieldset", { class: "quarter-car-only" }, h("legend", null, t("sim.model")), h("div", { class: "choices-inline" }, mNon.el, mLin.el)),
    h("fieldset", { class: "quarter-car-only" }, h("legend", null, t("sim.damper")),
      h("div", { class: "damper-grid" },
        dSet.el, setting,
        dScale.el, scale,
        dTheta.el, theta),
      settingsNote),
    h("fieldset", { class: "quarter-car-only" }, h("legend", null, t("sim.effects")), effectList,
      h("div", { class: "field field-narrow" }, h("label", { for: ids.fr }, t("sim.frictionAts")), friction)),
    h("fieldset", null, h("legend", null, t("session.stand")),
      h("div", { class: "field-row" },
        h("div", { class: "field" }, h("label", { for: ids.wheel }, t("common.wheel")), wheel),
        h("div", { class: "field" }, h("label", { for: ids.seed }, t("sim.seed")), seed),
        h("div", { class: "choice choice-top" }, noise, h("label", { for: ids.noise }, t("sim.sensorNoise"))))),
    h("div", { class: "actions" }, run),
  );
  replace(holder, h("div", { class: "sim-layout" }, form, out));

  const damperMode = (): SimForm["damper"] =>
    dScale.input.checked ? "scale" : dTheta.input.checked ? "theta1" : "setting";
  const modelKind = (): "linear" | "nonlinear" => (mLin.input.checked ? "linear" : "nonlinear");
  const syncEnabled = () => {
    const corner = isCorner();
    for (const el of form.querySelectorAll<HTMLElement>(".quarter-car-only")) el.hidden = corner;
    for (const el of form.querySelectorAll<HTMLElement>(".corner-only")) el.hidden = !corner;
    const mode = damperMode();
    setting.disabled = mode !== "setting";
    scale.disabled = mode !== "scale";
    theta.disabled = mode !== "theta1";
    const allowed = switchableEffects(modelKind());
    for (const [e, box] of effectBoxes) box.disabled = !allowed.includes(e);
    friction.disabled = modelKind() === "linear" || !effectBoxes.get("sliding_friction")!.checked;
  };
  for (const r of [mNon, mLin, dSet, dScale, dTheta]) r.input.addEventListener("change", syncEnabled);
  effectBoxes.get("sliding_friction")!.addEventListener("change", syncEnabled);

  let settingsSeq = 0;
  async function loadSettings(): Promise<void> {
    const my = ++settingsSeq;
    if (isCorner()) {
      // A corner has no damper table (its settings are the joint conditions).
      if (!wheel.value.startsWith("F")) wheel.value = "FL";
      syncEnabled();
      return;
    }
    setting.disabled = true;
    replace(setting, h("option", null, t("sim.loadingOption")));
    replace(settingsNote);
    try {
      // The linear curve is quick and has the same table points as the non-linear one.
      const cal = await api.get<CalibrationCurve>(`/api/v1/vehicle-models/${encodeURIComponent(vm.value)}/calibration`, {
        query: { model: "linear" },
        signal: ctx.signal,
      });
      if (my !== settingsSeq) return;
      const rows = tableSettings(cal.points);
      replace(setting, rows.map((r) => h("option", { value: String(r.damper_scale), selected: r.damper_scale === 1 },
        t("sim.settingOption", { n: r.setting, theta: num(r.theta1, 3) }))));
      replace(settingsNote, t("sim.settingsNote", { n: rows.length }));
    } catch (err) {
      if (isAbort(err)) return;
      replace(setting);
      replace(settingsNote, errorBox(err, t("sim.settingsFailed")));
    }
    syncEnabled();
  }
  vm.addEventListener("change", () => void loadSettings());
  syncEnabled();
  void loadSettings();

  const charts: ChartHandle[] = [];
  ctx.signal.addEventListener("abort", () => charts.forEach((c) => c.destroy()));

  const readForm = (): SimForm => ({
    vehicle_model: vm.value,
    model: modelKind(),
    damper: damperMode(),
    setting_scale: setting.value,
    damper_scale: scale.value,
    theta1: theta.value,
    effectsOn: EFFECTS.filter((e) => effectBoxes.get(e)!.checked),
    friction_n: friction.value,
    noise: noise.checked,
    seed: seed.value,
    wheel: wheel.value as WheelId,
    corner: isCorner() ? { condition: condition.value, mode: mode.value as PlatformMode } : undefined,
  });

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const f = readForm();
    const seedValue = f.seed.trim() === "" ? Math.floor(Math.random() * 2 ** 31) : Number(f.seed);
    const req = simulationRequest(f, seedValue);
    run.disabled = true;
    const started = Date.now();
    const elapsed = h("span", { class: "muted" }, "");
    // A MacPherson run can take half a minute: say that it is working, and for how long.
    const tick = setInterval(() => {
      elapsed.textContent = ` ${num((Date.now() - started) / 1000, 0)}\u00a0s`;
    }, 1000);
    // The engine compiles a MacPherson corner model on its first run after the service starts.
    const firstCorner = f.corner !== undefined && !cornerCompiled;
    replace(
      out,
      h(
        "div",
        { class: "card", "data-testid": "sim-running" },
        h("p", { class: "loading", role: "status" }, h("span", { class: "spinner" }), t("sim.running"), elapsed),
        firstCorner
          ? h("p", { class: "hint", "data-testid": "first-run-note" }, t("sim.firstRun"))
          : null,
        progressBar(null, t("sim.progress")),
      ),
    );
    showInView(out);
    try {
      const answer = await api.post<SimulationAnswer>("/api/v1/simulations", { json: req, signal: ctx.signal });
      if (f.corner !== undefined) cornerCompiled = true;
      showResult(req, answer);
      showInView(out);
    } catch (err) {
      if (!isAbort(err)) replace(out, errorBox(err, t("sim.failed")));
    } finally {
      clearInterval(tick);
      run.disabled = false;
    }
  });

  function showResult(req: SimulationRequest, answer: SimulationAnswer, stored?: Measurement): void {
    charts.splice(0).forEach((c) => c.destroy());
    const s = answer.simulation;
    const result = stored?.result ?? answer.result;
    const card = wheelCard({
      app: ctx.app,
      signal: ctx.signal,
      wheel: req.wheel,
      result,
      measurement: stored,
      simulated: true,
      onUpdated: (fresh) => showResult(req, answer, fresh),
    });
    const phase = isJointPlay(result) ? null : result;
    const phaseFig = phase
      ? figure(
          t("sim.phiCaption"),
          t("sim.phiSummary", { phi: num(phase.phi_min_deg, 1) }),
        )
      : null;
    const lat = result.lateral ?? null;
    const lateralFig = lat
      ? figure(
          t("sim.wyCaption"),
          t("sim.wySummary", { level: num(lat.w_y_mean, 3) }),
        )
      : null;
    const what = facts(
      "theta1" in s
        ? [
            [t("common.vehicleModel"), s.vehicle_model],
            [t("sim.model"), req.model === "linear" ? t("model.linear") : t("model.nonlinear")],
            [t("cal.damperScale"), num(s.damper_scale, 3)],
            ["\u03b81", `${num(s.theta1, 3)} (${s.theta1_source})`],
            [t("sim.effectsOn"), s.effects.length ? s.effects.map((e) => (isEffect(e) ? effectName(e) : e)).join("; ") : t("common.none")],
            [t("sim.frictionAtsShort"), `${num(s.ats1_n, 0)}\u00a0N`],
            [t("sim.noise"), req.noise ? t("sim.noiseOn", { seed: String(req.seed) }) : t("sim.noiseOff")],
          ]
        : [
            [t("common.vehicleModel"), s.vehicle_model],
            [t("sim.jointCondition"), jointPlayLook(s.condition).words],
            [t("sim.platformMode"), s.mode in MODE_LABELS ? t(MODE_LABELS[s.mode as PlatformMode]) : s.mode],
            [t("cal.damperScale"), num(s.damper_scale, 3)],
            [t("sim.noise"), req.noise ? t("sim.noiseOn", { seed: String(req.seed) }) : t("sim.noiseOff")],
          ],
      "facts facts-inline",
    );
    const storeArea = h("div", { class: "store-area" });
    if (stored || answer.stored) {
      const sid = stored?.test_session_id ?? answer.stored!.test_session_id;
      replace(storeArea, infoBox(`\u2714 ${t("sim.storedAs")} `, h("a", { href: `/sessions/${sid}` }, t("upload.openSessionN", { id: sid }))));
    } else {
      replace(storeArea, storeForm(req, answer));
    }
    replace(out, h("section", { class: "card", "aria-labelledby": "sim-h" },
      h("h2", { id: "sim-h" }, `${t("sim.result")} `, simulatedBadge()), what, card, phaseFig?.fig ?? null, lateralFig?.fig ?? null, storeArea));
    if (phase && phaseFig) charts.push(phiChart(phaseFig.box, [{ wheel: req.wheel, result: phase }]));
    if (lat && lateralFig) charts.push(lateralChart(lateralFig.box, lat));
  }

  function storeForm(req: SimulationRequest, answer: SimulationAnswer): HTMLElement {
    const id = uid("store-vin");
    const vin = h("input", { id, class: "mono", maxlength: "17", autocomplete: "off", spellcheck: "false", value: ctx.query.get("vin") ?? "" });
    const status = h("div", { "aria-live": "polite" });
    const btn = h("button", { type: "submit", class: "btn" }, t("sim.store"));
    const f = h("form", { class: "form store-form" },
      h("h3", null, t("sim.storeHeading")),
      h("p", { class: "hint" }, t("sim.storeHint")),
      h("div", { class: "search-row" }, h("div", { class: "field" }, h("label", { for: id }, t("common.vin")), vin), btn),
      status);
    f.addEventListener("submit", async (e) => {
      e.preventDefault();
      const v = vin.value.trim().toUpperCase();
      const problem = vinProblem(v);
      if (problem) {
        replace(status, h("p", { class: "msg msg-error", role: "alert" }, `${problem}.`));
        vin.focus();
        return;
      }
      btn.disabled = true;
      replace(status, loading(t("sim.storing")));
      try {
        const stored = await api.post<SimulationAnswer>("/api/v1/simulations", { json: { ...req, store: { vin: v } }, signal: ctx.signal });
        const m = await api.get<Measurement>(`/api/v1/measurements/${stored.stored!.id}`, { signal: ctx.signal });
        showResult(req, { ...answer, stored: stored.stored, result: stored.result }, m);
      } catch (err) {
        if (!isAbort(err)) replace(status, errorBox(err, t("common.notStored")));
        btn.disabled = false;
      }
    });
    return f;
  }
}

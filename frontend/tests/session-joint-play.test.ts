// @vitest-environment happy-dom
import { describe, expect, it, vi } from "vitest";
import type { PageContext } from "../src/app";
import type { GradingScheme, JointPlayResult, LateralResult, Measurement, TestSession } from "../src/api/types";
import { setGradingScheme } from "../src/grades";
import grading from "./fixtures/grading.json";

// The charts draw on a canvas (not in happy-dom): record what they are given instead.
const drawn = vi.hoisted(() => ({ lateral: [] as LateralResult[], phi: 0 }));
vi.mock("../src/charts", async (original) => {
  const real = await original<typeof import("../src/charts")>();
  const handle = (el: HTMLElement) => ({ el, plot: null as never, destroy() {}, redraw() {} });
  return {
    ...real,
    lateralChart: (el: HTMLElement, lat: LateralResult) => (drawn.lateral.push(lat), handle(el)),
    phiChart: (el: HTMLElement) => (drawn.phi++, handle(el)),
  };
});

const { renderSession } = await import("../src/pages/session");
// The app loads the service's scheme before it renders a page.
setGradingScheme(grading as GradingScheme);

const f = [24, 20, 16, 12, 8, 4];
const ref = (condition: string, probability: number, level: number) => ({
  condition,
  probability,
  damper_scale: 1,
  nuisance: {},
  rms_departure_sigma: 0,
  mean_difference_pct: 0,
  f_hz: f,
  w_y: f.map(() => level),
});
const jointPlay: JointPlayResult = {
  test_kind: "joint_play",
  wheel: "FL",
  simulated: true,
  phi_min_deg: null,
  phi_min_uncertainty_deg: null,
  f_at_phi_min_hz: null,
  phi_min_uncorrected_deg: null,
  f_at_phi_min_uncorrected_hz: null,
  band_hz: null,
  band_edge_minimum: null,
  grade: null,
  grade_words: null,
  grade_scheme: null,
  egea_pass: null,
  egea: null,
  eusama_adhesion_pct: null,
  f_at_eusama_min_hz: null,
  rfa_max_pct: null,
  tyre_rigidity_n_per_mm: null,
  tyre_rigidity_flag: null,
  theta1_estimate: null,
  curve: null,
  friction: null,
  model: { name: "citroen-ax-front", identified: false, parameters: null, uncertainties: null },
  data_quality: { status: "ok", checks: [] },
  warnings: [
    {
      code: "joint_play_suspected",
      message: "joint play suspected: W_y departs from the sound corner beyond this measurement's scatter (216.0 sigma); most likely bush_damage (100%)",
      template: null,
      params: null,
    },
  ],
  static_load_n: 2163.1,
  plate_mass_kg: 12,
  acceleration_source: "accelerometer",
  static_load_source: "rest_period",
  force_delay_s: 0,
  rundown_slope_hz_per_s: -1,
  sample_rate_hz: 1000,
  duration_s: 15,
  code_version: "0.1.0",
  verdict: {
    code: "joint_play_suspected",
    severity: "fail",
    headline: "Joint play suspected: damaged arm bushes (100 %)",
    action: "inspect the FL arm bushes and replace the damaged ones",
  },
  lateral: {
    mode: "lateral",
    band_hz: [4, 24],
    f_z0_n: 2163.1,
    vertical_amplitude_m: 0.0002,
    lateral_amplitude_m: 0.003,
    w_y_curve: { f_hz: f, w_y: [0.11, 0.1, 0.1, 0.09, 0.09, 0.08] },
    w_y_mean: 0.095,
    w_y_max: 0.11,
    f_at_w_y_max_hz: 24,
    model: "citroen-ax-front",
    condition: "bush_damage",
    confidence: 0.998,
    departure_from_good_sigma: 216,
    warning: "joint play suspected: W_y departs from the sound corner beyond this measurement's scatter (216.0 sigma); most likely bush_damage (100%)",
    warning_template: null,
    warning_params: null,
    play_probability: 0.999,
    recommended_mode: null,
    references: [
      ref("good", 0.001, 0.1),
      ref("ball_joint_backlash", 0.0005, 0.12),
      ref("bush_damage", 0.998, 0.095),
      ref("strut_mount_backlash", 0.0005, 0.1),
    ],
  },
};

const measurement: Measurement = {
  id: 7,
  test_session_id: 3,
  wheel: "FL",
  simulated: true,
  filename: "fl.csv",
  sha256: "0".repeat(64),
  sample_rate_hz: 1000,
  duration_s: 15,
  created_at: "2026-12-12T10:00:00Z",
  code_version: "0.1.0",
  result: jointPlay,
  status: "current",
  superseded_by: null,
  note: null,
  void_reason: null,
  voided_at: null,
};

const retested: Measurement = { ...measurement, id: 6, filename: "fl-first.csv", status: "superseded", superseded_by: 7 };

const session: TestSession = {
  id: 3,
  vehicle_id: 1,
  vehicle: { id: 1, vin: "VF7ZAKFZ0J0000001", registration: null, make: "Citroen", model: "AX", year: null, vehicle_model_name: "citroen-ax-front" },
  started_at: "2026-12-12T10:00:00Z",
  odometer_km: null,
  technician: null,
  stand: null,
  tyre_pressures_bar: {},
  simulated: true,
  measurements: [retested, measurement],
  latest_per_wheel: { FL: 7 },
  axles: [{ axle: "front", left_measurement_id: 7, right_measurement_id: null, relative: null, relative_note: null }],
  axle_verdicts: [
    {
      axle: "front",
      code: "joint_play_suspected",
      severity: "fail",
      headline: "Front axle fails: joint play suspected, damaged arm bushes (FL)",
      actions: ["inspect the FL arm bushes and replace the damaged ones", "test FR too: the left/right comparison needs both wheels"],
    },
  ],
  vehicle_verdict: {
    code: "joint_play_suspected",
    severity: "fail",
    headline: "Front axle fails: joint play suspected, damaged arm bushes (FL)",
    actions: ["inspect the FL arm bushes and replace the damaged ones", "test FR too: the left/right comparison needs both wheels"],
  },
};

describe("session page with a joint-play wheel", () => {
  it("shows the condition in big words and the W_y chart, with no grade", async () => {
    const root = document.createElement("div");
    document.body.append(root);
    const ctx = {
      app: { api: { get: async () => structuredClone(session), post: async () => ({}) } },
      params: { id: "3" },
      query: new URLSearchParams(),
      signal: new AbortController().signal,
      root,
      setTitle: () => undefined,
    } as unknown as PageContext;
    await renderSession(ctx);

    const card = root.querySelector<HTMLElement>('[data-testid="wheel-FL"]')!;
    expect(card).not.toBeNull();
    expect(card.classList.contains("joint-play")).toBe(true);
    expect([...card.classList].some((c) => c.startsWith("grade-"))).toBe(false);
    expect(card.querySelector('[data-testid="test-kind"]')!.textContent).toBe(
      "Joint-play test (lateral mode): no phase-angle grade",
    );
    expect(card.querySelector('[data-testid="joint-condition"]')!.textContent).toContain("Damaged arm bushes");
    expect(card.textContent).toContain("Confidence 100");
    expect(card.textContent).toContain("joint play suspected");
    // No invented phase-angle numbers or grade.
    expect(card.querySelector('[data-testid="phi-min"]')).toBeNull();
    expect(card.querySelector('[data-testid="grade"]')).toBeNull();
    expect(card.querySelector('[data-testid="friction"]')).toBeNull();
    expect(card.textContent).not.toMatch(/EGEA|EUSAMA|RFAmax|\u03a6min/);
    // The service's verdict carries the card, and the visit's verdict heads the page.
    expect(card.querySelector('[data-testid="verdict"]')!.textContent).toBe(jointPlay.verdict!.headline);
    expect(card.classList.contains("severity-fail")).toBe(true);
    const top = root.querySelector('[data-testid="vehicle-verdict"]')!;
    expect(top.querySelector('[data-testid="vehicle-verdict-headline"]')!.textContent).toBe(session.vehicle_verdict!.headline);
    expect([...top.querySelectorAll("li")].map((li) => li.textContent)).toEqual([
      "Inspect the FL arm bushes and replace the damaged ones",
      "Test FR too: the left/right comparison needs both wheels",
    ]);
    expect(root.querySelector('[data-testid="axle-verdict-front"]')).not.toBeNull();
    // The first recording of FL was replaced by a re-test: listed, never hidden.
    const earlier = root.querySelector('[data-testid="earlier-FL"]')!;
    expect(earlier.querySelector('[data-status="superseded"]')!.textContent).toContain("fl-first.csv");

    // The W_y chart with the four references; no phase chart for the axle.
    const lateral = root.querySelector('[data-testid="lateral-FL"]')!;
    expect(lateral.textContent).toContain("Most likely: Damaged arm bushes");
    expect(drawn.lateral).toHaveLength(1);
    expect(drawn.lateral[0]!.references!.map((r) => r.condition)).toEqual([
      "good",
      "ball_joint_backlash",
      "bush_damage",
      "strut_mount_backlash",
    ]);
    expect(drawn.phi).toBe(0);
  });
});

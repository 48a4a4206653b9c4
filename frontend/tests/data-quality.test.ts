// @vitest-environment happy-dom
import { describe, expect, it } from "vitest";
import type { App } from "../src/app";
import type { PhaseResult } from "../src/api/types";
import { wheelCard } from "../src/result";

const f = [24, 20, 16, 12, 8, 4];
const unusable: PhaseResult = {
  test_kind: "phase",
  wheel: "RL",
  simulated: true,
  phi_min_deg: 225.3,
  phi_min_uncertainty_deg: 0.2,
  f_at_phi_min_hz: 9.1,
  phi_min_uncorrected_deg: 210.0,
  f_at_phi_min_uncorrected_hz: 9.0,
  band_hz: [4, 18],
  band_edge_minimum: false,
  grade: null,
  grade_words: null,
  grade_scheme: "phase-angle method",
  egea_pass: null,
  egea: null,
  eusama_adhesion_pct: 30,
  f_at_eusama_min_hz: 13,
  rfa_max_pct: 50,
  tyre_rigidity_n_per_mm: 250,
  tyre_rigidity_flag: null,
  theta1_estimate: null,
  curve: {
    f_hz: f,
    phi_deg: f.map(() => 225),
    phi_uncorrected_deg: f.map(() => 210),
    dyn_stiffness_n_per_m: f.map(() => 1e5),
    f_dz_amplitude_n: f.map(() => 300),
    harmonic2_rel: f.map(() => 0.01),
    harmonic3_rel: f.map(() => 0.01),
    f_op_min_n: f.map(() => 1000),
    contact_loss_fraction: f.map(() => 0),
  },
  friction: null,
  model: { name: null, identified: false, parameters: null, uncertainties: null },
  warnings: [{ code: "displacement_inverted", message: "re-test: the displacement signal is inverted", template: null, params: null }],
  data_quality: {
    status: "unusable",
    checks: [
      { code: "accelerometer_agrees", passed: true, value: 1, limit: "gain 1", message: "agrees", template: null, params: null, limit_template: null, limit_params: null },
      { code: "displacement_inverted", passed: false, value: 0.99, limit: 0.75, message: "re-test: the displacement signal is inverted", template: null, params: null, limit_template: null, limit_params: null },
    ],
  },
  verdict: {
    code: "retest_data_quality",
    severity: "retest",
    headline: "Re-test: the recording is unusable (the displacement signal is inverted)",
    action: "re-test RL: the displacement signal is inverted",
  },
  lateral: null,
  static_load_n: 1913,
  plate_mass_kg: 14.5,
  acceleration_source: "accelerometer",
  static_load_source: "rest_period",
  force_delay_s: 0,
  rundown_slope_hz_per_s: 2,
  sample_rate_hz: 1000,
  duration_s: 15,
  code_version: "0.1.0",
};

describe("a result without a grade", () => {
  it("says plainly that there is no grade and why", () => {
    const card = wheelCard({ app: {} as App, signal: new AbortController().signal, wheel: "RL", result: unusable });
    expect(card.querySelector('[data-testid="grade"]')?.textContent).toContain("No grade");
    const box = card.querySelector('[data-testid="data-quality"]');
    expect(box?.getAttribute("data-status")).toBe("unusable");
    expect(box?.querySelector('[data-code="displacement_inverted"]')?.textContent).toContain("inverted");
    // The passed check is not listed, and the reason is not repeated among the warnings.
    expect(box?.querySelector('[data-code="accelerometer_agrees"]')).toBeNull();
    expect(card.querySelector('.warnings [data-code="displacement_inverted"]')).toBeNull();
  });
});

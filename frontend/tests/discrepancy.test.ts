// @vitest-environment happy-dom
import { describe, expect, it } from "vitest";
import type { DiscrepancyStep, HistoryPoint } from "../src/api/types";
import { defaultSelection, discrepancyRequest, effectLabel, stepParams } from "../src/pages/discrepancy";

const point = (id: number, at: string): HistoryPoint => ({
  measurement_id: id,
  test_session_id: 1,
  tested_at: at,
  wheel: "RL",
  phi_min_deg: 40,
  grade: "strong",
  egea_pass: true,
  simulated: true,
  friction_warning: null,
});

describe("discrepancy page helpers", () => {
  it("checks the newest three tests by default", () => {
    const history = [
      point(1, "2026-01-01T10:00:00Z"),
      point(2, "2026-03-01T10:00:00Z"),
      point(3, "2026-02-01T10:00:00Z"),
      point(4, "2026-04-01T10:00:00Z"),
    ];
    expect(defaultSelection(history)).toEqual([4, 2, 3]);
    expect(defaultSelection(history.slice(0, 2))).toEqual([2, 1]);
  });

  it("builds the request body the service expects", () => {
    expect(discrepancyRequest([4, 2], "nonlinear", ["wheel_hop"])).toEqual({
      measurement_ids: [4, 2],
      base: { model: "nonlinear", without: ["wheel_hop"] },
    });
  });

  it("writes fitted parameters with their uncertainty and unit", () => {
    const step: DiscrepancyStep = {
      effect: "sliding_friction",
      kind: "parametric",
      params: { ats1_n: 41.234 },
      uncertainty: { ats1_n: 3.5 },
      score_delta: 120,
      gap_after: 1.1,
      variance_after: 1.0,
      trials: [],
    };
    expect(stepParams(step, { ats1_n: { value: 41.234, uncertainty: 3.5, unit: "N" } })).toEqual([
      "ats1_n = 41.234 \u00b1 3.500 N",
    ]);
    expect(effectLabel("sliding_friction")).toContain("friction");
    expect(effectLabel("something_new")).toBe("something new");
  });
});

// @vitest-environment happy-dom
import { describe, expect, it } from "vitest";
import type { DiscrepancyResult, DiscrepancyStep, HistoryPoint } from "../src/api/types";
import {
  bicChange,
  defaultSelection,
  discrepancyRequest,
  effectLabel,
  isLateral,
  jointPlay,
  rankWhere,
  resultHeadline,
  stepParams,
  stepWhere,
  testSummary,
} from "../src/pages/discrepancy";

const point = (id: number, at: string): HistoryPoint => ({
  measurement_id: id,
  test_session_id: 1,
  tested_at: at,
  wheel: "RL",
  test_kind: "phase",
  phi_min_deg: 40,
  grade: "strong",
  egea_pass: true,
  data_quality: "ok",
  simulated: true,
  friction_warning: null,
  joint_play_condition: null,
  joint_play_warning: null,
  verdict_code: "damper_ok",
  verdict_severity: "ok",
  verdict_headline: "Damper OK",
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

  it("lists a test by its Phi_min, a joint-play test by its condition", () => {
    expect(testSummary(point(1, "2026-01-01T10:00:00Z"))).toBe("\u03a6min 40.0\u00b0");
    const lateral: HistoryPoint = {
      ...point(2, "2026-01-02T10:00:00Z"),
      phi_min_deg: null,
      grade: null,
      egea_pass: null,
      test_kind: "joint_play",
      joint_play_condition: "ball_joint_backlash",
    };
    expect(testSummary(lateral)).toBe("joint-play test: play at the ball joint");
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
      joint: null,
      alternatives: [],
    };
    expect(stepParams(step, { ats1_n: { value: 41.234, uncertainty: 3.5, unit: "N", note: null } })).toEqual([
      "ats1_n = 41.234 \u00b1 3.500 N",
    ]);
    expect(effectLabel("sliding_friction")).toContain("friction");
    expect(effectLabel("something_new")).toBe("something new");
  });

  it("names the joint of a lateral run with gap and restitution in their units", () => {
    const step: DiscrepancyStep = {
      effect: "joint_backlash",
      kind: "structural",
      joint: "ball_joint",
      alternatives: ["bush"],
      params: { ball_joint_gap_mm: 0.9645, ball_joint_restitution: 0.5998 },
      uncertainty: { ball_joint_gap_mm: 0.0263, ball_joint_restitution: 0.2 },
      score_delta: 44,
      gap_after: 0,
      variance_after: 0.96,
      trials: [],
    };
    const parameters = {
      ball_joint_gap_mm: { value: 0.9645, uncertainty: 0.0263, unit: "mm", note: null },
      ball_joint_restitution: { value: 0.5998, uncertainty: 0.2, unit: "1", note: "prior" },
    };
    expect(effectLabel("joint_backlash")).toContain("Joint play");
    expect(stepWhere(step)).toContain("at the ball joint");
    expect(stepWhere(step)).toContain("arm bushes");
    expect(stepParams(step, parameters)).toEqual([
      "ball_joint_gap_mm = 0.965 \u00b1 0.026 mm",
      "ball_joint_restitution = 0.600 \u00b1 0.200 (prior)",
    ]);
    const res = { workflow: "lateral", named_joints: ["ball_joint"], parameters } as unknown as DiscrepancyResult;
    expect(isLateral(res)).toBe(true);
    expect(isLateral({ ...res, workflow: "vertical" })).toBe(false);
    const [line] = jointPlay(res);
    expect(line).toContain("Ball joint");
    expect(line).toContain("gap 0.96 \u00b1 0.03\u00a0mm");
    expect(line).toContain("restitution 0.60 \u00b1 0.20 (prior)");
  });
});

describe("the model check's result in words", () => {
  it("names the effects in words in its headline, not by their ids", () => {
    const headline = resultHeadline({
      message: "missing: sliding_friction, tyre_stiffness; a gap of 1.20 remains that no candidate explains",
      named_effects: ["sliding_friction", "tyre_stiffness"],
    });
    expect(headline).toBe(
      "Missing: sliding (Coulomb) friction of the suspension, tyre stiffness; a gap of 1.20 remains that no candidate explains",
    );
    expect(headline).not.toMatch(/_/);
  });

  it("ranks the differences by significance, the first few shown and the rest apart", () => {
    const items = Array.from({ length: 22 }, (_, i) => ({ significance: (i * 7) % 22, message: `m${i}` }));
    const { top, rest } = rankWhere(items);
    expect(top.map((w) => w.significance)).toEqual([21, 20, 19, 18, 17]);
    expect(rest).toHaveLength(17);
    expect(Math.max(...rest.map((w) => w.significance))).toBe(16);
    expect(rankWhere(items.slice(0, 3)).rest).toEqual([]);
  });

  it("prints the BIC change of a step with the CLI's sign: negative when the effect helps", () => {
    expect(bicChange(118.4)).toBe("\u2212118");
    expect(bicChange(-3)).toBe("+3");
    expect(bicChange(0)).toBe("0");
  });
});

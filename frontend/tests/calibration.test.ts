import { describe, expect, it } from "vitest";
import type { CalibrationCurve, CalibrationPoint } from "../src/api/types";
import { describeInversion, invert, risingPart, tableSettings } from "../src/calibration";
import nonlinear from "./fixtures/calibration-opel-agila-rear-nonlinear.json";
import linear from "./fixtures/calibration-opel-agila-rear-linear.json";

const p = (theta1: number, phi: number | null, extra: Partial<CalibrationPoint> = {}): CalibrationPoint => ({
  theta1,
  damper_scale: theta1 * 2,
  in_table: true,
  phi_min_deg: phi,
  f_at_phi_min_hz: 9,
  band_edge: false,
  ...extra,
});

describe("risingPart", () => {
  it("stops at the highest point and leaves out band-edge and missing minima", () => {
    const pts = [p(0.1, 10), p(0.2, 20), p(0.3, null), p(0.4, 40), p(0.5, 50, { band_edge: true }), p(0.6, 35)];
    expect(risingPart(pts)).toEqual({ theta1: [0.1, 0.2, 0.4], phi: [10, 20, 40] });
  });

  it("drops points that do not rise, until the rest rises strictly", () => {
    const pts = [p(0.1, 10), p(0.2, 9), p(0.3, 9.5), p(0.4, 30)];
    expect(risingPart(pts)).toEqual({ theta1: [0.1, 0.4], phi: [10, 30] });
  });

  it("sorts by theta1", () => {
    expect(risingPart([p(0.3, 30), p(0.1, 10)]).theta1).toEqual([0.1, 0.3]);
  });
});

describe("invert", () => {
  const pts = [p(0.1, 10), p(0.2, 20), p(0.4, 40)];

  it("interpolates linearly on the rising part", () => {
    const inv = invert(pts, 30);
    expect(inv.kind).toBe("inside");
    if (inv.kind === "inside") expect(inv.theta1).toBeCloseTo(0.3, 12);
    expect(invert(pts, 10)).toEqual({ kind: "inside", theta1: 0.1 });
    const top = invert(pts, 40);
    expect(top.kind === "inside" && top.theta1).toBeCloseTo(0.4, 12);
  });

  it("never extrapolates: outside the curve below and above", () => {
    expect(invert(pts, 5)).toEqual({ kind: "below", min: 10, max: 40 });
    expect(invert(pts, 41)).toEqual({ kind: "above", min: 10, max: 40 });
    expect(describeInversion(invert(pts, 41))).toBe("outside the curve (it covers 10.0\u201340.0\u00b0)");
  });

  it("needs two points", () => {
    expect(invert([p(0.1, 10)], 10)).toEqual({ kind: "no-curve" });
    expect(invert(pts, Number.NaN)).toEqual({ kind: "no-curve" });
  });

  it("matches the service's theta1 at the grade boundaries (models/calibration.py)", () => {
    for (const curve of [nonlinear, linear] as CalibrationCurve[]) {
      for (const bound of ["30", "60", "90"]) {
        const server = curve.theta1_at_phi_min_deg[bound];
        const inv = invert(curve.points, Number(bound));
        if (server === null || server === undefined) {
          expect(inv.kind).not.toBe("inside");
        } else {
          expect(inv.kind).toBe("inside");
          if (inv.kind === "inside") expect(inv.theta1).toBeCloseTo(server, 3);
        }
      }
    }
  });

  it("reads theta1 off the real non-linear curve of the Opel Agila", () => {
    const inv = invert((nonlinear as CalibrationCurve).points, 45);
    expect(inv.kind === "inside" && inv.theta1).toBeCloseTo(0.1399, 3);
    expect(describeInversion(inv)).toBe("\u03b81 = 0.140");
  });
});

describe("tableSettings", () => {
  it("numbers the table rows 1..n by damper scale", () => {
    const rows = tableSettings((nonlinear as CalibrationCurve).points);
    expect(rows).toHaveLength(19);
    expect(rows[0]).toEqual({ setting: 1, theta1: 0.055, damper_scale: 0.12 });
    expect(rows[9]).toEqual({ setting: 10, theta1: 0.12, damper_scale: 0.27 });
    expect(rows[17]!.damper_scale).toBe(1);
  });
});

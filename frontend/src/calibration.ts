// Inversion of a calibration curve Phi_min(theta1): theta1 for a measured Phi_min, read on the
// curve's rising part only (as models/calibration.py does), never extrapolated.

import type { CalibrationPoint } from "./api/types";
import { num } from "./format";
import { t } from "./i18n";

export interface RisingPart {
  theta1: number[];
  phi: number[];
}

/**
 * The invertible part: interior minima (no band-edge point), up to the curve's highest
 * Phi_min, with every point that does not rise above the one before it dropped.
 */
export function risingPart(points: readonly CalibrationPoint[]): RisingPart {
  const pts = points
    .filter((p) => p.phi_min_deg !== null && Number.isFinite(p.phi_min_deg) && !p.band_edge)
    .slice()
    .sort((a, b) => a.theta1 - b.theta1);
  let th = pts.map((p) => p.theta1);
  let phi = pts.map((p) => p.phi_min_deg as number);
  if (phi.length === 0) return { theta1: th, phi };
  let top = 0;
  for (let i = 1; i < phi.length; i++) if (phi[i]! > phi[top]!) top = i;
  th = th.slice(0, top + 1);
  phi = phi.slice(0, top + 1);
  for (;;) {
    const keep = phi.map((v, i) => i === 0 || v > phi[i - 1]!);
    if (keep.every(Boolean)) break;
    th = th.filter((_, i) => keep[i]);
    phi = phi.filter((_, i) => keep[i]);
  }
  return { theta1: th, phi };
}

export type Inversion =
  | { kind: "inside"; theta1: number }
  | { kind: "below"; min: number; max: number }
  | { kind: "above"; min: number; max: number }
  | { kind: "no-curve" };

/** theta1 for a Phi_min on the curve, or where it falls outside the curve's range. */
export function invert(points: readonly CalibrationPoint[], phiMinDeg: number): Inversion {
  const { theta1, phi } = risingPart(points);
  if (phi.length < 2 || !Number.isFinite(phiMinDeg)) return { kind: "no-curve" };
  const min = phi[0]!;
  const max = phi[phi.length - 1]!;
  if (phiMinDeg < min) return { kind: "below", min, max };
  if (phiMinDeg > max) return { kind: "above", min, max };
  for (let i = 1; i < phi.length; i++) {
    const p0 = phi[i - 1]!;
    const p1 = phi[i]!;
    if (phiMinDeg <= p1) {
      const t = (phiMinDeg - p0) / (p1 - p0);
      return { kind: "inside", theta1: theta1[i - 1]! + t * (theta1[i]! - theta1[i - 1]!) };
    }
  }
  return { kind: "inside", theta1: theta1[theta1.length - 1]! };
}

/** The inversion in words: "θ1 = 0.123" or "outside the curve (6.6–89.8°)". */
export function describeInversion(inv: Inversion, digits = 3): string {
  switch (inv.kind) {
    case "inside":
      return `\u03b81 = ${num(inv.theta1, digits)}`;
    case "below":
    case "above":
      return t("calibration.outside", { min: num(inv.min, 1), max: num(inv.max, 1) });
    case "no-curve":
      return t("calibration.noCurve");
  }
}

/** The damper settings of a vehicle model: the curve's table points, numbered 1..n. */
export function tableSettings(
  points: readonly CalibrationPoint[],
): { setting: number; theta1: number; damper_scale: number }[] {
  return points
    .filter((p) => p.in_table)
    .slice()
    .sort((a, b) => a.damper_scale - b.damper_scale)
    .map((p, i) => ({ setting: i + 1, theta1: p.theta1, damper_scale: p.damper_scale }));
}

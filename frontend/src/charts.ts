// Charts (uPlot): Phi(f) of an axle, the Phi_min trend of a vehicle, calibration curves.
// Every chart with Phi on its y axis carries the grade bands of the service's scheme, tinted AND
// labelled (with the grade's symbol, in the service's words), the fail band also hatched. The
// labels sit in a gutter right of the plot, so that no data point is ever drawn over one.

import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type { CalibrationCurve, HistoryPoint, LateralResult, PhaseResult, WheelId } from "./api/types";
import { h } from "./dom";
import { bandLabel, lastIndex, wrapWords } from "./chart-text";
import { GRADE_LOOK, gradeBands, gradeBounds, jointPlayLook } from "./grades";
import { WHEELS, dateTime, num, tickDate, workshopTimeZone } from "./format";
import { t, type MessageKey } from "./i18n";

export interface ChartHandle {
  el: HTMLElement;
  plot: uPlot;
  destroy(): void;
  redraw(): void;
}

let hatch: CanvasPattern | null | undefined;

function hatchPattern(ctx: CanvasRenderingContext2D): CanvasPattern | null {
  if (hatch !== undefined) return hatch;
  const c = document.createElement("canvas");
  c.width = c.height = 10;
  const g = c.getContext("2d");
  if (!g) return (hatch = null);
  g.strokeStyle = "rgba(165, 42, 0, 0.35)";
  g.lineWidth = 1.5;
  g.beginPath();
  g.moveTo(0, 10);
  g.lineTo(10, 0);
  g.stroke();
  hatch = ctx.createPattern(c, "repeat");
  return hatch;
}

/** Width of the band-label gutter right of a Phi chart's plot, CSS px. */
const BAND_GUTTER_PX = 132;
const BAND_FONT_PX = 12;
const BAND_LINE_PX = 15;

/** The right-hand axis that only makes room for the band labels (drawn by `drawGradeBands`). */
export function bandGutterAxis(scaleKey = "y"): uPlot.Axis {
  return {
    scale: scaleKey,
    side: 1,
    size: BAND_GUTTER_PX,
    grid: { show: false },
    ticks: { show: false },
    values: (_u, splits) => splits.map(() => ""),
  };
}

/** Draws the grade bands behind the series, on the scale `scaleKey` (Phi in degrees). */
export function drawGradeBands(u: uPlot, scaleKey = "y"): void {
  const ctx = u.ctx;
  const { left, top, width, height } = u.bbox;
  const sc = u.scales[scaleKey];
  if (!sc || sc.min === undefined || sc.max === undefined || sc.min === null || sc.max === null) {
    return;
  }
  const pxr = uPlot.pxRatio;
  const labels: { lines: string[]; y: number; room: number; color: string }[] = [];
  ctx.save();
  ctx.font = `600 ${Math.round(BAND_FONT_PX * pxr)}px system-ui, sans-serif`;
  for (const band of gradeBands()) {
    const lo = Math.max(band.from, sc.min);
    const hi = Math.min(band.to, sc.max);
    if (hi <= lo) continue;
    const y0 = u.valToPos(hi, scaleKey, true);
    const y1 = u.valToPos(lo, scaleKey, true);
    const look = GRADE_LOOK[band.grade];
    ctx.fillStyle = look.tint;
    ctx.fillRect(left, y0, width, y1 - y0);
    if (band.grade === "fail") {
      const p = hatchPattern(ctx);
      if (p) {
        ctx.fillStyle = p;
        ctx.fillRect(left, y0, width, y1 - y0);
      }
    }
    const maxWidth = (BAND_GUTTER_PX - 10) * pxr;
    labels.push({ lines: wrapWords(bandLabel(band), maxWidth, (t) => ctx.measureText(t).width), y: y0, room: y1 - y0, color: look.color });
  }
  // The labels in the gutter, each inside its band's height (as many lines as fit).
  ctx.textAlign = "left";
  ctx.textBaseline = "top";
  for (const { lines, y, room, color } of labels) {
    ctx.fillStyle = color;
    lines.forEach((line, i) => {
      if ((i + 1) * BAND_LINE_PX * pxr + 4 * pxr > room) return;
      ctx.fillText(line, left + width + 8 * pxr, y + (4 + i * BAND_LINE_PX) * pxr);
    });
  }
  ctx.beginPath();
  ctx.rect(left, top, width, height);
  ctx.clip();
  ctx.strokeStyle = "rgba(0,0,0,0.45)";
  ctx.lineWidth = pxr;
  ctx.setLineDash([4 * pxr, 4 * pxr]);
  for (const bound of gradeBounds()) {
    if (bound <= sc.min || bound >= sc.max) continue;
    const y = Math.round(u.valToPos(bound, scaleKey, true)) + 0.5;
    ctx.beginPath();
    ctx.moveTo(left, y);
    ctx.lineTo(left + width, y);
    ctx.stroke();
  }
  ctx.restore();
}

function phiRange(_u: uPlot, min: number | null, max: number | null): uPlot.Range.MinMax {
  const lo = min === null ? 0 : Math.min(0, Math.floor(min / 10) * 10);
  const hi = max === null ? 120 : Math.max(120, Math.ceil(max / 10) * 10);
  return [lo, hi];
}

/** A uPlot in `el`, resized with its container; height shrinks on small screens. */
function mount(
  el: HTMLElement,
  opts: Omit<uPlot.Options, "width" | "height">,
  data: uPlot.AlignedData,
  height = 340,
): ChartHandle {
  const width = () => Math.max(280, Math.floor(el.clientWidth || 640));
  const plot = new uPlot({ ...opts, width: width(), height } as uPlot.Options, data, el);
  let ro: ResizeObserver | null = null;
  if (typeof ResizeObserver !== "undefined") {
    ro = new ResizeObserver(() => {
      const w = width();
      if (Math.abs(w - plot.width) > 2) plot.setSize({ width: w, height });
    });
    ro.observe(el);
  }
  return {
    el,
    plot,
    destroy() {
      ro?.disconnect();
      plot.destroy();
    },
    redraw() {
      plot.redraw(false);
    },
  };
}

function sortedPairs(xs: readonly number[], ys: readonly (number | null)[]): [number[], (number | null)[]] {
  const idx = xs.map((_, i) => i).filter((i) => Number.isFinite(xs[i]));
  idx.sort((a, b) => xs[a]! - xs[b]!);
  return [idx.map((i) => xs[i]!), idx.map((i) => ys[i] ?? null)];
}

/** A phase test's curves (a joint-play test has none: its chart is `lateralChart`). */
export interface WheelCurve {
  wheel: WheelId;
  result: PhaseResult;
}

const axisStyle = {
  stroke: "#1a1a1a",
  grid: { stroke: "rgba(0,0,0,0.08)", width: 1 },
  ticks: { stroke: "rgba(0,0,0,0.25)", width: 1 },
  font: "13px system-ui, sans-serif",
  labelFont: "600 13px system-ui, sans-serif",
};

/** Phi(f) of the wheels of an axle: corrected (solid) and uncorrected (dashed), Phi_min marked. */
export function phiChart(el: HTMLElement, wheels: readonly WheelCurve[]): ChartHandle {
  const tables: uPlot.AlignedData[] = [];
  const series: uPlot.Series[] = [{ label: "f", value: (_u, v) => (v == null ? "\u2013" : `${num(v, 2)}\u00a0Hz`) }];
  const fmt = (_u: uPlot, v: number | null) => (v == null ? "\u2013" : `${num(v, 1)}\u00b0`);
  wheels.forEach(({ wheel, result }, i) => {
    const c = result.curve;
    const [f, phi] = sortedPairs(c.f_hz, c.phi_deg);
    const [, phiU] = sortedPairs(c.f_hz, c.phi_uncorrected_deg);
    tables.push([f, phi, phiU] as uPlot.AlignedData);
    // No marker where there is no Phi_min (the tyre left the plate, or unusable data).
    const min = result.phi_min_deg === null || result.f_at_phi_min_hz === null ? [[], []] : [[result.f_at_phi_min_hz], [result.phi_min_deg]];
    tables.push(min as uPlot.AlignedData);
    const color = i === 0 ? "#1f3f99" : "#a3206c";
    series.push(
      { label: t("chart.corrected", { wheel }), stroke: color, width: 2.5, spanGaps: true, value: fmt, points: { show: false } },
      {
        label: t("chart.uncorrected", { wheel }),
        stroke: color,
        width: 1.5,
        dash: [7, 5],
        spanGaps: true,
        value: fmt,
        alpha: 0.75,
        points: { show: false },
      },
      {
        label: `${wheel} \u03a6min`,
        stroke: color,
        paths: () => null,
        // Off the chart, the legend still names the wheel's Phi_min.
        value: (u, v, _s, idx) => fmt(u, idx === null ? result.phi_min_deg : v),
        points: { show: true, size: 13, width: 3, stroke: color, fill: "#ffffff" },
      },
    );
  });
  const data = tables.length ? uPlot.join(tables) : ([[]] as unknown as uPlot.AlignedData);
  return mount(
    el,
    {
      scales: { x: { time: false }, y: { range: phiRange } },
      series,
      axes: [
        { ...axisStyle, label: t("chart.axisFrequency") },
        { ...axisStyle, label: t("chart.axisPhase"), size: 60 },
        bandGutterAxis(),
      ],
      hooks: { drawClear: [(u) => drawGradeBands(u)] },
      cursor: { drag: { x: true, y: false } },
    },
    data,
  );
}

/**
 * A time axis with some room either side: a day either side of a single test. Read off the
 * data (uPlot widens a single instant to ~1000 days before it asks).
 */
export function timeRange(u: uPlot, min: number | null, max: number | null): uPlot.Range.MinMax {
  const xs = (u.data?.[0] ?? []) as ArrayLike<number>;
  const lo = xs.length ? xs[0]! : min;
  const hi = xs.length ? xs[xs.length - 1]! : max;
  if (lo === null || hi === null) return [min, max];
  const pad = hi - lo < 3600 ? 86400 : (hi - lo) * 0.05;
  return [lo - pad, hi + pad];
}

/**
 * How each wheel's trend line looks. Each is thinner, with smaller points, than the one drawn
 * before it: two wheels with the same values (RL and RR of a balanced axle) show as a thin
 * line inside a thick one, and a small point inside a ring, never as one line.
 */
export const TREND_STYLE: Record<WheelId, { color: string; width: number; point: number; dash?: number[]; words: MessageKey }> = {
  FL: { color: "#1f3f99", width: 6, point: 17, words: "trend.FL" },
  FR: { color: "#a3206c", width: 4.5, point: 13, dash: [10, 5], words: "trend.FR" },
  RL: { color: "#0b6b57", width: 3, point: 9, words: "trend.RL" },
  RR: { color: "#e07b00", width: 1.5, point: 5, dash: [6, 3], words: "trend.RR" },
};

/** Phi_min per wheel over time, one line per wheel, points at each test. */
export function trendChart(el: HTMLElement, history: readonly HistoryPoint[]): ChartHandle {
  const wheels = WHEELS.filter((w) => history.some((p) => p.wheel === w && p.phi_min_deg !== null));
  const tables: uPlot.AlignedData[] = wheels.map((w) => {
    // Joint-play tests (lateral mode) have no Phi_min: they are not points of the trend.
    const pts = history
      .filter((p) => p.wheel === w && p.phi_min_deg !== null)
      .map((p) => [Date.parse(p.tested_at) / 1000, p.phi_min_deg!] as const)
      .sort((a, b) => a[0] - b[0]);
    // Two tests at the same instant (a wheel retested in a visit): the later one is kept.
    const dedup = new Map<number, number>();
    for (const [t, v] of pts) dedup.set(t, v);
    return [[...dedup.keys()], [...dedup.values()]] as uPlot.AlignedData;
  });
  // Off the chart, the legend shows each wheel's latest test (not a dash until hovered).
  const series: uPlot.Series[] = [
    {
      label: t("chart.tested"),
      value: (_u, v, _s, idx) => (idx === null ? t("chart.latestTest") : v === null ? "\u2013" : dateTime(new Date(v * 1000).toISOString())),
    },
  ];
  for (const w of wheels) {
    const st = TREND_STYLE[w];
    series.push({
      label: w,
      stroke: st.color,
      width: st.width,
      dash: st.dash,
      spanGaps: true,
      value: (u, v, sidx, idx) => {
        const shown = idx === null ? lastIndex(u.data[sidx] as (number | null)[]) : null;
        const y = idx === null ? (shown === null ? null : (u.data[sidx]![shown] as number)) : v;
        return y === null ? "\u2013" : `${num(y, 1)}\u00b0`;
      },
      points: { show: true, size: st.point, width: 2, fill: "#ffffff" },
    });
  }
  const data = tables.length ? uPlot.join(tables) : ([[]] as unknown as uPlot.AlignedData);
  const tz = workshopTimeZone();
  return mount(
    el,
    {
      // The time axis in the workshop's time zone, as every date of the dashboard.
      ...(tz ? { tzDate: (ts: number) => uPlot.tzDate(new Date(ts * 1000), tz) } : {}),
      scales: {
        x: {
          time: true,
          range: timeRange,
        },
        y: { range: phiRange },
      },
      series,
      axes: [
        {
          ...axisStyle,
          label: t("chart.axisTestDate"),
          space: 110,
          // The dashboard's date format (the workshop's zone), not uPlot's own.
          values: (_u, splits, _axis, _space, incr) => splits.map((t) => tickDate(t, incr < 86400)),
        },
        { ...axisStyle, label: t("chart.axisPhiMin"), size: 60 },
        bandGutterAxis(),
      ],
      hooks: { drawClear: [(u) => drawGradeBands(u)] },
      cursor: { drag: { x: false, y: false } },
    },
    data,
    300,
  );
}

export interface CalibrationMarker {
  phi: number | null;
  thetas: { theta1: number; color: string }[];
}

export const CALIBRATION_STYLE = {
  nonlinear: { color: "#1f3f99", label: "model.nonlinearModel" },
  linear: { color: "#a3206c", label: "model.linearModel", dash: [10, 5] },
} as const satisfies Record<string, { color: string; label: MessageKey; dash?: readonly number[] }>;

/** Phi_min(theta1) of the linear and the non-linear model; a chosen Phi_min and its theta1 marked. */
export function calibrationChart(
  el: HTMLElement,
  curves: readonly CalibrationCurve[],
  marker: () => CalibrationMarker,
): ChartHandle {
  const tables: uPlot.AlignedData[] = curves.map((c) => {
    const [x, y] = sortedPairs(
      c.points.map((p) => p.theta1),
      c.points.map((p) => p.phi_min_deg),
    );
    return [x, y] as uPlot.AlignedData;
  });
  const series: uPlot.Series[] = [{ label: "\u03b81", value: (_u, v) => (v == null ? "\u2013" : num(v, 3)) }];
  for (const c of curves) {
    const st = CALIBRATION_STYLE[c.model];
    series.push({
      label: t(st.label),
      stroke: st.color,
      width: 2.5,
      dash: "dash" in st ? [...st.dash] : undefined,
      spanGaps: true,
      value: (_u, v) => (v == null ? "\u2013" : `${num(v, 1)}\u00b0`),
      points: { show: true, size: 7, width: 2, fill: "#ffffff" },
    });
  }
  const drawMarker = (u: uPlot) => {
    const m = marker();
    if (m.phi === null) return;
    const ctx = u.ctx;
    const { left, top, width, height } = u.bbox;
    const pxr = uPlot.pxRatio;
    ctx.save();
    ctx.beginPath();
    ctx.rect(left, top, width, height);
    ctx.clip();
    ctx.lineWidth = 2 * pxr;
    ctx.setLineDash([6 * pxr, 4 * pxr]);
    ctx.strokeStyle = "#111";
    const y = u.valToPos(m.phi, "y", true);
    ctx.beginPath();
    ctx.moveTo(left, y);
    ctx.lineTo(left + width, y);
    ctx.stroke();
    for (const t of m.thetas) {
      const x = u.valToPos(t.theta1, "x", true);
      ctx.strokeStyle = t.color;
      ctx.beginPath();
      ctx.moveTo(x, y);
      ctx.lineTo(x, top + height);
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = t.color;
      ctx.beginPath();
      ctx.arc(x, y, 6 * pxr, 0, Math.PI * 2);
      ctx.fill();
      ctx.setLineDash([6 * pxr, 4 * pxr]);
    }
    ctx.restore();
  };
  const data = tables.length ? uPlot.join(tables) : ([[]] as unknown as uPlot.AlignedData);
  return mount(
    el,
    {
      scales: { x: { time: false }, y: { range: phiRange } },
      series,
      axes: [
        { ...axisStyle, label: t("chart.axisTheta") },
        { ...axisStyle, label: t("chart.axisPhiMin"), size: 60 },
        bandGutterAxis(),
      ],
      hooks: { drawClear: [(u) => drawGradeBands(u)], draw: [drawMarker] },
    },
    data,
  );
}

/** A figure around a chart: a caption and a text alternative for screen readers. */
export function figure(caption: string, summary: string): { fig: HTMLElement; box: HTMLElement } {
  const box = h("div", { class: "chart", role: "img", "aria-label": summary });
  const fig = h("figure", { class: "chart-figure" }, box, h("figcaption", null, caption));
  return { fig, box };
}

const CONDITION_COLORS: Record<string, string> = {
  good: "#1e8449",
  ball_joint_backlash: "#b35900",
  bush_damage: "#8e44ad",
  strut_mount_backlash: "#c0392b",
};

/** W_y(f) of one wheel (measured, thick) with each condition's simulated reference (dashed). */
export function lateralChart(el: HTMLElement, lat: LateralResult): ChartHandle {
  const fmt = (_u: uPlot, v: number | null) => (v == null ? "\u2013" : num(v, 3));
  const [f, w] = sortedPairs(lat.w_y_curve.f_hz, lat.w_y_curve.w_y);
  const tables: uPlot.AlignedData[] = [[f, w] as uPlot.AlignedData];
  const series: uPlot.Series[] = [
    { label: "f", value: (_u, v) => (v == null ? "\u2013" : `${num(v, 2)}\u00a0Hz`) },
    { label: t("chart.measured"), stroke: "#1f3f99", width: 2.5, spanGaps: true, value: fmt, points: { show: false } },
  ];
  for (const ref of lat.references ?? []) {
    const [rf, rw] = sortedPairs(ref.f_hz, ref.w_y);
    tables.push([rf, rw] as uPlot.AlignedData);
    series.push({
      label: t("chart.reference", { condition: jointPlayLook(ref.condition).words, p: num(ref.probability, 2) }),
      stroke: CONDITION_COLORS[ref.condition] ?? "#555555",
      width: 1.5,
      dash: [6, 4],
      spanGaps: true,
      value: fmt,
      points: { show: false },
    });
  }
  return mount(
    el,
    {
      scales: { x: { time: false } },
      series,
      axes: [
        { ...axisStyle, label: t("chart.axisFrequency") },
        { ...axisStyle, label: t("chart.axisWy"), size: 70 },
      ],
      cursor: { drag: { x: true, y: false } },
    },
    uPlot.join(tables),
  );
}

export interface ComparisonCurves {
  f_hz: readonly number[];
  measured: readonly number[];
  base: readonly number[] | null;
  enlarged: readonly number[] | null;
}

/** One feature of one recording: measured (thick), base model (dashed) and enlarged model. */
export function comparisonChart(
  el: HTMLElement,
  c: ComparisonCurves,
  opts: { yLabel: string; unit: string; phi?: boolean },
): ChartHandle {
  // "1": a dimensionless ratio of about 0.1 (the lateral index W_y), shown to 4 digits.
  const digits = opts.unit === "1" ? 4 : opts.unit === "fraction" ? 3 : opts.unit === "N/m" ? 0 : 1;
  const fmt = (_u: uPlot, v: number | null) =>
    v == null ? "\u2013" : `${num(v, digits)}${opts.unit === "deg" ? "\u00b0" : opts.unit === "fraction" || opts.unit === "1" ? "" : `\u00a0${opts.unit}`}`;
  const [f, m] = sortedPairs(c.f_hz, c.measured);
  const cols: (number | null)[][] = [m];
  const series: uPlot.Series[] = [
    { label: "f", value: (_u, v) => (v == null ? "\u2013" : `${num(v, 2)}\u00a0Hz`) },
    { label: t("chart.measured"), stroke: "#1a1a1a", width: 2.5, spanGaps: true, value: fmt, points: { show: false } },
  ];
  if (c.base) {
    cols.push(sortedPairs(c.f_hz, c.base)[1]);
    series.push({ label: t("chart.baseModel"), stroke: "#b03a2e", width: 2, dash: [7, 5], spanGaps: true, value: fmt, points: { show: false } });
  }
  if (c.enlarged) {
    cols.push(sortedPairs(c.f_hz, c.enlarged)[1]);
    series.push({ label: t("chart.enlargedModel"), stroke: "#1f3f99", width: 2, spanGaps: true, value: fmt, points: { show: false } });
  }
  return mount(
    el,
    {
      scales: {
        x: { time: false },
        // Fractions (harmonics, contact loss) from 0, and at least 0 to 0.05 when all are ~0.
        y: opts.phi
          ? { range: phiRange }
          : opts.unit === "fraction"
            ? { range: (_u, _min, max) => [0, Math.max(0.05, (max ?? 0) * 1.1)] }
            : {},
      },
      series,
      axes: [
        { ...axisStyle, label: t("chart.axisFrequency") },
        { ...axisStyle, label: opts.yLabel, size: 70 },
        ...(opts.phi ? [bandGutterAxis()] : []),
      ],
      hooks: opts.phi ? { drawClear: [(u) => drawGradeBands(u)] } : {},
      cursor: { drag: { x: true, y: false } },
    },
    [f, ...cols] as uPlot.AlignedData,
    300,
  );
}

// Small shared pieces: grade badges with icons, the simulated badge, messages, progress.

import { ApiError, formatError, validationLines } from "./api/errors";
import type { Grade, Severity } from "./api/types";
import { h, svg, type Child } from "./dom";
import { GRADE_LOOK, SEVERITY_LOOK, gradeWords, isGrade, type IconShape } from "./grades";
import { t } from "./i18n";

function iconPaths(shape: IconShape): SVGElement[] {
  switch (shape) {
    case "octagon-cross":
      return [
        svg("polygon", {
          points: "7,1 17,1 23,7 23,17 17,23 7,23 1,17 1,7",
          fill: "currentColor",
        }),
        svg("path", {
          d: "M8 8 L16 16 M16 8 L8 16",
          stroke: "var(--icon-ink, #fff)",
          "stroke-width": "3",
          "stroke-linecap": "round",
        }),
      ];
    case "triangle-bang":
      return [
        svg("polygon", { points: "12,1 23,22 1,22", fill: "currentColor" }),
        svg("path", {
          d: "M12 8 L12 14.5",
          stroke: "var(--icon-ink, #000)",
          "stroke-width": "3",
          "stroke-linecap": "round",
        }),
        svg("circle", { cx: "12", cy: "18.5", r: "1.7", fill: "var(--icon-ink, #000)" }),
      ];
    case "circle-check":
      return [
        svg("circle", { cx: "12", cy: "12", r: "11", fill: "currentColor" }),
        svg("path", {
          d: "M6.5 12.5 L10.5 16.5 L17.5 8",
          stroke: "var(--icon-ink, #fff)",
          "stroke-width": "3",
          fill: "none",
          "stroke-linecap": "round",
          "stroke-linejoin": "round",
        }),
      ];
    case "star":
      return [
        svg("polygon", {
          points: "12,1 15,8.6 23,9.2 16.9,14.3 18.8,22.2 12,17.9 5.2,22.2 7.1,14.3 1,9.2 9,8.6",
          fill: "currentColor",
        }),
      ];
  }
}

function shapeIcon(shape: IconShape, size: number): SVGElement {
  return svg(
    "svg",
    { class: "grade-icon", viewBox: "0 0 24 24", width: String(size), height: String(size), "aria-hidden": "true", focusable: "false" },
    iconPaths(shape),
  );
}

/** The grade's icon: a shape of its own (octagon, triangle, circle, star), never only a colour. */
export function gradeIcon(grade: Grade, size = 24): SVGElement {
  return shapeIcon(GRADE_LOOK[grade].icon, size);
}

/** Colour + icon + words. `words` defaults to the service's grade words. */
export function gradeBadge(
  grade: Grade | string | null | undefined,
  opts: { words?: string; size?: "s" | "m" | "l" } = {},
): HTMLElement {
  if (!isGrade(grade)) return h("span", { class: "badge badge-none" }, t("badge.noGrade"));
  const look = GRADE_LOOK[grade];
  const size = opts.size ?? "m";
  return h(
    "span",
    { class: ["badge", "grade-badge", look.cssClass, `badge-${size}`], "data-grade": grade },
    gradeIcon(grade, size === "l" ? 30 : size === "s" ? 16 : 22),
    h("span", { class: "badge-text" }, opts.words ?? gradeWords(grade)),
  );
}

/** A verdict as the service worded it: severity icon and colour, the headline. */
export function verdictBadge(
  verdict: { severity: Severity; headline: string },
  opts: { size?: "s" | "m" | "l"; testid?: string } = {},
): HTMLElement {
  const look = SEVERITY_LOOK[verdict.severity];
  const size = opts.size ?? "m";
  return h(
    "span",
    {
      class: ["badge", "verdict-badge", look.cssClass, `badge-${size}`],
      "data-severity": verdict.severity,
      "data-testid": opts.testid ?? "verdict",
    },
    shapeIcon(look.icon, size === "l" ? 30 : size === "s" ? 16 : 22),
    h("span", { class: "badge-text" }, verdict.headline),
  );
}

/** A verdict with its numbered actions (vehicle and axle verdicts). */
export function verdictPanel(
  verdict: { severity: Severity; headline: string; actions: string[] },
  testid: string,
  size: "m" | "l" = "m",
): HTMLElement {
  return h(
    "div",
    { class: ["verdict-panel", SEVERITY_LOOK[verdict.severity].cssClass], "data-testid": testid },
    verdictBadge(verdict, { size, testid: `${testid}-headline` }),
    verdict.actions.length
      ? h("ol", { class: "verdict-actions" }, verdict.actions.map((a) => h("li", null, `${a.charAt(0).toUpperCase()}${a.slice(1)}`)))
      : null,
  );
}

export function simulatedBadge(): HTMLElement {
  return h(
    "span",
    { class: "badge badge-sim", title: t("badge.simulatedTitle") },
    h("span", { "aria-hidden": "true" }, "\u2699 "),
    t("badge.simulated"),
  );
}

export function passBadge(passed: boolean, label = ""): HTMLElement {
  return h(
    "span",
    { class: ["badge", passed ? "badge-pass" : "badge-fail"] },
    h("span", { "aria-hidden": "true" }, passed ? "\u2714 " : "\u2716 "),
    label ? `${label} ` : "",
    passed ? t("badge.pass") : t("badge.fail"),
  );
}

/** A failed request as the server said it (role=alert so it is read out). */
export function errorBox(err: unknown, title?: string): HTMLElement {
  const lines = err instanceof ApiError ? validationLines(err) : [];
  // The code and status stay machine-readable (support, tests) but out of the sentence.
  const coded = err instanceof ApiError && err.code && err.status;
  return h(
    "div",
    {
      class: "msg msg-error",
      role: "alert",
      "data-code": coded ? err.code : undefined,
      "data-status": coded ? String(err.status) : undefined,
    },
    title ? h("strong", null, `${title}: `) : null,
    formatError(err),
    lines.length > 1 ? h("ul", null, lines.map((l) => h("li", null, l))) : null,
  );
}

export function infoBox(...children: Child[]): HTMLElement {
  return h("div", { class: "msg msg-info", role: "status" }, ...children);
}

export function loading(text = t("common.loading")): HTMLElement {
  return h("p", { class: "loading", role: "status" }, h("span", { class: "spinner" }), text);
}

export function progressBar(fraction: number | null, label: string): HTMLProgressElement {
  const bar = h("progress", { max: "1", "aria-label": label });
  if (fraction !== null) bar.value = Math.max(0, Math.min(1, fraction));
  return bar;
}

/** A definition list from [term, value] pairs (values may be nodes). */
export function facts(rows: [string, Child][], cls = "facts"): HTMLElement {
  return h(
    "dl",
    { class: cls },
    rows.map(([k, v]) => h("div", { class: "fact" }, h("dt", null, k), h("dd", null, v))),
  );
}

export function pageHeader(title: string, ...extra: Child[]): HTMLElement {
  return h(
    "div",
    { class: "page-header" },
    h("h1", { tabindex: "-1", class: "page-title" }, title),
    ...extra,
  );
}

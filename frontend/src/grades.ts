// Grades of Phi_min: the service's scheme (bands and words, GET /api/v1/grading) and how each
// grade looks: colour, an icon shape and a pattern, so that no grade is told by its colour alone.

import type { ApiClient } from "./api/client";
import type { Grade, GradingScheme, Severity } from "./api/types";
import { t, type MessageKey } from "./i18n";

export const GRADES: readonly Grade[] = ["fail", "acceptable", "strong", "very_good"];

/** A grade's band of corrected Phi_min as the charts draw it, from the service's scheme. */
export interface GradeBand {
  grade: Grade;
  from: number; // deg, inclusive (-Infinity for the bottom band)
  to: number; // deg, exclusive (Infinity for the top band)
  words: string; // the service's verdict words
}

let scheme: GradingScheme | null = null;
let loading: Promise<GradingScheme> | null = null;

/** Forget the scheme (its words are in the language it was fetched in): fetched again. */
export function resetGradingScheme(): void {
  scheme = null;
  loading = null;
}

/** Use this grading scheme (GET /api/v1/grading) from now on. */
export function setGradingScheme(s: GradingScheme): void {
  scheme = s;
}

/** The service's grading scheme, fetched once; later calls share the first answer. */
export function loadGradingScheme(api: ApiClient): Promise<GradingScheme> {
  if (scheme) return Promise.resolve(scheme);
  loading ??= api.get<GradingScheme>("/api/v1/grading", { auth: false }).then(
    (s) => (setGradingScheme(s), s),
    (err: unknown) => {
      loading = null; // a failed fetch is tried again by the next page
      throw err;
    },
  );
  return loading;
}

/** The grading scheme in use; the app loads it before it renders a page. */
export function gradingScheme(): GradingScheme {
  if (!scheme) throw new Error("the grading scheme is not loaded (GET /api/v1/grading)");
  return scheme;
}

/** The grade bands, worst first. */
export function gradeBands(): GradeBand[] {
  return gradingScheme().grades.map((b) => ({
    grade: b.grade,
    from: b.from_deg ?? -Infinity,
    to: b.to_deg ?? Infinity,
    words: b.words,
  }));
}

/** The bounds between grades, deg, ascending (the charts' dashed lines). */
export function gradeBounds(): number[] {
  return gradeBands().flatMap((b) => (b.from === -Infinity ? [] : [b.from]));
}

/** The grade whose band holds a corrected Phi_min in degrees. */
export function gradeOf(phiMinDeg: number): Grade {
  const band = gradeBands().find((b) => phiMinDeg >= b.from && phiMinDeg < b.to);
  if (!band) throw new Error(`no grade band holds ${phiMinDeg}\u00b0`);
  return band.grade;
}

/** The service's words for a grade ("Strong (good)"): the one wording of the dashboard. */
export function gradeWords(grade: Grade): string {
  const band = gradingScheme().grades.find((b) => b.grade === grade);
  if (!band) throw new Error(`the grading scheme has no grade ${grade}`);
  return band.words;
}

export type IconShape = "octagon-cross" | "triangle-bang" | "circle-check" | "star";

export interface GradeLook {
  icon: IconShape;
  /** Text symbol for places without SVG (chart labels, plain text). */
  symbol: string;
  cssClass: string;
  /** Band tint in charts. */
  tint: string;
  /** Solid colour (charts' text and markers). */
  color: string;
}

export const GRADE_LOOK: Record<Grade, GradeLook> = {
  fail: {
    icon: "octagon-cross",
    symbol: "\u2716", // heavy multiplication x
    cssClass: "grade-fail",
    tint: "rgba(196, 52, 0, 0.16)",
    color: "#a52a00",
  },
  acceptable: {
    icon: "triangle-bang",
    symbol: "!",
    cssClass: "grade-acceptable",
    tint: "rgba(230, 159, 0, 0.20)",
    color: "#7a5100",
  },
  strong: {
    icon: "circle-check",
    symbol: "\u2714", // heavy check mark
    cssClass: "grade-strong",
    tint: "rgba(0, 158, 115, 0.16)",
    color: "#00684c",
  },
  very_good: {
    icon: "star",
    symbol: "\u2605", // black star
    cssClass: "grade-very-good",
    tint: "rgba(0, 114, 178, 0.16)",
    color: "#005a8c",
  },
};

export function isGrade(x: unknown): x is Grade {
  return typeof x === "string" && (GRADES as readonly string[]).includes(x);
}

const RANK: Record<Grade, number> = { fail: 0, acceptable: 1, strong: 2, very_good: 3 };

/** The worst of some grades (an axle's grade is its worse wheel's), null for none. */
export function worstGrade(grades: Iterable<Grade | null | undefined>): Grade | null {
  let worst: Grade | null = null;
  for (const g of grades) {
    if (!g) continue;
    if (worst === null || RANK[g] < RANK[worst]) worst = g;
  }
  return worst;
}

// A joint-play test (lateral platform mode) has no phase-angle grade: it names the joint
// condition instead. Its look is its own (not a grade colour), so it is never read as one.

export interface JointPlayLook {
  /** Big words for the technician. */
  words: string;
  symbol: string;
  cssClass: string;
}

/** The joint conditions of a MacPherson corner model (models/vehicle.py CONDITION_NAMES). */
export const CONDITIONS = ["good", "ball_joint_backlash", "bush_damage", "strut_mount_backlash"] as const;

const CONDITION_WORDS: Record<string, MessageKey> = {
  good: "condition.good",
  ball_joint_backlash: "condition.ball_joint_backlash",
  bush_damage: "condition.bush_damage",
  strut_mount_backlash: "condition.strut_mount_backlash",
  inconclusive: "condition.inconclusive",
};

/** What each platform mode does to the wheel (backend/diagnostics/lateral.py MODE_WORDS). */
const MODE_WORDS: Record<string, MessageKey> = {
  vertical: "retest.vertical",
  lateral: "retest.lateral",
  mixed: "retest.mixed",
};

/** What settles an inconclusive joint-play case, in words (the result's recommended_mode). */
export function retestWords(mode: string | null | undefined): string {
  if (!mode) return t("retest.none");
  const key = MODE_WORDS[mode];
  return key ? t(key) : t("retest.other", { mode });
}

/** How a joint-play verdict looks: the condition (null: no vehicle model to compare with). */
export function jointPlayLook(condition: string | null): JointPlayLook {
  if (condition === null) {
    return { words: t("condition.none"), symbol: "i", cssClass: "joint-unknown" };
  }
  const key = CONDITION_WORDS[condition];
  const words = key ? t(key) : condition.replace(/_/g, " ");
  if (condition === "inconclusive") return { words, symbol: "?", cssClass: "joint-unknown" };
  return condition === "good"
    ? { words, symbol: "\u2714", cssClass: "joint-ok" }
    : { words, symbol: "\u26a0", cssClass: "joint-play" };
}

/** How a verdict's severity looks: its own icon and colour (the grade looks it borrows). */
export const SEVERITY_LOOK: Record<Severity, { label: MessageKey; icon: IconShape; cssClass: string }> = {
  ok: { label: "severity.ok", icon: "circle-check", cssClass: "severity-ok" },
  advisory: { label: "severity.advisory", icon: "triangle-bang", cssClass: "severity-advisory" },
  retest: { label: "severity.retest", icon: "triangle-bang", cssClass: "severity-retest" },
  fail: { label: "severity.fail", icon: "octagon-cross", cssClass: "severity-fail" },
};

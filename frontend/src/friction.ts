// The friction separation in one plain sentence for the technician.

import type { FrictionResult, Job } from "./api/types";
import { gradeWords } from "./grades";
import { currentLanguage, t } from "./i18n";
import { num } from "./format";

export type FrictionState = "pending" | "warning" | "ok" | "failed" | "unavailable";

export interface FrictionText {
  state: FrictionState;
  sentence: string;
}

function asSentence(text: string): string {
  const t = text.trim();
  return /[.!?]$/.test(t) ? t : `${t}.`;
}

export function frictionText(fr: FrictionResult | null | undefined, job?: Job | null): FrictionText {
  if (fr?.status === "unavailable" && fr.message) return { state: "unavailable", sentence: asSentence(fr.message) };
  if (!fr || fr.status === "unavailable") {
    return {
      state: "unavailable",
      sentence: t("friction.notSeparated"),
    };
  }
  if (fr.status === "pending") {
    if (job?.status === "failed") {
      return {
        state: "failed",
        sentence: asSentence(t("friction.jobFailed", { error: job.error ?? t("friction.jobFailedUnknown") })),
      };
    }
    const pct = job ? Math.round(Math.max(0, Math.min(1, job.progress)) * 100) : null;
    const where = job?.status === "queued" ? ` ${t("friction.queued")}` : pct !== null ? ` (${num(pct, 0)}\u00a0%)` : "";
    return {
      state: "pending",
      sentence: t("friction.pending", { where }),
    };
  }
  if (fr.status === "undetermined") {
    return {
      state: "warning",
      sentence: asSentence(t("friction.undetermined", { why: fr.message ? ` (${fr.message})` : "" })),
    };
  }
  if (fr.status === "failed") {
    return {
      state: "failed",
      sentence: asSentence(fr.message ? t("friction.failedWhy", { why: fr.message }) : t("friction.failed")),
    };
  }
  if (fr.warning) return { state: "warning", sentence: asSentence(fr.warning) };
  const about = fr.estimate_n !== null ? ` ${t("friction.about", { n: num(fr.estimate_n, 0) })}` : "";
  // The service's grade words (in the request's language), lower case inside the sentence;
  // German keeps its capitals (the words are adjectives there too, but the scheme's may not be).
  const words = fr.damper_only_grade ? gradeWords(fr.damper_only_grade) : null;
  const grade = words ? words.toLocaleLowerCase(currentLanguage()) : null;
  return {
    state: "ok",
    sentence: grade ? t("friction.okGrade", { about, grade }) : t("friction.ok", { about }),
  };
}

// What the charts write beside their data: grade band labels wrapped to the label gutter, and
// the legend's value when the cursor is not on the chart.

import { plain } from "./format";
import { GRADE_LOOK, type GradeBand } from "./grades";

/** A band's range in degrees: "< 30°", "30–60°", "≥ 90°". */
export function bandRange(band: GradeBand): string {
  if (band.from === -Infinity) return `< ${plain(band.to)}\u00b0`;
  if (band.to === Infinity) return `\u2265 ${plain(band.from)}\u00b0`;
  return `${plain(band.from)}\u2013${plain(band.to)}\u00b0`;
}

/** The band label in the service's words: "✔ Strong (good) 60–90°". */
export function bandLabel(band: GradeBand): string {
  return `${GRADE_LOOK[band.grade].symbol} ${band.words} ${bandRange(band)}`;
}

/** `text` broken at spaces into lines no wider than `maxWidth` (a longer word keeps its line). */
export function wrapWords(text: string, maxWidth: number, measure: (s: string) => number): string[] {
  const lines: string[] = [];
  let line = "";
  for (const word of text.split(/\s+/).filter(Boolean)) {
    const next = line ? `${line} ${word}` : word;
    if (line && measure(next) > maxWidth) {
      lines.push(line);
      line = word;
    } else {
      line = next;
    }
  }
  if (line) lines.push(line);
  return lines;
}

/** The index of the last value that is there (a series' latest test), null for none. */
export function lastIndex(ys: ArrayLike<number | null | undefined>): number | null {
  for (let i = ys.length - 1; i >= 0; i--) {
    const y = ys[i];
    if (y !== null && y !== undefined && Number.isFinite(y)) return i;
  }
  return null;
}

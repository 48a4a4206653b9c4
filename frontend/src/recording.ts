// What the browser can tell about a recording before it is uploaded (stand-recording/1 metadata),
// and the lines around a problem the server found in it.

import type { WheelId } from "./api/types";

export interface Sniffed {
  format: "csv" | "json" | "gzip" | "unknown";
  wheel: WheelId | null;
  vin: string | null;
}

const WHEEL_RE = /^(FL|FR|RL|RR)$/;

/** Wheel and VIN from the head of a recording (CSV "# key: value" lines or JSON "meta"). */
export function sniffRecording(head: string | Uint8Array): Sniffed {
  if (head instanceof Uint8Array) {
    if (head[0] === 0x1f && head[1] === 0x8b) return { format: "gzip", wheel: null, vin: null };
    head = new TextDecoder("utf-8", { fatal: false }).decode(head);
  }
  const text = head.replace(/^\ufeff/, "");
  const trimmed = text.trimStart();
  if (trimmed.startsWith("{")) {
    const wheel = /"wheel"\s*:\s*"([A-Za-z]{2})"/.exec(text)?.[1]?.toUpperCase() ?? null;
    const vin = /"vehicle_vin"\s*:\s*"([A-Za-z0-9]{17})"/.exec(text)?.[1]?.toUpperCase() ?? null;
    return { format: "json", wheel: wheel && WHEEL_RE.test(wheel) ? (wheel as WheelId) : null, vin };
  }
  if (trimmed.startsWith("#")) {
    const meta: Record<string, string> = {};
    for (const line of text.split(/\r?\n/)) {
      if (!line.startsWith("#")) break;
      const m = /^#\s*([A-Za-z0-9_]+)\s*:\s*(.*?)\s*$/.exec(line);
      if (m) meta[m[1]!.toLowerCase()] = m[2]!;
    }
    const wheel = meta.wheel?.toUpperCase() ?? null;
    const vin = meta.vehicle_vin?.toUpperCase() ?? null;
    return {
      format: "csv",
      wheel: wheel && WHEEL_RE.test(wheel) ? (wheel as WheelId) : null,
      vin: vin && /^[A-HJ-NPR-Z0-9]{17}$/.test(vin) ? vin : null,
    };
  }
  return { format: "unknown", wheel: null, vin: null };
}

/** FL/FR/RL/RR as a separate token of a file name ("rl.csv", "test_FR_2.json"). */
export function wheelFromName(name: string): WheelId | null {
  const m = /(?:^|[^A-Za-z])(FL|FR|RL|RR)(?=[^A-Za-z]|$)/i.exec(name);
  return m ? (m[1]!.toUpperCase() as WheelId) : null;
}

export interface ExcerptLine {
  n: number;
  text: string;
  bad: boolean;
}

/** The lines around line `line` (1-based) of a text, the bad one flagged. */
export function excerpt(text: string, line: number, context = 2, maxChars = 160): ExcerptLine[] {
  if (!Number.isInteger(line) || line < 1) return [];
  const lines = text.split(/\r?\n/);
  if (line > lines.length) return [];
  const from = Math.max(1, line - context);
  const to = Math.min(lines.length, line + context);
  const out: ExcerptLine[] = [];
  for (let n = from; n <= to; n++) {
    const t = lines[n - 1] ?? "";
    out.push({ n, text: t.length > maxChars ? `${t.slice(0, maxChars)}\u2026` : t, bad: n === line });
  }
  return out;
}

/** How many bytes of a file to read for the excerpt of a line: enough, never the whole of a big file. */
export const EXCERPT_READ_BYTES = 4 * 1024 * 1024;

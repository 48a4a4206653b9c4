// The service's errors ({"error": {"code", "message", ...}}) as exceptions, and their text.
// The server's messages come in the request's language and are shown as they are; only the
// dashboard's own words (no answer, an answer without a message) are in the catalogue.

import { t, type MessageKey } from "../i18n";

/** What is wrong in a rejected recording (422 invalid_recording, error.detail). */
export interface RecordingDetail {
  code: string;
  message: string;
  line: number | null;
  column: string | null;
  found: string | null;
}

/** One problem of a rejected request (422 validation_error, error.details[]). */
export interface ValidationDetail {
  loc: (string | number)[];
  message: string;
  type: string;
}

export class ApiError extends Error {
  readonly status: number;
  readonly code: string;
  readonly body: Record<string, unknown>;
  /** Seconds to wait before trying again (a 429's Retry-After), when the server said. */
  retryAfterS: number | null = null;

  constructor(status: number, code: string, message: string, body: Record<string, unknown> = {}) {
    super(message);
    this.name = "ApiError";
    this.status = status;
    this.code = code;
    this.body = body;
  }

  /** The bad recording's line, column and found text, when the server named them. */
  get recording(): RecordingDetail | null {
    const d = this.body.detail;
    if (!d || typeof d !== "object" || Array.isArray(d)) return null;
    const o = d as Record<string, unknown>;
    return {
      code: String(o.code ?? this.code),
      message: String(o.message ?? this.message),
      line: typeof o.line === "number" ? o.line : null,
      column: o.column === null || o.column === undefined ? null : String(o.column),
      found: o.found === null || o.found === undefined ? null : String(o.found),
    };
  }

  /** The request's field problems, when the server listed them. */
  get validation(): ValidationDetail[] {
    const d = this.body.details;
    if (!Array.isArray(d)) return [];
    return d
      .filter((x): x is Record<string, unknown> => !!x && typeof x === "object")
      .map((x) => ({
        loc: Array.isArray(x.loc) ? (x.loc as (string | number)[]) : [],
        message: String(x.message ?? ""),
        type: String(x.type ?? ""),
      }));
  }
}

const STATUS_TEXT: Record<number, MessageKey> = {
  400: "http.400",
  401: "http.401",
  403: "http.403",
  404: "http.404",
  405: "http.405",
  409: "http.409",
  413: "http.413",
  422: "http.422",
  429: "http.429",
  500: "http.500",
  502: "http.502",
  503: "http.503",
  504: "http.504",
};

/** An ApiError from a response's status and its (maybe not JSON) body. */
export function errorFromResponse(status: number, body: unknown, statusText = ""): ApiError {
  if (body && typeof body === "object" && "error" in body) {
    const e = (body as { error: unknown }).error;
    if (e && typeof e === "object") {
      const o = e as Record<string, unknown>;
      const code = typeof o.code === "string" ? o.code : `http_${status}`;
      const message =
        typeof o.message === "string" && o.message ? o.message : fallbackMessage(status, statusText);
      return new ApiError(status, code, message, o);
    }
  }
  // FastAPI's own shape ({"detail": "..."}), in case a route answers outside the handlers.
  if (body && typeof body === "object" && typeof (body as { detail?: unknown }).detail === "string") {
    return new ApiError(status, `http_${status}`, (body as { detail: string }).detail, {});
  }
  return new ApiError(status, `http_${status}`, fallbackMessage(status, statusText), {});
}

function fallbackMessage(status: number, statusText: string): string {
  const key = STATUS_TEXT[status];
  const words = key ? t(key) : statusText ? statusText.toLowerCase() : t("http.unexpected");
  return `HTTP ${status}: ${words}`;
}

export function networkError(cause: unknown): ApiError {
  const why = cause instanceof Error && cause.message ? ` (${cause.message})` : "";
  return new ApiError(0, "network_error", t("error.network", { why }));
}

export function isAbort(err: unknown): boolean {
  return (
    (err instanceof DOMException && err.name === "AbortError") ||
    (err instanceof Error && err.name === "AbortError")
  );
}

function sentence(text: string): string {
  const t = text.trim();
  if (!t) return t;
  const first = t.charAt(0).toUpperCase() + t.slice(1);
  return /[.!?]$/.test(first) ? first : `${first}.`;
}

/** One line for the person at the screen: the server's message, as a sentence. */
export function formatError(err: unknown): string {
  if (err instanceof ApiError) return sentence(err.message);
  if (err instanceof Error) return sentence(err.message || t("error.generic"));
  return sentence(String(err ?? t("error.generic")));
}

/** Field problems as lines ("vin: String should match pattern ..."), the request body prefix removed. */
export function validationLines(err: ApiError): string[] {
  return err.validation.map((d) => {
    const loc = d.loc.filter((p) => p !== "body" && p !== "query" && p !== "path").join(".");
    return loc ? `${loc}: ${d.message}` : d.message;
  });
}

/** The recording problem as labelled parts: "Line 22", "column plate_force_N", "found 'abc'". */
export function recordingLines(detail: RecordingDetail): string[] {
  const parts: string[] = [];
  if (detail.line !== null) parts.push(t("recording.partLine", { line: detail.line }));
  if (detail.column !== null) parts.push(t("recording.partColumn", { column: detail.column }));
  if (detail.found !== null) parts.push(t("recording.partFound", { found: detail.found }));
  return parts;
}

// The API client: bearer token, JSON in and out, the service's errors as ApiError, and a
// sign-in-again-and-retry on 401 so that an expired token loses nothing.

import { ApiError, errorFromResponse, isAbort, networkError } from "./errors";
import type { AuthGate, AuthReason, TokenStore } from "../auth";
import type { TokenResponse } from "./types";
import { currentLanguage, t } from "../i18n";

export type Query = Record<string, string | number | boolean | null | undefined>;

export interface RequestOptions {
  query?: Query;
  json?: unknown;
  form?: FormData | URLSearchParams;
  signal?: AbortSignal;
  /** Send the bearer token and sign in again on 401 (default true). */
  auth?: boolean;
  /** With the token: ask to sign in again when it has expired (default true); false throws. */
  prompt?: boolean;
  headers?: Record<string, string>;
  /** Upload progress, 0..1 (uses XMLHttpRequest where available). */
  onUploadProgress?: (fraction: number) => void;
}

export interface Download {
  blob: Blob;
  filename: string | null;
  contentType: string;
}

/** The parts of a response the client reads (fetch's Response, or an XHR's). */
interface RawResponse {
  status: number;
  statusText: string;
  header(name: string): string | null;
  text(): Promise<string>;
  blob(): Promise<Blob>;
}

interface RawRequest {
  method: string;
  url: string;
  headers: Record<string, string>;
  body?: BodyInit;
  signal?: AbortSignal;
  onUploadProgress?: (fraction: number) => void;
}

export type FetchLike = (input: string, init?: RequestInit) => Promise<Response>;

const REAUTH_CODES = new Set<AuthReason>(["token_expired", "invalid_token", "not_authenticated"]);
const MAX_SIGN_IN_RETRIES = 3;

/** The file name of a Content-Disposition header (filename* first, then filename). */
export function filenameFromDisposition(header: string | null): string | null {
  if (!header) return null;
  const star = /filename\*\s*=\s*(?:UTF-8|utf-8)''([^;]+)/.exec(header);
  if (star?.[1]) {
    try {
      return decodeURIComponent(star[1].trim().replace(/^"|"$/g, ""));
    } catch {
      /* fall through to the plain name */
    }
  }
  const plain = /filename\s*=\s*("([^"]*)"|[^;\s]+)/.exec(header);
  if (!plain) return null;
  const name = (plain[2] ?? plain[1] ?? "").trim();
  return name || null;
}

export function buildUrl(base: string, path: string, query?: Query): string {
  let url = base.replace(/\/$/, "") + path;
  if (query) {
    const q = new URLSearchParams();
    for (const [k, v] of Object.entries(query)) {
      if (v !== undefined && v !== null && v !== "") q.set(k, String(v));
    }
    const s = q.toString();
    if (s) url += (url.includes("?") ? "&" : "?") + s;
  }
  return url;
}

export class ApiClient {
  private readonly base: string;
  private readonly fetchFn: FetchLike;
  private readonly tokens: TokenStore;
  private readonly gate: AuthGate;

  constructor(opts: { tokens: TokenStore; gate: AuthGate; baseUrl?: string; fetch?: FetchLike }) {
    this.base = opts.baseUrl ?? "";
    this.fetchFn = opts.fetch ?? ((input, init) => fetch(input, init));
    this.tokens = opts.tokens;
    this.gate = opts.gate;
  }

  get<T>(path: string, opts: RequestOptions = {}): Promise<T> {
    return this.json<T>("GET", path, opts);
  }

  post<T>(path: string, opts: RequestOptions = {}): Promise<T> {
    return this.json<T>("POST", path, opts);
  }

  patch<T>(path: string, opts: RequestOptions = {}): Promise<T> {
    return this.json<T>("PATCH", path, opts);
  }

  put<T>(path: string, opts: RequestOptions = {}): Promise<T> {
    return this.json<T>("PUT", path, opts);
  }

  async json<T>(method: string, path: string, opts: RequestOptions = {}): Promise<T> {
    const res = await this.send(method, path, opts);
    const text = await res.text();
    if (!text) return undefined as T;
    try {
      return JSON.parse(text) as T;
    } catch {
      throw new ApiError(res.status, "bad_response", t("error.notJson"));
    }
  }

  /** A file (a PDF, a recording) fetched with the bearer token, for saving. */
  async download(path: string, opts: RequestOptions = {}): Promise<Download> {
    const res = await this.send("GET", path, opts);
    return {
      blob: await res.blob(),
      filename: filenameFromDisposition(res.header("content-disposition")),
      contentType: res.header("content-type") ?? "application/octet-stream",
    };
  }

  /**
   * Exchange email and password for a token (OAuth2 password form) and keep it. `workshop`:
   * the workshop's name, needed when the email and password open accounts in several
   * workshops (the server answers 409 workshop_required without it).
   */
  async signIn(email: string, password: string, workshop?: string): Promise<void> {
    const form = new URLSearchParams({ username: email.trim(), password });
    if (workshop?.trim()) form.set("workshop", workshop.trim());
    const answer = await this.json<TokenResponse>("POST", "/api/v1/auth/token", {
      form,
      auth: false,
    });
    this.tokens.set(email.trim(), answer.access_token, answer.expires_in);
  }

  /** The request, answered with a 2xx response; errors thrown as ApiError. */
  async send(method: string, path: string, opts: RequestOptions = {}): Promise<RawResponse> {
    const auth = opts.auth ?? true;
    for (let attempt = 0; ; attempt++) {
      const res = await this.once(method, path, opts, auth);
      if (res.status >= 200 && res.status < 300) return res;
      const err = errorFromResponse(res.status, await readBody(res), res.statusText);
      err.retryAfterS = retryAfterSeconds(res.header("retry-after"), err.body.retry_after_s);
      if (
        auth &&
        (opts.prompt ?? true) &&
        res.status === 401 &&
        REAUTH_CODES.has(err.code as AuthReason) &&
        attempt < MAX_SIGN_IN_RETRIES &&
        !opts.signal?.aborted
      ) {
        // Waits for the sign-in prompt; a cancelled prompt rejects with SignInCancelled.
        await this.gate.require(err.code as AuthReason);
        continue;
      }
      throw err;
    }
  }

  private async once(
    method: string,
    path: string,
    opts: RequestOptions,
    auth: boolean,
  ): Promise<RawResponse> {
    // The dashboard's language on every request: the API answers its words in it.
    const headers: Record<string, string> = {
      Accept: "application/json",
      "Accept-Language": currentLanguage(),
      ...opts.headers,
    };
    let body: BodyInit | undefined;
    if (opts.json !== undefined) {
      headers["Content-Type"] = "application/json";
      body = JSON.stringify(opts.json);
    } else if (opts.form) {
      body = opts.form; // the browser sets the multipart boundary / urlencoded type
    }
    if (auth) {
      const s = this.tokens.get();
      if (s) headers.Authorization = `Bearer ${s.token}`;
    }
    const req: RawRequest = {
      method,
      url: buildUrl(this.base, path, opts.query),
      headers,
      body,
      signal: opts.signal,
      onUploadProgress: opts.onUploadProgress,
    };
    try {
      if (req.onUploadProgress && typeof XMLHttpRequest !== "undefined") return await viaXhr(req);
      return await this.viaFetch(req);
    } catch (e) {
      if (isAbort(e)) throw e;
      throw networkError(e);
    }
  }

  private async viaFetch(req: RawRequest): Promise<RawResponse> {
    const r = await this.fetchFn(req.url, {
      method: req.method,
      headers: req.headers,
      body: req.body,
      signal: req.signal,
      credentials: "same-origin",
    });
    return {
      status: r.status,
      statusText: r.statusText,
      header: (n) => r.headers.get(n),
      text: () => r.text(),
      blob: () => r.blob(),
    };
  }
}

/** Seconds from a Retry-After header (delta-seconds or an HTTP date), else the body's field. */
export function retryAfterSeconds(header: string | null, fromBody?: unknown, now = Date.now()): number | null {
  if (header) {
    const s = Number(header.trim());
    if (Number.isFinite(s) && s >= 0) return s;
    const at = Date.parse(header);
    if (!Number.isNaN(at)) return Math.max(0, Math.round((at - now) / 1000));
  }
  return typeof fromBody === "number" && Number.isFinite(fromBody) && fromBody >= 0 ? fromBody : null;
}

async function readBody(res: RawResponse): Promise<unknown> {
  try {
    const text = await res.text();
    return text ? JSON.parse(text) : null;
  } catch {
    return null;
  }
}

function viaXhr(req: RawRequest): Promise<RawResponse> {
  return new Promise((resolve, reject) => {
    const xhr = new XMLHttpRequest();
    xhr.open(req.method, req.url);
    xhr.responseType = "blob";
    for (const [k, v] of Object.entries(req.headers)) xhr.setRequestHeader(k, v);
    xhr.upload.onprogress = (e) => {
      if (e.lengthComputable && e.total > 0) req.onUploadProgress?.(e.loaded / e.total);
    };
    xhr.onload = () => {
      const blob = xhr.response as Blob;
      resolve({
        status: xhr.status,
        statusText: xhr.statusText,
        header: (n) => xhr.getResponseHeader(n),
        text: () => blob.text(),
        blob: () => Promise.resolve(blob),
      });
    };
    xhr.onerror = () => reject(new Error(t("error.connectionFailed")));
    xhr.ontimeout = () => reject(new Error(t("error.timeout")));
    const onAbort = () => {
      xhr.abort();
      reject(new DOMException("aborted", "AbortError"));
    };
    if (req.signal) {
      if (req.signal.aborted) return onAbort();
      req.signal.addEventListener("abort", onAbort, { once: true });
    }
    xhr.send((req.body as XMLHttpRequestBodyInit | undefined) ?? null);
  });
}

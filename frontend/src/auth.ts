// The signed-in user's token, kept in localStorage, and the gate that asks to sign in again.

export interface Session {
  token: string;
  email: string;
  /** Epoch milliseconds when the token stops working. */
  expiresAt: number;
}

export interface KeyValueStore {
  getItem(key: string): string | null;
  setItem(key: string, value: string): void;
  removeItem(key: string): void;
}

const KEY = "shocklab.session";
const LAST_EMAIL = "shocklab.last-email";

/** expires_at from the JWT's exp claim, when a token carries one. */
export function jwtExpiry(token: string): number | null {
  const part = token.split(".")[1];
  if (!part) return null;
  try {
    const json = atob(part.replace(/-/g, "+").replace(/_/g, "/"));
    const exp = (JSON.parse(json) as { exp?: unknown }).exp;
    return typeof exp === "number" ? exp * 1000 : null;
  } catch {
    return null;
  }
}

export class TokenStore {
  private listeners = new Set<(s: Session | null) => void>();
  private readonly store: KeyValueStore;
  private readonly now: () => number;

  constructor(store: KeyValueStore, now: () => number = Date.now) {
    this.store = store;
    this.now = now;
  }

  get(): Session | null {
    const raw = this.store.getItem(KEY);
    if (!raw) return null;
    try {
      const s = JSON.parse(raw) as Session;
      return typeof s.token === "string" ? s : null;
    } catch {
      return null;
    }
  }

  /** A session from the token endpoint's answer. */
  set(email: string, token: string, expiresInS: number): Session {
    const expiresAt = jwtExpiry(token) ?? this.now() + expiresInS * 1000;
    const s: Session = { token, email, expiresAt };
    this.store.setItem(KEY, JSON.stringify(s));
    this.store.setItem(LAST_EMAIL, email);
    this.emit(s);
    return s;
  }

  clear(): void {
    this.store.removeItem(KEY);
    this.emit(null);
  }

  /** The email last signed in with (kept after sign-out, to prefill the form). */
  lastEmail(): string {
    return this.store.getItem(LAST_EMAIL) ?? "";
  }

  isExpired(s: Session | null = this.get()): boolean {
    return !s || s.expiresAt <= this.now();
  }

  onChange(fn: (s: Session | null) => void): () => void {
    this.listeners.add(fn);
    return () => this.listeners.delete(fn);
  }

  private emit(s: Session | null): void {
    for (const fn of this.listeners) fn(s);
  }
}

export type AuthReason = "token_expired" | "invalid_token" | "not_authenticated";

export class SignInCancelled extends Error {
  constructor() {
    super("Sign-in was cancelled");
    this.name = "SignInCancelled";
  }
}

/**
 * One sign-in prompt however many requests hit a 401 at once: each waits on the same
 * promise and is retried once the user has signed in again. The page underneath (its
 * route, its form input) stays as it is.
 */
export class AuthGate {
  private pending: Promise<void> | null = null;
  private settle: { resolve: () => void; reject: (e: Error) => void } | null = null;
  private readonly show: (reason: AuthReason) => void;

  constructor(show: (reason: AuthReason) => void) {
    this.show = show;
  }

  get waiting(): boolean {
    return this.pending !== null;
  }

  /** Resolves when the user has signed in again; rejects when they give up. */
  require(reason: AuthReason): Promise<void> {
    if (this.pending) return this.pending;
    this.pending = new Promise<void>((resolve, reject) => {
      this.settle = { resolve, reject };
    });
    this.show(reason);
    return this.pending;
  }

  signedIn(): void {
    const s = this.settle;
    this.pending = null;
    this.settle = null;
    s?.resolve();
  }

  cancel(): void {
    const s = this.settle;
    this.pending = null;
    this.settle = null;
    s?.reject(new SignInCancelled());
  }
}

/** Only same-site paths are followed after sign-in (no //host or scheme). */
export function safeNext(next: string | null | undefined, fallback = "/vehicles"): string {
  if (!next || !next.startsWith("/") || next.startsWith("//") || next.startsWith("/\\")) {
    return fallback;
  }
  if (next.startsWith("/signin")) return fallback;
  return next;
}

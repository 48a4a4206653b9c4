import { describe, expect, it, vi } from "vitest";
import { AuthGate, SignInCancelled, TokenStore, jwtExpiry, safeNext } from "../src/auth";
import { MemoryStore, fakeJwt } from "./helpers";

describe("TokenStore", () => {
  it("keeps the session and its expiry from the token's exp claim", () => {
    const store = new TokenStore(new MemoryStore(), () => 1_000_000);
    const token = fakeJwt(2000);
    const s = store.set("tech@demo.test", token, 480 * 60);
    expect(s.expiresAt).toBe(2_000_000);
    expect(store.get()).toEqual({ token, email: "tech@demo.test", expiresAt: 2_000_000 });
    expect(store.isExpired()).toBe(false);
  });

  it("falls back to expires_in for a token without exp", () => {
    const store = new TokenStore(new MemoryStore(), () => 10_000);
    expect(store.set("a@b.c", "opaque", 60).expiresAt).toBe(70_000);
  });

  it("says when the token has expired", () => {
    let now = 0;
    const store = new TokenStore(new MemoryStore(), () => now);
    store.set("a@b.c", fakeJwt(100), 100);
    now = 99_999;
    expect(store.isExpired()).toBe(false);
    now = 100_000;
    expect(store.isExpired()).toBe(true);
  });

  it("clears the session but remembers the email, and tells listeners", () => {
    const store = new TokenStore(new MemoryStore());
    const seen: (string | null)[] = [];
    store.onChange((s) => seen.push(s?.email ?? null));
    store.set("tech@demo.test", fakeJwt(9e9), 60);
    store.clear();
    expect(store.get()).toBeNull();
    expect(store.isExpired()).toBe(true);
    expect(store.lastEmail()).toBe("tech@demo.test");
    expect(seen).toEqual(["tech@demo.test", null]);
  });

  it("ignores a corrupt stored value", () => {
    const mem = new MemoryStore();
    mem.setItem("shocklab.session", "{not json");
    expect(new TokenStore(mem).get()).toBeNull();
  });
});

describe("jwtExpiry", () => {
  it("reads exp in milliseconds, null for other tokens", () => {
    expect(jwtExpiry(fakeJwt(1234))).toBe(1_234_000);
    expect(jwtExpiry("abc")).toBeNull();
    expect(jwtExpiry("a.!!!.c")).toBeNull();
  });
});

describe("AuthGate", () => {
  it("shows one prompt for many waiting requests and releases them all on sign-in", async () => {
    const show = vi.fn();
    const gate = new AuthGate(show);
    const a = gate.require("token_expired");
    const b = gate.require("token_expired");
    expect(show).toHaveBeenCalledTimes(1);
    expect(show).toHaveBeenCalledWith("token_expired");
    expect(gate.waiting).toBe(true);
    gate.signedIn();
    await expect(Promise.all([a, b])).resolves.toEqual([undefined, undefined]);
    expect(gate.waiting).toBe(false);
    void gate.require("invalid_token");
    expect(show).toHaveBeenCalledTimes(2);
  });

  it("rejects the waiting requests when the user gives up", async () => {
    const gate = new AuthGate(() => {});
    const a = gate.require("token_expired");
    gate.cancel();
    await expect(a).rejects.toBeInstanceOf(SignInCancelled);
    expect(gate.waiting).toBe(false);
  });
});

describe("safeNext", () => {
  it("follows only same-site paths", () => {
    expect(safeNext("/sessions/3?x=1")).toBe("/sessions/3?x=1");
    expect(safeNext(null)).toBe("/vehicles");
    expect(safeNext("https://evil.example/")).toBe("/vehicles");
    expect(safeNext("//evil.example/")).toBe("/vehicles");
    expect(safeNext("/\\evil.example")).toBe("/vehicles");
    expect(safeNext("/signin?next=/x")).toBe("/vehicles");
  });
});

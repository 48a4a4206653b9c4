// The signed-in user's workshop (GET /api/v1/workshop), read once per sign-in: its time zone
// (every date the dashboard prints), whether the user may edit its settings, and the live rig.

import type { ApiClient } from "./api/client";
import type { User, Workshop } from "./api/types";
import { setTimeZone } from "./format";
import { t } from "./i18n";

type LiveRig = NonNullable<Workshop["live_rig"]>;

let cached: { token: string; workshop: Workshop } | null = null;

/** Use this answer from now on (after a load, or after an admin saved a change). */
export function rememberWorkshop(token: string, w: Workshop): void {
  cached = { token, workshop: w };
  setTimeZone(w.time_zone);
}

/**
 * The workshop of the token, fetched once per token. `prompt` false: an expired token is
 * thrown, not asked about (the page's own requests ask, with the page in view).
 */
export async function loadWorkshop(api: ApiClient, token: string, signal?: AbortSignal, prompt = true): Promise<Workshop> {
  if (cached?.token === token) return cached.workshop;
  const w = await api.get<Workshop>("/api/v1/workshop", { signal, prompt });
  rememberWorkshop(token, w);
  return w;
}

let account: { token: string; user: User } | null = null;

/** Use this account answer from now on (after a load, or after the user changed it). */
export function rememberAccount(token: string, user: User): void {
  account = { token, user };
}

/** The signed-in user (GET /api/v1/account), fetched once per token: their own language. */
export async function loadAccount(api: ApiClient, token: string, signal?: AbortSignal): Promise<User> {
  if (account?.token === token) return account.user;
  const user = await api.get<User>("/api/v1/account", { signal, prompt: false });
  rememberAccount(token, user);
  return user;
}

/** The user's own language choice for this token (null: follow the workshop, or not loaded). */
export function currentAccountLanguage(token: string | null): string | null {
  return account !== null && account.token === token ? account.user.language : null;
}

/** The workshop loaded for this token, or null before it is. */
export function currentWorkshop(token: string | null): Workshop | null {
  return cached !== null && cached.token === token ? cached.workshop : null;
}

const LOOPBACK = /^(127\.\d+\.\d+\.\d+|localhost|::1|\[::1\])$/i;
const EVERY_ADDRESS = new Set(["0.0.0.0", "::", "[::]", ""]);

/** Where the browser opens the live rig: its URL, or null with the reason it cannot. */
export function rigLink(rig: LiveRig, page: { hostname: string }): { url: string | null; reason: string | null } {
  const bracket = (host: string) => (host.includes(":") && !host.startsWith("[") ? `[${host}]` : host);
  if (EVERY_ADDRESS.has(rig.host)) return { url: `http://${bracket(page.hostname)}:${rig.port}`, reason: null };
  if (LOOPBACK.test(rig.host) && !LOOPBACK.test(page.hostname)) {
    return {
      url: null,
      reason: t("rig.loopback", { address: `${rig.host}:${rig.port}` }),
    };
  }
  return { url: `http://${bracket(rig.host)}:${rig.port}`, reason: null };
}

type Editable = "display_name" | "address" | "time_zone";

/** The settings that changed, as PATCH sends them (an emptied name or address is null). */
export function workshopChanges(before: Pick<Workshop, Editable>, form: Record<Editable, string>): Partial<Record<Editable, string | null>> {
  const out: Partial<Record<Editable, string | null>> = {};
  for (const key of Object.keys(form) as Editable[]) {
    const raw = key === "address" ? form[key].replace(/\s+$/gm, "").trim() : form[key].trim();
    const value = raw === "" && key !== "time_zone" ? null : raw;
    if (value !== (before[key] ?? null)) out[key] = value;
  }
  return out;
}

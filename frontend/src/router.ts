// History routing: paths like /vehicles/12, deep links served by the service's SPA fallback.

export interface RouteMatch {
  name: string;
  params: Record<string, string>;
}

export interface RouteDef {
  name: string;
  pattern: string; // "/vehicles/:id"
  public?: boolean;
}

function compile(pattern: string): { re: RegExp; keys: string[] } {
  const keys: string[] = [];
  const src = pattern
    .split("/")
    .map((seg) => {
      if (seg.startsWith(":")) {
        keys.push(seg.slice(1));
        return "([^/]+)";
      }
      return seg.replace(/[.*+?^${}()|[\]\\]/g, "\\$&");
    })
    .join("/");
  return { re: new RegExp(`^${src}/?$`), keys };
}

export class Routes {
  private readonly compiled: { def: RouteDef; re: RegExp; keys: string[] }[];

  constructor(defs: readonly RouteDef[]) {
    this.compiled = defs.map((def) => ({ def, ...compile(def.pattern) }));
  }

  match(pathname: string): (RouteMatch & { def: RouteDef }) | null {
    for (const { def, re, keys } of this.compiled) {
      const m = re.exec(pathname);
      if (!m) continue;
      const params: Record<string, string> = {};
      keys.forEach((k, i) => {
        params[k] = decodeURIComponent(m[i + 1] ?? "");
      });
      return { name: def.name, params, def };
    }
    return null;
  }
}

/** Whether a click on a link should be handled inside the app (plain left click, same origin). */
export function isAppLinkClick(e: MouseEvent, a: HTMLAnchorElement, origin: string): boolean {
  if (e.defaultPrevented || e.button !== 0) return false;
  if (e.metaKey || e.ctrlKey || e.shiftKey || e.altKey) return false;
  if (a.target && a.target !== "_self") return false;
  if (a.hasAttribute("download") || a.getAttribute("rel") === "external") return false;
  const href = a.getAttribute("href");
  if (!href || !href.startsWith("/") || href.startsWith("//")) return false;
  try {
    const url = new URL(a.href, origin);
    if (url.origin !== origin) return false;
    // Paths of the service itself (API, docs, replay) are real page loads.
    return !/^\/(api|docs|redoc|openapi\.json|replay|healthz|readyz)(\/|$)/.test(url.pathname);
  } catch {
    return false;
  }
}

/** The current location as the app routes it: path plus query. */
export function currentPath(loc: Location = window.location): string {
  return loc.pathname + loc.search;
}

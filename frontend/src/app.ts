// The application shell: layout, navigation, the page lifecycle and the sign-in prompts.

import { ApiClient } from "./api/client";
import { ApiError, isAbort } from "./api/errors";
import { AuthGate, SignInCancelled, TokenStore, type AuthReason } from "./auth";
import { errorBox } from "./components";
import { loadGradingScheme, resetGradingScheme } from "./grades";
import { h, replace } from "./dom";
import { Routes, currentPath, isAppLinkClick, type RouteDef } from "./router";
import { signInForm } from "./pages/signin";
import { currentAccountLanguage, currentWorkshop, loadAccount, loadWorkshop, rigLink } from "./workshop";
import {
  STORED_LANGUAGE_KEY,
  browserLanguages,
  isLanguage,
  type Language,
  onLanguageChange,
  resolveLanguage,
  setLanguage,
  t,
  type MessageKey,
} from "./i18n";

export interface PageContext {
  app: App;
  params: Record<string, string>;
  query: URLSearchParams;
  /** Aborted when the user leaves the page: stops polling and pending requests. */
  signal: AbortSignal;
  root: HTMLElement;
  setTitle(title: string): void;
}

export type PageRender = (ctx: PageContext) => void | Promise<void>;

export interface PageDef extends RouteDef {
  render: PageRender;
  nav?: string; // the nav entry it highlights
}

const NAV: { href: string; label: MessageKey; key: string; admin?: boolean }[] = [
  { href: "/vehicles", label: "nav.vehicles", key: "vehicles" },
  { href: "/upload", label: "nav.upload", key: "upload" },
  { href: "/simulate", label: "nav.simulate", key: "simulate" },
  { href: "/calibration", label: "nav.calibration", key: "calibration" },
  { href: "/workshop", label: "nav.workshop", key: "workshop", admin: true },
];

/** localStorage: the language the signed-in user last had here ({email, language}). */
const SIGNED_IN_LANGUAGE_KEY = "shocklab.signed-in-language";

const REASON_TEXT: Record<AuthReason, MessageKey> = {
  token_expired: "reauth.token_expired",
  invalid_token: "reauth.invalid_token",
  not_authenticated: "reauth.not_authenticated",
};

export class App {
  readonly tokens: TokenStore;
  readonly gate: AuthGate;
  readonly api: ApiClient;
  private readonly routes: Routes;
  private readonly pages: Map<string, PageDef>;
  private readonly root: HTMLElement;
  private main!: HTMLElement;
  private nav!: HTMLElement;
  private userBox!: HTMLElement;
  private dialog: HTMLDialogElement | null = null;
  private controller: AbortController | null = null;
  private renderSeq = 0;
  private readonly storage: Storage;

  constructor(root: HTMLElement, pages: readonly PageDef[], storage: Storage = window.localStorage) {
    this.root = root;
    this.storage = storage;
    this.tokens = new TokenStore(storage);
    this.gate = new AuthGate((reason) => this.showSignInPrompt(reason));
    this.api = new ApiClient({ tokens: this.tokens, gate: this.gate });
    this.routes = new Routes(pages);
    this.pages = new Map(pages.map((p) => [p.name, p]));
    this.tokens.onChange(() => this.renderUser());
  }

  /** The language chosen on the sign-in page (kept in this browser), or null. */
  storedLanguage(): string | null {
    try {
      return this.storage.getItem(STORED_LANGUAGE_KEY);
    } catch {
      return null;
    }
  }

  /** Keeps the sign-in page's choice and switches to it (a signed-in user's choice wins later). */
  chooseStoredLanguage(lang: string): void {
    try {
      this.storage.setItem(STORED_LANGUAGE_KEY, lang);
    } catch {
      /* private mode: the choice lasts for this page only */
    }
    this.applyLanguage();
  }

  /**
   * The current language from what is known: the signed-in user's choice, the workshop's
   * default, this browser's stored choice, the browser's languages (i18n.resolveLanguage).
   */
  applyLanguage(): void {
    const session = this.tokens.get();
    const token = session?.token ?? null;
    const workshop = token ? currentWorkshop(token) : null;
    if (session && !workshop) {
      // A page load while signed in: the language this user had last time in this browser, so
      // that the first requests (the workshop, the account) already ask for it.
      const last = this.signedInLanguage(session.email);
      if (last) return setLanguage(last);
    }
    const lang = resolveLanguage({
      user: token ? currentAccountLanguage(token) : null,
      workshop: workshop?.language ?? null,
      stored: this.storedLanguage(),
      browser: browserLanguages(),
    });
    if (session && workshop) this.rememberSignedInLanguage(session.email, lang);
    setLanguage(lang);
  }

  private signedInLanguage(email: string): Language | null {
    try {
      const raw = JSON.parse(this.storage.getItem(SIGNED_IN_LANGUAGE_KEY) ?? "null") as { email?: unknown; language?: unknown } | null;
      return raw && raw.email === email && isLanguage(raw.language) ? raw.language : null;
    } catch {
      return null;
    }
  }

  private rememberSignedInLanguage(email: string, language: Language): void {
    try {
      this.storage.setItem(SIGNED_IN_LANGUAGE_KEY, JSON.stringify({ email, language }));
    } catch {
      /* private mode: the next page load asks in the stored or the browser's language */
    }
  }

  start(): void {
    this.applyLanguage();
    this.layout();
    // Another language: the shell's words now, the page's by rendering it again.
    onLanguageChange(() => {
      resetGradingScheme();
      this.layout();
      void this.render();
    });
    document.addEventListener("click", (e) => {
      const a = (e.target as Element | null)?.closest?.("a");
      if (a && isAppLinkClick(e, a as HTMLAnchorElement, window.location.origin)) {
        e.preventDefault();
        this.navigate((a as HTMLAnchorElement).getAttribute("href")!);
      }
    });
    window.addEventListener("popstate", () => void this.render());
    // Another tab signed in or out: follow it.
    window.addEventListener("storage", (e) => {
      if (e.key === "shocklab.session") this.renderUser();
    });
    void this.render();
  }

  navigate(path: string, opts: { replace?: boolean } = {}): void {
    if (opts.replace) window.history.replaceState(null, "", path);
    else window.history.pushState(null, "", path);
    void this.render();
  }

  /** Changes the query of the current page (e.g. a search term) without rendering it again. */
  setQuery(params: Record<string, string | null>): void {
    const url = new URL(window.location.href);
    for (const [k, v] of Object.entries(params)) {
      if (v === null || v === "") url.searchParams.delete(k);
      else url.searchParams.set(k, v);
    }
    window.history.replaceState(null, "", url.pathname + url.search);
  }

  signOut(): void {
    this.tokens.clear();
    if (this.gate.waiting) this.gate.cancel();
    this.closePrompt();
    this.navigate("/signin", { replace: true });
  }

  private layout(): void {
    this.nav = h("nav", { class: "nav", "aria-label": t("app.navMain") });
    this.userBox = h("div", { class: "user" });
    this.main = h("main", { id: "main", class: "main", tabindex: "-1" });
    replace(
      this.root,
      h("a", { class: "skip-link", href: "#main" }, t("app.skip")),
      h(
        "header",
        { class: "topbar" },
        h(
          "a",
          { class: "brand", href: "/vehicles", "aria-label": t("app.home") },
          h("span", { class: "brand-mark", "aria-hidden": "true" }, "\u03a6"),
          "ShockLab",
        ),
        this.nav,
        this.userBox,
      ),
      this.main,
    );
    // The skip link focuses the main region without touching the route.
    this.root.querySelector(".skip-link")?.addEventListener("click", (e) => {
      e.preventDefault();
      this.main.focus();
    });
    this.renderUser();
  }

  private renderNav(active: string | undefined): void {
    const session = this.tokens.get();
    const workshop = currentWorkshop(session?.token ?? null);
    // The live rig (viser) opens in a tab of its own: it is another server, not a page here.
    const rig = workshop?.live_rig ? rigLink(workshop.live_rig, window.location).url : null;
    replace(
      this.nav,
      session
        ? [
            NAV.filter((n) => !n.admin || workshop?.editable).map((n) =>
              h(
                "a",
                { href: n.href, class: "nav-link", "aria-current": n.key === active ? "page" : null },
                t(n.label),
              ),
            ),
            rig
              ? h(
                  "a",
                  { href: rig, class: "nav-link", target: "_blank", rel: "noopener external", "data-testid": "live-rig-link" },
                  t("nav.liveRig"),
                  h("span", { "aria-hidden": "true" }, " \u2197"),
                  h("span", { class: "sr-only" }, ` ${t("app.newTab")}`),
                )
              : null,
          ]
        : null,
    );
  }

  private renderUser(): void {
    if (!this.userBox) return;
    const s = this.tokens.get();
    replace(
      this.userBox,
      s
        ? [
            h("a", { href: "/account", class: "user-email", title: t("app.signedInAs", { email: s.email }), "data-testid": "account-link" }, s.email),
            h("button", { type: "button", class: "btn btn-quiet", onclick: () => this.signOut() }, t("app.signOut")),
          ]
        : null,
    );
  }

  async render(): Promise<void> {
    const seq = ++this.renderSeq;
    this.controller?.abort();
    const controller = new AbortController();
    this.controller = controller;
    const loc = window.location;
    const match = this.routes.match(loc.pathname);
    if (!match) {
      if (loc.pathname === "/" || loc.pathname === "") return this.navigate("/vehicles", { replace: true });
    }
    const page = match ? this.pages.get(match.name) : this.pages.get("not-found");
    if (!page) return;
    if (!page.public && this.tokens.get() === null) {
      const next = encodeURIComponent(currentPath());
      return this.navigate(`/signin?next=${next}`, { replace: true });
    }
    const session = this.tokens.get();
    if (!page.public && session) {
      // The workshop's time zone and settings, once per sign-in: dates, nav and rig link need them.
      try {
        await loadWorkshop(this.api, session.token, controller.signal, false);
      } catch (err) {
        if (isAbort(err) || controller.signal.aborted || err instanceof SignInCancelled) return;
        // Not fatal: dates fall back to the browser's time zone, no admin entry or rig link.
      }
      try {
        // The user's own language choice (null: the workshop's default).
        await loadAccount(this.api, session.token, controller.signal);
      } catch (err) {
        if (isAbort(err) || controller.signal.aborted || err instanceof SignInCancelled) return;
        // Not fatal: the workshop's language, else the browser's.
      }
      if (seq !== this.renderSeq) return;
    }
    // The language as now known; a change renders the shell and this page again.
    const before = this.renderSeq;
    this.applyLanguage();
    if (before !== this.renderSeq) return;
    this.renderNav(page.nav);
    const container = h("div", { class: `page page-${page.name}` });
    replace(this.main, container);
    const ctx: PageContext = {
      app: this,
      params: match?.params ?? {},
      query: new URLSearchParams(loc.search),
      signal: controller.signal,
      root: container,
      setTitle: (title) => {
        document.title = `${title} \u00b7 ShockLab`;
      },
    };
    try {
      // Grades are drawn and worded as the service's scheme says (fetched once, public).
      await loadGradingScheme(this.api);
      await page.render(ctx);
    } catch (err) {
      if (isAbort(err) || controller.signal.aborted || err instanceof SignInCancelled) return;
      // The page's own "Loading..." would spin on beside the error.
      container.querySelectorAll(".loading").forEach((el) => el.remove());
      if (err instanceof ApiError && err.status === 404) {
        container.appendChild(h("h1", { tabindex: "-1", class: "page-title" }, t("app.notFound")));
      }
      container.appendChild(errorBox(err));
    }
    if (seq !== this.renderSeq) return;
    // Keyboard and screen-reader users land on the new page's heading (unless they are
    // already typing in it).
    const heading = container.querySelector<HTMLElement>("h1");
    const active = document.activeElement;
    if (heading && !this.dialog && (!active || active === document.body || !container.contains(active))) {
      heading.focus();
    }
  }

  /** The sign-in prompt over the current page, for an expired token: nothing under it changes. */
  private showSignInPrompt(reason: AuthReason): void {
    this.closePrompt();
    const dialog = h("dialog", {
      class: "signin-dialog",
      "aria-labelledby": "reauth-title",
      "data-testid": "reauth-dialog",
    }) as HTMLDialogElement;
    const form = signInForm(this, {
      email: this.tokens.get()?.email ?? this.tokens.lastEmail(),
      submitLabel: t("reauth.submit"),
      onSignedIn: () => {
        this.closePrompt();
        this.gate.signedIn();
      },
    });
    dialog.append(
      h("h2", { id: "reauth-title" }, t("reauth.title")),
      h("p", { class: "dialog-lead" }, t(REASON_TEXT[reason])),
      form,
      h(
        "p",
        { class: "dialog-alt" },
        h("button", { type: "button", class: "btn btn-link", onclick: () => this.signOut() }, t("reauth.signOutInstead")),
      ),
    );
    // Escape would leave the page's requests waiting: it does nothing here.
    dialog.addEventListener("cancel", (e) => e.preventDefault());
    document.body.appendChild(dialog);
    this.dialog = dialog;
    if (typeof dialog.showModal === "function") dialog.showModal();
    else dialog.setAttribute("open", "");
    const email = dialog.querySelector<HTMLInputElement>("input[type=email]");
    const first = email?.value ? dialog.querySelector<HTMLInputElement>("input[type=password]") : email;
    first?.focus();
  }

  private closePrompt(): void {
    if (!this.dialog) return;
    if (this.dialog.open && typeof this.dialog.close === "function") this.dialog.close();
    this.dialog.remove();
    this.dialog = null;
  }
}


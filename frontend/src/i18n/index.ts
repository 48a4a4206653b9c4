// The dashboard's languages: the current one, its message catalogue, and how it is chosen.
// English (en.ts) defines the keys; de.ts and pl.ts are typed to have exactly those keys.
// Words the API sends already localised (verdicts, warnings, data-quality and error messages,
// grade words) are shown as they come and are not in these catalogues.

import { de } from "./de";
import { en } from "./en";
import { pl } from "./pl";

export type Language = "en" | "de" | "pl";
export const LANGUAGES: readonly Language[] = ["en", "de", "pl"];
export const DEFAULT_LANGUAGE: Language = "en";
export type MessageKey = keyof typeof en;
export type Catalogue = Record<MessageKey, string>;
export type Params = Record<string, string | number>;

export const CATALOGUES: Record<Language, Catalogue> = { en, de, pl };

/** Each language's name in its own language (the same in every catalogue). */
export const LANGUAGE_NAMES: Record<Language, string> = { en: "English", de: "Deutsch", pl: "Polski" };

/** localStorage key of the language chosen before sign-in (the sign-in page's picker). */
export const STORED_LANGUAGE_KEY = "shocklab.language";

let current: Language = DEFAULT_LANGUAGE;
const listeners = new Set<(lang: Language) => void>();

export function isLanguage(x: unknown): x is Language {
  return typeof x === "string" && (LANGUAGES as readonly string[]).includes(x);
}

/** The supported language of a BCP 47 tag ("de-DE" is "de"), or null. */
export function supportedLanguage(tag: string | null | undefined): Language | null {
  if (!tag) return null;
  const base = tag.trim().toLowerCase().split(/[-_]/)[0];
  return isLanguage(base) ? base : null;
}

/**
 * The current language as the contract orders it: the user's own choice, else the workshop's
 * default, else (before sign-in) the choice stored in this browser, else the first supported
 * language of the browser's list, else English.
 */
export function resolveLanguage(opts: {
  user?: string | null;
  workshop?: string | null;
  stored?: string | null;
  browser?: readonly string[];
}): Language {
  if (isLanguage(opts.user)) return opts.user;
  if (isLanguage(opts.workshop)) return opts.workshop;
  if (isLanguage(opts.stored)) return opts.stored;
  for (const tag of opts.browser ?? []) {
    const lang = supportedLanguage(tag);
    if (lang) return lang;
  }
  return DEFAULT_LANGUAGE;
}

/** The browser's languages (navigator.languages), empty where there is no navigator. */
export function browserLanguages(): readonly string[] {
  if (typeof navigator === "undefined") return [];
  return navigator.languages?.length ? navigator.languages : navigator.language ? [navigator.language] : [];
}

export function currentLanguage(): Language {
  return current;
}

/** Switches the language: `<html lang>` follows, listeners (the app shell) re-render. */
export function setLanguage(lang: Language): void {
  const changed = lang !== current;
  current = lang;
  if (typeof document !== "undefined") document.documentElement.lang = lang;
  if (changed) for (const fn of listeners) fn(lang);
}

export function onLanguageChange(fn: (lang: Language) => void): () => void {
  listeners.add(fn);
  return () => listeners.delete(fn);
}

/** `{name}` placeholders of a message filled in (a missing parameter stays visible). */
export function fill(template: string, params?: Params): string {
  if (!params) return template;
  return template.replace(/\{(\w+)\}/g, (whole, name: string) =>
    Object.prototype.hasOwnProperty.call(params, name) ? String(params[name]) : whole,
  );
}

/** The message `key` in the current language (English where a translation is missing). */
export function t(key: MessageKey, params?: Params): string {
  const text = CATALOGUES[current][key] || en[key];
  return fill(text, params);
}

type PluralBase = {
  [K in MessageKey]: K extends `${infer B}.one` ? (`${B}.few` extends MessageKey ? B : never) : never;
}[MessageKey];

/**
 * A counted message: the catalogue has `<base>.one`, `.few`, `.many` and `.other` (Polish
 * needs all four; English and German use one/other), chosen with Intl.PluralRules.
 */
export function tn(base: PluralBase, n: number, params?: Params): string {
  const rule = new Intl.PluralRules(current).select(n);
  const form = (["one", "few", "many"] as const).includes(rule as "one") ? rule : "other";
  return t(`${base}.${form}` as MessageKey, { n, ...params });
}

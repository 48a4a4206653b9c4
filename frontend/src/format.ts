// Numbers, dates and names as the dashboard prints them.

import type { AxleName, WheelId } from "./api/types";
import { currentLanguage, t } from "./i18n";

export const DASH = "\u2013";

const numberFormats = new Map<string, Intl.NumberFormat>();

function numberFormat(digits: number, grouping: boolean): Intl.NumberFormat {
  const key = `${currentLanguage()}:${digits}:${grouping}`;
  let f = numberFormats.get(key);
  if (!f) {
    f = new Intl.NumberFormat(currentLanguage(), {
      minimumFractionDigits: digits,
      maximumFractionDigits: digits,
      useGrouping: grouping,
    });
    numberFormats.set(key, f);
  }
  return f;
}

/**
 * The one number format of the dashboard: `digits` decimals in the current language (decimal
 * comma in German and Polish), no digit grouping (measured values, as the glossary says), the
 * true minus sign U+2212.
 */
export function num(x: number | null | undefined, digits = 1): string {
  if (x === null || x === undefined || !Number.isFinite(x)) return DASH;
  return numberFormat(digits, false).format(x).replace("-", "\u2212");
}

/** A count (tests, kilometres): an integer with the language's digit grouping. */
export function count(x: number | null | undefined): string {
  if (x === null || x === undefined || !Number.isFinite(x)) return DASH;
  return numberFormat(0, true).format(x).replace("-", "\u2212");
}

/** A number with the fewest digits it needs (up to `maxDigits`), e.g. a grade bound "35". */
export function plain(x: number, maxDigits = 2): string {
  const f = new Intl.NumberFormat(currentLanguage(), { maximumFractionDigits: maxDigits, useGrouping: false });
  return f.format(x).replace("-", "\u2212");
}

/** A number with 3 significant digits (very large or small fitted parameters). */
export function precise(x: number, significant = 3): string {
  const f = new Intl.NumberFormat(currentLanguage(), { maximumSignificantDigits: significant, notation: "scientific" });
  return f.format(x).replace("-", "\u2212");
}

export function deg(x: number | null | undefined, digits = 1): string {
  return x === null || x === undefined || !Number.isFinite(x) ? DASH : `${num(x, digits)}\u00b0`;
}

export function hz(x: number | null | undefined, digits = 2): string {
  return x === null || x === undefined || !Number.isFinite(x) ? DASH : `${num(x, digits)}\u00a0Hz`;
}

export function pct(x: number | null | undefined, digits = 0): string {
  return x === null || x === undefined || !Number.isFinite(x) ? DASH : `${num(x, digits)}\u00a0%`;
}

// The workshop's time zone (GET /api/v1/workshop): every date and time the dashboard prints is
// the workshop's local time, as its reports print it; undefined: the browser's own.
let timeZone: string | undefined;

/** Print dates and times in this IANA time zone from now on (undefined: the browser's). */
export function setTimeZone(tz: string | undefined): void {
  timeZone = tz;
}

/** The time zone dates are printed in (undefined: the browser's). */
export function workshopTimeZone(): string | undefined {
  return timeZone;
}

function parsed(iso: string | null | undefined): Date | string {
  if (!iso) return DASH;
  const d = new Date(iso);
  return Number.isNaN(d.getTime()) ? iso : d;
}

/** A chart's time tick, in the same locale and zone: the date, or a short date and time. */
export function tickDate(epochS: number, withTime: boolean, locale: string = currentLanguage()): string {
  const opts: Intl.DateTimeFormatOptions = withTime
    ? { month: "short", day: "numeric", hour: "numeric", minute: "2-digit", timeZone }
    : { dateStyle: "medium", timeZone };
  return new Intl.DateTimeFormat(locale, opts).format(new Date(epochS * 1000));
}

/** A date and time in the one format of the dashboard: the user's locale, the workshop's zone. */
export function dateTime(iso: string | null | undefined, locale: string = currentLanguage()): string {
  const d = parsed(iso);
  if (typeof d === "string") return d;
  return new Intl.DateTimeFormat(locale, { dateStyle: "medium", timeStyle: "short", timeZone }).format(d);
}

const WHEEL_KEYS = { FL: "wheel.FL", FR: "wheel.FR", RL: "wheel.RL", RR: "wheel.RR" } as const;

export const WHEELS: readonly WheelId[] = ["FL", "FR", "RL", "RR"];

export function wheelName(w: WheelId | string | null | undefined): string {
  if (!w) return t("wheel.any");
  const key = WHEEL_KEYS[w as WheelId];
  return key ? t(key) : w;
}

export function axleName(a: AxleName): string {
  return a === "front" ? t("axle.front") : t("axle.rear");
}

export function bytes(n: number): string {
  if (n < 1024) return `${num(n, 0)}\u00a0B`;
  if (n < 1024 * 1024) return `${num(n / 1024, 0)}\u00a0kB`;
  return `${num(n / 1024 / 1024, 1)}\u00a0MB`;
}

/** ISO 3779 VIN: 17 characters, no I, O or Q. */
export function vinProblem(vin: string): string | null {
  const v = vin.trim().toUpperCase();
  if (!v) return t("vin.empty");
  if (/[IOQ]/.test(v)) return t("vin.ioq");
  if (!/^[A-HJ-NPR-Z0-9]*$/.test(v)) return t("vin.chars");
  if (v.length !== 17) return t("vin.length", { n: v.length });
  return null;
}

export function vehicleTitle(v: {
  registration: string | null;
  make?: string | null;
  model?: string | null;
  vin: string;
}): string {
  const name = [v.make, v.model].filter(Boolean).join(" ");
  if (v.registration) return name ? `${v.registration} \u00b7 ${name}` : v.registration;
  return name ? `${name} \u00b7 ${v.vin}` : v.vin;
}

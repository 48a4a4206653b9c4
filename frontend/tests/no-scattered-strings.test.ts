// No words for people outside the catalogue: every string literal of the dashboard's sources
// (src/, except the catalogues and the generated API types) that reads like English text is
// reported, unless it sits where no person reads it (a class name, a test id, an attribute
// value, a developer's exception) or is listed below with the reason.

import { readFileSync, readdirSync, statSync } from "node:fs";
import { join, relative } from "node:path";
import ts from "typescript";
import { describe, expect, it } from "vitest";

const SRC = join(__dirname, "..", "src");
const SKIP = new Set(["i18n/en.ts", "i18n/de.ts", "i18n/pl.ts", "i18n/index.ts", "api/schema.d.ts"]);

/** Attributes and option names whose values are for the machine, not for people. */
const MACHINE_KEYS = new Set([
  "class", "id", "for", "type", "name", "role", "rel", "target", "href", "src", "accept", "autocomplete",
  "inputmode", "spellcheck", "allow", "referrerpolicy", "data-testid", "data-code", "data-status", "data-wheel",
  "data-axle", "data-grade", "data-severity", "data-feature", "data-model", "data-file", "data-run", "style",
  "viewBox", "points", "d", "stroke", "fill", "stroke-width", "stroke-linecap", "stroke-linejoin", "lang",
  "font", "labelFont", "cssClass", "icon", "color", "tint", "aria-hidden", "aria-live", "aria-current",
  "aria-labelledby", "aria-describedby", "method", "list", "datetime", "value", "key", "format", "kind",
]);

/** Literals that look like words but are not for people, with the reason. */
const ALLOWED = new Map<string, string>([
  ["the grading scheme is not loaded (GET /api/v1/grading)", "developer's exception"],
  ["Sign-in was cancelled", "the SignInCancelled exception's name, never shown"],
  ["px system-ui, sans-serif", "a CSS font (canvas)"],
  ["facts facts-inline", "CSS classes"],
  ["friction friction-", "a CSS class prefix"],
  ["Bearer", "the HTTP authorization scheme"],
]);

function files(dir: string): string[] {
  return readdirSync(dir).flatMap((f) => {
    const p = join(dir, f);
    return statSync(p).isDirectory() ? files(p) : p.endsWith(".ts") ? [p] : [];
  });
}

/** Text a person would read: two words of letters, or one capitalised word of 3+ letters. */
function readsLikeText(s: string): boolean {
  const t = s.trim();
  if (!t || /^[a-z0-9_.:/#*-]+$/.test(t)) return false; // codes, paths, selectors
  if (/^[.#\[]|^\s*\(|=>|[{};]/.test(t)) return false; // CSS selectors, code
  return /\b[A-Za-z]{2,}\s+[A-Za-z]{2,}\b/.test(t) || /^[A-Z][a-z]{2,}[.!?:]?$/.test(t);
}

function inMachineContext(node: ts.Node): boolean {
  for (let p: ts.Node | undefined = node.parent; p; p = p.parent) {
    if (ts.isImportDeclaration(p) || ts.isExportDeclaration(p)) return true;
    if (ts.isPropertyAssignment(p)) {
      const key = p.name.getText().replace(/^["']|["']$/g, "");
      if (MACHINE_KEYS.has(key) && p.initializer.pos <= node.pos) return true;
    }
    if (ts.isNewExpression(p) && /Error$/.test(p.expression.getText())) return true;
    if (ts.isThrowStatement(p)) return true;
    if (ts.isBinaryExpression(p) && /^(===|!==|==|!=)$/.test(p.operatorToken.getText())) return true;
    if (ts.isCallExpression(p)) {
      const callee = p.expression.getText();
      // Selectors, attributes, events, storage keys, headers, URLs, t() keys.
      if (/(^|\.)(querySelector(All)?|closest|getAttribute|setAttribute|removeAttribute|addEventListener|getItem|setItem|removeItem|header|get|post|put|patch|json|send|download|createElement|createElementNS|h|svg|uid|t|tn|replace|test|exec|split|startsWith|endsWith|includes|matchAll|match)$/.test(callee) &&
        p.arguments[0] && p.arguments[0].pos <= node.pos && node.end <= p.arguments[0].end) return true;
    }
    if (ts.isTypeNode(p)) return true;
  }
  return false;
}

/** The literals of one source text that read like words for people. */
function scan(rel: string, source: string): string[] {
  const out: string[] = [];
  const sf = ts.createSourceFile(rel, source, ts.ScriptTarget.ES2022, true);
  const visit = (node: ts.Node): void => {
    let text: string | null = null;
    if (ts.isStringLiteral(node) || ts.isNoSubstitutionTemplateLiteral(node)) text = node.text;
    else if (ts.isTemplateHead(node) || ts.isTemplateMiddle(node) || ts.isTemplateTail(node)) text = node.text;
    if (text !== null && readsLikeText(text) && !ALLOWED.has(text.trim()) && !inMachineContext(node)) {
      const { line } = sf.getLineAndCharacterOfPosition(node.getStart());
      out.push(`${rel}:${line + 1}: ${JSON.stringify(text)}`);
    }
    ts.forEachChild(node, visit);
  };
  visit(sf);
  return out;
}

function scattered(): string[] {
  return files(SRC).flatMap((file) => {
    const rel = relative(SRC, file).replace(/\\/g, "/");
    return SKIP.has(rel) ? [] : scan(rel, readFileSync(file, "utf8"));
  });
}

describe("the dashboard's sources", () => {
  it("write no words for people outside the message catalogue", () => {
    expect(scattered()).toEqual([]);
  });

  it("the scan finds words in a page and leaves class names, test ids, keys and exceptions", () => {
    const source = [
      'h("p", { class: "muted small", "data-testid": "x-y" }, t("session.note"));',
      'h("p", null, "No tests yet.");',
      "h(\"td\", null, `Joint-play test: ${words}`);",
      'h("button", { title: "Run the analysis again" }, "Save");',
      'throw new Error("the scheme is not loaded");',
      'if (x === "not a word") return;',
      'window.prompt("Why is the test wrong?");',
    ].join("\n");
    expect(scan("page.ts", source)).toEqual([
      'page.ts:2: "No tests yet."',
      'page.ts:3: "Joint-play test: "',
      'page.ts:4: "Run the analysis again"',
      'page.ts:4: "Save"',
      'page.ts:7: "Why is the test wrong?"',
    ]);
  });
});

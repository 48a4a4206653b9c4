// Upload: drop one or more recordings, VIN and wheel per file, upload as the signed-in user;
// a bad file's problem shown with its line, column and the text found there.

import type { PageContext } from "../app";
import { ApiError, isAbort, recordingLines } from "../api/errors";
import { isJointPlay, type UploadAnswer } from "../api/types";
import { errorBox, gradeBadge, pageHeader, progressBar, simulatedBadge, verdictBadge } from "../components";
import { h, replace, uid } from "../dom";
import { WHEELS, bytes, deg, vinProblem, wheelName } from "../format";
import { jointPlayLook } from "../grades";
import { t, tn } from "../i18n";
import { EXCERPT_READ_BYTES, excerpt, sniffRecording, wheelFromName } from "../recording";

type RowState = "ready" | "uploading" | "done" | "failed";

interface Row {
  key: string;
  file: File;
  vin: HTMLInputElement;
  wheel: HTMLSelectElement;
  el: HTMLElement;
  status: HTMLElement;
  state: RowState;
  answer?: UploadAnswer;
  /** The VIN the file's own metadata names, if any: it wins over the VIN for all files. */
  fileVin?: string;
  note: HTMLElement;
}

export function renderUpload(ctx: PageContext): void {
  ctx.setTitle(t("nav.upload"));
  const rows: Row[] = [];
  const vinId = uid("vin");
  const odoId = uid("odo");
  const fileId = uid("files");
  const vin = h("input", {
    id: vinId,
    name: "vin",
    value: ctx.query.get("vin") ?? "",
    maxlength: "17",
    autocomplete: "off",
    spellcheck: "false",
    class: "mono",
    "aria-describedby": `${vinId}-hint`,
  });
  const odometer = h("input", { id: odoId, name: "odometer_km", type: "number", min: "0", max: "5000000", inputmode: "numeric" });
  const fileInput = h("input", {
    id: fileId,
    type: "file",
    multiple: true,
    accept: ".csv,.json,.gz,text/csv,application/json,application/gzip",
    class: "file-input",
  });
  const drop = h(
    "div",
    { class: "dropzone", "data-testid": "dropzone" },
    h("p", { class: "drop-title" }, t("upload.drop")),
    h("p", { class: "muted" }, t("upload.dropHint")),
    h("label", { for: fileId, class: "btn btn-primary" }, t("upload.choose")),
    fileInput,
  );
  const list = h("ol", { class: "upload-list", "aria-label": t("upload.files") });
  const summary = h("div", { class: "upload-summary", "aria-live": "polite" });
  const uploadBtn = h("button", { type: "submit", class: "btn btn-primary btn-wide", disabled: true }, t("upload.upload"));
  const clearBtn = h("button", { type: "button", class: "btn", disabled: true }, t("upload.clear"));
  const form = h(
    "form",
    { class: "form upload-form", novalidate: true },
    h(
      "div",
      { class: "field-row" },
      h(
        "div",
        { class: "field" },
        h("label", { for: vinId }, t("upload.vinAll")),
        vin,
        h("p", { class: "hint", id: `${vinId}-hint` }, t("upload.vinHint")),
      ),
      h("div", { class: "field field-narrow" }, h("label", { for: odoId }, t("upload.odometer")), odometer),
    ),
    drop,
    list,
    h("div", { class: "actions" }, uploadBtn, clearBtn),
    summary,
  );
  ctx.root.append(
    pageHeader(t("upload.heading")),
    h("p", { class: "lead" }, t("upload.signedIn", { email: ctx.app.tokens.get()?.email ?? "\u2013" })),
    form,
  );

  const refreshButtons = () => {
    uploadBtn.disabled = !rows.some((r) => r.state === "ready" || r.state === "failed");
    clearBtn.disabled = rows.length === 0;
    const left = rows.filter((r) => r.state !== "done").length;
    uploadBtn.textContent = left > 1 || (left === 1 && rows.length > 1) ? tn("upload.uploadFiles", left) : t("upload.upload");
  };

  vin.addEventListener("input", () => {
    // Rows that follow the shared VIN show it as their placeholder.
    for (const r of rows) {
      r.vin.placeholder = vin.value.trim().toUpperCase() || t("common.vin");
      vinNote(r);
    }
  });

  async function addFiles(files: Iterable<File>): Promise<void> {
    for (const file of files) {
      const key = `${file.name}:${file.size}:${file.lastModified}`;
      if (rows.some((r) => r.key === key)) continue;
      const row = makeRow(file, key);
      rows.push(row);
      list.append(row.el);
      try {
        const sniffed = sniffRecording(new Uint8Array(await file.slice(0, 65536).arrayBuffer()));
        const w = sniffed.wheel ?? wheelFromName(file.name);
        if (w && !row.wheel.dataset.touched) row.wheel.value = w;
        if (sniffed.vin && !row.vin.value) {
          row.vin.value = sniffed.vin;
          row.fileVin = sniffed.vin.toUpperCase();
          if (!vin.value) vin.value = sniffed.vin;
        }
        vinNote(row);
      } catch {
        /* unreadable here: the server will say what is wrong */
      }
    }
    refreshButtons();
  }

  /** Says so when the file's own VIN overrides the VIN typed for all files. */
  function vinNote(row: Row): void {
    const typed = vin.value.trim().toUpperCase();
    const differs = row.fileVin && typed && typed !== row.fileVin && row.vin.value.trim().toUpperCase() === row.fileVin;
    replace(
      row.note,
      differs
        ? t("upload.vinDiffers", { file: row.fileVin ?? "", typed })
        : null,
    );
  }

  function makeRow(file: File, key: string): Row {
    const vId = uid("row-vin");
    const wId = uid("row-wheel");
    const rowVin = h("input", {
      id: vId,
      class: "mono",
      maxlength: "17",
      placeholder: vin.value.trim().toUpperCase() || t("common.vin"),
      autocomplete: "off",
      spellcheck: "false",
    });
    const wheel = h("select", { id: wId });
    wheel.append(h("option", { value: "" }, t("upload.fromFile")));
    for (const w of WHEELS) wheel.append(h("option", { value: w }, `${w} \u2013 ${wheelName(w)}`));
    wheel.addEventListener("change", () => (wheel.dataset.touched = "1"));
    const status = h("div", { class: "row-status", "aria-live": "polite" });
    const note = h("p", { class: "row-note warning", "data-testid": "vin-note", "aria-live": "polite" });
    const remove = h("button", { type: "button", class: "btn btn-small btn-quiet", "aria-label": t("upload.removeFile", { name: file.name }) }, t("upload.remove"));
    const el = h(
      "li",
      { class: "upload-row", "data-file": file.name },
      h(
        "div",
        { class: "row-main" },
        h("div", { class: "row-file" }, h("strong", null, file.name), h("span", { class: "muted" }, ` ${bytes(file.size)}`)),
        h("div", { class: "field" }, h("label", { for: vId }, t("common.vin")), rowVin),
        h("div", { class: "field" }, h("label", { for: wId }, t("common.wheel")), wheel),
        remove,
      ),
      note,
      status,
    );
    const row: Row = { key, file, vin: rowVin, wheel, el, status, note, state: "ready" };
    rowVin.addEventListener("input", () => vinNote(row));
    remove.addEventListener("click", () => {
      const i = rows.indexOf(row);
      if (i >= 0) rows.splice(i, 1);
      el.remove();
      refreshButtons();
      fileInput.focus();
    });
    return row;
  }

  fileInput.addEventListener("change", () => {
    void addFiles(Array.from(fileInput.files ?? []));
    fileInput.value = "";
  });
  for (const ev of ["dragenter", "dragover"]) {
    drop.addEventListener(ev, (e) => {
      e.preventDefault();
      drop.classList.add("dragging");
    });
  }
  for (const ev of ["dragleave", "drop"]) {
    drop.addEventListener(ev, (e) => {
      e.preventDefault();
      drop.classList.remove("dragging");
    });
  }
  drop.addEventListener("drop", (e) => {
    const files = (e as DragEvent).dataTransfer?.files;
    if (files?.length) void addFiles(Array.from(files));
  });
  clearBtn.addEventListener("click", () => {
    rows.splice(0).forEach((r) => r.el.remove());
    replace(summary);
    refreshButtons();
  });

  form.addEventListener("submit", async (e) => {
    e.preventDefault();
    const todo = rows.filter((r) => r.state === "ready" || r.state === "failed");
    // Every file needs a valid VIN before anything is sent.
    let blocked = false;
    for (const r of todo) {
      const v = (r.vin.value || vin.value).trim().toUpperCase();
      const problem = vinProblem(v);
      if (problem) {
        blocked = true;
        replace(r.status, h("p", { class: "msg msg-error", role: "alert" }, `${problem}.`));
        r.vin.setAttribute("aria-invalid", "true");
      } else r.vin.removeAttribute("aria-invalid");
    }
    if (blocked) {
      (todo.find((r) => r.vin.getAttribute("aria-invalid")) ? vin : uploadBtn).focus();
      return;
    }
    uploadBtn.disabled = true;
    const sessions = new Map<string, number>(); // VIN -> test session of this batch
    for (const r of todo) {
      if (ctx.signal.aborted) return;
      await uploadRow(r, sessions);
    }
    refreshButtons();
    showSummary();
  });

  async function uploadRow(r: Row, sessions: Map<string, number>): Promise<void> {
    const v = (r.vin.value || vin.value).trim().toUpperCase();
    const body = new FormData();
    body.append("file", r.file, r.file.name);
    body.append("vin", v);
    if (r.wheel.value) body.append("wheel", r.wheel.value);
    if (odometer.value.trim()) body.append("odometer_km", odometer.value.trim());
    const joined = sessions.get(v);
    if (joined) body.append("test_session_id", String(joined));
    r.state = "uploading";
    r.el.dataset.state = "uploading";
    const bar = progressBar(0, t("upload.uploading", { name: r.file.name }));
    replace(r.status, h("div", { class: "row-progress" }, bar, h("span", { class: "muted" }, t("upload.analysing"))));
    try {
      const answer = await ctx.app.api.post<UploadAnswer>("/api/v1/measurements", {
        form: body,
        signal: ctx.signal,
        headers: { "Idempotency-Key": idempotencyKey(r.file, [v, r.wheel.value, odometer.value.trim(), joined ?? ""]) },
        onUploadProgress: (f) => {
          bar.value = f;
        },
      });
      r.state = "done";
      r.answer = answer;
      r.el.dataset.state = "done";
      sessions.set(v, answer.test_session_id);
      const res = answer.result;
      replace(
        r.status,
        h(
          "div",
          { class: "row-result" },
          h("span", { class: "ok", "data-testid": "stored" }, answer.already_stored ? `\u2714 ${t("upload.already")} ` : `\u2714 ${t("upload.stored")} `),
          ...(isJointPlay(res)
            ? [
                h(
                  "span",
                  { class: "row-phi" },
                  t("upload.jointPlay", { wheel: wheelName(res.wheel), condition: jointPlayLook(res.lateral.condition).words }),
                ),
              ]
            : [
                h("span", { class: "row-phi" }, `${wheelName(res.wheel)}: \u03a6min ${deg(res.phi_min_deg)}`),
                res.verdict ? verdictBadge(res.verdict, { size: "s" }) : gradeBadge(res.grade, { words: res.grade_words ?? undefined, size: "s" }),
              ]),
          res.simulated ? simulatedBadge() : null,
          h("a", { href: `/sessions/${answer.test_session_id}` }, t("upload.openSession")),
        ),
      );
    } catch (err) {
      if (isAbort(err)) return;
      r.state = "failed";
      r.el.dataset.state = "failed";
      replace(r.status, await uploadError(err, r.file));
    }
  }

  function showSummary(): void {
    const done = rows.filter((r) => r.state === "done");
    const failed = rows.filter((r) => r.state === "failed");
    const sessionIds = [...new Set(done.map((r) => r.answer!.test_session_id))];
    replace(
      summary,
      h(
        "div",
        { class: failed.length ? "msg msg-warn" : "msg msg-ok", role: "status" },
        t("upload.summary", { stored: done.length, rejected: failed.length }),
        sessionIds.map((id) => [" ", h("a", { href: `/sessions/${id}` }, t("upload.openSessionN", { id }))]),
      ),
    );
  }
}

const keys = new WeakMap<File, string>();
/** One key per file and request: a retry after a lost answer is not stored twice. */
function idempotencyKey(file: File, request: (string | number)[]): string {
  let base = keys.get(file);
  if (!base) {
    base = typeof crypto !== "undefined" && "randomUUID" in crypto ? crypto.randomUUID() : `${Date.now()}-${Math.random()}`;
    keys.set(file, base);
  }
  return [base, ...request].join(":");
}

/** The server's message; for a bad recording, its line, column, found text and the lines around it. */
export async function uploadError(err: unknown, file?: File): Promise<HTMLElement> {
  if (!(err instanceof ApiError)) return errorBox(err, t("common.notStored"));
  const detail = err.recording;
  if (!detail) return errorBox(err, t("common.notStored"));
  const parts = recordingLines(detail);
  let lines: ReturnType<typeof excerpt> = [];
  // A file that is not text has no lines to show: its bytes would print as garbage.
  if (file && detail.line !== null && detail.code !== "not_text") {
    try {
      const head = new Uint8Array(await file.slice(0, EXCERPT_READ_BYTES).arrayBuffer());
      if (!(head[0] === 0x1f && head[1] === 0x8b)) lines = excerpt(new TextDecoder().decode(head), detail.line);
    } catch {
      lines = [];
    }
  }
  return h(
    "div",
    { class: "msg msg-error recording-error", role: "alert", "data-testid": "recording-error" },
    h("strong", null, `${t("upload.rejected")} `),
    detail.message,
    h(
      "ul",
      { class: "error-parts" },
      detail.line !== null ? h("li", null, h("span", { class: "k" }, t("upload.line")), h("span", { class: "v", "data-testid": "error-line" }, String(detail.line))) : null,
      detail.column !== null ? h("li", null, h("span", { class: "k" }, t("upload.column")), h("span", { class: "v mono" }, detail.column)) : null,
      detail.found !== null ? h("li", null, h("span", { class: "k" }, t("upload.found")), h("span", { class: "v mono" }, detail.found)) : null,
      h("li", null, h("span", { class: "k" }, t("upload.code")), h("span", { class: "v mono" }, detail.code)),
    ),
    lines.length
      ? h(
          "pre",
          { class: "excerpt", "aria-label": t("upload.excerpt", { line: detail.line ?? "" }) },
          lines.map((l) =>
            h(
              "span",
              { class: l.bad ? "excerpt-line bad" : "excerpt-line" },
              h("span", { class: "ln" }, String(l.n).padStart(5, " ")),
              l.bad ? " \u25b6 " : "   ",
              l.text,
              "\n",
            ),
          ),
        )
      : null,
    parts.length ? h("p", { class: "sr-only" }, parts.join(", ")) : null,
  );
}

// Saving a fetched file: the bearer header rules out a plain link, so it is a blob URL.

import type { ApiClient } from "./api/client";
import { t } from "./i18n";

export function saveBlob(blob: Blob, filename: string): void {
  const url = URL.createObjectURL(blob);
  const a = document.createElement("a");
  a.href = url;
  a.download = filename;
  a.rel = "external";
  a.style.display = "none";
  document.body.appendChild(a);
  a.click();
  a.remove();
  // Revoked later: the browser reads the blob after the click returns.
  setTimeout(() => URL.revokeObjectURL(url), 60_000);
}

/** Fetch `path` with the token and save it; returns the file name used. */
export async function downloadFile(
  api: ApiClient,
  path: string,
  fallbackName: string,
  signal?: AbortSignal,
): Promise<string> {
  const file = await api.download(path, { signal });
  const name = file.filename ?? fallbackName;
  saveBlob(file.blob, name);
  return name;
}

/** A button that downloads, shows that it is working and shows the server's message on failure. */
export function downloadButton(
  api: ApiClient,
  label: string,
  path: string,
  fallbackName: string,
  status: (msg: string | null, err?: unknown) => void,
): HTMLButtonElement {
  const b = document.createElement("button");
  b.type = "button";
  b.className = "btn";
  b.textContent = label;
  b.addEventListener("click", async () => {
    b.disabled = true;
    const text = b.textContent;
    b.textContent = `${label}\u2026`;
    b.setAttribute("aria-busy", "true");
    status(null);
    try {
      const name = await downloadFile(api, path, fallbackName);
      status(t("download.saved", { name }));
    } catch (err) {
      status(null, err);
    } finally {
      b.disabled = false;
      b.textContent = text;
      b.removeAttribute("aria-busy");
    }
  });
  return b;
}

// Polling a background job (GET /api/v1/jobs/{id}) until it is done or failed.

import type { Job } from "./api/types";

export interface PollOptions {
  signal?: AbortSignal;
  onUpdate?: (job: Job) => void;
  /** First delay between polls, ms; it grows by half up to maxIntervalMs. */
  intervalMs?: number;
  maxIntervalMs?: number;
  sleep?: (ms: number, signal?: AbortSignal) => Promise<void>;
}

export function sleep(ms: number, signal?: AbortSignal): Promise<void> {
  return new Promise((resolve, reject) => {
    if (signal?.aborted) return reject(new DOMException("aborted", "AbortError"));
    const t = setTimeout(() => {
      signal?.removeEventListener("abort", onAbort);
      resolve();
    }, ms);
    const onAbort = () => {
      clearTimeout(t);
      reject(new DOMException("aborted", "AbortError"));
    };
    signal?.addEventListener("abort", onAbort, { once: true });
  });
}

export function isFinished(job: Job): boolean {
  return job.status === "done" || job.status === "failed";
}

/** The job once it has finished (done or failed); rejects with AbortError when aborted. */
export async function pollJob(
  fetchJob: (id: number, signal?: AbortSignal) => Promise<Job>,
  jobId: number,
  opts: PollOptions = {},
): Promise<Job> {
  const wait = opts.sleep ?? sleep;
  let interval = opts.intervalMs ?? 700;
  const max = opts.maxIntervalMs ?? 3000;
  for (;;) {
    const job = await fetchJob(jobId, opts.signal);
    opts.onUpdate?.(job);
    if (isFinished(job)) return job;
    await wait(interval, opts.signal);
    interval = Math.min(max, Math.round(interval * 1.5));
  }
}

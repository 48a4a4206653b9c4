import { describe, expect, it } from "vitest";
import type { FrictionResult, GradingScheme, Job } from "../src/api/types";
import { frictionText } from "../src/friction";
import { setGradingScheme } from "../src/grades";
import { isFinished, pollJob } from "../src/jobs";
import grading from "./fixtures/grading.json";

// The grade words are the service's (GET /api/v1/grading).
setGradingScheme(grading as GradingScheme);

const base: FrictionResult = {
  status: "done",
  estimate_n: 19.2,
  uncertainty_n: 0.8,
  damper_scale: 0.27,
  phi_min_contribution_deg: 7.5,
  damper_only_phi_min_deg: 33.3,
  damper_only_grade: "acceptable",
  warning: null,
  message: null,
  job_id: null,
  warning_template: null,
  warning_params: null,
  message_template: null,
  message_params: null,
};

const job = (status: Job["status"], progress = 0, extra: Partial<Job> = {}): Job => ({
  id: 7,
  kind: "complete_analysis",
  status,
  progress,
  message: null,
  error: null,
  result: null,
  attempts: 1,
  created_at: "2026-12-12T10:00:00Z",
  started_at: null,
  finished_at: null,
  ...extra,
});

describe("frictionText", () => {
  it("gives the service's warning as one sentence", () => {
    const t = frictionText({
      ...base,
      warning:
        "Suspension friction (about 19 N) adds 7 deg to the phase angle: the shock absorber alone would still grade acceptable (33 deg)",
    });
    expect(t.state).toBe("warning");
    expect(t.sentence).toBe(
      "Suspension friction (about 19 N) adds 7 deg to the phase angle: the shock absorber alone would still grade acceptable (33 deg).",
    );
  });

  it("says plainly when friction does not matter", () => {
    const t = frictionText({ ...base, estimate_n: 3.2, damper_only_grade: "strong" });
    expect(t).toEqual({
      state: "ok",
      sentence: "Suspension friction (about 3\u00a0N) hardly changes the phase angle: the shock absorber alone also grades strong (good).",
    });
  });

  it("says it is being computed while the job runs, with its progress", () => {
    const pending = { ...base, status: "pending" as const, job_id: 7 };
    expect(frictionText(pending).sentence).toMatch(/^Suspension friction is being computed:/);
    expect(frictionText(pending, job("queued")).sentence).toMatch(/being computed \(queued\)/);
    expect(frictionText(pending, job("running", 0.42)).sentence).toMatch(/being computed \(42\u00a0%\)/);
    expect(frictionText(pending, job("failed", 1, { error: "worker died" }))).toEqual({
      state: "failed",
      sentence: "Friction separation failed: worker died.",
    });
  });

  it("explains failures and missing separation", () => {
    expect(frictionText({ ...base, status: "failed", message: "only 4 run-down cycles in 5-16 Hz: too few to fit friction" }).sentence).toBe(
      "Friction could not be separated: only 4 run-down cycles in 5-16 Hz: too few to fit friction.",
    );
    expect(frictionText(null).state).toBe("unavailable");
    expect(frictionText({ ...base, status: "unavailable" }).sentence).toMatch(/assign a vehicle model/);
  });
});

describe("pollJob", () => {
  it("polls until the job is done, reporting each state, with growing intervals", async () => {
    const states = [job("queued"), job("running", 0.3), job("running", 0.8), job("done", 1)];
    const seen: number[] = [];
    const waits: number[] = [];
    const done = await pollJob(async () => states.shift()!, 7, {
      onUpdate: (j) => seen.push(j.progress),
      intervalMs: 100,
      maxIntervalMs: 200,
      sleep: async (ms) => {
        waits.push(ms);
      },
    });
    expect(done.status).toBe("done");
    expect(seen).toEqual([0, 0.3, 0.8, 1]);
    expect(waits).toEqual([100, 150, 200]);
  });

  it("returns a failed job too", async () => {
    const j = await pollJob(async () => job("failed", 1, { error: "x" }), 7, { sleep: async () => {} });
    expect(isFinished(j)).toBe(true);
    expect(j.error).toBe("x");
  });

  it("stops when aborted", async () => {
    const ac = new AbortController();
    const p = pollJob(async () => job("running", 0.1), 7, { signal: ac.signal, intervalMs: 10_000 });
    setTimeout(() => ac.abort(), 5);
    await expect(p).rejects.toMatchObject({ name: "AbortError" });
  });
});

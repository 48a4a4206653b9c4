import { describe, expect, it } from "vitest";
import { ApiError, errorFromResponse, formatError, isAbort, networkError, recordingLines, validationLines } from "../src/api/errors";

describe("errorFromResponse", () => {
  it("reads the service's error shape", () => {
    const e = errorFromResponse(409, { error: { code: "duplicate_vin", message: "a vehicle with VIN X exists" } });
    expect(e).toBeInstanceOf(ApiError);
    expect(e.status).toBe(409);
    expect(e.code).toBe("duplicate_vin");
    expect(formatError(e)).toBe("A vehicle with VIN X exists.");
  });

  it("gives a bad recording's line, column and found text", () => {
    const body = {
      error: {
        code: "invalid_recording",
        message: "line 22, column plate_force_N: 'abc033.9938' is not a decimal number",
        detail: {
          code: "non_numeric",
          message: "line 22, column plate_force_N: 'abc033.9938' is not a decimal number",
          line: 22,
          column: "plate_force_N",
          found: "abc033.9938",
        },
      },
    };
    const e = errorFromResponse(422, body);
    expect(e.recording).toEqual({
      code: "non_numeric",
      message: body.error.detail.message,
      line: 22,
      column: "plate_force_N",
      found: "abc033.9938",
    });
    expect(recordingLines(e.recording!)).toEqual(["Line 22", "column plate_force_N", "found \u201cabc033.9938\u201d"]);
  });

  it("keeps a missing column as null", () => {
    const e = errorFromResponse(422, {
      error: { code: "invalid_recording", message: "m", detail: { code: "bad_format_line", message: "m", line: 1, column: null, found: "hello" } },
    });
    expect(e.recording?.column).toBeNull();
    expect(recordingLines(e.recording!)).toEqual(["Line 1", "found \u201chello\u201d"]);
  });

  it("lists the request's field problems without the body prefix", () => {
    const e = errorFromResponse(422, {
      error: {
        code: "validation_error",
        message: "body.vin: String should match pattern",
        details: [
          { loc: ["body", "vin"], message: "String should match pattern", type: "string_pattern_mismatch" },
          { loc: ["query", "limit"], message: "must be at most 200", type: "less_than_equal" },
        ],
      },
    });
    expect(e.recording).toBeNull();
    expect(validationLines(e)).toEqual(["vin: String should match pattern", "limit: must be at most 200"]);
  });

  it("falls back to the status for bodies that are not the service's", () => {
    expect(errorFromResponse(502, null, "Bad Gateway").message).toBe("HTTP 502: the server cannot be reached (bad gateway)");
    expect(errorFromResponse(418, "<html>", "I'm a teapot").message).toBe("HTTP 418: i'm a teapot");
    expect(errorFromResponse(404, { detail: "Not Found" }).message).toBe("Not Found");
    expect(errorFromResponse(500, { error: { code: "internal_error", message: "" } }).message).toBe(
      "HTTP 500: the server failed",
    );
  });
});

describe("formatError", () => {
  it("makes one sentence of any error", () => {
    expect(formatError(new Error("boom"))).toBe("Boom.");
    expect(formatError("wrong email or password")).toBe("Wrong email or password.");
    expect(formatError(new ApiError(401, "invalid_credentials", "wrong email or password"))).toBe("Wrong email or password.");
    expect(formatError(new ApiError(400, "x", "Done already!"))).toBe("Done already!");
  });

  it("explains a network failure", () => {
    const e = networkError(new TypeError("Failed to fetch"));
    expect(e.status).toBe(0);
    expect(e.code).toBe("network_error");
    expect(formatError(e)).toBe("The server cannot be reached: check the network connection (Failed to fetch).");
  });

  it("recognises aborts", () => {
    expect(isAbort(new DOMException("aborted", "AbortError"))).toBe(true);
    expect(isAbort(new Error("x"))).toBe(false);
  });
});

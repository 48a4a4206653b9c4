import { describe, expect, it } from "vitest";
import { excerpt, sniffRecording, wheelFromName } from "../src/recording";

const CSV = `# format: stand-recording/1
# wheel: rl
# plate_mass_kg: 14.5
# vehicle_vin: w0l0xcf0812345678
time_s,plate_displacement_m,plate_force_N
0.000,0.0,2055.1
`;

describe("sniffRecording", () => {
  it("reads wheel and VIN from CSV metadata", () => {
    expect(sniffRecording(CSV)).toEqual({ format: "csv", wheel: "RL", vin: "W0L0XCF0812345678" });
  });

  it("reads them from JSON meta", () => {
    const json = JSON.stringify({ format: "stand-recording/1", meta: { wheel: "FR", vehicle_vin: "W0L0XCF0812345678" }, t: [] });
    expect(sniffRecording(json)).toEqual({ format: "json", wheel: "FR", vin: "W0L0XCF0812345678" });
  });

  it("recognises gzip and unknown content", () => {
    expect(sniffRecording(new Uint8Array([0x1f, 0x8b, 8, 0]))).toEqual({ format: "gzip", wheel: null, vin: null });
    expect(sniffRecording("hello\nworld")).toEqual({ format: "unknown", wheel: null, vin: null });
    expect(sniffRecording(new TextEncoder().encode(CSV)).wheel).toBe("RL");
  });

  it("ignores a wheel that is not one", () => {
    expect(sniffRecording("# format: stand-recording/1\n# wheel: XX\n").wheel).toBeNull();
  });
});

describe("wheelFromName", () => {
  it("finds a wheel token in a file name", () => {
    expect(wheelFromName("rl.csv")).toBe("RL");
    expect(wheelFromName("test_FR_2.json")).toBe("FR");
    expect(wheelFromName("2026-12-12-fl.csv.gz")).toBe("FL");
    expect(wheelFromName("world.csv")).toBeNull();
    expect(wheelFromName("carl.csv")).toBeNull();
  });
});

describe("excerpt", () => {
  const text = ["a", "b", "c", "d", "e", "f"].join("\n");
  it("gives the lines around the bad one, flagged", () => {
    expect(excerpt(text, 3)).toEqual([
      { n: 1, text: "a", bad: false },
      { n: 2, text: "b", bad: false },
      { n: 3, text: "c", bad: true },
      { n: 4, text: "d", bad: false },
      { n: 5, text: "e", bad: false },
    ]);
    expect(excerpt(text, 1, 1).map((l) => l.n)).toEqual([1, 2]);
    expect(excerpt(text, 6, 1).map((l) => l.n)).toEqual([5, 6]);
  });

  it("is empty for a line outside the text", () => {
    expect(excerpt(text, 0)).toEqual([]);
    expect(excerpt(text, 99)).toEqual([]);
  });

  it("shortens long lines", () => {
    expect(excerpt("x".repeat(500), 1, 0, 10)[0]!.text).toBe("xxxxxxxxxx\u2026");
  });
});

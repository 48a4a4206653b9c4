import { describe, expect, it } from "vitest";
import { deg, hz, pct, shortDateTime, vinProblem, wheelName } from "../src/format";
import type { GradingScheme } from "../src/api/types";
import {
  GRADES,
  GRADE_LOOK,
  bandLabel,
  gradeBands,
  gradeBounds,
  gradeOf,
  gradeWords,
  gradingScheme,
  isGrade,
  setGradingScheme,
  worstGrade,
} from "../src/grades";
// The answer of GET /api/v1/grading (tests/service/test_grading.py keeps it equal).
import grading from "./fixtures/grading.json";

describe("before the scheme is loaded", () => {
  it("refuses to grade instead of guessing", () => {
    expect(() => gradingScheme()).toThrow(/not loaded/);
  });
});

describe("gradeOf", () => {
  it("loads the service's scheme", () => {
    setGradingScheme(grading as GradingScheme);
    expect(gradeBounds()).toEqual([30, 60, 90]);
  });

  it("follows the 30/60/90 degree scheme (domain.md section 6), a boundary belonging to the higher grade", () => {
    expect(gradeOf(0)).toBe("fail");
    expect(gradeOf(29.999)).toBe("fail");
    expect(gradeOf(30)).toBe("acceptable");
    expect(gradeOf(59.9)).toBe("acceptable");
    expect(gradeOf(60)).toBe("strong");
    expect(gradeOf(89.99)).toBe("strong");
    expect(gradeOf(90)).toBe("very_good");
    expect(gradeOf(140)).toBe("very_good");
    expect(gradeOf(-5)).toBe("fail");
  });

  it("agrees with the bands", () => {
    for (let phi = -10; phi < 130; phi += 0.5) {
      const band = gradeBands().find((b) => phi >= b.from && phi < b.to)!;
      expect(band.grade).toBe(gradeOf(phi));
    }
  });
});

describe("grade looks", () => {
  it("tells every grade apart by more than its colour: icon shape, symbol and words", () => {
    const icons = new Set(GRADES.map((g) => GRADE_LOOK[g].icon));
    const symbols = new Set(GRADES.map((g) => GRADE_LOOK[g].symbol));
    const words = new Set(GRADES.map((g) => gradeWords(g)));
    expect(icons.size).toBe(4);
    expect(symbols.size).toBe(4);
    expect(words.size).toBe(4);
  });

  it("uses the service's grade words", () => {
    expect(gradeWords("fail")).toBe("Fail: damping insufficient");
    expect(gradeWords("strong")).toBe("Strong (good)");
  });

  it("labels the chart bands with symbol, name and range", () => {
    const bands = gradeBands();
    expect(bandLabel(bands[0]!)).toBe("\u2716 Fail < 30\u00b0");
    expect(bandLabel(bands[1]!)).toBe("! Acceptable 30\u201360\u00b0");
    expect(bandLabel(bands[3]!)).toBe("\u2605 Very good \u2265 90\u00b0");
  });
});

describe("worstGrade and helpers", () => {
  it("takes the worst wheel, ignoring missing ones", () => {
    expect(worstGrade(["strong", "acceptable", null, "very_good"])).toBe("acceptable");
    expect(worstGrade(["very_good", "fail"])).toBe("fail");
    expect(worstGrade([undefined, null])).toBeNull();
    expect(worstGrade([])).toBeNull();
  });

  it("recognises grades", () => {
    expect(isGrade("very_good")).toBe(true);
    expect(isGrade("good")).toBe(false);
    expect(isGrade(undefined)).toBe(false);
  });
});


describe("format", () => {
  it("prints numbers with their units, a dash for none", () => {
    expect(deg(40.779)).toBe("40.8\u00b0");
    expect(hz(8.763)).toBe("8.76\u00a0Hz");
    expect(pct(26.9)).toBe("27\u00a0%");
    expect(deg(null)).toBe("\u2013");
    expect(hz(Number.NaN)).toBe("\u2013");
  });

  it("checks VINs as the service does (17 characters, no I, O or Q)", () => {
    expect(vinProblem("W0L0XCF0812345678")).toBeNull();
    expect(vinProblem("w0l0xcf0812345678")).toBeNull();
    expect(vinProblem("WOL0XCF0812345678")).toBe("A VIN never contains I, O or Q");
    expect(vinProblem("W0L0XCF08")).toBe("A VIN has 17 characters (this one has 9)");
    expect(vinProblem("W0L0XCF08-2345678")).toBe("A VIN has only letters and digits");
    expect(vinProblem(" ")).toBe("Enter the VIN");
  });

  it("names wheels and prints compact dates", () => {
    expect(wheelName("RL")).toBe("Rear left");
    expect(wheelName(null)).toBe("Wheel");
    expect(shortDateTime("2026-12-12T15:11:52")).toBe("2026-12-12 15:11");
    expect(shortDateTime(null)).toBe("\u2013");
  });
});

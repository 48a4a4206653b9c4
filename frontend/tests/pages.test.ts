// @vitest-environment happy-dom
import { describe, expect, it } from "vitest";
import { relativeRows } from "../src/pages/session";
import { simulationRequest, switchableEffects, type SimForm } from "../src/pages/simulate";
import { vehicleChanges } from "../src/pages/vehicle";

describe("vehicleChanges", () => {
  const before = { registration: "SL-AG 42", make: "Opel", model: null, year: 2004, vehicle_model_name: null };
  it("sends only what changed; an emptied field is null", () => {
    expect(
      vehicleChanges(before, { registration: "sl-ag 42", make: "", model: "Agila", year: "2004", vehicle_model_name: "opel-agila-rear" }),
    ).toEqual({ make: null, model: "Agila", vehicle_model_name: "opel-agila-rear" });
    expect(
      vehicleChanges(before, { registration: "SL-AG 42", make: "Opel", model: "", year: "2005", vehicle_model_name: "" }),
    ).toEqual({ year: 2005 });
  });
});

describe("simulationRequest", () => {
  const form: SimForm = {
    vehicle_model: "opel-agila-rear",
    model: "nonlinear",
    damper: "setting",
    setting_scale: "0.27",
    damper_scale: "1",
    theta1: "0.2",
    effectsOn: ["wheel_hop", "damper_power_law", "progressive_spring", "tyre_nonlinearity", "plate_inertia"],
    friction_n: "40",
    noise: true,
    seed: "",
    wheel: "RL",
  };

  it("sends a table setting as its damper scale and switched-off effects as `without`", () => {
    expect(simulationRequest(form, 12)).toEqual({
      vehicle_model: "opel-agila-rear",
      model: "nonlinear",
      without: ["sliding_friction"],
      noise: true,
      seed: 12,
      wheel: "RL",
      damper_scale: 0.27,
    });
  });

  it("sends theta1 or a scale as chosen, and friction only with sliding friction on", () => {
    const all = { ...form, effectsOn: [...switchableEffects("nonlinear")], damper: "theta1" as const };
    expect(simulationRequest(all, 1)).toMatchObject({ theta1: 0.2, friction_n: 40, without: [] });
    expect(simulationRequest(all, 1).damper_scale).toBeUndefined();
    expect(simulationRequest({ ...form, damper: "scale" }, 1).damper_scale).toBe(1);
  });

  it("lets the linear model switch only plate inertia", () => {
    expect(switchableEffects("linear")).toEqual(["plate_inertia"]);
    const lin = simulationRequest({ ...form, model: "linear", effectsOn: [] }, 3);
    expect(lin.without).toEqual(["plate_inertia"]);
    expect(lin.friction_n).toBeUndefined();
  });
});

describe("session helpers", () => {
  it("judges each axle criterion against its limit", () => {
    const rows = relativeRows({
      phi_min_pct: 31,
      rfa_max_pct: 5,
      rigidity_pct: 35,
      phi_min_limit_pct: 30,
      rfa_max_limit_pct: 30,
      rigidity_limit_pct: 35,
      source: "EGEA",
      passed: false,
    });
    expect(rows.map((r) => r.ok)).toEqual([false, true, true]);
  });
});

import { describe, expect, it } from "vitest";
import { ApiClient } from "../src/api/client";
import type { Workshop } from "../src/api/types";
import { AuthGate, TokenStore } from "../src/auth";
import { dateTime, setTimeZone } from "../src/format";
import { currentWorkshop, loadWorkshop, rigLink, workshopChanges } from "../src/workshop";
import { MemoryStore, fakeFetch, jsonResponse } from "./helpers";

const workshop: Workshop = {
  id: 1,
  name: "Browser tests",
  display_name: null,
  address: "ul. D\u0142uga 1",
  time_zone: "Asia/Tokyo",
  language: "en",
  has_logo: false,
  editable: true,
  live_rig: { host: "127.0.0.1", port: 8090 },
};

describe("the workshop", () => {
  it("is read once per sign-in, and its time zone is the one every date is printed in", async () => {
    const tokens = new TokenStore(new MemoryStore());
    const f = fakeFetch(() => jsonResponse(200, workshop));
    const api = new ApiClient({ tokens, gate: new AuthGate(() => {}), fetch: f.fn });
    expect(currentWorkshop("t1")).toBeNull();
    await loadWorkshop(api, "t1");
    await loadWorkshop(api, "t1");
    expect(f.calls.map((c) => c.url)).toEqual(["/api/v1/workshop"]);
    expect(currentWorkshop("t1")?.editable).toBe(true);
    expect(currentWorkshop("another token")).toBeNull();
    expect(dateTime("2026-12-12T15:11:52+00:00", "en-GB")).toBe("13 Dec 2026, 00:11");
    await loadWorkshop(api, "t2"); // signed in again: read again
    expect(f.calls).toHaveLength(2);
    setTimeZone(undefined);
  });

  it("sends only the settings that changed, an emptied name or address as null", () => {
    const form = { display_name: "Serwis", address: "ul. D\u0142uga 1  \n", time_zone: " Asia/Tokyo" };
    expect(workshopChanges(workshop, form)).toEqual({ display_name: "Serwis" });
    expect(workshopChanges({ ...workshop, display_name: "Serwis" }, { ...form, display_name: " ", address: "" })).toEqual({
      display_name: null,
      address: null,
    });
    // An empty time zone is sent as it is: the service refuses it with its own message.
    expect(workshopChanges(workshop, { ...form, display_name: "", time_zone: "" })).toEqual({ time_zone: "" });
  });
});

describe("the live rig's link", () => {
  it("opens a rig listening on every address at the host the dashboard came from", () => {
    expect(rigLink({ host: "0.0.0.0", port: 8090 }, { hostname: "shop-pc.local" })).toEqual({
      url: "http://shop-pc.local:8090",
      reason: null,
    });
    expect(rigLink({ host: "::", port: 9000 }, { hostname: "[fd00::5]" }).url).toBe("http://[fd00::5]:9000");
  });

  it("opens a loopback rig from the server's own browser only, and says why not elsewhere", () => {
    expect(rigLink({ host: "127.0.0.1", port: 8090 }, { hostname: "localhost" }).url).toBe("http://127.0.0.1:8090");
    const remote = rigLink({ host: "127.0.0.1", port: 8090 }, { hostname: "192.168.1.20" });
    expect(remote.url).toBeNull();
    expect(remote.reason).toMatch(/loopback address only \(127\.0\.0\.1:8090\)/);
  });

  it("opens a rig on a named address there", () => {
    expect(rigLink({ host: "192.168.1.5", port: 8090 }, { hostname: "192.168.1.20" }).url).toBe("http://192.168.1.5:8090");
  });
});

// Entry point: the pages and their paths (history routing; the service serves index.html for them).

import "./styles.css";
import { App, type PageDef } from "./app";
import { h } from "./dom";
import { renderAccount } from "./pages/account";
import { renderCalibration } from "./pages/calibration";
import { renderDiscrepancy } from "./pages/discrepancy";
import { renderSession } from "./pages/session";
import { renderSignIn } from "./pages/signin";
import { renderSimulate } from "./pages/simulate";
import { renderUpload } from "./pages/upload";
import { renderVehicle } from "./pages/vehicle";
import { renderVehicles } from "./pages/vehicles";
import { renderWorkshop } from "./pages/workshop";
import { t } from "./i18n";

const pages: PageDef[] = [
  { name: "signin", pattern: "/signin", public: true, render: renderSignIn },
  { name: "vehicles", pattern: "/vehicles", nav: "vehicles", render: renderVehicles },
  { name: "vehicle", pattern: "/vehicles/:id", nav: "vehicles", render: renderVehicle },
  { name: "discrepancy", pattern: "/vehicles/:id/discrepancy", nav: "vehicles", render: renderDiscrepancy },
  { name: "session", pattern: "/sessions/:id", nav: "vehicles", render: renderSession },
  { name: "upload", pattern: "/upload", nav: "upload", render: renderUpload },
  { name: "simulate", pattern: "/simulate", nav: "simulate", render: renderSimulate },
  { name: "calibration", pattern: "/calibration", nav: "calibration", render: renderCalibration },
  { name: "workshop", pattern: "/workshop", nav: "workshop", render: renderWorkshop },
  { name: "account", pattern: "/account", render: renderAccount },
  {
    name: "not-found",
    pattern: "/404",
    public: true,
    render: (ctx) => {
      ctx.setTitle(t("app.notFound"));
      const [before, after] = t("notFound.noPage").split("{path}");
      ctx.root.append(
        h("h1", { tabindex: "-1" }, t("notFound.title")),
        h("p", null, before, h("code", null, window.location.pathname), after),
        h("p", null, h("a", { href: "/vehicles" }, t("notFound.goVehicles"))),
      );
    },
  },
];

const root = document.getElementById("app");
if (root) new App(root, pages).start();

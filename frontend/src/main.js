import "./style.css";
import { api, el } from "./api.js";
import { livePage } from "./pages/live.js";
import { schedulePage } from "./pages/schedule.js";
import { trialsPage } from "./pages/trials.js";
import { modelsPage } from "./pages/models.js";
import { plansPage } from "./pages/plans.js";
import { resultsPage } from "./pages/results.js";

const PAGES = {
  live: ["Live", livePage],
  schedule: ["Schedule", schedulePage],
  trials: ["Trials", trialsPage],
  models: ["Models", modelsPage],
  plans: ["Plans", plansPage],
  results: ["Results", resultsPage],
};

let cleanup = null;

function route() {
  const [name, ...rest] = (location.hash.slice(1) || "live").split("/");
  const [, render] = PAGES[name] || PAGES.live;
  for (const link of document.querySelectorAll("nav a[data-page]")) {
    link.classList.toggle("active", link.dataset.page === name);
  }
  if (cleanup) cleanup();
  const page = document.getElementById("page");
  page.replaceChildren();
  const result = render(page, rest); // a page may return its cleanup; async pages return a promise
  cleanup = typeof result === "function" ? result : null;
}

function navigation() {
  const nav = document.getElementById("nav");
  nav.append(el("span", { class: "brand" }, "BurrowLab"));
  for (const [name, [label]] of Object.entries(PAGES)) {
    nav.append(el("a", { href: `#${name}`, "data-page": name, testid: `nav-${name}` }, label));
  }
  const health = el("span", { class: "hint", style: "margin-left:auto;color:#aab" });
  const estopState = el("span", { class: "hint", style: "color:#fcc", testid: "estop-state" });
  const estop = el("button", { testid: "estop", class: "estop", onclick: () => robotCall("estop") }, "E-STOP");
  const clear = el("button", { testid: "estop-clear", onclick: () => robotCall("estop/clear") }, "clear e-stop");
  async function robotCall(verb) {
    const robot = await api(`/api/robot/${verb}`, { method: "POST" });
    estopState.textContent = robot.estop ? "e-stop latched" : "";
  }
  nav.append(health, estopState, estop, clear);
  api("/api/robot").then((robot) => (estopState.textContent = robot.estop ? "e-stop latched" : ""));
  api("/api/health")
    .then((h) => (health.textContent = `robot: ${h.robot} · v${h.version}`))
    .catch(() => (health.textContent = "API unreachable"));
}

navigation();
window.addEventListener("hashchange", route);
route();

import "./style.css";
import { ApiError, api, el, getToken, onUnauthorized, setToken } from "./api.js";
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
  if (result instanceof Promise) {
    result.catch((error) => {
      const why = error.status === 401 ? "Sign in with a token to see this page." : error.message;
      page.append(el("p", { class: "error", testid: "page-error" }, why));
    });
  }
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
  nav.append(health, estopState, estop, clear, account());
  api("/api/robot")
    .then((robot) => (estopState.textContent = robot.estop ? "e-stop latched" : ""))
    .catch(() => {});
  api("/api/health")
    .then((h) => (health.textContent = `robot: ${h.robot} · v${h.version}`))
    .catch(() => (health.textContent = "API unreachable"));
}

// Who is signed in, or a box to paste a token into when the server asks for one (a 401 anywhere opens it).
function account() {
  const box = el("span", { class: "account" });
  const input = el("input", { type: "password", placeholder: "token (burrowlab token create)", testid: "login-token", autocomplete: "off" });
  const message = el("span", { class: "error", testid: "login-error" });
  const form = el("form", { testid: "login", class: "login", novalidate: true, onsubmit: signIn }, input, el("button", { type: "submit" }, "sign in"), message);
  const who = el("span", { class: "hint", style: "color:#cde", testid: "whoami" });
  const signOut = el("button", { testid: "logout", onclick: () => { setToken(null); location.reload(); } }, "sign out");

  async function signIn(event) {
    event.preventDefault();
    setToken(input.value.trim());
    try {
      await showWho();
      route();
    } catch (error) {
      setToken(null);
      message.textContent = error.message;
    }
  }
  async function showWho() {
    const me = await api("/api/auth/whoami");
    if (!me.auth_enabled) return box.replaceChildren();
    who.textContent = `${me.name} (${me.scope})`;
    box.replaceChildren(who, signOut);
  }
  onUnauthorized((detail) => {
    if (!getToken() || !box.contains(form)) {
      message.textContent = detail || "";
      box.replaceChildren(form);
    }
  });
  showWho().catch(() => {});
  return box;
}

// An API call that failed and that no page handled: a 401 has opened the sign-in box already; anything else is
// shown on the page rather than lost in the console.
window.addEventListener("unhandledrejection", (event) => {
  if (!(event.reason instanceof ApiError)) return;
  event.preventDefault();
  if (event.reason.status !== 401) document.getElementById("page").prepend(el("p", { class: "error" }, event.reason.message));
});

navigation();
window.addEventListener("hashchange", route);
route();

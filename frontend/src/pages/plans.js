import { api, el, fmt, withToken } from "../api.js";
import { lineChart } from "../charts.js";

// Request a plan, watch it being made, see its angles and predicted height, execute it and compare.
export function plansPage(root, [planId]) {
  if (planId) return planDetail(root, Number(planId));
  const target = el("input", { type: "number", value: 15, step: 0.5, name: "target_height_cm", style: "width:5rem" });
  const steps = el("input", { type: "number", value: 130, name: "steps", style: "width:5rem" });
  const error = el("span", { class: "error" });
  const bar = el("progress", { testid: "job-progress", max: 1, value: 0 });
  const list = el("tbody");

  async function load() {
    const plans = await api("/api/plans");
    list.replaceChildren(...plans.map((p) => el("tr", {},
      el("td", {}, el("a", { href: `#plans/${p.id}` }, p.id)), el("td", {}, p.status), el("td", {}, p.target_height_cm),
      el("td", {}, p.steps), el("td", {}, p.model_id), el("td", {}, fmt(p.seconds, 2)))));
  }

  async function request(event) {
    event.preventDefault();
    error.textContent = "";
    try {
      const accepted = await api("/api/plans", { method: "POST", body: { target_height_cm: Number(target.value), steps: Number(steps.value) } });
      const source = new EventSource(withToken(`/api/jobs/${accepted.job_id}/events`));
      source.addEventListener("progress", (e) => (bar.value = JSON.parse(e.data).progress));
      source.addEventListener("final", () => { source.close(); load(); });
      load();
    } catch (failure) {
      error.textContent = Object.values(failure.fieldErrors())[0] || failure.message;
    }
  }

  root.append(
    el("h2", {}, "Plans"),
    el("form", { class: "panel", onsubmit: request }, "Target H ", target, " cm, steps ", steps, " ", el("button", { type: "submit" }, "Plan"), " ", bar, " ", error),
    el("table", {}, el("thead", {}, el("tr", {}, ["id", "status", "target (cm)", "steps", "model", "seconds"].map((h) => el("th", {}, h)))), list),
  );
  load();
}

async function planDetail(root, id) {
  const plan = await api(`/api/plans/${id}`);
  const anglesBox = el("div");
  const heightBox = el("div");
  const execute = el("button", { onclick: async () => { await api(`/api/plans/${id}/execute`, { method: "POST", body: { count: 1 } }); location.reload(); } }, "Execute on the robot");
  root.append(
    el("h2", {}, `Plan ${id}`),
    el("p", {}, `${plan.status}, target ${plan.target_height_cm} cm, ${plan.steps} steps, model ${plan.model_id}, ${fmt(plan.seconds, 2)} s `,
      el("a", { href: withToken(`/api/plans/${id}.csv`), download: `plan-${id}.csv` }, "CSV"), " ", plan.status === "ready" ? execute : ""),
    el("div", { class: "row" }, el("div", { class: "panel" }, anglesBox), el("div", { class: "panel" }, heightBox)),
    el("table", {}, el("thead", {}, el("tr", {}, ["trial", "status", "final measured", "final predicted", "error", "RMSE"].map((h) => el("th", {}, h)))),
      el("tbody", {}, plan.executions.map((e) => el("tr", {}, el("td", {}, el("a", { href: `#trials/${e.trial_id}` }, e.trial_id)), el("td", {}, e.status),
        el("td", {}, fmt(e.final_measured_cm)), el("td", {}, fmt(e.final_predicted_cm)), el("td", {}, fmt(e.final_error_cm)), el("td", {}, fmt(e.rmse_cm)))))),
  );
  if (!plan.positions_deg) return;
  const x = plan.positions_deg.map((_, k) => k);
  const names = ["yaw_0", "yaw_1", "yaw_2", "yaw_3", "yaw_4", "pitch_0", "pitch_1", "pitch_2", "pitch_3", "pitch_4"];
  lineChart(anglesBox, { title: "Planned angles", xLabel: "step", yLabel: "degrees", series: names.map((label) => ({ label })), width: 520, height: 300 })
    .setData([x, ...names.map((_, m) => plan.positions_deg.map((row) => row[m]))]);
  const series = [{ label: "predicted" }, ...plan.executions.map((e) => ({ label: `trial ${e.trial_id}` }))];
  lineChart(heightBox, { title: "Middle height", xLabel: "step", yLabel: "H (cm)", series, width: 520, height: 300 })
    .setData([x, plan.predicted_height_cm, ...plan.executions.map((e) => x.map((k) => e.measured_height_cm[k] ?? null))]);
}

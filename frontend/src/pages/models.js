import { api, el, fmt, withToken } from "../api.js";
import { lineChart } from "../charts.js";

// Train the height model with a live loss curve (SSE), and browse the registry.
export function modelsPage(root) {
  const epochs = el("input", { type: "number", value: 200, name: "epochs", style: "width:6rem" });
  const error = el("span", { class: "error" });
  const bar = el("progress", { testid: "job-progress", max: 1, value: 0 });
  const step = el("span", { class: "hint" });
  const chartBox = el("div");
  const list = el("tbody");
  let source = null;
  const chart = lineChart(chartBox, { title: "Loss", xLabel: "epoch", yLabel: "normalised MSE", series: [{ label: "train" }, { label: "validation" }], width: 560, height: 240 });

  function follow(jobId) {
    const curve = [[], [], []];
    if (source) source.close();
    source = new EventSource(withToken(`/api/jobs/${jobId}/events`));
    source.addEventListener("progress", (event) => {
      const e = JSON.parse(event.data);
      bar.value = e.progress;
      step.textContent = `job ${jobId}: ${e.step || e.status}`;
      if (e.metrics.epoch !== undefined) {
        curve[0].push(e.metrics.epoch);
        curve[1].push(e.metrics.train_loss);
        curve[2].push(e.metrics.val_loss);
        chart.setData(curve);
      }
    });
    source.addEventListener("final", (event) => {
      const job = JSON.parse(event.data);
      step.textContent = `job ${jobId} ${job.status}${job.error ? ": " + job.error : ""}`;
      source.close();
      load();
    });
  }

  async function load() {
    const models = await api("/api/models");
    list.replaceChildren(...models.map((m) => el("tr", {},
      el("td", {}, m.id), el("td", {}, m.status), el("td", {}, m.n_trials), el("td", {}, fmt(m.validation_rmse_cm, 2)),
      el("td", {}, fmt(m.height_sd_cm, 2)), el("td", {}, m.aliases.join(", ")),
      el("td", {}, m.status === "ready" ? el("button", { onclick: async () => { await api(`/api/models/${m.id}/alias`, { method: "POST", body: { alias: "champion" } }); load(); } }, "make champion") : ""))));
  }

  async function train(event) {
    event.preventDefault();
    error.textContent = "";
    try {
      const accepted = await api("/api/models", { method: "POST", body: { epochs: Number(epochs.value) } });
      follow(accepted.job_id);
      load();
    } catch (failure) {
      error.textContent = Object.values(failure.fieldErrors())[0] || failure.message;
    }
  }

  root.append(
    el("h2", {}, "Models"),
    el("form", { class: "panel", onsubmit: train }, "Train on every finished trial for ", epochs, " epochs ", el("button", { type: "submit" }, "Train"), error,
      el("div", {}, bar, " ", step), chartBox),
    el("table", {}, el("thead", {}, el("tr", {}, ["id", "status", "trials", "val RMSE (cm)", "height sd (cm)", "aliases", ""].map((h) => el("th", {}, h)))), list),
  );
  load();
  return () => source && source.close();
}

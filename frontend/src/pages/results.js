import { api, el } from "../api.js";
import { COLOURS, lineChart } from "../charts.js";

// The paper's figure from the stored data: middle height against motor actions, mean ± 1 sd per strategy.
export async function resultsPage(root) {
  const box = el("div", { testid: "results-chart" });
  const note = el("p", { class: "hint" });
  root.append(el("h2", {}, "Results"), el("div", { class: "panel" }, box, note));
  const { bands } = await api("/api/results");
  if (!bands.length) note.textContent = "No finished trials yet: schedule some on the Schedule page.";
  const length = Math.max(0, ...bands.map((b) => b.actions.length));
  const x = Array.from({ length }, (_, i) => i);
  const series = [];
  const data = [x];
  bands.forEach((band, i) => {
    const colour = COLOURS[i % COLOURS.length];
    const pad = (values) => x.map((k) => (k < values.length ? values[k] : null));
    series.push({ label: `${band.strategy} (n=${band.n_trials})`, colour });
    data.push(pad(band.mean_cm));
    series.push({ label: `${band.strategy} −1 sd`, colour: colour + "66", dash: [3, 3] });
    data.push(pad(band.mean_cm.map((m, k) => m - band.sd_cm[k])));
    series.push({ label: `${band.strategy} +1 sd`, colour: colour + "66", dash: [3, 3] });
    data.push(pad(band.mean_cm.map((m, k) => m + band.sd_cm[k])));
  });
  const chart = lineChart(box, { title: "Middle-sensor height against motor actions", xLabel: "motor actions", yLabel: "H (cm)", series, width: 860, height: 380 });
  chart.setData(data);
}

import { api, el, fmt, withToken } from "../api.js";
import { lineChart } from "../charts.js";

const PAGE = 25;

// A paged, filterable table of trials; a trial's detail with its curves and CSV.
export function trialsPage(root, [trialId]) {
  if (trialId) return trialDetail(root, Number(trialId));
  const batch = el("input", { type: "number", placeholder: "batch id", style: "width:7rem", name: "batch_id" });
  const strategy = el("select", { name: "strategy" }, ["", "random", "sinusoid", "epsilon_greedy", "plan"].map((s) => el("option", { value: s }, s || "any strategy")));
  const status = el("select", { name: "status" }, ["", "queued", "running", "succeeded", "aborted", "failed"].map((s) => el("option", { value: s }, s || "any status")));
  const body = el("tbody");
  const pager = el("span", { class: "hint" });
  const download = el("a", { testid: "csv-download", download: "samples.csv" }, "Download these trials' samples (CSV)");
  let offset = 0;

  function filters() {
    const query = new URLSearchParams();
    if (batch.value) query.set("batch_id", batch.value);
    if (strategy.value) query.set("strategy", strategy.value);
    if (status.value) query.set("status", status.value);
    return query;
  }

  async function load() {
    const query = filters();
    download.href = withToken(`/api/datasets/samples.csv?${query}`);
    query.set("limit", PAGE);
    query.set("offset", offset);
    const page = await api(`/api/trials?${query}`);
    body.replaceChildren(
      ...page.items.map((t) =>
        el("tr", { "data-trial": t.id },
          el("td", {}, el("a", { href: `#trials/${t.id}` }, t.id)), el("td", {}, t.batch_id), el("td", {}, t.strategy),
          el("td", {}, t.seed), el("td", {}, t.status), el("td", {}, t.n_samples),
          el("td", {}, fmt(t.final_height_cm)), el("td", {}, fmt(t.min_height_cm)),
          el("td", {}, el("a", { href: withToken(`/api/trials/${t.id}/samples.csv`), download: `trial-${t.id}.csv` }, "CSV")))),
    );
    pager.textContent = `${page.total ? offset + 1 : 0}–${Math.min(offset + PAGE, page.total)} of ${page.total}`;
  }
  for (const input of [batch, strategy, status]) input.addEventListener("change", () => ((offset = 0), load()));
  root.append(
    el("h2", {}, "Trials"),
    el("div", { class: "panel" }, batch, " ", strategy, " ", status, " ", download, " · ", el("a", { href: withToken("/api/batches.csv"), download: "batches.csv", testid: "batches-csv" }, "batches with names and notes (CSV)")),
    el("table", { testid: "trials-table" },
      el("thead", {}, el("tr", {}, ["id", "batch", "strategy", "seed", "status", "samples", "final H", "min H", ""].map((h) => el("th", {}, h)))),
      body),
    el("p", {}, el("button", { onclick: () => ((offset = Math.max(0, offset - PAGE)), load()) }, "‹ previous"),
      el("button", { onclick: () => ((offset += PAGE), load()) }, "next ›"), pager),
  );
  load();
  const timer = setInterval(load, 3000);
  return () => clearInterval(timer);
}

async function trialDetail(root, id) {
  const trial = await api(`/api/trials/${id}`);
  const { samples } = await api(`/api/trials/${id}/samples`);
  const box = el("div");
  root.append(
    el("h2", {}, `Trial ${id}`),
    el("p", {}, `${trial.strategy}, seed ${trial.seed}, ${trial.status} (${trial.exit_reason || "…"}), ${trial.n_samples} samples, final middle H ${fmt(trial.final_height_cm)} cm `,
      el("a", { href: withToken(`/api/trials/${id}/samples.csv`), testid: "csv-download", download: `trial-${id}.csv` }, "CSV"), " · ",
      el("a", { href: "#trials" }, "all trials")),
    el("div", { class: "row" }, el("div", { class: "panel" }, box),
      trial.n_samples ? el("iframe", { class: "pose", src: withToken(`/api/trials/${id}/replay.html`), title: "replay (viser)", testid: "replay" }) : ""),
  );
  const chart = lineChart(box, { title: "Height", xLabel: "t (s)", yLabel: "H (cm)", series: [{ label: "head" }, { label: "middle" }, { label: "tail" }] });
  chart.setData([samples.map((s) => s.t_s), samples.map((s) => s.height_head_cm), samples.map((s) => s.height_mid_cm), samples.map((s) => s.height_tail_cm)]);
}

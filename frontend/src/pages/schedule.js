import { api, el } from "../api.js";

// A form per strategy, built from the API's parameter schemas (defaults and ranges come from the server).
export async function schedulePage(root) {
  const strategies = await api("/api/strategies");
  const select = el("select", { testid: "strategy-select", name: "strategy" }, strategies.map((s) => el("option", { value: s.name }, s.name)));
  const params = el("div");
  const errors = {};
  const field = (name, input, hint) => {
    errors[name] = el("span", { class: "error", "data-error-for": name });
    return el("div", { class: "field" }, el("label", { for: name }, name), input, el("span", {}, errors[name], hint ? el("span", { class: "hint" }, " ", hint) : null));
  };
  const count = el("input", { id: "count", name: "count", type: "number", value: 10, testid: "count-input" });
  const seed = el("input", { id: "seed", name: "seed", type: "number", value: 0 });
  const rate = el("input", { id: "rate_hz", name: "rate_hz", type: "number", value: 2.53, step: "any" });
  const duration = el("input", { id: "duration_s", name: "duration_s", type: "number", value: 60, step: "any" });
  const name = el("input", { id: "name", name: "name", type: "text", testid: "batch-name", maxlength: 200 });
  const notes = el("textarea", { id: "notes", name: "notes", rows: 2, cols: 40, testid: "batch-notes" });
  const text = (input) => (input.value.trim() === "" ? null : input.value);
  const status = el("p", { class: "hint" });
  const formError = el("p", { class: "error" });

  function renderParams() {
    params.replaceChildren();
    const strategy = strategies.find((s) => s.name === select.value);
    params.append(el("p", { class: "hint" }, strategy.description));
    for (const [name, spec] of Object.entries(strategy.params_schema.properties)) {
      const input = el("input", { id: name, name, type: "number", step: "any", value: strategy.defaults[name], min: spec.minimum, max: spec.maximum, "data-param": "1" });
      const range = [spec.minimum ?? spec.exclusiveMinimum, spec.maximum ?? spec.exclusiveMaximum].map((v) => (v === undefined ? "" : v));
      params.append(field(name, input, `${spec.description || ""} [${range.join(", ")}]`));
    }
  }
  select.addEventListener("change", renderParams);

  async function submit(body) {
    for (const node of Object.values(errors)) node.textContent = "";
    formError.textContent = "";
    try {
      const batch = await api("/api/batches", { method: "POST", body });
      status.textContent = `queued batch ${batch.id}: trials ${batch.trial_ids[0]}–${batch.trial_ids[batch.trial_ids.length - 1]}`;
    } catch (error) {
      const fields = error.fieldErrors();
      if (!Object.keys(fields).length) formError.textContent = error.message;
      for (const [name, message] of Object.entries(fields)) (errors[name] || formError).textContent = message;
    }
  }

  const number = (input) => (input.value === "" ? null : Number(input.value));
  const form = el(
    "form",
    {
      testid: "schedule-form",
      novalidate: true, // the server validates; its messages are shown beside the fields
      onsubmit: (event) => {
        event.preventDefault();
        const values = {};
        for (const input of params.querySelectorAll("input[data-param]")) values[input.name] = number(input);
        submit({ strategy: select.value, name: text(name), notes: text(notes), count: number(count), seed: number(seed), rate_hz: number(rate), duration_s: number(duration), params: values });
      },
    },
    field("strategy", select),
    field("name", name, "a label for people"),
    field("notes", notes),
    field("count", count),
    field("seed", seed, "trial i gets seed + i"),
    field("rate_hz", rate, "samples per second"),
    field("duration_s", duration, "seconds per trial"),
    params,
    formError,
    el("button", { type: "submit", testid: "submit-batch" }, "Queue batch"),
    el("button", { type: "button", onclick: () => submit({ preset: "paper", name: text(name), notes: text(notes), seed: number(seed) }) }, "Queue the paper's 270-trial campaign"),
  );
  root.append(el("h2", {}, "Schedule"), el("div", { class: "panel" }, form, status));
  renderParams();
}

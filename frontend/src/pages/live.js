import { api, el, fmt, withToken } from "../api.js";
import { lineChart } from "../charts.js";

const WINDOW_S = 60;

// The running trial as it happens: three height curves, progress, queue control, and the 3D pose.
export function livePage(root) {
  const state = el("strong", { testid: "queue-state" }, "…");
  const trialLine = el("span", { class: "hint" }, "no trial running");
  const progress = el("progress", { max: 1, value: 0 });
  const target = el("input", { type: "number", value: 15, step: 0.5, style: "width:5rem" });
  const act = (verb) => async () => {
    try {
      await api(`/api/queue/${verb}`, { method: "POST" });
    } catch (error) {
      trialLine.textContent = error.message;
    }
    refreshQueue();
  };
  const controls = el(
    "div",
    {},
    el("button", { testid: "queue-pause", onclick: act("pause") }, "Pause after this trial"),
    el("button", { testid: "queue-resume", onclick: act("resume") }, "Resume"),
    el("button", { testid: "queue-abort", onclick: act("abort") }, "Abort current trial"),
  );
  const chartBox = el("div", { testid: "live-chart" });
  const pose = el("div", { testid: "pose-view" });
  root.append(
    el("h2", {}, "Live"),
    el("div", { class: "panel" }, "Queue: ", state, " · ", trialLine, el("br"), progress, " ", controls),
    el("div", { class: "row" }, el("div", { class: "panel" }, chartBox, el("label", {}, "target H (cm) ", target)), pose),
  );
  const chart = lineChart(chartBox, {
    title: "Height above the magnet array",
    xLabel: "trial time (s)",
    yLabel: "H (cm)",
    series: [{ label: "head" }, { label: "middle" }, { label: "tail" }, { label: "target", colour: "#000", dash: [6, 4] }],
  });
  const data = { trial: null, t: [], head: [], mid: [], tail: [] };

  function redraw() {
    const goal = Number(target.value);
    chart.setData([data.t, data.head, data.mid, data.tail, data.t.map(() => goal)]);
  }
  target.addEventListener("input", redraw);

  async function refreshQueue() {
    try {
      const queue = await api("/api/queue");
      state.textContent = queue.state;
      if (queue.current_trial_id === null && queue.state !== "running") trialLine.textContent = `${queue.queued} queued`;
      const why = queue.blocked_reason || queue.pause_reason;
      if (why) trialLine.textContent = `${trialLine.textContent} · ${why}`;
    } catch {
      state.textContent = "unreachable";
    }
  }

  function onSample(item) {
    if (item.trial_id !== data.trial) {
      Object.assign(data, { trial: item.trial_id, t: [], head: [], mid: [], tail: [] });
    }
    data.t.push(item.t_s);
    data.head.push(item.heights_cm[0]);
    data.mid.push(item.heights_cm[1]);
    data.tail.push(item.heights_cm[2]);
    while (data.t.length && data.t[0] < item.t_s - WINDOW_S) {
      for (const key of ["t", "head", "mid", "tail"]) data[key].shift();
    }
    progress.value = (item.sample + 1) / item.n_samples;
    trialLine.textContent = `trial ${item.trial_id}: sample ${item.sample + 1}/${item.n_samples}, middle H ${fmt(item.heights_cm[1])} cm`;
  }

  let socket = null;
  let session = null;
  let lastSeq = null;
  let closed = false;
  function connect() {
    const query = session && lastSeq !== null ? `?session_id=${session}&since=${lastSeq}` : "";
    socket = new WebSocket(withToken(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/api/live${query}`));
    socket.onmessage = (event) => {
      const message = JSON.parse(event.data);
      if (message.type === "schema") session = message.session_id;
      if (message.type === "gap") data.t.length = 0;
      if (message.type !== "batch") return;
      lastSeq = message.seq;
      for (const item of message.items) {
        if (item.type === "sample") onSample(item);
        else if (item.type === "queue") state.textContent = item.state;
        else if (item.type === "trial" && item.status !== "running") trialLine.textContent = `trial ${item.trial_id} ${item.status}`;
      }
      redraw();
    };
    socket.onclose = (event) => {
      if (event.code === 4401 || event.code === 4403) state.textContent = event.reason; // sign in, and it retries
      if (!closed) setTimeout(connect, event.code >= 4400 ? 3000 : 1000);
    };
  }
  connect();
  refreshQueue();
  window.burrowlabLive = { points: () => data.t.length }; // for the browser tests
  showPose(pose);
  const timer = setInterval(refreshQueue, 2000);
  return () => {
    closed = true;
    clearInterval(timer);
    socket.close();
  };
}

async function showPose(container) {
  try {
    const info = await api("/api/live/scene");
    container.append(el("iframe", { class: "pose", src: info.url, title: "3D pose (viser)" }));
  } catch (error) {
    container.append(el("p", { class: "hint" }, `3D view unavailable: ${error.message}`));
  }
}

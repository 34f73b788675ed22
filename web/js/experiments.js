// Experiments and recordings view: queue the paper's experiments as background jobs, follow
// their progress, show their results as the paper's bar charts and trajectory plots, and
// record / download telemetry as CSV. Jobs and recordings live in the server's database,
// so this view lists runs from before a restart too.

import { drawBars, drawTrajectories } from "./charts.js";
import { fixed, LEGS } from "./model.js";
import { PALETTE } from "./palette.js";
import { LiveWalk, showWalk } from "./livewalk.js";

const $ = (id) => document.getElementById(id);

// amosii.md §9 and server/experiments/runner.py CONDITIONS.
const EXPERIMENTS = {
  fig10: "Fig. 10: CTr of LM, RF, RH locked; front and hind CPG at period 8; middle CPG at 4, 5, 6 or synchronized (8). Trajectories over 2 m.",
  fig12: "Fig. 12: S1 LM, RF, RH locked, all at period 8; S2 middle CPG at period 5; S3 healthy at period 8. Lateral deviation after 2 m.",
  fig13: "Fig. 13: S1 RH and LM locked, tripod (all period 4); S2 front/middle/hind at 5/4/6; S3 healthy tripod. Lateral deviation.",
  gaits: "Fig. 4: healthy robot, all CPGs synchronized; speed and straightness per gait (P = 4, 5, 6, 8, 9).",
  custom: "One condition from your settings: n_cpgs, periods (null = chaos), synchronized (one per client), damage {leg: mode}, distance_m, max_time_s, drive. Prefilled with the live robot's settings.",
};
const POLL_MS = 1000;

function fmtTime(unix) {
  return new Date(unix * 1000).toLocaleString([], { dateStyle: "short", timeStyle: "medium" });
}

export class ExperimentsView {
  constructor(app) {
    this.app = app;
    this.visible = false;
    this.selected = null;
    this.experiments = [];
    this.recordings = [];
    this.buildForm();
    $("rec-start").addEventListener("click", () => this.startRecording());
    $("rec-stop").addEventListener("click", () => this.stopRecording());
  }

  buildForm() {
    const form = $("exp-form");
    form.innerHTML = `
      <label for="exp-name">Experiment</label>
      <select id="exp-name">${Object.keys(EXPERIMENTS).map((n) => `<option value="${n}">${n}</option>`).join("")}</select>
      <p id="exp-desc" class="desc"></p>
      <label for="exp-trials">Trials per condition</label>
      <input id="exp-trials" type="number" min="1" max="100" value="3" required>
      <label for="exp-seed">Seed</label>
      <input id="exp-seed" type="number" min="0" value="0" required>
      <label for="exp-settings" id="exp-settings-label">Settings (JSON)</label>
      <textarea id="exp-settings" rows="7" spellcheck="false" placeholder='{"periods": [8, 5, 8]}'></textarea>
      <span></span><div><button type="button" id="exp-settings-live" class="btn small-left">Copy the live robot's settings</button></div>
      <div class="full row"><button type="submit" class="btn primary">Run in the background</button></div>`;
    const name = $("exp-name");
    const showDesc = () => {
      $("exp-desc").textContent = EXPERIMENTS[name.value];
      const custom = name.value === "custom";
      $("exp-settings").hidden = !custom;
      $("exp-settings-label").hidden = !custom;
      $("exp-settings-live").hidden = !custom;
      if (custom && !$("exp-settings").value.trim()) this.fillLiveSettings();
    };
    name.addEventListener("change", showDesc);
    $("exp-settings-live").addEventListener("click", () => {
      $("exp-settings").value = "";
      this.fillLiveSettings();
    });
    showDesc();
    form.addEventListener("submit", (e) => {
      e.preventDefault();
      this.submit();
    });
  }

  // The live robot's network, periods, M-neurons, damage and drive as custom settings.
  async fillLiveSettings() {
    let state;
    try { state = await this.app.api("GET", "/api/state"); } catch { return; }
    const settings = {
      n_cpgs: state.network,
      periods: state.cpgs.map((c) => c.period),
      synchronized: state.cpgs.slice(1).map((c) => c.synchronized),
      damage: Object.fromEntries(Object.entries(state.legs).filter(([, l]) => l.damage).map(([leg, l]) => [leg, l.damage])),
      distance_m: 2.0,
      drive: state.drive,
    };
    // One line per setting: readable and easy to edit. Not over what the user typed meanwhile.
    if ($("exp-settings").value.trim()) return;
    $("exp-settings").value = `{\n${Object.entries(settings).map(([k, v]) => `  "${k}": ${JSON.stringify(v)}`).join(",\n")}\n}`;
  }

  async submit() {
    const body = {
      name: $("exp-name").value,
      trials: Number($("exp-trials").value),
      seed: Number($("exp-seed").value),
    };
    if (body.name === "custom") {
      const text = $("exp-settings").value.trim();
      try {
        body.settings = text ? JSON.parse(text) : {};
      } catch (err) {
        this.app.toast(`settings: not valid JSON (${err.message})`, "error");
        return;
      }
    }
    const created = await this.app.send("POST", "/api/experiments", body);
    if (!created) return;
    this.selected = created.id;
    this.app.toast(`${body.name} queued`);
    await this.refresh();
  }

  show() {
    this.visible = true;
    this.refresh();
  }

  hide() { this.visible = false; }

  // Poll while the view is open: job progress is stored by the server, not pushed.
  async refresh() {
    clearTimeout(this.timer);
    try {
      [this.experiments, this.recordings] = await Promise.all([
        this.app.api("GET", "/api/experiments"),
        this.app.api("GET", "/api/recordings"),
      ]);
      this.renderList();
      this.renderRecordings();
      this.renderResult();
    } catch { /* the connection indicator tells; try again on the next tick */ }
    if (this.visible) this.timer = setTimeout(() => this.refresh(), POLL_MS);
  }

  renderList() {
    const list = $("exp-list");
    const jobs = [...this.experiments].sort((a, b) => b.created - a.created);
    if (!jobs.length) {
      list.innerHTML = `<li class="muted">No runs yet.</li>`;
      return;
    }
    if (!this.selected) this.selected = jobs[0].id;
    list.replaceChildren(...jobs.map((job) => {
      const li = document.createElement("li");
      li.dataset.id = job.id;
      li.classList.toggle("current", job.id === this.selected);
      const pct = Math.round(job.progress * 100);
      li.innerHTML = `
        <div><div class="title"></div><div class="meta"></div></div>
        <div><button class="btn show">Show</button> <button class="btn cancel">Cancel</button></div>
        <progress max="100" value="${pct}" aria-label="progress">${pct}%</progress>`;
      li.querySelector(".title").textContent = `${job.name} · ${job.trials} trial${job.trials === 1 ? "" : "s"} · seed ${job.seed}`;
      li.querySelector(".meta").textContent = `${job.status}${job.status === "running" ? ` ${pct}%` : ""} · ${fmtTime(job.created)}`;
      const button = li.querySelector("button.show");
      button.setAttribute("aria-label", `Show ${job.name} run of ${fmtTime(job.created)}`);
      button.addEventListener("click", () => {
        this.selected = job.id;
        this.renderList();
        this.renderResult();
      });
      // A queued job is dropped, a running one stopped with its worker processes.
      const cancel = li.querySelector("button.cancel");
      cancel.hidden = job.status !== "queued" && job.status !== "running";
      cancel.setAttribute("aria-label", `Cancel ${job.name} run of ${fmtTime(job.created)}`);
      cancel.addEventListener("click", async () => {
        cancel.disabled = true;
        if (await this.app.send("DELETE", `/api/experiments/${job.id}`)) this.app.toast(`${job.name} cancelled`);
        await this.refresh();
      });
      return li;
    }));
  }

  renderResult() {
    const job = this.experiments.find((j) => j.id === this.selected);
    const box = $("exp-result");
    if (!job) return;
    const key = `${job.id}:${job.status}:${job.progress}`;
    if (key === this.shownKey) return;
    this.shownKey = key;
    $("exp-result-title").textContent = `${job.name} · ${job.status} · ${fmtTime(job.created)}`;
    box.replaceChildren();
    if (job.status === "failed" || job.status === "interrupted") {
      const pre = document.createElement("pre");
      pre.textContent = job.error || job.status;
      box.append(pre);
      return;
    }
    if (!job.result) {
      const p = document.createElement("p");
      p.className = "muted";
      p.textContent = `${job.status}: ${Math.round(job.progress * 100)} % done`;
      box.append(p);
      return;
    }
    const conditions = groupTrials(job.result.trials || []);
    const colour = (i) => PALETTE[i % PALETTE.length];
    const charts = document.createElement("div");
    charts.className = "charts";
    box.append(charts);
    // All canvases are placed before any is drawn: each one changes the grid's columns.
    const draws = [];
    if (job.name === "gaits") {
      const canvas = chartCanvas(charts, "Mean walking speed per gait (bars: mean, dots: trials), cf. Fig. 4");
      const groups = conditions.map((c, i) => ({ label: c.label, colour: colour(i), values: c.speedsCmS, failed: 0 }));
      draws.push(() => drawBars(canvas, groups, { yLabel: "speed (cm/s)" }));
    } else {
      const canvas = chartCanvas(charts, "Lateral deviation at the target per condition (bars: mean, dots: trials), cf. Figs. 12 and 13");
      const groups = conditions.map((c, i) => ({ label: c.label, colour: colour(i), values: c.deviationsCm, failed: c.failed }));
      draws.push(() => drawBars(canvas, groups));
    }
    if (conditions.some((c) => c.paths.length)) {
      const canvas = chartCanvas(charts, "Trajectories, top view: along / across the straight line (dashed), cf. Fig. 10");
      const traces = conditions.flatMap((c, i) => c.paths.map((points, k) => ({ points, colour: colour(i), label: k === 0 ? c.label : "" })));
      draws.push(() => drawTrajectories(canvas, traces, { xLabel: "along the straight line (m)", yLabel: "lateral deviation (m, left +)" }));
    }
    const drawAll = () => draws.forEach((d) => d());
    if (this.chartsObserver) this.chartsObserver.disconnect();
    this.chartsObserver = new ResizeObserver(drawAll);
    this.chartsObserver.observe(charts);
    const settings = job.result.conditions || {};
    box.append(summaryTable(job.result.summary || {}, settings, (label) => this.walkLive(label, settings[label], job.result.summary[label])));
    if (job.figures.length) {
      // The server's own figures (PNG, matplotlib): the same data, for reports.
      const details = document.createElement("details");
      const summary = document.createElement("summary");
      summary.textContent = `Figures from the server (${job.figures.length} PNG)`;
      const figs = document.createElement("div");
      figs.className = "figs";
      details.append(summary, figs);
      for (const url of job.figures) {
        const a = document.createElement("a");
        a.href = url; a.target = "_blank";
        const img = document.createElement("img");
        img.src = url; img.alt = `figure ${url.split("/").pop()}`;
        a.append(img);
        figs.append(a);
      }
      box.append(details);
    }
  }

  renderRecordings() {
    const active = this.recordings.find((r) => r.active);
    $("rec-start").disabled = !!active;
    $("rec-stop").disabled = !active;
    const list = $("rec-list");
    const recs = [...this.recordings].sort((a, b) => b.created - a.created);
    if (!recs.length) {
      list.innerHTML = `<li class="muted">No recordings yet.</li>`;
      return;
    }
    list.replaceChildren(...recs.map((r) => {
      const li = document.createElement("li");
      const text = document.createElement("div");
      text.innerHTML = `<div class="title"></div><div class="meta"></div>`;
      text.querySelector(".title").textContent = r.name || `recording ${r.id}`;
      text.querySelector(".meta").textContent = `${r.active ? "recording… · " : ""}${r.rows} rows · ${fmtTime(r.created)}`;
      const a = document.createElement("a");
      a.className = "btn";
      a.href = r.csv_url;
      a.download = `recording-${r.id}.csv`;
      a.textContent = "CSV";
      a.setAttribute("aria-label", `Download ${r.name || "recording " + r.id} as CSV`);
      const replay = document.createElement("button");
      replay.className = "btn replay";
      replay.textContent = "Replay";
      replay.disabled = !r.rows;
      replay.setAttribute("aria-label", `Replay ${r.name || "recording " + r.id}`);
      replay.addEventListener("click", () => this.app.replay.open(r));
      const actions = document.createElement("div");
      actions.append(replay, " ", a);
      li.append(text, actions);
      return li;
    }));
  }

  // One condition of a finished experiment on the live robot, from the origin after the
  // reset's warm-up, measured as the trials were (livewalk.js) beside their mean.
  async walkLive(label, c, summary) {
    const steps = [
      ["PUT", "/api/network", { cpgs: c.n_cpgs }],
      ...LEGS.map((leg) => (c.damage[leg] ? ["PUT", `/api/legs/${leg}/damage`, { mode: c.damage[leg] }] : ["DELETE", `/api/legs/${leg}/damage`])),
      ...c.periods.map((period, i) => ["PATCH", `/api/cpgs/${i}`, i ? { period, synchronized: c.synchronized[i - 1] } : { period }]),
      ["PUT", "/api/drive", { direction: c.drive }],
      ["POST", "/api/reset"],
      ["POST", "/api/start"],
    ];
    this.live = null;
    for (const [method, path, body] of steps) if (!(await this.app.send(method, path, body))) return;
    this.live = { label, walk: new LiveWalk(c.distance_m, summary.deviation_mean_m) };
    showWalk($("exp-live"), `${label}: live walk from the origin: starting…`);
  }

  onLiveFrame(f) {
    if (!this.live || !this.live.walk.feed(f)) return;
    const { text, verdict } = this.live.walk.describe("the experiment's mean");
    showWalk($("exp-live"), `${this.live.label}: ${text}`, verdict);
  }

  async startRecording() {
    await this.app.send("POST", "/api/recordings", {});
    this.refresh();
  }

  async stopRecording() {
    const active = this.recordings.find((r) => r.active);
    if (!active) return;
    await this.app.send("DELETE", `/api/recordings/${active.id}`);
    this.refresh();
  }
}

function chartCanvas(parent, title) {
  const fig = document.createElement("figure");
  fig.style.margin = "0";
  const cap = document.createElement("figcaption");
  cap.className = "hint";
  cap.textContent = title;
  const canvas = document.createElement("canvas");
  canvas.setAttribute("aria-label", title);
  fig.append(cap, canvas);
  parent.append(fig);
  return canvas;
}

// Trials of one condition together, in the order the experiment ran them
// (server/experiments: rows {condition, arrived, lateral_deviation_m, mean_speed_m_s, path}).
function groupTrials(trials) {
  const byLabel = new Map();
  for (const t of trials) {
    if (!byLabel.has(t.condition)) byLabel.set(t.condition, { label: t.condition, deviationsCm: [], speedsCmS: [], failed: 0, paths: [] });
    const c = byLabel.get(t.condition);
    if (t.arrived && typeof t.lateral_deviation_m === "number") c.deviationsCm.push(Math.abs(t.lateral_deviation_m) * 100);
    if (!t.arrived) c.failed += 1;
    if (typeof t.mean_speed_m_s === "number") c.speedsCmS.push(t.mean_speed_m_s * 100);
    if (Array.isArray(t.path)) c.paths.push(t.path);
  }
  return [...byLabel.values()];
}

const cm = (m) => (typeof m === "number" ? fixed(m * 100, 1) : "—");

// summary: {condition: {trials, arrived, abs_deviation_mean_m, abs_deviation_std_m,
// deviation_mean_m, speed_mean_m_s, heading_change_mean_deg}}; walk(label): the condition
// walked live (a button per condition whose settings the result holds).
function summaryTable(summary, conditions, walk) {
  const table = document.createElement("table");
  table.innerHTML = `<thead><tr><th>condition</th><th>arrived</th><th>|deviation| cm (mean ± sd)</th>
    <th>signed deviation cm</th><th>speed cm/s</th><th>heading change °</th><th></th></tr></thead><tbody></tbody>`;
  const body = table.tBodies[0];
  for (const [label, s] of Object.entries(summary)) {
    const tr = body.insertRow();
    const sd = typeof s.abs_deviation_std_m === "number" ? ` ± ${cm(s.abs_deviation_std_m)}` : "";
    for (const text of [label, `${s.arrived} / ${s.trials}`, `${cm(s.abs_deviation_mean_m)}${sd}`, cm(s.deviation_mean_m),
      cm(s.speed_mean_m_s), typeof s.heading_change_mean_deg === "number" ? fixed(s.heading_change_mean_deg, 1) : "—"]) {
      tr.insertCell().textContent = text;
    }
    const cell = tr.insertCell();
    if (conditions[label]) {
      const b = document.createElement("button");
      b.className = "btn small-left";
      b.textContent = "Walk it live";
      b.title = "Load this condition into the live robot (network, periods, M-neurons, damage, drive), reset, "
        + "walk, and compare its deviation with the experiment's";
      b.setAttribute("aria-label", `Walk ${label} live`);
      b.addEventListener("click", () => walk(label));
      cell.append(b);
    }
  }
  return table;
}

// Experiments and recordings view: queue the paper's experiments as background jobs, follow
// their progress, show their results as the paper's bar charts and trajectory plots, and
// record / download telemetry as CSV. Jobs and recordings live in the server's database,
// so this view lists runs from before a restart too.

import { drawBars, drawTrajectories } from "./charts.js";

const $ = (id) => document.getElementById(id);

const EXPERIMENTS = {
  fig10: "Fig. 10 (simulation): LM, RF, RH CTr-locked; front and hind CPG at period 8; middle CPG at 4, 5, 6 and 8 (synchronized). Trajectories.",
  fig12: "Fig. 12 (experiment I): LM, RF, RH CTr-locked; S1 all period 8, S2 middle CPG period 5, S3 healthy. Lateral deviation after 2 m.",
  fig13: "Fig. 13 (experiment II): RH and LM CTr-locked; S1 all tripod (4), S2 periods 5, 4, 6, S3 healthy tripod. Lateral deviation.",
  gaits: "Every gait (periods 9, 8, 6, 5, 4) on the healthy robot: speed and straightness, cf. Fig. 4.",
  custom: "Your own settings (JSON object, keys as the server's experiment settings).",
};
const SCENARIO_COLOURS = ["#dc2626", "#2563eb", "#16a34a", "#a24bd1", "#d4a017", "#1aa3c0", "#6a7483"];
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
      <label for="exp-trials">Trials per scenario</label>
      <input id="exp-trials" type="number" min="1" max="100" value="3" required>
      <label for="exp-seed">Seed</label>
      <input id="exp-seed" type="number" min="0" value="0" required>
      <label for="exp-settings" id="exp-settings-label">Settings (JSON)</label>
      <textarea id="exp-settings" rows="4" spellcheck="false" placeholder='{"periods": [8, 5, 8]}'></textarea>
      <div class="full row"><button type="submit" class="btn primary">Run in the background</button></div>`;
    const name = $("exp-name");
    const showDesc = () => {
      $("exp-desc").textContent = EXPERIMENTS[name.value];
      const custom = name.value === "custom";
      $("exp-settings").hidden = !custom;
      $("exp-settings-label").hidden = !custom;
    };
    name.addEventListener("change", showDesc);
    showDesc();
    form.addEventListener("submit", (e) => {
      e.preventDefault();
      this.submit();
    });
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
    list.replaceChildren(...jobs.map((job) => {
      const li = document.createElement("li");
      li.dataset.id = job.id;
      li.classList.toggle("current", job.id === this.selected);
      const pct = Math.round(job.progress * 100);
      li.innerHTML = `
        <div><div class="title"></div><div class="meta"></div></div>
        <button class="btn">Show</button>
        <progress max="100" value="${pct}" aria-label="progress">${pct}%</progress>`;
      li.querySelector(".title").textContent = `${job.name} · ${job.trials} trial${job.trials === 1 ? "" : "s"} · seed ${job.seed}`;
      li.querySelector(".meta").textContent = `${job.status}${job.status === "running" ? ` ${pct}%` : ""} · ${fmtTime(job.created)}`;
      const button = li.querySelector("button");
      button.setAttribute("aria-label", `Show ${job.name} run of ${fmtTime(job.created)}`);
      button.addEventListener("click", () => {
        this.selected = job.id;
        this.renderList();
        this.renderResult();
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
    const scenarios = groupTrials(job.result.trials || []);
    const colour = (i) => SCENARIO_COLOURS[i % SCENARIO_COLOURS.length];
    const charts = document.createElement("div");
    charts.className = "charts";
    box.append(charts);
    // All canvases are placed before any is drawn: each one changes the grid's columns.
    const draws = [];
    if (scenarios.some((s) => s.deviationsCm.length || s.failed)) {
      const canvas = chartCanvas(charts, "Lateral deviation per scenario (bars: mean, dots: trials), cf. Figs. 12 and 13");
      const groups = scenarios.map((s, i) => ({ label: s.label, colour: colour(i), values: s.deviationsCm, failed: s.failed }));
      draws.push(() => drawBars(canvas, groups));
    }
    if (scenarios.some((s) => s.paths.length)) {
      const canvas = chartCanvas(charts, "Trajectories, top view (dashed: the straight reference line), cf. Fig. 10");
      const traces = scenarios.flatMap((s, i) => s.paths.map((points, k) => ({ points, colour: colour(i), label: k === 0 ? s.label : "" })));
      draws.push(() => drawTrajectories(canvas, traces));
    }
    const drawAll = () => draws.forEach((d) => d());
    if (this.chartsObserver) this.chartsObserver.disconnect();
    this.chartsObserver = new ResizeObserver(drawAll);
    this.chartsObserver.observe(charts);
    box.append(summaryTable(job.result.summary));
    if (job.figures.length) {
      const figs = document.createElement("div");
      figs.className = "figs";
      for (const url of job.figures) {
        const a = document.createElement("a");
        a.href = url; a.target = "_blank";
        const img = document.createElement("img");
        img.src = url; img.alt = `figure ${url.split("/").pop()}`;
        a.append(img);
        figs.append(a);
      }
      box.append(figs);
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
      li.append(text, a);
      return li;
    }));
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

// Trials of one scenario together, in the order the experiment ran them.
function groupTrials(trials) {
  const byLabel = new Map();
  for (const t of trials) {
    const label = t.scenario ?? t.label ?? t.name ?? "trials";
    if (!byLabel.has(label)) byLabel.set(label, { label, deviationsCm: [], failed: 0, paths: [] });
    const s = byLabel.get(label);
    if (t.arrived === false) s.failed += 1;
    else if (typeof t.lateral_deviation_m === "number") s.deviationsCm.push(Math.abs(t.lateral_deviation_m) * 100);
    if (Array.isArray(t.trajectory)) s.paths.push(t.trajectory);
  }
  return [...byLabel.values()];
}

function summaryTable(summary) {
  const table = document.createElement("table");
  const rows = Array.isArray(summary) ? summary : summary && typeof summary === "object" ? Object.entries(summary).map(([k, v]) => ({ scenario: k, ...(typeof v === "object" ? v : { value: v }) })) : [];
  if (!rows.length) return table;
  const cols = [...new Set(rows.flatMap((r) => Object.keys(r)))];
  const head = table.createTHead().insertRow();
  for (const c of cols) head.insertCell().outerHTML = `<th>${c.replaceAll("_", " ")}</th>`;
  const body = table.createTBody();
  for (const r of rows) {
    const tr = body.insertRow();
    for (const c of cols) {
      const v = r[c];
      tr.insertCell().textContent = typeof v === "number" ? (Number.isInteger(v) ? String(v) : v.toFixed(3)) : Array.isArray(v) ? v.join(", ") : v ?? "";
    }
  }
  return table;
}

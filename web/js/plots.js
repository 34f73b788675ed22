// Live plots: x₁ of every CPG (Fig. 7), the motor neurons of one leg (Fig. 9), the gait
// diagram (Fig. 4) and the top-view trajectory with deviation and heading (Fig. 10).

import uPlot from "../vendor/uplot/uPlot.esm.js";
import { LEGS, LEG_TITLES, LEG_PAPER_NAMES, CPG_COLOURS, legMotorIndices, cpgName, describeCpgs, fixed } from "./model.js";
import { drawGaitDiagram, drawTrajectories } from "./charts.js";
import { PALETTE } from "./palette.js";

const $ = (id) => document.getElementById(id);

// Windows in controller updates: a few orbits of x₁ (P ≤ 10), a few sawtooth cycles of the
// motor neurons (T = P(2P+1) ≤ 171, amosii.md §2). "auto" uses these; a chosen length
// (up to the 1200 updates history.js keeps) applies to all three time plots.
const AUTO_WINDOWS = { cpg: 120, motor: 400, gait: 300 };
const WINDOW_CHOICES = [100, 200, 400, 800, 1200];

// dashLaterSeries: a synchronized client lies exactly on its master; dashes keep both visible.
class TimePlot {
  constructor(container, { yLabel, yRange, windowSteps, dashLaterSeries = false }) {
    this.container = container;
    this.dashLaterSeries = dashLaterSeries;
    this.yLabel = yLabel;
    this.yRange = yRange;
    this.windowSteps = windowSteps;
    this.plot = null;
    this.key = "";
    new ResizeObserver(() => this.resize()).observe(container);
  }

  size() {
    return { width: Math.max(200, this.container.clientWidth), height: Math.max(100, this.container.clientHeight - 26) };
  }

  resize() {
    if (this.plot && this.container.clientWidth) this.plot.setSize(this.size());
  }

  // series: [{label, colour}]; rebuilt only when the set of series changes.
  ensure(series) {
    const key = series.map((s) => s.label + s.colour).join("|");
    if (key === this.key) return;
    this.key = key;
    if (this.plot) this.plot.destroy();
    this.plot = new uPlot({
      ...this.size(),
      scales: {
        x: { time: false, range: (u, min, max) => [Math.max(0, max - this.windowSteps), Math.max(this.windowSteps, max)] },
        y: { range: this.yRange },
      },
      axes: [
        { label: "controller update", labelSize: 16, size: 30, stroke: "#6a7483", grid: { stroke: "#e6eaf0" } },
        { label: this.yLabel, labelSize: 16, size: 44, stroke: "#6a7483", grid: { stroke: "#e6eaf0" } },
      ],
      series: [{ label: "update" }, ...series.map((s, k) => ({ label: s.label, stroke: s.colour, width: 1.6, dash: k && this.dashLaterSeries ? [7, 5] : undefined, points: { show: false }, spanGaps: false }))],
      legend: { show: true, live: false },
      cursor: { drag: { x: false, y: false } },
    }, [[], ...series.map(() => [])], this.container);
  }

  setData(data) { this.plot.setData(data, true); }
}

export class LivePlots {
  constructor(app) {
    this.app = app;
    this.cpgPlot = new TimePlot($("plot-cpg"), { yLabel: "x₁", yRange: [0, 1], windowSteps: AUTO_WINDOWS.cpg, dashLaterSeries: true });
    this.motorPlot = new TimePlot($("plot-motor"), { yLabel: "command", yRange: [-1.05, 1.05], windowSteps: AUTO_WINDOWS.motor });
    this.gaitWindow = AUTO_WINDOWS.gait;
    // Window length and freeze: a frozen view draws a copy of the frames it had, so the
    // window and the motor leg can still be changed on it while new frames go on arriving.
    this.window = $("plot-window");
    this.window.add(new Option(`auto (${AUTO_WINDOWS.cpg} / ${AUTO_WINDOWS.motor} / ${AUTO_WINDOWS.gait})`, "auto"));
    for (const n of WINDOW_CHOICES) this.window.add(new Option(`${n} updates`, String(n)));
    this.window.addEventListener("change", () => this.setWindow(this.window.value));
    this.frozen = null;
    this.freeze = $("plot-freeze");
    this.freeze.addEventListener("click", () => this.toggleFreeze());
    this.motorLeg = $("motor-leg");
    for (const leg of LEGS) this.motorLeg.add(new Option(`${leg} (${LEG_PAPER_NAMES[leg]}, ${LEG_TITLES[leg]})`, leg));
    this.motorLeg.value = "RM";
    this.motorLeg.addEventListener("change", () => this.app.frame && this.render(this.app.frame));
    this.gaitSource = $("gait-source");
    this.gaitSource.addEventListener("change", () => this.app.frame && this.render(this.app.frame));
    this.trajectory = $("plot-trajectory");
    this.gait = $("plot-gait");
    for (const c of [this.trajectory, this.gait]) new ResizeObserver(() => this.app.frame && this.render(this.app.frame)).observe(c);
  }

  setWindow(value) {
    const n = value === "auto" ? null : Number(value);
    this.cpgPlot.windowSteps = n ?? AUTO_WINDOWS.cpg;
    this.motorPlot.windowSteps = n ?? AUTO_WINDOWS.motor;
    this.gaitWindow = n ?? AUTO_WINDOWS.gait;
    this.window.value = value;
    if (this.app.frame) this.render(this.app.frame);
  }

  toggleFreeze() {
    this.frozen = this.frozen ? null : { history: this.app.history.copy(), frame: this.app.frame };
    this.freeze.setAttribute("aria-pressed", String(!!this.frozen));
    this.freeze.textContent = this.frozen ? "▶ Resume" : "❚❚ Freeze";
    if (this.app.frame) this.render(this.app.frame);
  }

  showLeg(leg) {
    this.motorLeg.value = leg;
    if (this.app.frame) this.render(this.app.frame);
  }

  render(live) {
    const h = this.frozen ? this.frozen.history : this.app.history;
    const f = this.frozen ? this.frozen.frame : live;
    const cpgs = describeCpgs(f);

    // Fig. 7: one series per CPG of the current network.
    this.cpgPlot.ensure(cpgs.map((c) => ({ label: cpgName(c, cpgs.length), colour: CPG_COLOURS[c.id % CPG_COLOURS.length] })));
    const i7 = h.firstIndexWithin(this.cpgPlot.windowSteps);
    const steps7 = h.step.slice(i7);
    this.cpgPlot.setData([steps7, ...cpgs.map((_, k) => h.x1.slice(i7).map((row) => (row[k] ?? null)))]);

    // Fig. 9: TC, CTr, FTi commands of the chosen leg.
    const leg = this.motorLeg.value;
    const idx = legMotorIndices(leg);
    this.motorPlot.ensure([
      { label: `TC (${leg})`, colour: PALETTE[0] },
      { label: `CTr (${leg})`, colour: PALETTE[1] },
      { label: `FTi (${leg})`, colour: PALETTE[2] },
    ]);
    const i9 = h.firstIndexWithin(this.motorPlot.windowSteps);
    const motors = h.motors.slice(i9);
    this.motorPlot.setData([h.step.slice(i9), ...["TC", "CTr", "FTi"].map((j) => motors.map((m) => (m ? m[idx[j]] : null)))]);

    this.renderGait(h, f);
    this.renderTrajectory(h, f);
    // design.md: what a backend cannot measure it says; so does the page.
    $("joints-source").textContent = f.joints_measured ? "measured joint angles" : "commanded joint angles (the robot reports none)";
  }

  renderGait(h, f) {
    const source = this.gaitSource.value;
    const columns = this.gaitWindow;
    const n = h.step.length;
    const last = n ? h.step[n - 1] : 0;
    const first = last - columns + 1;
    // One column per controller update; an update without a frame repeats the one before.
    const rows = LEGS.map((leg) => ({ label: leg, stance: new Array(columns).fill(undefined) }));
    let j = h.firstIndexWithin(columns + 1);
    for (let s = Math.max(first, n ? h.step[j] : 0); s <= last; s++) {
      while (j + 1 < n && h.step[j + 1] <= s) j += 1;
      const sample = source === "swing" ? h.swing[j] : h.contacts[j];
      rows.forEach((row, k) => {
        row.stance[s - first] = sample ? (source === "swing" ? !sample[k] : !!sample[k]) : null;
      });
    }
    drawGaitDiagram(this.gait, rows, columns);
  }

  renderTrajectory(h, f) {
    const pose = f.pose;
    drawTrajectories(this.trajectory, [{ points: h.path, colour: PALETTE[0] }], {
      current: pose && Number.isFinite(pose.x) ? pose : null,
      note: pose ? "" : "this backend does not measure the body pose",
    });
    const o = f.odometry || {};
    const fmt = (v, digits, unit) => (typeof v === "number" ? `${fixed(v, digits)} ${unit}` : "—");
    $("odo-distance").textContent = fmt(o.distance_m, 2, "m");
    $("odo-distance").classList.toggle("arrived", !!o.arrived);
    const lateral = o.lateral_deviation_m;
    $("odo-lateral").textContent = typeof lateral !== "number" ? "—" : Math.abs(lateral) < 1 ? fmt(lateral * 100, 1, "cm") : fmt(lateral, 2, "m");
    $("odo-heading").textContent = fmt(o.heading_change_deg, 1, "°");
  }
}

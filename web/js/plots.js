// Live plots: x₁ of every CPG (Fig. 7), the motor neurons of one leg (Fig. 9), the gait
// diagram (Fig. 4) and the top-view trajectory with deviation and heading (Fig. 10).

import uPlot from "../vendor/uplot/uPlot.esm.js";
import { LEGS, LEG_TITLES, LEG_PAPER_NAMES, CPG_COLOURS, legMotorIndices, cpgName, describeCpgs } from "./model.js";
import { drawGaitDiagram, drawTrajectories } from "./charts.js";

const $ = (id) => document.getElementById(id);

// Windows in controller updates: a few orbits of x₁ (P ≤ 10), a few sawtooth cycles of the
// motor neurons (T = P(2P+1) ≤ 171, amosii.md §2).
const CPG_WINDOW = 120;
const MOTOR_WINDOW = 400;
const GAIT_WINDOW = 300;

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
    const windowSteps = this.windowSteps;
    this.plot = new uPlot({
      ...this.size(),
      scales: {
        x: { time: false, range: (u, min, max) => [Math.max(0, max - windowSteps), Math.max(windowSteps, max)] },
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
    this.cpgPlot = new TimePlot($("plot-cpg"), { yLabel: "x₁", yRange: [0, 1], windowSteps: CPG_WINDOW, dashLaterSeries: true });
    this.motorPlot = new TimePlot($("plot-motor"), { yLabel: "command", yRange: [-1.05, 1.05], windowSteps: MOTOR_WINDOW });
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

  showLeg(leg) {
    this.motorLeg.value = leg;
    if (this.app.frame) this.render(this.app.frame);
  }

  render(f) {
    const h = this.app.history;
    const cpgs = describeCpgs(f);

    // Fig. 7: one series per CPG of the current network.
    this.cpgPlot.ensure(cpgs.map((c) => ({ label: cpgName(c, cpgs.length), colour: CPG_COLOURS[c.id % CPG_COLOURS.length] })));
    const i7 = h.firstIndexWithin(CPG_WINDOW);
    const steps7 = h.step.slice(i7);
    this.cpgPlot.setData([steps7, ...cpgs.map((_, k) => h.x1.slice(i7).map((row) => (row[k] ?? null)))]);

    // Fig. 9: TC, CTr, FTi commands of the chosen leg.
    const leg = this.motorLeg.value;
    const idx = legMotorIndices(leg);
    this.motorPlot.ensure([
      { label: `TC (${leg})`, colour: "#2563eb" },
      { label: `CTr (${leg})`, colour: "#e4572e" },
      { label: `FTi (${leg})`, colour: "#17a673" },
    ]);
    const i9 = h.firstIndexWithin(MOTOR_WINDOW);
    const motors = h.motors.slice(i9);
    this.motorPlot.setData([h.step.slice(i9), ...["TC", "CTr", "FTi"].map((j) => motors.map((m) => (m ? m[idx[j]] : null)))]);

    this.renderGait(h, f);
    this.renderTrajectory(h, f);
    // design.md: what a backend cannot measure it says; so does the page.
    $("joints-source").textContent = f.joints_measured ? "measured joint angles" : "commanded joint angles (the robot reports none)";
  }

  renderGait(h, f) {
    const source = this.gaitSource.value;
    const n = h.step.length;
    const last = n ? h.step[n - 1] : 0;
    const first = last - GAIT_WINDOW + 1;
    // One column per controller update; an update without a frame repeats the one before.
    const rows = LEGS.map((leg) => ({ label: leg, stance: new Array(GAIT_WINDOW).fill(undefined) }));
    let j = h.firstIndexWithin(GAIT_WINDOW + 1);
    for (let s = Math.max(first, n ? h.step[j] : 0); s <= last; s++) {
      while (j + 1 < n && h.step[j + 1] <= s) j += 1;
      const sample = source === "swing" ? h.swing[j] : h.contacts[j];
      rows.forEach((row, k) => {
        row.stance[s - first] = sample ? (source === "swing" ? !sample[k] : !!sample[k]) : null;
      });
    }
    drawGaitDiagram(this.gait, rows, GAIT_WINDOW);
  }

  renderTrajectory(h, f) {
    const pose = f.pose;
    drawTrajectories(this.trajectory, [{ points: h.path, colour: "#2563eb" }], {
      current: pose && Number.isFinite(pose.x) ? pose : null,
      note: pose ? "" : "this backend does not measure the body pose",
    });
    const o = f.odometry || {};
    const fmt = (v, digits, unit) => (typeof v === "number" ? `${v.toFixed(digits)} ${unit}` : "—");
    $("odo-distance").textContent = fmt(o.distance_m, 2, "m");
    $("odo-distance").classList.toggle("arrived", !!o.arrived);
    const lateral = o.lateral_deviation_m;
    $("odo-lateral").textContent = typeof lateral !== "number" ? "—" : Math.abs(lateral) < 1 ? `${(lateral * 100).toFixed(1)} cm` : `${lateral.toFixed(2)} m`;
    $("odo-heading").textContent = fmt(o.heading_change_deg, 1, "°");
  }
}

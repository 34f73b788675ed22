// "Compensate damage" (docs/compensation.md): starts a search for CPG settings that walk the damaged robot
// straight again (POST /api/compensate, headless, in the background), shows its progress and
// best setting so far, offers Cancel and Apply, and when done draws the uncompensated and
// the compensated walk against the straight line.
//
// The search predicts a walk from the origin after the controller's warm-up. "Apply now"
// changes the setting while the robot walks on (not that walk); "Apply and walk again"
// applies it, resets (the reset warms the controller up under the new setting) and starts,
// and the panel then measures the live walk the way the search did: the lateral deviation
// where it has come the search's distance along the line, beside the prediction, its path
// drawn with the predicted ones.

import { drawTrajectories } from "./charts.js";
import { AFTER, BEFORE, PALETTE } from "./palette.js";
import { fixed, legDamage, LEGS, settingLabel } from "./model.js";
import { LiveWalk, showWalk } from "./livewalk.js";

const $ = (id) => document.getElementById(id);

// A small search that finishes in about a minute on two cores beside the live robot (measured
// for RH and LM locked: 8 trials in 56 s, lateral deviation 48 -> 5 cm): simulated annealing
// from the uncompensated setting on 2 m walks; benchmarks/bench_compensation.py has the full searches.
const DASHBOARD_SEARCH = { method: "sa", budget: 12 };
const POLL_MS = 700;
const ACTIVE = new Set(["queued", "running"]);

function centimetres(walk) {
  const dev = walk && walk.lateral_deviation_m;
  return typeof dev === "number" ? `${fixed(100 * dev, 1)} cm` : "did not arrive";
}

export class CompensatePanel {
  constructor(app) {
    this.app = app;
    this.job = null;
    // What the button asks for besides the live damage and grouping (tests shorten the walks).
    this.search = { ...DASHBOARD_SEARCH };
    this.start = $("comp-start");
    this.cancel = $("comp-cancel");
    this.apply = $("comp-apply");
    this.walk = $("comp-walk");
    this.canvas = $("comp-trajectory");
    // The live walk measured after "Apply and walk again": {distance, predicted, points, result}.
    this.live = null;
    this.start.addEventListener("click", () => this.run());
    this.cancel.addEventListener("click", () => this.stop());
    this.apply.addEventListener("click", () => this.applyBest());
    this.walk.addEventListener("click", () => this.applyAndWalk());
    new ResizeObserver(() => this.drawResult()).observe(this.canvas);
  }

  // Damaged legs of the live robot, from the latest frame.
  damaged(f) {
    return f ? LEGS.filter((leg) => legDamage(f.legs, leg)) : [];
  }

  render(f) {
    this.followLiveWalk(this.app.liveFrame);
    const legs = this.damaged(f);
    const busy = !!this.job && ACTIVE.has(this.job.status);
    this.start.disabled = !legs.length || busy;
    this.start.title = legs.length ? "" : "no leg is damaged";
    $("comp-hint").textContent = busy ? "searching…"
      : legs.length ? `${legs.join(", ")} damaged: search CPG periods that walk straight again`
      : "no leg is damaged: break one to compensate";
  }

  async run() {
    const cpgs = this.app.frame && this.app.frame.network === 6 ? 6 : 3;
    const created = await this.app.send("POST", "/api/compensate", { cpgs, ...this.search });
    if (!created) return;
    this.live = null;
    $("comp-live").hidden = true;
    this.job = { id: created.id, status: "queued", progress: 0, trials_done: 0, trials_total: 0, best: null, result: null };
    this.show();
    this.poll(created.url);
  }

  async poll(url) {
    const job = await this.app.api("GET", url).catch(() => null);
    if (job && this.job && job.id === this.job.id) {
      this.job = job;
      this.show();
      if (!ACTIVE.has(job.status)) return;
    }
    setTimeout(() => this.poll(url), POLL_MS);
  }

  async stop() {
    if (!this.job) return;
    const job = await this.app.send("DELETE", `/api/compensate/${this.job.id}`);
    if (job) { this.job = job; this.show(); }
  }

  async applyBest() {
    if (!this.job) return null;
    const job = await this.app.send("POST", `/api/compensate/${this.job.id}/apply`);
    if (job) {
      this.job = job;
      this.live = null;
      this.show();
      this.showLive("applied while walking: the robot walks on from where it was, so this is not the walk "
        + "the search predicted (that one starts at the origin after the warm-up: Apply and walk again)");
      this.app.toast(`applied ${settingLabel(job.best)}`);
    }
    return job;
  }

  async applyAndWalk() {
    if (!(await this.applyBest())) return;
    if (!(await this.app.send("POST", "/api/reset")) || !(await this.app.send("POST", "/api/start", undefined, "running"))) return;
    this.live = new LiveWalk(this.job.request.settings.distance_m || 2.0, this.job.result.after.lateral_deviation_m);
    this.showLive("live walk from the origin: starting…");
  }

  // Frames after the reset feed the live walk (livewalk.js), drawn with the predicted ones.
  followLiveWalk(f) {
    if (!this.live || !this.live.feed(f)) return;
    const { text, verdict } = this.live.describe();
    this.showLive(text, verdict);
    this.drawResult();
  }

  showLive(text, verdict = null) {
    showWalk($("comp-live"), text, verdict);
  }

  show() {
    const job = this.job;
    $("comp-job").hidden = !job;
    if (!job) return;
    const active = ACTIVE.has(job.status);
    const progress = $("comp-progress");
    progress.value = Math.round(100 * job.progress);
    // Searches stop when their budget of walks is spent or nothing better is left to try,
    // often before trials_total (the budget): say what was run.
    const trials = !job.trials_total ? "" : active ? ` · ${job.trials_done} of ${job.trials_total} walks`
      : ` · ${job.trials_done} walks run (budget ${job.trials_total})`;
    $("comp-status").textContent = `${job.status}${trials}${job.error ? ` · ${job.error.split("\n").filter(Boolean).pop()}` : ""}`;
    const best = job.best;
    $("comp-best").textContent = best
      ? `best${active ? " so far" : ""}: ${settingLabel(best)}${typeof best.cost === "number" ? ` (cost ${best.cost.toFixed(3)})` : ""}`
      : active ? "no full-length walk yet" : "";
    this.cancel.hidden = !active;
    this.apply.disabled = !(job.result && best);
    this.walk.disabled = this.apply.disabled;
    this.apply.textContent = job.applied ? "Applied ✓ (apply now again)" : "Apply now";
    this.start.disabled = active || !this.damaged(this.app.frame).length;
    this.drawResult();
  }

  drawResult() {
    const result = this.job && this.job.result;
    const walks = $("comp-walks");
    this.canvas.hidden = !result || !result.after || !result.after.path;
    walks.hidden = this.canvas.hidden;
    if (this.canvas.hidden) return;
    const { before, after } = result;
    walks.textContent = `lateral deviation uncompensated (${settingLabel(before.setting)}) ${centimetres(before)}, `
      + `compensated (${settingLabel(after.setting)}) ${centimetres(after)}`;
    const live = this.live && this.live.points.length ? [{ points: this.live.points, colour: PALETTE[0], label: "live walk from the origin" }] : [];
    drawTrajectories(this.canvas, [
      { points: before.path, colour: BEFORE, label: "uncompensated" },
      { points: after.path, colour: AFTER, label: "compensated (predicted)" },
      ...live,
    ], {
      referenceLengthM: this.job.request.settings.distance_m || 2.0,
      xLabel: "along the straight line (m)", yLabel: "lateral (m, left +)",
    });
  }
}

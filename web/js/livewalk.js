// A live walk from the origin measured the way the simulator's trials measure theirs
// (server/trajectory.py): the lateral deviation where the body has come `distance` along
// the straight line through the reset pose, interpolated between two frames. Used to put
// a live walk beside what a compensation search or an experiment predicted for it.

import { fixed } from "./model.js";

const cm = (m) => (typeof m === "number" ? `${fixed(100 * m, 1)} cm` : "did not arrive");

export class LiveWalk {
  // distance: m along the line; predicted: the lateral deviation there, m (+ left).
  constructor(distance, predicted) {
    this.distance = distance;
    this.predicted = predicted;
    this.points = [];     // [along, lateral] per frame, m
    this.result = null;   // the lateral deviation at `distance`, once there
    this.lastStep = null;
    this.fromOrigin = false;
  }

  // Take one live frame; true when it added to the walk.
  feed(f) {
    const o = f && f.odometry;
    if (this.result !== null || !o || f.step === this.lastStep) return false;
    if (!this.fromOrigin) {
      if (o.distance_m > 0.05) return false;  // a frame from before the reset
      this.fromOrigin = true;
    }
    const point = [o.distance_m, o.lateral_deviation_m];
    const before = this.points[this.points.length - 1];
    this.points.push(point);
    this.lastStep = f.step;
    if (point[0] >= this.distance && before) {
      const k = (this.distance - before[0]) / (point[0] - before[0] || 1);
      this.result = before[1] + k * (point[1] - before[1]);
    }
    return true;
  }

  // {text, verdict: null | ["held" | "missed", words]} for the page.
  describe(predictedAs = "predicted") {
    const at = `${Number(this.distance.toFixed(2))} m`;
    if (this.result === null) {
      const done = this.points.length ? this.points[this.points.length - 1][0] : 0;
      return { text: `live walk from the origin: ${fixed(Math.max(0, done), 2)} of ${at}…`, verdict: null };
    }
    const p = this.predicted;
    const held = typeof p === "number" && Math.abs(this.result - p) <= Math.max(0.05, 0.5 * Math.abs(p));
    return {
      text: `live walk from the origin: ${cm(this.result)} at ${at}, ${predictedAs} ${cm(p)}`,
      verdict: held ? ["held", "the prediction held"] : ["missed", "the live walk differs from the prediction"],
    };
  }
}

// Show a LiveWalk (or a plain text) in a status element.
export function showWalk(box, text, verdict = null) {
  box.hidden = false;
  box.textContent = `${text}${verdict ? " · " : ""}`;
  if (verdict) {
    const mark = document.createElement("span");
    mark.className = verdict[0];
    mark.textContent = verdict[1];
    box.append(mark);
  }
}

// The last frames as columns, for the plots. Cleared when the robot is reset (its step
// counter goes back), so every plot starts again with the robot.

const MAX_SAMPLES = 1200;
// The trajectory keeps the whole walk since reset, thinned to points at least this far apart.
const TRAJECTORY_MIN_STEP_M = 0.002;

export class FrameHistory {
  constructor() { this.clear(); }

  clear() {
    this.step = [];
    this.x1 = [];        // per sample: array of o1, one per CPG
    this.motors = [];    // per sample: 19 commands
    this.swing = [];     // per sample: 6 bools (commanded)
    this.contacts = [];  // per sample: 6 bools or null (measured)
    this.path = [];      // [x, y] in m, since reset
  }

  push(f) {
    const last = this.step.length ? this.step[this.step.length - 1] : -1;
    if (f.step < last) this.clear();
    else if (f.step === last) return;
    this.step.push(f.step);
    this.x1.push((f.cpgs || []).map((c) => (c.output ? c.output[0] : null)));
    this.motors.push(f.motors || null);
    this.swing.push(f.swing || null);
    this.contacts.push(f.contacts || null);
    if (this.step.length > MAX_SAMPLES) {
      for (const k of ["step", "x1", "motors", "swing", "contacts"]) this[k].shift();
    }
    const pose = f.pose;
    if (pose && Number.isFinite(pose.x) && Number.isFinite(pose.y)) {
      const p = this.path[this.path.length - 1];
      if (!p || Math.hypot(pose.x - p[0], pose.y - p[1]) >= TRAJECTORY_MIN_STEP_M) this.path.push([pose.x, pose.y]);
    }
  }

  // The path since reset as the server kept it (GET /api/trajectory): the walk before this
  // page opened. Frames append to it; frames already newer than it keep their last point.
  seedPath(trajectory) {
    const last = this.step.length ? this.step[this.step.length - 1] : null;
    const points = trajectory.points.slice();
    const newest = this.path[this.path.length - 1];
    if (newest && last > trajectory.step) points.push(newest);
    this.path = points;
  }

  // A copy that later frames do not change (frozen plots).
  copy() {
    const h = new FrameHistory();
    for (const k of ["step", "x1", "motors", "swing", "contacts", "path"]) h[k] = this[k].slice();
    return h;
  }

  // Index of the first sample within the last `steps` controller updates.
  firstIndexWithin(steps) {
    const n = this.step.length;
    if (!n) return 0;
    const from = this.step[n - 1] - steps;
    let i = n - 1;
    while (i > 0 && this.step[i - 1] > from) i -= 1;
    return i;
  }
}

// Replay of a recording through the Live view's panels (CPGs, legs, plots, trajectory, gait
// diagram) with play/pause, speed and a scrub bar. The recording is read in bounded pages
// (GET /api/recordings/{id}/frames) plus one thinned path (…/path), so a long recording never
// sits in the page at once. The live robot is untouched: the top bar (run control, e-stop)
// stays live, the live controls are inert until the replay is left, and the 3D view shows
// the replayed update as a translucent amber ghost beside the live robot.

import { FrameHistory } from "./history.js";

const $ = (id) => document.getElementById(id);

const PAGE_ROWS = 500;
// Pages held at once (LRU): 3000 rows at most, whatever the recording's length.
const KEEP_PAGES = 6;
// Rows before the shown one that the plots draw (the motor plot's window, plots.js).
const CONTEXT_ROWS = 400;
const SPEEDS = [0.25, 0.5, 1, 2, 4, 8];

export class Replay {
  constructor(app) {
    this.app = app;
    this.active = false;
    this.playing = false;
    this.pages = new Map();
    this.index = 0;
    this.rowSeconds = 0.05;
    this.seekCount = 0;
    this.bar = $("replay-bar");
    this.playButton = $("replay-play");
    this.speed = $("replay-speed");
    this.scrub = $("replay-scrub");
    for (const s of SPEEDS) this.speed.add(new Option(`${s}×`, String(s)));
    this.speed.value = "1";
    this.playButton.addEventListener("click", () => this.toggle());
    // Playing goes on from where the user scrubs to, at the speed now chosen.
    this.scrub.addEventListener("input", () => {
      this.clock = { wall: performance.now(), row: Number(this.scrub.value) };
      this.seek(Number(this.scrub.value));
    });
    this.speed.addEventListener("change", () => { this.clock = { wall: performance.now(), row: this.index }; });
    $("replay-exit").addEventListener("click", () => this.close());
  }

  async open(rec) {
    this.pause();
    const path = await this.app.api("GET", `/api/recordings/${rec.id}/path`).catch((err) => {
      this.app.toast(`recording ${rec.name || rec.id}: ${err.message}`, "error");
      return null;
    });
    if (!path) return;
    this.rec = rec;
    this.rows = rec.rows;
    this.path = path;
    this.pages.clear();
    this.active = true;
    this.bar.hidden = false;
    $("replay-name").textContent = `${rec.name || `recording ${rec.id}`} · ${rec.rows} updates`;
    this.scrub.max = String(Math.max(0, rec.rows - 1));
    document.body.dataset.replay = "on";
    for (const el of document.querySelectorAll("[data-live-only]")) el.inert = true;
    this.app.showLive();
    // The server drops a ghost not posed for 15 s (a page closed mid-replay): keep it posed.
    this.keepGhost = setInterval(() => this.showIn3d(), 5000);
    await this.seek(0);
  }

  close() {
    this.pause();
    this.active = false;
    clearInterval(this.keepGhost);
    if (this.has3d()) this.app.api("DELETE", "/api/view3d/replay").catch(() => null);
    this.bar.hidden = true;
    this.pages.clear();
    delete document.body.dataset.replay;
    for (const el of document.querySelectorAll("[data-live-only]")) el.inert = false;
    this.app.history = this.app.liveHistory;
    this.app.frame = this.app.liveFrame;
    if (this.app.frame) this.app.renderFrame();
  }

  page(k) {
    let frames = this.pages.get(k);
    if (!frames) {
      frames = this.app.api("GET", `/api/recordings/${this.rec.id}/frames?start=${k * PAGE_ROWS}&count=${PAGE_ROWS}`)
        .then((page) => page.frames);
      frames.catch(() => this.pages.delete(k));
    }
    this.pages.delete(k);
    this.pages.set(k, frames);
    while (this.pages.size > KEEP_PAGES) this.pages.delete(this.pages.keys().next().value);
    return frames;
  }

  async framesUpTo(i) {
    const from = Math.max(0, i - CONTEXT_ROWS);
    const pages = [];
    for (let k = Math.floor(from / PAGE_ROWS); k <= Math.floor(i / PAGE_ROWS); k++) pages.push(this.page(k));
    return (await Promise.all(pages)).flat().filter((f) => f.row >= from && f.row <= i);
  }

  // The path from the last reset at or before row i up to row i.
  pathUpTo(i, frame) {
    const start = Math.max(0, ...this.path.resets.filter((r) => r <= i));
    const points = this.path.points.filter(([row]) => row >= start && row <= i).map(([, x, y]) => [x, y]);
    if (frame.pose) points.push([frame.pose.x, frame.pose.y]);
    return points;
  }

  // Show row i in every panel (the newest of overlapping seeks wins).
  async seek(i) {
    if (!this.active) return;
    i = Math.min(Math.max(0, Math.round(i)), this.rows - 1);
    const mine = ++this.seekCount;
    let frames;
    try {
      frames = await this.framesUpTo(i);
    } catch (err) {
      this.app.toast(`replay: ${err.message}`, "error");
      this.pause();
      return;
    }
    if (mine !== this.seekCount || !this.active || !frames.length) return;
    const history = new FrameHistory();
    for (const f of frames) history.push(f);
    const frame = frames[frames.length - 1];
    history.path = this.pathUpTo(i, frame);
    if (frames.length > 1 && frame.t > frames[0].t) this.rowSeconds = (frame.t - frames[0].t) / (frames.length - 1);
    this.index = i;
    this.app.history = history;
    this.app.frame = frame;
    this.app.renderFrame();
    this.showIn3d();
    this.scrub.value = String(i);
    $("replay-pos").textContent = `robot time ${frame.t.toFixed(1)} s · update ${frame.step} · row ${i + 1} of ${this.rows}`;
    const next = Math.floor(i / PAGE_ROWS) + 1;
    if (i % PAGE_ROWS > PAGE_ROWS - CONTEXT_ROWS / 2 && next * PAGE_ROWS < this.rows) this.page(next);  // read ahead
  }

  has3d() { return !!this.app.config && this.app.config.viser_port !== null; }

  // The 3D view shows the replayed update as a ghost robot (PUT /api/view3d/replay): one
  // request in flight at a time, the newest row next.
  showIn3d() {
    if (!this.active || !this.has3d()) return;
    this.ghostRow = this.index;
    if (this.ghostBusy) return;
    this.ghostBusy = true;
    const row = this.ghostRow;
    this.app.api("PUT", "/api/view3d/replay", { recording: this.rec.id, row }).catch(() => null).finally(() => {
      this.ghostBusy = false;
      if (this.ghostRow !== row) this.showIn3d();
    });
  }

  toggle() { if (this.playing) this.pause(); else this.play(); }

  play() {
    if (!this.active) return;
    if (this.index >= this.rows - 1) this.seek(0);
    this.playing = true;
    this.playButton.textContent = "❚❚ Pause";
    this.playButton.setAttribute("aria-label", "Pause the recording");
    this.playButton.setAttribute("aria-pressed", "true");
    this.clock = { wall: performance.now(), row: this.index };
    this.tick();
  }

  pause() {
    this.playing = false;
    this.playButton.textContent = "▶ Play";
    this.playButton.setAttribute("aria-label", "Play the recording");
    this.playButton.setAttribute("aria-pressed", "false");
  }

  // Rows advance with the wall clock times the speed (the recording's own rate: its t).
  tick() {
    requestAnimationFrame(async () => {
      if (!this.playing) return;
      const elapsed = (performance.now() - this.clock.wall) / 1000;
      const row = Math.min(this.rows - 1, this.clock.row + Math.floor(elapsed * Number(this.speed.value) / this.rowSeconds));
      if (row !== this.index && !this.seeking) {
        this.seeking = true;
        await this.seek(row);
        this.seeking = false;
      }
      if (this.index >= this.rows - 1) this.pause();
      else this.tick();
    });
  }
}

// Keyboard shortcuts besides the e-stop (Space / Escape, run.js, always first): the keys a
// MuJoCo viewer or Foxglove user reaches for, listed in the "?" overlay. None acts while a
// text field, select or slider has the focus (their keys are theirs), nor with Ctrl/Alt/Meta.

import { isTextEntry } from "./run.js";

const $ = (id) => document.getElementById(id);

export class Shortcuts {
  constructor(app) {
    this.app = app;
    this.overlay = $("help");
    this.keys = [
      { keys: ["Space", "Esc"], what: "e-stop: stop all motion, hold the posture (everywhere; Esc in text fields too)" },
      { keys: ["P"], what: "start or pause the robot", key: "p", run: () => this.startOrPause() },
      { keys: ["Backspace"], what: "reset: robot back to the origin, settings kept", key: "Backspace", run: () => app.send("POST", "/api/reset") },
      { keys: ["F"], what: "freeze or resume the plots and the gait diagram", key: "f", run: () => app.plots.toggleFreeze() },
      { keys: ["C"], what: "3D view: camera follows the robot, on or off", key: "c", run: () => $("viser-follow").hidden || $("viser-follow").click() },
      { keys: ["K"], what: "replay: play or pause", key: "k", run: () => app.replay.active && app.replay.toggle() },
      { keys: ["←", "→"], what: "replay: one update back or on (with Shift: twenty)", key: "Arrow", run: (e) => this.stepReplay(e) },
      { keys: ["?"], what: "this list (Esc stops the robot and closes it)", key: "?", run: () => this.toggle() },
    ];
    const table = $("help-keys");
    for (const k of this.keys) {
      const row = table.insertRow();
      row.insertCell().append(...k.keys.flatMap((key, i) => [i ? " / " : "", Object.assign(document.createElement("kbd"), { textContent: key })]));
      row.insertCell().textContent = k.what;
    }
    $("help-open").addEventListener("click", () => this.toggle(true));
    $("help-close").addEventListener("click", () => this.toggle(false));
    this.overlay.addEventListener("click", (e) => { if (e.target === this.overlay) this.toggle(false); });
    document.addEventListener("keydown", (e) => this.onKey(e));
  }

  onKey(e) {
    if (e.key === "Escape") { this.toggle(false); return; }
    const el = document.activeElement;
    if (e.ctrlKey || e.altKey || e.metaKey || e.repeat && e.key !== "ArrowLeft" && e.key !== "ArrowRight") return;
    if (isTextEntry(el) || (el && el.getAttribute("role") === "tab")) return;
    const key = e.key.startsWith("Arrow") && (e.key === "ArrowLeft" || e.key === "ArrowRight") ? "Arrow" : e.key.length === 1 ? e.key.toLowerCase() : e.key;
    const shortcut = this.keys.find((k) => k.key === key);
    if (!shortcut) return;
    if (shortcut.key === "Arrow" && !this.app.replay.active) return;
    e.preventDefault();
    shortcut.run(e);
  }

  toggle(open = this.overlay.hidden) {
    this.overlay.hidden = !open;
    if (open) $("help-close").focus();
  }

  startOrPause() {
    const f = this.app.liveFrame;
    if (!f) return;
    if (f.estop) this.app.toast("Clear the e-stop first (the button beside STOP).", "error");
    else if (f.running) this.app.send("POST", "/api/pause", undefined, "running");
    else this.app.send("POST", "/api/start", undefined, "running");
  }

  stepReplay(e) {
    const by = (e.key === "ArrowLeft" ? -1 : 1) * (e.shiftKey ? 20 : 1);
    this.app.replay.pause();
    this.app.replay.seek(this.app.replay.index + by);
  }
}

// Top bar: start / pause / reset, speed, drive direction, robot clock, and the e-stop.
// The e-stop is bound to Space and Escape everywhere except inside text fields and selects
// (where those keys have their own meaning); there, Escape still stops.

const $ = (id) => document.getElementById(id);

const SPEEDS = [0.25, 0.5, 1, 2, 4];

export function isTextEntry(el) {
  if (!el) return false;
  if (el.tagName === "SELECT" || el.tagName === "TEXTAREA") return true;
  return el.tagName === "INPUT" && !["button", "submit", "checkbox", "radio"].includes(el.type);
}

// The loop's jitter (p99) against its period: amber over 10 %, red over 50 % (unpaced: no period).
export function jitterLevel(loop) {
  if (!loop.target_hz) return "ok";
  const share = loop.jitter_ms_p99 / (1000 / loop.target_hz);
  return share > 0.5 ? "bad" : share > 0.1 ? "warn" : "ok";
}

export class RunControls {
  constructor(app) {
    this.app = app;
    this.start = $("run-start");
    this.pause = $("run-pause");
    this.reset = $("run-reset");
    this.estop = $("estop");
    this.estopClear = $("estop-clear");
    this.speed = $("run-speed");
    this.driveButtons = [...document.querySelectorAll(".drive [data-direction]")];

    this.start.addEventListener("click", () => app.send("POST", "/api/start", undefined, "running"));
    this.pause.addEventListener("click", () => app.send("POST", "/api/pause", undefined, "running"));
    this.reset.addEventListener("click", () => app.send("POST", "/api/reset"));
    this.estop.addEventListener("click", () => this.engageEstop());
    this.estopClear.addEventListener("click", () => app.send("DELETE", "/api/estop", undefined, "estop").then(() => this.estop.focus()));

    for (const s of SPEEDS) this.speed.add(new Option(`${s}×`, String(s)));
    this.speed.add(new Option("max", "max"));
    this.speed.disabled = true;
    this.speed.addEventListener("change", () => {
      const speed = this.speed.value === "max" ? null : Number(this.speed.value);
      app.send("PUT", "/api/speed", { speed }, "speed");
    });

    for (const b of this.driveButtons) {
      b.addEventListener("click", () => {
        this.showDrive(b.dataset.direction);
        app.send("PUT", "/api/drive", { direction: b.dataset.direction }, "drive");
      });
    }

    // keydown for the action; keyup is swallowed too so a focused button is not also clicked.
    document.addEventListener("keydown", (e) => {
      const isStopKey = e.key === "Escape" || (e.key === " " && !isTextEntry(document.activeElement));
      if (!isStopKey || e.ctrlKey || e.altKey || e.metaKey) return;
      e.preventDefault();
      if (!e.repeat) this.engageEstop();
    }, true);
    document.addEventListener("keyup", (e) => {
      if (e.key === " " && !isTextEntry(document.activeElement)) e.preventDefault();
    }, true);
  }

  // The speed is the simulator's wall-clock factor (null = as fast as possible); it can be
  // changed only where the server offers PUT /api/speed, otherwise it is shown read-only.
  onConfig(config) {
    const paths = (this.app.openapi && this.app.openapi.paths) || {};
    const settable = !!(paths["/api/speed"] && paths["/api/speed"].put);
    this.speed.disabled = !settable;
    this.speed.title = settable ? "Simulation speed (real-time factor)" : "Set by the server's --speed; this server cannot change it live";
    this.showSpeed(config.speed);
  }

  showSpeed(speed) {
    const value = speed === null || speed === undefined ? "max" : String(speed);
    if (![...this.speed.options].some((o) => o.value === value)) this.speed.add(new Option(`${value}×`, value));
    this.speed.value = value;
  }

  // Over the open socket and over REST at once: whichever arrives first stops the robot
  // (the e-stop is latched, a second request changes nothing).
  engageEstop() {
    this.estop.setAttribute("aria-pressed", "true");
    this.app.telemetry.send({ cmd: "estop" });
    this.app.send("POST", "/api/estop", undefined, "estop");
  }

  showDrive(direction) {
    for (const b of this.driveButtons) b.setAttribute("aria-checked", String(b.dataset.direction === direction));
  }

  render(f) {
    const p = this.app.pending;
    if (!p.isHeld("running")) {
      // A latched e-stop refuses Start: say so on the button instead of in a refusal.
      this.start.disabled = !!f.running || !!f.estop;
      this.start.title = f.estop ? "Clear the e-stop first" : "Start walking";
      this.pause.disabled = !f.running;
    }
    if (!p.isHeld("estop")) {
      this.estop.setAttribute("aria-pressed", String(!!f.estop));
      this.estopClear.hidden = !f.estop;
      $("estop-banner").hidden = !f.estop;
    }
    if (!p.isHeld("drive")) this.showDrive(f.drive);
    const clock = $("clock-t");
    clock.textContent = `robot time ${f.t.toFixed(1)} s · update ${f.step}${f.estop ? " · e-stop" : f.running ? "" : " · paused"}`;
    clock.title = "robot time: simulated seconds walked since the last reset, standing still while paused or e-stopped " +
      "(on the real robot: wall time since the last reset); update: controller updates since the last reset";
    const loop = f.loop;
    if (loop) {
      const target = loop.target_hz === null ? "unpaced" : `${loop.target_hz.toFixed(0)} Hz`;
      const el = $("clock-loop");
      el.textContent = `loop ${loop.rate_hz.toFixed(1)} Hz / ${target} · jitter p99 ${loop.jitter_ms_p99.toFixed(1)} ms`;
      el.dataset.level = jitterLevel(loop);
      el.title = el.dataset.level === "ok" ? "" : `the loop's timing jitter (p99) is over ${el.dataset.level === "bad" ? "half" : "a tenth"} of its period`;
    }
  }
}

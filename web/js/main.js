// Dashboard entry point: one telemetry connection, a short history of frames, and the panels
// that draw them. Panels only read frames and send REST requests; none keeps its own truth.

import { api, savedToken, Telemetry } from "./api.js";
import { PendingEdits } from "./model.js";
import { FrameHistory } from "./history.js";
import { CpgPanel } from "./cpgs.js";
import { LegsPanel } from "./legs.js";
import { RunControls } from "./run.js";
import { LivePlots } from "./plots.js";
import { ExperimentsView } from "./experiments.js";
import { CompensatePanel } from "./compensate.js";
import { View3dPanel } from "./view3d.js";
import { Replay } from "./replay.js";
import { Shortcuts } from "./shortcuts.js";

const $ = (id) => document.getElementById(id);

function toast(message, kind = "info", ms = kind === "error" ? 6000 : 2500) {
  const el = document.createElement("div");
  el.className = `toast ${kind}`;
  el.textContent = message;
  $("toasts").append(el);
  setTimeout(() => el.remove(), ms);
}

const pending = new PendingEdits();

// What a request does, in the page's words, for its refusals (the REST call is for scripts).
const ACTIONS = [
  [/^\/api\/start$/, "Start"], [/^\/api\/pause$/, "Pause"], [/^\/api\/reset$/, "Reset"],
  [/^\/api\/estop$/, "E-stop"], [/^\/api\/network$/, "Network"], [/^\/api\/gait$/, "Gait preset"],
  [/^\/api\/drive$/, "Drive"], [/^\/api\/speed$/, "Speed"], [/^\/api\/cpgs\/(\d+)$/, (m) => `CPG${Number(m[1]) + 1}`],
  [/^\/api\/legs\/(\w+)\/damage$/, (m) => `Leg ${m[1]}`], [/^\/api\/compensate/, "Compensation"],
  [/^\/api\/experiments/, "Experiment"], [/^\/api\/recordings/, "Recording"], [/^\/api\/view3d/, "3D view"],
];
function actionName(path) {
  for (const [pattern, name] of ACTIONS) {
    const m = path.match(pattern);
    if (m) return typeof name === "function" ? name(m) : name;
  }
  return path;
}
// The server's refusals name the REST call that would help ("(DELETE /api/estop)"); the page
// has a button for it instead.
const REST_HINT = / ?\((GET|POST|PUT|PATCH|DELETE) \/api[^)]*\)/g;

// Send one mutation; while it is in flight the control named by `key` keeps the user's choice.
// A refusal is shown as a message and yields null: the next frame shows what really holds.
async function send(method, path, body, key) {
  if (key) pending.hold(key);
  try {
    return await api(method, path, body);
  } catch (err) {
    toast(`${actionName(path)}: ${err.message.replace(REST_HINT, "")}`, "error");
    return null;
  } finally {
    if (key) pending.release(key);
  }
}

// liveFrame, liveHistory: the latest telemetry frame (it carries everything the panels show)
// and the frames before it. frame, history: what the panels show, the live ones unless a
// recording is replayed (replay.js). config: /api/config.
const liveHistory = new FrameHistory();
const app = { api, send, toast, pending, liveHistory, history: liveHistory, liveFrame: null, frame: null, config: null };

app.plots = new LivePlots(app);
app.compensate = new CompensatePanel(app);
app.replay = new Replay(app);
// The top bar always shows the live robot; the other panels show app.frame.
const runControls = new RunControls(app);
app.runControls = runControls;
const framePanels = [new CpgPanel(app), new LegsPanel(app), app.plots, app.compensate];
const panels = [runControls, ...framePanels];
app.renderFrame = () => { for (const p of framePanels) p.render(app.frame); };
const experiments = new ExperimentsView(app);
app.experiments = experiments;
const view3d = new View3dPanel(app);
new Shortcuts(app);

function showConnection() {
  const el = $("connection");
  const state = el.dataset.state;
  // The simulator names its physics engine: the same walk differs between engines.
  const sim = app.config?.sim;
  const backend = !app.config ? "" : sim ? ` · ${app.config.backend} (${sim.engine})` : ` · ${app.config.backend}`;
  // The live robot's link, not a replayed one's: a lost link latches a pause on the server
  // until someone starts the robot again (docs/real-robot.md), so that is said until then.
  const live = app.liveFrame;
  const lost = !!live && live.connected === false;
  const latched = !!live && !lost && live.link_lost;
  const robot = lost ? " · robot not responding" : latched ? " · link was lost: paused until Start" : "";
  el.dataset.robot = lost ? "lost" : latched ? "latched" : "ok";
  el.querySelector(".label").textContent = {
    connecting: "connecting…",
    connected: `live${backend}${robot}`,
    disconnected: "disconnected · reconnecting…",
  }[state];
}

function setConnection(state) {
  $("connection").dataset.state = state;
  // While disconnected the panels show the last known state, dimmed.
  document.body.dataset.connection = state;
  showConnection();
  // After a (re)connect the server may be a new process: read its configuration again, and
  // the path walked since its last reset, so the trajectory plot shows the whole walk.
  if (state === "connected") {
    loadConfig();
    loadTrajectory();
  }
}

async function loadTrajectory() {
  try {
    liveHistory.seedPath(await api("GET", "/api/trajectory"));
  } catch { /* shown by the connection indicator */ }
}

async function loadConfig() {
  try {
    app.config = await api("GET", "/api/config");
    app.openapi = await api("GET", "/openapi.json");
  } catch {
    return;
  }
  for (const p of [...panels, experiments, view3d]) if (p.onConfig) p.onConfig(app.config);
  showConnection();
}

// Frames arrive at 20 Hz or more; draw at most once per animation frame.
let drawQueued = false;
function onFrame(frame) {
  const previous = app.liveFrame;
  app.liveFrame = frame;
  liveHistory.push(frame);
  if (!app.replay.active) app.frame = frame;
  if (previous && (previous.connected !== frame.connected || previous.link_lost !== frame.link_lost)) showConnection();
  if (!drawQueued) {
    drawQueued = true;
    requestAnimationFrame(() => {
      drawQueued = false;
      runControls.render(app.liveFrame);
      experiments.onLiveFrame(app.liveFrame);
      if (!app.replay.active) app.renderFrame();
    });
  }
}

function onMessage(msg) {
  if (msg && msg.type === "error") toast(`server: ${typeof msg.detail === "string" ? msg.detail : JSON.stringify(msg.detail)}`, "error");
}

function wsUrl() {
  const token = savedToken();
  const query = token ? `?token=${encodeURIComponent(token)}` : "";
  return `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws${query}`;
}
app.telemetry = new Telemetry(wsUrl, { onFrame, onMessage, onStatus: setConnection });

// Tabs: arrow keys move between them (WAI-ARIA tabs pattern).
const tabs = [$("tab-live"), $("tab-experiments")];
function selectTab(tab) {
  for (const t of tabs) {
    const selected = t === tab;
    t.setAttribute("aria-selected", String(selected));
    t.tabIndex = selected ? 0 : -1;
    $(t.getAttribute("aria-controls")).hidden = !selected;
  }
  if (tab.id === "tab-experiments") experiments.show();
  else experiments.hide();
  window.dispatchEvent(new Event("resize"));
}
app.showLive = () => selectTab(tabs[0]);
for (const t of tabs) {
  t.addEventListener("click", () => selectTab(t));
  t.addEventListener("keydown", (e) => {
    if (e.key !== "ArrowRight" && e.key !== "ArrowLeft") return;
    const next = tabs[(tabs.indexOf(t) + (e.key === "ArrowRight" ? 1 : tabs.length - 1)) % tabs.length];
    next.focus();
    selectTab(next);
  });
}

// For tests and the browser console: the page's live state, read-only by convention.
window.dashboard = app;

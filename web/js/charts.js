// Small canvas charts the paper uses and uPlot does not draw: top-view trajectories with the
// straight reference line (Fig. 10), bar charts of lateral deviation with the trials as dots
// (Figs. 12, 13), and the stance/swing gait diagram (Fig. 4).

import { fixed } from "./model.js";
import { STANCE } from "./palette.js";

const FONT = "11px system-ui, sans-serif";
const AXIS = "#6a7483";
const GRID = "#e6eaf0";

// Size the backing store to the element and the screen's pixel ratio; draw in CSS pixels.
export function setupCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, canvas.clientWidth), h = Math.max(1, canvas.clientHeight);
  if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
    canvas.width = Math.round(w * dpr);
    canvas.height = Math.round(h * dpr);
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  ctx.clearRect(0, 0, w, h);
  ctx.font = FONT;
  return { ctx, w, h };
}

export function niceStep(span, targetTicks) {
  const raw = span / Math.max(1, targetTicks);
  const mag = 10 ** Math.floor(Math.log10(raw));
  for (const m of [1, 2, 2.5, 5, 10]) if (raw <= m * mag) return m * mag;
  return 10 * mag;
}

function formatTick(v, step) {
  return fixed(v, Math.max(0, -Math.floor(Math.log10(step) + 1e-9)));
}

// traces: [{points: [[x, y], ...] in m, colour, label}]; current: {x, y, yaw} or null.
// x (forward at reset) to the right, y (left) up, equal scale on both axes.
export function drawTrajectories(canvas, traces, {
  current = null, referenceLengthM = 2.0, xLabel = "x (m, forward at reset)", yLabel = "y (m, left)", note = "",
} = {}) {
  const { ctx, w, h } = setupCanvas(canvas);
  // r and t leave room for the heading arrow (11 px) at the edge of the data.
  const pad = { l: 44, r: 22, t: 16, b: 30 };
  let xmin = -0.1, xmax = referenceLengthM, ymin = -0.3, ymax = 0.3;
  for (const tr of traces) for (const [x, y] of tr.points) {
    xmin = Math.min(xmin, x); xmax = Math.max(xmax, x); ymin = Math.min(ymin, y); ymax = Math.max(ymax, y);
  }
  if (current) { xmin = Math.min(xmin, current.x); xmax = Math.max(xmax, current.x); ymin = Math.min(ymin, current.y); ymax = Math.max(ymax, current.y); }
  const pw = w - pad.l - pad.r, ph = h - pad.t - pad.b;
  // One scale for both axes so a curve looks as curved as it is.
  const scale = Math.min(pw / (xmax - xmin) / 1.05, ph / (ymax - ymin) / 1.1);
  const cx = (xmin + xmax) / 2, cy = (ymin + ymax) / 2;
  const X = (x) => pad.l + pw / 2 + (x - cx) * scale;
  const Y = (y) => pad.t + ph / 2 - (y - cy) * scale;

  const step = niceStep(Math.max(pw, ph) / scale, 8);
  ctx.strokeStyle = GRID; ctx.fillStyle = AXIS; ctx.lineWidth = 1;
  const x0 = cx - pw / 2 / scale, x1 = cx + pw / 2 / scale, y0 = cy - ph / 2 / scale, y1 = cy + ph / 2 / scale;
  ctx.textAlign = "center"; ctx.textBaseline = "top";
  for (let v = Math.ceil(x0 / step) * step; v <= x1; v += step) {
    ctx.beginPath(); ctx.moveTo(X(v), pad.t); ctx.lineTo(X(v), pad.t + ph); ctx.stroke();
    ctx.fillText(formatTick(v, step), X(v), pad.t + ph + 4);
  }
  ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (let v = Math.ceil(y0 / step) * step; v <= y1; v += step) {
    ctx.beginPath(); ctx.moveTo(pad.l, Y(v)); ctx.lineTo(pad.l + pw, Y(v)); ctx.stroke();
    ctx.fillText(formatTick(v, step), pad.l - 4, Y(v));
  }
  ctx.textAlign = "center"; ctx.textBaseline = "alphabetic";
  ctx.fillText(xLabel, pad.l + pw / 2, h - 2);
  ctx.save(); ctx.translate(11, pad.t + ph / 2); ctx.rotate(-Math.PI / 2); ctx.fillText(yLabel, 0, 0); ctx.restore();

  // The straight line the robot should follow: along its heading at reset.
  ctx.strokeStyle = "#1d2430"; ctx.setLineDash([6, 4]); ctx.lineWidth = 1.2;
  ctx.beginPath(); ctx.moveTo(X(0), Y(0)); ctx.lineTo(X(referenceLengthM), Y(0)); ctx.stroke();
  ctx.setLineDash([]);
  ctx.beginPath(); ctx.arc(X(referenceLengthM), Y(0), 4, 0, 2 * Math.PI); ctx.stroke();

  for (const tr of traces) {
    if (!tr.points.length) continue;
    ctx.strokeStyle = tr.colour; ctx.lineWidth = 2;
    ctx.beginPath();
    tr.points.forEach(([x, y], i) => (i ? ctx.lineTo(X(x), Y(y)) : ctx.moveTo(X(x), Y(y))));
    ctx.stroke();
  }
  if (current) {
    const px = X(current.x), py = Y(current.y), a = current.yaw || 0;
    ctx.fillStyle = "#1d2430";
    ctx.beginPath();
    ctx.moveTo(px + 11 * Math.cos(a), py - 11 * Math.sin(a));
    ctx.lineTo(px + 6 * Math.cos(a + 2.5), py - 6 * Math.sin(a + 2.5));
    ctx.lineTo(px + 6 * Math.cos(a - 2.5), py - 6 * Math.sin(a - 2.5));
    ctx.closePath(); ctx.fill();
  }
  if (note) {
    ctx.fillStyle = AXIS; ctx.textAlign = "center"; ctx.textBaseline = "middle";
    ctx.fillText(note, pad.l + pw / 2, pad.t + ph / 3);
  }
  const labelled = traces.filter((t) => t.label);
  labelled.forEach((tr, i) => {
    ctx.fillStyle = tr.colour; ctx.fillRect(pad.l + 8, pad.t + 6 + i * 15, 12, 3);
    ctx.fillStyle = "#1d2430"; ctx.textAlign = "left"; ctx.textBaseline = "middle";
    ctx.fillText(tr.label, pad.l + 24, pad.t + 8 + i * 15);
  });
}

// groups: [{label, colour, values: [number], failed: count}] → mean bar, trials as dots,
// the mean printed above the bar (as in the paper); failed trials noted under the label.
export function drawBars(canvas, groups, { yLabel = "lateral deviation (cm)" } = {}) {
  const { ctx, w, h } = setupCanvas(canvas);
  const pad = { l: 48, r: 12, t: 18, b: 44 };
  const pw = w - pad.l - pad.r, ph = h - pad.t - pad.b;
  let vmax = 1;
  for (const g of groups) for (const v of g.values) vmax = Math.max(vmax, v);
  const step = niceStep(vmax * 1.15, 5);
  const top = Math.ceil((vmax * 1.15) / step) * step;
  const Y = (v) => pad.t + ph - (v / top) * ph;
  ctx.strokeStyle = GRID; ctx.fillStyle = AXIS; ctx.textAlign = "right"; ctx.textBaseline = "middle";
  for (let v = 0; v <= top + 1e-9; v += step) {
    ctx.beginPath(); ctx.moveTo(pad.l, Y(v)); ctx.lineTo(pad.l + pw, Y(v)); ctx.stroke();
    ctx.fillText(formatTick(v, step), pad.l - 4, Y(v));
  }
  ctx.save(); ctx.translate(12, pad.t + ph / 2); ctx.rotate(-Math.PI / 2); ctx.textAlign = "center"; ctx.fillText(yLabel, 0, 0); ctx.restore();
  const slot = pw / Math.max(1, groups.length);
  groups.forEach((g, i) => {
    const cx = pad.l + slot * (i + 0.5), bw = Math.min(70, slot * 0.55);
    ctx.textAlign = "center";
    if (g.values.length) {
      const mean = g.values.reduce((a, b) => a + b, 0) / g.values.length;
      ctx.fillStyle = g.colour; ctx.globalAlpha = 0.8;
      ctx.fillRect(cx - bw / 2, Y(mean), bw, Y(0) - Y(mean));
      ctx.globalAlpha = 1;
      // The mean above the bar (as in the paper) and above every trial's dot.
      ctx.fillStyle = "#1d2430"; ctx.textBaseline = "bottom"; ctx.font = "bold 12px system-ui, sans-serif";
      ctx.fillText(fixed(mean, 1), cx, Y(Math.max(mean, ...g.values)) - 5);
      ctx.font = FONT;
      ctx.fillStyle = "#1d2430";
      g.values.forEach((v, k) => {
        const dx = (k - (g.values.length - 1) / 2) * Math.min(9, bw / Math.max(1, g.values.length));
        ctx.beginPath(); ctx.arc(cx + dx, Y(v), 3, 0, 2 * Math.PI); ctx.fill();
      });
    }
    ctx.fillStyle = "#1d2430"; ctx.textBaseline = "top";
    ctx.fillText(g.label, cx, pad.t + ph + 5);
    if (g.failed) {
      ctx.fillStyle = "#dc2626";
      ctx.fillText(`${g.failed} did not arrive`, cx, pad.t + ph + 19);
      if (!g.values.length) { ctx.textBaseline = "bottom"; ctx.fillText("failed", cx, Y(0) - 3); }
    }
  });
  ctx.strokeStyle = AXIS; ctx.beginPath(); ctx.moveTo(pad.l, Y(0)); ctx.lineTo(pad.l + pw, Y(0)); ctx.stroke();
}

// rows: [{label, stance: [true | false | null | undefined]}], one column per controller
// update, newest right. Stance filled as in the paper's Fig. 4, swing white, null (not
// measured by this backend) grey, undefined (before the page's first frame) left empty.
const GAIT_FILL = { true: STANCE, null: "#c3cad4" };
export function drawGaitDiagram(canvas, rows, columns) {
  const { ctx, w, h } = setupCanvas(canvas);
  const pad = { l: 34, r: 8, t: 4, b: 22 };
  const pw = w - pad.l - pad.r, ph = h - pad.t - pad.b;
  const rowH = ph / rows.length, colW = pw / columns;
  rows.forEach((row, r) => {
    const y = pad.t + r * rowH;
    ctx.fillStyle = "#1d2430"; ctx.textAlign = "right"; ctx.textBaseline = "middle";
    ctx.fillText(row.label, pad.l - 6, y + rowH / 2);
    ctx.strokeStyle = GRID; ctx.strokeRect(pad.l, y + 1, pw, rowH - 2);
    // Runs of equal values as one rectangle each: crisp edges, few draw calls.
    let start = 0;
    for (let i = 1; i <= row.stance.length; i++) {
      if (i < row.stance.length && row.stance[i] === row.stance[start]) continue;
      const fill = GAIT_FILL[String(row.stance[start])];
      if (fill) {
        ctx.fillStyle = fill;
        ctx.fillRect(pad.l + start * colW, y + 2, (i - start) * colW, rowH - 4);
      }
      start = i;
    }
  });
  ctx.fillStyle = AXIS; ctx.textAlign = "right"; ctx.textBaseline = "top";
  ctx.fillText(pw > 360 ? `last ${columns} controller updates → now` : `${columns} updates → now`, pad.l + pw, pad.t + ph + 5);
  ctx.textAlign = "left";
  ctx.fillStyle = STANCE; ctx.fillRect(pad.l, pad.t + ph + 7, 10, 8);
  ctx.fillStyle = AXIS; ctx.fillText("stance", pad.l + 13, pad.t + ph + 5);
  ctx.strokeStyle = AXIS; ctx.strokeRect(pad.l + 60, pad.t + ph + 7, 10, 8);
  ctx.fillText("swing", pad.l + 73, pad.t + ph + 5);
}

// Names shared by the panels. Leg and motor order follow controller/layout.py (amosii.md §6).

import { PALETTE } from "./palette.js";

export const LEGS = ["RF", "RM", "RH", "LF", "LM", "LH"];
export const LEG_TITLES = {
  RF: "right front", RM: "right middle", RH: "right hind",
  LF: "left front", LM: "left middle", LH: "left hind",
};
// The paper's names (R1 = RF ...) in brackets, so the plots can be read against its figures.
export const LEG_PAPER_NAMES = { RF: "R1", RM: "R2", RH: "R3", LF: "L1", LM: "L2", LH: "L3" };

// Motor vector: TC block 0..5, CTr block 6..11, FTi block 12..17, BJ 18.
export function legMotorIndices(leg) {
  const i = LEGS.indexOf(leg);
  return { TC: i, CTr: 6 + i, FTi: 12 + i };
}

// One colour per CPG, from the palette the server's figures use too.
export const CPG_COLOURS = PALETTE.slice(0, 6);

// amosii.md §1/§4: the five stabilised periods and the gaits they give; null = no control.
export const GAITS = [
  { gait: "slow_wave", period: 9, label: "slow wave" },
  { gait: "fast_wave", period: 8, label: "fast wave" },
  { gait: "transition", period: 6, label: "transition" },
  { gait: "tetrapod", period: 5, label: "tetrapod" },
  { gait: "tripod", period: 4, label: "tripod" },
  { gait: "chaos", period: null, label: "chaos" },
];

export function periodLabel(period) {
  if (period === null || period === undefined) return "chaos (no control)";
  const g = GAITS.find((x) => x.period === period);
  return g ? `${period} · ${g.label}` : `${period} · no stable gait`;
}

export const DAMAGE_MODES = {
  ctr_locked: "CTr locked",
  lifted: "lifted",
  unpowered: "unpowered",
};

// v.toFixed(digits) without a negative zero: -0.001 to 2 digits is "0.00", not "−0.00".
export function fixed(v, digits) {
  const text = v.toFixed(digits);
  return Number(text) === 0 ? (0).toFixed(digits) : text;
}

// A CPG setting in words: "front 4 · middle synced · hind 8" (3 CPGs; per leg for 6, the
// period alone for 1). setting: {periods, synchronized} (synchronized[0], the master's, unused).
export function settingLabel(setting) {
  const n = setting.periods.length;
  const names = n === 3 ? ["front", "middle", "hind"] : n === 6 ? LEGS : ["all legs"];
  return setting.periods.map((p, i) => `${names[i]} ${i && setting.synchronized[i] ? "synced" : p ?? "chaos"}`).join(" · ");
}

// Legs of each CPG in the groupings of amosii.md §5: 1 CPG all legs; 3 CPGs front, middle,
// hind pair (CPG1 = master = front); 6 CPGs one per leg in LEGS order (master = RF).
function groupLegs(n, id) {
  if (n === 1) return [...LEGS];
  if (n === 3) return LEGS.filter((leg) => leg[1] === "FMH"[id]);
  return [LEGS[id]];
}

// Frames carry the fast-changing CPG fields only; role and legs follow from the grouping
// rule of the network (amosii.md §4: CPG 0 is the master).
export function describeCpgs(frame) {
  const cpgs = frame.cpgs || [];
  return cpgs.map((c) => ({ ...c, role: c.id === 0 ? "master" : "client", legs: groupLegs(cpgs.length, c.id) }));
}

export function legOwners(cpgs) {
  const owners = {};
  for (const c of cpgs) for (const leg of c.legs) owners[leg] = c.id;
  return owners;
}

// A frame gives a leg's damage as the mode or null; /api/state as {damage, contact}.
export function legDamage(legs, leg) {
  const d = legs ? legs[leg] : null;
  return d && typeof d === "object" ? d.damage : d || null;
}

export function cpgName(cpg, n) {
  if (n === 3) return `CPG${cpg.id + 1} · ${{ F: "front", M: "middle", H: "hind" }[cpg.legs[0][1]]}`;
  if (n === 6) return `CPG${cpg.id + 1} · ${cpg.legs[0]}`;
  return `CPG${cpg.id + 1}`;
}

// A control being changed by this page is not overwritten by frames until the server has
// answered and one more frame round-trip has passed: no flicker back to the old value.
export class PendingEdits {
  constructor() { this.until = new Map(); }
  hold(key) { this.until.set(key, Infinity); }
  release(key, afterMs = 400) { this.until.set(key, performance.now() + afterMs); }
  isHeld(key) {
    const t = this.until.get(key);
    if (t === undefined) return false;
    if (performance.now() < t) return true;
    this.until.delete(key);
    return false;
  }
}

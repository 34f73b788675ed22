// Legs panel: a top view of the body (front up, so the robot's right is on the right) with
// six leg buttons. A leg shows its CPG's colour, whether its foot is on the ground, and
// its damage; a selected leg can be broken in one of the backend's modes or repaired.

import { LEGS, LEG_TITLES, LEG_PAPER_NAMES, DAMAGE_MODES, CPG_COLOURS, legOwners, legDamage, describeCpgs } from "./model.js";

const $ = (id) => document.getElementById(id);
const SVG = "http://www.w3.org/2000/svg";

// Screen positions (viewBox units): leg roots along the body at the AMOSII proportions
// (amosii.md §7: roots at x = +0.175, +0.025, −0.165 m), feet splayed like the robot's.
const ROOT_Y = { F: -72, M: -10, H: 66 };
const FOOT = { F: [108, -118], M: [118, -10], H: [108, 106] };
const BODY_HALF_WIDTH = 18;

function el(name, attrs) {
  const e = document.createElementNS(SVG, name);
  for (const [k, v] of Object.entries(attrs)) e.setAttribute(k, v);
  return e;
}

export class LegsPanel {
  constructor(app) {
    this.app = app;
    this.svg = $("legs-svg");
    this.selected = null;
    this.views = {};
    this.modeButtons = [...document.querySelectorAll(".damage-modes [data-mode]")];
    this.draw();
    for (const b of this.modeButtons) {
      b.addEventListener("click", () => this.setDamage(this.selected, b.dataset.mode || null));
    }
  }

  draw() {
    this.svg.append(el("rect", { class: "body", x: -BODY_HALF_WIDTH, y: -100, width: 2 * BODY_HALF_WIDTH, height: 195, rx: 10 }));
    const arrow = el("text", { class: "front", x: 0, y: -108 });
    arrow.textContent = "▲ front";
    this.svg.append(arrow);
    for (const leg of LEGS) {
      const side = leg[0] === "R" ? 1 : -1;
      const pair = leg[1];
      const x0 = side * BODY_HALF_WIDTH, y0 = ROOT_Y[pair];
      const [fx, fy] = FOOT[pair];
      const x1 = side * fx, y1 = fy;
      const g = el("g", { class: "leg", tabindex: "0", role: "button", "data-leg": leg });
      g.append(
        el("line", { class: "hit", x1: x0, y1: y0, x2: x1, y2: y1 }),
        el("line", { class: "bone", x1: x0, y1: y0, x2: x1, y2: y1 }),
        el("circle", { class: "foot", cx: x1, cy: y1, r: 9 }),
      );
      const mx = (x0 + x1) / 2, my = (y0 + y1) / 2;
      g.append(el("path", { class: "cross", d: `M${mx - 9} ${my - 9} L${mx + 9} ${my + 9} M${mx + 9} ${my - 9} L${mx - 9} ${my + 9}` }));
      const lbl = el("text", { class: "lbl", x: side * (fx - 44), y: fy + (pair === "F" ? 14 : pair === "H" ? -14 : -16) });
      lbl.textContent = leg;
      g.append(lbl);
      const title = el("title", {});
      g.append(title);
      g.addEventListener("click", () => this.select(leg));
      g.addEventListener("keydown", (e) => {
        if (e.key === "Enter") { e.preventDefault(); this.select(leg); }
      });
      this.svg.append(g);
      this.views[leg] = { g, title };
    }
  }

  select(leg) {
    this.selected = leg;
    for (const [l, v] of Object.entries(this.views)) v.g.classList.toggle("selected", l === leg);
    for (const b of this.modeButtons) b.disabled = false;
    // The motor-neuron plot (Fig. 9) follows the chosen leg.
    this.app.plots.showLeg(leg);
    if (this.app.frame) this.render(this.app.frame);
  }

  async setDamage(leg, mode) {
    if (!leg) return;
    this.showMode(mode);
    const path = `/api/legs/${leg}/damage`;
    if (mode) await this.app.send("PUT", path, { mode }, `leg${leg}`);
    else await this.app.send("DELETE", path, undefined, `leg${leg}`);
  }

  showMode(mode) {
    for (const b of this.modeButtons) b.setAttribute("aria-pressed", String((b.dataset.mode || null) === mode));
  }

  render(f) {
    const owners = legOwners(describeCpgs(f));
    LEGS.forEach((leg, i) => {
      const v = this.views[leg];
      const damage = legDamage(f.legs, leg);
      const contact = Array.isArray(f.contacts) && f.contacts[i];
      const colour = CPG_COLOURS[(owners[leg] ?? 0) % CPG_COLOURS.length];
      v.g.style.setProperty("--c", colour);
      v.g.classList.toggle("damaged", !!damage);
      v.g.classList.toggle("contact", !!contact);
      v.g.dataset.damage = damage || "";
      v.g.style.setProperty("--dmg", damage ? `var(--dmg-${damage})` : "");
      const label = `${leg} (${LEG_TITLES[leg]}, paper ${LEG_PAPER_NAMES[leg]}): ${damage ? DAMAGE_MODES[damage] : "healthy"}, CPG${(owners[leg] ?? 0) + 1}`;
      v.g.setAttribute("aria-label", label);
      v.title.textContent = label;
    });
    const box = $("leg-selected");
    if (!this.selected) {
      box.textContent = "no leg selected";
      return;
    }
    const damage = legDamage(f.legs, this.selected);
    box.innerHTML = "";
    box.append(`${this.selected} · ${LEG_TITLES[this.selected]}`);
    const mode = document.createElement("span");
    mode.className = damage ? "mode" : "mode healthy";
    mode.style.setProperty("--dmg", damage ? `var(--dmg-${damage})` : "");
    mode.textContent = damage ? `damaged: ${DAMAGE_MODES[damage]}` : "healthy";
    box.append(mode);
    if (!this.app.pending.isHeld(`leg${this.selected}`)) this.showMode(damage || null);
  }
}

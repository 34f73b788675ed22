// CPG panel: grouping (1/3/6), gait presets, and per CPG its period, M-neuron (clients),
// control strength μ and whether its orbit has converged (amosii.md §1, §5).

import { GAITS, CPG_COLOURS, cpgName, periodLabel, describeCpgs, fixed } from "./model.js";

const $ = (id) => document.getElementById(id);

export class CpgPanel {
  constructor(app) {
    this.app = app;
    this.list = $("cpg-list");
    this.cards = [];
    this.signature = "";
    this.networkButtons = [...document.querySelectorAll("#network [data-cpgs]")];
    for (const b of this.networkButtons) {
      b.addEventListener("click", () => {
        this.showNetwork(Number(b.dataset.cpgs));
        app.send("PUT", "/api/network", { cpgs: Number(b.dataset.cpgs) }, "network");
      });
    }
    const presets = $("gait-presets");
    for (const g of GAITS) {
      const b = document.createElement("button");
      b.className = "btn";
      b.textContent = g.period === null ? g.label : `${g.label} (${g.period})`;
      b.title = `Every CPG to ${periodLabel(g.period)}, clients synchronized`;
      b.dataset.gait = g.gait;
      b.addEventListener("click", () => app.send("POST", "/api/gait", { gait: g.gait }, "cpgs"));
      presets.append(b);
    }
  }

  showNetwork(n) {
    for (const b of this.networkButtons) b.setAttribute("aria-checked", String(Number(b.dataset.cpgs) === n));
  }

  build(cpgs) {
    this.list.replaceChildren();
    this.cards = cpgs.map((c) => {
      const card = document.createElement("div");
      card.className = "cpg";
      card.style.setProperty("--c", CPG_COLOURS[c.id % CPG_COLOURS.length]);
      card.dataset.cpg = String(c.id);

      const name = document.createElement("div");
      name.className = "name";

      const ctl = document.createElement("div");
      ctl.className = "ctl";
      const period = document.createElement("select");
      period.setAttribute("aria-label", `Period of CPG${c.id + 1}`);
      period.dataset.role = "period";
      for (const g of GAITS) period.add(new Option(periodLabel(g.period), g.period === null ? "chaos" : String(g.period)));
      period.addEventListener("change", () => {
        const value = period.value === "chaos" ? null : Number(period.value);
        this.app.send("PATCH", `/api/cpgs/${c.id}`, { period: value }, `cpg${c.id}`);
      });
      ctl.append(period);

      let sync = null;
      if (c.role === "client") {
        sync = document.createElement("button");
        sync.className = "btn";
        sync.dataset.role = "sync";
        sync.title = "M-neuron: on = copy the master's x₁ and period; off = own chaos control at its own period";
        sync.addEventListener("click", () => {
          const next = sync.getAttribute("aria-pressed") !== "true";
          this.showSync(sync, period, next);
          this.app.send("PATCH", `/api/cpgs/${c.id}`, { synchronized: next }, `cpg${c.id}`);
        });
        ctl.append(sync);
      }

      const stat = document.createElement("div");
      stat.className = "stat";
      card.append(name, ctl, stat);
      this.list.append(card);
      return { card, name, period, sync, stat };
    });
  }

  showSync(sync, period, on) {
    sync.setAttribute("aria-pressed", String(on));
    sync.textContent = on ? "M: synced" : "M: own";
    sync.setAttribute("aria-label", `M-neuron of this CPG: ${on ? "synchronized to the master" : "own period"}`);
    // A synchronized client runs at the master's period: its own period is not in use.
    period.disabled = on;
  }

  render(f) {
    const cpgs = describeCpgs(f);
    const signature = cpgs.map((c) => `${c.id}:${c.role}`).join(",");
    if (signature !== this.signature) {
      this.signature = signature;
      this.build(cpgs);
    }
    if (!this.app.pending.isHeld("network")) this.showNetwork(cpgs.length);
    // A preset is "on" while every CPG runs at its period with all clients synchronized.
    const uniform = cpgs.every((c) => c.role === "master" || c.synchronized);
    for (const b of document.querySelectorAll("#gait-presets [data-gait]")) {
      const g = GAITS.find((x) => x.gait === b.dataset.gait);
      b.setAttribute("aria-pressed", String(uniform && cpgs.length > 0 && cpgs[0].period === g.period));
    }
    cpgs.forEach((c, i) => {
      const v = this.cards[i];
      v.name.innerHTML = `<span class="title"></span> <span class="badge role"></span><div class="legs"></div>`;
      v.name.querySelector(".title").textContent = cpgName(c, cpgs.length);
      v.name.querySelector(".role").textContent = c.role;
      v.name.querySelector(".legs").textContent = `legs ${c.legs.join(" ")}`;

      if (!this.app.pending.isHeld(`cpg${c.id}`) && !this.app.pending.isHeld("cpgs")) {
        const shown = c.effective_period;
        const value = shown === null || shown === undefined ? "chaos" : String(shown);
        if (![...v.period.options].some((o) => o.value === value)) v.period.add(new Option(periodLabel(shown), value));
        if (document.activeElement !== v.period) v.period.value = value;
        if (v.sync) this.showSync(v.sync, v.period, !!c.synchronized);
      }

      const mu = typeof c.mu === "number" ? fixed(c.mu, 4) : "—";
      let badge;
      if (c.synchronized) badge = `<span class="badge ok">follows master</span>`;
      else if (c.period === null) badge = `<span class="badge chaos">chaotic</span>`;
      else if (c.converged) badge = `<span class="badge ok">orbit converged</span>`;
      else if (c.converged === false) badge = `<span class="badge wait">converging…</span>`;
      else badge = "";  // not known (a replayed recording keeps no convergence)
      const x1 = c.output ? fixed(c.output[0], 3) : "—";
      v.stat.innerHTML = `<span>μ ${mu}</span><span>x₁ ${x1}</span>${badge}`;
    });
  }
}

// The embedded 3D view: the viser server's own page, on its own port of the same host
// (server/scene.py). It renders continuously, so it can be switched off (remembered per
// browser; ?3d=off in the URL). The camera-follow switch is the server's (PUT /api/view3d),
// shared by every viewer. Where the browser renders WebGL in software the page says so
// once, in its own words (viser's own notice is withdrawn by the server).

const $ = (id) => document.getElementById(id);

const VIEW3D_KEY = "hexapod-cpg-3d";
const SOFTWARE_GL_TOLD_KEY = "hexapod-cpg-software-gl-told";

// On loopback the view is loaded from the other name of this machine (127.0.0.1 <-> localhost):
// a different site gets its own renderer process, so the 3D view's rendering cannot starve
// this page's main thread (measured in headless Chromium with software WebGL: telemetry at
// the page fell from 29 to 2.4 frames/s with a same-site iframe, 29 with this).
function view3dUrl(port) {
  const other = { "127.0.0.1": "localhost", localhost: "127.0.0.1" }[location.hostname];
  return `${location.protocol}//${other || location.hostname}:${port}/`;
}

// The renderer names of software WebGL (the ones viser's own notice checks for).
export function softwareWebGL() {
  const gl = document.createElement("canvas").getContext("webgl");
  const info = gl && gl.getExtension("WEBGL_debug_renderer_info");
  const renderer = info ? String(gl.getParameter(info.UNMASKED_RENDERER_WEBGL)) : "";
  gl?.getExtension("WEBGL_lose_context")?.loseContext();
  return /swiftshader|llvmpipe|softpipe|software/i.test(renderer);
}

export class View3dPanel {
  constructor(app) {
    this.app = app;
    this.port = null;
    this.frame = $("viser");
    this.link = $("viser-link");
    this.toggle = $("viser-toggle");
    this.follow = $("viser-follow");
    this.note = $("viser-missing");
    if (new URLSearchParams(location.search).get("3d") === "off") localStorage.setItem(VIEW3D_KEY, "off");
    this.toggle.addEventListener("click", () => {
      localStorage.setItem(VIEW3D_KEY, this.on() ? "off" : "on");
      this.show();
    });
    this.follow.addEventListener("click", async () => {
      const next = this.follow.getAttribute("aria-pressed") !== "true";
      this.showFollow(next);
      const view = await app.send("PUT", "/api/view3d", { follow: next });
      if (view) this.showFollow(view.follow);
    });
  }

  on() { return localStorage.getItem(VIEW3D_KEY) !== "off"; }

  async onConfig(config) {
    this.port = config.viser_port;
    this.show();
    if (this.port === null) return;
    const view = await this.app.api("GET", "/api/view3d").catch(() => null);
    if (view) this.showFollow(view.follow);
  }

  showFollow(on) {
    this.follow.setAttribute("aria-pressed", String(on));
    this.follow.title = on ? "The camera follows the robot; switch off to orbit freely (drag in the view)"
      : "The camera stays where you put it; switch on to follow the robot";
  }

  show() {
    const port = this.port, on = this.on();
    this.toggle.setAttribute("aria-pressed", String(on));
    this.toggle.hidden = port === null;
    this.link.hidden = port === null;
    this.follow.hidden = port === null || !on;
    this.note.hidden = port !== null && on;
    this.note.textContent = port === null ? "3D view not available from this server." : "3D view off.";
    $("h-3d").closest(".view3d").dataset.off = String(port === null || !on);
    if (port === null || !on) {
      this.frame.removeAttribute("src");
      this.frame.hidden = true;
      if (port !== null) this.link.href = view3dUrl(port);
      return;
    }
    const url = view3dUrl(port);
    this.frame.hidden = false;
    if (this.frame.getAttribute("src") !== url) {
      this.frame.src = url;
      this.tellSoftwareRendering();
    }
    this.link.href = url;
  }

  tellSoftwareRendering() {
    if (localStorage.getItem(SOFTWARE_GL_TOLD_KEY) || !softwareWebGL()) return;
    localStorage.setItem(SOFTWARE_GL_TOLD_KEY, "1");
    this.app.toast("This browser draws the 3D view without a GPU (software WebGL): it costs CPU the robot's "
      + "server may need. Switch it off with the “3D view” button when the machine is busy.", "info", 12000);
  }
}

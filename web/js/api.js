// REST calls and the telemetry WebSocket. Everything the page changes goes through REST;
// everything it shows comes from telemetry frames, so two browsers always show the server.

export class ApiError extends Error {
  constructor(status, message) {
    super(message);
    this.status = status;
  }
}

// FastAPI reports validation errors as a list of {loc, msg}: name the field in the message.
function errorMessage(data, response) {
  const detail = data && data.detail;
  if (Array.isArray(detail)) {
    return detail.map((d) => `${(d.loc || []).filter((p) => p !== "body").join(".") || "request"}: ${d.msg}`).join("; ");
  }
  if (typeof detail === "string") return detail;
  if (detail && typeof detail === "object") return JSON.stringify(detail);
  return `${response.status} ${response.statusText}`;
}

// A server started with --token wants it on every mutation; asked once per browser tab.
const TOKEN_KEY = "hexapod-cpg-token";

export function savedToken() {
  return sessionStorage.getItem(TOKEN_KEY);
}

async function request(method, path, body) {
  const init = { method, headers: {} };
  const token = savedToken();
  if (token) init.headers.authorization = `Bearer ${token}`;
  if (body !== undefined) {
    init.headers["content-type"] = "application/json";
    init.body = JSON.stringify(body);
  }
  let response;
  try {
    response = await fetch(path, init);
  } catch (err) {
    throw new ApiError(0, `server unreachable (${method} ${path})`);
  }
  const text = await response.text();
  let data = null;
  if (text) {
    try { data = JSON.parse(text); } catch { data = text; }
  }
  if (!response.ok) throw new ApiError(response.status, errorMessage(data, response));
  return data;
}

export async function api(method, path, body) {
  try {
    return await request(method, path, body);
  } catch (err) {
    if (err.status !== 401) throw err;
    const token = window.prompt("This server needs its access token (the --token it was started with):");
    if (!token) throw err;
    sessionStorage.setItem(TOKEN_KEY, token);
    return request(method, path, body);
  }
}

// Reconnects by itself (server restarts, network blips) with a capped back-off.
export class Telemetry {
  // url: a function, called at every (re)connect, so a token entered meanwhile is used.
  constructor(url, { onFrame, onMessage, onStatus }) {
    this.url = url;
    this.onFrame = onFrame;
    this.onMessage = onMessage;
    this.onStatus = onStatus;
    this.retryDelayMs = 250;
    this.framesReceived = 0;
    this.connect();
  }

  // Commands over the socket too ({"cmd": ...}); false when it is not open.
  send(message) {
    if (!this.ws || this.ws.readyState !== WebSocket.OPEN) return false;
    this.ws.send(JSON.stringify(message));
    return true;
  }

  connect() {
    this.onStatus("connecting");
    const ws = new WebSocket(this.url());
    this.ws = ws;
    ws.onopen = () => {
      this.retryDelayMs = 250;
      this.onStatus("connected");
    };
    ws.onmessage = (event) => {
      let msg;
      try { msg = JSON.parse(event.data); } catch { return; }
      // Frames carry a step counter; anything else is a reply to a command.
      if (msg && typeof msg.step === "number") {
        this.framesReceived += 1;
        this.onFrame(msg);
      } else {
        this.onMessage(msg);
      }
    };
    ws.onclose = () => {
      if (this.ws !== ws) return;
      this.onStatus("disconnected");
      setTimeout(() => this.connect(), this.retryDelayMs);
      this.retryDelayMs = Math.min(this.retryDelayMs * 2, 2000);
    };
    ws.onerror = () => ws.close();
  }
}

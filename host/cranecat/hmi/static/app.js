// cranecat operator station: one WebSocket, snapshots at ~25 Hz, switches sent back as JSON.
"use strict";

const WINDOW_S = 30;            // seconds of history in the live plots
const PLOT_EVERY_MS = 100;      // redraw the plots at most this often (the snapshots come faster)
const token = new URLSearchParams(location.search).get("token") || "";
const $ = (id) => document.getElementById(id);
let ws = null, meta = null, last = null, lastMessageAt = 0, received = 0, rateShown = 0;
let lastPlot = 0;

// ---- plots -----------------------------------------------------------------------------------
const newHist = () => ({ t: [], x: [], xr: [], y: [], yr: [], z: [], zr: [], ex: [], ey: [], ez: [],
                         v: [[], [], [], [], [], []], va: [[], [], [], [], [], []], period: [] });
let hist = newHist();
const NESTED = new Set(["v", "va"]);
const COLOURS = ["#1a73e8", "#d93025", "#188038", "#f9ab00", "#9334e6", "#12b5cb"];

function plotOpts(title, series, yLabel) {
  const el = $("plots-panel");
  return {
    title, width: Math.max(300, Math.floor((el.clientWidth - 60) / 3)), height: 190,
    scales: { x: { time: false } },
    axes: [{ label: "t [s]", size: 30 }, { label: yLabel, size: 56 }],
    legend: { live: false },
    series: [{ label: "t" }, ...series],
  };
}
// Reference wide and light underneath, measured thin and dark on top: both visible where equal.
const refSeries = (label) => ({ label, stroke: "rgba(26,115,232,0.45)", width: 4 });
const measSeries = (label) => ({ label, stroke: "#202124", width: 1.2 });
const plots = {};

function makePlots() {
  for (const a of ["x", "y", "z"]) {
    plots[a] = new uPlot(plotOpts(`${a.toUpperCase()}: PosRef{s} vs Pos{s}`,
      [refSeries(`${a.toUpperCase()}ref`), measSeries(`${a.toUpperCase()} measured`)], "[m]"),
      [[], [], []], $("plot-" + a));
  }
  plots.err = new uPlot(plotOpts("tracking error PosRef{s} - Pos{s}",
    ["ex", "ey", "ez"].map((l, i) => ({ label: l, stroke: COLOURS[i], width: 1.2 })), "[mm]"),
    [[], [], [], []], $("plot-err"));
  const servos = (meta && meta.servos) || ["slew", "jib", "rotator", "boom", "claw", "telescope"];
  const valveOpts = plotOpts("valve ticks: sent (wide) / applied (thin)",
    [...servos.map((s, i) => ({ label: s + " sent", stroke: COLOURS[i] + "66", width: 4 })),
     ...servos.map((s, i) => ({ label: s + " applied", stroke: COLOURS[i], width: 1.2 }))], "[tick]");
  valveOpts.legend = { show: false };     // twelve series: one compact colour key instead
  plots.valves = new uPlot(valveOpts, Array(13).fill([]), $("plot-valves"));
  const key = document.createElement("div");
  key.className = "valve-key";
  key.innerHTML = servos.map((s, i) => `<span style="color:${COLOURS[i]}">■ ${s}</span>`).join(" ");
  $("plot-valves").appendChild(key);
  plots.period = new uPlot(plotOpts("loop: cycle period (p99 of 10 s window)",
    [{ label: "p99", stroke: "#d93025", width: 1.2 }, { label: "p50", stroke: "#1a73e8", width: 1.2 }], "[ms]"),
    [[], [], []], $("plot-period"));
}

function pushHistory(s) {
  const r = s.readouts, t = s.t;
  if (hist.t.length && t < hist.t[hist.t.length - 1]) hist = newHist();      // a new run
  hist.t.push(t);
  const ref = r.pos_ref_s || [null, null, null], pos = r.pos_s || [null, null, null];
  ["x", "y", "z"].forEach((a, i) => {
    hist[a].push(pos[i]); hist[a + "r"].push(ref[i]);
    hist["e" + a].push(ref[i] == null || pos[i] == null ? null : (ref[i] - pos[i]) * 1000);
  });
  for (let i = 0; i < 6; i++) {
    hist.v[i].push(s.valves.sent[i] || null);
    hist.va[i].push(s.valves.applied ? s.valves.applied[i] : null);
  }
  const p = s.bus.period_us || {};
  hist.period.push([p.p99 != null ? p.p99 / 1000 : null, p.p50 != null ? p.p50 / 1000 : null]);
  while (hist.t.length && hist.t[0] < t - WINDOW_S) {
    for (const k in hist) { if (NESTED.has(k)) hist[k].forEach((a) => a.shift()); else hist[k].shift(); }
  }
}

function redraw() {
  if (!plots.x || !hist.t.length) return;
  for (const a of ["x", "y", "z"]) plots[a].setData([hist.t, hist[a + "r"], hist[a]]);
  plots.err.setData([hist.t, hist.ex, hist.ey, hist.ez]);
  plots.valves.setData([hist.t, ...hist.v, ...hist.va]);
  plots.period.setData([hist.t, hist.period.map((p) => p[0]), hist.period.map((p) => p[1])]);
}

// ---- crane drawing ---------------------------------------------------------------------------
function drawCrane(s) {
  const c = $("crane"), g = c.getContext("2d"), W = c.width, H = c.height;
  g.clearRect(0, 0, W, H);
  const pts = (s.crane && s.crane.points) || [];
  if (!pts.length) return;
  const half = W / 2, scale = 420;               // px per metre
  const side = pts.map((p) => [Math.hypot(p[0], p[1]) * Math.sign(p[0] || 1), p[2]]);
  g.font = "11px sans-serif"; g.fillStyle = "#556";
  g.fillText("side", 6, 12); g.fillText("top", half + 6, 12);
  // side view: ground line, links
  const sx = (r) => 50 + r * scale, sy = (z) => H - 12 - z * scale;
  g.strokeStyle = "#99a"; g.beginPath(); g.moveTo(0, sy(0)); g.lineTo(half - 8, sy(0)); g.stroke();
  link(g, side.map((p) => [sx(p[0]), sy(p[1])]));
  // top view: slew circle and links
  const tx = (x) => half + 40 + x * scale, ty = (y) => H / 2 - y * scale;
  g.strokeStyle = "#ccd"; g.beginPath(); g.arc(tx(0), ty(0), 10, 0, 2 * Math.PI); g.stroke();
  link(g, pts.map((p) => [tx(p[0]), ty(p[1])]));
  const ref = s.crane.ref;
  if (ref) {
    g.strokeStyle = "#1a73e8"; g.lineWidth = 1.5;
    g.beginPath(); g.arc(sx(Math.hypot(ref[0], ref[1])), sy(ref[2]), 5, 0, 2 * Math.PI); g.stroke();
    g.beginPath(); g.arc(tx(ref[0]), ty(ref[1]), 5, 0, 2 * Math.PI); g.stroke();
  }
  g.strokeStyle = "#dde"; g.lineWidth = 1; g.beginPath(); g.moveTo(half, 0); g.lineTo(half, H); g.stroke();
}
function link(g, p) {
  g.lineWidth = 4; g.strokeStyle = "#f29900"; g.lineCap = "round";
  g.beginPath(); g.moveTo(p[0][0], p[0][1]); for (const q of p.slice(1)) g.lineTo(q[0], q[1]); g.stroke();
  g.fillStyle = "#202124"; for (const q of p) { g.beginPath(); g.arc(q[0], q[1], 2.5, 0, 2 * Math.PI); g.fill(); }
}

// ---- read-outs -------------------------------------------------------------------------------
const fmt = (v, d = 4) => (v == null ? "–" : v.toFixed(d));
function setLamp(id, on) { const e = $(id); if (e) e.classList.toggle("on", !!on); }

function showStatus(kind, text) {
  const e = $("status"); e.className = "status " + kind; e.textContent = text;
}

function render(s) {
  const st = s.status;
  if (st === "running") showStatus("running", "LOOP RUNNING");
  else if (st === "stopped") showStatus("stopped", "LOOP STOPPED — " + (s.stop_reason || ""));
  else if (st === "stalled") showStatus("stalled", "LOOP NOT RUNNING (no cycle for > 1 s)");
  else showStatus("starting", "waiting for the loop…");
  if (s.k == null) return renderBus(s);
  $("t").textContent = s.t.toFixed(2); $("k").textContent = s.k;
  for (const name of ["path_mode", "start_path", "heave"]) {
    const b = $("sw-" + name), on = s.switches[name], ov = s.overrides[name];
    b.classList.toggle("on", on);
    const label = name === "path_mode" ? (on ? "PATH" : "JOYSTICK") : (on ? "ON" : "OFF");
    b.querySelector(".val").textContent = `${label} · ${ov == null ? "scenario" : "HMI"}`;
    b.dataset.on = on ? "1" : "0";
  }
  for (const k of ["running", "finish", "heave_active", "solution_found", "sensors_lost", "manual", "auto"]) setLamp("lamp-" + k, s.lamps[k]);
  for (let j = 0; j < 4; j++) { setLamp("lamp-min-" + j, s.lamps.min[j]); setLamp("lamp-max-" + j, s.lamps.max[j]); }
  const r = s.readouts;
  for (let j = 0; j < 4; j++) $("ro-q" + (j + 1)).textContent = fmt(r.q[j]);
  $("ro-theta").textContent = fmt(r.theta_deg, 2);
  $("ro-mode").textContent = s.mode.toUpperCase();
  for (const key of ["pos_s", "pos_ref_s", "pos_ref_f", "vel_ref"]) {
    for (let i = 0; i < 3; i++) {
      const v = r[key] ? r[key][i] : null;
      $(`ro-${key}-${i}`).textContent = key === "vel_ref" ? fmt(v == null ? null : v * 1000, 1) : fmt(v);
    }
  }
  drawCrane(s);
  renderBus(s);
  renderHealth(s);
  pushHistory(s);
  const now = performance.now();
  if (now - lastPlot > PLOT_EVERY_MS) { lastPlot = now; redraw(); }
}

function kvRows(rows) {
  return rows.map(([k, v, bad]) => `<tr><th>${k}</th><td class="${bad ? "bad" : ""}">${v}</td></tr>`).join("");
}
function renderBus(s) {
  const b = s.bus; if (!b) return;
  const c = b.counters, p = b.period_us || {};
  const us = (v) => (v == null ? "–" : (v / 1000).toFixed(2) + " ms");
  $("bus-table").innerHTML = kvRows([
    ["transport", b.transport],
    ["cycles", c.cycles],
    ["WKC errors", c.wkc_errors, c.wkc_errors > 0],
    ["lost frames", c.lost_frames, c.lost_frames > 0],
    ["late frames", c.late_frames, c.late_frames > 0],
    ["overruns", c.overruns, c.overruns > 0],
    ["recovery events", c.recoveries, c.recoveries > 0],
    ["round trip", b.rtt_us == null ? "–" : b.rtt_us.toFixed(0) + " us"],
    ["period p50 / p99 / max", `${us(p.p50)} / ${us(p.p99)} / ${us(p.max)}`],
    ["page updates", rateShown.toFixed(1) + " /s"],
    ["pages open", s.server ? s.server.pages : "–"],
  ]);
  $("al-table").innerHTML = kvRows(Object.entries(b.al).map(([k, v]) =>
    [k, v + (b.data_valid[k] === false ? " · no valid data" : ""), v !== "OP" && v !== "simulated" || b.data_valid[k] === false]));
  const ev = s.events || [];
  $("events").innerHTML = ev.slice().reverse().map((e) =>
    `<li>t ${e.t.toFixed(2)} · ${e.kind}${e.slave ? " " + e.slave : ""}: ${e.detail}</li>`).join("");
}
function renderHealth(s) {
  const h = s.health; let html = "";
  // tof_fresh only says whether this cycle brought a new ToF sample (it runs slower): not a fault.
  const bits = (obj, badWhen) => Object.entries(obj).map(([k, v]) =>
    `<span class="bit ${v === badWhen ? (k === "tof_fresh" ? "" : "bad") : "ok"}">${k}</span>`).join("");
  if (h.input_slave) {
    html += "<h3>input slave</h3><div class='bits'>" + bits(h.input_slave.bits, false) +
      Object.entries(h.input_slave.magnets).map(([k, v]) => `<span class="bit ${v ? "warn" : "ok"}">${k} ${v}</span>`).join("") + "</div>";
    html += "<table class='kv'>" + kvRows(Object.entries(h.input_slave.counters)) + "</table>";
  } else html += "<h3>input slave</h3><div class='bit bad'>no valid data</div>";
  if (h.output_slave) {
    html += "<h3>output slave</h3><div class='bits'>" + bits(h.output_slave.bits, true) + "</div>";
    html += "<table class='kv'>" + kvRows(Object.entries(h.output_slave.counters)) + "</table>";
  } else html += "<h3>output slave</h3><div class='bit bad'>no valid data</div>";
  $("health").innerHTML = html;
}

// ---- connection and switches -----------------------------------------------------------------
function connect() {
  const proto = location.protocol === "https:" ? "wss:" : "ws:";
  ws = new WebSocket(`${proto}//${location.host}/ws${token ? "?token=" + encodeURIComponent(token) : ""}`);
  ws.onmessage = (ev) => {
    lastMessageAt = performance.now(); received++;
    const m = JSON.parse(ev.data);
    if (m.type === "hello") {
      meta = m; $("run-info").textContent = `${m.controller} controller · ${m.scenario} · ${m.transport} · ${m.dt * 1000} ms`;
      if (!plots.x) makePlots();
    } else if (m.type === "snap") { last = m; render(m); }
    else if (m.type === "error") { $("cmd-error").textContent = m.error; }
    else if (m.type === "ack") { $("cmd-error").textContent = ""; }
  };
  ws.onclose = () => {
    if (!last || last.status !== "stopped") showStatus("disconnected", "CONNECTION LOST — retrying");
    else showStatus("stopped", "LOOP STOPPED — " + (last.stop_reason || "") + " · page disconnected");
    setTimeout(connect, 2000);
  };
}
setInterval(() => {
  rateShown = received; received = 0;
  if (ws && ws.readyState === 1 && performance.now() - lastMessageAt > 2000) showStatus("disconnected", "NO DATA for > 2 s");
}, 1000);

function send(name, value) {
  if (!ws || ws.readyState !== 1) { $("cmd-error").textContent = "not connected"; return; }
  ws.send(JSON.stringify({ type: "switch", name, value }));
}
document.querySelectorAll("[data-switch]").forEach((b) =>
  b.addEventListener("click", () => send(b.dataset.switch, b.dataset.on !== "1")));
document.querySelectorAll("[data-release]").forEach((a) =>
  a.addEventListener("click", () => send(a.dataset.release, null)));
connect();

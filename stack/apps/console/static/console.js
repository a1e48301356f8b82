// The operator console's page: STOP, the map canvas (drawn from the console's GeoJSON, no tiles), the
// live state from the websocket, and the operator's requests (goto, cancel, pause, resume, release).
// Plain JavaScript, nothing loaded from elsewhere. STOP is wired first and depends on nothing below.
"use strict";

// ------------------------------------------------------------------------------------------ STOP
// The form posts natively without JavaScript; with it, STOP is a fetch (the page stays), and a failed
// fetch falls back to the form's own post.
const dc = (window.decisionConsole = { ready: false, state: null, stopSent: [], lastStop: null, features: [] });
(function wireStop() {
  const form = document.getElementById("stop-form");
  function sendStop() {
    dc.stopSent.push(Date.now() / 1000);
    try {
      fetch("/stop", { method: "POST", headers: { Accept: "application/json" }, credentials: "same-origin" })
        .then((r) => r.json())
        .then((reply) => { dc.lastStop = reply; if (window.consoleToast) window.consoleToast(reply.ok ? "STOP: supervisor " + reply.state : "STOP FAILED: " + reply.error, !reply.ok); })
        .catch(() => form.submit());
    } catch (e) {
      form.submit();
    }
  }
  form.addEventListener("submit", (ev) => { ev.preventDefault(); sendStop(); });
  document.addEventListener("keydown", (ev) => { if (ev.key === "Escape") { ev.preventDefault(); sendStop(); } });
})();

// ------------------------------------------------------------------------------------------ the rest
(function consolePage() {
  const $ = (id) => document.getElementById(id);
  const canvas = $("map");
  const ctx = canvas.getContext("2d");
  const view = { cx: 0, cy: 0, scale: 4, level: null, follow: true, fitted: false };
  let map = null; // the GeoJSON
  let levels = [];
  let places = [];
  let state = null;
  let route = { path: [], maneuvers: [], destination: null };
  let selected = null;
  let redrawQueued = false;

  const COLORS = {
    corridor: "#e6e1d6", corridorEdge: "#c9c0ad", area: "#b8aa8f", walk: "#a9a292", stairs: "#c77c1d",
    elevator: "#7a3fc9", route: "#ff7a1a", routeOther: "rgba(255,122,26,.28)", maneuver: "#8e2bd9",
    estimate: "#1d5fd6", truth: "#14a34a", place: "#394356", dest: "#d11a1a",
  };

  // ---------------------------------------------------------------- helpers
  const levelName = (lv) => (lv === null || lv === undefined ? "-" : "L" + (Number.isInteger(lv) ? lv : lv.toFixed(1)));
  const sameLevel = (a, b) => a !== null && b !== null && a !== undefined && b !== undefined && Math.abs(a - b) < 1e-6;
  const num = (x, d = 1) => (x === null || x === undefined ? "-" : Number(x).toFixed(d));
  const metres = (x) => (x === null || x === undefined ? "-" : x >= 1000 ? (x / 1000).toFixed(2) + " km" : x.toFixed(1) + " m");
  function duration(s) {
    if (s === null || s === undefined) return "-";
    s = Math.max(0, Math.round(s));
    return s >= 60 ? Math.floor(s / 60) + " min " + String(s % 60).padStart(2, "0") + " s" : s + " s";
  }
  const age = (a) => (a === null || a === undefined ? "" : a < 1 ? "" : "(" + a.toFixed(a < 10 ? 1 : 0) + " s old)");
  function setText(id, text, cls) {
    const el = $(id);
    if (el.textContent !== text) el.textContent = text;
    if (cls !== undefined) el.className = cls;
  }
  function toast(text, bad) {
    const t = $("toast");
    t.textContent = text;
    t.className = "overlay" + (bad ? " bad" : "");
    t.hidden = false;
    clearTimeout(toast.timer);
    toast.timer = setTimeout(() => { t.hidden = true; }, 6000);
  }
  window.consoleToast = toast;
  function post(path, body) {
    return fetch(path, { method: "POST", headers: { "Content-Type": "application/json", Accept: "application/json" },
                         body: JSON.stringify(body || {}), credentials: "same-origin" })
      .then((r) => r.json().catch(() => ({ ok: false, error: "HTTP " + r.status })))
      .catch((e) => ({ ok: false, error: "console unreachable (" + e + ")" }));
  }

  // ---------------------------------------------------------------- view transform
  function size() { return { w: canvas.clientWidth, h: canvas.clientHeight }; }
  function toScreen(x, y) {
    const { w, h } = size();
    return [w / 2 + (x - view.cx) * view.scale, h / 2 - (y - view.cy) * view.scale];
  }
  function toWorld(px, py) {
    const { w, h } = size();
    return [view.cx + (px - w / 2) / view.scale, view.cy - (py - h / 2) / view.scale];
  }
  function levelBounds(level) {
    let b = [Infinity, Infinity, -Infinity, -Infinity];
    const add = (x, y) => { b = [Math.min(b[0], x), Math.min(b[1], y), Math.max(b[2], x), Math.max(b[3], y)]; };
    for (const f of map.features) {
      if (f.properties.layer !== "corridor" || (level !== null && !sameLevel(f.properties.level, level))) continue;
      eachCoord(f.geometry, add);
    }
    return isFinite(b[0]) ? b : map.bbox;
  }
  function fit(level) {
    const b = levelBounds(level);
    const { w, h } = size();
    view.cx = (b[0] + b[2]) / 2;
    view.cy = (b[1] + b[3]) / 2;
    view.scale = Math.max(0.05, Math.min((w - 40) / Math.max(b[2] - b[0], 1), (h - 40) / Math.max(b[3] - b[1], 1)));
    redraw();
  }
  function eachCoord(g, fn) {
    const walk = (c, depth) => { if (depth === 0) fn(c[0], c[1]); else for (const x of c) walk(x, depth - 1); };
    const depth = { Point: 0, LineString: 1, MultiPoint: 1, Polygon: 2, MultiLineString: 2, MultiPolygon: 3 }[g.type];
    if (depth !== undefined) walk(g.coordinates, depth);
  }

  // ---------------------------------------------------------------- drawing
  function redraw() {
    if (redrawQueued) return;
    redrawQueued = true;
    requestAnimationFrame(() => { redrawQueued = false; draw(); });
  }
  function path(coords) {
    coords.forEach((c, i) => { const [x, y] = toScreen(c[0], c[1]); if (i === 0) ctx.moveTo(x, y); else ctx.lineTo(x, y); });
  }
  function polygon(g) {
    ctx.beginPath();
    const polys = g.type === "Polygon" ? [g.coordinates] : g.type === "MultiPolygon" ? g.coordinates : [];
    for (const poly of polys) for (const ring of poly) { path(ring); ctx.closePath(); }
  }
  function lines(g) {
    ctx.beginPath();
    const ls = g.type === "LineString" ? [g.coordinates] : g.type === "MultiLineString" ? g.coordinates : [];
    for (const l of ls) path(l);
  }
  function robotShape(x, y, yaw, r) {
    const [sx, sy] = toScreen(x, y);
    ctx.beginPath();
    for (const [a, d] of [[0, r], [2.45, r * 0.75], [-2.45, r * 0.75]]) {
      ctx.lineTo(sx + d * Math.cos(yaw + a), sy - d * Math.sin(yaw + a));
    }
    ctx.closePath();
  }
  function draw() {
    const dpr = window.devicePixelRatio || 1;
    const { w, h } = size();
    if (canvas.width !== Math.round(w * dpr) || canvas.height !== Math.round(h * dpr)) {
      canvas.width = Math.round(w * dpr);
      canvas.height = Math.round(h * dpr);
    }
    ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
    ctx.clearRect(0, 0, w, h);
    if (!map) return;
    const lv = view.level;
    ctx.lineJoin = "round";
    ctx.lineCap = "round";
    for (const f of map.features) {
      const p = f.properties;
      if (p.layer === "corridor" && sameLevel(p.level, lv)) {
        polygon(f.geometry);
        ctx.fillStyle = COLORS.corridor;
        ctx.fill("evenodd");
        ctx.strokeStyle = COLORS.corridorEdge;
        ctx.lineWidth = 1;
        ctx.stroke();
      }
    }
    for (const f of map.features) {
      const p = f.properties;
      if (p.layer === "area" && (p.level === null || sameLevel(p.level, lv))) {
        polygon(f.geometry);
        ctx.strokeStyle = COLORS.area;
        ctx.lineWidth = 1;
        ctx.setLineDash([4, 3]);
        ctx.stroke();
        ctx.setLineDash([]);
      }
    }
    for (const f of map.features) {
      const p = f.properties;
      if (p.layer !== "edge") continue;
      const on = sameLevel(p.levels[0], lv) || sameLevel(p.levels[1], lv);
      if (!on) continue;
      lines(f.geometry);
      ctx.strokeStyle = COLORS[p.kind] || COLORS.walk;
      ctx.lineWidth = p.kind === "walk" ? 1 : 2.5;
      ctx.setLineDash(p.kind === "stairs" ? [5, 4] : []);
      ctx.stroke();
      ctx.setLineDash([]);
    }
    for (const f of map.features) {
      const p = f.properties;
      if (p.layer !== "elevator" || !p.levels.some((l) => sameLevel(l, lv))) continue;
      const [x, y] = toScreen(...f.geometry.coordinates);
      ctx.fillStyle = COLORS.elevator;
      ctx.fillRect(x - 6, y - 6, 12, 12);
      ctx.fillStyle = "#fff";
      ctx.font = "bold 9px system-ui, sans-serif";
      ctx.textAlign = "center";
      ctx.textBaseline = "middle";
      ctx.fillText("E", x, y + 0.5);
    }
    drawRoute(lv);
    drawPlaces(lv);
    drawRobot(lv);
  }
  function drawRoute(lv) {
    const pts = route.path || [];
    for (let i = 0; i + 1 < pts.length; i++) {
      const a = pts[i], b = pts[i + 1];
      const on = sameLevel(a[2], lv) && sameLevel(b[2], lv);
      ctx.beginPath();
      path([a, b]);
      ctx.strokeStyle = on ? COLORS.route : COLORS.routeOther;
      ctx.lineWidth = on ? 4 : 3;
      ctx.stroke();
    }
    ctx.font = "600 11px system-ui, sans-serif";
    ctx.textBaseline = "middle";
    ctx.textAlign = "left";
    for (const m of route.maneuvers || []) {
      if (m.x === null || !sameLevel(m.level, lv)) continue;
      const [x, y] = toScreen(m.x, m.y);
      ctx.beginPath();
      ctx.arc(x, y, 6, 0, 2 * Math.PI);
      ctx.fillStyle = COLORS.maneuver;
      ctx.fill();
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 2;
      ctx.stroke();
      halo(m.mode, x + 9, y, COLORS.maneuver);
    }
  }
  function halo(text, x, y, color) {
    ctx.lineWidth = 3;
    ctx.strokeStyle = "rgba(255,255,255,.9)";
    ctx.strokeText(text, x, y);
    ctx.fillStyle = color;
    ctx.fillText(text, x, y);
  }
  function drawPlaces(lv) {
    ctx.font = "12px system-ui, sans-serif";
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    const dest = route.destination;
    const labels = [];
    for (const f of places) {
      const p = f.properties;
      if (!sameLevel(p.level, lv)) continue;
      const [x, y] = toScreen(...f.geometry.coordinates);
      const isDest = dest && (dest === p.goto || dest === p.label || dest === p.name || dest === p.ref);
      const isSel = selected === f;
      ctx.beginPath();
      ctx.arc(x, y, isDest || isSel ? 6 : 4, 0, 2 * Math.PI);
      ctx.fillStyle = isDest ? COLORS.dest : isSel ? COLORS.estimate : COLORS.place;
      ctx.fill();
      ctx.strokeStyle = "#fff";
      ctx.lineWidth = 1.5;
      ctx.stroke();
      if (view.scale > 2.5 || isDest || isSel) labels.push({ text: p.label, x: x + 8, y, first: !!(isDest || isSel), isDest });
    }
    // the destination's and the selected place's labels first; any other only where it overlaps none drawn
    labels.sort((a, b) => b.first - a.first);
    const boxes = [];
    for (const l of labels) {
      const box = { l: l.x - 2, r: l.x + ctx.measureText(l.text).width + 2, t: l.y - 8, b: l.y + 8 };
      if (!l.first && boxes.some((o) => box.l < o.r && o.l < box.r && box.t < o.b && o.t < box.b)) continue;
      boxes.push({ ...box, text: l.text });
      halo(l.text, l.x, l.y, l.isDest ? COLORS.dest : COLORS.place);
    }
    dc.labels = boxes;
  }
  function drawRobot(lv) {
    if (!state) return;
    const t = state.truth;
    if (t && sameLevel(t.level, lv)) {
      robotShape(t.x, t.y, t.yaw, 14);
      ctx.strokeStyle = COLORS.truth;
      ctx.lineWidth = 2.5;
      ctx.stroke();
    }
    const p = state.pose;
    if (!p) return;
    const on = sameLevel(p.level, lv);
    ctx.globalAlpha = on ? (p.age_s > state.stale_s ? 0.45 : 1) : 0.25;
    if (p.ellipse) {
      const [sx, sy] = toScreen(p.x, p.y);
      ctx.beginPath();
      ctx.ellipse(sx, sy, Math.max(p.ellipse.a * view.scale, 2), Math.max(p.ellipse.b * view.scale, 2), -p.ellipse.angle, 0, 2 * Math.PI);
      ctx.fillStyle = "rgba(29,95,214,.16)";
      ctx.fill();
      ctx.strokeStyle = "rgba(29,95,214,.7)";
      ctx.lineWidth = 1;
      ctx.stroke();
    }
    robotShape(p.x, p.y, p.yaw, 13);
    ctx.fillStyle = p.lost ? COLORS.dest : COLORS.estimate;
    ctx.fill();
    ctx.strokeStyle = "#fff";
    ctx.lineWidth = 1.5;
    ctx.stroke();
    ctx.globalAlpha = 1;
  }

  // ---------------------------------------------------------------- levels, places, search
  function setLevel(lv, byUser) {
    if (byUser) { view.follow = false; $("follow").checked = false; }
    if (sameLevel(view.level, lv)) return;
    view.level = dc.level = lv;
    for (const b of $("levels").children) b.classList.toggle("current", sameLevel(Number(b.dataset.level), lv));
    redraw();
  }
  function buildLevels() {
    const box = $("levels");
    box.textContent = "";
    for (const lv of [...levels].sort((a, b) => b - a)) {
      const b = document.createElement("button");
      b.type = "button";
      b.textContent = levelName(lv);
      b.dataset.level = String(lv);
      b.title = "show level " + levelName(lv);
      b.addEventListener("click", () => setLevel(lv, true));
      box.appendChild(b);
    }
  }
  function markRobotLevel() {
    const p = state && state.pose;
    for (const b of $("levels").children) b.classList.toggle("robot", !!p && sameLevel(Number(b.dataset.level), p.level));
  }
  function placeAt(px, py) {
    let best = null, bestD = 14;
    for (const f of places) {
      if (!sameLevel(f.properties.level, view.level)) continue;
      const [x, y] = toScreen(...f.geometry.coordinates);
      const d = Math.hypot(x - px, y - py);
      if (d < bestD) { best = f; bestD = d; }
    }
    return best;
  }
  function openPopup(f) {
    selected = f;
    const [x, y] = toScreen(...f.geometry.coordinates);
    const pop = $("popup");
    $("popup-name").textContent = f.properties.label;
    $("popup-level").textContent = levelName(f.properties.level) + (f.properties.building ? ", " + f.properties.building : "");
    pop.style.left = x + "px";
    pop.style.top = y + "px";
    pop.hidden = false;
    redraw();
  }
  function closePopup() { $("popup").hidden = true; selected = null; redraw(); }
  function showPlace(f) {
    setLevel(f.properties.level, true);
    [view.cx, view.cy] = f.geometry.coordinates;
    view.scale = Math.max(view.scale, 4);
    draw();
    openPopup(f);
  }
  function goto(f) {
    const name = f.properties.goto;
    toast("sending the robot to " + f.properties.label + " ...");
    post("/api/goto", { place: name }).then((reply) => {
      dc.lastGoto = reply;
      if (reply.ok) {
        toast("destination " + reply.destination + (reply.planned ? ": route " + metres(reply.length_m) + ", about " + duration(reply.eta_s) : ""));
        closePopup();
      } else {
        toast("goto refused: " + reply.error, true);
      }
    });
  }
  function search(text) {
    const q = text.trim().toLowerCase();
    const hits = $("hits");
    hits.textContent = "";
    if (!q) return [];
    const found = places.filter((f) => [f.properties.name, f.properties.ref].some((w) => w && w.toLowerCase().includes(q)))
      .sort((a, b) => (a.properties.label.toLowerCase().indexOf(q) - b.properties.label.toLowerCase().indexOf(q))
                      || a.properties.label.localeCompare(b.properties.label))
      .slice(0, 12);
    for (const f of found) {
      const li = document.createElement("li");
      li.textContent = f.properties.label + " ";
      const s = document.createElement("small");
      s.textContent = levelName(f.properties.level) + (f.properties.building ? ", " + f.properties.building : "");
      li.appendChild(s);
      li.addEventListener("click", () => { hits.textContent = ""; $("q").value = f.properties.label; showPlace(f); });
      hits.appendChild(li);
    }
    return found;
  }
  dc.placeScreen = function (label) {
    // For tests and scripts: show a place and say where it is on the screen (client pixels).
    const f = places.find((p) => p.properties.label === label || p.properties.name === label || p.properties.goto === label);
    if (!f) return null;
    closePopup();
    setLevel(f.properties.level, true);
    [view.cx, view.cy] = f.geometry.coordinates;
    draw();
    const r = canvas.getBoundingClientRect();
    const [x, y] = toScreen(...f.geometry.coordinates);
    return { x: r.left + x, y: r.top + y, level: f.properties.level };
  };
  dc.robotScreen = function () {
    const p = state && state.pose;
    if (!p) return null;
    const r = canvas.getBoundingClientRect();
    const [x, y] = toScreen(p.x, p.y);
    return { x: r.left + x, y: r.top + y, level: p.level };
  };

  // ---------------------------------------------------------------- pointer
  let drag = null;
  canvas.addEventListener("pointerdown", (ev) => {
    drag = { x: ev.clientX, y: ev.clientY, cx: view.cx, cy: view.cy, moved: false };
    canvas.setPointerCapture(ev.pointerId);
  });
  canvas.addEventListener("pointermove", (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    if (Math.hypot(dx, dy) > 4) { drag.moved = true; canvas.classList.add("dragging"); $("popup").hidden = true; }
    if (drag.moved) { view.cx = drag.cx - dx / view.scale; view.cy = drag.cy + dy / view.scale; redraw(); }
  });
  canvas.addEventListener("pointerup", (ev) => {
    const d = drag;
    drag = null;
    canvas.classList.remove("dragging");
    if (!d || d.moved) { if (d && d.moved) { view.follow = false; $("follow").checked = false; } return; }
    const r = canvas.getBoundingClientRect();
    const f = placeAt(ev.clientX - r.left, ev.clientY - r.top);
    if (f) openPopup(f); else closePopup();
  });
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    const r = canvas.getBoundingClientRect();
    const px = ev.clientX - r.left, py = ev.clientY - r.top;
    const [wx, wy] = toWorld(px, py);
    view.scale = Math.min(200, Math.max(0.05, view.scale * Math.exp(-ev.deltaY * 0.0015)));
    const [nx, ny] = toWorld(px, py);
    view.cx += wx - nx;
    view.cy += wy - ny;
    $("popup").hidden = true;
    redraw();
  }, { passive: false });
  window.addEventListener("resize", redraw);
  $("fit").addEventListener("click", () => fit(view.level));
  $("follow").addEventListener("change", (ev) => { view.follow = ev.target.checked; follow(); });
  $("popup-go").addEventListener("click", () => { if (selected) goto(selected); });
  $("popup-close").addEventListener("click", closePopup);
  $("q").addEventListener("input", (ev) => search(ev.target.value));
  $("q").addEventListener("keydown", (ev) => {
    if (ev.key === "Enter") { const f = search(ev.target.value)[0]; if (f) { $("hits").textContent = ""; showPlace(f); } }
  });
  $("cancel").addEventListener("click", () => post("/api/cancel").then((r) => toast(r.ok ? "destination cancelled" : "cancel refused: " + r.error, !r.ok)));
  for (const action of ["pause", "resume", "release"]) {
    $(action).addEventListener("click", () => post("/api/control", { action }).then((r) => {
      toast(r.ok ? action + ": supervisor " + r.state + (r.reason ? " (" + r.reason + ")" : "") : action + " refused: " + r.error, !r.ok);
    }));
  }

  // ---------------------------------------------------------------- live state
  function follow() {
    const p = state && state.pose;
    if (!view.follow || !p) return;
    setLevel(p.level, false);
    const [x, y] = toScreen(p.x, p.y);
    const { w, h } = size();
    if (x < w * 0.2 || x > w * 0.8 || y < h * 0.2 || y > h * 0.8) { view.cx = p.x; view.cy = p.y; }
  }
  function supClass(s) {
    if (!s) return "badge";
    return "badge " + ({ active: "ok", teleop: "ok", idle: "warn", paused: "warn", stopped: "bad", estop: "bad" }[s.state] || "warn");
  }
  function applyState(s) {
    if (s.route) route = s.route; // sent only when it changed
    state = s;
    dc.state = s;
    dc.route = route;
    setText("robot", "robot " + s.robot);
    const sup = s.supervisor;
    setText("supervisor-badge", sup ? "supervisor " + sup.state : "supervisor -", supClass(sup));
    setText("sup-state", sup ? sup.state : "-");
    setText("sup-reason", sup ? (sup.reason || "-") + " " + age(sup.age_s) : "-");
    const it = s.intention;
    setText("dest", route.destination || "-");
    setText("mode", it ? it.mode + (it.arrived ? " (arrived)" : "") : "-");
    setText("next", it && !it.arrived ? it.next_maneuver + " in " + metres(it.dist_to_maneuver_m) : "-");
    setText("remaining", it ? metres(it.dist_remaining_m) + ", ETA " + duration(it.eta_s) : "-");
    setText("route-info", route.planned ? metres(route.length_m) + ", " + (route.maneuvers || []).map((m) => m.mode).join(", ") : "-");
    const c = s.command;
    setText("cmd", c ? c.source + ": v " + num(c.velocity, 2) + " m/s, w " + num(c.yaw_rate, 2) + " rad/s " + age(c.age_s) : "-");
    const sf = s.safe;
    setText("safe", sf ? "v " + num(sf.velocity, 2) + " m/s, w " + num(sf.yaw_rate, 2) + " rad/s " + age(sf.age_s) : "-");
    const b = s.behavior;
    setText("behavior", b ? b.state + (b.reason ? ": " + b.reason : "") : "-");
    setText("recoveries", b ? b.recoveries + " (attempts " + b.attempts + ")" : "-");
    const refused = sup ? Object.entries(sup.refused || {}) : [];
    setText("refused", refused.length ? refused.map(([k, n]) => k + " x" + n).join(", ") : "none");
    const p = s.pose;
    setText("pose", p ? "x " + num(p.x) + ", y " + num(p.y) + ", " + levelName(p.level) + ", yaw " + num(p.yaw * 180 / Math.PI, 0) + "\u00b0 " + age(p.age_s) : "-");
    setText("sigma", p ? (p.ellipse ? "2\u03c3 " + num(p.ellipse.a, 2) + " x " + num(p.ellipse.b, 2) + " m" : "-") + ", confidence " + num(p.confidence, 2) + (p.lost ? ", LOST" : "") : "-");
    const t = s.truth;
    setText("truth", t ? "x " + num(t.x) + ", y " + num(t.y) + ", " + levelName(t.level) + (p ? ", error " + num(Math.hypot(p.x - t.x, p.y - t.y), 2) + " m" : "") : "- (simulation only)");
    setText("frame-age", s.frame ? s.frame.width + "x" + s.frame.height + " " + age(s.frame.age_s) : "");
    const ev = $("events");
    const top = s.events.length ? s.events[0].stamp + s.events[0].text : "";
    if (ev.dataset.top !== top) {
      ev.dataset.top = top;
      ev.textContent = "";
      for (const e of s.events) {
        const li = document.createElement("li");
        const t0 = document.createElement("span");
        t0.className = "t";
        t0.textContent = new Date(e.stamp * 1000).toLocaleTimeString();
        li.appendChild(t0);
        li.appendChild(document.createTextNode(" " + e.text));
        ev.appendChild(li);
      }
    }
    markRobotLevel();
    follow();
    redraw();
  }
  let frameUrl = null;
  function applyFrame(blob) {
    const url = URL.createObjectURL(blob);
    $("frame").src = url;
    if (frameUrl) URL.revokeObjectURL(frameUrl);
    frameUrl = url;
    dc.frames = (dc.frames || 0) + 1;
  }
  let backoff = 500;
  function connect() {
    const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
    ws.binaryType = "blob";
    ws.onopen = () => { backoff = 500; setText("link", "live", "badge ok"); };
    ws.onmessage = (ev) => {
      if (typeof ev.data === "string") {
        const msg = JSON.parse(ev.data);
        if (msg.type === "state") applyState(msg);
      } else {
        applyFrame(ev.data);
      }
    };
    ws.onclose = () => {
      setText("link", "console disconnected: STOP may fail, use `decision-nav estop`", "badge bad");
      setTimeout(connect, backoff);
      backoff = Math.min(backoff * 2, 8000);
    };
  }

  // ---------------------------------------------------------------- start
  fetch("/api/map", { credentials: "same-origin" }).then((r) => r.json()).then((geo) => {
    map = geo;
    levels = geo.levels || [];
    places = geo.features.filter((f) => f.properties.layer === "place");
    dc.features = geo.features;
    buildLevels();
    setLevel(levels.length ? levels[0] : 0, false);
    fit(view.level);
    dc.ready = true;
    connect();
  }).catch((e) => toast("cannot load the map: " + e, true));
})();

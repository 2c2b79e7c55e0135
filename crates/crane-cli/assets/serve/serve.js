// crane serve: the live crane in the browser. The server (crates/crane-cli/src/serve) streams the
// crane's state over the WebSocket /ws 25 times a second (SI units: m, rad, s; commands in each
// drive's unit); a page opened with the drive address (#token=…) asks to drive and sends the
// operator's stick (keyboard, the buttons or a gamepad), targets clicked in the top view, the
// sway-suppression switch, stop and reset. Every other page watches.
// Frame: x along the rails, y along the bridge, z up; the trolley at z = 0, the load at the
// server's `load` (crane_model::State::load_position).
(function () {
  "use strict";
  const api = { connected: false, role: "watch", hello: null, state: null, states: 0, status: "", error: "", closed: null, stick: [0, 0, 0], why: null };
  window.craneServe = api;
  const DEG = 180 / Math.PI;
  const WINDOW_S = 20, TRAIL_S = 8;
  const COLORS = ["#1f77b4", "#d62728", "#2ca02c"];
  const $ = id => document.getElementById(id);
  const token = new URLSearchParams(location.hash.slice(1)).get("token");
  let ws = null, view = null, top = null, plots = null, retry = 0;

  // --- the connection
  function connect() {
    ws = new WebSocket(`${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`);
    ws.onopen = () => {
      api.connected = true; api.closed = null; retry = 0;
      setConn();
      if (token) send({ type: "drive", token });
    };
    ws.onclose = e => {
      api.connected = false; api.role = "watch";
      api.closed = { code: e.code, reason: e.reason };
      setConn(); setRole();
      // A connection closed for what this page sent is not tried again; a lost server is.
      if (![1003, 1008, 1009].includes(e.code)) setTimeout(connect, Math.min(5000, 1000 * ++retry));
    };
    ws.onmessage = e => {
      let m;
      try { m = JSON.parse(e.data); } catch (err) { return; }
      on(m);
    };
  }
  function send(m) { if (ws && ws.readyState === 1) ws.send(JSON.stringify(m)); }
  function setConn() {
    const c = $("conn");
    if (api.connected) { c.textContent = "live"; c.className = "good"; }
    else if (api.closed) { c.textContent = `disconnected (${api.closed.code}${api.closed.reason ? ": " + api.closed.reason : ""})`; c.className = "bad"; }
    else { c.textContent = "connecting…"; c.className = "bad"; }
  }
  function setRole() {
    document.body.classList.toggle("watching", api.role !== "drive");
    $("role").textContent = api.role === "drive" ? "driving" : "watching" + (token ? "" : " (open the drive address to drive)");
  }
  function setStatus(text, error) {
    const s = $("status");
    s.textContent = text;
    s.className = error ? "error" : "";
    if (error) api.error = text; else api.status = text;
  }

  function on(m) {
    if (m.type === "hello") {
      api.hello = m;
      $("title").textContent = `${m.experiment}: ${m.method}`;
      document.title = `crane serve: ${m.experiment}`;
      if (!view) view = makeView(m);
      if (!top) top = makeTop(m);
      if (!plots) plots = makePlots(m);
      setRole();
    } else if (m.type === "role") {
      api.role = m.role; api.why = m.why || null;
      setRole();
      if (m.why) setStatus(m.why, m.role !== "drive" && !!token);
      else setStatus("you drive: keyboard, the buttons or a gamepad; click the top view for a target", false);
    } else if (m.type === "state") {
      api.state = m; api.states++;
      update(m);
    } else if (m.type === "status") setStatus(m.text, false);
    else if (m.type === "error") setStatus(m.text, true);
  }

  // --- the stick: keyboard, on-screen buttons, gamepad
  const keys = new Set();
  const held = [0, 0, 0];
  const JOG_KEYS = ["ArrowLeft", "ArrowRight", "ArrowUp", "ArrowDown", "PageUp", "PageDown", "w", "s"];
  const norm = k => (k.length === 1 ? k.toLowerCase() : k);
  window.addEventListener("keydown", e => {
    if (e.target && e.target.tagName === "INPUT" && e.key === " ") return;
    const k = norm(e.key);
    if (JOG_KEYS.includes(k)) e.preventDefault();
    keys.add(k);
  });
  window.addEventListener("keyup", e => keys.delete(norm(e.key)));
  window.addEventListener("blur", () => keys.clear());
  function keyStick() {
    const s = [0, 0, 0];
    if (keys.has("ArrowRight")) s[0] += 1;
    if (keys.has("ArrowLeft")) s[0] -= 1;
    if (keys.has("ArrowUp")) s[1] += 1;
    if (keys.has("ArrowDown")) s[1] -= 1;
    if (keys.has("PageUp") || keys.has("w")) s[2] -= 1;
    if (keys.has("PageDown") || keys.has("s")) s[2] += 1;
    const k = keys.has("Shift") ? 1 / 3 : 1;
    return s.map(v => v * k);
  }
  for (const b of document.querySelectorAll("#jog button")) {
    const axis = Number(b.dataset.axis), dir = Number(b.dataset.dir);
    const release = () => { if (held[axis] === dir) held[axis] = 0; b.classList.remove("held"); };
    b.addEventListener("pointerdown", e => { held[axis] = dir; b.classList.add("held"); b.setPointerCapture(e.pointerId); });
    b.addEventListener("pointerup", release);
    b.addEventListener("pointercancel", release);
    b.addEventListener("lostpointercapture", release);
  }
  // The first connected gamepad: left stick x and y (up is +y), right stick vertical the hoist
  // (down lowers); a dead band of 0.12.
  function padStick() {
    const pads = navigator.getGamepads ? navigator.getGamepads() : [];
    const dz = v => (Math.abs(v) < 0.12 ? 0 : Math.max(-1, Math.min(1, v)));
    for (const p of pads) {
      if (!p || !p.connected) continue;
      const a = p.axes || [];
      return [dz(a[0] || 0), -dz(a[1] || 0), dz(a[3] || 0)];
    }
    return [0, 0, 0];
  }
  // Sent at once when it changes (a key, a button) and every 0.1 s while deflected (the server
  // releases a stick it has not heard of for stick_hold_s: a lost page lets the crane brake).
  let lastSent = [0, 0, 0], lastAt = 0;
  function pollStick() {
    let s = keyStick();
    for (let i = 0; i < 3; i++) if (held[i]) s[i] = held[i];
    if (s.every(v => v === 0)) s = padStick();
    s = s.map(v => (v === 0 ? 0 : v)); // no −0
    api.stick = s;
    if (api.role !== "drive") return;
    const now = performance.now();
    const changed = s.some((v, i) => v !== lastSent[i]);
    if (changed || (s.some(v => v !== 0) && now - lastAt > 100)) {
      send({ type: "stick", stick: s });
      lastSent = s; lastAt = now;
    }
  }
  setInterval(pollStick, 50);
  for (const ev of ["keydown", "keyup", "pointerdown", "pointerup", "pointercancel"]) window.addEventListener(ev, () => setTimeout(pollStick, 0));
  $("suppression").addEventListener("change", e => send({ type: "suppression", on: e.target.checked }));
  $("stop").addEventListener("click", () => send({ type: "stop" }));
  $("reset").addEventListener("click", () => send({ type: "reset" }));

  // --- the 3D view
  function makeView(h) {
    const box = $("scene");
    const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    renderer.setPixelRatio(window.devicePixelRatio || 1);
    box.appendChild(renderer.domElement);
    const scene = new THREE.Scene();
    scene.background = new THREE.Color(0xf4f6f8);
    scene.add(new THREE.AmbientLight(0xffffff, 0.7));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, -2, 3);
    scene.add(sun);
    const ws = h.workspace_m;
    const [x0, x1] = ws.x, [y0, y1] = ws.y, lmax = ws.l[1];
    const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, span = Math.max(x1 - x0, y1 - y0, lmax);
    const s = span / 1.2; // sizes scale with the crane
    const mat = (c, o) => new THREE.MeshStandardMaterial(Object.assign({ color: c, roughness: 0.6, metalness: 0.1 }, o || {}));
    const boxMesh = (sx, sy, sz, m) => new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz), m);
    for (const yr of [y0 - 0.04 * s, y1 + 0.04 * s]) {
      const rail = boxMesh(x1 - x0 + 0.12 * s, 0.025 * s, 0.025 * s, mat(0x555a60));
      rail.position.set(cx, yr, 0.04 * s);
      scene.add(rail);
    }
    const wsBox = new THREE.LineSegments(new THREE.EdgesGeometry(new THREE.BoxGeometry(x1 - x0, y1 - y0, lmax)), new THREE.LineBasicMaterial({ color: 0x8899aa }));
    wsBox.position.set(cx, cy, -lmax / 2);
    scene.add(wsBox);
    const grid = new THREE.GridHelper(span * 1.6, 16, 0xb0b8c0, 0xd8dde2);
    grid.rotation.x = Math.PI / 2;
    grid.position.set(cx, cy, -lmax - 0.01 * s);
    scene.add(grid);
    const bridge = boxMesh(0.02 * s, y1 - y0 + 0.08 * s, 0.02 * s, mat(0x2f4f6f));
    const trolley = boxMesh(0.05 * s, 0.05 * s, 0.03 * s, mat(0x3a6ea5));
    const load = new THREE.Mesh(new THREE.SphereGeometry(0.022 * s, 24, 16), mat(0xd62728));
    const ropeG = new THREE.BufferGeometry();
    ropeG.setAttribute("position", new THREE.BufferAttribute(new Float32Array(6), 3));
    const rope = new THREE.Line(ropeG, new THREE.LineBasicMaterial({ color: 0x222222 }));
    const trailN = Math.ceil(TRAIL_S * 25) + 2;
    const trailG = new THREE.BufferGeometry();
    trailG.setAttribute("position", new THREE.BufferAttribute(new Float32Array(trailN * 3), 3));
    const trail = new THREE.Line(trailG, new THREE.LineBasicMaterial({ color: 0xd62728, transparent: true, opacity: 0.6 }));
    const ring = new THREE.Mesh(new THREE.TorusGeometry(0.03 * s, 0.005 * s, 8, 24), mat(0x00a050));
    ring.visible = false;
    for (const o of [rope, trail]) o.frustumCulled = false;
    for (const o of [bridge, trolley, load, rope, trail, ring]) scene.add(o);
    const camera = new THREE.PerspectiveCamera(40, 1, 0.01 * s, 50 * s);
    camera.up.set(0, 0, 1);
    const target = new THREE.Vector3(cx, cy, -lmax * 0.35);
    let az = -0.9, el = 0.45, dist = span * 2.9;
    const place = () => {
      camera.position.set(target.x + dist * Math.cos(el) * Math.cos(az), target.y + dist * Math.cos(el) * Math.sin(az), target.z + dist * Math.sin(el));
      camera.lookAt(target);
    };
    let drag = null;
    const c = renderer.domElement;
    c.addEventListener("pointerdown", e => { drag = [e.clientX, e.clientY]; c.setPointerCapture(e.pointerId); });
    c.addEventListener("pointermove", e => {
      if (!drag) return;
      az -= (e.clientX - drag[0]) * 0.01;
      el = Math.max(-0.2, Math.min(1.5, el + (e.clientY - drag[1]) * 0.01));
      drag = [e.clientX, e.clientY];
      place(); render();
    });
    c.addEventListener("pointerup", () => { drag = null; });
    c.addEventListener("wheel", e => { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); place(); render(); }, { passive: false });
    const render = () => renderer.render(scene, camera);
    const resize = () => {
      const w = box.clientWidth || 600, hh = box.clientHeight || 400;
      renderer.setSize(w, hh, false);
      c.style.width = w + "px"; c.style.height = hh + "px";
      camera.aspect = w / hh; camera.updateProjectionMatrix();
      render();
    };
    const points = [];
    function track(m) {
      points.push(m.load);
      while (points.length > trailN) points.shift();
    }
    function show(m) {
      const [x, y] = m.trolley, [lx, ly, lz] = m.load;
      bridge.position.set(x, cy, 0.04 * s);
      trolley.position.set(x, y, 0.012 * s);
      load.position.set(lx, ly, lz);
      const rp = rope.geometry.attributes.position;
      rp.setXYZ(0, x, y, 0); rp.setXYZ(1, lx, ly, lz); rp.needsUpdate = true;
      const tp = trail.geometry.attributes.position;
      points.forEach((p, i) => tp.setXYZ(i, p[0], p[1], p[2]));
      tp.needsUpdate = true;
      trail.geometry.setDrawRange(0, points.length);
      ring.visible = !!m.target;
      if (m.target) ring.position.set(m.target[0], m.target[1], -m.rope);
      render();
    }
    window.addEventListener("resize", resize);
    place(); resize();
    return { track, show, resize, clear: () => { points.length = 0; } };
  }

  // --- the top view: the workspace, the operator's room (where targets may be), trolley, load,
  // the load's trail and the target; a click asks for an automatic move there.
  function makeTop(h) {
    const c = $("top"), ctx = c.getContext("2d");
    const ws = h.workspace_m, room = h.room_m;
    let scale = 1, ox = 0, oy = 0;
    const fit = () => {
      const w = c.clientWidth || 420, hh = c.clientHeight || 240, dpr = window.devicePixelRatio || 1;
      c.width = Math.round(w * dpr); c.height = Math.round(hh * dpr);
      ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
      const pad = 18;
      scale = Math.min((w - 2 * pad) / (ws.x[1] - ws.x[0]), (hh - 2 * pad) / (ws.y[1] - ws.y[0]));
      ox = (w - scale * (ws.x[1] - ws.x[0])) / 2 - scale * ws.x[0];
      oy = (hh + scale * (ws.y[1] - ws.y[0])) / 2 + scale * ws.y[0];
    };
    const px = x => ox + scale * x, py = y => oy - scale * y;
    const trail = [];
    let last = null;
    function draw() {
      const w = c.clientWidth || 420, hh = c.clientHeight || 240;
      ctx.clearRect(0, 0, w, hh);
      ctx.strokeStyle = "#8899aa"; ctx.lineWidth = 1; ctx.setLineDash([]);
      ctx.strokeRect(px(ws.x[0]), py(ws.y[1]), scale * (ws.x[1] - ws.x[0]), scale * (ws.y[1] - ws.y[0]));
      ctx.fillStyle = "rgba(0,160,80,0.06)";
      ctx.fillRect(px(room.x[0]), py(room.y[1]), scale * (room.x[1] - room.x[0]), scale * (room.y[1] - room.y[0]));
      ctx.strokeStyle = "#00a050"; ctx.setLineDash([4, 3]);
      ctx.strokeRect(px(room.x[0]), py(room.y[1]), scale * (room.x[1] - room.x[0]), scale * (room.y[1] - room.y[0]));
      ctx.setLineDash([]);
      ctx.fillStyle = "#777"; ctx.font = "11px system-ui";
      ctx.fillText("x →", px(ws.x[1]) - 24, py(ws.y[0]) + 13);
      ctx.fillText("y ↑", px(ws.x[0]) - 16, py(ws.y[1]) + 4);
      if (trail.length > 1) {
        ctx.strokeStyle = "rgba(214,39,40,0.6)"; ctx.beginPath();
        trail.forEach((p, i) => (i ? ctx.lineTo(px(p[0]), py(p[1])) : ctx.moveTo(px(p[0]), py(p[1]))));
        ctx.stroke();
      }
      if (!last) return;
      if (last.target) {
        ctx.strokeStyle = "#00a050"; ctx.lineWidth = 2;
        ctx.beginPath(); ctx.arc(px(last.target[0]), py(last.target[1]), 7, 0, 2 * Math.PI); ctx.stroke();
        ctx.lineWidth = 1;
      }
      ctx.fillStyle = "#3a6ea5";
      ctx.fillRect(px(last.trolley[0]) - 5, py(last.trolley[1]) - 5, 10, 10);
      ctx.strokeStyle = "#222";
      ctx.beginPath(); ctx.moveTo(px(last.trolley[0]), py(last.trolley[1])); ctx.lineTo(px(last.load[0]), py(last.load[1])); ctx.stroke();
      ctx.fillStyle = "#d62728";
      ctx.beginPath(); ctx.arc(px(last.load[0]), py(last.load[1]), 4, 0, 2 * Math.PI); ctx.fill();
    }
    c.addEventListener("click", e => {
      const r = c.getBoundingClientRect();
      const x = (e.clientX - r.left - ox) / scale, y = (oy - (e.clientY - r.top)) / scale;
      if (api.role !== "drive") { setStatus("this page watches: targets need the drive address", true); return; }
      send({ type: "target", to: [Number(x.toFixed(4)), Number(y.toFixed(4))] });
    });
    window.addEventListener("resize", () => { fit(); draw(); });
    fit(); draw();
    return {
      track(m) {
        trail.push([m.load[0], m.load[1]]);
        while (trail.length > TRAIL_S * 25) trail.shift();
      },
      show(m) { last = m; draw(); },
      toCanvas: (x, y) => [px(x), py(y)],
      clear: () => { trail.length = 0; },
    };
  }

  // --- live plots (uPlot) of the last WINDOW_S seconds: swing, positions with their
  // references, commands.
  function makePlots(h) {
    const box = $("plots");
    const size = () => ({ width: Math.max(200, box.clientWidth - 8), height: Math.max(90, box.clientHeight / 3 - 52) });
    const cols = { t: [], tx: [], ty: [], x: [], y: [], l: [], xr: [], yr: [], lr: [], ux: [], uy: [], ul: [] };
    const mk = (el, title, unit, traces) => {
      const series = [{ label: "t [s]" }].concat(traces.map(([label, , color, dash]) => ({ label, stroke: color, width: dash ? 1 : 1.6, dash })));
      const u = new uPlot(Object.assign({ title, series, scales: { x: { time: false } }, axes: [{}, { label: unit, size: 55 }], legend: { live: false } }, size()),
        [[]].concat(traces.map(() => [])), $(el));
      return { u, traces };
    };
    const unit = (h.command_unit || [""])[0];
    const ps = [
      mk("plot-swing", "swing", "deg", [["θx", "tx", COLORS[0]], ["θy", "ty", COLORS[1], [6, 4]]]),
      mk("plot-pos", "positions and references", "m", [["x", "x", COLORS[0]], ["y", "y", COLORS[1]], ["l", "l", COLORS[2]], ["x_ref", "xr", COLORS[0], [3, 3]], ["y_ref", "yr", COLORS[1], [3, 3]], ["l_ref", "lr", COLORS[2], [3, 3]]]),
      mk("plot-cmd", "commands", unit, [["u_x", "ux", COLORS[0]], ["u_y", "uy", COLORS[1], [6, 4]], ["u_l", "ul", COLORS[2], [2, 3]]]),
    ];
    function add(m) {
      if (cols.t.length && m.t < cols.t[cols.t.length - 1]) for (const k in cols) cols[k].length = 0; // a reset
      const r = m.reference || [null, null, null];
      const v = { t: m.t, tx: m.swing[0] * DEG, ty: m.swing[1] * DEG, x: m.trolley[0], y: m.trolley[1], l: m.rope, xr: r[0], yr: r[1], lr: r[2], ux: m.command[0], uy: m.command[1], ul: m.command[2] };
      for (const k in cols) cols[k].push(v[k]);
      while (cols.t.length && cols.t[0] < m.t - WINDOW_S) for (const k in cols) cols[k].shift();
    }
    function redraw() {
      for (const p of ps) p.u.setData([cols.t.slice()].concat(p.traces.map(tr => cols[tr[1]].slice())));
    }
    window.addEventListener("resize", () => { for (const p of ps) p.u.setSize(size()); });
    return { add, redraw, samples: () => cols.t.length };
  }

  // --- one state: taken at once (cheap: the page never falls behind the stream), drawn at the
  // next animation frame (the newest state; none while the page is hidden). A frame's cost is
  // kept in craneServe.frameMs for a slow machine's diagnosis.
  let lastT = -1, latest = null, queued = false;
  function update(m) {
    if (m.t < lastT) { if (view) view.clear(); if (top) top.clear(); }
    lastT = m.t;
    latest = m;
    if (view) view.track(m);
    if (top) top.track(m);
    if (plots) plots.add(m);
    if (!queued) { queued = true; requestAnimationFrame(frame); }
  }
  function frame() {
    queued = false;
    const m = latest, t0 = performance.now();
    if (view) view.show(m);
    if (top) top.show(m);
    if (plots) plots.redraw();
    $("clock").textContent = `t = ${m.t.toFixed(2)} s · ${m.watchers} page${m.watchers === 1 ? "" : "s"}${m.driven ? ", one drives" : ", nobody drives"}`;
    const mode = m.mode === "auto" ? `automatic → (${m.target[0].toFixed(3)}, ${m.target[1].toFixed(3)}) m` : m.held ? "manual (held after a stop)" : "manual";
    $("mode").textContent = `${mode} · ${m.zone}`;
    $("fault").textContent = m.fault ? `fault: ${m.fault}` : "";
    const sup = $("suppression");
    if (document.activeElement !== sup) sup.checked = m.suppression;
    const u = (api.hello && api.hello.command_unit) || ["", "", ""];
    $("hud").textContent =
      `trolley  x ${(m.trolley[0] * 1e3).toFixed(1)} mm  y ${(m.trolley[1] * 1e3).toFixed(1)} mm\n` +
      `rope     ${(m.rope * 1e3).toFixed(1)} mm\n` +
      `swing    θx ${(m.swing[0] * DEG).toFixed(2)}°  θy ${(m.swing[1] * DEG).toFixed(2)}°\n` +
      `command  ${m.command.map((c, i) => c.toFixed(2) + " " + u[i]).join("  ")}\n` +
      `stick    ${m.stick.map(v => v.toFixed(2)).join("  ")}`;
    api.frameMs = 0.8 * (api.frameMs || 0) + 0.2 * (performance.now() - t0);
  }

  // For tests and scripts: where the top view draws a point, so a click can be aimed.
  api.topPoint = (x, y) => {
    if (!top) return null;
    const r = $("top").getBoundingClientRect();
    const [cx, cy] = top.toCanvas(x, y);
    return [r.left + cx, r.top + cy];
  };
  setConn();
  setRole();
  connect();
})();

// crane view: a run (or a comparison's runs) animated in 3D from its log, with linked plots.
// The data is the JSON block `crane-data` that `crane view` embedded: per run the log's columns
// as integers of a quantum `q` each, delta-coded, decoded here (value = q · cumulative sum).
// Frame: x along the rails, y along the bridge, z up; the trolley at z = 0, the load at
// [x + l·sinθx·cosθy, y + l·sinθy, −l·cosθx·cosθy] (crane_model::State::load_position).
(function () {
  "use strict";
  const api = { ready: false, error: null };
  window.craneView = api;
  const D = JSON.parse(document.getElementById("crane-data").textContent);
  const COLORS = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22", "#393b79", "#637939"];
  const ZONE_SHADE = { accelerating: "rgba(44,160,44,0.13)", decelerating: "rgba(255,127,14,0.16)", settling: "rgba(148,103,189,0.16)", dwell: "rgba(0,0,0,0.06)", stopping: "rgba(214,39,40,0.18)" };
  const DEG = 180 / Math.PI;

  function decode(c) {
    const out = new Float64Array(c.d.length);
    let acc = 0;
    for (let i = 0; i < c.d.length; i++) { acc += c.d[i]; out[i] = acc * c.q; }
    return out;
  }
  const runs = D.runs.map((r, k) => {
    const cols = {};
    for (const name in r.cols) cols[name] = decode(r.cols[name]);
    const t = decode(r.t);
    const n = t.length;
    const lx = new Float64Array(n), ly = new Float64Array(n), lz = new Float64Array(n);
    for (let i = 0; i < n; i++) {
      const l = cols.l[i], tx = cols.theta_x[i], ty = cols.theta_y[i];
      lx[i] = cols.x[i] + l * Math.sin(tx) * Math.cos(ty);
      ly[i] = cols.y[i] + l * Math.sin(ty);
      lz[i] = -l * Math.cos(tx) * Math.cos(ty);
    }
    return { method: r.method, metrics: r.metrics, events: r.events, zones: r.zones, t, cols, lx, ly, lz, n, color: D.runs.length === 1 ? "#d62728" : COLORS[k % COLORS.length] };
  });
  const multi = runs.length > 1;
  const T0 = Math.min(...runs.map(r => r.t[0]));
  const T1 = Math.max(...runs.map(r => r.t[r.n - 1]));

  // The sample at or before t, and the fraction to the next one.
  function locate(r, t) {
    const a = r.t;
    if (t <= a[0]) return [0, 0];
    if (t >= a[r.n - 1]) return [r.n - 1, 0];
    let lo = 0, hi = r.n - 1;
    while (hi - lo > 1) { const m = (lo + hi) >> 1; if (a[m] <= t) lo = m; else hi = m; }
    return [lo, (t - a[lo]) / (a[hi] - a[lo])];
  }
  function at(r, arr, i, f) { return f === 0 ? arr[i] : arr[i] + f * (arr[i + 1] - arr[i]); }
  function zoneAt(r, i) {
    let z = "";
    for (const [k, name] of r.zones) { if (k <= i) z = name; else break; }
    return z;
  }

  // --- header
  document.getElementById("title").textContent = D.title;
  document.getElementById("info").textContent = runs.map(r => {
    const m = r.metrics || {};
    const sw = m.max_swing_deg ? `max swing ${Math.max(m.max_swing_deg.x ?? 0, m.max_swing_deg.y ?? 0).toFixed(2)}°` : "";
    return `${r.method}: ${m.outcome ?? ""} ${sw}`.trim();
  }).join(" · ");
  const legend = document.getElementById("legend");
  if (runs.length > 1) {
    legend.innerHTML = "";
    for (const r of runs) {
      const row = document.createElement("div");
      const dot = document.createElement("span");
      dot.style.background = r.color;
      row.appendChild(dot);
      row.appendChild(document.createTextNode(r.method));
      legend.appendChild(row);
    }
  } else legend.remove();

  // --- 3D scene
  const box = document.getElementById("scene");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  box.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0xf4f6f8);
  scene.add(new THREE.AmbientLight(0xffffff, 0.7));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(1, -2, 3);
  scene.add(sun);
  const ws = (D.scene && D.scene.workspace) || (() => {
    // Without scene.json: the box the paths span.
    let x = [Infinity, -Infinity], y = [Infinity, -Infinity], l = [Infinity, -Infinity];
    for (const r of runs) for (let i = 0; i < r.n; i++) {
      x = [Math.min(x[0], r.cols.x[i]), Math.max(x[1], r.cols.x[i])];
      y = [Math.min(y[0], r.cols.y[i]), Math.max(y[1], r.cols.y[i])];
      l = [Math.min(l[0], r.cols.l[i]), Math.max(l[1], r.cols.l[i])];
    }
    return { x: [x[0] - 0.05, x[1] + 0.05], y: [y[0] - 0.05, y[1] + 0.05], l: [Math.max(0, l[0] - 0.05), l[1] + 0.05] };
  })();
  const [x0, x1] = ws.x, [y0, y1] = ws.y, lmax = ws.l[1];
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2, span = Math.max(x1 - x0, y1 - y0, lmax);
  const mat = (c, o) => new THREE.MeshStandardMaterial(Object.assign({ color: c, roughness: 0.6, metalness: 0.1 }, o || {}));
  function boxMesh(sx, sy, sz, m) { return new THREE.Mesh(new THREE.BoxGeometry(sx, sy, sz), m); }
  // Rails along x at both ends of the bridge, a little above the trolley.
  const railZ = 0.04, bw = 0.02;
  for (const yr of [y0 - 0.04, y1 + 0.04]) {
    const rail = boxMesh(x1 - x0 + 0.12, 0.025, 0.025, mat(0x555a60));
    rail.position.set(cx, yr, railZ);
    scene.add(rail);
  }
  // The workspace: x × y × [−l_max, 0], and the floor grid below it.
  const wsBox = new THREE.LineSegments(
    new THREE.EdgesGeometry(new THREE.BoxGeometry(x1 - x0, y1 - y0, lmax)),
    new THREE.LineBasicMaterial({ color: 0x8899aa }));
  wsBox.position.set(cx, cy, -lmax / 2);
  scene.add(wsBox);
  const grid = new THREE.GridHelper(span * 1.6, 16, 0xb0b8c0, 0xd8dde2);
  grid.rotation.x = Math.PI / 2;
  grid.position.set(cx, cy, -lmax - 0.01);
  scene.add(grid);
  // Targets: where the load hangs on arrival, a ring and a thin line up to the trolley's plane.
  const targets = (D.scene && D.scene.targets) || [];
  for (const tg of targets) {
    const ring = new THREE.Mesh(new THREE.TorusGeometry(0.025, 0.004, 8, 24), mat(0x00a050));
    ring.position.set(tg[0], tg[1], -tg[2]);
    scene.add(ring);
    const g = new THREE.BufferGeometry().setFromPoints([new THREE.Vector3(tg[0], tg[1], 0), new THREE.Vector3(tg[0], tg[1], -lmax)]);
    scene.add(new THREE.Line(g, new THREE.LineDashedMaterial({ color: 0x00a050, dashSize: 0.02, gapSize: 0.015 })).computeLineDistances());
  }
  const TRAIL_S = 8;
  const parts = runs.map((r, k) => {
    const c = new THREE.Color(r.color);
    const alpha = runs.length > 1 ? 0.55 : 1;
    const bridge = boxMesh(bw, y1 - y0 + 0.08, 0.02, mat(0x2f4f6f, { transparent: alpha < 1, opacity: alpha }));
    const trolley = boxMesh(0.05, 0.05, 0.03, mat(runs.length > 1 ? c : 0x3a6ea5, { transparent: alpha < 1, opacity: alpha }));
    const load = new THREE.Mesh(new THREE.SphereGeometry(0.022, 24, 16), mat(c));
    load.name = "load";
    load.userData.method = r.method;
    const ropeG = new THREE.BufferGeometry();
    ropeG.setAttribute("position", new THREE.BufferAttribute(new Float32Array(6), 3));
    const rope = new THREE.Line(ropeG, new THREE.LineBasicMaterial({ color: 0x222222 }));
    const trailN = Math.ceil(TRAIL_S / Math.max(1e-3, (r.t[r.n - 1] - r.t[0]) / Math.max(1, r.n - 1))) + 2;
    const trailG = new THREE.BufferGeometry();
    trailG.setAttribute("position", new THREE.BufferAttribute(new Float32Array(trailN * 3), 3));
    const trail = new THREE.Line(trailG, new THREE.LineBasicMaterial({ color: c, transparent: true, opacity: 0.7 }));
    trail.frustumCulled = false;
    rope.frustumCulled = false;
    for (const o of [bridge, trolley, load, rope, trail]) scene.add(o);
    return { bridge, trolley, load, rope, trail, trailN };
  });
  const camera = new THREE.PerspectiveCamera(40, 1, 0.01, 50);
  camera.up.set(0, 0, 1);
  const target = new THREE.Vector3(cx, cy, -lmax * 0.35);
  let az = -0.9, el = 0.45, dist = span * 2.9;
  function placeCamera() {
    camera.position.set(target.x + dist * Math.cos(el) * Math.cos(az), target.y + dist * Math.cos(el) * Math.sin(az), target.z + dist * Math.sin(el));
    camera.lookAt(target);
  }
  let drag = null;
  renderer.domElement.addEventListener("pointerdown", e => { drag = [e.clientX, e.clientY]; renderer.domElement.setPointerCapture(e.pointerId); });
  renderer.domElement.addEventListener("pointermove", e => {
    if (!drag) return;
    az -= (e.clientX - drag[0]) * 0.01;
    el = Math.max(-0.2, Math.min(1.5, el + (e.clientY - drag[1]) * 0.01));
    drag = [e.clientX, e.clientY];
    placeCamera(); render();
  });
  renderer.domElement.addEventListener("pointerup", () => { drag = null; });
  renderer.domElement.addEventListener("wheel", e => { e.preventDefault(); dist *= Math.exp(e.deltaY * 0.001); placeCamera(); render(); }, { passive: false });
  function resize() {
    const w = box.clientWidth || 600, h = box.clientHeight || 400;
    renderer.setSize(w, h, false);
    renderer.domElement.style.width = w + "px";
    renderer.domElement.style.height = h + "px";
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
    for (const p of plots) p.setSize(plotSize());
    render();
  }
  function render() { renderer.render(scene, camera); }

  // --- plots (uPlot): swing, positions, commands; one trace per method and signal.
  const plotsBox = document.getElementById("plots");
  function plotSize() { return { width: Math.max(200, plotsBox.clientWidth - 8), height: Math.max(120, plotsBox.clientHeight / 3 - (multi ? 34 : 62)) }; }
  let now = T0;
  const cursorPlugin = {
    hooks: {
      drawClear: [u => {
        // Zone bands of the first run.
        const r = runs[0], ctx = u.ctx, top = u.bbox.top, h = u.bbox.height;
        for (let k = 0; k < r.zones.length; k++) {
          const shade = ZONE_SHADE[r.zones[k][1]];
          if (!shade) continue;
          const a = r.t[r.zones[k][0]], b = k + 1 < r.zones.length ? r.t[r.zones[k + 1][0]] : r.t[r.n - 1];
          const xa = u.valToPos(a, "x", true), xb = u.valToPos(b, "x", true);
          ctx.fillStyle = shade;
          ctx.fillRect(xa, top, xb - xa, h);
        }
      }],
      draw: [u => {
        const x = u.valToPos(now, "x", true), ctx = u.ctx;
        ctx.save();
        ctx.setLineDash([]);
        ctx.strokeStyle = "#000";
        ctx.lineWidth = 1.5 * (window.devicePixelRatio || 1);
        ctx.beginPath(); ctx.moveTo(x, u.bbox.top); ctx.lineTo(x, u.bbox.top + u.bbox.height); ctx.stroke();
        ctx.restore();
      }],
    },
  };
  const base = runs[0];
  // Every run's columns on the first run's time line (the runs share Ts and start).
  function onBase(r, arr, f) {
    const out = new Array(base.n);
    for (let i = 0; i < base.n; i++) {
      const [j, g] = locate(r, base.t[i]);
      out[i] = base.t[i] > r.t[r.n - 1] ? null : f(at(r, arr, j, g));
    }
    return out;
  }
  function makePlot(el, title, unit, traces) {
    const series = [{ label: "t [s]" }];
    const data = [Array.from(base.t)];
    for (const tr of traces) {
      series.push({ label: tr.label, stroke: tr.color, width: tr.width || 1.2, dash: tr.dash, spanGaps: false });
      data.push(tr.values);
    }
    const opts = Object.assign({ title, plugins: [cursorPlugin], series, scales: { x: { time: false } }, axes: [{}, { label: unit, size: 55 }], legend: { show: !multi, live: true } }, plotSize());
    const u = new uPlot(opts, data, document.getElementById(el));
    u.over.addEventListener("click", e => setTime(u.posToVal(e.offsetX, "x")));
    return u;
  }
  const id = v => v;
  const swingTraces = [], posTraces = [], cmdTraces = [];
  runs.forEach((r, k) => {
    const c = r.color, name = multi ? r.method + " " : "";
    const col = multi ? c : null;
    swingTraces.push({ label: name + "θx", color: col || COLORS[0], width: 2, values: onBase(r, r.cols.theta_x, v => v * DEG) });
    swingTraces.push({ label: name + "θy", color: col || COLORS[1], dash: [6, 4], values: onBase(r, r.cols.theta_y, v => v * DEG) });
    posTraces.push({ label: name + "x", color: col || COLORS[0], values: onBase(r, r.cols.x, id) });
    posTraces.push({ label: name + "y", color: col || COLORS[1], dash: [6, 4], values: onBase(r, r.cols.y, id) });
    if (!multi) {
      posTraces.push({ label: "l", color: COLORS[2], values: onBase(r, r.cols.l, id) });
      for (const [a, cc] of [["x_ref", COLORS[0]], ["y_ref", COLORS[1]], ["l_ref", COLORS[2]]])
        if (r.cols[a]) posTraces.push({ label: a, color: cc, dash: [3, 3], width: 1, values: onBase(r, r.cols[a], id) });
    }
    for (const [a, cc, dash] of [["u_x", COLORS[0]], ["u_y", COLORS[1], [6, 4]], ["u_l", COLORS[2], [2, 3]]]) {
      if (multi && a === "u_l") continue;
      if (r.cols[a]) cmdTraces.push({ label: name + a, color: col || cc, dash: multi ? dash : undefined, values: onBase(r, r.cols[a], id) });
    }
  });
  const plots = [
    makePlot("plot-swing", multi ? "swing: θx solid, θy dashed" : "swing", "deg", swingTraces),
    makePlot("plot-pos", multi ? "trolley: x solid, y dashed" : "positions and references", "m", posTraces),
    makePlot("plot-cmd", multi ? "commands: u_x solid, u_y dashed" : "commands", D.command_unit || "", cmdTraces),
  ];

  // --- time
  const slider = document.getElementById("slider"), clock = document.getElementById("clock"), zoneEl = document.getElementById("zone");
  slider.min = T0; slider.max = T1;
  slider.step = (base.t[1] - base.t[0]) || 0.01;
  const v3 = (x, y, z) => new THREE.Vector3(x, y, z);
  let current = [];
  function setTime(t) {
    t = Math.max(T0, Math.min(T1, Number(t)));
    if (!Number.isFinite(t)) return;
    now = t;
    current = runs.map((r, k) => {
      const [i, f] = locate(r, t);
      const x = at(r, r.cols.x, i, f), y = at(r, r.cols.y, i, f);
      const lx = at(r, r.lx, i, f), ly = at(r, r.ly, i, f), lz = at(r, r.lz, i, f);
      const p = parts[k];
      p.bridge.position.set(x, cy, railZ);
      p.trolley.position.set(x, y, 0.012);
      p.load.position.set(lx, ly, lz);
      const rp = p.rope.geometry.attributes.position;
      rp.setXYZ(0, x, y, 0); rp.setXYZ(1, lx, ly, lz); rp.needsUpdate = true;
      const tp = p.trail.geometry.attributes.position;
      const from = Math.max(0, i - p.trailN + 2);
      let m = 0;
      for (let j = from; j <= i; j++, m++) tp.setXYZ(m, r.lx[j], r.ly[j], r.lz[j]);
      tp.setXYZ(m++, lx, ly, lz);
      tp.needsUpdate = true;
      p.trail.geometry.setDrawRange(0, m);
      p.trail.visible = document.getElementById("trail").checked;
      return { method: r.method, index: i, zone: zoneAt(r, i), trolley: { x, y }, load: { x: lx, y: ly, z: lz } };
    });
    slider.value = t;
    clock.textContent = `t = ${t.toFixed(2)} s`;
    zoneEl.textContent = multi ? "" : `zone: ${current[0].zone}`;
    for (const u of plots) u.redraw(false, false);
    render();
  }
  slider.addEventListener("input", () => { pause(); setTime(slider.value); });
  document.getElementById("trail").addEventListener("change", () => setTime(now));
  let playing = false, last = 0;
  const playBtn = document.getElementById("play"), speedSel = document.getElementById("speed");
  function pause() { playing = false; playBtn.innerHTML = "&#9654; play"; }
  function frame(ts) {
    if (!playing) return;
    const dt = last ? (ts - last) / 1000 : 0;
    last = ts;
    let t = now + dt * Number(speedSel.value);
    if (t >= T1) { t = T1; pause(); }
    setTime(t);
    requestAnimationFrame(frame);
  }
  playBtn.addEventListener("click", () => {
    if (playing) { pause(); return; }
    if (now >= T1) setTime(T0);
    playing = true; last = 0; playBtn.innerHTML = "&#10074;&#10074; pause";
    requestAnimationFrame(frame);
  });
  window.addEventListener("resize", resize);

  // --- the read-only API for tests and scripts
  api.setTime = t => { pause(); setTime(t); return api.state(); };
  api.state = () => ({ t: now, trolley: current[0].trolley, load: current[0].load, zone: current[0].zone, runs: current.map(c => ({ method: c.method, trolley: c.trolley, load: c.load })) });
  api.loads = () => scene.children.filter(o => o.name === "load").map(o => o.userData.method);
  api.range = () => ({ t0: T0, t1: T1 });
  placeCamera();
  resize();
  setTime(T0);
  api.ready = true;
})();

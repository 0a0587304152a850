/* murkit 3-D replay: module boxes with body axes, connections and camera cones drawn on a 2-D canvas with a
 * small orthographic projection of its own (no WebGL, no library). Data: the JSON block #murkit-data, key
 * "replay" (written by murkit.report.html).
 *
 * Frames: the data are NED (x North, y East, z Down) with quaternions body->NED, scalar first. For display the
 * world is drawn East-North-Up, (E, N, -D), a proper rotation of NED, so that "up" on the screen is up in the
 * water; body axes are drawn as they are (body z points down through the keel).
 */
(function () {
  "use strict";

  const dataNode = document.getElementById("murkit-data");
  const canvas = document.getElementById("replay-canvas");
  if (!dataNode || !canvas) {
    return;
  }
  const R = JSON.parse(dataNode.textContent).replay;
  if (!R || !R.t || R.t.length === 0) {
    return;
  }
  const ctx = canvas.getContext("2d");
  R.moduleIndex = {};
  R.modules.forEach((m, i) => {
    R.moduleIndex[m.name] = i;
  });
  const slider = document.getElementById("replay-slider");
  const playButton = document.getElementById("replay-play");
  const speedSelect = document.getElementById("replay-speed");
  const timeLabel = document.getElementById("replay-time");
  const eventStrip = document.getElementById("replay-events");
  const eventList = document.getElementById("replay-event-list");

  const T = R.t;
  const N = T.length;
  const t0 = T[0];
  const tEnd = T[N - 1];
  const EVENT_COLOURS = { connect: "#2ca02c", disconnect: "#d62728", docked: "#1f77b4" };

  /* ---- math ---------------------------------------------------------------------------------------------- */

  /** R_nb of a unit quaternion [w, x, y, z] (R = I + 2 w S(e) + 2 S(e)^2), as rows. */
  function quatToMatrix(q) {
    const w = q[0], x = q[1], y = q[2], z = q[3];
    return [
      [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
      [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
      [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ];
  }

  function mulVec(M, v) {
    return [
      M[0][0] * v[0] + M[0][1] * v[1] + M[0][2] * v[2],
      M[1][0] * v[0] + M[1][1] * v[1] + M[1][2] * v[2],
      M[2][0] * v[0] + M[2][1] * v[1] + M[2][2] * v[2],
    ];
  }

  function add(a, b) {
    return [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
  }

  /** NED (m) -> display East-North-Up (m). */
  function toDisplay(p) {
    return [p[1], p[0], -p[2]];
  }

  function yawOf(q) {
    return Math.atan2(2 * (q[0] * q[3] + q[1] * q[2]), 1 - 2 * (q[2] * q[2] + q[3] * q[3]));
  }

  /** World (NED) corners of module i's box at frame k; corner j has bit 0/1/2 of j setting +x/+y/+z. */
  function boxCornersWorld(k, i) {
    const m = R.modules[i];
    const Rm = quatToMatrix(m.q[k]);
    const corners = [];
    for (let j = 0; j < 8; j++) {
      const c = [
        (j & 1 ? 1 : -1) * m.size[0] / 2,
        (j & 2 ? 1 : -1) * m.size[1] / 2,
        (j & 4 ? 1 : -1) * m.size[2] / 2,
      ];
      corners.push(add(m.p[k], mulVec(Rm, c)));
    }
    return corners;
  }

  /** Connections shown at time t: t_on <= t < t_off (inclusive at the end of the run). */
  function activeConnections(t) {
    return R.connections.filter((c) => t >= c.t_on && (t < c.t_off || c.t_off >= tEnd));
  }

  /* ---- view ---------------------------------------------------------------------------------------------- */

  let lo = [Infinity, Infinity, Infinity];
  let hi = [-Infinity, -Infinity, -Infinity];
  let maxSize = 0;
  for (const m of R.modules) {
    maxSize = Math.max(maxSize, m.size[0], m.size[1], m.size[2]);
    for (const p of m.p) {
      const d = toDisplay(p);
      for (let a = 0; a < 3; a++) {
        lo[a] = Math.min(lo[a], d[a]);
        hi[a] = Math.max(hi[a], d[a]);
      }
    }
  }
  for (const o of R.objects) {
    const d = toDisplay([o.n, o.e, 0]);
    for (let a = 0; a < 2; a++) {
      lo[a] = Math.min(lo[a], d[a]);
      hi[a] = Math.max(hi[a], d[a]);
    }
  }
  const centre = [0, 1, 2].map((a) => (lo[a] + hi[a]) / 2);
  const radius = Math.max(
    0.5 * Math.hypot(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) + maxSize,
    1.5 * maxSize,
    0.5
  );
  const floorZ = lo[2] - 0.75 * maxSize;
  const DEFAULT_VIEW = { az: -0.7, el: 0.55, zoom: 1.0 };
  const view = Object.assign({}, DEFAULT_VIEW);

  /** Display point -> screen pixel [x, y] and depth (larger is farther). */
  function project(d) {
    const x = d[0] - centre[0], y = d[1] - centre[1], z = d[2] - centre[2];
    const ca = Math.cos(view.az), sa = Math.sin(view.az);
    const ce = Math.cos(view.el), se = Math.sin(view.el);
    const x1 = ca * x + sa * y;
    const y1 = -sa * x + ca * y;
    const up = y1 * se + z * ce;
    const depth = y1 * ce - z * se;
    const scale = (view.zoom * 0.46 * Math.min(canvas.width, canvas.height)) / radius;
    return [canvas.width / 2 + scale * x1, canvas.height / 2 - scale * up, depth];
  }

  function projectNed(p) {
    return project(toDisplay(p));
  }

  /* ---- drawing ------------------------------------------------------------------------------------------- */

  function hexToRgba(hex, alpha) {
    const v = parseInt(hex.slice(1), 16);
    return `rgba(${(v >> 16) & 255}, ${(v >> 8) & 255}, ${v & 255}, ${alpha})`;
  }

  function line(a, b, colour, width) {
    ctx.strokeStyle = colour;
    ctx.lineWidth = width;
    ctx.beginPath();
    ctx.moveTo(a[0], a[1]);
    ctx.lineTo(b[0], b[1]);
    ctx.stroke();
  }

  function niceStep(span) {
    const raw = span / 8;
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    for (const f of [1, 2, 5, 10]) {
      if (f * p >= raw) {
        return f * p;
      }
    }
    return 10 * p;
  }

  function drawGrid() {
    const step = niceStep(2 * radius);
    const x0 = Math.floor((centre[0] - radius) / step) * step;
    const y0 = Math.floor((centre[1] - radius) / step) * step;
    const x1 = centre[0] + radius, y1 = centre[1] + radius;
    ctx.lineWidth = 1;
    ctx.strokeStyle = "rgba(160, 190, 215, 0.25)";
    for (let x = x0; x <= x1 + 1e-9; x += step) {
      const a = project([x, y0, floorZ]), b = project([x, y1, floorZ]);
      line(a, b, "rgba(160, 190, 215, 0.25)", 1);
    }
    for (let y = y0; y <= y1 + 1e-9; y += step) {
      const a = project([x0, y, floorZ]), b = project([x1, y, floorZ]);
      line(a, b, "rgba(160, 190, 215, 0.25)", 1);
    }
    // Compass at the grid corner: North, East, Up (display axes).
    const o = [x0, y0, floorZ];
    const L = step;
    const po = project(o);
    const axes = [
      ["E", [x0 + L, y0, floorZ], "#e0e0e0"],
      ["N", [x0, y0 + L, floorZ], "#e0e0e0"],
      ["Up (-D)", [x0, y0, floorZ + L], "#e0e0e0"],
    ];
    ctx.font = "12px sans-serif";
    for (const [label, p, colour] of axes) {
      const pp = project(p);
      line(po, pp, colour, 1.5);
      ctx.fillStyle = colour;
      ctx.fillText(label, pp[0] + 3, pp[1] - 3);
    }
    ctx.fillStyle = "rgba(220, 230, 240, 0.7)";
    ctx.fillText(`grid ${step.toPrecision(2)} m`, 10, canvas.height - 10);
  }

  const FACES = [
    [0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5],
  ];

  function drawFrame(k) {
    const t = T[k];
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#0b1d2e";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    drawGrid();

    // Trails up to frame k.
    R.modules.forEach((m) => {
      ctx.strokeStyle = hexToRgba(m.colour, 0.55);
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      for (let j = 0; j <= k; j++) {
        const s = projectNed(m.p[j]);
        if (j === 0) {
          ctx.moveTo(s[0], s[1]);
        } else {
          ctx.lineTo(s[0], s[1]);
        }
      }
      ctx.stroke();
    });

    // Objects (fixed, at the surface plane D = 0 unless given).
    for (const o of R.objects) {
      const s = projectNed([o.n, o.e, o.d || 0]);
      ctx.fillStyle = "#f0f0f0";
      ctx.beginPath();
      ctx.moveTo(s[0], s[1] - 6);
      ctx.lineTo(s[0] + 6, s[1]);
      ctx.lineTo(s[0], s[1] + 6);
      ctx.lineTo(s[0] - 6, s[1]);
      ctx.closePath();
      ctx.fill();
      ctx.fillText(o.name, s[0] + 8, s[1] - 4);
    }

    // Camera cones: horizontal, at the vehicle's depth, along yaw + mounting angle.
    for (const c of R.cameras) {
      const m = R.modules[c.module];
      const p = m.p[k];
      const axis = yawOf(m.q[k]) + c.mounting_angle;
      const L = c.length[k];
      ctx.fillStyle = "rgba(255, 215, 0, 0.18)";
      ctx.strokeStyle = "rgba(255, 215, 0, 0.7)";
      ctx.lineWidth = 1;
      ctx.beginPath();
      const apex = projectNed(p);
      ctx.moveTo(apex[0], apex[1]);
      for (let j = 0; j <= 16; j++) {
        const a = axis - c.half_angle + (2 * c.half_angle * j) / 16;
        const s = projectNed([p[0] + L * Math.cos(a), p[1] + L * Math.sin(a), p[2]]);
        ctx.lineTo(s[0], s[1]);
      }
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
    }

    // Boxes: all faces of all modules, far to near (painter's algorithm).
    const faces = [];
    R.modules.forEach((m, i) => {
      const corners = boxCornersWorld(k, i).map(projectNed);
      for (const f of FACES) {
        const depth = f.reduce((acc, j) => acc + corners[j][2], 0) / 4;
        faces.push({ pts: f.map((j) => corners[j]), depth: depth, colour: m.colour });
      }
    });
    faces.sort((a, b) => b.depth - a.depth);
    for (const f of faces) {
      ctx.fillStyle = hexToRgba(f.colour, 0.5);
      ctx.strokeStyle = hexToRgba(f.colour, 1.0);
      ctx.lineWidth = 1.2;
      ctx.beginPath();
      ctx.moveTo(f.pts[0][0], f.pts[0][1]);
      for (let j = 1; j < 4; j++) {
        ctx.lineTo(f.pts[j][0], f.pts[j][1]);
      }
      ctx.closePath();
      ctx.fill();
      ctx.stroke();
    }

    // Body axes (x red, y green, z blue; body z points down).
    ctx.font = "12px sans-serif";
    R.modules.forEach((m) => {
      const Rm = quatToMatrix(m.q[k]);
      const o = projectNed(m.p[k]);
      const L = 0.8 * Math.max(m.size[0], m.size[1], m.size[2]);
      [["#ff4d4d", [L, 0, 0]], ["#4dff4d", [0, L, 0]], ["#4d8dff", [0, 0, L]]].forEach(([colour, e]) => {
        line(o, projectNed(add(m.p[k], mulVec(Rm, e))), colour, 2);
      });
      ctx.fillStyle = "#ffffff";
      ctx.fillText(m.name, o[0] + 6, o[1] - 8);
    });

    // Active connections between the connection points.
    for (const c of activeConnections(t)) {
      const ia = R.moduleIndex[c.between[0]], ib = R.moduleIndex[c.between[1]];
      const pa = add(R.modules[ia].p[k], mulVec(quatToMatrix(R.modules[ia].q[k]), c.point_a));
      const pb = add(R.modules[ib].p[k], mulVec(quatToMatrix(R.modules[ib].q[k]), c.point_b));
      const sa = projectNed(pa), sb = projectNed(pb);
      line(projectNed(R.modules[ia].p[k]), sa, "#ffa500", 2);
      line(projectNed(R.modules[ib].p[k]), sb, "#ffa500", 2);
      line(sa, sb, "#ffa500", 4);
      for (const s of [sa, sb]) {
        ctx.fillStyle = "#ffa500";
        ctx.beginPath();
        ctx.arc(s[0], s[1], 4, 0, 2 * Math.PI);
        ctx.fill();
      }
    }

    // Heads-up text.
    ctx.fillStyle = "#ffffff";
    ctx.font = "15px sans-serif";
    ctx.fillText(`t = ${t.toFixed(2)} s`, 10, 22);
    ctx.font = "12px sans-serif";
    ctx.fillStyle = "rgba(220, 230, 240, 0.8)";
    const active = activeConnections(t).map((c) => c.between.join("\u2013"));
    ctx.fillText(`connected: ${active.length ? active.join(", ") : "none"}`, 10, 40);
    ctx.fillText("NED drawn as East-North-Up (z up); drag to rotate, wheel to zoom", 10, 56);
  }

  /* ---- controls ------------------------------------------------------------------------------------------ */

  let frame = 0;
  let playing = false;
  let playTime = t0;
  let lastStamp = null;

  function frameAtTime(t) {
    let a = 0, b = N - 1;
    if (t <= T[0]) return 0;
    if (t >= T[b]) return b;
    while (b - a > 1) {
      const mid = (a + b) >> 1;
      if (T[mid] <= t) a = mid; else b = mid;
    }
    return a;
  }

  function setFrame(k) {
    frame = Math.max(0, Math.min(N - 1, Math.round(k)));
    if (slider) slider.value = String(frame);
    if (timeLabel) timeLabel.textContent = `${T[frame].toFixed(2)} s / ${tEnd.toFixed(2)} s`;
    drawFrame(frame);
  }

  function tick(stamp) {
    if (!playing) return;
    if (lastStamp !== null) {
      const speed = speedSelect ? parseFloat(speedSelect.value) : 1;
      playTime += ((stamp - lastStamp) / 1000) * speed;
    }
    lastStamp = stamp;
    if (playTime >= tEnd) {
      setFrame(N - 1);
      pause();
      return;
    }
    setFrame(frameAtTime(playTime));
    window.requestAnimationFrame(tick);
  }

  function play() {
    if (frame >= N - 1) setFrame(0);
    playing = true;
    playTime = T[frame];
    lastStamp = null;
    if (playButton) playButton.textContent = "Pause";
    window.requestAnimationFrame(tick);
  }

  function pause() {
    playing = false;
    if (playButton) playButton.textContent = "Play";
  }

  if (slider) {
    slider.min = "0";
    slider.max = String(N - 1);
    slider.step = "1";
    slider.addEventListener("input", () => {
      pause();
      setFrame(parseInt(slider.value, 10));
    });
  }
  if (playButton) {
    playButton.addEventListener("click", () => (playing ? pause() : play()));
  }
  if (speedSelect) {
    const wanted = (tEnd - t0) / 30;
    const options = Array.from(speedSelect.options).map((o) => parseFloat(o.value));
    const pick = options.find((s) => s >= wanted) || options[options.length - 1];
    speedSelect.value = String(pick);
  }

  const span = Math.max(tEnd - t0, 1e-9);
  for (const e of R.events) {
    const colour = EVENT_COLOURS[e.type] || "#888888";
    const label = `t = ${e.t.toFixed(2)} s: ${e.type}${e.between.length ? " " + e.between.join("\u2013") : ""}`;
    const jump = () => {
      pause();
      setFrame(frameAtTime(e.t + 1e-9));
    };
    if (eventStrip) {
      const mark = document.createElement("button");
      mark.className = "event-mark";
      mark.style.left = `${(100 * (e.t - t0)) / span}%`;
      mark.style.background = colour;
      mark.title = label;
      mark.addEventListener("click", jump);
      eventStrip.appendChild(mark);
    }
    if (eventList) {
      const item = document.createElement("li");
      const button = document.createElement("button");
      button.textContent = label;
      button.style.borderColor = colour;
      button.addEventListener("click", jump);
      item.appendChild(button);
      eventList.appendChild(item);
    }
  }

  let drag = null;
  canvas.addEventListener("mousedown", (ev) => {
    drag = { x: ev.clientX, y: ev.clientY, az: view.az, el: view.el };
  });
  window.addEventListener("mouseup", () => {
    drag = null;
  });
  window.addEventListener("mousemove", (ev) => {
    if (!drag) return;
    view.az = drag.az - (ev.clientX - drag.x) * 0.01;
    view.el = Math.max(-1.5, Math.min(1.5, drag.el + (ev.clientY - drag.y) * 0.01));
    drawFrame(frame);
  });
  canvas.addEventListener("wheel", (ev) => {
    ev.preventDefault();
    view.zoom = Math.max(0.1, Math.min(20, view.zoom * Math.exp(-ev.deltaY * 0.001)));
    drawFrame(frame);
  }, { passive: false });
  canvas.addEventListener("dblclick", () => {
    Object.assign(view, DEFAULT_VIEW);
    drawFrame(frame);
  });

  window.murkitReplay = {
    frameCount: N,
    times: T,
    setFrame: setFrame,
    frame: () => frame,
    play: play,
    pause: pause,
    isPlaying: () => playing,
    boxCornersWorld: boxCornersWorld,
    activeConnections: activeConnections,
    toDisplay: toDisplay,
    quatToMatrix: quatToMatrix,
  };
  setFrame(0);
})();

/* murkit 3-D replay: hull boxes at each module's size with body axes, trails, connections, camera cones and a
 * thrust readout, drawn on a 2-D canvas with a small orthographic projection of its own (no WebGL, no library;
 * docs/decisions/011-replay-renderer.md). The camera follows the centroid of the modules or frames the whole
 * run (radii from murkit.report.geometry.replay_framing); the grid and its scale bar follow the zoom.
 * Data: the JSON block #murkit-data, key "replay" (written by murkit.report.html).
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

  /* Two camera modes, both orthographic (a metre is the same number of pixels anywhere on the screen):
   *   follow: centred on the centroid of the module origins at the shown frame, radius F.follow_radius;
   *   run:    centred on the bounding box of all hulls over the run, radius F.run_radius.
   * Either radius bounds every hull corner it frames from its centre (murkit.report.geometry.replay_framing),
   * so at zoom 1 the hulls lie within SCREEN_FILL of the shorter canvas side from the middle at any view angle.
   */
  const F = R.framing;
  const SCREEN_FILL = 0.46;
  const DEFAULT_VIEW = { az: -0.7, el: 0.55, zoom: 1.0 };
  const view = Object.assign({ mode: "follow" }, DEFAULT_VIEW);
  const viewSelect = document.getElementById("replay-view");

  /** Mean of the module origins at frame k (NED, m): equal weights, the folder holds no masses. */
  function centroid(k) {
    const c = [0, 0, 0];
    for (const m of R.modules) {
      for (let a = 0; a < 3; a++) c[a] += m.p[k][a] / R.modules.length;
    }
    return c;
  }

  /** The camera at frame k: centre (display ENU, m), framed radius (m), scale (px/m), angles (rad). */
  function camera(k) {
    const follow = view.mode === "follow";
    const radius = follow ? F.follow_radius : F.run_radius;
    return {
      mode: view.mode,
      centre: toDisplay(follow ? centroid(k) : F.run_centre),
      radius: radius,
      scale: (view.zoom * SCREEN_FILL * Math.min(canvas.width, canvas.height)) / radius,
      az: view.az,
      el: view.el,
      width: canvas.width,
      height: canvas.height,
    };
  }

  let cam = null; // the camera of the frame being drawn

  /** Display point (ENU, m) -> screen pixel [x, y] and depth (m, larger is farther). */
  function project(d) {
    const x = d[0] - cam.centre[0], y = d[1] - cam.centre[1], z = d[2] - cam.centre[2];
    const ca = Math.cos(cam.az), sa = Math.sin(cam.az);
    const ce = Math.cos(cam.el), se = Math.sin(cam.el);
    const x1 = ca * x + sa * y;
    const y1 = -sa * x + ca * y;
    const up = y1 * se + z * ce;
    const depth = y1 * ce - z * se;
    return [canvas.width / 2 + cam.scale * x1, canvas.height / 2 - cam.scale * up, depth];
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

  /** A round grid spacing (1, 2 or 5 times a power of ten, m) giving about 8 cells over ``span`` m. */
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

  function metres(v) {
    return v >= 1 ? `${+v.toPrecision(3)} m` : `${+(v * 100).toPrecision(3)} cm`;
  }

  /** The grid spacing at the current zoom, m: about 8 cells across the shorter canvas side. */
  function gridStep() {
    return niceStep(Math.min(canvas.width, canvas.height) / cam.scale);
  }

  /** Grid on the horizontal plane one framed radius below the view centre, square lines on whole steps. */
  function drawGrid() {
    const step = gridStep();
    // far enough to reach the canvas edges on a plane seen at elevation el (foreshortened by sin el)
    const slant = Math.max(Math.abs(Math.sin(cam.el)), 0.35);
    const reach = (0.75 * Math.hypot(canvas.width, canvas.height)) / cam.scale / slant;
    const x0 = Math.floor((cam.centre[0] - reach) / step) * step;
    const y0 = Math.floor((cam.centre[1] - reach) / step) * step;
    const x1 = cam.centre[0] + reach, y1 = cam.centre[1] + reach;
    const floorZ = cam.centre[2] - cam.radius;
    const colour = "rgba(160, 190, 215, 0.25)";
    for (let x = x0; x <= x1 + 1e-9 * step; x += step) {
      line(project([x, y0, floorZ]), project([x, y1, floorZ]), colour, 1);
    }
    for (let y = y0; y <= y1 + 1e-9 * step; y += step) {
      line(project([x0, y, floorZ]), project([x1, y, floorZ]), colour, 1);
    }
  }

  /** East, North and Up as seen from the camera (foreshortened), in the lower right corner. */
  function drawCompass(step) {
    const o = [canvas.width - 60, canvas.height - 45];
    const c = project(cam.centre);
    ctx.font = "12px sans-serif";
    for (const [label, e] of [["E", [1, 0, 0]], ["N", [0, 1, 0]], ["Up", [0, 0, 1]]]) {
      const p = project([0, 1, 2].map((a) => cam.centre[a] + e[a] * step));
      const f = 30 / (step * cam.scale);
      const tip = [o[0] + (p[0] - c[0]) * f, o[1] + (p[1] - c[1]) * f];
      line(o, tip, "#e0e0e0", 1.5);
      ctx.fillStyle = "#e0e0e0";
      ctx.fillText(label, tip[0] + 3, tip[1] - 3);
    }
  }

  /** A bar one grid step long, lower left (orthographic: it measures any length parallel to the screen). */
  function drawScaleBar(step) {
    const px = step * cam.scale;
    const x = 12, y = canvas.height - 16;
    line([x, y], [x + px, y], "#ffffff", 3);
    line([x, y - 5], [x, y + 5], "#ffffff", 1.5);
    line([x + px, y - 5], [x + px, y + 5], "#ffffff", 1.5);
    ctx.fillStyle = "rgba(220, 230, 240, 0.9)";
    ctx.font = "12px sans-serif";
    ctx.fillText(`${metres(step)} (grid spacing)`, x, y - 8);
  }

  const FACES = [
    [0, 1, 3, 2], [4, 5, 7, 6], [0, 1, 5, 4], [2, 3, 7, 6], [0, 2, 6, 4], [1, 3, 7, 5],
  ];

  /** Cohen-Sutherland outcode of a pixel against the canvas grown by 10 px: 0 inside, else the sides. */
  function outcode(s) {
    return (s[0] < -10 ? 1 : 0) | (s[0] > canvas.width + 10 ? 2 : 0) | (s[1] < -10 ? 4 : 0) |
      (s[1] > canvas.height + 10 ? 8 : 0);
  }

  /** Each module's path up to frame k; segments wholly beyond one side of the canvas are left out (a long
   * translucent path far off screen costs the rasteriser much and shows nothing). */
  function drawTrails(k) {
    R.modules.forEach((m) => {
      ctx.strokeStyle = hexToRgba(m.colour, 0.55);
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      let prev = null, prevCode = 0;
      for (let j = 0; j <= k; j++) {
        const s = projectNed(m.p[j]);
        const code = outcode(s);
        if (prev === null || (code & prevCode) !== 0) {
          ctx.moveTo(s[0], s[1]);
        } else {
          ctx.lineTo(s[0], s[1]);
        }
        prev = s;
        prevCode = code;
      }
      ctx.stroke();
    });
  }

  /** Fixed objects, at the surface plane D = 0 unless given. */
  function drawObjects() {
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
  }

  /** Camera cones: horizontal, at the vehicle's depth, along yaw + mounting angle. */
  function drawCones(k) {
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
  }

  /** Hull boxes: all faces of all modules, far to near (painter's algorithm). */
  function drawHulls(k) {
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
  }

  /** Body axes (x red, y green, z blue; body z points down) and the module names. */
  function drawAxes(k) {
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
  }

  /** Active connections between the connection points. */
  function drawConnections(k, t) {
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
  }

  /** One line per module with thrusts: ``A  thrust1 +2.0 N  thrust2 ...``, numbered as in the CSV. */
  function thrustLine(m, k) {
    const row = m.thrust && m.thrust[k];
    if (!row || row.length === 0 || row.every((v) => v === null)) return null;
    const value = (v) => (v === null ? "\u2013" : (v >= 0 ? "+" : "") + v.toFixed(1));
    const cells = row.map((v, j) => `thrust${m.thrust_ids[j]} ${value(v)}`);
    return `${m.name}  ${cells.join("  ")} N`;
  }

  /** Text, compass and scale bar over the scene. */
  function drawHud(k, t) {
    const step = gridStep();
    drawCompass(step);
    drawScaleBar(step);
    ctx.fillStyle = "#ffffff";
    ctx.font = "15px sans-serif";
    ctx.fillText(`t = ${t.toFixed(2)} s`, 10, 22);
    ctx.font = "12px sans-serif";
    ctx.fillStyle = "rgba(220, 230, 240, 0.8)";
    const active = activeConnections(t).map((c) => c.between.join("\u2013"));
    ctx.fillText(`connected: ${active.length ? active.join(", ") : "none"}`, 10, 40);
    const mode = cam.mode === "follow" ? "following the centroid" : "whole run";
    ctx.fillText(`view: ${mode}; NED drawn East-North-Up; drag to orbit, wheel to zoom`, 10, 56);
    let y = 72;
    for (const m of R.modules) {
      const text = thrustLine(m, k);
      if (text !== null) {
        ctx.fillText(text, 10, y);
        y += 15;
      }
    }
  }

  function drawFrame(k) {
    const t = T[k];
    cam = camera(k);
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.fillStyle = "#0b1d2e";
    ctx.fillRect(0, 0, canvas.width, canvas.height);
    drawGrid();
    drawTrails(k);
    drawObjects();
    drawCones(k);
    drawHulls(k);
    drawAxes(k);
    drawConnections(k, t);
    drawHud(k, t);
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

  /** Switch the camera mode ("follow" or "run") and redraw. */
  function setView(mode) {
    if (mode !== "follow" && mode !== "run") throw new Error(`unknown view mode ${mode}`);
    view.mode = mode;
    if (viewSelect) viewSelect.value = mode;
    drawFrame(frame);
  }
  if (viewSelect) {
    viewSelect.addEventListener("change", () => setView(viewSelect.value));
  }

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
    centroid: centroid,
    camera: () => Object.assign({}, cam),
    projectNed: (p) => projectNed(p),
    gridStep: () => gridStep(),
    thrustLines: (k) => R.modules.map((m) => thrustLine(m, k)).filter((s) => s !== null),
    setView: setView,
    setZoom: (z) => {
      view.zoom = z;
      drawFrame(frame);
    },
  };
  setFrame(0);
})();

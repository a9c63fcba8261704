// web/viewer.js: orientd's live 3D viewer (index.html). It connects to ws://<page host>/ws with
// orient.js, subscribes to every object in world space with velocity at 20 Hz, and draws each
// object with three.js (Debian's libjs-three, served by orientd at /three/): RGB axes at its
// world pose (x red, y green, z blue), a line from its parent, its name as a label, over a grid,
// +Z up, with an orbit camera. The side panel lists each object's quaternion, Euler angles,
// position and update rate.
//
// Rendering runs at the display's rate (requestAnimationFrame) and samples each object between
// its last two frames (Subscription.sample) at renderTime: the daemon's clock, estimated from
// the frames' t and the local time since, minus one frame interval, so a 20 Hz subscription
// moves smoothly; when a frame is overdue, a moving object carries on along its velocity (the
// subscription's omega and vel) for at most one frame interval. The panel shows the newest
// frame's exact values, refreshed 10 times a second.
//
// The filter box takes globs (comma or space separated, as the protocol's filter; empty: every
// object). Enter changes the subscription to them (Subscription.update), so the daemon does
// the matching with its own glob rules and sends only what matches; a glob it refuses is shown
// in the status line and the previous filter stays. Pause freezes the scene and the panel; frames keep arriving. A closed
// connection is shown with its close code and reason, and the viewer reconnects every 2 s.
// The page only listens, so its client pings every 5 s (keepaliveMs): orientd closes a
// connection that sent nothing for --ws-idle seconds.
//
// All mutable state is in the one `app` object below; window.orientViewer is that object, for
// the browser's console and for tests (tests/integration/test_viewer.py).

import * as THREE from "/three/build/three.module.js";
import { OrbitControls } from "/three/examples/jsm/controls/OrbitControls.js";
import { CSS2DObject, CSS2DRenderer } from "/three/examples/jsm/renderers/CSS2DRenderer.js";
import { connect, fromAxisAngle, qmul, toEuler } from "./orient.js";

const HZ = 20; // the subscription's frame rate
const RETRY_MS = 2000; // between connection attempts
const PING_MS = 5000; // a listening connection must send something within --ws-idle (60 s)
const RATE_WINDOW_S = 2; // the update rate counts the changes of the last 2 s
const PANEL_MS = 100; // the side panel is refreshed this often
const CLOCK_FOLLOW = 0.02; // how fast the clock estimate follows frames that arrive later
const AXIS_COLORS = [0xe8453c, 0x4cc34a, 0x3d7ff0]; // x, y, z
const TREE_COLOR = 0xd9c36a;
const VIEW_DIR = new THREE.Vector3(1.0, -1.35, 0.8).normalize(); // camera side of the target

const app = {
  url: `${location.protocol === "https:" ? "wss" : "ws"}://${location.host}/ws`,
  el: null, // the page's elements, by role
  gl: null, // three.js: scene, camera, renderer, labels, controls, grid, tree, kit
  conn: null, // {client, sub} while connected (the client pings: keepaliveMs)
  retry: null, // the reconnection timer
  closed: null, // {code, reason} of the last close, shown until connected again
  globs: [], // the filter in use ([]: everything)
  filterError: null, // why the daemon refused the last filter typed, until one is accepted
  filterJob: Promise.resolve(), // filter changes, one after the other
  order: "ZYX",
  paused: false,
  clockOffset: null, // daemon time minus local time (s), from the frames
  lastFrameT: null, // the newest frame's t
  // name -> {visual, label, row, latest (newest frame's pose), parent, times (of changes),
  // last (pose, for noticing changes)}
  objects: new Map(),
  namesKey: "", // the sorted names, to notice a new or removed object
  axisLength: 0.1,
  userMoved: false, // the camera was moved by hand: no more automatic framing
  panelAt: 0,
  panelDirty: false, // refresh the panel at the next frame, even when paused
};

main();

function main() {
  window.orientViewer = app; // for the browser's console, and tests
  app.el = findElements();
  app.gl = createScene(app.el.view);
  bindControls();
  openConnection();
  requestAnimationFrame(renderLoop);
}

function findElements() {
  const $ = (sel) => document.querySelector(sel);
  return {
    view: $("#view"),
    status: $("#status"),
    pause: $("#pause"),
    fit: $("#fit"),
    filter: $("#filter"),
    order: $("#euler-order"),
    orderHead: $("#euler-head"),
    rows: $("#objects tbody"),
    empty: $("#empty"),
  };
}

// ---- The scene ------------------------------------------------------------------------------

function createScene(view) {
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1b1e23);

  const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 1000);
  camera.up.set(0, 0, 1); // +Z up, before the controls read it
  camera.position.set(1.2, -1.6, 1.1);

  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio);
  view.appendChild(renderer.domElement);

  const labels = new CSS2DRenderer();
  labels.domElement.id = "labels";
  view.appendChild(labels.domElement);

  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, 0, 0.4);
  controls.addEventListener("start", () => {
    app.userMoved = true;
  });
  controls.update();

  const grid = new THREE.GridHelper(20, 20, 0x59616d, 0x30353d);
  grid.rotation.x = Math.PI / 2; // GridHelper lies in XZ; ours is the XY plane
  scene.add(grid);

  const tree = createTreeLines();
  scene.add(tree);

  const gl = { scene, camera, renderer, labels, controls, grid, tree, kit: createAxesKit() };
  new ResizeObserver(() => resize(gl, view)).observe(view);
  resize(gl, view);
  scaleGrid(gl, 0.1);
  return gl;
}

function resize(gl, view) {
  const w = Math.max(1, view.clientWidth);
  const h = Math.max(1, view.clientHeight);
  gl.renderer.setSize(w, h);
  gl.labels.setSize(w, h);
  gl.camera.aspect = w / h;
  gl.camera.updateProjectionMatrix();
}

// The shared geometry and materials of an object's axes: three unit-long bars along x, y, z
// and a small white ball at the origin.
function createAxesKit() {
  const bar = new THREE.CylinderGeometry(0.035, 0.035, 1, 10);
  bar.translate(0, 0.5, 0); // from the origin along +y, then turned onto each axis
  return {
    bar,
    ball: new THREE.SphereGeometry(0.07, 12, 8),
    white: new THREE.MeshBasicMaterial({ color: 0xf0f0f0 }),
    colors: AXIS_COLORS.map((color) => new THREE.MeshBasicMaterial({ color })),
  };
}

function createAxes(kit) {
  const group = new THREE.Group();
  const turns = [
    (m) => m.rotateZ(-Math.PI / 2), // +y onto +x
    () => {}, // +y
    (m) => m.rotateX(Math.PI / 2), // +y onto +z
  ];
  turns.forEach((turn, i) => {
    const m = new THREE.Mesh(kit.bar, kit.colors[i]);
    turn(m);
    group.add(m);
  });
  group.add(new THREE.Mesh(kit.ball, kit.white));
  return group;
}

// The transform tree: one set of line segments, parent to child, refilled every frame.
function createTreeLines() {
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute("position", new THREE.BufferAttribute(new Float32Array(6 * 64), 3));
  geometry.setDrawRange(0, 0);
  const lines = new THREE.LineSegments(geometry, new THREE.LineBasicMaterial({ color: TREE_COLOR }));
  lines.frustumCulled = false;
  return lines;
}

function addObject(name) {
  const visual = createAxes(app.gl.kit);
  visual.scale.setScalar(app.axisLength);
  // CSS2DRenderer centres its element on the origin: a zero-size anchor there, and the name
  // beside it, up and to the right, clear of the ball at the origin
  const anchor = document.createElement("div");
  anchor.className = "label-anchor";
  const text = document.createElement("span");
  text.className = "label";
  text.textContent = name;
  text.dataset.name = name;
  anchor.appendChild(text);
  const label = new CSS2DObject(anchor);
  app.gl.scene.add(visual);
  app.gl.scene.add(label); // not the axes' child: it stays upright and keeps its size
  return { visual, label };
}

function removeObject(rec) {
  app.gl.scene.remove(rec.visual);
  app.gl.scene.remove(rec.label);
  rec.label.element.remove();
  if (rec.row) rec.row.remove();
}

// ---- Keeping the scene in step with the subscription ---------------------------------------

// Objects the subscription has and the scene lacks are added, the others removed; true when
// the set of names changed.
function syncObjects(sub) {
  for (const name of sub.world.keys()) {
    const rec = record(name);
    if (!rec.visual) Object.assign(rec, addObject(name));
  }
  for (const [name, rec] of app.objects) {
    if (!sub.world.has(name)) {
      if (rec.visual) removeObject(rec);
      app.objects.delete(name);
    }
  }
  const key = [...app.objects.keys()].sort().join("\n");
  const changed = key !== app.namesKey;
  app.namesKey = key;
  return changed;
}

function record(name) {
  let rec = app.objects.get(name);
  if (!rec) {
    rec = { visual: null, label: null, row: null, latest: null, parent: undefined, times: [],
      last: null };
    app.objects.set(name, rec);
  }
  return rec;
}

// Each object at its pose at renderTime: slerped between its last two frames, or, when the
// next frame is overdue, carried on along its velocity for at most one frame interval if it
// was in the newest frame (an object left out of a frame has stopped: it holds).
function placeObjects(sub, renderTime) {
  const late = Math.min(renderTime - app.lastFrameT, 1 / (sub.hz || HZ));
  for (const [name, rec] of app.objects) {
    const newest = sub.world.get(name);
    if (!newest || !rec.visual) continue;
    rec.latest = newest;
    const moving = late > 0 && newest.t === app.lastFrameT;
    const pose = moving ? extrapolate(newest, late) : sub.sample(name, renderTime);
    const [w, x, y, z] = pose.q; // orient is [w,x,y,z], three.js (x,y,z,w)
    rec.visual.quaternion.set(x, y, z, w);
    const p = pose.p || [0, 0, 0];
    rec.visual.position.set(p[0], p[1], p[2]);
    rec.label.position.set(p[0], p[1], p[2]);
    rec.parent = pose.parent;
  }
}

// The pose dt seconds on (PROTOCOL.md, "Extrapolating"): q <- exp(omega dt / 2) q, p + vel dt.
function extrapolate(pose, dt) {
  const { omega, vel } = pose;
  let { q, p } = pose;
  const speed = omega ? Math.hypot(omega[0], omega[1], omega[2]) : 0;
  if (speed > 0) q = qmul(fromAxisAngle(omega, speed * dt), q);
  if (vel && p) p = p.map((v, i) => v + vel[i] * dt);
  return { ...pose, q, p };
}

function updateTree() {
  const { tree } = app.gl;
  const pairs = [];
  for (const rec of app.objects.values()) {
    const parent = rec.parent && app.objects.get(rec.parent);
    if (parent && parent.visual && rec.visual) pairs.push(parent.visual.position, rec.visual.position);
  }
  let attr = tree.geometry.getAttribute("position");
  if (attr.count < pairs.length) {
    attr = new THREE.BufferAttribute(new Float32Array(3 * 2 * pairs.length), 3);
    tree.geometry.setAttribute("position", attr);
  }
  pairs.forEach((v, i) => attr.setXYZ(i, v.x, v.y, v.z));
  attr.needsUpdate = true;
  tree.geometry.setDrawRange(0, pairs.length);
}

// Frames the objects: the camera looks at the middle of their positions from VIEW_DIR, far
// enough to see them all; the axes and the grid are sized to the scene.
function fitView() {
  const box = new THREE.Box3();
  for (const rec of app.objects.values()) if (rec.visual) box.expandByPoint(rec.visual.position);
  if (box.isEmpty()) return;
  const center = box.getCenter(new THREE.Vector3());
  const radius = Math.max(box.getSize(new THREE.Vector3()).length() / 2, 0.25);
  setAxisLength(radius * 0.18);
  scaleGrid(app.gl, Math.pow(10, Math.round(Math.log10(radius / 2))));
  const { camera, controls } = app.gl;
  const fov = (camera.fov * Math.PI) / 180; // vertical
  const distance = (radius * 1.05) / Math.sin(Math.min(fov, fov * camera.aspect) / 2);
  camera.position.copy(center).addScaledVector(VIEW_DIR, distance);
  camera.near = distance / 100;
  camera.far = distance * 100;
  camera.updateProjectionMatrix();
  controls.target.copy(center);
  controls.update();
}

function setAxisLength(length) {
  app.axisLength = length;
  for (const rec of app.objects.values()) if (rec.visual) rec.visual.scale.setScalar(length);
}

function scaleGrid(gl, cell) {
  gl.grid.scale.setScalar(cell); // 20 cells of `cell` metres
}

// ---- The side panel -------------------------------------------------------------------------

// Each object's newest frame (as placeObjects last saw it: frozen while paused).
function updatePanel(hz) {
  const names = [...app.objects.keys()].sort();
  names.forEach((name) => {
    const rec = app.objects.get(name);
    if (!rec.latest) return;
    if (!rec.row) rec.row = createRow(name);
    fillRow(rec.row, rec.latest, rate(rec, hz));
  });
  placeRows(names);
  app.el.empty.hidden = names.length > 0;
}

function createRow(name) {
  const tr = document.createElement("tr");
  tr.dataset.name = name;
  for (const cls of ["name", "q", "euler", "p", "rate"]) {
    const td = document.createElement("td");
    td.className = cls;
    tr.appendChild(td);
  }
  tr.cells[0].textContent = name;
  return tr;
}

function fillRow(tr, pose, hz) {
  const q = pose.q[0] < 0 ? pose.q.map((v) => -v) : pose.q; // q and -q alike: shown with w >= 0
  const cells = tr.cells;
  cells[1].textContent = q.map((v) => fixed(v, 4)).join(" ");
  cells[2].textContent = toEuler(q, app.order, { deg: true }).map((v) => fixed(v, 1)).join(" ");
  cells[3].textContent = (pose.p || [0, 0, 0]).map((v) => fixed(v, 3)).join(" ");
  cells[2].dataset.order = app.order;
  cells[4].textContent = hz.toFixed(1);
  tr.classList.toggle("moving", hz > 0);
}

// The rows in name order, moved only when the set of names changed.
function placeRows(names) {
  const tbody = app.el.rows;
  const order = names.map((n) => app.objects.get(n).row).filter(Boolean);
  const same = order.length === tbody.rows.length && order.every((tr, i) => tbody.rows[i] === tr);
  if (!same) order.forEach((tr) => tbody.appendChild(tr));
}

// A number with d decimals and no "-0.000".
function fixed(v, d) {
  const s = v.toFixed(d);
  return Number(s) === 0 ? (0).toFixed(d) : s;
}

// ---- Update rates ---------------------------------------------------------------------------

// A frame changed the object when its pose differs from the one before (a keyframe repeats
// settled objects unchanged; those are not counted). Kept: the frame's t, the daemon's clock.
function noteChange(name, pose) {
  if (!pose) return;
  const rec = record(name);
  const changed = rec.last && (!same(rec.last.q, pose.q) || !same(rec.last.p, pose.p));
  if (changed) rec.times.push(pose.t);
  rec.last = pose;
}

function same(a, b) {
  if (a === b) return true;
  if (!a || !b) return false;
  return a.every((v, i) => v === b[i]);
}

// Changes a second in the frames of the last RATE_WINDOW_S, by the daemon's clock: the window
// ends at the newest frame and starts half a frame interval after a frame, so an object that
// changes in every frame of a 20 Hz subscription counts 40 frames, never 39 or 41.
function rate(rec, hz) {
  const from = app.lastFrameT - RATE_WINDOW_S + 0.5 / hz;
  while (rec.times.length && !(rec.times[0] > from)) rec.times.shift();
  return rec.times.length / RATE_WINDOW_S;
}

// ---- The daemon's clock -----------------------------------------------------------------------

// The offset follows the frame that came soonest (the least delayed), and drifts slowly toward
// later ones, so one late frame does not move the picture backwards.
function noteFrame(frame) {
  app.lastFrameT = frame.t;
  const offset = frame.t - performance.now() / 1000;
  if (app.clockOffset === null || offset > app.clockOffset) app.clockOffset = offset;
  else app.clockOffset += (offset - app.clockOffset) * CLOCK_FOLLOW;
}

// The daemon time to draw at: its clock now, one frame interval back, so that the time lies
// between the last two frames that came.
function renderTime(sub, now) {
  return now / 1000 + app.clockOffset - 1 / (sub.hz || HZ);
}

// ---- The render loop ------------------------------------------------------------------------

function renderLoop(now) {
  requestAnimationFrame(renderLoop);
  const sub = app.conn && app.conn.sub;
  if (sub && sub.frameCount > 0 && !app.paused) {
    const added = syncObjects(sub);
    placeObjects(sub, renderTime(sub, now));
    if (added && !app.userMoved) fitView();
    updateTree();
  }
  if (sub && (app.panelDirty || (!app.paused && now - app.panelAt >= PANEL_MS))) {
    app.panelAt = now;
    app.panelDirty = false;
    updatePanel(sub.hz || HZ);
    showLive(sub);
  }
  const { scene, camera, renderer, labels, controls } = app.gl;
  controls.update();
  renderer.render(scene, camera);
  labels.render(scene, camera);
  app.el.view.dataset.objects = String(app.objects.size); // for tests: what is drawn,
  app.el.view.dataset.frames = String(sub ? sub.frameCount : 0); // and how many frames came
}

// ---- The connection -------------------------------------------------------------------------

async function openConnection() {
  app.retry = null;
  setStatus("connecting", `connecting to ${app.url}${lastClose()}`);
  let client = null;
  try {
    client = await connect(app.url, { keepaliveMs: PING_MS });
    const sub = await subscribeFiltered(client);
    app.conn = { client, sub };
    app.clockOffset = app.lastFrameT = null;
    for (const rec of app.objects.values()) rec.times = []; // another daemon's clock, perhaps
    app.closed = null;
    setStatus("open", `connected to ${app.url}`);
  } catch (e) {
    if (client) client.close();
    retryLater(`cannot connect to ${app.url} (${e.message})${lastClose()}`);
  }
}

// A subscription with the filter in use; one typed while disconnected that the daemon refuses
// gives way to everything (and is shown as refused).
async function subscribeFiltered(client) {
  try {
    return await subscribe(client, app.globs);
  } catch (e) {
    if (app.globs.length === 0 || e.code === "timeout") throw e;
    markFilter(e);
    app.globs = [];
    return subscribe(client, []);
  }
}

function subscribe(client, globs) {
  return client.subscribe(globs, { hz: HZ, velocity: true }).then((sub) => {
    sub.on("change", noteChange);
    sub.on("frame", noteFrame);
    sub.on("close", onClose);
    return sub;
  });
}

function onClose(code, reason) {
  if (!app.conn) return;
  app.conn = null;
  app.closed = { code, reason: reason || "" };
  app.el.status.dataset.closeCode = String(code);
  app.el.status.dataset.closeReason = app.closed.reason;
  retryLater(`closed: ${code}${reason ? ` ${reason}` : ""}`);
}

// What the status line says about the last close while reconnecting.
function lastClose() {
  const c = app.closed;
  return c ? ` · last closed: ${c.code}${c.reason ? ` ${c.reason}` : ""}` : "";
}

function retryLater(why) {
  setStatus("closed", `${why} · retrying every ${RETRY_MS / 1000} s`);
  if (app.retry === null) app.retry = setTimeout(openConnection, RETRY_MS);
}

function setStatus(state, text) {
  app.el.status.dataset.state = state;
  app.el.status.textContent = text;
  app.el.status.title = text;
}

function showLive(sub) {
  const n = sub.world.size;
  const filter = app.globs.length ? app.globs.join(", ") : "everything";
  const paused = app.paused ? " · paused" : "";
  const refused = app.filterError ? ` · filter refused: ${app.filterError}` : "";
  setStatus("open", `live · ${n} object${n === 1 ? "" : "s"} (${filter}) · ${sub.hz} Hz${paused}${refused}`);
}

// ---- The filter ---------------------------------------------------------------------------

function parseGlobs(text) {
  return text.split(/[\s,]+/).filter((g) => g.length > 0);
}

// Changes the subscription's globs in place (its next frame is full, with only what matches);
// globs the daemon refuses leave the subscription as it was. Without a connection, the next
// one uses them.
async function applyFilter(text) {
  const globs = parseGlobs(text);
  const conn = app.conn;
  if (!conn) {
    app.globs = globs;
    return;
  }
  try {
    await conn.sub.update(globs);
    app.globs = globs;
    markFilter(null);
  } catch (e) {
    markFilter(e);
  }
}

function markFilter(error) {
  const input = app.el.filter;
  app.filterError = error ? error.message : null;
  input.setAttribute("aria-invalid", error ? "true" : "false");
  input.title = error ? `refused: ${error.message}` : "";
  app.panelDirty = true; // the status line says so at the next frame
}

// ---- The controls -------------------------------------------------------------------------

function bindControls() {
  const { pause, fit, filter, order, orderHead } = app.el;
  pause.addEventListener("click", () => {
    app.paused = !app.paused;
    pause.textContent = app.paused ? "Resume" : "Pause";
    pause.setAttribute("aria-pressed", String(app.paused));
  });
  fit.addEventListener("click", () => {
    app.userMoved = false;
    fitView();
  });
  filter.addEventListener("keydown", (e) => {
    if (e.key !== "Enter") return;
    const text = filter.value;
    app.filterJob = app.filterJob.then(() => applyFilter(text));
  });
  order.addEventListener("change", () => {
    app.order = order.value;
    orderHead.textContent = order.value;
    app.panelDirty = true;
  });
}

// web/orient.js: the JavaScript client of orientd (docs/PROTOCOL.md), one ES module with no
// dependencies, for browsers (WebSocket) and Node (WebSocket, or UDP through node:dgram with
// the cookie handshake). The same shape as the Python package: connect, set / rotate / batch /
// get / lookup / list / stats / ping / delete, and subscribe with a world-state map and change
// events.
//
// Quaternions are scalar first, [w, x, y, z]; positions are metres; angles radians unless
// {deg: true}. Every request that expects an answer returns a Promise that rejects with an
// OrientError (its .code is the protocol's error code, or "timeout"). With {key, secret} (a key
// of the daemon's --keys file: its name and 64 hex digits) every message is signed
// (PROTOCOL.md, "Authentication"; keyed BLAKE2b from blake2b.js).
//
//   import { connect } from "./orient.js";
//   const c = await connect("ws://127.0.0.1:47801/ws");   // or "udp://127.0.0.1:47800" in Node
//   await c.set("arm/base", { q: [1, 0, 0, 0], p: [0, 0, 1], ack: true });
//   const sub = await c.subscribe(["arm/*"], { hz: 20 });
//   sub.on("change", (name, pose) => console.log(name, pose && pose.q));

import { blake2b, fromHex, toHex } from "./blake2b.js";

export const VERSION = "0.1.0";

/** An error the daemon answered (code from docs/PROTOCOL.md's table), or "timeout". */
export class OrientError extends Error {
  constructor(code, message) {
    super(message ? `${code}: ${message}` : code);
    this.code = code;
  }
}

// ---- Quaternions ------------------------------------------------------------------------

/** a * b: b's rotation, then a's. */
export function qmul(a, b) {
  return [
    a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
    a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
    a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
    a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
  ];
}

export function qconj(q) {
  return [q[0], -q[1], -q[2], -q[3]];
}

export function qnormalize(q) {
  const n = Math.hypot(q[0], q[1], q[2], q[3]);
  if (!(n > 0) || !Number.isFinite(n)) throw new OrientError("bad_orientation", "zero or not finite");
  return q.map((v) => v / n);
}

/** The rotation of `angle` radians about `axis` (any length but zero). */
export function fromAxisAngle(axis, angle) {
  const n = Math.hypot(axis[0], axis[1], axis[2]);
  if (!(n > 0)) throw new OrientError("bad_orientation", "zero axis");
  const s = Math.sin(angle / 2) / n;
  return [Math.cos(angle / 2), axis[0] * s, axis[1] * s, axis[2] * s];
}

/** v rotated by q: q (0, v) q*. */
export function qrotate(q, v) {
  const r = qmul(qmul(q, [0, v[0], v[1], v[2]]), qconj(q));
  return [r[1], r[2], r[3]];
}

/** Spherical interpolation from a (u = 0) to b (u = 1) along the shorter arc, at constant
 * angular speed; lerp (normalized) when the two are within 1e-6 rad, where sin(theta) would
 * lose every digit. */
export function slerp(a, b, u) {
  let d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  let s = 1;
  if (d < 0) {
    d = -d;
    s = -1;
  }
  if (d > 1 - 5e-13) {
    return qnormalize(a.map((v, i) => v + (s * b[i] - v) * u));
  }
  const theta = Math.acos(Math.min(d, 1));
  const wa = Math.sin((1 - u) * theta) / Math.sin(theta);
  const wb = (s * Math.sin(u * theta)) / Math.sin(theta);
  return a.map((v, i) => wa * v + wb * b[i]);
}

/** The angle (radians, 0..pi) of the turn from a to b. Through atan2 of the relative turn's
 * parts rather than acos of a dot product, which loses half the digits near 0. */
export function qangle(a, b) {
  const r = qmul(qconj(a), b);
  return 2 * Math.atan2(Math.hypot(r[1], r[2], r[3]), Math.abs(r[0]));
}

const AXES = { X: 0, Y: 1, Z: 2 };

// The Tait-Bryan sequences, as scipy names them: upper case intrinsic (each turn about the axes
// the previous ones moved), lower case extrinsic (about the fixed axes). Extrinsic "xyz" by
// [a, b, c] is intrinsic "ZYX" by [c, b, a], so everything below works on intrinsic ones.
function intrinsic(order, angles) {
  if (typeof order !== "string" || !/^([XYZ]{3}|[xyz]{3})$/.test(order) ||
      order[0] === order[1] || order[1] === order[2] || order[0] === order[2]) {
    throw new OrientError("bad_orientation",
      `order "${order}" is not a Tait-Bryan sequence (XYZ ... ZYX, or xyz ... zyx)`);
  }
  if (order === order.toUpperCase()) return { order, angles };
  const rev = order.toUpperCase().split("").reverse().join("");
  return { order: rev, angles: angles ? [angles[2], angles[1], angles[0]] : null };
}

/** Tait-Bryan angles [a, b, c] about order's axes to a quaternion: "ZYX" is yaw, pitch, roll
 * (intrinsic, upper case), "xyz" the same turns about fixed axes (extrinsic), as scipy's
 * Rotation.from_euler. */
export function fromEuler(angles, orderName, { deg = false } = {}) {
  if (!Array.isArray(angles) || angles.length !== 3 || !angles.every(Number.isFinite)) {
    throw new OrientError("bad_orientation", "euler is 3 finite angles");
  }
  const { order, angles: a } = intrinsic(orderName, angles);
  angles = a;
  const k = deg ? Math.PI / 180 : 1;
  let q = [1, 0, 0, 0];
  for (let i = 0; i < 3; i++) {
    const axis = [0, 0, 0];
    axis[AXES[order[i]]] = 1;
    q = qmul(q, fromAxisAngle(axis, angles[i] * k)); // intrinsic: each about the new axes
  }
  return q;
}

/** q as Tait-Bryan angles about orderName's axes (as fromEuler), the middle one in
 * [-pi/2, pi/2], as scipy's as_euler. At gimbal lock (the middle at +-90 degrees) the outer
 * axes coincide: the third intrinsic angle is then 0 and the first carries the whole turn, so
 * the angles still give back q (where scipy's may not). */
export function toEuler(q, orderName, { deg = false } = {}) {
  const { order } = intrinsic(orderName, null);
  const ext = order !== orderName;
  const [i, j, k] = [AXES[order[0]], AXES[order[1]], AXES[order[2]]];
  const m = matrix(q);
  // R = R_i(a) R_j(b) R_k(c): its row i, column k is sign * sin(b), sign the parity of (i j k).
  const sign = (j - i + 3) % 3 === 1 ? 1 : -1;
  const sb = Math.max(-1, Math.min(1, sign * m[i][k]));
  const b = Math.asin(sb);
  let a, c;
  if (Math.abs(sb) < 1 - 1e-12) {
    a = Math.atan2(-sign * m[j][k], m[k][k]);
    c = Math.atan2(-sign * m[i][j], m[i][i]);
  } else {
    c = 0;
    a = Math.atan2(sign * m[k][j], m[j][j]);
  }
  const f = deg ? 180 / Math.PI : 1;
  return ext ? [c * f, b * f, a * f] : [a * f, b * f, c * f];
}

/** The 3x3 rotation matrix of q, rows of columns: m[r][c]. */
export function matrix(q) {
  const [w, x, y, z] = q;
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
    [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
    [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
  ];
}

// ---- Transports -------------------------------------------------------------------------

// A transport sends text and calls onMessage(text) for each message that arrives; `proven`
// says no cookie is needed (a WebSocket).
async function openWebSocket(url, onMessage, onClose) {
  const WS = globalThis.WebSocket;
  if (WS === undefined) {
    throw new OrientError("no_websocket", "this runtime has no WebSocket (Node 20: --experimental-websocket)");
  }
  const ws = new WS(url);
  await new Promise((resolve, reject) => {
    ws.onopen = resolve;
    ws.onerror = () => reject(new OrientError("connect", `cannot open ${url}`));
  });
  ws.onmessage = (e) => onMessage(typeof e.data === "string" ? e.data : String(e.data));
  ws.onclose = (e) => onClose(e.code, e.reason);
  ws.onerror = null;
  return {
    proven: true,
    send: (text) => ws.send(text),
    close: () => ws.close(1000),
  };
}

async function openUdp(url, onMessage) {
  const m = /^udp:\/\/(\[([0-9a-fA-F:.]+)\]|([^:/]+)):(\d+)\/?$/.exec(url);
  if (!m) throw new OrientError("bad_value", `not a udp://HOST:PORT address: ${url}`);
  const host = m[2] || m[3];
  const port = Number(m[4]);
  const dgram = await import("node:dgram");
  const sock = dgram.createSocket(host.includes(":") ? "udp6" : "udp4");
  sock.on("message", (buf) => onMessage(buf.toString("utf8")));
  await new Promise((resolve) => sock.bind(0, resolve));
  return {
    proven: false,
    send: (text) => sock.send(text, port, host),
    close: () => sock.close(),
  };
}

// ---- The client ---------------------------------------------------------------------------

// Over UDP a request is sent again after RETRY_MS without an answer, up to TRIES times; over a
// WebSocket nothing is lost, and one wait of RETRY_MS * TRIES applies.
const RETRY_MS = 250;
const TRIES = 4;
// A request the daemon may challenge is padded to this many bytes (MSG_PAD_MIN), so that the
// challenge fits its amplification budget (PROTOCOL.md, "Amplification").
const PAD_MIN = 128;

/** Opens a client: "ws://HOST:PORT/ws" (browser, Node with WebSocket), "udp://HOST:PORT" (Node).
 * options: {timeoutMs, key, secret, keepaliveMs (WebSocket: a ping this often, 20000 by
 * default, 0 never)}. */
export async function connect(url, options = {}) {
  const c = new Client(options);
  const onMessage = (text) => c._receive(text);
  c._transport = url.startsWith("udp:")
    ? await openUdp(url, onMessage)
    : await openWebSocket(url, onMessage, (code, reason) => c._closed(code, reason));
  c.url = url;
  if (c._transport.proven && c.keepaliveMs > 0) {
    // orientd closes a WebSocket that sends nothing for --ws-idle (60 s): a client that only
    // listens pings now and then
    c._keepalive = setInterval(() => c.request({ op: "ping" }).catch(() => {}), c.keepaliveMs);
  }
  return c;
}

export class Client {
  constructor({ timeoutMs = RETRY_MS * TRIES, key, secret, keepaliveMs = 20000 } = {}) {
    this.timeoutMs = timeoutMs;
    this.keepaliveMs = keepaliveMs;
    this._keepalive = null;
    if ((key === undefined) !== (secret === undefined)) {
      throw new OrientError("bad_value", "key and secret go together");
    }
    if (key !== undefined && (!/^[A-Za-z0-9_.-]{1,32}$/.test(key) || !/^[0-9a-fA-F]{64}$/.test(secret))) {
      throw new OrientError("bad_value", "a key is 1 to 32 of [A-Za-z0-9_.-], its secret 64 hex digits");
    }
    this.key = key;
    this._secret = key !== undefined ? fromHex(secret) : null;
    this._ctr = 0;
    this.errors = []; // error replies that answered nothing (e.g. rate_limited), newest last
    this.closeCode = null; // the WebSocket close code, once closed
    this._nextId = 1;
    this._pending = new Map(); // id -> {resolve, reject, timer, text, tries}
    this._cookie = null;
    this._subs = new Set();
  }

  /** Sets the object's target pose (creating it): {q | axis+angle | euler+order, p, parent
   * (null detaches), seq, t, mode, teleport, tau_ms, delay_ms, ack}. With ack, resolves once
   * the daemon applied it; without, once sent. */
  set(name, opts = {}) {
    return this._update("set", name, opts);
  }

  /** Composes a delta onto the object: {dq | axis+angle, dp, frame: "world"|"local", ...}. */
  rotate(name, opts = {}) {
    return this._update("rotate", name, opts);
  }

  /** Many updates in one message: items are [op, name, opts] ("set" or "rotate"). */
  batch(items, { ack = false } = {}) {
    const list = items.map(([op, name, opts]) => updateFields(op, name, opts || {}));
    const msg = { op: "batch", items: list };
    return ack ? this.request({ ...msg, ack: true }) : this._fire(msg);
  }

  /** The object's pose: {name, q, p, parent, world_q, world_p, mode, ...} as PROTOCOL.md's
   * `object` reply. */
  get(name) {
    return this.request({ op: "get", name });
  }

  /** The transform of `from` in `to`'s frame (PROTOCOL.md's `transform`). */
  lookup(from, to) {
    return this.request({ op: "lookup", from, to });
  }

  /** Names matching glob (all pages). */
  async list(glob = "*") {
    const names = [];
    let next;
    do {
      const r = await this.request(next === undefined ? { op: "list", glob } : { op: "list", glob, after: next });
      names.push(...r.names);
      next = r.more ? r.next : undefined;
    } while (next !== undefined);
    return names;
  }

  delete(name) {
    return this.request({ op: "delete", name });
  }

  stats() {
    return this.request({ op: "stats" });
  }

  /** Round trip time in ms, and the daemon's clock. */
  async ping() {
    const t0 = now();
    const r = await this.request({ op: "ping" });
    return { rttMs: now() - t0, t: r.t };
  }

  /** Subscribes to the objects matching globs (none: all): {hz, velocity, space, onChange}.
   * Resolves to a Subscription once the daemon granted it. */
  async subscribe(globs = [], opts = {}) {
    const sub = new Subscription(this, globs, opts);
    this._subs.add(sub);
    try {
      await sub._start();
    } catch (e) {
      this._subs.delete(sub);
      throw e;
    }
    return sub;
  }

  close() {
    for (const sub of this._subs) sub._stop();
    this._rejectAll("closed");
    if (this._transport) this._transport.close();
  }

  _rejectAll(why) {
    clearInterval(this._keepalive);
    this._keepalive = null;
    for (const p of this._pending.values()) {
      clearTimeout(p.timer);
      p.reject(new OrientError("closed", why));
    }
    this._pending.clear();
  }

  /** Sends msg with an id and resolves to its reply (rejects with the error it got, with
   * "timeout", or with "closed" once the connection has closed). */
  request(msg) {
    if (this.closeCode !== null) {
      return Promise.reject(new OrientError("closed", `${this.closeCode} ${this.closeReason}`));
    }
    const id = this._nextId++;
    const body = { ...msg, id };
    return new Promise((resolve, reject) => {
      const p = { resolve, reject, body, tries: 0, timer: null };
      this._pending.set(id, p);
      this._send(p);
    });
  }

  _update(op, name, opts) {
    const m = updateFields(op, name, opts);
    if (opts.ack) {
      m.ack = true;
      return this.request(m);
    }
    return this._fire(m);
  }

  _fire(msg) {
    this._transport.send(this._text(msg, false));
    return Promise.resolve();
  }

  // The message's text: with the cookie (UDP, once we have one), padded when it may be
  // challenged, and signed last (the tag covers every byte before it).
  _text(msg, padded) {
    const proven = this._transport.proven;
    const body = !proven && this._cookie ? { ...msg, cookie: this._cookie } : msg;
    let text = JSON.stringify(body);
    if (padded && !proven && text.length < PAD_MIN) {
      text = JSON.stringify({ ...body, pad: "x".repeat(Math.max(0, PAD_MIN - text.length - 9)) });
    }
    return this._secret ? this._sign(text) : text;
  }

  // Appends "key", a fresh "ctr" and "tag": the keyed BLAKE2b-128 of the text with "tag":"".
  _sign(text) {
    const us = Math.floor((globalThis.performance ? performance.timeOrigin + performance.now() : Date.now()) * 1000);
    this._ctr = Math.max(this._ctr + 1, us); // microseconds since 1970, never repeated
    const unsigned = `${text.slice(0, -1)},"key":"${this.key}","ctr":${this._ctr},"tag":""}`;
    const tag = toHex(blake2b(new TextEncoder().encode(unsigned), 16, this._secret));
    return `${unsigned.slice(0, -2)}${tag}"}`;
  }

  _send(p) {
    const proven = this._transport.proven;
    const text = this._text(p.body, true);
    p.tries++;
    const wait = proven ? this.timeoutMs : RETRY_MS;
    clearTimeout(p.timer);
    p.timer = setTimeout(() => {
      if (!proven && p.tries < TRIES) {
        this._send(p);
        return;
      }
      this._pending.delete(p.body.id);
      p.reject(new OrientError("timeout", `no answer to ${p.body.op}`));
    }, wait);
    this._transport.send(text);
  }

  _receive(text) {
    let m;
    try {
      m = JSON.parse(text);
    } catch {
      return; // not JSON: nothing of ours
    }
    if (m.op === "state") {
      for (const sub of this._subs) sub._frame(m);
      return;
    }
    const p = m.id !== undefined ? this._pending.get(m.id) : undefined;
    if (p === undefined) {
      if (m.op === "error") this.errors.push(m);
      return;
    }
    if (m.op === "challenge") {
      this._cookie = m.cookie; // the address is proven with it from now on
      this._send(p);
      return;
    }
    this._pending.delete(m.id);
    clearTimeout(p.timer);
    if (m.op === "error") p.reject(new OrientError(m.code, m.detail));
    else p.resolve(m);
  }

  _closed(code, reason) {
    this.closeCode = code;
    this.closeReason = reason;
    this._rejectAll(`${code} ${reason}`);
    for (const sub of this._subs) sub._emit("close", code, reason);
  }
}

function now() {
  return globalThis.performance ? globalThis.performance.now() : Date.now();
}

// The fields of a set or rotate, from the options a user gives (see Client.set).
function updateFields(op, name, o) {
  const m = { op, name };
  if (op === "set") {
    const q = orientation(o.q, o);
    if (q) m.q = q;
    if (o.p) m.p = vector(o.p, "p");
  } else {
    const dq = orientation(o.dq || o.q, o); // the delta travels as "q"
    if (dq) m.q = dq;
    if (o.dp) m.dp = vector(o.dp, "dp");
    if (o.frame && o.frame !== "world") m.frame = o.frame;
  }
  if (o.parent !== undefined) m.parent = o.parent;
  for (const k of ["seq", "t", "mode", "tau_ms", "delay_ms"]) {
    if (o[k] !== undefined) m[k] = o[k];
  }
  if (o.teleport) m.teleport = true;
  return m;
}

function orientation(q, o) {
  if (q) return vector(q, "q", 4);
  if (o.axis) return fromAxisAngle(o.axis, (o.angle || 0) * (o.deg ? Math.PI / 180 : 1));
  if (o.euler) return fromEuler(o.euler, o.order, { deg: o.deg });
  return null;
}

function vector(v, what, n = 3) {
  if (!Array.isArray(v) || v.length !== n || !v.every(Number.isFinite)) {
    throw new OrientError("bad_value", `${what} is ${n} finite numbers`);
  }
  return v;
}

// ---- Subscriptions ------------------------------------------------------------------------

// The subscribe request for globs (a string, or a list; none: everything) and {hz, velocity,
// space}, each left out at its default.
function subscribeMessage(globs, { hz, velocity = false, space = "world" }) {
  const msg = { op: "subscribe" };
  const list = typeof globs === "string" ? [globs] : globs;
  if (list.length) msg.filter = list;
  if (hz !== undefined) msg.hz = hz;
  if (velocity) msg.velocity = true;
  if (space !== undefined && space !== "world") msg.space = space;
  return msg;
}

/**
 * The objects matching a filter, as the frames describe them. world: Map name -> pose
 * {q, p, parent, omega, vel, tick, t} (world poses, or local ones with space "local").
 * Events (on(name, fn)): "change" (name, pose or null when removed), "frame" (frame: {tick, t,
 * full, names}), "close" (code, reason). Over UDP it renews itself before it expires.
 * sample(name, t) gives a pose between the last two frames, for smooth rendering.
 */
export class Subscription {
  constructor(client, globs, { hz, velocity = false, space = "world", onChange } = {}) {
    this.client = client;
    this.world = new Map();
    this.expires = this.hz = this.every = null;
    this.frameCount = 0;
    this._msg = subscribeMessage(globs, { hz, velocity, space });
    this._handlers = new Map();
    this._parts = new Map(); // tick -> {n, got, names}
    this._prev = new Map(); // name -> the pose before the current one (for sample)
    this._renew = null;
    if (onChange) this.on("change", onChange);
  }

  on(event, fn) {
    if (!this._handlers.has(event)) this._handlers.set(event, []);
    this._handlers.get(event).push(fn);
    return this;
  }

  off(event, fn) {
    const list = this._handlers.get(event) || [];
    this._handlers.set(event, list.filter((f) => f !== fn));
    return this;
  }

  /** Resolves once pred(this) is true (checked after each frame), or rejects after timeoutMs. */
  waitUntil(pred, timeoutMs = 5000) {
    if (pred(this)) return Promise.resolve(true);
    return new Promise((resolve, reject) => {
      const check = () => {
        if (!pred(this)) return;
        clearTimeout(timer);
        this.off("frame", check);
        resolve(true);
      };
      const timer = setTimeout(() => {
        this.off("frame", check);
        reject(new OrientError("timeout", "the condition did not come true"));
      }, timeoutMs);
      this.on("frame", check);
    });
  }

  /** The pose of name at daemon time t, slerped between its last two frames (and held at the
   * newest past it); null if unknown. For rendering at the display's rate between ticks. */
  sample(name, t) {
    const cur = this.world.get(name);
    if (!cur) return null;
    const prev = this._prev.get(name);
    if (!prev || !(cur.t > prev.t) || t >= cur.t) return cur;
    const u = Math.max(0, (t - prev.t) / (cur.t - prev.t));
    const p = cur.p && prev.p ? prev.p.map((v, i) => v + (cur.p[i] - v) * u) : cur.p;
    return { ...cur, q: slerp(prev.q, cur.q, u), p };
  }

  /** Changes what the subscription asks for, in place: globs and {hz, velocity, space}, as
   * subscribe took them (left out: as before). The daemon moves it to the frames of its new
   * filter, starting with a full one, which drops from world what no longer matches. */
  async update(globs, opts = {}) {
    const was = this._msg;
    const msg = subscribeMessage(globs === undefined ? was.filter || [] : globs, {
      hz: opts.hz !== undefined ? opts.hz : was.hz,
      velocity: opts.velocity !== undefined ? opts.velocity : was.velocity,
      space: opts.space !== undefined ? opts.space : was.space,
    });
    const r = await this.client.request(msg);
    this._msg = msg;
    this.expires = r.expires;
    this.hz = r.hz;
    this.every = r.every;
  }

  async unsubscribe() {
    this._stop();
    this.client._subs.delete(this);
    await this.client.request({ op: "unsubscribe" });
  }

  async _start() {
    const r = await this.client.request(this._msg);
    this.expires = r.expires;
    this.hz = r.hz;
    this.every = r.every;
    if (r.expires > 0) {
      // UDP: renew at a third of the lifetime, so two lost renewals still leave time
      this._renew = setInterval(() => {
        this.client.request(this._msg).catch((e) => this._emit("error", e));
      }, (r.expires * 1000) / 3);
    }
  }

  _stop() {
    clearInterval(this._renew);
    this._renew = null;
  }

  _emit(event, ...args) {
    for (const fn of this._handlers.get(event) || []) fn(...args);
  }

  // One part of a frame: its objects apply at once (they are absolute poses); a keyframe,
  // once all its parts are in, also removes what it did not list.
  _frame(m) {
    const [i, n] = m.part || [0, 1];
    let a = this._parts.get(m.tick);
    if (!a) {
      a = { n, got: new Set(), names: new Set() };
      this._parts.set(m.tick, a);
    }
    if (a.got.has(i)) return; // a duplicate
    a.got.add(i);
    for (const e of m.objects || []) {
      a.names.add(e.name);
      const old = this.world.get(e.name);
      if (old && old.tick > m.tick) continue; // an older part arriving late (UDP)
      const pose = {
        q: e.q,
        p: e.p || (old ? old.p : undefined),
        parent: e.parent !== undefined ? e.parent : old ? old.parent : undefined,
        omega: e.omega,
        vel: e.vel,
        tick: m.tick,
        t: m.t,
      };
      if (old) this._prev.set(e.name, old);
      this.world.set(e.name, pose);
      this._emit("change", e.name, pose);
    }
    for (const name of m.removed || []) this._remove(name);
    if (a.got.size < a.n) return;
    this._parts.delete(m.tick);
    for (const t of this._parts.keys()) if (t < m.tick) this._parts.delete(t); // given up
    if (m.full) {
      for (const [name, pose] of this.world) {
        if (!a.names.has(name) && pose.tick <= m.tick) this._remove(name);
      }
    }
    this.frameCount++;
    this._emit("frame", { tick: m.tick, t: m.t, full: m.full, names: a.names });
  }

  _remove(name) {
    if (!this.world.delete(name)) return;
    this._prev.delete(name);
    this._emit("change", name, null);
  }
}

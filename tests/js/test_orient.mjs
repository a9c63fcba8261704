// tests/js/test_orient.mjs: web/orient.js, the JavaScript client, under Node (node:test): its
// quaternion and Euler functions against scipy's values (tests/data/quat_reference.txt), and
// the client against a real orientd over WebSocket and over UDP (with the cookie handshake).
// Run by ctest as js_client: node --experimental-websocket --test (Node 20 has WebSocket only
// behind that flag). ORIENTD names the daemon under test.
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { readFileSync } from "node:fs";
import { dirname, join } from "node:path";
import { test } from "node:test";
import { fileURLToPath } from "node:url";

import { mkdtempSync, rmSync, writeFileSync } from "node:fs";
import { tmpdir } from "node:os";

import { blake2b, fromHex, toHex } from "../../web/blake2b.js";
import * as orient from "../../web/orient.js";

const REPO = join(dirname(fileURLToPath(import.meta.url)), "..", "..");
// Node 18 has no WebSocket, Node 20 only with --experimental-websocket: the WebSocket cases say
// they are skipped there, and the UDP ones still run.
const NO_WS = typeof globalThis.WebSocket === "undefined" ? "this Node has no WebSocket" : false;
const skipFor = (transport) => ({ skip: transport === "ws" ? NO_WS : false });
const ORIENTD = process.env.ORIENTD || join(REPO, "build", "daemon", "orientd");

// ---- The mathematics, against scipy ---------------------------------------------------------

function reference(kind) {
  const text = readFileSync(join(REPO, "tests", "data", "quat_reference.txt"), "utf8");
  return text.split("\n").map((l) => l.trim().split(/\s+/)).filter((f) => f[0] === kind);
}

const TAIT_BRYAN = /^([XYZ]{3}|[xyz]{3})$/;
const nums = (f, from) => f.slice(from).map(Number);

test("Euler angles to and from quaternions match scipy for all 12 Tait-Bryan sequences", () => {
  let n = 0;
  for (const f of reference("euler")) {
    if (!TAIT_BRYAN.test(f[1]) || new Set(f[1]).size < 3) continue; // proper Euler: not offered
    const v = nums(f, 2);
    assert.ok(orient.qangle(orient.fromEuler(v.slice(0, 3), f[1]), v.slice(3)) < 1e-12, f.join(" "));
    n++;
  }
  for (const f of reference("to_euler")) {
    if (!TAIT_BRYAN.test(f[1]) || new Set(f[1]).size < 3) continue;
    const v = nums(f, 2);
    const got = orient.toEuler(v.slice(0, 4), f[1]);
    got.forEach((a, i) => assert.ok(Math.abs(a - v[4 + i]) < 1e-9, f.join(" ")));
    n++;
  }
  assert.equal(n, 2 * 12 * 24);
});

test("at and near gimbal lock the angles still give back the rotation", () => {
  for (const order of ["XYZ", "ZYX", "YXZ", "xyz", "zyx", "yzx"]) {
    for (const pitch of [Math.PI / 2, -Math.PI / 2, Math.PI / 2 - 1e-9, -Math.PI / 2 + 1e-13]) {
      for (const outer of [0.3, -2.9, 1.7]) {
        const q = orient.fromEuler([outer, pitch, -0.4], order);
        const back = orient.fromEuler(orient.toEuler(q, order), order);
        assert.ok(orient.qangle(q, back) < 1e-7, `${order} ${pitch} ${outer}`);
      }
    }
  }
  assert.throws(() => orient.toEuler([1, 0, 0, 0], "XYX"), /Tait-Bryan/);
  assert.throws(() => orient.fromEuler([0, 0], "XYZ"), /3 finite/);
});

test("compose, apply, slerp, angle and matrix match scipy", () => {
  const close = (a, b, eps, what) => a.forEach((x, i) => assert.ok(Math.abs(x - b[i]) < eps, what));
  for (const f of reference("compose")) {
    const v = nums(f, 1);
    assert.ok(orient.qangle(orient.qmul(v.slice(0, 4), v.slice(4, 8)), v.slice(8)) < 1e-12);
  }
  for (const f of reference("apply")) {
    const v = nums(f, 1);
    const scale = Math.max(1, ...v.slice(4, 7).map(Math.abs));
    close(orient.qrotate(v.slice(0, 4), v.slice(4, 7)), v.slice(7), 1e-13 * scale, f.join(" "));
  }
  for (const f of reference("slerp")) {
    const v = nums(f, 1);
    assert.ok(orient.qangle(orient.slerp(v.slice(0, 4), v.slice(4, 8), v[8]), v.slice(9)) < 1e-12);
  }
  for (const f of reference("angle")) {
    const v = nums(f, 1);
    assert.ok(Math.abs(orient.qangle(v.slice(0, 4), v.slice(4, 8)) - v[8]) < 1e-12, f.join(" "));
  }
  for (const f of reference("to_matrix")) {
    const v = nums(f, 1);
    close(orient.matrix(v.slice(0, 4)).flat(), v.slice(4), 1e-14, f.join(" "));
  }
  // slerp takes the shorter arc, and the lerp fallback keeps tiny steps exact to the ulp
  const a = [1, 0, 0, 0];
  const b = orient.fromAxisAngle([0, 0, 1], 3);
  assert.ok(Math.abs(orient.qangle(a, orient.slerp(a, b.map((x) => -x), 0.5)) - 1.5) < 1e-12);
  const tiny = orient.fromAxisAngle([1, 0, 0], 1e-9);
  assert.ok(Math.abs(orient.qangle(a, orient.slerp(a, tiny, 0.25)) - 2.5e-10) < 1e-20);
});

test("BLAKE2b matches RFC 7693 and the tags of tests/data/auth_vectors.txt", () => {
  const enc = new TextEncoder();
  // RFC 7693 Appendix A: BLAKE2b-512("abc")
  assert.equal(toHex(blake2b(enc.encode("abc"))),
    "ba80a53f981c4d0d6a2797b69f12f6e94c212f14685ac4b74b12bb6fdbffa2d1" +
    "7d87c5392aab792dc252d5de4533cc9518d38aa8dbf1925ab92386edd4009923");
  const text = readFileSync(join(REPO, "tests", "data", "auth_vectors.txt"), "utf8");
  let n = 0;
  for (const line of text.split("\n")) {
    if (line === "" || line.startsWith("#")) continue;
    const [secret, tag] = line.split(" ", 2);
    const datagram = line.slice(secret.length + tag.length + 2);
    const at = datagram.lastIndexOf(`"tag":"${tag}"`) + 7;
    const unsigned = datagram.slice(0, at) + datagram.slice(at + 32);
    assert.equal(toHex(blake2b(enc.encode(unsigned), 16, fromHex(secret))), tag, datagram);
    n++;
  }
  assert.ok(n >= 100, `${n} vectors`);
  // block boundaries: 0, 127, 128, 129 and 256 bytes, keyed and not, against hashlib's values
  // (hashlib.blake2b(bytes(range(n)) mod 256, digest_size=16, key=bytes(range(32))))
  const key = Uint8Array.from({ length: 32 }, (_, i) => i);
  const want = {
    0: "3daf97bce7888fd59773c66bf647459c",
    127: "1bd91774d74d27c31ebf3b9089a29219",
    128: "45d43af02414a146c8803c3f7da3554d",
    129: "aab5517a7ade99ce990a81aa3d3ea27d",
    256: "c7eca2c1ae35a1e0f627b8ebbe105c94",
  };
  for (const [len, hex] of Object.entries(want)) {
    const data = Uint8Array.from({ length: Number(len) }, (_, i) => i % 256);
    assert.equal(toHex(blake2b(data, 16, key)), hex, `length ${len}`);
  }
});

// ---- Against a real orientd ------------------------------------------------------------------

// Starts orientd (UDP on a free port, HTTP/WebSocket on another) and resolves to its addresses.
function startDaemon(...args) {
  const proc = spawn(ORIENTD, ["--port", "0", "--http-port", "auto", "--tick-hz", "50", ...args], {
    stdio: ["ignore", "pipe", "pipe"],
  });
  let stderr = "";
  proc.stderr.on("data", (d) => (stderr += d));
  return new Promise((resolve, reject) => {
    let out = "";
    const timer = setTimeout(() => reject(new Error(`orientd did not start: ${stderr}`)), 10000);
    proc.stdout.on("data", (d) => {
      out += d;
      const udp = /listening on udp:\/\/([^\s]+)\n/.exec(out);
      const http = /serving http:\/\/([^\s/]+)\//.exec(out);
      if (udp && http) {
        clearTimeout(timer);
        resolve({
          proc,
          udp: `udp://${udp[1]}`,
          ws: `ws://${http[1]}/ws`,
          stop: () => new Promise((done) => {
            proc.on("exit", (code) => done({ code, stderr }));
            proc.kill("SIGTERM");
          }),
        });
      }
    });
  });
}

async function withDaemon(fn, ...args) {
  const d = await startDaemon(...args);
  try {
    await fn(d);
  } finally {
    const { code, stderr } = await d.stop();
    assert.equal(code, 0, stderr);
    assert.doesNotMatch(stderr, /Sanitizer|runtime error/);
  }
}

for (const transport of ["ws", "udp"]) {
  test(`over ${transport}: set, get, lookup, batch, list, delete, stats, ping`, skipFor(transport), () =>
    withDaemon(async (d) => {
      const c = await orient.connect(d[transport]);
      try {
        await c.set("js/arm", { euler: [90, 0, 0], order: "ZYX", deg: true, p: [0, 0, 1], teleport: true, ack: true });
        await c.set("js/hand", { p: [0.5, 0, 0], parent: "js/arm", ack: true });
        const hand = await c.get("js/hand");
        assert.equal(hand.parent, "js/arm");
        assert.deepEqual(hand.p, [0.5, 0, 0]);
        const t = await c.lookup("js/arm", "js/hand"); // the hand seen from the arm
        assert.ok(Math.abs(t.p[0] - 0.5) < 1e-9 && t.from === "js/arm", JSON.stringify(t));
        // the arm's yaw of 90 degrees turns the hand's x onto y
        hand.world_p.forEach((v, i) => assert.ok(Math.abs(v - [0, 0.5, 1][i]) < 1e-9, JSON.stringify(hand)));
        const ack = await c.batch([["set", "js/b1", { q: [1, 0, 0, 0] }], ["rotate", "js/b1", { axis: [0, 0, 1], angle: 0.5 }]], { ack: true });
        assert.equal(ack.applied, 2, JSON.stringify(ack));
        const b1 = await c.get("js/b1");
        assert.ok(orient.qangle(b1.target, orient.fromAxisAngle([0, 0, 1], 0.5)) < 1e-9); // q follows it
        assert.deepEqual((await c.list("js/*")).sort(), ["js/arm", "js/b1", "js/hand"]);
        await c.delete("js/b1");
        await assert.rejects(c.get("js/b1"), (e) => e.code === "unknown_name");
        await assert.rejects(c.set("js/x", { q: [0, 0, 0, 0], ack: true }), (e) => e.code === "zero_quaternion");
        const s = await c.stats();
        assert.equal(s.objects, 2);
        assert.equal(s.ws.open, transport === "ws" ? 1 : 0);
        const p = await c.ping();
        assert.ok(p.rttMs >= 0 && p.t > 0);
      } finally {
        c.close();
      }
    }));

  test(`over ${transport}: a subscription keeps a world map and tells of each change`, { skip: NO_WS }, () =>
    withDaemon(async (d) => {
      const c = await orient.connect(d[transport]);
      const other = await orient.connect(d[transport === "ws" ? "udp" : "ws"]);
      try {
        await c.set("sub/a", { q: [1, 0, 0, 0], ack: true });
        const changes = [];
        const sub = await c.subscribe(["sub/*"], { hz: 25, onChange: (name, pose) => changes.push([name, pose]) });
        assert.equal(sub.expires === 0, transport === "ws"); // a WebSocket's lasts the connection
        await sub.waitUntil((s) => s.world.has("sub/a"), 3000);
        const q = orient.fromAxisAngle([1, 0, 0], 1);
        await other.set("sub/b", { q, p: [1, 2, 3], teleport: true, ack: true }); // the other transport
        await sub.waitUntil((s) => s.world.has("sub/b"), 3000);
        assert.ok(orient.qangle(sub.world.get("sub/b").q, q) < 1e-9);
        assert.deepEqual(sub.world.get("sub/b").p, [1, 2, 3]);
        assert.ok(changes.some(([n, pose]) => n === "sub/b" && pose !== null));
        await other.delete("sub/a");
        await sub.waitUntil((s) => !s.world.has("sub/a"), 3000);
        assert.ok(changes.some(([n, pose]) => n === "sub/a" && pose === null));
        const mid = sub.sample("sub/b", sub.world.get("sub/b").t);
        assert.ok(orient.qangle(mid.q, q) < 1e-9);
        await sub.unsubscribe();
        const s = await other.stats();
        assert.equal(s.subscribers, 0);
      } finally {
        c.close();
        other.close();
      }
    }));
}

// A key file with one key that may write and read arm/*, and the daemon's anonymous role
// reading only public/*.
const SECRET = "00112233445566778899aabbccddeeff00112233445566778899aabbccddeeff";

for (const transport of ["ws", "udp"]) {
  test(`over ${transport}: a signed client may do what its key allows, an unsigned one not`, skipFor(transport), async () => {
    const dir = mkdtempSync(join(tmpdir(), "orient-js-"));
    const keys = join(dir, "keys");
    writeFileSync(keys, `arm ${SECRET} write:arm/* read:arm/*\nops ${SECRET.replace("00", "aa")} admin\n`, { mode: 0o600 });
    try {
      await withDaemon(async (d) => {
        const signed = await orient.connect(d[transport], { key: "arm", secret: SECRET });
        const anon = await orient.connect(d[transport]);
        const wrong = await orient.connect(d[transport], { key: "arm", secret: SECRET.replace("00", "01") });
        const ops = await orient.connect(d[transport], { key: "ops", secret: SECRET.replace("00", "aa") });
        try {
          await assert.rejects(wrong.get("arm/base"), (e) => e.code === "bad_auth"); // before arm's ctr moves on
          await signed.set("arm/base", { q: [1, 0, 0, 0], ack: true });
          assert.equal((await signed.get("arm/base")).name, "arm/base");
          await assert.rejects(signed.set("door", { q: [1, 0, 0, 0], ack: true }), (e) => e.code === "forbidden");
          await assert.rejects(anon.set("arm/base", { q: [1, 0, 0, 0], ack: true }), (e) => e.code === "forbidden");
          const sub = await signed.subscribe(["arm/*"], { hz: 25 });
          await sub.waitUntil((s) => s.world.has("arm/base"), 3000);
          await assert.rejects(signed.stats(), (e) => e.code === "forbidden"); // admin only
          const s = await ops.stats();
          assert.ok(s.keys.arm.updates >= 1 && s.keys.arm.rejects >= 1, JSON.stringify(s.keys));
        } finally {
          for (const c of [signed, anon, wrong, ops]) c.close();
        }
      }, "--keys", keys, "--anonymous", "read:public/*");
    } finally {
      rmSync(dir, { recursive: true });
    }
  });
}

const until = async (pred, ms, what) => {
  const end = Date.now() + ms;
  while (!pred()) {
    if (Date.now() > end) throw new Error(`not within ${ms} ms: ${what}`);
    await new Promise((r) => setTimeout(r, 20));
  }
};

test("over ws: keepalive outlives --ws-idle; a closed client rejects requests at once", { skip: NO_WS }, () =>
  withDaemon(async (d) => {
    const kept = await orient.connect(d.ws, { keepaliveMs: 300 });
    const silent = await orient.connect(d.ws, { keepaliveMs: 0 });
    const pending = silent.request({ op: "ping" }).then(() => null, (e) => e); // answered
    await until(() => silent.closeCode !== null, 4000, "the silent one is closed");
    assert.equal(silent.closeCode, 4002);
    assert.equal(await pending, null);
    const t0 = Date.now();
    await assert.rejects(silent.ping(), (e) => e.code === "closed" && /4002/.test(e.message));
    assert.ok(Date.now() - t0 < 100, "at once, not after a timeout");
    assert.equal(kept.closeCode, null); // its pings kept it open
    assert.ok((await kept.ping()).rttMs >= 0);
    kept.close();
    silent.close();
  }, "--ws-idle", "1"));

test("over ws: update() changes a subscription's filter in place", { skip: NO_WS }, () =>
  withDaemon(async (d) => {
    const c = await orient.connect(d.ws);
    try {
      await c.batch([["set", "u/a1", { q: [1, 0, 0, 0] }], ["set", "u/b1", { q: [1, 0, 0, 0] }]], { ack: true });
      const sub = await c.subscribe(["u/a*"], { hz: 25 });
      await sub.waitUntil((s) => s.world.has("u/a1"), 3000);
      assert.ok(!sub.world.has("u/b1"));
      await sub.update(["u/b*"]);
      await sub.waitUntil((s) => s.world.has("u/b1") && !s.world.has("u/a1"), 3000);
      assert.equal(sub.hz, 25); // kept
      assert.equal((await c.stats()).subscribers, 1);
    } finally {
      c.close();
    }
  }));

test("over ws: the daemon's close code reaches the client", { skip: NO_WS }, () =>
  withDaemon(async (d) => {
    const c = await orient.connect(d.ws);
    const closed = new Promise((resolve) => {
      const poll = setInterval(() => {
        if (c.closeCode !== null) {
          clearInterval(poll);
          resolve(c.closeCode);
        }
      }, 20);
    });
    assert.equal(await closed, 4002); // idle: it sent nothing for --ws-idle 1
    c.close();
  }, "--ws-idle", "1"));

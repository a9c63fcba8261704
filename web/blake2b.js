// web/blake2b.js: BLAKE2b (RFC 7693), keyed, for signing requests in orient.js: browsers'
// WebCrypto has no BLAKE2b, and orientd's tags are libsodium's crypto_generichash (keyed
// BLAKE2b) of the request's bytes (proto/auth.h). Written from the RFC, in BigInt for clarity:
// a request of a few hundred bytes is a few 128-byte blocks, well under a millisecond.

const MASK = (1n << 64n) - 1n;

// The initialization vector: SHA-512's (RFC 7693 section 2.6).
const IV = [
  0x6a09e667f3bcc908n, 0xbb67ae8584caa73bn, 0x3c6ef372fe94f82bn, 0xa54ff53a5f1d36f1n,
  0x510e527fade682d1n, 0x9b05688c2b3e6c1fn, 0x1f83d9abfb41bd6bn, 0x5be0cd19137e2179n,
];

// The message schedule of each of the 12 rounds (section 2.7; rounds 10 and 11 repeat 0 and 1).
const SIGMA = [
  [0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15],
  [14, 10, 4, 8, 9, 15, 13, 6, 1, 12, 0, 2, 11, 7, 5, 3],
  [11, 8, 12, 0, 5, 2, 15, 13, 10, 14, 3, 6, 7, 1, 9, 4],
  [7, 9, 3, 1, 13, 12, 11, 14, 2, 6, 5, 10, 4, 0, 15, 8],
  [9, 0, 5, 7, 2, 4, 10, 15, 14, 1, 11, 12, 6, 8, 3, 13],
  [2, 12, 6, 10, 0, 11, 8, 3, 4, 13, 7, 5, 15, 14, 1, 9],
  [12, 5, 1, 15, 14, 13, 4, 10, 0, 7, 6, 3, 9, 2, 8, 11],
  [13, 11, 7, 14, 12, 1, 3, 9, 5, 0, 15, 4, 8, 6, 2, 10],
  [6, 15, 14, 9, 11, 3, 0, 8, 12, 2, 13, 7, 1, 4, 10, 5],
  [10, 2, 8, 4, 7, 6, 1, 5, 15, 11, 9, 14, 3, 12, 13, 0],
];

function rotr(x, n) {
  return ((x >> n) | (x << (64n - n))) & MASK;
}

// The mixing function G (section 3.1) on v[a], v[b], v[c], v[d] with the words x and y.
function mix(v, a, b, c, d, x, y) {
  v[a] = (v[a] + v[b] + x) & MASK;
  v[d] = rotr(v[d] ^ v[a], 32n);
  v[c] = (v[c] + v[d]) & MASK;
  v[b] = rotr(v[b] ^ v[c], 24n);
  v[a] = (v[a] + v[b] + y) & MASK;
  v[d] = rotr(v[d] ^ v[a], 16n);
  v[c] = (v[c] + v[d]) & MASK;
  v[b] = rotr(v[b] ^ v[c], 63n);
}

// The compression function F (section 3.2) of the 128-byte block at `block`, after `count`
// bytes in all, `last` for the final block.
function compress(h, block, count, last) {
  const m = [];
  for (let i = 0; i < 16; i++) {
    let w = 0n;
    for (let j = 7; j >= 0; j--) w = (w << 8n) | BigInt(block[8 * i + j]);
    m.push(w);
  }
  const v = [...h, ...IV];
  v[12] ^= BigInt(count) & MASK;
  v[13] ^= BigInt(count) >> 64n;
  if (last) v[14] ^= MASK;
  for (let r = 0; r < 12; r++) {
    const s = SIGMA[r % 10];
    mix(v, 0, 4, 8, 12, m[s[0]], m[s[1]]);
    mix(v, 1, 5, 9, 13, m[s[2]], m[s[3]]);
    mix(v, 2, 6, 10, 14, m[s[4]], m[s[5]]);
    mix(v, 3, 7, 11, 15, m[s[6]], m[s[7]]);
    mix(v, 0, 5, 10, 15, m[s[8]], m[s[9]]);
    mix(v, 1, 6, 11, 12, m[s[10]], m[s[11]]);
    mix(v, 2, 7, 8, 13, m[s[12]], m[s[13]]);
    mix(v, 3, 4, 9, 14, m[s[14]], m[s[15]]);
  }
  for (let i = 0; i < 8; i++) h[i] ^= v[i] ^ v[i + 8];
}

/** The BLAKE2b digest of `data` (Uint8Array), outLen bytes (1..64), under `key` (Uint8Array of
 * 0..64 bytes; empty: unkeyed), as a Uint8Array. */
export function blake2b(data, outLen = 64, key = new Uint8Array(0)) {
  if (!(outLen >= 1 && outLen <= 64) || key.length > 64) throw new RangeError("blake2b: bad sizes");
  const h = IV.slice();
  h[0] ^= 0x01010000n ^ (BigInt(key.length) << 8n) ^ BigInt(outLen);
  // A key is the first block, zero-padded; then the data. Every block but the last is
  // compressed as soon as a later byte shows it is not the last.
  const input = new Uint8Array((key.length ? 128 : 0) + data.length);
  input.set(key, 0);
  input.set(data, key.length ? 128 : 0);
  const blocks = Math.max(1, Math.ceil(input.length / 128));
  for (let b = 0; b < blocks - 1; b++) compress(h, input.subarray(128 * b, 128 * b + 128), 128 * (b + 1), false);
  const tail = new Uint8Array(128);
  tail.set(input.subarray(128 * (blocks - 1)));
  compress(h, tail, input.length, true);
  const out = new Uint8Array(outLen);
  for (let i = 0; i < outLen; i++) out[i] = Number((h[i >> 3] >> BigInt(8 * (i & 7))) & 0xffn);
  return out;
}

export function toHex(bytes) {
  return Array.from(bytes, (b) => b.toString(16).padStart(2, "0")).join("");
}

export function fromHex(hex) {
  if (!/^([0-9a-fA-F]{2})*$/.test(hex)) throw new RangeError("not hex");
  return Uint8Array.from(hex.match(/../g) || [], (x) => parseInt(x, 16));
}

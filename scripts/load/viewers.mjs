#!/usr/bin/env node
// Many headless viewers in one Node process: a plain WebSocket client over `net` (RFC 6455,
// no packages), hand-decoded splatcast.v1 protobufs. Each viewer joins a room, subscribes to
// one H.264 stream (round robin over the room's avatars) and counts frames, frame-id gaps and
// latency (mocap receive -> chunk received, both on CLOCK_MONOTONIC of this machine).
// Misbehaving viewers for the fault tests: --slow N (stop reading after join: kernel buffers
// fill, the server must skip them to keyframes and drop them at the stall timeout without
// hurting anyone), --drop N (close the TCP connection in the middle of a WebSocket frame, over
// and over, reconnecting each time).
// Stops by itself after --seconds; prints one JSON summary on stdout.
//
//   node scripts/load/viewers.mjs --port 8080 --room load --viewers 200 --seconds 600
import net from 'node:net';
import crypto from 'node:crypto';

const args = Object.fromEntries(process.argv.slice(2).reduce((acc, a, i, all) => {
  if (a.startsWith('--')) acc.push([a.slice(2), all[i + 1] && !all[i + 1].startsWith('--') ? all[i + 1] : 'true']);
  return acc;
}, []));
const port = Number(args.port ?? 8080);
const host = args.host ?? '127.0.0.1';
const room = args.room ?? 'load';
const token = args.token ?? '';
const viewers = Number(args.viewers ?? 10);
const slow = Number(args.slow ?? 0);
const drop = Number(args.drop ?? 0);
const seconds = Number(args.seconds ?? 10);
const warmup = Number(args.warmup ?? 3);  // seconds before frames count (joins, first IDR)
const rampMs = Number(args['ramp-ms'] ?? 10);  // between connects
if (host !== '127.0.0.1' && host !== 'localhost' && host !== '::1') {
  console.error('viewers.mjs: loopback only'); process.exit(2);
}

const nowUs = () => Number(process.hrtime.bigint() / 1000n);

// ---- protobuf (just what we need).
function varint(n) {
  const out = [];
  let v = BigInt(n);
  do { let b = Number(v & 0x7fn); v >>= 7n; if (v) b |= 0x80; out.push(b); } while (v);
  return Buffer.from(out);
}
const field = (num, wire, payload) => Buffer.concat([varint((num << 3) | wire), payload]);
const lenField = (num, buf) => field(num, 2, Buffer.concat([varint(buf.length), buf]));
const strField = (num, s) => lenField(num, Buffer.from(s));
const joinMsg = (name) => lenField(1, Buffer.concat([strField(1, room), token ? strField(2, token) : Buffer.alloc(0), strField(3, name)]));
const subscribeMsg = (sid) => Buffer.concat([lenField(3, field(1, 0, varint(sid))), field(15, 0, varint(2))]);

function* fields(buf) {
  let p = 0;
  while (p < buf.length) {
    let key = 0, shift = 0, b;
    do { b = buf[p++]; key += (b & 0x7f) * 2 ** shift; shift += 7; } while (b & 0x80 && p < buf.length);
    const num = Math.floor(key / 8), wire = key % 8;
    if (wire === 0) {
      let v = 0; shift = 0;
      do { b = buf[p++]; v += (b & 0x7f) * 2 ** shift; shift += 7; } while (b & 0x80 && p < buf.length);
      yield [num, wire, v];
    } else if (wire === 2) {
      let len = 0; shift = 0;
      do { b = buf[p++]; len += (b & 0x7f) * 2 ** shift; shift += 7; } while (b & 0x80 && p < buf.length);
      yield [num, wire, buf.subarray(p, p + len)]; p += len;
    } else if (wire === 1) { yield [num, wire, buf.readDoubleLE(p)]; p += 8; }
    else if (wire === 5) { yield [num, wire, buf.readFloatLE(p)]; p += 4; }
    else return;
  }
}
const getFields = (buf) => { const o = {}; for (const [n, , v] of fields(buf)) (o[n] ??= []).push(v); return o; };

// ---- WebSocket client frames (masked, as RFC 6455 requires of clients).
function wsFrame(opcode, payload) {
  const mask = crypto.randomBytes(4);
  const len = payload.length;
  const head = len < 126 ? Buffer.from([0x80 | opcode, 0x80 | len])
    : len < 65536 ? Buffer.from([0x80 | opcode, 0x80 | 126, len >> 8, len & 255])
      : Buffer.concat([Buffer.from([0x80 | opcode, 0x80 | 127]), (() => { const b = Buffer.alloc(8); b.writeBigUInt64BE(BigInt(len)); return b; })()]);
  const body = Buffer.alloc(len);
  for (let i = 0; i < len; ++i) body[i] = payload[i] ^ mask[i & 3];
  return Buffer.concat([head, mask, body]);
}

const stats = [];
let stopping = false;
const t0 = nowUs();

function percentile(v, q) {
  if (!v.length) return null;
  const s = Float64Array.from(v).sort();
  return s[Math.min(s.length - 1, Math.floor(q * (s.length - 1) + 0.5))];
}

function startViewer(i, kind) {
  const st = { id: i, kind, frames: 0, keyframes: 0, gaps: 0, lost: 0, first: null, last: null, stream: 0,
    latency: [], transport: [], errors: 0, closes: 0, connects: 0, bytes: 0, joined: false };
  stats.push(st);
  const connect = () => {
    if (stopping) return;
    st.connects++;
    const sock = net.connect({ host, port });
    sock.setNoDelay(true);
    const key = crypto.randomBytes(16).toString('base64');
    let buf = Buffer.alloc(0), upgraded = false, msgParts = [], dropAfter = -1;
    sock.on('connect', () => sock.write(`GET / HTTP/1.1\r\nHost: ${host}:${port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n` +
      `Sec-WebSocket-Key: ${key}\r\nSec-WebSocket-Version: 13\r\nSec-WebSocket-Protocol: splatcast.v1\r\n\r\n`));
    const onMessage = (msg) => {
      for (const [num, , v] of fields(msg)) {
        if (num === 1) sock.write(wsFrame(2, joinMsg(`${kind}-${i}`)));
        else if (num === 2) {  // room state: pick our stream on the snapshot
          const rs = getFields(v);
          if (st.joined || rs[4]?.[0] !== 1) continue;
          st.joined = true;
          const ids = [];
          for (const a of rs[2] ?? []) for (const s of getFields(a)[3] ?? []) {
            const f = getFields(s); if ((f[2]?.[0] ?? 0) === 1) ids.push(f[1][0]);
          }
          if (!ids.length) { st.errors++; continue; }
          st.stream = ids[i % ids.length];
          sock.write(wsFrame(2, subscribeMsg(st.stream)));
          if (kind === 'slow') sock.pause();  // never read again
          if (kind === 'drop') dropAfter = 3 + Math.floor(Math.random() * 10);
        } else if (num === 4) {
          const c = getFields(v);
          const fid = c[2]?.[0] ?? 0, now = nowUs();
          if ((now - t0) / 1e6 < warmup) { st.last = fid; continue; }
          st.frames++;
          st.bytes += msg.length;
          if (c[3]?.[0]) st.keyframes++;
          if (st.first === null) st.first = fid;
          if (st.last !== null && fid !== st.last + 1 && st.frames > 1) { st.gaps++; st.lost += Math.max(0, fid - st.last - 1); }
          st.last = fid;
          const mr = c[6]?.[0] ?? 0, sent = c[11]?.[0] ?? 0;
          if (mr > 0) st.latency.push((now - mr) / 1000);
          if (sent > 0) st.transport.push((now - sent) / 1000);
          if (st.latency.length > 200000) st.latency.splice(0, 100000);
          if (st.transport.length > 200000) st.transport.splice(0, 100000);
        } else if (num === 6) st.errors++;
      }
    };
    sock.on('data', (chunk) => {
      buf = Buffer.concat([buf, chunk]);
      if (!upgraded) {
        const end = buf.indexOf('\r\n\r\n');
        if (end < 0) return;
        if (!buf.subarray(0, 12).toString().includes('101')) { st.errors++; sock.destroy(); return; }
        upgraded = true; buf = buf.subarray(end + 4);
      }
      while (buf.length >= 2) {
        const op = buf[0] & 15, fin = buf[0] & 0x80;
        let len = buf[1] & 127, off = 2;
        if (len === 126) { if (buf.length < 4) return; len = buf.readUInt16BE(2); off = 4; }
        else if (len === 127) { if (buf.length < 10) return; len = Number(buf.readBigUInt64BE(2)); off = 10; }
        if (dropAfter === 0 && buf.length > off + 8 && len > 64) {  // mid-frame: hang up now
          sock.destroy(); return;
        }
        if (buf.length < off + len) return;
        const payload = buf.subarray(off, off + len);
        buf = buf.subarray(off + len);
        if (op === 9) { sock.write(wsFrame(10, payload)); continue; }
        if (op === 8) { sock.end(); return; }
        if (op === 10) continue;
        msgParts.push(payload);
        if (fin) {
          const msg = msgParts.length === 1 ? msgParts[0] : Buffer.concat(msgParts);
          msgParts = [];
          onMessage(msg);
          if (dropAfter > 0) dropAfter--;
        }
      }
    });
    sock.on('error', () => {});
    sock.on('close', () => {
      st.closes++;
      st.joined = false;
      if (!stopping && kind !== 'slow') setTimeout(connect, kind === 'drop' ? 50 : 500);
    });
    st.sock = sock;
  };
  connect();
}

let n = 0;
const kinds = [...Array(viewers).fill('reader'), ...Array(slow).fill('slow'), ...Array(drop).fill('drop')];
const ramp = setInterval(() => {
  if (n >= kinds.length) { clearInterval(ramp); return; }
  startViewer(n, kinds[n]); n++;
}, rampMs);

setTimeout(() => {
  stopping = true;
  for (const s of stats) s.sock?.destroy();
  const elapsed = (nowUs() - t0) / 1e6 - warmup;
  const summarize = (kind) => {
    const vs = stats.filter((s) => s.kind === kind);
    const ratios = vs.map((s) => (s.first === null ? 0 : s.frames / Math.max(1, s.last - s.first + 1)));
    const all = vs.flatMap((s) => s.latency), tr = vs.flatMap((s) => s.transport);
    return {
      viewers: vs.length,
      frames: vs.reduce((a, s) => a + s.frames, 0),
      fps_per_viewer_mean: vs.length ? vs.reduce((a, s) => a + s.frames, 0) / vs.length / elapsed : 0,
      delivery_min: ratios.length ? Math.min(...ratios) : null,
      delivery_mean: ratios.length ? ratios.reduce((a, b) => a + b, 0) / ratios.length : null,
      viewers_below_99pct: ratios.filter((r) => r < 0.99).length,
      gaps: vs.reduce((a, s) => a + s.gaps, 0),
      frames_lost: vs.reduce((a, s) => a + s.lost, 0),
      latency_ms_p50: percentile(all, 0.5), latency_ms_p99: percentile(all, 0.99), latency_ms_max: percentile(all, 1),
      transport_ms_p50: percentile(tr, 0.5), transport_ms_p99: percentile(tr, 0.99),
      errors: vs.reduce((a, s) => a + s.errors, 0),
      connects: vs.reduce((a, s) => a + s.connects, 0),
      closes: vs.reduce((a, s) => a + s.closes, 0),
      mbytes: vs.reduce((a, s) => a + s.bytes, 0) / 1e6,
    };
  };
  const out = { seconds_measured: elapsed, reader: summarize('reader') };
  if (slow) out.slow = summarize('slow');
  if (drop) out.drop = summarize('drop');
  console.log(JSON.stringify(out));
  setTimeout(() => process.exit(0), 100);
}, seconds * 1000);

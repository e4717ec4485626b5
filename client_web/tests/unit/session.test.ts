// Protocol handling: every message here is built or parsed with the classes generated from
// proto/splatcast/v1, as the server's C++ is.
import { create, fromBinary, toBinary, type MessageInitShape } from '@bufbuild/protobuf';
import { describe, expect, it } from 'vitest';
import { ClientMessageSchema, type ClientMessage } from '../../src/gen/splatcast/v1/client_pb';
import { Codec } from '../../src/gen/splatcast/v1/common_pb';
import { Error_Code, RoomState_Event, ServerMessageSchema } from '../../src/gen/splatcast/v1/server_pb';
import { RoomSession, decodeServer, encodeClient } from '../../src/protocol/session';
import { FakeTimers, SocketFactory } from './fakes';

type ServerBody = MessageInitShape<typeof ServerMessageSchema>['body'];
const server = (body: ServerBody) => toBinary(ServerMessageSchema, create(ServerMessageSchema, { body }));
const sent = (bytes: Uint8Array[]): ClientMessage['body'][] => bytes.map((b) => fromBinary(ClientMessageSchema, b).body);
const cases = (bytes: Uint8Array[]) => sent(bytes).map((b) => b.case);

const avatar = (id: string, h264: number, jpeg?: number) => ({
  avatarId: id,
  displayName: `Avatar ${id}`,
  streams: [
    { streamId: h264, codec: Codec.H264, width: 512, height: 512, fps: 30 },
    ...(jpeg !== undefined ? [{ streamId: jpeg, codec: Codec.JPEG, width: 512, height: 512, fps: 30 }] : []),
  ],
});

const snapshot = (avatars = [avatar('a', 1, 2), avatar('b', 3, 4)]) =>
  server({ case: 'roomState', value: { room: 'demo', event: RoomState_Event.SNAPSHOT, avatars,
    viewers: [{ sessionId: 7n, name: 'me' }] } });

function setup(h264 = true) {
  const timers = new FakeTimers();
  const factory = new SocketFactory();
  const got = { configs: [] as number[], chunks: [] as Array<[number, number]>, errors: [] as string[], rooms: 0 };
  let wall = 1_000_000;
  const s = new RoomSession({
    url: 'ws://127.0.0.1:9/ws',
    room: 'demo',
    token: 'secret',
    name: 'tester',
    h264,
    socketFactory: factory.create,
    timers,
    backoff: { initialMs: 100, maxMs: 1000, factor: 2, jitter: 0 },
    pingIntervalMs: 1000,
    wallNow: () => wall,
    onStreamConfig: (c) => got.configs.push(c.streamId),
    onChunk: (c, captureMs) => got.chunks.push([c.frameId, captureMs]),
    onError: (code, m) => got.errors.push(`${code}: ${m}`),
    onRoom: () => got.rooms++,
  });
  return { s, timers, factory, got, setWall: (v: number) => (wall = v) };
}

describe('encodeClient / decodeServer', () => {
  it('round-trip through the generated classes', () => {
    const bytes = encodeClient({ case: 'requestKeyframe', value: { streamId: 42 } }, 9);
    const m = fromBinary(ClientMessageSchema, bytes);
    expect(m.requestId).toBe(9);
    expect(m.body).toMatchObject({ case: 'requestKeyframe', value: { streamId: 42 } });
    const d = decodeServer(server({ case: 'pong', value: { clientTimeUs: 5n, serverTimeUs: 6n } }));
    expect(d.ok && d.message.body.case).toBe('pong');
  });

  it('reports garbage and empty messages without throwing', () => {
    const bad = decodeServer(new Uint8Array([0xff, 0xff, 0xff, 0xff, 0x0f]));
    expect(bad.ok).toBe(false);
    if (!bad.ok) expect(bad.error).toMatch(/undecodable server message of 5 bytes/);
    const empty = decodeServer(new Uint8Array(0));
    expect(empty.ok).toBe(false);
    if (!empty.ok) expect(empty.error).toMatch(/no known body/);
    // A truncated video chunk: length prefix says more than there is.
    const chunk = server({ case: 'videoChunk', value: { streamId: 1, frameId: 2, data: new Uint8Array(100) } });
    expect(decodeServer(chunk.subarray(0, chunk.length - 10)).ok).toBe(false);
  });
});

describe('RoomSession', () => {
  it('sends a drag of camera moves at most every 33 ms, ending on the latest', () => {
    const { s, factory, timers } = setup();
    s.start();
    factory.last.open();
    factory.last.sent = [];
    // A 240 Hz pointer: 240 moves in one second.
    for (let i = 0; i < 240; i++) {
      s.setCamera('a', { yawDeg: i, pitchDeg: 0, distance: 1.5 });
      timers.advance(1000 / 240);
    }
    timers.advance(100);
    const cams = sent(factory.last.sent).filter((b) => b.case === 'setCamera');
    expect(cams.length).toBeGreaterThanOrEqual(25);
    expect(cams.length).toBeLessThanOrEqual(32); // under the server's 60 state changes a second
    const last = cams[cams.length - 1];
    expect(last.case === 'setCamera' && last.value.camera?.yawDeg).toBe(239);
  });

  it('joins with the token on open and pings for the clock', () => {
    const { s, factory } = setup();
    s.start();
    factory.last.open();
    const bodies = sent(factory.last.sent);
    expect(bodies[0]).toMatchObject({ case: 'joinRoom', value: { room: 'demo', token: 'secret', name: 'tester' } });
    expect(bodies[1].case).toBe('ping');
  });

  it('subscribes to every H.264 stream on the snapshot, and only once', () => {
    const { s, factory, got } = setup();
    s.start();
    factory.last.open();
    factory.last.sent = [];
    factory.last.receive(server({ case: 'welcome', value: { protocolVersion: 1, sessionId: 7n } }));
    factory.last.receive(snapshot());
    expect(got.rooms).toBe(1);
    expect(s.welcome?.protocolVersion).toBe(1);
    expect(sent(factory.last.sent)).toEqual([
      expect.objectContaining({ case: 'subscribe', value: expect.objectContaining({ streamId: 1 }) }),
      expect.objectContaining({ case: 'subscribe', value: expect.objectContaining({ streamId: 3 }) }),
    ]);
    factory.last.sent = [];
    factory.last.receive(snapshot()); // an AVATAR_CHANGED with the same avatars
    expect(factory.last.sent.length).toBe(0);
  });

  it('subscribes to the JPEG streams when the browser has no H.264', () => {
    const { s, factory } = setup(false);
    s.start();
    factory.last.open();
    factory.last.sent = [];
    factory.last.receive(snapshot([avatar('a', 1, 2), avatar('b', 3)]));
    const subs = sent(factory.last.sent).map((b) => (b.case === 'subscribe' ? b.value.streamId : -1));
    expect(subs).toEqual([2]); // b has no JPEG stream: nothing to show
  });

  it('useJpeg switches one avatar from H.264 to JPEG', () => {
    const { s, factory } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(snapshot());
    factory.last.sent = [];
    s.useJpeg('a');
    expect(sent(factory.last.sent)).toEqual([
      expect.objectContaining({ case: 'unsubscribe', value: expect.objectContaining({ streamId: 1 }) }),
      expect.objectContaining({ case: 'subscribe', value: expect.objectContaining({ streamId: 2 }) }),
    ]);
    expect([...s.subscriptions.keys()].sort()).toEqual([2, 3]);
  });

  it('want() narrows and widens the subscriptions (focus view and back)', () => {
    const { s, factory } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(snapshot());
    factory.last.sent = [];
    s.want(['b']);
    expect(sent(factory.last.sent)).toEqual([
      expect.objectContaining({ case: 'unsubscribe', value: expect.objectContaining({ streamId: 1 }) }),
    ]);
    factory.last.sent = [];
    s.want('all');
    expect(cases(factory.last.sent)).toEqual(['subscribe']);
  });

  it('measures the Ping/Pong round trip and reports it in the next Ping (Stats.rtt_us)', () => {
    const { s, timers, factory, setWall } = setup();
    s.start();
    setWall(1_000_000);
    factory.last.open();
    factory.last.receive(snapshot());
    const first = sent(factory.last.sent).find((b) => b.case === 'ping');
    expect(first?.case === 'ping' && first.value.lastRttUs).toBe(0n); // nothing measured yet
    setWall(1_000_012); // the pong arrives 12 ms after its ping left
    factory.last.receive(server({ case: 'pong', value: { clientTimeUs: 1_000_000_000n, serverTimeUs: 5n } }));
    expect(s.lastRttUs).toBeCloseTo(12_000, 3);
    factory.last.sent = [];
    timers.advance(1000);
    const next = sent(factory.last.sent).find((b) => b.case === 'ping');
    expect(next?.case === 'ping' && next.value.lastRttUs).toBe(12_000n);
  });

  it('passes configs and chunks of subscribed streams only, with capture time on the page clock', () => {
    const { s, factory, got, setWall } = setup();
    s.start();
    setWall(1_000_000); // ping leaves at page time 1e6 ms
    factory.last.open();
    factory.last.receive(snapshot());
    // Server steady clock = page wall clock - 999_000 ms; the pong arrives 2 ms later.
    setWall(1_000_002);
    factory.last.receive(server({ case: 'pong', value: { clientTimeUs: 1_000_000_000n, serverTimeUs: 1_001_000n } }));
    expect(s.clock.offsetMs).toBeCloseTo(-999_000, 6);
    factory.last.receive(server({ case: 'streamConfig', value: { streamId: 1, avatarId: 'a', codec: Codec.H264,
      codecString: 'avc1.42E01F', width: 512, height: 512 } }));
    factory.last.receive(server({ case: 'streamConfig', value: { streamId: 99, avatarId: 'x', codec: Codec.H264 } }));
    expect(got.configs).toEqual([1]);
    factory.last.receive(server({ case: 'videoChunk', value: { streamId: 1, frameId: 5, keyframe: true,
      data: new Uint8Array([0, 0, 0, 1, 0x65]), mocapReceiveTimeUs: 1_000_500n, renderStartUs: 1_000_900n } }));
    factory.last.receive(server({ case: 'videoChunk', value: { streamId: 1, frameId: 6,
      data: new Uint8Array([1]), renderStartUs: 1_000_950n } })); // not driven by new mocap: no latency
    factory.last.receive(server({ case: 'videoChunk', value: { streamId: 2, frameId: 1, data: new Uint8Array([1]) } }));
    expect(got.chunks.map(([f]) => f)).toEqual([5, 6]);
    // 1000.5 ms on the server clock = 1000.5 + 999_000 ms on the page clock.
    expect(got.chunks[0][1]).toBeCloseTo(1_000_000.5, 6);
    expect(got.chunks[1][1]).toBeNaN();
  });

  it('counts undecodable messages and surfaces server errors by code name', () => {
    const { s, factory, got } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(new Uint8Array([0x0a, 0x05, 0x01]));
    expect(s.badMessages).toBe(1);
    factory.last.receive(server({ case: 'error', value: { code: Error_Code.PERMISSION_DENIED,
      message: 'room demo: bad token' } }));
    expect(got.errors).toEqual([expect.stringMatching(/^BAD_MESSAGE: undecodable/),
      'PERMISSION_DENIED: room demo: bad token']);
    expect(s.joined).toBe(false); // no snapshot: still not in the room
  });

  it('rejoins and resubscribes by itself after the connection drops', () => {
    const { s, factory, timers } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(snapshot());
    expect(s.subscriptions.size).toBe(2);
    factory.last.drop(1006);
    expect(s.subscriptions.size).toBe(0);
    expect(s.joined).toBe(false);
    timers.advance(100);
    expect(factory.sockets.length).toBe(2);
    factory.last.open();
    expect(cases(factory.last.sent)).toEqual(['joinRoom', 'ping']);
    factory.last.receive(snapshot());
    expect(cases(factory.last.sent)).toEqual(['joinRoom', 'ping', 'subscribe', 'subscribe']);
  });

  it('keeps pinging while open and stops when down', () => {
    const { s, factory, timers } = setup();
    s.start();
    factory.last.open();
    timers.advance(3000);
    expect(cases(factory.last.sent).filter((c) => c === 'ping').length).toBe(4);
    factory.last.drop();
    const n = factory.sockets[0].sent.length;
    timers.advance(50);
    expect(factory.sockets[0].sent.length).toBe(n);
  });

  it('sends the control messages the panel needs', () => {
    const { s, factory } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(snapshot());
    factory.last.sent = [];
    s.setBlendshapes('a', { jawOpen: 0.8 }, true);
    s.setCamera('a', { yawDeg: 30, pitchDeg: -10, distance: 0.5 });
    s.startRecording('a');
    s.stopRecording('a');
    s.requestKeyframe(1);
    s.ack(1, 77, 1234.6);
    const b = sent(factory.last.sent);
    expect(b[0]).toMatchObject({ case: 'setBlendshapes', value: { avatarId: 'a', override: true } });
    if (b[0].case === 'setBlendshapes') expect(b[0].value.weights?.weights.jawOpen).toBeCloseTo(0.8, 6);
    expect(b[1]).toMatchObject({ case: 'setCamera', value: { avatarId: 'a', camera: { yawDeg: 30, pitchDeg: -10 } } });
    expect(b.slice(2).map((x) => x.case)).toEqual(['startRecording', 'stopRecording', 'requestKeyframe', 'ack']);
    expect(b[5]).toMatchObject({ case: 'ack', value: { streamId: 1, frameId: 77, decodeUs: 1235 } });
  });

  it('leaves the room on stop and never reconnects', () => {
    const { s, factory, timers } = setup();
    s.start();
    factory.last.open();
    factory.last.receive(snapshot());
    s.stop();
    expect(cases(factory.last.sent).at(-1)).toBe('leaveRoom');
    timers.advance(10_000);
    expect(factory.sockets.length).toBe(1);
  });
});

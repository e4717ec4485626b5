// One viewer's session with splatcastd: joins a room over a reconnecting WebSocket, keeps the
// wanted streams subscribed (H.264, or JPEG where this browser cannot decode the H.264 stream),
// keeps a clock offset from Ping/Pong, and turns ServerMessages into callbacks. Every message is
// built and parsed with the classes generated from proto/splatcast/v1 (src/gen).
import { create, fromBinary, toBinary, type MessageInitShape } from '@bufbuild/protobuf';
import { ClientMessageSchema } from '../gen/splatcast/v1/client_pb';
import { Codec } from '../gen/splatcast/v1/common_pb';
import {
  ServerMessageSchema,
  type AvatarInfo,
  type MocapStatus,
  type RecordingStatus,
  type RoomState,
  type ServerMessage,
  type Stats,
  type StreamConfig,
  type VideoChunk,
  type Welcome,
  Error_Code,
} from '../gen/splatcast/v1/server_pb';
import { Connection, type ConnectionOptions, type ConnectionState, type Timers, realTimers } from '../net/connection';
import { ClockSync, wallNowMs } from '../net/clock';

export { Codec };
export type { AvatarInfo, RoomState, StreamConfig, VideoChunk, Welcome, Stats, RecordingStatus, MocapStatus };

type ClientBody = MessageInitShape<typeof ClientMessageSchema>['body'];

export function encodeClient(body: ClientBody, requestId = 0): Uint8Array {
  return toBinary(ClientMessageSchema, create(ClientMessageSchema, { body, requestId }));
}

export type Decoded = { ok: true; message: ServerMessage } | { ok: false; error: string };

// Never throws: a message that does not parse is reported, counted and dropped.
export function decodeServer(bytes: Uint8Array): Decoded {
  try {
    const message = fromBinary(ServerMessageSchema, bytes);
    if (message.body.case === undefined) {
      return { ok: false, error: `server message of ${bytes.length} bytes has no known body` };
    }
    return { ok: true, message };
  } catch (e) {
    return { ok: false, error: `undecodable server message of ${bytes.length} bytes: ${String(e)}` };
  }
}

// The stream of an avatar with the given codec, if the server offers one.
export function streamOf(avatar: AvatarInfo, codec: Codec): number | undefined {
  return avatar.streams.find((s) => s.codec === codec)?.streamId;
}

export interface SessionCallbacks {
  onConnection?(state: ConnectionState, detail: string): void;
  onWelcome?(w: Welcome): void;
  onRoom?(room: RoomState): void;
  onStreamConfig?(config: StreamConfig): void;
  onChunk?(chunk: VideoChunk, captureMs: number): void;
  onStats?(stats: Stats): void;
  onRecording?(status: RecordingStatus): void;
  onMocapStatus?(status: MocapStatus): void;
  onError?(code: string, message: string): void;
}

export interface SessionOptions extends SessionCallbacks {
  url: string;
  room: string;
  token: string;
  adminToken?: string; // JoinRoom.admin_token: needed for control actions when the server has one
  name: string;
  // Whether this browser decodes H.264 at all (VideoDecoder.isConfigSupported, probed before the
  // session starts); false subscribes to the JPEG streams. A stream whose exact codec string
  // turns out unsupported is switched with useJpeg().
  h264: boolean;
  socketFactory?: ConnectionOptions['socketFactory'];
  timers?: Timers;
  backoff?: ConnectionOptions['backoff'];
  pingIntervalMs?: number;
  wallNow?: () => number;
}

export const CAMERA_INTERVAL_MS = 33;

export class RoomSession {
  readonly clock = new ClockSync();
  readonly connection: Connection;
  room: RoomState | null = null;
  welcome: Welcome | null = null;
  joined = false;
  badMessages = 0;
  lastError = '';
  mocap: MocapStatus | null = null; // the latest MocapStatus of the room (every second)
  // The round trip of the last Ping/Pong, microseconds (0 = none yet); reported to the server in
  // the next Ping (Ping.last_rtt_us), which shows it in Stats.rtt_us.
  lastRttUs = 0;
  private wanted: Set<string> | 'all' = 'all';
  private subscribed = new Map<number, string>(); // stream id -> avatar id
  private jpegOnly = new Set<string>(); // avatars whose H.264 this browser cannot decode
  private pingTimer: unknown = null;
  private cameraTimer: unknown = null;
  private pendingCamera: { avatarId: string; camera: { yawDeg: number; pitchDeg: number; distance: number } } | null = null;
  private lastCameraMs = -Infinity;
  private readonly timers: Timers;
  private readonly wallNow: () => number;

  constructor(private readonly opts: SessionOptions) {
    this.timers = opts.timers ?? realTimers;
    this.wallNow = opts.wallNow ?? wallNowMs;
    this.connection = new Connection({
      url: opts.url,
      socketFactory: opts.socketFactory,
      timers: this.timers,
      backoff: opts.backoff,
      idleTimeoutMs: 5000,
      onOpen: () => this.onOpen(),
      onMessage: (d) => this.onMessage(d),
      onStateChange: (s, detail) => {
        if (s !== 'open') this.onDown();
        opts.onConnection?.(s, detail);
      },
    });
  }

  start(): void {
    this.connection.start();
  }

  stop(): void {
    if (this.joined) this.send({ case: 'leaveRoom', value: {} });
    this.stopPing();
    this.connection.stop();
  }

  // Which avatars to receive video for ('all' in the grid, one in the focused view).
  want(avatars: string[] | 'all'): void {
    this.wanted = avatars === 'all' ? 'all' : new Set(avatars);
    this.syncSubscriptions();
  }

  get subscriptions(): ReadonlyMap<number, string> {
    return this.subscribed;
  }

  requestKeyframe(streamId: number): void {
    this.send({ case: 'requestKeyframe', value: { streamId } });
  }

  ack(streamId: number, frameId: number, decodeUs: number): void {
    this.send({ case: 'ack', value: { streamId, frameId, decodeUs: Math.max(0, Math.round(decodeUs)) } });
  }

  // A drag moves the camera on every pointer event (60-240 Hz); the server takes 60 state changes a
  // second and every viewer sees the same camera, so send at most one per CAMERA_INTERVAL_MS,
  // always ending on the latest position.
  setCamera(avatarId: string, camera: { yawDeg: number; pitchDeg: number; distance: number }): void {
    this.pendingCamera = { avatarId, camera };
    if (this.cameraTimer !== null) return;
    const wait = this.lastCameraMs + CAMERA_INTERVAL_MS - this.timers.now();
    if (wait <= 0) return this.flushCamera();
    this.cameraTimer = this.timers.setTimeout(() => {
      this.cameraTimer = null;
      this.flushCamera();
    }, wait);
  }

  private flushCamera(): void {
    if (!this.pendingCamera) return;
    this.send({ case: 'setCamera', value: this.pendingCamera });
    this.pendingCamera = null;
    this.lastCameraMs = this.timers.now();
  }

  setBlendshapes(avatarId: string, weights: Record<string, number>, override: boolean): void {
    this.send({ case: 'setBlendshapes', value: { avatarId, weights: { weights }, override } });
  }

  startRecording(avatarId: string): void {
    this.send({ case: 'startRecording', value: { avatarId } });
  }

  stopRecording(avatarId: string): void {
    this.send({ case: 'stopRecording', value: { avatarId } });
  }

  send(body: ClientBody): boolean {
    return this.connection.send(encodeClient(body));
  }

  private onOpen(): void {
    this.subscribed.clear();
    this.joined = false;
    this.mocap = null;
    // Join at once; the server answers with Welcome (first) and then the room snapshot.
    this.send({
      case: 'joinRoom',
      value: {
        room: this.opts.room,
        token: this.opts.token,
        adminToken: this.opts.adminToken ?? '',
        name: this.opts.name,
        autoSubscribe: Codec.UNSPECIFIED,
      },
    });
    this.ping();
    this.stopPing();
    const every = this.opts.pingIntervalMs ?? 1000;
    const tick = () => {
      this.ping();
      this.pingTimer = this.timers.setTimeout(tick, every);
    };
    this.pingTimer = this.timers.setTimeout(tick, every);
  }

  private onDown(): void {
    this.stopPing();
    this.joined = false;
    this.subscribed.clear();
  }

  private stopPing(): void {
    if (this.pingTimer !== null) this.timers.clearTimeout(this.pingTimer);
    this.pingTimer = null;
  }

  private ping(): void {
    this.send({ case: 'ping', value: { clientTimeUs: BigInt(Math.round(this.wallNow() * 1000)),
      lastRttUs: BigInt(Math.round(this.lastRttUs)) } });
  }

  private onMessage(bytes: Uint8Array): void {
    const d = decodeServer(bytes);
    if (!d.ok) {
      this.badMessages++;
      this.lastError = d.error;
      this.opts.onError?.('BAD_MESSAGE', d.error);
      return;
    }
    const body = d.message.body;
    switch (body.case) {
      case 'welcome':
        this.welcome = body.value;
        this.opts.onWelcome?.(body.value);
        break;
      case 'roomState':
        this.onRoomState(body.value);
        break;
      case 'streamConfig':
        this.onStreamConfig(body.value);
        break;
      case 'videoChunk': {
        const c = body.value;
        if (!this.subscribed.has(c.streamId)) return; // a late chunk of a dropped subscription
        // Capture-to-display latency is defined on frames that new mocap drove: those carry the
        // server's receive time of that mocap frame (0 otherwise, docs/protocol.md).
        const serverUs = c.mocapReceiveTimeUs;
        const captureMs = serverUs !== 0n && this.clock.ready ? this.clock.toPageMs(Number(serverUs) / 1000) : NaN;
        this.opts.onChunk?.(c, captureMs);
        break;
      }
      case 'pong': {
        const now = this.wallNow();
        const rttMs = now - Number(body.value.clientTimeUs) / 1000;
        if (rttMs >= 0 && rttMs < 60_000) this.lastRttUs = rttMs * 1000;
        this.clock.add({
          sentMs: Number(body.value.clientTimeUs) / 1000,
          serverMs: Number(body.value.serverTimeUs) / 1000,
          receivedMs: now,
        });
        break;
      }
      case 'stats':
        this.opts.onStats?.(body.value);
        break;
      case 'recordingStatus':
        this.opts.onRecording?.(body.value);
        break;
      case 'mocapStatus':
        this.mocap = body.value;
        this.opts.onMocapStatus?.(body.value);
        break;
      case 'error': {
        const code = Error_Code[body.value.code] ?? String(body.value.code);
        this.lastError = `${code}: ${body.value.message}`;
        this.opts.onError?.(code, body.value.message);
        break;
      }
    }
  }

  private onRoomState(room: RoomState): void {
    this.room = room;
    if (!this.joined) {
      this.joined = true;
      this.connection.markHealthy();
    }
    this.opts.onRoom?.(room);
    this.syncSubscriptions();
  }

  private onStreamConfig(config: StreamConfig): void {
    if (!this.subscribed.has(config.streamId)) return;
    this.opts.onStreamConfig?.(config);
  }

  // This browser cannot decode the avatar's H.264 stream: switch it to its JPEG stream.
  useJpeg(avatarId: string): void {
    this.jpegOnly.add(avatarId);
    this.syncSubscriptions();
  }

  // Whether the avatar now gets (or will get) JPEG.
  isJpeg(avatarId: string): boolean {
    return !this.opts.h264 || this.jpegOnly.has(avatarId);
  }

  private desiredStreams(): Map<number, string> {
    const out = new Map<number, string>();
    if (!this.room || !this.joined) return out;
    for (const a of this.room.avatars) {
      if (this.wanted !== 'all' && !this.wanted.has(a.avatarId)) continue;
      const h264 = streamOf(a, Codec.H264);
      const jpeg = streamOf(a, Codec.JPEG);
      // Without H.264 support and without a JPEG stream there is nothing this page can show.
      const id = this.isJpeg(a.avatarId) ? jpeg : (h264 ?? jpeg);
      if (id !== undefined) out.set(id, a.avatarId);
    }
    return out;
  }

  private syncSubscriptions(): void {
    if (this.connection.state !== 'open' || !this.joined) return;
    const want = this.desiredStreams();
    for (const [id] of [...this.subscribed]) {
      if (!want.has(id)) {
        this.send({ case: 'unsubscribe', value: { streamId: id } });
        this.subscribed.delete(id);
      }
    }
    for (const [id, avatar] of want) {
      if (!this.subscribed.has(id)) {
        if (this.send({ case: 'subscribe', value: { streamId: id } })) this.subscribed.set(id, avatar);
      }
    }
  }
}

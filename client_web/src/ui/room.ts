// A room: the grid of every avatar with its name (responsive), or one focused avatar with the
// control panel. Owns the RoomSession and one StreamView (canvas + decoder worker) per stream.
import { routeHash, viewHash, webSocketUrl, type Route } from '../config';
import {
  Codec, RoomSession, type AvatarInfo, type RoomState, type StreamConfig, type VideoChunk,
} from '../protocol/session';
import { AvatarDriver_Driver } from '../gen/splatcast/v1/server_pb';
import { formatSnapshot } from '../stats/stats';
import { StreamView } from '../video/stream-view';
import { h } from './dom';
import { ControlPanel } from './control-panel';
import { PhonePanel } from './phone-panel';
import { dragToDegrees, rotate, zoom } from './orbit';
import { rememberRoom } from './lobby';

interface Tile {
  avatarId: string;
  el: HTMLElement;
  frame: HTMLElement; // holds the canvas
  caption: HTMLElement;
  badges: HTMLElement;
  overlay: HTMLElement;
  name: string; // the avatar's display name (the picture's accessible name, without the badges)
  view: StreamView | null;
}

const h264Cache = new Map<string, Promise<boolean>>();
const h264Known = new Map<string, boolean>();
export function h264Supported(codec: string): Promise<boolean> {
  let p = h264Cache.get(codec);
  if (!p) {
    p = (typeof VideoDecoder === 'undefined'
      ? Promise.resolve(false)
      : VideoDecoder.isConfigSupported({ codec, optimizeForLatency: true }).then((r) => r.supported === true, () => false));
    p.then((ok) => h264Known.set(codec, ok));
    h264Cache.set(codec, p);
  }
  return p;
}

const STATS_KEY = 'splatcast.stats';

type PendingChunk = [VideoChunk, number, number]; // chunk, capture ms, received ms

export class RoomView {
  readonly session: RoomSession;
  private route: Route;
  private readonly root: HTMLElement;
  private readonly tiles = new Map<string, Tile>();
  private readonly grid: HTMLElement;
  private readonly statusEl: HTMLElement;
  private readonly viewersEl: HTMLElement;
  private readonly errorEl: HTMLElement;
  private readonly side: HTMLElement;
  private panel: ControlPanel | null = null;
  private phonePanel: PhonePanel | null = null;
  private readonly recordings: string[] = []; // file names the server reported this session
  serverStats: { framesSent: number; framesDropped: number; queueBytes: number; rttUs: number; serverFps: number } | null = null;
  // Off by default (the overlay covers the mouth); the choice is remembered in this browser.
  private showStats = (() => {
    try {
      return localStorage.getItem(STATS_KEY) === '1';
    } catch {
      return false;
    }
  })();
  private statsTimer = 0;
  readonly views = new Map<number, { view: StreamView; avatarId: string }>();
  // Chunks of streams whose codec support is still being probed (the IDR must not be lost).
  private readonly pendingChunks = new Map<number, PendingChunk[]>();

  constructor(root: HTMLElement, route: Route, h264: boolean) {
    this.root = root;
    this.route = route;
    rememberRoom(route.room, route.token);
    this.statusEl = h('span', { class: 'conn', role: 'status', 'aria-live': 'polite' }, 'connecting…');
    this.viewersEl = h('span', { class: 'viewers' });
    this.errorEl = h('p', { class: 'error', role: 'alert' });
    this.grid = h('section', { class: 'grid', 'aria-label': 'Avatars' });
    this.side = h('div', { class: 'side' });
    const statsToggle = h('button', { type: 'button', 'aria-pressed': String(this.showStats), id: 'stats-toggle' },
      'Stats');
    this.root.classList.toggle('hide-stats', !this.showStats);
    statsToggle.addEventListener('click', () => {
      this.showStats = !this.showStats;
      try {
        localStorage.setItem(STATS_KEY, this.showStats ? '1' : '0');
      } catch {
        // storage refused (private mode): the toggle still works for this page
      }
      statsToggle.setAttribute('aria-pressed', String(this.showStats));
      this.root.classList.toggle('hide-stats', !this.showStats);
      this.refreshStats();
    });
    // "Copy invite link", shortened to "Invite" on a phone (the words in .long hide there).
    const inviteLabel = () => [h('span', { class: 'long' }, 'Copy '), 'invite', h('span', { class: 'long' }, ' link')];
    const invite = h('button', { type: 'button', id: 'invite-button' }, ...inviteLabel());
    invite.addEventListener('click', async () => {
      const link = `${location.origin}${location.pathname}${routeHash({ room: this.route.room, avatar: null,
        token: this.route.token })}`;
      try {
        await navigator.clipboard.writeText(link);
        invite.textContent = 'Link copied';
      } catch {
        window.prompt('Invite link', link);
      }
      setTimeout(() => invite.replaceChildren(...inviteLabel()), 2000);
    });
    root.replaceChildren(
      h('header', { class: 'topbar' },
        h('a', { href: '#/', class: 'brand', 'aria-label': 'splatcast lobby' }, 'splatcast'),
        h('h1', { class: 'room-title' }, route.room),
        this.viewersEl, this.statusEl, statsToggle, invite,
        h('a', { href: '#/', class: 'button', id: 'leave-link' }, 'Leave')),
      this.errorEl,
      h('main', { class: 'room', id: 'main' }, this.grid, this.side),
    );

    this.session = new RoomSession({
      url: webSocketUrl(window.location, route.room),
      room: route.room,
      token: route.token,
      adminToken: route.admin,
      name: route.name || 'viewer',
      h264: h264 && route.codec !== 'jpeg',
      onConnection: (state, detail) => {
        // "connected" (green) only once the room answered: an open socket to a room that does not
        // exist, or with a bad token, is not a connection to the room.
        this.setPill(state === 'open' ? 'joining…' : state === 'waiting' ? 'reconnecting…' : state,
          state === 'open' ? 'joining' : state, detail);
        if (state !== 'open') for (const t of this.tiles.values()) t.el.classList.add('stale');
      },
      onRoom: (room) => this.onRoom(room),
      onStreamConfig: (c) => this.onStreamConfig(c),
      onChunk: (c, captureMs) => {
        const receivedMs = performance.timeOrigin + performance.now();
        const pending = this.pendingChunks.get(c.streamId);
        if (pending) {
          if (pending.length < 240) pending.push([c, captureMs, receivedMs]);
          return;
        }
        this.views.get(c.streamId)?.view.chunk(c.frameId, c.keyframe, captureMs, receivedMs, c.data);
      },
      onStats: (st) => {
        this.serverStats = { framesSent: Number(st.framesSent), framesDropped: Number(st.framesDropped),
          queueBytes: st.queueBytes, rttUs: Number(st.rttUs), serverFps: st.serverFps };
      },
      onRecording: (r) => {
        const file = r.path.split('/').pop() ?? '';
        if (file && !this.recordings.includes(file)) this.recordings.push(file);
        if (this.panel && (r.avatarId === this.panel.avatarId || r.avatarId === '')) {
          this.panel.setRecording(r.active, r.active ? `writing ${file}` : `${r.framesWritten} frames saved as ${file}`);
        }
        this.panel?.setServerRecordings(this.recordings);
      },
      onMocapStatus: (st) => {
        this.phonePanel?.update(st);
        const room = this.session.room;
        if (room) for (const a of room.avatars) { const t = this.tiles.get(a.avatarId); if (t) this.updateTile(t, a); }
      },
      onError: (code, message) => {
        if (code === 'SHUTTING_DOWN') {
          // The connection comes back by itself (docs/protocol.md): say so, ask nothing.
          this.errorEl.textContent = 'The server is restarting; this page reconnects by itself.';
          this.setPill('server restarting…', 'waiting', message);
          return;
        }
        this.errorEl.textContent = `${code}: ${message}`;
        if (code === 'UNKNOWN_ROOM' || code === 'PERMISSION_DENIED') {
          this.setPill(code === 'UNKNOWN_ROOM' ? 'no such room' : 'not allowed in', 'refused', message);
          this.errorEl.append(' ', h('a', { href: '#/' }, 'Back to the lobby'));
        }
      },
    });
    this.applyRoute(route);
    this.session.start();
    this.statsTimer = window.setInterval(() => this.refreshStats(), 500);
  }

  // Whether a route can be shown by this view's session (else the page starts a new one).
  sameSession(r: Route): boolean {
    return r.room === this.route.room && r.token === this.route.token && r.codec === this.route.codec &&
      r.name === this.route.name && r.clean === this.route.clean;
  }

  // Grid <-> focus within the same room keeps the connection.
  applyRoute(route: Route): void {
    this.route = route;
    this.root.classList.toggle('focused', route.avatar !== null);
    this.root.classList.toggle('clean', route.clean);
    this.session.want(route.avatar ? [route.avatar] : 'all');
    for (const [id, v] of [...this.views]) {
      if (!this.session.subscriptions.has(id)) this.dropView(id, v.avatarId);
    }
    this.layout();
  }

  close(): void {
    window.clearInterval(this.statsTimer);
    this.panel?.dispose();
    this.session.stop();
    for (const [id, v] of [...this.views]) this.dropView(id, v.avatarId);
  }

  private setPill(text: string, state: string, detail: string): void {
    this.statusEl.textContent = text;
    this.statusEl.title = detail;
    this.statusEl.dataset.state = state;
  }

  private onRoom(room: RoomState): void {
    this.setPill('connected', 'open', `joined room ${room.room}`);
    this.viewersEl.textContent = `${room.viewers.length} viewer${room.viewers.length === 1 ? '' : 's'}`;
    this.errorEl.textContent = '';
    const ids = new Set(room.avatars.map((a) => a.avatarId));
    for (const [id, t] of [...this.tiles]) {
      if (!ids.has(id)) {
        if (t.view) this.dropView(t.view.streamId, id);
        t.el.remove();
        this.tiles.delete(id);
      }
    }
    for (const a of room.avatars) this.updateTile(this.tileFor(a), a);
    // Views whose subscription the session dropped (e.g. switched to JPEG).
    for (const [id, v] of [...this.views]) {
      if (!this.session.subscriptions.has(id)) this.dropView(id, v.avatarId);
    }
    this.layout();
  }

  private onStreamConfig(c: StreamConfig): void {
    if (c.codec === Codec.H264) {
      const known = h264Known.get(c.codecString);
      if (known === undefined) {
        this.pendingChunks.set(c.streamId, []);
        void h264Supported(c.codecString).then(() => this.onStreamConfig(c));
        return;
      }
      if (!known) {
        this.pendingChunks.delete(c.streamId);
        this.session.useJpeg(c.avatarId);
        return;
      }
    }
    const codec: 'h264' | 'jpeg' = c.codec === Codec.JPEG ? 'jpeg' : 'h264';
    let entry = this.views.get(c.streamId);
    if (!entry) {
      const view = new StreamView(
        c.streamId,
        () => this.session.requestKeyframe(c.streamId),
        (frameId, decodeUs) => this.session.ack(c.streamId, frameId, decodeUs),
      );
      entry = { view, avatarId: c.avatarId };
      this.views.set(c.streamId, entry);
      const tile = this.tiles.get(c.avatarId);
      if (tile) {
        if (tile.view && tile.view !== view) this.dropView(tile.view.streamId, c.avatarId);
        tile.view = view;
        this.attachCanvas(tile, view);
      }
    }
    entry.view.configure(codec, c.codecString, c.width, c.height);
    for (const [chunk, captureMs, receivedMs] of this.pendingChunks.get(c.streamId) ?? []) {
      entry.view.chunk(chunk.frameId, chunk.keyframe, captureMs, receivedMs, chunk.data);
    }
    this.pendingChunks.delete(c.streamId);
    this.tiles.get(c.avatarId)?.el.classList.remove('stale');
  }

  private dropView(streamId: number, avatarId: string): void {
    this.pendingChunks.delete(streamId);
    const v = this.views.get(streamId);
    if (!v) return;
    v.view.close();
    v.view.canvas.remove();
    this.views.delete(streamId);
    const t = this.tiles.get(avatarId);
    if (t && t.view === v.view) t.view = null;
  }

  private tileFor(a: AvatarInfo): Tile {
    let t = this.tiles.get(a.avatarId);
    if (t) return t;
    const caption = h('figcaption', {}, h('span', { class: 'avatar-name' }, a.displayName || a.avatarId));
    const badges = h('span', { class: 'badges' });
    caption.append(badges);
    const overlay = h('div', { class: 'stats-overlay', 'aria-label': 'Stream statistics' });
    const frame = h('div', { class: 'frame' }, overlay);
    const link = h('a', { class: 'focus-link', href: '#' }, 'Open');
    const el = h('figure', { class: 'tile', 'data-avatar': a.avatarId }, frame, caption, link);
    t = { avatarId: a.avatarId, el, frame, caption, badges, overlay, view: null, name: a.displayName || a.avatarId };
    this.tiles.set(a.avatarId, t);
    this.grid.append(el);
    return t;
  }

  private updateTile(t: Tile, a: AvatarInfo): void {
    (t.caption.querySelector('.avatar-name') as HTMLElement).textContent = a.displayName || a.avatarId;
    t.name = a.displayName || a.avatarId;
    t.view?.canvas.setAttribute('aria-label', `Video of ${t.name}`);
    const badge = (text: string, cls: string, title: string) => {
      const el = h('span', { class: `badge ${cls}` }, text);
      el.title = title;
      return el;
    };
    // "live" means a phone frame arrived in the last 2 s (MocapStatus); the idle animation, a
    // server replay and manual control are shown as what they are.
    const driver = this.session.mocap?.avatars.find((x) => x.avatarId === a.avatarId)?.driver;
    const D = AvatarDriver_Driver;
    const input = driver === undefined
      ? (a.mocapLive ? badge('mocap', 'mocap', 'Mocap drives this avatar') : badge('no input', 'idle', 'Nothing drives this avatar'))
      : driver === D.PHONE ? badge('live', 'live', 'A phone frame arrived in the last 2 s')
        : driver === D.REPLAY ? badge('replay', 'replay', 'A recording is replayed onto this avatar on the server')
          : driver === D.IDLE_ANIMATION ? badge('idle animation', 'idle', 'No phone: the avatar plays its idle animation')
            : driver === D.MANUAL ? null
              : badge('no input', 'idle', 'Nothing drives this avatar: it holds its last pose');
    t.badges.replaceChildren(
      ...(input ? [input] : []),
      ...(a.manualOverride ? [this.manualBadge(a)] : []),
      ...(a.recording ? [badge('● rec', 'rec', 'Recording the incoming mocap')] : []),
    );
    const focus = t.el.querySelector('.focus-link') as HTMLAnchorElement;
    const focused = this.route.avatar === a.avatarId;
    focus.href = routeHash({ ...this.route, avatar: focused ? null : a.avatarId });
    focus.textContent = focused ? 'Back to room' : 'Open';
    focus.setAttribute('aria-label', focused ? 'Back to the room grid' : `Open ${a.displayName || a.avatarId}`);
    if (this.panel && this.panel.avatarId === a.avatarId) {
      this.panel.update(this.panelInfo(a));
    }
  }

  private panelInfo(a: AvatarInfo) {
    const holder = a.manualHolder;
    const other = holder !== undefined && holder.sessionId !== 0n && holder.sessionId !== this.session.welcome?.sessionId;
    return { manualOverride: a.manualOverride, recording: a.recording, camera: a.camera,
      heldBy: other ? holder.name || 'another participant' : null };
  }

  // Manual control belongs to one participant: say who, so a frozen face has a name on it.
  private manualBadge(a: AvatarInfo): HTMLElement {
    const holder = a.manualHolder;
    const mine = holder !== undefined && holder.sessionId === this.session.welcome?.sessionId;
    const who = mine ? 'you' : holder?.name || 'someone';
    const el = h('span', { class: 'badge manual' }, `manual: ${who}`);
    el.title = `Manual blendshapes from ${who} drive this avatar until they release it or leave`;
    return el;
  }

  private attachCanvas(t: Tile, view: StreamView): void {
    const c = view.canvas;
    c.setAttribute('role', 'img');
    c.setAttribute('aria-label', `Video of ${t.name}`);
    t.frame.prepend(c);
    if (this.route.avatar === t.avatarId) this.enableOrbit(c);
  }

  private layout(): void {
    const focus = this.route.avatar;
    if (focus && this.session.room && !this.tiles.has(focus)) {
      this.errorEl.replaceChildren(`There is no avatar '${focus}' in room '${this.route.room}'. `,
        h('a', { href: routeHash({ ...this.route, avatar: null }) }, 'Show the whole room'));
    }
    for (const t of this.tiles.values()) {
      t.el.hidden = focus !== null && t.avatarId !== focus;
      t.el.classList.toggle('big', focus === t.avatarId);
      const a = this.session.room?.avatars.find((x) => x.avatarId === t.avatarId);
      if (a) this.updateTile(t, a);
      if (t.view && focus === t.avatarId) this.enableOrbit(t.view.canvas);
    }
    if (this.route.clean) return; // the picture alone: no panels, no links
    if (focus && (!this.panel || this.panel.avatarId !== focus)) {
      this.panel?.dispose();
      const avatarId = focus;
      this.panel = new ControlPanel(avatarId, {
        setBlendshapes: (weights, override, headRotation) =>
          this.session.send({ case: 'setBlendshapes', value: { avatarId, override,
            weights: { weights, headRotation: headRotation ?? [] } } }),
        setCamera: (o) => this.session.setCamera(avatarId, o),
        startRecording: () => this.session.startRecording(avatarId),
        stopRecording: () => this.session.stopRecording(avatarId),
        startServerReplay: (recording, loop) =>
          this.session.send({ case: 'startReplay', value: { avatarId, recording, loop } }),
        stopServerReplay: () => this.session.send({ case: 'stopReplay', value: { avatarId } }),
      });
      this.panel.setServerRecordings(this.recordings);
      const a = this.session.room?.avatars.find((x) => x.avatarId === avatarId);
      if (a) this.panel.update(this.panelInfo(a));
      this.phonePanel = new PhonePanel(avatarId);
      this.phonePanel.update(this.session.mocap);
      const clean = h('a', { id: 'clean-view-link', class: 'button', target: '_blank', rel: 'noopener',
        href: viewHash({ room: this.route.room, avatar: avatarId, token: this.route.token, codec: this.route.codec }) },
      'Clean view (OBS browser source)');
      const full = h('button', { type: 'button', id: 'fullscreen-button', onclick: () => {
        const frame = this.tiles.get(avatarId)?.frame;
        if (document.fullscreenElement) void document.exitFullscreen();
        else void frame?.requestFullscreen?.().catch(() => {});
      } }, 'Fullscreen');
      const pip = document.pictureInPictureEnabled
        ? h('button', { type: 'button', id: 'pip-button', onclick: () => void this.togglePip(avatarId) },
          'Picture-in-picture')
        : null;
      this.side.replaceChildren(this.phonePanel.el, h('p', { class: 'clean-view button-row' }, full, pip, clean),
        this.panel.el);
    } else if (!focus) {
      this.panel?.dispose();
      this.panel = null;
      this.phonePanel = null;
      this.side.replaceChildren();
    }
  }

  // The picture in a floating window (where the browser allows it): the canvas as a video stream.
  private async togglePip(avatarId: string): Promise<void> {
    if (document.pictureInPictureElement) {
      await document.exitPictureInPicture().catch(() => {});
      return;
    }
    const canvas = this.tiles.get(avatarId)?.view?.canvas;
    if (!canvas) return;
    const stream = canvas.captureStream(30);
    const video = h('video', { class: 'pip-source', muted: true, playsinline: true }) as HTMLVideoElement;
    video.muted = true;
    video.srcObject = stream;
    document.body.append(video);
    const done = () => {
      for (const t of stream.getTracks()) t.stop();
      video.remove();
    };
    video.addEventListener('leavepictureinpicture', done, { once: true });
    try {
      await video.play();
      await video.requestPictureInPicture();
    } catch {
      done();
    }
  }

  private enableOrbit(c: HTMLCanvasElement): void {
    if (c.dataset.orbit) return;
    c.dataset.orbit = '1';
    c.tabIndex = 0;
    c.setAttribute('aria-roledescription', 'orbit view');
    c.setAttribute('aria-keyshortcuts', 'ArrowLeft ArrowRight ArrowUp ArrowDown + -');
    let drag: { x: number; y: number; id: number } | null = null;
    const panel = () => (this.route.avatar && this.panel ? this.panel : null);
    c.addEventListener('pointerdown', (e) => {
      if (!panel()) return;
      drag = { x: e.clientX, y: e.clientY, id: e.pointerId };
      c.setPointerCapture(e.pointerId);
    });
    c.addEventListener('pointermove', (e) => {
      const p = panel();
      if (!drag || !p || e.pointerId !== drag.id) return;
      const [dy, dp] = dragToDegrees(e.clientX - drag.x, e.clientY - drag.y, c.clientWidth);
      drag.x = e.clientX;
      drag.y = e.clientY;
      p.setOrbit(rotate(p.orbit, dy, dp));
    });
    const end = () => (drag = null);
    c.addEventListener('pointerup', end);
    c.addEventListener('pointercancel', end);
    c.addEventListener('wheel', (e) => {
      const p = panel();
      if (!p) return;
      e.preventDefault();
      p.setOrbit(zoom(p.orbit, Math.exp(e.deltaY * 0.001)));
    }, { passive: false });
    c.addEventListener('keydown', (e) => {
      const p = panel();
      if (!p) return;
      const moves: Record<string, () => void> = {
        ArrowLeft: () => p.setOrbit(rotate(p.orbit, 10, 0)),
        ArrowRight: () => p.setOrbit(rotate(p.orbit, -10, 0)),
        ArrowUp: () => p.setOrbit(rotate(p.orbit, 0, 5)),
        ArrowDown: () => p.setOrbit(rotate(p.orbit, 0, -5)),
        '+': () => p.setOrbit(zoom(p.orbit, 1 / 1.1)),
        '=': () => p.setOrbit(zoom(p.orbit, 1 / 1.1)),
        '-': () => p.setOrbit(zoom(p.orbit, 1.1)),
      };
      const m = moves[e.key];
      if (m) {
        e.preventDefault();
        m();
      }
    });
  }

  private refreshStats(): void {
    if (!this.showStats) return;
    for (const t of this.tiles.values()) {
      const r = t.view?.report;
      t.overlay.textContent = r ? formatSnapshot(r.snapshot) : 'waiting for video…';
    }
  }
}

// Entry point: routes between the lobby and a room, and exposes a small read-only hook
// (window.splatcast) that the end-to-end tests and the latency measurement read.
import './styles.css';
import { isRouteHash, parseRoute, type Route } from './config';
import { renderLobby } from './ui/lobby';
import { RoomView, h264Supported } from './ui/room';
import { AvatarDriver_Driver } from './gen/splatcast/v1/server_pb';

// 'PHONE', 'IDLE_ANIMATION', ... from MocapStatus; '' before the first one.
const driverName = (d: AvatarDriver_Driver | undefined) => (d === undefined ? '' : AvatarDriver_Driver[d]);

const root = document.getElementById('app') as HTMLElement;
let room: RoomView | null = null;
let h264 = false;
let rendered = false;

async function route(): Promise<void> {
  // #main from the skip link (or any in-page anchor) is not a route: keep the current view.
  if (!isRouteHash(window.location.hash) && rendered) return;
  rendered = true;
  const r: Route = parseRoute(window.location.hash);
  if (r.view === 'lobby') {
    room?.close();
    room = null;
    document.title = 'splatcast';
    root.className = 'app';
    renderLobby(root, ['demo']);
    return;
  }
  if (room && room.sameSession(r)) {
    room.applyRoute(r);
  } else {
    room?.close();
    root.className = 'app';
    room = new RoomView(root, r, h264);
  }
  document.title = `${r.avatar ? r.avatar + ' · ' : ''}${r.room} · splatcast`;
}

interface DebugStream {
  streamId: number;
  avatarId: string;
  report: unknown;
}

declare global {
  interface Window {
    splatcast: {
      h264: boolean;
      state(): {
        connection: string;
        joined: boolean;
        reconnects: number;
        avatars: string[];
        avatarInfo: Array<{ id: string; name: string; live: boolean; manual: boolean; recording: boolean;
          driver: string }>;
        streams: DebugStream[];
        clockReady: boolean;
        serverStats: RoomView['serverStats'];
        lastError: string;
      };
      pixels(avatarId: string): Promise<ImageData | null>;
      latencies(avatarId?: string): number[];
      resetLatencies(): void;
    };
  }
}

window.splatcast = {
  get h264() {
    return h264;
  },
  state() {
    const s = room?.session;
    return {
      connection: s?.connection.state ?? 'none',
      joined: s?.joined ?? false,
      reconnects: s?.connection.reconnects ?? 0,
      avatars: s?.room?.avatars.map((a) => a.avatarId) ?? [],
      avatarInfo: s?.room?.avatars.map((a) => ({ id: a.avatarId, name: a.displayName, live: a.mocapLive,
        manual: a.manualOverride, recording: a.recording,
        driver: driverName(s.mocap?.avatars.find((d) => d.avatarId === a.avatarId)?.driver) })) ?? [],
      streams: [...(room?.views ?? new Map()).entries()].map(([streamId, v]) => ({
        streamId, avatarId: v.avatarId, report: v.view.report,
      })),
      clockReady: s?.clock.ready ?? false,
      serverStats: room?.serverStats ?? null,
      lastError: s?.lastError ?? '',
    };
  },
  async pixels(avatarId) {
    for (const v of room?.views.values() ?? []) if (v.avatarId === avatarId) return v.view.snapshot();
    return null;
  },
  latencies(avatarId) {
    const out: number[] = [];
    for (const v of room?.views.values() ?? []) if (!avatarId || v.avatarId === avatarId) out.push(...v.view.latencies);
    return out;
  },
  resetLatencies() {
    for (const v of room?.views.values() ?? []) v.view.latencies = [];
  },
};

// Probe once: Debian's Chromium decodes H.264 with WebCodecs, Chromium builds without
// proprietary codecs do not, and those get the JPEG streams.
// "Skip to content" moves the focus to the page's main region without touching the route.
document.querySelector('.skip-link')?.addEventListener('click', (e) => {
  const main = document.getElementById('main');
  if (!main) return;
  e.preventDefault();
  main.tabIndex = -1;
  main.focus();
});

h264 = await h264Supported('avc1.42E01F');
window.addEventListener('hashchange', () => void route());
await route();

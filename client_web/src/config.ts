// Where the page finds the server and what it asks of it. The daemon serves this page and its
// WebSocket endpoint on the same port, so by default the socket goes back to the page's host.
export const WS_PATH = '/'; // docs/protocol.md: ws://HOST:PORT/

// The room goes into the query string so an Ingress that hashes on it sends every viewer of a
// room to the same server (docs/deployment.md); the server ignores it.
export function webSocketUrl(loc: Location = window.location, room = ''): string {
  const override = new URLSearchParams(loc.search).get('ws');
  if (override) return override;
  const scheme = loc.protocol === 'https:' ? 'wss:' : 'ws:';
  const query = room ? `?room=${encodeURIComponent(room)}` : '';
  return `${scheme}//${loc.host}${WS_PATH}${query}`;
}

export interface Route {
  view: 'lobby' | 'room';
  room: string;
  avatar: string | null; // focused avatar, or null for the grid
  token: string;
  admin: string; // admin token for control actions, when the server has one
  name: string;
  codec: 'auto' | 'jpeg';
  clean: boolean; // #/view/<room>/<avatar>: the picture alone, no UI (an OBS browser source)
}

// Whether a location hash is one of the routes below; other hashes (the skip link's #main, an
// in-page anchor) leave the current view as it is.
export function isRouteHash(hash: string): boolean {
  return hash === '' || hash === '#' || hash.startsWith('#/');
}

// #/                          lobby
// #/room/<room>?token=..      room grid
// #/room/<room>/<avatar>?..   one avatar, with its control panel
// #/view/<room>/<avatar>?..   the clean view: that avatar's picture alone, nothing else
export function parseRoute(hash: string): Route {
  const raw = hash.replace(/^#/, '');
  const [path, query = ''] = raw.split('?');
  const q = new URLSearchParams(query);
  const parts = path.split('/').filter(Boolean).map((p) => decodeURIComponent(p));
  const base = {
    token: q.get('token') ?? '',
    admin: q.get('admin') ?? '',
    name: q.get('name') ?? '',
    codec: q.get('codec') === 'jpeg' ? ('jpeg' as const) : ('auto' as const),
    clean: false,
  };
  if (parts[0] === 'view' && parts[1] && parts[2]) {
    return { view: 'room', room: parts[1], avatar: parts[2], ...base, clean: true };
  }
  if (parts[0] === 'room' && parts[1]) {
    return { view: 'room', room: parts[1], avatar: parts[2] ?? null, ...base };
  }
  return { view: 'lobby', room: '', avatar: null, ...base };
}

// The clean view of one avatar (for OBS): `#/view/<room>/<avatar>` with the same query.
export function viewHash(r: Pick<Route, 'room' | 'token'> & { avatar: string } & Partial<Route>): string {
  return routeHash({ ...r, name: r.name || 'obs' }).replace(/^#\/room\//, '#/view/');
}

export function routeHash(r: Pick<Route, 'room' | 'avatar' | 'token'> & Partial<Route>): string {
  const path = ['room', r.room, ...(r.avatar ? [r.avatar] : [])].map(encodeURIComponent).join('/');
  const q = new URLSearchParams();
  if (r.token) q.set('token', r.token);
  if (r.admin) q.set('admin', r.admin);
  if (r.name) q.set('name', r.name);
  if (r.codec === 'jpeg') q.set('codec', 'jpeg');
  const qs = q.toString();
  return `#/${path}${qs ? '?' + qs : ''}`;
}

// Accepts a full invite link (https://host/#/room/demo?token=x), a hash, or a bare room name.
export function parseInvite(text: string): { room: string; token: string } | null {
  const t = text.trim();
  if (!t) return null;
  const hashAt = t.indexOf('#');
  if (hashAt >= 0) {
    const r = parseRoute(t.slice(hashAt));
    return r.view === 'room' ? { room: r.room, token: r.token } : null;
  }
  if (/^[\w.-]{1,64}$/.test(t)) return { room: t, token: '' };
  return null;
}

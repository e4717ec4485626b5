// The lobby: join a room by name and token or by pasting an invite link; rooms joined before
// are remembered in this browser.
import { parseInvite, routeHash } from '../config';
import { h } from './dom';

const RECENT_KEY = 'splatcast.recentRooms';
const NAME_KEY = 'splatcast.name';

export interface RecentRoom {
  room: string;
  token: string;
  at: number;
}

export function recentRooms(): RecentRoom[] {
  try {
    const v = JSON.parse(localStorage.getItem(RECENT_KEY) ?? '[]');
    return Array.isArray(v) ? v.filter((r) => typeof r?.room === 'string').slice(0, 8) : [];
  } catch {
    return [];
  }
}

export function rememberRoom(room: string, token: string): void {
  const list = recentRooms().filter((r) => r.room !== room);
  list.unshift({ room, token, at: Date.now() });
  try {
    localStorage.setItem(RECENT_KEY, JSON.stringify(list.slice(0, 8)));
  } catch {
    /* storage may be disabled */
  }
}

export function displayName(): string {
  try {
    return localStorage.getItem(NAME_KEY) ?? '';
  } catch {
    return '';
  }
}

function saveName(name: string): void {
  try {
    localStorage.setItem(NAME_KEY, name);
  } catch {
    /* ignore */
  }
}

export function renderLobby(root: HTMLElement, suggestedRooms: string[]): void {
  const roomInput = h('input', { id: 'room', name: 'room', required: true, autocomplete: 'off', value: 'demo',
    pattern: '[A-Za-z0-9_.\\-]{1,64}', 'aria-describedby': 'room-help' });
  const tokenInput = h('input', { id: 'token', name: 'token', type: 'password', autocomplete: 'off' });
  const nameInput = h('input', { id: 'name', name: 'name', autocomplete: 'nickname', maxlength: 64,
    value: displayName() });
  // type=text: a bare room name or "#/room/demo" is a valid invite too (parseInvite), and a url
  // input would refuse them before our handler runs.
  const inviteInput = h('input', { id: 'invite', name: 'invite', type: 'text', inputmode: 'url',
    autocomplete: 'off', placeholder: 'https://host:8080/#/room/demo?token=…, #/room/demo or demo' });
  const inviteError = h('p', { class: 'error', id: 'invite-error', role: 'alert' });

  const go = (room: string, token: string) => {
    const name = nameInput.value.trim();
    saveName(name);
    rememberRoom(room, token);
    window.location.hash = routeHash({ room, avatar: null, token, name });
  };

  const joinForm = h('form', { class: 'card', 'aria-labelledby': 'join-title' },
    h('h2', { id: 'join-title' }, 'Join a room'),
    h('label', { for: 'room' }, 'Room'), roomInput,
    h('small', { id: 'room-help' }, 'Letters, digits, dot, dash and underscore.'),
    h('label', { for: 'token' }, 'Token (if the room has one)'), tokenInput,
    h('label', { for: 'name' }, 'Your name (shown to others)'), nameInput,
    h('button', { type: 'submit', class: 'primary' }, 'Join'),
  );
  joinForm.addEventListener('submit', (e) => {
    e.preventDefault();
    if (!joinForm.reportValidity()) return;
    go(roomInput.value.trim(), tokenInput.value);
  });

  const inviteForm = h('form', { class: 'card', 'aria-labelledby': 'invite-title' },
    h('h2', { id: 'invite-title' }, 'Open an invite link'),
    h('label', { for: 'invite' }, 'Invite link'), inviteInput, inviteError,
    h('button', { type: 'submit' }, 'Open link'),
  );
  inviteForm.addEventListener('submit', (e) => {
    e.preventDefault();
    const inv = parseInvite(inviteInput.value);
    if (!inv) {
      inviteError.textContent = 'That is not a splatcast room link (it should contain #/room/<name>).';
      inviteInput.setAttribute('aria-invalid', 'true');
      return;
    }
    go(inv.room, inv.token);
  });

  const recent = recentRooms();
  const names = [...new Set([...suggestedRooms, ...recent.map((r) => r.room)])];
  const list = h('ul', { class: 'rooms', 'aria-label': 'Rooms' },
    ...names.map((room) => {
      const token = recent.find((r) => r.room === room)?.token ?? '';
      return h('li', {},
        h('a', { href: routeHash({ room, avatar: null, token }), class: 'room-link' },
          h('span', { class: 'room-name' }, room),
          h('span', { class: 'room-hint' }, recent.some((r) => r.room === room) ? 'joined before' : 'the demo room')));
    }));

  root.replaceChildren(
    h('main', { class: 'lobby', id: 'main' },
      h('header', { class: 'hero' },
        h('h1', {}, 'splatcast'),
        h('p', {}, 'Live 3D Gaussian head avatars, driven by phone motion capture.')),
      h('section', { class: 'card', 'aria-labelledby': 'rooms-title' },
        h('h2', { id: 'rooms-title' }, 'Rooms'),
        names.length ? list : h('p', {}, 'No rooms yet: join one by name.')),
      joinForm,
      inviteForm,
    ),
  );
}

// "Connect your phone": for one avatar, every mocap listener that feeds it (from the server's
// MocapStatus), the exact address and UDP port to type into the app, a QR code of them, the
// app-side settings that matter, and the live status of what arrives (senders, packets/s, last
// seen, parse errors, refused senders). Refreshed from MocapStatus, about once a second.
import QRCode from 'qrcode';
import { AvatarDriver_Driver, type MocapListener, type MocapStatus } from '../gen/splatcast/v1/server_pb';
import { h } from './dom';

export interface AppInfo {
  name: string;
  steps: string; // the settings in the app that matter
}

// The phone apps splatcast's listeners speak, and what to set in each.
export const APPS: Record<string, AppInfo> = {
  facecap: {
    name: 'Face Cap',
    steps: 'In Face Cap open Live Mode, choose OSC, type the address and port below, then tap Connect.',
  },
  livelink: {
    name: 'Live Link Face',
    steps: 'In Live Link Face open Settings → Live Link, add a target with the address and port below, ' +
      'and turn on "Stream Head Rotation" so the head turns too.',
  },
  ifacialmocap: {
    name: 'iFacialMocap',
    steps: 'In iFacialMocap set the destination (PC) IP address to the address below; the app sends to ' +
      'UDP port 49983 unless you changed it there.',
  },
  vmc: {
    name: 'VMC',
    steps: 'In the VMC sender (for example Waidayo or iFacialMocap\'s VMC output) turn on VMC protocol ' +
      'sending and type the address and port below.',
  },
};

export function appOf(protocol: string): AppInfo {
  return APPS[protocol] ?? { name: protocol, steps: 'Send to the address and port below.' };
}

// Listeners that feed `avatarId`: as their default avatar or through a per-sender binding.
export function listenersFor(status: MocapStatus | null, avatarId: string): MocapListener[] {
  if (!status) return [];
  return status.listeners.filter((l) => l.avatarId === avatarId || l.boundAvatarIds.includes(avatarId));
}

// What a QR code of a listener encodes: "host:port", the two things typed into the app.
export function qrText(host: string, port: number): string {
  return `${host}:${port}`;
}

export const DRIVER_LABELS: Record<number, string> = {
  [AvatarDriver_Driver.UNSPECIFIED]: 'unknown',
  [AvatarDriver_Driver.NONE]: 'nothing (holds its last pose)',
  [AvatarDriver_Driver.PHONE]: 'a phone (live)',
  [AvatarDriver_Driver.REPLAY]: 'a recording replayed on the server',
  [AvatarDriver_Driver.IDLE_ANIMATION]: 'its idle animation (no phone)',
  [AvatarDriver_Driver.MANUAL]: 'manual sliders',
};

function ago(ms: bigint): string {
  if (ms < 0n) return 'never';
  const s = Number(ms) / 1000;
  return s < 1 ? 'just now' : s < 120 ? `${s.toFixed(0)} s ago` : `${(s / 60).toFixed(0)} min ago`;
}

export class PhonePanel {
  readonly el: HTMLElement;
  private readonly list: HTMLElement;
  private readonly driverEl: HTMLElement;
  private layoutKey = '';
  private readonly statusEls = new Map<string, HTMLElement>();

  constructor(readonly avatarId: string) {
    this.driverEl = h('p', { class: 'status', id: 'mocap-driver' }, 'Waiting for the server\'s mocap status…');
    this.list = h('div', { class: 'phone-apps' });
    this.el = h('details', { class: 'panel-section phone-panel', id: 'phone-panel', open: true },
      h('summary', {}, h('h2', {}, 'Connect your phone')),
      h('p', { class: 'hint' }, 'Phone and server must be on the same network. Type the address and UDP ' +
        'port into the app (or scan the code to read them off this screen).'),
      this.driverEl,
      this.list);
  }

  update(status: MocapStatus | null): void {
    const mine = listenersFor(status, this.avatarId);
    const driver = status?.avatars.find((a) => a.avatarId === this.avatarId);
    this.driverEl.textContent = driver
      ? `Driven by ${DRIVER_LABELS[driver.driver] ?? 'unknown'}; last phone frame ${ago(driver.lastPhoneFrameMsAgo)}.`
      : 'Waiting for the server\'s mocap status…';
    this.driverEl.dataset.driver = driver ? AvatarDriver_Driver[driver.driver] : '';
    // The addresses, ports and QR codes only change with the configuration: rebuild them then,
    // and only refresh the status lines every second.
    const key = JSON.stringify(mine.map((l) => [l.name, l.protocol, l.port, l.hosts]));
    if (key !== this.layoutKey) {
      this.layoutKey = key;
      this.statusEls.clear();
      if (status && mine.length === 0) {
        this.list.replaceChildren(h('p', { class: 'status', id: 'phone-none' },
          'No mocap listener feeds this avatar (ingest.listeners in the server configuration).'));
      } else {
        this.list.replaceChildren(...mine.map((l) => this.appSection(l)));
      }
    }
    for (const l of mine) {
      const el = this.statusEls.get(l.name);
      if (el) el.replaceChildren(...this.statusLines(l));
    }
  }

  private appSection(l: MocapListener): HTMLElement {
    const app = appOf(l.protocol);
    const hosts = l.hosts.length ? l.hosts : ['(this machine\'s address)'];
    const codes = hosts.map((host) => {
      const canvas = h('canvas', { class: 'qr', 'data-qr': qrText(host, l.port), role: 'img',
        'aria-label': `QR code of ${qrText(host, l.port)}` }) as HTMLCanvasElement;
      if (l.hosts.length) {
        void QRCode.toCanvas(canvas, qrText(host, l.port), { margin: 2, scale: 4, errorCorrectionLevel: 'M' })
          .catch(() => canvas.remove());
      }
      return h('div', { class: 'phone-target' },
        h('p', {}, 'Address ', h('code', { class: 'phone-host' }, host), ' UDP port ',
          h('code', { class: 'phone-port' }, String(l.port))),
        ...(l.hosts.length ? [canvas] : []));
    });
    const status = h('ul', { class: 'mocap-status', 'aria-label': `${app.name} status` });
    this.statusEls.set(l.name, status);
    status.replaceChildren(...this.statusLines(l));
    return h('section', { class: 'phone-app', 'data-listener': l.name, 'data-protocol': l.protocol },
      h('h3', {}, app.name),
      h('p', { class: 'hint' }, app.steps),
      ...codes,
      status);
  }

  private statusLines(l: MocapListener): HTMLElement[] {
    const out: HTMLElement[] = [];
    const rate = `${l.packetsPerS.toFixed(0)} packets/s`;
    out.push(h('li', { class: 'listener-line' }, `Listener ${l.name}: ${rate}, ${l.datagrams} packets, ` +
      `${l.parseErrors} parse errors${l.openToAnyone ? '' : ', only allowed senders'}`));
    for (const s of l.senders) {
      const live = s.lastSeenMsAgo >= 0n && s.lastSeenMsAgo < 2000n;
      out.push(h('li', { class: `sender${live ? ' live' : ''}`, 'data-address': s.address },
        `${s.address}: ${s.packetsPerS.toFixed(0)} packets/s, ${s.frames} frames, last seen ${ago(s.lastSeenMsAgo)}` +
        (s.avatarId !== this.avatarId ? ` (drives ${s.avatarId})` : '')));
    }
    if (l.unknownSenders > 0n) {
      out.push(h('li', { class: 'refused', 'data-address': l.lastRefusedSender },
        `Refused: ${l.unknownSenders} packets from senders this listener does not accept, the latest ` +
        `${l.lastRefusedSender || 'unknown'} ${ago(l.lastRefusedMsAgo)} (allowed_senders, or another avatar's binding).`));
    }
    if (l.senders.length === 0 && l.unknownSenders === 0n) {
      out.push(h('li', { class: 'no-sender' }, 'Nothing received yet.'));
    }
    if (l.lastError) out.push(h('li', { class: 'parse-error' }, `Latest parse error: ${l.lastError}`));
    return out;
  }
}

// What every browser test needs: a splatcastd --demo on a free loopback port that the test
// starts and stops itself, and Debian's Chromium, headless, with a fresh profile, driven by
// playwright-core.
import { spawn, type ChildProcess } from 'node:child_process';
import { copyFileSync, createWriteStream, mkdirSync, mkdtempSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import { createSocket } from 'node:dgram';
import { createServer } from 'node:net';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium, type BrowserContext, type Page } from 'playwright-core';

const here = dirname(fileURLToPath(import.meta.url));
export const WEB_ROOT = resolve(here, '..');
export const REPO_ROOT = resolve(WEB_ROOT, '..');
export const OUT_DIR = resolve(WEB_ROOT, 'e2e', 'out');
export const DIST = resolve(WEB_ROOT, 'dist');
mkdirSync(OUT_DIR, { recursive: true });

export const CHROMIUM_FLAGS = [
  '--no-sandbox',
  '--disable-gpu',
  '--disable-background-networking',
  '--disable-component-update',
  '--disable-sync',
  '--no-first-run',
  '--disable-quic',
];

export function freePort(): Promise<number> {
  return new Promise((res, rej) => {
    const s = createServer();
    s.unref();
    s.on('error', rej);
    s.listen(0, '127.0.0.1', () => {
      const a = s.address();
      const port = typeof a === 'object' && a ? a.port : 0;
      s.close(() => res(port));
    });
  });
}

export function freeUdpPort(): Promise<number> {
  return new Promise((res, rej) => {
    const s = createSocket('udp4');
    s.on('error', rej);
    s.bind(0, '127.0.0.1', () => {
      const port = s.address().port;
      s.close(() => res(port));
    });
  });
}

export const sleep = (ms: number) => new Promise((r) => setTimeout(r, ms));

export async function waitFor<T>(what: string, fn: () => Promise<T | undefined | false> | T | undefined | false,
  timeoutMs = 20_000, everyMs = 100): Promise<T> {
  const end = Date.now() + timeoutMs;
  let last: unknown;
  for (;;) {
    try {
      const v = await fn();
      if (v) return v as T;
    } catch (e) {
      last = e;
    }
    if (Date.now() > end) throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}${last ? `: ${last}` : ''}`);
    await sleep(everyMs);
  }
}

export interface ServerOptions {
  port?: number;
  extraArgs?: string[];
  name?: string;
  config?: string; // YAML (docs/configuration.md), combined with --demo
}

export class Daemon {
  proc: ChildProcess | null = null;
  port = 0;
  readonly args: string[];
  private readonly logPath: string;

  constructor(private readonly opts: ServerOptions = {}) {
    this.args = opts.extraArgs ?? [];
    this.logPath = join(OUT_DIR, `${opts.name ?? 'splatcastd'}.log`);
  }

  get url(): string {
    return `http://127.0.0.1:${this.port}`;
  }

  async start(): Promise<void> {
    if (!this.port) this.port = this.opts.port ?? (await freePort());
    const bin = process.env.SPLATCASTD!;
    const args = ['--demo', '--bind', '127.0.0.1', '--port', String(this.port), '--static-dir', DIST,
      '--set', `recording.dir=${join(OUT_DIR, 'recordings')}`, ...this.args];
    if (this.opts.config) {
      const path = join(OUT_DIR, `${this.opts.name ?? 'splatcastd'}.yaml`);
      writeFileSync(path, this.opts.config);
      args.push('--config', path);
    }
    const log = createWriteStream(this.logPath, { flags: 'a' });
    log.write(`\n$ ${bin} ${args.join(' ')}\n`);
    const proc = spawn(bin, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    proc.stdout!.pipe(log, { end: false });
    proc.stderr!.pipe(log, { end: false });
    this.proc = proc;
    // Fail at once, with the log's last lines, when the daemon exits before it is ready.
    const exited = new Promise<never>((_, reject) => {
      proc.once('error', (e) => reject(new Error(`cannot start ${bin}: ${e.message}`)));
      proc.once('exit', (code, sig) => {
        const tail = readFileSync(this.logPath, 'utf8').trim().split('\n').slice(-3).join('\n');
        reject(new Error(`splatcastd exited with ${code ?? sig} before it was ready (log: ${this.logPath}):\n${tail}`));
      });
    });
    exited.catch(() => {});
    await Promise.race([exited, waitFor(`splatcastd on port ${this.port} to be ready (log: ${this.logPath})`, async () => {
      if (proc.exitCode !== null || proc.signalCode !== null) return true; // `exited` has the error
      const r = await fetch(`${this.url}/readyz`).catch(() => null);
      return r?.ok ?? false;
    }, 120_000, 200)]); // the first --demo start generates the demo avatar
    if (proc.exitCode !== null || proc.signalCode !== null || proc.pid === undefined) await exited;
  }

  // SIGKILL: the server gets no chance to say goodbye, as in a crash.
  async kill(): Promise<void> {
    const p = this.proc;
    if (!p || p.exitCode !== null) return;
    const done = new Promise((r) => p.once('exit', r));
    p.kill('SIGKILL');
    await done;
    this.proc = null;
  }

  async stop(): Promise<void> {
    const p = this.proc;
    if (!p || p.exitCode !== null) return;
    const done = new Promise((r) => p.once('exit', r));
    p.kill('SIGTERM');
    const t = setTimeout(() => p.kill('SIGKILL'), 5000);
    await done;
    clearTimeout(t);
    this.proc = null;
  }
}

export interface Browser {
  context: BrowserContext;
  page: Page;
  close(): Promise<void>;
}

export async function launchBrowser(viewport = { width: 1280, height: 900 }): Promise<Browser> {
  const profile = mkdtempSync(join(tmpdir(), 'splatcast-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_FLAGS,
    viewport,
    timeout: 60_000,
  });
  const page = context.pages()[0] ?? (await context.newPage());
  page.on('console', (m) => {
    if (m.type() === 'error' || m.type() === 'warning') console.log(`[page ${m.type()}] ${m.text()}`);
  });
  page.on('pageerror', (e) => console.log(`[page error] ${e.message}`));
  return {
    context,
    page,
    close: async () => {
      await context.close().catch(() => {});
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

// ---- reading the page -------------------------------------------------------------------

export interface PageStream {
  streamId: number;
  avatarId: string;
  report: null | {
    snapshot: { fps: number; latencyP50: number; latencyP99: number; decoder: string; dropped: number };
    counters: {
      output: number; decoded: number; dropped: number; errors: number; keyframeRequests: number;
      droppedAwaitingKeyframe: number; droppedGap: number; droppedQueueFull: number; droppedLate: number;
    };
  };
}

export interface PageState {
  connection: string;
  joined: boolean;
  reconnects: number;
  avatars: string[];
  // driver: what MocapStatus says drives it ('PHONE', 'IDLE_ANIMATION', 'REPLAY', 'MANUAL', 'NONE'; '' before one)
  avatarInfo: Array<{ id: string; name: string; live: boolean; manual: boolean; recording: boolean; driver: string }>;
  streams: PageStream[];
  clockReady: boolean;
  lastError: string;
  serverStats: { framesSent: number; framesDropped: number; queueBytes: number; rttUs: number; serverFps: number } | null;
}

export function pageState(page: Page): Promise<PageState> {
  return page.evaluate(() => window.splatcast.state()) as Promise<PageState>;
}

export function framesShown(s: PageState, avatarId?: string): number {
  return s.streams.filter((x) => !avatarId || x.avatarId === avatarId)
    .reduce((n, x) => n + (x.report?.counters.output ?? 0), 0);
}

export interface Rect { x0: number; y0: number; x1: number; y1: number } // fractions of the frame

export interface Pixels { width: number; height: number; data: number[] } // grey levels, row-major

// The avatar's canvas as grey levels, downsampled by `step` (the page does the work).
export async function grabGrey(page: Page, avatarId: string, step = 2): Promise<Pixels> {
  const out = await page.evaluate(async ([id, st]) => {
    const img = await window.splatcast.pixels(id as string);
    if (!img) return null;
    const s = st as number;
    const w = Math.floor(img.width / s);
    const hgt = Math.floor(img.height / s);
    const data: number[] = new Array(w * hgt);
    for (let y = 0; y < hgt; y++) {
      for (let x = 0; x < w; x++) {
        const i = (y * s * img.width + x * s) * 4;
        data[y * w + x] = 0.299 * img.data[i] + 0.587 * img.data[i + 1] + 0.114 * img.data[i + 2];
      }
    }
    return { width: w, height: hgt, data };
  }, [avatarId, step] as const);
  if (!out) throw new Error(`no canvas for avatar ${avatarId}`);
  return out;
}

export function regionOf(p: Pixels, r: Rect): number[] {
  const out: number[] = [];
  const [x0, x1] = [Math.floor(r.x0 * p.width), Math.ceil(r.x1 * p.width)];
  const [y0, y1] = [Math.floor(r.y0 * p.height), Math.ceil(r.y1 * p.height)];
  for (let y = y0; y < y1; y++) for (let x = x0; x < x1; x++) out.push(p.data[y * p.width + x]);
  return out;
}

export function meanAbsDiff(a: Pixels, b: Pixels, r: Rect = { x0: 0, y0: 0, x1: 1, y1: 1 }): number {
  const ra = regionOf(a, r);
  const rb = regionOf(b, r);
  let s = 0;
  for (let i = 0; i < ra.length; i++) s += Math.abs(ra[i] - rb[i]);
  return s / Math.max(1, ra.length);
}

export function stddev(p: Pixels, r: Rect = { x0: 0, y0: 0, x1: 1, y1: 1 }): number {
  const v = regionOf(p, r);
  const m = v.reduce((a, b) => a + b, 0) / Math.max(1, v.length);
  return Math.sqrt(v.reduce((a, b) => a + (b - m) * (b - m), 0) / Math.max(1, v.length));
}

export function percentile(values: number[], p: number): number {
  const s = [...values].sort((a, b) => a - b);
  if (!s.length) return NaN;
  return s[Math.min(s.length - 1, Math.max(0, Math.ceil((p / 100) * s.length) - 1))];
}

// A YAML configuration with the demo room plus an optional meeting room of `meeting` demo
// heads, and one Face Cap listener on `faceCapPort` (loopback) driving avatar "demo".
export function demoConfig(opts: { faceCapPort?: number; meeting?: number; fps?: number; privateToken?: string;
  background?: string }): string {
  const lines = ['server:', '  bind: 127.0.0.1'];
  if (opts.fps) lines.push('render:', `  fps: ${opts.fps}`);
  if (opts.faceCapPort) {
    lines.push('ingest:', '  listeners:', '    - name: facecap', '      protocol: facecap',
      '      address: 127.0.0.1', `      port: ${opts.faceCapPort}`, '      avatar: demo');
  }
  lines.push('rooms:', '  - id: demo', '    avatars:', '      - id: demo', '        name: Demo head',
    '        source: avatar', '        idle: builtin');
  if (opts.background) lines.push(`        background: "${opts.background}"`);
  if (opts.privateToken) {
    lines.push('  - id: private', `    token: ${opts.privateToken}`, '    avatars:', '      - id: secret',
      '        name: Secret head', '        source: avatar', '        idle: builtin');
  }
  const names = ['Ada', 'Ben', 'Cleo', 'Dev', 'Eve', 'Finn'];
  if (opts.meeting) {
    lines.push('  - id: meeting', '    avatars:');
    for (let i = 0; i < opts.meeting; i++) {
      lines.push(`      - id: ${names[i].toLowerCase()}`, `        name: ${names[i]}`, '        source: avatar',
        '        idle: builtin');
    }
  }
  return lines.join('\n') + '\n';
}

// splatcast's recording CSV (dataset::RecordingHeader): pose columns then the 52 names.
const RECORDING_POSE = ['timestamp_s', 'receive_time_us', 'sequence', 'head_pitch', 'head_yaw', 'head_roll',
  'head_tx', 'head_ty', 'head_tz', 'left_eye_pitch', 'left_eye_yaw', 'right_eye_pitch', 'right_eye_yaw'];

export function recordingCsv(names: readonly string[], seconds: number, fps: number,
  weights: (t: number) => Record<string, number>): string {
  const rows = [[...RECORDING_POSE, ...names].join(',')];
  const n = Math.round(seconds * fps);
  for (let i = 0; i < n; i++) {
    const t = i / fps;
    const w = weights(t);
    rows.push([t.toFixed(6), '0', String(i + 1), '', '', '', '', '', '', '', '', '', '',
      ...names.map((k) => (w[k] ?? 0).toFixed(4))].join(','));
  }
  return rows.join('\n') + '\n';
}

// A screenshot into e2e/out/, and with E2E_SCREENSHOTS=1 also into docs/images/ for the README.
export async function saveScreenshot(page: Page, name: string): Promise<void> {
  const path = join(OUT_DIR, name);
  await page.screenshot({ path });
  if (process.env.E2E_SCREENSHOTS === '1') {
    const dir = join(REPO_ROOT, 'docs', 'images');
    mkdirSync(dir, { recursive: true });
    copyFileSync(path, join(dir, name));
  }
}

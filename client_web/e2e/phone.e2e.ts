// "Connect your phone" and the live mocap status against a real splatcastd, plus the page fixes
// of issue 17 (zoom, skip link, invite box, unknown room, browser replay without timestamps,
// round trip, phone width, accessibility, the shutdown message). `splatcast replay` is the phone.
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import jsQR from 'jsqr';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { BLENDSHAPE_NAMES } from '../src/arkit/blendshapes';
import {
  Daemon, OUT_DIR, demoConfig, framesShown, freeUdpPort, launchBrowser, pageState, recordingCsv, saveScreenshot, sleep,
  waitFor,
  type Browser,
} from './harness';

const cli = process.env.SPLATCAST_CLI ?? '';
let server: Daemon;
let browser: Browser;
let port = 0;
const phones: ChildProcess[] = [];

function phone(file: string): ChildProcess {
  const p = spawn(cli, ['replay', file, '--to', `127.0.0.1:${port}`, '--as', 'facecap', '--loop'],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  phones.push(p);
  return p;
}

async function stop(p: ChildProcess): Promise<void> {
  if (p.exitCode !== null || p.signalCode !== null) return;
  const done = new Promise((r) => p.once('exit', r));
  p.kill('SIGINT');
  await done;
}

beforeAll(async () => {
  port = await freeUdpPort();
  server = new Daemon({ name: 'phone', config: demoConfig({ faceCapPort: port, meeting: 4 }) });
  await server.start();
  browser = await launchBrowser();
});

afterAll(async () => {
  for (const p of phones) await stop(p);
  await browser?.close();
  await server?.stop();
});

const driverOf = async (avatar: string) => (await pageState(browser.page)).avatarInfo.find((a) => a.id === avatar);

describe('connect your phone', () => {
  it('shows the address and UDP port to type, and a QR code that decodes to them', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    const app = page.locator('#phone-panel .phone-app[data-protocol="facecap"]');
    await waitFor('the Face Cap entry', () => app.count());
    expect(await app.locator('h3').textContent()).toBe('Face Cap');
    expect(await app.locator('.phone-host').first().textContent()).toBe('127.0.0.1'); // the listener's bind address
    expect(await app.locator('.phone-port').first().textContent()).toBe(String(port));
    expect(await app.locator('.hint').textContent()).toMatch(/OSC/);
    const qr = await waitFor('the QR code drawn', () => page.evaluate(() => {
      const c = document.querySelector('#phone-panel canvas.qr') as HTMLCanvasElement | null;
      if (!c || c.width < 21) return undefined;
      const d = c.getContext('2d')!.getImageData(0, 0, c.width, c.height);
      return { w: d.width, h: d.height, data: Array.from(d.data) };
    }));
    const decoded = jsQR(Uint8ClampedArray.from(qr.data), qr.w, qr.h);
    expect(decoded?.data).toBe(`127.0.0.1:${port}`);
  });

  it.skipIf(!existsSync(cli))('goes live when a phone sends to the avatar\'s port and back to the idle animation after it stops', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('the first mocap status', async () => (await driverOf('demo'))?.driver, 10_000);
    expect((await driverOf('demo'))?.driver).toBe('IDLE_ANIMATION');
    expect(await page.locator('figure.tile[data-avatar="demo"] .badge').first().textContent()).toBe('idle animation');
    const csv = join(OUT_DIR, 'phone-open.csv');
    writeFileSync(csv, recordingCsv(BLENDSHAPE_NAMES, 2, 60, () => ({ jawOpen: 1 })));
    const p = phone(csv);
    await waitFor('live', async () => (await driverOf('demo'))?.driver === 'PHONE', 15_000);
    await waitFor('the live badge', () => page.locator('figure.tile[data-avatar="demo"] .badge.live').count(), 5000);
    const sender = page.locator('#phone-panel .sender[data-address="127.0.0.1"]');
    await waitFor('the phone listed with its packet rate', async () =>
      /[1-9]\d* packets\/s/.test((await sender.textContent().catch(() => '')) ?? ''), 5000);
    expect(await page.locator('#mocap-driver').getAttribute('data-driver')).toBe('PHONE');
    await saveScreenshot(page, 'phone-panel.png');
    await page.setViewportSize({ width: 390, height: 844 });
    await sleep(1200);
    await saveScreenshot(page, 'phone-panel-390.png');
    await page.setViewportSize({ width: 1280, height: 900 });
    await stop(p);
    const t0 = Date.now();
    await waitFor('idle again', async () => (await driverOf('demo'))?.driver === 'IDLE_ANIMATION', 8000);
    const took = Date.now() - t0;
    console.log(`phone stopped -> idle animation shown after ${took} ms`);
    expect(took).toBeGreaterThan(1000); // live means "a frame within the last 2 s"
    expect(await page.locator('figure.tile[data-avatar="demo"] .badge.live').count()).toBe(0);
  });
});

describe('issue 17 fixes', () => {
  it('"Zoom out" moves away from the server\'s default view', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    const readout = page.locator('#camera-readout');
    await waitFor('the server camera', async () => /distance 1\.00 m/.test((await readout.textContent()) ?? ''));
    await page.getByRole('button', { name: 'Zoom out' }).click();
    const d = Number(/distance ([\d.]+) m/.exec((await readout.textContent()) ?? '')?.[1]);
    expect(d).toBeGreaterThan(1.0);
  });

  it('"Skip to content" moves the focus and stays in the room', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await page.reload(); // sequential focus starts at the top of a fresh page
    await waitFor('the room', () => page.locator('#main.room').count());
    await page.keyboard.press('Tab');
    expect(await page.evaluate(() => document.activeElement?.className)).toBe('skip-link');
    await page.keyboard.press('Enter');
    await sleep(300);
    expect(await page.evaluate(() => location.hash)).toBe('#/room/demo/demo');
    expect(await page.locator('#main.room').count()).toBe(1);
    expect(await page.evaluate(() => document.activeElement?.id)).toBe('main');
  });

  it('the invite box takes a bare room name and a #/room/ hash', async () => {
    const { page } = browser;
    for (const text of ['demo', '#/room/demo']) {
      await page.goto(`${server.url}/#/`);
      await page.locator('#invite').fill(text);
      await page.locator('#invite').press('Enter');
      await waitFor(`the room from "${text}"`, async () => (await page.evaluate(() => location.hash)) === '#/room/demo', 5000);
    }
  });

  it('an unknown room is not shown as connected', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/no-such-room`);
    const pill = page.locator('.conn');
    await waitFor('the refusal', async () => (await pill.getAttribute('data-state')) === 'refused', 10_000);
    expect(await pill.textContent()).not.toBe('connected');
  });

  it('replays a browser recording whose timestamps are all 0 at its frame rate', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('the panel', () => page.locator('#replay-file').count());
    const rows = Array.from({ length: 120 }, () => ['0', ...BLENDSHAPE_NAMES.map((n) => (n === 'jawOpen' ? '1' : '0'))].join(','));
    const csv = join(OUT_DIR, 'facecap-zero-times.csv');
    writeFileSync(csv, ['timestamp_s,' + BLENDSHAPE_NAMES.join(','), ...rows].join('\n') + '\n');
    await page.locator('#replay-file').setInputFiles(csv);
    await waitFor('loaded', async () => /120 frames/.test((await page.locator('#replay-status').textContent()) ?? ''));
    await page.locator('#replay-button').click();
    await sleep(800);
    const status = (await page.locator('#replay-status').textContent()) ?? '';
    expect(status).toMatch(/Replaying frame (\d+) of 120/);
    expect(Number(/frame (\d+)/.exec(status)?.[1])).toBeGreaterThan(20);
    await page.locator('#replay-button').click();
  });

  it('Stats.rtt_us is measured', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo`);
    const st = await waitFor('a Stats message with a round trip', async () => {
      const s = await pageState(page);
      return s.serverStats && s.serverStats.rttUs > 0 ? s.serverStats : undefined;
    }, 10_000);
    expect(st.rttUs).toBeLessThan(5_000_000);
  });

  it('accessibility: quiet value readouts, the picture named without its badge, its focus ring inside', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await page.reload(); // sequential focus starts at the top of a fresh page
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 2, 30_000);
    expect(await page.locator('output').count()).toBe(52);
    expect(await page.evaluate(() => document.querySelectorAll('output:not([aria-live="off"])').length)).toBe(0);
    const canvas = page.locator('figure.tile[data-avatar="demo"] canvas.video');
    expect(await canvas.getAttribute('aria-label')).toBe('Video of Demo head');
    for (let i = 0; i < 40; i++) {
      await page.keyboard.press('Tab');
      if (await page.evaluate(() => document.activeElement?.tagName === 'CANVAS')) break;
    }
    const ring = await page.evaluate(() => {
      const s = getComputedStyle(document.activeElement as Element);
      return { tag: document.activeElement?.tagName, style: s.outlineStyle, offset: parseFloat(s.outlineOffset) };
    });
    expect(ring.tag).toBe('CANVAS');
    expect(ring.style).toBe('solid');
    expect(ring.offset).toBeLessThan(0); // drawn inside the tile, which clips its corners
  });

  it('phone width (390x844): one-row top bar, two avatars a row, the picture stays in view', async () => {
    const { page } = browser;
    await page.setViewportSize({ width: 390, height: 844 });
    try {
      await page.goto(`${server.url}/#/room/meeting`);
      await waitFor('four tiles', async () => (await page.locator('figure.tile').count()) === 4);
      const bar = await page.locator('.topbar').boundingBox();
      expect(bar!.height).toBeLessThan(60);
      for (const sel of ['.room-title', '.conn', '#stats-toggle', '#invite-button', '#leave-link']) {
        const b = (await page.locator(sel).boundingBox())!;
        expect(b.x, `${sel} in view`).toBeGreaterThanOrEqual(0);
        expect(b.x + b.width, `${sel} in view`).toBeLessThanOrEqual(390);
        expect(b.width, `${sel} not squeezed away`).toBeGreaterThan(20);
      }
      const xs = new Set<number>();
      for (const t of await page.locator('figure.tile').all()) xs.add(Math.round((await t.boundingBox())!.x));
      expect(xs.size).toBe(2);
      const scrollWidth = await page.evaluate(() => document.documentElement.scrollWidth);
      expect(scrollWidth).toBeLessThanOrEqual(390);

      await page.goto(`${server.url}/#/room/demo/demo`);
      await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 2, 30_000);
      await page.locator('#bs-jawOpen').scrollIntoViewIfNeeded();
      await page.mouse.wheel(0, 600);
      await sleep(300);
      const pic = await page.locator('figure.tile[data-avatar="demo"] canvas.video').boundingBox();
      expect(pic!.y).toBeGreaterThanOrEqual(0);
      expect(pic!.y + pic!.height).toBeLessThanOrEqual(844);
      expect(pic!.height).toBeGreaterThan(150);
    } finally {
      await page.setViewportSize({ width: 1280, height: 900 });
    }
  });

  it('the stats overlay is off by default (it covered the mouth) and the toggle brings it back', async () => {
    const { page } = browser;
    await page.evaluate(() => localStorage.removeItem('splatcast.stats'));
    await page.goto(`${server.url}/#/room/demo`);
    await page.reload();
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 2, 30_000);
    const overlay = page.locator('figure.tile[data-avatar="demo"] .stats-overlay');
    expect(await overlay.isVisible()).toBe(false);
    expect(await page.locator('#stats-toggle').getAttribute('aria-pressed')).toBe('false');
    await page.locator('#stats-toggle').click();
    expect(await overlay.isVisible()).toBe(true);
    await page.locator('#stats-toggle').click();
  });

  it('fullscreen shows the picture alone', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await page.locator('#fullscreen-button').click();
    await waitFor('fullscreen', () => page.evaluate(() => document.fullscreenElement?.classList.contains('frame')), 5000);
    await page.evaluate(() => document.exitFullscreen());
  });

  it('picture-in-picture shows the avatar in a floating window', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 2, 30_000);
    await page.locator('#pip-button').click();
    const w = await waitFor('the floating window', () => page.evaluate(() =>
      (document.pictureInPictureElement as HTMLVideoElement | null)?.videoWidth), 5000);
    expect(w).toBeGreaterThan(100);
    await page.locator('#pip-button').click();
    await waitFor('closed', () => page.evaluate(() => document.pictureInPictureElement === null &&
      document.querySelector('video.pip-source') === null), 5000);
  });

  // Last: it stops the server.
  it('on shutdown the page says it reconnects by itself', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo`);
    await waitFor('joined', async () => (await pageState(page)).joined);
    await server.stop();
    const err = page.locator('p.error');
    await waitFor('the shutdown message', async () => /reconnects by itself/.test((await err.textContent()) ?? ''), 10_000);
    expect(await err.textContent()).not.toMatch(/reconnect to continue/);
  });
});

// The page against a real splatcastd --demo: decoded frames that change over time, the jawOpen
// slider opening the mouth, and reconnecting by itself after the server is killed and restarted.
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import {
  Daemon, demoConfig, framesShown, freeUdpPort, grabGrey, launchBrowser, meanAbsDiff, pageState, sleep, stddev, waitFor,
  type Browser,
} from './harness';
import { MOUTH, UPPER_FACE } from './regions';

let server: Daemon;
let browser: Browser;

beforeAll(async () => {
  // A listener on a free UDP port instead of the demo's fixed ones, so nothing else collides.
  server = new Daemon({ name: 'viewer', config: demoConfig({ faceCapPort: await freeUdpPort(), privateToken: 'open-sesame-room' }) });
  await server.start();
  browser = await launchBrowser();
});

afterAll(async () => {
  await browser?.close();
  await server?.stop();
});

describe('viewer against splatcastd --demo', () => {
  it('the grid shows decoded frames that change over time', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo`);
    const h264 = await page.evaluate(() => window.splatcast.h264);
    console.log(`Chromium ${browser.context.browser()?.version() ?? ''}: WebCodecs H.264 ${h264 ? 'supported' : 'unsupported, JPEG fallback'}`);
    await waitFor('the demo avatar tile', () => page.locator('figure.tile[data-avatar="demo"]').count());
    const st = await waitFor('10 decoded frames', async () => {
      const s = await pageState(page);
      return framesShown(s, 'demo') >= 10 ? s : undefined;
    }, 30_000);
    const stream = st.streams.find((s) => s.avatarId === 'demo')!;
    expect(stream.report!.snapshot.decoder).toMatch(h264 ? /^H\.264 avc1\.[0-9A-Fa-f]{6}$/ : /^JPEG$/);
    const a = await grabGrey(page, 'demo');
    expect(a.width).toBeGreaterThan(50);
    // A picture, not a blank canvas: the head stands out from the background.
    expect(stddev(a)).toBeGreaterThan(8);
    // The idle animation moves the face: frames a second apart differ.
    const before = framesShown(await pageState(page), 'demo');
    await sleep(1500);
    const b = await grabGrey(page, 'demo');
    const after = framesShown(await pageState(page), 'demo');
    expect(after - before).toBeGreaterThan(10);
    expect(meanAbsDiff(a, b)).toBeGreaterThan(0.2);
    const name = await page.locator('figure.tile[data-avatar="demo"] .avatar-name').textContent();
    expect(name?.trim().length).toBeGreaterThan(0);
  });

  it('moving the jawOpen slider opens the mouth', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('frames in the focused view', async () => framesShown(await pageState(page), 'demo') >= 5, 30_000);
    const slider = page.getByLabel('jaw open', { exact: true });
    await slider.fill('0');
    // Manual mode freezes the idle animation on the slider values.
    await expect(await page.locator('#manual-switch').isChecked()).toBe(true);
    await sleep(1500);
    const closedA = await grabGrey(page, 'demo');
    await sleep(500);
    const closedB = await grabGrey(page, 'demo');
    await slider.fill('1');
    await sleep(1500);
    const open = await grabGrey(page, 'demo');
    const noise = meanAbsDiff(closedA, closedB, MOUTH);
    const mouth = meanAbsDiff(closedB, open, MOUTH);
    const upper = meanAbsDiff(closedB, open, UPPER_FACE);
    console.log(`jawOpen 0 -> 1: mouth region changed ${mouth.toFixed(2)} grey levels, upper face ${upper.toFixed(2)}, ` +
      `frame-to-frame noise ${noise.toFixed(2)}`);
    expect(mouth).toBeGreaterThan(2);
    expect(mouth).toBeGreaterThan(4 * noise + 0.5);
    expect(mouth).toBeGreaterThan(2 * upper);
    // Back to live mocap.
    await page.locator('#manual-switch').uncheck();
  });

  it('falls back to the JPEG stream (forced with ?codec=jpeg) and still shows a moving picture', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo?codec=jpeg`);
    const st = await waitFor('JPEG frames', async () => {
      const s = await pageState(page);
      return framesShown(s, 'demo') >= 10 ? s : undefined;
    }, 30_000);
    expect(st.streams.find((s) => s.avatarId === 'demo')?.report?.snapshot.decoder).toBe('JPEG');
    const a = await grabGrey(page, 'demo');
    expect(stddev(a)).toBeGreaterThan(8);
  });

  it('is usable by keyboard alone and at phone width', async () => {
    const { page } = browser;
    await page.setViewportSize({ width: 390, height: 844 });
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 3, 30_000);
    // Nothing wider than the phone.
    const widths = await page.evaluate(() => [document.documentElement.scrollWidth, window.innerWidth]);
    expect(widths[0]).toBeLessThanOrEqual(widths[1]);
    // Every control has an accessible name.
    const unnamed = await page.evaluate(() =>
      [...document.querySelectorAll('input, button, select, a[href]')].filter((el) => {
        const e = el as HTMLInputElement;
        const labelled = e.labels && e.labels.length > 0;
        return !labelled && !e.getAttribute('aria-label') && !(e.textContent ?? '').trim();
      }).map((el) => el.outerHTML.slice(0, 80)));
    expect(unnamed).toEqual([]);
    // Tab to the jawOpen slider and move it with the arrow keys.
    let reached = false;
    for (let i = 0; i < 150 && !reached; i++) {
      await page.keyboard.press('Tab');
      reached = await page.evaluate(() => document.activeElement?.id === 'bs-jawOpen');
    }
    expect(reached).toBe(true);
    for (let i = 0; i < 5; i++) await page.keyboard.press('ArrowRight');
    expect(Number(await page.locator('#bs-jawOpen').inputValue())).toBeCloseTo(0.05, 5);
    expect(await page.locator('#manual-switch').isChecked()).toBe(true);
    await page.locator('#manual-switch').uncheck();
    await page.setViewportSize({ width: 1280, height: 900 });
  });

  it('says so when the room does not exist, with a way back to the lobby', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/no-such-room`);
    const alert = page.getByRole('alert').filter({ hasText: 'UNKNOWN_ROOM' });
    await alert.waitFor({ timeout: 15_000 });
    expect(await alert.textContent()).toMatch(/no-such-room/);
    await alert.getByRole('link', { name: 'Back to the lobby' }).click();
    await page.locator('.lobby h1').waitFor();
  });

  it('refuses a wrong token and joins from the lobby form with the right one', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/private?token=wrong`);
    await page.getByRole('alert').filter({ hasText: 'PERMISSION_DENIED' }).waitFor({ timeout: 15_000 });
    expect(framesShown(await pageState(page))).toBe(0);
    await page.goto(`${server.url}/#/`);
    await page.getByLabel('Room', { exact: true }).fill('private');
    await page.getByLabel('Token (if the room has one)').fill('open-sesame-room');
    await page.getByLabel('Your name (shown to others)').fill('Tester');
    await page.getByRole('button', { name: 'Join' }).click();
    await waitFor('frames of the private room', async () => framesShown(await pageState(page), 'secret') >= 3, 30_000);
    expect(await page.locator('figure.tile .avatar-name').allTextContents()).toEqual(['Secret head']);
    expect(page.url()).toContain('token=open-sesame-room');
  });

  it('reconnects by itself after the server is killed and restarted', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo`);
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 5, 30_000);
    await page.evaluate(() => ((window as unknown as { marker: number }).marker = 42));
    await server.kill();
    await waitFor('the page to notice', async () => (await pageState(page)).connection !== 'open', 15_000);
    await sleep(1000);
    await server.start(); // same port
    const s = await waitFor('rejoined with new frames', async () => {
      const st = await pageState(page);
      return st.connection === 'open' && st.joined && framesShown(st, 'demo') >= 5 ? st : undefined;
    }, 30_000);
    expect(s.reconnects).toBeGreaterThan(0);
    // Same page, no reload.
    expect(await page.evaluate(() => (window as unknown as { marker: number }).marker)).toBe(42);
    expect(await page.locator('.conn').textContent()).toBe('connected');
  });
});

// The clean view for OBS (#/view/<room>/<avatar>): the avatar's picture alone, no UI, on the
// background colour the server renders for that avatar (rooms[].avatars[].background).
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { Daemon, demoConfig, framesShown, launchBrowser, pageState, saveScreenshot, waitFor, type Browser } from './harness';

let server: Daemon;
let browser: Browser;

beforeAll(async () => {
  server = new Daemon({ name: 'view', config: demoConfig({ background: '#00ff00' }) });
  await server.start();
  browser = await launchBrowser({ width: 800, height: 600 });
});

afterAll(async () => {
  await browser?.close();
  await server?.stop();
});

describe('clean view', () => {
  it('shows only the picture, filling the window, on the chroma-key green the server rendered', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    const link = page.locator('#clean-view-link');
    await waitFor('the clean view link', () => link.count());
    const href = (await link.getAttribute('href')) ?? '';
    expect(href).toMatch(/^#\/view\/demo\/demo/);

    await page.goto(`${server.url}/${href}`);
    await page.reload();
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 3, 30_000);
    for (const sel of ['.topbar', 'figcaption', '.badge', '.stats-overlay', '.focus-link', '.control-panel', '#phone-panel']) {
      const visible = await page.locator(sel).evaluateAll((els) => els.some((e) => (e as HTMLElement).offsetParent !== null));
      expect(visible, `${sel} is hidden`).toBe(false);
    }
    const box = await page.locator('canvas.video').boundingBox();
    expect(box!.height).toBeGreaterThan(590); // min(100vw, 100vh) of 800x600
    const corner = await page.evaluate(async () => {
      const img = await window.splatcast.pixels('demo');
      if (!img) return null;
      const i = (2 * img.width + 2) * 4;
      return [img.data[i], img.data[i + 1], img.data[i + 2]];
    });
    console.log(`clean view corner pixel: ${corner}`);
    await saveScreenshot(page, 'clean-view.png');
    expect(corner).not.toBeNull();
    const [r, g, b] = corner!;
    expect(g).toBeGreaterThan(200);
    expect(r).toBeLessThan(60);
    expect(b).toBeLessThan(60);
  });
});

// The client as normal files (index.html, assets/*.js and *.css, the decoder worker) served by
// splatcastd itself: the room shows video, again after reloads (Chromium then asks for the files
// again, on the keep-alive connections it already has), and in a second tab of the same browser.
// These are the cases that broke on libwebsockets 4.1's static mount: a blank page, and
// net::ERR_CONTENT_LENGTH_MISMATCH on a reused connection.
import { readdirSync } from 'node:fs';
import { join } from 'node:path';
import type { CDPSession, Page } from 'playwright-core';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import {
  DIST, Daemon, demoConfig, framesShown, freeUdpPort, grabGrey, launchBrowser, pageState, stddev, waitFor,
  type Browser,
} from './harness';

let server: Daemon;
let browser: Browser;

interface Loaded {
  url: string;
  status: number;
}

// Everything the page (and its worker) loads over HTTP with the status, every request that
// failed (a short body is net::ERR_CONTENT_LENGTH_MISMATCH), and from Chromium's own network
// log how many of the page's responses came over a connection that had served one before.
class NetworkLog {
  readonly loaded: Loaded[] = [];
  readonly failed: string[] = [];
  reused = 0;
  private constructor(private readonly cdp: CDPSession) {}

  static async attach(page: Page): Promise<NetworkLog> {
    const log = new NetworkLog(await page.context().newCDPSession(page));
    await log.cdp.send('Network.enable');
    log.cdp.on('Network.responseReceived', (e) => {
      if (e.response.url.startsWith('http') && e.response.connectionReused) log.reused++;
    });
    page.on('response', (r) => log.loaded.push({ url: r.url(), status: r.status() }));
    page.on('requestfailed', (r) => log.failed.push(`${r.url()}: ${r.failure()?.errorText ?? '?'}`));
    return log;
  }

  clear(): void {
    this.loaded.length = 0;
    this.failed.length = 0;
    this.reused = 0;
  }
}

// Waits for `n` decoded frames and checks the canvas shows a picture, not a blank.
async function seesVideo(page: Page, what: string, n = 10): Promise<void> {
  await waitFor(`${what}: ${n} decoded frames`, async () => framesShown(await pageState(page), 'demo') >= n, 40_000);
  const grey = await grabGrey(page, 'demo');
  expect(grey.width, what).toBeGreaterThan(50);
  expect(stddev(grey), `${what}: the canvas shows a head, not a flat colour`).toBeGreaterThan(8);
}

// The client's own files (index.html and everything under assets/) were all fetched whole.
function expectClientFiles(log: NetworkLog, what: string): void {
  expect(log.failed, `${what}: failed requests`).toEqual([]);
  const files = log.loaded.filter((l) => new URL(l.url).pathname === '/' || l.url.includes('/assets/'));
  const paths = files.map((l) => new URL(l.url).pathname);
  expect(paths, what).toContain('/');
  for (const asset of readdirSync(join(DIST, 'assets'))) expect(paths, what).toContain(`/assets/${asset}`);
  for (const f of files) expect(f.status, `${what}: ${f.url}`).toBe(200);
}

beforeAll(async () => {
  server = new Daemon({ name: 'reload', config: demoConfig({ faceCapPort: await freeUdpPort() }) });
  await server.start();
  browser = await launchBrowser();
});

afterAll(async () => {
  await browser?.close();
  await server?.stop();
});

describe('the client served as files by splatcastd', () => {
  it('dist holds index.html, the script, the styles and the worker as separate files', () => {
    const assets = readdirSync(join(DIST, 'assets'));
    expect(assets.some((f) => /^index-.*\.js$/.test(f)), assets.join(' ')).toBe(true);
    expect(assets.some((f) => f.endsWith('.css')), assets.join(' ')).toBe(true);
    expect(assets.some((f) => /^decoder\.worker-.*\.js$/.test(f)), assets.join(' ')).toBe(true);
  });

  it('shows video, and again after each of three reloads', async () => {
    const { page } = browser;
    const log = await NetworkLog.attach(page);
    await page.goto(`${server.url}/#/room/demo`);
    await seesVideo(page, 'first load');
    expectClientFiles(log, 'first load');
    let reusedConnections = 0;
    for (let i = 1; i <= 3; i++) {
      log.clear();
      await page.reload();
      await seesVideo(page, `reload ${i}`);
      expectClientFiles(log, `reload ${i}`);
      reusedConnections += log.reused;
    }
    // The point of the test: files came over connections that had already served a request.
    console.log(`reloads: ${reusedConnections} responses over reused connections`);
    expect(reusedConnections).toBeGreaterThan(0);
  });

  it('shows video in a second tab of the same browser, while the first goes on', async () => {
    const first = browser.page;
    await first.goto(`${server.url}/#/room/demo`);
    await seesVideo(first, 'first tab');
    const second = await browser.context.newPage();
    try {
      const log = await NetworkLog.attach(second);
      await second.goto(`${server.url}/#/room/demo`);
      await seesVideo(second, 'second tab');
      expectClientFiles(log, 'second tab');
      const before = framesShown(await pageState(first), 'demo');
      await waitFor('the first tab to keep decoding', async () =>
        framesShown(await pageState(first), 'demo') >= before + 10, 20_000);
    } finally {
      await second.close();
    }
  });
});

// A Face Cap stream replayed by `splatcast replay ... --as facecap` (real OSC over UDP, the
// phone simulator) drives the avatar the page shows.
import { spawn, type ChildProcess } from 'node:child_process';
import { existsSync, writeFileSync } from 'node:fs';
import { join } from 'node:path';
import { afterAll, beforeAll, describe, expect, it } from 'vitest';
import { BLENDSHAPE_NAMES } from '../src/arkit/blendshapes';
import {
  Daemon, OUT_DIR, demoConfig, framesShown, freeUdpPort, grabGrey, launchBrowser, meanAbsDiff, pageState,
  recordingCsv, sleep, waitFor, type Browser,
} from './harness';
import { MOUTH } from './regions';

const cli = process.env.SPLATCAST_CLI ?? '';
let server: Daemon;
let browser: Browser;
let port = 0;
const replays: ChildProcess[] = [];

function replay(file: string): ChildProcess {
  const p = spawn(cli, ['replay', file, '--to', `127.0.0.1:${port}`, '--as', 'facecap', '--loop'],
    { stdio: ['ignore', 'ignore', 'pipe'] });
  let err = '';
  p.stderr!.on('data', (d) => (err += d));
  p.on('exit', (code, sig) => {
    if (code !== 0 && sig === null) console.log(`splatcast replay exited ${code}: ${err}`);
  });
  replays.push(p);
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
  server = new Daemon({ name: 'replay', config: demoConfig({ faceCapPort: port }) });
  await server.start();
  browser = await launchBrowser();
});

afterAll(async () => {
  for (const p of replays) await stop(p);
  await browser?.close();
  await server?.stop();
});

describe.skipIf(!existsSync(cli))('Face Cap replay', () => {
  it('drives the avatar: mouth open, then closed, as the replayed stream says', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo`);
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 5, 30_000);
    const open = join(OUT_DIR, 'facecap-open.csv');
    const closed = join(OUT_DIR, 'facecap-closed.csv');
    writeFileSync(open, recordingCsv(BLENDSHAPE_NAMES, 2, 60, () => ({ jawOpen: 1, mouthClose: 0 })));
    writeFileSync(closed, recordingCsv(BLENDSHAPE_NAMES, 2, 60, () => ({ jawOpen: 0, mouthClose: 0 })));

    const a = replay(closed);
    // "live" is MocapStatus's DRIVER_PHONE (a phone frame within 2 s), not the idle animation.
    await waitFor('the avatar to go live', async () =>
      (await pageState(page)).avatarInfo.find((x) => x.id === 'demo')?.driver === 'PHONE', 15_000);
    await waitFor('the live badge', () => page.locator('figure.tile[data-avatar="demo"] .badge.live').count(), 5000);
    expect(await page.locator('figure.tile[data-avatar="demo"] .badge.live').count()).toBe(1);
    await sleep(1500);
    const shut1 = await grabGrey(page, 'demo');
    await sleep(500);
    const shut2 = await grabGrey(page, 'demo');
    await stop(a);

    const b = replay(open);
    await sleep(2000);
    const wide = await grabGrey(page, 'demo');
    await stop(b);

    const steady = meanAbsDiff(shut1, shut2, MOUTH);
    const change = meanAbsDiff(shut2, wide, MOUTH);
    console.log(`Face Cap replay: mouth region closed->open ${change.toFixed(2)} grey levels, ` +
      `closed->closed ${steady.toFixed(2)}`);
    expect(change).toBeGreaterThan(2);
    expect(change).toBeGreaterThan(4 * steady + 0.5);
  });

  it('records the replayed mocap from the control panel and replays it on the server', async () => {
    const { page } = browser;
    await page.goto(`${server.url}/#/room/demo/demo`);
    await waitFor('frames', async () => framesShown(await pageState(page), 'demo') >= 5, 30_000);
    const open = join(OUT_DIR, 'facecap-open.csv');
    const closed = join(OUT_DIR, 'facecap-closed.csv');

    // Record two seconds of an open mouth sent by the phone simulator.
    const phone = replay(open);
    await waitFor('live mocap', async () =>
      (await pageState(page)).avatarInfo.find((x) => x.id === 'demo')?.driver === 'PHONE', 15_000);
    await page.locator('#record-button').click();
    await waitFor('recording', async () => (await page.locator('#record-button').getAttribute('aria-pressed')) === 'true',
      10_000);
    await sleep(2000);
    await page.locator('#record-button').click();
    await waitFor('the recording to be saved', async () =>
      /frames saved as/.test((await page.locator('#record-status').textContent()) ?? ''), 10_000);
    await stop(phone);
    const file = await page.locator('#server-recording').inputValue();
    expect(file).toMatch(/\.csv$/);

    // Now a closed mouth from the phone, then the phone goes away and the server replays the
    // recording: the mouth opens again.
    const phone2 = replay(closed);
    await sleep(1500);
    const shut = await grabGrey(page, 'demo');
    await stop(phone2);
    await sleep(1500); // the phone is no longer live: a replay may drive the avatar
    await page.locator('#server-replay-loop').check();
    await page.locator('#server-replay-button').click();
    await sleep(2000);
    const replayed = await grabGrey(page, 'demo');
    await page.locator('#server-replay-stop').click();
    const change = meanAbsDiff(shut, replayed, MOUTH);
    console.log(`server replay of ${file}: mouth region changed ${change.toFixed(2)} grey levels`);
    expect(change).toBeGreaterThan(2);
  });
});


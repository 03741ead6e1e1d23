// Drives the bridge's live page in Debian's headless Chromium (tests/monitoring/page_test.cc):
//   node check_page.mjs URL STOP_FILE SCREENSHOT
// 1. the ground image is shown (1000 x 800), 2. the tracks table updates, the overlay is drawn
// where the scene put it and the latency plot has its line, then prints "ready to stop" and waits
// for STOP_FILE (the test has stopped fusion_node's reports), 3. prints when fusion_node shows as
// STALE ("stale seen at <epoch ms>"), 4. a topic without writer, tracker_node (it left) GONE and a
// malformed rt/asparagus/tracks sample are shown, 5. keeps a screenshot.
// Exit 0, or 1 naming what failed.
import { chromium } from 'playwright-core';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const [url, stopFile, screenshot] = process.argv.slice(2);
const flags = ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync'];
const profile = fs.mkdtempSync(path.join(os.tmpdir(), 'asparagus-page-'));

function fail(what) {
  console.log(`FAIL: ${what}`);
  process.exitCode = 1;
  throw new Error(what);
}

async function waitFor(page, what, fn, arg, timeout) {
  try {
    return await page.waitForFunction(fn, arg, { timeout, polling: 50 });
  } catch (e) {
    fail(`${what} (within ${timeout} ms)`);
  }
}

async function main(context) {
  const page = await context.newPage();
  page.on('pageerror', (e) => console.log(`page error: ${e.message}`));
  await page.goto(url);
  await waitFor(page, 'the ground image is shown', () => {
    const img = document.getElementById('ground-image');
    return img.complete && img.naturalWidth === 1000 && img.naturalHeight === 800;
  }, null, 10000);
  console.log(`image: ${await page.textContent('#image-info')}`);
  await waitFor(page, 'the tracks table holds tracks 100 and 101',
    () => document.querySelector('tr[data-track="100"]') && document.querySelector('tr[data-track="101"]'), null, 5000);
  const x0 = await page.textContent('tr[data-track="100"] td:nth-child(4)');
  await waitFor(page, 'the tracks table updates (track 100 moves)',
    (x) => document.querySelector('tr[data-track="100"] td:nth-child(4)').textContent !== x, x0, 3000);
  const x1 = await page.textContent('tr[data-track="100"] td:nth-child(4)');
  console.log(`track 100 x: ${x0} -> ${x1} mm`);
  await waitFor(page, 'a harvest decision of track 100 in the decisions table',
    () => { const r = document.querySelector('tr[data-target="100"]'); return r && r.textContent.includes('harvest'); },
    null, 5000);
  // The scene's truth in the ground image's pixels (rig.pbtxt: x -0.5..0.5 m, y -0.4..0.4 m, 1 mm/px):
  // the hypothesis at rig (0.10, 0.05) m -> (600, 450) cyan; the target at (0.15, -0.10) -> a cross
  // at (650, 300), harvest green, 10 px arms; tracks 100 and 101 at y -0.1 and 0 -> rings on rows 300, 400.
  await waitFor(page, 'the overlay draws the hypothesis, the target and both tracks where the scene put them', () => {
    const c = document.getElementById('overlay');
    if (c.width !== 1000 || c.height !== 800) return false;
    const g = c.getContext('2d');
    const near = (d, i, rgb) => d[i + 3] > 200 && rgb.every((x, k) => Math.abs(d[i + k] - x) < 40);
    const at = (u, v, rgb) => near(g.getImageData(u, v, 1, 1).data, 0, rgb);
    const rowHas = (v, rgb, skip) => {
      const d = g.getImageData(0, v, 1000, 1).data;
      for (let u = 0; u < 1000; ++u) if (!skip(u) && near(d, 4 * u, rgb)) return true;
      return false;
    };
    const cyan = [0, 229, 255], green = [60, 200, 60];
    return at(600, 450, cyan) && at(650, 300, green) && g.getImageData(650, 315, 1, 1).data[3] === 0 &&
      rowHas(300, green, (u) => Math.abs(u - 650) <= 11) && rowHas(400, green, () => false);
  }, null, 3000);
  await waitFor(page, 'the latency plot draws the trigger-to-hypotheses line over the last seconds', () => {
    const c = document.getElementById('latency');
    const d = c.getContext('2d').getImageData(c.width / 2, 0, c.width / 2, c.height).data;
    let cyan = 0;
    for (let i = 0; i < d.length; i += 4) cyan += d[i + 3] > 100 && d[i] < 90 && d[i + 1] > 150 && d[i + 2] > 200;
    return cyan >= 5 && /latest: \d+\.\d ms/.test(document.getElementById('latency-now').textContent);
  }, null, 3000);
  await waitFor(page, 'fusion_node shows as OK first',
    () => document.querySelector('tr[data-node="fusion_node"].state-OK'), null, 5000);
  console.log('ready to stop');
  while (!fs.existsSync(stopFile)) await new Promise((r) => setTimeout(r, 10));
  await waitFor(page, 'fusion_node shows as STALE',
    () => document.querySelector('tr[data-node="fusion_node"].state-STALE'), null, 5000);
  console.log(`stale seen at ${Date.now()}`);
  await waitFor(page, 'rt/asparagus/calibration (no node publishes it here) shows "no writer"',
    () => { const r = document.querySelector('tr[data-topic="rt/asparagus/calibration"]'); return r && r.textContent.includes('no writer'); },
    null, 2000);
  await waitFor(page, 'tracker_node (it left) shows as GONE',
    () => document.querySelector('tr[data-node="tracker_node"].state-GONE'), null, 3000);
  await waitFor(page, 'rt/asparagus/tracks says a sample is malformed',
    () => { const r = document.querySelector('tr[data-topic="rt/asparagus/tracks"]'); return r && r.textContent.includes('malformed'); },
    null, 3000);
  const cam = await page.getAttribute('tr[data-node="camera_node/cam0"]', 'class');
  if (cam !== 'state-OK') fail(`camera_node/cam0 is ${cam}, not state-OK`);
  await page.screenshot({ path: screenshot, fullPage: true });
  console.log(`screenshot ${screenshot}`);
}

const context = await chromium.launchPersistentContext(profile, {
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium', headless: true, args: flags,
});
try {
  await main(context);
} catch (e) {
  if (!process.exitCode) console.log(`FAIL: ${e.message}`);
  process.exitCode = 1;
} finally {
  await context.close();
  fs.rmSync(profile, { recursive: true, force: true });
}

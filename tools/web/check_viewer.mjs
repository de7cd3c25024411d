// Load a postgrasp viewer page in headless Chromium (Debian's, through playwright-core),
// drive it the way a user would and write what it saw as JSON, for tests/viewer.rs.
//
//   node tools/web/check_viewer.mjs PAGE.html OUT.json SHOT_DIR [--select N] [--poses N:K,...] [--frame F]
//
// OUT.json: console errors and page errors, the load time, summary() before and after
// clicking grasp N's row in the table, highlighted() at its first collision, the link
// poses the page draws for grasp N at the listed steps, and two screenshots (before,
// after) in SHOT_DIR. The caller decides what is right.
import { chromium } from 'playwright-core';
import { writeFileSync } from 'node:fs';
import { resolve } from 'node:path';
import { pathToFileURL } from 'node:url';

const args = process.argv.slice(2);
if (args.length < 3) {
  console.error('usage: check_viewer.mjs PAGE.html OUT.json SHOT_DIR [--select N] [--poses N:K,...] [--frame F]');
  process.exit(2);
}
const [page_path, out_path, shot_dir] = args;
const opt = (name) => {
  const i = args.indexOf(name);
  return i >= 0 ? args[i + 1] : undefined;
};
const selectN = opt('--select') ? Number(opt('--select')) : null;
const poses = (opt('--poses') || '').split(',').filter((s) => s).map((s) => s.split(':').map(Number));
const frame = opt('--frame') !== undefined ? Number(opt('--frame')) : null;

const browser = await chromium.launch({
  executablePath: process.env.POSTGRASP_CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: [
    '--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
    '--disable-background-networking', '--disable-component-update', '--disable-sync', '--disable-quic',
    '--no-first-run', '--allow-file-access-from-files',
  ],
});
const result = { console_errors: [], page_errors: [], requests: [] };
try {
  const context = await browser.newContext({ viewport: { width: 1400, height: 850 } });
  const page = await context.newPage();
  page.on('console', (m) => { if (m.type() === 'error') result.console_errors.push(m.text()); });
  page.on('pageerror', (e) => result.page_errors.push(String(e)));
  // the page must need nothing from the network (file:// only)
  page.on('request', (r) => { if (!r.url().startsWith('file:')) result.requests.push(r.url()); });
  const t0 = Date.now();
  await page.goto(pathToFileURL(resolve(page_path)).href, { waitUntil: 'load' });
  await page.waitForFunction(() => window.postgraspViewer && window.postgraspViewer.ready, null, { timeout: 60000 });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  result.load_ms = Date.now() - t0;
  result.webgl = await page.evaluate(() => {
    const c = document.createElement('canvas');
    const gl = c.getContext('webgl2') || c.getContext('webgl');
    return gl ? gl.getParameter(gl.VERSION) : null;
  });
  result.summary_before = await page.evaluate(() => window.postgraspViewer.summary());
  await page.screenshot({ path: `${shot_dir}/before.png` });
  const obstacleNames = await page.evaluate(() => window.postgraspViewer.obstacleNames());
  const obstacleWorlds = () => page.evaluate((names) => names.map((n) => window.postgraspViewer.obstacleWorld(n)), obstacleNames);
  result.obstacle_names = obstacleNames;
  result.obstacles_before = await obstacleWorlds();
  if (frame !== null) {
    result.frame_set = await page.evaluate((f) => window.postgraspViewer.setFrame(f), frame);
    result.summary_frame = await page.evaluate(() => window.postgraspViewer.summary());
    result.obstacles_frame = await obstacleWorlds();
    await page.screenshot({ path: `${shot_dir}/frame.png` });
  }
  if (selectN !== null) {
    // a user's click on the grasp's row (show more rows until it is there)
    const row = page.locator(`tr[data-grasp="${selectN}"]`);
    while ((await row.count()) === 0 && (await page.locator('#more').isVisible())) await page.click('#more');
    await row.scrollIntoViewIfNeeded();
    await row.click();
    await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
    result.summary_after = await page.evaluate(() => window.postgraspViewer.summary());
    await page.screenshot({ path: `${shot_dir}/after.png` });
    // the first collision button, when there is one
    if (await page.locator('#tocollision').isEnabled()) {
      await page.click('#tocollision');
      result.summary_collision = await page.evaluate(() => window.postgraspViewer.summary());
      result.highlighted = await page.evaluate(() => window.postgraspViewer.highlighted());
      await page.screenshot({ path: `${shot_dir}/collision.png` });
    }
  }
  result.poses = [];
  for (const [n, k] of poses) {
    result.poses.push({
      grasp: n, step: k,
      joints: await page.evaluate(([n, k]) => window.postgraspViewer.joints(n, k), [n, k]),
      links: await page.evaluate(([n, k]) => window.postgraspViewer.linkPoses(n, k), [n, k]),
    });
  }
} catch (e) {
  result.failure = String(e && e.stack ? e.stack : e);
} finally {
  await browser.close();
}
writeFileSync(out_path, JSON.stringify(result, null, 1));
if (result.failure) {
  console.error(result.failure);
  process.exit(1);
}

// The viewer in a real browser (Debian's chromium, headless, driven by puppeteer-core): the page loads an
// environment, shows as many boxes of each state as the change report has, and searching LABEL finds the
// object UID (in state moved when the report says it moved). Writes a screenshot.
// Usage: node viewer_test.mjs URL ENV REPORT_JSON LABEL UID SCREENSHOT_PNG   (exit 0: passed)
import { readFileSync } from 'node:fs';
import puppeteer from 'puppeteer-core';

const [url, env, reportPath, label, uid, screenshot] = process.argv.slice(2);
if (!screenshot) {
  console.error('usage: node viewer_test.mjs URL ENV REPORT_JSON LABEL UID SCREENSHOT_PNG');
  process.exit(2);
}
const report = JSON.parse(readFileSync(reportPath, 'utf8'));
const expected = {};
for (const object of report.objects) expected[object.state] = (expected[object.state] || 0) + 1;

const failures = [];
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  // As root in CI there is no user namespace sandbox; WebGL runs on SwiftShader without a GPU.
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--window-size=1280,800'],
});
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1280, height: 800 });
  const errors = [];
  page.on('pageerror', (error) => errors.push(error.message));
  page.on('console', (message) => { if (message.type() === 'error') errors.push(message.text()); });
  const start = Date.now();
  await page.goto(`${url}/?env=${encodeURIComponent(env)}`, { waitUntil: 'load' });
  await page.waitForSelector('body[data-ready="1"]', { timeout: 60000 });
  const loadMs = Date.now() - start;
  const status = await page.$eval('#status', (e) => e.textContent);
  if (status) failures.push(`the page says: ${status}`);
  const counts = await page.$$eval('#legend div', (rows) => Object.fromEntries(rows.map((r) => [r.dataset.state, Number(r.dataset.count)])));
  for (const s of new Set([...Object.keys(expected), ...Object.keys(counts)])) {
    if ((counts[s] || 0) !== (expected[s] || 0)) failures.push(`${s}: the page shows ${counts[s] || 0} boxes, the report has ${expected[s] || 0}`);
  }
  const tours = await page.$$eval('#tours div', (rows) => rows.map((r) => r.dataset.tour));
  if (!tours.includes(report.tour_b)) failures.push(`the timeline lists ${JSON.stringify(tours)}, not ${report.tour_b}`);

  await page.type('#label', label);
  await page.click('#search button');
  await page.waitForSelector('body[data-searched="1"]', { timeout: 30000 });
  const found = await page.$$eval('#results div', (rows) => rows.map((r) => ({ uid: r.dataset.uid, state: r.dataset.state, text: r.textContent })));
  const target = report.objects.find((o) => String(o.uid) === uid);
  const hit = found.find((r) => r.uid === uid);
  if (!target) failures.push(`the report has no object ${uid}`);
  else if (!hit) failures.push(`searching ${label} found ${JSON.stringify(found)}, not #${uid}`);
  else if (target.state === 'moved' && hit.state !== 'moved') failures.push(`#${uid} moved, the search says ${hit.state}`);

  await page.screenshot({ path: screenshot });
  if (errors.length) failures.push(`page errors: ${errors.join('; ')}`);
  const [renderMs, firstRenderAt] = await page.evaluate(() => [document.body.dataset.renderMs, document.body.dataset.firstRenderAt]);
  console.log(`viewer: ${report.objects.length} boxes (${JSON.stringify(counts)}), first picture ${firstRenderAt} ms ` +
              `after navigation (drawing ${renderMs} ms), ready in ${loadMs} ms; "${label}": ${found.length} found; ` +
              `screenshot ${screenshot}`);
} finally {
  await browser.close();
}
if (failures.length) {
  for (const f of failures) console.error(`FAIL: ${f}`);
  process.exit(1);
}

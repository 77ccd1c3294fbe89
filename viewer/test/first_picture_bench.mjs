// How long the viewer takes to its first picture: RUNS fresh pages of one headless chromium each load URL,
// and each prints the milliseconds from navigation to the first rendered frame of points and boxes, and
// the drawing alone. Usage: node first_picture_bench.mjs URL RUNS
import puppeteer from 'puppeteer-core';

const [url, runs = '5'] = process.argv.slice(2);
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
});
try {
  for (let run = 0; run < Number(runs); ++run) {
    const page = await browser.newPage();
    await page.setViewport({ width: 1280, height: 800 });
    await page.goto(url, { waitUntil: 'load' });
    await page.waitForSelector('body[data-ready="1"]', { timeout: 60000 });
    const [first, drawing, summary] = await page.evaluate(() => [
      document.body.dataset.firstRenderAt, document.body.dataset.renderMs, document.getElementById('summary').textContent]);
    console.log(`page ${run}: first picture ${first} ms after navigation (drawing ${drawing} ms): ${summary}`);
    await page.close();
  }
} finally {
  await browser.close();
}

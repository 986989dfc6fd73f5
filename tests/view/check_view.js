// Loads a harness index.html in Debian's Chromium (headless, through
// playwright-core; nothing is downloaded), with every request that is not a
// local file refused, waits until the page says it has drawn, measures how
// much of each canvas was painted, zooms the time plot by dragging across
// it, and takes a screenshot. Prints one JSON line.
//
//   node check_view.js PAGE.html SCREENSHOT.png
const { chromium } = require("playwright-core");

(async () => {
  const [page_file, shot] = process.argv.slice(2);
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
    args: ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync"],
  });
  const page = await browser.newPage({ viewport: { width: 1300, height: 1000 } });
  const errors = [];
  const outside = [];
  page.on("pageerror", (e) => errors.push(String(e)));
  page.on("console", (m) => { if (m.type() === "error") errors.push(m.text()); });
  await page.route("**/*", (r) => {
    const url = r.request().url();
    if (url.startsWith("file:") || url.startsWith("data:")) return r.continue();
    outside.push(url);
    return r.abort();
  });
  await page.goto("file://" + page_file);
  await page.waitForFunction(() => window.viewReady === true, null, { timeout: 30000 });
  const painted = await page.evaluate(() => Array.from(document.querySelectorAll("canvas")).map((c) => {
    const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
    let n = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i + 3] > 0 && (d[i] < 200 || d[i + 1] < 200 || d[i + 2] < 200)) n++;
    }
    return { id: c.id || c.className, width: c.width, height: c.height, painted: n };
  }));
  // Zoom: drag across the middle of the time plot; the x scale must narrow.
  const before = await page.evaluate(() => { const s = document.querySelector(".u-over").getBoundingClientRect(); return s; });
  const x0 = await page.evaluate(() => plot.scales.x.max - plot.scales.x.min);
  await page.mouse.move(before.x + before.width * 0.3, before.y + before.height * 0.5);
  await page.mouse.down();
  await page.mouse.move(before.x + before.width * 0.5, before.y + before.height * 0.5, { steps: 5 });
  await page.mouse.up();
  const x1 = await page.evaluate(() => plot.scales.x.max - plot.scales.x.min);
  const stats = await page.evaluate(() => window.viewStats);
  const paths = await page.evaluate(() => window.viewPaths);
  const tables = await page.evaluate(() => document.querySelectorAll("#report table").length);
  const boxes = await page.evaluate(() => document.querySelectorAll("#vars input").length);
  await page.screenshot({ path: shot, fullPage: false });
  await browser.close();
  console.log(JSON.stringify({ errors, outside, painted, stats, paths, tables, boxes, zoom: [x0, x1] }));
})().catch((e) => { console.log(JSON.stringify({ fatal: String(e) })); process.exit(1); });

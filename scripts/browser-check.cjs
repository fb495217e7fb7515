// Opens every replay page given on the command line in headless Chromium
// (through playwright-core) and fails, with a list of what went wrong, if
//  - the page logs a console error, throws, or tries to load anything;
//  - a canvas stays blank at a replay time;
//  - the drawn ball does not move between two replay times;
//  - any drawn object lies outside its canvas (window.__replay.objects());
//  - playing, the speed control or frame stepping do not move the time.
// Screenshots of each page go to --out for a person to look at.
//
// Usage: node scripts/browser-check.cjs --chromium /usr/bin/chromium --out DIR page.html…
// (scripts/browser-check.sh installs what it needs and runs it.)
'use strict';
const fs = require('fs');
const path = require('path');
const { chromium } = require('playwright-core');

function parse(argv) {
  const args = { chromium: '/usr/bin/chromium', out: 'target/browser-check/screenshots', pages: [] };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === '--chromium') args.chromium = argv[++i];
    else if (argv[i] === '--out') args.out = argv[++i];
    else args.pages.push(argv[i]);
  }
  return args;
}

// Flags for a closed network: without the background-networking ones
// Chromium keeps trying to reach its services.
const FLAGS = [
  '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
  '--disable-background-networking', '--disable-component-update', '--disable-sync',
];

// Per canvas, in the page: how many pixels differ from the white
// background, how many are the cup's blue and the ball's red (a canvas
// with only its captions is as good as blank), how many the rim-plane
// marker's green or orange (once the ball is in the cup, the marker and
// its labels can cover most of the cup's rim in the top view), and a
// fingerprint.
function canvasStats() {
  const near = (d, i, [r, g, b]) => Math.abs(d[i] - r) + Math.abs(d[i + 1] - g) + Math.abs(d[i + 2] - b) < 60;
  return [...document.querySelectorAll('canvas')].map((c) => {
    const g = c.getContext('2d');
    const d = g.getImageData(0, 0, c.width, c.height).data;
    let ink = 0, cup = 0, ball = 0, marker = 0, hash = 0;
    for (let i = 0; i < d.length; i += 4) {
      if (d[i] < 245 || d[i + 1] < 245 || d[i + 2] < 245) ink++;
      if (near(d, i, [31, 119, 180])) cup++;
      if (near(d, i, [214, 39, 40])) ball++;
      if (near(d, i, [26, 127, 55]) || near(d, i, [179, 89, 0])) marker++;
      hash = (hash * 31 + d[i] + 7 * d[i + 1] + 13 * d[i + 2]) | 0;
    }
    return { id: c.id, ink, cup, ball, marker, hash };
  });
}

async function checkPage(browser, file, out, problems) {
  const name = path.basename(path.dirname(file)) + '-' + path.basename(file, '.html');
  const fail = (what) => problems.push(`${file}: ${what}`);
  const context = await browser.newContext({ viewport: { width: 1100, height: 1000 } });
  const page = await context.newPage();
  page.on('console', (m) => { if (m.type() === 'error') fail(`console error: ${m.text()}`); });
  page.on('pageerror', (e) => fail(`uncaught exception: ${e.message}`));
  // A self-contained page loads nothing but itself.
  await page.route('**/*', (route) => {
    const url = route.request().url();
    if (url.startsWith('file://') && url.endsWith(path.basename(file))) return route.continue();
    fail(`tried to load ${url}`);
    return route.abort();
  });
  await page.goto('file://' + path.resolve(file), { waitUntil: 'load' });
  const ready = await page.waitForFunction(() => window.__replay !== undefined, null, { timeout: 10000 })
    .then(() => true, () => false);
  if (!ready) {
    fail('window.__replay never appeared (the replay script did not run)');
    await page.screenshot({ path: path.join(out, `${name}-broken.png`), fullPage: true });
    await context.close();
    return;
  }
  const info = await page.evaluate(() => ({
    frames: window.__replay.frames, dt: window.__replay.dt,
    canvases: window.__replay.canvases(), crossings: window.__replay.crossings(),
  }));
  if (info.canvases.length < 2) fail(`only ${info.canvases.length} canvas(es)`);
  const end = (info.frames - 1) * info.dt;
  const crossings = info.crossings.filter((t) => t !== null);
  const times = [...new Set([0, 0.3, 0.9, ...crossings, end].map((t) => Math.round(t * 1000) / 1000))]
    .filter((t) => t <= end + 1e-9);
  const at = {};
  for (const t of times) {
    const shot = await page.evaluate((t) => {
      window.__replay.setTime(t);
      return { time: window.__replay.time(), objects: window.__replay.objects() };
    }, t);
    const stats = await page.evaluate(canvasStats);
    at[t] = { shot, stats };
    for (const c of info.canvases) {
      const s = stats.find((x) => x.id === c.id);
      if (!s || s.ink < 500 || s.cup + s.ball + s.marker < 40) {
        fail(`canvas ${c.id} is blank at t = ${t.toFixed(2)} s (${s ? `${s.ink} pixels drawn, ${s.cup} of the cup's colour, ${s.ball} of the ball's, ${s.marker} of the marker's` : 'no canvas'})`);
      }
      const mine = shot.objects.filter((o) => o.canvas === c.id);
      if (!mine.some((o) => o.name === 'ball')) fail(`canvas ${c.id} draws no ball at t = ${t.toFixed(2)} s`);
      for (const o of mine) {
        const [x0, y0, x1, y1] = o.box;
        if (![x0, y0, x1, y1].every(Number.isFinite)) {
          fail(`canvas ${c.id}, t = ${t.toFixed(2)} s: ${o.name} has no finite position`);
        } else if (x0 < -0.5 || y0 < -0.5 || x1 > c.width + 0.5 || y1 > c.height + 0.5) {
          fail(`canvas ${c.id}, t = ${t.toFixed(2)} s: ${o.name} at [${o.box.map((v) => v.toFixed(1))}] lies outside the ${c.width}×${c.height} canvas`);
        }
      }
    }
  }
  // The ball moves between two replay times, in its drawn position and in the pixels.
  const ballAt = (t, id) => {
    const o = at[t].shot.objects.find((x) => x.canvas === id && x.name === 'ball');
    return o ? [(o.box[0] + o.box[2]) / 2, (o.box[1] + o.box[3]) / 2] : null;
  };
  for (const c of info.canvases) {
    const a = ballAt(0.3, c.id), b = ballAt(0.9, c.id);
    if (!a || !b || Math.hypot(a[0] - b[0], a[1] - b[1]) < 5) {
      fail(`canvas ${c.id}: the ball does not move between t = 0.30 s and 0.90 s (${JSON.stringify(a)} → ${JSON.stringify(b)})`);
    }
    const h0 = at[0.3].stats.find((x) => x.id === c.id), h1 = at[0.9].stats.find((x) => x.id === c.id);
    if (h0 && h1 && h0.hash === h1.hash) fail(`canvas ${c.id}: the same pixels at t = 0.30 s and 0.90 s`);
  }
  // The controls: a frame step is one frame; playing moves time, slower at ¼×.
  const stepped = await page.evaluate(() => {
    window.__replay.setTime(0.5);
    document.getElementById('forward').click();
    const after = window.__replay.time();
    document.getElementById('back').click();
    return [after, window.__replay.time()];
  });
  if (Math.abs(stepped[0] - 0.5 - info.dt) > 1e-9 || Math.abs(stepped[1] - 0.5) > 1e-9) {
    fail(`frame stepping from 0.50 s went to ${stepped[0]} and back to ${stepped[1]}`);
  }
  const advance = async (speed) => {
    await page.evaluate((s) => {
      document.querySelector(`input[name=speed][value="${s}"]`).click();
      window.__replay.setTime(0);
      window.__replay.play();
    }, speed);
    await page.waitForTimeout(600);
    return page.evaluate(() => { window.__replay.pause(); return window.__replay.time(); });
  };
  const full = await advance(1), quarter = await advance(0.25);
  if (!(full > 0.1)) fail(`playing at 1× for 0.6 s moved the replay only to ${full} s`);
  if (!(quarter > 0 && quarter < full)) fail(`¼× (${quarter} s) is not slower than 1× (${full} s)`);
  await page.evaluate(() => document.querySelector('input[name=speed][value="1"]').click());

  // For a person: the page at the start, just after the last crossing, at the end.
  fs.mkdirSync(out, { recursive: true });
  const moments = [['start', 0], ['after-the-catch', Math.min(end, Math.max(0, ...crossings) + 0.05)], ['end', end]];
  for (const [label, t] of moments) {
    await page.evaluate((t) => window.__replay.setTime(t), t);
    await page.screenshot({ path: path.join(out, `${name}-${label}.png`), fullPage: true });
  }
  // The clips alone, just after the last crossing (for the README).
  await page.evaluate((t) => window.__replay.setTime(t), moments[1][1]);
  const clips = await page.$('#clips');
  if (clips) await clips.screenshot({ path: path.join(out, `${name}-clips-after-the-catch.png`) });
  else fail('no #clips element');
  await context.close();
}

(async () => {
  const args = parse(process.argv.slice(2));
  if (args.pages.length === 0) {
    console.error('browser check: no replay pages given');
    process.exit(2);
  }
  const problems = [];
  const browser = await chromium.launch({ executablePath: args.chromium, headless: true, args: FLAGS });
  try {
    for (const file of args.pages) {
      const before = problems.length;
      await checkPage(browser, file, args.out, problems);
      console.log(`${problems.length === before ? 'ok  ' : 'FAIL'} ${file}`);
    }
  } finally {
    await browser.close();
  }
  for (const p of problems) console.error(`  ${p}`);
  console.log(`browser check: ${args.pages.length} page(s), ${problems.length} problem(s); screenshots in ${args.out}`);
  process.exit(problems.length ? 1 : 0);
})().catch((e) => {
  console.error(`browser check: ${e.stack || e}`);
  process.exit(1);
});

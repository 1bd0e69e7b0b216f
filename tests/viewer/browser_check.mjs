// Opens a facerig report.html in headless Chromium as a user would, and records what happened.
//
// node browser_check.mjs --dir OUT --shots DIR --profile DIR --modules NODE_MODULES
//                        [--chromium /usr/bin/chromium] [--result FILE]
//
// Serves OUT on 127.0.0.1 (a free port, node's http module), opens report.html, waits for the
// models to load and the frame counter to advance, pauses, scrubs to frame 15 (slider, keyboard)
// and to frame 0 and back,
// switches the feature points, the segmentation mesh and the error heatmap on, changes the
// speed, drags one view (the other must follow), then opens the same page from disk (file://).
// Saves a screenshot after each step into DIR and writes a JSON result (console messages,
// requests, timings, frame counters, canvas rectangles) to --result or stdout. The pixel checks
// are made by the caller (tests/viewer/test_viewer.cc). Exit 0 when the run completed (whatever
// it found), 2 on bad usage or when the browser cannot start.
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

function args() {
  const a = { chromium: '/usr/bin/chromium' };
  const argv = process.argv.slice(2);
  for (let i = 0; i < argv.length; i += 2) {
    if (!argv[i].startsWith('--') || i + 1 >= argv.length) {
      console.error(`browser_check: bad argument ${argv[i]}`);
      process.exit(2);
    }
    a[argv[i].slice(2)] = argv[i + 1];
  }
  for (const k of ['dir', 'shots', 'profile', 'modules']) {
    if (!a[k]) {
      console.error(`browser_check: --${k} is required`);
      process.exit(2);
    }
  }
  return a;
}

const opt = args();
const root = path.resolve(opt.dir);
fs.mkdirSync(opt.shots, { recursive: true });
const watchdog = setTimeout(() => {
  console.error('browser_check: gave up after 400 s');
  process.exit(3);
}, 400_000);

const MIME = {
  '.html': 'text/html; charset=utf-8', '.js': 'text/javascript; charset=utf-8',
  '.css': 'text/css; charset=utf-8', '.json': 'application/json', '.png': 'image/png',
  '.glb': 'model/gltf-binary', '.u16': 'application/octet-stream',
};

const result = {
  served: [], console: [], page_errors: [], failed_requests: [], external_requests: [],
  steps: {}, shots: {}, rects: [], timeline: [],
};

const server = http.createServer((req, res) => {
  const url = new URL(req.url, 'http://127.0.0.1');
  const file = path.resolve(root, '.' + decodeURIComponent(url.pathname));
  const entry = { path: url.pathname, status: 200 };
  result.served.push(entry);
  if (file !== root && !file.startsWith(root + path.sep)) {
    entry.status = 403;
    res.writeHead(403).end();
    return;
  }
  fs.stat(file, (err, st) => {
    if (err || !st.isFile()) {
      entry.status = 404;
      res.writeHead(404).end();
      return;
    }
    res.writeHead(200, {
      'Content-Type': MIME[path.extname(file)] || 'application/octet-stream',
      'Content-Length': st.size,
    });
    fs.createReadStream(file).pipe(res);
  });
});
await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));
const origin = `http://127.0.0.1:${server.address().port}`;
result.origin = origin;

const { chromium } = await import(pathToFileURL(path.join(opt.modules, 'playwright-core', 'index.mjs')).href);
let context;
try {
  context = await chromium.launchPersistentContext(opt.profile, {
    executablePath: opt.chromium,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic',
      '--disable-background-networking', '--disable-component-update', '--no-first-run',
      '--disable-sync', '--use-angle=swiftshader', '--enable-unsafe-swiftshader'],
    viewport: { width: 1400, height: 1000 },
    deviceScaleFactor: 1,
  });
} catch (e) {
  console.error(`browser_check: chromium did not start: ${e.message}`);
  process.exit(2);
}
result.browser = context.browser() ? context.browser().version() : 'chromium';

const fileRoot = pathToFileURL(root).href;
function watch(page, mode) {
  page.on('console', (m) => result.console.push({ mode, type: m.type(), text: m.text() }));
  page.on('pageerror', (e) => result.page_errors.push({ mode, text: String(e) }));
  page.on('requestfailed', (r) => result.failed_requests.push({ mode, url: r.url(), error: r.failure() && r.failure().errorText }));
  page.on('request', (r) => {
    const u = r.url();
    const local = u.startsWith(origin + '/') || u.startsWith('data:') || u.startsWith('blob:') ||
      u.startsWith(fileRoot + '/');
    if (!local) result.external_requests.push({ mode, url: u });
  });
}

const viewer = (page) => page.evaluate(() => {
  const s = window.facerigViewer;
  if (!s) return null;
  return {
    ready: s.ready, error: s.error, frame: s.frame, frameCount: s.frameCount, fps: s.fps,
    playing: s.playing, speed: s.speed, toggles: { ...s.toggles }, loadMs: s.loadMs,
    renders: s.renders, models: s.models,
    counter: document.getElementById('frame-counter').dataset.frame,
    counterText: document.getElementById('frame-counter').textContent,
    frameName: document.getElementById('frame-name').textContent,
    playLabel: document.getElementById('play').textContent,
    status: document.getElementById('status').textContent,
  };
});

async function waitReady(page, mode) {
  const t0 = Date.now();
  await page.waitForFunction(() => window.facerigBootError || (window.facerigViewer && (window.facerigViewer.ready || window.facerigViewer.error)),
    null, { timeout: 180_000, polling: 100 });
  const s = await viewer(page);
  const bootError = await page.evaluate(() => window.facerigBootError || null);
  return { wall_ms: Date.now() - t0, ...s, boot_error: bootError, mode };
}

// Runs `action`, then waits until the page has rendered again (a toggle, a scrub or an orbit
// takes effect on the next animation frame).
async function rendered(page, action) {
  const n = await page.evaluate(() => window.facerigViewer.renders);
  await action();
  await page.waitForFunction((k) => window.facerigViewer.renders > k, n, { timeout: 30_000, polling: 50 });
}

const started = Date.now();
async function shot(page, name, fullPage = false) {
  const file = path.join(opt.shots, `${name}.png`);
  await page.screenshot({ path: file, fullPage });
  result.shots[name] = file;
  result.timeline.push({ shot: name, ms: Date.now() - started });
}

async function advance(page) {
  const before = await viewer(page);
  const t0 = Date.now();
  let advanced = true;
  let seen = before.counter;
  try {
    // The frame seen when it changed: read again later, a fast loop (30 frames at 2x) drawn
    // slowly could be back on the same frame.
    const changed = await page.waitForFunction((f) => {
      const now = document.getElementById('frame-counter').dataset.frame;
      return now !== f ? now : false;
    }, before.counter, { timeout: 30_000, polling: 50 });
    seen = await changed.jsonValue();
  } catch (e) {
    advanced = false;
  }
  return { before: Number(before.counter), after: Number(seen), ms: Date.now() - t0, advanced };
}

try {
  // ---- over http ----
  const page = await context.newPage();
  watch(page, 'http');
  const navStart = Date.now();
  await page.goto(`${origin}/report.html`, { waitUntil: 'load', timeout: 120_000 });
  result.steps.http_ready = await waitReady(page, 'http');
  result.steps.http_ready.since_navigation_ms = Date.now() - navStart;
  result.rects = await page.evaluate(() => [...document.querySelectorAll('#views canvas')].map((c) => {
    const r = c.getBoundingClientRect();
    return { x: r.x, y: r.y, width: r.width, height: r.height };
  }));
  result.steps.http_advance = await advance(page);
  await shot(page, 'playing');

  await page.click('#play');
  const paused = await viewer(page);
  await page.waitForTimeout(800);
  result.steps.pause = { playing: paused.playing, label: paused.playLabel, frame_at_pause: paused.counter,
    frame_after_800ms: (await viewer(page)).counter };

  // Scrub: drag-equivalent to frame 14 (fill sets a range input and fires input), then one
  // step with the keyboard.
  await rendered(page, () => page.fill('#scrubber', '14'));
  await page.focus('#scrubber');
  await rendered(page, () => page.keyboard.press('ArrowRight'));
  result.steps.scrub = await viewer(page);
  await shot(page, 'frame15');
  // The first frame, for comparison (then back to frame 15 for the toggles).
  await rendered(page, () => page.fill('#scrubber', '0'));
  result.steps.scrub0 = await viewer(page);
  await shot(page, 'frame0');
  await rendered(page, () => page.fill('#scrubber', '15'));

  await rendered(page, () => page.check('#toggle-features'));
  await shot(page, 'features');
  await rendered(page, () => page.check('#toggle-segments'));
  await shot(page, 'features_segments');
  await rendered(page, async () => {
    await page.uncheck('#toggle-features');
    await page.uncheck('#toggle-segments');
    await page.check('#toggle-heatmap');
  });
  result.steps.heatmap = await viewer(page);
  await shot(page, 'heatmap');

  // Orbit the first view: the second follows.
  const r = result.rects[0];
  await page.mouse.move(r.x + r.width / 2, r.y + r.height / 2);
  await rendered(page, async () => {
    await page.mouse.down();
    await page.mouse.move(r.x + r.width / 2 - 90, r.y + r.height / 2 + 20, { steps: 8 });
    await page.mouse.up();
  });
  await shot(page, 'orbit');

  await page.selectOption('#speed', '2');
  await page.click('#play');
  result.steps.speed = await viewer(page);
  result.steps.speed_advance = await advance(page);
  await page.close();

  // ---- from disk ----
  const disk = await context.newPage();
  watch(disk, 'file');
  await disk.goto(`${fileRoot}/report.html`, { waitUntil: 'load', timeout: 120_000 });
  result.steps.file_ready = await waitReady(disk, 'file');
  result.steps.file_advance = await advance(disk);
  await disk.click('#play');
  await rendered(disk, () => disk.fill('#scrubber', '15'));
  await shot(disk, 'file_frame15');
  await shot(disk, 'file_page', true);  // the whole report, for people to look at
  result.steps.file_previews = await disk.evaluate(() => [...document.querySelectorAll('#previews img')]
    .map((i) => ({ src: i.getAttribute('src'), complete: i.complete, width: i.naturalWidth })));
  result.steps.tables = await disk.evaluate(() => ({
    stages: document.querySelectorAll('#stages > tr, #stages > tbody > tr').length - 1,
    accuracy: document.querySelectorAll('#accuracy > tr, #accuracy > tbody > tr').length - 1,
  }));
  await disk.close();
  result.completed = true;
} catch (e) {
  result.completed = false;
  result.failure = String(e && e.stack ? e.stack : e);
}
await context.close();
server.close();
clearTimeout(watchdog);
const text = JSON.stringify(result, null, 1);
if (opt.result) fs.writeFileSync(opt.result, text);
else process.stdout.write(text + '\n');

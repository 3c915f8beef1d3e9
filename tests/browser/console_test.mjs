// The operator console (cart/console/web) in headless Chromium, driven by playwright-core,
// against soi-cartd and soi-sim started here (tests/browser/README.md).
//
//   node console_test.mjs --sim SOI_SIM --cartd SOI_CARTD --scenes DIR --artifacts DIR
//                         [--chromium /usr/bin/chromium] [--only NAME,NAME]
//   node console_test.mjs --base-url http://127.0.0.1:PORT --token T --artifacts DIR
//     (an already running daemon: the simulator's truth checks are skipped)
//
// Each scenario prints PASS/FAIL with its time; a screenshot of each is saved as
// <artifacts>/<nn>-<scenario>.png; the daemons' logs go to the artifacts folder too. Exit code 0
// when every scenario passed.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import http from 'node:http';
import net from 'node:net';
import os from 'node:os';
import path from 'node:path';
import { chromium } from 'playwright-core';

// ------------------------------------------------------------------ command line

function parseArgs(argv) {
  const a = { chromium: '/usr/bin/chromium' };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    const v = argv[i + 1];
    const take = () => { i++; if (v === undefined) throw new Error(k + ': expected a value'); return v; };
    switch (k) {
      case '--sim': a.sim = take(); break;
      case '--cartd': a.cartd = take(); break;
      case '--scenes': a.scenes = take(); break;
      case '--artifacts': a.artifacts = take(); break;
      case '--chromium': a.chromium = take(); break;
      case '--base-url': a.baseUrl = take(); break;
      case '--token': a.token = take(); break;
      case '--only': a.only = take().split(','); break;
      default: throw new Error('unknown option ' + k);
    }
  }
  if (!a.artifacts) throw new Error('--artifacts DIR is required');
  if (!a.baseUrl && !(a.sim && a.cartd && a.scenes)) {
    throw new Error('expected --sim, --cartd and --scenes (or --base-url and --token)');
  }
  return a;
}

// ------------------------------------------------------------------ small helpers

class AssertionError extends Error {}
class FatalError extends AssertionError {} // ends a waitFor at once
function check(cond, message) {
  if (!cond) throw new AssertionError(message);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// Polls `fn` (async, returns a truthy value when done) until it holds or `ms` pass.
async function waitFor(what, fn, ms = 10000, every = 50) {
  const t0 = Date.now();
  let last;
  for (;;) {
    try {
      last = await fn();
      if (last) return last;
    } catch (e) {
      if (e instanceof FatalError) throw e;
      last = e;
    }
    if (Date.now() - t0 > ms) {
      throw new AssertionError(`timed out after ${ms} ms waiting for ${what}` +
        (last instanceof Error ? ` (${last.message})` : ''));
    }
    await sleep(every);
  }
}

function freePort() {
  return new Promise((resolve, reject) => {
    const s = net.createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address();
      s.close(() => resolve(port));
    });
  });
}

// A child process whose stdout and stderr go to a log file, with the lines kept for matching.
class Child {
  constructor(name, exe, args, logFile) {
    this.name = name;
    this.text = '';
    this.log = fs.createWriteStream(logFile);
    this.proc = spawn(exe, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    this.exited = null;
    const take = (d) => { this.text += d.toString(); this.log.write(d); };
    this.proc.stdout.on('data', take);
    this.proc.stderr.on('data', take);
    this.proc.on('exit', (code, sig) => { this.exited = { code, sig }; });
    this.proc.on('error', (e) => { this.exited = { code: -1, sig: String(e) }; });
  }

  async waitForLine(re, ms) {
    return waitFor(`${this.name} to print ${re}`, () => {
      if (this.exited) throw new FatalError(`${this.name} exited (${JSON.stringify(this.exited)}):\n${this.text.slice(-2000)}`);
      return this.text.match(re);
    }, ms, 100);
  }

  async stop() {
    if (this.exited) return;
    this.proc.kill('SIGTERM');
    const t0 = Date.now();
    while (!this.exited && Date.now() - t0 < 10000) await sleep(50);
    if (!this.exited) this.proc.kill('SIGKILL');
    while (!this.exited && Date.now() - t0 < 12000) await sleep(50);
    this.log.end();
  }
}

// A raw HTTP request (no cookie jar), for the checks the browser would hide.
function rawRequest(url, { method = 'GET', headers = {} } = {}) {
  return new Promise((resolve, reject) => {
    const req = http.request(url, { method, headers, agent: false });
    req.on('response', (res) => {
      let body = '';
      res.on('data', (d) => { body += d; });
      res.on('end', () => resolve({ status: res.statusCode, headers: res.headers, body }));
    });
    // A refused WebSocket upgrade is an ordinary response; an accepted one is an 'upgrade'.
    req.on('upgrade', (res, socket) => { socket.destroy(); resolve({ status: res.statusCode, headers: res.headers, body: '' }); });
    req.on('error', reject);
    req.setTimeout(5000, () => req.destroy(new Error('request timed out')));
    req.end();
  });
}

function wsUpgradeHeaders(extra = {}) {
  return {
    Connection: 'Upgrade', Upgrade: 'websocket', 'Sec-WebSocket-Version': '13',
    'Sec-WebSocket-Key': Buffer.from('0123456789abcdef').toString('base64'), ...extra,
  };
}

// The last line of the simulator's truth log (JSON lines): {t, cart: [x, y, theta], rpm: [l, r]}.
function lastTruth(file) {
  const fd = fs.openSync(file, 'r');
  try {
    const size = fs.fstatSync(fd).size;
    const n = Math.min(size, 4096);
    const buf = Buffer.alloc(n);
    fs.readSync(fd, buf, 0, n, size - n);
    const lines = buf.toString().split('\n').filter((l) => l.trim().startsWith('{'));
    for (let i = lines.length - 1; i >= 0; i--) {
      try { return JSON.parse(lines[i]); } catch { /* a torn last line */ }
    }
    return null;
  } finally {
    fs.closeSync(fd);
  }
}

// ------------------------------------------------------------------ the page, seen by a test

const consoleState = (page) => page.evaluate(() => {
  const c = window.soiConsole;
  if (!c) return null;
  return { link: c.link, status: c.status, statusCount: c.statusCount, lastError: c.lastError,
    haveControl: c.haveControl, map: c.map, plan: c.plan, coverage: c.coverage, driving: c.driving,
    previewLoaded: c.previewLoaded, lastClose: c.lastClose, coveredFraction: c.coveredFraction };
});
const safetyOf = (s) => (s && s.status && s.status.safety) || 'SAFETY_STATE_UNSPECIFIED';
const runOf = (s) => (s && s.status && s.status.run) || 'RUN_STATE_IDLE';
const wheelsAtRest = (s, tol = 0.02) => s && s.status &&
  Math.abs(s.status.wheelLeftRadS || 0) < tol && Math.abs(s.status.wheelRightRadS || 0) < tol;
const poseOf = (s) => (s && s.status && s.status.pose) ? { x: s.status.pose.x || 0, y: s.status.pose.y || 0 } : null;

async function waitState(page, what, pred, ms = 10000) {
  return waitFor(what, async () => {
    const s = await consoleState(page);
    return pred(s) ? s : null;
  }, ms, 50);
}

// Walkable cells of a Coverage (JSON mapping) with at least one frame (255: not walkable).
function coveredCells(cov) {
  if (!cov || !cov.counts) return 0;
  let n = 0;
  for (const c of Buffer.from(cov.counts, 'base64')) if (c > 0 && c < 255) n++;
  return n;
}

async function errorCode(page) {
  return page.getAttribute('#last-error', 'data-code');
}

// ------------------------------------------------------------------ main

async function main() {
  const args = parseArgs(process.argv.slice(2));
  fs.mkdirSync(args.artifacts, { recursive: true });
  const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'soi-browser-'));
  const children = [];
  let browser = null;
  let failures = 0;
  const results = [];
  let shot = 0;

  const cleanup = async () => {
    if (browser) await browser.close().catch(() => {});
    browser = null;
    for (const c of children.reverse()) await c.stop();
    children.length = 0;
    fs.rmSync(tmp, { recursive: true, force: true });
  };
  for (const sig of ['SIGINT', 'SIGTERM']) {
    process.on(sig, () => { cleanup().finally(() => process.exit(2)); });
  }

  try {
    let baseUrl = args.baseUrl;
    let token = args.token;
    const truthFile = path.join(tmp, 'truth.jsonl');
    const haveTruth = !args.baseUrl;
    if (!baseUrl) {
      const sim = new Child('soi-sim', args.sim, [
        '--scene', path.join(args.scenes, 'office.yaml'), '--modbus-pty', path.join(tmp, 'drive'),
        '--control', path.join(tmp, 'sim.sock'), '--camera-size', '512x512', '--camera-rate', '10',
        '--seed', '7', '--truth-log', truthFile, '--log-level', 'warn'], path.join(args.artifacts, 'soi-sim.log'));
      children.push(sim);
      await sim.waitForLine(/^soi-sim: ready$/m, 60000);
      const port = await freePort();
      const config = path.join(tmp, 'cart.yaml');
      fs.writeFileSync(config, [
        'format_version: 1',
        'name: browser-cart',
        `scene: ${path.join(args.scenes, 'office.yaml')}`,
        `fiducials: {map: ${path.join(args.scenes, 'office-survey.yaml')}}`,
        `data_dir: ${path.join(tmp, 'runs')}`,
        'clock: sim',
        `sim: {socket: ${path.join(tmp, 'sim.sock')}}`,
        `drive: {type: zlac8015d, transport: rtu, device: ${path.join(tmp, 'drive')}, baud: 115200, slave_id: 1, watchdog_ms: 500, response_timeout_ms: 250}`,
        `gpio: {type: sim, socket: ${path.join(tmp, 'sim.sock')}}`,
        'camera: {type: sim, pixel_format: gray8, intrinsics: oracle}',  // the console under test, not the calibration
        `api: {socket: ${path.join(tmp, 'cartd.sock')}}`,
        'capture: {jpeg_quality: 90, encoder_threads: 1, disk_reserve_mb: 16}',
        'safety: {run_requires_console_link: false}',
        'zigzag: {row_spacing_m: 0.5, speed_m_s: 0.3}',
        `console: {bind: 127.0.0.1, port: ${port}, token_file: ${path.join(tmp, 'token')}}`,
        '',
      ].join('\n'));
      const cartd = new Child('soi-cartd', args.cartd, ['--config', config], path.join(args.artifacts, 'soi-cartd.log'));
      children.push(cartd);
      await cartd.waitForLine(/^soi-cartd: ready$/m, 60000);
      const m = await cartd.waitForLine(/login\?token=([0-9A-Za-z]+)/, 10000).catch(() => null);
      token = m ? m[1] : fs.readFileSync(path.join(tmp, 'token'), 'utf8').trim();
      baseUrl = `http://127.0.0.1:${port}`;
    }
    const origin = new URL(baseUrl).origin;

    browser = await chromium.launch({ executablePath: args.chromium, args: ['--no-sandbox'], headless: true });
    const viewport = { width: 1280, height: 900 };
    const ctxA = await browser.newContext({ viewport });
    // A stand-in for the Gamepad API: the page polls navigator.getGamepads(); a test sets
    // window.__testGamepad (null: none connected).
    await ctxA.addInitScript(() => {
      window.__testGamepad = null;
      Object.defineProperty(navigator, 'getGamepads', {
        value: () => [window.__testGamepad], configurable: true,
      });
    });
    const pageA = await ctxA.newPage();
    const consoleErrors = [];
    pageA.on('pageerror', (e) => consoleErrors.push(String(e)));
    pageA.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
    let ctxB = null;
    let pageB = null;

    const scenario = async (name, fn, pages = () => [pageA]) => {
      if (args.only && !args.only.includes(name)) return;
      const t0 = Date.now();
      let error = null;
      try {
        await fn();
      } catch (e) {
        error = e;
      }
      const ms = Date.now() - t0;
      shot++;
      let i = 0;
      for (const p of pages()) {
        if (!p) continue;
        const file = path.join(args.artifacts, `${String(shot).padStart(2, '0')}-${name}${i ? '-' + i : ''}.png`);
        await p.screenshot({ path: file, fullPage: true }).catch(() => {});
        i++;
      }
      if (error) {
        failures++;
        console.log(`FAIL ${name} (${ms} ms): ${error instanceof AssertionError ? error.message : error.stack}`);
      } else {
        console.log(`PASS ${name} (${ms} ms)`);
      }
      results.push({ name, ok: !error, ms });
    };

    // -------------------------------------------------------------- scenarios

    await scenario('unauthenticated-refused', async () => {
      const root = await rawRequest(baseUrl + '/');
      check(root.status === 401, `GET / without a cookie: expected 401, got ${root.status}`);
      const app = await rawRequest(baseUrl + '/app.mjs');
      check(app.status === 401, `GET /app.mjs without a cookie: expected 401, got ${app.status}`);
      const ws = await rawRequest(baseUrl + '/ws', { headers: wsUpgradeHeaders({ Origin: origin }) });
      check(ws.status === 401, `WebSocket /ws without a cookie: expected 401, got ${ws.status}`);
      const login = await rawRequest(baseUrl + '/login.html');
      check(login.status === 200, `GET /login.html: expected 200, got ${login.status}`);
      const bad = await rawRequest(baseUrl + '/login?token=0000', { headers: { Accept: 'text/plain' } });
      check(bad.status === 401, `a wrong token: expected 401, got ${bad.status}`);
    });

    await scenario('login', async () => {
      await pageA.goto(baseUrl + '/login.html');
      await pageA.fill('#token', token);
      await Promise.all([pageA.waitForURL(baseUrl + '/'), pageA.click('#btn-login')]);
      const cookies = await ctxA.cookies();
      const c = cookies.find((k) => k.name === 'soi_session');
      check(c, 'no soi_session cookie after logging in');
      check(c.httpOnly, 'the session cookie is not HttpOnly');
      check(c.sameSite === 'Strict', `the session cookie's SameSite is ${c.sameSite}`);
      const s = await waitState(pageA, 'the link to be ready', (s) => s && s.link === 'ready' && s.statusCount > 2, 15000);
      check(s.status, 'no status arrived');
      await waitFor('the link chip to show a round trip', async () =>
        (await pageA.getAttribute('#chip-link', 'data-rtt-ms')) !== '', 5000);
    });

    let previewBefore = null;
    await scenario('panorama', async () => {
      // Two different frames through /preview.jpg, with the page's session cookie.
      const first = await waitFor('a first preview frame', async () => {
        const r = await ctxA.request.get(baseUrl + '/preview.jpg');
        return r.status() === 200 ? await r.body() : null;
      }, 15000, 200);
      check(first[0] === 0xff && first[1] === 0xd8, 'preview.jpg is not a JPEG');
      // The simulated camera renders a still cart without noise, so frames differ once the cart
      // moves: teleop-keyboard checks that.
      previewBefore = first;
      await waitFor('the <img> to show the MJPEG stream', () =>
        pageA.evaluate(() => { const i = document.getElementById('preview'); return i.complete && i.naturalWidth > 0; }), 15000, 100);
      const size = await pageA.evaluate(() => { const i = document.getElementById('preview'); return [i.naturalWidth, i.naturalHeight]; });
      check(size[0] > size[1], `the panorama is ${size[0]}x${size[1]}, expected wider than high`);
      check(await pageA.isHidden('#preview-novideo'), 'the "no video" state is shown while the video plays');
    });

    await scenario('map', async () => {
      const s = await waitState(pageA, 'the map from GetMap', (s) => s && s.map && (s.map.walls || []).length > 0, 10000);
      check((s.map.fiducials || []).length > 0, 'the map has no fiducials');
      check(s.status && s.status.pose, 'the status has no pose');
      // The canvas is drawn: not one flat colour.
      const colours = await pageA.evaluate(() => {
        const c = document.getElementById('map');
        const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
        const seen = new Set();
        for (let i = 0; i < d.length; i += 4 * 97) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
        return seen.size;
      });
      check(colours > 3, `the map canvas has ${colours} colours: nothing drawn`);
    });

    let deadmanStopMs = null;
    await scenario('teleop-keyboard', async () => {
      await pageA.click('#btn-acquire');
      await waitFor('control to be ours', async () => (await pageA.getAttribute('#chip-control', 'data-mine')) === 'true', 5000);
      await pageA.click('#btn-enable');
      await waitState(pageA, 'the drives to be enabled', (s) => safetyOf(s) === 'SAFETY_STATE_ENABLED', 10000);
      const start = poseOf(await consoleState(pageA));
      check(start, 'no pose before driving');
      // Space with a button focused must not press it (here: Disable).
      await pageA.focus('#btn-disable');
      await pageA.keyboard.down('Space');
      await pageA.keyboard.down('KeyW');
      let moved;
      try {
        await waitState(pageA, 'the teleop to send', (s) => s.driving, 2000);
        moved = await waitState(pageA, 'the pose to move 0.15 m', (s) => {
          const p = poseOf(s);
          return p && Math.hypot(p.x - start.x, p.y - start.y) > 0.15;
        }, 15000);
        check(safetyOf(moved) === 'SAFETY_STATE_MOVING', `safety while driving: ${safetyOf(moved)}`);
        check(Math.abs(moved.status.wheelLeftRadS || 0) > 0.5, 'the wheels do not turn while driving');
        // The panorama follows the moving cart: a frame different from the one before driving.
        if (previewBefore) {
          await waitFor('a different preview frame while driving', async () => {
            const r = await ctxA.request.get(baseUrl + '/preview.jpg');
            return r.status() === 200 && !(await r.body()).equals(previewBefore);
          }, 4000, 100);
        }
      } finally {
        await pageA.keyboard.up('KeyW');
        await pageA.keyboard.up('Space');
      }
      const released = Date.now();
      const rest = await waitState(pageA, 'the wheels at rest after the deadman was released',
        (s) => !s.driving && wheelsAtRest(s), 3000);
      deadmanStopMs = Date.now() - released;
      console.log(`  deadman released: wheels at rest in the status after ${deadmanStopMs} ms`);
      // The deadman contract is 0.5 s after the last fresh command; the page also sends an
      // explicit stop. Allow one status period and the browser's scheduling on top.
      check(deadmanStopMs < 1000, `the wheels were still turning ${deadmanStopMs} ms after the release`);
      const after = await waitState(pageA, 'the drives to stay enabled after the release',
        (s) => safetyOf(s) !== 'SAFETY_STATE_MOVING', 2000);
      await sleep(300);
      check(safetyOf(await consoleState(pageA)) === 'SAFETY_STATE_ENABLED',
        `after the release the state is ${safetyOf(after)} (Space pressed the focused Disable button?)`);
      if (haveTruth) {
        await sleep(300);
        const t = lastTruth(truthFile);
        check(t && Array.isArray(t.rpm), 'no truth sample from the simulator');
        check(Math.abs(t.rpm[0]) < 1 && Math.abs(t.rpm[1]) < 1, `the simulator's motors still turn: rpm ${t.rpm}`);
      }
      const end = poseOf(rest);
      const shown = await pageA.getAttribute('#chip-pose', 'data-value');
      check(shown && shown.split(',').length === 3, `the pose chip shows '${shown}'`);
      check(Math.hypot(end.x - start.x, end.y - start.y) > 0.15, 'the pose did not move');
    });

    await scenario('ellipse-math', async () => {
      const r = await pageA.evaluate(async () => {
        const m = await import('/map.mjs');
        return [m.ellipse95(4, 0, 1), m.ellipse95(2, 1, 2), m.ellipse95(1, 0, 1)];
      });
      const near = (a, b) => Math.abs(a - b) < 1e-9;
      const k = Math.sqrt(5.991464547107979);
      check(near(r[0].a, 2 * k) && near(r[0].b, k) && near(r[0].angle, 0), `diag(4, 1): ${JSON.stringify(r[0])}`);
      check(near(r[1].a, Math.sqrt(3) * k) && near(r[1].b, k) && near(r[1].angle, Math.PI / 4), `[[2,1],[1,2]]: ${JSON.stringify(r[1])}`);
      check(near(r[2].a, k) && near(r[2].b, k), `identity: ${JSON.stringify(r[2])}`);
    });

    await scenario('teleop-gamepad', async () => {
      check(await pageA.evaluate(() => window.soiConsole.haveControl), 'the operator console does not hold control');
      const start = poseOf(await consoleState(pageA));
      const pad = (deadman, forward) => pageA.evaluate(([d, f]) => {
        const buttons = Array.from({ length: 17 }, (_, i) => ({ pressed: i === 5 && d, value: i === 5 && d ? 1 : 0 }));
        window.__testGamepad = { id: 'test pad', connected: true, mapping: 'standard', buttons, axes: [0, -f, 0, 0] };
      }, [deadman, forward]);
      try {
        await pad(false, 1);
        await sleep(400);
        const idle = await consoleState(pageA);
        check(!idle.driving, 'the stick alone (no deadman button) drives');
        await pad(true, 1);
        await waitState(pageA, 'the pose to move 0.1 m on the stick', (s) => {
          const p = poseOf(s);
          return s.driving && p && Math.hypot(p.x - start.x, p.y - start.y) > 0.1;
        }, 15000);
      } finally {
        await pad(false, 0);
      }
      await waitState(pageA, 'the wheels at rest after the deadman button was released', (s) => !s.driving && wheelsAtRest(s), 3000);
      await pageA.evaluate(() => { window.__testGamepad = null; });
    });

    await scenario('viewer-cannot-drive-but-can-estop', async () => {
      ctxB = await browser.newContext({ viewport: { width: 900, height: 1100 } });
      pageB = await ctxB.newPage();
      await pageB.goto(`${baseUrl}/login?token=${token}`);
      check(pageB.url() === baseUrl + '/', `the login URL landed on ${pageB.url()}`);
      await waitState(pageB, 'the second console to be ready', (s) => s && s.link === 'ready' && s.statusCount > 0, 15000);
      await pageB.click('#btn-acquire');
      await waitFor('PERMISSION_DENIED on the second console', async () =>
        (await errorCode(pageB)) === 'ERROR_CODE_PERMISSION_DENIED', 5000);
      const before = poseOf(await consoleState(pageA));
      await pageB.focus('body');
      await pageB.keyboard.down('Space');
      await pageB.keyboard.down('KeyW');
      await sleep(800);
      await pageB.keyboard.up('KeyW');
      await pageB.keyboard.up('Space');
      // soi-cartd answers Drive without authority with FAILED_PRECONDITION "control is held by
      // ..." (only AcquireControl says PERMISSION_DENIED); either is a refusal the page shows.
      const refused = await pageB.evaluate(() => window.soiConsole.lastError);
      check(refused && refused.request === 'drive', `driving from the second console was not refused (last error ${JSON.stringify(refused)})`);
      check(refused.code === 'ERROR_CODE_PERMISSION_DENIED' ||
        (refused.code === 'ERROR_CODE_FAILED_PRECONDITION' && /control/.test(refused.message)),
      `driving from the second console: ${refused.code} '${refused.message}'`);
      const text = await pageB.textContent('#last-error');
      check(text.includes(refused.code.replace('ERROR_CODE_', '')), `the refusal is not shown: '${text}'`);
      const after = await consoleState(pageA);
      check(wheelsAtRest(after), 'the wheels turned while the second console held the deadman');
      const p = poseOf(after);
      check(Math.hypot(p.x - before.x, p.y - before.y) < 0.05, 'the cart moved for the second console');
      // Any console may press the e-stop.
      await pageB.click('#estop');
      await waitState(pageA, 'the e-stop to latch', (s) => safetyOf(s) === 'SAFETY_STATE_ESTOP_LATCHED', 5000);
      check(await pageA.isVisible('#rearm-flow'), 'the re-arm flow is not shown on the operator console');
      // Re-arm and enable from the operator console.
      await pageA.click('#btn-rearm-enable');
      await waitState(pageA, 're-armed and enabled', (s) => safetyOf(s) === 'SAFETY_STATE_ENABLED', 10000);
      await waitFor('the re-arm flow to go', () => pageA.isHidden('#rearm-flow'), 3000);
    }, () => [pageA, pageB]);

    let coverageSeen = 0;
    await scenario('zigzag-run-coverage', async () => {
      await pageA.fill('#run-name', 'browser');
      await pageA.fill('#row-spacing', '0.5');
      await pageA.fill('#run-speed', '0.3');
      await pageA.click('#btn-start');
      await waitState(pageA, 'the run to start', (s) => runOf(s) === 'RUN_STATE_RUNNING', 15000);
      const planned = await waitState(pageA, 'the plan to arrive', (s) => s.plan && (s.plan.rows || []).length > 1, 10000);
      check(planned.status.rowsTotal > 0, 'rows_total is 0 while running');
      const first = await waitState(pageA, 'some coverage', (s) => coveredCells(s.coverage) > 0, 45000);
      const n0 = coveredCells(first.coverage);
      const grown = await waitState(pageA, 'the coverage to grow', (s) => coveredCells(s.coverage) > n0, 30000);
      coverageSeen = coveredCells(grown.coverage);
      console.log(`  coverage: ${n0} then ${coverageSeen} cells, ${(100 * grown.coveredFraction).toFixed(1)} % of the floor`);
      const floor = [...Buffer.from(grown.coverage.counts, 'base64')].filter((c) => c !== 255).length;
      check(floor > 0, 'the coverage grid has no walkable cell');
      check(Math.abs(grown.coveredFraction - coverageSeen / floor) < 1e-9,
        `the page's covered fraction ${grown.coveredFraction} is not ${coverageSeen}/${floor} walkable cells`);
      const shown = parseFloat(await pageA.getAttribute('#coverage-fraction', 'data-value'));
      check(shown > 0, 'the coverage figure is not shown');
      check(runOf(grown) === 'RUN_STATE_RUNNING', `the run is ${runOf(grown)}`);
      check(/\d+\/\d+ rows/.test(await pageA.textContent('#chip-run')), 'the run chip shows no row progress');
      await waitFor('the frame rate chip to show frames', async () =>
        parseFloat(await pageA.getAttribute('#chip-fps', 'data-value')) > 0, 5000);
    });

    await scenario('estop-pauses-run', async () => {
      await waitState(pageA, 'the cart to move on its run', (s) => !wheelsAtRest(s, 0.2), 15000);
      const t0 = Date.now();
      await pageA.click('#estop');
      const s = await waitState(pageA, 'the e-stop to latch and the wheels to stop',
        (s) => safetyOf(s) === 'SAFETY_STATE_ESTOP_LATCHED' && wheelsAtRest(s), 3000);
      console.log(`  e-stop: latched with the wheels at rest in the status after ${Date.now() - t0} ms`);
      await waitState(pageA, 'the run to pause', (s) => runOf(s) === 'RUN_STATE_PAUSED', 5000);
      // The daemon's own figure (e-stop edge to the zero-speed write): reported, and only a
      // sanity bound asserted (the goal, 50 ms, is the hil tests' business).
      const lat = s.status.lastEstopLatencyMs;
      console.log(`  e-stop: the daemon's latency figure ${lat === undefined ? 'absent' : lat.toFixed(1) + ' ms'}`);
      check(lat === undefined || lat < 500, `the daemon's e-stop latency is ${lat} ms`);
      check((await pageA.getAttribute('#chip-safety', 'data-value')) === 'SAFETY_STATE_ESTOP_LATCHED', 'the safety chip does not show the latch');
      check(await pageA.isVisible('#rearm-flow'), 'the re-arm flow is not shown');
      if (haveTruth) {
        await sleep(500);
        const t = lastTruth(truthFile);
        check(t && Math.abs(t.rpm[0]) < 1 && Math.abs(t.rpm[1]) < 1, `the simulator's motors still turn: rpm ${t && t.rpm}`);
      }
      // The estop button stays on screen wherever the page is scrolled (the page scrolls in #page).
      await pageA.evaluate(() => document.getElementById('page').scrollTo(0, 1e9));
      const box = await pageA.locator('#estop').boundingBox();
      check(box && box.y >= 0 && box.y + box.height <= viewport.height, 'the E-STOP button is off screen when scrolled');
      await pageA.evaluate(() => document.getElementById('page').scrollTo(0, 0));
    });

    await scenario('rearm-enable-resume', async () => {
      await pageA.click('#btn-rearm');
      await waitState(pageA, 're-armed (disabled)', (s) => safetyOf(s) === 'SAFETY_STATE_DISABLED', 5000);
      check((await pageA.getAttribute('#rearm-flow', 'data-step')) === 'enable', 'the re-arm flow does not ask to enable');
      await pageA.click('#btn-enable');
      await waitState(pageA, 'enabled', (s) => ['SAFETY_STATE_ENABLED', 'SAFETY_STATE_MOVING'].includes(safetyOf(s)), 5000);
      await pageA.click('#btn-resume');
      await waitState(pageA, 'the run to resume', (s) => runOf(s) === 'RUN_STATE_RUNNING', 10000);
      await waitState(pageA, 'the cart to move again', (s) => !wheelsAtRest(s, 0.2), 15000);
      await pageA.click('#btn-stop');
      await waitState(pageA, 'the run to stop', (s) => ['RUN_STATE_STOPPED', 'RUN_STATE_DONE'].includes(runOf(s)), 10000);
      check(coverageSeen > 0, 'no coverage was seen during the run');
    });

    await scenario('bad-websocket-messages', async () => {
      const page = pageB || pageA;
      const count0 = (await consoleState(pageA)).statusCount;
      const closes = await page.evaluate(async () => {
        const once = (payload) => new Promise((resolve) => {
          const ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws');
          const timer = setTimeout(() => resolve({ code: -1, reason: 'no close within 10 s' }), 10000);
          ws.onopen = () => ws.send(payload);
          ws.onclose = (ev) => { clearTimeout(timer); resolve({ code: ev.code, reason: ev.reason }); };
        });
        return {
          malformed: await once('{"id": 1, "hello": '),
          oversized: await once(JSON.stringify({ id: 1, hello: { clientName: 'x'.repeat(20000) } })),
          huge: await once(JSON.stringify({ id: 1, hello: { clientName: 'x'.repeat(1 << 20) } })),
        };
      });
      check(closes.malformed.code === 1007, `a malformed message closed with ${closes.malformed.code} '${closes.malformed.reason}', expected 1007`);
      check(closes.malformed.reason.length > 0, 'the 1007 close has no reason');
      check(closes.oversized.code === 1009, `a 20 kB message closed with ${closes.oversized.code} '${closes.oversized.reason}', expected 1009`);
      check(closes.oversized.reason.length > 0, 'the 1009 close of a 20 kB message has no reason');
      // Over four times the limit Beast closes at once, while Chromium is still sending: the
      // browser may see the connection reset (1006) instead of the 1009 close frame.
      console.log(`  a 1 MiB message: closed with ${closes.huge.code}`);
      check(closes.huge.code === 1009 || closes.huge.code === 1006, `a 1 MiB message closed with ${closes.huge.code} '${closes.huge.reason}', expected 1009`);
      // The first console keeps being served.
      await waitState(pageA, 'more status on the first console', (s) => s.link === 'ready' && s.statusCount > count0 + 5, 5000);
    }, () => [pageB || pageA]);

    await scenario('websocket-origin-refused', async () => {
      const cookies = await ctxA.cookies();
      const c = cookies.find((k) => k.name === 'soi_session');
      check(c, 'no session cookie');
      const cookie = `soi_session=${c.value}`;
      const evil = await rawRequest(baseUrl + '/ws', { headers: wsUpgradeHeaders({ Origin: 'http://evil.example', Cookie: cookie }) });
      check(evil.status >= 400 && evil.status < 500, `a foreign Origin: expected a 4xx refusal, got ${evil.status}`);
      const good = await rawRequest(baseUrl + '/ws', { headers: wsUpgradeHeaders({ Origin: origin, Cookie: cookie }) });
      check(good.status === 101, `the page's own Origin: expected 101, got ${good.status}`);
    });

    // Phone, tablet and desktop sizes, portrait and landscape: no control overlaps another or sits
    // under the E-STOP, with the page scrolled to its top and to its bottom; and Tab reaches every
    // control that is shown and enabled.
    await scenario('layout-no-overlap', async () => {
      const sizes = [[390, 844], [844, 390], [820, 1180], [1180, 820], [1280, 900], [1280, 2031], [1920, 1080]];
      const problems = [];
      for (const [w, h] of sizes) {
        await pageA.setViewportSize({ width: w, height: h });
        await sleep(300);
        for (const where of ['top', 'bottom']) {
          const overlaps = await pageA.evaluate((end) => {
            const page = document.getElementById('page');
            page.scrollTop = end === 'top' ? 0 : page.scrollHeight;
            const view = page.getBoundingClientRect();
            const screen = { left: 0, top: 0, right: innerWidth, bottom: innerHeight };
            // The part of a control one sees: the page clips its own, the E-STOP is the screen's.
            const shown = (el) => {
              const cs = getComputedStyle(el);
              if (cs.visibility === 'hidden' || cs.display === 'none' || el.closest('[hidden]')) return null;
              const r = el.getBoundingClientRect();
              const c = page.contains(el) ? view : screen;
              const box = { l: Math.max(r.left, c.left), t: Math.max(r.top, c.top), r: Math.min(r.right, c.right), b: Math.min(r.bottom, c.bottom) };
              return box.r - box.l > 0.5 && box.b - box.t > 0.5 ? box : null;
            };
            const sel = 'button, input, select, textarea, a[href], [tabindex]:not([tabindex="-1"])';
            const boxes = [...document.querySelectorAll(sel)].map((el) => [el, shown(el)]).filter(([, b]) => b);
            const name = (el) => el.id || el.getAttribute('aria-label') || el.tagName.toLowerCase();
            const out = [];
            for (let i = 0; i < boxes.length; i++) {
              for (let j = i + 1; j < boxes.length; j++) {
                const [a, ra] = boxes[i];
                const [b, rb] = boxes[j];
                if (a.contains(b) || b.contains(a)) continue;
                const ix = Math.min(ra.r, rb.r) - Math.max(ra.l, rb.l);
                const iy = Math.min(ra.b, rb.b) - Math.max(ra.t, rb.t);
                if (ix > 1 && iy > 1) out.push(`${name(a)} over ${name(b)}`);
              }
            }
            return out;
          }, where);
          for (const o of overlaps) problems.push(`${w}x${h} (${where}): ${o}`);
        }
      }
      await pageA.setViewportSize(viewport);
      await sleep(300);
      // Tab from the top of the document through every shown, enabled control.
      const wanted = await pageA.evaluate(() => {
        const sel = 'button, input, select, textarea, a[href]';
        return [...document.querySelectorAll(sel)]
          .filter((el) => !el.disabled && !el.closest('[hidden]') && el.getClientRects().length > 0 &&
                          getComputedStyle(el).visibility !== 'hidden')
          .map((el, i) => { if (!el.id) el.id = `soi-tab-${i}`; return el.id; });
      });
      await pageA.evaluate(() => document.activeElement && document.activeElement.blur());
      const reached = new Set();
      for (let i = 0; i < wanted.length + 10; i++) {
        await pageA.keyboard.press('Tab');
        const id = await pageA.evaluate(() => document.activeElement && document.activeElement.id);
        if (id) reached.add(id);
      }
      const missed = wanted.filter((id) => !reached.has(id));
      if (missed.length) problems.push(`Tab never reaches: ${missed.join(', ')}`);
      console.log(`  layout: ${sizes.length} sizes x top and bottom of the page, ${wanted.length} controls by Tab; ${problems.length} problems`);
      check(problems.length === 0, problems.slice(0, 8).join('; '));
    });

    await scenario('logout', async () => {
      const page = pageB;
      check(page, 'no second console');
      await Promise.all([page.waitForURL(/login/, { timeout: 10000 }), page.click('#btn-logout')]);
      const r = await ctxB.request.get(baseUrl + '/index.html');
      check(r.status() === 401, `after logging out /index.html answers ${r.status()}`);
      const s = await consoleState(pageA);
      check(s.link === 'ready', 'the first console lost its link when the second logged out');
    }, () => [pageB]);

    if (consoleErrors.length) console.log('page console errors:\n  ' + consoleErrors.slice(0, 10).join('\n  '));
  } catch (e) {
    failures++;
    console.log(`FAIL setup: ${e instanceof AssertionError ? e.message : e.stack}`);
  } finally {
    await cleanup();
  }
  const passed = results.filter((r) => r.ok).length;
  console.log(`${passed}/${results.length} scenarios passed; screenshots in ${args.artifacts}`);
  process.exit(failures ? 1 : 0);
}

main().catch((e) => {
  console.error(e.stack || String(e));
  process.exit(2);
});

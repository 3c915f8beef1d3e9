// The demo's report (out/demo-<time>/report.html, host/demo/controller.cpp) in headless
// Chromium, driven by playwright-core: it runs `soi demo --quick` (or takes a report already
// made) and checks that the page renders with its images and the sections the demo promises.
//
//   node report_test.mjs --soi SOI --artifacts DIR [--chromium /usr/bin/chromium]
//   node report_test.mjs --report DIR/report.html --artifacts DIR   (a report already made)
//
// Prints PASS/FAIL per check; saves <artifacts>/report.png (the whole page). Exit code 0 when
// every check passed.
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { pathToFileURL } from 'node:url';
import { chromium } from 'playwright-core';

function parseArgs(argv) {
  const a = { chromium: '/usr/bin/chromium' };
  for (let i = 0; i < argv.length; i++) {
    const k = argv[i];
    const v = argv[i + 1];
    const take = () => { i++; if (v === undefined) throw new Error(k + ': expected a value'); return v; };
    switch (k) {
      case '--soi': a.soi = take(); break;
      case '--report': a.report = take(); break;
      case '--artifacts': a.artifacts = take(); break;
      case '--chromium': a.chromium = take(); break;
      default: throw new Error('unknown option ' + k);
    }
  }
  if (!a.artifacts) throw new Error('--artifacts DIR is required');
  if (!a.soi && !a.report) throw new Error('expected --soi SOI (run the demo) or --report FILE');
  return a;
}

// `soi demo --quick --out DIR`, its terminal output to DIR.log and echoed (its progress).
function runDemo(soi, out) {
  return new Promise((resolve, reject) => {
    fs.rmSync(out, { recursive: true, force: true });
    const log = fs.createWriteStream(out + '.log');
    const p = spawn(soi, ['demo', '--quick', '--out', out], { stdio: ['ignore', 'pipe', 'pipe'] });
    const take = (d) => { log.write(d); process.stdout.write(d); };
    p.stdout.on('data', take);
    p.stderr.on('data', take);
    p.on('error', reject);
    p.on('exit', (code, sig) => {
      log.end();
      if (code === 0) resolve();
      else reject(new Error(`soi demo --quick exited with ${code ?? sig}; see ${out}.log`));
    });
  });
}

const failures = [];
async function check(name, fn) {
  const t0 = Date.now();
  try {
    await fn();
    console.log(`PASS ${name} (${Date.now() - t0} ms)`);
  } catch (e) {
    failures.push(name);
    console.log(`FAIL ${name} (${Date.now() - t0} ms): ${e.message}`);
  }
}
function expect(cond, message) {
  if (!cond) throw new Error(message);
}

async function main() {
  const args = parseArgs(process.argv.slice(2));
  fs.mkdirSync(args.artifacts, { recursive: true });
  let report = args.report;
  if (!report) {
    const out = path.resolve(args.artifacts, 'demo-quick');
    await runDemo(args.soi, out);
    report = path.join(out, 'report.html');
  }
  expect(fs.existsSync(report), `no report at ${report}`);

  const browser = await chromium.launch({ executablePath: args.chromium, args: ['--no-sandbox'], headless: true });
  try {
    const page = await browser.newPage({ viewport: { width: 1200, height: 900 } });
    const errors = [];
    page.on('pageerror', (e) => errors.push(String(e)));
    const missing = [];
    // Media loads are cancelled by the player once it has what it needs: not a failure.
    page.on('requestfailed', (r) => { if (r.resourceType() !== 'media') missing.push(r.url()); });
    await page.goto(pathToFileURL(path.resolve(report)).href, { waitUntil: 'load' });

    await check('title', async () => {
      const title = await page.title();
      expect(/^Sea of Images demo: /.test(title), `title is "${title}"`);
    });

    await check('sections', async () => {
      const headings = await page.$$eval('h2', (hs) => hs.map((h) => h.textContent.trim()));
      for (const want of ['Capture', 'Live pose against truth', 'Bundle adjustment', 'Error model',
        'Compression', 'Prefetching', 'Novel views beside the true images', 'Walkthrough',
        'Stage times', 'Stages the scene does not need']) {
        expect(headings.some((h) => h.startsWith(want)), `no section "${want}" (have: ${headings.join(', ')})`);
      }
    });

    await check('images load', async () => {
      const imgs = await page.$$eval('img', (is) => is.map((i) => ({
        src: i.getAttribute('src'), complete: i.complete, w: i.naturalWidth, h: i.naturalHeight,
      })));
      expect(imgs.length >= 6, `only ${imgs.length} images`);
      const broken = imgs.filter((i) => !i.complete || i.w === 0 || i.h === 0);
      expect(broken.length === 0, `broken images: ${broken.map((i) => i.src).join(', ')}`);
      for (const want of ['coverage', 'pose-error.svg', 'error_model.svg', 'novel-views/']) {
        expect(imgs.some((i) => i.src.includes(want)), `no image ${want}`);
      }
      expect(missing.length === 0, `requests failed: ${missing.join(', ')}`);
    });

    await check('novel views with PSNR', async () => {
      const rows = await page.$$eval('table.novel tr', (trs) => trs.slice(1).map((tr) =>
        Array.from(tr.querySelectorAll('td')).map((td) => td.textContent.trim())));
      expect(rows.length >= 2, `${rows.length} novel-view rows`);
      for (const r of rows) {
        const psnr = parseFloat(r[r.length - 1]);
        expect(psnr > 15 && psnr < 60, `PSNR cell "${r[r.length - 1]}" is not a plausible dB figure`);
      }
    });

    await check('camera calibration', async () => {
      const rows = await page.$$eval('table.intrinsics tr', (trs) => trs.map((tr) =>
        Array.from(tr.querySelectorAll('td')).map((c) => c.textContent.trim())).filter((r) => r.length === 3));
      expect(rows.some((r) => r[0].endsWith('(chosen)')), 'no chosen camera model');
      const chosen = rows.find((r) => r[0].endsWith('(chosen)'));
      const nominal = rows.find((r) => r[0] === 'nominal spec');
      expect(nominal !== undefined, 'no nominal spec row');
      // The calibration must beat the nominal spec against the true camera.
      expect(parseFloat(chosen[2]) < parseFloat(nominal[2]),
        `calibrated ${chosen[2]} px not better than nominal ${nominal ? nominal[2] : '?'} px`);
    });

    await check('stage times', async () => {
      const rows = await page.$$eval('table.stages tr', (trs) => trs.map((tr) =>
        Array.from(tr.querySelectorAll('td,th')).map((c) => c.textContent.trim())));
      const stages = rows.filter((r) => r.length === 3 && /^\d+ s$/.test(r[1]) && r[0] !== 'total');
      expect(stages.length === 14, `${stages.length} timed stages (expected 14)`);
      expect(rows.some((r) => r[0] === 'total'), 'no total time');
    });

    await check('walkthrough video', async () => {
      const video = await page.$('video');
      expect(video !== null, 'no <video>');
      const state = await page.$eval('video', (v) => new Promise((resolve) => {
        if (v.readyState >= 1) resolve({ ok: true, w: v.videoWidth });
        v.addEventListener('loadedmetadata', () => resolve({ ok: true, w: v.videoWidth }));
        v.addEventListener('error', () => resolve({ ok: false, code: v.error && v.error.code }));
        setTimeout(() => resolve({ ok: false, code: 'timeout' }), 5000);
      }));
      const src = await page.$eval('video', (v) => v.getAttribute('src'));
      expect(fs.existsSync(path.join(path.dirname(report), src)), `no ${src}`);
      expect(state.ok && state.w > 0, `the video ${src} did not load (${state.code})`);
    });

    await check('no script errors', async () => {
      expect(errors.length === 0, errors.join('; '));
    });

    await page.screenshot({ path: path.join(args.artifacts, 'report.png'), fullPage: true });
  } finally {
    await browser.close();
  }
  if (failures.length) {
    console.log(`${failures.length} check(s) failed: ${failures.join(', ')}`);
    process.exit(1);
  }
  console.log('all checks passed');
}

main().catch((e) => {
  console.error(`report test: ${e.message}`);
  process.exit(1);
});

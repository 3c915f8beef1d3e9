// The operator console: the WebSocket link to soi-cartd (soi.v1.cart Request / ServerMessage in
// protobuf's JSON mapping), the status chips, the map, teleop (keyboard, gamepad, touch) and the
// run and safety buttons. window.soiConsole exposes a read-only view of the state for tests.
import { MapView, coverageFraction } from './map.mjs';

const $ = (id) => document.getElementById(id);
const CLIENT_NAME = 'console-' + Math.random().toString(36).slice(2, 8);
const DRIVE_PERIOD_MS = 100;
const PING_PERIOD_MS = 1000;
const COVERAGE_PERIOD_MS = 1500;
const LOG_LIMIT = 300;

// ------------------------------------------------------------------ state

const state = {
  link: 'connecting', // connecting | open | ready | closed
  rttMs: null,
  hello: null,
  status: null,
  statusCount: 0,
  map: null,
  plan: null,
  coverage: null,
  coveredFraction: 0,
  lastError: null, // {code, message, request}
  lastClose: null, // {code, reason}
  driving: false,
  driveSent: 0,
  sequence: Date.now(), // strictly increasing, also across reconnects of this page
  haveControl: false,
  previewLoaded: false,
  previewErrors: 0,
  events: [],
};

// ------------------------------------------------------------------ the link

let ws = null;
let nextId = 1;
let backoffMs = 500;
let reconnectTimer = null;
const pending = new Map(); // id -> {kind, sentAt, quiet, resolve}

function send(kind, body = {}, { quiet = false } = {}) {
  return new Promise((resolve) => {
    if (!ws || ws.readyState !== WebSocket.OPEN) {
      resolve({ error: { code: 'ERROR_CODE_UNAVAILABLE', message: 'not connected' } });
      if (!quiet) showError('ERROR_CODE_UNAVAILABLE', 'not connected to the cart', kind);
      return;
    }
    const id = nextId++;
    pending.set(String(id), { kind, sentAt: performance.now(), quiet, resolve });
    ws.send(JSON.stringify({ id, [kind]: body }));
  });
}

function connect() {
  clearTimeout(reconnectTimer);
  setLink('connecting');
  const url = (location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws';
  let opened = false;
  try {
    ws = new WebSocket(url);
  } catch (e) {
    scheduleReconnect();
    return;
  }
  ws.onopen = async () => {
    opened = true;
    setLink('open');
    const hello = await send('hello', { version: 'API_VERSION_CURRENT', clientName: CLIENT_NAME });
    if (isError(hello)) return;
    state.hello = hello.hello || {};
    backoffMs = 500;
    setLink('ready');
    addLog('info', 'connected to ' + (state.hello.cartName || 'the cart') +
      (state.hello.sceneName ? ' (scene ' + state.hello.sceneName + ')' : ''), 'link');
    send('subscribe', { statusHz: 10, events: true, logs: true });
    loadMap();
    loadPlan();
    refreshCoverage();
  };
  ws.onmessage = (ev) => {
    let msg;
    try { msg = JSON.parse(ev.data); } catch { return; }
    onMessage(msg);
  };
  ws.onclose = (ev) => {
    state.lastClose = { code: ev.code, reason: ev.reason || '' };
    for (const p of pending.values()) p.resolve({ error: { code: 'ERROR_CODE_UNAVAILABLE', message: 'link closed' } });
    pending.clear();
    state.haveControl = false;
    stopDriving();
    setLink('closed');
    addLog('warn', 'link closed (' + ev.code + (ev.reason ? ': ' + ev.reason : '') + ')', 'link');
    if (!opened) checkSession();
    scheduleReconnect();
  };
}

function scheduleReconnect() {
  clearTimeout(reconnectTimer);
  reconnectTimer = setTimeout(connect, backoffMs);
  backoffMs = Math.min(8000, backoffMs * 2);
}

// A handshake that never opened may mean the session is gone: then go to the login page.
async function checkSession() {
  try {
    const r = await fetch('/index.html', { cache: 'no-store', credentials: 'same-origin' });
    if (r.status === 401) location.assign('/login.html');
  } catch { /* the daemon is down: keep retrying */ }
}

function isError(reply) {
  const c = reply && reply.error && reply.error.code;
  return !!c && c !== 'ERROR_CODE_NONE';
}

function onMessage(msg) {
  if (msg.reply) {
    const r = msg.reply;
    const p = pending.get(String(r.id || '0'));
    if (p) {
      pending.delete(String(r.id));
      if (p.kind === 'getStatus') state.rttMs = performance.now() - p.sentAt;
      if (isError(r)) {
        if (!p.quiet) showError(r.error.code, r.error.message || '', p.kind);
      } else if (p.kind === 'acquireControl') {
        state.haveControl = true;
      } else if (p.kind === 'releaseControl') {
        state.haveControl = false;
      }
      if (r.status) onStatus(r.status);
      p.resolve(r);
    } else if (isError(r)) {
      showError(r.error.code, r.error.message || '', 'request');
    }
  } else if (msg.status) {
    onStatus(msg.status);
  } else if (msg.event) {
    const e = msg.event;
    state.events.push(e);
    if (state.events.length > LOG_LIMIT) state.events.shift();
    addLog(e.kind ? e.kind.replace('EVENT_KIND_', '').toLowerCase() : 'event',
      (e.what || '') + (e.detail ? ': ' + e.detail : ''), 'event');
    if ((e.kind === 'EVENT_KIND_RUN') && (e.what || '').includes('start')) loadPlan();
  } else if (msg.log) {
    addLog((msg.log.level || 'info').toLowerCase(), msg.log.text || '', 'log');
  }
}

// ------------------------------------------------------------------ requests

async function loadMap() {
  const r = await send('getMap', {}, { quiet: true });
  if (isError(r) || !r.map) return;
  state.map = r.map;
  mapView.setMap(r.map);
}

async function loadPlan() {
  const r = await send('getPlan', {}, { quiet: true });
  if (isError(r) || !r.plan) return;
  state.plan = r.plan;
  mapView.setPlan(r.plan);
}

let coverageBusy = false;
async function refreshCoverage() {
  if (coverageBusy) return;
  coverageBusy = true;
  try {
    const r = await send('getCoverage', {}, { quiet: true });
    if (!isError(r) && r.coverage) {
      state.coverage = r.coverage;
      mapView.setCoverage(r.coverage);
      // The daemon's figure when it sends one, else counted from the cells over the floor.
      const f = r.coverage.coveredFraction || coverageFraction(r.coverage, state.map);
      state.coveredFraction = f;
      const el = $('coverage-fraction');
      el.dataset.value = String(f);
      el.textContent = 'coverage ' + (100 * f).toFixed(1) + ' %';
    }
  } finally {
    coverageBusy = false;
  }
}

// ------------------------------------------------------------------ status display

const SAFETY_LEVEL = {
  SAFETY_STATE_DISABLED: 'warn', SAFETY_STATE_ENABLED: 'ok', SAFETY_STATE_MOVING: 'ok',
  SAFETY_STATE_STOPPED: 'warn', SAFETY_STATE_ESTOP_LATCHED: 'bad', SAFETY_STATE_FAULT: 'bad',
};
let lastRun = '';

function chip(id, text, value, level) {
  const el = $(id);
  el.querySelector('.v').textContent = text;
  el.dataset.value = value === undefined ? text : String(value);
  if (level) el.dataset.level = level; else delete el.dataset.level;
}

function short(enumName, prefix) {
  return (enumName || '').replace(prefix, '').toLowerCase().replace(/_/g, ' ');
}

// Frames per second from the captured counter over about a second of cart time, for a status
// without frame_rate_hz.
const capturedHistory = [];
function capturedRate(captured, timeNs) {
  if (!timeNs) return 0;
  const last = capturedHistory[capturedHistory.length - 1];
  if (last && (timeNs <= last.t || captured < last.n)) capturedHistory.length = 0; // restart
  capturedHistory.push({ n: captured, t: timeNs });
  while (capturedHistory.length > 2 && timeNs - capturedHistory[1].t >= 1e9) capturedHistory.shift();
  const first = capturedHistory[0];
  const dt = (timeNs - first.t) * 1e-9;
  return dt > 0.2 ? (captured - first.n) / dt : 0;
}

function onStatus(st) {
  state.status = st;
  state.statusCount++;
  const safety = st.safety || 'SAFETY_STATE_UNSPECIFIED';
  const run = st.run || 'RUN_STATE_IDLE';
  document.body.dataset.safety = safety;
  document.body.dataset.run = run;
  chip('chip-safety', short(safety, 'SAFETY_STATE_') + (st.stopReason ? ' (' + st.stopReason + ')' : ''),
    safety, SAFETY_LEVEL[safety]);
  const rows = (st.rowsTotal || 0) > 0 ? ' ' + (st.rowsDone || 0) + '/' + st.rowsTotal + ' rows' : '';
  chip('chip-run', short(run, 'RUN_STATE_') + rows + (st.runEndReason ? ' (' + st.runEndReason + ')' : ''), run,
    run === 'RUN_STATE_RUNNING' ? 'ok' : run === 'RUN_STATE_PAUSED' ? 'warn' : undefined);
  $('chip-run').dataset.rowsDone = String(st.rowsDone || 0);
  $('chip-run').dataset.rowsTotal = String(st.rowsTotal || 0);
  const holder = st.controlHolder || '';
  if (holder && holder !== CLIENT_NAME && !holder.includes(CLIENT_NAME)) state.haveControl = false;
  if (!holder) state.haveControl = false;
  if (holder === CLIENT_NAME) state.haveControl = true;
  chip('chip-control', holder ? (state.haveControl ? 'you (' + holder + ')' : holder) : 'nobody', holder,
    state.haveControl ? 'ok' : undefined);
  $('chip-control').dataset.mine = String(state.haveControl);
  const cap = st.capture || {};
  const fps = cap.frameRateHz || capturedRate(Number(cap.captured || 0), Number(st.timeNs || 0));
  chip('chip-fps', fps.toFixed(1) + ' Hz', fps);
  let drops = 0;
  for (const v of Object.values(cap.dropped || {})) drops += Number(v) || 0;
  chip('chip-drops', String(drops), drops, drops > 0 ? 'warn' : undefined);
  const disk = Number(st.diskFreeBytes || 0);
  chip('chip-disk', (disk / 1e9).toFixed(1) + ' GB', disk, disk < 1e9 ? 'warn' : undefined);
  chip('chip-battery', (st.batteryVolts || 0).toFixed(1) + ' V', st.batteryVolts || 0);
  const faults = (st.driveFaultsLeft || 0) + (st.driveFaultsRight || 0);
  chip('chip-faults', st.driveFault ? st.driveFault : faults ? 'L ' + (st.driveFaultsLeft || 0) + ' R ' + (st.driveFaultsRight || 0) : 'ok',
    st.driveFault || faults, st.driveFault || faults ? 'bad' : undefined);
  const p = st.pose;
  chip('chip-pose', p ? (p.x || 0).toFixed(2) + ', ' + (p.y || 0).toFixed(2) + ' m ' +
    ((p.theta || 0) * 180 / Math.PI).toFixed(0) + '\u00b0 ' + short(st.poseSource, 'POSE_SOURCE_') : 'none',
  p ? [p.x || 0, p.y || 0, p.theta || 0].join(',') : '');

  // Why there is no pose yet (the daemon's diagnosis), while there is none.
  const noFix = $('no-fix');
  noFix.hidden = !st.noFixReason;
  noFix.textContent = st.noFixReason ? 'No pose yet: ' + st.noFixReason : '';

  // The re-arm flow: shown while the e-stop is latched or a fault is held.
  const flow = $('rearm-flow');
  if (safety === 'SAFETY_STATE_ESTOP_LATCHED' || safety === 'SAFETY_STATE_FAULT') {
    flow.hidden = false;
    flow.dataset.step = 'rearm';
    $('rearm-text').textContent = (safety === 'SAFETY_STATE_FAULT' ? 'Drive fault latched' : 'E-stop latched') +
      (st.stopReason ? ' (' + st.stopReason + ')' : '') + '. Clear the cause, then re-arm and enable.';
  } else if (flow.dataset.step === 'rearm' && safety === 'SAFETY_STATE_DISABLED') {
    flow.hidden = false;
    flow.dataset.step = 'enable';
    $('rearm-text').textContent = 'Re-armed. Enable the drives to move' +
      (run === 'RUN_STATE_PAUSED' ? ', then resume the run.' : '.');
  } else if (flow.dataset.step && safety !== 'SAFETY_STATE_DISABLED') {
    flow.hidden = true;
    flow.dataset.step = '';
  }
  if (run !== lastRun) {
    if (run === 'RUN_STATE_RUNNING') loadPlan();
    if (lastRun === 'RUN_STATE_RUNNING' || lastRun === 'RUN_STATE_PAUSED') refreshCoverage();
    lastRun = run;
  }
  updateButtons();
  mapView.setStatus(st);
}

function setLink(s) {
  state.link = s;
  document.body.dataset.link = s;
  const el = $('chip-link');
  el.dataset.state = s;
  updateLinkChip();
  updateButtons();
}

function updateLinkChip() {
  const s = state.link;
  const text = s === 'ready' ? 'up' + (state.rttMs != null ? ' ' + state.rttMs.toFixed(0) + ' ms' : '') : s;
  chip('chip-link', text, s, s === 'ready' ? (state.rttMs > 300 ? 'warn' : 'ok') : 'bad');
  $('chip-link').dataset.rttMs = state.rttMs == null ? '' : state.rttMs.toFixed(1);
}

function updateButtons() {
  const up = state.link === 'ready';
  const mine = state.haveControl;
  for (const id of ['btn-acquire', 'btn-acquire-force', 'btn-release', 'btn-enable', 'btn-disable',
    'btn-start', 'btn-pause', 'btn-resume', 'btn-stop', 'btn-rearm', 'btn-rearm-enable']) {
    $(id).disabled = !up;
  }
  $('btn-release').disabled = !up || !mine;
}

// ------------------------------------------------------------------ log and errors

function addLog(level, text, kind) {
  const li = document.createElement('li');
  const t = new Date();
  li.textContent = t.toLocaleTimeString() + ' ' + level + ' ' + text;
  li.dataset.level = level;
  li.dataset.kind = kind;
  const ol = $('log');
  ol.prepend(li);
  while (ol.children.length > LOG_LIMIT) ol.lastChild.remove();
}

let lastErrorLine = null; // {key, li, count}: repeats (10 Hz drive refusals) count on one line
function showError(code, message, kind) {
  state.lastError = { code, message, request: kind };
  const el = $('last-error');
  el.dataset.code = code;
  el.textContent = kind + ': ' + code.replace('ERROR_CODE_', '') + (message ? ' - ' + message : '');
  const text = kind + ' refused: ' + code + (message ? ' (' + message + ')' : '');
  if (lastErrorLine && lastErrorLine.key === text && lastErrorLine.li.parentNode && $('log').firstChild === lastErrorLine.li) {
    lastErrorLine.count++;
    lastErrorLine.li.textContent = new Date().toLocaleTimeString() + ' error ' + text + ' x' + lastErrorLine.count;
    return;
  }
  addLog('error', text, 'error');
  lastErrorLine = { key: text, li: $('log').firstChild, count: 1 };
}

function clearError() {
  state.lastError = null;
  $('last-error').dataset.code = '';
  $('last-error').textContent = '';
}

// ------------------------------------------------------------------ buttons

function command(kind, body = {}) {
  clearError();
  return send(kind, body);
}

function numberField(id) {
  const v = parseFloat($(id).value);
  return Number.isFinite(v) && v > 0 ? v : 0;
}

function wireButtons() {
  $('btn-acquire').addEventListener('click', () => command('acquireControl', {}));
  $('btn-acquire-force').addEventListener('click', () => command('acquireControl', { force: true }));
  $('btn-release').addEventListener('click', () => command('releaseControl'));
  $('btn-enable').addEventListener('click', () => command('enable'));
  $('btn-disable').addEventListener('click', () => command('disable'));
  $('btn-start').addEventListener('click', async () => {
    const zigzag = {};
    const spacing = numberField('row-spacing'), speed = numberField('run-speed');
    if (spacing) zigzag.rowSpacingM = spacing;
    if (speed) zigzag.speedMS = speed;
    zigzag.autoAngle = true;
    const body = { zigzag };
    const name = $('run-name').value.trim();
    if (name) body.runName = name;
    const r = await command('startRun', body);
    if (!isError(r)) loadPlan();
  });
  $('btn-pause').addEventListener('click', () => command('pauseRun'));
  $('btn-resume').addEventListener('click', () => command('resumeRun'));
  $('btn-stop').addEventListener('click', () => command('stopRun'));
  $('btn-rearm').addEventListener('click', () => command('rearm'));
  $('btn-rearm-enable').addEventListener('click', async () => {
    const r = await command('rearm');
    if (!isError(r)) await command('enable');
  });
  $('estop').addEventListener('click', estop);
  $('estop').addEventListener('pointerdown', estop);
  $('btn-fit').addEventListener('click', () => {
    $('btn-follow').setAttribute('aria-pressed', 'false');
    mapView.setFollow(false);
  });
  $('btn-follow').addEventListener('click', () => {
    const on = $('btn-follow').getAttribute('aria-pressed') !== 'true';
    $('btn-follow').setAttribute('aria-pressed', String(on));
    mapView.setFollow(on);
  });
  $('btn-logout').addEventListener('click', async () => {
    try { await fetch('/logout', { method: 'POST', credentials: 'same-origin' }); } catch { /* gone anyway */ }
    location.assign('/login.html');
  });
}

let lastEstop = 0;
function estop(ev) {
  // pointerdown and click both fire for one press: one request is enough.
  const now = performance.now();
  if (ev && ev.type === 'click' && now - lastEstop < 400) return;
  lastEstop = now;
  stopDriving();
  held.clear();
  send('estop', { reason: 'console e-stop' });
  addLog('warn', 'E-STOP pressed', 'event');
}

// ------------------------------------------------------------------ teleop

const held = new Set(); // keyboard keys and touch directions held
let gamepad = { connected: false, deadman: false, linear: 0, angular: 0 };
const KEYS = {
  KeyW: 'fwd', ArrowUp: 'fwd', KeyS: 'back', ArrowDown: 'back',
  KeyA: 'left', ArrowLeft: 'left', KeyD: 'right', ArrowRight: 'right', Space: 'deadman',
};

function typingInField(ev) {
  const t = ev.target;
  return t && (t.tagName === 'INPUT' || t.tagName === 'TEXTAREA') && t.type !== 'range';
}

function wireTeleop() {
  window.addEventListener('keydown', (ev) => {
    if (ev.code === 'Escape') { estop(); ev.preventDefault(); return; }
    const k = KEYS[ev.code];
    if (!k || typingInField(ev)) return;
    ev.preventDefault();
    held.add(k);
    teleopTick();
  });
  window.addEventListener('keyup', (ev) => {
    const k = KEYS[ev.code];
    if (!k) return;
    // A focused button would take the Space release as a click (say, Start run).
    if (!typingInField(ev)) ev.preventDefault();
    held.delete(k);
    if (k === 'deadman') teleopTick();
  });
  // Losing focus must never leave a key "held".
  window.addEventListener('blur', () => { held.clear(); teleopTick(); });
  document.addEventListener('visibilitychange', () => { if (document.hidden) { held.clear(); teleopTick(); } });
  for (const b of document.querySelectorAll('.hold')) {
    const dir = 'touch-' + b.dataset.dir;
    const on = (ev) => { ev.preventDefault(); b.setPointerCapture?.(ev.pointerId); held.add(dir); b.dataset.held = 'true'; teleopTick(); };
    const off = () => { held.delete(dir); b.dataset.held = 'false'; teleopTick(); };
    b.addEventListener('pointerdown', on);
    b.addEventListener('pointerup', off);
    b.addEventListener('pointercancel', off);
    b.addEventListener('lostpointercapture', off);
    b.addEventListener('contextmenu', (ev) => ev.preventDefault());
  }
  window.addEventListener('gamepadconnected', (ev) => { addLog('info', 'gamepad: ' + ev.gamepad.id, 'link'); });
  window.addEventListener('gamepaddisconnected', () => { gamepad = { connected: false }; teleopTick(); });
  setInterval(teleopTick, DRIVE_PERIOD_MS);
}

const DEAD_ZONE = 0.12;
function axis(v) {
  if (!Number.isFinite(v) || Math.abs(v) < DEAD_ZONE) return 0;
  return Math.sign(v) * (Math.abs(v) - DEAD_ZONE) / (1 - DEAD_ZONE);
}

function pollGamepad() {
  const pads = navigator.getGamepads ? navigator.getGamepads() : [];
  const gp = Array.from(pads || []).find((p) => p && p.connected);
  if (!gp) { gamepad = { connected: false }; $('gamepad-state').textContent = 'no gamepad'; return; }
  // Standard mapping: button 5 right shoulder (deadman), left stick: axis 1 speed, axis 0 turn.
  const dm = !!(gp.buttons[5] && gp.buttons[5].pressed);
  gamepad = { connected: true, deadman: dm, linear: -axis(gp.axes[1] || 0), angular: -axis(gp.axes[0] || 0) };
  $('gamepad-state').textContent = 'gamepad ' + gp.id.slice(0, 30) + (dm ? ' (deadman held)' : '');
}

function teleopCommand() {
  const maxV = parseFloat($('teleop-speed').value) || 0.3;
  const maxW = parseFloat($('teleop-turn').value) || 0.8;
  const touch = ['fwd', 'back', 'left', 'right'].some((d) => held.has('touch-' + d));
  if (held.has('deadman') || touch) {
    const has = (d) => held.has(d) || held.has('touch-' + d);
    const lin = (has('fwd') ? 1 : 0) - (has('back') ? 1 : 0);
    const ang = (has('left') ? 1 : 0) - (has('right') ? 1 : 0);
    return { linear: lin * maxV, angular: ang * maxW };
  }
  if (gamepad.connected && gamepad.deadman) return { linear: gamepad.linear * maxV, angular: gamepad.angular * maxW };
  return null;
}

function teleopTick() {
  pollGamepad();
  const cmd = teleopCommand();
  if (!cmd) { stopDriving(); return; }
  if (state.link !== 'ready') return;
  const now = performance.now();
  // Key events call in between the 10 Hz ticks; keep to the period unless just starting.
  if (state.driving && now - lastDriveAt < DRIVE_PERIOD_MS * 0.8) return;
  lastDriveAt = now;
  state.driving = true;
  state.sequence++;
  state.driveSent++;
  send('drive', { sequence: state.sequence, linearMS: cmd.linear, angularRadS: cmd.angular, deadman: true });
  const el = $('teleop-state');
  el.dataset.active = 'true';
  el.textContent = 'driving ' + cmd.linear.toFixed(2) + ' m/s, ' + cmd.angular.toFixed(2) + ' rad/s';
}
let lastDriveAt = 0;

// Releasing the deadman stops sending; one last zero command with the deadman released stops the
// wheels at once instead of after the 0.5 s timeout.
function stopDriving() {
  if (!state.driving) return;
  state.driving = false;
  if (state.link === 'ready') {
    state.sequence++;
    send('drive', { sequence: state.sequence, linearMS: 0, angularRadS: 0, deadman: false }, { quiet: true });
  }
  const el = $('teleop-state');
  el.dataset.active = 'false';
  el.textContent = 'deadman released';
}

// ------------------------------------------------------------------ preview

function wirePreview() {
  const img = $('preview');
  const nv = $('preview-novideo');
  let retry = null;
  const start = () => { img.dataset.state = 'loading'; img.src = '/preview.mjpeg'; };
  img.addEventListener('load', () => {
    state.previewLoaded = true;
    img.dataset.state = 'playing';
    nv.hidden = true;
  });
  img.addEventListener('error', () => {
    state.previewLoaded = false;
    state.previewErrors++;
    img.dataset.state = 'error';
    nv.hidden = false;
    img.removeAttribute('src');
    clearTimeout(retry);
    retry = setTimeout(start, 2000);
  });
  start();
}

// ------------------------------------------------------------------ start

const mapView = new MapView($('map'));

// Read-only view for tests and debugging: copies, never the live objects.
const copy = (v) => (v == null ? v : structuredClone(v));
window.soiConsole = Object.freeze({
  get clientName() { return CLIENT_NAME; },
  get link() { return state.link; },
  get rttMs() { return state.rttMs; },
  get hello() { return copy(state.hello); },
  get status() { return copy(state.status); },
  get statusCount() { return state.statusCount; },
  get map() { return copy(state.map); },
  get plan() { return copy(state.plan); },
  get coverage() { return copy(state.coverage); },
  get coveredFraction() { return state.coveredFraction; },
  get lastError() { return copy(state.lastError); },
  get lastClose() { return copy(state.lastClose); },
  get driving() { return state.driving; },
  get driveSent() { return state.driveSent; },
  get haveControl() { return state.haveControl; },
  get previewLoaded() { return state.previewLoaded; },
  get events() { return copy(state.events); },
});

wireButtons();
wireTeleop();
wirePreview();
updateButtons();
connect();
setInterval(() => {
  if (state.link === 'ready') send('getStatus', {}, { quiet: true }).then(updateLinkChip);
}, PING_PERIOD_MS);
setInterval(() => {
  const run = state.status && state.status.run;
  if (state.link === 'ready' && (run === 'RUN_STATE_RUNNING' || run === 'RUN_STATE_PAUSED')) refreshCoverage();
}, COVERAGE_PERIOD_MS);

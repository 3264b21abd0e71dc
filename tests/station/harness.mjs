// What the station's browser tests share: starting `ypsrig station serve` on
// a free loopback port with a temporary journal, Debian's Chromium driven by
// playwright-core, raw HTTP for what a browser would not send, and timings.
// Every wait is bounded; every process started here is stopped by stop()/close().
import {spawn} from 'node:child_process';
import {mkdtempSync, readFileSync, rmSync, writeFileSync, mkdirSync} from 'node:fs';
import {connect, createServer} from 'node:net';
import http from 'node:http';
import os from 'node:os';
import path from 'node:path';
import {fileURLToPath} from 'node:url';
import {chromium} from 'playwright-core';

export const REPO = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '../..');
export const HERE = path.join(REPO, 'tests/station');
export const YPSRIG = process.env.YPSRIG || path.join(REPO, 'build/default/rig/ypsrig');
export const CHROMIUM = process.env.CHROMIUM || '/usr/bin/chromium';
export const SCREENSHOTS =
    process.env.STATION_SCREENSHOTS || path.join(REPO, 'build/default/tests/station/screenshots');

// Bounds. The ASan build (CI) is several times slower than the default one:
// the server's start and a short run get generous limits; none is a measurement.
export const SERVER_START_MS = 30000;
export const SERVER_STOP_MS = 10000;
export const RUN_END_MS = 60000;
export const UI_MS = 15000;

export const procedure = (name) => path.join(HERE, 'procedures', name);
export const rig = (name) => path.join(REPO, 'fixtures/rigs', name);

export async function freePort() {
  return new Promise((resolve, reject) => {
    const s = createServer();
    s.once('error', reject);
    s.listen(0, '127.0.0.1', () => {
      const {port} = s.address();
      s.close(() => resolve(port));
    });
  });
}

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

// GET/POST without a browser: {status, headers, body}. `rawPath` is sent as
// it is (no URL normalisation), for the path-traversal checks.
export function rawRequest(port, rawPath, {method = 'GET', headers = {}, body = null} = {}) {
  return new Promise((resolve, reject) => {
    const req = http.request({host: '127.0.0.1', port, path: rawPath, method, headers,
                              timeout: UI_MS}, (res) => {
      const chunks = [];
      res.on('data', (c) => chunks.push(c));
      res.on('end', () => resolve({status: res.statusCode, headers: res.headers,
                                   body: Buffer.concat(chunks).toString('utf8')}));
    });
    req.on('timeout', () => req.destroy(new Error(`${method} ${rawPath}: no answer in ${UI_MS} ms`)));
    req.on('error', reject);
    if (body !== null) req.write(body);
    req.end();
  });
}

export async function getState(port) {
  const r = await rawRequest(port, '/api/state');
  if (r.status !== 200) throw new Error(`GET /api/state: ${r.status} ${r.body}`);
  return JSON.parse(r.body);
}

// Polls the server's state until pred(state) holds.
export async function waitState(port, pred, what, timeoutMs = RUN_END_MS) {
  const until = Date.now() + timeoutMs;
  let last = null;
  while (Date.now() < until) {
    last = await getState(port);
    if (pred(last)) return last;
    await sleep(50);
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}; last state: ` +
                  JSON.stringify(last).slice(0, 2000));
}

// One `ypsrig station serve` with its own temporary --out and --db.
// simSpeed 0: the sim rig as fast as it computes (its clock is simulated), so
// a run's length is its CPU time, not the stage's travel time.
export async function startStation({rigFile, procedures, listenHost = '127.0.0.1', tokenFile = null,
                                    station = 'ST-TEST', simSpeed = 0, extra = []}) {
  const dir = mkdtempSync(path.join(os.tmpdir(), 'ypsrig-station-'));
  const port = await freePort();
  const args = ['station', 'serve', '--rig', rigFile, '--out', path.join(dir, 'out'),
                '--db', path.join(dir, 'journal.db'), '--station', station,
                '--listen', `${listenHost}:${port}`, '--sim-speed', String(simSpeed)];
  for (const p of procedures) args.push('--procedure', p);
  if (tokenFile) args.push('--token-file', tokenFile);
  args.push(...extra);
  const child = spawn(YPSRIG, args, {cwd: dir, stdio: ['ignore', 'pipe', 'pipe']});
  let output = '';
  child.stdout.on('data', (d) => { output += d; });
  child.stderr.on('data', (d) => { output += d; });
  let exited = null;
  const exitPromise = new Promise((resolve) => child.on('exit', (code, signal) => {
    exited = {code, signal};
    resolve(exited);
  }));
  const t0 = performance.now();
  const until = Date.now() + SERVER_START_MS;
  let ready = false;
  while (Date.now() < until && exited === null) {
    try {
      await getState(port);
      ready = true;
      break;
    } catch (e) {
      await sleep(100);
    }
  }
  const startMs = performance.now() - t0;
  const stop = async () => {
    if (exited === null) {
      child.kill('SIGTERM');
      const done = await Promise.race([exitPromise, sleep(SERVER_STOP_MS).then(() => null)]);
      if (done === null) {
        child.kill('SIGKILL');
        await exitPromise;
        throw new Error(`station did not exit within ${SERVER_STOP_MS} ms of SIGTERM\n${output}`);
      }
    }
    rmSync(dir, {recursive: true, force: true});
    return exited;
  };
  if (!ready) {
    await stop().catch(() => {});
    throw new Error(`station did not answer on 127.0.0.1:${port} within ${SERVER_START_MS} ms ` +
                    `(exit ${JSON.stringify(exited)}):\n${YPSRIG} ${args.join(' ')}\n${output}`);
  }
  return {port, url: `http://127.0.0.1:${port}/`, dir, startMs, stop, output: () => output,
          exited: () => exited, exitPromise};
}

// Runs `ypsrig station serve` expecting it to refuse to start: {code, output}.
export async function expectRefusal(args, timeoutMs = SERVER_START_MS) {
  const child = spawn(YPSRIG, args, {stdio: ['ignore', 'pipe', 'pipe']});
  let output = '';
  child.stdout.on('data', (d) => { output += d; });
  child.stderr.on('data', (d) => { output += d; });
  const result = await Promise.race([
    new Promise((resolve) => child.on('exit', (code) => resolve({code, output: () => output}))),
    sleep(timeoutMs).then(() => null)]);
  if (result === null) {
    child.kill('SIGKILL');
    return {code: null, output: () => output};
  }
  return result;
}

export function launchBrowser() {
  const profile = mkdtempSync(path.join(os.tmpdir(), 'ypsrig-chromium-'));
  return chromium
      .launchPersistentContext(profile, {
        executablePath: CHROMIUM,
        headless: true,
        viewport: {width: 1280, height: 800},
        timeout: UI_MS * 2,
        args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
               '--disable-background-networking', '--disable-component-update', '--disable-sync'],
      })
      .then((context) => {
        context.setDefaultTimeout(UI_MS);
        const close = async () => {
          await context.close();
          rmSync(profile, {recursive: true, force: true});
        };
        return {context, close};
      });
}

// A page that fails the test on any console error or CSP violation.
export async function openPage(context, url) {
  const page = await context.newPage();
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console error: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`page error: ${e.message}`));
  const t0 = Date.now();
  await page.goto(url);
  await page.waitForFunction(() => window.ypsrigStation && window.ypsrigStation.renders > 0);
  const loadMs = Date.now() - t0;
  return {page, problems, loadMs};
}

export async function screenshot(page, name) {
  mkdirSync(SCREENSHOTS, {recursive: true});
  const file = path.join(SCREENSHOTS, `${name}.png`);
  await page.screenshot({path: file});
  return file;
}

export function writeToken(dir, value) {
  const file = path.join(dir, 'token');
  writeFileSync(file, value + '\n', {mode: 0o600});
  return file;
}

// Timings printed at the end (the note lists them).
export const timings = [];
export function record(name, ms) {
  timings.push([name, ms]);
}
export function printTimings() {
  const lines = timings.map(([n, ms]) => `  ${n.padEnd(52)} ${ms.toFixed(1).padStart(9)} ms`);
  console.log(`station browser tests, timings:\n${lines.join('\n')}`);
}

export const summarize = (values) => {
  if (values.length === 0) return null;
  const v = [...values].sort((a, b) => a - b);
  const q = (p) => v[Math.min(v.length - 1, Math.floor(p * v.length))];
  return {n: v.length, median: q(0.5), p95: q(0.95), max: v[v.length - 1]};
};

// `ypsrig sim serve` (the protocol-level simulator: the sim world's stage and
// LEDs over Modbus TCP) on a free loopback port, recording every command it
// receives in DIR/events. {port, events(kind, value), stop()}.
export async function startModbusSim(rigFile, dir) {
  const events = path.join(dir, 'events');
  const child = spawn(YPSRIG, ['sim', 'serve', '--rig', rigFile, '--map', 'sim', '--listen',
                               '127.0.0.1:0', '--events', events], {stdio: ['ignore', 'pipe', 'pipe']});
  let output = '';
  child.stdout.on('data', (d) => { output += d; });
  child.stderr.on('data', (d) => { output += d; });
  const exitPromise = new Promise((resolve) => child.on('exit', (code, signal) => resolve({code, signal})));
  const until = Date.now() + SERVER_START_MS;
  let port = 0;
  while (Date.now() < until && !port) {
    const m = /listening on 127\.0\.0\.1:([0-9]+)/.exec(output);
    if (m) port = Number(m[1]);
    else await sleep(20);
  }
  const stop = async () => {
    child.kill('SIGTERM');
    const done = await Promise.race([exitPromise, sleep(SERVER_STOP_MS).then(() => null)]);
    if (done === null) {
      child.kill('SIGKILL');
      await exitPromise;
    }
  };
  if (!port) {
    await stop();
    throw new Error(`ypsrig sim serve printed no port within ${SERVER_START_MS} ms:\n${output}`);
  }
  // How many `kind value` lines the events file has ("<t_ns> move 0", "<t_ns> stop 0").
  const count = (kind, value) => {
    let text = '';
    try { text = readFileSync(events, 'utf8'); } catch (e) { return 0; }
    return text.split('\n').filter((l) => {
      const f = l.trim().split(/\s+/);
      return l[0] !== '#' && f[1] === kind && Number(f[2]) === value;
    }).length;
  };
  return {port, count, stop, output: () => output};
}

// One Modbus TCP request (unit 1) as any peer would send it: the answer's
// PDU data. fc 1 = read coils, fc 4 = read input registers.
export function modbusRead(port, fc, address, count) {
  return new Promise((resolve, reject) => {
    const socket = connect({host: '127.0.0.1', port});
    const request = Buffer.from([0, 1, 0, 0, 0, 6, 1, fc, address >> 8, address & 255, count >> 8,
                                 count & 255]);
    let answer = Buffer.alloc(0);
    socket.setTimeout(UI_MS, () => socket.destroy(new Error(`Modbus fc ${fc}: no answer`)));
    socket.on('connect', () => socket.write(request));
    socket.on('data', (d) => {
      answer = Buffer.concat([answer, d]);
      if (answer.length >= 9 && answer.length >= 6 + answer.readUInt16BE(4)) {
        socket.end();
        if (answer[7] !== fc) reject(new Error(`Modbus fc ${fc}: exception ${answer[8]}`));
        else resolve(answer.subarray(9, 9 + answer[8]));
      }
    });
    socket.on('error', reject);
  });
}

// The Modbus rig of the station's hardware-side test: the stage and the LED
// coils at sim serve's port, the CCD in process (station-api.md's recipe).
export function writeModbusRig(dir, port) {
  const f = path.join(REPO, 'fixtures');
  const coils = Array.from({length: 25}, (_, i) => `L${String(i + 1).padStart(2, '0')}: ${i}`).join(', ');
  const pose = '{xyz: [0, 0, 85], rpy_deg: [0, 0, 0]}';
  const base = '{xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}';
  const text = `rig: station-modbus
stage: {driver: modbus, map: ${f}/stages/sim.yaml, host: 127.0.0.1, port: ${port}, unit: 1, axes: [x, y, z, yaw],
        soft_limits: {x: [-300, 300], y: [-300, 300], z: [0, 200], yaw_deg: [-180, 180]}}
leds: {driver: modbus, host: 127.0.0.1, port: ${port}, unit: 1, positions: ${f}/rigs/sim-ceiling-leds.csv,
       coils: {${coils}}}
ccd: {driver: sim}
sensor: ${f}/sensors/yps-paper.yaml
mount: ${pose}
base: ${base}
world: {seed: 1, sensor_as_built: ${f}/sensors/yps-paper.yaml, mount: ${pose}, base: ${base}}
`;
  const file = path.join(dir, 'rig.yaml');
  writeFileSync(file, text);
  return file;
}

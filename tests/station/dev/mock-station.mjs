// DEV TOOL ONLY, never run by ctest: a throwaway stand-in for `ypsrig
// station serve` that speaks notes/station-api.md with scripted fake runs, so
// the page (rig/station/assets/) and the browser tests' own logic can be
// worked on without the C++ server:
//   node tests/station/dev/mock-station.mjs [PORT]        (127.0.0.1:PORT)
//   YPSRIG=tests/station/dev/fake-ypsrig node tests/station/run.mjs
// (the same command line as `ypsrig station serve`). Nothing here is a test.
import {createServer} from 'node:http';
import {createHash, randomBytes} from 'node:crypto';
import {readFileSync} from 'node:fs';
import {fileURLToPath} from 'node:url';
import path from 'node:path';

const here = path.dirname(fileURLToPath(import.meta.url));
const assets = path.resolve(here, '../../../rig/station/assets');
// `station serve --rig R --procedure P ... --listen H:P --token-file F` or a bare port.
const argv = process.argv.slice(2);
const opt = {procedures: [], listen: `127.0.0.1:${argv[0] && /^\d+$/.test(argv[0]) ? argv[0] : 8090}`};
for (let i = 0; i < argv.length; i++) {
  if (argv[i] === '--procedure') opt.procedures.push(argv[++i]);
  else if (argv[i] === '--listen') opt.listen = argv[++i];
  else if (argv[i] === '--token-file') opt.token = readFileSync(argv[++i], 'utf8').trim();
  else if (argv[i] === '--rig') opt.rig = argv[++i];
  else if (argv[i] === '--station') opt.station = argv[++i];
}
const [host, portText] = [opt.listen.slice(0, opt.listen.lastIndexOf(':')), opt.listen.slice(opt.listen.lastIndexOf(':') + 1)];
const port = Number(portText);
if (!host.startsWith('127.') && !opt.token) {
  console.error(`ypsrig station: refusing to listen on ${host} without --token-file`);
  process.exit(2);
}
process.on('SIGTERM', () => process.exit(0));
const CSP = "default-src 'none'; script-src 'self'; style-src 'self'; img-src 'self' data:; " +
            "connect-src 'self'; base-uri 'none'; form-action 'self'; frame-ancestors 'none'";

const state = {
  station: 'ST-1', version: '0.1.0-mock',
  rig: {path: 'fixtures/rigs/sim.yaml', sha256: 'ab', name: 'sim-paper-prototype'},
  calibration: {path: 'runs/calibration.yaml', sha256: 'cd', created_utc: '2026-12-14T08:00:00Z', age_days: 3.2},
  devices: [{name: 'sim stage', state: 'up', detail: 'stopped', moving: false}, {name: 'sim LEDs', state: 'up', detail: 'all off', lit: []},
            {name: 'sim CCD', state: 'up', detail: ''}],
  procedures: opt.procedures.length === 0
      ? [{name: 'yps-acceptance', path: 'procedures/acceptance.yaml', serial_pattern: '^YPS-[0-9]{6}$'},
         {name: 'quick', path: 'tests/station/quick.yaml', serial_pattern: null}]
      : opt.procedures.map((f) => {
        const text = readFileSync(f, 'utf8');
        const pattern = /pattern: "([^"]*)", into: serial/.exec(text);
        return {name: /^procedure: (\S+)/m.exec(text)[1], path: f, serial_pattern: pattern ? pattern[1] : null};
      }),
  auth_required: !!opt.token, csrf: randomBytes(8).toString('hex'), busy: false, run: null, verdict: null, history: [],
};
let seq = 0;
let runId = 0;
const sockets = new Set();
let timer = null;

function frame(text) {
  const payload = Buffer.from(text);
  const n = payload.length;
  const head = n < 126 ? Buffer.from([0x81, n])
             : n < 65536 ? Buffer.from([0x81, 126, n >> 8, n & 255])
             : Buffer.concat([Buffer.from([0x81, 127, 0, 0, 0, 0]), Buffer.from([n >>> 24, (n >> 16) & 255, (n >> 8) & 255, n & 255])]);
  return Buffer.concat([head, payload]);
}
function broadcast() {
  seq += 1;
  const f = frame(JSON.stringify({type: 'state', seq, t_ms: Date.now(), state}));
  for (const s of sockets) s.write(f);
}

function finish(outcome, failing = [], message = '') {
  clearInterval(timer);
  const run = state.run;
  run.state = 'finished';
  run.activity = 'idle';
  run.prompt = null;
  state.busy = false;
  state.verdict = {outcome, serial: run.serial, run_id: runId, failing, message};
  state.devices[0].moving = false;
  state.devices[1].lit = [];
  records.set(runId, {serial: run.serial, operator: run.operator, outcome,
                      steps: run.steps.filter((s) => s.state !== 'pending').map((s) => s.name)});
  state.history.unshift({run_id: runId, serial: run.serial, procedure: run.procedure, outcome,
                         started_utc: run.started_utc, operator: run.operator,
                         links: {html: `/artifacts/${runId}/report.html`, json: `/artifacts/${runId}/record.json`,
                                 junit: `/artifacts/${runId}/junit.xml`}});
  broadcast();
}

const records = new Map();
function start(serial, operator, procedure) {
  runId += 1;
  if (procedure.startsWith('station-')) return startScripted(serial, operator, procedure);
  state.busy = true;
  state.verdict = null;
  state.run = {
    serial, operator, procedure, started_utc: new Date().toISOString(), state: 'running',
    steps: [{name: 'mount', kind: 'prompt', state: 'running'}, {name: 'home', kind: 'home', state: 'pending'},
            {name: 'accuracy-low', kind: 'measure', state: 'pending'},
            {name: 'accuracy-high', kind: 'measure', state: 'pending'}, {name: 'park', kind: 'home', state: 'pending'}],
    current_step: 0, pose: {k: 0, n: 0}, eta_s: 30, activity: 'prompt', errors: [],
    limits: {position_mm: 3.0, rotation_deg: 0.2},
    prompt: {id: 'p' + runId, text: 'Mount the unit on the stage and close the door.', choices: ['OK', 'Cancel']},
  };
  broadcast();
}

function advance() {
  const run = state.run;
  const step = run.steps[run.current_step];
  if (step.kind === 'measure') {
    if (run.pose.k < run.pose.n) {
      run.pose.k += 1;
      const base = step.name === 'accuracy-high' ? 1.2 : 0.4;
      const bad = run.serial.endsWith('9') && step.name === 'accuracy-high' && run.pose.k > 3;
      run.errors.push({step: step.name, pose: run.pose.k, position_mm: base + Math.random() * 0.6 + (bad ? 2.5 : 0),
                       rotation_deg: 0.02});
      run.activity = ['moving to pose ' + (run.pose.k + 1), 'LED 7', 'capturing', 'solving'][run.pose.k % 4];
      run.eta_s = Math.max(0, run.eta_s - 1);
      broadcast();
      return;
    }
  }
  const anyOver = run.errors.some((e) => e.step === step.name && e.position_mm > 3);
  step.state = anyOver ? 'fail' : 'pass';
  run.current_step += 1;
  if (run.current_step >= run.steps.length) {
    const failing = run.steps.filter((s) => s.state === 'fail')
                        .map((s) => ({step: s.name, measurement: 'position_error_mm', value: 3.41, limit: '<= 3'}));
    finish(failing.length ? 'FAIL' : 'PASS', failing);
    return;
  }
  const next = run.steps[run.current_step];
  next.state = 'running';
  run.pose = next.kind === 'measure' ? {k: 0, n: 8} : {k: 0, n: 0};
  run.activity = next.kind === 'home' ? 'moving to home' : 'moving to pose 1';
  broadcast();
}

// The tests' procedures (tests/station/procedures), scripted.
function startScripted(serial, operator, procedure) {
  clearInterval(timer);
  const steps = {'station-quick': ['home', 'calibration', 'accuracy'], 'station-slow': ['home', 'calibration', 'sweep'],
                 'station-prompt': ['home', 'calibration', 'before', 'door', 'after'],
                 'station-uncalibrated': ['home', 'accuracy']}[procedure];
  state.busy = true;
  state.verdict = null;
  state.run = {serial, operator, procedure, started_utc: new Date().toISOString(), state: 'running',
               steps: [...steps, 'lights-off', 'park'].map((name) => ({name, kind: name === 'door' ? 'prompt' : 'measure', state: 'pending'})),
               current_step: 0, pose: {k: 0, n: 0}, eta_s: null, activity: 'moving', errors: [],
               limits: {position_mm: 3, rotation_deg: 0.2}, prompt: null};
  const run = state.run;
  let i = 0;
  const poses = {accuracy: 3, sweep: 200, before: 1, after: 1, calibration: 18};
  const tick = () => {
    if (state.run !== run || run.state !== 'running') return;
    const st = run.steps[i];
    if (!st) return finish(run.steps.some((s) => s.state === 'fail') ? 'FAIL' : 'PASS',
                           run.steps.some((s) => s.state === 'fail')
                             ? [{step: 'accuracy', measurement: 'position_error_mm', value: 8.13, unit: 'mm', limit: '<= 3'}] : []);
    if (st.state === 'pending') { st.state = 'running'; run.current_step = i; run.pose = {k: 0, n: poses[st.name] || 0}; }
    if (st.name === 'door') {
      if (!run.prompt && st.state === 'running' && !st.answered) {
        run.prompt = {id: 'p' + runId, text: 'Close the enclosure door, then confirm', pattern: null, choices: []};
        broadcast();
      }
      if (!st.answered) return;
      st.state = 'pass'; i += 1; broadcast(); return;
    }
    if (run.pose.k < run.pose.n) {
      run.pose.k += 1;
      state.devices[0].moving = true;
      state.devices[1].lit = [run.pose.k % 25];
      if (st.name !== 'calibration') {
        run.errors.push({step: st.name, pose: run.pose.k,
                         position_mm: procedure === 'station-uncalibrated' ? 8 : 0.3 + 0.1 * Math.sin(run.pose.k), rotation_deg: 0.01});
      }
      run.activity = `moving to pose ${run.pose.k + 1}`;
      broadcast();
      return;
    }
    st.state = procedure === 'station-uncalibrated' && st.name === 'accuracy' ? 'fail' : 'pass';
    i += 1;
    broadcast();
  };
  run.answer = (a) => { run.prompt = null; run.steps[i].answered = a; broadcast(); };
  run.stop = () => {
    run.state = 'stopping';
    run.steps.forEach((s) => { if (s.state === 'running') s.state = 'aborted'; });
    run.steps.filter((s) => s.name === 'lights-off' || s.name === 'park').forEach((s) => { s.state = 'pass'; });
    broadcast();
    setTimeout(() => finish('ABORTED', [], 'stopped by the operator'), 200);
  };
  timer = setInterval(tick, 15);
  broadcast();
}

function json(res, code, body) {
  res.writeHead(code, {'Content-Type': 'application/json', 'Cache-Control': 'no-store', 'Content-Security-Policy': CSP, 'X-Content-Type-Options': 'nosniff'});
  res.end(JSON.stringify(body));
}

const server = createServer((req, res) => {
  const url = new URL(req.url, 'http://x');
  const files = {'/': ['index.html', 'text/html'], '/static/app.js': ['app.js', 'text/javascript'],
                 '/static/app.css': ['app.css', 'text/css']};
  if (req.method === 'GET' && files[url.pathname]) {
    const [f, type] = files[url.pathname];
    res.writeHead(200, {'Content-Type': type + '; charset=utf-8', 'Content-Security-Policy': CSP,
                        'X-Content-Type-Options': 'nosniff'});
    res.end(readFileSync(path.join(assets, f)));
    return;
  }
  if (req.method === 'GET' && url.pathname === '/api/state') return json(res, 200, state);
  const art = /^\/artifacts\/([1-9][0-9]*)\/(report\.html|record\.json|junit\.xml)$/.exec(req.url);
  if (req.method === 'GET' && art && records.has(Number(art[1]))) {
    const r = records.get(Number(art[1]));
    const type = {html: 'text/html', json: 'application/json', xml: 'application/xml'}[art[2].split('.')[1]];
    res.writeHead(200, {'Content-Type': type, 'Content-Security-Policy': CSP});
    res.end(JSON.stringify(r));
    return;
  }
  if (req.method !== 'POST') return json(res, 404, {error: 'not found'});
  let body = '';
  req.on('data', (c) => { body += c; });
  req.on('end', () => {
    if (req.headers['x-ypsrig-csrf'] !== state.csrf) return json(res, 403, {error: 'CSRF token missing'});
    if (opt.token && req.headers.authorization !== `Bearer ${opt.token}`) return json(res, 401, {error: 'token required'});
    let b = {};
    try { b = JSON.parse(body || '{}'); } catch (e) { return json(res, 400, {error: 'malformed JSON'}); }
    if (url.pathname === '/api/start') {
      if (state.busy) return json(res, 409, {error: `a run is in progress: ${state.run.serial}`});
      const p = state.procedures.find((x) => x.name === b.procedure) || state.procedures[0];
      if (p.serial_pattern && !new RegExp(p.serial_pattern).test(b.serial || '')) {
        return json(res, 400, {error: `serial '${b.serial}' does not match ${p.serial_pattern}`, field: 'serial'});
      }
      start(b.serial, b.operator, p.name);
      return json(res, 202, {ok: true});
    }
    if (url.pathname === '/api/prompt') {
      const run = state.run;
      if (!run || !run.prompt || run.prompt.id !== b.id) return json(res, 409, {error: 'stale prompt'});
      if (run.answer) { run.answer(b.answer); return json(res, 200, {ok: true}); }
      run.prompt = null;
      if (b.answer === 'Cancel') { finish('ABORTED', [], 'operator cancelled at the prompt'); return json(res, 200, {ok: true}); }
      timer = setInterval(advance, 400);
      advance();
      return json(res, 200, {ok: true});
    }
    if (url.pathname === '/api/stop' || url.pathname === '/api/abort') {
      if (!state.busy) return json(res, 409, {error: 'no run in progress'});
      if (url.pathname === '/api/abort' && b.confirm !== true) return json(res, 400, {error: 'confirm required'});
      if (state.run.stop) { state.run.stop(); return json(res, 202, {ok: true}); }
      state.run.state = 'stopping';
      broadcast();
      setTimeout(() => finish('ABORTED', [], url.pathname === '/api/stop' ? 'stopped by the operator' : 'aborted by the operator'), 600);
      return json(res, 202, {ok: true});
    }
    return json(res, 404, {error: 'not found'});
  });
});

server.on('upgrade', (req, socket) => {
  const accept = createHash('sha1').update(req.headers['sec-websocket-key'] + '258EAFA5-E914-47DA-95CA-C5AB0DC85B11')
                     .digest('base64');
  socket.write('HTTP/1.1 101 Switching Protocols\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n' +
               `Sec-WebSocket-Accept: ${accept}\r\n\r\n`);
  sockets.add(socket);
  socket.on('close', () => sockets.delete(socket));
  socket.on('error', () => sockets.delete(socket));
  socket.on('data', () => {});
  seq += 1;
  socket.write(frame(JSON.stringify({type: 'state', seq, t_ms: Date.now(), state})));
});

if (opt.station) state.station = opt.station;
server.listen(port, host, () => console.log(`mock station on http://127.0.0.1:${port}/`));
